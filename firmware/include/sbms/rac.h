/**
 * @file rac.h
 * @brief Resolved-acceleration (task-space computed-torque) control of the free-floating
 *        arm in the inertial frame, with damped least squares near dynamic singularities,
 *        a null-space term, the reaction-null-space mode, and the prediction of a whole
 *        end-effector motion in the controller's model.
 *
 * Law (docs/design-notes.md, "Task space"):
 *   a      = xdd_d + Kv (xd_d - xd) + Kp e - b          (b: sbms_task_t.xdd_bias_I)
 *   qdd_c  = A^T (A A^T + lambda^2 E)^-1 (a - A qdd_0) + qdd_0
 *   tau    = H*_q qdd_c + c*
 * with A = J*_I (6 rows, or its 3 linear rows for a position-only task), the pose error
 * e = [p_d - p; rotvec(quat_d quat^-1)] (no Euler angles), qdd_0 = -kv_null qd unless the
 * caller gives one. The second term is qdd_0 projected on the null space of A (exactly
 * N qdd_0 with N = E - A^+ A when lambda = 0), so it does not disturb the task.
 *
 * Damping: sigma, the smallest singular value of A H*_q^-1 (for a position-only task the
 * smallest radius of the dynamic-manipulability ellipsoid, eq. 7; in general the
 * Yoshikawa-type measure of J* H*^-1 over the task rows), sets
 *   lambda^2 = lambda_max^2 (1 - (sigma / sigma_0)^2) for sigma < sigma_0, else 0,
 * so the inverse is exact away from singularities and bounded at them. sigma0 and
 * lambda_max are physical: sbms_rac_thresholds_for_model gives them for a model's size and
 * mass (below).
 *
 * Reaction null space (SBMS_RAC_RNS, Nenchev-Yoshida): the rows of the base angular
 * acceleration A2 qdd = R J_bw qdd + R dw0_bias with the reference
 * dw_d = Kp_b rotvec(quat_b,ref quat_b^-1) - Kv_b w_b (inertial) are met in the null space
 * of the task (task priority): qdd = x1 + B^T (B B^T + lambda2^2 E)^-1 (dw_d - R dw0_bias
 * - A2 x1), B = A2 N1, N1 = E - A1^T G1^-1 A1, x1 the task solution above. The joint motion
 * then exchanges no angular momentum with the base: the base does not turn while the end
 * effector follows its path. lambda2 grows when B's smallest singular value falls below
 * 1 % of its largest (an algorithmic singularity of the stack): there the base turns a
 * little, the task stays exact. Needs n >= rows (n >= 9 with orientation, n >= 6 position
 * only).
 */
#ifndef SBMS_RAC_H
#define SBMS_RAC_H

#include <stdint.h>

#include "sbms/task.h"

/** Mode bits of the law. */
#define SBMS_RAC_POSITION_ONLY 0x1u  /**< the task is the position only (3 rows) */
#define SBMS_RAC_RNS           0x2u  /**< reaction null space: also hold the base attitude */

/** Largest number of stacked rows (6 task + 3 base). */
#define SBMS_RAC_ROWS_MAX 9

/** Gains and limits of the law. */
typedef struct {
    int n;                                 /**< number of joints */
    unsigned mode;                         /**< SBMS_RAC_* bits */
    sbms_real kp_1_s2[6];                  /**< task position gains [linear; angular] (1/s^2), >= 0 */
    sbms_real kv_1_s[6];                   /**< task velocity gains (1/s), >= 0 */
    sbms_real kv_null_1_s;                 /**< joint damping of the null-space motion (1/s), >= 0 */
    sbms_real kp_base_1_s2;                /**< RNS: base attitude gain (1/s^2), >= 0 */
    sbms_real kv_base_1_s;                 /**< RNS: base rate gain (1/s), >= 0 */
    sbms_real sigma0;                      /**< damping starts below this sigma (m/s^2 per N m), > 0; physical: for lengths x s and masses x mu the same law needs sigma0 / (mu s) (sbms_rac_thresholds_for_model) */
    sbms_real lambda_max;                  /**< largest damping (units of J*: m), >= 0; x s for lengths x s */
    sbms_real tau_max_Nm[SBMS_MAX_DOF];    /**< torque limit |tau| (N m), > 0 */
} sbms_rac_gains_t;

