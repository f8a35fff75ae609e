/**
 * @file jac.h
 * @brief End-effector Jacobians in the base frame: with the base held (J) and the
 *        generalized Jacobian of the free-floating system (J*).
 *
 * Rows are [linear (3); angular (3)]. J* maps qd to the end-effector velocity when the
 * base moves as zero total momentum requires (Umetani-Yoshida generalized Jacobian):
 * J* = J - J_b M_bb^-1 [J_Tb; H_bq], J_b = [E, -p_ee^x; 0, E].
 */
#ifndef SBMS_JAC_H
#define SBMS_JAC_H

#include "sbms/dyn.h"

/** Jacobians of one configuration (written by sbms_jac_ee). */
typedef struct {
    int n;                                   /**< number of joints */
    sbms_real J[6][SBMS_MAX_DOF];            /**< base-fixed Jacobian (m/rad, 1), (6 x n) */
    sbms_real Jstar[6][SBMS_MAX_DOF];        /**< generalized Jacobian (6 x n) */
} sbms_jac_t;

/**
 * Computes J and J* at the end-effector point of kin.
 * @param[in] mass  from sbms_dyn_mass for the same kin
 * @return SBMS_OK; SBMS_E_ARG for NULL or mismatched sizes.
 * Cost: O(n), about 60 n flops, no allocation.
 */
sbms_status_t sbms_jac_ee(const sbms_kin_t *kin, const sbms_mass_t *mass, sbms_jac_t *jac);

#endif /* SBMS_JAC_H */
