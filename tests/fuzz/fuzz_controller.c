/**
 * @file fuzz_controller.c
 * @brief libFuzzer target: bytes -> LCM state_t / goal_t decode -> the controller
 *        (sbms_controller_take_state, sbms_controller_set_goal, sbms_controller_update)
 *        over a sequence of cycles whose order, clock steps and mode the fuzzer chooses.
 *
 * Input: byte 0 = configuration (bit 0 lockstep, bit 1 idle_hold, bit 2 zero-momentum
 * twist), then operations until the bytes run out, each an opcode byte (low 3 bits the
 * kind) and its operands:
 *   0 raw state   u16 length, that many bytes -> sbms_state_t_decode -> take_state
 *   1 raw goal    u16 length, bytes -> sbms_goal_t_decode -> set_goal
 *   2 cycle       u16 clock step (us) -> update
 *   3 next state  the stream continued (seq + step, utime + step periods, q/qd moved by
 *                 the operands); the opcode's high bits inject a fault: NaN, wrong n,
 *                 seq reset (a restarted plant), time warp; encoded and decoded again
 *   4 next goal   q_goal and duration from the operands, seq +1, +0 or -1; through the codec
 *   5 answer      lockstep-style: a next state, then a cycle at once
 *   6 update(meas) the latest structured state offered through update's own argument
 *   7 clock jump  i16 * 1000 us added to the clock (may go backwards)
 *
 * Invariants, checked after every cycle (abort on violation): the command is for n
 * joints, every tau finite and |tau_j| <= tau_max_j; mode in 0..3; FAULT => zero torque;
 * no valid state yet => zero torque; no state message at all => also IDLE and NO_STATE; IDLE without idle_hold => zero torque; only
 * defined fault bits; command seq +1 per cycle; every counter monotonic, cycles = calls;
 * guard_trips = 0 (the output guard is a last resort that valid code never needs); the
 * command survives its LCM encode/decode bit for bit.
 */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "controller.h"
#include "controller_io.h"
#include "fuzz_support.h"
#include "sbms_command_t.h"
#include "sbms_goal_t.h"
#include "sbms_state_t.h"

#define PERIOD_US 1000
#define WALL0_US INT64_C(1700000000000000)  /* wall clock of the goals at clock 0 */
#define FAULT_BITS_DEFINED 0x1fffu

static sbms_model_t g_model;
static sbms_ctrl_gains_t g_gains;
static int g_verbose;   /* SBMS_FUZZ_VERBOSE=1: one line per input with what it reached */
/* one initialized, self-tested controller per configuration (the 3 bits of byte 0), made
 * once: an input starts from a copy (init and self-test are the same for every input, and
 * were most of an input's time) */
static sbms_controller_t g_pristine[8];

int LLVMFuzzerInitialize(int *argc, char ***argv);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    unsigned cfg;
    (void)argc;
    (void)argv;
    fuzz_load_model("table1.json", &g_model);
    g_verbose = getenv("SBMS_FUZZ_VERBOSE") != NULL;
    if (sbms_ctrl_gains_default(&g_gains, &g_model, 20.0, 50.0) != SBMS_OK) {
        abort();
    }
    for (cfg = 0; cfg < 8u; ++cfg) {
        sbms_controller_config_t config;
        FUZZ_CHECK(sbms_controller_config_default(&config, PERIOD_US) == SBMS_OK, "config");
        config.lockstep = (cfg & 1u) != 0u;
        config.idle_hold = (cfg & 2u) != 0u;
        config.assume_zero_momentum = (cfg & 4u) != 0u;
        FUZZ_CHECK(sbms_controller_init(&g_pristine[cfg], &g_model, &g_gains, &config) == SBMS_OK,
                   "init");
        FUZZ_CHECK(sbms_controller_self_test(&g_pristine[cfg]) == SBMS_OK, "self test");
    }
    return 0;
}

/* the harness's view of the stream it feeds (for the structured operations) */
typedef struct {
    int64_t seq, utime;
    double q[SBMS_MAX_DOF], qd[SBMS_MAX_DOF];
    int64_t goal_seq;
} feed_t;

