/*
 * model.c - validation and preparation of the const model.
 */
#include "sbms/model.h"
#include "sbms/la.h"
#include "real_math.h"
#include "vec3.h"

/* relative tolerance for symmetry and the triangle inequality: loose enough for the
 * rounding of a file's decimal numbers in either precision */
#ifdef SBMS_REAL_FLOAT
#define MODEL_REL_TOL SBMS_R(1e-5)
#else
#define MODEL_REL_TOL SBMS_R(1e-9)
#endif
#define MODEL_MIN_AXIS SBMS_R(1e-9)

static sbms_status_t fail(sbms_model_issue_t *issue, sbms_model_field_t field,
                          sbms_model_defect_t defect, int index)
{
    if (issue != 0) {
        issue->field = field;
        issue->defect = defect;
        issue->index = index;
    }
    return (field == SBMS_FIELD_N) ? SBMS_E_SIZE : SBMS_E_MODEL;
}

/* checks one inertia: finite, symmetric, positive definite, triangle inequality */
static sbms_model_defect_t check_inertia(const sbms_real I[9])
{
    sbms_real scale = SBMS_ZERO;
    sbms_real w[3];
    sbms_real V[9];
    int i, j;
    if (!sbms_la_all_finite(I, 9)) {
        return SBMS_DEFECT_NONFINITE;
    }
    for (i = 0; i < 9; ++i) {
        if (SBMS_FABS(I[i]) > scale) {
            scale = SBMS_FABS(I[i]);
        }
    }
    for (i = 0; i < 3; ++i) {
        for (j = i + 1; j < 3; ++j) {
            if (SBMS_FABS(I[3 * i + j] - I[3 * j + i]) > MODEL_REL_TOL * scale) {
                return SBMS_DEFECT_ASYMMETRIC;
            }
        }
    }
    if (sbms_la_sym_eig(w, V, 3, I, 3, 3) != SBMS_OK || !(w[0] > SBMS_ZERO)) {
        return SBMS_DEFECT_NOT_PD;
    }
    /* principal moments of a real body: the largest is at most the sum of the others */
    if (w[2] > (w[0] + w[1]) * (SBMS_ONE + MODEL_REL_TOL)) {
        return SBMS_DEFECT_TRIANGLE;
    }
    return SBMS_DEFECT_NONE;
}

/* m if v lies along the coordinate axis e_m (its other two components exactly zero; a
 * zero vector counts as along e_0), -1 if not */
static int coordinate_axis(const sbms_real v[3])
{
    if (v[1] == SBMS_ZERO && v[2] == SBMS_ZERO) {
        return 0;
    }
    if (v[0] == SBMS_ZERO && v[2] == SBMS_ZERO) {
        return 1;
    }
    if (v[0] == SBMS_ZERO && v[1] == SBMS_ZERO) {
        return 2;
    }
    return -1;
}

