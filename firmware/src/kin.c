/*
 * kin.c - forward kinematics of the serial arm in the base frame.
 *
 * One pass from the base with the current body's joint frame F and CoM r held in scalar
 * locals, so that each joint costs one sine/cosine pair and the turn of two columns of F
 * (a coordinate axis, where the joint frames are the body frames), or of two pairs of
 * columns (a general axis, in the Denavit-Hartenberg joint frames of model.h); every
 * output is written once.
 */
#include <stdint.h>

#include "sbms/kin.h"
#include "sbms/la.h"
#include "real_math.h"
#include "vec3.h"

#ifndef SBMS_REAL_FLOAT
/* largest |angle| (rad) the polynomial takes (below, libm), and its bit pattern */
#define KIN_POLY_MAX 1e5
#define KIN_POLY_MAX_BITS 0x40F86A0000000000u
#define KIN_ABS_BITS 0x7FFFFFFFFFFFFFFFu

/* a double and its bits (IEEE 754 binary64) */
typedef union {
    sbms_real d;
    uint64_t u;
} kin_bits_t;

/*
 * sin and cos of one angle x + off, |x| <= 1e5 and |off| <= pi, without a branch (the
 * offset added to the exact x - k pi/2 head, so that it rounds once at the reduced
 * argument's scale: x + off itself would round at x's), so that the loop over the joints
 * is vectorized: the argument reduced by the nearest multiple k of pi/2 (Cody-Waite, pi/2
 * split into a 33-bit head and a tail, so k pi/2 is exact in the head for |k| < 2^20;
 * t + copysign(1/2, t) truncated rounds half away from zero), then the minimax
 * polynomials of fdlibm's __kernel_sin and __kernel_cos on |r| <= pi/4 (error below one
 * ulp), and the quadrant k mod 4 chosen on the bits. Raises
 * no exception for |x| <= 1e5.
 */
static inline void kin_sincos_poly(sbms_real x, sbms_real off, sbms_real *s, sbms_real *c)
{
    static const sbms_real two_over_pi = 6.36619772367581382433e-01;
    static const sbms_real pio2_hi = 1.57079632673412561417e+00;
    static const sbms_real pio2_lo = 6.07710050650619224932e-11;
    static const sbms_real S1 = -1.66666666666666324348e-01, S2 = 8.33333333332248946124e-03,
                           S3 = -1.98412698298579493134e-04, S4 = 2.75573137070700676789e-06,
                           S5 = -2.50507602534068634195e-08, S6 = 1.58969099521155010221e-10;
    static const sbms_real C1 = 4.16666666666666019037e-02, C2 = -1.38888888888741095749e-03,
                           C3 = 2.48015872894767294178e-05, C4 = -2.75573143513906633035e-07,
                           C5 = 2.08757232129817482790e-09, C6 = -1.13596475577881948265e-11;
    const sbms_real t = (x + off) * two_over_pi;
    const int k = (int)(t + copysign(SBMS_HALF, t));
    const sbms_real kr = (sbms_real)k;
    const sbms_real r = ((x - kr * pio2_hi) + off) - kr * pio2_lo;
    const sbms_real z = r * r;
    const sbms_real sr = r + r * z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))));
    const sbms_real cr = (SBMS_ONE - SBMS_HALF * z) + z * z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
    /* quadrant k mod 4 (two's complement): 0 (sr, cr), 1 (cr, -sr), 2 (-sr, -cr),
     * 3 (-cr, sr); chosen on the bits (a floating select or compare is not if-converted
     * under -ftrapping-math), the sign flipped by its bit */
    const uint64_t odd = (uint64_t)0 - (uint64_t)(k & 1);
    const uint64_t neg_s = (uint64_t)(k & 2) << 62;
    const uint64_t neg_c = (uint64_t)((k + 1) & 2) << 62;
    kin_bits_t bs, bc;
    bs.d = sr;
    bc.d = cr;
    {
        const uint64_t us = bs.u, uc = bc.u;
        bs.u = ((us & ~odd) | (uc & odd)) ^ neg_s;
        bc.u = ((uc & ~odd) | (us & odd)) ^ neg_c;
    }
    *s = bs.d;
    *c = bc.d;
}

/* 1 if some |q_j| is not <= 1e5 (a NaN, an infinity or a wide angle), by the bits of the
 * magnitude (no floating-point compare, so no exception on a NaN) */