/**
 * Thresholds of the damping and of the singularity check, for an arm of any size.
 *
 * sigma (m/s^2 per N m = 1/(kg m)) of an arm whose lengths are x s and masses x mu is
 * sigma / (mu s) at the same q; the damping lambda (units of J*'s linear rows, m) is x s.
 * The law is the same (the same sigma / sigma0, lambda / L and qdd) when sigma0 and
 * sigma_min scale as 1 / (M L) and lambda_max as L, with
 *   M  the mass of the links (the base excluded: the arm's own inertia sets H*_q; a heavier
 *      base only moves H*_q towards the fixed-base matrix of the same links),
 *   L  the arm's reach, the sum of |a_i| + |b_i| of the links (the base's b_0 excluded).
 * The dimensionless thresholds sigma0 M L, sigma_min M L and lambda_max / L are those of the
 * reference arm, table1 (M_ref = 60 kg, L_ref = 6 m): 2e-3 x 360 = 0.72, 1e-3 x 360 = 0.36
 * and 0.05 / 6 = 1/120. The thresholds for a model are the reference ones times
 * (M_ref L_ref) / (M L) and L / L_ref: exactly the reference values for table1 (ratios 1).
 *
 * Pose task: the angular rows of J* (rad/s per rad/s) are not lengths; the law adds them to
 * the linear rows as if 1 rad were 1 m, so its angular rows of A H*^-1 scale as 1/(mu s^2),
 * not 1/(mu s). The scaling above is exact for the position task and for the linear rows;
 * for the pose task it would be exact only with the angular rows weighted by the length
 * L / L_ref (1 rad counted as L / L_ref m: a turn of the end effector weighted as the
 * displacement it gives at the arm's scale), which the law does not apply (it would be a
 * per-cycle cost in the core). On table1 the weight is 1.
 */
#define SBMS_RAC_REF_MASS_KG SBMS_R(60.0)     /**< M of the reference arm, table1 (kg) */
#define SBMS_RAC_REF_LENGTH_M SBMS_R(6.0)     /**< L of the reference arm, table1 (m) */
#define SBMS_RAC_SIGMA0_REF SBMS_R(2e-3)      /**< default sigma0 of the reference arm (m/s^2 per N m) */
#define SBMS_RAC_LAMBDA_MAX_REF SBMS_R(0.05)  /**< default lambda_max of the reference arm (m) */
#define SBMS_RAC_SIGMA_MIN_REF SBMS_R(1e-3)   /**< default singularity floor of the reference arm (m/s^2 per N m) */

/** The damping thresholds and the singularity floor (physical units). */
typedef struct {
    sbms_real sigma0;        /**< damping starts below this sigma (m/s^2 per N m), > 0 */
    sbms_real lambda_max;    /**< largest damping (m), >= 0 */
    sbms_real sigma_min;     /**< a predicted motion whose sigma falls below this is singular (m/s^2 per N m), >= 0 */
} sbms_rac_thresholds_t;

/**
 * The characteristic mass and length of a model: M = sum of the link masses, L = sum of
 * |a_i| + |b_i| over the links (i = 1..n).
 * @return SBMS_OK; SBMS_E_ARG for NULL, a bad n, or M or L not positive and finite.
 * Cost: O(n), once per model (never per control cycle).
 */
sbms_status_t sbms_rac_model_scale(const sbms_model_t *model, sbms_real *mass_kg, sbms_real *length_m);

/**
 * The thresholds for a model: those of the reference arm (ref; NULL: the defaults
 * SBMS_RAC_*_REF) scaled by (M_ref L_ref) / (M L) (sigma0, sigma_min) and L / L_ref
 * (lambda_max), M and L from sbms_rac_model_scale. For table1 the result is ref exactly.
 * @return SBMS_OK; SBMS_E_ARG for NULL model or out, bad ref values (sigma0 <= 0,
 *         lambda_max or sigma_min < 0, non-finite), a bad scale or a non-finite result.
 * Cost: O(n).
 */
