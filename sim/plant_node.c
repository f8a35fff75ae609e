/**
 * @file plant_node.c
 * @brief The plant node's pieces: state messages, command handling, stepping and the
 *        lockstep and realtime loops over LCM (see plant_node.h).
 */
#include "plant_node.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#define FNV64_OFFSET 0xcbf29ce484222325ULL
#define FNV64_PRIME 0x100000001b3ULL

double sbms_plant_node_now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void sbms_plant_node_config_default(sbms_plant_node_config_t *config)
{
    memset(config, 0, sizeof *config);
    config->prefix[0] = '\0';
    config->mode = SBMS_PLANT_NODE_LOCKSTEP;
    config->dt_s = 1e-3;
    config->substeps = 1;
    config->duration_s = 10.0;
    config->cmd_timeout_s = 2.0;
    config->stale_s = 0.1;
    config->tau_max_Nm = 1000.0;
    config->integrator = SBMS_PLANT_RK4;
    config->health_period_s = 1.0;
}

static void set_error(sbms_plant_node_t *node, const char *what, const char *detail)
{
    snprintf(node->error, sizeof node->error, "%s%s%s", what, detail ? ": " : "",
             detail ? detail : "");
}

/* lcm_subscribe takes a regular expression: escape the prefix's metacharacters */
static int channel_regex(char *out, size_t len, const char *channel)
{
    size_t k = 0;
    const char *c;
    for (c = channel; *c != '\0'; ++c) {
        if (strchr(".^$|()[]{}*+?\\", *c) != NULL) {
            if (k + 1 >= len) {
                return -1;
            }
            out[k++] = '\\';
        }
        if (k + 1 >= len) {
            return -1;
        }
        out[k++] = *c;
    }
    out[k] = '\0';
    return 0;
}

static void on_command(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    sbms_plant_node_t *node = (sbms_plant_node_t *)user;
    (void)channel;
    memset(&node->cmd_msg, 0, sizeof node->cmd_msg);
    if (sbms_command_t_decode(rbuf->data, 0, (int)rbuf->data_size, &node->cmd_msg) < 0) {
        node->count.commands_undecodable++;
        return;
    }
    if (node->ended) {
        /* after the final state: heard, counted, never applied */
        node->count.commands_received++;
        node->count.commands_ignored++;
        node->count.commands_after_end++;
        return;
    }
    (void)sbms_plant_node_handle_command(node, &node->cmd_msg, sbms_plant_node_now_s());
}

