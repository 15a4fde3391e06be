/*
 * unity.h - epac's small, from-scratch implementation of a subset of the
 * ThrowTheSwitch Unity (v2.6/v2.7) test API.
 *
 * Why: Unity itself is not available on the build machines, yet the tests
 * are written against Unity's API so that `make UNITY_DIR=/path/to/Unity`
 * runs them unchanged under the real thing.  Macro names, argument order,
 * pass/fail semantics and the text output match Unity for the subset below;
 * anything outside it is simply not defined here (a compile error, which is
 * the safe way to notice).
 *
 * Covered:
 *   UNITY_BEGIN() UNITY_END() RUN_TEST(fn)      setUp()/tearDown() around each test
 *   TEST_ASSERT[_TRUE|_FALSE][_MESSAGE]  TEST_ASSERT_[NOT_]NULL[_MESSAGE]
 *   TEST_ASSERT_EQUAL_{INT,INT32,UINT8,UINT16,UINT32,UINT64,HEX8,HEX32}[_MESSAGE]
 *   TEST_ASSERT_{GREATER_THAN,LESS_THAN,GREATER_OR_EQUAL,LESS_OR_EQUAL}_{INT,UINT32}[_MESSAGE]
 *   TEST_ASSERT_EQUAL_HEX8_ARRAY, TEST_ASSERT_EQUAL_MEMORY, TEST_ASSERT_EQUAL_STRING [_MESSAGE]
 *   TEST_ASSERT_{FLOAT,DOUBLE}_WITHIN[_MESSAGE]
 *   TEST_ASSERT_{GREATER_THAN,LESS_THAN,GREATER_OR_EQUAL,LESS_OR_EQUAL}_{FLOAT,DOUBLE}[_MESSAGE]
 *   TEST_ASSERT_FLOAT_IS_NAN, TEST_ASSERT_FLOAT_IS_NOT_NAN, TEST_ASSERT_DOUBLE_IS_NAN [_MESSAGE]
 *   TEST_FAIL[_MESSAGE] TEST_IGNORE[_MESSAGE] TEST_MESSAGE TEST_PASS
 *
 * Semantics worth knowing (all as in Unity):
 *   - GREATER/LESS take the THRESHOLD FIRST: TEST_ASSERT_GREATER_THAN_INT(5, x)
 *     passes when x > 5.
 *   - Sized integer asserts compare the values cast to that size
 *     (TEST_ASSERT_EQUAL_UINT8 looks at the low 8 bits only).
 *   - *_WITHIN fails if either value is NaN or the difference is infinite;
 *     two NaNs, or two infinities of the same sign, count as equal.
 *   - *_OR_EQUAL_FLOAT/DOUBLE accept "equal" within a relative
 *     UNITY_FLOAT_PRECISION / UNITY_DOUBLE_PRECISION of the threshold.
 *   - A failing assertion ends the test at once (setjmp/longjmp); tearDown()
 *     still runs.  Assertions met afterwards in tearDown() end it silently.
 *   - Doubles exist only with UNITY_INCLUDE_DOUBLE (tests/unity_config.h);
 *     otherwise every double assert fails "Unity Double Precision Disabled".
 *
 * Output, one line per test:  FILE:LINE:TEST:PASS | FILE:LINE:TEST:FAIL: why
 * | FILE:LINE:TEST:IGNORE[: why], TEST_MESSAGE gives FILE:LINE:TEST:INFO: text,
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

/* Line of the macro's use site, as the type the checks take. */
#define UNITY_AT_ ((UNITY_LINE_TYPE)(__LINE__))

/* ---- running ------------------------------------------------------------- */
#define UNITY_BEGIN()  UnityBegin(__FILE__)
#define UNITY_END()    UnityEnd()
#define RUN_TEST(func) UnityDefaultTestRun((func), #func, __LINE__)

/* ---- fail / ignore / message / pass --------------------------------------- */
#define TEST_FAIL_MESSAGE(message)   UnityFail((message), UNITY_AT_)
#define TEST_FAIL()                  UnityFail(NULL, UNITY_AT_)
#define TEST_IGNORE_MESSAGE(message) UnityIgnore((message), UNITY_AT_)
#define TEST_IGNORE()                UnityIgnore(NULL, UNITY_AT_)
#define TEST_MESSAGE(message)        UnityMessage((message), UNITY_AT_)
#define TEST_PASS()                  TEST_ABORT()   /* leave now; verdict stays PASS */

