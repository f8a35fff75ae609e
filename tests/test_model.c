/*
 * test_model.c - the core's model validation: every defect is reported with its field and
 * index, and a rejected model is left unchanged.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <string.h>

#include "sbms/dyn.h"
#include "sbms/kin.h"
#include "sbms/model.h"
#include "support/fixtures.h"

/* a valid 2-link model built by hand */
static void two_links(sbms_model_t *m)
{
    int i;
    memset(m, 0, sizeof *m);
    m->n = 2;
    for (i = 0; i <= 2; ++i) {
        m->body_mass[i] = 3.0 + i;
        m->body_inertia[i][0] = 1.0;
        m->body_inertia[i][4] = 1.2;
        m->body_inertia[i][8] = 0.5;
        m->body_inertia[i][1] = m->body_inertia[i][3] = 0.1;
        m->body_a[i][2] = (i > 0) ? 0.3 : 0.0;
        m->body_b[i][2] = 0.3;
    }
    m->joint_axis[0][2] = 2.0;   /* not unit: normalized by prepare */
    m->joint_axis[1][0] = 1.0;
    m->joint_axis[1][1] = 1.0;
    m->joint_limited[1] = 1;
    m->joint_q_min_rad[1] = -1.0;
    m->joint_q_max_rad[1] = 1.0;
    m->joint_qd_max_rad_s[1] = 1.0;
    m->joint_tau_max_Nm[1] = 5.0;
}

static void expect_defect(sbms_model_t *m, sbms_status_t status, sbms_model_field_t field,
                          sbms_model_defect_t defect, int index)
{
    sbms_model_t before = *m;
    sbms_model_issue_t issue;
    fx_junk(&issue, sizeof issue);

    assert_int_equal(sbms_model_prepare(m, &issue), status);

    assert_int_equal(issue.field, field);
    assert_int_equal(issue.defect, defect);
    assert_int_equal(issue.index, index);
    assert_memory_equal(&before, m, sizeof before); /* nothing lost, nothing half-done */
}

/* Verifies: SBMS-MOD-004 */
static void test_model_prepare_normalizes_axes_and_sums_mass(void **state)
{
    sbms_model_t m;
    sbms_model_issue_t issue;
    (void)state;
    two_links(&m);

    assert_int_equal(sbms_model_prepare(&m, &issue), SBMS_OK);

    assert_int_equal(issue.field, SBMS_FIELD_NONE);
    fx_assert_close(m.joint_axis[0][2], 1.0, 0.0, 0.0, "axis 0", 2);
    fx_assert_close(m.joint_axis[1][0], sqrt(0.5), 1e-15, 0.0, "axis 1", 0);
    fx_assert_close(m.mass_total_kg, 3.0 + 4.0 + 5.0, 0.0, 0.0, "total mass", 0);
}

