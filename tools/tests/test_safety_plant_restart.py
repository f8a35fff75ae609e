"""A plant killed mid-motion and started again, at the nodes over UDP (real time, 1 kHz):
sbms-controller --mode realtime and sbms-plant --mode realtime in a private namespace.

Before: the new plant's states (seq 0, 1, ...) were dropped as older than the last one
seen, the controller answered the dead plant's last state for about a second, and the new
plant ended at q = [-1.64, 2.23, 3.54, 7.24, -2.60, -36.3] rad with no FAULT.
Expected: FAULT past the stale limit and within 5 periods of the old plant's last state, on
the controller's clock (unless a late cycle says so: OVERRUN), the new stream adopted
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
RESYNC, OVERRUN = 0x0800, 0x0080
STALE_LIMIT_US, PERIOD_US = 3000, 1000            # controller.c defaults at 1 kHz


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
            "cmds": [(m.seq, m.utime, m.state_seq, m.mode, m.faults) for _, m in cmds],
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
    print(f"FAULT heard {first_fault * 1e3:.1f} ms after the kill")
    # on the controller's clock (the commands' utime, each cycle's wake-up): A, the first
    # command answering the old plant's last state heard by the controller, F the first
    # FAULT after it: more than the stale limit (3 periods) past the cycle before A (the
    # state arrived after that cycle woke, else it had taken it), within 5 periods of A
    # unless a cycle between was late (OVERRUN) or the test's receiver lost a command
    cmds = res["cmds"]
    kill = next(i for i in range(1, len(cmds)) if 0 <= cmds[i][2] < cmds[i - 1][2])   # the new stream
    last = max(c[2] for c in cmds[:kill])                    # the old stream's last state taken
    a = next(i for i, c in enumerate(cmds) if c[2] == last)
    f = next(i for i in range(a, len(cmds)) if cmds[i][3] == FAULT)
    assert a > 0 and cmds[f][2] == last, (a, f, cmds[f])
    if f > a:
        assert cmds[f][1] - cmds[a - 1][1] > STALE_LIMIT_US, [c[1] - cmds[a][1] for c in cmds[a - 1:f + 1]]
        late = any(c[4] & OVERRUN for c in cmds[a + 1:f + 1]) or cmds[f][0] - cmds[a][0] != f - a
        assert cmds[f][1] - cmds[a][1] <= 5 * PERIOD_US or late, [c[1] - cmds[a][1] for c in cmds[a:f + 1]]
    print(f"FAULT {(cmds[f][1] - cmds[a][1]) * 1e-3:.1f} ms after the last state was taken (controller clock)")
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
