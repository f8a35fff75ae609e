"""The fault-matrix checker and sbms-sil --scenario: the checker fails a run that breaks
its expectation, and bad scenario files are rejected with one line naming the field.

Fault: a state stall of 100 ms while tracking, in a scenario that (wrongly) expects no
FAULT. Expected: the checker reports that check as failed and exits 1, while the
invariants (zero torque in FAULT, recovery set point) pass; the same stall with the right
expectation (FAULT within stale limit + 5 periods = 8 ms) passes.
"""

import json
import subprocess

import pytest

from sbms_tools import BIN_DIR, REPO_ROOT
from sbms_tools import faults

SIL = BIN_DIR / "sbms-sil"

pytestmark = pytest.mark.skipif(not SIL.exists(), reason="not built (run make)")

BASE = {
    "name": "t_stall", "seed": 3,
    "run": {"model": "models/table1.json", "duration_s": 1.5, "rate_hz": 1000, "wn": 20},
    "goals": [{"t": 0.0, "q": [0.1, -0.1, 0.1, 0.1, -0.1, 0.1], "duration": 1.0}],
    "faults": [],
    "transport": {"state": {"stalls": [[0.5, 0.6]], "stall_mode": "drop"}},
}


def _write(tmp_path, sc):
    d = tmp_path / "scn"
    d.mkdir(exist_ok=True)
    (d / f"{sc['name']}.json").write_text(json.dumps(sc))
    return d


@pytest.mark.req("SBMS-FLT-003")
def test_checker_fails_a_wrong_expectation(tmp_path, capsys):
    sc = dict(BASE, expect={"no_fault": True})
    rc = faults.main(["--scenarios", str(_write(tmp_path, sc)), "--out", str(tmp_path / "out")])
    out = capsys.readouterr().out
    assert rc == 1
    assert "failed: never FAULT" in out
    assert "zero torque in FAULT" not in out       # the invariants held
    table = (tmp_path / "out" / "matrix.md").read_text()
    assert "| t_stall |" in table and "FAIL" in table


@pytest.mark.req("SBMS-FLT-003", "SBMS-WDG-001")
def test_checker_passes_the_derived_deadline(tmp_path):
    sc = dict(BASE, expect={"fault_within": {"after": 0.5, "s": 0.008},
                            "recover_within": {"after": 0.6, "s": 0.015}})
    rc = faults.main(["--scenarios", str(_write(tmp_path, sc)), "--out", str(tmp_path / "out")])
    m = json.loads((tmp_path / "out" / "matrix.json").read_text())
    case = m["cases"][0]
    assert rc == 0
    # stale limit 3 periods: the first cycle whose latest state is older than 3 ms
    assert 3.0 <= case["time_to_fault_ms"] <= 8.0
    # recover_count = 10 fresh states after the stream is back
    assert 9.0 <= case["recovery_ms"] <= 15.0
    assert case["rerun_same_seed"][0] == case["state_hash"]


@pytest.mark.req("SBMS-IF-009", "SBMS-FLT-003")
def test_checker_fails_an_unknown_expectation_key(tmp_path, capsys):
    # "no_falt" would be ignored and the case pass without its check; the checker fails
    # it, naming the key, before any run
    sc = dict(BASE, expect={"no_falt": True, "faults_min": 1})
    rc = faults.main(["--scenarios", str(_write(tmp_path, sc)), "--out", str(tmp_path / "out")])
    out = capsys.readouterr().out
    assert rc == 1
    assert "failed: expect has only known keys: expect.no_falt: unknown key" in out
    case = json.loads((tmp_path / "out" / "matrix.json").read_text())["cases"][0]
    assert [c["what"] for c in case["checks"]] == ["expect has only known keys"]   # nothing ran


@pytest.mark.parametrize("patch,field", [
    ({"faults": [{"type": "sensor.noise", "q_sigma": -1}]}, "faults[0].q_sigma"),
    ({"faults": [{"type": "sensor.nois"}]}, "faults[0].type"),
    ({"faults": [{"type": "sensor.bias", "qq": 1}]}, "faults[0].qq"),
    ({"transport": {"state": {"p_drop": 2}}}, "transport.state.p_drop"),
    ({"transport": {"state": {"ge": {"p_good_to_bad": 0.1}}}}, "ge_p_bad_to_good"),
    ({"run": {"model": "models/table1.json", "duration_s": -1}}, "run.duration_s"),
])
@pytest.mark.req("SBMS-ERR-001")
def test_bad_scenario_is_one_line_naming_the_field(tmp_path, patch, field):
    sc = dict(BASE, **patch)
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(sc))
    p = subprocess.run([str(SIL), "--scenario", str(f)], capture_output=True, text=True, cwd=REPO_ROOT)
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1 and field in p.stderr, p.stderr


