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
 * Two entry points: sbms_controller_take_state() for every state message as it arrives
 * (it classifies the message and keeps the latest good one), sbms_controller_update()
 * once per control cycle (it may take a state itself, for callers that offer the latest
 * one each cycle). One cycle, in this order (safety-marked: each stage may only make the
 * output safer):
 *   1. acquire     the states taken since the last cycle: fresh?, how old, valid?
 *   2. supervisor  watchdog, goal acceptance, motion abort, mode transitions (below)
 *   3. control     eq. (8) via sbms_ctrl_step on the reference of the mode
 *   4. output      the law's torque only in TRACKING / HOLD (and IDLE with idle_hold);
 *                  zero otherwise; a final guard re-checks finite and |tau_j| <= tau_max_j
 *
 * Supervisor modes (SBMS_CONTROLLER_*, the numbers are the `mode` of the LCM messages):
 *   IDLE      no goal yet. Zero torque (default: the arm is left passive until it is told
 *             to move), or, with config.idle_hold, regulation at the first measured q.
 *   TRACKING  following the quintic planned from the measured q of the cycle the goal was
 *             accepted in to q_goal, in the goal's duration (trajectory time starts there).
 *   HOLD      the trajectory has ended (t >= duration): regulation at q_goal; after a
 *             recovery from FAULT: regulation at the q measured when it recovered; after
 *             an abort: a controlled stop (below).
 *   FAULT     zero torque and fault flags. Entered when the state is missing (none for
 *             longer than no_state_limit_us: NO_STATE), too old (older than stale_limit_us:
 *             STALE_STATE), non-finite or beyond state_max_abs (NONFINITE_INPUT: a
 *             finite but huge value would overflow the dynamics; with a base pose, p_I_b
 *             beyond state_max_abs or quat_I_b not of norm 1 within
 *             SBMS_CONTROLLER_QUAT_NORM_TOL too), of the wrong size (SIZE), when a
 *             new state stream is adopted (RESYNC), or when the law fails (DYNAMICS,
 *             NONFINITE_TORQUE). Left for HOLD at the measured q after recover_count
 *             consecutive fresh, valid states.
 *
 * Clocks (one domain per mode): in real time (config.lockstep = 0) now_us and every
 * state's rx_utime are on the caller's monotonic clock; a receive stamp in the future
 * (more than one period ahead of now) is a clock error, counted, and the state counts as
 * too old. In lockstep (config.lockstep = 1) the clock is the utime of the accepted
 * states (simulation time): now_us is ignored and ages are zero (the plant's command
 * timeout is the lockstep watchdog).
 *
 * Watchdog: the state's age is now - rx_utime. A cycle without a fresh state reuses the
 * latest one and carries STALE_STATE (so a repeated answer to the same state is always
 * visible in the command); when that state is older than stale_limit_us the controller
 * goes to FAULT; older than no_state_limit_us adds NO_STATE. Before the first state ever
 * arrived there is nothing to answer: the command is zero torque with NO_STATE set, the
 * mode stays IDLE (the watchdog arms at the first state).
 *
 * The state stream: a state is taken only if it plausibly continues the stream of the
 * states before it: seq ahead by 1 .. max_seq_gap, and utime advancing with it (lockstep:
 * by the seq step times the period, within half of that; real time: by the receive time
 * step, within warp_tolerance_us). Anything else is rejected and counted by kind (out of
 * order, seq jump, time warp) and flags the cycle with STREAM; it never moves the clock,
 * the watchdog or the trajectory, so no single message can disable or re-time the
 * controller. Rejected states that form a consistent stream of their own (a restarted
 * plant: seq back to 0, a new time base) are followed as a candidate; after
 * recover_count of them in a row the candidate becomes the stream (RESYNC, a FAULT
 * entry), and the usual recovery then brings HOLD at the new plant's measured q. In
 * lockstep the answer to a rejected state is zero torque with STREAM (one command per
 * state, state_seq = its seq), and the mode does not change.
 *
 * Goals: sbms_controller_set_goal() queues a goal; the next cycle with a valid state plans
 * it from the measured q and checks it: the joint limits (sbms_traj_check_limits: a joint
 * outside its range may be brought monotonically back), then dynamic feasibility (the
 * feedforward torque along the plan, sbms_ctrl_plan_torque, within goal_tau_margin of
 * tau_max; the verdict gives the shortest feasible duration). Goals are idempotent per
 * seq, and seq is per sender (goal.sender, the message's sender_id): a goal with the seq of
 * its sender's last one is acknowledged, not re-planned; one with a lower seq than its
 * sender's last, or older than goal_max_age_us on arrival (a replay), is stale and
 * rejected; a seq outside [0, SBMS_CONTROLLER_GOAL_SEQ_MAX] is malformed. Per sender, not
 * one seq for all: one goal with a huge seq would otherwise make every later goal of every
 * sender stale. The seq is kept (not dropped for the signed counter, which orders goals
 * too) because it is what makes a resend idempotent: the same goal resent with a new
 * counter is acknowledged, not planned again. A rejected goal is ignored (the current motion goes
 * on) and BAD_GOAL stays set in every command until a goal is accepted; the verdict
 * (sbms_controller_goal_verdict_t) says why. Goals arriving in FAULT are rejected (there
 * is no valid state to plan from). A goal queued before the first state waits for it.
 *
 * Planning (goal acceptance over cycles): the checks that need a prediction (joint goals:
 * the torque samples and the base rotation; end-effector goals: the whole motion) are
 * spread over cycles, at most plan_steps_per_cycle prediction steps per cycle (a torque
 * sample, a base-rotation RK4 step, or an end-effector RK4 step of 4 law evaluations),
 * so goal acceptance never makes a cycle late. The cycle that takes the goal does the
 * cheap checks (size, limits, reach, base pose) at once and gives the verdict PLANNING;
 * the current mode goes on meanwhile (IDLE, HOLD, or TRACKING the previous motion, from
 * fresh states every cycle). When the prediction is done the goal is accepted or rejected
 * with the same verdicts and numbers as a prediction in one piece (bit for bit). The plan
 * starts from the state measured when planning began; at its end the measured q must be
 * within plan_q_tol_rad of that start, else the plan starts again from the current state
 * (at most SBMS_CONTROLLER_PLAN_RESTARTS_MAX times, then MOVED). The motion then starts
 * where the arm is in the accepting cycle, so the reference has no step (joint goals: the
 * quintic from the q measured then, or the planned one if the path from there would
 * leave a limit; end-effector goals: the line from the end-effector pose measured then,
 * PLAN_FAILED if it cannot be evaluated). The verdict's numbers are those of the plan's
 * start; the two starts differ by at most plan_q_tol_rad per joint. A newer goal replaces a plan in progress;
 * a FAULT abandons it (IN_FAULT). plan_steps_per_cycle = 0 does the whole plan in the
 * cycle that takes the goal; so does lockstep unless plan_lockstep = 1 (no deadline there:
 * the plant waits for the command).
 *
 * Abort: in TRACKING, saturation in abort_saturated_cycles consecutive cycles, or a joint
 * beyond its position limit by more than abort_q_margin_rad, aborts the motion: HOLD
 * with a controlled stop (the set point follows the measured q, so the law only brakes,
 * until every |qd| is below stop_qd_rad_s; then it holds there) and ABORTED latched until
 * a goal is accepted. FAULT (zero torque) would let the joints coast on; braking first is
 * what an IEC 60204-1 stop category 2 does.
 *
 * Base twist: c* uses the measured base twist of the state by default (exact for any
 * momentum); config.assume_zero_momentum uses the twist of zero total momentum instead, as
 * the paper does.
 *
 * Position and speed limits of the measured state (LIMIT_Q, LIMIT_QD) are reported in the
 * flags of that cycle. OVERRUN is set by the caller.
 *
 * Time arithmetic saturates (no signed overflow for any int64 seq or utime).
 */
#ifndef SBMS_APP_CONTROLLER_H
#define SBMS_APP_CONTROLLER_H

#include <stdint.h>

#include "sbms/ctrl.h"
#include "sbms/rac.h"
#include "sbms/task.h"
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
    int lockstep;                   /**< 1: the clock is the accepted states' utime; 0: now_us, monotonic (default) */
    int64_t max_seq_gap;            /**< largest seq step of a plausible next state, >= 1; default 1000 */
    int64_t warp_tolerance_us;      /**< real time: largest |d utime - d rx_utime| between consecutive states (us); default max(no_state_limit, 10 periods) */
    sbms_real goal_tau_margin;      /**< a goal is feasible if its feedforward |tau| <= margin tau_max, in (0, 1]; default 0.8 */
    int goal_samples;               /**< samples of a planned motion for that check, 2..SBMS_CTRL_PLAN_SAMPLES_MAX; default 64 */
    int abort_saturated_cycles;     /**< consecutive saturated TRACKING cycles that abort the motion, >= 1; default 50 ms */
    sbms_real abort_q_margin_rad;   /**< a joint this far beyond its position limit in TRACKING aborts (rad), >= 0; default 0.05 */
    sbms_real stop_qd_rad_s;        /**< an abort brakes until every |qd| is below this (rad/s), > 0; default 0.05 */
    int64_t goal_max_age_us;        /**< a goal with |age_us| above this is stale (us); 0: no check; default 10 s */
    sbms_real state_max_abs;        /**< a state with any |q| (rad), |qd| (rad/s), base twist entry (m/s, rad/s) or base position entry |p_I_b| (m) above this is invalid (NONFINITE_INPUT): it could overflow the dynamics; also the bound of a goal's q and p_I (OUT_OF_RANGE); default 1000 */
    sbms_real goal_base_rot_max_rad; /**< a goal whose motion is predicted to turn the base by more than this is rejected (BASE_ROTATION) (rad), >= 0; 0: no limit (default; the paper's own goal turns table1's base by 24 deg) */
    sbms_real goal_radius_min;      /**< a goal whose path has a smallest ellipsoid radius (eq. 7, J* H*^-1) below this is rejected (SINGULAR) (m/s^2 per N m), >= 0; 0: no check (default) */
    int goal_base_rot_steps;        /**< RK4 steps of the base-rotation prediction of a joint path, 1..1024; default 64 */
    /* end-effector goals (sbms_controller_set_ee_goal; sbms/rac.h) */
    sbms_real ee_wn_rad_s;          /**< task-space bandwidth: Kp = wn^2, Kv = 2 wn (rad/s), > 0; default 10 */
    sbms_real ee_sigma0;            /**< the damping starts below this sigma (sbms/rac.h; m/s^2 per N m), > 0; default 2e-3: table1's, scaled for the model (ee_thresholds_scaled) */
    sbms_real ee_lambda_max;        /**< largest damping (m), >= 0; default 0.05: table1's, scaled */
    sbms_real ee_sigma_min;         /**< a predicted motion whose sigma falls below this is SINGULAR (m/s^2 per N m), >= 0; default 1e-3: table1's, scaled */
    int ee_thresholds_scaled;       /**< 1 (default): ee_sigma0, ee_lambda_max and ee_sigma_min are those of the reference arm (table1) and init scales them for the model (sbms_rac_thresholds_for_model: x (M_ref L_ref)/(M L), x L/L_ref), so an arm of any size and mass is damped and judged SINGULAR at the same relative distance from a singularity; 0: they are the model's, physical, used as given. After init, the controller's config holds the values in effect and 0. */
    sbms_real ee_reach_tol_m;       /**< a predicted end error above this is UNREACHABLE (m), > 0; default 1e-3 */
    sbms_real ee_settle_s;          /**< task tracking goes on this long after the line's end, then HOLD (s), >= 0; default 2 */
    int ee_pred_steps;              /**< RK4 steps of the motion's prediction, 1..SBMS_CONTROLLER_EE_PRED_MAX; default 500 */
    /* goal planning spread over cycles (see "Planning" above) */
    int plan_steps_per_cycle;       /**< prediction steps per cycle while a goal is planned, >= 0; 0: no limit (the whole plan in one cycle); default SBMS_CONTROLLER_PLAN_STEPS_DEFAULT */
    sbms_real plan_q_tol_rad;       /**< a plan stays valid if no |q_j| moved more than this since it started (rad), > 0; default 0.05 */
    int plan_lockstep;              /**< 1: the budget applies in lockstep too; 0 (default): in lockstep, where the plant waits for every command and no deadline exists, the whole plan is done in the cycle of the goal, so simulated motions start when they did */
} sbms_controller_config_t;

