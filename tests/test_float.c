/*
 * test_float.c - the single-precision core (-DSBMS_REAL_FLOAT) against the double core.
 *
 * This program is compiled with -DSBMS_REAL_FLOAT and linked with a float build of the
 * core and of the model loader (libsbms_float.a, mk/proofs.mk). The double values come
 * from the double core through float-ref (tests/proofs/float_ref.c), which writes, for
 * thousands of random states of every model, the inputs (already rounded to float, so
 * both builds see the same numbers) and H*_q, c* and the control law's torque. The only
 * other difference between the two runs is the model's parameters, which the float
 * loader rounds to float (relative 6e-8), as on a float target.
 *
 * For each model and quantity x in {H*_q, c*, tau} the norm-wise relative error
 * e = |x_float - x_double| / |x_double| (Frobenius norm for H*_q, 2-norm for vectors) is
 * measured over all states, and printed as median, p99 and max (the error budget).
 *
 * The bound. Unit roundoff u = 2^-24 = 6.0e-8 (SBMS_EPS = 2u = 1.2e-7). All three are
 * forward computations (no solve with H*_q: its spectral condition number, printed, is up
 * to 1.3e5 for arm7 while H*_q's error stays at 60 u), so the error of each is about
 * k u kappa, with k the length of its longest chain of flops and kappa the result's
 * cancellation factor, computed by float-ref in double:
 *   H*_q = H_q - H_qb M_bb^-1 H_bq         kappa = (|H_q| + |H_q - H*_q|) / |H*_q|
 *   c*, quadratic in the rates             kappa = |H*_q| |qd|^2 / |c*|
 *   tau = H*_q (qdd_d + Kv e_d + Kp e) + c*  kappa = (|H*_q| |(|qdd_d| + Kv|e_d| + Kp|e|)| + |c*|) / |tau|
 * Measured: e <= 40 u kappa in every state of every model (k ~ tens of flops), so the test
 * asserts e <= FLOAT_KAPPA_BOUND u kappa = 200 u kappa per state (5x margin). H*_q and tau
 * stay within 1e-4 in every state (max 3.8e-6 and 2.3e-5, kappa <= 20 and <= 900); c*
 * does not: it vanishes on a set of non-zero rates, where kappa and so e are unbounded
 * (max 2.4e-4 on twolink, kappa 1300). Hence FLOAT_REL_BOUND = 1e-4 = 1700 u bounds the
 * max for H*_q and tau and the 99th percentile for c* (max 4.7e-5, 2x margin).
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "float_common.h"

#include "sbms/ctrl.h"
#include "sbms_model_json.h"

#ifndef SBMS_REAL_FLOAT
#error "tests/test_float.c is the float build's test: compile it with -DSBMS_REAL_FLOAT"
#endif

/* norm-wise relative error allowed: the max over states for H*_q and tau, the 99th
   percentile for c* (see the bound above) */
#define FLOAT_REL_BOUND 1e-4
/* every state: e <= FLOAT_KAPPA_BOUND u kappa (kappa: the result's cancellation factor) */
#define FLOAT_KAPPA_BOUND 200.0

/* must match float_ref.c */
#define REF_WN_RAD_S 10.0f
#define REF_TAU_DEFAULT_NM 100.0f

/* the reference file: $SBMS_FLOAT_REF, else the path the build compiled in */
#ifndef SBMS_FLOAT_REF_DEFAULT
#define SBMS_FLOAT_REF_DEFAULT "build/host/tests/float_ref.txt"
#endif
/* the reference file: $SBMS_FLOAT_REF, else the default */
#define REF_PATH float_ref_path("SBMS_FLOAT_REF", SBMS_FLOAT_REF_DEFAULT)

/* the models, in the order float-ref was given them */
static const char *const float_models[] = {"table1", "arm7", "skew3", "onelink", "twolink"};
#define FLOAT_NUM_MODELS 5

enum { Q_HSTAR, Q_CSTAR, Q_TAU, NUM_QUANTITIES };
static const char *const quantity_names[NUM_QUANTITIES] = {"H*_q", "c*", "tau"};

