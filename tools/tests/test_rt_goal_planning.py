"""Goal acceptance at the node, in real time: sbms-controller --mode realtime at 1 kHz,
states streamed by another process at 1 kHz, an end-effector goal on SBMS_EE_GOAL.

Expected (controller.h, "Planning"): the goal's prediction (500 RK4 steps of the
resolved-acceleration law, ~2000 law evaluations) is spread over cycles at
plan_steps_per_cycle steps each (controller.h: SBMS_CONTROLLER_PLAN_STEPS_DEFAULT), so no
cycle does more than that share of the work: the node's own count of the prediction steps
done in each cycle (summary plan_steps_cycle_max) is at most that default, the steps of all
cycles add up to the whole prediction, the goal is accepted, and no FAULT follows. The work
per cycle is counted, not timed: the compute time of a cycle is the host's load as much as
the node's (a busy two-CPU host measured 840 us for a cycle of 4 steps); it is printed
here and measured in `make bench-rt`.

Before: the whole prediction ran in the cycle that took the goal: compute max ~20 ms
(20 periods late at 1 kHz) in that one cycle, all its steps in that cycle.

A joint goal accepted while a motion is tracked, the wrist turning at 0.3 rad/s in the
states while its prediction runs over cycles: the new motion starts at the q measured in
the cycle that accepts it (controller.h, "Planning"), so that cycle's telemetry has
q_des = q (q_err 0 on every joint), not a step by the distance the wrist turned since
the plan began (before: the plan's start, up to plan_q_tol_rad = 0.05 rad away).
"""

import threading
import time

import pytest

from sbms_tools import rig

pytestmark = [pytest.mark.skipif(not (rig.BIN_DIR / "sbms-controller").exists(), reason="not built"),
              pytest.mark.skipif(not rig.sil.namespace_available()[0], reason="no network namespace")]

FAULT, TRACKING = 3, 1
STALE_STATE, NONFINITE, DYNAMICS, STREAM, RESYNC = 0x0008, 0x0005, 0x0002, 0x0400, 0x0800   # SBMS_FAULT_*
Q0 = [0.3, 0.2, 0.1, 0.6, 0.5, 0.4]
# the end effector of table1 at Q0, base at the origin (sbms-eval "ee"), moved by 2 cm
EE0 = [-0.983992180195645, 2.0411856328980584, 4.8267487967082605]


def app_define(name, file):
    """A #define of the controller's sources, read from the file (not from the node)."""
    import re
    text = (rig.REPO_ROOT / "firmware" / "app" / file).read_text()
    return int(re.search(r"#define\s+%s\s+\(?(\d+)" % name, text).group(1))


def case_ee_goal_at_1khz(r, stream_s=3.0, goal_at_s=0.3, tries=3):
    from sbms import ee_goal_t
    # a stale limit of 20 periods: a host this loaded preempts the node or the publisher for
    # a few ms now and then (OVERRUN, lateness), which is not what this test is about
    ctl = r.controller("--rate", "1000", "--stale-cycles", "20")
    last = {}
    th = threading.Thread(target=lambda: last.update(t=rig.stream_states(r, Q0, int(stream_s * 1000))),
                          daemon=True)
    th.start()
    time.sleep(goal_at_s)
    # the goal, again (a new seq) if a stale spell of the loaded host's (no state for 20
    # periods: FAULT) rejected it or abandoned its plan, as an operator would: getting it
    # taken is this test's precondition, not what it measures
    t_goal = rig.mono_s()
    for seq in range(1, tries + 1):
        g = ee_goal_t()
        g.utime, g.seq = int(time.time() * 1e6), seq
        g.p_I = [EE0[0] + 0.02, EE0[1], EE0[2]]
        g.have_quat, g.quat_I, g.duration_s, g.rns = 0, [1.0, 0.0, 0.0, 0.0], 5.0, 0
        g.sender_id, g.counter, g.tag = 0, 0, bytes(32)
        r.lc.publish(r.prefix + "SBMS_EE_GOAL", g.encode())
        # (its plan takes ~130 cycles: 501 steps at 4 a cycle)
        if r.wait_for("SBMS_TELEMETRY", lambda m: m.task == 1, 0.8) is not None:
            break
    th.join()
    time.sleep(0.05)
    ctl.stop()
    rep = ctl.report()
    tel = [(t - t_goal, m.compute_us, m.mode) for t, m in r.telemetry]
    cmds = [(t - t_goal, m.mode, m.faults) for t, m in r.commands if t <= last["t"]]   # while states came
    # the flags of each FAULT entry (a FAULT command after one that was not) while states came
    seen = [(t, m.mode, m.faults) for t, m in r.commands if t <= last["t"]]
    fault_flags = sorted({f for (t, mode, f), (_, prev, _) in zip(seen[1:], seen[:-1])
                          if t > t_goal and mode == FAULT and prev != FAULT})
    return {"summary": rep["summary"], "stderr": rep["stderr_tail"],
            "tel_compute_max_after_goal": max((c for dt, c, mode in tel if dt > 0), default=None),
            "tracking": sum(1 for dt, mode, f in cmds if mode == TRACKING),
            "faults_after_goal": [(dt, mode, f) for dt, mode, f in cmds if dt > 0 and mode == FAULT][:5],
            "fault_flags_after_goal": fault_flags, "goals_sent": seq}


