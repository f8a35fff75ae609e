/*
 * task.c - inertial-frame task space: end-effector pose, J*_I, the velocity-product term
 * of the task acceleration by a forward recursion, the base rotation of a joint path
 * (eq. 3), and the straight-line end-effector path.
 */
#include "sbms/task.h"
#include "sbms/la.h"
#include "real_math.h"
#include "vec3.h"

/* ---- quaternions -------------------------------------------------------------------- */

/* res = a (x) b, Hamilton product, (w, x, y, z); res may not alias a or b */
static void quat_mul(sbms_real res[4], const sbms_real a[4], const sbms_real b[4])
{
    res[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
    res[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2];
    res[2] = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1];
    res[3] = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0];
}

/* the Euclidean norm of x (n <= 4) that cannot overflow or lose itself in underflow:
 * the plain sum of squares when the largest |x_i| is within [V_NORM_LO, V_NORM_HI]
 * (the same bits as before for every ordinary input), else the sum of the squares of
 * x_i / max|x_i| times max|x_i| (as hypot does). x finite. */
#ifdef SBMS_REAL_FLOAT
#define V_NORM_HI SBMS_R(1e18)
#define V_NORM_LO SBMS_R(1e-18)
#else
#define V_NORM_HI SBMS_R(1e150)
#define V_NORM_LO SBMS_R(1e-150)
#endif
static sbms_real safe_norm(const sbms_real *x, int n)
{
    sbms_real mx = SBMS_ZERO, acc = SBMS_ZERO;
    int k;
    for (k = 0; k < n; ++k) {
        const sbms_real a = SBMS_FABS(x[k]);
        mx = a > mx ? a : mx;
    }
    if (mx <= V_NORM_HI && mx >= V_NORM_LO) {
        for (k = 0; k < n; ++k) {
            acc += x[k] * x[k];
        }
        return SBMS_SQRT(acc);
    }
    if (!(mx > SBMS_ZERO)) {
        return SBMS_ZERO;
    }
    for (k = 0; k < n; ++k) {
        const sbms_real y = x[k] / mx;
        acc += y * y;
    }
    return mx * SBMS_SQRT(acc);
}

/* normalizes q in place; returns 0 if its norm is below 1e-6 (q finite) */
static int quat_normalize(sbms_real q[4])
{
    const sbms_real nn = safe_norm(q, 4);
    int k;
    if (!(nn > SBMS_R(1e-6))) {
        return 0;
    }
    for (k = 0; k < 4; ++k) {
        q[k] /= nn;
    }
    return 1;
}

sbms_status_t sbms_task_quat_to_rot(const sbms_real quat[4], sbms_real R[9])
{
    sbms_real q[4];
    sbms_real w, x, y, z;
    int k;
    if (quat == 0 || R == 0) {
        return SBMS_E_ARG;
    }
    if (!sbms_la_all_finite(quat, 4)) {
        return SBMS_E_NONFINITE;
    }
    for (k = 0; k < 4; ++k) {
        q[k] = quat[k];
    }
    if (!quat_normalize(q)) {
        return SBMS_E_ARG;
    }
    w = q[0];
    x = q[1];
    y = q[2];
    z = q[3];
    R[0] = SBMS_ONE - SBMS_R(2.0) * (y * y + z * z);
    R[1] = SBMS_R(2.0) * (x * y - w * z);
    R[2] = SBMS_R(2.0) * (x * z + w * y);
    R[3] = SBMS_R(2.0) * (x * y + w * z);
    R[4] = SBMS_ONE - SBMS_R(2.0) * (x * x + z * z);
    R[5] = SBMS_R(2.0) * (y * z - w * x);
    R[6] = SBMS_R(2.0) * (x * z - w * y);
    R[7] = SBMS_R(2.0) * (y * z + w * x);
    R[8] = SBMS_ONE - SBMS_R(2.0) * (x * x + y * y);
    return SBMS_OK;
}

