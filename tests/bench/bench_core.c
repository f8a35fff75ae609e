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
 *   ctrl    sbms_ctrl_step: the whole law (H*, c*, tau, saturation), zero momentum
 *   plant   sbms_plant_step: one RK4 step of the simulated plant (four articulated-body
 *           evaluations), zero torque, from the first state with its zero-momentum twist
 * and writes the figures as JSON (--out) and a Markdown table on stdout. With --count N
 * (run under valgrind --tool=callgrind) it instead runs N evaluations of each figure and
 * dumps callgrind's counts under "<model>/<figure>", plus "<model>/loop", the same loop
 * with no call (the harness cost that bench_report.py subtracts).
 *
 * --curve N: instead of model files, BENCH_CURVE_MAX random models (n = 1..12, drawn
 * from BENCH_SEED: masses, principal moments obeying the triangle inequality in random
 * principal axes, random unit joint axes and offsets), named "rand01".."rand12", counted
 * under callgrind (N evaluations each) for eval, mass, bias and plant: the cost versus n.
 *
 * Exit status: 0 on success, 1 if a core call failed, 2 for bad arguments or a bad model.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sbms/ctrl.h"
#include "sbms/dyn.h"
#include "sbms/jac.h"
#include "sbms/kin.h"
#include "sbms/model.h"
#include "sbms_model_json.h"

#include "bench_common.h"
#include "plant.h"

#define PROG "sbms-bench"

#ifndef BENCH_CFLAGS
#define BENCH_CFLAGS "unknown"
#endif

#define MAX_MODELS 12
#define NFIG 8
#define BENCH_CURVE_MAX 12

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
    sbms_real q_d[BENCH_NPTS][SBMS_MAX_DOF];   /* reference of the law: the next state's q, qd */
    sbms_real qd_d[BENCH_NPTS][SBMS_MAX_DOF];
    sbms_real qdd_d[BENCH_NPTS][SBMS_MAX_DOF];
    sbms_ctrl_gains_t gains;
    sbms_plant_t plant;
    bench_stats_t fig[NFIG];
} bench_model_t;

static const char *const fig_key[NFIG] = {"eval", "kin", "mass", "bias", "factor", "jac", "ctrl", "plant"};
static const char *const fig_what[NFIG] = {
    "sbms_dyn_eval: kinematics + CRBA/Schur H*_q + Newton-Euler c*, zero total momentum",
    "sbms_kin_forward",
    "sbms_dyn_mass: momentum matrices and H*_q from kinematics",
    "sbms_dyn_bias: c* at zero total momentum from kinematics and mass matrices",
    "sbms_dyn_factor: Cholesky factor of H*_q",
    "sbms_jac_ee: J and J* at the end effector",
    "sbms_ctrl_step: the whole law (H*_q, c*, tau, saturation), zero total momentum",
    "sbms_plant_step: one RK4 step of the simulated plant (4 articulated-body evaluations)",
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
    for (p = 0; p < BENCH_NPTS; ++p) {
        const int next = (p + 1) & (BENCH_NPTS - 1);
        for (j = 0; j < bm->model.n; ++j) {
            bm->q_d[p][j] = bm->q[next][j];
            bm->qd_d[p][j] = bm->qd[next][j];
            bm->qdd_d[p][j] = bm->qd[next][j] - bm->qd[p][j];
        }
    }
    if (sbms_ctrl_gains_default(&bm->gains, &bm->model, 10.0, 100.0) != SBMS_OK) {
        return -1;
    }
    {
        sbms_plant_state_t st;
        double q[SBMS_MAX_DOF], qd[SBMS_MAX_DOF], twist[6];
        sbms_plant_state_rest(&st);
        for (j = 0; j < bm->model.n; ++j) {
            q[j] = bm->pts.q[0][j];
            qd[j] = bm->pts.qd[0][j];
            st.q[j] = q[j];
            st.qd[j] = qd[j];
        }
        if (sbms_plant_init(&bm->plant, &bm->model, NULL) != SBMS_OK
            || sbms_plant_zero_momentum_twist(&bm->plant.params, q, qd, twist) != SBMS_OK) {
            return -1;
        }
        for (j = 0; j < 3; ++j) {
            st.v_b[j] = twist[j];
            st.w_b[j] = twist[3 + j];
        }
        if (sbms_plant_set_state(&bm->plant, &st) != SBMS_OK) {
            return -1;
        }
    }
    return 0;
}

