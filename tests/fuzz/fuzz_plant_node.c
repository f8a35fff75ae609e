/**
 * @file fuzz_plant_node.c
 * @brief libFuzzer target: bytes -> LCM command_t decode -> the plant node's command
 *        handling (sbms_plant_node_handle_command) -> hold (realtime) -> one advance ->
 *        the next state message, over a sequence of exchanges.
 *
 * Input: byte 0 = configuration (bit 0 realtime, bits 1-2 integrator, bit 3 substeps - 1),
 * then up to 64 exchanges, each an opcode byte and its operands:
 *   kind 0 (low 2 bits)  raw command: u16 length, that many bytes -> sbms_command_t_decode;
 *                        opcode bit 2 sets state_seq to the latest state's (so the
 *                        fuzzer reaches the accepted path), bit 3 the seq to the count
 *   kind 1               structured command: tau_j = i16 / 64 N m (beyond the +-20 N m
 *                        limits of the model too), n and state_seq from the opcode's bits,
 *                        a NaN or infinity injected by bit 7
 *   kind 2               no command this exchange
 *   kind 3               wall clock step: u16 ms
 * After each: (realtime) the hold rule, one advance, the next state.
 *
 * Invariants (abort on violation): the state message is finite (q, qd, base pose and
 * twist, momentum, energy, work) with a unit quaternion; a command with the wrong n or a
 * non-finite tau is never applied, a rejected one zeroes the held torque and is counted;
 * an applied one holds exactly its torque clamped to the joint limits; the held torque and
 * the largest applied torque stay within the limits; every counter is monotonic;
 * commands_received counts every call.
 */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "fuzz_support.h"
#include "plant_node.h"
#include "sbms_command_t.h"
#include "sbms_state_t.h"

static sbms_model_t g_model;
/* one initialized node per configuration (the 4 bits of byte 0), made once: an input
 * starts from a copy (the node holds no pointer into itself) */
static sbms_plant_node_t g_pristine[16];
static sbms_plant_node_config_t g_cfg[16];

int LLVMFuzzerInitialize(int *argc, char ***argv);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    unsigned c;
    (void)argc;
    (void)argv;
    fuzz_load_model("table1.json", &g_model);
    for (c = 0; c < 16u; ++c) {
        sbms_plant_node_config_t *cfg = &g_cfg[c];
        sbms_plant_node_config_default(cfg);
        cfg->mode = (c & 1u) ? SBMS_PLANT_NODE_REALTIME : SBMS_PLANT_NODE_LOCKSTEP;
        cfg->integrator = (sbms_plant_integrator_t)(((c >> 1) & 3u) % 3u);
        cfg->substeps = 1 + (int)((c >> 3) & 1u);
        cfg->duration_s = 0.0;
        FUZZ_CHECK(sbms_plant_node_init(&g_pristine[c], &g_model, cfg, NULL, NULL) == 0,
                   "init: %s", g_pristine[c].error);
    }
    return 0;
}

static void check_counters(const sbms_plant_node_counters_t *before,
                           const sbms_plant_node_counters_t *after)
{
    const long long *a = (const long long *)(const void *)before;
    const long long *b = (const long long *)(const void *)after;
    size_t k;
    for (k = 0; k < sizeof *before / sizeof(long long); ++k) {
        FUZZ_CHECK(b[k] >= a[k], "counter %zu went from %lld to %lld", k, a[k], b[k]);
    }
}

static int finite_all(const double *x, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        if (!isfinite(x[i])) {
            return 0;
        }
    }
    return 1;
}

static void check_state(const sbms_plant_node_t *node, const sbms_state_t *s)
{
    const int n = node->plant.params.n;
    double qn;
    int j;

    FUZZ_CHECK(s->n == n, "state n %d", s->n);
    FUZZ_CHECK(finite_all(s->q, n) && finite_all(s->qd, n), "joint state not finite");
    FUZZ_CHECK(finite_all(s->p_I_b, 3) && finite_all(s->quat_I_b, 4) && finite_all(s->v_b, 3)
                   && finite_all(s->w_b, 3) && finite_all(s->momentum_I, 6)
                   && isfinite(s->energy_J) && isfinite(s->work_J),
               "base state, momentum or energy not finite");
    qn = sqrt(s->quat_I_b[0] * s->quat_I_b[0] + s->quat_I_b[1] * s->quat_I_b[1]
              + s->quat_I_b[2] * s->quat_I_b[2] + s->quat_I_b[3] * s->quat_I_b[3]);
    FUZZ_CHECK(fabs(qn - 1.0) < 1e-6, "|quat| = %.17g", qn);
    FUZZ_CHECK(s->energy_J >= 0.0, "kinetic energy %g", s->energy_J);
    for (j = 0; j < n; ++j) {
        FUZZ_CHECK(fabs(node->tau_Nm[j]) <= node->tau_limit_Nm[j], "held tau[%d] = %g beyond %g",
                   j, node->tau_Nm[j], node->tau_limit_Nm[j]);
    }
}

