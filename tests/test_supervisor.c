/*
 * test_supervisor.c - the controller's decisions one condition at a time (each test
 * toggles a single condition of a decision and asserts that the decision changes; the
 * table is in docs/coverage.md), its configuration checks field by field, and its
 * defensive paths under injected faults.
 *
 * Fault injection: this program is linked with -Wl,--wrap=sbms_ctrl_step,
 * -Wl,--wrap=sbms_traj_plan and -Wl,--wrap=sbms_rac_step (firmware/app/app.mk), so the
 * controller's calls of the joint law, of the planner and of the task law go through
 * __wrap_* below, and so do its calls of the task-space planners (sbms_task_line_plan,
 * sbms_rac_predict_begin, sbms_task_predict_joint_begin, sbms_task_predict_joint_advance:
 * fail_call below fails the k-th call of one of them). With nothing armed they call the real
 * functions unchanged; armed, one call (the k-th from now) returns what a miscompiled or
 * corrupted law would: a torque beyond its limit or NaN with SBMS_OK, a saturation or a
 * fault flag at rest, a failure without a fault flag, or a planner that refuses a goal
 * the supervisor already validated. Those are the paths that the law itself can never
 * take (it saturates and flags everything), so only injection reaches the output guard,
 * the self test's checks and the planner-failure verdict.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <string.h>

#include "controller.h"
#include "support/fixtures.h"
#include "support/sbms_test.h"

#define P 1000                   /* period (us) */

/* ---- injection ---------------------------------------------------------------------- */
typedef enum { INJ_NONE, INJ_TAU, INJ_SATURATED, INJ_FAULTS, INJ_STATUS, INJ_NAN_OK, INJ_KEEP_STATUS_TAU } inj_kind_t;
static struct {
    inj_kind_t kind;
    int skip;           /* calls to let through before the armed one */
    int joint;
    double value;
    unsigned faults;
    sbms_status_t status;
    int traj_fail;      /* the next sbms_traj_plan fails (after traj_skip calls) */
    int traj_skip;
    int rac_fail;       /* the next sbms_rac_step fails with rac_faults as its flags */
    unsigned rac_faults;
} inj;

/* the wrapped calls (ld --wrap): __real_X is the library's, __wrap_X the test's; each
 * parameter list is written once */
#define LINK_WRAP(name, params) \
    sbms_status_t __real_##name params; \
    sbms_status_t __wrap_##name params
#define CTRL_STEP_PARAMS \
    (const sbms_model_t *model, const sbms_ctrl_gains_t *gains, const sbms_real q[], const sbms_real qd[], \
     const sbms_real base_twist[6], const sbms_real q_d[], const sbms_real qd_d[], const sbms_real qdd_d[], \
     sbms_dyn_ws_t *ws, sbms_real tau_Nm[], sbms_ctrl_out_t *out)
#define TRAJ_PLAN_PARAMS \
    (sbms_traj_t *traj, int n, const sbms_real q_start_rad[], const sbms_real q_goal_rad[], \
     sbms_real duration_s)
#define RAC_STEP_PARAMS \
    (const sbms_model_t *model, const sbms_rac_gains_t *gains, const sbms_real q[], const sbms_real qd[], \
     const sbms_real p_I_b[3], const sbms_real quat_I_b[4], const sbms_real base_twist[6], \
     const sbms_rac_ref_t *ref, const sbms_real qdd0[], sbms_rac_ws_t *ws, sbms_real tau_Nm[], \
     sbms_rac_out_t *out)
#define TASK_LINE_PLAN_PARAMS \
    (sbms_task_line_t *line, const sbms_real p0[3], const sbms_real quat0[4], const sbms_real p1[3], \
     const sbms_real quat1[4], sbms_real duration_s)
#define RAC_PREDICT_BEGIN_PARAMS \
    (sbms_rac_pred_run_t *run, const sbms_model_t *model, const sbms_rac_gains_t *gains, \
     const sbms_task_line_t *line, sbms_real settle_s, const sbms_real q[], const sbms_real qd[], \
     const sbms_real p_I_b[3], const sbms_real quat_I_b[4], const sbms_real ref_base[4], int steps, \
     sbms_rac_pred_ws_t *ws, sbms_rac_pred_t *pred)
#define TASK_PREDICT_JOINT_BEGIN_PARAMS \
    (sbms_task_joint_run_t *run, const sbms_model_t *model, const sbms_traj_t *traj, int steps)
#define TASK_PREDICT_JOINT_ADVANCE_PARAMS \
    (sbms_task_joint_run_t *run, sbms_task_ws_t *ws, sbms_task_joint_pred_t *pred, int max_steps)

LINK_WRAP(sbms_ctrl_step, CTRL_STEP_PARAMS);
sbms_status_t __wrap_sbms_ctrl_step CTRL_STEP_PARAMS
{
    sbms_status_t st = __real_sbms_ctrl_step(model, gains, q, qd, base_twist, q_d, qd_d, qdd_d, ws, tau_Nm, out);
    if (inj.kind == INJ_NONE) {
        return st;
    }
    if (inj.skip > 0) {
        inj.skip--;
        return st;
    }
    switch (inj.kind) {
    case INJ_TAU: tau_Nm[inj.joint] = inj.value; st = SBMS_OK; break;
    case INJ_SATURATED: out->saturated |= 1u << inj.joint; break;
    case INJ_FAULTS: out->faults = inj.faults; break;
    case INJ_STATUS: out->faults = inj.faults; st = inj.status; break;
    case INJ_NAN_OK: out->faults = inj.faults; tau_Nm[inj.joint] = inj.value; st = SBMS_OK; break;
    case INJ_KEEP_STATUS_TAU: tau_Nm[inj.joint] = inj.value; break;     /* status and flags as they were */
    default: break;
    }
    inj.kind = INJ_NONE;
    return st;
}


LINK_WRAP(sbms_rac_step, RAC_STEP_PARAMS);
sbms_status_t __wrap_sbms_rac_step RAC_STEP_PARAMS
{
    sbms_status_t st = __real_sbms_rac_step(model, gains, q, qd, p_I_b, quat_I_b, base_twist, ref, qdd0, ws,
                                            tau_Nm, out);
    if (inj.rac_fail) {
        inj.rac_fail = 0;
        out->faults = inj.rac_faults;
        st = SBMS_E_ARG;
    }
    return st;
}

/* the planners of the task-space goals: one call of one of them fails when armed */
typedef enum { FN_NONE, FN_LINE_PLAN, FN_PRED_BEGIN, FN_JOINT_BEGIN, FN_JOINT_ADVANCE } fn_t;
static struct {
    fn_t fn;
    int skip;           /* calls of fn to let through first */
    int used;           /* 1 once the armed call failed */
} fail_call;

static int fail_now(fn_t fn)
{
    if (fail_call.fn != fn) {
        return 0;
    }
    if (fail_call.skip > 0) {
        fail_call.skip--;
        return 0;
    }
    fail_call.fn = FN_NONE;
    fail_call.used = 1;
    return 1;
}

LINK_WRAP(sbms_task_line_plan, TASK_LINE_PLAN_PARAMS);
sbms_status_t __wrap_sbms_task_line_plan TASK_LINE_PLAN_PARAMS
{
    return fail_now(FN_LINE_PLAN) ? SBMS_E_ARG : __real_sbms_task_line_plan(line, p0, quat0, p1, quat1, duration_s);
}

LINK_WRAP(sbms_rac_predict_begin, RAC_PREDICT_BEGIN_PARAMS);
sbms_status_t __wrap_sbms_rac_predict_begin RAC_PREDICT_BEGIN_PARAMS
{
    return fail_now(FN_PRED_BEGIN) ? SBMS_E_ARG
                                   : __real_sbms_rac_predict_begin(run, model, gains, line, settle_s, q, qd, p_I_b,
                                                                   quat_I_b, ref_base, steps, ws, pred);
}

LINK_WRAP(sbms_task_predict_joint_begin, TASK_PREDICT_JOINT_BEGIN_PARAMS);
sbms_status_t __wrap_sbms_task_predict_joint_begin TASK_PREDICT_JOINT_BEGIN_PARAMS
{
    return fail_now(FN_JOINT_BEGIN) ? SBMS_E_ARG : __real_sbms_task_predict_joint_begin(run, model, traj, steps);
}

LINK_WRAP(sbms_task_predict_joint_advance, TASK_PREDICT_JOINT_ADVANCE_PARAMS);
sbms_status_t __wrap_sbms_task_predict_joint_advance TASK_PREDICT_JOINT_ADVANCE_PARAMS
{
    return fail_now(FN_JOINT_ADVANCE) ? SBMS_E_NONFINITE
                                      : __real_sbms_task_predict_joint_advance(run, ws, pred, max_steps);
}

LINK_WRAP(sbms_traj_plan, TRAJ_PLAN_PARAMS);
sbms_status_t __wrap_sbms_traj_plan TRAJ_PLAN_PARAMS
{
    if (inj.traj_fail && inj.traj_skip > 0) {
        inj.traj_skip--;
    } else if (inj.traj_fail) {
        inj.traj_fail = 0;
        return SBMS_E_NONFINITE;
    }
    return __real_sbms_traj_plan(traj, n, q_start_rad, q_goal_rad, duration_s);
}

/* ---- fixture ------------------------------------------------------------------------- */
static struct {
    sbms_model_t model;
    sbms_ctrl_gains_t gains;
    sbms_controller_config_t config;
    sbms_controller_t ctl;
    sbms_controller_meas_t meas;
    sbms_controller_output_t out;
    int64_t goal_seq;
} fx;

static const double q_home[6] = {0.1, -0.2, 0.3, 0.2, -0.1, 0.05};

static int setup(void **state)
{
    (void)state;
    memset(&inj, 0, sizeof inj);
    memset(&fail_call, 0, sizeof fail_call);
    fx_load_model("table1", &fx.model);           /* q in [-3.1, 3.1], tau_max 20 N m */
    assert_int_equal(sbms_ctrl_gains_default(&fx.gains, &fx.model, 20.0, 50.0), SBMS_OK);
    assert_int_equal(sbms_controller_config_default(&fx.config, P), SBMS_OK);
    fx.config.plan_steps_per_cycle = 0;   /* these tests give the verdict in the cycle of the goal (test_controller_plan.c: over cycles) */
    fx.goal_seq = 0;
    return 0;
}

