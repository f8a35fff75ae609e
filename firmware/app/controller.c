/*
 * controller.c - the joint controller: acquire -> supervisor -> control law -> output.
 *
 * See controller.h for the modes, the watchdog and the goal rules. Everything here is
 * allocation-free and reads no clock; time comes in as now_us.
 */
#include "controller.h"

#include <math.h>
#include <string.h>

#include "sbms/la.h"

#define ZERO ((sbms_real)0)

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
/* plan phases (sbms_controller_t.plan_phase) */
#define PLAN_NONE 0
#define PLAN_JOINT_TORQUE 1
#define PLAN_JOINT_PATH 2
#define PLAN_EE 3
/* plan_steps_per_cycle = 0: no limit */
#define PLAN_UNLIMITED 0x40000000

/* 1 if every one of the n values is within [-bound, bound] (NaN is not) */
static int all_within(const sbms_real *x, int n, sbms_real bound)
{
    int j;
    for (j = 0; j < n; ++j) {
        if (!(x[j] >= -bound && x[j] <= bound)) {
            return 0;
        }
    }
    return 1;
}

/* is q a unit quaternion from outside, within SBMS_CONTROLLER_QUAT_NORM_TOL? Finite, every
 * |q_k| <= 2 (checked before any square, so that no product can overflow), then
 * |norm - 1| within the tolerance */
static int quat_in_range(const sbms_real q[4])
{
    sbms_real nn;
    if (!sbms_la_all_finite(q, 4) || !all_within(q, 4, (sbms_real)2)) {
        return 0;
    }
    nn = (sbms_real)sqrt((double)(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]));
    return fabs((double)nn - 1.0) <= SBMS_CONTROLLER_QUAT_NORM_TOL;
}

/* a - b without signed overflow: saturates at the int64 range */
static int64_t sub_sat(int64_t a, int64_t b)
{
    if (b < 0 && a > INT64_MAX + b) {
        return INT64_MAX;
    }
    if (b > 0 && a < INT64_MIN + b) {
        return INT64_MIN;
    }
    return a - b;
}

static void vec_copy(sbms_real *dst, const sbms_real *src, int n)
{
    int j;
    for (j = 0; j < n; ++j) {
        dst[j] = src[j];
    }
}

static void vec_zero(sbms_real *dst, int n)
{
    int j;
    for (j = 0; j < n; ++j) {
        dst[j] = ZERO;
    }
}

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
    config->goal_base_rot_max_rad = ZERO;
    config->goal_radius_min = ZERO;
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
        || !(cfg.goal_tau_margin > ZERO && cfg.goal_tau_margin <= (sbms_real)1)
        || cfg.goal_samples < 2 || cfg.goal_samples > SBMS_CTRL_PLAN_SAMPLES_MAX
        || cfg.abort_saturated_cycles < 1 || !(cfg.abort_q_margin_rad >= ZERO)
        || !isfinite(cfg.abort_q_margin_rad) || !(cfg.stop_qd_rad_s > ZERO) || !isfinite(cfg.stop_qd_rad_s)
        || cfg.goal_max_age_us < 0 || !(cfg.state_max_abs > ZERO) || !isfinite(cfg.state_max_abs)
        || !(cfg.goal_base_rot_max_rad >= ZERO) || !isfinite(cfg.goal_base_rot_max_rad)
        || !(cfg.goal_radius_min >= ZERO) || !isfinite(cfg.goal_radius_min)
        || cfg.goal_base_rot_steps < 1 || cfg.goal_base_rot_steps > SBMS_CTRL_PLAN_SAMPLES_MAX
        || !(cfg.ee_wn_rad_s > ZERO) || !isfinite(cfg.ee_wn_rad_s) || !(cfg.ee_sigma0 > ZERO)
        || !isfinite(cfg.ee_sigma0) || !(cfg.ee_lambda_max >= ZERO) || !isfinite(cfg.ee_lambda_max)
        || !(cfg.ee_sigma_min >= ZERO) || !isfinite(cfg.ee_sigma_min) || !(cfg.ee_reach_tol_m > ZERO)
        || !isfinite(cfg.ee_reach_tol_m) || !(cfg.ee_settle_s >= ZERO) || !isfinite(cfg.ee_settle_s)
        || cfg.ee_pred_steps < 1 || cfg.ee_pred_steps > SBMS_CONTROLLER_EE_PRED_MAX
        || cfg.plan_steps_per_cycle < 0 || !(cfg.plan_q_tol_rad > ZERO) || !isfinite(cfg.plan_q_tol_rad)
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
        if (tau[j] != ZERO) {
            return SBMS_E_NONFINITE;
        }
    }
    return SBMS_OK;
}

const char *sbms_controller_goal_status_str(sbms_controller_goal_status_t status)
{
    switch (status) {
    case SBMS_CONTROLLER_GOAL_NONE: return "none";
    case SBMS_CONTROLLER_GOAL_ACCEPTED: return "accepted";
    case SBMS_CONTROLLER_GOAL_REPEATED: return "repeated";
    case SBMS_CONTROLLER_GOAL_STALE: return "stale";
    case SBMS_CONTROLLER_GOAL_MALFORMED: return "malformed";
    case SBMS_CONTROLLER_GOAL_IN_FAULT: return "in-fault";
    case SBMS_CONTROLLER_GOAL_LIMITS: return "limits";
    case SBMS_CONTROLLER_GOAL_INFEASIBLE: return "infeasible";
    case SBMS_CONTROLLER_GOAL_PLAN_FAILED: return "plan-failed";
    case SBMS_CONTROLLER_GOAL_BASE_ROTATION: return "base-rotation";
    case SBMS_CONTROLLER_GOAL_SINGULAR: return "singular";
    case SBMS_CONTROLLER_GOAL_NONFINITE: return "nonfinite";
    case SBMS_CONTROLLER_GOAL_ZERO_DURATION: return "zero-duration";
    case SBMS_CONTROLLER_GOAL_UNREACHABLE: return "unreachable";
    case SBMS_CONTROLLER_GOAL_NO_BASE_POSE: return "no-base-pose";
    case SBMS_CONTROLLER_GOAL_BAD_QUAT: return "bad-quaternion";
    case SBMS_CONTROLLER_GOAL_PLANNING: return "planning";
    case SBMS_CONTROLLER_GOAL_MOVED: return "moved";
    case SBMS_CONTROLLER_GOAL_OUT_OF_RANGE: return "out-of-range";
    default: return "?";
    }
}

/* writes the verdict on a goal */
static void set_verdict(sbms_controller_t *self, int64_t seq, sbms_controller_goal_status_t status, int joint)
{
    const int64_t count = self->verdict.count;
    memset(&self->verdict, 0, sizeof self->verdict);
    self->verdict.seq = seq;
    self->verdict.status = status;
    self->verdict.joint = joint;
    self->verdict.count = count + 1;
}

/* latches BAD_GOAL, counts a rejected goal and gives the verdict */
static void reject_goal(sbms_controller_t *self, int64_t seq, sbms_controller_goal_status_t status, int joint)
{
    self->latched |= SBMS_FAULT_BAD_GOAL;
    self->counters.goals_rejected++;
    set_verdict(self, seq, status, joint);
}

