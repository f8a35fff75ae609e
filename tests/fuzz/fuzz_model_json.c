/**
 * @file fuzz_model_json.c
 * @brief libFuzzer target: bytes -> the JSON model loader (sbms_model_json_parse_buf,
 *        which validates and prepares the model) -> H*_q at a few pseudo-random q.
 *
 * Invariants (abort on violation): either the loader fails with a message of the form
 * "<field path>: <reason>" (a documented path, a reason with one of the documented words,
 * or an unknown key with one of the loader's lists of known keys;
 * "model: ..." from the core's own check would name no field and is a finding)
 * and leaves the model untouched, or it succeeds with 1 <= n <= SBMS_MAX_DOF, unit axes,
 * a total mass equal to the sum of the masses, and at three q (inside the joint limits,
 * drawn from a hash of the input) sbms_dyn_eval succeeds with a finite H*_q that is
 * symmetric and positive definite (sbms_dyn_factor, a Cholesky factorisation, succeeds).
 */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "fuzz_support.h"
#include "sbms/dyn.h"
#include "sbms_model_json.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* relative tolerance of the checks: a few units in the last place of sbms_real (the
 * target is also built with SBMS_REAL_FLOAT, as libsbms_float) */
#define REL_TOL ((double)sizeof(sbms_real) == (double)sizeof(double) ? 1e-12 : 1e-5)

/* the paths and reason words of sbms_model_json.h */
static int message_ok(const char *err)
{
    static const char *const tops[] = {"name:", "description:", "base.mass:", "base.inertia:",
                                       "base.b:", "base:", "links:", "-:"};
    static const char *const link_fields[] = {"mass:", "inertia:", "axis:", "a:", "b:",
                                              "limits.q:", "limits.qd:", "limits.tau:", "limits:"};
    static const char *const words[] = {"missing", "size", "finite", "positive", "symmetric",
                                        "definite", "triangle", "zero", "too many", "empty",
                                        "order", "parse", "range", "precision",
                                        /* the type of a whole member, and the buffer entry */
                                        "object", "array", "string", "duplicate", "memory",
                                        "given"};
    /* an unknown key: "<path>.<key>: unknown key (...)" with the key as given (any text, at
     * most 32 characters and "..."), so only the reason is checked: one of the loader's
     * lists of known keys, or the tree keys' own message */
    static const char *const unknown[] = {
        ": unknown key (known: name, description, base, links)",
        ": unknown key (known: mass, inertia, b)",
        ": unknown key (known: mass, inertia, axis, a, b, limits)",
        ": unknown key (known: q, qd, tau)",
        (": unknown key (kinematic trees are not supported yet: \"parent\", \"joint\" and \"ee\" "
         "belong to a tree format; this loader reads serial chains only)")};
    const char *reason = NULL;
    size_t k;

    for (k = 0; k < sizeof unknown / sizeof unknown[0]; ++k) {
        const size_t n = strlen(err), u = strlen(unknown[k]);
        if (n > u && strcmp(err + n - u, unknown[k]) == 0) {
            return 1;
        }
    }
    for (k = 0; k < sizeof tops / sizeof tops[0]; ++k) {
        if (strncmp(err, tops[k], strlen(tops[k])) == 0) {
            reason = err + strlen(tops[k]);
        }
    }
    if (reason == NULL && strncmp(err, "links[", 6) == 0) {
        const char *p = err + 6;
        while (*p >= '0' && *p <= '9') {
            p++;
        }
        if (p > err + 6 && p[0] == ']' && p[1] == ':') {
            reason = p + 2;
        } else if (p > err + 6 && p[0] == ']' && p[1] == '.') {
            for (k = 0; k < sizeof link_fields / sizeof link_fields[0]; ++k) {
                if (strncmp(p + 2, link_fields[k], strlen(link_fields[k])) == 0) {
                    reason = p + 2 + strlen(link_fields[k]);
                }
            }
        }
    }
    if (reason == NULL || reason[0] != ' ' || reason[1] == '\0') {
        return 0;
    }
    for (k = 0; k < sizeof words / sizeof words[0]; ++k) {
        if (strstr(reason, words[k]) != NULL) {
            return 1;
        }
    }
    return 0;
}