/** Default prediction steps per cycle. An end-effector step is 4 law evaluations: on the
 *  host (table1, the node's -O2 build) one prediction of 500 steps took 8.8-9.4 ms in one
 *  cycle, 18 us a step; 15-25 ms in slower builds, up to 50 us a step. 4 steps a cycle are
 *  70-200 us of planning, within 20 % of a 1 kHz period (docs/design-notes.md, "Goal
 *  acceptance over cycles"); the 500-step prediction then takes 126 cycles. */
#define SBMS_CONTROLLER_PLAN_STEPS_DEFAULT 4

/** Tolerance on the norm of a quaternion from outside (an end-effector goal's quat_I, a
 *  state's quat_I_b): |norm - 1| <= this is taken and normalized by the core; beyond it the
 *  goal is rejected (BAD_QUAT) or the state invalid (NONFINITE_INPUT). 1e-6 is 10 float
 *  ulps of 1: a quaternion normalized in float or double and sent as double passes, one
 *  scaled, half-normalized or overflowed does not (firmware/app/README.md, the checks). */
#define SBMS_CONTROLLER_QUAT_NORM_TOL 1e-6

/** Longest and shortest duration of a goal (s, either kind): outside OUT_OF_RANGE (a
 *  duration <= 0 keeps its own verdict). One hour is far beyond any motion of the arm and
 *  keeps the trajectory time and the prediction's step of a rounding size; 1 ms is one
 *  period of the fastest loop, and keeps the quintic's 1/T^3 (1e9) and the accelerations of
 *  goals within state_max_abs finite (a goal of 1e-300 s overflows the plan). */