static void check_counters(const sbms_controller_counters_t *before,
                           const sbms_controller_counters_t *after)
{
    const int64_t *a = (const int64_t *)(const void *)before;
    const int64_t *b = (const int64_t *)(const void *)after;
    size_t k;
    for (k = 0; k < sizeof *before / sizeof(int64_t); ++k) {
        FUZZ_CHECK(b[k] >= a[k], "counter %zu went from %lld to %lld", k, (long long)a[k],
                   (long long)b[k]);
    }
}

static void check_output(const sbms_controller_t *ctl, const sbms_controller_output_t *out,
                         int64_t expect_seq)
{
    sbms_command_t cmd, back;
    uint8_t buf[512];
    int j, len;

    FUZZ_CHECK(out->n == g_model.n, "n %d", out->n);
    FUZZ_CHECK(out->mode >= SBMS_CONTROLLER_IDLE && out->mode <= SBMS_CONTROLLER_FAULT,
               "mode %d", (int)out->mode);
    FUZZ_CHECK(out->mode == ctl->mode, "output mode %d, controller mode %d", (int)out->mode,
               (int)ctl->mode);
    FUZZ_CHECK((out->faults & ~FAULT_BITS_DEFINED) == 0u, "faults 0x%x", out->faults);
    FUZZ_CHECK(out->seq == expect_seq, "command seq %lld, expected %lld", (long long)out->seq,
               (long long)expect_seq);
    for (j = 0; j < out->n; ++j) {
        const double t = (double)out->tau_Nm[j];
        FUZZ_CHECK(isfinite(t), "tau[%d] = %g", j, t);
        FUZZ_CHECK(fabs(t) <= (double)g_gains.tau_max_Nm[j], "tau[%d] = %g beyond %g", j, t,
                   (double)g_gains.tau_max_Nm[j]);
        if (out->mode == SBMS_CONTROLLER_FAULT) {
            FUZZ_CHECK(t == 0.0, "FAULT with tau[%d] = %g", j, t);
        }
        if (!ctl->have_state) {
            FUZZ_CHECK(t == 0.0, "no state yet, tau[%d] = %g", j, t);
        }
        if (out->mode == SBMS_CONTROLLER_IDLE && !ctl->config.idle_hold) {
            FUZZ_CHECK(t == 0.0, "IDLE without idle_hold, tau[%d] = %g", j, t);
        }
    }
    if (!ctl->have_stream) {
        /* no state message taken at all (an invalid one counts: it may bring FAULT) */
        FUZZ_CHECK((out->faults & SBMS_FAULT_NO_STATE) != 0u, "no state yet without NO_STATE");
        FUZZ_CHECK(out->mode == SBMS_CONTROLLER_IDLE, "no state yet in mode %d", (int)out->mode);
    }
    FUZZ_CHECK(ctl->counters.guard_trips == 0, "guard trips %lld",
               (long long)ctl->counters.guard_trips);

    /* the command as the node sends it, and as the plant reads it back */
    sbms_ctlio_command_from_output(out, 0u, &cmd);
    len = sbms_command_t_encode(buf, 0, (int)sizeof buf, &cmd);
    FUZZ_CHECK(len == sbms_command_t_encoded_size(&cmd), "encode %d", len);
    FUZZ_CHECK(sbms_command_t_decode(buf, 0, len, &back) == len, "decode");
    FUZZ_CHECK(back.n == cmd.n && back.mode == cmd.mode && back.faults == cmd.faults
                   && back.seq == cmd.seq && back.state_seq == cmd.state_seq
                   && memcmp(back.tau, cmd.tau, sizeof cmd.tau) == 0,
               "command changed in the codec");
}

