/*
 * logq.c - a node's log lines through a fixed-size ring and a low-priority drain thread
 * (sbms_logq.h).
 */
#define _GNU_SOURCE 1   /* fopencookie */
#include "sbms_logq.h"

#include <errno.h>
#include <sched.h>
#include <signal.h>
#include <stdarg.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#define MASK ((uint32_t)(SBMS_LOGQ_LINES - 1))

#if (SBMS_LOGQ_LINES & (SBMS_LOGQ_LINES - 1)) != 0 || SBMS_LOGQ_LINES < 2
#error "SBMS_LOGQ_LINES must be a power of two"
#endif

#define LOAD(p) __atomic_load_n((p), __ATOMIC_ACQUIRE)
#define STORE(p, v) __atomic_store_n((p), (v), __ATOMIC_RELEASE)

int sbms_logq_init(sbms_logq_t *q, int fd, int lines)
{
    if (q == NULL || fd < 0 || lines < 0 || lines > SBMS_LOGQ_LINES) {
        return -1;
    }
    memset(q, 0, sizeof *q);
    q->fd = fd;
    q->cap = lines > 0 ? (uint32_t)lines : (uint32_t)SBMS_LOGQ_LINES;
    if (sem_init(&q->wake, 0, 0) != 0) {
        return -1;
    }
    q->sem_ok = 1;
    return 0;
}

/* the producer's line so far goes into the ring; 1 if it was dropped */
static int commit(sbms_logq_t *q)
{
    const uint32_t head = q->head;
    int len = q->part_len, dropped = 0;
    if (q->part_cut) {
        q->truncated++;
    }
    q->part[len++] = '\n';                 /* part_len <= SBMS_LOGQ_LINE_MAX - 1 */
    if (LOAD(&q->stop) || head - LOAD(&q->tail) >= q->cap) {
        q->dropped++;
        dropped = 1;
    } else {
        memcpy(q->slot[head & MASK], q->part, (size_t)len);
        q->slot_len[head & MASK] = len;
        STORE(&q->head, head + 1u);
        q->queued++;
        if (q->sem_ok) {
            (void)sem_post(&q->wake);      /* never blocks */
        }
    }
    q->part_len = 0;
    q->part_cut = 0;
    return dropped;
}

int sbms_logq_write(sbms_logq_t *q, const char *s, size_t n)
{
    size_t i;
    int dropped = 0;
    if (q == NULL || s == NULL) {
        return 0;
    }
    for (i = 0; i < n; ++i) {
        if (s[i] == '\n') {
            dropped += commit(q);
        } else if (q->part_len < SBMS_LOGQ_LINE_MAX - 1) {
            q->part[q->part_len++] = s[i];
        } else {
            q->part_cut = 1;
        }
    }
    return dropped;
}

int sbms_logq_printf(sbms_logq_t *q, const char *fmt, ...)
{
    char buf[2 * SBMS_LOGQ_LINE_MAX];
    va_list ap;
    int k;
    va_start(ap, fmt);
    k = vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    if (k < 0) {
        return -1;
    }
    if ((size_t)k >= sizeof buf) {
        /* longer than the buffer: what fits, and the line is marked as cut */
        const int r = sbms_logq_write(q, buf, sizeof buf - 1);
        if (q != NULL && q->part_len > 0) {
            q->part_cut = 1;
        }
        return r;
    }
    return sbms_logq_write(q, buf, (size_t)k);
}

int sbms_logq_pop(sbms_logq_t *q, char *buf, int len)
{
    uint32_t tail;
    int k;
    if (q == NULL || buf == NULL || len <= 0) {
        return -1;
    }
    tail = q->tail;
    if (tail == LOAD(&q->head)) {
        buf[0] = '\0';
        return 0;
    }
    k = q->slot_len[tail & MASK];
    if (k > len - 1) {
        k = len - 1;
    }
    memcpy(buf, q->slot[tail & MASK], (size_t)k);
    buf[k] = '\0';
    STORE(&q->tail, tail + 1u);
    return k;
}

/* writes the whole line (partial writes and EINTR continued); 0, or -1 */
static int write_line(int fd, const char *p, int len)
{
    while (len > 0) {
        const ssize_t w = write(fd, p, (size_t)len);
        if (w < 0) {
            if (errno == EINTR) {
                continue;
            }
            return -1;
        }
        p += w;
        len -= (int)w;
    }
    return 0;
}

