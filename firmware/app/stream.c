/*
 * stream.c - the state stream: does a state continue the stream (seq, utime), the
 * candidate streams of a restarted plant, the checks of a state's size and ranges.
 * See controller.h, "The state stream", and docs/design-notes.md.
 */
#include "controller_internal.h"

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
    du = sbms_ctl_sub_sat(meas->utime, ref_utime);
    if (c->lockstep) {
        /* simulation time advances by one period per state, within half of that */
        const int64_t expect = (int64_t)gap * c->period_us;
        if (du < expect - expect / 2 || du > expect + expect / 2) {
            return SBMS_CONTROLLER_STATE_TIME_WARP;
        }
    } else {
        /* the plant's clock advances with the receive clock */
        const int64_t drx = sbms_ctl_sub_sat(meas->rx_utime, ref_rx);
        const int64_t skew = sbms_ctl_sub_sat(du, drx);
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

/* a rejected message, followed as a candidate stream: the candidate it continues, else a
 * new one in place of the one whose latest message is the oldest (a stream that goes on
 * stays). 1 if it is a candidate's latest again (nothing to follow), else 0. */
static int follow_candidate(sbms_controller_t *self, const sbms_controller_meas_t *meas)
{
    int i, best = -1, lru = 0;
    sbms_controller_cand_t *c;
    for (i = 0; i < self->ncand; ++i) {
        c = &self->cands[i];
        if (c->seq == meas->seq) {
            return 1;                     /* a candidate's latest again */
        }
        if (best < 0 && continues(self, c->seq, c->utime, c->rx_utime, meas) == SBMS_CONTROLLER_STATE_ACCEPTED) {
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
    self->have_cand = 1;
    self->cand_seq = meas->seq;
    self->cand_utime = meas->utime;
    self->cand_rx_utime = meas->rx_utime;
    return 0;
}

/* a message of the stream: checked once, whatever it holds; kept as the latest state if
 * valid. Returns result, or INVALID (unless result is RESYNC). */
static sbms_controller_state_result_t check_state(sbms_controller_t *self, const sbms_controller_meas_t *meas,
                                                  sbms_controller_state_result_t result)
{
    const int n = self->model->n;
    if (meas->n != n) {
        self->pending_flags |= SBMS_FAULT_SIZE;
        self->pending_danger |= SBMS_FAULT_SIZE;
        self->counters.states_invalid++;
        return result == SBMS_CONTROLLER_STATE_RESYNC ? result : SBMS_CONTROLLER_STATE_INVALID;
    }
    if (!sbms_ctl_all_within(meas->q_rad, n, self->config.state_max_abs)
        || !sbms_ctl_all_within(meas->qd_rad_s, n, self->config.state_max_abs)
        || !sbms_ctl_all_within(meas->base_twist, 6, self->config.state_max_abs)
        || (meas->have_base_pose
            && (!sbms_ctl_all_within(meas->p_I_b, 3, self->config.state_max_abs)
                || !sbms_ctl_quat_in_range(meas->quat_I_b)))) {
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

/* classifies and keeps a state (sbms_controller_take_state without the bookkeeping) */
static sbms_controller_state_result_t take_state(sbms_controller_t *self, const sbms_controller_meas_t *meas)
{
    sbms_controller_state_result_t result = SBMS_CONTROLLER_STATE_ACCEPTED;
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
            if (follow_candidate(self, meas) || self->cand_count < self->config.recover_count) {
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
    return check_state(self, meas, result);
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
