"""Off-nominal SIL over UDP: transport faults through sbms-fault-relay and process faults
(a node killed, and started again), each a short `python -m sbms_tools.sil --mode realtime
--faults FILE` run in a private network namespace at 1 kHz.

Every expectation is read from what the processes themselves published or counted: the
controller's commands and their modes in the log (the logger's receive times), the
controller's and the plant's counters, the relay's counters, and the log's own account.
Independent sources: the relay counts what it dropped/duplicated/corrupted, the controller
and the logger count what arrived; the Python LCM decoder (not the C one) says which
corrupted states fail to decode.
"""

import json
import math

import numpy as np
import pytest

from sbms_tools import rig, sil

pytestmark = [pytest.mark.skipif(not (rig.BIN_DIR / "sbms-fault-relay").exists(), reason="not built"),
              pytest.mark.skipif(not sil.namespace_available()[0], reason="no network namespace")]

IDLE, TRACKING, HOLD, FAULT = 0, 1, 2, 3
STALE_STATE, RESYNC = 0x0008, 0x0800
PERIOD_S = 1e-3
GOAL = [0.1, 0.05, 0.05, 0.2, 0.15, 0.1]       # feasible in 1.6 s (a third of the paper's)


def run_faulted(tmp_path, name, faults, duration=2.0, traj=1.6, extra=()):
    """One faulted realtime run; returns (status, summary, processes, log)."""
    path = tmp_path / f"{name}.json"
    path.write_text(json.dumps(faults))
    argv = ["--name", name, "--mode", "realtime", "--duration", str(duration), "--traj-duration", str(traj),
            "--goal", ",".join(map(str, GOAL)), "--faults", str(path), "--sched-fifo", "--no-plots", "--quiet",
            "--runs-dir", str(tmp_path), "--bin-dir", str(rig.BIN_DIR)]
    status, run_dir, summary = sil.run(argv + list(extra))
    with open(run_dir / "processes.json") as f:
        procs = json.load(f)
    log = None
    if summary is not None:
        from sbms_tools.lcmlog import read_log
        log = read_log(run_dir / f"{name}.lcmlog", gen_py=rig.GEN_PY)
    return status, summary, procs, log


def channel(procs, kind):
    inj = procs["injector"]["summary"]["injector"]
    return inj[procs["prefix"] + kind]


def ctl(procs):
    return procs["controller"]["summary"]


def plant(procs):
    return procs["plant"]["summary"]


def binomial_ok(k, n, p, sigmas=4.0):
    return abs(k - n * p) <= sigmas * math.sqrt(n * p * (1 - p)) + 1


def log_times(log, kind):
    return log.log_timestamps[kind].astype(np.float64) * 1e-6


OVERRUN = 0x0080


def unexplained_faults(log, stale_periods=3):
    """FAULT entries not explained by the host's timing. Each command names the newest state
    the controller had heard (state_seq); a FAULT entry is explained when the controller's
    own cycle was late (OVERRUN) or when that state's first arrival in the log is at least
    the stale limit (minus 0.1 period for the two receivers' clocks) older than the command.
    The command's state_seq, not the newest state logged before the command, is the measure:
    a state that arrives after the controller's drain and before its command is published is
    logged before the command but was not the controller's to use in that cycle. Returns
    one (command index, fault flags, answered seq, its age in us, newest seq logged before
    the command) per unexplained entry, so that a failure says what the log saw."""
    mode = log.command["mode"].astype(int)
    faults = log.command["faults"].astype(int)
    answered = log.command["state_seq"].astype(np.int64)
    t_cmd, t_st = log_times(log, "SBMS_COMMAND"), log_times(log, "SBMS_STATE")
    # the first arrival of each seq (a duplicate is the same state again, never fresher)
    seq = log.state["seq"].astype(np.int64)
    first_seq, first_at = np.unique(seq, return_index=True)
    out = []
    for i in np.nonzero((mode == FAULT) & (np.roll(mode, 1) != FAULT))[0]:
        k = np.searchsorted(first_seq, answered[i])
        known = answered[i] >= 0 and k < first_seq.size and first_seq[k] == answered[i]
        age = t_cmd[i] - t_st[first_at[k]] if known else np.inf
        if age < (stale_periods - 0.1) * PERIOD_S and not faults[i] & OVERRUN:
            before = seq[:np.searchsorted(t_st, t_cmd[i])]
            out.append((int(i), hex(int(faults[i])), int(answered[i]), round(float(age) * 1e6),
                        int(before.max()) if before.size else -1))
    return out


