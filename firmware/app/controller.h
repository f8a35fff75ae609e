/**
 * @file controller.h
 * @brief The joint controller of the free-floating arm as one explicit object: model,
 *        gains, trajectory, supervisor, workspace and counters in sbms_controller_t,
 *        driven by init / self-test / update (the Crazyflie controller pattern).
 *
 * No I/O, no clock, no LCM, no heap: the caller (the controller node, the in-process SIL
 * runner, a unit test) owns time and transport. It passes the latest measured state and
 * the current time to sbms_controller_update() once per control cycle and sends the
 * command that comes out.
 *
 * One cycle, in this order (safety-marked: each stage may only make the output safer):
 *   1. acquire     classify the latest state: fresh (new seq), age, size, finiteness
 *   2. supervisor  watchdog, goal acceptance, mode transitions (below)
 *   3. control     eq. (8) via sbms_ctrl_step on the reference of the mode
 *   4. output      the law's torque only in TRACKING / HOLD (and IDLE with idle_hold);
 *                  zero otherwise; a final guard re-checks finite and |tau_j| <= tau_max_j
 *
 * Supervisor modes (SBMS_CONTROLLER_*, the numbers are the `mode` of the LCM messages):
 *   IDLE      no goal yet. Zero torque (default: the arm is left passive until it is told
 *             to move), or, with config.idle_hold, regulation at the first measured q.
 *   TRACKING  following the quintic planned from the measured q of the cycle the goal was
 *             accepted in to q_goal, in the goal's duration (trajectory time starts there).
 *   HOLD      the trajectory has ended (t >= duration): regulation at q_goal; or, after a
 *             recovery from FAULT, regulation at the q measured when it recovered.
 *   FAULT     zero torque and fault flags. Entered when the state is missing (none for
 *             longer than no_state_limit_us: NO_STATE), too old (older than stale_limit_us:
 *             STALE_STATE), non-finite (NONFINITE_INPUT), of the wrong size (SIZE), or when
 *             the law fails (DYNAMICS, NONFINITE_TORQUE). Left for HOLD at the measured q
 *             after recover_count consecutive fresh, valid states.
 *
 * Watchdog: the state's age is now_us - rx_utime (both on the caller's clock). A cycle
 * without a fresh state reuses the latest one and carries STALE_STATE (so a repeated
 * answer to the same state is always visible in the command); when that state is older
 * than stale_limit_us the controller goes to FAULT; older than no_state_limit_us adds
 * NO_STATE. Before the first state ever arrived there is nothing to answer: the command is
 * zero torque with NO_STATE set, the mode stays IDLE (the watchdog arms at the first state).
 *
 * Goals: sbms_controller_set_goal() queues a goal; the next cycle with a valid state plans
 * it from the measured q and checks it against the model limits (sbms_traj_check_limits).
 * A rejected goal is ignored (the current motion goes on) and BAD_GOAL stays set in every
 * command until a goal is accepted. Goals arriving in FAULT are rejected (there is no
 * valid state to plan from). A goal queued before the first state waits for it.
 *
 * Base twist: c* uses the measured base twist of the state by default (exact for any
 * momentum); config.assume_zero_momentum uses the twist of zero total momentum instead, as
 * the paper does.
 *
 * Position and speed limits of the measured state (LIMIT_Q, LIMIT_QD) are reported in the
 * flags of that cycle and do not change the mode. OVERRUN is set by the caller.
 *
 * Times are int64 microseconds on the caller's clock (simulation time in lockstep, the
 * monotonic clock in real time).
 */
#ifndef SBMS_APP_CONTROLLER_H
#define SBMS_APP_CONTROLLER_H

#include <stdint.h>

#include "sbms/ctrl.h"
#include "sbms/traj.h"

/** Supervisor modes; the values are the `mode` field of command_t and telemetry_t. */
typedef enum {
    SBMS_CONTROLLER_IDLE = 0,       /**< no goal yet */
    SBMS_CONTROLLER_TRACKING = 1,   /**< following the planned trajectory */
    SBMS_CONTROLLER_HOLD = 2,       /**< regulating at a fixed q */
    SBMS_CONTROLLER_FAULT = 3       /**< zero torque, waiting for good states */
} sbms_controller_mode_t;

/** Supervisor and law configuration. */
typedef struct {
    int64_t period_us;              /**< nominal control period (us), > 0 */
    int64_t stale_limit_us;         /**< a state older than this is too old: FAULT (us); default 3 periods */
    int64_t no_state_limit_us;      /**< no state for longer than this: NO_STATE (us); default 50 000 */
    int recover_count;              /**< consecutive fresh valid states to leave FAULT, >= 1; default 10 */
    int assume_zero_momentum;       /**< 1: c* with the zero-momentum base twist (paper); 0: measured twist (default) */
    int idle_hold;                  /**< 1: IDLE regulates at the first measured q; 0: zero torque (default) */
} sbms_controller_config_t;