/* the slot of a goal sender in the seq table; -1 if it has none */
static int goal_sender_slot(const sbms_controller_t *self, int64_t sender)
{
    int k;
    for (k = 0; k < self->ngoal_senders; ++k) {
        if (self->goal_sender[k] == sender) {
            return k;
        }
    }
    return -1;
}

/* remembers the seq of a goal taken from sender: its slot, a free one, or the slot of the
 * sender heard from least recently. Returns the slot. */
static int goal_sender_note(sbms_controller_t *self, int64_t sender, int64_t seq)
{
    int k, slot = goal_sender_slot(self, sender);
    if (slot < 0 && self->ngoal_senders < SBMS_CONTROLLER_GOAL_SENDERS) {
        slot = self->ngoal_senders++;
    } else if (slot < 0) {
        slot = 0;
        for (k = 1; k < SBMS_CONTROLLER_GOAL_SENDERS; ++k) {
            if (self->goal_sender_used[k] < self->goal_sender_used[slot]) {
                slot = k;
            }
        }
    }
    self->goal_sender[slot] = sender;
    self->goal_sender_seq[slot] = seq;
    self->goal_sender_used[slot] = self->counters.goals_received;
    return slot;
}

/* the part of a goal's checks common to both kinds: counted as received; a missing goal
 * or a seq outside [0, SBMS_CONTROLLER_GOAL_SEQ_MAX] is malformed; idempotent per seq of
 * each sender (a repeat of the sender's last seq is acknowledged, an older seq of that
 * sender or an age beyond goal_max_age_us is stale; other senders' seqs play no part).
 * 1: go on with the goal's own checks; 0: decided, *st the status to return. */
static int goal_admit(sbms_controller_t *self, int present, int64_t sender, int64_t seq, int64_t age_us,
                      sbms_status_t *st)
{
    const int64_t max_age = self->config.goal_max_age_us;
    int slot;
    self->counters.goals_received++;
    if (!present) {
        reject_goal(self, -1, SBMS_CONTROLLER_GOAL_MALFORMED, -1);
        *st = SBMS_E_ARG;
        return 0;
    }
    if (seq < 0 || seq > SBMS_CONTROLLER_GOAL_SEQ_MAX) {
        reject_goal(self, seq, SBMS_CONTROLLER_GOAL_MALFORMED, -1);
        *st = SBMS_E_ARG;
        return 0;
    }
    slot = goal_sender_slot(self, sender);
    if (slot >= 0) {
        self->goal_sender_used[slot] = self->counters.goals_received;
    }
    if (slot >= 0 && seq == self->goal_sender_seq[slot]) {
        self->counters.goals_repeated++;
        set_verdict(self, seq, SBMS_CONTROLLER_GOAL_REPEATED, -1);
        *st = SBMS_OK;
        return 0;
    }
    if ((slot >= 0 && seq < self->goal_sender_seq[slot])
        || (max_age > 0 && (age_us > max_age || age_us < -max_age))) {
        self->counters.goals_stale++;
        reject_goal(self, seq, SBMS_CONTROLLER_GOAL_STALE, -1);
        *st = SBMS_E_ARG;
        return 0;
    }
    return 1;
}

sbms_status_t sbms_controller_set_goal(sbms_controller_t *self, const sbms_controller_goal_t *goal)
{
    sbms_status_t st;
    int n;
    if (self == NULL || self->model == NULL) {
        return SBMS_E_ARG;
    }
    if (!goal_admit(self, goal != NULL, goal != NULL ? goal->sender : 0, goal != NULL ? goal->seq : 0,
                    goal != NULL ? goal->age_us : 0, &st)) {
        return st;
    }
    n = self->model->n;
    if (goal->n != n) {
        reject_goal(self, goal->seq, SBMS_CONTROLLER_GOAL_MALFORMED, -1);
        return SBMS_E_SIZE;
    }
    if (!sbms_la_all_finite(goal->q_goal_rad, n) || !isfinite(goal->duration_s)) {
        reject_goal(self, goal->seq, SBMS_CONTROLLER_GOAL_MALFORMED, -1);
        return SBMS_E_NONFINITE;
    }
    if (!(goal->duration_s > ZERO)) {
        reject_goal(self, goal->seq, SBMS_CONTROLLER_GOAL_MALFORMED, -1);
        return SBMS_E_ARG;
    }
    if (!all_within(goal->q_goal_rad, n, self->config.state_max_abs)
        || !(goal->duration_s <= (sbms_real)SBMS_CONTROLLER_GOAL_DURATION_MAX_S)
        || !(goal->duration_s >= (sbms_real)SBMS_CONTROLLER_GOAL_DURATION_MIN_S)) {
        reject_goal(self, goal->seq, SBMS_CONTROLLER_GOAL_OUT_OF_RANGE, -1);
        return SBMS_E_ARG;
    }
    (void)goal_sender_note(self, goal->sender, goal->seq);
    self->goal = *goal;
    self->goal_pending = 1;
    self->ee_goal_pending = 0;          /* the latest goal of either kind wins */
    return SBMS_OK;
}

sbms_status_t sbms_controller_set_ee_goal(sbms_controller_t *self, const sbms_controller_ee_goal_t *goal)
{
    sbms_status_t st;
    if (self == NULL || self->model == NULL) {
        return SBMS_E_ARG;
    }
    self->counters.ee_goals_received++;
    if (!goal_admit(self, goal != NULL, goal != NULL ? goal->sender : 0, goal != NULL ? goal->seq : 0,
                    goal != NULL ? goal->age_us : 0, &st)) {
        return st;
    }
    if (!sbms_la_all_finite(goal->p_I, 3) || !isfinite(goal->duration_s)
        || (goal->have_quat && !sbms_la_all_finite(goal->quat_I, 4))) {
        reject_goal(self, goal->seq, SBMS_CONTROLLER_GOAL_NONFINITE, -1);
        return SBMS_E_NONFINITE;
    }
    if (!(goal->duration_s > ZERO)) {
        reject_goal(self, goal->seq, SBMS_CONTROLLER_GOAL_ZERO_DURATION, -1);
        return SBMS_E_ARG;
    }
    if (goal->have_quat && !quat_in_range(goal->quat_I)) {
        reject_goal(self, goal->seq, SBMS_CONTROLLER_GOAL_BAD_QUAT, -1);
        return SBMS_E_ARG;
    }
    if (!all_within(goal->p_I, 3, self->config.state_max_abs)
        || !(goal->duration_s <= (sbms_real)SBMS_CONTROLLER_GOAL_DURATION_MAX_S)
        || !(goal->duration_s >= (sbms_real)SBMS_CONTROLLER_GOAL_DURATION_MIN_S)) {
        reject_goal(self, goal->seq, SBMS_CONTROLLER_GOAL_OUT_OF_RANGE, -1);
        return SBMS_E_ARG;
    }
    (void)goal_sender_note(self, goal->sender, goal->seq);
    self->ee_goal = *goal;
    self->ee_goal_pending = 1;
    self->goal_pending = 0;
    return SBMS_OK;
}

