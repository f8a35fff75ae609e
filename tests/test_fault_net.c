/*
 * test_fault_net.c - the simulated lossy channel (sim/fault_net.h) against its configured
 * parameters.
 *
 * Every statistical check runs N = 10^5 messages, one per millisecond of channel time, and
 * compares the measured rate or mean with the value the model's definition gives, within a
 * tolerance of about 4 to 5 standard deviations of the estimate (stated at each check), so
 * a fixed seed passes by a wide margin while a wrong model (a rate off by 20 %, a swapped
 * GE transition, a delay off by a few percent) fails.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fault_net.h"

#define N_MSG 100000
#define PERIOD_US 1000
#define MSG_LEN 64

/* one channel, static: the struct holds the whole queue (4 MiB) */
static sbms_fault_net_t g_ch;
static sbms_fault_net_t g_ch2;

/* what a run measured */
typedef struct {
    long delivered;
    long out_of_order;        /* deliveries of an index lower than one delivered before */
    long lost;                /* indices never delivered */
    long loss_runs;           /* maximal runs of consecutive lost indices */
    long corrupted_seen;      /* deliveries whose payload (bytes 8..) is not all zero */
    int max_flipped_bits;     /* most bits set in one payload */
    double delay_sum_us, delay_sq_us2;
    int64_t delay_min_us, delay_max_us;
    uint64_t hash;            /* FNV-1a over (time, bytes) of every delivery */
    unsigned char got[N_MSG]; /* times delivered, per index */
} run_t;

static run_t g_run;

static uint64_t fnv(uint64_t h, const void *p, size_t n)
{
    const unsigned char *b = p;
    size_t i;
    for (i = 0; i < n; ++i) {
        h ^= b[i];
        h *= UINT64_C(1099511628211);
    }
    return h;
}

static void drain(sbms_fault_net_t *ch, int64_t now_us, run_t *r, long *last_index)
{
    unsigned char buf[SBMS_FAULT_NET_MSG_MAX];
    size_t len = 0;
    int rc;
    while ((rc = sbms_fault_net_poll(ch, now_us, buf, sizeof buf, &len)) == 1) {
        uint64_t index = 0;
        int bits = 0;
        size_t i;
        assert_int_equal((int)len, MSG_LEN);
        memcpy(&index, buf, sizeof index);
        for (i = 8; i < len; ++i) {
            bits += __builtin_popcount(buf[i]);
        }
        r->hash = fnv(r->hash, &now_us, sizeof now_us);
        r->hash = fnv(r->hash, buf, len);
        if (bits > 0) {
            r->corrupted_seen++;
            if (bits > r->max_flipped_bits) {
                r->max_flipped_bits = bits;
            }
            continue; /* the index bytes may be hit too: not used for timing */
        }
        if (index < N_MSG) {
            const double d = (double)(now_us - (int64_t)index * PERIOD_US);
            r->got[index]++;
            r->delivered++;
            if ((long)index < *last_index) {
                r->out_of_order++;
            } else {
                *last_index = (long)index;
            }
            r->delay_sum_us += d;
            r->delay_sq_us2 += d * d;
            if ((int64_t)d < r->delay_min_us) {
                r->delay_min_us = (int64_t)d;
            }
            if ((int64_t)d > r->delay_max_us) {
                r->delay_max_us = (int64_t)d;
            }
        }
    }
    assert_int_equal(rc, 0);
}

/*
 * Sends N_MSG messages of MSG_LEN bytes (index in the first 8, zeros after) one per
 * PERIOD_US and polls at each copy's due time (sbms_fault_net_next_due), so the measured
 * delays are exact; then drains everything at the end.
 */
