/*
 * unity_selftest.c - proves that the Unity in use (ours in tests/unity/ or a
 * real one) behaves as the project's tests assume.
 *
 * Every assertion macro of the subset gets a test that must PASS and a test
 * that must FAIL; the names say which (*_must_pass, *_must_fail,
 * *_must_ignore), and tests/unity_selftest/check.sh compares Unity's output
 * with those names and the totals.  So this program is expected to report
 * failures and exit non-zero: that is the point.
 *
 * Besides the verdicts it checks the mechanics:
 *   - a failing assertion ends its test: every must_fail test increments
 *     ran_past_failure after its failing statement, and a later must_pass
 *     test requires the counter still to be 0;
 *   - tearDown() runs after a failure and after an ignore, and setUp() /
 *     tearDown() are balanced around every test;
 *   - TEST_IGNORE_MESSAGE() ends the test too and counts it as ignored.
 * Tests whose name contains "_msg" use a _MESSAGE variant; check.sh requires
 * their FAIL/IGNORE line to contain SELFTEST_MSG.  check.sh also requires a
 * must_pass and a must_fail test for every TEST_ASSERT_* macro the project's
 * tests use, so write each MUST_PASS/MUST_FAIL starting in column 0.
 *
 * Only the macros tests/test_*.c use appear here: that is all our
 * tests/unity/unity.h defines (tests/unity_selftest/check-subset.sh).
 */
#include "unity.h"

#include <limits.h>
#include <stdint.h>

#ifndef UNITY_INCLUDE_DOUBLE
#error "tests/unity_config.h did not reach this file (UNITY_INCLUDE_DOUBLE missing)"
#endif
#ifndef UNITY_SUPPORT_64
#error "Unity has no 64-bit support here (UNITY_SUPPORT_64 missing)"
#endif

#define MSG "SELFTEST_MSG"

/* ---- bookkeeping shared with setUp/tearDown ------------------------------------ */
static int setups, teardowns;
static int ran_past_failure;      /* must stay 0: nothing runs after a failure */
static int tagged_teardown_runs;  /* tearDown calls seen for tagged tests       */
static int tag_this_test;         /* set by a test that wants tearDown counted  */

void setUp(void)
{
    setups++;
    tag_this_test = 0;
}

void tearDown(void)
{
    teardowns++;
    if (tag_this_test) {
        tagged_teardown_runs++;
    }
}

/* A must_pass test: every statement in the body holds. */
#define MUST_PASS(name, ...) \
    static void name##_must_pass(void) { __VA_ARGS__; }
/* A must_fail test: its one failing statement ends the test, so the
 * increment after it must never run. */
#define MUST_FAIL(name, ...) \
    static void name##_must_fail(void) { __VA_ARGS__; ran_past_failure++; }

/* volatile so the compiler cannot fold the values the checks see */
static volatile float  f_nan_v = NAN;
static volatile double d_nan_v = (double)NAN;
#define F_NAN (f_nan_v)
#define D_NAN (d_nan_v)
#define F_INF ((float)INFINITY)

/* ---- boolean ----------------------------------------------------------------------- */
MUST_PASS(assert_true,       TEST_ASSERT_TRUE(7); TEST_ASSERT_TRUE(-1))
MUST_FAIL(assert_true,       TEST_ASSERT_TRUE(0))
MUST_PASS(assert_true_msg,   TEST_ASSERT_TRUE_MESSAGE(1, MSG))
MUST_FAIL(assert_true_msg,   TEST_ASSERT_TRUE_MESSAGE(0, MSG))
MUST_PASS(assert_false,      TEST_ASSERT_FALSE(0); TEST_ASSERT_FALSE(NULL))
MUST_FAIL(assert_false,      TEST_ASSERT_FALSE(1))
MUST_PASS(assert_false_msg,  TEST_ASSERT_FALSE_MESSAGE(0, MSG))
MUST_FAIL(assert_false_msg,  TEST_ASSERT_FALSE_MESSAGE(3, MSG))

/* ---- pointers ------------------------------------------------------------------------ */
static int some_int;
MUST_PASS(null,              TEST_ASSERT_NULL(NULL))
MUST_FAIL(null,              TEST_ASSERT_NULL(&some_int))
MUST_PASS(not_null,          TEST_ASSERT_NOT_NULL(&some_int))
MUST_FAIL(not_null,          TEST_ASSERT_NOT_NULL(NULL))

