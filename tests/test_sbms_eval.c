/**
 * @file test_sbms_eval.c
 * @brief sbms-eval as a command: one output line per input line, error lines for bad
 *        input that leave the other lines alone, exit statuses 0, 1 and 2.
 *
 * Runs the program named by $SBMS_EVAL (default build/host/bin/sbms-eval) on table1.
 * The numbers themselves are checked against the reference model by tools/tests.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <cjson/cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "sbms_file.h"
#include "support/sbms_test.h"

#define N_TABLE1 6
#define MAX_LINES 64

/* One run of the program: its exit status, stdout split into lines, and stderr. */
typedef struct {
    int status;                 /* exit status, or -1 if it did not exit normally */
    char *out, *err;            /* whole stdout and stderr */
    char *lines[MAX_LINES];     /* stdout lines (pointers into out) */
    int n_lines;
} run_t;

static char tmpdir[64];

static int setup(void **state)
{
    (void)state;
    snprintf(tmpdir, sizeof tmpdir, "/tmp/sbms-eval-test-XXXXXX");
    return mkdtemp(tmpdir) != NULL ? 0 : -1;
}

static int teardown(void **state)
{
    char cmd[128];
    (void)state;
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmpdir);
    return system(cmd) == 0 ? 0 : -1;
}

static const char *eval_path(void)
{
    const char *p = getenv("SBMS_EVAL");
    return p != NULL && p[0] != '\0' ? p : "build/host/bin/sbms-eval";
}

/* Runs sbms-eval with args (shell words) and input bytes on stdin. */
static void run(run_t *r, const char *args, const char *input, size_t input_len)
{
    char in[128], out[128], err[128], cmd[1024];
    FILE *f;
    int st;
    char *p;

    snprintf(in, sizeof in, "%s/in", tmpdir);
    snprintf(out, sizeof out, "%s/out", tmpdir);
    snprintf(err, sizeof err, "%s/err", tmpdir);
    f = fopen(in, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(input, 1, input_len, f), input_len);
    fclose(f);

    /* bounded: a hanging or runaway program is killed after 3 s (status 137) */
    snprintf(cmd, sizeof cmd, "timeout -s KILL 3 '%s' %s <'%s' >'%s' 2>'%s'", eval_path(), args,
             in, out, err);
    st = system(cmd);
    assert_true(st != -1);
    r->status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    r->out = sbms_file_read(out, NULL);
    r->err = sbms_file_read(err, NULL);
    assert_non_null(r->out);
    assert_non_null(r->err);

    /* every output line ends with a newline */
    r->n_lines = 0;
    for (p = r->out; *p != '\0';) {
        char *nl = strchr(p, '\n');
        assert_non_null(nl);
        assert_true(r->n_lines < MAX_LINES);
        *nl = '\0';
        r->lines[r->n_lines++] = p;
        p = nl + 1;
    }
}

static void run_table1(run_t *r, const char *input)
{
    run(r, "--model models/table1.json", input, strlen(input));
}

static void run_free(run_t *r)
{
    free(r->out);
    free(r->err);
}

