/*
 * plan.c - planning a goal over cycles: the trajectory or line from the measured state,
 * the predictions (torque samples, base rotation, the end-effector motion under the law)
 * at most plan_steps_per_cycle steps a cycle, the verdict and the start of the motion.
 * See controller.h, "Planning", and docs/design-notes.md, "Goal acceptance over cycles".
 */
#include "controller_internal.h"

#include <math.h>
#include <string.h>

/* plan_steps_per_cycle = 0: no limit */
#define PLAN_UNLIMITED 0x40000000

/* A sphere about the system CoM that the end effector cannot leave at zero momentum:
 * |p_ee - p_G| <= |p_ee - p_j0| + |p_j0 - p_G| <= L + |b_0| + (M - m_0) / M (|b_0| + L),
 * L the sum of the link lengths |a_i| + |b_i| from joint 0 on (p_G fixed in space). */
static sbms_real reach_bound(const sbms_model_t *m)
{
    sbms_real L = SBMS_CTL_ZERO, b0 = sbms_ctl_norm3(m->body_b[0]);
    int i;
    for (i = 1; i <= m->n; ++i) {
        L += sbms_ctl_norm3(m->body_a[i]) + sbms_ctl_norm3(m->body_b[i]);
    }
    return L + b0 + (m->mass_total_kg - m->body_mass[0]) / m->mass_total_kg * (b0 + L);
}

/* the common part of an accepted goal: its motion from now, latches cleared, verdict (the
 * supervisor's table enters TRACKING) */
static void start_motion(sbms_controller_t *self, int64_t now_us, const sbms_task_joint_pred_t *pred)
{
    self->goal_pred = *pred;
    self->have_quat_accept = self->plan_have_pose;
    sbms_ctl_vec_copy(self->quat_accept, self->plan_quat0, 4);
    self->traj_t0_us = now_us;
    self->latched &= ~(unsigned)(SBMS_FAULT_BAD_GOAL | SBMS_FAULT_ABORTED | SBMS_FAULT_BASE_ROTATION
                                 | SBMS_FAULT_SINGULAR);
    self->braking = 0;
    self->sat_streak = 0;
    self->counters.goals_accepted++;
    sbms_ctl_set_verdict(self, self->plan_seq, SBMS_CONTROLLER_GOAL_ACCEPTED, -1);
    self->verdict.base_rot_pred_rad = pred->angle_rad;
    self->verdict.radius_min = pred->radius_min;
}

/* ends a plan with a rejection (the current motion goes on) */
void sbms_plan_reject(sbms_controller_t *self, sbms_controller_goal_status_t why, int joint)
{
    self->plan_phase = SBMS_CTL_PLAN_NONE;
    sbms_ctl_reject_goal(self, self->plan_seq, why, joint);
}

/* the state a plan starts from, and its verdict PLANNING */
static void plan_begin(sbms_controller_t *self, int phase)
{
    self->plan_phase = phase;
    self->plan_k = 0;
    sbms_ctl_vec_copy(self->plan_q0_rad, self->meas.q_rad, self->model->n);
    self->plan_have_pose = self->meas.have_base_pose;
    sbms_ctl_vec_copy(self->plan_quat0, self->meas.quat_I_b, 4);
    self->counters.plans_started++;
    sbms_ctl_set_verdict(self, self->plan_seq, SBMS_CONTROLLER_GOAL_PLANNING, -1);
}

/* starts planning a queued joint goal from the measured q: the trajectory and
 * its limits now (cheap), the torque and the base rotation over the next cycles */
