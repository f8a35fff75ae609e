/*
 * test_logq.c - the log ring (firmware/platform/sbms_logq.h): lines in order, the wrap-around of
 * the ring, a full ring counting drops, long lines cut, the stdio stream with the
 * rate-limited logger on top, the drain thread writing to a pipe, and a stop that returns
 * although the pipe's reader never reads (the remainder counted as dropped). The expected
 * texts and counts are derived by hand from the ring's size (SBMS_LOGQ_LINES lines of
 * SBMS_LOGQ_LINE_MAX bytes).
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "sbms_logq.h"
#include "sbms_ratelog.h"

static sbms_logq_t q;   /* about 17 KiB: static, as in the nodes */

/* Verifies: SBMS-LOG-007 */
static void test_logq_lines_in_order_and_partial_lines_wait(void **state)
{
    char buf[SBMS_LOGQ_LINE_MAX + 8];
    (void)state;
    assert_int_equal(sbms_logq_init(&q, 2, 0), 0);
    assert_int_equal(sbms_logq_write(&q, "one\ntw", 6), 0);
    assert_int_equal(sbms_logq_pop(&q, buf, (int)sizeof buf), 4);
    assert_string_equal(buf, "one\n");
    assert_int_equal(sbms_logq_pop(&q, buf, (int)sizeof buf), 0);       /* "tw" is not a line yet */
    assert_int_equal(sbms_logq_printf(&q, "o %d\nthree\n", 2), 0);
    assert_int_equal(sbms_logq_pop(&q, buf, (int)sizeof buf), 6);
    assert_string_equal(buf, "two 2\n");
    assert_int_equal(sbms_logq_pop(&q, buf, (int)sizeof buf), 6);
    assert_string_equal(buf, "three\n");
    assert_int_equal(sbms_logq_pop(&q, buf, (int)sizeof buf), 0);
    assert_int_equal(q.queued, 3);
    assert_int_equal(sbms_logq_dropped(&q), 0);
    assert_int_equal(sbms_logq_stop(&q, 1), 0);
    /* bad arguments */
    assert_int_equal(sbms_logq_init(&q, -1, 0), -1);
    assert_int_equal(sbms_logq_init(NULL, 2, 0), -1);
    assert_int_equal(sbms_logq_init(&q, 2, -1), -1);
    assert_int_equal(sbms_logq_init(&q, 2, SBMS_LOGQ_LINES + 1), -1);
    assert_int_equal(sbms_logq_pop(NULL, buf, 8), -1);
}

/* Verifies: SBMS-LOG-005, SBMS-LOG-007 */
static void test_logq_full_ring_counts_drops_and_wraps_around(void **state)
{
    char buf[SBMS_LOGQ_LINE_MAX + 8], want[32];
    int i, round;
    (void)state;
    assert_int_equal(sbms_logq_init(&q, 2, 0), 0);
    /* 64 lines fit; the next 10 are dropped, one count each */
    for (i = 0; i < SBMS_LOGQ_LINES + 10; ++i) {
        assert_int_equal(sbms_logq_printf(&q, "line %d\n", i), i < SBMS_LOGQ_LINES ? 0 : 1);
    }
    assert_int_equal(sbms_logq_dropped(&q), 10);
    assert_int_equal(q.queued, SBMS_LOGQ_LINES);
    /* the oldest are kept (the dropped ones are the newest): 0..63 in order */
    for (i = 0; i < SBMS_LOGQ_LINES; ++i) {
        snprintf(want, sizeof want, "line %d\n", i);
        assert_int_equal(sbms_logq_pop(&q, buf, (int)sizeof buf), (int)strlen(want));
        assert_string_equal(buf, want);
    }
    assert_int_equal(sbms_logq_pop(&q, buf, (int)sizeof buf), 0);
    /* wrap-around: 5 rounds of 40 lines in, 40 out; the indices pass 64 several times */
    for (round = 0; round < 5; ++round) {
        for (i = 0; i < 40; ++i) {
            assert_int_equal(sbms_logq_printf(&q, "r%d.%d\n", round, i), 0);
        }
        for (i = 0; i < 40; ++i) {
            snprintf(want, sizeof want, "r%d.%d\n", round, i);
            assert_int_equal(sbms_logq_pop(&q, buf, (int)sizeof buf), (int)strlen(want));
            assert_string_equal(buf, want);
        }
    }
    assert_int_equal(q.head, (uint32_t)(SBMS_LOGQ_LINES + 200));
    assert_int_equal(sbms_logq_dropped(&q), 10);
    /* 3 lines left queued at stop (no drain thread): counted as dropped */
    assert_int_equal(sbms_logq_printf(&q, "a\nb\nc"), 0);
    assert_int_equal(sbms_logq_stop(&q, 1), 3);
    assert_int_equal(sbms_logq_dropped(&q), 13);
    /* after stop nothing is queued */
    assert_int_equal(sbms_logq_printf(&q, "late\n"), 1);
    assert_int_equal(sbms_logq_pop(&q, buf, (int)sizeof buf), 0);
}

