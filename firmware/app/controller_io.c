/*
 * controller_io.c - the controller on LCM: conversions, one cycle with static buffers,
 * timing statistics. See controller_io.h.
 */
#include "controller_io.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#define FNV64_OFFSET 0xcbf29ce484222325ull
#define FNV64_PRIME 0x100000001b3ull

/* the plant's FINAL bit of state_t.flags (sim/plant_node.h): no command is awaited */
#define STATE_FLAG_FINAL (1 << 2)

/* ---- timing statistics -------------------------------------------------------------- */

/* bin k holds values in [LO * R^k, LO * R^(k+1)), R = 1.01 */
#define STATS_LO 0.01
#define STATS_LOG_R 0.00995033085316808   /* log(1.01) */

void sbms_stats_reset(sbms_stats_t *s)
{
    memset(s, 0, sizeof *s);
}

void sbms_stats_add(sbms_stats_t *s, double value_us)
{
    int k;
    if (isnan(value_us)) {
        return;
    }
    if (value_us < 0.0) {
        value_us = 0.0;
    }
    s->count++;
    s->sum += value_us;
    if (value_us > s->max) {
        s->max = value_us;
    }
    if (value_us <= STATS_LO) {
        s->zeros++;
        return;
    }
    k = (int)(log(value_us / STATS_LO) / STATS_LOG_R);
    if (k >= SBMS_STATS_BINS) {
        k = SBMS_STATS_BINS - 1;
    }
    s->bins[k]++;
}

double sbms_stats_quantile(const sbms_stats_t *s, double p)
{
    int64_t rank, seen;
    int k;
    if (s->count == 0) {
        return 0.0;
    }
    if (p < 0.0) {
        p = 0.0;
    }
    if (p > 1.0) {
        p = 1.0;
    }
    /* the smallest value with at least ceil(p * count) samples at or below it */
    rank = (int64_t)ceil(p * (double)s->count);
    if (rank < 1) {
        rank = 1;
    }
    seen = s->zeros;
    if (seen >= rank) {
        return 0.0;
    }
    for (k = 0; k < SBMS_STATS_BINS; ++k) {
        seen += s->bins[k];
        if (seen >= rank) {
            const double upper = STATS_LO * exp((k + 1) * STATS_LOG_R);
            return upper < s->max ? upper : s->max;
        }
    }
    return s->max;
}

int sbms_stats_json(const sbms_stats_t *s, char *buf, size_t len)
{
    return snprintf(buf, len,
                    "{\"p50\":%.4g,\"p90\":%.4g,\"p99\":%.4g,\"p999\":%.4g,\"max\":%.4g,\"mean\":%.4g,"
                    "\"n\":%lld}",
                    sbms_stats_quantile(s, 0.5), sbms_stats_quantile(s, 0.9), sbms_stats_quantile(s, 0.99),
                    sbms_stats_quantile(s, 0.999), s->max,
                    s->count > 0 ? s->sum / (double)s->count : 0.0, (long long)s->count);
}

#define HIST_EDGES_MAX 32

int sbms_stats_hist_json(const sbms_stats_t *s, const double *edges, int nedges, char *buf, size_t len)
{
    int64_t counts[HIST_EDGES_MAX + 1];
    int i, k, used;
    if (nedges < 1 || nedges > HIST_EDGES_MAX) {
        return -1;
    }
    memset(counts, 0, sizeof counts);
    counts[0] = s->zeros;                        /* <= 0.01 us: below any edge in use */
    i = 0;
    for (k = 0; k < SBMS_STATS_BINS; ++k) {
        const double lower = STATS_LO * exp(k * STATS_LOG_R);
        while (i < nedges && lower >= edges[i]) {
            ++i;
        }
        counts[i] += s->bins[k];
    }
    used = snprintf(buf, len, "{\"edges_us\":[");
    for (i = 0; i < nedges && used >= 0 && (size_t)used < len; ++i) {
        used += snprintf(buf + used, len - (size_t)used, "%s%.6g", i ? "," : "", edges[i]);
    }
    if (used >= 0 && (size_t)used < len) {
        used += snprintf(buf + used, len - (size_t)used, "],\"counts\":[");
    }
    for (i = 0; i <= nedges && used >= 0 && (size_t)used < len; ++i) {
        used += snprintf(buf + used, len - (size_t)used, "%s%lld", i ? "," : "", (long long)counts[i]);
    }
    if (used >= 0 && (size_t)used < len) {
        used += snprintf(buf + used, len - (size_t)used, "]}");
    }
    return used;
}

/* ---- conversions -------------------------------------------------------------------- */

void sbms_ctlio_meas_from_state(const sbms_state_t *msg, int64_t rx_utime, sbms_controller_meas_t *meas)
{
    int j, n;
    memset(meas, 0, sizeof *meas);
    meas->seq = msg->seq;
    meas->utime = msg->utime;
    meas->rx_utime = rx_utime;
    meas->n = msg->n;
    n = msg->n < 0 ? 0 : (msg->n > SBMS_MAX_DOF ? SBMS_MAX_DOF : msg->n);
    for (j = 0; j < n; ++j) {
        meas->q_rad[j] = (sbms_real)msg->q[j];
        meas->qd_rad_s[j] = (sbms_real)msg->qd[j];
    }
    for (j = 0; j < 3; ++j) {
        meas->base_twist[j] = (sbms_real)msg->v_b[j];
        meas->base_twist[3 + j] = (sbms_real)msg->w_b[j];
        meas->p_I_b[j] = (sbms_real)msg->p_I_b[j];
    }
    for (j = 0; j < 4; ++j) {
        meas->quat_I_b[j] = (sbms_real)msg->quat_I_b[j];
    }
    meas->have_base_pose = 1;
}

