/*
 * goal.c - goal admission: the checks a goal passes when it arrives (seq per sender,
 * age, size, finiteness, ranges), the sender table, the verdicts. Planning starts at the
 * next cycle (plan.c). See controller.h, "Goals".
 */
#include "controller_internal.h"

#include <math.h>
#include <string.h>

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
void sbms_ctl_set_verdict(sbms_controller_t *self, int64_t seq, sbms_controller_goal_status_t status, int joint)
{
    const int64_t count = self->verdict.count;
    memset(&self->verdict, 0, sizeof self->verdict);
    self->verdict.seq = seq;
    self->verdict.status = status;
    self->verdict.joint = joint;
    self->verdict.count = count + 1;
}

/* latches BAD_GOAL, counts a rejected goal and gives the verdict */
void sbms_ctl_reject_goal(sbms_controller_t *self, int64_t seq, sbms_controller_goal_status_t status, int joint)
{
    self->latched |= SBMS_FAULT_BAD_GOAL;
    self->counters.goals_rejected++;
    sbms_ctl_set_verdict(self, seq, status, joint);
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
        sbms_ctl_reject_goal(self, -1, SBMS_CONTROLLER_GOAL_MALFORMED, -1);
        *st = SBMS_E_ARG;
        return 0;
    }
    if (seq < 0 || seq > SBMS_CONTROLLER_GOAL_SEQ_MAX) {
        sbms_ctl_reject_goal(self, seq, SBMS_CONTROLLER_GOAL_MALFORMED, -1);
        *st = SBMS_E_ARG;
        return 0;
    }
    slot = goal_sender_slot(self, sender);
    if (slot >= 0) {
        self->goal_sender_used[slot] = self->counters.goals_received;
    }
    if (slot >= 0 && seq == self->goal_sender_seq[slot]) {
        self->counters.goals_repeated++;
        sbms_ctl_set_verdict(self, seq, SBMS_CONTROLLER_GOAL_REPEATED, -1);
        *st = SBMS_OK;
        return 0;
    }
    if ((slot >= 0 && seq < self->goal_sender_seq[slot])
        || (max_age > 0 && (age_us > max_age || age_us < -max_age))) {
        self->counters.goals_stale++;
        sbms_ctl_reject_goal(self, seq, SBMS_CONTROLLER_GOAL_STALE, -1);
        *st = SBMS_E_ARG;
        return 0;
    }
    return 1;
}

/* a goal's n numbers x within state_max_abs and its duration within
 * [SBMS_CONTROLLER_GOAL_DURATION_MIN_S, _MAX_S]: 1; else it is rejected as OUT_OF_RANGE: 0 */
static int goal_in_range(sbms_controller_t *self, int64_t seq, const sbms_real *x, int n, sbms_real duration_s)
{
    if (!sbms_ctl_all_within(x, n, self->config.state_max_abs)
        || !(duration_s <= (sbms_real)SBMS_CONTROLLER_GOAL_DURATION_MAX_S)
        || !(duration_s >= (sbms_real)SBMS_CONTROLLER_GOAL_DURATION_MIN_S)) {
        sbms_ctl_reject_goal(self, seq, SBMS_CONTROLLER_GOAL_OUT_OF_RANGE, -1);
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
        sbms_ctl_reject_goal(self, goal->seq, SBMS_CONTROLLER_GOAL_MALFORMED, -1);
        return SBMS_E_SIZE;
    }
    if (!sbms_la_all_finite(goal->q_goal_rad, n) || !isfinite(goal->duration_s)) {
        sbms_ctl_reject_goal(self, goal->seq, SBMS_CONTROLLER_GOAL_MALFORMED, -1);
        return SBMS_E_NONFINITE;
    }
    if (!(goal->duration_s > SBMS_CTL_ZERO)) {
        sbms_ctl_reject_goal(self, goal->seq, SBMS_CONTROLLER_GOAL_MALFORMED, -1);
        return SBMS_E_ARG;
    }
    if (!goal_in_range(self, goal->seq, goal->q_goal_rad, n, goal->duration_s)) {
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
        sbms_ctl_reject_goal(self, goal->seq, SBMS_CONTROLLER_GOAL_NONFINITE, -1);
        return SBMS_E_NONFINITE;
    }
    if (!(goal->duration_s > SBMS_CTL_ZERO)) {
        sbms_ctl_reject_goal(self, goal->seq, SBMS_CONTROLLER_GOAL_ZERO_DURATION, -1);
        return SBMS_E_ARG;
    }
    if (goal->have_quat && !sbms_ctl_quat_in_range(goal->quat_I)) {
        sbms_ctl_reject_goal(self, goal->seq, SBMS_CONTROLLER_GOAL_BAD_QUAT, -1);
        return SBMS_E_ARG;
    }
    if (!goal_in_range(self, goal->seq, goal->p_I, 3, goal->duration_s)) {
        return SBMS_E_ARG;
    }
    (void)goal_sender_note(self, goal->sender, goal->seq);
    self->ee_goal = *goal;
    self->ee_goal_pending = 1;
    self->goal_pending = 0;
    return SBMS_OK;
}