/* enters FAULT (counted once per entry) and drops any progress towards recovery */
static void enter_fault(sbms_controller_t *self)
{
    if (self->mode != SBMS_CONTROLLER_FAULT) {
        self->mode = SBMS_CONTROLLER_FAULT;
        self->counters.fault_entries++;
    }
    self->good_streak = 0;
}

/* does a message with (seq, utime, rx) continue a stream whose latest message was
 * (ref_seq, ref_utime, ref_rx)? The result is ACCEPTED or the kind of rejection. */
static sbms_controller_state_result_t continues(const sbms_controller_t *self, int64_t ref_seq,
                                                int64_t ref_utime, int64_t ref_rx,
                                                const sbms_controller_meas_t *meas)
{
    const sbms_controller_config_t *c = &self->config;
    uint64_t gap;
    int64_t du;
    if (meas->seq < ref_seq) {
        return SBMS_CONTROLLER_STATE_OUT_OF_ORDER;
    }
    gap = (uint64_t)meas->seq - (uint64_t)ref_seq;      /* > 0, exact in unsigned */
    if (gap > (uint64_t)c->max_seq_gap) {
        return SBMS_CONTROLLER_STATE_SEQ_JUMP;
    }
    du = sub_sat(meas->utime, ref_utime);
    if (c->lockstep) {
        /* simulation time advances by one period per state, within half of that */
        const int64_t expect = (int64_t)gap * c->period_us;
        if (du < expect - expect / 2 || du > expect + expect / 2) {
            return SBMS_CONTROLLER_STATE_TIME_WARP;
        }
    } else {
        /* the plant's clock advances with the receive clock */
        const int64_t drx = sub_sat(meas->rx_utime, ref_rx);
        const int64_t skew = sub_sat(du, drx);
        if (du <= 0 || skew > c->warp_tolerance_us || skew < -c->warp_tolerance_us) {
            return SBMS_CONTROLLER_STATE_TIME_WARP;
        }
    }
    return SBMS_CONTROLLER_STATE_ACCEPTED;
}

/* counts a rejection by kind */
static void count_rejection(sbms_controller_t *self, sbms_controller_state_result_t kind)
{
    switch (kind) {
    case SBMS_CONTROLLER_STATE_OUT_OF_ORDER: self->counters.states_out_of_order++; break;
    case SBMS_CONTROLLER_STATE_SEQ_JUMP: self->counters.states_seq_jumps++; break;
    default: self->counters.states_time_warps++; break;
    }
}

/* the message becomes the stream's latest */
static void stream_advance(sbms_controller_t *self, const sbms_controller_meas_t *meas)
{
    self->have_stream = 1;
    self->last_seq = meas->seq;
    self->last_utime = meas->utime;
    self->last_rx_utime = meas->rx_utime;
}

/* classifies and keeps a state (sbms_controller_take_state without the bookkeeping) */
static sbms_controller_state_result_t take_state(sbms_controller_t *self, const sbms_controller_meas_t *meas)
{
    sbms_controller_state_result_t result = SBMS_CONTROLLER_STATE_ACCEPTED;
    const int n = self->model->n;
    if (self->have_stream) {
        sbms_controller_state_result_t kind;
        if (meas->seq == self->last_seq) {
            self->counters.states_repeated++;
            return SBMS_CONTROLLER_STATE_REPEATED;
        }
        kind = continues(self, self->last_seq, self->last_utime, self->last_rx_utime, meas);
        if (kind != SBMS_CONTROLLER_STATE_ACCEPTED) {
            /* rejected; followed as a candidate stream (a restarted plant?) */
            count_rejection(self, kind);
            self->pending_flags |= SBMS_FAULT_STREAM;
            {
                /* the candidate it continues, else a new one in place of the one whose
                   latest message is the oldest: a stream that goes on stays */
                int i, best = -1, lru = 0;
                sbms_controller_cand_t *c;
                for (i = 0; i < self->ncand; ++i) {
                    c = &self->cands[i];
                    if (c->seq == meas->seq) {
                        return kind;              /* a candidate's latest again */
                    }
                    if (best < 0
                        && continues(self, c->seq, c->utime, c->rx_utime, meas) == SBMS_CONTROLLER_STATE_ACCEPTED) {
                        best = i;
                    }
                    if (c->touched < self->cands[lru].touched) {
                        lru = i;
                    }
                }
                if (best < 0) {
                    best = self->ncand < SBMS_CONTROLLER_CANDIDATES ? self->ncand++ : lru;
                    self->cands[best].count = 0;
                }
                c = &self->cands[best];
                c->count++;
                c->seq = meas->seq;
                c->utime = meas->utime;
                c->rx_utime = meas->rx_utime;
                c->touched = ++self->cand_clock;
                self->cand_count = c->count;
            }
            self->have_cand = 1;
            self->cand_seq = meas->seq;
            self->cand_utime = meas->utime;
            self->cand_rx_utime = meas->rx_utime;
            if (self->cand_count < self->config.recover_count) {
                return kind;
            }
            /* a consistent stream of its own: adopt it, through FAULT */
            self->counters.resyncs++;
            self->pending_flags |= SBMS_FAULT_RESYNC;
            self->pending_danger |= SBMS_FAULT_RESYNC;
            result = SBMS_CONTROLLER_STATE_RESYNC;
        }
    }
    self->have_cand = 0;
    self->cand_count = 0;
    self->ncand = 0;
    stream_advance(self, meas);
    if (self->config.lockstep) {
        self->clock_us = meas->utime;
    }

    /* a message of the stream: checked once, whatever it holds */
    if (meas->n != n) {
        self->pending_flags |= SBMS_FAULT_SIZE;
        self->pending_danger |= SBMS_FAULT_SIZE;
        self->counters.states_invalid++;
        return result == SBMS_CONTROLLER_STATE_RESYNC ? result : SBMS_CONTROLLER_STATE_INVALID;
    }
    if (!all_within(meas->q_rad, n, self->config.state_max_abs)
        || !all_within(meas->qd_rad_s, n, self->config.state_max_abs)
        || !all_within(meas->base_twist, 6, self->config.state_max_abs)
        || (meas->have_base_pose
            && (!all_within(meas->p_I_b, 3, self->config.state_max_abs) || !quat_in_range(meas->quat_I_b)))) {
        /* non-finite, or finite but so large that the dynamics could overflow, or a base
         * attitude that is no unit quaternion */
        self->pending_flags |= SBMS_FAULT_NONFINITE_INPUT;
        self->pending_danger |= SBMS_FAULT_NONFINITE_INPUT;
        self->counters.states_invalid++;
        return result == SBMS_CONTROLLER_STATE_RESYNC ? result : SBMS_CONTROLLER_STATE_INVALID;
    }
    self->meas = *meas;
    self->have_state = 1;
    self->fresh_pending = 1;
    self->counters.states_fresh++;
    return result;
}