void sbms_ctlio_goal_from_msg(const sbms_goal_t *msg, int64_t now_wall_us, sbms_controller_goal_t *goal)
{
    int j, n;
    memset(goal, 0, sizeof *goal);
    goal->seq = msg->seq;
    goal->sender = msg->sender_id;
    /* age = now - utime, saturated at the int64 range */
    if (msg->utime < 0 && now_wall_us > INT64_MAX + msg->utime) {
        goal->age_us = INT64_MAX;
    } else if (msg->utime > 0 && now_wall_us < INT64_MIN + msg->utime) {
        goal->age_us = INT64_MIN;
    } else {
        goal->age_us = now_wall_us - msg->utime;
    }
    goal->n = msg->n;
    n = msg->n < 0 ? 0 : (msg->n > SBMS_MAX_DOF ? SBMS_MAX_DOF : msg->n);
    for (j = 0; j < n; ++j) {
        goal->q_goal_rad[j] = (sbms_real)msg->q_goal[j];
    }
    goal->duration_s = (sbms_real)msg->duration_s;
}

void sbms_ctlio_ee_goal_from_msg(const sbms_ee_goal_t *msg, int64_t now_wall_us, sbms_controller_ee_goal_t *goal)
{
    int j;
    memset(goal, 0, sizeof *goal);
    goal->seq = msg->seq;
    goal->sender = msg->sender_id;
    if (msg->utime < 0 && now_wall_us > INT64_MAX + msg->utime) {
        goal->age_us = INT64_MAX;
    } else if (msg->utime > 0 && now_wall_us < INT64_MIN + msg->utime) {
        goal->age_us = INT64_MIN;
    } else {
        goal->age_us = now_wall_us - msg->utime;
    }
    for (j = 0; j < 3; ++j) {
        goal->p_I[j] = (sbms_real)msg->p_I[j];
    }
    goal->have_quat = msg->have_quat != 0;
    for (j = 0; j < 4; ++j) {
        goal->quat_I[j] = (sbms_real)msg->quat_I[j];
    }
    goal->duration_s = (sbms_real)msg->duration_s;
    goal->rns = msg->rns != 0;
}

void sbms_ctlio_command_from_output(const sbms_controller_output_t *out, unsigned extra_faults,
                                    sbms_command_t *msg)
{
    int j;
    memset(msg, 0, sizeof *msg);
    msg->utime = out->utime;
    msg->seq = out->seq;
    msg->state_seq = out->state_seq;
    msg->state_utime = out->state_utime;
    msg->n = out->n;
    for (j = 0; j < out->n; ++j) {
        msg->tau[j] = (double)out->tau_Nm[j];
    }
    msg->mode = (int8_t)out->mode;
    msg->faults = (int32_t)(out->faults | extra_faults);
    msg->saturated = (int32_t)out->saturated;
}

/* the telemetry of one cycle */
static void telemetry_from_output(const sbms_ctlio_t *io, unsigned extra_faults, double compute_us,
                                  double lateness_us, sbms_telemetry_t *msg)
{
    const sbms_controller_output_t *out = &io->out;
    int j;
    memset(msg, 0, sizeof *msg);
    msg->utime = out->utime;
    msg->seq = out->seq;
    msg->state_seq = out->state_seq;
    msg->n = out->n;
    for (j = 0; j < out->n; ++j) {
        msg->q_des[j] = (double)out->q_des_rad[j];
        msg->qd_des[j] = (double)out->qd_des_rad_s[j];
        msg->qdd_des[j] = (double)out->qdd_des_rad_s2[j];
        msg->q_err[j] = (double)out->q_err_rad[j];
        msg->qd_err[j] = (double)out->qd_err_rad_s[j];
        msg->tau[j] = (double)out->tau_Nm[j];
    }
    for (j = 0; j < 6; ++j) {
        msg->base_twist_pred[j] = (double)out->base_twist_pred[j];
    }
    msg->compute_us = compute_us;
    msg->lateness_us = lateness_us;
    msg->overruns = io->overruns;
    msg->states_received = io->states_received;
    msg->states_stale = io->ctl->counters.states_stale;
    msg->mode = (int8_t)out->mode;
    msg->faults = (int32_t)(out->faults | extra_faults);
    msg->goals_authenticated = io->auth != NULL ? 1 : 0;
    msg->goals_auth_rejected = io->goals_auth_rejected;
    msg->base_rot_pred = (double)out->base_rot_pred_rad;
    msg->base_rot_meas = (double)out->base_rot_meas_rad;
    msg->radius_min_pred = (double)out->radius_min_pred;
    msg->goals_base_rotation = io->ctl->counters.goals_base_rotation;
    msg->goals_singular = io->ctl->counters.goals_singular;
    msg->task = (int8_t)out->task;
    msg->base_rot_pred_now = (double)out->base_rot_pred_now_rad;
    msg->ee_err = (double)out->ee_err_m;
    msg->ee_att_err = (double)out->ee_att_err_rad;
    for (j = 0; j < 3; ++j) {
        msg->ee_pos[j] = (double)out->ee_pos_I[j];
        msg->ee_des[j] = (double)out->ee_des_I[j];
    }
    msg->sigma = (double)out->sigma;
    msg->goals_unreachable = io->ctl->counters.goals_unreachable;
}

