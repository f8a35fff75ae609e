/**
 * @file model_json.c
 * @brief Model loader: models/<name>.json -> sbms_model_t (see sbms_model_json.h).
 *
 * Two stages. This file checks the structure (presence, JSON types, array sizes, finite
 * numbers) and fills a local model; sbms_model_prepare() then checks the physics, and
 * its issue (field and body or joint index) is turned into the same "field path: reason"
 * message. The caller's model is written only when both stages pass.
 */
#include "sbms_model_json.h"
#include "sbms_file.h"
#include "sbms_json_text.h"

#include <cjson/cJSON.h>
#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* the bound that stands for "no limit" when one entry of "limits" is omitted */
#ifdef SBMS_REAL_FLOAT
#define UNBOUNDED FLT_MAX
#else
#define UNBOUNDED DBL_MAX
#endif

/* room for the longest field path: "links[11].limits." and an unknown key of at most
 * KEY_SHOWN_MAX characters (longer keys are cut, with "...") */
#define PATH_MAX_LEN 64
#define KEY_SHOWN_MAX 32

/*
 * Magnitude bounds of every number in a model (models/README.md, "Bounds"). They keep
 * every product the dynamics forms (m |r|^2 qd^2 over 12 links, the Cholesky factor of
 * H*_q, the norms of the axes) far inside double and float: with |r| <= 12 * 2 km,
 * m <= 1e6 kg and qd <= 1e3 rad/s the largest is about 1e6 * (2.4e4)^2 * 1e6 ~ 6e20,
 * against FLT_MAX ~ 3.4e38. A value outside them is rejected at read time, before any
 * arithmetic, with the field and the bound in the message; the core then checks the
 * physics (positive, symmetric, definite, triangle, zero axis, order).
 */
typedef struct {
    double lo, hi;      /* the closed range [lo, hi] (lo = -hi for symmetric bounds) */
    int positive;       /* 1: a value <= 0 is "not positive" (the core's word) */
    const char *unit;
} bound_t;

static const bound_t BOUND_MASS = {1e-6, 1e6, 1, "kg"};
static const bound_t BOUND_INERTIA = {-1e12, 1e12, 0, "kg m^2"};
static const bound_t BOUND_LENGTH = {-1e3, 1e3, 0, "m"};           /* a, b, base.b */
static const bound_t BOUND_AXIS = {-1e6, 1e6, 0, "(dimensionless)"};
static const bound_t BOUND_Q = {-1e3, 1e3, 0, "rad"};
static const bound_t BOUND_QD = {1e-9, 1e3, 1, "rad/s"};
static const bound_t BOUND_TAU = {1e-9, 1e9, 1, "N m"};

/* principal moments of every inertia: in [1e-12, 1e12] kg m^2, smallest / largest >= 1e-6
 * (a float has 7 digits: a body more slender than that is a point in float arithmetic) */
#define INERTIA_MOMENT_MIN 1e-12
#define INERTIA_RATIO_MIN 1e-6

/* Where messages go: the caller's buffer (may be NULL or of size 0). */
typedef struct {
    char *buf;
    size_t len;
} errbuf_t;

/* Writes "<path>: <reason>" into the error buffer and returns -1. */
static int fail(errbuf_t *e, const char *path, const char *fmt, ...)
{
    if (e->buf != NULL && e->len > 0) {
        int k = snprintf(e->buf, e->len, "%s: ", path);
        if (k >= 0 && (size_t)k < e->len) {
            va_list ap;
            va_start(ap, fmt);
            vsnprintf(e->buf + k, e->len - (size_t)k, fmt, ap);
            va_end(ap);
        }
    }
    return -1;
}

