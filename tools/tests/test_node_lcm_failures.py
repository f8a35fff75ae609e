"""The nodes' LCM failure paths, hit in the running programs by fault injection.

Fault: tests/shim/lcm_fail.c, preloaded into sbms-controller or sbms-plant, makes one LCM
call (lcm_handle, lcm_handle_timeout, lcm_publish, lcm_get_fileno, lcm_subscribe) fail
from its N+1-th call on, as LCM reports a failure. Everything else is real: the built
nodes, LCM over UDP inside a private network namespace (tools/sbms_tools/rig.py), or
memq:// where a node runs alone.
Expected (firmware/app/README.md, sim/README.md, the nodes' usage): the node exits with
status 1 (3 for a lockstep plant's timeout), one error line naming the call that failed
(and the channel, for a publish), its JSON summary on stdout complete (stop/exit
"error"); the controller's last command is zero torque in FAULT answering the state its
last command answered (docs/design-notes.md, "Safety behaviour of the controller"); the
plant's summary counts every state it published (the rig saw them all). A publish failure
of the controller is counted and reported, and the controller runs on.
"""

import json
import os
import re
import subprocess
import time

import pytest

from sbms_tools import BIN_DIR, rig

SHIM = BIN_DIR.parent / "lib" / "liblcm_fail.so"
CONTROLLER = BIN_DIR / "sbms-controller"
PLANT = BIN_DIR / "sbms-plant"
MODEL = rig.MODEL
GOAL = "0.3,-0.2,0.25,0.1,-0.15,0.2"

pytestmark = [pytest.mark.skipif(not (SHIM.exists() and CONTROLLER.exists() and PLANT.exists()),
                                 reason="not built (make tests)")]
needs_ns = pytest.mark.skipif(not rig.sil.namespace_available()[0], reason="no network namespace")


def shim_env(spec, full=False):
    env = {"LD_PRELOAD": str(SHIM), "SBMS_LCM_FAIL": spec}
    return {**os.environ, **env} if full else env


def summary_of(lines):
    js = [json.loads(ln) for ln in lines if ln.startswith("{")]
    return js[-1] if js else None


def errors(stderr):
    """The stderr lines that are not start-up notes."""
    return [ln for ln in stderr if ln.strip() and "NOT authenticated" not in ln and ": ready" not in ln]


def one_failure_line(stderr, expected):
    """Exactly one line says what failed (or names an error), and it is `expected`; the
    others are the node's usual reports (rate-limited counts, goal verdicts)."""
    errs = errors(stderr)
    failed = [ln for ln in errs if "failed" in ln or "error" in ln.lower()]
    assert failed == [expected], errs


def cmd_dict(m):
    return {"seq": m.seq, "state_seq": m.state_seq, "mode": m.mode, "faults": m.faults,
            "tau": list(m.tau[:m.n]), "n": m.n}


# ---- scenarios (run inside the namespace by rig.run_case) --------------------------------