sbms_controller_state_result_t sbms_controller_take_state(sbms_controller_t *self,
                                                          const sbms_controller_meas_t *meas)
{
    if (self == NULL || self->model == NULL || meas == NULL) {
        return SBMS_CONTROLLER_STATE_NONE;
    }
    self->taken = take_state(self, meas);
    return self->taken;
}

/* the trajectory time of a cycle (s) */
static sbms_real traj_time_s(const sbms_controller_t *self, int64_t now_us)
{
    return (sbms_real)((double)sub_sat(now_us, self->traj_t0_us) * 1e-6);
}

static sbms_real norm3(const sbms_real v[3])
{
    return (sbms_real)sqrt((double)(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]));
}

/* A sphere about the system CoM that the end effector cannot leave at zero momentum:
 * |p_ee - p_G| <= |p_ee - p_j0| + |p_j0 - p_G| <= L + |b_0| + (M - m_0) / M (|b_0| + L),
 * L the sum of the link lengths |a_i| + |b_i| from joint 0 on (p_G fixed in space). */
static sbms_real reach_bound(const sbms_model_t *m)
{
    sbms_real L = ZERO, b0 = norm3(m->body_b[0]);
    int i;
    for (i = 1; i <= m->n; ++i) {
        L += norm3(m->body_a[i]) + norm3(m->body_b[i]);
    }
    return L + b0 + (m->mass_total_kg - m->body_mass[0]) / m->mass_total_kg * (b0 + L);
}

/* the common part of an accepted goal: TRACKING from now, latches cleared, verdict */
static void start_motion(sbms_controller_t *self, int64_t now_us, const sbms_task_joint_pred_t *pred)
{
    self->goal_pred = *pred;
    self->have_quat_accept = self->plan_have_pose;
    vec_copy(self->quat_accept, self->plan_quat0, 4);
    self->traj_t0_us = now_us;
    self->mode = SBMS_CONTROLLER_TRACKING;
    self->latched &= ~(unsigned)(SBMS_FAULT_BAD_GOAL | SBMS_FAULT_ABORTED | SBMS_FAULT_BASE_ROTATION
                                 | SBMS_FAULT_SINGULAR);
    self->braking = 0;
    self->sat_streak = 0;
    self->counters.goals_accepted++;
    set_verdict(self, self->plan_seq, SBMS_CONTROLLER_GOAL_ACCEPTED, -1);
    self->verdict.base_rot_pred_rad = pred->angle_rad;
    self->verdict.radius_min = pred->radius_min;
}

/* ends a plan with a rejection (the current motion goes on) */
static void plan_reject(sbms_controller_t *self, sbms_controller_goal_status_t why, int joint)
{
    self->plan_phase = PLAN_NONE;
    reject_goal(self, self->plan_seq, why, joint);
}

/* the state a plan starts from, and its verdict PLANNING */
static void plan_begin(sbms_controller_t *self, int phase)
{
    self->plan_phase = phase;
    self->plan_k = 0;
    vec_copy(self->plan_q0_rad, self->meas.q_rad, self->model->n);
    self->plan_have_pose = self->meas.have_base_pose;
    vec_copy(self->plan_quat0, self->meas.quat_I_b, 4);
    self->counters.plans_started++;
    set_verdict(self, self->plan_seq, SBMS_CONTROLLER_GOAL_PLANNING, -1);
}

/* stage 2b: starts planning a queued joint goal from the measured q: the trajectory and
 * its limits now (cheap), the torque and the base rotation over the next cycles */
static void start_goal(sbms_controller_t *self)
{
    const sbms_model_t *m = self->model;
    int joint = -1;

    self->goal_pending = 0;
    self->plan_phase = PLAN_NONE;
    self->plan_seq = self->goal.seq;
    if (self->mode == SBMS_CONTROLLER_FAULT) {
        plan_reject(self, SBMS_CONTROLLER_GOAL_IN_FAULT, -1);   /* nothing valid to plan from */
        return;
    }
    if (sbms_traj_plan(&self->plan_traj, m->n, self->meas.q_rad, self->goal.q_goal_rad,
                       self->goal.duration_s) != SBMS_OK) {
        plan_reject(self, SBMS_CONTROLLER_GOAL_MALFORMED, -1);
        return;
    }
    if (sbms_traj_check_limits(&self->plan_traj, m, &joint) != SBMS_OK) {
        plan_reject(self, SBMS_CONTROLLER_GOAL_LIMITS, joint);  /* the current motion goes on */
        return;
    }
    plan_begin(self, PLAN_JOINT_TORQUE);
}

/* a joint plan whose prediction is complete: the verdict on the torque was given on the
 * way; here the base rotation and the radius, then TRACKING */
static void finish_goal(sbms_controller_t *self, int64_t now_us)
{
    const sbms_task_joint_pred_t *pred = &self->plan_joint_pred;
    const sbms_model_t *m = self->model;
    int joint = -1;
    self->plan_phase = PLAN_NONE;
    if (self->config.goal_base_rot_max_rad > ZERO && !(pred->angle_rad <= self->config.goal_base_rot_max_rad)) {
        self->counters.goals_base_rotation++;
        reject_goal(self, self->plan_seq, SBMS_CONTROLLER_GOAL_BASE_ROTATION, -1);
        self->latched |= SBMS_FAULT_BASE_ROTATION;
        self->verdict.base_rot_pred_rad = pred->angle_rad;
        self->verdict.radius_min = pred->radius_min;
        return;
    }
    if (self->config.goal_radius_min > ZERO && !(pred->radius_min >= self->config.goal_radius_min)) {
        self->counters.goals_singular++;
        reject_goal(self, self->plan_seq, SBMS_CONTROLLER_GOAL_SINGULAR, -1);
        self->latched |= SBMS_FAULT_SINGULAR;
        self->verdict.base_rot_pred_rad = pred->angle_rad;
        self->verdict.radius_min = pred->radius_min;
        return;
    }
    self->task_active = 0;
    /* the quintic from the q measured now, not from the plan's start (up to plan_q_tol_rad
     * away while a motion flies): no step in the reference. Its prediction differs from the
     * planned one by the blend of that offset; if the path from here leaves a limit the
     * planned path (checked) is flown as it was. */
    if (sbms_traj_plan(&self->traj, m->n, self->meas.q_rad, self->plan_traj.q_goal_rad, self->plan_traj.duration_s)
            != SBMS_OK
        || sbms_traj_check_limits(&self->traj, m, &joint) != SBMS_OK) {
        self->traj = self->plan_traj;
    }
    start_motion(self, now_us, pred);
}

/* the kinematics, the end-effector Jacobian and the task quantities at the measured q and
 * base pose (zero joint rates), in the law's workspace */
