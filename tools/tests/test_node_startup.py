"""The nodes' start-up and exit paths, run as the built programs: every bad argument is
one line naming it with its exit status (2; 1 for a transport that cannot be created),
before any message is sent; the exits by --exit-after in both modes, with telemetry on
its own URL; sbms-plant's fault file (--faults): each defect named, and its faults
applied to what the plant publishes (a sensor bias seen in the states' q, an actuator
bias in the motion), over UDP in a private namespace (tools/sbms_tools/rig.py).

Runs without LCM traffic between processes use memq:// (in-process) and need no
namespace."""

import json
import subprocess

import pytest

from sbms_tools import REPO_ROOT, rig

CTL = rig.BIN_DIR / "sbms-controller"
PLANT = rig.BIN_DIR / "sbms-plant"
MODEL = str(REPO_ROOT / "models" / "table1.json")
LONG = "P" * 300

pytestmark = pytest.mark.skipif(not (CTL.exists() and PLANT.exists()), reason="not built")


def run(argv, timeout=20):
    r = subprocess.run([str(a) for a in argv], capture_output=True, text=True, timeout=timeout)
    lines = [ln for ln in r.stderr.splitlines() if "NOT authenticated" not in ln]
    return r.returncode, lines, r.stdout


def summary(stdout):
    return json.loads([ln for ln in stdout.splitlines() if ln.startswith("{")][-1])


@pytest.mark.parametrize("args, status, line", [
    ([], 2, "sbms-controller: --model FILE is required (see --help)"),
    (["--model", "/nonexistent/m.json"], 2, "sbms-controller: /nonexistent/m.json: "),
    (["--model", MODEL, "--kp", "100,200"], 2, "sbms-controller: --kp/--kv take 1 or 6 values (and --kv needs --kp)"),
    (["--model", MODEL, "--kv", "10"], 2, "sbms-controller: --kp/--kv take 1 or 6 values (and --kv needs --kp)"),
    (["--model", MODEL, "--goal", "0.1,0.2"], 2, "sbms-controller: --goal needs 6 numbers (the model's n)"),
    (["--model", MODEL, "--lcm-url", "memq://", "--prefix", LONG], 2, "sbms-controller: the channel prefix is too long"),
    (["--model", MODEL, "--allow-network", "--lcm-url", "bogus://x"], 1, "sbms-controller: cannot create LCM for 'bogus://x'"),
    (["--model", MODEL, "--lcm-url", "memq://", "--telemetry-url", "bogus://y", "--allow-network"], 1,
     "sbms-controller: cannot create LCM for 'bogus://y'"),
])
@pytest.mark.req("SBMS-NODE-001", "SBMS-ERR-001")
def test_controller_bad_start_is_one_line_and_its_status(args, status, line):
    code, err, out = run([CTL, *args])
    assert code == status, err
    assert [e for e in err if e.startswith("sbms-controller: ")][-1].startswith(line), err
    assert out == ""                                        # nothing ran: no summary


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
@pytest.mark.req("SBMS-NODE-004", "SBMS-WDG-002")
def test_controller_exits_after_its_time_with_a_summary(mode):
    # no plant at all: realtime cycles at 1 kHz answering no state (NO_STATE, zero torque);
    # a lockstep controller answers states only, so it sends nothing; both leave on time.
    # --no-state-ms 1 is below the 3-period stale limit: the node raises it to 3 ms.
    args = [CTL, "--model", MODEL, "--lcm-url", "memq://", "--mode", mode, "--exit-after", "0.3",
            "--telemetry-url", "memq://", "--no-state-ms", "1", "--goal", "0.1,0,0,0,0,0", "--duration", "2"]
    code, err, out = run(args)
    s = summary(out)
    assert code == 0 and s["exit"] == "exit-after", err
    # not before its time (a loaded host may make it later: no upper bound on the wall clock)
    # load-free: a lower bound, which a loaded host only makes larger
    assert s["wall_s"] >= 0.29, s["wall_s"]
    assert s["goals_received"] == 0 and s["states_received"] == 0
    if mode == "realtime":
        # every 1 ms deadline of its 0.3 s counted once, run or skipped (a loaded host skips
        # some), none beyond the node's own wall time; every cycle answered
        deadlines = s["cycles"] + s["cycles_skipped"]
        # load-free: deadlines counted, run or skipped, within the node's own time
        assert 299 <= deadlines <= s["wall_s"] * 1000 + 2, (s["cycles"], s["cycles_skipped"], s["wall_s"])
        assert s["cycles"] >= 1 and s["commands_no_state"] == s["commands_sent"] == s["cycles"]
    else:
        assert s["cycles"] == 0 and s["commands_sent"] == 0


