/*
 * test_core_contracts.c - the argument and error contracts of every core function: each
 * NULL pointer, each size outside 1..SBMS_MAX_DOF and each mismatch gives its documented
 * status before an output is written (outputs are junk-filled and checked untouched);
 * degenerate models (point masses on a line, a link whose mass sits on its own axis) give
 * SBMS_E_NOT_PD where the factorization meets them; finite inputs whose products overflow
 * are reported as non-finite, never returned as results; the status and model strings;
 * the 3x3 helpers against hand products.
 *
 * The degenerate models are made from a prepared model by zeroing inertias and moving
 * centres of mass onto the joint axis afterwards: sbms_model_prepare would refuse them
 * (zero inertia is not positive definite), so they only reach the dynamics through a
 * caller that skips it. What such a caller gets is the status, not a wrong number.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <float.h>
#include <math.h>
#include <string.h>

#include "sbms/ctrl.h"
#include "sbms/dyn.h"
#include "sbms/jac.h"
#include "sbms/kin.h"
#include "sbms/la.h"
#include "sbms/manip.h"
#include "sbms/rac.h"
#include "sbms/task.h"
#include "sbms/traj.h"
#include "support/fixtures.h"
#include "support/sbms_test.h"

static sbms_dyn_ws_t ws;

/* onelink with every inertia zero and both CoMs on the z axis: the system's rotational
 * inertia about its CoM has a zero zz moment (not positive definite) */
static void collinear_point_masses(sbms_model_t *m)
{
    int i;
    fx_load_model("onelink", m);
    for (i = 0; i <= m->n; ++i) {
        memset(m->body_inertia[i], 0, sizeof m->body_inertia[i]);
    }
    m->body_a[1][0] = 0.0;
    m->body_a[1][2] = 0.3;      /* link CoM on the z joint axis through b_0 = [0 0 0.4] */
    assert_int_equal(sbms_model_prepare(m, NULL), SBMS_E_MODEL);   /* rejected, unchanged */
    assert_int_equal(sbms_model_derive(m), SBMS_OK);
}

/* onelink whose link is a point mass on its own joint axis: the base block is fine, but
 * turning the joint moves no mass, so H*_q = 0 exactly */
static void mass_on_its_axis(sbms_model_t *m)
{
    fx_load_model("onelink", m);
    memset(m->body_inertia[1], 0, sizeof m->body_inertia[1]);
    m->body_a[1][0] = 0.0;
    m->body_a[1][2] = 0.3;
    assert_int_equal(sbms_model_prepare(m, NULL), SBMS_E_MODEL);   /* rejected, unchanged */
    assert_int_equal(sbms_model_derive(m), SBMS_OK);
}

/* Verifies: SBMS-CORE-006 */
static void test_status_and_model_strings_name_every_value(void **state)
{
    (void)state;
    assert_string_equal(sbms_status_str(SBMS_OK), "ok");
    assert_string_equal(sbms_status_str(SBMS_E_ARG), "bad argument");
    assert_string_equal(sbms_status_str(SBMS_E_SIZE), "size out of range");
    assert_string_equal(sbms_status_str(SBMS_E_NONFINITE), "non-finite value");
    assert_string_equal(sbms_status_str(SBMS_E_NOT_PD), "matrix not positive definite");
    assert_string_equal(sbms_status_str(SBMS_E_MODEL), "invalid model");
    assert_string_equal(sbms_status_str(SBMS_E_NOT_CONVERGED), "not converged");
    assert_string_equal(sbms_status_str((sbms_status_t)1), "unknown status");
    assert_string_equal(sbms_status_str((sbms_status_t)-7), "unknown status");
    assert_string_equal(sbms_model_field_str((sbms_model_field_t)99), "unknown");
    assert_string_equal(sbms_model_defect_str((sbms_model_defect_t)99), "unknown defect");
}

/* Verifies: SBMS-LA-004 */
static void test_la_mat3_products_match_hand_results(void **state)
{
    /* A = [1 2 3; 4 5 6; 7 8 10], B = [0 1 0; 0 0 1; 1 0 0] (a permutation) */
    const double A[9] = {1, 2, 3, 4, 5, 6, 7, 8, 10};
    const double B[9] = {0, 1, 0, 0, 0, 1, 1, 0, 0};
    const double v[3] = {1, -1, 2};
    double r[3], P[9];
    (void)state;
    sbms_la_mat3_vec(r, A, v);            /* [1-2+6, 4-5+12, 7-8+20] */
    assert_true(r[0] == 5.0 && r[1] == 11.0 && r[2] == 19.0);
    sbms_la_mat3t_vec(r, A, v);           /* A^T v = [1-4+14, 2-5+16, 3-6+20] */
    assert_true(r[0] == 11.0 && r[1] == 13.0 && r[2] == 17.0);
    sbms_la_mat3_mul(P, A, B);            /* columns of A rotated: [3 1 2; 6 4 5; 10 7 8] */
    assert_true(P[0] == 3.0 && P[1] == 1.0 && P[2] == 2.0 && P[3] == 6.0 && P[4] == 4.0
                && P[5] == 5.0 && P[6] == 10.0 && P[7] == 7.0 && P[8] == 8.0);
}

/* Verifies: SBMS-LA-001, SBMS-LA-002, SBMS-LA-003, SBMS-CORE-004, SBMS-CORE-005 */
static void test_la_factorizations_reject_sizes_and_nonfinite(void **state)
{
    double A[SBMS_MAX_DOF * SBMS_MAX_DOF] = {0}, L[SBMS_MAX_DOF * SBMS_MAX_DOF];
    double w[SBMS_MAX_DOF], V[SBMS_MAX_DOF * SBMS_MAX_DOF], s[6], U[36];
    double S[6 * SBMS_MAX_DOF] = {0};
    (void)state;
    A[0] = INFINITY;                        /* a pivot that is > 0 but not finite */
    assert_int_equal(sbms_la_chol(L, 2, A, 2, 1), SBMS_E_NOT_PD);
    A[0] = 1.0;
    assert_int_equal(sbms_la_sym_eig(w, V, 1, A, 1, 0), SBMS_E_SIZE);
    assert_int_equal(sbms_la_sym_eig(w, V, SBMS_MAX_DOF, A, SBMS_MAX_DOF, SBMS_MAX_DOF + 1), SBMS_E_SIZE);
    A[1] = NAN;                             /* the symmetric part of a NaN entry is NaN */
    assert_int_equal(sbms_la_sym_eig(w, V, 2, A, 2, 2), SBMS_E_NONFINITE);
    S[0] = 1.0;
    assert_int_equal(sbms_la_svd_left(s, U, 3, S, SBMS_MAX_DOF, 0, 3), SBMS_E_SIZE);
    assert_int_equal(sbms_la_svd_left(s, U, 3, S, SBMS_MAX_DOF, 7, 3), SBMS_E_SIZE);
    assert_int_equal(sbms_la_svd_left(s, U, 3, S, SBMS_MAX_DOF, 3, 0), SBMS_E_SIZE);
    assert_int_equal(sbms_la_svd_left(s, U, 3, S, SBMS_MAX_DOF, 3, SBMS_MAX_DOF + 1), SBMS_E_SIZE);
    S[SBMS_MAX_DOF + 1] = -INFINITY;        /* row 1 */
    assert_int_equal(sbms_la_svd_left(s, U, 3, S, SBMS_MAX_DOF, 3, 3), SBMS_E_NONFINITE);
}

/* Verifies: SBMS-KIN-001, SBMS-JAC-001, SBMS-CORE-004 */
static void test_kin_and_jac_reject_null_and_sizes(void **state)
{
    sbms_model_t m;
    const double q[6] = {0};
    sbms_kin_t kin;
    sbms_mass_t mass;
    sbms_jac_t jac;
    (void)state;
    fx_load_model("table1", &m);
    assert_int_equal(sbms_kin_forward(&m, q, NULL), SBMS_E_ARG);
    assert_int_equal(sbms_kin_forward(&m, q, &kin), SBMS_OK);
    assert_int_equal(sbms_dyn_mass(&m, &kin, &mass), SBMS_OK);
    fx_junk(&jac, sizeof jac);
    assert_int_equal(sbms_jac_ee(&kin, NULL, &jac), SBMS_E_ARG);
    assert_int_equal(sbms_jac_ee(&kin, &mass, NULL), SBMS_E_ARG);
    assert_true(sbms_test_is_junk(&jac, sizeof jac));
    kin.n = 0;
    assert_int_equal(sbms_jac_ee(&kin, &mass, &jac), SBMS_E_ARG);
    kin.n = SBMS_MAX_DOF + 1;
    assert_int_equal(sbms_jac_ee(&kin, &mass, &jac), SBMS_E_ARG);
    kin.n = 6;
    mass.n = 5;
    assert_int_equal(sbms_jac_ee(&kin, &mass, &jac), SBMS_E_ARG);
    assert_true(sbms_test_is_junk(&jac, sizeof jac));
}

/* Verifies: SBMS-MAN-001, SBMS-CORE-004, SBMS-CORE-005 */
static void test_manip_rejects_null_and_reports_an_overflowing_ellipsoid(void **state)
{
    sbms_mass_t mass;
    sbms_jac_t jac;
    sbms_ellipsoid_t e;
    int j;
    (void)state;
    memset(&mass, 0, sizeof mass);
    memset(&jac, 0, sizeof jac);
    mass.n = jac.n = 2;
    mass.Hstar_factored = 1;
    assert_int_equal(sbms_manip_ellipsoid(NULL, &jac, SBMS_MANIP_FREE_BASE, &e), SBMS_E_ARG);
    assert_int_equal(sbms_manip_ellipsoid(&mass, NULL, SBMS_MANIP_FREE_BASE, &e), SBMS_E_ARG);
    assert_int_equal(sbms_manip_ellipsoid(&mass, &jac, SBMS_MANIP_FREE_BASE, NULL), SBMS_E_ARG);
    jac.n = 3;
    assert_int_equal(sbms_manip_ellipsoid(&mass, &jac, SBMS_MANIP_FREE_BASE, &e), SBMS_E_ARG);
    jac.n = 2;
    /* H* = 1e-200 I (factor 1e-100 I) and J rows of 1e200: A = J H*^-1 has entries of
     * 1e400, beyond double; the SVD sees them as non-finite and says so */
    for (j = 0; j < 2; ++j) {
        mass.Hstar[j][j] = 1e-200;
        mass.Hstar_L[j][j] = 1e-100;
    }
    for (j = 0; j < 2; ++j) {
        jac.J[0][j] = jac.J[1][j] = jac.J[2][j] = 1e200;
    }
    fx_junk(&e, sizeof e);
    assert_int_equal(sbms_manip_ellipsoid(&mass, &jac, SBMS_MANIP_BASE_HELD, &e), SBMS_E_NONFINITE);
}