static void start_goal(sbms_controller_t *self)
{
    const sbms_model_t *m = self->model;
    int joint = -1;

    self->goal_pending = 0;
    self->plan_phase = SBMS_CTL_PLAN_NONE;
    self->plan_seq = self->goal.seq;
    if (self->mode == SBMS_CONTROLLER_FAULT) {
        sbms_plan_reject(self, SBMS_CONTROLLER_GOAL_IN_FAULT, -1);   /* nothing valid to plan from */
        return;
    }
    if (sbms_traj_plan(&self->plan_traj, m->n, self->meas.q_rad, self->goal.q_goal_rad,
                       self->goal.duration_s) != SBMS_OK) {
        sbms_plan_reject(self, SBMS_CONTROLLER_GOAL_MALFORMED, -1);
        return;
    }
    if (sbms_traj_check_limits(&self->plan_traj, m, &joint) != SBMS_OK) {
        sbms_plan_reject(self, SBMS_CONTROLLER_GOAL_LIMITS, joint);  /* the current motion goes on */
        return;
    }
    plan_begin(self, SBMS_CTL_PLAN_JOINT_TORQUE);
}

/* a joint plan rejected on its prediction: the flag latched, the verdict with the predicted
 * base rotation and radius; 0 (the goal is not accepted) */
static int reject_on_prediction(sbms_controller_t *self, const sbms_task_joint_pred_t *pred,
                                sbms_controller_goal_status_t why, unsigned flag)
{
    sbms_ctl_reject_goal(self, self->plan_seq, why, -1);
    self->latched |= flag;
    self->verdict.base_rot_pred_rad = pred->angle_rad;
    self->verdict.radius_min = pred->radius_min;
    return 0;
}

/* a joint plan whose prediction is complete: the verdict on the torque was given on the
 * way; here the base rotation and the radius, then TRACKING */
static int finish_goal(sbms_controller_t *self, int64_t now_us)
{
    const sbms_task_joint_pred_t *pred = &self->plan_joint_pred;
    const sbms_model_t *m = self->model;
    int joint = -1;
    self->plan_phase = SBMS_CTL_PLAN_NONE;
    if (self->config.goal_base_rot_max_rad > SBMS_CTL_ZERO && !(pred->angle_rad <= self->config.goal_base_rot_max_rad)) {
        self->counters.goals_base_rotation++;
        return reject_on_prediction(self, pred, SBMS_CONTROLLER_GOAL_BASE_ROTATION, SBMS_FAULT_BASE_ROTATION);
    }
    if (self->config.goal_radius_min > SBMS_CTL_ZERO && !(pred->radius_min >= self->config.goal_radius_min)) {
        self->counters.goals_singular++;
        return reject_on_prediction(self, pred, SBMS_CONTROLLER_GOAL_SINGULAR, SBMS_FAULT_SINGULAR);
    }
    self->task_active = 0;
    /* the quintic from the q measured now, not from the plan's start (up to plan_q_tol_rad
     * away while a motion flies): no step in the reference. Its prediction differs from the
     * planned one by the blend of that offset; if the path from here leaves a limit the
     * planned path (checked) is flown as it was. */
    if (sbms_traj_plan(&self->traj, m->n, self->meas.q_rad, self->plan_traj.q_goal_rad, self->plan_traj.duration_s)
            != SBMS_OK
        || sbms_traj_check_limits(&self->traj, m, &joint) != SBMS_OK) {
        self->traj = self->plan_traj;
    }
    start_motion(self, now_us, pred);
    return 1;
}

/* the kinematics, the end-effector Jacobian and the task quantities at the measured q and
 * base pose (zero joint rates), in the law's workspace */
static sbms_status_t measured_ee_pose(sbms_controller_t *self)
{
    const sbms_real zero[SBMS_MAX_DOF] = {0};
    sbms_rac_ws_t *ws = &self->rac_ws.rac;
    sbms_status_t st = sbms_dyn_eval(self->model, self->meas.q_rad, zero, NULL, &ws->dyn);
    if (st == SBMS_OK) {
        st = sbms_jac_ee(&ws->dyn.kin, &ws->dyn.mass, &ws->jac);
    }
    if (st == SBMS_OK) {
        st = sbms_task_eval(&ws->dyn.kin, &ws->dyn.mass, &ws->dyn.bias, &ws->jac, zero, self->meas.p_I_b,
                            self->meas.quat_I_b, &ws->task);
    }
    return st;
}

