"""Health telemetry (sbms.health_t on <prefix>SBMS_HEALTH) and the reconciliation of SIL runs.

- sbms-sil (in-process, on simulated time): each node's health every 1 s of simulated time
  and once at the end (final), bit-identical over both transports; the final counters are
  the hand-derived ones (2.5 s at 1 kHz: 2500 exchanges, 2501 states with the final one).
- reconcile (tools/sbms_tools/reconcile.py) over the log and processes.json: 0 unaccounted
  for a nominal lockstep and realtime run; a state removed from the log of a lockstep run
  is found (1 unaccounted, exit 1): the counts come from different processes and the file.
- a realtime run whose logger is stopped (SIGSTOP) with a small receive buffer: the losses
  of the seq-tracked channels are accounted by the logger's seq gaps, what no counter saw
  is reported as unaccounted; both are shown, and the run is not ok either way.
"""

import json
import subprocess
import sys

import pytest

from sbms_tools import REPO_ROOT, reconcile, rig, sil

BIN = rig.BIN_DIR
GEN_PY = rig.GEN_PY
MODEL = REPO_ROOT / "models" / "table1.json"
GOAL = "0.3,0.2,0.1,0.6,0.5,0.4"

pytestmark = pytest.mark.skipif(not (BIN / "sbms-sil").exists(), reason="not built (run make)")


def _health(log_path):
    import lcm
    sys.path.insert(0, str(GEN_PY))
    from sbms import health_t
    out = []
    for ev in lcm.EventLog(str(log_path), "r"):
        if ev.channel.endswith("SBMS_HEALTH"):
            out.append((bytes(ev.data), health_t.decode(ev.data)))
    return out