@pytest.mark.parametrize("args, line", [
    (["--prefix", LONG], "sbms-plant: --prefix: '" + LONG + "' is longer than"),
    (["--model", MODEL, "--base-twist0", "1,2"], "sbms-plant: --base-twist0: needs 6 numbers, got 2"),
    ([], "sbms-plant: --model FILE is required (see --help)"),
    (["--model", "/nonexistent/m.json"], "sbms-plant: /nonexistent/m.json: "),
    (["--model", MODEL, "--q0", "0.1,0.2"], "sbms-plant: --q0 and --qd0 need 6 numbers (the model's n)"),
    (["--model", MODEL, "--faults", "/nonexistent/f.json"], "sbms-plant: --faults /nonexistent/f.json: "),
])
@pytest.mark.req("SBMS-NODE-001", "SBMS-ERR-001")
def test_plant_bad_start_is_one_line_and_status_2(args, line):
    code, err, out = run([PLANT, *args])
    assert code == 2 and len(err) == 1 and err[0].startswith(line), err
    assert out == ""


@pytest.mark.parametrize("text, line", [
    ("[1, 2]", "not a JSON object"),
    ('{"seed": -1, "faults": []}', "seed: must be an integer in [0, 2^53]"),
    ('{"seed": "x", "faults": []}', "seed: must be an integer in [0, 2^53]"),
    ('{"faults": [{"type": "sensor.bias", "t0": 0, "joints": [9], "q": 0.01}]}', "joints"),
])
@pytest.mark.req("SBMS-FLT-002", "SBMS-ERR-001")
def test_plant_fault_file_defect_is_named(tmp_path, text, line):
    f = tmp_path / "f.json"
    f.write_text(text)
    code, err, out = run([PLANT, "--model", MODEL, "--faults", f])
    assert code == 2 and len(err) == 1 and err[0].startswith(f"sbms-plant: --faults {f}: "), err
    assert line in err[0], err


@pytest.mark.req("SBMS-PLT-009", "SBMS-FLT-002")
def test_plant_ignores_transport_faults_and_times_out_without_commands(tmp_path):
    # transport faults belong to the relay: the plant says so once and runs; a lockstep
    # plant that hears no command gives up after --cmd-timeout with status 3
    f = tmp_path / "f.json"
    f.write_text(json.dumps({"seed": 2, "faults": [{"type": "transport.flood", "channel": "state", "t0": 0.0, "t1": 0.1, "rate_hz": 10, "kind": "garbage"}],
                             "transport": {"state": {"p_drop": 0.1}}}))
    code, err, out = run([PLANT, "--model", MODEL, "--lcm-url", "memq://", "--mode", "lockstep",
                          "--cmd-timeout", "0.2", "--faults", f])
    assert code == 3, err
    assert f"sbms-plant: --faults {f}: transport faults and floods are ignored by the plant" in err
    s = summary(out)
    assert s["stop"] == "timeout" and s["steps"] == 0 and s["commands_received"] == 0


def case_faulted_plant(r, fault_file, exchanges=30):
    p = r.plant("--duration", str(exchanges * 1e-3), "--faults", fault_file, "--seed", "5", mode="lockstep")
    for k in range(exchanges):
        if r.wait_for("SBMS_STATE", lambda m, k=k: m.seq == k, 2.0) is None:
            break
        r.publish_command([0.0] * 6, seq=k, state_seq=k)
    code = p.wait(10.0)
    return {"exit": code, "states": [(m.seq, list(m.q[:6]), list(m.qd[:6])) for _, m in r.states]}


@pytest.mark.skipif(not rig.sil.namespace_available()[0], reason="no network namespace")
@pytest.mark.req("SBMS-FLT-002", "SBMS-PLT-010")
def test_plant_fault_file_biases_the_sensor_and_the_actuator(tmp_path):
    # zero torque commanded, the arm at rest: a sensor bias of 0.01 rad on joint 0 from
    # t = 0.01 s shows in the published q from then on (exactly: the true q stays 0 on
    # that joint only if nothing moves it); an actuator bias of 1 N m on joint 2 from t = 0
    # turns joint 2 (qd > 0 after the first step), the others only through the coupling
    f = tmp_path / "f.json"
    f.write_text(json.dumps({"faults": [{"type": "sensor.bias", "t0": 0.01, "joints": [0], "q": 0.01},
                                        {"type": "actuator.bias", "t0": 0.0, "joints": [2], "tau": 1.0}]}))
    res = rig.run_case(__file__, "case_faulted_plant", fault_file=str(f))
    plant = res["processes"]["plant"]
    assert res["exit"] == 0, plant["stderr_tail"]
    st = {seq: (q, qd) for seq, q, qd in res["states"]}
    assert abs(st[5][0][0]) < 1e-6                         # before t0: no bias
    for k in range(11, 30):                                 # state k at t = k ms
        assert abs(st[k][0][0] - 0.01) < 1e-4, (k, st[k][0][0])
    assert st[20][1][2] > 0.0                               # the actuator bias moves joint 2
    s = plant["summary"]
    assert s["commands_applied"] == 30 and s["tau_applied_max_Nm"] == pytest.approx(1.0)


@pytest.mark.req("SBMS-NODE-002", "SBMS-ERR-001")
def test_controller_prefix_that_is_no_channel_pattern_cannot_subscribe():
    # LCM subscribes by regular expression: a prefix "(" makes the state channel's pattern
    # invalid, and the node says so instead of running deaf
    code, err, out = run([CTL, "--model", MODEL, "--lcm-url", "memq://", "--prefix", "("])
    assert code == 1 and err[-1] == "sbms-controller: cannot subscribe (prefix too long?)", err
    assert out == ""


