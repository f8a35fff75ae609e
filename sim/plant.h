/**
 * @file plant.h
 * @brief The simulated plant: the full free-floating base + n-joint serial arm, with no
 *        external force or torque, integrated in time.
 *
 * The dynamics are Featherstone's articulated-body algorithm with a floating base (Rigid
 * Body Dynamics Algorithms, sec. 9.3; here in base-frame coordinates), computed from the
 * model parameters alone, with the plant's own kinematics and spatial algebra (spatial.h).
 * Nothing of the core's reduced model (H*_q, c*) is used, so the plant is an independent
 * check of the controller's model, and it may be given a different model than the
 * controller (model mismatch).
 *
 * State (all SI): base CoM position p_I_b (inertial frame), attitude quat_I_b (w, x, y, z;
 * base -> inertial), base twist [v_b; w_b] (base frame: velocity of the base CoM, angular
 * velocity), joint angles q and rates qd, and the work done by the joint torques. The base
 * quasi-acceleration is the time derivative of the base-frame twist components.
 *
 * Conventions (docs/design.md#2-conventions, model.h): body 0 is the base, joint j connects body j
 * to body j+1; body frames at the CoMs, parallel to the base frame at q = 0;
 * R_{j+1} = R_j Rot(k_j, q_j), p_j = r_j + R_j b_j, r_{j+1} = p_j + R_{j+1} a_{j+1}.
 * Public twists and momenta are [linear; angular].
 *
 * The plant works in double precision whatever sbms_real is. Nothing here allocates; a
 * step is O(n) with a bounded stack; the plant struct is caller-owned.
 */
#ifndef SBMS_SIM_PLANT_H
#define SBMS_SIM_PLANT_H

#include "sbms/model.h"
#include "sbms/status.h"

#include "spatial.h"

/** Length of the plant's flat state vector for n joints: p(3) quat(4) v(3) w(3) work(1) q(n) qd(n). */
#define SBMS_PLANT_NY(n) (14 + 2 * (n))
/** Largest flat state vector. */
#define SBMS_PLANT_NY_MAX SBMS_PLANT_NY(SBMS_MAX_DOF)

/** Time integrators of the plant. */
typedef enum {
    SBMS_PLANT_RK4 = 0,          /**< classical fixed-step Runge-Kutta, 4th order (default) */
    SBMS_PLANT_SEMI_EULER = 1,   /**< semi-implicit (symplectic) Euler: velocities first, then positions with the new velocities */
    SBMS_PLANT_EULER = 2         /**< explicit Euler (for comparison only) */
} sbms_plant_integrator_t;

/** Plant flags (bit set), describing the last call of sbms_plant_step. */
enum {
    SBMS_PLANT_FLAG_TAU_REJECTED = 1 << 0,  /**< tau was not finite: step refused, state untouched */
    SBMS_PLANT_FLAG_DIVERGED = 1 << 1       /**< the step produced a non-finite state: step undone */
};

/** Plant configuration. */
typedef struct {
    double dt_s;                         /**< integration step (s), > 0 */
    sbms_plant_integrator_t integrator;  /**< time integrator */
} sbms_plant_config_t;

/** The physical state of the plant (structured view of the flat state vector). */
typedef struct {
    double p_I_b[3];                 /**< base CoM position, inertial frame (m) */
    double quat_I_b[4];              /**< base attitude, base -> inertial, (w, x, y, z), unit */
    double v_b[3];                   /**< base CoM velocity, base frame (m/s) */
    double w_b[3];                   /**< base angular velocity, base frame (rad/s) */
    double q[SBMS_MAX_DOF];          /**< joint angles (rad), (n) */
    double qd[SBMS_MAX_DOF];         /**< joint rates (rad/s), (n) */
    double work_J;                   /**< work done by the joint torques since the start (J) */
} sbms_plant_state_t;