def ends_in_hold(procs, log):
    """The controller ended in HOLD, or in a FAULT that the host's timing explains: the last
    FAULT entry in the log (from the controller's side or the plant's) is explained (see
    unexplained_faults) and the log's commands end in it (10 fresh states recover a FAULT,
    so a stale spell in the run's last cycles leaves the controller in FAULT, rightly).
    Returns (ok, what was seen)."""
    final = ctl(procs)["final_mode"]
    if final == "hold":
        return True, final
    mode = log.command["mode"].astype(int)
    if final != "fault" or not mode.size or mode[-1] != FAULT:
        return False, (final, mode[-1:].tolist())
    entries = np.nonzero((mode == FAULT) & (np.roll(mode, 1) != FAULT))[0]
    unexplained = unexplained_faults(log)
    return (entries.size > 0 and all(u[0] != entries[-1] for u in unexplained)), (final, unexplained)


# ---- transport faults through the relay -------------------------------------------------

@pytest.mark.req("SBMS-FLT-004", "SBMS-SIL-003", "SBMS-LOG-003")
def test_relay_drops_are_counted_by_every_receiver(tmp_path):
    status, s, procs, log = run_faulted(tmp_path, "drop", {
        "seed": 11, "transport": {"state": {"p_drop": 0.1}, "command": {"p_drop": 0.05}}})
    st, cm = channel(procs, "SBMS_STATE"), channel(procs, "SBMS_COMMAND")
    # the relay heard every state the plant sent and every command the controller sent
    assert st["sent"] == plant(procs)["states_sent"]
    assert cm["sent"] == ctl(procs)["commands_sent"]
    for c, p in ((st, 0.1), (cm, 0.05)):
        assert c["delivered"] + c["dropped"] == c["sent"]
        assert c["dropped"] == c["dropped_random"]
        assert binomial_ok(c["dropped"], c["sent"], p), (c["dropped"], c["sent"], p)
    # what arrived is what the relay delivered, at the controller and at the plant
    assert ctl(procs)["states_received"] + ctl(procs)["states_undecodable"] == st["delivered"]
    # the plant-side logger heard every command the relay published; the plant the ones
    # published while it ran (a realtime controller commands before the plant starts)
    side = procs["plant_side_logger"]["summary"]["seq"][procs["prefix"] + "SBMS_COMMAND"]
    assert side["received"] == cm["delivered"]
    # (and after it stopped, until the controller is stopped when the plant's final state
    # was among the drops): every delivered command the plant-side log has between the
    # plant's first and last state that answers a state (so it was sent after the plant
    # subscribed, and arrived before its end, or in its drain after it) was heard by the
    # plant, and the plant heard no more than the relay delivered. (Which of the commands
    # near the ends arrived while it ran depends on two receivers' scheduling: counted, not
    # bounded.)
    from sbms_tools.lcmlog import read_log
    side_log = read_log(tmp_path / "drop" / "drop.plant-side.lcmlog", gen_py=rig.GEN_PY)
    t_st, t_cm = log_times(side_log, "SBMS_STATE"), log_times(side_log, "SBMS_COMMAND")
    answering = side_log.command["state_seq"].astype(np.int64) >= 0
    inside = int(np.count_nonzero((t_cm > t_st[0]) & (t_cm < t_st[-1]) & answering))
    got = plant(procs)["commands_received"] + plant(procs)["commands_undecodable"]
    print(f"drop: the plant heard {got} commands ({plant(procs).get('commands_after_end', 0)} after its end), "
          f"{inside} logged between its first and last state, {cm['delivered']} delivered")
    # load-free: an order of the plant's own states and a count
    assert inside <= got <= cm["delivered"], (inside, got, cm["delivered"])
    # the logger on the controller's port saw the same gaps (drops after the last delivered
    # state are no gap), and the run is ok because the injector explains them
    missing = procs["logger"]["summary"]["seq"][procs["prefix"] + "SBMS_STATE"]["missing"]
    assert 0 <= st["dropped"] - missing <= 3, (st["dropped"], missing)
    assert s["ok"] and status == 0


STALE_LIMIT_US, RECOVER_COUNT = 3000, 10        # controller.c: 3 periods at 1 kHz; 10 fresh states