/* ---- boolean and pointer --------------------------------------------------- */
/* The condition is only tested for truth, so pointers and any scalar work. */
#define UNITY_COND_(cond, message) \
    do { if (cond) { } else { UnityFail((message), UNITY_AT_); } } while (0)

#define TEST_ASSERT(c)                        UNITY_COND_((c), " Expression Evaluated To FALSE")
#define TEST_ASSERT_TRUE(c)                   UNITY_COND_((c), " Expected TRUE Was FALSE")
#define TEST_ASSERT_FALSE(c)                  UNITY_COND_(!(c), " Expected FALSE Was TRUE")
#define TEST_ASSERT_NULL(p)                   UNITY_COND_(((p) == NULL), " Expected NULL")
#define TEST_ASSERT_NOT_NULL(p)               UNITY_COND_(((p) != NULL), " Expected Non-NULL")
#define TEST_ASSERT_MESSAGE(c, message)       UNITY_COND_((c), (message))
#define TEST_ASSERT_TRUE_MESSAGE(c, message)  UNITY_COND_((c), (message))
#define TEST_ASSERT_FALSE_MESSAGE(c, message) UNITY_COND_(!(c), (message))
#define TEST_ASSERT_NULL_MESSAGE(p, message)     UNITY_COND_(((p) == NULL), (message))
#define TEST_ASSERT_NOT_NULL_MESSAGE(p, message) UNITY_COND_(((p) != NULL), (message))

/* ---- integer equality --------------------------------------------------------
 * Both values are first cast to the asserted width (truncating, as Unity
 * does), then widened to 64 bits for the comparison. */
#define UNITY_EQ_(width, show, e, a, message) \
    UnityCheckEqualInt((UNITY_INT)(width)(e), (UNITY_INT)(width)(a), (show), (message), UNITY_AT_)

#define TEST_ASSERT_EQUAL_INT(e, a)    UNITY_EQ_(UNITY_INT,    UNITY_SHOW_INT,   e, a, NULL)
#define TEST_ASSERT_EQUAL_INT32(e, a)  UNITY_EQ_(UNITY_INT32,  UNITY_SHOW_INT,   e, a, NULL)
#define TEST_ASSERT_EQUAL_UINT8(e, a)  UNITY_EQ_(UNITY_UINT8,  UNITY_SHOW_UINT,  e, a, NULL)
#define TEST_ASSERT_EQUAL_UINT16(e, a) UNITY_EQ_(UNITY_UINT16, UNITY_SHOW_UINT,  e, a, NULL)
#define TEST_ASSERT_EQUAL_UINT32(e, a) UNITY_EQ_(UNITY_UINT32, UNITY_SHOW_UINT,  e, a, NULL)
#define TEST_ASSERT_EQUAL_UINT64(e, a) UNITY_EQ_(UNITY_UINT64, UNITY_SHOW_UINT,  e, a, NULL)
#define TEST_ASSERT_EQUAL_HEX8(e, a)   UNITY_EQ_(UNITY_UINT8,  UNITY_SHOW_HEX8,  e, a, NULL)
#define TEST_ASSERT_EQUAL_HEX32(e, a)  UNITY_EQ_(UNITY_UINT32, UNITY_SHOW_HEX32, e, a, NULL)

#define TEST_ASSERT_EQUAL_INT_MESSAGE(e, a, m)    UNITY_EQ_(UNITY_INT,    UNITY_SHOW_INT,   e, a, (m))
#define TEST_ASSERT_EQUAL_INT32_MESSAGE(e, a, m)  UNITY_EQ_(UNITY_INT32,  UNITY_SHOW_INT,   e, a, (m))
#define TEST_ASSERT_EQUAL_UINT8_MESSAGE(e, a, m)  UNITY_EQ_(UNITY_UINT8,  UNITY_SHOW_UINT,  e, a, (m))
#define TEST_ASSERT_EQUAL_UINT16_MESSAGE(e, a, m) UNITY_EQ_(UNITY_UINT16, UNITY_SHOW_UINT,  e, a, (m))
#define TEST_ASSERT_EQUAL_UINT32_MESSAGE(e, a, m) UNITY_EQ_(UNITY_UINT32, UNITY_SHOW_UINT,  e, a, (m))
#define TEST_ASSERT_EQUAL_UINT64_MESSAGE(e, a, m) UNITY_EQ_(UNITY_UINT64, UNITY_SHOW_UINT,  e, a, (m))
#define TEST_ASSERT_EQUAL_HEX8_MESSAGE(e, a, m)   UNITY_EQ_(UNITY_UINT8,  UNITY_SHOW_HEX8,  e, a, (m))
#define TEST_ASSERT_EQUAL_HEX32_MESSAGE(e, a, m)  UNITY_EQ_(UNITY_UINT32, UNITY_SHOW_HEX32, e, a, (m))

