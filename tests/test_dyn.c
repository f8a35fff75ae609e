/*
 * test_dyn.c - the free-floating dynamics checked against physical laws and closed forms:
 * momentum and energy from per-body sums (eq. 1), zero momentum (eq. 3), H*_q symmetric
 * positive definite, c* against the Christoffel symbols of H*_q, power balance along a
 * simulated motion, momentum conservation of the full floating system, a one-link system
 * derived by hand, and every rejected input.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <string.h>

#include "sbms/dyn.h"
#include "sbms/la.h"
#include "support/fixtures.h"
#include "support/sbms_test.h"

/* ---- independent per-body quantities (eq. 1), from the kinematics only --------------- */

typedef struct {
    double P[3];   /* linear momentum */
    double L[3];   /* angular momentum about the base CoM */
    double T;      /* kinetic energy */
    double scale;  /* sum over bodies of m |v| + |I w|: the momentum scale of the motion */
} body_sums_t;

static void per_body_sums(const sbms_model_t *m, const sbms_kin_t *kin, const double twist[6],
                          const double qd[], body_sums_t *out)
{
    int i, j, k;
    memset(out, 0, sizeof *out);
    for (i = 0; i <= m->n; ++i) {
        double v[3], w[3], t[3], Ic[9], Iw[3], rv[3];
        sbms_la_cross(t, twist + 3, kin->r_b_com[i]);
        for (k = 0; k < 3; ++k) {
            v[k] = twist[k] + t[k];
            w[k] = twist[3 + k];
        }
        for (j = 0; j < i; ++j) { /* joints 0..i-1 move body i */
            double d[3];
            for (k = 0; k < 3; ++k) {
                d[k] = kin->r_b_com[i][k] - kin->p_b_joint[j][k];
            }
            sbms_la_cross(t, kin->z_b_joint[j], d);
            for (k = 0; k < 3; ++k) {
                v[k] += t[k] * qd[j];
                w[k] += kin->z_b_joint[j][k] * qd[j];
            }
        }
        {
            double R[9];
            assert_int_equal(sbms_kin_body_rotation(m, kin, i, R), SBMS_OK);
            sbms_la_mat3_rotate_sym(Ic, R, m->body_inertia[i]);
        }
        sbms_la_mat3_vec(Iw, Ic, w);
        sbms_la_cross(rv, kin->r_b_com[i], v);
        for (k = 0; k < 3; ++k) {
            out->P[k] += m->body_mass[i] * v[k];
            out->L[k] += Iw[k] + m->body_mass[i] * rv[k];
        }
        out->T += 0.5 * (m->body_mass[i] * sbms_la_dot3(v, v) + sbms_la_dot3(w, Iw));
        out->scale += m->body_mass[i] * sqrt(sbms_la_dot3(v, v)) + sqrt(sbms_la_dot3(Iw, Iw));
    }
}

static void random_state(fx_rng_t *rng, int n, double *q, double *qd, double *twist)
{
    fx_uniform_vec(rng, q, n, -FX_PI, FX_PI);
    fx_uniform_vec(rng, qd, n, -1.0, 1.0);
    if (twist != NULL) {
        fx_uniform_vec(rng, twist, 6, -0.5, 0.5);
    }
}

/* ---- momentum matrices and H*_q ------------------------------------------------------ */

/* Verifies: SBMS-DYN-001 */
static void test_dyn_momentum_equals_per_body_sums(void **state)
{
    /* checks H_b, H_bq, J_Tb, r_0g (through eq. 3's left side) and the energy of eq. 2 */
    sbms_model_t m;
    sbms_dyn_ws_t ws;
    double q[SBMS_MAX_DOF], qd[SBMS_MAX_DOF], twist[6], h[6], T;
    body_sums_t ref;
    fx_rng_t rng;
    int mi, trial, k;
    (void)state;
    fx_rng_seed(&rng, 31);
    for (mi = 0; mi < FX_NUM_MODELS; ++mi) {
        fx_load_model(fx_model_names[mi], &m);
        for (trial = 0; trial < 50; ++trial) {
            random_state(&rng, m.n, q, qd, twist);
            fx_junk(&ws, sizeof ws);

            assert_int_equal(sbms_dyn_eval(&m, q, qd, twist, &ws), SBMS_OK);
            assert_int_equal(sbms_dyn_momentum(&ws.mass, twist, qd, h), SBMS_OK);
            assert_int_equal(sbms_dyn_kinetic_energy(&ws.mass, twist, qd, &T), SBMS_OK);
            per_body_sums(&m, &ws.kin, twist, qd, &ref);

            for (k = 0; k < 3; ++k) {
                fx_assert_close(h[k], ref.P[k], 0.0, 1e-13 * ref.scale, "P", k);
                fx_assert_close(h[3 + k], ref.L[k], 0.0, 1e-13 * ref.scale, "L", k);
            }
            fx_assert_close(T, ref.T, 1e-13, 1e-15, "T", trial);
        }
    }
}

