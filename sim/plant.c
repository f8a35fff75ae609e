/**
 * @file plant.c
 * @brief Free-floating plant: floating-base articulated-body algorithm, fixed-step
 *        integrators, momentum and energy diagnostics.
 *
 * Internal spatial-vector order: [angular; linear] (Featherstone). The public interface
 * (plant.h) uses [linear; angular]; conversions happen only in sbms_plant_aba's entry and
 * exit and in the diagnostics.
 *
 * The articulated-body pass (sbms_plant_aba) works in base-frame coordinates with the base
 * CoM as reference point, the base frame taken as an inertial frame at the instant (its
 * spatial acceleration is then the time derivative of the base-frame twist components).
 * Its own kinematics: R_{j+1} = R_j Rot(k_j, q_j), p_j = r_j + R_j b_j,
 * r_{j+1} = p_j + R_{j+1} a_{j+1}; joint j's motion subspace is S_j = [z_j; p_j x z_j],
 * z_j = R_j k_j, whose rate in the inertial frame is v x S_j, so the velocity-product
 * term is v x S qd. All quantities share one frame, so a child's articulated inertia and
 * bias force add to its parent's without a transform.
 *
 * The momentum routine (sbms_plant_zero_momentum_twist) and the diagnostics use body
 * frames at the CoMs instead: for joint j (body j -> body j+1), in body-j coordinates,
 *   E_j = Rot(k_j, q_j)             rotation body j+1 -> body j
 *   d_j = b_j + E_j a_{j+1}         CoM j+1 relative to CoM j
 * so ^{j+1}X_j = (E_j, d_j) and the joint's motion subspace in body j+1 at its CoM is
 * S_j = [k_j; k_j x a_{j+1}] (the axis passes through the joint point, a_{j+1} behind the
 * CoM): two formulations of the same mechanics, which the momentum and energy tests hold
 * against each other.
 */
#include "plant.h"
#include "spatial_inline.h"

#include <math.h>
#include <string.h>

/* offsets in the flat state vector */
#define Y_P 0
#define Y_QUAT 3
#define Y_V 7
#define Y_W 10
#define Y_WORK 13
#define Y_Q 14
#define Y_QD(n) (14 + (n))

static int all_finite(const double *x, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        if (!isfinite(x[i])) {
            return 0;
        }
    }
    return 1;
}

/* The structure the articulated-body pass can use: coordinate joint axes, offsets along a
   coordinate axis, diagonal body inertias (exact zeros only, so the results are those of
   the general formulas up to rounding). */
static void classify_params(sbms_plant_params_t *pp)
{
    int i, j;
    for (j = 0; j < pp->n; ++j) {
        const double *k = pp->joint_axis[j];
        pp->joint_axis_index[j] = (k[1] == 0.0 && k[2] == 0.0) ? 0
                                  : (k[0] == 0.0 && k[2] == 0.0) ? 1
                                  : (k[0] == 0.0 && k[1] == 0.0) ? 2 : -1;
    }
    for (i = 0; i <= pp->n; ++i) {
        const double *a = pp->body_a[i], *b = pp->body_b[i];
        pp->body_a_index[i] = (a[1] == 0.0 && a[2] == 0.0) ? 0
                              : (a[0] == 0.0 && a[2] == 0.0) ? 1
                              : (a[0] == 0.0 && a[1] == 0.0) ? 2 : -1;
        pp->body_b_index[i] = (b[1] == 0.0 && b[2] == 0.0) ? 0
                              : (b[0] == 0.0 && b[2] == 0.0) ? 1
                              : (b[0] == 0.0 && b[1] == 0.0) ? 2 : -1;
    }
    for (i = 0; i <= pp->n; ++i) {
        const double *I = pp->body_inertia[i];
        pp->body_inertia_diagonal[i] = (I[1] == 0.0 && I[2] == 0.0 && I[5] == 0.0
                                        && I[3] == 0.0 && I[6] == 0.0 && I[7] == 0.0);
    }
}

/* The transform ^{j+1}X_j of joint j at angle qj. */
static void joint_xform(const sbms_plant_params_t *pp, int j, double qj, sbms_sp_xform_t *X)
{
    double t[3];
    sbms_sp_rot_axis_angle(X->E, pp->joint_axis[j], qj);
    sbms_sp_mat3_vec(t, X->E, pp->body_a[j + 1]);
    X->r[0] = pp->body_b[j][0] + t[0];
    X->r[1] = pp->body_b[j][1] + t[1];
    X->r[2] = pp->body_b[j][2] + t[2];
}

