/**
 * @file spatial.c
 * @brief Spatial algebra of the plant; order [angular; linear] (see spatial.h).
 */
#include "spatial.h"

#include <math.h>
#include <string.h>

void sbms_sp_cross3(double res[3], const double a[3], const double b[3])
{
    res[0] = a[1] * b[2] - a[2] * b[1];
    res[1] = a[2] * b[0] - a[0] * b[2];
    res[2] = a[0] * b[1] - a[1] * b[0];
}

double sbms_sp_dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

void sbms_sp_mat3_vec(double res[3], const double A[9], const double v[3])
{
    int i;
    for (i = 0; i < 3; ++i) {
        res[i] = A[3 * i] * v[0] + A[3 * i + 1] * v[1] + A[3 * i + 2] * v[2];
    }
}

void sbms_sp_mat3t_vec(double res[3], const double A[9], const double v[3])
{
    int i;
    for (i = 0; i < 3; ++i) {
        res[i] = A[i] * v[0] + A[3 + i] * v[1] + A[6 + i] * v[2];
    }
}

void sbms_sp_mat3_mul(double res[9], const double A[9], const double B[9])
{
    int i, j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            res[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
        }
    }
}

void sbms_sp_rot_axis_angle(double R[9], const double k[3], double angle_rad)
{
    /* Rodrigues: R = c E + s [k]x + (1 - c) k k^T */
    const double c = cos(angle_rad);
    const double s = sin(angle_rad);
    const double t = 1.0 - c;
    R[0] = c + t * k[0] * k[0];
    R[1] = t * k[0] * k[1] - s * k[2];
    R[2] = t * k[0] * k[2] + s * k[1];
    R[3] = t * k[1] * k[0] + s * k[2];
    R[4] = c + t * k[1] * k[1];
    R[5] = t * k[1] * k[2] - s * k[0];
    R[6] = t * k[2] * k[0] - s * k[1];
    R[7] = t * k[2] * k[1] + s * k[0];
    R[8] = c + t * k[2] * k[2];
}

void sbms_sp_quat_to_rot(double R[9], const double quat[4])
{
    const double nn = quat[0] * quat[0] + quat[1] * quat[1] + quat[2] * quat[2]
                      + quat[3] * quat[3];
    double w, x, y, z, s;
    if (!(nn > 0.0)) {
        memset(R, 0, 9 * sizeof R[0]);
        R[0] = R[4] = R[8] = 1.0;
        return;
    }
    /* the rotation of the unit quaternion quat / |quat| */
    s = 2.0 / nn;
    w = quat[0];
    x = quat[1];
    y = quat[2];
    z = quat[3];
    R[0] = 1.0 - s * (y * y + z * z);
    R[1] = s * (x * y - w * z);
    R[2] = s * (x * z + w * y);
    R[3] = s * (x * y + w * z);
    R[4] = 1.0 - s * (x * x + z * z);
    R[5] = s * (y * z - w * x);
    R[6] = s * (x * z - w * y);
    R[7] = s * (y * z + w * x);
    R[8] = 1.0 - s * (x * x + y * y);
}

void sbms_sp_quat_mul(double res[4], const double a[4], const double b[4])
{
    res[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
    res[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2];
    res[2] = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1];
    res[3] = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0];
}

double sbms_sp_dot6(const double a[6], const double b[6])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5];
}

void sbms_sp_cross_motion(double res[6], const double v[6], const double m[6])
{
    /* [w x m_w; w x m_v + v_lin x m_w] */
    double t[3];
    sbms_sp_cross3(res, v, m);
    sbms_sp_cross3(res + 3, v, m + 3);
    sbms_sp_cross3(t, v + 3, m);
    res[3] += t[0];
    res[4] += t[1];
    res[5] += t[2];
}

void sbms_sp_cross_force(double res[6], const double v[6], const double f[6])
{
    /* [w x f_n + v_lin x f_f; w x f_f] */
    double t[3];
    sbms_sp_cross3(res, v, f);
    sbms_sp_cross3(t, v + 3, f + 3);
    res[0] += t[0];
    res[1] += t[1];
    res[2] += t[2];
    sbms_sp_cross3(res + 3, v, f + 3);
}

void sbms_sp_mat6_vec(double res[6], const double A[36], const double x[6])
{
    int i, j;
    for (i = 0; i < 6; ++i) {
        double s = 0.0;
        for (j = 0; j < 6; ++j) {
            s += A[6 * i + j] * x[j];
        }
        res[i] = s;
    }
}

void sbms_sp_inertia_com(double I[36], double mass_kg, const double Ic[9])
{
    int i, j;
    memset(I, 0, 36 * sizeof I[0]);
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            I[6 * i + j] = Ic[3 * i + j];
        }
        I[6 * (i + 3) + (i + 3)] = mass_kg;
    }
}