static int kin_any_wide(const sbms_real q[], int n)
{
    unsigned int wide = 0u;
    int j;
    for (j = 0; j < n; ++j) {
        kin_bits_t b;
        b.d = q[j];
        wide |= (unsigned int)((b.u & KIN_ABS_BITS) > KIN_POLY_MAX_BITS);
    }
    return wide != 0u;
}
#endif

/*
 * sin and cos of every q_j + theta_j (the joint frame's offset, model.h: 0 when every
 * axis is a coordinate axis); SBMS_E_NONFINITE for a non-finite q_j. The float build
 * takes libm's. The double build makes no libm call for |q_j| <= 1e5 (all of them in one
 * branch-free pass, kin_sincos_poly) and takes libm's for a wider angle, of q_j alone,
 * then the sum formulas.
 */
static sbms_status_t kin_sincos(const sbms_model_t *model, const sbms_real q[], int n, sbms_real sq[],
                                sbms_real cq[])
{
    /* one definition for both precisions, so that coverage tools see one function */
    const sbms_real *th = model->joint_frame_offset_rad;
    const sbms_real *co = model->joint_frame_offset_cos, *so = model->joint_frame_offset_sin;
    int j;
#ifdef SBMS_REAL_FLOAT
    (void)th;                                    /* the float build always takes libm's */
#else
    if (!kin_any_wide(q, n)) {
        for (j = 0; j < n; ++j) {
            kin_sincos_poly(q[j], th[j], &sq[j], &cq[j]);
        }
        return SBMS_OK;
    }
#endif
    if (!sbms_la_all_finite(q, n)) {
        return SBMS_E_NONFINITE;
    }
    for (j = 0; j < n; ++j) {
        sbms_real s, c;
#ifndef SBMS_REAL_FLOAT
        if (SBMS_FABS(q[j]) <= SBMS_R(KIN_POLY_MAX)) {
            kin_sincos_poly(q[j], th[j], &sq[j], &cq[j]);
            continue;
        }
#endif
        s = SBMS_SIN(q[j]);
        c = SBMS_COS(q[j]);
        sq[j] = s * co[j] + c * so[j];
        cq[j] = c * co[j] - s * so[j];
    }
    return SBMS_OK;
}

/* columns ca, cb of the rotation (rows x, y, z) turned into each other by Rot(e_m, q):
 * ca' = c ca + s cb, cb' = c cb - s ca */
static inline void kin_turn(sbms_real *a0, sbms_real *a1, sbms_real *a2, sbms_real *b0, sbms_real *b1,
                            sbms_real *b2, sbms_real s, sbms_real c)
{
    const sbms_real x0 = *a0, x1 = *a1, x2 = *a2, y0 = *b0, y1 = *b1, y2 = *b2;
    *a0 = c * x0 + s * y0;
    *a1 = c * x1 + s * y1;
    *a2 = c * x2 + s * y2;
    *b0 = c * y0 - s * x0;
    *b1 = c * y1 - s * x1;
    *b2 = c * y2 - s * x2;
}

/* the rotation held in locals (row-major R0..R8) written out */
static inline void kin_store_rot(sbms_real out[9], sbms_real R0, sbms_real R1, sbms_real R2, sbms_real R3,
                                 sbms_real R4, sbms_real R5, sbms_real R6, sbms_real R7, sbms_real R8)
{
    out[0] = R0;
    out[1] = R1;
    out[2] = R2;
    out[3] = R3;
    out[4] = R4;
    out[5] = R5;
    out[6] = R6;
    out[7] = R7;
    out[8] = R8;
}

/* the joint frame in locals as column i of the component-major frames */
static inline void kin_store_frame(sbms_real (*F)[SBMS_MAX_BODIES], int i, sbms_real R0, sbms_real R1, sbms_real R2,
                                   sbms_real R3, sbms_real R4, sbms_real R5, sbms_real R6, sbms_real R7, sbms_real R8)
{
    F[0][i] = R0;
    F[1][i] = R1;
    F[2][i] = R2;
    F[3][i] = R3;
    F[4][i] = R4;
    F[5][i] = R5;
    F[6][i] = R6;
    F[7][i] = R7;
    F[8][i] = R8;
}

/* out = R C^T for the rotation in locals (row-major R0..R8) and a row-major C: a body's
 * orientation from its joint frame F = R and the model's C */
