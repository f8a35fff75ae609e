"""Signed goals at the node across a restart, and goal seq per sender.

sbms-controller --key over UDP in a private namespace, states streamed by this process,
goals sent by sbms-goal (separate processes, as an operator sends them).

- Replay after a restart: a goal from sbms-goal is recorded off the bus (it is accepted);
  the controller is restarted; the same bytes published again are rejected as "replayed"
  and counted; the same bytes with one byte appended do not decode (counted, never
  authenticated); a new goal from sbms-goal after the restart is accepted.
  Before: the per-sender counters lived only in memory and the recorded goal was accepted
  again by the restarted controller (accepted 2, replayed 0).
- A goal with seq 9e15 from sender 1 (inside sbms-goal's --seq range), then a normal goal
  from sender 2: accepted; sender 1 resending its seq is acknowledged as a repeat, an older
  seq of sender 1 is stale. Before: the seq was one number for every sender and sender 2's
  goal was stale (as was every later goal, until a restart).
"""

import json
import os
import subprocess
import threading
import time

import pytest

from sbms_tools import rig

CLI = rig.BIN_DIR / "sbms-goal"
pytestmark = [pytest.mark.skipif(not CLI.exists(), reason="not built"),
              pytest.mark.skipif(not rig.sil.namespace_available()[0], reason="no network namespace")]

GOAL = [0.05, 0.04, 0.03, 0.02, 0.01, 0.0]
SEQ_HUGE = 9_000_000_000_000_000


def write_key(path):
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    os.write(fd, os.urandom(32))
    os.close(fd)


def send(r, keyfile, statefile, sender, *extra):
    p = subprocess.run([str(CLI), "--goal", ",".join(map(str, GOAL)), "--duration", "6", "--key", keyfile,
                        "--sender", str(sender), "--state", statefile, "--lcm-url", r.url, "--prefix", r.prefix,
                        *extra], capture_output=True, text=True, timeout=30)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


def run_controller(r, keyfile, body, nstates=1500):
    """A controller (lockstep: no stale spells on a loaded host) with states streamed while
    body() runs; returns its summary."""
    ctl = r.controller("--key", keyfile, mode="lockstep")
    th = threading.Thread(target=rig.stream_states, args=(r, [0.0] * 6, nstates), daemon=True)
    th.start()
    time.sleep(0.2)
    body()
    th.join()
    time.sleep(0.05)
    ctl.stop()
    return ctl.report()["summary"]


def case_restart(r, keyfile, statefile):
    write_key(keyfile)
    raw = []
    r.lc.subscribe(r.prefix + "SBMS_GOAL", lambda ch, data: raw.append(bytes(data)))
    sent = {}

    def first():
        sent["a"] = send(r, keyfile, statefile, 7)
        time.sleep(0.3)

    s1 = run_controller(r, keyfile, first)
    recorded = list(raw)

    def after_restart():
        r.publish_raw("SBMS_GOAL", recorded[0])              # the captured goal, replayed
        r.publish_raw("SBMS_GOAL", recorded[0] + b"\0")      # ... with a byte appended
        time.sleep(0.3)
        sent["b"] = send(r, keyfile, statefile, 7)           # a new goal
        time.sleep(0.3)

    s2 = run_controller(r, keyfile, after_restart)
    return {"sent": sent, "recorded": len(recorded), "s1": {"auth": s1["goal_auth"], "ctl": s1["controller"]},
            "s2": {"auth": s2["goal_auth"], "ctl": s2["controller"], "goal": s2["goal"],
                   "undecodable": s2["goals_undecodable"], "wrong_length": s2["messages_wrong_length"],
                   "received": s2["goals_received"]}}


@pytest.mark.req("SBMS-GOAL-009", "SBMS-GOAL-011")
def test_a_goal_recorded_before_a_restart_is_refused_after_it(tmp_path):
    res = rig.run_case(__file__, "case_restart", keyfile=str(tmp_path / "key"), statefile=str(tmp_path / "counter"))
    s1, s2 = res["s1"], res["s2"]
    print(f"before the restart: auth {s1['auth']}; after: auth {s2['auth']}")
    assert res["recorded"] == 1
    assert s1["auth"]["accepted"] == 1 and s1["ctl"]["goals_accepted"] == 1, s1
    # after the restart: the replay refused as replayed, the tailed copy undecodable,
    # the new goal accepted
    assert s2["auth"]["replayed"] == 1 and s2["auth"]["rejected"] == 1, s2["auth"]
    assert s2["auth"]["accepted"] == 1 and s2["ctl"]["goals_accepted"] == 1, s2
    assert s2["undecodable"] == 1 and s2["wrong_length"] == 1 and s2["received"] == 2, s2
    assert s2["goal"]["seq"] == res["sent"]["b"]["seq"] and s2["goal"]["status"] == "accepted", s2["goal"]
    assert res["sent"]["b"]["counter"] > res["sent"]["a"]["counter"]


def case_senders(r, keyfile, statedir):
    write_key(keyfile)
    out = {}

    def body():
        out["a"] = send(r, keyfile, f"{statedir}/a", 1, "--seq", str(SEQ_HUGE))
        time.sleep(0.3)
        out["b"] = send(r, keyfile, f"{statedir}/b", 2)           # seq = its counter, < 9e15
        time.sleep(0.3)
        out["a2"] = send(r, keyfile, f"{statedir}/a", 1, "--seq", str(SEQ_HUGE))   # a resend
        time.sleep(0.2)
        out["a3"] = send(r, keyfile, f"{statedir}/a", 1, "--seq", "5")              # older
        time.sleep(0.2)

    s = run_controller(r, keyfile, body, nstates=2500)
    return {"sent": out, "auth": s["goal_auth"], "ctl": s["controller"], "goal": s["goal"]}


@pytest.mark.req("SBMS-GOAL-010")
def test_a_huge_seq_from_one_sender_blocks_no_other_sender(tmp_path):
    res = rig.run_case(__file__, "case_senders", keyfile=str(tmp_path / "key"), statedir=str(tmp_path))
    c = res["ctl"]
    print(f"goals: accepted {c['goals_accepted']}, repeated {c['goals_repeated']}, stale {c['goals_stale']}")
    assert res["sent"]["a"]["seq"] == SEQ_HUGE and res["sent"]["b"]["seq"] < SEQ_HUGE
    assert res["auth"]["accepted"] == 4, res["auth"]                   # every one authentic
    assert c["goals_accepted"] == 2, c                                  # sender 1's, then sender 2's
    assert c["goals_repeated"] == 1 and c["goals_stale"] == 1, c
    assert res["goal"]["seq"] == 5 and res["goal"]["status"] == "stale", res["goal"]
