/*
 * kin.c - forward kinematics of the serial arm in the base frame.
 */
#include "sbms/kin.h"
#include "sbms/la.h"
#include "real_math.h"
#include "vec3.h"

sbms_status_t sbms_kin_forward(const sbms_model_t *model, const sbms_real q[], sbms_kin_t *kin)
{
    int j, i;
    const sbms_real *R_prev;
    sbms_real tmp[3];

    if (model == 0 || q == 0 || kin == 0) {
        return SBMS_E_ARG;
    }
    if (model->n < 1 || model->n > SBMS_MAX_DOF) {
        return SBMS_E_SIZE;
    }
    if (!sbms_la_all_finite(q, model->n)) {
        return SBMS_E_NONFINITE;
    }

    kin->n = model->n;
    /* base: the reference frame itself */
    for (i = 0; i < 9; ++i) {
        kin->R_b_body[0][i] = (i % 4 == 0) ? SBMS_ONE : SBMS_ZERO;
    }
    kin->r_b_com[0][0] = kin->r_b_com[0][1] = kin->r_b_com[0][2] = SBMS_ZERO;

    for (j = 0; j < model->n; ++j) {
        sbms_real R_joint[9];
        const int parent = j, child = j + 1;
        kin->q[j] = q[j];
        R_prev = kin->R_b_body[parent];

        /* joint position: parent CoM + R_parent b_parent */
        m3_vec(tmp, R_prev, model->body_b[parent]);
        for (i = 0; i < 3; ++i) {
            kin->p_b_joint[j][i] = kin->r_b_com[parent][i] + tmp[i];
        }
        /* joint axis: the same in parent and child frames */
        m3_vec(kin->z_b_joint[j], R_prev, model->joint_axis[j]);

        /* child orientation R_child = R_parent Rot(k, q) */
        sbms_la_rot_axis_angle(R_joint, model->joint_axis[j], q[j]);
        m3_mul(kin->R_b_body[child], R_prev, R_joint);

        /* child CoM: joint + R_child a_child */
        m3_vec(tmp, kin->R_b_body[child], model->body_a[child]);
        for (i = 0; i < 3; ++i) {
            kin->r_b_com[child][i] = kin->p_b_joint[j][i] + tmp[i];
        }
    }

    /* end effector: last CoM + R_n b_n */
    m3_vec(tmp, kin->R_b_body[model->n], model->body_b[model->n]);
    for (i = 0; i < 3; ++i) {
        kin->p_b_ee[i] = kin->r_b_com[model->n][i] + tmp[i];
    }
    for (i = 0; i < 9; ++i) {
        kin->R_b_ee[i] = kin->R_b_body[model->n][i];
    }
    return SBMS_OK;
}
