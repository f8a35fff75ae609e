/*
 * bench_core.c - sbms-bench: how long the firmware core takes per evaluation.
 *
 *   sbms-bench [--batches N] [--batch-ms X] [--count N] [--out FILE] [--quiet] MODEL.json...
 *
 * For each model, at BENCH_NPTS pseudo-random states (bench_common.h), times:
 *   eval    sbms_dyn_eval: kinematics + CRBA/Schur H*_q + Newton-Euler c*, zero momentum
 *   kin     sbms_kin_forward
 *   mass    sbms_dyn_mass (from precomputed kinematics)
 *   bias    sbms_dyn_bias, zero momentum (from precomputed kinematics and mass matrices)
 *   factor  sbms_dyn_factor (Cholesky of H*_q)
 *   jac     sbms_jac_ee (J and J*)
 * and writes the figures as JSON (--out) and a Markdown table on stdout. With --count N
 * (run under valgrind --tool=callgrind) it instead runs N evaluations of each figure and
 * dumps callgrind's counts under "<model>/<figure>", plus "<model>/loop", the same loop
 * with no call (the harness cost that bench_report.py subtracts).
 *
 * Exit status: 0 on success, 1 if a core call failed, 2 for bad arguments or a bad model.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sbms/dyn.h"
#include "sbms/jac.h"
#include "sbms/kin.h"
#include "sbms/model.h"
#include "sbms_model_json.h"

#include "bench_common.h"

#define PROG "sbms-bench"

#ifndef BENCH_CFLAGS
#define BENCH_CFLAGS "unknown"
#endif

#define MAX_MODELS 8
#define NFIG 6

volatile double bench_sink;

/* One model's inputs, precomputed stage outputs and results. */
typedef struct {
    sbms_model_t model;
    const char *path;
    bench_points_t pts;
    sbms_real q[BENCH_NPTS][SBMS_MAX_DOF];
    sbms_real qd[BENCH_NPTS][SBMS_MAX_DOF];
    sbms_kin_t kin[BENCH_NPTS];      /* inputs of mass, bias, jac */
    sbms_mass_t mass[BENCH_NPTS];    /* inputs of bias, factor, jac */
    bench_stats_t fig[NFIG];
} bench_model_t;

static const char *const fig_key[NFIG] = {"eval", "kin", "mass", "bias", "factor", "jac"};
static const char *const fig_what[NFIG] = {
    "sbms_dyn_eval: kinematics + CRBA/Schur H*_q + Newton-Euler c*, zero total momentum",
    "sbms_kin_forward",
    "sbms_dyn_mass: momentum matrices and H*_q from kinematics",
    "sbms_dyn_bias: c* at zero total momentum from kinematics and mass matrices",
    "sbms_dyn_factor: Cholesky factor of H*_q",
    "sbms_jac_ee: J and J* at the end effector",
};

static bench_model_t models[MAX_MODELS];

/* states as sbms_real, and every stage's inputs at every state */
static int prepare(bench_model_t *bm)
{
    bench_ranges_t rg;
    int p, j;
    bench_ranges_from_model(&rg, &bm->model);
    bench_points_make(&bm->pts, &rg);
    for (p = 0; p < BENCH_NPTS; ++p) {
        for (j = 0; j < bm->model.n; ++j) {
            bm->q[p][j] = (sbms_real)bm->pts.q[p][j];
            bm->qd[p][j] = (sbms_real)bm->pts.qd[p][j];
        }
        if (sbms_kin_forward(&bm->model, bm->q[p], &bm->kin[p]) != SBMS_OK
            || sbms_dyn_mass(&bm->model, &bm->kin[p], &bm->mass[p]) != SBMS_OK) {
            return -1;
        }
    }
    return 0;
}

/*
 * Times (cfg->count_reps == 0) or counts every figure of one model. `fail` collects the
 * status codes, so a failing call is noticed without a branch in the loop.
 */
