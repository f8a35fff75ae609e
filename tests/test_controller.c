/*
 * test_controller.c - the controller object (firmware/app/controller.h): init and
 * self-test, supervisor mode transitions, the watchdog (stale and missing states),
 * recovery from FAULT, goal checks, and the output contract of every cycle.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <string.h>

#include "controller.h"
#include "plant.h"
#include "support/fixtures.h"

#define PERIOD_US 1000

static const double paper_goal[6] = {0.3, 0.2, 0.1, 0.6, 0.5, 0.4};

typedef struct {
    sbms_model_t model;
    sbms_ctrl_gains_t gains;
    sbms_controller_config_t config;
    sbms_controller_t ctl;
    sbms_controller_meas_t meas;
    sbms_controller_output_t out;
    int64_t now_us;
} fixture_t;

static int setup(void **state)
{
    static fixture_t fx;
    fx_junk(&fx, sizeof fx);
    fx_load_model("table1", &fx.model);
    assert_int_equal(sbms_ctrl_gains_default(&fx.gains, &fx.model, 20.0, 50.0), SBMS_OK);
    assert_int_equal(sbms_controller_config_default(&fx.config, PERIOD_US), SBMS_OK);
    fx.config.plan_steps_per_cycle = 0;   /* these tests give the verdict in the cycle of the goal (test_controller_plan.c: over cycles) */
    assert_int_equal(sbms_controller_init(&fx.ctl, &fx.model, &fx.gains, &fx.config), SBMS_OK);
    memset(&fx.meas, 0, sizeof fx.meas);
    fx.meas.n = 6;
    fx.meas.seq = 0;
    fx.now_us = 0;
    *state = &fx;
    return 0;
}

/* the output contract of every cycle: n, finite torque within limits, consistent mode */
static void assert_output_contract(const fixture_t *f)
{
    int j;
    assert_int_equal(f->out.n, 6);
    for (j = 0; j < 6; ++j) {
        assert_true(isfinite(f->out.tau_Nm[j]));
        assert_true(fabs(f->out.tau_Nm[j]) <= f->gains.tau_max_Nm[j]);
        assert_true(isfinite(f->out.q_des_rad[j]) && isfinite(f->out.qd_des_rad_s[j])
                    && isfinite(f->out.qdd_des_rad_s2[j]));
    }
    assert_int_equal(f->out.mode, f->ctl.mode);
    if (f->out.mode == SBMS_CONTROLLER_FAULT) {
        for (j = 0; j < 6; ++j) {
            assert_true(f->out.tau_Nm[j] == 0.0);
        }
    }
    assert_int_equal(f->ctl.counters.guard_trips, 0);
}

/* The measured state of these tests does not move (the arm is a fixture), so a long
 * motion saturates the law and would abort it; tests of the reference turn the abort off
 * (the abort has tests of its own). */
static void no_abort(fixture_t *f)
{
    f->config.abort_saturated_cycles = 1000000000;
    assert_int_equal(sbms_controller_init(&f->ctl, &f->model, &f->gains, &f->config), SBMS_OK);
}

/* one cycle with a new state received now (seq + 1), then the contract */
static void cycle_fresh(fixture_t *f)
{
    f->meas.seq++;
    f->meas.utime = f->now_us;
    f->meas.rx_utime = f->now_us;
    sbms_controller_update(&f->ctl, &f->meas, f->now_us, &f->out);
    assert_output_contract(f);
    f->now_us += PERIOD_US;
}

/* one cycle in which no new state arrived (the old one is offered again) */
static void cycle_repeat(fixture_t *f)
{
    sbms_controller_update(&f->ctl, &f->meas, f->now_us, &f->out);
    assert_output_contract(f);
    f->now_us += PERIOD_US;
}

/* a goal with a new seq each time (goals are idempotent per seq) */
static void set_goal(fixture_t *f, const double *q_goal, double duration_s, sbms_status_t expect)
{
    static int64_t seq = 0;
    sbms_controller_goal_t g;
    int j;
    memset(&g, 0, sizeof g);
    g.seq = ++seq;
    g.n = 6;
    for (j = 0; j < 6; ++j) {
        g.q_goal_rad[j] = q_goal[j];
    }
    g.duration_s = duration_s;
    assert_int_equal(sbms_controller_set_goal(&f->ctl, &g), expect);
}