sbms_status_t sbms_rac_thresholds_for_model(const sbms_model_t *model, const sbms_rac_thresholds_t *ref,
                                            sbms_rac_thresholds_t *out);

/** Desired task motion at one instant (inertial frame). */
typedef struct {
    sbms_real p[3];          /**< end-effector point (m) */
    sbms_real quat[4];       /**< end-effector attitude (w, x, y, z) (ignored for position only) */
    sbms_real xd[6];         /**< twist [v; w] (m/s, rad/s) */
    sbms_real xdd[6];        /**< acceleration (m/s^2, rad/s^2) */
    sbms_real quat_base[4];  /**< RNS: base attitude to hold (w, x, y, z) */
} sbms_rac_ref_t;

/** Workspace of one step (caller-owned). */
typedef struct {
    sbms_dyn_ws_t dyn;
    sbms_jac_t jac;
    sbms_task_t task;
    sbms_real A[SBMS_RAC_ROWS_MAX][SBMS_MAX_DOF];   /**< stacked rows */
    sbms_real b[SBMS_RAC_ROWS_MAX];                 /**< their right-hand side */
    sbms_real G[SBMS_RAC_ROWS_MAX * SBMS_RAC_ROWS_MAX]; /**< A A^T + lambda^2 E, then its factor */
    sbms_real W[6][SBMS_MAX_DOF];                   /**< task rows of A H*^-1, then G1^-1 A1 */
    sbms_real N[SBMS_MAX_DOF][SBMS_MAX_DOF];        /**< RNS: N1 = E - A1^T G1^-1 A1 */
    sbms_real B[3][SBMS_MAX_DOF];                   /**< RNS: base rows projected, A2 N1 */
    sbms_real U[36];                                /**< left singular vectors (scratch) */
} sbms_rac_ws_t;

/** Output of one step beyond the torque. */
typedef struct {
    unsigned faults;                       /**< SBMS_FAULT_* bits (sbms/ctrl.h) */
    unsigned saturated;                    /**< bit j: joint j saturated */
    int rows;                              /**< stacked rows used */
    sbms_real e[6];                        /**< pose error [p_d - p (m); rotvec (rad)] (zero angular part for position only) */
    sbms_real edot[6];                     /**< twist error xd_d - xd */
    sbms_real sigma;                       /**< smallest singular value of A_task H*^-1 (m/s^2 per N m, or rad/s^2 per N m) */
    sbms_real lambda;                      /**< damping used (task) */
    sbms_real lambda_rns;                  /**< damping of the reaction-null-space rows */
    sbms_real base_w_I[3];                 /**< base angular velocity, inertial (rad/s) */
    sbms_real qdd_cmd[SBMS_MAX_DOF];       /**< qdd_c (rad/s^2) */
    sbms_real tau_unsat_Nm[SBMS_MAX_DOF];  /**< torque before saturation (N m) */
} sbms_rac_out_t;

/**
 * Default gains: task Kp = wn^2, Kv = 2 wn on all six rows, kv_null = 2 wn, base gains
 * Kp_b = wn^2, Kv_b = 2 wn, sigma0 and lambda_max as given, torque limits from the model
 * (tau_default_Nm where a joint has none).
 * @return SBMS_OK; SBMS_E_ARG for NULL or non-positive / non-finite numbers.
 */
sbms_status_t sbms_rac_gains_default(sbms_rac_gains_t *gains, const sbms_model_t *model,
                                     unsigned mode, sbms_real wn_rad_s, sbms_real sigma0,
                                     sbms_real lambda_max, sbms_real tau_default_Nm);

