"""Software-in-the-loop: plant, controller and logger as processes over LCM in a private
network namespace, checked from the recorded log.

The paper's scenario (q0 = 0 -> q_d = [0.3 0.2 0.1 0.6 0.5 0.4] rad in 10 s, 2 s of hold)
runs once in lockstep with the exact model, wn = 20 rad/s, 1 kHz control and a 1 ms RK4
plant step; the tests then check tracking, conservation laws, the base's reaction against
the core's momentum equations, the message accounting and the shutdown. Short runs check
that lockstep is deterministic (bit-identical payloads, over UDP twice and in-process).

Skipped, with the reason, when a network namespace cannot be made (unshare --net) or the
programs have not been built.
"""

import json
import subprocess

import numpy as np
import pytest

from sbms_tools import BIN_DIR, REPO_ROOT, sil
from sbms_tools.lcmlog import read_log
from sbms_tools.summary import integrate_attitude, quat_angle

BIN = BIN_DIR
PROGRAMS = ("sbms-controller", "sbms-plant", "sbms-sil", "sbms-eval")
MODEL = REPO_ROOT / "models" / "table1.json"

_missing = [p for p in PROGRAMS if not (BIN / p).exists()]
_ns_ok, _ns_reason = sil.namespace_available() if not _missing else (False, "")

pytestmark = pytest.mark.skipif(bool(_missing), reason=f"not built: {', '.join(_missing)} (run make)")
needs_namespace = pytest.mark.skipif(not _ns_ok, reason=f"no private network namespace: {_ns_reason}")

# tolerances of the exact-model scenario (measured: ~4e-8 rad, ~1e-15 rad, ~1e-14, ~1e-15 J)
MAX_ERROR_ALONG_RAD = 1e-4
FINAL_ERROR_RAD = 1e-6
MOMENTUM_DRIFT_REL = 1e-9
ENERGY_BALANCE_REL = 1e-9
ATTITUDE_AGREEMENT_RAD = 1e-6


SHORT_GOAL = "0.075,0.05,0.025,0.15,0.125,0.1"
"""A quarter of the paper's motion: feasible within the torque margin in 1.5 s and in 1.4 s
(the paper's goal needs 45 N m in 1.5 s, more than its 20 N m joints give, and is rejected)."""


STALE, NO_STATE, OVERRUN = 0x0008, 0x0010, 0x0080


def _run(runs_dir, name, *extra):
    status, run_dir, summary = sil.run(["--name", name, "--runs-dir", str(runs_dir), "--quiet",
                                        "--no-pingpong", "--no-plots", *extra])
    procs = json.loads((run_dir / "processes.json").read_text())
    return status, run_dir, summary, procs


@pytest.fixture(scope="module")
def paper(tmp_path_factory):
    """The paper's scenario in lockstep over UDP: (status, run_dir, summary, procs, log)."""
    if not _ns_ok:
        pytest.skip(f"no private network namespace: {_ns_reason}")
    runs = tmp_path_factory.mktemp("runs")
    status, run_dir, summary, procs = _run(runs, "paper")
    log = read_log(run_dir / "paper.lcmlog", keep_raw=True)
    return status, run_dir, summary, procs, log


@pytest.fixture(scope="module")
def short_runs(tmp_path_factory):
    """Two short lockstep runs over UDP and one in-process, same scenario."""
    if not _ns_ok:
        pytest.skip(f"no private network namespace: {_ns_reason}")
    runs = tmp_path_factory.mktemp("short")
    args = ("--duration", "2", "--traj-duration", "1.5", "--goal", SHORT_GOAL)
    out = {}
    for name in ("udp_a", "udp_b"):
        out[name] = _run(runs, name, *args)
    status, run_dir, summary = sil.run(["--name", "inproc", "--runs-dir", str(runs), "--quiet", "--mode",
                                        "inproc", *args])
    out["inproc"] = (status, run_dir, summary, json.loads((run_dir / "processes.json").read_text()))
    return out


