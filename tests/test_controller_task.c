/*
 * test_controller_task.c - the controller's base-attitude supervision of joint goals:
 * the base rotation a goal's path causes (eq. 3) is predicted at acceptance and a goal
 * beyond the configured limit is rejected with BASE_ROTATION (a flag, a counter, the
 * verdict); a path through a small dynamic-manipulability radius is rejected as SINGULAR;
 * an accepted goal, flown on the plant (sim/plant.h) in lockstep, turns the base by what
 * was predicted, and the telemetry output carries both.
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

#include "controller.h"
#include "plant.h"
#include "support/fixtures.h"

#define PERIOD_US 1000

static const double paper_goal[6] = {0.3, 0.2, 0.1, 0.6, 0.5, 0.4};
static const double small_goal[6] = {0.05, 0.04, 0.03, 0.02, 0.01, 0.0};

typedef struct {
    sbms_model_t model;
    sbms_ctrl_gains_t gains;
    sbms_controller_config_t config;
    sbms_controller_t ctl;
    sbms_plant_t plant;
    sbms_controller_output_t out;
    int64_t seq;
    int64_t goal_seq;
} rig_t;

/* a rig of model `name` with its lengths x s and masses x mu (1, 1: as loaded), the base
 * placed at s times the usual point */
static rig_t *rig_new_scaled(const char *name, const double *q0, double base_rot_max_rad, double radius_min,
                             double len_s, double mass_mu)
{
    static rig_t r;
    sbms_plant_state_t s;
    int j;
    fx_junk(&r, sizeof r);
    fx_load_model(name, &r.model);
    if (len_s != 1.0 || mass_mu != 1.0) {
        fx_scale_model(&r.model, len_s, mass_mu);
    }
    assert_int_equal(sbms_ctrl_gains_default(&r.gains, &r.model, 20.0, 50.0), SBMS_OK);
    assert_int_equal(sbms_controller_config_default(&r.config, PERIOD_US), SBMS_OK);
    assert_true(r.config.goal_base_rot_max_rad == 0.0 && r.config.goal_radius_min == 0.0);
    r.config.lockstep = 1;
    r.config.plan_steps_per_cycle = 0;   /* these tests give the verdict in the cycle of the goal (test_controller_plan.c: over cycles) */
    r.config.goal_base_rot_max_rad = base_rot_max_rad;
    r.config.goal_radius_min = radius_min;
    assert_int_equal(sbms_controller_init(&r.ctl, &r.model, &r.gains, &r.config), SBMS_OK);
    assert_int_equal(sbms_plant_init(&r.plant, &r.model, NULL), SBMS_OK);
    sbms_plant_state_rest(&s);
    s.quat_I_b[0] = 0.9; s.quat_I_b[1] = 0.3; s.quat_I_b[2] = -0.2; s.quat_I_b[3] = 0.1;
    s.p_I_b[0] = 0.5 * len_s; s.p_I_b[1] = -1.0 * len_s; s.p_I_b[2] = 2.0 * len_s;
    for (j = 0; q0 != NULL && j < r.model.n; ++j) {
        s.q[j] = q0[j];
    }
    assert_int_equal(sbms_plant_set_state(&r.plant, &s), SBMS_OK);
    r.seq = 0;
    r.goal_seq = 0;
    return &r;
}

static rig_t *rig_new_model(const char *name, const double *q0, double base_rot_max_rad, double radius_min)
{
    return rig_new_scaled(name, q0, base_rot_max_rad, radius_min, 1.0, 1.0);
}

static rig_t *rig_new(double base_rot_max_rad, double radius_min)
{
    return rig_new_model("table1", NULL, base_rot_max_rad, radius_min);
}

/* one lockstep cycle: the plant's state to the controller, its torque to the plant */
static void rig_cycle(rig_t *r)
{
    sbms_controller_meas_t m;
    sbms_plant_state_t s;
    int j;
    sbms_plant_get_state(&r->plant, &s);
    memset(&m, 0, sizeof m);
    m.seq = r->seq++;
    m.utime = (int64_t)llround(sbms_plant_time_s(&r->plant) * 1e6);
    m.rx_utime = m.utime;
    m.n = r->model.n;
    for (j = 0; j < m.n; ++j) {
        m.q_rad[j] = s.q[j];
        m.qd_rad_s[j] = s.qd[j];
    }
    for (j = 0; j < 3; ++j) {
        m.base_twist[j] = s.v_b[j];
        m.base_twist[3 + j] = s.w_b[j];
        m.p_I_b[j] = s.p_I_b[j];
    }
    memcpy(m.quat_I_b, s.quat_I_b, sizeof m.quat_I_b);
    m.have_base_pose = 1;
    sbms_controller_update(&r->ctl, &m, m.utime, &r->out);
    assert_int_equal(sbms_plant_step(&r->plant, r->out.tau_Nm), SBMS_OK);
}

static void rig_goal(rig_t *r, const double q[6], double duration_s)
{
    sbms_controller_goal_t g;
    memset(&g, 0, sizeof g);
    g.seq = ++r->goal_seq;
    g.n = 6;
    memcpy(g.q_goal_rad, q, sizeof(double) * 6);
    g.duration_s = duration_s;
    assert_int_equal(sbms_controller_set_goal(&r->ctl, &g), SBMS_OK);
}

/* Verifies: SBMS-TSK-006 */
static void test_controller_task_goal_beyond_base_rotation_limit_is_rejected(void **state)
{
    /* the paper's goal turns table1's base by 0.4247 rad (24.3 deg): beyond 5 deg */
    rig_t *r = rig_new(5.0 * FX_PI / 180.0, 0.0);
    int i;
    (void)state;
    rig_cycle(r);
    rig_goal(r, paper_goal, 10.0);
    rig_cycle(r);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_BASE_ROTATION);
    fx_assert_close(r->ctl.verdict.base_rot_pred_rad, 0.424709966, 0.0, 1e-7, "predicted", 0);
    assert_int_equal(r->ctl.counters.goals_base_rotation, 1);
    assert_int_equal(r->ctl.counters.goals_rejected, 1);
    assert_int_equal(r->ctl.counters.goals_accepted, 0);
    assert_true((r->out.faults & SBMS_FAULT_BASE_ROTATION) && (r->out.faults & SBMS_FAULT_BAD_GOAL));
    assert_int_equal(r->out.mode, SBMS_CONTROLLER_IDLE);
    assert_string_equal(sbms_controller_goal_status_str(r->ctl.verdict.status), "base-rotation");

    /* a small goal passes, clears the latched flags, and the base turns as predicted */
    rig_goal(r, small_goal, 4.0);
    rig_cycle(r);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_ACCEPTED);
    assert_true((r->out.faults & (SBMS_FAULT_BASE_ROTATION | SBMS_FAULT_BAD_GOAL)) == 0u);
    assert_true(r->out.base_rot_pred_rad > 1e-3 && r->out.base_rot_pred_rad < 5.0 * FX_PI / 180.0);
    for (i = 0; i < 5000; ++i) {
        rig_cycle(r);
    }
    assert_int_equal(r->out.mode, SBMS_CONTROLLER_HOLD);
    print_message("small goal: base rotation predicted %.9f rad, measured %.9f rad (|diff| %.2e)\n",
                  r->out.base_rot_pred_rad, r->out.base_rot_meas_rad,
                  fabs(r->out.base_rot_pred_rad - r->out.base_rot_meas_rad));
    fx_assert_close(r->out.base_rot_meas_rad, r->out.base_rot_pred_rad, 0.0, 1e-6, "measured vs predicted", 0);
}

/* Verifies: SBMS-TSK-006, SBMS-TSK-003 */
static void test_controller_task_paper_goal_within_a_wider_limit_flies_as_predicted(void **state)
{
    rig_t *r = rig_new(30.0 * FX_PI / 180.0, 0.0);
    int i;
    (void)state;
    rig_cycle(r);
    rig_goal(r, paper_goal, 10.0);
    rig_cycle(r);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_ACCEPTED);
    for (i = 0; i < 10500; ++i) {
        rig_cycle(r);
    }
    print_message("paper goal: base rotation predicted %.9f rad, measured %.9f rad (|diff| %.2e), "
                  "smallest radius %.4g\n", r->out.base_rot_pred_rad, r->out.base_rot_meas_rad,
                  fabs(r->out.base_rot_pred_rad - r->out.base_rot_meas_rad), r->out.radius_min_pred);
    fx_assert_close(r->out.base_rot_meas_rad, r->out.base_rot_pred_rad, 0.0, 1e-6, "measured vs predicted", 0);
    assert_int_equal(r->ctl.counters.goals_base_rotation, 0);
}

/* Verifies: SBMS-TSK-006 */
static void test_controller_task_goal_through_a_small_radius_is_rejected_as_singular(void **state)
{
    /* the paper path's smallest radius is 7.7e-3 (at s = 0.09); require 1e-2 */
    rig_t *r = rig_new(0.0, 1e-2);
    (void)state;
    rig_cycle(r);
    rig_goal(r, paper_goal, 10.0);
    rig_cycle(r);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_SINGULAR);
    assert_true(r->ctl.verdict.radius_min < 1e-2 && r->ctl.verdict.radius_min > 5e-3);
    assert_int_equal(r->ctl.counters.goals_singular, 1);
    assert_true((r->out.faults & SBMS_FAULT_SINGULAR) != 0u);
    /* bad configuration values are refused */
    r->config.goal_base_rot_max_rad = -1.0;
    assert_int_equal(sbms_controller_init(&r->ctl, &r->model, &r->gains, &r->config), SBMS_E_ARG);
    r->config.goal_base_rot_max_rad = 0.0;
    r->config.goal_radius_min = NAN;
    assert_int_equal(sbms_controller_init(&r->ctl, &r->model, &r->gains, &r->config), SBMS_E_ARG);
}

/* ---- end-effector goals ---------------------------------------------------------------- */

static const double q_reach[6] = {0.3, 0.2, 0.1, 0.6, 0.5, 0.4};
static const double dir[3] = {0.6, -0.48, 0.64};