static void init(void)
{
    assert_int_equal(sbms_controller_init(&fx.ctl, &fx.model, &fx.gains, &fx.config), SBMS_OK);
    memset(&fx.meas, 0, sizeof fx.meas);
    fx.meas.n = 6;
    fx.meas.seq = -1;
    memcpy(fx.meas.q_rad, q_home, sizeof q_home);
}

/* state k of a real-time (or lockstep) stream at q, answered by a cycle at its time */
static void cycle_k(int64_t k)
{
    fx.meas.seq = k;
    fx.meas.utime = k * P;
    fx.meas.rx_utime = k * P;
    sbms_controller_update(&fx.ctl, &fx.meas, k * P, &fx.out);
}

static void cycles(int64_t k0, int count)
{
    int64_t k;
    for (k = k0; k < k0 + count; ++k) {
        cycle_k(k);
    }
}

static sbms_status_t goal(const double *q, double duration_s, int64_t age_us)
{
    sbms_controller_goal_t g;
    memset(&g, 0, sizeof g);
    g.seq = ++fx.goal_seq;
    g.n = 6;
    memcpy(g.q_goal_rad, q, 6 * sizeof q[0]);
    g.duration_s = duration_s;
    g.age_us = age_us;
    return sbms_controller_set_goal(&fx.ctl, &g);
}

/* ---- configuration and API --------------------------------------------------------- */

/* Verifies: SBMS-SUP-001 */
static void test_config_default_derives_each_limit_from_the_period(void **state)
{
    sbms_controller_config_t c;
    (void)state;
    assert_int_equal(sbms_controller_config_default(NULL, P), SBMS_E_ARG);
    assert_int_equal(sbms_controller_config_default(&c, 0), SBMS_E_ARG);
    /* 1 ms: stale 3 ms, no-state 50 ms, warp max(10 ms, 50 ms) = 50 ms, abort 50 cycles */
    assert_int_equal(sbms_controller_config_default(&c, 1000), SBMS_OK);
    assert_true(c.stale_limit_us == 3000 && c.no_state_limit_us == 50000 && c.warp_tolerance_us == 50000
                && c.abort_saturated_cycles == 50 && c.recover_count == 10 && c.max_seq_gap == 1000);
    /* 20 ms: stale 60 ms > 50 ms, so no-state becomes 60 ms; warp 200 ms; abort 2 cycles */
    assert_int_equal(sbms_controller_config_default(&c, 20000), SBMS_OK);
    assert_true(c.stale_limit_us == 60000 && c.no_state_limit_us == 60000 && c.warp_tolerance_us == 200000
                && c.abort_saturated_cycles == 2);
    /* 100 ms: 50 ms / 100 ms rounds to 0 cycles, raised to 1 */
    assert_int_equal(sbms_controller_config_default(&c, 100000), SBMS_OK);
    assert_int_equal(c.abort_saturated_cycles, 1);
}

/* Verifies: SBMS-SUP-001 */
static void test_init_rejects_each_configuration_field_alone(void **state)
{
    sbms_controller_config_t c;
    sbms_ctrl_gains_t g = fx.gains;
    int k;
    (void)state;
    assert_int_equal(sbms_controller_init(NULL, &fx.model, &fx.gains, &fx.config), SBMS_E_ARG);
    assert_int_equal(sbms_controller_init(&fx.ctl, NULL, &fx.gains, &fx.config), SBMS_E_ARG);
    assert_int_equal(sbms_controller_init(&fx.ctl, &fx.model, NULL, &fx.config), SBMS_E_ARG);
    g.kv_1_s[3] = -1.0;
    assert_int_equal(sbms_controller_init(&fx.ctl, &fx.model, &g, &fx.config), SBMS_E_ARG);
    assert_int_equal(sbms_controller_init(&fx.ctl, &fx.model, &fx.gains, NULL), SBMS_OK);
    assert_int_equal(fx.ctl.config.period_us, 1000);
    /* every condition of init's check alone makes the configuration invalid (the
     * default passes: the decision flips with that one condition) */
    for (k = 0; k < 22; ++k) {
        c = fx.config;
        switch (k) {
        case 0: c.period_us = 0; break;
        case 1: c.stale_limit_us = c.period_us - 1; break;
        case 2: c.no_state_limit_us = c.stale_limit_us - 1; break;
        case 3: c.recover_count = 0; break;
        case 4: c.max_seq_gap = 0; break;
        case 5: c.warp_tolerance_us = c.period_us - 1; break;
        case 6: c.goal_tau_margin = 0.0; break;
        case 7: c.goal_tau_margin = 1.0 + 1e-12; break;
        case 8: c.goal_samples = 1; break;
        case 9: c.goal_samples = SBMS_CTRL_PLAN_SAMPLES_MAX + 1; break;
        case 10: c.abort_saturated_cycles = 0; break;
        case 11: c.abort_q_margin_rad = -1e-9; break;
        case 12: c.abort_q_margin_rad = INFINITY; break;
        case 13: c.stop_qd_rad_s = 0.0; break;
        case 14: c.stop_qd_rad_s = INFINITY; break;
        case 15: c.goal_max_age_us = -1; break;
        case 16: c.state_max_abs = 0.0; break;
        case 17: c.state_max_abs = INFINITY; break;
        case 18: c.goal_tau_margin = NAN; break;
        case 19: c.abort_q_margin_rad = NAN; break;
        case 20: c.stop_qd_rad_s = NAN; break;
        default: c.state_max_abs = NAN; break;
        }
        assert_int_equal(sbms_controller_init(&fx.ctl, &fx.model, &fx.gains, &c), SBMS_E_ARG);
    }
    c = fx.config;
    c.goal_tau_margin = 1.0;               /* the closed ends of the ranges are valid */
    c.abort_q_margin_rad = 0.0;
    c.goal_samples = SBMS_CTRL_PLAN_SAMPLES_MAX;
    assert_int_equal(sbms_controller_init(&fx.ctl, &fx.model, &fx.gains, &c), SBMS_OK);
}

/* Verifies: SBMS-SUP-011 */
static void test_mode_and_verdict_names(void **state)
{
    (void)state;
    assert_string_equal(sbms_controller_mode_str(SBMS_CONTROLLER_IDLE), "idle");
    assert_string_equal(sbms_controller_mode_str(SBMS_CONTROLLER_TRACKING), "tracking");
    assert_string_equal(sbms_controller_mode_str(SBMS_CONTROLLER_HOLD), "hold");
    assert_string_equal(sbms_controller_mode_str(SBMS_CONTROLLER_FAULT), "fault");
    assert_string_equal(sbms_controller_mode_str((sbms_controller_mode_t)4), "?");
    assert_string_equal(sbms_controller_goal_status_str(SBMS_CONTROLLER_GOAL_NONE), "none");
    assert_string_equal(sbms_controller_goal_status_str(SBMS_CONTROLLER_GOAL_ACCEPTED), "accepted");
    assert_string_equal(sbms_controller_goal_status_str(SBMS_CONTROLLER_GOAL_REPEATED), "repeated");
    assert_string_equal(sbms_controller_goal_status_str(SBMS_CONTROLLER_GOAL_STALE), "stale");
    assert_string_equal(sbms_controller_goal_status_str(SBMS_CONTROLLER_GOAL_MALFORMED), "malformed");
    assert_string_equal(sbms_controller_goal_status_str(SBMS_CONTROLLER_GOAL_IN_FAULT), "in-fault");
    assert_string_equal(sbms_controller_goal_status_str(SBMS_CONTROLLER_GOAL_LIMITS), "limits");
    assert_string_equal(sbms_controller_goal_status_str(SBMS_CONTROLLER_GOAL_INFEASIBLE), "infeasible");
    assert_string_equal(sbms_controller_goal_status_str(SBMS_CONTROLLER_GOAL_PLAN_FAILED), "plan-failed");
    assert_string_equal(sbms_controller_goal_status_str(SBMS_CONTROLLER_GOAL_BASE_ROTATION), "base-rotation");
    assert_string_equal(sbms_controller_goal_status_str(SBMS_CONTROLLER_GOAL_SINGULAR), "singular");
    assert_string_equal(sbms_controller_goal_status_str(SBMS_CONTROLLER_GOAL_NONFINITE), "nonfinite");
    assert_string_equal(sbms_controller_goal_status_str(SBMS_CONTROLLER_GOAL_ZERO_DURATION), "zero-duration");
    assert_string_equal(sbms_controller_goal_status_str(SBMS_CONTROLLER_GOAL_UNREACHABLE), "unreachable");
    assert_string_equal(sbms_controller_goal_status_str(SBMS_CONTROLLER_GOAL_NO_BASE_POSE), "no-base-pose");
    assert_string_equal(sbms_controller_goal_status_str(SBMS_CONTROLLER_GOAL_BAD_QUAT), "bad-quaternion");
    assert_string_equal(sbms_controller_goal_status_str(SBMS_CONTROLLER_GOAL_PLANNING), "planning");
    assert_string_equal(sbms_controller_goal_status_str(SBMS_CONTROLLER_GOAL_MOVED), "moved");
    assert_string_equal(sbms_controller_goal_status_str(SBMS_CONTROLLER_GOAL_OUT_OF_RANGE), "out-of-range");
    assert_string_equal(sbms_controller_goal_status_str((sbms_controller_goal_status_t)(SBMS_CONTROLLER_GOAL_OUT_OF_RANGE + 1)), "?");
}

