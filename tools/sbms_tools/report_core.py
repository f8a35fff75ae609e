"""Computations behind the validation report (sbms_tools.report): every number it prints.

The paper's analyses are evaluated with the firmware core through `sbms-eval`
(docs/design.md#5-sbms-eval-the-core-as-a-command): all points of one analysis go
down one pipe to one process. The reference model
(sbms_tools.reference) supplies what the core does not output (H_q, the ellipsoid axes, the
kinematics for drawings) and the values the core is checked against.

  CoreBatch          collects sbms-eval inputs, runs them in one process, returns arrays
  paper_analyses     Figs. 2-5 and c* of the paper, with the core (table1)
  free_vs_fixed      H*_q against H_q, the three ellipsoids, base rotation along the path
  core_vs_reference  relative errors of the core against the reference on random samples
  model_geometry     joint and CoM positions for the arm drawings
"""

import numpy as np

from . import compare, reference

PAPER_Q_FIG5 = np.array([0.0, np.pi / 2, 0.0, 0.0, np.pi / 2, 0.0])
"""The configuration of the paper's Fig. 5 ellipsoid (rad)."""

PAPER_RADII = np.array([0.0077, 0.0204, 0.177])
"""The ellipsoid radii printed in the paper's text (m/s^2, ascending)."""

PAPER_CSTAR = np.array([0.75, 0.375, 0.75, 0.375])
"""The 'C coriolis' line printed in the paper (four numbers for six joints)."""

PAPER_QD_CSTAR = 0.5
"""The paper's c* example: q = 0, qd = 0.5 for every joint (rad/s)."""

PAPER_GOAL = np.array([0.3, 0.2, 0.1, 0.6, 0.5, 0.4])
"""The paper's goal configuration q_d of Figs. 8-9 (rad), reached from q0 = 0."""

PAPER_DURATION_S = 10.0
"""Duration of the paper's joint motion (Fig. 8), s."""

COMPARED = ("Hstar", "cstar", "Jstar", "radii")
"""The quantities whose error distributions the report plots."""


class CoreError(RuntimeError):
    """sbms-eval could not be run, or returned an error line where none was expected."""


class CoreBatch:
    """Inputs for one sbms-eval process: add() them, run() once, then read the results.

    add() returns a slice into the output list; run() sends every line down one pipe to
    `sbms-eval --model FILE` and stacks each key of the outputs into a numpy array.
    """

    def __init__(self, eval_spec, model_path):
        self.eval_spec = eval_spec
        self.model_path = model_path
        self.inputs = []
        self.out = None

    def add(self, q, qd=None, base_twist=None):
        """Queue rows of q (k, n) (and qd, base_twist); returns the slice of their outputs."""
        q = np.atleast_2d(np.asarray(q, np.float64))
        start = len(self.inputs)
        for i, row in enumerate(q):
            line = {"q": row.tolist()}
            if qd is not None:
                line["qd"] = np.atleast_2d(qd)[i if np.ndim(qd) > 1 else 0].tolist()
            if base_twist is not None:
                line["base_twist"] = np.atleast_2d(base_twist)[
                    i if np.ndim(base_twist) > 1 else 0].tolist()
            self.inputs.append(line)
        return slice(start, len(self.inputs))

    def run(self):
        """Evaluate every queued input in one process; returns {key: array (lines, ...)}."""
        try:
            outputs, status = compare.run_eval(self.eval_spec, self.model_path, self.inputs)
        except compare.EvalError as exc:
            raise CoreError(str(exc)) from None
        bad = [(i, o["error"]) for i, o in enumerate(outputs) if "error" in o]
        if bad or status != 0:
            first = bad[0] if bad else (-1, f"exit status {status}")
            raise CoreError(f"sbms-eval --model {self.model_path}: {len(bad)} error lines, "
                            f"first at line {first[0]}: {first[1]}")
        self.out = {k: np.array([o[k] for o in outputs], np.float64)
                    for k in reference.EVAL_KEYS}
        return self.out

    def get(self, key, sl):
        """Results of one key for the inputs of one add() call."""
        return self.out[key][sl]


def quintic(q0, q1, duration_s, t_s):
    """The quintic rest-to-rest path of the core's traj module (firmware/include/sbms/traj.h):
    q, qd at the times t_s (k,), each (k, n)."""
    x = np.clip(np.asarray(t_s, np.float64) / duration_s, 0.0, 1.0)[:, None]
    s = 10 * x**3 - 15 * x**4 + 6 * x**5
    ds = (30 * x**2 - 60 * x**3 + 30 * x**4) / duration_s
    dq = np.asarray(q1, np.float64) - np.asarray(q0, np.float64)
    return q0 + dq * s, dq * ds