/* skips to the header of model `index` and returns its n and count */
static void seek_model(FILE *f, int index, char *path, size_t path_size, int *n, int *count)
{
    char word[16], fmt[32];
    int m, k, skip;
    double x;

    assert_int_equal(fscanf(f, "%15s %d", word, &k), 2);
    assert_string_equal(word, "sbms-float-ref");
    assert_int_equal(k, 1);
    snprintf(fmt, sizeof fmt, "%%15s %%%us %%d %%d", (unsigned)(path_size - 1));
    for (m = 0; m <= index; ++m) {
        assert_int_equal(fscanf(f, fmt, word, path, n, count), 4);
        assert_string_equal(word, "model");
        assert_true(*n >= 1 && *n <= SBMS_MAX_DOF && *count >= 1);
        if (m < index) {
            skip = *count * (5 * *n + *n * *n + 2 * *n + 4);
            for (k = 0; k < skip; ++k) {
                assert_int_equal(fscanf(f, "%lf", &x), 1);
            }
        }
    }
}

/* Verifies: SBMS-CORE-011 */
static void test_float_core_is_single_precision(void **state)
{
    sbms_model_t model;
    char err[256];
    float sum = 0.0f;
    int i;
    (void)state;

    /* arrange / act: the float loader and sbms_model_prepare of the float core */
    assert_int_equal(sbms_model_json_load("models/table1.json", &model, err, sizeof err), 0);

    /* assert: this program and the library agree on the float layout of the model */
    assert_int_equal(sizeof(sbms_real), sizeof(float));
    assert_int_equal(model.n, 6);
    for (i = 0; i <= model.n; ++i) {
        sum += model.body_mass[i];
    }
    assert_true(fabsf(model.mass_total_kg - sum) <= 1e-5f * sum);
    assert_true(fabsf(model.mass_total_kg - 160.0f) <= 1e-3f);
}

/* The float build's reach bound (SBMS_MODEL_FLOAT_REACH_MAX_M, 20 m): table1 with a 1 km
 * base lever (FOUND_1KM, found by fuzz_model_json_float) is inside every bound of
 * models/README.md and loaded, but its float H*_q was not positive definite
 * (sbms_dyn_factor: SBMS_E_NOT_PD at 111 of 200 random q); now the loader names base.b.
 * Just inside the bound (reach 19 m) H*_q factors at every one of 500 random q; just
 * outside (20.5 m) sbms_model_prepare refuses with the field and body. */
#define FOUND_1KM "tests/fuzz/regressions/model_json_float/table1_base_b_1km.json"

/* Verifies: SBMS-MOD-010, SBMS-CORE-011 */
static void test_float_reach_bound(void **state)
{
    static sbms_dyn_ws_t ws;
    sbms_model_t model, inside, outside;
    sbms_model_issue_t issue;
    sbms_real q[SBMS_MAX_DOF], qd[SBMS_MAX_DOF];
    uint64_t s = 0x9e3779b97f4a7c15u;
    char err[256];
    int k, j;
    (void)state;

    /* act / assert: the fuzzer's model is refused, naming the base's lever */
    assert_int_not_equal(sbms_model_json_load(FOUND_1KM, &model, err, sizeof err), 0);
    assert_int_equal(strncmp(err, "base.b: ", 8), 0);
    assert_non_null(strstr(err, "20 m"));

    /* arrange: table1's reach is 6 m (0.5 base lever + 5 links of 1 m + the last a); its
     * base lever moved to 13.5 m (reach 19 m) and 15 m (20.5 m) */
    assert_int_equal(sbms_model_json_load("models/table1.json", &model, err, sizeof err), 0);
    inside = model;
    inside.body_b[0][0] = 13.5f;
    inside.body_b[0][2] = 0.0f;
    outside = inside;
    outside.body_b[0][0] = 15.0f;
    assert_int_equal(sbms_model_prepare(&outside, &issue), SBMS_E_MODEL);
    assert_int_equal(issue.field, SBMS_FIELD_B);
    assert_int_equal(issue.defect, SBMS_DEFECT_FLOAT_REACH);
    assert_int_equal(issue.index, 0);
    assert_int_equal(sbms_model_prepare(&inside, &issue), SBMS_OK);

    /* assert: inside the bound H*_q is positive definite (Cholesky) at random q */
    memset(qd, 0, sizeof qd);
    for (k = 0; k < 500; ++k) {
        for (j = 0; j < inside.n; ++j) {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            q[j] = (sbms_real)(-3.1 + 6.2 * (double)(s >> 11) * 0x1.0p-53);
        }
        assert_int_equal(sbms_dyn_eval(&inside, q, qd, NULL, &ws), SBMS_OK);
        assert_int_equal(sbms_dyn_factor(&ws.mass), SBMS_OK);
    }
}