/* the EE pose the plant is in (the core's kinematics at the plant's q and base pose) */
static void plant_ee_pose(rig_t *r, double p[3], double quat[4])
{
    static sbms_rac_ws_t ws;
    sbms_plant_state_t s;
    const double zero[SBMS_MAX_DOF] = {0};
    sbms_plant_get_state(&r->plant, &s);
    assert_int_equal(sbms_dyn_eval(&r->model, s.q, zero, NULL, &ws.dyn), SBMS_OK);
    assert_int_equal(sbms_jac_ee(&ws.dyn.kin, &ws.dyn.mass, &ws.jac), SBMS_OK);
    assert_int_equal(sbms_task_eval(&ws.dyn.kin, &ws.dyn.mass, &ws.dyn.bias, &ws.jac, zero, s.p_I_b,
                                    s.quat_I_b, &ws.task), SBMS_OK);
    memcpy(p, ws.task.p_I_ee, sizeof(double) * 3);
    memcpy(quat, ws.task.quat_I_ee, sizeof(double) * 4);
}

/* the EE's attitude now and the point dist_m from its position along dir: a reach goal */
static void reach_point(rig_t *r, double dist_m, double p1[3], double quat[4])
{
    double p0[3];
    int k;
    plant_ee_pose(r, p0, quat);
    for (k = 0; k < 3; ++k) {
        p1[k] = p0[k] + dist_m * dir[k];
    }
}

static void rig_ee_goal(rig_t *r, const double p[3], const double *quat, double duration_s, int rns)
{
    sbms_controller_ee_goal_t g;
    memset(&g, 0, sizeof g);
    g.seq = ++r->goal_seq;
    memcpy(g.p_I, p, sizeof g.p_I);
    g.have_quat = quat != NULL;
    if (quat != NULL) {
        memcpy(g.quat_I, quat, sizeof g.quat_I);
    }
    g.duration_s = duration_s;
    g.rns = rns;
    assert_int_equal(sbms_controller_set_ee_goal(&r->ctl, &g), SBMS_OK);
}

/* an EE goal dist_m from where the EE is along dir, at its attitude, in duration_s; then
 * ncycles cycles */
static void rig_ee_reach_cycles(rig_t *r, double dist_m, double duration_s, int ncycles)
{
    double quat0[4], p1[3];
    int k;
    reach_point(r, dist_m, p1, quat0);
    rig_ee_goal(r, p1, quat0, duration_s, 0);
    for (k = 0; k < ncycles; ++k) {
        rig_cycle(r);
    }
}

typedef struct {
    double err_path_max, err_end, att_end, rot_meas_end, rot_pred, rot_pred_now_err_max, qd_peak, tau_peak;
} ee_run_t;

static void fly_ee(rig_t *r, double until_s, ee_run_t *e)
{
    int j;
    memset(e, 0, sizeof *e);
    while (sbms_plant_time_s(&r->plant) < until_s) {
        sbms_plant_state_t s;
        rig_cycle(r);
        if (r->out.task) {
            if (r->out.ee_err_m > e->err_path_max) {
                e->err_path_max = r->out.ee_err_m;
            }
            e->err_end = r->out.ee_err_m;
            e->att_end = r->out.ee_att_err_rad;
            if (fabs(r->out.base_rot_pred_now_rad - r->out.base_rot_meas_rad) > e->rot_pred_now_err_max) {
                e->rot_pred_now_err_max = fabs(r->out.base_rot_pred_now_rad - r->out.base_rot_meas_rad);
            }
        }
        sbms_plant_get_state(&r->plant, &s);
        for (j = 0; j < r->model.n; ++j) {
            e->qd_peak = fabs(s.qd[j]) > e->qd_peak ? fabs(s.qd[j]) : e->qd_peak;
            e->tau_peak = fabs(r->out.tau_Nm[j]) > e->tau_peak ? fabs(r->out.tau_Nm[j]) : e->tau_peak;
        }
    }
    e->rot_meas_end = r->out.base_rot_meas_rad;
    e->rot_pred = r->out.base_rot_pred_rad;
}

/* Verifies: SBMS-TSK-007, SBMS-TSK-008 */
static void test_controller_task_ee_goal_reach_table1(void **state)
{
    /* 0.2 m straight line in 8 s, attitude held, base free: the aims in lockstep */
    rig_t *r = rig_new_model("table1", q_reach, 0.0, 0.0);
    ee_run_t e;
    (void)state;
    rig_cycle(r);
    rig_ee_reach_cycles(r, 0.2, 8.0, 1);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_ACCEPTED);
    assert_int_equal(r->out.mode, SBMS_CONTROLLER_TRACKING);
    assert_true(r->out.task == 1);
    fly_ee(r, 10.0, &e);
    print_message("ee reach table1: error along path %.3g m, at end %.3g m, attitude %.3g rad; base rotation "
                  "predicted %.9f, measured %.9f rad (|diff| %.2e, along the path <= %.2e)\n", e.err_path_max,
                  e.err_end, e.att_end, e.rot_pred, e.rot_meas_end, fabs(e.rot_pred - e.rot_meas_end),
                  e.rot_pred_now_err_max);
    assert_true(e.err_path_max <= 1e-4);
    assert_true(e.err_end <= 1e-6 && e.att_end <= 1e-6);
    assert_true(e.rot_meas_end > 0.1);
    fx_assert_close(e.rot_pred, e.rot_meas_end, 0.0, 1e-6, "predicted vs measured base rotation", 0);
    /* along the path: the prediction's 20 ms samples, interpolated by a quadratic */
    assert_true(e.rot_pred_now_err_max <= 1e-6);
    /* then HOLD where it got */
    fly_ee(r, 10.5, &e);
    assert_int_equal(r->out.mode, SBMS_CONTROLLER_HOLD);
    assert_true(r->out.task == 0);
}

/* Verifies: SBMS-TSK-007 */
static void test_controller_task_ee_goals_rejected_with_reasons(void **state)
{
    rig_t *r = rig_new_model("table1", q_reach, 5.0 * FX_PI / 180.0, 0.0);
    sbms_controller_ee_goal_t g;
    double p0[3], quat0[4], p1[3], far[3];
    int k;
    (void)state;
    rig_cycle(r);
    plant_ee_pose(r, p0, quat0);
    memset(&g, 0, sizeof g);
    g.seq = ++r->goal_seq;
    memcpy(g.p_I, p0, sizeof g.p_I);
    g.p_I[1] = NAN;
    g.duration_s = 8.0;
    assert_int_equal(sbms_controller_set_ee_goal(&r->ctl, &g), SBMS_E_NONFINITE);
    assert_string_equal(sbms_controller_goal_status_str(r->ctl.verdict.status), "nonfinite");
    g.seq = ++r->goal_seq;
    g.p_I[1] = p0[1];
    g.duration_s = 0.0;
    assert_int_equal(sbms_controller_set_ee_goal(&r->ctl, &g), SBMS_E_ARG);
    assert_string_equal(sbms_controller_goal_status_str(r->ctl.verdict.status), "zero-duration");
    g.seq = ++r->goal_seq;
    g.duration_s = 8.0;
    g.have_quat = 1;
    assert_int_equal(sbms_controller_set_ee_goal(&r->ctl, &g), SBMS_E_ARG);
    assert_string_equal(sbms_controller_goal_status_str(r->ctl.verdict.status), "bad-quaternion");

    /* 10 m away: beyond reach */
    for (k = 0; k < 3; ++k) {
        far[k] = p0[k] + 10.0 * dir[k];
        p1[k] = p0[k] + 0.2 * dir[k];
    }
    rig_ee_goal(r, far, NULL, 8.0, 0);
    rig_cycle(r);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_UNREACHABLE);
    assert_int_equal(r->ctl.counters.goals_unreachable, 1);

    /* the reach line turns the base by 0.129 rad (7.4 deg) from this base pose: beyond 5 deg */
    rig_ee_goal(r, p1, quat0, 8.0, 0);
    rig_cycle(r);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_BASE_ROTATION);
    assert_true(r->ctl.verdict.base_rot_pred_rad > 5.0 * FX_PI / 180.0);
    assert_true(r->out.faults & SBMS_FAULT_BASE_ROTATION);
    assert_int_equal(r->out.mode, SBMS_CONTROLLER_IDLE);
    assert_int_equal(r->ctl.counters.ee_goals_accepted, 0);
}

/* Verifies: SBMS-TSK-007, SBMS-TSK-010 */
static void test_controller_task_ee_goal_through_a_singularity_is_rejected(void **state)
{
    /* table1 at q_2 = 0 is singular for the pose task: a line between the poses of
     * q_2 = +0.15 and -0.15 crosses it */
    static const double qa[6] = {0.3, 0.15, 0.1, 0.6, 0.5, 0.4};
    static const double qb[6] = {0.3, -0.15, 0.1, 0.6, 0.5, 0.4};
    rig_t *r = rig_new_model("table1", qb, 0.0, 0.0);
    double pb[3], quatb[4];
    (void)state;
    rig_cycle(r);
    plant_ee_pose(r, pb, quatb);          /* the goal: the pose at qb, from the same base pose */
    r = rig_new_model("table1", qa, 0.0, 0.0);
    rig_cycle(r);
    rig_ee_goal(r, pb, quatb, 8.0, 0);
    rig_cycle(r);
    print_message("singular line: verdict %s, predicted sigma_min %.3g (limit %.3g) at %.3g s, saturated at "
                  "%.3g s (sigma %.3g, sigma0 %.3g), tau ratio %.3g\n",
                  sbms_controller_goal_status_str(r->ctl.verdict.status), r->ctl.verdict.radius_min,
                  r->config.ee_sigma_min, r->ctl.plan_ee_pred.t_sigma_min_s, r->ctl.plan_ee_pred.t_saturated_s,
                  r->ctl.plan_ee_pred.sigma_saturated, r->config.ee_sigma0, r->ctl.plan_ee_pred.tau_peak_ratio);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_SINGULAR);
    assert_true(r->out.faults & SBMS_FAULT_SINGULAR);
    assert_int_equal(r->ctl.counters.goals_singular, 1);
}

/* the verdict of a position-only end-effector line of 0.2 m x s along dir in 8 s from
 * q_reach, on table1 scaled by (s, mu); the controller's reference thresholds sigma0 and
 * sigma_min as given (scaled: 1, as the defaults are; 0: physical, as before), lambda_max
 * its default; the predicted sigma_min on *sigma */