/* a state continuing the feed, with a fault injected by `how` (0: none) */
static void next_state(fuzz_reader_t *r, feed_t *f, unsigned how, sbms_state_t *msg)
{
    const int64_t step = 1 + (fuzz_u8(r) % 3);
    int j;

    memset(msg, 0, sizeof *msg);
    f->seq += step;
    f->utime += step * PERIOD_US;
    for (j = 0; j < g_model.n; ++j) {
        f->q[j] += 1e-3 * fuzz_i8(r);
        f->qd[j] = 1e-2 * fuzz_i8(r);
    }
    switch (how) {
    case 1: /* a restarted plant: seq and time from zero */
        f->seq = 0;
        f->utime = 0;
        break;
    case 2: /* a time warp */
        f->utime += (int64_t)fuzz_i16(r) * PERIOD_US;
        break;
    case 3: /* a seq jump */
        f->seq += (int64_t)fuzz_u16(r) * 16;
        break;
    default:
        break;
    }
    msg->seq = f->seq;
    msg->utime = f->utime;
    msg->n = g_model.n;
    for (j = 0; j < g_model.n; ++j) {
        msg->q[j] = f->q[j];
        msg->qd[j] = f->qd[j];
    }
    msg->quat_I_b[0] = 1.0;
    switch (how) {
    case 4: /* not finite */
        msg->q[fuzz_u8(r) % SBMS_MAX_DOF] = (fuzz_u8(r) & 1) ? NAN : INFINITY;
        break;
    case 5: /* the wrong size */
        msg->n = (int32_t)(fuzz_u8(r) % (SBMS_MAX_DOF + 2)) - 1;
        break;
    case 6: /* a base twist */
        msg->w_b[fuzz_u8(r) % 3] = 0.1 * fuzz_i8(r);
        break;
    default:
        break;
    }
}

/* the message through the codec, then to the controller */
static void take(sbms_controller_t *ctl, const sbms_state_t *msg, int64_t rx_utime)
{
    uint8_t buf[1024];
    sbms_state_t back;
    sbms_controller_meas_t meas;
    sbms_controller_state_result_t res;
    const int len = sbms_state_t_encode(buf, 0, (int)sizeof buf, msg);

    FUZZ_CHECK(len > 0 && sbms_state_t_decode(buf, 0, len, &back) == len, "state codec");
    sbms_ctlio_meas_from_state(&back, rx_utime, &meas);
    res = sbms_controller_take_state(ctl, &meas);
    FUZZ_CHECK(res >= SBMS_CONTROLLER_STATE_ACCEPTED && res <= SBMS_CONTROLLER_STATE_RESYNC,
               "take_state result %d", (int)res);
}

