"""Reconciliation of a SIL run: every message any process sent, accounted for per channel.

    python -m sbms_tools.reconcile RUN_DIR [--gen-py DIR] [--json]

Sources, each from a different process (so that no count is checked against itself):
  - the senders' counters: the JSON summaries in RUN_DIR/processes.json (plant
    states_sent and health_sent; controller commands_sent, telemetry_sent, health_sent),
    cross-checked against the last (final) health message each node published;
  - the receivers' counters: controller states_received + states_undecodable (arrived)
    and states_lost (gaps it saw in the seq); plant commands_received +
    commands_undecodable (it counts no gaps);
  - the log file itself (RUN_DIR/*.lcmlog, read here, event by event): what the logger
    received, and the logger's own summary (sbms-lcm-log's per-channel seq "missing");
  - a fault injector, when processes.json (or sbms-sil's JSON) has one:
    {"injector": {"<channel>": {"sent", "delivered", "dropped", "duplicated", "corrupted"}}}
    (the channel by its full name or its kind), taken to sit in front of every receiver
    of that channel (its drops and duplicates reach the logger too).

For each channel and each receiver R:

    unaccounted_R = sent + duplicated - arrived_R - max(dropped, gaps_R)

(gaps_R: the messages R saw missing from the seq; an injector's drops show there too, so
the larger of the two explains the missing ones). A realtime controller commands before
the plant runs: for the plant, commands answering no state (state_seq < 0) are left out on
both sides (controller commands_no_state, plant commands_no_state); the logger sees all. Any receiver with unaccounted != 0 (more
missing than anyone counted, or more arrived than were sent) is listed; exit status 1.
Channels: SBMS_STATE (plant -> controller, logger), SBMS_COMMAND (controller -> plant,
logger), SBMS_TELEMETRY (controller -> logger), SBMS_HEALTH (both nodes -> logger; not
seq-tracked by the logger, since two nodes share it), SBMS_GOAL (only when a sender count
exists: an injector's). An in-process run (sbms-sil) has no separate logger: its log is
written by the runner, which is then the only receiver checked against the nodes.

A run with a fault relay (sil --faults: processes.json has "plant_side_logger") has two
LCM ports: the plant and a plant-side logger on one, the controller and the main logger on
the other, sbms-fault-relay between them (states one way, commands the other). There the
injector sits only in front of the receivers across it: STATE reaches the plant-side
logger unrelayed and the controller and main logger through the relay; COMMAND reaches
the main logger unrelayed and the plant and plant-side logger through it; TELEMETRY and
GOAL stay on the controller's port; HEALTH is balanced per node, each on its own port's
log. The plant hears commands only while it runs, so its count is compared with the
plant-side log's commands between its first and last state (within 3 messages at the two
edges, where a delivery and the plant's start or end race).

Exit status: 0 all accounted; 1 something unaccounted (listed); 2 bad input.
"""

import argparse
import json
import sys
from pathlib import Path

from .lcmlog import count_channels

KINDS = ("SBMS_STATE", "SBMS_COMMAND", "SBMS_TELEMETRY", "SBMS_HEALTH", "SBMS_GOAL")

NODE_NAMES = {"plant": "sbms-plant", "controller": "sbms-controller"}


class InputError(Exception):
    """A run directory that cannot be reconciled (missing files)."""


def _summary(procs, name):
    return ((procs.get(name) or {}).get("summary")) or {}


def _injector(procs):
    """The injector's per-channel counts, wherever a runner put them (or {})."""
    for where in (procs, _summary(procs, "inproc"), (procs.get("injector") or {}).get("summary") or {}):
        inj = where.get("injector") if isinstance(where, dict) else None
        if isinstance(inj, dict) and "summary" not in inj:
            return inj
    return {}


def _injected(inj, prefix, kind):
    """An injector's counts for one channel (by full name or by kind), zeros if none."""
    c = inj.get(prefix + kind) or inj.get(kind) or {}
    return {k: int(c.get(k, 0) or 0) for k in ("sent", "delivered", "dropped", "duplicated", "corrupted",
                                               "delayed", "reordered")}


def _goal_senders(procs, inj, prefix):
    """Who sent goals and how many: sbms-goal (one goal per run of it, sil.py's "goal"
    entry) and an injector's own goals; (who, None) when neither is there."""
    who, sent = [], 0
    goal = procs.get("goal")
    if isinstance(goal, dict) and goal.get("exit_code") == 0:
        who.append("sbms-goal")
        sent += 1
    injected = _injected(inj, prefix, "SBMS_GOAL")["sent"]
    if injected:
        who.append("injector")
        sent += injected
    return ("+".join(who) or "none", sent if who else None)