/* path = "<parent>.<key>", truncated to fit (known paths are at most 20 characters) */
static void join_path(char path[PATH_MAX_LEN], const char *parent, const char *key)
{
    size_t np = strlen(parent), nk = strlen(key);
    if (np > PATH_MAX_LEN - 2) {
        np = PATH_MAX_LEN - 2;
    }
    if (nk > PATH_MAX_LEN - 2 - np) {
        nk = PATH_MAX_LEN - 2 - np;
    }
    memcpy(path, parent, np);
    path[np] = '.';
    memcpy(path + np + 1, key, nk);
    path[np + 1 + nk] = '\0';
}

/* Known keys of each object of the format (models/README.md), NULL-terminated, and the
 * same list as the message shows it. "description" is free text at the top level, read as
 * a string and otherwise ignored. */
static const char *const KEYS_TOP[] = {"name", "description", "base", "links", NULL};
static const char *const KEYS_BASE[] = {"mass", "inertia", "b", NULL};
static const char *const KEYS_LINK[] = {"mass", "inertia", "axis", "a", "b", "limits", NULL};
static const char *const KEYS_LIMITS[] = {"q", "qd", "tau", NULL};
#define KEYS_TOP_TEXT "name, description, base, links"
#define KEYS_BASE_TEXT "mass, inertia, b"
#define KEYS_LINK_TEXT "mass, inertia, axis, a, b, limits"
#define KEYS_LIMITS_TEXT "q, qd, tau"

/* Keys of a future tree format (a link's parent body, its joint, end effectors): a file
 * that has them describes a branched system, which read as a serial chain gives wrong
 * numbers everywhere. */
static const char *const KEYS_TREE[] = {"parent", "joint", "ee", NULL};

static int in_list(const char *const *list, const char *key)
{
    for (; *list != NULL; list++) {
        if (strcmp(*list, key) == 0) {
            return 1;
        }
    }
    return 0;
}

/* A key as it is shown in a path: printable ASCII bytes (others '?'), at most
 * KEY_SHOWN_MAX of them, then "..." when cut; the empty key as "". The reference loader
 * shows it the same way. */
static void shown_key(char out[KEY_SHOWN_MAX + 4], const char *key)
{
    size_t i;
    if (key[0] == '\0') {
        memcpy(out, "\"\"", 3);
        return;
    }
    for (i = 0; i < KEY_SHOWN_MAX && key[i] != '\0'; i++) {
        unsigned char c = (unsigned char)key[i];
        out[i] = (c >= ' ' && c < 127) ? (char)c : '?';
    }
    if (key[i] != '\0') {
        memcpy(out + i, "...", 3);
        i += 3;
    }
    out[i] = '\0';
}

/*
 * Refuses the first key of obj (an object, at path; "" for the top level) that is not in
 * known (shown as known_text): "<path>.<key>: unknown key (...)". A loader that skipped it
 * would compute from a model other than the one the file describes.
 */
static int known_keys(errbuf_t *e, const cJSON *obj, const char *path,
                      const char *const *known, const char *known_text)
{
    const cJSON *it;
    for (it = obj->child; it != NULL; it = it->next) {
        char key[KEY_SHOWN_MAX + 4], kpath[PATH_MAX_LEN];
        if (in_list(known, it->string)) {
            continue;
        }
        shown_key(key, it->string);
        if (path[0] == '\0') {
            snprintf(kpath, sizeof kpath, "%s", key);
        } else {
            join_path(kpath, path, key);
        }
        if (in_list(KEYS_TREE, it->string)) {
            return fail(e, kpath, "unknown key (kinematic trees are not supported yet: "
                        "\"parent\", \"joint\" and \"ee\" belong to a tree format; "
                        "this loader reads serial chains only)");
        }
        return fail(e, kpath, "unknown key (known: %s)", known_text);
    }
    return 0;
}

/*
 * Looks up key in obj (an object). Sets *item to NULL when absent. A key given twice is
 * an error: which one counts would depend on the parser.
 */
static int member(errbuf_t *e, const cJSON *obj, const char *key, const char *path,
                  const cJSON **item)
{
    const cJSON *it;
    *item = NULL;
    for (it = obj->child; it != NULL; it = it->next) {
        if (it->string != NULL && strcmp(it->string, key) == 0) {
            if (*item != NULL) {
                return fail(e, path, "duplicate key");
            }
            *item = it;
        }
    }
    return 0;
}

