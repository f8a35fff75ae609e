"""Figures of the validation report (sbms_tools.report), written as PNG files.

Each function takes the arrays computed in sbms_tools.report_core and a path, draws one
figure with matplotlib (Agg backend, no display needed) and returns the path.
"""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402
from mpl_toolkits.mplot3d import Axes3D  # noqa: E402,F401  (registers the 3-D projection)

DPI = 100
"""Resolution of every PNG (small files for the repository page)."""

ERR_FLOOR = 1e-18
"""Errors below this (exact zeros included) are drawn at this value on the log axis."""


def _save(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def fig2(q2, H11, path):
    """(H*_q)11 against q2, the other joints at 0 (the paper's Fig. 2)."""
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    ax.plot(np.degrees(q2), H11, color="C0")
    ax.set_xlabel("q2 (deg)")
    ax.set_ylabel("(H*_q)11 (kg m²)")
    ax.set_title("Fig. 2: inertia seen by joint 1 against q2 (core, table1)")
    ax.set_xlim(-180, 180)
    ax.set_xticks(np.arange(-180, 181, 60))
    ax.grid(True, alpha=0.4)
    return _save(fig, path)


def surface(q2, q3, H, label, title, path):
    """A coupling inertia over the (q2, q3) grid as a 3-D surface (the paper's Figs. 3-4)."""
    fig = plt.figure(figsize=(6.4, 5.0))
    ax = fig.add_subplot(projection="3d")
    # every grid point is a vertex; the facets are not antialiased (smaller PNG, no seams)
    surf = ax.plot_surface(np.degrees(q2), np.degrees(q3), H, cmap="viridis",
                           rstride=1, cstride=1, linewidth=0, antialiased=False)
    ax.set_xlabel("q2 (deg)")
    ax.set_ylabel("q3 (deg)")
    ax.set_zlabel(label + " (kg m²)", labelpad=2)
    ax.set_xticks(np.arange(-180, 181, 90))
    ax.set_yticks(np.arange(-180, 181, 90))
    ax.set_title(title)
    ax.view_init(elev=28, azim=-130)
    ax.set_box_aspect(None, zoom=0.9)   # room for the z label
    fig.colorbar(surf, ax=ax, shrink=0.6, pad=0.1, label=label + " (kg m²)")
    return _save(fig, path)


def _ellipsoid_mesh(radii, axes, center, k=40):
    """Surface points of {center + axes diag(radii) u : |u| = 1}."""
    u = np.linspace(0, 2 * np.pi, k)
    v = np.linspace(0, np.pi, k // 2)
    sphere = np.stack([np.outer(np.cos(u), np.sin(v)), np.outer(np.sin(u), np.sin(v)),
                       np.outer(np.ones_like(u), np.cos(v))])
    pts = np.einsum("ij,jab->iab", axes @ np.diag(radii), sphere)
    return [pts[i] + center[i] for i in range(3)]


def _equal_box(ax, pts):
    """Equal scales on the three axes around the given points (m, 3)."""
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    mid, half = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo)) * 1.05 + 1e-12
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_box_aspect((1, 1, 1))


def fig5(radii, axes, path, paper=None):
    """The translational acceleration ellipsoid of eq. (7) in 3-D with its principal axes."""
    fig = plt.figure(figsize=(6.4, 5.2))
    ax = fig.add_subplot(projection="3d")
    X, Y, Z = _ellipsoid_mesh(radii, axes, np.zeros(3))
    ax.plot_surface(X, Y, Z, color="C0", alpha=0.35, linewidth=0.2, edgecolor="C0")
    for k in range(3):
        d = axes[:, k] * radii[k]
        ax.plot([-d[0], d[0]], [-d[1], d[1]], [-d[2], d[2]], color=f"C{k + 1}", lw=2,
                label=f"radius {radii[k]:.4f} m/s²")
    _equal_box(ax, np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1))
    ax.set_xlabel("ẍ (m/s²)")
    ax.set_ylabel("ÿ (m/s²)")
    ax.set_zlabel("z̈ (m/s²)")
    title = "Fig. 5: end-effector acceleration ellipsoid, ‖τ‖ = 1 N m"
    if paper is not None:
        title += "\n(paper's radii: " + ", ".join(f"{r:g}" for r in paper) + ")"
    ax.set_title(title, fontsize=10)
    ax.legend(loc="upper left", fontsize=8)
    ax.view_init(elev=22, azim=-60)
    return _save(fig, path)