sbms_status_t sbms_task_rot_to_quat(const sbms_real R[9], sbms_real quat[4])
{
    sbms_real s, tr;
    if (R == 0 || quat == 0) {
        return SBMS_E_ARG;
    }
    if (!sbms_la_all_finite(R, 9)) {
        return SBMS_E_NONFINITE;
    }
    tr = R[0] + R[4] + R[8];
    /* Shepperd: divide by the largest of 4 w^2, 4 x^2, 4 y^2, 4 z^2 */
    if (tr >= R[0] && tr >= R[4] && tr >= R[8]) {
        s = SBMS_SQRT(SBMS_ONE + tr) * SBMS_R(2.0);
        quat[0] = SBMS_R(0.25) * s;
        quat[1] = (R[7] - R[5]) / s;
        quat[2] = (R[2] - R[6]) / s;
        quat[3] = (R[3] - R[1]) / s;
    } else if (R[0] >= R[4] && R[0] >= R[8]) {
        s = SBMS_SQRT(SBMS_ONE + R[0] - R[4] - R[8]) * SBMS_R(2.0);
        quat[0] = (R[7] - R[5]) / s;
        quat[1] = SBMS_R(0.25) * s;
        quat[2] = (R[1] + R[3]) / s;
        quat[3] = (R[2] + R[6]) / s;
    } else if (R[4] >= R[8]) {
        s = SBMS_SQRT(SBMS_ONE + R[4] - R[0] - R[8]) * SBMS_R(2.0);
        quat[0] = (R[2] - R[6]) / s;
        quat[1] = (R[1] + R[3]) / s;
        quat[2] = SBMS_R(0.25) * s;
        quat[3] = (R[5] + R[7]) / s;
    } else {
        s = SBMS_SQRT(SBMS_ONE + R[8] - R[0] - R[4]) * SBMS_R(2.0);
        quat[0] = (R[3] - R[1]) / s;
        quat[1] = (R[2] + R[6]) / s;
        quat[2] = (R[5] + R[7]) / s;
        quat[3] = SBMS_R(0.25) * s;
    }
    if (quat[0] < SBMS_ZERO) {
        int k;
        for (k = 0; k < 4; ++k) {
            quat[k] = -quat[k];
        }
    }
    (void)quat_normalize(quat);
    return SBMS_OK;
}

/* rotation vector of a unit quaternion, taking the shorter way (angle in [0, pi]) */
static void quat_to_rotvec(const sbms_real qe[4], sbms_real rv[3])
{
    const sbms_real sgn = qe[0] < SBMS_ZERO ? -SBMS_ONE : SBMS_ONE;
    const sbms_real w = sgn * qe[0];
    const sbms_real vn = safe_norm(qe + 1, 3);
    sbms_real f;
    int k;
    if (vn > SBMS_R(1e-12)) {
        f = SBMS_R(2.0) * SBMS_ATAN2(vn, w) / vn;
    } else {
        f = SBMS_R(2.0) / w;   /* angle / sin(angle / 2) -> 2 as the angle -> 0 */
    }
    for (k = 0; k < 3; ++k) {
        rv[k] = sgn * f * qe[1 + k];
    }
}

sbms_status_t sbms_task_quat_error(const sbms_real qa[4], const sbms_real qb[4], sbms_real rotvec[3])
{
    sbms_real a[4], bc[4], qe[4];
    int k;
    if (qa == 0 || qb == 0 || rotvec == 0) {
        return SBMS_E_ARG;
    }
    if (!sbms_la_all_finite(qa, 4) || !sbms_la_all_finite(qb, 4)) {
        return SBMS_E_NONFINITE;
    }
    for (k = 0; k < 4; ++k) {
        a[k] = qa[k];
        bc[k] = (k == 0) ? qb[0] : -qb[k];
    }
    if (!quat_normalize(a) || !quat_normalize(bc)) {
        return SBMS_E_ARG;
    }
    quat_mul(qe, a, bc);
    quat_to_rotvec(qe, rotvec);
    return SBMS_OK;
}

