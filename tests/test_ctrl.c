/*
 * test_ctrl.c - the computed-torque law of eq. (8): inverse dynamics with zero gains,
 * the feedback terms, the base-twist options, saturation, and the safe torque on bad input.
 *
 * The inverse-dynamics checks use two independent references: the core's own H*_q and c*
 * (sbms_dyn_eval), and the plant's floating-base articulated-body algorithm (sim/plant.h),
 * which shares no code with the core: applying the law's torque to the plant must give
 * the desired joint acceleration.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <string.h>

#include "sbms/ctrl.h"
#include "sbms/rac.h"
#include "plant.h"
#include "support/fixtures.h"

#define NMODELS 2
static const char *const law_models[NMODELS] = {"table1", "arm7"};

/* gains with no feedback and limits far away: the law is pure inverse dynamics */
static void gains_open_loop(sbms_ctrl_gains_t *g, int n)
{
    int j;
    fx_junk(g, sizeof *g);
    g->n = n;
    for (j = 0; j < n; ++j) {
        g->kp_1_s2[j] = 0.0;
        g->kv_1_s[j] = 0.0;
        g->tau_max_Nm[j] = 1e12;
    }
}

static void random_state(fx_rng_t *rng, int n, double *q, double *qd, double *twist)
{
    fx_uniform_vec(rng, q, n, -FX_PI, FX_PI);
    fx_uniform_vec(rng, qd, n, -1.0, 1.0);
    if (twist != NULL) {
        fx_uniform_vec(rng, twist, 6, -0.2, 0.2);
    }
}

/* Verifies: SBMS-CTL-001 */
static void test_ctrl_zero_gains_torque_is_Hstar_qdd_plus_cstar(void **state)
{
    /* tau = H*_q qdd_d + c*(q, qd) exactly (to rounding) when Kp = Kv = 0 */
    sbms_model_t m;
    sbms_ctrl_gains_t g;
    sbms_dyn_ws_t ws, ref;
    sbms_ctrl_out_t out;
    fx_rng_t rng;
    double q[SBMS_MAX_DOF], qd[SBMS_MAX_DOF], qdd_d[SBMS_MAX_DOF], tau[SBMS_MAX_DOF], twist[6];
    int k, i, j, mi;
    (void)state;
    fx_rng_seed(&rng, 11);
    for (mi = 0; mi < NMODELS; ++mi) {
        fx_load_model(law_models[mi], &m);
        gains_open_loop(&g, m.n);
        for (k = 0; k < 20; ++k) {
            random_state(&rng, m.n, q, qd, twist);
            fx_uniform_vec(&rng, qdd_d, m.n, -2.0, 2.0);
            fx_junk(&ws, sizeof ws);
            fx_junk(tau, sizeof tau);

            assert_int_equal(sbms_ctrl_step(&m, &g, q, qd, twist, q, qd, qdd_d, &ws, tau, &out), SBMS_OK);

            assert_int_equal(sbms_dyn_eval(&m, q, qd, twist, &ref), SBMS_OK);
            for (i = 0; i < m.n; ++i) {
                double expect = ref.bias.cstar[i];
                for (j = 0; j < m.n; ++j) {
                    expect += ref.mass.Hstar[i][j] * qdd_d[j];
                }
                fx_assert_close(tau[i], expect, 1e-13, 1e-13, "tau", i);
            }
            assert_int_equal(out.saturated, 0);
            assert_int_equal(out.faults & ~(unsigned)(SBMS_FAULT_LIMIT_Q | SBMS_FAULT_LIMIT_QD), 0);
        }
    }
}

