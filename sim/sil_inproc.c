/**
 * @file sil_inproc.c
 * @brief sbms-sil: plant and controller in one process, in lockstep, for batch runs.
 *
 *   sbms-sil --model FILE [--plant-model FILE] [--duration S] [--rate HZ] [--substeps K]
 *            [--wn W | --kp A[,..] [--kv B[,..]]] [--tau-default NM]
 *            [--goal a,b,.. [--traj-duration S]] [--q0 a,b,..] [--zero-momentum]
 *            [--integrator rk4|semi-euler|euler] [--transport direct|memq]
 *            [--log FILE.lcmlog] [--prefix P]
 *
 * One exchange is the same as over UDP: the plant makes state k, the controller answers it
 * (time = the state's simulation time), the plant holds that torque for `substeps` steps of
 * dt = 1 / (rate * substeps). Two transports:
 *
 *   direct  direct calls (sbms_plant_node_make_state / handle_command / advance), but
 *           every message still goes through its encoded bytes: the state is decoded by
 *           the controller side from the plant's buffer, the command by the plant side from
 *           the controller's buffer, exactly as on the wire.
 *   memq    both nodes on one in-process LCM (memq://): the plant node's own lockstep loop
 *           (sbms_plant_node_run) publishes, the controller answers in its handler.
 *
 * With --log every message (state, command, telemetry, in order) goes into an LCM event
 * log, channel names as on the wire (with the prefix), so the tools read it like the log
 * of a multi-process run; the health messages (<prefix>SBMS_HEALTH) of both nodes too, on
 * simulated time (every second, and the last of each at the end). Prints one JSON line: wall and CPU time, simulated time, the
 * real-time factors (simulated / wall time, and simulated / CPU time, which does not
 * depend on what else the machine runs), then the plant's and the controller's summaries.
 * Exit status 0 on success, 2 for bad arguments or models, 1 for a failure.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <lcm/eventlog.h>
#include <lcm/lcm.h>

#include "sbms_cli.h"
#include "sbms_model_json.h"

#include "controller.h"
#include "controller_io.h"
#include "plant_node.h"

#define SYNOPSIS "--model FILE [options]"

/* Option value ranges (the usage text states them). Kp = wn^2 <= 1e8 and the products
 * Kp e, Kv ed of the law stay far inside double and float. */
#define WN_MAX_RAD_S 1e4
#define KP_MAX_1_S2 1e8
#define KV_MAX_1_S 2e4
#define TAU_DEFAULT_MAX_NM 1e9
#define DURATION_MAX_S 1e6

static double wall_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

static double cpu_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

static int64_t epoch_us(void)
{
    struct timespec t;
    clock_gettime(CLOCK_REALTIME, &t);
    return (int64_t)t.tv_sec * 1000000 + (int64_t)(t.tv_nsec / 1000);
}

/* ---- the log -------------------------------------------------------------------------- */

typedef struct {
    lcm_eventlog_t *log;        /* NULL: no log */
    long long events;           /* events written into the stdio buffer without error */
    long long errors;           /* failed writes, flushes, fsync or close */
    int write_errno;            /* errno of the first failure */
} sil_log_t;

static void log_failed(sil_log_t *lg)
{
    if (lg->errors++ == 0) {
        lg->write_errno = errno;
    }
}

/* Flushes, fsyncs and closes the log; 0 iff every step (and every write before) succeeded. */
static int log_close(sil_log_t *lg)
{
    FILE *f;
    if (lg->log == NULL) {
        return 0;
    }
    f = lg->log->f;
    if (fflush(f) != 0 || ferror(f)) {
        log_failed(lg);
    } else if (fsync(fileno(f)) != 0 && errno != EINVAL && errno != EROFS) {
        log_failed(lg);     /* EINVAL/EROFS: a pipe or special file, nothing to sync */
    }
    if (fclose(f) != 0) {
        log_failed(lg);
    }
    free(lg->log);          /* lcm_eventlog_destroy would close f again */
    lg->log = NULL;
    return lg->errors == 0 ? 0 : -1;
}

