/*
 * kin.c - forward kinematics of the serial arm in the base frame.
 *
 * One pass from the base with the current body's rotation R and CoM r held in scalar
 * locals, so that each joint costs one sine/cosine pair and, for a coordinate axis, the
 * turn of two columns of R (a general axis: the Rodrigues matrix and one 3x3 product);
 * every output is written once.
 */
#include "sbms/kin.h"
#include "sbms/la.h"
#include "real_math.h"
#include "vec3.h"

/*
 * sin and cos of one angle; the float build takes libm's. The double build makes no libm
 * call: the argument reduced by
 * the nearest multiple k of pi/2 (Cody-Waite, pi/2 split into a 33-bit head and a tail,
 * so k pi/2 is exact in the head for |k| < 2^20), then the minimax polynomials of
 * fdlibm's __kernel_sin and __kernel_cos on |r| <= pi/4 (error below one ulp), and
 * the quadrant k mod 4. Angles beyond 1e5 rad go to libm. Raises no exception for a
 * finite argument (the caller has checked q).
 */
static void kin_sincos(sbms_real x, sbms_real *s, sbms_real *c)
{
    /* one definition for both precisions, so that coverage tools see one function */
#ifdef SBMS_REAL_FLOAT
    *s = SBMS_SIN(x);
    *c = SBMS_COS(x);
#else
    static const sbms_real two_over_pi = 6.36619772367581382433e-01;
    static const sbms_real pio2_hi = 1.57079632673412561417e+00;
    static const sbms_real pio2_lo = 6.07710050650619224932e-11;
    static const sbms_real S1 = -1.66666666666666324348e-01, S2 = 8.33333333332248946124e-03,
                           S3 = -1.98412698298579493134e-04, S4 = 2.75573137070700676789e-06,
                           S5 = -2.50507602534068634195e-08, S6 = 1.58969099521155010221e-10;
    static const sbms_real C1 = 4.16666666666666019037e-02, C2 = -1.38888888888741095749e-03,
                           C3 = 2.48015872894767294178e-05, C4 = -2.75573143513906633035e-07,
                           C5 = 2.08757232129817482790e-09, C6 = -1.13596475577881948265e-11;
    sbms_real t, r, z, sr, cr;
    long k;
    if (!(SBMS_FABS(x) <= SBMS_R(1e5))) {
        *s = SBMS_SIN(x);
        *c = SBMS_COS(x);
        return;
    }
    t = x * two_over_pi;
    k = (long)(t + ((t >= SBMS_ZERO) ? SBMS_HALF : -SBMS_HALF));
    r = (x - (sbms_real)k * pio2_hi) - (sbms_real)k * pio2_lo;
    z = r * r;
    sr = r + r * z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))));
    cr = (SBMS_ONE - SBMS_HALF * z) + z * z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
    switch ((unsigned long)k & 3u) {
    case 0: *s = sr; *c = cr; break;
    case 1: *s = cr; *c = -sr; break;
    case 2: *s = -sr; *c = -cr; break;
    default: *s = -cr; *c = sr; break;
    }
#endif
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

