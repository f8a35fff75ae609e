/*
 * supervisor.c - the supervisor as a table: the modes (what each commands) and the rows of
 * its transitions (from-modes, condition, action, to-mode), evaluated in order every cycle.
 * firmware/app/README.md's mode table is checked against these tables
 * (tests/test_supervisor_table.c). See controller.h for the modes and their rules.
 */
#include "controller_internal.h"

#include <math.h>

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
    sbms_ctl_vec_copy(self->q_hold_rad, self->meas.q_rad, self->model->n);
    self->hold_valid = 1;
    return 1;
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

static int c_plan_complete(const sbms_controller_t *self, const sbms_ctl_cycle_t *cy)
{
    (void)cy;
    return sbms_plan_complete(self);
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

static int c_line_settled(const sbms_controller_t *self, const sbms_ctl_cycle_t *cy)
{
    return self->task_active
           && sbms_ctl_traj_time_s(self, cy->now_us) >= self->line.duration_s + self->config.ee_settle_s;
}

static int c_task_active(const sbms_controller_t *self, const sbms_ctl_cycle_t *cy)
{
    (void)cy;
    return self->task_active;
}

static int c_traj_done(const sbms_controller_t *self, const sbms_ctl_cycle_t *cy)
{
    return !self->task_active && sbms_ctl_traj_time_s(self, cy->now_us) >= self->traj.duration_s;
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

static int c_saturated(const sbms_controller_t *self, const sbms_ctl_cycle_t *cy)
{
    (void)self;
    return cy->run_law && cy->saturated != 0u;
}

static int c_not_saturated(const sbms_controller_t *self, const sbms_ctl_cycle_t *cy)
{
    return !c_saturated(self, cy);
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
    sbms_ctl_vec_copy(self->q_hold_rad, self->meas.q_rad, self->model->n);
    self->hold_valid = 1;
    self->counters.recoveries++;
    self->good_streak = 0;
    return 1;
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

static int a_plan_steps(sbms_controller_t *self, sbms_ctl_cycle_t *cy)
{
    const int steps = sbms_plan_steps(self);
    cy->plan_steps += steps;
    self->counters.plan_steps += steps;
    return 1;
}

static int a_plan_conclude(sbms_controller_t *self, sbms_ctl_cycle_t *cy)
{
    return sbms_plan_conclude(self, cy->now_us);
}

static int a_hold_here(sbms_controller_t *self, sbms_ctl_cycle_t *cy)
{
    (void)cy;
    sbms_ctl_vec_copy(self->q_hold_rad, self->meas.q_rad, self->model->n);
    self->hold_valid = 1;
    return 1;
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

static int a_hold_goal(sbms_controller_t *self, sbms_ctl_cycle_t *cy)
{
    (void)cy;
    sbms_ctl_vec_copy(self->q_hold_rad, self->traj.q_goal_rad, self->model->n);
    self->hold_valid = 1;
    return 1;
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
 * starts next cycle; this cycle's torque is already within the limits) */
static int a_saturated(sbms_controller_t *self, sbms_ctl_cycle_t *cy)
{
    (void)cy;
    if (++self->sat_streak < self->config.abort_saturated_cycles) {
        return 0;
    }
    return sbms_sup_abort_entry(self);
}

static int a_sat_reset(sbms_controller_t *self, sbms_ctl_cycle_t *cy)
{
    (void)cy;
    self->sat_streak = 0;
    return 1;
}

/* ---- the tables -------------------------------------------------------------------------- */

#define I_ SBMS_SUP_M(SBMS_CONTROLLER_IDLE)
#define T_ SBMS_SUP_M(SBMS_CONTROLLER_TRACKING)
#define H_ SBMS_SUP_M(SBMS_CONTROLLER_HOLD)
#define F_ SBMS_SUP_M(SBMS_CONTROLLER_FAULT)

/* What each mode commands (laws.c), indexed by its value. */
static const sbms_sup_mode_t MODES[SBMS_SUP_NMODES] = {
    {SBMS_CONTROLLER_IDLE, sbms_law_ref_idle,
     "zero (default; `idle_hold` regulates at the first measured q)", "start"},
    {SBMS_CONTROLLER_TRACKING, sbms_law_ref_tracking,
     "eq. (8) on the quintic from the measured q (at acceptance) to `q_goal`; end-effector goals: the "
     "resolved-acceleration law on the line", NULL},
    {SBMS_CONTROLLER_HOLD, sbms_law_ref_hold,
     "eq. (8) regulating at `q_goal` (or at the q measured at recovery or at the end of a line; after an "
     "abort: braking, then at the q where the arm stopped)", NULL},
    {SBMS_CONTROLLER_FAULT, sbms_law_ref_fault, "zero, with flags", NULL},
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
 * commands), and rows here for the ways into and out of it (a condition c_* and an action
 * a_* each; add the mode's bit to the `from` of the rows that apply in it, e.g. the fault
 * row). Never a branch on the mode elsewhere. Then regenerate firmware/app/README.md's
 * mode table: tests/test_supervisor_table.c prints it when the two differ.
 */
static const sbms_sup_row_t ROWS[] = {
    {SBMS_SUP_ANY, SBMS_SUP_BEFORE_LAW, c_danger, a_fault, SBMS_CONTROLLER_FAULT,
     "fault",
     "state too old (> 3 periods: STALE_STATE), none for 50 ms (NO_STATE), non-finite or out of range "
     "(NONFINITE_INPUT), wrong n (SIZE), a new state stream adopted (RESYNC)"},
    {F_, SBMS_SUP_BEFORE_LAW, c_fresh_valid, a_recover, SBMS_CONTROLLER_HOLD,
     "recovery",
     "recovery: 10 consecutive fresh valid states (at the measured q)"},
    {SBMS_SUP_ANY, SBMS_SUP_BEFORE_LAW, c_goal_queued, a_plan_start, SBMS_SUP_STAY,
     "goal queued",
     "a goal queued: its plan starts (in FAULT: rejected, `in-fault`)"},
    {F_, SBMS_SUP_BEFORE_LAW, c_planning, a_plan_abandon, SBMS_SUP_STAY,
     "plan abandoned",
     "a plan in FAULT: abandoned (`in-fault`)"},
    {SBMS_SUP_ANY, SBMS_SUP_BEFORE_LAW, c_planning, a_plan_steps, SBMS_SUP_STAY,
     "plan steps",
     "a plan in progress: `plan_steps_per_cycle` steps"},
    {I_ | T_ | H_, SBMS_SUP_BEFORE_LAW, c_plan_complete, a_plan_conclude, SBMS_CONTROLLER_TRACKING,
     "goal accepted",
     "goal accepted (the plan's verdict)"},
    {I_, SBMS_SUP_BEFORE_LAW, c_idle_hold_unset, a_hold_here, SBMS_SUP_STAY,
     "idle hold point",
     "`idle_hold`: the first measured q becomes the set point"},
    {T_, SBMS_SUP_BEFORE_LAW, c_beyond_limits, a_abort, SBMS_CONTROLLER_HOLD,
     "beyond a limit: abort",
     "abort: a joint 0.05 rad beyond its limit (braking)"},
    {T_, SBMS_SUP_BEFORE_LAW, c_line_settled, a_hold_here, SBMS_CONTROLLER_HOLD,
     "line settled",
     "end-effector goal: t >= duration + `ee_settle_s` (at the measured q)"},
    {I_ | H_ | F_, SBMS_SUP_BEFORE_LAW, c_task_active, a_task_off, SBMS_SUP_STAY,
     "task law off",
     "not tracking: the task law is off"},
    {T_, SBMS_SUP_BEFORE_LAW, c_traj_done, a_hold_goal, SBMS_CONTROLLER_HOLD,
     "motion done",
     "joint goal: t >= duration (at `q_goal`)"},
    {H_, SBMS_SUP_BEFORE_LAW, c_braking, a_brake, SBMS_SUP_STAY,
     "braking",
     "braking after an abort: the set point follows q until every |q̇| < `stop_qd_rad_s`"},
    {I_ | T_ | H_, SBMS_SUP_AFTER_LAW, c_law_failed, a_law_fault, SBMS_CONTROLLER_FAULT,
     "law failure",
     "law failure (DYNAMICS, NONFINITE_TORQUE)"},
    {T_, SBMS_SUP_AFTER_LAW, c_saturated, a_saturated, SBMS_CONTROLLER_HOLD,
     "saturation: abort",
     "abort: 50 ms of continuous saturation (braking)"},
    {T_, SBMS_SUP_AFTER_LAW, c_not_saturated, a_sat_reset, SBMS_SUP_STAY,
     "saturation reset",
     "not saturated: the saturation count restarts"},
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
#define ROWS_BEFORE_LAW 12

int sbms_sup_run(sbms_controller_t *self, sbms_ctl_cycle_t *cy, sbms_sup_stage_t stage)
{
    const sbms_sup_row_t *r = stage == SBMS_SUP_BEFORE_LAW ? ROWS : ROWS + ROWS_BEFORE_LAW;
    const sbms_sup_row_t *const end = stage == SBMS_SUP_BEFORE_LAW ? ROWS + ROWS_BEFORE_LAW
                                                                   : ROWS + sizeof ROWS / sizeof ROWS[0];
    int taken = 0;
    for (; r < end; ++r) {
        if ((r->from & SBMS_SUP_M(self->mode)) != 0u && r->cond(self, cy) && r->action(self, cy)
            && r->to != SBMS_SUP_STAY) {
            self->mode = (sbms_controller_mode_t)r->to;
            ++taken;
        }
    }
    return taken;
}

int sbms_sup_rows_before_law(void)
{
    return ROWS_BEFORE_LAW;
}
