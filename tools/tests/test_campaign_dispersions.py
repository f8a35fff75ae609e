"""Two dispersions of the campaigns (sbms_tools.campaign): the controller's arithmetic
(controller.real: sbms-sil or sbms-sil-float per run) and a captured payload's centre
(payload.com_m, the plant.payload fault's "com").

Float budget: test_sil_float.py's, from float's eps times the trajectory scale (the largest
joint excursion, 0.6 rad): EPS_SCALE = 7.2e-8 rad; along the paper's path max |q_des - q|
within 10 EPS_SCALE = 7.2e-7 rad, at the end within 2 EPS_SCALE = 1.4e-7 rad. The double
controller gives 4.2e-8 rad along the path (the sample-and-hold of the law) and 2.3e-11
at the end.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sbms_tools import campaign_run
from sbms_tools.campaign_spec import task_of, validate

REPO = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("SBMS_BIN_DIR", REPO / "build" / "host" / "bin"))
SIL, SIL_FLOAT = BIN / "sbms-sil", BIN / "sbms-sil-float"

pytestmark = pytest.mark.skipif(not (SIL.exists() and SIL_FLOAT.exists()), reason="sbms-sil(-float) not built")

PAPER_GOAL = [0.3, 0.2, 0.1, 0.6, 0.5, 0.4]
EPS_SCALE = float(np.finfo(np.float32).eps) * max(PAPER_GOAL)   # 7.2e-8 rad
FLOAT_ALONG_RAD = 10 * EPS_SCALE                                # 7.2e-7 rad
FLOAT_FINAL_RAD = 2 * EPS_SCALE                                 # 1.4e-7 rad

# the paper's trajectory (10 s) and 0.5 s of hold, as test_sil_float.py
PAPER = {"name": "paper", "run": {"model": "models/table1.json", "rate_hz": 1000, "wn": 20, "duration_s": 10.5},
         "goals": [{"t": 0.0, "q": PAPER_GOAL, "duration": 10.0}], "faults": []}

SHORT_GOAL = [0.003, 0.002, 0.001, 0.006, 0.005, 0.004]
SHORT = {"name": "short", "run": {"model": "models/table1.json", "rate_hz": 1000, "wn": 20, "duration_s": 0.5},
         "goals": [{"t": 0.0, "q": SHORT_GOAL, "duration": 0.4}], "faults": []}


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO / "tools")] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    return env


def _campaign(spec, tmp):
    p = tmp / f"{spec['name']}.json"
    p.write_text(json.dumps(spec))
    out = tmp / spec["name"]
    r = subprocess.run([sys.executable, "-m", "sbms_tools.campaign", str(p), "--workers", "1", "--out", str(out),
                        "--no-report", "--quiet"], env=_env(), capture_output=True, text=True, timeout=180)
    import pyarrow.parquet as pq
    return r, (pq.read_table(out / "results.parquet").to_pylist() if r.returncode in (0, 1) else [])


def _direct(spec, index, program, tmp):
    """Run `index` of a spec by hand: its scenario (task_of) through `program`, summary dict."""
    task = task_of(validate(json.loads(json.dumps(spec)), base_dir=REPO), index)
    d = tmp / f"direct-{spec['name']}-{index}-{Path(program).name}"
    d.mkdir()
    sc = campaign_run.write_inputs(task, d)
    r = subprocess.run([str(program), "--scenario", str(sc)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    return task, json.loads(r.stdout.strip().splitlines()[-1])


@pytest.mark.req("SBMS-CMP-002")
def test_campaign_mixes_float_and_double_controllers(tmp_path):
    """6 paper-scenario runs, controller.real a fair choice (seed 4: float, float, double,
    float, float, double): each row's `real` (what the program said) equals its drawn
    controller.real, and the draw is the run's own stream's (numpy PCG64 of
    SeedSequence(4, spawn_key=(i,)): rng.choice(2)); float runs stay within the float budget,
    double runs within the double controller's 1e-7 rad / 1e-9 rad; a double run's state
    hash is sbms-sil's of the same scenario by hand, a float run's sbms-sil-float's (and not
    sbms-sil's)."""
    spec = {"name": "mixed", "scenario": PAPER, "runs": 6, "seed": 4,
            "parameters": {"controller.real": {"dist": "choice", "values": ["double", "float"]}}}
    r, rows = _campaign(spec, tmp_path)
    assert r.returncode == 0, r.stderr
    assert [row["run"] for row in rows] == list(range(6))
    assert all(row["status"] == "ok" for row in rows)
    drawn = []
    for i in range(6):
        rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(4, spawn_key=(i,))))
        drawn.append(["double", "float"][int(rng.choice(2, size=1, p=[0.5, 0.5])[0])])
    assert [row["controller.real"] for row in rows] == drawn == ["float", "float", "double", "float", "float", "double"]
    assert [row["real"] for row in rows] == drawn
    for row in rows:
        assert row["modes_seen"] == "tracking|hold" and row["final_mode"] == "hold"
        if row["real"] == "float":
            assert 1e-9 < row["err_max_rad"] <= FLOAT_ALONG_RAD, row["err_max_rad"]
            assert row["err_final_rad"] <= FLOAT_FINAL_RAD, row["err_final_rad"]
        else:
            assert row["err_max_rad"] <= 1e-7 and row["err_final_rad"] <= 1e-9, row
    # the float runs are the float program's, the double ones the double program's
    _, dd = _direct(spec, 2, SIL, tmp_path)
    assert dd["real"] == "double" and dd["plant"]["state_hash"] == rows[2]["state_hash"]
    _, ff = _direct(spec, 0, SIL_FLOAT, tmp_path)
    _, fd = _direct(spec, 0, SIL, tmp_path)
    assert ff["real"] == "float" and ff["plant"]["state_hash"] == rows[0]["state_hash"] != fd["plant"]["state_hash"]
    # a fixed value: every run float
    spec2 = dict(spec, name="allfloat", runs=2, parameters={"controller.real": {"dist": "fixed", "value": "float"}})
    r2, rows2 = _campaign(spec2, tmp_path)
    assert r2.returncode == 0, r2.stderr
    assert [row["real"] for row in rows2] == ["float", "float"]
    assert rows2[0]["state_hash"] == rows[0]["state_hash"] != rows[2]["state_hash"]