static sbms_status_t measured_ee_pose(sbms_controller_t *self)
{
    const sbms_real zero[SBMS_MAX_DOF] = {0};
    sbms_rac_ws_t *ws = &self->rac_ws.rac;
    sbms_status_t st = sbms_dyn_eval(self->model, self->meas.q_rad, zero, NULL, &ws->dyn);
    if (st == SBMS_OK) {
        st = sbms_jac_ee(&ws->dyn.kin, &ws->dyn.mass, &ws->jac);
    }
    if (st == SBMS_OK) {
        st = sbms_task_eval(&ws->dyn.kin, &ws->dyn.mass, &ws->dyn.bias, &ws->jac, zero, self->meas.p_I_b,
                            self->meas.quat_I_b, &ws->task);
    }
    return st;
}

/* stage 2b for an end-effector goal: the line from the measured EE pose and the cheap
 * checks now; the prediction of the motion in the model over the next cycles */
static void start_ee_goal(sbms_controller_t *self)
{
    const sbms_model_t *m = self->model;
    const sbms_controller_ee_goal_t *g = &self->ee_goal;
    const int n = m->n;
    sbms_rac_ws_t *ws = &self->rac_ws.rac;
    sbms_rac_gains_t *rg = &self->plan_rac_gains;
    sbms_real pG[3], d[3], r0g[3];
    unsigned mode;
    int j;

    self->ee_goal_pending = 0;
    self->plan_phase = PLAN_NONE;
    self->plan_seq = g->seq;
    if (self->mode == SBMS_CONTROLLER_FAULT) {
        plan_reject(self, SBMS_CONTROLLER_GOAL_IN_FAULT, -1);
        return;
    }
    if (!self->meas.have_base_pose) {
        plan_reject(self, SBMS_CONTROLLER_GOAL_NO_BASE_POSE, -1);
        return;
    }
    mode = (g->have_quat ? 0u : SBMS_RAC_POSITION_ONLY) | (g->rns ? SBMS_RAC_RNS : 0u);
    if (sbms_rac_gains_default(rg, m, mode, self->config.ee_wn_rad_s, self->config.ee_sigma0,
                               self->config.ee_lambda_max, (sbms_real)1) != SBMS_OK
        || (g->rns && (g->have_quat ? 9 : 6) > n)) {
        plan_reject(self, SBMS_CONTROLLER_GOAL_MALFORMED, -1);   /* RNS needs n >= rows */
        return;
    }
    vec_copy(rg->tau_max_Nm, self->gains.tau_max_Nm, n);

    /* the measured EE pose (start of the line) and the system CoM */
    if (measured_ee_pose(self) != SBMS_OK) {
        plan_reject(self, SBMS_CONTROLLER_GOAL_PLAN_FAILED, -1);
        return;
    }
    vec_copy(r0g, ws->dyn.mass.r0g, 3);
    for (j = 0; j < 3; ++j) {
        pG[j] = ws->task.p_I_b[j] + ws->task.R_I_b[3 * j] * r0g[0] + ws->task.R_I_b[3 * j + 1] * r0g[1]
                + ws->task.R_I_b[3 * j + 2] * r0g[2];
        d[j] = g->p_I[j] - pG[j];
    }
    if (norm3(d) > reach_bound(m)) {
        self->counters.goals_unreachable++;
        plan_reject(self, SBMS_CONTROLLER_GOAL_UNREACHABLE, -1);
        return;
    }
    if (sbms_task_line_plan(&self->plan_line, ws->task.p_I_ee, ws->task.quat_I_ee, g->p_I,
                            g->have_quat ? g->quat_I : NULL, g->duration_s) != SBMS_OK) {
        plan_reject(self, SBMS_CONTROLLER_GOAL_MALFORMED, -1);
        return;
    }
    /* the whole motion in the model, as the law will fly it: started here, stepped later */
    if (sbms_rac_predict_begin(&self->plan_ee_run, m, rg, &self->plan_line, self->config.ee_settle_s,
                               self->meas.q_rad, self->meas.qd_rad_s, self->meas.p_I_b,
                               self->meas.quat_I_b, self->meas.quat_I_b, self->config.ee_pred_steps,
                               &self->rac_ws, &self->plan_ee_pred) != SBMS_OK) {
        plan_reject(self, SBMS_CONTROLLER_GOAL_PLAN_FAILED, -1);
        return;
    }
    plan_begin(self, PLAN_EE);
}

/* the shortest duration an end-effector line rejected for its torque could have (s), a
 * lower bound: the torque along a line scales as 1/T^2 (the quintic's acceleration and the
 * velocity products alike). Flown unsaturated, the peak ratio r gives T sqrt(r / margin).
 * Once saturated the predicted arm leaves the line and its later torques say nothing of the
 * line's; the ratio r_s at the first saturation, at x_s = t_s / T of the quintic, does: the
 * acceleration there is s''(x_s) of its peak s''_max = 10 sqrt(3) / 3 at x0 = 1/2 - sqrt(3)/6,
 * so the line's peak is about r_s s''_max / s''(x_s) (x_s < x0; else r_s). */
static sbms_real ee_min_duration(const sbms_rac_pred_t *p, sbms_real duration_s, sbms_real margin)
{
    const double x0 = 0.5 - sqrt(3.0) / 6.0;
    double r = (double)p->tau_peak_ratio;
    if (p->t_saturated_s >= ZERO) {
        const double x = (double)p->t_saturated_s / (double)duration_s;
        r = (double)p->tau_ratio_saturated;
        if (x > 0.0 && x < x0) {
            r *= (10.0 * sqrt(3.0) / 3.0) / (60.0 * x * (1.0 - x) * (1.0 - 2.0 * x));
        }
    }
    return duration_s * (sbms_real)sqrt(r / (double)margin);
}

/* an end-effector plan whose prediction is complete: verdict, then TRACKING with the
 * task law */