/* Like member(), but absence is an error ("missing"). */
static int required(errbuf_t *e, const cJSON *obj, const char *key, const char *path,
                    const cJSON **item)
{
    if (member(e, obj, key, path, item) != 0) {
        return -1;
    }
    if (*item == NULL) {
        return fail(e, path, "missing");
    }
    return 0;
}

/*
 * Checks finite value x (element `what` of path, "" for a scalar) against bound b, in
 * double before any conversion to sbms_real. A value <= 0 of a positive quantity gets the
 * core's word ("must be positive"), anything else outside the range "outside [lo, hi]".
 */
static int in_bound(errbuf_t *e, const char *path, const char *what, double x, const bound_t *b)
{
    if (b->positive && !(x > 0.0)) {
        return fail(e, path, "%smust be positive (got %g)", what, x);
    }
    if (!(x >= b->lo && x <= b->hi)) {
        return fail(e, path, "%s%.9g outside the range [%g, %g] %s", what, x, b->lo, b->hi, b->unit);
    }
    return 0;
}

/* A JSON number that is finite (cJSON reads 1e999 as infinity) and within b. */
static int number(errbuf_t *e, const cJSON *item, const char *path, const bound_t *b,
                  sbms_real *out)
{
    if (!cJSON_IsNumber(item)) {
        return fail(e, path, "not a finite number");
    }
    if (!isfinite(item->valuedouble)) {
        return fail(e, path, "not a finite number (%g)", item->valuedouble);
    }
    if (in_bound(e, path, "", item->valuedouble, b) != 0) {
        return -1;
    }
    *out = (sbms_real)item->valuedouble;
    return 0;
}

/* An array of exactly n finite numbers, each within b. */
static int vector(errbuf_t *e, const cJSON *item, int n, const char *path, const bound_t *b,
                  sbms_real *out)
{
    const cJSON *el;
    int i = 0;
    if (!cJSON_IsArray(item)) {
        return fail(e, path, "wrong size (expected %d numbers, not an array)", n);
    }
    if (cJSON_GetArraySize(item) != n) {
        return fail(e, path, "wrong size (expected %d numbers, got %d)", n,
                    cJSON_GetArraySize(item));
    }
    for (el = item->child; el != NULL; el = el->next, i++) {
        if (cJSON_IsArray(el)) {
            return fail(e, path, "wrong size (expected %d numbers, element %d is an array)",
                        n, i);
        }
        if (!cJSON_IsNumber(el) || !isfinite(el->valuedouble)) {
            return fail(e, path, "element %d is not a finite number", i);
        }
        {
            char what[32];
            snprintf(what, sizeof what, "element %d: ", i);
            if (in_bound(e, path, what, el->valuedouble, b) != 0) {
                return -1;
            }
        }
        out[i] = (sbms_real)el->valuedouble;
    }
    return 0;
}

/* A 3x3 array of finite numbers within b, into a row-major 9-vector. */
static int matrix3(errbuf_t *e, const cJSON *item, const char *path, const bound_t *b,
                   sbms_real out[9])
{
    const cJSON *row;
    int i = 0;
    if (!cJSON_IsArray(item) || cJSON_GetArraySize(item) != 3) {
        return fail(e, path, "wrong size (expected 3x3 numbers)");
    }
    for (row = item->child; row != NULL; row = row->next, i++) {
        const cJSON *el;
        int j = 0;
        if (!cJSON_IsArray(row) || cJSON_GetArraySize(row) != 3) {
            return fail(e, path, "wrong size (expected 3x3 numbers, row %d is not 3 numbers)", i);
        }
        for (el = row->child; el != NULL; el = el->next, j++) {
            if (!cJSON_IsNumber(el) || !isfinite(el->valuedouble)) {
                return fail(e, path, "element [%d][%d] is not a finite number", i, j);
            }
            {
                char what[48];
                snprintf(what, sizeof what, "element [%d][%d]: ", i, j);
                if (in_bound(e, path, what, el->valuedouble, b) != 0) {
                    return -1;
                }
            }
            out[3 * i + j] = (sbms_real)el->valuedouble;
        }
    }
    return 0;
}

