/**
 * @file traj.h
 * @brief Joint-space point-to-point trajectory: a quintic with zero velocity and
 *        acceleration at both ends (the desired motion of the paper's Fig. 8).
 *
 * q_d(t) = q0 + (q1 - q0) s(t/T), s(x) = 10 x^3 - 15 x^4 + 6 x^5 for 0 <= x <= 1;
 * before the start the trajectory rests at q0, after T at q1.
 * Peak speed |q1 - q0| 15/(8T), peak acceleration |q1 - q0| 10/(sqrt(3) T^2).
 */
#ifndef SBMS_TRAJ_H
#define SBMS_TRAJ_H

#include "sbms/model.h"

/** Peak of s'(x) on [0, 1] (at x = 1/2): 15/8. */
#define SBMS_TRAJ_PEAK_SPEED_FACTOR SBMS_R(1.875)
/** Peak of |s''(x)| on [0, 1] (at x = 1/2 -+ sqrt(3)/6): 10/sqrt(3). */
#define SBMS_TRAJ_PEAK_ACCEL_FACTOR SBMS_R(5.773502691896258)

/** A planned quintic joint trajectory. */
typedef struct {
    int n;                                /**< number of joints */
    sbms_real q_start_rad[SBMS_MAX_DOF];  /**< start q0 (rad), (n) */
    sbms_real q_goal_rad[SBMS_MAX_DOF];   /**< goal q1 (rad), (n) */
    sbms_real duration_s;                 /**< T (s), > 0 */
} sbms_traj_t;

/**
 * Plans a quintic from q_start to q_goal in duration_s.
 * @return SBMS_OK; SBMS_E_ARG for NULL or duration not > 0; SBMS_E_SIZE for n out of
 *         range; SBMS_E_NONFINITE for non-finite q or duration (traj is then unchanged).
 * Cost: O(n).
 */
sbms_status_t sbms_traj_plan(sbms_traj_t *traj, int n, const sbms_real q_start_rad[],
                             const sbms_real q_goal_rad[], sbms_real duration_s);

/**
 * Checks a planned trajectory against a model's joint limits, for every limited joint:
 * peak speed within qd_max, and the path may not leave [q_min, q_max] nor move further
 * out of it. A joint that starts inside must have its goal inside (the quintic is
 * monotonic, so the whole path then stays inside). A joint that starts outside (it
 * coasted out, e.g. in FAULT with zero torque) must move monotonically back: its goal
 * lies between the start and the far limit (for q0 > q_max: q_min <= q1 <= q0), so its
 * distance to the range never grows.
 * @param[out] joint  first offending joint, or -1; may be NULL
 * @return SBMS_OK; SBMS_E_ARG for NULL or n mismatch; SBMS_E_MODEL if a limit is exceeded.
 */
sbms_status_t sbms_traj_check_limits(const sbms_traj_t *traj, const sbms_model_t *model, int *joint);

/**
 * Evaluates the desired q, qd, qdd at time t_s since the start (any t; clamped to the ends).
 * @return SBMS_OK; SBMS_E_ARG for NULL; SBMS_E_NONFINITE if t_s is not finite.
 * Cost: O(n).
 */
sbms_status_t sbms_traj_eval(const sbms_traj_t *traj, sbms_real t_s, sbms_real q_rad[],
                             sbms_real qd_rad_s[], sbms_real qdd_rad_s2[]);

#endif /* SBMS_TRAJ_H */
