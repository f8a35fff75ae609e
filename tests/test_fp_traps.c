/*
 * test_fp_traps.c - the nodes' floating-point traps (firmware/platform/sbms_fp_traps.h).
 *
 * Fault: a NaN made by 0/0 (invalid), a division by zero, an overflow, each in a child
 * process with the traps on. Expected: the child dies by SIGABRT after one report line
 * naming the program and the kind of exception; without the traps the same arithmetic
 * runs on (NaN, inf) and the child exits 0; ordinary arithmetic (sqrt of a positive,
 * a division by a non-zero, an underflow to zero) does not trip them.
 */
#define _GNU_SOURCE
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "sbms_fp_traps.h"

static volatile double g_zero = 0.0;
static volatile double g_big = 1e308;
static volatile double g_small = 1e-308;

/* runs op in a child with or without the traps; returns the wait status and stderr */
static int in_child(int op, int traps, char *err, size_t err_size)
{
    int fds[2], status = 0;
    pid_t pid;
    ssize_t got;
    assert_int_equal(pipe(fds), 0);
    pid = fork();
    assert_true(pid >= 0);
    if (pid == 0) {
        volatile double r = 0.0;
        dup2(fds[1], 2);
        close(fds[0]);
        if (traps && sbms_fp_traps_enable("test-prog") != 0) {
            _exit(3);
        }
        switch (op) {
        case 0: r = g_zero / g_zero; break;           /* invalid */
        case 1: r = 1.0 / g_zero; break;              /* divide by zero */
        case 2: r = g_big * 10.0; break;              /* overflow */
        default: r = sqrt(2.0) / 3.0 + g_small * 1e-20; break;  /* legitimate, underflow included */
        }
        (void)r;
        _exit(0);
    }
    close(fds[1]);
    {
        size_t have = 0;
        char sink[512];
        /* read to the end (the backtrace too), keeping what fits */
        while ((got = read(fds[0], have + 1 < err_size ? err + have : sink,
                           have + 1 < err_size ? err_size - 1 - have : sizeof sink)) > 0) {
            if (have + 1 < err_size) {
                have += (size_t)got;
            }
        }
        err[have] = '\0';
    }
    close(fds[0]);
    assert_int_equal(waitpid(pid, &status, 0), pid);
    return status;
}

/* Verifies: SBMS-CORE-012 */
static void test_fp_traps_abort_at_the_first_nan_division_overflow(void **state)
{
    static const char *const kinds[3] = {"invalid operation", "divide by zero", "overflow"};
    char err[4096];
    int op, st;
    (void)state;
    for (op = 0; op < 3; ++op) {
        st = in_child(op, 1, err, sizeof err);
        assert_true(WIFSIGNALED(st));
        assert_int_equal(WTERMSIG(st), SIGABRT);
        assert_non_null(strstr(err, "test-prog: floating-point exception ("));
        assert_non_null(strstr(err, kinds[op]));
    }
}

/* Verifies: SBMS-CORE-012 */
static void test_fp_traps_off_lets_the_same_arithmetic_run(void **state)
{
    char err[4096];
    int op, st;
    (void)state;
    for (op = 0; op < 3; ++op) {
        st = in_child(op, 0, err, sizeof err);
        assert_true(WIFEXITED(st));
        assert_int_equal(WEXITSTATUS(st), 0);
    }
}

/* Verifies: SBMS-CORE-012 */
static void test_fp_traps_leave_ordinary_arithmetic_alone(void **state)
{
    char err[4096];
    int st;
    (void)state;
    st = in_child(3, 1, err, sizeof err);
    assert_true(WIFEXITED(st));
    assert_int_equal(WEXITSTATUS(st), 0);
    assert_string_equal(err, "");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_fp_traps_abort_at_the_first_nan_division_overflow),
        cmocka_unit_test(test_fp_traps_off_lets_the_same_arithmetic_run),
        cmocka_unit_test(test_fp_traps_leave_ordinary_arithmetic_alone),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