/* ---- one state ---------------------------------------------------------------------- */

/* moves the point o of the current body (angular velocity w, acceleration al) to target,
 * another point of that body, carrying its velocity vo and acceleration ao along */
static void move_point(const sbms_real target[3], const sbms_real w[3], const sbms_real al[3],
                       sbms_real o[3], sbms_real vo[3], sbms_real ao[3])
{
    sbms_real d[3], wd[3], awd[3], wwd[3];
    int k;
    for (k = 0; k < 3; ++k) {
        d[k] = target[k] - o[k];
    }
    v3_cross(wd, w, d);
    v3_cross(awd, al, d);
    v3_cross(wwd, w, wd);
    for (k = 0; k < 3; ++k) {
        vo[k] += wd[k];
        ao[k] += awd[k] + wwd[k];
        o[k] = target[k];
    }
}

sbms_status_t sbms_task_eval(const sbms_kin_t *kin, const sbms_mass_t *mass,
                             const sbms_bias_t *bias, const sbms_jac_t *jac,
                             const sbms_real qd[], const sbms_real p_I_b[3],
                             const sbms_real quat_I_b[4], sbms_task_t *task)
{
    static const sbms_real quat_id[4] = {SBMS_R(1.0), SBMS_R(0.0), SBMS_R(0.0), SBMS_R(0.0)};
    sbms_real qdd0[SBMS_MAX_DOF];
    sbms_real w[3], al[3], o[3], vo[3], ao[3], R_b_ee_I[9], t[3];
    sbms_status_t st;
    int n, j, k;

    if (kin == 0 || mass == 0 || bias == 0 || jac == 0 || qd == 0 || task == 0) {
        return SBMS_E_ARG;
    }
    n = kin->n;
    if (n < 1 || n > SBMS_MAX_DOF || mass->n != n || bias->n != n || jac->n != n) {
        return SBMS_E_ARG;
    }
    if (!sbms_la_all_finite(qd, n) || (p_I_b != 0 && !sbms_la_all_finite(p_I_b, 3))) {
        return SBMS_E_NONFINITE;
    }
    st = sbms_task_quat_to_rot(quat_I_b != 0 ? quat_I_b : quat_id, task->R_I_b);
    if (st != SBMS_OK) {
        return st;
    }
    task->n = n;
    for (k = 0; k < 3; ++k) {
        task->p_I_b[k] = (p_I_b != 0) ? p_I_b[k] : SBMS_ZERO;
    }

    /* pose: x = p_b + R p_ee, R_ee = R R_b_ee */
    m3_vec(t, task->R_I_b, kin->p_b_ee);
    for (k = 0; k < 3; ++k) {
        task->p_I_ee[k] = task->p_I_b[k] + t[k];
    }
    m3_mul(R_b_ee_I, task->R_I_b, kin->R_b_ee);
    for (k = 0; k < 9; ++k) {
        task->R_I_ee[k] = R_b_ee_I[k];
    }
    st = sbms_task_rot_to_quat(task->R_I_ee, task->quat_I_ee);
    if (st != SBMS_OK) {
        return st;
    }

    /* J*_I = blkdiag(R, R) J* */
    for (j = 0; j < n; ++j) {
        sbms_real cl[3], ca[3], rl[3], ra[3];
        for (k = 0; k < 3; ++k) {
            cl[k] = jac->Jstar[k][j];
            ca[k] = jac->Jstar[3 + k][j];
        }
        m3_vec(rl, task->R_I_b, cl);
        m3_vec(ra, task->R_I_b, ca);
        for (k = 0; k < 3; ++k) {
            task->Jstar_I[k][j] = rl[k];
            task->Jstar_I[3 + k][j] = ra[k];
        }
    }

    /* base quasi-acceleration with qdd = 0 (base rows of the free-floating equations) */
    for (j = 0; j < n; ++j) {
        qdd0[j] = SBMS_ZERO;
    }
    /* cannot fail: mass, bias non-NULL with equal n and qdd0 finite were checked above */
    (void)sbms_dyn_base_accel(mass, bias, qdd0, task->base_accel_0);

    /* forward recursion of absolute motion, in base-frame components at this instant:
     * body angular velocity w and acceleration al, a point o of the current body with its
     * velocity vo and acceleration ao. Base: w0, dw0/dt, the base CoM with v0 and
     * dv0/dt + w0 x v0 (the quasi-acceleration is the derivative of base-frame components). */
    for (k = 0; k < 3; ++k) {
        w[k] = bias->base_twist[3 + k];
        al[k] = task->base_accel_0[3 + k];
        o[k] = SBMS_ZERO;
        vo[k] = bias->base_twist[k];
    }
    v3_cross(t, w, vo);
    for (k = 0; k < 3; ++k) {
        ao[k] = task->base_accel_0[k] + t[k];
    }
    for (j = 0; j < n; ++j) {
        sbms_real s[3], ws[3];
        move_point(kin->p_b_joint[j], w, al, o, vo, ao);
        /* across joint j: w += z qd, al += w x z qd (z_j is fixed in body j), qdd = 0 */
        for (k = 0; k < 3; ++k) {
            s[k] = kin->z_b_joint[j][k] * qd[j];
        }
        v3_cross(ws, w, s);
        for (k = 0; k < 3; ++k) {
            al[k] += ws[k];
            w[k] += s[k];
        }
    }
    move_point(kin->p_b_ee, w, al, o, vo, ao);
    m3_vec(t, task->R_I_b, vo);
    for (k = 0; k < 3; ++k) {
        task->v_I_ee[k] = t[k];
    }
    m3_vec(t, task->R_I_b, w);
    for (k = 0; k < 3; ++k) {
        task->v_I_ee[3 + k] = t[k];
    }
    m3_vec(t, task->R_I_b, ao);
    for (k = 0; k < 3; ++k) {
        task->xdd_bias_I[k] = t[k];
    }
    m3_vec(t, task->R_I_b, al);
    for (k = 0; k < 3; ++k) {
        task->xdd_bias_I[3 + k] = t[k];
    }
    if (!sbms_la_all_finite(task->xdd_bias_I, 6) || !sbms_la_all_finite(task->v_I_ee, 6)) {
        return SBMS_E_NONFINITE;
    }
    return SBMS_OK;
}