sbms_status_t sbms_plant_init(sbms_plant_t *plant, const sbms_model_t *model,
                              const sbms_plant_config_t *config)
{
    sbms_plant_params_t *pp;
    sbms_plant_state_t rest;
    int i, j, n;

    if (plant == NULL || model == NULL) {
        return SBMS_E_ARG;
    }
    if (config != NULL) {
        if (!(config->dt_s > 0.0) || !isfinite(config->dt_s)) {
            return SBMS_E_ARG;
        }
        if (config->integrator != SBMS_PLANT_RK4 && config->integrator != SBMS_PLANT_SEMI_EULER
            && config->integrator != SBMS_PLANT_EULER) {
            return SBMS_E_ARG;
        }
    }
    n = model->n;
    if (n < 1 || n > SBMS_MAX_DOF) {
        return SBMS_E_SIZE;
    }

    memset(plant, 0, sizeof *plant);
    pp = &plant->params;
    pp->n = n;

    /* bodies: mass, inertia (finite, positive definite), a, b */
    pp->mass_total_kg = 0.0;
    for (i = 0; i <= n; ++i) {
        double L[9];
        pp->body_mass_kg[i] = (double)model->body_mass[i];
        for (j = 0; j < 9; ++j) {
            pp->body_inertia[i][j] = (double)model->body_inertia[i][j];
        }
        for (j = 0; j < 3; ++j) {
            pp->body_a[i][j] = (i == 0) ? 0.0 : (double)model->body_a[i][j];
            pp->body_b[i][j] = (double)model->body_b[i][j];
        }
        if (!isfinite(pp->body_mass_kg[i]) || !(pp->body_mass_kg[i] > 0.0)
            || !all_finite(pp->body_inertia[i], 9) || !all_finite(pp->body_a[i], 3)
            || !all_finite(pp->body_b[i], 3) || !sbms_sp_chol(L, pp->body_inertia[i], 3)) {
            return SBMS_E_MODEL;
        }
        sbms_sp_inertia_com(pp->body_spatial[i], pp->body_mass_kg[i], pp->body_inertia[i]);
        pp->mass_total_kg += pp->body_mass_kg[i];
    }

    /* joints: unit axis and motion subspace [k; k x a_{j+1}] */
    for (j = 0; j < n; ++j) {
        double k[3], norm;
        for (i = 0; i < 3; ++i) {
            k[i] = (double)model->joint_axis[j][i];
        }
        norm = sqrt(sbms_sp_dot3(k, k));
        if (!isfinite(norm) || !(norm > 1e-9)) {
            return SBMS_E_MODEL;
        }
        for (i = 0; i < 3; ++i) {
            pp->joint_axis[j][i] = k[i] / norm;
            pp->joint_S[j][i] = pp->joint_axis[j][i];
        }
        sbms_sp_cross3(&pp->joint_S[j][3], pp->joint_axis[j], pp->body_a[j + 1]);
    }

    classify_params(pp);

    if (config != NULL) {
        plant->config = *config;
    } else {
        plant->config.dt_s = 1e-3;
        plant->config.integrator = SBMS_PLANT_RK4;
    }

    sbms_plant_state_rest(&rest);
    return sbms_plant_set_state(plant, &rest);
}

void sbms_plant_state_rest(sbms_plant_state_t *state)
{
    memset(state, 0, sizeof *state);
    state->quat_I_b[0] = 1.0;
}

sbms_status_t sbms_plant_set_state(sbms_plant_t *plant, const sbms_plant_state_t *state)
{
    double nq;
    int n, i;

    if (plant == NULL || state == NULL) {
        return SBMS_E_ARG;
    }
    n = plant->params.n;
    if (!all_finite(state->p_I_b, 3) || !all_finite(state->quat_I_b, 4)
        || !all_finite(state->v_b, 3) || !all_finite(state->w_b, 3)
        || !all_finite(state->q, n) || !all_finite(state->qd, n) || !isfinite(state->work_J)) {
        return SBMS_E_NONFINITE;
    }
    nq = sqrt(state->quat_I_b[0] * state->quat_I_b[0] + state->quat_I_b[1] * state->quat_I_b[1]
              + state->quat_I_b[2] * state->quat_I_b[2] + state->quat_I_b[3] * state->quat_I_b[3]);
    if (!(nq > 0.0)) {
        return SBMS_E_ARG;
    }

    memset(plant->y, 0, sizeof plant->y);
    for (i = 0; i < 3; ++i) {
        plant->y[Y_P + i] = state->p_I_b[i];
        plant->y[Y_V + i] = state->v_b[i];
        plant->y[Y_W + i] = state->w_b[i];
    }
    for (i = 0; i < 4; ++i) {
        plant->y[Y_QUAT + i] = state->quat_I_b[i] / nq;
    }
    plant->y[Y_WORK] = state->work_J;
    for (i = 0; i < n; ++i) {
        plant->y[Y_Q + i] = state->q[i];
        plant->y[Y_QD(n) + i] = state->qd[i];
    }
    plant->steps = 0;
    plant->flags = 0u;
    return SBMS_OK;
}

void sbms_plant_get_state(const sbms_plant_t *plant, sbms_plant_state_t *state)
{
    const int n = plant->params.n;
    int i;

    memset(state, 0, sizeof *state);
    for (i = 0; i < 3; ++i) {
        state->p_I_b[i] = plant->y[Y_P + i];
        state->v_b[i] = plant->y[Y_V + i];
        state->w_b[i] = plant->y[Y_W + i];
    }
    for (i = 0; i < 4; ++i) {
        state->quat_I_b[i] = plant->y[Y_QUAT + i];
    }
    state->work_J = plant->y[Y_WORK];
    for (i = 0; i < n; ++i) {
        state->q[i] = plant->y[Y_Q + i];
        state->qd[i] = plant->y[Y_QD(n) + i];
    }
}

double sbms_plant_time_s(const sbms_plant_t *plant)
{
    return (double)plant->steps * plant->config.dt_s;
}

