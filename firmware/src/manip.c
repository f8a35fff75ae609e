/*
 * manip.c - translational dynamic-manipulability ellipsoid (eq. 7).
 */
#include "sbms/manip.h"
#include "sbms/la.h"
#include "real_math.h"

sbms_status_t sbms_manip_ellipsoid(const sbms_mass_t *mass, const sbms_jac_t *jac,
                                   sbms_manip_jacobian_t which, sbms_ellipsoid_t *ellipsoid)
{
    const sbms_real(*J)[SBMS_MAX_DOF];
    sbms_real Y[3][SBMS_MAX_DOF];  /* rows: H*^-1 J_T^T columns, i.e. A = J_T H*^-1 row by row */
    int n, r;
    sbms_status_t st;

    if (mass == 0 || jac == 0 || ellipsoid == 0 || !mass->Hstar_factored || jac->n != mass->n) {
        return SBMS_E_ARG;
    }
    if (which == SBMS_MANIP_FREE_BASE) {
        J = jac->Jstar;
    } else if (which == SBMS_MANIP_BASE_HELD) {
        J = jac->J;
    } else {
        return SBMS_E_ARG;
    }
    n = mass->n;
    for (r = 0; r < 3; ++r) {
        if (!sbms_la_all_finite(J[r], n)) {
            return SBMS_E_NONFINITE;
        }
        /* H* symmetric: row r of A = (H*^-1 J_T^T)^T row r */
        sbms_la_chol_solve(Y[r], &mass->Hstar_L[0][0], SBMS_MAX_DOF, J[r], n);
    }
    /* radii and axes: singular values and left singular vectors of A (3 x n) */
    st = sbms_la_svd_left(ellipsoid->radii, ellipsoid->axes, 3, &Y[0][0], SBMS_MAX_DOF, 3, n);
    if (st != SBMS_OK) {
        return st;
    }
    return SBMS_OK;
}