static void log_event(sil_log_t *lg, const char *channel, const void *data, int len)
{
    lcm_eventlog_event_t ev;
    if (lg->log == NULL || len < 0) {
        return;
    }
    memset(&ev, 0, sizeof ev);
    ev.timestamp = epoch_us();
    ev.channellen = (int32_t)strlen(channel);
    ev.datalen = len;
    ev.channel = (char *)(uintptr_t)channel;   /* the API takes non-const pointers; it only reads */
    ev.data = (void *)(uintptr_t)data;
    if (lcm_eventlog_write_event(lg->log, &ev) != 0 || ferror(lg->log->f)) {
        log_failed(lg);
    } else {
        lg->events++;
    }
}

/* memq: every message on the in-process LCM goes into the log, as lcm-logger would */
static void on_any(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    log_event((sil_log_t *)user, channel, rbuf->data, (int)rbuf->data_size);
}

/* ---- direct calls ----------------------------------------------------------------------- */

static int run_direct(sbms_plant_node_t *node, sbms_ctlio_t *io, sil_log_t *lg)
{
    static sbms_command_t cmd;
    static sbms_state_t st;

    for (;;) {
        const int final_state = sbms_plant_node_done(node);

        /* plant: state k, encoded into its buffer */
        if (sbms_plant_node_make_state(node, final_state, NULL) != 0) {
            fprintf(stderr, "sbms-sil: %s\n", node->error);
            return -1;
        }
        log_event(lg, node->channel_state, node->buf, node->buf_len);
        if (node->health_fresh) {
            log_event(lg, node->channel_health, node->health_buf, node->health_len);
        }

        /* controller: decode the bytes, answer at the state's simulation time */
        if (sbms_state_t_decode(node->buf, 0, node->buf_len, &st) < 0) {
            fprintf(stderr, "sbms-sil: state does not decode\n");
            return -1;
        }
        io->states_received++;
        sbms_ctlio_take_state(io, &st, st.utime);
        if (final_state) {
            /* the last health of each node, as the nodes send them at exit */
            if (sbms_plant_node_make_health(node, 1) == 0) {
                log_event(lg, node->channel_health, node->health_buf, node->health_len);
            }
            if (sbms_ctlio_health(io, st.utime, 1) == 0) {
                log_event(lg, io->ch_health, io->health_buf, io->health_len);
            }
            return 0;
        }
        if (sbms_ctlio_cycle(io, st.utime, 0u, 0.0) != 0) {
            fprintf(stderr, "sbms-sil: command encoding failed\n");
            return -1;
        }
        log_event(lg, io->ch_command, io->cmd_buf, io->cmd_len);
        log_event(lg, io->ch_telemetry, io->tel_buf, io->tel_len);
        if (io->health_fresh) {
            log_event(lg, io->ch_health, io->health_buf, io->health_len);
        }

        /* plant: decode the command bytes, hold the torque over the exchange */
        if (sbms_command_t_decode(io->cmd_buf, 0, io->cmd_len, &cmd) < 0) {
            fprintf(stderr, "sbms-sil: command does not decode\n");
            return -1;
        }
        (void)sbms_plant_node_handle_command(node, &cmd, 0.0);  /* counts it as received */
        if (sbms_plant_node_advance(node) != 0) {
            fprintf(stderr, "sbms-sil: %s\n", node->error);
            return -1;
        }
    }
}

