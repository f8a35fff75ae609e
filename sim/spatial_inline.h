/*
 * spatial_inline.h - private to sim/: the small helpers of spatial.c as static inline
 * functions, so that the plant's hot loops (plant.c) inline them across files, as the
 * core does with firmware/src/vec3.h. The public sbms_sp_* functions wrap these.
 * Order [angular; linear], as in spatial.h.
 */
#ifndef SBMS_SIM_SPATIAL_INLINE_H
#define SBMS_SIM_SPATIAL_INLINE_H

#include <math.h>

/* res = a x b */
static inline void sp_cross3(double res[3], const double a[3], const double b[3])
{
    res[0] = a[1] * b[2] - a[2] * b[1];
    res[1] = a[2] * b[0] - a[0] * b[2];
    res[2] = a[0] * b[1] - a[1] * b[0];
}

/* res = A v */
static inline void sp_mat3_vec(double res[3], const double A[9], const double v[3])
{
    res[0] = A[0] * v[0] + A[1] * v[1] + A[2] * v[2];
    res[1] = A[3] * v[0] + A[4] * v[1] + A[5] * v[2];
    res[2] = A[6] * v[0] + A[7] * v[1] + A[8] * v[2];
}

/* res = A^T v */
static inline void sp_mat3t_vec(double res[3], const double A[9], const double v[3])
{
    res[0] = A[0] * v[0] + A[3] * v[1] + A[6] * v[2];
    res[1] = A[1] * v[0] + A[4] * v[1] + A[7] * v[2];
    res[2] = A[2] * v[0] + A[5] * v[1] + A[8] * v[2];
}

/* res = A B */
static inline void sp_mat3_mul(double res[9], const double A[9], const double B[9])
{
    int i, j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            res[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
        }
    }
}

/* a . b for 6-vectors */
static inline double sp_dot6(const double a[6], const double b[6])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5];
}

/* res = v x m for motion vectors: [w x m_w; w x m_v + v_lin x m_w] (res must not alias) */
static inline void sp_cross_motion(double res[6], const double v[6], const double m[6])
{
    double t[3];
    sp_cross3(res, v, m);
    sp_cross3(res + 3, v, m + 3);
    sp_cross3(t, v + 3, m);
    res[3] += t[0];
    res[4] += t[1];
    res[5] += t[2];
}

/* res = v x* f for force vectors: [w x f_n + v_lin x f_f; w x f_f] (res must not alias) */
static inline void sp_cross_force(double res[6], const double v[6], const double f[6])
{
    double t[3];
    sp_cross3(res, v, f);
    sp_cross3(t, v + 3, f + 3);
    res[0] += t[0];
    res[1] += t[1];
    res[2] += t[2];
    sp_cross3(res + 3, v, f + 3);
}

/* res = A x for a 6 x 6 row-major A */
static inline void sp_mat6_vec(double res[6], const double A[36], const double x[6])
{
    int i;
    for (i = 0; i < 6; ++i) {
        const double *a = A + 6 * i;
        res[i] = a[0] * x[0] + a[1] * x[1] + a[2] * x[2] + a[3] * x[3] + a[4] * x[4]
                 + a[5] * x[5];
    }
}

/* Rodrigues: R = c E + s [k]x + (1 - c) k k^T for a unit axis k */
static inline void sp_rot_axis_angle(double R[9], const double k[3], double angle_rad)
{
    const double c = cos(angle_rad);
    const double s = sin(angle_rad);
    const double t = 1.0 - c;
    R[0] = c + t * k[0] * k[0];
    R[1] = t * k[0] * k[1] - s * k[2];
    R[2] = t * k[0] * k[2] + s * k[1];
    R[3] = t * k[1] * k[0] + s * k[2];
    R[4] = c + t * k[1] * k[1];
    R[5] = t * k[1] * k[2] - s * k[0];
    R[6] = t * k[2] * k[0] - s * k[1];
    R[7] = t * k[2] * k[1] + s * k[0];
    R[8] = c + t * k[2] * k[2];
}

/* the same from sin and cos of the angle */
static inline void sp_rot_axis_sc(double R[9], const double k[3], double s, double c)
{
    const double t = 1.0 - c;
    R[0] = c + t * k[0] * k[0];
    R[1] = t * k[0] * k[1] - s * k[2];
    R[2] = t * k[0] * k[2] + s * k[1];
    R[3] = t * k[1] * k[0] + s * k[2];
    R[4] = c + t * k[1] * k[1];
    R[5] = t * k[1] * k[2] - s * k[0];
    R[6] = t * k[2] * k[0] - s * k[1];
    R[7] = t * k[2] * k[1] + s * k[0];
    R[8] = c + t * k[2] * k[2];
}

#endif /* SBMS_SIM_SPATIAL_INLINE_H */
