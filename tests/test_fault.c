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

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_fault_sensor_bias_glitch_stuck_act_only_in_their_windows),
        cmocka_unit_test(test_fault_sensor_quantize_to_counts_and_noise_sigma),
        cmocka_unit_test(test_fault_actuator_lag_is_first_order_and_limits_apply_in_order),
        cmocka_unit_test(test_fault_parse_names_the_element_and_field),
        cmocka_unit_test(test_fault_payload_adds_mass_at_the_end_effector_and_momentum_is_conserved_after),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
