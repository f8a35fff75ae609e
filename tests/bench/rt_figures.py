#!/usr/bin/env python3
"""make bench-rt, second part: the wall-clock figures of the real-time tests, measured and
printed, never asserted (make test asserts only what the host's load cannot change: work
counted per cycle, the controller's own clock, message counts and order; docs/requirements.md,
SBMS-QA-008).

    PYTHONPATH=tools python3 tests/bench/rt_figures.py --out build/bench [--rounds 3]

Each round runs, each in a private network namespace of its own (rig.run_case, sil.run),
the same cases as the tests:

  ee-goal    tools/tests/test_rt_goal_planning.py, case_ee_goal_at_1khz: an end-effector
             goal taken at 1 kHz; the node's compute time per cycle (p99, max) and its
             lateness (max) and overruns, with the goal's prediction spread over cycles
  watchdog   tools/tests/test_safety_watchdog_realtime.py, case_states_stop: the states
             stop; the time until the test process hears FAULT (its stale limit
             is --stale-cycles 20) and NO_STATE (50 ms)
  stall      tools/tests/test_faults_udp.py's relay stall (0.2 s, python -m sbms_tools.sil
             --mode realtime --faults): the states the plant published in the stall (200
             at 1 kHz on an unloaded host) and the time from the last state before the
             stall to the first FAULT in the log (3 to 5 ms on an unloaded host)

Writes OUT/rt_figures.json (every round) and OUT/rt_figures.md (median and worst over the
rounds) and prints the table, with the 1-minute load average of each round. Exit status 0
when every case ran (whatever the figures), 1 otherwise.
"""

import argparse
import json
import os
import statistics
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))

from sbms_tools import rig, sil  # noqa: E402

TESTS = ROOT / "tools" / "tests"
FAULT = 3


def ee_goal():
    res = rig.run_case(TESTS / "test_rt_goal_planning.py", "case_ee_goal_at_1khz")
    s = res["summary"]
    return {"compute_p99_us": s["compute_us"]["p99"], "compute_max_us": s["compute_us"]["max"],
            "lateness_max_us": s["lateness_us"]["max"], "overruns": s["overruns"],
            "plan_steps_cycle_max": s.get("plan_steps_cycle_max"), "goal": s["goal"]["status"]}


def watchdog():
    res = rig.run_case(TESTS / "test_safety_watchdog_realtime.py", "case_states_stop")
    after = res["after"]
    fault = next((dt for dt, mode, faults, tau in after if mode == FAULT), None)
    no_state = next((dt for dt, mode, faults, tau in after if faults & 0x0010), None)
    return {"fault_heard_ms": None if fault is None else round(fault * 1e3, 2),
            "no_state_heard_ms": None if no_state is None else round(no_state * 1e3, 2),
            "tracking_before": res["tracking_before"]}


def stall():
    import numpy as np
    from sbms_tools.lcmlog import read_log
    with tempfile.TemporaryDirectory() as tmp:
        faults = Path(tmp) / "stall.json"
        faults.write_text(json.dumps({"seed": 12, "transport": {"state": {"stalls": [[1.2, 1.4]],
                                                                          "stall_mode": "drop"}}}))
        argv = ["--name", "stall", "--mode", "realtime", "--duration", "2.0", "--traj-duration", "1.6",
                "--goal", "0.1,0.05,0.05,0.2,0.15,0.1", "--faults", str(faults), "--sched-fifo",
                "--no-plots", "--quiet", "--runs-dir", tmp, "--bin-dir", str(rig.BIN_DIR)]
        status, run_dir, summary = sil.run(argv)
        log = read_log(run_dir / "stall.lcmlog", gen_py=rig.GEN_PY)
    seq = log.state["seq"].astype(np.int64)
    k = int(np.argmax(np.diff(seq)))
    t_state = log.log_timestamps["SBMS_STATE"].astype(np.float64) * 1e-6
    t_cmd = log.log_timestamps["SBMS_COMMAND"].astype(np.float64) * 1e-6
    mode = log.command["mode"].astype(int)
    after = np.nonzero((t_cmd > t_state[k]) & (mode == FAULT))[0]
    return {"gap_states": int(seq[k + 1] - seq[k] - 1),
            "fault_after_last_state_ms": None if not after.size else round(float(t_cmd[after[0]] - t_state[k]) * 1e3, 2),
            "status": status}


CASES = {"ee-goal": ee_goal, "watchdog": watchdog, "stall": stall}


def table(rounds):
    lines = ["| case | figure | median | worst |", "| --- | --- | --- | --- |"]
    for case in CASES:
        runs = [r[case] for r in rounds if isinstance(r.get(case), dict)]
        keys = [k for k, v in (runs[0].items() if runs else []) if isinstance(v, (int, float))]
        for k in keys:
            vals = [r[k] for r in runs if isinstance(r.get(k), (int, float))]
            if not vals:
                continue
            # the worst: the largest, except for the stall's gap (fewer states is worse)
            worst = min(vals) if k == "gap_states" else max(vals)
            lines.append(f"| {case} | {k} | {statistics.median(vals):.4g} | {worst:.4g} |")
    loads = [r["load_1min"] for r in rounds]
    lines.append("")
    lines.append(f"{len(rounds)} rounds; load average (1 min) per round: {', '.join(f'{x:.2f}' for x in loads)}")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="build/bench")
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args(argv)
    ok, why = sil.namespace_available()
    if not ok:
        print(f"rt_figures: no network namespace: {why}", file=sys.stderr)
        return 1
    rounds, failed = [], 0
    for i in range(args.rounds):
        row = {"load_1min": os.getloadavg()[0]}
        for name, fn in CASES.items():
            try:
                row[name] = fn()
            except Exception as e:              # noqa: BLE001 - recorded, the others go on
                row[name] = {"error": str(e)[-500:]}
                failed += 1
        rounds.append(row)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "rt_figures.json").write_text(json.dumps(rounds, indent=1))
    md = table(rounds)
    (out / "rt_figures.md").write_text(md + "\n")
    print(md)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