/* Verifies: SBMS-CORE-004 */
static void test_null_arguments_are_refused_without_writing(void **state)
{
    sbms_controller_goal_t g;
    (void)state;
    init();
    memset(&g, 0, sizeof g);
    assert_int_equal(sbms_controller_set_goal(NULL, &g), SBMS_E_ARG);
    assert_int_equal(sbms_controller_take_state(NULL, &fx.meas), SBMS_CONTROLLER_STATE_NONE);
    assert_int_equal(sbms_controller_take_state(&fx.ctl, NULL), SBMS_CONTROLLER_STATE_NONE);
    assert_int_equal(sbms_controller_self_test(NULL), SBMS_E_ARG);
    fx_junk(&fx.out, sizeof fx.out);
    sbms_controller_update(NULL, &fx.meas, 0, &fx.out);
    assert_true(sbms_test_is_junk(&fx.out, sizeof fx.out));
    sbms_controller_update(&fx.ctl, &fx.meas, 0, NULL);
    assert_int_equal(fx.ctl.counters.cycles, 0);
    fx.ctl.model = NULL;
    assert_int_equal(sbms_controller_set_goal(&fx.ctl, &g), SBMS_E_ARG);
    assert_int_equal(sbms_controller_take_state(&fx.ctl, &fx.meas), SBMS_CONTROLLER_STATE_NONE);
    assert_int_equal(sbms_controller_self_test(&fx.ctl), SBMS_E_ARG);
    sbms_controller_update(&fx.ctl, &fx.meas, 0, &fx.out);
    assert_true(sbms_test_is_junk(&fx.out, sizeof fx.out));
}

/* ---- the self test ----------------------------------------------------------------- */

/* Verifies: SBMS-SUP-001, SBMS-SUP-008 */
static void test_self_test_fails_on_each_wrong_answer_of_the_law(void **state)
{
    sbms_model_t degenerate;
    int k;
    (void)state;
    init();
    assert_int_equal(sbms_controller_self_test(&fx.ctl), SBMS_OK);
    fx.ctl.gains.n = 5;
    assert_int_equal(sbms_controller_self_test(&fx.ctl), SBMS_E_ARG);
    /* a law that answers at rest with: a torque over the limit, NaN, a saturation, a fault
     * flag; then a NaN state answered as valid, without the flag, or with torque */
    for (k = 0; k < 8; ++k) {
        init();
        memset(&inj, 0, sizeof inj);
        inj.joint = 2;
        switch (k) {
        case 0: inj.kind = INJ_TAU; inj.value = 20.5; break;
        case 1: inj.kind = INJ_TAU; inj.value = NAN; break;
        case 2: inj.kind = INJ_SATURATED; break;
        case 3: inj.kind = INJ_FAULTS; inj.faults = SBMS_FAULT_DYNAMICS; break;
        case 4: inj.kind = INJ_NAN_OK; inj.skip = 1; inj.faults = SBMS_FAULT_NONFINITE_INPUT; inj.value = 0.0; break;
        case 5: inj.kind = INJ_STATUS; inj.skip = 1; inj.status = SBMS_E_NONFINITE; inj.faults = 0u; break;
        case 6: inj.kind = INJ_TAU; inj.skip = 1; inj.value = 1.0; break;
        default: inj.kind = INJ_KEEP_STATUS_TAU; inj.skip = 1; inj.value = 1.0; break;
        }
        assert_int_equal(sbms_controller_self_test(&fx.ctl), SBMS_E_NONFINITE);
    }
    /* a limit flag at rest is not a failure (q = 0 may lie outside a joint's range) */
    init();
    inj.kind = INJ_FAULTS;
    inj.faults = SBMS_FAULT_LIMIT_Q | SBMS_FAULT_LIMIT_QD;
    assert_int_equal(sbms_controller_self_test(&fx.ctl), SBMS_OK);
    /* the law's own failure is passed on: point masses on one line */
    fx_load_model("onelink", &degenerate);
    for (k = 0; k <= 1; ++k) {
        memset(degenerate.body_inertia[k], 0, sizeof degenerate.body_inertia[k]);
    }
    degenerate.body_a[1][0] = 0.0;
    degenerate.body_a[1][2] = 0.3;
    assert_int_equal(sbms_model_derive(&degenerate), SBMS_OK);   /* validation would refuse it */
    {
        sbms_ctrl_gains_t g;
        assert_int_equal(sbms_ctrl_gains_default(&g, &degenerate, 20.0, 50.0), SBMS_OK);
        assert_int_equal(sbms_controller_init(&fx.ctl, &degenerate, &g, &fx.config), SBMS_OK);
        assert_int_equal(sbms_controller_self_test(&fx.ctl), SBMS_E_NOT_PD);
        /* run anyway (without its self test), the law fails in every cycle: FAULT, zero
         * torque, DYNAMICS, one law failure per cycle */
        fx.config.idle_hold = 1;
        assert_int_equal(sbms_controller_init(&fx.ctl, &degenerate, &g, &fx.config), SBMS_OK);
        memset(&fx.meas, 0, sizeof fx.meas);
        fx.meas.n = 1;
        cycles(0, 1);
        assert_int_equal(fx.out.mode, SBMS_CONTROLLER_FAULT);
        assert_true((fx.out.faults & SBMS_FAULT_DYNAMICS) && fx.out.tau_Nm[0] == 0.0);
        cycles(1, 2);
        assert_int_equal(fx.out.mode, SBMS_CONTROLLER_FAULT);
        assert_int_equal(fx.ctl.counters.law_failures, 1);     /* then FAULT: no law */
        assert_int_equal(fx.ctl.counters.fault_entries, 1);
    }
}

/* ---- output guard and law failures ------------------------------------------------- */

/* Verifies: SBMS-SUP-008, SBMS-SUP-005 */
static void test_output_guard_decides_on_each_condition_alone(void **state)
{
    /* decision: !isfinite(t) || t > tau_max || t < -tau_max (tau_max = 20 N m) */
    const double value[5] = {20.0, -20.0, NAN, 20.000001, -20.000001};
    const int trips[5] = {0, 0, 1, 1, 1};
    int k;
    (void)state;
    fx.config.idle_hold = 1;                 /* the law runs from the first state */
    for (k = 0; k < 5; ++k) {
        init();
        cycles(0, 2);
        inj.kind = INJ_TAU;
        inj.joint = 4;
        inj.value = value[k];
        cycle_k(2);
        assert_int_equal(fx.ctl.counters.guard_trips, trips[k]);
        if (trips[k]) {
            int j;
            assert_true(fx.out.faults & SBMS_FAULT_NONFINITE_TORQUE);
            for (j = 0; j < 6; ++j) {
                assert_true(fx.out.tau_Nm[j] == 0.0);
            }
            assert_int_equal(fx.out.saturated, 0u);
        } else {
            assert_true(fx.out.tau_Nm[4] == value[k] && !(fx.out.faults & SBMS_FAULT_NONFINITE_TORQUE));
        }
        assert_int_equal(fx.out.mode, SBMS_CONTROLLER_IDLE);   /* the guard corrects; it is not a FAULT */
    }
    /* a law failure without a flag of its own (an argument error) still says DYNAMICS */
    init();
    cycles(0, 2);
    inj.kind = INJ_STATUS;
    inj.status = SBMS_E_ARG;
    inj.faults = 0u;
    cycle_k(2);
    assert_true(fx.out.faults & SBMS_FAULT_DYNAMICS);
    assert_int_equal(fx.out.mode, SBMS_CONTROLLER_FAULT);
    assert_int_equal(fx.ctl.counters.law_failures, 1);
    /* with its flag, the flag is kept and DYNAMICS is not added */
    init();
    cycles(0, 2);
    inj.kind = INJ_STATUS;
    inj.status = SBMS_E_NONFINITE;
    inj.faults = SBMS_FAULT_NONFINITE_TORQUE;
    cycle_k(2);
    assert_true((fx.out.faults & SBMS_FAULT_NONFINITE_TORQUE) && !(fx.out.faults & SBMS_FAULT_DYNAMICS));
}

/* ---- goals ------------------------------------------------------------------------- */

/* Verifies: SBMS-GOAL-002 */
static void test_goal_staleness_decides_on_each_condition_alone(void **state)
{
    /* decision: (sender has a slot && seq < its last) || (max_age > 0 && (age > max || age < -max)) */
    const int64_t max = 10000000;
    (void)state;
    init();
    assert_int_equal(goal(q_home, 2.0, max), SBMS_OK);               /* age = max: fresh */
    assert_int_equal(goal(q_home, 2.0, max + 1), SBMS_E_ARG);        /* age > max alone */
    assert_int_equal(fx.ctl.verdict.status, SBMS_CONTROLLER_GOAL_STALE);
    assert_int_equal(goal(q_home, 2.0, -max), SBMS_OK);
    assert_int_equal(goal(q_home, 2.0, -max - 1), SBMS_E_ARG);       /* age < -max alone */
    assert_int_equal(fx.ctl.counters.goals_stale, 2);
    /* the age check off (max_age = 0): the same ages are fresh */
    fx.config.goal_max_age_us = 0;
    init();
    assert_int_equal(goal(q_home, 2.0, max + 1), SBMS_OK);
    assert_int_equal(goal(q_home, 2.0, -max - 1), SBMS_OK);
    /* a lower seq alone (fresh age): stale */
    fx.goal_seq -= 3;
    assert_int_equal(goal(q_home, 2.0, 0), SBMS_E_ARG);
    assert_int_equal(fx.ctl.verdict.status, SBMS_CONTROLLER_GOAL_STALE);
    /* malformed, each condition alone: a NaN entry, an infinite duration, duration 0 */
    {
        double q[6];
        memcpy(q, q_home, sizeof q);
        fx.goal_seq += 10;
        q[5] = NAN;
        assert_int_equal(goal(q, 2.0, 0), SBMS_E_NONFINITE);
        assert_int_equal(goal(q_home, INFINITY, 0), SBMS_E_NONFINITE);
        assert_int_equal(goal(q_home, 0.0, 0), SBMS_E_ARG);
        assert_int_equal(goal(q_home, 2.0, 0), SBMS_OK);
        assert_int_equal(fx.ctl.verdict.status, SBMS_CONTROLLER_GOAL_MALFORMED);  /* until planned */
    }
}

