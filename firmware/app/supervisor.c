/*
 * supervisor.c - the supervisor as a table: the modes (what each commands) and the rows of
 * its transitions (from-modes, condition, action, to-mode), evaluated in order every cycle.
 * firmware/app/README.md's mode table is checked against these tables
 * (tests/test_supervisor_table.c). See controller.h for the modes and their rules.
 */
#include "controller_internal.h"

#include <math.h>

/* the set point of HOLD (and of IDLE with idle_hold) becomes q (n values) */
static int hold_at(sbms_controller_t *self, const sbms_real *q)
{
    sbms_ctl_vec_copy(self->q_hold_rad, q, self->model->n);
    self->hold_valid = 1;
    return 1;
}

int sbms_sup_fault_entry(sbms_controller_t *self)
{
    if (self->mode != SBMS_CONTROLLER_FAULT) {
        self->counters.fault_entries++;
    }
    self->good_streak = 0;
    return 1;
}

int sbms_sup_abort_entry(sbms_controller_t *self)
{
    self->braking = 1;
    self->sat_streak = 0;
    self->latched |= SBMS_FAULT_ABORTED;
    self->counters.aborts++;
    return hold_at(self, self->meas.q_rad);
}

/* ---- conditions (read only) ------------------------------------------------------------ */

static int c_danger(const sbms_controller_t *self, const sbms_ctl_cycle_t *cy)
{
    (void)self;
    return cy->danger != 0u;
}

static int c_fresh_valid(const sbms_controller_t *self, const sbms_ctl_cycle_t *cy)
{
    (void)self;
    return cy->danger == 0u && cy->fresh;
}

/* a goal queued, and a valid state to plan it from (or FAULT, which rejects it) */
static int c_goal_queued(const sbms_controller_t *self, const sbms_ctl_cycle_t *cy)
{
    return (self->goal_pending || self->ee_goal_pending)
           && ((self->have_state && cy->danger == 0u) || self->mode == SBMS_CONTROLLER_FAULT);
}

static int c_planning(const sbms_controller_t *self, const sbms_ctl_cycle_t *cy)
{
    (void)cy;
    return self->plan_phase != SBMS_CTL_PLAN_NONE;
}

static int c_idle_hold_unset(const sbms_controller_t *self, const sbms_ctl_cycle_t *cy)
{
    return self->config.idle_hold && !self->hold_valid && self->have_state && cy->danger == 0u;
}

/* is any joint beyond its position limit by more than the abort margin? */
static int c_beyond_limits(const sbms_controller_t *self, const sbms_ctl_cycle_t *cy)
{
    const sbms_model_t *m = self->model;
    const sbms_real margin = self->config.abort_q_margin_rad;
    int j;
    (void)cy;
    for (j = 0; j < m->n; ++j) {
        if (m->joint_limited[j] && (self->meas.q_rad[j] < m->joint_q_min_rad[j] - margin
                                    || self->meas.q_rad[j] > m->joint_q_max_rad[j] + margin)) {
            return 1;
        }
    }
    return 0;
}

/* the motion has ended: an end-effector goal's line at t >= duration + ee_settle_s, a joint
 * goal's quintic at t >= duration */
static int c_motion_done(const sbms_controller_t *self, const sbms_ctl_cycle_t *cy)
{
    const sbms_real t = sbms_ctl_traj_time_s(self, cy->now_us);
    return self->task_active ? t >= self->line.duration_s + self->config.ee_settle_s : t >= self->traj.duration_s;
}

static int c_task_active(const sbms_controller_t *self, const sbms_ctl_cycle_t *cy)
{
    (void)cy;
    return self->task_active;
}

static int c_braking(const sbms_controller_t *self, const sbms_ctl_cycle_t *cy)
{
    (void)cy;
    return self->braking;
}

static int c_law_failed(const sbms_controller_t *self, const sbms_ctl_cycle_t *cy)
{
    (void)self;
    return cy->law_failed;
}

static int c_always(const sbms_controller_t *self, const sbms_ctl_cycle_t *cy)
{
    (void)self;
    (void)cy;
    return 1;
}

/* ---- actions (1: the row's transition is taken) ---------------------------------------- */

static int a_fault(sbms_controller_t *self, sbms_ctl_cycle_t *cy)
{
    (void)cy;
    (void)sbms_sup_fault_entry(self);
    self->braking = 0;
    return 1;
}

static int a_law_fault(sbms_controller_t *self, sbms_ctl_cycle_t *cy)
{
    (void)cy;
    self->task_active = 0;
    return sbms_sup_fault_entry(self);
}

