"""`make sil`'s verdict: ok means the run met its aims (tools/sbms_tools/sil_aims.py), each
aim printed with its figure and verdict, the goal's verdict printed with its reason.

Before: a goal rejected as infeasible, a motion aborted at once and a real-time run ending
0.412 rad from its goal all printed ok=True (exit 0), with "tracking ... nan rad"; the
reason for the rejection was only in processes.json. The runs here are in-process
(SIL_MODE=inproc: lockstep, simulated time), so every figure is deterministic."""

import json
import math
import os
import subprocess
from pathlib import Path

import pytest

from sbms_tools import sil_aims

REPO = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("SBMS_BIN_DIR", REPO / "build" / "host" / "bin"))
needs_sil = pytest.mark.skipif(not os.access(BIN / "sbms-sil", os.X_OK), reason="sbms-sil not built (make)")


def make_sil(tmp_path, *assignments):
    """`make sil VAR=...` from the repository root, the runs under tmp_path."""
    r = subprocess.run(["make", "--no-print-directory", "sil", "SIL_MODE=inproc", "SIL_ARGS=--no-plots "
                        f"--runs-dir {tmp_path}", *assignments], cwd=REPO, capture_output=True, text=True,
                       timeout=600)
    return r


def summary(tmp_path, name):
    return json.loads((tmp_path / name / "summary.json").read_text())


@needs_sil
@pytest.mark.req("SBMS-SIL-007")
def test_rejected_goal_is_not_ok_and_its_reason_is_printed(tmp_path):
    # the goal of test_safety_infeasible_goal.py: joint 3 (index 2) needs 99.05 N m > 16 N m
    r = make_sil(tmp_path, "SIL_NAME=infeasible", "SIL_GOAL=1,-1,1,-1,1,-1", "SIL_TRAJ_DURATION=2",
                 "SIL_DURATION=3")
    assert r.returncode != 0, r.stdout
    assert "goal: rejected: infeasible: joint 2 needs 99.05 N m > 16 N m; feasible in >= 4.98 s" in r.stdout
    assert "sil: ok=False" in r.stdout
    s = summary(tmp_path, "infeasible")
    assert s["ok"] is False and s["accounting_ok"] is True
    failed = {a["aim"] for a in s["aims"] if not a["ok"]}
    # never tracked: the tracking figures are missing, and a missing figure fails its aim
    assert failed == {"goal accepted", "max joint error along the trajectory", "final joint error"}


@needs_sil
@pytest.mark.req("SBMS-SIL-007")
def test_aborted_motion_is_not_ok(tmp_path):
    # a plant 4x heavier than the model: persistent saturation aborts the motion
    m = json.loads((REPO / "models" / "table1.json").read_text())
    for link in m["links"]:
        link["mass"] *= 4.0
        link["inertia"] = [[4.0 * x for x in row] for row in link["inertia"]]
    heavy = tmp_path / "heavy.json"
    heavy.write_text(json.dumps(m))
    r = make_sil(tmp_path, "SIL_NAME=heavy", f"SIL_PLANT_MODEL={heavy}", "SIL_TRAJ_DURATION=3",
                 "SIL_DURATION=5")
    assert r.returncode != 0, r.stdout
    s = summary(tmp_path, "heavy")
    aim = {a["aim"]: a for a in s["aims"]}
    assert aim["FAULT entries + aborts"]["figure"] >= 1 and not aim["FAULT entries + aborts"]["ok"]
    assert "aim FAULT entries + aborts:" in r.stdout and "FAILED" in r.stdout


@needs_sil
@pytest.mark.req("SBMS-SIL-007", "SBMS-SIL-008")
def test_paper_scenario_meets_its_aims_and_prints_them(tmp_path):
    r = make_sil(tmp_path, "SIL_NAME=paper")
    assert r.returncode == 0, r.stdout + r.stderr
    s = summary(tmp_path, "paper")
    aims = {a["aim"]: a for a in s["aims"]}
    # the paper's motion: the base turns by 24.33 deg, its CoM moves 86.6 mm (README)
    assert aims[f"base attitude change - {sil_aims.PAPER_BASE_ATTITUDE_RAD} rad"]["figure"] <= 1e-4
    assert aims[f"base CoM displacement - {sil_aims.PAPER_BASE_POSITION_M} m"]["figure"] <= 1e-4
    assert aims["final joint error"]["figure"] <= 1e-6
    assert all(a["ok"] for a in s["aims"]) and len(s["aims"]) == 10
    for a in s["aims"]:
        assert f"aim {a['aim']}:" in r.stdout
    assert "goal: accepted" in r.stdout and "sil: ok=True: every aim met" in r.stdout


@pytest.mark.req("SBMS-SIL-007")
def test_nan_and_far_figures_fail_their_aims():
    """A real-time run ending 0.412 rad from its goal, tracking figures nan: each aim fails."""
    base = {"scenario": {"model": "m.json", "plant_model": "m.json", "goal_rad": [0.1], "traj_duration_s": 1.0,
                         "duration_s": 2.0},
            "tracking": {"max_along_trajectory_all_rad": float("nan"), "final_all_rad": 0.412},
            "momentum": {"linear_drift_rel": 1e-15, "angular_drift_rel": float("nan")}}
    procs = {"controller": {"summary": {"goal": {"seq": 1, "status": "accepted"},
                                        "controller": {"fault_entries": 0, "aborts": 0}}}}
    aims = {a["aim"]: a for a in sil_aims.evaluate(base, procs)}
    assert aims["goal accepted"]["ok"] and aims["FAULT entries + aborts"]["ok"]
    assert not aims["max joint error along the trajectory"]["ok"]
    assert math.isnan(aims["max joint error along the trajectory"]["figure"])
    assert not aims["final joint error"]["ok"] and aims["final joint error"]["figure"] == 0.412
    assert not aims["momentum drift (rel.)"]["ok"]


@pytest.mark.req("SBMS-SIL-009")
@pytest.mark.parametrize("scenario,var", [("reach", "SIL_MODEL=models/arm7.json"),
                                          ("nominal", "SIL_GOAL=0.1,0.1,0.1,0.1,0.1,0.1")])
def test_option_fixed_by_the_scenario_is_refused(scenario, var):
    r = subprocess.run(["make", "--no-print-directory", "-s", "sil", f"SIL_SCENARIO={scenario}", var], cwd=REPO,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert f"SIL_SCENARIO={scenario} fixes its own model, goal and times, so {var.split('=')[0]} cannot" in r.stderr