/* Verifies: SBMS-GOAL-001, SBMS-GOAL-004 */
static void test_goal_the_planner_cannot_follow_is_rejected(void **state)
{
    double far[6];
    int j;
    (void)state;
    /* a finite but absurd goal (1e300 rad) on joints without limits: beyond state_max_abs
     * it is OUT_OF_RANGE on arrival; with a bound that lets it through, the feedforward
     * torque along the plan overflows; the verdict is PLAN_FAILED and nothing moves */
    for (j = 0; j < 6; ++j) {
        fx.model.joint_limited[j] = 0;
        far[j] = 1e300;
    }
    init();
    cycles(0, 2);
    assert_int_equal(goal(far, 1.0, 0), SBMS_E_ARG);
    assert_int_equal(fx.ctl.verdict.status, SBMS_CONTROLLER_GOAL_OUT_OF_RANGE);
    fx.config.state_max_abs = 1e301;
    init();
    cycles(0, 2);
    assert_int_equal(goal(far, 1.0, 0), SBMS_OK);
    cycle_k(2);
    assert_int_equal(fx.ctl.verdict.status, SBMS_CONTROLLER_GOAL_PLAN_FAILED);
    assert_int_equal(fx.out.mode, SBMS_CONTROLLER_IDLE);
    assert_true(fx.out.faults & SBMS_FAULT_BAD_GOAL);
    /* a planner that refuses a goal the supervisor validated: MALFORMED */
    assert_int_equal(goal(q_home, 2.0, 0), SBMS_OK);
    inj.traj_fail = 1;
    cycle_k(3);
    assert_int_equal(fx.ctl.verdict.status, SBMS_CONTROLLER_GOAL_MALFORMED);
    assert_int_equal(fx.ctl.counters.goals_rejected, 2);
    assert_int_equal(fx.out.mode, SBMS_CONTROLLER_IDLE);
}

/* Verifies: SBMS-GOAL-005, SBMS-SUP-004 */
static void test_goal_acceptance_decides_on_each_condition_alone(void **state)
{
    /* decision A: goal_pending && have_state && danger == 0 -> plan it;
     * decision B (else): goal_pending && mode == FAULT -> reject it (IN_FAULT) */
    (void)state;
    /* all true: accepted */
    init();
    cycles(0, 1);
    assert_int_equal(goal(q_home, 2.0, 0), SBMS_OK);
    cycle_k(1);
    assert_int_equal(fx.out.mode, SBMS_CONTROLLER_TRACKING);
    /* no goal pending: nothing planned */
    init();
    cycles(0, 2);
    assert_int_equal(fx.out.mode, SBMS_CONTROLLER_IDLE);
    assert_int_equal(fx.ctl.verdict.count, 0);
    /* no state yet: the goal waits (neither planned nor rejected) */
    init();
    assert_int_equal(goal(q_home, 2.0, 0), SBMS_OK);
    sbms_controller_update(&fx.ctl, NULL, 0, &fx.out);
    assert_int_equal(fx.ctl.verdict.count, 0);
    assert_int_equal(fx.ctl.goal_pending, 1);
    /* danger (the state is 4 periods old): FAULT, and B rejects the goal */
    init();
    cycles(0, 1);
    assert_int_equal(goal(q_home, 2.0, 0), SBMS_OK);
    sbms_controller_update(&fx.ctl, NULL, 4 * P, &fx.out);
    assert_int_equal(fx.out.mode, SBMS_CONTROLLER_FAULT);
    assert_int_equal(fx.ctl.verdict.status, SBMS_CONTROLLER_GOAL_IN_FAULT);
    /* B alone: in FAULT without danger (a good state while recovering): A plans from a
     * FAULT, which rejects it too; and in FAULT with danger and no goal: no verdict */
    assert_int_equal(goal(q_home, 2.0, 0), SBMS_OK);
    cycle_k(5);
    assert_int_equal(fx.out.mode, SBMS_CONTROLLER_FAULT);
    assert_int_equal(fx.ctl.verdict.status, SBMS_CONTROLLER_GOAL_IN_FAULT);
    assert_int_equal(fx.ctl.counters.goals_rejected, 2);
}

/* ---- IDLE, TRACKING, HOLD ---------------------------------------------------------- */

/* Verifies: SBMS-SUP-002 */
static void test_idle_hold_decides_on_each_condition_alone(void **state)
{
    /* decision: IDLE && idle_hold && !hold_valid && have_state && danger == 0 -> hold here */
    double q2[6];
    (void)state;
    memcpy(q2, q_home, sizeof q2);
    q2[0] += 0.01;
    /* all true: the hold point is the first measured q; the law regulates there */
    fx.config.idle_hold = 1;
    init();
    cycles(0, 1);
    assert_true(fx.ctl.hold_valid && fx.out.q_des_rad[0] == q_home[0]);
    /* hold_valid already: a second state elsewhere does not move it, and the law pulls back */
    memcpy(fx.meas.q_rad, q2, sizeof q2);
    cycle_k(1);
    assert_true(fx.out.q_des_rad[0] == q_home[0] && fx.out.q_err_rad[0] == q_home[0] - q2[0]);
    assert_true(fx.out.tau_Nm[0] != 0.0);
    /* no state: no hold point, zero torque with NO_STATE */
    init();
    sbms_controller_update(&fx.ctl, NULL, 0, &fx.out);
    assert_true(!fx.ctl.hold_valid && (fx.out.faults & SBMS_FAULT_NO_STATE) && fx.out.tau_Nm[0] == 0.0);
    /* danger: a state of the wrong size first (FAULT, no hold point) */
    init();
    fx.meas.n = 5;
    cycles(0, 1);
    assert_true(!fx.ctl.hold_valid && fx.out.mode == SBMS_CONTROLLER_FAULT);
    /* FAULT without any valid state: the reference is zero (nothing to hold) */
    assert_true(fx.out.q_des_rad[0] == 0.0 && fx.out.tau_Nm[0] == 0.0 && fx.out.state_seq == 0);
    /* idle_hold off: passive, the reference is where the arm is */
    fx.config.idle_hold = 0;
    init();
    cycles(0, 1);
    assert_true(!fx.ctl.hold_valid && fx.out.q_des_rad[0] == q_home[0] && fx.out.tau_Nm[0] == 0.0);
}

/* Verifies: SBMS-SUP-007 */
static void test_abort_beyond_a_limit_decides_on_each_condition_alone(void **state)
{
    /* decision: TRACKING && limited_j && (q_j < min_j - margin || q_j > max_j + margin),
     * margin 0.05 rad, table1's range [-3.1, 3.1] */
    const double qs[4] = {3.1 + 0.05 + 1e-6, 3.1 + 0.05 - 1e-6, -3.1 - 0.05 - 1e-6, -3.1 - 0.05 + 1e-6};
    const int aborts[4] = {1, 0, 1, 0};
    int k;
    (void)state;
    fx.config.abort_saturated_cycles = 1000000;      /* only the position abort here */
    for (k = 0; k < 5; ++k) {
        double target[6];
        memcpy(target, q_home, sizeof target);
        if (k == 4) {
            fx.model.joint_limited[1] = 0;           /* the same joint without limits */
        }
        init();
        cycles(0, 1);
        assert_int_equal(goal(target, 5.0, 0), SBMS_OK);
        cycle_k(1);
        assert_int_equal(fx.out.mode, SBMS_CONTROLLER_TRACKING);
        fx.meas.q_rad[1] = (k == 4) ? 10.0 : qs[k];
        cycle_k(2);
        if (k < 4 && aborts[k]) {
            assert_int_equal(fx.out.mode, SBMS_CONTROLLER_HOLD);
            assert_true(fx.out.faults & SBMS_FAULT_ABORTED);
            assert_int_equal(fx.ctl.counters.aborts, 1);
        } else {
            assert_int_equal(fx.out.mode, SBMS_CONTROLLER_TRACKING);
            assert_int_equal(fx.ctl.counters.aborts, 0);
        }
    }
    /* outside TRACKING the same state aborts nothing (HOLD after the motion's end) */
    fx.model.joint_limited[1] = 1;
    init();
    cycles(0, 1);
    assert_int_equal(goal(q_home, 0.001, 0), SBMS_OK);
    cycles(1, 3);
    assert_int_equal(fx.out.mode, SBMS_CONTROLLER_HOLD);
    fx.meas.q_rad[1] = qs[0];
    cycle_k(4);
    assert_int_equal(fx.ctl.counters.aborts, 0);
}

/* Verifies: SBMS-SUP-007, SBMS-SUP-004 */
static void test_saturation_abort_and_end_of_motion_decide_on_each_condition_alone(void **state)
{
    /* abort: TRACKING && law ran && saturated, abort_saturated_cycles (3) times in a row;
     * end: TRACKING && t >= duration -> HOLD at q_goal */
    double target[6];
    int j;
    (void)state;
    memcpy(target, q_home, sizeof target);
    fx.config.abort_saturated_cycles = 3;
    /* the arm measured 1 rad away from the plan on every joint: Kp e = 400 rad/s^2 needs
     * far more than 20 N m, every cycle saturates */
    init();
    cycles(0, 1);
    assert_int_equal(goal(target, 10.0, 0), SBMS_OK);
    cycle_k(1);
    for (j = 0; j < 6; ++j) {
        fx.meas.q_rad[j] = q_home[j] + 1.0;
    }
    cycles(2, 2);
    assert_true(fx.out.saturated != 0u && fx.out.mode == SBMS_CONTROLLER_TRACKING);   /* 2 < 3 */
    cycle_k(4);
    assert_int_equal(fx.ctl.counters.aborts, 1);                                  /* the 3rd */
    assert_int_equal(fx.out.mode, SBMS_CONTROLLER_HOLD);
    /* saturation interrupted by one unsaturated cycle: the count starts again */
    init();
    cycles(0, 1);
    assert_int_equal(goal(target, 10.0, 0), SBMS_OK);
    cycle_k(1);
    for (j = 0; j < 6; ++j) {
        fx.meas.q_rad[j] = q_home[j] + 1.0;
    }
    cycles(2, 2);
    memcpy(fx.meas.q_rad, q_home, sizeof q_home);
    cycle_k(4);
    assert_int_equal(fx.out.saturated, 0u);
    for (j = 0; j < 6; ++j) {
        fx.meas.q_rad[j] = q_home[j] + 1.0;
    }
    cycles(5, 2);
    assert_int_equal(fx.ctl.counters.aborts, 0);
    assert_int_equal(fx.out.mode, SBMS_CONTROLLER_TRACKING);
    /* end of motion: one period before the end TRACKING, at the end HOLD at q_goal */
    init();
    cycles(0, 1);
    assert_int_equal(goal(target, 0.005, 0), SBMS_OK);     /* 5 periods, accepted at t = 1 ms */
    cycles(1, 5);
    assert_int_equal(fx.out.mode, SBMS_CONTROLLER_TRACKING);   /* t = 4 ms < 5 ms */
    cycle_k(6);
    assert_int_equal(fx.out.mode, SBMS_CONTROLLER_HOLD);       /* t = 5 ms */
    for (j = 0; j < 6; ++j) {
        assert_true(fx.out.q_des_rad[j] == target[j]);
    }
}

