/**
 * @file fault_relay.c
 * @brief sbms-fault-relay: a transport fault injector between the plant's and the
 *        controller's LCM URLs, for multi-process SIL runs on a kernel without netem.
 *
 *   sbms-fault-relay --plant-url URL --controller-url URL [--prefix P] [--faults FILE]
 *                    [--seed N] [--clock plant|relay] [--poll-us US] [--drain-max N] [--duration S]
 *
 * It subscribes <prefix>SBMS_STATE on the plant's URL and republishes it on the
 * controller's URL, and <prefix>SBMS_COMMAND the other way, each direction through its own
 * simulated channel (sim/fault_net.h) configured from the "transport" object of a scenario
 * file (sim/fault.h: {"transport": {"state": NET, "command": NET}}; other keys of the file
 * are ignored here, a missing direction is a perfect channel). Goals, telemetry and health
 * are not relayed: they live on the controller's URL.
 *
 * Clock: CLOCK_MONOTONIC in us, t = 0 at the first state heard from the plant (--clock
 * plant, the default: the plant's simulated time 0, as in sbms-sil --scenario; until then
 * t stays 0) or at the "ready" line (--clock relay); the stall windows of the scenario
 * ([t0, t1] in s) count from there. A restarted plant does not reset it. The loop
 * waits in ppoll on both LCM file descriptors for at most --poll-us (default 100 us) while
 * a copy is queued (never past its due time), 20 ms when both queues are empty; on each
 * wake-up it handles at most --drain-max messages per URL and delivers at most --drain-max
 * due copies per direction (bounded work per wake-up; what is left waits for the next).
 * The channels are static (4.2 MiB each); the relay's own code allocates nothing after
 * start-up (LCM's udpm receive path uses its own preallocated ring buffer).
 *
 * Prints "sbms-fault-relay: ready" on stderr once both URLs are subscribed. Stops on
 * SIGINT/SIGTERM (or after --duration s of wall time), then prints one JSON line on stdout:
 *   {"injector": {"<prefix>SBMS_STATE": {"sent", "delivered", "dropped", "duplicated",
 *                 "corrupted", ...}, "<prefix>SBMS_COMMAND": {...}},
 *    "relay": {"wall_s", "wakeups", "publish_errors", "late_us": {"max", "mean"}, ...}}
 * "late_us": how long after its due time each copy was published (the injector's own
 * timing error). Exit status 0; 1 for an LCM failure; 2 for bad arguments or a bad file.
 */
#define _GNU_SOURCE /* ppoll */
#include <errno.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <lcm/lcm.h>

#include <cjson/cJSON.h>

#include "sbms_cli.h"
#include "sbms_file.h"
#include "sbms_json_text.h"

#include "fault.h"
#include "fault_net.h"

#define PROG "sbms-fault-relay"
#define DIRS 2            /* [0] state: plant -> controller, [1] command: controller -> plant */
#define IDLE_WAIT_US 20000
#define CHANNEL_MAX 128

typedef struct {
    const char *kind;              /* "SBMS_STATE" / "SBMS_COMMAND" */
    char channel[CHANNEL_MAX];     /* with the prefix */
    lcm_t *from, *to;              /* subscribed on from, republished on to */
    long long received;            /* messages handed to the channel */
    long long send_errors;         /* sbms_fault_net_send failures (clock, argument) */
    long long publish_errors;      /* lcm_publish failures */
    long long late_max_us, late_sum_us, late_n;
} relay_dir_t;

static sbms_fault_net_t g_net[DIRS];
static relay_dir_t g_dir[DIRS];
static int64_t g_t0_mono_us;
static int g_clock_started;        /* 0 until t = 0 is fixed (--clock plant: the first state) */
static volatile sig_atomic_t g_stop;

static void on_signal(int sig)
{
    (void)sig;
    g_stop = 1;
}

static int64_t mono_us(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (int64_t)t.tv_sec * 1000000 + (int64_t)(t.tv_nsec / 1000);
}

static int64_t now_us(void)
{
    return g_clock_started ? mono_us() - g_t0_mono_us : 0;
}