#define SBMS_CONTROLLER_GOAL_DURATION_MAX_S 3600.0
#define SBMS_CONTROLLER_GOAL_DURATION_MIN_S 1e-3

/** Restarts of a plan whose start q went stale before it is rejected (MOVED). */
#define SBMS_CONTROLLER_PLAN_RESTARTS_MAX 2

/** Largest number of steps of an end-effector motion's prediction. */
#define SBMS_CONTROLLER_EE_PRED_MAX 2048

/** Goal senders whose last seq is remembered (sbms_controller_t.goal_sender); a new
 *  sender beyond them takes the slot of the one heard from least recently. The
 *  authenticated senders (SBMS_GOAL_AUTH_SENDERS_MAX, 16) and the node's --goal at start
 *  (sender 0): with --key no sender is ever evicted. */
#define SBMS_CONTROLLER_GOAL_SENDERS 17
/** The largest goal seq taken: 9e15 (sbms-goal's own bound; below 2^53, exact as a double).
 *  A seq outside [0, this] is MALFORMED. */
#define SBMS_CONTROLLER_GOAL_SEQ_MAX INT64_C(9000000000000000)

/** What sbms_controller_take_state did with a state. */
typedef enum {
    SBMS_CONTROLLER_STATE_ACCEPTED = 0,     /**< fresh and valid: the latest state */
    SBMS_CONTROLLER_STATE_REPEATED = 1,     /**< the seq of the latest message again: nothing new */
    SBMS_CONTROLLER_STATE_INVALID = 2,      /**< plausible but wrong size or non-finite (FAULT) */
    SBMS_CONTROLLER_STATE_OUT_OF_ORDER = 3, /**< seq below the stream's: rejected */
    SBMS_CONTROLLER_STATE_SEQ_JUMP = 4,     /**< seq ahead by more than max_seq_gap: rejected */
    SBMS_CONTROLLER_STATE_TIME_WARP = 5,    /**< utime does not advance as the stream's clock: rejected */
    SBMS_CONTROLLER_STATE_RESYNC = 6,       /**< a candidate stream was adopted with this state (FAULT) */
    SBMS_CONTROLLER_STATE_NONE = 7          /**< no state given */
} sbms_controller_state_result_t;