def stale_fault(log, last):
    """The FAULT that a stream ending (for now) at state seq `last` must give, judged by the
    controller's own clock (each command's utime is its cycle's wake-up time): A, the first
    command that answers `last`, is not in FAULT; F, the first FAULT after it, answers
    `last` with STALE_STATE, as does every cycle between; and F comes after the stale limit:
    the state was received after the cycle before A woke (else that cycle would have taken
    it), so F's clock is more than the limit past that cycle's. Returns F's index."""
    mode = log.command["mode"].astype(int)
    faults = log.command["faults"].astype(int)
    answered = log.command["state_seq"].astype(np.int64)
    utime = log.command["utime"].astype(np.int64)
    a = int(np.nonzero(answered == last)[0][0])
    assert a > 0, a
    if mode[a] == FAULT:
        # still in a FAULT of the host's (a stale spell just before, not yet recovered): it
        # goes on, with zero torque, from A on
        assert np.all(log.command["tau"][a] == 0.0)
        print(f"state {last} taken in a FAULT already entered")
        return a
    after = np.nonzero((np.arange(mode.size) > a) & (mode == FAULT))[0]
    assert after.size, f"no FAULT after state {last}"
    f = int(after[0])
    assert answered[f] == last and faults[f] & STALE_STATE, (answered[f], hex(faults[f]))
    assert np.all(answered[a:f + 1] == last) and np.all(faults[a + 1:f + 1] & STALE_STATE)
    assert utime[f] - utime[a - 1] > STALE_LIMIT_US, (utime[a - 1:f + 1] - utime[a]).tolist()
    print(f"FAULT {f - a} cycles, {(utime[f] - utime[a]) * 1e-3:.1f} ms (controller clock) after state {last} was taken")
    return f


@pytest.mark.req("SBMS-FLT-004", "SBMS-WDG-001", "SBMS-RT-001", "SBMS-QA-008")
def test_relay_stall_beyond_the_stale_limit_faults_by_the_controllers_own_clock(tmp_path):
    """A 0.2 s stall of the state stream in the relay: the controller enters FAULT on the
    stale state, not before its stale limit by its own clock, and recovers to HOLD only
    after recover_count fresh states. Judged from the messages themselves (seqs, the
    commands' utime, which is the controller's cycle clock, modes, flags), not from wall-clock
    figures: how many states a real-time plant publishes in 0.2 s, or how many periods the
    logger sees between a state and a command, are the host's load as much as the node's
    (an idle pristine root once gave a gap of 134 states for the 200 expected)."""
    status, s, procs, log = run_faulted(tmp_path, "stall", {
        "seed": 12, "transport": {"state": {"stalls": [[1.2, 1.4]], "stall_mode": "drop"}}})
    st = channel(procs, "SBMS_STATE")
    seq = log.state["seq"].astype(np.int64)
    k = int(np.argmax(np.diff(seq)))
    # the stall is in the log as one gap, of exactly the states the relay dropped for it,
    # and the relay dropped nothing else
    gap = int(seq[k + 1] - seq[k] - 1)
    print(f"stall: {gap} states dropped")
    assert gap >= 1 and st["dropped_stall"] == gap and st["dropped"] == gap, (st, gap)
    last, resumed = int(seq[k]), int(seq[k + 1])
    mode = log.command["mode"].astype(int)
    answered = log.command["state_seq"].astype(np.int64)
    f = stale_fault(log, last)
    # zero torque throughout the FAULT until the states resume
    b = int(np.nonzero(answered >= resumed)[0][0])
    assert b > f and np.all(mode[f:b] == FAULT) and np.all(log.command["tau"][f:b] == 0.0)
    # recovery: HOLD only after recover_count fresh states (cycles taking a new state)
    hold = np.nonzero((np.arange(mode.size) >= b) & (mode == HOLD))[0]
    assert hold.size, "no HOLD after the states resumed"
    h = int(hold[0])
    fresh = int(np.count_nonzero(np.diff(answered[b - 1:h + 1]) > 0))
    assert fresh >= RECOVER_COUNT and np.all(mode[b:h] == FAULT), (fresh, mode[b:h + 1].tolist())
    assert ctl(procs)["controller"]["fault_entries"] >= 1
    assert s["ok"]


