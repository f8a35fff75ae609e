"""A flood of malformed packets into a running real-time SIL (sbms-plant and sbms-controller
--key over UDP in a private network namespace): every channel the nodes subscribe to
(SBMS_STATE, SBMS_GOAL: the controller; SBMS_COMMAND: the plant) gets COUNT packets of the
kinds of tools/sbms_tools/flood.py, written to the multicast group by another process.

Each run: the plant, then the controller (both real time at 1 kHz), a signed goal (table1
to GOAL in 2.5 s, a tenth of the torque limit; sent again, with a new seq, if a FAULT of a loaded host refused it), the
motion, then in HOLD the flood (for the nominal run: 1.5 s without it), 0.5 s more, the
controller stopped, then the plant. Expected of the flooded run, from the nodes' own
summaries (the counters of their health messages):
  - no crash: both exit 0 on SIGTERM, with their summary;
  - every delivered packet counted once, under the reason it deserves:
      controller  states_undecodable = the state packets that do not decode;
                  states_seq_jumps = the state packets that decode (their seq is no
                  continuation);
                  states_received = those + the plant's states, each counted once
                  (fresh, or a rejection a loaded host gives: time warp, out of order);
                  goals_undecodable = the goal packets that do not decode;
                  goals_received = the signed goals + those that decode, all of those
                  refused by authentication, every signed goal accepted;
      plant       commands_undecodable = the command packets that do not decode;
                  commands_unknown_state = those that decode (a state never published),
                  + 0..5 of the controller's own on a loaded host;
                  commands_received = the controller's commands_sent + those;
    packets behind a wrong magic are dropped by LCM's receive code and no counter sees
    them (the equalities above hold without them);
  - resident memory (VmRSS) of each node grows by at most 64 KiB from the end of the
    warm-up (the first half of the flood) to the end. Growth in the warm-up is the heap
    reaching the high-water mark of LCM's subscription queues (a malloc per message
    queued), which a stall of the node deepens: a host stall of 69 ms once added 204 KiB
    (RssAnon) at 218 s of a 250 s flood. So the warm-up stalls each node on purpose
    (SIGSTOP for 90 ms), deeper than the host's own, and the baseline comes after it;
  - the loop keeps answering: no invalid state, no output guard trip, the goal accepted;
    the kernel dropped no datagram (/proc/net/snmp of the namespace);
  - the final state is the nominal run's: the measured q of the last telemetry within
    1e-3 rad of the nominal run's and of GOAL, when neither motion had load events (see
    load_events: a node the host stalled, which the flood cannot cause); with load events
    the counters say what the load did and the final state is not compared.
Each run is measured once, whatever the host's load: stale cycles, the plant's stale steps
(zero torque for want of a fresh command), overruns, FAULT entries and resyncs per cycle,
the commands applied, are the host's scheduler as much as the flood's cost; they are
printed (report) against the nominal run's, not asserted.

make test runs COUNT = 2e4 per channel (about 2 s of flood); `make flood` runs 1e6 per
channel (FLOOD_COUNT) at the same rate.
"""

import json
import os
import signal
import subprocess
import sys
import threading
import time

import pytest

from sbms_tools import REPO_ROOT, rig

pytestmark = [pytest.mark.skipif(not (rig.BIN_DIR / "sbms-controller").exists(), reason="not built"),
              pytest.mark.skipif(not rig.sil.namespace_available()[0], reason="no network namespace")]

GOAL = [0.15, 0.1, 0.05, 0.2, 0.15, 0.1]
GOAL_DURATION_S = 2.5                 # feedforward peak ~6 N m of 20 (twice this goal in 1 s: 72.5)
COUNT = int(os.environ.get("SBMS_FLOOD_COUNT", "20000"))
RATE = float(os.environ.get("SBMS_FLOOD_RATE", "8000"))    # packets/s over the 3 channels (make flood too)
CHANNELS = ["SBMS_STATE", "SBMS_GOAL", "SBMS_COMMAND"]
RSS_GROWTH_MAX_KIB = 64
WARM_FRACTION = 0.5                   # of the flood, before the RSS baseline
# a loaded host (CI, parallel builds) stalls a node for 10-20 ms at times: the watchdog's
# limits raised from 3 ms / 50 ms so that the runs are not a test of the host's scheduler
LOAD_TOLERANT = ["--stale-cycles", "100", "--no-state-ms", "300"]
NOMINAL_HOLD_S = 1.5
STALL_S = 0.09                        # the warm-up's stall of each node (the host's: <= 69 ms seen)                  # the nominal run's time in HOLD (its final state is HOLD's)


