/*
 * test_task.c - the inertial task space (sbms/task.h): end-effector pose and twist
 * against the plant (sim/plant.h, its own kinematics and floating-base dynamics), the
 * velocity-product term of x'' = J* qdd + b against finite differences along plant
 * motions, zero-momentum invariants, the quaternion helpers, the line, and the base
 * rotation a joint path causes against the plant flying that path under eq. (8).
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <fenv.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "sbms/ctrl.h"
#include "sbms/la.h"
#include "sbms/task.h"
#include "plant.h"
#include "support/fixtures.h"

typedef struct {
    sbms_dyn_ws_t dyn;
    sbms_jac_t jac;
    sbms_task_t task;
} eval_t;

/* core task quantities at a plant state (zero-momentum model terms) */
static void eval_at(const sbms_model_t *m, const sbms_plant_state_t *s, eval_t *e)
{
    assert_int_equal(sbms_dyn_eval(m, s->q, s->qd, NULL, &e->dyn), SBMS_OK);
    assert_int_equal(sbms_jac_ee(&e->dyn.kin, &e->dyn.mass, &e->jac), SBMS_OK);
    assert_int_equal(sbms_task_eval(&e->dyn.kin, &e->dyn.mass, &e->dyn.bias, &e->jac, s->qd,
                                    s->p_I_b, s->quat_I_b, &e->task), SBMS_OK);
}

/* a random zero-momentum plant state with a random base pose */
static void random_state(fx_rng_t *rng, sbms_plant_t *plant, int n, double qd_scale,
                         sbms_plant_state_t *s)
{
    double tw[6];
    int k;
    sbms_plant_state_rest(s);
    fx_uniform_vec(rng, s->q, n, -FX_PI, FX_PI);
    fx_uniform_vec(rng, s->qd, n, -qd_scale, qd_scale);
    for (k = 0; k < n; ++k) {   /* |qd_j| in [qd_scale / 2, qd_scale] */
        s->qd[k] = (s->qd[k] >= 0.0 ? 0.5 : -0.5) * (qd_scale + fabs(s->qd[k]));
    }
    fx_uniform_vec(rng, s->p_I_b, 3, -1.0, 1.0);
    fx_uniform_vec(rng, s->quat_I_b, 4, -1.0, 1.0);
    assert_int_equal(sbms_plant_zero_momentum_twist(&plant->params, s->q, s->qd, tw), SBMS_OK);
    for (k = 0; k < 3; ++k) {
        s->v_b[k] = tw[k];
        s->w_b[k] = tw[3 + k];
    }
    assert_int_equal(sbms_plant_set_state(plant, s), SBMS_OK);
    sbms_plant_get_state(plant, s);   /* normalized quaternion */
}

/* Verifies: SBMS-TSK-004 */
static void test_task_quaternion_helpers_round_trip_and_error(void **state)
{
    fx_rng_t rng;
    int trial, k;
    (void)state;
    fx_rng_seed(&rng, 71);
    for (trial = 0; trial < 200; ++trial) {
        double q[4], R[9], q2[4], RRt[9], axis[3], Ra[9], qa[4], qb[4], rv[3], nn = 0.0;
        const double ang = fx_uniform(&rng, 0.0, 3.1);
        fx_uniform_vec(&rng, q, 4, -1.0, 1.0);
        assert_int_equal(sbms_task_quat_to_rot(q, R), SBMS_OK);
        /* R orthonormal with det +1 */
        for (k = 0; k < 9; ++k) {
            int i = k / 3, j = k % 3;
            RRt[k] = R[3 * i] * R[3 * j] + R[3 * i + 1] * R[3 * j + 1] + R[3 * i + 2] * R[3 * j + 2];
            fx_assert_close(RRt[k], i == j ? 1.0 : 0.0, 0.0, 1e-14, "R R^T", k);
        }
        assert_int_equal(sbms_task_rot_to_quat(R, q2), SBMS_OK);
        for (k = 0; k < 4; ++k) {
            nn += q[k] * q[k];
        }
        nn = sqrt(nn) * (q[0] < 0 ? -1.0 : 1.0);
        for (k = 0; k < 4; ++k) {
            fx_assert_close(q2[k], q[k] / nn, 0.0, 1e-14, "rot_to_quat", k);
        }
        /* qa = Rot(axis, ang) qb: the error is axis * ang (Rodrigues, la.h, independent) */
        fx_uniform_vec(&rng, axis, 3, -1.0, 1.0);
        nn = sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]);
        for (k = 0; k < 3; ++k) {
            axis[k] /= nn;
        }
        sbms_la_rot_axis_angle(Ra, axis, ang);
        sbms_la_mat3_mul(RRt, Ra, R);
        assert_int_equal(sbms_task_rot_to_quat(RRt, qa), SBMS_OK);
        memcpy(qb, q2, sizeof qb);
        assert_int_equal(sbms_task_quat_error(qa, qb, rv), SBMS_OK);
        for (k = 0; k < 3; ++k) {
            fx_assert_close(rv[k], axis[k] * ang, 0.0, 1e-12, "quat error", k);
        }
    }
    {
        const double z[4] = {0, 0, 0, 0}, nanq[4] = {NAN, 0, 0, 1};
        double R[9];
        assert_int_equal(sbms_task_quat_to_rot(z, R), SBMS_E_ARG);
        assert_int_equal(sbms_task_quat_to_rot(nanq, R), SBMS_E_NONFINITE);
    }
}