/* ---- one controller over LCM -------------------------------------------------------- */

int64_t sbms_ctlio_mono_us(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (int64_t)t.tv_sec * 1000000 + (int64_t)(t.tv_nsec / 1000);
}

int64_t sbms_ctlio_wall_us(void)
{
    struct timespec t;
    clock_gettime(CLOCK_REALTIME, &t);
    return (int64_t)t.tv_sec * 1000000 + (int64_t)(t.tv_nsec / 1000);
}

/* an hour: a larger queueing time is a clock step, not a queue; still very old */
#define RX_QUEUED_MAX_US 3600000000LL

int64_t sbms_ctlio_rx_mono_us(const lcm_recv_buf_t *rbuf)
{
    const int64_t mono = sbms_ctlio_mono_us();
    const int64_t wall = sbms_ctlio_wall_us();
    int64_t queued;
    if (rbuf == NULL || rbuf->recv_utime <= 0 || rbuf->recv_utime > wall) {
        return mono;                              /* no stamp, or ahead of the wall clock */
    }
    queued = wall - rbuf->recv_utime;             /* both positive: no overflow */
    if (queued > RX_QUEUED_MAX_US) {
        queued = RX_QUEUED_MAX_US;
    }
    return mono - queued;
}

static double mono_us_f(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec * 1e6 + (double)t.tv_nsec * 1e-3;
}

static int set_channel(char *dst, size_t len, const char *prefix, const char *name)
{
    const int k = snprintf(dst, len, "%s%s", prefix, name);
    return (k < 0 || (size_t)k >= len) ? -1 : 0;
}

int sbms_ctlio_init(sbms_ctlio_t *io, sbms_controller_t *ctl, lcm_t *lcm, const char *prefix)
{
    memset(io, 0, sizeof *io);
    io->lcm = lcm;
    io->lcm_telemetry = lcm;
    io->ctl = ctl;
    io->cmd_hash = FNV64_OFFSET;
    if (prefix == NULL) {
        prefix = "";
    }
    if (set_channel(io->ch_state, sizeof io->ch_state, prefix, "SBMS_STATE") != 0
        || set_channel(io->ch_command, sizeof io->ch_command, prefix, "SBMS_COMMAND") != 0
        || set_channel(io->ch_goal, sizeof io->ch_goal, prefix, "SBMS_GOAL") != 0
        || set_channel(io->ch_telemetry, sizeof io->ch_telemetry, prefix, "SBMS_TELEMETRY") != 0
        || set_channel(io->ch_health, sizeof io->ch_health, prefix, "SBMS_HEALTH") != 0
        || set_channel(io->ch_ee_goal, sizeof io->ch_ee_goal, prefix, "SBMS_EE_GOAL") != 0) {
        return -1;
    }
    sbms_stats_reset(&io->compute_stats);
    sbms_stats_reset(&io->lateness_stats);
    sbms_stats_reset(&io->rx_queue_stats);
    io->health_period_us = SBMS_CTLIO_HEALTH_PERIOD_US;
    return 0;
}

/* messages a subscription queues between two cycles */
#define SBMS_CTLIO_QUEUE 1000

/* a seq step that counts as transport loss: forward, and not a jump to another stream */
#define LOSS_GAP_MAX 1000

void sbms_ctlio_take_state(sbms_ctlio_t *io, const sbms_state_t *msg, int64_t rx_utime)
{
    sbms_controller_meas_t meas;
    sbms_ctlio_meas_from_state(msg, rx_utime, &meas);
    {
        const int64_t invalid0 = io->ctl->counters.states_invalid;
        const int64_t fresh0 = io->ctl->counters.states_fresh;
        const sbms_controller_state_result_t taken = sbms_controller_take_state(io->ctl, &meas);
        /* only a message of the stream moves the loss count (the seq a rejected, e.g.
         * forged, state carries says nothing about transport), and only a state the
         * controller took can be superseded */
        if (taken == SBMS_CONTROLLER_STATE_ACCEPTED || taken == SBMS_CONTROLLER_STATE_INVALID
            || taken == SBMS_CONTROLLER_STATE_RESYNC) {
            if (io->have_state && taken != SBMS_CONTROLLER_STATE_RESYNC) {
                const uint64_t gap = (uint64_t)msg->seq - (uint64_t)io->last_rx_seq;  /* > 0: it continued */
                if (gap > 1u && gap <= LOSS_GAP_MAX) {
                    io->states_lost += (int64_t)(gap - 1u);
                }
            }
            io->have_state = 1;
            io->last_rx_seq = msg->seq;
        }
        if (io->ctl->counters.states_fresh != fresh0) {
            if (io->state_unused) {
                io->states_superseded++;         /* the previous one was never used */
            }
            io->state_unused = 1;
        }
        /* the plant's end only from a state of the stream: a rejected (stray, warped,
         * corrupted) message with the FINAL bit must not end the node */
        if ((msg->flags & STATE_FLAG_FINAL) && taken == SBMS_CONTROLLER_STATE_ACCEPTED) {
            io->plant_done = 1;
        }
        /* the controller counts both reasons as invalid; the size is checked first */
        if (io->ctl->counters.states_invalid != invalid0) {
            if (msg->n != io->ctl->model->n) {
                io->states_wrong_size++;
            } else {
                io->states_nonfinite++;
            }
        }
    }
}