/* Verifies: SBMS-CTL-001 */
static void test_ctrl_torque_gives_desired_accel_in_independent_plant(void **state)
{
    /* the plant's articulated-body algorithm, driven by the law's torque, returns qdd_d */
    sbms_model_t m;
    sbms_ctrl_gains_t g;
    sbms_dyn_ws_t ws;
    sbms_plant_params_t params;
    static sbms_plant_t plant;
    fx_rng_t rng;
    double q[SBMS_MAX_DOF], qd[SBMS_MAX_DOF], qdd_d[SBMS_MAX_DOF], tau[SBMS_MAX_DOF], twist[6];
    double zm_twist[6];
    int k, j, mi, variant;
    (void)state;
    fx_rng_seed(&rng, 12);
    for (mi = 0; mi < NMODELS; ++mi) {
        fx_load_model(law_models[mi], &m);
        assert_int_equal(sbms_plant_init(&plant, &m, NULL), SBMS_OK);
        params = plant.params;
        gains_open_loop(&g, m.n);
        for (k = 0; k < 20; ++k) {
            random_state(&rng, m.n, q, qd, twist);
            fx_uniform_vec(&rng, qdd_d, m.n, -2.0, 2.0);
            /* variant 0: any measured twist; variant 1: the paper's zero momentum (NULL) */
            for (variant = 0; variant < 2; ++variant) {
                const double *tw = variant == 0 ? twist : NULL;
                fx_junk(&ws, sizeof ws);

                assert_int_equal(sbms_ctrl_step(&m, &g, q, qd, tw, q, qd, qdd_d, &ws, tau, NULL), SBMS_OK);

                if (variant == 1) {
                    assert_int_equal(sbms_plant_zero_momentum_twist(&params, q, qd, zm_twist), SBMS_OK);
                    tw = zm_twist;
                }
                assert_int_equal(sbms_plant_aba(&params, q, qd, tw, tau, &plant.aba), SBMS_OK);
                for (j = 0; j < m.n; ++j) {
                    fx_assert_close(plant.aba.qdd[j], qdd_d[j], 1e-9, 1e-9, "plant qdd", j);
                }
            }
        }
    }
}

/* Verifies: SBMS-CTL-001 */
static void test_ctrl_feedback_adds_Hstar_times_pd_correction(void **state)
{
    /* tau(Kp, Kv) - tau(0, 0) = H*_q (Kv (qd_d - qd) + Kp (q_d - q)) */
    sbms_model_t m;
    sbms_ctrl_gains_t g0, g;
    sbms_dyn_ws_t ws;
    sbms_ctrl_out_t out;
    fx_rng_t rng;
    double q[SBMS_MAX_DOF], qd[SBMS_MAX_DOF], q_d[SBMS_MAX_DOF], qd_d[SBMS_MAX_DOF], qdd_d[SBMS_MAX_DOF];
    double tau0[SBMS_MAX_DOF], tau[SBMS_MAX_DOF], a[SBMS_MAX_DOF], twist[6];
    int i, j;
    (void)state;
    fx_rng_seed(&rng, 13);
    fx_load_model("table1", &m);
    gains_open_loop(&g0, m.n);
    g = g0;
    for (j = 0; j < m.n; ++j) {
        g.kp_1_s2[j] = 100.0 + 50.0 * j;
        g.kv_1_s[j] = 20.0 + 3.0 * j;
    }
    random_state(&rng, m.n, q, qd, twist);
    fx_uniform_vec(&rng, q_d, m.n, -1.0, 1.0);
    fx_uniform_vec(&rng, qd_d, m.n, -1.0, 1.0);
    fx_uniform_vec(&rng, qdd_d, m.n, -1.0, 1.0);

    assert_int_equal(sbms_ctrl_step(&m, &g0, q, qd, twist, q_d, qd_d, qdd_d, &ws, tau0, NULL), SBMS_OK);
    assert_int_equal(sbms_ctrl_step(&m, &g, q, qd, twist, q_d, qd_d, qdd_d, &ws, tau, &out), SBMS_OK);

    for (j = 0; j < m.n; ++j) {
        a[j] = g.kv_1_s[j] * (qd_d[j] - qd[j]) + g.kp_1_s2[j] * (q_d[j] - q[j]);
        fx_assert_close(out.qdd_cmd[j], qdd_d[j] + a[j], 1e-14, 1e-14, "qdd_cmd", j);
    }
    for (i = 0; i < m.n; ++i) {
        double d = 0.0;
        for (j = 0; j < m.n; ++j) {
            d += ws.mass.Hstar[i][j] * a[j];
        }
        fx_assert_close(tau[i] - tau0[i], d, 1e-12, 1e-12, "feedback torque", i);
    }
}

