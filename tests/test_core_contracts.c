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

#include <math.h>
#include <string.h>

#include "sbms/ctrl.h"
#include "sbms/dyn.h"
#include "sbms/jac.h"
#include "sbms/kin.h"
#include "sbms/la.h"
#include "sbms/manip.h"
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
}

/* onelink whose link is a point mass on its own joint axis: the base block is fine, but
 * turning the joint moves no mass, so H*_q = 0 exactly */
static void mass_on_its_axis(sbms_model_t *m)
{
    fx_load_model("onelink", m);
    memset(m->body_inertia[1], 0, sizeof m->body_inertia[1]);
    m->body_a[1][0] = 0.0;
    m->body_a[1][2] = 0.3;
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
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