int main(int argc, char **argv)
{
    static sbms_model_t model, plant_model;
    static sbms_controller_t ctl;
    static sbms_ctlio_t io;
    static sbms_plant_node_t node;
    static char plant_json[4096], ctl_json[8192];
    sbms_plant_node_config_t pcfg;
    sbms_plant_state_t x0;
    sbms_ctrl_gains_t gains;
    sbms_controller_config_t cfg;
    sbms_controller_goal_t goal;
    sil_log_t lg;
    char err[256], extra[256];
    const char *model_path = NULL, *plant_path = NULL, *log_path = NULL, *prefix = "";
    const char *transport = "direct", *integrator_s = "rk4";
    double duration = 12.0, rate_hz = 1000.0, substeps = 1.0, wn = 20.0, tau_default = 100.0;
    double traj_duration = 10.0, kp[SBMS_MAX_DOF], kv[SBMS_MAX_DOF], goal_q[SBMS_MAX_DOF];
    double q0[SBMS_MAX_DOF], t0, t1, c0, c1, sim_s;
    int nkp = 0, nkv = 0, ngoal = 0, nq0 = 0, zero_momentum = 0, j, status = 0;
    sbms_plant_integrator_t integrator = SBMS_PLANT_RK4;
    lcm_t *lcm = NULL;

    {
        const sbms_opt_t opts[] = {
            {"model", SBMS_OPT_STRING, &model_path, 0, 0, 0, 0, 0, NULL, NULL, NULL, NULL, "the controller's model file (JSON); required"},
            {"plant-model", SBMS_OPT_STRING, &plant_path, 0, 0, 0, 0, 0, NULL, NULL, NULL, "--model", "the plant's model file"},
            {"duration", SBMS_OPT_NUMBER, &duration, 0.0, DURATION_MAX_S, 1, 0, 0, NULL, NULL, "s", "12", "simulated time"},
            {"rate", SBMS_OPT_NUMBER, &rate_hz, 1.0, 1e6, 0, 0, 0, NULL, NULL, "Hz", "1000", "control rate"},
            {"substeps", SBMS_OPT_NUMBER, &substeps, 1.0, 1e4, 0, 1, 0, NULL, NULL, "steps", "1", "plant steps per control period"},
            {"wn", SBMS_OPT_NUMBER, &wn, 0.0, WN_MAX_RAD_S, 1, 0, 0, NULL, NULL, "rad/s", "20", "critically damped gains Kp = wn^2, Kv = 2 wn"},
            {"kp", SBMS_OPT_LIST, kp, 0.0, KP_MAX_1_S2, 0, 0, SBMS_MAX_DOF, &nkp, NULL, "1/s^2", "from --wn", "Kp, one value or n"},
            {"kv", SBMS_OPT_LIST, kv, 0.0, KV_MAX_1_S, 0, 0, SBMS_MAX_DOF, &nkv, NULL, "1/s", "2 sqrt(Kp)", "Kv, one value or n (needs --kp)"},
            {"tau-default", SBMS_OPT_NUMBER, &tau_default, 0.0, TAU_DEFAULT_MAX_NM, 1, 0, 0, NULL, NULL, "N m", "100", "torque bound of joints without a limit"},
            {"goal", SBMS_OPT_LIST, goal_q, -1e3, 1e3, 0, 0, SBMS_MAX_DOF, &ngoal, NULL, "rad", "none", "goal joint angles, n values"},
            {"traj-duration", SBMS_OPT_NUMBER, &traj_duration, 0.0, DURATION_MAX_S, 1, 0, 0, NULL, NULL, "s", "10", "motion time of the goal"},
            {"q0", SBMS_OPT_LIST, q0, -1e3, 1e3, 0, 0, SBMS_MAX_DOF, &nq0, NULL, "rad", "0", "initial joint angles, n values"},
            {"zero-momentum", SBMS_OPT_FLAG, &zero_momentum, 0, 0, 0, 0, 0, NULL, NULL, NULL, NULL, "c* with the zero-momentum twist (the paper)"},
            {"integrator", SBMS_OPT_CHOICE, &integrator_s, 0, 0, 0, 0, 0, NULL, "rk4|semi-euler|euler", NULL, "rk4", "the plant's integration scheme"},
            {"transport", SBMS_OPT_CHOICE, &transport, 0, 0, 0, 0, 0, NULL, "direct|memq", NULL, "direct", "direct calls, or both nodes on an in-process LCM"},
            {"log", SBMS_OPT_STRING, &log_path, 0, 0, 0, 0, 0, NULL, NULL, NULL, "none", "every message into an LCM event log; every write, the final flush, fsync and close are checked (exit 1 and \"log_complete\": false on a failure)"},
            {"prefix", SBMS_OPT_STRING, &prefix, 0, 0, 0, 0, 0, NULL, NULL, NULL, "none", "channel prefix of the log"},
        };
        const int r = sbms_cli_parse("sbms-sil", SYNOPSIS, opts, (int)(sizeof opts / sizeof opts[0]), argc, argv);
        if (r != 0) {
            return r == 1 ? 0 : 2;
        }
    }
    integrator = strcmp(integrator_s, "euler") == 0        ? SBMS_PLANT_EULER
                 : strcmp(integrator_s, "semi-euler") == 0 ? SBMS_PLANT_SEMI_EULER
                                                           : SBMS_PLANT_RK4;
    if (model_path == NULL) {
        fprintf(stderr, "sbms-sil: --model FILE is required (see --help)\n");
        return 2;
    }
    if (plant_path == NULL) {
        plant_path = model_path;
    }
    if (sbms_model_json_load(model_path, &model, err, sizeof err) != 0) {
        fprintf(stderr, "sbms-sil: %s: %s\n", model_path, err);
        return 2;
    }
    if (sbms_model_json_load(plant_path, &plant_model, err, sizeof err) != 0) {
        fprintf(stderr, "sbms-sil: %s: %s\n", plant_path, err);
        return 2;
    }
    if (plant_model.n != model.n || (ngoal != 0 && ngoal != model.n) || (nq0 != 0 && nq0 != model.n)) {
        fprintf(stderr, "sbms-sil: plant model, --goal and --q0 need n = %d\n", model.n);
        return 2;
    }

    /* controller: gains, supervisor, goal */
    if (sbms_ctrl_gains_default(&gains, &model, wn, tau_default) != SBMS_OK) {
        fprintf(stderr, "sbms-sil: cannot make gains\n");
        return 2;
    }
    if ((nkp != 0 && nkp != 1 && nkp != model.n) || (nkv != 0 && nkv != 1 && nkv != model.n)
        || (nkv != 0 && nkp == 0)) {
        fprintf(stderr, "sbms-sil: --kp/--kv take 1 or %d values (and --kv needs --kp)\n", model.n);
        return 2;
    }
    for (j = 0; j < model.n && nkp > 0; ++j) {
        gains.kp_1_s2[j] = kp[nkp == 1 ? 0 : j];
        gains.kv_1_s[j] = nkv > 0 ? kv[nkv == 1 ? 0 : j] : 2.0 * sqrt(gains.kp_1_s2[j]);
    }
    (void)sbms_controller_config_default(&cfg, (int64_t)llround(1e6 / rate_hz));
    cfg.assume_zero_momentum = zero_momentum;
    cfg.lockstep = 1;                    /* the clock is the states' simulation time */
    {
        sbms_status_t cst = sbms_controller_init(&ctl, &model, &gains, &cfg);
        if (cst != SBMS_OK) {
            fprintf(stderr, "sbms-sil: controller init failed: %s (status %d)\n", sbms_status_str(cst), (int)cst);
            return 1;
        }
        cst = sbms_controller_self_test(&ctl);
        if (cst != SBMS_OK) {
            fprintf(stderr, "sbms-sil: controller self-test failed: %s (status %d)\n", sbms_status_str(cst),
                    (int)cst);
            return 1;
        }
    }
    if (ngoal > 0) {
        memset(&goal, 0, sizeof goal);
        goal.n = model.n;
        for (j = 0; j < model.n; ++j) {
            goal.q_goal_rad[j] = goal_q[j];
        }
        goal.duration_s = traj_duration;
        if (sbms_controller_set_goal(&ctl, &goal) != SBMS_OK) {
            fprintf(stderr, "sbms-sil: the --goal is malformed\n");
            return 2;
        }
    }

    /* plant: dt = period / substeps, lockstep */
    sbms_plant_node_config_default(&pcfg);
    if (strlen(prefix) >= sizeof pcfg.prefix) {
        fprintf(stderr, "sbms-sil: prefix too long\n");
        return 2;
    }
    strcpy(pcfg.prefix, prefix);
    pcfg.mode = SBMS_PLANT_NODE_LOCKSTEP;
    pcfg.substeps = (int)substeps;
    pcfg.dt_s = 1.0 / (rate_hz * substeps);
    pcfg.duration_s = duration;
    pcfg.integrator = integrator;
    /* initial state as sbms-plant makes it: q0 at rest, the base twist of zero momentum */
    sbms_plant_state_rest(&x0);
    for (j = 0; j < nq0; ++j) {
        x0.q[j] = q0[j];
    }
    {
        static sbms_plant_t probe;  /* only for its parameters */
        double tw0[6];
        if (sbms_plant_init(&probe, &plant_model, NULL) != SBMS_OK
            || sbms_plant_zero_momentum_twist(&probe.params, x0.q, x0.qd, tw0) != SBMS_OK) {
            fprintf(stderr, "sbms-sil: %s: the plant cannot use this model\n", plant_path);
            return 2;
        }
        for (j = 0; j < 3; ++j) {
            x0.v_b[j] = tw0[j];
            x0.w_b[j] = tw0[3 + j];
        }
    }

    memset(&lg, 0, sizeof lg);
    if (log_path != NULL) {
        lg.log = lcm_eventlog_create(log_path, "w");
        if (lg.log == NULL) {
            fprintf(stderr, "sbms-sil: cannot write %s: %s\n", log_path, strerror(errno));
            return 1;
        }
    }
    if (strcmp(transport, "memq") == 0) {
        lcm = lcm_create("memq://");
        if (lcm == NULL) {
            fprintf(stderr, "sbms-sil: cannot create memq:// LCM\n");
            return 1;
        }
    }
    if (sbms_plant_node_init(&node, &plant_model, &pcfg, &x0, lcm) != 0) {
        fprintf(stderr, "sbms-sil: plant: %s\n", node.error);
        return 2;
    }
    if (sbms_ctlio_init(&io, &ctl, lcm, prefix) != 0) {
        fprintf(stderr, "sbms-sil: prefix too long\n");
        return 2;
    }

    t0 = wall_s();
    c0 = cpu_s();
    if (lcm == NULL) {
        status = run_direct(&node, &io, &lg) == 0 ? 0 : 1;
    } else {
        sbms_plant_node_run_t rr;
        if (sbms_ctlio_subscribe(&io, SBMS_CTLIO_ANSWER) != 0
            || (lg.log != NULL && lcm_subscribe(lcm, ".*", on_any, &lg) == NULL)) {
            fprintf(stderr, "sbms-sil: memq subscriptions failed\n");
            return 1;
        }
        rr = sbms_plant_node_run(&node);
        /* the final state is still queued: deliver it (and log it) */
        while (lcm_handle_timeout(lcm, 0) > 0) {
        }
        /* the controller's last health, at the plant's final simulated time */
        (void)sbms_ctlio_health(&io, (int64_t)llround(sbms_plant_time_s(&node.plant) * 1e6), 1);
        while (lcm_handle_timeout(lcm, 0) > 0) {
        }
        if (rr != SBMS_PLANT_NODE_RUN_DONE) {
            fprintf(stderr, "sbms-sil: plant node stopped (%d): %s\n", (int)rr, node.error);
            status = 1;
        }
    }
    t1 = wall_s();
    c1 = cpu_s();
    sim_s = sbms_plant_time_s(&node.plant);
    if (log_path != NULL && log_close(&lg) != 0) {
        fprintf(stderr, "sbms-sil: %s: write failed (%s): the log is incomplete\n", log_path,
                strerror(lg.write_errno));
    }

    (void)sbms_plant_node_summary_json(&node, status == 0 ? "duration" : "error", plant_json, sizeof plant_json);
    snprintf(extra, sizeof extra, "\"node\":\"sbms-controller\",\"mode\":\"inproc\",\"rate_hz\":%.17g,\"n\":%d",
             rate_hz, model.n);
    (void)sbms_ctlio_summary_json(&io, extra, ctl_json, sizeof ctl_json);
    printf("{\"runner\":\"sbms-sil\",\"transport\":\"%s\",\"wall_s\":%.6f,\"cpu_s\":%.6f,\"sim_s\":%.6f,"
           "\"realtime_factor\":%.2f,\"cpu_realtime_factor\":%.2f,\"exchanges\":%lld,"
           "\"log_events\":%lld,\"log_errors\":%lld,\"log_complete\":%s,\"plant\":%s,\"controller\":%s}\n",
           transport, t1 - t0, c1 - c0, sim_s, (t1 > t0) ? sim_s / (t1 - t0) : 0.0,
           (c1 > c0) ? sim_s / (c1 - c0) : 0.0, (long long)ctl.counters.cycles, lg.errors == 0 ? lg.events : 0, lg.errors,
           (log_path == NULL || lg.errors == 0) ? "true" : "false", plant_json, ctl_json);
    fflush(stdout);

    sbms_ctlio_close(&io);
    sbms_plant_node_close(&node);
    if (lcm != NULL) {
        lcm_destroy(lcm);
    }
    return status != 0 ? status : (lg.errors != 0 ? 1 : 0);
}
