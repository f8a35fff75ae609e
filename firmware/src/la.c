/*
 * la.c - small fixed-size linear algebra (row-major, caller-owned storage).
 */
#include "sbms/la.h"
#include "real_math.h"
#include "vec3.h"

/* largest system factored here: the full (6+n) floating-base matrix */
#define LA_MAX_N (SBMS_MAX_DOF + 6)

/* the largest power of two sbms_la_svd_left scales a small matrix up by (2^100 in float,
 * 2^1000 in double: below the largest finite value of the type) */
#ifdef SBMS_REAL_FLOAT
#define LA_SCALE_UP_MAX 1.2676506e30f
#else
#define LA_SCALE_UP_MAX 1.0715086071862673e301
#endif

int sbms_la_all_finite(const sbms_real *x, int n)
{
    return v_all_finite(x, n);
}

void sbms_la_cross(sbms_real res[3], const sbms_real a[3], const sbms_real b[3])
{
    v3_cross(res, a, b);
}

sbms_real sbms_la_dot3(const sbms_real a[3], const sbms_real b[3])
{
    return v3_dot(a, b);
}

void sbms_la_mat3_vec(sbms_real res[3], const sbms_real A[9], const sbms_real v[3])
{
    m3_vec(res, A, v);
}

void sbms_la_mat3t_vec(sbms_real res[3], const sbms_real A[9], const sbms_real v[3])
{
    m3t_vec(res, A, v);
}

void sbms_la_mat3_mul(sbms_real res[9], const sbms_real A[9], const sbms_real B[9])
{
    m3_mul(res, A, B);
}

void sbms_la_mat3_rotate_sym(sbms_real res[9], const sbms_real R[9], const sbms_real I[9])
{
    m3_rotate_sym(res, R, I);
}

void sbms_la_rot_axis_angle(sbms_real R[9], const sbms_real k[3], sbms_real angle_rad)
{
    /* Rodrigues: R = E + sin(t) K + (1 - cos(t)) K^2, K = [k]x */
    const sbms_real s = SBMS_SIN(angle_rad);
    const sbms_real c = SBMS_COS(angle_rad);
    const sbms_real v = SBMS_ONE - c;
    const sbms_real x = k[0], y = k[1], z = k[2];
    R[0] = c + v * x * x;     R[1] = v * x * y - s * z; R[2] = v * x * z + s * y;
    R[3] = v * x * y + s * z; R[4] = c + v * y * y;     R[5] = v * y * z - s * x;
    R[6] = v * x * z - s * y; R[7] = v * y * z + s * x; R[8] = c + v * z * z;
}

sbms_status_t sbms_la_chol(sbms_real *L, int ldl, const sbms_real *A, int lda, int n)
{
    int i, j, k;
    if (n < 1 || n > LA_MAX_N) {
        return SBMS_E_SIZE;
    }
    for (j = 0; j < n; ++j) {
        /* diagonal pivot d = A_jj - sum_k L_jk^2 */
        sbms_real d = A[j * lda + j];
        for (k = 0; k < j; ++k) {
            d -= L[j * ldl + k] * L[j * ldl + k];
        }
        if (!(d > SBMS_ZERO) || !isfinite(d)) {
            return SBMS_E_NOT_PD;
        }
        d = SBMS_SQRT(d);
        L[j * ldl + j] = d;
        /* column below the pivot */
        for (i = j + 1; i < n; ++i) {
            sbms_real s = A[i * lda + j];
            for (k = 0; k < j; ++k) {
                s -= L[i * ldl + k] * L[j * ldl + k];
            }
            L[i * ldl + j] = s / d;
        }
    }
    /* zero the strict upper triangle (after the loop: L may alias A) */
    for (i = 0; i < n; ++i) {
        for (j = i + 1; j < n; ++j) {
            L[i * ldl + j] = SBMS_ZERO;
        }
    }
    return SBMS_OK;
}

void sbms_la_solve_lower(sbms_real *y, const sbms_real *L, int ldl, const sbms_real *b, int n)
{
    int i, k;
    for (i = 0; i < n; ++i) {
        sbms_real s = b[i];
        for (k = 0; k < i; ++k) {
            s -= L[i * ldl + k] * y[k];
        }
        y[i] = s / L[i * ldl + i];
    }
}

void sbms_la_solve_lower_t(sbms_real *x, const sbms_real *L, int ldl, const sbms_real *y, int n)
{
    int i, k;
    for (i = n - 1; i >= 0; --i) {
        sbms_real s = y[i];
        for (k = i + 1; k < n; ++k) {
            s -= L[k * ldl + i] * x[k];
        }
        x[i] = s / L[i * ldl + i];
    }
}

void sbms_la_chol_solve(sbms_real *x, const sbms_real *L, int ldl, const sbms_real *b, int n)
{
    sbms_la_solve_lower(x, L, ldl, b, n);
    sbms_la_solve_lower_t(x, L, ldl, x, n);
}

