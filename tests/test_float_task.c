/*
 * test_float_task.c - the single-precision task space and resolved-acceleration law
 * (task.c, rac.c with -DSBMS_REAL_FLOAT) against the double core on the same inputs.
 *
 * Built like tests/test_float.c (mk/proofs.mk): compiled with -DSBMS_REAL_FLOAT and
 * linked with the float core first. The double values come from float-task-ref
 * (tests/proofs/float_task_ref.c): random states, base poses and EE references of table1
 * and arm7, rounded to float before either build sees them, and the double results.
 *
 * For each quantity x the norm-wise relative error e = |x_f - x_d| / |x_d| is measured
 * and compared with u kappa (u = 2^-24): the first-order bound of a computation of k
 * flops on inputs exact in float is e <= k u kappa, kappa the result's cancellation or
 * conditioning factor, computed by float-task-ref in double:
 *   p_I_ee = p_b + R p_ee                      kappa = (|p_b| + |p_ee|) / |p_I_ee|
 *   J*_I = blkdiag(R, R) (J - J_b M_bb^-1 M_bq)  kappa = 1 + reach sqrt(6 n) / |J*_I|
 *   b (quadratic in qd, may cancel)             kappa = 1 + |J*_I| |qd|^2 / |b|
 *   sigma (smallest singular value of J* H*^-1) kappa = sigma_max / sigma (absolute
 *                                              accuracy u sigma_max of one-sided Jacobi)
 *   tau = H* A^+ (...) + c*, A^+ through G = A A^T   kappa = cond(J*_I)^2 (|H*| |qdd_c| + |c*|) / |tau|
 * The chains are tens to a few hundred flops (the model terms, a 6 x 6 Cholesky, the
 * recursion), so each state must satisfy e <= FLOAT_TASK_K u kappa with FLOAT_TASK_K = 200,
 * the bound test_float.c uses. Measured (500 states per model): max e / (u kappa) 6.4
 * (p_I_ee), 2.5 (J*_I), 6.2 (b), 0.1 (sigma), 0.4 (tau): a 30x margin. Norm-wise: p_I_ee,
 * J*_I within 1.7e-6 at every state, b within 1.8e-6; sigma and tau grow without bound as
 * sigma -> 0 (kappa does), so their bound FLOAT_TASK_REL = 1e-3 is on the 99th percentile
 * (measured 8.1e-6 and 4.3e-4, max 1.5e-5 and 1.7e-3 on table1).
 * The law is compared only where u kappa_tau <= 1e-2: beyond, cond(J*)^2 leaves float no
 * digit for the undamped solve (the float Cholesky of G = A A^T may then refuse it, the
 * double one not). That is 245 of table1's 500 random states (a 6-joint arm is often near
 * a singularity of the 6-row pose task) and 4 of arm7's; the flight gains damp there
 * (sigma_0, lambda_max), which this test switches off on purpose.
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

#include "sbms/la.h"
#include "sbms/rac.h"
#include "sbms_model_json.h"

#ifndef SBMS_REAL_FLOAT
#error "tests/test_float_task.c is the float build's test: compile it with -DSBMS_REAL_FLOAT"
#endif

#define FLOAT_TASK_K 200.0
#define FLOAT_TASK_REL 1e-3

#ifndef SBMS_FLOAT_TASK_REF_DEFAULT
#define SBMS_FLOAT_TASK_REF_DEFAULT "build/host/tests/float_task_ref.txt"
#endif
/* the reference file: $SBMS_FLOAT_TASK_REF, else the default */
#define REF_PATH float_ref_path("SBMS_FLOAT_TASK_REF", SBMS_FLOAT_TASK_REF_DEFAULT)

static const char *const models[] = {"table1", "arm7"};
enum { Q_P, Q_J, Q_B, Q_SIGMA, Q_TAU, NQ };
static const char *const qnames[NQ] = {"p_I_ee", "J*_I", "b", "sigma", "tau"};

static void to_real(sbms_real *y, const double *x, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        y[i] = (sbms_real)x[i];
        assert_true((double)y[i] == x[i]);   /* the inputs are exact in float */
    }
}

