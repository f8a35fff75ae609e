/**
 * @file dyn.h
 * @brief Free-floating dynamics in the base frame: momentum matrices (eq. 2), the
 *        generalized inertia H*_q (eq. 4), the velocity term c*(q, qd), the base twist
 *        implied by momentum conservation (eq. 3) and the base motion the arm induces.
 *
 * Generalized velocity: [v0; w0; qd] with v0 the velocity of the base CoM and w0 the base
 * angular velocity, both in the base frame (quasi-velocities), then the joint rates.
 * Public twists and wrenches are [linear; angular].
 *
 * Algorithms (independent of the paper's literal sums, which the reference model uses):
 * a composite-rigid-body pass gives H_bq, J_Tb and the base block (and H_q on request,
 * sbms_dyn_joint_inertia); H*_q is their Schur complement, taken about the system CoM,
 * where the base block is block-diagonal;
 * a Newton-Euler pass gives the full bias, whose reduction is c*.
 */
#ifndef SBMS_DYN_H
#define SBMS_DYN_H

#include "sbms/kin.h"

/** Mass matrices of one configuration (written by sbms_dyn_mass, sbms_dyn_factor). */
typedef struct {
    int n;                                     /**< number of joints */
    sbms_real mass_total_kg;                   /**< M = sum of all masses (kg) */
    sbms_real r0g[3];                          /**< system CoM relative to base CoM, r_0g (m) */
    sbms_real Hb[9];                           /**< H_b: rotational inertia of the whole system about the base CoM (kg m^2) */
    sbms_real Hbq[3][SBMS_MAX_DOF];            /**< H_bq: angular momentum about base CoM per unit qd (kg m^2), (3 x n) */
    sbms_real JTb[3][SBMS_MAX_DOF];            /**< J_Tb: linear momentum per unit qd (kg m), (3 x n) */
    sbms_real Hstar[SBMS_MAX_DOF][SBMS_MAX_DOF]; /**< H*_q: generalized inertia, eq. (4) (kg m^2), (n x n) */

    /* intermediates shared with the bias, Jacobian and momentum routines */
    sbms_real body_Ic[6][SBMS_MAX_BODIES];     /**< rotational inertia of each body about its own CoM, base frame, component-major (xx xy xz yy yz zz) (kg m^2), (6 x n+1) */
    sbms_real body_r[3][SBMS_MAX_BODIES];      /**< CoM of each body r_i (m), component-major (kin's r_b_com), (3 x n+1) */
    sbms_real joint_s[6][SBMS_MAX_DOF];        /**< joint j's unit twist at the base CoM [z_j; p_j x z_j] (1, m), component-major, (6 x n); with H_bq and J_Tb it gives H_q (sbms_dyn_joint_inertia) */
    sbms_real Ig_L[9];                         /**< Cholesky factor (lower) of the system inertia about the system CoM */
    sbms_real Lg[3][SBMS_MAX_DOF];             /**< angular momentum about the system CoM per unit qd, (3 x n) */
    sbms_real Xbq[6][SBMS_MAX_DOF];            /**< M_bb^-1 [J_Tb; H_bq]: base twist [v0; w0] per unit momentum of joint j's column (zero momentum: [v0; w0] = -Xbq qd), (6 x n) */

    /* sbms_dyn_factor */
    int Hstar_factored;                        /**< 1 once Hstar_L holds the factor of the current Hstar */
    sbms_real Hstar_L[SBMS_MAX_DOF][SBMS_MAX_DOF]; /**< Cholesky factor (lower) of H*_q, (n x n) */
} sbms_mass_t;

/** Velocity-dependent terms of one state (written by sbms_dyn_bias). */
typedef struct {
    int n;                                     /**< number of joints */
    sbms_real base_twist[6];                   /**< [v0; w0] the terms were computed for (m/s, rad/s), base frame */
    sbms_real b_base[6];                       /**< full-system bias, base rows [force; moment about base CoM] (N, N m) */
    sbms_real b_q[SBMS_MAX_DOF];               /**< full-system bias, joint rows (N m), (n) */
    sbms_real cstar[SBMS_MAX_DOF];             /**< c*: reduced bias, H*_q qdd + c* = tau (N m), (n) */
    /* scratch of sbms_dyn_bias (contents unspecified after the call): kept in the caller's
     * workspace rather than on the stack, so that the deepest call chains (the law inside a
     * prediction) stay within the stack bound */
    sbms_real work_V[6][SBMS_MAX_BODIES];      /**< scratch: spatial velocity [w; v] of each body, component-major */
    sbms_real work_A[6][SBMS_MAX_BODIES];      /**< scratch: bias acceleration [aw; av], then body force [moment about base CoM; force] */
} sbms_bias_t;

/** Everything sbms_dyn_eval computes, grouped by the step that computes it. */
typedef struct {
    sbms_kin_t kin;
    sbms_mass_t mass;
    sbms_bias_t bias;
} sbms_dyn_ws_t;

/**
 * Computes the momentum matrices and H*_q for the configuration in kin.
 *
 * @param[in]  model  the prepared model kin was computed with
 * @param[in]  kin    kinematics from sbms_kin_forward
 * @param[out] mass   mass matrices; Hstar_factored is cleared
 * @return SBMS_OK; SBMS_E_ARG for a NULL pointer or kin->n != model->n; SBMS_E_NOT_PD if
 *         the system inertia about its CoM is not positive definite (a bad model).
 * Cost: O(n^2), about 5.5 n^2 + 180 n flops (215 n when the links' inertias are not all
 * diagonal in their frames, model.h links_inertia_diagonal), no allocation.
 */