sbms_status_t sbms_task_base_rate_jacobian(const sbms_mass_t *mass, sbms_real Jbw[3][SBMS_MAX_DOF])
{
    int j, k;
    if (mass == 0 || Jbw == 0 || mass->n < 1 || mass->n > SBMS_MAX_DOF) {
        return SBMS_E_ARG;
    }
    /* about the system CoM the base block decouples: w0 = -I_g^-1 L_g qd */
    for (j = 0; j < mass->n; ++j) {
        sbms_real lg[3], x[3];
        for (k = 0; k < 3; ++k) {
            lg[k] = mass->Lg[k][j];
        }
        l3_chol_solve(x, mass->Ig_L, lg);
        for (k = 0; k < 3; ++k) {
            Jbw[k][j] = -x[k];
        }
    }
    return SBMS_OK;
}

/* ---- a joint path ------------------------------------------------------------------- */

/* base angular velocity per unit s at q0 + s dq: J_bw(q) dq */
static sbms_status_t joint_path_rate(const sbms_model_t *model, const sbms_traj_t *traj,
                                     sbms_real s, sbms_task_ws_t *ws, sbms_real w[3])
{
    sbms_real q[SBMS_MAX_DOF], Jbw[3][SBMS_MAX_DOF];
    sbms_status_t st;
    int j, k;
    for (j = 0; j < traj->n; ++j) {
        q[j] = traj->q_start_rad[j] + s * (traj->q_goal_rad[j] - traj->q_start_rad[j]);
    }
    st = sbms_kin_forward(model, q, &ws->dyn.kin);
    if (st == SBMS_OK) {
        st = sbms_dyn_mass(model, &ws->dyn.kin, &ws->dyn.mass);
    }
    if (st == SBMS_OK) {
        st = sbms_task_base_rate_jacobian(&ws->dyn.mass, Jbw);
    }
    if (st != SBMS_OK) {
        return st;
    }
    for (k = 0; k < 3; ++k) {
        sbms_real acc = SBMS_ZERO;
        for (j = 0; j < traj->n; ++j) {
            acc += Jbw[k][j] * (traj->q_goal_rad[j] - traj->q_start_rad[j]);
        }
        w[k] = acc;
    }
    return SBMS_OK;
}