/** Constant parameters of the plant, derived once from an sbms_model_t by sbms_plant_init. */
typedef struct {
    int n;                                    /**< number of joints = links */
    double body_mass_kg[SBMS_MAX_BODIES];     /**< mass of each body (kg), (n+1) */
    double body_inertia[SBMS_MAX_BODIES][9];  /**< rotational inertia about the CoM, body frame (kg m^2), (n+1 x 9) */
    double body_spatial[SBMS_MAX_BODIES][36]; /**< spatial inertia at the CoM, body frame, [ang; lin] order, (n+1 x 36) */
    double body_a[SBMS_MAX_BODIES][3];        /**< a_i: joint i -> CoM i, body-i frame (m), (n+1 x 3) */
    double body_b[SBMS_MAX_BODIES][3];        /**< b_i: CoM i -> joint i+1 / end effector, body-i frame (m), (n+1 x 3) */
    double joint_axis[SBMS_MAX_DOF][3];       /**< unit axis k_j, body-j (= body-j+1) frame, (n x 3) */
    double joint_S[SBMS_MAX_DOF][6];          /**< motion subspace of joint j in body j+1 at its CoM: [k; k x a_{j+1}], (n x 6) */
    double mass_total_kg;                     /**< total mass (kg) */
    int joint_axis_index[SBMS_MAX_DOF];       /**< m when joint j's axis is +-e_m (a coordinate axis), else -1 */
    int body_inertia_diagonal[SBMS_MAX_BODIES]; /**< 1 when body i's inertia is diagonal in its frame */
    int body_a_index[SBMS_MAX_BODIES];        /**< m when a_i lies along e_m (or is zero: 0), else -1 */
    int body_b_index[SBMS_MAX_BODIES];        /**< m when b_i lies along e_m (or is zero: 0), else -1 */
} sbms_plant_params_t;

/** Intermediates of the articulated-body algorithm and its outputs (sbms_plant_aba).
 *  Every spatial quantity is in base-frame coordinates with the base CoM as reference point,
 *  [angular; linear] (the base frame taken as inertial at the instant of evaluation). */
typedef struct {
    double S[SBMS_MAX_BODIES][6];         /**< motion subspace [z; p x z] of joint i-1 (S[0] unused) */
    double v[SBMS_MAX_BODIES][6];         /**< spatial velocity of body i, [w; v] */
    double c[SBMS_MAX_BODIES][6];         /**< velocity-product acceleration v_i x S_i qd_i */
    double IA[SBMS_MAX_BODIES][36];       /**< articulated-body inertia */
    double pA[SBMS_MAX_BODIES][6];        /**< articulated-body bias force */
    double U[SBMS_MAX_BODIES][6];         /**< U_i = I^A_i S_i */
    double D[SBMS_MAX_BODIES];            /**< D_i = S_i^T U_i */
    double u[SBMS_MAX_BODIES];            /**< u_i = tau_i - S_i^T p^A_i */
    double a[SBMS_MAX_BODIES][6];         /**< spatial acceleration of body i */
    double L0[36];                        /**< Cholesky factor of I^A_0 */
    /* outputs */
    double base_accel[6];                 /**< [dv_b/dt (m/s^2); dw_b/dt (rad/s^2)], base frame */
    double qdd[SBMS_MAX_DOF];             /**< joint accelerations (rad/s^2), (n) */
} sbms_plant_aba_t;

/** Diagnostics of one plant state (sbms_plant_diagnose). */
typedef struct {
    double momentum_I[6];          /**< total [linear (N s); angular about the inertial origin (N m s)], inertial frame */
    double energy_J;               /**< total kinetic energy T (J) */
    double work_J;                 /**< work of the joint torques since the start W (J) */
    double body_lin_max;           /**< largest linear momentum |m_i rdot_i| a single body carries (N s) */
    double body_ang_max;           /**< largest angular momentum a single body carries about the inertial origin (N m s) */
} sbms_plant_diag_t;