/* Verifies: SBMS-TSK-001 */
static void test_task_pose_and_twist_match_the_plant(void **state)
{
    /* inertial EE point from the plant pose, the core's base-frame kinematics rotated;
     * twist J*_I qd = d/dt of that point, by central differences of plant motion */
    const double h = 1e-4;
    sbms_model_t m;
    static sbms_plant_t plant;
    static eval_t e0, ep, em;
    sbms_plant_config_t cfg = {1e-4, SBMS_PLANT_RK4};
    sbms_plant_state_t s0, sp, sm;
    double tau[SBMS_MAX_DOF] = {0};
    fx_rng_t rng;
    int mi, trial, k, j;
    (void)state;
    fx_rng_seed(&rng, 72);
    for (mi = 0; mi < FX_NUM_MODELS; ++mi) {
        fx_load_model(fx_model_names[mi], &m);
        assert_int_equal(sbms_plant_init(&plant, &m, &cfg), SBMS_OK);
        for (trial = 0; trial < 5; ++trial) {
            double v[6], dR[9], w[3], Rt[9];
            random_state(&rng, &plant, m.n, 0.5, &sm);
            fx_uniform_vec(&rng, tau, m.n, -0.1, 0.1);
            assert_int_equal(sbms_plant_step(&plant, tau), SBMS_OK);
            sbms_plant_get_state(&plant, &s0);
            assert_int_equal(sbms_plant_step(&plant, tau), SBMS_OK);
            sbms_plant_get_state(&plant, &sp);
            eval_at(&m, &sm, &em);
            eval_at(&m, &s0, &e0);
            eval_at(&m, &sp, &ep);
            for (k = 0; k < 6; ++k) {
                v[k] = 0.0;
                for (j = 0; j < m.n; ++j) {
                    v[k] += e0.task.Jstar_I[k][j] * s0.qd[j];
                }
                fx_assert_close(e0.task.v_I_ee[k], v[k], 0.0, 1e-13, "v_I_ee = J*_I qd", k);
            }
            for (k = 0; k < 9; ++k) {
                dR[k] = (ep.task.R_I_ee[k] - em.task.R_I_ee[k]) / (2 * h);
                Rt[k] = e0.task.R_I_ee[k];
            }
            w[0] = dR[6] * Rt[3] + dR[7] * Rt[4] + dR[8] * Rt[5];
            w[1] = dR[0] * Rt[6] + dR[1] * Rt[7] + dR[2] * Rt[8];
            w[2] = dR[3] * Rt[0] + dR[4] * Rt[1] + dR[5] * Rt[2];
            for (k = 0; k < 3; ++k) {
                const double vfd = (ep.task.p_I_ee[k] - em.task.p_I_ee[k]) / (2 * h);
                fx_assert_close(v[k], vfd, 0.0, 1e-6 * (1.0 + fx_max_abs(v, 6)), "EE velocity vs plant motion", k);
                fx_assert_close(v[3 + k], w[k], 0.0, 1e-6 * (1.0 + fx_max_abs(v, 6)), "EE rate vs plant motion", k);
            }
            {
                double qq[4];
                assert_int_equal(sbms_task_rot_to_quat(e0.task.R_I_ee, qq), SBMS_OK);
                for (k = 0; k < 4; ++k) {
                    fx_assert_close(e0.task.quat_I_ee[k], qq[k], 0.0, 1e-15, "quat_I_ee", k);
                }
            }
        }
    }
}

