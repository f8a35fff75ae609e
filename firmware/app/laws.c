/*
 * laws.c - what each mode commands: the references (the quintic of TRACKING, the set point
 * of HOLD, the passive IDLE and FAULT), the laws (eq. 8 through sbms_ctrl_step; the
 * resolved-acceleration law of end-effector goals, sbms_rac_step) and the output stage
 * (the torque only if the law ran, the final guard).
 */
#include "controller_internal.h"

#include <math.h>
#include <string.h>

/* regulation at a fixed q: the reference of HOLD */
void sbms_law_set_point(const sbms_real *q_set, int n, sbms_controller_output_t *out)
{
    sbms_ctl_vec_copy(out->q_des_rad, q_set, n);
    sbms_ctl_vec_zero(out->qd_des_rad_s, n);
    sbms_ctl_vec_zero(out->qdd_des_rad_s2, n);
}


static int ref_idle(sbms_controller_t *self, const sbms_ctl_cycle_t *cy, sbms_controller_output_t *out)
{
    (void)cy;
    if (self->config.idle_hold && self->hold_valid) {
        sbms_law_set_point(self->q_hold_rad, self->model->n, out);
        return 1;
    }
    if (self->have_state) {
        sbms_law_set_point(self->meas.q_rad, self->model->n, out);  /* passive: the reference is where it is */
    }
    return 0;
}

static int ref_motion(sbms_controller_t *self, const sbms_ctl_cycle_t *cy, sbms_controller_output_t *out)
{
    const int n = self->model->n;
    if (self->task_active) {
        sbms_law_set_point(self->meas.q_rad, n, out);  /* no joint reference: the task law runs */
        sbms_ctl_vec_copy(out->qd_des_rad_s, self->meas.qd_rad_s, n);
    } else {
        (void)sbms_traj_eval(&self->traj, sbms_ctl_traj_time_s(self, cy->now_us), out->q_des_rad,
                             out->qd_des_rad_s, out->qdd_des_rad_s2);
    }
    return 1;
}

static int ref_set_point(sbms_controller_t *self, const sbms_ctl_cycle_t *cy, sbms_controller_output_t *out)
{
    (void)cy;
    sbms_law_set_point(self->q_hold_rad, self->model->n, out);
    return 1;
}

static int ref_passive(sbms_controller_t *self, const sbms_ctl_cycle_t *cy, sbms_controller_output_t *out)
{
    (void)cy;
    if (self->have_state) {
        sbms_law_set_point(self->meas.q_rad, self->model->n, out);
    }
    return 0;
}

/* the reference of what the mode commands; 1 if its law runs (its torque goes out) */
static int reference(sbms_controller_t *self, const sbms_ctl_cycle_t *cy, sbms_law_ref_t kind,
                     sbms_controller_output_t *out)
{
    switch (kind) {
    case SBMS_LAW_REF_IDLE: return ref_idle(self, cy, out);
    case SBMS_LAW_REF_MOTION: return ref_motion(self, cy, out);
    case SBMS_LAW_REF_SET_POINT: return ref_set_point(self, cy, out);
    case SBMS_LAW_REF_PASSIVE:
    default: return ref_passive(self, cy, out);
    }
}

/* the base rotation predicted at acceptance for this instant t of an end-effector motion:
 * quadratic through three samples of the prediction (i0, i0 + 1, i0 + 2); TRACKING ends at
 * t = duration + settle (the motion-done row), so 0 <= k < ee_pred_n here, and k = ee_pred_n by
 * rounding gives x = 2: the last sample */
static sbms_real base_rot_pred_now(const sbms_controller_t *self, sbms_real t)
{
    const sbms_real k = t / self->ee_pred_dt_s;
    const int i = (int)k;
    const int i0 = (i + 2 <= self->ee_pred_n) ? i : self->ee_pred_n - 2;
    const sbms_real *a = self->ee_pred_angle + (i0 < 0 ? 0 : i0);
    const sbms_real x = k - (sbms_real)(i0 < 0 ? 0 : i0);
    return (self->ee_pred_n < 2) ? a[0] + x * (a[1] - a[0])
                                 : a[0] * (x - 1) * (x - 2) / 2 - a[1] * x * (x - 2) + a[2] * x * (x - 1) / 2;
}