sbms_status_t sbms_dyn_mass(const sbms_model_t *model, const sbms_kin_t *kin, sbms_mass_t *mass);

/**
 * The joint inertia with the base held, H_q (the joints' block of eq. (2)'s momentum
 * matrices), from the composite-rigid-body pass: (H_q)_ij = s_i^T F_j for i <= j, with s_i
 * joint i's unit twist (joint_s) and F_j = [H_bq; J_Tb]'s column j, mirrored (exactly
 * symmetric). H*_q and c* do not need it, so sbms_dyn_mass does not form it.
 *
 * @param[in]  mass  mass matrices from a successful sbms_dyn_mass
 * @param[out] Hq    the n x n matrix H_q (kg m^2), row stride SBMS_MAX_DOF
 * @return SBMS_OK; SBMS_E_ARG for NULL or mass->n outside 1..SBMS_MAX_DOF (Hq is then
 *         not written).
 * Cost: O(n^2), 11 flops per entry of the upper triangle, no allocation.
 */
sbms_status_t sbms_dyn_joint_inertia(const sbms_mass_t *mass, sbms_real Hq[][SBMS_MAX_DOF]);

/**
 * Factors H*_q = L L^T (for forward dynamics and the manipulability ellipsoid).
 * @return SBMS_OK; SBMS_E_ARG for NULL; SBMS_E_NOT_PD if H*_q is not positive definite.
 * Cost: n^3/6, no allocation.
 */
sbms_status_t sbms_dyn_factor(sbms_mass_t *mass);

/**
 * Base twist that zero total momentum implies (eq. 3): [v0; w0] = -M_bb^-1 [J_Tb; H_bq] qd.
 * @param[out] base_twist [v0 (m/s); w0 (rad/s)], base frame
 * @return SBMS_OK; SBMS_E_ARG for NULL; SBMS_E_NONFINITE if qd is not finite.
 * Cost: O(n).
 */
sbms_status_t sbms_dyn_zero_momentum_twist(const sbms_mass_t *mass, const sbms_real qd[],
                                           sbms_real base_twist[6]);

/**
 * Total momentum [P; L] of the system in the base frame, L about the base CoM (eq. 3's
 * left-hand side): P = M v0 - M r0g x w0 + J_Tb qd, L = M r0g x v0 + H_b w0 + H_bq qd.
 * @return SBMS_OK; SBMS_E_ARG for NULL; SBMS_E_NONFINITE for non-finite input.
 * Cost: O(n).
 */
sbms_status_t sbms_dyn_momentum(const sbms_mass_t *mass, const sbms_real base_twist[6],
                                const sbms_real qd[], sbms_real momentum[6]);

/**
 * Kinetic energy T of eq. (1)/(2) for the given base twist and joint rates (J).
 * @return SBMS_OK; SBMS_E_ARG for NULL; SBMS_E_NONFINITE for non-finite input.
 * Cost: O(n^2).
 */
sbms_status_t sbms_dyn_kinetic_energy(const sbms_mass_t *mass, const sbms_real base_twist[6],
                                      const sbms_real qd[], sbms_real *energy_J);

/**
 * Computes the velocity terms for joint rates qd and a base twist: the full-system bias
 * (Newton-Euler with zero accelerations) and its reduction c* = b_q - M_qb M_bb^-1 b_b,
 * so that H*_q qdd + c* = tau holds exactly with the base free.
 *
 * @param[in]  base_twist [v0; w0] in the base frame, or NULL for the twist of zero total
 *             momentum (the paper's case, where c* = C(q, qd) qd of eq. 4)
 * @return SBMS_OK; SBMS_E_ARG for NULL or size mismatch; SBMS_E_NONFINITE if qd or the
 *         twist is not finite (bias is then not written).
 * Cost: O(n), about 185 n flops, no allocation.
 */
sbms_status_t sbms_dyn_bias(const sbms_model_t *model, const sbms_kin_t *kin,
                            const sbms_mass_t *mass, const sbms_real qd[],
                            const sbms_real base_twist[6], sbms_bias_t *bias);

/**
 * Forward dynamics of the joints: qdd = H*_q^-1 (tau - c*). Requires sbms_dyn_factor.
 * @return SBMS_OK; SBMS_E_ARG for NULL or an unfactored mass; SBMS_E_NONFINITE if tau is
 *         not finite.
 * Cost: n^2, no allocation.
 */
sbms_status_t sbms_dyn_forward(const sbms_mass_t *mass, const sbms_bias_t *bias,
                               const sbms_real tau[], sbms_real qdd[]);

/**
 * Base acceleration the arm induces: the quasi-acceleration [dv0/dt; dw0/dt] (time
 * derivatives of the base-frame twist) = -M_bb^-1 ([J_Tb; H_bq] qdd + b_b).
 * @return SBMS_OK; SBMS_E_ARG for NULL; SBMS_E_NONFINITE if qdd is not finite.
 * Cost: O(n).
 */
sbms_status_t sbms_dyn_base_accel(const sbms_mass_t *mass, const sbms_bias_t *bias,
                                  const sbms_real qdd[], sbms_real base_accel[6]);

/**
 * Convenience pipeline: kinematics, mass matrices and velocity terms for (q, qd) with the
 * given base twist (NULL: zero total momentum). Does not factor H*_q.
 * @return the first non-OK status of sbms_kin_forward, sbms_dyn_mass, sbms_dyn_bias.
 * Cost: O(n^2), no allocation.
 */
sbms_status_t sbms_dyn_eval(const sbms_model_t *model, const sbms_real q[], const sbms_real qd[],
                            const sbms_real base_twist[6], sbms_dyn_ws_t *ws);

#endif /* SBMS_DYN_H */
