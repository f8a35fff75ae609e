"""Authenticated goals at the node: sbms-controller --key over UDP in a private namespace,
states streamed at 1 kHz, goals published by another process. Only a goal with a valid
tag and a fresh counter moves the arm; unsigned, forged, tampered and replayed goals are
rejected and counted by reason. The valid tags are made two ways: here with the standard
library's HMAC (an implementation independent of the node's libsodium), and by sbms-goal.
Without --key the node says so on stderr and in every telemetry message.
"""

import json
import os
import subprocess
import time

import pytest

from sbms_tools import rig

pytestmark = [pytest.mark.skipif(not (rig.BIN_DIR / "sbms-goal").exists(), reason="not built"),
              pytest.mark.skipif(not rig.sil.namespace_available()[0], reason="no network namespace")]

IDLE, TRACKING = 0, 1
GOAL = [0.05, 0.04, 0.03, 0.02, 0.01, 0.0]


def write_key(path):
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    key = os.urandom(32)
    os.write(fd, key)
    os.close(fd)
    return key


def modes_between(r, t0, t1):
    return {m.mode for t, m in r.commands if t0 <= t <= t1}


def case_auth(r, keyfile, statefile):
    key = write_key(keyfile)
    ctl = r.controller("--key", keyfile, mode="lockstep")   # no stale spells on a loaded host
    stop = {"v": False}
    import threading
    th = threading.Thread(target=rig.stream_states, args=(r, [0.0] * 6, 2500), daemon=True)
    th.start()
    time.sleep(0.2)
    t0 = rig.mono_s()
    r.publish_goal(GOAL, 5.0, seq=1)                                    # unsigned
    r.publish_goal(GOAL, 5.0, seq=2, key=os.urandom(32), counter=2)     # forged: another key
    tampered = r.make_goal(GOAL, 5.0, seq=3, key=key, counter=3)
    tampered.duration_s = 0.5                                           # changed after signing
    r.lc.publish(r.prefix + "SBMS_GOAL", tampered.encode())
    time.sleep(0.3)
    t1 = rig.mono_s()
    # signed here (hmac); a wall-clock counter, as sbms-goal's: the node takes only counters
    # above its start time (goal_auth.h)
    valid = r.make_goal(GOAL, 5.0, seq=4, key=key, counter=int(time.time() * 1e6))
    r.lc.publish(r.prefix + "SBMS_GOAL", valid.encode())
    time.sleep(0.3)
    t2 = rig.mono_s()
    r.lc.publish(r.prefix + "SBMS_GOAL", valid.encode())                # replayed as is
    cli = subprocess.run([str(rig.BIN_DIR / "sbms-goal"), "--goal", ",".join(map(str, GOAL)), "--duration", "6",
                          "--key", keyfile, "--sender", "7", "--state", statefile, "--lcm-url", r.url,
                          "--prefix", r.prefix], capture_output=True, text=True, timeout=10)
    time.sleep(0.3)
    th.join()
    ctl.stop()
    summary = ctl.report()["summary"]
    return {"before": sorted(modes_between(r, t0, t1)),
            "tau_before": max(max(abs(x) for x in m.tau[:6]) for t, m in r.commands if t0 <= t <= t1), "after_valid": sorted(modes_between(r, t1 + 0.05, t2)),
            "cli": [cli.returncode, cli.stdout.strip(), cli.stderr.strip()],
            "auth": summary["goal_auth"], "accepted": summary["controller"]["goals_accepted"], "verdict": summary["goal"], "ctl": summary["controller"],
            "tel_auth": sorted({m.goals_authenticated for t, m in r.telemetry}),
            "tel_rejected": max(m.goals_auth_rejected for t, m in r.telemetry)}


def case_no_key(r):
    ctl = r.controller()
    rig.stream_states(r, [0.0] * 6, 50)
    time.sleep(0.05)
    return {"stderr": ctl.stderr[:3], "tel_auth": sorted({m.goals_authenticated for t, m in r.telemetry})}


@pytest.mark.req("SBMS-GOAL-006")
def test_only_validly_signed_fresh_goals_move_the_arm(tmp_path):
    res = rig.run_case(__file__, "case_auth", keyfile=str(tmp_path / "key"), statefile=str(tmp_path / "counter"))
    # (a loaded host may show a stale spell: FAULT, then HOLD at the measured q, at rest)
    assert TRACKING not in res["before"], "an unsigned, forged or tampered goal moved the arm"
    assert res["tau_before"] == 0.0
    assert TRACKING in res["after_valid"]
    assert res["cli"][0] == 0 and json.loads(res["cli"][1])["signed"], res["cli"]
    a = res["auth"]
    assert a["enabled"] and a["unsigned"] == 1 and a["bad_tag"] == 2 and a["replayed"] == 1, a
    assert a["accepted"] == 2 and res["accepted"] == 2                 # ours and sbms-goal's
    assert res["tel_auth"] == [1] and res["tel_rejected"] == 4


@pytest.mark.req("SBMS-GOAL-006")
def test_without_a_key_the_node_says_goals_are_not_authenticated():
    res = rig.run_case(__file__, "case_no_key")
    assert any("NOT authenticated" in line for line in res["stderr"]), res["stderr"]
    assert res["tel_auth"] == [0]


@pytest.mark.req("SBMS-GOAL-006", "SBMS-ERR-001")
def test_a_key_file_readable_by_others_is_refused(tmp_path):
    key = tmp_path / "key"
    write_key(key)
    os.chmod(key, 0o644)
    r = subprocess.run([str(rig.BIN_DIR / "sbms-controller"), "--model", str(rig.MODEL), "--key", str(key),
                        "--lcm-url", "memq://"], capture_output=True, text=True, timeout=10)
    assert r.returncode == 2 and "must be 0600" in r.stderr, r.stderr