/* LCM handler: one message of one direction into its channel, at the relay's clock */
static void on_message(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    relay_dir_t *d = (relay_dir_t *)user;
    const int k = (int)(d - g_dir);
    (void)channel;
    if (!g_clock_started && k == 0) {
        g_t0_mono_us = mono_us();
        g_clock_started = 1;
    }
    d->received++;
    if (sbms_fault_net_send(&g_net[k], now_us(), rbuf->data, (size_t)rbuf->data_size) < 0) {
        d->send_errors++;
    }
}

/* Publishes at most max due copies of direction k; returns how many. */
static int deliver(int k, int max)
{
    static uint8_t buf[SBMS_FAULT_NET_MSG_MAX];
    relay_dir_t *d = &g_dir[k];
    int done = 0;
    while (done < max) {
        int64_t due = 0, t = now_us();
        size_t len = 0;
        if (sbms_fault_net_next_due(&g_net[k], &due) != 1 || due > t) {
            break;
        }
        if (sbms_fault_net_poll(&g_net[k], t, buf, sizeof buf, &len) != 1) {
            break;
        }
        if (lcm_publish(d->to, d->channel, buf, (unsigned int)len) != 0) {
            d->publish_errors++;
        }
        d->late_sum_us += t - due;
        d->late_n++;
        if (t - due > d->late_max_us) {
            d->late_max_us = t - due;
        }
        done++;
    }
    return done;
}

/* The "transport" object of a scenario file into the two configs (perfect if absent). */
static int load_faults(const char *path, sbms_fault_net_config_t cfg[DIRS], int *have_seed, double *seed)
{
    static const char *const dirs[DIRS] = {"state", "command"};
    char err[256];
    size_t len = 0;
    char *text = sbms_file_read(path, &len);
    cJSON *root, *tr, *it;
    int k;
    if (text == NULL) {
        fprintf(stderr, PROG ": --faults %s: %s\n", path, sbms_file_strerror(errno));
        return -1;
    }
    {
        /* cJSON ends a string at \u0000: a key "transport\u0000x" would be read as "transport" */
        size_t pos;
        if (sbms_json_nul_escape(text, &pos)) {
            fprintf(stderr, PROG ": %s: a \\u0000 escape (a NUL character) in a string\n", path);
            free(text);
            return -1;
        }
    }
    root = cJSON_ParseWithLength(text, len);
    free(text);
    if (root == NULL || !cJSON_IsObject(root)) {
        fprintf(stderr, PROG ": %s: not a JSON object\n", path);
        cJSON_Delete(root);
        return -1;
    }
    if (sbms_fault_scenario_check_keys(root, err, sizeof err) != 0) {
        fprintf(stderr, PROG ": %s: %s\n", path, err);
        cJSON_Delete(root);
        return -1;
    }
    it = cJSON_GetObjectItemCaseSensitive(root, "seed");
    if (it != NULL) {
        if (!cJSON_IsNumber(it) || !(it->valuedouble >= 0.0) || it->valuedouble > 9007199254740992.0
            || it->valuedouble != floor(it->valuedouble)) {
            fprintf(stderr, PROG ": %s: seed: must be a whole number in [0, 2^53]\n", path);
            cJSON_Delete(root);
            return -1;
        }
        *have_seed = 1;
        *seed = it->valuedouble;
    }
    tr = cJSON_GetObjectItemCaseSensitive(root, "transport");
    if (tr != NULL && !cJSON_IsObject(tr)) {
        fprintf(stderr, PROG ": %s: transport: must be an object {\"state\": ..., \"command\": ...}\n", path);
        cJSON_Delete(root);
        return -1;
    }
    cJSON_ArrayForEach(it, tr)
    {
        if (strcmp(it->string, "state") != 0 && strcmp(it->string, "command") != 0) {
            fprintf(stderr, PROG ": %s: transport.%s: unknown key (state, command)\n", path, it->string);
            cJSON_Delete(root);
            return -1;
        }
    }
    for (k = 0; k < DIRS; ++k) {
        const cJSON *net = tr != NULL ? cJSON_GetObjectItemCaseSensitive(tr, dirs[k]) : NULL;
        char where[32];
        memset(&cfg[k], 0, sizeof cfg[k]);
        if (net == NULL) {
            continue;
        }
        snprintf(where, sizeof where, "transport.%s", dirs[k]);
        if (sbms_fault_net_config_from_json(net, &cfg[k], where, err, sizeof err) != 0
            || sbms_fault_net_config_check(&cfg[k], err, sizeof err) != SBMS_FAULT_NET_OK) {
            fprintf(stderr, PROG ": %s: %s\n", path, err);
            cJSON_Delete(root);
            return -1;
        }
    }
    cJSON_Delete(root);
    return 0;
}

