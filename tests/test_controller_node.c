/*
 * test_controller_node.c - the controller's node layer (controller_io: the LCM handlers,
 * receive stamps, one cycle per state or per tick) driven over an in-process LCM
 * (memq://) with encoded messages, as the nodes run it. Built with the sanitizers, so any
 * signed overflow in seq or time arithmetic fails the test (UBSan aborts).
 *
 * Expected values are independent of the code under test: the hand-written quintic, the
 * watchdog limits of the configuration, the seq numbers the test itself sent.
 */
#define _GNU_SOURCE 1                   /* feenableexcept */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <fenv.h>
#include <math.h>
#include <string.h>
#include <time.h>

#include "controller.h"
#include "controller_io.h"
#include "support/fixtures.h"

#define PERIOD_US 1000
#define N 6
#define MAX_CMDS 4096

static const double paper_goal[N] = {0.3, 0.2, 0.1, 0.6, 0.5, 0.4};

typedef struct {
    sbms_model_t model;
    sbms_ctrl_gains_t gains;
    sbms_controller_config_t config;
    sbms_controller_t ctl;
    sbms_ctlio_t io;
    lcm_t *lcm;
    lcm_subscription_t *sub_cmd;
    sbms_command_t cmds[MAX_CMDS];
    int ncmd;
    int64_t goal_seq;
} world_t;

static void on_command(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    world_t *w = (world_t *)user;
    (void)channel;
    assert_true(w->ncmd < MAX_CMDS);
    assert_true(sbms_command_t_decode(rbuf->data, 0, (int)rbuf->data_size, &w->cmds[w->ncmd]) > 0);
    w->ncmd++;
}

/* a controller on memq://, lockstep (answers each state) or real time (stores them) */
static world_t *world_new(int lockstep)
{
    static world_t w;
    memset(&w, 0, sizeof w);
    fx_load_model("table1", &w.model);
    assert_int_equal(sbms_ctrl_gains_default(&w.gains, &w.model, 20.0, 50.0), SBMS_OK);
    assert_int_equal(sbms_controller_config_default(&w.config, PERIOD_US), SBMS_OK);
    w.config.plan_steps_per_cycle = 0;   /* these tests give the verdict in the cycle of the goal (test_controller_plan.c: over cycles) */
    w.config.lockstep = lockstep;
    assert_int_equal(sbms_controller_init(&w.ctl, &w.model, &w.gains, &w.config), SBMS_OK);
    w.lcm = lcm_create("memq://");
    assert_non_null(w.lcm);
    assert_int_equal(sbms_ctlio_init(&w.io, &w.ctl, w.lcm, "T_"), 0);
    assert_int_equal(sbms_ctlio_subscribe(&w.io, lockstep ? SBMS_CTLIO_ANSWER : SBMS_CTLIO_STORE), 0);
    w.sub_cmd = lcm_subscribe(w.lcm, "T_SBMS_COMMAND", on_command, &w);
    assert_non_null(w.sub_cmd);
    return &w;
}

static void world_free(world_t *w)
{
    sbms_ctlio_close(&w->io);
    lcm_unsubscribe(w->lcm, w->sub_cmd);
    lcm_destroy(w->lcm);
}

/* handles everything queued on the in-process LCM */
static void pump(world_t *w)
{
    int k;
    for (k = 0; k < 100000; ++k) {
        if (lcm_handle_timeout(w->lcm, 0) <= 0) {
            return;
        }
    }
    fail_msg("the queue never emptied");
}

static void publish_state_qd(world_t *w, int64_t seq, int64_t utime, const double *q, const double *qd)
{
    static sbms_state_t m;
    static uint8_t buf[1024];
    int len, j;
    memset(&m, 0, sizeof m);
    m.seq = seq;
    m.utime = utime;
    m.n = N;
    for (j = 0; j < N; ++j) {
        m.q[j] = q != NULL ? q[j] : 0.0;
        m.qd[j] = qd != NULL ? qd[j] : 0.0;
    }
    m.quat_I_b[0] = 1.0;
    len = sbms_state_t_encode(buf, 0, (int)sizeof buf, &m);
    assert_true(len > 0);
    assert_int_equal(lcm_publish(w->lcm, "T_SBMS_STATE", buf, (unsigned)len), 0);
    pump(w);
}

static void publish_state(world_t *w, int64_t seq, int64_t utime, const double *q)
{
    publish_state_qd(w, seq, utime, q, NULL);
}

static void publish_goal(world_t *w, int64_t seq, int64_t utime, double duration_s)
{
    sbms_goal_t m;
    uint8_t buf[512];
    int len, j;
    memset(&m, 0, sizeof m);
    m.seq = seq;
    m.utime = utime;
    m.n = N;
    for (j = 0; j < N; ++j) {
        m.q_goal[j] = paper_goal[j];
    }
    m.duration_s = duration_s;
    len = sbms_goal_t_encode(buf, 0, (int)sizeof buf, &m);
    assert_true(len > 0);
    assert_int_equal(lcm_publish(w->lcm, "T_SBMS_GOAL", buf, (unsigned)len), 0);
    pump(w);
}