/* Verifies: SBMS-SUP-001 */
static void test_controller_init_rejects_bad_config_and_self_test_passes(void **state)
{
    fixture_t *f = *state;
    sbms_controller_config_t bad = f->config;
    sbms_ctrl_gains_t g = f->gains;
    sbms_controller_t other;

    assert_int_equal(sbms_controller_self_test(&f->ctl), SBMS_OK);
    assert_int_equal(f->ctl.mode, SBMS_CONTROLLER_IDLE);
    assert_int_equal(f->ctl.counters.cycles, 0);

    assert_int_equal(sbms_controller_init(NULL, &f->model, &f->gains, NULL), SBMS_E_ARG);
    assert_int_equal(sbms_controller_init(&other, &f->model, NULL, NULL), SBMS_E_ARG);
    bad.stale_limit_us = PERIOD_US / 2;
    assert_int_equal(sbms_controller_init(&other, &f->model, &f->gains, &bad), SBMS_E_ARG);
    bad = f->config;
    bad.no_state_limit_us = bad.stale_limit_us - 1;
    assert_int_equal(sbms_controller_init(&other, &f->model, &f->gains, &bad), SBMS_E_ARG);
    bad = f->config;
    bad.recover_count = 0;
    assert_int_equal(sbms_controller_init(&other, &f->model, &f->gains, &bad), SBMS_E_ARG);
    g.tau_max_Nm[2] = 0.0;
    assert_int_equal(sbms_controller_init(&other, &f->model, &g, NULL), SBMS_E_ARG);
    assert_int_equal(sbms_controller_config_default(&bad, 0), SBMS_E_ARG);
}

/* Verifies: SBMS-SUP-003 */
static void test_controller_idle_without_state_gives_zero_torque_and_no_state(void **state)
{
    fixture_t *f = *state;
    int k, j;

    for (k = 0; k < 100; ++k) {
        sbms_controller_update(&f->ctl, NULL, f->now_us, &f->out);
        assert_output_contract(f);
        f->now_us += PERIOD_US;

        assert_int_equal(f->out.mode, SBMS_CONTROLLER_IDLE);   /* the watchdog is not armed yet */
        assert_true((f->out.faults & SBMS_FAULT_NO_STATE) != 0u);
        assert_int_equal(f->out.state_seq, -1);
        assert_int_equal(f->out.seq, k);
        for (j = 0; j < 6; ++j) {
            assert_true(f->out.tau_Nm[j] == 0.0);
        }
    }
}

/* Verifies: SBMS-SUP-002 */
static void test_controller_idle_with_state_is_passive(void **state)
{
    fixture_t *f = *state;
    int j;
    f->meas.q_rad[1] = 0.2;
    f->meas.qd_rad_s[1] = 0.01;

    cycle_fresh(f);

    assert_int_equal(f->out.mode, SBMS_CONTROLLER_IDLE);
    assert_int_equal(f->out.faults, 0);
    assert_int_equal(f->out.state_seq, f->meas.seq);
    for (j = 0; j < 6; ++j) {
        assert_true(f->out.tau_Nm[j] == 0.0);
    }
}

/* Verifies: SBMS-SUP-002 */
static void test_controller_idle_hold_regulates_at_first_measured_q(void **state)
{
    fixture_t *f = *state;
    f->config.idle_hold = 1;
    assert_int_equal(sbms_controller_init(&f->ctl, &f->model, &f->gains, &f->config), SBMS_OK);
    f->meas.q_rad[2] = 0.1;
    cycle_fresh(f);
    fx_assert_close(f->out.q_des_rad[2], 0.1, 0.0, 0.0, "hold set point", 2);

    /* the arm drifted: the law pulls it back to the first q */
    f->meas.q_rad[2] = 0.15;
    cycle_fresh(f);

    assert_int_equal(f->out.mode, SBMS_CONTROLLER_IDLE);
    fx_assert_close(f->out.q_des_rad[2], 0.1, 0.0, 0.0, "hold set point", 2);
    fx_assert_close(f->out.q_err_rad[2], -0.05, 1e-15, 1e-15, "q error", 2);
    assert_true(fabs(f->out.tau_Nm[2]) > 0.0);
}