/* Reads required vector field key of obj (at parent) into out[n]. */
static int field_vector(errbuf_t *e, const cJSON *obj, const char *parent, const char *key,
                        int n, const bound_t *b, sbms_real *out)
{
    char path[PATH_MAX_LEN];
    const cJSON *item;
    join_path(path, parent, key);
    if (required(e, obj, key, path, &item) != 0) {
        return -1;
    }
    return vector(e, item, n, path, b, out);
}

/* Reads the mass, inertia and b shared by the base and the links (body index b), after
 * checking the object's keys against known. */
static int body(errbuf_t *e, const cJSON *obj, const char *parent, int b,
                const char *const *known, const char *known_text, sbms_model_t *m)
{
    char path[PATH_MAX_LEN];
    const cJSON *item;

    if (!cJSON_IsObject(obj)) {
        return fail(e, parent, "must be an object");
    }
    if (known_keys(e, obj, parent, known, known_text) != 0) {
        return -1;
    }
    join_path(path, parent, "mass");
    if (required(e, obj, "mass", path, &item) != 0 ||
        number(e, item, path, &BOUND_MASS, &m->body_mass[b]) != 0) {
        return -1;
    }
    join_path(path, parent, "inertia");
    if (required(e, obj, "inertia", path, &item) != 0 ||
        matrix3(e, item, path, &BOUND_INERTIA, m->body_inertia[b]) != 0) {
        return -1;
    }
    return field_vector(e, obj, parent, "b", 3, &BOUND_LENGTH, m->body_b[b]);
}

/* Reads the optional "limits" object of joint j. */
static int limits(errbuf_t *e, const cJSON *link, const char *parent, int j, sbms_model_t *m)
{
    char lpath[PATH_MAX_LEN], path[PATH_MAX_LEN];
    const cJSON *lim, *item;
    sbms_real q[2];

    join_path(lpath, parent, "limits");
    if (member(e, link, "limits", lpath, &lim) != 0) {
        return -1;
    }
    if (lim == NULL) {
        m->joint_limited[j] = 0;
        return 0;
    }
    if (!cJSON_IsObject(lim)) {
        return fail(e, lpath, "must be an object");
    }
    if (known_keys(e, lim, lpath, KEYS_LIMITS, KEYS_LIMITS_TEXT) != 0) {
        return -1;
    }
    m->joint_limited[j] = 1;
    m->joint_q_min_rad[j] = -UNBOUNDED;
    m->joint_q_max_rad[j] = UNBOUNDED;
    m->joint_qd_max_rad_s[j] = UNBOUNDED;
    m->joint_tau_max_Nm[j] = UNBOUNDED;

    join_path(path, lpath, "q");
    if (member(e, lim, "q", path, &item) != 0) {
        return -1;
    }
    if (item != NULL) {
        if (vector(e, item, 2, path, &BOUND_Q, q) != 0) {
            return -1;
        }
        m->joint_q_min_rad[j] = q[0];
        m->joint_q_max_rad[j] = q[1];
    }
    join_path(path, lpath, "qd");
    if (member(e, lim, "qd", path, &item) != 0 ||
        (item != NULL && number(e, item, path, &BOUND_QD, &m->joint_qd_max_rad_s[j]) != 0)) {
        return -1;
    }
    join_path(path, lpath, "tau");
    if (member(e, lim, "tau", path, &item) != 0 ||
        (item != NULL && number(e, item, path, &BOUND_TAU, &m->joint_tau_max_Nm[j]) != 0)) {
        return -1;
    }
    return 0;
}

