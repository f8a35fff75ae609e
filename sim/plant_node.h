/**
 * @file plant_node.h
 * @brief The plant node: the simulated plant behind the LCM interface
 *        (docs/design.md#6-lcm-channels-and-types).
 *
 * The node publishes sbms.state_t on <prefix>SBMS_STATE and takes sbms.command_t from
 * <prefix>SBMS_COMMAND. One exchange is: state k out, its command in, `substeps` plant
 * steps of dt with that command's torque held (zero-order hold), state k+1 out.
 *
 *   lockstep  waits (up to cmd_timeout_s of wall time) for the command whose state_seq is
 *             k, ignoring (and counting) all others; deterministic: the same inputs give
 *             bit-identical states.
 *   realtime  steps on the wall clock (absolute deadlines on CLOCK_MONOTONIC) with the
 *             newest command held; a command older than stale_s (or none yet) gives zero
 *             torque and the stale flag. "Newest" is by the state a command answers
 *             (state_seq, the plant's own sequence), then by the command's seq: a restarted
 *             controller (seq from 0 again) is heard at once. A command answering a state
 *             never published, or one more than stale_lag states older than the latest, is
 *             ignored and counted (stale_lag = ceil(stale_s / state period)). A late step
 *             does not catch up: deadlines already passed are skipped (counted, and the
 *             simulated time does not advance over them), like the controller's loop.
 *             At most SBMS_PLANT_NODE_DRAIN_MAX messages, and for at most dt / 4 of wall
 *             time, are handled before each plant step.
 *
 * Actuators: the torque applied is the command's, saturated per joint at the plant model's
 * limit joint_tau_max_Nm (or config.tau_max_Nm for a joint without limits); a step whose
 * result is not finite is undone and redone with zero torque (or, if that fails too, the
 * state is held over the step); both are flagged on the next state and counted. The work
 * W of the energy balance is that of the torque actually applied.
 *
 * The pieces are separate functions so that a runner can drive plant and controller in
 * one process, either over an in-process LCM (memq://) with sbms_plant_node_run, or by
 * direct calls without any LCM:
 *
 *     sbms_plant_node_init(&node, &model, &config, &x0, NULL);
 *     while (!sbms_plant_node_done(&node)) {
 *         sbms_plant_node_make_state(&node, 0, &state);   // state k
 *         ... controller: state -> command (command.state_seq = state.seq) ...
 *         sbms_plant_node_handle_command(&node, &command, 0.0);
 *         sbms_plant_node_advance(&node);                  // substeps plant steps
 *     }
 *     sbms_plant_node_make_state(&node, 1, &state);       // the final state
 *
 * Time: state k is at simulated time k * substeps * dt; utime is that time in microseconds
 * (rounded). Flags of a state describe the torque applied over the interval that ended in
 * it (SBMS_PLANT_NODE_FLAG_*, the bits of state_t.flags).
 *
 * Host only (LCM, stdio for the summary). No allocation after init; a step is O(n).
 */
#ifndef SBMS_SIM_PLANT_NODE_H
#define SBMS_SIM_PLANT_NODE_H

#include <signal.h>
#include <stddef.h>
#include <stdint.h>

#include <lcm/lcm.h>

#include "sbms_command_t.h"
#include "sbms_health_t.h"
#include "sbms_state_t.h"

#include "sbms_logq.h"
#include "sbms_ratelog.h"

#include "plant.h"

/** Bits of sbms_state_t.flags. */
enum {
    SBMS_PLANT_NODE_FLAG_STALE = 1 << 0,     /**< no fresh command: zero torque was applied (realtime) */
    SBMS_PLANT_NODE_FLAG_REJECTED = 1 << 1,  /**< the command was rejected (wrong n or non-finite tau): zero torque applied */
    SBMS_PLANT_NODE_FLAG_FINAL = 1 << 2,     /**< the last state of the run; no command is awaited */
    SBMS_PLANT_NODE_FLAG_SATURATED = 1 << 3, /**< a commanded torque beyond its joint's limit was applied at the limit */
    SBMS_PLANT_NODE_FLAG_STEP_UNDONE = 1 << 4, /**< a step gave a non-finite state: undone, redone with zero torque (or the state held) */
    SBMS_PLANT_NODE_FLAG_SKIPPED = 1 << 5    /**< realtime: deadlines were missed and skipped (simulated time lags the wall clock) */
};