static inline void kin_frame_to_body(sbms_real out[9], sbms_real R0, sbms_real R1, sbms_real R2, sbms_real R3,
                                     sbms_real R4, sbms_real R5, sbms_real R6, sbms_real R7, sbms_real R8,
                                     const sbms_real C[9])
{
    out[0] = R0 * C[0] + R1 * C[1] + R2 * C[2];
    out[1] = R0 * C[3] + R1 * C[4] + R2 * C[5];
    out[2] = R0 * C[6] + R1 * C[7] + R2 * C[8];
    out[3] = R3 * C[0] + R4 * C[1] + R5 * C[2];
    out[4] = R3 * C[3] + R4 * C[4] + R5 * C[5];
    out[5] = R3 * C[6] + R4 * C[7] + R5 * C[8];
    out[6] = R6 * C[0] + R7 * C[1] + R8 * C[2];
    out[7] = R6 * C[3] + R7 * C[4] + R8 * C[5];
    out[8] = R6 * C[6] + R7 * C[7] + R8 * C[8];
}

/* o = base + R v for the rotation in locals (row-major R0..R8) */
static inline void kin_offset_general(sbms_real o[3], sbms_real base0, sbms_real base1, sbms_real base2,
                                      sbms_real R0, sbms_real R1, sbms_real R2, sbms_real R3, sbms_real R4,
                                      sbms_real R5, sbms_real R6, sbms_real R7, sbms_real R8, const sbms_real v[3])
{
    o[0] = base0 + (R0 * v[0] + R1 * v[1] + R2 * v[2]);
    o[1] = base1 + (R3 * v[0] + R4 * v[1] + R5 * v[2]);
    o[2] = base2 + (R6 * v[0] + R7 * v[1] + R8 * v[2]);
}

/* the same for v along e_m, m = axis (sbms_model_prepare; -1: general): the other
 * products are exact zeros, so v_m times column m of R is the same sum */
static inline void kin_offset(sbms_real o[3], sbms_real base0, sbms_real base1, sbms_real base2, sbms_real R0,
                              sbms_real R1, sbms_real R2, sbms_real R3, sbms_real R4, sbms_real R5, sbms_real R6,
                              sbms_real R7, sbms_real R8, const sbms_real v[3], int axis)
{
    switch (axis) {
    case 0:
        o[0] = base0 + R0 * v[0];
        o[1] = base1 + R3 * v[0];
        o[2] = base2 + R6 * v[0];
        break;
    case 1:
        o[0] = base0 + R1 * v[1];
        o[1] = base1 + R4 * v[1];
        o[2] = base2 + R7 * v[1];
        break;
    case 2:
        o[0] = base0 + R2 * v[2];
        o[1] = base1 + R5 * v[2];
        o[2] = base2 + R8 * v[2];
        break;
    default:
        kin_offset_general(o, base0, base1, base2, R0, R1, R2, R3, R4, R5, R6, R7, R8, v);
        break;
    }
}

/* ua_i = F_i a_i and ub_i = F_i b_i for bodies 0..n (a_0 = 0), from the component-major
 * frames and offsets: independent bodies, every array restrict-qualified */
static void kin_offsets(int n, const sbms_real (*restrict F)[SBMS_MAX_BODIES], const sbms_real (*restrict a)[SBMS_MAX_BODIES],
                        const sbms_real (*restrict b)[SBMS_MAX_BODIES], sbms_real (*restrict ua)[SBMS_MAX_BODIES],
                        sbms_real (*restrict ub)[SBMS_MAX_BODIES])
{
    int i;
    for (i = 0; i <= n; ++i) {
        const sbms_real a0 = a[0][i], a1 = a[1][i], a2 = a[2][i], b0 = b[0][i], b1 = b[1][i], b2 = b[2][i];
        ua[0][i] = F[0][i] * a0 + F[1][i] * a1 + F[2][i] * a2;
        ua[1][i] = F[3][i] * a0 + F[4][i] * a1 + F[5][i] * a2;
        ua[2][i] = F[6][i] * a0 + F[7][i] * a1 + F[8][i] * a2;
        ub[0][i] = F[0][i] * b0 + F[1][i] * b1 + F[2][i] * b2;
        ub[1][i] = F[3][i] * b0 + F[4][i] * b1 + F[5][i] * b2;
        ub[2][i] = F[6][i] * b0 + F[7][i] * b1 + F[8][i] * b2;
    }
}