static double max_abs_tau(const sbms_command_t *c)
{
    double m = 0.0;
    int j;
    for (j = 0; j < N; ++j) {
        m = fmax(m, fabs(c->tau[j]));
    }
    return m;
}

/* the quintic written out: q0 = 0, x = t/T */
static double quintic_q(double q1, double T, double t)
{
    const double x = t < 0.0 ? 0.0 : (t > T ? 1.0 : t / T);
    return q1 * x * x * x * (10.0 - 15.0 * x + 6.0 * x * x);
}

/* its rate: q1 30 x^2 (1 - x)^2 / T */
static double quintic_qd(double q1, double T, double t)
{
    const double x = t < 0.0 ? 0.0 : (t > T ? 1.0 : t / T);
    return q1 * 30.0 * x * x * (1.0 - x) * (1.0 - x) / T;
}

/* a state of an arm that follows the paper's motion exactly (planned at t0_s, T s long) */
static void publish_on_path(world_t *w, int64_t seq, int64_t utime, double t0_s, double T)
{
    double q[N], qd[N];
    int j;
    for (j = 0; j < N; ++j) {
        q[j] = quintic_q(paper_goal[j], T, (double)utime * 1e-6 - t0_s);
        qd[j] = quintic_qd(paper_goal[j], T, (double)utime * 1e-6 - t0_s);
    }
    publish_state_qd(w, seq, utime, q, qd);
}

static void sleep_us(long us)
{
    struct timespec ts;
    ts.tv_sec = us / 1000000;
    ts.tv_nsec = (us % 1000000) * 1000L;
    while (nanosleep(&ts, &ts) != 0) {
    }
}

/* ---- real time: a state that waited in LCM's queue is as old as its receive stamp -- */

/* Verifies: SBMS-WDG-003 */
static void test_node_state_waiting_in_the_queue_counts_from_its_receive_time(void **state)
{
    world_t *w = world_new(0);
    static sbms_state_t m;
    static uint8_t buf[1024];
    int len;
    (void)state;

    /* a state handled at once is fresh */
    publish_state(w, 0, 0, NULL);
    assert_int_equal(sbms_ctlio_cycle(&w->io, sbms_ctlio_mono_us(), 0u, 0.0), 0);
    assert_int_equal(w->io.out.mode, SBMS_CONTROLLER_IDLE);
    assert_true((w->io.out.faults & SBMS_FAULT_STALE_STATE) == 0u);

    /* the next one waits 10 ms in the queue (a starved receive path) before the handler
     * runs: its age is 10 ms > the 3 ms stale limit, so the cycle must fault */
    memset(&m, 0, sizeof m);
    m.seq = 1;
    m.utime = 10000;
    m.n = N;
    m.quat_I_b[0] = 1.0;
    len = sbms_state_t_encode(buf, 0, (int)sizeof buf, &m);
    assert_int_equal(lcm_publish(w->lcm, "T_SBMS_STATE", buf, (unsigned)len), 0);
    sleep_us(10000);
    pump(w);
    assert_int_equal(sbms_ctlio_cycle(&w->io, sbms_ctlio_mono_us(), 0u, 0.0), 0);
    assert_int_equal(w->io.out.mode, SBMS_CONTROLLER_FAULT);
    assert_true((w->io.out.faults & SBMS_FAULT_STALE_STATE) != 0u);
    assert_true(max_abs_tau(&w->cmds[w->ncmd - 1]) == 0.0);
    assert_true(sbms_stats_quantile(&w->io.rx_queue_stats, 1.0) >= 9000.0);
    world_free(w);
}

/* ---- seq arithmetic at the int64 extremes (UBSan) ----------------------------------- */

/* Verifies: SBMS-STR-003 */
static void test_node_seq_extremes_do_not_overflow(void **state)
{
    world_t *w = world_new(0);
    const int64_t now = sbms_ctlio_mono_us();
    static const int64_t seqs[] = {-2, INT64_MAX, INT64_MIN, INT64_MAX, 0, INT64_MIN + 1, -1};
    static sbms_state_t m;
    size_t k;
    (void)state;
    memset(&m, 0, sizeof m);
    m.n = N;
    m.quat_I_b[0] = 1.0;
    for (k = 0; k < sizeof seqs / sizeof seqs[0]; ++k) {
        m.seq = seqs[k];
        m.utime = (k % 2 == 0) ? INT64_MIN : INT64_MAX;
        sbms_ctlio_take_state(&w->io, &m, now);
        assert_int_equal(sbms_ctlio_cycle(&w->io, now, 0u, 0.0), 0);
    }
    /* the first is the stream; no jump of this size is transport loss */
    assert_int_equal(w->io.states_lost, 0);
    assert_true(w->ctl.counters.states_seq_jumps + w->ctl.counters.states_out_of_order
                + w->ctl.counters.states_time_warps >= 5);
    world_free(w);
}