/* Structural stage: the JSON tree into m (all checks except the physics). */
static int from_tree(errbuf_t *e, const cJSON *root, sbms_model_t *m)
{
    const cJSON *item, *base, *links, *link;
    int n, j = 0;

    if (!cJSON_IsObject(root)) {
        return fail(e, "-", "parse error: the top level is not a JSON object");
    }
    if (known_keys(e, root, "", KEYS_TOP, KEYS_TOP_TEXT) != 0) {
        return -1;
    }

    if (required(e, root, "name", "name", &item) != 0) {
        return -1;
    }
    if (!cJSON_IsString(item)) {
        return fail(e, "name", "must be a string");
    }
    if (strlen(item->valuestring) >= sizeof m->name) {
        return fail(e, "name", "too long (size at most %d characters)",
                    (int)sizeof m->name - 1);
    }
    strcpy(m->name, item->valuestring);

    /* free text, ignored */
    if (member(e, root, "description", "description", &item) != 0) {
        return -1;
    }
    if (item != NULL && !cJSON_IsString(item)) {
        return fail(e, "description", "must be a string");
    }

    if (required(e, root, "base", "base", &base) != 0 ||
        body(e, base, "base", 0, KEYS_BASE, KEYS_BASE_TEXT, m) != 0) {
        return -1;
    }

    if (required(e, root, "links", "links", &links) != 0) {
        return -1;
    }
    if (!cJSON_IsArray(links)) {
        return fail(e, "links", "must be an array");
    }
    n = cJSON_GetArraySize(links);
    if (n == 0) {
        return fail(e, "links", "empty (need at least 1 link)");
    }
    if (n > SBMS_MAX_DOF) {
        return fail(e, "links", "too many links (%d links, at most %d)", n, SBMS_MAX_DOF);
    }
    m->n = n;

    for (link = links->child; link != NULL; link = link->next, j++) {
        char path[PATH_MAX_LEN];
        snprintf(path, sizeof path, "links[%d]", j);
        if (body(e, link, path, j + 1, KEYS_LINK, KEYS_LINK_TEXT, m) != 0 ||
            field_vector(e, link, path, "axis", 3, &BOUND_AXIS, m->joint_axis[j]) != 0 ||
            field_vector(e, link, path, "a", 3, &BOUND_LENGTH, m->body_a[j + 1]) != 0 ||
            limits(e, link, path, j, m) != 0) {
            return -1;
        }
    }
    return 0;
}

/* Physics stage: the core's verdict, with its issue as a field path. */
static int prepare(errbuf_t *e, sbms_model_t *m)
{
    sbms_model_issue_t issue;
    sbms_status_t st = sbms_model_prepare(m, &issue);
    char path[PATH_MAX_LEN];
    const char *reason;

    if (st == SBMS_OK) {
        return 0;
    }
    if (st != SBMS_E_MODEL && st != SBMS_E_SIZE) {
        return fail(e, "model", "rejected by sbms_model_prepare: %s", sbms_status_str(st));
    }

    switch (issue.field) {
    case SBMS_FIELD_N:
        snprintf(path, sizeof path, "links");
        break;
    case SBMS_FIELD_MASS:
    case SBMS_FIELD_INERTIA:
    case SBMS_FIELD_A:
    case SBMS_FIELD_B:
        /* body index: 0 is the base, b >= 1 is links[b-1] */
        if (issue.index <= 0) {
            snprintf(path, sizeof path, "base.%s", sbms_model_field_str(issue.field));
        } else {
            snprintf(path, sizeof path, "links[%d].%s", issue.index - 1,
                     sbms_model_field_str(issue.field));
        }
        break;
    case SBMS_FIELD_AXIS:
    case SBMS_FIELD_LIMIT_Q:
    case SBMS_FIELD_LIMIT_QD:
    case SBMS_FIELD_LIMIT_TAU:
        /* joint index j is links[j] */
        snprintf(path, sizeof path, "links[%d].%s", issue.index,
                 sbms_model_field_str(issue.field));
        break;
    default:
        snprintf(path, sizeof path, "model");
        break;
    }

    if (issue.defect == SBMS_DEFECT_RANGE) {
        reason = "number of links out of range (size must be 1..SBMS_MAX_DOF)";
    } else {
        reason = sbms_model_defect_str(issue.defect);
    }
    return fail(e, path, "%s", reason);
}

