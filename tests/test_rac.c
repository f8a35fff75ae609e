/*
 * test_rac.c - the resolved-acceleration law (sbms/rac.h): the task acceleration it
 * commands is met exactly (against the plant's independent dynamics), the null-space term
 * does not disturb the task, the damping is zero away from singularities and bounded at
 * them, and end-effector lines flown on the plant in lockstep with the exact model:
 * table1 reach (0.2 m in 8 s, pose task), arm7 reaction null space against plain RAC
 * (position task), a line into a dynamic singularity; the base rotation predicted in the
 * model at acceptance against the plant's.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "sbms/ctrl.h"
#include "sbms/rac.h"
#include "plant.h"
#include "support/fixtures.h"

#define DT_S 1e-3

static double norm3(const double v[3])
{
    return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

static void plant_twist(const sbms_plant_state_t *s, double tw[6])
{
    memcpy(tw, s->v_b, sizeof(double) * 3);
    memcpy(tw + 3, s->w_b, sizeof(double) * 3);
}

/* Verifies: SBMS-TSK-005 */
static void test_rac_commanded_task_acceleration_is_met_in_the_plant(void **state)
{
    /* with tau from the law, the plant's own qdd (ABA) gives J*_I qdd + b = a exactly,
     * a = xdd_d + Kv edot + Kp e - b + b; and two null-space accelerations give the same
     * task acceleration on a redundant arm */
    static sbms_plant_t plant;
    static sbms_rac_ws_t ws;
    sbms_model_t m;
    sbms_rac_gains_t g;
    sbms_rac_ref_t ref;
    sbms_rac_out_t out;
    sbms_plant_state_t s;
    double tau[SBMS_MAX_DOF], tw[6], qdd0[SBMS_MAX_DOF], a1[6], a2[6];
    fx_rng_t rng;
    int trial, k, j, pass;
    (void)state;
    fx_rng_seed(&rng, 81);
    fx_load_model("arm7", &m);
    assert_int_equal(sbms_plant_init(&plant, &m, NULL), SBMS_OK);
    for (trial = 0; trial < 20; ++trial) {
        const unsigned mode = (trial % 2) ? SBMS_RAC_POSITION_ONLY : 0u;
        assert_int_equal(sbms_rac_gains_default(&g, &m, mode, 5.0, 1e-9, 0.0, 1e6), SBMS_OK);
        for (j = 0; j < m.n; ++j) {
            g.tau_max_Nm[j] = 1e9;
        }
        sbms_plant_state_rest(&s);
        fx_uniform_vec(&rng, s.q, m.n, -1.5, 1.5);
        fx_uniform_vec(&rng, s.qd, m.n, -0.5, 0.5);
        fx_uniform_vec(&rng, s.quat_I_b, 4, -1.0, 1.0);
        fx_uniform_vec(&rng, s.p_I_b, 3, -1.0, 1.0);
        assert_int_equal(sbms_plant_zero_momentum_twist(&plant.params, s.q, s.qd, tw), SBMS_OK);
        memcpy(s.v_b, tw, sizeof(double) * 3);
        memcpy(s.w_b, tw + 3, sizeof(double) * 3);
        assert_int_equal(sbms_plant_set_state(&plant, &s), SBMS_OK);
        sbms_plant_get_state(&plant, &s);
        fx_uniform_vec(&rng, ref.p, 3, -1.0, 1.0);
        fx_uniform_vec(&rng, ref.quat, 4, -1.0, 1.0);
        fx_uniform_vec(&rng, ref.xd, 6, -0.2, 0.2);
        fx_uniform_vec(&rng, ref.xdd, 6, -0.2, 0.2);
        memcpy(ref.quat_base, s.quat_I_b, sizeof ref.quat_base);
        for (pass = 0; pass < 2; ++pass) {
            double *a = pass ? a2 : a1;
            fx_uniform_vec(&rng, qdd0, m.n, -3.0, 3.0);
            assert_int_equal(sbms_rac_step(&m, &g, s.q, s.qd, s.p_I_b, s.quat_I_b, tw, &ref,
                                           pass ? qdd0 : NULL, &ws, tau, &out), SBMS_OK);
            assert_true(out.lambda == 0.0);
            assert_int_equal(sbms_plant_aba(&plant.params, s.q, s.qd, tw, tau, &plant.aba), SBMS_OK);
            for (k = 0; k < 6; ++k) {
                a[k] = ws.task.xdd_bias_I[k];
                for (j = 0; j < m.n; ++j) {
                    a[k] += ws.task.Jstar_I[k][j] * plant.aba.qdd[j];
                }
            }
            for (k = 0; k < out.rows; ++k) {
                const double want = ws.b[k] + ws.task.xdd_bias_I[k];
                fx_assert_close(a[k], want, 0.0, 1e-8 * (1.0 + fabs(want)), "task accel in plant", k);
            }
        }
        for (k = 0; k < out.rows; ++k) {
            fx_assert_close(a2[k], a1[k], 0.0, 1e-8 * (1.0 + fabs(a1[k])), "null space leaves the task", k);
        }
    }
}

/* a random zero-momentum plant state of model m (base pose random) */
static void random_zero_momentum_state(fx_rng_t *rng, sbms_plant_t *plant, const sbms_model_t *m,
                                       sbms_plant_state_t *s, double tw[6])
{
    sbms_plant_state_rest(s);
    fx_uniform_vec(rng, s->q, m->n, -1.5, 1.5);
    fx_uniform_vec(rng, s->qd, m->n, -0.5, 0.5);
    fx_uniform_vec(rng, s->quat_I_b, 4, -1.0, 1.0);
    fx_uniform_vec(rng, s->p_I_b, 3, -1.0, 1.0);
    assert_int_equal(sbms_plant_zero_momentum_twist(&plant->params, s->q, s->qd, tw), SBMS_OK);
    memcpy(s->v_b, tw, sizeof(double) * 3);
    memcpy(s->w_b, tw + 3, sizeof(double) * 3);
    assert_int_equal(sbms_plant_set_state(plant, s), SBMS_OK);
    sbms_plant_get_state(plant, s);
}