/** The plant: parameters, configuration, state and counters. Caller-owned, no heap. */
typedef struct {
    sbms_plant_params_t params;    /**< constant model data */
    sbms_plant_config_t config;    /**< integrator and step */
    double y[SBMS_PLANT_NY_MAX];   /**< flat state vector: p(3) quat(4) v(3) w(3) work(1) q(n) qd(n) */
    long long steps;               /**< steps taken since the last sbms_plant_set_state */
    unsigned flags;                /**< SBMS_PLANT_FLAG_* of the last sbms_plant_step call */
    long long tau_rejected;        /**< steps refused for a non-finite tau (monotonic) */
    long long diverged;            /**< steps undone for a non-finite result (monotonic) */
    sbms_plant_aba_t aba;          /**< scratch of the last dynamics evaluation */
} sbms_plant_t;

/**
 * Initializes a plant from a model: derives the parameters, sets the configuration and a
 * state at rest (q = 0, identity attitude, origin) with zero work.
 *
 * The model need not be the controller's. Axes are normalized here (a prepared model has
 * them unit already).
 * @param[out] plant   the plant
 * @param[in]  model   a model (normally passed through sbms_model_prepare)
 * @param[in]  config  step and integrator; NULL for dt = 1e-3 s, RK4
 * @return SBMS_OK; SBMS_E_ARG for a NULL plant/model, a non-positive or non-finite dt or an
 *         unknown integrator; SBMS_E_SIZE if model->n is outside 1..SBMS_MAX_DOF;
 *         SBMS_E_MODEL if a used entry is not finite, a mass is not positive, an inertia is
 *         not positive definite or an axis is (near) zero.
 * Cost: O(n), no allocation.
 */
sbms_status_t sbms_plant_init(sbms_plant_t *plant, const sbms_model_t *model,
                              const sbms_plant_config_t *config);

/** Fills a state at rest: q = qd = 0, p = 0, identity attitude, zero twist and work. */
void sbms_plant_state_rest(sbms_plant_state_t *state);

/**
 * Sets the plant state (any q, qd, base pose and twist, hence any momentum) and resets the
 * step counter; the quaternion is normalized.
 * @return SBMS_OK; SBMS_E_ARG for NULL or a zero quaternion; SBMS_E_NONFINITE if an entry
 *         is not finite (the plant is then unchanged).
 * Cost: O(n).
 */
sbms_status_t sbms_plant_set_state(sbms_plant_t *plant, const sbms_plant_state_t *state);

/** Copies the current plant state out. Cost: O(n). */
void sbms_plant_get_state(const sbms_plant_t *plant, sbms_plant_state_t *state);

/** Returns the simulated time steps * dt (s). */
double sbms_plant_time_s(const sbms_plant_t *plant);

/**
 * Base twist [v_b; w_b] (base frame) for which the total momentum is zero at joint
 * angles q and rates qd (from the composite inertia of the whole system about the base).
 * @return SBMS_OK; SBMS_E_ARG for NULL; SBMS_E_NONFINITE for non-finite q, qd;
 *         SBMS_E_NOT_PD if the composite inertia is not positive definite.
 * Cost: O(n), no allocation.
 */
sbms_status_t sbms_plant_zero_momentum_twist(const sbms_plant_params_t *params,
                                             const double q[], const double qd[],
                                             double base_twist[6]);

/**
 * Forward dynamics by the floating-base articulated-body algorithm: base quasi-
 * acceleration and joint accelerations for a state and joint torques, with no external
 * force. Results in aba->base_accel ([linear; angular], base frame) and aba->qdd.
 *
 * @param[in]  params      plant parameters
 * @param[in]  q, qd       joint angles (rad) and rates (rad/s), (n)
 * @param[in]  base_twist  [v_b (m/s); w_b (rad/s)], base frame
 * @param[in]  tau         joint torques (N m), (n)
 * @param[out] aba         intermediates and outputs
 * @return SBMS_OK; SBMS_E_ARG for NULL; SBMS_E_NONFINITE if an input is not finite;
 *         SBMS_E_NOT_PD if an articulated inertia lost positive definiteness (bad model).
 * Cost: O(n), about 900 flops per joint, no allocation.
 */