/* Verifies: SBMS-SUP-007 */
static void test_braking_ends_when_every_joint_is_slow(void **state)
{
    /* decision: HOLD && braking; inside, moving = any |qd_j| >= stop_qd (0.05 rad/s) */
    double target[6];
    int j;
    (void)state;
    memcpy(target, q_home, sizeof target);
    fx.config.abort_saturated_cycles = 1;
    init();
    cycles(0, 1);
    assert_int_equal(goal(target, 10.0, 0), SBMS_OK);
    cycle_k(1);
    for (j = 0; j < 6; ++j) {
        fx.meas.q_rad[j] = q_home[j] + 1.0;
    }
    fx.meas.qd_rad_s[3] = 0.05;                    /* exactly the threshold: still moving */
    cycle_k(2);                                    /* saturated: aborted */
    assert_int_equal(fx.ctl.counters.aborts, 1);
    fx.meas.q_rad[0] += 0.01;
    cycle_k(3);
    assert_true(fx.ctl.braking && fx.out.q_des_rad[0] == fx.meas.q_rad[0]);   /* follows q */
    fx.meas.qd_rad_s[3] = 0.049;                   /* every joint below: braking ends */
    cycle_k(4);
    assert_true(!fx.ctl.braking);
    fx.meas.q_rad[0] += 0.01;
    cycle_k(5);
    assert_true(fx.out.q_des_rad[0] == fx.meas.q_rad[0] - 0.01);   /* holds where it stopped */
    assert_true(fx.out.faults & SBMS_FAULT_ABORTED);
}

/* ---- the stream and the clock ------------------------------------------------------ */

/* Verifies: SBMS-WDG-003 */
static void test_receive_stamp_from_the_future_is_a_clock_error(void **state)
{
    /* decision: age < -period; a stamp exactly one period ahead is still trusted */
    (void)state;
    init();
    cycles(0, 3);
    fx.meas.seq = 3;
    fx.meas.utime = 3 * P;
    fx.meas.rx_utime = 3 * P + P;                  /* age = -P */
    sbms_controller_update(&fx.ctl, &fx.meas, 3 * P, &fx.out);
    assert_int_equal(fx.ctl.counters.clock_errors, 0);
    assert_int_equal(fx.out.mode, SBMS_CONTROLLER_IDLE);
    fx.meas.seq = 4;
    fx.meas.utime = 4 * P + P + 1;
    fx.meas.rx_utime = 4 * P + P + 1;              /* age = -P - 1 */
    sbms_controller_update(&fx.ctl, &fx.meas, 4 * P, &fx.out);
    assert_int_equal(fx.ctl.counters.clock_errors, 1);
    assert_int_equal(fx.out.mode, SBMS_CONTROLLER_FAULT);
    assert_true(fx.out.faults & SBMS_FAULT_STALE_STATE);
}

/* Verifies: SBMS-STR-003, SBMS-STR-001 */
static void test_utime_difference_saturates_at_int64_max(void **state)
{
    /* the first state at utime INT64_MIN; the next at a positive utime: the difference
     * is beyond int64 and saturates, which is a time warp (not a wrapped, negative step) */
    (void)state;
    init();
    fx.meas.seq = 0;
    fx.meas.utime = INT64_MIN;
    fx.meas.rx_utime = 0;
    sbms_controller_update(&fx.ctl, &fx.meas, 0, &fx.out);
    fx.meas.seq = 1;
    fx.meas.utime = 1000;
    fx.meas.rx_utime = P;
    assert_int_equal(sbms_controller_take_state(&fx.ctl, &fx.meas), SBMS_CONTROLLER_STATE_TIME_WARP);
    assert_int_equal(fx.ctl.counters.states_time_warps, 1);
}

/* Verifies: SBMS-STR-001, SBMS-WDG-003 */
static void test_realtime_time_warp_decides_on_each_condition_alone(void **state)
{
    /* decision: du <= 0 || skew > tol || skew < -tol, skew = du - d(rx), tol = 50 ms;
     * each case from the same stream at seq 4 (utime 4 ms, received at 4 ms) */
    const int64_t tol = 50000;
    const struct { int64_t du, drx; sbms_controller_state_result_t r; } c[7] = {
        {P, P, SBMS_CONTROLLER_STATE_ACCEPTED},              /* all false */
        {0, P, SBMS_CONTROLLER_STATE_TIME_WARP},             /* du <= 0 */
        {P + tol + 1, P, SBMS_CONTROLLER_STATE_TIME_WARP},   /* skew > tol */
        {P + tol, P, SBMS_CONTROLLER_STATE_ACCEPTED},        /* skew = tol */
        {P, P + tol + 1, SBMS_CONTROLLER_STATE_TIME_WARP},   /* skew < -tol: a state delivered far later than its clock says */
        {P, P + tol, SBMS_CONTROLLER_STATE_ACCEPTED},        /* skew = -tol */
        {-P, P, SBMS_CONTROLLER_STATE_TIME_WARP},
    };
    int k;
    (void)state;
    for (k = 0; k < 7; ++k) {
        init();
        cycles(0, 5);
        fx.meas.seq = 5;
        fx.meas.utime = 4 * P + c[k].du;
        fx.meas.rx_utime = 4 * P + c[k].drx;
        assert_int_equal(sbms_controller_take_state(&fx.ctl, &fx.meas), c[k].r);
    }
}

/* Verifies: SBMS-STR-001, SBMS-WDG-004 */
static void test_lockstep_time_warp_decides_on_each_condition_alone(void **state)
{
    /* decision: du < expect - expect/2 || du > expect + expect/2, expect = gap * period;
     * one seq ahead: utime steps of 499, 500, 1500, 1501 us */
    const int64_t du[4] = {499, 500, 1500, 1501};
    const sbms_controller_state_result_t r[4] = {SBMS_CONTROLLER_STATE_TIME_WARP, SBMS_CONTROLLER_STATE_ACCEPTED,
                                                 SBMS_CONTROLLER_STATE_ACCEPTED, SBMS_CONTROLLER_STATE_TIME_WARP};
    int k;
    (void)state;
    fx.config.lockstep = 1;
    for (k = 0; k < 4; ++k) {
        init();
        cycles(0, 3);
        fx.meas.seq = 3;
        fx.meas.utime = 2 * P + du[k];
        assert_int_equal(sbms_controller_take_state(&fx.ctl, &fx.meas), r[k]);
    }
}

/* Verifies: SBMS-STR-001, SBMS-WDG-004, SBMS-STR-004 */
static void test_lockstep_answers_each_rejection_kind_alone_with_stream(void **state)
{
    /* decision: taken == OUT_OF_ORDER || == SEQ_JUMP || == TIME_WARP -> the STREAM answer
     * (zero torque, the rejected seq, nothing moves); a repeated state is not one of them */
    const int64_t seq[4] = {1, 2000, 5, 4};
    const int64_t utime[4] = {1 * P, 2000 * P, 9 * P, 4 * P};
    int k;
    (void)state;
    fx.config.lockstep = 1;
    fx.config.idle_hold = 1;
    for (k = 0; k < 4; ++k) {
        init();
        cycles(0, 5);                              /* seq 0..4, clock 4 ms */
        fx.meas.seq = seq[k];
        fx.meas.utime = utime[k];
        sbms_controller_update(&fx.ctl, &fx.meas, 0, &fx.out);
        if (k < 3) {
            assert_int_equal(fx.out.faults & SBMS_FAULT_STREAM, SBMS_FAULT_STREAM);
            assert_int_equal(fx.out.state_seq, seq[k]);
            assert_true(fx.out.tau_Nm[0] == 0.0 && fx.out.utime == 4 * P);
        } else {                                   /* the seq of the latest again */
            assert_int_equal(fx.out.faults & SBMS_FAULT_STREAM, 0u);
            assert_int_equal(fx.ctl.counters.states_repeated, 1);
            assert_int_equal(fx.out.state_seq, 4);
        }
    }
}

/* Verifies: SBMS-SUP-005 */
static void test_implausible_state_decides_on_each_field_alone(void **state)
{
    /* decision: !within(q) || !within(qd) || !within(twist), |x| <= state_max_abs (1000) */
    int k;
    (void)state;
    for (k = 0; k < 7; ++k) {
        init();
        cycles(0, 2);
        fx.meas.seq = 2;
        fx.meas.utime = fx.meas.rx_utime = 2 * P;
        switch (k) {
        case 0: fx.meas.q_rad[4] = 1000.0; break;            /* at the bound: valid */
        case 1: fx.meas.q_rad[4] = -1000.000001; break;
        case 2: fx.meas.qd_rad_s[0] = 1000.000001; break;
        case 3: fx.meas.base_twist[5] = -1000.000001; break;
        case 4: fx.meas.base_twist[0] = NAN; break;
        case 5: fx.meas.qd_rad_s[5] = -1000.0; break;        /* at the bound: valid */
        default: fx.meas.base_twist[2] = 1000.0; break;      /* at the bound: valid */
        }
        if (k == 0 || k >= 5) {
            assert_int_equal(sbms_controller_take_state(&fx.ctl, &fx.meas), SBMS_CONTROLLER_STATE_ACCEPTED);
        } else {
            assert_int_equal(sbms_controller_take_state(&fx.ctl, &fx.meas), SBMS_CONTROLLER_STATE_INVALID);
            sbms_controller_update(&fx.ctl, NULL, 2 * P, &fx.out);
            assert_true((fx.out.faults & SBMS_FAULT_NONFINITE_INPUT) && fx.out.mode == SBMS_CONTROLLER_FAULT);
        }
    }
}

