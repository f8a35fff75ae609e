/*
 * controller.c - the controller object: configuration, init, self test, and the cycle
 * (sbms_controller_update) as its stages in order: acquire -> supervise (supervisor.c, the
 * table) -> law (laws.c) -> supervise after the law -> output guard. The state stream is
 * stream.c, goal admission goal.c, planning plan.c (controller_internal.h).
 *
 * See controller.h for the modes, the watchdog and the goal rules. Everything here is
 * allocation-free and reads no clock; time comes in as now_us.
 */
#include "controller_internal.h"

#include <math.h>
#include <string.h>

/* the default watchdog (controller.h): 3 periods stale, 50 ms without any state */
#define DEFAULT_STALE_PERIODS 3
#define DEFAULT_NO_STATE_US 50000
#define DEFAULT_RECOVER_COUNT 10
/* the stream and the goals (controller.h) */
#define DEFAULT_MAX_SEQ_GAP 1000
#define DEFAULT_WARP_PERIODS 10
#define DEFAULT_GOAL_TAU_MARGIN ((sbms_real)0.8)
#define DEFAULT_GOAL_SAMPLES 64
#define DEFAULT_ABORT_SATURATED_US 50000
#define DEFAULT_ABORT_Q_MARGIN_RAD ((sbms_real)0.05)
#define DEFAULT_STOP_QD_RAD_S ((sbms_real)0.05)
#define DEFAULT_GOAL_MAX_AGE_US 10000000
#define DEFAULT_STATE_MAX_ABS ((sbms_real)1000)
#define DEFAULT_GOAL_BASE_ROT_STEPS 64
#define DEFAULT_EE_WN_RAD_S ((sbms_real)10)
/* the reference arm's (table1's) thresholds, scaled for the model at init (sbms/rac.h) */
#define DEFAULT_EE_SIGMA0 SBMS_RAC_SIGMA0_REF
#define DEFAULT_EE_LAMBDA_MAX SBMS_RAC_LAMBDA_MAX_REF
#define DEFAULT_EE_SIGMA_MIN SBMS_RAC_SIGMA_MIN_REF
#define DEFAULT_EE_REACH_TOL_M ((sbms_real)1e-3)
#define DEFAULT_EE_SETTLE_S ((sbms_real)2)
#define DEFAULT_EE_PRED_STEPS 500
#define DEFAULT_PLAN_Q_TOL_RAD ((sbms_real)0.05)
const char *sbms_controller_mode_str(sbms_controller_mode_t mode)
{
    switch (mode) {
    case SBMS_CONTROLLER_IDLE: return "idle";
    case SBMS_CONTROLLER_TRACKING: return "tracking";
    case SBMS_CONTROLLER_HOLD: return "hold";
    case SBMS_CONTROLLER_FAULT: return "fault";
    default: return "?";
    }
}

sbms_status_t sbms_controller_config_default(sbms_controller_config_t *config, int64_t period_us)
{
    if (config == NULL || period_us <= 0) {
        return SBMS_E_ARG;
    }
    memset(config, 0, sizeof(*config));
    config->period_us = period_us;
    config->stale_limit_us = DEFAULT_STALE_PERIODS * period_us;
    config->no_state_limit_us = DEFAULT_NO_STATE_US;
    if (config->no_state_limit_us < config->stale_limit_us) {
        config->no_state_limit_us = config->stale_limit_us;
    }
    config->recover_count = DEFAULT_RECOVER_COUNT;
    config->assume_zero_momentum = 0;
    config->idle_hold = 0;
    config->lockstep = 0;
    config->max_seq_gap = DEFAULT_MAX_SEQ_GAP;
    config->warp_tolerance_us = DEFAULT_WARP_PERIODS * period_us;
    if (config->warp_tolerance_us < config->no_state_limit_us) {
        config->warp_tolerance_us = config->no_state_limit_us;
    }
    config->goal_tau_margin = DEFAULT_GOAL_TAU_MARGIN;
    config->goal_samples = DEFAULT_GOAL_SAMPLES;
    config->abort_saturated_cycles = (int)(DEFAULT_ABORT_SATURATED_US / period_us);
    if (config->abort_saturated_cycles < 1) {
        config->abort_saturated_cycles = 1;
    }
    config->abort_q_margin_rad = DEFAULT_ABORT_Q_MARGIN_RAD;
    config->stop_qd_rad_s = DEFAULT_STOP_QD_RAD_S;
    config->goal_max_age_us = DEFAULT_GOAL_MAX_AGE_US;
    config->state_max_abs = DEFAULT_STATE_MAX_ABS;
    config->goal_base_rot_max_rad = SBMS_CTL_ZERO;
    config->goal_radius_min = SBMS_CTL_ZERO;
    config->goal_base_rot_steps = DEFAULT_GOAL_BASE_ROT_STEPS;
    config->ee_wn_rad_s = DEFAULT_EE_WN_RAD_S;
    config->ee_sigma0 = DEFAULT_EE_SIGMA0;
    config->ee_lambda_max = DEFAULT_EE_LAMBDA_MAX;
    config->ee_sigma_min = DEFAULT_EE_SIGMA_MIN;
    config->ee_thresholds_scaled = 1;
    config->ee_reach_tol_m = DEFAULT_EE_REACH_TOL_M;
    config->ee_settle_s = DEFAULT_EE_SETTLE_S;
    config->ee_pred_steps = DEFAULT_EE_PRED_STEPS;
    config->plan_steps_per_cycle = SBMS_CONTROLLER_PLAN_STEPS_DEFAULT;
    config->plan_q_tol_rad = DEFAULT_PLAN_Q_TOL_RAD;
    config->plan_lockstep = 0;
    return SBMS_OK;
}

