/*
 * rac.c - resolved-acceleration control in the inertial frame: damped least squares with
 * a damping that grows near dynamic singularities, a null-space term, the reaction null
 * space, and the prediction of an end-effector line in the model.
 */
#include "sbms/rac.h"
#include "sbms/ctrl.h"
#include "sbms/la.h"
#include "real_math.h"
#include "vec3.h"

sbms_status_t sbms_rac_gains_default(sbms_rac_gains_t *gains, const sbms_model_t *model,
                                     unsigned mode, sbms_real wn_rad_s, sbms_real sigma0,
                                     sbms_real lambda_max, sbms_real tau_default_Nm)
{
    int j;
    if (gains == 0 || model == 0 || model->n < 1 || model->n > SBMS_MAX_DOF
        || !(wn_rad_s > SBMS_ZERO) || !isfinite(wn_rad_s) || !(sigma0 > SBMS_ZERO)
        || !isfinite(sigma0) || !(lambda_max >= SBMS_ZERO) || !isfinite(lambda_max)
        || !(tau_default_Nm > SBMS_ZERO) || !isfinite(tau_default_Nm)
        || (mode & ~(SBMS_RAC_POSITION_ONLY | SBMS_RAC_RNS)) != 0u) {
        return SBMS_E_ARG;
    }
    gains->n = model->n;
    gains->mode = mode;
    for (j = 0; j < 6; ++j) {
        gains->kp_1_s2[j] = wn_rad_s * wn_rad_s;
        gains->kv_1_s[j] = SBMS_R(2.0) * wn_rad_s;
    }
    gains->kv_null_1_s = SBMS_R(2.0) * wn_rad_s;
    gains->kp_base_1_s2 = wn_rad_s * wn_rad_s;
    gains->kv_base_1_s = SBMS_R(2.0) * wn_rad_s;
    gains->sigma0 = sigma0;
    gains->lambda_max = lambda_max;
    for (j = 0; j < model->n; ++j) {
        gains->tau_max_Nm[j] = model->joint_limited[j] ? model->joint_tau_max_Nm[j] : tau_default_Nm;
    }
    return SBMS_OK;
}

sbms_status_t sbms_rac_model_scale(const sbms_model_t *model, sbms_real *mass_kg, sbms_real *length_m)
{
    sbms_real M = SBMS_ZERO, L = SBMS_ZERO;
    int i;
    if (model == 0 || mass_kg == 0 || length_m == 0 || model->n < 1 || model->n > SBMS_MAX_DOF) {
        return SBMS_E_ARG;
    }
    for (i = 1; i <= model->n; ++i) {
        M += model->body_mass[i];
        L += SBMS_SQRT(v3_dot(model->body_a[i], model->body_a[i])) + SBMS_SQRT(v3_dot(model->body_b[i], model->body_b[i]));
    }
    if (!(M > SBMS_ZERO) || !isfinite(M) || !(L > SBMS_ZERO) || !isfinite(L)) {
        return SBMS_E_ARG;
    }
    *mass_kg = M;
    *length_m = L;
    return SBMS_OK;
}

sbms_status_t sbms_rac_thresholds_for_model(const sbms_model_t *model, const sbms_rac_thresholds_t *ref,
                                            sbms_rac_thresholds_t *out)
{
    sbms_rac_thresholds_t r;
    sbms_real M, L, ks, kl;
    if (model == 0 || out == 0) {
        return SBMS_E_ARG;
    }
    if (ref != 0) {
        r = *ref;
    } else {
        r.sigma0 = SBMS_RAC_SIGMA0_REF;
        r.lambda_max = SBMS_RAC_LAMBDA_MAX_REF;
        r.sigma_min = SBMS_RAC_SIGMA_MIN_REF;
    }
    if (!(r.sigma0 > SBMS_ZERO) || !isfinite(r.sigma0) || !(r.lambda_max >= SBMS_ZERO)
        || !isfinite(r.lambda_max) || !(r.sigma_min >= SBMS_ZERO) || !isfinite(r.sigma_min)
        || sbms_rac_model_scale(model, &M, &L) != SBMS_OK) {
        return SBMS_E_ARG;
    }
    /* the reference product over the model's: exactly 1 for table1 */
    ks = (SBMS_RAC_REF_MASS_KG * SBMS_RAC_REF_LENGTH_M) / (M * L);
    kl = L / SBMS_RAC_REF_LENGTH_M;
    r.sigma0 *= ks;
    r.sigma_min *= ks;
    r.lambda_max *= kl;
    if (!(r.sigma0 > SBMS_ZERO) || !isfinite(r.sigma0) || !isfinite(r.sigma_min) || !isfinite(r.lambda_max)) {
        return SBMS_E_ARG;
    }
    *out = r;
    return SBMS_OK;
}

