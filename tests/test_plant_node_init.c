/*
 * test_plant_node_init.c - sbms_plant_node_init checks its configuration one field at a time.
 *
 * Fault: one field of an otherwise default (valid) configuration is out of its range (below,
 * above, NaN, infinite, an enum value that does not exist).
 * Expected: -1, node.error is exactly "<field>: <reason>" with the field named as in
 * sbms_plant_node_config_t, nothing is subscribed (an LCM instance is passed), and the
 * caller's configuration is unchanged; the same field at each end of its range is accepted
 * (so the check is the documented range, SBMS_PLANT_NODE_* in plant_node.h, not a tighter
 * one). The model and the initial state are checked too, each with its own text.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <string.h>

#include <lcm/lcm.h>

#include "sbms/model.h"
#include "sbms/status.h"
#include "support/fixtures.h"

#include "plant.h"
#include "plant_node.h"

static sbms_plant_node_t g_node;
static sbms_model_t g_model;

enum { F_DT, F_SUBSTEPS, F_TAU_MAX, F_MODE, F_INTEGRATOR, F_CMD_TIMEOUT, F_STALE, F_DURATION, F_HEALTH };

typedef struct {
    int field;
    double value;        /* for the int and enum fields: converted */
    const char *error;   /* NULL: accepted */
} init_case_t;

#define DT_ERR "dt_s: must be in [1e-6, 1] s"
#define SUB_ERR "substeps: must be in [1, 1000000]"
#define TAU_ERR "tau_max_Nm: must be in (0, 1e6] N m"
#define MODE_ERR "mode: must be lockstep or realtime"
#define INT_ERR "integrator: must be rk4, semi-euler or euler"
#define CMD_ERR "cmd_timeout_s: must be in (0, 3600] s"
#define STALE_ERR "stale_s: must be in (0, 3600] s"
#define DUR_ERR "duration_s: must be at most 1e7 s (<= 0: unlimited)"
#define HP_ERR "health_period_s: must be in (0, 1] s (0: the default, 1 s)"

static void set_field(sbms_plant_node_config_t *c, int field, double v)
{
    switch (field) {
    case F_DT: c->dt_s = v; break;
    case F_SUBSTEPS: c->substeps = (int)v; break;
    case F_TAU_MAX: c->tau_max_Nm = v; break;
    case F_MODE: c->mode = (sbms_plant_node_mode_t)(int)v; break;
    case F_INTEGRATOR: c->integrator = (sbms_plant_integrator_t)(int)v; break;
    case F_CMD_TIMEOUT: c->cmd_timeout_s = v; break;
    case F_STALE: c->stale_s = v; break;
    case F_DURATION: c->duration_s = v; break;
    default: c->health_period_s = v; break;
    }
}

static int setup(void **state)
{
    (void)state;
    fx_load_model("table1", &g_model);
    return 0;
}

