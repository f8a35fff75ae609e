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
        || cfg.no_state_limit_us < cfg.stale_limit_us || cfg.recover_count < 1) {
        return SBMS_E_ARG;
    }

    memset(self, 0, sizeof(*self));
    self->model = model;
    self->gains = *gains;
    self->config = cfg;
    self->mode = SBMS_CONTROLLER_IDLE;
    self->last_seq = INT64_MIN;             /* any first seq is new */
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

/* latches BAD_GOAL and counts a rejected goal */
static void reject_goal(sbms_controller_t *self)
{
    self->latched |= SBMS_FAULT_BAD_GOAL;
    self->counters.goals_rejected++;
}

sbms_status_t sbms_controller_set_goal(sbms_controller_t *self, const sbms_controller_goal_t *goal)
{
    int n;
    if (self == NULL || self->model == NULL) {
        return SBMS_E_ARG;
    }
    self->counters.goals_received++;
    if (goal == NULL) {
        reject_goal(self);
        return SBMS_E_ARG;
    }
    n = self->model->n;
    if (goal->n != n) {
        reject_goal(self);
        return SBMS_E_SIZE;
    }
    if (!sbms_la_all_finite(goal->q_goal_rad, n) || !isfinite(goal->duration_s)) {
        reject_goal(self);
        return SBMS_E_NONFINITE;
    }
    if (!(goal->duration_s > ZERO)) {
        reject_goal(self);
        return SBMS_E_ARG;
    }
    self->goal = *goal;
    self->goal_pending = 1;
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

/* stage 1: takes a new state if it is fresh and valid; returns 1 iff it was fresh and
 * valid, and adds SIZE / NONFINITE_INPUT to *flags for a fresh invalid one */
static int acquire(sbms_controller_t *self, const sbms_controller_meas_t *meas, unsigned *flags)
{
    const int n = self->model->n;
    if (meas == NULL) {
        return 0;
    }
    if (meas->seq == self->last_seq) {
        return 0;                           /* the same state again */
    }
    if (meas->seq < self->last_seq) {
        self->counters.states_out_of_order++;
        return 0;
    }
    /* a new message: checked once, whatever it holds; the cycle answers it either way */
    self->last_seq = meas->seq;
    self->last_utime = meas->utime;
    if (meas->n != n) {
        *flags |= SBMS_FAULT_SIZE;
        self->counters.states_invalid++;
        return 0;
    }
    if (!sbms_la_all_finite(meas->q_rad, n) || !sbms_la_all_finite(meas->qd_rad_s, n)
        || !sbms_la_all_finite(meas->base_twist, 6)) {
        *flags |= SBMS_FAULT_NONFINITE_INPUT;
        self->counters.states_invalid++;
        return 0;
    }
    self->meas = *meas;
    self->have_state = 1;
    self->counters.states_fresh++;
    return 1;
}

/* the trajectory time of a cycle (s) */
static sbms_real traj_time_s(const sbms_controller_t *self, int64_t now_us)
{
    return (sbms_real)((double)(now_us - self->traj_t0_us) * 1e-6);
}

/* stage 2b: plans a queued goal from the measured q; TRACKING if it passes the limits */
static void accept_goal(sbms_controller_t *self, int64_t now_us)
{
    const sbms_model_t *m = self->model;
    sbms_traj_t traj;
    int joint = -1;

    self->goal_pending = 0;
    if (self->mode == SBMS_CONTROLLER_FAULT) {
        reject_goal(self);          /* nothing valid to plan from */
        return;
    }
    if (sbms_traj_plan(&traj, m->n, self->meas.q_rad, self->goal.q_goal_rad, self->goal.duration_s) != SBMS_OK
        || sbms_traj_check_limits(&traj, m, &joint) != SBMS_OK) {
        reject_goal(self);          /* the current motion goes on */
        return;
    }
    self->traj = traj;
    self->traj_t0_us = now_us;
    self->mode = SBMS_CONTROLLER_TRACKING;
    self->latched &= ~(unsigned)SBMS_FAULT_BAD_GOAL;
    self->counters.goals_accepted++;
}

/* regulation at a fixed q: the reference of HOLD */
static void set_point(const sbms_real *q_set, int n, sbms_controller_output_t *out)
{
    vec_copy(out->q_des_rad, q_set, n);
    vec_zero(out->qd_des_rad_s, n);
    vec_zero(out->qdd_des_rad_s2, n);
}

void sbms_controller_update(sbms_controller_t *self, const sbms_controller_meas_t *meas,
                            int64_t now_us, sbms_controller_output_t *out)
{
    const sbms_model_t *m;
    unsigned flags = 0u;
    unsigned danger = 0u;         /* flags of this cycle that force FAULT */
    int fresh, run_law, j, n;

    if (self == NULL || out == NULL || self->model == NULL) {
        return;
    }
    m = self->model;
    n = m->n;

    /* every field written, whatever happens below */
    memset(out, 0, sizeof(*out));
    out->utime = now_us;
    out->seq = self->cmd_seq++;
    out->state_seq = -1;
    out->n = n;
    self->counters.cycles++;

    /* ---- 1. acquire: fresh, valid, how old ------------------------------------------ */
    fresh = acquire(self, meas, &flags);
    danger |= flags;                              /* SIZE, NONFINITE_INPUT of a new message */
    if (!fresh) {
        flags |= SBMS_FAULT_STALE_STATE;          /* answering an old state (or none) */
        self->counters.states_stale++;
    }
    if (!self->have_state) {
        flags |= SBMS_FAULT_NO_STATE;             /* nothing to answer yet */
    } else {
        const int64_t age_us = now_us - self->meas.rx_utime;
        if (age_us > self->config.stale_limit_us) {
            danger |= SBMS_FAULT_STALE_STATE;
        }
        if (age_us > self->config.no_state_limit_us) {
            danger |= SBMS_FAULT_NO_STATE;
        }
    }
    if (self->last_seq != INT64_MIN) {
        out->state_seq = self->last_seq;          /* the latest message, used or rejected */
        out->state_utime = self->last_utime;
    }
    flags |= danger;

    /* ---- 2. supervisor: faults, recovery, goals, end of motion ----------------------- */
    if (danger != 0u) {
        enter_fault(self);
    } else if (self->mode == SBMS_CONTROLLER_FAULT && fresh) {
        if (++self->good_streak >= self->config.recover_count) {
            vec_copy(self->q_hold_rad, self->meas.q_rad, n);
            self->hold_valid = 1;
            self->mode = SBMS_CONTROLLER_HOLD;
            self->counters.recoveries++;
            self->good_streak = 0;
        }
    }
    if (self->goal_pending && self->have_state && danger == 0u) {
        accept_goal(self, now_us);
    } else if (self->goal_pending && self->mode == SBMS_CONTROLLER_FAULT) {
        accept_goal(self, now_us);                /* rejects it */
    }
    if (self->mode == SBMS_CONTROLLER_IDLE && self->config.idle_hold && !self->hold_valid
        && self->have_state && danger == 0u) {
        vec_copy(self->q_hold_rad, self->meas.q_rad, n);
        self->hold_valid = 1;
    }
    if (self->mode == SBMS_CONTROLLER_TRACKING && traj_time_s(self, now_us) >= self->traj.duration_s) {
        vec_copy(self->q_hold_rad, self->traj.q_goal_rad, n);
        self->hold_valid = 1;
        self->mode = SBMS_CONTROLLER_HOLD;
    }

    /* ---- 3. control law: reference of the mode, eq. (8) ------------------------------ */
    run_law = 0;
    switch (self->mode) {
    case SBMS_CONTROLLER_TRACKING:
        (void)sbms_traj_eval(&self->traj, traj_time_s(self, now_us), out->q_des_rad,
                             out->qd_des_rad_s, out->qdd_des_rad_s2);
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
    if (run_law) {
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
}