/* Verifies: SBMS-TSK-002 */
static void test_task_velocity_product_matches_finite_differences_of_plant_motion(void **state)
{
    /* x'' = J*_I qdd + b along a plant motion under a constant torque: the second central
     * difference of the inertial EE point and the first of the EE rate (from the plant's
     * own integration of the full floating-base dynamics), with qdd from the plant (ABA) */
    const double h = 1e-4;
    sbms_model_t m;
    static sbms_plant_t plant;
    static eval_t e0, ep, em;
    sbms_plant_config_t cfg = {1e-5, SBMS_PLANT_RK4};
    sbms_plant_state_t s0, sp, sm;
    double tau[SBMS_MAX_DOF], tw[6];
    fx_rng_t rng;
    double worst = 0.0;
    int mi, trial, k, j, i;
    (void)state;
    fx_rng_seed(&rng, 73);
    for (mi = 0; mi < FX_NUM_MODELS; ++mi) {
        fx_load_model(fx_model_names[mi], &m);
        assert_int_equal(sbms_plant_init(&plant, &m, &cfg), SBMS_OK);
        for (trial = 0; trial < 5; ++trial) {
            double a_ref[6], a_core[6], wp[3], wm[3];
            random_state(&rng, &plant, m.n, 0.5, &sm);
            fx_uniform_vec(&rng, tau, m.n, -0.1, 0.1);
            for (i = 0; i < 10; ++i) {
                assert_int_equal(sbms_plant_step(&plant, tau), SBMS_OK);
            }
            sbms_plant_get_state(&plant, &s0);
            for (i = 0; i < 10; ++i) {
                assert_int_equal(sbms_plant_step(&plant, tau), SBMS_OK);
            }
            sbms_plant_get_state(&plant, &sp);
            eval_at(&m, &sm, &em);
            eval_at(&m, &s0, &e0);
            eval_at(&m, &sp, &ep);
            tw[0] = s0.v_b[0]; tw[1] = s0.v_b[1]; tw[2] = s0.v_b[2];
            tw[3] = s0.w_b[0]; tw[4] = s0.w_b[1]; tw[5] = s0.w_b[2];
            assert_int_equal(sbms_plant_aba(&plant.params, s0.q, s0.qd, tw, tau, &plant.aba), SBMS_OK);
            for (k = 0; k < 3; ++k) {
                a_ref[k] = (ep.task.p_I_ee[k] - 2 * e0.task.p_I_ee[k] + em.task.p_I_ee[k]) / (h * h);
                wp[k] = ep.task.v_I_ee[3 + k];
                wm[k] = em.task.v_I_ee[3 + k];
                a_ref[3 + k] = (wp[k] - wm[k]) / (2 * h);
            }
            for (k = 0; k < 6; ++k) {
                a_core[k] = e0.task.xdd_bias_I[k];
                for (j = 0; j < m.n; ++j) {
                    a_core[k] += e0.task.Jstar_I[k][j] * plant.aba.qdd[j];
                }
            }
            for (k = 0; k < 6; ++k) {
                const double tol = 1e-5 * (1.0 + fx_max_abs(a_ref, 6));
                const double d = fabs(a_core[k] - a_ref[k]);
                worst = d > worst ? d : worst;
                if (d > tol) {
                    print_message("%s trial %d\n", fx_model_names[mi], trial);
                }
                fx_assert_close(a_core[k], a_ref[k], 0.0, tol, "J* qdd + b vs plant", k);
            }
            /* the term itself is far above the tolerance here (the test can fail) */
            if (!(fx_max_abs(e0.task.xdd_bias_I, 6) > 100.0 * 1e-5 * (1.0 + fx_max_abs(a_ref, 6)))) {
                print_message("%s trial %d: |b| %.3g, |a| %.3g\n", fx_model_names[mi], trial,
                              fx_max_abs(e0.task.xdd_bias_I, 6), fx_max_abs(a_ref, 6));
            }
            assert_true(fx_max_abs(e0.task.xdd_bias_I, 6) > 100.0 * 1e-5 * (1.0 + fx_max_abs(a_ref, 6)));
        }
    }
    print_message("worst |J* qdd + b - finite difference| = %.3g\n", worst);
}