/* Verifies: SBMS-GOAL-005, SBMS-SUP-004 */
static void test_controller_goal_before_first_state_waits_then_tracks_from_measured_q(void **state)
{
    fixture_t *f = *state;
    int j;
    set_goal(f, paper_goal, 10.0, SBMS_OK);
    sbms_controller_update(&f->ctl, NULL, f->now_us, &f->out);
    assert_int_equal(f->out.mode, SBMS_CONTROLLER_IDLE);
    f->now_us += PERIOD_US;
    f->meas.q_rad[0] = 0.05;                 /* not at zero: the plan starts here */

    cycle_fresh(f);

    assert_int_equal(f->out.mode, SBMS_CONTROLLER_TRACKING);
    assert_int_equal(f->ctl.counters.goals_accepted, 1);
    for (j = 0; j < 6; ++j) {
        fx_assert_close(f->out.q_des_rad[j], f->meas.q_rad[j], 0.0, 0.0, "q_des at start", j);
        fx_assert_close(f->out.qd_des_rad_s[j], 0.0, 0.0, 0.0, "qd_des at start", j);
        fx_assert_close(f->ctl.traj.q_goal_rad[j], paper_goal[j], 0.0, 0.0, "planned goal", j);
    }
}

/* Verifies: SBMS-SUP-004 */
static void test_controller_tracking_becomes_hold_at_goal_when_done(void **state)
{
    fixture_t *f = *state;
    int k, j;
    no_abort(f);
    cycle_fresh(f);
    set_goal(f, paper_goal, 3.0, SBMS_OK);   /* 2.5 s is the shortest the torque margin allows */

    for (k = 0; k < 3000; ++k) {             /* t = 0 .. 2.999 s */
        cycle_fresh(f);
        assert_int_equal(f->out.mode, SBMS_CONTROLLER_TRACKING);
    }
    cycle_fresh(f);                          /* t = 3 s: done */

    assert_int_equal(f->out.mode, SBMS_CONTROLLER_HOLD);
    for (j = 0; j < 6; ++j) {
        fx_assert_close(f->out.q_des_rad[j], paper_goal[j], 0.0, 0.0, "hold at goal", j);
        fx_assert_close(f->out.qd_des_rad_s[j], 0.0, 0.0, 0.0, "qd_des in hold", j);
    }
}

/* the quintic of traj.h written out by hand, for the expected values: x = t/T in [0, 1],
 * q = q0 + (q1 - q0) s(x), s = 10 x^3 - 15 x^4 + 6 x^5, s' = 30 x^2 - 60 x^3 + 30 x^4,
 * s'' = 60 x - 180 x^2 + 120 x^3; qd = (q1 - q0) s'/T, qdd = (q1 - q0) s''/T^2 */
static void quintic_by_hand(double q0, double q1, double T, double t, double *q, double *qd, double *qdd)
{
    const double x = t / T, x2 = x * x, x3 = x2 * x;
    const double d = q1 - q0;
    *q = q0 + d * (10.0 * x3 - 15.0 * x3 * x + 6.0 * x3 * x2);
    *qd = d * (30.0 * x2 - 60.0 * x3 + 30.0 * x2 * x2) / T;
    *qdd = d * (60.0 * x - 180.0 * x2 + 120.0 * x3) / (T * T);
}

