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
    sbms_real R_b_frame[9][SBMS_MAX_BODIES];/**< F_i = R_i C_i: body i's joint frame (model.h) -> base frame, component-major (entry k of F_i, row-major, in R_b_frame[k][i]), (9 x n+1); the body's own orientation is R_i = F_i C_i^T (= F_i when every axis is a coordinate axis; sbms_kin_body_rotation) */
    sbms_real r_b_com[SBMS_MAX_BODIES][3]; /**< body CoM positions r_i (m), (n+1 x 3); body 0 = 0 */
    sbms_real p_b_joint[SBMS_MAX_DOF][3];  /**< joint positions p_j on the axis (m), (n x 3) */
    sbms_real z_b_joint[SBMS_MAX_DOF][3];  /**< joint unit axes z_j = R k_j, (n x 3) */
    sbms_real p_b_ee[3];                   /**< end-effector point (m) */
    sbms_real R_b_ee[9];                   /**< end-effector (last link) orientation */
} sbms_kin_t;

/**
 * Computes the bodies' joint frames, CoM positions, joint positions and axes, and the
 * end-effector point and orientation: R_j+1 = R_j Rot(k_j, q_j), p_j = r_j + R_j b_j,
 * r_j+1 = p_j + R_j+1 a_j+1, formed as F_j+1 = F_j Rz(q_j + theta_j) Rx(alpha_j) with
 * R_j b_j = F_j (C_j^T b_j) (model.h).
 *
 * @param[in]  model  a prepared model (SBMS_E_ARG for one never prepared)
 * @param[in]  q      joint angles (rad), (n)
 * @param[out] kin    kinematic state
 * @return SBMS_OK; SBMS_E_ARG for a NULL pointer; SBMS_E_SIZE if model->n is out of range;
 *         SBMS_E_NONFINITE if q has a non-finite entry (kin is then not written).
 * Cost: O(n), about 70 n flops, no allocation.
 */
sbms_status_t sbms_kin_forward(const sbms_model_t *model, const sbms_real q[], sbms_kin_t *kin);

/**
 * The orientation of one body in the base frame, R_i = F_i C_i^T (its joint frame in kin,
 * the constant C_i of the model).
 *
 * @param[in]  model  the prepared model kin was computed with
 * @param[in]  kin    a kinematic state (sbms_kin_forward)
 * @param[in]  body   0 (the base: E) .. n
 * @param[out] R      body frame -> base frame, row-major
 * @return SBMS_OK; SBMS_E_ARG for a NULL pointer, a model never prepared, a kin of another
 *         n or a body out of range.
 * Cost: 45 flops.
 */
sbms_status_t sbms_kin_body_rotation(const sbms_model_t *model, const sbms_kin_t *kin, int body, sbms_real R[9]);

#endif /* SBMS_KIN_H */