/* Verifies: SBMS-MOD-010 */
static void test_float_reach_bound_names_the_longest_lever(void **state)
{
    /* the refusal names the longest of the levers that make the reach: table1 (levers of
     * at most 0.5 m) with link 3's a at 15 m (reach 20.5 m): a of body 3; with link 2's b
     * at 15 m instead: b of body 2; the last link's b is not a lever of the reach (the
     * end-effector offset), so 15 m there is inside the bound */
    sbms_model_t model, m;
    sbms_model_issue_t issue;
    char err[256];
    (void)state;
    assert_int_equal(sbms_model_json_load("models/table1.json", &model, err, sizeof err), 0);
    m = model;
    m.body_a[3][0] = 0.0f; m.body_a[3][1] = 0.0f; m.body_a[3][2] = 15.0f;
    assert_int_equal(sbms_model_prepare(&m, &issue), SBMS_E_MODEL);
    assert_int_equal(issue.field, SBMS_FIELD_A);
    assert_int_equal(issue.defect, SBMS_DEFECT_FLOAT_REACH);
    assert_int_equal(issue.index, 3);
    m = model;
    m.body_b[2][0] = 0.0f; m.body_b[2][1] = 0.0f; m.body_b[2][2] = 15.0f;
    assert_int_equal(sbms_model_prepare(&m, &issue), SBMS_E_MODEL);
    assert_int_equal(issue.field, SBMS_FIELD_B);
    assert_int_equal(issue.defect, SBMS_DEFECT_FLOAT_REACH);
    assert_int_equal(issue.index, 2);
    m = model;
    m.body_b[m.n][0] = 0.0f; m.body_b[m.n][1] = 15.0f; m.body_b[m.n][2] = 0.0f;
    assert_int_equal(sbms_model_prepare(&m, &issue), SBMS_OK);
}