int sbms_plant_node_init(sbms_plant_node_t *node, const sbms_model_t *model,
                         const sbms_plant_node_config_t *config,
                         const sbms_plant_state_t *initial, lcm_t *lcm)
{
    sbms_plant_config_t pc;
    sbms_plant_state_t x0;
    sbms_status_t st;
    char pattern[2 * sizeof node->channel_command];
    double exchanges, lag;
    int j;

    if (node == NULL) {
        return -1;
    }
    memset(node, 0, sizeof *node);
    if (config != NULL) {
        node->config = *config;
    } else {
        sbms_plant_node_config_default(&node->config);
    }
    node->config.prefix[sizeof node->config.prefix - 1] = '\0';
    if (model == NULL) {
        set_error(node, "no model", NULL);
        return -1;
    }
    /* ranges first, one field at a time (the error names it): every later conversion to
       an integer is then in range */
    if (!(node->config.dt_s >= SBMS_PLANT_NODE_DT_MIN_S && node->config.dt_s <= SBMS_PLANT_NODE_DT_MAX_S)) {
        set_error(node, "dt_s", "must be in [1e-6, 1] s");
        return -1;
    }
    if (node->config.substeps < 1 || node->config.substeps > SBMS_PLANT_NODE_SUBSTEPS_MAX) {
        set_error(node, "substeps", "must be in [1, 1000000]");
        return -1;
    }
    if (!(node->config.tau_max_Nm > 0.0 && node->config.tau_max_Nm <= SBMS_PLANT_NODE_TAU_MAX_NM)) {
        set_error(node, "tau_max_Nm", "must be in (0, 1e6] N m");
        return -1;
    }
    if (node->config.mode != SBMS_PLANT_NODE_LOCKSTEP
        && node->config.mode != SBMS_PLANT_NODE_REALTIME) {
        set_error(node, "mode", "must be lockstep or realtime");
        return -1;
    }
    if (node->config.integrator != SBMS_PLANT_RK4 && node->config.integrator != SBMS_PLANT_SEMI_EULER
        && node->config.integrator != SBMS_PLANT_EULER) {
        set_error(node, "integrator", "must be rk4, semi-euler or euler");
        return -1;
    }
    if (!(node->config.cmd_timeout_s > 0.0 && node->config.cmd_timeout_s <= SBMS_PLANT_NODE_TIMEOUT_MAX_S)) {
        set_error(node, "cmd_timeout_s", "must be in (0, 3600] s");
        return -1;
    }
    if (!(node->config.stale_s > 0.0 && node->config.stale_s <= SBMS_PLANT_NODE_TIMEOUT_MAX_S)) {
        set_error(node, "stale_s", "must be in (0, 3600] s");
        return -1;
    }
    if (!(node->config.duration_s <= SBMS_PLANT_NODE_DURATION_MAX_S)) {
        set_error(node, "duration_s", "must be at most 1e7 s (<= 0: unlimited)");
        return -1;
    }
    if (node->config.health_period_s == 0.0) {
        node->config.health_period_s = 1.0;   /* unset: the default */
    } else if (!(node->config.health_period_s > 0.0 && node->config.health_period_s <= 1.0)) {
        set_error(node, "health_period_s", "must be in (0, 1] s (0: the default, 1 s)");
        return -1;
    }

    pc.dt_s = node->config.dt_s;
    pc.integrator = node->config.integrator;
    st = sbms_plant_init(&node->plant, model, &pc);
    if (st != SBMS_OK) {
        set_error(node, "plant model rejected", sbms_status_str(st));
        return -1;
    }
    if (initial != NULL) {
        x0 = *initial;
    } else {
        sbms_plant_state_rest(&x0);
    }
    x0.work_J = 0.0;
    st = sbms_plant_set_state(&node->plant, &x0);
    if (st != SBMS_OK) {
        set_error(node, "initial state rejected", sbms_status_str(st));
        return -1;
    }
    (void)sbms_plant_diagnose(&node->plant, &node->diag0);
    node->diag = node->diag0;

    /* exchanges until the duration: the last one may end past it by less than one */
    node->exchanges_total = 0;
    if (node->config.duration_s > 0.0) {
        exchanges = ceil(node->config.duration_s
                         / (node->config.dt_s * (double)node->config.substeps) - 1e-9);
        /* at most 1e7 s / 1e-6 s = 1e13 steps (plus one exchange of at most 1e6): far
           inside long long, also times substeps, by the ranges above */
        node->exchanges_total = (long long)(exchanges < 1.0 ? 1.0 : exchanges);
    }
    /* realtime: a usable command answers one of the last stale_s worth of states */
    lag = ceil(node->config.stale_s / (node->config.dt_s * (double)node->config.substeps) - 1e-9);
    node->stale_lag = (long long)(lag < 1.0 ? 1.0 : lag);  /* <= 3600 / 1e-6 */

    /* actuator limits: the model's, or the configured one for joints without a torque
       limit (no limits, or tau omitted: the loader then stores the largest float, so any
       value above SBMS_PLANT_NODE_TAU_MAX_NM counts as none) */
    for (j = 0; j < model->n && j < SBMS_MAX_DOF; ++j) {
        const double lim = (double)model->joint_tau_max_Nm[j];
        node->tau_limit_Nm[j] = (model->joint_limited[j] && lim > 0.0 && lim <= SBMS_PLANT_NODE_TAU_MAX_NM)
                                    ? lim : node->config.tau_max_Nm;
    }
    node->next_seq = 0;
    node->awaited_seq = -1;
    node->held_cmd_seq = -1;
    node->held_state_seq = -1;
    node->state_hash = FNV64_OFFSET;

    snprintf(node->channel_state, sizeof node->channel_state, "%sSBMS_STATE",
             node->config.prefix);
    snprintf(node->channel_command, sizeof node->channel_command, "%sSBMS_COMMAND",
             node->config.prefix);
    snprintf(node->channel_health, sizeof node->channel_health, "%sSBMS_HEALTH",
             node->config.prefix);
    node->health_next_s = 0.0;                /* the first with the first state */

    if (lcm != NULL) {
        if (channel_regex(pattern, sizeof pattern, node->channel_command) != 0) {
            set_error(node, "channel prefix too long", NULL);
            return -1;
        }
        node->sub = lcm_subscribe(lcm, pattern, on_command, node);
        if (node->sub == NULL) {
            set_error(node, "cannot subscribe", node->channel_command);
            return -2;
        }
        /* lockstep never has more than a few commands in flight; realtime may burst */
        (void)lcm_subscription_set_queue_capacity(node->sub, 1000);
    }
    node->lcm = lcm;
    return 0;
}

void sbms_plant_node_close(sbms_plant_node_t *node)
{
    if (node != NULL && node->lcm != NULL && node->sub != NULL) {
        (void)lcm_unsubscribe(node->lcm, node->sub);
        node->sub = NULL;
    }
}

static double norm3_diff(const double a[3], const double b[3])
{
    const double d0 = a[0] - b[0], d1 = a[1] - b[1], d2 = a[2] - b[2];
    return sqrt(d0 * d0 + d1 * d1 + d2 * d2);
}

