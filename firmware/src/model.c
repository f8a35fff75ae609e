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

/* v scaled to unit length (|v| > 0) */
static void unit(sbms_real v[3])
{
    const sbms_real inv = SBMS_ONE / SBMS_SQRT(v3_dot(v, v));
    v[0] *= inv;
    v[1] *= inv;
    v[2] *= inv;
}

/* x less its component along the unit z, scaled to unit length (x not along z) */
static void unit_normal_to(sbms_real x[3], const sbms_real z[3])
{
    const sbms_real d = v3_dot(x, z);
    x[0] -= d * z[0];
    x[1] -= d * z[1];
    x[2] -= d * z[2];
    unit(x);
}

/* C = [x y z] (columns, row-major) with y = z x x */
static void frame_from(sbms_real C[9], const sbms_real x[3], const sbms_real z[3])
{
    sbms_real y[3];
    int r;
    v3_cross(y, z, x);
    for (r = 0; r < 3; ++r) {
        C[3 * r] = x[r];
        C[3 * r + 1] = y[r];
        C[3 * r + 2] = z[r];
    }
}

static void copy_real(sbms_real *dst, const sbms_real *src, int count)
{
    int i;
    for (i = 0; i < count; ++i) {
        dst[i] = src[i];
    }
}

/* sqrt(d) for d > 0, else 0, and 1/l for l > 0, else 0: a Cholesky pivot of an inertia
 * validated positive definite is positive unless rounded to zero or below (a principal
 * moment 1e-16 of the others), which gives a zero column rather than a NaN; the compare
 * as a factor, not a branch */
static sbms_real pivot_sqrt(sbms_real d)
{
    return SBMS_SQRT(d * (sbms_real)(d > SBMS_ZERO));
}

static sbms_real pivot_inverse(sbms_real l)
{
    const int ok = l > SBMS_ZERO;
    return (sbms_real)ok / (l + (sbms_real)(!ok));
}

/* the diagonal and the lower Cholesky factor of a body's inertia in its joint frame, into
 * column i */
static void inertia_terms(sbms_model_t *model, int i, const sbms_real I[9])
{
    sbms_real l00, l10, l11, l20, l21, l22;
    model->frame_inertia_diag[0][i] = I[0];
    model->frame_inertia_diag[1][i] = I[4];
    model->frame_inertia_diag[2][i] = I[8];
    l00 = pivot_sqrt(I[0]);
    l10 = I[3] * pivot_inverse(l00);
    l20 = I[6] * pivot_inverse(l00);
    l11 = pivot_sqrt(I[4] - l10 * l10);
    l21 = (I[7] - l20 * l10) * pivot_inverse(l11);
    l22 = pivot_sqrt(I[8] - l20 * l20 - l21 * l21);
    model->frame_inertia_factor[0][i] = l00;
    model->frame_inertia_factor[1][i] = l10;
    model->frame_inertia_factor[2][i] = l11;
    model->frame_inertia_factor[3][i] = l20;
    model->frame_inertia_factor[4][i] = l21;
    model->frame_inertia_factor[5][i] = l22;
}

/* C^T v into column i of the component-major out */
static void to_frame(sbms_real (*out)[SBMS_MAX_BODIES], int i, const sbms_real C[9], const sbms_real v[3])
{
    sbms_real w[3];
    m3t_vec(w, C, v);
    out[0][i] = w[0];
    out[1][i] = w[1];
    out[2][i] = w[2];
}

/* C^T I C */
static void inertia_to_frame(sbms_real out[9], const sbms_real C[9], const sbms_real I[9])
{
    sbms_real IC[9];
    int i, j;
    m3_mul(IC, I, C);
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            out[3 * i + j] = C[i] * IC[j] + C[3 + i] * IC[3 + j] + C[6 + i] * IC[6 + j];
        }
    }
}

/*
 * The joint frames of a model with a general axis (model.h): at q = 0 every body frame is
 * the base frame, so the axes k_j are in one frame. C_j = [x_j y_j k_j] with x_j along
 * k_j-1 x k_j, made normal to k_j once more (so that x_j . k_j-1 is a rounding error
 * whatever the angle between the axes: the cross product's direction errs by eps/sin, in
 * the plane where k_j-1 has the component sin), x_j-1's part normal to k_j for (numerically)
 * parallel axes, and for the first joint the coordinate axis least along k_0. The last
 * link keeps its joint's frame. Then C_j^T C_j+1 = Rz(theta_j) Rx(alpha_j) to rounding.
 */