/* Asserts that line is a JSON object of the 12 outputs with their shapes for n joints. */
static void assert_result_line(const char *line, int n)
{
    static const struct {
        const char *key;
        int rows, cols; /* rows 0: a vector */
    } shape[] = {
        {"Hstar", -1, -1}, {"cstar", 0, -1}, {"Hb", 3, 3}, {"Hbq", 3, -1}, {"JTb", 3, -1},
        {"r0g", 0, 3}, {"base_twist", 0, 6}, {"J", 6, -1}, {"Jstar", 6, -1}, {"ee", 0, 3},
        {"radii", 0, 3}, {"radii_fixed", 0, 3},
    };
    cJSON *root = cJSON_Parse(line);
    size_t k;

    if (root == NULL || !cJSON_IsObject(root)) {
        fail_msg("not a JSON object: %.200s", line);
    }
    assert_int_equal(cJSON_GetArraySize(root), (int)(sizeof shape / sizeof shape[0]));
    for (k = 0; k < sizeof shape / sizeof shape[0]; k++) {
        const cJSON *v = cJSON_GetObjectItemCaseSensitive(root, shape[k].key);
        int rows = shape[k].rows < 0 ? n : shape[k].rows;
        int cols = shape[k].cols < 0 ? n : shape[k].cols;
        const cJSON *row, *el;
        if (v == NULL) {
            fail_msg("output lacks \"%s\": %.200s", shape[k].key, line);
        }
        assert_true(cJSON_IsArray(v));
        if (rows == 0) {
            assert_int_equal(cJSON_GetArraySize(v), cols);
            cJSON_ArrayForEach(el, v) { assert_true(cJSON_IsNumber(el)); }
            continue;
        }
        assert_int_equal(cJSON_GetArraySize(v), rows);
        cJSON_ArrayForEach(row, v)
        {
            assert_true(cJSON_IsArray(row));
            assert_int_equal(cJSON_GetArraySize(row), cols);
            cJSON_ArrayForEach(el, row) { assert_true(cJSON_IsNumber(el)); }
        }
    }
    cJSON_Delete(root);
}

/* Asserts that line is exactly {"error":"<message>"} and the message contains word. */
static void assert_error_line(const char *line, const char *word)
{
    cJSON *root = cJSON_Parse(line);
    const cJSON *e;
    if (root == NULL || !cJSON_IsObject(root)) {
        fail_msg("not a JSON object: %.200s", line);
    }
    assert_int_equal(cJSON_GetArraySize(root), 1);
    e = cJSON_GetObjectItemCaseSensitive(root, "error");
    if (!cJSON_IsString(e) || !sbms_test_contains(e->valuestring, word)) {
        fail_msg("expected an error with \"%s\", got: %.200s", word, line);
    }
    cJSON_Delete(root);
}

/* Verifies: SBMS-IF-001 */
static void test_sbms_eval_good_lines_give_results_and_exit_0(void **state)
{
    run_t r;
    (void)state;

    run_table1(&r, "{\"q\":[0,0,0,0,0,0]}\n"
                   "{\"q\":[0.1,-0.2,0.3,-0.4,0.5,-0.6], \"qd\":[0.1,0.2,0.3,0.4,0.5,0.6]}\n"
                   "{\"base_twist\":[0.01,0.02,0.03,0.1,0.2,0.3], \"q\":[1,1,1,1,1,1],"
                   " \"qd\":[1,0,0,0,0,0]}\n");

    assert_int_equal(r.status, 0);
    assert_int_equal(r.n_lines, 3);
    assert_result_line(r.lines[0], N_TABLE1);
    assert_result_line(r.lines[1], N_TABLE1);
    assert_result_line(r.lines[2], N_TABLE1);
    assert_string_equal(r.err, "");
    run_free(&r);
}

/* Verifies: SBMS-IF-001 */
static void test_sbms_eval_echoes_a_given_base_twist_exactly(void **state)
{
    run_t r;
    cJSON *root;
    const cJSON *el;
    static const double twist[6] = {0.1, -0.2, 1e-7, 0.30000000000000004, 2.5, -1.0 / 3.0};
    char input[512];
    int i = 0;
    (void)state;

    snprintf(input, sizeof input,
             "{\"q\":[0.3,0.2,0.1,0,0,0],\"base_twist\":[%.17g,%.17g,%.17g,%.17g,%.17g,%.17g]}\n",
             twist[0], twist[1], twist[2], twist[3], twist[4], twist[5]);
    run_table1(&r, input);

    assert_int_equal(r.status, 0);
    assert_int_equal(r.n_lines, 1);
    root = cJSON_Parse(r.lines[0]);
    assert_non_null(root);
    cJSON_ArrayForEach(el, cJSON_GetObjectItemCaseSensitive(root, "base_twist"))
    {
        /* 17 significant digits: the double comes back bit for bit */
        assert_true(el->valuedouble == twist[i]);
        i++;
    }
    assert_int_equal(i, 6);
    cJSON_Delete(root);
    run_free(&r);
}

