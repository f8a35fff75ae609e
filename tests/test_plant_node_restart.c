/*
 * test_plant_node_restart.c - a restarted controller is heard at once by the real-time plant.
 *
 * Fault: the controller restarts; its command seq starts again at 0 while the plant still
 * holds the old controller's last command (seq 1000).
 * Expected: the new controller's first command (answering the latest state) is applied at
 * once, not only after the held command went stale (--stale, 0.1 s): commands are ordered
 * by the state they answer (state_seq), the plant's own sequence, not by the sender's seq.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <string.h>

#include "sbms/model.h"
#include "support/fixtures.h"

#include "plant.h"
#include "plant_node.h"

static void command(const sbms_state_t *s, long long seq, double tau0, sbms_command_t *c)
{
    memset(c, 0, sizeof *c);
    c->seq = seq;
    c->state_seq = s->seq;
    c->state_utime = s->utime;
    c->n = s->n;
    c->tau[0] = tau0;
}

/* Verifies: SBMS-PLT-007 */
static void test_plant_node_realtime_applies_a_restarted_controllers_first_command(void **state)
{
    static sbms_plant_node_t node;
    sbms_plant_node_config_t cfg;
    sbms_model_t m;
    sbms_state_t s;
    sbms_command_t c;
    double t_s = 0.0;
    int k;
    (void)state;

    /* arrange: realtime node, 1 ms steps; the old controller answered states 0..9 with
       seq 1000..1009 and tau_0 = +1 N m */
    fx_load_model("table1", &m);
    sbms_plant_node_config_default(&cfg);
    cfg.mode = SBMS_PLANT_NODE_REALTIME;
    cfg.duration_s = 1.0;
    fx_junk(&node, sizeof node);
    assert_int_equal(sbms_plant_node_init(&node, &m, &cfg, NULL, NULL), 0);
    for (k = 0; k < 10; ++k) {
        assert_int_equal(sbms_plant_node_make_state(&node, 0, &s), 0);
        command(&s, 1000 + k, 1.0, &c);
        assert_int_equal(sbms_plant_node_handle_command(&node, &c, t_s),
                         SBMS_PLANT_NODE_CMD_APPLIED);
        assert_int_equal(sbms_plant_node_hold(&node, t_s), 0);
        assert_int_equal(sbms_plant_node_advance(&node), 0);
        t_s += 1e-3;
    }

    /* act: the restarted controller answers state 10 with seq 0 and tau_0 = -1 N m */
    assert_int_equal(sbms_plant_node_make_state(&node, 0, &s), 0);
    command(&s, 0, -1.0, &c);
    const sbms_plant_node_cmd_result_t r = sbms_plant_node_handle_command(&node, &c, t_s);
    const int stale = sbms_plant_node_hold(&node, t_s + 1e-3);

    /* assert: applied at once, its torque held, not stale */
    assert_int_equal(r, SBMS_PLANT_NODE_CMD_APPLIED);
    assert_int_equal(stale, 0);
    assert_true(node.tau_Nm[0] == -1.0);
    assert_int_equal(node.count.commands_applied, 11);
    assert_int_equal(node.count.commands_ignored, 0);

    /* and its next command (seq 1, state 11) too; a late duplicate of the old one is not */
    assert_int_equal(sbms_plant_node_advance(&node), 0);
    assert_int_equal(sbms_plant_node_make_state(&node, 0, &s), 0);
    command(&s, 1, -2.0, &c);
    assert_int_equal(sbms_plant_node_handle_command(&node, &c, t_s + 2e-3), SBMS_PLANT_NODE_CMD_APPLIED);
    c.seq = 1009;
    c.state_seq = 9;
    c.tau[0] = 1.0;
    assert_int_equal(sbms_plant_node_handle_command(&node, &c, t_s + 2e-3), SBMS_PLANT_NODE_CMD_IGNORED);
    assert_true(node.tau_Nm[0] == -2.0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_plant_node_realtime_applies_a_restarted_controllers_first_command),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
