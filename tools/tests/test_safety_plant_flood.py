"""The real-time plant's receive drain is bounded per step.

Fault: four processes flood <prefix>SBMS_COMMAND with undecodable bytes while
sbms-plant --mode realtime runs 1 s at 1 kHz. Expected: the plant handles at most 64
messages per step (the controller's cap per cycle), so its steps keep their deadlines:
few overruns, and the summary's handled-message count stays within 64 per step.
"""

import pytest

from sbms_tools import rig

pytestmark = [pytest.mark.skipif(not (rig.BIN_DIR / "sbms-plant").exists(), reason="not built"),
              pytest.mark.skipif(not rig.sil.namespace_available()[0], reason="no network namespace")]

FLOODER = """
import os, sys, time, lcm
os.nice(19)
if len(os.sched_getaffinity(0)) > 1:
    os.sched_setaffinity(0, {max(os.sched_getaffinity(0))})
lc = lcm.LCM(sys.argv[1])
t_end = time.monotonic() + float(sys.argv[3])
junk = bytes(range(256)) * 2
while time.monotonic() < t_end:
    for _ in range(100):
        lc.publish(sys.argv[2], junk)
"""


def case_flood(r, publishers=4, run_s=1.0):
    import subprocess
    import sys
    import time
    # a channel prefix of its own (the later --prefix wins), so that the rig's Python
    # handlers do not decode the flood and take the CPU from the plant
    prefix = "F" + r.prefix
    p = r.plant("--duration", str(run_s), "--prefix", prefix)
    time.sleep(0.1)
    floods = [subprocess.Popen([sys.executable, "-c", FLOODER, r.url, prefix + "SBMS_COMMAND", str(run_s + 0.5)])
              for _ in range(publishers)]
    p.wait(20.0)
    for f in floods:
        f.kill()
        f.wait()
    return {"flooders": publishers}


def test_command_flood_does_not_make_the_plant_overrun():
    res = rig.run_case(__file__, "case_flood")
    s = res["processes"]["plant"]["summary"]
    print({k: s.get(k) for k in ("steps", "overruns", "skipped_steps", "drain_capped", "commands_undecodable")})
    assert s["stop"] == "duration", s
    assert s["commands_undecodable"] > 1000, "the flood did not reach the plant"
    handled = s["commands_received"] + s["commands_undecodable"]
    assert handled <= 64 * (s["steps"] + 1), f"{handled} messages in {s['steps']} steps"
    # the old code: about half the steps overran; now a few percent (the flooders and the
    # plant's LCM receive thread share two CPUs here), with a margin for a loaded machine
    assert s["overruns"] <= 0.15 * s["steps"], f"{s['overruns']} of {s['steps']} steps overran"
