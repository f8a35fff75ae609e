/**
 * @file kin.h
 * @brief Forward kinematics of the arm in the base frame.
 *
 * All outputs are in the base frame, whose origin is the base centre of mass. With the
 * base frame as reference, every quantity here depends on q only.
 */
#ifndef SBMS_KIN_H
#define SBMS_KIN_H

#include "sbms/model.h"

/** Kinematic state of all bodies for one q (written by sbms_kin_forward). */
typedef struct {
    int n;                                 /**< number of joints of the model used */
    sbms_real q[SBMS_MAX_DOF];             /**< joint angles the state was computed for (rad), (n) */
    sbms_real R_b_body[SBMS_MAX_BODIES][9];/**< body frame -> base frame rotation, row-major, (n+1 x 9); body 0 = E */
    sbms_real r_b_com[SBMS_MAX_BODIES][3]; /**< body CoM positions r_i (m), (n+1 x 3); body 0 = 0 */
    sbms_real p_b_joint[SBMS_MAX_DOF][3];  /**< joint positions p_j on the axis (m), (n x 3) */
    sbms_real z_b_joint[SBMS_MAX_DOF][3];  /**< joint unit axes z_j = R k_j, (n x 3) */
    sbms_real p_b_ee[3];                   /**< end-effector point (m) */
    sbms_real R_b_ee[9];                   /**< end-effector (last link) orientation */
} sbms_kin_t;

/**
 * Computes body orientations, CoM positions, joint positions and axes, and the
 * end-effector point: R_j+1 = R_j Rot(k_j, q_j), p_j = r_j + R_j b_j, r_j+1 = p_j + R_j+1 a_j+1.
 *
 * @param[in]  model  a prepared model
 * @param[in]  q      joint angles (rad), (n)
 * @param[out] kin    kinematic state
 * @return SBMS_OK; SBMS_E_ARG for a NULL pointer; SBMS_E_SIZE if model->n is out of range;
 *         SBMS_E_NONFINITE if q has a non-finite entry (kin is then not written).
 * Cost: O(n), about 60 n flops, no allocation.
 */
sbms_status_t sbms_kin_forward(const sbms_model_t *model, const sbms_real q[], sbms_kin_t *kin);

#endif /* SBMS_KIN_H */
