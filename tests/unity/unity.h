/*
 * unity.h - epac's small, from-scratch implementation of exactly the subset
 * of the ThrowTheSwitch Unity (v2.6/v2.7) test API that epac's tests use.
 *
 * Why: Unity itself is not available on the build machines, yet the tests
 * are written against Unity's API so that `make UNITY_DIR=/path/to/Unity`
 * runs them unchanged under the real thing.  Macro names, argument order,
 * pass/fail semantics and the text output match Unity for the subset below;
 * anything outside it is simply not defined here (a compile error, which is
 * the safe way to notice).  tests/unity_selftest/check-subset.sh keeps this
 * list equal to what tests/test_*.c use: a macro a test starts to need is
 * added here (and to the self-test), one no test uses any more is removed.
 *
 * Covered:
 *   UNITY_BEGIN() UNITY_END() RUN_TEST(fn)      setUp()/tearDown() around each test
 *   TEST_ASSERT_TRUE[_MESSAGE] TEST_ASSERT_FALSE[_MESSAGE]
 *   TEST_ASSERT_NULL TEST_ASSERT_NOT_NULL
 *   TEST_ASSERT_EQUAL_INT[_MESSAGE] TEST_ASSERT_EQUAL_UINT8 TEST_ASSERT_EQUAL_UINT16
 *   TEST_ASSERT_EQUAL_UINT32[_MESSAGE] TEST_ASSERT_EQUAL_UINT64 TEST_ASSERT_EQUAL_HEX32
 *   TEST_ASSERT_GREATER_THAN_INT TEST_ASSERT_LESS_THAN_INT TEST_ASSERT_GREATER_OR_EQUAL_INT
 *   TEST_ASSERT_EQUAL_HEX8_ARRAY TEST_ASSERT_EQUAL_MEMORY[_MESSAGE] TEST_ASSERT_EQUAL_STRING
 *   TEST_ASSERT_FLOAT_WITHIN[_MESSAGE] TEST_ASSERT_DOUBLE_WITHIN[_MESSAGE]
 *   TEST_IGNORE_MESSAGE TEST_MESSAGE
 *
 * Semantics worth knowing (all as in Unity):
 *   - GREATER/LESS take the THRESHOLD FIRST: TEST_ASSERT_GREATER_THAN_INT(5, x)
 *     passes when x > 5.
 *   - Sized integer asserts compare the values cast to that size
 *     (TEST_ASSERT_EQUAL_UINT8 looks at the low 8 bits only).
 *   - *_WITHIN fails if either value is NaN or the difference is infinite;
 *     two NaNs, or two infinities of the same sign, count as equal.
 *   - A failing assertion ends the test at once (setjmp/longjmp); tearDown()
 *     still runs.  Assertions met afterwards in tearDown() end it silently.
 *   - Doubles exist only with UNITY_INCLUDE_DOUBLE, 64-bit integers only with
 *     UNITY_SUPPORT_64 (both set by tests/unity_config.h; 64-bit support also
 *     switches itself on where long or pointers are 64 bits wide); otherwise
 *     the assertion fails "Unity Double Precision Disabled" / "Unity 64-bit
 *     Support Disabled" without evaluating its arguments.
 *
 * Output, one line per test:  FILE:LINE:TEST:PASS | FILE:LINE:TEST:FAIL: why
 * | FILE:LINE:TEST:IGNORE: why, TEST_MESSAGE gives FILE:LINE:TEST:INFO: text,
 * then UNITY_END() prints a dashed line, "N Tests M Failures K Ignored " and
 * OK or FAIL, and returns M (the failure count, used as the exit status).
 */
#ifndef UNITY_FRAMEWORK_H
#define UNITY_FRAMEWORK_H
#define UNITY

#include "unity_internals.h"

/* Supplied by every test program. */
void setUp(void);
void tearDown(void);

/* ---- running ------------------------------------------------------------- */
#define UNITY_BEGIN()  UnityBegin(__FILE__)
#define UNITY_END()    UnityEnd()
#define RUN_TEST(func) UnityDefaultTestRun((func), #func, __LINE__)

/* ---- ignore / message ------------------------------------------------------ */
#define TEST_IGNORE_MESSAGE(message) UnityIgnore((message), UNITY_AT_)
#define TEST_MESSAGE(message)        UnityMessage((message), UNITY_AT_)

/* ---- boolean and pointer --------------------------------------------------- */
/* The condition is only tested for truth, so pointers and any scalar work. */
#define TEST_ASSERT_TRUE(c)                   UNITY_COND_((c), " Expected TRUE Was FALSE")
#define TEST_ASSERT_FALSE(c)                  UNITY_COND_(!(c), " Expected FALSE Was TRUE")
#define TEST_ASSERT_TRUE_MESSAGE(c, message)  UNITY_COND_((c), (message))
#define TEST_ASSERT_FALSE_MESSAGE(c, message) UNITY_COND_(!(c), (message))
#define TEST_ASSERT_NULL(p)                   UNITY_COND_(((p) == NULL), " Expected NULL")
#define TEST_ASSERT_NOT_NULL(p)               UNITY_COND_(((p) != NULL), " Expected Non-NULL")