sbms_status_t sbms_plant_zero_momentum_twist(const sbms_plant_params_t *params,
                                             const double q[], const double qd[],
                                             double base_twist[6])
{
    sbms_sp_xform_t X[SBMS_MAX_BODIES];
    double v[SBMS_MAX_BODIES][6];
    double Ic[SBMS_MAX_BODIES][36];
    double h[SBMS_MAX_BODIES][6];
    double L[36], t6[6], nu[6];
    int n, i, k;

    if (params == NULL || q == NULL || qd == NULL || base_twist == NULL) {
        return SBMS_E_ARG;
    }
    n = params->n;
    if (!all_finite(q, n) || !all_finite(qd, n)) {
        return SBMS_E_NONFINITE;
    }

    /* outward: body velocities caused by qd alone (base at rest), body momenta I v */
    memset(v[0], 0, sizeof v[0]);
    for (i = 0; i <= n; ++i) {
        if (i > 0) {
            joint_xform(params, i - 1, q[i - 1], &X[i]);
            sbms_sp_xform_motion(v[i], &X[i], v[i - 1]);
            for (k = 0; k < 6; ++k) {
                v[i][k] += params->joint_S[i - 1][k] * qd[i - 1];
            }
        }
        memcpy(Ic[i], params->body_spatial[i], sizeof Ic[i]);
        sbms_sp_inertia_com_vec(h[i], params->body_mass_kg[i], params->body_inertia[i], v[i]);
    }
    /* inward: composite inertias and momenta, expressed at the base */
    for (i = n; i >= 1; --i) {
        sbms_sp_xform_inertia_t_add(Ic[i - 1], &X[i], Ic[i]);
        sbms_sp_xform_force_t(t6, &X[i], h[i]);
        for (k = 0; k < 6; ++k) {
            h[i - 1][k] += t6[k];
        }
    }
    /* total momentum Ic_0 nu + h_0 = 0 */
    if (!sbms_sp_chol6(L, Ic[0])) {
        return SBMS_E_NOT_PD;
    }
    for (k = 0; k < 6; ++k) {
        t6[k] = -h[0][k];
    }
    sbms_sp_chol6_solve(nu, L, t6);
    /* [w; v] -> [v; w] */
    for (k = 0; k < 3; ++k) {
        base_twist[k] = nu[3 + k];
        base_twist[3 + k] = nu[k];
    }
    return SBMS_OK;
}

/* res = R d for a body offset d; along a coordinate axis (index m >= 0) a column of R */
static inline void rot_offset(double res[3], const double R[9], const double d[3], int m)
{
    if (m >= 0) {
        res[0] = R[m] * d[m];
        res[1] = R[3 + m] * d[m];
        res[2] = R[6 + m] * d[m];
    } else {
        sp_mat3_vec(res, R, d);
    }
}

/* res = A x for a symmetric 6 x 6 A, as the sum of its rows (= columns) weighted by x */
static inline void sym6_vec(double res[6], const double A[36], const double x[6])
{
    double r0 = 0.0, r1 = 0.0, r2 = 0.0, r3 = 0.0, r4 = 0.0, r5 = 0.0;
    int j;
    for (j = 0; j < 6; ++j) {
        const double *a = A + 6 * j;
        const double xj = x[j];
        r0 += a[0] * xj;
        r1 += a[1] * xj;
        r2 += a[2] * xj;
        r3 += a[3] * xj;
        r4 += a[4] * xj;
        r5 += a[5] * xj;
    }
    res[0] = r0;
    res[1] = r1;
    res[2] = r2;
    res[3] = r3;
    res[4] = r4;
    res[5] = r5;
}

/*
 * The spatial inertia at the base CoM, in base coordinates, of a body with mass m, CoM c
 * and rotational inertia Ic about its CoM (base coordinates), [angular; linear]:
 *   I = [Ic + m cx cx^T, m cx; m cx^T, m E],  cx = [c]x.
 */
static void inertia_at_origin(double I[36], double m, const double c[3], const double Ic[9])
{
    const double h0 = m * c[0], h1 = m * c[1], h2 = m * c[2];
    const double hc = h0 * c[0] + h1 * c[1] + h2 * c[2];
    /* Ic + m (|c|^2 E - c c^T), symmetric */
    I[0] = Ic[0] + (hc - h0 * c[0]);
    I[1] = Ic[1] - h0 * c[1];
    I[2] = Ic[2] - h0 * c[2];
    I[7] = Ic[4] + (hc - h1 * c[1]);
    I[8] = Ic[5] - h1 * c[2];
    I[14] = Ic[8] + (hc - h2 * c[2]);
    I[6] = I[1];
    I[12] = I[2];
    I[13] = I[8];
    /* m cx (upper right) and its transpose (lower left), m E */
    I[3] = 0.0;  I[4] = -h2; I[5] = h1;
    I[9] = h2;   I[10] = 0.0; I[11] = -h0;
    I[15] = -h1; I[16] = h0; I[17] = 0.0;
    I[18] = 0.0; I[19] = h2; I[20] = -h1;
    I[24] = -h2; I[25] = 0.0; I[26] = h0;
    I[30] = h1;  I[31] = -h0; I[32] = 0.0;
    I[21] = m;   I[22] = 0.0; I[23] = 0.0;
    I[27] = 0.0; I[28] = m;   I[29] = 0.0;
    I[33] = 0.0; I[34] = 0.0; I[35] = m;
}

