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


/* the reference kinematics, written out independently of kin.c: libm's sine and cosine,
 * Rot(k, q) by Rodrigues for every axis, R_j+1 = R_j Rot(k_j, q_j), p_j = r_j + R_j b_j,
 * r_j+1 = p_j + R_j+1 a_j+1, z_j = R_j k_j, ee = r_n + R_n b_n */
typedef struct {
    double R[SBMS_MAX_BODIES][9], r[SBMS_MAX_BODIES][3], p[SBMS_MAX_DOF][3], z[SBMS_MAX_DOF][3], ee[3];
} ref_kin_t;

static void ref_kin(const sbms_model_t *m, const double *q, ref_kin_t *o)
{
    int j, a, b, c;
    memset(o, 0, sizeof *o);
    o->R[0][0] = o->R[0][4] = o->R[0][8] = 1.0;
    for (j = 0; j < m->n; ++j) {
        const double *k = m->joint_axis[j], s = sin(q[j]), co = cos(q[j]);
        const double K[9] = {0, -k[2], k[1], k[2], 0, -k[0], -k[1], k[0], 0};
        double Rot[9];
        for (a = 0; a < 3; ++a) {
            for (b = 0; b < 3; ++b) {
                Rot[3 * a + b] = (a == b ? co : 0.0) + s * K[3 * a + b] + (1.0 - co) * k[a] * k[b];
            }
        }
        for (a = 0; a < 3; ++a) {
            o->p[j][a] = o->r[j][a];
            o->z[j][a] = 0.0;
            for (b = 0; b < 3; ++b) {
                o->p[j][a] += o->R[j][3 * a + b] * m->body_b[j][b];
                o->z[j][a] += o->R[j][3 * a + b] * k[b];
                o->R[j + 1][3 * a + b] = 0.0;
                for (c = 0; c < 3; ++c) {
                    o->R[j + 1][3 * a + b] += o->R[j][3 * a + c] * Rot[3 * c + b];
                }
            }
        }
        for (a = 0; a < 3; ++a) {
            o->r[j + 1][a] = o->p[j][a];
            for (b = 0; b < 3; ++b) {
                o->r[j + 1][a] += o->R[j + 1][3 * a + b] * m->body_a[j + 1][b];
            }
        }
    }
    for (a = 0; a < 3; ++a) {
        o->ee[a] = o->r[m->n][a];
        for (b = 0; b < 3; ++b) {
            o->ee[a] += o->R[m->n][3 * a + b] * m->body_b[m->n][b];
        }
    }
}