/* Verifies: SBMS-IF-002 */
static void test_sbms_eval_bad_lines_give_error_lines_in_place_and_exit_1(void **state)
{
    static const struct {
        const char *input, *word;
    } lines[] = {
        {"{\"q\":[0,0,0,0,0,0]}", NULL},
        {"{\"q\":[0,0,0", "invalid JSON"},
        {"", "empty"},
        {"{\"qd\":[0,0,0,0,0,0]}", "q: missing"},
        {"{\"q\":[0,0,0,0,0]}", "q: wrong size"},
        {"{\"q\":[0,0,0,0,0,0,0]}", "q: wrong size"},
        {"{\"q\":{\"a\":1}}", "q: wrong size"},
        {"{\"q\":[0,0,0,0,0,\"0\"]}", "q: element 5 is not a number"},
        {"{\"q\":[0,0,0,0,0,0],\"qd\":[0,0,1e999,0,0,0]}", "qd: element 2 is not finite"},
        {"{\"q\":[0,0,0,0,0,0],\"base_twist\":[0,0,0]}", "base_twist: wrong size"},
        {"{\"q\":[0,0,0,0,0,0],\"base_twist\":[0,0,0,0,0,-1e999]}", "base_twist: element 5"},
        {"{\"q\":[0,0,0,0,0,0],\"qdot\":[0,0,0,0,0,0]}", "unknown key"},
        /* cJSON would end the key at \u0000 and read "q" */
        {"{\"q\\u0000x\":[0,0,0,0,0,0]}", "invalid JSON: \\u0000 escape at column 4"},
        {"{\"q\":[0,0,0,0,0,0],\"a\\\\u0000\":1}", "unknown key \"a\\u0000\""},
        {"{\"q\":[0,0,0,0,0,0],\"q\":[1,1,1,1,1,1]}", "duplicate"},
        {"[0,0,0,0,0,0]", "object"},
        {"{\"q\":[0,0,0,0,0,0]} trailing", "invalid JSON"},
        {"{\"q\":[1e308,0,0,0,0,0],\"qd\":[1e308,1e308,1e308,1e308,1e308,1e308]}", ""},
        {"{\"q\":[0.5,0.5,0.5,0.5,0.5,0.5]}", NULL},
    };
    char input[4096] = "";
    run_t r;
    size_t i;
    (void)state;

    for (i = 0; i < sizeof lines / sizeof lines[0]; i++) {
        strcat(input, lines[i].input);
        strcat(input, "\n");
    }
    run_table1(&r, input);

    assert_int_equal(r.status, 1);
    assert_int_equal(r.n_lines, (int)(sizeof lines / sizeof lines[0]));
    for (i = 0; i < sizeof lines / sizeof lines[0]; i++) {
        if (lines[i].word == NULL) {
            assert_result_line(r.lines[i], N_TABLE1);
        } else {
            assert_error_line(r.lines[i], lines[i].word);
        }
    }
    run_free(&r);
}

/* Verifies: SBMS-IF-002 */
static void test_sbms_eval_error_messages_are_valid_json(void **state)
{
    /* quotes, backslashes, control and non-ASCII bytes in an echoed key */
    static const char input[] = "{\"q\":[0,0,0,0,0,0],\"a\\\"b\\\\c\\u0001\xc3\xa9\":1}\n";
    run_t r;
    (void)state;

    run_table1(&r, input);

    assert_int_equal(r.status, 1);
    assert_int_equal(r.n_lines, 1);
    assert_error_line(r.lines[0], "unknown key");
    run_free(&r);
}