/* the start of an end-effector goal's plan: the line from the measured EE pose and the cheap
 * checks now; the prediction of the motion in the model over the next cycles */
static void start_ee_goal(sbms_controller_t *self)
{
    const sbms_model_t *m = self->model;
    const sbms_controller_ee_goal_t *g = &self->ee_goal;
    const int n = m->n;
    sbms_rac_ws_t *ws = &self->rac_ws.rac;
    sbms_rac_gains_t *rg = &self->plan_rac_gains;
    sbms_real pG[3], d[3], r0g[3];
    unsigned mode;
    int j;

    self->ee_goal_pending = 0;
    self->plan_phase = SBMS_CTL_PLAN_NONE;
    self->plan_seq = g->seq;
    if (self->mode == SBMS_CONTROLLER_FAULT) {
        sbms_plan_reject(self, SBMS_CONTROLLER_GOAL_IN_FAULT, -1);
        return;
    }
    if (!self->meas.have_base_pose) {
        sbms_plan_reject(self, SBMS_CONTROLLER_GOAL_NO_BASE_POSE, -1);
        return;
    }
    mode = (g->have_quat ? 0u : SBMS_RAC_POSITION_ONLY) | (g->rns ? SBMS_RAC_RNS : 0u);
    if (sbms_rac_gains_default(rg, m, mode, self->config.ee_wn_rad_s, self->config.ee_sigma0,
                               self->config.ee_lambda_max, (sbms_real)1) != SBMS_OK
        || (g->rns && (g->have_quat ? 9 : 6) > n)) {
        sbms_plan_reject(self, SBMS_CONTROLLER_GOAL_MALFORMED, -1);   /* RNS needs n >= rows */
        return;
    }
    sbms_ctl_vec_copy(rg->tau_max_Nm, self->gains.tau_max_Nm, n);

    /* the measured EE pose (start of the line) and the system CoM */
    if (measured_ee_pose(self) != SBMS_OK) {
        sbms_plan_reject(self, SBMS_CONTROLLER_GOAL_PLAN_FAILED, -1);
        return;
    }
    sbms_ctl_vec_copy(r0g, ws->dyn.mass.r0g, 3);
    for (j = 0; j < 3; ++j) {
        pG[j] = ws->task.p_I_b[j] + ws->task.R_I_b[3 * j] * r0g[0] + ws->task.R_I_b[3 * j + 1] * r0g[1]
                + ws->task.R_I_b[3 * j + 2] * r0g[2];
        d[j] = g->p_I[j] - pG[j];
    }
    if (sbms_ctl_norm3(d) > reach_bound(m)) {
        self->counters.goals_unreachable++;
        sbms_plan_reject(self, SBMS_CONTROLLER_GOAL_UNREACHABLE, -1);
        return;
    }
    if (sbms_task_line_plan(&self->plan_line, ws->task.p_I_ee, ws->task.quat_I_ee, g->p_I,
                            g->have_quat ? g->quat_I : NULL, g->duration_s) != SBMS_OK) {
        sbms_plan_reject(self, SBMS_CONTROLLER_GOAL_MALFORMED, -1);
        return;
    }
    /* the whole motion in the model, as the law will fly it: started here, stepped later */
    if (sbms_rac_predict_begin(&self->plan_ee_run, m, rg, &self->plan_line, self->config.ee_settle_s,
                               self->meas.q_rad, self->meas.qd_rad_s, self->meas.p_I_b,
                               self->meas.quat_I_b, self->meas.quat_I_b, self->config.ee_pred_steps,
                               &self->rac_ws, &self->plan_ee_pred) != SBMS_OK) {
        sbms_plan_reject(self, SBMS_CONTROLLER_GOAL_PLAN_FAILED, -1);
        return;
    }
    plan_begin(self, SBMS_CTL_PLAN_EE);
}

