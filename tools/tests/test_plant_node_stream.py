"""The plant node's state stream over UDP: seq +1 per state from 0, utime = k K dt, the
final state (bit 2) last, on a lockstep run to its duration and on a realtime run ended
by SIGTERM (the node's signal path: a final state, the summary, exit 0)."""

import signal

import pytest

from sbms_tools import rig

pytestmark = [pytest.mark.skipif(not (rig.BIN_DIR / "sbms-plant").exists(), reason="not built"),
              pytest.mark.skipif(not rig.sil.namespace_available()[0], reason="no network namespace")]

FINAL = 1 << 2


def case_lockstep(r, exchanges=20, substeps=2):
    # dt 1 ms, 2 substeps: one exchange is 2 ms of plant time
    p = r.plant("--duration", str(exchanges * substeps * 1e-3), "--substeps", str(substeps), mode="lockstep")
    for k in range(exchanges):
        if r.wait_for("SBMS_STATE", lambda m, k=k: m.seq == k, 2.0) is None:
            break
        r.publish_command([0.0] * 6, seq=k, state_seq=k)
    code = p.wait(10.0)
    r.wait_for("SBMS_STATE", lambda m: m.flags & FINAL, 1.0)
    return {"exit": code, "states": [(m.seq, m.utime, m.flags) for _, m in r.states]}


def case_realtime_sigterm(r, run_s=0.3):
    p = r.plant("--duration", "0", mode="realtime")           # 0: until a signal
    r.wait_for("SBMS_STATE", lambda m: m.seq >= int(run_s * 1e3), 5.0)
    p.p.send_signal(signal.SIGTERM)
    code = p.wait(5.0)
    r.wait_for("SBMS_STATE", lambda m: m.flags & FINAL, 1.0)
    return {"exit": code, "states": [(m.seq, m.utime, m.flags) for _, m in r.states]}


@pytest.mark.req("SBMS-PLT-011", "SBMS-PLT-009")
def test_lockstep_states_count_from_zero_on_plant_time_and_end_with_the_final_flag():
    res = rig.run_case(__file__, "case_lockstep")
    s = res["processes"]["plant"]["summary"] or {}
    assert res["exit"] == 0 and s.get("stop") == "duration", (res["exit"], res["processes"]["plant"]["stderr_tail"])
    st = res["states"]
    # 20 exchanges: states 0..20, state k at t = k * 2 * 1 ms; only the last one is final
    assert [x[0] for x in st] == list(range(21))
    assert [x[1] for x in st] == [2000 * k for k in range(21)]
    assert [bool(x[2] & FINAL) for x in st] == [False] * 20 + [True]
    assert s["steps"] == 40 and s["commands_applied"] == 20


@pytest.mark.req("SBMS-PLT-011", "SBMS-NODE-004")
def test_realtime_plant_ended_by_sigterm_publishes_a_final_state_and_exits_0():
    res = rig.run_case(__file__, "case_realtime_sigterm")
    plant = res["processes"]["plant"]
    s = plant["summary"] or {}
    assert res["exit"] == 0 and s.get("stop") == "signal", (res["exit"], plant["stderr_tail"])
    st = res["states"]
    seqs = [x[0] for x in st]
    assert len(st) >= 300 and seqs == list(range(len(st)))          # +1 per state, from 0
    assert all(x[1] == 1000 * x[0] for x in st[:-1])                # utime = k dt (1 ms, 1 substep)
    assert st[-1][1] == st[-2][1]                 # the signal ends the run: the final state repeats its time
    assert st[-1][2] & FINAL and not any(x[2] & FINAL for x in st[:-1])
    # no command at all: every step had zero torque and was stale (bit 0 from the first state on)
    assert s["commands_received"] == 0 and s["stale_steps"] == s["steps"] > 0


def case_lockstep_sigterm_while_waiting(r):
    # the plant publishes state 0 and waits for its answer; SIGTERM during the wait
    p = r.plant("--duration", "1", mode="lockstep")
    r.wait_for("SBMS_STATE", lambda m: m.seq == 0, 5.0)
    p.p.send_signal(signal.SIGTERM)
    code = p.wait(5.0)
    r.wait_for("SBMS_STATE", lambda m: m.flags & FINAL, 1.0)
    return {"exit": code, "states": [(m.seq, m.utime, m.flags) for _, m in r.states]}


