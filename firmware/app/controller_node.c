/**
 * @file controller_node.c
 * @brief sbms-controller: the joint controller (controller.h) as an LCM node.
 *
 *   sbms-controller --model FILE [--lcm-url URL] [--telemetry-url URL] [--prefix P]
 *                   [--mode lockstep|realtime]
 *                   [--rate HZ] [--wn W | --kp A[,..] [--kv B[,..]]] [--tau-default NM]
 *                   [--goal a,b,.. [--duration S]] [--exit-after S] [--exit-on-plant-done]
 *                   [--sched-fifo] [--fifo-prio P] [--cpu N] [--spin-us US]
 *                   [--zero-momentum] [--idle-hold]
 *                   [--stale-cycles K] [--no-state-ms MS] [--recover K] [--max-seq-gap K]
 *                   [--goal-margin F] [--goal-max-age S] [--health-period S]
 *                   [--goal-base-rot-max DEG] [--goal-radius-min R] [--log-lines N]
 *                   [--ee-sigma0 S] [--ee-lambda-max M] [--ee-sigma-min S]
 *
 * Options come from one table (sbms_cli_parse over getopt_long): --help lists each with
 * its unit, range and default; a bad one is one line naming it, exit status 2.
 *
 * Subscribes <prefix>SBMS_STATE and <prefix>SBMS_GOAL; publishes <prefix>SBMS_COMMAND and
 * <prefix>SBMS_TELEMETRY and <prefix>SBMS_HEALTH (both on --telemetry-url if given: a
 * multicast port only the logger listens to keeps them out of the plant's receive path).
 * Health (sbms.health_t, every --health-period of the controller's clock, so on simulated
 * time in lockstep, and once more at exit with final = 1): the counters by name, as in
 * the JSON summary. Repeated error lines on stderr: at most one a second per kind, with
 * the number suppressed (sbms_ratelog.h).
 *
 * Logging never blocks the loop (sbms_logq.h): once the scheduling and CPU set-up are
 * done (before LCM starts), every line, the "ready" line, the reports and the lines at
 * exit included, is copied into a static ring of --log-lines lines (at most 64 of 256
 * bytes) that a SCHED_OTHER thread ("sbms-log", on the CPUs LCM's receive thread gets)
 * writes to stderr. A stderr that is not drained (a full pipe, a paused terminal) blocks
 * only that thread; lines that find the ring full are dropped and counted (log_dropped in
 * health and summary, a line at exit). At exit the drain waits at most 0.5 s, then the
 * thread is cancelled in its write and the rest counts as dropped. stderr's flags are not
 * changed (O_NONBLOCK would be shared with the parent's open file description).
 *
 *   lockstep  answers each state at once: one command per state, state_seq = its seq; the
 *             controller's clock is the state's simulation time, so a run is deterministic.
 *   realtime  a fixed-rate loop on clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME): wake,
 *             take every message waiting (non-blocking), run one cycle on the latest state,
 *             publish. Lateness = wake-up time - deadline; a cycle more than half a period
 *             late is an overrun and its command carries SBMS_FAULT_OVERRUN (the supervisor
 *             flags a state that was not fresh with STALE_STATE, so a late or repeated
 *             answer is never unmarked); deadlines missed entirely are skipped, not caught
 *             up in a burst.
 *
 * Real-time set-up (realtime mode): the node locks its memory, present and future
 * (mlockall), and touches 256 KiB of its stack once, before LCM starts, so that the loop
 * takes no page fault (a message says so when locking is not permitted; the run goes on).
 * With --sched-fifo every thread runs SCHED_FIFO at --fifo-prio where permitted, but the
 * log ring's drain thread (SCHED_OTHER). With
 * --cpu N the loop's thread runs on CPU N alone and LCM's receive thread on the other
 * CPUs: it inherits the loop's priority, and a SCHED_FIFO thread is not preempted by one of
 * equal priority, so on the same CPU a state arriving just before a deadline would hold
 * the wake-up back by the receive work; beside it, the loop only takes what is queued.
 * (On a machine with one CPU both share it.) With --spin-us S the loop sleeps until S us
 * before each deadline and busy-waits on CLOCK_MONOTONIC for the rest (a CPU of its own
 * recommended). The summary gives the lateness distribution (p50, p90, p99, p999, max and
 * a histogram), the overruns, and what was applied ("mlock", "cpu", "spin_us").
 *
 * After start-up the loop does not allocate: messages are decoded into and encoded from
 * static buffers (controller_io.h) and sent with lcm_publish. (LCM's own receive path is
 * LCM's.) Once subscribed it writes "sbms-controller: ready ..." on stderr. On SIGINT/SIGTERM, at --exit-after seconds of wall time, or (with
 * --exit-on-plant-done) when the plant's final state arrives, the node prints one JSON
 * summary line on stdout and exits 0. Exit status 2: bad arguments or model; 1: LCM or
 * self-test failure. On an LCM failure in the loop (lcm_handle; at start-up lcm_create,
 * lcm_subscribe, lcm_get_fileno) one line names the call (a start-up failure once LCM
 * exists, the loop's CPU included, releases every LCM handle); from the loop the node then
 * publishes one last command, zero torque in FAULT answering the state the last one
 * answered (seq + 1), writes its summary ("exit":"error") and exits 1. A failing publish
 * is counted (publish_errors), reported rate-limited, and the loop goes on.
 */
