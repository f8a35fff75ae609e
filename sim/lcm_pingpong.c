/**
 * @file lcm_pingpong.c
 * @brief sbms-lcm-pingpong: bare LCM round trips with the SIL's message sizes, the upper
 *        bound a lockstep SIL over the same transport can reach.
 *
 *   sbms-lcm-pingpong --role pong [--lcm-url URL] [--prefix P] [--timeout S]
 *   sbms-lcm-pingpong --role ping [--lcm-url URL] [--prefix P] [--count N] [--warmup N]
 *                     [--ping-bytes B] [--pong-bytes B] [--timeout S]
 *
 * ping publishes <prefix>PING (default: the encoded size of sbms.state_t) and waits for
 * the matching <prefix>PONG (default: the size of sbms.command_t); pong answers each PING
 * at once. The first 8 bytes carry the round-trip number; a PING whose 9th byte is 1 stops
 * the pong side. ping prints one JSON line: round trips, wall time, rate (1/s), round-trip
 * time p50/p99/max (us). Exit status 0; 1 on a timeout or LCM failure; 2 for bad arguments.
 */
#include <errno.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <lcm/lcm.h>

#include "sbms_command_t.h"
#include "sbms_state_t.h"

#include "controller_io.h"

#define MAX_BYTES 65000

static volatile sig_atomic_t g_stop = 0;

static void on_signal(int sig)
{
    (void)sig;
    g_stop = 1;
}

typedef struct {
    lcm_t *lcm;
    char ch_ping[96];
    char ch_pong[96];
    uint8_t out[MAX_BYTES];
    int out_len;
    int64_t got;         /* ping: number of the last pong received; pong: last ping */
    int stop;            /* pong: a stop request arrived */
    long long answered;  /* pong: pings answered */
} pp_t;

static int64_t get_i64(const void *data)
{
    int64_t v;
    memcpy(&v, data, sizeof v);
    return v;
}

static void on_ping(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    pp_t *pp = (pp_t *)user;
    (void)channel;
    if (rbuf->data_size < 9) {
        return;
    }
    pp->got = get_i64(rbuf->data);
    if (((const uint8_t *)rbuf->data)[8] == 1) {
        pp->stop = 1;
        return;
    }
    memcpy(pp->out, rbuf->data, 8);
    (void)lcm_publish(pp->lcm, pp->ch_pong, pp->out, (unsigned)pp->out_len);
    pp->answered++;
}

static void on_pong(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    pp_t *pp = (pp_t *)user;
    (void)channel;
    if (rbuf->data_size >= 8) {
        pp->got = get_i64(rbuf->data);
    }
}

static int parse_double(const char *s, double *out)
{
    char *end;
    errno = 0;
    *out = strtod(s, &end);
    return (errno == 0 && end != s && *end == '\0' && isfinite(*out)) ? 0 : -1;
}

/* waits up to timeout_ms for one message and handles it; 1 handled, 0 timeout, -1 error */
static int wait_one(lcm_t *lcm, int fd, int timeout_ms)
{
    struct pollfd pfd;
    int r;
    pfd.fd = fd;
    pfd.events = POLLIN;
    pfd.revents = 0;
    r = poll(&pfd, 1, timeout_ms);
    if (r < 0) {
        return errno == EINTR ? 0 : -1;
    }
    if (r == 0) {
        return 0;
    }
    return lcm_handle(lcm) == 0 ? 1 : -1;
}