/* Verifies: SBMS-CORE-011 */
static void test_float_matches_double(void **state)
{
    const int index = *(const int *)*state;
    static sbms_dyn_ws_t ws;
    sbms_model_t model;
    sbms_ctrl_gains_t gains;
    sbms_ctrl_out_t co;
    char path[512], err[256];
    double dq[5][SBMS_MAX_DOF], dH[SBMS_MAX_DOF * SBMS_MAX_DOF], dc[SBMS_MAX_DOF];
    double dtau[SBMS_MAX_DOF], cond, cond_max = 0.0, kap[NUM_QUANTITIES];
    double ratio_max[NUM_QUANTITIES] = {0.0, 0.0, 0.0}, kap_max[NUM_QUANTITIES] = {0.0, 0.0, 0.0};
    double stat[NUM_QUANTITIES][3];
    sbms_real fq[5][SBMS_MAX_DOF], fH[SBMS_MAX_DOF * SBMS_MAX_DOF], ftau[SBMS_MAX_DOF];
    double *errs[NUM_QUANTITIES], *conds;
    int n, count, k, i, j, v;
    FILE *f;

    /* arrange: the float model and gains, the reference file at this model */
    f = fopen(REF_PATH, "r");
    if (f == NULL) {
        fail_msg("cannot open %s (made by float-ref; run through make)", REF_PATH);
    }
    seek_model(f, index, path, sizeof path, &n, &count);
    assert_non_null(strstr(path, float_models[index]));
    assert_int_equal(sbms_model_json_load(path, &model, err, sizeof err), 0);
    assert_int_equal(model.n, n);
    assert_int_equal(sbms_ctrl_gains_default(&gains, &model, REF_WN_RAD_S, REF_TAU_DEFAULT_NM), SBMS_OK);
    for (v = 0; v < NUM_QUANTITIES; ++v) {
        errs[v] = malloc((size_t)count * sizeof(double));
        assert_non_null(errs[v]);
    }
    conds = malloc((size_t)count * sizeof(double));
    assert_non_null(conds);

    for (k = 0; k < count; ++k) {
        /* arrange: the state and reference (exact in float) and the double results */
        for (v = 0; v < 5; ++v) {
            float_read_vec(f, dq[v], n);
            for (j = 0; j < n; ++j) {
                fq[v][j] = (sbms_real)dq[v][j];
                assert_true((double)fq[v][j] == dq[v][j]);
            }
        }
        float_read_vec(f, dH, n * n);
        float_read_vec(f, dc, n);
        float_read_vec(f, dtau, n);
        float_read_vec(f, &cond, 1);
        float_read_vec(f, kap, NUM_QUANTITIES);

        /* act: the same with the float core */
        assert_int_equal(sbms_dyn_eval(&model, fq[0], fq[1], NULL, &ws), SBMS_OK);
        for (i = 0; i < n; ++i) {
            for (j = 0; j < n; ++j) {
                fH[i * n + j] = ws.mass.Hstar[i][j];
            }
        }
        errs[Q_HSTAR][k] = float_rel_err(dH, fH, n * n);
        errs[Q_CSTAR][k] = float_rel_err(dc, ws.bias.cstar, n);
        assert_int_equal(sbms_ctrl_step(&model, &gains, fq[0], fq[1], NULL, fq[2], fq[3], fq[4], &ws,
                                        ftau, &co),
                         SBMS_OK);
        errs[Q_TAU][k] = float_rel_err(dtau, co.tau_unsat_Nm, n);
        conds[k] = cond;
        cond_max = cond > cond_max ? cond : cond_max;
        for (v = 0; v < NUM_QUANTITIES; ++v) {
            const double r = errs[v][k] / (0x1.0p-24 * kap[v]);
            ratio_max[v] = r > ratio_max[v] ? r : ratio_max[v];
            kap_max[v] = kap[v] > kap_max[v] ? kap[v] : kap_max[v];
        }
    }
    fclose(f);

    /* assert: every state within K u kappa, and the norm-wise bound; print the budget rows */
    qsort(conds, (size_t)count, sizeof(double), float_cmp_double);
    for (v = 0; v < NUM_QUANTITIES; ++v) {
        qsort(errs[v], (size_t)count, sizeof(double), float_cmp_double);
        stat[v][0] = float_quantile(errs[v], count, 0.5);
        stat[v][1] = float_quantile(errs[v], count, 0.99);
        stat[v][2] = errs[v][count - 1];
        print_message("| %-8s | %2d | %-5s | %8.2e | %8.2e | %8.2e | %7.1f | %9.1f | %6.1f |\n",
                      float_models[index], n, quantity_names[v], stat[v][0], stat[v][1], stat[v][2],
                      stat[v][2] / 0x1.0p-24, kap_max[v], ratio_max[v]);
        free(errs[v]);
    }
    print_message("| %-8s | %2d | cond(H*_q) median %.1f, max %.1f | | | | | | |\n", float_models[index], n,
                  float_quantile(conds, count, 0.5), cond_max);
    free(conds);
    for (v = 0; v < NUM_QUANTITIES; ++v) {
        /* c*'s tail is not bounded norm-wise (c* -> 0 at qd != 0); its p99 is, and every
           state is bounded through kappa */
        const double e = (v == Q_CSTAR) ? stat[v][1] : stat[v][2];
        if (!(ratio_max[v] <= FLOAT_KAPPA_BOUND)) {
            fail_msg("%s: %s: relative error %.1f u kappa > %.0f u kappa", float_models[index],
                     quantity_names[v], ratio_max[v], FLOAT_KAPPA_BOUND);
        }
        if (!(e <= FLOAT_REL_BOUND)) {
            fail_msg("%s: %s: %s relative error %.3e > bound %.1e", float_models[index], quantity_names[v],
                     v == Q_CSTAR ? "p99" : "max", e, FLOAT_REL_BOUND);
        }
    }
}

static int print_header(void **state)
{
    (void)state;
    print_message("float vs double, norm-wise relative error e = |x_f - x_d| / |x_d| over %s\n", REF_PATH);
    print_message("| model    |  n | x     |   median |      p99 |      max |   max/u | max kappa | max e/(u kappa) |\n");
    print_message("| ---      | -: | ---   |      --: |      --: |      --: |     --: |       --: |    --: |\n");
    return 0;
}

static int model_index[FLOAT_NUM_MODELS] = {0, 1, 2, 3, 4};

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_float_core_is_single_precision),
        cmocka_unit_test(test_float_reach_bound),
        cmocka_unit_test(test_float_reach_bound_names_the_longest_lever),
        {"test_float_matches_double_table1", test_float_matches_double, NULL, NULL, &model_index[0]},
        {"test_float_matches_double_arm7", test_float_matches_double, NULL, NULL, &model_index[1]},
        {"test_float_matches_double_skew3", test_float_matches_double, NULL, NULL, &model_index[2]},
        {"test_float_matches_double_onelink", test_float_matches_double, NULL, NULL, &model_index[3]},
        {"test_float_matches_double_twolink", test_float_matches_double, NULL, NULL, &model_index[4]},
    };
    return cmocka_run_group_tests(tests, print_header, NULL);
}
