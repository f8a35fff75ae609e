/**
 * @file rt.c
 * @brief Real-time scheduling of a node process (see sbms_rt.h).
 */
#include "sbms_rt.h"

#include <errno.h>
#include <sched.h>
#include <stdio.h>
#include <string.h>
#include <sys/mman.h>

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
