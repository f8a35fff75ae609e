/**
 * @file la.h
 * @brief Small fixed-size linear algebra for the core: 3-vectors, 3x3 matrices,
 *        Cholesky factorization and solves, and a symmetric eigen-solver.
 *
 * Utilities take raw arrays, output first, sizes in the prototype. Matrices are row-major;
 * a general n x n matrix is passed with its leading dimension ld (row stride, >= n).
 * Nothing here allocates; every routine is O(size) in time and uses bounded stack.
 */
#ifndef SBMS_LA_H
#define SBMS_LA_H

#include "sbms/config.h"
#include "sbms/status.h"

/** Returns 1 if all n entries of x are finite, else 0. */
int sbms_la_all_finite(const sbms_real *x, int n);

/** res = a x b (res may not alias a or b). */
void sbms_la_cross(sbms_real res[3], const sbms_real a[3], const sbms_real b[3]);
/** Returns a . b. */
sbms_real sbms_la_dot3(const sbms_real a[3], const sbms_real b[3]);
/** res = A v for a row-major 3x3 A (res may not alias v). */
void sbms_la_mat3_vec(sbms_real res[3], const sbms_real A[9], const sbms_real v[3]);
/** res = A^T v for a row-major 3x3 A (res may not alias v). */
void sbms_la_mat3t_vec(sbms_real res[3], const sbms_real A[9], const sbms_real v[3]);
/** res = A B for row-major 3x3 matrices (res may not alias A or B). */
void sbms_la_mat3_mul(sbms_real res[9], const sbms_real A[9], const sbms_real B[9]);
/** res = R I R^T for a rotation R and symmetric I (res may not alias R or I). */
void sbms_la_mat3_rotate_sym(sbms_real res[9], const sbms_real R[9], const sbms_real I[9]);
/** R = rotation by angle (rad) about the unit axis k (Rodrigues' formula). */
void sbms_la_rot_axis_angle(sbms_real R[9], const sbms_real k[3], sbms_real angle_rad);

/**
 * Cholesky factorization A = L L^T of a symmetric positive-definite n x n matrix.
 *
 * Reads the lower triangle of A; writes the lower triangle of L and zeros above it.
 * L may alias A (in-place).
 * @return SBMS_OK; SBMS_E_SIZE if n is outside 1..SBMS_MAX_DOF+6; SBMS_E_NOT_PD if a pivot
 *         is not positive and finite (L is then incomplete).
 * Cost: n^3/6 multiply-adds, no allocation.
 */
sbms_status_t sbms_la_chol(sbms_real *L, int ldl, const sbms_real *A, int lda, int n);

/** Solves L y = b by forward substitution (y may alias b). Cost n^2/2. */
void sbms_la_solve_lower(sbms_real *y, const sbms_real *L, int ldl, const sbms_real *b, int n);
/** Solves L^T x = y by back substitution (x may alias y). Cost n^2/2. */
void sbms_la_solve_lower_t(sbms_real *x, const sbms_real *L, int ldl, const sbms_real *y, int n);
/** Solves (L L^T) x = b with a Cholesky factor L (x may alias b). Cost n^2. */
void sbms_la_chol_solve(sbms_real *x, const sbms_real *L, int ldl, const sbms_real *b, int n);

/**
 * Eigen-decomposition A = V diag(w) V^T of a symmetric n x n matrix by cyclic Jacobi
 * rotations, eigenvalues ascending, eigenvectors in the columns of V (row-major, ld ldv).
 *
 * Reads the upper and lower triangles of A as the symmetric part (A + A^T)/2.
 * @return SBMS_OK; SBMS_E_SIZE if n is outside 1..SBMS_MAX_DOF; SBMS_E_NONFINITE if A has
 *         a non-finite entry; SBMS_E_NOT_CONVERGED if 50 sweeps did not reduce the
 *         off-diagonal to rounding level (outputs then hold the last iterate).
 * Cost: about 6-10 sweeps of O(n^3), stack O(SBMS_MAX_DOF^2), no allocation.
 */
sbms_status_t sbms_la_sym_eig(sbms_real *w, sbms_real *V, int ldv,
                              const sbms_real *A, int lda, int n);

/**
 * Singular values and left singular vectors of a wide m x n matrix (m <= 6) by one-sided
 * Jacobi rotations of its rows: A = U diag(s) V^T, s ascending, U (m x m, ld ldu) with
 * the singular vectors in its columns. Small singular values are accurate to rounding of
 * the largest (no squaring of A), so a rank-deficient A gives zeros to ~1e-16 relative.
 * @return SBMS_OK; SBMS_E_SIZE if m is outside 1..6 or n outside 1..SBMS_MAX_DOF;
 *         SBMS_E_NONFINITE for a non-finite entry; SBMS_E_NOT_CONVERGED after 60 sweeps.
 * Cost: a few sweeps of 3 m^2 n flops, stack O(6 SBMS_MAX_DOF), no allocation.
 */
sbms_status_t sbms_la_svd_left(sbms_real *s, sbms_real *U, int ldu,
                               const sbms_real *A, int lda, int m, int n);

#endif /* SBMS_LA_H */
