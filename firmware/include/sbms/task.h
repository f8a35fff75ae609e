/**
 * @file task.h
 * @brief Task space of the free-floating arm in the inertial frame: the end-effector pose
 *        from the base pose and q, the generalized Jacobian in the inertial frame, the
 *        velocity-product term J*' qd of the task acceleration (closed form, by a
 *        recursion), the base rotation a joint path causes (eq. 3), and a straight-line
 *        end-effector path with a quintic time law (slerp for the orientation).
 *
 * Frames: the base pose is (p_I_b, quat_I_b): the base CoM in the inertial frame and the
 * attitude base -> inertial as a unit quaternion (w, x, y, z), as the plant reports it.
 * Task vectors are [linear (3); angular (3)] in the inertial frame. The end-effector frame
 * is the last link's frame placed at the end-effector point.
 *
 * Velocity-product term (docs/design-notes.md, "Task space"): with q'' = 0 the base
 * accelerates as the base rows of the free-floating equations require,
 * a_b = -M_bb^-1 b_b (sbms_dyn_base_accel), and the end-effector acceleration that then
 * results is exactly the term b of x'' = J* q'' + b. A forward recursion of absolute
 * angular velocity and acceleration and of point accelerations over the chain computes it
 * in O(n). At zero total momentum (the paper's case, base_twist NULL in sbms_dyn_bias)
 * b = (d/dt J*_I) qd; for another base twist it is the same velocity term for that twist.
 */
#ifndef SBMS_TASK_H
#define SBMS_TASK_H

#include "sbms/jac.h"
#include "sbms/manip.h"
#include "sbms/traj.h"

/** Inertial-frame task quantities of one state (written by sbms_task_eval). */
typedef struct {
    int n;                                 /**< number of joints */
    sbms_real R_I_b[9];                    /**< base attitude base -> inertial, row-major */
    sbms_real p_I_b[3];                    /**< base CoM, inertial frame (m) */
    sbms_real p_I_ee[3];                   /**< end-effector point, inertial frame (m) */
    sbms_real R_I_ee[9];                   /**< end-effector attitude ee -> inertial, row-major */
    sbms_real quat_I_ee[4];                /**< the same as a unit quaternion (w, x, y, z), w >= 0 */
    sbms_real Jstar_I[6][SBMS_MAX_DOF];    /**< generalized Jacobian in the inertial frame, blkdiag(R, R) J*, (6 x n) */
    sbms_real v_I_ee[6];                   /**< end-effector twist [v; w] for the bias's base twist, inertial (m/s, rad/s) */
    sbms_real base_accel_0[6];             /**< base quasi-acceleration at qdd = 0, base frame (sbms_dyn_base_accel) */
    sbms_real xdd_bias_I[6];               /**< velocity-product term b of x'' = J* qdd + b, inertial (m/s^2, rad/s^2) */
} sbms_task_t;

/**
 * Rotation matrix (row-major) of a quaternion (w, x, y, z); the quaternion is normalized.
 * @return SBMS_OK; SBMS_E_ARG for NULL or a quaternion of norm < 1e-6; SBMS_E_NONFINITE.
 */
sbms_status_t sbms_task_quat_to_rot(const sbms_real quat[4], sbms_real R[9]);

/**
 * Unit quaternion (w, x, y, z), w >= 0, of a rotation matrix (Shepperd's method).
 * @return SBMS_OK; SBMS_E_ARG for NULL; SBMS_E_NONFINITE.
 */
sbms_status_t sbms_task_rot_to_quat(const sbms_real R[9], sbms_real quat[4]);

/**
 * Rotation vector (axis times angle, angle in [0, pi]) of the unit quaternion qa qb^-1:
 * the rotation that takes attitude qb to qa, in the frame both are expressed in.
 * Uses atan2, so it is accurate for small and large angles.
 * @return SBMS_OK; SBMS_E_ARG for NULL; SBMS_E_NONFINITE.
 */