#include <errno.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#ifdef __linux__
#include <sys/prctl.h>
#endif

#include "sbms_cli.h"
#include "sbms_model_json.h"
#include "sbms_rt.h"
#include "sbms_fp_traps.h"
#include "sbms_lcm_url.h"
#include "sbms_logq.h"

#include "controller.h"
#include "controller_io.h"

static volatile sig_atomic_t g_stop = 0;

/* the node's lines once the log ring runs (sbms_logq.h): the loop never writes to stderr
 * itself; before that, stderr */
static sbms_logq_t g_logq;
static FILE *g_log = NULL;

/* the end of the log ring (bounded: SBMS_LOGQ_EXIT_MS); nothing before it started */
static void log_end(void)
{
    if (g_log != NULL) {
        (void)sbms_logq_stop(&g_logq, SBMS_LOGQ_EXIT_MS);
        g_log = NULL;
    }
}

/* a start-up failure once LCM exists: every handle released, the log ended */
static int fail_after_lcm(sbms_ctlio_t *io, lcm_t *lcm, lcm_t *lcm_tel, int status)
{
    sbms_ctlio_close(io);
    if (lcm_tel != NULL) {
        lcm_destroy(lcm_tel);
    }
    if (lcm != NULL) {
        lcm_destroy(lcm);
    }
    log_end();
    return status;
}

static void on_signal(int sig)
{
    (void)sig;
    g_stop = 1;
}

#define SYNOPSIS "--model FILE [options]"

static void timespec_add_ns(struct timespec *t, long long ns)
{
    long long total = (long long)t->tv_nsec + ns;
    t->tv_sec += (time_t)(total / 1000000000LL);
    t->tv_nsec = (long)(total % 1000000000LL);
}

static double timespec_us(const struct timespec *t)
{
    return (double)t->tv_sec * 1e6 + (double)t->tv_nsec * 1e-3;
}

static double mono_us(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return timespec_us(&t);
}

/* handles every message already waiting (at most max), without blocking */
static int drain(lcm_t *lcm, int fd, int max)
{
    struct pollfd pfd;
    int k;
    for (k = 0; k < max; ++k) {
        pfd.fd = fd;
        pfd.events = POLLIN;
        pfd.revents = 0;
        if (poll(&pfd, 1, 0) <= 0 || (pfd.revents & POLLIN) == 0) {
            break;
        }
        if (lcm_handle(lcm) != 0) {
            return -1;
        }
    }
    return k;
}

/* An error exit leaves the plant holding the last torque until its stale limit: the last
 * act is one more command, zero torque in FAULT, answering the same state (so a realtime
 * plant takes it at once as the newest; a lockstep plant, whose answer it is not, ignores
 * it and steps no further). Nothing when no command was ever sent. 0 if published. */
static int publish_safe_stop(sbms_ctlio_t *io)
{
    sbms_command_t m = io->cmd_msg;
    uint8_t buf[sizeof io->cmd_buf];
    int j, len;
    if (io->commands_sent == 0) {
        return 0;
    }
    for (j = 0; j < (int)(sizeof m.tau / sizeof m.tau[0]); ++j) {
        m.tau[j] = 0.0;
    }
    m.seq += 1;
    m.mode = (int8_t)SBMS_CONTROLLER_FAULT;
    m.saturated = 0;
    len = sbms_command_t_encode(buf, 0, (int)sizeof buf, &m);
    if (len < 0 || lcm_publish(io->lcm, io->ch_command, buf, (unsigned)len) != 0) {
        io->publish_errors++;
        return -1;
    }
    io->commands_sent++;
    return 0;
}

