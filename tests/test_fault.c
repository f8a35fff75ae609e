/*
 * test_fault.c - the fault model (sim/fault.h) and the payload capture of the plant
 * (sbms_plant_add_tip_mass), against hand-derived values and physical laws.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "sbms/model.h"
#include "support/fixtures.h"

#include "fault.h"
#include "plant.h"

static sbms_fault_set_t g_fs;

/* parses a JSON array of faults for n joints; returns parse's status, err filled */
static int parse(const char *json, int n, char *err, size_t size)
{
    cJSON *root = cJSON_Parse(json);
    int rc;
    assert_non_null(root);
    sbms_fault_set_init(&g_fs, n, 7);
    rc = sbms_fault_set_parse(&g_fs, cJSON_GetObjectItem(root, "faults"), cJSON_GetObjectItem(root, "transport"),
                              err, size);
    cJSON_Delete(root);
    return rc;
}

static void state_at(sbms_state_t *m, double t_s, int n, double q)
{
    int j;
    memset(m, 0, sizeof *m);
    m->utime = (int64_t)llround(t_s * 1e6);
    m->n = n;
    for (j = 0; j < n; ++j) {
        m->q[j] = q + 0.1 * j;
        m->qd[j] = -q;
    }
}

/* Verifies: SBMS-FLT-002 */
static void test_fault_sensor_bias_glitch_stuck_act_only_in_their_windows(void **state)
{
    char err[256];
    sbms_state_t m;
    (void)state;
    assert_int_equal(parse("{\"faults\":[{\"type\":\"sensor.bias\",\"t0\":1,\"t1\":2,\"joints\":[1],\"q\":0.5},"
                           "{\"type\":\"sensor.glitch\",\"t0\":3,\"q\":0.25},"
                           "{\"type\":\"sensor.stuck\",\"t0\":4,\"t1\":5}]}", 3, err, sizeof err), 0);

    state_at(&m, 0.5, 3, 1.0);
    sbms_fault_apply_sensor(&g_fs, &m);
    assert_true(m.q[1] == 1.1);                 /* before the window: untouched */
    state_at(&m, 1.5, 3, 1.0);
    sbms_fault_apply_sensor(&g_fs, &m);
    assert_true(m.q[1] == 1.1 + 0.5 && m.q[0] == 1.0 && m.q[2] == 1.0 + 0.2);
    assert_true(g_fs.last_true.q[1] == 1.1);    /* the true reading is kept */
    state_at(&m, 2.0, 3, 1.0);                  /* t1 is outside [t0, t1) */
    sbms_fault_apply_sensor(&g_fs, &m);
    assert_true(m.q[1] == 1.1);

    state_at(&m, 3.2, 3, 1.0);                  /* the glitch: once, at the first sample */
    sbms_fault_apply_sensor(&g_fs, &m);
    assert_true(m.q[0] == 1.25);
    state_at(&m, 3.3, 3, 1.0);
    sbms_fault_apply_sensor(&g_fs, &m);
    assert_true(m.q[0] == 1.0);

    state_at(&m, 4.0, 3, 2.0);                  /* stuck: the first value in the window, kept */
    sbms_fault_apply_sensor(&g_fs, &m);
    state_at(&m, 4.5, 3, 3.0);
    sbms_fault_apply_sensor(&g_fs, &m);
    assert_true(m.q[0] == 2.0 && m.qd[2] == -2.0);
    state_at(&m, 5.0, 3, 3.0);
    sbms_fault_apply_sensor(&g_fs, &m);
    assert_true(m.q[0] == 3.0);
}