sbms_status_t sbms_task_quat_error(const sbms_real qa[4], const sbms_real qb[4], sbms_real rotvec[3]);

/**
 * Inertial end-effector pose, J*_I and the velocity-product term for one state.
 *
 * @param[in] kin, mass, bias  from sbms_dyn_eval (bias for the base twist in use: NULL
 *                             there for zero total momentum)
 * @param[in] jac              from sbms_jac_ee for the same kin and mass
 * @param[in] qd               joint rates the bias was computed for (rad/s), (n)
 * @param[in] p_I_b            base CoM in the inertial frame (m), or NULL for the origin
 * @param[in] quat_I_b         base attitude (w, x, y, z), or NULL for the identity
 * @param[out] task            the results
 * @return SBMS_OK; SBMS_E_ARG for NULL or mismatched sizes or a zero quaternion;
 *         SBMS_E_NONFINITE for non-finite input.
 * Cost: O(n): about 80 n flops beyond one sbms_dyn_base_accel; no allocation.
 */
sbms_status_t sbms_task_eval(const sbms_kin_t *kin, const sbms_mass_t *mass,
                             const sbms_bias_t *bias, const sbms_jac_t *jac,
                             const sbms_real qd[], const sbms_real p_I_b[3],
                             const sbms_real quat_I_b[4], sbms_task_t *task);

/**
 * Base angular velocity per unit joint rate at zero total momentum, base frame:
 * w0 = J_bw qd with J_bw the angular rows of -M_bb^-1 [J_Tb; H_bq] (eq. 3).
 * @param[out] Jbw  (3 x SBMS_MAX_DOF), columns 0..n-1 written
 * @return SBMS_OK; SBMS_E_ARG for NULL or a bad size.
 * Cost: O(n).
 */
sbms_status_t sbms_task_base_rate_jacobian(const sbms_mass_t *mass, sbms_real Jbw[3][SBMS_MAX_DOF]);

/** Workspace of the path predictions (caller-owned). */
typedef struct {
    sbms_dyn_ws_t dyn;
    sbms_jac_t jac;
    sbms_ellipsoid_t ell;
} sbms_task_ws_t;

/** What a joint path does to the base (sbms_task_predict_joint_path). */
typedef struct {
    sbms_real quat_b1_b0[4];     /**< base attitude at the end relative to the start, base-start frame (w, x, y, z) */
    sbms_real angle_rad;         /**< its rotation angle (rad), >= 0 */
    sbms_real radius_min;        /**< smallest ellipsoid radius (J* H*^-1, eq. 7) at the samples (m/s^2 per N m) */
    sbms_real s_radius_min;      /**< path parameter (0..1) of that sample */
} sbms_task_joint_pred_t;

/**
 * Base rotation caused by moving the joints along the straight joint-space path of a
 * quintic plan from rest to rest at zero total momentum. The base angular velocity is
 * w0 = J_bw(q) qd (eq. 3), so with q = q0 + s (q1 - q0) the attitude obeys
 * dquat/ds = 1/2 quat (0, J_bw(q(s)) (q1 - q0)): it depends only on the path, not on the
 * time law or the duration. Integrated by RK4 in s with `steps` steps; the smallest
 * ellipsoid radius is taken at the steps' ends.
 * @param[in] steps  1 .. SBMS_CTRL_PLAN_SAMPLES_MAX (1024)
 * @return SBMS_OK; SBMS_E_ARG for NULL, n mismatch or steps out of range; a status of
 *         the dynamics.
 * Cost: steps x (3 kinematics + mass evaluations + 1 ellipsoid).
 */
sbms_status_t sbms_task_predict_joint_path(const sbms_model_t *model, const sbms_traj_t *traj,
                                           int steps, sbms_task_ws_t *ws,
                                           sbms_task_joint_pred_t *pred);

/** A base-rotation prediction in progress (sbms_task_predict_joint_begin / _advance);
 *  the caller keeps model and traj alive and unchanged until it is done. */