/* Verifies: SBMS-MOD-004, SBMS-MOD-002 */
static void test_model_prepare_rejects_each_defect_with_its_field(void **state)
{
    sbms_model_t m;
    (void)state;

    two_links(&m); m.n = 0;
    expect_defect(&m, SBMS_E_SIZE, SBMS_FIELD_N, SBMS_DEFECT_RANGE, -1);
    two_links(&m); m.n = SBMS_MAX_DOF + 1;
    expect_defect(&m, SBMS_E_SIZE, SBMS_FIELD_N, SBMS_DEFECT_RANGE, -1);
    two_links(&m); m.body_mass[2] = -1.0;
    expect_defect(&m, SBMS_E_MODEL, SBMS_FIELD_MASS, SBMS_DEFECT_NONPOSITIVE, 2);
    two_links(&m); m.body_mass[0] = 0.0;
    expect_defect(&m, SBMS_E_MODEL, SBMS_FIELD_MASS, SBMS_DEFECT_NONPOSITIVE, 0);
    two_links(&m); m.body_mass[1] = NAN;
    expect_defect(&m, SBMS_E_MODEL, SBMS_FIELD_MASS, SBMS_DEFECT_NONFINITE, 1);
    two_links(&m); m.body_inertia[1][1] = 0.3;
    expect_defect(&m, SBMS_E_MODEL, SBMS_FIELD_INERTIA, SBMS_DEFECT_ASYMMETRIC, 1);
    two_links(&m); m.body_inertia[2][8] = -0.5;
    expect_defect(&m, SBMS_E_MODEL, SBMS_FIELD_INERTIA, SBMS_DEFECT_NOT_PD, 2);
    two_links(&m); m.body_inertia[0][8] = 3.0; /* 3 > 1.0 + 1.2 (nearly) */
    expect_defect(&m, SBMS_E_MODEL, SBMS_FIELD_INERTIA, SBMS_DEFECT_TRIANGLE, 0);
    two_links(&m); m.body_inertia[0][4] = INFINITY;
    expect_defect(&m, SBMS_E_MODEL, SBMS_FIELD_INERTIA, SBMS_DEFECT_NONFINITE, 0);
    two_links(&m); m.body_a[2][0] = NAN;
    expect_defect(&m, SBMS_E_MODEL, SBMS_FIELD_A, SBMS_DEFECT_NONFINITE, 2);
    two_links(&m); m.body_b[0][1] = INFINITY;
    expect_defect(&m, SBMS_E_MODEL, SBMS_FIELD_B, SBMS_DEFECT_NONFINITE, 0);
    two_links(&m); m.joint_axis[1][0] = m.joint_axis[1][1] = 0.0;
    expect_defect(&m, SBMS_E_MODEL, SBMS_FIELD_AXIS, SBMS_DEFECT_ZERO_AXIS, 1);
    two_links(&m); m.joint_q_min_rad[1] = 2.0;
    expect_defect(&m, SBMS_E_MODEL, SBMS_FIELD_LIMIT_Q, SBMS_DEFECT_ORDER, 1);
    two_links(&m); m.joint_qd_max_rad_s[1] = 0.0;
    expect_defect(&m, SBMS_E_MODEL, SBMS_FIELD_LIMIT_QD, SBMS_DEFECT_NONPOSITIVE, 1);
    two_links(&m); m.joint_tau_max_Nm[1] = NAN;
    expect_defect(&m, SBMS_E_MODEL, SBMS_FIELD_LIMIT_TAU, SBMS_DEFECT_NONFINITE, 1);
}

/* Verifies: SBMS-MOD-004 */
static void test_model_prepare_ignores_entries_beyond_n(void **state)
{
    sbms_model_t m;
    (void)state;
    two_links(&m);
    m.body_mass[3] = NAN;
    m.joint_axis[2][0] = NAN;

    assert_int_equal(sbms_model_prepare(&m, NULL), SBMS_OK);
    assert_int_equal(sbms_model_prepare(NULL, NULL), SBMS_E_ARG);
}

/* Verifies: SBMS-MOD-011 */
static void test_model_prepare_finds_whether_every_link_inertia_is_diagonal(void **state)
{
    /* xy, xz, yz: the upper entry and its mirror */
    static const int upper[3] = {1, 2, 5}, lower[3] = {3, 6, 7};
    sbms_model_t m;
    int e;
    (void)state;
    /* two_links with coordinate axes (joint frames = body frames): every body has an xy
     * product */
    two_links(&m);
    m.joint_axis[1][1] = 0.0;
    m.links_inertia_diagonal = 7;
    assert_int_equal(sbms_model_prepare(&m, NULL), SBMS_OK);
    assert_int_equal(m.links_inertia_diagonal, 0);
    /* the links diagonal, the base not (the base is not a link), and a body beyond n not */
    m.body_inertia[1][1] = m.body_inertia[1][3] = 0.0;
    m.body_inertia[2][1] = m.body_inertia[2][3] = 0.0;
    m.body_inertia[3][2] = m.body_inertia[3][6] = 0.2;
    assert_int_equal(sbms_model_prepare(&m, NULL), SBMS_OK);
    assert_int_equal(m.links_inertia_diagonal, 1);
    /* each product of inertia on its own, in the last link, after a first preparation */
    for (e = 0; e < 3; ++e) {
        m.body_inertia[2][upper[e]] = m.body_inertia[2][lower[e]] = 0.05;
        assert_int_equal(sbms_model_prepare(&m, NULL), SBMS_OK);
        assert_int_equal(m.links_inertia_diagonal, 0);
        m.body_inertia[2][upper[e]] = m.body_inertia[2][lower[e]] = 0.0;
        assert_int_equal(sbms_model_prepare(&m, NULL), SBMS_OK);
        assert_int_equal(m.links_inertia_diagonal, 1);
    }
    /* the second axis along (1, 1, 0): link 1's joint frame has z along it and x along
     * (-1, 1, 0) (the common normal with the first axis, e_z), where the link's
     * diag(1, 1.2, 0.5) has the product x . I z = 0.1 */
    m.joint_axis[1][1] = m.joint_axis[1][0];
    assert_int_equal(sbms_model_prepare(&m, NULL), SBMS_OK);
    assert_int_equal(m.links_inertia_diagonal, 0);
    /* the models: table1's links are diagonal in their frames, arm7's are not */
    fx_load_model("table1", &m);
    assert_int_equal(m.links_inertia_diagonal, 1);
    fx_load_model("arm7", &m);
    assert_int_equal(m.links_inertia_diagonal, 0);
}

