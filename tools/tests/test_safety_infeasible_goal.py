"""Goals that pass the limit check but need more torque than the joints have, and motions
that cannot be followed: at the node (sbms-sil: the controller's node layer and the plant
node in one process, lockstep, the paper's table1 arm with 20 N m joints).

Before: goal [1, -1, 1, -1, 1, -1] rad in 2 s was accepted, saturated 19 962 of 20 000
cycles and the arm left its limits (q up to 9 rad, qd 52 rad/s) with no FAULT.
"""

import json
import subprocess

import numpy as np
import pytest

from sbms_tools import REPO_ROOT, rig
from sbms_tools import reference as ref
from sbms_tools.lcmlog import read_log
from sbms_tools.model import load

BIN = rig.BIN_DIR                      # SBMS_BIN_DIR overrides it
MODEL = REPO_ROOT / "models" / "table1.json"
pytestmark = pytest.mark.skipif(not (BIN / "sbms-sil").exists(), reason="not built (run make)")

GOAL = "1,-1,1,-1,1,-1"
TAU_MAX, MARGIN = 20.0, 0.8
Q_LIMIT = 3.1


def sbms_sil(*args, log=None):
    argv = [str(BIN / "sbms-sil"), "--model", str(MODEL), *args]
    if log is not None:
        argv += ["--log", str(log), "--prefix", "SIL_"]
    r = subprocess.run(argv, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def feedforward_peak(goal, T, samples=64):
    """The independent reference (tools/sbms_tools/reference.py): the largest |tau_j| of
    H*_q qdd_d + c*(q_d, qd_d) (zero momentum) along the rest-to-rest quintic from 0, at the
    same evenly spaced samples the controller checks. Returns (joint, |tau|)."""
    m = load(MODEL)
    q1 = np.asarray(goal, float)
    best = (-1, 0.0)
    for t in np.linspace(0.0, T, samples):
        x = t / T
        s, ds, dds = 10 * x**3 - 15 * x**4 + 6 * x**5, 30 * x**2 * (1 - x)**2 / T, 60 * x * (1 - x) * (1 - 2 * x) / T**2
        q, qd, qdd = q1 * s, q1 * ds, q1 * dds
        tau = ref.hstar(m, q) @ qdd + ref.cstar_kane(m, q, qd)
        j = int(np.argmax(np.abs(tau)))
        if abs(tau[j]) > best[1]:
            best = (j, float(abs(tau[j])))
    return best


@pytest.mark.req("SBMS-GOAL-004")
def test_goal_needing_more_torque_than_the_joints_have_is_rejected_with_the_reason(tmp_path):
    out = sbms_sil("--duration", "3", "--goal", GOAL, "--traj-duration", "2", log=tmp_path / "a.lcmlog")
    c = out["controller"]
    assert c["controller"]["goals_accepted"] == 0 and c["controller"]["goals_infeasible"] == 1
    v = c["goal"]
    assert v["status"] == "infeasible"
    assert v["tau_allowed_Nm"] == pytest.approx(MARGIN * TAU_MAX)
    assert v["tau_needed_Nm"] > v["tau_allowed_Nm"]
    # the torque it names is the one the independent reference model gives for that plan
    joint, tau = feedforward_peak([1, -1, 1, -1, 1, -1], 2.0)
    assert v["joint"] == joint and v["tau_needed_Nm"] == pytest.approx(tau, rel=1e-5)   # the summary prints 6 digits
    # tau_ff scales as 1/T^2: the shortest feasible duration follows from the peak
    assert v["min_duration_s"] == pytest.approx(2.0 * np.sqrt(v["tau_needed_Nm"] / v["tau_allowed_Nm"]), rel=1e-6)
    # the arm was not moved: zero torque (IDLE), it stays at rest
    log = read_log(tmp_path / "a.lcmlog")
    assert np.max(np.abs(log.command["tau"])) == 0.0
    assert np.max(np.abs(log.state["q"])) == 0.0
    assert c["faults_seen"] & 0x0020                      # BAD_GOAL reported


@pytest.mark.req("SBMS-GOAL-004", "SBMS-CTL-006")
def test_the_same_goal_at_its_feasible_duration_converges_without_saturating(tmp_path):
    first = sbms_sil("--duration", "3", "--goal", GOAL, "--traj-duration", "2")
    t_min = first["controller"]["goal"]["min_duration_s"]
    T = float(np.ceil(t_min * 10) / 10)                  # the next 0.1 s above it
    out = sbms_sil("--duration", str(T + 2), "--goal", GOAL, "--traj-duration", str(T), log=tmp_path / "b.lcmlog")
    c = out["controller"]["controller"]
    assert c["goals_accepted"] == 1 and c["saturated_cycles"] == 0 and c["aborts"] == 0
    log = read_log(tmp_path / "b.lcmlog")
    assert np.max(np.abs(log.command["tau"])) <= TAU_MAX
    q_final = log.state["q"][-1]
    np.testing.assert_allclose(q_final, [1, -1, 1, -1, 1, -1], atol=1e-4)


@pytest.mark.req("SBMS-SUP-007")
def test_a_motion_that_saturates_persistently_is_aborted_to_a_controlled_stop(tmp_path):
    """A plant 4x heavier than the controller's model: the paper's motion in 3 s (feasible
    for the model) saturates; the controller aborts and brakes to HOLD where it stopped."""
    m = json.loads(MODEL.read_text())
    for link in m["links"]:
        link["mass"] *= 4.0
        link["inertia"] = [[4.0 * x for x in row] for row in link["inertia"]]
    heavy = tmp_path / "heavy.json"
    heavy.write_text(json.dumps(m))
    out = sbms_sil("--plant-model", str(heavy), "--duration", "8", "--goal", "0.3,0.2,0.1,0.6,0.5,0.4",
                   "--traj-duration", "3", log=tmp_path / "c.lcmlog")
    c = out["controller"]
    assert c["controller"]["goals_accepted"] == 1 and c["controller"]["aborts"] == 1
    assert c["final_mode"] == "hold" and c["faults_seen"] & 0x1000      # ABORTED
    log = read_log(tmp_path / "c.lcmlog")
    tau = log.command["tau"]
    assert np.all(np.isfinite(tau)) and np.max(np.abs(tau)) <= TAU_MAX
    # stopped and held: at the end every joint is at rest and inside its limits
    assert np.max(np.abs(log.state["qd"][-1])) < 0.05
    assert np.max(np.abs(log.state["q"])) < Q_LIMIT
    # the stop came soon after the saturation began: fewer than 0.5 s of saturated cycles
    assert c["controller"]["saturated_cycles"] < 500