static sbms_controller_goal_status_t scaled_ee_verdict(double s, double mu, double sigma0, double sigma_min,
                                                       int thresholds_scaled, double *sigma)
{
    rig_t *r = rig_new_scaled("table1", q_reach, 0.0, 0.0, s, mu);
    double p1[3], quat1[4];
    r->config.ee_reach_tol_m = 1e-3 * s;     /* a length the user chooses */
    r->config.ee_thresholds_scaled = thresholds_scaled;
    r->config.ee_sigma0 = sigma0;
    r->config.ee_sigma_min = sigma_min;
    assert_int_equal(sbms_controller_init(&r->ctl, &r->model, &r->gains, &r->config), SBMS_OK);
    rig_cycle(r);
    reach_point(r, 0.2 * s, p1, quat1);
    rig_ee_goal(r, p1, NULL, 8.0, 0);
    rig_cycle(r);
    *sigma = r->ctl.plan_ee_pred.sigma_min;
    return r->ctl.verdict.status;
}

/* Verifies: SBMS-TSK-016, SBMS-TSK-017 */
static void test_controller_ee_goal_verdict_near_the_singularity_floor_is_the_same_on_a_scaled_arm(void **state)
{
    /* table1 with its lengths x s and masses x mu (big and heavy, small and light, mixed),
     * the reference thresholds scaled by the controller as the defaults are: a position-only
     * line of 0.2 m x s from q_reach, its predicted sigma_min S on table1, the reference
     * sigma0 = 1.5 S (the law damped along the whole line) and the singularity floor 1 %
     * below S (ACCEPTED) or 1 % above it (SINGULAR): the same verdicts at every scale, and
     * sigma_min x mu s equal to table1's. The same thresholds physical (as the controller
     * took them before): the big heavy arm's sigma is 1000 times smaller, SINGULAR. */
    static const double sc[5][2] = {{1.0, 1.0}, {10.0, 100.0}, {0.1, 0.1}, {10.0, 0.1}, {0.1, 100.0}};
    double S, sig0, sig_lo, sig_hi, sig_old;
    sbms_controller_goal_status_t v_lo, v_hi, v_old;
    int c;
    (void)state;
    (void)scaled_ee_verdict(1.0, 1.0, 1e-9, 0.0, 1, &sig0);   /* undamped: S's neighbourhood */
    S = 0.0;
    (void)scaled_ee_verdict(1.0, 1.0, 1.5 * sig0, 0.0, 1, &S);
    for (c = 0; c < 5; ++c) {
        const double s = sc[c][0], mu = sc[c][1];
        v_lo = scaled_ee_verdict(s, mu, 1.5 * sig0, 0.99 * S, 1, &sig_lo);
        v_hi = scaled_ee_verdict(s, mu, 1.5 * sig0, 1.01 * S, 1, &sig_hi);
        v_old = scaled_ee_verdict(s, mu, 1.5 * sig0, 0.99 * S, 0, &sig_old);
        print_message("s %g, mu %g: sigma_min %.6g (x mu s %.12g; table1 %.12g, undamped %.12g): floor 0.99 S %s, "
                      "1.01 S %s; the thresholds unscaled: %s\n", s, mu, sig_lo, sig_lo * mu * s, S, sig0,
                      sbms_controller_goal_status_str(v_lo), sbms_controller_goal_status_str(v_hi),
                      sbms_controller_goal_status_str(v_old));
        fx_assert_close(sig_lo * mu * s, S, 1e-12, 0.0, "sigma_min x mu s", c);
        fx_assert_close(sig_hi * mu * s, S, 1e-12, 0.0, "sigma_min x mu s (1.01 S)", c);
        assert_int_equal(v_lo, SBMS_CONTROLLER_GOAL_ACCEPTED);
        assert_int_equal(v_hi, SBMS_CONTROLLER_GOAL_SINGULAR);
        if (c == 1) {
            assert_int_equal(v_old, SBMS_CONTROLLER_GOAL_SINGULAR);   /* physical: not the same */
        }
    }
}

/* Verifies: SBMS-TSK-007 */
static void test_controller_task_ee_goal_without_base_pose_is_rejected(void **state)
{
    rig_t *r = rig_new_model("table1", q_reach, 0.0, 0.0);
    sbms_controller_meas_t m;
    const double p[3] = {1.0, 2.0, 3.0};
    (void)state;
    memset(&m, 0, sizeof m);
    m.n = 6;
    m.q_rad[0] = 0.3;
    sbms_controller_update(&r->ctl, &m, 0, &r->out);
    rig_ee_goal(r, p, NULL, 8.0, 0);
    m.seq = 1;
    m.utime = 1000;
    m.rx_utime = 1000;
    sbms_controller_update(&r->ctl, &m, 1000, &r->out);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_NO_BASE_POSE);
}

/* Verifies: SBMS-TSK-009 */
static void test_controller_task_ee_goal_rns_arm7(void **state)
{
    static const double q0[7] = {0.4, -0.6, 0.5, 0.9, -0.4, 0.6, 0.2};
    double quat0[4], p1[3], ratio;
    ee_run_t plain, rns;
    int pass;
    (void)state;
    for (pass = 0; pass < 2; ++pass) {
        rig_t *r = rig_new_model("arm7", q0, 0.0, 0.0);
        ee_run_t *e = pass ? &rns : &plain;
        rig_cycle(r);
        reach_point(r, 0.2, p1, quat0);
        rig_ee_goal(r, p1, NULL, 8.0, pass);
        rig_cycle(r);
        assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_ACCEPTED);
        fly_ee(r, 10.0, e);
        print_message("arm7 %s: error along path %.3g m, end %.3g m; base rotation predicted %.4g, measured "
                      "%.4g rad; qd peak %.3g rad/s, tau peak %.3g N m\n", pass ? "RNS  " : "plain",
                      e->err_path_max, e->err_end, e->rot_pred, e->rot_meas_end, e->qd_peak, e->tau_peak);
        assert_true(e->err_path_max <= 1e-4 && e->err_end <= 1e-6);
        fx_assert_close(e->rot_pred, e->rot_meas_end, 0.0, 1e-6, "predicted vs measured", pass);
    }
    ratio = plain.rot_meas_end / (rns.rot_meas_end > 1e-300 ? rns.rot_meas_end : 1e-300);
    print_message("arm7 base rotation ratio plain / RNS: %.3g\n", ratio);
    assert_true(ratio >= 10.0);
}

/* ---- goal acceptance over cycles (controller.h, "Planning") ------------------------- */

/* the rig with the default planning budget (plan_steps_per_cycle) */
static rig_t *rig_planning(const double *q0, double base_rot_max_rad)
{
    rig_t *r = rig_new_model("table1", q0, base_rot_max_rad, 0.0);
    r->config.plan_steps_per_cycle = SBMS_CONTROLLER_PLAN_STEPS_DEFAULT;
    r->config.plan_lockstep = 1;           /* the rig runs in lockstep: plan there as in real time */
    assert_int_equal(sbms_controller_init(&r->ctl, &r->model, &r->gains, &r->config), SBMS_OK);
    return r;
}

/* the measured state the controller holds (what a plan started now starts from) */
static void held_state(const rig_t *r, sbms_controller_meas_t *m)
{
    *m = r->ctl.meas;
}

/* the held state sent again as the next cycle's (next seq, one period later), for a test
 * to spoil one field of */
static void next_held_state(rig_t *r, sbms_controller_meas_t *m)
{
    held_state(r, m);
    m->seq = r->seq++;
    m->utime += PERIOD_US;
    m->rx_utime = m->utime;
}

/* Verifies: SBMS-TSK-011, SBMS-TSK-007 */
static void test_controller_plan_ee_goal_work_per_cycle_is_bounded_and_prediction_exact(void **state)
{
    /* the reach goal of test_controller_task_ee_goal_reach_table1, with the default budget:
     * no cycle evaluates the law more than 4 x plan_steps_per_cycle times in its prediction
     * (counted by the prediction itself), IDLE goes on with zero torque, and the accepted
     * prediction is bit for bit the one-shot sbms_rac_predict_line from the plan's start */
    rig_t *r = rig_planning(q_reach, 0.0);
    static sbms_rac_pred_ws_t ws;
    static double angle[SBMS_CONTROLLER_EE_PRED_MAX + 1];
    sbms_controller_meas_t m0;
    sbms_rac_pred_t pred;
    double quat0[4], p1[3];
    int64_t evals_max = 0, cycles = 0;
    int j;
    (void)state;
    rig_cycle(r);
    reach_point(r, 0.2, p1, quat0);
    rig_ee_goal(r, p1, quat0, 8.0, 0);
    held_state(r, &m0);            /* the plant is at rest in IDLE: the next state is this one */
    do {
        const int64_t before = r->ctl.rac_ws.evals;
        rig_cycle(r);
        if (r->ctl.rac_ws.evals - before > evals_max) {
            evals_max = r->ctl.rac_ws.evals - before;
        }
        assert_true(r->out.plan_steps <= SBMS_CONTROLLER_PLAN_STEPS_DEFAULT);
        assert_true(r->out.fresh == 1);
        if (r->out.planning) {
            assert_int_equal(r->out.mode, SBMS_CONTROLLER_IDLE);
            assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_PLANNING);
            for (j = 0; j < 6; ++j) {
                assert_true(r->out.tau_Nm[j] == 0.0);
            }
        }
        ++cycles;
    } while (r->out.planning && cycles < 10000);
    print_message("ee plan: %lld cycles, at most %lld law evaluations per cycle (budget %d steps)\n",
                  (long long)cycles, (long long)evals_max, SBMS_CONTROLLER_PLAN_STEPS_DEFAULT);
    assert_true(evals_max <= 4 * SBMS_CONTROLLER_PLAN_STEPS_DEFAULT);
    assert_true(cycles >= (r->config.ee_pred_steps + 1) / SBMS_CONTROLLER_PLAN_STEPS_DEFAULT);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_ACCEPTED);
    assert_int_equal(r->out.mode, SBMS_CONTROLLER_TRACKING);
    assert_true(r->out.task == 1);
    assert_int_equal(r->ctl.counters.plans_started, 1);

    /* the one-shot prediction from the same start, in its own workspace */
    {
        sbms_rac_gains_t rg;
        sbms_task_line_t line;
        static sbms_rac_ws_t w;
        const double zero[SBMS_MAX_DOF] = {0};
        assert_int_equal(sbms_rac_gains_default(&rg, &r->model, 0u, r->config.ee_wn_rad_s, r->config.ee_sigma0,
                                                r->config.ee_lambda_max, 1.0), SBMS_OK);
        memcpy(rg.tau_max_Nm, r->gains.tau_max_Nm, sizeof rg.tau_max_Nm);
        assert_int_equal(sbms_dyn_eval(&r->model, m0.q_rad, zero, NULL, &w.dyn), SBMS_OK);
        assert_int_equal(sbms_jac_ee(&w.dyn.kin, &w.dyn.mass, &w.jac), SBMS_OK);
        assert_int_equal(sbms_task_eval(&w.dyn.kin, &w.dyn.mass, &w.dyn.bias, &w.jac, zero, m0.p_I_b, m0.quat_I_b,
                                        &w.task), SBMS_OK);
        assert_int_equal(sbms_task_line_plan(&line, w.task.p_I_ee, w.task.quat_I_ee, p1, quat0, 8.0), SBMS_OK);
        fx_junk(&ws, sizeof ws);
        assert_int_equal(sbms_rac_predict_line(&r->model, &rg, &line, r->config.ee_settle_s, m0.q_rad, m0.qd_rad_s,
                                               m0.p_I_b, m0.quat_I_b, m0.quat_I_b, r->config.ee_pred_steps, &ws,
                                               &pred, angle), SBMS_OK);
    }
    print_message("ee plan: base rotation %.17g rad over cycles, %.17g rad in one piece\n",
                  r->ctl.verdict.base_rot_pred_rad, pred.base_angle_end_rad);
    assert_true(pred.base_angle_end_rad > 0.1);
    assert_true(r->ctl.verdict.base_rot_pred_rad == pred.base_angle_end_rad);
    assert_true(r->ctl.verdict.radius_min == pred.sigma_min);
    assert_memory_equal(r->ctl.ee_pred_angle, angle, sizeof(double) * (size_t)(r->config.ee_pred_steps + 1));
}

