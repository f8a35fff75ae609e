/*
 * test_plant_node_run.c - the plant node's runner at its edges, through its public API.
 *
 * Fault 1: a node made for direct calls (no LCM instance) is asked to publish or to run.
 * Expected: -1 / SBMS_PLANT_NODE_RUN_ERROR with the error "no LCM instance", and nothing
 * counted as sent or as a publish error (nothing was tried).
 * Fault 2: sbms_plant_node_run is called on a node already at its duration (its steps
 * taken by direct calls), in each mode.
 * Expected: DONE at once, no plant step: the states published on memq:// are one final
 * state (lockstep; realtime: the current state, then the final one), each heard with the
 * FINAL flag where it is the last.
 * Case 3: a channel prefix with regular-expression metacharacters: only the exact command
 * channel is heard (the subscription escapes them).
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <string.h>

#include <lcm/lcm.h>

#include "sbms/model.h"
#include "support/fixtures.h"

#include "plant.h"
#include "plant_node.h"
#include "sbms_command_t.h"
#include "sbms_state_t.h"

static sbms_plant_node_t g_node;
static sbms_model_t g_model;

static int setup(void **state)
{
    (void)state;
    fx_load_model("table1", &g_model);
    return 0;
}

/* Verifies: SBMS-PLT-012 */
static void test_plant_node_without_lcm_refuses_to_publish_or_run(void **state)
{
    (void)state;
    assert_int_equal(sbms_plant_node_init(&g_node, &g_model, NULL, NULL, NULL), 0);

    assert_int_equal(sbms_plant_node_publish_state(&g_node, 0), -1);
    assert_string_equal(g_node.error, "no LCM instance");
    g_node.error[0] = '\0';
    assert_int_equal(sbms_plant_node_publish_health(&g_node, 0), -1);
    assert_string_equal(g_node.error, "no LCM instance");
    g_node.error[0] = '\0';
    assert_int_equal(sbms_plant_node_run(&g_node), SBMS_PLANT_NODE_RUN_ERROR);
    assert_string_equal(g_node.error, "no LCM instance");

    assert_true(g_node.count.states_sent == 0 && g_node.count.health_sent == 0);
    assert_true(g_node.count.publish_errors == 0 && g_node.count.steps == 0);
}

typedef struct {
    int count;
    long long seq[8];
    int flags[8];
} heard_t;

static void on_state(const lcm_recv_buf_t *rbuf, const char *channel, const sbms_state_t *msg, void *user)
{
    heard_t *h = (heard_t *)user;
    (void)rbuf;
    (void)channel;
    if (h->count < 8) {
        h->seq[h->count] = msg->seq;
        h->flags[h->count] = msg->flags;
    }
    h->count++;
}

static void run_at_duration(sbms_plant_node_mode_t mode, heard_t *heard)
{
    sbms_plant_node_config_t cfg;
    lcm_t *lcm = lcm_create("memq://");
    sbms_state_t_subscription_t *sub;
    long long steps;
    assert_non_null(lcm);
    sub = sbms_state_t_subscribe(lcm, "SBMS_STATE", on_state, heard);
    assert_non_null(sub);

    sbms_plant_node_config_default(&cfg);
    cfg.mode = mode;
    cfg.duration_s = 0.005;   /* 5 exchanges of 1 ms */
    assert_int_equal(sbms_plant_node_init(&g_node, &g_model, &cfg, NULL, lcm), 0);
    while (!sbms_plant_node_done(&g_node)) {
        assert_int_equal(sbms_plant_node_advance(&g_node), 0);
    }
    steps = g_node.count.steps;
    assert_true(steps == 5);

    assert_int_equal(sbms_plant_node_run(&g_node), SBMS_PLANT_NODE_RUN_DONE);
    assert_true(g_node.count.steps == steps);   /* no step past the duration */
    while (lcm_handle_timeout(lcm, 0) > 0) {
    }
    sbms_plant_node_close(&g_node);
    sbms_state_t_unsubscribe(lcm, sub);
    lcm_destroy(lcm);
}

/* Verifies: SBMS-PLT-011 */
static void test_plant_node_run_on_a_node_at_its_duration_publishes_the_final_state_only(void **state)
{
    heard_t lock, rt;
    (void)state;

    memset(&lock, 0, sizeof lock);
    run_at_duration(SBMS_PLANT_NODE_LOCKSTEP, &lock);
    assert_int_equal(lock.count, 1);
    assert_true(lock.seq[0] == 0);
    assert_int_equal(lock.flags[0] & SBMS_PLANT_NODE_FLAG_FINAL, SBMS_PLANT_NODE_FLAG_FINAL);

    memset(&rt, 0, sizeof rt);
    run_at_duration(SBMS_PLANT_NODE_REALTIME, &rt);
    assert_int_equal(rt.count, 2);
    assert_true(rt.seq[0] == 0 && rt.seq[1] == 1);
    assert_int_equal(rt.flags[0] & SBMS_PLANT_NODE_FLAG_FINAL, 0);
    assert_int_equal(rt.flags[1] & SBMS_PLANT_NODE_FLAG_FINAL, SBMS_PLANT_NODE_FLAG_FINAL);
}

static void publish_command(lcm_t *lcm, const char *channel, long long state_seq)
{
    sbms_command_t c;
    uint8_t buf[512];
    int len;
    memset(&c, 0, sizeof c);
    c.seq = 1;
    c.state_seq = state_seq;
    c.n = g_model.n;
    len = sbms_command_t_encode(buf, 0, (int)sizeof buf, &c);
    assert_true(len > 0);
    assert_int_equal(lcm_publish(lcm, channel, buf, (unsigned)len), 0);
}

/* Verifies: SBMS-NODE-002 */
static void test_plant_node_prefix_with_regex_metacharacters_is_taken_literally(void **state)
{
    sbms_plant_node_config_t cfg;
    lcm_t *lcm = lcm_create("memq://");
    (void)state;
    assert_non_null(lcm);
    sbms_plant_node_config_default(&cfg);
    strcpy(cfg.prefix, "P.(1)+_");
    assert_int_equal(sbms_plant_node_init(&g_node, &g_model, &cfg, NULL, lcm), 0);
    assert_string_equal(g_node.channel_command, "P.(1)+_SBMS_COMMAND");

    /* the exact channel is heard; channels the unescaped pattern would match are not
       ('.' any character, "(1)" a group matching "1", "+" one or more) */
    publish_command(lcm, "PX(1)+_SBMS_COMMAND", 0);
    publish_command(lcm, "P.11_SBMS_COMMAND", 0);
    publish_command(lcm, "P.(1)+_SBMS_COMMAND", 0);
    while (lcm_handle_timeout(lcm, 0) > 0) {
    }
    assert_true(g_node.count.commands_received == 1);
    sbms_plant_node_close(&g_node);
    lcm_destroy(lcm);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_plant_node_without_lcm_refuses_to_publish_or_run),
        cmocka_unit_test(test_plant_node_run_on_a_node_at_its_duration_publishes_the_final_state_only),
        cmocka_unit_test(test_plant_node_prefix_with_regex_metacharacters_is_taken_literally),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