/* determinant of a k x k matrix (row-major, ld k) by Gaussian elimination with partial
 * pivoting (a copy is eliminated) */
static double det_k(const double *M, int k)
{
    double a[36], d = 1.0;
    int i, j, r, piv;
    memcpy(a, M, sizeof(double) * (size_t)(k * k));
    for (i = 0; i < k; ++i) {
        piv = i;
        for (r = i + 1; r < k; ++r) {
            if (fabs(a[r * k + i]) > fabs(a[piv * k + i])) {
                piv = r;
            }
        }
        if (piv != i) {
            for (j = 0; j < k; ++j) {
                const double t = a[i * k + j];
                a[i * k + j] = a[piv * k + j];
                a[piv * k + j] = t;
            }
            d = -d;
        }
        d *= a[i * k + i];
        for (r = i + 1; r < k && a[i * k + i] != 0.0; ++r) {
            const double f = a[r * k + i] / a[i * k + i];
            for (j = i; j < k; ++j) {
                a[r * k + j] -= f * a[i * k + j];
            }
        }
    }
    return d;
}

/* Verifies: SBMS-TSK-005 */
static void test_rac_damped_least_squares_is_the_pseudo_inverse_without_damping(void **state)
{
    /* arm7, pose task (6 x 7), qdd0 = 0. Undamped (sigma_0 below every sigma): qdd_c is
     * A^+ a, the minimum-norm solution: A qdd_c = a, and qdd_c is orthogonal to the null
     * vector of A, which the test forms by cofactors (z_j = (-1)^j det A without column j,
     * the generalized cross product: independent of the law's solve). Damped (sigma_0 above
     * every sigma, lambda > 0): qdd_c minimizes |A x - a|^2 + lambda^2 |x|^2, so it solves
     * the normal equations (A^T A + lambda^2 E) x = A^T a (another formula than the law's
     * A^T (A A^T + lambda^2 E)^-1 a) */
    static sbms_plant_t plant;
    static sbms_rac_ws_t ws;
    sbms_model_t m;
    sbms_rac_gains_t g;
    sbms_rac_ref_t ref;
    sbms_rac_out_t out;
    sbms_plant_state_t s;
    double tau[SBMS_MAX_DOF], tw[6], zero[SBMS_MAX_DOF] = {0}, lam_min = 1e30;
    fx_rng_t rng;
    int trial, pass, i, j, c, k;
    (void)state;
    fx_rng_seed(&rng, 83);
    fx_load_model("arm7", &m);
    assert_int_equal(sbms_plant_init(&plant, &m, NULL), SBMS_OK);
    for (trial = 0; trial < 20; ++trial) {
        random_zero_momentum_state(&rng, &plant, &m, &s, tw);
        fx_uniform_vec(&rng, ref.p, 3, -1.0, 1.0);
        fx_uniform_vec(&rng, ref.quat, 4, -1.0, 1.0);
        fx_uniform_vec(&rng, ref.xd, 6, -0.2, 0.2);
        fx_uniform_vec(&rng, ref.xdd, 6, -0.2, 0.2);
        memcpy(ref.quat_base, s.quat_I_b, sizeof ref.quat_base);
        for (pass = 0; pass < 2; ++pass) {
            double res_max = 0.0, a_max = 0.0;
            assert_int_equal(sbms_rac_gains_default(&g, &m, 0u, 5.0, pass ? 1e3 : 1e-12, pass ? 0.3 : 0.0, 1e9),
                             SBMS_OK);
            assert_int_equal(sbms_rac_step(&m, &g, s.q, s.qd, s.p_I_b, s.quat_I_b, tw, &ref, zero, &ws, tau, &out),
                             SBMS_OK);
            if (pass == 0) {
                double z[7], M6[36], zz = 0.0, zq = 0.0, qq = 0.0;
                assert_true(out.lambda == 0.0);
                for (i = 0; i < 6; ++i) {
                    double acc = -ws.b[i];
                    for (j = 0; j < 7; ++j) {
                        acc += ws.A[i][j] * out.qdd_cmd[j];
                    }
                    res_max = fmax(res_max, fabs(acc));
                    a_max = fmax(a_max, fabs(ws.b[i]));
                }
                fx_assert_close(res_max, 0.0, 0.0, 1e-10 * (1.0 + a_max), "A qdd_c - a", trial);
                for (c = 0; c < 7; ++c) {
                    for (i = 0; i < 6; ++i) {
                        for (j = 0, k = 0; j < 7; ++j) {
                            if (j != c) {
                                M6[i * 6 + k++] = ws.A[i][j];
                            }
                        }
                    }
                    z[c] = ((c % 2) ? -1.0 : 1.0) * det_k(M6, 6);
                }
                for (j = 0; j < 7; ++j) {
                    zz += z[j] * z[j];
                    zq += z[j] * out.qdd_cmd[j];
                    qq += out.qdd_cmd[j] * out.qdd_cmd[j];
                }
                /* z is a null vector (A z = 0) and qdd_c has no component along it */
                for (i = 0; i < 6; ++i) {
                    double az = 0.0, an = 0.0;
                    for (j = 0; j < 7; ++j) {
                        az += ws.A[i][j] * z[j];
                        an += ws.A[i][j] * ws.A[i][j];
                    }
                    fx_assert_close(az, 0.0, 0.0, 1e-12 * sqrt(an * zz), "A z", i);
                }
                fx_assert_close(zq, 0.0, 0.0, 1e-10 * sqrt(zz * qq), "z . qdd_c (minimum norm)", trial);
            } else {
                const double l2 = out.lambda * out.lambda;
                assert_true(out.lambda > 0.0);
                lam_min = fmin(lam_min, out.lambda);
                for (j = 0; j < 7; ++j) {
                    double lhs = l2 * out.qdd_cmd[j], rhs = 0.0;
                    for (i = 0; i < 6; ++i) {
                        double ax = 0.0;
                        for (k = 0; k < 7; ++k) {
                            ax += ws.A[i][k] * out.qdd_cmd[k];
                        }
                        lhs += ws.A[i][j] * ax;
                        rhs += ws.A[i][j] * ws.b[i];
                    }
                    fx_assert_close(lhs, rhs, 0.0, 1e-10 * (1.0 + fabs(rhs)), "(A^T A + l^2 E) x = A^T a", j);
                }
            }
        }
    }
    print_message("damped passes: lambda >= %.3g\n", lam_min);
}