/* Verifies: SBMS-TSK-011, SBMS-TSK-006 */
static void test_controller_plan_joint_goal_over_cycles_predicts_as_one_shot(void **state)
{
    rig_t *r = rig_planning(NULL, 0.0);
    sbms_controller_meas_t m0;
    sbms_task_joint_pred_t pred;
    sbms_traj_t traj;
    static sbms_task_ws_t tws;
    int cycles = 0;
    (void)state;
    rig_cycle(r);
    rig_goal(r, paper_goal, 10.0);
    held_state(r, &m0);
    do {
        rig_cycle(r);
        assert_true(r->out.plan_steps <= SBMS_CONTROLLER_PLAN_STEPS_DEFAULT);
        ++cycles;
    } while (r->out.planning && cycles < 10000);
    /* 64 torque samples and 65 base-rotation steps, 4 a cycle */
    assert_int_equal(cycles, (r->config.goal_samples + r->config.goal_base_rot_steps + 1 + 3) / 4);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_ACCEPTED);
    assert_int_equal(r->out.mode, SBMS_CONTROLLER_TRACKING);
    assert_int_equal(sbms_traj_plan(&traj, 6, m0.q_rad, paper_goal, 10.0), SBMS_OK);
    fx_junk(&tws, sizeof tws);
    assert_int_equal(sbms_task_predict_joint_path(&r->model, &traj, r->config.goal_base_rot_steps, &tws, &pred),
                     SBMS_OK);
    assert_true(pred.angle_rad > 0.3);     /* the paper's goal turns the base by ~24 deg */
    assert_true(r->ctl.verdict.base_rot_pred_rad == pred.angle_rad);
    assert_true(r->ctl.verdict.radius_min == pred.radius_min);
}

/* Verifies: SBMS-TSK-011, SBMS-TSK-007 */
static void test_controller_plan_newer_goal_replaces_the_plan(void **state)
{
    rig_t *r = rig_planning(q_reach, 0.0);
    double quat0[4], p1[3];
    int k;
    (void)state;
    rig_cycle(r);
    reach_point(r, 0.2, p1, quat0);
    rig_ee_goal(r, p1, quat0, 8.0, 0);
    for (k = 0; k < 20; ++k) {
        rig_cycle(r);
        assert_true(r->out.planning == 1);
    }
    rig_goal(r, paper_goal, 10.0);         /* a joint goal, seq + 1 */
    for (k = 0; k < 200 && (k == 0 || r->out.planning); ++k) {
        rig_cycle(r);
    }
    assert_int_equal(r->ctl.counters.plans_replaced, 1);
    assert_int_equal(r->ctl.verdict.seq, r->goal_seq);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_ACCEPTED);
    assert_int_equal(r->out.mode, SBMS_CONTROLLER_TRACKING);
    assert_true(r->out.task == 0);
    assert_int_equal(r->ctl.counters.ee_goals_accepted, 0);
    assert_int_equal(r->ctl.counters.goals_accepted, 1);
}

/* Verifies: SBMS-TSK-011, SBMS-TSK-007 */
static void test_controller_plan_fault_abandons_the_plan(void **state)
{
    rig_t *r = rig_planning(q_reach, 0.0);
    sbms_controller_meas_t m;
    int k;
    (void)state;
    rig_cycle(r);
    rig_ee_reach_cycles(r, 0.2, 8.0, 20);
    assert_true(r->out.planning == 1);
    /* one non-finite state: FAULT, the plan is dropped */
    next_held_state(r, &m);
    m.qd_rad_s[2] = NAN;
    sbms_controller_update(&r->ctl, &m, m.utime, &r->out);
    assert_int_equal(r->out.mode, SBMS_CONTROLLER_FAULT);
    assert_true(r->out.planning == 0);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_IN_FAULT);
    assert_int_equal(r->ctl.verdict.seq, r->goal_seq);
    assert_int_equal(r->ctl.counters.plans_abandoned, 1);
    assert_true((r->out.faults & SBMS_FAULT_BAD_GOAL) != 0u);
    /* good states again: HOLD, and nothing of the old goal comes back */
    for (k = 0; k < 400; ++k) {
        rig_cycle(r);
    }
    assert_int_equal(r->out.mode, SBMS_CONTROLLER_HOLD);
    assert_true(r->out.planning == 0 && r->out.task == 0);
    assert_int_equal(r->ctl.counters.goals_accepted, 0);
}

/* Verifies: SBMS-TSK-011, SBMS-TSK-007 */
static void test_controller_plan_rejected_goal_leaves_the_motion_going(void **state)
{
    /* a joint motion is flying; an EE goal that turns the base too far (limit 5 deg) is
     * planned over cycles while the motion goes on, then rejected: the motion goes on */
    rig_t *r = rig_planning(q_reach, 5.0 * FX_PI / 180.0);
    const double q_to[6] = {0.35, 0.2, 0.1, 0.6, 0.5, 0.4};
    double quat0[4], p1[3], q_des[SBMS_MAX_DOF];
    sbms_traj_t traj;
    int k, planned = 0;
    (void)state;
    rig_cycle(r);
    rig_goal(r, q_to, 10.0);               /* 0.05 rad of joint 0 in 10 s: turns the base little */
    for (k = 0; k < 200 && (k == 0 || r->out.planning); ++k) {
        rig_cycle(r);
    }
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_ACCEPTED);
    assert_int_equal(r->out.mode, SBMS_CONTROLLER_TRACKING);
    traj = r->ctl.traj;
    reach_point(r, 0.2, p1, quat0);
    rig_ee_goal(r, p1, quat0, 8.0, 0);
    for (k = 0; k < 1000 && (k == 0 || r->out.planning); ++k) {
        double t_s;
        rig_cycle(r);
        planned += r->out.planning;
        assert_int_equal(r->out.mode, SBMS_CONTROLLER_TRACKING);
        assert_true(r->out.task == 0 && r->out.fresh == 1);
        /* the reference is still the old quintic */
        t_s = (double)(r->out.utime - r->ctl.traj_t0_us) * 1e-6;
        {
            double qd_des[SBMS_MAX_DOF], qdd_des[SBMS_MAX_DOF];
            int j;
            assert_int_equal(sbms_traj_eval(&traj, t_s, q_des, qd_des, qdd_des), SBMS_OK);
            for (j = 0; j < 6; ++j) {
                assert_true(r->out.q_des_rad[j] == q_des[j]);
            }
        }
    }
    assert_true(planned > 100);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_BASE_ROTATION);
    assert_true(r->ctl.verdict.base_rot_pred_rad > 5.0 * FX_PI / 180.0);
    assert_int_equal(r->out.mode, SBMS_CONTROLLER_TRACKING);
    assert_true((r->out.faults & SBMS_FAULT_BAD_GOAL) != 0u);
    assert_memory_equal(&r->ctl.traj, &traj, sizeof traj);
    rig_cycle(r);
    assert_int_equal(r->out.mode, SBMS_CONTROLLER_TRACKING);
    assert_true(r->out.task == 0);
}

/* the state, the output and the reference step of the cycle that accepts a goal planned
 * while a joint motion flies (wrist 1 rad in 2 s, 0.94 rad/s at its middle) */
typedef struct {
    double q_des_step;      /* max_j |q_des_j - q_j| in the accepting cycle (rad) */
    double ee_err;          /* the task law's position error then (m; EE goals) */
    double tau_step;        /* max_j |tau_j(accepting) - tau_j(cycle before)| (N m) */
    int cycles;             /* cycles from the goal to its verdict */
    int restarts;           /* plans_restarted */
    int plans;              /* plans_started (the first motion's included) */
} accept_step_t;

static void accept_while_tracking_at(int ee, int joint, double dq_rad, double q_tol, int at_cycle,
                                     sbms_controller_goal_status_t expect, accept_step_t *a);

static void accept_while_tracking(int ee, int joint, double dq_rad, double q_tol, accept_step_t *a)
{
    /* the goal at the middle of motion A (its fastest), 40 cycles of A's planning before */
    accept_while_tracking_at(ee, joint, dq_rad, q_tol, 1000 - 40, SBMS_CONTROLLER_GOAL_ACCEPTED, a);
}

