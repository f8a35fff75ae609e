"""The shipped fault scenarios (tests/scenarios/*.json) over UDP: `make sil SIL_SCENARIO=NAME`
(sil --mode scenario --faults FILE --scenario-run: lockstep when the file has no transport
or process fault, else real time through the relay).

In make test: every scenario file is accepted by the UDP path's loader with its own run and
first goal (before: "verifies: unknown key" for all 30), and three are flown through
`make sil` itself: net_reorder (real time; its reordered states used to leave the
reconciliation 329-334 messages "unaccounted": the receivers' seq gaps counted overtaken
states as lost), net_stall_hold (real time: a FAULT on the stall and a recovery after it,
judged whatever the host's load) and act_dead_tracking (lockstep: bit-identical to the
in-process run, whose aims the fault matrix's checker judges: the ABORTED stop). The whole set is `make sil-scenarios` (sbms_tools.sil_scenarios),
run by .ci/run."""

import json
import os
import subprocess
from pathlib import Path

import pytest

from sbms_tools import sil, sil_faults, sil_scenarios

REPO = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("SBMS_BIN_DIR", REPO / "build" / "host" / "bin"))
SCENARIOS = sorted((REPO / "tests" / "scenarios").glob("*.json"))


@pytest.mark.req("SBMS-SIL-006")
@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_every_shipped_scenario_is_accepted_by_the_udp_path(path):
    doc = json.loads(path.read_text())
    if sil_scenarios.is_flood(doc):
        with pytest.raises(sil_faults.FaultsError, match="transport.flood is not injected over UDP"):
            sil_faults.load(path, "realtime")
        return
    f = sil_faults.load(path, "realtime")
    assert f["seed"] == doc.get("seed", 1)
    a = sil.parse_args(["--mode", "realtime", "--faults", str(path), "--scenario-run", "--inside"])
    run = doc["run"]
    assert Path(a.model) == (REPO / run["model"]).resolve()
    assert Path(a.plant_model) == (REPO / run.get("plant_model", run["model"])).resolve()
    assert float(a.duration) == run["duration_s"] and float(a.wn) == run.get("wn", 20)
    assert [float(x) for x in a.goal.split(",")] == doc["goals"][0]["q"]
    assert float(a.traj_duration) == doc["goals"][0]["duration"]


def make_sil(tmp_path, name):
    return subprocess.run(["make", "--no-print-directory", "sil", f"SIL_SCENARIO={name}", f"SIL_NAME={name}",
                           f"SIL_ARGS=--no-plots --no-pingpong --runs-dir {tmp_path}"], cwd=REPO,
                          capture_output=True, text=True, timeout=600)


@pytest.mark.req("SBMS-SIL-006", "SBMS-SIL-007", "SBMS-SIL-003")
@pytest.mark.parametrize("name", ["net_reorder", "net_stall_hold", "act_dead_tracking"])
def test_shipped_scenario_flown_over_udp_meets_its_aims(tmp_path, name):
    ok, why = sil.namespace_available()
    if not ok:
        pytest.skip(why)
    r = make_sil(tmp_path, name)
    s = json.loads((tmp_path / name / "summary.json").read_text())
    assert s["reconciliation"]["unaccounted"] == 0, s["reconciliation"]["problems"]
    assert r.returncode == 0 and s["ok"], r.stdout[-3000:] + r.stderr[-2000:]
    aims = {a["aim"]: a for a in s["aims"]}
    assert aims["peak |tau| / tau_max"]["figure"] <= 1.0 and aims["max |tau| in FAULT"]["figure"] == 0.0
    doc = json.loads((REPO / "tests" / "scenarios" / f"{name}.json").read_text())
    if "fault_within" in doc.get("expect", {}):
        # a 200 ms stall is 67 stale limits: it faults and recovers whatever the host's load
        assert aims["FAULT entries"]["figure"] >= 1 and aims["recoveries FAULT -> HOLD"]["figure"] >= 1
    if name == "act_dead_tracking":
        assert s["scenario"]["mode"] == "lockstep" and not s.get("aims_not_judged")
        same = [a for a in s["aims"] if "hash" in a["aim"] or "make faults" in a["aim"]]
        assert len(same) == 3 and all(a["ok"] for a in same), same
        assert s["faults"]["commands_with_flag"].get("ABORTED", 0) > 0       # the controlled stop
    else:
        assert s["scenario"]["mode"] == "realtime"
    inj = s["injector"]["injector"]
    if name == "net_reorder":
        st = next(v for k, v in inj.items() if k.endswith("SBMS_STATE"))
        assert st["reordered"] > 0 and st["dropped"] == 0
    for k in s.get("aims_not_judged", {}):
        assert f"aim {k}: not judged over UDP" in r.stdout
    assert "goal: " in r.stdout and "sil: ok=True" in r.stdout
