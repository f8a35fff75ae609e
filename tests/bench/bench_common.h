/*
 * bench_common.h - the measurement method shared by sbms-bench (C99) and
 * pinocchio-bench (C++), so that both sides are timed the same way:
 *
 *   - BENCH_NPTS pseudo-random states (q within the joint limits, qd within the speed
 *     limits), generated from one seed by one generator, hence identical on both sides;
 *     the timed loop cycles through them, so no single point stays hot in the caches
 *     or the branch predictors;
 *   - each figure is warmed up, then timed in batches of `reps` evaluations with
 *     clock_gettime(CLOCK_MONOTONIC); reps is chosen so that one batch lasts about
 *     batch_ms; the figure is the median (with p10 and p90) over the batches of
 *     batch time / reps, in ns per evaluation;
 *   - every evaluation adds one of its outputs to a volatile sink, so the compiler can
 *     neither drop nor merge evaluations;
 *   - under valgrind --tool=callgrind, BENCH_COUNT runs `reps` evaluations between
 *     CALLGRIND_ZERO_STATS and CALLGRIND_DUMP_STATS_AT(label), so each dump holds the
 *     instruction count of exactly that loop (tests/bench/bench_report.py divides).
 *
 * Host-only test code: uses stdio, the clock and file-scope state (the sink).
 */
#ifndef SBMS_BENCH_COMMON_H
#define SBMS_BENCH_COMMON_H

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#ifdef __cplusplus
extern "C" {
#endif
#include "sbms/model.h"
#ifdef __cplusplus
}
#endif

#if defined(__has_include)
#if __has_include(<valgrind/callgrind.h>)
#include <valgrind/callgrind.h>
#define BENCH_HAVE_CALLGRIND 1
#endif
#endif
#ifndef BENCH_HAVE_CALLGRIND
#define BENCH_HAVE_CALLGRIND 0
#define CALLGRIND_ZERO_STATS
#define CALLGRIND_DUMP_STATS_AT(label) ((void)(label))
#endif

/* number of pre-generated states (a power of two: the loop index is masked) */
#define BENCH_NPTS 64
/* seed of the states; both programs use it, so they evaluate the same (q, qd) */
#define BENCH_SEED UINT64_C(0x5b3d0c1a2f4e6978)
/* upper bounds of the command-line settings */
#define BENCH_MAX_BATCHES 1000
#define BENCH_MAX_DOF 32

/* defaults: >= 30 batches as the method requires; ~2 ms per batch */
#define BENCH_DEFAULT_BATCHES 51
#define BENCH_DEFAULT_BATCH_MS 2.0

/* Every evaluation adds an output here. */
extern volatile double bench_sink;

/* ---- pseudo-random states ------------------------------------------------------------ */

/* splitmix64: a small generator with a fixed, portable sequence */
static inline uint64_t bench_rand_u64(uint64_t *state)
{
    uint64_t z = (*state += UINT64_C(0x9e3779b97f4a7c15));
    z = (z ^ (z >> 30)) * UINT64_C(0xbf58476d1ce4e5b9);
    z = (z ^ (z >> 27)) * UINT64_C(0x94d049bb133111eb);
    return z ^ (z >> 31);
}

/* uniform in [lo, hi) */
static inline double bench_rand_uniform(uint64_t *state, double lo, double hi)
{
    const double u = (double)(bench_rand_u64(state) >> 11) * (1.0 / 9007199254740992.0);
    return lo + (hi - lo) * u;
}

/* Joint ranges the states are drawn from: q in [q_lo, q_hi], qd in [-qd_hi, qd_hi]. */
typedef struct {
    int n;
    double q_lo[BENCH_MAX_DOF], q_hi[BENCH_MAX_DOF], qd_hi[BENCH_MAX_DOF];
} bench_ranges_t;

/* The states, row p = state p (n entries used). */
typedef struct {
    int n;
    double q[BENCH_NPTS][BENCH_MAX_DOF];   /* joint angles (rad) */
    double qd[BENCH_NPTS][BENCH_MAX_DOF];  /* joint rates (rad/s) */
} bench_points_t;

