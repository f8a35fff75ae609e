/**
 * @file ctrl.h
 * @brief The computed-torque law of eq. (8) for the free-floating arm:
 *        tau = H*_q (qdd_d + Kv (qd_d - qd) + Kp (q_d - q)) + c*(q, qd),
 *        with per-joint gains and torque saturation.
 *
 * The step does no I/O and reads no clock. It always writes a torque: on any failure the
 * safe torque (zero) together with fault flags. Saturation is a flag, not an error.
 */
#ifndef SBMS_CTRL_H
#define SBMS_CTRL_H

#include "sbms/dyn.h"
#include "sbms/traj.h"

/** Fault flags (bit set), shared with the app and the LCM messages. */
#define SBMS_FAULT_NONFINITE_INPUT  0x0001  /**< measured state or reference not finite */
#define SBMS_FAULT_DYNAMICS         0x0002  /**< the core's dynamics returned an error */
#define SBMS_FAULT_NONFINITE_TORQUE 0x0004  /**< the law produced a non-finite torque */
#define SBMS_FAULT_STALE_STATE      0x0008  /**< no fresh state this cycle (app) */
#define SBMS_FAULT_NO_STATE         0x0010  /**< no state for longer than the watchdog (app) */
#define SBMS_FAULT_BAD_GOAL         0x0020  /**< a goal was rejected (app) */
#define SBMS_FAULT_LIMIT_Q          0x0040  /**< a joint is outside its position limits */
#define SBMS_FAULT_OVERRUN          0x0080  /**< the last cycle missed its deadline (app) */
#define SBMS_FAULT_SIZE             0x0100  /**< a message with the wrong number of joints (app) */
#define SBMS_FAULT_LIMIT_QD         0x0200  /**< a joint is faster than its speed limit */
#define SBMS_FAULT_STREAM           0x0400  /**< a state was rejected as implausible: seq jump, time warp, receive stamp (app) */
#define SBMS_FAULT_RESYNC           0x0800  /**< a new state stream (a restarted plant) was adopted: FAULT, then HOLD (app) */
#define SBMS_FAULT_ABORTED          0x1000  /**< the motion was aborted (persistent saturation, beyond a limit); latched until a goal is accepted (app) */
#define SBMS_FAULT_BASE_ROTATION    0x2000  /**< a goal was rejected: the base rotation predicted for its motion exceeds the limit; latched until a goal is accepted (app) */
#define SBMS_FAULT_SINGULAR         0x4000  /**< a goal was rejected: its motion passes a dynamic singularity (or is unreachable); latched until a goal is accepted (app) */

/** Largest number of samples sbms_ctrl_plan_torque takes along a motion. */
#define SBMS_CTRL_PLAN_SAMPLES_MAX 1024

/** Per-joint gains and limits of the law. */
typedef struct {
    int n;                                 /**< number of joints */
    sbms_real kp_1_s2[SBMS_MAX_DOF];       /**< position gain Kp (1/s^2), >= 0 */
    sbms_real kv_1_s[SBMS_MAX_DOF];        /**< velocity gain Kv (1/s), >= 0 */
    sbms_real tau_max_Nm[SBMS_MAX_DOF];    /**< torque limit |tau| (N m), > 0 */
} sbms_ctrl_gains_t;

/** Output of one control step beyond the torque itself. */
typedef struct {
    unsigned faults;                       /**< SBMS_FAULT_* flags raised by this step */
    unsigned saturated;                    /**< bit j set when joint j was saturated */
    sbms_real tau_unsat_Nm[SBMS_MAX_DOF];  /**< torque before saturation (N m), (n) */
    sbms_real qdd_cmd[SBMS_MAX_DOF];       /**< commanded acceleration qdd_d + Kv e_d + Kp e (rad/s^2), (n) */
    sbms_real base_twist[6];               /**< base twist used for c* (m/s, rad/s) */
} sbms_ctrl_out_t;

/**
 * Fills gains with critically damped per-joint values for a bandwidth wn_rad_s
 * (Kp = wn^2, Kv = 2 wn) and torque limits from the model (or tau_default_Nm where a
 * joint has no limits).
 * @return SBMS_OK; SBMS_E_ARG for NULL, wn not > 0 or tau_default not > 0.
 */
sbms_status_t sbms_ctrl_gains_default(sbms_ctrl_gains_t *gains, const sbms_model_t *model,
                                      sbms_real wn_rad_s, sbms_real tau_default_Nm);

/**
 * Checks gains: n matches, Kp, Kv finite and >= 0, tau_max finite and > 0.
 * @return SBMS_OK; SBMS_E_ARG otherwise.
 */
sbms_status_t sbms_ctrl_gains_check(const sbms_ctrl_gains_t *gains, const sbms_model_t *model);