/* ---- integer equality ------------------------------------------------------------------ */
MUST_PASS(equal_int,         TEST_ASSERT_EQUAL_INT(-3, -3); TEST_ASSERT_EQUAL_INT(INT_MIN, INT_MIN))
MUST_FAIL(equal_int,         TEST_ASSERT_EQUAL_INT(1, 2))
MUST_PASS(equal_int_msg,     TEST_ASSERT_EQUAL_INT_MESSAGE(0, 0, MSG))
MUST_FAIL(equal_int_msg,     TEST_ASSERT_EQUAL_INT_MESSAGE(-1, 1, MSG))
/* sized asserts look at the low bits only, as in Unity */
MUST_PASS(equal_uint8,       TEST_ASSERT_EQUAL_UINT8(200, (uint8_t)200);
                             TEST_ASSERT_EQUAL_UINT8(0x1FF, UINT8_MAX))
MUST_FAIL(equal_uint8,       TEST_ASSERT_EQUAL_UINT8(200, 201))
MUST_PASS(equal_uint16,      TEST_ASSERT_EQUAL_UINT16(65535u, UINT16_MAX);
                             TEST_ASSERT_EQUAL_UINT16(0x10000, 0))
MUST_FAIL(equal_uint16,      TEST_ASSERT_EQUAL_UINT16(0x1234, 0x1235))
MUST_PASS(equal_uint32,      TEST_ASSERT_EQUAL_UINT32(UINT32_MAX, 0xFFFFFFFFu))
MUST_FAIL(equal_uint32,      TEST_ASSERT_EQUAL_UINT32(0x80000000u, 0))
MUST_PASS(equal_uint32_msg,  TEST_ASSERT_EQUAL_UINT32_MESSAGE(9, 9, MSG))
MUST_FAIL(equal_uint32_msg,  TEST_ASSERT_EQUAL_UINT32_MESSAGE(3, 4, MSG))
MUST_PASS(equal_uint64,      TEST_ASSERT_EQUAL_UINT64(UINT64_MAX, UINT64_C(0xFFFFFFFFFFFFFFFF));
                             TEST_ASSERT_EQUAL_UINT64(UINT64_C(1) << 40, UINT64_C(1) << 40))
/* differs only above bit 31: catches a 32-bit truncation */
MUST_FAIL(equal_uint64,      TEST_ASSERT_EQUAL_UINT64(UINT64_C(1) << 40, 0))
MUST_PASS(equal_hex32,       TEST_ASSERT_EQUAL_HEX32(0xDEADBEEFu, 0xDEADBEEFu))
MUST_FAIL(equal_hex32,       TEST_ASSERT_EQUAL_HEX32(0x12345678u, 0x12345679u))

/* ---- integer order: (threshold, actual) ------------------------------------------------
 * The pass cases only hold with the threshold first, and only when compared
 * signed. */
MUST_PASS(greater_than_int,        TEST_ASSERT_GREATER_THAN_INT(5, 6);
                                   TEST_ASSERT_GREATER_THAN_INT(-10, -9))
MUST_FAIL(greater_than_int,        TEST_ASSERT_GREATER_THAN_INT(5, 5))
MUST_PASS(less_than_int,           TEST_ASSERT_LESS_THAN_INT(5, 4);
                                   TEST_ASSERT_LESS_THAN_INT(0, -1))
MUST_FAIL(less_than_int,           TEST_ASSERT_LESS_THAN_INT(5, 5))
MUST_PASS(greater_or_equal_int,    TEST_ASSERT_GREATER_OR_EQUAL_INT(5, 5);
                                   TEST_ASSERT_GREATER_OR_EQUAL_INT(-1, 0))
MUST_FAIL(greater_or_equal_int,    TEST_ASSERT_GREATER_OR_EQUAL_INT(0, -1))

/* ---- arrays, memory, strings -------------------------------------------------------------- */
static const uint8_t bytes_a[4] = {0x01, 0x02, 0x03, 0x04};
static const uint8_t bytes_b[4] = {0x01, 0x02, 0x03, 0x04};   /* same content, other storage */
static const uint8_t bytes_c[4] = {0x01, 0x02, 0x03, 0x05};   /* last byte differs */
static const char str_abc[] = "abc";
static const char str_abc2[] = "abc";

MUST_PASS(equal_hex8_array,     TEST_ASSERT_EQUAL_HEX8_ARRAY(bytes_a, bytes_b, 4);
                                TEST_ASSERT_EQUAL_HEX8_ARRAY(bytes_a, bytes_c, 3))
MUST_FAIL(equal_hex8_array,     TEST_ASSERT_EQUAL_HEX8_ARRAY(bytes_a, bytes_c, 4))
MUST_FAIL(equal_hex8_array_empty, TEST_ASSERT_EQUAL_HEX8_ARRAY(bytes_a, bytes_b, 0))
MUST_PASS(equal_memory,         TEST_ASSERT_EQUAL_MEMORY(bytes_a, bytes_b, sizeof bytes_a);
                                TEST_ASSERT_EQUAL_MEMORY(bytes_a, bytes_c, 3))