/* A regex that matches exactly the channel name (LCM subscribes by POSIX regex). */
static int exact_regex(const char *name, char *out, size_t size)
{
    size_t i, o = 0;
    for (i = 0; name[i] != '\0'; ++i) {
        const char c = name[i];
        const int plain = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_'
                          || c == '-';
        if (o + 3 >= size) {
            return -1;
        }
        if (!plain) {
            out[o++] = '\\';
        }
        out[o++] = c;
    }
    out[o] = '\0';
    return 0;
}

static void dir_json(int k, char *buf, size_t size)
{
    const sbms_fault_net_counters_t *c = sbms_fault_net_counters(&g_net[k]);
    const relay_dir_t *d = &g_dir[k];
    snprintf(buf, size,
             "\"%s\":{\"sent\":%llu,\"delivered\":%llu,\"dropped\":%llu,\"duplicated\":%llu,\"corrupted\":%llu,"
             "\"dropped_random\":%llu,\"dropped_burst\":%llu,\"dropped_stall\":%llu,\"dropped_overflow\":%llu,"
             "\"dropped_too_big\":%llu,\"delayed\":%llu,\"reordered\":%llu,\"stall_held\":%llu,"
             "\"in_flight\":%llu,\"in_flight_max\":%llu,\"mean_delay_us\":%.3f,\"received\":%lld,"
             "\"send_errors\":%lld,\"publish_errors\":%lld,\"late_us_max\":%lld,\"late_us_mean\":%.3f}",
             d->channel, (unsigned long long)c->sent, (unsigned long long)c->delivered,
             (unsigned long long)c->dropped_total, (unsigned long long)c->duplicated,
             (unsigned long long)c->corrupted, (unsigned long long)c->dropped[SBMS_FAULT_NET_DROP_RANDOM],
             (unsigned long long)c->dropped[SBMS_FAULT_NET_DROP_BURST],
             (unsigned long long)c->dropped[SBMS_FAULT_NET_DROP_STALL],
             (unsigned long long)c->dropped[SBMS_FAULT_NET_DROP_OVERFLOW],
             (unsigned long long)c->dropped[SBMS_FAULT_NET_DROP_TOO_BIG], (unsigned long long)c->delayed,
             (unsigned long long)c->reordered, (unsigned long long)c->stall_held,
             (unsigned long long)c->in_flight, (unsigned long long)c->in_flight_max,
             c->delivered > 0 ? (double)c->delay_sum_us / (double)c->delivered : 0.0, d->received,
             d->send_errors, d->publish_errors, d->late_max_us,
             d->late_n > 0 ? (double)d->late_sum_us / (double)d->late_n : 0.0);
}

