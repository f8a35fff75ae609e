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

#include "sbms/jac.h"

/** Which Jacobian the ellipsoid uses. */
typedef enum {
    SBMS_MANIP_FREE_BASE = 0,   /**< the generalized Jacobian J* (base free, zero momentum) */
    SBMS_MANIP_BASE_HELD = 1    /**< the base-held Jacobian J (the paper's literal eq. 7) */
} sbms_manip_jacobian_t;

/** A translational acceleration ellipsoid (written by sbms_manip_ellipsoid). */
typedef struct {
    sbms_real radii[3];   /**< semi-axes, ascending (m/s^2 per N m); zero where rank < 3 */
    sbms_real axes[9];    /**< unit axes in the base frame, column k for radii[k], row-major */
} sbms_ellipsoid_t;

/**
 * Computes the ellipsoid of A = J_T H*_q^-1, J_T the translational rows of J* or J.
 * @param[in] mass   with H*_q factored (sbms_dyn_factor)
 * @param[in] jac    Jacobians from sbms_jac_ee for the same configuration
 * @param[in] which  SBMS_MANIP_FREE_BASE (J*) or SBMS_MANIP_BASE_HELD (J)
 * @return SBMS_OK; SBMS_E_ARG for NULL, an unfactored mass, mismatched sizes or a bad
 *         selector; SBMS_E_NONFINITE for a non-finite Jacobian; SBMS_E_NOT_CONVERGED if
 *         the 3x3 eigen-solve did not converge.
 * Cost: 3 n^2 + O(n), no allocation.
 */
sbms_status_t sbms_manip_ellipsoid(const sbms_mass_t *mass, const sbms_jac_t *jac,
                                   sbms_manip_jacobian_t which, sbms_ellipsoid_t *ellipsoid);

#endif /* SBMS_MANIP_H */