static int cycle_io(sbms_ctlio_t *io, int64_t now_us, unsigned extra_faults, double lateness_us)
{
    double t0, compute_us;
    int k;

    /* acquire + supervisor + law + output, then the command encode (timed together); the
     * states were taken as they arrived */
    t0 = mono_us_f();
    io->state_unused = 0;
    sbms_controller_update(io->ctl, NULL, now_us, &io->out);
    sbms_ctlio_command_from_output(&io->out, extra_faults, &io->cmd_msg);
    io->cmd_len = sbms_command_t_encode(io->cmd_buf, 0, (int)sizeof io->cmd_buf, &io->cmd_msg);
    compute_us = mono_us_f() - t0;
    if (io->out.plan_steps > io->plan_steps_cycle_max) {
        io->plan_steps_cycle_max = io->out.plan_steps;
    }
    if (io->cmd_len < 0) {
        io->publish_errors++;
        return -1;
    }
    for (k = 0; k < io->cmd_len; ++k) {
        io->cmd_hash = (io->cmd_hash ^ io->cmd_buf[k]) * FNV64_PRIME;
    }
    io->faults_seen |= (unsigned)io->cmd_msg.faults;
    sbms_stats_add(&io->compute_stats, compute_us);
    sbms_stats_add(&io->lateness_stats, lateness_us);

    /* the command first (the plant waits for it), then the telemetry */
    if (io->lcm != NULL && lcm_publish(io->lcm, io->ch_command, io->cmd_buf, (unsigned)io->cmd_len) != 0) {
        io->publish_errors++;
        return -1;
    }
    io->commands_sent++;
    if (io->cmd_msg.state_seq < 0) {
        io->commands_no_state++;
    }
    telemetry_from_output(io, extra_faults, compute_us, lateness_us, &io->tel_msg);
    io->tel_len = sbms_telemetry_t_encode(io->tel_buf, 0, (int)sizeof io->tel_buf, &io->tel_msg);
    if (io->tel_len < 0) {
        io->publish_errors++;
        return -1;
    }
    if (io->lcm_telemetry != NULL
        && lcm_publish(io->lcm_telemetry, io->ch_telemetry, io->tel_buf, (unsigned)io->tel_len) != 0) {
        io->publish_errors++;
        return -1;
    }
    io->telemetry_sent++;
    return 0;
}

int sbms_ctlio_cycle(sbms_ctlio_t *io, int64_t now_us, unsigned extra_faults, double lateness_us)
{
    int r = cycle_io(io, now_us, extra_faults, lateness_us);
    /* health every period of the cycle's clock, the first one with the first cycle */
    io->health_fresh = 0;
    if (!io->health_started) {
        io->health_started = 1;
        io->health_next_us = now_us;
    }
    if (now_us >= io->health_next_us) {
        /* the next deadline on the grid after now, in one step (a clock step gives no
           burst); now_us >= next here, and the difference is checked before it is formed */
        const int64_t p = io->health_period_us;
        int64_t behind, base;
        if (io->health_next_us < 0 && now_us > INT64_MAX + io->health_next_us) {
            io->health_next_us = now_us;           /* too far apart: restart the grid at now */
        }
        behind = now_us - io->health_next_us;      /* >= 0 */
        base = now_us - behind % p;                /* the last grid point at or before now */
        io->health_next_us = base <= INT64_MAX - p ? base + p : INT64_MAX;
        if (sbms_ctlio_health(io, now_us, 0) != 0) {
            r = -1;
        }
    }
    return r;
}

void sbms_ctlio_set_health_period(sbms_ctlio_t *io, int64_t period_us)
{
    io->health_period_us = period_us > 0 ? period_us : SBMS_CTLIO_HEALTH_PERIOD_US;
}

/* one name/value pair of the health message */
static void health_put(sbms_ctlio_t *io, const char *name, int64_t value)
{
    const int k = io->health_msg.n;
    if (k < SBMS_CTLIO_HEALTH_MAX) {
        io->health_names[k] = (char *)(uintptr_t)name;   /* the type has char *; only read */
        io->health_values[k] = value;
        io->health_msg.n = k + 1;
    }
}