MUST_FAIL(equal_memory,         TEST_ASSERT_EQUAL_MEMORY(bytes_a, bytes_c, sizeof bytes_a))
MUST_FAIL(equal_memory_null,    TEST_ASSERT_EQUAL_MEMORY(bytes_a, NULL, 4))
MUST_PASS(equal_memory_msg,     TEST_ASSERT_EQUAL_MEMORY_MESSAGE(bytes_a, bytes_b, 4, MSG))
MUST_FAIL(equal_memory_msg,     TEST_ASSERT_EQUAL_MEMORY_MESSAGE(bytes_a, bytes_c, 4, MSG))
MUST_PASS(equal_string,         TEST_ASSERT_EQUAL_STRING(str_abc, str_abc2);
                                TEST_ASSERT_EQUAL_STRING(NULL, NULL);
                                TEST_ASSERT_EQUAL_STRING("", ""))
MUST_FAIL(equal_string,         TEST_ASSERT_EQUAL_STRING("abc", "abd"))
MUST_FAIL(equal_string_prefix,  TEST_ASSERT_EQUAL_STRING("abc", "ab"))
MUST_FAIL(equal_string_null,    TEST_ASSERT_EQUAL_STRING(NULL, "abc"))

/* ---- float ---------------------------------------------------------------------------------- */
MUST_PASS(float_within,         TEST_ASSERT_FLOAT_WITHIN(0.01f, 1.0f, 1.005f);
                                TEST_ASSERT_FLOAT_WITHIN(0.01f, 1.0f, 0.995f);
                                TEST_ASSERT_FLOAT_WITHIN(0.01f, F_INF, F_INF);
                                TEST_ASSERT_FLOAT_WITHIN(0.01f, F_NAN, F_NAN))
MUST_FAIL(float_within,         TEST_ASSERT_FLOAT_WITHIN(0.01f, 1.0f, 1.02f))
MUST_FAIL(float_within_nan_actual,   TEST_ASSERT_FLOAT_WITHIN(1.0f, 0.0f, F_NAN))
MUST_FAIL(float_within_nan_expected, TEST_ASSERT_FLOAT_WITHIN(1.0f, F_NAN, 0.0f))
MUST_FAIL(float_within_inf_actual,   TEST_ASSERT_FLOAT_WITHIN(1.0f, 0.0f, F_INF))
MUST_PASS(float_within_msg,     TEST_ASSERT_FLOAT_WITHIN_MESSAGE(0.5f, -2.0f, -2.25f, MSG))
MUST_FAIL(float_within_msg,     TEST_ASSERT_FLOAT_WITHIN_MESSAGE(0.1f, 0.0f, 0.2f, MSG))
MUST_FAIL(float_within_msg_nan, TEST_ASSERT_FLOAT_WITHIN_MESSAGE(1.0f, 0.0f, F_NAN, MSG))

/* ---- double --------------------------------------------------------------------------------- */
MUST_PASS(double_within,        TEST_ASSERT_DOUBLE_WITHIN(1e-9, 1.0, 1.0 + 5e-10);
                                TEST_ASSERT_DOUBLE_WITHIN(1e-9, D_NAN, D_NAN))
/* 1e-9 apart with tolerance 1e-12: only fails if evaluated in double */
MUST_FAIL(double_within,        TEST_ASSERT_DOUBLE_WITHIN(1e-12, 1.0, 1.0 + 1e-9))
MUST_FAIL(double_within_nan_actual,   TEST_ASSERT_DOUBLE_WITHIN(1.0, 0.0, D_NAN))
MUST_FAIL(double_within_nan_expected, TEST_ASSERT_DOUBLE_WITHIN(1.0, D_NAN, 0.0))
MUST_PASS(double_within_msg,    TEST_ASSERT_DOUBLE_WITHIN_MESSAGE(0.5, -2.0, -2.25, MSG))
MUST_FAIL(double_within_msg,    TEST_ASSERT_DOUBLE_WITHIN_MESSAGE(0.1, 0.0, 0.2, MSG))
MUST_FAIL(double_within_msg_nan, TEST_ASSERT_DOUBLE_WITHIN_MESSAGE(1.0, 0.0, D_NAN, MSG))

/* ---- ignore / message / mechanics ------------------------------------------------------------ */
/* The first failure decides; the second assertion must not run or print. */
MUST_FAIL(second_assert_skipped, TEST_ASSERT_EQUAL_INT(1, 2); TEST_ASSERT_EQUAL_INT(3, 4))
MUST_PASS(message,              TEST_MESSAGE("selftest info line"))

static void ignore_msg_must_ignore(void)
{
    tag_this_test = 1;            /* tearDown must still run */
    TEST_IGNORE_MESSAGE(MSG);
    TEST_ASSERT_TRUE_MESSAGE(0, "ran past TEST_IGNORE_MESSAGE");
}

