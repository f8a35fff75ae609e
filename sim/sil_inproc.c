/**
 * @file sil_inproc.c
 * @brief sbms-sil: plant and controller in one process, in lockstep, for batch runs.
 *
 *   sbms-sil --model FILE [--plant-model FILE] [--duration S] [--rate HZ] [--substeps K]
 *            [--wn W | --kp A[,..] [--kv B[,..]]] [--tau-default NM]
 *            [--goal a,b,.. [--traj-duration S]] [--q0 a,b,..] [--qd0 a,b,..]
 *            [--base-twist0 vx,vy,vz,wx,wy,wz] [--zero-momentum]
 *            [--integrator rk4|semi-euler|euler] [--transport direct|memq]
 *            [--log FILE.lcmlog] [--prefix P]
 *            [--ee-goal dx,dy,dz | --ee-goal-at q1,..] [--ee-hold-attitude] [--ee-rns]
 *            [--goal-base-rot-max DEG]
 *   sbms-sil --scenario FILE [--seed N] [--log FILE.lcmlog] [--prefix P] [--fp-traps auto|on|off]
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
 * --scenario FILE runs a fault scenario (JSON files in tests/scenarios/, sim/fault.h) as a
 * discrete-event co-simulation on simulated time (int64 us), bit-reproducible for a seed:
 * the plant node steps every dt with its real-time rules (the newest command held, zero
 * torque when it is older than stale_s, sbms_plant_node_hold on the simulated clock), the
 * controller runs every control period with its real-time rules (config.lockstep = 0,
 * now = the simulated time), each state is handed to it with its delivery time as its
 * receive time, and both directions go through a simulated channel (sim/fault_net.h) with
 * the scenario's transport faults; sensor faults change the state message before it is
 * encoded, actuator and plant faults the torque the plant applies. The run parameters
 * (model, rates, goals and when they are sent) come from the scenario's "run" and "goals";
 * the log then also holds the plant's true state on <prefix>SBMS_STATE_TRUE and is stamped
 * with simulated time. Floating-point traps (invalid, divide by zero, overflow) are on by
 * default in every mode where the CPU supports them (--fp-traps auto): the first NaN
 * aborts with its address and a backtrace.
 *
 * With --log every message (state, command, telemetry, in order) goes into an LCM event
 * log, channel names as on the wire (with the prefix), so the tools read it like the log
 * of a multi-process run; the health messages (<prefix>SBMS_HEALTH) of both nodes too, on
 * simulated time (every second, and the last of each at the end). Prints one JSON line: wall and CPU time, simulated time, the
 * real-time factors (simulated / wall time, and simulated / CPU time, which does not
 * depend on what else the machine runs), then the plant's and the controller's summaries.
 * The line ends with "outcome" (direct and scenario runs; null over memq), figures of
 * the run that need no log: the tracking error of the plant's true joint angles against
 * the controller's reference over the TRACKING cycles (max and RMS of max_j), the final
 * error against the last goal (or the last reference without one), the base attitude
 * change from its initial attitude (max and final), the modes and fault bits seen over
 * the cycles (bit 1 << mode; SBMS_FAULT_* ORed), so a batch campaign gets its outcomes
 * without writing any log.
 * Exit status 0 on success, 2 for bad arguments or models, 1 for a failure.
 *
 * --ee-goal sends an end-effector goal at the start instead of a joint goal: the EE point
 * moves by (dx, dy, dz) (m, inertial frame) from where q0 puts it, in --traj-duration,
 * along a straight line (sbms_controller_set_ee_goal); --ee-hold-attitude keeps its
 * attitude (a pose task), else the task is the position only; --ee-rns uses the reaction
 * null space. --ee-goal-at q1,.. aims at the EE pose (point and attitude) that the joint
 * angles q1 give with the base at the origin. The summary's "ee_start" gives the start
 * pose of the EE, "ee_goal" the goal point.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <stdint.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <lcm/eventlog.h>
#include <lcm/lcm.h>

#include <cjson/cJSON.h>

#include "sbms_cli.h"
#include "sbms_file.h"
#include "sbms_json_text.h"
#include "sbms_model_json.h"

#include "controller.h"
#include "controller_io.h"
#include "fault.h"
#include "sbms_fp_traps.h"
#include "fault_net.h"
#include "plant_node.h"

/* the controller's arithmetic, in the summary (sbms-sil-float: -DSBMS_REAL_FLOAT, mk/float_app.mk) */
#ifdef SBMS_REAL_FLOAT
#define SIL_REAL_NAME "float"
#else
#define SIL_REAL_NAME "double"
#endif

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
    int64_t stamp_us;           /* event timestamp: < 0 the wall clock, else this (simulated time) */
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
    ev.timestamp = lg->stamp_us >= 0 ? lg->stamp_us : epoch_us();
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

/* ---- outcome of a run (no log needed) ------------------------------------------------- */

typedef struct {
    long long cycles;           /* cycles seen */
    long long tracking;         /* of which in TRACKING */
    double quat0[4];            /* the base attitude at the first cycle */
    double err_max, err_sq;     /* max and sum of squares of max_j |q_des - q| in TRACKING */
    double att_max;             /* max rotation angle of the base from quat0 */
    double q_des_last[SBMS_MAX_DOF];
    unsigned modes, faults;     /* bit 1 << mode; SBMS_FAULT_* ORed */
} sil_outcome_t;

static sil_outcome_t g_outcome;

/* rotation angle (rad) from the unit quaternion a to b, both (w, x, y, z) */
static double quat_angle(const double a[4], const double b[4])
{
    const double w = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
    const double x = a[0] * b[1] - a[1] * b[0] - a[2] * b[3] + a[3] * b[2];
    const double y = a[0] * b[2] + a[1] * b[3] - a[2] * b[0] - a[3] * b[1];
    const double z = a[0] * b[3] - a[1] * b[2] + a[2] * b[1] - a[3] * b[0];
    return 2.0 * atan2(sqrt(x * x + y * y + z * z), fabs(w));
}

