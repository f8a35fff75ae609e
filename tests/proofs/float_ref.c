/*
 * float_ref.c - double-precision reference values for tests/test_float.c.
 *
 *   float-ref OUT.txt COUNT SEED MODEL.json...
 *
 * For every model: COUNT random states and references, each rounded to float first so
 * that the float build sees exactly the same inputs, then, with the double core,
 *   H*_q and c* (sbms_dyn_eval, zero total momentum: the paper's case), the torque of
 *   the control law before saturation (sbms_ctrl_step, gains Kp = wn^2, Kv = 2 wn with
 *   wn = 10 rad/s), the spectral condition number of H*_q and the cancellation factor of
 *   each of the three results.
 * Joint positions are drawn within the joint limits, rates within the speed limits
 * (or |qd| <= 1 rad/s), q_d = q + U(-0.3, 0.3) rad, qd_d within the speed limits,
 * qdd_d in U(-2, 2) rad/s^2.
 *
 * Output (text; every number in C99 hexadecimal floating point, %a, so exact):
 *   sbms-float-ref 1
 *   model PATH N COUNT            once per model, then COUNT lines of
 *   q[N] qd[N] q_d[N] qd_d[N] qdd_d[N] Hstar[N*N] cstar[N] tau[N] cond k_H k_c k_tau
 * (cond: spectral condition number of H*_q; k_*: the cancellation factors below)
 * Exit status 0 on success, 1 on a failure (message on stderr), 2 for bad arguments.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "sbms/ctrl.h"
#include "sbms/la.h"
#include "sbms_model_json.h"

#define REF_WN_RAD_S 10.0
#define REF_TAU_DEFAULT_NM 100.0

/* xorshift64*: uniform doubles in [lo, hi) */
static uint64_t rng_state;
static double uniform(double lo, double hi)
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return lo + (hi - lo) * ((double)((rng_state * 2685821657736338717ULL) >> 11) * 0x1.0p-53);
}

/* a value the float build represents exactly */
static double to_float(double x)
{
    return (double)(float)x;
}

static double norm2(const double *x, int n)
{
    double s = 0.0;
    int i;
    for (i = 0; i < n; ++i) {
        s += x[i] * x[i];
    }
    return sqrt(s);
}

static double hstar_fro(const sbms_mass_t *m)
{
    double h = 0.0;
    int i, j;
    for (i = 0; i < m->n; ++i) {
        for (j = 0; j < m->n; ++j) {
            h += m->Hstar[i][j] * m->Hstar[i][j];
        }
    }
    return sqrt(h);
}

/*
 * Condition (cancellation) factors: the size of the terms a result is made of over the
 * size of the result, i.e. the factor by which the terms' rounding errors grow relative
 * to the result (a forward error of about k u kappa for a k-flop path).
 *   H*_q = H_q - H_qb M_bb^-1 H_bq:    (|H_q| + |H_q - H*_q|) / |H*_q|   (Frobenius)
 *   c*, quadratic in the rates:        |H*_q|_F |qd|^2 / |c*|
 *       (the products of rates and inertias it sums, against their sum)
 *   tau = H*_q (qdd_d + Kv e_d + Kp e) + c*:
 *       (|H*_q|_F |(|qdd_d| + Kv |e_d| + Kp |e|)| + |c*|) / |tau|
 */
static double cancel_hstar(const sbms_mass_t *m, double Hq[][SBMS_MAX_DOF])
{
    double a = 0.0, b = 0.0;
    int i, j;
    for (i = 0; i < m->n; ++i) {
        for (j = 0; j < m->n; ++j) {
            const double d = Hq[i][j] - m->Hstar[i][j];
            a += Hq[i][j] * Hq[i][j];
            b += d * d;
        }
    }
    return (sqrt(a) + sqrt(b)) / hstar_fro(m);
}

static double cancel_cstar(const sbms_mass_t *m, const sbms_bias_t *b, const double qd[])
{
    const double v = norm2(qd, m->n);
    return hstar_fro(m) * v * v / norm2(b->cstar, m->n);
}

static double cancel_tau(const sbms_mass_t *m, const sbms_bias_t *b, const sbms_ctrl_gains_t *g,
                         const double q[], const double qd[], const double q_d[], const double qd_d[],
                         const double qdd_d[], const double tau[])
{
    double t[SBMS_MAX_DOF];
    int j;
    for (j = 0; j < m->n; ++j) {
        t[j] = fabs(qdd_d[j]) + g->kv_1_s[j] * fabs(qd_d[j] - qd[j]) + g->kp_1_s2[j] * fabs(q_d[j] - q[j]);
    }
    return (hstar_fro(m) * norm2(t, m->n) + norm2(b->cstar, m->n)) / norm2(tau, m->n);
}