/** Why a goal was taken or not (sbms_controller_goal_verdict_t.status). */
typedef enum {
    SBMS_CONTROLLER_GOAL_NONE = 0,          /**< no goal yet */
    SBMS_CONTROLLER_GOAL_ACCEPTED = 1,      /**< planned: TRACKING */
    SBMS_CONTROLLER_GOAL_REPEATED = 2,      /**< the seq of the sender's last goal again: acknowledged, not re-planned */
    SBMS_CONTROLLER_GOAL_STALE = 3,         /**< a seq below the sender's last goal's, or too old */
    SBMS_CONTROLLER_GOAL_MALFORMED = 4,     /**< wrong n, non-finite entry, duration not > 0, seq out of range */
    SBMS_CONTROLLER_GOAL_IN_FAULT = 5,      /**< arrived in FAULT: nothing valid to plan from */
    SBMS_CONTROLLER_GOAL_LIMITS = 6,        /**< the path leaves the position range or is too fast (joint) */
    SBMS_CONTROLLER_GOAL_INFEASIBLE = 7,    /**< needs more torque than margin x tau_max (joint, tau, min duration) */
    SBMS_CONTROLLER_GOAL_PLAN_FAILED = 8,   /**< the dynamics failed along the plan */
    SBMS_CONTROLLER_GOAL_BASE_ROTATION = 9, /**< the predicted base rotation exceeds goal_base_rot_max_rad (base_rot_pred_rad) */
    SBMS_CONTROLLER_GOAL_SINGULAR = 10,     /**< the path passes a dynamic singularity: radius below goal_radius_min (radius_min) */
    SBMS_CONTROLLER_GOAL_NONFINITE = 11,    /**< end-effector goal: a NaN or infinite entry */
    SBMS_CONTROLLER_GOAL_ZERO_DURATION = 12,/**< end-effector goal: duration not > 0 */
    SBMS_CONTROLLER_GOAL_UNREACHABLE = 13,  /**< end-effector goal: beyond the arm's reach, or the predicted motion ends away from it */
    SBMS_CONTROLLER_GOAL_NO_BASE_POSE = 14, /**< end-effector goal: the states carry no base pose to plan from */
    SBMS_CONTROLLER_GOAL_BAD_QUAT = 15,     /**< end-effector goal: a quaternion whose norm is not 1 within SBMS_CONTROLLER_QUAT_NORM_TOL */
    SBMS_CONTROLLER_GOAL_PLANNING = 16,     /**< taken and being predicted over the next cycles (not a rejection) */
    SBMS_CONTROLLER_GOAL_MOVED = 17,        /**< the measured q kept moving away from the plan's start (plan_q_tol_rad): rejected after SBMS_CONTROLLER_PLAN_RESTARTS_MAX restarts */
    SBMS_CONTROLLER_GOAL_OUT_OF_RANGE = 18  /**< finite but out of range: a goal q or p_I beyond state_max_abs, or a duration > 0 outside [SBMS_CONTROLLER_GOAL_DURATION_MIN_S, SBMS_CONTROLLER_GOAL_DURATION_MAX_S] */
} sbms_controller_goal_status_t;

