/*
 * kin.c - forward kinematics of the serial arm in the base frame.
 *
 * One pass from the base with the current body's rotation R and CoM r held in scalar
 * locals, so that each joint costs one sine/cosine pair and, for a coordinate axis, the
 * turn of two columns of R (a general axis: the Rodrigues matrix and one 3x3 product);
 * every output is written once.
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
 * sin and cos of one angle |x| <= 1e5 without a branch, so that the loop over the joints
 * is vectorized: the argument reduced by the nearest multiple k of pi/2 (Cody-Waite, pi/2
 * split into a 33-bit head and a tail, so k pi/2 is exact in the head for |k| < 2^20;
 * t + copysign(1/2, t) truncated rounds half away from zero), then the minimax
 * polynomials of fdlibm's __kernel_sin and __kernel_cos on |r| <= pi/4 (error below one
 * ulp), and the quadrant k mod 4 chosen on the bits. Raises
 * no exception for |x| <= 1e5.
 */
static inline void kin_sincos_poly(sbms_real x, sbms_real *s, sbms_real *c)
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
    const sbms_real t = x * two_over_pi;
    const int k = (int)(t + copysign(SBMS_HALF, t));
    const sbms_real kr = (sbms_real)k;
    const sbms_real r = (x - kr * pio2_hi) - kr * pio2_lo;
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
 * sin and cos of every joint angle; SBMS_E_NONFINITE for a non-finite one. The float
 * build takes libm's. The double build makes no libm call for |q_j| <= 1e5 (all of them
 * in one branch-free pass, kin_sincos_poly) and takes libm's for a wider angle.
 */