/* Verifies: SBMS-DYN-002 */
static void test_dyn_zero_momentum_twist_zeroes_momentum(void **state)
{
    sbms_model_t m;
    sbms_dyn_ws_t ws;
    double q[SBMS_MAX_DOF], qd[SBMS_MAX_DOF], twist[6];
    body_sums_t ref;
    fx_rng_t rng;
    int mi, trial, k;
    (void)state;
    fx_rng_seed(&rng, 32);
    for (mi = 0; mi < FX_NUM_MODELS; ++mi) {
        fx_load_model(fx_model_names[mi], &m);
        for (trial = 0; trial < 50; ++trial) {
            random_state(&rng, m.n, q, qd, NULL);

            assert_int_equal(sbms_dyn_eval(&m, q, qd, NULL, &ws), SBMS_OK);
            assert_int_equal(sbms_dyn_zero_momentum_twist(&ws.mass, qd, twist), SBMS_OK);
            per_body_sums(&m, &ws.kin, twist, qd, &ref);

            for (k = 0; k < 3; ++k) {
                fx_assert_close(ref.P[k], 0.0, 0.0, 1e-14 * ref.scale, "P", k);
                fx_assert_close(ref.L[k], 0.0, 0.0, 1e-14 * ref.scale, "L", k);
                /* the bias reports the twist it used */
                fx_assert_close(ws.bias.base_twist[k], twist[k], 0.0, 0.0, "bias twist", k);
            }
        }
    }
}

/* Verifies: SBMS-DYN-003 */
static void test_dyn_hstar_symmetric_positive_definite_and_gives_energy(void **state)
{
    /* with zero momentum the kinetic energy is (1/2) qd^T H*_q qd */
    sbms_model_t m;
    sbms_dyn_ws_t ws;
    double q[SBMS_MAX_DOF], qd[SBMS_MAX_DOF], twist[6], Hq[SBMS_MAX_DOF][SBMS_MAX_DOF];
    body_sums_t ref;
    fx_rng_t rng;
    int mi, trial, i, j;
    (void)state;
    fx_rng_seed(&rng, 33);
    for (mi = 0; mi < FX_NUM_MODELS; ++mi) {
        fx_load_model(fx_model_names[mi], &m);
        for (trial = 0; trial < 50; ++trial) {
            double quad = 0.0;
            random_state(&rng, m.n, q, qd, NULL);

            assert_int_equal(sbms_dyn_eval(&m, q, qd, NULL, &ws), SBMS_OK);
            assert_int_equal(sbms_dyn_factor(&ws.mass), SBMS_OK);
            assert_int_equal(sbms_dyn_zero_momentum_twist(&ws.mass, qd, twist), SBMS_OK);
            assert_int_equal(sbms_dyn_joint_inertia(&ws.mass, Hq), SBMS_OK);
            per_body_sums(&m, &ws.kin, twist, qd, &ref);

            for (i = 0; i < m.n; ++i) {
                assert_true(ws.mass.Hstar_L[i][i] > 0.0);
                for (j = 0; j < m.n; ++j) {
                    assert_true(ws.mass.Hstar[i][j] == ws.mass.Hstar[j][i]);
                    quad += qd[i] * ws.mass.Hstar[i][j] * qd[j];
                }
                /* the base can only lighten a joint: H*_ii <= (H_q)_ii */
                assert_true(ws.mass.Hstar[i][i] <= Hq[i][i] * (1.0 + 1e-14));
            }
            fx_assert_close(0.5 * quad, ref.T, 1e-13, 1e-15, "qd^T H* qd / 2", trial);
        }
    }
}

/*
 * H_q, the joint inertia with the base held, from the per-body sums alone: with the base at
 * rest (zero twist) the kinetic energy of joint rates qd is qd^T H_q qd / 2, so
 * (H_q)_ii = 2 T(e_i) and (H_q)_ij = T(e_i + e_j) - T(e_i) - T(e_j).
 */
