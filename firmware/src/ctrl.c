/*
 * ctrl.c - computed-torque control (eq. 8) with saturation.
 */
#include "sbms/ctrl.h"
#include "sbms/la.h"
#include "real_math.h"

sbms_status_t sbms_ctrl_gains_default(sbms_ctrl_gains_t *gains, const sbms_model_t *model,
                                      sbms_real wn_rad_s, sbms_real tau_default_Nm)
{
    int j;
    if (gains == 0 || model == 0 || !(wn_rad_s > SBMS_ZERO) || !(tau_default_Nm > SBMS_ZERO)
        || !isfinite(wn_rad_s) || !isfinite(tau_default_Nm) || model->n < 1 || model->n > SBMS_MAX_DOF) {
        return SBMS_E_ARG;
    }
    gains->n = model->n;
    for (j = 0; j < model->n; ++j) {
        gains->kp_1_s2[j] = wn_rad_s * wn_rad_s;
        gains->kv_1_s[j] = SBMS_R(2.0) * wn_rad_s;
        gains->tau_max_Nm[j] = model->joint_limited[j] ? model->joint_tau_max_Nm[j] : tau_default_Nm;
    }
    return SBMS_OK;
}

sbms_status_t sbms_ctrl_gains_check(const sbms_ctrl_gains_t *gains, const sbms_model_t *model)
{
    int j;
    if (gains == 0 || model == 0 || gains->n != model->n || gains->n < 1 || gains->n > SBMS_MAX_DOF) {
        return SBMS_E_ARG;
    }
    for (j = 0; j < gains->n; ++j) {
        if (!isfinite(gains->kp_1_s2[j]) || !isfinite(gains->kv_1_s[j]) || !isfinite(gains->tau_max_Nm[j])
            || gains->kp_1_s2[j] < SBMS_ZERO || gains->kv_1_s[j] < SBMS_ZERO || !(gains->tau_max_Nm[j] > SBMS_ZERO)) {
            return SBMS_E_ARG;
        }
    }
    return SBMS_OK;
}

unsigned sbms_ctrl_saturate(sbms_real tau_Nm[], const sbms_real tau_unsat_Nm[],
                            const sbms_real tau_max_Nm[], int n)
{
    unsigned saturated = 0u;
    int j;
    for (j = 0; j < n; ++j) {
        const sbms_real lim = tau_max_Nm[j];
        sbms_real t = tau_unsat_Nm[j];
        if (t > lim) {
            t = lim;
            saturated |= 1u << j;
        } else if (t < -lim) {
            t = -lim;
            saturated |= 1u << j;
        }
        tau_Nm[j] = t;
    }
    return saturated;
}

/* the safe torque: zero on every joint */
static void zero_torque(sbms_real tau[], int n)
{
    int j;
    for (j = 0; j < n; ++j) {
        tau[j] = SBMS_ZERO;
    }
}