int sbms_plant_node_make_state(sbms_plant_node_t *node, int final_state, sbms_state_t *msg)
{
    sbms_state_t m;
    sbms_plant_state_t x;
    double t_s, e;
    int n, i, len;

    memset(&m, 0, sizeof m);
    n = node->plant.params.n;
    sbms_plant_get_state(&node->plant, &x);
    (void)sbms_plant_diagnose(&node->plant, &node->diag);

    t_s = sbms_plant_time_s(&node->plant);
    m.utime = (int64_t)llround(t_s * 1e6);
    m.seq = node->next_seq;
    m.n = n;
    for (i = 0; i < n; ++i) {
        m.q[i] = x.q[i];
        m.qd[i] = x.qd[i];
    }
    for (i = 0; i < 3; ++i) {
        m.p_I_b[i] = x.p_I_b[i];
        m.v_b[i] = x.v_b[i];
        m.w_b[i] = x.w_b[i];
    }
    for (i = 0; i < 4; ++i) {
        m.quat_I_b[i] = x.quat_I_b[i];
    }
    for (i = 0; i < 6; ++i) {
        m.momentum_I[i] = node->diag.momentum_I[i];
    }
    m.energy_J = node->diag.energy_J;
    m.work_J = node->diag.work_J;
    m.flags = node->interval_flags | (final_state ? SBMS_PLANT_NODE_FLAG_FINAL : 0);
    node->interval_flags = 0;
    if (node->state_hook != NULL) {
        node->state_hook(node->hook_user, &m);  /* sensor faults: what the plant reports */
    }

    /* conservation statistics against the initial state */
    e = norm3_diff(node->diag.momentum_I, node->diag0.momentum_I);
    if (e > node->drift_lin_Ns) {
        node->drift_lin_Ns = e;
    }
    e = norm3_diff(node->diag.momentum_I + 3, node->diag0.momentum_I + 3);
    if (e > node->drift_ang_Nms) {
        node->drift_ang_Nms = e;
    }
    e = fabs(node->diag.energy_J - node->diag0.energy_J - node->diag.work_J);
    if (e > node->energy_err_J) {
        node->energy_err_J = e;
    }
    if (node->diag.body_lin_max > node->body_lin_max) {
        node->body_lin_max = node->diag.body_lin_max;
    }
    if (node->diag.body_ang_max > node->body_ang_max) {
        node->body_ang_max = node->diag.body_ang_max;
    }

    /* encode into the node's own buffer; hash the bytes (determinism check) */
    len = sbms_state_t_encode(node->buf, 0, (int)sizeof node->buf, &m);
    if (len < 0) {
        node->buf_len = 0;
        set_error(node, "state encoding failed", NULL);
        return -1;
    }
    node->buf_len = len;
    for (i = 0; i < len; ++i) {
        node->state_hash = (node->state_hash ^ node->buf[i]) * FNV64_PRIME;
    }

    node->count.states_sent++;
    node->next_seq++;
    node->awaited_seq = final_state ? -1 : m.seq;
    node->answered = 0;
    if (final_state) {
        node->ended = 1;
    }
    /* health every period of simulated time (the final one is the runner's) */
    node->health_fresh = 0;
    if (!final_state && t_s >= node->health_next_s) {
        /* the first period boundary after t_s, in one step (an exchange may span many) */
        node->health_next_s = (floor(t_s / node->config.health_period_s) + 1.0) * node->config.health_period_s;
        if (sbms_plant_node_make_health(node, 0) == 0) {
            node->health_fresh = 1;
        }
    }
    if (msg != NULL) {
        *msg = m;
    }
    return 0;
}

int sbms_plant_node_publish_state(sbms_plant_node_t *node, int final_state)
{
    if (node->lcm == NULL) {
        set_error(node, "no LCM instance", NULL);
        return -1;
    }
    if (sbms_plant_node_make_state(node, final_state, NULL) != 0) {
        node->count.publish_errors++;
        return -1;
    }
    if (lcm_publish(node->lcm, node->channel_state, node->buf, (unsigned int)node->buf_len)
        != 0) {
        node->count.publish_errors++;
        set_error(node, "lcm_publish failed", node->channel_state);
        return -1;
    }
    if (node->health_fresh
        && lcm_publish(node->lcm, node->channel_health, node->health_buf, (unsigned int)node->health_len) != 0) {
        node->count.publish_errors++;
        set_error(node, "lcm_publish failed", node->channel_health);
        return -1;
    }
    return 0;
}

static void health_put(sbms_plant_node_t *node, const char *name, long long value)
{
    const int k = node->health_msg.n;
    if (k < SBMS_PLANT_NODE_HEALTH_MAX) {
        node->health_names[k] = (char *)(uintptr_t)name;   /* the type has char *; only read */
        node->health_values[k] = (int64_t)value;
        node->health_msg.n = k + 1;
    }
}

