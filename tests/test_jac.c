/*
 * test_jac.c - end-effector Jacobians against finite differences of the kinematics and
 * against the base motion that zero momentum implies, the latter from the plant's own
 * dynamics (sim/plant.h), which shares no code with the core's momentum matrices.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <string.h>

#include "sbms/jac.h"
#include "sbms/la.h"
#include "plant.h"
#include "support/fixtures.h"

/* Verifies: SBMS-JAC-001 */
static void test_jac_base_held_matches_finite_differences_of_kinematics(void **state)
{
    /* linear rows: d p_ee / dq; angular rows: the rotation rate from dR R^T */
    const double h = 1e-6;
    sbms_model_t m;
    sbms_dyn_ws_t ws;
    sbms_kin_t kp, km;
    sbms_jac_t jac;
    double q[SBMS_MAX_DOF], qd[SBMS_MAX_DOF] = {0}, qp[SBMS_MAX_DOF];
    fx_rng_t rng;
    int mi, trial, j, k;
    (void)state;
    fx_rng_seed(&rng, 41);
    for (mi = 0; mi < FX_NUM_MODELS; ++mi) {
        fx_load_model(fx_model_names[mi], &m);
        for (trial = 0; trial < 20; ++trial) {
            fx_uniform_vec(&rng, q, m.n, -FX_PI, FX_PI);
            assert_int_equal(sbms_dyn_eval(&m, q, qd, NULL, &ws), SBMS_OK);
            fx_junk(&jac, sizeof jac);

            assert_int_equal(sbms_jac_ee(&ws.kin, &ws.mass, &jac), SBMS_OK);

            for (j = 0; j < m.n; ++j) {
                double dR[9], w[3];
                const double *R = ws.kin.R_b_ee;
                memcpy(qp, q, sizeof qp);
                qp[j] = q[j] + h;
                assert_int_equal(sbms_kin_forward(&m, qp, &kp), SBMS_OK);
                qp[j] = q[j] - h;
                assert_int_equal(sbms_kin_forward(&m, qp, &km), SBMS_OK);
                for (k = 0; k < 9; ++k) {
                    dR[k] = (kp.R_b_ee[k] - km.R_b_ee[k]) / (2 * h);
                }
                /* [w]x = dR R^T */
                w[0] = dR[6] * R[3] + dR[7] * R[4] + dR[8] * R[5];
                w[1] = dR[0] * R[6] + dR[1] * R[7] + dR[2] * R[8];
                w[2] = dR[3] * R[0] + dR[4] * R[1] + dR[5] * R[2];
                for (k = 0; k < 3; ++k) {
                    fx_assert_close(jac.J[k][j], (kp.p_b_ee[k] - km.p_b_ee[k]) / (2 * h), 0.0, 1e-8, "J lin", 3 * j + k);
                    fx_assert_close(jac.J[3 + k][j], w[k], 0.0, 1e-8, "J ang", 3 * j + k);
                }
            }
        }
    }
}

/* Verifies: SBMS-JAC-002 */
static void test_jac_generalized_gives_end_effector_velocity_of_free_system(void **state)
{
    /* v_ee = J qd + v0 + w0 x p_ee, w_ee = J_ang qd + w0 with the zero-momentum twist
     * [v0; w0] of the plant (its composite inertia about the base, not the core's H_b, H_bq) */
    sbms_model_t m;
    sbms_dyn_ws_t ws;
    sbms_jac_t jac;
    static sbms_plant_t plant;
    double q[SBMS_MAX_DOF], qd[SBMS_MAX_DOF], tw[6];
    fx_rng_t rng;
    int mi, trial, j, k;
    (void)state;
    fx_rng_seed(&rng, 42);
    for (mi = 0; mi < FX_NUM_MODELS; ++mi) {
        fx_load_model(fx_model_names[mi], &m);
        assert_int_equal(sbms_plant_init(&plant, &m, NULL), SBMS_OK);
        for (trial = 0; trial < 50; ++trial) {
            double wxp[3], v_ref[6], v_star[6];
            fx_uniform_vec(&rng, q, m.n, -FX_PI, FX_PI);
            fx_uniform_vec(&rng, qd, m.n, -1.0, 1.0);
            assert_int_equal(sbms_dyn_eval(&m, q, qd, NULL, &ws), SBMS_OK);
            assert_int_equal(sbms_plant_zero_momentum_twist(&plant.params, q, qd, tw), SBMS_OK);

            assert_int_equal(sbms_jac_ee(&ws.kin, &ws.mass, &jac), SBMS_OK);

            sbms_la_cross(wxp, tw + 3, ws.kin.p_b_ee);
            for (k = 0; k < 6; ++k) {
                v_ref[k] = (k < 3) ? tw[k] + wxp[k] : tw[k];
                v_star[k] = 0.0;
                for (j = 0; j < m.n; ++j) {
                    v_ref[k] += jac.J[k][j] * qd[j];
                    v_star[k] += jac.Jstar[k][j] * qd[j];
                }
            }
            for (k = 0; k < 6; ++k) {
                fx_assert_close(v_star[k], v_ref[k], 0.0, 1e-14 * (1.0 + fx_max_abs(v_ref, 6)), "J* qd", k);
            }
        }
    }
}

/* Verifies: SBMS-CORE-004 */
static void test_jac_rejects_mismatched_workspace(void **state)
{
    sbms_model_t m;
    sbms_dyn_ws_t ws;
    sbms_jac_t jac;
    const double q[6] = {0}, qd[6] = {0};
    (void)state;
    fx_load_model("table1", &m);
    assert_int_equal(sbms_dyn_eval(&m, q, qd, NULL, &ws), SBMS_OK);

    ws.mass.n = 5;
    assert_int_equal(sbms_jac_ee(&ws.kin, &ws.mass, &jac), SBMS_E_ARG);
    assert_int_equal(sbms_jac_ee(NULL, &ws.mass, &jac), SBMS_E_ARG);
    assert_int_equal(sbms_jac_ee(&ws.kin, &ws.mass, NULL), SBMS_E_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_jac_base_held_matches_finite_differences_of_kinematics),
        cmocka_unit_test(test_jac_generalized_gives_end_effector_velocity_of_free_system),
        cmocka_unit_test(test_jac_rejects_mismatched_workspace),
    };
    return cmocka_run_group_tests_name("jac", tests, NULL, NULL);
}