sbms_status_t sbms_controller_init(sbms_controller_t *self, const sbms_model_t *model,
                                   const sbms_ctrl_gains_t *gains,
                                   const sbms_controller_config_t *config)
{
    sbms_controller_config_t cfg;
    if (self == NULL || model == NULL || gains == NULL) {
        return SBMS_E_ARG;
    }
    if (sbms_ctrl_gains_check(gains, model) != SBMS_OK) {
        return SBMS_E_ARG;
    }
    if (config != NULL) {
        cfg = *config;
    } else {
        (void)sbms_controller_config_default(&cfg, 1000);
    }
    if (cfg.period_us <= 0 || cfg.stale_limit_us < cfg.period_us
        || cfg.no_state_limit_us < cfg.stale_limit_us || cfg.recover_count < 1
        || cfg.max_seq_gap < 1 || cfg.warp_tolerance_us < cfg.period_us
        || !(cfg.goal_tau_margin > SBMS_CTL_ZERO && cfg.goal_tau_margin <= (sbms_real)1)
        || cfg.goal_samples < 2 || cfg.goal_samples > SBMS_CTRL_PLAN_SAMPLES_MAX
        || cfg.abort_saturated_cycles < 1 || !(cfg.abort_q_margin_rad >= SBMS_CTL_ZERO)
        || !isfinite(cfg.abort_q_margin_rad) || !(cfg.stop_qd_rad_s > SBMS_CTL_ZERO) || !isfinite(cfg.stop_qd_rad_s)
        || cfg.goal_max_age_us < 0 || !(cfg.state_max_abs > SBMS_CTL_ZERO) || !isfinite(cfg.state_max_abs)
        || !(cfg.goal_base_rot_max_rad >= SBMS_CTL_ZERO) || !isfinite(cfg.goal_base_rot_max_rad)
        || !(cfg.goal_radius_min >= SBMS_CTL_ZERO) || !isfinite(cfg.goal_radius_min)
        || cfg.goal_base_rot_steps < 1 || cfg.goal_base_rot_steps > SBMS_CTRL_PLAN_SAMPLES_MAX
        || !(cfg.ee_wn_rad_s > SBMS_CTL_ZERO) || !isfinite(cfg.ee_wn_rad_s) || !(cfg.ee_sigma0 > SBMS_CTL_ZERO)
        || !isfinite(cfg.ee_sigma0) || !(cfg.ee_lambda_max >= SBMS_CTL_ZERO) || !isfinite(cfg.ee_lambda_max)
        || !(cfg.ee_sigma_min >= SBMS_CTL_ZERO) || !isfinite(cfg.ee_sigma_min) || !(cfg.ee_reach_tol_m > SBMS_CTL_ZERO)
        || !isfinite(cfg.ee_reach_tol_m) || !(cfg.ee_settle_s >= SBMS_CTL_ZERO) || !isfinite(cfg.ee_settle_s)
        || cfg.ee_pred_steps < 1 || cfg.ee_pred_steps > SBMS_CONTROLLER_EE_PRED_MAX
        || cfg.plan_steps_per_cycle < 0 || !(cfg.plan_q_tol_rad > SBMS_CTL_ZERO) || !isfinite(cfg.plan_q_tol_rad)
        || (cfg.ee_thresholds_scaled != 0 && cfg.ee_thresholds_scaled != 1)) {
        return SBMS_E_ARG;
    }
    if (cfg.ee_thresholds_scaled) {
        /* the reference arm's thresholds for this model, once (exactly them on table1) */
        sbms_rac_thresholds_t th;
        th.sigma0 = cfg.ee_sigma0;
        th.lambda_max = cfg.ee_lambda_max;
        th.sigma_min = cfg.ee_sigma_min;
        if (sbms_rac_thresholds_for_model(model, &th, &th) != SBMS_OK) {
            return SBMS_E_ARG;
        }
        cfg.ee_sigma0 = th.sigma0;
        cfg.ee_lambda_max = th.lambda_max;
        cfg.ee_sigma_min = th.sigma_min;
        cfg.ee_thresholds_scaled = 0;
    }

    memset(self, 0, sizeof(*self));
    self->model = model;
    self->gains = *gains;
    self->config = cfg;
    self->mode = SBMS_CONTROLLER_IDLE;
    self->last_seq = INT64_MIN;
    self->verdict.joint = -1;
    self->taken = SBMS_CONTROLLER_STATE_NONE;
    return SBMS_OK;
}

