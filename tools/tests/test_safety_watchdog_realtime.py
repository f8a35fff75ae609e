"""The real-time watchdog at the node: sbms-controller --mode realtime over UDP, states
streamed at 1 kHz by another process, a goal accepted, then the states stop.

Expected (controller.h, watchdog): FAULT with zero torque within 5 control periods of the
last state, NO_STATE set once no state arrived for the no-state limit (50 ms by default).
"""

import pytest

from sbms_tools import rig
from sbms_tools.rig import mono_s

pytestmark = [pytest.mark.skipif(not (rig.BIN_DIR / "sbms-controller").exists(), reason="not built"),
              pytest.mark.skipif(not rig.sil.namespace_available()[0], reason="no network namespace")]

FAULT, TRACKING, HOLD = 3, 1, 2
STALE, NO_STATE = 0x0008, 0x0010   # SBMS_FAULT_* (firmware/include/sbms/ctrl.h)


def case_states_stop(r, tracked=100, max_stream_s=3.0, after_s=0.3):
    """Streams states until the controller has tracked the goal for `tracked` commands (at
    most max_stream_s), then stops them. On a loaded host the Python stream can have a
    stale spell while the goal is pending or being planned, which rejects or drops it
    (FAULT); the goal is then sent again, as an operator would, every 0.5 s until it is
    tracked: getting to TRACKING is this test's precondition, not what it measures."""
    import time
    r.controller("--rate", "1000")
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

    t_last = rig.stream_states(r, q0, int(max_stream_s * 1000), stop=tracked_long_enough)
    time.sleep(after_s)
    after = [(t - t_last, m.mode, m.faults, max(abs(x) for x in m.tau[:6]))
             for t, m in r.commands if t > t_last]
    before = [m for t, m in r.commands if t <= t_last]
    return {"after": after, "tracking_before": sum(m.mode == TRACKING for m in before),
            "goals_sent": st["seq"],
            "last_before": [before[-1].mode, max(abs(x) for x in before[-1].tau[:6])]}


@pytest.mark.req("SBMS-RT-001", "SBMS-WDG-001", "SBMS-WDG-002")
def test_states_stop_gives_fault_and_zero_torque_within_5_periods():
    res = rig.run_case(__file__, "case_states_stop")
    # the goal was taken and the law was driving the arm when the states stopped (a host
    # too loaded to publish at 1 kHz may have had a stale spell before: FAULT, then HOLD)
    assert res["tracking_before"] > 0, "the goal was not tracked before the states stopped"
    assert res["last_before"][0] in (TRACKING, HOLD), res["last_before"]
    after = res["after"]
    assert len(after) > 200
    first_fault = next((dt for dt, mode, faults, tau in after if mode == FAULT), None)
    assert first_fault is not None, f"no FAULT after the states stopped: {after[:5]} ... {after[-3:]}"
    assert first_fault <= 5e-3, f"FAULT only {first_fault * 1e3:.2f} ms after the last state"
    # from the first FAULT on: zero torque, every command
    for dt, mode, faults, tau in after:
        if dt >= first_fault:
            assert mode == FAULT and tau == 0.0, (dt, mode, faults, tau)
    first_no_state = next((dt for dt, mode, faults, tau in after if faults & NO_STATE), None)
    assert first_no_state is not None
    assert 0.045 <= first_no_state <= 0.060, f"NO_STATE at {first_no_state * 1e3:.1f} ms"