static void accept_while_tracking_at(int ee, int joint, double dq_rad, double q_tol, int at_cycle,
                                     sbms_controller_goal_status_t expect, accept_step_t *a)
{
    double q_fast[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
    static const double q_next[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.5};
    rig_t *r = rig_planning(q_reach, 0.0);
    double q_a[6], quat0[4], p1[3], tau_prev[6];
    int k, j;
    memset(a, 0, sizeof *a);
    q_fast[joint] = dq_rad;
    rig_cycle(r);
    for (j = 0; j < 6; ++j) {
        q_a[j] = q_reach[j] + q_fast[j];
    }
    rig_goal(r, q_a, 2.0);
    for (k = 0; k < 200 && (k == 0 || r->out.planning); ++k) {
        rig_cycle(r);
    }
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_ACCEPTED);
    for (k = 0; k < at_cycle; ++k) {
        rig_cycle(r);
    }
    r->ctl.config.plan_q_tol_rad = q_tol;
    if (ee) {
        reach_point(r, 0.05, p1, quat0);
        rig_ee_goal(r, p1, NULL, 8.0, 0);
    } else {
        for (j = 0; j < 6; ++j) {
            q_a[j] = q_reach[j] + q_next[j];
        }
        rig_goal(r, q_a, 4.0);
    }
    do {
        memcpy(tau_prev, r->out.tau_Nm, sizeof tau_prev);
        rig_cycle(r);
        a->cycles++;
    } while (r->out.planning && a->cycles < 2000);
    a->restarts = (int)r->ctl.counters.plans_restarted;
    a->plans = (int)r->ctl.counters.plans_started;
    assert_int_equal(r->ctl.verdict.status, expect);
    if (expect != SBMS_CONTROLLER_GOAL_ACCEPTED) {
        return;
    }
    assert_int_equal(r->out.mode, SBMS_CONTROLLER_TRACKING);
    for (j = 0; j < 6; ++j) {
        const double dq = fabs(r->out.q_des_rad[j] - r->ctl.meas.q_rad[j]);
        const double dt = fabs(r->out.tau_Nm[j] - tau_prev[j]);
        a->q_des_step = dq > a->q_des_step ? dq : a->q_des_step;
        a->tau_step = dt > a->tau_step ? dt : a->tau_step;
    }
    a->ee_err = r->out.ee_err_m;
}

/* Verifies: SBMS-TSK-011, SBMS-GOAL-005 */
static void test_controller_plan_goal_accepted_while_tracking_starts_at_the_measured_q(void **state)
{
    /* a joint goal planned over cycles while the wrist turns at 0.94 rad/s: q moves by
     * 0.030 rad while the plan runs (within plan_q_tol_rad, so no restart); the accepted
     * motion starts at the q measured in the accepting cycle, not at the plan's start:
     * no step in the reference (q_des = q exactly in that cycle; from the plan's start it
     * was a 0.030 rad step, 4.94 N m of torque step). An end-effector goal planned while
     * joint 4 turns at 0.019 rad/s (126 cycles): the line starts at the end-effector pose
     * measured in the accepting cycle (from the plan's start: 3.1 mm of task error, a
     * 12.3 N m torque step) */
    accept_step_t a;
    (void)state;
    accept_while_tracking(0, 5, 1.0, 0.05, &a);
    print_message("joint goal accepted while tracking: %d cycles, %d restarts, reference step %.3g rad, "
                  "torque step %.3g N m\n", a.cycles, a.restarts, a.q_des_step, a.tau_step);
    assert_int_equal(a.restarts, 0);
    assert_true(a.cycles > 20);
    assert_true(a.q_des_step == 0.0);
    accept_while_tracking(1, 4, 0.02, 0.05, &a);
    print_message("ee goal accepted while tracking: %d cycles, %d restarts, task position error %.3g m, "
                  "torque step %.3g N m\n", a.cycles, a.restarts, a.ee_err, a.tau_step);
    assert_int_equal(a.restarts, 0);
    assert_true(a.cycles > 100);
    assert_true(a.ee_err == 0.0);          /* the line starts at the pose measured then */
    assert_true(a.tau_step < 0.5 * 20.0);  /* what is left: the old motion's rates (predicted) */
}

/* Verifies: SBMS-TSK-011 */
static void test_controller_plan_restarts_while_q_moves_then_moved(void **state)
{
    /* plan_q_tol_rad 1e-3 while the wrist turns at 0.94 rad/s (0.030 rad per 33-cycle
     * plan): each plan ends with q beyond the tolerance of its start, so it restarts from
     * the current state, SBMS_CONTROLLER_PLAN_RESTARTS_MAX (2) times, then MOVED; the same
     * for an end-effector goal while joint 4 turns (tolerance 1e-4). Near the end of
     * motion A (the goal at cycle 1930 of 2000, tolerance 1e-4: the wrist moves 3.4e-4 rad
     * during the first plan, 6e-5 during the second) the restarted plan holds and the goal
     * is accepted where the arm is then */
    accept_step_t a;
    (void)state;
    accept_while_tracking_at(0, 5, 1.0, 1e-3, 1000 - 40, SBMS_CONTROLLER_GOAL_MOVED, &a);
    print_message("joint goal, tolerance 1e-3 rad at 0.94 rad/s: %d cycles, %d restarts, then moved\n", a.cycles,
                  a.restarts);
    assert_int_equal(a.restarts, SBMS_CONTROLLER_PLAN_RESTARTS_MAX + 1);
    assert_int_equal(a.plans, 1 + 1 + SBMS_CONTROLLER_PLAN_RESTARTS_MAX);   /* A, B, its restarts */
    assert_int_equal(a.cycles, (SBMS_CONTROLLER_PLAN_RESTARTS_MAX + 1) * 33);
    accept_while_tracking_at(1, 4, 0.02, 1e-4, 1000 - 40, SBMS_CONTROLLER_GOAL_MOVED, &a);
    print_message("ee goal, tolerance 1e-4 rad at 0.019 rad/s: %d cycles, %d restarts, then moved\n", a.cycles,
                  a.restarts);
    assert_int_equal(a.restarts, SBMS_CONTROLLER_PLAN_RESTARTS_MAX + 1);
    assert_int_equal(a.plans, 1 + 1 + SBMS_CONTROLLER_PLAN_RESTARTS_MAX);
    accept_while_tracking_at(0, 5, 1.0, 1e-4, 2000 - 40 - 30, SBMS_CONTROLLER_GOAL_ACCEPTED, &a);
    print_message("joint goal near the end of the motion: %d cycles, %d restarts, reference step %.3g rad\n",
                  a.cycles, a.restarts, a.q_des_step);
    assert_true(a.restarts >= 1 && a.restarts <= SBMS_CONTROLLER_PLAN_RESTARTS_MAX);
    assert_true(a.q_des_step == 0.0);
}

/* the reach goal of test_controller_task_ee_goal_reach_table1 (0.2 m in 8 s, attitude
 * held) on a fresh rig whose configuration or model the caller changed; its verdict */
static sbms_controller_goal_status_t reach_verdict(rig_t *r)
{
    assert_int_equal(sbms_controller_init(&r->ctl, &r->model, &r->gains, &r->config), SBMS_OK);
    rig_cycle(r);
    rig_ee_reach_cycles(r, 0.2, 8.0, 1);
    return r->ctl.verdict.status;
}

/* Verifies: SBMS-TSK-007, SBMS-TSK-010, SBMS-TSK-013 */
static void test_controller_ee_goal_verdict_decides_on_each_condition_alone(void **state)
{
    /* the reach goal is accepted with the defaults (its prediction: sigma_min above 1e-3,
     * end error below 1e-3 m, tau peak below 0.8 tau_max, qd below the limits); each
     * condition of finish_ee_goal toggled alone rejects it with its own verdict and counter:
     * sigma_min limit 1 (SINGULAR), reach tolerance 1e-15 m (UNREACHABLE), a base-rotation
     * limit of 0.1 rad below its 0.129 rad (BASE_ROTATION; 1 rad: accepted), a torque margin
     * of 1e-3 (INFEASIBLE), joint speed limits of 1e-3 rad/s (LIMITS) */
    rig_t *r;
    int k;
    (void)state;
    r = rig_new_model("table1", q_reach, 0.0, 0.0);
    assert_int_equal(reach_verdict(r), SBMS_CONTROLLER_GOAL_ACCEPTED);
    print_message("reach goal: sigma_min %.4g, base rotation %.4g rad\n", r->ctl.verdict.radius_min,
                  r->ctl.verdict.base_rot_pred_rad);
    assert_true(r->ctl.ee_pred.sigma_min >= r->config.ee_sigma_min);
    assert_true(r->ctl.ee_pred.err_end_m <= r->config.ee_reach_tol_m && r->ctl.ee_pred.err_end_m > 1e-15);
    assert_true(r->ctl.ee_pred.tau_peak_ratio <= r->config.goal_tau_margin && r->ctl.ee_pred.tau_peak_ratio > 1e-3);
    assert_true(r->ctl.ee_pred.qd_peak_ratio <= 1.0);
    r = rig_new_model("table1", q_reach, 1.0, 0.0);
    assert_int_equal(reach_verdict(r), SBMS_CONTROLLER_GOAL_ACCEPTED);
    assert_int_equal(r->ctl.counters.ee_goals_accepted, 1);
    r = rig_new_model("table1", q_reach, 0.1, 0.0);
    assert_int_equal(reach_verdict(r), SBMS_CONTROLLER_GOAL_BASE_ROTATION);
    assert_int_equal(r->ctl.counters.goals_base_rotation, 1);
    r = rig_new_model("table1", q_reach, 0.0, 0.0);
    r->config.ee_sigma_min = 1.0;
    assert_int_equal(reach_verdict(r), SBMS_CONTROLLER_GOAL_SINGULAR);
    assert_int_equal(r->ctl.counters.goals_singular, 1);
    assert_true((r->out.faults & SBMS_FAULT_SINGULAR) != 0u);
    r = rig_new_model("table1", q_reach, 0.0, 0.0);
    r->config.ee_reach_tol_m = 1e-15;
    assert_int_equal(reach_verdict(r), SBMS_CONTROLLER_GOAL_UNREACHABLE);
    assert_int_equal(r->ctl.counters.goals_unreachable, 1);
    assert_true((r->out.faults & (SBMS_FAULT_SINGULAR | SBMS_FAULT_BASE_ROTATION)) == 0u);
    r = rig_new_model("table1", q_reach, 0.0, 0.0);
    r->config.goal_tau_margin = 1e-3;
    assert_int_equal(reach_verdict(r), SBMS_CONTROLLER_GOAL_INFEASIBLE);
    assert_int_equal(r->ctl.verdict.joint, r->ctl.plan_ee_pred.tau_peak_joint);
    assert_true(r->ctl.verdict.joint >= 0 && r->ctl.verdict.tau_needed_Nm > r->ctl.verdict.tau_allowed_Nm);
    /* never saturated (tau ratio below 1): the 1/T^2 scaling of the peak, T sqrt(r / margin) */
    assert_true(r->ctl.plan_ee_pred.t_saturated_s < 0.0);
    fx_assert_close(r->ctl.verdict.min_duration_s, 8.0 * sqrt(r->ctl.plan_ee_pred.tau_peak_ratio / 1e-3), 1e-12, 0.0,
                    "min duration", 0);
    assert_int_equal(r->ctl.counters.goals_infeasible, 1);
    r = rig_new_model("table1", q_reach, 0.0, 0.0);
    for (k = 0; k < r->model.n; ++k) {
        r->model.joint_qd_max_rad_s[k] = 1e-3;
    }
    assert_int_equal(reach_verdict(r), SBMS_CONTROLLER_GOAL_LIMITS);
    /* the joint of the fastest predicted rate is named (before: -1, none) */
    assert_true(r->ctl.verdict.joint >= 0 && r->ctl.verdict.joint < r->model.n);
    assert_int_equal(r->ctl.verdict.joint, r->ctl.plan_ee_pred.qd_peak_joint);
    assert_int_equal(r->ctl.counters.goals_rejected, 1);
    assert_int_equal(r->ctl.counters.ee_goals_accepted, 0);
}

