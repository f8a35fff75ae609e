/*
 * kin.c - forward kinematics of the serial arm in the base frame.
 *
 * One pass from the base with the current body's rotation R and CoM r held in locals,
 * so that each joint costs one sine/cosine pair, the Rodrigues matrix of its axis and
 * one 3x3 product; every output is written once.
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

sbms_status_t sbms_kin_forward(const sbms_model_t *model, const sbms_real q[], sbms_kin_t *kin)
{
    sbms_real R[9], r[3];
    sbms_real sq[SBMS_MAX_DOF], cq[SBMS_MAX_DOF];
    int axis[SBMS_MAX_DOF];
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
    /* a coordinate axis +-e_m: Rot(+-e_m, q) = Rot(e_m, +-q); looked at up to the first
     * general axis */
    for (j = 0; j < n; ++j) {
        const sbms_real *k = model->joint_axis[j];
        if (k[1] == SBMS_ZERO && k[2] == SBMS_ZERO) {
            axis[j] = 0;
        } else if (k[0] == SBMS_ZERO && k[2] == SBMS_ZERO) {
            axis[j] = 1;
        } else if (k[0] == SBMS_ZERO && k[1] == SBMS_ZERO) {
            axis[j] = 2;
        } else {
            all_coordinate = 0;
            break;
        }
    }

    /* base: the reference frame itself */
    for (i = 0; i < 9; ++i) {
        R[i] = (i % 4 == 0) ? SBMS_ONE : SBMS_ZERO;
        kin->R_b_body[0][i] = R[i];
    }
    for (i = 0; i < 3; ++i) {
        r[i] = SBMS_ZERO;
        kin->r_b_com[0][i] = SBMS_ZERO;
    }

    /* every axis a coordinate axis (common in models): R_child = R_parent Rot(e_m, q)
     * only turns the two other columns ca, cb of R into each other, and the joint axis
     * is column m of R */
    for (j = 0; j < n && all_coordinate; ++j) {
        const int m = axis[j];
        const int ca = (m == 2) ? 0 : m + 1, cb = (m == 0) ? 2 : m - 1;
        const sbms_real *b = model->body_b[j];
        const sbms_real *a = model->body_a[j + 1];
        const sbms_real km = model->joint_axis[j][m];
        const sbms_real s = sq[j] * km, c = cq[j];
        sbms_real p[3];
        for (i = 0; i < 3; ++i) {
            p[i] = r[i] + (R[3 * i] * b[0] + R[3 * i + 1] * b[1] + R[3 * i + 2] * b[2]);
            kin->p_b_joint[j][i] = p[i];
            kin->z_b_joint[j][i] = R[3 * i + m] * km;
        }
        for (i = 0; i < 3; ++i) {
            const sbms_real ra = R[3 * i + ca], rb = R[3 * i + cb];
            R[3 * i + ca] = c * ra + s * rb;
            R[3 * i + cb] = c * rb - s * ra;
        }
        for (i = 0; i < 3; ++i) {
            r[i] = p[i] + (R[3 * i] * a[0] + R[3 * i + 1] * a[1] + R[3 * i + 2] * a[2]);
            kin->r_b_com[j + 1][i] = r[i];
        }
        for (i = 0; i < 9; ++i) {
            kin->R_b_body[j + 1][i] = R[i];
        }
    }

    /* general axes: Rodrigues and a 3x3 product */
    for (j = 0; j < n && !all_coordinate; ++j) {
        const sbms_real *k = model->joint_axis[j];
        const sbms_real *b = model->body_b[j];
        const sbms_real *a = model->body_a[j + 1];
        const sbms_real s = sq[j], c = cq[j];
        const sbms_real v = SBMS_ONE - c;
        const sbms_real x = k[0], y = k[1], z = k[2];
        sbms_real Rj[9], Rn[9], p[3];

        /* joint position: parent CoM + R_parent b_parent; axis: R_parent k (the same in
         * the parent and child frames) */
        for (i = 0; i < 3; ++i) {
            p[i] = r[i] + (R[3 * i] * b[0] + R[3 * i + 1] * b[1] + R[3 * i + 2] * b[2]);
            kin->p_b_joint[j][i] = p[i];
            kin->z_b_joint[j][i] = R[3 * i] * x + R[3 * i + 1] * y + R[3 * i + 2] * z;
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
        m3_mul(Rn, R, Rj);
        for (i = 0; i < 3; ++i) {
            r[i] = p[i] + (Rn[3 * i] * a[0] + Rn[3 * i + 1] * a[1] + Rn[3 * i + 2] * a[2]);
            kin->r_b_com[j + 1][i] = r[i];
        }
        for (i = 0; i < 9; ++i) {
            R[i] = Rn[i];
            kin->R_b_body[j + 1][i] = Rn[i];
        }
    }

    /* end effector: last CoM + R_n b_n */
    {
        const sbms_real *b = model->body_b[n];
        for (i = 0; i < 3; ++i) {
            kin->p_b_ee[i] = r[i] + (R[3 * i] * b[0] + R[3 * i + 1] * b[1] + R[3 * i + 2] * b[2]);
        }
        for (i = 0; i < 9; ++i) {
            kin->R_b_ee[i] = R[i];
        }
    }
    return SBMS_OK;
}
