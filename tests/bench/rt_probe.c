/**
 * @file rt_probe.c
 * @brief sbms-rt-probe: the machine's own timing limit, for `make bench-rt`.
 *
 *   sbms-rt-probe [--rate HZ] [--duration S] [--sched-fifo] [--fifo-prio P] [--cpu N]
 *                 [--spin-us US]
 *
 * A bare fixed-rate loop, as cyclictest measures one: the controller node's real-time
 * loop (firmware/app/controller_node.c, --mode realtime) with its work taken out. The
 * same set-up, from the same functions (sbms_rt.h): memory locked and 256 KiB of stack
 * pre-faulted, SCHED_FIFO where permitted (--sched-fifo), pinned to --cpu, and each
 * deadline waited for with sbms_rt_wait_until (clock_nanosleep TIMER_ABSTIME to
 * deadline - spin, then a busy wait); lateness = wake-up - deadline, a cycle more than
 * half a period late is an overrun, deadlines missed entirely are skipped. The timer slack
 * is 1 ns, as in the node.
 *
 * Prints one JSON line: the lateness (us) as the node's summary gives it (p50, p90, p99,
 * p999 from a log histogram of 1 % bins, the upper bin edge, capped by the max: the
 * node's estimator, so that both sides are read the same way), the exact order statistics
 * of the samples ("exact"), the same histogram ranges as the node's summary, overruns,
 * cycles skipped and what was applied. Exit status 2 for a bad option, 1 on an error.
 */
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <sys/prctl.h>

#include "sbms_cli.h"
#include "sbms_rt.h"

#define PROG "sbms-rt-probe"

/* the node's histogram (firmware/app/controller_io.c): bin k holds [LO R^k, LO R^(k+1)) */
#define BINS 2100
#define LO 0.01
#define LOG_R 0.00995033085316808

static volatile sig_atomic_t g_stop = 0;

static void on_signal(int sig)
{
    (void)sig;
    g_stop = 1;
}

static double ts_us(const struct timespec *t)
{
    return (double)t->tv_sec * 1e6 + (double)t->tv_nsec * 1e-3;
}

static void ts_add_ns(struct timespec *t, long long ns)
{
    long long total = (long long)t->tv_nsec + ns;
    t->tv_sec += (time_t)(total / 1000000000LL);
    t->tv_nsec = (long)(total % 1000000000LL);
}

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static long long bins[BINS];
static long long zeros;

static void hist_add(double v)
{
    int k;
    if (v <= LO) {
        zeros++;
        return;
    }
    k = (int)(log(v / LO) / LOG_R);
    bins[k < BINS ? k : BINS - 1]++;
}

/* as sbms_stats_quantile */
static double hist_quantile(long long count, double max, double p)
{
    long long rank = (long long)ceil(p * (double)count), seen = zeros;
    int k;
    if (count == 0) {
        return 0.0;
    }
    if (rank < 1) {
        rank = 1;
    }
    if (seen >= rank) {
        return 0.0;
    }
    for (k = 0; k < BINS; ++k) {
        seen += bins[k];
        if (seen >= rank) {
            const double upper = LO * exp((k + 1) * LOG_R);
            return upper < max ? upper : max;
        }
    }
    return max;
}

/* the exact order statistic of rank ceil(p n) (the same rank as the histogram's) */
static double exact_quantile(const double *sorted, long long n, double p)
{
    long long rank = (long long)ceil(p * (double)n);
    if (n == 0) {
        return 0.0;
    }
    if (rank < 1) {
        rank = 1;
    }
    return sorted[rank - 1];
}