static void joint_frames(sbms_model_t *model)
{
    const int n = model->n;
    sbms_real x[3];
    int j, i, m;
    for (j = 0; j < n; ++j) {
        const sbms_real *z = model->joint_axis[j];
        if (j == 0) {
            m = 0;
            for (i = 1; i < 3; ++i) {
                if (SBMS_FABS(z[i]) < SBMS_FABS(z[m])) {
                    m = i;
                }
            }
            x[0] = x[1] = x[2] = SBMS_ZERO;
            x[m] = SBMS_ONE;
        } else {
            sbms_real c[3];
            v3_cross(c, model->joint_axis[j - 1], z);
            if (v3_dot(c, c) > SBMS_R(1e-30)) {
                x[0] = c[0];
                x[1] = c[1];
                x[2] = c[2];
                unit(x);
            }
        }
        unit_normal_to(x, z);
        frame_from(model->frame_rot[j], x, z);
    }
    copy_real(model->frame_rot[n], model->frame_rot[n - 1], 9);
    for (j = 0; j < n; ++j) {
        /* D = C_j^T C_j+1: theta from its first column (cos, sin, 0), alpha from its last
         * row (0, sin, cos) */
        const sbms_real *A = model->frame_rot[j], *B = model->frame_rot[j + 1];
        const sbms_real d00 = A[0] * B[0] + A[3] * B[3] + A[6] * B[6];
        const sbms_real d10 = A[1] * B[0] + A[4] * B[3] + A[7] * B[6];
        const sbms_real d21 = A[2] * B[1] + A[5] * B[4] + A[8] * B[7];
        const sbms_real d22 = A[2] * B[2] + A[5] * B[5] + A[8] * B[8];
        const sbms_real alpha = SBMS_ATAN2(d21, d22), theta = SBMS_ATAN2(d10, d00);
        model->joint_frame_offset_rad[j] = theta;
        model->joint_frame_offset_cos[j] = SBMS_COS(theta);
        model->joint_frame_offset_sin[j] = SBMS_SIN(theta);
        model->joint_frame_twist_cos[j] = (j == n - 1) ? SBMS_ONE : SBMS_COS(alpha);
        model->joint_frame_twist_sin[j] = (j == n - 1) ? SBMS_ZERO : SBMS_SIN(alpha);
    }
}

/* the joint frames of a model whose axes are all coordinate axes: the body frames */
static void body_frames(sbms_model_t *model)
{
    int j, i;
    for (j = 0; j <= model->n; ++j) {
        for (i = 0; i < 9; ++i) {
            model->frame_rot[j][i] = (i % 4 == 0) ? SBMS_ONE : SBMS_ZERO;
        }
    }
    for (j = 0; j < model->n; ++j) {
        model->joint_frame_offset_rad[j] = SBMS_ZERO;
        model->joint_frame_offset_cos[j] = SBMS_ONE;
        model->joint_frame_offset_sin[j] = SBMS_ZERO;
        model->joint_frame_twist_cos[j] = SBMS_ONE;
        model->joint_frame_twist_sin[j] = SBMS_ZERO;
    }
}

sbms_status_t sbms_model_prepare(sbms_model_t *model, sbms_model_issue_t *issue)
{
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
    return sbms_model_derive(model);
}

sbms_status_t sbms_model_derive(sbms_model_t *model)
{
    sbms_real total = SBMS_ZERO;
    int links_diagonal = 1;
    int i, j;
    if (model == 0) {
        return SBMS_E_ARG;
    }
    if (model->n < 1 || model->n > SBMS_MAX_DOF) {
        return SBMS_E_SIZE;
    }
    for (i = 0; i <= model->n; ++i) {
        total += model->body_mass[i];
    }
    for (j = 0; j < model->n; ++j) {
        unit(model->joint_axis[j]);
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
    /* the joint frames, and every body's constants in its own */
    if (model->all_axes_coordinate) {
        body_frames(model);
    } else {
        joint_frames(model);
    }
    for (i = 0; i <= model->n; ++i) {
        const sbms_real *C = model->frame_rot[i];
        sbms_real I[9];                 /* the inertia in the joint frame */
        if (model->all_axes_coordinate) {
            int k;
            for (k = 0; k < 3; ++k) {
                model->frame_a[k][i] = model->body_a[i][k];
                model->frame_b[k][i] = model->body_b[i][k];
            }
            copy_real(I, model->body_inertia[i], 9);
        } else {
            to_frame(model->frame_a, i, C, model->body_a[i]);
            to_frame(model->frame_b, i, C, model->body_b[i]);
            inertia_to_frame(I, C, model->body_inertia[i]);
        }
        inertia_terms(model, i, I);
        /* the upper off-diagonal entries, as the mass pass reads them (dyn.c) */
        if (i > 0 && !(I[1] == SBMS_ZERO && I[2] == SBMS_ZERO && I[5] == SBMS_ZERO)) {
            links_diagonal = 0;
        }
    }
    model->frame_a[0][0] = model->frame_a[1][0] = model->frame_a[2][0] = SBMS_ZERO;
    model->links_inertia_diagonal = links_diagonal;
    model->prepared = SBMS_MODEL_PREPARED;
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