sbms_status_t sbms_la_sym_eig(sbms_real *w, sbms_real *V, int ldv,
                              const sbms_real *A, int lda, int n)
{
    sbms_real a[SBMS_MAX_DOF][SBMS_MAX_DOF];
    sbms_real v[SBMS_MAX_DOF][SBMS_MAX_DOF];
    sbms_real scale = SBMS_ZERO;
    int i, j, k, sweep;
    int converged = 0;

    if (n < 1 || n > SBMS_MAX_DOF) {
        return SBMS_E_SIZE;
    }
    for (i = 0; i < n; ++i) {
        for (j = 0; j < n; ++j) {
            a[i][j] = SBMS_HALF * (A[i * lda + j] + A[j * lda + i]);
            v[i][j] = (i == j) ? SBMS_ONE : SBMS_ZERO;
            if (!isfinite(a[i][j])) {
                return SBMS_E_NONFINITE;
            }
            if (SBMS_FABS(a[i][j]) > scale) {
                scale = SBMS_FABS(a[i][j]);
            }
        }
    }

    /* cyclic Jacobi: annihilate each off-diagonal pair with a plane rotation (the loop
     * is left by the convergence test's break, or at the sweep bound) */
    for (sweep = 0; sweep < 50; ++sweep) {
        sbms_real off = SBMS_ZERO;
        sbms_real tol;
        for (i = 0; i < n; ++i) {
            for (j = i + 1; j < n; ++j) {
                off += a[i][j] * a[i][j];
            }
        }
        /* each off-diagonal entry at rounding level of the largest entry */
        tol = (sbms_real)n * SBMS_EPS * scale;
        if (off <= tol * tol) {
            converged = 1;
            break;
        }
        for (i = 0; i < n - 1; ++i) {
            for (j = i + 1; j < n; ++j) {
                sbms_real apq = a[i][j];
                sbms_real theta, t, c, s;
                if (apq == SBMS_ZERO) {
                    continue;
                }
                /* rotation angle from Rutishauser's stable formulas */
                theta = (a[j][j] - a[i][i]) / (SBMS_R(2.0) * apq);
                t = SBMS_ONE / (SBMS_FABS(theta) + SBMS_SQRT(theta * theta + SBMS_ONE));
                if (theta < SBMS_ZERO) {
                    t = -t;
                }
                c = SBMS_ONE / SBMS_SQRT(t * t + SBMS_ONE);
                s = t * c;
                for (k = 0; k < n; ++k) {
                    sbms_real aki = a[k][i], akj = a[k][j];
                    a[k][i] = c * aki - s * akj;
                    a[k][j] = s * aki + c * akj;
                }
                for (k = 0; k < n; ++k) {
                    sbms_real aik = a[i][k], ajk = a[j][k];
                    a[i][k] = c * aik - s * ajk;
                    a[j][k] = s * aik + c * ajk;
                }
                for (k = 0; k < n; ++k) {
                    sbms_real vki = v[k][i], vkj = v[k][j];
                    v[k][i] = c * vki - s * vkj;
                    v[k][j] = s * vki + c * vkj;
                }
            }
        }
    }

    /* sort ascending (selection sort on the diagonal, columns of v follow) */
    for (i = 0; i < n; ++i) {
        w[i] = a[i][i];
    }
    for (i = 0; i < n - 1; ++i) {
        int m = i;
        for (j = i + 1; j < n; ++j) {
            if (w[j] < w[m]) {
                m = j;
            }
        }
        if (m != i) {
            sbms_real tmp = w[i];
            w[i] = w[m];
            w[m] = tmp;
            for (k = 0; k < n; ++k) {
                tmp = v[k][i];
                v[k][i] = v[k][m];
                v[k][m] = tmp;
            }
        }
    }
    for (i = 0; i < n; ++i) {
        for (j = 0; j < n; ++j) {
            V[i * ldv + j] = v[i][j];
        }
    }
    return converged ? SBMS_OK : SBMS_E_NOT_CONVERGED;
}

