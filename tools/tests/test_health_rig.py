"""The controller's health message at the node, read with rig.health, and its rate-limited
error lines: 500 undecodable state messages from another process.

Expected: the health counter states_undecodable grows by exactly 500 (every other counter
of the stream unchanged), and stderr has at most one line per second about them; the
lines, with the one at exit, mention all 500 (the first names 1, then "N more suppressed").
"""

import re
import time

import pytest

from sbms_tools import rig

pytestmark = [pytest.mark.skipif(not (rig.BIN_DIR / "sbms-controller").exists(), reason="not built"),
              pytest.mark.skipif(not rig.sil.namespace_available()[0], reason="no network namespace")]

JUNK = 500


def case_junk_states(r, burst=50, pause_s=0.01):
    BURST, PAUSE_S = burst, pause_s
    p = r.controller("--rate", "1000", "--health-period", "0.05")
    h0 = r.health("controller", wait_s=3.0)
    t0 = time.monotonic()
    for k in range(JUNK):
        r.publish_raw("SBMS_STATE", b"junk" + bytes([k % 256]))
        if k % BURST == BURST - 1:
            time.sleep(PAUSE_S)
    burst_s = time.monotonic() - t0
    h1 = None
    t_end = time.monotonic() + 3.0
    while time.monotonic() < t_end:
        h1 = r.health("controller", wait_s=0.5, after_seq=(h1 or h0)["seq"])
        if h1 and h1["counters"]["states_undecodable"] - h0["counters"]["states_undecodable"] >= JUNK:
            break
    p.stop()
    time.sleep(0.2)
    final = r.health("controller")
    return {"h0": h0, "h1": h1, "final": final, "burst_s": burst_s,
            "stderr": [ln for ln in p.stderr if "decod" in ln]}


@pytest.mark.req("SBMS-NODE-005")
def test_undecodable_states_counted_exactly_and_logged_rate_limited():
    res = rig.run_case(__file__, "case_junk_states")
    h0, h1, final = res["h0"]["counters"], res["h1"]["counters"], res["final"]
    assert h1["states_undecodable"] - h0["states_undecodable"] == JUNK
    for k in ("states_received", "states_out_of_order", "states_seq_jumps", "states_time_warps",
              "states_wrong_size", "states_nonfinite", "goals_received", "goals_undecodable"):
        assert h1[k] == h0[k] == 0, k
    assert final["final"] == 1 and final["counters"]["states_undecodable"] == JUNK
    # periodic health on the controller's clock: 50 ms, seq counting up
    assert res["h1"]["seq"] > res["h0"]["seq"]
    lines = res["stderr"]
    # at most one line per second of the node's own clock (its health utime) from before the
    # first junk message to its exit, and the one at exit
    span_s = (res["final"]["utime"] - res["h0"]["utime"]) * 1e-6
    print(f"{len(lines)} lines over {span_s:.2f} s of the node's clock (burst {res['burst_s']:.2f} s heard)")
    assert 1 <= len(lines) <= 2 + int(span_s), (lines, span_s)
    mentioned = 0
    for ln in lines:
        m = re.search(r": (\d+) message\(s\) that do not decode", ln)
        mentioned += int(m.group(1)) if m else 0
        s = re.search(r"(\d+) more suppressed since the last line", ln)
        mentioned += int(s.group(1)) if s else 0
    assert mentioned == JUNK, lines