int main(int argc, char **argv)
{
    static sbms_fault_net_config_t cfg[DIRS];
    const char *plant_url = NULL, *ctl_url = NULL, *prefix = "", *faults_path = NULL, *clock_s = "plant";
    double seed_opt = -1.0, poll_us = 100.0, drain_max = 64.0, duration_s = 0.0, seed = 1.0;
    int have_seed = 0, k, status = 0;
    long long wakeups = 0, lcm_errors = 0, backlog_wakeups = 0;
    lcm_t *lc_plant, *lc_ctl;
    struct sigaction sa;
    char rx[256];
    int64_t t_end_us;

    {
        const sbms_opt_t opts[] = {
            {"plant-url", SBMS_OPT_STRING, &plant_url, 0, 0, 0, 0, 0, NULL, NULL, NULL, NULL, "the plant's LCM URL (states from, commands to); required"},
            {"controller-url", SBMS_OPT_STRING, &ctl_url, 0, 0, 0, 0, 0, NULL, NULL, NULL, NULL, "the controller's LCM URL (commands from, states to); required"},
            {"prefix", SBMS_OPT_STRING, &prefix, 0, 0, 0, 0, 0, NULL, NULL, NULL, "none", "channel prefix (< 64 characters)"},
            {"faults", SBMS_OPT_STRING, &faults_path, 0, 0, 0, 0, 0, NULL, NULL, NULL, "perfect channels", "scenario file (JSON): its \"transport\" {state, command} and \"seed\""},
            {"seed", SBMS_OPT_NUMBER, &seed_opt, -1.0, 9007199254740992.0, 0, 1, 0, NULL, NULL, NULL, "the file's, else 1", "seed of the channels (-1: the file's)"},
            {"clock", SBMS_OPT_CHOICE, &clock_s, 0, 0, 0, 0, 0, NULL, "plant|relay", NULL, "plant", "t = 0 of the stall windows: the first state from the plant, or the relay's start"},
            {"poll-us", SBMS_OPT_NUMBER, &poll_us, 10.0, 10000.0, 0, 1, 0, NULL, NULL, "us", "100", "longest wait while a copy is queued"},
            {"drain-max", SBMS_OPT_NUMBER, &drain_max, 1.0, 4096.0, 0, 1, 0, NULL, NULL, "messages", "64", "messages handled per URL and copies delivered per direction per wake-up"},
            {"duration", SBMS_OPT_NUMBER, &duration_s, 0.0, 1e6, 0, 0, 0, NULL, NULL, "s", "0 (until a signal)", "stop after this wall time"},
        };
        const int r = sbms_cli_parse(PROG, "--plant-url URL --controller-url URL [options]", opts,
                                     (int)(sizeof opts / sizeof opts[0]), argc, argv);
        if (r != 0) {
            return r == 1 ? 0 : 2;
        }
    }
    if (plant_url == NULL || ctl_url == NULL) {
        fprintf(stderr, PROG ": --plant-url and --controller-url are required (see --help)\n");
        return 2;
    }
    if (strcmp(plant_url, ctl_url) == 0) {
        fprintf(stderr, PROG ": --controller-url: must differ from --plant-url (the relay would hear itself)\n");
        return 2;
    }
    if (strlen(prefix) >= 64) {
        fprintf(stderr, PROG ": --prefix: longer than 63 characters\n");
        return 2;
    }
    if (faults_path != NULL && load_faults(faults_path, cfg, &have_seed, &seed) != 0) {
        return 2;
    }
    if (seed_opt >= 0.0) {
        seed = seed_opt;
    }
    for (k = 0; k < DIRS; ++k) {
        /* the same per-direction seed derivation as sbms-sil --scenario */
        const uint64_t s = (uint64_t)seed ^ (UINT64_C(0x5851F42D4C957F2D) * (uint64_t)(k + 1));
        if (sbms_fault_net_init(&g_net[k], &cfg[k], s) != SBMS_FAULT_NET_OK) {
            fprintf(stderr, PROG ": bad channel config\n");
            return 2;
        }
    }

    lc_plant = lcm_create(plant_url);
    lc_ctl = lc_plant != NULL ? lcm_create(ctl_url) : NULL;
    if (lc_plant == NULL || lc_ctl == NULL) {
        fprintf(stderr, PROG ": cannot create LCM on %s\n", lc_plant == NULL ? plant_url : ctl_url);
        if (lc_plant != NULL) {
            lcm_destroy(lc_plant);
        }
        return 1;
    }
    g_dir[0].kind = "SBMS_STATE";
    g_dir[0].from = lc_plant;
    g_dir[0].to = lc_ctl;
    g_dir[1].kind = "SBMS_COMMAND";
    g_dir[1].from = lc_ctl;
    g_dir[1].to = lc_plant;
    for (k = 0; k < DIRS; ++k) {
        lcm_subscription_t *sub;
        snprintf(g_dir[k].channel, sizeof g_dir[k].channel, "%s%s", prefix, g_dir[k].kind);
        if (exact_regex(g_dir[k].channel, rx, sizeof rx) != 0
            || (sub = lcm_subscribe(g_dir[k].from, rx, on_message, &g_dir[k])) == NULL) {
            fprintf(stderr, PROG ": cannot subscribe %s\n", g_dir[k].channel);
            status = 1;
            goto out;
        }
        /* a deep LCM queue: the loop drains it in bounded steps, a burst must not be lost
           inside LCM before the channel's own fault model decides */
        (void)lcm_subscription_set_queue_capacity(sub, 10000);
    }

    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    if (sigaction(SIGINT, &sa, NULL) != 0 || sigaction(SIGTERM, &sa, NULL) != 0) {
        fprintf(stderr, PROG ": sigaction: %s\n", strerror(errno));
        status = 1;
        goto out;
    }

    g_t0_mono_us = mono_us();
    g_clock_started = strcmp(clock_s, "relay") == 0;
    t_end_us = duration_s > 0.0 ? g_t0_mono_us + (int64_t)llround(duration_s * 1e6) : INT64_MAX;
    fprintf(stderr, PROG ": ready (%s -> %s, %s%s%s)\n", plant_url, ctl_url, prefix,
            faults_path != NULL ? ", faults from " : "", faults_path != NULL ? faults_path : "");
    fflush(stderr);

    while (!g_stop) {
        struct pollfd pf[DIRS];
        struct timespec ts;
        int64_t wait_us = IDLE_WAIT_US, t = now_us(), due;
        int r;
        if (mono_us() >= t_end_us) {
            break;
        }
        for (k = 0; k < DIRS; ++k) {
            if (sbms_fault_net_next_due(&g_net[k], &due) == 1) {
                const int64_t until = due > t ? due - t : 0;
                const int64_t w = until < (int64_t)poll_us ? until : (int64_t)poll_us;
                wait_us = w < wait_us ? w : wait_us;
            }
        }
        pf[0].fd = lcm_get_fileno(lc_plant);
        pf[1].fd = lcm_get_fileno(lc_ctl);
        pf[0].events = pf[1].events = POLLIN;
        pf[0].revents = pf[1].revents = 0;
        ts.tv_sec = (time_t)(wait_us / 1000000);
        ts.tv_nsec = (long)(wait_us % 1000000) * 1000L;
        r = ppoll(pf, DIRS, &ts, NULL);
        if (r < 0 && errno != EINTR) {
            fprintf(stderr, PROG ": ppoll: %s\n", strerror(errno));
            status = 1;
            break;
        }
        wakeups++;
        /* receive: at most drain_max messages per URL */
        for (k = 0; k < DIRS && r > 0; ++k) {
            int n = 0;
            if ((pf[k].revents & POLLIN) == 0) {
                continue;
            }
            while (n < (int)drain_max) {
                const int h = lcm_handle_timeout(k == 0 ? lc_plant : lc_ctl, 0);
                if (h < 0) {
                    lcm_errors++;
                    break;
                }
                if (h == 0) {
                    break;
                }
                n++;
            }
            if (n == (int)drain_max) {
                backlog_wakeups++;
            }
        }
        /* deliver: at most drain_max due copies per direction */
        for (k = 0; k < DIRS; ++k) {
            if (deliver(k, (int)drain_max) == (int)drain_max) {
                backlog_wakeups++;
            }
        }
    }

    {
        char js[DIRS][1536];
        for (k = 0; k < DIRS; ++k) {
            dir_json(k, js[k], sizeof js[k]);
        }
        printf("{\"injector\":{%s,%s},\"relay\":{\"node\":\"" PROG "\",\"wall_s\":%.6f,\"wakeups\":%lld,"
               "\"backlog_wakeups\":%lld,\"lcm_errors\":%lld,\"poll_us\":%.0f,\"drain_max\":%.0f,"
               "\"seed\":%.0f,\"clock\":\"%s\",\"faults\":\"%s\"}}\n",
               js[0], js[1], (double)(mono_us() - g_t0_mono_us) * 1e-6, wakeups, backlog_wakeups, lcm_errors, poll_us, drain_max,
               seed, clock_s, faults_path != NULL ? faults_path : "");
        fflush(stdout);
    }
    if (lcm_errors > 0) {
        status = 1;
    }
out:
    lcm_destroy(lc_ctl);
    lcm_destroy(lc_plant);
    return status;
}