/* smallest ellipsoid radius of the configuration in ws->dyn (kin and mass current) */
static sbms_status_t radius_here(sbms_task_ws_t *ws, sbms_real *r)
{
    sbms_status_t st = sbms_dyn_factor(&ws->dyn.mass);
    if (st == SBMS_OK) {
        st = sbms_jac_ee(&ws->dyn.kin, &ws->dyn.mass, &ws->jac);
    }
    if (st == SBMS_OK) {
        st = sbms_manip_ellipsoid(&ws->dyn.mass, &ws->jac, SBMS_MANIP_FREE_BASE, &ws->ell);
    }
    if (st == SBMS_OK) {
        *r = ws->ell.radii[0];
    }
    return st;
}

/* dquat/ds = 1/2 quat (x) (0, w), w in the current base frame */
static void quat_rate(sbms_real dq[4], const sbms_real q[4], const sbms_real w[3])
{
    const sbms_real wq[4] = {SBMS_ZERO, w[0], w[1], w[2]};
    int k;
    quat_mul(dq, q, wq);
    for (k = 0; k < 4; ++k) {
        dq[k] *= SBMS_HALF;
    }
}

sbms_status_t sbms_task_predict_joint_begin(sbms_task_joint_run_t *run, const sbms_model_t *model,
                                            const sbms_traj_t *traj, int steps)
{
    int k;
    if (run == 0 || model == 0 || traj == 0 || traj->n != model->n || steps < 1 || steps > 1024) {
        return SBMS_E_ARG;
    }
    run->model = model;
    run->traj = traj;
    run->steps = steps;
    run->h = SBMS_ONE / (sbms_real)steps;
    run->i = -1;
    run->done = 0;
    run->quat[0] = SBMS_R(1.0);
    for (k = 1; k < 4; ++k) {
        run->quat[k] = SBMS_ZERO;
    }
    for (k = 0; k < 3; ++k) {
        run->w1[k] = SBMS_ZERO;
    }
    return SBMS_OK;
}