/* ---- integer order: threshold first, then actual ---------------------------- */
#define UNITY_ORD_(width, show, order, t, a, message) \
    UnityCheckOrder((UNITY_INT)(width)(t), (UNITY_INT)(width)(a), (order), (show), (message), UNITY_AT_)

#define TEST_ASSERT_GREATER_THAN_INT(t, a)        UNITY_ORD_(UNITY_INT, UNITY_SHOW_INT, UNITY_ORDER_GT, t, a, NULL)
#define TEST_ASSERT_LESS_THAN_INT(t, a)           UNITY_ORD_(UNITY_INT, UNITY_SHOW_INT, UNITY_ORDER_LT, t, a, NULL)
#define TEST_ASSERT_GREATER_OR_EQUAL_INT(t, a)    UNITY_ORD_(UNITY_INT, UNITY_SHOW_INT, UNITY_ORDER_GE, t, a, NULL)
#define TEST_ASSERT_LESS_OR_EQUAL_INT(t, a)       UNITY_ORD_(UNITY_INT, UNITY_SHOW_INT, UNITY_ORDER_LE, t, a, NULL)
#define TEST_ASSERT_GREATER_THAN_UINT32(t, a)     UNITY_ORD_(UNITY_UINT32, UNITY_SHOW_UINT, UNITY_ORDER_GT, t, a, NULL)
#define TEST_ASSERT_LESS_THAN_UINT32(t, a)        UNITY_ORD_(UNITY_UINT32, UNITY_SHOW_UINT, UNITY_ORDER_LT, t, a, NULL)
#define TEST_ASSERT_GREATER_OR_EQUAL_UINT32(t, a) UNITY_ORD_(UNITY_UINT32, UNITY_SHOW_UINT, UNITY_ORDER_GE, t, a, NULL)
#define TEST_ASSERT_LESS_OR_EQUAL_UINT32(t, a)    UNITY_ORD_(UNITY_UINT32, UNITY_SHOW_UINT, UNITY_ORDER_LE, t, a, NULL)

#define TEST_ASSERT_GREATER_THAN_INT_MESSAGE(t, a, m)        UNITY_ORD_(UNITY_INT, UNITY_SHOW_INT, UNITY_ORDER_GT, t, a, (m))
#define TEST_ASSERT_LESS_THAN_INT_MESSAGE(t, a, m)           UNITY_ORD_(UNITY_INT, UNITY_SHOW_INT, UNITY_ORDER_LT, t, a, (m))
#define TEST_ASSERT_GREATER_OR_EQUAL_INT_MESSAGE(t, a, m)    UNITY_ORD_(UNITY_INT, UNITY_SHOW_INT, UNITY_ORDER_GE, t, a, (m))
#define TEST_ASSERT_LESS_OR_EQUAL_INT_MESSAGE(t, a, m)       UNITY_ORD_(UNITY_INT, UNITY_SHOW_INT, UNITY_ORDER_LE, t, a, (m))
#define TEST_ASSERT_GREATER_THAN_UINT32_MESSAGE(t, a, m)     UNITY_ORD_(UNITY_UINT32, UNITY_SHOW_UINT, UNITY_ORDER_GT, t, a, (m))
#define TEST_ASSERT_LESS_THAN_UINT32_MESSAGE(t, a, m)        UNITY_ORD_(UNITY_UINT32, UNITY_SHOW_UINT, UNITY_ORDER_LT, t, a, (m))
#define TEST_ASSERT_GREATER_OR_EQUAL_UINT32_MESSAGE(t, a, m) UNITY_ORD_(UNITY_UINT32, UNITY_SHOW_UINT, UNITY_ORDER_GE, t, a, (m))
#define TEST_ASSERT_LESS_OR_EQUAL_UINT32_MESSAGE(t, a, m)    UNITY_ORD_(UNITY_UINT32, UNITY_SHOW_UINT, UNITY_ORDER_LE, t, a, (m))

