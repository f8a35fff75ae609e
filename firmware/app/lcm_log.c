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
 * Stops on SIGINT/SIGTERM once 200 ms pass without a message, flushes, prints one JSON
 * line (events, bytes) on stdout; exit status 0, 1 on an LCM or write failure, 2 for bad
 * arguments.
 */
#include <errno.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <lcm/eventlog.h>
#include <lcm/lcm.h>

static volatile sig_atomic_t g_stop = 0;

static void on_signal(int sig)
{
    (void)sig;
    g_stop = 1;
}

typedef struct {
    lcm_eventlog_t *log;
    long long events;
    long long bytes;
    long long errors;
} logger_t;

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
    if (lcm_eventlog_write_event(lg->log, &ev) != 0) {
        lg->errors++;
        return;
    }
    lg->events++;
    lg->bytes += ev.datalen;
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
    int nurl = 0, i, k, status = 0;

    for (i = 1; i < argc; ++i) {
        const char *a = argv[i];
        const char *v = (i + 1 < argc) ? argv[i + 1] : NULL;
        if (strcmp(a, "--lcm-url") == 0 && v != NULL && nurl < MAX_URLS) {
            urls[nurl++] = v;
            ++i;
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
            fprintf(stderr, "usage: sbms-lcm-log [--lcm-url URL]... [--channel REGEX] [--queue N] FILE\n");
            return 2;
        }
    }
    if (path == NULL) {
        fprintf(stderr, "usage: sbms-lcm-log [--lcm-url URL] [--channel REGEX] [--queue N] FILE\n");
        return 2;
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
        for (k = 0; k < nurl; ++k) {
            pfd[k].revents = 0;
        }
        /* after a stop request: keep draining until 200 ms pass without a message (LCM's
         * receive thread may still be working through the socket buffer), then leave */
        r = poll(pfd, (nfds_t)nurl, g_stop ? 200 : 100);
        if (r < 0 && errno != EINTR) {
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
        fflush(lg.log->f);       /* idle: make what we have visible */
    }
    printf("{\"events\":%lld,\"bytes\":%lld,\"write_errors\":%lld}\n", lg.events, lg.bytes, lg.errors);
    for (k = 0; k < nurl; ++k) {
        lcm_unsubscribe(lcm[k], sub[k]);
        lcm_destroy(lcm[k]);
    }
    lcm_eventlog_destroy(lg.log);
    return (status != 0 || lg.errors != 0) ? 1 : 0;
}
