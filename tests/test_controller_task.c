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

static rig_t *rig_new(double base_rot_max_rad, double radius_min)
{
    static rig_t r;
    sbms_plant_state_t s;
    fx_junk(&r, sizeof r);
    fx_load_model("table1", &r.model);
    assert_int_equal(sbms_ctrl_gains_default(&r.gains, &r.model, 20.0, 50.0), SBMS_OK);
    assert_int_equal(sbms_controller_config_default(&r.config, PERIOD_US), SBMS_OK);
    assert_true(r.config.goal_base_rot_max_rad == 0.0 && r.config.goal_radius_min == 0.0);
    r.config.lockstep = 1;
    r.config.goal_base_rot_max_rad = base_rot_max_rad;
    r.config.goal_radius_min = radius_min;
    assert_int_equal(sbms_controller_init(&r.ctl, &r.model, &r.gains, &r.config), SBMS_OK);
    assert_int_equal(sbms_plant_init(&r.plant, &r.model, NULL), SBMS_OK);
    sbms_plant_state_rest(&s);
    s.quat_I_b[0] = 0.9; s.quat_I_b[1] = 0.3; s.quat_I_b[2] = -0.2; s.quat_I_b[3] = 0.1;
    assert_int_equal(sbms_plant_set_state(&r.plant, &s), SBMS_OK);
    r.seq = 0;
    r.goal_seq = 0;
    return &r;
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

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_controller_task_goal_beyond_base_rotation_limit_is_rejected),
        cmocka_unit_test(test_controller_task_paper_goal_within_a_wider_limit_flies_as_predicted),
        cmocka_unit_test(test_controller_task_goal_through_a_small_radius_is_rejected_as_singular),
    };
    return cmocka_run_group_tests_name("controller_task", tests, NULL, NULL);
}