/* Verifies: SBMS-SUP-004, SBMS-TRJ-001 */
static void test_controller_mid_trajectory_reference_follows_quintic(void **state)
{
    /* planned from the measured q of the accepting cycle; at 2.5 s of 10 s (x = 1/4):
     * s = 53/512, s'/T = 27/256 1/s, s''/T^2 = 9/160 1/s^2 */
    fixture_t *f = *state;
    static const double q_start[6] = {0.05, -0.1, 0.0, 0.2, -0.05, 0.1};
    double q, qd, qdd;
    int k, j;
    no_abort(f);
    for (j = 0; j < 6; ++j) {
        f->meas.q_rad[j] = q_start[j];
    }
    cycle_fresh(f);
    set_goal(f, paper_goal, 10.0, SBMS_OK);
    for (k = 0; k <= 2500; ++k) {            /* accepted at k = 0, reference at 2.5 s at k = 2500 */
        cycle_fresh(f);
    }
    assert_int_equal(f->out.mode, SBMS_CONTROLLER_TRACKING);
    for (j = 0; j < 6; ++j) {
        quintic_by_hand(q_start[j], paper_goal[j], 10.0, 2.5, &q, &qd, &qdd);
        fx_assert_close(f->out.q_des_rad[j], q, 1e-14, 1e-15, "q_des", j);
        fx_assert_close(f->out.qd_des_rad_s[j], qd, 1e-14, 1e-15, "qd_des", j);
        fx_assert_close(f->out.qdd_des_rad_s2[j], qdd, 1e-14, 1e-15, "qdd_des", j);
    }
}

/* Verifies: SBMS-WDG-001, SBMS-STR-004 */
static void test_controller_repeated_state_is_flagged_stale_then_faults(void **state)
{
    /* within 3 periods: the old state is reused and flagged; beyond: FAULT, zero torque */
    fixture_t *f = *state;
    int j;
    cycle_fresh(f);
    set_goal(f, paper_goal, 10.0, SBMS_OK);
    cycle_fresh(f);                          /* tracking, state at t0 */
    assert_int_equal(f->out.mode, SBMS_CONTROLLER_TRACKING);

    cycle_repeat(f);                         /* age 1 ms */
    assert_int_equal(f->out.mode, SBMS_CONTROLLER_TRACKING);
    assert_true((f->out.faults & SBMS_FAULT_STALE_STATE) != 0u);
    assert_int_equal(f->out.fresh, 0);
    assert_int_equal(f->out.state_seq, f->meas.seq);
    cycle_repeat(f);                         /* 2 ms */
    cycle_repeat(f);                         /* 3 ms: at the limit, still allowed */
    assert_int_equal(f->out.mode, SBMS_CONTROLLER_TRACKING);
    assert_int_equal(f->ctl.counters.states_stale, 3);

    cycle_repeat(f);                         /* 4 ms: too old */

    assert_int_equal(f->out.mode, SBMS_CONTROLLER_FAULT);
    assert_true((f->out.faults & SBMS_FAULT_STALE_STATE) != 0u);
    assert_true((f->out.faults & SBMS_FAULT_NO_STATE) == 0u);
    assert_int_equal(f->ctl.counters.fault_entries, 1);
    for (j = 0; j < 6; ++j) {
        assert_true(f->out.tau_Nm[j] == 0.0);
    }
}

/* Verifies: SBMS-WDG-002 */
static void test_controller_no_state_for_50ms_raises_no_state(void **state)
{
    fixture_t *f = *state;
    int k;
    cycle_fresh(f);
    for (k = 0; k < 50; ++k) {               /* ages 1..50 ms */
        cycle_repeat(f);
        assert_true((f->out.faults & SBMS_FAULT_NO_STATE) == 0u);
    }
    sbms_controller_update(&f->ctl, NULL, f->now_us, &f->out);   /* 51 ms, nothing offered */

    assert_int_equal(f->out.mode, SBMS_CONTROLLER_FAULT);
    assert_true((f->out.faults & SBMS_FAULT_NO_STATE) != 0u);
    assert_int_equal(f->ctl.counters.fault_entries, 1);
}

