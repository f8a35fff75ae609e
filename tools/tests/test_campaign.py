"""Monte Carlo campaigns (sbms_tools.campaign) on Dask: a 40-run campaign of a short
scenario on a 2-worker LocalCluster, the same on a real multi-process cluster in a private
network namespace with one worker killed mid-way, an interrupted campaign resumed, a rerun
of one run with its log checked against the log's independent summary, and bad specs
rejected before any run."""

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from sbms_tools import campaign, campaign_report, sil
from sbms_tools.campaign_spec import TIMING_OUTCOMES, load_file, sample, validate

REPO = Path(__file__).resolve().parents[2]
SIL_BIN = Path(os.environ.get("SBMS_BIN_DIR", REPO / "build" / "host" / "bin")) / "sbms-sil"

pytestmark = pytest.mark.skipif(not SIL_BIN.exists(), reason="sbms-sil not built")

GOAL = [0.003, 0.002, 0.001, 0.006, 0.005, 0.004]

SPEC = {
    "name": "t40",
    "scenario": {"name": "short", "run": {"model": "models/table1.json", "rate_hz": 1000, "wn": 20, "duration_s": 0.5},
                 "goals": [{"t": 0.0, "q": GOAL, "duration": 0.4}], "faults": []},
    "runs": 40,
    "seed": 7,
    "parameters": {
        "plant.link_mass_scale": {"dist": "uniform", "low": 0.9, "high": 1.1},
        "sensor.q_noise_rad": {"dist": "fixed", "value": 1e-4, "per": "shared"},
        "transport.state.p_drop": {"dist": "uniform", "low": 0.0, "high": 0.05},
        "gains.wn": {"dist": "choice", "values": [15, 20, 25]},
        "init.qd0_rad_s": {"dist": "normal", "mean": 0.0, "std": 0.001},
        "payload.mass_kg": {"dist": "truncnormal", "mean": 1.0, "std": 0.5, "low": 0.1, "high": 2.0},
        "payload.t0_s": {"dist": "fixed", "value": 0.1},
    },
    "requirements": [{"outcome": "err_final_rad", "max": 1e-3, "rate": 0.9}],
}


def _env(tmp=None):
    """The environment of a subprocess; its temporary files (a killed run's or cluster's
    leftovers) under tmp."""
    env = dict(os.environ)
    if tmp is not None:
        env["TMPDIR"] = str(tmp)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO / "tools")] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    return env


def _campaign(args, tmp=None, **kw):
    return subprocess.run([sys.executable, "-m", "sbms_tools.campaign"] + [str(a) for a in args], env=_env(tmp),
                          capture_output=True, text=True, timeout=180, **kw)


def _table(out):
    import pyarrow.parquet as pq
    return pq.read_table(Path(out) / "results.parquet").to_pylist()


def _deterministic(rows):
    """The rows without the columns measured on the clock."""
    return [{k: v for k, v in r.items() if k not in TIMING_OUTCOMES} for r in rows]


def _part_rows(out):
    import pyarrow.parquet as pq
    return sum(pq.read_metadata(p).num_rows for p in (Path(out) / "parts").glob("part-*.parquet"))


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("campaign")
    p = d / "t40.json"
    p.write_text(json.dumps(SPEC))
    return p


@pytest.fixture(scope="module")
def local_run(spec_file):
    """The 40-run campaign on a 2-worker LocalCluster: (out dir, rows, engine figures)."""
    out = spec_file.parent / "local"
    r = _campaign([spec_file, "--workers", "2", "--out", out, "--stats", out.parent / "local-stats.json", "--quiet"],
                  tmp=spec_file.parent)
    assert r.returncode == 0, r.stderr
    return out, _table(out), json.loads((out.parent / "local-stats.json").read_text())


