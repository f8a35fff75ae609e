"""A late real-time plant skips the missed steps, it does not catch up in a burst.

Fault: sbms-plant --mode realtime is stopped for 0.5 s (SIGSTOP, then SIGCONT), as a
stalled host would stop it. Expected (sim/README.md, "late steps"): the simulated time goes
on from where it stopped (every state 1 ms of simulated time after the one before, not
500 ms of integration on a held command), the summary reports the time skipped (at least
the 0.5 s pause) and the deadlines missed, and the simulated duration is run step by step.
The largest number of states heard in 10 ms after the resume is printed, not asserted (the
receiver's scheduler decides it as much as the plant).
"""

import pytest

from sbms_tools import rig

pytestmark = [pytest.mark.skipif(not (rig.BIN_DIR / "sbms-plant").exists(), reason="not built"),
              pytest.mark.skipif(not rig.sil.namespace_available()[0], reason="no network namespace")]


def case_pause(r, before_s=0.4, pause_s=0.5, after_s=0.4):
    import signal
    import time
    p = r.plant("--duration", str(before_s + after_s + 0.2))
    if r.wait_for("SBMS_STATE", lambda m: m.seq >= 10, 5.0) is None:
        raise RuntimeError("no states from the plant")
    time.sleep(before_s)
    p.p.send_signal(signal.SIGSTOP)
    t_stop = rig.mono_s()
    time.sleep(pause_s)
    p.p.send_signal(signal.SIGCONT)
    t_cont = rig.mono_s()
    p.wait(10.0)
    time.sleep(0.05)
    states = [(t, m.seq, m.utime) for t, m in r.states]
    before = [s for s in states if s[0] < t_stop]
    after = [s for s in states if s[0] > t_cont]
    # largest number of states in a 10 ms window starting at each state of the first 100 ms
    burst = 0
    for t0, _, _ in after:
        if t0 > t_cont + 0.1:
            break
        burst = max(burst, sum(1 for t, _, _ in after if t0 <= t < t0 + 0.01))
    return {"burst_10ms": burst, "last_before": before[-1], "first_after": after[0] if after else None,
            "n_after": len(after), "states": [(q, u) for _, q, u in states],
            "duration_s": before_s + after_s + 0.2}


@pytest.mark.req("SBMS-PLT-006")
def test_paused_realtime_plant_skips_missed_steps():
    res = rig.run_case(__file__, "case_pause")
    summary = res["processes"]["plant"]["summary"]
    print({k: res[k] for k in ("burst_10ms", "last_before", "first_after")},
          {k: summary.get(k) for k in ("skipped_s", "skipped_steps", "overruns", "steps")})
    # no catch-up: the deadlines missed in the pause were skipped, not integrated, at least
    # the pause's (a loaded host may add its own, never fewer), each counted once
    # load-free: a lower bound, which a loaded host only makes larger
    assert summary["skipped_s"] >= 0.45, summary
    # load-free: two of the plant's own figures
    assert summary["skipped_steps"] == round(summary["skipped_s"] / 1e-3), summary
    # the simulated time does not jump: every state received, before and after the pause, is
    # one state period of simulated time per seq (the plant's own stamps, not the receive
    # times: how many states a loaded receiver hears within 10 ms is its scheduler's doing)
    st = res["states"]
    assert all(u - st[0][1] == 1000 * (q - st[0][0]) for q, u in st), st[:3]
    last, first = res["last_before"], res["first_after"]
    assert first is not None and first[1] > last[1]
    # the whole simulated duration was run, step by step
    assert summary["steps"] == round(res["duration_s"] / 1e-3), (summary["steps"], res["duration_s"])
    assert summary["stop"] == "duration"
