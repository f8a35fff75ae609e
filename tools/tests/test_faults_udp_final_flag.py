"""A state the controller rejects must not end it: found by the corruption run over UDP
(tools/tests/test_faults_udp.py), where a corrupted state whose flags had the plant's FINAL
bit (1 << 2) flipped on made `sbms-controller --exit-on-plant-done` exit mid-run.

sbms_ctlio_take_state (firmware/app/controller_io.c) set plant_done from any decoded
state's flags before the controller's stream check had accepted it, so one implausible
state (here: a seq jump of 10^5 with FINAL set, which the stream check rejects as STREAM)
ended the node. Now the FINAL flag counts only on a state the controller accepted: the
controller keeps answering the real stream.
"""

import time

import pytest

from sbms_tools import rig

pytestmark = [pytest.mark.skipif(not (rig.BIN_DIR / "sbms-controller").exists(), reason="not built"),
              pytest.mark.skipif(not rig.sil.namespace_available()[0], reason="no network namespace")]

FINAL = 1 << 2
Q = [0.0] * 6


def case_rejected_final(r):
    ctl = r.controller("--rate", "1000", "--exit-on-plant-done")
    rig.stream_states(r, Q, 300)                          # a plausible stream, 0.3 s
    r.publish_state(300 + 100000, 300000 + 100000 * 1000, Q, flags=FINAL)   # implausible
    rig.stream_states(r, Q, 300, seq0=301, utime0=301000)
    time.sleep(0.05)
    return {"controller_running": ctl.p.poll() is None, "exit": ctl.p.returncode,
            "commands": len(r.commands), "answered": sorted({m.state_seq for _, m in r.commands})}


@pytest.mark.req("SBMS-NODE-004")
def test_a_rejected_state_with_the_final_flag_does_not_end_the_controller():
    res = rig.run_case(__file__, "case_rejected_final", timeout_s=60)
    assert res["controller_running"], res
    # and it answered the real stream after the rejected state (how many commands the test
    # hears in the 0.65 s is the host's scheduler's: not counted)
    second = [q for q in res["answered"] if 301 <= q <= 600]
    assert second and 300 + 100000 not in res["answered"], (res["commands"], res["answered"][-5:])