int main(int argc, char **argv)
{
    static const double edges[] = {1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0};
    enum { NEDGES = (int)(sizeof edges / sizeof edges[0]) };
    long long hist[NEDGES + 1];
    double rate_hz = 1000.0, duration = 10.0, fifo_prio = 80.0, cpu = -1.0, spin_us = 0.0;
    int want_fifo = 0, j;
    const char *sched = "other", *mlock_state;
    struct sigaction sa;
    double *late;
    long long cap, n = 0, overruns = 0, skipped = 0;
    double sum = 0.0, max = 0.0, period_us, t_end_us;
    long long period_ns;
    long spin_ns;
    struct timespec next, woke;

    {
        const sbms_opt_t opts[] = {
            {"rate", SBMS_OPT_NUMBER, &rate_hz, 1.0, 1e5, 0, 0, 0, NULL, NULL, "Hz", "1000", "loop rate"},
            {"duration", SBMS_OPT_NUMBER, &duration, 0.0, 86400.0, 1, 0, 0, NULL, NULL, "s", "10", "how long to run"},
            {"sched-fifo", SBMS_OPT_FLAG, &want_fifo, 0, 0, 0, 0, 0, NULL, NULL, NULL, NULL, "SCHED_FIFO (and mlockall) where permitted"},
            {"fifo-prio", SBMS_OPT_NUMBER, &fifo_prio, 1.0, 99.0, 0, 1, 0, NULL, NULL, NULL, "80", "SCHED_FIFO priority"},
            {"cpu", SBMS_OPT_NUMBER, &cpu, 0.0, 1023.0, 0, 1, 0, NULL, NULL, NULL, "none", "run on this CPU alone"},
            {"spin-us", SBMS_OPT_NUMBER, &spin_us, 0.0, 1e5, 0, 0, 0, NULL, NULL, "us", "0", "busy-wait this long before each deadline (below the period)"},
        };
        const int r = sbms_cli_parse(PROG, "[options]", opts, (int)(sizeof opts / sizeof opts[0]), argc, argv);
        if (r != 0) {
            return r == 1 ? 0 : 2;
        }
    }
    period_ns = llround(1e9 / rate_hz);
    period_us = (double)period_ns * 1e-3;
    if (spin_us > 0.0 && spin_us >= period_us) {
        fprintf(stderr, PROG ": --spin-us: '%.6g' must be below the period (%.6g us)\n", spin_us, period_us);
        return 2;
    }
    if (cpu >= 0.0) {
        char allowed[128];
        if (sbms_rt_cpu_allowed((int)cpu, allowed, (int)sizeof allowed) != 0) {
            fprintf(stderr, PROG ": --cpu: '%d' is not a CPU this process may run on (allowed: %s)\n", (int)cpu, allowed);
            return 2;
        }
    }
    cap = (long long)ceil(duration * rate_hz) + 16;
    late = malloc((size_t)cap * sizeof *late);
    if (late == NULL) {
        fprintf(stderr, PROG ": out of memory for %lld samples\n", cap);
        return 1;
    }
    memset(late, 0, (size_t)cap * sizeof *late);    /* the pages are there before the loop */

    /* the node's order: policy, memory, CPU */
    if (want_fifo) {
        sched = sbms_rt_sched_fifo(PROG, (int)fifo_prio);
    }
    mlock_state = sbms_rt_lock_memory(PROG) == 0 ? "locked" : "failed";
    if (cpu >= 0.0 && sbms_rt_set_affinity(PROG, (int)cpu, 1) != 0) {
        free(late);
        return 1;
    }
    (void)prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);

    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);

    spin_ns = (long)llround(spin_us * 1e3);
    clock_gettime(CLOCK_MONOTONIC, &next);
    t_end_us = ts_us(&next) + duration * 1e6;
    ts_add_ns(&next, period_ns);
    while (!g_stop && n < cap && ts_us(&next) <= t_end_us) {
        double l;
        const int r = sbms_rt_wait_until(&next, spin_ns, &woke);
        if (r == EINTR) {
            continue;
        }
        if (r != 0) {
            fprintf(stderr, PROG ": clock_nanosleep: %s\n", strerror(r));
            free(late);
            return 1;
        }
        l = ts_us(&woke) - ts_us(&next);
        if (l < 0.0) {
            l = 0.0;
        }
        late[n++] = l;
        if (l > 0.5 * period_us) {
            overruns++;
        }
        ts_add_ns(&next, period_ns);
        clock_gettime(CLOCK_MONOTONIC, &woke);
        while (ts_us(&next) < ts_us(&woke)) {
            if (ts_us(&next) <= t_end_us) {
                skipped++;                       /* only deadlines of the run */
            }
            ts_add_ns(&next, period_ns);
        }
    }

    for (j = 0; j <= NEDGES; ++j) {
        hist[j] = 0;
    }
    for (j = 0; j < n; ++j) {
        sum += late[j];
        if (late[j] > max) {
            max = late[j];
        }
        hist_add(late[j]);
    }
    /* the ranges as the node's summary counts them: by the lower edge of each 1 % bin */
    {
        int i = 0, k;
        hist[0] = zeros;
        for (k = 0; k < BINS; ++k) {
            const double lower = LO * exp(k * LOG_R);
            while (i < NEDGES && lower >= edges[i]) {
                ++i;
            }
            hist[i] += bins[k];
        }
    }
    qsort(late, (size_t)n, sizeof *late, cmp_double);

    printf("{\"node\":\"" PROG "\",\"rate_hz\":%.17g,\"duration_s\":%.6g,\"sched\":\"%s\",\"mlock\":\"%s\","
           "\"stack_prefault_kib\":%d,\"cpu\":%d,\"spin_us\":%.6g,\"cycles\":%lld,"
           "\"lateness_us\":{\"p50\":%.4g,\"p90\":%.4g,\"p99\":%.4g,\"p999\":%.4g,\"max\":%.4g,\"mean\":%.4g,\"n\":%lld},"
           "\"exact\":{\"p50\":%.4g,\"p90\":%.4g,\"p99\":%.4g,\"p999\":%.4g,\"max\":%.4g},"
           "\"lateness_hist_us\":{\"edges_us\":[",
           rate_hz, duration, sched, mlock_state, SBMS_RT_STACK_PREFAULT_BYTES / 1024, (int)cpu, spin_us, n,
           hist_quantile(n, max, 0.5), hist_quantile(n, max, 0.9), hist_quantile(n, max, 0.99),
           hist_quantile(n, max, 0.999), max, n > 0 ? sum / (double)n : 0.0, n,
           exact_quantile(late, n, 0.5), exact_quantile(late, n, 0.9), exact_quantile(late, n, 0.99),
           exact_quantile(late, n, 0.999), max);
    for (j = 0; j < NEDGES; ++j) {
        printf("%s%.6g", j ? "," : "", edges[j]);
    }
    printf("],\"counts\":[");
    for (j = 0; j <= NEDGES; ++j) {
        printf("%s%lld", j ? "," : "", hist[j]);
    }
    printf("]},\"overruns\":%lld,\"cycles_skipped\":%lld}\n", overruns, skipped);
    free(late);
    return fflush(stdout) == 0 ? 0 : 1;
}