int sbms_ctlio_health(sbms_ctlio_t *io, int64_t utime, int final)
{
    const sbms_controller_counters_t *c = &io->ctl->counters;
    sbms_health_t *m = &io->health_msg;
    m->utime = utime;
    m->seq = io->health_sent;
    m->node = (char *)(uintptr_t)"sbms-controller";
    m->final = (int8_t)(final ? 1 : 0);
    m->n = 0;
    m->names = io->health_names;
    m->values = io->health_values;
    /* the names of the JSON summary (sbms_ctlio_summary_json) */
    health_put(io, "states_received", io->states_received);
    health_put(io, "states_undecodable", io->states_undecodable);
    health_put(io, "states_wrong_size", io->states_wrong_size);
    health_put(io, "states_nonfinite", io->states_nonfinite);
    health_put(io, "states_invalid", c->states_invalid);
    health_put(io, "states_fresh", c->states_fresh);
    health_put(io, "states_stale", c->states_stale);
    health_put(io, "states_repeated", c->states_repeated);
    health_put(io, "states_out_of_order", c->states_out_of_order);
    health_put(io, "states_seq_jumps", c->states_seq_jumps);
    health_put(io, "states_time_warps", c->states_time_warps);
    health_put(io, "clock_errors", c->clock_errors);
    health_put(io, "resyncs", c->resyncs);
    health_put(io, "states_lost", io->states_lost);
    health_put(io, "states_superseded", io->states_superseded);
    health_put(io, "goals_received", io->goals_received);
    health_put(io, "goals_undecodable", io->goals_undecodable);
    health_put(io, "goals_accepted", c->goals_accepted);
    health_put(io, "goals_repeated", c->goals_repeated);
    health_put(io, "goals_stale", c->goals_stale);
    health_put(io, "goals_infeasible", c->goals_infeasible);
    health_put(io, "goals_rejected", c->goals_rejected);
    health_put(io, "goals_authenticated", io->auth != NULL ? 1 : 0);
    health_put(io, "goals_auth_rejected", io->goals_auth_rejected);
    health_put(io, "goals_unsigned", io->auth != NULL ? io->auth->unsigned_goals : 0);
    health_put(io, "goals_bad_tag", io->auth != NULL ? io->auth->bad_tag : 0);
    health_put(io, "goals_replayed", io->auth != NULL ? io->auth->replayed : 0);
    health_put(io, "fault_entries", c->fault_entries);
    health_put(io, "recoveries", c->recoveries);
    health_put(io, "aborts", c->aborts);
    health_put(io, "saturated_cycles", c->saturated_cycles);
    health_put(io, "law_failures", c->law_failures);
    health_put(io, "guard_trips", c->guard_trips);
    health_put(io, "publish_errors", io->publish_errors);
    health_put(io, "overruns", io->overruns);
    health_put(io, "cycles_skipped", io->cycles_skipped);
    health_put(io, "cycles", c->cycles);
    health_put(io, "commands_sent", io->commands_sent);
    health_put(io, "commands_no_state", io->commands_no_state);
    health_put(io, "telemetry_sent", io->telemetry_sent);
    health_put(io, "log_dropped", sbms_logq_dropped(io->logq));
    health_put(io, "health_sent", io->health_sent + 1);   /* this one included */
    io->health_len = sbms_health_t_encode(io->health_buf, 0, (int)sizeof io->health_buf, m);
    if (io->health_len < 0) {
        io->publish_errors++;
        return -1;
    }
    if (io->lcm_telemetry != NULL
        && lcm_publish(io->lcm_telemetry, io->ch_health, io->health_buf, (unsigned)io->health_len) != 0) {
        io->publish_errors++;
        return -1;
    }
    io->health_sent++;
    io->health_fresh = 1;
    return 0;
}

/* wall time of the first and latest state message (for the exchange rate) */
static void note_arrival(sbms_ctlio_t *io, int64_t mono_us)
{
    if (io->first_rx_mono_us == 0) {
        io->first_rx_mono_us = mono_us;
    }
    io->last_rx_mono_us = mono_us;
}

/* a message is exactly one encoding: 1 if the decoder used all size bytes; else the message
 * is undecodable (*undecodable counted; bytes after a valid encoding also in
 * messages_wrong_length: a signed goal with anything appended is not the goal signed) */
static int decoded_exactly(sbms_ctlio_t *io, int used, uint32_t size, int64_t *undecodable)
{
    if (used >= 0 && (uint32_t)used == size) {
        return 1;
    }
    if (used >= 0) {
        io->messages_wrong_length++;
    }
    (*undecodable)++;
    return 0;
}

/* subscription handlers: decode into the io's own buffers (no allocation), the whole
 * message or nothing */
static void on_state_store(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    sbms_ctlio_t *io = (sbms_ctlio_t *)user;
    const int64_t now = sbms_ctlio_mono_us();
    const int64_t rx = sbms_ctlio_rx_mono_us(rbuf);   /* the kernel's receive time */
    (void)channel;
    note_arrival(io, now);
    sbms_stats_add(&io->rx_queue_stats, (double)(now - rx));
    if (!decoded_exactly(io, sbms_state_t_decode(rbuf->data, 0, (int)rbuf->data_size, &io->state_rx),
                         rbuf->data_size, &io->states_undecodable)) {
        return;
    }
    io->states_received++;
    sbms_ctlio_take_state(io, &io->state_rx, rx);
}

static void on_state_answer(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    sbms_ctlio_t *io = (sbms_ctlio_t *)user;
    (void)channel;
    note_arrival(io, sbms_ctlio_mono_us());
    if (!decoded_exactly(io, sbms_state_t_decode(rbuf->data, 0, (int)rbuf->data_size, &io->state_rx),
                         rbuf->data_size, &io->states_undecodable)) {
        return;
    }
    io->states_received++;
    /* lockstep: the controller's clock is the states' simulation time (rx = utime) */
    sbms_ctlio_take_state(io, &io->state_rx, io->state_rx.utime);
    if (io->state_rx.flags & STATE_FLAG_FINAL) {
        return;                                  /* no answer awaited */
    }
    /* at the controller's clock (the stream's latest utime): a rejected state's own utime
       (a forged one: any number) must not move the health schedule */
    (void)sbms_ctlio_cycle(io, io->ctl->clock_us, 0u, 0.0);
}