/* Verifies: SBMS-STR-002 */
static void test_a_repeated_stray_does_not_count_twice_towards_adoption(void **state)
{
    /* a stray (seq jump) seen twice is the candidate's latest again: rejected, but the
     * candidate's count stays 1; a consistent candidate needs recover_count (3) states.
     * In real time and in lockstep (where a repeat would otherwise continue the candidate:
     * a seq step of 0 expects a utime step of 0) */
    int lockstep;
    (void)state;
    fx.config.recover_count = 3;
    for (lockstep = 0; lockstep <= 1; ++lockstep) {
        fx.config.lockstep = lockstep;
        init();
        cycles(0, 5);
        fx.meas.seq = 5000;
        fx.meas.utime = 5000 * P;
        fx.meas.rx_utime = 5 * P;
        assert_int_equal(sbms_controller_take_state(&fx.ctl, &fx.meas), SBMS_CONTROLLER_STATE_SEQ_JUMP);
        assert_int_equal(sbms_controller_take_state(&fx.ctl, &fx.meas), SBMS_CONTROLLER_STATE_SEQ_JUMP);
        assert_int_equal(fx.ctl.cand_count, 1);
        assert_int_equal(fx.ctl.counters.states_seq_jumps, 2);
        fx.meas.seq = 5001;
        fx.meas.utime = 5001 * P;
        fx.meas.rx_utime = 6 * P;
        assert_int_equal(sbms_controller_take_state(&fx.ctl, &fx.meas), SBMS_CONTROLLER_STATE_SEQ_JUMP);
        assert_int_equal(fx.ctl.cand_count, 2);
        fx.meas.seq = 5002;
        fx.meas.utime = 5002 * P;
        fx.meas.rx_utime = 7 * P;
        assert_int_equal(sbms_controller_take_state(&fx.ctl, &fx.meas), SBMS_CONTROLLER_STATE_RESYNC);
        assert_int_equal(fx.ctl.counters.resyncs, 1);
    }
}

/* Verifies: SBMS-STR-002, SBMS-SUP-005 */
static void test_resync_on_an_invalid_state_is_still_a_resync(void **state)
{
    /* a restarted plant (seq from 0, a new time base) whose 10th state (the one that makes
     * the candidate the stream) is of the wrong size, or non-finite: RESYNC, not INVALID */
    int bad;
    (void)state;
    for (bad = 0; bad < 2; ++bad) {
        int64_t k;
        sbms_controller_state_result_t r = SBMS_CONTROLLER_STATE_NONE;
        init();
        cycles(100, 5);                            /* the old stream, seq 100..104 */
        for (k = 0; k < 10; ++k) {
            fx.meas.seq = k;
            fx.meas.utime = 7000000 + k * P;
            fx.meas.rx_utime = (105 + k) * P;
            if (k == 9) {
                if (bad == 0) {
                    fx.meas.n = 7;
                } else {
                    fx.meas.qd_rad_s[2] = NAN;
                }
            }
            r = sbms_controller_take_state(&fx.ctl, &fx.meas);
            sbms_controller_update(&fx.ctl, NULL, (105 + k) * P, &fx.out);
        }
        assert_int_equal(r, SBMS_CONTROLLER_STATE_RESYNC);
        assert_int_equal(fx.ctl.counters.resyncs, 1);
        assert_int_equal(fx.ctl.counters.states_invalid, 1);
        assert_true(fx.out.faults & SBMS_FAULT_RESYNC);
        assert_true(fx.out.faults & (bad == 0 ? SBMS_FAULT_SIZE : SBMS_FAULT_NONFINITE_INPUT));
        assert_int_equal(fx.out.mode, SBMS_CONTROLLER_FAULT);
        assert_int_equal(fx.out.state_seq, 9);
    }
}

/* Verifies: SBMS-STR-001, SBMS-WDG-004 */
static void test_lockstep_rejected_state_before_any_valid_state(void **state)
{
    /* lockstep, the first state of the wrong size (the stream starts, nothing valid),
     * then one out of order: the answer is zero torque with STREAM and STALE_STATE, the
     * rejected state's seq, no reference (there is no valid q), the mode unchanged */
    int j;
    (void)state;
    fx.config.lockstep = 1;
    init();
    fx.meas.n = 5;
    cycle_k(10);
    assert_int_equal(fx.out.mode, SBMS_CONTROLLER_FAULT);
    fx.meas.n = 6;
    cycle_k(3);
    assert_int_equal(fx.out.state_seq, 3);
    assert_int_equal(fx.out.faults & (SBMS_FAULT_STREAM | SBMS_FAULT_STALE_STATE),
                     SBMS_FAULT_STREAM | SBMS_FAULT_STALE_STATE);
    assert_int_equal(fx.out.mode, SBMS_CONTROLLER_FAULT);
    for (j = 0; j < 6; ++j) {
        assert_true(fx.out.tau_Nm[j] == 0.0 && fx.out.q_des_rad[j] == 0.0);
    }
    assert_int_equal(fx.ctl.counters.states_out_of_order, 1);
}

/* Verifies: SBMS-SUP-001, SBMS-TSK-011 */
static void test_init_rejects_each_task_space_field_alone(void **state)
{
    /* the task-space and planning fields of init's check, each alone (NaN and infinity
     * for every real; both ends of every count); their closed ends are valid */
    sbms_controller_config_t c;
    int k;
    (void)state;
    for (k = 0; k < 36; ++k) {
        c = fx.config;
        switch (k) {
        case 0: c.goal_base_rot_max_rad = -1e-9; break;
        case 1: c.goal_base_rot_max_rad = INFINITY; break;
        case 2: c.goal_radius_min = -1e-9; break;
        case 3: c.goal_radius_min = INFINITY; break;
        case 4: c.goal_base_rot_steps = 0; break;
        case 5: c.goal_base_rot_steps = SBMS_CTRL_PLAN_SAMPLES_MAX + 1; break;
        case 6: c.ee_wn_rad_s = 0.0; break;
        case 7: c.ee_wn_rad_s = INFINITY; break;
        case 8: c.ee_sigma0 = 0.0; break;
        case 9: c.ee_sigma0 = INFINITY; break;
        case 10: c.ee_lambda_max = -1e-9; break;
        case 11: c.ee_lambda_max = INFINITY; break;
        case 12: c.ee_sigma_min = -1e-9; break;
        case 13: c.ee_sigma_min = INFINITY; break;
        case 14: c.ee_reach_tol_m = 0.0; break;
        case 15: c.ee_reach_tol_m = INFINITY; break;
        case 16: c.ee_settle_s = -1e-9; break;
        case 17: c.ee_settle_s = INFINITY; break;
        case 18: c.ee_pred_steps = 0; break;
        case 19: c.ee_pred_steps = SBMS_CONTROLLER_EE_PRED_MAX + 1; break;
        case 20: c.plan_steps_per_cycle = -1; break;
        case 21: c.plan_q_tol_rad = 0.0; break;
        case 22: c.plan_q_tol_rad = INFINITY; break;
        case 23: c.goal_base_rot_max_rad = NAN; break;
        case 24: c.goal_radius_min = NAN; break;
        case 25: c.ee_wn_rad_s = NAN; break;
        case 26: c.ee_sigma0 = NAN; break;
        case 27: c.ee_lambda_max = NAN; break;
        case 28: c.ee_sigma_min = NAN; break;
        case 29: c.ee_reach_tol_m = NAN; break;
        case 30: c.ee_settle_s = NAN; break;
        case 31: c.plan_q_tol_rad = NAN; break;
        case 32: c.ee_sigma0 = -1.0; break;
        case 33: c.ee_thresholds_scaled = 2; break;
        case 34: c.ee_thresholds_scaled = -1; break;
        default: c.ee_wn_rad_s = -1.0; break;
        }
        if (sbms_controller_init(&fx.ctl, &fx.model, &fx.gains, &c) != SBMS_E_ARG) {
            fail_msg("case %d accepted", k);
        }
    }
    c = fx.config;
    c.goal_base_rot_max_rad = 0.0;
    c.goal_radius_min = 0.0;
    c.goal_base_rot_steps = SBMS_CTRL_PLAN_SAMPLES_MAX;
    c.ee_lambda_max = 0.0;
    c.ee_sigma_min = 0.0;
    c.ee_settle_s = 0.0;
    c.ee_pred_steps = SBMS_CONTROLLER_EE_PRED_MAX;
    c.plan_steps_per_cycle = 0;
    assert_int_equal(sbms_controller_init(&fx.ctl, &fx.model, &fx.gains, &c), SBMS_OK);
    c.goal_base_rot_steps = 1;
    c.ee_pred_steps = 1;
    c.ee_thresholds_scaled = 0;
    assert_int_equal(sbms_controller_init(&fx.ctl, &fx.model, &fx.gains, &c), SBMS_OK);
}

static sbms_status_t ee_goal(const double p[3], const double *quat, double duration_s, int64_t age_us)
{
    sbms_controller_ee_goal_t g;
    memset(&g, 0, sizeof g);
    g.seq = ++fx.goal_seq;
    memcpy(g.p_I, p, sizeof g.p_I);
    g.have_quat = quat != NULL;
    if (quat != NULL) {
        memcpy(g.quat_I, quat, sizeof g.quat_I);
    }
    g.duration_s = duration_s;
    g.age_us = age_us;
    return sbms_controller_set_ee_goal(&fx.ctl, &g);
}