/* Verifies: SBMS-SUP-005, SBMS-SUP-006 */
static void test_controller_nonfinite_state_faults_and_recovers_to_hold_at_measured_q(void **state)
{
    fixture_t *f = *state;
    const int K = f->config.recover_count;
    int k, j;
    cycle_fresh(f);
    set_goal(f, paper_goal, 10.0, SBMS_OK);
    for (k = 0; k < 100; ++k) {
        cycle_fresh(f);
    }
    f->meas.qd_rad_s[3] = NAN;
    cycle_fresh(f);
    assert_int_equal(f->out.mode, SBMS_CONTROLLER_FAULT);
    assert_true((f->out.faults & SBMS_FAULT_NONFINITE_INPUT) != 0u);
    assert_int_equal(f->ctl.counters.states_invalid, 1);

    f->meas.qd_rad_s[3] = 0.0;
    f->meas.q_rad[3] = 0.01;
    for (k = 0; k < K - 1; ++k) {            /* K - 1 good states: not yet */
        cycle_fresh(f);
        assert_int_equal(f->out.mode, SBMS_CONTROLLER_FAULT);
    }
    f->meas.q_rad[3] = 0.02;
    cycle_fresh(f);                          /* the K-th */

    assert_int_equal(f->out.mode, SBMS_CONTROLLER_HOLD);
    assert_int_equal(f->ctl.counters.recoveries, 1);
    for (j = 0; j < 6; ++j) {
        fx_assert_close(f->out.q_des_rad[j], f->meas.q_rad[j], 0.0, 0.0, "hold at measured q", j);
    }
}

/* Verifies: SBMS-SUP-006 */
static void test_controller_bad_state_in_recovery_restarts_the_count(void **state)
{
    fixture_t *f = *state;
    const int K = f->config.recover_count;
    int k;
    cycle_fresh(f);
    f->meas.n = 5;                           /* size mismatch */
    cycle_fresh(f);
    assert_int_equal(f->out.mode, SBMS_CONTROLLER_FAULT);
    assert_true((f->out.faults & SBMS_FAULT_SIZE) != 0u);
    f->meas.n = 6;
    for (k = 0; k < K - 1; ++k) {
        cycle_fresh(f);
    }
    f->meas.q_rad[0] = INFINITY;
    cycle_fresh(f);                          /* breaks the streak */
    f->meas.q_rad[0] = 0.0;
    for (k = 0; k < K - 1; ++k) {
        cycle_fresh(f);
        assert_int_equal(f->out.mode, SBMS_CONTROLLER_FAULT);
    }
    cycle_fresh(f);
    assert_int_equal(f->out.mode, SBMS_CONTROLLER_HOLD);
}

/* Verifies: SBMS-GOAL-003, SBMS-GOAL-001 */
static void test_controller_goal_outside_limits_is_rejected_and_latched(void **state)
{
    fixture_t *f = *state;
    double too_far[6] = {0.3, 0.2, 0.1, 0.6, 0.5, 0.4};
    too_far[1] = f->model.joint_q_max_rad[1] + 0.5;
    cycle_fresh(f);
    set_goal(f, paper_goal, 10.0, SBMS_OK);
    cycle_fresh(f);
    assert_int_equal(f->out.mode, SBMS_CONTROLLER_TRACKING);

    set_goal(f, too_far, 10.0, SBMS_OK);     /* queued; checked against limits next cycle */
    cycle_fresh(f);

    assert_int_equal(f->out.mode, SBMS_CONTROLLER_TRACKING);  /* the old motion goes on */
    assert_true((f->out.faults & SBMS_FAULT_BAD_GOAL) != 0u);
    fx_assert_close(f->ctl.traj.q_goal_rad[1], paper_goal[1], 0.0, 0.0, "goal kept", 1);
    cycle_fresh(f);
    assert_true((f->out.faults & SBMS_FAULT_BAD_GOAL) != 0u);  /* latched */

    set_goal(f, paper_goal, 0.1, SBMS_OK);   /* too fast: 0.6 rad in 0.1 s > 1 rad/s */
    cycle_fresh(f);
    assert_int_equal(f->ctl.counters.goals_rejected, 2);

    set_goal(f, paper_goal, 20.0, SBMS_OK);  /* a good goal clears it */
    cycle_fresh(f);
    assert_true((f->out.faults & SBMS_FAULT_BAD_GOAL) == 0u);
    assert_int_equal(f->ctl.counters.goals_accepted, 2);
}