/* recover_count consecutive fresh valid states: HOLD at the measured q */
static int a_recover(sbms_controller_t *self, sbms_ctl_cycle_t *cy)
{
    (void)cy;
    if (++self->good_streak < self->config.recover_count) {
        return 0;
    }
    self->counters.recoveries++;
    self->good_streak = 0;
    return hold_at(self, self->meas.q_rad);
}

static int a_plan_start(sbms_controller_t *self, sbms_ctl_cycle_t *cy)
{
    (void)cy;
    sbms_plan_start_queued(self);   /* replaces any plan in progress; FAULT rejects it */
    return 1;
}

static int a_plan_abandon(sbms_controller_t *self, sbms_ctl_cycle_t *cy)
{
    (void)cy;
    self->counters.plans_abandoned++;
    sbms_plan_reject(self, SBMS_CONTROLLER_GOAL_IN_FAULT, -1);   /* no valid state to plan on */
    return 1;
}

/* at most plan_steps_per_cycle steps of the plan; when its prediction is complete, the
 * verdict (or a restart): 1 if the goal was accepted */
static int a_plan(sbms_controller_t *self, sbms_ctl_cycle_t *cy)
{
    const int steps = sbms_plan_steps(self);
    cy->plan_steps += steps;
    self->counters.plan_steps += steps;
    return sbms_plan_complete(self) && sbms_plan_conclude(self, cy->now_us);
}

static int a_hold_here(sbms_controller_t *self, sbms_ctl_cycle_t *cy)
{
    (void)cy;
    return hold_at(self, self->meas.q_rad);
}

static int a_abort(sbms_controller_t *self, sbms_ctl_cycle_t *cy)
{
    (void)cy;
    return sbms_sup_abort_entry(self);
}

static int a_task_off(sbms_controller_t *self, sbms_ctl_cycle_t *cy)
{
    (void)cy;
    self->task_active = 0;
    return 1;
}

/* HOLD at the end of the motion: a joint goal's q_goal; where the end effector got (the
 * measured q) after a line */
static int a_hold_end(sbms_controller_t *self, sbms_ctl_cycle_t *cy)
{
    (void)cy;
    return hold_at(self, self->task_active ? self->meas.q_rad : self->traj.q_goal_rad);
}

/* braking of an abort: the set point follows q until every |qd| is small, then stays */
static int a_brake(sbms_controller_t *self, sbms_ctl_cycle_t *cy)
{
    const int n = self->model->n;
    int j, moving = 0;
    (void)cy;
    for (j = 0; j < n; ++j) {
        if (fabs((double)self->meas.qd_rad_s[j]) >= (double)self->config.stop_qd_rad_s) {
            moving = 1;
        }
    }
    sbms_ctl_vec_copy(self->q_hold_rad, self->meas.q_rad, n);
    if (!moving) {
        self->braking = 0;
    }
    return 1;
}

/* persistent saturation while tracking: the plan cannot be followed, abort it (the stop
 * starts next cycle; this cycle's torque is already within the limits); a cycle without
 * saturation restarts the count */
static int a_saturation(sbms_controller_t *self, sbms_ctl_cycle_t *cy)
{
    if (!(cy->run_law && cy->saturated != 0u)) {
        self->sat_streak = 0;
        return 0;
    }
    if (++self->sat_streak < self->config.abort_saturated_cycles) {
        return 0;
    }
    return sbms_sup_abort_entry(self);
}

/* ---- the tables -------------------------------------------------------------------------- */

#define I_ SBMS_SUP_M(SBMS_CONTROLLER_IDLE)
#define T_ SBMS_SUP_M(SBMS_CONTROLLER_TRACKING)
#define H_ SBMS_SUP_M(SBMS_CONTROLLER_HOLD)
#define F_ SBMS_SUP_M(SBMS_CONTROLLER_FAULT)

/* What each mode commands (laws.c), indexed by its value. */
static const sbms_sup_mode_t MODES[SBMS_SUP_NMODES] = {
    {SBMS_CONTROLLER_IDLE, SBMS_LAW_REF_IDLE,
     "zero (default; `idle_hold` regulates at the first measured q)", "start"},
    {SBMS_CONTROLLER_TRACKING, SBMS_LAW_REF_MOTION,
     "eq. (8) on the quintic from the measured q (at acceptance) to `q_goal`; end-effector goals: the "
     "resolved-acceleration law on the line", NULL},
    {SBMS_CONTROLLER_HOLD, SBMS_LAW_REF_SET_POINT,
     "eq. (8) regulating at `q_goal` (or at the q measured at recovery or at the end of a line; after an "
     "abort: braking, then at the q where the arm stopped)", NULL},
    {SBMS_CONTROLLER_FAULT, SBMS_LAW_REF_PASSIVE, "zero, with flags", NULL},
};