/* Verifies: SBMS-TSK-009 */
static void test_rac_reaction_null_space_leaves_the_base_angular_acceleration_zero(void **state)
{
    /* arm7, position task + reaction null space, base gains zero (the base-row target is
     * dw = 0): with the law's torque, the plant's own dynamics (ABA) give the base no
     * angular acceleration, and the EE its commanded acceleration; plain RAC on the same
     * states does turn the base (so the check can fail) */
    static sbms_plant_t plant;
    static sbms_rac_ws_t ws;
    sbms_model_t m;
    sbms_rac_gains_t g, gp;
    sbms_rac_ref_t ref;
    sbms_rac_out_t out;
    sbms_plant_state_t s;
    double tau[SBMS_MAX_DOF], tw[6], worst = 0.0, plain_min = 1e30, worst_ratio = 0.0;
    fx_rng_t rng;
    int trial, k, j, used = 0;
    (void)state;
    fx_rng_seed(&rng, 84);
    fx_load_model("arm7", &m);
    assert_int_equal(sbms_plant_init(&plant, &m, NULL), SBMS_OK);
    assert_int_equal(sbms_rac_gains_default(&g, &m, SBMS_RAC_POSITION_ONLY | SBMS_RAC_RNS, 5.0, 1e-12, 0.0, 1e9),
                     SBMS_OK);
    g.kp_base_1_s2 = 0.0;
    g.kv_base_1_s = 0.0;
    assert_int_equal(sbms_rac_gains_default(&gp, &m, SBMS_RAC_POSITION_ONLY, 5.0, 1e-12, 0.0, 1e9), SBMS_OK);
    for (j = 0; j < m.n; ++j) {   /* no saturation: the law's torque itself */
        g.tau_max_Nm[j] = gp.tau_max_Nm[j] = 1e9;
    }
    for (trial = 0; trial < 30; ++trial) {
        double a[3], dw_rns, dw_plain;
        random_zero_momentum_state(&rng, &plant, &m, &s, tw);
        fx_uniform_vec(&rng, ref.p, 3, -1.0, 1.0);
        fx_uniform_vec(&rng, ref.xd, 6, -0.2, 0.2);
        fx_uniform_vec(&rng, ref.xdd, 6, -0.2, 0.2);
        ref.quat[0] = 1.0;
        ref.quat[1] = ref.quat[2] = ref.quat[3] = 0.0;
        memcpy(ref.quat_base, s.quat_I_b, sizeof ref.quat_base);
        assert_int_equal(sbms_rac_step(&m, &g, s.q, s.qd, s.p_I_b, s.quat_I_b, tw, &ref, NULL, &ws, tau, &out),
                         SBMS_OK);
        if (out.lambda_rns != 0.0) {
            continue;   /* near an algorithmic singularity the base is allowed to turn */
        }
        ++used;
        assert_int_equal(sbms_plant_aba(&plant.params, s.q, s.qd, tw, tau, &plant.aba), SBMS_OK);
        dw_rns = norm3(plant.aba.base_accel + 3);
        worst = fmax(worst, dw_rns);
        for (k = 0; k < 3; ++k) {
            a[k] = ws.task.xdd_bias_I[k];
            for (j = 0; j < m.n; ++j) {
                a[k] += ws.task.Jstar_I[k][j] * plant.aba.qdd[j];
            }
            fx_assert_close(a[k], ws.b[k] + ws.task.xdd_bias_I[k], 0.0, 1e-8 * (1.0 + fabs(ws.b[k])),
                            "task accel with RNS", k);
        }
        assert_int_equal(sbms_rac_step(&m, &gp, s.q, s.qd, s.p_I_b, s.quat_I_b, tw, &ref, NULL, &ws, tau, &out),
                         SBMS_OK);
        assert_int_equal(sbms_plant_aba(&plant.params, s.q, s.qd, tw, tau, &plant.aba), SBMS_OK);
        dw_plain = norm3(plant.aba.base_accel + 3);
        /* rounding of the stacked solve (B's condition up to 100, lambda_rns = 0) */
        fx_assert_close(dw_rns, 0.0, 0.0, 1e-8 * (1.0 + dw_plain), "base angular acceleration (RNS)", trial);
        worst_ratio = fmax(worst_ratio, dw_rns / dw_plain);
        plain_min = fmin(plain_min, dw_plain);
    }
    print_message("RNS: %d of 30 states undamped, base |dw/dt| <= %.3g rad/s^2, <= %.3g of plain RAC's "
                  "(plain >= %.3g)\n", used, worst, worst_ratio, plain_min);
    assert_true(used >= 10);
    assert_true(plain_min > 1e-4);
}