int main(int argc, char **argv)
{
    /* large objects live in static storage; nothing is allocated after start-up */
    static sbms_model_t model;
    static sbms_controller_t ctl;
    static sbms_ctlio_t io;
    static char summary[8192];
    sbms_ctrl_gains_t gains;
    sbms_controller_config_t cfg;
    sbms_controller_goal_t goal;
    struct sigaction sa;
    char err[256], extra[768];
    const char *model_path = NULL, *url = NULL, *tel_url = NULL, *prefix = "", *mode = "lockstep";
    const char *sched = "other", *reason = "signal", *key_path = NULL;
    static sbms_goal_auth_t auth;
    double rate_hz = 1000.0, wn = 20.0, tau_default = 100.0, duration = 10.0, exit_after = 0.0;
    double kp[SBMS_MAX_DOF], kv[SBMS_MAX_DOF], goal_q[SBMS_MAX_DOF];
    double stale_cycles = 3.0, no_state_ms = 50.0, recover = 10.0, fifo_prio = 80.0;
    double max_seq_gap = 1000.0, goal_margin = 0.8, goal_max_age = 10.0, health_period = 1.0;
    double goal_base_rot_max_deg = 0.0, goal_radius_min = 0.0;
    double cpu = -1.0, spin_us = 0.0, log_lines = (double)SBMS_LOGQ_LINES;
    double ee_sigma0 = -1.0, ee_lambda_max = -1.0, ee_sigma_min = -1.0;   /* < 0: scaled from the model */
    const char *mlock_state = "off";
    int nkp = 0, nkv = 0, ngoal = 0, exit_on_done = 0, want_fifo = 0, zero_momentum = 0;
    int allow_network = 0;
    const char *fp_traps = "off";
    int idle_hold = 0, realtime, j, fd, status = 0;
    lcm_t *lcm, *lcm_tel = NULL;
    double t_start_us;

    {
        const sbms_opt_t opts[] = {
            {"model", SBMS_OPT_STRING, &model_path, 0, 0, 0, 0, 0, NULL, NULL, NULL, NULL, "model file (JSON, models/README.md); required"},
            {"lcm-url", SBMS_OPT_STRING, &url, 0, 0, 0, 0, 0, NULL, NULL, NULL, "LCM's", "LCM URL"},
            {"telemetry-url", SBMS_OPT_STRING, &tel_url, 0, 0, 0, 0, 0, NULL, NULL, NULL, "--lcm-url", "publish telemetry on this LCM URL"},
            {"prefix", SBMS_OPT_STRING, &prefix, 0, 0, 0, 0, 0, NULL, NULL, NULL, "none", "channel prefix"},
            {"mode", SBMS_OPT_CHOICE, &mode, 0, 0, 0, 0, 0, NULL, "lockstep|realtime", NULL, "lockstep", "answer each state, or a fixed-rate loop"},
            {"rate", SBMS_OPT_NUMBER, &rate_hz, 1.0, 1e5, 0, 0, 0, NULL, NULL, "Hz", "1000", "control rate"},
            {"wn", SBMS_OPT_NUMBER, &wn, 0.0, 1e4, 1, 0, 0, NULL, NULL, "rad/s", "20", "critically damped gains Kp = wn^2, Kv = 2 wn"},
            {"kp", SBMS_OPT_LIST, kp, 0.0, 1e8, 0, 0, SBMS_MAX_DOF, &nkp, NULL, "1/s^2", "from --wn", "Kp, one value or n (alone: Kv = 2 sqrt(Kp))"},
            {"kv", SBMS_OPT_LIST, kv, 0.0, 1e4, 0, 0, SBMS_MAX_DOF, &nkv, NULL, "1/s", "2 sqrt(Kp)", "Kv, one value or n (needs --kp)"},
            {"tau-default", SBMS_OPT_NUMBER, &tau_default, 0.0, 1e6, 1, 0, 0, NULL, NULL, "N m", "100", "torque limit of joints the model gives none"},
            {"goal", SBMS_OPT_LIST, goal_q, -1e3, 1e3, 0, 0, SBMS_MAX_DOF, &ngoal, NULL, "rad", "none", "a goal at start (n values)"},
            {"duration", SBMS_OPT_NUMBER, &duration, 0.0, 1e6, 1, 0, 0, NULL, NULL, "s", "10", "motion time of --goal"},
            {"exit-after", SBMS_OPT_NUMBER, &exit_after, 0.0, 1e9, 0, 0, 0, NULL, NULL, "s", "0 (never)", "exit after this wall time"},
            {"exit-on-plant-done", SBMS_OPT_FLAG, &exit_on_done, 0, 0, 0, 0, 0, NULL, NULL, NULL, NULL, "exit when the plant's final state arrives"},
            {"sched-fifo", SBMS_OPT_FLAG, &want_fifo, 0, 0, 0, 0, 0, NULL, NULL, NULL, NULL, "SCHED_FIFO for every thread, and mlockall, where permitted"},
            {"fifo-prio", SBMS_OPT_NUMBER, &fifo_prio, 1.0, 99.0, 0, 1, 0, NULL, NULL, NULL, "80", "SCHED_FIFO priority"},
            {"cpu", SBMS_OPT_NUMBER, &cpu, 0.0, 1023.0, 0, 1, 0, NULL, NULL, NULL, "none", "run the loop on this CPU alone (LCM's receive thread on the others)"},
            {"spin-us", SBMS_OPT_NUMBER, &spin_us, 0.0, 1e5, 0, 0, 0, NULL, NULL, "us", "0", "realtime: busy-wait this long before each deadline (below the period)"},
            {"zero-momentum", SBMS_OPT_FLAG, &zero_momentum, 0, 0, 0, 0, 0, NULL, NULL, NULL, NULL, "c* with the zero-momentum base twist (the paper) instead of the measured one"},
            {"idle-hold", SBMS_OPT_FLAG, &idle_hold, 0, 0, 0, 0, 0, NULL, NULL, NULL, NULL, "without a goal, hold the first measured q (default: zero torque)"},
            {"stale-cycles", SBMS_OPT_NUMBER, &stale_cycles, 1.0, 1e6, 0, 0, 0, NULL, NULL, "periods", "3", "a state older than this: FAULT"},
            {"no-state-ms", SBMS_OPT_NUMBER, &no_state_ms, 0.0, 3.6e6, 1, 0, 0, NULL, NULL, "ms", "50", "no state for this long: NO_STATE"},
            {"recover", SBMS_OPT_NUMBER, &recover, 1.0, 1e6, 0, 1, 0, NULL, NULL, "states", "10", "fresh valid states to leave FAULT (and to adopt a new stream)"},
            {"max-seq-gap", SBMS_OPT_NUMBER, &max_seq_gap, 1.0, 1e6, 0, 1, 0, NULL, NULL, NULL, "1000", "largest seq step of a plausible next state"},
            {"goal-margin", SBMS_OPT_NUMBER, &goal_margin, 0.0, 1.0, 1, 0, 0, NULL, NULL, NULL, "0.8", "a goal may need at most this fraction of tau_max"},
            {"fp-traps", SBMS_OPT_CHOICE, &fp_traps, 0, 0, 0, 0, 0, NULL, "on|off", NULL, "off", "trap invalid operations, divisions by zero and overflows (abort with the address; for SIL runs)"},
            {"allow-network", SBMS_OPT_FLAG, &allow_network, 0, 0, 0, 0, 0, NULL, NULL, NULL, NULL, "accept an LCM URL that reaches beyond this host (udpm ttl > 0, tcpq)"},
            {"key", SBMS_OPT_STRING, &key_path, 0, 0, 0, 0, 0, NULL, NULL, NULL, "none: goals are not authenticated", "take only goals signed with this 32-byte key (a file of mode 0600), with a counter above this start (goal_auth.h)"},
            {"goal-max-age", SBMS_OPT_NUMBER, &goal_max_age, 0.0, 1e6, 0, 0, 0, NULL, NULL, "s", "10", "a goal whose utime is further than this from the wall clock is stale (0: no check)"},
            {"goal-base-rot-max", SBMS_OPT_NUMBER, &goal_base_rot_max_deg, 0.0, 180.0, 0, 0, 0, NULL, NULL, "deg", "0 (no limit)", "reject a goal whose motion is predicted to turn the base by more than this"},
            {"goal-radius-min", SBMS_OPT_NUMBER, &goal_radius_min, 0.0, 1e6, 0, 0, 0, NULL, NULL, "m/s^2 per N m", "0 (no check)", "reject a goal whose path has a smaller dynamic-manipulability radius (a singularity)"},
            {"log-lines", SBMS_OPT_NUMBER, &log_lines, 1.0, (double)SBMS_LOGQ_LINES, 0, 1, 0, NULL, NULL, "lines", "64", "depth of the log ring that stderr is written from (lines beyond it are dropped and counted: log_dropped)"},
            {"ee-sigma0", SBMS_OPT_NUMBER, &ee_sigma0, 0.0, 1e6, 1, 0, 0, NULL, NULL, "m/s^2 per N m", "2e-3 x 360 kg m / (M L)", "end-effector goals: the damping starts below this manipulability sigma (M: link mass, L: reach)"},
            {"ee-lambda-max", SBMS_OPT_NUMBER, &ee_lambda_max, 0.0, 1e6, 0, 0, 0, NULL, NULL, "m", "0.05 x L / 6 m", "end-effector goals: the largest damping, at sigma = 0"},
            {"ee-sigma-min", SBMS_OPT_NUMBER, &ee_sigma_min, 0.0, 1e6, 0, 0, 0, NULL, NULL, "m/s^2 per N m", "1e-3 x 360 kg m / (M L)", "end-effector goals: a predicted motion whose sigma falls below this is singular (0: no check)"},
            {"health-period", SBMS_OPT_NUMBER, &health_period, 1e-3, 1.0, 0, 0, 0, NULL, NULL, "s", "1", "period of the health message (controller's clock: simulated time in lockstep)"},
        };
        const int r = sbms_cli_parse("sbms-controller", SYNOPSIS, opts, (int)(sizeof opts / sizeof opts[0]), argc, argv);
        if (r != 0) {
            return r == 1 ? 0 : 2;
        }
    }
    if (model_path == NULL) {
        fprintf(stderr, "sbms-controller: --model FILE is required (see --help)\n");
        return 2;
    }
    if (sbms_model_json_load(model_path, &model, err, sizeof err) != 0) {
        fprintf(stderr, "sbms-controller: %s: %s\n", model_path, err);
        return 2;
    }
    realtime = strcmp(mode, "realtime") == 0;
    if (spin_us > 0.0 && !realtime) {
        fprintf(stderr, "sbms-controller: --spin-us: needs --mode realtime\n");
        return 2;
    }
    if (spin_us > 0.0 && spin_us >= 1e6 / rate_hz) {
        fprintf(stderr, "sbms-controller: --spin-us: '%.6g' must be below the period (%.6g us at --rate %.6g)\n",
                spin_us, 1e6 / rate_hz, rate_hz);
        return 2;
    }
    if (cpu >= 0.0) {
        char allowed[128];
        if (sbms_rt_cpu_allowed((int)cpu, allowed, (int)sizeof allowed) != 0) {
            fprintf(stderr, "sbms-controller: --cpu: '%d' is not a CPU this process may run on (allowed: %s)\n",
                    (int)cpu, allowed);
            return 2;
        }
    }

    /* gains: critically damped from wn, or explicit per joint */
    if (sbms_ctrl_gains_default(&gains, &model, (sbms_real)wn, (sbms_real)tau_default) != SBMS_OK) {
        fprintf(stderr, "sbms-controller: cannot make gains\n");
        return 2;
    }
    if ((nkp != 0 && nkp != 1 && nkp != model.n) || (nkv != 0 && nkv != 1 && nkv != model.n)
        || (nkv != 0 && nkp == 0)) {
        fprintf(stderr, "sbms-controller: --kp/--kv take 1 or %d values (and --kv needs --kp)\n", model.n);
        return 2;
    }
    for (j = 0; j < model.n && nkp > 0; ++j) {
        gains.kp_1_s2[j] = (sbms_real)kp[nkp == 1 ? 0 : j];
        gains.kv_1_s[j] = (sbms_real)(nkv > 0 ? kv[nkv == 1 ? 0 : j] : 2.0 * sqrt((double)gains.kp_1_s2[j]));
    }
    if (sbms_ctrl_gains_check(&gains, &model) != SBMS_OK) {
        fprintf(stderr, "sbms-controller: gains must be finite and >= 0\n");
        return 2;
    }

    /* supervisor configuration */
    (void)sbms_controller_config_default(&cfg, (int64_t)llround(1e6 / rate_hz));
    cfg.stale_limit_us = (int64_t)llround(stale_cycles * (double)cfg.period_us);
    cfg.no_state_limit_us = (int64_t)llround(no_state_ms * 1e3);
    if (cfg.no_state_limit_us < cfg.stale_limit_us) {
        cfg.no_state_limit_us = cfg.stale_limit_us;
    }
    cfg.recover_count = (int)recover;
    cfg.assume_zero_momentum = zero_momentum;
    cfg.idle_hold = idle_hold;
    cfg.lockstep = !realtime;
    cfg.max_seq_gap = (int64_t)max_seq_gap;
    cfg.goal_tau_margin = (sbms_real)goal_margin;
    cfg.goal_max_age_us = (int64_t)llround(goal_max_age * 1e6);
    cfg.goal_base_rot_max_rad = (sbms_real)(goal_base_rot_max_deg * 3.14159265358979323846 / 180.0);
    cfg.goal_radius_min = (sbms_real)goal_radius_min;
    {
        /* the end-effector thresholds: table1's scaled for the model, each option given
         * replacing its value (physical, as given) */
        sbms_rac_thresholds_t th;
        if (sbms_rac_thresholds_for_model(&model, NULL, &th) != SBMS_OK) {
            fprintf(stderr, "sbms-controller: %s: no link mass or length to scale the end-effector thresholds by\n",
                    model_path);
            return 2;
        }
        cfg.ee_sigma0 = ee_sigma0 >= 0.0 ? (sbms_real)ee_sigma0 : th.sigma0;
        cfg.ee_lambda_max = ee_lambda_max >= 0.0 ? (sbms_real)ee_lambda_max : th.lambda_max;
        cfg.ee_sigma_min = ee_sigma_min >= 0.0 ? (sbms_real)ee_sigma_min : th.sigma_min;
        cfg.ee_thresholds_scaled = 0;
    }
    if (sbms_controller_init(&ctl, &model, &gains, &cfg) != SBMS_OK) {
        fprintf(stderr, "sbms-controller: bad controller configuration (the limits must satisfy"
                        " period <= stale limit <= no-state limit)\n");
        return 2;
    }
    {
        const sbms_status_t st = sbms_controller_self_test(&ctl);
        if (st != SBMS_OK) {
            fprintf(stderr, "sbms-controller: self-test failed: %s (the law at rest on this model"
                            " and these gains)\n", sbms_status_str(st));
            return 1;
        }
    }
    if (ngoal > 0) {
        if (ngoal != model.n) {
            fprintf(stderr, "sbms-controller: --goal needs %d numbers (the model's n)\n", model.n);
            return 2;
        }
        memset(&goal, 0, sizeof goal);
        goal.n = model.n;
        for (j = 0; j < model.n; ++j) {
            goal.q_goal_rad[j] = (sbms_real)goal_q[j];
        }
        goal.duration_s = (sbms_real)duration;
        if (sbms_controller_set_goal(&ctl, &goal) != SBMS_OK) {
            fprintf(stderr, "sbms-controller: the --goal is malformed\n");
            return 2;
        }
    }

    /* the scheduling policy first: threads inherit it, and LCM starts its receive thread
     * when it subscribes, so it runs at the loop's priority too */
    if (want_fifo) {
        sched = sbms_rt_sched_fifo("sbms-controller", (int)fifo_prio);
    }
    /* the memory locked (LCM's buffers and thread stack included: MCL_FUTURE) and the
     * stack pre-faulted, before anything else is set up */
    if (realtime) {
        mlock_state = sbms_rt_lock_memory("sbms-controller") == 0 ? "locked" : "failed";
    }
    /* LCM's receive thread, created when the node subscribes, inherits this mask: the
     * other CPUs; the loop's thread moves to its CPU once subscribed */
    if (cpu >= 0.0 && sbms_rt_set_affinity("sbms-controller", (int)cpu, 0) < 0) {
        return 1;
    }
    /* the log ring's drain thread: SCHED_OTHER, on the CPUs just set (not the loop's);
     * from here every line goes through it (g_log) */
    if (sbms_logq_init(&g_logq, 2, (int)log_lines) != 0 || sbms_logq_start(&g_logq) != 0) {
        fprintf(stderr, "sbms-controller: cannot start the log thread\n");
        return 1;
    }
    g_log = sbms_logq_file(&g_logq);

    if (strcmp(fp_traps, "on") == 0 && sbms_fp_traps_enable("sbms-controller") != 0) {
        fprintf(g_log, "sbms-controller: --fp-traps on: this CPU cannot trap floating-point exceptions\n");
        log_end();
        return 2;
    }
    if (sbms_lcm_url_check(url, allow_network, err, sizeof err) != 0
        || (tel_url != NULL && sbms_lcm_url_check(tel_url, allow_network, err, sizeof err) != 0)) {
        fprintf(g_log, "sbms-controller: %s\n", err);
        log_end();
        return 2;
    }

    /* goal authentication: a key, or a clear word that there is none */
    if (key_path != NULL) {
        uint8_t key[SBMS_GOAL_AUTH_KEY_BYTES];
        if (sbms_goal_auth_load_key(key_path, key, err, (int)sizeof err) != 0) {
            fprintf(g_log, "sbms-controller: --key: %s\n", err);
            log_end();
            return 2;
        }
        if (sbms_goal_auth_init(&auth, key) != 0) {
            fprintf(g_log, "sbms-controller: libsodium cannot start\n");
            log_end();
            return 1;
        }
        /* goals signed before this start (captured on the bus) are replays: goal_auth.h */
        if (sbms_goal_auth_set_floor(&auth, sbms_ctlio_wall_us()) != 0) {
            fprintf(stderr, "sbms-controller: the wall clock is outside the goal counters' range\n");
            return 1;
        }
        memset(key, 0, sizeof key);
    } else {
        fprintf(g_log, "sbms-controller: goals are NOT authenticated (no --key): any process on the bus"
                        " can command motion\n");
    }

    /* transport */
    lcm = lcm_create(url);
    if (lcm == NULL) {
        fprintf(g_log, "sbms-controller: cannot create LCM for '%s'\n", url != NULL ? url : "(default)");
        log_end();
        return 1;
    }
    if (sbms_ctlio_init(&io, &ctl, lcm, prefix) != 0) {
        fprintf(g_log, "sbms-controller: the channel prefix is too long\n");
        return fail_after_lcm(&io, lcm, NULL, 2);
    }
    io.auth = key_path != NULL ? &auth : NULL;
    io.logq = &g_logq;
    if (sbms_ctlio_subscribe(&io, realtime ? SBMS_CTLIO_STORE : SBMS_CTLIO_ANSWER) != 0) {
        fprintf(g_log, "sbms-controller: cannot subscribe (prefix too long?)\n");
        return fail_after_lcm(&io, lcm, NULL, 1);
    }
    if (tel_url != NULL) {
        lcm_tel = lcm_create(tel_url);   /* publish only: it never opens a receive socket */
        if (lcm_tel == NULL) {
            fprintf(g_log, "sbms-controller: cannot create LCM for '%s'\n", tel_url);
            return fail_after_lcm(&io, lcm, NULL, 1);
        }
        sbms_ctlio_set_telemetry_lcm(&io, lcm_tel);
    }
    sbms_ctlio_set_health_period(&io, (int64_t)llround(health_period * 1e6));
    fd = lcm_get_fileno(lcm);
    if (fd < 0) {
        /* poll() skips a negative descriptor: the node would run on without hearing anything */
        fprintf(g_log, "sbms-controller: lcm_get_fileno failed: LCM gave no file descriptor\n");
        return fail_after_lcm(&io, lcm, lcm_tel, 1);
    }
    if (cpu >= 0.0 && sbms_rt_set_affinity("sbms-controller", (int)cpu, 1) != 0) {
        /* the telemetry handle too (it leaked here once) */
        return fail_after_lcm(&io, lcm, lcm_tel, 1);
    }

    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);

    /* subscribed: tell a supervising script that states can come now */
    fprintf(g_log, "sbms-controller: ready (%s, %s%s)\n", mode, prefix, "SBMS_STATE");
    fflush(g_log);

    t_start_us = mono_us();
    if (!realtime) {
        /* ---- lockstep: every state is answered inside its handler ---------------------- */
        while (!g_stop) {
            struct pollfd pfd;
            int timeout_ms = 100, r;
            if (exit_on_done && io.plant_done) {
                reason = "plant-done";
                break;
            }
            if (exit_after > 0.0) {
                const double left_ms = (t_start_us + exit_after * 1e6 - mono_us()) * 1e-3;
                if (left_ms <= 0.0) {
                    reason = "exit-after";
                    break;
                }
                if (left_ms < timeout_ms) {
                    timeout_ms = (int)ceil(left_ms);
                }
            }
            pfd.fd = fd;
            pfd.events = POLLIN;
            pfd.revents = 0;
            r = poll(&pfd, 1, timeout_ms);
            if (r < 0 && errno != EINTR) {
                fprintf(g_log, "sbms-controller: poll: %s\n", strerror(errno));
                status = 1;
                reason = "error";
                break;
            }
            if (r > 0 && (pfd.revents & POLLIN) && lcm_handle(lcm) != 0) {
                fprintf(g_log, "sbms-controller: lcm_handle failed\n");
                status = 1;
                reason = "error";
                break;
            }
            sbms_ctlio_report(&io, g_log, "sbms-controller");
        }
    } else {
        /* ---- realtime: fixed rate on absolute deadlines -------------------------------- */
        const long long period_ns = (long long)cfg.period_us * 1000LL;
        const double period_us = (double)cfg.period_us;
        const long spin_ns = (long)llround(spin_us * 1e3);
        struct timespec next, woke;
#ifdef PR_SET_TIMERSLACK
        /* SCHED_OTHER sleeps may be stretched by the timer slack (50 us by default) */
        (void)prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
#endif
        clock_gettime(CLOCK_MONOTONIC, &next);
        timespec_add_ns(&next, period_ns);
        while (!g_stop) {
            double wake_us, late_us, end_us;
            unsigned extra_faults = 0u;
            int r;
            if (exit_on_done && io.plant_done) {
                reason = "plant-done";
                break;
            }
            if (exit_after > 0.0 && mono_us() - t_start_us >= exit_after * 1e6) {
                reason = "exit-after";
                break;
            }
            r = sbms_rt_wait_until(&next, spin_ns, &woke);
            if (r == EINTR) {
                continue;                        /* a signal: the loop head decides */
            }
            wake_us = timespec_us(&woke);
            late_us = wake_us - timespec_us(&next);

            /* acquire: everything that arrived since the last cycle */
            if (drain(lcm, fd, 64) < 0) {
                fprintf(g_log, "sbms-controller: lcm_handle failed\n");
                status = 1;
                reason = "error";
                break;
            }
            if (late_us > 0.5 * period_us) {
                io.overruns++;
                extra_faults |= SBMS_FAULT_OVERRUN;
            }
            /* one clock: the wake-up time and the receive stamps are both CLOCK_MONOTONIC */
            (void)sbms_ctlio_cycle(&io, (int64_t)llround(wake_us), extra_faults, late_us);
            sbms_ctlio_report(&io, g_log, "sbms-controller");

            /* next deadline; deadlines already passed are skipped, not run in a burst */
            timespec_add_ns(&next, period_ns);
            end_us = mono_us();
            while (timespec_us(&next) < end_us) {
                timespec_add_ns(&next, period_ns);
                io.cycles_skipped++;
            }
        }
    }

    /* an error exit: zero torque as the last command (after the error line, which says why) */
    if (status != 0 && publish_safe_stop(&io) != 0) {
        fprintf(g_log, "sbms-controller: the zero-torque command at exit could not be published\n");
    }
    /* the last health message (final), on the loop's clock, and what is still suppressed */
    (void)sbms_ctlio_health(&io, realtime ? sbms_ctlio_mono_us() : io.out.utime, 1);
    sbms_ctlio_report_flush(&io, g_log, "sbms-controller");
    /* the drops so far on a line of their own (queued too: a reader that still does not
     * drain loses it, and the summary has the final count), then the bounded drain */
    if (sbms_logq_dropped(&g_logq) > 0) {
        fprintf(g_log, "sbms-controller: %lld log lines dropped (stderr not drained)\n",
                (long long)sbms_logq_dropped(&g_logq));
    }
    log_end();
    snprintf(extra, sizeof extra,
             "\"node\":\"sbms-controller\",\"mode\":\"%s\",\"exit\":\"%s\",\"rate_hz\":%.17g,"
             "\"sched\":\"%s\",\"mlock\":\"%s\",\"stack_prefault_kib\":%d,\"cpu\":%d,\"spin_us\":%.6g,"
             "\"wall_s\":%.6f,\"n\":%d,\"real\":\"%s\",\"ee_sigma0\":%.17g,\"ee_lambda_max\":%.17g,"
             "\"ee_sigma_min\":%.17g",
             mode, reason, rate_hz, sched, mlock_state, realtime ? SBMS_RT_STACK_PREFAULT_BYTES / 1024 : 0,
             (int)cpu, spin_us, (mono_us() - t_start_us) * 1e-6, model.n,
             sizeof(sbms_real) == sizeof(float) ? "float" : "double", (double)ctl.config.ee_sigma0,
             (double)ctl.config.ee_lambda_max, (double)ctl.config.ee_sigma_min);
    (void)sbms_ctlio_summary_json(&io, extra, summary, sizeof summary);
    printf("%s\n", summary);
    fflush(stdout);
    sbms_ctlio_close(&io);
    if (lcm_tel != NULL) {
        lcm_destroy(lcm_tel);
    }
    lcm_destroy(lcm);
    return status;
}
