/*
 * unity.c - engine of epac's small Unity-compatible test framework.
 *
 * Written from scratch; see unity.h for what is covered and the semantics.
 * The text it prints follows Unity's documented format, so scripts that read
 * Unity output (tests/run-c-tests.sh, tests/unity_selftest/check.sh) work
 * with either implementation.
 *
 * Control flow: RUN_TEST -> UnityDefaultTestRun sets a jump point, calls
 * setUp() and the test; a failing check prints its line, marks the test
 * failed and longjmp()s back, after which tearDown() runs under a second
 * jump point.  Each check first bails out quietly if the test has already
 * failed or been ignored (so a check met in tearDown() after a failure does
 * not print a second verdict).
 */
#include "unity.h"

#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct UnityRunState UnityRun;

/* Digits used for floats in messages: Unity shows 7 significant digits,
 * or 9 when double support is compiled in. */
#ifdef UNITY_INCLUDE_DOUBLE
#define FLOAT_DIGITS 9
#else
#define FLOAT_DIGITS 7
#endif

/* ---- output helpers ---------------------------------------------------------- */

/* Text as Unity shows it: printable ASCII as is, CR/LF as \r \n, anything
 * else as \xHH, so one result always stays on one line.  NULL prints nothing. */
static void put_text(const char *s)
{
    if (s == NULL) {
        return;
    }
    for (; *s != '\0'; s++) {
        unsigned char c = (unsigned char)*s;
        if (c >= 32u && c <= 126u) {
            putchar(c);
        } else if (c == '\n') {
            fputs("\\n", stdout);
        } else if (c == '\r') {
            fputs("\\r", stdout);
        } else {
            printf("\\x%02X", (unsigned)c);
        }
    }
}

static void put_number(UNITY_INT v, UnityShow show)
{
    switch (show) {
    case UNITY_SHOW_INT:   printf("%" PRId64, v); break;
    case UNITY_SHOW_UINT:  printf("%" PRIu64, (UNITY_UINT)v); break;
    case UNITY_SHOW_HEX8:  printf("0x%02" PRIX64, (UNITY_UINT)v & 0xFFu); break;
    case UNITY_SHOW_HEX32: printf("0x%08" PRIX64, (UNITY_UINT)v & 0xFFFFFFFFu); break;
    }
}

static void put_real(double v)
{
    if (isnan(v)) {
        fputs("nan", stdout);       /* never "-nan": Unity has no signed NaN */
    } else if (isinf(v)) {
        fputs(v < 0.0 ? "-inf" : "inf", stdout);
    } else {
        printf("%.*g", FLOAT_DIGITS, v);
    }
}

/* "FILE:LINE:TEST:" - the start of every result line. */
static void begin_result(UNITY_LINE_TYPE line)
{
    put_text(UnityRun.file);
    printf(":%lu:", line);
    put_text(UnityRun.test_name);
    putchar(':');
}

/* A failure line up to its reason: "FILE:LINE:TEST:FAIL:". */
static void begin_failure(UNITY_LINE_TYPE line)
{
    begin_result(line);
    fputs("FAIL:", stdout);
}

/* The user's message goes after the reason: ". message". */
static void add_message(const char *msg)
{
    if (msg != NULL) {
        fputs(". ", stdout);
        put_text(msg);
    }
}

static const char *order_words(UnityOrder order)
{
    switch (order) {
    case UNITY_ORDER_GT: return " to be greater than ";
    case UNITY_ORDER_GE: return " to be greater than or equal to ";
    case UNITY_ORDER_LT: return " to be less than ";
    }
    return " ? ";
}

/* ---- leaving a test ------------------------------------------------------------- */

_Noreturn void UnityAbortTest(void)
{
    fflush(stdout);
    if (!UnityRun.in_test) {
        /* An assertion outside RUN_TEST has nowhere to jump to. */
        fputs("\nunity: assertion or TEST_ABORT outside RUN_TEST\n", stdout);
        fflush(stdout);
        exit(EXIT_FAILURE);
    }
    longjmp(UnityRun.bail, 1);
}

/* Mark the running test failed (its line is already printed) and leave it. */
static _Noreturn void fail_and_leave(const char *msg)
{
    add_message(msg);
    UnityRun.failed = 1;
    UnityAbortTest();
}

/* Called first by every check: once a verdict exists, stop quietly. */
static void leave_if_decided(void)
{
    if (UnityRun.failed || UnityRun.ignored) {
        UnityAbortTest();
    }
}

/* ---- running tests -------------------------------------------------------------- */

void UnityBegin(const char *file)
{
    memset(&UnityRun, 0, sizeof UnityRun);
    UnityRun.file = file;
}

/* Count the finished test and print its PASS line if it neither failed nor
 * was ignored (those printed their own line already). */