/* Verifies: SBMS-GOAL-001 */
static void test_controller_malformed_goals_are_rejected_at_once(void **state)
{
    fixture_t *f = *state;
    sbms_controller_goal_t g;
    double nan_goal[6] = {0.3, 0.2, 0.1, 0.6, 0.5, 0.4};
    nan_goal[5] = NAN;
    cycle_fresh(f);

    set_goal(f, paper_goal, 0.0, SBMS_E_ARG);
    set_goal(f, paper_goal, -3.0, SBMS_E_ARG);
    set_goal(f, paper_goal, INFINITY, SBMS_E_NONFINITE);
    set_goal(f, nan_goal, 10.0, SBMS_E_NONFINITE);
    memset(&g, 0, sizeof g);
    g.n = 7;
    g.duration_s = 1.0;
    assert_int_equal(sbms_controller_set_goal(&f->ctl, &g), SBMS_E_SIZE);
    assert_int_equal(sbms_controller_set_goal(&f->ctl, NULL), SBMS_E_ARG);
    cycle_fresh(f);

    assert_int_equal(f->out.mode, SBMS_CONTROLLER_IDLE);
    assert_true((f->out.faults & SBMS_FAULT_BAD_GOAL) != 0u);
    assert_int_equal(f->ctl.counters.goals_rejected, 6);
    assert_int_equal(f->ctl.counters.goals_accepted, 0);
}

/* Verifies: SBMS-GOAL-005 */
static void test_controller_goal_in_fault_is_rejected(void **state)
{
    fixture_t *f = *state;
    cycle_fresh(f);
    f->meas.q_rad[0] = NAN;
    cycle_fresh(f);
    assert_int_equal(f->out.mode, SBMS_CONTROLLER_FAULT);

    set_goal(f, paper_goal, 10.0, SBMS_OK);
    cycle_fresh(f);                          /* still the bad state's successor: NaN again */

    assert_int_equal(f->out.mode, SBMS_CONTROLLER_FAULT);
    assert_true((f->out.faults & SBMS_FAULT_BAD_GOAL) != 0u);
    assert_int_equal(f->ctl.goal_pending, 0);
}

/* Verifies: SBMS-STR-001 */
static void test_controller_old_state_out_of_order_is_ignored(void **state)
{
    fixture_t *f = *state;
    cycle_fresh(f);
    cycle_fresh(f);
    f->meas.seq -= 1;
    f->meas.q_rad[0] = 1.0;                  /* an older message must not overwrite */
    f->meas.rx_utime = f->now_us;
    sbms_controller_update(&f->ctl, &f->meas, f->now_us, &f->out);

    assert_int_equal(f->out.fresh, 0);
    assert_int_equal(f->ctl.counters.states_out_of_order, 1);
    fx_assert_close(f->ctl.meas.q_rad[0], 0.0, 0.0, 0.0, "kept state", 0);
}

/* the joint torque that gives the joint accelerations qdd in the plant (sim/plant.h: its
 * own articulated-body dynamics, no code shared with the core) at (q, qd, base twist): the
 * plant's forward dynamics qdd(tau) = A tau + b is affine in tau, so b = qdd(0), column j
 * of A = qdd(e_j) - b, and tau solves A tau = qdd - b (Gaussian elimination with partial
 * pivoting); n = 6 */
static void plant_torque_for_accel(sbms_plant_t *plant, const double *q, const double *qd, const double *twist,
                                   const double *qdd, double *tau)
{
    double a[6][7], b[6], e[6];
    int i, j, k;
    memset(e, 0, sizeof e);
    assert_int_equal(sbms_plant_aba(&plant->params, q, qd, twist, e, &plant->aba), SBMS_OK);
    memcpy(b, plant->aba.qdd, sizeof b);
    for (j = 0; j < 6; ++j) {
        e[j] = 1.0;
        assert_int_equal(sbms_plant_aba(&plant->params, q, qd, twist, e, &plant->aba), SBMS_OK);
        e[j] = 0.0;
        for (i = 0; i < 6; ++i) {
            a[i][j] = plant->aba.qdd[i] - b[i];
        }
    }
    for (i = 0; i < 6; ++i) {
        a[i][6] = qdd[i] - b[i];
    }
    for (k = 0; k < 6; ++k) {
        int p = k;
        for (i = k + 1; i < 6; ++i) {
            if (fabs(a[i][k]) > fabs(a[p][k])) {
                p = i;
            }
        }
        assert_true(fabs(a[p][k]) > 1e-12);
        for (j = 0; j < 7; ++j) {
            const double t = a[k][j];
            a[k][j] = a[p][j];
            a[p][j] = t;
        }
        for (i = k + 1; i < 6; ++i) {
            const double r = a[i][k] / a[k][k];
            for (j = k; j < 7; ++j) {
                a[i][j] -= r * a[k][j];
            }
        }
    }
    for (i = 5; i >= 0; --i) {
        double t = a[i][6];
        for (j = i + 1; j < 6; ++j) {
            t -= a[i][j] * tau[j];
        }
        tau[i] = t / a[i][i];
    }
}