/* the shortest duration an end-effector line rejected for its torque could have (s), a
 * lower bound: the torque along a line scales as 1/T^2 (the quintic's acceleration and the
 * velocity products alike). Flown unsaturated, the peak ratio r gives T sqrt(r / margin).
 * Once saturated the predicted arm leaves the line and its later torques say nothing of the
 * line's; the ratio r_s at the first saturation, at x_s = t_s / T of the quintic, does: the
 * acceleration there is s''(x_s) of its peak s''_max = 10 sqrt(3) / 3 at x0 = 1/2 - sqrt(3)/6,
 * so the line's peak is about r_s s''_max / s''(x_s) (x_s < x0; else r_s). */
static sbms_real ee_min_duration(const sbms_rac_pred_t *p, sbms_real duration_s, sbms_real margin)
{
    const double x0 = 0.5 - sqrt(3.0) / 6.0;
    double r = (double)p->tau_peak_ratio;
    if (p->t_saturated_s >= SBMS_CTL_ZERO) {
        const double x = (double)p->t_saturated_s / (double)duration_s;
        r = (double)p->tau_ratio_saturated;
        if (x > 0.0 && x < x0) {
            r *= (10.0 * sqrt(3.0) / 3.0) / (60.0 * x * (1.0 - x) * (1.0 - 2.0 * x));
        }
    }
    return duration_s * (sbms_real)sqrt(r / (double)margin);
}

/* an end-effector plan whose prediction is complete: verdict, then TRACKING with the
 * task law */
static int finish_ee_goal(sbms_controller_t *self, int64_t now_us)
{
    const sbms_rac_pred_t *p = &self->plan_ee_pred;
    sbms_controller_goal_status_t why = SBMS_CONTROLLER_GOAL_ACCEPTED;
    sbms_task_joint_pred_t pred;
    unsigned flag = 0u;

    const sbms_real margin = self->config.goal_tau_margin;
    /* the torque is the cause when it exceeds the margin and sigma stayed above its floor,
     * or when the torque saturated while the law was still outside its damping region
     * (sigma >= sigma0, away from any singularity): the saturated arm then left the line
     * and may have met a singularity the line does not pass. A line that does pass one
     * enters the damping region before it runs out of torque: SINGULAR. */
    const int torque_first = p->tau_peak_ratio > margin
                             && (!(p->sigma_min < self->config.ee_sigma_min)
                                 || (p->t_saturated_s >= SBMS_CTL_ZERO && p->sigma_saturated >= self->plan_rac_gains.sigma0));
    int joint = -1;

    self->plan_phase = SBMS_CTL_PLAN_NONE;
    if (torque_first) {
        why = SBMS_CONTROLLER_GOAL_INFEASIBLE;
        self->counters.goals_infeasible++;
        joint = p->tau_peak_joint;
    } else if (p->sigma_min < self->config.ee_sigma_min) {
        why = SBMS_CONTROLLER_GOAL_SINGULAR;
        flag = SBMS_FAULT_SINGULAR;
        self->counters.goals_singular++;
    } else if (!(p->err_end_m <= self->config.ee_reach_tol_m)) {
        why = SBMS_CONTROLLER_GOAL_UNREACHABLE;
        self->counters.goals_unreachable++;
    } else if (self->config.goal_base_rot_max_rad > SBMS_CTL_ZERO
               && !(p->base_angle_max_rad <= self->config.goal_base_rot_max_rad)) {
        why = SBMS_CONTROLLER_GOAL_BASE_ROTATION;
        flag = SBMS_FAULT_BASE_ROTATION;
        self->counters.goals_base_rotation++;
    } else if (p->qd_peak_ratio > (sbms_real)1) {
        why = SBMS_CONTROLLER_GOAL_LIMITS;
        joint = p->qd_peak_joint;
    }
    if (why != SBMS_CONTROLLER_GOAL_ACCEPTED) {
        sbms_ctl_reject_goal(self, self->plan_seq, why, joint);
        if (why == SBMS_CONTROLLER_GOAL_INFEASIBLE && joint >= 0) {
            self->verdict.tau_needed_Nm = p->tau_peak_Nm;
            self->verdict.tau_allowed_Nm = margin * self->plan_rac_gains.tau_max_Nm[joint];
            self->verdict.min_duration_s = ee_min_duration(p, self->ee_goal.duration_s, margin);
        }
        self->latched |= flag;
        self->verdict.base_rot_pred_rad = p->base_angle_end_rad;
        self->verdict.radius_min = p->sigma_min;
        return 0;
    }
    /* the line from the end-effector pose measured now, not from the plan's start (the
     * arm may have moved by up to plan_q_tol_rad per joint): no step in the task
     * reference. A pose that cannot be evaluated now (a non-finite base pose) fails the
     * plan rather than start the task law on it. */
    {
        const sbms_controller_ee_goal_t *g = &self->ee_goal;
        if (measured_ee_pose(self) != SBMS_OK
            || sbms_task_line_plan(&self->line, self->rac_ws.rac.task.p_I_ee, self->rac_ws.rac.task.quat_I_ee,
                                   g->p_I, g->have_quat ? g->quat_I : NULL, g->duration_s) != SBMS_OK) {
            sbms_plan_reject(self, SBMS_CONTROLLER_GOAL_PLAN_FAILED, -1);
            return 0;
        }
    }
    self->rac_gains = self->plan_rac_gains;
    sbms_ctl_vec_copy(self->quat_base_ref, self->meas.quat_I_b, 4);
    self->ee_pred = *p;
    self->ee_pred_n = self->config.ee_pred_steps;
    self->ee_pred_dt_s = (self->line.duration_s + self->config.ee_settle_s) / (sbms_real)self->ee_pred_n;
    memcpy(self->ee_pred_angle, self->plan_angle, (size_t)(self->ee_pred_n + 1) * sizeof self->ee_pred_angle[0]);
    memset(&pred, 0, sizeof pred);
    pred.angle_rad = p->base_angle_end_rad;
    pred.radius_min = p->sigma_min;
    self->task_active = 1;
    self->counters.ee_goals_accepted++;
    start_motion(self, now_us, &pred);
    return 1;
}