static void finish_ee_goal(sbms_controller_t *self, int64_t now_us)
{
    const sbms_rac_pred_t *p = &self->plan_ee_pred;
    sbms_controller_goal_status_t why = SBMS_CONTROLLER_GOAL_ACCEPTED;
    sbms_task_joint_pred_t pred;
    unsigned flag = 0u;

    const sbms_real margin = self->config.goal_tau_margin;
    /* the torque is the cause when it exceeds the margin and sigma stayed above its floor,
     * or when the torque saturated while the law was still outside its damping region
     * (sigma >= sigma0, away from any singularity): the saturated arm then left the line
     * and may have met a singularity the line does not pass. A line that does pass one
     * enters the damping region before it runs out of torque: SINGULAR. */
    const int torque_first = p->tau_peak_ratio > margin
                             && (!(p->sigma_min < self->config.ee_sigma_min)
                                 || (p->t_saturated_s >= ZERO && p->sigma_saturated >= self->plan_rac_gains.sigma0));
    int joint = -1;

    self->plan_phase = PLAN_NONE;
    if (torque_first) {
        why = SBMS_CONTROLLER_GOAL_INFEASIBLE;
        self->counters.goals_infeasible++;
        joint = p->tau_peak_joint;
    } else if (p->sigma_min < self->config.ee_sigma_min) {
        why = SBMS_CONTROLLER_GOAL_SINGULAR;
        flag = SBMS_FAULT_SINGULAR;
        self->counters.goals_singular++;
    } else if (!(p->err_end_m <= self->config.ee_reach_tol_m)) {
        why = SBMS_CONTROLLER_GOAL_UNREACHABLE;
        self->counters.goals_unreachable++;
    } else if (self->config.goal_base_rot_max_rad > ZERO
               && !(p->base_angle_max_rad <= self->config.goal_base_rot_max_rad)) {
        why = SBMS_CONTROLLER_GOAL_BASE_ROTATION;
        flag = SBMS_FAULT_BASE_ROTATION;
        self->counters.goals_base_rotation++;
    } else if (p->qd_peak_ratio > (sbms_real)1) {
        why = SBMS_CONTROLLER_GOAL_LIMITS;
        joint = p->qd_peak_joint;
    }
    if (why != SBMS_CONTROLLER_GOAL_ACCEPTED) {
        reject_goal(self, self->plan_seq, why, joint);
        if (why == SBMS_CONTROLLER_GOAL_INFEASIBLE && joint >= 0) {
            self->verdict.tau_needed_Nm = p->tau_peak_Nm;
            self->verdict.tau_allowed_Nm = margin * self->plan_rac_gains.tau_max_Nm[joint];
            self->verdict.min_duration_s = ee_min_duration(p, self->ee_goal.duration_s, margin);
        }
        self->latched |= flag;
        self->verdict.base_rot_pred_rad = p->base_angle_end_rad;
        self->verdict.radius_min = p->sigma_min;
        return;
    }
    /* the line from the end-effector pose measured now, not from the plan's start (the
     * arm may have moved by up to plan_q_tol_rad per joint): no step in the task
     * reference. A pose that cannot be evaluated now (a non-finite base pose) fails the
     * plan rather than start the task law on it. */
    {
        const sbms_controller_ee_goal_t *g = &self->ee_goal;
        if (measured_ee_pose(self) != SBMS_OK
            || sbms_task_line_plan(&self->line, self->rac_ws.rac.task.p_I_ee, self->rac_ws.rac.task.quat_I_ee,
                                   g->p_I, g->have_quat ? g->quat_I : NULL, g->duration_s) != SBMS_OK) {
            plan_reject(self, SBMS_CONTROLLER_GOAL_PLAN_FAILED, -1);
            return;
        }
    }
    self->rac_gains = self->plan_rac_gains;
    vec_copy(self->quat_base_ref, self->meas.quat_I_b, 4);
    self->ee_pred = *p;
    self->ee_pred_n = self->config.ee_pred_steps;
    self->ee_pred_dt_s = (self->line.duration_s + self->config.ee_settle_s) / (sbms_real)self->ee_pred_n;
    memcpy(self->ee_pred_angle, self->plan_angle, (size_t)(self->ee_pred_n + 1) * sizeof self->ee_pred_angle[0]);
    memset(&pred, 0, sizeof pred);
    pred.angle_rad = p->base_angle_end_rad;
    pred.radius_min = p->sigma_min;
    self->task_active = 1;
    self->counters.ee_goals_accepted++;
    start_motion(self, now_us, &pred);
}

/* 1 if the measured q is still within plan_q_tol_rad of the plan's start */
static int plan_start_holds(const sbms_controller_t *self)
{
    int j;
    for (j = 0; j < self->model->n; ++j) {
        if (!(fabs((double)(self->meas.q_rad[j] - self->plan_q0_rad[j])) <= (double)self->config.plan_q_tol_rad)) {
            return 0;
        }
    }
    return 1;
}

/* stage 2c: at most plan_steps_per_cycle steps of the plan in progress; at its end the
 * verdict (or a restart from the current state if q has moved away from the start).
 * Returns the steps done. */
static int plan_work(sbms_controller_t *self, int64_t now_us)
{
    const sbms_model_t *m = self->model;
    /* the budget protects a deadline; lockstep has none unless asked (plan_lockstep) */
    const int budget = (self->config.plan_steps_per_cycle > 0 && (!self->config.lockstep || self->config.plan_lockstep))
                           ? self->config.plan_steps_per_cycle : PLAN_UNLIMITED;
    int used = 0;

    if (self->plan_phase == PLAN_JOINT_TORQUE) {
        const int samples = self->config.goal_samples;
        int k_end = self->plan_k + budget;
        if (k_end > samples) {
            k_end = samples;
        }
        used += k_end - self->plan_k;
        if (sbms_ctrl_plan_torque_part(m, &self->gains, &self->plan_traj, samples, self->plan_k, k_end,
                                       &self->ws, &self->plan_torque) != SBMS_OK) {
            plan_reject(self, SBMS_CONTROLLER_GOAL_PLAN_FAILED, -1);
            return used;
        }
        self->plan_k = k_end;
        if (self->plan_k == samples) {
            const sbms_ctrl_plan_t *plan = &self->plan_torque;
            if (plan->peak_ratio > self->config.goal_tau_margin) {
                const int j = plan->joint;
                self->counters.goals_infeasible++;
                plan_reject(self, SBMS_CONTROLLER_GOAL_INFEASIBLE, j);
                self->verdict.tau_needed_Nm = (sbms_real)fabs((double)plan->tau_peak_Nm);
                self->verdict.tau_allowed_Nm = self->config.goal_tau_margin * self->gains.tau_max_Nm[j];
                /* tau_ff scales as 1/T^2 (sbms_ctrl_plan_torque) */
                self->verdict.min_duration_s = self->plan_traj.duration_s
                    * (sbms_real)sqrt((double)(plan->peak_ratio / self->config.goal_tau_margin));
                return used;
            }
            /* what the path does to the base (eq. 3: the path alone decides) */
            if (sbms_task_predict_joint_begin(&self->plan_joint_run, m, &self->plan_traj,
                                              self->config.goal_base_rot_steps) != SBMS_OK) {
                plan_reject(self, SBMS_CONTROLLER_GOAL_PLAN_FAILED, -1);
                return used;
            }
            self->plan_phase = PLAN_JOINT_PATH;
        }
    }
    if (self->plan_phase == PLAN_JOINT_PATH && used < budget) {
        const int i0 = self->plan_joint_run.i;
        const sbms_status_t st = sbms_task_predict_joint_advance(&self->plan_joint_run, &self->task_ws,
                                                                 &self->plan_joint_pred, budget - used);
        used += self->plan_joint_run.i - i0;
        if (st != SBMS_OK) {
            plan_reject(self, SBMS_CONTROLLER_GOAL_PLAN_FAILED, -1);
            return used;
        }
    }
    if (self->plan_phase == PLAN_EE) {       /* never after another phase: used is 0 here */
        const int p0 = self->plan_ee_run.i + self->plan_ee_run.done;
        const sbms_status_t st = sbms_rac_predict_advance(&self->plan_ee_run, &self->rac_ws, &self->plan_ee_pred,
                                                          self->plan_angle, budget - used);
        used += self->plan_ee_run.i + self->plan_ee_run.done - p0;
        if (st != SBMS_OK) {
            plan_reject(self, SBMS_CONTROLLER_GOAL_PLAN_FAILED, -1);
            return used;
        }
    }

    /* complete: still valid from where it started? then the verdict */
    if ((self->plan_phase == PLAN_JOINT_PATH && self->plan_joint_run.done)
        || (self->plan_phase == PLAN_EE && self->plan_ee_run.done)) {
        const int ee = self->plan_phase == PLAN_EE;
        if (!plan_start_holds(self)) {
            self->counters.plans_restarted++;
            if (++self->plan_restarts > SBMS_CONTROLLER_PLAN_RESTARTS_MAX) {
                plan_reject(self, SBMS_CONTROLLER_GOAL_MOVED, -1);
            } else if (ee) {
                start_ee_goal(self);
            } else {
                start_goal(self);
            }
        } else if (ee) {
            finish_ee_goal(self, now_us);
        } else {
            finish_goal(self, now_us);
        }
    }
    return used;
}