# ---- the paper's scenario ---------------------------------------------------------------

@needs_namespace
@pytest.mark.req("SBMS-NODE-004", "SBMS-SIL-001")
def test_sil_lockstep_all_processes_exit_cleanly(paper):
    status, _, summary, procs, _ = paper
    assert status == 0, procs.get("error")
    for name in ("plant", "controller", "logger"):
        assert procs[name]["exit_code"] == 0, (name, procs[name]["stderr_tail"])
        assert procs[name]["stopped_by"] is None, name
    assert procs["controller"]["summary"]["exit"] == "plant-done"
    assert procs["plant"]["summary"]["stop"] == "duration"
    assert summary["ok"]


@needs_namespace
@pytest.mark.req("SBMS-SIL-001")
def test_sil_tracking_error_with_exact_model_is_tiny(paper):
    tr = paper[2]["tracking"]
    assert tr["reference"]["duration_s"] == pytest.approx(10.0)
    assert np.allclose(tr["reference"]["q_goal_rad"], [0.3, 0.2, 0.1, 0.6, 0.5, 0.4])
    assert max(tr["max_along_trajectory_rad"]) <= MAX_ERROR_ALONG_RAD
    assert max(tr["final_rad"]) <= FINAL_ERROR_RAD
    # the controller's own view agrees with the independent reconstruction
    assert max(paper[2]["tracking_controller"]["max_rad"]) <= MAX_ERROR_ALONG_RAD


@needs_namespace
@pytest.mark.req("SBMS-SIL-001", "SBMS-IF-004")
def test_sil_tracking_error_recomputed_from_the_log(paper):
    # the quintic rebuilt here, against the plant's logged joint angles
    log = paper[4]
    t = log.state["t"]
    x = np.clip(t / 10.0, 0.0, 1.0)[:, None]
    q_ref = np.array([0.3, 0.2, 0.1, 0.6, 0.5, 0.4]) * x ** 3 * (10 - 15 * x + 6 * x ** 2)
    err = np.abs(q_ref - log.state["q"])
    assert np.max(err[t <= 10.0]) <= MAX_ERROR_ALONG_RAD
    assert np.max(err[-1]) <= FINAL_ERROR_RAD
    assert t[-1] == pytest.approx(12.0)


@needs_namespace
@pytest.mark.req("SBMS-SIL-001")
def test_sil_conserves_momentum_relative_to_largest_link_momentum(paper):
    m = paper[2]["momentum"]
    assert m["largest_link_momentum"]["linear_Ns"] > 0.1     # the arm really moved
    assert m["linear_drift_rel"] <= MOMENTUM_DRIFT_REL
    assert m["angular_drift_rel"] <= MOMENTUM_DRIFT_REL


@needs_namespace
@pytest.mark.req("SBMS-SIL-001")
def test_sil_kinetic_energy_equals_work_of_the_torques(paper):
    e = paper[2]["energy"]
    assert e["kinetic_max_J"] > 1e-3
    assert e["balance_error_rel"] <= ENERGY_BALANCE_REL


