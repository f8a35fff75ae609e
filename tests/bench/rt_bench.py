#!/usr/bin/env python3
"""make bench-rt: the controller node's real-time loop against the machine's own limit.

    PYTHONPATH=tools python3 tests/bench/rt_bench.py --bin-dir build/host/bin --out build/bench
        [--seconds 60] [--rounds 1] [--cpu 1] [--spin-us 0,50] [--fifo-prio 80]

Inside a private network namespace of its own (as sil.py: `unshare --net`, loopback up,
multicast routed to it), with the plant (sbms-plant --mode realtime, table1, 1 kHz,
SCHED_FIFO, on the CPUs other than --cpu) publishing states for the whole run, it runs in
turn, for each --spin-us setting and each round:

  probe  sbms-rt-probe: the node's loop without its work (tests/bench/rt_probe.c)
  node   sbms-controller --mode realtime with a goal (the full law every cycle), its
         commands going to the plant

with identical settings: --sched-fifo --fifo-prio P --cpu C --spin-us S, the memory locked,
the stack pre-faulted; --seconds each. Both report their lateness (wake-up - deadline)
with the same estimator (1 % log bins, the node's summary). Rounds alternate which goes
first; short runs alternated many times (make bench-rt: 6 x 10 s) expose both programs
to the same drift of the machine's load. Per setting and program the table gives the
median over rounds of p50, p90, p99, p99.9, and the max, the overruns, skipped deadlines
and cycles over all rounds. For each run it records the machine's load: the 1-minute load average, and from
/proc/stat the busy share of the other CPUs (where the plant and LCM's receive thread
run, beside whatever else the machine runs) and the steal share (time the hypervisor gave
to other guests). The loop CPU's own busy share is in rt.json only: the kernel samples it
at its tick, which a 1 kHz loop aliases (a spinning loop reads as 100 % busy).

Writes OUT/rt.json (every run, the settings, the load, the ratio node p99 / probe p99 per
setting) and OUT/rt.md (the table), and prints the table. Exit status 0 if every run
produced its summary (the ratio is reported, not enforced), 1 otherwise, 2 for bad
arguments or when the namespace cannot be made.
"""

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
sys.path.insert(0, str(REPO / "tools"))

from sbms_tools import sil  # noqa: E402

MODEL = REPO / "models" / "table1.json"
GOAL = sil.PAPER_GOAL


def cpu_stat():
    """{cpu name: (busy jiffies, steal jiffies, total jiffies)} from /proc/stat."""
    out = {}
    with open("/proc/stat") as f:
        for line in f:
            if not line.startswith("cpu"):
                break
            parts = line.split()
            v = [int(x) for x in parts[1:]]
            user, nice, system, idle, iowait, irq, softirq = v[:7]
            steal = v[7] if len(v) > 7 else 0
            out[parts[0]] = (user + nice + system + irq + softirq, steal, sum(v[:8]))
    return out


def load_between(a, b, cpu):
    """Busy and steal shares (percent) of CPU cpu and of all CPUs between two cpu_stat()s."""
    def share(name):
        (b0, s0, t0), (b1, s1, t1) = a[name], b[name]
        dt = max(t1 - t0, 1)
        return {"busy_pct": round(100.0 * (b1 - b0) / dt, 1), "steal_pct": round(100.0 * (s1 - s0) / dt, 1)}
    others = [k for k in a if k.startswith("cpu") and k not in ("cpu", f"cpu{cpu}")]
    out = {"loop_cpu": share(f"cpu{cpu}"), "all_cpus": share("cpu")}
    if others:
        busy = [share(k)["busy_pct"] for k in others]
        out["other_cpus_busy_pct"] = round(sum(busy) / len(busy), 1)
    return out


def loadavg():
    with open("/proc/loadavg") as f:
        return float(f.read().split()[0])


def other_cpus(cpu):
    cpus = sorted(os.sched_getaffinity(0))
    rest = [c for c in cpus if c != cpu]
    return ",".join(str(c) for c in (rest or cpus))


def run_one(kind, argv, seconds, cpu):
    """Runs one program to its end; returns its summary and the load around it."""
    l0, s0 = loadavg(), cpu_stat()
    t0 = time.monotonic()
    p = subprocess.run([str(x) for x in argv], capture_output=True, text=True, timeout=seconds * 3 + 60)
    wall = time.monotonic() - t0
    s1, l1 = cpu_stat(), loadavg()
    summary = None
    for line in reversed(p.stdout.splitlines()):
        if line.startswith("{"):
            try:
                summary = json.loads(line)
                break
            except json.JSONDecodeError:
                pass
    return {"kind": kind, "argv": [str(x) for x in argv], "exit_code": p.returncode, "wall_s": round(wall, 3),
            "summary": summary, "stderr_tail": p.stderr.splitlines()[-5:],
            "load": {"loadavg1_start": l0, "loadavg1_end": l1, **load_between(s0, s1, cpu)}}


