/**
 * @file test_model_c.c
 * @brief Compiled-in models (python3 -m sbms_tools.model_c, mk/model_c.mk) are bit for bit
 *        the models the JSON loader reads from the same file, and so give the same H*_q and
 *        c*, bit for bit.
 *
 * Every models/<m>.json is generated as build/.../gen/models/<m>_model.c (symbol
 * sbms_model_c_<m>) and linked in; SBMS_MODEL_C_LIST (compiled in by mk/model_c.mk) is
 * X(m, "models/<m>.json") for each. The independent source is the host loader
 * (firmware/platform/model_json.c, cJSON + strtod) reading the JSON text: both models go through
 * sbms_model_prepare(), then every parameter is compared bit for bit (memcmp of the used
 * entries), and H*_q and c* from sbms_dyn_eval at three states must be bit-identical too.
 * Compiled with -DSBMS_REAL_FLOAT (test_model_c_float.c), the same holds for the float
 * build, where the loader rounds each double to float once more.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdio.h>
#include <string.h>

#include "sbms/dyn.h"
#include "sbms_model_json.h"
#include "support/sbms_test.h"

#ifndef SBMS_MODEL_C_LIST
#error "SBMS_MODEL_C_LIST must list the generated models (mk/model_c.mk)"
#endif

#define X(sym, path) extern sbms_model_t sbms_model_c_##sym;
SBMS_MODEL_C_LIST
#undef X

typedef struct {
    const char *name;
    const char *path;
    const sbms_model_t *generated;
} model_case_t;

#define X(sym, path) {#sym, path, &sbms_model_c_##sym},
static const model_case_t CASES[] = {SBMS_MODEL_C_LIST};
#undef X
#define N_CASES ((int)(sizeof CASES / sizeof CASES[0]))

/* Asserts that n entries of a and b (sbms_real) have the same bits. */
static void assert_same_bits(const sbms_real *a, const sbms_real *b, int n, const char *model,
                             const char *what)
{
    int i;
    for (i = 0; i < n; i++) {
        if (memcmp(&a[i], &b[i], sizeof a[i]) != 0) {
            fail_msg("%s: %s[%d]: compiled-in %.17g, loaded %.17g", model, what, i,
                     (double)a[i], (double)b[i]);
        }
    }
}

/* The loaded and the compiled-in model of one case, both prepared. */
static void both_models(const model_case_t *c, sbms_model_t *loaded, sbms_model_t *compiled)
{
    char path[512], err[256];
    sbms_model_issue_t issue;

    if (sbms_model_json_load(sbms_test_path(path, sizeof path, c->path), loaded, err, sizeof err) != 0) {
        fail_msg("cannot load %s: %s", path, err);
    }
    /* a copy: the linked object itself stays as generated */
    *compiled = *c->generated;
    if (sbms_model_prepare(compiled, &issue) != SBMS_OK) {
        fail_msg("%s: compiled-in model rejected: %s %s [%d]", c->name,
                 sbms_model_field_str(issue.field), sbms_model_defect_str(issue.defect), issue.index);
    }
}

/* Verifies: SBMS-MOD-007 */
static void test_model_c_parameters_equal_loaded_bit_for_bit(void **state)
{
    int k, j;
    (void)state;
    assert_true(N_CASES >= 5);
    for (k = 0; k < N_CASES; k++) {
        sbms_model_t loaded, compiled;
        const char *m = CASES[k].name;
        int nb;
        both_models(&CASES[k], &loaded, &compiled);

        assert_string_equal(compiled.name, loaded.name);
        assert_int_equal(compiled.n, loaded.n);
        nb = loaded.n + 1;
        assert_same_bits(compiled.body_mass, loaded.body_mass, nb, m, "body_mass");
        assert_same_bits(&compiled.body_inertia[0][0], &loaded.body_inertia[0][0], 9 * nb, m, "body_inertia");
        assert_same_bits(&compiled.body_a[1][0], &loaded.body_a[1][0], 3 * loaded.n, m, "body_a");
        assert_same_bits(&compiled.body_b[0][0], &loaded.body_b[0][0], 3 * nb, m, "body_b");
        assert_same_bits(&compiled.joint_axis[0][0], &loaded.joint_axis[0][0], 3 * loaded.n, m, "joint_axis");
        assert_same_bits(&compiled.mass_total_kg, &loaded.mass_total_kg, 1, m, "mass_total_kg");
        assert_int_equal(compiled.links_inertia_diagonal, loaded.links_inertia_diagonal);
        for (j = 0; j < loaded.n; j++) {
            assert_int_equal(compiled.joint_limited[j], loaded.joint_limited[j]);
            if (loaded.joint_limited[j]) {
                assert_same_bits(&compiled.joint_q_min_rad[j], &loaded.joint_q_min_rad[j], 1, m, "joint_q_min_rad");
                assert_same_bits(&compiled.joint_q_max_rad[j], &loaded.joint_q_max_rad[j], 1, m, "joint_q_max_rad");
                assert_same_bits(&compiled.joint_qd_max_rad_s[j], &loaded.joint_qd_max_rad_s[j], 1, m, "joint_qd_max_rad_s");
                assert_same_bits(&compiled.joint_tau_max_Nm[j], &loaded.joint_tau_max_Nm[j], 1, m, "joint_tau_max_Nm");
            }
        }
    }
}

/* Verifies: SBMS-MOD-007 */
static void test_model_c_hstar_and_cstar_equal_loaded_bit_for_bit(void **state)
{
    /* q = 0, the paper's goal (padded), and a state with every joint far from zero */
    static const double Q[3][SBMS_MAX_DOF] = {
        {0},
        {0.3, 0.2, 0.1, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1, 0.6, 0.5, 0.4},
        {-2.9, 1.7, -0.8, 2.4, -1.3, 0.6, 3.0, -2.2, 1.1, -0.4, 2.8, -1.9}};
    static sbms_dyn_ws_t ws_loaded, ws_compiled;
    int k, s, i;
    (void)state;
    for (k = 0; k < N_CASES; k++) {
        sbms_model_t loaded, compiled;
        const char *m = CASES[k].name;
        both_models(&CASES[k], &loaded, &compiled);
        for (s = 0; s < 3; s++) {
            sbms_real q[SBMS_MAX_DOF], qd[SBMS_MAX_DOF];
            for (i = 0; i < SBMS_MAX_DOF; i++) {
                q[i] = (sbms_real)Q[s][i];
                qd[i] = (sbms_real)(0.5 - 0.1 * i);
            }
            memset(&ws_loaded, 0x5a, sizeof ws_loaded);
            memset(&ws_compiled, 0xa5, sizeof ws_compiled);
            assert_int_equal(sbms_dyn_eval(&loaded, q, qd, NULL, &ws_loaded), SBMS_OK);
            assert_int_equal(sbms_dyn_eval(&compiled, q, qd, NULL, &ws_compiled), SBMS_OK);
            for (i = 0; i < loaded.n; i++) {
                assert_same_bits(ws_compiled.mass.Hstar[i], ws_loaded.mass.Hstar[i], loaded.n, m, "Hstar row");
            }
            assert_same_bits(ws_compiled.bias.cstar, ws_loaded.bias.cstar, loaded.n, m, "cstar");
            /* not trivially equal: H*_q is positive on the diagonal */
            assert_true(ws_loaded.mass.Hstar[0][0] > 0);
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_model_c_parameters_equal_loaded_bit_for_bit),
        cmocka_unit_test(test_model_c_hstar_and_cstar_equal_loaded_bit_for_bit),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