/* one controller cycle: its output against the plant's true state at the cycle's time */
static void outcome_cycle(const sbms_plant_t *plant, const sbms_controller_output_t *out)
{
    sbms_plant_state_t x;
    int j;
    sbms_plant_get_state(plant, &x);
    if (g_outcome.cycles++ == 0) {
        memcpy(g_outcome.quat0, x.quat_I_b, sizeof g_outcome.quat0);
    }
    g_outcome.modes |= 1u << ((unsigned)out->mode & 31u);
    g_outcome.faults |= out->faults;
    {
        const double a = quat_angle(g_outcome.quat0, x.quat_I_b);
        g_outcome.att_max = a > g_outcome.att_max ? a : g_outcome.att_max;
    }
    for (j = 0; j < out->n && j < SBMS_MAX_DOF; ++j) {
        g_outcome.q_des_last[j] = (double)out->q_des_rad[j];
    }
    if (out->mode == SBMS_CONTROLLER_TRACKING) {
        double e = 0.0;
        for (j = 0; j < out->n && j < SBMS_MAX_DOF; ++j) {
            const double d = fabs((double)out->q_des_rad[j] - x.q[j]);
            e = d > e ? d : e;
        }
        g_outcome.tracking++;
        g_outcome.err_sq += e * e;
        g_outcome.err_max = e > g_outcome.err_max ? e : g_outcome.err_max;
    }
}