/*
 * The transitions, evaluated top to bottom every cycle: a row applies when the mode (as the
 * rows above left it) is in `from` and its condition holds; its action runs, and if it
 * returns 1 and `to` is a mode, the mode becomes `to`. The order is the order of the
 * decisions: faults first, then recovery, goals and plans, then the ends of motions; the
 * AFTER_LAW rows see the law's result.
 *
 * To add a mode: give it a value in sbms_controller_mode_t (controller.h) and a name in
 * sbms_controller_mode_str, a row in MODES above (its reference in laws.c: what it
 * commands: an sbms_law_ref_t, a new one only if it commands something new), and rows
 * here for the ways into and out of it (a condition c_* and an action a_* each, named in
 * sbms_sup_cond_t / sbms_sup_action_t and in holds() / act(); add the mode's bit to the
 * `from` of the rows that apply in it, e.g. the fault row). Never a branch on the mode
 * elsewhere. Then regenerate firmware/app/README.md's
 * mode table: tests/test_supervisor_table.c prints it when the two differ.
 */
static const sbms_sup_row_t ROWS[] = {
    {SBMS_SUP_ANY, SBMS_SUP_BEFORE_LAW, SBMS_SUP_C_DANGER, SBMS_SUP_A_FAULT, SBMS_CONTROLLER_FAULT,
     "fault",
     "state too old (> 3 periods: STALE_STATE), none for 50 ms (NO_STATE), non-finite or out of range "
     "(NONFINITE_INPUT), wrong n (SIZE), a new state stream adopted (RESYNC)"},
    {F_, SBMS_SUP_BEFORE_LAW, SBMS_SUP_C_FRESH_VALID, SBMS_SUP_A_RECOVER, SBMS_CONTROLLER_HOLD,
     "recovery",
     "recovery: 10 consecutive fresh valid states (at the measured q)"},
    {SBMS_SUP_ANY, SBMS_SUP_BEFORE_LAW, SBMS_SUP_C_GOAL_QUEUED, SBMS_SUP_A_PLAN_START, SBMS_SUP_STAY,
     "goal queued",
     "a goal queued: its plan starts (in FAULT: rejected, `in-fault`)"},
    {F_, SBMS_SUP_BEFORE_LAW, SBMS_SUP_C_PLANNING, SBMS_SUP_A_PLAN_ABANDON, SBMS_SUP_STAY,
     "plan abandoned",
     "a plan in FAULT: abandoned (`in-fault`)"},
    {I_ | T_ | H_, SBMS_SUP_BEFORE_LAW, SBMS_SUP_C_PLANNING, SBMS_SUP_A_PLAN, SBMS_CONTROLLER_TRACKING,
     "goal accepted",
     "goal accepted (`plan_steps_per_cycle` steps a cycle, then the plan's verdict)"},
    {I_, SBMS_SUP_BEFORE_LAW, SBMS_SUP_C_IDLE_HOLD_UNSET, SBMS_SUP_A_HOLD_HERE, SBMS_SUP_STAY,
     "idle hold point",
     "`idle_hold`: the first measured q becomes the set point"},
    {T_, SBMS_SUP_BEFORE_LAW, SBMS_SUP_C_BEYOND_LIMITS, SBMS_SUP_A_ABORT, SBMS_CONTROLLER_HOLD,
     "beyond a limit: abort",
     "abort: a joint 0.05 rad beyond its limit (braking)"},
    {T_, SBMS_SUP_BEFORE_LAW, SBMS_SUP_C_MOTION_DONE, SBMS_SUP_A_HOLD_END, SBMS_CONTROLLER_HOLD,
     "motion done",
     "motion done: t >= duration (at `q_goal`); end-effector goal: t >= duration + `ee_settle_s` (at the "
     "measured q)"},
    {I_ | H_ | F_, SBMS_SUP_BEFORE_LAW, SBMS_SUP_C_TASK_ACTIVE, SBMS_SUP_A_TASK_OFF, SBMS_SUP_STAY,
     "task law off",
     "not tracking: the task law is off"},
    {H_, SBMS_SUP_BEFORE_LAW, SBMS_SUP_C_BRAKING, SBMS_SUP_A_BRAKE, SBMS_SUP_STAY,
     "braking",
     "braking after an abort: the set point follows q until every |q̇| < `stop_qd_rad_s`"},
    {I_ | T_ | H_, SBMS_SUP_AFTER_LAW, SBMS_SUP_C_LAW_FAILED, SBMS_SUP_A_LAW_FAULT, SBMS_CONTROLLER_FAULT,
     "law failure",
     "law failure (DYNAMICS, NONFINITE_TORQUE)"},
    {T_, SBMS_SUP_AFTER_LAW, SBMS_SUP_C_ALWAYS, SBMS_SUP_A_SATURATION, SBMS_CONTROLLER_HOLD,
     "saturation: abort",
     "abort: 50 ms of continuous saturation (braking)"},
};