/* Verifies: SBMS-FLT-002 */
static void test_fault_sensor_quantize_to_counts_and_noise_sigma(void **state)
{
    char err[256];
    sbms_state_t m;
    const double step = 6.283185307179586 / 4096.0;
    double s1 = 0, s2 = 0;
    int k;
    (void)state;
    assert_int_equal(parse("{\"faults\":[{\"type\":\"sensor.quantize\",\"counts_per_rev\":4096}]}", 2, err,
                           sizeof err), 0);
    state_at(&m, 0.0, 2, 0.123456);
    sbms_fault_apply_sensor(&g_fs, &m);
    /* a whole number of counts, within half a count of the true value */
    assert_true(fabs(m.q[0] / step - floor(m.q[0] / step + 0.5)) < 1e-9);
    assert_true(fabs(m.q[0] - 0.123456) <= 0.5 * step);
    assert_true(m.qd[0] == -0.123456);

    assert_int_equal(parse("{\"faults\":[{\"type\":\"sensor.noise\",\"q_sigma\":0.01,\"qd_sigma\":0}]}", 1, err,
                           sizeof err), 0);
    for (k = 0; k < 20000; ++k) {
        state_at(&m, 1e-3 * k, 1, 0.0);
        sbms_fault_apply_sensor(&g_fs, &m);
        s1 += m.q[0];
        s2 += m.q[0] * m.q[0];
        assert_true(m.qd[0] == 0.0);
    }
    /* mean 0 (sd 7e-5), sd 0.01 (sd of the estimate 5e-5) */
    assert_true(fabs(s1 / 20000) < 3.5e-4);
    assert_true(fabs(sqrt(s2 / 20000) - 0.01) < 2.5e-4);
}

/* Verifies: SBMS-FLT-002 */
static void test_fault_actuator_lag_is_first_order_and_limits_apply_in_order(void **state)
{
    static sbms_plant_t plant;
    sbms_model_t model;
    char err[256];
    double in[SBMS_MAX_DOF] = {0}, out[SBMS_MAX_DOF];
    const double dt = 1e-3, T = 0.02, r = T / (T + dt);
    int k;
    (void)state;
    fx_load_model("table1", &model);
    assert_int_equal(sbms_plant_init(&plant, &model, NULL), SBMS_OK);

    /* lag: onset at 0 with 0 N m, then a unit step: y_k = 1 - r^k (backward Euler) */
    assert_int_equal(parse("{\"faults\":[{\"type\":\"actuator.lag\",\"tau_s\":0.02,\"joints\":[0]}]}", 6, err,
                           sizeof err), 0);
    sbms_fault_apply_actuator(&g_fs, &plant, dt, in, out);
    assert_true(out[0] == 0.0);
    in[0] = 1.0;
    in[1] = 1.0;
    for (k = 1; k <= 50; ++k) {
        sbms_fault_apply_actuator(&g_fs, &plant, dt, in, out);
        fx_assert_close(out[0], 1.0 - pow(r, k), 1e-12, 1e-15, "lag step response", k);
        assert_true(out[1] == 1.0);             /* other joints untouched */
    }

    /* bias, then scale, then a lower limit, then dead: in the order given */
    assert_int_equal(parse("{\"faults\":[{\"type\":\"actuator.bias\",\"tau\":1},"
                           "{\"type\":\"actuator.scale\",\"scale\":[2,2,2,2,2,-1]},"
                           "{\"type\":\"actuator.saturation\",\"tau_max\":5},"
                           "{\"type\":\"actuator.dead\",\"joints\":[3]}]}", 6, err, sizeof err), 0);
    for (k = 0; k < 6; ++k) {
        in[k] = 1.0 + k;
    }
    sbms_fault_apply_actuator(&g_fs, &plant, dt, in, out);
    assert_true(out[0] == 4.0);                 /* (1 + 1) 2 */
    assert_true(out[1] == 5.0);                 /* (2 + 1) 2 = 6, limited to 5 */
    assert_true(out[3] == 0.0);                 /* dead */
    assert_true(out[5] == -5.0);                /* (6 + 1) (-1) = -7, limited to -5 */
    assert_int_equal((int)g_fs.counters.steps_faulted, 1);
}