/* the outcome object (no newline); goal: the last goal's joint angles (NULL: none) */
static void outcome_json(const sbms_plant_t *plant, int n, const double *goal, char *buf, size_t size)
{
    sbms_plant_state_t x;
    double ef = 0.0, qdf = 0.0;
    int j;
    if (g_outcome.cycles == 0) {
        snprintf(buf, size, "null");
        return;
    }
    sbms_plant_get_state(plant, &x);
    for (j = 0; j < n && j < SBMS_MAX_DOF; ++j) {
        const double d = fabs((goal != NULL ? goal[j] : g_outcome.q_des_last[j]) - x.q[j]);
        ef = d > ef ? d : ef;
        qdf = fabs(x.qd[j]) > qdf ? fabs(x.qd[j]) : qdf;
    }
    snprintf(buf, size,
             "{\"err_max_rad\":%.17g,\"err_rms_rad\":%.17g,\"err_final_rad\":%.17g,\"qd_final_max_rad_s\":%.17g,"
             "\"base_att_max_rad\":%.17g,\"base_att_final_rad\":%.17g,\"modes_seen\":%u,\"faults_seen\":%u,"
             "\"cycles\":%lld,\"tracking_cycles\":%lld}",
             g_outcome.err_max, g_outcome.tracking > 0 ? sqrt(g_outcome.err_sq / (double)g_outcome.tracking) : 0.0,
             ef, qdf, g_outcome.att_max, quat_angle(g_outcome.quat0, x.quat_I_b), g_outcome.modes,
             g_outcome.faults, g_outcome.cycles, g_outcome.tracking);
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
        outcome_cycle(&node->plant, &io->out);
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


/* ---- fault scenarios: discrete-event co-simulation ----------------------------------- */

#define SCN_GOALS_MAX 16
#define SCN_RING 64

typedef struct {
    double t_s;                         /* when the goal is sent (s) */
    sbms_controller_goal_t goal;
} scn_goal_t;

typedef struct {
    char name[128];
    uint64_t seed;
    char model[512], plant_model[512];
    double duration_s, rate_hz, wn, tau_default, plant_stale_s;
    int substeps, zero_momentum, nq0, ngoals;
    double q0[SBMS_MAX_DOF];
    /* initial rates, base twist and gains (counts 0: not given) */
    int nqd0, ntw0, nkp, nkv;
    double qd0[SBMS_MAX_DOF], tw0[6], kp[SBMS_MAX_DOF], kv[SBMS_MAX_DOF];
    scn_goal_t goals[SCN_GOALS_MAX];
    /* controller overrides (< 0: the default) */
    double stale_limit_s, no_state_limit_s;
    int recover_count;
} scenario_t;

static sbms_fault_set_t g_faults;
static sbms_fault_net_t g_net[2];      /* [0] state: plant -> controller, [1] command */

static int scn_fail(const char *path, const char *field, const char *why)
{
    fprintf(stderr, "sbms-sil: %s: %s: %s\n", path, field, why);
    return -1;
}

static int scn_num(const cJSON *o, const char *key, double dflt, double lo, double hi, double *out,
                   const char *path, const char *where)
{
    const cJSON *it = cJSON_GetObjectItemCaseSensitive(o, key);
    char f[96];
    if (it == NULL) {
        *out = dflt;
        return 0;
    }
    snprintf(f, sizeof f, "%s.%s", where, key);
    if (!cJSON_IsNumber(it) || !isfinite(it->valuedouble) || it->valuedouble < lo || it->valuedouble > hi) {
        char why[96];
        snprintf(why, sizeof why, "must be a number in [%g, %g]", lo, hi);
        return scn_fail(path, f, why);
    }
    *out = it->valuedouble;
    return 0;
}

static int scn_list(const cJSON *it, double *out, int max, int *count, const char *path, const char *field)
{
    const cJSON *e;
    int k = 0;
    if (!cJSON_IsArray(it) || cJSON_GetArraySize(it) > max) {
        return scn_fail(path, field, "must be an array of joint values");
    }
    cJSON_ArrayForEach(e, it)
    {
        if (!cJSON_IsNumber(e) || !isfinite(e->valuedouble) || fabs(e->valuedouble) > 1e3) {
            return scn_fail(path, field, "entries must be finite numbers within +-1e3");
        }
        out[k++] = e->valuedouble;
    }
    *count = k;
    return 0;
}

/* a list of 1..max gains, each in [0, hi] */
static int scn_gains(const cJSON *it, double *out, int max, double hi, int *count, const char *path, const char *field)
{
    const cJSON *e;
    int k = 0;
    if (!cJSON_IsArray(it) || cJSON_GetArraySize(it) < 1 || cJSON_GetArraySize(it) > max) {
        return scn_fail(path, field, "must be an array of 1 or n gains");
    }
    cJSON_ArrayForEach(e, it)
    {
        if (!cJSON_IsNumber(e) || !isfinite(e->valuedouble) || e->valuedouble < 0.0 || e->valuedouble > hi) {
            char why[96];
            snprintf(why, sizeof why, "entries must be numbers in [0, %g]", hi);
            return scn_fail(path, field, why);
        }
        out[k++] = e->valuedouble;
    }
    *count = k;
    return 0;
}

static int scn_str(const cJSON *o, const char *key, char *out, size_t size, const char *path, const char *where)
{
    const cJSON *it = cJSON_GetObjectItemCaseSensitive(o, key);
    char f[96];
    if (it == NULL) {
        return 0;
    }
    snprintf(f, sizeof f, "%s.%s", where, key);
    if (!cJSON_IsString(it) || strlen(it->valuestring) >= size) {
        return scn_fail(path, f, "must be a string (shorter than the buffer)");
    }
    strcpy(out, it->valuestring);
    return 0;
}

/* Reads a scenario: run parameters and goals into sc, faults into g_faults (after the
 * model is known: n). Returns 0, or -1 after one line on stderr (exit status 2). */
static int scenario_load(const char *path, scenario_t *sc, cJSON **root_out)
{
    static const char *const run_keys[] = {"model", "plant_model", "duration_s", "rate_hz", "substeps", "wn",
                                           "tau_default", "q0", "zero_momentum", "plant_stale_s",
                                           "stale_limit_s", "no_state_limit_s", "recover_count",
                                           "qd0", "base_twist0", "kp", "kv", NULL};
    static const char *const goal_keys[] = {"t", "duration", "q", NULL};
    size_t len = 0;
    char *text = sbms_file_read(path, &len);
    cJSON *root, *run, *it;
    const char *unknown;
    double v;
    if (text == NULL) {
        fprintf(stderr, "sbms-sil: --scenario %s: %s\n", path, sbms_file_strerror(errno));
        return -1;
    }
    {
        /* cJSON ends a string at \u0000: a key "faults\u0000x" would be read as "faults" */
        size_t pos;
        if (sbms_json_nul_escape(text, &pos)) {
            free(text);
            return scn_fail(path, "scenario", "a \\u0000 escape (a NUL character) in a string");
        }
    }
    root = cJSON_ParseWithLength(text, len);
    free(text);
    if (root == NULL || !cJSON_IsObject(root)) {
        cJSON_Delete(root);
        return scn_fail(path, "scenario", "not a JSON object");
    }
    *root_out = root;
    /* the keys of the scenario format: a misspelt one ("fualts") would run another scenario */
    {
        char err[256];
        if (sbms_fault_scenario_check_keys(root, err, sizeof err) != 0) {
            fprintf(stderr, "sbms-sil: %s: %s\n", path, err);
            return -1;
        }
    }
    memset(sc, 0, sizeof *sc);
    strcpy(sc->name, "scenario");
    if (scn_str(root, "name", sc->name, sizeof sc->name, path, "scenario") != 0) {
        return -1;
    }
    if (scn_num(root, "seed", 1, 0, 9007199254740992.0, &v, path, "scenario") != 0) {
        return -1;
    }
    sc->seed = (uint64_t)v;
    run = cJSON_GetObjectItemCaseSensitive(root, "run");
    if (!cJSON_IsObject(run)) {
        return scn_fail(path, "run", "missing (an object with model, duration_s, ...)");
    }
    unknown = sbms_fault_json_unknown_key(run, run_keys);
    if (unknown != NULL) {
        char f[96];
        snprintf(f, sizeof f, "run.%s", unknown);
        return scn_fail(path, f, "unknown key");
    }
    if (scn_str(run, "model", sc->model, sizeof sc->model, path, "run") != 0
        || scn_str(run, "plant_model", sc->plant_model, sizeof sc->plant_model, path, "run") != 0) {
        return -1;
    }
    if (sc->model[0] == '\0') {
        return scn_fail(path, "run.model", "required");
    }
    if (scn_num(run, "duration_s", 5.0, 0.001, 3600, &sc->duration_s, path, "run") != 0
        || scn_num(run, "rate_hz", 1000, 1, 1e6, &sc->rate_hz, path, "run") != 0
        || scn_num(run, "wn", 20, 0, WN_MAX_RAD_S, &sc->wn, path, "run") != 0
        || scn_num(run, "tau_default", 100, 0, TAU_DEFAULT_MAX_NM, &sc->tau_default, path, "run") != 0
        || scn_num(run, "plant_stale_s", 0.1, 1e-6, 3600, &sc->plant_stale_s, path, "run") != 0
        || scn_num(run, "stale_limit_s", -1, -1, 3600, &sc->stale_limit_s, path, "run") != 0
        || scn_num(run, "no_state_limit_s", -1, -1, 3600, &sc->no_state_limit_s, path, "run") != 0
        || scn_num(run, "substeps", 1, 1, 1e4, &v, path, "run") != 0) {
        return -1;
    }
    sc->substeps = (int)v;
    if (scn_num(run, "recover_count", -1, -1, 1e6, &v, path, "run") != 0) {
        return -1;
    }
    sc->recover_count = (int)v;
    it = cJSON_GetObjectItemCaseSensitive(run, "zero_momentum");
    sc->zero_momentum = cJSON_IsTrue(it);
    it = cJSON_GetObjectItemCaseSensitive(run, "q0");
    if (it != NULL && scn_list(it, sc->q0, SBMS_MAX_DOF, &sc->nq0, path, "run.q0") != 0) {
        return -1;
    }
    it = cJSON_GetObjectItemCaseSensitive(run, "qd0");
    if (it != NULL && scn_list(it, sc->qd0, SBMS_MAX_DOF, &sc->nqd0, path, "run.qd0") != 0) {
        return -1;
    }
    it = cJSON_GetObjectItemCaseSensitive(run, "base_twist0");
    if (it != NULL && (scn_list(it, sc->tw0, 6, &sc->ntw0, path, "run.base_twist0") != 0 || sc->ntw0 != 6)) {
        return scn_fail(path, "run.base_twist0", "needs 6 numbers (vx, vy, vz, wx, wy, wz; base frame)");
    }
    it = cJSON_GetObjectItemCaseSensitive(run, "kp");
    if (it != NULL && scn_gains(it, sc->kp, SBMS_MAX_DOF, KP_MAX_1_S2, &sc->nkp, path, "run.kp") != 0) {
        return -1;
    }
    it = cJSON_GetObjectItemCaseSensitive(run, "kv");
    if (it != NULL && scn_gains(it, sc->kv, SBMS_MAX_DOF, KV_MAX_1_S, &sc->nkv, path, "run.kv") != 0) {
        return -1;
    }
    it = cJSON_GetObjectItemCaseSensitive(root, "goals");
    if (it != NULL) {
        const cJSON *g;
        if (!cJSON_IsArray(it) || cJSON_GetArraySize(it) > SCN_GOALS_MAX) {
            return scn_fail(path, "goals", "must be an array of at most 16 goals");
        }
        cJSON_ArrayForEach(g, it)
        {
            scn_goal_t *sg = &sc->goals[sc->ngoals];
            char where[32];
            int nq = 0, j;
            double d, qg[SBMS_MAX_DOF];
            snprintf(where, sizeof where, "goals[%d]", sc->ngoals);
            unknown = cJSON_IsObject(g) ? sbms_fault_json_unknown_key(g, goal_keys) : NULL;
            if (unknown != NULL) {
                char f[128];
                snprintf(f, sizeof f, "%s.%.80s", where, unknown);
                return scn_fail(path, f, "unknown key (t, duration, q)");
            }
            if (!cJSON_IsObject(g) || scn_num(g, "t", 0, 0, 3600, &sg->t_s, path, where) != 0
                || scn_num(g, "duration", 1, 1e-6, 1e6, &d, path, where) != 0
                || scn_list(cJSON_GetObjectItemCaseSensitive(g, "q"), qg, SBMS_MAX_DOF, &nq,
                            path, where) != 0) {
                return -1;
            }
            sg->goal.n = nq;
            for (j = 0; j < nq; ++j) {
                sg->goal.q_goal_rad[j] = (sbms_real)qg[j];
            }
            sg->goal.duration_s = (sbms_real)d;
            sg->goal.seq = sc->ngoals + 1;
            sg->goal.age_us = 0;
            if (sc->ngoals > 0 && sg->t_s < sc->goals[sc->ngoals - 1].t_s) {
                return scn_fail(path, where, "goals must be in time order");
            }
            sc->ngoals++;
        }
    }
    return 0;
}

static void hook_sensor(void *user, sbms_state_t *msg)
{
    sbms_fault_apply_sensor((sbms_fault_set_t *)user, msg);
}

static void hook_torque(void *user, sbms_plant_t *plant, double dt_s, const double tau_in[], double tau_out[])
{
    sbms_fault_apply_actuator((sbms_fault_set_t *)user, plant, dt_s, tau_in, tau_out);
}

/* a ring of recent encoded messages, for replay floods */
typedef struct {
    uint8_t msg[SCN_RING][SBMS_FAULT_NET_MSG_MAX];
    int len[SCN_RING];
    long long count;
} scn_ring_t;

static void ring_put(scn_ring_t *r, const uint8_t *b, int len)
{
    const int i = (int)(r->count % SCN_RING);
    if (len < 0 || len > SBMS_FAULT_NET_MSG_MAX) {
        return;
    }
    memcpy(r->msg[i], b, (size_t)len);
    r->len[i] = len;
    r->count++;
}

/* one flood packet into channel ch at t_us (garbage, truncated, or an old message again) */
static void flood_packet(sbms_fault_t *f, scn_ring_t *ring, const uint8_t *latest, int latest_len, int64_t t_us,
                         sbms_fault_net_t *ch, long long *injected)
{
    static uint8_t pkt[SBMS_FAULT_NET_MSG_MAX];
    uint64_t *rng = g_faults.rng_flood;
    sbms_fault_flood_kind_t kind = f->flood;
    size_t len = 0, i;
    if (kind == SBMS_FAULT_FLOOD_MIXED) {
        kind = (sbms_fault_flood_kind_t)(sbms_fault_rng_next(rng) % 3u);
    }
    if (kind == SBMS_FAULT_FLOOD_REPLAY && ring->count > 16) {
        /* a message at least 16 and at most SCN_RING - 1 messages old */
        const long long span = (ring->count < SCN_RING ? ring->count : SCN_RING) - 16;
        const long long age = 16 + (long long)(sbms_fault_rng_next(rng) % (uint64_t)span);
        const int k = (int)((ring->count - 1 - age) % SCN_RING);
        len = (size_t)ring->len[k];
        memcpy(pkt, ring->msg[k], len);
    } else if (kind == SBMS_FAULT_FLOOD_TRUNCATED && latest_len > 1) {
        len = 1 + (size_t)(sbms_fault_rng_next(rng) % (uint64_t)(latest_len - 1));
        memcpy(pkt, latest, len);
    } else {
        len = 1 + (size_t)(sbms_fault_rng_next(rng) % 400u);
        for (i = 0; i < len; ++i) {
            pkt[i] = (uint8_t)(sbms_fault_rng_next(rng) >> 56);
        }
    }
    if (sbms_fault_net_send(ch, t_us, pkt, len) >= 0) {
        (*injected)++;
    }
}

typedef struct {
    long long states_undecodable;    /* state bytes the controller side could not decode */
    long long commands_undecodable;  /* command bytes the plant side could not decode */
    long long flood_packets[2];      /* flood packets injected: [0] state channel, [1] command */
    long long goals_sent;
} des_counters_t;

static des_counters_t g_des;

static void log_true_state(sil_log_t *lg, const char *prefix)
{
    static uint8_t buf[1024];
    char ch[128];
    int len;
    if (lg->log == NULL || !g_faults.have_last_true) {
        return;
    }
    len = sbms_state_t_encode(buf, 0, (int)sizeof buf, &g_faults.last_true);
    snprintf(ch, sizeof ch, "%sSBMS_STATE_TRUE", prefix);
    log_event(lg, ch, buf, len);
}

/*
 * The discrete-event loop. At each plant step time t = k dt, in this order: the plant
 * makes a state (every substeps steps; sensor faults applied) and sends it; floods and
 * goals due at t; the controller, on its period, takes every state delivered by t (at its
 * delivery time) and runs a cycle at now = t, its command sent back; the plant takes every
 * command delivered by t (at its delivery time), applies the hold rule at t and steps.
 */
static int run_des(sbms_plant_node_t *node, sbms_ctlio_t *io, sil_log_t *lg, const scenario_t *sc,
                   int64_t period_us, int64_t dt_us, const char *prefix)
{
    static sbms_state_t st;
    static sbms_command_t cmd;
    static scn_ring_t ring[2];
    static uint8_t rx[SBMS_FAULT_NET_MSG_MAX];
    static uint8_t goal_buf[512];
    double flood_credit[SBMS_FAULT_MAX];
    int64_t k = 0, due;
    int next_goal = 0, i;
    const int per_state = sc->substeps;
    memset(flood_credit, 0, sizeof flood_credit);

    for (;;) {
        const int64_t t = k * dt_us;
        const double t_s = (double)t * 1e-6;
        const int done = sbms_plant_node_done(node);
        size_t len = 0;
        lg->stamp_us = t;

        /* plant: a state every substeps steps, and the final one */
        if (k % per_state == 0 || done) {
            if (sbms_plant_node_make_state(node, done, NULL) != 0) {
                fprintf(stderr, "sbms-sil: %s\n", node->error);
                return -1;
            }
            log_true_state(lg, prefix);
            log_event(lg, node->channel_state, node->buf, node->buf_len);
            ring_put(&ring[0], node->buf, node->buf_len);
            (void)sbms_fault_net_send(&g_net[0], t, node->buf, (size_t)node->buf_len);
        }

        /* floods due over this step */
        for (i = 0; i < g_faults.count; ++i) {
            sbms_fault_t *f = &g_faults.f[i];
            if (f->kind != SBMS_FAULT_FLOOD || t_s < f->t0_s || t_s >= f->t1_s) {
                continue;
            }
            flood_credit[i] += f->x * (double)dt_us * 1e-6;
            while (flood_credit[i] >= 1.0) {
                flood_credit[i] -= 1.0;
                if (f->channel == 0) {
                    flood_packet(f, &ring[0], node->buf, node->buf_len, t, &g_net[0], &g_des.flood_packets[0]);
                } else {
                    flood_packet(f, &ring[1], io->cmd_buf, io->cmd_len, t, &g_net[1], &g_des.flood_packets[1]);
                }
            }
        }

        /* goals due at t (sent by the operator; not through the faulted channels) */
        while (next_goal < sc->ngoals && sc->goals[next_goal].t_s <= t_s + 1e-12) {
            const sbms_controller_goal_t *g = &sc->goals[next_goal].goal;
            sbms_goal_t gm;
            int gl;
            memset(&gm, 0, sizeof gm);
            gm.utime = t;
            gm.seq = g->seq;
            gm.n = g->n;
            for (i = 0; i < g->n && i < SBMS_MAX_DOF; ++i) {
                gm.q_goal[i] = g->q_goal_rad[i];
            }
            gm.duration_s = g->duration_s;
            gl = sbms_goal_t_encode(goal_buf, 0, (int)sizeof goal_buf, &gm);
            log_event(lg, io->ch_goal, goal_buf, gl);
            (void)sbms_controller_set_goal(io->ctl, g);
            io->goals_received++;
            g_des.goals_sent++;
            next_goal++;
        }

        /* controller: states delivered by t, then a cycle on its period */
        if (t % period_us == 0 || done) {
            while (sbms_fault_net_next_due(&g_net[0], &due) == 1 && due <= t) {
                if (sbms_fault_net_poll(&g_net[0], t, rx, sizeof rx, &len) != 1) {
                    break;
                }
                if (sbms_state_t_decode(rx, 0, (int)len, &st) < 0) {
                    g_des.states_undecodable++;
                    io->states_undecodable++;
                    continue;
                }
                io->states_received++;
                sbms_ctlio_take_state(io, &st, due);
            }
        }
        if (done) {
            return 0;
        }
        if (t % period_us == 0) {
            if (sbms_ctlio_cycle(io, t, 0u, 0.0) != 0) {
                fprintf(stderr, "sbms-sil: command encoding failed\n");
                return -1;
            }
            outcome_cycle(&node->plant, &io->out);
            log_event(lg, io->ch_command, io->cmd_buf, io->cmd_len);
            log_event(lg, io->ch_telemetry, io->tel_buf, io->tel_len);
            ring_put(&ring[1], io->cmd_buf, io->cmd_len);
            (void)sbms_fault_net_send(&g_net[1], t, io->cmd_buf, (size_t)io->cmd_len);
        }

        /* plant: commands delivered by t, the hold rule at t, one step */
        while (sbms_fault_net_next_due(&g_net[1], &due) == 1 && due <= t) {
            if (sbms_fault_net_poll(&g_net[1], t, rx, sizeof rx, &len) != 1) {
                break;
            }
            if (sbms_command_t_decode(rx, 0, (int)len, &cmd) < 0) {
                g_des.commands_undecodable++;
                node->count.commands_undecodable++;
                continue;
            }
            (void)sbms_plant_node_handle_command(node, &cmd, (double)due * 1e-6);
        }
        (void)sbms_plant_node_hold(node, t_s);
        if (sbms_plant_node_advance(node) != 0) {
            fprintf(stderr, "sbms-sil: %s\n", node->error);
            return -1;
        }
        ++k;
    }
}

static void net_json(const sbms_fault_net_t *ch, char *buf, size_t size)
{
    const sbms_fault_net_counters_t *c = sbms_fault_net_counters(ch);
    snprintf(buf, size,
             "{\"sent\":%llu,\"delivered\":%llu,\"dropped\":%llu,\"dropped_random\":%llu,"
             "\"dropped_burst\":%llu,\"dropped_stall\":%llu,\"dropped_overflow\":%llu,"
             "\"dropped_too_big\":%llu,\"duplicated\":%llu,\"corrupted\":%llu,\"delayed\":%llu,"
             "\"reordered\":%llu,\"stall_held\":%llu,\"in_flight\":%llu,\"in_flight_max\":%llu,"
             "\"mean_delay_us\":%.3f}",
             (unsigned long long)c->sent, (unsigned long long)c->delivered, (unsigned long long)c->dropped_total,
             (unsigned long long)c->dropped[SBMS_FAULT_NET_DROP_RANDOM],
             (unsigned long long)c->dropped[SBMS_FAULT_NET_DROP_BURST],
             (unsigned long long)c->dropped[SBMS_FAULT_NET_DROP_STALL],
             (unsigned long long)c->dropped[SBMS_FAULT_NET_DROP_OVERFLOW],
             (unsigned long long)c->dropped[SBMS_FAULT_NET_DROP_TOO_BIG], (unsigned long long)c->duplicated,
             (unsigned long long)c->corrupted, (unsigned long long)c->delayed, (unsigned long long)c->reordered,
             (unsigned long long)c->stall_held, (unsigned long long)c->in_flight,
             (unsigned long long)c->in_flight_max,
             c->delivered > 0 ? (double)c->delay_sum_us / (double)c->delivered : 0.0);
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
    char err[256], extra[512];
    const char *model_path = NULL, *plant_path = NULL, *log_path = NULL, *prefix = "";
    const char *transport = "direct", *integrator_s = "rk4", *scenario_path = NULL, *fp_traps = "auto";
    static scenario_t sc;
    cJSON *scn_root = NULL;
    double seed_opt = -1.0;
    int64_t period_us = 0, dt_us = 0;
    double duration = 12.0, rate_hz = 1000.0, substeps = 1.0, wn = 20.0, tau_default = 100.0;
    double traj_duration = 10.0, kp[SBMS_MAX_DOF], kv[SBMS_MAX_DOF], goal_q[SBMS_MAX_DOF];
    double q0[SBMS_MAX_DOF], t0, t1, c0, c1, sim_s;
    double qd0[SBMS_MAX_DOF], tw0[6];
    static char outcome[1024];
    const double *last_goal = NULL;
    int nkp = 0, nkv = 0, ngoal = 0, nq0 = 0, zero_momentum = 0, j, status = 0;
    double ee_dp[3], goal_base_rot_max_deg = 0.0, ee_start[7] = {0};
    int nee = 0, ee_hold_att = 0, ee_rns = 0, nee_at = 0;
    double ee_at[SBMS_MAX_DOF], ee_goal_p[3] = {0};
    int nqd0 = 0, ntw0 = 0;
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
            {"qd0", SBMS_OPT_LIST, qd0, -1e3, 1e3, 0, 0, SBMS_MAX_DOF, &nqd0, NULL, "rad/s", "0", "initial joint rates, n values"},
            {"base-twist0", SBMS_OPT_LIST, tw0, -1e3, 1e3, 0, 0, 6, &ntw0, NULL, "m/s, rad/s", "zero momentum", "initial base twist vx,vy,vz,wx,wy,wz (base frame)"},
            {"zero-momentum", SBMS_OPT_FLAG, &zero_momentum, 0, 0, 0, 0, 0, NULL, NULL, NULL, NULL, "c* with the zero-momentum twist (the paper)"},
            {"integrator", SBMS_OPT_CHOICE, &integrator_s, 0, 0, 0, 0, 0, NULL, "rk4|semi-euler|euler", NULL, "rk4", "the plant's integration scheme"},
            {"transport", SBMS_OPT_CHOICE, &transport, 0, 0, 0, 0, 0, NULL, "direct|memq", NULL, "direct", "direct calls, or both nodes on an in-process LCM"},
            {"log", SBMS_OPT_STRING, &log_path, 0, 0, 0, 0, 0, NULL, NULL, NULL, "none", "every message into an LCM event log; every write, the final flush, fsync and close are checked (exit 1 and \"log_complete\": false on a failure)"},
            {"prefix", SBMS_OPT_STRING, &prefix, 0, 0, 0, 0, 0, NULL, NULL, NULL, "none", "channel prefix of the log"},
            {"scenario", SBMS_OPT_STRING, &scenario_path, 0, 0, 0, 0, 0, NULL, NULL, NULL, "none", "a fault scenario (JSON, tests/scenarios/): discrete-event co-simulation on simulated time with its faults; its run parameters replace the options above"},
            {"seed", SBMS_OPT_NUMBER, &seed_opt, -1.0, 9007199254740992.0, 1, 1, 0, NULL, NULL, NULL, "the scenario's", "seed of the scenario's faults (-1: the scenario's)"},
            {"ee-goal", SBMS_OPT_LIST, ee_dp, -1e3, 1e3, 0, 0, 3, &nee, NULL, "m", "none", "an end-effector goal: move the EE point by dx,dy,dz (inertial) from its start"},
            {"ee-goal-at", SBMS_OPT_LIST, ee_at, -1e3, 1e3, 0, 0, SBMS_MAX_DOF, &nee_at, NULL, "rad", "none", "an end-effector goal: the EE pose at these joint angles (base at the origin), n values"},
            {"ee-hold-attitude", SBMS_OPT_FLAG, &ee_hold_att, 0, 0, 0, 0, 0, NULL, NULL, NULL, NULL, "--ee-goal keeps the EE attitude (pose task; default: position only)"},
            {"ee-rns", SBMS_OPT_FLAG, &ee_rns, 0, 0, 0, 0, 0, NULL, NULL, NULL, NULL, "--ee-goal with the reaction null space (the base does not turn)"},
            {"goal-base-rot-max", SBMS_OPT_NUMBER, &goal_base_rot_max_deg, 0.0, 180.0, 0, 0, 0, NULL, NULL, "deg", "0 (no limit)", "reject a goal whose motion is predicted to turn the base by more than this"},
            {"fp-traps", SBMS_OPT_CHOICE, &fp_traps, 0, 0, 0, 0, 0, NULL, "auto|on|off", NULL, "auto", "trap invalid operations, divisions by zero and overflows (abort with the address); auto: where the CPU can, on: required"},
        };
        const int r = sbms_cli_parse("sbms-sil", SYNOPSIS, opts, (int)(sizeof opts / sizeof opts[0]), argc, argv);
        if (r != 0) {
            return r == 1 ? 0 : 2;
        }
    }
    integrator = strcmp(integrator_s, "euler") == 0        ? SBMS_PLANT_EULER
                 : strcmp(integrator_s, "semi-euler") == 0 ? SBMS_PLANT_SEMI_EULER
                                                           : SBMS_PLANT_RK4;
    if (strcmp(fp_traps, "off") != 0 && sbms_fp_traps_enable("sbms-sil") != 0) {
        if (strcmp(fp_traps, "on") == 0) {
            fprintf(stderr, "sbms-sil: --fp-traps on: this CPU cannot trap floating-point exceptions\n");
            return 1;
        }
        /* auto: e.g. aarch64 cores (and qemu-user) without trapping support */
        fprintf(stderr, "sbms-sil: floating-point traps not supported here; running without them\n");
    }
    if (scenario_path != NULL) {
        if (scenario_load(scenario_path, &sc, &scn_root) != 0) {
            return 2;
        }
        if (seed_opt >= 0.0) {
            sc.seed = (uint64_t)seed_opt;
        }
        model_path = sc.model;
        plant_path = sc.plant_model[0] != '\0' ? sc.plant_model : NULL;
        duration = sc.duration_s;
        rate_hz = sc.rate_hz;
        substeps = (double)sc.substeps;
        wn = sc.wn;
        tau_default = sc.tau_default;
        zero_momentum = sc.zero_momentum;
        nq0 = sc.nq0;
        for (j = 0; j < nq0; ++j) {
            q0[j] = sc.q0[j];
        }
        nqd0 = sc.nqd0;
        memcpy(qd0, sc.qd0, sizeof qd0);
        ntw0 = sc.ntw0;
        memcpy(tw0, sc.tw0, sizeof tw0);
        nkp = sc.nkp;
        memcpy(kp, sc.kp, sizeof kp);
        nkv = sc.nkv;
        memcpy(kv, sc.kv, sizeof kv);
        transport = "des";
        period_us = (int64_t)llround(1e6 / rate_hz);
        dt_us = period_us / sc.substeps;
        if (fabs((double)period_us - 1e6 / rate_hz) > 1e-6 || dt_us * sc.substeps != period_us) {
            fprintf(stderr, "sbms-sil: %s: run.rate_hz, run.substeps: the period and the plant step must be whole microseconds\n", scenario_path);
            return 2;
        }
    }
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
    if (plant_model.n != model.n || (ngoal != 0 && ngoal != model.n) || (nq0 != 0 && nq0 != model.n)
        || (nqd0 != 0 && nqd0 != model.n)) {
        fprintf(stderr, "sbms-sil: plant model, --goal, --q0 and --qd0 (run.q0, run.qd0) need n = %d\n", model.n);
        return 2;
    }
    if (ntw0 != 0 && ntw0 != 6) {
        fprintf(stderr, "sbms-sil: --base-twist0: needs 6 numbers\n");
        return 2;
    }

    if (scenario_path != NULL) {
        char ferr[256];
        sbms_fault_set_init(&g_faults, model.n, sc.seed);
        if (sbms_fault_set_parse(&g_faults, cJSON_GetObjectItemCaseSensitive(scn_root, "faults"),
                                 cJSON_GetObjectItemCaseSensitive(scn_root, "transport"), ferr, sizeof ferr) != 0) {
            fprintf(stderr, "sbms-sil: %s: %s\n", scenario_path, ferr);
            return 2;
        }
        for (j = 0; j < sc.ngoals; ++j) {
            if (sc.goals[j].goal.n != model.n) {
                fprintf(stderr, "sbms-sil: %s: goals[%d].q: needs n = %d values\n", scenario_path, j, model.n);
                return 2;
            }
        }
        for (j = 0; j < 2; ++j) {
            const uint64_t s = sc.seed ^ (UINT64_C(0x5851F42D4C957F2D) * (uint64_t)(j + 1));
            if (sbms_fault_net_init(&g_net[j], g_faults.have_net[j] ? &g_faults.net[j] : NULL, s) != 0) {
                fprintf(stderr, "sbms-sil: %s: transport: bad channel config\n", scenario_path);
                return 2;
            }
        }
    }

    /* controller: gains, supervisor, goal */
    if (sbms_ctrl_gains_default(&gains, &model, (sbms_real)wn, (sbms_real)tau_default) != SBMS_OK) {
        fprintf(stderr, "sbms-sil: cannot make gains\n");
        return 2;
    }
    if ((nkp != 0 && nkp != 1 && nkp != model.n) || (nkv != 0 && nkv != 1 && nkv != model.n)
        || (nkv != 0 && nkp == 0)) {
        fprintf(stderr, "sbms-sil: --kp/--kv take 1 or %d values (and --kv needs --kp)\n", model.n);
        return 2;
    }
    for (j = 0; j < model.n && nkp > 0; ++j) {
        gains.kp_1_s2[j] = (sbms_real)kp[nkp == 1 ? 0 : j];
        gains.kv_1_s[j] = (sbms_real)(nkv > 0 ? kv[nkv == 1 ? 0 : j] : 2.0 * sqrt((double)gains.kp_1_s2[j]));
    }
    (void)sbms_controller_config_default(&cfg, (int64_t)llround(1e6 / rate_hz));
    cfg.assume_zero_momentum = zero_momentum;
    cfg.lockstep = 1;                    /* the clock is the states' simulation time */
    cfg.goal_base_rot_max_rad = (sbms_real)(goal_base_rot_max_deg * 3.14159265358979323846 / 180.0);
    if (scenario_path != NULL) {
        cfg.lockstep = 0;                /* real-time rules, on the simulated clock */
        cfg.plan_steps_per_cycle = 0;    /* no deadline on this clock: goals planned as in lockstep */
        if (sc.stale_limit_s > 0) {
            cfg.stale_limit_us = (int64_t)llround(sc.stale_limit_s * 1e6);
        }
        if (sc.no_state_limit_s > 0) {
            cfg.no_state_limit_us = (int64_t)llround(sc.no_state_limit_s * 1e6);
        }
        if (sc.recover_count > 0) {
            cfg.recover_count = sc.recover_count;
        }
    }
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
    if ((nee > 0 && (nee != 3 || ngoal > 0 || nee_at > 0)) || (nee_at > 0 && (nee_at != model.n || ngoal > 0))) {
        fprintf(stderr, "sbms-sil: --ee-goal takes 3 values (dx,dy,dz), --ee-goal-at n = %d; they exclude"
                        " each other and --goal\n", model.n);
        return 2;
    }
    if (nee == 3 || nee_at > 0) {
        /* the EE start pose: q0 with the base at rest at the origin (as the plant starts) */
        static sbms_rac_ws_t ews;
        sbms_controller_ee_goal_t eg;
        const sbms_real zero[SBMS_MAX_DOF] = {0};
        sbms_real qs[SBMS_MAX_DOF] = {0};
        for (j = 0; j < nq0; ++j) {
            qs[j] = (sbms_real)q0[j];
        }
        if (sbms_dyn_eval(&model, qs, zero, NULL, &ews.dyn) != SBMS_OK
            || sbms_jac_ee(&ews.dyn.kin, &ews.dyn.mass, &ews.jac) != SBMS_OK
            || sbms_task_eval(&ews.dyn.kin, &ews.dyn.mass, &ews.dyn.bias, &ews.jac, zero, NULL, NULL,
                              &ews.task) != SBMS_OK) {
            fprintf(stderr, "sbms-sil: --ee-goal: the start pose cannot be evaluated\n");
            return 2;
        }
        memset(&eg, 0, sizeof eg);
        for (j = 0; j < 3; ++j) {
            ee_start[j] = ews.task.p_I_ee[j];
            eg.p_I[j] = (sbms_real)((double)ews.task.p_I_ee[j] + (nee == 3 ? ee_dp[j] : 0.0));
        }
        for (j = 0; j < 4; ++j) {
            ee_start[3 + j] = ews.task.quat_I_ee[j];
            eg.quat_I[j] = ews.task.quat_I_ee[j];
        }
        eg.have_quat = ee_hold_att;
        if (nee_at > 0) {
            for (j = 0; j < model.n; ++j) {
                qs[j] = (sbms_real)ee_at[j];
            }
            if (sbms_dyn_eval(&model, qs, zero, NULL, &ews.dyn) != SBMS_OK
                || sbms_jac_ee(&ews.dyn.kin, &ews.dyn.mass, &ews.jac) != SBMS_OK
                || sbms_task_eval(&ews.dyn.kin, &ews.dyn.mass, &ews.dyn.bias, &ews.jac, zero, NULL, NULL,
                                  &ews.task) != SBMS_OK) {
                fprintf(stderr, "sbms-sil: --ee-goal-at: the pose cannot be evaluated\n");
                return 2;
            }
            for (j = 0; j < 3; ++j) {
                eg.p_I[j] = ews.task.p_I_ee[j];
            }
            for (j = 0; j < 4; ++j) {
                eg.quat_I[j] = ews.task.quat_I_ee[j];
            }
            eg.have_quat = 1;
        }
        for (j = 0; j < 3; ++j) {
            ee_goal_p[j] = eg.p_I[j];
        }
        eg.rns = ee_rns;
        eg.duration_s = (sbms_real)traj_duration;
        if (sbms_controller_set_ee_goal(&ctl, &eg) != SBMS_OK) {
            fprintf(stderr, "sbms-sil: --ee-goal: rejected (%s)\n", sbms_controller_goal_status_str(ctl.verdict.status));
            return 2;
        }
    }
    if (ngoal > 0) {
        memset(&goal, 0, sizeof goal);
        goal.n = model.n;
        for (j = 0; j < model.n; ++j) {
            goal.q_goal_rad[j] = (sbms_real)goal_q[j];
        }
        goal.duration_s = (sbms_real)traj_duration;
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
    if (scenario_path != NULL) {
        /* real-time rules on the simulated clock: one plant step per event, a state every
           substeps steps (made by run_des) */
        pcfg.mode = SBMS_PLANT_NODE_REALTIME;
        pcfg.substeps = 1;
        pcfg.dt_s = (double)dt_us * 1e-6;
        pcfg.stale_s = sc.plant_stale_s;
    }
    /* initial state as sbms-plant makes it: q0 at rest, the base twist of zero momentum */
    sbms_plant_state_rest(&x0);
    for (j = 0; j < nq0; ++j) {
        x0.q[j] = q0[j];
    }
    for (j = 0; j < nqd0; ++j) {
        x0.qd[j] = qd0[j];
    }
    {
        static sbms_plant_t probe;  /* only for its parameters */
        double twz[6];
        if (sbms_plant_init(&probe, &plant_model, NULL) != SBMS_OK
            || sbms_plant_zero_momentum_twist(&probe.params, x0.q, x0.qd, twz) != SBMS_OK) {
            fprintf(stderr, "sbms-sil: %s: the plant cannot use this model\n", plant_path);
            return 2;
        }
        for (j = 0; j < 3; ++j) {
            x0.v_b[j] = ntw0 == 6 ? tw0[j] : twz[j];
            x0.w_b[j] = ntw0 == 6 ? tw0[3 + j] : twz[3 + j];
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
    if (scenario_path != NULL) {
        node.state_hook = hook_sensor;
        node.torque_hook = hook_torque;
        node.hook_user = &g_faults;
    }

    t0 = wall_s();
    c0 = cpu_s();
    lg.stamp_us = -1;
    if (scenario_path != NULL) {
        status = run_des(&node, &io, &lg, &sc, period_us, dt_us, prefix) == 0 ? 0 : 1;
    } else if (lcm == NULL) {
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

    if (scenario_path != NULL && sc.ngoals > 0) {
        static double gq[SBMS_MAX_DOF];
        for (j = 0; j < model.n; ++j) {
            gq[j] = (double)sc.goals[sc.ngoals - 1].goal.q_goal_rad[j];
        }
        last_goal = gq;
    } else if (scenario_path == NULL && ngoal > 0) {
        last_goal = goal_q;
    }
    outcome_json(&node.plant, model.n, last_goal, outcome, sizeof outcome);
    (void)sbms_plant_node_summary_json(&node, status == 0 ? "duration" : "error", plant_json, sizeof plant_json);
    snprintf(extra, sizeof extra, "\"node\":\"sbms-controller\",\"mode\":\"inproc\",\"rate_hz\":%.17g,\"n\":%d",
             rate_hz, model.n);
    if (nee == 3 || nee_at > 0) {
        const size_t used = strlen(extra);
        snprintf(extra + used, sizeof extra - used,
                 ",\"ee_start\":[%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g],\"ee_goal\":[%.17g,%.17g,%.17g]",
                 ee_start[0], ee_start[1], ee_start[2], ee_start[3], ee_start[4], ee_start[5], ee_start[6],
                 ee_goal_p[0], ee_goal_p[1], ee_goal_p[2]);
    }
    (void)sbms_ctlio_summary_json(&io, extra, ctl_json, sizeof ctl_json);
    if (scenario_path != NULL) {
        char ns[1024], nc[1024];
        net_json(&g_net[0], ns, sizeof ns);
        net_json(&g_net[1], nc, sizeof nc);
        printf("{\"scenario\":{\"name\":\"%s\",\"seed\":%llu,\"faults\":%d,\"plant_faulted\":%s,"
               "\"payload\":%s,\"states_faulted\":%lld,\"steps_faulted\":%lld,\"payloads_attached\":%lld,"
               "\"payload_errors\":%lld,\"states_undecodable\":%lld,\"commands_undecodable\":%lld,"
               "\"flood_state\":%lld,\"flood_command\":%lld,\"goals_sent\":%lld,\"net_state\":%s,"
               "\"net_command\":%s},",
               sc.name, (unsigned long long)sc.seed, g_faults.count,
               sbms_fault_set_touches_plant(&g_faults) ? "true" : "false",
               g_faults.payload_configured ? "true" : "false", g_faults.counters.states_faulted,
               g_faults.counters.steps_faulted, g_faults.counters.payloads_attached,
               g_faults.counters.payload_errors, g_des.states_undecodable, g_des.commands_undecodable,
               g_des.flood_packets[0], g_des.flood_packets[1], g_des.goals_sent, ns, nc);
    } else {
        printf("{");
    }
    printf("\"runner\":\"sbms-sil\",\"real\":\"%s\",\"transport\":\"%s\",\"wall_s\":%.6f,\"cpu_s\":%.6f,\"sim_s\":%.6f,"
           "\"realtime_factor\":%.2f,\"cpu_realtime_factor\":%.2f,\"exchanges\":%lld,"
           "\"log_events\":%lld,\"log_errors\":%lld,\"log_complete\":%s,\"plant\":%s,\"controller\":%s,"
           "\"outcome\":%s}\n",
           SIL_REAL_NAME, transport, t1 - t0, c1 - c0, sim_s, (t1 > t0) ? sim_s / (t1 - t0) : 0.0,
           (c1 > c0) ? sim_s / (c1 - c0) : 0.0, (long long)ctl.counters.cycles, lg.errors == 0 ? lg.events : 0, lg.errors,
           (log_path == NULL || lg.errors == 0) ? "true" : "false", plant_json, ctl_json, outcome);
    fflush(stdout);

    sbms_ctlio_close(&io);
    sbms_plant_node_close(&node);
    if (lcm != NULL) {
        lcm_destroy(lcm);
    }
    cJSON_Delete(scn_root);
    return status != 0 ? status : (lg.errors != 0 ? 1 : 0);
}