static int run_model(bench_model_t *bm, bench_cfg_t *cfg)
{
    const sbms_model_t *m = &bm->model;
    const int last = m->n - 1;
    static sbms_dyn_ws_t ws;
    static sbms_kin_t kin;
    static sbms_mass_t mass;
    static sbms_bias_t bias;
    static sbms_jac_t jac;
    int fail = 0;
    char label[64];

    if (cfg->count_reps == 0) {
        BENCH_TIME(&bm->fig[0], cfg, i,
                   fail |= (int)sbms_dyn_eval(m, bm->q[i], bm->qd[i], NULL, &ws);
                   bench_sink += (double)(ws.bias.cstar[0] + ws.mass.Hstar[last][last]));
        BENCH_TIME(&bm->fig[1], cfg, i,
                   fail |= (int)sbms_kin_forward(m, bm->q[i], &kin);
                   bench_sink += (double)kin.p_b_ee[0]);
        BENCH_TIME(&bm->fig[2], cfg, i,
                   fail |= (int)sbms_dyn_mass(m, &bm->kin[i], &mass);
                   bench_sink += (double)mass.Hstar[last][last]);
        BENCH_TIME(&bm->fig[3], cfg, i,
                   fail |= (int)sbms_dyn_bias(m, &bm->kin[i], &bm->mass[i], bm->qd[i], NULL, &bias);
                   bench_sink += (double)bias.cstar[0]);
        BENCH_TIME(&bm->fig[4], cfg, i,
                   fail |= (int)sbms_dyn_factor(&bm->mass[i]);
                   bench_sink += (double)bm->mass[i].Hstar_L[last][last]);
        BENCH_TIME(&bm->fig[5], cfg, i,
                   fail |= (int)sbms_jac_ee(&bm->kin[i], &bm->mass[i], &jac);
                   bench_sink += (double)jac.Jstar[0][last]);
    } else {
#define LABEL(fig) (snprintf(label, sizeof label, "%.31s/%.24s", m->name, (fig)), label)
        BENCH_COUNT(cfg, LABEL("loop"), i, bench_sink += (double)bm->qd[i][last]);
        BENCH_COUNT(cfg, LABEL("eval"), i,
                    fail |= (int)sbms_dyn_eval(m, bm->q[i], bm->qd[i], NULL, &ws);
                    bench_sink += (double)(ws.bias.cstar[0] + ws.mass.Hstar[last][last]));
        BENCH_COUNT(cfg, LABEL("kin"), i,
                    fail |= (int)sbms_kin_forward(m, bm->q[i], &kin);
                    bench_sink += (double)kin.p_b_ee[0]);
        BENCH_COUNT(cfg, LABEL("mass"), i,
                    fail |= (int)sbms_dyn_mass(m, &bm->kin[i], &mass);
                    bench_sink += (double)mass.Hstar[last][last]);
        BENCH_COUNT(cfg, LABEL("bias"), i,
                    fail |= (int)sbms_dyn_bias(m, &bm->kin[i], &bm->mass[i], bm->qd[i], NULL, &bias);
                    bench_sink += (double)bias.cstar[0]);
        BENCH_COUNT(cfg, LABEL("factor"), i,
                    fail |= (int)sbms_dyn_factor(&bm->mass[i]);
                    bench_sink += (double)bm->mass[i].Hstar_L[last][last]);
        BENCH_COUNT(cfg, LABEL("jac"), i,
                    fail |= (int)sbms_jac_ee(&bm->kin[i], &bm->mass[i], &jac);
                    bench_sink += (double)jac.Jstar[0][last]);
#undef LABEL
    }
    return fail;
}

