/**
 * @file plant_node_main.c
 * @brief sbms-plant: the simulated free-floating manipulator as an LCM node.
 *
 *   sbms-plant --model FILE [--lcm-url URL] [--prefix P] [--mode lockstep|realtime]
 *              [--dt S] [--substeps K] [--duration S] [--q0 a,b,..] [--qd0 a,b,..]
 *              [--base-twist0 vx,vy,vz,wx,wy,wz] [--cmd-timeout S] [--stale S]
 *              [--tau-max NM] [--integrator rk4|semi-euler|euler] [--health-period S]
 *              [--faults FILE [--seed N]] [--fp-traps on|off]
 *
 * --faults FILE takes the sensor, actuator and plant faults of a scenario file (its
 * "faults" array and "seed", sim/fault.h; tests/scenarios/ has examples): sensor faults
 * change each state message before it is encoded, actuator faults the torque each plant
 * step applies, a payload is attached at its time; transport faults and floods are the
 * business of whatever carries the messages and are ignored here (one line on stderr).
 * Times are the plant's simulated time. --fp-traps on aborts at the first invalid
 * operation, division by zero or overflow, with its address (firmware/platform/sbms_fp_traps.h).
 * Options come from one table (sbms_cli_parse over getopt_long): every number is
 * range-checked before use (--help and sim/README.md list the ranges); a bad option or
 * value is one line on stderr naming the option and the reason, status 2.
 * Without --base-twist0 the base starts with the twist of zero total momentum for q0, qd0.
 * Publishes sbms.health_t on <prefix>SBMS_HEALTH every --health-period of simulated time
 * and once more at the end (final = 1); repeated errors go to stderr at most once a second
 * per kind, with the number suppressed (sim/README.md).
 * Prints one JSON summary line on stdout at the end. Exit status: 0 at the duration or
 * after SIGINT/SIGTERM; 2 for bad arguments or a bad model; 3 if a lockstep command did
 * not come within --cmd-timeout; 1 for any other failure (LCM: lcm_create, the
 * subscription, lcm_handle_timeout, a state publish), with one line saying what ended the
 * run (a failed publish of the final state or health after it is only counted).
 */
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "sbms_cli.h"
#include "sbms_file.h"
#include "sbms_json_text.h"
#include "sbms_model_json.h"
#include "sbms_rt.h"
#include "sbms_lcm_url.h"
#include "sbms_logq.h"

#include "fault.h"
#include "sbms_fp_traps.h"
#include "plant_node.h"

static volatile sig_atomic_t g_stop = 0;

/* the node's lines once LCM is about to start go through the log ring (sbms_logq.h), so
 * that the loop never blocks on a stderr that is not drained */
static sbms_logq_t g_logq;

/** Largest |value| of --q0 (rad), --qd0 (rad/s) and --base-twist0 (m/s, rad/s). */
#define STATE0_MAX_ABS 1e3

static void on_signal(int sig)
{
    (void)sig;
    g_stop = 1;
}

#define SYNOPSIS "--model FILE [options]"

static sbms_fault_set_t g_faults;

static void hook_sensor(void *user, sbms_state_t *msg)
{
    sbms_fault_apply_sensor((sbms_fault_set_t *)user, msg);
}

static void hook_torque(void *user, sbms_plant_t *plant, double dt_s, const double tau_in[], double tau_out[])
{
    sbms_fault_apply_actuator((sbms_fault_set_t *)user, plant, dt_s, tau_in, tau_out);
}