sbms_status_t sbms_plant_aba(const sbms_plant_params_t *params, const double q[],
                             const double qd[], const double base_twist[6],
                             const double tau[], sbms_plant_aba_t *aba);

/**
 * Advances the plant by one step dt with the joint torques held constant over the step
 * (zero-order hold); the work of tau is integrated with the state; the quaternion is
 * renormalized after the step.
 *
 * @param[in] tau  joint torques (N m), (n)
 * @return SBMS_OK; SBMS_E_ARG for NULL; SBMS_E_NONFINITE if tau is not finite (flag
 *         SBMS_PLANT_FLAG_TAU_REJECTED, counter tau_rejected, state untouched) or if the
 *         step gave a non-finite state (flag SBMS_PLANT_FLAG_DIVERGED, counter diverged,
 *         state restored); a status of sbms_plant_aba.
 * Cost: O(n): four dynamics evaluations for RK4, one for the Euler methods; no allocation.
 */
sbms_status_t sbms_plant_step(sbms_plant_t *plant, const double tau[]);

/**
 * Counts one step of simulated time (dt) with the state unchanged: for a caller that
 * could not integrate a step (sbms_plant_step failed and restored the state) but keeps
 * its clock going. The work does not change. Cost: O(1).
 */
void sbms_plant_hold_step(sbms_plant_t *plant);

/**
 * Attaches a payload rigidly to the last link at its end-effector point (payload capture):
 * a mass mass_kg with its own rotational inertia inertia[9] about its centre (last-link
 * frame, row-major), centred on the end-effector point. The last link's mass, CoM (a_n and
 * b_n move so that the body frame stays at the combined CoM and the end-effector point stays
 * where it was), inertia (parallel axis) and joint n's motion subspace are updated; the
 * state (q, qd, base pose and twist) is kept as it is, so the payload is taken to move with
 * the end effector at once: the system's momentum and energy change at this instant (a
 * capture is an inelastic impact with something outside the system).
 * @return SBMS_OK; SBMS_E_ARG for NULL arguments, a mass not in [0, 1e6] kg or a non-finite
 *         inertia; SBMS_E_NOT_PD if the combined inertia is not positive definite (the
 *         plant is then unchanged). O(1), no allocation.
 */
sbms_status_t sbms_plant_add_tip_mass(sbms_plant_t *plant, double mass_kg, const double inertia[9]);

/**
 * Attaches a payload rigidly to the last link with its centre at an offset from the
 * end-effector point (payload capture with a CoM offset): a mass mass_kg centred at
 * com_m[3] from the end-effector point (last-link frame, m), with its own rotational
 * inertia inertia[9] about its centre (last-link frame, row-major). As
 * sbms_plant_add_tip_mass (which is this with com_m = 0): the last link's mass, CoM (a_n
 * += c, b_n -= c with c = mp (b_n + com) / (m_n + mp), so the joint and the end-effector
 * point stay where they were), inertia about the new CoM (parallel axis for the link and
 * the payload) and joint n's motion subspace are updated; the state is kept as it is.
 * @return SBMS_OK; SBMS_E_ARG for NULL arguments, a mass not in [0, 1e6] kg, a non-finite
 *         inertia or an offset component not finite or beyond 1e3 m; SBMS_E_NOT_PD if the
 *         combined inertia is not positive definite (the plant is then unchanged).
 *         O(1), no allocation.
 */
sbms_status_t sbms_plant_add_payload(sbms_plant_t *plant, double mass_kg, const double com_m[3],
                                    const double inertia[9]);

/**
 * Momentum (inertial frame, angular about the inertial origin), kinetic energy and work
 * of the current plant state.
 * @return SBMS_OK; SBMS_E_ARG for NULL.
 * Cost: O(n), no allocation.
 */
sbms_status_t sbms_plant_diagnose(const sbms_plant_t *plant, sbms_plant_diag_t *diag);

/** Returns a static name of an integrator ("rk4", "semi-euler", "euler"; "?" if unknown). */
const char *sbms_plant_integrator_str(sbms_plant_integrator_t integrator);

#endif /* SBMS_SIM_PLANT_H */