/* ---- flying a line on the plant ------------------------------------------------------- */

typedef struct {
    double err_path_max_m;     /* largest |p_d - p| during the motion */
    double err_end_m;          /* |p_d - p| at the end of the settle time */
    double att_err_end_rad;    /* attitude error at the end (pose tasks) */
    double base_angle_end_rad; /* measured base rotation at the end */
    double base_angle_max_rad;
    double qd_peak_rad_s;      /* largest |qd_j| */
    double tau_peak_Nm;        /* largest |tau_j| */
    double tau_rms_Nm;         /* rms over joints and time */
    double lambda_max;         /* largest damping used */
    double sigma_min;
} flight_t;

static void fly_line(const sbms_model_t *m, const sbms_rac_gains_t *g, const sbms_task_line_t *line,
                     double settle_s, const double q0[], flight_t *f)
{
    static sbms_plant_t plant;
    static sbms_rac_ws_t ws;
    sbms_plant_state_t s;
    sbms_rac_ref_t ref;
    sbms_rac_out_t out;
    double tau[SBMS_MAX_DOF], tw[6], quat0[4], rv[3], sum2 = 0.0;
    const int steps = (int)((line->duration_s + settle_s) / DT_S + 0.5);
    int i, j;
    memset(f, 0, sizeof *f);
    f->sigma_min = 1e30;
    assert_int_equal(sbms_plant_init(&plant, m, NULL), SBMS_OK);
    sbms_plant_state_rest(&s);
    memcpy(s.q, q0, sizeof(double) * (size_t)m->n);
    assert_int_equal(sbms_plant_set_state(&plant, &s), SBMS_OK);
    memcpy(quat0, s.quat_I_b, sizeof quat0);
    for (i = 0; i <= steps; ++i) {
        const double t = DT_S * i;
        sbms_plant_get_state(&plant, &s);
        plant_twist(&s, tw);
        assert_int_equal(sbms_task_line_eval(line, t, ref.p, ref.quat, ref.xd, ref.xdd), SBMS_OK);
        memcpy(ref.quat_base, quat0, sizeof quat0);
        assert_int_equal(sbms_rac_step(m, g, s.q, s.qd, s.p_I_b, s.quat_I_b, tw, &ref, NULL, &ws,
                                       tau, &out), SBMS_OK);
        assert_int_equal(sbms_task_quat_error(s.quat_I_b, quat0, rv), SBMS_OK);
        f->base_angle_end_rad = norm3(rv);
        if (f->base_angle_end_rad > f->base_angle_max_rad) {
            f->base_angle_max_rad = f->base_angle_end_rad;
        }
        f->err_end_m = norm3(out.e);
        f->att_err_end_rad = norm3(out.e + 3);
        if (t <= line->duration_s && f->err_end_m > f->err_path_max_m) {
            f->err_path_max_m = f->err_end_m;
        }
        if (out.lambda > f->lambda_max) {
            f->lambda_max = out.lambda;
        }
        if (out.sigma < f->sigma_min) {
            f->sigma_min = out.sigma;
        }
        for (j = 0; j < m->n; ++j) {
            if (fabs(s.qd[j]) > f->qd_peak_rad_s) {
                f->qd_peak_rad_s = fabs(s.qd[j]);
            }
            if (fabs(tau[j]) > f->tau_peak_Nm) {
                f->tau_peak_Nm = fabs(tau[j]);
            }
            sum2 += tau[j] * tau[j];
        }
        if (i == steps) {
            break;
        }
        assert_int_equal(sbms_plant_step(&plant, tau), SBMS_OK);
    }
    f->tau_rms_Nm = sqrt(sum2 / ((double)(steps + 1) * m->n));
}

/* the EE pose at q with the base at rest at the origin */
static void ee_pose(const sbms_model_t *m, const double q[], double p[3], double quat[4])
{
    static sbms_rac_ws_t ws;
    const double zero[SBMS_MAX_DOF] = {0};
    assert_int_equal(sbms_dyn_eval(m, q, zero, NULL, &ws.dyn), SBMS_OK);
    assert_int_equal(sbms_jac_ee(&ws.dyn.kin, &ws.dyn.mass, &ws.jac), SBMS_OK);
    assert_int_equal(sbms_task_eval(&ws.dyn.kin, &ws.dyn.mass, &ws.dyn.bias, &ws.jac, zero, NULL,
                                    NULL, &ws.task), SBMS_OK);
    memcpy(p, ws.task.p_I_ee, sizeof(double) * 3);
    memcpy(quat, ws.task.quat_I_ee, sizeof(double) * 4);
}

