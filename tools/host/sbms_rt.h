/**
 * @file sbms_rt.h
 * @brief Host-only: real-time scheduling of a node process (Linux).
 */
#ifndef SBMS_RT_H
#define SBMS_RT_H

/**
 * Asks for SCHED_FIFO at priority prio for the calling thread, and so for every thread it
 * creates afterwards (threads inherit the policy: call it before any library starts a
 * thread, e.g. before LCM subscribes), then locks the process's memory (mlockall).
 * Says on stderr, prefixed with who, when either is not permitted; never fails the caller.
 * @return "fifo" if SCHED_FIFO was set, "other" if not (a static string).
 */
const char *sbms_rt_sched_fifo(const char *who, int prio);

#endif /* SBMS_RT_H */