/* Verifies: SBMS-CTL-001, SBMS-DYN-002 */
static void test_ctrl_null_twist_equals_measured_zero_momentum_twist(void **state)
{
    /* the paper's assumption (NULL) and a measured twist that has zero momentum agree */
    sbms_model_t m;
    sbms_ctrl_gains_t g;
    sbms_dyn_ws_t ws;
    sbms_ctrl_out_t out;
    fx_rng_t rng;
    double q[SBMS_MAX_DOF], qd[SBMS_MAX_DOF], qdd_d[SBMS_MAX_DOF], tau_a[SBMS_MAX_DOF], tau_b[SBMS_MAX_DOF];
    double twist[6];
    int j;
    (void)state;
    fx_rng_seed(&rng, 14);
    fx_load_model("arm7", &m);
    gains_open_loop(&g, m.n);
    random_state(&rng, m.n, q, qd, NULL);
    fx_uniform_vec(&rng, qdd_d, m.n, -1.0, 1.0);

    assert_int_equal(sbms_ctrl_step(&m, &g, q, qd, NULL, q, qd, qdd_d, &ws, tau_a, &out), SBMS_OK);
    memcpy(twist, out.base_twist, sizeof twist);
    assert_int_equal(sbms_ctrl_step(&m, &g, q, qd, twist, q, qd, qdd_d, &ws, tau_b, NULL), SBMS_OK);

    for (j = 0; j < m.n; ++j) {
        fx_assert_close(tau_b[j], tau_a[j], 1e-12, 1e-12, "tau", j);
    }
}

/* Verifies: SBMS-CTL-002 */
static void test_ctrl_saturation_clamps_each_joint_and_flags_it(void **state)
{
    sbms_model_t m;
    sbms_ctrl_gains_t g;
    sbms_dyn_ws_t ws;
    sbms_ctrl_out_t out;
    double q[6] = {0}, qd[6] = {0}, qdd_d[6] = {0}, tau[6];
    int j;
    (void)state;
    fx_load_model("table1", &m);
    assert_int_equal(sbms_ctrl_gains_default(&g, &m, 20.0, 50.0), SBMS_OK);
    qdd_d[1] = 1e3;  /* far beyond what 20 N m can do */
    qdd_d[4] = -1e3;

    assert_int_equal(sbms_ctrl_step(&m, &g, q, qd, NULL, q, qd, qdd_d, &ws, tau, &out), SBMS_OK);

    assert_true((out.saturated & (1u << 1)) != 0u);
    assert_true((out.saturated & (1u << 4)) != 0u);
    for (j = 0; j < 6; ++j) {
        assert_true(isfinite(tau[j]));
        assert_true(fabs(tau[j]) <= g.tau_max_Nm[j]);
        if (out.saturated & (1u << j)) {
            fx_assert_close(fabs(tau[j]), g.tau_max_Nm[j], 0.0, 0.0, "|tau| at limit", j);
            assert_true(fabs(out.tau_unsat_Nm[j]) > g.tau_max_Nm[j]);
            assert_true(tau[j] * out.tau_unsat_Nm[j] > 0.0);  /* same sign */
        } else {
            fx_assert_close(tau[j], out.tau_unsat_Nm[j], 0.0, 0.0, "unsaturated tau", j);
        }
    }
}

