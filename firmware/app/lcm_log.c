/**
 * @file lcm_log.c
 * @brief sbms-lcm-log: records LCM traffic into an LCM event log, like lcm-logger, but
 *        without dropping messages when it falls behind for a while.
 *
 *   sbms-lcm-log [--lcm-url URL]... [--channel REGEX] [--queue N] FILE
 *
 * Up to four --lcm-url: the traffic of all of them goes into the one log (e.g. the SIL's
 * state/command port and its telemetry port).
 * Why not lcm-logger: a lockstep SIL exchanges tens of thousands of messages a second,
 * and lcm-logger (LCM 1.3) keeps LCM's default subscription queue of 30 messages, so a few
 * milliseconds without the CPU make it drop messages from the log. Here the subscription
 * queue holds --queue messages (default 1 000 000), events are written in the handler
 * with the LCM event-log API (lcm_eventlog_write_event, buffered stdio), one thread.
 * Timestamps are the receive times LCM reports (us since the epoch), as lcm-logger's.
 *
 * Stops on SIGINT/SIGTERM once 200 ms pass without a message (the socket and LCM's queue
 * are drained first; at most 10 s after the request), flushes, fsyncs and closes the file,
 * and prints one JSON line on stdout:
 *   {"events": written, "bytes": ..., "received": ..., "write_errors": ..., "complete": bool,
 *    "seq_missing": total, "seq": {"CHANNEL": {"type", "received", "first", "last",
 *    "missing", "reordered"}, ...}, "untracked_channels": ...}
 * "events" counts only events that reached the file: the writes are checked, and so are
 * every flush, the final fsync and fclose; after a failed one the events since the last
 * good flush count as lost. Messages of the sbms types (state_t, command_t, telemetry_t,
 * recognized by their LCM fingerprint) carry int64 seq right after utime: per channel
 * (at most 64 channels; further ones are counted in untracked_channels), a seq more than
 * one past the previous is a gap of the messages in between ("missing", e.g. kernel UDP
 * loss), a seq not above the previous is "reordered" (duplicate or late).
 *
 * Exit status 0 if the log is complete; 1 on an LCM or write failure (said on stderr),
 * or if any seq gap was seen; 2 for bad arguments.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <unistd.h>

#include "sbms_lcm_url.h"
#include <lcm/eventlog.h>
#include <lcm/lcm.h>

#include "sbms_command_t.h"
#include "sbms_state_t.h"
#include "sbms_telemetry_t.h"

/* channels whose seq is tracked; the table is fixed, so channel-name spam cannot grow it */
#define SEQ_CHANNELS 64
#define CHANNEL_MAX 64

static volatile sig_atomic_t g_stop = 0;

static void on_signal(int sig)
{
    (void)sig;
    g_stop = 1;
}

/* seq bookkeeping of one channel */
typedef struct {
    char channel[CHANNEL_MAX];
    const char *type;
    long long received, missing, reordered;
    int64_t first, last;
} seq_track_t;

typedef struct {
    lcm_eventlog_t *log;
    long long received;         /* messages handed to the log */
    long long buffered;         /* written into the stdio buffer without error */
    long long events;           /* known to have reached the file (a flush succeeded after them) */
    long long bytes;
    long long errors;           /* failed writes or flushes */
    int write_errno;            /* errno of the first failure */
    seq_track_t seq[SEQ_CHANNELS];
    int nseq;
    long long untracked_channels;
    long long seq_missing;
} logger_t;

/* Big-endian int64 at p (LCM's encoding). */
static int64_t be64(const uint8_t *p)
{
    uint64_t v = 0;
    int i;
    for (i = 0; i < 8; ++i) {
        v = (v << 8) | p[i];
    }
    return (int64_t)v;
}

/* Records the seq of a message of an sbms type: fingerprint (8), utime (8), seq (8). */
static void track_seq(logger_t *lg, const char *channel, const uint8_t *data, size_t len)
{
    const char *type = NULL;
    int64_t hash, seq;
    seq_track_t *t = NULL;
    int k;
    if (len < 24) {
        return;
    }
    hash = be64(data);
    if (hash == __sbms_state_t_get_hash()) {
        type = "state_t";
    } else if (hash == __sbms_command_t_get_hash()) {
        type = "command_t";
    } else if (hash == __sbms_telemetry_t_get_hash()) {
        type = "telemetry_t";
    } else {
        return;
    }
    seq = be64(data + 16);
    for (k = 0; k < lg->nseq; ++k) {
        if (strcmp(lg->seq[k].channel, channel) == 0) {
            t = &lg->seq[k];
            break;
        }
    }
    if (t == NULL) {
        if (lg->nseq >= SEQ_CHANNELS || strlen(channel) >= CHANNEL_MAX) {
            lg->untracked_channels++;
            return;
        }
        t = &lg->seq[lg->nseq++];
        strcpy(t->channel, channel);
        t->type = type;
        t->first = t->last = seq;
        t->received = 1;
        return;
    }
    t->received++;
    /* differences checked before they are formed: seq is any int64 from the wire */
    if (seq > t->last) {
        if (t->last >= 0 && seq - t->last > 1) {
            long long gap = (long long)(seq - t->last - 1);
            t->missing += gap;
            lg->seq_missing += gap;
        } else if (t->last < 0 && seq > t->last + 1) {
            t->missing++;       /* a jump from a negative seq: counted once */
            lg->seq_missing++;
        }
        t->last = seq;
    } else {
        t->reordered++;
    }
}

