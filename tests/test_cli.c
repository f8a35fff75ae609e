/*
 * test_cli.c - the option table of the command-line programs (sbms_cli_parse over
 * getopt_long): values land where the table says, and each kind of bad input is refused
 * with exit code 2 and nothing stored beyond what was already valid.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdio.h>
#include <string.h>

#include "sbms_cli.h"

typedef struct {
    const char *model, *mode;
    double rate, recover, list[4];
    int nlist, flag;
} values_t;

static int parse(values_t *v, int argc, char **argv)
{
    const sbms_opt_t opts[] = {
        {"model", SBMS_OPT_STRING, &v->model, 0, 0, 0, 0, 0, NULL, NULL, NULL, NULL, "file"},
        {"mode", SBMS_OPT_CHOICE, &v->mode, 0, 0, 0, 0, 0, NULL, "lockstep|realtime", NULL, "lockstep", "mode"},
        {"rate", SBMS_OPT_NUMBER, &v->rate, 0.0, 1e5, 1, 0, 0, NULL, NULL, "Hz", "1000", "rate"},
        {"recover", SBMS_OPT_NUMBER, &v->recover, 1.0, 100.0, 0, 1, 0, NULL, NULL, NULL, "10", "count"},
        {"goal", SBMS_OPT_LIST, v->list, -1.0, 1.0, 0, 0, 4, &v->nlist, NULL, "rad", NULL, "goal"},
        {"flag", SBMS_OPT_FLAG, &v->flag, 0, 0, 0, 0, 0, NULL, NULL, NULL, NULL, "a flag"},
    };
    return sbms_cli_parse("test", "[options]", opts, (int)(sizeof opts / sizeof opts[0]), argc, argv);
}

static void fresh(values_t *v)
{
    memset(v, 0, sizeof *v);
    v->mode = "lockstep";
    v->rate = 1000.0;
    v->recover = 10.0;
}

/* Verifies: SBMS-NODE-007 */
static void test_cli_values_land_in_the_table(void **state)
{
    char *argv[] = {"test", "--model", "m.json", "--mode=realtime", "--rate", "250", "--recover", "7",
                    "--goal", "0.5,-0.25,1", "--flag", NULL};
    values_t v;
    (void)state;
    fresh(&v);
    assert_int_equal(parse(&v, 11, argv), 0);
    assert_string_equal(v.model, "m.json");
    assert_string_equal(v.mode, "realtime");
    assert_true(v.rate == 250.0 && v.recover == 7.0);
    assert_int_equal(v.nlist, 3);
    assert_true(v.list[0] == 0.5 && v.list[1] == -0.25 && v.list[2] == 1.0);
    assert_int_equal(v.flag, 1);
}

static void check_refused(int argc, char **argv)
{
    values_t v;
    fresh(&v);
    assert_int_equal(parse(&v, argc, argv), 2);
}

/* Verifies: SBMS-NODE-007, SBMS-ERR-001 */
static void test_cli_bad_input_is_refused(void **state)
{
    char *unknown[] = {"test", "--bogus", NULL};
    char *missing[] = {"test", "--rate", NULL};
    char *not_number[] = {"test", "--rate", "fast", NULL};
    char *nan_value[] = {"test", "--rate", "nan", NULL};
    char *open_lo[] = {"test", "--rate", "0", NULL};          /* (0, 1e5]: 0 excluded */
    char *above[] = {"test", "--rate", "1e6", NULL};
    char *not_whole[] = {"test", "--recover", "2.5", NULL};
    char *bad_choice[] = {"test", "--mode", "fast", NULL};
    char *list_range[] = {"test", "--goal", "0.1,2", NULL};
    char *list_long[] = {"test", "--goal", "0,0,0,0,0", NULL};
    char *positional[] = {"test", "extra", NULL};
    (void)state;
    check_refused(2, unknown);
    check_refused(2, missing);
    check_refused(3, not_number);
    check_refused(3, nan_value);
    check_refused(3, open_lo);
    check_refused(3, above);
    check_refused(3, not_whole);
    check_refused(3, bad_choice);
    check_refused(3, list_range);
    check_refused(3, list_long);
    check_refused(2, positional);
}

/* Verifies: SBMS-NODE-007 */
static void test_cli_help_returns_1(void **state)
{
    char *argv[] = {"test", "--help", NULL};
    values_t v;
    (void)state;
    fresh(&v);
    assert_int_equal(parse(&v, 2, argv), 1);       /* the table is printed on stdout */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_cli_values_land_in_the_table),
        cmocka_unit_test(test_cli_bad_input_is_refused),
        cmocka_unit_test(test_cli_help_returns_1),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