/* is any joint beyond its position limit by more than the abort margin? */
static int beyond_limits(const sbms_controller_t *self)
{
    const sbms_model_t *m = self->model;
    const sbms_real margin = self->config.abort_q_margin_rad;
    int j;
    for (j = 0; j < m->n; ++j) {
        if (m->joint_limited[j] && (self->meas.q_rad[j] < m->joint_q_min_rad[j] - margin
                                    || self->meas.q_rad[j] > m->joint_q_max_rad[j] + margin)) {
            return 1;
        }
    }
    return 0;
}

/* aborts the motion: a controlled stop (HOLD following q until it has stopped) */
static void abort_motion(sbms_controller_t *self)
{
    self->mode = SBMS_CONTROLLER_HOLD;
    self->braking = 1;
    self->sat_streak = 0;
    self->latched |= SBMS_FAULT_ABORTED;
    self->counters.aborts++;
    vec_copy(self->q_hold_rad, self->meas.q_rad, self->model->n);
    self->hold_valid = 1;
}

/* braking of an abort: the set point follows q until every |qd| is small, then stays */
static void brake(sbms_controller_t *self)
{
    const int n = self->model->n;
    int j, moving = 0;
    for (j = 0; j < n; ++j) {
        if (fabs((double)self->meas.qd_rad_s[j]) >= (double)self->config.stop_qd_rad_s) {
            moving = 1;
        }
    }
    vec_copy(self->q_hold_rad, self->meas.q_rad, n);
    if (!moving) {
        self->braking = 0;
    }
}

/* regulation at a fixed q: the reference of HOLD */
static void set_point(const sbms_real *q_set, int n, sbms_controller_output_t *out)
{
    vec_copy(out->q_des_rad, q_set, n);
    vec_zero(out->qd_des_rad_s, n);
    vec_zero(out->qdd_des_rad_s2, n);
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
        set_point(self->meas.q_rad, n, out);
    }
    out->mode = self->mode;
    out->faults = SBMS_FAULT_STREAM | SBMS_FAULT_STALE_STATE | self->latched;
    put_base_rotation(self, out);
    self->counters.states_stale++;
}

