/**
 * @file spatial.c
 * @brief Spatial algebra of the plant; order [angular; linear] (see spatial.h).
 *
 * Transforms are applied as rotations and cross products on 3-vectors and 3x3 blocks,
 * never as dense 6x6 matrices; symmetric 6x6 inertias are handled through the lower
 * triangle of their block form (Featherstone, RBDA sec. 2.8 and Table A.2).
 */
#include "spatial.h"
#include "spatial_inline.h"

#include <math.h>
#include <string.h>


void sbms_sp_cross3(double res[3], const double a[3], const double b[3])
{
    sp_cross3(res, a, b);
}

double sbms_sp_dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

void sbms_sp_mat3_vec(double res[3], const double A[9], const double v[3])
{
    sp_mat3_vec(res, A, v);
}

void sbms_sp_mat3t_vec(double res[3], const double A[9], const double v[3])
{
    sp_mat3t_vec(res, A, v);
}

void sbms_sp_mat3_mul(double res[9], const double A[9], const double B[9])
{
    sp_mat3_mul(res, A, B);
}

void sbms_sp_rot_axis_angle(double R[9], const double k[3], double angle_rad)
{
    sp_rot_axis_angle(R, k, angle_rad);
}

void sbms_sp_quat_to_rot(double R[9], const double quat[4])
{
    const double nn = quat[0] * quat[0] + quat[1] * quat[1] + quat[2] * quat[2]
                      + quat[3] * quat[3];
    double w, x, y, z, s;
    if (!(nn > 0.0)) {
        memset(R, 0, 9 * sizeof R[0]);
        R[0] = R[4] = R[8] = 1.0;
        return;
    }
    /* the rotation of the unit quaternion quat / |quat| */
    s = 2.0 / nn;
    w = quat[0];
    x = quat[1];
    y = quat[2];
    z = quat[3];
    R[0] = 1.0 - s * (y * y + z * z);
    R[1] = s * (x * y - w * z);
    R[2] = s * (x * z + w * y);
    R[3] = s * (x * y + w * z);
    R[4] = 1.0 - s * (x * x + z * z);
    R[5] = s * (y * z - w * x);
    R[6] = s * (x * z - w * y);
    R[7] = s * (y * z + w * x);
    R[8] = 1.0 - s * (x * x + y * y);
}

void sbms_sp_quat_mul(double res[4], const double a[4], const double b[4])
{
    res[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
    res[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2];
    res[2] = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1];
    res[3] = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0];
}

double sbms_sp_dot6(const double a[6], const double b[6])
{
    return sp_dot6(a, b);
}

void sbms_sp_cross_motion(double res[6], const double v[6], const double m[6])
{
    sp_cross_motion(res, v, m);
}

void sbms_sp_cross_force(double res[6], const double v[6], const double f[6])
{
    sp_cross_force(res, v, f);
}

void sbms_sp_mat6_vec(double res[6], const double A[36], const double x[6])
{
    sp_mat6_vec(res, A, x);
}

void sbms_sp_inertia_com(double I[36], double mass_kg, const double Ic[9])
{
    int i, j;
    memset(I, 0, 36 * sizeof I[0]);
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            I[6 * i + j] = Ic[3 * i + j];
        }
        I[6 * (i + 3) + (i + 3)] = mass_kg;
    }
}

void sbms_sp_inertia_com_vec(double res[6], double mass_kg, const double Ic[9], const double m[6])
{
    /* [Ic w; m v] */
    sp_mat3_vec(res, Ic, m);
    res[3] = mass_kg * m[3];
    res[4] = mass_kg * m[4];
    res[5] = mass_kg * m[5];
}

void sbms_sp_xform_motion(double res[6], const sbms_sp_xform_t *X, const double m[6])
{
    double t[3], u[3];
    /* [E^T w; E^T (v - r x w)] */
    sp_mat3t_vec(res, X->E, m);
    sp_cross3(t, X->r, m);
    u[0] = m[3] - t[0];
    u[1] = m[4] - t[1];
    u[2] = m[5] - t[2];
    sp_mat3t_vec(res + 3, X->E, u);
}

