/*
 * test_plant_node_torque.c - the plant node applies only torques a real actuator can give.
 *
 * Fault: a command with |tau| far beyond the model's limit (table1: 20 N m per joint).
 * Expected: the torque applied is the limit with the command's sign (so the run equals a
 * run commanded exactly at the limit, bit for bit), the state of that interval carries
 * flag bit 3 (torque saturated) and the summary counts it; the energy balance T - T0 = W
 * holds with the applied torque. A finite but absurd torque (1e300) does not end the run;
 * neither does a step whose result is not finite (flag bit 4: the step was undone).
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

#include "plant.h"
#include "plant_node.h"

#define FLAG_SATURATED (1 << 3)   /* state_t.flags bit 3, lcm_types/sbms_state_t.lcm */
#define FLAG_STEP_UNDONE (1 << 4) /* state_t.flags bit 4 */

/* a number of the node's JSON summary; fails the test if the key is missing */
static double summary_number(const sbms_plant_node_t *node, const char *key)
{
    static char buf[4096];
    (void)sbms_plant_node_summary_json(node, "test", buf, sizeof buf);
    return fx_json_number(buf, key);
}

/* one lockstep exchange by direct calls with tau_j = sign_j * magnitude */
static void exchange(sbms_plant_node_t *node, double magnitude, sbms_state_t *s)
{
    sbms_command_t c;
    int j;
    assert_int_equal(sbms_plant_node_make_state(node, 0, s), 0);
    memset(&c, 0, sizeof c);
    c.seq = s->seq;
    c.state_seq = s->seq;
    c.n = s->n;
    for (j = 0; j < s->n; ++j) {
        c.tau[j] = (j % 2 == 0 ? 1.0 : -1.0) * magnitude;
    }
    assert_int_equal(sbms_plant_node_handle_command(node, &c, 0.0), SBMS_PLANT_NODE_CMD_APPLIED);
    assert_int_equal(sbms_plant_node_advance(node), 0);
}

static void init_table1(sbms_plant_node_t *node, sbms_model_t *m)
{
    sbms_plant_node_config_t cfg;
    fx_load_model("table1", m);
    sbms_plant_node_config_default(&cfg);
    cfg.duration_s = 0.005;
    fx_junk(node, sizeof *node);
    assert_int_equal(sbms_plant_node_init(node, m, &cfg, NULL, NULL), 0);
}

/* Verifies: SBMS-PLT-004 */
static void test_plant_node_saturates_torque_at_the_model_limit(void **state)
{
    static sbms_plant_node_t big, lim;
    sbms_model_t m;
    sbms_state_t sb, sl;
    int k, j;
    (void)state;

    /* arrange: two nodes at rest; one commanded 1e6 N m, the other exactly the limit */
    init_table1(&big, &m);
    init_table1(&lim, &m);
    for (j = 0; j < m.n; ++j) {
        assert_true(m.joint_limited[j] && m.joint_tau_max_Nm[j] == 20.0);
    }

    /* act: 5 exchanges of 1 ms each */
    for (k = 0; k < 5; ++k) {
        exchange(&big, 1e6, &sb);
        exchange(&lim, 20.0, &sl);
    }
    assert_int_equal(sbms_plant_node_make_state(&big, 1, &sb), 0);
    assert_int_equal(sbms_plant_node_make_state(&lim, 1, &sl), 0);

    /* assert: the same motion as at the limit, bit for bit; flagged and counted */
    for (j = 0; j < m.n; ++j) {
        assert_true(sb.q[j] == sl.q[j]);
        assert_true(sb.qd[j] == sl.qd[j]);
    }
    assert_true(sb.work_J == sl.work_J);
    assert_true(sb.energy_J == sl.energy_J);
    print_message("max |qd| after 5 ms: %.6g rad/s\n", fx_max_abs(sb.qd, m.n));
    assert_true(fx_max_abs(sb.qd, m.n) < 10.0);  /* 1e6 N m for 5 ms gives ~1e4 rad/s and more */
    assert_int_equal(sb.flags & FLAG_SATURATED, FLAG_SATURATED);
    assert_int_equal(sl.flags & FLAG_SATURATED, 0);
    fx_assert_close(summary_number(&big, "torque_saturated_steps"), 5.0, 0.0, 0.0, "saturated steps", 0);
    fx_assert_close(summary_number(&lim, "torque_saturated_steps"), 0.0, 0.0, 0.0, "saturated steps", 1);
    fx_assert_close(summary_number(&big, "tau_applied_max_Nm"), 20.0, 0.0, 0.0, "max |tau| applied", 0);
    /* energy balance with the applied torque (to RK4 precision) */
    fx_assert_close(big.energy_err_J, 0.0, 0.0, 1e-9, "T - T0 - W", 0);
    assert_true(big.diag.work_J > 0.0);
}