@pytest.mark.req("SBMS-CMP-002", "SBMS-CMP-003")
def test_local_cluster_40_runs(local_run, spec_file):
    out, rows, stats = local_run
    assert [r["run"] for r in rows] == list(range(40))
    assert all(r["status"] == "ok" for r in rows), [r["status"] for r in rows if r["status"] != "ok"]
    # 39 runs through the cluster (the first one ran in the driver), on both workers
    assert stats["executed"] == 40 and stats["workers"] == 2
    assert len(stats["per_worker"]) == 2 and sum(w["runs"] for w in stats["per_worker"].values()) == 39
    # seeds: the run's child of SeedSequence(7).spawn, an independent derivation
    kids = np.random.SeedSequence(7).spawn(40)
    assert [r["seed"] for r in rows] == [int(k.generate_state(1, np.uint64)[0]) % 2 ** 53 for k in kids]
    # parameters inside their distributions' supports, and the fixed ones fixed
    for r in rows:
        assert all(0.9 <= r[f"plant.link_mass_scale[{j}]"] <= 1.1 for j in range(6))
        assert 0.1 <= r["payload.mass_kg"] <= 2.0 and r["payload.t0_s"] == 0.1
        assert r["gains.wn"] in (15.0, 20.0, 25.0) and 0.0 <= r["transport.state.p_drop"] <= 0.05
        assert r["sensor.q_noise_rad[3]"] == 1e-4
    # the draws are dispersed: 40 uniform samples of [0.9, 1.1] span most of it
    m = np.array([r["plant.link_mass_scale[0]"] for r in rows])
    assert m.min() < 0.93 and m.max() > 1.07
    assert {r["gains.wn"] for r in rows} == {15.0, 20.0, 25.0}
    # outcomes: each run tracked its goal, lost some states (p_drop > 0) and reached the goal
    for r in rows:
        assert r["modes_seen"] == "tracking|hold"
        assert 0 < r["err_final_rad"] < 1e-3 and r["err_max_rad"] < 1e-2
        assert r["base_att_max_rad"] > 0 and r["tau_peak_Nm"] > 0
    lost = [r["states_lost"] for r in rows]
    assert max(lost) > 0
    # the report: percentile table with every outcome, the requirement's pass rate, 5 worst
    md = (out / "campaign.md").read_text()
    share = sum(r["err_final_rad"] <= 1e-3 for r in rows) / 40
    assert f"| {100 * share:.2f} % | PASS |" in md
    p99 = np.percentile([r["err_max_rad"] for r in rows], 99)
    assert f"| err_max_rad | " in md and f"{p99:.4g}" in md
    assert md.count("--rerun") == 5 and (out / "hist_err_final_rad.png").stat().st_size > 1000
    assert (out / "campaign.html").exists() and (out / "scatter_err_final_rad.png").exists()


