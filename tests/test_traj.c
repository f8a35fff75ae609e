/*
 * test_traj.c - the quintic point-to-point trajectory: endpoints, continuity, derivatives
 * against numeric differentiation, peak speed and acceleration factors, limit check.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>

#include "sbms/traj.h"
#include "support/fixtures.h"

/* the paper's scenario (Section III): q0 = 0 -> q_d, here in T = 10 s */
static const double q_paper_goal[6] = {0.3, 0.2, 0.1, 0.6, 0.5, 0.4};
static const double q_zero[6] = {0, 0, 0, 0, 0, 0};
#define T_PAPER 10.0

static void plan_paper(sbms_traj_t *traj)
{
    fx_junk(traj, sizeof *traj);
    assert_int_equal(sbms_traj_plan(traj, 6, q_zero, q_paper_goal, T_PAPER), SBMS_OK);
}

/* Verifies: SBMS-TRJ-001 */
static void test_traj_endpoints_rest_at_start_and_goal(void **state)
{
    sbms_traj_t traj;
    double q[6], qd[6], qdd[6];
    const double times[4] = {-1.0, 0.0, T_PAPER, T_PAPER + 5.0};
    int k, j;
    (void)state;
    plan_paper(&traj);

    for (k = 0; k < 4; ++k) {
        fx_junk(q, sizeof q);
        fx_junk(qd, sizeof qd);
        fx_junk(qdd, sizeof qdd);
        assert_int_equal(sbms_traj_eval(&traj, times[k], q, qd, qdd), SBMS_OK);
        for (j = 0; j < 6; ++j) {
            fx_assert_close(q[j], times[k] < T_PAPER ? 0.0 : q_paper_goal[j], 0.0, 1e-15, "q end", j);
            fx_assert_close(qd[j], 0.0, 0.0, 1e-15, "qd end", j);
            fx_assert_close(qdd[j], 0.0, 0.0, 1e-15, "qdd end", j);
        }
    }
}

/* Verifies: SBMS-TRJ-001 */
static void test_traj_midpoint_is_halfway_by_symmetry(void **state)
{
    sbms_traj_t traj;
    double q[6], qd[6], qdd[6];
    int j;
    (void)state;
    plan_paper(&traj);

    assert_int_equal(sbms_traj_eval(&traj, T_PAPER / 2, q, qd, qdd), SBMS_OK);

    for (j = 0; j < 6; ++j) {
        fx_assert_close(q[j], 0.5 * q_paper_goal[j], 1e-14, 0.0, "q(T/2)", j);
        fx_assert_close(qd[j], SBMS_TRAJ_PEAK_SPEED_FACTOR * q_paper_goal[j] / T_PAPER, 1e-14, 0.0, "qd(T/2)", j);
        fx_assert_close(qdd[j], 0.0, 0.0, 1e-15, "qdd(T/2)", j);
    }
}

/* Verifies: SBMS-TRJ-001 */
static void test_traj_is_continuous_at_both_ends(void **state)
{
    /* q, qd, qdd just inside the motion tend to the resting values outside it */
    sbms_traj_t traj;
    double q[6], qd[6], qdd[6];
    const double eps = 1e-6;
    int j;
    (void)state;
    plan_paper(&traj);

    assert_int_equal(sbms_traj_eval(&traj, eps, q, qd, qdd), SBMS_OK);
    for (j = 0; j < 6; ++j) {
        fx_assert_close(q[j], 0.0, 0.0, 1e-15, "q(0+)", j);
        fx_assert_close(qd[j], 0.0, 0.0, 1e-12, "qd(0+)", j);
        fx_assert_close(qdd[j], 0.0, 0.0, 1e-6, "qdd(0+)", j);
    }
    assert_int_equal(sbms_traj_eval(&traj, T_PAPER - eps, q, qd, qdd), SBMS_OK);
    for (j = 0; j < 6; ++j) {
        fx_assert_close(q[j], q_paper_goal[j], 0.0, 1e-15, "q(T-)", j);
        fx_assert_close(qd[j], 0.0, 0.0, 1e-12, "qd(T-)", j);
        fx_assert_close(qdd[j], 0.0, 0.0, 1e-6, "qdd(T-)", j);
    }
}

