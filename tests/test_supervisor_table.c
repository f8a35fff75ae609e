/*
 * test_supervisor_table.c - the supervisor's table (firmware/app/supervisor.c) against
 * firmware/app/README.md's mode table: the doc's table is generated from the C rows (mode,
 * value, torque, entered when, left when), and a difference fails with the table as it
 * should read (paste it into the README). Also the table's shape: every mode has its row in
 * the modes' table at its value, every row names modes that exist, every mode but the
 * initial one is entered by some row, and every mode that runs a law can fault.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdio.h>
#include <string.h>

#include "controller_internal.h"

#ifndef SBMS_APP_README
#define SBMS_APP_README "firmware/app/README.md"
#endif

#define TABLE_MAX 8192

static const char *mode_upper(int mode)
{
    switch (mode) {
    case SBMS_CONTROLLER_IDLE: return "IDLE";
    case SBMS_CONTROLLER_TRACKING: return "TRACKING";
    case SBMS_CONTROLLER_HOLD: return "HOLD";
    case SBMS_CONTROLLER_FAULT: return "FAULT";
    default: return "?";
    }
}

static void cat(char *dst, const char *src)
{
    assert_true(strlen(dst) + strlen(src) < TABLE_MAX);
    strcat(dst, src);
}

/* the doc's mode table as the C tables give it, one line per mode after the header */
static void generate(char *t)
{
    int nrows, nmodes, m, i, k;
    const sbms_sup_row_t *rows = sbms_sup_rows(&nrows);
    const sbms_sup_mode_t *modes = sbms_sup_modes(&nmodes);
    t[0] = '\0';
    cat(t, "| mode | value | torque | entered when | left when |\n| --- | --- | --- | --- | --- |\n");
    for (m = 0; m < nmodes; ++m) {
        char v[16];
        const char *sep = "";
        snprintf(v, sizeof v, "%d", (int)modes[m].mode);
        cat(t, "| "); cat(t, mode_upper((int)modes[m].mode)); cat(t, " | "); cat(t, v);
        cat(t, " | "); cat(t, modes[m].torque); cat(t, " | ");
        if (modes[m].initial != NULL) {
            cat(t, modes[m].initial);
            sep = "; ";
        }
        for (i = 0; i < nrows; ++i) {
            if (rows[i].to == (int)modes[m].mode) {
                cat(t, sep); cat(t, rows[i].event);
                sep = "; ";
            }
        }
        cat(t, " | ");
        sep = "";
        for (i = 0; i < nrows; ++i) {
            int dup = 0;
            if (rows[i].to == SBMS_SUP_STAY || rows[i].to == (int)modes[m].mode
                || (rows[i].from & SBMS_SUP_M(modes[m].mode)) == 0u) {
                continue;
            }
            for (k = 0; k < i; ++k) {
                dup |= rows[k].to == rows[i].to && strcmp(rows[k].name, rows[i].name) == 0
                       && (rows[k].from & SBMS_SUP_M(modes[m].mode)) != 0u;
            }
            if (!dup) {
                cat(t, sep); cat(t, rows[i].name); cat(t, " (→ "); cat(t, mode_upper(rows[i].to)); cat(t, ")");
                sep = "; ";
            }
        }
        cat(t, " |\n");
    }
}

/* the README's table: from its header line to the first line that is not a table row */
static int read_doc(char *t)
{
    char line[4096];
    int in = 0;
    FILE *f = fopen(SBMS_APP_README, "r");
    if (f == NULL) {
        return -1;
    }
    t[0] = '\0';
    while (fgets(line, sizeof line, f) != NULL) {
        if (!in && strncmp(line, "| mode | value | torque |", 25) == 0) {
            in = 1;
        }
        if (in && line[0] != '|') {
            break;
        }
        if (in) {
            cat(t, line);
        }
    }
    fclose(f);
    return in ? 0 : -1;
}

/* Verifies: SBMS-SUP-017 */
static void test_readme_mode_table_is_the_supervisor_table(void **state)
{
    static char want[TABLE_MAX], got[TABLE_MAX];
    (void)state;
    generate(want);
    assert_int_equal(read_doc(got), 0);
    if (strcmp(want, got) != 0) {
        printf("%s's mode table differs from firmware/app/supervisor.c's; it should read:\n", SBMS_APP_README);
        fputs(want, stdout);
        fflush(stdout);
        fail_msg("mode table of %s out of date", SBMS_APP_README);
    }
}

/* Verifies: SBMS-SUP-017 */
static void test_supervisor_table_names_every_mode_and_only_modes(void **state)
{
    static const char *const lower[SBMS_SUP_NMODES] = {"idle", "tracking", "hold", "fault"};
    int nrows, nmodes, m, i;
    const sbms_sup_row_t *rows = sbms_sup_rows(&nrows);
    const sbms_sup_mode_t *modes = sbms_sup_modes(&nmodes);
    (void)state;
    assert_int_equal(nmodes, SBMS_SUP_NMODES);
    assert_true(nrows >= 1);
    for (m = 0; m < nmodes; ++m) {
        int entered = modes[m].initial != NULL, faults = 0;
        assert_int_equal((int)modes[m].mode, m);                     /* indexed by value */
        assert_string_equal(sbms_controller_mode_str(modes[m].mode), lower[m]);
        assert_true((int)modes[m].reference >= 0 && (int)modes[m].reference < (int)SBMS_LAW_REF_COUNT);
        assert_non_null(modes[m].torque);
        for (i = 0; i < nrows; ++i) {
            entered |= rows[i].to == m;
            faults |= rows[i].to == SBMS_CONTROLLER_FAULT && (rows[i].from & SBMS_SUP_M(m)) != 0u;
        }
        assert_true(entered);                                        /* no mode is unreachable */
        assert_true(faults || m == SBMS_CONTROLLER_FAULT);            /* every mode can fault */
    }
    for (i = 0; i < nrows; ++i) {
        assert_true(rows[i].from != 0u && (rows[i].from & ~(unsigned)SBMS_SUP_ANY) == 0u);
        assert_true(rows[i].to == SBMS_SUP_STAY || (rows[i].to >= 0 && rows[i].to < nmodes));
        /* ordered by stage: the rows before the law first (sbms_sup_run walks each stage's) */
        assert_int_equal((int)rows[i].stage, i < sbms_sup_rows_before_law() ? (int)SBMS_SUP_BEFORE_LAW
                                                                              : (int)SBMS_SUP_AFTER_LAW);
        assert_true((int)rows[i].cond >= 0 && (int)rows[i].cond < (int)SBMS_SUP_C_COUNT);
        assert_true((int)rows[i].action >= 0 && (int)rows[i].action < (int)SBMS_SUP_A_COUNT);
        assert_non_null(rows[i].name);
        assert_non_null(rows[i].event);
    }
    assert_int_equal(rows[0].to, SBMS_CONTROLLER_FAULT);              /* faults are decided first */
    assert_int_equal((int)rows[0].from, (int)SBMS_SUP_ANY);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_readme_mode_table_is_the_supervisor_table),
        cmocka_unit_test(test_supervisor_table_names_every_mode_and_only_modes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
