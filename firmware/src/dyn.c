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
 * columns of H_bq (n_j) and J_Tb (f_j), and (H_q)_ij = s_i^T F_j for i <= j (formed only on
 * request, sbms_dyn_joint_inertia: H*_q and c* do not need it). The per-link and per-joint
 * steps run in loops of their own over component-major arrays (restrict-qualified, so that
 * the compiler vectorizes them); only the sums from the tip run in order.
 *
 * Schur complement about the system CoM g: the base block M_bb is block-diagonal there,
 * so x = M_bb^-1 F for a force-like 6-vector F = [n; f] is
 *   x_w = I_g^-1 (n - g x f),  x_v = f / M + g x x_w,
 * with I_g = L_g L_g^T the rotational inertia of the whole system about g. The mass pass
 * keeps x_j = M_bb^-1 F_j per joint (Xbq, the base's reaction to joint j), so that
 *   H*_ij = s_i^T F_j - x_i^T F_j = t_i^T F_j,  t_i = s_i - x_i  (i <= j),
 * one 6-term product per entry as for H_q, the zero-momentum base twist is -Xbq qd and
 * c* = b_q - Xbq^T b_b.
 *
 * Newton-Euler pass (sbms_dyn_bias): velocities V_i and bias accelerations A_i
 * (base acceleration and qdd zero), body forces f_i = I_i A_i + V_i x* I_i V_i (formed at
 * each body's CoM, then moved to the base CoM), summed from the tip; the joint rows b_q
 * and base rows b_b of the full bias reduce to c* as above.
 */
#include "sbms/dyn.h"
#include "sbms/la.h"
#include "real_math.h"
#include "vec3.h"

/* a loop whose iterations are independent (every array restrict-qualified): gcc is told so,
 * as it checks at most 10 pairs of arrays for overlap at run time and otherwise leaves
 * the loop scalar; other compilers take the restrict qualifiers */
#if defined(__GNUC__) && !defined(__clang__)
#define DYN_INDEPENDENT _Pragma("GCC ivdep")
#else
#define DYN_INDEPENDENT
#endif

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

/* a link's first moment h = m r and inertia about the base CoM Io = Ic + m (|r|^2 E - r r^T)
 * (xx xy xz yy yz zz), from its inertia about its CoM in the base frame (Ic0..Ic5): Ic
 * and the CoM r of link i into column i of Ic and rb (kept for the bias), its mass, h
 * and Io into column i - 1 of m_out, h and Io (for the composite pass of joint i - 1) */
static inline void link_store(int i, sbms_real Ic0, sbms_real Ic1, sbms_real Ic2, sbms_real Ic3, sbms_real Ic4,
                              sbms_real Ic5, const sbms_real (*restrict r)[3], const sbms_real *restrict m,
                              sbms_real (*restrict Ic)[SBMS_MAX_BODIES], sbms_real (*restrict rb)[SBMS_MAX_BODIES],
                              sbms_real *restrict m_out, sbms_real (*restrict h)[SBMS_MAX_DOF],
                              sbms_real (*restrict Io)[SBMS_MAX_DOF])
{
    const sbms_real r0 = r[i][0], r1 = r[i][1], r2 = r[i][2], mi = m[i];
    const sbms_real h0 = mi * r0, h1 = mi * r1, h2 = mi * r2;
    const sbms_real hr = h0 * r0 + h1 * r1 + h2 * r2;
    Ic[0][i] = Ic0;
    Ic[1][i] = Ic1;
    Ic[2][i] = Ic2;
    Ic[3][i] = Ic3;
    Ic[4][i] = Ic4;
    Ic[5][i] = Ic5;
    rb[0][i] = r0;
    rb[1][i] = r1;
    rb[2][i] = r2;
    m_out[i - 1] = mi;
    h[0][i - 1] = h0;
    h[1][i - 1] = h1;
    h[2][i - 1] = h2;
    Io[0][i - 1] = Ic0 + (hr - h0 * r0);
    Io[1][i - 1] = Ic1 - h0 * r1;
    Io[2][i - 1] = Ic2 - h0 * r2;
    Io[3][i - 1] = Ic3 + (hr - h1 * r1);
    Io[4][i - 1] = Ic4 - h1 * r2;
    Io[5][i - 1] = Ic5 + (hr - h2 * r2);
}

/* the links' terms (link_store), each link's inertia about its CoM in the base frame
 * Ic = F I F^T from its joint frame F (component-major, kin) and its inertia I in that
 * frame: for diagonal inertias (principal axes, as is common in models) F diag(I) F^T,
 * else B B^T with B = F L, L the lower Cholesky factor of I (57 flops against 75 for
 * F I F^T). Both loops run over the links with every operand component-major, so that
 * the compiler forms two links per instruction. */
static void link_terms(int n, int diagonal, const sbms_real (*restrict F)[SBMS_MAX_BODIES],
                       const sbms_real (*restrict D)[SBMS_MAX_BODIES], const sbms_real (*restrict L)[SBMS_MAX_BODIES],
                       const sbms_real (*restrict r)[3], const sbms_real *restrict m,
                       sbms_real (*restrict Ic)[SBMS_MAX_BODIES], sbms_real (*restrict rb)[SBMS_MAX_BODIES],
                       sbms_real *restrict m_out, sbms_real (*restrict h)[SBMS_MAX_DOF],
                       sbms_real (*restrict Io)[SBMS_MAX_DOF])
{
    int i;
    if (diagonal) {
        DYN_INDEPENDENT
        for (i = 1; i <= n; ++i) {
            const sbms_real F0 = F[0][i], F1 = F[1][i], F2 = F[2][i], F3 = F[3][i], F4 = F[4][i], F5 = F[5][i];
            const sbms_real F6 = F[6][i], F7 = F[7][i], F8 = F[8][i];
            const sbms_real e0 = D[0][i], e1 = D[1][i], e2 = D[2][i];
            const sbms_real a0 = F0 * e0, a1 = F1 * e1, a2 = F2 * e2;
            const sbms_real a3 = F3 * e0, a4 = F4 * e1, a5 = F5 * e2;
            const sbms_real a6 = F6 * e0, a7 = F7 * e1, a8 = F8 * e2;
            link_store(i, a0 * F0 + a1 * F1 + a2 * F2, a0 * F3 + a1 * F4 + a2 * F5, a0 * F6 + a1 * F7 + a2 * F8,
                       a3 * F3 + a4 * F4 + a5 * F5, a3 * F6 + a4 * F7 + a5 * F8, a6 * F6 + a7 * F7 + a8 * F8, r, m, Ic,
                       rb, m_out, h, Io);
        }
    } else {
        DYN_INDEPENDENT
        for (i = 1; i <= n; ++i) {
            const sbms_real F0 = F[0][i], F1 = F[1][i], F2 = F[2][i], F3 = F[3][i], F4 = F[4][i], F5 = F[5][i];
            const sbms_real F6 = F[6][i], F7 = F[7][i], F8 = F[8][i];
            const sbms_real l00 = L[0][i], l10 = L[1][i], l11 = L[2][i], l20 = L[3][i], l21 = L[4][i], l22 = L[5][i];
            const sbms_real b0 = F0 * l00 + F1 * l10 + F2 * l20, b1 = F1 * l11 + F2 * l21, b2 = F2 * l22;
            const sbms_real b3 = F3 * l00 + F4 * l10 + F5 * l20, b4 = F4 * l11 + F5 * l21, b5 = F5 * l22;
            const sbms_real b6 = F6 * l00 + F7 * l10 + F8 * l20, b7 = F7 * l11 + F8 * l21, b8 = F8 * l22;
            link_store(i, b0 * b0 + b1 * b1 + b2 * b2, b0 * b3 + b1 * b4 + b2 * b5, b0 * b6 + b1 * b7 + b2 * b8,
                       b3 * b3 + b4 * b4 + b5 * b5, b3 * b6 + b4 * b7 + b5 * b8, b6 * b6 + b7 * b7 + b8 * b8, r, m, Ic,
                       rb, m_out, h, Io);
        }
    }
}

/* every joint's unit twist s_j = [z; v] = [z; p x z] and F_j = IC s_j = [n; f] from its
 * composite (mass m, first moment h in H_bq's storage, inertia about the base CoM in Io):
 * n = IC_o z + h x v, f = m v - h x z; n overwrites h */
static void composite_forces(int n, const sbms_real (*restrict p)[3], const sbms_real (*restrict z)[3],
                             const sbms_real *restrict m, sbms_real (*restrict Io)[SBMS_MAX_DOF],
                             sbms_real (*restrict s)[SBMS_MAX_DOF], sbms_real (*restrict Hbq)[SBMS_MAX_DOF],
                             sbms_real (*restrict JTb)[SBMS_MAX_DOF])
{
    int j;
    for (j = 0; j < n; ++j) {
        const sbms_real z0 = z[j][0], z1 = z[j][1], z2 = z[j][2];
        const sbms_real v0 = p[j][1] * z2 - p[j][2] * z1;
        const sbms_real v1 = p[j][2] * z0 - p[j][0] * z2;
        const sbms_real v2 = p[j][0] * z1 - p[j][1] * z0;
        const sbms_real mj = m[j], h0 = Hbq[0][j], h1 = Hbq[1][j], h2 = Hbq[2][j];
        s[0][j] = z0;
        s[1][j] = z1;
        s[2][j] = z2;
        s[3][j] = v0;
        s[4][j] = v1;
        s[5][j] = v2;
        Hbq[0][j] = Io[0][j] * z0 + Io[1][j] * z1 + Io[2][j] * z2 + (h1 * v2 - h2 * v1);
        Hbq[1][j] = Io[1][j] * z0 + Io[3][j] * z1 + Io[4][j] * z2 + (h2 * v0 - h0 * v2);
        Hbq[2][j] = Io[2][j] * z0 + Io[4][j] * z1 + Io[5][j] * z2 + (h0 * v1 - h1 * v0);
        JTb[0][j] = mj * v0 - (h1 * z2 - h2 * z1);
        JTb[1][j] = mj * v1 - (h2 * z0 - h0 * z2);
        JTb[2][j] = mj * v2 - (h0 * z1 - h1 * z0);
    }
}

/* eq. (4): H*_q = H_q - [J_Tb; H_bq]^T M_bb^-1 [J_Tb; H_bq], whose (i, j) entry is t_i . F_j
 * for i <= j (F_j = [n; f], the columns of H_bq and J_Tb); row j of the lower triangle,
 * then mirrored */
static void hstar_rows(int n, sbms_real (*restrict T)[SBMS_MAX_DOF], sbms_real (*restrict Hbq)[SBMS_MAX_DOF],
                       sbms_real (*restrict JTb)[SBMS_MAX_DOF], sbms_real (*restrict H)[SBMS_MAX_DOF])
{
    int i, j;
    for (j = 0; j < n; ++j) {
        const sbms_real n0 = Hbq[0][j], n1 = Hbq[1][j], n2 = Hbq[2][j];
        const sbms_real f0 = JTb[0][j], f1 = JTb[1][j], f2 = JTb[2][j];
        sbms_real *hs = H[j];
        /* not unrolled: unrolled completely (i <= j < SBMS_MAX_DOF), the loop lets gcc hoist
         * every row of T out of the j loop and spill them (other compilers ignore this) */
#pragma GCC unroll 1
        for (i = 0; i <= j; ++i) {
            hs[i] = T[0][i] * n0 + T[1][i] * n1 + T[2][i] * n2 + T[3][i] * f0 + T[4][i] * f1 + T[5][i] * f2;
        }
        for (i = 0; i < j; ++i) {
            H[i][j] = hs[i];
        }
    }
}

sbms_status_t sbms_dyn_mass(const sbms_model_t *model, const sbms_kin_t *kin, sbms_mass_t *mass)
{
    /* composite mass, first moment and inertia (upper triangle: xx xy xz yy yz zz) of all
     * links; the subtree masses per joint */
    sbms_real cm, ch0, ch1, ch2, c00, c01, c02, c11, c12, c22;
    sbms_real cms[SBMS_MAX_DOF];
    /* per joint, component-major so that the O(n^2) loop runs over contiguous rows: first
     * the composite inertia IC_o of the bodies joint j moves (xx xy xz yy yz zz), then
     * t_j = s_j - M_bb^-1 F_j, the joint's twist less the base's reaction, so that
     * H*_ij = t_i . F_j (i <= j) */
    sbms_real T[6][SBMS_MAX_DOF];
    sbms_real Ig[9], L[9], inv_m, d0, d1, d2;
    int n, j, k;

    if (model == 0 || kin == 0 || mass == 0 || model->prepared != SBMS_MODEL_PREPARED) {
        return SBMS_E_ARG;
    }
    n = model->n;
    if (n < 1 || n > SBMS_MAX_DOF || kin->n != n) {
        return SBMS_E_ARG;
    }
    mass->n = n;
    mass->Hstar_factored = 0;

    /* each link's inertia about its CoM in the base frame and its CoM, kept for the bias
     * (whether every link's inertia is diagonal in its joint frame, principal axes as is common
     * in models, was found by sbms_model_prepare); its mass, first moment and inertia about
     * the base CoM for the composite pass (link j+1 in column j of cms, of H_bq's storage
     * and of T, free until then) */
    link_terms(n, model->links_inertia_diagonal, kin->R_b_frame, model->frame_inertia_diag,
               model->frame_inertia_factor, kin->r_b_com,
               model->body_mass, mass->body_Ic, mass->body_r, cms, mass->Hbq, T);

    /* composite-rigid-body pass: the sums over the subtree of each joint, from the tip
     * (the composite mass, first moment and inertia about the base CoM of the bodies
     * joint j moves), then s_j and F_j = IC_(j+1) s_j for every joint on its own */
    for (j = n - 2; j >= 0; --j) {
        cms[j] += cms[j + 1];
        for (k = 0; k < 3; ++k) {
            mass->Hbq[k][j] += mass->Hbq[k][j + 1];
        }
        for (k = 0; k < 6; ++k) {
            T[k][j] += T[k][j + 1];
        }
    }
    cm = cms[0];
    ch0 = mass->Hbq[0][0];
    ch1 = mass->Hbq[1][0];
    ch2 = mass->Hbq[2][0];
    c00 = T[0][0];
    c01 = T[1][0];
    c02 = T[2][0];
    c11 = T[3][0];
    c12 = T[4][0];
    c22 = T[5][0];
    composite_forces(n, kin->p_b_joint, kin->z_b_joint, cms, T, mass->joint_s, mass->Hbq, mass->JTb);

    /* the whole system: H_b, total mass, CoM; the base (body 0) has R = E and r = 0 */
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
        mass->body_Ic[0][0] = I0[0];
        mass->body_Ic[1][0] = I0[1];
        mass->body_Ic[2][0] = I0[2];
        mass->body_Ic[3][0] = I0[4];
        mass->body_Ic[4][0] = I0[5];
        mass->body_Ic[5][0] = I0[8];
        mass->body_r[0][0] = SBMS_ZERO;
        mass->body_r[1][0] = SBMS_ZERO;
        mass->body_r[2][0] = SBMS_ZERO;
    }
    mass->mass_total_kg = cm;
    inv_m = SBMS_ONE / cm;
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
        L[3] = l10;
        L[6] = l20;
        L[7] = l21;
        mass->Ig_L[0] = L[0];
        mass->Ig_L[1] = SBMS_ZERO;
        mass->Ig_L[2] = SBMS_ZERO;
        mass->Ig_L[3] = l10;
        mass->Ig_L[4] = L[4];
        mass->Ig_L[5] = SBMS_ZERO;
        mass->Ig_L[6] = l20;
        mass->Ig_L[7] = l21;
        mass->Ig_L[8] = L[8];
    }

    /* per joint: angular momentum about the system CoM (L_g), the base twist per unit
     * momentum x = M_bb^-1 F_j (rotational part I_g^-1 L_g, then the base CoM velocity
     * f / M + g x x_w) and t_j = s_j - x, in T; then H*_q */
    {
        const sbms_real g0 = mass->r0g[0], g1 = mass->r0g[1], g2 = mass->r0g[2];
        const sbms_real L10 = L[3], L20 = L[6], L21 = L[7];
        for (j = 0; j < n; ++j) {
            const sbms_real f0 = mass->JTb[0][j], f1 = mass->JTb[1][j], f2 = mass->JTb[2][j];
            const sbms_real l0 = mass->Hbq[0][j] - (g1 * f2 - g2 * f1);
            const sbms_real l1 = mass->Hbq[1][j] - (g2 * f0 - g0 * f2);
            const sbms_real l2 = mass->Hbq[2][j] - (g0 * f1 - g1 * f0);
            const sbms_real u0 = l0 * d0;
            const sbms_real u1 = (l1 - L10 * u0) * d1;
            const sbms_real u2 = (l2 - L20 * u0 - L21 * u1) * d2;
            const sbms_real xw2 = u2 * d2;
            const sbms_real xw1 = (u1 - L21 * xw2) * d1;
            const sbms_real xw0 = (u0 - L10 * xw1 - L20 * xw2) * d0;
            const sbms_real xv0 = f0 * inv_m + (g1 * xw2 - g2 * xw1);
            const sbms_real xv1 = f1 * inv_m + (g2 * xw0 - g0 * xw2);
            const sbms_real xv2 = f2 * inv_m + (g0 * xw1 - g1 * xw0);
            mass->Lg[0][j] = l0;
            mass->Lg[1][j] = l1;
            mass->Lg[2][j] = l2;
            mass->Xbq[0][j] = xv0;
            mass->Xbq[1][j] = xv1;
            mass->Xbq[2][j] = xv2;
            mass->Xbq[3][j] = xw0;
            mass->Xbq[4][j] = xw1;
            mass->Xbq[5][j] = xw2;
            T[0][j] = mass->joint_s[0][j] - xw0;
            T[1][j] = mass->joint_s[1][j] - xw1;
            T[2][j] = mass->joint_s[2][j] - xw2;
            T[3][j] = mass->joint_s[3][j] - xv0;
            T[4][j] = mass->joint_s[4][j] - xv1;
            T[5][j] = mass->joint_s[5][j] - xv2;
        }
    }
    hstar_rows(n, T, mass->Hbq, mass->JTb, mass->Hstar);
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

/* eq. (3): [v0; w0] = -M_bb^-1 [J_Tb; H_bq] qd = -Xbq qd (qd already checked) */
static void zero_momentum_twist(const sbms_mass_t *mass, const sbms_real qd[], sbms_real base_twist[6])
{
    sbms_real t0 = SBMS_ZERO, t1 = SBMS_ZERO, t2 = SBMS_ZERO, t3 = SBMS_ZERO, t4 = SBMS_ZERO, t5 = SBMS_ZERO;
    int j;
    for (j = 0; j < mass->n; ++j) {
        const sbms_real x = qd[j];
        t0 += mass->Xbq[0][j] * x;
        t1 += mass->Xbq[1][j] * x;
        t2 += mass->Xbq[2][j] * x;
        t3 += mass->Xbq[3][j] * x;
        t4 += mass->Xbq[4][j] * x;
        t5 += mass->Xbq[5][j] * x;
    }
    base_twist[0] = -t0;
    base_twist[1] = -t1;
    base_twist[2] = -t2;
    base_twist[3] = -t3;
    base_twist[4] = -t4;
    base_twist[5] = -t5;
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

/* (H_q)_ij = s_i . F_j for i <= j (joint i moves the subtree of joint j) */
static sbms_real joint_inertia_entry(const sbms_mass_t *mass, int i, int j)
{
    return mass->joint_s[0][i] * mass->Hbq[0][j] + mass->joint_s[1][i] * mass->Hbq[1][j]
           + mass->joint_s[2][i] * mass->Hbq[2][j] + mass->joint_s[3][i] * mass->JTb[0][j]
           + mass->joint_s[4][i] * mass->JTb[1][j] + mass->joint_s[5][i] * mass->JTb[2][j];
}

sbms_status_t sbms_dyn_joint_inertia(const sbms_mass_t *mass, sbms_real Hq[][SBMS_MAX_DOF])
{
    int i, j;
    if (mass == 0 || Hq == 0 || mass->n < 1 || mass->n > SBMS_MAX_DOF) {
        return SBMS_E_ARG;
    }
    for (j = 0; j < mass->n; ++j) {
        for (i = 0; i <= j; ++i) {
            const sbms_real h = joint_inertia_entry(mass, i, j);
            Hq[j][i] = h;
            Hq[i][j] = h;
        }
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
    /* 2T = nu_b . h_b + qd . (M_qb nu_b + H_q qd), H_q's entries formed as they are used */
    for (i = 0; i < 6; ++i) {
        twice += base_twist[i] * hb[i];
    }
    for (j = 0; j < mass->n; ++j) {
        sbms_real row = SBMS_ZERO;
        for (i = 0; i < 3; ++i) {
            row += mass->JTb[i][j] * base_twist[i] + mass->Hbq[i][j] * base_twist[3 + i];
        }
        for (i = 0; i < mass->n; ++i) {
            row += (i <= j ? joint_inertia_entry(mass, i, j) : joint_inertia_entry(mass, j, i)) * qd[i];
        }
        twice += qd[j] * row;
    }
    *energy_J = SBMS_HALF * twice;
    return SBMS_OK;
}

/* dst[k][i] = dst[k][i - 1] + src[k][i] for i = 1..n, the 6 sums held in locals (src may
 * be dst) */
static inline void running_sums(sbms_real (*dst)[SBMS_MAX_BODIES], sbms_real (*src)[SBMS_MAX_BODIES], int n)
{
    sbms_real s0 = dst[0][0], s1 = dst[1][0], s2 = dst[2][0], s3 = dst[3][0], s4 = dst[4][0], s5 = dst[5][0];
    int i;
    for (i = 1; i <= n; ++i) {
        s0 += src[0][i];
        s1 += src[1][i];
        s2 += src[2][i];
        s3 += src[3][i];
        s4 += src[4][i];
        s5 += src[5][i];
        dst[0][i] = s0;
        dst[1][i] = s1;
        dst[2][i] = s2;
        dst[3][i] = s3;
        dst[4][i] = s4;
        dst[5][i] = s5;
    }
}

/* the forward pass of sbms_dyn_bias for bodies 1..n, given V of the base: joint i-1
 * adds its twist s qd to V; its axis moves with V, adding V x (s qd) to A (the base:
 * A = 0) */
static inline void joint_motion(const sbms_real (*restrict js)[SBMS_MAX_DOF], const sbms_real *restrict qd,
                                sbms_real (*restrict V)[SBMS_MAX_BODIES],
                                sbms_real (*restrict A)[SBMS_MAX_BODIES], int n)
{
    int i, k;
    /* joint i-1's twist s qd, kept in A for the sweeps below, and V */
    for (i = 1; i <= n; ++i) {
        for (k = 0; k < 6; ++k) {
            A[k][i] = js[k][i - 1] * qd[i - 1];
        }
    }
    running_sums(V, A, n);
    /* each joint's term V x (s qd), body by body, then summed from the base */
    for (i = 1; i <= n; ++i) {
        const sbms_real sw0 = A[0][i], sw1 = A[1][i], sw2 = A[2][i];
        const sbms_real sv0 = A[3][i], sv1 = A[4][i], sv2 = A[5][i];
        const sbms_real w0 = V[0][i], w1 = V[1][i], w2 = V[2][i];
        const sbms_real v0 = V[3][i], v1 = V[4][i], v2 = V[5][i];
        A[0][i] = w1 * sw2 - w2 * sw1;
        A[1][i] = w2 * sw0 - w0 * sw2;
        A[2][i] = w0 * sw1 - w1 * sw0;
        A[3][i] = (w1 * sv2 - w2 * sv1) + (v1 * sw2 - v2 * sw1);
        A[4][i] = (w2 * sv0 - w0 * sv2) + (v2 * sw0 - v0 * sw2);
        A[5][i] = (w0 * sv1 - w1 * sv0) + (v0 * sw1 - v1 * sw0);
    }
    for (k = 0; k < 6; ++k) {
        A[k][0] = SBMS_ZERO;
    }
    running_sums(A, A, n);
}

/* the body forces of bodies first..last, each on its own (sbms_dyn_bias): Newton-Euler
 * at the body's CoM, moved to the base CoM, written over A */
static inline void body_forces(const sbms_real (*Ic)[SBMS_MAX_BODIES], const sbms_real (*rc)[SBMS_MAX_BODIES],
                               const sbms_real *mb, sbms_real (*restrict V)[SBMS_MAX_BODIES],
                               sbms_real (*restrict A)[SBMS_MAX_BODIES], int first, int last)
{
    int i;
    for (i = first; i <= last; ++i) {
        const sbms_real I0 = Ic[0][i], I1 = Ic[1][i], I2 = Ic[2][i], I4 = Ic[3][i], I5 = Ic[4][i], I8 = Ic[5][i];
        const sbms_real r0 = rc[0][i], r1 = rc[1][i], r2 = rc[2][i], m = mb[i];
        const sbms_real w0 = V[0][i], w1 = V[1][i], w2 = V[2][i];
        const sbms_real v0 = V[3][i], v1 = V[4][i], v2 = V[5][i];
        const sbms_real aw0 = A[0][i], aw1 = A[1][i], aw2 = A[2][i];
        const sbms_real av0 = A[3][i], av1 = A[4][i], av2 = A[5][i];
        const sbms_real c0 = v0 + (w1 * r2 - w2 * r1);
        const sbms_real c1 = v1 + (w2 * r0 - w0 * r2);
        const sbms_real c2 = v2 + (w0 * r1 - w1 * r0);
        const sbms_real f0 = m * (av0 + (aw1 * r2 - aw2 * r1) + (w1 * c2 - w2 * c1));
        const sbms_real f1 = m * (av1 + (aw2 * r0 - aw0 * r2) + (w2 * c0 - w0 * c2));
        const sbms_real f2 = m * (av2 + (aw0 * r1 - aw1 * r0) + (w0 * c1 - w1 * c0));
        const sbms_real iw0 = I0 * w0 + I1 * w1 + I2 * w2;
        const sbms_real iw1 = I1 * w0 + I4 * w1 + I5 * w2;
        const sbms_real iw2 = I2 * w0 + I5 * w1 + I8 * w2;
        A[0][i] = I0 * aw0 + I1 * aw1 + I2 * aw2 + (w1 * iw2 - w2 * iw1) + (r1 * f2 - r2 * f1);
        A[1][i] = I1 * aw0 + I4 * aw1 + I5 * aw2 + (w2 * iw0 - w0 * iw2) + (r2 * f0 - r0 * f2);
        A[2][i] = I2 * aw0 + I5 * aw1 + I8 * aw2 + (w0 * iw1 - w1 * iw0) + (r0 * f1 - r1 * f0);
        A[3][i] = f0;
        A[4][i] = f1;
        A[5][i] = f2;
    }
}

sbms_status_t sbms_dyn_bias(const sbms_model_t *model, const sbms_kin_t *kin,
                            const sbms_mass_t *mass, const sbms_real qd[],
                            const sbms_real base_twist[6], sbms_bias_t *bias)
{
    /* spatial velocities V = [w; v] (v: of the body point at the base CoM) and bias
     * accelerations A = [aw; av], then (overwritten body by body) the body forces
     * [moment about the base CoM; force], component-major: scratch in the caller's bias
     * struct (dyn.h), not on the stack */
    sbms_real (*restrict V)[SBMS_MAX_BODIES];
    sbms_real (*restrict A)[SBMS_MAX_BODIES];
    const sbms_real (*Ic)[SBMS_MAX_BODIES];
    const sbms_real (*rc)[SBMS_MAX_BODIES];
    const sbms_real *mb;
    sbms_real twist[6];
    sbms_real nb0, nb1, nb2, fb0, fb1, fb2;
    int n, i, j, k, base_apart;

    if (model == 0 || kin == 0 || mass == 0 || qd == 0 || bias == 0) {
        return SBMS_E_ARG;
    }
    n = model->n;
    if (n < 1 || n > SBMS_MAX_DOF || kin->n != n || mass->n != n) {
        return SBMS_E_ARG;
    }
    if (!v_all_finite(qd, n)) {
        return SBMS_E_NONFINITE;
    }
    V = bias->work_V;
    A = bias->work_A;
    Ic = mass->body_Ic;
    rc = mass->body_r;
    mb = model->body_mass;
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

    /* forward pass: the base's V is the twist */
    V[0][0] = twist[3];
    V[1][0] = twist[4];
    V[2][0] = twist[5];
    V[3][0] = twist[0];
    V[4][0] = twist[1];
    V[5][0] = twist[2];
    joint_motion(mass->joint_s, qd, V, A, n);

    /* body forces, each body on its own, Newton-Euler at its CoM r: the CoM's
     * acceleration a_c = av + aw x r + w x (v + w x r), force m a_c, moment about the CoM
     * Ic aw + w x (Ic w), taken to the base CoM with r x f. The base (r = 0, A = 0) is done
     * apart below, which is cheaper, except when that would leave the loop an odd count of
     * bodies: a vectorized loop (two bodies per instruction) then needs a scalar tail */
    base_apart = (n % 2 == 0);
    if (base_apart) {                   /* two calls: each loop has a constant start */
        body_forces(Ic, rc, mb, V, A, 1, n);
    } else {
        body_forces(Ic, rc, mb, V, A, 0, n);
    }

    /* backward pass: the subtree forces (in A, from the tip), then projected on each joint */
    for (i = n - 1; i >= 1; --i) {
        for (k = 0; k < 6; ++k) {
            A[k][i] += A[k][i + 1];
        }
    }
    for (j = 0; j < n; ++j) {
        bias->b_q[j] = mass->joint_s[0][j] * A[0][j + 1] + mass->joint_s[1][j] * A[1][j + 1]
                       + mass->joint_s[2][j] * A[2][j + 1] + mass->joint_s[3][j] * A[3][j + 1]
                       + mass->joint_s[4][j] * A[4][j + 1] + mass->joint_s[5][j] * A[5][j + 1];
    }
    /* the base's own force: m w x v and w x (I w) at its CoM, the reference point (when
     * the loop above has not done it) */
    if (!base_apart) {
        nb0 = A[0][1] + A[0][0];
        nb1 = A[1][1] + A[1][0];
        nb2 = A[2][1] + A[2][0];
        fb0 = A[3][1] + A[3][0];
        fb1 = A[4][1] + A[4][0];
        fb2 = A[5][1] + A[5][0];
    } else {
        const sbms_real w0 = V[0][0], w1 = V[1][0], w2 = V[2][0];
        const sbms_real v0 = V[3][0], v1 = V[4][0], v2 = V[5][0];
        const sbms_real m = mb[0];
        const sbms_real iw0 = Ic[0][0] * w0 + Ic[1][0] * w1 + Ic[2][0] * w2;
        const sbms_real iw1 = Ic[1][0] * w0 + Ic[3][0] * w1 + Ic[4][0] * w2;
        const sbms_real iw2 = Ic[2][0] * w0 + Ic[4][0] * w1 + Ic[5][0] * w2;
        nb0 = A[0][1] + (w1 * iw2 - w2 * iw1);
        nb1 = A[1][1] + (w2 * iw0 - w0 * iw2);
        nb2 = A[2][1] + (w0 * iw1 - w1 * iw0);
        fb0 = A[3][1] + m * (w1 * v2 - w2 * v1);
        fb1 = A[4][1] + m * (w2 * v0 - w0 * v2);
        fb2 = A[5][1] + m * (w0 * v1 - w1 * v0);
    }
    bias->b_base[0] = fb0;
    bias->b_base[1] = fb1;
    bias->b_base[2] = fb2;
    bias->b_base[3] = nb0;
    bias->b_base[4] = nb1;
    bias->b_base[5] = nb2;
    for (k = 0; k < 6; ++k) {
        bias->base_twist[k] = twist[k];
    }

    /* reduction: c* = b_q - [J_Tb; H_bq]^T M_bb^-1 b_b = b_q - Xbq^T b_b (M_bb symmetric) */
    for (j = 0; j < n; ++j) {
        bias->cstar[j] = bias->b_q[j]
                         - (mass->Xbq[0][j] * fb0 + mass->Xbq[1][j] * fb1 + mass->Xbq[2][j] * fb2
                            + mass->Xbq[3][j] * nb0 + mass->Xbq[4][j] * nb1 + mass->Xbq[5][j] * nb2);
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