/* Verifies: SBMS-DYN-001 */
static void test_dyn_joint_inertia_equals_per_body_energy_with_base_held(void **state)
{
    static const double zero_twist[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
    sbms_model_t m;
    sbms_dyn_ws_t ws;
    double q[SBMS_MAX_DOF], qd[SBMS_MAX_DOF], Hq[SBMS_MAX_DOF][SBMS_MAX_DOF], Ti[SBMS_MAX_DOF];
    body_sums_t ref;
    fx_rng_t rng;
    int mi, trial, i, j;
    (void)state;
    fx_rng_seed(&rng, 37);
    for (mi = 0; mi < FX_NUM_MODELS; ++mi) {
        fx_load_model(fx_model_names[mi], &m);
        for (trial = 0; trial < 10; ++trial) {
            double scale = 0.0;
            random_state(&rng, m.n, q, qd, NULL);
            assert_int_equal(sbms_dyn_eval(&m, q, qd, NULL, &ws), SBMS_OK);
            fx_junk(Hq, sizeof Hq);

            assert_int_equal(sbms_dyn_joint_inertia(&ws.mass, Hq), SBMS_OK);

            memset(qd, 0, sizeof qd);
            for (i = 0; i < m.n; ++i) {
                qd[i] = 1.0;
                per_body_sums(&m, &ws.kin, zero_twist, qd, &ref);
                qd[i] = 0.0;
                Ti[i] = ref.T;
                scale = fmax(scale, 2.0 * ref.T);
            }
            for (i = 0; i < m.n; ++i) {
                fx_assert_close(Hq[i][i], 2.0 * Ti[i], 0.0, 1e-13 * scale, "(H_q)_ii", i);
                for (j = i + 1; j < m.n; ++j) {
                    qd[i] = qd[j] = 1.0;
                    per_body_sums(&m, &ws.kin, zero_twist, qd, &ref);
                    qd[i] = qd[j] = 0.0;
                    fx_assert_close(Hq[i][j], ref.T - Ti[i] - Ti[j], 0.0, 1e-13 * scale, "(H_q)_ij", SBMS_MAX_DOF * i + j);
                    assert_true(Hq[j][i] == Hq[i][j]);
                }
                /* nothing beyond n x n is written */
                if (m.n < SBMS_MAX_DOF) {
                    assert_true(sbms_test_is_junk(&Hq[i][m.n], sizeof Hq[i][m.n]));
                }
            }
            if (m.n < SBMS_MAX_DOF) {
                assert_true(sbms_test_is_junk(Hq[m.n], sizeof Hq[m.n]));
            }
        }
    }
}

/* Verifies: SBMS-CORE-004 */
static void test_dyn_joint_inertia_rejects_null_and_bad_sizes_before_writing(void **state)
{
    sbms_model_t m;
    static sbms_dyn_ws_t ws;
    double q[6] = {0.1, -0.2, 0.3, -0.4, 0.5, -0.6}, qd[6] = {0};
    double Hq[SBMS_MAX_DOF][SBMS_MAX_DOF];
    (void)state;
    fx_load_model("table1", &m);
    assert_int_equal(sbms_dyn_eval(&m, q, qd, NULL, &ws), SBMS_OK);
    fx_junk(Hq, sizeof Hq);

    assert_int_equal(sbms_dyn_joint_inertia(NULL, Hq), SBMS_E_ARG);
    assert_int_equal(sbms_dyn_joint_inertia(&ws.mass, NULL), SBMS_E_ARG);
    ws.mass.n = 0;
    assert_int_equal(sbms_dyn_joint_inertia(&ws.mass, Hq), SBMS_E_ARG);
    ws.mass.n = SBMS_MAX_DOF + 1;
    assert_int_equal(sbms_dyn_joint_inertia(&ws.mass, Hq), SBMS_E_ARG);
    assert_true(sbms_test_is_junk(Hq, sizeof Hq));
    ws.mass.n = 6;
    assert_int_equal(sbms_dyn_joint_inertia(&ws.mass, Hq), SBMS_OK);
    assert_false(sbms_test_is_junk(Hq[5], 6 * sizeof Hq[5][0]));
}

/*
 * A model changed after its preparation and prepared again: table1's links, diagonal in
 * their frames (sbms_model_prepare's links_inertia_diagonal = 1), get inertias with
 * off-diagonal entries (each diagonal inertia turned by a rotation about (1, 1, 1)/sqrt 3,
 * so still valid), and the model is prepared again. Its H*_q must give the kinetic energy
 * of the per-body sums of the new inertias, and H*_q and c* must equal, bit for bit, those
 * of the same model built afresh. With the flag of the first preparation the mass pass
 * would take the inertias as diagonal.
 */
/* Verifies: SBMS-MOD-011, SBMS-DYN-003 */
static void test_dyn_model_changed_and_prepared_again_gives_its_own_dynamics(void **state)
{
    const double c = cos(0.7), sn = sin(0.7), t = 1.0 - c, u = 1.0 / sqrt(3.0);
    /* Rodrigues' rotation about u (1, 1, 1) by 0.7 rad */
    const double Q[9] = {c + t * u * u, t * u * u - sn * u, t * u * u + sn * u,
                         t * u * u + sn * u, c + t * u * u, t * u * u - sn * u,
                         t * u * u - sn * u, t * u * u + sn * u, c + t * u * u};
    sbms_model_t m, fresh;
    static sbms_dyn_ws_t ws, wf;
    double q[SBMS_MAX_DOF], qd[SBMS_MAX_DOF], twist[6];
    body_sums_t ref;
    fx_rng_t rng;
    int b, i, j, k, trial;
    (void)state;
    fx_load_model("table1", &m);
    assert_int_equal(m.links_inertia_diagonal, 1);
    for (b = 1; b <= m.n; ++b) {
        double I[9];
        for (i = 0; i < 3; ++i) {
            for (j = 0; j < 3; ++j) {
                I[3 * i + j] = 0.0;
                for (k = 0; k < 3; ++k) {
                    I[3 * i + j] += Q[3 * i + k] * m.body_inertia[b][4 * k] * Q[3 * j + k];
                }
            }
        }
        I[3] = I[1];
        I[6] = I[2];
        I[7] = I[5];
        memcpy(m.body_inertia[b], I, sizeof I);
    }
    assert_int_equal(sbms_model_prepare(&m, NULL), SBMS_OK);
    assert_int_equal(m.links_inertia_diagonal, 0);
    /* the same model, built afresh */
    memset(&fresh, 0, sizeof fresh);
    memcpy(fresh.name, m.name, sizeof fresh.name);
    fresh.n = m.n;
    memcpy(fresh.body_mass, m.body_mass, sizeof fresh.body_mass);
    memcpy(fresh.body_inertia, m.body_inertia, sizeof fresh.body_inertia);
    memcpy(fresh.body_a, m.body_a, sizeof fresh.body_a);
    memcpy(fresh.body_b, m.body_b, sizeof fresh.body_b);
    memcpy(fresh.joint_axis, m.joint_axis, sizeof fresh.joint_axis);
    assert_int_equal(sbms_model_prepare(&fresh, NULL), SBMS_OK);

    fx_rng_seed(&rng, 38);
    for (trial = 0; trial < 50; ++trial) {
        double quad = 0.0;
        random_state(&rng, m.n, q, qd, NULL);

        assert_int_equal(sbms_dyn_eval(&m, q, qd, NULL, &ws), SBMS_OK);
        assert_int_equal(sbms_dyn_eval(&fresh, q, qd, NULL, &wf), SBMS_OK);

        assert_int_equal(sbms_dyn_zero_momentum_twist(&ws.mass, qd, twist), SBMS_OK);
        per_body_sums(&m, &ws.kin, twist, qd, &ref);
        for (i = 0; i < m.n; ++i) {
            for (j = 0; j < m.n; ++j) {
                quad += qd[i] * ws.mass.Hstar[i][j] * qd[j];
            }
            assert_memory_equal(ws.mass.Hstar[i], wf.mass.Hstar[i], (size_t)m.n * sizeof ws.mass.Hstar[i][0]);
        }
        assert_memory_equal(ws.bias.cstar, wf.bias.cstar, (size_t)m.n * sizeof ws.bias.cstar[0]);
        fx_assert_close(0.5 * quad, ref.T, 1e-13, 1e-15, "qd^T H* qd / 2", trial);
    }
}

/* ---- the velocity term ---------------------------------------------------------------- */

/* Verifies: SBMS-DYN-004 */
static void test_dyn_cstar_matches_christoffel_symbols_of_hstar(void **state)
{
    /* zero momentum: c*_i = sum_jk (dH*_ij/dq_k - 1/2 dH*_jk/dq_i) qd_j qd_k */
    static double dH[SBMS_MAX_DOF][SBMS_MAX_DOF][SBMS_MAX_DOF]; /* dH[k][i][j] */
    const double h = 1e-6;
    sbms_model_t m;
    sbms_dyn_ws_t ws, wp, wm;
    double q[SBMS_MAX_DOF], qd[SBMS_MAX_DOF], qp[SBMS_MAX_DOF];
    fx_rng_t rng;
    int mi, trial, i, j, k;
    (void)state;
    fx_rng_seed(&rng, 34);
    for (mi = 0; mi < FX_NUM_MODELS; ++mi) {
        fx_load_model(fx_model_names[mi], &m);
        for (trial = 0; trial < 10; ++trial) {
            double cmax;
            random_state(&rng, m.n, q, qd, NULL);
            assert_int_equal(sbms_dyn_eval(&m, q, qd, NULL, &ws), SBMS_OK);
            for (k = 0; k < m.n; ++k) {
                memcpy(qp, q, sizeof qp);
                qp[k] = q[k] + h;
                assert_int_equal(sbms_dyn_eval(&m, qp, qd, NULL, &wp), SBMS_OK);
                qp[k] = q[k] - h;
                assert_int_equal(sbms_dyn_eval(&m, qp, qd, NULL, &wm), SBMS_OK);
                for (i = 0; i < m.n; ++i) {
                    for (j = 0; j < m.n; ++j) {
                        dH[k][i][j] = (wp.mass.Hstar[i][j] - wm.mass.Hstar[i][j]) / (2.0 * h);
                    }
                }
            }
            cmax = fx_max_abs(ws.bias.cstar, m.n);
            for (i = 0; i < m.n; ++i) {
                double c = 0.0;
                for (j = 0; j < m.n; ++j) {
                    for (k = 0; k < m.n; ++k) {
                        c += (dH[k][i][j] - 0.5 * dH[i][j][k]) * qd[j] * qd[k];
                    }
                }
                fx_assert_close(ws.bias.cstar[i], c, 0.0, 1e-7 * cmax + 1e-12, "c* vs Christoffel", i);
            }
        }
    }
}

/* joint accelerations of the zero-momentum system under tau */
static void reduced_accel(const sbms_model_t *m, const double *q, const double *qd, const double *tau,
                          double *qdd)
{
    static sbms_dyn_ws_t ws;
    assert_int_equal(sbms_dyn_eval(m, q, qd, NULL, &ws), SBMS_OK);
    assert_int_equal(sbms_dyn_factor(&ws.mass), SBMS_OK);
    assert_int_equal(sbms_dyn_forward(&ws.mass, &ws.bias, tau, qdd), SBMS_OK);
}

/* smooth torques of about unit joint acceleration: scaled by the joint inertias at q */
static double torque_scale[SBMS_MAX_DOF];

static void set_torque_scale(const sbms_model_t *m, const double *q)
{
    static sbms_dyn_ws_t ws;
    const double qd[SBMS_MAX_DOF] = {0};
    int j;
    assert_int_equal(sbms_dyn_eval(m, q, qd, NULL, &ws), SBMS_OK);
    for (j = 0; j < m->n; ++j) {
        torque_scale[j] = ws.mass.Hstar[j][j];
    }
}

static void smooth_torque(int n, double t, double *tau)
{
    int j;
    for (j = 0; j < n; ++j) {
        tau[j] = torque_scale[j] * ((1.0 + 0.1 * j) * sin(1.3 * t + 0.7 * j) + 0.3 * cos(3.1 * t * (1 + 0.1 * j)));
    }
}

static double reduced_energy(const sbms_model_t *m, const double *q, const double *qd)
{
    static sbms_dyn_ws_t ws;
    double twist[6], T;
    assert_int_equal(sbms_dyn_eval(m, q, qd, NULL, &ws), SBMS_OK);
    assert_int_equal(sbms_dyn_zero_momentum_twist(&ws.mass, qd, twist), SBMS_OK);
    assert_int_equal(sbms_dyn_kinetic_energy(&ws.mass, twist, qd, &T), SBMS_OK);
    return T;
}

/* Verifies: SBMS-DYN-004 */
static void test_dyn_power_balance_along_simulated_motion(void **state)
{
    /* d/dt (1/2 qd^T H* qd) = qd^T tau: energy change equals the work of the torques */
    const double dt = 1e-3;
    const int steps = 1000;
    sbms_model_t m;
    int mi, s, j, st;
    (void)state;
    for (mi = 0; mi < FX_NUM_MODELS; ++mi) {
        double x[2 * SBMS_MAX_DOF + 1] = {0}; /* q, qd, work */
        double k[4][2 * SBMS_MAX_DOF + 1];
        double T0, T1;
        int n, dim;
        fx_load_model(fx_model_names[mi], &m);
        n = m.n;
        dim = 2 * n + 1;
        for (j = 0; j < n; ++j) {
            x[j] = 0.3 * sin(1.0 + j);
            x[n + j] = 0.2 * cos(2.0 * j);
        }
        T0 = reduced_energy(&m, x, x + n);
        set_torque_scale(&m, x);
        for (s = 0; s < steps; ++s) {
            const double t = s * dt;
            const double cs[4] = {0.0, 0.5, 0.5, 1.0};
            for (st = 0; st < 4; ++st) {
                double xs[2 * SBMS_MAX_DOF + 1], tau[SBMS_MAX_DOF];
                int i;
                for (i = 0; i < dim; ++i) {
                    xs[i] = x[i] + ((st == 0) ? 0.0 : cs[st] * dt * k[st - 1][i]);
                }
                smooth_torque(n, t + cs[st] * dt, tau);
                for (i = 0; i < n; ++i) {
                    k[st][i] = xs[n + i];
                }
                reduced_accel(&m, xs, xs + n, tau, k[st] + n);
                k[st][2 * n] = 0.0;
                for (i = 0; i < n; ++i) {
                    k[st][2 * n] += xs[n + i] * tau[i];
                }
            }
            for (j = 0; j < dim; ++j) {
                x[j] += dt / 6.0 * (k[0][j] + 2.0 * k[1][j] + 2.0 * k[2][j] + k[3][j]);
            }
        }
        T1 = reduced_energy(&m, x, x + n);
        fx_assert_close(T1 - T0, x[2 * n], 1e-8, 1e-10 * (T0 + T1), "energy change vs work", mi);
        assert_true(fabs(x[2 * n]) > 1e-3); /* the torques did real work */
    }
}

/* ---- the full floating system with non-zero momentum -------------------------------- */

/* state: p_I (3), quat (4, w x y z), twist_b (6), q (n), qd (n) */
#define FULL_DIM(n) (13 + 2 * (n))

static void quat_to_R(const double *qt, double R[9])
{
    const double w = qt[0], x = qt[1], y = qt[2], z = qt[3];
    R[0] = 1 - 2 * (y * y + z * z); R[1] = 2 * (x * y - w * z);     R[2] = 2 * (x * z + w * y);
    R[3] = 2 * (x * y + w * z);     R[4] = 1 - 2 * (x * x + z * z); R[5] = 2 * (y * z - w * x);
    R[6] = 2 * (x * z - w * y);     R[7] = 2 * (y * z + w * x);     R[8] = 1 - 2 * (x * x + y * y);
}

static void full_derivative(const sbms_model_t *m, const double *x, const double *tau, double *dx)
{
    static sbms_dyn_ws_t ws;
    const int n = m->n;
    const double *qt = x + 3, *tw = x + 7, *q = x + 13, *qd = x + 13 + n;
    double R[9], acc[6];
    int k;
    quat_to_R(qt, R);
    assert_int_equal(sbms_dyn_eval(m, q, qd, tw, &ws), SBMS_OK);
    assert_int_equal(sbms_dyn_factor(&ws.mass), SBMS_OK);
    sbms_la_mat3_vec(dx, R, tw); /* dp/dt = R v0 */
    /* dquat/dt = 1/2 quat (x) (0, w0) */
    dx[3] = 0.5 * (-qt[1] * tw[3] - qt[2] * tw[4] - qt[3] * tw[5]);
    dx[4] = 0.5 * (qt[0] * tw[3] + qt[2] * tw[5] - qt[3] * tw[4]);
    dx[5] = 0.5 * (qt[0] * tw[4] + qt[3] * tw[3] - qt[1] * tw[5]);
    dx[6] = 0.5 * (qt[0] * tw[5] + qt[1] * tw[4] - qt[2] * tw[3]);
    assert_int_equal(sbms_dyn_forward(&ws.mass, &ws.bias, tau, dx + 13 + n), SBMS_OK);
    assert_int_equal(sbms_dyn_base_accel(&ws.mass, &ws.bias, dx + 13 + n, acc), SBMS_OK);
    for (k = 0; k < 6; ++k) {
        dx[7 + k] = acc[k];
    }
    for (k = 0; k < n; ++k) {
        dx[13 + k] = qd[k];
    }
}

/* inertial momentum [P_I; L_I about the inertial origin] and the single-body scale */
static void inertial_momentum(const sbms_model_t *m, const double *x, double h_I[6], double *scale)
{
    static sbms_dyn_ws_t ws;
    const int n = m->n;
    double R[9], hb[6], P[3], L[3], pxP[3];
    body_sums_t ref;
    int k;
    quat_to_R(x + 3, R);
    assert_int_equal(sbms_dyn_eval(m, x + 13, x + 13 + n, x + 7, &ws), SBMS_OK);
    assert_int_equal(sbms_dyn_momentum(&ws.mass, x + 7, x + 13 + n, hb), SBMS_OK);
    sbms_la_mat3_vec(P, R, hb);
    sbms_la_mat3_vec(L, R, hb + 3);
    sbms_la_cross(pxP, x, P);
    for (k = 0; k < 3; ++k) {
        h_I[k] = P[k];
        h_I[3 + k] = L[k] + pxP[k];
    }
    per_body_sums(m, &ws.kin, x + 7, x + 13 + n, &ref);
    *scale = ref.scale;
}

/* Verifies: SBMS-DYN-004, SBMS-DYN-007 */
static void test_dyn_full_system_conserves_inertial_momentum_with_given_twist(void **state)
{
    /* c* and the base acceleration for a given (non-zero-momentum) base twist: the
     * integrated floating system keeps its inertial momentum and its energy balance */
    const double dt = 1e-3;
    const int steps = 500;
    sbms_model_t m;
    fx_rng_t rng;
    int mi, s, st, j;
    (void)state;
    fx_rng_seed(&rng, 35);
    for (mi = 0; mi < FX_NUM_MODELS; ++mi) {
        double x[FULL_DIM(SBMS_MAX_DOF)], k[4][FULL_DIM(SBMS_MAX_DOF)];
        double h0[6], h1[6], scale, work = 0.0, T0, T1, T;
        static sbms_dyn_ws_t ws;
        int n, dim;
        fx_load_model(fx_model_names[mi], &m);
        n = m.n;
        dim = FULL_DIM(n);
        memset(x, 0, sizeof x);
        x[0] = 1.0; x[1] = -2.0; x[2] = 0.5;
        x[3] = 1.0;
        fx_uniform_vec(&rng, x + 7, 6, -0.3, 0.3);
        fx_uniform_vec(&rng, x + 13, n, -1.0, 1.0);
        fx_uniform_vec(&rng, x + 13 + n, n, -0.5, 0.5);
        inertial_momentum(&m, x, h0, &scale);
        set_torque_scale(&m, x + 13);
        assert_true(fx_max_abs(h0, 6) > 1e-3 * scale); /* really non-zero momentum */
        assert_int_equal(sbms_dyn_eval(&m, x + 13, x + 13 + n, x + 7, &ws), SBMS_OK);
        assert_int_equal(sbms_dyn_kinetic_energy(&ws.mass, x + 7, x + 13 + n, &T0), SBMS_OK);

        for (s = 0; s < steps; ++s) {
            const double cs[4] = {0.0, 0.5, 0.5, 1.0};
            double pw[4];
            for (st = 0; st < 4; ++st) {
                double xs[FULL_DIM(SBMS_MAX_DOF)], tau[SBMS_MAX_DOF];
                for (j = 0; j < dim; ++j) {
                    xs[j] = x[j] + ((st == 0) ? 0.0 : cs[st] * dt * k[st - 1][j]);
                }
                smooth_torque(n, (s + cs[st]) * dt, tau);
                full_derivative(&m, xs, tau, k[st]);
                pw[st] = 0.0;
                for (j = 0; j < n; ++j) {
                    pw[st] += xs[13 + n + j] * tau[j];
                }
            }
            for (j = 0; j < dim; ++j) {
                x[j] += dt / 6.0 * (k[0][j] + 2.0 * k[1][j] + 2.0 * k[2][j] + k[3][j]);
            }
            work += dt / 6.0 * (pw[0] + 2.0 * pw[1] + 2.0 * pw[2] + pw[3]);
            T = sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5] + x[6] * x[6]);
            for (j = 3; j < 7; ++j) {
                x[j] /= T;
            }
        }
        inertial_momentum(&m, x, h1, &scale);
        for (j = 0; j < 6; ++j) {
            fx_assert_close(h1[j], h0[j], 0.0, 1e-10 * scale, "inertial momentum", j);
        }
        assert_int_equal(sbms_dyn_eval(&m, x + 13, x + 13 + n, x + 7, &ws), SBMS_OK);
        assert_int_equal(sbms_dyn_kinetic_energy(&ws.mass, x + 7, x + 13 + n, &T1), SBMS_OK);
        fx_assert_close(T1 - T0, work, 1e-8, 1e-10 * (T0 + T1), "energy change vs work", mi);
    }
}