/* Verifies: SBMS-PLT-004 */
static void test_plant_node_joint_without_a_limit_saturates_at_the_default_tau_max(void **state)
{
    static sbms_plant_node_t node;
    sbms_plant_node_config_t cfg;
    sbms_model_t m;
    sbms_state_t s;
    (void)state;

    /* arrange: table1 with no limits on joint 0 and the torque limit omitted on joint 1
       (the loader's sentinel, the largest double); the default --tau-max is 1000 N m */
    fx_load_model("table1", &m);
    m.joint_limited[0] = 0;
    m.joint_tau_max_Nm[1] = 1.7976931348623157e308;
    sbms_plant_node_config_default(&cfg);
    cfg.duration_s = 0.001;
    fx_junk(&node, sizeof node);
    assert_int_equal(sbms_plant_node_init(&node, &m, &cfg, NULL, NULL), 0);

    /* act: one exchange at 1e6 N m */
    exchange(&node, 1e6, &s);
    assert_int_equal(sbms_plant_node_make_state(&node, 1, &s), 0);

    /* assert: joints 0 and 1 at 1000 N m, the others at their 20 N m */
    fx_assert_close(summary_number(&node, "tau_applied_max_Nm"), 1000.0, 0.0, 0.0, "max |tau|", 0);
    assert_int_equal(s.flags & FLAG_SATURATED, FLAG_SATURATED);
    fx_assert_close(node.energy_err_J, 0.0, 0.0, 1e-9, "T - T0 - W", 0);
}

/* Verifies: SBMS-PLT-004, SBMS-PLT-005 */
static void test_plant_node_absurd_finite_torque_does_not_end_the_run(void **state)
{
    static sbms_plant_node_t node;
    sbms_model_t m;
    sbms_state_t s;
    int j;
    (void)state;

    /* arrange */
    init_table1(&node, &m);

    /* act: 1e300 N m on every joint for the whole duration */
    while (!sbms_plant_node_done(&node)) {
        exchange(&node, 1e300, &s);
    }
    assert_int_equal(sbms_plant_node_make_state(&node, 1, &s), 0);

    /* assert: the run reached its end with a finite, bounded state */
    assert_int_equal(node.count.steps, 5);
    for (j = 0; j < m.n; ++j) {
        assert_true(isfinite(s.q[j]) && isfinite(s.qd[j]) && fabs(s.qd[j]) < 10.0);
    }
    assert_int_equal(s.flags & FLAG_SATURATED, FLAG_SATURATED);
    fx_assert_close(node.energy_err_J, 0.0, 0.0, 1e-9, "T - T0 - W", 0);
}

/* Verifies: SBMS-PLT-005 */
static void test_plant_node_nonfinite_step_is_undone_and_the_run_goes_on(void **state)
{
    static sbms_plant_node_t node;
    sbms_plant_node_config_t cfg;
    sbms_plant_state_t x0;
    sbms_model_t m;
    sbms_state_t s0, s;
    int k, j;
    (void)state;

    /* arrange: joint rates so large that any step overflows (qd^2 > 1e308) */
    fx_load_model("table1", &m);
    sbms_plant_node_config_default(&cfg);
    cfg.duration_s = 0.003;
    sbms_plant_state_rest(&x0);
    x0.qd[0] = 1e200;
    fx_junk(&node, sizeof node);
    assert_int_equal(sbms_plant_node_init(&node, &m, &cfg, &x0, NULL), 0);

    /* act: three exchanges with a small torque */
    for (k = 0; k < 3; ++k) {
        exchange(&node, 1.0, &s);
        if (k == 0) {
            s0 = s;
        }
    }
    assert_int_equal(sbms_plant_node_done(&node), 1);
    assert_int_equal(sbms_plant_node_make_state(&node, 1, &s), 0);

    /* assert: every step was undone (the state kept), flagged and counted; time went on */
    assert_int_equal(s.seq, 3);
    assert_int_equal(s.utime, 3000);
    for (j = 0; j < m.n; ++j) {
        assert_true(s.q[j] == s0.q[j] && s.qd[j] == s0.qd[j]);
    }
    assert_int_equal(s.flags & FLAG_STEP_UNDONE, FLAG_STEP_UNDONE);
    fx_assert_close(summary_number(&node, "steps_undone"), 3.0, 0.0, 0.0, "steps undone", 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_plant_node_saturates_torque_at_the_model_limit),
        cmocka_unit_test(test_plant_node_joint_without_a_limit_saturates_at_the_default_tau_max),
        cmocka_unit_test(test_plant_node_absurd_finite_torque_does_not_end_the_run),
        cmocka_unit_test(test_plant_node_nonfinite_step_is_undone_and_the_run_goes_on),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