@pytest.mark.req("SBMS-FLT-004", "SBMS-STR-004")
def test_relay_duplicates_are_repeated_states_not_faults(tmp_path):
    status, s, procs, log = run_faulted(tmp_path, "dup", {
        "seed": 13, "transport": {"state": {"p_duplicate": 0.2}}})
    st = channel(procs, "SBMS_STATE")
    assert binomial_ok(st["duplicated"], st["sent"], 0.2), st
    assert st["delivered"] == st["sent"] + st["duplicated"]
    c = ctl(procs)
    assert c["states_received"] == st["delivered"]
    # each copy is the same seq again: counted as repeated (or superseded within a cycle),
    # never a FAULT, and the motion ends in HOLD
    cc = c["controller"]
    assert cc["states_fresh"] == st["sent"]
    assert cc["states_repeated"] + c["states_superseded"] >= st["duplicated"]
    assert cc["states_out_of_order"] == 0 and cc["states_seq_jumps"] == 0
    # a FAULT here can only come from the host (no state for 3 periods: the logger saw the
    # same arrival gap, or the controller's own cycle was late), never from a copy
    assert unexplained_faults(log) == []
    ok, seen = ends_in_hold(procs, log)
    assert ok, seen
    assert s["ok"] and status == 0


@pytest.mark.req("SBMS-FLT-004", "SBMS-NODE-005", "SBMS-SUP-008")
def test_relay_corruption_raises_the_decode_error_counter_by_the_undecodable_ones(tmp_path):
    status, s, procs, log = run_faulted(tmp_path, "corrupt", {
        "seed": 14, "transport": {"state": {"p_corrupt": 0.2, "corrupt_bits_max": 64}}})
    st = channel(procs, "SBMS_STATE")
    assert binomial_ok(st["corrupted"], st["sent"], 0.2), st
    # which corrupted states fail to decode: the Python LCM decoder on the logged bytes of
    # the state channel, over the time the controller ran (a decodable corrupted state with
    # the plant's FINAL flag flipped on ends a controller started with --exit-on-plant-done
    # early: see the module notes)
    from sbms_tools.lcmlog import import_types
    state_t = import_types(rig.GEN_PY)["SBMS_STATE"]
    t_end = log_times(log, "SBMS_COMMAND")[-1]
    bad = 0
    import lcm
    ev_log = lcm.EventLog(str(tmp_path / "corrupt" / "corrupt.lcmlog"), "r")
    for ev in ev_log:
        if ev.channel == procs["prefix"] + "SBMS_STATE" and ev.timestamp * 1e-6 <= t_end + 0.0005:
            try:
                state_t.decode(ev.data)
            except Exception:           # noqa: BLE001 - a bad fingerprint is a ValueError
                bad += 1
    ev_log.close()
    assert 0 < bad <= st["corrupted"]
    assert abs(ctl(procs)["states_undecodable"] - bad) <= 1, (ctl(procs)["states_undecodable"], bad)
    # whatever the decodable corrupted states said, every torque stayed finite and in limits
    tau = log.command["tau"][:, :6]
    assert np.all(np.isfinite(tau)) and np.max(np.abs(tau)) <= 20.0


# ---- process faults -------------------------------------------------------------------

@pytest.mark.req("SBMS-FLT-004", "SBMS-PLT-007", "SBMS-PLT-009", "SBMS-SUP-002")
def test_controller_killed_mid_motion_and_restarted_is_picked_up(tmp_path):
    status, s, procs, log = run_faulted(tmp_path, "ctlkill", {
        "seed": 15, "process": [{"target": "controller", "t": 0.8, "restart_after": 0.3}]},
        duration=2.5, traj=1.6)
    ev = procs["process_faults"]["events"]
    assert [e["event"] for e in ev] == ["kill", "restart"]
    assert procs["killed"][0]["exit_code"] == -9
    # the plant side (its own log): after the old controller's last command, the plant
    # holds it for its stale limit (0.1 s = 100 periods), then flags its states stale
    # (zero torque), until the new controller's commands arrive
    from sbms_tools.lcmlog import read_log
    side = read_log(tmp_path / "ctlkill" / "ctlkill.plant-side.lcmlog", gen_py=rig.GEN_PY)
    cseq = side.command["seq"].astype(np.int64)
    k = int(np.argmin(np.diff(cseq)))
    assert cseq[k + 1] == 0                                    # the new controller, seq from 0
    t_old_last, t_new_first = log_times(side, "SBMS_COMMAND")[[k, k + 1]]
    # (lower bounds only: a loaded host starts the new controller later, never sooner)
    print(f"ctlkill: new controller's first command {t_new_first - t_old_last:.3f} s after the old's last")
    # load-free: a lower bound, which a loaded host only makes larger
    assert t_new_first - t_old_last >= 0.2
    t_st = log_times(side, "SBMS_STATE")
    stale = (side.state["flags"].astype(int) & 1) != 0
    first_stale = t_st[np.nonzero(stale & (t_st > t_old_last))[0][0]]
    print(f"ctlkill: first stale state {(first_stale - t_old_last) / PERIOD_S:.1f} periods after the last command")
    # load-free: a lower bound, which a loaded host only makes larger
    assert (first_stale - t_old_last) / PERIOD_S >= 95, first_stale - t_old_last
    # load-free: an order
    assert first_stale < t_new_first
    # picked up: fresh states follow the new controller's first command, and the run ends fresh
    # load-free: an order
    assert not np.all(stale[t_st > t_new_first]) and not stale[-1]
    # the new controller has no goal (goals are sent once, signed, by the operator): it
    # comes up with --idle-hold, brakes the still moving arm at the first q it measures and
    # holds it there; the arm ends at rest
    c = ctl(procs)
    assert c["final_mode"] in ("idle", "hold")              # hold: after a stale spell's recovery
    assert c["controller"]["goals_accepted"] == 0
    assert np.max(np.abs(log.state["qd"][-1, :6])) < 0.01
    assert s["ok"] and status == 0