/* Verifies: SBMS-SUP-004, SBMS-CTL-001 */
static void test_controller_tracking_output_matches_law(void **state)
{
    /* the command is eq. (8) at the measured state with the mode's reference, saturated
     * per joint: the reference is the hand-written quintic at 1 s of 10 s from q = 0; the
     * unsaturated torque is the one that gives the commanded acceleration
     * qdd_d + Kv (qd_d - qd) + Kp (q_d - q) in the plant at the measured state and base
     * twist (the law's own, before saturation, must be it for every joint); the command
     * is that torque clamped to +-tau_max */
    fixture_t *f = *state;
    static sbms_plant_t plant;
    double q_d[6], qd_d[6], qdd_d[6], qdd_cmd[6], tau_law[6];
    unsigned saturated = 0u;
    int j;
    no_abort(f);
    cycle_fresh(f);
    set_goal(f, paper_goal, 10.0, SBMS_OK);
    for (j = 0; j < 1000; ++j) {
        cycle_fresh(f);
    }
    f->meas.q_rad[4] = 0.02;
    f->meas.qd_rad_s[4] = -0.01;
    f->meas.base_twist[5] = 0.001;
    cycle_fresh(f);                          /* t = 1 s */

    assert_int_equal(f->out.mode, SBMS_CONTROLLER_TRACKING);
    for (j = 0; j < 6; ++j) {
        quintic_by_hand(0.0, paper_goal[j], 10.0, 1.0, &q_d[j], &qd_d[j], &qdd_d[j]);
        qdd_cmd[j] = qdd_d[j] + f->gains.kv_1_s[j] * (qd_d[j] - f->meas.qd_rad_s[j])
                     + f->gains.kp_1_s2[j] * (q_d[j] - f->meas.q_rad[j]);
    }
    assert_int_equal(sbms_plant_init(&plant, &f->model, NULL), SBMS_OK);
    plant_torque_for_accel(&plant, f->meas.q_rad, f->meas.qd_rad_s, f->meas.base_twist, qdd_cmd, tau_law);
    for (j = 0; j < 6; ++j) {
        const double lim = f->gains.tau_max_Nm[j];
        const double expect = fmin(fmax(tau_law[j], -lim), lim);
        if (fabs(tau_law[j]) > lim) {
            saturated |= 1u << j;
        }
        fx_assert_close(f->out.q_des_rad[j], q_d[j], 1e-14, 1e-15, "q_des", j);
        fx_assert_close(f->out.qd_des_rad_s[j], qd_d[j], 1e-14, 1e-15, "qd_des", j);
        fx_assert_close(f->out.qdd_des_rad_s2[j], qdd_d[j], 1e-14, 1e-15, "qdd_des", j);
        fx_assert_close(f->ctl.law.tau_unsat_Nm[j], tau_law[j], 1e-10, 1e-10, "tau before saturation", j);
        fx_assert_close(f->out.tau_Nm[j], expect, 1e-10, 1e-10, "tau", j);
        fx_assert_close(f->out.q_err_rad[j], q_d[j] - f->meas.q_rad[j], 1e-14, 1e-15, "q_err", j);
        fx_assert_close(f->out.qd_err_rad_s[j], qd_d[j] - f->meas.qd_rad_s[j], 1e-14, 1e-15, "qd_err", j);
    }
    assert_int_equal(f->out.saturated, saturated);
    assert_true(saturated != 0u && saturated != 0x3fu);   /* both kinds of joint are checked */
    assert_int_equal(f->out.seq, 1001);
    assert_int_equal(f->out.state_seq, f->meas.seq);
    assert_int_equal(f->out.state_utime, f->meas.utime);
}

