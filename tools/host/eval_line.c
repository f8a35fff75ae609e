/**
 * @file eval_line.c
 * @brief The per-line handler of sbms-eval (see sbms_eval_line.h): request parsing, the
 *        core's evaluation and the answer text.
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
#include "sbms/task.h"
#include "sbms_eval_line.h"
#include "sbms_json_text.h"

#define ERR_MAX SBMS_EVAL_ERR_MAX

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

/* ---- output text ---------------------------------------------------------------------- */

/* The answer text grows in the evaluator (sbms_eval_t: s, len, cap, oom). */
static void sb_vprintf(sbms_eval_t *b, const char *fmt, va_list ap)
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

static void sb_printf(sbms_eval_t *b, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    sb_vprintf(b, fmt, ap);
    va_end(ap);
}

static void sb_reset(sbms_eval_t *b)
{
    b->len = 0;
    if (b->cap > 0) {
        b->s[0] = '\0';
    }
}

/* "key":[x0,x1,...] */
static void put_vec(sbms_eval_t *b, const char *key, const sbms_real *x, int n)
{
    int i;
    sb_printf(b, "\"%s\":[", key);
    for (i = 0; i < n; i++) {
        sb_printf(b, "%s%.17g", i > 0 ? "," : "", (double)x[i]);
    }
    sb_printf(b, "]");
}

/* "key":[[row 0],[row 1],...] for rows x cols entries with row stride ld */
static void put_mat(sbms_eval_t *b, const char *key, const sbms_real *x, int rows, int cols, int ld)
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
static void put_error(sbms_eval_t *b, const char *msg)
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
    sbms_real base_pose[7];      /* p_I_b (3), quat_I_b (w, x, y, z) */
    int have_base_pose;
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
    {
        /* cJSON ends a string at \u0000: a key "q\u0000x" would be read as "q" */
        size_t pos;
        if (sbms_json_nul_escape(line, &pos)) {
            snprintf(err, ERR_MAX, "invalid JSON: \\u0000 escape at column %zu", pos + 1);
            return -1;
        }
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
            strcmp(it->string, "base_twist") != 0 && strcmp(it->string, "base_pose") != 0) {
            char key[40];
            safe_key(key, it->string);
            snprintf(err, ERR_MAX, "unknown key \"%s\" (expected q, qd, base_twist, base_pose)", key);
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
    if (get_vec(root, "base_pose", 7, req->base_pose, &req->have_base_pose, err) != 0) {
        goto done;
    }
    if (req->have_base_pose) {
        const sbms_real *qb = req->base_pose + 3;
        const double nn = sqrt((double)(qb[0] * qb[0] + qb[1] * qb[1] + qb[2] * qb[2] + qb[3] * qb[3]));
        if (!(nn > 1e-6) || !isfinite(nn)) {
            snprintf(err, ERR_MAX, "base_pose: the quaternion (elements 3..6) has zero length");
            goto done;
        }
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
    int have_task;               /* a base pose was given: task is written */
    sbms_task_t task;            /* inertial EE pose, J*_I, J*' qd */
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
    r->have_task = req->have_base_pose;
    if (st == SBMS_OK && req->have_base_pose) {
        step = "sbms_task_eval";
        st = sbms_task_eval(&r->kin, &r->mass, &r->bias, &r->jac, req->qd, req->base_pose,
                            req->base_pose + 3, &r->task);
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
static int put_result(sbms_eval_t *b, int n, const result_t *r, char err[ERR_MAX])
{
    /* every output, in the order of docs/design.md#5-sbms-eval-the-core-as-a-command */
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
        /* with a base pose only (docs/design-notes.md, "sbms-eval with a base pose") */
        {"ee_I", r->task.p_I_ee, 0, 3, 0},
        {"quat_I_ee", r->task.quat_I_ee, 0, 4, 0},
        {"Jstar_I", &r->task.Jstar_I[0][0], 6, n, SBMS_MAX_DOF},
        {"Jstar_dot_qd", r->task.xdd_bias_I, 0, 6, 0},
    };
    const size_t n_out = r->have_task ? sizeof out / sizeof out[0] : sizeof out / sizeof out[0] - 4;
    size_t k;

    /* bare nan/inf would not be JSON: check everything before writing anything */
    for (k = 0; k < n_out; k++) {
        int ok = out[k].rows == 0 ? finite_block(out[k].x, 1, out[k].cols, out[k].cols)
                                  : finite_block(out[k].x, out[k].rows, out[k].cols, out[k].ld);
        if (!ok) {
            snprintf(err, ERR_MAX, "output %s is not finite", out[k].key);
            return -1;
        }
    }
    sb_reset(b);
    sb_printf(b, "{");
    for (k = 0; k < n_out; k++) {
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


/* ---- the handler ---------------------------------------------------------------------- */

int sbms_eval_init(sbms_eval_t *ev, const sbms_model_t *model)
{
    cJSON_Hooks hooks;

    memset(ev, 0, sizeof *ev);
    ev->model = model;
    ev->res = malloc(sizeof(result_t));
    ev->cap = 4096;
    ev->s = malloc(ev->cap);
    if (ev->res == NULL || ev->s == NULL) {
        sbms_eval_free(ev);
        return -1;
    }
    ev->s[0] = '\0';
    hooks.malloc_fn = counting_malloc;
    hooks.free_fn = free;
    cJSON_InitHooks(&hooks);
    return 0;
}

void sbms_eval_free(sbms_eval_t *ev)
{
    free(ev->res);
    free(ev->s);
    ev->res = NULL;
    ev->s = NULL;
    ev->len = 0;
    ev->cap = 0;
}

int sbms_eval_error(sbms_eval_t *ev, const char *msg)
{
    put_error(ev, msg);
    return ev->oom ? -1 : 1;
}

int sbms_eval_line(sbms_eval_t *ev, const char *line, size_t len)
{
    char err[ERR_MAX];
    request_t req;

    memset(&req, 0, sizeof req);
    if (parse_request(line, len, ev->model->n, &req, err) != 0 ||
        evaluate(ev->model, &req, ev->res, err) != 0 ||
        put_result(ev, ev->model->n, ev->res, err) != 0) {
        return sbms_eval_error(ev, err);
    }
    return ev->oom ? -1 : 0;
}