/* Verifies: SBMS-GOAL-002, SBMS-TSK-007, SBMS-CORE-004 */
static void test_ee_goal_admission_decides_on_each_condition_alone(void **state)
{
    /* set_ee_goal: NULL controller or model (E_ARG, nothing counted), NULL goal
     * (MALFORMED); the seq and age rules of joint goals (the same check): the same seq
     * is REPEATED (E_OK), a lower one STALE, an age beyond +-goal_max_age_us STALE (at
     * +-max: fresh); then a non-finite duration, or a non-finite quaternion that is used
     * (have_quat) is NONFINITE; one that is not used is ignored */
    const int64_t max = 10000000;
    const double p[3] = {1.0, 2.0, 3.0}, qbad[4] = {1.0, NAN, 0.0, 0.0};
    sbms_controller_ee_goal_t g;
    (void)state;
    init();
    memset(&g, 0, sizeof g);
    assert_int_equal(sbms_controller_set_ee_goal(NULL, &g), SBMS_E_ARG);
    fx.ctl.model = NULL;
    assert_int_equal(sbms_controller_set_ee_goal(&fx.ctl, &g), SBMS_E_ARG);
    fx.ctl.model = &fx.model;
    assert_int_equal(fx.ctl.counters.goals_received, 0);
    assert_int_equal(sbms_controller_set_ee_goal(&fx.ctl, NULL), SBMS_E_ARG);
    assert_int_equal(fx.ctl.verdict.status, SBMS_CONTROLLER_GOAL_MALFORMED);
    assert_int_equal(sbms_controller_set_goal(&fx.ctl, NULL), SBMS_E_ARG);
    assert_int_equal(fx.ctl.verdict.status, SBMS_CONTROLLER_GOAL_MALFORMED);
    assert_int_equal(fx.ctl.counters.goals_received, 2);
    assert_int_equal(fx.ctl.counters.ee_goals_received, 1);
    assert_int_equal(fx.ctl.counters.goals_rejected, 2);

    assert_int_equal(ee_goal(p, NULL, 2.0, max), SBMS_OK);          /* age = max: fresh */
    assert_true(fx.ctl.ee_goal_pending == 1);
    fx.goal_seq--;
    assert_int_equal(ee_goal(p, NULL, 2.0, 0), SBMS_OK);            /* the same seq */
    assert_int_equal(fx.ctl.verdict.status, SBMS_CONTROLLER_GOAL_REPEATED);
    assert_int_equal(fx.ctl.counters.goals_repeated, 1);
    fx.goal_seq -= 2;
    assert_int_equal(ee_goal(p, NULL, 2.0, 0), SBMS_E_ARG);         /* a lower seq alone */
    assert_int_equal(fx.ctl.verdict.status, SBMS_CONTROLLER_GOAL_STALE);
    fx.goal_seq += 2;
    assert_int_equal(ee_goal(p, NULL, 2.0, max + 1), SBMS_E_ARG);   /* age > max alone */
    assert_int_equal(ee_goal(p, NULL, 2.0, -max), SBMS_OK);
    assert_int_equal(ee_goal(p, NULL, 2.0, -max - 1), SBMS_E_ARG);  /* age < -max alone */
    assert_int_equal(fx.ctl.counters.goals_stale, 3);
    assert_int_equal(ee_goal(p, NULL, NAN, 0), SBMS_E_NONFINITE);
    assert_int_equal(fx.ctl.verdict.status, SBMS_CONTROLLER_GOAL_NONFINITE);
    assert_int_equal(ee_goal(p, qbad, 2.0, 0), SBMS_E_NONFINITE);
    assert_int_equal(fx.ctl.verdict.status, SBMS_CONTROLLER_GOAL_NONFINITE);
    {
        sbms_controller_ee_goal_t h;
        memset(&h, 0, sizeof h);
        h.seq = ++fx.goal_seq;
        memcpy(h.p_I, p, sizeof h.p_I);
        memcpy(h.quat_I, qbad, sizeof h.quat_I);   /* have_quat = 0: not used */
        h.duration_s = 2.0;
        assert_int_equal(sbms_controller_set_ee_goal(&fx.ctl, &h), SBMS_OK);
    }
    assert_int_equal(fx.ctl.counters.ee_goals_received, 10);
    assert_int_equal(fx.ctl.counters.goals_received, 11);
}

/* Verifies: SBMS-STR-002 */
static void test_the_least_recently_touched_candidate_is_replaced(void **state)
{
    /* SBMS_CONTROLLER_CANDIDATES (32) strays that continue nothing (seq 10^5 apart) fill
     * the table; the first is then continued (it becomes the most recent); a 33rd stray
     * takes the place of the one touched longest ago: the second. The first keeps its
     * count of 2, the new one starts at 1 */
    int i;
    (void)state;
    init();
    cycles(0, 5);
    for (i = 0; i < SBMS_CONTROLLER_CANDIDATES; ++i) {
        fx.meas.seq = 100000 * (int64_t)(i + 1);
        fx.meas.utime = fx.meas.seq * P;
        fx.meas.rx_utime = 5 * P;
        assert_int_equal(sbms_controller_take_state(&fx.ctl, &fx.meas), SBMS_CONTROLLER_STATE_SEQ_JUMP);
    }
    assert_int_equal(fx.ctl.ncand, SBMS_CONTROLLER_CANDIDATES);
    fx.meas.seq = 100001;
    fx.meas.utime = 100001 * P;
    fx.meas.rx_utime = 6 * P;
    assert_int_equal(sbms_controller_take_state(&fx.ctl, &fx.meas), SBMS_CONTROLLER_STATE_SEQ_JUMP);
    assert_int_equal(fx.ctl.cands[0].count, 2);
    fx.meas.seq = 90000000;
    fx.meas.utime = 90000000 * (int64_t)P;
    fx.meas.rx_utime = 7 * P;
    assert_int_equal(sbms_controller_take_state(&fx.ctl, &fx.meas), SBMS_CONTROLLER_STATE_SEQ_JUMP);
    assert_int_equal(fx.ctl.ncand, SBMS_CONTROLLER_CANDIDATES);
    assert_int_equal(fx.ctl.cands[1].seq, 90000000);
    assert_int_equal(fx.ctl.cands[1].count, 1);
    assert_int_equal(fx.ctl.cands[0].seq, 100001);
    assert_int_equal(fx.ctl.cands[0].count, 2);
    assert_int_equal(fx.ctl.cands[2].seq, 300000);
    assert_int_equal(fx.ctl.counters.states_seq_jumps, SBMS_CONTROLLER_CANDIDATES + 2);
    assert_int_equal(fx.ctl.counters.resyncs, 0);
}

/* Verifies: SBMS-GOAL-004 */
static void test_joint_goal_beyond_the_torque_margin_names_its_shortest_duration(void **state)
{
    /* joint 0 by 0.05 rad in 0.1 s (0.94 rad/s at most: within its limit) needs more than
     * 0.8 tau_max along the path. Without
     * gravity the feedforward along a fixed path scales as 1/T^2, so the verdict's
     * min_duration_s is exact: a goal of that duration x (1 + 1e-6) is accepted, x (1 -
     * 1e-3) is INFEASIBLE again; tau_allowed is 0.8 x 20 N m */
    double q[6], t_min;
    int k;
    (void)state;
    init();
    cycles(0, 2);
    memcpy(q, q_home, sizeof q);
    q[0] += 0.05;
    assert_int_equal(goal(q, 0.1, 0), SBMS_OK);
    cycle_k(2);
    assert_int_equal(fx.ctl.verdict.status, SBMS_CONTROLLER_GOAL_INFEASIBLE);
    print_message("0.05 rad in 0.1 s: joint %d needs %.4g N m of %.4g allowed; shortest duration %.6f s\n",
                  fx.ctl.verdict.joint, fx.ctl.verdict.tau_needed_Nm, fx.ctl.verdict.tau_allowed_Nm,
                  fx.ctl.verdict.min_duration_s);
    assert_true(fx.ctl.verdict.joint >= 0 && fx.ctl.verdict.joint < 6);
    fx_assert_close(fx.ctl.verdict.tau_allowed_Nm, 16.0, 1e-15, 0.0, "tau allowed", 0);
    assert_true(fx.ctl.verdict.tau_needed_Nm > 16.0);
    t_min = fx.ctl.verdict.min_duration_s;
    fx_assert_close(t_min, 0.1 * sqrt(fx.ctl.verdict.tau_needed_Nm / 16.0), 1e-12, 0.0, "min duration", 0);
    assert_int_equal(fx.ctl.counters.goals_infeasible, 1);
    assert_int_equal(fx.out.mode, SBMS_CONTROLLER_IDLE);
    assert_int_equal(goal(q, t_min * (1.0 - 1e-3), 0), SBMS_OK);
    cycle_k(3);
    assert_int_equal(fx.ctl.verdict.status, SBMS_CONTROLLER_GOAL_INFEASIBLE);
    assert_int_equal(goal(q, t_min * (1.0 + 1e-6), 0), SBMS_OK);
    cycle_k(4);
    assert_int_equal(fx.ctl.verdict.status, SBMS_CONTROLLER_GOAL_ACCEPTED);
    assert_int_equal(fx.out.mode, SBMS_CONTROLLER_TRACKING);
    for (k = 0; k < 6; ++k) {
        assert_true(fx.out.q_des_rad[k] == fx.meas.q_rad[k]);
    }
}

/* Verifies: SBMS-TSK-011, SBMS-GOAL-005 */
static void test_a_failing_replan_from_the_measured_q_flies_the_planned_path(void **state)
{
    /* the quintic from the q measured at acceptance is planned again; a planner that
     * refuses it then (injected: the second sbms_traj_plan of the goal) leaves the
     * planned, checked path: accepted, TRACKING along plan_traj */
    (void)state;
    init();
    cycles(0, 2);
    inj.traj_fail = 1;
    inj.traj_skip = 1;
    {
        double q[6];
        memcpy(q, q_home, sizeof q);
        q[1] += 0.2;
        assert_int_equal(goal(q, 2.0, 0), SBMS_OK);
    }
    cycle_k(2);
    assert_true(inj.traj_fail == 0);          /* the injection was used: two plans */
    assert_int_equal(fx.ctl.verdict.status, SBMS_CONTROLLER_GOAL_ACCEPTED);
    assert_int_equal(fx.out.mode, SBMS_CONTROLLER_TRACKING);
    assert_memory_equal(&fx.ctl.traj, &fx.ctl.plan_traj, sizeof fx.ctl.traj);
    fx_assert_close(fx.ctl.traj.q_goal_rad[1], q_home[1] + 0.2, 0.0, 0.0, "goal", 1);
}

