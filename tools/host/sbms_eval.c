/**
 * @file sbms_eval.c
 * @brief sbms-eval: the firmware core as a line-oriented command (DESIGN.md section 5).
 *
 * For each line of standard input, a JSON object {"q":[n], "qd":[n], "base_twist":[6]}
 * ("qd" and "base_twist" optional), one JSON line on standard output: the core's H*_q, c*,
 * momentum matrices, base twist, Jacobians, end-effector point and ellipsoid radii, or
 * {"error":"..."} for a line that cannot be evaluated. Numbers are printed with 17
 * significant digits, so every double survives the round trip exactly.
 *
 * Exit status: 0 if every line was evaluated, 1 if any line failed, 2 for bad arguments,
 * a bad model or an I/O error (message on standard error).
 */
#include <cjson/cJSON.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sbms/dyn.h"
#include "sbms/jac.h"
#include "sbms/kin.h"
#include "sbms/manip.h"
#include "sbms/model.h"
#include "sbms_model_json.h"

#define PROG "sbms-eval"

/* exit statuses */
enum { EXIT_ALL_OK = 0, EXIT_LINE_FAILED = 1, EXIT_USAGE = 2 };

/* room for one error message */
#define ERR_MAX 256

/* The longest input line read (bytes, without the line end): a longer line is answered
 * with an error line and skipped up to its end, so memory stays bounded whatever comes in.
 * A full request for 12 joints with 17-digit numbers is about 1 KiB. */
#define LINE_MAX_BYTES 65536
#define LINE_MAX_STR "65536"

/* set by the cJSON allocator when malloc fails, so that the parse error it causes is
 * reported as what it is */
static int g_oom = 0;

static void *counting_malloc(size_t size)
{
    void *p = malloc(size);
    if (p == NULL) {
        g_oom = 1;
    }
    return p;
}

static void usage(FILE *out)
{
    fprintf(out,
            "usage: " PROG " --model FILE\n"
            "\n"
            "Evaluates the sbms firmware core for the model in FILE (models/NAME.json) on every\n"
            "line of standard input and writes one JSON line per input line to standard\n"
            "output, flushed at once, so it can be driven line by line.\n"
            "\n"
            "input line:  {\"q\":[n], \"qd\":[n], \"base_twist\":[6]}\n"
            "             q in rad; qd in rad/s, optional (default 0); base_twist optional:\n"
            "             [v0 (m/s); w0 (rad/s)] of the base CoM in the base frame. Without\n"
            "             it the base moves with zero total momentum.\n"
            "output line: {\"Hstar\":[[n x n]], \"cstar\":[n], \"Hb\":[[3 x 3]],\n"
            "              \"Hbq\":[[3 x n]], \"JTb\":[[3 x n]], \"r0g\":[3],\n"
            "              \"base_twist\":[6], \"J\":[[6 x n]], \"Jstar\":[[6 x n]],\n"
            "              \"ee\":[3], \"radii\":[3], \"radii_fixed\":[3]}\n"
            "             base_twist: the given one, else the one zero momentum implies;\n"
            "             radii: translational dynamic-manipulability ellipsoid (eq. 7)\n"
            "             with Jstar, ascending; radii_fixed: the same with J (base held).\n"
            "             Numbers have 17 significant digits.\n"
            "error line:  {\"error\":\"...\"} for a line that is not such an object (invalid\n"
            "             JSON, a missing q, a wrong size, a non-number or non-finite entry,\n"
            "             an unknown key), that the core rejects, or whose result is not\n"
            "             finite. An empty line is an error line too, so output line k\n"
            "             always answers input line k. Processing goes on after an error.\n"
            "             A line longer than " LINE_MAX_STR " bytes (without its end) gets\n"
            "             {\"error\":\"line longer than " LINE_MAX_STR " bytes\"} and is skipped\n"
            "             to its end; running out of memory on a line gets\n"
            "             {\"error\":\"out of memory\"}. The model FILE must be a regular file\n"
            "             of at most 1048576 bytes.\n"
            "\n"
            "options:\n"
            "  --model FILE, --model=FILE  the model to evaluate (required)\n"
            "  -h, --help                  this text\n"
            "\n"
            "exit status: 0 all lines evaluated; 1 some line failed; 2 bad arguments, a bad\n"
            "model or an I/O error (message on standard error).\n");
}