int main(int argc, char **argv)
{
    static pp_t pp;
    static sbms_stats_t rtt;
    sbms_state_t st;
    sbms_command_t cmd;
    struct sigaction sa;
    const char *url = NULL, *prefix = "", *role = NULL;
    double count = 20000, warmup = 500, timeout_s = 5.0, ping_bytes, pong_bytes;
    int i, fd;

    memset(&st, 0, sizeof st);
    memset(&cmd, 0, sizeof cmd);
    ping_bytes = (double)sbms_state_t_encoded_size(&st);
    pong_bytes = (double)sbms_command_t_encoded_size(&cmd);
    for (i = 1; i < argc; ++i) {
        const char *a = argv[i];
        const char *v = (i + 1 < argc) ? argv[i + 1] : NULL;
        int bad = 0;
        if (v == NULL) {
            fprintf(stderr, "sbms-lcm-pingpong: %s needs a value (or is unknown)\n", a);
            return 2;
        }
        if (strcmp(a, "--role") == 0) {
            role = v;
            bad = strcmp(v, "ping") != 0 && strcmp(v, "pong") != 0;
        } else if (strcmp(a, "--lcm-url") == 0) {
            url = v;
        } else if (strcmp(a, "--prefix") == 0) {
            prefix = v;
        } else if (strcmp(a, "--count") == 0) {
            bad = parse_double(v, &count) != 0 || count < 1;
        } else if (strcmp(a, "--warmup") == 0) {
            bad = parse_double(v, &warmup) != 0 || warmup < 0;
        } else if (strcmp(a, "--timeout") == 0) {
            bad = parse_double(v, &timeout_s) != 0 || !(timeout_s > 0);
        } else if (strcmp(a, "--ping-bytes") == 0) {
            bad = parse_double(v, &ping_bytes) != 0 || ping_bytes < 9 || ping_bytes > MAX_BYTES;
        } else if (strcmp(a, "--pong-bytes") == 0) {
            bad = parse_double(v, &pong_bytes) != 0 || pong_bytes < 9 || pong_bytes > MAX_BYTES;
        } else {
            fprintf(stderr, "sbms-lcm-pingpong: unknown option %s\n", a);
            return 2;
        }
        if (bad) {
            fprintf(stderr, "sbms-lcm-pingpong: bad value for %s: '%s'\n", a, v);
            return 2;
        }
        ++i;
    }
    if (role == NULL) {
        fprintf(stderr, "usage: sbms-lcm-pingpong --role ping|pong [--lcm-url URL] [--prefix P]\n"
                        "         [--count N] [--warmup N] [--ping-bytes B] [--pong-bytes B] [--timeout S]\n");
        return 2;
    }

    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);

    pp.lcm = lcm_create(url);
    if (pp.lcm == NULL) {
        fprintf(stderr, "sbms-lcm-pingpong: cannot create LCM\n");
        return 1;
    }
    snprintf(pp.ch_ping, sizeof pp.ch_ping, "%sPING", prefix);
    snprintf(pp.ch_pong, sizeof pp.ch_pong, "%sPONG", prefix);
    fd = lcm_get_fileno(pp.lcm);
    pp.got = -1;

    if (strcmp(role, "pong") == 0) {
        double idle_ms = 0.0;
        pp.out_len = (int)pong_bytes;
        lcm_subscribe(pp.lcm, pp.ch_ping, on_ping, &pp);
        while (!g_stop && !pp.stop) {
            const int r = wait_one(pp.lcm, fd, 100);
            if (r < 0) {
                lcm_destroy(pp.lcm);
                return 1;
            }
            idle_ms = r > 0 ? 0.0 : idle_ms + 100.0;
            if (idle_ms > timeout_s * 1e3 * 10.0) {
                break;                          /* nobody is pinging */
            }
        }
        printf("{\"role\":\"pong\",\"answered\":%lld}\n", pp.answered);
        lcm_destroy(pp.lcm);
        return 0;
    } else {
        const long long total = (long long)warmup + (long long)count;
        double t_start = 0.0, t_end;
        long long k;
        char rj[160];
        pp.out_len = (int)ping_bytes;
        lcm_subscribe(pp.lcm, pp.ch_pong, on_pong, &pp);
        for (k = 0; k < total && !g_stop; ++k) {
            const double t0 = (double)sbms_ctlio_mono_us();
            double waited_ms = 0.0;
            if (k == (long long)warmup) {
                t_start = t0;
            }
            memcpy(pp.out, &k, 8);
            pp.out[8] = 0;
            if (lcm_publish(pp.lcm, pp.ch_ping, pp.out, (unsigned)pp.out_len) != 0) {
                lcm_destroy(pp.lcm);
                return 1;
            }
            /* the first pings may go out before the pong side listens: resend after 100 ms */
            while (pp.got != k && !g_stop) {
                const int r = wait_one(pp.lcm, fd, 100);
                if (r < 0) {
                    lcm_destroy(pp.lcm);
                    return 1;
                }
                if (r == 0) {
                    waited_ms += 100.0;
                    if (waited_ms > timeout_s * 1e3) {
                        fprintf(stderr, "sbms-lcm-pingpong: no pong for round trip %lld\n", k);
                        lcm_destroy(pp.lcm);
                        return 1;
                    }
                    (void)lcm_publish(pp.lcm, pp.ch_ping, pp.out, (unsigned)pp.out_len);
                }
            }
            if (k >= (long long)warmup) {
                sbms_stats_add(&rtt, (double)sbms_ctlio_mono_us() - t0);
            }
        }
        t_end = (double)sbms_ctlio_mono_us();
        pp.out[8] = 1;                           /* stop the pong side */
        (void)lcm_publish(pp.lcm, pp.ch_ping, pp.out, (unsigned)pp.out_len);
        (void)sbms_stats_json(&rtt, rj, sizeof rj);
        printf("{\"role\":\"ping\",\"round_trips\":%lld,\"ping_bytes\":%d,\"pong_bytes\":%d,"
               "\"wall_s\":%.6f,\"rate_hz\":%.1f,\"rtt_us\":%s}\n",
               (long long)rtt.count, (int)ping_bytes, (int)pong_bytes, (t_end - t_start) * 1e-6,
               rtt.count > 0 ? (double)rtt.count / ((t_end - t_start) * 1e-6) : 0.0, rj);
        lcm_destroy(pp.lcm);
        return g_stop ? 0 : 0;
    }
}