sbms_status_t sbms_controller_self_test(sbms_controller_t *self)
{
    sbms_real q[SBMS_MAX_DOF] = {0}, qd[SBMS_MAX_DOF] = {0}, tau[SBMS_MAX_DOF];
    sbms_real twist[6] = {0, 0, 0, 0, 0, 0};
    sbms_ctrl_out_t law;
    sbms_status_t st;
    int n, j;

    if (self == NULL || self->model == NULL || self->gains.n != self->model->n) {
        return SBMS_E_ARG;
    }
    n = self->model->n;

    /* the law at rest: reference = state, qd = 0, so tau = c*(q, 0) = 0 */
    st = sbms_ctrl_step(self->model, &self->gains, q, qd, twist, q, qd, qd, &self->ws, tau, &law);
    if (st != SBMS_OK) {
        return st;
    }
    for (j = 0; j < n; ++j) {
        if (!isfinite(tau[j]) || fabs((double)tau[j]) > (double)self->gains.tau_max_Nm[j]) {
            return SBMS_E_NONFINITE;
        }
    }
    if (law.saturated != 0u || (law.faults & ~(unsigned)(SBMS_FAULT_LIMIT_Q | SBMS_FAULT_LIMIT_QD)) != 0u) {
        return SBMS_E_NONFINITE;
    }

    /* the fault path: a non-finite state gives zero torque and the flag */
    q[0] = (sbms_real)NAN;
    st = sbms_ctrl_step(self->model, &self->gains, q, qd, twist, qd, qd, qd, &self->ws, tau, &law);
    if (st == SBMS_OK || (law.faults & SBMS_FAULT_NONFINITE_INPUT) == 0u) {
        return SBMS_E_NONFINITE;
    }
    for (j = 0; j < n; ++j) {
        if (tau[j] != SBMS_CTL_ZERO) {
            return SBMS_E_NONFINITE;
        }
    }
    return SBMS_OK;
}

/* the base rotation of the current motion: predicted at acceptance, measured since */
static void put_base_rotation(const sbms_controller_t *self, sbms_controller_output_t *out)
{
    sbms_real rv[3];
    out->base_rot_pred_rad = self->goal_pred.angle_rad;
    out->radius_min_pred = self->goal_pred.radius_min;
    out->base_rot_meas_rad = (sbms_real)-1;
    if (!out->task) {
        out->base_rot_pred_now_rad = (sbms_real)-1;
    }
    if (self->have_quat_accept && self->meas.have_base_pose
        && sbms_task_quat_error(self->meas.quat_I_b, self->quat_accept, rv) == SBMS_OK) {
        out->base_rot_meas_rad = (sbms_real)sqrt((double)(rv[0] * rv[0] + rv[1] * rv[1] + rv[2] * rv[2]));
    }
}

/* lockstep: the answer to a rejected state, the candidate's latest (zero torque, STREAM,
 * nothing else moves) */
static void answer_rejected(sbms_controller_t *self, sbms_controller_output_t *out)
{
    const int n = self->model->n;
    self->pending_flags &= ~(unsigned)SBMS_FAULT_STREAM;
    out->utime = self->clock_us;
    out->state_seq = self->cand_seq;
    out->state_utime = self->cand_utime;
    if (self->have_state) {
        sbms_law_set_point(self->meas.q_rad, n, out);
    }
    out->mode = self->mode;
    out->faults = SBMS_FAULT_STREAM | SBMS_FAULT_STALE_STATE | self->latched;
    put_base_rotation(self, out);
    self->counters.states_stale++;
}

/* the first of a cycle: every field of out written, whatever happens below */
static void cycle_begin(sbms_controller_t *self, sbms_controller_output_t *out)
{
    memset(out, 0, sizeof(*out));
    out->seq = self->cmd_seq++;
    out->state_seq = -1;
    out->n = self->model->n;
    self->counters.cycles++;
}

/* stage 1, acquire: the states taken since the last cycle; fresh, valid, how old. 0 when
 * the cycle is answered already (lockstep: a rejected state). */