/* ---- a rejected state moves its rejection counter only ---------------------------- */

/* Verifies: SBMS-STR-005, SBMS-STR-001 */
static void test_node_forged_state_moves_no_loss_or_supersede_counter(void **state)
{
    /* lockstep: states 0..9, then a forged one with seq 909 and the next period's utime
     * (a time warp: 900 periods of seq in one of time), then 10, 11, 13. Transport lost
     * exactly one state (12); the forged one is a time warp and nothing else: it did not
     * add 899 lost states, and the stream's own gap after it is still counted */
    world_t *w = world_new(1);
    int64_t k;
    (void)state;
    for (k = 0; k < 10; ++k) {
        publish_state(w, k, k * PERIOD_US, NULL);
    }
    publish_state(w, 909, 10 * PERIOD_US, NULL);
    assert_int_equal(w->ctl.counters.states_time_warps, 1);
    assert_int_equal(w->io.states_lost, 0);
    publish_state(w, 10, 10 * PERIOD_US, NULL);
    publish_state(w, 11, 11 * PERIOD_US, NULL);
    publish_state(w, 13, 13 * PERIOD_US, NULL);
    assert_int_equal(w->io.states_lost, 1);
    assert_int_equal(w->io.states_superseded, 0);
    assert_int_equal(w->io.states_received, 14);
    assert_int_equal(w->ctl.counters.states_fresh, 13);
    assert_int_equal(w->ctl.counters.states_time_warps, 1);
    assert_int_equal(w->ctl.counters.states_seq_jumps + w->ctl.counters.states_out_of_order, 0);
    world_free(w);
}

/* ---- lockstep: one stray state cannot disable the controller ----------------------- */

/* Verifies: SBMS-STR-001, SBMS-STR-003 */
static void test_node_stray_seq_int64_max_is_rejected_and_the_stream_goes_on(void **state)
{
    world_t *w = world_new(1);
    int64_t k;
    int stray_cmd;
    (void)state;
    for (k = 0; k < 100; ++k) {
        publish_state(w, k, k * PERIOD_US, NULL);
    }
    publish_state(w, INT64_MAX, 100 * PERIOD_US, NULL);   /* from a careless process */
    stray_cmd = w->ncmd - 1;
    for (k = 100; k < 300; ++k) {
        publish_state(w, k, k * PERIOD_US, NULL);
    }
    publish_goal(w, 1, sbms_ctlio_wall_us(), 10.0);
    for (k = 300; k < 320; ++k) {
        publish_state(w, k, k * PERIOD_US, NULL);
    }

    assert_int_equal(w->ncmd, 321);                        /* one answer per state */
    assert_true(w->cmds[stray_cmd].state_seq == INT64_MAX);
    assert_true((w->cmds[stray_cmd].faults & SBMS_FAULT_STREAM) != 0);
    assert_true(max_abs_tau(&w->cmds[stray_cmd]) == 0.0);
    assert_int_equal(w->ctl.counters.states_seq_jumps, 1);
    assert_int_equal(w->ctl.counters.fault_entries, 0);
    assert_int_equal(w->ctl.counters.goals_accepted, 1);
    assert_int_equal(w->cmds[w->ncmd - 1].mode, SBMS_CONTROLLER_TRACKING);
    assert_true(w->cmds[w->ncmd - 1].state_seq == 319);
    assert_true((w->cmds[w->ncmd - 1].faults & (SBMS_FAULT_STREAM | SBMS_FAULT_STALE_STATE)) == 0);
    world_free(w);
}

/* ---- lockstep: a time warp neither ends nor re-times the motion -------------------- */

static void check_time_warp(int64_t warp_utime)
{
    world_t *w = world_new(1);
    const double T = 10.0;
    int64_t k;
    int warp_cmd, j;
    publish_state(w, 0, 0, NULL);
    publish_goal(w, 1, sbms_ctlio_wall_us(), T);
    for (k = 1; k < 500; ++k) {                          /* accepted at k = 1: t0 = 1 ms */
        publish_on_path(w, k, k * PERIOD_US, 1e-3, T);
    }
    publish_state(w, 500, warp_utime, NULL);
    warp_cmd = w->ncmd - 1;
    for (k = 500; k < 1001; ++k) {
        publish_on_path(w, k, k * PERIOD_US, 1e-3, T);
    }
    assert_true((w->cmds[warp_cmd].faults & SBMS_FAULT_STREAM) != 0);
    assert_true(max_abs_tau(&w->cmds[warp_cmd]) == 0.0);
    assert_int_equal(w->ctl.counters.states_time_warps, 1);
    assert_int_equal(w->ctl.counters.fault_entries, 0);
    /* still tracking, on the trajectory's own time: t = 1.000 s - 1 ms at state 1000 */
    assert_int_equal(w->cmds[w->ncmd - 1].mode, SBMS_CONTROLLER_TRACKING);
    assert_int_equal(w->ctl.mode, SBMS_CONTROLLER_TRACKING);
    for (j = 0; j < N; ++j) {
        fx_assert_close(w->io.out.q_des_rad[j], quintic_q(paper_goal[j], T, 0.999), 1e-12, 1e-15, "q_des", j);
    }
    world_free(w);
}