/* Verifies: SBMS-IF-001 */
static void test_sbms_eval_answers_a_last_line_without_newline_and_crlf(void **state)
{
    run_t r;
    (void)state;

    run_table1(&r, "{\"q\":[0,0,0,0,0,0]}\r\n{\"q\":[0,0,0,0,0,1]}");

    assert_int_equal(r.status, 0);
    assert_int_equal(r.n_lines, 2);
    assert_result_line(r.lines[0], N_TABLE1);
    assert_result_line(r.lines[1], N_TABLE1);
    run_free(&r);
}

/* The line-length limit of sbms-eval (its usage text): 64 KiB without the line end. */
#define LINE_LIMIT 65536

/* Verifies: SBMS-IF-002 */
static void test_sbms_eval_reads_lines_up_to_the_limit(void **state)
{
    const char *body = "{\"q\":[0,0,0,0,0,0]}";
    const size_t pad = LINE_LIMIT - strlen(body);
    char *input = malloc(2 * (LINE_LIMIT + 2) + 1);
    run_t r;
    (void)state;

    /* arrange: two lines of exactly the limit (leading white space), LF and CR LF */
    assert_non_null(input);
    memset(input, ' ', pad);
    strcpy(input + pad, body);
    strcat(input, "\n");
    memset(input + LINE_LIMIT + 1, ' ', pad);
    strcpy(input + LINE_LIMIT + 1 + pad, body);
    strcat(input, "\r\n");

    run(&r, "--model models/table1.json", input, strlen(input));

    assert_int_equal(r.status, 0);
    assert_int_equal(r.n_lines, 2);
    assert_result_line(r.lines[0], N_TABLE1);
    assert_result_line(r.lines[1], N_TABLE1);
    free(input);
    run_free(&r);
}

/* Verifies: SBMS-IF-002 */
static void test_sbms_eval_longer_line_is_an_error_line_and_the_next_is_read(void **state)
{
    const char *good = "{\"q\":[0,0,0,0,0,0]}\n";
    const size_t sizes[] = {LINE_LIMIT + 1, 10u * 1024u * 1024u};
    char *input = malloc(strlen(good) * 2 + sizes[1] + 2);
    size_t k;
    (void)state;
    assert_non_null(input);

    for (k = 0; k < 2; k++) {
        run_t r;
        size_t len;
        /* arrange: a good line, one line of white space one byte (or 10 MiB) too long,
         * a good line */
        strcpy(input, good);
        len = strlen(good);
        memset(input + len, ' ', sizes[k]);
        len += sizes[k];
        input[len++] = '\n';
        memcpy(input + len, good, strlen(good));
        len += strlen(good);

        run(&r, "--model models/table1.json", input, len);

        assert_int_equal(r.status, 1);
        assert_int_equal(r.n_lines, 3);
        assert_result_line(r.lines[0], N_TABLE1);
        assert_string_equal(r.lines[1], "{\"error\":\"line longer than 65536 bytes\"}");
        assert_result_line(r.lines[2], N_TABLE1);
        run_free(&r);
    }
    free(input);
}

/* Seconds on CLOCK_MONOTONIC. */
static double mono_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* Verifies: SBMS-MOD-006 */
static void test_sbms_eval_model_must_be_a_small_regular_file(void **state)
{
    char fifo[128], big[128], args[300];
    const struct {
        const char *path, *reason;
    } cases[] = {
        {"/dev/zero", "not a regular file"},    /* endless: read until memory ran out */
        {fifo, "not a regular file"},           /* no writer: open blocked for ever */
        {big, "larger than 1048576 bytes"},     /* 1 MiB + 1 byte of white space */
        {"/tmp", "Is a directory"},
    };
    FILE *f;
    size_t i;
    (void)state;

    snprintf(fifo, sizeof fifo, "%s/fifo", tmpdir);
    snprintf(big, sizeof big, "%s/big.json", tmpdir);
    assert_int_equal(mkfifo(fifo, 0600), 0);
    f = fopen(big, "wb");
    assert_non_null(f);
    for (i = 0; i < 1024u * 1024u + 1u; i++) {
        fputc(' ', f);
    }
    assert_int_equal(fclose(f), 0);

    for (i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        run_t r;
        double t0, dt;
        /* the old reader hung or ran out of memory: give it 3 s, then a SIGKILL */
        snprintf(args, sizeof args, "--model '%s'", cases[i].path);
        t0 = mono_s();
        run(&r, args, "", 0);
        dt = mono_s() - t0;
        /* a hang ends in the SIGKILL (not exit 2); the wall time is the host's as much as
           the reader's: printed on a failure, not bounded */
        if (r.status != 2 || !sbms_test_contains(r.err, cases[i].reason)) {
            fail_msg("sbms-eval --model %s: exit %d after %.2f s (expected 2), stderr: %s",
                     cases[i].path, r.status, dt, r.err);
        }
        run_free(&r);
    }
}

