"""Laws the reference model must satisfy, and checks that do not reuse its formulas."""

import copy
import json

import numpy as np
import pytest

from helpers import MODEL_FILES, MODEL_IDS, model, rel, random_state
from sbms_tools import MODELS_DIR
from sbms_tools import reference as ref
from sbms_tools.model import load, validate

H = ref.H_STEP


def body_velocities(m, q, qd, twist):
    """Per-body CoM velocity and angular velocity (base frame) without J_Ti / J_Ri.

    The base-frame rates of r_i(q) and R_i(q) along qd come from the complex step of the
    forward kinematics; then r_dot_i = v0 + w0 x r_i + d/dt r_i and
    w_i = w0 + vee(d/dt R_i R_i^T).
    """
    kin = ref.kinematics(m, q)
    kc = ref.kinematics(m, q + 1j * H * qd)
    v0, w0 = twist[:3], twist[3:]
    rdot, omega = [], []
    for i in range(m.n + 1):
        dr = np.imag(kc.r[i]) / H
        W = (np.imag(kc.R[i]) / H) @ kin.R[i].T
        rdot.append(v0 + np.cross(w0, kin.r[i]) + dr)
        omega.append(w0 + np.array([W[2, 1], W[0, 2], W[1, 0]]))
    return kin, np.array(rdot), np.array(omega)


def momentum_from_bodies(m, q, qd, twist):
    """Linear momentum sum m_i r_dot_i and angular momentum about the base CoM
    sum (I_i' w_i + m_i r_i x r_dot_i), from per-body velocities."""
    kin, rdot, omega = body_velocities(m, q, qd, twist)
    Iw = ref.world_inertias(m, kin)
    P = sum(m.mass[i] * rdot[i] for i in range(m.n + 1))
    L = sum(Iw[i] @ omega[i] + m.mass[i] * np.cross(kin.r[i], rdot[i]) for i in range(m.n + 1))
    return P, L


@pytest.mark.parametrize("path", MODEL_FILES, ids=MODEL_IDS)
@pytest.mark.req("SBMS-DYN-008")
def test_hstar_symmetric_positive_definite(path):
    m = load(path)
    rng = np.random.default_rng(11)
    for _ in range(20):
        q, _ = random_state(m, rng)
        Hs = ref.hstar(m, q)
        assert rel(Hs, Hs.T) < 1e-14
        assert np.linalg.eigvalsh(0.5 * (Hs + Hs.T)).min() > 0.0


@pytest.mark.parametrize("path", MODEL_FILES, ids=MODEL_IDS)
@pytest.mark.req("SBMS-DYN-008")
def test_eq2_matrix_is_the_kinetic_energy_of_eq1(path):
    """1/2 nu^T M nu (eq. 2) equals sum 1/2 (w_i^T I_i' w_i + m_i |r_dot_i|^2) (eq. 1)."""
    m = load(path)
    rng = np.random.default_rng(12)
    for _ in range(10):
        q, qd = random_state(m, rng)
        twist = rng.uniform(-0.5, 0.5, 6)
        mm = ref.momentum_matrices(m, ref.kinematics(m, q))
        nu = np.concatenate([twist, qd])
        kin, rdot, omega = body_velocities(m, q, qd, twist)
        Iw = ref.world_inertias(m, kin)
        T1 = 0.5 * sum(omega[i] @ Iw[i] @ omega[i] + m.mass[i] * rdot[i] @ rdot[i]
                       for i in range(m.n + 1))
        assert abs(0.5 * nu @ mm.Mfull @ nu - T1) < 1e-13 * T1