/* Verifies: SBMS-TRJ-001 */
static void test_traj_derivatives_match_central_differences(void **state)
{
    /* qd = dq/dt and qdd = dqd/dt to O(h^2) at 200 interior times, from a non-zero start */
    const double q0[3] = {-0.4, 0.25, 1.0};
    const double q1[3] = {0.6, -0.5, 1.0};
    const double T = 2.5, h = 1e-5;
    sbms_traj_t traj;
    double qp[3], qm[3], qdp[3], qdm[3], qdd[3], q[3], qd[3], dummy[3];
    int k, j;
    (void)state;
    assert_int_equal(sbms_traj_plan(&traj, 3, q0, q1, T), SBMS_OK);

    for (k = 1; k < 200; ++k) {
        const double t = T * k / 200.0;
        assert_int_equal(sbms_traj_eval(&traj, t, q, qd, qdd), SBMS_OK);
        assert_int_equal(sbms_traj_eval(&traj, t + h, qp, qdp, dummy), SBMS_OK);
        assert_int_equal(sbms_traj_eval(&traj, t - h, qm, qdm, dummy), SBMS_OK);
        for (j = 0; j < 3; ++j) {
            fx_assert_close(qd[j], (qp[j] - qm[j]) / (2 * h), 0.0, 1e-8, "qd vs dq/dt", j);
            fx_assert_close(qdd[j], (qdp[j] - qdm[j]) / (2 * h), 0.0, 1e-7, "qdd vs dqd/dt", j);
        }
    }
}

/* Verifies: SBMS-TRJ-001 */
static void test_traj_peak_speed_and_accel_match_the_factors(void **state)
{
    /* max |qd| = |dq| 15/8 / T and max |qdd| = |dq| 10/sqrt(3) / T^2, found on a fine grid */
    sbms_traj_t traj;
    double q[6], qd[6], qdd[6], vmax[6] = {0}, amax[6] = {0};
    int k, j;
    (void)state;
    plan_paper(&traj);

    for (k = 0; k <= 100000; ++k) {
        assert_int_equal(sbms_traj_eval(&traj, T_PAPER * k / 100000.0, q, qd, qdd), SBMS_OK);
        for (j = 0; j < 6; ++j) {
            vmax[j] = fmax(vmax[j], fabs(qd[j]));
            amax[j] = fmax(amax[j], fabs(qdd[j]));
        }
    }
    fx_assert_close(SBMS_TRAJ_PEAK_SPEED_FACTOR, 15.0 / 8.0, 1e-15, 0.0, "speed factor", 0);
    fx_assert_close(SBMS_TRAJ_PEAK_ACCEL_FACTOR, 10.0 / sqrt(3.0), 1e-15, 0.0, "accel factor", 0);
    for (j = 0; j < 6; ++j) {
        fx_assert_close(vmax[j], q_paper_goal[j] * SBMS_TRAJ_PEAK_SPEED_FACTOR / T_PAPER, 1e-9, 0.0, "peak qd", j);
        fx_assert_close(amax[j], q_paper_goal[j] * SBMS_TRAJ_PEAK_ACCEL_FACTOR / (T_PAPER * T_PAPER), 1e-8, 0.0,
                        "peak qdd", j);
    }
}

/* Verifies: SBMS-TRJ-002 */
static void test_traj_check_limits_accepts_the_paper_scenario(void **state)
{
    sbms_model_t m;
    sbms_traj_t traj;
    int joint = 99;
    (void)state;
    fx_load_model("table1", &m);
    plan_paper(&traj);

    assert_int_equal(sbms_traj_check_limits(&traj, &m, &joint), SBMS_OK);
    assert_int_equal(joint, -1);
}

/* Verifies: SBMS-TRJ-002 */
static void test_traj_check_limits_rejects_goal_outside_q_range(void **state)
{
    sbms_model_t m;
    sbms_traj_t traj;
    double goal[6] = {0.3, 0.2, 0.1, 0.6, 0.5, 0.4};
    int joint = -1;
    (void)state;
    fx_load_model("table1", &m);
    goal[4] = m.joint_q_max_rad[4] + 0.01;
    assert_int_equal(sbms_traj_plan(&traj, 6, q_zero, goal, 1000.0), SBMS_OK);

    assert_int_equal(sbms_traj_check_limits(&traj, &m, &joint), SBMS_E_MODEL);
    assert_int_equal(joint, 4);
}