/* Verifies: SBMS-IF-002 */
static void test_sbms_eval_empty_input_gives_no_output_and_exit_0(void **state)
{
    run_t r;
    (void)state;
    run_table1(&r, "");
    assert_int_equal(r.status, 0);
    assert_int_equal(r.n_lines, 0);
    run_free(&r);
}

/* Verifies: SBMS-IF-002, SBMS-ERR-001 */
static void test_sbms_eval_bad_model_or_arguments_exit_2(void **state)
{
    static const struct {
        const char *args, *stderr_word;
    } cases[] = {
        {"--model models/bad/zero_axis.json", "links[0].axis"},
        {"--model models/bad/malformed.json", "parse"},
        {"--model /nonexistent/model.json", "/nonexistent/model.json"},
        {"", "--model"},
        {"--model", "--model"},
        {"--model models/table1.json --bogus", "--bogus"},
        {"models/table1.json", "models/table1.json"},
    };
    size_t i;
    (void)state;

    for (i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        run_t r;
        run(&r, cases[i].args, "{\"q\":[0,0,0,0,0,0]}\n", 20);
        if (r.status != 2 || r.n_lines != 0 || !sbms_test_contains(r.err, cases[i].stderr_word)) {
            fail_msg("sbms-eval %s: exit %d, %d output lines, stderr: %s", cases[i].args,
                     r.status, r.n_lines, r.err);
        }
        run_free(&r);
    }
}

static int any_line_contains(const run_t *r, const char *word)
{
    int i;
    for (i = 0; i < r->n_lines; i++) {
        if (sbms_test_contains(r->lines[i], word)) {
            return 1;
        }
    }
    return 0;
}

/* Verifies: SBMS-IF-002 */
static void test_sbms_eval_help_exits_0(void **state)
{
    run_t r;
    (void)state;
    run(&r, "--help", "", 0);
    assert_int_equal(r.status, 0);
    assert_true(r.n_lines > 0);
    assert_true(sbms_test_contains(r.lines[0], "usage: sbms-eval --model FILE"));
    assert_true(any_line_contains(&r, "empty line"));
    run_free(&r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sbms_eval_good_lines_give_results_and_exit_0),
        cmocka_unit_test(test_sbms_eval_echoes_a_given_base_twist_exactly),
        cmocka_unit_test(test_sbms_eval_bad_lines_give_error_lines_in_place_and_exit_1),
        cmocka_unit_test(test_sbms_eval_error_messages_are_valid_json),
        cmocka_unit_test(test_sbms_eval_answers_a_last_line_without_newline_and_crlf),
        cmocka_unit_test(test_sbms_eval_reads_lines_up_to_the_limit),
        cmocka_unit_test(test_sbms_eval_longer_line_is_an_error_line_and_the_next_is_read),
        cmocka_unit_test(test_sbms_eval_model_must_be_a_small_regular_file),
        cmocka_unit_test(test_sbms_eval_empty_input_gives_no_output_and_exit_0),
        cmocka_unit_test(test_sbms_eval_bad_model_or_arguments_exit_2),
        cmocka_unit_test(test_sbms_eval_help_exits_0),
    };
    return cmocka_run_group_tests_name("sbms_eval", tests, setup, teardown);
}