/** Largest number of messages the realtime loop handles before one plant step (it also
 *  stops draining after a quarter of the step). */
#define SBMS_PLANT_NODE_DRAIN_MAX 64

/** Ranges of the configuration (sbms_plant_node_init rejects values outside them). */
#define SBMS_PLANT_NODE_DT_MIN_S 1e-6          /**< smallest plant step (s) */
#define SBMS_PLANT_NODE_DT_MAX_S 1.0           /**< largest plant step (s) */
#define SBMS_PLANT_NODE_SUBSTEPS_MAX 1000000   /**< most plant steps per exchange */
#define SBMS_PLANT_NODE_DURATION_MAX_S 1e7     /**< longest duration (s), ~116 days */
#define SBMS_PLANT_NODE_TIMEOUT_MAX_S 3600.0   /**< longest cmd_timeout_s and stale_s (s) */
#define SBMS_PLANT_NODE_TAU_MAX_NM 1e6         /**< largest tau_max_Nm (N m) */

/** Stepping modes. */
typedef enum {
    SBMS_PLANT_NODE_LOCKSTEP = 0,   /**< one exchange per command, no wall clock in the physics */
    SBMS_PLANT_NODE_REALTIME = 1    /**< plant steps paced by the wall clock */
} sbms_plant_node_mode_t;

/** What sbms_plant_node_handle_command did with a command. */
typedef enum {
    SBMS_PLANT_NODE_CMD_APPLIED = 0,   /**< accepted; its torque is held from now on */
    SBMS_PLANT_NODE_CMD_IGNORED = 1,   /**< not the awaited answer (lockstep); not newer than the held one, or answering an unpublished or too old state (realtime) */
    SBMS_PLANT_NODE_CMD_REJECTED = 2   /**< wrong n or non-finite tau: zero torque and the rejected flag */
} sbms_plant_node_cmd_result_t;

/** Result of sbms_plant_node_run (main() maps it to the exit status). */
typedef enum {
    SBMS_PLANT_NODE_RUN_DONE = 0,       /**< the duration was reached */
    SBMS_PLANT_NODE_RUN_STOPPED = 1,    /**< a stop was requested (signal) */
    SBMS_PLANT_NODE_RUN_TIMEOUT = 3,    /**< lockstep: no answer within cmd_timeout_s */
    SBMS_PLANT_NODE_RUN_ERROR = 4       /**< LCM or plant failure (message in the node's error text) */
} sbms_plant_node_run_t;

/** Node configuration (sbms_plant_node_config_default gives the defaults in brackets). */
typedef struct {
    char prefix[64];                   /**< channel prefix [""] */
    sbms_plant_node_mode_t mode;       /**< [lockstep] */
    double dt_s;                       /**< plant step (s) [1e-3] */
    int substeps;                      /**< plant steps per exchange, >= 1 [1] */
    double duration_s;                 /**< simulated duration (s); <= 0 runs until stopped [10] */
    double cmd_timeout_s;              /**< lockstep: wall time to wait for an answer (s) [2] */
    double stale_s;                    /**< realtime: largest command age before zero torque (s) [0.1] */
    double tau_max_Nm;                 /**< torque limit of joints without one in the model (N m) [1000] */
    sbms_plant_integrator_t integrator;/**< [rk4] */
    double health_period_s;            /**< period of the health message, simulated time (s), (0, 1]; 0: the default [1] */
} sbms_plant_node_config_t;

/** Counters in the plant's health message. */
#define SBMS_PLANT_NODE_HEALTH_MAX 32

