/*
 * expect_assert.h - death tests for EPAC_ASSERT (firmware/include/epac/
 * epac_config.h): a programmer bug (a NULL instance, a priority out of its
 * enum) must stop in the port's epac_hal_assert_failed at the call, not run
 * on into a wild read or write.
 *
 *     EXPECT_EPAC_ASSERT("firmware/src/epac_txq.c", epac_txq_push(&q, 2, &f));
 *
 * runs the statement in a child process (fork) and fails the test unless the
 * child stopped in the assertion handler with an assertion of that source
 * file: both host ports (tests/fakes/fake_hal.c, sil/sil_port.c) print
 * "firmware assertion failed at FILE:LINE" and abort().  A statement that
 * returns, crashes elsewhere, or asserts in another file fails the test.
 * Host only (POSIX fork); the child's output is read, not shown.
 */
#ifndef EXPECT_ASSERT_H
#define EXPECT_ASSERT_H

#include <stdbool.h>
#include "unity.h"

/* In the parent: 0.  In the child: 1, with stderr going to the parent. */
int expect_assert_fork(void);
/* In the child, after the statement returned: leave without an assertion. */
_Noreturn void expect_assert_returned(void);
/* In the parent: wait for the child; true when it asserted in file. */
bool expect_assert_tripped(const char *file);

#define EXPECT_EPAC_ASSERT(file, ...)                                          \
    do {                                                                       \
        if (expect_assert_fork()) {                                            \
            __VA_ARGS__;                                                       \
            expect_assert_returned();                                          \
        }                                                                      \
        TEST_ASSERT_TRUE_MESSAGE(expect_assert_tripped(file),                  \
                                 "no EPAC_ASSERT in " file " for: " #__VA_ARGS__); \
    } while (0)

#endif /* EXPECT_ASSERT_H */
