/*
 * test_kin.c - forward kinematics against the hand-derived table1 geometry.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <string.h>

#include "sbms/kin.h"
#include "support/fixtures.h"

static void assert_vec3(const double *got, double x, double y, double z, const char *what)
{
    fx_assert_close(got[0], x, 0.0, 1e-15, what, 0);
    fx_assert_close(got[1], y, 0.0, 1e-15, what, 1);
    fx_assert_close(got[2], z, 0.0, 1e-15, what, 2);
}

/* Verifies: SBMS-KIN-001 */
static void test_kin_table1_at_zero_matches_hand_geometry(void **state)
{
    /* links 1, 2 along z, link 3 along y, link 4 along z, links 5, 6 along y; 0.5 m each half */
    sbms_model_t m;
    sbms_kin_t kin;
    const double q[6] = {0, 0, 0, 0, 0, 0};
    (void)state;
    fx_load_model("table1", &m);
    fx_junk(&kin, sizeof kin);

    assert_int_equal(sbms_kin_forward(&m, q, &kin), SBMS_OK);

    assert_vec3(kin.p_b_joint[0], 0, 0, 0.5, "p1");
    assert_vec3(kin.r_b_com[1], 0, 0, 1.0, "r1");
    assert_vec3(kin.p_b_joint[1], 0, 0, 1.5, "p2");
    assert_vec3(kin.r_b_com[3], 0, 0.5, 2.5, "r3");
    assert_vec3(kin.r_b_com[4], 0, 1.0, 3.0, "r4");
    assert_vec3(kin.p_b_joint[5], 0, 2.0, 3.5, "p6");
    assert_vec3(kin.p_b_ee, 0, 3.0, 3.5, "ee");
    assert_vec3(kin.z_b_joint[1], 0, 1, 0, "z2");
}

/* Verifies: SBMS-KIN-001 */
static void test_kin_table1_first_joint_quarter_turn_rotates_arm(void **state)
{
    /* joint 1 is a yaw about the base z axis: (x, y) -> (-y, x) for everything above it */
    sbms_model_t m;
    sbms_kin_t kin;
    const double q[6] = {FX_PI / 2, 0, 0, 0, 0, 0};
    (void)state;
    fx_load_model("table1", &m);

    assert_int_equal(sbms_kin_forward(&m, q, &kin), SBMS_OK);

    assert_vec3(kin.p_b_ee, -3.0, 0, 3.5, "ee");
    assert_vec3(kin.z_b_joint[2], 0, 1, 0, "z3"); /* x axis turned to y */
}

/* Verifies: SBMS-KIN-001 */
static void test_kin_elbow_bend_moves_tip_on_a_circle(void **state)
{
    /* joint 2 (y axis at p2): the tip stays at its distance from p2 */
    sbms_model_t m;
    sbms_kin_t k0, k1;
    const double q0[6] = {0, 0, 0, 0, 0, 0};
    const double q1[6] = {0, 0.8, 0, 0, 0, 0};
    double d0 = 0, d1 = 0;
    int i;
    (void)state;
    fx_load_model("table1", &m);

    assert_int_equal(sbms_kin_forward(&m, q0, &k0), SBMS_OK);
    assert_int_equal(sbms_kin_forward(&m, q1, &k1), SBMS_OK);

    for (i = 0; i < 3; ++i) {
        d0 += (k0.p_b_ee[i] - k0.p_b_joint[1][i]) * (k0.p_b_ee[i] - k0.p_b_joint[1][i]);
        d1 += (k1.p_b_ee[i] - k1.p_b_joint[1][i]) * (k1.p_b_ee[i] - k1.p_b_joint[1][i]);
    }
    fx_assert_close(d1, d0, 1e-14, 0.0, "|ee - p2|^2", 0);
    fx_assert_close(k1.p_b_ee[1], k0.p_b_ee[1], 0.0, 1e-15, "ee y unchanged", 0);
}

/* Verifies: SBMS-KIN-001 */
static void test_kin_rotations_stay_orthonormal(void **state)
{
    sbms_model_t m;
    sbms_kin_t kin;
    double q[SBMS_MAX_DOF];
    fx_rng_t rng;
    int trial, b, i, j;
    (void)state;
    fx_load_model("arm7", &m);
    fx_rng_seed(&rng, 21);
    for (trial = 0; trial < 50; ++trial) {
        fx_uniform_vec(&rng, q, m.n, -FX_PI, FX_PI);
        assert_int_equal(sbms_kin_forward(&m, q, &kin), SBMS_OK);
        for (b = 0; b <= m.n; ++b) {
            const double *R = kin.R_b_body[b];
            for (i = 0; i < 3; ++i) {
                for (j = 0; j < 3; ++j) {
                    const double d = R[3 * i] * R[3 * j] + R[3 * i + 1] * R[3 * j + 1] + R[3 * i + 2] * R[3 * j + 2];
                    fx_assert_close(d, (i == j) ? 1.0 : 0.0, 0.0, 1e-14, "R R^T", 3 * i + j);
                }
            }
        }
    }
}

