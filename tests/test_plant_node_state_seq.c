/*
 * test_plant_node_state_seq.c - the real-time plant checks which state a command answers.
 *
 * Fault: a command arrives fresh (just received) but answers a state the plant never
 * published (state_seq ahead of the latest state), or a state far older than the latest
 * (a delayed or replayed message).
 * Expected: both are ignored (zero torque stays held, the stale flag stays set), and the
 * summary counts them by reason: commands_unknown_state, commands_old_state. The age
 * limit in states is --stale over the state period (0.1 s / 1 ms = 100 states here).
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

static double summary_number(const sbms_plant_node_t *node, const char *key)
{
    static char buf[4096];
    (void)sbms_plant_node_summary_json(node, "test", buf, sizeof buf);
    return fx_json_number(buf, key);
}

static void command(long long seq, long long state_seq, int n, sbms_command_t *c)
{
    memset(c, 0, sizeof *c);
    c->seq = seq;
    c->state_seq = state_seq;
    c->n = n;
    c->tau[0] = 5.0;
}

/* Verifies: SBMS-PLT-007 */
static void test_plant_node_realtime_ignores_answers_to_unpublished_or_old_states(void **state)
{
    static sbms_plant_node_t node;
    sbms_plant_node_config_t cfg;
    sbms_model_t m;
    sbms_state_t s;
    sbms_command_t c;
    int k;
    (void)state;

    /* arrange: realtime, 1 ms states, no command yet; 200 states published (0..199) */
    fx_load_model("table1", &m);
    sbms_plant_node_config_default(&cfg);
    cfg.mode = SBMS_PLANT_NODE_REALTIME;
    cfg.duration_s = 1.0;
    fx_junk(&node, sizeof node);
    assert_int_equal(sbms_plant_node_init(&node, &m, &cfg, NULL, NULL), 0);
    for (k = 0; k < 200; ++k) {
        assert_int_equal(sbms_plant_node_make_state(&node, 0, &s), 0);
        (void)sbms_plant_node_hold(&node, 0.0);
        assert_int_equal(sbms_plant_node_advance(&node), 0);
    }
    assert_int_equal(sbms_plant_node_make_state(&node, 0, &s), 0);
    assert_int_equal(s.seq, 200);

    /* act: fresh arrivals answering state 5000 (never published) and state 50 (150 old) */
    command(1, 5000, m.n, &c);
    const sbms_plant_node_cmd_result_t r_future = sbms_plant_node_handle_command(&node, &c, 1.0);
    command(2, 50, m.n, &c);
    const sbms_plant_node_cmd_result_t r_old = sbms_plant_node_handle_command(&node, &c, 1.0);
    const int stale = sbms_plant_node_hold(&node, 1.0);

    /* assert: both ignored, zero torque held, counted by reason */
    assert_int_equal(r_future, SBMS_PLANT_NODE_CMD_IGNORED);
    assert_int_equal(r_old, SBMS_PLANT_NODE_CMD_IGNORED);
    assert_int_equal(stale, 1);
    assert_true(node.tau_Nm[0] == 0.0);
    fx_assert_close(summary_number(&node, "commands_unknown_state"), 1.0, 0.0, 0.0, "unknown", 0);
    fx_assert_close(summary_number(&node, "commands_old_state"), 1.0, 0.0, 0.0, "old", 0);

    /* an answer to the latest state, or one within the limit (100 states old), is used */
    command(3, 100, m.n, &c);
    assert_int_equal(sbms_plant_node_handle_command(&node, &c, 1.0), SBMS_PLANT_NODE_CMD_APPLIED);
    command(4, 200, m.n, &c);
    assert_int_equal(sbms_plant_node_handle_command(&node, &c, 1.0), SBMS_PLANT_NODE_CMD_APPLIED);
    assert_int_equal(sbms_plant_node_hold(&node, 1.0), 0);
    assert_true(node.tau_Nm[0] == 5.0);

    /* the held answer to state 200 goes stale once the latest state is 101 states past it,
       even if no wall time passed (a held plant clock; the receive age alone is 0 here) */
    for (k = 0; k < 100; ++k) {
        assert_int_equal(sbms_plant_node_advance(&node), 0);
        assert_int_equal(sbms_plant_node_make_state(&node, 0, &s), 0);
        assert_int_equal(sbms_plant_node_hold(&node, 1.0), 0);
    }
    assert_int_equal(s.seq, 300);
    assert_int_equal(sbms_plant_node_advance(&node), 0);
    assert_int_equal(sbms_plant_node_make_state(&node, 0, &s), 0);
    assert_int_equal(sbms_plant_node_hold(&node, 1.0), 1);
    assert_true(node.tau_Nm[0] == 0.0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_plant_node_realtime_ignores_answers_to_unpublished_or_old_states),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
