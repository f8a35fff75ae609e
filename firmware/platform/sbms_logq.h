/**
 * @file sbms_logq.h
 * @brief A node's log lines through a fixed-size ring that a low-priority thread writes
 *        out: a real-time loop that logs never blocks on its stderr.
 *
 * Why a ring and a thread. A node's stderr is often a pipe (a supervisor, journald, a
 * terminal paused with Ctrl-S). When its reader stops draining, the pipe fills (64 KiB) and
 * a blocking write(2) stops the whole loop there: no commands, no telemetry, and the
 * watchdog inside the loop stopped with it. The loop therefore only copies each line into
 * a slot of the ring (a memcpy, no system call but a semaphore post) and a drain thread,
 * SCHED_OTHER whatever the loop runs at, writes the slots to the descriptor in order with
 * ordinary blocking writes; if the writes block, only that thread waits. When the ring is
 * full, a new line is not queued and counted as dropped (sbms_logq_dropped): the node
 * reports the count in its health message, its JSON summary and a line at exit.
 * The same scheme as the event services of mature flight software (cFS EVS, F Prime's
 * ActiveLogger): events are queued by the task that raises them, a lower-priority task
 * sends them on.
 *
 * Why not a non-blocking write from the loop: O_NONBLOCK is a flag of the open file
 * description, which an inherited stderr shares with its parent (the shell's terminal,
 * the supervisor's pipe): setting it would make the parent's own writes fail with EAGAIN.
 * Nothing here changes the descriptor's flags.
 *
 * One producer thread per queue (the node's loop thread: every line of a node is written
 * from it, LCM handlers included, which run inside lcm_handle); the drain thread is the
 * only consumer. The ring is lock-free between the two (head and tail with acquire/release
 * atomics); the producer never waits for the consumer.
 *
 * At exit sbms_logq_stop waits for the ring to empty for a bounded time; a reader that
 * never drains cannot hold the process: the drain thread is cancelled (it is blocked in
 * write, a cancellation point) and joined, and the lines not written count as dropped.
 *
 * Lines are at most SBMS_LOGQ_LINE_MAX bytes with their newline; a longer line is cut to
 * that (its newline kept) and counted as truncated. The drain thread blocks SIGPIPE (a
 * reader that went away makes its writes fail, counted in write_errors, instead of killing
 * the node) and every other signal (they go to the node's own threads).
 *
 * sbms_logq_file gives a stdio stream on the ring (line-buffered; GNU fopencookie), so
 * that fprintf and sbms_ratelog.h write into it unchanged. Host only (POSIX threads, a
 * POSIX semaphore). No allocation but the stream's, made once by sbms_logq_start.
 * The storage is the caller's (sbms_logq_t, about 17 KiB: a static object).
 *
 * Platform layer (firmware/platform/README.md). Cost in the loop: one memcpy of the line
 * and a sem_post per line, no system call that blocks. Errors: a full ring drops the line
 * (counted), a failed write counts in write_errors; init and start return -1 on a bad
 * argument or when the thread or the stream cannot be made.
 */
#ifndef SBMS_LOGQ_H
#define SBMS_LOGQ_H

#include <pthread.h>
#include <semaphore.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

/** Lines the ring holds at most (a power of two): its storage. */
#define SBMS_LOGQ_LINES 64
/** Bytes of one line, its newline included; longer lines are truncated. */
#define SBMS_LOGQ_LINE_MAX 256
/** The drain thread's name (/proc/PID/task/TID/comm). */
#define SBMS_LOGQ_THREAD_NAME "sbms-log"
/** Default bound of the drain at exit (ms), for sbms_logq_stop. */
#define SBMS_LOGQ_EXIT_MS 500

