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

/* inertia of a body about the base CoM, Io = (R I) R^T + m (|r|^2 E - r r^T) (symmetric,
 * the upper triangle formed), and its first moment h = m r */
static inline void body_inertia(sbms_real Io[9], sbms_real h[3], const sbms_real R[9], const sbms_real RI[9],
                                const sbms_real r[3], sbms_real mi)
{
    const sbms_real h0 = mi * r[0], h1 = mi * r[1], h2 = mi * r[2];
    const sbms_real hr = h0 * r[0] + h1 * r[1] + h2 * r[2];
    Io[0] = RI[0] * R[0] + RI[1] * R[1] + RI[2] * R[2] + (hr - h0 * r[0]);
    Io[1] = RI[0] * R[3] + RI[1] * R[4] + RI[2] * R[5] - h0 * r[1];
    Io[2] = RI[0] * R[6] + RI[1] * R[7] + RI[2] * R[8] - h0 * r[2];
    Io[4] = RI[3] * R[3] + RI[4] * R[4] + RI[5] * R[5] + (hr - h1 * r[1]);
    Io[5] = RI[3] * R[6] + RI[4] * R[7] + RI[5] * R[8] - h1 * r[2];
    Io[8] = RI[6] * R[6] + RI[7] * R[7] + RI[8] * R[8] + (hr - h2 * r[2]);
    Io[3] = Io[1];
    Io[6] = Io[2];
    Io[7] = Io[5];
    h[0] = h0;
    h[1] = h1;
    h[2] = h2;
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
    /* composite mass, first moment and inertia (upper triangle: xx xy xz yy yz zz) of the
     * bodies beyond the current joint */
    sbms_real cm = SBMS_ZERO, ch0 = SBMS_ZERO, ch1 = SBMS_ZERO, ch2 = SBMS_ZERO;
    sbms_real c00 = SBMS_ZERO, c01 = SBMS_ZERO, c02 = SBMS_ZERO;
    sbms_real c11 = SBMS_ZERO, c12 = SBMS_ZERO, c22 = SBMS_ZERO;
    /* per joint, component-major so that the O(n^2) loops run over contiguous rows:
     * the unit twist s_j = [z_j; v_j], the momentum F_j = [n_j; f_j] and
     * W_j = [L_g^-1 (n_j - g x f_j); f_j / sqrt(M)], so that F_i^T M_bb^-1 F_j = W_i . W_j */
    sbms_real S[6][SBMS_MAX_DOF], W[6][SBMS_MAX_DOF];
    sbms_real Ig[9], L[9], inv_m, inv_sqrt_m, d0, d1, d2;
    int all_diagonal = 1;
    int n, i, j, k;

    if (model == 0 || kin == 0 || mass == 0) {
        return SBMS_E_ARG;
    }
    n = model->n;
    if (n < 1 || n > SBMS_MAX_DOF || kin->n != n) {
        return SBMS_E_ARG;
    }
    mass->n = n;
    mass->Hstar_factored = 0;

    /* per-body spatial inertias about the base CoM: Io = R I R^T + m (|r|^2 E - r r^T);
     * the base (body 0) has R = E and r = 0 */
    for (k = 0; k < 9; ++k) {
        mass->body_Io[0][k] = model->body_inertia[0][k];
    }
    for (k = 0; k < 3; ++k) {
        mass->body_h[0][k] = SBMS_ZERO;
    }
    /* every link's inertia diagonal in its body frame (principal axes, common in models)?
     * then R I = R diag(I); looked at up to the first that is not */
    for (i = 1; i <= n; ++i) {
        const sbms_real *I = model->body_inertia[i];
        if (!(I[1] == SBMS_ZERO && I[2] == SBMS_ZERO && I[5] == SBMS_ZERO)) {
            all_diagonal = 0;
            break;
        }
    }
    for (i = 1; i <= n && all_diagonal; ++i) {
        const sbms_real *R = kin->R_b_body[i];
        const sbms_real *I = model->body_inertia[i];
        sbms_real RI[9];
        for (k = 0; k < 3; ++k) {
            RI[3 * k] = R[3 * k] * I[0];
            RI[3 * k + 1] = R[3 * k + 1] * I[4];
            RI[3 * k + 2] = R[3 * k + 2] * I[8];
        }
        body_inertia(mass->body_Io[i], mass->body_h[i], R, RI, kin->r_b_com[i], model->body_mass[i]);
    }
    for (i = 1; i <= n && !all_diagonal; ++i) {
        const sbms_real *R = kin->R_b_body[i];
        sbms_real RI[9];
        m3_mul(RI, R, model->body_inertia[i]);
        body_inertia(mass->body_Io[i], mass->body_h[i], R, RI, kin->r_b_com[i], model->body_mass[i]);
    }
    for (j = 0; j < n; ++j) {
        const sbms_real *p = kin->p_b_joint[j], *z = kin->z_b_joint[j];
        sbms_real *v = mass->joint_v[j];
        v3_cross(v, p, z);
        for (k = 0; k < 3; ++k) {
            S[k][j] = z[k];
            S[3 + k][j] = v[k];
        }
    }

    /* composite-rigid-body pass from the tip: F_j = IC_(j+1) s_j, and row j of H_q:
     * s_i^T F_j for the joints i <= j that also move this subtree */
    for (j = n - 1; j >= 0; --j) {
        const sbms_real *Io = mass->body_Io[j + 1], *hb = mass->body_h[j + 1];
        const sbms_real z0 = S[0][j], z1 = S[1][j], z2 = S[2][j];
        const sbms_real v0 = S[3][j], v1 = S[4][j], v2 = S[5][j];
        sbms_real n0, n1, n2, f0, f1, f2;
        cm += model->body_mass[j + 1];
        ch0 += hb[0];
        ch1 += hb[1];
        ch2 += hb[2];
        c00 += Io[0];
        c01 += Io[1];
        c02 += Io[2];
        c11 += Io[4];
        c12 += Io[5];
        c22 += Io[8];
        /* n = IC_o z + h x v,  f = m v - h x z */
        n0 = c00 * z0 + c01 * z1 + c02 * z2 + (ch1 * v2 - ch2 * v1);
        n1 = c01 * z0 + c11 * z1 + c12 * z2 + (ch2 * v0 - ch0 * v2);
        n2 = c02 * z0 + c12 * z1 + c22 * z2 + (ch0 * v1 - ch1 * v0);
        f0 = cm * v0 - (ch1 * z2 - ch2 * z1);
        f1 = cm * v1 - (ch2 * z0 - ch0 * z2);
        f2 = cm * v2 - (ch0 * z1 - ch1 * z0);
        mass->Hbq[0][j] = n0;
        mass->Hbq[1][j] = n1;
        mass->Hbq[2][j] = n2;
        mass->JTb[0][j] = f0;
        mass->JTb[1][j] = f1;
        mass->JTb[2][j] = f2;
    }

    /* the whole system: H_b, total mass, CoM */
    cm += model->body_mass[0];
    {
        const sbms_real *I0 = model->body_inertia[0];
        sbms_real *Hb = mass->Hb;
        Hb[0] = c00 + I0[0];
        Hb[1] = c01 + I0[1];
        Hb[2] = c02 + I0[2];
        Hb[3] = c01 + I0[3];
        Hb[4] = c11 + I0[4];
        Hb[5] = c12 + I0[5];
        Hb[6] = c02 + I0[6];
        Hb[7] = c12 + I0[7];
        Hb[8] = c22 + I0[8];
    }
    mass->mass_total_kg = cm;
    inv_m = SBMS_ONE / cm;
    inv_sqrt_m = SBMS_ONE / SBMS_SQRT(cm);
    /* body 0 has zero first moment about its own CoM */
    mass->r0g[0] = ch0 * inv_m;
    mass->r0g[1] = ch1 * inv_m;
    mass->r0g[2] = ch2 * inv_m;

    /* rotational inertia about the system CoM: H_b shifted back by the parallel-axis term,
     * and its Cholesky factor (lower) */
    {
        const sbms_real *g = mass->r0g;
        const sbms_real gg = g[0] * g[0] + g[1] * g[1] + g[2] * g[2];
        sbms_real a, l10, l20, l21;
        Ig[0] = mass->Hb[0] - cm * (gg - g[0] * g[0]);
        Ig[3] = mass->Hb[3] + cm * g[1] * g[0];
        Ig[4] = mass->Hb[4] - cm * (gg - g[1] * g[1]);
        Ig[6] = mass->Hb[6] + cm * g[2] * g[0];
        Ig[7] = mass->Hb[7] + cm * g[2] * g[1];
        Ig[8] = mass->Hb[8] - cm * (gg - g[2] * g[2]);
        a = Ig[0];
        if (!(a > SBMS_ZERO) || !isfinite(a)) {
            return SBMS_E_NOT_PD;
        }
        L[0] = SBMS_SQRT(a);
        d0 = SBMS_ONE / L[0];
        l10 = Ig[3] * d0;
        l20 = Ig[6] * d0;
        a = Ig[4] - l10 * l10;
        if (!(a > SBMS_ZERO) || !isfinite(a)) {
            return SBMS_E_NOT_PD;
        }
        L[4] = SBMS_SQRT(a);
        d1 = SBMS_ONE / L[4];
        l21 = (Ig[7] - l20 * l10) * d1;
        a = Ig[8] - l20 * l20 - l21 * l21;
        if (!(a > SBMS_ZERO) || !isfinite(a)) {
            return SBMS_E_NOT_PD;
        }
        L[8] = SBMS_SQRT(a);
        d2 = SBMS_ONE / L[8];
        L[1] = SBMS_ZERO;
        L[2] = SBMS_ZERO;
        L[3] = l10;
        L[5] = SBMS_ZERO;
        L[6] = l20;
        L[7] = l21;
        for (k = 0; k < 9; ++k) {
            mass->Ig_L[k] = L[k];
        }
    }

    /* angular momentum about the system CoM per unit rate (L_g), and W */
    {
        const sbms_real g0 = mass->r0g[0], g1 = mass->r0g[1], g2 = mass->r0g[2];
        for (j = 0; j < n; ++j) {
            const sbms_real f0 = mass->JTb[0][j], f1 = mass->JTb[1][j], f2 = mass->JTb[2][j];
            const sbms_real l0 = mass->Hbq[0][j] - (g1 * f2 - g2 * f1);
            const sbms_real l1 = mass->Hbq[1][j] - (g2 * f0 - g0 * f2);
            const sbms_real l2 = mass->Hbq[2][j] - (g0 * f1 - g1 * f0);
            const sbms_real u0 = l0 * d0;
            const sbms_real u1 = (l1 - L[3] * u0) * d1;
            mass->Lg[0][j] = l0;
            mass->Lg[1][j] = l1;
            mass->Lg[2][j] = l2;
            W[0][j] = u0;
            W[1][j] = u1;
            W[2][j] = (l2 - L[6] * u0 - L[7] * u1) * d2;
            W[3][j] = f0 * inv_sqrt_m;
            W[4][j] = f1 * inv_sqrt_m;
            W[5][j] = f2 * inv_sqrt_m;
        }
    }

    /* H_q (s_i^T F_j: joint i moves the subtree of joint j >= i) and eq. (4):
     * H*_q = H_q - [J_Tb; H_bq]^T M_bb^-1 [J_Tb; H_bq] = H_q - W^T W, row by row */
    for (j = 0; j < n; ++j) {
        const sbms_real n0 = mass->Hbq[0][j], n1 = mass->Hbq[1][j], n2 = mass->Hbq[2][j];
        const sbms_real f0 = mass->JTb[0][j], f1 = mass->JTb[1][j], f2 = mass->JTb[2][j];
        const sbms_real w0 = W[0][j], w1 = W[1][j], w2 = W[2][j];
        const sbms_real w3 = W[3][j], w4 = W[4][j], w5 = W[5][j];
        sbms_real *hq = mass->Hq[j], *hs = mass->Hstar[j];
        for (i = 0; i <= j; ++i) {
            const sbms_real h = S[0][i] * n0 + S[1][i] * n1 + S[2][i] * n2 + S[3][i] * f0 + S[4][i] * f1 + S[5][i] * f2;
            hq[i] = h;
            hs[i] = h - (W[0][i] * w0 + W[1][i] * w1 + W[2][i] * w2 + W[3][i] * w3 + W[4][i] * w4 + W[5][i] * w5);
        }
    }
    for (j = 0; j < n; ++j) {
        for (i = j + 1; i < n; ++i) {
            mass->Hq[j][i] = mass->Hq[i][j];
            mass->Hstar[j][i] = mass->Hstar[i][j];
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

/* eq. (3): M_bb [v0; w0] = -[J_Tb; H_bq] qd (qd already checked) */
static void zero_momentum_twist(const sbms_mass_t *mass, const sbms_real qd[], sbms_real base_twist[6])
{
    sbms_real n[3], f[3], x_w[3], x_v[3];
    int k;
    joint_momentum(mass, qd, n, f);
    base_block_solve(mass, n, f, x_w, x_v);
    for (k = 0; k < 3; ++k) {
        base_twist[k] = -x_v[k];
        base_twist[3 + k] = -x_w[k];
    }
}

sbms_status_t sbms_dyn_zero_momentum_twist(const sbms_mass_t *mass, const sbms_real qd[],
                                           sbms_real base_twist[6])
{
    if (mass == 0 || qd == 0 || base_twist == 0) {
        return SBMS_E_ARG;
    }
    if (!sbms_la_all_finite(qd, mass->n)) {
        return SBMS_E_NONFINITE;
    }
    zero_momentum_twist(mass, qd, base_twist);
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
    /* body parameters P: Io (xx xy xz yy yz zz), h, m; spatial velocities V = [w; v]; bias
     * accelerations A = [aw; av], then (overwritten body by body) forces [moment; force]
     * about the base CoM: scratch in the caller's bias struct (dyn.h), not on the stack */
    sbms_real (*restrict P)[SBMS_MAX_BODIES];
    sbms_real (*restrict V)[SBMS_MAX_BODIES];
    sbms_real (*restrict A)[SBMS_MAX_BODIES];
    sbms_real twist[6];
    sbms_real nb0 = SBMS_ZERO, nb1 = SBMS_ZERO, nb2 = SBMS_ZERO;
    sbms_real fb0 = SBMS_ZERO, fb1 = SBMS_ZERO, fb2 = SBMS_ZERO;
    sbms_real inv_m;
    int n, i, j, k;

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
    P = bias->work_P;
    V = bias->work_V;
    A = bias->work_A;
    if (base_twist == 0) {
        zero_momentum_twist(mass, qd, twist);
    } else {
        if (!sbms_la_all_finite(base_twist, 6)) {
            return SBMS_E_NONFINITE;
        }
        for (k = 0; k < 6; ++k) {
            twist[k] = base_twist[k];
        }
    }

    /* forward pass: spatial velocities V = (w, v) and bias accelerations A = (aw, av) of
     * every body, component-major */
    V[0][0] = twist[3];
    V[1][0] = twist[4];
    V[2][0] = twist[5];
    V[3][0] = twist[0];
    V[4][0] = twist[1];
    V[5][0] = twist[2];
    for (k = 0; k < 6; ++k) {
        A[k][0] = SBMS_ZERO;
    }
    for (i = 1; i <= n; ++i) {
        /* joint i-1 adds s qd; its axis moves with V, adding V x (s qd) to A */
        const sbms_real *z = kin->z_b_joint[i - 1], *jv = mass->joint_v[i - 1];
        const sbms_real qj = qd[i - 1];
        const sbms_real sw0 = z[0] * qj, sw1 = z[1] * qj, sw2 = z[2] * qj;
        const sbms_real sv0 = jv[0] * qj, sv1 = jv[1] * qj, sv2 = jv[2] * qj;
        const sbms_real w0 = V[0][i - 1] + sw0, w1 = V[1][i - 1] + sw1, w2 = V[2][i - 1] + sw2;
        const sbms_real v0 = V[3][i - 1] + sv0, v1 = V[4][i - 1] + sv1, v2 = V[5][i - 1] + sv2;
        V[0][i] = w0;
        V[1][i] = w1;
        V[2][i] = w2;
        V[3][i] = v0;
        V[4][i] = v1;
        V[5][i] = v2;
        A[0][i] = A[0][i - 1] + (w1 * sw2 - w2 * sw1);
        A[1][i] = A[1][i - 1] + (w2 * sw0 - w0 * sw2);
        A[2][i] = A[2][i - 1] + (w0 * sw1 - w1 * sw0);
        A[3][i] = A[3][i - 1] + (w1 * sv2 - w2 * sv1) + (v1 * sw2 - v2 * sw1);
        A[4][i] = A[4][i - 1] + (w2 * sv0 - w0 * sv2) + (v2 * sw0 - v0 * sw2);
        A[5][i] = A[5][i - 1] + (w0 * sv1 - w1 * sv0) + (v0 * sw1 - v1 * sw0);
    }

    /* body forces f = I A + V x* (I V), each body on its own. With I V = (Io w + h x v,
     * m v - h x w) and u = w x v, the velocity product is
     * V x* (I V) = [w x (Io w) + h x u; m u - w x (h x w)] (Jacobi identity) */
    for (i = 0; i <= n; ++i) {
        const sbms_real *Io = mass->body_Io[i], *h = mass->body_h[i];
        P[0][i] = Io[0];
        P[1][i] = Io[1];
        P[2][i] = Io[2];
        P[3][i] = Io[4];
        P[4][i] = Io[5];
        P[5][i] = Io[8];
        P[6][i] = h[0];
        P[7][i] = h[1];
        P[8][i] = h[2];
        P[9][i] = model->body_mass[i];
    }
    for (i = 0; i <= n; ++i) {
        const sbms_real I0 = P[0][i], I1 = P[1][i], I2 = P[2][i], I4 = P[3][i], I5 = P[4][i], I8 = P[5][i];
        const sbms_real h0 = P[6][i], h1 = P[7][i], h2 = P[8][i], m = P[9][i];
        const sbms_real w0 = V[0][i], w1 = V[1][i], w2 = V[2][i];
        const sbms_real v0 = V[3][i], v1 = V[4][i], v2 = V[5][i];
        const sbms_real aw0 = A[0][i], aw1 = A[1][i], aw2 = A[2][i];
        const sbms_real av0 = A[3][i], av1 = A[4][i], av2 = A[5][i];
        const sbms_real u0 = w1 * v2 - w2 * v1, u1 = w2 * v0 - w0 * v2, u2 = w0 * v1 - w1 * v0;
        const sbms_real e0 = h1 * w2 - h2 * w1, e1 = h2 * w0 - h0 * w2, e2 = h0 * w1 - h1 * w0;
        /* Io w and Io aw */
        const sbms_real iw0 = I0 * w0 + I1 * w1 + I2 * w2;
        const sbms_real iw1 = I1 * w0 + I4 * w1 + I5 * w2;
        const sbms_real iw2 = I2 * w0 + I5 * w1 + I8 * w2;
        A[0][i] = I0 * aw0 + I1 * aw1 + I2 * aw2 + (h1 * av2 - h2 * av1)
                   + (w1 * iw2 - w2 * iw1) + (h1 * u2 - h2 * u1);
        A[1][i] = I1 * aw0 + I4 * aw1 + I5 * aw2 + (h2 * av0 - h0 * av2)
                   + (w2 * iw0 - w0 * iw2) + (h2 * u0 - h0 * u2);
        A[2][i] = I2 * aw0 + I5 * aw1 + I8 * aw2 + (h0 * av1 - h1 * av0)
                   + (w0 * iw1 - w1 * iw0) + (h0 * u1 - h1 * u0);
        A[3][i] = m * (av0 + u0) - (h1 * aw2 - h2 * aw1) - (w1 * e2 - w2 * e1);
        A[4][i] = m * (av1 + u1) - (h2 * aw0 - h0 * aw2) - (w2 * e0 - w0 * e2);
        A[5][i] = m * (av2 + u2) - (h0 * aw1 - h1 * aw0) - (w0 * e1 - w1 * e0);
    }

    /* backward pass: subtree forces projected on each joint */
    for (i = n; i >= 1; --i) {
        const sbms_real *z = kin->z_b_joint[i - 1], *jv = mass->joint_v[i - 1];
        nb0 += A[0][i];
        nb1 += A[1][i];
        nb2 += A[2][i];
        fb0 += A[3][i];
        fb1 += A[4][i];
        fb2 += A[5][i];
        bias->b_q[i - 1] = z[0] * nb0 + z[1] * nb1 + z[2] * nb2 + jv[0] * fb0 + jv[1] * fb1 + jv[2] * fb2;
    }
    nb0 += A[0][0];
    nb1 += A[1][0];
    nb2 += A[2][0];
    fb0 += A[3][0];
    fb1 += A[4][0];
    fb2 += A[5][0];
    bias->b_base[0] = fb0;
    bias->b_base[1] = fb1;
    bias->b_base[2] = fb2;
    bias->b_base[3] = nb0;
    bias->b_base[4] = nb1;
    bias->b_base[5] = nb2;
    for (k = 0; k < 6; ++k) {
        bias->base_twist[k] = twist[k];
    }

    /* reduction: c* = b_q - [J_Tb; H_bq]^T M_bb^-1 b_b, where
     * F_j^T M_bb^-1 b_b = L_g,j . I_g^-1 (n_b - g x f_b) + f_j . f_b / M */
    inv_m = SBMS_ONE / mass->mass_total_kg;
    {
        const sbms_real *g = mass->r0g;
        sbms_real rhs[3], z[3], ff0, ff1, ff2;
        rhs[0] = nb0 - (g[1] * fb2 - g[2] * fb1);
        rhs[1] = nb1 - (g[2] * fb0 - g[0] * fb2);
        rhs[2] = nb2 - (g[0] * fb1 - g[1] * fb0);
        l3_chol_solve(z, mass->Ig_L, rhs);
        ff0 = fb0 * inv_m;
        ff1 = fb1 * inv_m;
        ff2 = fb2 * inv_m;
        for (j = 0; j < n; ++j) {
            bias->cstar[j] = bias->b_q[j]
                             - (mass->Lg[0][j] * z[0] + mass->Lg[1][j] * z[1] + mass->Lg[2][j] * z[2]
                                + mass->JTb[0][j] * ff0 + mass->JTb[1][j] * ff1 + mass->JTb[2][j] * ff2);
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
