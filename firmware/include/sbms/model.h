/**
 * @file model.h
 * @brief The const model of a free-floating manipulator: base, links, joints, limits.
 *
 * Conventions (docs/design.md#2-conventions): body 0 is the base, bodies 1..n are the
 * links; joint j (array index j = 0..n-1) is revolute and connects body j to body j+1.
 * Every body frame
 * has its origin at the body's centre of mass, is fixed to the body, and is parallel to
 * the base frame at q = 0. Vectors are in the frame of the body they belong to. SI units.
 *
 * A model is filled by a loader (host) or compiled in (target), then passed once through
 * sbms_model_prepare(), which validates it, normalizes the joint axes and sets the fields
 * derived from the others (the total mass, the classes of the joint axes and offsets,
 * whether every link's inertia is diagonal).
 * After that it is used only through const pointers. A model changed after its preparation
 * (a mass, an inertia, a lever, an axis) must be prepared again before the core uses it:
 * the derived fields would otherwise describe the old model, and the dynamics would be
 * those of neither.
 */
#ifndef SBMS_MODEL_H
#define SBMS_MODEL_H

#include "sbms/config.h"
#include "sbms/status.h"

/** Maximum length of a model name, including the terminating NUL. */
#define SBMS_MODEL_NAME_MAX 32

/** A free-floating serial manipulator (base + n links). */
typedef struct {
    char name[SBMS_MODEL_NAME_MAX];                /**< NUL-terminated model name */
    int n;                                         /**< number of joints = links, 1..SBMS_MAX_DOF */

    sbms_real body_mass[SBMS_MAX_BODIES];          /**< mass m_i (kg), (n+1) */
    sbms_real body_inertia[SBMS_MAX_BODIES][9];    /**< inertia I_i about CoM, body frame, row-major (kg m^2), (n+1 x 9) */
    sbms_real body_a[SBMS_MAX_BODIES][3];          /**< a_i: joint i -> CoM i, body-i frame (m); row 0 unused (zero), (n+1 x 3) */
    sbms_real body_b[SBMS_MAX_BODIES][3];          /**< b_i: CoM i -> next joint (last link: -> end effector), body-i frame (m), (n+1 x 3) */

    sbms_real joint_axis[SBMS_MAX_DOF][3];         /**< unit axis k of joint j in body j+1 (= body j) frame, (n x 3) */
    int joint_limited[SBMS_MAX_DOF];               /**< 1 if the limits below are given for joint j, else 0 */
    sbms_real joint_q_min_rad[SBMS_MAX_DOF];       /**< lower position limit (rad), if limited */
    sbms_real joint_q_max_rad[SBMS_MAX_DOF];       /**< upper position limit (rad), if limited */
    sbms_real joint_qd_max_rad_s[SBMS_MAX_DOF];    /**< speed limit |qd| (rad/s), if limited */
    sbms_real joint_tau_max_Nm[SBMS_MAX_DOF];      /**< torque limit |tau| (N m), if limited */

    sbms_real mass_total_kg;                       /**< sum of all body masses (set by sbms_model_prepare) */

    /* derived by sbms_model_prepare from joint_axis, body_a, body_b and body_inertia (the
     * core reads them and recomputes nothing: a model changed after sbms_model_prepare
     * must be prepared again before use, and one never prepared is refused; the axis
     * indices are read only on the coordinate-axis path) */
    int joint_axis_index[SBMS_MAX_DOF];            /**< m in 0..2 if joint j's axis is +-e_m, else -1 */
    int all_axes_coordinate;                       /**< 1 if every joint axis of the model is a coordinate axis +-e_m, else 0 */
    int body_a_axis[SBMS_MAX_BODIES];              /**< m in 0..2 if body_a[i] lies along e_m (other components 0), else -1 */
    int body_b_axis[SBMS_MAX_BODIES];              /**< m in 0..2 if body_b[i] lies along e_m (other components 0), else -1 */
    int links_inertia_diagonal;                    /**< 1 if every link's inertia in its joint frame (bodies 1..n, not the base) is diagonal (its products xy, xz, yz zero), else 0; the mass pass then forms F I F^T as F diag(I) F^T (0 is always correct) */

    /* the joint frames (derived by sbms_model_prepare): the kinematics runs in a frame
     * fixed in each body whose z axis is the axis of the body's joint to its child (the
     * last link: its own joint's), x along the common normal of that axis and the
     * parent's (Denavit-Hartenberg frames), so that a general axis costs two column
     * turns: F_j+1 = F_j Rz(q_j + theta_j) Rx(alpha_j), with F_j = R_j C_j the joint
     * frame of body j in the base frame. With every axis a coordinate axis, C_j = E,
     * theta_j = alpha_j = 0 and the joint frames are the body frames. */
    sbms_real frame_rot[SBMS_MAX_BODIES][9];       /**< C_i: joint frame of body i -> body frame, row-major (its third column: joint i's axis), (n+1 x 9) */
    sbms_real frame_inertia_diag[3][SBMS_MAX_BODIES];  /**< the diagonal (xx, yy, zz) of C_i^T I_i C_i, the inertia about the CoM in the joint frame (kg m^2), component-major (the mass pass's loop over the links) */
    sbms_real frame_inertia_factor[6][SBMS_MAX_BODIES];/**< the lower Cholesky factor L of C_i^T I_i C_i (= L L^T; l00 l10 l11 l20 l21 l22), component-major */
    sbms_real frame_a[3][SBMS_MAX_BODIES];         /**< C_i^T a_i (m), component-major (column i); column 0 zero, (3 x n+1) */
    sbms_real frame_b[3][SBMS_MAX_BODIES];         /**< C_i^T b_i (m), component-major, (3 x n+1) */
    sbms_real joint_frame_offset_rad[SBMS_MAX_DOF];/**< theta_j (rad) in [-pi, pi], (n) */
    sbms_real joint_frame_offset_cos[SBMS_MAX_DOF];/**< cos theta_j, (n) */
    sbms_real joint_frame_offset_sin[SBMS_MAX_DOF];/**< sin theta_j, (n) */
    sbms_real joint_frame_twist_cos[SBMS_MAX_DOF]; /**< cos alpha_j, (n); the last joint's alpha is 0 */
    sbms_real joint_frame_twist_sin[SBMS_MAX_DOF]; /**< sin alpha_j, (n) */
    int prepared;                                  /**< SBMS_MODEL_PREPARED once sbms_model_prepare succeeded; the core refuses other models (SBMS_E_ARG) */
} sbms_model_t;