static void on_goal(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    sbms_ctlio_t *io = (sbms_ctlio_t *)user;
    sbms_controller_goal_t goal;
    (void)channel;
    if (!decoded_exactly(io, sbms_goal_t_decode(rbuf->data, 0, (int)rbuf->data_size, &io->goal_msg),
                         rbuf->data_size, &io->goals_undecodable)) {
        return;
    }
    io->goals_received++;
    if (io->auth != NULL && sbms_goal_auth_check(io->auth, &io->goal_msg) != SBMS_GOAL_AUTH_OK) {
        io->goals_auth_rejected++;               /* never reaches the controller */
        return;
    }
    sbms_ctlio_goal_from_msg(&io->goal_msg, sbms_ctlio_wall_us(), &goal);
    (void)sbms_controller_set_goal(io->ctl, &goal);   /* a rejection is latched as BAD_GOAL */
}

static void on_ee_goal(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    sbms_ctlio_t *io = (sbms_ctlio_t *)user;
    sbms_controller_ee_goal_t goal;
    (void)channel;
    if (!decoded_exactly(io, sbms_ee_goal_t_decode(rbuf->data, 0, (int)rbuf->data_size, &io->ee_goal_msg),
                         rbuf->data_size, &io->goals_undecodable)) {
        return;
    }
    io->goals_received++;
    if (io->auth != NULL && sbms_goal_auth_check_ee(io->auth, &io->ee_goal_msg) != SBMS_GOAL_AUTH_OK) {
        io->goals_auth_rejected++;               /* never reaches the controller */
        return;
    }
    sbms_ctlio_ee_goal_from_msg(&io->ee_goal_msg, sbms_ctlio_wall_us(), &goal);
    (void)sbms_controller_set_ee_goal(io->ctl, &goal);   /* a rejection is latched as BAD_GOAL */
}

void sbms_ctlio_set_telemetry_lcm(sbms_ctlio_t *io, lcm_t *lcm_telemetry)
{
    io->lcm_telemetry = lcm_telemetry != NULL ? lcm_telemetry : io->lcm;
}

int sbms_ctlio_subscribe(sbms_ctlio_t *io, sbms_ctlio_on_state_t on_state)
{
    if (io->lcm == NULL) {
        return -1;
    }
    io->sub_state = lcm_subscribe(io->lcm, io->ch_state,
                                  on_state == SBMS_CTLIO_ANSWER ? on_state_answer : on_state_store, io);
    io->sub_goal = lcm_subscribe(io->lcm, io->ch_goal, on_goal, io);
    io->sub_ee_goal = lcm_subscribe(io->lcm, io->ch_ee_goal, on_ee_goal, io);
    if (io->sub_state == NULL || io->sub_goal == NULL || io->sub_ee_goal == NULL) {
        sbms_ctlio_close(io);
        return -1;
    }
    /* LCM's default subscription queue (30 messages) drops a burst between two cycles
       without a trace; a deeper one keeps every message for the counters (the realtime
       loop handles up to 64 a cycle) */
    (void)lcm_subscription_set_queue_capacity(io->sub_state, SBMS_CTLIO_QUEUE);
    (void)lcm_subscription_set_queue_capacity(io->sub_goal, SBMS_CTLIO_QUEUE);
    (void)lcm_subscription_set_queue_capacity(io->sub_ee_goal, SBMS_CTLIO_QUEUE);
    return 0;
}

void sbms_ctlio_close(sbms_ctlio_t *io)
{
    if (io->lcm != NULL && io->sub_state != NULL) {
        lcm_unsubscribe(io->lcm, io->sub_state);
    }
    if (io->lcm != NULL && io->sub_goal != NULL) {
        lcm_unsubscribe(io->lcm, io->sub_goal);
    }
    if (io->lcm != NULL && io->sub_ee_goal != NULL) {
        lcm_unsubscribe(io->lcm, io->sub_ee_goal);
    }
    io->sub_state = NULL;
    io->sub_goal = NULL;
    io->sub_ee_goal = NULL;
}