static void run_channel(sbms_fault_net_t *ch, const sbms_fault_net_config_t *cfg, uint64_t seed,
                        run_t *r)
{
    unsigned char msg[MSG_LEN];
    long last_index = -1;
    long i;
    int64_t due;
    memset(r, 0, sizeof *r);
    r->hash = UINT64_C(1469598103934665603);
    r->delay_min_us = INT64_MAX;
    r->delay_max_us = INT64_MIN;
    assert_int_equal(sbms_fault_net_init(ch, cfg, seed), SBMS_FAULT_NET_OK);
    memset(msg, 0, sizeof msg);
    for (i = 0; i < N_MSG; ++i) {
        const uint64_t index = (uint64_t)i;
        const int64_t t_send = (int64_t)i * PERIOD_US;
        while (sbms_fault_net_next_due(ch, &due) == 1 && due < t_send) {
            drain(ch, due, r, &last_index);
        }
        memcpy(msg, &index, sizeof index);
        assert_true(sbms_fault_net_send(ch, t_send, msg, sizeof msg) >= 0);
        drain(ch, t_send, r, &last_index);
    }
    while (sbms_fault_net_next_due(ch, &due) == 1) {
        drain(ch, due, r, &last_index);
    }
    {
        int in_run = 0;
        for (i = 0; i < N_MSG; ++i) {
            if (r->got[i] == 0) {
                r->lost++;
                if (!in_run) {
                    r->loss_runs++;
                }
                in_run = 1;
            } else {
                in_run = 0;
            }
        }
    }
    assert_int_equal((int)sbms_fault_net_counters(ch)->in_flight, 0);
}

/* Verifies: SBMS-FLT-001 */
static void test_fault_net_perfect_channel_delivers_everything_at_once_in_order(void **state)
{
    sbms_fault_net_config_t cfg;
    const sbms_fault_net_counters_t *c;
    (void)state;
    memset(&cfg, 0, sizeof cfg);
    assert_int_equal(sbms_fault_net_config_is_perfect(&cfg), 1);

    run_channel(&g_ch, &cfg, 1, &g_run);

    c = sbms_fault_net_counters(&g_ch);
    assert_int_equal(g_run.delivered, N_MSG);
    assert_int_equal(g_run.out_of_order, 0);
    assert_int_equal(g_run.corrupted_seen, 0);
    assert_int_equal(g_run.delay_max_us, 0);
    assert_int_equal((long)c->sent, N_MSG);
    assert_int_equal((long)c->delivered, N_MSG);
    assert_int_equal((long)c->dropped_total, 0);
    assert_int_equal((long)c->delayed, 0);
}

/* Verifies: SBMS-FLT-001 */
static void test_fault_net_independent_drop_rate_matches_p_drop(void **state)
{
    sbms_fault_net_config_t cfg;
    double rate;
    (void)state;
    memset(&cfg, 0, sizeof cfg);
    cfg.p_drop = 0.1;

    run_channel(&g_ch, &cfg, 2, &g_run);

    /* binomial: sd = sqrt(0.1 * 0.9 / 1e5) = 9.5e-4; tolerance 4e-3 (4.2 sd) */
    rate = (double)g_run.lost / N_MSG;
    assert_true(fabs(rate - 0.1) < 4e-3);
    assert_int_equal((long)sbms_fault_net_counters(&g_ch)->dropped[SBMS_FAULT_NET_DROP_RANDOM], g_run.lost);
    /* independent losses: runs of losses have mean length 1 / (1 - p) = 1.11 */
    assert_true(fabs((double)g_run.lost / (double)g_run.loss_runs - 1.0 / 0.9) < 0.03);
}