/* Verifies: SBMS-CORE-016 */
static void test_float_task_matches_double(void **state)
{
    const int index = *(const int *)*state;
    static sbms_rac_ws_t ws;
    sbms_model_t m;
    sbms_rac_gains_t g;
    sbms_rac_ref_t ref;
    sbms_rac_out_t out;
    char word[32], path[512], err[256];
    double dq[SBMS_MAX_DOF], dqd[SBMS_MAX_DOF], dp[3], dquat[4], drp[3], drq[4], drxd[6], drxdd[6];
    double xp[3], xJ[6 * SBMS_MAX_DOF], xb[6], xs, xt[SBMS_MAX_DOF], kap[NQ], e[NQ];
    double ratio_max[NQ] = {0}, *errs[NQ];
    sbms_real q[SBMS_MAX_DOF], qd[SBMS_MAX_DOF], p_b[3], quat_b[4], tau[SBMS_MAX_DOF], J[6 * SBMS_MAX_DOF];
    double bound_e[NQ];
    int n, count, k, i, j, v, mi, ver, skipped = 0, nlaw = 1;
    FILE *f = fopen(REF_PATH, "r");
    if (f == NULL) {
        fail_msg("cannot open %s (made by float-task-ref; run through make)", REF_PATH);
    }
    assert_int_equal(fscanf(f, "%31s %d", word, &ver), 2);
    assert_string_equal(word, "sbms-float-task-ref");
    assert_int_equal(ver, 1);
    for (mi = 0; mi <= index; ++mi) {
        assert_int_equal(fscanf(f, "%31s %511s %d %d", word, path, &n, &count), 4);
        assert_string_equal(word, "model");
        assert_true(n >= 6 && n <= SBMS_MAX_DOF && count >= 1);
        if (mi < index) {
            const int skip = count * (2 * n + 26 + 3 + 6 * n + 6 + 1 + n + 5);
            double x;
            for (k = 0; k < skip; ++k) {
                assert_int_equal(fscanf(f, "%lf", &x), 1);
            }
        }
    }
    assert_non_null(strstr(path, models[index]));
    assert_int_equal(sbms_model_json_load(path, &m, err, sizeof err), 0);
    assert_int_equal(m.n, n);
    assert_int_equal(sbms_rac_gains_default(&g, &m, 0u, 10.0f, 1e-9f, 0.0f, 1e6f), SBMS_OK);
    for (v = 0; v < NQ; ++v) {
        errs[v] = malloc((size_t)count * sizeof(double));
        assert_non_null(errs[v]);
    }
    for (k = 0; k < count; ++k) {
        /* arrange: the inputs (exact in float) and the double results */
        float_read_vec(f, dq, n);
        float_read_vec(f, dqd, n);
        float_read_vec(f, dp, 3);
        float_read_vec(f, dquat, 4);
        float_read_vec(f, drp, 3);
        float_read_vec(f, drq, 4);
        float_read_vec(f, drxd, 6);
        float_read_vec(f, drxdd, 6);
        float_read_vec(f, xp, 3);
        float_read_vec(f, xJ, 6 * n);
        float_read_vec(f, xb, 6);
        float_read_vec(f, &xs, 1);
        float_read_vec(f, xt, n);
        float_read_vec(f, kap, NQ);
        to_real(q, dq, n);
        to_real(qd, dqd, n);
        to_real(p_b, dp, 3);
        to_real(quat_b, dquat, 4);
        to_real(ref.p, drp, 3);
        to_real(ref.quat, drq, 4);
        to_real(ref.xd, drxd, 6);
        to_real(ref.xdd, drxdd, 6);
        memcpy(ref.quat_base, quat_b, sizeof ref.quat_base);

        /* act: the float law (its task terms are left in ws). Near a singularity the
         * undamped law solves with G = A A^T, condition cond(J*)^2: where u kappa_tau
         * > 1e-2 float has no digits left for it (and its Cholesky may refuse G), so
         * such states check the task terms only (counted, printed) */
        {
            const int law = 0x1.0p-24 * kap[Q_TAU] <= 1e-2;
            sbms_status_t st = sbms_rac_step(&m, &g, q, qd, p_b, quat_b, NULL, &ref, NULL, &ws, tau, &out);
            if (!law) {
                ++skipped;
                assert_true(st == SBMS_OK || st == SBMS_E_NOT_PD);
                assert_int_equal(sbms_dyn_eval(&m, q, qd, NULL, &ws.dyn), SBMS_OK);
                assert_int_equal(sbms_dyn_factor(&ws.dyn.mass), SBMS_OK);
                assert_int_equal(sbms_jac_ee(&ws.dyn.kin, &ws.dyn.mass, &ws.jac), SBMS_OK);
                assert_int_equal(sbms_task_eval(&ws.dyn.kin, &ws.dyn.mass, &ws.dyn.bias, &ws.jac, qd, p_b, quat_b,
                                                &ws.task), SBMS_OK);
            } else {
                assert_int_equal(st, SBMS_OK);
            }
            nlaw = law;
        }
        for (i = 0; i < 6; ++i) {
            for (j = 0; j < n; ++j) {
                J[i * n + j] = ws.task.Jstar_I[i][j];
            }
        }
        e[Q_P] = float_rel_err(xp, ws.task.p_I_ee, 3);
        e[Q_J] = float_rel_err(xJ, J, 6 * n);
        e[Q_B] = float_rel_err(xb, ws.task.xdd_bias_I, 6);
        e[Q_SIGMA] = nlaw ? float_rel_err(&xs, &out.sigma, 1) : 0.0;
        e[Q_TAU] = nlaw ? float_rel_err(xt, out.tau_unsat_Nm, n) : 0.0;
        for (v = 0; v < NQ; ++v) {
            const double r = e[v] / (0x1.0p-24 * kap[v]);
            errs[v][k] = e[v];
            ratio_max[v] = r > ratio_max[v] ? r : ratio_max[v];
        }
    }
    fclose(f);
    print_message("| %-7s | %2d | law skipped at %d of %d states (u kappa_tau > 1e-2) | | | | |\n", models[index], n,
                  skipped, count);

    /* assert: every state within K u kappa and the norm bound; print the budget rows */
    for (v = 0; v < NQ; ++v) {
        double p50, p99, emax;
        qsort(errs[v], (size_t)count, sizeof(double), float_cmp_double);
        p50 = float_quantile(errs[v], count, 0.5);
        p99 = float_quantile(errs[v], count, 0.99);
        emax = errs[v][count - 1];
        bound_e[v] = (v == Q_B || v == Q_SIGMA || v == Q_TAU) ? p99 : emax;
        print_message("| %-7s | %2d | %-6s | %8.2e | %8.2e | %8.2e | %6.1f |\n", models[index], n, qnames[v], p50,
                      p99, emax, ratio_max[v]);
        free(errs[v]);
    }
    assert_true(2 * skipped <= count);   /* half the states at least fly the law */
    for (v = 0; v < NQ; ++v) {
        if (!(ratio_max[v] <= FLOAT_TASK_K)) {
            fail_msg("%s: %s: relative error %.1f u kappa > %.0f u kappa", models[index], qnames[v], ratio_max[v],
                     FLOAT_TASK_K);
        }
        if (!(bound_e[v] <= FLOAT_TASK_REL)) {
            fail_msg("%s: %s: %s relative error %.3e > %.1e", models[index], qnames[v],
                     (v == Q_B || v == Q_SIGMA || v == Q_TAU) ? "p99" : "max", bound_e[v], FLOAT_TASK_REL);
        }
    }
}

