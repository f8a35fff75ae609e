"""The real-time watchdog at the node: sbms-controller --mode realtime over UDP, states
streamed at 1 kHz by another process, a goal accepted, then the states stop.

Expected (controller.h, watchdog): FAULT with zero torque once the last state is older than
the stale limit (--stale-cycles 20 here), NO_STATE set once no state arrived for the
no-state limit (50 ms by default); the FAULT within 2 periods past the limit from the cycle
that took the last state, unless a cycle between was late and flagged OVERRUN. Judged on the controller's own clock (each command's utime is its
cycle's wake-up time) and the commands' own seqs, not on the times the test process hears
them: those are the host's scheduler as much as the node (they are printed).
"""

import pytest

from sbms_tools import rig
from sbms_tools.rig import mono_s

pytestmark = [pytest.mark.skipif(not (rig.BIN_DIR / "sbms-controller").exists(), reason="not built"),
              pytest.mark.skipif(not rig.sil.namespace_available()[0], reason="no network namespace")]

FAULT, TRACKING, HOLD = 3, 1, 2
STALE, NO_STATE = 0x0008, 0x0010   # SBMS_FAULT_* (firmware/include/sbms/ctrl.h)
# --stale-cycles 20 (a host this loaded stalls the Python stream for a few ms now and then,
# which would keep the goal from being tracked at all); the no-state limit the default
STALE_CYCLES = 20
STALE_LIMIT_US, NO_STATE_LIMIT_US = STALE_CYCLES * 1000, 50000
PERIOD_US, OVERRUN = 1000, 0x0080


def case_states_stop(r, tracked=100, max_stream_s=8.0, after_s=0.3):
    """Streams states until the controller has tracked the goal for `tracked` commands (at
    most max_stream_s), then stops them. On a loaded host the Python stream can have a
    stale spell while the goal is pending or being planned, which rejects or drops it
    (FAULT); the goal is then sent again, as an operator would, every 0.5 s until it is
    tracked: getting to TRACKING is this test's precondition, not what it measures."""
    import time
    r.controller("--rate", "1000", "--stale-cycles", str(STALE_CYCLES))
    q0 = [0.0] * 6
    goal = ([0.3, 0.2, 0.1, 0.6, 0.5, 0.4], 10.0)
    st = {"polls": 0, "seq": 1}
    r.publish_goal(*goal, seq=st["seq"])

    def tracked_long_enough():
        st["polls"] += 1
        if st["polls"] % 10:
            return False
        n = sum(m.mode == TRACKING for _, m in r.commands)
        if n == 0 and st["polls"] % 500 == 0:
            st["seq"] += 1
            r.publish_goal(*goal, seq=st["seq"])
        return n >= tracked

    pub = []
    t_last = rig.stream_states(r, q0, int(max_stream_s * 1000), stop=tracked_long_enough, pub_times=pub)
    time.sleep(after_s)
    after = [(t - t_last, m.mode, m.faults, max(abs(x) for x in m.tau[:6]))
             for t, m in r.commands if t > t_last]
    before = [m for t, m in r.commands if t <= t_last]
    cmds = [(m.seq, m.utime, m.state_seq, m.mode, m.faults, max(abs(x) for x in m.tau[:6]))
            for _, m in r.commands]
    taken = max(c[2] for c in cmds)
    return {"after": after, "cmds": cmds, "sent_us": int(pub[taken] * 1e6) if 0 <= taken < len(pub) else None,
            "tracking_before": sum(m.mode == TRACKING for m in before),
            "goals_sent": st["seq"],
            "last_before": [before[-1].mode, max(abs(x) for x in before[-1].tau[:6])]}


@pytest.mark.req("SBMS-RT-001", "SBMS-WDG-001", "SBMS-WDG-002")
def test_states_stop_gives_fault_and_zero_torque_past_the_stale_limit():
    res = rig.run_case(__file__, "case_states_stop")
    # the goal was taken and the law was driving the arm when the states stopped (a host
    # too loaded to publish at 1 kHz may have had a stale spell before: FAULT, then HOLD)
    assert res["tracking_before"] > 0, "the goal was not tracked before the states stopped"
    print("mode when the states stopped:", res["last_before"])
    after = res["after"]
    first_fault = next((dt for dt, mode, faults, tau in after if mode == FAULT), None)
    first_no_state = next((dt for dt, mode, faults, tau in after if faults & NO_STATE), None)
    print(f"heard by the test: FAULT {first_fault and first_fault * 1e3} ms, NO_STATE "
          f"{first_no_state and first_no_state * 1e3} ms after the last state")
    cmds = res["cmds"]
    seqs = [c[0] for c in cmds]
    assert seqs == sorted(seqs), "commands reordered"
    last = max(c[2] for c in cmds)                       # the last state the controller took
    a = next(i for i, c in enumerate(cmds) if c[2] == last)
    assert a > 0, a
    sent = res["sent_us"]                                # when the test sent that state
    assert sent is not None, (last, res["sent_us"])
    if cmds[a][3] == FAULT:
        # a stale spell of the host's just before the end (the stream's own or the node's):
        # the FAULT goes on from the last state taken
        f = a
    else:
        f = next((i for i in range(a + 1, len(cmds)) if cmds[i][3] == FAULT), None)
        assert f is not None, f"no FAULT after the states stopped: {cmds[a:a + 5]} ... {cmds[-3:]}"
        # the state was received after the test sent it (both on CLOCK_MONOTONIC; not after
        # the cycle before A: LCM's receive thread stamps a message before the loop can see
        # it, and a loaded host may run a cycle in between): FAULT is more than the stale
        # limit past that, on the controller's clock, and the cycles between answer that
        # state, flagged stale
        assert cmds[f][1] - sent > STALE_LIMIT_US, [c[1] - sent for c in cmds[a - 1:f + 1]]
        assert all(c[2] == last and c[4] & STALE for c in cmds[a + 1:f + 1]), cmds[a:f + 1]
        # within the limit and 2 periods of the cycle that took it, on the controller's clock, unless a
        # cycle in between was late and says so (OVERRUN)
        # (the test's receiver, loaded, may lose a command: then F may not be the first)
        late = any(c[4] & OVERRUN for c in cmds[a + 1:f + 1])
        heard_all = seqs[f] - seqs[a] == f - a
        assert cmds[f][1] - cmds[a][1] <= STALE_LIMIT_US + 2 * PERIOD_US or late or not heard_all, \
            [c[1] - cmds[a][1] for c in cmds[a:f + 1]]
    print(f"controller clock: FAULT {(cmds[f][1] - cmds[a][1]) * 1e-3:.1f} ms after the last state was taken")
    # from the first FAULT on: zero torque, every command
    for c in cmds[f:]:
        assert c[3] == FAULT and c[5] == 0.0, c
    # NO_STATE: after the FAULT, more than the no-state limit past that cycle
    n = next((i for i in range(f, len(cmds)) if cmds[i][4] & NO_STATE), None)
    assert n is not None, "no NO_STATE after the states stopped"
    assert cmds[n][1] - sent > NO_STATE_LIMIT_US, cmds[n][1] - sent
    assert not any(c[4] & NO_STATE for c in cmds[a:n])