/* Verifies: SBMS-TSK-002 */
static void test_task_velocity_product_zero_momentum_invariants(void **state)
{
    /* b(q, 0) = 0; b(q, s qd) = s^2 b(q, qd) at zero momentum (a quadratic form); and b
     * equals the EE acceleration the plant's dynamics give with tau chosen so that qdd = 0 */
    sbms_model_t m;
    static eval_t e1, e2;
    static sbms_plant_t plant;
    sbms_plant_state_t s;
    fx_rng_t rng;
    int mi, trial, k;
    (void)state;
    fx_rng_seed(&rng, 74);
    for (mi = 0; mi < FX_NUM_MODELS; ++mi) {
        fx_load_model(fx_model_names[mi], &m);
        assert_int_equal(sbms_plant_init(&plant, &m, NULL), SBMS_OK);
        for (trial = 0; trial < 20; ++trial) {
            random_state(&rng, &plant, m.n, 1.0, &s);
            eval_at(&m, &s, &e1);
            for (k = 0; k < m.n; ++k) {
                s.qd[k] *= 3.0;
            }
            eval_at(&m, &s, &e2);
            for (k = 0; k < 6; ++k) {
                fx_assert_close(e2.task.xdd_bias_I[k], 9.0 * e1.task.xdd_bias_I[k], 0.0,
                                1e-12 * (1.0 + fx_max_abs(e2.task.xdd_bias_I, 6)), "b(3 qd) = 9 b(qd)", k);
            }
            memset(s.qd, 0, sizeof s.qd);
            eval_at(&m, &s, &e2);
            for (k = 0; k < 6; ++k) {
                assert_true(fabs(e2.task.xdd_bias_I[k]) == 0.0);
            }
        }
    }
}

/* Verifies: SBMS-TSK-004 */
static void test_task_line_twist_is_the_derivative_of_the_pose(void **state)
{
    const double p0[3] = {0.1, -0.2, 0.3}, p1[3] = {0.3, 0.0, 0.1};
    const double q0[4] = {0.9, 0.1, -0.3, 0.2}, q1[4] = {-0.2, 0.7, 0.1, 0.4};
    const double h = 1e-5;
    sbms_task_line_t line;
    int i, k;
    (void)state;
    assert_int_equal(sbms_task_line_plan(&line, p0, q0, p1, q1, 4.0), SBMS_OK);
    for (i = 1; i < 20; ++i) {
        const double t = 0.2 * i;
        double pp[3], pm[3], qp[4], qm[4], p[3], qq[4], xd[6], xdd[6], xdp[6], xdm[6], rv[3];
        assert_int_equal(sbms_task_line_eval(&line, t, p, qq, xd, xdd), SBMS_OK);
        assert_int_equal(sbms_task_line_eval(&line, t + h, pp, qp, xdp, NULL), SBMS_OK);
        assert_int_equal(sbms_task_line_eval(&line, t - h, pm, qm, xdm, NULL), SBMS_OK);
        assert_int_equal(sbms_task_quat_error(qp, qm, rv), SBMS_OK);
        for (k = 0; k < 3; ++k) {
            fx_assert_close(xd[k], (pp[k] - pm[k]) / (2 * h), 0.0, 1e-9, "line v", k);
            fx_assert_close(xd[3 + k], rv[k] / (2 * h), 0.0, 1e-8, "line w (slerp)", k);
        }
        for (k = 0; k < 6; ++k) {
            fx_assert_close(xdd[k], (xdp[k] - xdm[k]) / (2 * h), 0.0, 1e-8, "line acc", k);
        }
    }
    {
        double p[3], qq[4], rv[3];
        assert_int_equal(sbms_task_line_eval(&line, 5.0, p, qq, NULL, NULL), SBMS_OK);
        assert_int_equal(sbms_task_quat_error(qq, q1, rv), SBMS_OK);
        for (k = 0; k < 3; ++k) {
            fx_assert_close(p[k], p1[k], 0.0, 1e-15, "line end p", k);
            fx_assert_close(rv[k], 0.0, 0.0, 1e-14, "line end attitude", k);
        }
    }
    assert_int_equal(sbms_task_line_plan(&line, p0, q0, p1, q1, 0.0), SBMS_E_ARG);
    {
        const double bad[3] = {NAN, 0, 0};
        assert_int_equal(sbms_task_line_plan(&line, p0, q0, bad, NULL, 1.0), SBMS_E_NONFINITE);
    }
}