/**
 * One computed-torque step (eq. 8).
 *
 * @param[in]  q, qd           measured joint state (rad, rad/s), (n)
 * @param[in]  base_twist      measured base twist [v0; w0] (base frame) for c*, or NULL to
 *                             assume zero total momentum as the paper does
 * @param[in]  q_d, qd_d, qdd_d reference from the trajectory, (n)
 * @param[in,out] ws           workspace (kinematics, mass matrices, bias are left in it)
 * @param[out] tau_Nm          torque command (n): always written, finite, |tau_j| <= tau_max_j
 * @param[out] out             flags and intermediates; may be NULL
 * @return SBMS_OK when tau is the law's (possibly saturated) torque; SBMS_E_ARG for NULL
 *         arguments (tau written if tau_Nm is not NULL) or mismatched sizes; otherwise the
 *         failing status, with tau = 0 and the fault flags set.
 * Cost: one sbms_dyn_eval plus n^2, no allocation.
 */
sbms_status_t sbms_ctrl_step(const sbms_model_t *model, const sbms_ctrl_gains_t *gains,
                             const sbms_real q[], const sbms_real qd[], const sbms_real base_twist[6],
                             const sbms_real q_d[], const sbms_real qd_d[], const sbms_real qdd_d[],
                             sbms_dyn_ws_t *ws, sbms_real tau_Nm[], sbms_ctrl_out_t *out);

/**
 * Per-joint torque saturation shared by the joint-space and task-space laws:
 * tau_j = min(max(tau_unsat_j, -tau_max_j), tau_max_j).
 * @param[out] tau_Nm        saturated torque (N m), (n); may not alias tau_unsat_Nm
 * @param[in]  tau_unsat_Nm  finite torque before saturation (N m), (n)
 * @param[in]  tau_max_Nm    limits (N m), (n), each > 0
 * @param[in]  n             number of joints, 1..SBMS_MAX_DOF (not checked: the callers have)
 * @return the saturation flags: bit j set iff joint j was clipped.
 * Cost: O(n), no allocation.
 */
unsigned sbms_ctrl_saturate(sbms_real tau_Nm[], const sbms_real tau_unsat_Nm[],
                            const sbms_real tau_max_Nm[], int n);

/** The feedforward torque a planned motion needs (sbms_ctrl_plan_torque). */
typedef struct {
    sbms_real peak_ratio;                  /**< max over joints and samples of |tau_ff_j| / tau_max_j */
    int joint;                             /**< joint of that peak (-1 if none) */
    sbms_real t_peak_s;                    /**< trajectory time of the peak (s) */
    sbms_real tau_peak_Nm;                 /**< signed feedforward torque of that joint there (N m) */
} sbms_ctrl_plan_t;

/**
 * The torque that following a planned rest-to-rest quintic needs without any error:
 * tau_ff(t) = H*_q(q_d) qdd_d + c*(q_d, qd_d) with the base twist of zero total momentum,
 * at `samples` evenly spaced times from 0 to T (both included), against gains->tau_max.
 *
 * Why the ratio is enough to choose a duration: with zero momentum the base twist is
 * linear in qd, so c* is quadratic in qd; qd_d scales as 1/T and qdd_d as 1/T^2 along the
 * same path, so tau_ff(t; T) = tau_ff(t/T; 1) / T^2 exactly. A motion whose peak ratio is
 * r at duration T has ratio m at duration T sqrt(r / m).
 *
 * @param[in]  samples  2 .. SBMS_CTRL_PLAN_SAMPLES_MAX
 * @param[in,out] ws    workspace (overwritten)
 * @return SBMS_OK; SBMS_E_ARG for NULL, n mismatch or samples out of range; the dynamics'
 *         status if an evaluation failed (plan->joint is then -1).
 * Cost: samples x (one sbms_dyn_eval + n^2), no allocation.
 */
sbms_status_t sbms_ctrl_plan_torque(const sbms_model_t *model, const sbms_ctrl_gains_t *gains,
                                    const sbms_traj_t *traj, int samples, sbms_dyn_ws_t *ws,
                                    sbms_ctrl_plan_t *plan);

/**
 * The samples k_begin .. k_end - 1 of sbms_ctrl_plan_torque (same times, same numbers), so
 * that the check can be spread over calls: k_begin = 0 clears plan, later calls go on
 * from where the previous one stopped (0 <= k_begin <= k_end <= samples).
 * @return as sbms_ctrl_plan_torque; SBMS_E_ARG also for a range out of order.
 * Cost: (k_end - k_begin) x (one sbms_dyn_eval + n^2), no allocation.
 */
sbms_status_t sbms_ctrl_plan_torque_part(const sbms_model_t *model, const sbms_ctrl_gains_t *gains,
                                         const sbms_traj_t *traj, int samples, int k_begin, int k_end,
                                         sbms_dyn_ws_t *ws, sbms_ctrl_plan_t *plan);

#endif /* SBMS_CTRL_H */