/* Verifies: SBMS-CTL-002 */
static void test_ctrl_saturate_hand_cases_and_both_laws_share_it(void **state)
{
    /* the shared clamp on hand values: at the limit exactly is not saturated, one ulp
     * beyond it is (and gives the limit), on both sides; the task-space law's torque is
     * that clamp of its own unsaturated torque, bit for bit */
    const double lim[6] = {2.0, 2.0, 2.0, 2.0, 2.0, 3.0};
    const double in[6] = {-2.0, 2.0, 0x1.0000000000001p1, -0x1.0000000000001p1, 0.5, -1e300};
    const double want[6] = {-2.0, 2.0, 2.0, -2.0, 0.5, -3.0};
    double out[6];
    int j;
    (void)state;
    assert_int_equal(sbms_ctrl_saturate(out, in, lim, 6), (1u << 2) | (1u << 3) | (1u << 5));
    for (j = 0; j < 6; ++j) {
        assert_true(out[j] == want[j]);
    }
    {
        static sbms_rac_ws_t rws;
        sbms_model_t m;
        sbms_rac_gains_t g;
        sbms_rac_ref_t ref;
        sbms_rac_out_t ro;
        const double q[6] = {0.3, 0.2, 0.1, 0.6, 0.5, 0.4}, qd[6] = {0.3, -0.2, 0.1, 0.0, 0.2, -0.1};
        double tau[6], again[6];
        fx_load_model("table1", &m);
        assert_int_equal(sbms_rac_gains_default(&g, &m, 0u, 10.0, 1e-3, 0.05, 20.0), SBMS_OK);
        memset(&ref, 0, sizeof ref);
        ref.quat[0] = 1.0;
        ref.quat_base[0] = 1.0;
        ref.p[0] = 2.0;   /* far: several joints saturate */
        assert_int_equal(sbms_rac_step(&m, &g, q, qd, NULL, NULL, NULL, &ref, NULL, &rws, tau, &ro), SBMS_OK);
        assert_true(ro.saturated != 0u);
        assert_int_equal(sbms_ctrl_saturate(again, ro.tau_unsat_Nm, g.tau_max_Nm, 6), ro.saturated);
        assert_memory_equal(tau, again, sizeof tau);
    }
}

/* Verifies: SBMS-CTL-002, SBMS-CORE-005 */
static void test_ctrl_torque_finite_and_bounded_for_extreme_states(void **state)
{
    /* huge angles, rates and errors: the torque is finite and within limits, or zero with a flag */
    sbms_model_t m;
    sbms_ctrl_gains_t g;
    sbms_dyn_ws_t ws;
    sbms_ctrl_out_t out;
    fx_rng_t rng;
    double q[SBMS_MAX_DOF], qd[SBMS_MAX_DOF], q_d[SBMS_MAX_DOF], qd_d[SBMS_MAX_DOF], qdd_d[SBMS_MAX_DOF];
    double tau[SBMS_MAX_DOF], twist[6];
    const double scales[4] = {1.0, 1e3, 1e8, 1e150};
    int k, j, s;
    (void)state;
    fx_rng_seed(&rng, 15);
    fx_load_model("table1", &m);
    assert_int_equal(sbms_ctrl_gains_default(&g, &m, 20.0, 50.0), SBMS_OK);
    for (s = 0; s < 4; ++s) {
        for (k = 0; k < 25; ++k) {
            sbms_status_t st;
            fx_uniform_vec(&rng, q, m.n, -scales[s], scales[s]);
            fx_uniform_vec(&rng, qd, m.n, -scales[s], scales[s]);
            fx_uniform_vec(&rng, twist, 6, -scales[s], scales[s]);
            fx_uniform_vec(&rng, q_d, m.n, -scales[s], scales[s]);
            fx_uniform_vec(&rng, qd_d, m.n, -scales[s], scales[s]);
            fx_uniform_vec(&rng, qdd_d, m.n, -scales[s], scales[s]);
            fx_junk(tau, sizeof tau);

            st = sbms_ctrl_step(&m, &g, q, qd, twist, q_d, qd_d, qdd_d, &ws, tau, &out);

            for (j = 0; j < m.n; ++j) {
                assert_true(isfinite(tau[j]));
                assert_true(fabs(tau[j]) <= g.tau_max_Nm[j]);
                if (st != SBMS_OK) {
                    assert_true(tau[j] == 0.0);
                }
            }
            if (st != SBMS_OK) {
                assert_true((out.faults & (SBMS_FAULT_NONFINITE_TORQUE | SBMS_FAULT_DYNAMICS
                                           | SBMS_FAULT_NONFINITE_INPUT)) != 0u);
            }
        }
    }
}