/** The verdict on the latest goal. */
typedef struct {
    int64_t seq;                            /**< the goal's seq */
    sbms_controller_goal_status_t status;   /**< what was done with it */
    int joint;                              /**< offending joint (LIMITS, INFEASIBLE), else -1 */
    sbms_real tau_needed_Nm;                /**< INFEASIBLE: peak feedforward |tau| of that joint (N m) */
    sbms_real tau_allowed_Nm;               /**< INFEASIBLE: margin x tau_max of that joint (N m) */
    sbms_real min_duration_s;               /**< INFEASIBLE: shortest duration that would pass (s) */
    sbms_real base_rot_pred_rad;            /**< ACCEPTED, BASE_ROTATION, SINGULAR: base rotation predicted for the whole motion (rad) */
    sbms_real radius_min;                   /**< ACCEPTED, BASE_ROTATION, SINGULAR: smallest ellipsoid radius along the path */
    int64_t count;                          /**< verdicts so far (changes with every verdict) */
} sbms_controller_goal_verdict_t;

/** One measured plant state as the controller sees it. */
typedef struct {
    int64_t seq;                            /**< state sequence number (plant) */
    int64_t utime;                          /**< plant time of the state (us) */
    int64_t rx_utime;                       /**< time it was received, caller's clock (us) */
    int n;                                  /**< number of joints in the message */
    sbms_real q_rad[SBMS_MAX_DOF];          /**< joint angles (rad), (n) */
    sbms_real qd_rad_s[SBMS_MAX_DOF];       /**< joint rates (rad/s), (n) */
    sbms_real base_twist[6];                /**< [v_b (m/s); w_b (rad/s)], base frame */
    int have_base_pose;                     /**< 1 if the next two are the plant's base pose; 0: unknown */
    sbms_real p_I_b[3];                     /**< base CoM, inertial frame (m) */
    sbms_real quat_I_b[4];                  /**< base attitude base -> inertial (w, x, y, z) */
} sbms_controller_meas_t;

/** An end-effector goal in the inertial frame (sbms_controller_set_ee_goal). */
typedef struct {
    int64_t seq;                            /**< goal sequence number (one sequence per sender, shared with joint goals) */
    sbms_real p_I[3];                       /**< end-effector point to reach, inertial frame (m) */
    int have_quat;                          /**< 1: reach quat_I too; 0: position only */
    sbms_real quat_I[4];                    /**< end-effector attitude (w, x, y, z), inertial */
    sbms_real duration_s;                   /**< duration of the line (s), > 0 */
    int rns;                                /**< 1: reaction null space (the base does not turn; redundant arms) */
    int64_t age_us;                         /**< as for joint goals */
    int64_t sender;                         /**< as for joint goals */
} sbms_controller_ee_goal_t;

/** An operator goal. */
typedef struct {
    int64_t seq;                            /**< goal sequence number */
    int n;                                  /**< number of joints */
    sbms_real q_goal_rad[SBMS_MAX_DOF];     /**< goal joint angles (rad), (n) */
    sbms_real duration_s;                   /**< duration of the motion (s), > 0 */
    int64_t age_us;                         /**< how old the goal is on arrival (sender's stamp vs. the receiver's wall clock, us); 0 if unknown */
    int64_t sender;                         /**< who sent it (the message's sender_id; authenticated with --key): seq is per sender */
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
    sbms_real base_rot_pred_rad;            /**< base rotation predicted at acceptance for the whole current motion (rad); 0 before a goal */
    sbms_real base_rot_meas_rad;            /**< measured base rotation since the acceptance (rad); -1 if the base pose is unknown */
    sbms_real radius_min_pred;              /**< smallest ellipsoid radius predicted along the current motion; 0 before a goal */
    int task;                               /**< 1 while an end-effector goal is tracked */
    sbms_real base_rot_pred_now_rad;        /**< end-effector goals: base rotation predicted at acceptance for this instant of the motion (rad); -1 otherwise */
    sbms_real ee_err_m;                     /**< end-effector goals: |p_d - p| (m) */
    sbms_real ee_att_err_rad;               /**< end-effector goals with an attitude: attitude error (rad) */
    sbms_real ee_pos_I[3];                  /**< end-effector goals: measured EE point, inertial (m) */
    sbms_real ee_des_I[3];                  /**< end-effector goals: desired EE point (m) */
    sbms_real sigma;                        /**< end-effector goals: manipulability sigma of the law (sbms/rac.h) */
    int planning;                           /**< 1 while a goal is being planned (after this cycle) */
    int plan_steps;                         /**< prediction steps done in this cycle (<= plan_steps_per_cycle when that is > 0) */
} sbms_controller_output_t;