static int acquire(sbms_controller_t *self, const sbms_controller_meas_t *meas, int64_t now_us,
                   sbms_ctl_cycle_t *cy, sbms_controller_output_t *out)
{
    sbms_controller_state_result_t taken;
    if (meas != NULL) {
        (void)sbms_controller_take_state(self, meas);
    }
    taken = self->taken;
    self->taken = SBMS_CONTROLLER_STATE_NONE;
    if (self->config.lockstep) {
        now_us = self->clock_us;                  /* simulation time of the accepted states */
        if (taken == SBMS_CONTROLLER_STATE_OUT_OF_ORDER || taken == SBMS_CONTROLLER_STATE_SEQ_JUMP
            || taken == SBMS_CONTROLLER_STATE_TIME_WARP) {
            answer_rejected(self, out);
            return 0;
        }
    }
    memset(cy, 0, sizeof(*cy));
    cy->now_us = now_us;
    out->utime = now_us;
    cy->fresh = self->fresh_pending;
    cy->flags = self->pending_flags;
    cy->danger = self->pending_danger;
    self->fresh_pending = 0;
    self->pending_flags = 0u;
    self->pending_danger = 0u;
    if (!cy->fresh) {
        cy->flags |= SBMS_FAULT_STALE_STATE;      /* answering an old state (or none) */
        self->counters.states_stale++;
    }
    if (!self->have_state) {
        cy->flags |= SBMS_FAULT_NO_STATE;         /* nothing to answer yet */
    } else if (!self->config.lockstep) {
        const int64_t age_us = sbms_ctl_sub_sat(now_us, self->meas.rx_utime);
        if (age_us < -self->config.period_us) {
            /* a receive stamp from the future: not this clock; never trust it as fresh */
            self->counters.clock_errors++;
            cy->danger |= SBMS_FAULT_STALE_STATE;
        }
        if (age_us > self->config.stale_limit_us) {
            cy->danger |= SBMS_FAULT_STALE_STATE;
        }
        if (age_us > self->config.no_state_limit_us) {
            cy->danger |= SBMS_FAULT_NO_STATE;
        }
    }
    if (self->have_stream) {
        out->state_seq = self->last_seq;          /* the stream's latest message, used or invalid */
        out->state_utime = self->last_utime;
    }
    cy->flags |= cy->danger;
    return 1;
}

/* stage 4, output: the torque only if the law ran, then the final guard; the telemetry */
static void output_guard(sbms_controller_t *self, sbms_ctl_cycle_t *cy, sbms_controller_output_t *out)
{
    const int n = self->model->n;
    int j;
    if (!cy->run_law) {
        sbms_ctl_vec_zero(out->tau_Nm, n);
        out->saturated = 0u;
    }
    for (j = 0; j < n; ++j) {
        const sbms_real t = out->tau_Nm[j];
        if (!isfinite(t) || t > self->gains.tau_max_Nm[j] || t < -self->gains.tau_max_Nm[j]) {
            sbms_ctl_vec_zero(out->tau_Nm, n);
            out->saturated = 0u;
            cy->flags |= SBMS_FAULT_NONFINITE_TORQUE;
            self->counters.guard_trips++;
            break;
        }
    }
    if (self->have_state) {
        for (j = 0; j < n; ++j) {
            out->q_err_rad[j] = out->q_des_rad[j] - self->meas.q_rad[j];
            out->qd_err_rad_s[j] = out->qd_des_rad_s[j] - self->meas.qd_rad_s[j];
        }
    }
    if (out->saturated != 0u) {
        self->counters.saturated_cycles++;
    }
    out->fresh = cy->fresh;
    out->mode = self->mode;
    out->faults = cy->flags | self->latched;
    out->planning = self->plan_phase != SBMS_CTL_PLAN_NONE;
    out->plan_steps = cy->plan_steps;
    put_base_rotation(self, out);
}

void sbms_controller_update(sbms_controller_t *self, const sbms_controller_meas_t *meas,
                            int64_t now_us, sbms_controller_output_t *out)
{
    sbms_ctl_cycle_t cy;
    if (self == NULL || out == NULL || self->model == NULL) {
        return;
    }
    cycle_begin(self, out);
    if (!acquire(self, meas, now_us, &cy, out)) {                 /* 1. acquire */
        return;
    }
    (void)sbms_sup_run(self, &cy, SBMS_SUP_BEFORE_LAW);           /* 2. supervise */
    sbms_law_run(self, &cy, out);                                 /* 3. the law of the mode */
    (void)sbms_sup_run(self, &cy, SBMS_SUP_AFTER_LAW);            /*    its failure, saturation */
    output_guard(self, &cy, out);                                 /* 4. output guard */
}