/* Verifies: SBMS-FLT-002, SBMS-ERR-001 */
static void test_fault_parse_names_the_element_and_field(void **state)
{
    char err[256];
    (void)state;
    assert_int_equal(parse("{\"faults\":[{\"type\":\"sensor.bias\"},{\"type\":\"sensor.noise\",\"q_sigma\":-1}]}", 2,
                           err, sizeof err), -1);
    assert_non_null(strstr(err, "faults[1].q_sigma"));
    assert_int_equal(parse("{\"faults\":[{\"type\":\"actuator.scale\",\"scale\":[1,2,3]}]}", 2, err, sizeof err), -1);
    assert_non_null(strstr(err, "faults[0].scale"));
    assert_int_equal(parse("{\"faults\":[{\"type\":\"sensor.bias\",\"t0\":2,\"t1\":1}]}", 2, err, sizeof err), -1);
    assert_non_null(strstr(err, "faults[0].t1"));
    assert_int_equal(parse("{\"faults\":[{\"type\":\"sensor.bias\",\"joints\":[2]}]}", 2, err, sizeof err), -1);
    assert_non_null(strstr(err, "faults[0].joints"));
    assert_int_equal(parse("{\"transport\":{\"state\":{\"delay_s\":0.001,\"jitter\":\"pink\"}}}", 2, err,
                           sizeof err), -1);
    assert_non_null(strstr(err, "transport.state.jitter"));
    assert_int_equal(parse("{\"transport\":{\"state\":{\"stalls\":[[1,2]],\"delay_s\":0.002}}}", 2, err, sizeof err),
                     0);
    assert_true(g_fs.have_net[0] && !g_fs.have_net[1]);
    assert_true(g_fs.net[0].delay_us == 2000 && g_fs.net[0].stalls[0].t1_us == 2000000);
}

/* Verifies: SBMS-IF-009, SBMS-ERR-001 */
static void test_fault_scenario_keys_known_and_unknown(void **state)
{
    static const char every_key[] =
        "{\"name\":\"a\",\"description\":\"b\",\"verifies\":[],\"seed\":1,\"run\":{},\"goals\":[],"
        "\"faults\":[],\"transport\":{},\"expect\":{},\"expected\":\"c\",\"fault\":\"d\",\"mode\":\"e\","
        "\"process\":[],\"netem\":\"f\",\"sil_args\":[]}";
    char err[256];
    cJSON *root;
    (void)state;

    root = cJSON_Parse(every_key);
    assert_non_null(root);
    assert_int_equal(sbms_fault_scenario_check_keys(root, err, sizeof err), 0);
    cJSON_Delete(root);
    /* a misspelt "faults": the plant would run without any */
    root = cJSON_Parse("{\"seed\":1,\"fualts\":[{\"type\":\"sensor.bias\",\"q\":0.01}]}");
    assert_non_null(root);
    assert_int_equal(sbms_fault_scenario_check_keys(root, err, sizeof err), -1);
    assert_string_equal(err, "fualts: unknown key");
    cJSON_Delete(root);
}

/* inertia of the last link about its end-effector point (body frame), 9 entries */
static void inertia_at_ee(const sbms_plant_params_t *pp, double out[9])
{
    const int L = pp->n;
    const double *b = pp->body_b[L];
    const double bb = b[0] * b[0] + b[1] * b[1] + b[2] * b[2];
    int i, j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            out[3 * i + j] = pp->body_inertia[L][3 * i + j]
                             + pp->body_mass_kg[L] * ((i == j ? bb : 0.0) - b[i] * b[j]);
        }
    }
}

