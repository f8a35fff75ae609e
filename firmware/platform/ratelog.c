/*
 * ratelog.c - rate-limited error lines (sbms_ratelog.h).
 */
#include "sbms_ratelog.h"

#include <stdarg.h>
#include <string.h>

void sbms_ratelog_init(sbms_ratelog_t *r, int64_t interval_us)
{
    memset(r, 0, sizeof *r);
    r->interval_us = interval_us;
}

int sbms_ratelog_line(sbms_ratelog_t *r, int64_t now_us, int64_t count, FILE *f, const char *fmt, ...)
{
    const int64_t interval = r->interval_us > 0 ? r->interval_us : SBMS_RATELOG_INTERVAL_US;
    va_list ap;
    if (count <= 0) {
        return 0;
    }
    r->total += count;
    /* now_us - last_us: both monotonic microseconds, far below 2^62; a clock that went
       back (cannot happen with CLOCK_MONOTONIC) only delays the next line */
    if (r->written && now_us - r->last_us < interval) {
        r->suppressed += count;
        return 0;
    }
    va_start(ap, fmt);
    (void)vfprintf(f, fmt, ap);
    va_end(ap);
    if (r->suppressed > 0) {
        (void)fprintf(f, "; %lld more suppressed since the last line", (long long)r->suppressed);
    }
    (void)fputc('\n', f);
    (void)fflush(f);
    r->written = 1;
    r->last_us = now_us;
    r->suppressed = 0;
    r->lines++;
    return 1;
}

int sbms_ratelog_flush(sbms_ratelog_t *r, FILE *f, const char *what)
{
    if (r->suppressed <= 0) {
        return 0;
    }
    (void)fprintf(f, "%s: %lld more suppressed since the last line\n", what, (long long)r->suppressed);
    (void)fflush(f);
    r->suppressed = 0;
    r->lines++;
    return 1;
}