/* every output of kin against the reference, to tol (m, or unitless for R and z) */
static void assert_kin_is_ref(const sbms_model_t *m, const double *q, const sbms_kin_t *kin, double tol)
{
    ref_kin_t o;
    int j, a;
    ref_kin(m, q, &o);
    assert_int_equal(kin->n, m->n);
    for (j = 0; j <= m->n; ++j) {
        double R[9];
        assert_int_equal(sbms_kin_body_rotation(m, kin, j, R), SBMS_OK);
        for (a = 0; a < 9; ++a) {
            fx_assert_close(R[a], o.R[j][a], 0.0, tol, "R_i", 9 * j + a);
        }
        for (a = 0; a < 3; ++a) {
            fx_assert_close(kin->r_b_com[j][a], o.r[j][a], 0.0, tol, "r_b_com", 3 * j + a);
        }
    }
    for (j = 0; j < m->n; ++j) {
        fx_assert_close(kin->q[j], q[j], 0.0, 0.0, "q", j);
        for (a = 0; a < 3; ++a) {
            fx_assert_close(kin->p_b_joint[j][a], o.p[j][a], 0.0, tol, "p_b_joint", 3 * j + a);
            fx_assert_close(kin->z_b_joint[j][a], o.z[j][a], 0.0, tol, "z_b_joint", 3 * j + a);
        }
    }
    for (a = 0; a < 3; ++a) {
        fx_assert_close(kin->p_b_ee[a], o.ee[a], 0.0, tol, "p_b_ee", a);
    }
    for (a = 0; a < 9; ++a) {
        fx_assert_close(kin->R_b_ee[a], o.R[m->n][a], 0.0, tol, "R_b_ee", a);
    }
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
            double R[9];
            assert_int_equal(sbms_kin_body_rotation(&m, &kin, b, R), SBMS_OK);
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
    assert_int_equal(sbms_model_prepare(&m, NULL), SBMS_OK); /* changed: prepared again */
    for (i = -40000; i <= 40000; ++i) {
        q = (i < 20001 && i > -20001) ? 4.0 * FX_PI * (double)i / 20000.0 : 0.25 * FX_PI * (double)i + 1e-9 * (double)(i % 7);
        if (i % 1000 == 0) {
            q = 5.0 * (double)i + 0.3;  /* out to 2e5 rad */
        }
        assert_int_equal(sbms_kin_forward(&m, &q, &kin), SBMS_OK);
        fx_assert_close(kin.R_b_frame[0][1], cos(q), 0.0, 0x1p-52, "cos q", i);
        fx_assert_close(kin.R_b_frame[3][1], sin(q), 0.0, 0x1p-52, "sin q", i);
        fx_assert_close(kin.R_b_frame[1][1], -sin(q), 0.0, 0x1p-52, "-sin q", i);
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
        double R[9];
        assert_int_equal(sbms_kin_forward(&m, &q, &kin), SBMS_OK);
        assert_int_equal(sbms_kin_body_rotation(&m, &kin, 1, R), SBMS_OK);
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

/* Verifies: SBMS-KIN-001, SBMS-MOD-004 */
static void test_kin_model_changed_and_prepared_again_gives_its_kinematics(void **state)
{
    /* sbms_model_prepare classifies the axes for the kinematics (coordinate +-e_m or
     * general); a model whose axes are changed and that is prepared again gives the
     * kinematics of the changed model (against the reference), both ways: table1 with
     * one general axis, arm7 with every axis turned into a coordinate one of either sign,
     * and table1 restored equal bit for bit to the freshly loaded one */
    static const int table1_index[6] = {2, 1, 0, 2, 0, 1};
    static const int arm7_index[7] = {1, 2, 0, 0, 2, 1, 2};
    sbms_model_t m, fresh;
    sbms_kin_t kin, kin_fresh;
    fx_rng_t rng;
    double q[SBMS_MAX_DOF];
    int i, j;
    (void)state;
    fx_rng_seed(&rng, 31);

    fx_load_model("table1", &m);
    assert_int_equal(m.all_axes_coordinate, 1);
    for (j = 0; j < SBMS_MAX_DOF; ++j) {
        assert_int_equal(m.joint_axis_index[j], j < m.n ? table1_index[j] : -1);
    }
    /* joint 3 (e_x) made general */
    m.joint_axis[2][0] = 0.6;
    m.joint_axis[2][2] = -0.8;
    assert_int_equal(sbms_model_prepare(&m, NULL), SBMS_OK);
    assert_int_equal(m.all_axes_coordinate, 0);
    assert_int_equal(m.joint_axis_index[2], -1);
    assert_int_equal(m.joint_axis_index[3], 2);
    for (i = 0; i < 50; ++i) {
        fx_uniform_vec(&rng, q, m.n, -3.2, 3.2);
        assert_int_equal(sbms_kin_forward(&m, q, &kin), SBMS_OK);
        assert_kin_is_ref(&m, q, &kin, 1e-14);
    }
    /* restored: the same as loaded, bit for bit */
    m.joint_axis[2][0] = 1.0;
    m.joint_axis[2][2] = 0.0;
    assert_int_equal(sbms_model_prepare(&m, NULL), SBMS_OK);
    fx_load_model("table1", &fresh);
    assert_memory_equal(&m, &fresh, sizeof m);
    fx_uniform_vec(&rng, q, m.n, -3.2, 3.2);
    memset(&kin, 0, sizeof kin);
    memset(&kin_fresh, 0, sizeof kin_fresh);
    assert_int_equal(sbms_kin_forward(&m, q, &kin), SBMS_OK);
    assert_int_equal(sbms_kin_forward(&fresh, q, &kin_fresh), SBMS_OK);
    assert_memory_equal(&kin, &kin_fresh, sizeof kin);

    /* arm7: every axis +-e_m (a length other than one, normalized by prepare) */
    fx_load_model("arm7", &m);
    assert_int_equal(m.all_axes_coordinate, 0);
    for (j = 0; j < m.n; ++j) {
        assert_int_equal(m.joint_axis_index[j], -1);
        memset(m.joint_axis[j], 0, sizeof m.joint_axis[j]);
        m.joint_axis[j][arm7_index[j]] = (j % 2) ? -2.0 : 0.5;
    }
    assert_int_equal(sbms_model_prepare(&m, NULL), SBMS_OK);
    assert_int_equal(m.all_axes_coordinate, 1);
    for (j = 0; j < m.n; ++j) {
        assert_int_equal(m.joint_axis_index[j], arm7_index[j]);
        fx_assert_close(m.joint_axis[j][arm7_index[j]], (j % 2) ? -1.0 : 1.0, 0.0, 0.0, "unit axis", j);
    }
    for (i = 0; i < 50; ++i) {
        fx_uniform_vec(&rng, q, m.n, -3.2, 3.2);
        assert_int_equal(sbms_kin_forward(&m, q, &kin), SBMS_OK);
        assert_kin_is_ref(&m, q, &kin, 1e-14);
    }
}

/* Verifies: SBMS-KIN-001, SBMS-MOD-004 */
static void test_kin_offsets_along_an_axis_or_general_give_the_reference(void **state)
{
    /* sbms_model_prepare marks each offset a, b along e_m (m) or general (-1); the
     * kinematics then takes v_m times column m of R. table1 (every offset along an axis)
     * with offsets changed to lie along x, to be zero and to be general: the kinematics of
     * the changed model (against the reference); and the same with every offset marked
     * general, which must give the same numbers (== on every output: the products left
     * out are exact zeros) */
    static const int table1_b_axis[7] = {2, 2, 2, 1, 2, 1, 1};
    sbms_model_t m, general;
    sbms_kin_t kin, kin_general;
    fx_rng_t rng;
    double q[SBMS_MAX_DOF];
    int i, j, k;
    (void)state;
    fx_rng_seed(&rng, 37);
    fx_load_model("table1", &m);
    for (j = 0; j <= m.n; ++j) {
        assert_int_equal(m.body_b_axis[j], table1_b_axis[j]);
    }
    m.body_b[0][0] = 0.3;            /* the base's offset to joint 1 along x */
    m.body_b[0][2] = 0.0;
    m.body_a[2][2] = 0.0;            /* a zero offset */
    m.body_b[3][0] = 0.1;            /* general */
    m.body_b[3][1] = -0.2;
    m.body_b[3][2] = 0.3;
    m.body_b[6][1] = 0.0;            /* the end effector along -z */
    m.body_b[6][2] = -0.25;
    assert_int_equal(sbms_model_prepare(&m, NULL), SBMS_OK);
    assert_int_equal(m.body_b_axis[0], 0);
    assert_int_equal(m.body_a_axis[2], 0);
    assert_int_equal(m.body_b_axis[3], -1);
    assert_int_equal(m.body_b_axis[6], 2);
    assert_int_equal(m.body_a_axis[3], 1);
    general = m;
    for (j = 0; j < SBMS_MAX_BODIES; ++j) {
        general.body_a_axis[j] = -1;
        general.body_b_axis[j] = -1;
    }
    for (i = 0; i < 50; ++i) {
        fx_uniform_vec(&rng, q, m.n, -3.2, 3.2);
        assert_int_equal(sbms_kin_forward(&m, q, &kin), SBMS_OK);
        assert_kin_is_ref(&m, q, &kin, 1e-14);
        assert_int_equal(sbms_kin_forward(&general, q, &kin_general), SBMS_OK);
        for (j = 0; j <= m.n; ++j) {
            for (k = 0; k < 3; ++k) {
                assert_true(kin.r_b_com[j][k] == kin_general.r_b_com[j][k]);
            }
        }
        for (j = 0; j < m.n; ++j) {
            for (k = 0; k < 3; ++k) {
                assert_true(kin.p_b_joint[j][k] == kin_general.p_b_joint[j][k]);
            }
        }
        for (k = 0; k < 3; ++k) {
            assert_true(kin.p_b_ee[k] == kin_general.p_b_ee[k]);
        }
    }
}

/* Verifies: SBMS-KIN-001, SBMS-KIN-002 */
static void test_kin_wide_angle_beside_ordinary_ones_matches_reference(void **state)
{
    /* one angle beyond 1e5 rad sends the whole q to the per-angle fallback: libm for
     * |q_j| > 1e5, the polynomial for the others (1e5 itself included); every output
     * against the reference, for a coordinate-axis (table1) and a general-axis model (arm7) */
    static const char *const names[2] = {"table1", "arm7"};
    const double wide[7] = {2e5 + 0.3, 0.7, -1.2, 1e5, -1e5 - 1.0, 0.1, -3e6};
    sbms_model_t m;
    sbms_kin_t kin;
    int im;
    (void)state;
    for (im = 0; im < 2; ++im) {
        fx_load_model(names[im], &m);
        assert_int_equal(sbms_kin_forward(&m, wide, &kin), SBMS_OK);
        assert_kin_is_ref(&m, wide, &kin, 1e-14);
    }
}

/* Verifies: SBMS-KIN-001, SBMS-CORE-004 */
static void test_kin_body_rotation_is_the_frame_turned_back_and_checks_its_arguments(void **state)
{
    /* R_i = F_i C_i^T: for arm7 (general axes) the body's own frame, E for the base, and
     * joint j's axis R_j k_j = z_j; every bad argument refused, R left as it was */
    sbms_model_t m, other;
    sbms_kin_t kin;
    double q[SBMS_MAX_DOF], R[9], keep[9];
    fx_rng_t rng;
    int b, k;
    (void)state;
    fx_load_model("arm7", &m);
    fx_rng_seed(&rng, 33);
    fx_uniform_vec(&rng, q, m.n, -FX_PI, FX_PI);
    assert_int_equal(sbms_kin_forward(&m, q, &kin), SBMS_OK);
    assert_int_equal(sbms_kin_body_rotation(&m, &kin, 0, R), SBMS_OK);
    for (k = 0; k < 9; ++k) {
        fx_assert_close(R[k], (k % 4 == 0) ? 1.0 : 0.0, 0.0, 0.0, "base: E", k);
    }
    for (b = 0; b < m.n; ++b) {
        assert_int_equal(sbms_kin_body_rotation(&m, &kin, b, R), SBMS_OK);
        for (k = 0; k < 3; ++k) {
            const double z = R[3 * k] * m.joint_axis[b][0] + R[3 * k + 1] * m.joint_axis[b][1] + R[3 * k + 2] * m.joint_axis[b][2];
            fx_assert_close(z, kin.z_b_joint[b][k], 0.0, 1e-15, "R_j k_j = z_j", 3 * b + k);
        }
    }
    for (k = 0; k < 9; ++k) {
        keep[k] = R[k] = 7.0;
    }
    other = m;
    other.n = m.n - 1;
    assert_int_equal(sbms_kin_body_rotation(NULL, &kin, 1, R), SBMS_E_ARG);
    assert_int_equal(sbms_kin_body_rotation(&m, NULL, 1, R), SBMS_E_ARG);
    assert_int_equal(sbms_kin_body_rotation(&m, &kin, 1, NULL), SBMS_E_ARG);
    assert_int_equal(sbms_kin_body_rotation(&other, &kin, 1, R), SBMS_E_ARG);
    assert_int_equal(sbms_kin_body_rotation(&m, &kin, -1, R), SBMS_E_ARG);
    assert_int_equal(sbms_kin_body_rotation(&m, &kin, m.n + 1, R), SBMS_E_ARG);
    other = m;
    other.prepared = 0;
    assert_int_equal(sbms_kin_body_rotation(&other, &kin, 1, R), SBMS_E_ARG);
    assert_memory_equal(R, keep, sizeof R);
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
        cmocka_unit_test(test_kin_model_changed_and_prepared_again_gives_its_kinematics),
        cmocka_unit_test(test_kin_offsets_along_an_axis_or_general_give_the_reference),
        cmocka_unit_test(test_kin_wide_angle_beside_ordinary_ones_matches_reference),
        cmocka_unit_test(test_kin_body_rotation_is_the_frame_turned_back_and_checks_its_arguments),
        cmocka_unit_test(test_kin_rejects_nonfinite_q_and_bad_size),
    };
    return cmocka_run_group_tests_name("kin", tests, NULL, NULL);
}