/* Verifies: SBMS-STR-001 */
static void test_node_time_warp_ahead_is_rejected(void **state)
{
    (void)state;
    check_time_warp(1000000000000LL);                   /* 10^12 us ahead */
}

/* Verifies: SBMS-STR-001, SBMS-STR-003 */
static void test_node_time_warp_int64_min_is_rejected(void **state)
{
    (void)state;
    check_time_warp(INT64_MIN);
}

/* ---- lockstep: a restarted plant is adopted through FAULT, then HOLD at its q ------- */

/* Verifies: SBMS-STR-002, SBMS-WDG-004 */
static void test_node_restarted_plant_is_resynchronised_through_fault_to_hold(void **state)
{
    world_t *w = world_new(1);
    static const double q_new[N] = {0.1, -0.2, 0.05, 0.0, 0.3, -0.1};
    const int K = 10;                                    /* the default recover_count */
    int64_t k;
    int first_new, j;
    (void)state;
    publish_state(w, 0, 0, NULL);
    publish_goal(w, 1, sbms_ctlio_wall_us(), 10.0);
    for (k = 1; k < 500; ++k) {
        publish_state(w, k, k * PERIOD_US, NULL);
    }
    assert_int_equal(w->cmds[w->ncmd - 1].mode, SBMS_CONTROLLER_TRACKING);

    /* the plant is killed and started again: seq and time from 0, the arm elsewhere */
    first_new = w->ncmd;
    for (k = 0; k < 3 * K; ++k) {
        publish_state(w, k, k * PERIOD_US, q_new);
    }
    assert_int_equal(w->ncmd - first_new, 3 * K);       /* every new state answered */
    for (k = 0; k < 3 * K; ++k) {
        const sbms_command_t *c = &w->cmds[first_new + k];
        assert_true(c->state_seq == k);                 /* never an answer to the old run */
        if (k < K - 1) {                                 /* candidate: rejected, zero torque */
            assert_true((c->faults & SBMS_FAULT_STREAM) != 0);
            assert_true(max_abs_tau(c) == 0.0);
            assert_int_equal(c->mode, SBMS_CONTROLLER_TRACKING);
        } else if (k < 2 * K - 1) {                      /* adopted: FAULT, zero torque */
            assert_int_equal(c->mode, SBMS_CONTROLLER_FAULT);
            assert_true(max_abs_tau(c) == 0.0);
        } else {                                         /* recovered: HOLD at the new q */
            assert_int_equal(c->mode, SBMS_CONTROLLER_HOLD);
        }
    }
    assert_true((w->cmds[first_new + K - 1].faults & SBMS_FAULT_RESYNC) != 0);
    assert_int_equal(w->ctl.counters.resyncs, 1);
    assert_int_equal(w->ctl.counters.recoveries, 1);
    for (j = 0; j < N; ++j) {
        fx_assert_close(w->ctl.q_hold_rad[j], q_new[j], 0.0, 0.0, "hold at the new plant's q", j);
    }
    world_free(w);
}

/* a restarted plant among stray states (a flood of well-formed states that continue
 * nothing: seq 2^40 + k * 10^6, utime anywhere), three before each of its states: still
 * adopted after recover_count of its states and HOLD at its q. Before, every stray state
 * replaced the one candidate stream, so the restarted plant was never adopted while the
 * strays went on (found by the flood of tools/tests/test_flood.py). */
/* Verifies: SBMS-STR-002 */
static void test_node_restarted_plant_is_resynchronised_among_stray_states(void **state)
{
    world_t *w = world_new(1);
    static const double q_new[N] = {0.1, -0.2, 0.05, 0.0, 0.3, -0.1};
    const int K = 10;                                    /* the default recover_count */
    int64_t k, stray = 0;
    int i, j;
    (void)state;
    publish_state(w, 0, 0, NULL);
    for (k = 1; k < 100; ++k) {
        publish_state(w, k, k * PERIOD_US, NULL);
    }
    for (k = 0; k < 3 * K; ++k) {
        for (i = 0; i < 3; ++i, ++stray) {
            publish_state(w, (INT64_C(1) << 40) + stray * 1000000, (stray * 7919 % 1000003) * 1000, NULL);
        }
        publish_state(w, k, k * PERIOD_US, q_new);
        if (k == K - 2) {
            assert_int_equal(w->ctl.counters.resyncs, 0);   /* not yet: K - 1 of its states */
        }
    }
    assert_int_equal(w->ctl.counters.resyncs, 1);
    assert_int_equal(w->ctl.counters.recoveries, 1);
    assert_int_equal(w->ctl.counters.states_seq_jumps, 3 * 3 * K);
    assert_int_equal(w->ctl.mode, SBMS_CONTROLLER_HOLD);
    for (j = 0; j < N; ++j) {
        fx_assert_close(w->ctl.q_hold_rad[j], q_new[j], 0.0, 0.0, "hold at the new plant's q", j);
    }
    world_free(w);
}

