/*
 * dyn.c - free-floating dynamics in the base frame.
 *
 * Internal spatial vectors are [angular; linear] (Featherstone's order), expressed in the
 * base frame with the base CoM as reference point; public outputs are [linear; angular].
 * At the instant of evaluation the base frame is taken as an inertial frame, so the usual
 * fixed-frame recursions apply, and the base quasi-acceleration (time derivative of the
 * base-frame twist) equals the base spatial acceleration.
 *
 * Composite-rigid-body pass (sbms_dyn_mass): for joint j with unit twist s_j = [z_j; p_j x z_j]
 * and composite inertia IC of the bodies it moves, F_j = IC s_j = [n_j; f_j] holds the
 * columns of H_bq (n_j) and J_Tb (f_j), and (H_q)_ij = s_i^T F_j for i <= j.
 *
 * Schur complement about the system CoM g: the base block M_bb is block-diagonal there,
 * so for force-like 6-vectors F, G
 *   F^T M_bb^-1 G = (n_F - g x f_F)^T I_g^-1 (n_G - g x f_G) + f_F . f_G / M,
 * with I_g the rotational inertia of the whole system about g. Hence
 *   H*_q = H_q - U^T U - J_Tb^T J_Tb / M,  U = L_g^-1 [n_j - g x f_j],  I_g = L_g L_g^T.
 *
 * Newton-Euler pass (sbms_dyn_bias): velocities V_i and bias accelerations A_i
 * (base acceleration and qdd zero), body forces f_i = I_i A_i + V_i x* I_i V_i, summed
 * from the tip; the joint rows b_q and base rows b_b of the full bias reduce to
 * c* = b_q - M_qb M_bb^-1 b_b by the same identity.
 */
#include "sbms/dyn.h"
#include "sbms/la.h"
#include "real_math.h"
#include "vec3.h"

/* res = (|c|^2 E - c c^T) scaled by m, added to I (parallel-axis term) */
static inline void add_parallel_axis(sbms_real res[9], const sbms_real I[9], sbms_real m, const sbms_real c[3])
{
    const sbms_real cc = v3_dot(c, c);
    int r, k;
    for (r = 0; r < 3; ++r) {
        for (k = 0; k < 3; ++k) {
            res[3 * r + k] = I[3 * r + k] + m * (((r == k) ? cc : SBMS_ZERO) - c[r] * c[k]);
        }
    }
}

/* momentum of a spatial inertia (m, h, Io) moving with twist (w, v): n = Io w + h x v, f = m v - h x w */
static inline void inertia_times_twist(sbms_real n[3], sbms_real f[3], sbms_real m, const sbms_real h[3],
                                const sbms_real Io[9], const sbms_real w[3], const sbms_real v[3])
{
    sbms_real hv[3], hw[3];
    int k;
    m3_vec(n, Io, w);
    v3_cross(hv, h, v);
    v3_cross(hw, h, w);
    for (k = 0; k < 3; ++k) {
        n[k] += hv[k];
        f[k] = m * v[k] - hw[k];
    }
}

/* x = M_bb^-1 [n; f] as (x_w, x_v): base twist per unit momentum */
static void base_block_solve(const sbms_mass_t *mass, const sbms_real n[3], const sbms_real f[3],
                             sbms_real x_w[3], sbms_real x_v[3])
{
    sbms_real gf[3], rhs[3], gx[3];
    const sbms_real inv_m = SBMS_ONE / mass->mass_total_kg;
    int k;
    /* moment about the system CoM, then the rotational part */
    v3_cross(gf, mass->r0g, f);
    for (k = 0; k < 3; ++k) {
        rhs[k] = n[k] - gf[k];
    }
    l3_chol_solve(x_w, mass->Ig_L, rhs);
    /* translational part: velocity of the base CoM */
    v3_cross(gx, mass->r0g, x_w);
    for (k = 0; k < 3; ++k) {
        x_v[k] = f[k] * inv_m + gx[k];
    }
}