@pytest.mark.req("SBMS-CMP-002")
def test_campaign_disperses_payload_com(tmp_path):
    """6 short runs with a 2 kg payload captured at 0.1 s, its centre uniform in +-0.2 m per
    axis: every run ok, each drawn offset inside its window and in the run's plant.payload
    fault ("com"), the six plants all different (state hashes); a fixed zero offset is the
    end-effector capture without "com" (the same state hash); a 0.2 m offset along the last
    link's x moves the capture's angular momentum jump (the plant's drift figure)."""
    base = {"name": "com", "scenario": SHORT, "runs": 6, "seed": 11,
            "parameters": {"payload.mass_kg": {"dist": "fixed", "value": 2.0},
                           "payload.t0_s": {"dist": "fixed", "value": 0.1},
                           "payload.com_m": {"dist": "uniform", "low": -0.2, "high": 0.2}}}
    r, rows = _campaign(base, tmp_path)
    assert r.returncode == 0, r.stderr
    assert all(row["status"] == "ok" for row in rows)
    camp = validate(json.loads(json.dumps(base)), base_dir=REPO)
    for row in rows:
        com = [row[f"payload.com_m.{a}"] for a in "xyz"]
        assert all(-0.2 <= c <= 0.2 for c in com)
        fault = [f for f in json.loads(task_of(camp, row["run"])["scenario"])["faults"] if f["type"] == "plant.payload"]
        assert fault == [{"type": "plant.payload", "mass": 2.0, "t0": 0.1, "com": com, "inertia": 0.0}]
        assert row["modes_seen"] == "tracking|hold" and row["err_max_rad"] < 1e-2
    assert len({row["state_hash"] for row in rows}) == 6
    zero = dict(base, name="zero", runs=1)
    zero["parameters"] = dict(base["parameters"], **{"payload.com_m": {"dist": "fixed", "value": 0.0}})
    none = dict(base, name="none", runs=1)
    none["parameters"] = {k: v for k, v in base["parameters"].items() if k != "payload.com_m"}
    _, z = _direct(zero, 0, SIL, tmp_path)
    _, n = _direct(none, 0, SIL, tmp_path)
    assert z["plant"]["state_hash"] == n["plant"]["state_hash"]
    assert z["scenario"]["payloads_attached"] == 1
    off = dict(base, name="off", runs=1)
    off["parameters"] = dict(base["parameters"], **{"payload.com_m": {"dist": "fixed", "value": [0.2, 0.0, 0.0]}})
    _, o = _direct(off, 0, SIL, tmp_path)
    assert o["plant"]["state_hash"] != z["plant"]["state_hash"]
    assert o["plant"]["momentum_drift_angular_Nms"] != z["plant"]["momentum_drift_angular_Nms"]



@pytest.mark.req("SBMS-CMP-001")
def test_float_runs_need_sbms_sil_float(tmp_path, capsys):
    """A spec that can draw float, with sbms_bin holding an sbms-sil only (a stand-in that
    would leave a mark): the driver names the missing sbms-sil-float and starts no run."""
    from sbms_tools import campaign
    fake = tmp_path / "bin"
    fake.mkdir()
    mark = tmp_path / "ran"
    (fake / "sbms-sil").write_text(f"#!/bin/sh\ntouch {mark}\nexit 1\n")
    (fake / "sbms-sil").chmod(0o755)
    spec = {"name": "nofloat", "scenario": SHORT, "runs": 2, "seed": 4, "sbms_bin": str(fake),
            "parameters": {"controller.real": {"dist": "choice", "values": ["double", "float"]}}}
    p = tmp_path / "s.json"
    p.write_text(json.dumps(spec))
    rc = campaign.main([str(p), "--out", str(tmp_path / "out"), "--workers", "1", "--quiet"])
    err = capsys.readouterr().err
    assert rc == 1 and err.startswith("campaign: sbms-sil-float not found (looked in ") and str(fake) in err, err
    assert not mark.exists()