/* ---- output text ---------------------------------------------------------------------- */

/* A growing output line. */
typedef struct {
    char *s;
    size_t len, cap;
    int oom;
} strbuf_t;

static void sb_vprintf(strbuf_t *b, const char *fmt, va_list ap)
{
    va_list ap2;
    int k;
    if (b->oom) {
        return;
    }
    va_copy(ap2, ap);
    k = vsnprintf(b->s + b->len, b->cap - b->len, fmt, ap2);
    va_end(ap2);
    if (k < 0) {
        b->oom = 1;
        return;
    }
    if ((size_t)k >= b->cap - b->len) {
        size_t cap = 2 * b->cap + (size_t)k + 1;
        char *grown = realloc(b->s, cap);
        if (grown == NULL) {
            b->oom = 1;
            return;
        }
        b->s = grown;
        b->cap = cap;
        vsnprintf(b->s + b->len, b->cap - b->len, fmt, ap);
    }
    b->len += (size_t)k;
}

static void sb_printf(strbuf_t *b, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    sb_vprintf(b, fmt, ap);
    va_end(ap);
}

static void sb_reset(strbuf_t *b)
{
    b->len = 0;
    if (b->cap > 0) {
        b->s[0] = '\0';
    }
}

/* "key":[x0,x1,...] */
static void put_vec(strbuf_t *b, const char *key, const sbms_real *x, int n)
{
    int i;
    sb_printf(b, "\"%s\":[", key);
    for (i = 0; i < n; i++) {
        sb_printf(b, "%s%.17g", i > 0 ? "," : "", (double)x[i]);
    }
    sb_printf(b, "]");
}

/* "key":[[row 0],[row 1],...] for rows x cols entries with row stride ld */
static void put_mat(strbuf_t *b, const char *key, const sbms_real *x, int rows, int cols, int ld)
{
    int i, j;
    sb_printf(b, "\"%s\":[", key);
    for (i = 0; i < rows; i++) {
        sb_printf(b, "%s[", i > 0 ? "," : "");
        for (j = 0; j < cols; j++) {
            sb_printf(b, "%s%.17g", j > 0 ? "," : "", (double)x[i * ld + j]);
        }
        sb_printf(b, "]");
    }
    sb_printf(b, "]");
}

/* Writes {"error":"msg"} with msg escaped as a JSON string. */
static void put_error(strbuf_t *b, const char *msg)
{
    const unsigned char *p;
    sb_reset(b);
    sb_printf(b, "{\"error\":\"");
    for (p = (const unsigned char *)msg; *p != '\0'; p++) {
        if (*p == '"' || *p == '\\') {
            sb_printf(b, "\\%c", *p);
        } else if (*p < 0x20 || *p >= 0x7f) {
            /* control and non-ASCII bytes as \u00XX: always valid JSON */
            sb_printf(b, "\\u%04x", *p);
        } else {
            sb_printf(b, "%c", *p);
        }
    }
    sb_printf(b, "\"}");
}

/* ---- input line ----------------------------------------------------------------------- */

/* One parsed input line. */
typedef struct {
    sbms_real q[SBMS_MAX_DOF];
    sbms_real qd[SBMS_MAX_DOF];
    sbms_real base_twist[6];
    int have_base_twist;
} request_t;

/* Reads key of obj as exactly n finite numbers; absent: *found = 0, no error. */
static int get_vec(const cJSON *obj, const char *key, int n, sbms_real *out, int *found,
                   char err[ERR_MAX])
{
    const cJSON *item = NULL, *it, *el;
    int i = 0;
    for (it = obj->child; it != NULL; it = it->next) {
        if (strcmp(it->string, key) == 0) {
            if (item != NULL) {
                snprintf(err, ERR_MAX, "%s: duplicate key", key);
                return -1;
            }
            item = it;
        }
    }
    *found = item != NULL;
    if (item == NULL) {
        return 0;
    }
    if (!cJSON_IsArray(item)) {
        snprintf(err, ERR_MAX, "%s: wrong size (expected an array of %d numbers)", key, n);
        return -1;
    }
    if (cJSON_GetArraySize(item) != n) {
        snprintf(err, ERR_MAX, "%s: wrong size (expected %d numbers, got %d)", key, n,
                 cJSON_GetArraySize(item));
        return -1;
    }
    for (el = item->child; el != NULL; el = el->next, i++) {
        if (!cJSON_IsNumber(el)) {
            snprintf(err, ERR_MAX, "%s: element %d is not a number", key, i);
            return -1;
        }
        if (!isfinite(el->valuedouble)) {
            snprintf(err, ERR_MAX, "%s: element %d is not finite", key, i);
            return -1;
        }
        out[i] = (sbms_real)el->valuedouble;
    }
    return 0;
}