void sbms_ctlio_report(sbms_ctlio_t *io, FILE *f, const char *who)
{
    const sbms_controller_t *c = io->ctl;
    const sbms_controller_counters_t *k = &c->counters;
    const int64_t rejected = k->states_out_of_order + k->states_seq_jumps + k->states_time_warps;
    const int64_t undecodable = io->states_undecodable + io->goals_undecodable;
    const int64_t now = sbms_ctlio_mono_us();
    if (c->verdict.count != io->report_verdicts) {
        const sbms_controller_goal_verdict_t *v = &c->verdict;
        io->report_verdicts = v->count;
        if (v->status == SBMS_CONTROLLER_GOAL_INFEASIBLE && v->joint >= 0) {
            (void)sbms_ratelog_line(&io->log_goal, now, 1, f,
                                    "%s: goal seq %lld rejected: infeasible: joint %d needs %.4g N m > %.4g N m"
                                    " allowed; feasible in >= %.3g s", who, (long long)v->seq, v->joint + 1,
                                    (double)v->tau_needed_Nm, (double)v->tau_allowed_Nm, (double)v->min_duration_s);
        } else if (v->status == SBMS_CONTROLLER_GOAL_LIMITS && v->joint >= 0) {
            (void)sbms_ratelog_line(&io->log_goal, now, 1, f,
                                    "%s: goal seq %lld rejected: joint %d would leave its position range or"
                                    " exceed its speed limit", who, (long long)v->seq, v->joint + 1);
        } else if (v->status != SBMS_CONTROLLER_GOAL_ACCEPTED && v->status != SBMS_CONTROLLER_GOAL_REPEATED
                   && v->status != SBMS_CONTROLLER_GOAL_PLANNING) {   /* planning: the verdict comes later */
            (void)sbms_ratelog_line(&io->log_goal, now, 1, f, "%s: goal seq %lld rejected: %s", who,
                                    (long long)v->seq, sbms_controller_goal_status_str(v->status));
        }
    }
    /* counters: the growth since the last call is the number of new occurrences */
    (void)sbms_ratelog_line(&io->log_stream, now, rejected - io->log_stream.total, f,
                            "%s: %lld state(s) rejected as implausible (totals: out of order %lld, seq jumps %lld,"
                            " time warps %lld; resyncs %lld)", who, (long long)(rejected - io->log_stream.total),
                            (long long)k->states_out_of_order, (long long)k->states_seq_jumps,
                            (long long)k->states_time_warps, (long long)k->resyncs);
    (void)sbms_ratelog_line(&io->log_invalid, now, k->states_invalid - io->log_invalid.total, f,
                            "%s: %lld invalid state(s) (totals: wrong size %lld, non-finite %lld)", who,
                            (long long)(k->states_invalid - io->log_invalid.total),
                            (long long)io->states_wrong_size, (long long)io->states_nonfinite);
    (void)sbms_ratelog_line(&io->log_undecodable, now, undecodable - io->log_undecodable.total, f,
                            "%s: %lld message(s) that do not decode (totals: states %lld, goals %lld; of them"
                            " %lld with bytes after the message)", who,
                            (long long)(undecodable - io->log_undecodable.total),
                            (long long)io->states_undecodable, (long long)io->goals_undecodable,
                            (long long)io->messages_wrong_length);
    (void)sbms_ratelog_line(&io->log_auth, now, io->goals_auth_rejected - io->log_auth.total, f,
                            "%s: %lld goal(s) refused by authentication (totals: unsigned %lld, bad tag %lld,"
                            " replayed %lld)", who, (long long)(io->goals_auth_rejected - io->log_auth.total),
                            (long long)(io->auth != NULL ? io->auth->unsigned_goals : 0),
                            (long long)(io->auth != NULL ? io->auth->bad_tag : 0),
                            (long long)(io->auth != NULL ? io->auth->replayed : 0));
    (void)sbms_ratelog_line(&io->log_publish, now, io->publish_errors - io->log_publish.total, f,
                            "%s: %lld publish or encode failure(s) (total %lld)", who,
                            (long long)(io->publish_errors - io->log_publish.total), (long long)io->publish_errors);
}

void sbms_ctlio_report_flush(sbms_ctlio_t *io, FILE *f, const char *who)
{
    char what[160];
    sbms_ctlio_report(io, f, who);
    snprintf(what, sizeof what, "%s: goal rejections", who);
    (void)sbms_ratelog_flush(&io->log_goal, f, what);
    snprintf(what, sizeof what, "%s: implausible states", who);
    (void)sbms_ratelog_flush(&io->log_stream, f, what);
    snprintf(what, sizeof what, "%s: invalid states", who);
    (void)sbms_ratelog_flush(&io->log_invalid, f, what);
    snprintf(what, sizeof what, "%s: undecodable messages", who);
    (void)sbms_ratelog_flush(&io->log_undecodable, f, what);
    snprintf(what, sizeof what, "%s: publish failures", who);
    (void)sbms_ratelog_flush(&io->log_publish, f, what);
    snprintf(what, sizeof what, "%s: goals refused by authentication", who);
    (void)sbms_ratelog_flush(&io->log_auth, f, what);
}