static void *drain_main(void *arg)
{
    sbms_logq_t *q = (sbms_logq_t *)arg;
    for (;;) {
        const uint32_t tail = q->tail;
        if (tail == LOAD(&q->head)) {
            if (LOAD(&q->stop)) {
                break;
            }
            (void)sem_wait(&q->wake);      /* a cancellation point; EINTR: look again */
            continue;
        }
        if (write_line(q->fd, q->slot[tail & MASK], q->slot_len[tail & MASK]) == 0) {
            q->written++;
        } else {
            q->write_errors++;
        }
        STORE(&q->tail, tail + 1u);        /* the slot is free only once written */
    }
    return NULL;
}

static ssize_t cookie_write(void *cookie, const char *buf, size_t size)
{
    (void)sbms_logq_write((sbms_logq_t *)cookie, buf, size);
    return (ssize_t)size;                  /* taken: queued or counted as dropped */
}

int sbms_logq_start(sbms_logq_t *q)
{
    pthread_attr_t attr;
    struct sched_param sp;
    sigset_t all, old;
    cookie_io_functions_t io;
    int r;
    if (q == NULL || q->running || !q->sem_ok) {
        return -1;
    }
    memset(&io, 0, sizeof io);
    io.write = cookie_write;
    q->file = fopencookie(q, "w", io);
    if (q->file == NULL) {
        return -1;
    }
    (void)setvbuf(q->file, q->file_buf, _IOLBF, sizeof q->file_buf);

    /* SCHED_OTHER whatever the caller runs at (threads inherit SCHED_FIFO otherwise), a
       small stack (a write loop needs little; mlockall(MCL_FUTURE) locks all of it) */
    memset(&sp, 0, sizeof sp);
    if (pthread_attr_init(&attr) != 0) {
        fclose(q->file);
        q->file = NULL;
        return -1;
    }
    r = pthread_attr_setinheritsched(&attr, PTHREAD_EXPLICIT_SCHED);
    r = r == 0 ? pthread_attr_setschedpolicy(&attr, SCHED_OTHER) : r;
    r = r == 0 ? pthread_attr_setschedparam(&attr, &sp) : r;
    r = r == 0 ? pthread_attr_setstacksize(&attr, 64u * 1024u) : r;
    /* every signal blocked in the new thread: SIGPIPE makes its write fail instead of
       killing the process, and SIGINT/SIGTERM go to the node's own threads */
    (void)sigfillset(&all);
    if (r == 0 && pthread_sigmask(SIG_SETMASK, &all, &old) == 0) {
        r = pthread_create(&q->thread, &attr, drain_main, q);
        (void)pthread_sigmask(SIG_SETMASK, &old, NULL);
    } else if (r == 0) {
        r = -1;
    }
    (void)pthread_attr_destroy(&attr);
    if (r != 0) {
        fclose(q->file);
        q->file = NULL;
        return -1;
    }
    (void)pthread_setname_np(q->thread, SBMS_LOGQ_THREAD_NAME);   /* for ps, top, /proc */
    q->running = 1;
    return 0;
}

FILE *sbms_logq_file(const sbms_logq_t *q)
{
    return q != NULL ? q->file : NULL;
}

int64_t sbms_logq_dropped(const sbms_logq_t *q)
{
    return q != NULL ? q->dropped : 0;
}

static int64_t mono_ms(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (int64_t)t.tv_sec * 1000 + (int64_t)(t.tv_nsec / 1000000L);
}

int64_t sbms_logq_stop(sbms_logq_t *q, int timeout_ms)
{
    int64_t left;
    if (q == NULL) {
        return 0;
    }
    if (q->file != NULL) {
        (void)fclose(q->file);             /* flushes into the ring */
        q->file = NULL;
    }
    if (q->part_len > 0 || q->part_cut) {
        (void)commit(q);                   /* a last line without its newline */
    }
    STORE(&q->stop, 1);
    if (q->running) {
        const int64_t end = mono_ms() + (timeout_ms > 0 ? timeout_ms : SBMS_LOGQ_EXIT_MS);
        const struct timespec ms = {0, 1000000L};
        (void)sem_post(&q->wake);
        while (LOAD(&q->tail) != LOAD(&q->head) && mono_ms() < end) {
            (void)nanosleep(&ms, NULL);
        }
        if (LOAD(&q->tail) != LOAD(&q->head)) {
            /* blocked in write on a reader that does not drain: end it there */
            (void)pthread_cancel(q->thread);
            q->cancelled = 1;
        } else {
            (void)sem_post(&q->wake);
        }
        (void)pthread_join(q->thread, NULL);
        q->running = 0;
    }
    left = (int64_t)(uint32_t)(LOAD(&q->head) - LOAD(&q->tail));
    q->dropped += left;
    STORE(&q->tail, LOAD(&q->head));
    if (q->sem_ok) {
        (void)sem_destroy(&q->wake);
        q->sem_ok = 0;
    }
    return left;
}