/* ---- a one-link system derived by hand ---------------------------------------------- */

/*
 * Planar two-body system: base (mass m0, I0 about z) and one link (m1, I1 about z) on a
 * joint with axis z at d along the base x axis; the link CoM is at l along the link's x.
 * Everything stays in the base CoM's xy plane. With reduced mass mu = m0 m1/(m0 + m1)
 * and r the vector base CoM -> link CoM, the angular momentum about the system CoM is
 *   L = A w0 + B qd,  A = I0 + I1 + mu (d^2 + l^2 + 2 d l cos q),  B = I1 + mu (l^2 + d l cos q),
 * and 2T = A w0^2 + 2 B w0 qd + C qd^2 with C = I1 + mu l^2. Zero momentum gives
 * w0 = -B qd / A and T = (C - B^2/A) qd^2 / 2, so
 *   H* = C - B^2 / A,
 *   c* = (1/2) d(H*)/dq qd^2 = mu d l sin q B (A - B) / A^2 qd^2.
 */
static void onelink_planar(sbms_model_t *m)
{
    sbms_model_issue_t issue;
    memset(m, 0, sizeof *m);
    m->n = 1;
    m->body_mass[0] = 50.0;
    m->body_inertia[0][0] = 4.0; m->body_inertia[0][4] = 5.0; m->body_inertia[0][8] = 6.0;
    m->body_b[0][0] = 0.4;
    m->body_mass[1] = 5.0;
    m->body_inertia[1][0] = 0.2; m->body_inertia[1][4] = 0.2; m->body_inertia[1][8] = 0.05;
    m->body_a[1][0] = 0.3;
    m->body_b[1][0] = 0.3;
    m->joint_axis[0][2] = 1.0;
    assert_int_equal(sbms_model_prepare(m, &issue), SBMS_OK);
}