/* Verifies: SBMS-PLT-012, SBMS-ERR-001 */
static void test_plant_node_init_names_the_one_bad_field_and_accepts_its_range_ends(void **state)
{
    static const init_case_t cases[] = {
        {F_DT, 0.99e-6, DT_ERR}, {F_DT, 1.0000001, DT_ERR}, {F_DT, -1e-3, DT_ERR},
        {F_DT, NAN, DT_ERR}, {F_DT, INFINITY, DT_ERR},
        {F_DT, 1e-6, NULL}, {F_DT, 1.0, NULL},
        {F_SUBSTEPS, 0, SUB_ERR}, {F_SUBSTEPS, -1, SUB_ERR}, {F_SUBSTEPS, 1000001, SUB_ERR},
        {F_SUBSTEPS, 1, NULL}, {F_SUBSTEPS, 1000000, NULL},
        {F_TAU_MAX, 0.0, TAU_ERR}, {F_TAU_MAX, -5.0, TAU_ERR}, {F_TAU_MAX, 1.000001e6, TAU_ERR},
        {F_TAU_MAX, NAN, TAU_ERR}, {F_TAU_MAX, INFINITY, TAU_ERR},
        {F_TAU_MAX, 1e-300, NULL}, {F_TAU_MAX, 1e6, NULL},
        {F_MODE, 2, MODE_ERR}, {F_MODE, -1, MODE_ERR},
        {F_MODE, SBMS_PLANT_NODE_LOCKSTEP, NULL}, {F_MODE, SBMS_PLANT_NODE_REALTIME, NULL},
        {F_INTEGRATOR, 3, INT_ERR}, {F_INTEGRATOR, -1, INT_ERR},
        {F_INTEGRATOR, SBMS_PLANT_RK4, NULL}, {F_INTEGRATOR, SBMS_PLANT_EULER, NULL},
        {F_CMD_TIMEOUT, 0.0, CMD_ERR}, {F_CMD_TIMEOUT, -0.1, CMD_ERR}, {F_CMD_TIMEOUT, 3600.001, CMD_ERR},
        {F_CMD_TIMEOUT, NAN, CMD_ERR}, {F_CMD_TIMEOUT, 1e-9, NULL}, {F_CMD_TIMEOUT, 3600.0, NULL},
        {F_STALE, 0.0, STALE_ERR}, {F_STALE, -0.1, STALE_ERR}, {F_STALE, 3600.001, STALE_ERR},
        {F_STALE, NAN, STALE_ERR}, {F_STALE, 1e-9, NULL}, {F_STALE, 3600.0, NULL},
        {F_DURATION, 1.0000001e7, DUR_ERR}, {F_DURATION, INFINITY, DUR_ERR}, {F_DURATION, NAN, DUR_ERR},
        {F_DURATION, 1e7, NULL}, {F_DURATION, 0.0, NULL}, {F_DURATION, -1.0, NULL},
        {F_HEALTH, -1e-3, HP_ERR}, {F_HEALTH, 1.0001, HP_ERR}, {F_HEALTH, NAN, HP_ERR},
        {F_HEALTH, 1e-9, NULL}, {F_HEALTH, 1.0, NULL}, {F_HEALTH, 0.0, NULL},
    };
    lcm_t *lcm = lcm_create("memq://");
    size_t k;
    (void)state;
    assert_non_null(lcm);
    for (k = 0; k < sizeof cases / sizeof cases[0]; ++k) {
        sbms_plant_node_config_t cfg, copy;
        int r;
        sbms_plant_node_config_default(&cfg);
        set_field(&cfg, cases[k].field, cases[k].value);
        memcpy(&copy, &cfg, sizeof cfg);
        fx_junk(&g_node, sizeof g_node);

        r = sbms_plant_node_init(&g_node, &g_model, &cfg, NULL, lcm);

        assert_memory_equal(&copy, &cfg, sizeof cfg);   /* the caller's configuration */
        if (cases[k].error != NULL) {
            if (r != -1 || strcmp(g_node.error, cases[k].error) != 0) {
                fail_msg("case %zu (field %d = %g): got %d '%s', want -1 '%s'", k, cases[k].field,
                         cases[k].value, r, g_node.error, cases[k].error);
            }
            assert_null(g_node.sub);   /* nothing subscribed */
            assert_null(g_node.lcm);
        } else {
            if (r != 0) {
                fail_msg("case %zu (field %d = %g) rejected: '%s'", k, cases[k].field, cases[k].value,
                         g_node.error);
            }
            assert_non_null(g_node.sub);
            assert_string_equal(g_node.error, "");
            sbms_plant_node_close(&g_node);
        }
    }
    lcm_destroy(lcm);
}

/* Verifies: SBMS-PLT-012 */
static void test_plant_node_init_health_period_zero_means_the_default(void **state)
{
    sbms_plant_node_config_t cfg;
    (void)state;
    sbms_plant_node_config_default(&cfg);
    cfg.health_period_s = 0.0;
    assert_int_equal(sbms_plant_node_init(&g_node, &g_model, &cfg, NULL, NULL), 0);
    assert_true(g_node.config.health_period_s == 1.0);
    cfg.health_period_s = 0.25;
    assert_int_equal(sbms_plant_node_init(&g_node, &g_model, &cfg, NULL, NULL), 0);
    assert_true(g_node.config.health_period_s == 0.25);
    /* the steps implied by the largest duration over the smallest step: 1e13, exact */
    cfg.duration_s = 1e7;
    cfg.dt_s = 1e-6;
    assert_int_equal(sbms_plant_node_init(&g_node, &g_model, &cfg, NULL, NULL), 0);
    assert_true(g_node.exchanges_total == 10000000000000LL);
}

/* Verifies: SBMS-PLT-012, SBMS-PLT-003 */
static void test_plant_node_init_names_a_missing_or_bad_model_and_a_bad_initial_state(void **state)
{
    sbms_model_t bad;
    sbms_plant_state_t x0;
    char want[160];
    (void)state;

    assert_int_equal(sbms_plant_node_init(&g_node, NULL, NULL, NULL, NULL), -1);
    assert_string_equal(g_node.error, "no model");

    memcpy(&bad, &g_model, sizeof bad);
    bad.body_mass[1] = (sbms_real)0.0;   /* a massless link: not a plant */
    assert_int_equal(sbms_plant_node_init(&g_node, &bad, NULL, NULL, NULL), -1);
    snprintf(want, sizeof want, "plant model rejected: %s", sbms_status_str(SBMS_E_MODEL));
    assert_string_equal(g_node.error, want);

    sbms_plant_state_rest(&x0);
    x0.qd[1] = NAN;
    assert_int_equal(sbms_plant_node_init(&g_node, &g_model, NULL, &x0, NULL), -1);
    snprintf(want, sizeof want, "initial state rejected: %s", sbms_status_str(SBMS_E_NONFINITE));
    assert_string_equal(g_node.error, want);

    /* and a NULL node is refused without touching anything */
    assert_int_equal(sbms_plant_node_init(NULL, &g_model, NULL, NULL, NULL), -1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_plant_node_init_names_the_one_bad_field_and_accepts_its_range_ends),
        cmocka_unit_test(test_plant_node_init_health_period_zero_means_the_default),
        cmocka_unit_test(test_plant_node_init_names_a_missing_or_bad_model_and_a_bad_initial_state),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