/* Verifies: SBMS-CTL-004, SBMS-CORE-004 */
static void test_ctrl_null_arguments_give_zero_torque(void **state)
{
    sbms_model_t m;
    sbms_ctrl_gains_t g;
    sbms_dyn_ws_t ws;
    double q[6] = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6}, z[6] = {0}, tau[6];
    int j, which;
    (void)state;
    fx_load_model("table1", &m);
    assert_int_equal(sbms_ctrl_gains_default(&g, &m, 20.0, 50.0), SBMS_OK);

    for (which = 0; which < 7; ++which) {
        fx_junk(tau, sizeof tau);
        assert_int_equal(sbms_ctrl_step(&m, which == 0 ? NULL : &g, which == 1 ? NULL : q,
                                        which == 2 ? NULL : z, NULL, which == 3 ? NULL : z,
                                        which == 4 ? NULL : z, which == 5 ? NULL : z,
                                        which == 6 ? NULL : &ws, tau, NULL),
                         SBMS_E_ARG);
        for (j = 0; j < 6; ++j) {
            fx_assert_close(tau[j], 0.0, 0.0, 0.0, "tau after NULL", j);
        }
    }
    /* no model or no output: nothing can be written, but nothing crashes */
    assert_int_equal(sbms_ctrl_step(NULL, &g, q, z, NULL, z, z, z, &ws, tau, NULL), SBMS_E_ARG);
    assert_int_equal(sbms_ctrl_step(&m, &g, q, z, NULL, z, z, z, &ws, NULL, NULL), SBMS_E_ARG);
}

/* Verifies: SBMS-CTL-004, SBMS-CORE-005 */
static void test_ctrl_nonfinite_inputs_give_zero_torque_and_flag(void **state)
{
    /* NaN or inf in any input vector: tau = 0, NONFINITE_INPUT, SBMS_E_NONFINITE */
    sbms_model_t m;
    sbms_ctrl_gains_t g;
    sbms_dyn_ws_t ws;
    sbms_ctrl_out_t out;
    double v[6][6], twist[6] = {0}, tau[6];
    const double bad[2] = {NAN, INFINITY};
    int which, b, j, k;
    (void)state;
    fx_load_model("table1", &m);
    assert_int_equal(sbms_ctrl_gains_default(&g, &m, 20.0, 50.0), SBMS_OK);

    for (which = 0; which < 6; ++which) {   /* q, qd, twist, q_d, qd_d, qdd_d */
        for (b = 0; b < 2; ++b) {
            for (k = 0; k < 6; ++k) {
                for (j = 0; j < 6; ++j) {
                    v[k][j] = 0.1 * (j + 1);
                }
                twist[k] = 0.01;
            }
            if (which == 2) {
                twist[3] = bad[b];
            } else {
                v[which][2] = bad[b];
            }
            fx_junk(tau, sizeof tau);
            fx_junk(&out, sizeof out);

            assert_int_equal(sbms_ctrl_step(&m, &g, v[0], v[1], twist, v[3], v[4], v[5], &ws, tau, &out),
                             SBMS_E_NONFINITE);

            assert_true((out.faults & SBMS_FAULT_NONFINITE_INPUT) != 0u);
            assert_int_equal(out.saturated, 0);
            for (j = 0; j < 6; ++j) {
                fx_assert_close(tau[j], 0.0, 0.0, 0.0, "tau after non-finite input", j);
            }
        }
    }
}

