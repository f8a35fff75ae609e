/*
 * controller_internal.h - private to the controller's sources (firmware/app/controller.c,
 * stream.c, goal.c, plan.c, supervisor.c, laws.c): the cycle's context, the supervisor's
 * table types and the functions the stages share. Not part of the API (controller.h);
 * tests may include it to read the supervisor's table.
 *
 * One cycle (sbms_controller_update, controller.c) runs its stages in order:
 *   acquire     controller.c  the states taken since the last cycle (stream.c takes them)
 *   supervise   supervisor.c  the rows of the table before the law (goal.c, plan.c act)
 *   law         laws.c        the reference of the mode and its law
 *   supervise   supervisor.c  the rows after the law (law failure, saturation)
 *   output      controller.c  the torque only if the law ran, then the final guard
 */
#ifndef SBMS_APP_CONTROLLER_INTERNAL_H
#define SBMS_APP_CONTROLLER_INTERNAL_H

#include <math.h>
#include <stddef.h>
#include <stdint.h>

#include "controller.h"
#include "sbms/la.h"

#define SBMS_CTL_ZERO ((sbms_real)0)

/* plan phases (sbms_controller_t.plan_phase) */
#define SBMS_CTL_PLAN_NONE 0
#define SBMS_CTL_PLAN_JOINT_TORQUE 1
#define SBMS_CTL_PLAN_JOINT_PATH 2
#define SBMS_CTL_PLAN_EE 3

/** What one cycle carries from stage to stage. */
typedef struct {
    int64_t now_us;       /**< time of the cycle (lockstep: the states' clock) */
    int fresh;            /**< 1 if a valid state was taken since the last cycle */
    unsigned flags;       /**< SBMS_FAULT_* of this cycle so far */
    unsigned danger;      /**< of those, the ones that force FAULT */
    int run_law;          /**< 1 if the law of the mode ran and its torque goes out */
    int law_failed;       /**< 1 if the law of the mode failed this cycle */
    unsigned saturated;   /**< the law's saturation bits */
    int plan_steps;       /**< prediction steps done this cycle */
} sbms_ctl_cycle_t;

/* ---- the supervisor's table (supervisor.c) -------------------------------------------- */

/** A row's mode set: the bit of each mode the row applies in. */
#define SBMS_SUP_M(mode) (1u << (unsigned)(mode))
#define SBMS_SUP_ANY (SBMS_SUP_M(SBMS_CONTROLLER_IDLE) | SBMS_SUP_M(SBMS_CONTROLLER_TRACKING) \
                      | SBMS_SUP_M(SBMS_CONTROLLER_HOLD) | SBMS_SUP_M(SBMS_CONTROLLER_FAULT))
/** A row's `to` when it changes no mode. */
#define SBMS_SUP_STAY (-1)
/** The number of modes (SBMS_CONTROLLER_IDLE .. SBMS_CONTROLLER_FAULT). */
#define SBMS_SUP_NMODES 4

/** Where in the cycle a row is evaluated. */
typedef enum {
    SBMS_SUP_BEFORE_LAW = 0,   /**< stage 2: before the law runs */
    SBMS_SUP_AFTER_LAW = 1     /**< after the law: its failure, its saturation */
} sbms_sup_stage_t;

/** A row's condition (supervisor.c, c_*): 1 if it holds in this cycle (reads only).
 *  Named, not pointed to: the controller makes no indirect call (as the core). */
typedef enum {
    SBMS_SUP_C_DANGER = 0,        /**< a condition of this cycle forces FAULT */
    SBMS_SUP_C_FRESH_VALID,       /**< a fresh valid state and no danger */
    SBMS_SUP_C_GOAL_QUEUED,       /**< a goal queued and a valid state to plan it from (or FAULT) */
    SBMS_SUP_C_PLANNING,          /**< a plan in progress */
    SBMS_SUP_C_IDLE_HOLD_UNSET,   /**< idle_hold and no set point yet */
    SBMS_SUP_C_BEYOND_LIMITS,     /**< a joint beyond its limit by more than the abort margin */
    SBMS_SUP_C_MOTION_DONE,       /**< the motion has ended (a line: t >= duration + settle) */
    SBMS_SUP_C_TASK_ACTIVE,       /**< the task law is on */
    SBMS_SUP_C_BRAKING,           /**< an abort is braking */
    SBMS_SUP_C_LAW_FAILED,        /**< the law of the mode failed */
    SBMS_SUP_C_ALWAYS,            /**< every cycle (the action decides) */
    SBMS_SUP_C_COUNT
} sbms_sup_cond_t;

