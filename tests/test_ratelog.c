/*
 * test_ratelog.c - rate-limited error lines (firmware/platform/sbms_ratelog.h): at most one line
 * per interval for a kind, the number suppressed on the next line, nothing unmentioned at
 * exit. Lines go to a temporary file and are compared with the hand-derived text.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdio.h>
#include <string.h>

#include "sbms_ratelog.h"

/* everything written to f so far */
static const char *text_of(FILE *f, char *buf, size_t len)
{
    size_t k;
    fflush(f);
    rewind(f);
    k = fread(buf, 1, len - 1, f);
    buf[k] = '\0';
    return buf;
}

/* Verifies: SBMS-NODE-005 */
static void test_ratelog_one_line_per_second_with_suppressed_count(void **state)
{
    sbms_ratelog_t r;
    char buf[1024];
    FILE *f = tmpfile();
    (void)state;
    assert_non_null(f);
    sbms_ratelog_init(&r, 0);

    /* events at 0, 0.5, 0.9 s: one line; at 1.0 s (the interval passed): a line saying 2 */
    assert_int_equal(sbms_ratelog_line(&r, 1000000, 1, f, "x: bad %d", 1), 1);
    assert_int_equal(sbms_ratelog_line(&r, 1500000, 1, f, "x: bad %d", 2), 0);
    assert_int_equal(sbms_ratelog_line(&r, 1900000, 1, f, "x: bad %d", 3), 0);
    assert_int_equal(sbms_ratelog_line(&r, 2000000, 1, f, "x: bad %d", 4), 1);
    assert_string_equal(text_of(f, buf, sizeof buf),
                        "x: bad 1\nx: bad 4; 2 more suppressed since the last line\n");
    assert_int_equal(r.total, 4);
    assert_int_equal(r.lines, 2);
    fclose(f);
}

/* Verifies: SBMS-NODE-005 */
static void test_ratelog_counts_and_flush_mention_every_occurrence(void **state)
{
    sbms_ratelog_t r;
    char buf[1024];
    FILE *f = tmpfile();
    (void)state;
    assert_non_null(f);
    sbms_ratelog_init(&r, 250000);             /* 0.25 s */

    /* a counter that grows by 3, then 0 (nothing), then 5 within the interval */
    assert_int_equal(sbms_ratelog_line(&r, 0, 3, f, "y: %d", 3), 1);
    assert_int_equal(sbms_ratelog_line(&r, 100000, 0, f, "y: never"), 0);
    assert_int_equal(sbms_ratelog_line(&r, 200000, 5, f, "y: %d", 5), 0);
    assert_int_equal(sbms_ratelog_flush(&r, f, "y"), 1);
    assert_int_equal(sbms_ratelog_flush(&r, f, "y"), 0);   /* nothing left */
    assert_string_equal(text_of(f, buf, sizeof buf), "y: 3\ny: 5 more suppressed since the last line\n");
    assert_int_equal(r.total, 8);
    assert_int_equal(r.suppressed, 0);
    fclose(f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_ratelog_one_line_per_second_with_suppressed_count),
        cmocka_unit_test(test_ratelog_counts_and_flush_mention_every_occurrence),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