/* sbms_plant_aba on inputs already checked */
static sbms_status_t aba_checked(const sbms_plant_params_t *params, const double q[],
                                 const double qd[], const double base_twist[6],
                                 const double tau[], const double *sin_q, const double *cos_q,
                                 sbms_plant_aba_t *aba)
{
    const int n = params->n;
    double R[9], r[3], t6[6], a0[6];
    int i, j, k;

    /* pass 1 (outward): the plant's own kinematics (R_{j+1} = R_j Rot(k_j, q_j),
       p_j = r_j + R_j b_j, r_{j+1} = p_j + R_{j+1} a_{j+1}), the motion subspace of each
       joint at the base CoM S = [z; p x z], velocities, velocity-product accelerations
       v x S qd, body inertias and rigid-body bias forces v x* (I v) */
    for (k = 0; k < 9; ++k) {
        R[k] = (k % 4 == 0) ? 1.0 : 0.0;
    }
    r[0] = r[1] = r[2] = 0.0;
    for (k = 0; k < 3; ++k) {
        aba->v[0][k] = base_twist[3 + k];
        aba->v[0][3 + k] = base_twist[k];
    }
    memset(aba->c[0], 0, sizeof aba->c[0]);
    for (i = 0; i <= n; ++i) {
        double Ic[9], RI[9];
        if (i > 0) {
            double E[9], Rn[9], t[3], p[3], vJ[6];
            double *S = aba->S[i];
            j = i - 1;
            rot_offset(t, R, params->body_b[j], params->body_b_index[j]);
            for (k = 0; k < 3; ++k) {
                p[k] = r[k] + t[k];
            }
            if (params->joint_axis_index[j] >= 0) {
                const int m = params->joint_axis_index[j];
                const double km = params->joint_axis[j][m];
                S[0] = R[m] * km;
                S[1] = R[3 + m] * km;
                S[2] = R[6 + m] * km;
            } else {
                sp_mat3_vec(S, R, params->joint_axis[j]);
            }
            sp_cross3(S + 3, p, S);
            if (params->joint_axis_index[j] >= 0) {
                /* Rot(+-e_m, q) turns the two other columns ca, cb of R into each other */
                const int m = params->joint_axis_index[j];
                const int ca = (m == 2) ? 0 : m + 1, cb = (m == 0) ? 2 : m - 1;
                const double sn = ((sin_q != NULL) ? sin_q[j] : sin(q[j])) * params->joint_axis[j][m];
                const double cs = (cos_q != NULL) ? cos_q[j] : cos(q[j]);
                for (k = 0; k < 3; ++k) {
                    const double ra = R[3 * k + ca], rb = R[3 * k + cb];
                    R[3 * k + ca] = cs * ra + sn * rb;
                    R[3 * k + cb] = cs * rb - sn * ra;
                }
            } else {
                if (sin_q != NULL) {
                    sp_rot_axis_sc(E, params->joint_axis[j], sin_q[j], cos_q[j]);
                } else {
                    sp_rot_axis_angle(E, params->joint_axis[j], q[j]);
                }
                sp_mat3_mul(Rn, R, E);
                memcpy(R, Rn, sizeof R);
            }
            rot_offset(t, R, params->body_a[i], params->body_a_index[i]);
            for (k = 0; k < 3; ++k) {
                r[k] = p[k] + t[k];
            }
            for (k = 0; k < 6; ++k) {
                vJ[k] = S[k] * qd[j];
                aba->v[i][k] = aba->v[i - 1][k] + vJ[k];
            }
            sp_cross_motion(aba->c[i], aba->v[i], vJ);
        }
        /* R I_body R^T (symmetric: the upper triangle, mirrored) */
        if (params->body_inertia_diagonal[i]) {
            const double *Ib = params->body_inertia[i];
            for (k = 0; k < 3; ++k) {
                RI[3 * k] = R[3 * k] * Ib[0];
                RI[3 * k + 1] = R[3 * k + 1] * Ib[4];
                RI[3 * k + 2] = R[3 * k + 2] * Ib[8];
            }
        } else {
            sp_mat3_mul(RI, R, params->body_inertia[i]);
        }
        Ic[0] = RI[0] * R[0] + RI[1] * R[1] + RI[2] * R[2];
        Ic[1] = RI[0] * R[3] + RI[1] * R[4] + RI[2] * R[5];
        Ic[2] = RI[0] * R[6] + RI[1] * R[7] + RI[2] * R[8];
        Ic[4] = RI[3] * R[3] + RI[4] * R[4] + RI[5] * R[5];
        Ic[5] = RI[3] * R[6] + RI[4] * R[7] + RI[5] * R[8];
        Ic[8] = RI[6] * R[6] + RI[7] * R[7] + RI[8] * R[8];
        Ic[3] = Ic[1];
        Ic[6] = Ic[2];
        Ic[7] = Ic[5];
        inertia_at_origin(aba->IA[i], params->body_mass_kg[i], r, Ic);
        {
            /* momentum I v = [Io w + h x v; m v - h x w], Io and h from I's blocks */
            const double *I = aba->IA[i], *w = aba->v[i], *vl = aba->v[i] + 3;
            const double h0 = I[16], h1 = I[5], h2 = I[9], m = I[21];
            t6[0] = I[0] * w[0] + I[1] * w[1] + I[2] * w[2] + (h1 * vl[2] - h2 * vl[1]);
            t6[1] = I[6] * w[0] + I[7] * w[1] + I[8] * w[2] + (h2 * vl[0] - h0 * vl[2]);
            t6[2] = I[12] * w[0] + I[13] * w[1] + I[14] * w[2] + (h0 * vl[1] - h1 * vl[0]);
            t6[3] = m * vl[0] - (h1 * w[2] - h2 * w[1]);
            t6[4] = m * vl[1] - (h2 * w[0] - h0 * w[2]);
            t6[5] = m * vl[2] - (h0 * w[1] - h1 * w[0]);
        }
        sp_cross_force(aba->pA[i], aba->v[i], t6);
    }

    /* pass 2 (inward): articulated inertias and bias forces, each joint eliminated in turn;
       all in one frame, so a child's adds to its parent's as it is */
    for (i = n; i >= 1; --i) {
        const double *S = aba->S[i];
        const double *c = aba->c[i];
        double *IA = aba->IA[i];
        double *U = aba->U[i];
        double IAc[6], Dinv, uc;
        sym6_vec(U, IA, S);
        sym6_vec(IAc, IA, c);
        aba->D[i] = sp_dot6(S, U);
        if (!(aba->D[i] > 0.0) || !isfinite(aba->D[i])) {
            return SBMS_E_NOT_PD;
        }
        Dinv = 1.0 / aba->D[i];
        aba->u[i] = tau[i - 1] - sp_dot6(S, aba->pA[i]);
        /* p^a = p^A + I^a c + U D^-1 u with I^a = I^A - U D^-1 U^T:
               p^a = p^A + I^A c + U D^-1 (u - U^T c) */
        uc = (aba->u[i] - sp_dot6(U, c)) * Dinv;
        for (k = 0; k < 6; ++k) {
            aba->pA[i - 1][k] += aba->pA[i][k] + IAc[k] + U[k] * uc;
        }
        /* I^A_{i-1} += I^A - U D^-1 U^T */
        {
            double *restrict P = aba->IA[i - 1];
            const double *restrict Ac = IA;
            /* symmetric: the lower triangle, then mirrored */
            {
                const double w0 = U[0] * Dinv, w1 = U[1] * Dinv, w2 = U[2] * Dinv;
                const double w3 = U[3] * Dinv, w4 = U[4] * Dinv, w5 = U[5] * Dinv;
                P[0] += Ac[0] - w0 * U[0];
                P[6] += Ac[6] - w1 * U[0];
                P[7] += Ac[7] - w1 * U[1];
                P[12] += Ac[12] - w2 * U[0];
                P[13] += Ac[13] - w2 * U[1];
                P[14] += Ac[14] - w2 * U[2];
                P[18] += Ac[18] - w3 * U[0];
                P[19] += Ac[19] - w3 * U[1];
                P[20] += Ac[20] - w3 * U[2];
                P[21] += Ac[21] - w3 * U[3];
                P[24] += Ac[24] - w4 * U[0];
                P[25] += Ac[25] - w4 * U[1];
                P[26] += Ac[26] - w4 * U[2];
                P[27] += Ac[27] - w4 * U[3];
                P[28] += Ac[28] - w4 * U[4];
                P[30] += Ac[30] - w5 * U[0];
                P[31] += Ac[31] - w5 * U[1];
                P[32] += Ac[32] - w5 * U[2];
                P[33] += Ac[33] - w5 * U[3];
                P[34] += Ac[34] - w5 * U[4];
                P[35] += Ac[35] - w5 * U[5];
            }
            P[1] = P[6];
            P[2] = P[12];
            P[3] = P[18];
            P[4] = P[24];
            P[5] = P[30];
            P[8] = P[13];
            P[9] = P[19];
            P[10] = P[25];
            P[11] = P[31];
            P[15] = P[20];
            P[16] = P[26];
            P[17] = P[32];
            P[22] = P[27];
            P[23] = P[33];
            P[29] = P[34];
        }
    }

    /* floating base: I^A_0 a_0 + p^A_0 = 0 (no external force) */
    if (!sbms_sp_chol6(aba->L0, aba->IA[0])) {
        return SBMS_E_NOT_PD;
    }
    for (k = 0; k < 6; ++k) {
        t6[k] = -aba->pA[0][k];
    }
    sbms_sp_chol6_solve(a0, aba->L0, t6);
    memcpy(aba->a[0], a0, sizeof a0);

    /* pass 3 (outward): joint accelerations and body accelerations */
    for (i = 1; i <= n; ++i) {
        const double *S = aba->S[i];
        double ap[6];
        double qdd;
        for (k = 0; k < 6; ++k) {
            ap[k] = aba->a[i - 1][k] + aba->c[i][k];
        }
        qdd = (aba->u[i] - sp_dot6(aba->U[i], ap)) / aba->D[i];
        aba->qdd[i - 1] = qdd;
        for (k = 0; k < 6; ++k) {
            aba->a[i][k] = ap[k] + S[k] * qdd;
        }
    }

    /* the spatial acceleration of the base at its CoM in base coordinates is the time
       derivative of its body-frame twist components: [w_dot; v_dot] -> [v_dot; w_dot] */
    for (k = 0; k < 3; ++k) {
        aba->base_accel[k] = a0[3 + k];
        aba->base_accel[3 + k] = a0[k];
    }
    return SBMS_OK;
}