static sbms_status_t kin_sincos(const sbms_real q[], int n, sbms_real sq[], sbms_real cq[])
{
    /* one definition for both precisions, so that coverage tools see one function */
    int j;
#ifndef SBMS_REAL_FLOAT
    if (!kin_any_wide(q, n)) {
        for (j = 0; j < n; ++j) {
            kin_sincos_poly(q[j], &sq[j], &cq[j]);
        }
        return SBMS_OK;
    }
#endif
    if (!sbms_la_all_finite(q, n)) {
        return SBMS_E_NONFINITE;
    }
    for (j = 0; j < n; ++j) {
#ifndef SBMS_REAL_FLOAT
        if (SBMS_FABS(q[j]) <= SBMS_R(KIN_POLY_MAX)) {
            kin_sincos_poly(q[j], &sq[j], &cq[j]);
            continue;
        }
#endif
        sq[j] = SBMS_SIN(q[j]);
        cq[j] = SBMS_COS(q[j]);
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

sbms_status_t sbms_kin_forward(const sbms_model_t *model, const sbms_real q[], sbms_kin_t *kin)
{
    /* the current body's rotation (row-major R0..R8) and CoM, held in locals */
    sbms_real R0 = SBMS_ONE, R1 = SBMS_ZERO, R2 = SBMS_ZERO;
    sbms_real R3 = SBMS_ZERO, R4 = SBMS_ONE, R5 = SBMS_ZERO;
    sbms_real R6 = SBMS_ZERO, R7 = SBMS_ZERO, R8 = SBMS_ONE;
    sbms_real r0 = SBMS_ZERO, r1 = SBMS_ZERO, r2 = SBMS_ZERO;
    sbms_real sq[SBMS_MAX_DOF], cq[SBMS_MAX_DOF];
    int n, j, i, coordinate;

    if (model == 0 || q == 0 || kin == 0) {
        return SBMS_E_ARG;
    }
    if (model->n < 1 || model->n > SBMS_MAX_DOF) {
        return SBMS_E_SIZE;
    }
    n = model->n;
    /* the sines and cosines first, so that the pass below keeps its state in registers */
    if (kin_sincos(q, n, sq, cq) != SBMS_OK) {
        return SBMS_E_NONFINITE;
    }
    kin->n = n;
    coordinate = model->all_axes_coordinate;
    for (j = 0; j < n; ++j) {
        kin->q[j] = q[j];
    }

    /* base: the reference frame itself */
    for (i = 0; i < 9; ++i) {
        kin->R_b_body[0][i] = (i % 4 == 0) ? SBMS_ONE : SBMS_ZERO;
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
        sbms_real *out;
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
        out = kin->R_b_body[j + 1];
        kin_store_rot(out, R0, R1, R2, R3, R4, R5, R6, R7, R8);
    }

    /* general axes: Rodrigues and the product R_parent Rot(k, q), from the locals */
    for (j = 0; j < n && !coordinate; ++j) {
        const sbms_real *k = model->joint_axis[j];
        const sbms_real *b = model->body_b[j];
        const sbms_real *a = model->body_a[j + 1];
        const sbms_real s = sq[j], c = cq[j];
        const sbms_real v = SBMS_ONE - c;
        const sbms_real x = k[0], y = k[1], z = k[2];
        sbms_real *out = kin->R_b_body[j + 1];
        sbms_real J0, J1, J2, J3, J4, J5, J6, J7, J8, p[3], rc[3];
        /* joint position: parent CoM + R_parent b_parent; axis: R_parent k (the same in
         * the parent and child frames) */
        kin_offset_general(p, r0, r1, r2, R0, R1, R2, R3, R4, R5, R6, R7, R8, b);
        kin->p_b_joint[j][0] = p[0];
        kin->p_b_joint[j][1] = p[1];
        kin->p_b_joint[j][2] = p[2];
        kin->z_b_joint[j][0] = R0 * x + R1 * y + R2 * z;
        kin->z_b_joint[j][1] = R3 * x + R4 * y + R5 * z;
        kin->z_b_joint[j][2] = R6 * x + R7 * y + R8 * z;
        /* Rodrigues: Rot(k, q) = c E + s [k]x + (1 - c) k k^T */
        {
            const sbms_real vx = v * x, vy = v * y, vz = v * z;
            const sbms_real sx = s * x, sy = s * y, sz = s * z;
            const sbms_real vxy = vx * y, vxz = vx * z, vyz = vy * z;
            J0 = c + vx * x; J1 = vxy - sz;     J2 = vxz + sy;
            J3 = vxy + sz;   J4 = c + vy * y;   J5 = vyz - sx;
            J6 = vxz - sy;   J7 = vyz + sx;     J8 = c + vz * z;
        }
        /* child orientation R_child = R_parent Rot(k, q), row by row */
        {
            const sbms_real u0 = R0, u1 = R1, u2 = R2;
            R0 = u0 * J0 + u1 * J3 + u2 * J6;
            R1 = u0 * J1 + u1 * J4 + u2 * J7;
            R2 = u0 * J2 + u1 * J5 + u2 * J8;
        }
        {
            const sbms_real u0 = R3, u1 = R4, u2 = R5;
            R3 = u0 * J0 + u1 * J3 + u2 * J6;
            R4 = u0 * J1 + u1 * J4 + u2 * J7;
            R5 = u0 * J2 + u1 * J5 + u2 * J8;
        }
        {
            const sbms_real u0 = R6, u1 = R7, u2 = R8;
            R6 = u0 * J0 + u1 * J3 + u2 * J6;
            R7 = u0 * J1 + u1 * J4 + u2 * J7;
            R8 = u0 * J2 + u1 * J5 + u2 * J8;
        }
        kin_store_rot(out, R0, R1, R2, R3, R4, R5, R6, R7, R8);
        /* child CoM: joint + R_child a_child */
        kin_offset_general(rc, p[0], p[1], p[2], R0, R1, R2, R3, R4, R5, R6, R7, R8, a);
        r0 = rc[0];
        r1 = rc[1];
        r2 = rc[2];
        kin->r_b_com[j + 1][0] = r0;
        kin->r_b_com[j + 1][1] = r1;
        kin->r_b_com[j + 1][2] = r2;
    }

    /* end effector: last CoM + R_n b_n */
    {
        const sbms_real *b = model->body_b[n];
        sbms_real *out = kin->R_b_ee;
        kin_offset_general(kin->p_b_ee, r0, r1, r2, R0, R1, R2, R3, R4, R5, R6, R7, R8, b);
        kin_store_rot(out, R0, R1, R2, R3, R4, R5, R6, R7, R8);
    }
    return SBMS_OK;
}