int sbms_ctlio_summary_json(const sbms_ctlio_t *io, const char *extra, char *buf, size_t len)
{
    const sbms_controller_counters_t *c = &io->ctl->counters;
    static const double hist_edges[] = SBMS_STATS_HIST_EDGES;
    char compute[200], late[200], queue[200], late_hist[400];
    (void)sbms_stats_json(&io->compute_stats, compute, sizeof compute);
    (void)sbms_stats_json(&io->lateness_stats, late, sizeof late);
    (void)sbms_stats_json(&io->rx_queue_stats, queue, sizeof queue);
    (void)sbms_stats_hist_json(&io->lateness_stats, hist_edges, (int)(sizeof hist_edges / sizeof hist_edges[0]),
                               late_hist, sizeof late_hist);
    return snprintf(
        buf, len,
        "{%s%s\"cycles\":%lld,\"compute_us\":%s,\"lateness_us\":%s,\"lateness_hist_us\":%s,\"rx_queue_us\":%s,"
        "\"overruns\":%lld,\"plan_steps\":%lld,\"plan_steps_cycle_max\":%d,"
        "\"cycles_skipped\":%lld,\"states_received\":%lld,\"states_undecodable\":%lld,"
        "\"states_superseded\":%lld,\"states_lost\":%lld,\"states_wrong_size\":%lld,"
        "\"states_nonfinite\":%lld,\"goals_received\":%lld,\"goals_undecodable\":%lld,\"messages_wrong_length\":%lld,\"health_sent\":%lld,\"commands_sent\":%lld,\"commands_no_state\":%lld,\"telemetry_sent\":%lld,"
        "\"publish_errors\":%lld,\"log_dropped\":%lld,\"state_span_s\":%.6f,\"final_mode\":\"%s\",\"faults_seen\":%u,"
        "\"command_hash\":\"%016llx\",\"controller\":{\"states_fresh\":%lld,\"states_stale\":%lld,"
        "\"states_repeated\":%lld,\"states_out_of_order\":%lld,\"states_seq_jumps\":%lld,"
        "\"states_time_warps\":%lld,\"states_invalid\":%lld,\"clock_errors\":%lld,\"resyncs\":%lld,"
        "\"goals_accepted\":%lld,\"goals_rejected\":%lld,\"goals_repeated\":%lld,\"goals_stale\":%lld,"
        "\"goals_infeasible\":%lld,\"aborts\":%lld,\"fault_entries\":%lld,\"recoveries\":%lld,"
        "\"saturated_cycles\":%lld,\"law_failures\":%lld,\"guard_trips\":%lld,"
        "\"goals_base_rotation\":%lld,\"goals_singular\":%lld,\"goals_unreachable\":%lld,"
        "\"ee_goals_received\":%lld,\"ee_goals_accepted\":%lld},"
        "\"goal\":{\"seq\":%lld,\"status\":\"%s\",\"joint\":%d,\"tau_needed_Nm\":%.6g,"
        "\"tau_allowed_Nm\":%.6g,\"min_duration_s\":%.6g,\"base_rot_pred_rad\":%.17g,"
        "\"radius_min\":%.6g},"
        "\"goal_auth\":{\"enabled\":%s,\"accepted\":%lld,\"unsigned\":%lld,\"bad_tag\":%lld,"
        "\"replayed\":%lld,\"too_many_senders\":%lld,\"out_of_range\":%lld,\"rejected\":%lld}}",
        extra != NULL ? extra : "", (extra != NULL && extra[0] != '\0') ? "," : "",
        (long long)c->cycles, compute, late, late_hist, queue, (long long)io->overruns,
        (long long)c->plan_steps, io->plan_steps_cycle_max,
        (long long)io->cycles_skipped, (long long)io->states_received,
        (long long)io->states_undecodable, (long long)io->states_superseded,
        (long long)io->states_lost, (long long)io->states_wrong_size, (long long)io->states_nonfinite,
        (long long)io->goals_received, (long long)io->goals_undecodable, (long long)io->messages_wrong_length,
        (long long)io->health_sent,
        (long long)io->commands_sent, (long long)io->commands_no_state, (long long)io->telemetry_sent, (long long)io->publish_errors,
        (long long)sbms_logq_dropped(io->logq),
        (double)(io->last_rx_mono_us - io->first_rx_mono_us) * 1e-6, sbms_controller_mode_str(io->ctl->mode), io->faults_seen,
        (unsigned long long)io->cmd_hash, (long long)c->states_fresh, (long long)c->states_stale,
        (long long)c->states_repeated, (long long)c->states_out_of_order, (long long)c->states_seq_jumps,
        (long long)c->states_time_warps, (long long)c->states_invalid, (long long)c->clock_errors,
        (long long)c->resyncs, (long long)c->goals_accepted, (long long)c->goals_rejected,
        (long long)c->goals_repeated, (long long)c->goals_stale, (long long)c->goals_infeasible,
        (long long)c->aborts, (long long)c->fault_entries,
        (long long)c->recoveries, (long long)c->saturated_cycles, (long long)c->law_failures,
        (long long)c->guard_trips, (long long)c->goals_base_rotation, (long long)c->goals_singular,
        (long long)c->goals_unreachable, (long long)c->ee_goals_received, (long long)c->ee_goals_accepted,
        (long long)io->ctl->verdict.seq,
        sbms_controller_goal_status_str(io->ctl->verdict.status), io->ctl->verdict.joint,
        (double)io->ctl->verdict.tau_needed_Nm, (double)io->ctl->verdict.tau_allowed_Nm,
        (double)io->ctl->verdict.min_duration_s, (double)io->ctl->verdict.base_rot_pred_rad,
        (double)io->ctl->verdict.radius_min, io->auth != NULL ? "true" : "false",
        (long long)(io->auth != NULL ? io->auth->accepted : 0), (long long)(io->auth != NULL ? io->auth->unsigned_goals : 0),
        (long long)(io->auth != NULL ? io->auth->bad_tag : 0), (long long)(io->auth != NULL ? io->auth->replayed : 0),
        (long long)(io->auth != NULL ? io->auth->too_many_senders : 0),
        (long long)(io->auth != NULL ? io->auth->out_of_range : 0), (long long)io->goals_auth_rejected);
}