def case_controller_handle_fails(r, mode, handled, publish_ok=None):
    """A controller tracking a goal; its lcm_handle fails after `handled` calls (and its
    command publishes after publish_ok, if given)."""
    # lockstep takes --goal at the first state; a realtime controller refuses a goal until
    # its watchdog has states (NO_STATE), so there the goal comes over LCM after 50 states
    # (and its watchdog is widened: this Python stream is not a 1 kHz plant under load)
    goal = (("--goal", GOAL, "--duration", "2") if mode == "lockstep"
            else ("--stale-cycles", "100", "--no-state-ms", "500"))
    spec = f"lcm_handle:{handled}" + (f",lcm_publish/SBMS_COMMAND:{publish_ok}" if publish_ok is not None else "")
    p = r.controller(*goal, "--exit-after", "10", mode=mode, env=shim_env(spec))
    q = [0.0] * 6
    k = 0
    t0 = rig.mono_s()
    while p.p.poll() is None and k < 3000:
        r.publish_state(k, k * 1000, q)
        k += 1
        if mode == "realtime" and k % 50 == 0 and not any(m.mode == 1 for _, m in r.commands):
            # until one is taken: a state late under load is a FAULT, 10 fresh ones recover
            r.publish_goal([float(x) for x in GOAL.split(",")], 2.0, seq=k // 50)
        if mode == "lockstep":
            # the answer first: one state in flight, as a lockstep plant does
            r.wait_for("SBMS_COMMAND", lambda m, s=k - 1: m.state_seq == s, 0.5)
        else:
            deadline = t0 + k * 1e-3
            while rig.mono_s() < deadline:
                time.sleep(2e-4)
    code = p.wait(5.0)
    time.sleep(0.2)   # the last datagrams
    return {"exit": code, "states_sent": k, "stderr": p.stderr, "stdout": p.stdout,
            "commands": [cmd_dict(m) for _, m in r.commands]}


def case_plant_fails(r, mode, spec, extra=()):
    """A plant driven by a real controller; one of the plant's LCM calls fails."""
    c = r.controller("--goal", GOAL, "--duration", "2", mode=mode)
    p = r.plant("--duration", "5", "--cmd-timeout", "2", *extra, mode=mode, env=shim_env(spec))
    code = p.wait(15.0)
    time.sleep(0.2)
    c.stop()
    return {"exit": code, "stderr": p.stderr, "stdout": p.stdout, "prefix": r.prefix,
            "states": [(m.seq, m.flags) for _, m in r.states],
            "health": r.health("plant")}


# ---- the controller ------------------------------------------------------------------------

def check_safe_last_command(cmds):
    assert len(cmds) >= 2, cmds
    last, before = cmds[-1], cmds[-2]
    assert last["tau"] == [0.0] * 6 and last["mode"] == 3, last        # zero torque, FAULT
    assert last["state_seq"] == before["state_seq"] and last["seq"] == before["seq"] + 1, (before, last)
    # the controller was commanding motion before: the zero is the exit's, not the law's
    assert max(abs(t) for c in cmds[:-1] for t in c["tau"]) > 1e-3


@needs_ns
# realtime: 2000 handled messages (about 2 s of states) leave a loaded host the time to have
# the goal taken and tracked before the failure (with 600, a host under full CPU load once
# failed before the law had commanded anything)
@pytest.mark.parametrize("mode,handled", [("lockstep", 40), ("realtime", 2000)])
@pytest.mark.req("SBMS-NODE-009")
def test_controller_lcm_handle_failure_exits_1_after_a_zero_torque_command(mode, handled):
    res = rig.run_case(__file__, "case_controller_handle_fails", mode=mode, handled=handled)
    assert res["exit"] == 1, res
    one_failure_line(res["stderr"], "sbms-controller: lcm_handle failed")
    s = summary_of(res["stdout"])
    assert s is not None and s["exit"] == "error", res["stdout"]
    cmds = res["commands"]
    if mode == "lockstep":
        # one answer per handled state (0..39), then the zero-torque command answering state 39
        assert [c["state_seq"] for c in cmds] == list(range(40)) + [39], [c["state_seq"] for c in cmds]
        assert cmds[-2]["mode"] == 1 and max(abs(t) for t in cmds[-2]["tau"]) > 1e-3, cmds[-2]
    check_safe_last_command(cmds)


@needs_ns
@pytest.mark.req("SBMS-NODE-009")
def test_controller_failing_at_its_first_state_sends_nothing():
    # lcm_handle fails on the first state: no command was ever sent, none is sent at exit
    res = rig.run_case(__file__, "case_controller_handle_fails", mode="lockstep", handled=0)
    assert res["exit"] == 1, res
    one_failure_line(res["stderr"], "sbms-controller: lcm_handle failed")
    assert res["commands"] == [] and summary_of(res["stdout"])["commands_sent"] == 0, res


@needs_ns
@pytest.mark.req("SBMS-NODE-009")
def test_controller_says_so_when_its_zero_torque_command_at_exit_cannot_go_out():
    # 5 states answered, then lcm_handle fails and so does the publish of the zero command
    res = rig.run_case(__file__, "case_controller_handle_fails", mode="lockstep", handled=5,
                       publish_ok=5)
    assert res["exit"] == 1, res
    # (and, as every publish failure, in the rate-limited count at exit)
    errs = [ln for ln in errors(res["stderr"]) if ("fail" in ln or "could not" in ln) and "(total" not in ln]
    assert errs == ["sbms-controller: lcm_handle failed",
                    "sbms-controller: the zero-torque command at exit could not be published"], errs
    assert [c["state_seq"] for c in res["commands"]] == [0, 1, 2, 3, 4]
    s = summary_of(res["stdout"])
    assert s["exit"] == "error" and s["publish_errors"] == 1 and s["commands_sent"] == 5, s


@pytest.mark.req("SBMS-NODE-009")
def test_controller_without_a_file_descriptor_exits_1_instead_of_running_deaf():
    r = subprocess.run([str(CONTROLLER), "--model", str(MODEL), "--lcm-url", "memq://", "--exit-after", "2",
                        "--telemetry-url", "memq://"],
                       capture_output=True, text=True, timeout=10, env=shim_env("lcm_get_fileno:0", full=True))
    assert r.returncode == 1, (r.returncode, r.stderr)
    assert errors(r.stderr.splitlines()) == [
        "sbms-controller: lcm_get_fileno failed: LCM gave no file descriptor"], r.stderr
    assert "ready" not in r.stderr and r.stdout == ""


@needs_ns
@pytest.mark.req("SBMS-NODE-009")
def test_controller_publish_failures_are_counted_and_it_runs_on():
    res = rig.run_case(__file__, "case_controller_publish_fails")
    assert res["exit"] == 0 and res["stopped_by"] == "SIGTERM", res
    s = summary_of(res["stdout"])
    # commands 0..19 went out, every later one failed and was counted, the loop went on
    assert res["commands"] == 20
    assert s["publish_errors"] >= 100 and s["cycles"] >= 120, s
    # reported rate-limited, every failure mentioned: the lines add up to the count
    mentioned = 0
    for ln in res["stderr"]:
        m = re.search(r": (\d+) publish or encode failure", ln)
        mentioned += int(m.group(1)) if m else 0
        m = re.search(r"publish failures: (\d+) more suppressed", ln)
        mentioned += int(m.group(1)) if m else 0
    assert mentioned == s["publish_errors"], res["stderr"]
    assert not any("lcm_handle" in ln or "error" in ln for ln in res["stderr"]), res["stderr"]


def case_controller_publish_fails(r):
    p = r.controller("--rate", "1000", env=shim_env("lcm_publish/SBMS_COMMAND:20"))
    rig.stream_states(r, [0.0] * 6, 300)
    alive = p.p.poll() is None
    p.stop()
    time.sleep(0.1)
    return {"exit": p.p.returncode if alive else -999, "stopped_by": p.killed, "stdout": p.stdout,
            "stderr": p.stderr, "commands": len(r.commands)}


# ---- the plant -----------------------------------------------------------------------------

@needs_ns
@pytest.mark.parametrize("mode,calls", [("lockstep", 30), ("realtime", 200)])
@pytest.mark.req("SBMS-NODE-009")
def test_plant_lcm_handle_timeout_failure_exits_1_with_its_summary(mode, calls):
    res = rig.run_case(__file__, "case_plant_fails", mode=mode, spec=f"lcm_handle_timeout:{calls}")
    assert res["exit"] == 1, res
    one_failure_line(res["stderr"], "sbms-plant: lcm_handle_timeout failed: Input/output error")
    s = summary_of(res["stdout"])
    assert s is not None and s["stop"] == "error", res["stdout"]
    # every state the plant made was published and seen, none lost in its output; no final
    # state: LCM failed (the controller's watchdog or timeout takes over)
    assert s["states_sent"] == len(res["states"]) > 1 and s["publish_errors"] == 0, (s, len(res["states"]))
    assert all(flags & 4 == 0 for _, flags in res["states"])
    assert res["health"] is not None and res["health"]["final"] == 1
    assert res["health"]["counters"]["states_sent"] == s["states_sent"]


@needs_ns
@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
@pytest.mark.req("SBMS-NODE-009")
def test_plant_state_publish_failure_exits_1_naming_the_channel(mode):
    res = rig.run_case(__file__, "case_plant_fails", mode=mode, spec="lcm_publish/SBMS_STATE:25")
    assert res["exit"] == 1, res
    one_failure_line(res["stderr"], f"sbms-plant: lcm_publish failed: {res['prefix']}SBMS_STATE")
    s = summary_of(res["stdout"])
    assert s is not None and s["stop"] == "error" and s["publish_errors"] == 1, res["stdout"]
    assert [seq for seq, _ in res["states"]] == list(range(25))
    assert res["health"]["final"] == 1 and res["health"]["counters"]["publish_errors"] == 1


@pytest.mark.req("SBMS-NODE-009", "SBMS-PLT-009")
def test_plant_timeout_is_what_it_reports_when_the_final_publishes_fail_too():
    # state 0 and its health go out (2 publishes), nothing answers, the final state and the
    # final health fail: status 3 and the timeout's line, not the last publish failure's
    r = subprocess.run([str(PLANT), "--model", str(MODEL), "--lcm-url", "memq://", "--cmd-timeout", "0.2"],
                       capture_output=True, text=True, timeout=10, env=shim_env("lcm_publish:2", full=True))
    assert r.returncode == 3, r.stderr
    errs = errors(r.stderr.splitlines())
    assert errs[-1] == "sbms-plant: no command for state seq 0 within 0.200 s", errs
    assert not any("lcm_publish failed" in ln for ln in errs), errs
    s = summary_of(r.stdout.splitlines())
    assert s["stop"] == "timeout" and s["publish_errors"] == 2, s


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
@pytest.mark.parametrize("spec,channel", [("lcm_publish:0", "SBMS_STATE"),
                                          ("lcm_publish/SBMS_HEALTH:0", "SBMS_HEALTH")])
@pytest.mark.req("SBMS-NODE-009")
def test_plant_first_publish_failure_names_its_channel(mode, spec, channel):
    # the first state fails, or it goes out and the health message with it fails
    r = subprocess.run([str(PLANT), "--model", str(MODEL), "--lcm-url", "memq://", "--mode", mode],
                       capture_output=True, text=True, timeout=10, env=shim_env(spec, full=True))
    assert r.returncode == 1, r.stderr
    one_failure_line(r.stderr.splitlines(), f"sbms-plant: lcm_publish failed: {channel}")
    s = summary_of(r.stdout.splitlines())
    assert s["stop"] == "error" and s["states_sent"] == 1 and s["steps"] == 0, s


@needs_ns
@pytest.mark.req("SBMS-NODE-009")
def test_plant_lockstep_final_state_publish_failure_exits_1():
    # 10 exchanges of 1 ms: states 0..9 go out, the final state (10) fails
    res = rig.run_case(__file__, "case_plant_fails", mode="lockstep", spec="lcm_publish/SBMS_STATE:10",
                       extra=("--duration", "0.01"))
    assert res["exit"] == 1, res
    one_failure_line(res["stderr"], f"sbms-plant: lcm_publish failed: {res['prefix']}SBMS_STATE")
    assert [seq for seq, _ in res["states"]] == list(range(10))
    s = summary_of(res["stdout"])
    assert s["stop"] == "error" and s["steps"] == 10 and s["publish_errors"] == 1, s


@pytest.mark.req("SBMS-NODE-009")
def test_plant_refused_subscription_is_an_lcm_failure_status_1():
    r = subprocess.run([str(PLANT), "--model", str(MODEL), "--lcm-url", "memq://"],
                       capture_output=True, text=True, timeout=10, env=shim_env("lcm_subscribe:0", full=True))
    assert r.returncode == 1, r.stderr
    assert errors(r.stderr.splitlines()) == ["sbms-plant: cannot subscribe: SBMS_COMMAND"], r.stderr


@pytest.mark.req("SBMS-NODE-009")
def test_both_nodes_link_liblcm_dynamically_so_the_shim_reaches_them():
    for exe in (CONTROLLER, PLANT):
        out = subprocess.run(["ldd", str(exe)], capture_output=True, text=True, check=True).stdout
        assert any(ln.strip().startswith("liblcm.so") for ln in out.splitlines()), (exe, out)