/** Monotonic diagnostic counters (never reset after init). */
typedef struct {
    int64_t cycles;              /**< calls of sbms_controller_update */
    int64_t states_fresh;        /**< cycles with a fresh state */
    int64_t states_stale;        /**< cycles without a fresh state (STALE_STATE set) */
    int64_t states_repeated;     /**< states offered again (the seq of the latest message) */
    int64_t states_out_of_order; /**< states rejected: seq below the stream's */
    int64_t states_seq_jumps;    /**< states rejected: seq ahead by more than max_seq_gap */
    int64_t states_time_warps;   /**< states rejected: utime not advancing with the stream */
    int64_t states_invalid;      /**< fresh states rejected (size, non-finite) */
    int64_t clock_errors;        /**< receive stamps ahead of now (the state counted as too old) */
    int64_t resyncs;             /**< candidate streams adopted (restarted plant) */
    int64_t goals_received;      /**< calls of sbms_controller_set_goal */
    int64_t goals_accepted;      /**< goals that started a trajectory */
    int64_t goals_rejected;      /**< goals rejected (BAD_GOAL), every reason */
    int64_t goals_repeated;      /**< goals with the seq of their sender's last one (acknowledged) */
    int64_t goals_stale;         /**< goals with a seq below their sender's last one, or too old (rejected) */
    int64_t goals_infeasible;    /**< goals that need more torque than allowed (rejected) */
    int64_t goals_base_rotation; /**< goals rejected for the base rotation their motion causes */
    int64_t goals_singular;      /**< goals rejected for passing a dynamic singularity */
    int64_t ee_goals_received;   /**< calls of sbms_controller_set_ee_goal */
    int64_t ee_goals_accepted;   /**< end-effector goals that started a motion */
    int64_t goals_unreachable;   /**< end-effector goals rejected as unreachable */
    int64_t aborts;              /**< motions aborted (saturation, beyond a limit) */
    int64_t fault_entries;       /**< transitions into FAULT */
    int64_t recoveries;          /**< transitions FAULT -> HOLD */
    int64_t saturated_cycles;    /**< cycles with at least one saturated joint */
    int64_t law_failures;        /**< cycles where sbms_ctrl_step failed */
    int64_t guard_trips;         /**< output-stage guard corrections (should stay 0) */
    int64_t plans_started;       /**< plans started (a goal, or a restart) */
    int64_t plans_replaced;      /**< plans dropped for a newer goal */
    int64_t plans_abandoned;     /**< plans dropped by a FAULT (verdict IN_FAULT) */
    int64_t plans_restarted;     /**< plans started again because q moved beyond plan_q_tol_rad */
    int64_t plan_steps;          /**< prediction steps done, all plans */
} sbms_controller_counters_t;

/** Candidate streams followed at once: stray messages (up to one less than this between
 *  two states of a restarted stream) cannot keep a restarted stream from being adopted. */
#define SBMS_CONTROLLER_CANDIDATES 32

/** A candidate stream: the latest of its rejected messages and how many continued it. */
typedef struct {
    int64_t seq, utime, rx_utime;       /**< its latest message */
    int count;                          /**< consecutive consistent messages */
    int64_t touched;                    /**< cand_clock at its latest message */
} sbms_controller_cand_t;

