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

/* 64-bit integer support, as in Unity: asked for by UNITY_SUPPORT_64 (our
 * unity_config.h does), and on by itself where long or pointers are 64 bits
 * wide.  Without it TEST_ASSERT_EQUAL_UINT64 fails "Unity 64-bit Support
 * Disabled".  (The engine itself always carries integers as 64 bits.) */
#if !defined(UNITY_SUPPORT_64) && (ULONG_MAX > 0xFFFFFFFFul || UINTPTR_MAX > 0xFFFFFFFFu)
#define UNITY_SUPPORT_64
#endif

/* ---- value types (names as in Unity) ------------------------------------ */
typedef int64_t  UNITY_INT;
typedef uint64_t UNITY_UINT;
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

/* How an integer is printed in a failure message. */
typedef enum {
    UNITY_SHOW_INT,    /* signed decimal            */
    UNITY_SHOW_UINT,   /* unsigned decimal          */
    UNITY_SHOW_HEX8,   /* unsigned, 0x + 2 digits (bytes of arrays/memory) */
    UNITY_SHOW_HEX32   /* unsigned, 0x + 8 digits   */
} UnityShow;

/* The relation a GREATER/LESS assertion demands of actual vs threshold. */
typedef enum {
    UNITY_ORDER_GT,    /* actual >  threshold */
    UNITY_ORDER_GE,    /* actual >= threshold */
    UNITY_ORDER_LT     /* actual <  threshold */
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

/* Unity's names for the abort mechanism, used internally only: TEST_PROTECT()
 * is true when entered normally and false after TEST_ABORT() jumped back. */
#define TEST_PROTECT() (setjmp(UnityRun.bail) == 0)
#define TEST_ABORT()   UnityAbortTest()

/* ---- helpers behind the public macros of unity.h --------------------------- */
/* Line of the macro's use site, as the type the checks take. */
#define UNITY_AT_ ((UNITY_LINE_TYPE)(__LINE__))

#define UNITY_COND_(cond, message) \
    do { if (cond) { } else { UnityFail((message), UNITY_AT_); } } while (0)

#define UNITY_EQ_(width, show, e, a, message) \
    UnityCheckEqualInt((UNITY_INT)(width)(e), (UNITY_INT)(width)(a), (show), (message), UNITY_AT_)

/* Order asserts of the subset are all on (signed) INT. */
#define UNITY_ORD_(order, t, a) \
    UnityCheckOrderInt((UNITY_INT)(t), (UNITY_INT)(a), (order), UNITY_AT_)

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
void UnityCheckOrderInt(UNITY_INT threshold, UNITY_INT actual, UnityOrder order,
                        UNITY_LINE_TYPE line);
void UnityCheckHex8Array(const void *expected, const void *actual,
                         UNITY_UINT32 count, const char *msg, UNITY_LINE_TYPE line);
void UnityCheckMemory(const void *expected, const void *actual,
                      UNITY_UINT32 length, const char *msg, UNITY_LINE_TYPE line);
void UnityCheckString(const char *expected, const char *actual,
                      const char *msg, UNITY_LINE_TYPE line);

void UnityCheckFloatWithin(UNITY_FLOAT delta, UNITY_FLOAT expected, UNITY_FLOAT actual,
                           const char *msg, UNITY_LINE_TYPE line);
#ifdef UNITY_INCLUDE_DOUBLE
void UnityCheckDoubleWithin(UNITY_DOUBLE delta, UNITY_DOUBLE expected, UNITY_DOUBLE actual,
                            const char *msg, UNITY_LINE_TYPE line);
#endif

#endif /* UNITY_INTERNALS_H */