int sbms_plant_node_make_health(sbms_plant_node_t *node, int final)
{
    const sbms_plant_node_counters_t *c = &node->count;
    sbms_health_t *m = &node->health_msg;
    m->utime = (int64_t)llround(sbms_plant_time_s(&node->plant) * 1e6);
    m->seq = (int64_t)c->health_sent;
    m->node = (char *)(uintptr_t)"sbms-plant";
    m->final = (int8_t)(final ? 1 : 0);
    m->n = 0;
    m->names = node->health_names;
    m->values = node->health_values;
    /* the names of the JSON summary (sbms_plant_node_summary_json) */
    health_put(node, "states_sent", c->states_sent);
    health_put(node, "commands_received", c->commands_received);
    health_put(node, "commands_applied", c->commands_applied);
    health_put(node, "commands_ignored", c->commands_ignored);
    health_put(node, "commands_rejected", c->commands_rejected);
    health_put(node, "commands_undecodable", c->commands_undecodable);
    health_put(node, "commands_unknown_state", c->commands_unknown_state);
    health_put(node, "commands_old_state", c->commands_old_state);
    health_put(node, "commands_no_state", c->commands_no_state);
    health_put(node, "commands_after_end", c->commands_after_end);
    health_put(node, "commands_saturated", c->commands_saturated);
    health_put(node, "stale_steps", c->stale_steps);
    health_put(node, "torque_saturated_steps", c->saturated_steps);
    health_put(node, "steps_undone", c->steps_undone);
    health_put(node, "skipped_steps", c->skipped_steps);
    health_put(node, "overruns", c->overruns);
    health_put(node, "drain_capped", c->drain_capped);
    health_put(node, "publish_errors", c->publish_errors);
    health_put(node, "steps", c->steps);
    health_put(node, "log_dropped", (long long)sbms_logq_dropped(node->logq));
    health_put(node, "health_sent", c->health_sent + 1);   /* this one included */
    node->health_len = sbms_health_t_encode(node->health_buf, 0, (int)sizeof node->health_buf, m);
    if (node->health_len < 0) {
        node->health_len = 0;
        set_error(node, "health encoding failed", NULL);
        return -1;
    }
    node->count.health_sent++;
    return 0;
}

int sbms_plant_node_publish_health(sbms_plant_node_t *node, int final)
{
    if (node->lcm == NULL) {
        set_error(node, "no LCM instance", NULL);
        return -1;
    }
    if (sbms_plant_node_make_health(node, final) != 0) {
        node->count.publish_errors++;
        return -1;
    }
    if (lcm_publish(node->lcm, node->channel_health, node->health_buf, (unsigned int)node->health_len) != 0) {
        node->count.publish_errors++;
        set_error(node, "lcm_publish failed", node->channel_health);
        return -1;
    }
    return 0;
}

void sbms_plant_node_report(sbms_plant_node_t *node, int at_exit)
{
    const sbms_plant_node_counters_t *c = &node->count;
    const long long ignored = c->commands_unknown_state + c->commands_old_state;
    FILE *f = node->report;
    int64_t now;
    if (f == NULL) {
        return;
    }
    now = (int64_t)llround(sbms_plant_node_now_s() * 1e6);
    (void)sbms_ratelog_line(&node->log_undecodable, now, c->commands_undecodable - node->log_undecodable.total, f,
                            "sbms-plant: %lld command message(s) that do not decode (total %lld)",
                            (long long)(c->commands_undecodable - node->log_undecodable.total), c->commands_undecodable);
    (void)sbms_ratelog_line(&node->log_rejected, now, c->commands_rejected - node->log_rejected.total, f,
                            "sbms-plant: %lld command(s) rejected: wrong n or non-finite torque, zero torque"
                            " applied (total %lld)", (long long)(c->commands_rejected - node->log_rejected.total),
                            c->commands_rejected);
    (void)sbms_ratelog_line(&node->log_ignored, now, ignored - node->log_ignored.total, f,
                            "sbms-plant: %lld command(s) ignored (totals: unknown state %lld, too old state %lld)",
                            (long long)(ignored - node->log_ignored.total), c->commands_unknown_state,
                            c->commands_old_state);
    (void)sbms_ratelog_line(&node->log_undone, now, c->steps_undone - node->log_undone.total, f,
                            "sbms-plant: %lld step(s) with a non-finite result undone (total %lld)",
                            (long long)(c->steps_undone - node->log_undone.total), c->steps_undone);
    (void)sbms_ratelog_line(&node->log_publish, now, c->publish_errors - node->log_publish.total, f,
                            "sbms-plant: %lld publish failure(s) (total %lld)",
                            (long long)(c->publish_errors - node->log_publish.total), c->publish_errors);
    if (at_exit) {
        (void)sbms_ratelog_flush(&node->log_undecodable, f, "sbms-plant: undecodable commands");
        (void)sbms_ratelog_flush(&node->log_rejected, f, "sbms-plant: rejected commands");
        (void)sbms_ratelog_flush(&node->log_ignored, f, "sbms-plant: ignored commands");
        (void)sbms_ratelog_flush(&node->log_undone, f, "sbms-plant: undone steps");
        (void)sbms_ratelog_flush(&node->log_publish, f, "sbms-plant: publish failures");
    }
}