/* ---- arrays, memory, strings --------------------------------------------------
 * A count/length of 0 fails ("compare nothing"); the same pointer (or two
 * NULLs) passes; one NULL fails. */
#define TEST_ASSERT_EQUAL_HEX8_ARRAY(e, a, n) \
    UnityCheckHex8Array((const void *)(e), (const void *)(a), (UNITY_UINT32)(n), NULL, UNITY_AT_)
#define TEST_ASSERT_EQUAL_HEX8_ARRAY_MESSAGE(e, a, n, m) \
    UnityCheckHex8Array((const void *)(e), (const void *)(a), (UNITY_UINT32)(n), (m), UNITY_AT_)
#define TEST_ASSERT_EQUAL_MEMORY(e, a, len) \
    UnityCheckMemory((const void *)(e), (const void *)(a), (UNITY_UINT32)(len), NULL, UNITY_AT_)
#define TEST_ASSERT_EQUAL_MEMORY_MESSAGE(e, a, len, m) \
    UnityCheckMemory((const void *)(e), (const void *)(a), (UNITY_UINT32)(len), (m), UNITY_AT_)
#define TEST_ASSERT_EQUAL_STRING(e, a) \
    UnityCheckString((const char *)(e), (const char *)(a), NULL, UNITY_AT_)
#define TEST_ASSERT_EQUAL_STRING_MESSAGE(e, a, m) \
    UnityCheckString((const char *)(e), (const char *)(a), (m), UNITY_AT_)

/* ---- float (single precision, always available) ------------------------------ */
#define TEST_ASSERT_FLOAT_WITHIN(d, e, a) \
    UnityCheckFloatWithin((UNITY_FLOAT)(d), (UNITY_FLOAT)(e), (UNITY_FLOAT)(a), NULL, UNITY_AT_)
#define TEST_ASSERT_FLOAT_WITHIN_MESSAGE(d, e, a, m) \
    UnityCheckFloatWithin((UNITY_FLOAT)(d), (UNITY_FLOAT)(e), (UNITY_FLOAT)(a), (m), UNITY_AT_)

#define UNITY_FORD_(order, t, a, message) \
    UnityCheckFloatOrder((UNITY_FLOAT)(t), (UNITY_FLOAT)(a), (order), (message), UNITY_AT_)
#define TEST_ASSERT_GREATER_THAN_FLOAT(t, a)     UNITY_FORD_(UNITY_ORDER_GT, t, a, NULL)
#define TEST_ASSERT_LESS_THAN_FLOAT(t, a)        UNITY_FORD_(UNITY_ORDER_LT, t, a, NULL)
#define TEST_ASSERT_GREATER_OR_EQUAL_FLOAT(t, a) UNITY_FORD_(UNITY_ORDER_GE, t, a, NULL)
#define TEST_ASSERT_LESS_OR_EQUAL_FLOAT(t, a)    UNITY_FORD_(UNITY_ORDER_LE, t, a, NULL)
#define TEST_ASSERT_GREATER_THAN_FLOAT_MESSAGE(t, a, m)     UNITY_FORD_(UNITY_ORDER_GT, t, a, (m))
#define TEST_ASSERT_LESS_THAN_FLOAT_MESSAGE(t, a, m)        UNITY_FORD_(UNITY_ORDER_LT, t, a, (m))
#define TEST_ASSERT_GREATER_OR_EQUAL_FLOAT_MESSAGE(t, a, m) UNITY_FORD_(UNITY_ORDER_GE, t, a, (m))
#define TEST_ASSERT_LESS_OR_EQUAL_FLOAT_MESSAGE(t, a, m)    UNITY_FORD_(UNITY_ORDER_LE, t, a, (m))