/* Verifies: SBMS-FLT-001 */
static void test_fault_net_gilbert_elliott_stationary_loss_and_burst_length(void **state)
{
    sbms_fault_net_config_t cfg;
    const double p_gb = 0.01, p_bg = 0.1;
    const double pi_bad = p_gb / (p_gb + p_bg); /* 0.0909 */
    double rate, expected, burst;
    (void)state;

    /* loss 0 in GOOD, 1 in BAD: the loss rate is the stationary P(BAD), runs are BAD sojourns */
    memset(&cfg, 0, sizeof cfg);
    cfg.ge_p_good_to_bad = p_gb;
    cfg.ge_p_bad_to_good = p_bg;
    cfg.ge_loss_bad = 1.0;
    run_channel(&g_ch, &cfg, 3, &g_run);
    rate = (double)g_run.lost / N_MSG;
    burst = (double)g_run.lost / (double)g_run.loss_runs;
    /* the BAD indicator is a Markov chain with lambda = 1 - p_gb - p_bg = 0.89: sd of the
       mean = sqrt(pi (1 - pi) (1 + lambda) / (1 - lambda) / N) = 3.8e-3; tolerance 0.016 (4.2 sd) */
    assert_true(fabs(rate - pi_bad) < 0.016);
    /* sojourn in BAD: geometric, mean 1 / p_bg = 10, sd 9.5; ~900 runs: sd of the mean 0.32; tol 1.5 */
    assert_true(fabs(burst - 1.0 / p_bg) < 1.5);
    assert_int_equal((long)sbms_fault_net_counters(&g_ch)->dropped[SBMS_FAULT_NET_DROP_BURST], g_run.lost);

    /* partial losses in each state: (p_bg loss_good + p_gb loss_bad) / (p_gb + p_bg) */
    cfg.ge_loss_good = 0.01;
    cfg.ge_loss_bad = 0.5;
    run_channel(&g_ch, &cfg, 4, &g_run);
    rate = (double)g_run.lost / N_MSG;
    expected = (1.0 - pi_bad) * 0.01 + pi_bad * 0.5; /* 0.0545 */
    /* sd: 0.5 * 3.8e-3 (the state) plus binomial 7e-4: about 2e-3; tolerance 8e-3 */
    assert_true(fabs(rate - expected) < 8e-3);
}

/* Verifies: SBMS-FLT-001 */
static void test_fault_net_uniform_delay_mean_and_bounds(void **state)
{
    sbms_fault_net_config_t cfg;
    double mean;
    (void)state;
    memset(&cfg, 0, sizeof cfg);
    cfg.delay_us = 3000;
    cfg.jitter_us = 2000;
    cfg.jitter = SBMS_FAULT_NET_JITTER_UNIFORM;

    run_channel(&g_ch, &cfg, 5, &g_run);

    mean = g_run.delay_sum_us / (double)g_run.delivered;
    assert_int_equal(g_run.delivered, N_MSG);
    /* uniform [3000, 5000]: mean 4000, sd 577, sd of the mean 1.8 us; tolerance 8 us */
    assert_true(fabs(mean - 4000.0) < 8.0);
    assert_true(g_run.delay_min_us >= 3000 && g_run.delay_min_us < 3010);
    assert_true(g_run.delay_max_us <= 5000 && g_run.delay_max_us > 4990);
    /* jitter wider than the send period reorders: P(next overtakes) = P(U2 + 1000 < U1) = 0.125 */
    assert_true(g_run.out_of_order > 5000);
    /* the channel's own delay sum agrees with the measured one */
    assert_true(fabs((double)sbms_fault_net_counters(&g_ch)->delay_sum_us - g_run.delay_sum_us) < 0.5);
}

/* Verifies: SBMS-FLT-001 */
static void test_fault_net_gaussian_delay_mean_and_sd(void **state)
{
    sbms_fault_net_config_t cfg;
    double mean, sd;
    (void)state;
    memset(&cfg, 0, sizeof cfg);
    cfg.delay_us = 5000;
    cfg.jitter_us = 400;
    cfg.jitter = SBMS_FAULT_NET_JITTER_GAUSSIAN;

    run_channel(&g_ch, &cfg, 6, &g_run);

    mean = g_run.delay_sum_us / (double)g_run.delivered;
    sd = sqrt(g_run.delay_sq_us2 / (double)g_run.delivered - mean * mean);
    /* normal(5000, 400): sd of the mean 1.3 us (tolerance 6); sd of the sd 0.9 us (tolerance 6) */
    assert_true(fabs(mean - 5000.0) < 6.0);
    assert_true(fabs(sd - 400.0) < 6.0);
}

/* Verifies: SBMS-FLT-001 */
static void test_fault_net_duplicate_rate_and_copies(void **state)
{
    sbms_fault_net_config_t cfg;
    const sbms_fault_net_counters_t *c;
    long twice = 0, i;
    (void)state;
    memset(&cfg, 0, sizeof cfg);
    cfg.p_duplicate = 0.05;

    run_channel(&g_ch, &cfg, 7, &g_run);

    c = sbms_fault_net_counters(&g_ch);
    for (i = 0; i < N_MSG; ++i) {
        assert_true(g_run.got[i] == 1 || g_run.got[i] == 2);
        twice += g_run.got[i] == 2;
    }
    /* binomial: sd 6.9e-4; tolerance 3e-3 */
    assert_true(fabs((double)twice / N_MSG - 0.05) < 3e-3);
    assert_int_equal((long)c->duplicated, twice);
    assert_int_equal((long)c->delivered, N_MSG + twice);
}