@pytest.mark.parametrize("path", MODEL_FILES, ids=MODEL_IDS)
@pytest.mark.req("SBMS-DYN-008")
def test_zero_momentum_twist_conserves_zero_momentum(path):
    """The twist of eq. (3) zeroes the momentum, by eq. (3) and by summing over the bodies."""
    m = load(path)
    rng = np.random.default_rng(13)
    for _ in range(10):
        q, qd = random_state(m, rng)
        out = ref.evaluate(m, q, qd)
        twist = out["base_twist"]
        mm = ref.momentum_matrices(m, ref.kinematics(m, q))
        scale = np.max(np.abs(mm.Mbq @ qd))
        assert np.max(np.abs(mm.Mbb @ twist + mm.Mbq @ qd)) < 1e-13 * scale
        P, L = momentum_from_bodies(m, q, qd, twist)
        assert np.max(np.abs(P)) < 1e-13 * scale
        assert np.max(np.abs(L)) < 1e-13 * scale
        # and a given non-zero twist reproduces eq. (3)'s left-hand side
        tw = rng.uniform(-0.5, 0.5, 6)
        P, L = momentum_from_bodies(m, q, qd, tw)
        assert rel(np.concatenate([P, L]), mm.Mbb @ tw + mm.Mbq @ qd) < 1e-13


@pytest.mark.parametrize("path", MODEL_FILES, ids=MODEL_IDS)
@pytest.mark.req("SBMS-DYN-008")
def test_cstar_kane_and_christoffel_agree_at_zero_momentum(path):
    m = load(path)
    rng = np.random.default_rng(14)
    for _ in range(10):
        q, qd = random_state(m, rng)
        a = ref.cstar_kane(m, q, qd)
        b = ref.cstar_christoffel(m, q, qd)
        floor = np.max(np.abs(ref.hstar(m, q))) * np.max(np.abs(qd)) ** 2 * 1e-3
        assert np.max(np.abs(a - b)) / max(np.max(np.abs(b)), floor) < 1e-12


@pytest.mark.parametrize("path", MODEL_FILES, ids=MODEL_IDS)
@pytest.mark.req("SBMS-DYN-008")
def test_cstar_matches_central_differences_of_hstar(path):
    """c*_i = sum_jk (dH*_ij/dq_k - 1/2 dH*_jk/dq_i) qd_j qd_k with dH*/dq by central
    differences (step 1e-6): checks the complex-step path against plain real arithmetic."""
    m = load(path)
    rng = np.random.default_rng(15)
    step = 1e-6
    for _ in range(5):
        q, qd = random_state(m, rng)
        D = np.array([(ref.hstar(m, q + step * e) - ref.hstar(m, q - step * e)) / (2 * step)
                      for e in np.eye(m.n)])
        c_fd = (np.einsum("k,kij,j->i", qd, D, qd)
                - 0.5 * np.einsum("j,ijk,k->i", qd, D, qd))
        assert rel(ref.cstar_kane(m, q, qd), c_fd) < 1e-6


@pytest.mark.req("SBMS-DYN-008")
def test_cstar_vanishes_at_rest():
    m = model("arm7")
    q = np.random.default_rng(16).uniform(-3, 3, m.n)
    assert np.max(np.abs(ref.cstar_kane(m, q, np.zeros(m.n), np.zeros(6)))) == 0.0


def _rk4(f, y, dt, steps, t0=0.0):
    t = t0
    for _ in range(steps):
        k1 = f(t, y)
        k2 = f(t + dt / 2, y + dt / 2 * k1)
        k3 = f(t + dt / 2, y + dt / 2 * k2)
        k4 = f(t + dt, y + dt * k3)
        y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += dt
    return y


def _torque(m, t):
    """A smooth torque history (N m), different on every joint, scaled by the joint's
    inertia diag(H*_q(0)) so that the accelerations stay of order 1 rad/s^2."""
    j = np.arange(1, m.n + 1)
    scale = np.diag(ref.hstar(m, np.zeros(m.n)))
    return scale * (0.5 * np.sin(1.3 * j * t + 0.4 * j) + 0.2 * np.cos(2.1 * t - j))