#define TEST_ASSERT_FLOAT_IS_NAN(a)                UnityCheckFloatNan((UNITY_FLOAT)(a), 1, NULL, UNITY_AT_)
#define TEST_ASSERT_FLOAT_IS_NOT_NAN(a)            UnityCheckFloatNan((UNITY_FLOAT)(a), 0, NULL, UNITY_AT_)
#define TEST_ASSERT_FLOAT_IS_NAN_MESSAGE(a, m)     UnityCheckFloatNan((UNITY_FLOAT)(a), 1, (m), UNITY_AT_)
#define TEST_ASSERT_FLOAT_IS_NOT_NAN_MESSAGE(a, m) UnityCheckFloatNan((UNITY_FLOAT)(a), 0, (m), UNITY_AT_)

/* ---- double (only with UNITY_INCLUDE_DOUBLE, like Unity) --------------------- */
#ifdef UNITY_INCLUDE_DOUBLE
#define TEST_ASSERT_DOUBLE_WITHIN(d, e, a) \
    UnityCheckDoubleWithin((UNITY_DOUBLE)(d), (UNITY_DOUBLE)(e), (UNITY_DOUBLE)(a), NULL, UNITY_AT_)
#define TEST_ASSERT_DOUBLE_WITHIN_MESSAGE(d, e, a, m) \
    UnityCheckDoubleWithin((UNITY_DOUBLE)(d), (UNITY_DOUBLE)(e), (UNITY_DOUBLE)(a), (m), UNITY_AT_)
#define UNITY_DORD_(order, t, a, message) \
    UnityCheckDoubleOrder((UNITY_DOUBLE)(t), (UNITY_DOUBLE)(a), (order), (message), UNITY_AT_)
#define TEST_ASSERT_DOUBLE_IS_NAN(a)            UnityCheckDoubleNan((UNITY_DOUBLE)(a), 1, NULL, UNITY_AT_)
#define TEST_ASSERT_DOUBLE_IS_NAN_MESSAGE(a, m) UnityCheckDoubleNan((UNITY_DOUBLE)(a), 1, (m), UNITY_AT_)
#else
/* Unity without double support: the assertion exists but always fails,
 * and its arguments are not evaluated. */
#define UNITY_NO_DOUBLE_ UnityFail("Unity Double Precision Disabled", UNITY_AT_)
#define TEST_ASSERT_DOUBLE_WITHIN(d, e, a)            UNITY_NO_DOUBLE_
#define TEST_ASSERT_DOUBLE_WITHIN_MESSAGE(d, e, a, m) UNITY_NO_DOUBLE_
#define UNITY_DORD_(order, t, a, message)             UNITY_NO_DOUBLE_
#define TEST_ASSERT_DOUBLE_IS_NAN(a)                  UNITY_NO_DOUBLE_
#define TEST_ASSERT_DOUBLE_IS_NAN_MESSAGE(a, m)       UNITY_NO_DOUBLE_
#endif
#define TEST_ASSERT_GREATER_THAN_DOUBLE(t, a)     UNITY_DORD_(UNITY_ORDER_GT, t, a, NULL)
#define TEST_ASSERT_LESS_THAN_DOUBLE(t, a)        UNITY_DORD_(UNITY_ORDER_LT, t, a, NULL)
#define TEST_ASSERT_GREATER_OR_EQUAL_DOUBLE(t, a) UNITY_DORD_(UNITY_ORDER_GE, t, a, NULL)
#define TEST_ASSERT_LESS_OR_EQUAL_DOUBLE(t, a)    UNITY_DORD_(UNITY_ORDER_LE, t, a, NULL)
#define TEST_ASSERT_GREATER_THAN_DOUBLE_MESSAGE(t, a, m)     UNITY_DORD_(UNITY_ORDER_GT, t, a, (m))
#define TEST_ASSERT_LESS_THAN_DOUBLE_MESSAGE(t, a, m)        UNITY_DORD_(UNITY_ORDER_LT, t, a, (m))
#define TEST_ASSERT_GREATER_OR_EQUAL_DOUBLE_MESSAGE(t, a, m) UNITY_DORD_(UNITY_ORDER_GE, t, a, (m))
#define TEST_ASSERT_LESS_OR_EQUAL_DOUBLE_MESSAGE(t, a, m)    UNITY_DORD_(UNITY_ORDER_LE, t, a, (m))

#endif /* UNITY_FRAMEWORK_H */
