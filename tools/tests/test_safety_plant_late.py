"""A late real-time plant skips the missed steps, it does not catch up in a burst.

Fault: sbms-plant --mode realtime is stopped for 0.5 s (SIGSTOP, then SIGCONT), as a
stalled host would stop it. Expected (sim/README.md, "late steps"): after the resume the
states come at the nominal rate (1 kHz: at most a few more than 10 in any 10 ms), the
simulated time goes on from where it stopped (the next state is 1 ms of simulated time
later, not 500 ms of integration on a held command), and the summary reports the time
skipped (about 0.5 s) and the deadlines missed.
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
            "n_after": len(after)}


@pytest.mark.req("SBMS-PLT-006")
def test_paused_realtime_plant_skips_missed_steps():
    res = rig.run_case(__file__, "case_pause")
    summary = res["processes"]["plant"]["summary"]
    print({k: res[k] for k in ("burst_10ms", "last_before", "first_after")},
          {k: summary.get(k) for k in ("skipped_s", "skipped_steps", "overruns", "steps")})
    assert res["burst_10ms"] <= 15, f"{res['burst_10ms']} states within 10 ms after the resume"
    # the simulated time does not jump: seq and utime go on by one state period
    last, first = res["last_before"], res["first_after"]
    assert first[1] - last[1] <= 3 and first[2] - last[2] <= 3000, (last, first)
    # the pause, plus whatever a loaded host made late besides (0.51 s alone, 0.92 s seen
    # in the full suite on a busy machine)
    assert 0.45 <= summary["skipped_s"] <= 2.0, summary
    assert summary["skipped_steps"] == round(summary["skipped_s"] / 1e-3), summary
    assert summary["stop"] == "duration"