def vm_rss_kib(pid, field="VmRSS"):
    """A memory figure of /proc/PID/status (KiB): VmRSS = RssAnon + RssFile + RssShmem."""
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1])
    raise RuntimeError(f"no {field} for {pid}")


def cpu_s(pid):
    """User + system CPU time of a process (s), /proc/PID/stat fields 14 and 15."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def udp_errors():
    """The namespace's UDP drop counters (/proc/net/snmp): datagrams the kernel dropped
    for a full receive buffer, or for no socket, or any input error."""
    with open("/proc/net/snmp") as f:
        rows = [ln.split() for ln in f if ln.startswith("Udp:")]
    head, vals = rows[0][1:], [int(v) for v in rows[1][1:]]
    return {k: v for k, v in zip(head, vals) if k in ("InErrors", "RcvbufErrors", "NoPorts")}


def write_key(path):
    key = os.urandom(32)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    os.write(fd, key)
    os.close(fd)
    return key


def one_run(r, key, keyfile, flood_count, rate, flood_s):
    """One SIL run; with flood_count > 0 the flood, else the same time without it."""
    plant = r.plant("--duration", "0", "--stale", "0.2", mode="realtime")
    ctl = r.controller("--key", keyfile, "--rate", "1000", "--health-period", "0.1", *LOAD_TOLERANT,
                       mode="realtime")
    t_end = time.monotonic() + 5.0
    while time.monotonic() < t_end and not any(m.state_seq >= 0 for _, m in r.telemetry[-5:]):
        time.sleep(0.01)
    # the signed goal, again (a new seq and counter) if a FAULT of a loaded host refused it
    goals = 0
    for _ in range(5):
        goals += 1
        r.publish_goal(GOAL, GOAL_DURATION_S, seq=goals, key=key, counter=int(time.time() * 1e6))
        if r.wait_for("SBMS_TELEMETRY", lambda m: m.mode == 1, 0.5) is not None:
            break
    result = {"goals_sent": goals}
    time.sleep(GOAL_DURATION_S + 0.5)                 # the motion, then HOLD
    # what the host's load did to the motion, from the health message after it
    h = r.health("controller")
    h = r.health("controller", wait_s=1.0, after_seq=h["seq"] if h else None)
    result["motion_events"] = load_events(h["counters"] if h else {"no health": 1})
    pids = {"controller": ctl.p.pid, "plant": plant.p.pid}
    rss = {k: [] for k in pids}
    if flood_count > 0:
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join([str(REPO_ROOT / "tools"), str(rig.GEN_PY)])
        cmd = [sys.executable, "-m", "sbms_tools.flood", "--url", r.url, "--prefix", r.prefix,
               "--channels", ",".join(CHANNELS), "--count", str(flood_count), "--rate", str(rate)]
        fl = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        warm_s = WARM_FRACTION * flood_count * len(CHANNELS) / rate
        t0 = time.monotonic()
        warm = None
        snmp0 = udp_errors()
        cpu0 = {k: cpu_s(p) for k, p in pids.items()}
        stalled = False
        while fl.poll() is None:
            time.sleep(0.05)
            if not stalled and time.monotonic() - t0 >= 0.4 * warm_s:
                # in the warm-up, each node stalled on purpose for STALL_S, longer than the
                # host's own stalls: LCM's subscription queues (malloc per message) then
                # reach their high-water mark here, not after the baseline
                stalled = True
                for p in pids.values():
                    os.kill(p, signal.SIGSTOP)
                    time.sleep(STALL_S)
                    os.kill(p, signal.SIGCONT)
            if warm is None and time.monotonic() - t0 >= warm_s:
                warm = {k: vm_rss_kib(p) for k, p in pids.items()}
            if warm is not None:
                for k, p in pids.items():
                    rss[k].append((round(time.monotonic() - t0, 2), vm_rss_kib(p),
                                   vm_rss_kib(p, "RssAnon"), vm_rss_kib(p, "RssFile")))
        out, err = fl.communicate()
        if fl.returncode != 0:
            raise RuntimeError(f"flood failed ({fl.returncode}): {err}")
        result["flood"] = json.loads(out.strip().splitlines()[-1])
        time.sleep(0.5)                               # the queues drain
        result["udp_errors"] = {k: v - snmp0.get(k, 0) for k, v in udp_errors().items()}
        result["cpu_s"] = {k: cpu_s(p) - cpu0[k] for k, p in pids.items()}
        end = {k: vm_rss_kib(p) for k, p in pids.items()}
        result["rss_kib"] = {k: {"warm": warm[k] if warm else None, "end": end[k],
                                 "max": max([v[1] for v in rss[k]] + [end[k]]),
                                 "samples": rss[k][::max(1, len(rss[k]) // 20)]}
                             for k in pids}
    else:
        cpu0 = {k: cpu_s(p) for k, p in pids.items()}
        time.sleep(NOMINAL_HOLD_S)
        result["cpu_s"] = {k: cpu_s(p) - cpu0[k] for k, p in pids.items()}
        result["hold_s"] = NOMINAL_HOLD_S
    tel = r.telemetry
    last = tel[-1][1]
    result["q_final"] = [last.q_des[j] - last.q_err[j] for j in range(6)]
    ctl.stop()
    time.sleep(0.3)                                   # the last commands arrive
    plant.stop()
    result["controller"] = ctl.report()
    result["plant"] = plant.report()
    r.procs.clear()
    return result


def load_events(counters):
    """What a loaded host alone does to a motion (the flood cannot: its decodable states are
    seq jumps, counted exactly): plant states rejected as time warps (the plant skipped a
    late deadline) or out of order, a re-adopted stream, a FAULT, a motion aborted for
    saturation (stale states while a node stalled), from the controller's counters."""
    keys = ("states_time_warps", "states_out_of_order", "resyncs", "fault_entries", "aborts", "no health")
    return {k: counters.get(k, 0) for k in keys if counters.get(k, 0)}