/* Verifies: SBMS-FLT-001 */
static void test_fault_net_corruption_flips_one_to_k_bits(void **state)
{
    sbms_fault_net_config_t cfg;
    double rate;
    (void)state;
    memset(&cfg, 0, sizeof cfg);
    cfg.p_corrupt = 0.2;
    cfg.corrupt_bits_max = 3;

    run_channel(&g_ch, &cfg, 8, &g_run);

    /* flips in bytes 8..63 (7/8 of the bits) are seen in the zero payload: expected rate
       0.2 * P(at least one of k flips in the payload) ~= 0.2 * (1/3)(7/8 + 1 - 1/64 + 1 - 1/512)
       = 0.1909; sd 1.2e-3; tolerance 6e-3 */
    rate = (double)g_run.corrupted_seen / N_MSG;
    assert_true(fabs(rate - 0.1909) < 6e-3);
    assert_true(g_run.max_flipped_bits >= 1 && g_run.max_flipped_bits <= 3);
    assert_true(fabs((double)sbms_fault_net_counters(&g_ch)->corrupted / N_MSG - 0.2) < 6e-3);
}

/* Verifies: SBMS-FLT-001 */
static void test_fault_net_reorder_probability_lets_later_messages_overtake(void **state)
{
    sbms_fault_net_config_t cfg;
    (void)state;
    memset(&cfg, 0, sizeof cfg);
    cfg.p_reorder = 0.1;
    cfg.reorder_us = 2500; /* 2.5 send periods: the next 2 messages overtake */

    run_channel(&g_ch, &cfg, 9, &g_run);

    /* a held message is delivered after 2 later ones: one out-of-order delivery per hold
       (unless the next is held too: then fewer); expected ~0.1 * N minus overlaps; sd ~95 */
    assert_int_equal(g_run.delivered, N_MSG);
    assert_true(fabs((double)sbms_fault_net_counters(&g_ch)->reordered / N_MSG - 0.1) < 4e-3);
    assert_true(g_run.out_of_order > 8000 && g_run.out_of_order <= 10400);
}

/* Verifies: SBMS-FLT-001 */
static void test_fault_net_stall_hold_delivers_nothing_inside_then_everything(void **state)
{
    sbms_fault_net_config_t cfg;
    unsigned char buf[64];
    size_t len;
    int64_t t;
    int delivered_inside = 0, delivered_at_end = 0, rc;
    (void)state;
    memset(&cfg, 0, sizeof cfg);
    cfg.n_stalls = 1;
    cfg.stalls[0].t0_us = 10000;
    cfg.stalls[0].t1_us = 50000;
    cfg.stall_mode = SBMS_FAULT_NET_STALL_HOLD;
    assert_int_equal(sbms_fault_net_init(&g_ch, &cfg, 10), 0);
    memset(buf, 0, sizeof buf);

    for (t = 0; t < 100000; t += 1000) {
        assert_int_equal(sbms_fault_net_send(&g_ch, t, buf, 8), 1);
        while ((rc = sbms_fault_net_poll(&g_ch, t, buf, sizeof buf, &len)) == 1) {
            delivered_inside += (t >= 10000 && t < 50000);
            delivered_at_end += (t == 50000);
        }
        assert_int_equal(rc, 0);
    }

    /* 40 messages held, plus the one sent at 50000 */
    assert_int_equal(delivered_inside, 0);
    assert_int_equal(delivered_at_end, 41);
    assert_int_equal((int)sbms_fault_net_counters(&g_ch)->stall_held, 40);
    assert_int_equal((int)sbms_fault_net_counters(&g_ch)->delivered, 100);
}

