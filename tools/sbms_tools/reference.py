"""Independent reference model of the free-floating manipulator, following the seed paper.

Everything is written out literally from the paper's equations, with no recursion over
spatial quantities (the C core uses composite-rigid-body and Newton-Euler recursions; this
file must not, so that the two can check each other):

  kinematics          R_i, p_i, r_i, z_i, J_Ti, J_Ri                 (notation of eq. 2)
  momentum_matrices   M E, M r~_0g, J_Tb, H_b, H_bq, H_q             (eq. 2)
  zero_momentum_twist [v0; w0] = -M_bb^-1 [J_Tb; H_bq] qd            (eq. 3)
  hstar               H*_q = H_q - [J_Tb^T H_bq^T] M_bb^-1 [J_Tb; H_bq]  (eq. 4)
  cstar_kane          c* for any base twist, Kane / Newton-Euler per body
  cstar_christoffel   c* from Christoffel symbols of H*_q (zero momentum only)
  jacobians           J (base fixed), J* (generalized, eq. 3 eliminated)
  ellipsoid           radii of the translational rows of J* (H*_q)^-1   (eqs. 5-7)

Frames: every vector and matrix is in the base frame, origin at the base CoM, with the
base attitude taken as identity at the evaluation instant, so all matrices depend on q
only. Generalized velocity nu = [v0; w0; qd]: base CoM velocity and base angular velocity
(base frame), then joint rates.

The kinematics works on complex q so that derivatives along a direction come from the
complex step f'(q) d = Im f(q + i h d) / h (h = 1e-30), exact to rounding; no abs, conj or
real-only function may appear on that path, and transposes are plain .T.
"""

from dataclasses import dataclass

import numpy as np

H_STEP = 1e-30
"""Complex-step size; any h far below sqrt(eps) gives the derivative to rounding."""


def skew(v):
    """Cross-product matrix: skew(v) @ x == cross(v, x); works on complex v."""
    return np.array([[0.0 * v[0], -v[2], v[1]],
                     [v[2], 0.0 * v[0], -v[0]],
                     [-v[1], v[0], 0.0 * v[0]]])


def rot(k, theta):
    """Rodrigues rotation E + sin(t) K + (1 - cos(t)) K^2 about the unit axis k."""
    kx = skew(k)
    return np.eye(3) + np.sin(theta) * kx + (1.0 - np.cos(theta)) * (kx @ kx)


@dataclass
class Kinematics:
    """Forward kinematics at q, base frame (arrays indexed by body 0..n).

    R (n+1,3,3) body attitudes; r (n+1,3) CoM positions (r[0] = 0); p (n+1,3) joint
    positions (p[0] unused); z (n+1,3) joint axes (z[0] unused); p_ee (3,);
    JT, JR (n+1,3,n): the paper's J_Ti, J_Ri (zero for body 0).
    """

    R: np.ndarray
    r: np.ndarray
    p: np.ndarray
    z: np.ndarray
    p_ee: np.ndarray
    JT: np.ndarray
    JR: np.ndarray


def kinematics(model, q):
    """Forward kinematics and the per-link Jacobians J_Ti, J_Ri of eq. (2); q may be complex."""
    n = model.n
    q = np.asarray(q)
    dt = np.result_type(q.dtype, np.float64)
    R = np.zeros((n + 1, 3, 3), dtype=dt)
    r = np.zeros((n + 1, 3), dtype=dt)
    p = np.zeros((n + 1, 3), dtype=dt)
    z = np.zeros((n + 1, 3), dtype=dt)
    R[0] = np.eye(3)
    for i in range(1, n + 1):
        p[i] = r[i - 1] + R[i - 1] @ model.b[i - 1]
        R[i] = R[i - 1] @ rot(model.axis[i], q[i - 1])
        r[i] = p[i] + R[i] @ model.a[i]
        z[i] = R[i] @ model.axis[i]
    p_ee = r[n] + R[n] @ model.b[n]

    # J_Ti column j <= i: z_j x (r_i - p_j); J_Ri column j <= i: z_j
    JT = np.zeros((n + 1, 3, n), dtype=dt)
    JR = np.zeros((n + 1, 3, n), dtype=dt)
    for i in range(1, n + 1):
        for j in range(1, i + 1):
            JT[i, :, j - 1] = np.cross(z[j], r[i] - p[j])
            JR[i, :, j - 1] = z[j]
    return Kinematics(R=R, r=r, p=p, z=z, p_ee=p_ee, JT=JT, JR=JR)