static int gains_ok(const sbms_rac_gains_t *g, int n)
{
    int j;
    if (g->n != n || (g->mode & ~(SBMS_RAC_POSITION_ONLY | SBMS_RAC_RNS)) != 0u) {
        return 0;
    }
    for (j = 0; j < 6; ++j) {
        if (!(g->kp_1_s2[j] >= SBMS_ZERO) || !(g->kv_1_s[j] >= SBMS_ZERO) || !isfinite(g->kp_1_s2[j])
            || !isfinite(g->kv_1_s[j])) {
            return 0;
        }
    }
    if (!(g->kv_null_1_s >= SBMS_ZERO) || !(g->kp_base_1_s2 >= SBMS_ZERO) || !(g->kv_base_1_s >= SBMS_ZERO)
        || !(g->sigma0 > SBMS_ZERO) || !(g->lambda_max >= SBMS_ZERO) || !isfinite(g->kv_null_1_s)
        || !isfinite(g->kp_base_1_s2) || !isfinite(g->kv_base_1_s) || !isfinite(g->sigma0)
        || !isfinite(g->lambda_max)) {
        return 0;
    }
    for (j = 0; j < n; ++j) {
        if (!(g->tau_max_Nm[j] > SBMS_ZERO) || !isfinite(g->tau_max_Nm[j])) {
            return 0;
        }
    }
    return 1;
}

/* G = L L^T of X X^T + lambda^2 E for the m x n rows X (stride ldx), with a floor of
 * 1e-14 trace / m on the diagonal so that a dependent X still factors */
static sbms_status_t damped_factor(sbms_real *G, const sbms_real *X, int ldx, int m, int n, sbms_real lambda)
{
    sbms_real tr = SBMS_ZERO;
    int i, k, j;
    for (i = 0; i < m; ++i) {
        for (k = 0; k <= i; ++k) {
            sbms_real acc = SBMS_ZERO;
            for (j = 0; j < n; ++j) {
                acc += X[i * ldx + j] * X[k * ldx + j];
            }
            G[i * m + k] = acc;
            G[k * m + i] = acc;
        }
        tr += G[i * m + i];
    }
    for (i = 0; i < m; ++i) {
        G[i * m + i] += lambda * lambda + SBMS_R(1e-14) * tr / (sbms_real)m;
    }
    return sbms_la_chol(G, m, G, m, m);
}

/* sigma (smallest singular value of the task rows of A H*^-1, into o->sigma), the task
 * damping lambda (o->lambda) and the factor of G1 = A1 A1^T + lambda^2 E (ws->G) */
static sbms_status_t task_damping(sbms_rac_ws_t *ws, const sbms_rac_gains_t *gains, int mt, int n,
                                  sbms_rac_out_t *o)
{
    sbms_real s[6] = {SBMS_ZERO, SBMS_ZERO, SBMS_ZERO, SBMS_ZERO, SBMS_ZERO, SBMS_ZERO};
    sbms_status_t st = SBMS_OK;
    int i;
    if (mt <= n) {
        for (i = 0; i < mt; ++i) {
            sbms_la_chol_solve(ws->W[i], &ws->dyn.mass.Hstar_L[0][0], SBMS_MAX_DOF, ws->A[i], n);
        }
        st = sbms_la_svd_left(s, ws->U, 6, &ws->W[0][0], SBMS_MAX_DOF, mt, n);
    }
    /* fewer joints than task rows: always rank deficient, sigma = 0 */
    o->sigma = s[0];
    if (st == SBMS_OK) {
        if (o->sigma < gains->sigma0) {
            const sbms_real x = o->sigma / gains->sigma0;
            o->lambda = gains->lambda_max * SBMS_SQRT(SBMS_ONE - x * x);
        }
        st = damped_factor(ws->G, &ws->A[0][0], SBMS_MAX_DOF, mt, n, o->lambda);
    }
    return st;
}