/* Verifies: SBMS-TRJ-002 */
static void test_traj_check_limits_rejects_too_fast_motion(void **state)
{
    /* table1: qd_max = 1 rad/s; 0.6 rad in 1 s peaks at 1.125 rad/s on joint 4 (index 3) */
    sbms_model_t m;
    sbms_traj_t traj;
    int joint = -1;
    (void)state;
    fx_load_model("table1", &m);
    assert_int_equal(sbms_traj_plan(&traj, 6, q_zero, q_paper_goal, 1.0), SBMS_OK);

    assert_int_equal(sbms_traj_check_limits(&traj, &m, &joint), SBMS_E_MODEL);
    assert_int_equal(joint, 3);
    /* just slow enough: 0.6 * 1.875 / 1.125 s = 1 rad/s */
    assert_int_equal(sbms_traj_plan(&traj, 6, q_zero, q_paper_goal, 1.13), SBMS_OK);
    assert_int_equal(sbms_traj_check_limits(&traj, &m, &joint), SBMS_OK);
}

/* Verifies: SBMS-TRJ-002, SBMS-CORE-004 */
static void test_traj_check_limits_rejects_size_mismatch(void **state)
{
    sbms_model_t m;
    sbms_traj_t traj;
    (void)state;
    fx_load_model("table1", &m);
    assert_int_equal(sbms_traj_plan(&traj, 5, q_zero, q_paper_goal, T_PAPER), SBMS_OK);

    assert_int_equal(sbms_traj_check_limits(&traj, &m, NULL), SBMS_E_ARG);
    assert_int_equal(sbms_traj_check_limits(NULL, &m, NULL), SBMS_E_ARG);
}

/* Verifies: SBMS-TRJ-003, SBMS-CORE-004 */
static void test_traj_plan_rejects_bad_arguments_and_keeps_traj(void **state)
{
    sbms_traj_t traj, before;
    double nan_goal[6] = {0.3, 0.2, 0.1, 0.6, 0.5, 0.4};
    (void)state;
    plan_paper(&traj);
    before = traj;
    nan_goal[2] = NAN;

    assert_int_equal(sbms_traj_plan(NULL, 6, q_zero, q_paper_goal, 1.0), SBMS_E_ARG);
    assert_int_equal(sbms_traj_plan(&traj, 6, NULL, q_paper_goal, 1.0), SBMS_E_ARG);
    assert_int_equal(sbms_traj_plan(&traj, 0, q_zero, q_paper_goal, 1.0), SBMS_E_SIZE);
    assert_int_equal(sbms_traj_plan(&traj, SBMS_MAX_DOF + 1, q_zero, q_paper_goal, 1.0), SBMS_E_SIZE);
    assert_int_equal(sbms_traj_plan(&traj, 6, q_zero, q_paper_goal, 0.0), SBMS_E_ARG);
    assert_int_equal(sbms_traj_plan(&traj, 6, q_zero, q_paper_goal, -1.0), SBMS_E_ARG);
    assert_int_equal(sbms_traj_plan(&traj, 6, q_zero, q_paper_goal, INFINITY), SBMS_E_NONFINITE);
    assert_int_equal(sbms_traj_plan(&traj, 6, q_zero, nan_goal, 1.0), SBMS_E_NONFINITE);

    assert_memory_equal(&traj, &before, sizeof traj);
}

/* Verifies: SBMS-TRJ-003, SBMS-CORE-005 */
static void test_traj_eval_rejects_nonfinite_time(void **state)
{
    sbms_traj_t traj;
    double q[6], qd[6], qdd[6];
    (void)state;
    plan_paper(&traj);

    assert_int_equal(sbms_traj_eval(&traj, NAN, q, qd, qdd), SBMS_E_NONFINITE);
    assert_int_equal(sbms_traj_eval(&traj, INFINITY, q, qd, qdd), SBMS_E_NONFINITE);
    assert_int_equal(sbms_traj_eval(NULL, 0.0, q, qd, qdd), SBMS_E_ARG);
    assert_int_equal(sbms_traj_eval(&traj, 0.0, q, NULL, qdd), SBMS_E_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_traj_endpoints_rest_at_start_and_goal),
        cmocka_unit_test(test_traj_midpoint_is_halfway_by_symmetry),
        cmocka_unit_test(test_traj_is_continuous_at_both_ends),
        cmocka_unit_test(test_traj_derivatives_match_central_differences),
        cmocka_unit_test(test_traj_peak_speed_and_accel_match_the_factors),
        cmocka_unit_test(test_traj_check_limits_accepts_the_paper_scenario),
        cmocka_unit_test(test_traj_check_limits_rejects_goal_outside_q_range),
        cmocka_unit_test(test_traj_check_limits_rejects_too_fast_motion),
        cmocka_unit_test(test_traj_check_limits_rejects_size_mismatch),
        cmocka_unit_test(test_traj_plan_rejects_bad_arguments_and_keeps_traj),
        cmocka_unit_test(test_traj_eval_rejects_nonfinite_time),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