/* Verifies: SBMS-LA-003, SBMS-CORE-016 */
static void test_float_svd_converges_at_small_and_large_scales(void **state)
{
    /* the float SVD of [3 1 0; 1 2 1] (singular values 3.6585741, 1.6170452, numpy) scaled
     * by 2^-40 (entries ~1e-12: the squared-norm products underflowed, 60 sweeps without
     * convergence before the scaling fix) and by 2^40 (~1e12: they overflowed and the
     * unrotated row norms came back as SBMS_OK): the values scale exactly */
    static const int exps[] = {-60, -40, 0, 40, 60};
    const float A[6] = {3, 1, 0, 1, 2, 1};
    sbms_real As[6], s[2], s0[2], U[4];
    int e, k;
    (void)state;
    assert_int_equal(sbms_la_svd_left(s0, U, 2, A, 3, 2, 3), SBMS_OK);
    assert_true(fabs(s0[1] - 3.6585741494651307) <= 4e-7 && fabs(s0[0] - 1.6170452043358265) <= 4e-7);
    for (e = 0; e < 5; ++e) {
        const float c = ldexpf(1.0f, exps[e]);
        for (k = 0; k < 6; ++k) {
            As[k] = c * A[k];
        }
        assert_int_equal(sbms_la_svd_left(s, U, 2, As, 3, 2, 3), SBMS_OK);
        assert_true(s[0] == c * s0[0] && s[1] == c * s0[1]);
    }
}