sbms_status_t sbms_kin_forward(const sbms_model_t *model, const sbms_real q[], sbms_kin_t *kin)
{
    /* the current body's rotation (row-major R0..R8) and CoM, held in locals */
    sbms_real R0 = SBMS_ONE, R1 = SBMS_ZERO, R2 = SBMS_ZERO;
    sbms_real R3 = SBMS_ZERO, R4 = SBMS_ONE, R5 = SBMS_ZERO;
    sbms_real R6 = SBMS_ZERO, R7 = SBMS_ZERO, R8 = SBMS_ONE;
    sbms_real r0 = SBMS_ZERO, r1 = SBMS_ZERO, r2 = SBMS_ZERO;
    sbms_real sq[SBMS_MAX_DOF], cq[SBMS_MAX_DOF];
    int all_coordinate = 1;
    int n, j, i;

    if (model == 0 || q == 0 || kin == 0) {
        return SBMS_E_ARG;
    }
    if (model->n < 1 || model->n > SBMS_MAX_DOF) {
        return SBMS_E_SIZE;
    }
    if (!sbms_la_all_finite(q, model->n)) {
        return SBMS_E_NONFINITE;
    }
    n = model->n;
    kin->n = n;

    /* the sines and cosines first, so that the pass below keeps its state in registers */
    for (j = 0; j < n; ++j) {
        kin_sincos(q[j], &sq[j], &cq[j]);
        kin->q[j] = q[j];
    }

    /* base: the reference frame itself */
    for (i = 0; i < 9; ++i) {
        kin->R_b_body[0][i] = (i % 4 == 0) ? SBMS_ONE : SBMS_ZERO;
    }
    for (i = 0; i < 3; ++i) {
        kin->r_b_com[0][i] = SBMS_ZERO;
    }

    /* every axis a coordinate axis +-e_m (common in models)? looked at up to the first
     * general axis */
    for (j = 0; j < n; ++j) {
        const sbms_real *k = model->joint_axis[j];
        if (!((k[1] == SBMS_ZERO && k[2] == SBMS_ZERO) || (k[0] == SBMS_ZERO && k[2] == SBMS_ZERO)
              || (k[0] == SBMS_ZERO && k[1] == SBMS_ZERO))) {
            all_coordinate = 0;
            break;
        }
    }

    /* coordinate axes: Rot(+-e_m, q) = Rot(e_m, +-q) only turns the two other columns of
     * R into each other, and the joint axis is +- column m */
    for (j = 0; j < n && all_coordinate; ++j) {
        const sbms_real *k = model->joint_axis[j];
        const sbms_real *b = model->body_b[j];
        const sbms_real *a = model->body_a[j + 1];
        const sbms_real s = sq[j], c = cq[j];
        const sbms_real x = k[0], y = k[1], z = k[2];
        sbms_real *out;
        /* joint position: parent CoM + R_parent b_parent */
        const sbms_real p0 = r0 + (R0 * b[0] + R1 * b[1] + R2 * b[2]);
        const sbms_real p1 = r1 + (R3 * b[0] + R4 * b[1] + R5 * b[2]);
        const sbms_real p2 = r2 + (R6 * b[0] + R7 * b[1] + R8 * b[2]);
        kin->p_b_joint[j][0] = p0;
        kin->p_b_joint[j][1] = p1;
        kin->p_b_joint[j][2] = p2;
        if (y == SBMS_ZERO && z == SBMS_ZERO) {
            kin->z_b_joint[j][0] = R0 * x;
            kin->z_b_joint[j][1] = R3 * x;
            kin->z_b_joint[j][2] = R6 * x;
            kin_turn(&R1, &R4, &R7, &R2, &R5, &R8, s * x, c);
        } else if (z == SBMS_ZERO) {
            kin->z_b_joint[j][0] = R1 * y;
            kin->z_b_joint[j][1] = R4 * y;
            kin->z_b_joint[j][2] = R7 * y;
            kin_turn(&R2, &R5, &R8, &R0, &R3, &R6, s * y, c);
        } else {
            kin->z_b_joint[j][0] = R2 * z;
            kin->z_b_joint[j][1] = R5 * z;
            kin->z_b_joint[j][2] = R8 * z;
            kin_turn(&R0, &R3, &R6, &R1, &R4, &R7, s * z, c);
        }
        /* child CoM: joint + R_child a_child */
        r0 = p0 + (R0 * a[0] + R1 * a[1] + R2 * a[2]);
        r1 = p1 + (R3 * a[0] + R4 * a[1] + R5 * a[2]);
        r2 = p2 + (R6 * a[0] + R7 * a[1] + R8 * a[2]);
        kin->r_b_com[j + 1][0] = r0;
        kin->r_b_com[j + 1][1] = r1;
        kin->r_b_com[j + 1][2] = r2;
        out = kin->R_b_body[j + 1];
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

    /* general axes: Rodrigues and a 3x3 product */
    for (j = 0; j < n && !all_coordinate; ++j) {
        const sbms_real *k = model->joint_axis[j];
        const sbms_real *b = model->body_b[j];
        const sbms_real *a = model->body_a[j + 1];
        const sbms_real s = sq[j], c = cq[j];
        const sbms_real v = SBMS_ONE - c;
        const sbms_real x = k[0], y = k[1], z = k[2];
        sbms_real Rp[9], Rj[9], *Rn = kin->R_b_body[j + 1], p[3];
        Rp[0] = R0;
        Rp[1] = R1;
        Rp[2] = R2;
        Rp[3] = R3;
        Rp[4] = R4;
        Rp[5] = R5;
        Rp[6] = R6;
        Rp[7] = R7;
        Rp[8] = R8;
        /* joint position: parent CoM + R_parent b_parent; axis: R_parent k (the same in
         * the parent and child frames) */
        p[0] = r0 + (R0 * b[0] + R1 * b[1] + R2 * b[2]);
        p[1] = r1 + (R3 * b[0] + R4 * b[1] + R5 * b[2]);
        p[2] = r2 + (R6 * b[0] + R7 * b[1] + R8 * b[2]);
        for (i = 0; i < 3; ++i) {
            kin->p_b_joint[j][i] = p[i];
            kin->z_b_joint[j][i] = Rp[3 * i] * x + Rp[3 * i + 1] * y + Rp[3 * i + 2] * z;
        }
        /* Rodrigues: Rot(k, q) = c E + s [k]x + (1 - c) k k^T */
        {
            const sbms_real vx = v * x, vy = v * y, vz = v * z;
            const sbms_real sx = s * x, sy = s * y, sz = s * z;
            const sbms_real vxy = vx * y, vxz = vx * z, vyz = vy * z;
            Rj[0] = c + vx * x; Rj[1] = vxy - sz;     Rj[2] = vxz + sy;
            Rj[3] = vxy + sz;   Rj[4] = c + vy * y;   Rj[5] = vyz - sx;
            Rj[6] = vxz - sy;   Rj[7] = vyz + sx;     Rj[8] = c + vz * z;
        }
        /* child orientation R_child = R_parent Rot(k, q), child CoM: joint + R_child a_child */
        m3_mul(Rn, Rp, Rj);
        R0 = Rn[0];
        R1 = Rn[1];
        R2 = Rn[2];
        R3 = Rn[3];
        R4 = Rn[4];
        R5 = Rn[5];
        R6 = Rn[6];
        R7 = Rn[7];
        R8 = Rn[8];
        r0 = p[0] + (R0 * a[0] + R1 * a[1] + R2 * a[2]);
        r1 = p[1] + (R3 * a[0] + R4 * a[1] + R5 * a[2]);
        r2 = p[2] + (R6 * a[0] + R7 * a[1] + R8 * a[2]);
        kin->r_b_com[j + 1][0] = r0;
        kin->r_b_com[j + 1][1] = r1;
        kin->r_b_com[j + 1][2] = r2;
    }

    /* end effector: last CoM + R_n b_n */
    {
        const sbms_real *b = model->body_b[n];
        sbms_real *out = kin->R_b_ee;
        kin->p_b_ee[0] = r0 + (R0 * b[0] + R1 * b[1] + R2 * b[2]);
        kin->p_b_ee[1] = r1 + (R3 * b[0] + R4 * b[1] + R5 * b[2]);
        kin->p_b_ee[2] = r2 + (R6 * b[0] + R7 * b[1] + R8 * b[2]);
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
    return SBMS_OK;
}
