"""sbms-goal --ee: an end-effector goal from the ground tool, signed, at the node.

sbms-controller --key over UDP in a private namespace, states streamed by another process;
sbms-goal --ee x,y,z --key sends an sbms.ee_goal_t on SBMS_EE_GOAL. Its tag is checked here
with the standard library's HMAC under the domain string "sbms-ee-goal-v1" (goal_auth.h;
independent of the node's libsodium), the node authenticates and accepts it (after the
planning cycles) and tracks it with the task law; the same message signed under another
key is rejected as a bad tag. Bad --ee values are one line naming the option, exit 2.

Before: sbms-goal had no --ee ("unrecognized option '--ee'", exit 2).
"""

import hashlib
import hmac
import json
import os
import subprocess
import threading
import time

import pytest

from sbms_tools import rig

pytestmark = [pytest.mark.skipif(not (rig.BIN_DIR / "sbms-goal").exists(), reason="not built"),
              pytest.mark.skipif(not rig.sil.namespace_available()[0], reason="no network namespace")]

TRACKING = 1
Q0 = [0.3, 0.2, 0.1, 0.6, 0.5, 0.4]
# the end effector of table1 at Q0, base at the origin (sbms-eval "ee")
EE0 = [-0.983992180195645, 2.0411856328980584, 4.8267487967082605]
GOAL = goal = [EE0[0] + 0.02, EE0[1], EE0[2]]
CLI = rig.BIN_DIR / "sbms-goal"


def write_key(path):
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    key = os.urandom(32)
    os.write(fd, key)
    os.close(fd)
    return key


def case_ee_cli(r, keyfile, otherkey, statefile):
    from sbms import ee_goal_t
    key = write_key(keyfile)
    write_key(otherkey)
    seen = []
    r.lc.subscribe(r.prefix + "SBMS_EE_GOAL", lambda ch, data: seen.append(bytes(data)))
    ctl = r.controller("--key", keyfile, mode="lockstep")    # no stale spells on a loaded host
    th = threading.Thread(target=rig.stream_states, args=(r, Q0, 1500), daemon=True)
    th.start()
    time.sleep(0.2)
    common = ["--duration", "5", "--sender", "7", "--state", statefile, "--lcm-url", r.url, "--prefix", r.prefix]
    forged = subprocess.run([str(CLI), "--ee", ",".join(map(str, GOAL)), "--key", otherkey, *common],
                            capture_output=True, text=True, timeout=10)
    time.sleep(0.1)
    t1 = rig.mono_s()
    cli = subprocess.run([str(CLI), "--ee", ",".join(map(str, GOAL)), "--key", keyfile, *common],
                         capture_output=True, text=True, timeout=10)
    th.join()
    time.sleep(0.05)
    ctl.stop()
    summary = ctl.report()["summary"]
    msgs = [ee_goal_t.decode(d) for d in seen]
    tags_ok = []
    for m in msgs:
        tag = m.tag
        m.tag = bytes(32)
        tags_ok.append(hmac.compare_digest(bytes(tag), hmac.new(key, b"sbms-ee-goal-v1" + m.encode(),
                                                                hashlib.sha256).digest()))
        m.tag = tag
    return {"cli": [cli.returncode, cli.stdout.strip(), cli.stderr.strip()], "forged_rc": forged.returncode,
            "tags_ok": tags_ok, "p_I": [list(m.p_I) for m in msgs], "have_quat": [m.have_quat for m in msgs],
            "counters": [[m.sender_id, m.counter, m.seq] for m in msgs],
            "auth": summary["goal_auth"], "ctl": summary["controller"], "verdict": summary["goal"],
            "tracking_after": sum(1 for t, m in r.commands if t > t1 and m.mode == TRACKING)}


@pytest.mark.req("SBMS-GOAL-006", "SBMS-TSK-007")
def test_sbms_goal_ee_sends_a_signed_end_effector_goal_the_node_tracks(tmp_path):
    res = rig.run_case(__file__, "case_ee_cli", keyfile=str(tmp_path / "key"), otherkey=str(tmp_path / "other"),
                       statefile=str(tmp_path / "counter"))
    assert res["cli"][0] == 0 and res["forged_rc"] == 0, res["cli"]
    out = json.loads(res["cli"][1])
    assert out["signed"] and out["kind"] == "ee", out
    # two messages on SBMS_EE_GOAL: the first under the other key, the second under ours
    assert res["tags_ok"] == [False, True], res["tags_ok"]
    assert all(p == pytest.approx(GOAL, abs=1e-12) for p in res["p_I"]) and res["have_quat"] == [0, 0]
    assert res["counters"][1][0] == 7 and res["counters"][1][1] > res["counters"][0][1]
    a = res["auth"]
    assert a["bad_tag"] == 1 and a["accepted"] == 1, a
    assert res["ctl"]["ee_goals_received"] == 1 and res["ctl"]["ee_goals_accepted"] == 1, res["ctl"]
    assert res["verdict"]["status"] == "accepted" and res["verdict"]["seq"] == out["seq"], res["verdict"]
    assert res["tracking_after"] > 100


@pytest.mark.req("SBMS-IF-006", "SBMS-ERR-001")
@pytest.mark.parametrize("argv, word", [
    (["--ee", "1,2"], "--ee"),
    (["--ee", "1,2,3,4"], "--ee"),
    (["--ee", "1,2,3,0,0,0,0"], "--ee"),
    (["--ee", "1,2,3", "--goal", "0,0,0,0,0,0"], "--goal"),
    (["--goal", "0,0,0,0,0,0", "--rns"], "--rns"),
    (["--ee", "1,nan,3"], "--ee"),
])
def test_sbms_goal_ee_bad_values_are_one_line_and_exit_2(argv, word):
    r = subprocess.run([str(CLI), *argv, "--lcm-url", "memq://"], capture_output=True, text=True, timeout=10)
    assert r.returncode == 2, (argv, r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and word in lines[0], lines


def case_ee_cli_quaternion(r, statefile):
    from sbms import ee_goal_t
    seen = []
    r.lc.subscribe(r.prefix + "SBMS_EE_GOAL", lambda ch, data: seen.append(bytes(data)))
    out = []
    for quat in ("2,0,0,0", "0.7071,0.7071,0,0", "0,0,3e5,0"):
        c = subprocess.run([str(CLI), "--ee", ",".join(map(str, GOAL)) + "," + quat, "--state", statefile,
                            "--lcm-url", r.url, "--prefix", r.prefix], capture_output=True, text=True, timeout=10)
        out.append([c.returncode, c.stderr.strip()])
    deadline = rig.mono_s() + 2.0
    while len(seen) < 3 and rig.mono_s() < deadline:
        time.sleep(0.01)
    return {"cli": out, "quat": [list(ee_goal_t.decode(d).quat_I) for d in seen]}


@pytest.mark.req("SBMS-TSK-014")
def test_sbms_goal_ee_normalizes_the_quaternion_it_sends(tmp_path):
    # the controller takes a unit quaternion only (within 1e-6); the ground tool normalizes
    # the operator's (before: sent as typed, 2,0,0,0 with norm 2)
    res = rig.run_case(__file__, "case_ee_cli_quaternion", statefile=str(tmp_path / "counter"))
    assert all(c[0] == 0 for c in res["cli"]), res["cli"]
    q = res["quat"]
    assert len(q) == 3, res
    assert q[0] == [1.0, 0.0, 0.0, 0.0]
    h = 0.5 ** 0.5
    assert q[1] == pytest.approx([h, h, 0.0, 0.0], abs=1e-15)
    assert q[2] == [0.0, 0.0, 1.0, 0.0]
