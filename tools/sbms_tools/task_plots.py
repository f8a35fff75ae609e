"""Pictures of a SIL run in the inertial frame: the end-effector path desired vs flown
(3-D), the base attitude predicted at acceptance vs measured, and an animation of the whole
system (base as a box, links as segments, inertial axes) as motion.gif.

The link positions come from the reference model's own kinematics (reference.kinematics)
at the logged q, placed with the logged base pose: nothing of the C core is drawn.
"""

from pathlib import Path

import numpy as np

from . import reference


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _rot(quat):
    return reference.quat_to_rot(np.asarray(quat, float))


def base_angle(quat_series):
    """Rotation angle of each attitude relative to the first (rad), by atan2 of the
    relative quaternion conj(q0) q (accurate for small angles too)."""
    q0 = np.asarray(quat_series[0], float)
    q0 = q0 / np.linalg.norm(q0)
    q = np.asarray(quat_series, float)
    q = q / np.linalg.norm(q, axis=1)[:, None]
    w = q0[0] * q[:, 0] + q[:, 1:] @ q0[1:]
    v = q0[0] * q[:, 1:] - q[:, :1] * q0[1:] - np.cross(q0[1:], q[:, 1:])
    return 2.0 * np.arctan2(np.linalg.norm(v, axis=1), np.abs(w))


def plot_ee_path(log, out, title="end-effector path (inertial frame)"):
    """3-D desired vs flown EE path, and the error along it; returns the file."""
    plt = _plt()
    tel = log.telemetry
    on = tel["task"] == 1
    fig = plt.figure(figsize=(10, 4.5))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    des, pos = tel["ee_des"][on], tel["ee_pos"][on]
    if len(des):
        ax.plot(des[:, 0], des[:, 1], des[:, 2], "k--", lw=2, label="desired (straight line)")
        ax.plot(pos[:, 0], pos[:, 1], pos[:, 2], "C1", lw=1, label="flown")
        ax.scatter(*des[0], color="C2", label="start")
        ax.scatter(*des[-1], color="C3", label="goal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    a2 = fig.add_subplot(1, 2, 2)
    if len(des):
        a2.semilogy(tel["t"][on], np.maximum(tel["ee_err"][on], 1e-18), label="|p_d - p| (m)")
        if np.any(tel["ee_att_err"][on] > 0):
            a2.semilogy(tel["t"][on], np.maximum(tel["ee_att_err"][on], 1e-18), label="attitude error (rad)")
    a2.axhline(1e-4, color="r", ls=":", lw=1, label="aim along the path 1e-4 m")
    a2.axhline(1e-6, color="m", ls=":", lw=1, label="aim at the end 1e-6 m")
    a2.set_xlabel("t (s)")
    a2.grid(True, alpha=0.3)
    a2.legend(fontsize=7)
    fig.tight_layout()
    path = Path(out) / "ee_path.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_base_attitude(log, out, runs=None):
    """Base rotation predicted at acceptance vs measured (and their difference);
    runs: optional {label: log} to overlay several runs (the RNS comparison)."""
    plt = _plt()
    runs = runs or {"": log}
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    for k, (label, lg) in enumerate(runs.items()):
        tel = lg.telemetry
        on = tel["task"] == 1
        meas = base_angle(lg.state["quat_I_b"])
        a1.plot(lg.state["t"], np.degrees(meas), f"C{k}", lw=1.5, label=f"{label} measured (plant)".strip())
        if np.any(on):
            a1.plot(tel["t"][on], np.degrees(tel["base_rot_pred_now"][on]), f"C{k}--", lw=1,
                    label=f"{label} predicted at acceptance".strip())
            d = np.abs(tel["base_rot_pred_now"][on] - tel["base_rot_meas"][on])
            a2.semilogy(tel["t"][on], np.maximum(d, 1e-16), f"C{k}", lw=1, label=label or None)
    a1.set_ylabel("base rotation (deg)")
    a1.grid(True, alpha=0.3)
    a1.legend(fontsize=7)
    a2.set_ylabel("|predicted - measured| (rad)")
    a2.set_xlabel("t (s)")
    a2.grid(True, alpha=0.3)
    if len(runs) > 1:
        a2.legend(fontsize=7)
    fig.tight_layout()
    path = Path(out) / "base_attitude.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _box_edges(half):
    c = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    edges = []
    for i in range(8):
        for j in range(i + 1, 8):
            if np.sum(np.abs(c[i] - c[j]) > 1e-12) == 1:
                edges.append((c[i], c[j]))
    return edges


def motion_gif(log, model, out, frames=60, fps=12, name="motion.gif"):
    """The whole system in the inertial frame as an animated GIF; returns the file (None
    if the log has no states)."""
    plt = _plt()
    from matplotlib.animation import FuncAnimation, PillowWriter
    st = log.state
    if len(st["t"]) < 2:
        return None
    idx = np.unique(np.linspace(0, len(st["t"]) - 1, frames).round().astype(int))
    # the base as a box whose size follows its inertia (a uniform box of its mass)
    I0 = np.diag(np.asarray(model.inertia[0], float))
    m0 = float(model.mass[0])
    dims = np.sqrt(np.maximum(6.0 / m0 * (np.sum(I0) / 2 - I0), 1e-6))
    edges = _box_edges(dims / 2)
    pts_all, boxes, ees = [], [], []
    for i in idx:
        kin = reference.kinematics(model, st["q"][i])
        R = _rot(st["quat_I_b"][i])
        p0 = st["p_I_b"][i]
        chain = [kin.p[j] for j in range(1, model.n + 1)] + [kin.p_ee]
        pts = np.array([p0 + R @ np.zeros(3)] + [p0 + R @ c for c in chain])
        pts_all.append(pts)
        boxes.append([(p0 + R @ a, p0 + R @ b) for a, b in edges])
        ees.append(pts[-1])
    allp = np.vstack([np.vstack(pts_all)] + [np.array(b).reshape(-1, 3) for b in boxes] + [np.zeros((1, 3))])
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    mid, span = (lo + hi) / 2, float(np.max(hi - lo)) * 0.55 + 0.1
    fig = plt.figure(figsize=(4.2, 4.2))
    ax = fig.add_subplot(projection="3d")

    def draw(k):
        ax.cla()
        ax.set_xlim(mid[0] - span, mid[0] + span)
        ax.set_ylim(mid[1] - span, mid[1] + span)
        ax.set_zlim(mid[2] - span, mid[2] + span)
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        ax.set_zlabel("z")
        L = span * 0.4
        for axis, c in zip(np.eye(3), ("r", "g", "b")):
            ax.plot([0, L * axis[0]], [0, L * axis[1]], [0, L * axis[2]], c, lw=1)
        for a, b in boxes[k]:
            ax.plot(*zip(a, b), color="0.4", lw=1)
        p = pts_all[k]
        ax.plot(p[:, 0], p[:, 1], p[:, 2], "o-", color="C0", lw=2, ms=3)
        tr = np.array(ees[: k + 1])
        ax.plot(tr[:, 0], tr[:, 1], tr[:, 2], "C1", lw=1)
        ax.set_title(f"t = {st['t'][idx[k]]:.2f} s", fontsize=9)
        return []

    anim = FuncAnimation(fig, draw, frames=len(idx), blit=False)
    path = Path(out) / name
    anim.save(path, writer=PillowWriter(fps=fps), dpi=75)
    plt.close(fig)
    return path
