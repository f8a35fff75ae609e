/*
 * fixtures.h - shared helpers of the core's CMocka tests: models, random states,
 * tolerance checks, junk-filled workspaces.
 *
 * Include after <stdarg.h>, <stddef.h>, <setjmp.h>, <stdint.h> and <cmocka.h>.
 */
#ifndef SBMS_TEST_FIXTURES_H
#define SBMS_TEST_FIXTURES_H

#include <stddef.h>
#include <stdint.h>

#include "sbms/model.h"

#define FX_PI 3.14159265358979323846

/** Loads models/<name>.json (tests run from the repository root); fails the test on error. */
void fx_load_model(const char *name, sbms_model_t *model);

/** Scales a model: every length by s, every mass by mu (inertias and torque limits by
 * mu s^2), and prepares it again; fails the test if it does not prepare. */
void fx_scale_model(sbms_model_t *m, double s, double mu);

/** The models every law is checked on: table1, arm7, skew3, onelink, twolink. */
extern const char *const fx_model_names[];
#define FX_NUM_MODELS 5

/** Deterministic pseudo-random generator (xorshift64*), one per test. */
typedef struct {
    uint64_t s;
} fx_rng_t;
void fx_rng_seed(fx_rng_t *rng, uint64_t seed);
/** Uniform in [lo, hi). */
double fx_uniform(fx_rng_t *rng, double lo, double hi);
/** Fills x[0..n) uniformly in [lo, hi). */
void fx_uniform_vec(fx_rng_t *rng, double *x, int n, double lo, double hi);

/** Fills memory with 0xFF bytes (NaN as doubles) so that reads of unset outputs show. */
void fx_junk(void *p, size_t size);

/** Fails the test unless |a - b| <= atol + rtol |b|, printing what, a, b. */
void fx_assert_close(double a, double b, double rtol, double atol, const char *what, int index);

/** The number under key in a JSON object text (a node's summary line); fails the test if
 * the text does not parse or has no number there. */
double fx_json_number(const char *json, const char *key);

/** Largest |x_i| of n values. */
double fx_max_abs(const double *x, int n);

#endif /* SBMS_TEST_FIXTURES_H */