/** The value of sbms_model_t.prepared set by sbms_model_prepare. */
#define SBMS_MODEL_PREPARED 0x5B3D

/** Which part of a model failed validation. */
typedef enum {
    SBMS_FIELD_NONE = 0,      /**< no defect */
    SBMS_FIELD_N,             /**< the number of links */
    SBMS_FIELD_MASS,          /**< body_mass[body] */
    SBMS_FIELD_INERTIA,       /**< body_inertia[body] */
    SBMS_FIELD_A,             /**< body_a[body] */
    SBMS_FIELD_B,             /**< body_b[body] */
    SBMS_FIELD_AXIS,          /**< joint_axis[joint] */
    SBMS_FIELD_LIMIT_Q,       /**< joint_q_min/max[joint] */
    SBMS_FIELD_LIMIT_QD,      /**< joint_qd_max[joint] */
    SBMS_FIELD_LIMIT_TAU      /**< joint_tau_max[joint] */
} sbms_model_field_t;

/** Why a model failed validation. */
typedef enum {
    SBMS_DEFECT_NONE = 0,
    SBMS_DEFECT_RANGE,        /**< n outside 1..SBMS_MAX_DOF */
    SBMS_DEFECT_NONFINITE,    /**< a NaN or infinite entry */
    SBMS_DEFECT_NONPOSITIVE,  /**< a mass or limit that must be > 0 is not */
    SBMS_DEFECT_ASYMMETRIC,   /**< an inertia that is not symmetric */
    SBMS_DEFECT_NOT_PD,       /**< an inertia that is not positive definite */
    SBMS_DEFECT_TRIANGLE,     /**< principal moments violate the triangle inequality */
    SBMS_DEFECT_ZERO_AXIS,    /**< a joint axis of (near) zero length */
    SBMS_DEFECT_ORDER,        /**< q_min >= q_max */
    SBMS_DEFECT_FLOAT_REACH   /**< float build: the reach from the base CoM beyond SBMS_MODEL_FLOAT_REACH_MAX_M */
} sbms_model_defect_t;