static int command_valid(const sbms_plant_node_t *node, const sbms_command_t *cmd)
{
    int i;
    if (cmd->n != node->plant.params.n) {
        return 0;
    }
    for (i = 0; i < cmd->n; ++i) {
        if (!isfinite(cmd->tau[i])) {
            return 0;
        }
    }
    return 1;
}

/* the command's torque, saturated at the joint limits, becomes the held torque */
static void take_torque(sbms_plant_node_t *node, const sbms_command_t *cmd)
{
    const int n = node->plant.params.n;
    int i, sat = 0;
    for (i = 0; i < n; ++i) {
        const double lim = node->tau_limit_Nm[i];
        double t = cmd->tau[i];
        if (t > lim) {
            t = lim;
            sat = 1;
        } else if (t < -lim) {
            t = -lim;
            sat = 1;
        }
        node->tau_Nm[i] = t;
    }
    node->held_saturated = sat;
    if (sat) {
        node->count.commands_saturated++;
    }
}

static void zero_torque(sbms_plant_node_t *node)
{
    memset(node->tau_Nm, 0, sizeof node->tau_Nm);
    node->held_saturated = 0;
}

sbms_plant_node_cmd_result_t sbms_plant_node_handle_command(sbms_plant_node_t *node,
                                                            const sbms_command_t *cmd,
                                                            double rx_time_s)
{
    const int valid = command_valid(node, cmd);
    const long long latest = node->next_seq - 1;  /* seq of the last state made; -1: none */

    node->count.commands_received++;
    if (cmd->state_seq < 0) {
        node->count.commands_no_state++;       /* sent before its sender had a state */
    }

    if (node->config.mode == SBMS_PLANT_NODE_LOCKSTEP) {
        /* only the first answer to the awaited state counts */
        if (node->awaited_seq < 0 || cmd->state_seq != node->awaited_seq || node->answered) {
            node->count.commands_ignored++;
            return SBMS_PLANT_NODE_CMD_IGNORED;
        }
        node->answered = 1;
        if (!valid) {
            zero_torque(node);
            node->interval_flags |= SBMS_PLANT_NODE_FLAG_REJECTED;
            node->count.commands_rejected++;
            return SBMS_PLANT_NODE_CMD_REJECTED;
        }
        take_torque(node, cmd);
        node->count.commands_applied++;
        return SBMS_PLANT_NODE_CMD_APPLIED;
    }

    /* realtime: only an answer to a state this plant published, and a recent one
       (0 <= state_seq <= latest, so the difference below cannot overflow) */
    if (cmd->state_seq < 0 || cmd->state_seq > latest) {
        node->count.commands_unknown_state++;
        node->count.commands_ignored++;
        return SBMS_PLANT_NODE_CMD_IGNORED;
    }
    if (latest - cmd->state_seq > node->stale_lag) {
        node->count.commands_old_state++;
        node->count.commands_ignored++;
        return SBMS_PLANT_NODE_CMD_IGNORED;
    }
    /* the newest wins: ordered by the state answered (the plant's own sequence, so a
       restarted controller whose seq starts again is heard at once), then by seq */
    if (node->have_command
        && (cmd->state_seq < node->held_state_seq
            || (cmd->state_seq == node->held_state_seq && cmd->seq <= node->held_cmd_seq))) {
        node->count.commands_ignored++;
        return SBMS_PLANT_NODE_CMD_IGNORED;
    }
    node->have_command = 1;
    node->held_cmd_seq = cmd->seq;
    node->held_state_seq = cmd->state_seq;
    node->held_cmd_rx_s = rx_time_s;
    if (!valid) {
        zero_torque(node);
        node->held_rejected = 1;
        node->interval_flags |= SBMS_PLANT_NODE_FLAG_REJECTED;
        node->count.commands_rejected++;
        return SBMS_PLANT_NODE_CMD_REJECTED;
    }
    node->held_rejected = 0;
    take_torque(node, cmd);
    node->count.commands_applied++;
    return SBMS_PLANT_NODE_CMD_APPLIED;
}

int sbms_plant_node_hold(sbms_plant_node_t *node, double now_s)
{
    /* held_state_seq <= next_seq - 1 whenever a command is held */
    if (!node->have_command || now_s - node->held_cmd_rx_s > node->config.stale_s
        || (node->next_seq - 1) - node->held_state_seq > node->stale_lag) {
        zero_torque(node);
        node->have_command = 0;
        node->held_rejected = 0;
        node->interval_flags |= SBMS_PLANT_NODE_FLAG_STALE;
        node->count.stale_steps++;
        return 1;
    }
    if (node->held_rejected) {
        node->interval_flags |= SBMS_PLANT_NODE_FLAG_REJECTED;
    }
    return 0;
}

/* one plant step with the held torque; a non-finite result (the plant restores the
   state) is redone with zero torque, and if that fails too the state is held over the
   step; time advances in every case */