/** Monotonic counters of a node. */
typedef struct {
    long long steps;                   /**< plant steps taken */
    long long states_sent;             /**< states made (and published, with LCM) */
    long long commands_received;       /**< command messages handled */
    long long commands_applied;        /**< commands whose torque was used */
    long long commands_ignored;        /**< not the awaited answer / out of order (includes the two below) */
    long long commands_unknown_state;  /**< realtime: answering a state never published */
    long long commands_old_state;      /**< realtime: answering a state more than stale_lag states old */
    long long commands_saturated;      /**< commands with a torque beyond its joint's limit */
    long long saturated_steps;         /**< plant steps run with a saturated torque */
    long long steps_undone;            /**< steps whose result was not finite (undone) */
    long long commands_rejected;       /**< wrong n or non-finite tau */
    long long commands_undecodable;    /**< messages on the command channel that did not decode */
    long long stale_steps;             /**< realtime: plant steps run with zero torque for lack of a fresh command */
    long long overruns;                /**< realtime: steps that ended after the next deadline */
    long long skipped_steps;           /**< realtime: deadlines skipped (not integrated) after a late step */
    long long drain_capped;            /**< realtime: steps whose receive drain stopped at its bound (DRAIN_MAX or dt/4) */
    long long publish_errors;          /**< lcm_publish failures */
    long long commands_no_state;       /**< commands answering no state (state_seq < 0), in every mode (realtime: also in unknown_state) */
    long long commands_after_end;      /**< realtime: commands that arrived after the final state (in received and ignored) */
    long long health_sent;             /**< health messages made (and published, with LCM) */
} sbms_plant_node_counters_t;

/** The plant node. Caller-owned; all buffers inside. */
typedef struct {
    sbms_plant_node_config_t config;
    sbms_plant_node_counters_t count;           /**< monotonic counters */
    sbms_plant_t plant;                         /**< the simulated system */
    lcm_t *lcm;                                 /**< transport, not owned; NULL for direct calls */
    lcm_subscription_t *sub;                    /**< command subscription */
    char channel_state[96];                     /**< <prefix>SBMS_STATE */
    char channel_command[96];                   /**< <prefix>SBMS_COMMAND */
    const volatile sig_atomic_t *stop;          /**< stop request (set by a signal handler); may be NULL */

    long long exchanges_total;                  /**< exchanges until the duration (0: unlimited) */
    long long next_seq;                         /**< seq of the next state made */
    long long awaited_seq;                      /**< lockstep: seq of the last state made, whose answer is awaited (-1: none) */
    int answered;                               /**< lockstep: the awaited answer has arrived */
    double tau_Nm[SBMS_MAX_DOF];                /**< torque held over the next steps, saturated (N m), (n) */
    double tau_limit_Nm[SBMS_MAX_DOF];          /**< saturation limit per joint (N m), (n) */
    int held_saturated;                         /**< the held torque was saturated */
    double tau_applied_max_Nm;                  /**< max |tau| applied in any step (N m) */
    long long stale_lag;                        /**< realtime: largest state_seq lag of a usable command (states) */
    int32_t interval_flags;                     /**< flags collected over the current interval, for the next state made */
    int have_command;                           /**< realtime: a command is held */
    int held_rejected;                          /**< realtime: the held command was rejected (zero torque) */
    long long held_cmd_seq;                     /**< realtime: seq of the held command */
    long long held_state_seq;                   /**< realtime: state_seq of the held command */
    double held_cmd_rx_s;                       /**< realtime: wall time the held command arrived (s, monotonic) */

    sbms_plant_diag_t diag0;                    /**< diagnostics of the initial state */
    sbms_plant_diag_t diag;                     /**< diagnostics of the last state made */
    double drift_lin_Ns;                        /**< max |P(t) - P(0)| over the states made (N s) */
    double drift_ang_Nms;                       /**< max |L(t) - L(0)| (N m s) */
    double energy_err_J;                        /**< max |T(t) - T(0) - W(t)| (J) */
    double body_lin_max;                        /**< max linear momentum a single body carried (N s) */
    double body_ang_max;                        /**< max angular momentum a single body carried (N m s) */
    uint64_t state_hash;                        /**< FNV-1a over every encoded state made */
    char error[160];                            /**< reason of the last failure */

    int ended;                                  /**< 1 once the final state was made */
    char channel_health[96];                    /**< <prefix>SBMS_HEALTH */
    double health_next_s;                       /**< simulated time the next health message is due (s) */
    int health_fresh;                           /**< 1 if the last state made was followed by a health message (in health_buf) */
    sbms_health_t health_msg;                   /**< the health message (points into the arrays below) */
    char *health_names[SBMS_PLANT_NODE_HEALTH_MAX];     /**< counter names (static strings) */
    int64_t health_values[SBMS_PLANT_NODE_HEALTH_MAX];  /**< their values */
    uint8_t health_buf[2048];                   /**< encoded health message */
    int health_len;                             /**< its length (bytes) */
    FILE *report;                               /**< where repeated errors are reported, rate-limited (NULL: nowhere) */
    const sbms_logq_t *logq;                    /**< the log ring behind report (its drops: log_dropped), or NULL */
    sbms_ratelog_t log_undecodable;             /**< undecodable commands */
    sbms_ratelog_t log_rejected;                /**< rejected commands (wrong n, non-finite) */
    sbms_ratelog_t log_ignored;                 /**< realtime: commands for unknown or too old states */
    sbms_ratelog_t log_undone;                  /**< steps undone */
    sbms_ratelog_t log_publish;                 /**< publish failures */
    /* fault hooks (sim/fault.h), NULL when unused; set after init */
    void (*state_hook)(void *user, sbms_state_t *msg);   /**< sensor faults: changes each state message before it is encoded */
    void (*torque_hook)(void *user, sbms_plant_t *plant, double dt_s, const double tau_in[],
                        double tau_out[]);               /**< actuator and plant faults: the torque applied in each step from the held one */
    void *hook_user;                            /**< passed to the hooks */

    sbms_command_t cmd_msg;                     /**< decode buffer of the command handler */
    uint8_t buf[1024];                          /**< encode buffer of the last state made */
    int buf_len;                                /**< encoded length of the last state made (bytes) */
} sbms_plant_node_t;