/* ---- integer equality --------------------------------------------------------
 * Both values are first cast to the asserted width (truncating, as Unity
 * does), then widened to 64 bits for the comparison. */
#define TEST_ASSERT_EQUAL_INT(e, a)               UNITY_EQ_(UNITY_INT,    UNITY_SHOW_INT,   e, a, NULL)
#define TEST_ASSERT_EQUAL_INT_MESSAGE(e, a, m)    UNITY_EQ_(UNITY_INT,    UNITY_SHOW_INT,   e, a, (m))
#define TEST_ASSERT_EQUAL_UINT8(e, a)             UNITY_EQ_(UNITY_UINT8,  UNITY_SHOW_UINT,  e, a, NULL)
#define TEST_ASSERT_EQUAL_UINT16(e, a)            UNITY_EQ_(UNITY_UINT16, UNITY_SHOW_UINT,  e, a, NULL)
#define TEST_ASSERT_EQUAL_UINT32(e, a)            UNITY_EQ_(UNITY_UINT32, UNITY_SHOW_UINT,  e, a, NULL)
#define TEST_ASSERT_EQUAL_UINT32_MESSAGE(e, a, m) UNITY_EQ_(UNITY_UINT32, UNITY_SHOW_UINT,  e, a, (m))
#define TEST_ASSERT_EQUAL_HEX32(e, a)             UNITY_EQ_(UNITY_UINT32, UNITY_SHOW_HEX32, e, a, NULL)
#ifdef UNITY_SUPPORT_64
#define TEST_ASSERT_EQUAL_UINT64(e, a)            UNITY_EQ_(UNITY_UINT64, UNITY_SHOW_UINT,  e, a, NULL)
#else
#define TEST_ASSERT_EQUAL_UINT64(e, a)            UnityFail("Unity 64-bit Support Disabled", UNITY_AT_)
#endif

/* ---- integer order: threshold first, then actual ---------------------------- */
#define TEST_ASSERT_GREATER_THAN_INT(t, a)     UNITY_ORD_(UNITY_ORDER_GT, t, a)
#define TEST_ASSERT_LESS_THAN_INT(t, a)        UNITY_ORD_(UNITY_ORDER_LT, t, a)
#define TEST_ASSERT_GREATER_OR_EQUAL_INT(t, a) UNITY_ORD_(UNITY_ORDER_GE, t, a)

/* ---- arrays, memory, strings --------------------------------------------------
 * A count/length of 0 fails ("compare nothing"); the same pointer (or two
 * NULLs) passes; one NULL fails. */
#define TEST_ASSERT_EQUAL_HEX8_ARRAY(e, a, n) \
    UnityCheckHex8Array((const void *)(e), (const void *)(a), (UNITY_UINT32)(n), NULL, UNITY_AT_)
#define TEST_ASSERT_EQUAL_MEMORY(e, a, len) \
    UnityCheckMemory((const void *)(e), (const void *)(a), (UNITY_UINT32)(len), NULL, UNITY_AT_)
#define TEST_ASSERT_EQUAL_MEMORY_MESSAGE(e, a, len, m) \
    UnityCheckMemory((const void *)(e), (const void *)(a), (UNITY_UINT32)(len), (m), UNITY_AT_)
#define TEST_ASSERT_EQUAL_STRING(e, a) \
    UnityCheckString((const char *)(e), (const char *)(a), NULL, UNITY_AT_)

/* ---- float (single precision, always available) ------------------------------ */
#define TEST_ASSERT_FLOAT_WITHIN(d, e, a) \
    UnityCheckFloatWithin((UNITY_FLOAT)(d), (UNITY_FLOAT)(e), (UNITY_FLOAT)(a), NULL, UNITY_AT_)
#define TEST_ASSERT_FLOAT_WITHIN_MESSAGE(d, e, a, m) \
    UnityCheckFloatWithin((UNITY_FLOAT)(d), (UNITY_FLOAT)(e), (UNITY_FLOAT)(a), (m), UNITY_AT_)

/* ---- double (only with UNITY_INCLUDE_DOUBLE, like Unity) --------------------- */
#ifdef UNITY_INCLUDE_DOUBLE
#define TEST_ASSERT_DOUBLE_WITHIN(d, e, a) \
    UnityCheckDoubleWithin((UNITY_DOUBLE)(d), (UNITY_DOUBLE)(e), (UNITY_DOUBLE)(a), NULL, UNITY_AT_)
#define TEST_ASSERT_DOUBLE_WITHIN_MESSAGE(d, e, a, m) \
    UnityCheckDoubleWithin((UNITY_DOUBLE)(d), (UNITY_DOUBLE)(e), (UNITY_DOUBLE)(a), (m), UNITY_AT_)
#else
/* Unity without double support: the assertion exists but always fails,
 * and its arguments are not evaluated. */
#define TEST_ASSERT_DOUBLE_WITHIN(d, e, a)            UnityFail("Unity Double Precision Disabled", UNITY_AT_)
#define TEST_ASSERT_DOUBLE_WITHIN_MESSAGE(d, e, a, m) UnityFail("Unity Double Precision Disabled", UNITY_AT_)
#endif

#endif /* UNITY_FRAMEWORK_H */