/* Verifies: SBMS-TSK-008 */
static void test_rac_reach_table1_tracks_the_line_and_the_predicted_base_rotation(void **state)
{
    /* reach: the EE moves 0.2 m along a straight inertial line in 8 s, attitude held, while
     * the base turns and drifts under it (zero momentum) */
    static const double q0[6] = {0.3, 0.2, 0.1, 0.6, 0.5, 0.4};
    static const double dir[3] = {0.6, -0.48, 0.64};   /* unit */
    static sbms_rac_pred_ws_t pws;
    sbms_model_t m;
    sbms_rac_gains_t g;
    sbms_task_line_t line;
    sbms_rac_pred_t pred;
    flight_t f;
    double p0[3], quat0[4], p1[3];
    int k;
    (void)state;
    fx_load_model("table1", &m);
    ee_pose(&m, q0, p0, quat0);
    for (k = 0; k < 3; ++k) {
        p1[k] = p0[k] + 0.2 * dir[k];
    }
    assert_int_equal(sbms_task_line_plan(&line, p0, quat0, p1, quat0, 8.0), SBMS_OK);
    assert_int_equal(sbms_rac_gains_default(&g, &m, 0u, 10.0, 1e-3, 0.05, 20.0), SBMS_OK);
    {
        const double zero[6] = {0};
        assert_int_equal(sbms_rac_predict_line(&m, &g, &line, 2.0, q0, zero, NULL, NULL, NULL,
                                               1000, &pws, &pred, NULL), SBMS_OK);
    }
    fly_line(&m, &g, &line, 2.0, q0, &f);
    print_message("reach table1: EE error along path %.3g m, at end %.3g m, attitude %.3g rad; "
                  "base rotation measured %.9f rad, predicted %.9f rad (|diff| %.2e); "
                  "sigma_min %.4g, lambda_max %.3g, qd peak %.3g rad/s, tau peak %.3g N m\n",
                  f.err_path_max_m, f.err_end_m, f.att_err_end_rad, f.base_angle_end_rad,
                  pred.base_angle_end_rad, fabs(f.base_angle_end_rad - pred.base_angle_end_rad),
                  f.sigma_min, f.lambda_max, f.qd_peak_rad_s, f.tau_peak_Nm);
    assert_true(f.err_path_max_m <= 1e-4);
    assert_true(f.err_end_m <= 1e-6);
    assert_true(f.att_err_end_rad <= 1e-6);
    assert_true(f.base_angle_end_rad > 1e-3);   /* the base does turn */
    fx_assert_close(pred.base_angle_end_rad, f.base_angle_end_rad, 0.0, 1e-6, "predicted base rotation", 0);
    assert_true(f.lambda_max == 0.0);
}

/* Verifies: SBMS-TSK-009 */
static void test_rac_reaction_null_space_arm7_leaves_the_base_still(void **state)
{
    /* arm7, position task: the same 0.2 m line with plain RAC and with the reaction null
     * space; aim >= 10x less base rotation */
    static const double q0[7] = {0.4, -0.6, 0.5, 0.9, -0.4, 0.6, 0.2};
    static const double dir[3] = {0.6, -0.48, 0.64};
    static sbms_rac_pred_ws_t pws;
    sbms_model_t m;
    sbms_rac_gains_t g_plain, g_rns;
    sbms_task_line_t line;
    sbms_rac_pred_t pred_plain, pred_rns;
    flight_t fp, fr;
    double p0[3], quat0[4], p1[3], ratio;
    const double zero[7] = {0};
    int k;
    (void)state;
    fx_load_model("arm7", &m);
    ee_pose(&m, q0, p0, quat0);
    for (k = 0; k < 3; ++k) {
        p1[k] = p0[k] + 0.2 * dir[k];
    }
    assert_int_equal(sbms_task_line_plan(&line, p0, quat0, p1, NULL, 8.0), SBMS_OK);
    assert_int_equal(sbms_rac_gains_default(&g_plain, &m, SBMS_RAC_POSITION_ONLY, 10.0, 1e-4, 0.05, 80.0), SBMS_OK);
    assert_int_equal(sbms_rac_gains_default(&g_rns, &m, SBMS_RAC_POSITION_ONLY | SBMS_RAC_RNS, 10.0, 1e-4, 0.05, 80.0), SBMS_OK);
    assert_int_equal(sbms_rac_predict_line(&m, &g_plain, &line, 2.0, q0, zero, NULL, NULL, NULL,
                                           1000, &pws, &pred_plain, NULL), SBMS_OK);
    assert_int_equal(sbms_rac_predict_line(&m, &g_rns, &line, 2.0, q0, zero, NULL, NULL, NULL,
                                           1000, &pws, &pred_rns, NULL), SBMS_OK);
    fly_line(&m, &g_plain, &line, 2.0, q0, &fp);
    fly_line(&m, &g_rns, &line, 2.0, q0, &fr);
    ratio = fp.base_angle_max_rad / fr.base_angle_max_rad;
    print_message("arm7 plain RAC: base rotation %.4g rad (max %.4g, predicted %.4g), EE err path %.3g end %.3g, "
                  "qd peak %.3g, tau peak %.3g rms %.3g\n", fp.base_angle_end_rad, fp.base_angle_max_rad,
                  pred_plain.base_angle_end_rad, fp.err_path_max_m, fp.err_end_m, fp.qd_peak_rad_s,
                  fp.tau_peak_Nm, fp.tau_rms_Nm);
    print_message("arm7 RNS:       base rotation %.4g rad (max %.4g, predicted %.4g), EE err path %.3g end %.3g, "
                  "qd peak %.3g, tau peak %.3g rms %.3g; ratio %.3g\n", fr.base_angle_end_rad, fr.base_angle_max_rad,
                  pred_rns.base_angle_end_rad, fr.err_path_max_m, fr.err_end_m, fr.qd_peak_rad_s,
                  fr.tau_peak_Nm, fr.tau_rms_Nm, ratio);
    assert_true(fp.err_path_max_m <= 1e-4 && fr.err_path_max_m <= 1e-4);
    assert_true(fp.err_end_m <= 1e-6 && fr.err_end_m <= 1e-6);
    assert_true(ratio >= 10.0);
    fx_assert_close(pred_plain.base_angle_end_rad, fp.base_angle_end_rad, 0.0, 1e-6, "predicted plain", 0);
    fx_assert_close(pred_rns.base_angle_end_rad, fr.base_angle_end_rad, 0.0, 1e-6, "predicted rns", 0);
}