/* Verifies: SBMS-DYN-006 */
static void test_dyn_one_link_matches_closed_form(void **state)
{
    const double m0 = 50.0, m1 = 5.0, I0 = 6.0, I1 = 0.05, d = 0.4, l = 0.3;
    const double mu = m0 * m1 / (m0 + m1);
    sbms_model_t m;
    sbms_dyn_ws_t ws;
    double Hq[SBMS_MAX_DOF][SBMS_MAX_DOF];
    int i;
    (void)state;
    onelink_planar(&m);
    for (i = 0; i < 24; ++i) {
        const double q = -FX_PI + i * (2.0 * FX_PI / 24.0), qd = 0.7;
        const double A = I0 + I1 + mu * (d * d + l * l + 2 * d * l * cos(q));
        const double B = I1 + mu * (l * l + d * l * cos(q));
        const double C = I1 + mu * l * l;
        const double H = C - B * B / A;
        const double c = mu * d * l * sin(q) * B * (A - B) / (A * A) * qd * qd;

        assert_int_equal(sbms_dyn_eval(&m, &q, &qd, NULL, &ws), SBMS_OK);
        assert_int_equal(sbms_dyn_joint_inertia(&ws.mass, Hq), SBMS_OK);

        fx_assert_close(ws.mass.Hstar[0][0], H, 1e-14, 0.0, "H*", i);
        fx_assert_close(ws.bias.cstar[0], c, 1e-12, 1e-16, "c*", i);
        fx_assert_close(ws.bias.base_twist[5], -B * qd / A, 1e-14, 0.0, "w0", i);
        fx_assert_close(Hq[0][0], I1 + m1 * l * l, 1e-14, 0.0, "H_q (base held: I1 + m1 l^2)", i);
        (void)C;
    }
}