/* Verifies: SBMS-LOG-005, SBMS-LOG-007 */
static void test_logq_smaller_depth_wraps_over_the_whole_storage(void **state)
{
    char buf[64], want[32];
    int i;
    (void)state;
    /* at most 3 queued: the 4th of each burst dropped; 100 bursts move the indices over
       the 64 slots of storage several times, the order kept */
    assert_int_equal(sbms_logq_init(&q, 2, 3), 0);
    for (i = 0; i < 100; ++i) {
        assert_int_equal(sbms_logq_printf(&q, "a%d\nb%d\nc%d\nd%d\n", i, i, i, i), 1);
        snprintf(want, sizeof want, "a%d\n", i);
        assert_true(sbms_logq_pop(&q, buf, (int)sizeof buf) > 0);
        assert_string_equal(buf, want);
        snprintf(want, sizeof want, "b%d\n", i);
        assert_true(sbms_logq_pop(&q, buf, (int)sizeof buf) > 0);
        assert_string_equal(buf, want);
        snprintf(want, sizeof want, "c%d\n", i);
        assert_true(sbms_logq_pop(&q, buf, (int)sizeof buf) > 0);
        assert_string_equal(buf, want);
        assert_int_equal(sbms_logq_pop(&q, buf, (int)sizeof buf), 0);
    }
    assert_int_equal(sbms_logq_dropped(&q), 100);
    assert_int_equal(q.queued, 300);
    assert_int_equal(sbms_logq_stop(&q, 1), 0);
}

/* Verifies: SBMS-LOG-007 */
static void test_logq_long_line_is_cut_with_its_newline(void **state)
{
    char buf[2 * SBMS_LOGQ_LINE_MAX], line[600];
    (void)state;
    assert_int_equal(sbms_logq_init(&q, 2, 0), 0);
    memset(line, 'x', sizeof line);
    line[sizeof line - 1] = '\n';                   /* 599 x and a newline */
    assert_int_equal(sbms_logq_write(&q, line, sizeof line), 0);
    assert_int_equal(sbms_logq_printf(&q, "%0500d\n", 7), 0);   /* through the formatter */
    assert_int_equal(sbms_logq_write(&q, "short\n", 6), 0);
    /* 255 bytes kept and the newline: SBMS_LOGQ_LINE_MAX in all */
    assert_int_equal(sbms_logq_pop(&q, buf, (int)sizeof buf), SBMS_LOGQ_LINE_MAX);
    assert_int_equal(strspn(buf, "x"), SBMS_LOGQ_LINE_MAX - 1);
    assert_int_equal(buf[SBMS_LOGQ_LINE_MAX - 1], '\n');
    assert_int_equal(sbms_logq_pop(&q, buf, (int)sizeof buf), SBMS_LOGQ_LINE_MAX);
    assert_int_equal(strspn(buf, "0"), SBMS_LOGQ_LINE_MAX - 1);
    assert_int_equal(sbms_logq_pop(&q, buf, (int)sizeof buf), 6);
    assert_string_equal(buf, "short\n");
    assert_int_equal(q.truncated, 2);
    assert_int_equal(sbms_logq_dropped(&q), 0);
    /* a small buffer gets what fits */
    assert_int_equal(sbms_logq_write(&q, "abcdef\n", 7), 0);
    assert_int_equal(sbms_logq_pop(&q, buf, 4), 3);
    assert_string_equal(buf, "abc");
    assert_int_equal(sbms_logq_stop(&q, 1), 0);
}

/* everything readable from fd now (non-blocking) */
static size_t read_all(int fd, char *buf, size_t len)
{
    size_t got = 0;
    for (;;) {
        const ssize_t r = read(fd, buf + got, len - 1 - got);
        if (r <= 0) {
            break;
        }
        got += (size_t)r;
    }
    buf[got] = '\0';
    return got;
}