/* Verifies: SBMS-QA-004, SBMS-PLT-004, SBMS-PLT-010 */
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static sbms_plant_node_t node;
    sbms_plant_node_config_t cfg;
    sbms_plant_node_counters_t before;
    sbms_command_t cmd;
    sbms_state_t state;
    fuzz_reader_t r;
    double now_s = 0.0, limit_max = 0.0;
    long long handled = 0;
    unsigned c;
    int j, ops = 0;

    fuzz_reader_init(&r, data, size);
    c = fuzz_u8(&r) & 15u;
    cfg = g_cfg[c];
    memcpy(&node, &g_pristine[c], sizeof node);
    for (j = 0; j < node.plant.params.n; ++j) {
        limit_max = fmax(limit_max, node.tau_limit_Nm[j]);
    }
    FUZZ_CHECK(sbms_plant_node_make_state(&node, 0, &state) == 0, "first state");

    /* bounded work per input: at most 64 exchanges */
    while (fuzz_more(&r) && ops++ < 64) {
        const unsigned op = fuzz_u8(&r);
        const long long latest = node.next_seq - 1;
        int have_cmd = 0, valid;

        before = node.count;
        memset(&cmd, 0, sizeof cmd);
        switch (op & 3u) {
        case 0: {
            size_t len;
            const uint8_t *bytes = fuzz_bytes(&r, fuzz_u16(&r) % 512u, &len);
            if (sbms_command_t_decode(bytes, 0, (int)len, &cmd) > 0) {
                have_cmd = 1;
                if (op & 4u) {
                    cmd.state_seq = latest;
                }
                if (op & 8u) {
                    cmd.seq = handled;
                }
            } else {
                /* what the subscription handler does with it */
                node.count.commands_undecodable++;
            }
            break;
        }
        case 1:
            have_cmd = 1;
            cmd.seq = handled;
            cmd.state_seq = latest - (long long)((op >> 2) & 3u);
            cmd.n = node.plant.params.n + ((op & 0x10u) ? 1 : 0) - ((op & 0x20u) ? 7 : 0);
            for (j = 0; j < SBMS_MAX_DOF; ++j) {
                cmd.tau[j] = fuzz_i16(&r) / 64.0;
            }
            if (op & 0x80u) {
                cmd.tau[fuzz_u8(&r) % SBMS_MAX_DOF] = (op & 0x40u) ? NAN : -INFINITY;
            }
            break;
        case 2:
            break;
        default:
            now_s += 1e-3 * fuzz_u16(&r);
            break;
        }

        if (have_cmd) {
            sbms_plant_node_cmd_result_t res;
            valid = cmd.n == node.plant.params.n;
            for (j = 0; valid && j < cmd.n; ++j) {
                valid = isfinite(cmd.tau[j]);
            }
            res = sbms_plant_node_handle_command(&node, &cmd, now_s);
            handled++;
            FUZZ_CHECK(node.count.commands_received == handled, "received %lld, handled %lld",
                       node.count.commands_received, handled);
            FUZZ_CHECK(res == SBMS_PLANT_NODE_CMD_APPLIED || res == SBMS_PLANT_NODE_CMD_IGNORED
                           || res == SBMS_PLANT_NODE_CMD_REJECTED,
                       "result %d", (int)res);
            if (res == SBMS_PLANT_NODE_CMD_APPLIED) {
                FUZZ_CHECK(valid, "an invalid command (n %d) was applied", cmd.n);
                FUZZ_CHECK(node.count.commands_applied == before.commands_applied + 1,
                           "applied not counted");
                for (j = 0; j < cmd.n; ++j) {
                    const double lim = node.tau_limit_Nm[j];
                    const double want = cmd.tau[j] > lim ? lim : (cmd.tau[j] < -lim ? -lim : cmd.tau[j]);
                    FUZZ_CHECK(node.tau_Nm[j] == want, "held tau[%d] = %g, command %g, limit %g",
                               j, node.tau_Nm[j], cmd.tau[j], lim);
                }
            } else if (res == SBMS_PLANT_NODE_CMD_REJECTED) {
                FUZZ_CHECK(!valid, "a valid command was rejected");
                FUZZ_CHECK(node.count.commands_rejected == before.commands_rejected + 1,
                           "rejection not counted");
                for (j = 0; j < node.plant.params.n; ++j) {
                    FUZZ_CHECK(node.tau_Nm[j] == 0.0, "rejected, tau[%d] = %g", j, node.tau_Nm[j]);
                }
            } else {
                FUZZ_CHECK(node.count.commands_ignored == before.commands_ignored + 1,
                           "ignored not counted");
            }
        }
        if (cfg.mode == SBMS_PLANT_NODE_REALTIME) {
            (void)sbms_plant_node_hold(&node, now_s);
        }
        FUZZ_CHECK(sbms_plant_node_advance(&node) == 0, "advance: %s", node.error);
        FUZZ_CHECK(sbms_plant_node_make_state(&node, 0, &state) == 0, "make_state");
        check_state(&node, &state);
        FUZZ_CHECK(node.tau_applied_max_Nm <= limit_max, "applied %g beyond %g",
                   node.tau_applied_max_Nm, limit_max);
        check_counters(&before, &node.count);
    }
    return 0;
}