void sbms_sp_xform_motion_inv(double res[6], const sbms_sp_xform_t *X, const double m[6])
{
    double t[3];
    /* [E w; E v + r x (E w)] */
    sp_mat3_vec(res, X->E, m);
    sp_mat3_vec(res + 3, X->E, m + 3);
    sp_cross3(t, X->r, res);
    res[3] += t[0];
    res[4] += t[1];
    res[5] += t[2];
}

void sbms_sp_xform_force_t(double res[6], const sbms_sp_xform_t *X, const double f[6])
{
    double t[3];
    /* [E n + r x (E f); E f] */
    sp_mat3_vec(res, X->E, f);
    sp_mat3_vec(res + 3, X->E, f + 3);
    sp_cross3(t, X->r, res + 3);
    res[0] += t[0];
    res[1] += t[1];
    res[2] += t[2];
}

/* ---- 3x3 blocks of a 6x6 inertia: block row i starts at B + ld * i ---- */

/* out_j = a . B_j for the three rows B_j of a block: one row of (a^T B^T) */
static inline void dot_rows3(double out[3], const double a[3], const double *B, int ld)
{
    out[0] = a[0] * B[0] + a[1] * B[1] + a[2] * B[2];
    out[1] = a[0] * B[ld] + a[1] * B[ld + 1] + a[2] * B[ld + 2];
    out[2] = a[0] * B[2 * ld] + a[1] * B[2 * ld + 1] + a[2] * B[2 * ld + 2];
}

/* res = E B E^T (54 products): T = E B^T (T_ij = E_i . B_j), then res_ij = E_i . T_j */
static inline void rot_block3(double res[9], const double E[9], const double *B, int ld)
{
    double T[9];
    dot_rows3(T, E, B, ld);
    dot_rows3(T + 3, E + 3, B, ld);
    dot_rows3(T + 6, E + 6, B, ld);
    dot_rows3(res, E, T, 3);
    dot_rows3(res + 3, E + 3, T, 3);
    dot_rows3(res + 6, E + 6, T, 3);
}

/* res = E S E^T for a symmetric S, lower triangle only (45 products): T = E S
   (T_ij = E_i . S_j, S_j = row j = column j), then res_ij = E_i . T_j for j <= i */
static inline void rot_sym_block3(double res[9], const double E[9], const double *S, int ld)
{
    double T[9];
    dot_rows3(T, E, S, ld);
    dot_rows3(T + 3, E + 3, S, ld);
    dot_rows3(T + 6, E + 6, S, ld);
    res[0] = E[0] * T[0] + E[1] * T[1] + E[2] * T[2];
    res[3] = E[3] * T[0] + E[4] * T[1] + E[5] * T[2];
    res[4] = E[3] * T[3] + E[4] * T[4] + E[5] * T[5];
    res[6] = E[6] * T[0] + E[7] * T[1] + E[8] * T[2];
    res[7] = E[6] * T[3] + E[7] * T[4] + E[8] * T[5];
    res[8] = E[6] * T[6] + E[7] * T[7] + E[8] * T[8];
}

/* dst_k += src[stride * k], k = 0..2 */
static inline void add3(double *dst, const double *src, int stride)
{
    dst[0] += src[0];
    dst[1] += src[stride];
    dst[2] += src[2 * stride];
}

/* res = [r]x B: r crossed with each column of B (18 products) */
static inline void rx_mul(double res[9], const double r[3], const double B[9])
{
    res[0] = r[1] * B[6] - r[2] * B[3];
    res[1] = r[1] * B[7] - r[2] * B[4];
    res[2] = r[1] * B[8] - r[2] * B[5];
    res[3] = r[2] * B[0] - r[0] * B[6];
    res[4] = r[2] * B[1] - r[0] * B[7];
    res[5] = r[2] * B[2] - r[0] * B[8];
    res[6] = r[0] * B[3] - r[1] * B[0];
    res[7] = r[0] * B[4] - r[1] * B[1];
    res[8] = r[0] * B[5] - r[1] * B[2];
}