def case_flood(r, keyfile, count, rate):
    """The nominal run and the flooded run, once each."""
    r.unsubscribe(*CHANNELS)                          # the rig hears telemetry and health only
    key = write_key(keyfile)
    flood_s = count * len(CHANNELS) / rate
    out = {}
    for name, n in (("nominal", 0), ("flooded", count)):
        r.messages["SBMS_TELEMETRY"].clear()
        out[name] = one_run(r, key, keyfile, n, rate, flood_s)
    return out


def _summaries(run):
    c, p = run["controller"], run["plant"]
    assert c["exit_code"] == 0 and c["summary"], c
    assert p["exit_code"] == 0 and p["summary"], p
    return c["summary"], p["summary"]


def check_flood(res, count):
    nom_c, nom_p = _summaries(res["nominal"])
    c, p = _summaries(res["flooded"])
    fl = res["flooded"]["flood"]["channels"]
    st, gl, cm = fl["SBMS_STATE"], fl["SBMS_GOAL"], fl["SBMS_COMMAND"]
    for ch in (st, gl, cm):
        assert ch["undecodable"] + ch["decoded"] + ch["dropped"] == count
    k = c["controller"]
    # every delivered packet counted once, under its reason; bad magic seen by none
    # a shortfall with no kernel drop is LCM's: a subscription queue (1000 messages) full
    # while the node stalled (the largest lateness says how long)
    stall = {"controller_lateness_max_us": c["lateness_us"]["max"], "plant_overruns": p["overruns"],
             "udp_errors": res["flooded"]["udp_errors"]}
    assert c["states_undecodable"] == st["undecodable"], stall
    assert k["states_seq_jumps"] == st["decoded"]
    # every state of the plant that arrived was accepted (the plant also published states
    # before the controller subscribed and after it stopped: those are not received)
    # (the state that completes a resync is counted as a rejection and then as fresh)
    assert c["states_received"] - st["decoded"] == (k["states_fresh"] + k["states_time_warps"]
                                                    + k["states_out_of_order"] + k["states_repeated"]
                                                    - k["resyncs"])
    assert 0 <= p["states_sent"] - k["states_fresh"] <= 2000, (p["states_sent"], k["states_fresh"])
    assert c["goals_undecodable"] == gl["undecodable"], stall
    sent = res["flooded"]["goals_sent"]
    assert c["goals_received"] == sent + gl["decoded"]
    assert c["goal_auth"]["rejected"] == gl["decoded"] and c["goal_auth"]["accepted"] == sent
    assert p["commands_undecodable"] == cm["undecodable"], stall
    # every decoded flood command answers a state the plant never sent (the controller's own
    # commands add the few a loaded host makes late: reported, not bounded)
    assert cm["decoded"] <= p["commands_unknown_state"], (p["commands_unknown_state"], cm)
    assert p["commands_received"] == c["commands_sent"] + cm["decoded"]
    # the kernel dropped nothing (else the equalities above could not hold)
    assert all(v == 0 for v in res["flooded"]["udp_errors"].values()), res["flooded"]["udp_errors"]
    # the controller's state of the stream untouched by the decoded states
    assert k["states_invalid"] == 0 and k["guard_trips"] == 0
    assert k["goals_accepted"] == 1
    # memory
    for node, r in res["flooded"]["rss_kib"].items():
        assert r["warm"] is not None
        assert r["end"] - r["warm"] <= RSS_GROWTH_MAX_KIB, (node, r)
        assert r["max"] - r["warm"] <= RSS_GROWTH_MAX_KIB, (node, r)
    assert c["final_mode"] in ("hold", "fault") and nom_c["final_mode"] in ("hold", "fault"), \
        (c["final_mode"], nom_c["final_mode"])
    # the final state: the nominal run's, and the goal, for motions free of load events
    if res["nominal"]["motion_events"] or res["flooded"]["motion_events"]:
        print("flood: load events, final state not compared:", res["nominal"]["motion_events"],
              res["flooded"]["motion_events"])
        return
    assert c["final_mode"] == nom_c["final_mode"] == "hold"
    qf, qn = res["flooded"]["q_final"], res["nominal"]["q_final"]
    assert max(abs(a - b) for a, b in zip(qf, qn)) <= 1e-3, (qf, qn)
    assert max(abs(a - b) for a, b in zip(qf, GOAL)) <= 1e-3, (qf, GOAL)