@pytest.mark.req("SBMS-TSK-011", "SBMS-TSK-007", "SBMS-RT-001", "SBMS-RT-007", "SBMS-QA-008")
def test_ee_goal_acceptance_spreads_the_prediction_over_cycles():
    res = rig.run_case(__file__, "case_ee_goal_at_1khz")
    s = res["summary"]
    compute, late = s["compute_us"], s["lateness_us"]
    print(f"compute p99 {compute['p99']:.0f} us, max {compute['max']:.0f} us; lateness max {late['max']:.0f} us, "
          f"overruns {s['overruns']}; telemetry max after the goal {res['tel_compute_max_after_goal']} us; "
          f"plan steps {s['plan_steps']}, at most {s['plan_steps_cycle_max']} in a cycle; "
          f"verdict {s['goal']['status']}")
    assert s["goal"]["status"] == "accepted", (s["goal"], res["stderr"])
    assert s["goal"]["seq"] == res["goals_sent"], s["goal"]
    assert 1 <= s["controller"]["ee_goals_accepted"] <= res["goals_sent"], s["controller"]
    assert res["tracking"] > 100
    # a FAULT entered after the goal is a stale spell of the host's (STALE_STATE, maybe with
    # NO_STATE and the OVERRUN of a late cycle), never the law's or the stream's
    print("goals sent", res["goals_sent"], "FAULT entries' flags after the goal", [hex(f) for f in res["fault_flags_after_goal"]])
    # (latched flags ride along: BAD_GOAL of a rejected goal, ABORTED of the motion this
    # unmoving stream makes saturate after ~2 s)
    assert all(f & STALE_STATE and not f & (NONFINITE | DYNAMICS | STREAM | RESYNC)
               for f in res["fault_flags_after_goal"]), res["faults_after_goal"]
    budget = app_define("SBMS_CONTROLLER_PLAN_STEPS_DEFAULT", "controller.h")
    assert 1 <= s["plan_steps_cycle_max"] <= budget, (s["plan_steps_cycle_max"], budget)
    # the whole prediction was done: its RK4 steps (controller.c: DEFAULT_EE_PRED_STEPS) and
    # the step that closes the run (sbms_rac_predict_advance counts it as done), once for the
    # goal accepted, and no more than that for each one a FAULT abandoned before it
    whole = app_define("DEFAULT_EE_PRED_STEPS", "controller.c") + 1
    assert whole <= s["plan_steps"] <= whole * res["goals_sent"], (s["plan_steps"], res["goals_sent"])
    if res["goals_sent"] == 1:
        assert s["plan_steps"] == whole, s["plan_steps"]


WRIST_RAD_S = 0.3


def case_joint_goal_while_tracking(r, stream_s=1.4, goal_a_s=0.1, goal_b_s=0.7):
    ctl = r.controller("--rate", "1000", "--stale-cycles", "20")
    t0 = rig.mono_s()
    sent = {}
    k = 0
    while True:
        now = rig.mono_s()
        t = now - t0
        if t >= stream_s:
            break
        # the states: Q0 with the wrist (joint 6) turning, on the wall clock at 1 kHz
        q = list(Q0)
        q[5] += WRIST_RAD_S * t
        qd = [0.0] * 5 + [WRIST_RAD_S]
        r.publish_state(k, int(round(t * 1e6)), q, qd)
        k += 1
        if "a" not in sent and t >= goal_a_s:
            r.publish_goal([0.3, 0.25, 0.1, 0.6, 0.5, 0.9], 3.0, seq=1)
            sent["a"] = rig.mono_s()
        if "b" not in sent and t >= goal_b_s:
            r.publish_goal([0.35, 0.25, 0.15, 0.6, 0.55, 1.0], 3.0, seq=2)
            sent["b"] = rig.mono_s()
        deadline = t0 + k * 1e-3
        while rig.mono_s() < deadline:
            time.sleep(max(0.0, min(4e-4, deadline - rig.mono_s() - 1e-4)))
    time.sleep(0.05)
    ctl.stop()
    rep = ctl.report()
    tel = [(t, m.seq, m.mode, m.base_rot_pred, list(m.q_err[:m.n])) for t, m in r.telemetry]
    return {"summary": rep["summary"], "stderr": rep["stderr_tail"], "tel": tel, "sent": sent}


@pytest.mark.req("SBMS-TSK-011", "SBMS-GOAL-005")
def test_joint_goal_accepted_while_tracking_starts_at_the_measured_q():
    res = rig.run_case(__file__, "case_joint_goal_while_tracking")
    s = res["summary"]
    assert s["goals_received"] == 2 and s["goal"]["seq"] == 2 and s["goal"]["status"] == "accepted", \
        (s["goal"], res["stderr"])
    tel = [x for x in res["tel"] if x[0] > res["sent"]["b"]]
    # motion A's prediction until B's acceptance; the first cycle with B's is B's first
    rot_a = tel[0][3]
    first_b = next(i for i, x in enumerate(tel) if x[3] != rot_a)
    _, _, mode, _, q_err = tel[first_b]
    before = tel[first_b - 1][4]
    print(f"B accepted {first_b} cycles after it was sent; q_err in that cycle "
          f"{max(abs(e) for e in q_err):.3g} rad, in the one before {max(abs(e) for e in before):.3g} rad")
    assert first_b > 1 and mode == TRACKING
    assert max(abs(e) for e in q_err) == 0.0, q_err