/* 1 if the measured q is still within plan_q_tol_rad of the plan's start */
static int plan_start_holds(const sbms_controller_t *self)
{
    int j;
    for (j = 0; j < self->model->n; ++j) {
        if (!(fabs((double)(self->meas.q_rad[j] - self->plan_q0_rad[j])) <= (double)self->config.plan_q_tol_rad)) {
            return 0;
        }
    }
    return 1;
}

int sbms_plan_steps(sbms_controller_t *self)
{
    const sbms_model_t *m = self->model;
    /* the budget protects a deadline; lockstep has none unless asked (plan_lockstep) */
    const int budget = (self->config.plan_steps_per_cycle > 0 && (!self->config.lockstep || self->config.plan_lockstep))
                           ? self->config.plan_steps_per_cycle : PLAN_UNLIMITED;
    int used = 0;

    if (self->plan_phase == SBMS_CTL_PLAN_JOINT_TORQUE) {
        const int samples = self->config.goal_samples;
        int k_end = self->plan_k + budget;
        if (k_end > samples) {
            k_end = samples;
        }
        used += k_end - self->plan_k;
        if (sbms_ctrl_plan_torque_part(m, &self->gains, &self->plan_traj, samples, self->plan_k, k_end,
                                       &self->ws, &self->plan_torque) != SBMS_OK) {
            sbms_plan_reject(self, SBMS_CONTROLLER_GOAL_PLAN_FAILED, -1);
            return used;
        }
        self->plan_k = k_end;
        if (self->plan_k == samples) {
            const sbms_ctrl_plan_t *plan = &self->plan_torque;
            if (plan->peak_ratio > self->config.goal_tau_margin) {
                const int j = plan->joint;
                self->counters.goals_infeasible++;
                sbms_plan_reject(self, SBMS_CONTROLLER_GOAL_INFEASIBLE, j);
                self->verdict.tau_needed_Nm = (sbms_real)fabs((double)plan->tau_peak_Nm);
                self->verdict.tau_allowed_Nm = self->config.goal_tau_margin * self->gains.tau_max_Nm[j];
                /* tau_ff scales as 1/T^2 (sbms_ctrl_plan_torque) */
                self->verdict.min_duration_s = self->plan_traj.duration_s
                    * (sbms_real)sqrt((double)(plan->peak_ratio / self->config.goal_tau_margin));
                return used;
            }
            /* what the path does to the base (eq. 3: the path alone decides) */
            if (sbms_task_predict_joint_begin(&self->plan_joint_run, m, &self->plan_traj,
                                              self->config.goal_base_rot_steps) != SBMS_OK) {
                sbms_plan_reject(self, SBMS_CONTROLLER_GOAL_PLAN_FAILED, -1);
                return used;
            }
            self->plan_phase = SBMS_CTL_PLAN_JOINT_PATH;
        }
    }
    if (self->plan_phase == SBMS_CTL_PLAN_JOINT_PATH && used < budget) {
        const int i0 = self->plan_joint_run.i;
        const sbms_status_t st = sbms_task_predict_joint_advance(&self->plan_joint_run, &self->task_ws,
                                                                 &self->plan_joint_pred, budget - used);
        used += self->plan_joint_run.i - i0;
        if (st != SBMS_OK) {
            sbms_plan_reject(self, SBMS_CONTROLLER_GOAL_PLAN_FAILED, -1);
            return used;
        }
    }
    if (self->plan_phase == SBMS_CTL_PLAN_EE) {       /* never after another phase: used is 0 here */
        const int p0 = self->plan_ee_run.i + self->plan_ee_run.done;
        const sbms_status_t st = sbms_rac_predict_advance(&self->plan_ee_run, &self->rac_ws, &self->plan_ee_pred,
                                                          self->plan_angle, budget - used);
        used += self->plan_ee_run.i + self->plan_ee_run.done - p0;
        if (st != SBMS_OK) {
            sbms_plan_reject(self, SBMS_CONTROLLER_GOAL_PLAN_FAILED, -1);
            return used;
        }
    }
    return used;
}