@pytest.mark.req("SBMS-CMP-003", "SBMS-CMP-002")
@pytest.mark.skipif(not sil.namespace_available()[0], reason="no network namespace")
def test_multiprocess_cluster_worker_killed(local_run, spec_file, tmp_path):
    """dask scheduler + 2 dask workers on a private loopback; worker w0 SIGKILLed once the
    campaign has 3 parts (its first run and 2 batches of 2): same table as the LocalCluster's."""
    out = tmp_path / "cluster"
    report = tmp_path / "cluster.json"
    r = subprocess.run([sys.executable, "-m", "sbms_tools.campaign_cluster", "--workers", "2",
                        "--kill-after-parts", "3", "--report", str(report), "--", str(spec_file), "--out", str(out),
                        "--batch-size", "2", "--stats", str(tmp_path / "stats.json"), "--quiet", "--no-report"],
                       env=_env(tmp_path), capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stderr
    rep = json.loads(report.read_text())
    stats = json.loads((tmp_path / "stats.json").read_text())
    assert rep["killed"] is not None, "the campaign ended before the worker was killed"
    assert rep["killed"]["rows_at_kill"] < 40
    assert sorted(rep["workers_at_end"].values()) == ["w1"]          # w0 stayed dead
    assert stats["executed"] == 40 and sum(w["runs"] for w in stats["per_worker"].values()) == 39
    rows = _table(out)
    assert _deterministic(rows) == _deterministic(local_run[1])


@pytest.mark.req("SBMS-CMP-004")
def test_resume_after_interrupt(local_run, spec_file, tmp_path):
    """The driver and its cluster SIGKILLed mid-way; started again, it runs only the missing
    runs, and the table is the uninterrupted campaign's."""
    out = tmp_path / "resume"
    p = subprocess.Popen([sys.executable, "-m", "sbms_tools.campaign", str(spec_file), "--workers", "1",
                          "--batch-size", "2", "--out", str(out), "--quiet", "--no-report"],
                         env=_env(tmp_path), start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    parts = out / "parts"
    t0 = time.monotonic()
    try:
        while p.poll() is None and time.monotonic() - t0 < 120:
            if parts.is_dir() and len(list(parts.glob("part-*.parquet"))) >= 4:
                break
            time.sleep(0.005)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
        p.wait()
    have = _part_rows(out)
    assert 0 < have < 40, f"interrupt not mid-way ({have} runs done)"
    r = _campaign([spec_file, "--workers", "1", "--out", out, "--stats", tmp_path / "stats.json", "--quiet",
                   "--no-report"], tmp=tmp_path)
    assert r.returncode == 0, r.stderr
    stats = json.loads((tmp_path / "stats.json").read_text())
    assert stats["skipped"] == have and stats["executed"] == 40 - have     # nothing run twice
    assert _part_rows(out) == 40
    assert _deterministic(_table(out)) == _deterministic(local_run[1])


@pytest.mark.req("SBMS-CMP-005")
def test_rerun_matches_table_and_log_summary(tmp_path):
    """--rerun K: the same row as in the campaign (same state hash), and its log's
    independent summary (python -m sbms_tools.summary: quintic rebuilt from the log) gives
    the outcomes sbms-sil computed in process (noise-free, so the logged state is the true one)."""
    spec = {"name": "mass", "scenario": "tests/scenarios/nominal.json",
            "override": {"run": {"duration_s": 1.2}, "goals": [{"t": 0.0, "q": GOAL, "duration": 1.0}]},
            "runs": 3, "seed": 3,
            "parameters": {"plant.link_mass_scale": {"dist": "uniform", "low": 0.8, "high": 1.2},
                           "plant.link_com_offset_m": {"dist": "normal", "mean": 0, "std": 0.01}}}
    sp = tmp_path / "mass.json"
    sp.write_text(json.dumps(spec))
    out = tmp_path / "out"
    from sbms_tools import campaign_run
    from sbms_tools.campaign_spec import task_of
    row = campaign_run.run_one(task_of(validate(load_file(sp)), 1), str(SIL_BIN), 60)   # as a worker runs it
    assert row["status"] == "ok"
    r = _campaign([sp, "--out", out, "--rerun", 1, "--no-plots"])
    assert r.returncode == 0, r.stderr
    d = out / "rerun" / "run-0000001"
    again = json.loads((d / "row.json").read_text())
    assert again["state_hash"] == row["state_hash"] and again["err_max_rad"] == row["err_max_rad"]
    s = subprocess.run([sys.executable, "-m", "sbms_tools.summary", str(d / "run.lcmlog"), "--model",
                        str(d / "model.json"), "--goal", ",".join(map(str, GOAL)), "--traj-duration", "1"],
                       env=_env(), capture_output=True, text=True, timeout=120)
    assert s.returncode == 0, s.stderr
    summ = json.loads(s.stdout)
    assert math.isclose(summ["tracking"]["final_all_rad"], row["err_final_rad"], rel_tol=1e-9)
    assert math.isclose(max(summ["tracking"]["max_rad"]), row["err_max_rad"], rel_tol=1e-9)
    assert math.isclose(summ["base"]["attitude_change_final_rad"], row["base_att_final_rad"], rel_tol=1e-9)
    assert math.isclose(summ["base"]["attitude_change_max_rad"], row["base_att_max_rad"], rel_tol=1e-6)
    # the plant model of the run has the drawn masses (controller: the nominal 10 kg)
    pm = json.loads((d / "plant_model.json").read_text())
    assert [lk["mass"] for lk in pm["links"]] == pytest.approx([10.0 * row[f"plant.link_mass_scale[{j}]"] for j in range(6)])
    assert all(lk["mass"] == 10.0 for lk in json.loads((d / "model.json").read_text())["links"])


BAD = [
    ({"parameters": {"plant.link_mas_scale": {"dist": "uniform", "low": 0.9, "high": 1.1}}},
     "parameters.plant.link_mas_scale: unknown parameter"),
    ({"parameters": {"init.q0_rad": {"dist": "normal", "mean": 0.0, "std": -0.1}}},
     "parameters.init.q0_rad.std: must be >= 0"),
    ({"parameters": {"gains.wn": {"dist": "choice", "values": []}}},
     "parameters.gains.wn.values: must be a non-empty list"),
    ({"parameters": {"gains.wn": {"dist": "gauss", "mean": 20, "std": 1}}}, "parameters.gains.wn.dist: must be one of"),
    ({"parameters": {"gains.wn": {"dist": "uniform", "low": 30, "high": 10}}}, "parameters.gains.wn.low: must be <= high"),
    ({"parameters": {"goal.duration_s": {"dist": "truncnormal", "mean": 1, "std": 0.1, "low": 5, "high": 6}}},
     "parameters.goal.duration_s.low: the window"),
    ({"parameters": {"plant.link_mass_scale": {"dist": "normal", "mean": 1, "std": 0.5}}},
     "parameters.plant.link_mass_scale: values must stay in"),
    ({"parameters": {"gains.kv": {"dist": "fixed", "value": 40}}}, "parameters.gains.kv: needs gains.kp"),
    ({"parameters": {"controller.real": {"dist": "choice", "values": ["double", "half"]}}},
     "parameters.controller.real.values: 'half': must be one of double, float"),
    ({"parameters": {"sensor.q_bias_rad": {"dist": "normal", "mean": [0, 0], "std": 1e-4}}},
     "parameters.sensor.q_bias_rad.mean: must be a finite number or a list of 6"),
    ({"runs": 0}, "runs: must be an integer"),
    ({"seed": -1}, "seed: must be an integer"),
    ({"runz": 5}, "runz: unknown field"),
    ({"requirements": [{"outcome": "err_final", "max": 1e-4}]}, "requirements[0].outcome: must be one of"),
    ({"requirements": [{"outcome": "err_final_rad", "max": 1e-4, "rate": 1.5}]}, "requirements[0].rate"),
    ({"scenario": "tests/scenarios/no_such.json"}, "scenario: cannot read"),
    ({"scenario": {"name": "tree", "run": {"model": "models/bad/tree_link_parent.json", "duration_s": 0.5}}},
     "scenario.run.model: links[2].parent: unknown key (kinematic trees are not supported yet"),
    ({"scenario": {"name": "gravity", "run": {"model": "models/table1.json",
                                              "plant_model": "models/bad/unknown_top_key.json"}}},
     "scenario.run.plant_model: gravity: unknown key (known: name, description, base, links)"),
]


@pytest.mark.req("SBMS-CMP-001", "SBMS-ERR-001", "SBMS-MOD-014")
@pytest.mark.parametrize("change,message", BAD, ids=[m.split(":")[0] for _, m in BAD])
def test_bad_spec_rejected_before_any_run(tmp_path, capsys, monkeypatch, change, message):
    """One line naming the field, exit 2, and no sbms-sil started (a stand-in that would
    leave a mark), no results written."""
    fake = tmp_path / "bin"
    fake.mkdir()
    mark = tmp_path / "ran"
    (fake / "sbms-sil").write_text(f"#!/bin/sh\ntouch {mark}\nexit 1\n")
    (fake / "sbms-sil").chmod(0o755)
    spec = json.loads(json.dumps(SPEC))
    spec["sbms_bin"] = str(fake)
    for k, v in change.items():
        spec[k] = v
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(spec))
    rc = campaign.main([str(p), "--out", str(tmp_path / "out"), "--workers", "1", "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith(f"campaign: {p}: {message}"), err
    assert not mark.exists() and not (tmp_path / "out" / "parts").exists()


@pytest.mark.req("SBMS-CMP-001")
def test_bad_options_and_toml(tmp_path, capsys):
    """--runs 0 is rejected by name; a TOML spec is the same campaign as its JSON twin."""
    p = tmp_path / "s.json"
    p.write_text(json.dumps(SPEC))
    assert campaign.main([str(p), "--runs", "0"]) == 2
    assert capsys.readouterr().err.startswith(f"campaign: {p}: --runs: must be >= 1")
    t = tmp_path / "s.toml"
    t.write_text('name = "t40"\nruns = 40\nseed = 7\nscenario = "tests/scenarios/nominal.json"\n'
                 '[parameters."gains.wn"]\ndist = "choice"\nvalues = [15, 20, 25]\n'
                 '[[requirements]]\noutcome = "err_final_rad"\nmax = 1e-4\nrate = 0.99\n')
    j = tmp_path / "s2.json"
    j.write_text(json.dumps({"name": "t40", "runs": 40, "seed": 7, "scenario": "tests/scenarios/nominal.json",
                             "parameters": {"gains.wn": {"dist": "choice", "values": [15, 20, 25]}},
                             "requirements": [{"outcome": "err_final_rad", "max": 1e-4, "rate": 0.99}]}))
    a, b = validate(load_file(t)), validate(load_file(j))
    assert [sample(a, i) for i in range(5)] == [sample(b, i) for i in range(5)]


@pytest.mark.req("SBMS-CMP-005")
def test_percentiles_and_pass_rates_by_hand():
    """p50/p95/p99/max of 1..100 (numpy's linear interpolation: 50.5, 95.05, 99.01, 100); a
    failed run counts against a requirement."""
    rows = [{"status": "ok", "err_final_rad": float(k)} for k in range(1, 101)]
    p = campaign_report.percentiles(rows, ("err_final_rad",))["err_final_rad"]
    assert p[:4] == pytest.approx((50.5, 95.05, 99.01, 100.0)) and p[4] == 100
    rows[0] = {"status": "exit 1: boom", "err_final_rad": 1.0}
    (req, share, ok), = campaign_report.pass_rates(rows, [{"outcome": "err_final_rad", "max": 90.0, "rate": 0.9}])
    assert share == pytest.approx(0.89) and not ok


@pytest.mark.req("SBMS-CMP-006")
def test_batch_size_keeps_overhead_under_5_percent():
    """A 1 ms run needs batches of >= 4 ms / (5 % of 1 ms) = 80; a 1 s run, batches of 1."""
    k = campaign.batch_size("auto", 100000, 2, 0.001)
    assert k >= 80 and campaign.TASK_OVERHEAD_S / (k * 0.001) <= 0.05
    assert campaign.batch_size("auto", 1000, 2, 1.0) == 1
    assert campaign.batch_size("auto", 39, 2, 0.02) == 4          # overhead rule: 4 ms / 1 ms
    assert campaign.batch_size(7, 39, 2, 0.02) == 7


@pytest.mark.req("SBMS-CMP-004")
def test_failed_run_reported_then_retried(local_run, spec_file, tmp_path):
    """A run whose sbms-sil fails (a stand-in that fails once for run 5) is a row with its
    status and exit 1; --retry-failed runs it alone again, and rows 0..7 of this 8-run
    campaign equal those of the 40-run one (a run's inputs do not depend on --runs)."""
    real = SIL_BIN.resolve()
    wrap = tmp_path / "bin"
    wrap.mkdir()
    mark = tmp_path / "failed-once"
    (wrap / "sbms-sil").write_text(f'#!/bin/sh\nif grep -q \'"t40-5"\' "$2" && [ ! -e {mark} ]; then\n'
                                   f'  touch {mark}; echo "sbms-sil: injected failure" >&2; exit 1\nfi\n'
                                   f'exec {real} "$@"\n')
    (wrap / "sbms-sil").chmod(0o755)
    spec = json.loads(spec_file.read_text())
    spec["sbms_bin"] = str(wrap)
    sp = tmp_path / "t40.json"
    sp.write_text(json.dumps(spec))
    out = tmp_path / "out"
    args = [sp, "--runs", 8, "--workers", 1, "--out", out, "--quiet", "--no-report", "--stats", tmp_path / "s.json"]
    r = _campaign(args, tmp=tmp_path)
    assert r.returncode == 1, r.stderr
    rows = _table(out)
    assert [x["run"] for x in rows if x["status"] != "ok"] == [5]
    assert rows[5]["status"] == "exit 1: sbms-sil: injected failure" and math.isnan(rows[5]["err_max_rad"])
    r = _campaign(args + ["--retry-failed"], tmp=tmp_path)
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "s.json").read_text())["executed"] == 1
    assert _deterministic(_table(out)) == _deterministic(local_run[1][:8])


def _sil(run, goals=(), tmp=None):
    sc = {"name": "keys", "run": dict({"model": str(REPO / "models" / "table1.json"), "duration_s": 1.0}, **run),
          "goals": list(goals), "faults": []}
    p = Path(tmp) / "keys.json"
    p.write_text(json.dumps(sc))
    r = subprocess.run([str(SIL_BIN), "--scenario", str(p)], capture_output=True, text=True, timeout=60)
    return r.returncode, (json.loads(r.stdout) if r.returncode == 0 else r.stderr)


@pytest.mark.req("SBMS-CMP-007")
def test_sil_scenario_keys_for_dispersions(tmp_path):
    """The run keys campaigns use: kp = [900] is wn = 30 (Kp = wn^2, Kv = 2 sqrt(Kp) = 2 wn):
    the same states and commands; base_twist0 = 0 at rest is the zero-momentum default; a
    base spin of 0.01 rad/s about z with the arm idle turns the base 0.01 rad in 1 s (within
    2 %); a bad key is named."""
    goal = [{"t": 0.0, "q": GOAL, "duration": 0.8}]
    _, a = _sil({"wn": 30}, goal, tmp_path)
    _, b = _sil({"kp": [900]}, goal, tmp_path)
    _, c = _sil({"wn": 20}, goal, tmp_path)
    assert a["plant"]["state_hash"] == b["plant"]["state_hash"] != c["plant"]["state_hash"]
    assert a["controller"]["command_hash"] == b["controller"]["command_hash"]
    _, d = _sil({"base_twist0": [0] * 6}, goal, tmp_path)
    assert d["outcome"] == c["outcome"] and d["plant"]["energy_J"] == c["plant"]["energy_J"]
    _, e = _sil({"base_twist0": [0, 0, 0, 0, 0, 0.01]}, (), tmp_path)
    assert e["outcome"]["base_att_final_rad"] == pytest.approx(0.01, rel=0.02)
    _, f = _sil({"qd0": [0.01] * 6}, (), tmp_path)
    assert f["outcome"]["modes_seen"] == 1 and f["outcome"]["base_att_final_rad"] > 0    # idle; the arm drifts
    rc, err = _sil({"kv": [10, 10]}, goal, tmp_path)
    assert rc == 2 and "--kp/--kv take 1 or 6 values" in err
    rc, err = _sil({"base_twist0": [0, 0, 1]}, goal, tmp_path)
    assert rc == 2 and "run.base_twist0: needs 6 numbers" in err