/* ---- goals: idempotent per seq, stale ones rejected -------------------------------- */

/* Verifies: SBMS-GOAL-002 */
static void test_node_repeated_goal_is_acknowledged_not_replanned(void **state)
{
    world_t *w = world_new(1);
    int64_t k;
    int j;
    (void)state;
    publish_state(w, 0, 0, NULL);
    publish_goal(w, 5, sbms_ctlio_wall_us(), 10.0);
    for (k = 1; k < 2000; ++k) {
        if (k == 1500) {
            publish_goal(w, 5, sbms_ctlio_wall_us(), 10.0);   /* the same goal again */
            publish_goal(w, 3, sbms_ctlio_wall_us(), 10.0);   /* an older one */
            publish_goal(w, 6, sbms_ctlio_wall_us() - 3600000000LL, 10.0);   /* replayed: an hour old */
        }
        publish_on_path(w, k, k * PERIOD_US, 1e-3, 10.0);
    }
    assert_int_equal(w->ctl.counters.goals_accepted, 1);
    assert_int_equal(w->ctl.counters.goals_repeated, 1);
    assert_int_equal(w->ctl.counters.goals_stale, 2);
    /* the reference never restarted: at state 1999 it is the quintic at 1.998 s */
    for (j = 0; j < N; ++j) {
        fx_assert_close(w->io.out.q_des_rad[j], quintic_q(paper_goal[j], 10.0, 1.998), 1e-12, 1e-15, "q_des", j);
    }
    assert_int_equal(w->ctl.verdict.status, SBMS_CONTROLLER_GOAL_STALE);
    assert_int_equal(w->ctl.counters.saturated_cycles, 0);
    assert_int_equal(w->ctl.mode, SBMS_CONTROLLER_TRACKING);
    world_free(w);
}

/* ---- a finite but huge state is invalid before it reaches the dynamics ------------- */

/* Verifies: SBMS-SUP-005, SBMS-CORE-012 */
static void test_node_huge_finite_state_faults_without_overflow(void **state)
{
    world_t *w = world_new(1);
    static const double huge_qd[N] = {1e200, 0, 0, 0, 0, 0};
    int64_t k;
    (void)state;
    publish_state(w, 0, 0, NULL);
    publish_goal(w, 1, sbms_ctlio_wall_us(), 10.0);
    for (k = 1; k < 50; ++k) {
        publish_on_path(w, k, k * PERIOD_US, 1e-3, 10.0);
    }
    /* the first overflow anywhere traps (SIGFPE ends the test) */
    (void)feenableexcept(FE_OVERFLOW | FE_INVALID | FE_DIVBYZERO);
    publish_state_qd(w, 50, 50 * PERIOD_US, NULL, huge_qd);
    (void)fedisableexcept(FE_OVERFLOW | FE_INVALID | FE_DIVBYZERO);
    assert_int_equal(w->cmds[w->ncmd - 1].mode, SBMS_CONTROLLER_FAULT);
    assert_true((w->cmds[w->ncmd - 1].faults & SBMS_FAULT_NONFINITE_INPUT) != 0);
    assert_true(max_abs_tau(&w->cmds[w->ncmd - 1]) == 0.0);
    assert_int_equal(w->ctl.counters.states_invalid, 1);
    world_free(w);
}

/* the summary's lateness distribution: percentiles to 1 % and the histogram ranges, on a
 * hand-made sample whose order statistics and range counts are known */
/* the report line of the verdict v (sbms_ctlio_report of a fresh node into a temporary
 * file: one line, whatever the rate limit), into buf */
static void verdict_line(const sbms_controller_goal_verdict_t *v, char *buf, size_t len)
{
    world_t *w = world_new(1);
    FILE *f = tmpfile();
    size_t got;
    assert_non_null(f);
    w->ctl.verdict = *v;
    w->ctl.verdict.count = w->io.report_verdicts + 1;
    sbms_ctlio_report(&w->io, f, "ctl");
    rewind(f);
    got = fread(buf, 1, len - 1, f);
    buf[got] = '\0';
    fclose(f);
    world_free(w);
}

/* v with this seq and status: its verdict line has `expect` and names no joint */
static void expect_verdict_line_without_joint(sbms_controller_goal_verdict_t *v, int64_t seq,
                                              sbms_controller_goal_status_t status, const char *expect)
{
    char line[512];
    v->seq = seq;
    v->status = status;
    verdict_line(v, line, sizeof line);
    print_message("%s", line);
    assert_non_null(strstr(line, expect));
    assert_null(strstr(line, "joint"));
}

