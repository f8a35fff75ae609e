/*
 * test_plant_node_flood.c - the real-time plant's receive drain is bounded per step.
 *
 * Fault: another thread floods the command channel (over memq://, the node's own LCM
 * loop) with undecodable messages faster than they can be handled, for 0.3 s of a 0.5 s
 * realtime run at 1 kHz. Expected: the loop handles at most SBMS_PLANT_NODE_DRAIN_MAX (64)
 * messages, for at most a quarter of a step, before each step, so the steps keep their
 * deadlines (a few overruns at most: 2 CPUs shared with the flooder) and every one of the
 * 500 steps runs; the summary counts the capped drains.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include <cjson/cJSON.h>

#include "sbms/model.h"
#include "support/fixtures.h"

#include "plant.h"
#include "plant_node.h"

static lcm_t *g_lcm;
static volatile int g_flood_on;
static long long g_published;

static double summary_number(const sbms_plant_node_t *node, const char *key)
{
    static char buf[4096];
    (void)sbms_plant_node_summary_json(node, "test", buf, sizeof buf);
    return fx_json_number(buf, key);
}

/* publishes junk on the command channel until told to stop or 0.3 s have passed */
static void *flooder(void *arg)
{
    static uint8_t junk[64];
    const double t_end = sbms_plant_node_now_s() + 0.3;
    (void)arg;
    memset(junk, 0xA5, sizeof junk);
    while (g_flood_on && sbms_plant_node_now_s() < t_end) {
        if (lcm_publish(g_lcm, "F_SBMS_COMMAND", junk, (unsigned int)sizeof junk) == 0) {
            g_published++;
        }
    }
    return NULL;
}

/* Verifies: SBMS-PLT-008 */
static void test_plant_node_realtime_keeps_its_deadlines_under_a_command_flood(void **state)
{
    static sbms_plant_node_t node;
    sbms_plant_node_config_t cfg;
    sbms_model_t m;
    pthread_t th;
    double t0, wall_s;
    (void)state;

    /* arrange: 0.5 s realtime at 1 ms on memq://, a flooder thread on its command channel */
    fx_load_model("table1", &m);
    sbms_plant_node_config_default(&cfg);
    cfg.mode = SBMS_PLANT_NODE_REALTIME;
    cfg.duration_s = 0.5;
    strcpy(cfg.prefix, "F_");
    g_lcm = lcm_create("memq://");
    assert_non_null(g_lcm);
    assert_int_equal(sbms_plant_node_init(&node, &m, &cfg, NULL, g_lcm), 0);
    g_flood_on = 1;
    assert_int_equal(pthread_create(&th, NULL, flooder, NULL), 0);

    /* act */
    t0 = sbms_plant_node_now_s();
    const sbms_plant_node_run_t rr = sbms_plant_node_run(&node);
    wall_s = sbms_plant_node_now_s() - t0;
    g_flood_on = 0;
    assert_int_equal(pthread_join(th, NULL), 0);
    sbms_plant_node_close(&node);
    lcm_destroy(g_lcm);

    /* assert: the run ended in about its duration with its steps on time */
    print_message("published %lld, handled %lld, steps %lld, overruns %lld, wall %.3f s\n",
                  g_published, node.count.commands_undecodable, node.count.steps, node.count.overruns,
                  wall_s);
    assert_int_equal(rr, SBMS_PLANT_NODE_RUN_DONE);
    assert_int_equal(node.count.steps, 500);
    assert_true(node.count.commands_undecodable > 1000);   /* the flood did reach the node */
    assert_true(node.count.commands_undecodable <= 64LL * 501LL);
    /* the deterministic bound is the per-step cap above; the overruns depend on the host's
     * load as well (7..16 on an idle 2-core VM, 110 with other builds running; the old
     * unbounded drain overran 488..494 of 500), so the bound here is 40 % */
    assert_true(node.count.overruns <= 200);
    assert_true(summary_number(&node, "drain_capped") > 0.0);
    assert_true(wall_s < 0.5 * 1.1 + 0.25);   /* measured 0.51..0.54 s idle, 0.65 s loaded */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_plant_node_realtime_keeps_its_deadlines_under_a_command_flood),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