def per(summary, plant, what):
    """A load figure per cycle (plant: per step) of a run's summaries, for the report."""
    if what == "stale_steps":
        return round(plant.get("stale_steps", 0) / max(plant.get("steps", 1), 1), 4)
    src = summary.get("controller", {}) if what in ("states_stale", "fault_entries", "resyncs") else summary
    return round(src.get(what, 0) / max(summary.get("cycles", 1), 1), 4)


def report(res):
    f, n = res["flooded"], res["nominal"]
    c, nc = f["controller"]["summary"] or {}, n["controller"]["summary"] or {}
    p, np_ = f["plant"]["summary"] or {}, n["plant"]["summary"] or {}
    pk = f["flood"]["packets"]
    return {"packets": pk, "wall_s": round(f["flood"]["wall_s"], 2),
            "cpu_us_per_packet": {k: round(1e6 * (v / f["flood"]["wall_s"] - n["cpu_s"][k] / n["hold_s"])
                                           * f["flood"]["wall_s"] / pk, 2) for k, v in f["cpu_s"].items()},
            "overruns": {"flooded": c.get("overruns"), "nominal": nc.get("overruns"),
                         "cycles": [c.get("cycles"), nc.get("cycles")]},
            "lateness_us": {"flooded": c.get("lateness_us"), "nominal": nc.get("lateness_us")},
            "per_cycle": {what: {"flooded": per(c, p, what), "nominal": per(nc, np_, what)}
                          for what in ("states_stale", "stale_steps", "fault_entries", "resyncs", "overruns")},
            "commands_applied": {"flooded": (p.get("commands_applied"), c.get("cycles")),
                                 "nominal": (np_.get("commands_applied"), nc.get("cycles"))},
            "load_events": {"flooded": f["motion_events"], "nominal": n["motion_events"]},
            "udp_errors": f["udp_errors"],
            "rate_per_s": round(f["flood"]["rate_per_s"]), "rss_kib": f["rss_kib"],
            "per_channel": {ch: {k: v for k, v in d.items() if k != "kinds"} for ch, d in f["flood"]["channels"].items()}}


@pytest.mark.req("SBMS-NODE-008", "SBMS-NODE-005")
def test_flood_of_malformed_packets_is_counted_and_harmless(tmp_path):
    timeout = 120.0 + 4 * COUNT * len(CHANNELS) / RATE
    res = rig.run_case(__file__, "case_flood", timeout_s=timeout, keyfile=str(tmp_path / "key"),
                       count=COUNT, rate=RATE)
    print("flood:", json.dumps(report(res)))
    out = os.environ.get("SBMS_FLOOD_REPORT")
    if out:
        with open(out, "w") as f:
            json.dump({"report": report(res), "result": res}, f, indent=1, default=str)
    check_flood(res, COUNT)