static void fail_with_teardown_must_fail(void)
{
    tag_this_test = 1;            /* tearDown must still run */
    TEST_ASSERT_TRUE_MESSAGE(0, "intended failure before tearDown");
    ran_past_failure++;
}

/* ---- mechanics, checked after the tests above ran ---------------------------------------- */
MUST_PASS(nothing_ran_after_failure,
          TEST_ASSERT_EQUAL_INT_MESSAGE(0, ran_past_failure, "code after a failed assertion ran"))
MUST_PASS(teardown_ran_after_fail_and_ignore,
          TEST_ASSERT_EQUAL_INT_MESSAGE(2, tagged_teardown_runs, "tearDown skipped after FAIL/IGNORE"))
/* Every earlier test had setUp and tearDown; this one so far only setUp. */
MUST_PASS(setup_teardown_balanced,
          TEST_ASSERT_EQUAL_INT_MESSAGE(setups - 1, teardowns, "setUp/tearDown unbalanced"))

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(assert_true_must_pass);
    RUN_TEST(assert_true_must_fail);
    RUN_TEST(assert_true_msg_must_pass);
    RUN_TEST(assert_true_msg_must_fail);
    RUN_TEST(assert_false_must_pass);
    RUN_TEST(assert_false_must_fail);
    RUN_TEST(assert_false_msg_must_pass);
    RUN_TEST(assert_false_msg_must_fail);
    RUN_TEST(null_must_pass);
    RUN_TEST(null_must_fail);
    RUN_TEST(not_null_must_pass);
    RUN_TEST(not_null_must_fail);
    RUN_TEST(equal_int_must_pass);
    RUN_TEST(equal_int_must_fail);
    RUN_TEST(equal_int_msg_must_pass);
    RUN_TEST(equal_int_msg_must_fail);
    RUN_TEST(equal_uint8_must_pass);
    RUN_TEST(equal_uint8_must_fail);
    RUN_TEST(equal_uint16_must_pass);
    RUN_TEST(equal_uint16_must_fail);
    RUN_TEST(equal_uint32_must_pass);
    RUN_TEST(equal_uint32_must_fail);
    RUN_TEST(equal_uint32_msg_must_pass);
    RUN_TEST(equal_uint32_msg_must_fail);
    RUN_TEST(equal_uint64_must_pass);
    RUN_TEST(equal_uint64_must_fail);
    RUN_TEST(equal_hex32_must_pass);
    RUN_TEST(equal_hex32_must_fail);
    RUN_TEST(greater_than_int_must_pass);
    RUN_TEST(greater_than_int_must_fail);
    RUN_TEST(less_than_int_must_pass);
    RUN_TEST(less_than_int_must_fail);
    RUN_TEST(greater_or_equal_int_must_pass);
    RUN_TEST(greater_or_equal_int_must_fail);
    RUN_TEST(equal_hex8_array_must_pass);
    RUN_TEST(equal_hex8_array_must_fail);
    RUN_TEST(equal_hex8_array_empty_must_fail);
    RUN_TEST(equal_memory_must_pass);
    RUN_TEST(equal_memory_must_fail);
    RUN_TEST(equal_memory_null_must_fail);
    RUN_TEST(equal_memory_msg_must_pass);
    RUN_TEST(equal_memory_msg_must_fail);
    RUN_TEST(equal_string_must_pass);
    RUN_TEST(equal_string_must_fail);
    RUN_TEST(equal_string_prefix_must_fail);
    RUN_TEST(equal_string_null_must_fail);
    RUN_TEST(float_within_must_pass);
    RUN_TEST(float_within_must_fail);
    RUN_TEST(float_within_nan_actual_must_fail);
    RUN_TEST(float_within_nan_expected_must_fail);
    RUN_TEST(float_within_inf_actual_must_fail);
    RUN_TEST(float_within_msg_must_pass);
    RUN_TEST(float_within_msg_must_fail);
    RUN_TEST(float_within_msg_nan_must_fail);
    RUN_TEST(double_within_must_pass);
    RUN_TEST(double_within_must_fail);
    RUN_TEST(double_within_nan_actual_must_fail);
    RUN_TEST(double_within_nan_expected_must_fail);
    RUN_TEST(double_within_msg_must_pass);
    RUN_TEST(double_within_msg_must_fail);
    RUN_TEST(double_within_msg_nan_must_fail);
    RUN_TEST(second_assert_skipped_must_fail);
    RUN_TEST(message_must_pass);
    RUN_TEST(ignore_msg_must_ignore);
    RUN_TEST(fail_with_teardown_must_fail);
    RUN_TEST(nothing_ran_after_failure_must_pass);
    RUN_TEST(teardown_ran_after_fail_and_ignore_must_pass);
    RUN_TEST(setup_teardown_balanced_must_pass);
    return UNITY_END();
}