static int step_once(sbms_plant_node_t *node)
{
    static const double zero[SBMS_MAX_DOF] = {0.0};
    const int n = node->plant.params.n;
    double tau_fault[SBMS_MAX_DOF];
    const double *tau = node->tau_Nm;
    sbms_status_t st;
    int i;

    if (node->torque_hook != NULL) {
        /* actuator faults: what the actuators give for the held torque */
        node->torque_hook(node->hook_user, &node->plant, node->config.dt_s, node->tau_Nm, tau_fault);
        tau = tau_fault;
    }
    st = sbms_plant_step(&node->plant, tau);
    if (st == SBMS_OK) {
        for (i = 0; i < n; ++i) {
            if (fabs(tau[i]) > node->tau_applied_max_Nm) {
                node->tau_applied_max_Nm = fabs(tau[i]);
            }
        }
        if (node->held_saturated) {
            node->interval_flags |= SBMS_PLANT_NODE_FLAG_SATURATED;
            node->count.saturated_steps++;
        }
    } else if ((node->plant.flags & SBMS_PLANT_FLAG_DIVERGED) != 0u) {
        node->interval_flags |= SBMS_PLANT_NODE_FLAG_STEP_UNDONE;
        node->count.steps_undone++;
        st = sbms_plant_step(&node->plant, zero);
        if (st != SBMS_OK) {
            sbms_plant_hold_step(&node->plant);
        }
    } else {
        set_error(node, "plant step failed", sbms_status_str(st));
        return -1;
    }
    node->count.steps++;
    return 0;
}

int sbms_plant_node_advance(sbms_plant_node_t *node)
{
    int k;
    for (k = 0; k < node->config.substeps; ++k) {
        if (step_once(node) != 0) {
            return -1;
        }
    }
    return 0;
}

int sbms_plant_node_done(const sbms_plant_node_t *node)
{
    if (node->exchanges_total <= 0) {
        return 0;
    }
    return node->count.steps >= node->exchanges_total * (long long)node->config.substeps;
}

static int stop_requested(const sbms_plant_node_t *node)
{
    return node->stop != NULL && *node->stop != 0;
}

/* handles incoming messages for at most timeout_ms; 0 ok, -1 on an LCM error */
static int pump(sbms_plant_node_t *node, int timeout_ms)
{
    int r;
    errno = 0;  /* lcm_handle_timeout may fail without setting errno */
    r = lcm_handle_timeout(node->lcm, timeout_ms);
    if (r < 0) {
        if (errno == EINTR) {
            return 0;
        }
        set_error(node, "lcm_handle_timeout failed",
                  errno != 0 ? strerror(errno) : "LCM reported an error without a reason");
        return -1;
    }
    return r > 0 ? 1 : 0;
}

/* after a failure: the final state (state != 0) or the final health message, best effort
   (a failure is counted), with node->error left saying what ended the run */
static void publish_keeping_error(sbms_plant_node_t *node, int state)
{
    char why[sizeof node->error];
    memcpy(why, node->error, sizeof why);
    if (state) {
        (void)sbms_plant_node_publish_state(node, 1);
    } else {
        (void)sbms_plant_node_publish_health(node, 1);
    }
    memcpy(node->error, why, sizeof why);
}

static sbms_plant_node_run_t run_lockstep(sbms_plant_node_t *node)
{
    if (sbms_plant_node_publish_state(node, sbms_plant_node_done(node)) != 0) {
        return SBMS_PLANT_NODE_RUN_ERROR;
    }
    while (!sbms_plant_node_done(node)) {
        /* wait for the answer to the state just published */
        const double deadline = sbms_plant_node_now_s() + node->config.cmd_timeout_s;
        while (!node->answered) {
            double remaining;
            if (stop_requested(node)) {
                (void)sbms_plant_node_publish_state(node, 1);
                return SBMS_PLANT_NODE_RUN_STOPPED;
            }
            remaining = deadline - sbms_plant_node_now_s();
            if (remaining <= 0.0) {
                snprintf(node->error, sizeof node->error,
                         "no command for state seq %lld within %.3f s", node->awaited_seq,
                         node->config.cmd_timeout_s);
                publish_keeping_error(node, 1);
                return SBMS_PLANT_NODE_RUN_TIMEOUT;
            }
            /* wait in slices of at most 100 ms (remaining <= 3600 s: in range anyway) */
            if (pump(node, remaining >= 0.1 ? 100 : (int)ceil(remaining * 1e3)) < 0) {
                return SBMS_PLANT_NODE_RUN_ERROR;
            }
            sbms_plant_node_report(node, 0);
        }
        if (sbms_plant_node_advance(node) != 0) {
            publish_keeping_error(node, 1);
            return SBMS_PLANT_NODE_RUN_ERROR;
        }
        if (sbms_plant_node_done(node) || stop_requested(node)) {
            if (sbms_plant_node_publish_state(node, 1) != 0) {
                return SBMS_PLANT_NODE_RUN_ERROR;
            }
            return sbms_plant_node_done(node) ? SBMS_PLANT_NODE_RUN_DONE
                                              : SBMS_PLANT_NODE_RUN_STOPPED;
        }
        if (sbms_plant_node_publish_state(node, 0) != 0) {
            return SBMS_PLANT_NODE_RUN_ERROR;
        }
    }
    return SBMS_PLANT_NODE_RUN_DONE;
}

