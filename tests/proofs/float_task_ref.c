/*
 * float_task_ref.c - double-precision reference values for tests/test_float_task.c.
 *
 *   float-task-ref OUT.txt COUNT SEED MODEL.json...
 *
 * For every model: COUNT random states, base poses and end-effector references, each
 * rounded to float first so that the float build sees exactly the same inputs, then,
 * with the double core, the task-space quantities of sbms_task_eval (inertial EE point,
 * J*_I, the velocity-product term b; zero total momentum) and one step of the
 * resolved-acceleration law (sbms_rac_step, pose task, sigma_0 = 1e-9 and lambda_max = 0:
 * the undamped pseudo-inverse, so that both precisions use the same formula): sigma and
 * the torque before saturation, with the factors the error budget of the test scales by.
 * Joint positions within the joint limits (or [-pi, pi]), rates within the speed limits
 * (or |qd| <= 1 rad/s); base position in [-1, 1]^3 m, attitude a random unit quaternion;
 * the reference point 5 cm around the EE, its attitude 0.1 rad around the EE's, twist and
 * acceleration in [-0.2, 0.2].
 *
 * Output (text, C99 hexadecimal floating point, %a, so exact):
 *   sbms-float-task-ref 1
 *   model PATH N COUNT            once per model, then COUNT lines of
 *   q[N] qd[N] p_I_b[3] quat_I_b[4] ref_p[3] ref_quat[4] ref_xd[6] ref_xdd[6]
 *   p_I_ee[3] Jstar_I[6 N] b[6] sigma tau[N] k_p k_J k_b k_sigma k_tau
 * (k_*: the cancellation and conditioning factors below)
 * Exit status 0 on success, 1 on a failure (message on stderr), 2 for bad arguments.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "sbms/la.h"
#include "sbms/rac.h"
#include "sbms_model_json.h"

static uint64_t rng_state;
static double uniform(double lo, double hi)
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return lo + (hi - lo) * ((double)((rng_state * 2685821657736338717ULL) >> 11) * 0x1.0p-53);
}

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

static void put(FILE *f, const double *x, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        fprintf(f, " %a", x[i]);
    }
}

static int run_model(FILE *f, const char *path, int count)
{
    static sbms_rac_ws_t ws;
    sbms_model_t m;
    sbms_rac_gains_t g;
    sbms_rac_ref_t ref;
    sbms_rac_out_t out;
    char err[256];
    double q[SBMS_MAX_DOF], qd[SBMS_MAX_DOF], p_b[3], quat_b[4], tau[SBMS_MAX_DOF];
    double J[6 * SBMS_MAX_DOF], sJ[6], UJ[36], sW[6], UW[36];
    int n, k, i, j;

    if (sbms_model_json_load(path, &m, err, sizeof err) != 0) {
        fprintf(stderr, "float-task-ref: %s: %s\n", path, err);
        return 1;
    }
    n = m.n;
    if (sbms_rac_gains_default(&g, &m, 0u, 10.0, 1e-9, 0.0, 1e6) != SBMS_OK || n < 6) {
        fprintf(stderr, "float-task-ref: %s: gains (a pose task needs n >= 6)\n", path);
        return 1;
    }
    fprintf(f, "model %s %d %d\n", path, n, count);
    for (k = 0; k < count; ++k) {
        double nq = 0.0, rv[3], dq[4], dqn, kp, kJ, kb, ks, kt, hq = 0.0, hs = 0.0, hstar = 0.0;
        for (j = 0; j < n; ++j) {
            const double lo = m.joint_limited[j] ? m.joint_q_min_rad[j] : -3.14159;
            const double hi = m.joint_limited[j] ? m.joint_q_max_rad[j] : 3.14159;
            const double vm = m.joint_limited[j] ? m.joint_qd_max_rad_s[j] : 1.0;
            q[j] = to_float(uniform(lo, hi));
            qd[j] = to_float(uniform(-vm, vm));
        }
        for (i = 0; i < 3; ++i) {
            p_b[i] = to_float(uniform(-1.0, 1.0));
        }
        for (i = 0; i < 4; ++i) {
            quat_b[i] = uniform(-1.0, 1.0);
            nq += quat_b[i] * quat_b[i];
        }
        for (i = 0; i < 4; ++i) {
            quat_b[i] = to_float(quat_b[i] / sqrt(nq));
        }
        /* the EE pose here, then the reference around it */
        if (sbms_dyn_eval(&m, q, qd, NULL, &ws.dyn) != SBMS_OK || sbms_dyn_factor(&ws.dyn.mass) != SBMS_OK
            || sbms_jac_ee(&ws.dyn.kin, &ws.dyn.mass, &ws.jac) != SBMS_OK
            || sbms_task_eval(&ws.dyn.kin, &ws.dyn.mass, &ws.dyn.bias, &ws.jac, qd, p_b, quat_b, &ws.task) != SBMS_OK) {
            fprintf(stderr, "float-task-ref: %s: state %d: the task terms failed\n", path, k);
            return 1;
        }
        for (i = 0; i < 3; ++i) {
            ref.p[i] = to_float(ws.task.p_I_ee[i] + uniform(-0.05, 0.05));
            rv[i] = uniform(-0.06, 0.06);
        }
        dqn = norm2(rv, 3);
        dq[0] = cos(0.5 * dqn);
        for (i = 0; i < 3; ++i) {
            dq[1 + i] = (dqn > 0.0 ? sin(0.5 * dqn) / dqn : 0.5) * rv[i];
        }
        {
            const double *a = dq, *b = ws.task.quat_I_ee;
            ref.quat[0] = to_float(a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3]);
            ref.quat[1] = to_float(a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2]);
            ref.quat[2] = to_float(a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1]);
            ref.quat[3] = to_float(a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]);
        }
        for (i = 0; i < 6; ++i) {
            ref.xd[i] = to_float(uniform(-0.2, 0.2));
            ref.xdd[i] = to_float(uniform(-0.2, 0.2));
        }
        for (i = 0; i < 4; ++i) {
            ref.quat_base[i] = quat_b[i];
        }
        if (sbms_rac_step(&m, &g, q, qd, p_b, quat_b, NULL, &ref, NULL, &ws, tau, &out) != SBMS_OK) {
            fprintf(stderr, "float-task-ref: %s: state %d: the law failed\n", path, k);
            return 1;
        }
        for (i = 0; i < 6; ++i) {
            for (j = 0; j < n; ++j) {
                J[i * n + j] = ws.task.Jstar_I[i][j];
            }
        }
        if (sbms_la_svd_left(sJ, UJ, 6, J, n, 6, n) != SBMS_OK
            || sbms_la_svd_left(sW, UW, 6, &ws.W[0][0], SBMS_MAX_DOF, 6, n) != SBMS_OK) {
            fprintf(stderr, "float-task-ref: %s: state %d: SVD failed\n", path, k);
            return 1;
        }
        /* k_p: the EE point is the base point plus a rotated lever */
        kp = (norm2(p_b, 3) + norm2(ws.dyn.kin.p_b_ee, 3)) / norm2(ws.task.p_I_ee, 3);
        /* k_J: J*_I = J - J_b M_bb^-1 M_bq, rotated: its entries are sums of levers (about
         * the reach); relative to |J*_I|, the reach times sqrt(6 n) */
        kJ = norm2(ws.dyn.kin.p_b_ee, 3) * sqrt(6.0 * n) / norm2(J, 6 * n) + 1.0;
        /* k_b: b is quadratic in the rates, of size |J*| |qd|^2, and can cancel */
        kb = norm2(J, 6 * n) * norm2(qd, n) * norm2(qd, n) / norm2(ws.task.xdd_bias_I, 6) + 1.0;
        /* k_sigma: a small singular value is accurate to u times the largest */
        ks = sW[5] / sW[0];
        /* k_tau: qdd_c solves with G1 = A A^T (condition cond(J*)^2), then H* qdd_c + c* */
        for (i = 0; i < n; ++i) {
            hq += out.qdd_cmd[i] * out.qdd_cmd[i];
            for (j = 0; j < n; ++j) {
                hstar += ws.dyn.mass.Hstar[i][j] * ws.dyn.mass.Hstar[i][j];
            }
        }
        hs = sqrt(hstar) * sqrt(hq) + norm2(ws.dyn.bias.cstar, n);
        kt = (sJ[5] / sJ[0]) * (sJ[5] / sJ[0]) * hs / norm2(out.tau_unsat_Nm, n);
        put(f, q, n);
        put(f, qd, n);
        put(f, p_b, 3);
        put(f, quat_b, 4);
        put(f, ref.p, 3);
        put(f, ref.quat, 4);
        put(f, ref.xd, 6);
        put(f, ref.xdd, 6);
        put(f, ws.task.p_I_ee, 3);
        put(f, J, 6 * n);
        put(f, ws.task.xdd_bias_I, 6);
        put(f, &out.sigma, 1);
        put(f, out.tau_unsat_Nm, n);
        {
            const double kk[5] = {kp, kJ, kb, ks, kt};
            put(f, kk, 5);
        }
        fputc('\n', f);
    }
    return 0;
}

int main(int argc, char **argv)
{
    FILE *f;
    int count, i, rc = 0;
    if (argc < 5 || (count = atoi(argv[2])) < 1) {
        fprintf(stderr, "usage: float-task-ref OUT.txt COUNT SEED MODEL.json...\n");
        return 2;
    }
    rng_state = strtoull(argv[3], NULL, 10) | 1u;
    f = fopen(argv[1], "w");
    if (f == NULL) {
        fprintf(stderr, "float-task-ref: cannot write %s\n", argv[1]);
        return 1;
    }
    fprintf(f, "sbms-float-task-ref 1\n");
    for (i = 4; i < argc && rc == 0; ++i) {
        rc = run_model(f, argv[i], count);
    }
    if (fclose(f) != 0) {
        fprintf(stderr, "float-task-ref: cannot write %s\n", argv[1]);
        return 1;
    }
    if (rc != 0) {
        remove(argv[1]);
    }
    return rc;
}