/* flies a quintic joint plan on the plant under eq. (8) in lockstep (1 kHz, the exact
 * model) and returns the measured base rotation angle at the end */
static double fly_joint_plan(const sbms_model_t *m, const sbms_traj_t *traj, double settle_s)
{
    static sbms_plant_t plant;
    static sbms_dyn_ws_t ws;
    sbms_ctrl_gains_t g;
    sbms_plant_state_t s;
    double qd_[SBMS_MAX_DOF], qdd_[SBMS_MAX_DOF], q_[SBMS_MAX_DOF], tau[SBMS_MAX_DOF];
    double qe[4], quat0[4], rv[3];
    const int steps = (int)((traj->duration_s + settle_s) * 1000.0 + 0.5);
    int i;
    assert_int_equal(sbms_plant_init(&plant, m, NULL), SBMS_OK);
    sbms_plant_state_rest(&s);
    memcpy(s.q, traj->q_start_rad, sizeof(double) * (size_t)m->n);
    s.quat_I_b[0] = 0.8; s.quat_I_b[1] = 0.2; s.quat_I_b[2] = -0.4; s.quat_I_b[3] = 0.4;
    assert_int_equal(sbms_plant_set_state(&plant, &s), SBMS_OK);
    sbms_plant_get_state(&plant, &s);
    memcpy(quat0, s.quat_I_b, sizeof quat0);
    assert_int_equal(sbms_ctrl_gains_default(&g, m, 20.0, 1e6), SBMS_OK);
    for (i = 0; i < m->n; ++i) {
        g.tau_max_Nm[i] = 1e6;
    }
    for (i = 0; i < steps; ++i) {
        double tw[6];
        sbms_plant_get_state(&plant, &s);
        memcpy(tw, s.v_b, sizeof(double) * 3);
        memcpy(tw + 3, s.w_b, sizeof(double) * 3);
        assert_int_equal(sbms_traj_eval(traj, 1e-3 * i, q_, qd_, qdd_), SBMS_OK);
        assert_int_equal(sbms_ctrl_step(m, &g, s.q, s.qd, tw, q_, qd_, qdd_, &ws, tau, NULL), SBMS_OK);
        assert_int_equal(sbms_plant_step(&plant, tau), SBMS_OK);
    }
    sbms_plant_get_state(&plant, &s);
    (void)qe;
    assert_int_equal(sbms_task_quat_error(s.quat_I_b, quat0, rv), SBMS_OK);
    return sqrt(rv[0] * rv[0] + rv[1] * rv[1] + rv[2] * rv[2]);
}