def case_idle_hold_torque(r, gains):
    # lockstep, --idle-hold: the first state sets the hold point, the second is 0.001 rad off
    # on joint 3 and at rest, so tau = H*(q) Kp e + c*(q, 0) = Kp H*(q) e exactly
    r.controller("--idle-hold", *gains, mode="lockstep")
    q0 = [0.1, -0.2, 0.3, 0.2, -0.1, 0.05]
    q1 = list(q0)
    q1[3] += 0.001
    taus = []
    for seq, q in ((0, q0), (1, q1)):
        r.publish_state(seq, seq * 1000, q)
        m = r.wait_for("SBMS_COMMAND", lambda c, seq=seq: c.state_seq == seq, 5.0)
        taus.append(list(m[1].tau[:6]) if m is not None else None)
    return {"tau": taus}


@pytest.mark.skipif(not rig.sil.namespace_available()[0], reason="no network namespace")
@pytest.mark.req("SBMS-NODE-001", "SBMS-CTL-003")
def test_controller_kp_and_kv_options_set_the_gains():
    # --kp 100 alone: Kv = 2 sqrt(100); the default --wn 20 is Kp 400; at rest only Kp acts,
    # so the torque of the same offset scales by exactly 100/400; --kp 400 --kv 1 equals --wn 20
    ref = rig.run_case(__file__, "case_idle_hold_torque", gains=[])["tau"]
    low = rig.run_case(__file__, "case_idle_hold_torque", gains=["--kp", "100"])["tau"]
    same = rig.run_case(__file__, "case_idle_hold_torque", gains=["--kp", "400", "--kv", "1"])["tau"]
    assert ref[0] == [0.0] * 6 and ref[1] is not None and 1e-3 < max(abs(t) for t in ref[1]) < 20.0  # not saturated
    for j in range(6):
        assert low[1][j] == pytest.approx(0.25 * ref[1][j], rel=1e-12, abs=1e-15)
        assert same[1][j] == pytest.approx(ref[1][j], rel=1e-12, abs=1e-15)


TREE_MSG = ("links[0].parent: unknown key (kinematic trees are not supported yet: \"parent\", "
            "\"joint\" and \"ee\" belong to a tree format; this loader reads serial chains only)")


def _tree_model(tmp_path):
    # table1 with a parent on its first link: a key of a tree format, which read as a serial
    # chain would make every number the node computes wrong
    m = json.loads((REPO_ROOT / "models" / "table1.json").read_text())
    m["links"][0]["parent"] = -1
    f = tmp_path / "tree.json"
    f.write_text(json.dumps(m))
    return f


@pytest.mark.parametrize("prog, extra", [
    (CTL, ["--lcm-url", "memq://", "--exit-after", "0.1"]),
    (PLANT, ["--lcm-url", "memq://", "--duration", "0.01"]),
    (rig.BIN_DIR / "sbms-sil", ["--duration", "0.01"]),
], ids=["controller", "plant", "sil"])
@pytest.mark.req("SBMS-MOD-014", "SBMS-NODE-001", "SBMS-ERR-001")
def test_node_refuses_a_model_with_a_parent_key_at_start(tmp_path, prog, extra):
    f = _tree_model(tmp_path)
    code, err, out = run([prog, "--model", f, *extra])
    assert code == 2 and err == [f"{prog.name}: {f}: {TREE_MSG}"], (code, err)
    assert out == ""                                        # nothing ran: no summary



RELAY = rig.BIN_DIR / "sbms-fault-relay"


@pytest.mark.parametrize("text, line", [
    ('{"seed": 1, "fualts": [{"type": "sensor.bias", "t0": 0, "q": 0.01}]}', "fualts: unknown key"),
    ('{"transport\\u0000": {"state": {"p_drop": 0.5}}}', "a \\u0000 escape (a NUL character) in a string"),
], ids=["misspelt", "nul_escape"])
@pytest.mark.parametrize("prog", ["plant", "relay"])
@pytest.mark.req("SBMS-IF-009", "SBMS-FLT-002", "SBMS-ERR-001")
def test_scenario_file_with_an_unknown_key_is_refused_by_plant_and_relay(tmp_path, prog, text, line):
    # a misspelt "faults" ran the plant without any, a key cut at \u0000 read as "transport"
    f = tmp_path / "f.json"
    f.write_text(text)
    if prog == "plant":
        argv, head = [PLANT, "--model", MODEL, "--lcm-url", "memq://", "--faults", f], f"sbms-plant: --faults {f}: "
    else:
        argv, head = [RELAY, "--plant-url", "memq://a", "--controller-url", "memq://b", "--faults", f,
                      "--duration", "0.01"], f"sbms-fault-relay: {f}: "
    code, err, out = run(argv)
    assert code == 2 and err == [head + line], (code, err)
    assert out == ""