def _commands_while_plant_ran(side_log, prefix, gen_py):
    """Commands in the plant-side log between the plant's first and last state, in the
    log's order (the logger hears the plant's port as the plant does), leaving out those
    answering no state (state_seq < 0: sent before the controller had a state, before or
    after the plant's first state depending on the host's timing; the plant counts them
    apart, commands_no_state). A command that does not decode is counted."""
    import lcm
    from .lcmlog import import_types
    types = import_types(gen_py)
    events = []                     # "S" for a state, "C" for a command that counts
    log = lcm.EventLog(str(side_log), "r")
    try:
        for ev in log:
            if ev.channel == prefix + "SBMS_STATE":
                events.append("S")
            elif ev.channel == prefix + "SBMS_COMMAND":
                try:
                    no_state = types["SBMS_COMMAND"].decode(ev.data).state_seq < 0
                except Exception:                 # noqa: BLE001 - undecodable: the plant counts it too
                    no_state = False
                if not no_state:
                    events.append("C")
    finally:
        log.close()
    if "S" not in events:
        return 0
    first, last = events.index("S"), len(events) - 1 - events[::-1].index("S")
    return events[first:last].count("C")


def _reconcile_relay(run_dir, procs, logs, gen_py):
    """The two-port topology of a run with sbms-fault-relay (module docstring)."""
    main_log = next(p for p in logs if not p.name.endswith(".plant-side.lcmlog"))
    side_log = next((p for p in logs if p.name.endswith(".plant-side.lcmlog")), None)
    if side_log is None:
        raise InputError(f"{run_dir}: a relayed run without its plant-side log")
    prefix, main_counts, main_health = count_channels(main_log, gen_py=gen_py)
    _, side_counts, side_health = count_channels(side_log, prefix=prefix, gen_py=gen_py)
    plant, ctl = _summary(procs, "plant"), _summary(procs, "controller")
    seq_main = _summary(procs, "logger").get("seq") or {}
    seq_side = _summary(procs, "plant_side_logger").get("seq") or {}
    inj = _injector(procs)

    def gaps(seq, kind):
        return int((seq.get(prefix + kind) or {}).get("missing", 0) or 0)

    problems, channels, total = [], {}, 0
    # a node killed on purpose (process faults) takes its counters with it: what it sent or
    # received is not balanced (said so per channel); everything else still is
    killed = {e["target"] for e in ((procs.get("process_faults") or {}).get("events") or [])
              if e.get("event") == "kill"}

    def balance(kind, who, sent, receivers):
        nonlocal total
        entry = {"sender": who, "sent": int(sent), "receivers": {}}
        if who in killed:
            entry["skipped"] = f"{who} was killed: its count of what it sent died with it"
            channels[kind] = entry
            return
        for name, (arrived, lost_seen, relayed) in receivers.items():
            if name in killed:
                entry["receivers"][name] = {"skipped": f"{name} was killed"}
                continue
            c = _injected(inj, prefix, kind) if relayed else _injected({}, prefix, kind)
            lost = int(lost_seen)
            if relayed and (c["delayed"] or c["reordered"] or c["corrupted"]):
                # behind a relay that delays, reorders or corrupts, a receiver's seq gaps are
                # not losses: a message overtaken (jitter, reordering) is a gap when skipped
                # and arrives later, a flipped seq bit a jump; there they explain at most
                # the messages that did not arrive
                missing = int(sent) + c["duplicated"] - c["dropped"] - int(arrived)
                lost = c["dropped"] + min(max(lost - c["dropped"], 0), max(missing, 0))
            unacc = int(sent) + c["duplicated"] - int(arrived) - max(c["dropped"], lost)
            entry["receivers"][name] = {"arrived": int(arrived), "lost_seen": int(lost_seen), "relayed": relayed,
                                        "unaccounted": unacc, "compared_sent": int(sent)}
            if unacc != 0:
                total += abs(unacc)
                problems.append(f"{prefix}{kind}: {who} sent {sent}, {name} got {arrived}"
                                f"{' through the relay' if relayed else ''}: {unacc:+d} unaccounted")
        entry["injector"] = _injected(inj, prefix, kind)
        channels[kind] = entry

    balance("SBMS_STATE", "plant", plant.get("states_sent", 0), {
        "plant-side logger": (side_counts["SBMS_STATE"], gaps(seq_side, "SBMS_STATE"), False),
        "controller": (ctl.get("states_received", 0) + ctl.get("states_undecodable", 0), ctl.get("states_lost", 0), True),
        "logger": (main_counts["SBMS_STATE"], gaps(seq_main, "SBMS_STATE"), True)})
    balance("SBMS_COMMAND", "controller", ctl.get("commands_sent", 0), {
        "logger": (main_counts["SBMS_COMMAND"], gaps(seq_main, "SBMS_COMMAND"), False),
        "plant-side logger": (side_counts["SBMS_COMMAND"], gaps(seq_side, "SBMS_COMMAND"), True)})
    balance("SBMS_TELEMETRY", "controller", ctl.get("telemetry_sent", 0), {
        "logger": (main_counts["SBMS_TELEMETRY"], gaps(seq_main, "SBMS_TELEMETRY"), False)})
    goal = _goal_senders(procs, inj, prefix)
    if goal[1] is not None:
        balance("SBMS_GOAL", goal[0], goal[1], {
            "controller": (ctl.get("goals_received", 0) + ctl.get("goals_undecodable", 0), 0, False),
            "logger": (main_counts["SBMS_GOAL"], 0, False)})
    # health: each node's on its own port's log
    for key, node, hlog in (("plant", "sbms-plant", side_health), ("controller", "sbms-controller", main_health)):
        if key in killed:
            continue
        sent = _summary(procs, key).get("health_sent")
        got = len(hlog.get(node, []))
        if sent is not None and int(sent) != got:
            total += abs(int(sent) - got)
            problems.append(f"{prefix}SBMS_HEALTH: {node} sent {sent}, its port's log has {got}")
    # the plant: the commands the relay delivered while it ran
    while_alive = _commands_while_plant_ran(side_log, prefix, gen_py)
    got = (int(plant.get("commands_received", 0)) + int(plant.get("commands_undecodable", 0))
           - int(plant.get("commands_after_end", 0)) - int(plant.get("commands_no_state", 0)))
    if killed & {"plant", "controller"}:
        channels["SBMS_COMMAND"]["receivers"]["plant"] = {"skipped": "a node was killed"}
    else:
        channels["SBMS_COMMAND"]["receivers"]["plant"] = {"arrived": got, "delivered_while_running": while_alive,
                                                          "relayed": True, "unaccounted": got - while_alive}
    if not killed & {"plant", "controller"} and abs(got - while_alive) > 3:
        total += abs(got - while_alive)
        problems.append(f"{prefix}SBMS_COMMAND: the relay delivered {while_alive} while the plant ran, "
                        f"it got {got}: {got - while_alive:+d} unaccounted")
    health = {**{n: hs for n, hs in side_health.items() if n == "sbms-plant"},
              **{n: hs for n, hs in main_health.items() if n == "sbms-controller"}}
    mismatches = _health_against_summaries(procs, {n: {"messages": len(hs), "last": hs[-1]} for n, hs in health.items()},
                                           problems, skip=killed)
    return {"prefix": prefix, "topology": "relay", "channels": channels, "killed": sorted(killed),
            "log_counts": {"main": main_counts, "plant_side": side_counts},
            "unaccounted": total, "health_mismatches": mismatches, "problems": problems,
            "ok": total == 0 and mismatches == 0}