/* Verifies: SBMS-FLT-002, SBMS-PLT-001 */
static void test_fault_payload_adds_mass_at_the_end_effector_and_momentum_is_conserved_after(void **state)
{
    static sbms_plant_t plant;
    sbms_model_t model;
    sbms_plant_state_t x;
    sbms_plant_diag_t d0, d1;
    const double Ip[9] = {0.05, 0, 0, 0, 0.05, 0.01, 0, 0.01, 0.04};
    double ee0[9], ee1[9], a0[3], b0[3], m0, mt0, tau[SBMS_MAX_DOF] = {0}, tw[6];
    int i, k, L;
    (void)state;
    fx_load_model("skew3", &model); /* last axis not along a: S changes too */
    assert_int_equal(sbms_plant_init(&plant, &model, NULL), SBMS_OK);
    L = plant.params.n;
    inertia_at_ee(&plant.params, ee0);
    memcpy(a0, plant.params.body_a[L], sizeof a0);
    memcpy(b0, plant.params.body_b[L], sizeof b0);
    m0 = plant.params.body_mass_kg[L];
    mt0 = plant.params.mass_total_kg;

    /* moving, zero total momentum */
    sbms_plant_state_rest(&x);
    for (i = 0; i < L; ++i) {
        x.q[i] = 0.2 * (i + 1);
        x.qd[i] = 0.3 * (i % 2 ? -1 : 1);
    }
    assert_int_equal(sbms_plant_zero_momentum_twist(&plant.params, x.q, x.qd, tw), SBMS_OK);
    for (i = 0; i < 3; ++i) {
        x.v_b[i] = tw[i];
        x.w_b[i] = tw[3 + i];
    }
    assert_int_equal(sbms_plant_set_state(&plant, &x), SBMS_OK);

    assert_int_equal(sbms_plant_add_tip_mass(&plant, 5.0, Ip), SBMS_OK);

    /* mass adds; joint -> end effector is the same vector; inertia about the end effector
       adds the payload's own (parallel axis theorem, the payload centred there) */
    fx_assert_close(plant.params.body_mass_kg[L], m0 + 5.0, 1e-15, 0, "mass", L);
    fx_assert_close(plant.params.mass_total_kg, mt0 + 5.0, 1e-15, 0, "total mass", 0);
    inertia_at_ee(&plant.params, ee1);
    for (i = 0; i < 3; ++i) {
        fx_assert_close(plant.params.body_a[L][i] + plant.params.body_b[L][i], a0[i] + b0[i], 1e-14, 1e-15, "a+b", i);
    }
    for (i = 0; i < 9; ++i) {
        fx_assert_close(ee1[i], ee0[i] + Ip[i], 1e-13, 1e-14, "I about the end effector", i);
    }

    /* joint L's motion subspace follows the moved CoM: S = [k; k x a_L] */
    {
        const double *k3 = plant.params.joint_axis[L - 1], *a = plant.params.body_a[L];
        const double kxa[3] = {k3[1] * a[2] - k3[2] * a[1], k3[2] * a[0] - k3[0] * a[2], k3[0] * a[1] - k3[1] * a[0]};
        for (i = 0; i < 3; ++i) {
            fx_assert_close(plant.params.joint_S[L - 1][3 + i], kxa[i], 1e-14, 1e-15, "S of the last joint", i);
        }
    }

    /* from then on the enlarged system conserves its (new) momentum under joint torques */
    assert_int_equal(sbms_plant_diagnose(&plant, &d0), SBMS_OK);
    for (k = 0; k < 500; ++k) {
        tau[0] = sin(0.01 * k);
        assert_int_equal(sbms_plant_step(&plant, tau), SBMS_OK);
    }
    assert_int_equal(sbms_plant_diagnose(&plant, &d1), SBMS_OK);
    for (i = 0; i < 6; ++i) {
        fx_assert_close(d1.momentum_I[i], d0.momentum_I[i], 0, 1e-10 * (d0.body_lin_max + d0.body_ang_max),
                        "momentum after the capture", i);
    }
    assert_int_equal(sbms_plant_add_tip_mass(&plant, -1.0, Ip), SBMS_E_ARG);
}


/* ---- the test's own kinematics (independent of sim/plant.c): body CoMs and frames ---- */

static void rot_axis(double R[9], const double k[3], double th)
{
    const double n = sqrt(k[0] * k[0] + k[1] * k[1] + k[2] * k[2]);
    const double x = k[0] / n, y = k[1] / n, z = k[2] / n, c = cos(th), s = sin(th), t = 1.0 - c;
    R[0] = t * x * x + c;     R[1] = t * x * y - s * z; R[2] = t * x * z + s * y;
    R[3] = t * x * y + s * z; R[4] = t * y * y + c;     R[5] = t * y * z - s * x;
    R[6] = t * x * z - s * y; R[7] = t * y * z + s * x; R[8] = t * z * z + c;
}

static void mul3(double C[9], const double A[9], const double B[9])
{
    int i, j, k;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            C[3 * i + j] = 0.0;
            for (k = 0; k < 3; ++k) {
                C[3 * i + j] += A[3 * i + k] * B[3 * k + j];
            }
        }
    }
}

static void mv3(double y[3], const double A[9], const double x[3])
{
    int i;
    for (i = 0; i < 3; ++i) {
        y[i] = A[3 * i] * x[0] + A[3 * i + 1] * x[1] + A[3 * i + 2] * x[2];
    }
}

/* CoM r[i] of every body, the last link's frame Rn and its end-effector point, for base
   pose (p, Rb) and joint angles q: R_{j+1} = R_j Rot(k_j, q_j), p_j = r_j + R_j b_j,
   r_{j+1} = p_j + R_{j+1} a_{j+1}, ee = r_n + R_n b_n */