def quat_mul(a, b):
    """Hamilton product of quaternions (w, x, y, z)."""
    aw, av = a[0], a[1:]
    bw, bv = b[0], b[1:]
    return np.concatenate([[aw * bw - av @ bv], aw * bv + bw * av + np.cross(av, bv)])


def quat_exp(phi):
    """Unit quaternion of the rotation vector phi (rad)."""
    angle = float(np.linalg.norm(phi))
    if angle < 1e-300:
        return np.array([1.0, 0.0, 0.0, 0.0])
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * phi / angle])


def quat_to_rot(qt):
    """Rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = qt
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def quat_angle_deg(qt):
    """Rotation angle of a unit quaternion in degrees, in [0, 180]."""
    return float(np.degrees(2.0 * np.arccos(min(1.0, abs(float(qt[0]))))))


def integrate_attitude(t_s, twist):
    """Base attitude and CoM position from sampled base twists [v0; w0] (base frame).

    The attitude quaternion q_I_b obeys q' = 1/2 q (x) (0, w0); each step applies the exact
    rotation of the interval's mean angular rate, q_{k+1} = q_k (x) exp(dt (w_k + w_{k+1})/2)
    (second order in dt). The base CoM position integrates R_I_b v0 by the trapezoid rule.
    Returns quaternions (k, 4), rotation angles (k,) deg and positions (k, 3) m, starting at
    the identity and the origin.
    """
    k = len(t_s)
    quats = np.zeros((k, 4))
    quats[0] = [1.0, 0.0, 0.0, 0.0]
    pos = np.zeros((k, 3))
    v_prev = twist[0, :3]
    for i in range(1, k):
        dt = t_s[i] - t_s[i - 1]
        w_mid = 0.5 * (twist[i - 1, 3:] + twist[i, 3:])
        quats[i] = quat_mul(quats[i - 1], quat_exp(w_mid * dt))
        quats[i] /= np.linalg.norm(quats[i])
        v_now = quat_to_rot(quats[i]) @ twist[i, :3]
        pos[i] = pos[i - 1] + 0.5 * dt * (v_prev + v_now)
        v_prev = v_now
    angles = np.array([quat_angle_deg(qt) for qt in quats])
    return quats, angles, pos


def paper_analyses(eval_spec, model_path, model, grid):
    """The paper's Figs. 2-5 and its c* example, evaluated with the core in one process.

    grid: points per axis of the (q2, q3) grid of Figs. 3-4 over [-pi, pi]^2; Fig. 2 uses
    10 (grid - 1) + 1 points of q2 over [-pi, pi]. Every H*_q entry is also computed with the
    reference, to state how far the core's figures are from it.
    """
    n = model.n
    batch = CoreBatch(eval_spec, model_path)

    # Fig. 2: (H*_q)11 against q2, the other joints at 0
    q2_line = np.linspace(-np.pi, np.pi, 10 * (grid - 1) + 1)
    q_line = np.zeros((q2_line.size, n))
    q_line[:, 1] = q2_line
    s_line = batch.add(q_line)

    # Figs. 3-4: (H*_q)21 and (H*_q)31 over (q2, q3)
    axis = np.linspace(-np.pi, np.pi, grid)
    Q2, Q3 = np.meshgrid(axis, axis, indexing="ij")
    q_grid = np.zeros((grid * grid, n))
    q_grid[:, 1] = Q2.ravel()
    q_grid[:, 2] = Q3.ravel()
    s_grid = batch.add(q_grid)

    # Fig. 5 and the c* example
    s_fig5 = batch.add(PAPER_Q_FIG5)
    s_cstar = batch.add(np.zeros(n), qd=np.full(n, PAPER_QD_CSTAR))
    out = batch.run()

    sym_rows = np.isclose(np.cos(axis), 1.0, atol=1e-12) | np.isclose(np.cos(axis), -1.0,
                                                                      atol=1e-12)
    H_line = batch.get("Hstar", s_line)
    H_grid = batch.get("Hstar", s_grid)
    ref_line = np.array([reference.hstar(model, q) for q in q_line])
    ref_grid = np.array([reference.hstar(model, q) for q in q_grid])

    def rel(core, ref):
        return float(np.max(np.abs(core - ref)) / max(np.max(np.abs(ref)), 1e-300))

    ref5 = reference.evaluate(model, PAPER_Q_FIG5)
    qd_c = np.full(n, PAPER_QD_CSTAR)
    ref_c = reference.evaluate(model, np.zeros(n), qd_c)
    # the same arm with the base welded: joint rows of the full bias at zero base twist
    c_fixed = reference.bias_full(model, np.zeros(n), qd_c, np.zeros(6))[6:]
    radii5 = batch.get("radii", s_fig5)[0]
    cstar = batch.get("cstar", s_cstar)[0]
    return {
        "lines": len(batch.inputs),
        "fig2": {"q2": q2_line, "H11": H_line[:, 0, 0],
                 "rel_err_vs_ref": rel(H_line[:, 0, 0], ref_line[:, 0, 0])},
        "fig34": {"q2": Q2, "q3": Q3,
                  "H21": H_grid[:, 1, 0].reshape(grid, grid),
                  "H31": H_grid[:, 2, 0].reshape(grid, grid),
                  "rel_err_vs_ref_21": rel(H_grid[:, 1, 0], ref_grid[:, 1, 0]),
                  "rel_err_vs_ref_31": rel(H_grid[:, 2, 0], ref_grid[:, 2, 0]),
                  "step_deg": float(np.degrees(axis[1] - axis[0])),
                  # (H*_q)31 on the rows q2 = 0, +-pi (mirror-symmetric arm), if on the grid
                  "H31_sym_max": float(np.max(np.abs(
                      H_grid[:, 2, 0].reshape(grid, grid)[sym_rows]))) if sym_rows.any()
                  else float("nan")},
        "fig5": {"q": PAPER_Q_FIG5, "radii": radii5, "radii_ref": ref5["radii"],
                 "axes_ref": ref5["axes"],
                 "radii_fixed": batch.get("radii_fixed", s_fig5)[0],
                 "radii_fixed_ref": ref5["radii_fixed"],
                 "radii_fixed_base_ref": ref5["radii_fixed_base"],
                 "axes_fixed_ref": ref5["axes_fixed"],
                 "axes_fixed_base_ref": ref5["axes_fixed_base"],
                 "ee": batch.get("ee", s_fig5)[0],
                 "rel_err_radii": float(np.max(np.abs(radii5 - ref5["radii"])
                                               / ref5["radii"])),
                 "paper": PAPER_RADII},
        "cstar": {"qd": qd_c, "core": cstar, "ref": ref_c["cstar"],
                  "christoffel": ref_c["cstar_christoffel"], "fixed_base": c_fixed,
                  "rel_err": float(np.max(np.abs(cstar - ref_c["cstar"]))
                                   / max(np.max(np.abs(ref_c["cstar"])), 1e-300)),
                  "paper": PAPER_CSTAR},
        "Hstar_q0": batch.get("Hstar", s_cstar)[0],
        "out": out,
    }


def base_rotation(eval_spec, model_path, model, points, q_goal=PAPER_GOAL,
                  duration_s=PAPER_DURATION_S):
    """How much the free base turns while the joints follow the quintic q0 = 0 -> q_goal.

    The core gives the zero-momentum base twist at `points` instants of the path (one
    process); the attitude is integrated by quaternions (integrate_attitude). The same
    integration with every other sample estimates the integration error.
    """
    t = np.linspace(0.0, duration_s, points)
    q, qd = quintic(np.zeros(model.n), q_goal, duration_s, t)
    batch = CoreBatch(eval_spec, model_path)
    sl = batch.add(q, qd=qd)
    batch.run()
    twist = batch.get("base_twist", sl)
    quats, angles, pos = integrate_attitude(t, twist)
    half_q, half_angles, half_pos = integrate_attitude(t[::2], twist[::2])
    # the twist is linear in qd: an independent check of the core's twist at the midpoint
    mid = points // 2
    kin = reference.kinematics(model, q[mid])
    tw_ref = reference.zero_momentum_twist(reference.momentum_matrices(model, kin), qd[mid])
    final = quats[-1]
    axis = final[1:] / max(np.linalg.norm(final[1:]), 1e-300)
    return {
        "t": t, "q": q, "qd": qd, "twist": twist, "quats": quats, "angles_deg": angles,
        "pos": pos, "final_angle_deg": float(angles[-1]),
        "final_axis": axis * np.sign(final[0]) if final[0] != 0 else axis,
        "final_quat": final,
        "max_angle_deg": float(np.max(angles)),
        "final_pos": pos[-1], "final_pos_norm": float(np.linalg.norm(pos[-1])),
        "integration_err_deg": float(abs(angles[-1] - half_angles[-1])),
        "peak_rate_deg_s": float(np.degrees(np.max(np.linalg.norm(twist[:, 3:], axis=1)))),
        "twist_rel_err_mid": float(np.max(np.abs(twist[mid] - tw_ref))
                                   / max(np.max(np.abs(tw_ref)), 1e-300)),
        "points": points, "duration_s": duration_s, "q_goal": np.asarray(q_goal),
    }


def reference_fast(model, q, qd):
    """reference.evaluate at zero momentum without its second c* route (Christoffel symbols,
    an independent check the comparison does not need); same values, a few times faster."""
    kin = reference.kinematics(model, np.asarray(q, np.float64))
    twist = reference.zero_momentum_twist(reference.momentum_matrices(model, kin),
                                          np.asarray(qd, np.float64))
    return reference.evaluate(model, q, qd, twist)


def core_vs_reference(eval_spec, model_path, model, samples, seed):
    """The core against the reference on random samples (the draws of sbms_tools.compare).

    q ~ U[-pi, pi]^n, qd ~ U[-1, 1]^n, zero momentum; all samples in one sbms-eval process.
    Errors are compare.rel_error (norm-wise relative, with its floor for c*) for every key of
    docs/design.md#5-sbms-eval-the-core-as-a-command. Also keeps, per sample, the
    reference H_q, H*_q and the three sets
    of ellipsoid radii for the free-floating against fixed-base statistics.
    """
    inputs = compare.draw_samples(model.n, samples, seed)
    batch = CoreBatch(eval_spec, model_path)
    for s in inputs:
        batch.add(s["q"], qd=s["qd"])
    out = batch.run()
    errors = {k: np.zeros(samples) for k in reference.EVAL_KEYS}
    extras = {"Hq": [], "Hstar": [], "radii": [], "radii_fixed": [], "radii_fixed_base": []}
    for i, s in enumerate(inputs):
        ref = reference_fast(model, s["q"], s["qd"])
        core = {k: out[k][i] for k in reference.EVAL_KEYS}
        for k in reference.EVAL_KEYS:
            errors[k][i] = compare.rel_error(k, core, ref, s["qd"])
        for k in extras:
            extras[k].append(ref[k])
    return {"model": model.name, "path": str(model_path), "n": model.n, "samples": samples,
            "seed": seed, "errors": errors,
            "q": np.array([s["q"] for s in inputs]), "qd": np.array([s["qd"] for s in inputs]),
            "core": out, "ref": {k: np.array(v) for k, v in extras.items()}}


def hstar_vs_hq(cmp_table1, Hstar_q0, Hq_q0):
    """Diagonal ratios (H*_q)_ii / (H_q)_ii at q = 0 and over the random samples, and the
    spectrum of H_q - H*_q (positive semidefinite: the Schur complement removes a PSD term).
    H*_q is the core's; H_q, which the core does not output, the reference's."""
    Hs = cmp_table1["core"]["Hstar"]
    Hq = cmp_table1["ref"]["Hq"]
    diag = np.einsum("kii->ki", Hs) / np.einsum("kii->ki", Hq)
    gap_eigs = np.array([np.linalg.eigvalsh(a - b) for a, b in zip(Hq, Hs)])
    return {"ratio_q0": np.diag(Hstar_q0) / np.diag(Hq_q0),
            "ratio_min": diag.min(axis=0), "ratio_median": np.median(diag, axis=0),
            "ratio_max": diag.max(axis=0), "ratios": diag,
            "gap_min_eig": float(gap_eigs.min()),
            "gap_min_eig_rel": float(gap_eigs.min() / np.max(np.abs(Hq))),
            "samples": len(Hs)}


def ellipsoid_stats(cmp_table1):
    """Volume (radii product) and largest-radius ratios of the three ellipsoids over the
    random samples: J* (free-floating), J with H*_q (literal eq. 7), J with H_q (base fixed).
    Samples where the fixed-base ellipsoid is flat to rounding are left out of the ratios."""
    core = cmp_table1["core"]
    fb = cmp_table1["ref"]["radii_fixed_base"]
    vol = {"radii": np.prod(core["radii"], axis=1),
           "radii_fixed": np.prod(core["radii_fixed"], axis=1),
           "radii_fixed_base": np.prod(fb, axis=1)}
    ok = vol["radii_fixed_base"] > 1e-12 * np.max(vol["radii_fixed_base"])
    return {
        "vol_ratio_free_median": float(np.median(vol["radii"][ok] / vol["radii_fixed_base"][ok])),
        "vol_ratio_literal_median": float(np.median(vol["radii_fixed"][ok]
                                                    / vol["radii_fixed_base"][ok])),
        "max_ratio_free_median": float(np.median(core["radii"][ok, 2] / fb[ok, 2])),
        "max_ratio_literal_median": float(np.median(core["radii_fixed"][ok, 2] / fb[ok, 2])),
        "free_larger_frac": float(np.mean(vol["radii"][ok] > vol["radii_fixed_base"][ok])),
        "samples": int(np.sum(ok)),
    }


def model_geometry(model, q):
    """Points of the arm drawing at q (base frame): base CoM, joints, CoMs, end effector,
    in chain order, plus the joint axes z_i (unit, base frame)."""
    kin = reference.kinematics(model, np.asarray(q, np.float64))
    chain = [kin.r[0]]
    for i in range(1, model.n + 1):
        chain += [kin.p[i], kin.r[i]]
    chain.append(kin.p_ee)
    return {"chain": np.array(chain), "joints": kin.p[1:], "coms": kin.r,
            "axes": kin.z[1:], "ee": kin.p_ee}