/* Reads the faults of a scenario file for n joints; 0, or -1 after one line on stderr. */
static int load_faults(const char *path, int n, double seed_opt)
{
    size_t len = 0;
    char *text = sbms_file_read(path, &len);
    cJSON *root, *it;
    char err[256];
    uint64_t seed = 1;
    int i, rc = 0;
    if (text == NULL) {
        fprintf(stderr, "sbms-plant: --faults %s: %s\n", path, sbms_file_strerror(errno));
        return -1;
    }
    {
        /* cJSON ends a string at \u0000: a key "faults\u0000x" would be read as "faults" */
        size_t pos;
        if (sbms_json_nul_escape(text, &pos)) {
            fprintf(stderr, "sbms-plant: --faults %s: a \\u0000 escape (a NUL character) in a string\n", path);
            free(text);
            return -1;
        }
    }
    root = cJSON_ParseWithLength(text, len);
    free(text);
    if (!cJSON_IsObject(root)) {
        fprintf(stderr, "sbms-plant: --faults %s: not a JSON object\n", path);
        cJSON_Delete(root);
        return -1;
    }
    if (sbms_fault_scenario_check_keys(root, err, sizeof err) != 0) {
        fprintf(stderr, "sbms-plant: --faults %s: %s\n", path, err);
        cJSON_Delete(root);
        return -1;
    }
    it = cJSON_GetObjectItemCaseSensitive(root, "seed");
    if (it != NULL) {
        if (!cJSON_IsNumber(it) || !(it->valuedouble >= 0.0 && it->valuedouble <= 9007199254740992.0)) {
            fprintf(stderr, "sbms-plant: --faults %s: seed: must be an integer in [0, 2^53]\n", path);
            cJSON_Delete(root);
            return -1;
        }
        seed = (uint64_t)it->valuedouble;
    }
    if (seed_opt >= 0.0) {
        seed = (uint64_t)seed_opt;
    }
    sbms_fault_set_init(&g_faults, n, seed);
    if (sbms_fault_set_parse(&g_faults, cJSON_GetObjectItemCaseSensitive(root, "faults"),
                             cJSON_GetObjectItemCaseSensitive(root, "transport"), err, sizeof err) != 0) {
        fprintf(stderr, "sbms-plant: --faults %s: %s\n", path, err);
        rc = -1;
    } else {
        int ignored = g_faults.have_net[0] || g_faults.have_net[1];
        for (i = 0; i < g_faults.count; ++i) {
            ignored |= g_faults.f[i].kind == SBMS_FAULT_FLOOD;
        }
        if (ignored) {
            fprintf(stderr, "sbms-plant: --faults %s: transport faults and floods are ignored by the plant\n", path);
        }
    }
    cJSON_Delete(root);
    return rc;
}