/* Flushes the log; on success every buffered event counts as written. */
static int flush_log(logger_t *lg)
{
    if (lg->errors != 0) {
        return -1;              /* a write failed: what the buffer held is not all there */
    }
    if (fflush(lg->log->f) != 0 || ferror(lg->log->f)) {
        if (lg->errors++ == 0) {
            lg->write_errno = errno;
        }
        return -1;
    }
    lg->events = lg->buffered;
    return 0;
}

static void on_message(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    logger_t *lg = (logger_t *)user;
    lcm_eventlog_event_t ev;
    memset(&ev, 0, sizeof ev);
    ev.timestamp = rbuf->recv_utime;
    ev.channellen = (int32_t)strlen(channel);
    ev.datalen = (int32_t)rbuf->data_size;
    ev.channel = (char *)(uintptr_t)channel;   /* the API takes non-const pointers; it only reads */
    ev.data = rbuf->data;
    lg->received++;
    track_seq(lg, channel, (const uint8_t *)rbuf->data, (size_t)rbuf->data_size);
    if (lg->errors != 0) {
        return;                 /* after a failure nothing more is trusted to arrive */
    }
    if (lcm_eventlog_write_event(lg->log, &ev) != 0 || ferror(lg->log->f)) {
        if (lg->errors++ == 0) {
            lg->write_errno = errno;
        }
        return;
    }
    lg->buffered++;
    lg->bytes += ev.datalen;
}

/* Flushes, fsyncs and closes the log (and frees LCM's handle); 0 iff all succeeded. */
static int close_log(logger_t *lg)
{
    FILE *f = lg->log->f;
    int rc = flush_log(lg);     /* fails too if an earlier write failed */
    if (rc == 0 && fsync(fileno(f)) != 0 && errno != EINVAL && errno != EROFS) {
        /* EINVAL/EROFS: a pipe or special file that cannot be synced; its write succeeded */
        if (lg->errors++ == 0) {
            lg->write_errno = errno;
        }
        lg->events = 0;         /* nothing known to be on the disk */
        rc = -1;
    }
    if (fclose(f) != 0 && rc == 0) {
        if (lg->errors++ == 0) {
            lg->write_errno = errno;
        }
        rc = -1;
    }
    free(lg->log);              /* lcm_eventlog_destroy would close f again */
    lg->log = NULL;
    return rc;
}

/* The summary line: counts, then the seq bookkeeping of each channel. */
static void print_summary(const logger_t *lg)
{
    int k;
    printf("{\"events\":%lld,\"bytes\":%lld,\"received\":%lld,\"write_errors\":%lld,"
           "\"complete\":%s,\"seq_missing\":%lld,\"untracked_channels\":%lld,\"seq\":{",
           lg->events, lg->bytes, lg->received, lg->errors,
           (lg->errors == 0 && lg->events == lg->received && lg->seq_missing == 0) ? "true" : "false",
           lg->seq_missing, lg->untracked_channels);
    for (k = 0; k < lg->nseq; ++k) {
        const seq_track_t *t = &lg->seq[k];
        const char *c;
        printf("%s\"", k > 0 ? "," : "");
        /* channel names are LCM's (printable); escape what JSON needs anyway */
        for (c = t->channel; *c != '\0'; ++c) {
            if (*c == '"' || *c == '\\') {
                printf("\\%c", *c);
            } else if ((unsigned char)*c < 0x20 || (unsigned char)*c >= 0x7f) {
                printf("\\u%04x", (unsigned char)*c);
            } else {
                putchar(*c);
            }
        }
        printf("\":{\"type\":\"%s\",\"received\":%lld,\"first\":%lld,\"last\":%lld,"
               "\"missing\":%lld,\"reordered\":%lld}", t->type, t->received, (long long)t->first,
               (long long)t->last, t->missing, t->reordered);
    }
    printf("}}\n");
    fflush(stdout);
}

#define MAX_URLS 4