/* Verifies: SBMS-CORE-004, SBMS-CORE-005, SBMS-DYN-003 */
static void test_dyn_functions_reject_null_sizes_and_nonfinite(void **state)
{
    sbms_model_t m;
    double q[6] = {0}, qd[6] = {0}, twist[6] = {0}, out6[6], e, qdd[6];
    static sbms_kin_t kin;
    static sbms_mass_t mass;
    static sbms_bias_t bias;
    (void)state;
    fx_load_model("table1", &m);
    assert_int_equal(sbms_kin_forward(&m, q, &kin), SBMS_OK);
    /* sbms_dyn_mass */
    assert_int_equal(sbms_dyn_mass(NULL, &kin, &mass), SBMS_E_ARG);
    assert_int_equal(sbms_dyn_mass(&m, NULL, &mass), SBMS_E_ARG);
    assert_int_equal(sbms_dyn_mass(&m, &kin, NULL), SBMS_E_ARG);
    kin.n = 5;
    assert_int_equal(sbms_dyn_mass(&m, &kin, &mass), SBMS_E_ARG);
    kin.n = 6;
    m.n = 0;
    assert_int_equal(sbms_dyn_mass(&m, &kin, &mass), SBMS_E_ARG);
    m.n = SBMS_MAX_DOF + 1;
    assert_int_equal(sbms_dyn_mass(&m, &kin, &mass), SBMS_E_ARG);
    m.n = 6;
    assert_int_equal(sbms_dyn_mass(&m, &kin, &mass), SBMS_OK);
    /* sbms_dyn_factor */
    assert_int_equal(sbms_dyn_factor(NULL), SBMS_E_ARG);
    mass.n = 0;
    assert_int_equal(sbms_dyn_factor(&mass), SBMS_E_ARG);
    mass.n = SBMS_MAX_DOF + 1;
    assert_int_equal(sbms_dyn_factor(&mass), SBMS_E_ARG);
    mass.n = 6;
    /* the twist, momentum and energy */
    assert_int_equal(sbms_dyn_zero_momentum_twist(NULL, qd, out6), SBMS_E_ARG);
    assert_int_equal(sbms_dyn_zero_momentum_twist(&mass, NULL, out6), SBMS_E_ARG);
    assert_int_equal(sbms_dyn_zero_momentum_twist(&mass, qd, NULL), SBMS_E_ARG);
    assert_int_equal(sbms_dyn_momentum(NULL, twist, qd, out6), SBMS_E_ARG);
    assert_int_equal(sbms_dyn_momentum(&mass, NULL, qd, out6), SBMS_E_ARG);
    assert_int_equal(sbms_dyn_momentum(&mass, twist, NULL, out6), SBMS_E_ARG);
    assert_int_equal(sbms_dyn_momentum(&mass, twist, qd, NULL), SBMS_E_ARG);
    qd[5] = NAN;
    assert_int_equal(sbms_dyn_momentum(&mass, twist, qd, out6), SBMS_E_NONFINITE);
    assert_int_equal(sbms_dyn_kinetic_energy(&mass, twist, qd, &e), SBMS_E_NONFINITE);
    qd[5] = 0.0;
    assert_int_equal(sbms_dyn_kinetic_energy(&mass, twist, qd, NULL), SBMS_E_ARG);
    /* the bias */
    assert_int_equal(sbms_dyn_bias(NULL, &kin, &mass, qd, NULL, &bias), SBMS_E_ARG);
    assert_int_equal(sbms_dyn_bias(&m, NULL, &mass, qd, NULL, &bias), SBMS_E_ARG);
    assert_int_equal(sbms_dyn_bias(&m, &kin, NULL, qd, NULL, &bias), SBMS_E_ARG);
    assert_int_equal(sbms_dyn_bias(&m, &kin, &mass, NULL, NULL, &bias), SBMS_E_ARG);
    assert_int_equal(sbms_dyn_bias(&m, &kin, &mass, qd, NULL, NULL), SBMS_E_ARG);
    m.n = 0;
    assert_int_equal(sbms_dyn_bias(&m, &kin, &mass, qd, NULL, &bias), SBMS_E_ARG);
    m.n = SBMS_MAX_DOF + 1;
    assert_int_equal(sbms_dyn_bias(&m, &kin, &mass, qd, NULL, &bias), SBMS_E_ARG);
    m.n = 6;
    mass.n = 5;
    assert_int_equal(sbms_dyn_bias(&m, &kin, &mass, qd, NULL, &bias), SBMS_E_ARG);
    mass.n = 6;
    assert_int_equal(sbms_dyn_bias(&m, &kin, &mass, qd, NULL, &bias), SBMS_OK);
    /* forward dynamics and base acceleration */
    assert_int_equal(sbms_dyn_factor(&mass), SBMS_OK);
    assert_int_equal(sbms_dyn_forward(NULL, &bias, qd, qdd), SBMS_E_ARG);
    assert_int_equal(sbms_dyn_forward(&mass, NULL, qd, qdd), SBMS_E_ARG);
    assert_int_equal(sbms_dyn_forward(&mass, &bias, NULL, qdd), SBMS_E_ARG);
    assert_int_equal(sbms_dyn_forward(&mass, &bias, qd, NULL), SBMS_E_ARG);
    bias.n = 5;
    assert_int_equal(sbms_dyn_forward(&mass, &bias, qd, qdd), SBMS_E_ARG);
    assert_int_equal(sbms_dyn_base_accel(&mass, &bias, qd, out6), SBMS_E_ARG);
    bias.n = 6;
    assert_int_equal(sbms_dyn_base_accel(NULL, &bias, qd, out6), SBMS_E_ARG);
    assert_int_equal(sbms_dyn_base_accel(&mass, NULL, qd, out6), SBMS_E_ARG);
    assert_int_equal(sbms_dyn_base_accel(&mass, &bias, NULL, out6), SBMS_E_ARG);
    assert_int_equal(sbms_dyn_base_accel(&mass, &bias, qd, NULL), SBMS_E_ARG);
    /* sbms_dyn_eval: the workspace, then a failing kinematics is passed on */
    assert_int_equal(sbms_dyn_eval(&m, q, qd, NULL, NULL), SBMS_E_ARG);
    q[2] = INFINITY;
    assert_int_equal(sbms_dyn_eval(&m, q, qd, NULL, &ws), SBMS_E_NONFINITE);
}

/* Verifies: SBMS-DYN-003, SBMS-CORE-005 */
static void test_dyn_degenerate_models_are_not_positive_definite(void **state)
{
    sbms_model_t m;
    const double q[1] = {0.4}, qd[1] = {0.5};
    (void)state;
    /* the base block: point masses on one line have no inertia about it */
    collinear_point_masses(&m);
    assert_int_equal(sbms_kin_forward(&m, q, &ws.kin), SBMS_OK);
    assert_int_equal(sbms_dyn_mass(&m, &ws.kin, &ws.mass), SBMS_E_NOT_PD);
    assert_int_equal(sbms_dyn_eval(&m, q, qd, NULL, &ws), SBMS_E_NOT_PD);
    /* H*_q: the link's mass on its own axis; every entry is exactly zero */
    mass_on_its_axis(&m);
    assert_int_equal(sbms_dyn_eval(&m, q, qd, NULL, &ws), SBMS_OK);
    assert_true(ws.mass.Hstar[0][0] == 0.0);
    assert_int_equal(sbms_dyn_factor(&ws.mass), SBMS_E_NOT_PD);
    assert_int_equal(ws.mass.Hstar_factored, 0);
    /* the system inertia about the CoM overflows in one pivot of its Cholesky factor, the
     * earlier ones finite: base and link with a 1e308 moment about one axis each (a model
     * no loader gives: the sum is +inf), NOT_PD rather than an infinite H*_q */
    {
        static const int diag[3] = {0, 4, 8};
        int p;
        for (p = 0; p < 3; ++p) {
            fx_load_model("onelink", &m);
            m.body_inertia[0][diag[p]] = 1e308;
            m.body_inertia[1][diag[p]] = 1e308;
            assert_int_equal(sbms_model_derive(&m), SBMS_OK);
            assert_int_equal(sbms_kin_forward(&m, q, &ws.kin), SBMS_OK);
            assert_int_equal(sbms_dyn_mass(&m, &ws.kin, &ws.mass), SBMS_E_NOT_PD);
            assert_true(isinf(ws.mass.Hb[diag[p]]));
            assert_true(isfinite(ws.mass.Hb[diag[(p + 1) % 3]]) && isfinite(ws.mass.Hb[diag[(p + 2) % 3]]));
        }
    }
}

/* Verifies: SBMS-CTL-003, SBMS-CORE-004 */
static void test_ctrl_gains_reject_each_bad_argument(void **state)
{
    sbms_model_t m;
    sbms_ctrl_gains_t g, ok;
    int j, k;
    (void)state;
    fx_load_model("onelink", &m);
    assert_int_equal(sbms_ctrl_gains_default(NULL, &m, 20.0, 50.0), SBMS_E_ARG);
    assert_int_equal(sbms_ctrl_gains_default(&g, NULL, 20.0, 50.0), SBMS_E_ARG);
    assert_int_equal(sbms_ctrl_gains_default(&g, &m, 0.0, 50.0), SBMS_E_ARG);
    assert_int_equal(sbms_ctrl_gains_default(&g, &m, 20.0, -1.0), SBMS_E_ARG);
    assert_int_equal(sbms_ctrl_gains_default(&g, &m, INFINITY, 50.0), SBMS_E_ARG);
    assert_int_equal(sbms_ctrl_gains_default(&g, &m, 20.0, INFINITY), SBMS_E_ARG);
    m.n = 0;
    assert_int_equal(sbms_ctrl_gains_default(&g, &m, 20.0, 50.0), SBMS_E_ARG);
    m.n = SBMS_MAX_DOF + 1;
    assert_int_equal(sbms_ctrl_gains_default(&g, &m, 20.0, 50.0), SBMS_E_ARG);
    m.n = 1;
    /* a joint without limits gets the default torque limit; Kp = wn^2, Kv = 2 wn */
    m.joint_limited[0] = 0;
    assert_int_equal(sbms_ctrl_gains_default(&ok, &m, 20.0, 50.0), SBMS_OK);
    assert_true(ok.tau_max_Nm[0] == 50.0 && ok.kp_1_s2[0] == 400.0 && ok.kv_1_s[0] == 40.0);

    assert_int_equal(sbms_ctrl_gains_check(NULL, &m), SBMS_E_ARG);
    assert_int_equal(sbms_ctrl_gains_check(&ok, NULL), SBMS_E_ARG);
    g = ok;
    g.n = 2;
    assert_int_equal(sbms_ctrl_gains_check(&g, &m), SBMS_E_ARG);
    g.n = m.n = 0;
    assert_int_equal(sbms_ctrl_gains_check(&g, &m), SBMS_E_ARG);
    g.n = m.n = SBMS_MAX_DOF + 1;
    assert_int_equal(sbms_ctrl_gains_check(&g, &m), SBMS_E_ARG);
    m.n = 1;
    /* each of the six per-joint conditions alone */
    for (k = 0; k < 6; ++k) {
        g = ok;
        switch (k) {
        case 0: g.kp_1_s2[0] = NAN; break;
        case 1: g.kv_1_s[0] = INFINITY; break;
        case 2: g.tau_max_Nm[0] = INFINITY; break;
        case 3: g.kp_1_s2[0] = -1.0; break;
        case 4: g.kv_1_s[0] = -1.0; break;
        default: g.tau_max_Nm[0] = 0.0; break;
        }
        assert_int_equal(sbms_ctrl_gains_check(&g, &m), SBMS_E_ARG);
    }
    for (j = 0; j < 1; ++j) {
        assert_int_equal(sbms_ctrl_gains_check(&ok, &m), SBMS_OK);
    }
}