/* Verifies: SBMS-SUP-008 */
static void test_controller_commands_never_exceed_limits_under_random_states(void **state)
{
    /* random, sometimes invalid, sometimes missing states: every output keeps the contract */
    fixture_t *f = *state;
    fx_rng_t rng;
    int k;
    fx_rng_seed(&rng, 99);
    cycle_fresh(f);
    set_goal(f, paper_goal, 2.0, SBMS_OK);
    for (k = 0; k < 3000; ++k) {
        const double r = fx_uniform(&rng, 0.0, 1.0);
        fx_uniform_vec(&rng, f->meas.q_rad, 6, -4.0, 4.0);
        fx_uniform_vec(&rng, f->meas.qd_rad_s, 6, -3.0, 3.0);
        fx_uniform_vec(&rng, f->meas.base_twist, 6, -0.5, 0.5);
        if (r < 0.05) {
            f->meas.q_rad[k % 6] = NAN;
        }
        if (r < 0.2) {
            cycle_repeat(f);
        } else {
            cycle_fresh(f);
        }
        if (k % 700 == 0) {
            set_goal(f, paper_goal, 2.0, SBMS_OK);
        }
    }
    assert_int_equal(f->ctl.counters.cycles, 3001);
    assert_true(f->ctl.counters.saturated_cycles > 0);
}

/* Verifies: SBMS-SUP-009 */
static void test_controller_zero_momentum_option_uses_predicted_twist(void **state)
{
    fixture_t *f = *state;
    sbms_controller_output_t measured;
    double diff = 0.0;
    int j;
    cycle_fresh(f);
    set_goal(f, paper_goal, 10.0, SBMS_OK);
    f->meas.qd_rad_s[1] = 0.02;
    f->meas.base_twist[3] = 0.05;            /* far from what zero momentum implies */
    cycle_fresh(f);
    measured = f->out;

    f->config.assume_zero_momentum = 1;
    assert_int_equal(sbms_controller_init(&f->ctl, &f->model, &f->gains, &f->config), SBMS_OK);
    f->now_us = 0;
    cycle_fresh(f);
    set_goal(f, paper_goal, 10.0, SBMS_OK);
    cycle_fresh(f);

    for (j = 0; j < 6; ++j) {
        fx_assert_close(f->ctl.law.base_twist[j], f->out.base_twist_pred[j], 1e-14, 1e-16, "twist used", j);
        diff = fmax(diff, fabs(measured.tau_Nm[j] - f->out.tau_Nm[j]));
    }
    assert_int_equal(measured.saturated, 0);
    assert_int_equal(f->out.saturated, 0);
    assert_true(diff > 1e-6);                /* the measured twist did matter */
}

#define T(fn) cmocka_unit_test_setup(fn, setup)

int main(void)
{
    const struct CMUnitTest tests[] = {
        T(test_controller_init_rejects_bad_config_and_self_test_passes),
        T(test_controller_idle_without_state_gives_zero_torque_and_no_state),
        T(test_controller_idle_with_state_is_passive),
        T(test_controller_idle_hold_regulates_at_first_measured_q),
        T(test_controller_goal_before_first_state_waits_then_tracks_from_measured_q),
        T(test_controller_tracking_becomes_hold_at_goal_when_done),
        T(test_controller_mid_trajectory_reference_follows_quintic),
        T(test_controller_repeated_state_is_flagged_stale_then_faults),
        T(test_controller_no_state_for_50ms_raises_no_state),
        T(test_controller_nonfinite_state_faults_and_recovers_to_hold_at_measured_q),
        T(test_controller_bad_state_in_recovery_restarts_the_count),
        T(test_controller_goal_outside_limits_is_rejected_and_latched),
        T(test_controller_malformed_goals_are_rejected_at_once),
        T(test_controller_goal_in_fault_is_rejected),
        T(test_controller_old_state_out_of_order_is_ignored),
        T(test_controller_tracking_output_matches_law),
        T(test_controller_commands_never_exceed_limits_under_random_states),
        T(test_controller_zero_momentum_option_uses_predicted_twist),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