/* primary (task): x1 = qdd0 + A1^T G1^-1 (b1 - A1 qdd0), G1 = A1 A1^T + lambda^2 E (factored
 * in ws->G), into o->qdd_cmd */
static void primary_solve(sbms_rac_ws_t *ws, const sbms_rac_gains_t *gains, const sbms_real qd[],
                          const sbms_real qdd0[], int mt, int n, sbms_rac_out_t *o)
{
    sbms_real q0[SBMS_MAX_DOF], r[SBMS_RAC_ROWS_MAX], y[SBMS_RAC_ROWS_MAX];
    int i, j;
    for (j = 0; j < n; ++j) {
        q0[j] = (qdd0 != 0) ? qdd0[j] : -gains->kv_null_1_s * qd[j];
    }
    for (i = 0; i < mt; ++i) {
        sbms_real acc = ws->b[i];
        for (j = 0; j < n; ++j) {
            acc -= ws->A[i][j] * q0[j];
        }
        r[i] = acc;
    }
    sbms_la_chol_solve(y, ws->G, mt, r, mt);
    for (j = 0; j < n; ++j) {
        sbms_real acc = q0[j];
        for (i = 0; i < mt; ++i) {
            acc += ws->A[i][j] * y[i];
        }
        o->qdd_cmd[j] = acc;
    }
}

/* secondary (reaction null space), in the null space of the task:
 * qdd = x1 + B^T G2^-1 (b2 - A2 x1), B = A2 N1, N1 = E - A1^T G1^-1 A1; its own damping
 * from B's smallest singular value, so that a loss of rank of the stack (an algorithmic
 * singularity) costs base rotation, never task accuracy. Adds to o->qdd_cmd. */
static sbms_status_t rns_solve(sbms_rac_ws_t *ws, int mt, int n, sbms_rac_out_t *o)
{
    sbms_real s2[6], r2[3], y2[3], lam2 = SBMS_ZERO;
    sbms_status_t st;
    int i, j, k;
    /* M = G1^-1 A1 (column by column), N1 = E - A1^T M */
    for (j = 0; j < n; ++j) {
        sbms_real col[6];
        for (i = 0; i < mt; ++i) {
            col[i] = ws->A[i][j];
        }
        sbms_la_chol_solve(col, ws->G, mt, col, mt);
        for (i = 0; i < mt; ++i) {
            ws->W[i][j] = col[i];
        }
    }
    for (i = 0; i < n; ++i) {
        for (j = 0; j < n; ++j) {
            sbms_real acc = (i == j) ? SBMS_ONE : SBMS_ZERO;
            for (k = 0; k < mt; ++k) {
                acc -= ws->A[k][i] * ws->W[k][j];
            }
            ws->N[i][j] = acc;
        }
    }
    for (i = 0; i < 3; ++i) {
        sbms_real acc = ws->b[mt + i];
        for (j = 0; j < n; ++j) {
            sbms_real bij = SBMS_ZERO;
            for (k = 0; k < n; ++k) {
                bij += ws->A[mt + i][k] * ws->N[k][j];
            }
            ws->B[i][j] = bij;
            acc -= ws->A[mt + i][j] * o->qdd_cmd[j];
        }
        r2[i] = acc;
    }
    st = sbms_la_svd_left(s2, ws->U, 3, &ws->B[0][0], SBMS_MAX_DOF, 3, n);
    if (st == SBMS_OK) {
        /* damping below 1 % of B's largest singular value, up to that value */
        const sbms_real s_ref = SBMS_R(0.01) * s2[2];
        if (s2[0] < s_ref) {
            const sbms_real x = s2[0] / s_ref;
            lam2 = s_ref * SBMS_SQRT(SBMS_ONE - x * x);
        }
        o->lambda_rns = lam2;
        st = damped_factor(ws->G, &ws->B[0][0], SBMS_MAX_DOF, 3, n, lam2);
    }
    if (st == SBMS_OK) {
        sbms_la_chol_solve(y2, ws->G, 3, r2, 3);
        for (j = 0; j < n; ++j) {
            o->qdd_cmd[j] += ws->B[0][j] * y2[0] + ws->B[1][j] * y2[1] + ws->B[2][j] * y2[2];
        }
    }
    return st;
}