/**
 * The float build's validity bound (m): the reach of the system from the base CoM,
 * |base.b| + sum over the links of |a| + |b| (the last link's b, the end-effector point,
 * excluded), is at most this. Beyond it a float's 7 digits do not hold H*_q: the base's
 * share of the system inertia (m r^2 with r the reach) cancels in H*_q's Schur complement
 * and leaves too little of the links' own inertia, and H*_q stops being positive definite
 * at some q (measured: arm7 from a 65 m base lever, table1 from 250 m; 3x margin here).
 * The double build has no such bound (its 16 digits hold H*_q up to the 1 km bound of
 * every lever component, models/README.md).
 */
#define SBMS_MODEL_FLOAT_REACH_MAX_M 20.0

/** Where and why validation failed (all zero when it passed). */
typedef struct {
    sbms_model_field_t field;    /**< the field at fault */
    sbms_model_defect_t defect;  /**< the kind of defect */
    int index;                   /**< body index (mass, inertia, a, b) or joint index (axis, limits); -1 for n */
} sbms_model_issue_t;

/**
 * Validates a model and prepares it for use: normalizes the joint axes and sets
 * mass_total_kg, joint_axis_index, all_axes_coordinate, body_a_axis, body_b_axis,
 * links_inertia_diagonal, the joint frames (frame_rot, frame_inertia_diag/factor, frame_a, frame_b,
 * joint_frame_offset_rad/cos/sin, joint_frame_twist_cos/sin) and prepared. Call it again after
 * any change to the model.
 *
 * Checks n in 1..SBMS_MAX_DOF; every used entry finite; masses > 0; inertias symmetric
 * (to 1e-9 relative), positive definite and with principal moments obeying the triangle
 * inequality (to 1e-9 relative); axes of length > 1e-9; limits, where given, with
 * q_min < q_max and qd_max, tau_max > 0. Entries beyond n are ignored. The float build
 * (SBMS_REAL_FLOAT) also checks the reach against SBMS_MODEL_FLOAT_REACH_MAX_M and names the
 * longest lever (FIELD_B of the base or a link, or FIELD_A of a link) with
 * SBMS_DEFECT_FLOAT_REACH.
 *
 * @param[in,out] model  the model (axes rewritten as unit vectors on success)
 * @param[out]    issue  where validation failed; may be NULL
 * @return SBMS_OK; SBMS_E_ARG if model is NULL; SBMS_E_SIZE if n is out of range;
 *         SBMS_E_MODEL for any other defect (then *model is unchanged and *issue says where).
 * Cost: O(n), no allocation.
 */
sbms_status_t sbms_model_prepare(sbms_model_t *model, sbms_model_issue_t *issue);

/**
 * The preparation without the validation: normalizes the axes and sets every derived field
 * (sbms_model_prepare calls it once the model passed). For models that validation rejects
 * on purpose, as in analyses and tests of degenerate bodies (a zero inertia, point masses
 * on a line): the core then computes what their numbers give (SBMS_E_NOT_PD where a
 * factorization fails). A zero or non-finite axis gives non-finite frames.
 *
 * @param[in,out] model  the model
 * @return SBMS_OK; SBMS_E_ARG if model is NULL; SBMS_E_SIZE if n is out of range.
 * Cost: O(n), no allocation.
 */
sbms_status_t sbms_model_derive(sbms_model_t *model);

/** Returns a static name of a model field ("mass", "inertia", ...); never NULL. */
const char *sbms_model_field_str(sbms_model_field_t field);

/** Returns a static description of a defect ("not positive definite", ...); never NULL. */
const char *sbms_model_defect_str(sbms_model_defect_t defect);

#endif /* SBMS_MODEL_H */