/* Verifies: SBMS-FLT-001 */
static void test_fault_net_stall_drop_loses_what_is_due_or_sent_inside(void **state)
{
    sbms_fault_net_config_t cfg;
    unsigned char buf[64];
    size_t len;
    int64_t t;
    int delivered_inside = 0;
    (void)state;
    memset(&cfg, 0, sizeof cfg);
    cfg.delay_us = 3000;
    cfg.n_stalls = 1;
    cfg.stalls[0].t0_us = 10000;
    cfg.stalls[0].t1_us = 50000;
    cfg.stall_mode = SBMS_FAULT_NET_STALL_DROP;
    assert_int_equal(sbms_fault_net_init(&g_ch, &cfg, 11), 0);
    memset(buf, 0, sizeof buf);

    for (t = 0; t < 100000; t += 1000) {
        (void)sbms_fault_net_send(&g_ch, t, buf, 8);
        while (sbms_fault_net_poll(&g_ch, t, buf, sizeof buf, &len) == 1) {
            delivered_inside += (t >= 10000 && t < 50000);
        }
    }

    /* due in [10000, 50000): sent 7000..46000 (40); sent inside with due >= 50000: 47000..49000 (3) */
    assert_int_equal(delivered_inside, 0);
    assert_int_equal((int)sbms_fault_net_counters(&g_ch)->dropped[SBMS_FAULT_NET_DROP_STALL], 43);
}

/* Verifies: SBMS-FLT-001 */
static void test_fault_net_full_queue_drops_with_overflow_reason(void **state)
{
    sbms_fault_net_config_t cfg;
    unsigned char buf[8] = { 0 };
    int i;
    (void)state;
    memset(&cfg, 0, sizeof cfg);
    cfg.delay_us = 1000000;
    assert_int_equal(sbms_fault_net_init(&g_ch, &cfg, 12), 0);

    for (i = 0; i < SBMS_FAULT_NET_CAPACITY; ++i) {
        assert_int_equal(sbms_fault_net_send(&g_ch, i, buf, sizeof buf), 1);
    }
    assert_int_equal(sbms_fault_net_send(&g_ch, i, buf, sizeof buf), 0);

    assert_int_equal((int)sbms_fault_net_counters(&g_ch)->dropped[SBMS_FAULT_NET_DROP_OVERFLOW], 1);
    assert_int_equal((int)sbms_fault_net_counters(&g_ch)->in_flight, SBMS_FAULT_NET_CAPACITY);
    assert_int_equal(sbms_fault_net_send(&g_ch, i, buf, SBMS_FAULT_NET_MSG_MAX + 1), 0);
    assert_int_equal((int)sbms_fault_net_counters(&g_ch)->dropped[SBMS_FAULT_NET_DROP_TOO_BIG], 1);
}

/* Verifies: SBMS-FLT-001 */
static void test_fault_net_same_seed_same_outputs_other_seed_differs(void **state)
{
    sbms_fault_net_config_t cfg;
    uint64_t h1, h2, h3;
    (void)state;
    memset(&cfg, 0, sizeof cfg);
    cfg.p_drop = 0.02;
    cfg.ge_p_good_to_bad = 0.01;
    cfg.ge_p_bad_to_good = 0.2;
    cfg.ge_loss_bad = 0.7;
    cfg.delay_us = 2000;
    cfg.jitter_us = 1500;
    cfg.jitter = SBMS_FAULT_NET_JITTER_GAUSSIAN;
    cfg.p_reorder = 0.01;
    cfg.reorder_us = 4000;
    cfg.p_duplicate = 0.02;
    cfg.p_corrupt = 0.01;
    cfg.corrupt_bits_max = 4;

    run_channel(&g_ch, &cfg, 42, &g_run);
    h1 = g_run.hash;
    run_channel(&g_ch2, &cfg, 42, &g_run);
    h2 = g_run.hash;
    assert_memory_equal(&g_ch.counters, &g_ch2.counters, sizeof g_ch.counters);
    run_channel(&g_ch2, &cfg, 43, &g_run);
    h3 = g_run.hash;

    assert_true(h1 == h2);
    assert_true(h1 != h3);
}

