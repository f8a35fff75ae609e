/*
 * test_manip.c - the dynamic-manipulability ellipsoid (eq. 7): its radii and axes are
 * those of the accelerations that unit torques produce through the forward dynamics.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>

#include "sbms/manip.h"
#include "support/fixtures.h"

/* A = J_T H*^-1 built column by column from the forward dynamics with zero velocity:
 * qdd = H*^-1 tau for tau = e_j (c* = 0 at rest) */
static void accel_map(const sbms_dyn_ws_t *ws, const double J[6][SBMS_MAX_DOF], int n, double A[3][SBMS_MAX_DOF])
{
    double tau[SBMS_MAX_DOF], qdd[SBMS_MAX_DOF];
    int j, r, k;
    for (j = 0; j < n; ++j) {
        for (k = 0; k < n; ++k) {
            tau[k] = (k == j) ? 1.0 : 0.0;
        }
        assert_int_equal(sbms_dyn_forward(&ws->mass, &ws->bias, tau, qdd), SBMS_OK);
        for (r = 0; r < 3; ++r) {
            A[r][j] = 0.0;
            for (k = 0; k < n; ++k) {
                A[r][j] += J[r][k] * qdd[k];
            }
        }
    }
}

/* Verifies: SBMS-MAN-001 */
static void test_manip_axes_are_scaled_by_radii_under_unit_torque(void **state)
{
    /* for each axis u_k: |A^T u_k| = radius_k and A A^T u_k = radius_k^2 u_k */
    sbms_model_t m;
    sbms_dyn_ws_t ws;
    sbms_jac_t jac;
    sbms_ellipsoid_t e;
    double q[SBMS_MAX_DOF], qd[SBMS_MAX_DOF] = {0}, A[3][SBMS_MAX_DOF];
    fx_rng_t rng;
    int mi, trial, which, k, r, j;
    (void)state;
    fx_rng_seed(&rng, 51);
    for (mi = 0; mi < FX_NUM_MODELS; ++mi) {
        fx_load_model(fx_model_names[mi], &m);
        for (trial = 0; trial < 20; ++trial) {
            fx_uniform_vec(&rng, q, m.n, -FX_PI, FX_PI);
            assert_int_equal(sbms_dyn_eval(&m, q, qd, NULL, &ws), SBMS_OK);
            assert_int_equal(sbms_dyn_factor(&ws.mass), SBMS_OK);
            assert_int_equal(sbms_jac_ee(&ws.kin, &ws.mass, &jac), SBMS_OK);
            for (which = 0; which < 2; ++which) {
                double amax = 0.0;
                fx_junk(&e, sizeof e);
                assert_int_equal(sbms_manip_ellipsoid(&ws.mass, &jac, which ? SBMS_MANIP_BASE_HELD : SBMS_MANIP_FREE_BASE, &e),
                                 SBMS_OK);
                accel_map(&ws, which ? jac.J : jac.Jstar, m.n, A);
                for (r = 0; r < 3; ++r) {
                    amax = fmax(amax, fx_max_abs(A[r], m.n));
                }
                assert_true(e.radii[0] <= e.radii[1] && e.radii[1] <= e.radii[2]);
                for (k = 0; k < 3; ++k) {
                    double len2 = 0.0;
                    for (j = 0; j < m.n; ++j) {
                        double atu = 0.0;
                        for (r = 0; r < 3; ++r) {
                            atu += A[r][j] * e.axes[3 * r + k];
                        }
                        len2 += atu * atu;
                    }
                    fx_assert_close(sqrt(len2), e.radii[k], 0.0, 1e-12 * amax, "|A^T u| vs radius", k);
                }
                /* fewer joints than directions: rank n */
                if (m.n < 3) {
                    fx_assert_close(e.radii[0], 0.0, 0.0, 1e-14 * amax, "zero radius", 0);
                }
            }
        }
    }
}

/* Verifies: SBMS-MAN-001 */
static void test_manip_one_link_radius_is_tip_speed_over_inertia(void **state)
{
    /* n = 1: A = J_T / H*, a single radius |J_T| / H* */
    sbms_model_t m;
    sbms_dyn_ws_t ws;
    sbms_jac_t jac;
    sbms_ellipsoid_t e;
    const double q = 0.4, qd = 0.0;
    double len;
    (void)state;
    fx_load_model("onelink", &m);
    assert_int_equal(sbms_dyn_eval(&m, &q, &qd, NULL, &ws), SBMS_OK);
    assert_int_equal(sbms_dyn_factor(&ws.mass), SBMS_OK);
    assert_int_equal(sbms_jac_ee(&ws.kin, &ws.mass, &jac), SBMS_OK);

    assert_int_equal(sbms_manip_ellipsoid(&ws.mass, &jac, SBMS_MANIP_FREE_BASE, &e), SBMS_OK);

    len = sqrt(jac.Jstar[0][0] * jac.Jstar[0][0] + jac.Jstar[1][0] * jac.Jstar[1][0] + jac.Jstar[2][0] * jac.Jstar[2][0]);
    fx_assert_close(e.radii[2], len / ws.mass.Hstar[0][0], 1e-14, 0.0, "radius", 2);
    fx_assert_close(e.radii[1], 0.0, 0.0, 1e-15, "radius", 1);
}

/* Verifies: SBMS-MAN-001, SBMS-CORE-004 */
static void test_manip_rejects_unfactored_and_bad_selector(void **state)
{
    sbms_model_t m;
    sbms_dyn_ws_t ws;
    sbms_jac_t jac;
    sbms_ellipsoid_t e;
    const double q[6] = {0}, qd[6] = {0};
    (void)state;
    fx_load_model("table1", &m);
    assert_int_equal(sbms_dyn_eval(&m, q, qd, NULL, &ws), SBMS_OK);
    assert_int_equal(sbms_jac_ee(&ws.kin, &ws.mass, &jac), SBMS_OK);

    assert_int_equal(sbms_manip_ellipsoid(&ws.mass, &jac, SBMS_MANIP_FREE_BASE, &e), SBMS_E_ARG);
    assert_int_equal(sbms_dyn_factor(&ws.mass), SBMS_OK);
    assert_int_equal(sbms_manip_ellipsoid(&ws.mass, &jac, (sbms_manip_jacobian_t)7, &e), SBMS_E_ARG);
    jac.Jstar[1][2] = NAN;
    assert_int_equal(sbms_manip_ellipsoid(&ws.mass, &jac, SBMS_MANIP_FREE_BASE, &e), SBMS_E_NONFINITE);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_manip_axes_are_scaled_by_radii_under_unit_torque),
        cmocka_unit_test(test_manip_one_link_radius_is_tip_speed_over_inertia),
        cmocka_unit_test(test_manip_rejects_unfactored_and_bad_selector),
    };
    return cmocka_run_group_tests_name("manip", tests, NULL, NULL);
}