/** Fills a configuration with the defaults. */
void sbms_plant_node_config_default(sbms_plant_node_config_t *config);

/**
 * Initializes a node: the plant from model (any model, not necessarily the controller's),
 * the initial state, the channel names and, when lcm is not NULL, the command subscription.
 *
 * @param[out] node     the node
 * @param[in]  model    the plant's model
 * @param[in]  config   configuration (NULL: defaults)
 * @param[in]  initial  initial plant state (NULL: at rest); its work is reset to zero
 * @param[in]  lcm      an LCM instance the node uses but does not own, or NULL
 * Each field of the configuration is checked against its range (SBMS_PLANT_NODE_*, the
 * enums) before anything is used; a bad one gives node->error = "<field>: <reason>", the
 * field named as in sbms_plant_node_config_t (e.g. "stale_s: must be in (0, 3600] s").
 * @return 0 on success; -1 with node->error set for a bad configuration, model or state,
 *         -2 if LCM refused the subscription; nothing is subscribed then.
 */
int sbms_plant_node_init(sbms_plant_node_t *node, const sbms_model_t *model,
                         const sbms_plant_node_config_t *config,
                         const sbms_plant_state_t *initial, lcm_t *lcm);

/** Unsubscribes from LCM (the lcm_t itself stays the caller's). Safe to call twice. */
void sbms_plant_node_close(sbms_plant_node_t *node);

/**
 * Makes the next state message from the current plant state: seq, utime, state,
 * momentum, energy, work and the flags of the interval that ended (then cleared), plus
 * FINAL if final_state; encodes it into the node's buffer, updates the drift statistics
 * and the state hash, counts it as sent and, in lockstep, awaits its answer.
 * Does not publish. O(n), no allocation.
 * @param[out] msg  the message; may be NULL
 * @return 0; -1 if encoding failed (cannot happen with the generated type).
 */
int sbms_plant_node_make_state(sbms_plant_node_t *node, int final_state, sbms_state_t *msg);