def _health_against_summaries(procs, health, problems, skip=()):
    """The final health of each node against its summary (the same counters, two routes)."""
    mismatches = 0
    for key, node in NODE_NAMES.items():
        if key in skip:
            continue
        summ = dict(_summary(procs, key))
        if isinstance(summ.get("controller"), dict):
            summ.update(summ["controller"])      # the controller object's own counters
        h = health.get(node)
        if not summ:
            continue
        if h is None or not h["last"]["final"]:
            problems.append(f"{node}: no final health message in the log")
            mismatches += 1
            continue
        for name, value in h["last"]["counters"].items():
            sv = summ.get(name)
            if name == "torque_saturated_steps" or isinstance(sv, (int, float)) and not isinstance(sv, bool):
                if sv is not None and int(sv) != value:
                    problems.append(f"{node}: final health {name} = {value}, summary {sv}")
                    mismatches += 1
    return mismatches


def reconcile(run_dir, gen_py=None):
    """The reconciliation of one run directory as a dict (see the module docstring)."""
    run_dir = Path(run_dir)
    pj = run_dir / "processes.json"
    logs = sorted(run_dir.glob("*.lcmlog"))
    if not pj.exists():
        raise InputError(f"{run_dir}: no processes.json")
    if not logs:
        raise InputError(f"{run_dir}: no *.lcmlog")
    with open(pj) as f:
        procs = json.load(f)
    if procs.get("plant_side_logger"):
        return _reconcile_relay(run_dir, procs, logs, gen_py)
    prefix, log_counts, health_log = count_channels(logs[0], gen_py=gen_py)
    health = {node: {"messages": len(hs), "last": hs[-1]} for node, hs in health_log.items()}
    plant, ctl = _summary(procs, "plant"), _summary(procs, "controller")
    logger = _summary(procs, "logger")
    inproc = procs.get("mode") == "inproc"
    inj = _injector(procs)
    seq = logger.get("seq") or {}
    problems = []

    def logger_gaps(kind):
        return int((seq.get(prefix + kind) or {}).get("missing", 0) or 0)

    log_name = "log (sbms-sil)" if inproc else "logger"
    senders = {
        "SBMS_STATE": ("plant", plant.get("states_sent")),
        "SBMS_COMMAND": ("controller", ctl.get("commands_sent")),
        "SBMS_TELEMETRY": ("controller", ctl.get("telemetry_sent")),
        "SBMS_HEALTH": ("plant+controller", None if plant.get("health_sent") is None or ctl.get("health_sent") is None
                        else plant["health_sent"] + ctl["health_sent"]),
        "SBMS_GOAL": _goal_senders(procs, inj, prefix),
    }
    receivers = {
        "SBMS_STATE": {"controller": (ctl.get("states_received", 0) + ctl.get("states_undecodable", 0),
                                      ctl.get("states_lost", 0))},
        "SBMS_COMMAND": {"plant": (plant.get("commands_received", 0) + plant.get("commands_undecodable", 0), 0)},
        "SBMS_TELEMETRY": {},
        "SBMS_HEALTH": {},
        "SBMS_GOAL": {"controller": (ctl.get("goals_received", 0) + ctl.get("goals_undecodable", 0), 0)},
    }
    channels = {}
    total = 0
    for kind in KINDS:
        who, sent = senders[kind]
        if sent is None:
            if kind != "SBMS_GOAL" or log_counts[kind]:
                channels[kind] = {"sender": who, "sent": None, "logged": log_counts[kind],
                                  "note": "no sender count"}
                if kind != "SBMS_GOAL":
                    problems.append(f"{kind}: no sender count ({who} summary missing)")
            continue
        c = _injected(inj, prefix, kind)
        rx = dict(receivers[kind])
        rx[log_name] = (log_counts[kind], 0 if kind == "SBMS_HEALTH" else logger_gaps(kind))
        entry = {"sender": who, "sent": int(sent), "injector": c if any(c.values()) else None, "receivers": {}}
        for name, (arrived, gaps) in rx.items():
            sent_r = int(sent)
            if kind == "SBMS_COMMAND" and name == "plant":
                # a realtime controller commands before the plant runs: commands answering no
                # state (state_seq < 0) are compared only with the logger; the plant's own count
                # of such commands (it may hear some) is taken out of what it got
                sent_r -= int(ctl.get("commands_no_state", 0))
                arrived = int(arrived) - int(plant.get("commands_no_state", 0))
            unacc = sent_r + c["duplicated"] - int(arrived) - max(c["dropped"], int(gaps))
            entry["receivers"][name] = {"arrived": int(arrived), "lost_seen": int(gaps), "unaccounted": unacc,
                                        "compared_sent": sent_r}
            if unacc != 0:
                total += abs(unacc)
                problems.append(f"{prefix}{kind}: {who} sent {sent}, {name} got {arrived} "
                                f"(+{c['duplicated']} duplicated, {max(c['dropped'], int(gaps))} counted lost; compared: {sent_r}): "
                                f"{unacc:+d} unaccounted")
        channels[kind] = entry

    mismatches = _health_against_summaries(procs, health, problems)
    return {"prefix": prefix, "channels": channels, "health": {k: v["last"] | {"messages": v["messages"]}
                                                               for k, v in health.items()},
            "log_counts": log_counts,
            "unaccounted": total, "health_mismatches": mismatches, "problems": problems,
            "ok": total == 0 and mismatches == 0}


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m sbms_tools.reconcile", description=__doc__.split("\n")[0])
    ap.add_argument("run_dir")
    ap.add_argument("--gen-py", default=None, help="the lcm-gen Python types (default build/host/gen/py)")
    ap.add_argument("--json", action="store_true", help="print the whole result as JSON")
    a = ap.parse_args(argv)
    try:
        r = reconcile(a.run_dir, a.gen_py)
    except (InputError, OSError, ValueError, ImportError) as exc:
        print(f"reconcile: {exc}", file=sys.stderr)
        return 2
    if a.json:
        print(json.dumps(r, indent=2))
    else:
        for kind, e in r["channels"].items():
            rx = ", ".join(f"{n} {v['arrived']} (lost {v['lost_seen']}, unaccounted {v['unaccounted']})"
                           for n, v in (e.get("receivers") or {}).items())
            print(f"{kind}: sent {e['sent']} by {e['sender']}; {rx}")
        print(f"unaccounted: {r['unaccounted']}, health mismatches: {r['health_mismatches']}")
    for p in r["problems"]:
        print(f"reconcile: {p}", file=sys.stderr)
    return 0 if r["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