/* The ranges of a model: its limits where given (q clamped to [-pi, pi]), else
 * q in [-pi, pi] and qd in [-1, 1] rad/s. */
static inline void bench_ranges_from_model(bench_ranges_t *rg, const sbms_model_t *m)
{
    const double pi = 3.14159265358979323846;
    int j;
    rg->n = m->n;
    for (j = 0; j < m->n; ++j) {
        rg->q_lo[j] = -pi;
        rg->q_hi[j] = pi;
        rg->qd_hi[j] = 1.0;
        if (m->joint_limited[j]) {
            rg->q_lo[j] = fmax(-pi, (double)m->joint_q_min_rad[j]);
            rg->q_hi[j] = fmin(pi, (double)m->joint_q_max_rad[j]);
            rg->qd_hi[j] = fmin(10.0, (double)m->joint_qd_max_rad_s[j]);
        }
    }
}

/* Draws BENCH_NPTS states from BENCH_SEED, joint by joint within the ranges. */
static inline void bench_points_make(bench_points_t *pts, const bench_ranges_t *rg)
{
    uint64_t s = BENCH_SEED;
    int p, j;
    pts->n = rg->n;
    for (p = 0; p < BENCH_NPTS; ++p) {
        for (j = 0; j < rg->n; ++j) {
            pts->q[p][j] = bench_rand_uniform(&s, rg->q_lo[j], rg->q_hi[j]);
            pts->qd[p][j] = bench_rand_uniform(&s, -rg->qd_hi[j], rg->qd_hi[j]);
        }
    }
}

/* ---- timing ----------------------------------------------------------------------------- */

/* Settings of a run. */
typedef struct {
    int batches;        /* timed batches per figure (>= 30 for the reported median) */
    double batch_ns;    /* target duration of one batch (ns) */
    long count_reps;    /* evaluations per figure under callgrind (0: not counting) */
    double samples[BENCH_MAX_BATCHES]; /* scratch: ns per evaluation of each batch */
} bench_cfg_t;

/* One timed figure, in ns per evaluation. */
typedef struct {
    double p10_ns, median_ns, p90_ns, min_ns, max_ns;
    int batches;        /* batches timed */
    long reps;          /* evaluations per batch */
} bench_stats_t;