sbms_status_t sbms_dyn_mass(const sbms_model_t *model, const sbms_kin_t *kin, sbms_mass_t *mass)
{
    sbms_real cm = SBMS_ZERO;            /* composite mass, first moment and inertia of the */
    sbms_real ch[3] = {0, 0, 0};         /* bodies beyond the current joint */
    sbms_real cI[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
    sbms_real Ig[9];
    sbms_real U[SBMS_MAX_DOF][3];
    sbms_real inv_m;
    int n, i, j, k;
    sbms_status_t st;

    if (model == 0 || kin == 0 || mass == 0) {
        return SBMS_E_ARG;
    }
    n = model->n;
    if (n < 1 || n > SBMS_MAX_DOF || kin->n != n) {
        return SBMS_E_ARG;
    }
    mass->n = n;
    mass->Hstar_factored = 0;

    /* per-body spatial inertias about the base CoM */
    for (i = 0; i <= n; ++i) {
        const sbms_real mi = model->body_mass[i];
        sbms_real Ic[9]; /* inertia about the body CoM, base frame */
        m3_rotate_sym(Ic, kin->R_b_body[i], model->body_inertia[i]);
        for (k = 0; k < 3; ++k) {
            mass->body_h[i][k] = mi * kin->r_b_com[i][k];
        }
        add_parallel_axis(mass->body_Io[i], Ic, mi, kin->r_b_com[i]);
    }
    for (j = 0; j < n; ++j) {
        v3_cross(mass->joint_v[j], kin->p_b_joint[j], kin->z_b_joint[j]);
    }

    /* composite-rigid-body pass from the tip: F_j = IC_(j+1) s_j */
    for (j = n - 1; j >= 0; --j) {
        const int child = j + 1;
        sbms_real nj[3], fj[3];
        cm += model->body_mass[child];
        for (k = 0; k < 3; ++k) {
            ch[k] += mass->body_h[child][k];
        }
        for (k = 0; k < 9; ++k) {
            cI[k] += mass->body_Io[child][k];
        }
        inertia_times_twist(nj, fj, cm, ch, cI, kin->z_b_joint[j], mass->joint_v[j]);
        for (k = 0; k < 3; ++k) {
            mass->Hbq[k][j] = nj[k];
            mass->JTb[k][j] = fj[k];
        }
        /* row j of H_q: s_i^T F_j for the joints i <= j that also move this subtree */
        for (i = 0; i <= j; ++i) {
            const sbms_real hij = v3_dot(kin->z_b_joint[i], nj) + v3_dot(mass->joint_v[i], fj);
            mass->Hq[i][j] = hij;
            mass->Hq[j][i] = hij;
        }
    }

    /* the whole system: H_b, total mass, CoM */
    cm += model->body_mass[0];
    for (k = 0; k < 9; ++k) {
        mass->Hb[k] = cI[k] + mass->body_Io[0][k];
    }
    mass->mass_total_kg = cm;
    inv_m = SBMS_ONE / cm;
    for (k = 0; k < 3; ++k) {
        mass->r0g[k] = ch[k] * inv_m; /* body 0 has zero first moment about its own CoM */
    }

    /* rotational inertia about the system CoM: H_b shifted back by the parallel-axis term */
    add_parallel_axis(Ig, mass->Hb, -cm, mass->r0g);
    st = sbms_la_chol(mass->Ig_L, 3, Ig, 3, 3);
    if (st != SBMS_OK) {
        return SBMS_E_NOT_PD;
    }

    /* angular momentum about the system CoM per unit rate, and U = L_g^-1 of it */
    for (j = 0; j < n; ++j) {
        sbms_real f[3], gf[3], lg[3];
        for (k = 0; k < 3; ++k) {
            f[k] = mass->JTb[k][j];
        }
        v3_cross(gf, mass->r0g, f);
        for (k = 0; k < 3; ++k) {
            lg[k] = mass->Hbq[k][j] - gf[k];
            mass->Lg[k][j] = lg[k];
        }
        l3_solve_lower(U[j], mass->Ig_L, lg);
    }

    /* eq. (4): H*_q = H_q - [J_Tb; H_bq]^T M_bb^-1 [J_Tb; H_bq] */
    for (i = 0; i < n; ++i) {
        for (j = 0; j <= i; ++j) {
            const sbms_real ff = mass->JTb[0][i] * mass->JTb[0][j] + mass->JTb[1][i] * mass->JTb[1][j]
                                 + mass->JTb[2][i] * mass->JTb[2][j];
            const sbms_real h = mass->Hq[i][j] - v3_dot(U[i], U[j]) - ff * inv_m;
            mass->Hstar[i][j] = h;
            mass->Hstar[j][i] = h;
        }
    }
    return SBMS_OK;
}

sbms_status_t sbms_dyn_factor(sbms_mass_t *mass)
{
    sbms_status_t st;
    if (mass == 0 || mass->n < 1 || mass->n > SBMS_MAX_DOF) {
        return SBMS_E_ARG;
    }
    mass->Hstar_factored = 0;
    st = sbms_la_chol(&mass->Hstar_L[0][0], SBMS_MAX_DOF, &mass->Hstar[0][0], SBMS_MAX_DOF, mass->n);
    if (st != SBMS_OK) {
        return SBMS_E_NOT_PD;
    }
    mass->Hstar_factored = 1;
    return SBMS_OK;
}

/* joint-driven momentum [n; f] = [H_bq; J_Tb] x */
static void joint_momentum(const sbms_mass_t *mass, const sbms_real x[], sbms_real n[3], sbms_real f[3])
{
    int j, k;
    for (k = 0; k < 3; ++k) {
        n[k] = SBMS_ZERO;
        f[k] = SBMS_ZERO;
        for (j = 0; j < mass->n; ++j) {
            n[k] += mass->Hbq[k][j] * x[j];
            f[k] += mass->JTb[k][j] * x[j];
        }
    }
}

sbms_status_t sbms_dyn_zero_momentum_twist(const sbms_mass_t *mass, const sbms_real qd[],
                                           sbms_real base_twist[6])
{
    sbms_real n[3], f[3], x_w[3], x_v[3];
    int k;
    if (mass == 0 || qd == 0 || base_twist == 0) {
        return SBMS_E_ARG;
    }
    if (!sbms_la_all_finite(qd, mass->n)) {
        return SBMS_E_NONFINITE;
    }
    /* eq. (3): M_bb [v0; w0] = -[J_Tb; H_bq] qd */
    joint_momentum(mass, qd, n, f);
    base_block_solve(mass, n, f, x_w, x_v);
    for (k = 0; k < 3; ++k) {
        base_twist[k] = -x_v[k];
        base_twist[3 + k] = -x_w[k];
    }
    return SBMS_OK;
}

sbms_status_t sbms_dyn_momentum(const sbms_mass_t *mass, const sbms_real base_twist[6],
                                const sbms_real qd[], sbms_real momentum[6])
{
    sbms_real n[3], f[3], hv[3], wh[3], Hw[3];
    sbms_real h[3];
    const sbms_real *v0, *w0;
    int k;
    if (mass == 0 || base_twist == 0 || qd == 0 || momentum == 0) {
        return SBMS_E_ARG;
    }
    if (!sbms_la_all_finite(base_twist, 6) || !sbms_la_all_finite(qd, mass->n)) {
        return SBMS_E_NONFINITE;
    }
    v0 = base_twist;
    w0 = base_twist + 3;
    for (k = 0; k < 3; ++k) {
        h[k] = mass->mass_total_kg * mass->r0g[k];
    }
    joint_momentum(mass, qd, n, f);
    v3_cross(wh, w0, h);
    v3_cross(hv, h, v0);
    m3_vec(Hw, mass->Hb, w0);
    for (k = 0; k < 3; ++k) {
        momentum[k] = mass->mass_total_kg * v0[k] + wh[k] + f[k];
        momentum[3 + k] = hv[k] + Hw[k] + n[k];
    }
    return SBMS_OK;
}

sbms_status_t sbms_dyn_kinetic_energy(const sbms_mass_t *mass, const sbms_real base_twist[6],
                                      const sbms_real qd[], sbms_real *energy_J)
{
    sbms_real hb[6];
    sbms_real twice = SBMS_ZERO;
    int i, j;
    sbms_status_t st;
    if (energy_J == 0) {
        return SBMS_E_ARG;
    }
    st = sbms_dyn_momentum(mass, base_twist, qd, hb);
    if (st != SBMS_OK) {
        return st;
    }
    /* 2T = nu_b . h_b + qd . (M_qb nu_b + H_q qd) */
    for (i = 0; i < 6; ++i) {
        twice += base_twist[i] * hb[i];
    }
    for (j = 0; j < mass->n; ++j) {
        sbms_real row = SBMS_ZERO;
        for (i = 0; i < 3; ++i) {
            row += mass->JTb[i][j] * base_twist[i] + mass->Hbq[i][j] * base_twist[3 + i];
        }
        for (i = 0; i < mass->n; ++i) {
            row += mass->Hq[j][i] * qd[i];
        }
        twice += qd[j] * row;
    }
    *energy_J = SBMS_HALF * twice;
    return SBMS_OK;
}

sbms_status_t sbms_dyn_bias(const sbms_model_t *model, const sbms_kin_t *kin,
                            const sbms_mass_t *mass, const sbms_real qd[],
                            const sbms_real base_twist[6], sbms_bias_t *bias)
{
    sbms_real fb[SBMS_MAX_BODIES][6];  /* body forces [moment; force] about the base CoM */
    sbms_real twist[6];
    sbms_real w[3], v[3];              /* spatial velocity of the current body */
    sbms_real aw[3] = {0, 0, 0}, av[3] = {0, 0, 0}; /* its bias acceleration */
    sbms_real acc_n[3] = {0, 0, 0}, acc_f[3] = {0, 0, 0};
    sbms_real inv_m;
    int n, i, j, k;
    sbms_status_t st;

    if (model == 0 || kin == 0 || mass == 0 || qd == 0 || bias == 0) {
        return SBMS_E_ARG;
    }
    n = model->n;
    if (n < 1 || n > SBMS_MAX_DOF || kin->n != n || mass->n != n) {
        return SBMS_E_ARG;
    }
    if (!sbms_la_all_finite(qd, n)) {
        return SBMS_E_NONFINITE;
    }
    if (base_twist == 0) {
        st = sbms_dyn_zero_momentum_twist(mass, qd, twist);
        /* unreachable: its only failures (NULL, non-finite qd) are excluded above; the
         * status is checked all the same (docs/coverage.md) */
        if (st != SBMS_OK) { /* GCOVR_EXCL_START */
            return st;
        } /* GCOVR_EXCL_STOP */
    } else {
        if (!sbms_la_all_finite(base_twist, 6)) {
            return SBMS_E_NONFINITE;
        }
        for (k = 0; k < 6; ++k) {
            twist[k] = base_twist[k];
        }
    }

    /* forward pass: velocities, bias accelerations, body forces */
    for (k = 0; k < 3; ++k) {
        v[k] = twist[k];
        w[k] = twist[3 + k];
    }
    for (i = 0; i <= n; ++i) {
        sbms_real pn[3], pf[3], an[3], af[3], t1[3], t2[3];
        if (i > 0) {
            /* joint i-1 adds s qd; its axis moves with V, adding V x (s qd) to A */
            const int jj = i - 1;
            sbms_real sw[3], sv[3];
            for (k = 0; k < 3; ++k) {
                sw[k] = kin->z_b_joint[jj][k] * qd[jj];
                sv[k] = mass->joint_v[jj][k] * qd[jj];
                w[k] += sw[k];
                v[k] += sv[k];
            }
            v3_cross(t1, w, sw);
            for (k = 0; k < 3; ++k) {
                aw[k] += t1[k];
            }
            v3_cross(t1, w, sv);
            v3_cross(t2, v, sw);
            for (k = 0; k < 3; ++k) {
                av[k] += t1[k] + t2[k];
            }
        }
        /* f = I A + V x* (I V) */
        inertia_times_twist(pn, pf, model->body_mass[i], mass->body_h[i], mass->body_Io[i], w, v);
        inertia_times_twist(an, af, model->body_mass[i], mass->body_h[i], mass->body_Io[i], aw, av);
        v3_cross(t1, w, pn);
        v3_cross(t2, v, pf);
        for (k = 0; k < 3; ++k) {
            fb[i][k] = an[k] + t1[k] + t2[k];
        }
        v3_cross(t1, w, pf);
        for (k = 0; k < 3; ++k) {
            fb[i][3 + k] = af[k] + t1[k];
        }
    }

    /* backward pass: subtree forces projected on each joint */
    for (i = n; i >= 1; --i) {
        j = i - 1;
        for (k = 0; k < 3; ++k) {
            acc_n[k] += fb[i][k];
            acc_f[k] += fb[i][3 + k];
        }
        bias->b_q[j] = v3_dot(kin->z_b_joint[j], acc_n) + v3_dot(mass->joint_v[j], acc_f);
    }
    for (k = 0; k < 3; ++k) {
        acc_n[k] += fb[0][k];
        acc_f[k] += fb[0][3 + k];
        bias->b_base[k] = acc_f[k];
        bias->b_base[3 + k] = acc_n[k];
        bias->base_twist[k] = twist[k];
        bias->base_twist[3 + k] = twist[3 + k];
    }

    /* reduction: c* = b_q - [J_Tb; H_bq]^T M_bb^-1 b_b */
    inv_m = SBMS_ONE / mass->mass_total_kg;
    {
        /* F_j^T M_bb^-1 b_b = L_g,j . I_g^-1 (n_b - g x f_b) + f_j . f_b / M */
        sbms_real gf[3], rhs[3], z[3];
        v3_cross(gf, mass->r0g, acc_f);
        for (k = 0; k < 3; ++k) {
            rhs[k] = acc_n[k] - gf[k];
        }
        l3_chol_solve(z, mass->Ig_L, rhs);
        for (j = 0; j < n; ++j) {
            sbms_real corr = SBMS_ZERO;
            for (k = 0; k < 3; ++k) {
                corr += mass->Lg[k][j] * z[k] + mass->JTb[k][j] * acc_f[k] * inv_m;
            }
            bias->cstar[j] = bias->b_q[j] - corr;
        }
    }
    bias->n = n;
    return SBMS_OK;
}

sbms_status_t sbms_dyn_forward(const sbms_mass_t *mass, const sbms_bias_t *bias,
                               const sbms_real tau[], sbms_real qdd[])
{
    sbms_real rhs[SBMS_MAX_DOF];
    int j;
    if (mass == 0 || bias == 0 || tau == 0 || qdd == 0 || !mass->Hstar_factored || bias->n != mass->n) {
        return SBMS_E_ARG;
    }
    if (!sbms_la_all_finite(tau, mass->n)) {
        return SBMS_E_NONFINITE;
    }
    for (j = 0; j < mass->n; ++j) {
        rhs[j] = tau[j] - bias->cstar[j];
    }
    sbms_la_chol_solve(qdd, &mass->Hstar_L[0][0], SBMS_MAX_DOF, rhs, mass->n);
    return SBMS_OK;
}

sbms_status_t sbms_dyn_base_accel(const sbms_mass_t *mass, const sbms_bias_t *bias,
                                  const sbms_real qdd[], sbms_real base_accel[6])
{
    sbms_real n[3], f[3], x_w[3], x_v[3];
    int k;
    if (mass == 0 || bias == 0 || qdd == 0 || base_accel == 0 || bias->n != mass->n) {
        return SBMS_E_ARG;
    }
    if (!sbms_la_all_finite(qdd, mass->n)) {
        return SBMS_E_NONFINITE;
    }
    /* base rows of the full equations: M_bb a_b + M_bq qdd + b_b = 0 */
    joint_momentum(mass, qdd, n, f);
    for (k = 0; k < 3; ++k) {
        n[k] += bias->b_base[3 + k];
        f[k] += bias->b_base[k];
    }
    base_block_solve(mass, n, f, x_w, x_v);
    for (k = 0; k < 3; ++k) {
        base_accel[k] = -x_v[k];
        base_accel[3 + k] = -x_w[k];
    }
    return SBMS_OK;
}

sbms_status_t sbms_dyn_eval(const sbms_model_t *model, const sbms_real q[], const sbms_real qd[],
                            const sbms_real base_twist[6], sbms_dyn_ws_t *ws)
{
    sbms_status_t st;
    if (ws == 0) {
        return SBMS_E_ARG;
    }
    st = sbms_kin_forward(model, q, &ws->kin);
    if (st != SBMS_OK) {
        return st;
    }
    st = sbms_dyn_mass(model, &ws->kin, &ws->mass);
    if (st != SBMS_OK) {
        return st;
    }
    return sbms_dyn_bias(model, &ws->kin, &ws->mass, qd, base_twist, &ws->bias);
}