sbms_status_t sbms_task_predict_joint_advance(sbms_task_joint_run_t *run, sbms_task_ws_t *ws,
                                              sbms_task_joint_pred_t *pred, int max_steps)
{
    const sbms_model_t *model;
    const sbms_traj_t *traj;
    sbms_real *quat, *w1, wm[3], w4[3], r, h;
    sbms_status_t st;
    int budget, k;

    if (run == 0 || ws == 0 || pred == 0 || run->model == 0 || max_steps < 1) {
        return SBMS_E_ARG;
    }
    model = run->model;
    traj = run->traj;
    quat = run->quat;
    w1 = run->w1;
    h = run->h;
    for (budget = 0; budget < max_steps && !run->done; ++budget) {
        const int i = run->i;
        sbms_real s0, s1, k1[4], k2[4], k3[4], k4[4], y[4];
        if (i < 0) {
            /* step -1: the start of the path */
            st = joint_path_rate(model, traj, SBMS_ZERO, ws, w1);
            if (st == SBMS_OK) {
                st = radius_here(ws, &r);
            }
            if (st != SBMS_OK) {
                return st;
            }
            pred->radius_min = r;
            pred->s_radius_min = SBMS_ZERO;
            run->i = 0;
            continue;
        }
        s0 = h * (sbms_real)i;
        s1 = (i + 1 == run->steps) ? SBMS_ONE : h * (sbms_real)(i + 1);
        st = joint_path_rate(model, traj, s0 + SBMS_HALF * h, ws, wm);
        if (st == SBMS_OK) {
            st = joint_path_rate(model, traj, s1, ws, w4);
        }
        if (st == SBMS_OK) {
            st = radius_here(ws, &r);
        }
        if (st != SBMS_OK) {
            return st;
        }
        if (r < pred->radius_min) {
            pred->radius_min = r;
            pred->s_radius_min = s1;
        }
        quat_rate(k1, quat, w1);
        for (k = 0; k < 4; ++k) {
            y[k] = quat[k] + SBMS_HALF * h * k1[k];
        }
        quat_rate(k2, y, wm);
        for (k = 0; k < 4; ++k) {
            y[k] = quat[k] + SBMS_HALF * h * k2[k];
        }
        quat_rate(k3, y, wm);
        for (k = 0; k < 4; ++k) {
            y[k] = quat[k] + h * k3[k];
        }
        quat_rate(k4, y, w4);
        for (k = 0; k < 4; ++k) {
            quat[k] += h / SBMS_R(6.0) * (k1[k] + SBMS_R(2.0) * (k2[k] + k3[k]) + k4[k]);
        }
        (void)quat_normalize(quat);
        for (k = 0; k < 3; ++k) {
            w1[k] = w4[k];
        }
        run->i = i + 1;
        if (run->i == run->steps) {
            run->done = 1;
        }
    }
    if (!run->done) {
        return SBMS_OK;
    }
    if (quat[0] < SBMS_ZERO) {
        for (k = 0; k < 4; ++k) {
            quat[k] = -quat[k];
        }
    }
    for (k = 0; k < 4; ++k) {
        pred->quat_b1_b0[k] = quat[k];
    }
    {
        const sbms_real vn = SBMS_SQRT(quat[1] * quat[1] + quat[2] * quat[2] + quat[3] * quat[3]);
        pred->angle_rad = SBMS_R(2.0) * SBMS_ATAN2(vn, quat[0]);
    }
    if (!sbms_la_all_finite(pred->quat_b1_b0, 4)) {
        return SBMS_E_NONFINITE;
    }
    return SBMS_OK;
}

sbms_status_t sbms_task_predict_joint_path(const sbms_model_t *model, const sbms_traj_t *traj,
                                           int steps, sbms_task_ws_t *ws,
                                           sbms_task_joint_pred_t *pred)
{
    sbms_task_joint_run_t run;
    sbms_status_t st;
    if (ws == 0 || pred == 0) {
        return SBMS_E_ARG;
    }
    st = sbms_task_predict_joint_begin(&run, model, traj, steps);
    if (st == SBMS_OK) {
        st = sbms_task_predict_joint_advance(&run, ws, pred, steps + 1);
    }
    return st;
}

/* ---- the line ----------------------------------------------------------------------- */

sbms_status_t sbms_task_quintic(sbms_real t_s, sbms_real duration_s, sbms_real *s,
                                sbms_real *sd, sbms_real *sdd)
{
    sbms_real x;
    if (s == 0 || sd == 0 || sdd == 0 || !(duration_s > SBMS_ZERO)) {
        return SBMS_E_ARG;
    }
    if (!isfinite(t_s) || !isfinite(duration_s)) {
        return SBMS_E_NONFINITE;
    }
    x = t_s / duration_s;
    if (x <= SBMS_ZERO) {
        *s = SBMS_ZERO;
        *sd = SBMS_ZERO;
        *sdd = SBMS_ZERO;
    } else if (x >= SBMS_ONE) {
        *s = SBMS_ONE;
        *sd = SBMS_ZERO;
        *sdd = SBMS_ZERO;
    } else {
        const sbms_real u = SBMS_ONE - x;
        *s = x * x * x * (SBMS_R(10.0) - SBMS_R(15.0) * x + SBMS_R(6.0) * x * x);
        *sd = SBMS_R(30.0) * x * x * u * u / duration_s;
        *sdd = SBMS_R(60.0) * x * u * (SBMS_ONE - SBMS_R(2.0) * x) / (duration_s * duration_s);
    }
    return SBMS_OK;
}