static int write_json(const char *path, const bench_cfg_t *cfg, int nmodels)
{
    char cpu[128];
    int k, f;
    FILE *out = fopen(path, "w");
    if (out == NULL) {
        perror(path);
        return -1;
    }
    bench_cpu_name(cpu, sizeof cpu);
    fprintf(out, "{\n  \"program\": \"sbms-bench\",\n  \"library\": \"sbms\",\n");
    fprintf(out, "  \"compiler\": ");
    bench_json_str(out, "gcc " __VERSION__);
    fprintf(out, ",\n  \"cflags\": ");
    bench_json_str(out, BENCH_CFLAGS);
    fprintf(out, ",\n  \"cpu\": ");
    bench_json_str(out, cpu);
    fprintf(out,
            ",\n  \"clock\": \"CLOCK_MONOTONIC\",\n  \"states\": %d,\n  \"seed\": %llu,\n"
            "  \"batches\": %d,\n  \"batch_ms\": %.3f,\n  \"models\": [\n",
            BENCH_NPTS, (unsigned long long)BENCH_SEED, cfg->batches, cfg->batch_ns * 1e-6);
    for (k = 0; k < nmodels; ++k) {
        fprintf(out, "    {\"name\": ");
        bench_json_str(out, models[k].model.name);
        fprintf(out, ", \"file\": ");
        bench_json_str(out, models[k].path);
        fprintf(out, ", \"n\": %d, \"figures\": {\n", models[k].model.n);
        for (f = 0; f < NFIG; ++f) {
            bench_json_figure(out, fig_key[f], fig_what[f], &models[k].fig[f], f == NFIG - 1);
        }
        fprintf(out, "    }}%s\n", k == nmodels - 1 ? "" : ",");
    }
    fprintf(out, "  ]\n}\n");
    if (fclose(out) != 0) {
        perror(path);
        return -1;
    }
    return 0;
}

static void usage(FILE *f)
{
    fprintf(f,
            "usage: " PROG " [--batches N] [--batch-ms X] [--count N] [--out FILE] [--quiet]"
            " MODEL.json...\n"
            "Times the sbms core (eval, kin, mass, bias, factor, jac) per model; median, p10\n"
            "and p90 ns per evaluation over N batches (default %d, at least 30) of about X ms\n"
            "(default %.1f). --count N: under callgrind, count N evaluations per figure.\n",
            BENCH_DEFAULT_BATCHES, BENCH_DEFAULT_BATCH_MS);
}

int main(int argc, char **argv)
{
    bench_cfg_t cfg;
    const char *out_path = NULL;
    int quiet = 0, first, nmodels, k, f, fail = 0;
    char err[256];

    if (argc > 1 && (strcmp(argv[1], "-h") == 0 || strcmp(argv[1], "--help") == 0)) {
        usage(stdout);
        return 0;
    }
    first = bench_parse_common(argc, argv, &cfg, &out_path, &quiet, PROG);
    if (first < 0 || first >= argc || argc - first > MAX_MODELS) {
        usage(stderr);
        return 2;
    }
    nmodels = argc - first;
    for (k = 0; k < nmodels; ++k) {
        models[k].path = argv[first + k];
        if (sbms_model_json_load(models[k].path, &models[k].model, err, sizeof err) != 0) {
            fprintf(stderr, PROG ": %s: %s\n", models[k].path, err);
            return 2;
        }
        if (prepare(&models[k]) != 0) {
            fprintf(stderr, PROG ": %s: the core failed at a benchmark state\n", models[k].path);
            return 1;
        }
    }

    for (k = 0; k < nmodels; ++k) {
        fail |= run_model(&models[k], &cfg);
    }
    if (fail != 0) {
        fprintf(stderr, PROG ": a core call failed during the benchmark\n");
        return 1;
    }
    if (cfg.count_reps > 0) {
        return 0;
    }

    if (!quiet) {
        printf("sbms core, ns per evaluation (%d batches, %d states, %s)\n\n", cfg.batches,
               BENCH_NPTS, BENCH_CFLAGS);
        bench_md_header(stdout);
        for (k = 0; k < nmodels; ++k) {
            for (f = 0; f < NFIG; ++f) {
                bench_md_row(stdout, models[k].model.name, models[k].model.n, fig_key[f],
                             &models[k].fig[f]);
            }
        }
        fflush(stdout);
    }
    if (out_path != NULL && write_json(out_path, &cfg, nmodels) != 0) {
        return 2;
    }
    return 0;
}