/* Verifies: SBMS-LA-003, SBMS-CORE-016 */
static void test_float_svd_converges_where_rounding_hides_orthogonality(void **state)
{
    /* a random 6 x 6 float matrix on which the float SVD's test at SBMS_EPS was never met
     * (60 sweeps, SBMS_E_NOT_CONVERGED; 1 in 85 000 random 6 x n float matrices); at n u
     * it converges. Against numpy.linalg.svd of the same (float) entries in double: the
     * float values within 8 n u of the largest */
    static const float A[36] = {
        0x1.2667fap-1, 0x1.d41096p-4, 0x1.35c006p-5, 0x1.1bffc6p-1, -0x1.8a0d7cp-2, 0x1.f69fc8p-1,
        -0x1.3002aap-3, -0x1.a60088p-1, 0x1.33d8dap-3, -0x1.bbd842p-3, -0x1.0d996ep-1, 0x1.e145d8p-2,
        -0x1.718eaap-3, 0x1.018772p-1, -0x1.089b6cp-8, 0x1.05b6f4p-1, 0x1.b784a6p-8, 0x1.bd9308p-3,
        0x1.153bp-3, -0x1.dd84aep-3, 0x1.77d772p-1, 0x1.d43102p-1, 0x1.338f72p-1, 0x1.6a9366p-1,
        0x1.e1dbe8p-1, -0x1.c54442p-2, 0x1.cafcc8p-1, 0x1.3656cap-1, 0x1.7dec4ap-1, 0x1.87c04ep-1,
        -0x1.7bbe24p-4, -0x1.248154p-1, 0x1.b7a22ap-2, 0x1.73eda8p-1, -0x1.51b5ccp-1, -0x1.67f782p-1};
    static const double s_numpy[6] = {0.063575956017437832, 0.6527773696214263, 1.0868915484493797,
                                      1.1881540309438747, 1.4838596807954958, 2.4665501620742019};
    sbms_real s[6], U[36];
    int i;
    (void)state;
    assert_int_equal(sbms_la_svd_left(s, U, 6, A, 6, 6, 6), SBMS_OK);
    for (i = 0; i < 6; ++i) {
        if (!(fabs((double)s[i] - s_numpy[i]) <= 8.0 * 6.0 * 0x1.0p-24 * s_numpy[5])) {
            fail_msg("s[%d] = %.9g, numpy %.9g", i, (double)s[i], s_numpy[i]);
        }
    }
}

static int print_header(void **state)
{
    (void)state;
    print_message("float vs double, task space and resolved-acceleration law, e = |x_f - x_d| / |x_d| (%s)\n",
                  REF_PATH);
    print_message("| model   |  n | x      |   median |      p99 |      max | max e/(u kappa) |\n");
    print_message("| ---     | -: | ---    |      --: |      --: |      --: |    --: |\n");
    return 0;
}

static int model_index[2] = {0, 1};

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_float_svd_converges_at_small_and_large_scales),
        cmocka_unit_test(test_float_svd_converges_where_rounding_hides_orthogonality),
        {"test_float_task_matches_double_table1", test_float_task_matches_double, NULL, NULL, &model_index[0]},
        {"test_float_task_matches_double_arm7", test_float_task_matches_double, NULL, NULL, &model_index[1]},
    };
    return cmocka_run_group_tests(tests, print_header, NULL);
}