/* Verifies: SBMS-TSK-005, SBMS-TSK-010 */
static void test_rac_line_through_a_dynamic_singularity_is_flagged_and_damped(void **state)
{
    /* table1 at q_2 = 0 is singular for the pose task (sigma ~ 3e-5 against ~5e-3 around);
     * a line between the EE poses of q_2 = +0.15 and q_2 = -0.15 has to cross it (det J*
     * changes sign). The prediction finds sigma far below that of regular paths, so the
     * acceptance rejects the goal as singular; flown anyway, the damped law stays finite and
     * within the torque limits but the end effector falls behind the line by decimetres (the
     * line asks for an instantaneous wrist flip at the crossing). */
    static const double qa[6] = {0.3, 0.15, 0.1, 0.6, 0.5, 0.4};
    static const double qb[6] = {0.3, -0.15, 0.1, 0.6, 0.5, 0.4};
    static sbms_rac_pred_ws_t pws;
    sbms_model_t m;
    sbms_rac_gains_t g;
    sbms_task_line_t line;
    sbms_rac_pred_t pred;
    flight_t f;
    double p0[3], quat0[4], p1[3], quat1[4];
    const double zero[6] = {0};
    (void)state;
    fx_load_model("table1", &m);
    ee_pose(&m, qa, p0, quat0);
    ee_pose(&m, qb, p1, quat1);
    assert_int_equal(sbms_task_line_plan(&line, p0, quat0, p1, quat1, 8.0), SBMS_OK);
    assert_int_equal(sbms_rac_gains_default(&g, &m, 0u, 10.0, 3e-3, 0.5, 20.0), SBMS_OK);
    assert_int_equal(sbms_rac_predict_line(&m, &g, &line, 2.0, qa, zero, NULL, NULL, NULL,
                                           1000, &pws, &pred, NULL), SBMS_OK);
    fly_line(&m, &g, &line, 2.0, qa, &f);
    print_message("singular table1: predicted sigma_min %.3g at t = %.3g s (sigma_0 %.3g); flown: "
                  "sigma_min %.3g, lambda_max %.3g, EE error along path %.3g m, at end %.3g m, "
                  "attitude %.3g rad, tau peak %.3g N m, qd peak %.3g rad/s\n", pred.sigma_min,
                  pred.t_sigma_min_s, g.sigma0, f.sigma_min, f.lambda_max, f.err_path_max_m,
                  f.err_end_m, f.att_err_end_rad, f.tau_peak_Nm, f.qd_peak_rad_s);
    /* the acceptance rule (sigma_min below 1e-3 along the predicted motion: singular) */
    assert_true(pred.sigma_min < 1e-3);
    assert_true(pred.sigma_min < 1e-2 * 4e-3);   /* far below the reach path's 4e-3 */
    /* flown anyway: damped, torque within its limit, every step finite (fly_line); the
     * error is bounded but not small, which is why such a goal is rejected */
    assert_true(f.lambda_max > 0.0);
    assert_true(f.tau_peak_Nm <= 20.0);
    assert_true(f.err_path_max_m < 1.0);
}

/* one law step of the position task on m at q (at rest, base at the origin): the EE
 * reference 5 cm x s away along a fixed direction with an acceleration of 0.1 s m/s^2 */
static void scaled_step(const sbms_model_t *m, double s, double sigma0, double lambda_max, const double q[6],
                        double qdd[6], sbms_rac_out_t *out)
{
    static sbms_rac_ws_t ws;
    static const double dir[3] = {0.6, -0.48, 0.64};
    sbms_rac_gains_t g;
    sbms_rac_ref_t ref;
    double p0[3], quat0[4], tau[6];
    const double zero[6] = {0}, tw[6] = {0};
    int k;
    ee_pose(m, q, p0, quat0);
    memset(&ref, 0, sizeof ref);
    for (k = 0; k < 3; ++k) {
        ref.p[k] = p0[k] + 0.05 * s * dir[k];
        ref.xdd[k] = 0.1 * s * dir[k];
    }
    memcpy(ref.quat, quat0, sizeof ref.quat);
    ref.quat_base[0] = 1.0;
    assert_int_equal(sbms_rac_gains_default(&g, m, SBMS_RAC_POSITION_ONLY, 10.0, sigma0, lambda_max, 20.0), SBMS_OK);
    assert_int_equal(sbms_rac_step(m, &g, q, zero, NULL, NULL, tw, &ref, NULL, &ws, tau, out), SBMS_OK);
    memcpy(qdd, out->qdd_cmd, sizeof(double) * 6);
}

