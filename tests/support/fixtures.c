/*
 * fixtures.c - shared helpers of the core's CMocka tests.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "fixtures.h"
#include "sbms_model_json.h"

const char *const fx_model_names[FX_NUM_MODELS] = {"table1", "arm7", "skew3", "onelink", "twolink"};

void fx_load_model(const char *name, sbms_model_t *model)
{
    char path[256];
    char err[256];
    snprintf(path, sizeof path, "models/%s.json", name);
    if (sbms_model_json_load(path, model, err, sizeof err) != 0) {
        fail_msg("cannot load %s: %s", path, err);
    }
}

void fx_scale_model(sbms_model_t *m, double s, double mu)
{
    int i, k;
    for (i = 0; i <= m->n; ++i) {
        m->body_mass[i] *= mu;
        for (k = 0; k < 9; ++k) {
            m->body_inertia[i][k] *= mu * s * s;
        }
        for (k = 0; k < 3; ++k) {
            m->body_a[i][k] *= s;
            m->body_b[i][k] *= s;
        }
    }
    for (i = 0; i < m->n; ++i) {
        m->joint_tau_max_Nm[i] *= mu * s * s;
    }
    assert_int_equal(sbms_model_prepare(m, NULL), SBMS_OK);
}

void fx_rng_seed(fx_rng_t *rng, uint64_t seed)
{
    rng->s = seed * 0x9E3779B97F4A7C15ull + 1u;
}

double fx_uniform(fx_rng_t *rng, double lo, double hi)
{
    uint64_t x = rng->s;
    x ^= x >> 12;
    x ^= x << 25;
    x ^= x >> 27;
    rng->s = x;
    x *= 0x2545F4914F6CDD1Dull;
    return lo + (hi - lo) * ((double)(x >> 11) * (1.0 / 9007199254740992.0));
}

void fx_uniform_vec(fx_rng_t *rng, double *x, int n, double lo, double hi)
{
    int i;
    for (i = 0; i < n; ++i) {
        x[i] = fx_uniform(rng, lo, hi);
    }
}

void fx_junk(void *p, size_t size)
{
    memset(p, 0xFF, size);
}

void fx_assert_close(double a, double b, double rtol, double atol, const char *what, int index)
{
    const double tol = atol + rtol * fabs(b);
    if (!(fabs(a - b) <= tol)) {
        fail_msg("%s[%d]: got %.17g, expected %.17g (|diff| %.3g > tol %.3g)", what, index, a, b,
                 fabs(a - b), tol);
    }
}

double fx_max_abs(const double *x, int n)
{
    double m = 0.0;
    int i;
    for (i = 0; i < n; ++i) {
        if (fabs(x[i]) > m) {
            m = fabs(x[i]);
        }
    }
    return m;
}

double fx_json_number(const char *json, const char *key)
{
    cJSON *root = cJSON_Parse(json), *item;
    double v;
    assert_non_null(root);
    item = cJSON_GetObjectItemCaseSensitive(root, key);
    if (!cJSON_IsNumber(item)) {
        print_error("no number '%s' in: %s\n", key, json);
        cJSON_Delete(root);
        fail();
    }
    v = item->valuedouble;
    cJSON_Delete(root);
    return v;
}
