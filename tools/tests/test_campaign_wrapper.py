"""`.venv/bin/sbms-campaign`, the wrapper `make deps` writes (mk/deps.mk), runs a campaign
to its end: Dask's nanny starts its workers with multiprocessing's spawn, which imports
the main module again in every child, so a wrapper without the `__main__` guard started a
new campaign in each worker and never ended (33 re-executions in 120 s).

The wrapper is written by the same recipe into a temporary file (`make campaign-wrapper`)
and run on a 4-run campaign on a 2-worker LocalCluster, bounded by a timeout; so is the
installed `.venv/bin/sbms-campaign` (written again by `make deps` whenever mk/deps.mk
changes)."""

import json
import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SIL_BIN = Path(os.environ.get("SBMS_BIN_DIR", REPO / "build" / "host" / "bin")) / "sbms-sil"
INSTALLED = REPO / ".venv" / "bin" / "sbms-campaign"

pytestmark = pytest.mark.skipif(not SIL_BIN.exists(), reason="sbms-sil not built")

SPEC = {
    "name": "wrapper4",
    "scenario": {"name": "short", "run": {"model": "models/table1.json", "rate_hz": 1000, "wn": 20,
                                          "duration_s": 0.2},
                 "goals": [{"t": 0.0, "q": [0.003, 0.002, 0.001, 0.006, 0.005, 0.004], "duration": 0.1}],
                 "faults": []},
    "runs": 4,
    "seed": 5,
    "parameters": {"plant.link_mass_scale": {"dist": "uniform", "low": 0.9, "high": 1.1}},
    "requirements": [{"outcome": "err_final_rad", "max": 1e-2, "rate": 0.5}],
}


def _wrapper(tmp_path):
    out = tmp_path / "sbms-campaign"
    r = subprocess.run(["make", "--no-print-directory", "-s", "campaign-wrapper", f"CAMPAIGN_WRAPPER={out}"],
                       cwd=REPO, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    return out


def _run(wrapper, tmp_path):
    spec = tmp_path / "wrapper4.json"
    spec.write_text(json.dumps(SPEC))
    out = tmp_path / "out"
    env = dict(os.environ, TMPDIR=str(tmp_path))
    if "SBMS_BIN_DIR" not in env:
        env["SBMS_BIN_DIR"] = str(SIL_BIN.parent)
    # a campaign that re-executes itself in its workers never ends: the timeout ends it
    r = subprocess.run([str(wrapper), str(spec), "--workers", "2", "--out", str(out), "--no-report", "--quiet"],
                       cwd=REPO, env=env, capture_output=True, text=True, timeout=120)
    return r, out


@pytest.mark.req("SBMS-QA-007")
def test_campaign_wrapper_has_main_guard_and_runs_a_campaign_to_its_end(tmp_path):
    wrapper = _wrapper(tmp_path)
    text = wrapper.read_text()
    assert 'if __name__ == "__main__":' in text
    r, out = _run(wrapper, tmp_path)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-4000:]
    import pyarrow.parquet as pq
    rows = pq.read_table(out / "results.parquet").to_pylist()
    assert sorted(row["run"] for row in rows) == [0, 1, 2, 3]
    assert all(row["status"] == "ok" for row in rows)


@pytest.mark.req("SBMS-QA-007")
def test_installed_campaign_wrapper_runs_a_campaign_to_its_end(tmp_path):
    """.venv/bin/sbms-campaign itself (README, tools/campaigns/README.md)."""
    if not INSTALLED.exists():
        pytest.skip(".venv/bin/sbms-campaign not installed (make deps)")
    # without the guard it would not end: say so at once rather than wait for the timeout
    assert 'if __name__ == "__main__":' in INSTALLED.read_text(), (
        ".venv/bin/sbms-campaign has no __main__ guard: it was written by an older make deps; run make deps")
    r, out = _run(INSTALLED, tmp_path)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-4000:]
    import pyarrow.parquet as pq
    assert sorted(row["run"] for row in pq.read_table(out / "results.parquet").to_pylist()) == [0, 1, 2, 3]