/*
 * One link on a general axis k = (1, 2, 2)/3 with an inertia coupled in one plane only
 * (xz, then yz): with the base held, the link turns about k through the joint point p,
 * and Rot(k, q) leaves k fixed, so at every q
 *   H_q = k^T I k + m |k x a|^2
 * (the link's CoM at p + R a, at distance |k x a| from the axis), with k^T I k =
 * (I_xx + 4 I_yy + 4 I_zz + 4 I_xy + 4 I_xz + 8 I_yz) / 9.
 */
/* Verifies: SBMS-DYN-006 */
static void test_dyn_one_link_general_axis_coupled_inertia_matches_closed_form(void **state)
{
    const double k[3] = {1.0 / 3.0, 2.0 / 3.0, 2.0 / 3.0}, a[3] = {0.3, -0.1, 0.2}, m1 = 5.0;
    int variant, i;
    (void)state;
    for (variant = 0; variant < 2; ++variant) {
        /* off-diagonal entry xz (I[2], I[6]) or yz (I[5], I[7]) */
        const int e = (variant == 0) ? 2 : 5, et = (variant == 0) ? 6 : 7;
        const double off = 0.04;
        sbms_model_t m;
        sbms_model_issue_t issue;
        sbms_dyn_ws_t ws;
        double kIk, ka[3], d2, Hq[SBMS_MAX_DOF][SBMS_MAX_DOF];
        memset(&m, 0, sizeof m);
        m.n = 1;
        m.body_mass[0] = 50.0;
        m.body_inertia[0][0] = 4.0; m.body_inertia[0][4] = 5.0; m.body_inertia[0][8] = 6.0;
        m.body_b[0][2] = 0.5;
        m.body_mass[1] = m1;
        m.body_inertia[1][0] = 0.2; m.body_inertia[1][4] = 0.25; m.body_inertia[1][8] = 0.3;
        m.body_inertia[1][e] = off;
        m.body_inertia[1][et] = off;
        memcpy(m.body_a[1], a, sizeof a);
        m.body_b[1][0] = 0.3;
        memcpy(m.joint_axis[0], k, sizeof k);
        assert_int_equal(sbms_model_prepare(&m, &issue), SBMS_OK);
        kIk = (0.2 + 4.0 * 0.25 + 4.0 * 0.3 + (variant == 0 ? 4.0 : 8.0) * off) / 9.0;
        ka[0] = k[1] * a[2] - k[2] * a[1];
        ka[1] = k[2] * a[0] - k[0] * a[2];
        ka[2] = k[0] * a[1] - k[1] * a[0];
        d2 = ka[0] * ka[0] + ka[1] * ka[1] + ka[2] * ka[2];
        for (i = 0; i < 8; ++i) {
            const double q = -3.0 + 0.8 * i, qd = 0.5;
            assert_int_equal(sbms_dyn_eval(&m, &q, &qd, NULL, &ws), SBMS_OK);
            assert_int_equal(sbms_dyn_joint_inertia(&ws.mass, Hq), SBMS_OK);
            fx_assert_close(Hq[0][0], kIk + m1 * d2, 1e-14, 0.0, "H_q (k^T I k + m |k x a|^2)", 8 * variant + i);
            /* the base free can only lower the inertia the joint sees */
            assert_true(ws.mass.Hstar[0][0] > 0.0 && ws.mass.Hstar[0][0] < Hq[0][0]);
        }
    }
}