/* Verifies: SBMS-CTL-004, SBMS-CTL-005, SBMS-CORE-004, SBMS-CORE-005 */
static void test_ctrl_step_rejects_arguments_and_reports_law_failures(void **state)
{
    sbms_model_t m;
    sbms_ctrl_gains_t g;
    sbms_ctrl_out_t o;
    double q[1] = {0.2}, qd[1] = {0.1}, z[1] = {0.0}, tau[1] = {7.0};
    const double far[1] = {50.0};       /* Kp (q_d - q) = 1e308 * 49.8: beyond double */
    (void)state;
    fx_load_model("onelink", &m);
    assert_int_equal(sbms_ctrl_gains_default(&g, &m, 20.0, 50.0), SBMS_OK);
    assert_int_equal(sbms_ctrl_step(NULL, &g, q, qd, NULL, z, z, z, &ws, tau, &o), SBMS_E_ARG);
    m.n = 0;
    assert_int_equal(sbms_ctrl_step(&m, &g, q, qd, NULL, z, z, z, &ws, tau, &o), SBMS_E_ARG);
    m.n = SBMS_MAX_DOF + 1;
    assert_int_equal(sbms_ctrl_step(&m, &g, q, qd, NULL, z, z, z, &ws, tau, &o), SBMS_E_ARG);
    m.n = 1;
    assert_true(tau[0] == 7.0);                       /* nothing written before n is known */
    assert_int_equal(sbms_ctrl_step(&m, &g, q, qd, NULL, z, z, z, &ws, NULL, &o), SBMS_E_ARG);
    g.n = 2;
    assert_int_equal(sbms_ctrl_step(&m, &g, q, qd, NULL, z, z, z, &ws, tau, &o), SBMS_E_ARG);
    assert_true(tau[0] == 0.0);                       /* from here on: the safe torque */
    g.n = 1;
    tau[0] = 7.0;
    assert_int_equal(sbms_ctrl_step(&m, &g, q, qd, NULL, z, z, z, NULL, tau, &o), SBMS_E_ARG);
    assert_true(tau[0] == 0.0);

    /* a gain so large that the commanded torque overflows: NONFINITE_TORQUE, zero torque */
    g.kp_1_s2[0] = 1e308;
    tau[0] = 7.0;
    assert_int_equal(sbms_ctrl_step(&m, &g, q, qd, NULL, far, z, z, &ws, tau, &o), SBMS_E_NONFINITE);
    assert_true(o.faults == SBMS_FAULT_NONFINITE_TORQUE && tau[0] == 0.0 && isinf(o.tau_unsat_Nm[0]));

    /* without position limits: no LIMIT flag even far out, and the law still controls */
    assert_int_equal(sbms_ctrl_gains_default(&g, &m, 20.0, 50.0), SBMS_OK);
    m.joint_limited[0] = 0;
    q[0] = 100.0;
    assert_int_equal(sbms_ctrl_step(&m, &g, q, qd, NULL, q, z, z, &ws, tau, NULL), SBMS_OK);
    assert_true(isfinite(tau[0]) && fabs(tau[0]) <= 10.0);

    /* the dynamics fail on a degenerate model: DYNAMICS, zero torque */
    collinear_point_masses(&m);
    tau[0] = 7.0;
    assert_int_equal(sbms_ctrl_step(&m, &g, q, qd, NULL, z, z, z, &ws, tau, &o), SBMS_E_NOT_PD);
    assert_true(o.faults == SBMS_FAULT_DYNAMICS && tau[0] == 0.0);
}

/* Verifies: SBMS-CTL-006, SBMS-CORE-004, SBMS-CORE-005 */
static void test_ctrl_plan_torque_rejects_arguments_and_failing_plans(void **state)
{
    sbms_model_t m;
    sbms_ctrl_gains_t g;
    sbms_ctrl_plan_t p;
    sbms_traj_t t;
    const double q0[1] = {0.0}, q1[1] = {0.5}, huge[1] = {1e307};
    (void)state;
    fx_load_model("onelink", &m);
    assert_int_equal(sbms_ctrl_gains_default(&g, &m, 20.0, 50.0), SBMS_OK);
    assert_int_equal(sbms_traj_plan(&t, 1, q0, q1, 2.0), SBMS_OK);
    assert_int_equal(sbms_ctrl_plan_torque(&m, &g, &t, 8, &ws, NULL), SBMS_E_ARG);
    assert_int_equal(sbms_ctrl_plan_torque(NULL, &g, &t, 8, &ws, &p), SBMS_E_ARG);
    assert_true(p.joint == -1 && p.peak_ratio == 0.0);
    assert_int_equal(sbms_ctrl_plan_torque(&m, NULL, &t, 8, &ws, &p), SBMS_E_ARG);
    assert_int_equal(sbms_ctrl_plan_torque(&m, &g, NULL, 8, &ws, &p), SBMS_E_ARG);
    assert_int_equal(sbms_ctrl_plan_torque(&m, &g, &t, 8, NULL, &p), SBMS_E_ARG);
    assert_int_equal(sbms_ctrl_plan_torque(&m, &g, &t, 1, &ws, &p), SBMS_E_ARG);
    assert_int_equal(sbms_ctrl_plan_torque(&m, &g, &t, SBMS_CTRL_PLAN_SAMPLES_MAX + 1, &ws, &p), SBMS_E_ARG);
    m.n = 0;
    assert_int_equal(sbms_ctrl_plan_torque(&m, &g, &t, 8, &ws, &p), SBMS_E_ARG);
    m.n = SBMS_MAX_DOF + 1;
    assert_int_equal(sbms_ctrl_plan_torque(&m, &g, &t, 8, &ws, &p), SBMS_E_ARG);
    m.n = 1;
    g.n = 2;
    assert_int_equal(sbms_ctrl_plan_torque(&m, &g, &t, 8, &ws, &p), SBMS_E_ARG);
    g.n = 1;
    t.n = 2;
    assert_int_equal(sbms_ctrl_plan_torque(&m, &g, &t, 8, &ws, &p), SBMS_E_ARG);
    t.n = 1;
    /* the part's range, each bound alone: k_begin < 0, k_end < k_begin, k_end > samples */
    assert_int_equal(sbms_ctrl_plan_torque_part(&m, &g, &t, 8, -1, 4, &ws, &p), SBMS_E_ARG);
    assert_int_equal(sbms_ctrl_plan_torque_part(&m, &g, &t, 8, 5, 4, &ws, &p), SBMS_E_ARG);
    assert_int_equal(sbms_ctrl_plan_torque_part(&m, &g, &t, 8, 0, 9, &ws, &p), SBMS_E_ARG);
    assert_int_equal(sbms_ctrl_plan_torque(&m, &g, &t, 8, &ws, &p), SBMS_OK);
    assert_int_equal(p.joint, 0);
    /* a plan of 1e307 rad in 1 s: q_dd peaks at 5.8e307, H* q_dd is beyond double */
    assert_int_equal(sbms_traj_plan(&t, 1, q0, huge, 1.0), SBMS_OK);
    assert_int_equal(sbms_ctrl_plan_torque(&m, &g, &t, 8, &ws, &p), SBMS_E_NONFINITE);
    assert_int_equal(p.joint, -1);
    /* a trajectory whose duration was corrupted to infinity after planning: its first
     * sample time is inf * 0 = NaN, which the evaluation refuses; so does the plan */
    assert_int_equal(sbms_traj_plan(&t, 1, q0, q1, 2.0), SBMS_OK);
    t.duration_s = INFINITY;
    assert_int_equal(sbms_ctrl_plan_torque(&m, &g, &t, 8, &ws, &p), SBMS_E_NONFINITE);
    assert_int_equal(p.joint, -1);
    /* the dynamics fail along the plan (degenerate model) */
    assert_int_equal(sbms_traj_plan(&t, 1, q0, q1, 2.0), SBMS_OK);
    collinear_point_masses(&m);
    assert_int_equal(sbms_ctrl_plan_torque(&m, &g, &t, 8, &ws, &p), SBMS_E_NOT_PD);
    assert_int_equal(p.joint, -1);
}

/* Verifies: SBMS-TRJ-002, SBMS-TRJ-003, SBMS-CORE-004 */
static void test_traj_rejects_each_argument_and_checks_both_limits(void **state)
{
    sbms_model_t m;
    sbms_traj_t t;
    const double q0[1] = {0.0}, nan1[1] = {NAN}, up[1] = {3.0};
    double q[1], qd[1], qdd[1];
    int joint = 5;
    (void)state;
    fx_load_model("onelink", &m);           /* q in [-3.1, 3.1], qd <= 1 */
    assert_int_equal(sbms_traj_plan(&t, 1, q0, NULL, 1.0), SBMS_E_ARG);
    assert_int_equal(sbms_traj_plan(&t, 1, q0, nan1, 1.0), SBMS_E_NONFINITE);
    assert_int_equal(sbms_traj_plan(&t, 1, nan1, q0, 1.0), SBMS_E_NONFINITE);
    assert_int_equal(sbms_traj_plan(&t, 1, q0, up, 10.0), SBMS_OK);
    assert_int_equal(sbms_traj_check_limits(&t, NULL, &joint), SBMS_E_ARG);
    assert_int_equal(joint, -1);
    assert_int_equal(sbms_traj_check_limits(&t, &m, NULL), SBMS_OK);
    /* above the upper limit (3.2 > 3.1), slowly: rejected; the joint need not be asked */
    {
        const double over[1] = {3.2};
        assert_int_equal(sbms_traj_plan(&t, 1, q0, over, 100.0), SBMS_OK);
        assert_int_equal(sbms_traj_check_limits(&t, &m, &joint), SBMS_E_MODEL);
        assert_int_equal(joint, 0);
        assert_int_equal(sbms_traj_check_limits(&t, &m, NULL), SBMS_E_MODEL);
        /* below the lower limit: rejected the same way */
        const double under[1] = {-3.2};
        assert_int_equal(sbms_traj_plan(&t, 1, q0, under, 100.0), SBMS_OK);
        assert_int_equal(sbms_traj_check_limits(&t, &m, &joint), SBMS_E_MODEL);
        assert_int_equal(joint, 0);
        assert_int_equal(sbms_traj_plan(&t, 1, q0, over, 100.0), SBMS_OK);
        /* without limits the same path is fine */
        m.joint_limited[0] = 0;
        assert_int_equal(sbms_traj_check_limits(&t, &m, &joint), SBMS_OK);
        assert_int_equal(joint, -1);
    }
    assert_int_equal(sbms_traj_eval(&t, 0.5, NULL, qd, qdd), SBMS_E_ARG);
    assert_int_equal(sbms_traj_eval(&t, 0.5, q, NULL, qdd), SBMS_E_ARG);
    assert_int_equal(sbms_traj_eval(&t, 0.5, q, qd, NULL), SBMS_E_ARG);
}