@pytest.mark.parametrize("name", ["table1", "skew3"])
@pytest.mark.req("SBMS-DYN-008")
def test_power_balance_reduced_zero_momentum(name):
    """Integrating q_dd = H*^-1 (tau - c*) (eq. 4) for 1 s with RK4, the kinetic energy
    1/2 qd^T H* qd changes by exactly the work int qd^T tau dt."""
    m = model(name)
    n = m.n

    def f(t, y):
        q, qd = y[:n], y[n:2 * n]
        tau = _torque(m, t)
        qdd = np.linalg.solve(ref.hstar(m, q), tau - ref.cstar_kane(m, q, qd))
        return np.concatenate([qd, qdd, [qd @ tau]])

    q0 = np.linspace(-0.5, 0.7, n)
    qd0 = np.linspace(0.3, -0.2, n)
    y = _rk4(f, np.concatenate([q0, qd0, [0.0]]), 2e-3, 500)
    energy = lambda q, qd: 0.5 * qd @ ref.hstar(m, q) @ qd
    dE = energy(y[:n], y[n:2 * n]) - energy(q0, qd0)
    work = y[-1]
    assert abs(work) > 1e-2
    assert abs(dE - work) < 1e-8 * max(abs(work), energy(q0, qd0))


def _attitude_rate(R, w):
    return R @ ref.skew(w)


@pytest.mark.parametrize("name", ["arm7", "skew3"])
@pytest.mark.req("SBMS-DYN-008")
def test_full_system_with_given_twist_conserves_momentum_and_balances_power(name):
    """Full system M nu_dot + b = [0; 0; tau] (eq. 2, b from route (a)) with a non-zero
    initial base twist: inertial linear momentum and angular momentum about the system CoM
    stay constant, and the kinetic energy changes by the joint work. The reduced c* with
    a given twist gives the same joint accelerations."""
    m = model(name)
    n = m.n

    def f(t, y):
        R = y[:9].reshape(3, 3)
        q, nu = y[9:9 + n], y[9 + n:15 + 2 * n]
        mm = ref.momentum_matrices(m, ref.kinematics(m, q))
        tau = _torque(m, t)
        b = ref.bias_full(m, q, nu[6:], nu[:6])
        nud = np.linalg.solve(mm.Mfull, np.concatenate([np.zeros(6), tau]) - b)
        return np.concatenate([_attitude_rate(R, nu[3:6]).ravel(), nu[6:], nud,
                               [nu[6:] @ tau]])

    def invariants(y):
        R = y[:9].reshape(3, 3)
        q, nu = y[9:9 + n], y[9 + n:15 + 2 * n]
        mm = ref.momentum_matrices(m, ref.kinematics(m, q))
        h = mm.Mfull[:6] @ nu
        P, L0 = h[:3], h[3:]
        L_cm = L0 - np.cross(mm.r0g, P)
        return R @ P, R @ L_cm, 0.5 * nu @ mm.Mfull @ nu

    rng = np.random.default_rng(17)
    y0 = np.concatenate([np.eye(3).ravel(), rng.uniform(-1, 1, n),
                         rng.uniform(-0.3, 0.3, 6), rng.uniform(-0.5, 0.5, n), [0.0]])
    P0, L0, T0 = invariants(y0)
    y = _rk4(f, y0, 2e-3, 400)
    P1, L1, T1 = invariants(y)
    assert np.max(np.abs(P1 - P0)) < 1e-9 * np.max(np.abs(P0))
    assert np.max(np.abs(L1 - L0)) < 1e-9 * np.max(np.abs(L0))
    assert abs(T1 - T0 - y[-1]) < 1e-8 * max(T0, abs(y[-1]))

    # reduced form with the given twist against the full solve
    q, nu = y[9:9 + n], y[9 + n:15 + 2 * n]
    tau = _torque(m, 0.3)
    mm = ref.momentum_matrices(m, ref.kinematics(m, q))
    full = np.linalg.solve(mm.Mfull,
                           np.concatenate([np.zeros(6), tau]) - ref.bias_full(m, q, nu[6:], nu[:6]))
    out = ref.evaluate(m, q, nu[6:], nu[:6])
    reduced = np.linalg.solve(out["Hstar"], tau - out["cstar"])
    assert rel(reduced, full[6:]) < 1e-11