int main(int argc, char **argv)
{
    static sbms_plant_node_t node;  /* large; keep it off the stack */
    sbms_plant_node_config_t cfg;
    sbms_model_t model;
    sbms_plant_state_t x0;
    struct sigaction sa;
    char err[256], summary[2048];
    const char *model_path = NULL, *url = NULL;
    const char *prefix = "", *mode = "lockstep", *integrator = "rk4", *faults_path = NULL, *fp_traps = "off";
    double seed_opt = -1.0;
    double q0[SBMS_MAX_DOF], qd0[SBMS_MAX_DOF], tw0[6], substeps = 1.0, fifo_prio = 80.0;
    int want_fifo = 0, allow_network = 0;
    int nq0 = 0, nqd0 = 0, ntw0 = 0;
    lcm_t *lcm;
    FILE *log;
    sbms_plant_node_run_t rr;
    const char *reason;
    int i, status;

    sbms_plant_node_config_default(&cfg);
    {
        const sbms_opt_t opts[] = {
            {"model", SBMS_OPT_STRING, &model_path, 0, 0, 0, 0, 0, NULL, NULL, NULL, NULL, "plant model file (JSON); required"},
            {"lcm-url", SBMS_OPT_STRING, &url, 0, 0, 0, 0, 0, NULL, NULL, NULL, "LCM's", "LCM URL"},
            {"prefix", SBMS_OPT_STRING, &prefix, 0, 0, 0, 0, 0, NULL, NULL, NULL, "none", "channel prefix (< 64 characters)"},
            {"mode", SBMS_OPT_CHOICE, &mode, 0, 0, 0, 0, 0, NULL, "lockstep|realtime", NULL, "lockstep", "one exchange per command, or paced by the wall clock"},
            {"dt", SBMS_OPT_NUMBER, &cfg.dt_s, SBMS_PLANT_NODE_DT_MIN_S, SBMS_PLANT_NODE_DT_MAX_S, 0, 0, 0, NULL, NULL, "s", "1e-3", "plant step"},
            {"substeps", SBMS_OPT_NUMBER, &substeps, 1.0, (double)SBMS_PLANT_NODE_SUBSTEPS_MAX, 0, 1, 0, NULL, NULL, "steps", "1", "plant steps per state/command exchange"},
            {"duration", SBMS_OPT_NUMBER, &cfg.duration_s, 0.0, SBMS_PLANT_NODE_DURATION_MAX_S, 0, 0, 0, NULL, NULL, "s", "10", "simulated time; 0 runs until a signal"},
            {"q0", SBMS_OPT_LIST, q0, -STATE0_MAX_ABS, STATE0_MAX_ABS, 0, 0, SBMS_MAX_DOF, &nq0, NULL, "rad", "0", "initial joint angles, n numbers"},
            {"qd0", SBMS_OPT_LIST, qd0, -STATE0_MAX_ABS, STATE0_MAX_ABS, 0, 0, SBMS_MAX_DOF, &nqd0, NULL, "rad/s", "0", "initial joint rates, n numbers"},
            {"base-twist0", SBMS_OPT_LIST, tw0, -STATE0_MAX_ABS, STATE0_MAX_ABS, 0, 0, 6, &ntw0, NULL, "m/s, rad/s", "zero total momentum", "initial base twist [v; w], base frame, 6 numbers"},
            {"cmd-timeout", SBMS_OPT_NUMBER, &cfg.cmd_timeout_s, 0.0, SBMS_PLANT_NODE_TIMEOUT_MAX_S, 1, 0, 0, NULL, NULL, "s", "2", "lockstep: wall time to wait for a command"},
            {"stale", SBMS_OPT_NUMBER, &cfg.stale_s, 0.0, SBMS_PLANT_NODE_TIMEOUT_MAX_S, 1, 0, 0, NULL, NULL, "s", "0.1", "realtime: command age giving zero torque"},
            {"tau-max", SBMS_OPT_NUMBER, &cfg.tau_max_Nm, 0.0, SBMS_PLANT_NODE_TAU_MAX_NM, 1, 0, 0, NULL, NULL, "N m", "1000", "torque limit of joints without one in the model (every applied torque is saturated at its joint's limit)"},
            {"allow-network", SBMS_OPT_FLAG, &allow_network, 0, 0, 0, 0, 0, NULL, NULL, NULL, NULL, "accept an LCM URL that reaches beyond this host (udpm ttl > 0, tcpq)"},
            {"sched-fifo", SBMS_OPT_FLAG, &want_fifo, 0, 0, 0, 0, 0, NULL, NULL, NULL, NULL, "SCHED_FIFO and mlockall where permitted (real time)"},
            {"fifo-prio", SBMS_OPT_NUMBER, &fifo_prio, 1.0, 99.0, 0, 1, 0, NULL, NULL, NULL, "80", "SCHED_FIFO priority"},
            {"health-period", SBMS_OPT_NUMBER, &cfg.health_period_s, 1e-3, 1.0, 0, 0, 0, NULL, NULL, "s", "1", "period of the health message (simulated time)"},
            {"integrator", SBMS_OPT_CHOICE, &integrator, 0, 0, 0, 0, 0, NULL, "rk4|semi-euler|euler", NULL, "rk4", "integration scheme"},
            {"faults", SBMS_OPT_STRING, &faults_path, 0, 0, 0, 0, 0, NULL, NULL, NULL, "none", "sensor, actuator and plant faults of a scenario file (JSON, sim/fault.h)"},
            {"seed", SBMS_OPT_NUMBER, &seed_opt, -1.0, 9007199254740992.0, 1, 1, 0, NULL, NULL, NULL, "the file's", "seed of the faults (-1: the file's)"},
            {"fp-traps", SBMS_OPT_CHOICE, &fp_traps, 0, 0, 0, 0, 0, NULL, "on|off", NULL, "off", "trap invalid operations, divisions by zero and overflows (abort with the address)"},
        };
        const int r = sbms_cli_parse("sbms-plant", SYNOPSIS, opts, (int)(sizeof opts / sizeof opts[0]), argc, argv);
        if (r != 0) {
            return r == 1 ? 0 : 2;
        }
    }
    if (strlen(prefix) >= sizeof cfg.prefix) {
        fprintf(stderr, "sbms-plant: --prefix: '%s' is longer than %d characters\n", prefix,
                (int)sizeof cfg.prefix - 1);
        return 2;
    }
    strcpy(cfg.prefix, prefix);
    cfg.mode = strcmp(mode, "realtime") == 0 ? SBMS_PLANT_NODE_REALTIME : SBMS_PLANT_NODE_LOCKSTEP;
    cfg.integrator = strcmp(integrator, "euler") == 0        ? SBMS_PLANT_EULER
                     : strcmp(integrator, "semi-euler") == 0 ? SBMS_PLANT_SEMI_EULER
                                                             : SBMS_PLANT_RK4;
    cfg.substeps = (int)substeps;
    if (ntw0 != 0 && ntw0 != 6) {
        fprintf(stderr, "sbms-plant: --base-twist0: needs 6 numbers, got %d\n", ntw0);
        return 2;
    }
    if (model_path == NULL) {
        fprintf(stderr, "sbms-plant: --model FILE is required (see --help)\n");
        return 2;
    }
    if (sbms_model_json_load(model_path, &model, err, sizeof err) != 0) {
        fprintf(stderr, "sbms-plant: %s: %s\n", model_path, err);
        return 2;
    }
    if ((nq0 != 0 && nq0 != model.n) || (nqd0 != 0 && nqd0 != model.n)) {
        fprintf(stderr, "sbms-plant: --q0 and --qd0 need %d numbers (the model's n)\n", model.n);
        return 2;
    }
    if (faults_path != NULL && load_faults(faults_path, model.n, seed_opt) != 0) {
        return 2;
    }
    if (strcmp(fp_traps, "on") == 0 && sbms_fp_traps_enable("sbms-plant") != 0) {
        fprintf(stderr, "sbms-plant: --fp-traps on: cannot enable the floating-point traps\n");
        return 1;
    }

    /* initial state: q0, qd0, the base at the origin, attitude identity */
    sbms_plant_state_rest(&x0);
    for (i = 0; i < model.n; ++i) {
        x0.q[i] = nq0 != 0 ? q0[i] : 0.0;
        x0.qd[i] = nqd0 != 0 ? qd0[i] : 0.0;
    }
    if (ntw0 == 0) {
        sbms_plant_t probe;  /* only for its parameters */
        if (sbms_plant_init(&probe, &model, NULL) != SBMS_OK
            || sbms_plant_zero_momentum_twist(&probe.params, x0.q, x0.qd, tw0) != SBMS_OK) {
            fprintf(stderr, "sbms-plant: %s: the plant cannot use this model\n", model_path);
            return 2;
        }
    }
    for (i = 0; i < 3; ++i) {
        x0.v_b[i] = tw0[i];
        x0.w_b[i] = tw0[3 + i];
    }

    if (sbms_lcm_url_check(url, allow_network, err, sizeof err) != 0) {
        fprintf(stderr, "sbms-plant: %s\n", err);
        return 2;
    }
    /* before LCM starts its receive thread, so that it inherits the policy */
    if (want_fifo) {
        (void)sbms_rt_sched_fifo("sbms-plant", (int)fifo_prio);
    }
    /* the log ring's drain thread (SCHED_OTHER whatever the loop runs at) */
    if (sbms_logq_init(&g_logq, 2, 0) != 0 || sbms_logq_start(&g_logq) != 0) {
        fprintf(stderr, "sbms-plant: cannot start the log thread\n");
        return 1;
    }
    log = sbms_logq_file(&g_logq);
    lcm = lcm_create(url);
    if (lcm == NULL) {
        fprintf(log, "sbms-plant: cannot create LCM for '%s'\n", url != NULL ? url : "(default)");
        (void)sbms_logq_stop(&g_logq, SBMS_LOGQ_EXIT_MS);
        return 1;
    }
    i = sbms_plant_node_init(&node, &model, &cfg, &x0, lcm);
    if (i != 0) {
        /* -1: a configuration the option table let through (cannot happen); -2: LCM */
        fprintf(log, "sbms-plant: %s\n", node.error);
        lcm_destroy(lcm);
        (void)sbms_logq_stop(&g_logq, SBMS_LOGQ_EXIT_MS);
        return i == -2 ? 1 : 2;
    }

    if (faults_path != NULL) {
        node.state_hook = hook_sensor;
        node.torque_hook = hook_torque;
        node.hook_user = &g_faults;
    }

    /* SIGINT/SIGTERM end the run cleanly; no SA_RESTART, so waits return early */
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = 0;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    node.stop = &g_stop;
    node.report = log;
    node.logq = &g_logq;

    rr = sbms_plant_node_run(&node);
    switch (rr) {
    case SBMS_PLANT_NODE_RUN_DONE:
        reason = "duration";
        status = 0;
        break;
    case SBMS_PLANT_NODE_RUN_STOPPED:
        reason = "signal";
        status = 0;
        break;
    case SBMS_PLANT_NODE_RUN_TIMEOUT:
        reason = "timeout";
        status = 3;
        break;
    default:
        reason = "error";
        status = 1;
        break;
    }
    if (status != 0) {
        fprintf(log, "sbms-plant: %s\n", node.error);
    }
    /* the drops so far on a line (queued too), then the bounded drain; the summary has
       the final count */
    if (sbms_logq_dropped(&g_logq) > 0) {
        fprintf(log, "sbms-plant: %lld log lines dropped (stderr not drained)\n",
                (long long)sbms_logq_dropped(&g_logq));
    }
    (void)sbms_logq_stop(&g_logq, SBMS_LOGQ_EXIT_MS);
    sbms_plant_node_summary_json(&node, reason, summary, sizeof summary);
    printf("%s\n", summary);
    fflush(stdout);

    sbms_plant_node_close(&node);
    lcm_destroy(lcm);
    return status;
}