static void conclude_test(void)
{
    if (UnityRun.ignored) {
        UnityRun.ignores++;
    } else if (UnityRun.failed) {
        UnityRun.failures++;
    } else {
        begin_result(UnityRun.test_line);
        fputs("PASS", stdout);
    }
    putchar('\n');
    fflush(stdout);    /* keep output complete even if a later test crashes */
    UnityRun.failed = 0;
    UnityRun.ignored = 0;
}

void UnityDefaultTestRun(UnityTestFunction fn, const char *name, int line)
{
    UnityRun.test_name = name;
    UnityRun.test_line = (UNITY_LINE_TYPE)line;
    UnityRun.test_fn = fn;
    UnityRun.tests++;
    UnityRun.failed = 0;
    UnityRun.ignored = 0;
    UnityRun.in_test = 1;

    /* No local variable is touched after setjmp, so nothing can be clobbered. */
    if (TEST_PROTECT()) {
        setUp();
        UnityRun.test_fn();
    }
    if (TEST_PROTECT()) {
        tearDown();
    }
    UnityRun.in_test = 0;
    conclude_test();
}

int UnityEnd(void)
{
    printf("\n-----------------------\n");
    printf("%u Tests %u Failures %u Ignored \n",
           UnityRun.tests, UnityRun.failures, UnityRun.ignores);
    puts(UnityRun.failures == 0u ? "OK" : "FAIL");
    fflush(stdout);
    return (int)UnityRun.failures;
}

/* ---- fail / ignore / message ---------------------------------------------------- */

_Noreturn void UnityFail(const char *msg, UNITY_LINE_TYPE line)
{
    leave_if_decided();
    begin_result(line);
    fputs("FAIL", stdout);
    if (msg != NULL) {
        putchar(':');
        if (msg[0] != ' ') {   /* built-in reasons already start with a space */
            putchar(' ');
        }
        put_text(msg);
    }
    UnityRun.failed = 1;
    UnityAbortTest();
}

_Noreturn void UnityIgnore(const char *msg, UNITY_LINE_TYPE line)
{
    leave_if_decided();
    begin_result(line);
    fputs("IGNORE", stdout);
    if (msg != NULL) {
        fputs(": ", stdout);
        put_text(msg);
    }
    UnityRun.ignored = 1;
    UnityAbortTest();
}

void UnityMessage(const char *msg, UNITY_LINE_TYPE line)
{
    begin_result(line);
    fputs("INFO", stdout);
    if (msg != NULL) {
        fputs(": ", stdout);
        put_text(msg);
    }
    putchar('\n');
}

/* ---- integer checks -------------------------------------------------------------- */

void UnityCheckEqualInt(UNITY_INT expected, UNITY_INT actual, UnityShow show,
                        const char *msg, UNITY_LINE_TYPE line)
{
    leave_if_decided();
    if (expected == actual) {
        return;
    }
    begin_failure(line);
    fputs(" Expected ", stdout);
    put_number(expected, show);
    fputs(" Was ", stdout);
    put_number(actual, show);
    fail_and_leave(msg);
}

void UnityCheckOrderInt(UNITY_INT threshold, UNITY_INT actual, UnityOrder order,
                        UNITY_LINE_TYPE line)
{
    int ok = 0;

    leave_if_decided();
    switch (order) {
    case UNITY_ORDER_GT: ok = actual > threshold;  break;
    case UNITY_ORDER_GE: ok = actual >= threshold; break;
    case UNITY_ORDER_LT: ok = actual < threshold;  break;
    }
    if (ok) {
        return;
    }
    begin_failure(line);
    fputs(" Expected ", stdout);
    put_number(actual, UNITY_SHOW_INT);
    fputs(order_words(order), stdout);
    put_number(threshold, UNITY_SHOW_INT);
    fail_and_leave(NULL);
}

/* ---- arrays, memory, strings ------------------------------------------------------ */

/* Shared preamble of the buffer checks.  Returns 1 when the comparison is
 * already decided as a pass (same pointer, or both NULL); fails the test for
 * an empty comparison or a single NULL pointer. */
static int buffers_trivial(const void *expected, const void *actual, UNITY_UINT32 count,
                           const char *msg, UNITY_LINE_TYPE line)
{
    if (count == 0u) {
        begin_failure(line);
        fputs(" You Asked Me To Compare Nothing, Which Was Pointless.", stdout);
        fail_and_leave(msg);
    }
    if (expected == actual) {
        return 1;
    }
    if (expected == NULL || actual == NULL) {
        begin_failure(line);
        fputs(expected == NULL ? " Expected pointer to be NULL" : " Actual pointer was NULL",
              stdout);
        fail_and_leave(msg);
    }
    return 0;
}