typedef struct {
    const sbms_model_t *model;   /**< the model */
    const sbms_traj_t *traj;     /**< the joint path */
    sbms_real quat[4];           /**< base attitude at step i relative to the start */
    sbms_real w1[3];             /**< path rate of the base at step i */
    sbms_real h;                 /**< step in s */
    int steps;                   /**< RK4 steps of the whole prediction */
    int i;                       /**< next step: -1 (the start), 0..steps-1 */
    int done;                    /**< 1 once the last step is done (pred complete) */
} sbms_task_joint_run_t;

/**
 * Starts sbms_task_predict_joint_path without doing any of its work.
 * @return SBMS_OK; SBMS_E_ARG for NULL, n mismatch or steps out of range.
 * Cost: O(1).
 */
sbms_status_t sbms_task_predict_joint_begin(sbms_task_joint_run_t *run, const sbms_model_t *model,
                                            const sbms_traj_t *traj, int steps);

/**
 * Does at most max_steps steps of a started prediction: the first call's first step
 * evaluates the start of the path (1 path rate + 1 ellipsoid), each later one an RK4 step
 * (2 path rates + 1 ellipsoid). run->done is 1 when the prediction is complete (steps + 1
 * steps in all); the numbers are bit for bit those of sbms_task_predict_joint_path.
 * @return SBMS_OK; SBMS_E_ARG for NULL, a run not begun or max_steps < 1; a status of the
 *         dynamics.
 * Cost: at most max_steps x (2 kinematics + mass evaluations + 1 ellipsoid).
 */
sbms_status_t sbms_task_predict_joint_advance(sbms_task_joint_run_t *run, sbms_task_ws_t *ws,
                                              sbms_task_joint_pred_t *pred, int max_steps);

/** Quintic time law s(x) = 10 x^3 - 15 x^4 + 6 x^5 and its derivatives for t in [0, T]. */
sbms_status_t sbms_task_quintic(sbms_real t_s, sbms_real duration_s, sbms_real *s,
                                sbms_real *sd, sbms_real *sdd);

/** A straight-line end-effector path with a quintic time law (inertial frame). */
typedef struct {
    sbms_real p0[3], p1[3];       /**< start and goal points (m) */
    sbms_real quat0[4], quat1[4]; /**< start and goal attitudes (w, x, y, z), unit, same hemisphere */
    sbms_real axis[3];            /**< unit axis of quat1 quat0^-1 (inertial), zero if no turn */
    sbms_real angle_rad;          /**< its angle in [0, pi] */
    sbms_real duration_s;         /**< T (s), > 0 */
} sbms_task_line_t;

/**
 * Plans a line from (p0, quat0) to (p1, quat1) in duration_s; quat1 may be NULL for a
 * position-only goal (the attitude is then held at quat0 in the reference).
 * @return SBMS_OK; SBMS_E_ARG for NULL, a zero quaternion or duration not > 0;
 *         SBMS_E_NONFINITE for non-finite input.
 */
sbms_status_t sbms_task_line_plan(sbms_task_line_t *line, const sbms_real p0[3],
                                  const sbms_real quat0[4], const sbms_real p1[3],
                                  const sbms_real quat1[4], sbms_real duration_s);

/**
 * Desired pose, twist and acceleration of a line at time t (clamped to [0, T]):
 * position p0 + (p1 - p0) s, attitude slerp exp(s angle axis) quat0, angular velocity
 * angle sd axis, angular acceleration angle sdd axis (inertial frame).
 * @param[out] p, quat, xd (6), xdd (6); any may be NULL
 * @return SBMS_OK; SBMS_E_ARG for NULL line; SBMS_E_NONFINITE for non-finite t.
 */
sbms_status_t sbms_task_line_eval(const sbms_task_line_t *line, sbms_real t_s, sbms_real p[3],
                                  sbms_real quat[4], sbms_real xd[6], sbms_real xdd[6]);

#endif /* SBMS_TASK_H */