/*
 * Eigenvalues of a symmetric 3x3 matrix (row-major), ascending, by the closed form of
 * the characteristic cubic (Smith 1961). Entries are bounded (|x| <= 1e12), so no
 * intermediate overflows.
 */
static void sym3_eigenvalues(const sbms_real a_r[9], double ev[3])
{
    double a[9], q, p1, p2, p, b[9], r, phi;
    int i;
    for (i = 0; i < 9; i++) {
        a[i] = (double)a_r[i];
    }
    p1 = a[1] * a[1] + a[2] * a[2] + a[5] * a[5];
    q = (a[0] + a[4] + a[8]) / 3.0;
    if (p1 == 0.0) {
        ev[0] = a[0];
        ev[1] = a[4];
        ev[2] = a[8];
    } else {
        p2 = (a[0] - q) * (a[0] - q) + (a[4] - q) * (a[4] - q) + (a[8] - q) * (a[8] - q) + 2.0 * p1;
        p = sqrt(p2 / 6.0);
        for (i = 0; i < 9; i++) {
            b[i] = (a[i] - ((i % 4 == 0) ? q : 0.0)) / p;
        }
        r = (b[0] * (b[4] * b[8] - b[5] * b[7]) - b[1] * (b[3] * b[8] - b[5] * b[6]) +
             b[2] * (b[3] * b[7] - b[4] * b[6])) / 2.0;
        phi = (r <= -1.0) ? acos(-1.0) / 3.0 : (r >= 1.0) ? 0.0 : acos(r) / 3.0;
        ev[2] = q + 2.0 * p * cos(phi);
        ev[0] = q + 2.0 * p * cos(phi + 2.0 * acos(-1.0) / 3.0);
        ev[1] = 3.0 * q - ev[0] - ev[2];
    }
    /* sort ascending */
    for (i = 0; i < 2; i++) {
        int k;
        for (k = 0; k < 2 - i; k++) {
            if (ev[k] > ev[k + 1]) {
                double t = ev[k];
                ev[k] = ev[k + 1];
                ev[k + 1] = t;
            }
        }
    }
}

/*
 * Conditioning stage, after the core has found every inertia symmetric and positive
 * definite: principal moments within [INERTIA_MOMENT_MIN, BOUND_INERTIA.hi] and
 * smallest / largest >= INERTIA_RATIO_MIN.
 */
static int conditioning(errbuf_t *e, const sbms_model_t *m)
{
    int b;
    for (b = 0; b <= m->n; b++) {
        char path[PATH_MAX_LEN];
        double ev[3];
        if (b == 0) {
            snprintf(path, sizeof path, "base.inertia");
        } else {
            snprintf(path, sizeof path, "links[%d].inertia", b - 1);
        }
        sym3_eigenvalues(m->body_inertia[b], ev);
        if (!(ev[0] >= INERTIA_MOMENT_MIN) || !(ev[2] <= BOUND_INERTIA.hi)) {
            return fail(e, path, "principal moments %g .. %g outside the range [%g, %g] kg m^2",
                        ev[0], ev[2], INERTIA_MOMENT_MIN, BOUND_INERTIA.hi);
        }
        if (!(ev[0] >= INERTIA_RATIO_MIN * ev[2])) {
            return fail(e, path, "principal moments %g .. %g: ratio %g below the range bound %g",
                        ev[0], ev[2], ev[0] / ev[2], INERTIA_RATIO_MIN);
        }
    }
    return 0;
}

