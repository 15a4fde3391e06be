/*
 * expect_assert.c - death tests for EPAC_ASSERT (see expect_assert.h).
 */
#define _POSIX_C_SOURCE 200809L
#include "expect_assert.h"

#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#define CHILD_RETURNED 0    /* exit status of a child whose statement returned */

static int pipe_rd = -1;
static pid_t child = -1;

int expect_assert_fork(void)
{
    int fd[2];
    TEST_ASSERT_EQUAL_INT(0, pipe(fd));
    fflush(stdout);
    fflush(stderr);
    child = fork();
    TEST_ASSERT_TRUE_MESSAGE(child >= 0, "fork failed");
    if (child == 0) {
        close(fd[0]);
        (void)dup2(fd[1], STDERR_FILENO);
        close(fd[1]);
        return 1;
    }
    close(fd[1]);
    pipe_rd = fd[0];
    return 0;
}

_Noreturn void expect_assert_returned(void)
{
    _exit(CHILD_RETURNED);
}

bool expect_assert_tripped(const char *file)
{
    char buf[4096];
    char spill[256];
    size_t len = 0;
    for (;;) {   /* read to the end, keeping the first part: the child never blocks */
        const bool room = len < sizeof(buf) - 1u;
        const ssize_t n = room ? read(pipe_rd, buf + len, sizeof(buf) - 1u - len)
                               : read(pipe_rd, spill, sizeof(spill));
        if (n <= 0) {
            break;
        }
        if (room) {
            len += (size_t)n;
        }
    }
    buf[len] = '\0';
    close(pipe_rd);
    pipe_rd = -1;
    int status = 0;
    TEST_ASSERT_EQUAL_INT(child, waitpid(child, &status, 0));
    child = -1;
    char want[512];
    (void)snprintf(want, sizeof(want), "firmware assertion failed at %s:", file);
    const bool aborted = WIFSIGNALED(status) && WTERMSIG(status) == SIGABRT;
    return aborted && strstr(buf, want) != NULL;
}