void sbms_controller_update(sbms_controller_t *self, const sbms_controller_meas_t *meas,
                            int64_t now_us, sbms_controller_output_t *out)
{
    const sbms_model_t *m;
    sbms_controller_state_result_t taken;
    unsigned flags, danger;       /* flags of this cycle; those that force FAULT */
    int fresh, run_law, j, n, plan_steps = 0;

    if (self == NULL || out == NULL || self->model == NULL) {
        return;
    }
    m = self->model;
    n = m->n;

    /* every field written, whatever happens below */
    memset(out, 0, sizeof(*out));
    out->seq = self->cmd_seq++;
    out->state_seq = -1;
    out->n = n;
    self->counters.cycles++;

    /* ---- 1. acquire: fresh, valid, how old ------------------------------------------ */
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
            return;
        }
    }
    out->utime = now_us;
    fresh = self->fresh_pending;
    flags = self->pending_flags;
    danger = self->pending_danger;
    self->fresh_pending = 0;
    self->pending_flags = 0u;
    self->pending_danger = 0u;
    if (!fresh) {
        flags |= SBMS_FAULT_STALE_STATE;          /* answering an old state (or none) */
        self->counters.states_stale++;
    }
    if (!self->have_state) {
        flags |= SBMS_FAULT_NO_STATE;             /* nothing to answer yet */
    } else if (!self->config.lockstep) {
        const int64_t age_us = sub_sat(now_us, self->meas.rx_utime);
        if (age_us < -self->config.period_us) {
            /* a receive stamp from the future: not this clock; never trust it as fresh */
            self->counters.clock_errors++;
            danger |= SBMS_FAULT_STALE_STATE;
        }
        if (age_us > self->config.stale_limit_us) {
            danger |= SBMS_FAULT_STALE_STATE;
        }
        if (age_us > self->config.no_state_limit_us) {
            danger |= SBMS_FAULT_NO_STATE;
        }
    }
    if (self->have_stream) {
        out->state_seq = self->last_seq;          /* the stream's latest message, used or invalid */
        out->state_utime = self->last_utime;
    }
    flags |= danger;

    /* ---- 2. supervisor: faults, recovery, goals, abort, end of motion ---------------- */
    if (danger != 0u) {
        enter_fault(self);
        self->braking = 0;
    } else if (self->mode == SBMS_CONTROLLER_FAULT && fresh) {
        if (++self->good_streak >= self->config.recover_count) {
            vec_copy(self->q_hold_rad, self->meas.q_rad, n);
            self->hold_valid = 1;
            self->mode = SBMS_CONTROLLER_HOLD;
            self->counters.recoveries++;
            self->good_streak = 0;
        }
    }
    if ((self->goal_pending || self->ee_goal_pending)
        && ((self->have_state && danger == 0u) || self->mode == SBMS_CONTROLLER_FAULT)) {
        /* a new goal: it replaces any plan in progress (FAULT rejects it) */
        if (self->plan_phase != PLAN_NONE) {
            self->counters.plans_replaced++;
        }
        self->plan_restarts = 0;
        if (self->goal_pending) {
            start_goal(self);
        } else {
            start_ee_goal(self);
        }
    }
    if (self->plan_phase != PLAN_NONE && self->mode == SBMS_CONTROLLER_FAULT) {
        self->counters.plans_abandoned++;
        plan_reject(self, SBMS_CONTROLLER_GOAL_IN_FAULT, -1);   /* no valid state to plan on */
    }
    if (self->plan_phase != PLAN_NONE) {  /* a plan exists only from a valid state, outside FAULT */
        plan_steps = plan_work(self, now_us);
        self->counters.plan_steps += plan_steps;
    }
    if (self->mode == SBMS_CONTROLLER_IDLE && self->config.idle_hold && !self->hold_valid
        && self->have_state && danger == 0u) {
        vec_copy(self->q_hold_rad, self->meas.q_rad, n);
        self->hold_valid = 1;
    }
    if (self->mode == SBMS_CONTROLLER_TRACKING && beyond_limits(self)) {
        abort_motion(self);
    }
    if (self->mode == SBMS_CONTROLLER_TRACKING && self->task_active
        && traj_time_s(self, now_us) >= self->line.duration_s + self->config.ee_settle_s) {
        vec_copy(self->q_hold_rad, self->meas.q_rad, n);   /* the end effector stays where it got */
        self->hold_valid = 1;
        self->mode = SBMS_CONTROLLER_HOLD;
    }
    if (self->mode != SBMS_CONTROLLER_TRACKING) {
        self->task_active = 0;
    }
    if (self->mode == SBMS_CONTROLLER_TRACKING && !self->task_active
        && traj_time_s(self, now_us) >= self->traj.duration_s) {
        vec_copy(self->q_hold_rad, self->traj.q_goal_rad, n);
        self->hold_valid = 1;
        self->mode = SBMS_CONTROLLER_HOLD;
    }
    if (self->mode == SBMS_CONTROLLER_HOLD && self->braking) {
        brake(self);
    }

    /* ---- 3. control law: reference of the mode, eq. (8) ------------------------------ */
    run_law = 0;
    switch (self->mode) {
    case SBMS_CONTROLLER_TRACKING:
        if (self->task_active) {
            set_point(self->meas.q_rad, n, out);  /* no joint reference: the task law runs */
            vec_copy(out->qd_des_rad_s, self->meas.qd_rad_s, n);
        } else {
            (void)sbms_traj_eval(&self->traj, traj_time_s(self, now_us), out->q_des_rad,
                                 out->qd_des_rad_s, out->qdd_des_rad_s2);
        }
        run_law = 1;
        break;
    case SBMS_CONTROLLER_HOLD:
        set_point(self->q_hold_rad, n, out);
        run_law = 1;
        break;
    case SBMS_CONTROLLER_IDLE:
        if (self->config.idle_hold && self->hold_valid) {
            set_point(self->q_hold_rad, n, out);
            run_law = 1;
        } else if (self->have_state) {
            set_point(self->meas.q_rad, n, out);  /* passive: the reference is where it is */
        }
        break;
    case SBMS_CONTROLLER_FAULT:
    default:
        if (self->have_state) {
            set_point(self->meas.q_rad, n, out);
        }
        break;
    }
    if (run_law && self->task_active) {
        const sbms_real *twist = self->config.assume_zero_momentum ? NULL : self->meas.base_twist;
        const sbms_real t = traj_time_s(self, now_us);
        sbms_rac_ref_t ref;
        sbms_status_t st = sbms_task_line_eval(&self->line, t, ref.p, ref.quat, ref.xd, ref.xdd);
        vec_copy(ref.quat_base, self->quat_base_ref, 4);
        if (st == SBMS_OK) {
            st = sbms_rac_step(m, &self->rac_gains, self->meas.q_rad, self->meas.qd_rad_s, self->meas.p_I_b,
                               self->meas.quat_I_b, twist, &ref, NULL, &self->rac_ws.rac, out->tau_Nm,
                               &self->rac_out);
        }
        flags |= self->rac_out.faults;
        if (st == SBMS_OK) {
            const sbms_real k = t / self->ee_pred_dt_s;
            int i = (int)k;
            out->saturated = self->rac_out.saturated;
            out->task = 1;
            out->ee_err_m = norm3(self->rac_out.e);
            out->ee_att_err_rad = norm3(self->rac_out.e + 3);
            vec_copy(out->ee_pos_I, self->rac_ws.rac.task.p_I_ee, 3);
            vec_copy(out->ee_des_I, ref.p, 3);
            out->sigma = self->rac_out.sigma;
            vec_copy(out->qdd_des_rad_s2, self->rac_out.qdd_cmd, n);
            {
                /* quadratic through three samples of the prediction (i0, i0 + 1, i0 + 2);
                 * TRACKING ends at t = duration + settle (stage 2), so 0 <= k < ee_pred_n
                 * here, and k = ee_pred_n by rounding gives x = 2: the last sample */
                const int i0 = (i + 2 <= self->ee_pred_n) ? i : self->ee_pred_n - 2;
                const sbms_real *a = self->ee_pred_angle + (i0 < 0 ? 0 : i0);
                const sbms_real x = k - (sbms_real)(i0 < 0 ? 0 : i0);
                out->base_rot_pred_now_rad = (self->ee_pred_n < 2)
                    ? a[0] + x * (a[1] - a[0])
                    : a[0] * (x - 1) * (x - 2) / 2 - a[1] * x * (x - 2) + a[2] * x * (x - 1) / 2;
            }
            (void)sbms_dyn_zero_momentum_twist(&self->rac_ws.rac.dyn.mass, self->meas.qd_rad_s,
                                               out->base_twist_pred);
        } else {
            self->counters.law_failures++;
            if (self->rac_out.faults == 0u) {
                flags |= SBMS_FAULT_DYNAMICS;
            }
            enter_fault(self);
            self->task_active = 0;
            run_law = 0;
        }
    } else if (run_law) {
        const sbms_real *twist = self->config.assume_zero_momentum ? NULL : self->meas.base_twist;
        sbms_status_t st = sbms_ctrl_step(m, &self->gains, self->meas.q_rad, self->meas.qd_rad_s, twist,
                                          out->q_des_rad, out->qd_des_rad_s, out->qdd_des_rad_s2,
                                          &self->ws, out->tau_Nm, &self->law);
        flags |= self->law.faults;
        if (st == SBMS_OK) {
            out->saturated = self->law.saturated;
            (void)sbms_dyn_zero_momentum_twist(&self->ws.mass, self->meas.qd_rad_s, out->base_twist_pred);
        } else {
            self->counters.law_failures++;
            if (self->law.faults == 0u) {
                flags |= SBMS_FAULT_DYNAMICS;     /* e.g. an argument error: still a law failure */
            }
            enter_fault(self);
            run_law = 0;
        }
    }

    /* persistent saturation while tracking: the plan cannot be followed, abort it (the
     * stop starts next cycle; this cycle's torque is already within the limits) */
    if (self->mode == SBMS_CONTROLLER_TRACKING && run_law && out->saturated != 0u) {
        if (++self->sat_streak >= self->config.abort_saturated_cycles) {
            abort_motion(self);
        }
    } else if (self->mode == SBMS_CONTROLLER_TRACKING) {
        self->sat_streak = 0;
    }

    /* ---- 4. output: the law's torque only if allowed, then the final guard ------------ */
    if (!run_law) {
        vec_zero(out->tau_Nm, n);
        out->saturated = 0u;
    }
    for (j = 0; j < n; ++j) {
        const sbms_real t = out->tau_Nm[j];
        if (!isfinite(t) || t > self->gains.tau_max_Nm[j] || t < -self->gains.tau_max_Nm[j]) {
            vec_zero(out->tau_Nm, n);
            out->saturated = 0u;
            flags |= SBMS_FAULT_NONFINITE_TORQUE;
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
    out->fresh = fresh;
    out->mode = self->mode;
    out->faults = flags | self->latched;
    out->planning = self->plan_phase != PLAN_NONE;
    out->plan_steps = plan_steps;
    put_base_rotation(self, out);
}