/**
 * One step of the law.
 * @param[in] q, qd        measured joint state, (n)
 * @param[in] p_I_b, quat_I_b  measured base pose (NULL: origin, identity)
 * @param[in] base_twist   measured base twist (base frame) or NULL for zero momentum
 * @param[in] ref          desired motion
 * @param[in] qdd0         null-space acceleration (n), or NULL for -kv_null qd
 * @param[out] tau_Nm      always written: the law's (saturated) torque, or zero on failure
 * @param[out] out         may be NULL
 * @return SBMS_OK; SBMS_E_ARG for NULL, mismatched sizes, bad gains or a mode whose rows
 *         exceed n; SBMS_E_NONFINITE for non-finite input or result; a dynamics status.
 * Cost: one sbms_dyn_eval, sbms_dyn_factor, m n^2 for sigma, an m x n SVD, O(m^2 n).
 */
sbms_status_t sbms_rac_step(const sbms_model_t *model, const sbms_rac_gains_t *gains,
                            const sbms_real q[], const sbms_real qd[],
                            const sbms_real p_I_b[3], const sbms_real quat_I_b[4],
                            const sbms_real base_twist[6], const sbms_rac_ref_t *ref,
                            const sbms_real qdd0[], sbms_rac_ws_t *ws,
                            sbms_real tau_Nm[], sbms_rac_out_t *out);

/** What a planned end-effector line will do, predicted in the model (sbms_rac_predict_line). */
typedef struct {
    sbms_real base_angle_end_rad;    /**< base rotation at the end of the motion (rad) */
    sbms_real base_angle_max_rad;    /**< largest base rotation along it (rad) */
    sbms_real quat_I_b_end[4];       /**< predicted base attitude at the end */
    sbms_real sigma_min;             /**< smallest sigma along it */
    sbms_real t_sigma_min_s;         /**< when */
    sbms_real err_max_m;             /**< largest position error along it (m) */
    sbms_real err_end_m;             /**< position error at the end (m) */
    sbms_real tau_peak_ratio;        /**< largest |tau_j| / tau_max_j before saturation */
    sbms_real tau_peak_Nm;           /**< that |tau_j| (N m) */
    int tau_peak_joint;              /**< that j (0-based); -1 if no torque at all */
    sbms_real t_saturated_s;         /**< first time a |tau_j| reached tau_max_j; -1 if never */
    sbms_real tau_ratio_saturated;   /**< the largest |tau_j| / tau_max_j then (0 if never) */
    sbms_real sigma_saturated;       /**< sigma then (1e30 if never): below sigma0 the law was in its damping region (near a singularity) when it ran out of torque */
    sbms_real qd_peak_ratio;         /**< largest |qd_j| / qd_max_j (limited joints) */
    int qd_peak_joint;               /**< that j (0-based); -1 if none */
    sbms_real q_end[SBMS_MAX_DOF];   /**< predicted joint angles at the end */
} sbms_rac_pred_t;

/** Length of the prediction's state: q, qd (n each), base quaternion (4), base position (3). */
#define SBMS_RAC_PRED_NY (2 * SBMS_MAX_DOF + 7)

/** Workspace of the prediction (caller-owned; keeps the stack of the call small). */
typedef struct {
    sbms_rac_ws_t rac;
    sbms_rac_out_t out;                    /**< of the latest law evaluation */
    sbms_real y[SBMS_RAC_PRED_NY];         /**< state at the step start */
    sbms_real yt[SBMS_RAC_PRED_NY];        /**< stage state */
    sbms_real k[4][SBMS_RAC_PRED_NY];      /**< RK4 stages */
    sbms_real tau[SBMS_MAX_DOF];           /**< the law's torque */
    sbms_real qdd[SBMS_MAX_DOF];           /**< the model's response */
    sbms_rac_ref_t ref;                    /**< the reference of the latest evaluation */
    sbms_real R[9], v[3], pv[3];           /**< scratch of the latest evaluation */
    int64_t evals;                         /**< law evaluations by predictions in this workspace (monotonic; a work meter) */
} sbms_rac_pred_ws_t;

/** A prediction in progress (sbms_rac_predict_begin / sbms_rac_predict_advance). Its
 *  state between calls is this struct and ws->y; the caller keeps model, gains and line
 *  alive and unchanged until it is done. */