/** A row's action (supervisor.c, a_*): 1 if the transition is taken (the mode becomes the
 *  row's `to`), 0 if a guard inside the action holds it back (e.g. not yet recover_count
 *  states). */
typedef enum {
    SBMS_SUP_A_FAULT = 0,         /**< FAULT's entry (braking off) */
    SBMS_SUP_A_RECOVER,           /**< count good states; at recover_count HOLD at the measured q */
    SBMS_SUP_A_PLAN_START,        /**< plan the queued goal */
    SBMS_SUP_A_PLAN_ABANDON,      /**< drop the plan (in-fault) */
    SBMS_SUP_A_PLAN,              /**< plan steps, then the verdict: 1 if accepted */
    SBMS_SUP_A_HOLD_HERE,         /**< the set point at the measured q */
    SBMS_SUP_A_ABORT,             /**< a controlled stop */
    SBMS_SUP_A_TASK_OFF,          /**< the task law off */
    SBMS_SUP_A_HOLD_END,          /**< the set point at the motion's end */
    SBMS_SUP_A_BRAKE,             /**< the set point follows q until the arm stopped */
    SBMS_SUP_A_LAW_FAULT,         /**< FAULT's entry after a law failure */
    SBMS_SUP_A_SATURATION,        /**< count saturated cycles; at the limit abort */
    SBMS_SUP_A_COUNT
} sbms_sup_action_t;

/** What a mode commands (laws.c, sbms_law_reference). */
typedef enum {
    SBMS_LAW_REF_IDLE = 0,        /**< passive (the measured q), or idle_hold's set point with the law */
    SBMS_LAW_REF_MOTION,          /**< the planned motion: the quintic, or the task law's line */
    SBMS_LAW_REF_SET_POINT,       /**< regulation at q_hold */
    SBMS_LAW_REF_PASSIVE,         /**< zero torque, the reference at the measured q */
    SBMS_LAW_REF_COUNT
} sbms_law_ref_t;

/** One row of the supervisor: in a mode of `from`, at its stage, when `cond` holds, do
 *  `action`; if it returns 1 and `to` is a mode, the mode becomes `to`. */
typedef struct {
    unsigned from;             /**< SBMS_SUP_M bits of the modes it applies in */
    sbms_sup_stage_t stage;    /**< before or after the law */
    sbms_sup_cond_t cond;      /**< the condition (event and guard) */
    sbms_sup_action_t action;  /**< what is done; 1: the transition is taken */
    int to;                    /**< the mode after, or SBMS_SUP_STAY */
    const char *name;          /**< short name (the mode table's "left when") */
    const char *event;         /**< the condition in words (firmware/app/README.md's mode table) */
} sbms_sup_row_t;

/** What a mode commands (the law stage) and how it is documented. */
typedef struct {
    sbms_controller_mode_t mode;
    sbms_law_ref_t reference;  /**< what it commands (its reference and law) */
    const char *torque;        /**< what it commands, in words (the mode table's "torque") */
    const char *initial;       /**< "entered when" before the rows ("start" for IDLE), or NULL */
} sbms_sup_mode_t;

/** The rows, in the order they are evaluated; *nrows their number. */
const sbms_sup_row_t *sbms_sup_rows(int *nrows);
/** The modes, indexed by their value; *nmodes their number. */
const sbms_sup_mode_t *sbms_sup_modes(int *nmodes);
/** What the current mode commands (its row in the modes' table; an unknown mode: FAULT's). */
sbms_law_ref_t sbms_sup_reference(const sbms_controller_t *self);
/** The number of rows of stage SBMS_SUP_BEFORE_LAW: they come first. */
int sbms_sup_rows_before_law(void);
/** Evaluates the rows of one stage in order. Returns SBMS_OK. */
sbms_status_t sbms_sup_run(sbms_controller_t *self, sbms_ctl_cycle_t *cy, sbms_sup_stage_t stage);
/** FAULT's entry: counted once per entry, progress towards recovery dropped (the caller
 *  or the table sets the mode). Returns 1. */
