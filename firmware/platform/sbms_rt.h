/**
 * @file sbms_rt.h
 * @brief Host-only: real-time set-up of a node process (Linux): scheduling policy, locked
 *        and pre-faulted memory, CPU pinning, and the wait for an absolute deadline.
 *
 * Platform layer (firmware/platform/README.md): Linux scheduling, mlockall, affinity and
 * clock_nanosleep, for the nodes' start-up and their loop's wait. Cost: the set-up calls
 * are system calls made once before the loop; sbms_rt_wait_until is one
 * clock_nanosleep(TIMER_ABSTIME) plus at most spin_ns of polling. Errors: a set-up that the
 * system refuses (no CAP_SYS_NICE, an RLIMIT_MEMLOCK too small, a CPU outside the mask) is
 * reported on stderr and returned, never fatal here: the node decides.
 */
#ifndef SBMS_RT_H
#define SBMS_RT_H

#include <time.h>

/** Bytes of stack that sbms_rt_lock_memory touches once (256 KiB). */
#define SBMS_RT_STACK_PREFAULT_BYTES (256 * 1024)

/**
 * Asks for SCHED_FIFO at priority prio for the calling thread, and so for every thread it
 * creates afterwards (threads inherit the policy: call it before any library starts a
 * thread, e.g. before LCM subscribes), then locks the process's memory (mlockall).
 * Says on stderr, prefixed with who, when either is not permitted; never fails the caller.
 * @return "fifo" if SCHED_FIFO was set, "other" if not (a static string).
 */
const char *sbms_rt_sched_fifo(const char *who, int prio);

/**
 * Locks every page of the process, present and future (mlockall MCL_CURRENT|MCL_FUTURE),
 * then touches SBMS_RT_STACK_PREFAULT_BYTES of the calling thread's stack once, so that
 * the loop never takes a page fault on its stack or its data. Says on stderr, prefixed
 * with who, when the lock is not permitted (the stack is pre-faulted all the same).
 * @return 0 if the memory is locked; -1 if not.
 */
int sbms_rt_lock_memory(const char *who);

/**
 * Checks that cpu is one the calling thread may run on now (its affinity mask).
 * @return 0; -1 if not (then allowed, if not NULL, holds the allowed list, e.g. "0-1").
 */
int sbms_rt_cpu_allowed(int cpu, char *allowed, int len);

/**
 * Sets the calling thread's affinity (threads it creates afterwards inherit it): with
 * only = 1 to cpu alone; with only = 0 to every CPU it may run on now except cpu (left
 * unchanged, returning 1, when cpu is the only one).
 * @return 0 on success; 1 nothing to change (only = 0 and no other CPU); -1 on an error
 *         (message on stderr, prefixed with who).
 */
int sbms_rt_set_affinity(const char *who, int cpu, int only);

/**
 * Waits for an absolute deadline on CLOCK_MONOTONIC: clock_nanosleep(TIMER_ABSTIME) to
 * deadline - spin_ns, then (spin_ns > 0) a busy wait on clock_gettime until the deadline.
 * *woke is the CLOCK_MONOTONIC time at return (>= deadline unless interrupted).
 * @return 0; EINTR if a signal interrupted the sleep (*woke set, before the deadline); or
 *         another clock_nanosleep error number.
 */
int sbms_rt_wait_until(const struct timespec *deadline, long spin_ns, struct timespec *woke);

#endif /* SBMS_RT_H */