@needs_namespace
@pytest.mark.req("SBMS-SIL-001")
def test_sil_base_attitude_follows_core_momentum_equations(paper):
    """Integrates the base rate the core predicts from zero momentum (eq. 3) at the logged
    q, qd and compares the attitude with the plant's; checks on a sample that the logged
    prediction is what sbms-eval (the core) gives for those q, qd."""
    log = paper[4]
    tel, st = log.telemetry, log.state
    assert np.array_equal(tel["state_seq"], st["seq"][:-1])       # lockstep: one cycle per state
    w_pred = tel["base_twist_pred"][:, 3:6]
    quat_core = integrate_attitude(st["t"][:-1], w_pred, st["quat_I_b"][0])
    quat_plant = st["quat_I_b"][:-1]
    change = quat_angle(quat_plant[0], quat_plant)
    assert np.max(change) > 0.1                                    # the base does turn
    assert np.max(quat_angle(quat_core, quat_plant)) <= ATTITUDE_AGREEMENT_RAD

    pick = np.linspace(0, st["t"].size - 2, 40).astype(int)
    lines = "".join(json.dumps({"q": st["q"][i].tolist(), "qd": st["qd"][i].tolist()}) + "\n" for i in pick)
    r = subprocess.run([str(BIN / "sbms-eval"), "--model", str(MODEL)], input=lines, capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    twist = np.array([json.loads(line)["base_twist"] for line in r.stdout.splitlines()])
    assert np.allclose(twist, tel["base_twist_pred"][pick], rtol=1e-12, atol=1e-15)


@needs_namespace
@pytest.mark.req("SBMS-SIL-003")
def test_sil_every_message_arrives_and_is_logged(paper):
    msg = paper[2]["messages"]
    assert msg["state"]["dropped"] == 0 and msg["state"]["lost_seq_gaps"] == 0
    assert msg["command"]["dropped"] == 0
    assert msg["command"]["applied"] == msg["command"]["sent"] == 12000
    assert msg["command"]["ignored"] == 0 and msg["command"]["rejected"] == 0
    assert msg["logged"]["SBMS_STATE"] == msg["state"]["sent"] == 12001
    assert msg["telemetry"]["dropped_by_logger"] == 0


@needs_namespace
@pytest.mark.req("SBMS-IF-003", "SBMS-WDG-004")
def test_sil_commands_answer_their_states_within_limits(paper):
    log = paper[4]
    cmd = log.command
    assert np.array_equal(cmd["state_seq"], log.state["seq"][:-1])
    assert np.array_equal(cmd["seq"], np.arange(cmd["seq"].size))
    assert np.all(np.isfinite(cmd["tau"]))
    assert np.all(np.abs(cmd["tau"]) <= 20.0)                      # table1's torque limit
    f = paper[2]["faults"]
    assert f["command_faults_seen"] == []
    assert f["commands_per_mode"] == {"tracking": 10000, "hold": 2000}


# ---- determinism and the in-process runner ----------------------------------------------

@needs_namespace
@pytest.mark.req("SBMS-SIL-002")
def test_sil_lockstep_is_bit_identical_across_runs_and_transports(short_runs):
    logs = {}
    for name, (status, run_dir, _, procs) in short_runs.items():
        assert status == 0, (name, procs.get("error"))
        logs[name] = read_log(run_dir / f"{name}.lcmlog", keep_raw=True)
    a, b, c = logs["udp_a"], logs["udp_b"], logs["inproc"]
    assert len(a.raw["SBMS_STATE"]) == 2001
    for ch in ("SBMS_STATE", "SBMS_COMMAND"):
        assert a.raw[ch] == b.raw[ch], f"{ch}: two UDP runs differ"
        assert a.raw[ch] == c.raw[ch], f"{ch}: UDP and in-process runs differ"
    # telemetry carries wall-clock timings; the rest of it must match too
    for k in ("q_des", "q_err", "tau", "base_twist_pred"):
        assert np.array_equal(a.telemetry[k], c.telemetry[k])


@pytest.mark.req("SBMS-SIL-002")
def test_sil_inproc_memq_transport_matches_direct_calls(tmp_path):
    """sbms-sil over an in-process LCM (memq://, the nodes' own handlers and encode/decode)
    gives the same bytes as its direct-call path."""
    args = ["--model", str(MODEL), "--duration", "1.5", "--goal", SHORT_GOAL,
            "--traj-duration", "1.4", "--prefix", "SIL_"]
    logs = {}
    for transport in ("direct", "memq"):
        path = tmp_path / f"{transport}.lcmlog"
        r = subprocess.run([str(BIN / "sbms-sil"), *args, "--transport", transport, "--log", str(path)],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr
        out = json.loads(r.stdout)
        assert out["log_errors"] == 0 and out["exchanges"] == 1500
        assert out["controller"]["controller"]["goals_accepted"] == 1
        logs[transport] = read_log(path, keep_raw=True)
    for ch in ("SBMS_STATE", "SBMS_COMMAND"):
        assert len(logs["memq"].raw[ch]) >= 1500
        assert logs["direct"].raw[ch] == logs["memq"].raw[ch], ch


@needs_namespace
@pytest.mark.req("SBMS-NODE-004")
def test_sil_short_runs_exit_cleanly(short_runs):
    for name in ("udp_a", "udp_b"):
        procs = short_runs[name][3]
        for p in ("plant", "controller", "logger"):
            assert procs[p]["exit_code"] == 0 and procs[p]["stopped_by"] is None, (name, p)
        assert procs["controller"]["summary"]["controller"]["goals_accepted"] == 1, name
    inproc = short_runs["inproc"][3]["inproc"]
    # faster than real time in CPU time (the wall-clock factor is the host's load as much)
    assert inproc["exit_code"] == 0 and inproc["summary"]["cpu_realtime_factor"] > 1.0


@needs_namespace
@pytest.mark.req("SBMS-IF-004")
def test_sil_run_directory_has_log_summary_and_plots(short_runs):
    run_dir = short_runs["inproc"][1]
    names = {p.name for p in run_dir.iterdir()}
    for f in ("inproc.lcmlog", "summary.json", "processes.json", "joints.png", "tracking_error.png",
              "torques.png", "base.png", "conservation.png", "timing.png"):
        assert f in names
    s = json.loads((run_dir / "summary.json").read_text())
    for key in ("scenario", "duration_s", "rates", "n", "tracking", "base", "momentum", "energy", "timing",
                "messages", "faults"):
        assert key in s


@needs_namespace
@pytest.mark.req("SBMS-SIL-004", "SBMS-RT-002")
def test_sil_realtime_run_keeps_the_command_contract(tmp_path):
    """A short real-time run: clean exit, every command finite and within the limits, and
    every late or repeated answer flagged (OVERRUN / STALE_STATE) rather than silent. One
    run, whatever the host's load: the one goal is sent before the plant starts and is
    planned on its first states, so a stale spell of the host's there (SCHED_OTHER plant,
    no state for 3 periods) puts the controller in FAULT, which rejects the goal, rightly;
    then the verdict must say so (in-fault) and the flags seen must be the host's only."""
    status, run_dir, summary, procs = _run(tmp_path / "rt", "rt", "--mode", "realtime",
                                           "--duration", "1.5", "--traj-duration", "1.5", "--goal", SHORT_GOAL)
    for p in ("plant", "controller", "logger"):
        assert procs[p]["exit_code"] == 0 and procs[p]["stopped_by"] is None, (p, procs[p]["stderr_tail"])
    c = procs["controller"]["summary"]
    print("goal", c["goal"]["status"], "faults seen", hex(c["faults_seen"]), "overruns", c["overruns"])
    if c["controller"]["goals_accepted"] != 1:
        assert c["goal"]["status"] == "in-fault" and c["faults_seen"] & ~(STALE | NO_STATE | OVERRUN) == 0, \
            (c["goal"], c["faults_seen"])
        assert c["controller"]["fault_entries"] >= 1, c["controller"]
    log = read_log(run_dir / "rt.lcmlog")
    cmd = log.command
    assert cmd["tau"].shape[0] > 500
    assert np.all(np.isfinite(cmd["tau"])) and np.all(np.abs(cmd["tau"]) <= 20.0)
    # a command that answers the same state as the one before it carries STALE_STATE
    repeat = np.flatnonzero(np.diff(cmd["state_seq"]) == 0) + 1
    assert np.all(cmd["faults"][repeat] & STALE)
    # load-free: a count
    assert summary["timing"]["lateness_us"]["n"] == cmd["tau"].shape[0]