/** The controller. Caller-owned, fixed size; fields are read-only for the caller. */
typedef struct {
    /* configuration (set by init, then const) */
    const sbms_model_t *model;          /**< prepared model (caller keeps it alive) */
    sbms_ctrl_gains_t gains;            /**< gains and torque limits */
    sbms_controller_config_t config;    /**< supervisor configuration */

    /* supervisor */
    sbms_controller_mode_t mode;        /**< current mode */
    unsigned latched;                   /**< flags kept until cleared (BAD_GOAL) */
    int have_state;                     /**< 1 once a valid state was received (watchdog armed) */
    int have_stream;                    /**< 1 once any state message was taken */
    int64_t last_seq;                   /**< seq of the stream's latest message (used or invalid) */
    int64_t last_utime;                 /**< its utime (us) */
    int64_t last_rx_utime;              /**< its receive time (us) */
    int have_cand;                      /**< 1 while a candidate stream is followed */
    int64_t cand_seq;                   /**< the candidate's latest seq */
    int64_t cand_utime;                 /**< its utime (us) */
    int64_t cand_rx_utime;              /**< its receive time (us) */
    int cand_count;                     /**< consecutive consistent states of the candidate */
    sbms_controller_cand_t cands[SBMS_CONTROLLER_CANDIDATES]; /**< the candidate streams followed (cand_* is the latest's) */
    int ncand;                          /**< of them, in use */
    int64_t cand_clock;                 /**< rejected messages taken (orders the candidates by their last message) */
    int64_t clock_us;                   /**< lockstep: the clock (utime of the latest accepted state) */
    int fresh_pending;                  /**< 1 if a valid state was accepted since the last cycle */
    sbms_controller_state_result_t taken; /**< what the latest take_state since the last cycle did (NONE: none) */
    unsigned pending_flags;             /**< flags of the states taken since the last cycle */
    unsigned pending_danger;            /**< of those, the ones that force FAULT */
    int good_streak;                    /**< consecutive fresh valid states (in FAULT) */
    int sat_streak;                     /**< consecutive saturated TRACKING cycles */
    int braking;                        /**< 1 while an aborted motion brakes (HOLD follows q) */
    int goal_pending;                   /**< 1 if `goal` waits for the next cycle */
    int ngoal_senders;                  /**< senders in goal_sender (their goals' seq is per sender) */
    int64_t goal_sender[SBMS_CONTROLLER_GOAL_SENDERS];      /**< their ids */
    int64_t goal_sender_seq[SBMS_CONTROLLER_GOAL_SENDERS];  /**< seq of the last goal taken (queued) from each */
    int64_t goal_sender_used[SBMS_CONTROLLER_GOAL_SENDERS]; /**< goals_received when each was last heard from (eviction order) */
    sbms_controller_goal_t goal;        /**< the queued goal */
    sbms_controller_goal_verdict_t verdict; /**< the verdict on the latest goal */

    /* reference */
    sbms_traj_t traj;                   /**< the trajectory of TRACKING */
    int64_t traj_t0_us;                 /**< when the trajectory started (us) */
    sbms_real q_hold_rad[SBMS_MAX_DOF]; /**< the set point of HOLD (and IDLE with idle_hold) (rad), (n) */
    int hold_valid;                     /**< 1 once q_hold_rad is set */
    sbms_task_joint_pred_t goal_pred;   /**< what the accepted motion is predicted to do to the base */
    int have_quat_accept;               /**< 1 if quat_accept holds the base attitude at acceptance */
    sbms_real quat_accept[4];           /**< base attitude at the acceptance of the current goal */

    /* latest state (held over cycles without a fresh one) */
    sbms_controller_meas_t meas;        /**< latest valid state */

    /* workspace and counters */
    sbms_dyn_ws_t ws;                   /**< dynamics workspace of the law */
    sbms_task_ws_t task_ws;             /**< workspace of the goal predictions */
    /* end-effector goals */
    int ee_goal_pending;                /**< 1 if ee_goal waits for the next cycle */
    sbms_controller_ee_goal_t ee_goal;  /**< the queued end-effector goal */
    int task_active;                    /**< 1 while TRACKING follows `line` with the resolved-acceleration law */
    sbms_task_line_t line;              /**< the line of the current end-effector motion */
    sbms_rac_gains_t rac_gains;         /**< gains of that motion */
    sbms_real quat_base_ref[4];         /**< the base attitude the reaction null space holds */
    sbms_rac_pred_t ee_pred;            /**< the prediction at acceptance */
    int ee_pred_n;                      /**< steps of that prediction */
    sbms_real ee_pred_dt_s;             /**< its step (s) */
    sbms_real ee_pred_angle[SBMS_CONTROLLER_EE_PRED_MAX + 1]; /**< predicted base rotation at each step */
    sbms_rac_pred_ws_t rac_ws;          /**< workspace of the law and its prediction */
    sbms_rac_out_t rac_out;             /**< intermediates of the last law step */
    sbms_ctrl_out_t law;                /**< intermediates of the last law step */
    /* a goal being planned (over cycles, plan_steps_per_cycle steps each) */
    int plan_phase;                     /**< 0 none, 1 joint torque samples, 2 joint base rotation, 3 end-effector motion */
    int plan_k;                         /**< joint: torque samples done */
    int plan_restarts;                  /**< restarts of this goal's plan */
    int64_t plan_seq;                   /**< the planned goal's seq */
    sbms_real plan_q0_rad[SBMS_MAX_DOF];/**< measured q when the plan started (rad), (n) */
    int plan_have_pose;                 /**< 1 if the next one is the measured base attitude then */
    sbms_real plan_quat0[4];            /**< base attitude when the plan started */
    sbms_traj_t plan_traj;              /**< joint: the planned trajectory */
    sbms_ctrl_plan_t plan_torque;       /**< joint: torque check so far */
    sbms_task_joint_run_t plan_joint_run; /**< joint: base-rotation prediction in progress */
    sbms_task_joint_pred_t plan_joint_pred; /**< its result */
    sbms_task_line_t plan_line;         /**< end effector: the planned line */
    sbms_rac_gains_t plan_rac_gains;    /**< its gains */
    sbms_rac_pred_run_t plan_ee_run;    /**< its prediction in progress (state in rac_ws.y) */
    sbms_rac_pred_t plan_ee_pred;       /**< its result so far */
    sbms_real plan_angle[SBMS_CONTROLLER_EE_PRED_MAX + 1]; /**< its base rotation at each step */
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
 *         must be >= stale_limit >= period), or end-effector thresholds that cannot be
 *         scaled for the model (ee_thresholds_scaled: no link mass or length).
 * Cost: O(n), no allocation (the thresholds' scaling included).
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
 * against the limits and the torque). A later call before that cycle replaces it. A goal
 * with the seq of its sender's last one is acknowledged and not queued again (SBMS_OK,
 * verdict REPEATED); a lower seq than its sender's last is stale (verdict STALE); a seq
 * outside [0, SBMS_CONTROLLER_GOAL_SEQ_MAX] is MALFORMED. Other senders' seqs play no part.
 * @return SBMS_OK if queued or repeated; SBMS_E_ARG for NULL, a stale seq, a duration
 *         not > 0 (MALFORMED), a q_goal beyond state_max_abs or a duration outside
 *         [SBMS_CONTROLLER_GOAL_DURATION_MIN_S, _MAX_S] (OUT_OF_RANGE); SBMS_E_SIZE if goal->n
 *         differs from the model's n; SBMS_E_NONFINITE
 *         for a non-finite entry. Every non-OK return counts the goal as rejected,
 *         latches BAD_GOAL and writes the verdict.
 * Cost: O(n).
 */