/* Verifies: SBMS-TSK-015, SBMS-TSK-016 */
static void test_rac_damping_thresholds_scale_with_the_arm(void **state)
{
    /* table1 and the same arm scaled by (s, mu) = (10, 100), (0.1, 0.1) and mixed (10, 0.1),
     * (0.1, 100): by dimensional analysis sigma (m/s^2 per N m) scales as 1/(mu s), the
     * damping lambda (units of J*, m) as s, and an invariant law commands the same joint
     * accelerations. sbms_rac_thresholds_for_model gives table1 its reference thresholds
     * exactly and the scaled arm sigma0 / (mu s), sigma_min / (mu s), lambda_max s (against
     * the test's own s and mu, not the model's M and L), so the law is invariant: the same
     * sigma / sigma0, lambda / s and qdd to 1e-12. Two cases: near the position singularity
     * q_sing with the default thresholds (sigma / sigma0 = 0.24, lambda = 0.97 lambda_max),
     * and at q_reach with a reference sigma0 of twice its sigma (lambda = 0.866 lambda_max).
     * With the thresholds unscaled (the physical values of table1, as the controller used
     * them before) the law is not invariant: the big heavy arm is damped as at a singularity,
     * the small light one not at all, and qdd differs. */
    static const double q_sing[6] = {0.3, 0.0, -0.5, 0.0, 0.5, 0.4};
    static const double q_reach[6] = {0.3, 0.2, 0.1, 0.6, 0.5, 0.4};
    static const double sc[4][2] = {{10.0, 100.0}, {0.1, 0.1}, {10.0, 0.1}, {0.1, 100.0}};
    sbms_model_t m0, m;
    sbms_rac_out_t o0, o;
    sbms_rac_thresholds_t ref, th0, th;
    double qdd0[6], qdd[6], sigma, lam0, M, L, qmax;
    int cs, c, j;
    (void)state;
    fx_load_model("table1", &m0);
    /* table1's scale (6 links of 10 kg and 0.5 + 0.5 m) and its thresholds: the reference
     * ones, bit for bit */
    assert_int_equal(sbms_rac_model_scale(&m0, &M, &L), SBMS_OK);
    assert_true(M == 60.0 && L == 6.0);
    assert_int_equal(sbms_rac_thresholds_for_model(&m0, NULL, &th0), SBMS_OK);
    assert_true(th0.sigma0 == 2e-3 && th0.lambda_max == 0.05 && th0.sigma_min == 1e-3);
    for (cs = 0; cs < 2; ++cs) {
        const double *q = cs == 0 ? q_sing : q_reach;
        scaled_step(&m0, 1.0, 1.0, 0.05, q, qdd0, &o0);      /* sigma0 1: sigma only */
        sigma = o0.sigma;
        if (cs == 0) {
            ref = th0;                                       /* the defaults */
        } else {
            ref.sigma0 = 2.0 * sigma;
            ref.lambda_max = 0.05;
            ref.sigma_min = 1e-3;
            assert_int_equal(sbms_rac_thresholds_for_model(&m0, &ref, &th), SBMS_OK);
            assert_true(memcmp(&th, &ref, sizeof th) == 0);
        }
        scaled_step(&m0, 1.0, ref.sigma0, ref.lambda_max, q, qdd0, &o0);
        lam0 = o0.lambda;
        fx_assert_close(lam0, ref.lambda_max * sqrt(1.0 - sigma * sigma / (ref.sigma0 * ref.sigma0)), 1e-12, 0.0,
                        "lambda on table1", cs);
        assert_true(lam0 > 0.5 * ref.lambda_max);            /* damped */
        qmax = 0.0;
        for (j = 0; j < 6; ++j) {
            qmax = fmax(qmax, fabs(qdd0[j]));
        }
        for (c = 0; c < 4; ++c) {
            const double s = sc[c][0], mu = sc[c][1];
            double dmax = 0.0, dsc = 0.0;
            m = m0;
            fx_scale_model(&m, s, mu);
            /* the thresholds for the scaled model: the law's scaling */
            assert_int_equal(sbms_rac_thresholds_for_model(&m, cs == 0 ? NULL : &ref, &th), SBMS_OK);
            fx_assert_close(th.sigma0, ref.sigma0 / (mu * s), 1e-14, 0.0, "sigma0 for the model", c);
            fx_assert_close(th.sigma_min, ref.sigma_min / (mu * s), 1e-14, 0.0, "sigma_min for the model", c);
            fx_assert_close(th.lambda_max, ref.lambda_max * s, 1e-14, 0.0, "lambda_max for the model", c);
            /* with them: invariant */
            scaled_step(&m, s, th.sigma0, th.lambda_max, q, qdd, &o);
            fx_assert_close(o.sigma * mu * s, sigma, 1e-12, 0.0, "sigma mu s", c);
            fx_assert_close(o.lambda / s, lam0, 1e-12, 0.0, "lambda / s", c);
            for (j = 0; j < 6; ++j) {
                dsc = fmax(dsc, fabs(qdd[j] - qdd0[j]) / qmax);
                fx_assert_close(qdd[j], qdd0[j], 1e-12, 1e-12 * qmax, "qdd, thresholds for the model", j);
            }
            /* table1's thresholds as physical values: not invariant */
            scaled_step(&m, s, ref.sigma0, ref.lambda_max, q, qdd, &o);
            for (j = 0; j < 6; ++j) {
                dmax = fmax(dmax, fabs(qdd[j] - qdd0[j]) / qmax);
            }
            print_message("%s, s %g, mu %g: sigma x mu s %.6g, sigma / sigma0 %.4g; thresholds for the model: "
                          "qdd relative difference %.3g; unscaled: sigma / sigma0 %.4g, lambda / s %.4g vs %.4g, "
                          "qdd relative difference %.3g\n", cs == 0 ? "q_sing, defaults" : "q_reach, 2 sigma",
                          s, mu, o.sigma * mu * s, sigma / ref.sigma0, dsc, o.sigma / ref.sigma0, o.lambda / s,
                          lam0, dmax);
            assert_true(fabs(o.lambda / s - lam0) > 0.1 * lam0);
            assert_true(dmax > 1e-3);
        }
    }
}