/*
 * I_g's factor meets a non-positive pivot at each of its three steps: a base inertia (set
 * after sbms_model_prepare, which would refuse it) indefinite in the xy plane, then in the
 * xz plane, then with a negative xx moment, with a link of 1e-3 kg and 1e-3 kg m^2 at the
 * base CoM (a = b = 0). Then I_g = I_0 + 1e-3 E, whose pivots are 1.001,
 * 1.001 - 4 / 1.001 < 0 (xy); 1.001, 1.001, 1.001 - 4 / 1.001 < 0 (xz); -1.999 (xx).
 */
/* Verifies: SBMS-DYN-003, SBMS-CORE-005 */
static void test_dyn_indefinite_system_inertia_fails_at_each_pivot(void **state)
{
    const double q = 0.3;
    int plane;
    (void)state;
    for (plane = 0; plane < 3; ++plane) {
        sbms_model_t m;
        sbms_model_issue_t issue;
        sbms_dyn_ws_t ws;
        memset(&m, 0, sizeof m);
        m.n = 1;
        m.body_mass[0] = 100.0;
        m.body_inertia[0][0] = 1.0; m.body_inertia[0][4] = 1.0; m.body_inertia[0][8] = 1.0;
        m.body_mass[1] = 1e-3;
        m.body_inertia[1][0] = 1e-3; m.body_inertia[1][4] = 1e-3; m.body_inertia[1][8] = 1e-3;
        m.joint_axis[0][2] = 1.0;
        assert_int_equal(sbms_model_prepare(&m, &issue), SBMS_OK);
        if (plane == 0) {
            m.body_inertia[0][1] = 2.0;
            m.body_inertia[0][3] = 2.0;
        } else if (plane == 1) {
            m.body_inertia[0][2] = 2.0;
            m.body_inertia[0][6] = 2.0;
        } else {
            m.body_inertia[0][0] = -2.0;
        }
        assert_int_equal(sbms_kin_forward(&m, &q, &ws.kin), SBMS_OK);
        assert_int_equal(sbms_dyn_mass(&m, &ws.kin, &ws.mass), SBMS_E_NOT_PD);
        /* the first pivot is the xx entry */
        fx_assert_close(ws.mass.Hb[0], (plane == 2) ? -1.999 : 1.001, 1e-15, 0.0, "H_b xx", plane);
    }
}