/** One measured plant state as the controller sees it. */
typedef struct {
    int64_t seq;                            /**< state sequence number (plant) */
    int64_t utime;                          /**< plant time of the state (us) */
    int64_t rx_utime;                       /**< time it was received, caller's clock (us) */
    int n;                                  /**< number of joints in the message */
    sbms_real q_rad[SBMS_MAX_DOF];          /**< joint angles (rad), (n) */
    sbms_real qd_rad_s[SBMS_MAX_DOF];       /**< joint rates (rad/s), (n) */
    sbms_real base_twist[6];                /**< [v_b (m/s); w_b (rad/s)], base frame */
} sbms_controller_meas_t;

/** An operator goal. */
typedef struct {
    int64_t seq;                            /**< goal sequence number */
    int n;                                  /**< number of joints */
    sbms_real q_goal_rad[SBMS_MAX_DOF];     /**< goal joint angles (rad), (n) */
    sbms_real duration_s;                   /**< duration of the motion (s), > 0 */
} sbms_controller_goal_t;

/** What one cycle produces: the command and the telemetry of the cycle. */
typedef struct {
    int64_t utime;                          /**< time of the cycle, caller's clock (us) */
    int64_t seq;                            /**< command sequence number (+1 per cycle, from 0) */
    int64_t state_seq;                      /**< seq of the latest state message, the one this cycle answers (used, or rejected as invalid); -1: none yet */
    int64_t state_utime;                    /**< utime of that state (us; 0 if none) */
    int n;                                  /**< number of joints */
    sbms_real tau_Nm[SBMS_MAX_DOF];         /**< torque command (N m), finite, |tau_j| <= tau_max_j */
    sbms_controller_mode_t mode;            /**< mode after the supervisor of this cycle */
    unsigned faults;                        /**< SBMS_FAULT_* flags of this cycle */
    unsigned saturated;                     /**< bit j: joint j's torque was saturated */
    int fresh;                              /**< 1 if the state was fresh this cycle */
    sbms_real q_des_rad[SBMS_MAX_DOF];      /**< reference q (rad), (n) */
    sbms_real qd_des_rad_s[SBMS_MAX_DOF];   /**< reference qd (rad/s), (n) */
    sbms_real qdd_des_rad_s2[SBMS_MAX_DOF]; /**< reference qdd (rad/s^2), (n) */
    sbms_real q_err_rad[SBMS_MAX_DOF];      /**< q_des - q (rad), (n) */
    sbms_real qd_err_rad_s[SBMS_MAX_DOF];   /**< qd_des - qd (rad/s), (n) */
    sbms_real base_twist_pred[6];           /**< base twist of zero total momentum at the measured q, qd (m/s, rad/s), base frame */
} sbms_controller_output_t;

/** Monotonic diagnostic counters (never reset after init). */
typedef struct {
    int64_t cycles;              /**< calls of sbms_controller_update */
    int64_t states_fresh;        /**< cycles with a fresh state */
    int64_t states_stale;        /**< cycles without a fresh state (STALE_STATE set) */
    int64_t states_out_of_order; /**< states offered with a seq below the last one (ignored) */
    int64_t states_invalid;      /**< fresh states rejected (size, non-finite) */
    int64_t goals_received;      /**< calls of sbms_controller_set_goal */
    int64_t goals_accepted;      /**< goals that started a trajectory */
    int64_t goals_rejected;      /**< goals rejected (BAD_GOAL) */
    int64_t fault_entries;       /**< transitions into FAULT */
    int64_t recoveries;          /**< transitions FAULT -> HOLD */
    int64_t saturated_cycles;    /**< cycles with at least one saturated joint */
    int64_t law_failures;        /**< cycles where sbms_ctrl_step failed */
    int64_t guard_trips;         /**< output-stage guard corrections (should stay 0) */
} sbms_controller_counters_t;

