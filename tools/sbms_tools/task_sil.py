"""Task-space SIL scenarios, in-process (bin/sbms-sil, lockstep with the exact model):

  reach      table1: the end effector moves 0.2 m along a straight inertial line in 8 s,
             attitude held, while the base turns and drifts under it (zero momentum)
  reach-rns  arm7, position only, the same kind of line flown twice: plain resolved
             acceleration and the reaction null space; the base rotation ratio and the
             joint-speed and torque cost
  singular   table1: a line between the poses of q_2 = +0.15 and q_2 = -0.15, which crosses
             the pose task's singularity at q_2 = 0: the controller rejects it at acceptance

    python -m sbms_tools.task_sil --scenario reach [--runs-dir runs] [--no-plots]

Writes runs/<scenario>/: the LCM log(s), summary.json (the aims and what was measured),
ee_path.png, base_attitude.png and motion.gif. Exit status 0 when every aim is met, 1 if
not, 2 for bad arguments.
"""

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

REPO_DIR = Path(__file__).resolve().parents[2]
DIR = np.array([0.6, -0.48, 0.64])
"""Unit direction of the reach lines (inertial frame)."""

AIMS = {"ee_err_path_m": 1e-4, "ee_err_end_m": 1e-6, "base_rot_pred_vs_meas_rad": 1e-6, "rns_ratio": 10.0}

SCENARIOS = {
    "reach": {"model": "table1", "q0": [0.3, 0.2, 0.1, 0.6, 0.5, 0.4], "dp": list(0.2 * DIR),
              "hold_attitude": True, "T": 8.0, "runs": {"reach": False}},
    "reach-rns": {"model": "arm7", "q0": [0.4, -0.6, 0.5, 0.9, -0.4, 0.6, 0.2], "dp": list(0.2 * DIR),
                  "hold_attitude": False, "T": 8.0, "runs": {"plain": False, "rns": True}},
    "singular": {"model": "table1", "q0": [0.3, 0.15, 0.1, 0.6, 0.5, 0.4],
                 "goal_at": [0.3, -0.15, 0.1, 0.6, 0.5, 0.4], "hold_attitude": True, "T": 8.0,
                 "runs": {"singular": False}},
}
SETTLE_S = 2.0   # the controller's default ee_settle_s
TAIL_S = 1.0     # HOLD after the motion


def sil_argv(bindir, sc, rns, log_path):
    argv = [str(Path(bindir) / "sbms-sil"), "--model", str(REPO_DIR / "models" / f"{sc['model']}.json"),
            "--q0", ",".join(repr(float(x)) for x in sc["q0"]), "--traj-duration", repr(sc["T"]),
            "--duration", repr(sc["T"] + SETTLE_S + TAIL_S), "--wn", "20", "--log", str(log_path)]
    if "goal_at" in sc:
        argv += ["--ee-goal-at", ",".join(repr(float(x)) for x in sc["goal_at"])]
    else:
        argv += ["--ee-goal", ",".join(repr(float(x)) for x in sc["dp"])]
    if sc["hold_attitude"]:
        argv.append("--ee-hold-attitude")
    if rns:
        argv.append("--ee-rns")
    return argv


def measure(log, summary):
    """The numbers of one run from its log and the controller's summary."""
    from .task_plots import base_angle
    tel, st = log.telemetry, log.state
    on = tel["task"] == 1
    goal = summary["controller"]["goal"]
    out = {"verdict": goal["status"], "base_rot_pred_rad": goal.get("base_rot_pred_rad"),
           "sigma_min_pred": goal.get("radius_min"), "final_mode": summary["controller"]["final_mode"],
           "tracked_cycles": int(np.sum(on))}
    meas = base_angle(st["quat_I_b"])
    out["base_rot_max_meas_rad"] = float(np.max(meas))
    out["base_rot_end_meas_rad"] = float(meas[-1])
    tau = log.command["tau"]
    out["tau_peak_Nm"] = float(np.max(np.abs(tau))) if len(tau) else 0.0
    out["tau_rms_Nm"] = float(np.sqrt(np.mean(tau ** 2))) if len(tau) else 0.0
    out["qd_peak_rad_s"] = float(np.max(np.abs(st["qd"]))) if len(st["qd"]) else 0.0
    if np.any(on):
        t_on = tel["t"][on]
        T = float(summary.get("_T", 0.0))
        path = t_on <= t_on[0] + T
        out["ee_err_path_max_m"] = float(np.max(tel["ee_err"][on][path]))
        out["ee_err_end_m"] = float(tel["ee_err"][on][-1])
        out["ee_att_err_end_rad"] = float(tel["ee_att_err"][on][-1])
        out["base_rot_pred_vs_meas_path_rad"] = float(np.max(np.abs(tel["base_rot_pred_now"][on]
                                                                    - tel["base_rot_meas"][on])))
        out["base_rot_meas_end_of_motion_rad"] = float(tel["base_rot_meas"][on][-1])
        out["base_rot_pred_vs_meas_end_rad"] = abs(float(goal["base_rot_pred_rad"]) -
                                                   float(tel["base_rot_meas"][on][-1]))
        out["sigma_min_flown"] = float(np.min(tel["sigma"][on]))
    return out