sbms_status_t sbms_kin_forward(const sbms_model_t *model, const sbms_real q[], sbms_kin_t *kin)
{
    /* the current body's joint frame F (row-major R0..R8) and CoM, held in locals */
    sbms_real R0, R1, R2, R3, R4, R5, R6, R7, R8;
    sbms_real r0 = SBMS_ZERO, r1 = SBMS_ZERO, r2 = SBMS_ZERO;
    sbms_real sq[SBMS_MAX_DOF], cq[SBMS_MAX_DOF];
    sbms_status_t st;
    int n, j, i, coordinate;

    if (model == 0 || q == 0 || kin == 0 || model->prepared != SBMS_MODEL_PREPARED) {
        return SBMS_E_ARG;
    }
    if (model->n < 1 || model->n > SBMS_MAX_DOF) {
        return SBMS_E_SIZE;
    }
    n = model->n;
    coordinate = model->all_axes_coordinate;
    /* the sines and cosines first, so that the pass below keeps its state in registers
     * (of q_j + theta_j: the turn about the joint and the joint frame's offset at once) */
    st = kin_sincos(model, q, n, sq, cq);
    if (st != SBMS_OK) {
        return SBMS_E_NONFINITE;
    }
    kin->n = n;
    for (j = 0; j < n; ++j) {
        kin->q[j] = q[j];
    }

    /* base: its joint frame (E when the axes are coordinate axes), at the origin */
    {
        const sbms_real *C = model->frame_rot[0];
        R0 = C[0];
        R1 = C[1];
        R2 = C[2];
        R3 = C[3];
        R4 = C[4];
        R5 = C[5];
        R6 = C[6];
        R7 = C[7];
        R8 = C[8];
        kin_store_frame(kin->R_b_frame, 0, R0, R1, R2, R3, R4, R5, R6, R7, R8);
    }
    for (i = 0; i < 3; ++i) {
        kin->r_b_com[0][i] = SBMS_ZERO;
    }

    /* every axis a coordinate axis +-e_m (classified by sbms_model_prepare): Rot(+-e_m, q)
     * = Rot(e_m, +-q) only turns the two other columns of R into each other, and the joint
     * axis is +- column m */
    for (j = 0; j < n && coordinate; ++j) {
        const int m = model->joint_axis_index[j];
        const sbms_real *b = model->body_b[j];
        const sbms_real *a = model->body_a[j + 1];
        const sbms_real s = sq[j], c = cq[j];
        const sbms_real e = model->joint_axis[j][m];
        sbms_real p[3], rc[3];
        /* joint position: parent CoM + R_parent b_parent */
        kin_offset(p, r0, r1, r2, R0, R1, R2, R3, R4, R5, R6, R7, R8, b, model->body_b_axis[j]);
        kin->p_b_joint[j][0] = p[0];
        kin->p_b_joint[j][1] = p[1];
        kin->p_b_joint[j][2] = p[2];
        if (m == 0) {
            kin->z_b_joint[j][0] = R0 * e;
            kin->z_b_joint[j][1] = R3 * e;
            kin->z_b_joint[j][2] = R6 * e;
            kin_turn(&R1, &R4, &R7, &R2, &R5, &R8, s * e, c);
        } else if (m == 1) {
            kin->z_b_joint[j][0] = R1 * e;
            kin->z_b_joint[j][1] = R4 * e;
            kin->z_b_joint[j][2] = R7 * e;
            kin_turn(&R2, &R5, &R8, &R0, &R3, &R6, s * e, c);
        } else {
            kin->z_b_joint[j][0] = R2 * e;
            kin->z_b_joint[j][1] = R5 * e;
            kin->z_b_joint[j][2] = R8 * e;
            kin_turn(&R0, &R3, &R6, &R1, &R4, &R7, s * e, c);
        }
        /* child CoM: joint + R_child a_child */
        kin_offset(rc, p[0], p[1], p[2], R0, R1, R2, R3, R4, R5, R6, R7, R8, a, model->body_a_axis[j + 1]);
        r0 = rc[0];
        r1 = rc[1];
        r2 = rc[2];
        kin->r_b_com[j + 1][0] = r0;
        kin->r_b_com[j + 1][1] = r1;
        kin->r_b_com[j + 1][2] = r2;
        kin_store_frame(kin->R_b_frame, j + 1, R0, R1, R2, R3, R4, R5, R6, R7, R8);
    }

    /* general axes, in the joint frames (model.h), in three passes: the frames from the
     * base (the joint turns F about its z axis, columns x and y, by q_j + theta_j, then the
     * twist to the child's joint frame turns columns y and z by alpha_j; the axis is
     * column z of the parent's frame), then every body's offsets F_i a_i and F_i b_i at
     * once (a loop over the bodies, two per instruction), then the positions as their sums
     * from the base */
    if (!coordinate) {
        sbms_real ua[3][SBMS_MAX_BODIES], ub[3][SBMS_MAX_BODIES];
        for (j = 0; j < n; ++j) {
            kin->z_b_joint[j][0] = R2;
            kin->z_b_joint[j][1] = R5;
            kin->z_b_joint[j][2] = R8;
            kin_turn(&R0, &R3, &R6, &R1, &R4, &R7, sq[j], cq[j]);
            if (j < n - 1) {        /* the last link keeps its joint's frame: alpha = 0 */
                kin_turn(&R1, &R4, &R7, &R2, &R5, &R8, model->joint_frame_twist_sin[j],
                         model->joint_frame_twist_cos[j]);
            }
            kin_store_frame(kin->R_b_frame, j + 1, R0, R1, R2, R3, R4, R5, R6, R7, R8);
        }
        kin_offsets(n, (const sbms_real (*)[SBMS_MAX_BODIES])kin->R_b_frame, model->frame_a, model->frame_b, ua, ub);
        for (j = 0; j < n; ++j) {
            const sbms_real p0 = r0 + ub[0][j], p1 = r1 + ub[1][j], p2 = r2 + ub[2][j];
            kin->p_b_joint[j][0] = p0;
            kin->p_b_joint[j][1] = p1;
            kin->p_b_joint[j][2] = p2;
            r0 = p0 + ua[0][j + 1];
            r1 = p1 + ua[1][j + 1];
            r2 = p2 + ua[2][j + 1];
            kin->r_b_com[j + 1][0] = r0;
            kin->r_b_com[j + 1][1] = r1;
            kin->r_b_com[j + 1][2] = r2;
        }
        kin->p_b_ee[0] = r0 + ub[0][n];
        kin->p_b_ee[1] = r1 + ub[1][n];
        kin->p_b_ee[2] = r2 + ub[2][n];
    }

    /* end effector: last CoM + R_n b_n (above for general axes); the last link's
     * orientation R_n = F_n C_n^T */
    if (coordinate) {
        kin_offset_general(kin->p_b_ee, r0, r1, r2, R0, R1, R2, R3, R4, R5, R6, R7, R8, model->body_b[n]);
        kin_store_rot(kin->R_b_ee, R0, R1, R2, R3, R4, R5, R6, R7, R8);
    } else {
        kin_frame_to_body(kin->R_b_ee, R0, R1, R2, R3, R4, R5, R6, R7, R8, model->frame_rot[n]);
    }
    return SBMS_OK;
}

sbms_status_t sbms_kin_body_rotation(const sbms_model_t *model, const sbms_kin_t *kin, int body, sbms_real R[9])
{
    const sbms_real (*F)[SBMS_MAX_BODIES];
    int i;
    if (model == 0 || kin == 0 || R == 0 || model->prepared != SBMS_MODEL_PREPARED || kin->n != model->n
        || body < 0 || body > model->n) {
        return SBMS_E_ARG;
    }
    if (body == 0) {
        for (i = 0; i < 9; ++i) {
            R[i] = (i % 4 == 0) ? SBMS_ONE : SBMS_ZERO;      /* the reference frame itself */
        }
        return SBMS_OK;
    }
    if (model->all_axes_coordinate) {
        for (i = 0; i < 9; ++i) {
            R[i] = kin->R_b_frame[i][body];          /* C_i = E: the frame itself, bit for bit */
        }
        return SBMS_OK;
    }
    F = kin->R_b_frame;
    kin_frame_to_body(R, F[0][body], F[1][body], F[2][body], F[3][body], F[4][body], F[5][body], F[6][body],
                      F[7][body], F[8][body], model->frame_rot[body]);
    return SBMS_OK;
}