@pytest.mark.req("SBMS-FLT-004", "SBMS-STR-002")
def test_plant_killed_and_restarted_is_resynchronised_through_fault_to_hold(tmp_path):
    status, s, procs, log = run_faulted(tmp_path, "plantkill", {
        "seed": 16, "process": [{"target": "plant", "t": 0.8, "restart_after": 0.3}]},
        duration=2.0, traj=1.6)
    assert [e["event"] for e in procs["process_faults"]["events"]] == ["kill", "restart"]
    seq = log.state["seq"].astype(np.int64)
    t_state = log_times(log, "SBMS_STATE")
    k = int(np.argmin(np.diff(seq)))                   # the new plant starts again at seq 0
    assert seq[k + 1] == 0
    t_old_last, t_new_first = t_state[k], t_state[k + 1]
    mode = log.command["mode"].astype(int)
    faults = log.command["faults"].astype(int)
    t_cmd = log_times(log, "SBMS_COMMAND")
    # FAULT on the old stream's last state, not before the stale limit by the controller's
    # clock (see the stall test); a loaded host may make it later, never sooner
    f = stale_fault(log, int(seq[k]))
    # the new stream is adopted (RESYNC) after recover_count of its states (seq 0, 1, ...:
    # the adopting command answers at least the recover_count-th), then HOLD
    answered = log.command["state_seq"].astype(np.int64)
    rs = np.nonzero((np.arange(mode.size) > f) & ((faults & RESYNC) != 0))[0]
    assert rs.size, "the restarted plant was never adopted"
    # load-free: an order
    assert answered[rs[0]] >= RECOVER_COUNT - 1 and t_cmd[rs[0]] >= t_new_first, answered[rs[0]]
    hold = np.nonzero((t_cmd > t_cmd[rs[0]]) & (mode == HOLD))[0]
    # load-free: an order
    assert hold.size
    assert ctl(procs)["controller"]["resyncs"] == 1
    # HOLD at the new plant's q (it started at rest at q = 0): the arm stays there
    assert np.max(np.abs(log.state["q"][-1, :6])) < 0.01
    assert s["ok"] and status == 0


@pytest.mark.req("SBMS-FLT-004", "SBMS-IF-004")
def test_logger_killed_makes_the_log_incomplete_and_the_run_not_ok(tmp_path):
    status, s, procs, log = run_faulted(tmp_path, "logkill", {
        "seed": 17, "process": [{"target": "logger", "t": 0.8}]}, duration=2.0)
    assert status == 1
    assert procs["ok"] is False and procs["log_complete"] is False
    assert "killed" in procs["log_incomplete_reason"]
    # the nodes themselves ran to the end
    assert plant(procs)["states_sent"] >= 1900
    # (from the plant-side log, which the kill did not touch)
    from sbms_tools.lcmlog import read_log
    side_log = read_log(tmp_path / "logkill" / "logkill.plant-side.lcmlog", gen_py=rig.GEN_PY)
    ok, seen = ends_in_hold(procs, side_log)
    assert ok, seen
    if s is not None:
        assert s["ok"] is False
        assert s["messages"]["log"]["complete"] is False
        # what the log holds ends near the kill: far fewer states than the plant sent
        assert len(log.state["seq"]) < 0.7 * plant(procs)["states_sent"]