def world_inertias(model, kin):
    """I_i' = R_i I_i R_i^T, the body inertias in the base frame, (n+1,3,3)."""
    return np.einsum("kab,kbc,kdc->kad", kin.R, model.inertia, kin.R)


@dataclass
class Momentum:
    """The blocks of the system inertia matrix of eq. (2), base frame.

    Hb (3,3), Hbq (3,n), Hq (n,n), JTb (3,n), r0g (3,), M total mass;
    Mbb (6,6) = [[M E, M r~0g^T], [M r~0g, Hb]], Mbq (6,n) = [JTb; Hbq],
    Mfull (6+n, 6+n) the whole matrix of eq. (2) for nu = [v0; w0; qd].
    """

    Hb: np.ndarray
    Hbq: np.ndarray
    Hq: np.ndarray
    JTb: np.ndarray
    r0g: np.ndarray
    M: float
    Mbb: np.ndarray
    Mbq: np.ndarray
    Mfull: np.ndarray


def momentum_matrices(model, kin):
    """The blocks of eq. (2) summed literally over the links (r_0i = r_i, base CoM at 0)."""
    n = model.n
    Iw = world_inertias(model, kin)
    M = model.total_mass
    dt = kin.r.dtype
    Hb = np.array(model.inertia[0], dtype=dt)
    Hbq = np.zeros((3, n), dtype=dt)
    Hq = np.zeros((n, n), dtype=dt)
    JTb = np.zeros((3, n), dtype=dt)
    mr = np.zeros(3, dtype=dt)
    for i in range(1, n + 1):
        m = model.mass[i]
        rx = skew(kin.r[i])
        JT, JR = kin.JT[i], kin.JR[i]
        Hb = Hb + Iw[i] + m * (rx.T @ rx)
        Hbq = Hbq + Iw[i] @ JR + m * (rx @ JT)
        Hq = Hq + JR.T @ Iw[i] @ JR + m * (JT.T @ JT)
        JTb = JTb + m * JT
        mr = mr + m * kin.r[i]
    r0g = mr / M
    gx = skew(r0g)
    Mbb = np.block([[M * np.eye(3), M * gx.T], [M * gx, Hb]])
    Mbq = np.vstack([JTb, Hbq])
    Mfull = np.block([[Mbb, Mbq], [Mbq.T, Hq]])
    return Momentum(Hb=Hb, Hbq=Hbq, Hq=Hq, JTb=JTb, r0g=r0g, M=M, Mbb=Mbb, Mbq=Mbq,
                    Mfull=Mfull)


def hstar(model, q):
    """H*_q of eq. (4): the Schur complement of M_bb in the matrix of eq. (2); q may be complex."""
    mm = momentum_matrices(model, kinematics(model, q))
    return mm.Hq - mm.Mbq.T @ np.linalg.solve(mm.Mbb, mm.Mbq)


def zero_momentum_twist(mm, qd):
    """Base twist [v0; w0] that makes the total momentum zero, from eq. (3)."""
    return -np.linalg.solve(mm.Mbb, mm.Mbq @ qd)


def _cstep(f, q, d, h=H_STEP):
    """Directional derivative f'(q) d by the complex step."""
    return np.imag(f(np.asarray(q, dtype=np.float64) + 1j * h * np.asarray(d, np.float64))) / h