/* 1-based line and column of offset pos in text. */
static void line_col(const char *text, size_t pos, int *line, int *col)
{
    size_t i;
    *line = 1;
    *col = 1;
    for (i = 0; i < pos && text[i] != '\0'; i++) {
        if (text[i] == '\n') {
            (*line)++;
            *col = 1;
        } else {
            (*col)++;
        }
    }
}

/* The parse stage, shared by _parse and _load (len: bytes of text, for NUL detection). */
static int parse(const char *text, size_t len, sbms_model_t *model, errbuf_t *e)
{
    const char *end = NULL;
    cJSON *root;
    sbms_model_t m;
    int rc;

    if (text == NULL || model == NULL) {
        return fail(e, "-", "parse error: no text or no model given");
    }
    if (strlen(text) != len) {
        int line, col;
        line_col(text, strlen(text), &line, &col);
        return fail(e, "-", "parse error at line %d, column %d: NUL byte in the text", line, col);
    }

    {
        size_t pos;
        if (sbms_json_nul_escape(text, &pos)) {
            int line, col;
            line_col(text, pos, &line, &col);
            return fail(e, "-", "parse error at line %d, column %d: a \\u0000 escape (a NUL "
                        "character) in a string", line, col);
        }
    }
    root = cJSON_ParseWithOpts(text, &end, 1);
    if (root == NULL) {
        int line, col;
        size_t pos = (end != NULL && end >= text) ? (size_t)(end - text) : 0;
        line_col(text, pos, &line, &col);
        if (text[pos] == '\0') {
            return fail(e, "-", "parse error at line %d, column %d: unexpected end of input",
                        line, col);
        }
        return fail(e, "-", "parse error at line %d, column %d: unexpected '%c'", line, col,
                    (text[pos] > ' ' && text[pos] < 127) ? text[pos] : '?');
    }

    /* fill a local copy, zeroed so unused entries are defined; publish only on success */
    memset(&m, 0, sizeof m);
    rc = from_tree(e, root, &m);
    cJSON_Delete(root);
    if (rc == 0) {
        rc = prepare(e, &m);
    }
    if (rc == 0) {
        rc = conditioning(e, &m);
    }
    if (rc == 0) {
        *model = m;
        if (e->buf != NULL && e->len > 0) {
            e->buf[0] = '\0';
        }
    }
    return rc;
}

int sbms_model_json_parse(const char *text, sbms_model_t *model, char *err, size_t err_len)
{
    errbuf_t e;
    e.buf = err;
    e.len = err_len;
    return parse(text, text != NULL ? strlen(text) : 0, model, &e);
}

int sbms_model_json_parse_buf(const char *text, size_t len, sbms_model_t *model, char *err,
                              size_t err_len)
{
    errbuf_t e;
    char *copy;
    int rc;

    e.buf = err;
    e.len = err_len;
    if (text == NULL) {
        return fail(&e, "-", "parse error: no text or no model given");
    }
    /* a NUL-terminated copy: the parser and the NUL-byte check need the terminator */
    copy = len < (size_t)-1 ? malloc(len + 1) : NULL;
    if (copy == NULL) {
        return fail(&e, "-", "out of memory");
    }
    memcpy(copy, text, len);
    copy[len] = '\0';
    rc = parse(copy, len, model, &e);
    free(copy);
    return rc;
}

int sbms_model_json_load(const char *path, sbms_model_t *model, char *err, size_t err_len)
{
    errbuf_t e;
    char *text;
    size_t len = 0;
    int rc;

    e.buf = err;
    e.len = err_len;
    if (path == NULL) {
        return fail(&e, "-", "no file given");
    }
    text = sbms_file_read(path, &len);
    if (text == NULL) {
        /* the caller names the file; the reason is the system's */
        if (err != NULL && err_len > 0) {
            snprintf(err, err_len, "cannot read: %s", sbms_file_strerror(errno));
        }
        return -1;
    }

    rc = parse(text, len, model, &e);
    free(text);
    return rc;
}