/* the joint-frame invariants of a prepared model (model.h), to tol: every C_i
 * orthonormal and right-handed with joint i's axis as its third column (the last link:
 * its joint's frame; with coordinate axes only, C_i = E), C_j^T C_j+1 = Rz(theta_j) Rx(alpha_j) from the stored cosines and
 * sines (alpha_n-1 = 0), theta_j the angle of those, the offsets C_i^T a_i, C_i^T b_i and
 * the inertia C_i^T I_i C_i = L L^T and its diagonal as stored */
static void assert_joint_frames(const sbms_model_t *m, double tol)
{
    int i, j, r, c, k;
    for (i = 0; i <= m->n; ++i) {
        const double *C = m->frame_rot[i];
        const double *axis = m->joint_axis[i < m->n ? i : m->n - 1];
        const double det = C[0] * (C[4] * C[8] - C[5] * C[7]) - C[1] * (C[3] * C[8] - C[5] * C[6])
                           + C[2] * (C[3] * C[7] - C[4] * C[6]);
        double L[9] = {0}, IL[9], CtI[9];
        for (r = 0; r < 3; ++r) {
            for (c = 0; c < 3; ++c) {
                const double d = C[r] * C[c] + C[3 + r] * C[3 + c] + C[6 + r] * C[6 + c];
                fx_assert_close(d, r == c ? 1.0 : 0.0, 0.0, tol, "C^T C", 9 * i + 3 * r + c);
            }
            if (m->all_axes_coordinate) {          /* the body frames: C = E */
                for (c = 0; c < 3; ++c) {
                    fx_assert_close(C[3 * r + c], r == c ? 1.0 : 0.0, 0.0, 0.0, "C = E", 9 * i + 3 * r + c);
                }
            } else {
                fx_assert_close(C[3 * r + 2], axis[r], 0.0, tol, "C e_z = k", 3 * i + r);
            }
            fx_assert_close(m->frame_a[r][i], i == 0 ? 0.0 : C[r] * m->body_a[i][0] + C[3 + r] * m->body_a[i][1] + C[6 + r] * m->body_a[i][2], 0.0, tol, "C^T a", 3 * i + r);
            fx_assert_close(m->frame_b[r][i], C[r] * m->body_b[i][0] + C[3 + r] * m->body_b[i][1] + C[6 + r] * m->body_b[i][2], 0.0, tol, "C^T b", 3 * i + r);
        }
        fx_assert_close(det, 1.0, 0.0, tol, "det C", i);
        /* C^T I C, against the stored one and against L L^T */
        for (r = 0; r < 3; ++r) {
            for (c = 0; c < 3; ++c) {
                CtI[3 * r + c] = 0.0;
                for (k = 0; k < 3; ++k) {
                    CtI[3 * r + c] += C[3 * k + r] * m->body_inertia[i][3 * k + c];
                }
            }
        }
        L[0] = m->frame_inertia_factor[0][i];
        L[3] = m->frame_inertia_factor[1][i];
        L[4] = m->frame_inertia_factor[2][i];
        L[6] = m->frame_inertia_factor[3][i];
        L[7] = m->frame_inertia_factor[4][i];
        L[8] = m->frame_inertia_factor[5][i];
        for (r = 0; r < 3; ++r) {
            for (c = 0; c < 3; ++c) {
                double cic = 0.0;
                IL[3 * r + c] = L[3 * r] * L[3 * c] + L[3 * r + 1] * L[3 * c + 1] + L[3 * r + 2] * L[3 * c + 2];
                for (k = 0; k < 3; ++k) {
                    cic += CtI[3 * r + k] * C[3 * k + c];
                }
                fx_assert_close(IL[3 * r + c], cic, 1e-15, tol * 10.0, "L L^T", 9 * i + 3 * r + c);
                if (r == c) {
                    fx_assert_close(m->frame_inertia_diag[r][i], cic, 0.0, tol * 10.0, "diag", 3 * i + r);
                }
            }
        }
    }
    for (j = 0; j < m->n; ++j) {
        const double *A = m->frame_rot[j], *B = m->frame_rot[j + 1];
        const double ct = m->joint_frame_offset_cos[j], st = m->joint_frame_offset_sin[j];
        const double ca = m->joint_frame_twist_cos[j], sa = m->joint_frame_twist_sin[j];
        const double D[9] = {ct, -st * ca, st * sa, st, ct * ca, -ct * sa, 0.0, sa, ca};
        fx_assert_close(ct, cos(m->joint_frame_offset_rad[j]), 0.0, 1e-15, "cos theta", j);
        fx_assert_close(st, sin(m->joint_frame_offset_rad[j]), 0.0, 1e-15, "sin theta", j);
        fx_assert_close(ct * ct + st * st, 1.0, 0.0, 1e-15, "theta", j);
        fx_assert_close(ca * ca + sa * sa, 1.0, 0.0, 1e-15, "alpha", j);
        for (r = 0; r < 3; ++r) {
            for (c = 0; c < 3; ++c) {
                const double d = A[r] * B[c] + A[3 + r] * B[3 + c] + A[6 + r] * B[6 + c];
                fx_assert_close(d, D[3 * r + c], 0.0, tol, "C_j^T C_j+1", 9 * j + 3 * r + c);
            }
        }
    }
    assert_int_equal(m->prepared, SBMS_MODEL_PREPARED);
}

