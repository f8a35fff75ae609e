/*
 * vec3.h - private: inline 3-vector and 3x3 helpers for the hot loops of the core.
 *
 * The public sbms_la_* versions in la.c wrap these; the core's modules call these directly
 * so that the compiler can inline them across files (no LTO is assumed).
 */
#ifndef SBMS_VEC3_H
#define SBMS_VEC3_H

#include <stdint.h>

#include "sbms/config.h"

/* sbms_real and its bits (IEEE 754): the magnitude bits and the exponent's lowest bit;
 * |x| is finite iff (bits & V_ABS_BITS) + V_EXP_ONE leaves the sign bit clear */
#ifdef SBMS_REAL_FLOAT
typedef uint32_t v_bits_u;
#define V_ABS_BITS 0x7FFFFFFFu
#define V_EXP_ONE 0x00800000u
#define V_SIGN_SHIFT 31
#else
typedef uint64_t v_bits_u;
#define V_ABS_BITS 0x7FFFFFFFFFFFFFFFu
#define V_EXP_ONE 0x0010000000000000u
#define V_SIGN_SHIFT 63
#endif
typedef union {
    sbms_real d;
    v_bits_u u;
} v_bits_t;

/* 1 if every x[i] is finite: on the bits, without a branch or a floating-point compare
 * (no exception on a signalling NaN; the loop is vectorized): the exponent all ones is
 * NaN or infinity (sbms_la_all_finite, inlined where it is hot) */
static inline int v_all_finite(const sbms_real *x, int n)
{
    v_bits_u bad = 0u;
    int i;
    for (i = 0; i < n; ++i) {
        v_bits_t b;
        b.d = x[i];
        bad |= ((b.u & V_ABS_BITS) + V_EXP_ONE) >> V_SIGN_SHIFT;
    }
    return bad == 0u;
}

/* res = a x b (res must not alias a or b) */
static inline void v3_cross(sbms_real res[3], const sbms_real a[3], const sbms_real b[3])
{
    res[0] = a[1] * b[2] - a[2] * b[1];
    res[1] = a[2] * b[0] - a[0] * b[2];
    res[2] = a[0] * b[1] - a[1] * b[0];
}

static inline sbms_real v3_dot(const sbms_real a[3], const sbms_real b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* res = A v (res must not alias v) */
static inline void m3_vec(sbms_real res[3], const sbms_real A[9], const sbms_real v[3])
{
    res[0] = A[0] * v[0] + A[1] * v[1] + A[2] * v[2];
    res[1] = A[3] * v[0] + A[4] * v[1] + A[5] * v[2];
    res[2] = A[6] * v[0] + A[7] * v[1] + A[8] * v[2];
}

/* res = A^T v (res must not alias v) */
static inline void m3t_vec(sbms_real res[3], const sbms_real A[9], const sbms_real v[3])
{
    res[0] = A[0] * v[0] + A[3] * v[1] + A[6] * v[2];
    res[1] = A[1] * v[0] + A[4] * v[1] + A[7] * v[2];
    res[2] = A[2] * v[0] + A[5] * v[1] + A[8] * v[2];
}

/* res = A B (res must not alias A or B) */
static inline void m3_mul(sbms_real res[9], const sbms_real A[9], const sbms_real B[9])
{
    int i, j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            res[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
        }
    }
}

/* res = R I R^T for a symmetric I (res must not alias R or I) */
static inline void m3_rotate_sym(sbms_real res[9], const sbms_real R[9], const sbms_real I[9])
{
    sbms_real RI[9];
    int i, j;
    m3_mul(RI, R, I);
    for (i = 0; i < 3; ++i) {
        for (j = i; j < 3; ++j) {
            const sbms_real s = RI[3 * i] * R[3 * j] + RI[3 * i + 1] * R[3 * j + 1] + RI[3 * i + 2] * R[3 * j + 2];
            res[3 * i + j] = s;
            res[3 * j + i] = s;
        }
    }
}

/* solves L y = b for a lower-triangular 3x3 L (row-major); y may alias b */
static inline void l3_solve_lower(sbms_real y[3], const sbms_real L[9], const sbms_real b[3])
{
    y[0] = b[0] / L[0];
    y[1] = (b[1] - L[3] * y[0]) / L[4];
    y[2] = (b[2] - L[6] * y[0] - L[7] * y[1]) / L[8];
}

/* solves L^T x = y for a lower-triangular 3x3 L (row-major); x may alias y */
static inline void l3_solve_lower_t(sbms_real x[3], const sbms_real L[9], const sbms_real y[3])
{
    x[2] = y[2] / L[8];
    x[1] = (y[1] - L[7] * x[2]) / L[4];
    x[0] = (y[0] - L[3] * x[1] - L[6] * x[2]) / L[0];
}

/* solves (L L^T) x = b with the 3x3 Cholesky factor L; x may alias b */
static inline void l3_chol_solve(sbms_real x[3], const sbms_real L[9], const sbms_real b[3])
{
    l3_solve_lower(x, L, b);
    l3_solve_lower_t(x, L, x);
}

#endif /* SBMS_VEC3_H */