/* Verifies: SBMS-TSK-007, SBMS-GOAL-005 */
static void test_controller_ee_goal_start_checks_decide_alone(void **state)
{
    /* in FAULT an end-effector goal is rejected IN_FAULT; RNS with the attitude (9 rows)
     * on table1's 6 joints is MALFORMED, RNS for the position alone (6 rows = n) is
     * planned; a state whose base pose is not finite (p_I_b NaN) is invalid: FAULT, the
     * goal IN_FAULT */
    rig_t *r = rig_new_model("table1", q_reach, 0.0, 0.0);
    sbms_controller_meas_t m;
    double quat0[4], p1[3];
    (void)state;
    rig_cycle(r);
    reach_point(r, 0.05, p1, quat0);
    rig_ee_goal(r, p1, quat0, 8.0, 1);
    rig_cycle(r);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_MALFORMED);
    assert_int_equal(r->ctl.counters.plans_started, 0);
    rig_ee_goal(r, p1, NULL, 8.0, 1);
    rig_cycle(r);
    assert_int_equal(r->ctl.counters.plans_started, 1);
    assert_true(r->ctl.verdict.status != SBMS_CONTROLLER_GOAL_MALFORMED);
    print_message("rns, position only, n = rows: %s\n", sbms_controller_goal_status_str(r->ctl.verdict.status));

    r = rig_new_model("table1", q_reach, 0.0, 0.0);
    rig_cycle(r);
    next_held_state(r, &m);
    m.p_I_b[1] = NAN;
    rig_ee_goal(r, p1, NULL, 8.0, 0);
    sbms_controller_update(&r->ctl, &m, m.utime, &r->out);
    /* the state itself is invalid (its base pose is range-checked): FAULT, nothing planned */
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_IN_FAULT);
    assert_int_equal(r->out.mode, SBMS_CONTROLLER_FAULT);
    assert_true((r->out.faults & SBMS_FAULT_NONFINITE_INPUT) != 0u);
    assert_int_equal(r->ctl.counters.states_invalid, 1);

    r = rig_new_model("table1", q_reach, 0.0, 0.0);
    rig_cycle(r);
    next_held_state(r, &m);
    m.q_rad[0] = NAN;
    sbms_controller_update(&r->ctl, &m, m.utime, &r->out);
    assert_int_equal(sbms_plant_step(&r->plant, r->out.tau_Nm), SBMS_OK);   /* the rig's clock */
    assert_int_equal(r->out.mode, SBMS_CONTROLLER_FAULT);
    rig_ee_goal(r, p1, NULL, 8.0, 0);
    rig_cycle(r);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_IN_FAULT);
    assert_int_equal(r->ctl.verdict.seq, r->goal_seq);
    assert_int_equal(r->ctl.counters.plans_started, 0);
}

/* Verifies: SBMS-TSK-011, SBMS-TSK-007 */
static void test_controller_ee_goal_pose_not_finite_at_acceptance_fails_the_plan(void **state)
{
    /* planned over cycles from good states; the state of the cycle that completes the
     * prediction has a NaN base position: the state is invalid (FAULT), the plan is
     * abandoned (IN_FAULT), no task law on a NaN pose */
    rig_t *r = rig_planning(q_reach, 0.0);
    sbms_controller_meas_t m;
    double quat0[4], p1[3];
    int cycles = 0;
    (void)state;
    rig_cycle(r);
    reach_point(r, 0.05, p1, quat0);
    rig_ee_goal(r, p1, NULL, 8.0, 0);
    /* the prediction's steps: ee_pred_steps RK4 steps and the final one, 4 a cycle */
    while (r->ctl.plan_ee_run.i + r->ctl.plan_ee_run.done + SBMS_CONTROLLER_PLAN_STEPS_DEFAULT
           < r->config.ee_pred_steps + 1) {
        rig_cycle(r);
        assert_true(r->out.planning == 1);
        ++cycles;
    }
    next_held_state(r, &m);
    m.p_I_b[0] = NAN;
    sbms_controller_update(&r->ctl, &m, m.utime, &r->out);
    print_message("plan of %d cycles, NaN base position in the last: %s\n", cycles + 1,
                  sbms_controller_goal_status_str(r->ctl.verdict.status));
    assert_true(r->out.planning == 0);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_IN_FAULT);
    assert_int_equal(r->out.mode, SBMS_CONTROLLER_FAULT);
    assert_int_equal(r->ctl.counters.states_invalid, 1);
    assert_int_equal(r->ctl.counters.ee_goals_accepted, 0);
    assert_true(r->out.task == 0);
}

/* Verifies: SBMS-TSK-007, SBMS-SUP-005 */
static void test_controller_ee_motion_on_a_base_pose_that_is_not_finite_faults(void **state)
{
    /* TRACKING with the task law: a state without a base pose gives no measured base
     * rotation (-1); one whose base attitude is NaN is an invalid state: FAULT, zero
     * torque, NONFINITE_INPUT, counted as invalid (the law never sees it) */
    rig_t *r = rig_new_model("table1", q_reach, 0.0, 0.0);
    sbms_controller_meas_t m;
    int k;
    (void)state;
    rig_cycle(r);
    rig_ee_reach_cycles(r, 0.05, 8.0, 100);
    assert_true(r->out.task == 1 && r->out.base_rot_meas_rad >= 0.0);
    next_held_state(r, &m);
    m.have_base_pose = 0;
    sbms_controller_update(&r->ctl, &m, m.utime, &r->out);
    assert_true(r->out.base_rot_meas_rad == -1.0);
    next_held_state(r, &m);
    m.have_base_pose = 1;
    m.quat_I_b[2] = NAN;
    sbms_controller_update(&r->ctl, &m, m.utime, &r->out);
    print_message("task law on a NaN base attitude: mode %s, faults 0x%x\n", sbms_controller_mode_str(r->out.mode),
                  r->out.faults);
    assert_int_equal(r->out.mode, SBMS_CONTROLLER_FAULT);
    assert_int_equal(r->ctl.counters.law_failures, 0);     /* refused before the law */
    assert_int_equal(r->ctl.counters.states_invalid, 1);
    assert_true((r->out.faults & SBMS_FAULT_NONFINITE_INPUT) != 0u);
    assert_true((r->out.faults & SBMS_FAULT_DYNAMICS) == 0u);
    assert_true(r->out.base_rot_meas_rad == -1.0);   /* the attitude error of a NaN quaternion */
    assert_true(r->out.task == 0);
    for (k = 0; k < 6; ++k) {
        assert_true(r->out.tau_Nm[k] == 0.0);
    }
}

/* Verifies: SBMS-TSK-007, SBMS-SUP-009 */
static void test_controller_ee_motion_with_zero_momentum_assumed_flies_the_same(void **state)
{
    /* the plant starts at rest with zero momentum and conserves it, so the base twist the
     * law predicts from q and qd (assume_zero_momentum) is the one measured: the task
     * law's torque is the same to rounding over the first 500 cycles */
    rig_t *r;
    double quat0[4], p1[3], dmax = 0.0, tmax = 0.0;
    double tau[500][6];
    int k, j, pass;
    (void)state;
    for (pass = 0; pass < 2; ++pass) {
        r = rig_new_model("table1", q_reach, 0.0, 0.0);
        if (pass == 1) {
            r->config.assume_zero_momentum = 1;
            assert_int_equal(sbms_controller_init(&r->ctl, &r->model, &r->gains, &r->config), SBMS_OK);
        }
        rig_cycle(r);
        reach_point(r, 0.2, p1, quat0);
        rig_ee_goal(r, p1, quat0, 8.0, 0);
        for (k = 0; k < 500; ++k) {
            rig_cycle(r);
            assert_true(r->out.task == 1);
            for (j = 0; j < 6; ++j) {
                if (pass == 0) {
                    tau[k][j] = r->out.tau_Nm[j];
                } else {
                    dmax = fmax(dmax, fabs(r->out.tau_Nm[j] - tau[k][j]));
                    tmax = fmax(tmax, fabs(tau[k][j]));
                }
            }
        }
    }
    print_message("task law, measured vs zero-momentum twist: max |dtau| %.3g N m (max |tau| %.3g)\n", dmax, tmax);
    assert_true(tmax > 0.1);
    assert_true(dmax <= 1e-9 * tmax);
}