/**
 * Makes the next state (as sbms_plant_node_make_state) and publishes the encoded bytes on
 * <prefix>SBMS_STATE. No allocation.
 * @return 0 on success; -1 if there is no LCM instance or publishing failed (counted in
 *         publish_errors).
 */
int sbms_plant_node_publish_state(sbms_plant_node_t *node, int final_state);

/**
 * Takes a command: in lockstep, only the answer to the awaited state counts (others are
 * ignored); in realtime, one answering a published state at most stale_lag states old and
 * newer than the held one (greater state_seq, or the same state_seq and a greater seq).
 * A torque beyond a joint's limit is held at the limit (counted, flag SATURATED while
 * applied). A command with n different
 * from the plant's or a non-finite tau is rejected: zero torque, the rejected flag on the
 * next state, counted. An accepted or rejected answer completes the lockstep exchange.
 * @param rx_time_s  arrival time (s, CLOCK_MONOTONIC) for the realtime staleness check
 * @return what was done with it.
 */
sbms_plant_node_cmd_result_t sbms_plant_node_handle_command(sbms_plant_node_t *node,
                                                            const sbms_command_t *cmd,
                                                            double rx_time_s);

/**
 * Realtime hold rule at wall time now_s: if no command is held, it arrived more than
 * stale_s ago, or it answers a state more than stale_lag states older than the latest,
 * the torque becomes zero and the next state carries the stale flag.
 * @return 1 if the command was stale, 0 otherwise.
 */
int sbms_plant_node_hold(sbms_plant_node_t *node, double now_s);

/**
 * Advances the plant by one exchange: substeps plant steps of dt with the held torque.
 * A step with a non-finite result is undone and redone with zero torque, or, if that also
 * fails, the state is held over it (flag STEP_UNDONE, counted); time always advances.
 * @return 0; -1 only for an argument error of the plant (node->error says why).
 */
int sbms_plant_node_advance(sbms_plant_node_t *node);

/** Returns 1 once the simulated time has reached the duration (never if unlimited). */
int sbms_plant_node_done(const sbms_plant_node_t *node);

/**
 * Runs the node over its LCM instance in its mode until the duration, a stop request, a
 * lockstep timeout or an error; publishes a final state (flag FINAL) unless LCM failed.
 * @return the reason it returned.
 */
sbms_plant_node_run_t sbms_plant_node_run(sbms_plant_node_t *node);

/**
 * Writes the one-line JSON summary (no newline): steps, simulated time, states sent,
 * commands received / applied / ignored (unknown / old state) / rejected / saturated,
 * saturated and undone steps, max |tau| applied, stale steps, overruns, skipped steps and
 * time, capped drains, momentum and energy drift, the state hash.
 * @return the length written (truncated to len - 1), as snprintf.
 */
int sbms_plant_node_summary_json(const sbms_plant_node_t *node, const char *stop_reason,
                                 char *buf, size_t len);

/**
 * Makes the health message (sbms.health_t, node "sbms-plant") at the current simulated
 * time: the counters by name (as in the JSON summary), encoded into health_buf (encoding
 * does not allocate), counted in health_sent. sbms_plant_node_make_state makes one (and
 * sets health_fresh) every health_period_s of simulated time; the final one (final = 1)
 * is the runner's: sbms_plant_node_run publishes it before it returns.
 * @return 0; -1 if encoding failed.
 */
int sbms_plant_node_make_health(sbms_plant_node_t *node, int final);

/** Makes the health message and publishes it on <prefix>SBMS_HEALTH.
 * @return 0; -1 without LCM or on a failure (counted in publish_errors). */
int sbms_plant_node_publish_health(sbms_plant_node_t *node, int final);

/**
 * Writes the node's repeated errors to node->report (if set), each kind at most once a
 * second with the number suppressed since its last line: undecodable, rejected and
 * ignored (unknown or too old state) commands, undone steps, publish failures. With
 * at_exit, also what is still suppressed.
 */
void sbms_plant_node_report(sbms_plant_node_t *node, int at_exit);

/** Monotonic wall time (s) from CLOCK_MONOTONIC. */
double sbms_plant_node_now_s(void);

#endif /* SBMS_SIM_PLANT_NODE_H */