static inline double bench_now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static inline int bench_cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* quantile by linear interpolation between order statistics (numpy's default) */
static inline double bench_quantile(const double *sorted, int n, double p)
{
    const double h = p * (double)(n - 1);
    const int lo = (int)floor(h);
    const int hi = (lo + 1 < n) ? lo + 1 : lo;
    return sorted[lo] + (h - (double)lo) * (sorted[hi] - sorted[lo]);
}

/* Fills st from the per-batch samples (sorted in place). */
static inline void bench_stats_fill(bench_stats_t *st, double *samples, int batches, long reps)
{
    qsort(samples, (size_t)batches, sizeof samples[0], bench_cmp_double);
    st->p10_ns = bench_quantile(samples, batches, 0.10);
    st->median_ns = bench_quantile(samples, batches, 0.50);
    st->p90_ns = bench_quantile(samples, batches, 0.90);
    st->min_ns = samples[0];
    st->max_ns = samples[batches - 1];
    st->batches = batches;
    st->reps = reps;
}

/*
 * BENCH_TIME(st, cfg, IDX, body...): times `body`, which evaluates state IDX (an int the
 * macro declares and cycles through 0..BENCH_NPTS-1). Doubles the batch length until one
 * batch takes a tenth of the target (this is also the warm-up), scales it to the target,
 * times one untimed batch more, then cfg->batches timed ones.
 */
#define BENCH_TIME(st, cfg, IDX, ...)                                                       \
    do {                                                                                   \
        long bench_reps_ = BENCH_NPTS, bench_r_;                                            \
        double bench_t0_, bench_dt_;                                                        \
        int bench_b_, IDX = 0;                                                              \
        for (;;) {                                                                         \
            bench_t0_ = bench_now_ns();                                                     \
            for (bench_r_ = 0; bench_r_ < bench_reps_; ++bench_r_) {                        \
                __VA_ARGS__;                                                               \
                IDX = (IDX + 1) & (BENCH_NPTS - 1);                                         \
            }                                                                              \
            bench_dt_ = bench_now_ns() - bench_t0_;                                         \
            if (bench_dt_ >= 0.1 * (cfg)->batch_ns || bench_reps_ >= (1L << 28)) {          \
                break;                                                                     \
            }                                                                              \
            bench_reps_ *= 2;                                                               \
        }                                                                                  \
        bench_reps_ = (long)((double)bench_reps_ * (cfg)->batch_ns / (bench_dt_ + 1.0));    \
        bench_reps_ = (bench_reps_ / BENCH_NPTS + 1) * BENCH_NPTS;                          \
        for (bench_b_ = -1; bench_b_ < (cfg)->batches; ++bench_b_) {                        \
            bench_t0_ = bench_now_ns();                                                     \
            for (bench_r_ = 0; bench_r_ < bench_reps_; ++bench_r_) {                        \
                __VA_ARGS__;                                                               \
                IDX = (IDX + 1) & (BENCH_NPTS - 1);                                         \
            }                                                                              \
            bench_dt_ = bench_now_ns() - bench_t0_;                                         \
            if (bench_b_ >= 0) {                                                            \
                (cfg)->samples[bench_b_] = bench_dt_ / (double)bench_reps_;                 \
            }                                                                              \
        }                                                                                  \
        bench_stats_fill((st), (cfg)->samples, (cfg)->batches, bench_reps_);                \
    } while (0)

/*
 * BENCH_COUNT(cfg, label, IDX, body...): under callgrind, runs cfg->count_reps
 * evaluations of `body` (cycling IDX as above) after one warm-up pass over the states,
 * and dumps the instruction count of exactly those evaluations under `label`.
 */
#define BENCH_COUNT(cfg, label, IDX, ...)                                                   \
    do {                                                                                   \
        const char *bench_label_ = (label); /* formatted before the counted loop */         \
        long bench_r_;                                                                      \
        int IDX = 0;                                                                       \
        for (bench_r_ = 0; bench_r_ < BENCH_NPTS; ++bench_r_) {                             \
            __VA_ARGS__;                                                                   \
            IDX = (IDX + 1) & (BENCH_NPTS - 1);                                             \
        }                                                                                  \
        CALLGRIND_ZERO_STATS;                                                              \
        for (bench_r_ = 0; bench_r_ < (cfg)->count_reps; ++bench_r_) {                      \
            __VA_ARGS__;                                                                   \
            IDX = (IDX + 1) & (BENCH_NPTS - 1);                                             \
        }                                                                                  \
        CALLGRIND_DUMP_STATS_AT(bench_label_);                                             \
    } while (0)

/* ---- command line and output ---------------------------------------------------------- */

/* first "model name" line of /proc/cpuinfo, or "unknown" */
static inline void bench_cpu_name(char *out, size_t len)
{
    char line[256];
    FILE *f = fopen("/proc/cpuinfo", "r");
    snprintf(out, len, "unknown");
    if (f == NULL) {
        return;
    }
    while (fgets(line, sizeof line, f) != NULL) {
        if (strncmp(line, "model name", 10) == 0) {
            const char *v = strchr(line, ':');
            if (v != NULL) {
                size_t k;
                v += (v[1] == ' ') ? 2 : 1;
                snprintf(out, len, "%s", v);
                k = strlen(out);
                while (k > 0 && (out[k - 1] == '\n' || out[k - 1] == '\r')) {
                    out[--k] = '\0';
                }
            }
            break;
        }
    }
    fclose(f);
}

/* JSON text of s with '"' and '\' escaped (no control characters expected) */
static inline void bench_json_str(FILE *f, const char *s)
{
    fputc('"', f);
    for (; *s != '\0'; ++s) {
        if (*s == '"' || *s == '\\') {
            fputc('\\', f);
        }
        fputc((unsigned char)*s < 0x20 ? ' ' : *s, f);
    }
    fputc('"', f);
}

/* "key": {"what": ..., "median_ns": ..., ...} */
static inline void bench_json_figure(FILE *f, const char *key, const char *what,
                                     const bench_stats_t *st, int last)
{
    fprintf(f, "        ");
    bench_json_str(f, key);
    fprintf(f, ": {\"what\": ");
    bench_json_str(f, what);
    fprintf(f,
            ", \"median_ns\": %.2f, \"p10_ns\": %.2f, \"p90_ns\": %.2f, \"min_ns\": %.2f, "
            "\"max_ns\": %.2f, \"batches\": %d, \"reps_per_batch\": %ld}%s\n",
            st->median_ns, st->p10_ns, st->p90_ns, st->min_ns, st->max_ns, st->batches,
            st->reps, last ? "" : ",");
}

/* Markdown row: | model | n | figure | median | p10 | p90 | batches x reps | */
static inline void bench_md_row(FILE *f, const char *model, int n, const char *key,
                                const bench_stats_t *st)
{
    fprintf(f, "| %s | %d | %s | %.1f | %.1f | %.1f | %d x %ld |\n", model, n, key,
            st->median_ns, st->p10_ns, st->p90_ns, st->batches, st->reps);
}

static inline void bench_md_header(FILE *f)
{
    fprintf(f, "| model | n | figure | median ns | p10 ns | p90 ns | batches x reps |\n");
    fprintf(f, "| --- | ---: | --- | ---: | ---: | ---: | ---: |\n");
}

/*
 * Parses the options both programs share; returns the index of the first argument it
 * did not consume (the model files), or -1 after printing a message.
 *   --batches N     timed batches per figure (30..BENCH_MAX_BATCHES)
 *   --batch-ms X    target batch duration in ms
 *   --count N       callgrind mode: count N evaluations per figure instead of timing
 *   --out FILE      JSON output (*out_path)
 *   --quiet         no Markdown table on stdout (*quiet = 1)
 */
static inline int bench_parse_common(int argc, char **argv, bench_cfg_t *cfg,
                                     const char **out_path, int *quiet, const char *prog)
{
    int i;
    cfg->batches = BENCH_DEFAULT_BATCHES;
    cfg->batch_ns = BENCH_DEFAULT_BATCH_MS * 1e6;
    cfg->count_reps = 0;
    for (i = 1; i < argc; ++i) {
        const char *a = argv[i];
        const char *v = (i + 1 < argc) ? argv[i + 1] : NULL;
        if (strcmp(a, "--batches") == 0 && v != NULL) {
            cfg->batches = atoi(v);
            ++i;
        } else if (strcmp(a, "--batch-ms") == 0 && v != NULL) {
            cfg->batch_ns = atof(v) * 1e6;
            ++i;
        } else if (strcmp(a, "--count") == 0 && v != NULL) {
            cfg->count_reps = atol(v);
            ++i;
        } else if (strcmp(a, "--out") == 0 && v != NULL) {
            *out_path = v;
            ++i;
        } else if (strcmp(a, "--quiet") == 0) {
            *quiet = 1;
        } else if (a[0] == '-' && a[1] == '-') {
            fprintf(stderr, "%s: unknown option or missing value: %s\n", prog, a);
            return -1;
        } else {
            break;
        }
    }
    if (cfg->batches < 30 || cfg->batches > BENCH_MAX_BATCHES) {
        fprintf(stderr, "%s: --batches must be in 30..%d\n", prog, BENCH_MAX_BATCHES);
        return -1;
    }
    if (!(cfg->batch_ns >= 1e4 && cfg->batch_ns <= 1e9)) {
        fprintf(stderr, "%s: --batch-ms must be in 0.01..1000\n", prog);
        return -1;
    }
    if (cfg->count_reps < 0) {
        fprintf(stderr, "%s: --count must be >= 0\n", prog);
        return -1;
    }
    if (cfg->count_reps > 0 && !BENCH_HAVE_CALLGRIND) {
        fprintf(stderr, "%s: built without <valgrind/callgrind.h>; --count unavailable\n", prog);
        return -1;
    }
    return i;
}

#endif /* SBMS_BENCH_COMMON_H */