sbms_status_t sbms_ctrl_step(const sbms_model_t *model, const sbms_ctrl_gains_t *gains,
                             const sbms_real q[], const sbms_real qd[], const sbms_real base_twist[6],
                             const sbms_real q_d[], const sbms_real qd_d[], const sbms_real qdd_d[],
                             sbms_dyn_ws_t *ws, sbms_real tau_Nm[], sbms_ctrl_out_t *out)
{
    sbms_ctrl_out_t local;
    sbms_ctrl_out_t *o = (out != 0) ? out : &local;
    sbms_status_t st;
    int n, i, j;

    if (model == 0 || model->n < 1 || model->n > SBMS_MAX_DOF) {
        return SBMS_E_ARG;
    }
    n = model->n;
    o->faults = 0u;
    o->saturated = 0u;
    if (tau_Nm == 0) {
        return SBMS_E_ARG;
    }
    zero_torque(tau_Nm, n);
    if (gains == 0 || gains->n != n || q == 0 || qd == 0 || q_d == 0 || qd_d == 0 || qdd_d == 0 || ws == 0) {
        return SBMS_E_ARG;
    }
    if (!sbms_la_all_finite(q, n) || !sbms_la_all_finite(qd, n) || !sbms_la_all_finite(q_d, n)
        || !sbms_la_all_finite(qd_d, n) || !sbms_la_all_finite(qdd_d, n)
        || (base_twist != 0 && !sbms_la_all_finite(base_twist, 6))) {
        o->faults |= SBMS_FAULT_NONFINITE_INPUT;
        return SBMS_E_NONFINITE;
    }

    /* model terms at the measured state: H*_q and c* (eq. 4) */
    st = sbms_dyn_eval(model, q, qd, base_twist, ws);
    if (st != SBMS_OK) {
        o->faults |= SBMS_FAULT_DYNAMICS;
        return st;
    }

    /* eq. (8): tau = H*_q (qdd_d + Kv (qd_d - qd) + Kp (q_d - q)) + c* */
    for (j = 0; j < n; ++j) {
        o->qdd_cmd[j] = qdd_d[j] + gains->kv_1_s[j] * (qd_d[j] - qd[j]) + gains->kp_1_s2[j] * (q_d[j] - q[j]);
    }
    for (i = 0; i < n; ++i) {
        sbms_real t = ws->bias.cstar[i];
        for (j = 0; j < n; ++j) {
            t += ws->mass.Hstar[i][j] * o->qdd_cmd[j];
        }
        o->tau_unsat_Nm[i] = t;
    }
    for (i = 0; i < 6; ++i) {
        o->base_twist[i] = ws->bias.base_twist[i];
    }
    if (!sbms_la_all_finite(o->tau_unsat_Nm, n)) {
        o->faults |= SBMS_FAULT_NONFINITE_TORQUE;
        return SBMS_E_NONFINITE;
    }

    /* per-joint saturation; the flags tell the supervisor */
    o->saturated = sbms_ctrl_saturate(tau_Nm, o->tau_unsat_Nm, gains->tau_max_Nm, n);

    /* limits of the measured state are reported, not acted on here */
    for (j = 0; j < n; ++j) {
        if (model->joint_limited[j]) {
            if (q[j] < model->joint_q_min_rad[j] || q[j] > model->joint_q_max_rad[j]) {
                o->faults |= SBMS_FAULT_LIMIT_Q;
            }
            if (SBMS_FABS(qd[j]) > model->joint_qd_max_rad_s[j]) {
                o->faults |= SBMS_FAULT_LIMIT_QD;
            }
        }
    }
    return SBMS_OK;
}

sbms_status_t sbms_ctrl_plan_torque_part(const sbms_model_t *model, const sbms_ctrl_gains_t *gains,
                                         const sbms_traj_t *traj, int samples, int k_begin, int k_end,
                                         sbms_dyn_ws_t *ws, sbms_ctrl_plan_t *plan)
{
    sbms_real q_d[SBMS_MAX_DOF], qd_d[SBMS_MAX_DOF], qdd_d[SBMS_MAX_DOF];
    sbms_status_t st;
    int k, i, j, n;

    if (plan == 0) {
        return SBMS_E_ARG;
    }
    if (k_begin == 0) {
        plan->peak_ratio = SBMS_ZERO;
        plan->joint = -1;
        plan->t_peak_s = SBMS_ZERO;
        plan->tau_peak_Nm = SBMS_ZERO;
    }
    if (model == 0 || gains == 0 || traj == 0 || ws == 0 || model->n < 1 || model->n > SBMS_MAX_DOF
        || gains->n != model->n || traj->n != model->n || samples < 2 || samples > SBMS_CTRL_PLAN_SAMPLES_MAX
        || k_begin < 0 || k_end < k_begin || k_end > samples) {
        return SBMS_E_ARG;
    }
    n = model->n;
    for (k = k_begin; k < k_end; ++k) {
        const sbms_real t = traj->duration_s * (sbms_real)k / (sbms_real)(samples - 1);
        st = sbms_traj_eval(traj, t, q_d, qd_d, qdd_d);
        if (st == SBMS_OK) {
            st = sbms_dyn_eval(model, q_d, qd_d, 0, ws);   /* zero total momentum */
        }
        if (st != SBMS_OK) {
            plan->joint = -1;
            return st;
        }
        for (i = 0; i < n; ++i) {
            sbms_real tau = ws->bias.cstar[i], ratio;
            for (j = 0; j < n; ++j) {
                tau += ws->mass.Hstar[i][j] * qdd_d[j];
            }
            if (!isfinite(tau)) {
                plan->joint = -1;
                return SBMS_E_NONFINITE;
            }
            ratio = SBMS_FABS(tau) / gains->tau_max_Nm[i];
            if (ratio > plan->peak_ratio || plan->joint < 0) {
                plan->peak_ratio = ratio;
                plan->joint = i;
                plan->t_peak_s = t;
                plan->tau_peak_Nm = tau;
            }
        }
    }
    return SBMS_OK;
}

sbms_status_t sbms_ctrl_plan_torque(const sbms_model_t *model, const sbms_ctrl_gains_t *gains,
                                    const sbms_traj_t *traj, int samples, sbms_dyn_ws_t *ws,
                                    sbms_ctrl_plan_t *plan)
{
    return sbms_ctrl_plan_torque_part(model, gains, traj, samples, 0, samples, ws, plan);
}
