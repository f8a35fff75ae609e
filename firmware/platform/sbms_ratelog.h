/**
 * @file sbms_ratelog.h
 * @brief Rate-limited error lines: at most one line per interval for each kind of
 *        repeated error, saying how many were suppressed since the last line.
 *
 * One sbms_ratelog_t per kind (caller-owned, zeroed or sbms_ratelog_init). A node calls
 * sbms_ratelog_line for every occurrence (or with the growth of a counter); the first
 * occurrence is written at once, further ones within the interval are only counted, and
 * the next line written appends "; N more suppressed since the last line". At exit,
 * sbms_ratelog_flush writes what is still suppressed, so no occurrence goes unmentioned.
 *
 * Host only (stdio). No allocation; O(1) plus the line's formatting.
 *
 * Platform layer (firmware/platform/README.md). Errors: sbms_ratelog_line and
 * sbms_ratelog_flush return whether a line was written (a write error of f is f's).
 */
#ifndef SBMS_RATELOG_H
#define SBMS_RATELOG_H

#include <stdint.h>
#include <stdio.h>

/** Default interval between two lines of one kind (us). */
#define SBMS_RATELOG_INTERVAL_US 1000000

/** The state of one kind of line. */
typedef struct {
    int64_t interval_us;     /**< least time between two lines (us); <= 0: the default */
    int64_t last_us;         /**< when the last line was written (caller's monotonic clock, us) */
    int written;             /**< 1 once a line was written */
    int64_t suppressed;      /**< occurrences since the last line that got no line */
    int64_t total;           /**< every occurrence */
    int64_t lines;           /**< lines written */
} sbms_ratelog_t;

/** Zeroes a kind with the given interval (us; <= 0: SBMS_RATELOG_INTERVAL_US). */
void sbms_ratelog_init(sbms_ratelog_t *r, int64_t interval_us);

/**
 * Counts `count` occurrences (> 0; 0 or less does nothing) at now_us (monotonic, us) and,
 * unless a line of this kind was written less than the interval ago, writes the line
 * formatted from fmt (printf; no newline) to f, followed by "; N more suppressed since
 * the last line" when N > 0, and a newline.
 * @return 1 if a line was written, 0 if the occurrences were only counted.
 */
int sbms_ratelog_line(sbms_ratelog_t *r, int64_t now_us, int64_t count, FILE *f, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 5, 6)))
#endif
    ;

/**
 * At exit: if occurrences are suppressed, writes "<what>: N more suppressed since the
 * last line" to f and clears them.
 * @return 1 if a line was written, else 0.
 */
int sbms_ratelog_flush(sbms_ratelog_t *r, FILE *f, const char *what);

#endif /* SBMS_RATELOG_H */