/* ---- rejected inputs ------------------------------------------------------------------ */

/* Verifies: SBMS-CORE-004, SBMS-CORE-005 */
static void test_dyn_rejects_nonfinite_and_mismatched_inputs(void **state)
{
    sbms_model_t m, m7;
    sbms_dyn_ws_t ws;
    double q[6] = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6}, qd[6] = {0, 0, 0, 0, 0, 0};
    double tw[6] = {0, 0, 0, 0, 0, 0}, tau[6] = {0, 0, 0, 0, 0, 0}, qdd[6], acc[6];
    (void)state;
    fx_load_model("table1", &m);
    fx_load_model("arm7", &m7);
    assert_int_equal(sbms_dyn_eval(&m, q, qd, NULL, &ws), SBMS_OK);

    qd[3] = NAN;
    assert_int_equal(sbms_dyn_eval(&m, q, qd, NULL, &ws), SBMS_E_NONFINITE);
    assert_int_equal(sbms_dyn_zero_momentum_twist(&ws.mass, qd, tw), SBMS_E_NONFINITE);
    qd[3] = 0.0;
    tw[4] = INFINITY;
    assert_int_equal(sbms_dyn_eval(&m, q, qd, tw, &ws), SBMS_E_NONFINITE);
    assert_int_equal(sbms_dyn_momentum(&ws.mass, tw, qd, acc), SBMS_E_NONFINITE);
    tw[4] = 0.0;
    q[0] = NAN;
    assert_int_equal(sbms_dyn_eval(&m, q, qd, NULL, &ws), SBMS_E_NONFINITE);
    q[0] = 0.1;

    /* forward dynamics needs the factor, and finite torques */
    assert_int_equal(sbms_dyn_eval(&m, q, qd, NULL, &ws), SBMS_OK);
    assert_int_equal(sbms_dyn_forward(&ws.mass, &ws.bias, tau, qdd), SBMS_E_ARG);
    assert_int_equal(sbms_dyn_factor(&ws.mass), SBMS_OK);
    tau[2] = NAN;
    assert_int_equal(sbms_dyn_forward(&ws.mass, &ws.bias, tau, qdd), SBMS_E_NONFINITE);
    qdd[0] = NAN;
    assert_int_equal(sbms_dyn_base_accel(&ws.mass, &ws.bias, qdd, acc), SBMS_E_NONFINITE);

    /* a workspace computed for another model */
    assert_int_equal(sbms_dyn_mass(&m7, &ws.kin, &ws.mass), SBMS_E_ARG);
    assert_int_equal(sbms_dyn_bias(&m7, &ws.kin, &ws.mass, qd, NULL, &ws.bias), SBMS_E_ARG);
    assert_int_equal(sbms_dyn_eval(NULL, q, qd, NULL, &ws), SBMS_E_ARG);
    assert_int_equal(sbms_dyn_eval(&m, q, qd, NULL, NULL), SBMS_E_ARG);
    m.n = 0;
    assert_int_equal(sbms_dyn_eval(&m, q, qd, NULL, &ws), SBMS_E_SIZE);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_dyn_momentum_equals_per_body_sums),
        cmocka_unit_test(test_dyn_zero_momentum_twist_zeroes_momentum),
        cmocka_unit_test(test_dyn_hstar_symmetric_positive_definite_and_gives_energy),
        cmocka_unit_test(test_dyn_joint_inertia_equals_per_body_energy_with_base_held),
        cmocka_unit_test(test_dyn_joint_inertia_rejects_null_and_bad_sizes_before_writing),
        cmocka_unit_test(test_dyn_model_changed_and_prepared_again_gives_its_own_dynamics),
        cmocka_unit_test(test_dyn_cstar_matches_christoffel_symbols_of_hstar),
        cmocka_unit_test(test_dyn_power_balance_along_simulated_motion),
        cmocka_unit_test(test_dyn_full_system_conserves_inertial_momentum_with_given_twist),
        cmocka_unit_test(test_dyn_one_link_matches_closed_form),
        cmocka_unit_test(test_dyn_one_link_general_axis_coupled_inertia_matches_closed_form),
        cmocka_unit_test(test_dyn_indefinite_system_inertia_fails_at_each_pivot),
        cmocka_unit_test(test_dyn_rejects_nonfinite_and_mismatched_inputs),
    };
    return cmocka_run_group_tests_name("dyn", tests, NULL, NULL);
}