/* Copies an input key into a message: printable ASCII only, at most 32 characters. */
static void safe_key(char out[40], const char *key)
{
    size_t i;
    for (i = 0; i < 32 && key[i] != '\0'; i++) {
        out[i] = (key[i] >= ' ' && key[i] < 127) ? key[i] : '?';
    }
    if (key[i] != '\0') {
        out[i++] = '.';
        out[i++] = '.';
        out[i++] = '.';
    }
    out[i] = '\0';
}

/* Parses one line into req; returns 0, or -1 with err set. */
static int parse_request(const char *line, size_t len, int n, request_t *req, char err[ERR_MAX])
{
    const char *end = NULL;
    const cJSON *it;
    cJSON *root;
    int found, rc = -1;

    if (len == 0) {
        snprintf(err, ERR_MAX, "empty line (expected a JSON object with \"q\")");
        return -1;
    }
    if (strlen(line) != len) {
        snprintf(err, ERR_MAX, "invalid JSON: NUL byte at column %zu", strlen(line) + 1);
        return -1;
    }
    g_oom = 0;
    root = cJSON_ParseWithOpts(line, &end, 1);
    if (root == NULL && g_oom) {
        snprintf(err, ERR_MAX, "out of memory");
        return -1;
    }
    if (root == NULL) {
        size_t col = (end != NULL && end >= line) ? (size_t)(end - line) + 1 : 1;
        snprintf(err, ERR_MAX, "invalid JSON at column %zu", col);
        return -1;
    }
    if (!cJSON_IsObject(root)) {
        snprintf(err, ERR_MAX, "expected a JSON object with \"q\"");
        goto done;
    }
    /* a misspelt key would silently change the answer: reject what is not ours */
    for (it = root->child; it != NULL; it = it->next) {
        if (strcmp(it->string, "q") != 0 && strcmp(it->string, "qd") != 0 &&
            strcmp(it->string, "base_twist") != 0) {
            char key[40];
            safe_key(key, it->string);
            snprintf(err, ERR_MAX, "unknown key \"%s\" (expected q, qd, base_twist)", key);
            goto done;
        }
    }
    if (get_vec(root, "q", n, req->q, &found, err) != 0) {
        goto done;
    }
    if (!found) {
        snprintf(err, ERR_MAX, "q: missing");
        goto done;
    }
    if (get_vec(root, "qd", n, req->qd, &found, err) != 0) {
        goto done;
    }
    if (!found) {
        memset(req->qd, 0, sizeof req->qd);
    }
    if (get_vec(root, "base_twist", 6, req->base_twist, &req->have_base_twist, err) != 0) {
        goto done;
    }
    rc = 0;
done:
    cJSON_Delete(root);
    return rc;
}

/* ---- evaluation ----------------------------------------------------------------------- */

/* Everything one line computes. */
typedef struct {
    sbms_kin_t kin;
    sbms_mass_t mass;
    sbms_bias_t bias;
    sbms_jac_t jac;
    sbms_ellipsoid_t ell;        /* with Jstar */
    sbms_ellipsoid_t ell_fixed;  /* with J */
    sbms_real base_twist[6];
} result_t;