sbms_status_t sbms_plant_aba(const sbms_plant_params_t *params, const double q[],
                             const double qd[], const double base_twist[6],
                             const double tau[], sbms_plant_aba_t *aba)
{
    int n;
    if (params == NULL || q == NULL || qd == NULL || base_twist == NULL || tau == NULL
        || aba == NULL) {
        return SBMS_E_ARG;
    }
    n = params->n;
    if (!all_finite(q, n) || !all_finite(qd, n) || !all_finite(base_twist, 6)
        || !all_finite(tau, n)) {
        return SBMS_E_NONFINITE;
    }
    return aba_checked(params, q, qd, base_twist, tau, NULL, NULL, aba);
}

/* Time derivative of the flat state y under joint torques tau held constant (tau checked
   by sbms_plant_step; the twist and the joint state of y here, in one pass each). */
static sbms_status_t state_deriv(const sbms_plant_params_t *pp, const double *y,
                                 const double tau[], const double *sin_q, const double *cos_q,
                                 double *ydot, sbms_plant_aba_t *aba)
{
    const int n = pp->n;
    const double *quat = y + Y_QUAT;
    double R[9], w_quat[4], qdot[4], twist[6];
    sbms_status_t st;
    int k;

    /* base pose: p_dot = R v_b, quat_dot = 1/2 quat (x) (0, w_b) */
    sbms_sp_quat_to_rot(R, quat);
    sbms_sp_mat3_vec(ydot + Y_P, R, y + Y_V);
    w_quat[0] = 0.0;
    w_quat[1] = y[Y_W];
    w_quat[2] = y[Y_W + 1];
    w_quat[3] = y[Y_W + 2];
    sbms_sp_quat_mul(qdot, quat, w_quat);
    for (k = 0; k < 4; ++k) {
        ydot[Y_QUAT + k] = 0.5 * qdot[k];
    }

    /* twist and joint rates: the articulated-body algorithm */
    for (k = 0; k < 3; ++k) {
        twist[k] = y[Y_V + k];
        twist[3 + k] = y[Y_W + k];
    }
    if (!all_finite(y + Y_V, 6) || !all_finite(y + Y_Q, 2 * n)) {
        return SBMS_E_NONFINITE;
    }
    st = aba_checked(pp, y + Y_Q, y + Y_QD(n), twist, tau, sin_q, cos_q, aba);
    if (st != SBMS_OK) {
        return st;
    }
    for (k = 0; k < 3; ++k) {
        ydot[Y_V + k] = aba->base_accel[k];
        ydot[Y_W + k] = aba->base_accel[3 + k];
    }

    /* work: power of the joint torques */
    ydot[Y_WORK] = 0.0;
    for (k = 0; k < n; ++k) {
        ydot[Y_WORK] += tau[k] * y[Y_QD(n) + k];
        ydot[Y_Q + k] = y[Y_QD(n) + k];
        ydot[Y_QD(n) + k] = aba->qdd[k];
    }
    return SBMS_OK;
}

