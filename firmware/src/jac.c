/*
 * jac.c - end-effector Jacobians: base held (J) and free-floating generalized (J*).
 */
#include "sbms/jac.h"
#include "sbms/la.h"
#include "real_math.h"
#include "vec3.h"

sbms_status_t sbms_jac_ee(const sbms_kin_t *kin, const sbms_mass_t *mass, sbms_jac_t *jac)
{
    int j, k;
    if (kin == 0 || mass == 0 || jac == 0) {
        return SBMS_E_ARG;
    }
    if (kin->n < 1 || kin->n > SBMS_MAX_DOF || mass->n != kin->n) {
        return SBMS_E_ARG;
    }
    jac->n = kin->n;
    for (j = 0; j < kin->n; ++j) {
        const sbms_real *pe = kin->p_b_ee, *p = kin->p_b_joint[j], *z = kin->z_b_joint[j];
        const sbms_real d0 = pe[0] - p[0], d1 = pe[1] - p[1], d2 = pe[2] - p[2];
        /* base held: column [z_j x (p_ee - p_j); z_j] */
        const sbms_real l0 = z[1] * d2 - z[2] * d1;
        const sbms_real l1 = z[2] * d0 - z[0] * d2;
        const sbms_real l2 = z[0] * d1 - z[1] * d0;
        /* base twist per unit qd_j under zero momentum: -(x_v, x_w), x = M_bb^-1 F_j (the
         * mass pass's Xbq); it moves the end effector by v0 + w0 x p_ee */
        const sbms_real xv0 = mass->Xbq[0][j], xv1 = mass->Xbq[1][j], xv2 = mass->Xbq[2][j];
        const sbms_real xw0 = mass->Xbq[3][j], xw1 = mass->Xbq[4][j], xw2 = mass->Xbq[5][j];
        jac->J[0][j] = l0;
        jac->J[1][j] = l1;
        jac->J[2][j] = l2;
        jac->Jstar[0][j] = l0 - (xv0 + (xw1 * pe[2] - xw2 * pe[1]));
        jac->Jstar[1][j] = l1 - (xv1 + (xw2 * pe[0] - xw0 * pe[2]));
        jac->Jstar[2][j] = l2 - (xv2 + (xw0 * pe[1] - xw1 * pe[0]));
        for (k = 0; k < 3; ++k) {
            jac->J[3 + k][j] = z[k];
        }
        jac->Jstar[3][j] = z[0] - xw0;
        jac->Jstar[4][j] = z[1] - xw1;
        jac->Jstar[5][j] = z[2] - xw2;
    }
    return SBMS_OK;
}