int main(int argc, char **argv)
{
    static logger_t lg;
    struct sigaction sa;
    const char *urls[MAX_URLS], *regex = ".*", *path = NULL;
    long queue = 1000000;
    lcm_subscription_t *sub[MAX_URLS];
    lcm_t *lcm[MAX_URLS];
    struct pollfd pfd[MAX_URLS];
    int nurl = 0, i, k, status = 0, allow_network = 0;
    char err[320];
    double stop_s = -1.0;       /* CLOCK_MONOTONIC of the stop request (s), -1: none yet */

    for (i = 1; i < argc; ++i) {
        const char *a = argv[i];
        const char *v = (i + 1 < argc) ? argv[i + 1] : NULL;
        if (strcmp(a, "--lcm-url") == 0 && v != NULL && nurl < MAX_URLS) {
            urls[nurl++] = v;
            ++i;
        } else if (strcmp(a, "--allow-network") == 0) {
            allow_network = 1;
        } else if (strcmp(a, "--channel") == 0 && v != NULL) {
            regex = v;
            ++i;
        } else if (strcmp(a, "--queue") == 0 && v != NULL) {
            char *end;
            queue = strtol(v, &end, 10);
            if (*end != '\0' || queue < 1) {
                fprintf(stderr, "sbms-lcm-log: bad --queue '%s'\n", v);
                return 2;
            }
            ++i;
        } else if (a[0] != '-' && path == NULL) {
            path = a;
        } else {
            fprintf(stderr, "usage: sbms-lcm-log [--lcm-url URL]... [--allow-network] [--channel REGEX] [--queue N] FILE\n");
            return 2;
        }
    }
    if (path == NULL) {
        fprintf(stderr, "usage: sbms-lcm-log [--lcm-url URL] [--channel REGEX] [--queue N] FILE\n");
        return 2;
    }
    for (k = 0; k < (nurl > 0 ? nurl : 1); ++k) {
        if (sbms_lcm_url_check(nurl > 0 ? urls[k] : NULL, allow_network, err, sizeof err) != 0) {
            fprintf(stderr, "sbms-lcm-log: %s\n", err);
            return 2;
        }
    }

    lg.log = lcm_eventlog_create(path, "w");
    if (lg.log == NULL) {
        fprintf(stderr, "sbms-lcm-log: cannot write %s: %s\n", path, strerror(errno));
        return 1;
    }
    if (nurl == 0) {
        urls[nurl++] = NULL;                    /* LCM's default */
    }
    for (k = 0; k < nurl; ++k) {
        lcm[k] = lcm_create(urls[k]);
        sub[k] = lcm[k] != NULL ? lcm_subscribe(lcm[k], regex, on_message, &lg) : NULL;
        if (sub[k] == NULL || lcm_subscription_set_queue_capacity(sub[k], (int)queue) != 0) {
            fprintf(stderr, "sbms-lcm-log: cannot listen to '%s' on %s\n", regex,
                    urls[k] != NULL ? urls[k] : "(default)");
            /* every handle made so far released (lcm_destroy frees its subscriptions),
               the log file closed */
            for (i = 0; i <= k; ++i) {
                if (lcm[i] != NULL) {
                    lcm_destroy(lcm[i]);
                }
            }
            (void)close_log(&lg);
            return 1;
        }
        pfd[k].fd = lcm_get_fileno(lcm[k]);
        pfd[k].events = POLLIN;
    }

    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    fprintf(stderr, "sbms-lcm-log: ready (%s)\n", path);

    for (;;) {
        int r;
        struct timespec now;
        for (k = 0; k < nurl; ++k) {
            pfd[k].revents = 0;
        }
        if (g_stop && stop_s < 0.0) {
            clock_gettime(CLOCK_MONOTONIC, &now);
            stop_s = (double)now.tv_sec + 1e-9 * (double)now.tv_nsec;
        }
        if (g_stop) {
            clock_gettime(CLOCK_MONOTONIC, &now);
            if ((double)now.tv_sec + 1e-9 * (double)now.tv_nsec - stop_s > 10.0) {
                fprintf(stderr, "sbms-lcm-log: still receiving 10 s after the stop request; stopping\n");
                break;
            }
        }
        /* after a stop request: keep draining until 200 ms pass without a message (LCM's
         * receive thread may still be working through the socket buffer), then leave. The
         * signal itself interrupts poll (EINTR): that is not the end, only the start of
         * the drain */
        r = poll(pfd, (nfds_t)nurl, g_stop ? 200 : 100);
        if (r < 0) {
            if (errno == EINTR) {
                continue;
            }
            status = 1;
            break;
        }
        if (r > 0) {
            for (k = 0; k < nurl; ++k) {
                if ((pfd[k].revents & POLLIN) && lcm_handle(lcm[k]) != 0) {
                    status = 1;
                }
            }
            if (status != 0) {
                break;
            }
            continue;
        }
        if (g_stop) {
            break;
        }
        if (lg.errors == 0) {
            (void)flush_log(&lg);   /* idle: make what we have visible (checked) */
        }
    }
    for (k = 0; k < nurl; ++k) {
        lcm_unsubscribe(lcm[k], sub[k]);
        lcm_destroy(lcm[k]);
    }
    (void)close_log(&lg);
    print_summary(&lg);
    if (lg.errors != 0) {
        fprintf(stderr, "sbms-lcm-log: %s: write failed (%s): %lld of %lld events lost\n", path,
                strerror(lg.write_errno), lg.received - lg.events, lg.received);
    }
    if (lg.seq_missing != 0) {
        fprintf(stderr, "sbms-lcm-log: %lld messages missing (seq gaps, see \"seq\")\n", lg.seq_missing);
    }
    return (status != 0 || lg.errors != 0 || lg.seq_missing != 0) ? 1 : 0;
}