static void fk(const sbms_plant_params_t *pp, const double p[3], const double Rb[9], const double q[],
               double r[][3], double Rn[9], double ee[3])
{
    double R[9], Rj[9], Rq[9], v[3];
    int i, j;
    memcpy(R, Rb, sizeof R);
    memcpy(r[0], p, sizeof r[0]);
    for (j = 0; j < pp->n; ++j) {
        mv3(v, R, pp->body_b[j]);
        rot_axis(Rq, pp->joint_axis[j], q[j]);
        mul3(Rj, R, Rq);
        memcpy(R, Rj, sizeof R);
        for (i = 0; i < 3; ++i) {
            r[j + 1][i] = r[j][i] + v[i];
        }
        mv3(v, R, pp->body_a[j + 1]);
        for (i = 0; i < 3; ++i) {
            r[j + 1][i] += v[i];
        }
    }
    memcpy(Rn, R, sizeof R);
    mv3(v, R, pp->body_b[pp->n]);
    for (i = 0; i < 3; ++i) {
        ee[i] = r[pp->n][i] + v[i];
    }
}

static void quat_rot(double R[9], const double qt[4])
{
    const double w = qt[0], x = qt[1], y = qt[2], z = qt[3];
    R[0] = 1 - 2 * (y * y + z * z); R[1] = 2 * (x * y - w * z);     R[2] = 2 * (x * z + w * y);
    R[3] = 2 * (x * y + w * z);     R[4] = 1 - 2 * (x * x + z * z); R[5] = 2 * (y * z - w * x);
    R[6] = 2 * (x * z - w * y);     R[7] = 2 * (y * z + w * x);     R[8] = 1 - 2 * (x * x + y * y);
}

/* the payload's centre r_p = ee + R_n com and the last link's frame, the state advanced by
   s along its velocities (q + s qd, p + s R_b v_b, R_b Rot(w_b, s |w_b|)) */
static void payload_at(const sbms_plant_params_t *pp, const sbms_plant_state_t *x, const double com[3], double s,
                       double rp[3], double Rn[9])
{
    double r[SBMS_MAX_BODIES][3], Rb[9], Rw[9], R[9], p[3], v[3], ee[3], q[SBMS_MAX_DOF];
    const double wn = sqrt(x->w_b[0] * x->w_b[0] + x->w_b[1] * x->w_b[1] + x->w_b[2] * x->w_b[2]);
    int i;
    quat_rot(Rb, x->quat_I_b);
    mv3(v, Rb, x->v_b);
    for (i = 0; i < 3; ++i) {
        p[i] = x->p_I_b[i] + s * v[i];
    }
    rot_axis(Rw, x->w_b, s * wn);
    mul3(R, Rb, Rw);
    for (i = 0; i < pp->n; ++i) {
        q[i] = x->q[i] + s * x->qd[i];
    }
    fk(pp, p, R, q, r, Rn, ee);
    mv3(v, Rn, com);
    for (i = 0; i < 3; ++i) {
        rp[i] = ee[i] + v[i];
    }
}

/* system CoM of the plant at a state (the test's kinematics, the plant's masses) */
static void system_com(const sbms_plant_params_t *pp, const sbms_plant_state_t *x, double com[3], double *m_out)
{
    double r[SBMS_MAX_BODIES][3], Rb[9], Rn[9], ee[3], m = 0.0;
    int i, k;
    quat_rot(Rb, x->quat_I_b);
    fk(pp, x->p_I_b, Rb, x->q, r, Rn, ee);
    com[0] = com[1] = com[2] = 0.0;
    for (i = 0; i <= pp->n; ++i) {
        m += pp->body_mass_kg[i];
        for (k = 0; k < 3; ++k) {
            com[k] += pp->body_mass_kg[i] * r[i][k];
        }
    }
    for (k = 0; k < 3; ++k) {
        com[k] /= m;
    }
    *m_out = m;
}