/* the resolved-acceleration law on the line of an end-effector goal. 1 if it ran. */
static int task_law(sbms_controller_t *self, sbms_ctl_cycle_t *cy, sbms_controller_output_t *out)
{
    const sbms_model_t *m = self->model;
    const int n = m->n;
    const sbms_real *twist = self->config.assume_zero_momentum ? NULL : self->meas.base_twist;
    const sbms_real t = sbms_ctl_traj_time_s(self, cy->now_us);
    sbms_rac_ref_t ref;
    sbms_status_t st = sbms_task_line_eval(&self->line, t, ref.p, ref.quat, ref.xd, ref.xdd);
    sbms_ctl_vec_copy(ref.quat_base, self->quat_base_ref, 4);
    if (st == SBMS_OK) {
        st = sbms_rac_step(m, &self->rac_gains, self->meas.q_rad, self->meas.qd_rad_s, self->meas.p_I_b,
                           self->meas.quat_I_b, twist, &ref, NULL, &self->rac_ws.rac, out->tau_Nm, &self->rac_out);
    }
    cy->flags |= self->rac_out.faults;
    if (st != SBMS_OK) {
        self->counters.law_failures++;
        if (self->rac_out.faults == 0u) {
            cy->flags |= SBMS_FAULT_DYNAMICS;
        }
        return 0;
    }
    out->saturated = self->rac_out.saturated;
    out->task = 1;
    out->ee_err_m = sbms_ctl_norm3(self->rac_out.e);
    out->ee_att_err_rad = sbms_ctl_norm3(self->rac_out.e + 3);
    sbms_ctl_vec_copy(out->ee_pos_I, self->rac_ws.rac.task.p_I_ee, 3);
    sbms_ctl_vec_copy(out->ee_des_I, ref.p, 3);
    out->sigma = self->rac_out.sigma;
    sbms_ctl_vec_copy(out->qdd_des_rad_s2, self->rac_out.qdd_cmd, n);
    out->base_rot_pred_now_rad = base_rot_pred_now(self, t);
    (void)sbms_dyn_zero_momentum_twist(&self->rac_ws.rac.dyn.mass, self->meas.qd_rad_s, out->base_twist_pred);
    return 1;
}

/* eq. (8) on the reference of the mode. 1 if it ran. */
static int joint_law(sbms_controller_t *self, sbms_ctl_cycle_t *cy, sbms_controller_output_t *out)
{
    const sbms_real *twist = self->config.assume_zero_momentum ? NULL : self->meas.base_twist;
    sbms_status_t st = sbms_ctrl_step(self->model, &self->gains, self->meas.q_rad, self->meas.qd_rad_s, twist,
                                      out->q_des_rad, out->qd_des_rad_s, out->qdd_des_rad_s2,
                                      &self->ws, out->tau_Nm, &self->law);
    cy->flags |= self->law.faults;
    if (st != SBMS_OK) {
        self->counters.law_failures++;
        if (self->law.faults == 0u) {
            cy->flags |= SBMS_FAULT_DYNAMICS;     /* e.g. an argument error: still a law failure */
        }
        return 0;
    }
    out->saturated = self->law.saturated;
    (void)sbms_dyn_zero_momentum_twist(&self->ws.mass, self->meas.qd_rad_s, out->base_twist_pred);
    return 1;
}

void sbms_law_run(sbms_controller_t *self, sbms_ctl_cycle_t *cy, sbms_controller_output_t *out)
{
    cy->law_failed = 0;
    cy->run_law = reference(self, cy, sbms_sup_reference(self), out);
    if (cy->run_law) {
        cy->run_law = self->task_active ? task_law(self, cy, out) : joint_law(self, cy, out);
        cy->law_failed = !cy->run_law;
    }
    cy->saturated = out->saturated;
}