void UnityCheckHex8Array(const void *expected, const void *actual,
                         UNITY_UINT32 count, const char *msg, UNITY_LINE_TYPE line)
{
    const unsigned char *e = expected, *a = actual;
    UNITY_UINT32 i;

    leave_if_decided();
    if (buffers_trivial(expected, actual, count, msg, line)) {
        return;
    }
    for (i = 0; i < count; i++) {
        if (e[i] != a[i]) {
            begin_failure(line);
            printf(" Element %" PRIu32 " Expected ", i);
            put_number(e[i], UNITY_SHOW_HEX8);
            fputs(" Was ", stdout);
            put_number(a[i], UNITY_SHOW_HEX8);
            fail_and_leave(msg);
        }
    }
}

void UnityCheckMemory(const void *expected, const void *actual,
                      UNITY_UINT32 length, const char *msg, UNITY_LINE_TYPE line)
{
    const unsigned char *e = expected, *a = actual;
    UNITY_UINT32 i;

    leave_if_decided();
    if (buffers_trivial(expected, actual, length, msg, line)) {
        return;
    }
    for (i = 0; i < length; i++) {
        if (e[i] != a[i]) {
            begin_failure(line);
            printf(" Memory Mismatch. Byte %" PRIu32 " Expected ", i);
            put_number(e[i], UNITY_SHOW_HEX8);
            fputs(" Was ", stdout);
            put_number(a[i], UNITY_SHOW_HEX8);
            fail_and_leave(msg);
        }
    }
}

static void put_quoted_or_null(const char *s)
{
    if (s == NULL) {
        fputs("NULL", stdout);
    } else {
        putchar('\'');
        put_text(s);
        putchar('\'');
    }
}

void UnityCheckString(const char *expected, const char *actual,
                      const char *msg, UNITY_LINE_TYPE line)
{
    int same;

    leave_if_decided();
    if (expected != NULL && actual != NULL) {
        same = strcmp(expected, actual) == 0;
    } else {
        same = expected == actual;   /* two NULLs are equal, one is not */
    }
    if (same) {
        return;
    }
    begin_failure(line);
    fputs(" Expected ", stdout);
    put_quoted_or_null(expected);
    fputs(" Was ", stdout);
    put_quoted_or_null(actual);
    fail_and_leave(msg);
}

/* ---- floating point ---------------------------------------------------------------
 * "Within" as Unity defines it, evaluated in the asserted precision:
 * infinities of the same sign and two NaNs are within any delta; otherwise
 * |actual - expected| must be finite and not above |delta|, which is false
 * as soon as either value is NaN. */
static int float_within(UNITY_FLOAT delta, UNITY_FLOAT expected, UNITY_FLOAT actual)
{
    UNITY_FLOAT diff;
    if (isinf(expected) && isinf(actual) && ((expected < 0.0f) == (actual < 0.0f))) {
        return 1;
    }
    if (isnan(expected) && isnan(actual)) {
        return 1;
    }
    diff = actual - expected;
    diff = diff < 0.0f ? -diff : diff;
    delta = delta < 0.0f ? -delta : delta;
    return !(isnan(diff) || isinf(diff) || diff > delta);
}

/* Failure line shared by float and double checks (values shown as double). */
static _Noreturn void fail_expected_was(double expected, double actual,
                                        const char *msg, UNITY_LINE_TYPE line)
{
    begin_failure(line);
    fputs(" Expected ", stdout);
    put_real(expected);
    fputs(" Was ", stdout);
    put_real(actual);
    fail_and_leave(msg);
}

void UnityCheckFloatWithin(UNITY_FLOAT delta, UNITY_FLOAT expected, UNITY_FLOAT actual,
                           const char *msg, UNITY_LINE_TYPE line)
{
    leave_if_decided();
    if (!float_within(delta, expected, actual)) {
        fail_expected_was((double)expected, (double)actual, msg, line);
    }
}

#ifdef UNITY_INCLUDE_DOUBLE
/* The same rules as float_within(), in double precision. */
static int double_within(UNITY_DOUBLE delta, UNITY_DOUBLE expected, UNITY_DOUBLE actual)
{
    UNITY_DOUBLE diff;
    if (isinf(expected) && isinf(actual) && ((expected < 0.0) == (actual < 0.0))) {
        return 1;
    }
    if (isnan(expected) && isnan(actual)) {
        return 1;
    }
    diff = actual - expected;
    diff = diff < 0.0 ? -diff : diff;
    delta = delta < 0.0 ? -delta : delta;
    return !(isnan(diff) || isinf(diff) || diff > delta);
}

void UnityCheckDoubleWithin(UNITY_DOUBLE delta, UNITY_DOUBLE expected, UNITY_DOUBLE actual,
                            const char *msg, UNITY_LINE_TYPE line)
{
    leave_if_decided();
    if (!double_within(delta, expected, actual)) {
        fail_expected_was(expected, actual, msg, line);
    }
}
#endif /* UNITY_INCLUDE_DOUBLE */