/* Verifies: SBMS-TSK-013 */
static void test_node_verdict_line_names_no_joint_for_none(void **state)
{
    /* an INFEASIBLE or LIMITS verdict with no joint (-1) names none (before: "joint 0",
     * the -1 printed 1-based); with joint 1 (0-based) it names joint 2, its torques and
     * the duration */
    sbms_controller_goal_verdict_t v;
    char line[512];
    (void)state;
    memset(&v, 0, sizeof v);
    v.joint = -1;
    expect_verdict_line_without_joint(&v, 7, SBMS_CONTROLLER_GOAL_INFEASIBLE, "goal seq 7 rejected: infeasible");
    expect_verdict_line_without_joint(&v, 8, SBMS_CONTROLLER_GOAL_LIMITS, "goal seq 8 rejected: limits");
    v.seq = 9;
    v.status = SBMS_CONTROLLER_GOAL_INFEASIBLE;
    v.joint = 1;
    v.tau_needed_Nm = 1288.0;
    v.tau_allowed_Nm = 16.0;
    v.min_duration_s = 1.816;
    verdict_line(&v, line, sizeof line);
    print_message("%s", line);
    assert_non_null(strstr(line, "goal seq 9 rejected: infeasible: joint 2 needs 1288 N m > 16 N m allowed; "
                                 "feasible in >= 1.82 s"));
}

/* Verifies: SBMS-RT-005 */
static void test_stats_lateness_percentiles_and_histogram(void **state)
{
    static sbms_stats_t s;
    static const double edges[] = SBMS_STATS_HIST_EDGES;
    char buf[512];
    int k;
    (void)state;
    /* arrange: 989 x 3 us, 1 x 0 us, 9 x 30 us, 1 x 700 us (1000 samples) */
    sbms_stats_reset(&s);
    for (k = 0; k < 989; ++k) {
        sbms_stats_add(&s, 3.0);
    }
    sbms_stats_add(&s, 0.0);
    for (k = 0; k < 9; ++k) {
        sbms_stats_add(&s, 30.0);
    }
    sbms_stats_add(&s, 700.0);

    /* act / assert: rank 500 and 990 are 3 us, rank 999 is 30 us, the max 700 us; the
     * quantile is the upper edge of a 1 % bin, so within [x, 1.01 x] */
    assert_true(sbms_stats_quantile(&s, 0.5) >= 3.0 && sbms_stats_quantile(&s, 0.5) <= 3.03);
    assert_true(sbms_stats_quantile(&s, 0.99) >= 3.0 && sbms_stats_quantile(&s, 0.99) <= 3.03);
    assert_true(sbms_stats_quantile(&s, 0.999) >= 30.0 && sbms_stats_quantile(&s, 0.999) <= 30.3);
    assert_true(s.max == 700.0);
    assert_true(sbms_stats_json(&s, buf, sizeof buf) > 0);
    assert_non_null(strstr(buf, "\"p999\":30."));
    assert_non_null(strstr(buf, "\"max\":700,"));

    /* the ranges [.., 1), [1, 2), [2, 5) ... [500, 1000), [1000, ..): 0 us in the first */
    assert_true(sbms_stats_hist_json(&s, edges, (int)(sizeof edges / sizeof edges[0]), buf, sizeof buf) > 0);
    assert_non_null(strstr(buf, "\"edges_us\":[1,2,5,10,20,50,100,200,500,1000]"));
    assert_non_null(strstr(buf, "\"counts\":[1,0,989,0,0,9,0,0,0,1,0]"));
    assert_int_equal(sbms_stats_hist_json(&s, edges, 0, buf, sizeof buf), -1);
}

/* ---- per-sender goal seq, messages that are more than one encoding --------------- */

/* an encoded joint goal from a sender (signed with key unless NULL) into buf; its length */
static int encode_goal_from(uint8_t *buf, int size, int64_t sender, int64_t seq, const uint8_t *key, int64_t counter)
{
    sbms_goal_t m;
    int len, j;
    memset(&m, 0, sizeof m);
    m.seq = seq;
    m.utime = sbms_ctlio_wall_us();
    m.n = N;
    for (j = 0; j < N; ++j) {
        m.q_goal[j] = paper_goal[j];
    }
    m.duration_s = 10.0;
    m.sender_id = sender;
    if (key != NULL) {
        assert_int_equal(sbms_goal_auth_sign(key, sender, counter, &m), 0);
    }
    len = sbms_goal_t_encode(buf, 0, size, &m);
    assert_true(len > 0);
    return len;
}

static void publish_raw(world_t *w, const char *channel, const uint8_t *buf, int len)
{
    assert_int_equal(lcm_publish(w->lcm, channel, buf, (unsigned)len), 0);
    pump(w);
}

/* an unsigned goal from a sender, then one state (lockstep: the cycle that plans it) */
static void goal_from(world_t *w, int64_t sender, int64_t seq, int64_t *state_seq)
{
    uint8_t buf[512];
    publish_raw(w, "T_SBMS_GOAL", buf, encode_goal_from(buf, (int)sizeof buf, sender, seq, NULL, 0));
    ++*state_seq;
    publish_state(w, *state_seq, *state_seq * PERIOD_US, NULL);
}

