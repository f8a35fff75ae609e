/*
 * jac.c - end-effector Jacobians: base held (J) and free-floating generalized (J*).
 */
#include "sbms/jac.h"
#include "sbms/la.h"
#include "real_math.h"
#include "vec3.h"

sbms_status_t sbms_jac_ee(const sbms_kin_t *kin, const sbms_mass_t *mass, sbms_jac_t *jac)
{
    const sbms_real inv_m = (mass != 0) ? SBMS_ONE / mass->mass_total_kg : SBMS_ZERO;
    int j, k;
    if (kin == 0 || mass == 0 || jac == 0) {
        return SBMS_E_ARG;
    }
    if (kin->n < 1 || kin->n > SBMS_MAX_DOF || mass->n != kin->n) {
        return SBMS_E_ARG;
    }
    jac->n = kin->n;
    for (j = 0; j < kin->n; ++j) {
        sbms_real d[3], lin[3], lg[3], x_w[3], x_v[3], gx[3], xp[3];
        /* base held: column [z_j x (p_ee - p_j); z_j] */
        for (k = 0; k < 3; ++k) {
            d[k] = kin->p_b_ee[k] - kin->p_b_joint[j][k];
        }
        v3_cross(lin, kin->z_b_joint[j], d);

        /* base twist per unit qd_j under zero momentum: -(x_v, x_w), x = M_bb^-1 F_j */
        for (k = 0; k < 3; ++k) {
            lg[k] = mass->Lg[k][j];
        }
        l3_chol_solve(x_w, mass->Ig_L, lg);
        v3_cross(gx, mass->r0g, x_w);
        for (k = 0; k < 3; ++k) {
            x_v[k] = mass->JTb[k][j] * inv_m + gx[k];
        }
        /* the base twist moves the end effector by v0 + w0 x p_ee */
        v3_cross(xp, x_w, kin->p_b_ee);
        for (k = 0; k < 3; ++k) {
            jac->J[k][j] = lin[k];
            jac->J[3 + k][j] = kin->z_b_joint[j][k];
            jac->Jstar[k][j] = lin[k] - (x_v[k] + xp[k]);
            jac->Jstar[3 + k][j] = kin->z_b_joint[j][k] - x_w[k];
        }
    }
    return SBMS_OK;
}