int sbms_sup_fault_entry(sbms_controller_t *self);
/** An abort's entry into HOLD: a controlled stop (the set point follows q). Returns 1. */
int sbms_sup_abort_entry(sbms_controller_t *self);

/* ---- the state stream (stream.c) ------------------------------------------------------ */
sbms_controller_state_result_t sbms_ctl_take_state(sbms_controller_t *self, const sbms_controller_meas_t *meas);

/* ---- goal admission (goal.c) ---------------------------------------------------------- */
void sbms_ctl_set_verdict(sbms_controller_t *self, int64_t seq, sbms_controller_goal_status_t status, int joint);
void sbms_ctl_reject_goal(sbms_controller_t *self, int64_t seq, sbms_controller_goal_status_t status, int joint);

/* ---- planning (plan.c) ---------------------------------------------------------------- */
/** Starts planning the queued goal (either kind): replaces any plan in progress. */
void sbms_plan_start_queued(sbms_controller_t *self);
/** Ends a plan with a rejection (the current motion goes on). */
void sbms_plan_reject(sbms_controller_t *self, sbms_controller_goal_status_t why, int joint);
/** At most plan_steps_per_cycle steps of the plan in progress. Returns the steps done. */
int sbms_plan_steps(sbms_controller_t *self);
/** 1 if the plan in progress has its whole prediction. */
int sbms_plan_complete(const sbms_controller_t *self);
/** The verdict on a complete plan, or its restart; 1 if the goal was accepted (its motion
 *  starts at now_us: the caller enters TRACKING). */
int sbms_plan_conclude(sbms_controller_t *self, int64_t now_us);

/* ---- the laws and the output (laws.c) ------------------------------------------------- */
/** Runs the law of the mode (after its reference); sets cy->run_law, cy->law_failed. */
void sbms_law_run(sbms_controller_t *self, sbms_ctl_cycle_t *cy, sbms_controller_output_t *out);
/** Regulation at a fixed q: the reference of HOLD. */
void sbms_law_set_point(const sbms_real *q_set, int n, sbms_controller_output_t *out);

/* ---- small helpers, inline in every stage --------------------------------------------- */

/* 1 if every one of the n values is within [-bound, bound] (NaN is not) */
static inline int sbms_ctl_all_within(const sbms_real *x, int n, sbms_real bound)
{
    int j;
    for (j = 0; j < n; ++j) {
        if (!(x[j] >= -bound && x[j] <= bound)) {
            return 0;
        }
    }
    return 1;
}

/* a - b without signed overflow: saturates at the int64 range */
static inline int64_t sbms_ctl_sub_sat(int64_t a, int64_t b)
{
    if (b < 0 && a > INT64_MAX + b) {
        return INT64_MAX;
    }
    if (b > 0 && a < INT64_MIN + b) {
        return INT64_MIN;
    }
    return a - b;
}

static inline void sbms_ctl_vec_copy(sbms_real *dst, const sbms_real *src, int n)
{
    int j;
    for (j = 0; j < n; ++j) {
        dst[j] = src[j];
    }
}

static inline void sbms_ctl_vec_zero(sbms_real *dst, int n)
{
    int j;
    for (j = 0; j < n; ++j) {
        dst[j] = SBMS_CTL_ZERO;
    }
}

static inline sbms_real sbms_ctl_norm3(const sbms_real v[3])
{
    return (sbms_real)sqrt((double)(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]));
}

/* the trajectory time of a cycle (s) */
static inline sbms_real sbms_ctl_traj_time_s(const sbms_controller_t *self, int64_t now_us)
{
    return (sbms_real)((double)sbms_ctl_sub_sat(now_us, self->traj_t0_us) * 1e-6);
}

/* is q a unit quaternion from outside, within SBMS_CONTROLLER_QUAT_NORM_TOL? Finite, every
 * |q_k| <= 2 (checked before any square, so that no product can overflow), then
 * |norm - 1| within the tolerance */
static inline int sbms_ctl_quat_in_range(const sbms_real q[4])
{
    sbms_real nn;
    if (!sbms_la_all_finite(q, 4) || !sbms_ctl_all_within(q, 4, (sbms_real)2)) {
        return 0;
    }
    nn = (sbms_real)sqrt((double)(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]));
    return fabs((double)nn - 1.0) <= SBMS_CONTROLLER_QUAT_NORM_TOL;
}

#endif /* SBMS_APP_CONTROLLER_INTERNAL_H */