def bias_full(model, q, qd, twist):
    """Full-system bias b(q, nu) (6+n,) so that Mfull nu_dot + b = [0; 0; tau], by Kane's method.

    With nu_dot = 0 (inertial frame coinciding with the base frame at the instant) each body
    has CoM acceleration a_i = w0 x v0 + w0 x (w0 x rho_i) + 2 w0 x rho_dot_i + rho_ddot_i and
    angular acceleration w_dot_i = w0 x (J_Ri qd) + d/dt(J_Ri qd), where rho_dot_i = J_Ti qd
    and the d/dt terms are the complex-step derivatives along qd. Its wrench
    [m_i a_i; I_i' w_dot_i + w_i x I_i' w_i] is mapped back by the partial-velocity
    matrix [[E, -rho~_i, J_Ti], [0, E, J_Ri]] (the velocity map of the body's CoM).
    """
    n = model.n
    q = np.asarray(q, np.float64)
    qd = np.asarray(qd, np.float64)
    v0, w0 = np.asarray(twist[:3], np.float64), np.asarray(twist[3:], np.float64)
    kin = kinematics(model, q)
    kin_c = kinematics(model, q + 1j * H_STEP * qd)
    Iw = world_inertias(model, kin)
    b = np.zeros(6 + n)
    for i in range(0, n + 1):
        rho = kin.r[i]
        JT, JR = kin.JT[i], kin.JR[i]
        rho_d = JT @ qd
        rho_dd = np.imag(kin_c.JT[i] @ qd) / H_STEP
        wrel = JR @ qd
        wrel_d = np.imag(kin_c.JR[i] @ qd) / H_STEP
        acc = (np.cross(w0, v0) + np.cross(w0, np.cross(w0, rho))
               + 2.0 * np.cross(w0, rho_d) + rho_dd)
        w = w0 + wrel
        wdot = np.cross(w0, wrel) + wrel_d
        force = model.mass[i] * acc
        torque = Iw[i] @ wdot + np.cross(w, Iw[i] @ w)
        Jfull = np.zeros((6, 6 + n))
        Jfull[:3, :3] = np.eye(3)
        Jfull[:3, 3:6] = -skew(rho)
        Jfull[:3, 6:] = JT
        Jfull[3:, 3:6] = np.eye(3)
        Jfull[3:, 6:] = JR
        b += Jfull.T @ np.concatenate([force, torque])
    return b


def reduce_bias(mm, b):
    """c* = b_q - [J_Tb^T H_bq^T] M_bb^-1 [b_v; b_w]: the base rows of the full system solved
    for the base accelerations and substituted into the joint rows."""
    return b[6:] - mm.Mbq.T @ np.linalg.solve(mm.Mbb, b[:6])


def cstar_kane(model, q, qd, twist=None):
    """Route (a): c* for a given base twist (zero-momentum twist of eq. 3 when None)."""
    mm = momentum_matrices(model, kinematics(model, np.asarray(q, np.float64)))
    if twist is None:
        twist = zero_momentum_twist(mm, np.asarray(qd, np.float64))
    return reduce_bias(mm, bias_full(model, q, qd, twist))


def dhstar(model, q):
    """dH*_q/dq_k for k = 1..n by the complex step, (n, n, n) with the derivative index first."""
    n = model.n
    return np.array([_cstep(lambda x: hstar(model, x), q, np.eye(n)[k]) for k in range(n)])


def cstar_christoffel(model, q, qd):
    """Route (b), zero momentum only: c*_i = sum_jk (dH*_ij/dq_k - 1/2 dH*_jk/dq_i) qd_j qd_k.

    At zero momentum the reduced system is Lagrangian with kinetic energy 1/2 qd^T H*_q qd
    (eq. 4), so its velocity term comes from the Christoffel symbols of H*_q.
    """
    qd = np.asarray(qd, np.float64)
    D = dhstar(model, q)
    hdot = np.einsum("k,kij->ij", qd, D)
    return hdot @ qd - 0.5 * np.einsum("j,ijk,k->i", qd, D, qd)


def base_jacobian(p_ee):
    """J_b = [[E, -p~_ee], [0, E]]: end-effector twist caused by the base twist [v0; w0]."""
    Jb = np.eye(6, dtype=np.result_type(p_ee.dtype, np.float64))
    Jb[:3, 3:] = -skew(p_ee)
    return Jb


def jacobians(kin, mm):
    """J (6,n) with the base fixed, column j [z_j x (p_ee - p_j); z_j], and the generalized
    Jacobian J* = J - J_b M_bb^-1 [J_Tb; H_bq] (eq. 3 eliminated, zero momentum)."""
    n = kin.JT.shape[2]
    J = np.zeros((6, n), dtype=kin.r.dtype)
    for j in range(1, n + 1):
        J[:3, j - 1] = np.cross(kin.z[j], kin.p_ee - kin.p[j])
        J[3:, j - 1] = kin.z[j]
    Jstar = J - base_jacobian(kin.p_ee) @ np.linalg.solve(mm.Mbb, mm.Mbq)
    return J, Jstar