/* the end-effector position of the fixture's state (q_home, base at the origin) */
static void home_ee(double p[3])
{
    static sbms_rac_ws_t ws;
    const double zero[SBMS_MAX_DOF] = {0};
    assert_int_equal(sbms_dyn_eval(&fx.model, fx.meas.q_rad, zero, NULL, &ws.dyn), SBMS_OK);
    assert_int_equal(sbms_jac_ee(&ws.dyn.kin, &ws.dyn.mass, &ws.jac), SBMS_OK);
    assert_int_equal(sbms_task_eval(&ws.dyn.kin, &ws.dyn.mass, &ws.dyn.bias, &ws.jac, zero, fx.meas.p_I_b,
                                    fx.meas.quat_I_b, &ws.task), SBMS_OK);
    memcpy(p, ws.task.p_I_ee, sizeof(double) * 3);
}

/* Verifies: SBMS-SUP-005, SBMS-TSK-007 */
static void test_task_law_failure_decides_on_its_flag_alone(void **state)
{
    /* TRACKING an end-effector goal; the task law fails (injected) once with no flag of
     * its own: a law failure with DYNAMICS added, FAULT, zero torque; on a second run it
     * fails with NONFINITE_INPUT: that flag, no DYNAMICS */
    double p[3];
    int pass, j;
    (void)state;
    for (pass = 0; pass < 2; ++pass) {
        init();
        fx.meas.have_base_pose = 1;
        fx.meas.quat_I_b[0] = 1.0;
        cycles(0, 2);
        home_ee(p);
        p[0] += 0.01;
        assert_int_equal(ee_goal(p, NULL, 4.0, 0), SBMS_OK);
        cycles(2, 5);
        assert_int_equal(fx.ctl.verdict.status, SBMS_CONTROLLER_GOAL_ACCEPTED);
        assert_true(fx.out.task == 1);
        inj.rac_fail = 1;
        inj.rac_faults = pass == 0 ? 0u : SBMS_FAULT_NONFINITE_INPUT;
        cycle_k(7);
        assert_int_equal(fx.out.mode, SBMS_CONTROLLER_FAULT);
        assert_int_equal(fx.ctl.counters.law_failures, 1);
        assert_true(fx.out.task == 0);
        if (pass == 0) {
            assert_true((fx.out.faults & SBMS_FAULT_DYNAMICS) != 0u);
        } else {
            assert_true((fx.out.faults & SBMS_FAULT_DYNAMICS) == 0u);
            assert_true((fx.out.faults & SBMS_FAULT_NONFINITE_INPUT) != 0u);
        }
        for (j = 0; j < 6; ++j) {
            assert_true(fx.out.tau_Nm[j] == 0.0);
        }
    }
}

/* Verifies: SBMS-TSK-007, SBMS-SUP-005 */
static void test_ee_goal_from_a_violent_state_fails_its_prediction(void **state)
{
    /* a plausible state (every |qd| below state_max_abs = 1000) with every joint at
     * 900 rad/s: the prediction of the motion from it leaves the finite numbers (the
     * centrifugal terms grow as qd^2 per RK4 stage): PLAN_FAILED, the mode unchanged */
    double p[3];
    int j;
    (void)state;
    init();
    fx.meas.have_base_pose = 1;
    fx.meas.quat_I_b[0] = 1.0;
    home_ee(p);
    p[0] += 0.01;
    for (j = 0; j < 6; ++j) {
        fx.meas.qd_rad_s[j] = 900.0;
    }
    cycles(0, 2);
    assert_int_equal(ee_goal(p, NULL, 4.0, 0), SBMS_OK);
    cycle_k(2);
    print_message("ee goal from qd = 900 rad/s: %s\n", sbms_controller_goal_status_str(fx.ctl.verdict.status));
    assert_int_equal(fx.ctl.verdict.status, SBMS_CONTROLLER_GOAL_PLAN_FAILED);
    assert_int_equal(fx.out.mode, SBMS_CONTROLLER_IDLE);
    assert_int_equal(fx.ctl.counters.ee_goals_accepted, 0);
}

/* Verifies: SBMS-TSK-011, SBMS-TSK-007, SBMS-GOAL-004 */
static void test_planner_failures_after_the_checks_reject_the_goal(void **state)
{
    /* the planners refuse, one at a time (injected), what the supervisor validated: the
     * line of an end-effector goal at its start (MALFORMED, no plan started) or at its
     * acceptance (PLAN_FAILED), the start of its prediction, the start or a step of a
     * joint goal's base-rotation prediction (PLAN_FAILED); each leaves IDLE as it was */
    static const struct {
        fn_t fn;
        int skip;
        int ee;
        sbms_controller_goal_status_t verdict;
        int plans;
    } cases[] = {
        {FN_LINE_PLAN, 0, 1, SBMS_CONTROLLER_GOAL_MALFORMED, 0},
        {FN_LINE_PLAN, 1, 1, SBMS_CONTROLLER_GOAL_PLAN_FAILED, 1},
        {FN_PRED_BEGIN, 0, 1, SBMS_CONTROLLER_GOAL_PLAN_FAILED, 0},
        {FN_JOINT_BEGIN, 0, 0, SBMS_CONTROLLER_GOAL_PLAN_FAILED, 1},
        {FN_JOINT_ADVANCE, 0, 0, SBMS_CONTROLLER_GOAL_PLAN_FAILED, 1},
    };
    double p[3], q[6];
    size_t k;
    int j;
    (void)state;
    for (k = 0; k < sizeof cases / sizeof cases[0]; ++k) {
        init();
        fx.meas.have_base_pose = 1;
        fx.meas.quat_I_b[0] = 1.0;
        cycles(0, 2);
        home_ee(p);
        p[0] += 0.01;
        memcpy(q, q_home, sizeof q);
        q[1] += 0.1;
        fail_call.fn = cases[k].fn;
        fail_call.skip = cases[k].skip;
        fail_call.used = 0;
        assert_int_equal(cases[k].ee ? ee_goal(p, NULL, 4.0, 0) : goal(q, 4.0, 0), SBMS_OK);
        cycle_k(2);
        if (!fail_call.used || fx.ctl.verdict.status != cases[k].verdict) {
            fail_msg("case %d: injected %d, verdict %s", (int)k, fail_call.used,
                     sbms_controller_goal_status_str(fx.ctl.verdict.status));
        }
        assert_int_equal(fx.ctl.counters.plans_started, cases[k].plans);
        assert_int_equal(fx.ctl.counters.goals_rejected, 1);
        assert_int_equal(fx.out.mode, SBMS_CONTROLLER_IDLE);
        assert_true(fx.out.planning == 0 && fx.out.task == 0);
        assert_true((fx.out.faults & SBMS_FAULT_BAD_GOAL) != 0u);
        for (j = 0; j < 6; ++j) {
            assert_true(fx.out.tau_Nm[j] == 0.0);
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_config_default_derives_each_limit_from_the_period, setup),
        cmocka_unit_test_setup(test_init_rejects_each_configuration_field_alone, setup),
        cmocka_unit_test_setup(test_mode_and_verdict_names, setup),
        cmocka_unit_test_setup(test_null_arguments_are_refused_without_writing, setup),
        cmocka_unit_test_setup(test_self_test_fails_on_each_wrong_answer_of_the_law, setup),
        cmocka_unit_test_setup(test_output_guard_decides_on_each_condition_alone, setup),
        cmocka_unit_test_setup(test_goal_staleness_decides_on_each_condition_alone, setup),
        cmocka_unit_test_setup(test_goal_the_planner_cannot_follow_is_rejected, setup),
        cmocka_unit_test_setup(test_goal_acceptance_decides_on_each_condition_alone, setup),
        cmocka_unit_test_setup(test_idle_hold_decides_on_each_condition_alone, setup),
        cmocka_unit_test_setup(test_abort_beyond_a_limit_decides_on_each_condition_alone, setup),
        cmocka_unit_test_setup(test_saturation_abort_and_end_of_motion_decide_on_each_condition_alone, setup),
        cmocka_unit_test_setup(test_braking_ends_when_every_joint_is_slow, setup),
        cmocka_unit_test_setup(test_receive_stamp_from_the_future_is_a_clock_error, setup),
        cmocka_unit_test_setup(test_utime_difference_saturates_at_int64_max, setup),
        cmocka_unit_test_setup(test_realtime_time_warp_decides_on_each_condition_alone, setup),
        cmocka_unit_test_setup(test_lockstep_time_warp_decides_on_each_condition_alone, setup),
        cmocka_unit_test_setup(test_lockstep_answers_each_rejection_kind_alone_with_stream, setup),
        cmocka_unit_test_setup(test_implausible_state_decides_on_each_field_alone, setup),
        cmocka_unit_test_setup(test_a_repeated_stray_does_not_count_twice_towards_adoption, setup),
        cmocka_unit_test_setup(test_resync_on_an_invalid_state_is_still_a_resync, setup),
        cmocka_unit_test_setup(test_lockstep_rejected_state_before_any_valid_state, setup),
        cmocka_unit_test_setup(test_init_rejects_each_task_space_field_alone, setup),
        cmocka_unit_test_setup(test_ee_goal_admission_decides_on_each_condition_alone, setup),
        cmocka_unit_test_setup(test_the_least_recently_touched_candidate_is_replaced, setup),
        cmocka_unit_test_setup(test_joint_goal_beyond_the_torque_margin_names_its_shortest_duration, setup),
        cmocka_unit_test_setup(test_a_failing_replan_from_the_measured_q_flies_the_planned_path, setup),
        cmocka_unit_test_setup(test_task_law_failure_decides_on_its_flag_alone, setup),
        cmocka_unit_test_setup(test_ee_goal_from_a_violent_state_fails_its_prediction, setup),
        cmocka_unit_test_setup(test_planner_failures_after_the_checks_reject_the_goal, setup),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