/* Verifies: SBMS-CTL-005 */
static void test_ctrl_limit_flags_report_but_still_control(void **state)
{
    sbms_model_t m;
    sbms_ctrl_gains_t g;
    sbms_dyn_ws_t ws;
    sbms_ctrl_out_t out;
    double q[6] = {0}, qd[6] = {0}, z[6] = {0}, tau[6];
    (void)state;
    fx_load_model("table1", &m);
    assert_int_equal(sbms_ctrl_gains_default(&g, &m, 20.0, 50.0), SBMS_OK);
    q[2] = m.joint_q_max_rad[2] + 0.1;
    qd[5] = -(m.joint_qd_max_rad_s[5] + 0.1);

    assert_int_equal(sbms_ctrl_step(&m, &g, q, qd, NULL, z, z, z, &ws, tau, &out), SBMS_OK);

    assert_true((out.faults & SBMS_FAULT_LIMIT_Q) != 0u);
    assert_true((out.faults & SBMS_FAULT_LIMIT_QD) != 0u);
    assert_true(fabs(tau[2]) > 0.0);  /* it pulls joint 3 back */
}

/* Verifies: SBMS-CTL-003 */
static void test_ctrl_gains_default_is_critically_damped(void **state)
{
    sbms_model_t m;
    sbms_ctrl_gains_t g;
    int j;
    (void)state;
    fx_load_model("table1", &m);
    fx_junk(&g, sizeof g);

    assert_int_equal(sbms_ctrl_gains_default(&g, &m, 20.0, 50.0), SBMS_OK);

    assert_int_equal(g.n, 6);
    for (j = 0; j < 6; ++j) {
        fx_assert_close(g.kp_1_s2[j], 400.0, 0.0, 0.0, "kp", j);
        fx_assert_close(g.kv_1_s[j], 40.0, 0.0, 0.0, "kv", j);
        fx_assert_close(g.tau_max_Nm[j], m.joint_tau_max_Nm[j], 0.0, 0.0, "tau_max", j);
    }
    assert_int_equal(sbms_ctrl_gains_check(&g, &m), SBMS_OK);
    g.kv_1_s[3] = -1.0;
    assert_int_equal(sbms_ctrl_gains_check(&g, &m), SBMS_E_ARG);
    assert_int_equal(sbms_ctrl_gains_default(&g, &m, 0.0, 50.0), SBMS_E_ARG);
    assert_int_equal(sbms_ctrl_gains_default(&g, &m, 20.0, -1.0), SBMS_E_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_ctrl_zero_gains_torque_is_Hstar_qdd_plus_cstar),
        cmocka_unit_test(test_ctrl_torque_gives_desired_accel_in_independent_plant),
        cmocka_unit_test(test_ctrl_feedback_adds_Hstar_times_pd_correction),
        cmocka_unit_test(test_ctrl_null_twist_equals_measured_zero_momentum_twist),
        cmocka_unit_test(test_ctrl_saturation_clamps_each_joint_and_flags_it),
        cmocka_unit_test(test_ctrl_saturate_hand_cases_and_both_laws_share_it),
        cmocka_unit_test(test_ctrl_torque_finite_and_bounded_for_extreme_states),
        cmocka_unit_test(test_ctrl_null_arguments_give_zero_torque),
        cmocka_unit_test(test_ctrl_nonfinite_inputs_give_zero_torque_and_flag),
        cmocka_unit_test(test_ctrl_limit_flags_report_but_still_control),
        cmocka_unit_test(test_ctrl_gains_default_is_critically_damped),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
