"""A forged, well-formed state at the lockstep controller node does not re-time it.

Fault: in a lockstep run (states 1 ms apart in simulation time, health every 50 ms of that
time), another process publishes one state_t that decodes but does not continue the
stream: seq 2^50, utime 2^60 us (36 000 years). Expected: the controller rejects it (one
seq jump), answers it with zero torque at its own clock (the answer's utime is that of the
last state of the stream), and keeps its health on the states' clock: a health message
every 50 ms of simulation time after the forged state as before it (before the fix, the
health schedule took the forged utime as the time and no periodic health followed).

A second forged state, seq 909 with the next period's utime among states 0..13 whose
state 12 the transport lost: one time warp and nothing else (a zero-torque STREAM-flagged
answer); the loss count follows the stream's own messages, so states_lost is 1, not 900
(SBMS-STR-005; the same case as tests/test_controller_node.c, here through the program).
"""

import time

import pytest

from sbms_tools import rig

pytestmark = [pytest.mark.skipif(not (rig.BIN_DIR / "sbms-controller").exists(), reason="not built"),
              pytest.mark.skipif(not rig.sil.namespace_available()[0], reason="no network namespace")]

Q = [0.0] * 6
PERIOD_US = 1000


def case_forged_state(r, before=200, after=400):
    r.controller("--health-period", "0.05", mode="lockstep")
    seq = 0
    for _ in range(before):
        r.publish_state(seq, seq * PERIOD_US, Q)
        if r.wait_for("SBMS_COMMAND", lambda m, s=seq: m.state_seq == s, 2.0) is None:
            raise RuntimeError(f"no answer to state {seq}")
        seq += 1
    n_health0 = len([m for _, m in r.seen("SBMS_HEALTH")])
    r.publish_state(2 ** 50, 2 ** 60, Q)
    forged = r.wait_for("SBMS_COMMAND", lambda m: m.state_seq == 2 ** 50, 2.0)
    for _ in range(after):
        r.publish_state(seq, seq * PERIOD_US, Q)
        if r.wait_for("SBMS_COMMAND", lambda m, s=seq: m.state_seq == s, 2.0) is None:
            raise RuntimeError(f"no answer to state {seq}")
        seq += 1
    h = r.health("controller", wait_s=1.0)
    health = [m for _, m in r.seen("SBMS_HEALTH")]
    return {"forged": None if forged is None else {"utime": forged[1].utime, "tau": list(forged[1].tau[:6])},
            "health_before": n_health0, "health_after": len(health) - n_health0,
            "health_utimes": [m.utime for m in health], "last": h, "last_state_utime": (before - 1) * PERIOD_US}


@pytest.mark.req("SBMS-NODE-005", "SBMS-STR-001")
def test_forged_state_does_not_retime_the_lockstep_controller():
    res = rig.run_case(__file__, "case_forged_state")
    assert res["forged"] is not None, "the forged state was not answered"
    assert res["forged"]["utime"] == res["last_state_utime"]
    assert res["forged"]["tau"] == [0.0] * 6
    # 400 states of 1 ms after it: 8 periods of 50 ms (7 at least, whatever the phase)
    assert res["health_after"] >= 7, res
    assert all(u < 10 ** 9 for u in res["health_utimes"]), res["health_utimes"]
    c = res["last"]["counters"]
    # (the latest periodic health: up to 50 states before the last)
    assert c["states_seq_jumps"] == 1 and 550 <= c["states_fresh"] <= 600 and c["fault_entries"] == 0


Q_REACH = [0.3, 0.2, 0.1, 0.6, 0.5, 0.4]
SEQS = list(range(10)) + [909, 10, 11, 13]
UTIMES = [k * PERIOD_US for k in range(10)] + [10 * PERIOD_US, 10 * PERIOD_US, 11 * PERIOD_US, 13 * PERIOD_US]


def case_forged_among_a_loss(r):
    p = r.controller("--health-period", "0.05", mode="lockstep")
    for seq, utime in zip(SEQS, UTIMES):
        r.publish_state(seq, utime, Q_REACH)
        # lockstep: one answer per state; wait for it before the next, so that the order
        # on the wire is the order published
        got = r.wait_for("SBMS_COMMAND", lambda m, s=seq: m.state_seq == s, 5.0)
        if got is None:
            raise rig.CaseError(f"no command answered state {seq}")
    h = r.health("controller", wait_s=1.0)
    p.stop()
    time.sleep(0.2)
    final = r.health("controller")
    cmds = [{"state_seq": m.state_seq, "mode": m.mode, "faults": m.faults, "tau": list(m.tau[:m.n])}
            for _, m in r.commands]
    return {"health": h, "final": final, "commands": cmds}


@pytest.mark.req("SBMS-STR-005", "SBMS-STR-001")
def test_forged_seq_over_lcm_adds_no_lost_state_and_hides_no_later_loss():
    res = rig.run_case(__file__, "case_forged_among_a_loss")
    cmds = res["commands"]
    assert [c["state_seq"] for c in cmds] == SEQS, cmds
    forged = cmds[10]
    stream_flag = 1 << 3
    assert forged["faults"] & stream_flag, forged
    assert max(abs(t) for t in forged["tau"]) == 0.0, forged
    final = res["final"]
    assert final["final"] == 1
    c = final["counters"]
    assert c["states_lost"] == 1, ("states_lost", c["states_lost"])   # state 12, and only it
    assert c["states_superseded"] == 0, c
    assert c["states_received"] == len(SEQS), c
    assert c["states_time_warps"] == 1, c
    assert c["states_seq_jumps"] == 0 and c["states_out_of_order"] == 0, c
