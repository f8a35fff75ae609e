"""The controller's loop never blocks on its stderr: stderr is a pipe that nobody reads and
that is full before the controller starts (64 KiB written into it through a second,
non-blocking open file description until EAGAIN, so that the controller's own descriptor
stays blocking and ANY write to it would block). Its lines go through the log ring
(firmware/platform/sbms_logq.h), whose drain thread is the only one that waits; the ring is set to
2 lines (--log-lines 2), so that the warnings the test provokes (undecodable states and
goals, reported rate-limited) overflow it and are counted as dropped.

  realtime  1 kHz, states streamed with undecodable junk beside each for ~5 s: commands
            keep coming (counted against the states sent and the controller's own cycles),
            the latest states are answered, the watchdog still takes the torque away when
            the states stop (FAULT, zero torque), log_dropped > 0 in the final health and in
            the summary, and SIGTERM ends it with its summary.
  lockstep  the same pipe: every state sent gets its command (count equality, each state's
            seq answered), the dropped count reported.

  plant     sbms-plant in realtime with the same pipe, fed undecodable commands (reported
            rate-limited from inside its loop): it runs its whole duration (every step)
            and publishes its states.

On the code before the ring, the controller blocks in its first write after the pipe is
full (the "goals are NOT authenticated" line at start-up), subscribes to nothing and sends
no command: both controller cases fail at their first wait; the plant blocks in its loop
at its first report line and never reaches its duration.
"""

import fcntl
import json
import os
import signal
import subprocess
import time

import pytest

from sbms_tools import rig
from sbms_tools.rig import mono_s

pytestmark = [pytest.mark.skipif(not (rig.BIN_DIR / "sbms-controller").exists(), reason="not built"),
              pytest.mark.skipif(not rig.sil.namespace_available()[0], reason="no network namespace")]

FAULT = 3
# the ring's depth for these runs; [] runs the controller without the option (as the code
# before the ring was: its table has no --log-lines)
LOG_LINES = ["--log-lines", "2"]


def _full_pipe():
    """A pipe whose buffer is full: (read end, write end, bytes in it). The write end is
    left blocking; the bytes go in through a second open file description of it that is
    non-blocking, until EAGAIN."""
    rfd, wfd = os.pipe()
    wn = os.open(f"/proc/self/fd/{wfd}", os.O_WRONLY | os.O_NONBLOCK)
    filled = 0
    for size in (4096, 1):
        while True:
            try:
                filled += os.write(wn, b"f" * size)
            except BlockingIOError:
                break
    os.close(wn)
    assert fcntl.fcntl(wfd, fcntl.F_GETFL) & os.O_NONBLOCK == 0
    return rfd, wfd, filled


def _start(r, mode, node="sbms-controller", extra=None):
    rfd, wfd, filled = _full_pipe()
    argv = [str(rig.BIN_DIR / node), "--model", str(rig.MODEL), "--lcm-url", r.url,
            "--prefix", r.prefix, "--mode", mode,
            *(extra if extra is not None else ["--rate", "1000", *LOG_LINES])]
    p = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=wfd, stdin=subprocess.DEVNULL)
    os.close(wfd)        # the child's copy is the only writer; rfd stays open, never read
    return p, rfd, filled


def _stop(p, rfd):
    """SIGTERM; the summary (None if the process did not end within 20 s: then killed)."""
    p.send_signal(signal.SIGTERM)
    try:
        out, _ = p.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        p.kill()
        p.communicate()
        os.close(rfd)
        return None, None
    os.close(rfd)
    lines = [ln for ln in out.decode().splitlines() if ln.startswith("{")]
    return (json.loads(lines[-1]) if lines else None), p.returncode


def case_realtime(r, seconds=5.0):
    r.unsubscribe("SBMS_STATE", "SBMS_GOAL")          # only what the controller sends
    p, rfd, filled = _start(r, "realtime")
    res = {"filled": filled}
    try:
        # the loop runs: a command without any state (the old code never gets here)
        first = r.wait_for("SBMS_COMMAND", lambda m: True, 15.0)
        res["started"] = first is not None
        if first is None:
            return res
        q0 = [0.0] * 6
        n = int(seconds * 1000)
        t0 = mono_s()
        for k in range(n):
            deadline = t0 + k * 1e-3
            now = mono_s()
            if deadline - now > 5e-4:
                time.sleep(deadline - now - 4e-4)
            r.publish_state(k, k * 1000, q0)
            r.publish_raw("SBMS_STATE", b"not a state")
            r.publish_raw("SBMS_GOAL", b"not a goal")
        t_last = mono_s()
        res["states_sent"] = n
        # no state any more: the watchdog's FAULT with zero torque
        fault = r.wait_for("SBMS_COMMAND", lambda m: m.mode == FAULT and max(abs(x) for x in m.tau) == 0.0
                           and m.state_seq == n - 1, 5.0)
        res["fault_after_stop"] = fault is not None and fault[0] > t_last
        during = [m for t, m in r.commands if t0 <= t <= t_last]
        res["commands_during_stream"] = len(during)
        res["last_state_seq_answered"] = max((m.state_seq for _, m in r.commands), default=-1)
        res["commands_seen"] = len(r.commands)
    finally:
        res["summary"], res["status"] = _stop(p, rfd)
    res["final_health"] = r.health("controller", wait_s=2.0)
    return res