static void timespec_add_ns(struct timespec *t, long long ns)
{
    long long total = (long long)t->tv_nsec + ns;
    t->tv_sec += (time_t)(total / 1000000000LL);
    t->tv_nsec = (long)(total % 1000000000LL);
}

/* a CLOCK_MONOTONIC time in ns (uptime: far below 2^63 ns, ~292 years) */
static long long timespec_ns(const struct timespec *t)
{
    return (long long)t->tv_sec * 1000000000LL + (long long)t->tv_nsec;
}

/* 1 if a is earlier than b */
static int timespec_before(const struct timespec *a, const struct timespec *b)
{
    return a->tv_sec < b->tv_sec || (a->tv_sec == b->tv_sec && a->tv_nsec < b->tv_nsec);
}

static sbms_plant_node_run_t run_realtime(sbms_plant_node_t *node)
{
    const long long dt_ns = llround(node->config.dt_s * 1e9);  /* >= 1000: dt_s >= 1e-6 (init) */
    struct timespec next;
    int in_exchange = 0;

    if (sbms_plant_node_publish_state(node, 0) != 0) {
        return SBMS_PLANT_NODE_RUN_ERROR;
    }
    clock_gettime(CLOCK_MONOTONIC, &next);
    while (!sbms_plant_node_done(node)) {
        struct timespec now;
        double drain_end_s;
        int r = 0, k;

        if (stop_requested(node)) {
            (void)sbms_plant_node_publish_state(node, 1);
            return SBMS_PLANT_NODE_RUN_STOPPED;
        }
        /* acquire: the commands that have arrived, at most DRAIN_MAX and for at most a
           quarter of a step (a flood must not eat the step), then the hold rule */
        drain_end_s = sbms_plant_node_now_s() + 0.25 * node->config.dt_s;
        for (k = 0; k < SBMS_PLANT_NODE_DRAIN_MAX; ++k) {
            if (k > 0 && sbms_plant_node_now_s() > drain_end_s) {
                break;
            }
            r = pump(node, 0);
            if (r < 0) {
                return SBMS_PLANT_NODE_RUN_ERROR;
            }
            if (r == 0) {
                break;
            }
        }
        if (r > 0) {
            node->count.drain_capped++;  /* stopped with messages (maybe) still waiting */
        }
        (void)sbms_plant_node_hold(node, sbms_plant_node_now_s());
        sbms_plant_node_report(node, 0);

        /* step; a state after every substeps steps */
        if (step_once(node) != 0) {
            publish_keeping_error(node, 1);
            return SBMS_PLANT_NODE_RUN_ERROR;
        }
        if (++in_exchange == node->config.substeps) {
            in_exchange = 0;
            if (sbms_plant_node_publish_state(node, sbms_plant_node_done(node)) != 0) {
                return SBMS_PLANT_NODE_RUN_ERROR;
            }
            if (sbms_plant_node_done(node)) {
                return SBMS_PLANT_NODE_RUN_DONE;
            }
        }

        /* next absolute deadline; a step that ended after it is an overrun, and deadlines
           already passed are skipped (not integrated), never run in a burst */
        timespec_add_ns(&next, dt_ns);
        clock_gettime(CLOCK_MONOTONIC, &now);
        if (timespec_before(&next, &now)) {
            /* whole deadlines passed up to now, then the first one after it (monotonic
               times in ns are far below 2^63, so the difference cannot overflow) */
            const long long late_ns = timespec_ns(&now) - timespec_ns(&next);
            const long long missed = late_ns / dt_ns + 1;
            node->count.overruns++;
            node->count.skipped_steps += missed;
            node->interval_flags |= SBMS_PLANT_NODE_FLAG_SKIPPED;
            timespec_add_ns(&next, missed * dt_ns);
        }
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL) == EINTR) {
            if (stop_requested(node)) {
                break;
            }
        }
    }
    (void)sbms_plant_node_publish_state(node, 1);
    return SBMS_PLANT_NODE_RUN_DONE;
}

/* realtime, after the final state: a controller still sends until it has seen it, so the
   commands already on their way (a period or two of them) are heard and counted
   (after_end): until 20 ms pass without one, for at most 50 ms and DRAIN_MAX messages (a
   flood must not keep the node alive) */
#define AFTER_END_QUIET_MS 20
#define AFTER_END_MAX_S 0.05

