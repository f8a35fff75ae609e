/*
 * test_plant.c - the simulated plant (sim/plant.c) and its node pieces (sim/plant_node.c).
 *
 * Laws: total linear and angular momentum (inertial frame) conserved under any joint
 * torques; kinetic-energy change equal to the work of the torques, with an RK4 error that
 * falls as h^4; closed-form torque-free rigid-body motions; and agreement of the plant's
 * articulated-body algorithm with the core's reduced model (H*_q, c*, base acceleration).
 * Models come from models/<name>.json (tests run from the repository root).
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "sbms/dyn.h"
#include "sbms/model.h"
#include "support/fixtures.h"

#include "plant.h"
#include "plant_node.h"

/* ---------------------------------------------------------------- helpers */

static double norm3(const double a[3])
{
    return sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
}

static double dist3(const double a[3], const double b[3])
{
    const double d[3] = {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
    return norm3(d);
}

static double tau_limit(const sbms_model_t *m, int j)
{
    return (m->joint_limited[j] && m->joint_tau_max_Nm[j] < 1e3) ? m->joint_tau_max_Nm[j] : 20.0;
}

/* a random start: q in +-1 rad, qd in +-0.5 rad/s, a base pose and a base twist (so the
   total momentum is not zero) */
static void random_state(fx_rng_t *rng, int n, sbms_plant_state_t *x)
{
    double nq;
    int k;
    sbms_plant_state_rest(x);
    fx_uniform_vec(rng, x->q, n, -1.0, 1.0);
    fx_uniform_vec(rng, x->qd, n, -0.5, 0.5);
    fx_uniform_vec(rng, x->p_I_b, 3, -1.0, 1.0);
    fx_uniform_vec(rng, x->quat_I_b, 4, -1.0, 1.0);
    nq = sqrt(x->quat_I_b[0] * x->quat_I_b[0] + x->quat_I_b[1] * x->quat_I_b[1]
              + x->quat_I_b[2] * x->quat_I_b[2] + x->quat_I_b[3] * x->quat_I_b[3]);
    for (k = 0; k < 4; ++k) {
        x->quat_I_b[k] /= nq;
    }
    fx_uniform_vec(rng, x->v_b, 3, -0.1, 0.1);
    fx_uniform_vec(rng, x->w_b, 3, -0.1, 0.1);
}

/* largest drift of P and L (inertial) and of T - T0 - W over a run, and the scales */
typedef struct {
    double lin_drift, ang_drift, energy_err;
    double lin_scale, ang_scale, energy_scale;
} run_stats_t;

static void stats_update(run_stats_t *s, const sbms_plant_diag_t *d0, const sbms_plant_diag_t *d)
{
    double e;
    e = dist3(d->momentum_I, d0->momentum_I);
    s->lin_drift = e > s->lin_drift ? e : s->lin_drift;
    e = dist3(d->momentum_I + 3, d0->momentum_I + 3);
    s->ang_drift = e > s->ang_drift ? e : s->ang_drift;
    e = fabs(d->energy_J - d0->energy_J - d->work_J);
    s->energy_err = e > s->energy_err ? e : s->energy_err;
    s->lin_scale = d->body_lin_max > s->lin_scale ? d->body_lin_max : s->lin_scale;
    s->ang_scale = d->body_ang_max > s->ang_scale ? d->body_ang_max : s->ang_scale;
    s->energy_scale = d->energy_J > s->energy_scale ? d->energy_J : s->energy_scale;
}

/* articulated inertia about each joint at the plant's current state (kg m^2): the scale
   of torque that gives an acceleration of 1 rad/s^2 there */
static void joint_inertia_scale(const sbms_plant_t *plant, double D[])
{
    sbms_plant_aba_t aba;
    sbms_plant_state_t x;
    double twist[6];
    const double zero[SBMS_MAX_DOF] = {0};
    int j;
    sbms_plant_get_state(plant, &x);
    for (j = 0; j < 3; ++j) {
        twist[j] = x.v_b[j];
        twist[3 + j] = x.w_b[j];
    }
    assert_int_equal(sbms_plant_aba(&plant->params, x.q, x.qd, twist, zero, &aba), SBMS_OK);
    for (j = 0; j < plant->params.n; ++j) {
        D[j] = aba.D[j + 1];
    }
}

/* runs steps plant steps under arbitrary joint torques: random accelerations in +-3
   rad/s^2 (new every hold steps) with damping, scaled by the articulated inertia of each
   joint, so the arm moves at a few rad/s whatever its size */
static void run_random_torques(sbms_plant_t *plant, fx_rng_t *rng, long steps, int hold,
                               run_stats_t *stats)
{
    sbms_plant_diag_t d0, d;
    double tau[SBMS_MAX_DOF], u[SBMS_MAX_DOF], D[SBMS_MAX_DOF];
    sbms_plant_state_t x;
    const int n = plant->params.n;
    long k;
    int j;

    memset(stats, 0, sizeof *stats);
    assert_int_equal(sbms_plant_diagnose(plant, &d0), SBMS_OK);
    stats_update(stats, &d0, &d0);
    for (k = 0; k < steps; ++k) {
        if (k % hold == 0) {
            joint_inertia_scale(plant, D);
            fx_uniform_vec(rng, u, n, -1.5, 1.5);
        }
        sbms_plant_get_state(plant, &x);
        for (j = 0; j < n; ++j) {
            tau[j] = D[j] * (u[j] - 1.5 * x.qd[j]);
        }
        assert_int_equal(sbms_plant_step(plant, tau), SBMS_OK);
        assert_int_equal(sbms_plant_diagnose(plant, &d), SBMS_OK);
        stats_update(stats, &d0, &d);
    }
}

/* ---------------------------------------------------------------- conservation */

static void check_momentum_conserved(const char *name, uint64_t seed)
{
    sbms_model_t m;
    sbms_plant_t plant;
    sbms_plant_state_t x0;
    run_stats_t s;
    fx_rng_t rng;
    const sbms_plant_config_t cfg = {1e-3, SBMS_PLANT_RK4};

    /* arrange: any start (non-zero momentum), 3 s of random torques, new every 10 ms */
    fx_load_model(name, &m);
    fx_rng_seed(&rng, seed);
    fx_junk(&plant, sizeof plant);
    assert_int_equal(sbms_plant_init(&plant, &m, &cfg), SBMS_OK);
    random_state(&rng, m.n, &x0);
    assert_int_equal(sbms_plant_set_state(&plant, &x0), SBMS_OK);

    /* act */
    run_random_torques(&plant, &rng, 3000, 10, &s);

    /* assert: drift relative to the largest momentum one body carries during the run */
    print_message("      %s: |dP| %.3g N s (rel %.3g), |dL| %.3g N m s (rel %.3g), "
                  "max|T-T0-W| %.3g J (rel %.3g)\n", name, s.lin_drift, s.lin_drift / s.lin_scale,
                  s.ang_drift, s.ang_drift / s.ang_scale, s.energy_err,
                  s.energy_err / s.energy_scale);
    fx_assert_close(s.lin_drift / s.lin_scale, 0.0, 0.0, 1e-10, "linear momentum drift (rel)", 0);
    fx_assert_close(s.ang_drift / s.ang_scale, 0.0, 0.0, 1e-10, "angular momentum drift (rel)", 0);
    fx_assert_close(s.energy_err / s.energy_scale, 0.0, 0.0, 1e-10, "energy balance (rel)", 0);
}

/* Verifies: SBMS-PLT-001 */
static void test_plant_table1_conserves_momentum_under_random_torques(void **state)
{
    (void)state;
    check_momentum_conserved("table1", 11);
}

/* Verifies: SBMS-PLT-001 */
static void test_plant_arm7_conserves_momentum_under_random_torques(void **state)
{
    (void)state;
    check_momentum_conserved("arm7", 12);
}

/* Verifies: SBMS-PLT-001 */
static void test_plant_skew3_conserves_momentum_under_random_torques(void **state)
{
    (void)state;
    check_momentum_conserved("skew3", 13);
}

/* max |T - T0 - W| at the torque switching instants over 2 s, torques new every 0.1 s;
   *T_max (may be NULL) gets the largest T seen there */
static double energy_balance_error(const sbms_model_t *m, double dt, int integrator,
                                   double *T_max)
{
    sbms_plant_t plant;
    sbms_plant_state_t x0;
    sbms_plant_diag_t d0, d;
    const sbms_plant_config_t cfg = {dt, (sbms_plant_integrator_t)integrator};
    const long per_segment = lround(0.1 / dt);
    double tau[SBMS_MAX_DOF], D[SBMS_MAX_DOF], err = 0.0;
    fx_rng_t rng;
    long k;
    int seg, j;

    fx_rng_seed(&rng, 77);
    assert_int_equal(sbms_plant_init(&plant, m, &cfg), SBMS_OK);
    random_state(&rng, m->n, &x0);
    assert_int_equal(sbms_plant_set_state(&plant, &x0), SBMS_OK);
    assert_int_equal(sbms_plant_diagnose(&plant, &d0), SBMS_OK);
    joint_inertia_scale(&plant, D);
    for (seg = 0; seg < 20; ++seg) {
        /* accelerations of about +-1 rad/s^2, the same torques for every dt */
        for (j = 0; j < m->n; ++j) {
            tau[j] = fx_uniform(&rng, -1.0, 1.0) * D[j];
        }
        for (k = 0; k < per_segment; ++k) {
            assert_int_equal(sbms_plant_step(&plant, tau), SBMS_OK);
        }
        assert_int_equal(sbms_plant_diagnose(&plant, &d), SBMS_OK);
        if (fabs(d.energy_J - d0.energy_J - d.work_J) > err) {
            err = fabs(d.energy_J - d0.energy_J - d.work_J);
        }
        if (T_max != NULL && d.energy_J > *T_max) {
            *T_max = d.energy_J;
        }
    }
    return err;
}

/* Verifies: SBMS-PLT-001 */
static void test_plant_energy_change_equals_work_to_integrator_precision(void **state)
{
    sbms_model_t m;
    double e, T_max = 0.0;
    (void)state;

    /* arrange */
    fx_load_model("arm7", &m);

    /* act */
    e = energy_balance_error(&m, 1e-3, SBMS_PLANT_RK4, &T_max);

    /* assert: relative to the largest kinetic energy of the run */
    print_message("      arm7 dt 1e-3: max|T-T0-W| %.3g J, max T %.3g J (rel %.3g)\n", e, T_max,
                  e / T_max);
    fx_assert_close(e / T_max, 0.0, 0.0, 1e-10, "(T - T0 - W) / T_max", 0);
}

/* Verifies: SBMS-PLT-001 */
static void test_plant_energy_balance_error_falls_as_h4(void **state)
{
    sbms_model_t m;
    double e1, e2, e3;
    (void)state;

    /* arrange: steps large enough that the RK4 error stands far above rounding */
    fx_load_model("table1", &m);

    /* act */
    e1 = energy_balance_error(&m, 0.02, SBMS_PLANT_RK4, NULL);
    e2 = energy_balance_error(&m, 0.01, SBMS_PLANT_RK4, NULL);
    e3 = energy_balance_error(&m, 0.005, SBMS_PLANT_RK4, NULL);

    /* assert: ratio 2^4 = 16 per halving, within the asymptotic range */
    print_message("      table1 RK4: err(0.02) %.3g, err(0.01) %.3g, err(0.005) %.3g J; "
                  "ratios %.2f, %.2f\n", e1, e2, e3, e1 / e2, e2 / e3);
    assert_true(e3 > 1e-12);
    fx_assert_close(e1 / e2, 16.0, 0.25, 0.0, "err(h)/err(h/2)", 0);
    fx_assert_close(e2 / e3, 16.0, 0.15, 0.0, "err(h/2)/err(h/4)", 1);
}

/* Verifies: SBMS-PLT-001 */
static void test_plant_euler_options_are_first_order(void **state)
{
    sbms_model_t m;
    double s1, s2, e1, e2;
    (void)state;

    /* arrange */
    fx_load_model("table1", &m);

    /* act */
    s1 = energy_balance_error(&m, 2e-3, SBMS_PLANT_SEMI_EULER, NULL);
    s2 = energy_balance_error(&m, 1e-3, SBMS_PLANT_SEMI_EULER, NULL);
    e1 = energy_balance_error(&m, 2e-3, SBMS_PLANT_EULER, NULL);
    e2 = energy_balance_error(&m, 1e-3, SBMS_PLANT_EULER, NULL);

    /* assert: both converge, at first order (ratio about 2 per halving) */
    print_message("      semi-implicit Euler: %.3g -> %.3g J; explicit Euler: %.3g -> %.3g J\n",
                  s1, s2, e1, e2);
    fx_assert_close(s1 / s2, 2.0, 0.3, 0.0, "semi-implicit Euler ratio", 0);
    fx_assert_close(e1 / e2, 2.0, 0.3, 0.0, "explicit Euler ratio", 0);
}

/* ---------------------------------------------------------------- free rigid bodies */

/* n = 1 and everything on the z axis: an axisymmetric base (4, 4, 6 kg m^2, 50 kg), joint 1
   on its z axis 0.4 m above the CoM, an axisymmetric link (0.2, 0.2, 0.05 kg m^2, 5 kg)
   whose CoM lies 0.3 m further along the same axis, joint axis z. */
static void axisymmetric_pair(sbms_model_t *m)
{
    sbms_model_issue_t issue;
    memset(m, 0, sizeof *m);
    strcpy(m->name, "pair");
    m->n = 1;
    m->body_mass[0] = 50.0;
    m->body_inertia[0][0] = 4.0;
    m->body_inertia[0][4] = 4.0;
    m->body_inertia[0][8] = 6.0;
    m->body_b[0][2] = 0.4;
    m->body_mass[1] = 5.0;
    m->body_inertia[1][0] = 0.2;
    m->body_inertia[1][4] = 0.2;
    m->body_inertia[1][8] = 0.05;
    m->body_a[1][2] = 0.3;
    m->body_b[1][2] = 0.3;
    m->joint_axis[0][2] = 1.0;
    assert_int_equal(sbms_model_prepare(m, &issue), SBMS_OK);
}

/* Verifies: SBMS-PLT-002 */
static void test_plant_free_body_spin_about_principal_axis_matches_closed_form(void **state)
{
    /* with the joint torque-free and q = qd = 0, spin about the common symmetry axis z is a
       steady rotation of one rigid body: w constant, attitude quat = (cos(wt/2), 0, 0,
       sin(wt/2)), and a drift along z, p = v t, that the rotation leaves alone */
    sbms_model_t m;
    sbms_plant_t plant;
    sbms_plant_state_t x0, x;
    const sbms_plant_config_t cfg = {1e-3, SBMS_PLANT_RK4};
    const double w = 2.0, vz = 0.1, tau[1] = {0.0};
    double t;
    long k;
    (void)state;

    /* arrange */
    axisymmetric_pair(&m);
    assert_int_equal(sbms_plant_init(&plant, &m, &cfg), SBMS_OK);
    sbms_plant_state_rest(&x0);
    x0.w_b[2] = w;
    x0.v_b[2] = vz;
    assert_int_equal(sbms_plant_set_state(&plant, &x0), SBMS_OK);

    /* act: 5 s */
    for (k = 0; k < 5000; ++k) {
        assert_int_equal(sbms_plant_step(&plant, tau), SBMS_OK);
    }
    sbms_plant_get_state(&plant, &x);
    t = sbms_plant_time_s(&plant);

    /* assert */
    fx_assert_close(t, 5.0, 1e-15, 0.0, "t", 0);
    fx_assert_close(x.quat_I_b[0], cos(0.5 * w * t), 0.0, 1e-12, "quat", 0);
    fx_assert_close(x.quat_I_b[1], 0.0, 0.0, 1e-12, "quat", 1);
    fx_assert_close(x.quat_I_b[2], 0.0, 0.0, 1e-12, "quat", 2);
    fx_assert_close(x.quat_I_b[3], sin(0.5 * w * t), 0.0, 1e-12, "quat", 3);
    fx_assert_close(x.w_b[2], w, 0.0, 1e-12, "w_b", 2);
    fx_assert_close(norm3(x.w_b) - fabs(x.w_b[2]), 0.0, 0.0, 1e-12, "|w_b| off z", 0);
    fx_assert_close(x.p_I_b[0], 0.0, 0.0, 1e-12, "p_I_b", 0);
    fx_assert_close(x.p_I_b[1], 0.0, 0.0, 1e-12, "p_I_b", 1);
    fx_assert_close(x.p_I_b[2], vz * t, 0.0, 1e-12, "p_I_b", 2);
    fx_assert_close(x.v_b[2], vz, 0.0, 1e-12, "v_b", 2);
    fx_assert_close(x.q[0], 0.0, 0.0, 1e-12, "q", 0);
    fx_assert_close(x.qd[0], 0.0, 0.0, 1e-12, "qd", 0);
}

/* Verifies: SBMS-PLT-002 */
static void test_plant_free_axisymmetric_body_precesses_as_euler_equations_say(void **state)
{
    /* the same pair tumbling: each body is symmetric about z and the joint (torque-free,
       on z) transmits no z moment, so qd stays 0 and the pair is one axisymmetric rigid
       body with, about the system CoM, I1 = Ib1 + Il1 + mu d^2 (mu = mb ml / M, d = 0.7 m)
       and I3 = Ib3 + Il3. Euler's equations give w3 constant and (w1, w2) turning at
       lambda = (I3 - I1) w3 / I1 in the body frame. With zero total momentum the system
       CoM is at rest: v_b = -w x r_0g. */
    sbms_model_t m;
    sbms_plant_t plant;
    sbms_plant_state_t x0, x;
    sbms_plant_diag_t d0, d;
    const sbms_plant_config_t cfg = {1e-3, SBMS_PLANT_RK4};
    const double tau[1] = {0.0};
    const double mb = 50.0, ml = 5.0, dz = 0.7;
    const double mu = mb * ml / (mb + ml);
    const double I1 = 4.0 + 0.2 + mu * dz * dz, I3 = 6.0 + 0.05;
    const double A = 0.5, w3 = 2.0;
    const double lambda = (I3 - I1) * w3 / I1;
    const double r0g[3] = {0.0, 0.0, ml * dz / (mb + ml)};
    double wexp[3], vexp[3], t, max_werr = 0.0, max_L = 0.0, max_T = 0.0, max_q = 0.0;
    long k;
    (void)state;

    /* arrange */
    axisymmetric_pair(&m);
    assert_int_equal(sbms_plant_init(&plant, &m, &cfg), SBMS_OK);
    sbms_plant_state_rest(&x0);
    x0.w_b[0] = A;
    x0.w_b[2] = w3;
    x0.v_b[0] = -(x0.w_b[1] * r0g[2] - x0.w_b[2] * r0g[1]);
    x0.v_b[1] = -(x0.w_b[2] * r0g[0] - x0.w_b[0] * r0g[2]);
    x0.v_b[2] = -(x0.w_b[0] * r0g[1] - x0.w_b[1] * r0g[0]);
    assert_int_equal(sbms_plant_set_state(&plant, &x0), SBMS_OK);
    assert_int_equal(sbms_plant_diagnose(&plant, &d0), SBMS_OK);

    /* act: 10 s, compared with the closed form every step */
    for (k = 0; k < 10000; ++k) {
        assert_int_equal(sbms_plant_step(&plant, tau), SBMS_OK);
        sbms_plant_get_state(&plant, &x);
        assert_int_equal(sbms_plant_diagnose(&plant, &d), SBMS_OK);
        t = sbms_plant_time_s(&plant);
        wexp[0] = A * cos(lambda * t);
        wexp[1] = A * sin(lambda * t);
        wexp[2] = w3;
        if (dist3(x.w_b, wexp) > max_werr) {
            max_werr = dist3(x.w_b, wexp);
        }
        if (dist3(d.momentum_I + 3, d0.momentum_I + 3) > max_L) {
            max_L = dist3(d.momentum_I + 3, d0.momentum_I + 3);
        }
        if (fabs(d.energy_J - d0.energy_J) > max_T) {
            max_T = fabs(d.energy_J - d0.energy_J);
        }
        if (fabs(x.q[0]) + fabs(x.qd[0]) > max_q) {
            max_q = fabs(x.q[0]) + fabs(x.qd[0]);
        }
    }

    /* assert */
    vexp[0] = -(wexp[1] * r0g[2] - wexp[2] * r0g[1]);
    vexp[1] = -(wexp[2] * r0g[0] - wexp[0] * r0g[2]);
    vexp[2] = -(wexp[0] * r0g[1] - wexp[1] * r0g[0]);
    print_message("      precession: max|w - w_exact| %.3g rad/s, |dL| %.3g N m s, "
                  "|dT| %.3g J, |q|+|qd| %.3g\n", max_werr, max_L, max_T, max_q);
    fx_assert_close(max_werr, 0.0, 0.0, 1e-11, "|w - w_exact|", 0);
    fx_assert_close(dist3(x.v_b, vexp), 0.0, 0.0, 1e-12, "|v_b - v_exact|", 0);
    fx_assert_close(max_L, 0.0, 0.0, 1e-12 * norm3(d0.momentum_I + 3), "|L - L0|", 0);
    fx_assert_close(max_T, 0.0, 0.0, 1e-12 * d0.energy_J, "|T - T0|", 0);
    fx_assert_close(max_q, 0.0, 0.0, 1e-12, "|q| + |qd|", 0);
    fx_assert_close(norm3(d.momentum_I), 0.0, 0.0, 1e-12, "|P|", 0);
}

/* Verifies: SBMS-PLT-002 */
static void test_plant_onelink_torque_free_tumbling_keeps_momentum_and_energy(void **state)
{
    /* a generic torque-free tumble of the onelink model (joint free, link off-axis) */
    sbms_model_t m;
    sbms_plant_t plant;
    sbms_plant_state_t x0;
    sbms_plant_diag_t d0, d;
    const sbms_plant_config_t cfg = {1e-3, SBMS_PLANT_RK4};
    const double tau[1] = {0.0};
    double max_L = 0.0, max_P = 0.0, max_T = 0.0;
    long k;
    (void)state;

    /* arrange */
    fx_load_model("onelink", &m);
    assert_int_equal(sbms_plant_init(&plant, &m, &cfg), SBMS_OK);
    sbms_plant_state_rest(&x0);
    x0.w_b[0] = 0.3;
    x0.w_b[1] = -0.2;
    x0.w_b[2] = 0.8;
    x0.v_b[0] = 0.05;
    x0.qd[0] = 0.4;
    assert_int_equal(sbms_plant_set_state(&plant, &x0), SBMS_OK);
    assert_int_equal(sbms_plant_diagnose(&plant, &d0), SBMS_OK);

    /* act: 10 s */
    for (k = 0; k < 10000; ++k) {
        assert_int_equal(sbms_plant_step(&plant, tau), SBMS_OK);
        assert_int_equal(sbms_plant_diagnose(&plant, &d), SBMS_OK);
        max_P = fmax(max_P, dist3(d.momentum_I, d0.momentum_I));
        max_L = fmax(max_L, dist3(d.momentum_I + 3, d0.momentum_I + 3));
        max_T = fmax(max_T, fabs(d.energy_J - d0.energy_J));
    }

    /* assert: W stays 0, T and L constant (relative to their size) */
    print_message("      onelink torque-free: |dP| %.3g, |dL| %.3g, |dT| %.3g\n", max_P, max_L,
                  max_T);
    assert_true(d.work_J == 0.0);
    fx_assert_close(max_P, 0.0, 0.0, 1e-12 * norm3(d0.momentum_I), "|P - P0|", 0);
    fx_assert_close(max_L, 0.0, 0.0, 1e-12 * norm3(d0.momentum_I + 3), "|L - L0|", 0);
    fx_assert_close(max_T, 0.0, 0.0, 1e-12 * d0.energy_J, "|T - T0|", 0);
}

/* ---------------------------------------------------------------- agreement with the core */

/* plant ABA vs the core's H*_q, c*, base acceleration at random states; base_twist_given
   selects the core's zero-momentum twist (0) or a random given twist (1) */
static void check_against_core(int base_twist_given)
{
    double worst_qdd = 0.0, worst_acc = 0.0;
    int im;
    for (im = 0; im < FX_NUM_MODELS; ++im) {
        sbms_model_t m;
        sbms_plant_t plant;
        fx_rng_t rng;
        int trial;

        fx_load_model(fx_model_names[im], &m);
        assert_int_equal(sbms_plant_init(&plant, &m, NULL), SBMS_OK);
        fx_rng_seed(&rng, 1000u + (uint64_t)im + 100u * (uint64_t)base_twist_given);
        for (trial = 0; trial < 25; ++trial) {
            static sbms_dyn_ws_t ws;
            sbms_plant_aba_t aba;
            double q[SBMS_MAX_DOF], qd[SBMS_MAX_DOF], tau[SBMS_MAX_DOF], twist[6];
            double qdd_core[SBMS_MAX_DOF], acc_core[6], qdd_scale, acc_scale;
            int j;

            /* arrange */
            fx_uniform_vec(&rng, q, m.n, -FX_PI, FX_PI);
            fx_uniform_vec(&rng, qd, m.n, -1.0, 1.0);
            for (j = 0; j < m.n; ++j) {
                tau[j] = fx_uniform(&rng, -1.0, 1.0) * tau_limit(&m, j);
            }
            fx_uniform_vec(&rng, twist, 6, -0.3, 0.3);
            fx_junk(&ws, sizeof ws);
            fx_junk(&aba, sizeof aba);
            assert_int_equal(sbms_dyn_eval(&m, q, qd, base_twist_given ? twist : NULL, &ws),
                             SBMS_OK);
            assert_int_equal(sbms_dyn_factor(&ws.mass), SBMS_OK);
            assert_int_equal(sbms_dyn_forward(&ws.mass, &ws.bias, tau, qdd_core), SBMS_OK);
            assert_int_equal(sbms_dyn_base_accel(&ws.mass, &ws.bias, qdd_core, acc_core),
                             SBMS_OK);
            if (!base_twist_given) {
                memcpy(twist, ws.bias.base_twist, sizeof twist);
            }

            /* act */
            assert_int_equal(sbms_plant_aba(&plant.params, q, qd, twist, tau, &aba), SBMS_OK);

            /* assert: relative to the largest entry */
            qdd_scale = fx_max_abs(qdd_core, m.n);
            acc_scale = fx_max_abs(acc_core, 6);
            for (j = 0; j < m.n; ++j) {
                fx_assert_close(aba.qdd[j], qdd_core[j], 0.0, 1e-10 * qdd_scale, "qdd", j);
            }
            for (j = 0; j < 6; ++j) {
                fx_assert_close(aba.base_accel[j], acc_core[j], 0.0, 1e-10 * acc_scale,
                                "base_accel", j);
            }
            for (j = 0; j < m.n; ++j) {
                worst_qdd = fmax(worst_qdd, fabs(aba.qdd[j] - qdd_core[j]) / qdd_scale);
            }
            for (j = 0; j < 6; ++j) {
                worst_acc = fmax(worst_acc, fabs(aba.base_accel[j] - acc_core[j]) / acc_scale);
            }
        }
    }
    print_message("      %s: max rel. difference qdd %.3g, base acceleration %.3g\n",
                  base_twist_given ? "given base twist" : "zero momentum", worst_qdd, worst_acc);
}

/* Verifies: SBMS-DYN-007 */
static void test_plant_qdd_matches_core_reduced_model_at_zero_momentum(void **state)
{
    (void)state;
    check_against_core(0);
}

/* Verifies: SBMS-DYN-007 */
static void test_plant_qdd_matches_core_reduced_model_with_given_base_twist(void **state)
{
    (void)state;
    check_against_core(1);
}

/* Verifies: SBMS-DYN-002, SBMS-DYN-007 */
static void test_plant_zero_momentum_twist_matches_core(void **state)
{
    int im;
    (void)state;
    for (im = 0; im < FX_NUM_MODELS; ++im) {
        sbms_model_t m;
        sbms_plant_t plant;
        static sbms_dyn_ws_t ws;
        double q[SBMS_MAX_DOF], qd[SBMS_MAX_DOF], tw_plant[6], tw_core[6];
        fx_rng_t rng;
        int j;

        /* arrange */
        fx_load_model(fx_model_names[im], &m);
        fx_rng_seed(&rng, 55u + (uint64_t)im);
        fx_uniform_vec(&rng, q, m.n, -FX_PI, FX_PI);
        fx_uniform_vec(&rng, qd, m.n, -1.0, 1.0);
        assert_int_equal(sbms_plant_init(&plant, &m, NULL), SBMS_OK);
        assert_int_equal(sbms_dyn_eval(&m, q, qd, NULL, &ws), SBMS_OK);
        assert_int_equal(sbms_dyn_zero_momentum_twist(&ws.mass, qd, tw_core), SBMS_OK);

        /* act */
        assert_int_equal(sbms_plant_zero_momentum_twist(&plant.params, q, qd, tw_plant), SBMS_OK);

        /* assert */
        for (j = 0; j < 6; ++j) {
            fx_assert_close(tw_plant[j], tw_core[j], 0.0, 1e-12 * fx_max_abs(tw_core, 6),
                            "base twist", j);
        }
    }
}

/* Verifies: SBMS-DYN-002 */
static void test_plant_zero_momentum_start_has_zero_momentum(void **state)
{
    sbms_model_t m;
    sbms_plant_t plant;
    sbms_plant_state_t x;
    sbms_plant_diag_t d;
    double tw[6];
    fx_rng_t rng;
    int k;
    (void)state;

    /* arrange */
    fx_load_model("arm7", &m);
    fx_rng_seed(&rng, 9);
    assert_int_equal(sbms_plant_init(&plant, &m, NULL), SBMS_OK);
    random_state(&rng, m.n, &x);
    assert_int_equal(sbms_plant_zero_momentum_twist(&plant.params, x.q, x.qd, tw), SBMS_OK);
    for (k = 0; k < 3; ++k) {
        x.v_b[k] = tw[k];
        x.w_b[k] = tw[3 + k];
    }
    assert_int_equal(sbms_plant_set_state(&plant, &x), SBMS_OK);

    /* act */
    assert_int_equal(sbms_plant_diagnose(&plant, &d), SBMS_OK);

    /* assert */
    for (k = 0; k < 6; ++k) {
        fx_assert_close(d.momentum_I[k], 0.0, 0.0,
                        1e-13 * (k < 3 ? d.body_lin_max : d.body_ang_max), "momentum", k);
    }
}

/* ---------------------------------------------------------------- bad input */

/* Verifies: SBMS-PLT-003 */
static void test_plant_rejects_nonfinite_tau_and_keeps_state(void **state)
{
    sbms_model_t m;
    sbms_plant_t plant;
    double y_before[SBMS_PLANT_NY_MAX];
    double tau[SBMS_MAX_DOF] = {0};
    fx_rng_t rng;
    sbms_plant_state_t x;
    (void)state;

    /* arrange */
    fx_load_model("table1", &m);
    fx_rng_seed(&rng, 3);
    assert_int_equal(sbms_plant_init(&plant, &m, NULL), SBMS_OK);
    random_state(&rng, m.n, &x);
    assert_int_equal(sbms_plant_set_state(&plant, &x), SBMS_OK);
    assert_int_equal(sbms_plant_step(&plant, tau), SBMS_OK);
    memcpy(y_before, plant.y, sizeof y_before);
    tau[2] = NAN;

    /* act */
    assert_int_equal(sbms_plant_step(&plant, tau), SBMS_E_NONFINITE);

    /* assert */
    assert_true((plant.flags & SBMS_PLANT_FLAG_TAU_REJECTED) != 0u);
    assert_int_equal(plant.tau_rejected, 1);
    assert_int_equal(plant.steps, 1);
    assert_memory_equal(plant.y, y_before, sizeof y_before);

    /* and an infinite one; then a good step clears the flag */
    tau[2] = INFINITY;
    assert_int_equal(sbms_plant_step(&plant, tau), SBMS_E_NONFINITE);
    assert_int_equal(plant.tau_rejected, 2);
    tau[2] = 0.0;
    assert_int_equal(sbms_plant_step(&plant, tau), SBMS_OK);
    assert_int_equal(plant.flags, 0);
    assert_int_equal(plant.steps, 2);
}

/* Verifies: SBMS-PLT-003 */
static void test_plant_rejects_bad_configuration_model_and_state(void **state)
{
    sbms_model_t m, bad;
    sbms_plant_t plant;
    sbms_plant_state_t x;
    sbms_plant_config_t cfg = {0.0, SBMS_PLANT_RK4};
    (void)state;

    fx_load_model("table1", &m);
    assert_int_equal(sbms_plant_init(NULL, &m, NULL), SBMS_E_ARG);
    assert_int_equal(sbms_plant_init(&plant, NULL, NULL), SBMS_E_ARG);
    assert_int_equal(sbms_plant_init(&plant, &m, &cfg), SBMS_E_ARG);
    cfg.dt_s = NAN;
    assert_int_equal(sbms_plant_init(&plant, &m, &cfg), SBMS_E_ARG);
    cfg.dt_s = 1e-3;
    cfg.integrator = (sbms_plant_integrator_t)7;
    assert_int_equal(sbms_plant_init(&plant, &m, &cfg), SBMS_E_ARG);

    bad = m;
    bad.n = 0;
    assert_int_equal(sbms_plant_init(&plant, &bad, NULL), SBMS_E_SIZE);
    bad = m;
    bad.body_mass[3] = -1.0;
    assert_int_equal(sbms_plant_init(&plant, &bad, NULL), SBMS_E_MODEL);
    bad = m;
    bad.body_inertia[2][4] = -1.0;
    assert_int_equal(sbms_plant_init(&plant, &bad, NULL), SBMS_E_MODEL);
    bad = m;
    memset(bad.joint_axis[1], 0, sizeof bad.joint_axis[1]);
    assert_int_equal(sbms_plant_init(&plant, &bad, NULL), SBMS_E_MODEL);

    assert_int_equal(sbms_plant_init(&plant, &m, NULL), SBMS_OK);
    sbms_plant_state_rest(&x);
    x.qd[5] = NAN;
    assert_int_equal(sbms_plant_set_state(&plant, &x), SBMS_E_NONFINITE);
    sbms_plant_state_rest(&x);
    x.quat_I_b[0] = 0.0;
    assert_int_equal(sbms_plant_set_state(&plant, &x), SBMS_E_ARG);
}

/* ---------------------------------------------------------------- the node */

static void command_for(const sbms_state_t *s, int n, double tau_value, sbms_command_t *c)
{
    int j;
    memset(c, 0, sizeof *c);
    c->seq = s->seq;
    c->state_seq = s->seq;
    c->state_utime = s->utime;
    c->n = n;
    for (j = 0; j < n; ++j) {
        c->tau[j] = tau_value;
    }
}

/* Verifies: SBMS-PLT-010 */
static void test_plant_node_lockstep_by_direct_calls_validates_commands(void **state)
{
    static sbms_plant_node_t node;
    sbms_plant_node_config_t cfg;
    sbms_model_t m;
    sbms_state_t s;
    sbms_command_t c;
    (void)state;

    /* arrange: 5 exchanges of 2 steps of 1 ms */
    fx_load_model("table1", &m);
    sbms_plant_node_config_default(&cfg);
    cfg.substeps = 2;
    cfg.duration_s = 0.01;
    fx_junk(&node, sizeof node);
    assert_int_equal(sbms_plant_node_init(&node, &m, &cfg, NULL, NULL), 0);

    /* state 0; a stray answer is ignored, a wrong-n answer is rejected */
    assert_int_equal(sbms_plant_node_make_state(&node, 0, &s), 0);
    assert_int_equal(s.seq, 0);
    assert_int_equal(s.utime, 0);
    assert_int_equal(s.n, 6);
    command_for(&s, 6, 1.0, &c);
    c.state_seq = 7;
    assert_int_equal(sbms_plant_node_handle_command(&node, &c, 0.0), SBMS_PLANT_NODE_CMD_IGNORED);
    command_for(&s, 5, 1.0, &c);
    assert_int_equal(sbms_plant_node_handle_command(&node, &c, 0.0), SBMS_PLANT_NODE_CMD_REJECTED);
    command_for(&s, 6, 1.0, &c);
    assert_int_equal(sbms_plant_node_handle_command(&node, &c, 0.0), SBMS_PLANT_NODE_CMD_IGNORED);
    assert_int_equal(sbms_plant_node_advance(&node), 0);

    /* state 1 says the torque was rejected (zero torque: still at rest); NaN is rejected */
    assert_int_equal(sbms_plant_node_make_state(&node, 0, &s), 0);
    assert_int_equal(s.seq, 1);
    assert_int_equal(s.utime, 2000);
    assert_int_equal(s.flags, SBMS_PLANT_NODE_FLAG_REJECTED);
    assert_true(s.qd[0] == 0.0);
    command_for(&s, 6, NAN, &c);
    assert_int_equal(sbms_plant_node_handle_command(&node, &c, 0.0), SBMS_PLANT_NODE_CMD_REJECTED);
    assert_int_equal(sbms_plant_node_advance(&node), 0);

    /* state 2, then three good exchanges move the arm */
    while (!sbms_plant_node_done(&node)) {
        assert_int_equal(sbms_plant_node_make_state(&node, 0, &s), 0);
        command_for(&s, 6, 1.0, &c);
        assert_int_equal(sbms_plant_node_handle_command(&node, &c, 0.0),
                         SBMS_PLANT_NODE_CMD_APPLIED);
        assert_int_equal(sbms_plant_node_advance(&node), 0);
    }
    assert_int_equal(sbms_plant_node_make_state(&node, 1, &s), 0);

    /* assert */
    assert_int_equal(s.seq, 5);
    assert_int_equal(s.utime, 10000);
    assert_int_equal(s.flags, SBMS_PLANT_NODE_FLAG_FINAL);
    assert_true(s.qd[0] != 0.0);
    assert_int_equal(node.count.steps, 10);
    assert_int_equal(node.count.states_sent, 6);
    assert_int_equal(node.count.commands_received, 7);
    assert_int_equal(node.count.commands_applied, 3);
    assert_int_equal(node.count.commands_ignored, 2);
    assert_int_equal(node.count.commands_rejected, 2);
    fx_assert_close(s.energy_J - s.work_J, 0.0, 0.0, 1e-12, "T - W", 0);
}

/* in-process controller for the memq runs: a soft PD towards q = 0.3 on every state */
static lcm_t *g_memq;
static int g_replies;

static void pd_responder(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    sbms_state_t s;
    sbms_command_t c;
    uint8_t buf[512];
    int j, len;
    (void)channel;
    (void)user;
    assert_true(sbms_state_t_decode(rbuf->data, 0, (int)rbuf->data_size, &s) >= 0);
    if (s.flags & SBMS_PLANT_NODE_FLAG_FINAL) {
        return;
    }
    command_for(&s, s.n, 0.0, &c);
    for (j = 0; j < s.n; ++j) {
        c.tau[j] = 0.05 * (0.3 - s.q[j]) - 0.02 * s.qd[j];
    }
    len = sbms_command_t_encode(buf, 0, (int)sizeof buf, &c);
    assert_true(len > 0);
    assert_int_equal(lcm_publish(g_memq, "T_SBMS_COMMAND", buf, (unsigned int)len), 0);
    g_replies++;
}

static uint64_t memq_lockstep_run(const sbms_model_t *m, sbms_plant_node_t *node)
{
    sbms_plant_node_config_t cfg;
    lcm_subscription_t *sub;

    sbms_plant_node_config_default(&cfg);
    strcpy(cfg.prefix, "T_");
    cfg.duration_s = 0.2;
    cfg.substeps = 4;
    g_memq = lcm_create("memq://");
    assert_non_null(g_memq);
    g_replies = 0;
    sub = lcm_subscribe(g_memq, "T_SBMS_STATE", pd_responder, NULL);
    assert_non_null(sub);
    assert_int_equal(sbms_plant_node_init(node, m, &cfg, NULL, g_memq), 0);
    if (sbms_plant_node_run(node) != SBMS_PLANT_NODE_RUN_DONE) {
        fail_msg("run failed: %s", node->error);
    }
    sbms_plant_node_close(node);
    lcm_unsubscribe(g_memq, sub);
    lcm_destroy(g_memq);
    g_memq = NULL;
    return node->state_hash;
}

/* Verifies: SBMS-PLT-010 */
static void test_plant_node_lockstep_over_memq_is_deterministic(void **state)
{
    static sbms_plant_node_t a, b;
    sbms_model_t m;
    char summary[2048];
    (void)state;

    /* arrange */
    fx_load_model("arm7", &m);

    /* act: the same run twice */
    memq_lockstep_run(&m, &a);
    memq_lockstep_run(&m, &b);

    /* assert: 50 exchanges of 4 ms, every state answered, bit-identical states */
    sbms_plant_node_summary_json(&a, "duration", summary, sizeof summary);
    print_message("      %s\n", summary);
    assert_int_equal(a.count.steps, 200);
    assert_int_equal(a.count.states_sent, 51);
    assert_int_equal(a.count.commands_applied, 50);
    assert_int_equal(a.count.commands_ignored + a.count.commands_rejected, 0);
    assert_true(a.state_hash == b.state_hash);
    assert_memory_equal(a.plant.y, b.plant.y, sizeof a.plant.y);
    assert_true(fabs(a.plant.y[14]) > 1e-5);  /* q[0]: the arm did move */
    fx_assert_close(a.energy_err_J, 0.0, 0.0, 1e-10, "energy balance", 0);
}

/* Verifies: SBMS-PLT-009 */
static void test_plant_node_realtime_without_commands_holds_zero_torque(void **state)
{
    static sbms_plant_node_t node;
    sbms_plant_node_config_t cfg;
    sbms_plant_state_t x0;
    sbms_model_t m;
    lcm_t *lcm;
    (void)state;

    /* arrange: 30 ms of realtime with no controller, the arm moving at the start */
    fx_load_model("table1", &m);
    sbms_plant_node_config_default(&cfg);
    cfg.mode = SBMS_PLANT_NODE_REALTIME;
    cfg.duration_s = 0.03;
    sbms_plant_state_rest(&x0);
    x0.qd[0] = 0.2;
    lcm = lcm_create("memq://");
    assert_non_null(lcm);
    assert_int_equal(sbms_plant_node_init(&node, &m, &cfg, &x0, lcm), 0);

    /* act */
    assert_int_equal(sbms_plant_node_run(&node), SBMS_PLANT_NODE_RUN_DONE);
    sbms_plant_node_close(&node);
    lcm_destroy(lcm);

    /* assert: every step stale, so no work, and T constant */
    assert_int_equal(node.count.steps, 30);
    assert_int_equal(node.count.stale_steps, 30);
    assert_int_equal(node.count.states_sent, 31);
    assert_true(node.diag.work_J == 0.0);
    fx_assert_close(node.diag.energy_J, node.diag0.energy_J, 1e-12, 0.0, "T", 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_plant_table1_conserves_momentum_under_random_torques),
        cmocka_unit_test(test_plant_arm7_conserves_momentum_under_random_torques),
        cmocka_unit_test(test_plant_skew3_conserves_momentum_under_random_torques),
        cmocka_unit_test(test_plant_energy_change_equals_work_to_integrator_precision),
        cmocka_unit_test(test_plant_energy_balance_error_falls_as_h4),
        cmocka_unit_test(test_plant_euler_options_are_first_order),
        cmocka_unit_test(test_plant_free_body_spin_about_principal_axis_matches_closed_form),
        cmocka_unit_test(test_plant_free_axisymmetric_body_precesses_as_euler_equations_say),
        cmocka_unit_test(test_plant_onelink_torque_free_tumbling_keeps_momentum_and_energy),
        cmocka_unit_test(test_plant_qdd_matches_core_reduced_model_at_zero_momentum),
        cmocka_unit_test(test_plant_qdd_matches_core_reduced_model_with_given_base_twist),
        cmocka_unit_test(test_plant_zero_momentum_twist_matches_core),
        cmocka_unit_test(test_plant_zero_momentum_start_has_zero_momentum),
        cmocka_unit_test(test_plant_rejects_nonfinite_tau_and_keeps_state),
        cmocka_unit_test(test_plant_rejects_bad_configuration_model_and_state),
        cmocka_unit_test(test_plant_node_lockstep_by_direct_calls_validates_commands),
        cmocka_unit_test(test_plant_node_lockstep_over_memq_is_deterministic),
        cmocka_unit_test(test_plant_node_realtime_without_commands_holds_zero_torque),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