/* sin and cos of q0 + d from those of q0, for the small stage offsets d of a step: the
   angle-addition formulas with the Taylor series of sin d and cos d (|d| <= 0.01: the first
   term left out is below 1e-21 relative), else libm */
static void stage_sincos(int n, const double *s0, const double *c0, const double *q0,
                         const double *d, double scale, double *s, double *c)
{
    int j;
    for (j = 0; j < n; ++j) {
        const double dj = scale * d[j];
        double sd, cd;
        if (fabs(dj) <= 0.01) {
            const double z = dj * dj;
            sd = dj * (1.0 - z * (1.0 / 6.0) * (1.0 - z * (1.0 / 20.0) * (1.0 - z * (1.0 / 42.0))));
            cd = 1.0 - z * 0.5 * (1.0 - z * (1.0 / 12.0) * (1.0 - z * (1.0 / 30.0) * (1.0 - z * (1.0 / 56.0))));
        } else {
            s[j] = sin(q0[j] + dj);
            c[j] = cos(q0[j] + dj);
            continue;
        }
        s[j] = s0[j] * cd + c0[j] * sd;
        c[j] = c0[j] * cd - s0[j] * sd;
    }
}

static sbms_status_t step_rk4(sbms_plant_t *plant, const double tau[])
{
    const sbms_plant_params_t *pp = &plant->params;
    const int n = pp->n;
    const int ny = SBMS_PLANT_NY(n);
    const double h = plant->config.dt_s;
    double k1[SBMS_PLANT_NY_MAX], k2[SBMS_PLANT_NY_MAX], k3[SBMS_PLANT_NY_MAX];
    double k4[SBMS_PLANT_NY_MAX], yt[SBMS_PLANT_NY_MAX];
    /* sin and cos of the joint angles at the start of the step and at a stage: one libm
       pair per joint and step */
    double s0[SBMS_MAX_DOF], c0[SBMS_MAX_DOF], s[SBMS_MAX_DOF], c[SBMS_MAX_DOF];
    double *y = plant->y;
    sbms_status_t st;
    int i;

    for (i = 0; i < n; ++i) {
        s0[i] = sin(y[Y_Q + i]);
        c0[i] = cos(y[Y_Q + i]);
    }
    st = state_deriv(pp, y, tau, s0, c0, k1, &plant->aba);
    if (st != SBMS_OK) {
        return st;
    }
    for (i = 0; i < ny; ++i) {
        yt[i] = y[i] + 0.5 * h * k1[i];
    }
    stage_sincos(n, s0, c0, y + Y_Q, k1 + Y_Q, 0.5 * h, s, c);
    st = state_deriv(pp, yt, tau, s, c, k2, &plant->aba);
    if (st != SBMS_OK) {
        return st;
    }
    for (i = 0; i < ny; ++i) {
        yt[i] = y[i] + 0.5 * h * k2[i];
    }
    stage_sincos(n, s0, c0, y + Y_Q, k2 + Y_Q, 0.5 * h, s, c);
    st = state_deriv(pp, yt, tau, s, c, k3, &plant->aba);
    if (st != SBMS_OK) {
        return st;
    }
    for (i = 0; i < ny; ++i) {
        yt[i] = y[i] + h * k3[i];
    }
    stage_sincos(n, s0, c0, y + Y_Q, k3 + Y_Q, h, s, c);
    st = state_deriv(pp, yt, tau, s, c, k4, &plant->aba);
    if (st != SBMS_OK) {
        return st;
    }
    for (i = 0; i < ny; ++i) {
        y[i] += (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    return SBMS_OK;
}

static sbms_status_t step_euler(sbms_plant_t *plant, const double tau[], int semi_implicit)
{
    const sbms_plant_params_t *pp = &plant->params;
    const int n = pp->n;
    const int ny = SBMS_PLANT_NY(n);
    const double h = plant->config.dt_s;
    double f[SBMS_PLANT_NY_MAX];
    double *y = plant->y;
    sbms_status_t st;
    int i;

    st = state_deriv(pp, y, tau, NULL, NULL, f, &plant->aba);
    if (st != SBMS_OK) {
        return st;
    }
    if (!semi_implicit) {
        for (i = 0; i < ny; ++i) {
            y[i] += h * f[i];
        }
        return SBMS_OK;
    }

    /* semi-implicit: velocities first (v_b, w_b, qd), then positions and work from the new
       velocities, at the old attitude */
    {
        double R[9], dp[3], w_quat[4], qdot[4], power = 0.0;
        for (i = 0; i < 6; ++i) {
            y[Y_V + i] += h * f[Y_V + i];
        }
        for (i = 0; i < n; ++i) {
            y[Y_QD(n) + i] += h * f[Y_QD(n) + i];
        }
        sbms_sp_quat_to_rot(R, y + Y_QUAT);
        sbms_sp_mat3_vec(dp, R, y + Y_V);
        w_quat[0] = 0.0;
        w_quat[1] = y[Y_W];
        w_quat[2] = y[Y_W + 1];
        w_quat[3] = y[Y_W + 2];
        sbms_sp_quat_mul(qdot, y + Y_QUAT, w_quat);
        for (i = 0; i < 3; ++i) {
            y[Y_P + i] += h * dp[i];
        }
        for (i = 0; i < 4; ++i) {
            y[Y_QUAT + i] += 0.5 * h * qdot[i];
        }
        for (i = 0; i < n; ++i) {
            y[Y_Q + i] += h * y[Y_QD(n) + i];
            power += tau[i] * y[Y_QD(n) + i];
        }
        y[Y_WORK] += h * power;
    }
    return SBMS_OK;
}

sbms_status_t sbms_plant_step(sbms_plant_t *plant, const double tau[])
{
    double y_saved[SBMS_PLANT_NY_MAX];
    double nq;
    sbms_status_t st;
    int ny, i;

    if (plant == NULL || tau == NULL) {
        return SBMS_E_ARG;
    }
    plant->flags = 0u;
    if (!all_finite(tau, plant->params.n)) {
        plant->flags |= SBMS_PLANT_FLAG_TAU_REJECTED;
        plant->tau_rejected++;
        return SBMS_E_NONFINITE;
    }
    ny = SBMS_PLANT_NY(plant->params.n);
    memcpy(y_saved, plant->y, (size_t)ny * sizeof y_saved[0]);

    switch (plant->config.integrator) {
    case SBMS_PLANT_SEMI_EULER:
        st = step_euler(plant, tau, 1);
        break;
    case SBMS_PLANT_EULER:
        st = step_euler(plant, tau, 0);
        break;
    case SBMS_PLANT_RK4:
    default:
        st = step_rk4(plant, tau);
        break;
    }

    /* renormalize the attitude; undo the step if anything became non-finite */
    nq = sqrt(plant->y[Y_QUAT] * plant->y[Y_QUAT] + plant->y[Y_QUAT + 1] * plant->y[Y_QUAT + 1]
              + plant->y[Y_QUAT + 2] * plant->y[Y_QUAT + 2]
              + plant->y[Y_QUAT + 3] * plant->y[Y_QUAT + 3]);
    if (st == SBMS_OK && (!(nq > 0.0) || !isfinite(nq))) {
        st = SBMS_E_NONFINITE;
    }
    if (st == SBMS_OK) {
        for (i = 0; i < 4; ++i) {
            plant->y[Y_QUAT + i] /= nq;
        }
        if (!all_finite(plant->y, ny)) {
            st = SBMS_E_NONFINITE;
        }
    }
    if (st != SBMS_OK) {
        memcpy(plant->y, y_saved, (size_t)ny * sizeof y_saved[0]);
        plant->flags |= SBMS_PLANT_FLAG_DIVERGED;
        plant->diverged++;
        return st;
    }
    plant->steps++;
    return SBMS_OK;
}

void sbms_plant_hold_step(sbms_plant_t *plant)
{
    if (plant != NULL) {
        plant->steps++;
    }
}

sbms_status_t sbms_plant_diagnose(const sbms_plant_t *plant, sbms_plant_diag_t *diag)
{
    const sbms_plant_params_t *pp;
    const double *y;
    double R_I_b[9], R_I_i[9], R_b_i[SBMS_MAX_BODIES][9], r_b_i[SBMS_MAX_BODIES][3];
    double v[SBMS_MAX_BODIES][6];
    int n, i, k;

    if (plant == NULL || diag == NULL) {
        return SBMS_E_ARG;
    }
    pp = &plant->params;
    y = plant->y;
    n = pp->n;
    memset(diag, 0, sizeof *diag);

    /* kinematics and body velocities (body coordinates), base frame as reference */
    memset(R_b_i[0], 0, sizeof R_b_i[0]);
    R_b_i[0][0] = R_b_i[0][4] = R_b_i[0][8] = 1.0;
    memset(r_b_i[0], 0, sizeof r_b_i[0]);
    for (k = 0; k < 3; ++k) {
        v[0][k] = y[Y_W + k];
        v[0][3 + k] = y[Y_V + k];
    }
    for (i = 1; i <= n; ++i) {
        sbms_sp_xform_t X;
        double d[3];
        joint_xform(pp, i - 1, y[Y_Q + i - 1], &X);
        sbms_sp_mat3_mul(R_b_i[i], R_b_i[i - 1], X.E);
        sbms_sp_mat3_vec(d, R_b_i[i - 1], X.r);
        for (k = 0; k < 3; ++k) {
            r_b_i[i][k] = r_b_i[i - 1][k] + d[k];
        }
        sbms_sp_xform_motion(v[i], &X, v[i - 1]);
        for (k = 0; k < 6; ++k) {
            v[i][k] += pp->joint_S[i - 1][k] * y[Y_QD(n) + i - 1];
        }
    }

    /* momenta in the inertial frame, energy */
    sbms_sp_quat_to_rot(R_I_b, y + Y_QUAT);
    for (i = 0; i <= n; ++i) {
        double r_I[3], rdot_I[3], Iw[3], L_I[3], P_I[3], rxP[3], t[3];
        double Lnorm, Pnorm;
        sbms_sp_mat3_mul(R_I_i, R_I_b, R_b_i[i]);
        sbms_sp_mat3_vec(t, R_I_b, r_b_i[i]);
        for (k = 0; k < 3; ++k) {
            r_I[k] = y[Y_P + k] + t[k];
        }
        sbms_sp_mat3_vec(rdot_I, R_I_i, v[i] + 3);
        sbms_sp_mat3_vec(Iw, pp->body_inertia[i], v[i]);
        sbms_sp_mat3_vec(L_I, R_I_i, Iw);
        for (k = 0; k < 3; ++k) {
            P_I[k] = pp->body_mass_kg[i] * rdot_I[k];
        }
        sbms_sp_cross3(rxP, r_I, P_I);
        for (k = 0; k < 3; ++k) {
            L_I[k] += rxP[k];
            diag->momentum_I[k] += P_I[k];
            diag->momentum_I[3 + k] += L_I[k];
        }
        Pnorm = sqrt(sbms_sp_dot3(P_I, P_I));
        Lnorm = sqrt(sbms_sp_dot3(L_I, L_I));
        if (Pnorm > diag->body_lin_max) {
            diag->body_lin_max = Pnorm;
        }
        if (Lnorm > diag->body_ang_max) {
            diag->body_ang_max = Lnorm;
        }
        diag->energy_J += 0.5 * (sbms_sp_dot3(v[i], Iw)
                                 + pp->body_mass_kg[i] * sbms_sp_dot3(v[i] + 3, v[i] + 3));
    }
    diag->work_J = y[Y_WORK];
    return SBMS_OK;
}

const char *sbms_plant_integrator_str(sbms_plant_integrator_t integrator)
{
    switch (integrator) {
    case SBMS_PLANT_RK4:
        return "rk4";
    case SBMS_PLANT_SEMI_EULER:
        return "semi-euler";
    case SBMS_PLANT_EULER:
        return "euler";
    default:
        return "?";
    }
}

sbms_status_t sbms_plant_add_payload(sbms_plant_t *plant, double mass_kg, const double com_m[3],
                                    const double inertia[9])
{
    sbms_plant_params_t *pp;
    double m, mt, e[3], c[3], d[3], I[9], L[9];
    int i, j, last;

    if (plant == NULL || com_m == NULL || inertia == NULL || !isfinite(mass_kg) || mass_kg < 0.0
        || mass_kg > 1e6 || !all_finite(com_m, 3) || !all_finite(inertia, 9)) {
        return SBMS_E_ARG;
    }
    for (i = 0; i < 3; ++i) {
        if (fabs(com_m[i]) > 1e3) {
            return SBMS_E_ARG;
        }
    }
    pp = &plant->params;
    last = pp->n;
    m = pp->body_mass_kg[last];
    mt = m + mass_kg;

    /* the payload's centre from the link's old CoM: e = b + com; the new CoM moves by
       c = mp e / (m + mp); the payload sits at d = e - c from it */
    for (i = 0; i < 3; ++i) {
        e[i] = pp->body_b[last][i] + com_m[i];
        c[i] = mass_kg * e[i] / mt;
        d[i] = e[i] - c[i];
    }
    /* parallel axis: I' = I + m (|c|^2 E - c c^T) + I_p + mp (|d|^2 E - d d^T) */
    {
        const double cc = sbms_sp_dot3(c, c);
        const double dd = sbms_sp_dot3(d, d);
        for (i = 0; i < 3; ++i) {
            for (j = 0; j < 3; ++j) {
                const double eye = (i == j) ? 1.0 : 0.0;
                I[3 * i + j] = pp->body_inertia[last][3 * i + j] + m * (cc * eye - c[i] * c[j])
                               + inertia[3 * i + j] + mass_kg * (dd * eye - d[i] * d[j]);
            }
        }
    }
    if (!all_finite(I, 9) || !sbms_sp_chol(L, I, 3)) {
        return SBMS_E_NOT_PD;
    }

    pp->body_mass_kg[last] = mt;
    memcpy(pp->body_inertia[last], I, sizeof I);
    /* the joint and the end-effector point stay where they were: a += c, b -= c */
    for (i = 0; i < 3; ++i) {
        pp->body_a[last][i] += c[i];
        pp->body_b[last][i] -= c[i];
    }
    sbms_sp_inertia_com(pp->body_spatial[last], mt, I);
    pp->mass_total_kg += mass_kg;
    sbms_sp_cross3(&pp->joint_S[last - 1][3], pp->joint_axis[last - 1], pp->body_a[last]);
    classify_params(pp);
    return SBMS_OK;
}

sbms_status_t sbms_plant_add_tip_mass(sbms_plant_t *plant, double mass_kg, const double inertia[9])
{
    static const double at_ee[3] = {0.0, 0.0, 0.0};
    return sbms_plant_add_payload(plant, mass_kg, at_ee, inertia);
}
