"""Numbers from outside the controller node are range-checked, not only finite.

An end-effector goal whose quaternion is scaled to 1e200 (its norm squared is beyond the
double range) is unsigned: anyone on the bus can send it. At a lockstep controller running
with --fp-traps on it must neither raise SIGFPE (before the fix: the norm check overflowed,
the node aborted) nor fly an attitude of a zero quaternion; it is rejected as
bad-quaternion and the node goes on answering states. The same for a joint goal of
1e-300 s (before: its plan raised an invalid operation): out-of-range.

During end-effector tracking, one state with the base position p_I_b = 1e300 m, and one
with the base attitude [1e200, 0, 0, 0] (before the fix taken as identity), are invalid:
each answered with zero torque and NONFINITE_INPUT, counted in states_invalid, never with
the torque at its limit.
"""

import pytest

from sbms_tools import rig

pytestmark = [pytest.mark.skipif(not (rig.BIN_DIR / "sbms-controller").exists(), reason="not built"),
              pytest.mark.skipif(not rig.sil.namespace_available()[0], reason="no network namespace")]

PERIOD_US = 1000
Q0 = [0.3, 0.2, 0.1, 0.6, 0.5, 0.4]
# the end effector of table1 at Q0, base at the origin (sbms-eval "ee")
EE0 = [-0.983992180195645, 2.0411856328980584, 4.8267487967082605]
NONFINITE_INPUT = 1 << 0
TRACKING, FAULT = 1, 3


def _ee_goal(seq, p, quat, duration_s):
    from sbms import ee_goal_t
    import time
    g = ee_goal_t()
    g.utime, g.seq = int(time.time() * 1e6), seq
    g.p_I = [float(x) for x in p]
    g.have_quat, g.quat_I, g.duration_s, g.rns = (0, [1.0, 0.0, 0.0, 0.0], duration_s, 0) if quat is None \
        else (1, [float(x) for x in quat], duration_s, 0)
    g.sender_id, g.counter, g.tag = 0, 0, bytes(32)
    return g


def _step(r, seq, m=None):
    """one lockstep state (m, or the held state at Q0) and its answer"""
    if m is None:
        m = r.make_state(seq, seq * PERIOD_US, Q0)
    r.lc.publish(r.prefix + "SBMS_STATE", m.encode())
    got = r.wait_for("SBMS_COMMAND", lambda c, s=seq: c.state_seq == s, 5.0)
    if got is None:
        raise rig.CaseError(f"no command answered state {seq}")
    c = got[1]
    return {"mode": c.mode, "faults": c.faults, "tau": list(c.tau[:c.n])}


def case_goal_out_of_range(r, which):
    ctl = r.controller("--fp-traps", "on", "--health-period", "0.05", mode="lockstep")
    seq = 0
    for _ in range(20):
        _step(r, seq)
        seq += 1
    if which == "quaternion":
        r.lc.publish(r.prefix + "SBMS_EE_GOAL",
                     _ee_goal(1, [EE0[0] + 0.02, EE0[1], EE0[2]], [1e200, 0.0, 0.0, 0.0], 5.0).encode())
    else:   # a joint goal of 1e-300 s to the q held (its plan: 0 x 1/T^3 = 0 x inf)
        r.publish_goal(Q0, 1e-300, seq=1)
    after = []
    for _ in range(50):
        try:
            after.append(_step(r, seq))
        except rig.CaseError:
            break
        seq += 1
    alive = ctl.p.poll() is None
    ctl.stop()
    rep = ctl.report()
    return {"answered_after": len(after), "alive": alive, "modes": sorted({a["mode"] for a in after}),
            "exit_code": rep["exit_code"], "summary": rep["summary"], "stderr": rep["stderr_tail"]}


@pytest.mark.req("SBMS-SUP-013", "SBMS-TSK-014")
@pytest.mark.parametrize("which, verdict", [("quaternion", "bad-quaternion"), ("duration", "out-of-range")])
def test_unsigned_goal_out_of_range_is_rejected_under_fp_traps(which, verdict):
    res = rig.run_case(__file__, "case_goal_out_of_range", which=which)
    print(f"answered after the goal {res['answered_after']}, exit {res['exit_code']}, "
          f"verdict {res['summary'] and res['summary']['goal']}")
    assert res["alive"] and res["answered_after"] == 50, res
    assert res["exit_code"] == 0, res["stderr"]
    assert res["summary"]["goal"]["status"] == verdict, res["summary"]["goal"]
    assert res["summary"]["goal"]["seq"] == 1
    assert TRACKING not in res["modes"]


def case_bad_base_pose_while_tracking(r, which):
    ctl = r.controller("--health-period", "0.05", mode="lockstep")
    seq = 0
    for _ in range(20):
        _step(r, seq)
        seq += 1
    r.lc.publish(r.prefix + "SBMS_EE_GOAL", _ee_goal(1, [EE0[0] + 0.02, EE0[1], EE0[2]], None, 5.0).encode())
    before = []
    for _ in range(200):
        before.append(_step(r, seq))
        seq += 1
    m = r.make_state(seq, seq * PERIOD_US, Q0)
    if which == "position":
        m.p_I_b = [0.0, 1e300, 0.0]
    else:
        m.quat_I_b = [1e200, 0.0, 0.0, 0.0]
    bad = _step(r, seq, m)
    seq += 1
    h = r.health("controller", wait_s=1.0)
    ctl.stop()
    rep = ctl.report()
    return {"tracking_before": sum(1 for b in before if b["mode"] == TRACKING), "last_before": before[-1],
            "bad": bad, "counters": h["counters"] if h else None, "summary": rep["summary"],
            "stderr": rep["stderr_tail"]}


@pytest.mark.req("SBMS-SUP-012")
@pytest.mark.parametrize("which", ["position", "attitude"])
def test_state_with_a_huge_base_pose_during_ee_tracking_is_invalid(which):
    res = rig.run_case(__file__, "case_bad_base_pose_while_tracking", which=which)
    bad = res["bad"]
    print(f"{which}: tracking before {res['tracking_before']}, last torque {res['last_before']['tau']}; "
          f"bad state: mode {bad['mode']}, faults {bad['faults']:#x}, tau {bad['tau']}")
    assert res["tracking_before"] >= 100, res
    assert max(abs(t) for t in res["last_before"]["tau"]) > 0.0
    assert bad["faults"] & NONFINITE_INPUT, bad
    assert bad["mode"] == FAULT, bad
    assert bad["tau"] == [0.0] * 6, bad
    assert res["summary"]["controller"]["states_invalid"] == 1, res["summary"]["controller"]