/* Verifies: SBMS-KIN-002 */
static void test_kin_joint_sine_and_cosine_agree_with_libm_to_one_ulp(void **state)
{
    /* one joint about z from the identity: R_1 = Rot(z, q) holds cos q and sin q exactly
     * as the kinematics computed them; checked against libm over a fine grid of angles in
     * +-4 pi, near every multiple of pi/4, and out to 1e5 rad (and beyond, where libm is
     * used), to one unit in the last place of a value of magnitude <= 1 (2^-52) */
    sbms_model_t m;
    sbms_kin_t kin;
    double q;
    int i;
    (void)state;
    fx_load_model("table1", &m);
    m.n = 1;
    m.joint_axis[0][0] = 0.0;
    m.joint_axis[0][1] = 0.0;
    m.joint_axis[0][2] = 1.0;
    for (i = -40000; i <= 40000; ++i) {
        q = (i < 20001 && i > -20001) ? 4.0 * FX_PI * (double)i / 20000.0 : 0.25 * FX_PI * (double)i + 1e-9 * (double)(i % 7);
        if (i % 1000 == 0) {
            q = 5.0 * (double)i + 0.3;  /* out to 2e5 rad */
        }
        assert_int_equal(sbms_kin_forward(&m, &q, &kin), SBMS_OK);
        fx_assert_close(kin.R_b_body[1][0], cos(q), 0.0, 0x1p-52, "cos q", i);
        fx_assert_close(kin.R_b_body[1][3], sin(q), 0.0, 0x1p-52, "sin q", i);
        fx_assert_close(kin.R_b_body[1][1], -sin(q), 0.0, 0x1p-52, "-sin q", i);
    }
}

/* Verifies: SBMS-KIN-001 */
static void test_kin_general_axis_in_a_coordinate_plane_turns_about_it(void **state)
{
    /* one link on an axis k = (0, 0.6, 0.8) (zero x component: a general axis, not a
     * coordinate one): R = Rot(k, q) leaves k fixed and turns e_x (normal to k) to
     * cos q e_x + sin q (k x e_x) = (cos q, 0.8 sin q, -0.6 sin q); the CoM at
     * p + R a with p = b_0 and a = 0.3 e_x */
    sbms_model_t m;
    sbms_model_issue_t issue;
    sbms_kin_t kin;
    int i;
    (void)state;
    memset(&m, 0, sizeof m);
    m.n = 1;
    m.body_mass[0] = 50.0;
    m.body_inertia[0][0] = 4.0; m.body_inertia[0][4] = 5.0; m.body_inertia[0][8] = 6.0;
    m.body_b[0][2] = 0.5;
    m.body_mass[1] = 5.0;
    m.body_inertia[1][0] = 0.2; m.body_inertia[1][4] = 0.25; m.body_inertia[1][8] = 0.3;
    m.body_a[1][0] = 0.3;
    m.body_b[1][0] = 0.3;
    m.joint_axis[0][1] = 0.6;
    m.joint_axis[0][2] = 0.8;
    assert_int_equal(sbms_model_prepare(&m, &issue), SBMS_OK);
    for (i = 0; i < 8; ++i) {
        const double q = -3.0 + 0.8 * i, c = cos(q), s = sin(q);
        const double *R = kin.R_b_body[1];
        assert_int_equal(sbms_kin_forward(&m, &q, &kin), SBMS_OK);
        fx_assert_close(R[0], c, 0.0, 1e-15, "R e_x, x", i);
        fx_assert_close(R[3], 0.8 * s, 0.0, 1e-15, "R e_x, y", i);
        fx_assert_close(R[6], -0.6 * s, 0.0, 1e-15, "R e_x, z", i);
        fx_assert_close(R[1] * 0.6 + R[2] * 0.8, 0.0, 0.0, 1e-15, "R k = k, x", i);
        fx_assert_close(R[4] * 0.6 + R[5] * 0.8, 0.6, 0.0, 1e-15, "R k = k, y", i);
        fx_assert_close(R[7] * 0.6 + R[8] * 0.8, 0.8, 0.0, 1e-15, "R k = k, z", i);
        assert_vec3(kin.z_b_joint[0], 0.0, 0.6, 0.8, "z1");
        assert_vec3(kin.p_b_joint[0], 0.0, 0.0, 0.5, "p1");
        assert_vec3(kin.r_b_com[1], 0.3 * c, 0.24 * s, 0.5 - 0.18 * s, "r1");
    }
}

/* Verifies: SBMS-KIN-001, SBMS-CORE-004, SBMS-CORE-005 */
static void test_kin_rejects_nonfinite_q_and_bad_size(void **state)
{
    sbms_model_t m;
    sbms_kin_t kin;
    double q[6] = {0, 0, NAN, 0, 0, 0};
    (void)state;
    fx_load_model("table1", &m);

    assert_int_equal(sbms_kin_forward(&m, q, &kin), SBMS_E_NONFINITE);
    q[2] = INFINITY;
    assert_int_equal(sbms_kin_forward(&m, q, &kin), SBMS_E_NONFINITE);
    q[2] = 0.0;
    assert_int_equal(sbms_kin_forward(NULL, q, &kin), SBMS_E_ARG);
    assert_int_equal(sbms_kin_forward(&m, NULL, &kin), SBMS_E_ARG);
    m.n = 0;
    assert_int_equal(sbms_kin_forward(&m, q, &kin), SBMS_E_SIZE);
    m.n = SBMS_MAX_DOF + 1;
    assert_int_equal(sbms_kin_forward(&m, q, &kin), SBMS_E_SIZE);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_kin_table1_at_zero_matches_hand_geometry),
        cmocka_unit_test(test_kin_table1_first_joint_quarter_turn_rotates_arm),
        cmocka_unit_test(test_kin_elbow_bend_moves_tip_on_a_circle),
        cmocka_unit_test(test_kin_rotations_stay_orthonormal),
        cmocka_unit_test(test_kin_joint_sine_and_cosine_agree_with_libm_to_one_ulp),
        cmocka_unit_test(test_kin_general_axis_in_a_coordinate_plane_turns_about_it),
        cmocka_unit_test(test_kin_rejects_nonfinite_q_and_bad_size),
    };
    return cmocka_run_group_tests_name("kin", tests, NULL, NULL);
}
