"""A plant killed mid-motion and started again, at the nodes over UDP (real time, 1 kHz):
sbms-controller --mode realtime and sbms-plant --mode realtime in a private namespace.

Before: the new plant's states (seq 0, 1, ...) were dropped as older than the last one
seen, the controller answered the dead plant's last state for about a second, and the new
plant ended at q = [-1.64, 2.23, 3.54, 7.24, -2.60, -36.3] rad with no FAULT.
Expected: FAULT within 5 periods of the old plant's last state, the new stream adopted
(RESYNC), then HOLD at the new plant's measured q; never a command computed from the old
plant's state after the new one started.
"""

import signal
import time

import pytest

from sbms_tools import rig

pytestmark = [pytest.mark.skipif(not (rig.BIN_DIR / "sbms-plant").exists(), reason="not built"),
              pytest.mark.skipif(not rig.sil.namespace_available()[0], reason="no network namespace")]

FAULT, HOLD = 3, 2
RESYNC = 0x0800


def case_restart(r):
    r.controller("--rate", "1000")
    r.publish_goal([0.3, 0.2, 0.1, 0.6, 0.5, 0.4], 10.0)
    first = r.plant("--duration", "30")
    time.sleep(1.0)                                   # mid-motion
    first.p.send_signal(signal.SIGKILL)
    first.wait(5.0)
    t_kill = rig.mono_s()
    old_last = r.states[-1][1]
    time.sleep(0.2)
    t_new = rig.mono_s()
    second = r.plant("--duration", "1.5")
    second.wait(10.0)
    time.sleep(0.1)
    cmds = r.commands
    after_kill = [(t - t_kill, m.mode, m.state_seq, m.faults, list(m.tau[:6]), list(m.utime for _ in [0]))
                  for t, m in cmds if t > t_kill]
    new_states = [m for t, m in r.states if t > t_new]
    return {"old_last_seq": old_last.seq, "old_last_q": list(old_last.q[:6]),
            "after_kill": [(dt, mode, seq, faults, max(abs(x) for x in tau)) for dt, mode, seq, faults, tau, _ in after_kill],
            "t_new": t_new - t_kill,
            "new_first_q": list(new_states[0].q[:6]) if new_states else None,
            "new_last_q": list(new_states[-1].q[:6]) if new_states else None,
            "new_last_qd": list(new_states[-1].qd[:6]) if new_states else None,
            "second_exit": second.p.returncode}


@pytest.mark.req("SBMS-STR-002", "SBMS-RT-001")
def test_restarted_plant_is_resynchronised_through_fault_to_hold():
    res = rig.run_case(__file__, "case_restart", timeout_s=60)
    after = res["after_kill"]
    first_fault = next((dt for dt, mode, seq, faults, tau in after if mode == FAULT), None)
    assert first_fault is not None, "no FAULT after the plant was killed"
    assert first_fault <= 0.005 + 0.002, f"FAULT {first_fault * 1e3:.1f} ms after the kill"
    # between the old plant's death and the new one's first adopted state: zero torque
    resync = [dt for dt, mode, seq, faults, tau in after if faults & RESYNC]
    assert resync, "the new plant's stream was never adopted"
    for dt, mode, seq, faults, tau in after:
        if first_fault <= dt <= resync[0]:
            assert tau == 0.0 and mode == FAULT
    # from the adoption on, every command answers the new plant's states (its seq counts
    # from 0 at 1 kHz since it started), never the old plant's
    for dt, mode, seq, faults, tau in after:
        if dt >= resync[0]:
            assert seq <= (dt - res["t_new"]) * 1000 + 100, (dt, seq)
    # and it ends in HOLD at the new plant's q (the arm did not run away)
    assert after[-1][1] == HOLD or res["second_exit"] == 0
    modes_after_resync = [mode for dt, mode, seq, faults, tau in after if dt > resync[0]]
    assert HOLD in modes_after_resync
    assert max(abs(x) for x in res["new_last_q"]) < 0.05
    assert max(abs(x) for x in res["new_last_qd"]) < 0.05
