"""Software-in-the-loop with the single-precision controller: sbms-controller-float (the
controller node built with sbms_real = float, mk/float_app.mk) against the double plant,
over LCM in a private network namespace, checked from the recorded log.

One lockstep run of the paper's trajectory (q0 = 0 -> q_d = [0.3 0.2 0.1 0.6 0.5 0.4] rad
in 10 s, exact model, wn = 20 rad/s, 1 kHz, 1 ms RK4 plant step) with 0.5 s of hold
instead of 2 s: the float fixed point is reached well within it (the final error is the
same as after 2 s), and the run stays short.

Bounds, in units of float's eps (1.19e-7) times the trajectory scale (the largest joint
excursion, 0.6 rad), i.e. EPS_SCALE = 7.2e-8 rad. Measured with this run:
  - max |q - q_ref| along the trajectory 5.4e-8 rad (0.75 EPS_SCALE); the double controller
    gives 4.2e-8 (the sample-and-hold of the law) and the two plant trajectories differ by
    at most 5.4e-8 rad. The float controller's own reference is up to 4.4e-7 rad off the
    exact quintic near the end of the motion (cancellation in the polynomial), but that
    error changes from sample to sample and the 20 rad/s loop averages it out. The bound,
    10 EPS_SCALE = 7.2e-7 rad, holds even if the plant followed that reference error
    exactly (4.4e-7 + 4.2e-8), and leaves a factor of 13 over the measurement.
  - final error 8.0e-9 rad: HOLD settles where the float-rounded q equals the float-rounded
    q_goal, within about one ulp of q_goal; bound 2 EPS_SCALE = 1.4e-7 rad.
  - momentum drift 2e-14 of the largest link momentum (the plant's integrator; torques
    are internal forces whatever their precision): test_sil's 1e-9.

Skipped, with the reason, when a network namespace cannot be made or the programs have not
been built.
"""

import numpy as np
import pytest

from sbms_tools.lcmlog import read_log
from sbms_tools.model import load as load_model
from test_sil import BIN, MODEL, MOMENTUM_DRIFT_REL, _missing, _ns_ok, _ns_reason, _run, needs_namespace

FLOAT_CONTROLLER = BIN / "sbms-controller-float"

pytestmark = pytest.mark.skipif(bool(_missing) or not FLOAT_CONTROLLER.exists(),
                                reason="not built: " + ", ".join(_missing + ([] if FLOAT_CONTROLLER.exists()
                                                                              else [FLOAT_CONTROLLER.name]))
                                       + " (run make)")

GOAL_RAD = np.array([0.3, 0.2, 0.1, 0.6, 0.5, 0.4])
TRAJ_S = 10.0
DURATION_S = 10.5

FLOAT_EPS = float(np.finfo(np.float32).eps)                  # 1.19e-7
EPS_SCALE = FLOAT_EPS * float(np.max(np.abs(GOAL_RAD)))      # 7.2e-8 rad
MAX_ERROR_ALONG_RAD = 10 * EPS_SCALE                         # measured 5.4e-8
FINAL_ERROR_RAD = 2 * EPS_SCALE                              # measured 8.0e-9


@pytest.fixture(scope="module")
def float_run(tmp_path_factory):
    """The float controller on the paper's trajectory, lockstep over UDP:
    (status, summary, procs, log)."""
    if not _ns_ok:
        pytest.skip(f"no private network namespace: {_ns_reason}")
    runs = tmp_path_factory.mktemp("float_runs")
    status, run_dir, summary, procs = _run(runs, "paper_float", "--duration", str(DURATION_S),
                                           "--traj-duration", str(TRAJ_S),
                                           "--controller-bin", str(FLOAT_CONTROLLER))
    log = read_log(run_dir / "paper_float.lcmlog")
    return status, summary, procs, log


@needs_namespace
@pytest.mark.req("SBMS-SIL-005")
def test_sil_float_controller_runs_and_exits_cleanly(float_run):
    status, summary, procs, _ = float_run
    assert status == 0, procs.get("error")
    for name in ("plant", "controller", "logger"):
        assert procs[name]["exit_code"] == 0, (name, procs[name]["stderr_tail"])
        assert procs[name]["stopped_by"] is None, name
    ctl = procs["controller"]
    assert ctl["argv"][0] == str(FLOAT_CONTROLLER)
    assert ctl["summary"]["real"] == "float"                   # really the single-precision build
    assert ctl["summary"]["exit"] == "plant-done"
    assert summary["ok"]


@needs_namespace
@pytest.mark.req("SBMS-SIL-005")
def test_sil_float_controller_tracks_the_paper_trajectory(float_run):
    summary, log = float_run[1], float_run[3]
    tr = summary["tracking"]
    assert tr["reference"]["duration_s"] == pytest.approx(TRAJ_S)
    assert np.allclose(tr["reference"]["q_goal_rad"], GOAL_RAD)
    assert tr["max_along_trajectory_all_rad"] <= MAX_ERROR_ALONG_RAD
    assert tr["final_all_rad"] <= FINAL_ERROR_RAD
    # the same from the log, against the quintic rebuilt here in double
    t = log.state["t"]
    x = np.clip(t / TRAJ_S, 0.0, 1.0)[:, None]
    q_ref = GOAL_RAD * x ** 3 * (10 - 15 * x + 6 * x ** 2)
    err = np.abs(q_ref - log.state["q"])
    assert np.max(err[t <= TRAJ_S]) <= MAX_ERROR_ALONG_RAD
    assert np.max(err[-1]) <= FINAL_ERROR_RAD
    assert t[-1] == pytest.approx(DURATION_S)
    assert np.max(np.abs(log.state["q"][-1])) > 0.59            # it did go to q_d


@needs_namespace
@pytest.mark.req("SBMS-SIL-005")
def test_sil_float_controller_has_no_faults(float_run):
    summary, procs = float_run[1], float_run[2]
    f = summary["faults"]
    assert f["command_faults_seen"] == []
    assert f["saturated_commands"] == 0
    assert f["commands_per_mode"] == {"tracking": 10000, "hold": 500}
    ctl = procs["controller"]["summary"]
    assert ctl["faults_seen"] == 0
    c = ctl["controller"]
    assert c["guard_trips"] == 0 and c["law_failures"] == 0 and c["fault_entries"] == 0
    assert c["goals_accepted"] == 1 and c["goals_rejected"] == 0
    assert summary["momentum"]["linear_drift_rel"] <= MOMENTUM_DRIFT_REL
    assert summary["momentum"]["angular_drift_rel"] <= MOMENTUM_DRIFT_REL


@needs_namespace
@pytest.mark.req("SBMS-SIL-005")
def test_sil_float_commands_are_finite_and_within_limits(float_run):
    log = float_run[3]
    model = load_model(MODEL)
    cmd, st = log.command, log.state
    assert cmd["tau"].shape == (10500, 6)
    assert np.array_equal(cmd["state_seq"], st["seq"][:-1])    # one answer per state
    assert np.array_equal(cmd["seq"], np.arange(cmd["seq"].size))
    assert np.all(np.isfinite(cmd["tau"]))
    assert np.all(np.abs(cmd["tau"]) <= model.tau_max)
    assert np.max(np.abs(cmd["tau"])) > 0.1                     # it did push
    assert np.all(np.isfinite(st["q"])) and np.all(np.isfinite(st["qd"]))
    assert np.all((st["q"] >= model.q_min) & (st["q"] <= model.q_max))
    assert np.all(np.abs(st["qd"]) <= model.qd_max)