/* Verifies: SBMS-TSK-016 */
static void test_rac_thresholds_for_model_reject_bad_arguments(void **state)
{
    /* NULL pointers, reference values out of their ranges (sigma0 > 0, lambda_max and
     * sigma_min >= 0, finite), a model without link mass or length: SBMS_E_ARG and out
     * untouched; the closed ends (lambda_max = sigma_min = 0) are valid */
    sbms_model_t m, bad;
    sbms_rac_thresholds_t ref = {2e-3, 0.05, 1e-3}, r, out;
    double M, L;
    int k;
    (void)state;
    fx_load_model("table1", &m);
    assert_int_equal(sbms_rac_thresholds_for_model(NULL, &ref, &out), SBMS_E_ARG);
    assert_int_equal(sbms_rac_thresholds_for_model(&m, &ref, NULL), SBMS_E_ARG);
    assert_int_equal(sbms_rac_model_scale(NULL, &M, &L), SBMS_E_ARG);
    assert_int_equal(sbms_rac_model_scale(&m, NULL, &L), SBMS_E_ARG);
    assert_int_equal(sbms_rac_model_scale(&m, &M, NULL), SBMS_E_ARG);
    for (k = 0; k < 8; ++k) {
        r = ref;
        switch (k) {
        case 7: r.lambda_max = INFINITY; break;
        case 0: r.sigma0 = 0.0; break;
        case 1: r.sigma0 = NAN; break;
        case 2: r.sigma0 = INFINITY; break;
        case 3: r.lambda_max = -1e-12; break;
        case 4: r.lambda_max = NAN; break;
        case 5: r.sigma_min = -1e-12; break;
        default: r.sigma_min = INFINITY; break;
        }
        memset(&out, 0x5a, sizeof out);
        if (sbms_rac_thresholds_for_model(&m, &r, &out) != SBMS_E_ARG) {
            fail_msg("case %d accepted", k);
        }
        assert_true(((const unsigned char *)&out)[0] == 0x5a);
    }
    r = ref;
    r.lambda_max = 0.0;
    r.sigma_min = 0.0;
    assert_int_equal(sbms_rac_thresholds_for_model(&m, &r, &out), SBMS_OK);
    assert_true(out.lambda_max == 0.0 && out.sigma_min == 0.0 && out.sigma0 == 2e-3);
    /* no link mass; no link length */
    bad = m;
    for (k = 1; k <= bad.n; ++k) {
        bad.body_mass[k] = 0.0;
    }
    assert_int_equal(sbms_rac_thresholds_for_model(&bad, NULL, &out), SBMS_E_ARG);
    bad = m;
    memset(bad.body_a, 0, sizeof bad.body_a);
    memset(bad.body_b, 0, sizeof bad.body_b);
    assert_int_equal(sbms_rac_model_scale(&bad, &M, &L), SBMS_E_ARG);
    bad = m;
    bad.n = 0;
    assert_int_equal(sbms_rac_model_scale(&bad, &M, &L), SBMS_E_ARG);
    bad.n = SBMS_MAX_DOF + 1;
    assert_int_equal(sbms_rac_model_scale(&bad, &M, &L), SBMS_E_ARG);
    /* an infinite link mass; an infinite link offset */
    bad = m;
    bad.body_mass[1] = INFINITY;
    assert_int_equal(sbms_rac_model_scale(&bad, &M, &L), SBMS_E_ARG);
    bad = m;
    bad.body_a[1][0] = INFINITY;
    assert_int_equal(sbms_rac_model_scale(&bad, &M, &L), SBMS_E_ARG);
    /* a valid reference that the scaling overflows: onelink's M L = 5 kg x 0.6 m is 120 times
     * smaller than table1's, so a sigma0 near the largest double becomes inf */
    fx_load_model("onelink", &bad);
    r = ref;
    r.sigma0 = DBL_MAX / 2.0;
    memset(&out, 0x5a, sizeof out);
    assert_int_equal(sbms_rac_thresholds_for_model(&bad, &r, &out), SBMS_E_ARG);
    assert_true(((const unsigned char *)&out)[0] == 0x5a);
    r = ref;
    r.sigma_min = DBL_MAX / 2.0;
    assert_int_equal(sbms_rac_thresholds_for_model(&bad, &r, &out), SBMS_E_ARG);
    r = ref;
    assert_int_equal(sbms_rac_thresholds_for_model(&bad, &r, &out), SBMS_OK);
    assert_true(fabs(out.sigma0 - 2e-3 * 120.0) <= 1e-15);
    /* table1 with lengths x 10 and masses x 100: sigma scaled by 1/1000, lambda by 10, so the
     * smallest positive sigma0 underflows to 0 and a lambda_max near the largest double
     * overflows */
    bad = m;
    fx_scale_model(&bad, 10.0, 100.0);
    r = ref;
    r.sigma0 = 4.9e-324;
    assert_true(r.sigma0 > 0.0);
    assert_int_equal(sbms_rac_thresholds_for_model(&bad, &r, &out), SBMS_E_ARG);
    r = ref;
    r.lambda_max = DBL_MAX / 2.0;
    assert_int_equal(sbms_rac_thresholds_for_model(&bad, &r, &out), SBMS_E_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_rac_commanded_task_acceleration_is_met_in_the_plant),
        cmocka_unit_test(test_rac_damped_least_squares_is_the_pseudo_inverse_without_damping),
        cmocka_unit_test(test_rac_reaction_null_space_leaves_the_base_angular_acceleration_zero),
        cmocka_unit_test(test_rac_reach_table1_tracks_the_line_and_the_predicted_base_rotation),
        cmocka_unit_test(test_rac_reaction_null_space_arm7_leaves_the_base_still),
        cmocka_unit_test(test_rac_line_through_a_dynamic_singularity_is_flagged_and_damped),
        cmocka_unit_test(test_rac_damping_thresholds_scale_with_the_arm),
        cmocka_unit_test(test_rac_thresholds_for_model_reject_bad_arguments),
    };
    return cmocka_run_group_tests_name("rac", tests, NULL, NULL);
}