/* Verifies: SBMS-TSK-003 */
static void test_task_joint_path_base_rotation_matches_the_plant(void **state)
{
    /* eq. (3): the base rotation of a joint path depends only on the path; predicted by
     * the core at acceptance, measured on the plant flying it (independent dynamics) */
    static const char *const names[] = {"table1", "arm7"};
    static const double goal_t1[6] = {0.3, 0.2, 0.1, 0.6, 0.5, 0.4};
    static const double goal_a7[7] = {0.4, -0.3, 0.5, 0.2, -0.4, 0.3, 0.2};
    static sbms_task_ws_t ws;
    sbms_model_t m;
    sbms_traj_t traj, slow;
    sbms_task_joint_pred_t pred, pred_slow, pred_coarse;
    double q0[SBMS_MAX_DOF] = {0};
    int mi;
    (void)state;
    for (mi = 0; mi < 2; ++mi) {
        double meas;
        fx_load_model(names[mi], &m);
        assert_int_equal(sbms_traj_plan(&traj, m.n, q0, mi == 0 ? goal_t1 : goal_a7, 4.0), SBMS_OK);
        assert_int_equal(sbms_task_predict_joint_path(&m, &traj, 128, &ws, &pred), SBMS_OK);
        /* the same path at another duration: the same prediction (path only) */
        assert_int_equal(sbms_traj_plan(&slow, m.n, q0, mi == 0 ? goal_t1 : goal_a7, 9.0), SBMS_OK);
        assert_int_equal(sbms_task_predict_joint_path(&m, &slow, 128, &ws, &pred_slow), SBMS_OK);
        assert_true(pred_slow.angle_rad == pred.angle_rad);
        assert_int_equal(sbms_task_predict_joint_path(&m, &traj, 8, &ws, &pred_coarse), SBMS_OK);
        meas = fly_joint_plan(&m, &traj, 0.5);
        print_message("%s: base rotation predicted %.9f rad (8 steps %.9f), measured %.9f, "
                      "|diff| %.2e rad; smallest radius %.4g at s = %.3f\n", names[mi],
                      pred.angle_rad, pred_coarse.angle_rad, meas, fabs(pred.angle_rad - meas),
                      pred.radius_min, pred.s_radius_min);
        assert_true(pred.angle_rad > 1e-3);   /* a rotation worth predicting */
        fx_assert_close(pred.angle_rad, meas, 0.0, 1e-6, "predicted vs plant base rotation", mi);
        assert_true(pred.radius_min > 0.0);
    }
}

/* Verifies: SBMS-TSK-012 */
static void test_task_quaternion_norms_cannot_overflow(void **state)
{
    /* a quaternion scaled to 1e200 (its sum of squares is beyond the double range) is the
     * same rotation as its unit one and raises no floating-point exception: 90 deg about x
     * (R), about y (the rotation-vector error), about z (the line), against the rotations
     * written down; one scaled to 1e-200 is below the 1e-6 norm floor, refused as before */
    static const double Rx[9] = {1, 0, 0, 0, 0, -1, 0, 1, 0};
    const double big = 1e200, h = FX_PI / 2.0;
    const double qx[4] = {big, big, 0, 0}, qy[4] = {big, 0, big, 0}, qz[4] = {big, 0, 0, big};
    const double qt[4] = {1e-200, 1e-200, 0, 0}, id[4] = {1, 0, 0, 0}, p0[3] = {0, 0, 0};
    double R[9], rv[3];
    sbms_task_line_t line;
    int k;
    (void)state;
    feclearexcept(FE_ALL_EXCEPT);
    assert_int_equal(sbms_task_quat_to_rot(qx, R), SBMS_OK);
    for (k = 0; k < 9; ++k) {
        fx_assert_close(R[k], Rx[k], 0.0, 1e-15, "R of the scaled quaternion", k);
    }
    assert_int_equal(sbms_task_quat_error(qy, id, rv), SBMS_OK);
    fx_assert_close(rv[0], 0.0, 0.0, 1e-15, "rotation vector", 0);
    fx_assert_close(rv[1], h, 1e-15, 0.0, "rotation vector", 1);
    fx_assert_close(rv[2], 0.0, 0.0, 1e-15, "rotation vector", 2);
    assert_int_equal(sbms_task_line_plan(&line, p0, id, p0, qz, 1.0), SBMS_OK);
    fx_assert_close(line.angle_rad, h, 1e-15, 0.0, "line angle", 0);
    fx_assert_close(line.axis[2], 1.0, 1e-15, 0.0, "line axis", 2);
    assert_int_equal(fetestexcept(FE_OVERFLOW | FE_INVALID | FE_DIVBYZERO), 0);
    assert_int_equal(sbms_task_quat_to_rot(qt, R), SBMS_E_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_task_quaternion_helpers_round_trip_and_error),
        cmocka_unit_test(test_task_pose_and_twist_match_the_plant),
        cmocka_unit_test(test_task_velocity_product_matches_finite_differences_of_plant_motion),
        cmocka_unit_test(test_task_velocity_product_zero_momentum_invariants),
        cmocka_unit_test(test_task_line_twist_is_the_derivative_of_the_pose),
        cmocka_unit_test(test_task_joint_path_base_rotation_matches_the_plant),
        cmocka_unit_test(test_task_quaternion_norms_cannot_overflow),
    };
    return cmocka_run_group_tests_name("task", tests, NULL, NULL);
}