def aims(name, runs):
    """Which aims each scenario has and whether they are met."""
    res = {}
    if name in ("reach", "reach-rns"):
        for k, r in runs.items():
            res[f"{k}: accepted"] = r["verdict"] == "accepted"
            res[f"{k}: EE error along the path <= 1e-4 m"] = r.get("ee_err_path_max_m", 1.0) <= AIMS["ee_err_path_m"]
            res[f"{k}: EE error at the end <= 1e-6 m"] = r.get("ee_err_end_m", 1.0) <= AIMS["ee_err_end_m"]
            # the prediction is in floats of the message (9 significant digits in the
            # summary): compare it with the measured rotation at the end of the motion
            res[f"{k}: base rotation predicted within 1e-6 rad"] = \
                r.get("base_rot_pred_vs_meas_end_rad", 1.0) <= AIMS["base_rot_pred_vs_meas_rad"]
    if name == "reach-rns":
        ratio = runs["plain"]["base_rot_max_meas_rad"] / max(runs["rns"]["base_rot_max_meas_rad"], 1e-300)
        res["RNS: >= 10x less base rotation"] = ratio >= AIMS["rns_ratio"]
    if name == "singular":
        r = runs["singular"]
        res["rejected as singular at acceptance"] = r["verdict"] == "singular"
        res["no motion (zero torque, IDLE)"] = r["tau_peak_Nm"] == 0.0 and r["final_mode"] == "idle"
    return res


def run(argv=None):
    """Runs one scenario; returns (exit status, run directory, summary or None)."""
    ap = argparse.ArgumentParser(prog="python -m sbms_tools.task_sil", description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", required=True, choices=sorted(SCENARIOS))
    ap.add_argument("--runs-dir", default=str(REPO_DIR / "runs"))
    ap.add_argument("--bin-dir", default=os.environ.get("SBMS_BIN_DIR", str(REPO_DIR / "build" / "host" / "bin")))
    ap.add_argument("--gen-py", default=str(REPO_DIR / "build" / "host" / "gen" / "py"))
    ap.add_argument("--no-plots", dest="plots", action="store_false")
    ap.add_argument("--quiet", action="store_true")
    try:
        a = ap.parse_args(argv)
    except SystemExit as exc:
        return (2 if exc.code else 0), None, None
    from .lcmlog import read_log
    from .model import load as load_model
    sc = SCENARIOS[a.scenario]
    run_dir = Path(a.runs_dir) / a.scenario
    run_dir.mkdir(parents=True, exist_ok=True)
    model = load_model(REPO_DIR / "models" / f"{sc['model']}.json")
    runs, logs = {}, {}
    for label, rns in sc["runs"].items():
        log_path = run_dir / f"{label}.lcmlog"
        argv_sil = sil_argv(a.bin_dir, sc, rns, log_path)
        p = subprocess.run(argv_sil, capture_output=True, text=True, timeout=600)
        if p.returncode != 0:
            print(f"task_sil: {' '.join(argv_sil)}: status {p.returncode}: {p.stderr.strip()}", file=sys.stderr)
            return 1, run_dir, None
        summary = json.loads(p.stdout)
        summary["_T"] = sc["T"]
        log = read_log(log_path, gen_py=a.gen_py)
        runs[label] = measure(log, summary)
        runs[label]["argv"] = argv_sil[1:]
        logs[label] = log
    result = {"scenario": a.scenario, "description": __doc__.split("\n\n")[1].strip(), "model": sc["model"],
              "runs": runs, "aims": aims(a.scenario, runs)}
    if a.scenario == "reach-rns":
        p, r = runs["plain"], runs["rns"]
        result["rns_comparison"] = {
            "base_rotation_ratio": p["base_rot_max_meas_rad"] / max(r["base_rot_max_meas_rad"], 1e-300),
            "qd_peak_ratio": r["qd_peak_rad_s"] / p["qd_peak_rad_s"],
            "tau_peak_ratio": r["tau_peak_Nm"] / p["tau_peak_Nm"],
            "tau_rms_ratio": r["tau_rms_Nm"] / p["tau_rms_Nm"]}
    result["ok"] = all(result["aims"].values())
    if a.plots:
        from .task_plots import motion_gif, plot_base_attitude, plot_ee_path
        main_label = "rns" if a.scenario == "reach-rns" else next(iter(sc["runs"]))
        files = [plot_ee_path(logs[main_label], run_dir),
                 plot_base_attitude(logs[main_label], run_dir, runs=logs if len(logs) > 1 else None),
                 motion_gif(logs[main_label], model, run_dir)]
        if a.scenario == "reach-rns":
            files.append(motion_gif(logs["plain"], model, run_dir, name="motion_plain.gif"))
        result["plots"] = [f.name for f in files if f is not None]
    with open(run_dir / "summary.json", "w") as f:
        json.dump(result, f, indent=2)
    if not a.quiet:
        print(f"task_sil: {run_dir}/ ok={result['ok']}")
        for k, v in runs.items():
            keys = ("verdict", "ee_err_path_max_m", "ee_err_end_m", "base_rot_pred_rad",
                    "base_rot_meas_end_of_motion_rad", "base_rot_max_meas_rad", "sigma_min_pred",
                    "qd_peak_rad_s", "tau_peak_Nm", "tau_rms_Nm")
            print(f"  {k}: " + ", ".join(f"{key} {v[key]:.4g}" if isinstance(v.get(key), float)
                                         else f"{key} {v.get(key)}" for key in keys if key in v))
        if "rns_comparison" in result:
            print("  RNS vs plain: " + ", ".join(f"{k} {v:.4g}" for k, v in result["rns_comparison"].items()))
        for k, v in result["aims"].items():
            print(f"  [{'ok' if v else 'MISSED'}] {k}")
    return (0 if result["ok"] else 1), run_dir, result


def main(argv=None):
    return run(argv)[0]


if __name__ == "__main__":
    sys.exit(main())