def case_wrong_size_command(r):
    # lockstep, 4 exchanges: the answer to state 1 has n = 5 (the model has 6), with a
    # torque that would move the arm; the others are zero
    p = r.plant("--duration", "0.004", mode="lockstep")
    for k in range(4):
        if r.wait_for("SBMS_STATE", lambda m, k=k: m.seq == k, 2.0) is None:
            break
        r.publish_command([5.0] * (5 if k == 1 else 6) if k == 1 else [0.0] * 6, seq=k, state_seq=k)
    # the state after the 4th step (the final one) may still be in flight when the plant exits
    r.wait_for("SBMS_STATE", lambda m: m.seq == 4, 2.0)
    code = p.wait(10.0)
    return {"exit": code, "states": [(m.seq, m.flags, list(m.qd[:6])) for _, m in r.states]}


def case_realtime_duration(r):
    p = r.plant("--duration", "0.05", mode="realtime")
    code = p.wait(5.0)
    r.wait_for("SBMS_STATE", lambda m: m.flags & FINAL, 1.0)
    return {"exit": code, "states": [(m.seq, m.utime, m.flags) for _, m in r.states]}


@pytest.mark.req("SBMS-PLT-011", "SBMS-NODE-004")
def test_lockstep_plant_stopped_while_waiting_for_a_command_ends_cleanly():
    res = rig.run_case(__file__, "case_lockstep_sigterm_while_waiting")
    s = res["processes"]["plant"]["summary"] or {}
    assert res["exit"] == 0 and s.get("stop") == "signal", res["processes"]["plant"]["stderr_tail"]
    # state 0, then the final state at the same time: no step was taken without an answer
    assert [(x[0], x[1], bool(x[2] & FINAL)) for x in res["states"]] == [(0, 0, False), (1, 0, True)]
    assert s["steps"] == 0 and s["commands_received"] == 0


@pytest.mark.req("SBMS-PLT-010", "SBMS-PLT-003")
def test_lockstep_command_of_the_wrong_size_is_rejected_with_zero_torque():
    res = rig.run_case(__file__, "case_wrong_size_command")
    s = res["processes"]["plant"]["summary"] or {}
    assert res["exit"] == 0 and s.get("stop") == "duration", res["processes"]["plant"]["stderr_tail"]
    st = {seq: (flags, qd) for seq, flags, qd in res["states"]}
    REJECTED = 1 << 1
    assert st[2][0] & REJECTED and not st[1][0] & REJECTED and not st[3][0] & REJECTED
    assert all(v == 0.0 for k in range(5) for v in st[k][1])          # nothing ever moved
    assert s["commands_rejected"] == 1 and s["commands_applied"] == 3 and s["steps"] == 4


@pytest.mark.req("SBMS-PLT-011", "SBMS-PLT-009")
def test_realtime_plant_runs_to_its_duration_and_publishes_a_final_state():
    res = rig.run_case(__file__, "case_realtime_duration")
    s = res["processes"]["plant"]["summary"] or {}
    assert res["exit"] == 0 and s.get("stop") == "duration", res["processes"]["plant"]["stderr_tail"]
    st = res["states"]
    assert [x[0] for x in st] == list(range(len(st))) and st[-1][2] & FINAL
    # 50 steps of 1 ms (the simulated time; skipped steps do not advance it)
    assert s["sim_time_s"] == pytest.approx(0.05) and st[-1][1] == 50000
    assert s["steps"] + s["skipped_steps"] >= 50 and s["steps"] == 50


def case_realtime_wrong_size_command(r):
    p = r.plant("--duration", "0.3", mode="realtime")
    first = r.wait_for("SBMS_STATE", lambda m: m.seq >= 20, 5.0)
    seq = first[1].seq
    r.publish_command([5.0] * 5, seq=0, state_seq=seq)      # n = 5: the model has 6
    code = p.wait(5.0)
    return {"exit": code, "seq": seq, "states": [(m.seq, m.flags, max(abs(v) for v in m.qd[:6])) for _, m in r.states]}


@pytest.mark.req("SBMS-PLT-003", "SBMS-PLT-009")
def test_realtime_command_of_the_wrong_size_is_rejected_and_flagged_while_held():
    res = rig.run_case(__file__, "case_realtime_wrong_size_command")
    s = res["processes"]["plant"]["summary"] or {}
    assert res["exit"] == 0 and s.get("stop") == "duration", res["processes"]["plant"]["stderr_tail"]
    REJECTED = 1 << 1
    assert s["commands_rejected"] == 1 and s["commands_applied"] == 0
    flagged = [seq for seq, flags, _ in res["states"] if flags & REJECTED]
    assert flagged and min(flagged) > res["seq"]             # only after the rejected command
    assert all(qd == 0.0 for _, _, qd in res["states"])      # zero torque throughout: nothing moved