def ellipsoid(Jac, H):
    """Translational dynamic-manipulability ellipsoid of eq. (7) for unit torques (eq. 5).

    Returns (radii (3,) ascending, axes (3,3) with axis k in column k): the singular values
    and left singular vectors of the translational rows of Jac H^-1; for n < 3 the missing
    radii are zero.
    """
    A = np.linalg.solve(H, Jac[:3].T).T   # H symmetric: (Jac H^-1)^T = H^-1 Jac^T
    U, s, _ = np.linalg.svd(A, full_matrices=True)
    radii = np.zeros(3)
    radii[:s.size] = s
    order = np.argsort(radii, kind="stable")
    return radii[order], U[:, order]


def evaluate(model, q, qd=None, base_twist=None):
    """Everything sbms-eval reports (docs/design.md#5-sbms-eval-the-core-as-a-command)
    plus extras, as numpy arrays.

    q (n,) rad; qd (n,) rad/s (default 0); base_twist (6,) [v0 m/s; w0 rad/s] in the base
    frame, or None for the zero-momentum twist of eq. (3). Keys of
    docs/design.md#5-sbms-eval-the-core-as-a-command:
    Hstar, cstar, Hb, Hbq, JTb, r0g, base_twist, J, Jstar, ee, radii, radii_fixed
    (radii: J* (H*_q)^-1 of eq. 7; radii_fixed: J (H*_q)^-1, the paper's literal eq. 7).
    Extras: Hq, M_full, bias_full, momentum (6,) [linear; angular about the base CoM],
    cstar_christoffel (route b, zero momentum only), axes, axes_fixed,
    radii_fixed_base / axes_fixed_base (J with H_q: the base welded), r (CoM positions),
    R (attitudes), p (joint positions).
    """
    n = model.n
    q = np.asarray(q, np.float64).reshape(n)
    qd = np.zeros(n) if qd is None else np.asarray(qd, np.float64).reshape(n)
    kin = kinematics(model, q)
    mm = momentum_matrices(model, kin)
    Hs = mm.Hq - mm.Mbq.T @ np.linalg.solve(mm.Mbb, mm.Mbq)
    Hs = 0.5 * (Hs + Hs.T)
    zero_momentum = base_twist is None
    twist = (zero_momentum_twist(mm, qd) if zero_momentum
             else np.asarray(base_twist, np.float64).reshape(6))
    bfull = bias_full(model, q, qd, twist)
    cs = reduce_bias(mm, bfull)
    J, Jstar = jacobians(kin, mm)
    radii, axes = ellipsoid(Jstar, Hs)
    radii_f, axes_f = ellipsoid(J, Hs)
    radii_fb, axes_fb = ellipsoid(J, mm.Hq)
    out = {
        "Hstar": Hs, "cstar": cs, "Hb": mm.Hb, "Hbq": mm.Hbq, "JTb": mm.JTb, "r0g": mm.r0g,
        "base_twist": twist, "J": J, "Jstar": Jstar, "ee": kin.p_ee,
        "radii": radii, "radii_fixed": radii_f,
        "Hq": mm.Hq, "M_full": mm.Mfull, "bias_full": bfull,
        "momentum": mm.Mbb @ twist + mm.Mbq @ qd,
        "axes": axes, "axes_fixed": axes_f,
        "radii_fixed_base": radii_fb, "axes_fixed_base": axes_fb,
        "r": kin.r, "R": kin.R, "p": kin.p,
    }
    if zero_momentum:
        out["cstar_christoffel"] = cstar_christoffel(model, q, qd)
    return out


EVAL_KEYS = ("Hstar", "cstar", "Hb", "Hbq", "JTb", "r0g", "base_twist", "J", "Jstar", "ee",
             "radii", "radii_fixed")
"""The output keys of sbms-eval (docs/design.md#5-sbms-eval-the-core-as-a-command), in order."""


# ---- task space in the inertial frame ------------------------------------------------------

def quat_to_rot(quat):
    """Rotation matrix of a quaternion (w, x, y, z), normalized first (base -> inertial)."""
    w, x, y, z = np.asarray(quat, np.float64) / np.linalg.norm(quat)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def rot_to_quat(R):
    """Unit quaternion (w, x, y, z) with w >= 0 of a rotation matrix, via the eigenvector of
    the symmetric 4x4 matrix of Bar-Itzhack's method (no branch on the largest element)."""
    K = np.array([
        [R[0, 0] - R[1, 1] - R[2, 2], R[1, 0] + R[0, 1], R[2, 0] + R[0, 2], R[2, 1] - R[1, 2]],
        [R[1, 0] + R[0, 1], R[1, 1] - R[0, 0] - R[2, 2], R[2, 1] + R[1, 2], R[0, 2] - R[2, 0]],
        [R[2, 0] + R[0, 2], R[2, 1] + R[1, 2], R[2, 2] - R[0, 0] - R[1, 1], R[1, 0] - R[0, 1]],
        [R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1], R[0, 0] + R[1, 1] + R[2, 2]],
    ]) / 3.0
    w, V = np.linalg.eigh(K)
    x, y, z, s = V[:, np.argmax(w)]
    quat = np.array([s, x, y, z])
    return quat if quat[0] >= 0 else -quat