def case_lockstep(r, count=1000):
    r.unsubscribe("SBMS_STATE", "SBMS_GOAL")
    p, rfd, filled = _start(r, "lockstep")
    res = {"filled": filled, "answered": 0, "missing": []}
    q0 = [0.0] * 6
    seq = 0
    try:
        # the first state is sent until it is answered (the subscription is up)
        got = None
        for _ in range(150):
            r.publish_state(seq, seq * 1000, q0)
            got = r.wait_for("SBMS_COMMAND", lambda m: m.state_seq == 0, 0.1)
            if got is not None:
                break
        res["started"] = got is not None
        if got is None:
            return res
        for seq in range(1, count + 1):
            r.publish_raw("SBMS_GOAL", b"not a goal")       # a warning beside each state
            r.publish_state(seq, seq * 1000, q0)
            s = seq
            if r.wait_for("SBMS_COMMAND", lambda m: m.state_seq == s, 5.0) is None:
                res["missing"].append(seq)
        res["last_seq"] = count
    finally:
        res["summary"], res["status"] = _stop(p, rfd)
    cmds = [m for _, m in r.commands]
    res["commands_seen"] = len(cmds)
    res["distinct_state_seq"] = len({m.state_seq for m in cmds})
    return res


def case_plant(r, duration=3.5):
    r.unsubscribe("SBMS_COMMAND", "SBMS_GOAL")
    p, rfd, filled = _start(r, "realtime", node="sbms-plant", extra=["--duration", str(duration)])
    res = {"filled": filled, "junk_sent": 0}
    # junk commands until the plant ends (at its duration) or 60 s pass
    t_end = mono_s() + 60.0
    while p.poll() is None and mono_s() < t_end:
        r.publish_raw("SBMS_COMMAND", b"not a command")
        res["junk_sent"] += 1
        time.sleep(1e-3)
    res["ended_by_itself"] = p.poll() is not None
    res["summary"], res["status"] = _stop(p, rfd) if p.poll() is None else (None, None)
    if res["ended_by_itself"]:
        out = p.stdout.read().decode()
        os.close(rfd)
        lines = [ln for ln in out.splitlines() if ln.startswith("{")]
        res["summary"], res["status"] = (json.loads(lines[-1]) if lines else None), p.returncode
    res["states_seen"] = len(r.states)
    return res


@pytest.mark.req("SBMS-NODE-010", "SBMS-LOG-004", "SBMS-LOG-005", "SBMS-LOG-006", "SBMS-WDG-001")
def test_realtime_loop_runs_on_with_stderr_a_full_pipe():
    res = rig.run_case(__file__, "case_realtime", timeout_s=180.0)
    assert res["filled"] >= 4096
    assert res["started"], "no command: the controller did not get to its loop"
    s = res["summary"]
    assert s is not None and res["status"] == 0, "no summary after SIGTERM within 20 s"
    assert s["exit"] == "signal"
    # commands kept coming: one per cycle, and the states of the whole stream were answered
    # (a loop blocked at any point would have answered none after it)
    assert s["commands_sent"] == s["cycles"] > 0
    assert 0.9 * s["cycles"] <= res["commands_seen"] <= s["commands_sent"]
    assert res["commands_during_stream"] > 0
    assert res["last_state_seq_answered"] == res["states_sent"] - 1
    assert s["states_undecodable"] > 0 and s["goals_undecodable"] > 0
    # the watchdog still works: FAULT and zero torque once the states stopped
    assert res["fault_after_stop"], res
    # the lines that did not fit are counted, in the summary and in the final health
    assert s["log_dropped"] > 0
    h = res["final_health"]
    assert h is not None and h["final"] == 1
    assert 0 < h["counters"]["log_dropped"] <= s["log_dropped"]


@pytest.mark.req("SBMS-NODE-010", "SBMS-LOG-004", "SBMS-LOG-005")
def test_lockstep_answers_every_state_with_stderr_a_full_pipe():
    res = rig.run_case(__file__, "case_lockstep", timeout_s=180.0)
    assert res["started"], "no answer: the controller did not get to its loop"
    assert res["missing"] == []
    s = res["summary"]
    assert s is not None and res["status"] == 0
    # every state received got its command: count equality (the first state may have been
    # received more than once before its answer was heard), each seq answered
    assert s["states_received"] == s["commands_sent"] == res["commands_seen"] >= res["last_seq"] + 1
    assert res["distinct_state_seq"] == res["last_seq"] + 1
    assert s["goals_undecodable"] == res["last_seq"]
    assert s["log_dropped"] > 0


@pytest.mark.req("SBMS-NODE-010", "SBMS-LOG-004")
def test_realtime_plant_runs_its_duration_with_stderr_a_full_pipe():
    res = rig.run_case(__file__, "case_plant", timeout_s=180.0)
    assert res["ended_by_itself"], "the plant did not reach its duration (blocked?)"
    s = res["summary"]
    assert res["status"] == 0 and s["stop"] == "duration", s
    # 3.5 s of simulated time in 1 ms steps, the states published (none lost to a block)
    assert s["steps"] == 3500 and s["sim_time_s"] == pytest.approx(3.5, abs=1e-9), s
    assert s["commands_undecodable"] > 0
    # junk all along: a rate-limited line at about 0, 1, 2 and 3 s of the plant's clock (at
    # least 4 in 3.5 s, whatever the load); the drain thread blocks on the first, the ring
    # (2 lines deep in the plant) holds two more: at least one is dropped, and counted
    assert s["log_dropped"] >= 1, s
    assert 0.9 * s["states_sent"] <= res["states_seen"] <= s["states_sent"]