/* Verifies: SBMS-MOD-004, SBMS-MOD-002 */
static void test_model_prepare_rejects_nonfinite_axis_and_limits(void **state)
{
    sbms_model_t ok, m;
    sbms_model_issue_t issue;
    int k;
    (void)state;
    fx_load_model("twolink", &ok);
    for (k = 0; k < 6; ++k) {
        sbms_model_field_t field = SBMS_FIELD_AXIS;
        sbms_model_defect_t defect = SBMS_DEFECT_NONFINITE;
        m = ok;
        m.joint_limited[1] = 1;
        m.joint_q_min_rad[1] = -1.0;
        m.joint_q_max_rad[1] = 1.0;
        m.joint_qd_max_rad_s[1] = 1.0;
        m.joint_tau_max_Nm[1] = 1.0;
        switch (k) {
        case 0: m.joint_axis[1][2] = NAN; break;
        case 1: m.joint_q_min_rad[1] = -INFINITY; field = SBMS_FIELD_LIMIT_Q; break;
        case 2: m.joint_q_max_rad[1] = NAN; field = SBMS_FIELD_LIMIT_Q; break;
        case 3: m.joint_qd_max_rad_s[1] = INFINITY; field = SBMS_FIELD_LIMIT_QD; break;
        case 4: m.joint_tau_max_Nm[1] = 0.0; field = SBMS_FIELD_LIMIT_TAU; defect = SBMS_DEFECT_NONPOSITIVE; break;
        default: m.joint_tau_max_Nm[1] = -2.0; field = SBMS_FIELD_LIMIT_TAU; defect = SBMS_DEFECT_NONPOSITIVE; break;
        }
        assert_int_equal(sbms_model_prepare(&m, &issue), SBMS_E_MODEL);
        assert_int_equal(issue.field, field);
        assert_int_equal(issue.defect, defect);
        assert_int_equal(issue.index, 1);
        /* without an issue to fill, the status alone */
        assert_int_equal(sbms_model_prepare(&m, NULL), SBMS_E_MODEL);
    }
}

/* ---- task space (task.c) ------------------------------------------------------------- */

typedef struct {
    sbms_dyn_ws_t dyn;
    sbms_jac_t jac;
    sbms_task_t task;
} task_eval_t;

/* onelink at q = 0.4, qd = 0.5: the model terms sbms_task_eval takes */
static void task_inputs(sbms_model_t *m, task_eval_t *e, double qd[1])
{
    const double q[1] = {0.4};
    qd[0] = 0.5;
    fx_load_model("onelink", m);
    assert_int_equal(sbms_dyn_eval(m, q, qd, NULL, &e->dyn), SBMS_OK);
    assert_int_equal(sbms_dyn_factor(&e->dyn.mass), SBMS_OK);
    assert_int_equal(sbms_jac_ee(&e->dyn.kin, &e->dyn.mass, &e->jac), SBMS_OK);
}