/* Verifies: SBMS-LOG-004, SBMS-NODE-005 */
static void test_logq_thread_writes_stream_and_ratelog_lines_in_order(void **state)
{
    int p[2];
    char buf[4096];
    sbms_ratelog_t r;
    FILE *f;
    (void)state;
    assert_int_equal(pipe(p), 0);
    assert_int_equal(sbms_logq_init(&q, p[1], 0), 0);
    assert_null(sbms_logq_file(&q));
    assert_int_equal(sbms_logq_start(&q), 0);
    f = sbms_logq_file(&q);
    assert_non_null(f);
    sbms_ratelog_init(&r, 0);
    fprintf(f, "node: ready\n");
    assert_int_equal(sbms_ratelog_line(&r, 1000000, 1, f, "node: bad %d", 1), 1);
    assert_int_equal(sbms_ratelog_line(&r, 1500000, 1, f, "node: bad %d", 2), 0);
    assert_int_equal(sbms_ratelog_line(&r, 2000000, 1, f, "node: bad %d", 3), 1);
    fprintf(f, "no newline yet");
    /* stop: everything written (the pipe has room), the last line ended */
    assert_int_equal(sbms_logq_stop(&q, 10000), 0);
    assert_int_equal(q.cancelled, 0);
    assert_int_equal(q.written, 4);
    assert_int_equal(sbms_logq_dropped(&q), 0);
    close(p[1]);
    (void)read_all(p[0], buf, sizeof buf);
    assert_string_equal(buf, "node: ready\nnode: bad 1\nnode: bad 3; 1 more suppressed since the last line\n"
                             "no newline yet\n");
    close(p[0]);
}

/* Verifies: SBMS-LOG-004, SBMS-LOG-005, SBMS-LOG-006 */
static void test_logq_never_blocks_on_a_full_pipe_and_stop_is_bounded(void **state)
{
    int p[2], i, fl;
    long filled = 0;
    char chunk[4096], buf[SBMS_LOGQ_LINE_MAX + 8];
    int64_t left;
    (void)state;
    assert_int_equal(pipe(p), 0);
    /* fill the pipe through a non-blocking write end of our own (a second open file
       description, so the descriptor given to the ring stays blocking) */
    {
        char path[64];
        int w;
        snprintf(path, sizeof path, "/proc/self/fd/%d", p[1]);
        w = open(path, O_WRONLY | O_NONBLOCK);
        assert_true(w >= 0);
        memset(chunk, 'f', sizeof chunk);
        for (;;) {
            const ssize_t k = write(w, chunk, sizeof chunk);
            if (k < 0) {
                assert_int_equal(errno, EAGAIN);
                break;
            }
            filled += (long)k;
        }
        for (;;) {   /* the last bytes that fit */
            const ssize_t k = write(w, chunk, 1);
            if (k < 0) {
                break;
            }
            filled += (long)k;
        }
        close(w);
    }
    assert_true(filled >= 4096);
    fl = fcntl(p[1], F_GETFL);
    assert_int_equal(fl & O_NONBLOCK, 0);           /* the ring's descriptor blocks */

    assert_int_equal(sbms_logq_init(&q, p[1], 0), 0);
    assert_int_equal(sbms_logq_start(&q), 0);
    /* 1000 lines: the thread blocks writing the first, whose slot stays taken until it is
       written; the ring takes 64, the other 936 are dropped; the producer never waits */
    for (i = 0; i < 1000; ++i) {
        (void)sbms_logq_printf(&q, "warning %d\n", i);
    }
    assert_int_equal(q.queued + sbms_logq_dropped(&q), 1000);
    assert_int_equal(q.queued, SBMS_LOGQ_LINES);
    assert_int_equal(sbms_logq_dropped(&q), 1000 - SBMS_LOGQ_LINES);
    /* stop: nobody reads, so the drain thread is cancelled in its write and joined */
    left = sbms_logq_stop(&q, 50);
    assert_int_equal(q.cancelled, 1);
    assert_int_equal(q.written, 0);
    assert_int_equal(left, q.queued);
    assert_int_equal(sbms_logq_dropped(&q), 1000);
    assert_int_equal(fcntl(p[1], F_GETFL), fl);     /* its flags unchanged */
    /* the pipe holds what we put there and at most a part of the first line */
    {
        long got = 0;
        ssize_t k;
        fl = fcntl(p[0], F_GETFL);
        assert_int_equal(fcntl(p[0], F_SETFL, fl | O_NONBLOCK), 0);
        while ((k = read(p[0], chunk, sizeof chunk)) > 0) {
            got += (long)k;
        }
        assert_true(got >= filled && got < filled + (long)sizeof "warning 0\n");
    }
    (void)buf;
    close(p[0]);
    close(p[1]);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_logq_lines_in_order_and_partial_lines_wait),
        cmocka_unit_test(test_logq_full_ring_counts_drops_and_wraps_around),
        cmocka_unit_test(test_logq_smaller_depth_wraps_over_the_whole_storage),
        cmocka_unit_test(test_logq_long_line_is_cut_with_its_newline),
        cmocka_unit_test(test_logq_thread_writes_stream_and_ratelog_lines_in_order),
        cmocka_unit_test(test_logq_never_blocks_on_a_full_pipe_and_stop_is_bounded),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
