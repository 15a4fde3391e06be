/*
 * unity_internals.h - support layer of epac's small Unity-compatible test
 * framework (see unity.h for the public macros and what is covered).
 *
 * Written from scratch for this project; it only mirrors the public API and
 * the output format of ThrowTheSwitch Unity (v2.6/v2.7), so a test file
 * builds and behaves the same with this file set or with a real Unity.
 * Nothing here is meant to be used by tests directly except the types.
 */
#ifndef UNITY_INTERNALS_H
#define UNITY_INTERNALS_H

/* Same convention as Unity: the project configuration comes first. */
#ifdef UNITY_INCLUDE_CONFIG_H
#include "unity_config.h"
#endif

/* Real Unity pulls these in as well; tests may rely on them (NAN, int types). */
#include <limits.h>
#include <math.h>
#include <setjmp.h>
#include <stddef.h>
#include <stdint.h>

/* ---- value types (names as in Unity) ------------------------------------ */
/* Every integer is carried as 64 bits, so 64-bit support is always present. */
typedef int64_t  UNITY_INT;
typedef uint64_t UNITY_UINT;
typedef int8_t   UNITY_INT8;
typedef int16_t  UNITY_INT16;
typedef int32_t  UNITY_INT32;
typedef int64_t  UNITY_INT64;
typedef uint8_t  UNITY_UINT8;
typedef uint16_t UNITY_UINT16;
typedef uint32_t UNITY_UINT32;
typedef uint64_t UNITY_UINT64;
typedef float    UNITY_FLOAT;
#ifdef UNITY_INCLUDE_DOUBLE
typedef double   UNITY_DOUBLE;
#endif
typedef unsigned long UNITY_LINE_TYPE;
typedef void (*UnityTestFunction)(void);

/* Relative tolerance of the *_OR_EQUAL_FLOAT/DOUBLE checks (Unity defaults). */
#ifndef UNITY_FLOAT_PRECISION
#define UNITY_FLOAT_PRECISION (0.00001f)
#endif
#ifndef UNITY_DOUBLE_PRECISION
#define UNITY_DOUBLE_PRECISION (1e-12)
#endif

/* How an integer is compared for order and printed in a failure message. */
typedef enum {
    UNITY_SHOW_INT,    /* signed decimal            */
    UNITY_SHOW_UINT,   /* unsigned decimal          */
    UNITY_SHOW_HEX8,   /* unsigned, 0x + 2 digits   */
    UNITY_SHOW_HEX32   /* unsigned, 0x + 8 digits   */
} UnityShow;

/* The relation a GREATER/LESS assertion demands of actual vs threshold. */
typedef enum {
    UNITY_ORDER_GT,    /* actual >  threshold */
    UNITY_ORDER_GE,    /* actual >= threshold */
    UNITY_ORDER_LT,    /* actual <  threshold */
    UNITY_ORDER_LE     /* actual <= threshold */
} UnityOrder;

/* ---- run state ------------------------------------------------------------ */
struct UnityRunState {
    const char     *file;        /* __FILE__ given to UNITY_BEGIN()          */
    const char     *test_name;   /* name of the test running now             */
    UNITY_LINE_TYPE test_line;   /* line of its RUN_TEST                     */
    unsigned        tests, failures, ignores;  /* totals for UNITY_END()     */
    int             failed, ignored;           /* verdict of the current test */
    int             in_test;     /* 1 while inside RUN_TEST: bail is valid   */
    UnityTestFunction test_fn;   /* kept here, not in a local, across setjmp */
    jmp_buf         bail;        /* where a failing assertion jumps to       */
};
extern struct UnityRunState UnityRun;

/* Unity's names for the abort mechanism: TEST_PROTECT() is true when entered
 * normally and false after TEST_ABORT() jumped back to it. */
#define TEST_PROTECT() (setjmp(UnityRun.bail) == 0)
#define TEST_ABORT()   UnityAbortTest()

/* ---- functions behind the macros ----------------------------------------- */
void UnityBegin(const char *file);
int  UnityEnd(void);
void UnityDefaultTestRun(UnityTestFunction fn, const char *name, int line);

_Noreturn void UnityAbortTest(void);
_Noreturn void UnityFail(const char *msg, UNITY_LINE_TYPE line);
_Noreturn void UnityIgnore(const char *msg, UNITY_LINE_TYPE line);
void UnityMessage(const char *msg, UNITY_LINE_TYPE line);

void UnityCheckEqualInt(UNITY_INT expected, UNITY_INT actual, UnityShow show,
                        const char *msg, UNITY_LINE_TYPE line);
void UnityCheckOrder(UNITY_INT threshold, UNITY_INT actual, UnityOrder order,
                     UnityShow show, const char *msg, UNITY_LINE_TYPE line);
void UnityCheckHex8Array(const void *expected, const void *actual,
                         UNITY_UINT32 count, const char *msg, UNITY_LINE_TYPE line);
void UnityCheckMemory(const void *expected, const void *actual,
                      UNITY_UINT32 length, const char *msg, UNITY_LINE_TYPE line);
void UnityCheckString(const char *expected, const char *actual,
                      const char *msg, UNITY_LINE_TYPE line);

void UnityCheckFloatWithin(UNITY_FLOAT delta, UNITY_FLOAT expected, UNITY_FLOAT actual,
                           const char *msg, UNITY_LINE_TYPE line);
void UnityCheckFloatOrder(UNITY_FLOAT threshold, UNITY_FLOAT actual, UnityOrder order,
                          const char *msg, UNITY_LINE_TYPE line);
void UnityCheckFloatNan(UNITY_FLOAT actual, int want_nan,
                        const char *msg, UNITY_LINE_TYPE line);
#ifdef UNITY_INCLUDE_DOUBLE
void UnityCheckDoubleWithin(UNITY_DOUBLE delta, UNITY_DOUBLE expected, UNITY_DOUBLE actual,
                            const char *msg, UNITY_LINE_TYPE line);
void UnityCheckDoubleOrder(UNITY_DOUBLE threshold, UNITY_DOUBLE actual, UnityOrder order,
                           const char *msg, UNITY_LINE_TYPE line);
void UnityCheckDoubleNan(UNITY_DOUBLE actual, int want_nan,
                         const char *msg, UNITY_LINE_TYPE line);
#endif

#endif /* UNITY_INTERNALS_H */