/** The controller. Caller-owned, fixed size; fields are read-only for the caller. */
typedef struct {
    /* configuration (set by init, then const) */
    const sbms_model_t *model;          /**< prepared model (caller keeps it alive) */
    sbms_ctrl_gains_t gains;            /**< gains and torque limits */
    sbms_controller_config_t config;    /**< supervisor configuration */

    /* supervisor */
    sbms_controller_mode_t mode;        /**< current mode */
    unsigned latched;                   /**< flags kept until cleared (BAD_GOAL) */
    int have_state;                     /**< 1 once a state was received (watchdog armed) */
    int64_t last_seq;                   /**< seq of the latest state message seen (INT64_MIN: none) */
    int64_t last_utime;                 /**< utime of that message (us) */
    int good_streak;                    /**< consecutive fresh valid states (in FAULT) */
    int goal_pending;                   /**< 1 if `goal` waits for the next cycle */
    sbms_controller_goal_t goal;        /**< the queued goal */

    /* reference */
    sbms_traj_t traj;                   /**< the trajectory of TRACKING */
    int64_t traj_t0_us;                 /**< when the trajectory started (us) */
    sbms_real q_hold_rad[SBMS_MAX_DOF]; /**< the set point of HOLD (and IDLE with idle_hold) (rad), (n) */
    int hold_valid;                     /**< 1 once q_hold_rad is set */

    /* latest state (held over cycles without a fresh one) */
    sbms_controller_meas_t meas;        /**< latest valid state */

    /* workspace and counters */
    sbms_dyn_ws_t ws;                   /**< dynamics workspace of the law */
    sbms_ctrl_out_t law;                /**< intermediates of the last law step */
    int64_t cmd_seq;                    /**< seq of the next command */
    sbms_controller_counters_t counters;/**< diagnostics */
} sbms_controller_t;

/**
 * Fills a configuration with the defaults for a control period: stale limit 3 periods,
 * no-state limit 50 ms (at least 3 periods), recovery after 10 good states, measured base
 * twist, zero torque in IDLE.
 * @param[out] config     the configuration
 * @param[in]  period_us  control period (us), > 0
 * @return SBMS_OK; SBMS_E_ARG for NULL or period_us <= 0.
 */
sbms_status_t sbms_controller_config_default(sbms_controller_config_t *config, int64_t period_us);

/**
 * Initializes a controller: copies gains and configuration, keeps the model pointer,
 * mode IDLE, no state, no goal, counters zero. Does not run the self-test.
 * @param[out] self    the controller
 * @param[in]  model   a prepared model; must outlive the controller
 * @param[in]  gains   gains for this model (sbms_ctrl_gains_check must pass)
 * @param[in]  config  configuration; NULL for sbms_controller_config_default at 1 kHz
 * @return SBMS_OK; SBMS_E_ARG for NULL self/model/gains, gains that fail the check, or a
 *         configuration with a period, limit or recover_count out of range (no_state_limit
 *         must be >= stale_limit >= period).
 * Cost: O(n), no allocation.
 */
sbms_status_t sbms_controller_init(sbms_controller_t *self, const sbms_model_t *model,
                                   const sbms_ctrl_gains_t *gains,
                                   const sbms_controller_config_t *config);

/**
 * Checks that the controller can run: runs the law at rest (q = 0, qd = 0, zero twist,
 * reference at rest) and requires SBMS_OK, a finite torque within the limits and no
 * saturation (at rest c* = 0, so tau = 0); checks that a non-finite state gives zero
 * torque with NONFINITE_INPUT. Leaves mode, goal, counters and sequence numbers as they
 * were (the workspace is overwritten).
 * @return SBMS_OK; SBMS_E_ARG for NULL or an uninitialized controller; the law's status
 *         if it failed at rest; SBMS_E_NONFINITE if a torque was not finite or the fault
 *         path did not behave.
 * Cost: two law steps, no allocation.
 */
sbms_status_t sbms_controller_self_test(sbms_controller_t *self);

/**
 * Queues a goal for the next cycle (where it is planned from the measured q and checked
 * against the limits). A later call before that cycle replaces it.
 * @return SBMS_OK if queued; SBMS_E_ARG for NULL or duration not > 0; SBMS_E_SIZE if
 *         goal->n differs from the model's n; SBMS_E_NONFINITE for a non-finite entry.
 *         Every non-OK return counts the goal as rejected and latches BAD_GOAL.
 * Cost: O(n).
 */
sbms_status_t sbms_controller_set_goal(sbms_controller_t *self, const sbms_controller_goal_t *goal);

/**
 * Runs one control cycle: acquire, supervisor, control law, output (see the file comment).
 * @param[in]  self    the controller
 * @param[in]  meas    the latest state the caller has (the same one again when nothing new
 *                     arrived), or NULL if it never had one
 * @param[in]  now_us  current time on the caller's clock (us)
 * @param[out] out     command and telemetry of this cycle; always fully written for n
 *                     joints (zero torque on any failure)
 * Cost: one law step (sbms_ctrl_step) plus O(n), no allocation. Does nothing if self or
 * out is NULL.
 */
void sbms_controller_update(sbms_controller_t *self, const sbms_controller_meas_t *meas,
                            int64_t now_us, sbms_controller_output_t *out);

/** Returns a static name of a mode ("idle", "tracking", "hold", "fault"; "?" otherwise). */
const char *sbms_controller_mode_str(sbms_controller_mode_t mode);

#endif /* SBMS_APP_CONTROLLER_H */