@pytest.mark.req("SBMS-SIL-002", "SBMS-FLT-003")
def test_scenario_without_faults_is_bit_identical_to_the_lockstep_run():
    """The discrete-event co-simulation with perfect channels (controller and plant on
    their real-time rules, simulated clock) against the plain lockstep run: the same plant
    states and commands, bit for bit (state and command hashes over every message)."""
    sc = json.loads((REPO_ROOT / "tests" / "scenarios" / "nominal.json").read_text())
    g = sc["goals"][0]
    des = subprocess.run([str(SIL), "--scenario", "tests/scenarios/nominal.json"], capture_output=True,
                         text=True, cwd=REPO_ROOT, check=True)
    ls = subprocess.run([str(SIL), "--model", sc["run"]["model"], "--duration", str(sc["run"]["duration_s"]),
                         "--goal", ",".join(map(str, g["q"])), "--traj-duration", str(g["duration"]),
                         "--transport", "direct"], capture_output=True, text=True, cwd=REPO_ROOT, check=True)
    a, b = json.loads(des.stdout), json.loads(ls.stdout)
    assert a["transport"] == "des" and b["transport"] == "direct"
    assert a["plant"]["states_sent"] == b["plant"]["states_sent"] == 4001
    assert a["plant"]["state_hash"] == b["plant"]["state_hash"]
    assert a["controller"]["command_hash"] == b["controller"]["command_hash"]


@pytest.mark.parametrize("patch,line", [
    # a misspelt goal duration ran the goal in the default 1 s, a misspelt "faults" without any
    ({"goals": [{"t": 0.0, "q": [0.1, -0.1, 0.1, 0.1, -0.1, 0.1], "duraton": 5.0}]},
     "goals[0].duraton: unknown key (t, duration, q)"),
    ({"fualts": [{"type": "sensor.bias", "q": 0.01}]}, "fualts: unknown key"),
    ({"run": {"model": "models/table1.json", "duration_s": 1.5, "rate": 500}}, "run.rate: unknown key"),
    # cJSON would end the key at \u0000 and read "faults"
    ({"faults\0x": [{"type": "sensor.bias", "q": 0.01}]}, "scenario: a \\u0000 escape (a NUL character) in a string"),
])
@pytest.mark.req("SBMS-IF-009", "SBMS-ERR-001")
def test_scenario_unknown_key_is_one_line_naming_its_path(tmp_path, patch, line):
    sc = dict(BASE, **patch)
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(sc))
    p = subprocess.run([str(SIL), "--scenario", str(f)], capture_output=True, text=True, cwd=REPO_ROOT)
    assert p.returncode == 2 and p.stdout == ""
    assert p.stderr == f"sbms-sil: {f}: {line}\n", p.stderr


@pytest.mark.req("SBMS-IF-009")
def test_every_shipped_scenario_has_only_known_keys(tmp_path):
    # each scenario of tests/scenarios and each campaign's inline scenario, its run made
    # invalid so that sbms-sil stops right after its key checks: the error it names is the
    # run's, never an unknown key
    scenarios = {p.name: json.loads(p.read_text()) for p in (REPO_ROOT / "tests" / "scenarios").rglob("*.json")}
    scenarios = {k: v for k, v in scenarios.items() if "links" not in v}   # a model file among them
    for p in (REPO_ROOT / "tools" / "campaigns").glob("*.json"):
        sc = json.loads(p.read_text())["scenario"]
        if isinstance(sc, dict):
            scenarios[p.name] = sc
    assert len(scenarios) >= 30
    # and every top-level key the fault-matrix checker reads (faults.py), "sil_args" too
    scenarios["all_keys.json"] = json.loads(json.dumps(dict(
        BASE, description="d", verifies=["SBMS-FLT-003"], expect={}, expected="e", fault="f", mode="m",
        sil_args=["--fp-traps", "off"])))
    for name, sc in scenarios.items():
        sc.setdefault("run", {})["duration_s"] = -1
        sc["run"].setdefault("model", "models/table1.json")
        f = tmp_path / name
        f.write_text(json.dumps(sc))
        p = subprocess.run([str(SIL), "--scenario", str(f)], capture_output=True, text=True, cwd=REPO_ROOT)
        assert p.returncode == 2 and p.stderr.startswith(f"sbms-sil: {f}: run.duration_s:"), (name, p.stderr)