/* res += X^T (I - U dinv U^T) X (U = NULL: res += X^T I X).
   I = [A L^T; L M] in [angular; linear] blocks (A, M symmetric, L the lower-left block).
   X^T = [E  rx E; 0  E] with rx = [r]x, so X^T I X = T (R I R^T) T^T with R = diag(E, E)
   and T = [1 rx; 0 1]:
     rotate     A' = E A E^T,  L' = E L E^T,  M' = E M E^T
     rank 1     R (U U^T) R^T = e e^T with e = R U = [ea; el]; with w = e dinv:
                A' -= ea wa^T,  L' -= el wa^T,  M' -= el wl^T
     translate  M'' = M',  L'' = L' - M' rx,  A'' = A' + rx L'' + (rx L')^T
   A' and M' are symmetric: only their lower triangles are formed and then mirrored, and
   each value of A'' and M'' is added to both of its places in res. */
static void xform_inertia_add(double res[36], const sbms_sp_xform_t *X, const double I[36],
                              const double U[6], double dinv)
{
    const double *E = X->E;
    const double *r = X->r;
    double Ar[9], Lr[9], Mr[9], Lt[9], C[9], Cr[9];
    int i;

    rot_sym_block3(Ar, E, I, 6);
    rot_block3(Lr, E, I + 18, 6);
    rot_sym_block3(Mr, E, I + 21, 6);

    if (U != NULL) {
        double ea[3], el[3], wa[3], wl[3];
        sp_mat3_vec(ea, E, U);
        sp_mat3_vec(el, E, U + 3);
        for (i = 0; i < 3; ++i) {
            wa[i] = ea[i] * dinv;
            wl[i] = el[i] * dinv;
        }
        Ar[0] -= ea[0] * wa[0];
        Ar[3] -= ea[1] * wa[0];
        Ar[4] -= ea[1] * wa[1];
        Ar[6] -= ea[2] * wa[0];
        Ar[7] -= ea[2] * wa[1];
        Ar[8] -= ea[2] * wa[2];
        for (i = 0; i < 3; ++i) {
            Lr[3 * i] -= el[i] * wa[0];
            Lr[3 * i + 1] -= el[i] * wa[1];
            Lr[3 * i + 2] -= el[i] * wa[2];
        }
        Mr[0] -= el[0] * wl[0];
        Mr[3] -= el[1] * wl[0];
        Mr[4] -= el[1] * wl[1];
        Mr[6] -= el[2] * wl[0];
        Mr[7] -= el[2] * wl[1];
        Mr[8] -= el[2] * wl[2];
    }
    Mr[1] = Mr[3];
    Mr[2] = Mr[6];
    Mr[5] = Mr[7];

    /* L'' = L' - M' rx: row i of M' rx is (row i of M') x r */
    for (i = 0; i < 3; ++i) {
        double g[3];
        sp_cross3(g, Mr + 3 * i, r);
        Lt[3 * i] = Lr[3 * i] - g[0];
        Lt[3 * i + 1] = Lr[3 * i + 1] - g[1];
        Lt[3 * i + 2] = Lr[3 * i + 2] - g[2];
    }
    /* A'' = A' + rx L'' + (rx L')^T, lower triangle, then mirrored (into Ar) */
    rx_mul(C, r, Lt);
    rx_mul(Cr, r, Lr);
    Ar[0] += C[0] + Cr[0];
    Ar[3] += C[3] + Cr[1];
    Ar[4] += C[4] + Cr[4];
    Ar[6] += C[6] + Cr[2];
    Ar[7] += C[7] + Cr[5];
    Ar[8] += C[8] + Cr[8];
    Ar[1] = Ar[3];
    Ar[2] = Ar[6];
    Ar[5] = Ar[7];

    /* res += [A'' L''^T; L'' M''] */
    for (i = 0; i < 3; ++i) {
        add3(res + 6 * i, Ar + 3 * i, 1);
        add3(res + 6 * i + 3, Lt + i, 3);
        add3(res + 6 * (i + 3), Lt + 3 * i, 1);
        add3(res + 6 * (i + 3) + 3, Mr + 3 * i, 1);
    }
}