/* Verifies: SBMS-CORE-004, SBMS-CORE-005, SBMS-TSK-004 */
static void test_task_quaternion_helpers_reject_each_argument_and_write_nothing(void **state)
{
    const double qok[4] = {0.9, 0.1, -0.3, 0.2}, zero[4] = {0, 0, 0, 0}, nanq[4] = {1, NAN, 0, 0};
    const double Rok[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, Rinf[9] = {1, 0, 0, 0, INFINITY, 0, 0, 0, 1};
    double R[9], quat[4], rv[3];
    (void)state;
    fx_junk(R, sizeof R);
    assert_int_equal(sbms_task_quat_to_rot(NULL, R), SBMS_E_ARG);
    assert_int_equal(sbms_task_quat_to_rot(qok, NULL), SBMS_E_ARG);
    assert_int_equal(sbms_task_quat_to_rot(nanq, R), SBMS_E_NONFINITE);
    assert_int_equal(sbms_task_quat_to_rot(zero, R), SBMS_E_ARG);
    assert_true(sbms_test_is_junk(R, sizeof R));

    fx_junk(quat, sizeof quat);
    assert_int_equal(sbms_task_rot_to_quat(NULL, quat), SBMS_E_ARG);
    assert_int_equal(sbms_task_rot_to_quat(Rok, NULL), SBMS_E_ARG);
    assert_int_equal(sbms_task_rot_to_quat(Rinf, quat), SBMS_E_NONFINITE);
    assert_true(sbms_test_is_junk(quat, sizeof quat));

    fx_junk(rv, sizeof rv);
    assert_int_equal(sbms_task_quat_error(NULL, qok, rv), SBMS_E_ARG);
    assert_int_equal(sbms_task_quat_error(qok, NULL, rv), SBMS_E_ARG);
    assert_int_equal(sbms_task_quat_error(qok, qok, NULL), SBMS_E_ARG);
    assert_int_equal(sbms_task_quat_error(nanq, qok, rv), SBMS_E_NONFINITE);
    assert_int_equal(sbms_task_quat_error(qok, nanq, rv), SBMS_E_NONFINITE);
    assert_int_equal(sbms_task_quat_error(zero, qok, rv), SBMS_E_ARG);
    assert_int_equal(sbms_task_quat_error(qok, zero, rv), SBMS_E_ARG);
    assert_true(sbms_test_is_junk(rv, sizeof rv));

    /* hand cases: a half turn about x is (0, 1, 0, 0) whichever the sign, error pi x;
     * a quaternion and its negative are the same attitude (error exactly zero) */
    {
        const double half_x[4] = {0, 1, 0, 0}, neg[4] = {-0.9, -0.1, 0.3, -0.2}, id[4] = {1, 0, 0, 0};
        const double Rx[9] = {1, 0, 0, 0, -1, 0, 0, 0, -1}, Ry[9] = {-1, 0, 0, 0, 1, 0, 0, 0, -1};
        const double Rz[9] = {-1, 0, 0, 0, -1, 0, 0, 0, 1};
        assert_int_equal(sbms_task_quat_error(half_x, id, rv), SBMS_OK);
        fx_assert_close(rv[0], FX_PI, 1e-15, 0.0, "half turn", 0);
        assert_true(rv[1] == 0.0 && rv[2] == 0.0);
        assert_int_equal(sbms_task_quat_error(neg, qok, rv), SBMS_OK);
        assert_true(fx_max_abs(rv, 3) <= 1e-16);
        /* Shepperd's four branches: half turns about x, y, z and the identity */
        assert_int_equal(sbms_task_rot_to_quat(Rx, quat), SBMS_OK);
        assert_true(quat[0] == 0.0 && quat[1] == 1.0 && quat[2] == 0.0 && quat[3] == 0.0);
        assert_int_equal(sbms_task_rot_to_quat(Ry, quat), SBMS_OK);
        assert_true(quat[0] == 0.0 && quat[1] == 0.0 && quat[2] == 1.0 && quat[3] == 0.0);
        assert_int_equal(sbms_task_rot_to_quat(Rz, quat), SBMS_OK);
        assert_true(quat[0] == 0.0 && quat[1] == 0.0 && quat[2] == 0.0 && quat[3] == 1.0);
        assert_int_equal(sbms_task_rot_to_quat(Rok, quat), SBMS_OK);
        assert_true(quat[0] == 1.0 && quat[1] == 0.0 && quat[2] == 0.0 && quat[3] == 0.0);
    }
}

/* Verifies: SBMS-CORE-004, SBMS-CORE-005, SBMS-TSK-001 */
static void test_task_eval_rejects_each_argument_and_nonfinite_results(void **state)
{
    static task_eval_t e, bad;
    static sbms_task_t task;
    sbms_model_t m;
    double qd[1], qnan[1] = {NAN};
    const double p_nan[3] = {0, NAN, 0}, zero4[4] = {0, 0, 0, 0};
    int k;
    (void)state;
    task_inputs(&m, &e, qd);
    fx_junk(&task, sizeof task);
    assert_int_equal(sbms_task_eval(NULL, &e.dyn.mass, &e.dyn.bias, &e.jac, qd, NULL, NULL, &task), SBMS_E_ARG);
    assert_int_equal(sbms_task_eval(&e.dyn.kin, NULL, &e.dyn.bias, &e.jac, qd, NULL, NULL, &task), SBMS_E_ARG);
    assert_int_equal(sbms_task_eval(&e.dyn.kin, &e.dyn.mass, NULL, &e.jac, qd, NULL, NULL, &task), SBMS_E_ARG);
    assert_int_equal(sbms_task_eval(&e.dyn.kin, &e.dyn.mass, &e.dyn.bias, NULL, qd, NULL, NULL, &task), SBMS_E_ARG);
    assert_int_equal(sbms_task_eval(&e.dyn.kin, &e.dyn.mass, &e.dyn.bias, &e.jac, NULL, NULL, NULL, &task), SBMS_E_ARG);
    assert_int_equal(sbms_task_eval(&e.dyn.kin, &e.dyn.mass, &e.dyn.bias, &e.jac, qd, NULL, NULL, NULL), SBMS_E_ARG);
    /* sizes, one at a time */
    for (k = 0; k < 5; ++k) {
        bad = e;
        switch (k) {
        case 0: bad.dyn.kin.n = 0; break;
        case 1: bad.dyn.kin.n = SBMS_MAX_DOF + 1; break;
        case 2: bad.dyn.mass.n = 2; break;
        case 3: bad.dyn.bias.n = 2; break;
        default: bad.jac.n = 2; break;
        }
        assert_int_equal(sbms_task_eval(&bad.dyn.kin, &bad.dyn.mass, &bad.dyn.bias, &bad.jac, qd, NULL, NULL,
                                        &task), SBMS_E_ARG);
    }
    assert_int_equal(sbms_task_eval(&e.dyn.kin, &e.dyn.mass, &e.dyn.bias, &e.jac, qnan, NULL, NULL, &task),
                     SBMS_E_NONFINITE);
    assert_int_equal(sbms_task_eval(&e.dyn.kin, &e.dyn.mass, &e.dyn.bias, &e.jac, qd, p_nan, NULL, &task),
                     SBMS_E_NONFINITE);
    assert_int_equal(sbms_task_eval(&e.dyn.kin, &e.dyn.mass, &e.dyn.bias, &e.jac, qd, NULL, zero4, &task),
                     SBMS_E_ARG);
    assert_true(sbms_test_is_junk(&task, sizeof task));

    /* a kinematics record whose EE attitude is not finite: the EE quaternion refuses it */
    bad = e;
    bad.dyn.kin.R_b_ee[4] = NAN;
    assert_int_equal(sbms_task_eval(&bad.dyn.kin, &bad.dyn.mass, &bad.dyn.bias, &bad.jac, qd, NULL, NULL, &task),
                     SBMS_E_NONFINITE);
    /* joint rates of 1e300 rad/s: finite input, the acceleration w x (w x d) overflows */
    qd[0] = 1e300;
    assert_int_equal(sbms_task_eval(&e.dyn.kin, &e.dyn.mass, &e.dyn.bias, &e.jac, qd, NULL, NULL, &task),
                     SBMS_E_NONFINITE);
    assert_false(sbms_la_all_finite(task.xdd_bias_I, 6));
    /* a base drifting at the largest double along x and y, no rotation, turned 45 deg
     * about z: every input finite, the inertial EE velocity is beyond double while the
     * acceleration (the base does not turn) stays finite */
    {
        const double q45[4] = {cos(FX_PI / 8), 0, 0, sin(FX_PI / 8)};
        qd[0] = 0.0;
        bad = e;
        for (k = 0; k < 6; ++k) {
            bad.dyn.bias.base_twist[k] = (k < 2) ? DBL_MAX : 0.0;
        }
        assert_int_equal(sbms_task_eval(&bad.dyn.kin, &bad.dyn.mass, &bad.dyn.bias, &bad.jac, qd, NULL, q45,
                                        &task), SBMS_E_NONFINITE);
        assert_true(sbms_la_all_finite(task.xdd_bias_I, 6));
        assert_false(sbms_la_all_finite(task.v_I_ee, 6));
    }
}

/* Verifies: SBMS-CORE-004, SBMS-CORE-005, SBMS-TSK-003 */
static void test_task_joint_prediction_rejects_each_argument_and_reports_dynamics(void **state)
{
    static sbms_task_ws_t tws;
    sbms_model_t m, m2;
    sbms_traj_t t, t2;
    sbms_task_joint_run_t run;
    sbms_task_joint_pred_t pred, pred2;
    sbms_real Jbw[3][SBMS_MAX_DOF];
    sbms_mass_t mass;
    const double q0[1] = {0.0}, q1[1] = {0.5};
    (void)state;
    fx_load_model("onelink", &m);
    assert_int_equal(sbms_traj_plan(&t, 1, q0, q1, 2.0), SBMS_OK);

    /* base-rate Jacobian */
    assert_int_equal(sbms_task_base_rate_jacobian(NULL, Jbw), SBMS_E_ARG);
    assert_int_equal(sbms_dyn_eval(&m, q0, q0, NULL, &ws), SBMS_OK);
    mass = ws.mass;
    assert_int_equal(sbms_task_base_rate_jacobian(&mass, NULL), SBMS_E_ARG);
    mass.n = 0;
    assert_int_equal(sbms_task_base_rate_jacobian(&mass, Jbw), SBMS_E_ARG);
    mass.n = SBMS_MAX_DOF + 1;
    assert_int_equal(sbms_task_base_rate_jacobian(&mass, Jbw), SBMS_E_ARG);

    /* begin / advance / the one-shot form, one argument at a time */
    fx_junk(&run, sizeof run);
    assert_int_equal(sbms_task_predict_joint_begin(NULL, &m, &t, 8), SBMS_E_ARG);
    assert_int_equal(sbms_task_predict_joint_begin(&run, NULL, &t, 8), SBMS_E_ARG);
    assert_int_equal(sbms_task_predict_joint_begin(&run, &m, NULL, 8), SBMS_E_ARG);
    t2 = t;
    t2.n = 2;
    assert_int_equal(sbms_task_predict_joint_begin(&run, &m, &t2, 8), SBMS_E_ARG);
    assert_int_equal(sbms_task_predict_joint_begin(&run, &m, &t, 0), SBMS_E_ARG);
    assert_int_equal(sbms_task_predict_joint_begin(&run, &m, &t, 1025), SBMS_E_ARG);
    assert_true(sbms_test_is_junk(&run, sizeof run));
    assert_int_equal(sbms_task_predict_joint_begin(&run, &m, &t, 8), SBMS_OK);
    fx_junk(&pred, sizeof pred);
    assert_int_equal(sbms_task_predict_joint_advance(NULL, &tws, &pred, 1), SBMS_E_ARG);
    assert_int_equal(sbms_task_predict_joint_advance(&run, NULL, &pred, 1), SBMS_E_ARG);
    assert_int_equal(sbms_task_predict_joint_advance(&run, &tws, NULL, 1), SBMS_E_ARG);
    assert_int_equal(sbms_task_predict_joint_advance(&run, &tws, &pred, 0), SBMS_E_ARG);
    run.model = NULL;
    assert_int_equal(sbms_task_predict_joint_advance(&run, &tws, &pred, 1), SBMS_E_ARG);
    assert_true(sbms_test_is_junk(&pred, sizeof pred));
    assert_int_equal(sbms_task_predict_joint_path(&m, &t, 8, NULL, &pred), SBMS_E_ARG);
    assert_int_equal(sbms_task_predict_joint_path(&m, &t, 8, &tws, NULL), SBMS_E_ARG);
    assert_int_equal(sbms_task_predict_joint_path(&m, &t, 0, &tws, &pred), SBMS_E_ARG);
    assert_true(sbms_test_is_junk(&pred, sizeof pred));

    /* a finished run stays finished: a further call does no step and the same numbers */
    assert_int_equal(sbms_task_predict_joint_begin(&run, &m, &t, 8), SBMS_OK);
    assert_int_equal(sbms_task_predict_joint_advance(&run, &tws, &pred, 100), SBMS_OK);
    assert_int_equal(run.done, 1);
    pred2 = pred;
    assert_int_equal(sbms_task_predict_joint_advance(&run, &tws, &pred, 1), SBMS_OK);
    assert_memory_equal(&pred, &pred2, sizeof pred);

    /* the dynamics fail: a non-finite goal at the start (kinematics), H*_q singular at
     * the start (the ellipsoid's factorization), a goal corrupted after the start (the
     * first RK4 step) */
    t2 = t;
    t2.q_goal_rad[0] = NAN;
    assert_int_equal(sbms_task_predict_joint_path(&m, &t2, 8, &tws, &pred), SBMS_E_NONFINITE);
    mass_on_its_axis(&m2);
    assert_int_equal(sbms_task_predict_joint_path(&m2, &t, 8, &tws, &pred), SBMS_E_NOT_PD);
    t2 = t;
    assert_int_equal(sbms_task_predict_joint_begin(&run, &m, &t2, 8), SBMS_OK);
    assert_int_equal(sbms_task_predict_joint_advance(&run, &tws, &pred, 1), SBMS_OK);
    t2.q_goal_rad[0] = NAN;
    assert_int_equal(sbms_task_predict_joint_advance(&run, &tws, &pred, 1), SBMS_E_NONFINITE);

    /* a path of 1e300 rad: every step finite in, the base rate's RK4 stages overflow and
     * the attitude is reported non-finite, not as a rotation */
    {
        const double far[1] = {1e300};
        assert_int_equal(sbms_traj_plan(&t2, 1, q0, far, 2.0), SBMS_OK);
        assert_int_equal(sbms_task_predict_joint_path(&m, &t2, 4, &tws, &pred), SBMS_E_NONFINITE);
    }
}

/* Verifies: SBMS-TSK-003 */
static void test_task_joint_prediction_beyond_a_half_turn_reports_the_shorter_way(void **state)
{
    /* onelink turned 80 rad: the base turns the other way by more than pi, so the
     * integrated quaternion ends with w < 0; the prediction gives it with w >= 0 (the
     * same attitude), unit norm, an angle in [0, pi], and the same rotation as two
     * halves composed (the path integral of eq. 3 splits at any point) */
    static sbms_task_ws_t tws;
    sbms_model_t m;
    sbms_traj_t t, ta, tb;
    sbms_task_joint_pred_t p, pa, pb;
    const double q0[1] = {0.0}, qh[1] = {40.0}, q1[1] = {80.0};
    double qab[4], rv[3], nn = 0.0;
    int k;
    (void)state;
    fx_load_model("onelink", &m);
    assert_int_equal(sbms_traj_plan(&t, 1, q0, q1, 2.0), SBMS_OK);
    assert_int_equal(sbms_traj_plan(&ta, 1, q0, qh, 2.0), SBMS_OK);
    assert_int_equal(sbms_traj_plan(&tb, 1, qh, q1, 2.0), SBMS_OK);
    assert_int_equal(sbms_task_predict_joint_path(&m, &t, 1024, &tws, &p), SBMS_OK);
    assert_int_equal(sbms_task_predict_joint_path(&m, &ta, 512, &tws, &pa), SBMS_OK);
    assert_int_equal(sbms_task_predict_joint_path(&m, &tb, 512, &tws, &pb), SBMS_OK);
    for (k = 0; k < 4; ++k) {
        nn += p.quat_b1_b0[k] * p.quat_b1_b0[k];
    }
    assert_true(p.quat_b1_b0[0] >= 0.0);
    fx_assert_close(nn, 1.0, 0.0, 1e-14, "unit quaternion", 0);
    assert_true(p.angle_rad >= 0.0 && p.angle_rad <= FX_PI);
    /* composition in the base-start frame: q(0 -> 1) = q(0 -> h) (x) q(h -> 1) */
    qab[0] = pa.quat_b1_b0[0] * pb.quat_b1_b0[0] - pa.quat_b1_b0[1] * pb.quat_b1_b0[1]
             - pa.quat_b1_b0[2] * pb.quat_b1_b0[2] - pa.quat_b1_b0[3] * pb.quat_b1_b0[3];
    qab[1] = pa.quat_b1_b0[0] * pb.quat_b1_b0[1] + pa.quat_b1_b0[1] * pb.quat_b1_b0[0]
             + pa.quat_b1_b0[2] * pb.quat_b1_b0[3] - pa.quat_b1_b0[3] * pb.quat_b1_b0[2];
    qab[2] = pa.quat_b1_b0[0] * pb.quat_b1_b0[2] - pa.quat_b1_b0[1] * pb.quat_b1_b0[3]
             + pa.quat_b1_b0[2] * pb.quat_b1_b0[0] + pa.quat_b1_b0[3] * pb.quat_b1_b0[1];
    qab[3] = pa.quat_b1_b0[0] * pb.quat_b1_b0[3] + pa.quat_b1_b0[1] * pb.quat_b1_b0[2]
             - pa.quat_b1_b0[2] * pb.quat_b1_b0[1] + pa.quat_b1_b0[3] * pb.quat_b1_b0[0];
    assert_int_equal(sbms_task_quat_error(qab, p.quat_b1_b0, rv), SBMS_OK);
    print_message("onelink 80 rad: base angle %.9f rad, halves composed differ by %.2e rad\n",
                  p.angle_rad, sqrt(rv[0] * rv[0] + rv[1] * rv[1] + rv[2] * rv[2]));
    assert_true(fx_max_abs(rv, 3) <= 1e-9);
    /* the halves themselves turn more than a half turn in all (the flip was needed) */
    assert_true(pa.angle_rad + pb.angle_rad > FX_PI);
}

/* Verifies: SBMS-CORE-004, SBMS-CORE-005, SBMS-TSK-004 */
static void test_task_line_rejects_each_argument_and_writes_nothing(void **state)
{
    const double p0[3] = {0.1, 0.2, 0.3}, p1[3] = {0.4, 0.2, 0.3}, nan3[3] = {0, NAN, 0};
    const double qa[4] = {1, 0, 0, 0}, qb[4] = {0, 0, 0, 1}, nan4[4] = {1, 0, NAN, 0}, zero4[4] = {0};
    sbms_task_line_t line, ok;
    double s = 7.0, sd = 7.0, sdd = 7.0, p[3], quat[4], xd[6], xdd[6], p2[3], quat2[4], xd2[6], xdd2[6];
    (void)state;
    /* the quintic law */
    assert_int_equal(sbms_task_quintic(0.5, 1.0, NULL, &sd, &sdd), SBMS_E_ARG);
    assert_int_equal(sbms_task_quintic(0.5, 1.0, &s, NULL, &sdd), SBMS_E_ARG);
    assert_int_equal(sbms_task_quintic(0.5, 1.0, &s, &sd, NULL), SBMS_E_ARG);
    assert_int_equal(sbms_task_quintic(0.5, 0.0, &s, &sd, &sdd), SBMS_E_ARG);
    assert_int_equal(sbms_task_quintic(0.5, NAN, &s, &sd, &sdd), SBMS_E_ARG);
    assert_int_equal(sbms_task_quintic(0.5, INFINITY, &s, &sd, &sdd), SBMS_E_NONFINITE);
    assert_int_equal(sbms_task_quintic(NAN, 1.0, &s, &sd, &sdd), SBMS_E_NONFINITE);
    assert_true(s == 7.0 && sd == 7.0 && sdd == 7.0);
    /* hand values: s(1/2) = 1/2, s'(1/2) = 30/16 / T, s''(1/2) = 0; clamped outside [0, T] */
    assert_int_equal(sbms_task_quintic(1.0, 2.0, &s, &sd, &sdd), SBMS_OK);
    assert_true(s == 0.5 && sd == 15.0 / 16.0 && sdd == 0.0);
    assert_int_equal(sbms_task_quintic(3.0, 2.0, &s, &sd, &sdd), SBMS_OK);
    assert_true(s == 1.0 && sd == 0.0 && sdd == 0.0);

    fx_junk(&line, sizeof line);
    assert_int_equal(sbms_task_line_plan(NULL, p0, qa, p1, qb, 1.0), SBMS_E_ARG);
    assert_int_equal(sbms_task_line_plan(&line, NULL, qa, p1, qb, 1.0), SBMS_E_ARG);
    assert_int_equal(sbms_task_line_plan(&line, p0, NULL, p1, qb, 1.0), SBMS_E_ARG);
    assert_int_equal(sbms_task_line_plan(&line, p0, qa, NULL, qb, 1.0), SBMS_E_ARG);
    assert_int_equal(sbms_task_line_plan(&line, nan3, qa, p1, qb, 1.0), SBMS_E_NONFINITE);
    assert_int_equal(sbms_task_line_plan(&line, p0, qa, nan3, qb, 1.0), SBMS_E_NONFINITE);
    assert_int_equal(sbms_task_line_plan(&line, p0, nan4, p1, qb, 1.0), SBMS_E_NONFINITE);
    assert_int_equal(sbms_task_line_plan(&line, p0, qa, p1, nan4, 1.0), SBMS_E_NONFINITE);
    assert_int_equal(sbms_task_line_plan(&line, p0, qa, p1, qb, INFINITY), SBMS_E_NONFINITE);
    assert_int_equal(sbms_task_line_plan(&line, p0, qa, p1, qb, -1.0), SBMS_E_ARG);
    assert_int_equal(sbms_task_line_plan(&line, p0, zero4, p1, qb, 1.0), SBMS_E_ARG);
    assert_int_equal(sbms_task_line_plan(&line, p0, qa, p1, zero4, 1.0), SBMS_E_ARG);
    assert_true(sbms_test_is_junk(&line, sizeof line));

    /* a half turn about z given as -qb: the same hemisphere is chosen, angle pi about z */
    {
        const double qneg[4] = {0, 0, 0, -1};
        assert_int_equal(sbms_task_line_plan(&ok, p0, qa, p1, qneg, 2.0), SBMS_OK);
        fx_assert_close(ok.angle_rad, FX_PI, 1e-15, 0.0, "half turn", 0);
        fx_assert_close(fabs(ok.axis[2]), 1.0, 1e-15, 0.0, "axis z", 0);
    }
    /* eval: NULL line, non-finite time; each output may be NULL and the others are the
     * same numbers */
    assert_int_equal(sbms_task_line_eval(NULL, 0.5, p, quat, xd, xdd), SBMS_E_ARG);
    assert_int_equal(sbms_task_line_eval(&ok, NAN, p, quat, xd, xdd), SBMS_E_NONFINITE);
    assert_int_equal(sbms_task_line_eval(&ok, 0.7, p, quat, xd, xdd), SBMS_OK);
    assert_int_equal(sbms_task_line_eval(&ok, 0.7, NULL, NULL, xd2, NULL), SBMS_OK);
    assert_int_equal(sbms_task_line_eval(&ok, 0.7, p2, quat2, NULL, xdd2), SBMS_OK);
    assert_memory_equal(p, p2, sizeof p);
    assert_memory_equal(quat, quat2, sizeof quat);
    assert_memory_equal(xd, xd2, sizeof xd);
    assert_memory_equal(xdd, xdd2, sizeof xdd);
}

/* ---- resolved-acceleration law (rac.c) ------------------------------------------------ */

/* a reference at onelink's own EE pose (zero error) */
static void rac_ref_here(const sbms_model_t *m, const double q[], sbms_rac_ref_t *ref)
{
    static sbms_rac_ws_t w;
    const double zero[SBMS_MAX_DOF] = {0};
    assert_int_equal(sbms_dyn_eval(m, q, zero, NULL, &w.dyn), SBMS_OK);
    assert_int_equal(sbms_jac_ee(&w.dyn.kin, &w.dyn.mass, &w.jac), SBMS_OK);
    assert_int_equal(sbms_task_eval(&w.dyn.kin, &w.dyn.mass, &w.dyn.bias, &w.jac, zero, NULL, NULL, &w.task),
                     SBMS_OK);
    memset(ref, 0, sizeof *ref);
    memcpy(ref->p, w.task.p_I_ee, sizeof ref->p);
    memcpy(ref->quat, w.task.quat_I_ee, sizeof ref->quat);
    ref->quat_base[0] = 1.0;
}

/* Verifies: SBMS-CORE-004, SBMS-TSK-005 */
static void test_rac_gains_reject_each_bad_argument(void **state)
{
    static sbms_rac_ws_t rws;
    sbms_model_t m;
    sbms_rac_gains_t g, ok;
    sbms_rac_ref_t ref;
    sbms_rac_out_t o;
    const double q[1] = {0.4}, qd[1] = {0.1};
    double tau[1];
    int k;
    (void)state;
    fx_load_model("onelink", &m);
    assert_int_equal(sbms_rac_gains_default(NULL, &m, 0u, 10.0, 1e-3, 0.1, 20.0), SBMS_E_ARG);
    assert_int_equal(sbms_rac_gains_default(&g, NULL, 0u, 10.0, 1e-3, 0.1, 20.0), SBMS_E_ARG);
    m.n = 0;
    assert_int_equal(sbms_rac_gains_default(&g, &m, 0u, 10.0, 1e-3, 0.1, 20.0), SBMS_E_ARG);
    m.n = SBMS_MAX_DOF + 1;
    assert_int_equal(sbms_rac_gains_default(&g, &m, 0u, 10.0, 1e-3, 0.1, 20.0), SBMS_E_ARG);
    m.n = 1;
    assert_int_equal(sbms_rac_gains_default(&g, &m, 0u, 0.0, 1e-3, 0.1, 20.0), SBMS_E_ARG);
    assert_int_equal(sbms_rac_gains_default(&g, &m, 0u, INFINITY, 1e-3, 0.1, 20.0), SBMS_E_ARG);
    assert_int_equal(sbms_rac_gains_default(&g, &m, 0u, 10.0, 0.0, 0.1, 20.0), SBMS_E_ARG);
    assert_int_equal(sbms_rac_gains_default(&g, &m, 0u, 10.0, INFINITY, 0.1, 20.0), SBMS_E_ARG);
    assert_int_equal(sbms_rac_gains_default(&g, &m, 0u, 10.0, 1e-3, -0.1, 20.0), SBMS_E_ARG);
    assert_int_equal(sbms_rac_gains_default(&g, &m, 0u, 10.0, 1e-3, INFINITY, 20.0), SBMS_E_ARG);
    assert_int_equal(sbms_rac_gains_default(&g, &m, 0u, 10.0, 1e-3, 0.1, 0.0), SBMS_E_ARG);
    assert_int_equal(sbms_rac_gains_default(&g, &m, 0u, 10.0, 1e-3, 0.1, INFINITY), SBMS_E_ARG);
    assert_int_equal(sbms_rac_gains_default(&g, &m, 4u, 10.0, 1e-3, 0.1, 20.0), SBMS_E_ARG);
    /* hand values; a joint without limits gets the default torque limit */
    m.joint_limited[0] = 0;
    assert_int_equal(sbms_rac_gains_default(&ok, &m, 0u, 10.0, 1e-3, 0.1, 20.0), SBMS_OK);
    assert_true(ok.kp_1_s2[5] == 100.0 && ok.kv_1_s[5] == 20.0 && ok.kv_null_1_s == 20.0);
    assert_true(ok.kp_base_1_s2 == 100.0 && ok.kv_base_1_s == 20.0 && ok.tau_max_Nm[0] == 20.0);
    m.joint_limited[0] = 1;

    /* the step checks the gains, each condition alone: E_ARG, zero torque, no fault */
    rac_ref_here(&m, q, &ref);
    for (k = 0; k < 24; ++k) {
        g = ok;
        switch (k) {
        case 0: g.n = 2; break;
        case 1: g.mode = 8u; break;
        case 2: g.kp_1_s2[3] = -1.0; break;
        case 3: g.kv_1_s[3] = -1.0; break;
        case 4: g.kp_1_s2[3] = INFINITY; break;
        case 5: g.kv_1_s[3] = INFINITY; break;
        case 6: g.kv_null_1_s = -1.0; break;
        case 7: g.kp_base_1_s2 = -1.0; break;
        case 8: g.kv_base_1_s = -1.0; break;
        case 9: g.sigma0 = 0.0; break;
        case 10: g.lambda_max = -1.0; break;
        case 11: g.kv_null_1_s = INFINITY; break;
        case 12: g.kp_base_1_s2 = INFINITY; break;
        case 13: g.kv_base_1_s = INFINITY; break;
        case 14: g.sigma0 = INFINITY; break;
        case 15: g.lambda_max = INFINITY; break;
        case 16: g.tau_max_Nm[0] = 0.0; break;
        case 17: g.tau_max_Nm[0] = INFINITY; break;
        case 18: g.kp_1_s2[0] = NAN; break;
        case 19: g.kv_1_s[0] = NAN; break;
        case 20: g.kv_null_1_s = NAN; break;
        case 21: g.sigma0 = NAN; break;
        case 22: g.lambda_max = NAN; break;
        default: g.tau_max_Nm[0] = NAN; break;
        }
        tau[0] = 7.0;
        fx_junk(&o, sizeof o);
        if (sbms_rac_step(&m, &g, q, qd, NULL, NULL, NULL, &ref, NULL, &rws, tau, &o) != SBMS_E_ARG) {
            fail_msg("gain case %d accepted", k);
        }
        assert_true(tau[0] == 0.0 && o.faults == 0u && o.rows == 0);
    }
}

/* Verifies: SBMS-CORE-004, SBMS-CORE-005, SBMS-TSK-005 */
static void test_rac_step_rejects_each_argument_and_reports_failures(void **state)
{
    static sbms_rac_ws_t rws;
    sbms_model_t m, m2;
    sbms_rac_gains_t g, gr;
    sbms_rac_ref_t ref, r2;
    sbms_rac_out_t o;
    const double q[1] = {0.4}, qd[1] = {0.1}, nan1[1] = {NAN}, zero4[4] = {0};
    double tau[1] = {7.0}, tw[6] = {0}, qdd0[1] = {0.0}, pnan[3] = {0, 0, NAN};
    int k;
    (void)state;
    fx_load_model("onelink", &m);
    assert_int_equal(sbms_rac_gains_default(&g, &m, 0u, 10.0, 1e-3, 0.1, 20.0), SBMS_OK);
    rac_ref_here(&m, q, &ref);
    /* before n is known nothing is written */
    assert_int_equal(sbms_rac_step(NULL, &g, q, qd, NULL, NULL, NULL, &ref, NULL, &rws, tau, &o), SBMS_E_ARG);
    m.n = 0;
    assert_int_equal(sbms_rac_step(&m, &g, q, qd, NULL, NULL, NULL, &ref, NULL, &rws, tau, &o), SBMS_E_ARG);
    m.n = SBMS_MAX_DOF + 1;
    assert_int_equal(sbms_rac_step(&m, &g, q, qd, NULL, NULL, NULL, &ref, NULL, &rws, tau, &o), SBMS_E_ARG);
    m.n = 1;
    assert_true(tau[0] == 7.0);
    assert_int_equal(sbms_rac_step(&m, &g, q, qd, NULL, NULL, NULL, &ref, NULL, &rws, NULL, &o), SBMS_E_ARG);
    /* then the safe torque, one NULL at a time */
    for (k = 0; k < 5; ++k) {
        tau[0] = 7.0;
        assert_int_equal(sbms_rac_step(&m, k == 0 ? NULL : &g, k == 1 ? NULL : q, k == 2 ? NULL : qd, NULL, NULL,
                                       NULL, k == 3 ? NULL : &ref, NULL, k == 4 ? NULL : &rws, tau, &o),
                         SBMS_E_ARG);
        assert_true(tau[0] == 0.0);
    }
    /* the reaction null space needs n >= rows: 9 (pose) or 6 (position) > 1 */
    assert_int_equal(sbms_rac_gains_default(&gr, &m, SBMS_RAC_RNS, 10.0, 1e-3, 0.1, 20.0), SBMS_OK);
    assert_int_equal(sbms_rac_step(&m, &gr, q, qd, NULL, NULL, NULL, &ref, NULL, &rws, tau, &o), SBMS_E_ARG);

    /* each non-finite input alone: E_NONFINITE, NONFINITE_INPUT, zero torque */
    for (k = 0; k < 9; ++k) {
        const double *qq = q, *qqd = qd, *twp = tw, *qd0 = qdd0;
        r2 = ref;
        switch (k) {
        case 0: qq = nan1; break;
        case 1: qqd = nan1; break;
        case 2: tw[4] = NAN; break;
        case 3: r2.p[1] = NAN; break;
        case 4: r2.quat[2] = INFINITY; break;
        case 5: r2.xd[5] = NAN; break;
        case 6: r2.xdd[0] = NAN; break;
        case 7: r2.quat_base[3] = NAN; break;
        default: qd0 = nan1; break;
        }
        tau[0] = 7.0;
        if (sbms_rac_step(&m, &g, qq, qqd, NULL, NULL, twp, &r2, qd0, &rws, tau, &o) != SBMS_E_NONFINITE) {
            fail_msg("non-finite case %d accepted", k);
        }
        assert_true(o.faults == SBMS_FAULT_NONFINITE_INPUT && tau[0] == 0.0);
        tw[4] = 0.0;
    }
    /* the model terms refuse: a non-finite or zero base pose (input), a singular model */
    assert_int_equal(sbms_rac_step(&m, &g, q, qd, pnan, NULL, NULL, &ref, NULL, &rws, tau, &o), SBMS_E_NONFINITE);
    assert_true(o.faults == SBMS_FAULT_NONFINITE_INPUT);
    assert_int_equal(sbms_rac_step(&m, &g, q, qd, NULL, zero4, NULL, &ref, NULL, &rws, tau, &o), SBMS_E_ARG);
    assert_true(o.faults == SBMS_FAULT_NONFINITE_INPUT);
    collinear_point_masses(&m2);
    assert_int_equal(sbms_rac_step(&m2, &g, q, qd, NULL, NULL, NULL, &ref, NULL, &rws, tau, &o), SBMS_E_NOT_PD);
    assert_true(o.faults == SBMS_FAULT_DYNAMICS && tau[0] == 0.0);
    mass_on_its_axis(&m2);
    assert_int_equal(sbms_rac_step(&m2, &g, q, qd, NULL, NULL, NULL, &ref, NULL, &rws, tau, &o), SBMS_E_NOT_PD);
    assert_true(o.faults == SBMS_FAULT_DYNAMICS);
    /* a zero reference attitude (finite, not a rotation) */
    r2 = ref;
    memset(r2.quat, 0, sizeof r2.quat);
    assert_int_equal(sbms_rac_step(&m, &g, q, qd, NULL, NULL, NULL, &r2, NULL, &rws, tau, &o), SBMS_E_ARG);
    assert_true(o.faults == SBMS_FAULT_NONFINITE_INPUT && tau[0] == 0.0);
    /* a gain so large that the torque overflows: NONFINITE_TORQUE, zero torque */
    r2 = ref;
    r2.p[0] += 1.0;
    gr = g;
    gr.kp_1_s2[0] = 1e308;
    assert_int_equal(sbms_rac_step(&m, &gr, q, qd, NULL, NULL, NULL, &r2, NULL, &rws, tau, &o), SBMS_E_NONFINITE);
    assert_true(o.faults == SBMS_FAULT_NONFINITE_TORQUE && tau[0] == 0.0 && !isfinite(o.tau_unsat_Nm[0]));
    /* out may be NULL: the same torque as with it */
    {
        double t1[1], t2[1];
        assert_int_equal(sbms_rac_step(&m, &g, q, qd, NULL, NULL, NULL, &r2, NULL, &rws, t1, &o), SBMS_OK);
        assert_int_equal(sbms_rac_step(&m, &g, q, qd, NULL, NULL, NULL, &r2, NULL, &rws, t2, NULL), SBMS_OK);
        assert_true(t1[0] == t2[0] && t1[0] != 0.0);
    }
    /* the reaction null space on arm7 (position task, 6 rows <= 7): no measured base
     * attitude means the reference's own (identity here, as the NULL pose), so the same
     * torque bit for bit; a zero base reference is refused as input */
    {
        sbms_model_t m7;
        sbms_rac_gains_t g7;
        sbms_rac_ref_t r7;
        const double q7[7] = {0.4, -0.6, 0.5, 0.9, -0.4, 0.6, 0.2}, qd7[7] = {0.1, 0, 0, 0.2, 0, 0, -0.1};
        const double id[4] = {1, 0, 0, 0};
        double ta[7], tb[7];
        fx_load_model("arm7", &m7);
        assert_int_equal(sbms_rac_gains_default(&g7, &m7, SBMS_RAC_POSITION_ONLY | SBMS_RAC_RNS, 10.0, 1e-4, 0.05,
                                                80.0), SBMS_OK);
        rac_ref_here(&m7, q7, &r7);
        r7.p[2] += 0.01;
        assert_int_equal(sbms_rac_step(&m7, &g7, q7, qd7, NULL, NULL, NULL, &r7, NULL, &rws, ta, &o), SBMS_OK);
        assert_int_equal(o.rows, 6);
        assert_int_equal(sbms_rac_step(&m7, &g7, q7, qd7, NULL, id, NULL, &r7, NULL, &rws, tb, &o), SBMS_OK);
        assert_memory_equal(ta, tb, sizeof ta);
        memset(r7.quat_base, 0, sizeof r7.quat_base);
        assert_int_equal(sbms_rac_step(&m7, &g7, q7, qd7, NULL, id, NULL, &r7, NULL, &rws, ta, &o), SBMS_E_ARG);
        assert_true(o.faults == SBMS_FAULT_NONFINITE_INPUT && ta[0] == 0.0 && ta[6] == 0.0);
    }
    /* arm7 with every mass and inertia times 1e-305 (a model no loader gives): the
     * dynamics and J* are finite, J* H*^-1 is beyond double (its entries ~1e305 times
     * sums of levers): the SVD of the task rows refuses it, sigma stays 0, DYNAMICS */
    {
        sbms_model_t m7;
        sbms_rac_gains_t g7;
        sbms_rac_ref_t r7;
        const double q7[7] = {0.4, -0.6, 0.5, 0.9, -0.4, 0.6, 0.2}, qd7[7] = {0};
        double t7[7];
        fx_load_model("arm7", &m7);
        rac_ref_here(&m7, q7, &r7);
        for (k = 0; k <= m7.n; ++k) {
            int c;
            m7.body_mass[k] *= 1e-305;
            for (c = 0; c < 9; ++c) {
                m7.body_inertia[k][c] *= 1e-305;
            }
        }
        assert_int_equal(sbms_model_derive(&m7), SBMS_OK);
        assert_int_equal(sbms_rac_gains_default(&g7, &m7, 0u, 10.0, 1e-3, 0.1, 20.0), SBMS_OK);
        t7[0] = 7.0;
        assert_int_equal(sbms_rac_step(&m7, &g7, q7, qd7, NULL, NULL, NULL, &r7, NULL, &rws, t7, &o), SBMS_E_NONFINITE);
        assert_true(o.faults == SBMS_FAULT_DYNAMICS && o.sigma == 0.0 && t7[0] == 0.0);
        for (k = 0; k < 6; ++k) {
            assert_true(sbms_la_all_finite(rws.task.Jstar_I[k], 7));
        }
        assert_false(sbms_la_all_finite(rws.W[0], 7) && sbms_la_all_finite(rws.W[1], 7)
                     && sbms_la_all_finite(rws.W[2], 7) && sbms_la_all_finite(rws.W[3], 7)
                     && sbms_la_all_finite(rws.W[4], 7) && sbms_la_all_finite(rws.W[5], 7));
    }
    /* lengths of 1e-170 m (a model no loader gives): J*'s linear rows square to 0 in
     * double, and with lambda_max = 0 the position task's G1 = 0 cannot be factored:
     * DYNAMICS, zero torque */
    m2 = m;
    for (k = 0; k < 3; ++k) {
        m2.body_a[1][k] *= 1e-170;
        m2.body_b[0][k] *= 1e-170;
        m2.body_b[1][k] *= 1e-170;
    }
    assert_int_equal(sbms_model_derive(&m2), SBMS_OK);
    assert_int_equal(sbms_rac_gains_default(&gr, &m2, SBMS_RAC_POSITION_ONLY, 10.0, 1e-3, 0.0, 20.0), SBMS_OK);
    rac_ref_here(&m2, q, &r2);
    tau[0] = 7.0;
    assert_int_equal(sbms_rac_step(&m2, &gr, q, qd, NULL, NULL, NULL, &r2, NULL, &rws, tau, &o), SBMS_E_NOT_PD);
    assert_true(o.faults == SBMS_FAULT_DYNAMICS && tau[0] == 0.0);
}

/* Verifies: SBMS-CORE-004, SBMS-CORE-005, SBMS-TSK-008 */
static void test_rac_prediction_rejects_each_argument_and_reports_failing_steps(void **state)
{
    static sbms_rac_pred_ws_t pws;
    sbms_model_t m, m2;
    sbms_rac_gains_t g, gh;
    sbms_task_line_t line, bad;
    sbms_rac_pred_run_t run;
    sbms_rac_pred_t pred, pred2;
    sbms_rac_ref_t ref;
    const double q[1] = {0.4}, qd[1] = {0.0};
    int k;
    (void)state;
    fx_load_model("onelink", &m);
    assert_int_equal(sbms_rac_gains_default(&g, &m, SBMS_RAC_POSITION_ONLY, 10.0, 1e-3, 0.1, 20.0), SBMS_OK);
    rac_ref_here(&m, q, &ref);
    assert_int_equal(sbms_task_line_plan(&line, ref.p, ref.quat, ref.p, NULL, 1.0), SBMS_OK);

    fx_junk(&run, sizeof run);
    fx_junk(&pred, sizeof pred);
    for (k = 0; k < 15; ++k) {
        sbms_model_t mm = m;
        sbms_rac_pred_run_t *r = (k == 0) ? NULL : &run;
        const sbms_model_t *mp = (k == 1) ? NULL : &mm;
        const sbms_rac_gains_t *gp = (k == 2) ? NULL : &g;
        const sbms_task_line_t *lp = (k == 3) ? NULL : &line;
        const double *qp = (k == 4) ? NULL : q, *qdp = (k == 5) ? NULL : qd;
        sbms_rac_pred_ws_t *wp = (k == 6) ? NULL : &pws;
        sbms_rac_pred_t *pp = (k == 7) ? NULL : &pred;
        int steps = (k == 8) ? 0 : (k == 9) ? 4097 : 10;
        double settle = (k == 12) ? -1.0 : (k == 13) ? INFINITY : (k == 14) ? NAN : 0.5;
        if (k == 10) {
            mm.n = 0;
        } else if (k == 11) {
            mm.n = SBMS_MAX_DOF + 1;
        }
        if (sbms_rac_predict_begin(r, mp, gp, lp, settle, qp, qdp, NULL, NULL, NULL, steps, wp, pp) != SBMS_E_ARG) {
            fail_msg("predict_begin case %d accepted", k);
        }
    }
    assert_true(sbms_test_is_junk(&run, sizeof run) && sbms_test_is_junk(&pred, sizeof pred));
    assert_int_equal(sbms_rac_predict_line(&m, &g, &line, 0.5, q, qd, NULL, NULL, NULL, 0, &pws, &pred, NULL),
                     SBMS_E_ARG);
    assert_int_equal(sbms_rac_predict_begin(&run, &m, &g, &line, 0.5, q, qd, NULL, NULL, NULL, 10, &pws, &pred),
                     SBMS_OK);
    assert_int_equal(sbms_rac_predict_advance(NULL, &pws, &pred, NULL, 1), SBMS_E_ARG);
    assert_int_equal(sbms_rac_predict_advance(&run, NULL, &pred, NULL, 1), SBMS_E_ARG);
    assert_int_equal(sbms_rac_predict_advance(&run, &pws, NULL, NULL, 1), SBMS_E_ARG);
    assert_int_equal(sbms_rac_predict_advance(&run, &pws, &pred, NULL, 0), SBMS_E_ARG);
    {
        sbms_rac_pred_run_t r0 = run;
        r0.model = NULL;
        assert_int_equal(sbms_rac_predict_advance(&r0, &pws, &pred, NULL, 1), SBMS_E_ARG);
    }
    /* a hold at the EE's own point: no error, no motion, no base rotation; a finished
     * run stays finished (a further call changes nothing) */
    assert_int_equal(sbms_rac_predict_advance(&run, &pws, &pred, NULL, 100), SBMS_OK);
    assert_int_equal(run.done, 1);
    assert_true(pred.err_max_m <= 1e-15 && pred.base_angle_max_rad <= 1e-15);
    pred2 = pred;
    assert_int_equal(sbms_rac_predict_advance(&run, &pws, &pred, NULL, 1), SBMS_OK);
    assert_memory_equal(&pred, &pred2, sizeof pred);
    /* with a joint without limits, qd_peak_ratio counts no joint */
    m2 = m;
    m2.joint_limited[0] = 0;
    assert_int_equal(sbms_rac_predict_line(&m2, &g, &line, 0.5, q, qd, NULL, NULL, NULL, 10, &pws, &pred, NULL),
                     SBMS_OK);
    assert_true(pred.qd_peak_ratio == 0.0);

    /* failing evaluations: a line whose duration was corrupted (the reference), a
     * singular model (the law), a gain that makes the first RK4 stage's rates overflow
     * in the second (the law at the mid-step) */
    bad = line;
    bad.duration_s = INFINITY;
    assert_int_equal(sbms_rac_predict_line(&m, &g, &bad, 0.5, q, qd, NULL, NULL, NULL, 10, &pws, &pred, NULL),
                     SBMS_E_NONFINITE);
    mass_on_its_axis(&m2);
    assert_int_equal(sbms_rac_predict_line(&m2, &g, &line, 0.5, q, qd, NULL, NULL, NULL, 10, &pws, &pred, NULL),
                     SBMS_E_NOT_PD);
    bad = line;
    bad.p0[0] += 0.1;
    bad.p1[0] += 0.1;
    gh = g;
    gh.kp_1_s2[0] = 1e300;
    gh.tau_max_Nm[0] = 1e308;
    assert_int_equal(sbms_rac_predict_line(&m, &gh, &bad, 0.5, q, qd, NULL, NULL, NULL, 10, &pws, &pred, NULL),
                     SBMS_E_NONFINITE);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_status_and_model_strings_name_every_value),
        cmocka_unit_test(test_la_mat3_products_match_hand_results),
        cmocka_unit_test(test_la_factorizations_reject_sizes_and_nonfinite),
        cmocka_unit_test(test_kin_and_jac_reject_null_and_sizes),
        cmocka_unit_test(test_manip_rejects_null_and_reports_an_overflowing_ellipsoid),
        cmocka_unit_test(test_dyn_functions_reject_null_sizes_and_nonfinite),
        cmocka_unit_test(test_dyn_degenerate_models_are_not_positive_definite),
        cmocka_unit_test(test_ctrl_gains_reject_each_bad_argument),
        cmocka_unit_test(test_ctrl_step_rejects_arguments_and_reports_law_failures),
        cmocka_unit_test(test_ctrl_plan_torque_rejects_arguments_and_failing_plans),
        cmocka_unit_test(test_traj_rejects_each_argument_and_checks_both_limits),
        cmocka_unit_test(test_model_prepare_rejects_nonfinite_axis_and_limits),
        cmocka_unit_test(test_task_quaternion_helpers_reject_each_argument_and_write_nothing),
        cmocka_unit_test(test_task_eval_rejects_each_argument_and_nonfinite_results),
        cmocka_unit_test(test_task_joint_prediction_rejects_each_argument_and_reports_dynamics),
        cmocka_unit_test(test_task_joint_prediction_beyond_a_half_turn_reports_the_shorter_way),
        cmocka_unit_test(test_task_line_rejects_each_argument_and_writes_nothing),
        cmocka_unit_test(test_rac_gains_reject_each_bad_argument),
        cmocka_unit_test(test_rac_step_rejects_each_argument_and_reports_failures),
        cmocka_unit_test(test_rac_prediction_rejects_each_argument_and_reports_failing_steps),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
