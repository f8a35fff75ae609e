/*
 * traj.c - quintic point-to-point joint trajectory.
 */
#include "sbms/traj.h"
#include "sbms/la.h"
#include "real_math.h"

sbms_status_t sbms_traj_plan(sbms_traj_t *traj, int n, const sbms_real q_start_rad[],
                             const sbms_real q_goal_rad[], sbms_real duration_s)
{
    int j;
    if (traj == 0 || q_start_rad == 0 || q_goal_rad == 0) {
        return SBMS_E_ARG;
    }
    if (n < 1 || n > SBMS_MAX_DOF) {
        return SBMS_E_SIZE;
    }
    if (!isfinite(duration_s) || !sbms_la_all_finite(q_start_rad, n) || !sbms_la_all_finite(q_goal_rad, n)) {
        return SBMS_E_NONFINITE;
    }
    if (!(duration_s > SBMS_ZERO)) {
        return SBMS_E_ARG;
    }
    traj->n = n;
    traj->duration_s = duration_s;
    for (j = 0; j < n; ++j) {
        traj->q_start_rad[j] = q_start_rad[j];
        traj->q_goal_rad[j] = q_goal_rad[j];
    }
    return SBMS_OK;
}

sbms_status_t sbms_traj_check_limits(const sbms_traj_t *traj, const sbms_model_t *model, int *joint)
{
    int j;
    if (joint != 0) {
        *joint = -1;
    }
    if (traj == 0 || model == 0 || traj->n != model->n) {
        return SBMS_E_ARG;
    }
    for (j = 0; j < traj->n; ++j) {
        sbms_real peak;
        if (!model->joint_limited[j]) {
            continue;
        }
        const sbms_real q0 = traj->q_start_rad[j], q1 = traj->q_goal_rad[j];
        const sbms_real lo = model->joint_q_min_rad[j], hi = model->joint_q_max_rad[j];
        /* where the goal may be: the range, widened to the start when the start is outside
         * (then the monotonic path only comes back towards the range) */
        const sbms_real goal_lo = (q0 < lo) ? q0 : lo, goal_hi = (q0 > hi) ? q0 : hi;
        peak = SBMS_FABS(q1 - q0) * SBMS_TRAJ_PEAK_SPEED_FACTOR / traj->duration_s;
        if (q1 < goal_lo || q1 > goal_hi || peak > model->joint_qd_max_rad_s[j]) {
            if (joint != 0) {
                *joint = j;
            }
            return SBMS_E_MODEL;
        }
    }
    return SBMS_OK;
}

sbms_status_t sbms_traj_eval(const sbms_traj_t *traj, sbms_real t_s, sbms_real q_rad[],
                             sbms_real qd_rad_s[], sbms_real qdd_rad_s2[])
{
    sbms_real x, ds, dds;
    int j;
    if (traj == 0 || q_rad == 0 || qd_rad_s == 0 || qdd_rad_s2 == 0) {
        return SBMS_E_ARG;
    }
    if (!isfinite(t_s)) {
        return SBMS_E_NONFINITE;
    }
    x = t_s / traj->duration_s;
    if (x <= SBMS_ZERO) {
        x = SBMS_ZERO;
    } else if (x >= SBMS_ONE) {
        x = SBMS_ONE;
    }
    {
        /* s(x) = 10x^3 - 15x^4 + 6x^5 is point-symmetric about (1/2, 1/2): 1 - s(x) = s(1-x).
         * Evaluating the half nearer its end from that end keeps q_d accurate to rounding
         * of the goal (no cancellation of 1 - s in float near the end). */
        const sbms_real u = SBMS_ONE - x;
        const int from_goal = (x > SBMS_HALF);
        const sbms_real y = from_goal ? u : x;
        const sbms_real sy = y * y * y * (SBMS_R(10.0) + y * (SBMS_R(-15.0) + SBMS_R(6.0) * y));
        /* ds/dx = 30x^2(1-x)^2, d2s/dx2 = 60x(1-x)(1-2x) */
        ds = SBMS_R(30.0) * x * x * u * u / traj->duration_s;
        dds = SBMS_R(60.0) * x * u * (SBMS_ONE - SBMS_R(2.0) * x) / (traj->duration_s * traj->duration_s);
        for (j = 0; j < traj->n; ++j) {
            const sbms_real dq = traj->q_goal_rad[j] - traj->q_start_rad[j];
            q_rad[j] = from_goal ? traj->q_goal_rad[j] - dq * sy : traj->q_start_rad[j] + dq * sy;
            qd_rad_s[j] = dq * ds;
            qdd_rad_s2[j] = dq * dds;
        }
    }
    return SBMS_OK;
}