sbms_status_t sbms_task_line_plan(sbms_task_line_t *line, const sbms_real p0[3],
                                  const sbms_real quat0[4], const sbms_real p1[3],
                                  const sbms_real quat1[4], sbms_real duration_s)
{
    sbms_real a[4], b[4], ac[4], qe[4], rv[3], ang;
    int k;
    if (line == 0 || p0 == 0 || quat0 == 0 || p1 == 0) {
        return SBMS_E_ARG;
    }
    if (!sbms_la_all_finite(p0, 3) || !sbms_la_all_finite(p1, 3) || !sbms_la_all_finite(quat0, 4)
        || (quat1 != 0 && !sbms_la_all_finite(quat1, 4)) || !isfinite(duration_s)) {
        return SBMS_E_NONFINITE;
    }
    if (!(duration_s > SBMS_ZERO)) {
        return SBMS_E_ARG;
    }
    for (k = 0; k < 4; ++k) {
        a[k] = quat0[k];
        b[k] = (quat1 != 0) ? quat1[k] : quat0[k];
    }
    if (!quat_normalize(a) || !quat_normalize(b)) {
        return SBMS_E_ARG;
    }
    if (a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] < SBMS_ZERO) {
        for (k = 0; k < 4; ++k) {
            b[k] = -b[k];
        }
    }
    for (k = 0; k < 4; ++k) {
        ac[k] = (k == 0) ? a[0] : -a[k];
    }
    quat_mul(qe, b, ac);
    quat_to_rotvec(qe, rv);
    ang = SBMS_SQRT(v3_dot(rv, rv));
    for (k = 0; k < 3; ++k) {
        line->p0[k] = p0[k];
        line->p1[k] = p1[k];
        line->axis[k] = (ang > SBMS_R(1e-12)) ? rv[k] / ang : SBMS_ZERO;
    }
    for (k = 0; k < 4; ++k) {
        line->quat0[k] = a[k];
        line->quat1[k] = b[k];
    }
    line->angle_rad = (ang > SBMS_R(1e-12)) ? ang : SBMS_ZERO;
    line->duration_s = duration_s;
    return SBMS_OK;
}

sbms_status_t sbms_task_line_eval(const sbms_task_line_t *line, sbms_real t_s, sbms_real p[3],
                                  sbms_real quat[4], sbms_real xd[6], sbms_real xdd[6])
{
    sbms_real s, sd, sdd;
    sbms_status_t st;
    int k;
    if (line == 0) {
        return SBMS_E_ARG;
    }
    st = sbms_task_quintic(t_s, line->duration_s, &s, &sd, &sdd);
    if (st != SBMS_OK) {
        return st;
    }
    for (k = 0; k < 3; ++k) {
        const sbms_real dp = line->p1[k] - line->p0[k];
        if (p != 0) {
            p[k] = line->p0[k] + dp * s;
        }
        if (xd != 0) {
            xd[k] = dp * sd;
            xd[3 + k] = line->angle_rad * sd * line->axis[k];
        }
        if (xdd != 0) {
            xdd[k] = dp * sdd;
            xdd[3 + k] = line->angle_rad * sdd * line->axis[k];
        }
    }
    if (quat != 0) {
        const sbms_real half = SBMS_HALF * line->angle_rad * s;
        const sbms_real sh = SBMS_SIN(half);
        const sbms_real e[4] = {SBMS_COS(half), sh * line->axis[0], sh * line->axis[1], sh * line->axis[2]};
        quat_mul(quat, e, line->quat0);
        (void)quat_normalize(quat);
    }
    return SBMS_OK;
}