/* Verifies: SBMS-FLT-002, SBMS-PLT-001 */
static void test_fault_payload_with_com_offset_keeps_system_com_and_momentum(void **state)
{
    static sbms_plant_t plant;
    sbms_model_t model;
    sbms_plant_state_t x;
    sbms_plant_diag_t d0, d1, d2;
    const double mp = 5.0, com[3] = {0.15, -0.1, 0.2};
    const double Ip[9] = {0.05, 0, 0, 0, 0.05, 0.01, 0, 0.01, 0.04};
    const double h = 1e-5;
    double ee0[9], ee1[9], a0[3], b0[3], c0[3], c1[3], cw[3], m0, m1, rp[3], rpp[3], rpm[3], Rn[9], Rp[9], Rm[9];
    double vp[3], S[9], Rt[9], w[3], IpR[9], IpW[9], Iw[3], expect[6], tau[SBMS_MAX_DOF] = {0};
    const double rr = com[0] * com[0] + com[1] * com[1] + com[2] * com[2];
    int i, j, k, L;
    (void)state;
    fx_load_model("skew3", &model); /* last axis not along a: S changes too */
    assert_int_equal(sbms_plant_init(&plant, &model, NULL), SBMS_OK);
    L = plant.params.n;

    /* moving, off the origin, turned, with some momentum */
    sbms_plant_state_rest(&x);
    x.p_I_b[0] = 0.3;
    x.p_I_b[1] = -0.2;
    x.p_I_b[2] = 0.1;
    x.quat_I_b[0] = cos(0.2);
    x.quat_I_b[1] = sin(0.2) * 0.6;
    x.quat_I_b[3] = sin(0.2) * 0.8;
    for (i = 0; i < 3; ++i) {
        x.v_b[i] = 0.01 * (i + 1);
        x.w_b[i] = 0.02 * (i % 2 ? -1 : 1);
    }
    for (i = 0; i < L; ++i) {
        x.q[i] = 0.2 * (i + 1);
        x.qd[i] = 0.3 * (i % 2 ? -1 : 1);
    }
    assert_int_equal(sbms_plant_set_state(&plant, &x), SBMS_OK);
    sbms_plant_get_state(&plant, &x); /* the normalized quaternion */
    inertia_at_ee(&plant.params, ee0);
    memcpy(a0, plant.params.body_a[L], sizeof a0);
    memcpy(b0, plant.params.body_b[L], sizeof b0);
    system_com(&plant.params, &x, c0, &m0);
    assert_int_equal(sbms_plant_diagnose(&plant, &d0), SBMS_OK);

    /* the payload's centre and its velocity (central differences along the state's
       velocities), the last link's angular velocity from dR_n/dt R_n^T, before the capture */
    payload_at(&plant.params, &x, com, 0.0, rp, Rn);
    payload_at(&plant.params, &x, com, h, rpp, Rp);
    payload_at(&plant.params, &x, com, -h, rpm, Rm);
    for (i = 0; i < 3; ++i) {
        vp[i] = (rpp[i] - rpm[i]) / (2 * h);
    }
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            Rt[3 * i + j] = Rn[3 * j + i];
            Rp[3 * i + j] = (Rp[3 * i + j] - Rm[3 * i + j]) / (2 * h);
        }
    }
    mul3(S, Rp, Rt);
    w[0] = 0.5 * (S[7] - S[5]);
    w[1] = 0.5 * (S[2] - S[6]);
    w[2] = 0.5 * (S[3] - S[1]);
    /* its momentum as a rigid body: m v_p; about the origin r_p x m v_p + R_n I_p R_n^T w */
    mul3(IpR, Ip, Rt);
    mul3(IpW, Rn, IpR);
    mv3(Iw, IpW, w);
    for (i = 0; i < 3; ++i) {
        expect[i] = d0.momentum_I[i] + mp * vp[i];
    }
    expect[3] = d0.momentum_I[3] + mp * (rp[1] * vp[2] - rp[2] * vp[1]) + Iw[0];
    expect[4] = d0.momentum_I[4] + mp * (rp[2] * vp[0] - rp[0] * vp[2]) + Iw[1];
    expect[5] = d0.momentum_I[5] + mp * (rp[0] * vp[1] - rp[1] * vp[0]) + Iw[2];

    assert_int_equal(sbms_plant_add_payload(&plant, mp, com, Ip), SBMS_OK);

    /* the joint and the end-effector point stay put: a + b unchanged */
    for (i = 0; i < 3; ++i) {
        fx_assert_close(plant.params.body_a[L][i] + plant.params.body_b[L][i], a0[i] + b0[i], 1e-14, 1e-15, "a+b", i);
    }
    /* the system CoM: (m0 c0 + mp r_p) / (m0 + mp), by hand */
    system_com(&plant.params, &x, c1, &m1);
    fx_assert_close(m1, m0 + mp, 1e-15, 0, "system mass", 0);
    for (i = 0; i < 3; ++i) {
        cw[i] = (m0 * c0[i] + mp * rp[i]) / (m0 + mp);
        fx_assert_close(c1[i], cw[i], 0, 1e-13, "system CoM", i);
    }
    /* inertia about the end-effector point adds the payload's own and mp (|com|^2 E - com com^T) */
    inertia_at_ee(&plant.params, ee1);
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            const double add = Ip[3 * i + j] + mp * ((i == j ? rr : 0.0) - com[i] * com[j]);
            fx_assert_close(ee1[3 * i + j], ee0[3 * i + j] + add, 1e-13, 1e-14, "I about the end effector", 3 * i + j);
        }
    }
    /* the total momentum of plant and payload is the same across the capture */
    assert_int_equal(sbms_plant_diagnose(&plant, &d1), SBMS_OK);
    for (i = 0; i < 6; ++i) {
        fx_assert_close(d1.momentum_I[i], expect[i], 0, 1e-8 * (d0.body_lin_max + d0.body_ang_max + 1.0),
                        "momentum across the capture", i);
    }
    /* and the enlarged system conserves it under joint torques */
    for (k = 0; k < 500; ++k) {
        tau[0] = sin(0.01 * k);
        tau[L - 1] = 0.5 * cos(0.02 * k);
        assert_int_equal(sbms_plant_step(&plant, tau), SBMS_OK);
    }
    assert_int_equal(sbms_plant_diagnose(&plant, &d2), SBMS_OK);
    for (i = 0; i < 6; ++i) {
        fx_assert_close(d2.momentum_I[i], d1.momentum_I[i], 0, 1e-10 * (d1.body_lin_max + d1.body_ang_max),
                        "momentum after the capture", i);
    }
    {
        const double far[3] = {0.0, 2e3, 0.0}, bad[3] = {0.0, NAN, 0.0};
        assert_int_equal(sbms_plant_add_payload(&plant, 1.0, far, Ip), SBMS_E_ARG);
        assert_int_equal(sbms_plant_add_payload(&plant, 1.0, bad, Ip), SBMS_E_ARG);
        assert_int_equal(sbms_plant_add_payload(&plant, 1.0, NULL, Ip), SBMS_E_ARG);
    }
}

