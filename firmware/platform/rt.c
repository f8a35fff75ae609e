/**
 * @file rt.c
 * @brief Real-time set-up of a node process (see sbms_rt.h).
 */
#define _GNU_SOURCE 1   /* cpu_set_t, sched_setaffinity */
#include "sbms_rt.h"

#include <errno.h>
#include <sched.h>
#include <stdio.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

const char *sbms_rt_sched_fifo(const char *who, int prio)
{
    struct sched_param sp;
    memset(&sp, 0, sizeof sp);
    sp.sched_priority = prio;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
        fprintf(stderr, "%s: SCHED_FIFO not permitted (%s); running with SCHED_OTHER\n", who, strerror(errno));
        return "other";
    }
    if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
        fprintf(stderr, "%s: mlockall failed (%s); memory not locked\n", who, strerror(errno));
    }
    return "fifo";
}

/* touches each page of a fixed-size stack array once; not inlined, so the array is a frame
 * of its own below the caller's (the pages stay mapped, and locked, after it returns) */
static void __attribute__((noinline)) prefault_stack(void)
{
    volatile unsigned char stack[SBMS_RT_STACK_PREFAULT_BYTES];
    long page = sysconf(_SC_PAGESIZE);
    size_t k;
    if (page <= 0) {
        page = 4096;
    }
    for (k = 0; k < sizeof stack; k += (size_t)page) {
        stack[k] = 0;
    }
    stack[sizeof stack - 1] = 0;
}

int sbms_rt_lock_memory(const char *who)
{
    int r = 0;
    if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
        fprintf(stderr, "%s: mlockall not permitted (%s); memory not locked\n", who, strerror(errno));
        r = -1;
    }
    prefault_stack();
    return r;
}

/* "0-1,4" from a set (CPUs below CPU_SETSIZE) */
static void cpu_list(const cpu_set_t *set, char *buf, int len)
{
    int c = 0, used = 0;
    if (buf == NULL || len <= 0) {
        return;
    }
    buf[0] = '\0';
    while (c < CPU_SETSIZE) {
        int e;
        if (!CPU_ISSET(c, set)) {
            ++c;
            continue;
        }
        e = c;
        while (e + 1 < CPU_SETSIZE && CPU_ISSET(e + 1, set)) {
            ++e;
        }
        {
            const int k = e > c ? snprintf(buf + used, (size_t)(len - used), "%s%d-%d", used ? "," : "", c, e)
                                : snprintf(buf + used, (size_t)(len - used), "%s%d", used ? "," : "", c);
            if (k < 0 || k >= len - used) {
                return;                          /* truncated: what fits */
            }
            used += k;
        }
        c = e + 1;
    }
}

int sbms_rt_cpu_allowed(int cpu, char *allowed, int len)
{
    cpu_set_t set;
    CPU_ZERO(&set);
    if (sched_getaffinity(0, sizeof set, &set) != 0) {
        if (allowed != NULL && len > 0) {
            snprintf(allowed, (size_t)len, "unknown: %s", strerror(errno));
        }
        return -1;
    }
    if (cpu >= 0 && cpu < CPU_SETSIZE && CPU_ISSET(cpu, &set)) {
        return 0;
    }
    cpu_list(&set, allowed, len);
    return -1;
}

int sbms_rt_set_affinity(const char *who, int cpu, int only)
{
    cpu_set_t set;
    if (cpu < 0 || cpu >= CPU_SETSIZE) {
        fprintf(stderr, "%s: CPU %d out of range\n", who, cpu);
        return -1;
    }
    CPU_ZERO(&set);
    if (only) {
        CPU_SET(cpu, &set);
    } else {
        if (sched_getaffinity(0, sizeof set, &set) != 0) {
            fprintf(stderr, "%s: sched_getaffinity: %s\n", who, strerror(errno));
            return -1;
        }
        CPU_CLR(cpu, &set);
        if (CPU_COUNT(&set) == 0) {
            return 1;
        }
    }
    if (sched_setaffinity(0, sizeof set, &set) != 0) {
        fprintf(stderr, "%s: sched_setaffinity (CPU %d%s): %s\n", who, cpu, only ? "" : " excluded",
                strerror(errno));
        return -1;
    }
    return 0;
}

static long long ts_ns(const struct timespec *t)
{
    return (long long)t->tv_sec * 1000000000LL + (long long)t->tv_nsec;
}

int sbms_rt_wait_until(const struct timespec *deadline, long spin_ns, struct timespec *woke)
{
    struct timespec wake = *deadline;
    int r;
    if (spin_ns > 0) {
        long long ns = ts_ns(deadline) - (long long)spin_ns;
        if (ns < 0) {
            ns = 0;
        }
        wake.tv_sec = (time_t)(ns / 1000000000LL);
        wake.tv_nsec = (long)(ns % 1000000000LL);
    }
    r = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &wake, NULL);
    clock_gettime(CLOCK_MONOTONIC, woke);
    if (r != 0) {
        return r;
    }
    if (spin_ns > 0) {
        const long long end = ts_ns(deadline);
        while (ts_ns(woke) < end) {
            clock_gettime(CLOCK_MONOTONIC, woke);
        }
    }
    return 0;
}