static void drain_after_end(sbms_plant_node_t *node)
{
    const double t_end = sbms_plant_node_now_s() + AFTER_END_MAX_S;
    int k;
    for (k = 0; k < SBMS_PLANT_NODE_DRAIN_MAX && !stop_requested(node); ++k) {
        const double left_ms = (t_end - sbms_plant_node_now_s()) * 1e3;
        if (left_ms <= 0.0) {
            break;
        }
        if (pump(node, left_ms < AFTER_END_QUIET_MS ? (int)ceil(left_ms) : AFTER_END_QUIET_MS) <= 0) {
            break;
        }
    }
}

sbms_plant_node_run_t sbms_plant_node_run(sbms_plant_node_t *node)
{
    sbms_plant_node_run_t rr;
    if (node->lcm == NULL) {
        set_error(node, "no LCM instance", NULL);
        return SBMS_PLANT_NODE_RUN_ERROR;
    }
    if (node->config.mode == SBMS_PLANT_NODE_REALTIME) {
        rr = run_realtime(node);
        if (node->ended) {
            drain_after_end(node);
        }
    } else {
        rr = run_lockstep(node);
    }
    /* the last health message: every count of the run, this one included; its failure
       is counted, but the error text stays that of what ended the run */
    if (rr == SBMS_PLANT_NODE_RUN_ERROR || rr == SBMS_PLANT_NODE_RUN_TIMEOUT) {
        publish_keeping_error(node, 0);
    } else {
        (void)sbms_plant_node_publish_health(node, 1);
    }
    sbms_plant_node_report(node, 1);
    return rr;
}

/* a JSON number with 17 significant digits, or null when not finite (JSON has no inf) */
static const char *json_num(char out[32], double v)
{
    if (isfinite(v)) {
        snprintf(out, 32, "%.17g", v);
    } else {
        snprintf(out, 32, "null");
    }
    return out;
}

int sbms_plant_node_summary_json(const sbms_plant_node_t *node, const char *stop_reason,
                                 char *buf, size_t len)
{
    const sbms_plant_node_counters_t *c = &node->count;
    const double lin_scale = node->body_lin_max > 0.0 ? node->body_lin_max : 1.0;
    const double ang_scale = node->body_ang_max > 0.0 ? node->body_ang_max : 1.0;
    char j[8][32];
    return snprintf(
        buf, len,
        "{\"mode\":\"%s\",\"stop\":\"%s\",\"integrator\":\"%s\",\"dt_s\":%.17g,\"substeps\":%d,"
        "\"n\":%d,\"steps\":%lld,\"sim_time_s\":%.17g,\"states_sent\":%lld,"
        "\"commands_received\":%lld,\"commands_applied\":%lld,\"commands_ignored\":%lld,"
        "\"commands_rejected\":%lld,\"commands_undecodable\":%lld,"
        "\"commands_unknown_state\":%lld,\"commands_old_state\":%lld,\"commands_saturated\":%lld,"
        "\"torque_saturated_steps\":%lld,\"tau_applied_max_Nm\":%.17g,\"steps_undone\":%lld,"
        "\"stale_steps\":%lld,\"overruns\":%lld,\"skipped_steps\":%lld,\"skipped_s\":%.17g,"
        "\"drain_capped\":%lld,\"publish_errors\":%lld,\"commands_no_state\":%lld,\"commands_after_end\":%lld,\"health_sent\":%lld,\"log_dropped\":%lld,"
        "\"momentum_drift_linear_Ns\":%s,\"momentum_drift_angular_Nms\":%s,"
        "\"momentum_drift_linear_rel\":%s,\"momentum_drift_angular_rel\":%s,"
        "\"energy_J\":%s,\"energy0_J\":%s,\"work_J\":%s,"
        "\"energy_balance_error_J\":%s,\"state_hash\":\"%016llx\"}",
        node->config.mode == SBMS_PLANT_NODE_REALTIME ? "realtime" : "lockstep",
        stop_reason != NULL ? stop_reason : "", sbms_plant_integrator_str(node->config.integrator),
        node->config.dt_s, node->config.substeps, node->plant.params.n, c->steps,
        sbms_plant_time_s(&node->plant), c->states_sent, c->commands_received,
        c->commands_applied, c->commands_ignored, c->commands_rejected, c->commands_undecodable,
        c->commands_unknown_state, c->commands_old_state, c->commands_saturated, c->saturated_steps,
        node->tau_applied_max_Nm, c->steps_undone, c->stale_steps, c->overruns, c->skipped_steps,
        (double)c->skipped_steps * node->config.dt_s, c->drain_capped, c->publish_errors,
        c->commands_no_state, c->commands_after_end, c->health_sent, (long long)sbms_logq_dropped(node->logq),
        json_num(j[0], node->drift_lin_Ns), json_num(j[1], node->drift_ang_Nms),
        json_num(j[2], node->drift_lin_Ns / lin_scale), json_num(j[3], node->drift_ang_Nms / ang_scale),
        json_num(j[4], node->diag.energy_J), json_num(j[5], node->diag0.energy_J),
        json_num(j[6], node->diag.work_J), json_num(j[7], node->energy_err_J),
        (unsigned long long)node->state_hash);
}