/* Verifies: SBMS-FLT-002 */
static void test_fault_payload_com_parsed_and_checked(void **state)
{
    char err[256];
    (void)state;
    assert_int_equal(parse("{\"faults\":[{\"type\":\"plant.payload\",\"t0\":1,\"mass\":2,\"com\":[0.1,-0.2,0.3]}]}", 3,
                           err, sizeof err), 0);
    assert_true(g_fs.f[0].com[0] == 0.1 && g_fs.f[0].com[1] == -0.2 && g_fs.f[0].com[2] == 0.3);
    assert_int_equal(parse("{\"faults\":[{\"type\":\"plant.payload\",\"mass\":2}]}", 3, err, sizeof err), 0);
    assert_true(g_fs.f[0].com[0] == 0.0 && g_fs.f[0].com[1] == 0.0 && g_fs.f[0].com[2] == 0.0);
    assert_int_equal(parse("{\"faults\":[{\"type\":\"plant.payload\",\"mass\":2,\"com\":[0.1,0.2]}]}", 3, err,
                           sizeof err), -1);
    assert_non_null(strstr(err, "faults[0].com"));
    assert_int_equal(parse("{\"faults\":[{\"type\":\"plant.payload\",\"mass\":2,\"com\":[0,11,0]}]}", 3, err,
                           sizeof err), -1);
    assert_non_null(strstr(err, "faults[0].com"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_fault_sensor_bias_glitch_stuck_act_only_in_their_windows),
        cmocka_unit_test(test_fault_sensor_quantize_to_counts_and_noise_sigma),
        cmocka_unit_test(test_fault_actuator_lag_is_first_order_and_limits_apply_in_order),
        cmocka_unit_test(test_fault_parse_names_the_element_and_field),
        cmocka_unit_test(test_fault_payload_adds_mass_at_the_end_effector_and_momentum_is_conserved_after),
        cmocka_unit_test(test_fault_payload_with_com_offset_keeps_system_com_and_momentum),
        cmocka_unit_test(test_fault_payload_com_parsed_and_checked),
        cmocka_unit_test(test_fault_scenario_keys_known_and_unknown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