sbms_status_t sbms_rac_step(const sbms_model_t *model, const sbms_rac_gains_t *gains,
                            const sbms_real q[], const sbms_real qd[],
                            const sbms_real p_I_b[3], const sbms_real quat_I_b[4],
                            const sbms_real base_twist[6], const sbms_rac_ref_t *ref,
                            const sbms_real qdd0[], sbms_rac_ws_t *ws,
                            sbms_real tau_Nm[], sbms_rac_out_t *out)
{
    sbms_rac_out_t local = {0};
    sbms_rac_out_t *o = (out != 0) ? out : &local;
    sbms_status_t st;
    int n, mt, m, i, j, k;

    if (model == 0 || model->n < 1 || model->n > SBMS_MAX_DOF || tau_Nm == 0) {
        return SBMS_E_ARG;
    }
    n = model->n;
    for (j = 0; j < n; ++j) {
        tau_Nm[j] = SBMS_ZERO;
    }
    o->faults = 0u;
    o->saturated = 0u;
    o->rows = 0;
    o->sigma = SBMS_ZERO;
    o->lambda = SBMS_ZERO;
    o->lambda_rns = SBMS_ZERO;
    if (gains == 0 || q == 0 || qd == 0 || ref == 0 || ws == 0 || !gains_ok(gains, n)) {
        return SBMS_E_ARG;
    }
    mt = (gains->mode & SBMS_RAC_POSITION_ONLY) ? 3 : 6;
    m = mt + ((gains->mode & SBMS_RAC_RNS) ? 3 : 0);
    if ((gains->mode & SBMS_RAC_RNS) && m > n) {
        return SBMS_E_ARG;
    }
    if (!sbms_la_all_finite(q, n) || !sbms_la_all_finite(qd, n)
        || (base_twist != 0 && !sbms_la_all_finite(base_twist, 6))
        || !sbms_la_all_finite(ref->p, 3) || !sbms_la_all_finite(ref->quat, 4)
        || !sbms_la_all_finite(ref->xd, 6) || !sbms_la_all_finite(ref->xdd, 6)
        || !sbms_la_all_finite(ref->quat_base, 4) || (qdd0 != 0 && !sbms_la_all_finite(qdd0, n))) {
        o->faults |= SBMS_FAULT_NONFINITE_INPUT;
        return SBMS_E_NONFINITE;
    }

    /* model terms at the measured state */
    st = sbms_dyn_eval(model, q, qd, base_twist, &ws->dyn);
    if (st == SBMS_OK) {
        st = sbms_dyn_factor(&ws->dyn.mass);
    }
    if (st == SBMS_OK) {
        st = sbms_jac_ee(&ws->dyn.kin, &ws->dyn.mass, &ws->jac);
    }
    if (st == SBMS_OK) {
        st = sbms_task_eval(&ws->dyn.kin, &ws->dyn.mass, &ws->dyn.bias, &ws->jac, qd, p_I_b,
                            quat_I_b, &ws->task);
    }
    if (st != SBMS_OK) {
        o->faults |= (st == SBMS_E_NONFINITE || st == SBMS_E_ARG) ? SBMS_FAULT_NONFINITE_INPUT
                                                                  : SBMS_FAULT_DYNAMICS;
        return st;
    }

    /* pose and twist errors */
    for (k = 0; k < 3; ++k) {
        o->e[k] = ref->p[k] - ws->task.p_I_ee[k];
        o->e[3 + k] = SBMS_ZERO;
    }
    if (mt == 6) {
        st = sbms_task_quat_error(ref->quat, ws->task.quat_I_ee, o->e + 3);
        if (st != SBMS_OK) {
            o->faults |= SBMS_FAULT_NONFINITE_INPUT;
            return st;
        }
    }
    for (k = 0; k < 6; ++k) {
        o->edot[k] = (k < mt) ? ref->xd[k] - ws->task.v_I_ee[k] : SBMS_ZERO;
    }

    /* task rows: J*_I qdd = xdd_d + Kv edot + Kp e - b */
    for (i = 0; i < mt; ++i) {
        for (j = 0; j < n; ++j) {
            ws->A[i][j] = ws->task.Jstar_I[i][j];
        }
        ws->b[i] = ref->xdd[i] + gains->kv_1_s[i] * o->edot[i] + gains->kp_1_s2[i] * o->e[i]
                   - ws->task.xdd_bias_I[i];
    }
    {
        sbms_real w_b[3];
        for (k = 0; k < 3; ++k) {
            w_b[k] = ws->dyn.bias.base_twist[3 + k];
        }
        m3_vec(o->base_w_I, ws->task.R_I_b, w_b);
    }
    /* reaction null space: base angular acceleration R (J_bw qdd + dw0_bias) = dw_d */
    if (gains->mode & SBMS_RAC_RNS) {
        sbms_real Jbw[3][SBMS_MAX_DOF], eb[3], ab[3], ab_I[3];
        /* cannot fail: the mass matrices are those of this model (1 <= n <= SBMS_MAX_DOF) */
        (void)sbms_task_base_rate_jacobian(&ws->dyn.mass, Jbw);
        st = sbms_task_quat_error(ref->quat_base, quat_I_b != 0 ? quat_I_b : ref->quat_base, eb);
        if (st != SBMS_OK) {
            o->faults |= SBMS_FAULT_NONFINITE_INPUT;
            return st;
        }
        for (j = 0; j < n; ++j) {
            sbms_real c[3], rc[3];
            for (k = 0; k < 3; ++k) {
                c[k] = Jbw[k][j];
            }
            m3_vec(rc, ws->task.R_I_b, c);
            for (k = 0; k < 3; ++k) {
                ws->A[mt + k][j] = rc[k];
            }
        }
        for (k = 0; k < 3; ++k) {
            ab[k] = ws->task.base_accel_0[3 + k];
        }
        m3_vec(ab_I, ws->task.R_I_b, ab);
        for (k = 0; k < 3; ++k) {
            ws->b[mt + k] = gains->kp_base_1_s2 * eb[k] - gains->kv_base_1_s * o->base_w_I[k] - ab_I[k];
        }
    }
    o->rows = m;

    /* sigma, the damping and the factor of G1; the task solution; the reaction null space
     * (a failure of any is a fault of the model terms) */
    st = task_damping(ws, gains, mt, n, o);
    if (st == SBMS_OK) {
        primary_solve(ws, gains, qd, qdd0, mt, n, o);
        if (m > mt) {
            st = rns_solve(ws, mt, n, o);
        }
    }
    if (st != SBMS_OK) {
        o->faults |= SBMS_FAULT_DYNAMICS;
        return st;
    }

    /* tau = H*_q qdd_c + c* */
    for (i = 0; i < n; ++i) {
        sbms_real t = ws->dyn.bias.cstar[i];
        for (j = 0; j < n; ++j) {
            t += ws->dyn.mass.Hstar[i][j] * o->qdd_cmd[j];
        }
        o->tau_unsat_Nm[i] = t;
    }
    if (!sbms_la_all_finite(o->tau_unsat_Nm, n)) {
        o->faults |= SBMS_FAULT_NONFINITE_TORQUE;
        return SBMS_E_NONFINITE;
    }
    o->saturated = sbms_ctrl_saturate(tau_Nm, o->tau_unsat_Nm, gains->tau_max_Nm, n);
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

/* ---- prediction ----------------------------------------------------------------------- */

/* Closed-loop state: q (n), qd (n), base quaternion (4), base position (3). */
#define PRED_NY SBMS_RAC_PRED_NY

/* dy/dt of the closed loop at time t */
static sbms_status_t pred_rate(const sbms_rac_pred_run_t *c, sbms_rac_pred_ws_t *ws, sbms_real t,
                               const sbms_real y[], sbms_real dy[])
{
    /* the reference and the rotation live in the workspace: this frame stays small,
     * under sbms_rac_step's (proof-stack) */
    const int n = c->model->n;
    sbms_rac_ref_t *ref = &ws->ref;
    sbms_real *tau = ws->tau, *qdd = ws->qdd;
    sbms_real *R = ws->R, *v = ws->v, *pv = ws->pv;
    const sbms_real *quat = y + 2 * n;
    sbms_status_t st;
    int k, j;

    ws->evals++;
    st = sbms_task_line_eval(c->line, t, ref->p, ref->quat, ref->xd, ref->xdd);
    if (st != SBMS_OK) {
        return st;
    }
    for (k = 0; k < 4; ++k) {
        ref->quat_base[k] = c->quat_base_ref[k];
    }
    st = sbms_rac_step(c->model, c->gains, y, y + n, y + 2 * n + 4, quat, 0, ref, 0,
                       &ws->rac, tau, &ws->out);
    if (st == SBMS_OK) {
        st = sbms_dyn_forward(&ws->rac.dyn.mass, &ws->rac.dyn.bias, tau, qdd);
    }
    if (st == SBMS_OK) {
        st = sbms_task_quat_to_rot(quat, R);
    }
    if (st != SBMS_OK) {
        return st;
    }
    for (j = 0; j < n; ++j) {
        dy[j] = y[n + j];
        dy[n + j] = qdd[j];
    }
    {
        const sbms_real *tw = ws->rac.dyn.bias.base_twist;
        dy[2 * n] = SBMS_HALF * (-quat[1] * tw[3] - quat[2] * tw[4] - quat[3] * tw[5]);
        dy[2 * n + 1] = SBMS_HALF * (quat[0] * tw[3] + quat[2] * tw[5] - quat[3] * tw[4]);
        dy[2 * n + 2] = SBMS_HALF * (quat[0] * tw[4] - quat[1] * tw[5] + quat[3] * tw[3]);
        dy[2 * n + 3] = SBMS_HALF * (quat[0] * tw[5] + quat[1] * tw[4] - quat[2] * tw[3]);
        for (k = 0; k < 3; ++k) {
            v[k] = tw[k];
        }
        m3_vec(pv, R, v);
        for (k = 0; k < 3; ++k) {
            dy[2 * n + 4 + k] = pv[k];
        }
    }
    return SBMS_OK;
}

/* records what the last evaluation (at the state y, time t) says about the motion */
static void pred_record(const sbms_rac_pred_run_t *c, const sbms_rac_pred_ws_t *ws, const sbms_real y[],
                        sbms_real t, sbms_rac_pred_t *pred, sbms_real *angle)
{
    const int n = c->model->n;
    sbms_real rv[3], en, sat = SBMS_ZERO;
    int j;
    (void)sbms_task_quat_error(y + 2 * n, c->quat0, rv);
    *angle = SBMS_SQRT(v3_dot(rv, rv));
    if (*angle > pred->base_angle_max_rad) {
        pred->base_angle_max_rad = *angle;
    }
    if (ws->out.sigma < pred->sigma_min) {
        pred->sigma_min = ws->out.sigma;
        pred->t_sigma_min_s = t;
    }
    en = SBMS_SQRT(v3_dot(ws->out.e, ws->out.e));
    if (en > pred->err_max_m) {
        pred->err_max_m = en;
    }
    pred->err_end_m = en;
    for (j = 0; j < n; ++j) {
        const sbms_real rt = SBMS_FABS(ws->out.tau_unsat_Nm[j]) / c->gains->tau_max_Nm[j];
        if (rt > pred->tau_peak_ratio) {
            pred->tau_peak_ratio = rt;
            pred->tau_peak_Nm = SBMS_FABS(ws->out.tau_unsat_Nm[j]);
            pred->tau_peak_joint = j;
        }
        if (rt >= SBMS_ONE && rt > sat) {
            sat = rt;
        }
        if (c->model->joint_limited[j]) {
            const sbms_real rq = SBMS_FABS(y[n + j]) / c->model->joint_qd_max_rad_s[j];
            if (rq > pred->qd_peak_ratio) {
                pred->qd_peak_ratio = rq;
                pred->qd_peak_joint = j;
            }
        }
    }
    /* the first evaluation with a torque at its limit: when, its ratio, sigma then */
    if (sat > SBMS_ZERO && pred->t_saturated_s < SBMS_ZERO) {
        pred->t_saturated_s = t;
        pred->tau_ratio_saturated = sat;
        pred->sigma_saturated = ws->out.sigma;
    }
}

sbms_status_t sbms_rac_predict_begin(sbms_rac_pred_run_t *run, const sbms_model_t *model,
                                     const sbms_rac_gains_t *gains, const sbms_task_line_t *line,
                                     sbms_real settle_s, const sbms_real q[], const sbms_real qd[],
                                     const sbms_real p_I_b[3], const sbms_real quat_I_b[4],
                                     const sbms_real ref_base[4], int steps,
                                     sbms_rac_pred_ws_t *ws, sbms_rac_pred_t *pred)
{
    static const sbms_real quat_id[4] = {SBMS_R(1.0), SBMS_R(0.0), SBMS_R(0.0), SBMS_R(0.0)};
    sbms_real *y;
    int n, i, k;

    if (run == 0 || model == 0 || gains == 0 || line == 0 || q == 0 || qd == 0 || ws == 0 || pred == 0
        || steps < 1 || steps > 4096 || model->n < 1 || model->n > SBMS_MAX_DOF
        || !(settle_s >= SBMS_ZERO) || !isfinite(settle_s)) {
        return SBMS_E_ARG;
    }
    n = model->n;
    y = ws->y;
    run->model = model;
    run->gains = gains;
    run->line = line;
    for (k = 0; k < 4; ++k) {
        run->quat0[k] = (quat_I_b != 0) ? quat_I_b[k] : quat_id[k];
    }
    for (k = 0; k < 4; ++k) {
        run->quat_base_ref[k] = (ref_base != 0) ? ref_base[k] : run->quat0[k];
    }
    for (i = 0; i < n; ++i) {
        y[i] = q[i];
        y[n + i] = qd[i];
    }
    for (k = 0; k < 4; ++k) {
        y[2 * n + k] = run->quat0[k];
    }
    for (k = 0; k < 3; ++k) {
        y[2 * n + 4 + k] = (p_I_b != 0) ? p_I_b[k] : SBMS_ZERO;
    }
    pred->base_angle_max_rad = SBMS_ZERO;
    pred->sigma_min = SBMS_R(1e30);
    pred->t_sigma_min_s = SBMS_ZERO;
    pred->err_max_m = SBMS_ZERO;
    pred->err_end_m = SBMS_ZERO;
    pred->tau_peak_ratio = SBMS_ZERO;
    pred->tau_peak_Nm = SBMS_ZERO;
    pred->tau_peak_joint = -1;
    pred->t_saturated_s = -SBMS_ONE;
    pred->sigma_saturated = SBMS_R(1e30);
    pred->tau_ratio_saturated = SBMS_ZERO;
    pred->qd_peak_ratio = SBMS_ZERO;
    pred->qd_peak_joint = -1;
    run->steps = steps;
    run->h = (line->duration_s + settle_s) / (sbms_real)steps;
    run->i = 0;
    run->angle = SBMS_ZERO;
    run->done = 0;
    return SBMS_OK;
}

sbms_status_t sbms_rac_predict_advance(sbms_rac_pred_run_t *run, sbms_rac_pred_ws_t *ws,
                                       sbms_rac_pred_t *pred, sbms_real angle_path[], int max_steps)
{
    sbms_real *y, *yt, *k1, *k2, *k3, *k4, h;
    sbms_status_t st;
    int n, ny, k, budget;

    if (run == 0 || ws == 0 || pred == 0 || run->model == 0 || max_steps < 1) {
        return SBMS_E_ARG;
    }
    n = run->model->n;
    ny = 2 * n + 7;
    y = ws->y;
    yt = ws->yt;
    k1 = ws->k[0];
    k2 = ws->k[1];
    k3 = ws->k[2];
    k4 = ws->k[3];
    h = run->h;
    /* step i: the rate at y(t_i) (recorded), then (i < steps) the RK4 step to t_i+1; the
     * work between two calls is y and i only, so a paused run gives the same numbers */
    for (budget = 0; budget < max_steps && !run->done; ++budget) {
        const int i = run->i;
        const sbms_real t = h * (sbms_real)i;
        st = pred_rate(run, ws, t, y, k1);
        if (st != SBMS_OK) {
            return st;
        }
        pred_record(run, ws, y, t, pred, &run->angle);
        if (angle_path != 0) {
            angle_path[i] = run->angle;
        }
        if (i == run->steps) {
            run->done = 1;
            break;
        }
        for (k = 0; k < ny; ++k) {
            yt[k] = y[k] + SBMS_HALF * h * k1[k];
        }
        st = pred_rate(run, ws, t + SBMS_HALF * h, yt, k2);
        for (k = 0; k < ny && st == SBMS_OK; ++k) {
            yt[k] = y[k] + SBMS_HALF * h * k2[k];
        }
        if (st == SBMS_OK) {
            st = pred_rate(run, ws, t + SBMS_HALF * h, yt, k3);
        }
        for (k = 0; k < ny && st == SBMS_OK; ++k) {
            yt[k] = y[k] + h * k3[k];
        }
        if (st == SBMS_OK) {
            st = pred_rate(run, ws, t + h, yt, k4);
        }
        if (st != SBMS_OK) {
            return st;
        }
        for (k = 0; k < ny; ++k) {
            y[k] += h / SBMS_R(6.0) * (k1[k] + SBMS_R(2.0) * (k2[k] + k3[k]) + k4[k]);
        }
        {
            sbms_real *qq = y + 2 * n;
            const sbms_real nn = SBMS_SQRT(qq[0] * qq[0] + qq[1] * qq[1] + qq[2] * qq[2] + qq[3] * qq[3]);
            for (k = 0; k < 4; ++k) {
                qq[k] /= nn;
            }
        }
        run->i = i + 1;
    }
    if (!run->done) {
        return SBMS_OK;
    }
    pred->base_angle_end_rad = run->angle;
    for (k = 0; k < 4; ++k) {
        pred->quat_I_b_end[k] = y[2 * n + k];
    }
    for (k = 0; k < n; ++k) {
        pred->q_end[k] = y[k];
    }
    /* y is finite here: the last step's law evaluation checked every entry of it (q, qd
     * in sbms_rac_step, the base pose in sbms_task_eval) and would have failed */
    return SBMS_OK;
}

sbms_status_t sbms_rac_predict_line(const sbms_model_t *model, const sbms_rac_gains_t *gains,
                                    const sbms_task_line_t *line, sbms_real settle_s,
                                    const sbms_real q[], const sbms_real qd[],
                                    const sbms_real p_I_b[3], const sbms_real quat_I_b[4],
                                    const sbms_real ref_base[4], int steps,
                                    sbms_rac_pred_ws_t *ws, sbms_rac_pred_t *pred,
                                    sbms_real angle_path[])
{
    sbms_rac_pred_run_t run;
    sbms_status_t st = sbms_rac_predict_begin(&run, model, gains, line, settle_s, q, qd, p_I_b,
                                              quat_I_b, ref_base, steps, ws, pred);
    if (st == SBMS_OK) {
        st = sbms_rac_predict_advance(&run, ws, pred, angle_path, steps + 1);
    }
    return st;
}