/* Returns 0, or -1 with err naming the core call that failed and its status. */
static int evaluate(const sbms_model_t *model, const request_t *req, result_t *r,
                    char err[ERR_MAX])
{
    sbms_status_t st;
    const char *step;

    step = "sbms_kin_forward";
    st = sbms_kin_forward(model, req->q, &r->kin);
    if (st == SBMS_OK) {
        step = "sbms_dyn_mass";
        st = sbms_dyn_mass(model, &r->kin, &r->mass);
    }
    if (st == SBMS_OK) {
        step = "sbms_dyn_factor";
        st = sbms_dyn_factor(&r->mass);
    }
    if (st == SBMS_OK) {
        step = "sbms_dyn_bias";
        st = sbms_dyn_bias(model, &r->kin, &r->mass, req->qd,
                           req->have_base_twist ? req->base_twist : NULL, &r->bias);
    }
    if (st == SBMS_OK) {
        if (req->have_base_twist) {
            memcpy(r->base_twist, req->base_twist, sizeof r->base_twist);
        } else {
            step = "sbms_dyn_zero_momentum_twist";
            st = sbms_dyn_zero_momentum_twist(&r->mass, req->qd, r->base_twist);
        }
    }
    if (st == SBMS_OK) {
        step = "sbms_jac_ee";
        st = sbms_jac_ee(&r->kin, &r->mass, &r->jac);
    }
    if (st == SBMS_OK) {
        step = "sbms_manip_ellipsoid(Jstar)";
        st = sbms_manip_ellipsoid(&r->mass, &r->jac, SBMS_MANIP_FREE_BASE, &r->ell);
    }
    if (st == SBMS_OK) {
        step = "sbms_manip_ellipsoid(J)";
        st = sbms_manip_ellipsoid(&r->mass, &r->jac, SBMS_MANIP_BASE_HELD, &r->ell_fixed);
    }
    if (st != SBMS_OK) {
        snprintf(err, ERR_MAX, "%s: %s (status %d)", step, sbms_status_str(st), (int)st);
        return -1;
    }
    return 0;
}

/* Returns 1 if the rows x cols block with stride ld is all finite. */
static int finite_block(const sbms_real *x, int rows, int cols, int ld)
{
    int i, j;
    for (i = 0; i < rows; i++) {
        for (j = 0; j < cols; j++) {
            if (!isfinite(x[i * ld + j])) {
                return 0;
            }
        }
    }
    return 1;
}

/* Writes the output object of r, or returns -1 with err naming a non-finite output. */
static int put_result(strbuf_t *b, int n, const result_t *r, char err[ERR_MAX])
{
    /* every output, in the order of DESIGN.md section 5 */
    const struct {
        const char *key;
        const sbms_real *x;
        int rows, cols, ld; /* rows 0: a vector of cols entries */
    } out[] = {
        {"Hstar", &r->mass.Hstar[0][0], n, n, SBMS_MAX_DOF},
        {"cstar", r->bias.cstar, 0, n, 0},
        {"Hb", r->mass.Hb, 3, 3, 3},
        {"Hbq", &r->mass.Hbq[0][0], 3, n, SBMS_MAX_DOF},
        {"JTb", &r->mass.JTb[0][0], 3, n, SBMS_MAX_DOF},
        {"r0g", r->mass.r0g, 0, 3, 0},
        {"base_twist", r->base_twist, 0, 6, 0},
        {"J", &r->jac.J[0][0], 6, n, SBMS_MAX_DOF},
        {"Jstar", &r->jac.Jstar[0][0], 6, n, SBMS_MAX_DOF},
        {"ee", r->kin.p_b_ee, 0, 3, 0},
        {"radii", r->ell.radii, 0, 3, 0},
        {"radii_fixed", r->ell_fixed.radii, 0, 3, 0},
    };
    size_t k;

    /* bare nan/inf would not be JSON: check everything before writing anything */
    for (k = 0; k < sizeof out / sizeof out[0]; k++) {
        int ok = out[k].rows == 0 ? finite_block(out[k].x, 1, out[k].cols, out[k].cols)
                                  : finite_block(out[k].x, out[k].rows, out[k].cols, out[k].ld);
        if (!ok) {
            snprintf(err, ERR_MAX, "output %s is not finite", out[k].key);
            return -1;
        }
    }
    sb_reset(b);
    sb_printf(b, "{");
    for (k = 0; k < sizeof out / sizeof out[0]; k++) {
        sb_printf(b, "%s", k > 0 ? "," : "");
        if (out[k].rows == 0) {
            put_vec(b, out[k].key, out[k].x, out[k].cols);
        } else {
            put_mat(b, out[k].key, out[k].x, out[k].rows, out[k].cols, out[k].ld);
        }
    }
    sb_printf(b, "}");
    return 0;
}