def onelink_closed_form(q):
    """H*(q) of models/onelink.json, derived by hand, and its value at q = 0 in scalars.

    Two bodies: base (m0 = 50, I0 = diag(4, 5, 6)) and one link (m1 = 5,
    I1 = diag(0.2, 0.2, 0.05), axisymmetric about z), joint axis z through the joint point
    b0 = [0, 0, h], h = 0.4, which lies on the base's z axis; the link CoM is at
    a = [rho, 0, 0], rho = 0.3, from the joint. Base frame, base CoM at the origin:

      d(q) = r1 - r0 = [rho cos q, rho sin q, h],    e_t = [-sin q, cos q, 0],
      r1_dot - r0_dot = w0 x d + qd rho e_t,         w1 = w0 + qd z,   I1' = I1.

    With zero linear momentum the system CoM is at rest and (two-body reduction, reduced
    mass mu = m0 m1 / (m0 + m1))

      T = 1/2 mu |w0 x d + qd rho e_t|^2 + 1/2 w0^T I0 w0 + 1/2 (w0 + qd z)^T I1 (w0 + qd z)
        = 1/2 [w0; qd]^T [[A, g], [g^T, c]] [w0; qd],

      A = I0 + I1 + mu (|d|^2 E - d d^T),
      g = I1 z + mu rho (d x e_t) = [-mu rho h cos q, -mu rho h sin q, I1zz + mu rho^2],
      c = I1zz + mu rho^2.

    Zero angular momentum, dT/dw0 = A w0 + g qd = 0, gives w0 = -A^-1 g qd, and
    T = 1/2 H* qd^2 with the Schur complement

      H*(q) = c - g^T A^-1 g.

    At q = 0, I0 diagonal: g_y = 0 and A_xy = A_yz = 0, so only the (x, z) block enters,
      A_xz = [[I0x + I1x + mu h^2, -mu rho h], [-mu rho h, I0z + I1z + mu rho^2]],
      H*(0) = c - (g_x^2 A_zz - 2 g_x g_z A_xz + g_z^2 A_xx) / (A_xx A_zz - A_xz^2).
    With one joint, c* = (dH*/dq - 1/2 dH*/dq) qd^2 = 1/2 H*'(q) qd^2.
    """
    m0, m1, rho, h = 50.0, 5.0, 0.3, 0.4
    I0 = np.diag([4.0, 5.0, 6.0])
    I1 = np.diag([0.2, 0.2, 0.05])
    mu = m0 * m1 / (m0 + m1)
    d = np.array([rho * np.cos(q), rho * np.sin(q), h])
    A = I0 + I1 + mu * (d @ d * np.eye(3) - np.outer(d, d))
    g = np.array([-mu * rho * h * np.cos(q), -mu * rho * h * np.sin(q), 0.05 + mu * rho ** 2])
    c = 0.05 + mu * rho ** 2
    Hq = c - g @ np.linalg.solve(A, g)
    axx, azz, axz = 4.0 + 0.2 + mu * h ** 2, 6.0 + 0.05 + mu * rho ** 2, -mu * rho * h
    gx, gz = -mu * rho * h, c
    H0 = c - (gx ** 2 * azz - 2 * gx * gz * axz + gz ** 2 * axx) / (axx * azz - axz ** 2)
    return Hq, H0


@pytest.mark.req("SBMS-DYN-008", "SBMS-DYN-006")
def test_onelink_matches_hand_derived_closed_form():
    m = model("onelink")
    _, H0 = onelink_closed_form(0.0)
    assert abs(ref.hstar(m, [0.0])[0, 0] - H0) < 1e-14 * H0
    for q in np.linspace(-3.0, 3.0, 25):
        Hc, _ = onelink_closed_form(q)
        assert abs(ref.hstar(m, [q])[0, 0] - Hc) < 1e-13 * Hc
        dq = 1e-5
        dH = (onelink_closed_form(q + dq)[0] - onelink_closed_form(q - dq)[0]) / (2 * dq)
        qd = 0.7
        c = ref.evaluate(m, [q], [qd])["cstar"][0]
        assert abs(c - 0.5 * dH * qd ** 2) < 1e-8 * max(abs(c), Hc * qd ** 2 * 1e-3)
    # the closed form really depends on q (I0 not axisymmetric, CoM off the axis)
    values = [onelink_closed_form(q)[0] for q in np.linspace(0, np.pi, 7)]
    assert max(values) - min(values) > 1e-3