/* Verifies: SBMS-TSK-008 */
static void test_controller_ee_base_rotation_now_of_a_one_step_prediction_is_linear(void **state)
{
    /* ee_pred_steps = 1: the prediction has two samples (start and end of the motion, no
     * settling here), and the base rotation predicted now is the straight line between
     * them: angle[0] + t / T (angle[1] - angle[0]), hand-derived. A 2 mm line in 0.2 s,
     * so that one RK4 step of the prediction (h wn = 2) stays accurate */
    rig_t *r = rig_new_model("table1", q_reach, 0.0, 0.0);
    int k, checked = 0;
    (void)state;
    r->config.ee_pred_steps = 1;
    r->config.ee_settle_s = 0.0;
    r->config.ee_reach_tol_m = 1.0;        /* no settling: the end error is the law's lag */
    assert_int_equal(sbms_controller_init(&r->ctl, &r->model, &r->gains, &r->config), SBMS_OK);
    rig_cycle(r);
    rig_ee_reach_cycles(r, 0.002, 0.2, 1);
    print_message("one-step prediction: %s, base rotation %.4g rad\n",
                  sbms_controller_goal_status_str(r->ctl.verdict.status), r->ctl.verdict.base_rot_pred_rad);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_ACCEPTED);
    for (k = 1; k < 200; ++k) {
        rig_cycle(r);
        if (k % 50 == 0) {
            const double t = (double)(r->out.utime - r->ctl.traj_t0_us) * 1e-6;
            const double a0 = r->ctl.ee_pred_angle[0], a1 = r->ctl.ee_pred_angle[1];
            const double expect = a0 + t / 0.2 * (a1 - a0);
            assert_true(r->out.task == 1);
            fx_assert_close(r->out.base_rot_pred_now_rad, expect, 1e-12, 1e-15, "linear prediction", k);
            ++checked;
        }
    }
    assert_int_equal(checked, 3);
    assert_true(r->ctl.ee_pred_angle[1] > r->ctl.ee_pred_angle[0]);
}

/* Verifies: SBMS-TSK-011 */
static void test_controller_plan_in_lockstep_without_plan_lockstep_is_one_cycle(void **state)
{
    /* lockstep with the default budget but plan_lockstep = 0: no deadline, so the whole
     * plan of a joint goal (64 torque samples, 65 base-rotation steps) in the goal's cycle */
    rig_t *r = rig_new_model("table1", NULL, 0.0, 0.0);
    (void)state;
    r->config.plan_steps_per_cycle = SBMS_CONTROLLER_PLAN_STEPS_DEFAULT;
    assert_int_equal(sbms_controller_init(&r->ctl, &r->model, &r->gains, &r->config), SBMS_OK);
    rig_cycle(r);
    rig_goal(r, small_goal, 4.0);
    rig_cycle(r);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_ACCEPTED);
    assert_true(r->out.planning == 0);
    assert_int_equal(r->out.plan_steps, r->config.goal_samples + r->config.goal_base_rot_steps + 1);
    assert_int_equal(r->out.mode, SBMS_CONTROLLER_TRACKING);
}

/* Verifies: SBMS-TSK-006 */
static void test_controller_task_goal_above_the_radius_limit_is_accepted(void **state)
{
    /* the small goal's smallest radius is above 1e-3: with goal_radius_min = 1e-3 it is
     * accepted (the paper path, 7.7e-3 at its smallest, against 1e-2: singular, above) */
    rig_t *r = rig_new(0.0, 1e-3);
    (void)state;
    rig_cycle(r);
    rig_goal(r, small_goal, 4.0);
    rig_cycle(r);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_ACCEPTED);
    assert_true(r->ctl.verdict.radius_min >= 1e-3);
    assert_int_equal(r->ctl.counters.goals_singular, 0);
}

/* Verifies: SBMS-TSK-011, SBMS-GOAL-003 */
static void test_controller_plan_path_from_the_measured_q_beyond_a_limit_flies_the_planned_one(void **state)
{
    /* the wrist turns towards -0.6 rad at 0.94 rad/s; a goal back to q0 + 2.1227 rad in
     * 4 s has the quintic's peak speed 1.875 |dq| / T = 0.995 of the 1 rad/s limit from
     * the plan's start. While it is planned (33 cycles) the wrist moves 0.03 rad further
     * away, so the path from the q measured at acceptance would peak at 1.010 rad/s: the
     * planned path, checked, is flown instead (its start is the plan's) */
    rig_t *r = rig_planning(q_reach, 0.0);
    double q_a[6], q_b[6], peak;
    int k, j;
    (void)state;
    rig_cycle(r);
    memcpy(q_a, q_reach, sizeof q_a);
    q_a[5] -= 1.0;
    rig_goal(r, q_a, 2.0);
    for (k = 0; k < 200 && (k == 0 || r->out.planning); ++k) {
        rig_cycle(r);
    }
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_ACCEPTED);
    for (k = 0; k < 1000 - 40; ++k) {
        rig_cycle(r);
    }
    memcpy(q_b, r->ctl.meas.q_rad, sizeof q_b);
    q_b[5] += 0.995 * 4.0 / 1.875;
    rig_goal(r, q_b, 4.0);
    k = 0;
    do {
        rig_cycle(r);
        ++k;
    } while (r->out.planning && k < 200);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_ACCEPTED);
    assert_int_equal(r->ctl.counters.plans_restarted, 0);
    peak = 1.875 * fabs(q_b[5] - r->ctl.meas.q_rad[5]) / 4.0;
    print_message("path from the measured q: peak %.4f rad/s (limit 1); planned path flown, start step %.3g rad\n",
                  peak, fabs(r->out.q_des_rad[5] - r->ctl.meas.q_rad[5]));
    assert_true(peak > 1.0);
    assert_memory_equal(&r->ctl.traj, &r->ctl.plan_traj, sizeof r->ctl.traj);
    for (j = 0; j < 6; ++j) {
        assert_true(r->ctl.traj.q_start_rad[j] == r->ctl.plan_q0_rad[j]);
    }
    assert_true(fabs(r->out.q_des_rad[5] - r->ctl.meas.q_rad[5]) > 0.02);
    assert_int_equal(r->out.mode, SBMS_CONTROLLER_TRACKING);
}

/* Verifies: SBMS-TSK-013 */
static void test_controller_ee_goal_too_fast_is_infeasible_with_joint_and_duration(void **state)
{
    /* the reach goal of test_controller_task_ee_goal_reach_table1 (0.2 m, attitude held,
     * accepted in 8 s) in 0.7 s: the line passes no singularity (the same line in 8 s keeps
     * sigma above its floor) but needs more torque than the joints have; the torque is the
     * cause: INFEASIBLE, the joint of the peak, its torque against the allowed, and the
     * duration the 1/T^2 scaling of the feedforward gives, which is then accepted */
    rig_t *r = rig_new_model("table1", q_reach, 0.0, 0.0);
    double quat0[4], p1[3], t_min;
    int j;
    (void)state;
    rig_cycle(r);
    reach_point(r, 0.2, p1, quat0);
    rig_ee_goal(r, p1, quat0, 0.7, 0);
    rig_cycle(r);
    print_message("0.2 m in 0.7 s: verdict %s, joint %d, tau %.4g > %.4g N m, feasible in >= %.4g s; "
                  "prediction: sigma_min %.3g at %.3g s, saturated at %.3g s (sigma %.3g, sigma0 %.3g), "
                  "tau ratio %.3g\n",
                  sbms_controller_goal_status_str(r->ctl.verdict.status), r->ctl.verdict.joint,
                  r->ctl.verdict.tau_needed_Nm, r->ctl.verdict.tau_allowed_Nm, r->ctl.verdict.min_duration_s,
                  r->ctl.plan_ee_pred.sigma_min, r->ctl.plan_ee_pred.t_sigma_min_s, r->ctl.plan_ee_pred.t_saturated_s,
                  r->ctl.plan_ee_pred.sigma_saturated, r->config.ee_sigma0, r->ctl.plan_ee_pred.tau_peak_ratio);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_INFEASIBLE);
    assert_int_equal(r->ctl.counters.goals_infeasible, 1);
    assert_int_equal(r->ctl.counters.goals_singular, 0);
    assert_true((r->out.faults & SBMS_FAULT_SINGULAR) == 0u);
    j = r->ctl.verdict.joint;
    assert_true(j >= 0 && j < r->model.n);
    assert_true(r->ctl.verdict.tau_needed_Nm > r->ctl.verdict.tau_allowed_Nm);
    fx_assert_close(r->ctl.verdict.tau_allowed_Nm, r->config.goal_tau_margin * r->model.joint_tau_max_Nm[j], 1e-15,
                    0.0, "allowed torque", 0);
    t_min = r->ctl.verdict.min_duration_s;
    assert_true(t_min > 0.7 && t_min < 8.0);
    /* the duration it names is a lower bound within 25 %: the same line in 0.9 times it
     * is still infeasible, in 1.25 times it accepted */
    rig_ee_goal(r, p1, quat0, 0.9 * t_min, 0);
    rig_cycle(r);
    print_message("in 0.9 x %.4g s: %s (tau ratio %.3g)\n", t_min, sbms_controller_goal_status_str(r->ctl.verdict.status),
                  r->ctl.plan_ee_pred.tau_peak_ratio);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_INFEASIBLE);
    rig_ee_goal(r, p1, quat0, 1.25 * t_min, 0);
    rig_cycle(r);
    print_message("in 1.25 x %.4g s: %s (tau ratio %.3g)\n", t_min, sbms_controller_goal_status_str(r->ctl.verdict.status),
                  r->ctl.ee_pred.tau_peak_ratio);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_ACCEPTED);
}

/* an end-effector goal to p with the attitude quat (have_quat) in duration_s: its status */
static sbms_status_t try_ee_goal(rig_t *r, const double p[3], const double quat[4], double duration_s)
{
    sbms_controller_ee_goal_t g;
    memset(&g, 0, sizeof g);
    g.seq = ++r->goal_seq;
    memcpy(g.p_I, p, sizeof g.p_I);
    g.have_quat = 1;
    memcpy(g.quat_I, quat, sizeof g.quat_I);
    g.duration_s = duration_s;
    return sbms_controller_set_ee_goal(&r->ctl, &g);
}