def inside(a):
    """In the namespace: the plant throughout, then every (setting, round, program) run."""
    sil.setup_loopback()
    port = random.randint(20000, 32000)
    url = f"udpm://239.255.76.67:{port}?ttl=0&recv_buf_size=4194304"
    prefix = f"RT{port}_"
    bindir = Path(a.bin_dir)
    spins = [float(s) for s in a.spin_us.split(",")]
    total = a.seconds * 2 * a.rounds * len(spins)
    rt = ["--sched-fifo", "--fifo-prio", str(a.fifo_prio), "--cpu", str(a.cpu)]
    plant = subprocess.Popen(["taskset", "-c", other_cpus(a.cpu), str(bindir / "sbms-plant"),
                              "--model", str(MODEL), "--lcm-url", url, "--prefix", prefix,
                              "--mode", "realtime", "--dt", "0.001", "--duration", str(total + 60),
                              "--sched-fifo", "--fifo-prio", str(a.fifo_prio)],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(1.0)
    runs = []
    try:
        for spin in spins:
            for rnd in range(a.rounds):
                probe = ("probe", [bindir / "sbms-rt-probe", "--duration", a.seconds, *rt, "--spin-us", spin])
                node = ("node", [bindir / "sbms-controller", "--model", MODEL, "--lcm-url", url,
                                 "--prefix", prefix, "--mode", "realtime", *rt, "--spin-us", spin,
                                 "--goal", GOAL, "--duration", a.seconds * 0.8, "--exit-after", a.seconds])
                order = (probe, node) if rnd % 2 == 0 else (node, probe)
                for kind, argv in order:
                    r = run_one(kind, argv, a.seconds, a.cpu)
                    r.update({"spin_us": spin, "round": rnd})
                    runs.append(r)
                    print(f"rt-bench: spin {spin:g} us, round {rnd + 1}/{a.rounds}, {kind}: "
                          f"{fmt_late(r['summary'])}", file=sys.stderr, flush=True)
    finally:
        plant.send_signal(signal.SIGINT)
        try:
            out, err = plant.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            plant.kill()
            out, err = plant.communicate()
    plant_summary = None
    for line in reversed(out.splitlines()):
        if line.startswith("{"):
            try:
                plant_summary = json.loads(line)
            except json.JSONDecodeError:
                pass
            break
    states = plant_summary.get("states_sent") if isinstance(plant_summary, dict) else None
    return {"runs": runs, "plant": {"exit_code": plant.returncode, "states_sent": states,
                                    "stderr_tail": err.splitlines()[-5:]}}


def fmt_late(s):
    if not s:
        return "no summary"
    L = s["lateness_us"]
    return f"p50 {L['p50']:.3g} p99 {L['p99']:.3g} max {L['max']:.4g} us, overruns {s.get('overruns')}"


def median(xs):
    xs = sorted(xs)
    n = len(xs)
    return None if n == 0 else (xs[n // 2] if n % 2 else 0.5 * (xs[n // 2 - 1] + xs[n // 2]))


def summarize(res, a):
    """Per setting: each program's runs, the medians over rounds, the p99 ratio."""
    settings = []
    for spin in sorted({r["spin_us"] for r in res["runs"]}):
        row = {"spin_us": spin}
        for kind in ("probe", "node"):
            rs = [r for r in res["runs"] if r["spin_us"] == spin and r["kind"] == kind and r["summary"]]
            L = [r["summary"]["lateness_us"] for r in rs]
            row[kind] = {k: median([x[k] for x in L]) for k in ("p50", "p90", "p99", "p999")}
            row[kind]["max"] = max([x["max"] for x in L], default=None)
            row[kind]["runs"] = len(rs)
            row[kind]["p99_per_run"] = [x["p99"] for x in L]
            # the tail pooled over all runs, exact from the histograms' range counts: the
            # share of cycles at least 20, 50, 100, 500 us late
            pooled, edges = None, None
            for r in rs:
                h = r["summary"]["lateness_hist_us"]
                edges = h["edges_us"]
                pooled = h["counts"] if pooled is None else [a + b for a, b in zip(pooled, h["counts"])]
            total = sum(pooled) if pooled else 0
            row[kind]["late_share_pct"] = {
                str(int(e)): (round(100.0 * sum(pooled[i + 1:]) / total, 3) if total else None)
                for i, e in enumerate(edges or []) if e in (20.0, 50.0, 100.0, 500.0)}
            row[kind]["overruns"] = sum(r["summary"].get("overruns", 0) for r in rs)
            row[kind]["cycles_skipped"] = sum(r["summary"].get("cycles_skipped", 0) for r in rs)
            row[kind]["cycles"] = sum(r["summary"].get("cycles", 0) for r in rs)
            row[kind]["seconds"] = round(sum(r["wall_s"] for r in rs), 1)
            row[kind]["loadavg1"] = median([r["load"]["loadavg1_start"] for r in rs])
            row[kind]["other_cpus_busy_pct"] = median([r["load"].get("other_cpus_busy_pct", 0.0) for r in rs])
            row[kind]["steal_pct"] = median([r["load"]["all_cpus"]["steal_pct"] for r in rs])
            if kind == "node" and rs:
                row[kind]["compute_us_p99"] = median([r["summary"]["compute_us"]["p99"] for r in rs])
                row[kind]["mlock"] = rs[0]["summary"].get("mlock")
                row[kind]["sched"] = rs[0]["summary"].get("sched")
        p, n = row["probe"]["p99"], row["node"]["p99"]
        row["p99_ratio"] = round(n / p, 3) if p and n is not None else None
        settings.append(row)
    return settings


def table(settings, a):
    lines = ["| --spin-us | loop | p50 us | p90 us | p99 us | p99.9 us | max us | >= 50 us late | >= 100 us late"
             " | overruns | skipped | cycles | load avg | other CPU busy % | node p99 / bare p99 |",
             "| ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for row in settings:
        for kind, label in (("probe", "bare (sbms-rt-probe)"), ("node", "node (sbms-controller)")):
            r = row[kind]

            def f(x):
                return "-" if x is None else f"{x:.3g}"
            ls = r.get("late_share_pct", {})

            def pct(k):
                return "-" if ls.get(k) is None else f"{ls[k]:.2f} %"
            lines.append(f"| {row['spin_us']:g} | {label} | {f(r['p50'])} | {f(r['p90'])} | {f(r['p99'])} |"
                         f" {f(r['p999'])} | {f(r['max'])} | {pct('50')} | {pct('100')} | {r['overruns']} |"
                         f" {r['cycles_skipped']} | {r['cycles']} | {f(r['loadavg1'])} | {f(r['other_cpus_busy_pct'])} |"
                         f" {(f(row['p99_ratio']) if kind == 'node' else '')} |")
    return "\n".join(lines)


def parse(argv):
    ap = argparse.ArgumentParser(prog="rt_bench.py", description=__doc__.split("\n")[0])
    ap.add_argument("--bin-dir", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--cpu", type=int, default=1)
    ap.add_argument("--spin-us", default="0,50")
    ap.add_argument("--fifo-prio", type=int, default=80)
    ap.add_argument("--inside", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--resummarize", metavar="RT_JSON", help="only rebuild the comparison and table of a run")
    a = ap.parse_args(argv)
    if a.seconds <= 0 or a.rounds < 1:
        ap.error("--seconds must be > 0 and --rounds >= 1")
    try:
        spins = [float(s) for s in a.spin_us.split(",")]
    except ValueError:
        ap.error(f"--spin-us: '{a.spin_us}' is not a comma list of numbers")
    if any(s < 0 or s >= 1000 for s in spins):
        ap.error("--spin-us: each setting must be in [0, 1000) us")
    if a.cpu not in os.sched_getaffinity(0):
        ap.error(f"--cpu: '{a.cpu}' is not a CPU this process may run on ({sorted(os.sched_getaffinity(0))})")
    return a


def main(argv):
    a = parse(argv)
    if a.resummarize:
        doc = json.loads(Path(a.resummarize).read_text())
        doc["comparison"] = summarize({"runs": doc["runs"]}, a)
        Path(a.resummarize).write_text(json.dumps(doc, indent=1) + "\n")
        md = table(doc["comparison"], a)
        Path(a.resummarize).with_suffix(".md").write_text(md + "\n")
        print(md)
        return 0
    if a.inside:
        print(json.dumps(inside(a)))
        return 0
    try:
        prefix = sil.unshare_prefix()
    except sil.NamespaceError as exc:
        print(f"rt_bench.py: {exc}", file=sys.stderr)
        return 2
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO / "tools")] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    spins = a.spin_us.split(",")
    print(f"rt-bench: {len(spins)} setting(s) x {a.rounds} round(s) x 2 programs x {a.seconds:g} s"
          f" (~{len(spins) * a.rounds * 2 * a.seconds / 60:.1f} min), loop on CPU {a.cpu}", file=sys.stderr)
    t_start = time.time()
    p = subprocess.run(prefix + [sys.executable, __file__, "--inside", *argv], stdout=subprocess.PIPE, text=True, env=env)
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("{")]
    if p.returncode != 0 or not lines:
        print(f"rt_bench.py: the run in the namespace failed (exit {p.returncode})", file=sys.stderr)
        return 1
    res = json.loads(lines[-1])
    settings = summarize(res, a)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    doc = {"what": "lateness of a 1 kHz loop (wake-up - deadline, us): the controller node against a bare"
                   " clock_nanosleep loop with the same settings",
           "date_utc": time.strftime("%Y-%m-%d %H:%M", time.gmtime(t_start)),
           "machine": {"cpus": os.cpu_count(), "uname": " ".join(os.uname())},
           "settings": {"seconds": a.seconds, "rounds": a.rounds, "cpu": a.cpu, "fifo_prio": a.fifo_prio,
                        "spin_us": [float(s) for s in spins], "rate_hz": 1000, "model": "models/table1.json"},
           "comparison": settings, "runs": res["runs"], "plant": res["plant"]}
    (out / "rt.json").write_text(json.dumps(doc, indent=1) + "\n")
    md = table(settings, a)
    (out / "rt.md").write_text(md + "\n")
    print(md)
    print(f"rt-bench: {out / 'rt.json'}, {out / 'rt.md'}")
    ok = all(r["summary"] is not None and r["exit_code"] == 0 for r in res["runs"])
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