/* Verifies: SBMS-QA-004, SBMS-SUP-008, SBMS-SUP-010 */
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static sbms_controller_t ctl;
    sbms_controller_output_t out;
    sbms_controller_counters_t before;
    sbms_state_t smsg;
    sbms_goal_t gmsg;
    sbms_controller_meas_t meas;
    sbms_controller_goal_t goal;
    fuzz_reader_t r;
    feed_t feed;
    int64_t now_us = 0, cycles = 0;
    int have_fed = 0, ops = 0;
    unsigned cfg;

    fuzz_reader_init(&r, data, size);
    cfg = fuzz_u8(&r);
    memcpy(&ctl, &g_pristine[cfg & 7u], sizeof ctl);
    memset(&feed, 0, sizeof feed);
    feed.seq = -1;
    feed.utime = -PERIOD_US;

    /* bounded work per input: at most 256 operations */
    while (fuzz_more(&r) && ops++ < 256) {
        const unsigned op = fuzz_u8(&r);
        size_t len;
        const uint8_t *bytes;

        before = ctl.counters;
        switch (op & 7u) {
        case 0:
            bytes = fuzz_bytes(&r, fuzz_u16(&r) % 1024u, &len);
            if (sbms_state_t_decode(bytes, 0, (int)len, &smsg) > 0) {
                sbms_ctlio_meas_from_state(&smsg, now_us - (int64_t)(op >> 3) * 100, &meas);
                (void)sbms_controller_take_state(&ctl, &meas);
            }
            break;
        case 1:
            bytes = fuzz_bytes(&r, fuzz_u16(&r) % 1024u, &len);
            if (sbms_goal_t_decode(bytes, 0, (int)len, &gmsg) > 0) {
                sbms_ctlio_goal_from_msg(&gmsg, WALL0_US + now_us, &goal);
                (void)sbms_controller_set_goal(&ctl, &goal);
            }
            break;
        case 2:
        case 5:
        case 6:
            if ((op & 7u) == 5u) {
                next_state(&r, &feed, (op >> 3) & 7u, &smsg);
                have_fed = 1;
                now_us += PERIOD_US;
                take(&ctl, &smsg, now_us);
            } else if ((op & 7u) == 2u) {
                now_us += fuzz_u16(&r);
            } else {
                now_us += PERIOD_US;
            }
            if ((op & 7u) == 6u && have_fed) {
                /* the latest structured state offered again, through update's argument */
                sbms_ctlio_meas_from_state(&smsg, now_us, &meas);
                sbms_controller_update(&ctl, &meas, now_us, &out);
            } else {
                sbms_controller_update(&ctl, NULL, now_us, &out);
            }
            check_output(&ctl, &out, cycles);
            cycles++;
            FUZZ_CHECK(ctl.counters.cycles == cycles, "cycles %lld, calls %lld",
                       (long long)ctl.counters.cycles, (long long)cycles);
            break;
        case 3:
            next_state(&r, &feed, (op >> 3) & 7u, &smsg);
            have_fed = 1;
            take(&ctl, &smsg, now_us - (int64_t)fuzz_u8(&r) * 10);
            break;
        case 4: {
            int j;
            uint8_t buf[512];
            int n;
            memset(&gmsg, 0, sizeof gmsg);
            /* +1 (a new goal) twice as often as 0 (a repeat) or -1 (stale) */
            feed.goal_seq += ((op >> 3) & 3u) < 2u ? 1 : (((op >> 3) & 3u) == 2u ? 0 : -1);
            gmsg.seq = feed.goal_seq;
            gmsg.n = g_model.n;
            for (j = 0; j < g_model.n; ++j) {
                gmsg.q_goal[j] = 0.02 * fuzz_i8(&r);
            }
            gmsg.duration_s = 0.01 + 0.05 * fuzz_u8(&r);
            gmsg.utime = WALL0_US + now_us - (int64_t)fuzz_u8(&r) * 1000;
            n = sbms_goal_t_encode(buf, 0, (int)sizeof buf, &gmsg);
            FUZZ_CHECK(n > 0 && sbms_goal_t_decode(buf, 0, n, &gmsg) == n, "goal codec");
            sbms_ctlio_goal_from_msg(&gmsg, WALL0_US + now_us, &goal);
            (void)sbms_controller_set_goal(&ctl, &goal);
            break;
        }
        default: /* 7 */
            now_us += (int64_t)fuzz_i16(&r) * 1000;
            break;
        }
        check_counters(&before, &ctl.counters);
        FUZZ_CHECK(ctl.mode >= SBMS_CONTROLLER_IDLE && ctl.mode <= SBMS_CONTROLLER_FAULT,
                   "mode %d", (int)ctl.mode);
    }
    if (g_verbose) {
        const sbms_controller_counters_t *c = &ctl.counters;
        fprintf(stderr,
                "fuzz_controller: cycles %lld fresh %lld invalid %lld ooo %lld jumps %lld "
                "warps %lld resyncs %lld goals %lld accepted %lld rejected %lld infeasible %lld "
                "aborts %lld faults %lld recoveries %lld saturated %lld final mode %d\n",
                (long long)c->cycles, (long long)c->states_fresh, (long long)c->states_invalid,
                (long long)c->states_out_of_order, (long long)c->states_seq_jumps,
                (long long)c->states_time_warps, (long long)c->resyncs,
                (long long)c->goals_received, (long long)c->goals_accepted,
                (long long)c->goals_rejected, (long long)c->goals_infeasible,
                (long long)c->aborts, (long long)c->fault_entries, (long long)c->recoveries,
                (long long)c->saturated_cycles, (int)ctl.mode);
    }
    return 0;
}