static void put(FILE *f, const double *x, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        fprintf(f, " %a", x[i]);
    }
}

static int write_model(FILE *out, const char *path, int count)
{
    static sbms_dyn_ws_t ws;
    static double Hq[SBMS_MAX_DOF][SBMS_MAX_DOF];
    sbms_model_t model;
    sbms_ctrl_gains_t gains;
    sbms_ctrl_out_t co;
    char err[256];
    double q[SBMS_MAX_DOF], qd[SBMS_MAX_DOF], q_d[SBMS_MAX_DOF], qd_d[SBMS_MAX_DOF];
    double qdd_d[SBMS_MAX_DOF], tau[SBMS_MAX_DOF], H[SBMS_MAX_DOF * SBMS_MAX_DOF];
    double w[SBMS_MAX_DOF], V[SBMS_MAX_DOF * SBMS_MAX_DOF];
    int k, i, j, n;

    if (sbms_model_json_load(path, &model, err, sizeof err) != 0) {
        fprintf(stderr, "float-ref: %s\n", err);
        return 1;
    }
    if (sbms_ctrl_gains_default(&gains, &model, REF_WN_RAD_S, REF_TAU_DEFAULT_NM) != SBMS_OK) {
        fprintf(stderr, "float-ref: %s: gains\n", path);
        return 1;
    }
    n = model.n;
    fprintf(out, "model %s %d %d\n", path, n, count);
    for (k = 0; k < count; ++k) {
        for (j = 0; j < n; ++j) {
            const int lim = model.joint_limited[j];
            const double qlo = lim ? model.joint_q_min_rad[j] : -3.14159265358979;
            const double qhi = lim ? model.joint_q_max_rad[j] : 3.14159265358979;
            const double vmax = lim && model.joint_qd_max_rad_s[j] < 1e30 ? model.joint_qd_max_rad_s[j] : 1.0;
            q[j] = to_float(uniform(qlo, qhi));
            qd[j] = to_float(uniform(-vmax, vmax));
            q_d[j] = to_float(q[j] + uniform(-0.3, 0.3));
            qd_d[j] = to_float(uniform(-vmax, vmax));
            qdd_d[j] = to_float(uniform(-2.0, 2.0));
        }
        if (sbms_dyn_eval(&model, q, qd, 0, &ws) != SBMS_OK) {
            fprintf(stderr, "float-ref: %s: sbms_dyn_eval failed\n", path);
            return 1;
        }
        for (i = 0; i < n; ++i) {
            for (j = 0; j < n; ++j) {
                H[i * n + j] = ws.mass.Hstar[i][j];
            }
        }
        if (sbms_la_sym_eig(w, V, n, H, n, n) != SBMS_OK || !(w[0] > 0.0)) {
            fprintf(stderr, "float-ref: %s: H* eigenvalues\n", path);
            return 1;
        }
        if (sbms_ctrl_step(&model, &gains, q, qd, 0, q_d, qd_d, qdd_d, &ws, tau, &co) != SBMS_OK) {
            fprintf(stderr, "float-ref: %s: sbms_ctrl_step failed\n", path);
            return 1;
        }
        if (sbms_dyn_joint_inertia(&ws.mass, Hq) != SBMS_OK) {
            fprintf(stderr, "float-ref: %s: sbms_dyn_joint_inertia failed\n", path);
            return 1;
        }
        put(out, q, n);
        put(out, qd, n);
        put(out, q_d, n);
        put(out, qd_d, n);
        put(out, qdd_d, n);
        put(out, H, n * n);
        put(out, ws.bias.cstar, n);
        put(out, co.tau_unsat_Nm, n);
        fprintf(out, " %a %a %a %a\n", w[n - 1] / w[0], cancel_hstar(&ws.mass, Hq),
                cancel_cstar(&ws.mass, &ws.bias, qd),
                cancel_tau(&ws.mass, &ws.bias, &gains, q, qd, q_d, qd_d, qdd_d, co.tau_unsat_Nm));
    }
    return 0;
}

int main(int argc, char **argv)
{
    FILE *out;
    int i, count, rc = 0;

    if (argc < 5 || (count = atoi(argv[2])) < 1) {
        fprintf(stderr, "usage: float-ref OUT.txt COUNT SEED MODEL.json...\n");
        return 2;
    }
    rng_state = strtoull(argv[3], 0, 0) | 1u;
    out = fopen(argv[1], "w");
    if (out == 0) {
        perror(argv[1]);
        return 1;
    }
    fprintf(out, "sbms-float-ref 1\n");
    for (i = 4; i < argc && rc == 0; ++i) {
        rc = write_model(out, argv[i], count);
    }
    if (fclose(out) != 0) {
        perror(argv[1]);
        rc = 1;
    }
    if (rc != 0) {
        remove(argv[1]);
    }
    return rc;
}