/* Verifies: SBMS-TSK-014 */
static void test_controller_goal_numbers_are_range_checked(void **state)
{
    /* from the pose the arm is in: the attitude scaled to 1e200 (its norm^2 overflows) is
     * BAD_QUAT and raises no floating-point exception; one off unit by 5e-7 (within
     * SBMS_CONTROLLER_QUAT_NORM_TOL) is taken (and flies normalized), by 1e-3 BAD_QUAT; a
     * finite position of 1e300 m or beyond state_max_abs, and a duration beyond
     * SBMS_CONTROLLER_GOAL_DURATION_MAX_S or below _MIN_S, are OUT_OF_RANGE, for joint
     * goals too */
    rig_t *r = rig_new_model("table1", q_reach, 0.0, 0.0);
    double quat0[4], p1[3], q[4], far[3];
    sbms_controller_goal_t jg;
    int k;
    (void)state;
    rig_cycle(r);
    reach_point(r, 0.05, p1, quat0);
    for (k = 0; k < 4; ++k) {
        q[k] = quat0[k] * 1e200;
    }
    feclearexcept(FE_ALL_EXCEPT);
    assert_int_equal(try_ee_goal(r, p1, q, 8.0), SBMS_E_ARG);
    assert_int_equal(fetestexcept(FE_OVERFLOW | FE_INVALID | FE_DIVBYZERO), 0);
    assert_string_equal(sbms_controller_goal_status_str(r->ctl.verdict.status), "bad-quaternion");
    for (k = 0; k < 4; ++k) {
        q[k] = quat0[k] * (1.0 + 1e-3);
    }
    assert_int_equal(try_ee_goal(r, p1, q, 8.0), SBMS_E_ARG);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_BAD_QUAT);
    memcpy(far, p1, sizeof far);
    far[0] = 1e300;
    assert_int_equal(try_ee_goal(r, far, quat0, 8.0), SBMS_E_ARG);
    assert_string_equal(sbms_controller_goal_status_str(r->ctl.verdict.status), "out-of-range");
    far[0] = 1.001 * r->config.state_max_abs;
    assert_int_equal(try_ee_goal(r, far, quat0, 8.0), SBMS_E_ARG);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_OUT_OF_RANGE);
    assert_int_equal(try_ee_goal(r, p1, quat0, 1.001 * SBMS_CONTROLLER_GOAL_DURATION_MAX_S), SBMS_E_ARG);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_OUT_OF_RANGE);
    memset(&jg, 0, sizeof jg);
    jg.seq = ++r->goal_seq;
    jg.n = 6;
    memcpy(jg.q_goal_rad, q_reach, sizeof(double) * 6);
    jg.duration_s = 1e9;
    assert_int_equal(sbms_controller_set_goal(&r->ctl, &jg), SBMS_E_ARG);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_OUT_OF_RANGE);
    jg.seq = ++r->goal_seq;
    jg.duration_s = 8.0;
    jg.q_goal_rad[2] = 1e300;
    assert_int_equal(sbms_controller_set_goal(&r->ctl, &jg), SBMS_E_ARG);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_OUT_OF_RANGE);
    assert_int_equal(r->ctl.counters.plans_started, 0);
    /* a positive duration far below any motion's (before: the joint plan's 1/T^3 raised
     * FE_INVALID, a trap under --fp-traps on): OUT_OF_RANGE on arrival, either kind */
    feclearexcept(FE_ALL_EXCEPT);
    jg.seq = ++r->goal_seq;
    jg.q_goal_rad[2] = q_reach[2];
    jg.duration_s = 1e-300;
    assert_int_equal(sbms_controller_set_goal(&r->ctl, &jg), SBMS_E_ARG);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_OUT_OF_RANGE);
    assert_int_equal(try_ee_goal(r, p1, quat0, 0.999 * SBMS_CONTROLLER_GOAL_DURATION_MIN_S), SBMS_E_ARG);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_OUT_OF_RANGE);
    rig_cycle(r);
    assert_int_equal(fetestexcept(FE_OVERFLOW | FE_INVALID | FE_DIVBYZERO), 0);
    assert_int_equal(r->ctl.counters.plans_started, 0);
    /* within the tolerance: taken and flown to the normalized attitude */
    for (k = 0; k < 4; ++k) {
        q[k] = quat0[k] * (1.0 + 5e-7);
    }
    assert_int_equal(try_ee_goal(r, p1, q, 8.0), SBMS_OK);
    rig_cycle(r);
    assert_int_equal(r->ctl.verdict.status, SBMS_CONTROLLER_GOAL_ACCEPTED);
    while (sbms_plant_time_s(&r->plant) < 10.0) {
        rig_cycle(r);
    }
    print_message("goal attitude off unit by 5e-7: attitude error at the end %.3g rad, position %.3g m\n",
                  r->out.ee_att_err_rad, r->out.ee_err_m);
    assert_true(r->out.ee_att_err_rad <= 1e-6 && r->out.ee_err_m <= 1e-6);
}

/* Verifies: SBMS-SUP-012 */
static void test_controller_state_base_pose_is_range_checked(void **state)
{
    /* during end-effector tracking: one state with p_I_b = 1e300 m, one with p_I_b beyond
     * state_max_abs, one with quat_I_b = [1e200, 0, 0, 0] (not identity), one off unit by
     * 1e-3: each invalid (NONFINITE_INPUT, counted), FAULT with zero torque, no floating-point
     * exception; a base attitude off unit by 5e-7 is valid */
    static const double bad_p[2] = {1e300, 1001.0};
    rig_t *r;
    sbms_controller_meas_t m;
    int k, pass, j;
    (void)state;
    for (pass = 0; pass < 4; ++pass) {
        r = rig_new_model("table1", q_reach, 0.0, 0.0);
        rig_cycle(r);
        rig_ee_reach_cycles(r, 0.05, 8.0, 100);
        assert_true(r->out.task == 1);
        next_held_state(r, &m);
        if (pass < 2) {
            m.p_I_b[1] = bad_p[pass];
        } else {
            m.quat_I_b[0] = pass == 2 ? 1e200 : m.quat_I_b[0] * (1.0 + 1e-3);
            m.quat_I_b[1] = pass == 2 ? 0.0 : m.quat_I_b[1] * (1.0 + 1e-3);
            m.quat_I_b[2] = pass == 2 ? 0.0 : m.quat_I_b[2] * (1.0 + 1e-3);
            m.quat_I_b[3] = pass == 2 ? 0.0 : m.quat_I_b[3] * (1.0 + 1e-3);
        }
        feclearexcept(FE_ALL_EXCEPT);
        assert_int_equal(sbms_controller_take_state(&r->ctl, &m), SBMS_CONTROLLER_STATE_INVALID);
        sbms_controller_update(&r->ctl, NULL, m.utime, &r->out);
        assert_int_equal(fetestexcept(FE_OVERFLOW | FE_INVALID | FE_DIVBYZERO), 0);
        print_message("state pass %d: mode %s, faults 0x%x, invalid %lld\n", pass,
                      sbms_controller_mode_str(r->out.mode), r->out.faults,
                      (long long)r->ctl.counters.states_invalid);
        assert_int_equal(r->ctl.counters.states_invalid, 1);
        assert_true((r->out.faults & SBMS_FAULT_NONFINITE_INPUT) != 0u);
        assert_int_equal(r->out.mode, SBMS_CONTROLLER_FAULT);
        for (j = 0; j < 6; ++j) {
            assert_true(r->out.tau_Nm[j] == 0.0);
        }
    }
    r = rig_new_model("table1", q_reach, 0.0, 0.0);
    rig_cycle(r);
    next_held_state(r, &m);
    for (k = 0; k < 4; ++k) {
        m.quat_I_b[k] *= 1.0 + 5e-7;
    }
    assert_int_equal(sbms_controller_take_state(&r->ctl, &m), SBMS_CONTROLLER_STATE_ACCEPTED);
    assert_int_equal(r->ctl.counters.states_invalid, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_controller_task_goal_beyond_base_rotation_limit_is_rejected),
        cmocka_unit_test(test_controller_task_paper_goal_within_a_wider_limit_flies_as_predicted),
        cmocka_unit_test(test_controller_task_goal_through_a_small_radius_is_rejected_as_singular),
        cmocka_unit_test(test_controller_task_ee_goal_reach_table1),
        cmocka_unit_test(test_controller_task_ee_goals_rejected_with_reasons),
        cmocka_unit_test(test_controller_task_ee_goal_through_a_singularity_is_rejected),
        cmocka_unit_test(test_controller_ee_goal_verdict_near_the_singularity_floor_is_the_same_on_a_scaled_arm),
        cmocka_unit_test(test_controller_task_ee_goal_without_base_pose_is_rejected),
        cmocka_unit_test(test_controller_task_ee_goal_rns_arm7),
        cmocka_unit_test(test_controller_plan_ee_goal_work_per_cycle_is_bounded_and_prediction_exact),
        cmocka_unit_test(test_controller_plan_joint_goal_over_cycles_predicts_as_one_shot),
        cmocka_unit_test(test_controller_plan_newer_goal_replaces_the_plan),
        cmocka_unit_test(test_controller_plan_fault_abandons_the_plan),
        cmocka_unit_test(test_controller_plan_rejected_goal_leaves_the_motion_going),
        cmocka_unit_test(test_controller_plan_goal_accepted_while_tracking_starts_at_the_measured_q),
        cmocka_unit_test(test_controller_plan_restarts_while_q_moves_then_moved),
        cmocka_unit_test(test_controller_ee_goal_verdict_decides_on_each_condition_alone),
        cmocka_unit_test(test_controller_ee_goal_start_checks_decide_alone),
        cmocka_unit_test(test_controller_ee_goal_pose_not_finite_at_acceptance_fails_the_plan),
        cmocka_unit_test(test_controller_ee_motion_on_a_base_pose_that_is_not_finite_faults),
        cmocka_unit_test(test_controller_ee_motion_with_zero_momentum_assumed_flies_the_same),
        cmocka_unit_test(test_controller_ee_base_rotation_now_of_a_one_step_prediction_is_linear),
        cmocka_unit_test(test_controller_plan_in_lockstep_without_plan_lockstep_is_one_cycle),
        cmocka_unit_test(test_controller_task_goal_above_the_radius_limit_is_accepted),
        cmocka_unit_test(test_controller_plan_path_from_the_measured_q_beyond_a_limit_flies_the_planned_one),
        cmocka_unit_test(test_controller_ee_goal_too_fast_is_infeasible_with_joint_and_duration),
        cmocka_unit_test(test_controller_goal_numbers_are_range_checked),
        cmocka_unit_test(test_controller_state_base_pose_is_range_checked),
    };
    return cmocka_run_group_tests_name("controller_task", tests, NULL, NULL);
}