/* Verifies: SBMS-FLT-001 */
static void test_fault_net_enabling_one_fault_leaves_the_others_draws_alone(void **state)
{
    sbms_fault_net_config_t cfg;
    static unsigned char lost_a[N_MSG];
    long i, differ = 0;
    (void)state;
    memset(&cfg, 0, sizeof cfg);
    cfg.p_drop = 0.1;
    run_channel(&g_ch, &cfg, 13, &g_run);
    for (i = 0; i < N_MSG; ++i) {
        lost_a[i] = g_run.got[i] == 0;
    }

    cfg.p_duplicate = 0.3;
    cfg.delay_us = 500;
    cfg.jitter_us = 300;
    run_channel(&g_ch, &cfg, 13, &g_run);

    /* the same messages are lost: the drop stream does not see the other decisions */
    for (i = 0; i < N_MSG; ++i) {
        differ += lost_a[i] != (g_run.got[i] == 0);
    }
    assert_int_equal(differ, 0);
}

/* Verifies: SBMS-FLT-001, SBMS-ERR-001 */
static void test_fault_net_config_check_names_the_field(void **state)
{
    sbms_fault_net_config_t cfg;
    char err[128];
    (void)state;
    memset(&cfg, 0, sizeof cfg);
    cfg.p_duplicate = 1.5;
    assert_int_equal(sbms_fault_net_config_check(&cfg, err, sizeof err), SBMS_FAULT_NET_ECONFIG);
    assert_non_null(strstr(err, "p_duplicate"));
    assert_int_equal(sbms_fault_net_init(&g_ch, &cfg, 1), SBMS_FAULT_NET_ECONFIG);

    memset(&cfg, 0, sizeof cfg);
    cfg.p_drop = NAN;
    assert_int_equal(sbms_fault_net_config_check(&cfg, err, sizeof err), SBMS_FAULT_NET_ECONFIG);
    assert_non_null(strstr(err, "p_drop"));

    memset(&cfg, 0, sizeof cfg);
    cfg.n_stalls = 1;
    cfg.stalls[0].t0_us = 5;
    cfg.stalls[0].t1_us = 5;
    assert_int_equal(sbms_fault_net_config_check(&cfg, err, sizeof err), SBMS_FAULT_NET_ECONFIG);
    assert_non_null(strstr(err, "stalls"));

    memset(&cfg, 0, sizeof cfg);
    cfg.delay_us = -1;
    assert_int_equal(sbms_fault_net_config_check(&cfg, err, sizeof err), SBMS_FAULT_NET_ECONFIG);
    assert_non_null(strstr(err, "delay_us"));

    /* the clock may not go backwards */
    memset(&cfg, 0, sizeof cfg);
    assert_int_equal(sbms_fault_net_init(&g_ch, &cfg, 1), 0);
    assert_int_equal(sbms_fault_net_send(&g_ch, 100, "x", 1), 1);
    assert_int_equal(sbms_fault_net_send(&g_ch, 99, "x", 1), SBMS_FAULT_NET_EARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_fault_net_perfect_channel_delivers_everything_at_once_in_order),
        cmocka_unit_test(test_fault_net_independent_drop_rate_matches_p_drop),
        cmocka_unit_test(test_fault_net_gilbert_elliott_stationary_loss_and_burst_length),
        cmocka_unit_test(test_fault_net_uniform_delay_mean_and_bounds),
        cmocka_unit_test(test_fault_net_gaussian_delay_mean_and_sd),
        cmocka_unit_test(test_fault_net_duplicate_rate_and_copies),
        cmocka_unit_test(test_fault_net_corruption_flips_one_to_k_bits),
        cmocka_unit_test(test_fault_net_reorder_probability_lets_later_messages_overtake),
        cmocka_unit_test(test_fault_net_stall_hold_delivers_nothing_inside_then_everything),
        cmocka_unit_test(test_fault_net_stall_drop_loses_what_is_due_or_sent_inside),
        cmocka_unit_test(test_fault_net_full_queue_drops_with_overflow_reason),
        cmocka_unit_test(test_fault_net_same_seed_same_outputs_other_seed_differs),
        cmocka_unit_test(test_fault_net_enabling_one_fault_leaves_the_others_draws_alone),
        cmocka_unit_test(test_fault_net_config_check_names_the_field),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