sbms_status_t sbms_controller_set_goal(sbms_controller_t *self, const sbms_controller_goal_t *goal);

/**
 * Queues an end-effector goal for the next cycle. There it is planned from the measured
 * state and base pose as a straight line with a quintic time law (slerp for the attitude),
 * and the whole motion is predicted in the model under the resolved-acceleration law
 * (sbms_rac_predict_line); it is rejected, with its reason in the verdict, if the target is
 * beyond reach or the motion ends away from it (UNREACHABLE), sigma falls below
 * ee_sigma_min (SINGULAR), the predicted base rotation exceeds goal_base_rot_max_rad
 * (BASE_ROTATION), the torque exceeds the margin (INFEASIBLE: when sigma stayed above
 * ee_sigma_min or the torque saturated before sigma fell below sigma0, with the joint, its
 * torque and a lower bound of the feasible duration) or a joint its speed limit (LIMITS,
 * with the joint). Accepted, it is tracked with the law for duration + ee_settle_s, then
 * HOLD at the measured q. Same seq rules as sbms_controller_set_goal.
 * @return SBMS_OK if queued or repeated; SBMS_E_ARG for NULL, a stale seq, a duration not
 *         > 0, a quaternion whose norm is not 1 within SBMS_CONTROLLER_QUAT_NORM_TOL, p_I
 *         beyond state_max_abs or a duration outside [SBMS_CONTROLLER_GOAL_DURATION_MIN_S,
 *         _MAX_S];
 *         SBMS_E_NONFINITE for a non-finite entry (each rejection latches BAD_GOAL and
 *         writes the verdict: NONFINITE, ZERO_DURATION, BAD_QUAT, OUT_OF_RANGE, STALE).
 */
sbms_status_t sbms_controller_set_ee_goal(sbms_controller_t *self, const sbms_controller_ee_goal_t *goal);

/**
 * Takes one state message as it arrives: checks that it continues the state stream
 * (seq, utime; see the file comment), then its size and finiteness; keeps it as the
 * latest state if it passes. The next cycle sees the outcome (fresh, flags, FAULT).
 * @return what was done with it (SBMS_CONTROLLER_STATE_NONE for NULL arguments).
 * Cost: O(n), no allocation.
 */
sbms_controller_state_result_t sbms_controller_take_state(sbms_controller_t *self,
                                                          const sbms_controller_meas_t *meas);

/**
 * Runs one control cycle: acquire, supervisor, control law, output (see the file comment).
 * @param[in]  self    the controller
 * @param[in]  meas    a state to take first (sbms_controller_take_state), e.g. the latest
 *                     one the caller has (offering the same one again is harmless), or
 *                     NULL when the states are taken as they arrive
 * @param[in]  now_us  current time on the caller's clock (us)
 * @param[out] out     command and telemetry of this cycle; always fully written for n
 *                     joints (zero torque on any failure)
 * Cost: one law step (sbms_ctrl_step) plus O(n), no allocation. Does nothing if self or
 * out is NULL.
 */
void sbms_controller_update(sbms_controller_t *self, const sbms_controller_meas_t *meas,
                            int64_t now_us, sbms_controller_output_t *out);

/** Returns a static name of a goal status ("accepted", "infeasible", ...; "?" otherwise). */
const char *sbms_controller_goal_status_str(sbms_controller_goal_status_t status);

/** Returns a static name of a mode ("idle", "tracking", "hold", "fault"; "?" otherwise). */
const char *sbms_controller_mode_str(sbms_controller_mode_t mode);

#endif /* SBMS_APP_CONTROLLER_H */