/* ---- main ----------------------------------------------------------------------------- */

/*
 * Reads one line of f into line[LINE_MAX_BYTES + 2] (line end LF or CR LF removed,
 * NUL-terminated). Returns 1 with *len set, 2 for a line longer than LINE_MAX_BYTES
 * (consumed up to and including its end), 0 at the end of input with nothing read, -1 on
 * a read error. A last line without an end counts as a line.
 */
static int read_line(FILE *f, char line[LINE_MAX_BYTES + 2], size_t *len)
{
    size_t n = 0;
    int c, too_long = 0, any = 0;
    while ((c = getc(f)) != EOF) {
        any = 1;
        if (c == '\n') {
            break;
        }
        /* one byte beyond the limit: room for the CR of a CR LF end */
        if (n < LINE_MAX_BYTES + 1) {
            line[n++] = (char)c;
        } else {
            too_long = 1;
        }
    }
    if (ferror(f)) {
        return -1;
    }
    if (!any) {
        return 0;
    }
    if (!too_long && n > 0 && line[n - 1] == '\r') {
        n--;
    }
    if (n > LINE_MAX_BYTES) {
        too_long = 1;
    }
    line[too_long ? 0 : n] = '\0';
    *len = too_long ? 0 : n;
    return too_long ? 2 : 1;
}

int main(int argc, char **argv)
{
    const char *model_path = NULL;
    sbms_model_t model;
    char err[ERR_MAX];
    strbuf_t out = {NULL, 0, 0, 0};
    static char line[LINE_MAX_BYTES + 2];
    size_t len = 0;
    int got, i, any_failed = 0;
    cJSON_Hooks hooks;
    request_t req;
    result_t *res;

    for (i = 1; i < argc; i++) {
        if (strcmp(argv[i], "-h") == 0 || strcmp(argv[i], "--help") == 0) {
            usage(stdout);
            return EXIT_ALL_OK;
        } else if (strcmp(argv[i], "--model") == 0 && i + 1 < argc) {
            model_path = argv[++i];
        } else if (strncmp(argv[i], "--model=", 8) == 0 && argv[i][8] != '\0') {
            model_path = argv[i] + 8;
        } else {
            fprintf(stderr, PROG ": %s: %s\n", argv[i],
                    strcmp(argv[i], "--model") == 0 ? "needs a FILE" : "unknown argument");
            usage(stderr);
            return EXIT_USAGE;
        }
    }
    if (model_path == NULL) {
        fprintf(stderr, PROG ": --model FILE is required\n");
        usage(stderr);
        return EXIT_USAGE;
    }
    if (sbms_model_json_load(model_path, &model, err, sizeof err) != 0) {
        fprintf(stderr, PROG ": %s: %s\n", model_path, err);
        return EXIT_USAGE;
    }

    res = malloc(sizeof *res);
    out.cap = 4096;
    out.s = malloc(out.cap);
    if (res == NULL || out.s == NULL) {
        fprintf(stderr, PROG ": out of memory\n");
        return EXIT_USAGE;
    }

    hooks.malloc_fn = counting_malloc;
    hooks.free_fn = free;
    cJSON_InitHooks(&hooks);

    while ((got = read_line(stdin, line, &len)) > 0) {
        memset(&req, 0, sizeof req);
        if (got == 2) {
            snprintf(err, sizeof err, "line longer than " LINE_MAX_STR " bytes");
            put_error(&out, err);
            any_failed = 1;
        } else if (parse_request(line, len, model.n, &req, err) != 0 ||
            evaluate(&model, &req, res, err) != 0 ||
            put_result(&out, model.n, res, err) != 0) {
            put_error(&out, err);
            any_failed = 1;
        }
        if (out.oom) {
            fprintf(stderr, PROG ": out of memory\n");
            return EXIT_USAGE;
        }
        fputs(out.s, stdout);
        fputc('\n', stdout);
        if (fflush(stdout) != 0) {
            perror(PROG ": write");
            return EXIT_USAGE;
        }
    }
    if (got < 0) {
        perror(PROG ": read");
        return EXIT_USAGE;
    }
    free(out.s);
    free(res);
    return any_failed ? EXIT_LINE_FAILED : EXIT_ALL_OK;
}