/* Verifies: SBMS-GOAL-010, SBMS-GOAL-002 */
static void test_node_goal_seq_is_per_sender(void **state)
{
    /* a goal with seq 9e15 from sender 1 blocks no other sender; each sender's repeat is
     * acknowledged and its older seq stale; a seq outside [0, 9e15] is malformed. Expected
     * counts: the goals the test sent. Before (one seq for all senders): sender 2's goal
     * was stale. */
    world_t *w = world_new(1);
    sbms_controller_goal_t g;
    int64_t k = 0, s;
    (void)state;
    publish_state(w, 0, 0, NULL);
    goal_from(w, 1, SBMS_CONTROLLER_GOAL_SEQ_MAX, &k);
    assert_int_equal(w->ctl.counters.goals_accepted, 1);
    goal_from(w, 2, 10, &k);                                  /* another sender, a small seq */
    assert_int_equal(w->ctl.counters.goals_accepted, 2);
    assert_int_equal(w->ctl.verdict.status, SBMS_CONTROLLER_GOAL_ACCEPTED);
    assert_true(w->ctl.verdict.seq == 10);
    goal_from(w, 1, SBMS_CONTROLLER_GOAL_SEQ_MAX, &k);        /* sender 1 resends: a repeat */
    assert_int_equal(w->ctl.counters.goals_repeated, 1);
    goal_from(w, 1, 5, &k);                                   /* sender 1, older: stale */
    assert_int_equal(w->ctl.counters.goals_stale, 1);
    goal_from(w, 2, 10, &k);                                  /* sender 2 resends */
    assert_int_equal(w->ctl.counters.goals_repeated, 2);
    goal_from(w, 2, 11, &k);
    assert_int_equal(w->ctl.counters.goals_accepted, 3);
    /* out of range: malformed, and no slot taken (seq 0 of that sender is then new) */
    goal_from(w, 3, SBMS_CONTROLLER_GOAL_SEQ_MAX + 1, &k);
    assert_int_equal(w->ctl.verdict.status, SBMS_CONTROLLER_GOAL_MALFORMED);
    goal_from(w, 3, -1, &k);
    assert_int_equal(w->ctl.verdict.status, SBMS_CONTROLLER_GOAL_MALFORMED);
    goal_from(w, 3, INT64_MAX, &k);
    assert_int_equal(w->ctl.verdict.status, SBMS_CONTROLLER_GOAL_MALFORMED);
    goal_from(w, 3, 0, &k);
    assert_int_equal(w->ctl.counters.goals_accepted, 4);
    assert_int_equal(w->ctl.counters.goals_rejected, 4);      /* 1 stale + 3 malformed */
    assert_int_equal(w->ctl.counters.goals_stale, 1);
    assert_int_equal(w->ctl.counters.goals_received, 10);
    world_free(w);

    /* the table is bounded: the 18th sender takes the slot of the one heard from least
     * recently (sender 0, whose repeat is then new); the others are still remembered */
    w = world_new(1);
    memset(&g, 0, sizeof g);
    g.n = N;
    g.duration_s = 10.0;
    g.seq = 100;
    for (s = 0; s < SBMS_CONTROLLER_GOAL_SENDERS + 1; ++s) {
        g.sender = s;
        assert_int_equal(sbms_controller_set_goal(&w->ctl, &g), SBMS_OK);
    }
    assert_int_equal(w->ctl.ngoal_senders, SBMS_CONTROLLER_GOAL_SENDERS);
    assert_int_equal(w->ctl.counters.goals_repeated, 0);
    g.sender = 2;
    assert_int_equal(sbms_controller_set_goal(&w->ctl, &g), SBMS_OK);
    assert_int_equal(w->ctl.counters.goals_repeated, 1);          /* remembered */
    g.sender = 0;
    assert_int_equal(sbms_controller_set_goal(&w->ctl, &g), SBMS_OK);
    assert_int_equal(w->ctl.counters.goals_repeated, 1);          /* evicted: new again */
    g.sender = 1;                                                 /* evicted by sender 0 */
    assert_int_equal(sbms_controller_set_goal(&w->ctl, &g), SBMS_OK);
    assert_int_equal(w->ctl.counters.goals_repeated, 1);
    g.sender = SBMS_CONTROLLER_GOAL_SENDERS;                       /* the 18th: still there */
    assert_int_equal(sbms_controller_set_goal(&w->ctl, &g), SBMS_OK);
    assert_int_equal(w->ctl.counters.goals_repeated, 2);
    world_free(w);
}