sbms_status_t sbms_la_svd_left(sbms_real *s, sbms_real *U, int ldu,
                               const sbms_real *A, int lda, int m, int n)
{
    sbms_real a[6][SBMS_MAX_DOF];  /* rows being orthogonalized, scaled by 2^e */
    sbms_real g[6][6];              /* accumulated rotation G: G A = a */
    sbms_real norm2[6];
    sbms_real frob2 = SBMS_ZERO;
    sbms_real negligible, tol, amax = SBMS_ZERO, scale = SBMS_ONE;
    int i, j, k, sweep;
    int converged = 0;

    if (m < 1 || m > 6 || n < 1 || n > SBMS_MAX_DOF) {
        return SBMS_E_SIZE;
    }
    for (i = 0; i < m; ++i) {
        if (!sbms_la_all_finite(A + i * lda, n)) {
            return SBMS_E_NONFINITE;
        }
        for (k = 0; k < n; ++k) {
            const sbms_real x = SBMS_FABS(A[i * lda + k]);
            amax = x > amax ? x : amax;
        }
    }
    /* scale by a power of two (exact) so that the largest entry is in [1/2, 2): the
     * squared norms and their products below then neither overflow nor underflow, which
     * would make the convergence test always pass (no rotation at all) or never pass */
    if (amax > SBMS_ZERO) {
        while (amax * scale >= SBMS_R(2.0)) {
            scale *= SBMS_HALF;
        }
        while (amax * scale < SBMS_HALF && scale < LA_SCALE_UP_MAX) {
            scale *= SBMS_R(2.0);
        }
    }
    for (i = 0; i < m; ++i) {
        for (k = 0; k < n; ++k) {
            a[i][k] = scale * A[i * lda + k];
            frob2 += a[i][k] * a[i][k];
        }
        for (j = 0; j < m; ++j) {
            g[i][j] = (i == j) ? SBMS_ONE : SBMS_ZERO;
        }
    }
    /* a row this small is zero to rounding (rank < m): it need not be orthogonalized */
    negligible = (sbms_real)(m * n) * SBMS_EPS * SBMS_EPS * frob2;
    /* orthogonal to rounding: a computed dot product of two n-vectors is only accurate to
     * n u |a_i| |a_j| (u = SBMS_EPS / 2), so a test at SBMS_EPS alone could stay unmet
     * through every sweep (rows orthogonal, gamma rounding noise; about 1 in 65 000
     * random 6 x n matrices in double, 1 in 85 000 in float, some well conditioned) */
    tol = SBMS_HALF * (sbms_real)n * SBMS_EPS;

    /* Hestenes: rotate pairs of rows until all are mutually orthogonal */
    for (sweep = 0; sweep < 60 && !converged; ++sweep) {
        converged = 1;
        for (i = 0; i < m - 1; ++i) {
            for (j = i + 1; j < m; ++j) {
                sbms_real alpha = SBMS_ZERO, beta = SBMS_ZERO, gamma = SBMS_ZERO;
                sbms_real zeta, t, c, sn;
                for (k = 0; k < n; ++k) {
                    alpha += a[i][k] * a[i][k];
                    beta += a[j][k] * a[j][k];
                    gamma += a[i][k] * a[j][k];
                }
                if (gamma == SBMS_ZERO || SBMS_FABS(gamma) <= tol * SBMS_SQRT(alpha * beta)
                    || alpha <= negligible || beta <= negligible) {
                    continue;
                }
                converged = 0;
                zeta = (beta - alpha) / (SBMS_R(2.0) * gamma);
                t = SBMS_ONE / (SBMS_FABS(zeta) + SBMS_SQRT(SBMS_ONE + zeta * zeta));
                if (zeta < SBMS_ZERO) {
                    t = -t;
                }
                c = SBMS_ONE / SBMS_SQRT(SBMS_ONE + t * t);
                sn = c * t;
                for (k = 0; k < n; ++k) {
                    const sbms_real ai = a[i][k], aj = a[j][k];
                    a[i][k] = c * ai - sn * aj;
                    a[j][k] = sn * ai + c * aj;
                }
                for (k = 0; k < m; ++k) {
                    const sbms_real gi = g[i][k], gj = g[j][k];
                    g[i][k] = c * gi - sn * gj;
                    g[j][k] = sn * gi + c * gj;
                }
            }
        }
    }

    /* singular values are the row norms; A = G^T a, so U = G^T, column i for row i */
    for (i = 0; i < m; ++i) {
        norm2[i] = SBMS_ZERO;
        for (k = 0; k < n; ++k) {
            norm2[i] += a[i][k] * a[i][k];
        }
        s[i] = SBMS_SQRT(norm2[i]) / scale;
    }
    for (i = 0; i < m; ++i) {
        for (j = 0; j < m; ++j) {
            U[i * ldu + j] = g[j][i];
        }
    }
    /* sort ascending, columns of U follow */
    for (i = 0; i < m - 1; ++i) {
        int mi = i;
        for (j = i + 1; j < m; ++j) {
            if (s[j] < s[mi]) {
                mi = j;
            }
        }
        if (mi != i) {
            sbms_real tmp = s[i];
            s[i] = s[mi];
            s[mi] = tmp;
            for (k = 0; k < m; ++k) {
                tmp = U[k * ldu + i];
                U[k * ldu + i] = U[k * ldu + mi];
                U[k * ldu + mi] = tmp;
            }
        }
    }
    return converged ? SBMS_OK : SBMS_E_NOT_CONVERGED;
}