int sbms_plan_complete(const sbms_controller_t *self)
{
    return (self->plan_phase == SBMS_CTL_PLAN_JOINT_PATH && self->plan_joint_run.done)
           || (self->plan_phase == SBMS_CTL_PLAN_EE && self->plan_ee_run.done);
}

/* a complete plan: still valid from where it started? then the verdict, else a restart
 * from the current state (at most SBMS_CONTROLLER_PLAN_RESTARTS_MAX, then MOVED) */
int sbms_plan_conclude(sbms_controller_t *self, int64_t now_us)
{
    const int ee = self->plan_phase == SBMS_CTL_PLAN_EE;
    if (!plan_start_holds(self)) {
        self->counters.plans_restarted++;
        if (++self->plan_restarts > SBMS_CONTROLLER_PLAN_RESTARTS_MAX) {
            sbms_plan_reject(self, SBMS_CONTROLLER_GOAL_MOVED, -1);
        } else if (ee) {
            start_ee_goal(self);
        } else {
            start_goal(self);
        }
        return 0;
    }
    return ee ? finish_ee_goal(self, now_us) : finish_goal(self, now_us);
}

void sbms_plan_start_queued(sbms_controller_t *self)
{
    if (self->plan_phase != SBMS_CTL_PLAN_NONE) {
        self->counters.plans_replaced++;
    }
    self->plan_restarts = 0;
    if (self->goal_pending) {
        start_goal(self);
    } else {
        start_ee_goal(self);
    }
}