/* Verifies: SBMS-GOAL-011 */
static void test_node_message_with_bytes_after_it_is_rejected_and_counted(void **state)
{
    /* a signed goal with one zero byte (or 16 bytes) appended is not the goal signed: it
     * does not decode, counted (goals_undecodable, messages_wrong_length), and never
     * reaches authentication or the controller; the same bytes without the tail are
     * accepted. Unsigned goals, end-effector goals and states the same way; a message one
     * byte short does not decode either (and is no wrong length). Before: the decoder
     * ignored the tail and the goal with junk was accepted. */
    static sbms_goal_auth_t auth;
    static const uint8_t key[SBMS_GOAL_AUTH_KEY_BYTES] = {7, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15,
                                                         16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31};
    static uint8_t buf[1024];
    static sbms_state_t st;
    static sbms_ee_goal_t ee;
    world_t *w = world_new(1);
    const int64_t t0 = sbms_ctlio_wall_us();
    int len, ncmd;
    (void)state;
    assert_int_equal(sbms_goal_auth_init(&auth, key), 0);
    assert_int_equal(sbms_goal_auth_set_floor(&auth, t0), 0);
    w->io.auth = &auth;
    publish_state(w, 0, 0, NULL);
    memset(buf, 0, sizeof buf);
    len = encode_goal_from(buf, (int)sizeof buf - 16, 4, 7, key, t0 + 1);
    publish_raw(w, "T_SBMS_GOAL", buf, len + 1);
    publish_raw(w, "T_SBMS_GOAL", buf, len + 16);
    publish_raw(w, "T_SBMS_GOAL", buf, len - 1);
    assert_int_equal(w->io.goals_undecodable, 3);
    assert_int_equal(w->io.messages_wrong_length, 2);
    assert_int_equal(w->io.goals_received, 0);
    assert_true(auth.accepted == 0 && auth.bad_tag == 0 && auth.replayed == 0);
    assert_int_equal(w->ctl.counters.goals_received, 0);
    publish_raw(w, "T_SBMS_GOAL", buf, len);                  /* exactly the goal signed */
    publish_state(w, 1, PERIOD_US, NULL);
    assert_int_equal(w->io.goals_received, 1);
    assert_true(auth.accepted == 1);
    assert_int_equal(w->ctl.counters.goals_accepted, 1);
    /* unsigned goals (no key) and end-effector goals */
    w->io.auth = NULL;
    len = encode_goal_from(buf, (int)sizeof buf - 16, 0, 8, NULL, 0);
    buf[len] = 0xA5;
    publish_raw(w, "T_SBMS_GOAL", buf, len + 1);
    memset(&ee, 0, sizeof ee);
    ee.seq = 9;
    ee.utime = sbms_ctlio_wall_us();
    ee.quat_I[0] = 1.0;
    ee.duration_s = 5.0;
    len = sbms_ee_goal_t_encode(buf, 0, (int)sizeof buf - 16, &ee);
    assert_true(len > 0);
    publish_raw(w, "T_SBMS_EE_GOAL", buf, len + 1);
    assert_int_equal(w->io.goals_undecodable, 5);
    assert_int_equal(w->io.messages_wrong_length, 4);
    assert_int_equal(w->ctl.counters.goals_received, 1);
    assert_int_equal(w->ctl.counters.ee_goals_received, 0);
    /* a state with a byte after it: not taken, not answered */
    memset(&st, 0, sizeof st);
    st.seq = 2;
    st.utime = 2 * PERIOD_US;
    st.n = N;
    st.quat_I_b[0] = 1.0;
    len = sbms_state_t_encode(buf, 0, (int)sizeof buf - 16, &st);
    assert_true(len > 0);
    ncmd = w->ncmd;
    publish_raw(w, "T_SBMS_STATE", buf, len + 1);
    assert_int_equal(w->io.states_undecodable, 1);
    assert_int_equal(w->io.messages_wrong_length, 5);
    assert_int_equal(w->ncmd, ncmd);
    publish_raw(w, "T_SBMS_STATE", buf, len);                 /* the same state, exact: answered */
    assert_int_equal(w->ncmd, ncmd + 1);
    assert_true(w->cmds[w->ncmd - 1].state_seq == 2);
    world_free(w);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_node_state_waiting_in_the_queue_counts_from_its_receive_time),
        cmocka_unit_test(test_node_seq_extremes_do_not_overflow),
        cmocka_unit_test(test_node_forged_state_moves_no_loss_or_supersede_counter),
        cmocka_unit_test(test_node_stray_seq_int64_max_is_rejected_and_the_stream_goes_on),
        cmocka_unit_test(test_node_time_warp_ahead_is_rejected),
        cmocka_unit_test(test_node_time_warp_int64_min_is_rejected),
        cmocka_unit_test(test_node_restarted_plant_is_resynchronised_through_fault_to_hold),
        cmocka_unit_test(test_node_restarted_plant_is_resynchronised_among_stray_states),
        cmocka_unit_test(test_node_repeated_goal_is_acknowledged_not_replanned),
        cmocka_unit_test(test_node_huge_finite_state_faults_without_overflow),
        cmocka_unit_test(test_node_verdict_line_names_no_joint_for_none),
        cmocka_unit_test(test_stats_lateness_percentiles_and_histogram),
        cmocka_unit_test(test_node_goal_seq_is_per_sender),
        cmocka_unit_test(test_node_message_with_bytes_after_it_is_rejected_and_counted),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