sbms_status_t sbms_model_prepare(sbms_model_t *model, sbms_model_issue_t *issue)
{
    sbms_real total = SBMS_ZERO;
    int links_diagonal = 1;
    int i, j;
    sbms_model_defect_t defect;

    if (issue != 0) {
        issue->field = SBMS_FIELD_NONE;
        issue->defect = SBMS_DEFECT_NONE;
        issue->index = 0;
    }
    if (model == 0) {
        return SBMS_E_ARG;
    }
    if (model->n < 1 || model->n > SBMS_MAX_DOF) {
        return fail(issue, SBMS_FIELD_N, SBMS_DEFECT_RANGE, -1);
    }

    /* bodies: mass, inertia, geometry */
    for (i = 0; i <= model->n; ++i) {
        if (!isfinite(model->body_mass[i])) {
            return fail(issue, SBMS_FIELD_MASS, SBMS_DEFECT_NONFINITE, i);
        }
        if (!(model->body_mass[i] > SBMS_ZERO)) {
            return fail(issue, SBMS_FIELD_MASS, SBMS_DEFECT_NONPOSITIVE, i);
        }
        defect = check_inertia(model->body_inertia[i]);
        if (defect != SBMS_DEFECT_NONE) {
            return fail(issue, SBMS_FIELD_INERTIA, defect, i);
        }
        if (i > 0 && !sbms_la_all_finite(model->body_a[i], 3)) {
            return fail(issue, SBMS_FIELD_A, SBMS_DEFECT_NONFINITE, i);
        }
        if (!sbms_la_all_finite(model->body_b[i], 3)) {
            return fail(issue, SBMS_FIELD_B, SBMS_DEFECT_NONFINITE, i);
        }
        total += model->body_mass[i];
        /* the upper off-diagonal entries, as the mass pass reads them (dyn.c) */
        if (i > 0 && !(model->body_inertia[i][1] == SBMS_ZERO && model->body_inertia[i][2] == SBMS_ZERO
                       && model->body_inertia[i][5] == SBMS_ZERO)) {
            links_diagonal = 0;
        }
    }

    /* joints: axis and limits */
    for (j = 0; j < model->n; ++j) {
        const sbms_real *k = model->joint_axis[j];
        if (!sbms_la_all_finite(k, 3)) {
            return fail(issue, SBMS_FIELD_AXIS, SBMS_DEFECT_NONFINITE, j);
        }
        if (!(SBMS_SQRT(v3_dot(k, k)) > MODEL_MIN_AXIS)) {
            return fail(issue, SBMS_FIELD_AXIS, SBMS_DEFECT_ZERO_AXIS, j);
        }
        if (model->joint_limited[j]) {
            if (!isfinite(model->joint_q_min_rad[j]) || !isfinite(model->joint_q_max_rad[j])) {
                return fail(issue, SBMS_FIELD_LIMIT_Q, SBMS_DEFECT_NONFINITE, j);
            }
            if (!(model->joint_q_min_rad[j] < model->joint_q_max_rad[j])) {
                return fail(issue, SBMS_FIELD_LIMIT_Q, SBMS_DEFECT_ORDER, j);
            }
            if (!isfinite(model->joint_qd_max_rad_s[j])) {
                return fail(issue, SBMS_FIELD_LIMIT_QD, SBMS_DEFECT_NONFINITE, j);
            }
            if (!(model->joint_qd_max_rad_s[j] > SBMS_ZERO)) {
                return fail(issue, SBMS_FIELD_LIMIT_QD, SBMS_DEFECT_NONPOSITIVE, j);
            }
            if (!isfinite(model->joint_tau_max_Nm[j])) {
                return fail(issue, SBMS_FIELD_LIMIT_TAU, SBMS_DEFECT_NONFINITE, j);
            }
            if (!(model->joint_tau_max_Nm[j] > SBMS_ZERO)) {
                return fail(issue, SBMS_FIELD_LIMIT_TAU, SBMS_DEFECT_NONPOSITIVE, j);
            }
        }
    }

#ifdef SBMS_REAL_FLOAT
    /* the float build's validity bound on the reach (model.h); the longest lever is named */
    {
        sbms_real reach = SBMS_SQRT(v3_dot(model->body_b[0], model->body_b[0]));
        sbms_real longest = reach;
        sbms_model_field_t lever_field = SBMS_FIELD_B;
        int lever_body = 0;
        for (i = 1; i <= model->n; ++i) {
            const sbms_real la = SBMS_SQRT(v3_dot(model->body_a[i], model->body_a[i]));
            const sbms_real lb = (i < model->n)
                                     ? SBMS_SQRT(v3_dot(model->body_b[i], model->body_b[i]))
                                     : SBMS_ZERO;
            reach += la + lb;
            if (la > longest) {
                longest = la;
                lever_field = SBMS_FIELD_A;
                lever_body = i;
            }
            if (lb > longest) {
                longest = lb;
                lever_field = SBMS_FIELD_B;
                lever_body = i;
            }
        }
        if (!(reach <= (sbms_real)SBMS_MODEL_FLOAT_REACH_MAX_M)) {
            return fail(issue, lever_field, SBMS_DEFECT_FLOAT_REACH, lever_body);
        }
    }
#endif

    /* all checks passed: only now modify the model */
    for (j = 0; j < model->n; ++j) {
        sbms_real *k = model->joint_axis[j];
        const sbms_real inv = SBMS_ONE / SBMS_SQRT(v3_dot(k, k));
        k[0] *= inv;
        k[1] *= inv;
        k[2] *= inv;
    }
    model->mass_total_kg = total;
    /* each axis and offset classified once, for the kinematics: along a coordinate axis
     * e_m (the other two components exactly zero, after normalization for an axis, so
     * that R v is v_m times column m of R bit for bit) or general */
    model->all_axes_coordinate = 1;
    for (j = 0; j < SBMS_MAX_DOF; ++j) {
        model->joint_axis_index[j] = (j < model->n) ? coordinate_axis(model->joint_axis[j]) : -1;
        if (j < model->n && model->joint_axis_index[j] < 0) {
            model->all_axes_coordinate = 0;
        }
    }
    for (j = 0; j < SBMS_MAX_BODIES; ++j) {
        model->body_a_axis[j] = (j <= model->n) ? coordinate_axis(model->body_a[j]) : -1;
        model->body_b_axis[j] = (j <= model->n) ? coordinate_axis(model->body_b[j]) : -1;
    }
    model->links_inertia_diagonal = links_diagonal;
    return SBMS_OK;
}

const char *sbms_model_field_str(sbms_model_field_t field)
{
    switch (field) {
    case SBMS_FIELD_NONE: return "none";
    case SBMS_FIELD_N: return "links";
    case SBMS_FIELD_MASS: return "mass";
    case SBMS_FIELD_INERTIA: return "inertia";
    case SBMS_FIELD_A: return "a";
    case SBMS_FIELD_B: return "b";
    case SBMS_FIELD_AXIS: return "axis";
    case SBMS_FIELD_LIMIT_Q: return "limits.q";
    case SBMS_FIELD_LIMIT_QD: return "limits.qd";
    case SBMS_FIELD_LIMIT_TAU: return "limits.tau";
    default: return "unknown";
    }
}

const char *sbms_model_defect_str(sbms_model_defect_t defect)
{
    switch (defect) {
    case SBMS_DEFECT_NONE: return "no defect";
    case SBMS_DEFECT_RANGE: return "number of links out of range (too many or none)";
    case SBMS_DEFECT_NONFINITE: return "not finite";
    case SBMS_DEFECT_NONPOSITIVE: return "must be positive (> 0)";
    case SBMS_DEFECT_ASYMMETRIC: return "not symmetric";
    case SBMS_DEFECT_NOT_PD: return "not positive definite";
    case SBMS_DEFECT_TRIANGLE: return "principal moments violate the triangle inequality";
    case SBMS_DEFECT_ZERO_AXIS: return "zero length";
    case SBMS_DEFECT_ORDER: return "min must be < max (order)";
    case SBMS_DEFECT_FLOAT_REACH:
        return "the reach from the base CoM (|base.b| + the links' |a| + |b|) exceeds the "
               "float build's 20 m (single precision: H*_q would not stay positive definite)";
    default: return "unknown defect";
    }
}