/* Verifies: SBMS-MOD-012 */
static void test_model_prepare_sets_joint_frames_for_general_parallel_and_opposite_axes(void **state)
{
    sbms_model_t m;
    sbms_kin_t kin;
    sbms_mass_t mass;
    double q[SBMS_MAX_DOF] = {0.0};
    int i;
    (void)state;
    /* arm7: seven general axes */
    fx_load_model("arm7", &m);
    assert_int_equal(m.all_axes_coordinate, 0);
    assert_joint_frames(&m, 2e-16 * 8);
    /* two_links with the axes parallel, opposite and nearly parallel (1e-12 rad): the common
     * normal is the previous x, then the cross product's direction however small */
    two_links(&m);
    m.joint_axis[0][0] = 0.6;
    m.joint_axis[0][2] = 0.8;
    m.joint_axis[1][0] = 0.6;
    m.joint_axis[1][1] = 0.0;
    m.joint_axis[1][2] = 0.8;
    assert_int_equal(sbms_model_prepare(&m, NULL), SBMS_OK);
    assert_int_equal(m.all_axes_coordinate, 0);
    assert_joint_frames(&m, 2e-16 * 8);
    fx_assert_close(m.joint_frame_twist_cos[0], 1.0, 0.0, 1e-15, "parallel: alpha 0", 0);
    for (i = 0; i < 3; ++i) {
        m.joint_axis[1][i] = -m.joint_axis[0][i];
    }
    assert_int_equal(sbms_model_prepare(&m, NULL), SBMS_OK);
    assert_joint_frames(&m, 2e-16 * 8);
    fx_assert_close(m.joint_frame_twist_cos[0], -1.0, 0.0, 1e-15, "opposite: alpha pi", 0);
    m.joint_axis[1][0] = 0.6 + 0.8e-12;
    m.joint_axis[1][2] = 0.8 - 0.6e-12;
    m.joint_axis[1][1] = 0.0;
    m.joint_axis[0][0] = 0.6;
    m.joint_axis[0][2] = 0.8;
    assert_int_equal(sbms_model_prepare(&m, NULL), SBMS_OK);
    assert_joint_frames(&m, 2e-16 * 8);
    fx_assert_close(m.joint_frame_twist_sin[0], 1e-12, 0.0, 1e-15, "nearly parallel: alpha 1e-12", 0);
    /* coordinate axes: the body frames themselves, bit for bit */
    fx_load_model("table1", &m);
    assert_int_equal(m.all_axes_coordinate, 1);
    assert_joint_frames(&m, 0.0);
    /* a model never prepared is refused by the core */
    two_links(&m);
    assert_int_equal(sbms_kin_forward(&m, q, &kin), SBMS_E_ARG);
    assert_int_equal(sbms_model_prepare(&m, NULL), SBMS_OK);
    assert_int_equal(sbms_kin_forward(&m, q, &kin), SBMS_OK);
    m.prepared = 0;
    assert_int_equal(sbms_dyn_mass(&m, &kin, &mass), SBMS_E_ARG);
    /* the derivation alone: its arguments, and the same fields as the preparation */
    assert_int_equal(sbms_model_derive(NULL), SBMS_E_ARG);
    m.n = 0;
    assert_int_equal(sbms_model_derive(&m), SBMS_E_SIZE);
    m.n = SBMS_MAX_DOF + 1;
    assert_int_equal(sbms_model_derive(&m), SBMS_E_SIZE);
    fx_load_model("arm7", &m);
    {
        /* from the same inputs with the derived fields wiped: the same fields again */
        sbms_model_t d = m;
        memset(d.frame_rot, 0, sizeof d.frame_rot);
        memset(d.frame_inertia_factor, 0, sizeof d.frame_inertia_factor);
        memset(d.frame_a, 0, sizeof d.frame_a);
        d.joint_frame_twist_cos[2] = 0.0;
        d.prepared = 0;
        assert_int_equal(sbms_model_derive(&m), SBMS_OK);
        assert_int_equal(sbms_model_derive(&d), SBMS_OK);
        assert_memory_equal(d.frame_rot, m.frame_rot, sizeof m.frame_rot);
        assert_memory_equal(d.frame_inertia_factor, m.frame_inertia_factor, sizeof m.frame_inertia_factor);
        assert_memory_equal(d.frame_a, m.frame_a, sizeof m.frame_a);
        assert_memory_equal(d.joint_frame_twist_cos, m.joint_frame_twist_cos, sizeof m.joint_frame_twist_cos);
        assert_int_equal(d.prepared, SBMS_MODEL_PREPARED);
    }
}