def task_terms(model, q, qd=None, base_pose=None, base_twist=None):
    """Inertial end-effector pose and the velocity-product term of x'' = J* qdd + b.

    base_pose (7,): base CoM in the inertial frame, then the attitude base -> inertial as a
    quaternion (w, x, y, z); None for the origin and identity. base_twist as in evaluate().
    Returns ee_I (3,), R_I_ee (3,3), quat_I_ee (4,), Jstar_I (6,n) and two routes to b:

      b_kinematic   any base twist: the base accelerates as the base rows of the full
                    equations require with qdd = 0, a_b = -M_bb^-1 b_b (Kane, bias_full);
                    the EE point p (base frame) then accelerates as
                    a = dv0/dt + w0 x v0 + dw0/dt x p + w0 x (w0 x p) + 2 w0 x p' + p'',
                    and the last link turns at dw0/dt + w0 x (J_R qd) + (J_R)' qd, the
                    rates of p and J_R along qd by the complex step;
      b_jstar_dot   zero momentum only: (d/dt J*_I) qd = R ((dJ*/dq . qd) qd + blkdiag(w0 x,
                    w0 x) J* qd), the derivative of J*(q) along qd by the complex step of the
                    whole J* (momentum matrices included), the second term from the base
                    frame turning at w0 (None when a twist is given).
    """
    n = model.n
    q = np.asarray(q, np.float64).reshape(n)
    qd = np.zeros(n) if qd is None else np.asarray(qd, np.float64).reshape(n)
    pose = (np.array([0, 0, 0, 1, 0, 0, 0], np.float64) if base_pose is None
            else np.asarray(base_pose, np.float64).reshape(7))
    R0 = quat_to_rot(pose[3:])
    kin = kinematics(model, q)
    mm = momentum_matrices(model, kin)
    J, Jstar = jacobians(kin, mm)
    zero_momentum = base_twist is None
    twist = (zero_momentum_twist(mm, qd) if zero_momentum
             else np.asarray(base_twist, np.float64).reshape(6))
    v0, w0 = twist[:3], twist[3:]

    b = bias_full(model, q, qd, twist)
    ab = -np.linalg.solve(mm.Mbb, b[:6])
    p = kin.p_ee
    kc = kinematics(model, q + 1j * H_STEP * qd)
    pdot = np.imag(kc.p_ee) / H_STEP
    Jc, _ = jacobians(kc, momentum_matrices(model, kc))
    pddot = np.imag(Jc[:3] @ qd) / H_STEP
    lin = (ab[:3] + np.cross(w0, v0) + np.cross(ab[3:], p) + np.cross(w0, np.cross(w0, p))
           + 2.0 * np.cross(w0, pdot) + pddot)
    ang = ab[3:] + np.cross(w0, J[3:] @ qd) + np.imag(Jc[3:] @ qd) / H_STEP
    b_kin = np.concatenate([R0 @ lin, R0 @ ang])

    b_jd = None
    if zero_momentum:
        dJ = _cstep(lambda x: jacobians(kinematics(model, x),
                                        momentum_matrices(model, kinematics(model, x)))[1],
                    q, qd)
        v = Jstar @ qd
        base_rot = np.concatenate([np.cross(w0, v[:3]), np.cross(w0, v[3:])])
        inner = dJ @ qd + base_rot
        b_jd = np.concatenate([R0 @ inner[:3], R0 @ inner[3:]])

    R_ee = R0 @ kin.R[n]
    return {
        "ee_I": pose[:3] + R0 @ p, "R_I_ee": R_ee, "quat_I_ee": rot_to_quat(R_ee),
        "Jstar_I": np.vstack([R0 @ Jstar[:3], R0 @ Jstar[3:]]),
        "b_kinematic": b_kin, "b_jstar_dot": b_jd,
    }