void sbms_sp_xform_motion(double res[6], const sbms_sp_xform_t *X, const double m[6])
{
    double t[3], u[3];
    /* [E^T w; E^T (v - r x w)] */
    sbms_sp_mat3t_vec(res, X->E, m);
    sbms_sp_cross3(t, X->r, m);
    u[0] = m[3] - t[0];
    u[1] = m[4] - t[1];
    u[2] = m[5] - t[2];
    sbms_sp_mat3t_vec(res + 3, X->E, u);
}

void sbms_sp_xform_motion_inv(double res[6], const sbms_sp_xform_t *X, const double m[6])
{
    double t[3];
    /* [E w; E v + r x (E w)] */
    sbms_sp_mat3_vec(res, X->E, m);
    sbms_sp_mat3_vec(res + 3, X->E, m + 3);
    sbms_sp_cross3(t, X->r, res);
    res[3] += t[0];
    res[4] += t[1];
    res[5] += t[2];
}

void sbms_sp_xform_force_t(double res[6], const sbms_sp_xform_t *X, const double f[6])
{
    double t[3];
    /* [E n + r x (E f); E f] */
    sbms_sp_mat3_vec(res, X->E, f);
    sbms_sp_mat3_vec(res + 3, X->E, f + 3);
    sbms_sp_cross3(t, X->r, res + 3);
    res[0] += t[0];
    res[1] += t[1];
    res[2] += t[2];
}

void sbms_sp_xform_inertia_t(double res[36], const sbms_sp_xform_t *X, const double I[36])
{
    /* the 6x6 matrix X = [E^T 0; -E^T [r]x E^T], then res = X^T (I X) */
    double Xm[36];
    double IX[36];
    double Et_rx[9];
    double rx[9];
    double Et[9];
    int i, j, k;

    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            Et[3 * i + j] = X->E[3 * j + i];
        }
    }
    rx[0] = 0.0;       rx[1] = -X->r[2]; rx[2] = X->r[1];
    rx[3] = X->r[2];   rx[4] = 0.0;      rx[5] = -X->r[0];
    rx[6] = -X->r[1];  rx[7] = X->r[0];  rx[8] = 0.0;
    sbms_sp_mat3_mul(Et_rx, Et, rx);

    memset(Xm, 0, sizeof Xm);
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            Xm[6 * i + j] = Et[3 * i + j];
            Xm[6 * (i + 3) + j] = -Et_rx[3 * i + j];
            Xm[6 * (i + 3) + (j + 3)] = Et[3 * i + j];
        }
    }
    for (i = 0; i < 6; ++i) {
        for (j = 0; j < 6; ++j) {
            double s = 0.0;
            for (k = 0; k < 6; ++k) {
                s += I[6 * i + k] * Xm[6 * k + j];
            }
            IX[6 * i + j] = s;
        }
    }
    for (i = 0; i < 6; ++i) {
        for (j = 0; j < 6; ++j) {
            double s = 0.0;
            for (k = 0; k < 6; ++k) {
                s += Xm[6 * k + i] * IX[6 * k + j];
            }
            res[6 * i + j] = s;
        }
    }
    /* symmetrize: the exact result is symmetric; keep rounding from breaking that */
    for (i = 0; i < 6; ++i) {
        for (j = i + 1; j < 6; ++j) {
            const double s = 0.5 * (res[6 * i + j] + res[6 * j + i]);
            res[6 * i + j] = s;
            res[6 * j + i] = s;
        }
    }
}

int sbms_sp_chol(double *L, const double *A, int n)
{
    int i, j, k;
    for (j = 0; j < n; ++j) {
        double d = A[n * j + j];
        for (k = 0; k < j; ++k) {
            d -= L[n * j + k] * L[n * j + k];
        }
        if (!(d > 0.0) || !isfinite(d)) {
            return 0;
        }
        d = sqrt(d);
        L[n * j + j] = d;
        for (i = j + 1; i < n; ++i) {
            double s = A[n * i + j];
            for (k = 0; k < j; ++k) {
                s -= L[n * i + k] * L[n * j + k];
            }
            L[n * i + j] = s / d;
        }
        for (i = 0; i < j; ++i) {
            L[n * i + j] = 0.0;
        }
    }
    return 1;
}

void sbms_sp_chol_solve(double *x, const double *L, const double *b, int n)
{
    int i, k;
    /* L y = b */
    for (i = 0; i < n; ++i) {
        double s = b[i];
        for (k = 0; k < i; ++k) {
            s -= L[n * i + k] * x[k];
        }
        x[i] = s / L[n * i + i];
    }
    /* L^T x = y */
    for (i = n - 1; i >= 0; --i) {
        double s = x[i];
        for (k = i + 1; k < n; ++k) {
            s -= L[n * k + i] * x[k];
        }
        x[i] = s / L[n * i + i];
    }
}