void sbms_sp_xform_inertia_t_add(double res[36], const sbms_sp_xform_t *X, const double I[36])
{
    xform_inertia_add(res, X, I, NULL, 0.0);
}

void sbms_sp_xform_inertia_t(double res[36], const sbms_sp_xform_t *X, const double I[36])
{
    memset(res, 0, 36 * sizeof res[0]);
    xform_inertia_add(res, X, I, NULL, 0.0);
}

void sbms_sp_xform_artic_add(double res[36], const sbms_sp_xform_t *X, const double IA[36],
                             const double U[6], double Dinv)
{
    xform_inertia_add(res, X, IA, U, Dinv);
}

static inline int chol_n(double *L, const double *A, int n)
{
    int i, j, k;
    for (j = 0; j < n; ++j) {
        double d = A[n * j + j];
        for (k = 0; k < j; ++k) {
            d -= L[n * j + k] * L[n * j + k];
        }
        if (!(d > 0.0) || !isfinite(d)) {
            return 0;
        }
        d = sqrt(d);
        L[n * j + j] = d;
        for (i = j + 1; i < n; ++i) {
            double s = A[n * i + j];
            for (k = 0; k < j; ++k) {
                s -= L[n * i + k] * L[n * j + k];
            }
            L[n * i + j] = s / d;
        }
        for (i = 0; i < j; ++i) {
            L[n * i + j] = 0.0;
        }
    }
    return 1;
}

static inline void chol_solve_n(double *x, const double *L, const double *b, int n)
{
    int i, k;
    /* L y = b */
    for (i = 0; i < n; ++i) {
        double s = b[i];
        for (k = 0; k < i; ++k) {
            s -= L[n * i + k] * x[k];
        }
        x[i] = s / L[n * i + i];
    }
    /* L^T x = y */
    for (i = n - 1; i >= 0; --i) {
        double s = x[i];
        for (k = i + 1; k < n; ++k) {
            s -= L[n * k + i] * x[k];
        }
        x[i] = s / L[n * i + i];
    }
}

int sbms_sp_chol(double *L, const double *A, int n)
{
    return chol_n(L, A, n);
}

void sbms_sp_chol_solve(double *x, const double *L, const double *b, int n)
{
    chol_solve_n(x, L, b, n);
}

/* the 6 x 6 case of the floating base, written out (the same operations in the same order
   as chol_n and chol_solve_n, except a division by the pivot done as one reciprocal) */