/* xorshift64 from an FNV-1a hash of the input: the same q for the same input */
static uint64_t next_rand(uint64_t *s)
{
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    return *s;
}

static void check_model(const sbms_model_t *m, uint64_t seed)
{
    static sbms_dyn_ws_t ws;
    sbms_real q[SBMS_MAX_DOF], qd[SBMS_MAX_DOF];
    double sum = 0.0;
    int b, i, j, k;

    FUZZ_CHECK(m->n >= 1 && m->n <= SBMS_MAX_DOF, "n %d", m->n);
    for (b = 0; b <= m->n; ++b) {
        sum += (double)m->body_mass[b];
    }
    FUZZ_CHECK(fabs((double)m->mass_total_kg - sum) <= REL_TOL * sum, "total mass %.17g, sum %.17g",
               (double)m->mass_total_kg, sum);
    for (j = 0; j < m->n; ++j) {
        const double len = sqrt((double)(m->joint_axis[j][0] * m->joint_axis[j][0]
                                         + m->joint_axis[j][1] * m->joint_axis[j][1]
                                         + m->joint_axis[j][2] * m->joint_axis[j][2]));
        FUZZ_CHECK(fabs(len - 1.0) < 1e3 * REL_TOL, "|axis %d| = %.17g", j, len);
    }
    memset(qd, 0, sizeof qd);
    for (k = 0; k < 3; ++k) {
        double hmax = 0.0;
        sbms_status_t st;
        for (j = 0; j < m->n; ++j) {
            const double u = (double)(next_rand(&seed) >> 11) * 0x1.0p-53;
            double lo = -3.14159, hi = 3.14159;
            if (m->joint_limited[j]) {
                lo = fmax(lo, (double)m->joint_q_min_rad[j]);
                hi = fmin(hi, (double)m->joint_q_max_rad[j]);
                if (lo > hi) {
                    lo = hi = (double)m->joint_q_min_rad[j];
                }
            }
            q[j] = (sbms_real)(lo + u * (hi - lo));
        }
        st = sbms_dyn_eval(m, q, qd, NULL, &ws);
        FUZZ_CHECK(st == SBMS_OK, "sbms_dyn_eval: %s", sbms_status_str(st));
        for (i = 0; i < m->n; ++i) {
            for (j = 0; j < m->n; ++j) {
                FUZZ_CHECK(isfinite((double)ws.mass.Hstar[i][j]), "H*[%d][%d] not finite", i, j);
                hmax = fmax(hmax, fabs((double)ws.mass.Hstar[i][j]));
            }
        }
        for (i = 0; i < m->n; ++i) {
            for (j = 0; j < i; ++j) {
                const double d = fabs((double)(ws.mass.Hstar[i][j] - ws.mass.Hstar[j][i]));
                FUZZ_CHECK(d <= REL_TOL * hmax, "H*[%d][%d] - H*[%d][%d] = %g (max %g)", i, j, j,
                           i, d, hmax);
            }
        }
        st = sbms_dyn_factor(&ws.mass);
        FUZZ_CHECK(st == SBMS_OK, "H* not positive definite: %s (n %d)", sbms_status_str(st),
                   m->n);
    }
}

/* Verifies: SBMS-QA-004, SBMS-MOD-002 */
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static sbms_model_t model, untouched;
    char err[256];
    uint64_t seed = UINT64_C(1469598103934665603);
    size_t k;

    for (k = 0; k < size; ++k) {
        seed = (seed ^ data[k]) * UINT64_C(1099511628211);
    }
    if (seed == 0) {
        seed = 1;
    }
    memset(&model, 0xa5, sizeof model);
    untouched = model;
    err[0] = '\0';
    if (sbms_model_json_parse_buf((const char *)data, size, &model, err, sizeof err) != 0) {
        FUZZ_CHECK(memcmp(&model, &untouched, sizeof model) == 0, "a failed load wrote the model");
        FUZZ_CHECK(err[0] != '\0' && strlen(err) < sizeof err, "no message");
        FUZZ_CHECK(message_ok(err), "message \"%s\" names no field or no reason", err);
        return 0;
    }
    FUZZ_CHECK(err[0] == '\0', "success with message \"%s\"", err);
    check_model(&model, seed);
    return 0;
}