typedef struct {
    const sbms_model_t *model;             /**< the model */
    const sbms_rac_gains_t *gains;         /**< the law's gains */
    const sbms_task_line_t *line;          /**< the line */
    sbms_real quat0[4];                    /**< base attitude at the start */
    sbms_real quat_base_ref[4];            /**< RNS: base attitude held */
    sbms_real h;                           /**< step (s) */
    int steps;                             /**< RK4 steps of the whole prediction */
    int i;                                 /**< next step, 0..steps */
    sbms_real angle;                       /**< base rotation angle at step i (rad) */
    int done;                              /**< 1 once step `steps` has been recorded */
} sbms_rac_pred_run_t;

/**
 * Predicts a whole motion along `line` (from t = 0 to T + settle_s) by integrating the
 * closed loop of the law in the model at zero total momentum: q'' from the forward
 * dynamics of the law's saturated torque, base attitude and position from the base twist
 * of eq. (3), RK4 with `steps` steps; starting from q, qd and the base pose.
 * @param[in]  ref_base     RNS: base attitude to hold (NULL: quat_I_b)
 * @param[out] angle_path   base rotation angle at each step end (steps + 1 values, the
 *                          first 0), or NULL
 * @return SBMS_OK; SBMS_E_ARG for NULL or bad sizes (steps 1..4096); the step's status.
 * Cost: 4 steps sbms_rac_step + forward dynamics.
 */
sbms_status_t sbms_rac_predict_line(const sbms_model_t *model, const sbms_rac_gains_t *gains,
                                    const sbms_task_line_t *line, sbms_real settle_s,
                                    const sbms_real q[], const sbms_real qd[],
                                    const sbms_real p_I_b[3], const sbms_real quat_I_b[4],
                                    const sbms_real ref_base[4], int steps,
                                    sbms_rac_pred_ws_t *ws, sbms_rac_pred_t *pred,
                                    sbms_real angle_path[]);

/**
 * Starts the prediction of sbms_rac_predict_line without doing any of its work: checks the
 * arguments, sets the start state in ws->y and clears pred. Then sbms_rac_predict_advance
 * does the steps, as many per call as the caller allows.
 * @return SBMS_OK; SBMS_E_ARG as sbms_rac_predict_line (run NULL too).
 * Cost: O(n).
 */
sbms_status_t sbms_rac_predict_begin(sbms_rac_pred_run_t *run, const sbms_model_t *model,
                                     const sbms_rac_gains_t *gains, const sbms_task_line_t *line,
                                     sbms_real settle_s, const sbms_real q[], const sbms_real qd[],
                                     const sbms_real p_I_b[3], const sbms_real quat_I_b[4],
                                     const sbms_real ref_base[4], int steps,
                                     sbms_rac_pred_ws_t *ws, sbms_rac_pred_t *pred);

/**
 * Does at most max_steps steps of a prediction started by sbms_rac_predict_begin. Step i
 * (0..steps) evaluates the law at t_i and records it; steps 0..steps-1 then integrate to
 * t_i+1 (4 law evaluations in all), the last one does not (1 evaluation). run->done is 1
 * once the last step is done; pred is then complete. The numbers are bit for bit those of
 * sbms_rac_predict_line, however the steps are split over calls, as long as nothing else
 * writes ws->y between them (ws->rac may be used by other law steps in between).
 * @param[out] angle_path  as for sbms_rac_predict_line (steps + 1 values), or NULL
 * @param[in]  max_steps   >= 1
 * @return SBMS_OK; SBMS_E_ARG for NULL, a run not begun or max_steps < 1; a step's status
 *         (the run is then unusable), SBMS_E_NONFINITE among them for a non-finite state
 *         (every law evaluation checks the whole state it is given).
 * Cost: at most 4 max_steps law evaluations (sbms_rac_step + forward dynamics).
 */
sbms_status_t sbms_rac_predict_advance(sbms_rac_pred_run_t *run, sbms_rac_pred_ws_t *ws,
                                       sbms_rac_pred_t *pred, sbms_real angle_path[], int max_steps);

#endif /* SBMS_RAC_H */