/** A log queue. Zeroed by sbms_logq_init; the fields are read-only to callers. */
typedef struct sbms_logq {
    int fd;                                          /**< where the drain thread writes */
    uint32_t cap;                                    /**< lines queued at most (1..SBMS_LOGQ_LINES) */
    char slot[SBMS_LOGQ_LINES][SBMS_LOGQ_LINE_MAX];  /**< queued lines */
    int slot_len[SBMS_LOGQ_LINES];                   /**< their lengths (bytes, newline included) */
    uint32_t head;                                   /**< lines queued (producer; atomic) */
    uint32_t tail;                                   /**< lines taken by the consumer (atomic) */
    char part[SBMS_LOGQ_LINE_MAX];                   /**< the producer's line so far (no newline yet) */
    int part_len;                                    /**< its bytes */
    int part_cut;                                    /**< 1 if it is being truncated */
    int64_t queued;                                  /**< lines queued, ever (producer) */
    int64_t dropped;                                 /**< lines not queued or not written at exit (producer) */
    int64_t truncated;                               /**< lines cut to SBMS_LOGQ_LINE_MAX (producer) */
    int64_t written;                                 /**< lines written out (consumer; read after stop) */
    int64_t write_errors;                            /**< lines whose write failed (consumer; read after stop) */
    int stop;                                        /**< 1: the drain thread ends once empty (atomic) */
    int running;                                     /**< 1 while the drain thread exists */
    int cancelled;                                   /**< 1 if stop had to cancel the drain thread */
    pthread_t thread;                                /**< the drain thread */
    sem_t wake;                                      /**< posted for each line queued */
    int sem_ok;                                      /**< 1 once wake is initialised */
    FILE *file;                                      /**< the stdio stream on the ring, or NULL */
    char file_buf[SBMS_LOGQ_LINE_MAX];               /**< its buffer */
} sbms_logq_t;

/**
 * Zeroes q for lines to fd (>= 0), at most `lines` queued (1..SBMS_LOGQ_LINES; 0: all of
 * them; the line being written by the drain thread holds its slot until written).
 * 0, or -1 on a bad argument or if the semaphore fails.
 */
int sbms_logq_init(sbms_logq_t *q, int fd, int lines);

/**
 * Queues bytes: each newline ends a line, which goes into the ring (or, the ring being
 * full, is counted as dropped); bytes after the last newline wait for the next call.
 * Never blocks. @return the number of lines dropped by this call (0: all queued).
 */
int sbms_logq_write(sbms_logq_t *q, const char *s, size_t n);

/** sbms_logq_write of the printf-formatted text (the caller adds the newline). Never blocks.
 *  @return lines dropped by this call, or -1 if formatting failed. */
int sbms_logq_printf(sbms_logq_t *q, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

/**
 * Consumer side without the thread (for tests and for a queue never started): copies the
 * oldest line (newline included, NUL-terminated, cut to len - 1) into buf and takes it out.
 * @return its length (bytes, without the NUL), 0 if the ring is empty, -1 on a bad argument.
 */
int sbms_logq_pop(sbms_logq_t *q, char *buf, int len);

/**
 * Starts the drain thread (SCHED_OTHER, 64 KiB stack, every signal blocked, named
 * SBMS_LOGQ_THREAD_NAME) and the stdio
 * stream (sbms_logq_file). 0, or -1 (nothing started).
 */
int sbms_logq_start(sbms_logq_t *q);

/** The stdio stream on the ring (line-buffered), or NULL before sbms_logq_start. */
FILE *sbms_logq_file(const sbms_logq_t *q);

/** Lines dropped so far (producer's thread). */
int64_t sbms_logq_dropped(const sbms_logq_t *q);

/**
 * At exit, from the producer's thread: flushes and closes the stream, ends a pending
 * line, waits at most timeout_ms (<= 0: SBMS_LOGQ_EXIT_MS) for the drain thread to write
 * the ring out, then ends it (cancelled if it is still blocked) and joins it. Lines not
 * written are added to the dropped count. Afterwards nothing more is queued (each line is
 * dropped). @return the lines that were still queued at the bound (0: all written).
 */
int64_t sbms_logq_stop(sbms_logq_t *q, int timeout_ms);

#endif /* SBMS_LOGQ_H */
