/**
 * @file manip.h
 * @brief Translational dynamic-manipulability ellipsoid (eq. 7).
 *
 * For unit joint torque (tau^T tau = 1, eq. 5) and zero velocities, the end-effector
 * acceleration is a = J_T H*_q^-1 tau (J_T the translational rows of J or J*), so the
 * reachable accelerations form an ellipsoid whose radii are the singular values of
 * A = J_T H*_q^-1 and whose axes are its left singular vectors: eigen-pairs of A A^T.
 * (Eq. 7 as printed lacks the inverse of A A^T; the radii it reports are those above.)
 */
#ifndef SBMS_MANIP_H
#define SBMS_MANIP_H

#include "sbms/dyn.h"

/** A translational acceleration ellipsoid (written by sbms_manip_ellipsoid). */
typedef struct {
    sbms_real radii[3];   /**< semi-axes, ascending (m/s^2 per N m); zero where rank < 3 */
    sbms_real axes[9];    /**< unit axes in the base frame, column k for radii[k], row-major */
} sbms_ellipsoid_t;

/**
 * Computes the ellipsoid of A = J_T H*_q^-1 for the translational rows (0..2) of J.
 * @param[in] mass  with H*_q factored (sbms_dyn_factor)
 * @param[in] J     a 6 x n Jacobian (jac->J or jac->Jstar)
 * @return SBMS_OK; SBMS_E_ARG for NULL or an unfactored mass; SBMS_E_NONFINITE for a
 *         non-finite J; SBMS_E_NOT_CONVERGED if the 3x3 eigen-solve did not converge.
 * Cost: 3 n^2 + O(n), no allocation.
 */
sbms_status_t sbms_manip_ellipsoid(const sbms_mass_t *mass, const sbms_real J[6][SBMS_MAX_DOF],
                                   sbms_ellipsoid_t *ellipsoid);

#endif /* SBMS_MANIP_H */
