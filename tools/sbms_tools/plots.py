"""PNG plots of a SIL run from its LCM log (matplotlib, no display needed).

  joints.png        desired vs actual joint angles (the paper's Fig. 9)
  tracking_error.png |q_ref - q| per joint, log scale
  torques.png       commanded torques with their limits
  base.png          base attitude (rotation vector from the start) and CoM position: the
                    coupling the paper is about; the attitude the core's momentum model
                    predicts is drawn over the plant's
  conservation.png  linear / angular momentum drift and energy balance
  timing.png        controller compute time and wake-up lateness per cycle

Command line:  python -m sbms_tools.plots LOG --model MODEL --out-dir DIR [--goal ..]
               [--traj-duration S]
"""

import argparse
import os
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .lcmlog import read_log  # noqa: E402
from .model import load as load_model  # noqa: E402
from .summary import quat_rotvec, summarize  # noqa: E402


def _grid(n):
    cols = 3 if n > 4 else 2 if n > 1 else 1
    rows = int(np.ceil(n / cols))
    return rows, cols


def _save(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)


def plot_joints(log, series, out):
    st, n = log.state, log.n
    rows, cols = _grid(n)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 2.8 * rows), squeeze=False, sharex=True)
    tr = series.get("tracking")
    for j in range(n):
        ax = axes[j // cols][j % cols]
        ax.plot(st["t"], st["q"][:, j], label="actual (plant)", lw=1.6)
        if tr is not None:
            ax.plot(tr[0], tr[1][:, j], "--", label="desired", lw=1.2)
        ax.set_title(f"joint {j + 1}")
        ax.set_ylabel("q (rad)")
        ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    for k in range(n, rows * cols):
        axes[k // cols][k % cols].axis("off")
    axes[0][0].legend(loc="best", fontsize=8)
    fig.suptitle("Desired vs actual joint trajectories (cf. the paper's Fig. 9)")
    return _save(fig, out / "joints.png")


def plot_tracking_error(log, series, out):
    tr = series.get("tracking")
    fig, ax = plt.subplots(figsize=(8, 4))
    if tr is not None:
        t, _, err = tr
        for j in range(log.n):
            ax.semilogy(t, np.maximum(np.abs(err[:, j]), 1e-18), lw=1, label=f"joint {j + 1}")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("|q_ref - q| (rad)")
    ax.set_title("Tracking error")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, ncol=3)
    return _save(fig, out / "tracking_error.png")


def plot_torques(log, model, out):
    cmd = log.command
    t = cmd["state_utime"] * 1e-6
    fig, ax = plt.subplots(figsize=(8, 4))
    for j in range(log.n):
        ax.plot(t, cmd["tau"][:, j], lw=1, label=f"joint {j + 1}")
    lim = np.asarray(model.tau_max, float)
    if np.all(np.isfinite(lim)):
        ax.axhline(np.max(lim), color="k", ls=":", lw=0.8)
        ax.axhline(-np.max(lim), color="k", ls=":", lw=0.8)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("tau (N m)")
    ax.set_title("Commanded joint torques")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, ncol=3)
    return _save(fig, out / "torques.png")


def plot_base(log, series, out):
    st = log.state
    rv = quat_rotvec(st["quat_I_b"][0], st["quat_I_b"])
    dp = st["p_I_b"] - st["p_I_b"][0]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for k, name in enumerate("xyz"):
        a1.plot(st["t"], rv[:, k], lw=1.4, label=f"plant {name}")
    att = series.get("attitude")
    if att is not None:
        t, quat_pred, _ = att
        rvp = quat_rotvec(st["quat_I_b"][0], quat_pred)
        for k, name in enumerate("xyz"):
            a1.plot(t, rvp[:, k], "--", lw=1, color="k", label="core (eq. 3)" if k == 0 else None)
    a1.set_ylabel("base rotation vector (rad)")
    a1.set_title("Base attitude and position: the reaction to the arm's motion")
    a1.grid(True, alpha=0.3)
    a1.legend(fontsize=8, ncol=4)
    for k, name in enumerate("xyz"):
        a2.plot(st["t"], dp[:, k], lw=1.4, label=name)
    a2.set_xlabel("t (s)")
    a2.set_ylabel("base CoM displacement (m)")
    a2.grid(True, alpha=0.3)
    a2.legend(fontsize=8, ncol=3)
    return _save(fig, out / "base.png")


def plot_conservation(log, series, out):
    t, dP, dL, bal = series["conservation"]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    a1.semilogy(t, np.maximum(dP, 1e-20), lw=1, label="|P(t) - P(0)| (N s)")
    a1.semilogy(t, np.maximum(dL, 1e-20), lw=1, label="|L(t) - L(0)| (N m s)")
    a1.set_ylabel("momentum drift, inertial")
    a1.set_title("Conservation")
    a1.grid(True, which="both", alpha=0.3)
    a1.legend(fontsize=8)
    a2.plot(t, bal, lw=1)
    a2.set_xlabel("t (s)")
    a2.set_ylabel("T - T0 - W (J)")
    a2.grid(True, alpha=0.3)
    return _save(fig, out / "conservation.png")


def plot_timing(log, out):
    tel = log.telemetry
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6))
    a1.plot(np.arange(tel["compute_us"].size), tel["compute_us"], ".", ms=1.5, label="compute")
    a1.plot(np.arange(tel["lateness_us"].size), tel["lateness_us"], ".", ms=1.5, label="lateness")
    a1.set_yscale("symlog", linthresh=1.0)
    a1.set_xlabel("cycle")
    a1.set_ylabel("us")
    a1.set_title("Controller loop timing")
    a1.grid(True, alpha=0.3)
    a1.legend(fontsize=8, markerscale=6)
    for name in ("compute_us", "lateness_us"):
        x = tel[name][np.isfinite(tel[name])]
        if x.size and np.max(x) > 0:
            a2.hist(np.maximum(x, 1e-3), bins=np.logspace(-3, np.log10(max(np.max(x), 1e-2)) + 0.1, 80),
                    histtype="step", label=name)
    a2.set_xscale("log")
    a2.set_yscale("log")
    a2.set_xlabel("us")
    a2.set_ylabel("cycles")
    a2.grid(True, alpha=0.3)
    a2.legend(fontsize=8)
    return _save(fig, out / "timing.png")


def make_plots(log, model, series, out_dir):
    """Writes every plot into out_dir; returns the file names."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    from .task_plots import motion_gif
    files = [plot_joints(log, series, out), plot_tracking_error(log, series, out),
             plot_torques(log, model, out), plot_base(log, series, out),
             plot_conservation(log, series, out), plot_timing(log, out)]
    gif = motion_gif(log, model, out)      # the whole system, inertial frame
    return files + ([gif] if gif is not None else [])


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m sbms_tools.plots", description=__doc__.split("\n")[0])
    ap.add_argument("log")
    ap.add_argument("--model", required=True)
    ap.add_argument("--out-dir", required=True)
    ap.add_argument("--prefix", default=None)
    ap.add_argument("--goal", default=None)
    ap.add_argument("--traj-duration", type=float, default=None)
    ap.add_argument("--gen-py", default=None)
    a = ap.parse_args(argv)
    log = read_log(a.log, prefix=a.prefix, gen_py=a.gen_py)
    model = load_model(a.model)
    scen = {"goal_rad": [float(x) for x in a.goal.split(",")] if a.goal else None,
            "traj_duration_s": a.traj_duration}
    _, series = summarize(log, model, scen, details=True)
    for f in make_plots(log, model, series, a.out_dir):
        print(os.path.relpath(f))
    return 0


if __name__ == "__main__":
    sys.exit(main())
