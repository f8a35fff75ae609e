"""Goal acceptance at the node, in real time: sbms-controller --mode realtime at 1 kHz,
states streamed by another process at 1 kHz, an end-effector goal on SBMS_EE_GOAL.

Expected (controller.h, "Planning"): the goal's prediction (500 RK4 steps of the
resolved-acceleration law, ~2000 law evaluations) is spread over cycles at
plan_steps_per_cycle steps each, so no cycle's compute time comes near the period: the
node's own account (summary compute_us max, telemetry compute_us of every cycle) stays
below 0.6 ms, the goal is accepted, and no FAULT follows.

Before: the whole prediction ran in the cycle that took the goal: compute max ~20 ms
(20 periods late at 1 kHz) in that one cycle.
"""

import threading
import time

import pytest

from sbms_tools import rig

pytestmark = [pytest.mark.skipif(not (rig.BIN_DIR / "sbms-controller").exists(), reason="not built"),
              pytest.mark.skipif(not rig.sil.namespace_available()[0], reason="no network namespace")]

FAULT, TRACKING = 3, 1
Q0 = [0.3, 0.2, 0.1, 0.6, 0.5, 0.4]
# the end effector of table1 at Q0, base at the origin (sbms-eval "ee"), moved by 2 cm
EE0 = [-0.983992180195645, 2.0411856328980584, 4.8267487967082605]
COMPUTE_MAX_US = 600.0


def case_ee_goal_at_1khz(r, stream_s=1.2, goal_at_s=0.3):
    from sbms import ee_goal_t
    # a stale limit of 20 periods: a host this loaded preempts the node or the publisher for
    # a few ms now and then (OVERRUN, lateness), which is not what this test is about
    ctl = r.controller("--rate", "1000", "--stale-cycles", "20")
    last = {}
    th = threading.Thread(target=lambda: last.update(t=rig.stream_states(r, Q0, int(stream_s * 1000))),
                          daemon=True)
    th.start()
    time.sleep(goal_at_s)
    g = ee_goal_t()
    g.utime, g.seq = int(time.time() * 1e6), 1
    g.p_I = [EE0[0] + 0.02, EE0[1], EE0[2]]
    g.have_quat, g.quat_I, g.duration_s, g.rns = 0, [1.0, 0.0, 0.0, 0.0], 5.0, 0
    g.sender_id, g.counter, g.tag = 0, 0, bytes(32)
    t_goal = rig.mono_s()
    r.lc.publish(r.prefix + "SBMS_EE_GOAL", g.encode())
    th.join()
    time.sleep(0.05)
    ctl.stop()
    rep = ctl.report()
    tel = [(t - t_goal, m.compute_us, m.mode) for t, m in r.telemetry]
    cmds = [(t - t_goal, m.mode, m.faults) for t, m in r.commands if t <= last["t"]]   # while states came
    return {"summary": rep["summary"], "stderr": rep["stderr_tail"],
            "tel_compute_max_after_goal": max((c for dt, c, mode in tel if dt > 0), default=None),
            "tracking": sum(1 for dt, mode, f in cmds if mode == TRACKING),
            "faults_after_goal": [(dt, mode, f) for dt, mode, f in cmds if dt > 0 and mode == FAULT][:5]}


@pytest.mark.req("SBMS-TSK-011", "SBMS-TSK-007", "SBMS-RT-001")
def test_ee_goal_acceptance_keeps_every_cycle_within_its_period():
    res = rig.run_case(__file__, "case_ee_goal_at_1khz")
    s = res["summary"]
    compute, late = s["compute_us"], s["lateness_us"]
    print(f"compute p99 {compute['p99']:.0f} us, max {compute['max']:.0f} us; lateness max {late['max']:.0f} us, "
          f"overruns {s['overruns']}; telemetry max after the goal {res['tel_compute_max_after_goal']} us; "
          f"verdict {s['goal']['status']}")
    assert s["goal"]["status"] == "accepted", (s["goal"], res["stderr"])
    assert res["tracking"] > 100
    assert not res["faults_after_goal"], res["faults_after_goal"]
    assert compute["max"] < COMPUTE_MAX_US, compute
    assert res["tel_compute_max_after_goal"] < COMPUTE_MAX_US