#undef I_
#undef T_
#undef H_
#undef F_

const sbms_sup_row_t *sbms_sup_rows(int *nrows)
{
    if (nrows != NULL) {
        *nrows = (int)(sizeof ROWS / sizeof ROWS[0]);
    }
    return ROWS;
}

const sbms_sup_mode_t *sbms_sup_modes(int *nmodes)
{
    if (nmodes != NULL) {
        *nmodes = SBMS_SUP_NMODES;
    }
    return MODES;
}

/* the rows are ordered by stage: the first ROWS_BEFORE_LAW are SBMS_SUP_BEFORE_LAW
 * (tests/test_supervisor_table.c checks it), so each stage walks its own rows only */
#define ROWS_BEFORE_LAW 10

sbms_law_ref_t sbms_sup_reference(const sbms_controller_t *self)
{
    const int k = ((int)self->mode >= 0 && (int)self->mode < SBMS_SUP_NMODES) ? (int)self->mode
                                                                            : (int)SBMS_CONTROLLER_FAULT;
    return MODES[k].reference;
}

/* a row's condition by its name */
static int holds(const sbms_controller_t *self, const sbms_ctl_cycle_t *cy, sbms_sup_cond_t c)
{
    switch (c) {
    case SBMS_SUP_C_DANGER: return c_danger(self, cy);
    case SBMS_SUP_C_FRESH_VALID: return c_fresh_valid(self, cy);
    case SBMS_SUP_C_GOAL_QUEUED: return c_goal_queued(self, cy);
    case SBMS_SUP_C_PLANNING: return c_planning(self, cy);
    case SBMS_SUP_C_IDLE_HOLD_UNSET: return c_idle_hold_unset(self, cy);
    case SBMS_SUP_C_BEYOND_LIMITS: return c_beyond_limits(self, cy);
    case SBMS_SUP_C_MOTION_DONE: return c_motion_done(self, cy);
    case SBMS_SUP_C_TASK_ACTIVE: return c_task_active(self, cy);
    case SBMS_SUP_C_BRAKING: return c_braking(self, cy);
    case SBMS_SUP_C_LAW_FAILED: return c_law_failed(self, cy);
    case SBMS_SUP_C_ALWAYS: return c_always(self, cy);
    default: return 0;
    }
}

/* a row's action by its name; 1 if the transition is taken */
static int act(sbms_controller_t *self, sbms_ctl_cycle_t *cy, sbms_sup_action_t a)
{
    switch (a) {
    case SBMS_SUP_A_FAULT: return a_fault(self, cy);
    case SBMS_SUP_A_RECOVER: return a_recover(self, cy);
    case SBMS_SUP_A_PLAN_START: return a_plan_start(self, cy);
    case SBMS_SUP_A_PLAN_ABANDON: return a_plan_abandon(self, cy);
    case SBMS_SUP_A_PLAN: return a_plan(self, cy);
    case SBMS_SUP_A_HOLD_HERE: return a_hold_here(self, cy);
    case SBMS_SUP_A_ABORT: return a_abort(self, cy);
    case SBMS_SUP_A_TASK_OFF: return a_task_off(self, cy);
    case SBMS_SUP_A_HOLD_END: return a_hold_end(self, cy);
    case SBMS_SUP_A_BRAKE: return a_brake(self, cy);
    case SBMS_SUP_A_LAW_FAULT: return a_law_fault(self, cy);
    case SBMS_SUP_A_SATURATION: return a_saturation(self, cy);
    default: return 0;
    }
}

sbms_status_t sbms_sup_run(sbms_controller_t *self, sbms_ctl_cycle_t *cy, sbms_sup_stage_t stage)
{
    const sbms_sup_row_t *r = stage == SBMS_SUP_BEFORE_LAW ? ROWS : ROWS + ROWS_BEFORE_LAW;
    const sbms_sup_row_t *const end = stage == SBMS_SUP_BEFORE_LAW ? ROWS + ROWS_BEFORE_LAW
                                                                   : ROWS + sizeof ROWS / sizeof ROWS[0];
    unsigned bit = SBMS_SUP_M(self->mode);      /* only this loop changes the mode */
    for (; r < end; ++r) {
        if ((r->from & bit) != 0u && holds(self, cy, r->cond) && act(self, cy, r->action) && r->to != SBMS_SUP_STAY) {
            self->mode = (sbms_controller_mode_t)r->to;
            bit = SBMS_SUP_M(self->mode);
        }
    }
    return SBMS_OK;
}

int sbms_sup_rows_before_law(void)
{
    return ROWS_BEFORE_LAW;
}
