/**
 * @file spatial.h
 * @brief Small spatial (6D) vector algebra for the plant simulator, in double precision.
 *
 * Spatial-vector order used here and everywhere inside sim/: [angular; linear]
 * (Featherstone, Rigid Body Dynamics Algorithms, ch. 2):
 *   motion vector m = [w; v]: angular velocity w, and v = velocity of the body-fixed point
 *                             that is at the frame origin;
 *   force vector  f = [n; f]: moment n about the frame origin, and the force f.
 * The public interface of the plant (plant.h) uses the project's [linear; angular] order;
 * only this file and plant.c see the internal one.
 *
 * This is the plant's own algebra, deliberately separate from the core's la.h, so that the
 * simulated plant checks the controller's model instead of sharing its arithmetic.
 * 3x3 matrices are row-major. Nothing here allocates; no function fails, so all return void.
 */
#ifndef SBMS_SIM_SPATIAL_H
#define SBMS_SIM_SPATIAL_H

/**
 * A Plücker coordinate transform ^B X_A from frame A to frame B (motion vectors).
 * E is the rotation taking B coordinates to A coordinates (R_A_B), r the position of B's
 * origin relative to A's origin in A coordinates (m). Then
 *   X m     = [E^T w; E^T (v - r x w)]            (motion, A -> B)
 *   X^T f   = [E n + r x (E f); E f]              (force,  B -> A)
 */
typedef struct {
    double E[9];    /**< rotation R_A_B, row-major */
    double r[3];    /**< origin of B relative to origin of A, A coordinates (m) */
} sbms_sp_xform_t;

/* ---- 3-vectors and 3x3 matrices ---- */

/** res = a x b (res may not alias a or b). */
void sbms_sp_cross3(double res[3], const double a[3], const double b[3]);
/** Returns a . b. */
double sbms_sp_dot3(const double a[3], const double b[3]);
/** res = A v (res may not alias v). */
void sbms_sp_mat3_vec(double res[3], const double A[9], const double v[3]);
/** res = A^T v (res may not alias v). */
void sbms_sp_mat3t_vec(double res[3], const double A[9], const double v[3]);
/** res = A B (res may not alias A or B). */
void sbms_sp_mat3_mul(double res[9], const double A[9], const double B[9]);
/** R = rotation by angle (rad) about the unit axis k (Rodrigues). */
void sbms_sp_rot_axis_angle(double R[9], const double k[3], double angle_rad);
/** R = rotation matrix of the quaternion (w, x, y, z), normalized first; identity if |quat| = 0. */
void sbms_sp_quat_to_rot(double R[9], const double quat[4]);
/** res = a (x) b, the Hamilton product of quaternions (w, x, y, z) (res may not alias). */
void sbms_sp_quat_mul(double res[4], const double a[4], const double b[4]);

/* ---- spatial vectors ---- */

/** Returns a . b for 6-vectors (the power of a force on a motion). */
double sbms_sp_dot6(const double a[6], const double b[6]);
/** res = v x m, the spatial cross product of motion vectors (res may not alias). */
void sbms_sp_cross_motion(double res[6], const double v[6], const double m[6]);
/** res = v x* f, the spatial cross product of a motion and a force (res may not alias). */
void sbms_sp_cross_force(double res[6], const double v[6], const double f[6]);
/** res = A x for a row-major 6x6 A (res may not alias x). */
void sbms_sp_mat6_vec(double res[6], const double A[36], const double x[6]);
/** Spatial inertia at the CoM, body frame: I = [Ic 0; 0 m E] (kg m^2, kg). */
void sbms_sp_inertia_com(double I[36], double mass_kg, const double Ic[9]);
/** res = I m for the CoM inertia I = [Ic 0; 0 m E]: [Ic w; m v] (res may not alias m). */
void sbms_sp_inertia_com_vec(double res[6], double mass_kg, const double Ic[9], const double m[6]);

/* ---- transforms ---- */

/** res = X m (motion vector from A to B coordinates; res may not alias m). */
void sbms_sp_xform_motion(double res[6], const sbms_sp_xform_t *X, const double m[6]);
/** res = X^-1 m (motion vector from B to A coordinates; res may not alias m). */
void sbms_sp_xform_motion_inv(double res[6], const sbms_sp_xform_t *X, const double m[6]);
/** res = X^T f (force from B to A coordinates; res may not alias f). */
void sbms_sp_xform_force_t(double res[6], const sbms_sp_xform_t *X, const double f[6]);
/*
 * Inertias (symmetric 6x6, row-major in full) are transformed on their 3x3 blocks, a
 * rotation by E and then a translation by r: about 200 products (245 with the rank-1 term
 * of sbms_sp_xform_artic_add) instead of the 432 of two dense 6x6 products, plus 36 adds.
 * They read the diagonal blocks and the lower-left block of the input; one triangle of
 * each symmetric block is formed and stored on both sides, so a symmetric res stays
 * exactly symmetric. res may not alias the input inertia.
 */
/** res += X^T I X: a symmetric B-frame inertia I expressed in A, added to res. */
void sbms_sp_xform_inertia_t_add(double res[36], const sbms_sp_xform_t *X, const double I[36]);
/** res = X^T I X for a symmetric B-frame inertia I. */
void sbms_sp_xform_inertia_t(double res[36], const sbms_sp_xform_t *X, const double I[36]);
/**
 * res += X^T (I^A - U D^-1 U^T) X: the articulated inertia of a body with its joint
 * eliminated (U = I^A S, D = S^T U > 0, Dinv = 1/D), expressed in the parent frame A and
 * added to res. The rank-1 term is subtracted after the rotation, as (E u)(E u)^T / D on
 * one triangle of each block.
 */
void sbms_sp_xform_artic_add(double res[36], const sbms_sp_xform_t *X, const double IA[36],
                             const double U[6], double Dinv);

/* ---- a small symmetric positive-definite solve ---- */

/**
 * Cholesky factor L (lower, row-major, ld n) of a symmetric positive-definite n x n A,
 * n <= 6. Reads the lower triangle of A. L may alias A.
 * Returns 1 iff every pivot was positive and finite (else L is incomplete), 0 otherwise.
 */
int sbms_sp_chol(double *L, const double *A, int n);
/** Solves (L L^T) x = b with a factor from sbms_sp_chol (x may alias b). */
void sbms_sp_chol_solve(double *x, const double *L, const double *b, int n);

/** sbms_sp_chol and sbms_sp_chol_solve for n = 6 (the floating base), unrolled. */
int sbms_sp_chol6(double L[36], const double A[36]);
void sbms_sp_chol6_solve(double x[6], const double L[36], const double b[6]);

#endif /* SBMS_SIM_SPATIAL_H */