/* Verifies: SBMS-CORE-006 */
static void test_model_strings_name_every_field_and_defect(void **state)
{
    int i;
    (void)state;
    for (i = SBMS_FIELD_NONE; i <= SBMS_FIELD_LIMIT_TAU; ++i) {
        assert_string_not_equal(sbms_model_field_str((sbms_model_field_t)i), "unknown");
    }
    for (i = SBMS_DEFECT_NONE; i <= SBMS_DEFECT_ORDER; ++i) {
        assert_string_not_equal(sbms_model_defect_str((sbms_model_defect_t)i), "unknown defect");
    }
    assert_string_equal(sbms_status_str(SBMS_E_NOT_PD), "matrix not positive definite");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_model_prepare_normalizes_axes_and_sums_mass),
        cmocka_unit_test(test_model_prepare_rejects_each_defect_with_its_field),
        cmocka_unit_test(test_model_prepare_ignores_entries_beyond_n),
        cmocka_unit_test(test_model_prepare_finds_whether_every_link_inertia_is_diagonal),
        cmocka_unit_test(test_model_prepare_sets_joint_frames_for_general_parallel_and_opposite_axes),
        cmocka_unit_test(test_model_strings_name_every_field_and_defect),
    };
    return cmocka_run_group_tests_name("model", tests, NULL, NULL);
}