int sbms_sp_chol6(double L[36], const double A[36])
{
    /* straight-line form of chol_n for n = 6: l_ij for j <= i, the diagonal by sqrt */
    double d, inv;
    d = A[0];
    if (!(d > 0.0) || !isfinite(d)) {
        return 0;
    }
    d = sqrt(d);
    L[0] = d;
    inv = 1.0 / d;
    L[6] = (A[6]) * inv;
    L[12] = (A[12]) * inv;
    L[18] = (A[18]) * inv;
    L[24] = (A[24]) * inv;
    L[30] = (A[30]) * inv;
    d = A[7] - L[6] * L[6];
    if (!(d > 0.0) || !isfinite(d)) {
        return 0;
    }
    d = sqrt(d);
    L[7] = d;
    inv = 1.0 / d;
    L[13] = (A[13] - L[12] * L[6]) * inv;
    L[19] = (A[19] - L[18] * L[6]) * inv;
    L[25] = (A[25] - L[24] * L[6]) * inv;
    L[31] = (A[31] - L[30] * L[6]) * inv;
    L[1] = 0.0;
    d = A[14] - L[12] * L[12] - L[13] * L[13];
    if (!(d > 0.0) || !isfinite(d)) {
        return 0;
    }
    d = sqrt(d);
    L[14] = d;
    inv = 1.0 / d;
    L[20] = (A[20] - L[18] * L[12] - L[19] * L[13]) * inv;
    L[26] = (A[26] - L[24] * L[12] - L[25] * L[13]) * inv;
    L[32] = (A[32] - L[30] * L[12] - L[31] * L[13]) * inv;
    L[2] = 0.0;
    L[8] = 0.0;
    d = A[21] - L[18] * L[18] - L[19] * L[19] - L[20] * L[20];
    if (!(d > 0.0) || !isfinite(d)) {
        return 0;
    }
    d = sqrt(d);
    L[21] = d;
    inv = 1.0 / d;
    L[27] = (A[27] - L[24] * L[18] - L[25] * L[19] - L[26] * L[20]) * inv;
    L[33] = (A[33] - L[30] * L[18] - L[31] * L[19] - L[32] * L[20]) * inv;
    L[3] = 0.0;
    L[9] = 0.0;
    L[15] = 0.0;
    d = A[28] - L[24] * L[24] - L[25] * L[25] - L[26] * L[26] - L[27] * L[27];
    if (!(d > 0.0) || !isfinite(d)) {
        return 0;
    }
    d = sqrt(d);
    L[28] = d;
    inv = 1.0 / d;
    L[34] = (A[34] - L[30] * L[24] - L[31] * L[25] - L[32] * L[26] - L[33] * L[27]) * inv;
    L[4] = 0.0;
    L[10] = 0.0;
    L[16] = 0.0;
    L[22] = 0.0;
    d = A[35] - L[30] * L[30] - L[31] * L[31] - L[32] * L[32] - L[33] * L[33] - L[34] * L[34];
    if (!(d > 0.0) || !isfinite(d)) {
        return 0;
    }
    d = sqrt(d);
    L[35] = d;
    L[5] = 0.0;
    L[11] = 0.0;
    L[17] = 0.0;
    L[23] = 0.0;
    L[29] = 0.0;
    return 1;
}

void sbms_sp_chol6_solve(double x[6], const double L[36], const double b[6])
{
    /* L y = b, then L^T x = y (x may alias b) */
    x[0] = (b[0]) / L[0];
    x[1] = (b[1] - L[6] * x[0]) / L[7];
    x[2] = (b[2] - L[12] * x[0] - L[13] * x[1]) / L[14];
    x[3] = (b[3] - L[18] * x[0] - L[19] * x[1] - L[20] * x[2]) / L[21];
    x[4] = (b[4] - L[24] * x[0] - L[25] * x[1] - L[26] * x[2] - L[27] * x[3]) / L[28];
    x[5] = (b[5] - L[30] * x[0] - L[31] * x[1] - L[32] * x[2] - L[33] * x[3] - L[34] * x[4]) / L[35];
    x[5] = (x[5]) / L[35];
    x[4] = (x[4] - L[34] * x[5]) / L[28];
    x[3] = (x[3] - L[27] * x[4] - L[33] * x[5]) / L[21];
    x[2] = (x[2] - L[20] * x[3] - L[26] * x[4] - L[32] * x[5]) / L[14];
    x[1] = (x[1] - L[13] * x[2] - L[19] * x[3] - L[25] * x[4] - L[31] * x[5]) / L[7];
    x[0] = (x[0] - L[6] * x[1] - L[12] * x[2] - L[18] * x[3] - L[24] * x[4] - L[30] * x[5]) / L[0];
}