def ellipsoids_compared(sets, path, zoom_first=2):
    """Several ellipsoids (label, radii, axes) at one configuration: on the left the first
    `zoom_first` of them at their own scale, on the right all of them."""
    fig = plt.figure(figsize=(10.0, 5.0))
    for panel, subset in enumerate((sets[:zoom_first], sets)):
        ax = fig.add_subplot(1, 2, panel + 1, projection="3d")
        pts = []
        for k, (label, radii, axes) in enumerate(subset):
            X, Y, Z = _ellipsoid_mesh(radii, axes, np.zeros(3), k=32)
            ax.plot_wireframe(X, Y, Z, color=f"C{k}", linewidth=0.5, alpha=0.8,
                              label=f"{label}: " + ", ".join(f"{r:.3f}" for r in radii))
            pts.append(np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1))
        _equal_box(ax, np.vstack(pts))
        ax.set_xlabel("ẍ (m/s²)")
        ax.set_ylabel("ÿ (m/s²)")
        ax.set_zlabel("z̈ (m/s²)")
        ax.legend(loc="upper left", fontsize=7)
        ax.view_init(elev=22, azim=-60)
        ax.set_box_aspect(None, zoom=0.9)
    fig.suptitle("Translational ellipsoids at q = [0 π/2 0 0 π/2 0] (radii in m/s²)",
                 fontsize=10)
    return _save(fig, path)


def diag_ratios(ratios, ratio_q0, path):
    """Box plot of (H*_q)_ii / (H_q)_ii per joint over random q, with the q = 0 values."""
    n = ratios.shape[1]
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    ax.boxplot(ratios, positions=np.arange(1, n + 1), whis=(0, 100), widths=0.5)
    ax.plot(np.arange(1, n + 1), ratio_q0, "o", color="C3", label="q = 0")
    ax.set_xlabel("joint i")
    ax.set_ylabel("(H*_q)ii / (H_q)ii")
    ax.set_ylim(0, 1.05)
    ax.set_title(f"Free-floating over fixed-base joint inertia ({ratios.shape[0]} random q)")
    ax.grid(True, axis="y", alpha=0.4)
    ax.legend(loc="lower right")
    return _save(fig, path)


def base_rotation(t, angles_deg, twist, pos, path):
    """Base rotation angle, base angular velocity and base CoM displacement along the path."""
    fig, axs = plt.subplots(3, 1, figsize=(6.4, 6.4), sharex=True)
    axs[0].plot(t, angles_deg, color="C0")
    axs[0].set_ylabel("rotation (deg)")
    axs[0].set_title("Base motion caused by the joint motion q = 0 → q_d (core twist)",
                     fontsize=10)
    for k, name in enumerate("xyz"):
        axs[1].plot(t, np.degrees(twist[:, 3 + k]), label=f"ω0{name}")
        axs[2].plot(t, 1e3 * pos[:, k], label=f"r0{name}")
    axs[1].set_ylabel("ω0 (deg/s, base)")
    axs[2].set_ylabel("base CoM (mm, inertial)")
    axs[2].set_xlabel("t (s)")
    for ax in axs:
        ax.grid(True, alpha=0.4)
    axs[1].legend(fontsize=8, ncol=3)
    axs[2].legend(fontsize=8, ncol=3)
    return _save(fig, path)


def error_histograms(results, quantities, path):
    """Histograms of log10 relative error, one panel per quantity, one line per model."""
    fig, axs = plt.subplots(2, 2, figsize=(8.0, 5.8))
    bins = np.linspace(-18, -10, 49)
    for ax, key in zip(axs.ravel(), quantities):
        for k, res in enumerate(results):
            e = np.log10(np.maximum(res["errors"][key], ERR_FLOOR))
            ax.hist(np.clip(e, bins[0], bins[-1]), bins=bins, histtype="step", lw=1.3,
                    color=f"C{k}", label=f"{res['model']} (n={res['n']})")
        ax.axvline(np.log10(np.finfo(float).eps), color="k", ls=":", lw=1)
        ax.set_title(key)
        ax.set_xlabel("log10 relative error")
        ax.set_ylabel("samples")
    axs[0, 0].legend(fontsize=7)
    fig.suptitle("Core (sbms-eval) against reference, random q and qd (dotted: machine eps)",
                 fontsize=10)
    return _save(fig, path)


def arm(geoms, titles, path):
    """3-D line drawings of the arm (base CoM, joints, CoMs, end effector) side by side."""
    fig = plt.figure(figsize=(10.0, 5.0))
    allpts = np.vstack([g["chain"] for g in geoms])
    for k, (g, title) in enumerate(zip(geoms, titles)):
        ax = fig.add_subplot(1, len(geoms), k + 1, projection="3d")
        c = g["chain"]
        ax.plot(c[:, 0], c[:, 1], c[:, 2], color="0.3", lw=2)
        ax.scatter(*g["joints"].T, color="C0", s=30, label="joints")
        ax.scatter(*g["coms"][1:].T, color="C1", marker="s", s=20, label="link CoMs")
        ax.scatter(*g["coms"][0], color="C3", marker="s", s=60, label="base CoM")
        ax.scatter(*g["ee"], color="C2", marker="*", s=80, label="end effector")
        for i, (p, z) in enumerate(zip(g["joints"], g["axes"])):
            ax.quiver(*p, *(0.35 * z), color="C0", lw=1, arrow_length_ratio=0.3)
            ax.text(*(p + 0.12), str(i + 1), fontsize=8)
        _equal_box(ax, allpts)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
        ax.set_title(title, fontsize=10)
        ax.view_init(elev=20, azim=-55)
        if k == 0:
            ax.legend(loc="upper left", fontsize=7)
    return _save(fig, path)