@pytest.mark.parametrize("path", MODEL_FILES, ids=MODEL_IDS)
@pytest.mark.req("SBMS-DYN-008")
def test_jacobians_reproduce_end_effector_velocity(path):
    """J qd (base fixed) and J* qd (zero momentum) equal the end-effector velocity computed
    from the forward kinematics (complex step) and from the last body's velocity."""
    m = load(path)
    rng = np.random.default_rng(18)
    for _ in range(10):
        q, qd = random_state(m, rng)
        out = ref.evaluate(m, q, qd)
        kin = ref.kinematics(m, q)
        dp = np.imag(ref.kinematics(m, q + 1j * H * qd).p_ee) / H
        kin, rdot, omega = body_velocities(m, q, qd, np.zeros(6))
        v_fixed = np.concatenate([dp, omega[m.n]])
        assert rel(out["J"] @ qd, v_fixed) < 1e-13
        tw = out["base_twist"]
        kin, rdot, omega = body_velocities(m, q, qd, tw)
        v_ee = tw[:3] + np.cross(tw[3:], kin.p_ee) + dp
        v_last = rdot[m.n] + np.cross(omega[m.n], kin.p_ee - kin.r[m.n])
        assert rel(out["Jstar"] @ qd, np.concatenate([v_ee, omega[m.n]])) < 1e-12
        assert rel(v_last, v_ee) < 1e-12


@pytest.mark.parametrize("path", MODEL_FILES, ids=MODEL_IDS)
@pytest.mark.req("SBMS-DYN-008", "SBMS-MAN-001")
def test_ellipsoid_radii_are_singular_values_of_eq7(path):
    m = load(path)
    rng = np.random.default_rng(19)
    q, _ = random_state(m, rng)
    out = ref.evaluate(m, q)
    for key, Jac, Hm in (("", out["Jstar"], out["Hstar"]), ("_fixed", out["J"], out["Hstar"]),
                         ("_fixed_base", out["J"], out["Hq"])):
        r, U = out["radii" + key], out["axes" + key]
        A = (Jac @ np.linalg.inv(Hm))[:3]
        assert np.all(np.diff(r) >= 0)
        assert rel(U @ np.diag(r ** 2) @ U.T, A @ A.T) < 1e-12
        assert rel(U.T @ U, np.eye(3)) < 1e-14
    if m.n < 3:
        assert np.all(out["radii"][:3 - m.n] == 0.0)


def classic_elbow_variant():
    """table1 with joint 3 parallel to joint 2 (y) and every link along z at q = 0."""
    src = json.loads((MODELS_DIR / "table1.json").read_text())
    along_z = {"inertia": [[1, 0, 0], [0, 1, 0], [0, 0, 0.1]], "a": [0, 0, 0.5], "b": [0, 0, 0.5]}
    src = copy.deepcopy(src)
    for i in (2, 4, 5):
        src["links"][i].update(along_z)
    src["links"][2]["axis"] = [0, 1, 0]
    return validate(src)


def coupling_grid(m, npts=37):
    """(H*)_21 and (H*)_31 over q2, q3 in [-pi, pi] (other joints at 0), shape (npts, npts)."""
    g = np.linspace(-np.pi, np.pi, npts)
    h21 = np.empty((npts, npts))
    h31 = np.empty((npts, npts))
    for a, q2 in enumerate(g):
        for b, q3 in enumerate(g):
            q = np.zeros(m.n)
            q[1], q[2] = q2, q3
            Hs = ref.hstar(m, q)
            h21[a, b], h31[a, b] = Hs[1, 0], Hs[2, 0]
    return h21, h31


@pytest.mark.req("SBMS-DYN-008")
def test_table1_couplings_vary_with_q2_and_q3():
    """Figs. 3-4: (H*)_21 and (H*)_31 vary with both q2 and q3 for table1, and vanish
    identically for a classic elbow (joint 2 parallel to joint 3, masses on the link lines)."""
    h21, h31 = coupling_grid(model("table1"))
    for h in (h21, h31):
        assert np.ptp(h) > 1.0
        assert np.max(np.ptp(h, axis=0)) > 0.5   # along q2
        assert np.max(np.ptp(h, axis=1)) > 0.5   # along q3
    c21, c31 = coupling_grid(classic_elbow_variant(), 13)
    assert np.max(np.abs(c21)) < 1e-12 and np.max(np.abs(c31)) < 1e-12