@pytest.mark.parametrize("transport", ["direct", "memq"])
@pytest.mark.req("SBMS-NODE-005")
def test_health_on_simulated_time_with_final_counters(tmp_path, transport):
    log = tmp_path / "h.lcmlog"
    r = subprocess.run([str(BIN / "sbms-sil"), "--model", str(MODEL), "--duration", "2.5", "--goal", GOAL,
                        "--transport", transport, "--log", str(log), "--prefix", "SIL_"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout.strip().splitlines()[-1])
    msgs = [m for _, m in _health(log)]
    for node in ("sbms-plant", "sbms-controller"):
        mine = [m for m in msgs if m.node == node]
        assert [m.seq for m in mine] == [0, 1, 2, 3]
        assert [m.utime for m in mine] == [0, 1000000, 2000000, 2500000]
        assert [m.final for m in mine] == [0, 0, 0, 1]
    last = {m.node: dict(zip(m.names, m.values)) for m in msgs if m.final}
    plant, ctl = last["sbms-plant"], last["sbms-controller"]
    assert plant["states_sent"] == 2501 and plant["commands_received"] == 2500
    assert plant["commands_applied"] == 2500 and plant["commands_ignored"] == 0
    assert ctl["states_received"] == 2501 and ctl["commands_sent"] == 2500 and ctl["telemetry_sent"] == 2500
    assert ctl["states_undecodable"] == 0 and ctl["states_lost"] == 0 and ctl["publish_errors"] == 0
    assert plant["health_sent"] == ctl["health_sent"] == 4
    # the same numbers through the other route: the JSON summary
    for k, v in plant.items():
        assert d["plant"][k] == v, k
    for k in ("states_received", "commands_sent", "telemetry_sent", "health_sent", "states_lost"):
        assert d["controller"][k] == ctl[k], k


@pytest.mark.req("SBMS-NODE-005", "SBMS-SIL-002")
def test_health_bytes_identical_over_transports(tmp_path):
    out = {}
    for transport in ("direct", "memq"):
        log = tmp_path / f"{transport}.lcmlog"
        subprocess.run([str(BIN / "sbms-sil"), "--model", str(MODEL), "--duration", "1.5", "--goal", GOAL,
                        "--transport", transport, "--log", str(log), "--prefix", "SIL_"],
                       capture_output=True, text=True, timeout=60, check=True)
        out[transport] = [b for b, _ in _health(log)]
    assert len(out["direct"]) == 6
    assert out["direct"] == out["memq"]


def _sil(tmp_path, name, mode, *extra):
    ok, why = sil.namespace_available()
    if not ok:
        pytest.skip(why)
    status, run_dir, summary = sil.run(["--name", name, "--mode", mode, "--duration", "1", "--no-plots",
                                        "--no-pingpong", "--quiet", "--runs-dir", str(tmp_path),
                                        "--gen-py", str(GEN_PY), "--bin-dir", str(BIN), *extra])
    return status, run_dir, summary


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
@pytest.mark.req("SBMS-SIL-003")
def test_nominal_run_reconciles(tmp_path, mode):
    status, run_dir, s = _sil(tmp_path, "rec", mode)
    rec = s["reconciliation"]
    if mode == "lockstep":
        assert status == 0 and s["ok"], rec["problems"]
    else:
        # real time: a loaded host's late cycles may fail the tracking aims (ok); what this
        # test checks is the accounting, which load cannot change
        assert s["accounting_ok"] and not rec["problems"], rec["problems"]
    assert rec["unaccounted"] == 0 and rec["health_mismatches"] == 0
    ch = rec["channels"]
    assert ch["SBMS_STATE"]["sent"] == 1001                     # 1 s at 1 kHz and the final state
    assert ch["SBMS_STATE"]["receivers"]["controller"]["arrived"] == 1001
    assert ch["SBMS_STATE"]["receivers"]["logger"]["arrived"] == 1001
    if mode == "lockstep":
        assert ch["SBMS_COMMAND"]["sent"] == 1000
    # each node: one at t = 0 and the final one (lockstep: the state at 1 s is the final one)
    assert ch["SBMS_HEALTH"]["sent"] == 4 if mode == "lockstep" else ch["SBMS_HEALTH"]["sent"] >= 4
    if mode == "lockstep":
        # a state removed from the log file: the logger's own summary still says it got it
        import lcm
        log = next(run_dir.glob("*.lcmlog"))
        src = lcm.EventLog(str(log), "r")
        events = [(e.channel, bytes(e.data), e.timestamp) for e in src]
        src.close()
        k = [i for i, e in enumerate(events) if e[0].endswith("SBMS_STATE")][500]
        dst = lcm.EventLog(str(log), "w", overwrite=True)
        for i, (c, data, t) in enumerate(events):
            if i != k:
                dst.write_event(t, c, data)
        dst.close()
        r = reconcile.reconcile(run_dir, GEN_PY)
        assert r["unaccounted"] == 1, r["problems"]
        assert r["channels"]["SBMS_STATE"]["receivers"]["logger"]["unaccounted"] == 1
        assert reconcile.main([str(run_dir), "--gen-py", str(GEN_PY)]) == 1


@pytest.mark.req("SBMS-SIL-003", "SBMS-LOG-003")
def test_logger_loss_accounted_or_reported(tmp_path):
    status, run_dir, s = _sil(tmp_path, "loss", "realtime", "--pause-logger", "0.5",
                              "--logger-recv-buf", "65536")
    rec = s["reconciliation"]
    assert status == 1 and not s["ok"]                          # the logger lost messages
    lost = 0
    for kind, e in rec["channels"].items():
        lg = e["receivers"]["logger"]
        # nothing is hidden: what the logger missed is either seen as a seq gap or unaccounted
        assert e["sent"] - lg["arrived"] == lg["lost_seen"] + lg["unaccounted"], kind
        lost += e["sent"] - lg["arrived"]
    assert lost > 0
    # the nodes themselves lost nothing (their sockets keep the 4 MB buffer)
    assert rec["channels"]["SBMS_STATE"]["receivers"]["controller"]["unaccounted"] == 0
    assert rec["channels"]["SBMS_COMMAND"]["receivers"]["plant"]["unaccounted"] == 0
    if rec["unaccounted"]:
        assert not rec["ok"] and rec["problems"]


@pytest.mark.req("SBMS-SIL-003", "SBMS-FLT-004")
def test_injector_counts_enter_the_balance(tmp_path):
    """An injector's summary in processes.json is used when present: a log with one state
    removed balances with 1 dropped; 2 duplicates nobody received are 2 unaccounted."""
    status, run_dir, s = sil.run(["--name", "inj", "--mode", "inproc", "--duration", "0.5", "--no-plots",
                                  "--quiet", "--runs-dir", str(tmp_path), "--gen-py", str(GEN_PY),
                                  "--bin-dir", str(BIN)])
    assert status == 0 and s["reconciliation"]["unaccounted"] == 0
    assert s["reconciliation"]["channels"]["SBMS_STATE"]["sent"] == 501
    import lcm
    log = next(run_dir.glob("*.lcmlog"))
    src = lcm.EventLog(str(log), "r")
    events = [(e.channel, bytes(e.data), e.timestamp) for e in src]
    src.close()
    k = [i for i, e in enumerate(events) if e[0].endswith("SBMS_STATE")][100]
    dst = lcm.EventLog(str(log), "w", overwrite=True)
    for i, (c, data, t) in enumerate(events):
        if i != k:
            dst.write_event(t, c, data)
    dst.close()
    pj = run_dir / "processes.json"
    procs = json.loads(pj.read_text())
    assert reconcile.reconcile(run_dir, GEN_PY)["unaccounted"] == 1
    # the injector's drop explains the log's missing state; the controller got every one,
    # so for it the same drop is 1 unaccounted the other way (more arrived than delivered)
    procs["injector"] = {"SIL_SBMS_STATE": {"sent": 501, "delivered": 500, "dropped": 1, "duplicated": 0,
                                            "corrupted": 0}}
    pj.write_text(json.dumps(procs))
    r = reconcile.reconcile(run_dir, GEN_PY)
    rx = r["channels"]["SBMS_STATE"]["receivers"]
    assert rx["log (sbms-sil)"]["unaccounted"] == 0 and rx["controller"]["unaccounted"] == -1
    assert r["unaccounted"] == 1
    procs["injector"] = {"SIL_SBMS_COMMAND": {"sent": 500, "delivered": 502, "dropped": 0, "duplicated": 2,
                                              "corrupted": 0}}
    pj.write_text(json.dumps(procs))
    r = reconcile.reconcile(run_dir, GEN_PY)
    assert r["channels"]["SBMS_COMMAND"]["receivers"]["plant"]["unaccounted"] == 2
    assert r["unaccounted"] == 1 + 2 + 2          # the removed state; 2 duplicates unseen by plant and log