/* Random model number n (1..BENCH_CURVE_MAX): parameters drawn from BENCH_SEED + n. */
static int random_model(sbms_model_t *m, int n)
{
    uint64_t s = BENCH_SEED + (uint64_t)n;
    int i, j, k;
    memset(m, 0, sizeof *m);
    snprintf(m->name, sizeof m->name, "rand%02d", n);
    m->n = n;
    for (i = 0; i <= n; ++i) {
        double mi = (i == 0) ? bench_rand_uniform(&s, 50.0, 200.0) : bench_rand_uniform(&s, 0.5, 20.0);
        double d[3], Q[9], ax[3], ang, c, sn, t, nrm;
        /* principal moments with the triangle inequality, about random principal axes */
        d[0] = bench_rand_uniform(&s, 0.5, 1.0);
        d[1] = bench_rand_uniform(&s, 0.5, 1.0);
        d[2] = bench_rand_uniform(&s, 0.5, 1.0);
        for (k = 0; k < 3; ++k) {
            ax[k] = bench_rand_uniform(&s, -1.0, 1.0);
        }
        nrm = sqrt(ax[0] * ax[0] + ax[1] * ax[1] + ax[2] * ax[2]) + 1e-3;
        ang = bench_rand_uniform(&s, -3.0, 3.0);
        c = cos(ang);
        sn = sin(ang);
        t = 1.0 - c;
        for (k = 0; k < 3; ++k) {
            ax[k] /= nrm;
        }
        Q[0] = c + t * ax[0] * ax[0];
        Q[1] = t * ax[0] * ax[1] - sn * ax[2];
        Q[2] = t * ax[0] * ax[2] + sn * ax[1];
        Q[3] = t * ax[0] * ax[1] + sn * ax[2];
        Q[4] = c + t * ax[1] * ax[1];
        Q[5] = t * ax[1] * ax[2] - sn * ax[0];
        Q[6] = t * ax[0] * ax[2] - sn * ax[1];
        Q[7] = t * ax[1] * ax[2] + sn * ax[0];
        Q[8] = c + t * ax[2] * ax[2];
        m->body_mass[i] = (sbms_real)mi;
        for (j = 0; j < 3; ++j) {
            for (k = 0; k < 3; ++k) {
                double v = 0.0;
                int l;
                for (l = 0; l < 3; ++l) {
                    v += Q[3 * j + l] * (0.1 * mi) * d[l] * Q[3 * k + l];
                }
                m->body_inertia[i][3 * j + k] = (sbms_real)v;
            }
        }
        /* exact symmetry */
        m->body_inertia[i][3] = m->body_inertia[i][1];
        m->body_inertia[i][6] = m->body_inertia[i][2];
        m->body_inertia[i][7] = m->body_inertia[i][5];
        for (k = 0; k < 3; ++k) {
            m->body_a[i][k] = (i == 0) ? 0.0 : (sbms_real)bench_rand_uniform(&s, -0.3, 0.3);
            m->body_b[i][k] = (sbms_real)bench_rand_uniform(&s, -0.3, 0.3);
        }
        if (i < n) {
            for (k = 0; k < 3; ++k) {
                m->joint_axis[i][k] = (sbms_real)bench_rand_uniform(&s, -1.0, 1.0);
            }
            m->joint_axis[i][2] += (sbms_real)1.5;  /* never near zero length */
        }
    }
    return sbms_model_prepare(m, NULL) == SBMS_OK ? 0 : -1;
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
    static sbms_ctrl_out_t out;
    static sbms_real tau[SBMS_MAX_DOF];
    static const double zero_tau[SBMS_MAX_DOF];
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
        BENCH_TIME(&bm->fig[6], cfg, i,
                   fail |= (int)sbms_ctrl_step(m, &bm->gains, bm->q[i], bm->qd[i], NULL, bm->q_d[i],
                                               bm->qd_d[i], bm->qdd_d[i], &ws, tau, &out);
                   bench_sink += (double)tau[last]);
        BENCH_TIME(&bm->fig[7], cfg, i,
                   fail |= (int)sbms_plant_step(&bm->plant, zero_tau);
                   bench_sink += bm->plant.y[0] + (double)i);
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
        BENCH_COUNT(cfg, LABEL("ctrl"), i,
                    fail |= (int)sbms_ctrl_step(m, &bm->gains, bm->q[i], bm->qd[i], NULL, bm->q_d[i],
                                                bm->qd_d[i], bm->qdd_d[i], &ws, tau, &out);
                    bench_sink += (double)tau[last]);
        BENCH_COUNT(cfg, LABEL("plant"), i,
                    fail |= (int)sbms_plant_step(&bm->plant, zero_tau);
                    bench_sink += bm->plant.y[0] + (double)i);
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
            "       " PROG " --curve --count N   (under callgrind: random models n = 1..%d)\n"
            "Times the sbms core (eval, kin, mass, bias, factor, jac, ctrl) and the plant per model; median, p10\n"
            "and p90 ns per evaluation over N batches (default %d, at least 30) of about X ms\n"
            "(default %.1f). --count N: under callgrind, count N evaluations per figure.\n",
            BENCH_CURVE_MAX, BENCH_DEFAULT_BATCHES, BENCH_DEFAULT_BATCH_MS);
}

int main(int argc, char **argv)
{
    bench_cfg_t cfg;
    const char *out_path = NULL;
    int quiet = 0, curve = 0, first, nmodels, k, f, fail = 0;
    char err[256];

    if (argc > 1 && (strcmp(argv[1], "-h") == 0 || strcmp(argv[1], "--help") == 0)) {
        usage(stdout);
        return 0;
    }
    /* --curve (first argument): the random models instead of model files */
    if (argc > 1 && strcmp(argv[1], "--curve") == 0) {
        curve = 1;
        argv[1] = argv[0];
        --argc;
        ++argv;
    }
    first = bench_parse_common(argc, argv, &cfg, &out_path, &quiet, PROG);
    if (first < 0 || (curve ? first != argc : (first >= argc || argc - first > MAX_MODELS))) {
        usage(stderr);
        return 2;
    }
    if (curve && cfg.count_reps == 0) {
        fprintf(stderr, PROG ": --curve counts instructions: give --count N (under callgrind)\n");
        return 2;
    }
    nmodels = curve ? BENCH_CURVE_MAX : argc - first;
    for (k = 0; k < nmodels && curve; ++k) {
        models[k].path = "random";
        if (random_model(&models[k].model, k + 1) != 0 || prepare(&models[k]) != 0) {
            fprintf(stderr, PROG ": random model %d: rejected or the core failed on it\n", k + 1);
            return 1;
        }
    }
    for (k = 0; k < nmodels && !curve; ++k) {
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
