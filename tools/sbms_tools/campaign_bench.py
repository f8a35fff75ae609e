"""Throughput of campaigns: runs/s of one in-process run after another against a LocalCluster.

  python -m sbms_tools.campaign_bench SPEC [--serial M] [--runs N] [--workers W] [--rounds R]
                                          [--noop K] [--out FILE]

In R rounds, side by side: M runs of SPEC one after another in this process (the runs/s of
a single in-process run, the ideal being that × W), then a campaign of N runs on a
W-worker LocalCluster (its runs/s from the cluster being up to the last result, i.e.
without the cluster's start-up), and K empty tasks on that cluster (the scheduler's cost
per task, the limit of the throughput when the runs cost nothing). Efficiency = cluster
runs/s / (serial runs/s × W); the medians over the rounds and the load average go into
FILE (JSON) and on stdout. Then W threads each running M runs one after another without
Dask: the rate the machine gives W concurrent runs at that moment, and cluster / that is
the engine's own efficiency. On a shared machine the wall-clock figures depend on the others'
load, so the CPU time per run is measured too (getrusage of the waited-for children: the
serial runs' sbms-sil processes plus this driver; the whole campaign, driver, workers and
their sbms-sil processes, less the CPU of a 2-run campaign, its start-up):
cpu_efficiency = serial CPU per run / cluster CPU per run, the efficiency the cluster
would reach on idle cores.
"""

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from . import campaign_run
from .campaign_spec import load_file, sbms_bin_hint, task_of, validate


def _cpu_children():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _cpu_self():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def serial_rate(camp, m, offset):
    """(runs/s, CPU s per run: the sbms-sil processes and this driver's share)."""
    sil = campaign_run.find_sil(sbms_bin_hint(camp))
    c0, s0 = _cpu_children(), _cpu_self()
    t0 = time.monotonic()
    for i in range(offset, offset + m):
        campaign_run.run_one(task_of(camp, i), sil, camp["timeout_s"])
    wall = time.monotonic() - t0
    return m / wall, (_cpu_children() - c0 + _cpu_self() - s0) / m


def plain_parallel_rate(camp, m, workers, offset):
    """runs/s of `workers` threads each running m runs one after another (no Dask): what
    the machine gives W concurrent runs right now (the engine's fair reference on a
    loaded machine)."""
    import threading
    sil = campaign_run.find_sil(sbms_bin_hint(camp))
    tasks = [[task_of(camp, offset + w * m + i) for i in range(m)] for w in range(workers)]

    def loop(ts):
        for t in ts:
            campaign_run.run_one(t, sil, camp["timeout_s"])

    th = [threading.Thread(target=loop, args=(ts,)) for ts in tasks]
    t0 = time.monotonic()
    for t in th:
        t.start()
    for t in th:
        t.join()
    return workers * m / (time.monotonic() - t0)


def cluster_rate(spec, n, workers):
    """The campaign's engine figures, with "cpu_s": the CPU time of the whole campaign
    (driver, workers, their sbms-sil processes: all are waited for)."""
    d = Path(tempfile.mkdtemp(prefix="sbms-bench-"))
    c0 = _cpu_children()
    try:
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join([str(Path(__file__).resolve().parents[1])]
                                            + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
        r = subprocess.run([sys.executable, "-m", "sbms_tools.campaign", str(spec), "--runs", str(n),
                            "--workers", str(workers), "--out", str(d / "out"), "--stats", str(d / "stats.json"),
                            "--quiet", "--no-report"], env=env, capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(r.stderr)
        st = json.loads((d / "stats.json").read_text())
        st["cpu_s"] = _cpu_children() - c0
        return st
    finally:
        shutil.rmtree(d, ignore_errors=True)


def noop_overhead(workers, k):
    """Seconds per empty task on a fresh LocalCluster (k tasks submitted at once)."""
    from .campaign import dask_env
    dask_env()
    import distributed
    with distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                  dashboard_address=None, host="127.0.0.1", silence_logs=40) as cl, \
            distributed.Client(cl) as c:
        c.gather(c.map(campaign_run.noop, range(4 * workers), pure=False))  # warm up
        t0 = time.monotonic()
        c.gather(c.map(campaign_run.noop, range(k), pure=False))
        return (time.monotonic() - t0) / k


def main(argv=None):
    ap = argparse.ArgumentParser(prog="campaign_bench")
    ap.add_argument("spec")
    ap.add_argument("--serial", type=int, default=40)
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--noop", type=int, default=500)
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    camp = validate(load_file(args.spec), base_dir=Path(args.spec).resolve().parent,
                    runs_override=max(args.runs, 10000 + (args.rounds + 1) * args.serial * args.workers))
    rounds = []
    fixed = cluster_rate(args.spec, 2, args.workers)["cpu_s"]   # start-up: the first run + 1 on the cluster
    for k in range(args.rounds):
        load0 = os.getloadavg()[0]
        s, s_cpu = serial_rate(camp, args.serial, offset=k * args.serial)
        st = cluster_rate(args.spec, args.runs, args.workers)
        par = plain_parallel_rate(camp, args.serial, args.workers, offset=10000 + k * args.serial * args.workers)
        c_cpu = (st["cpu_s"] - fixed) / (args.runs - 2)
        rounds.append({"serial_runs_per_s": s, "cluster_runs_per_s": st["runs_per_s"],
                       "plain_parallel_runs_per_s": par, "efficiency_vs_plain": st["runs_per_s"] / par,
                       "efficiency": st["runs_per_s"] / (s * args.workers), "batch_size": st["batch_size"],
                       "serial_cpu_per_run_s": s_cpu, "cluster_cpu_per_run_s": c_cpu,
                       "cpu_efficiency": s_cpu / c_cpu, "startup_cpu_s": fixed,
                       "overhead_per_task_s": st["overhead_per_task_s"], "load_before": load0,
                       "load_after": os.getloadavg()[0]})
        print(json.dumps(rounds[-1]), file=sys.stderr)
    noop = noop_overhead(args.workers, args.noop)
    med = lambda key: statistics.median(r[key] for r in rounds)  # noqa: E731
    res = {"workers": args.workers, "serial_runs": args.serial, "cluster_runs": args.runs, "rounds": rounds,
           "median": {k: med(k) for k in ("serial_runs_per_s", "cluster_runs_per_s", "efficiency",
                                          "overhead_per_task_s", "load_before",
                                          "plain_parallel_runs_per_s", "efficiency_vs_plain",
                                          "serial_cpu_per_run_s", "cluster_cpu_per_run_s", "cpu_efficiency")},
           "noop_task_s": noop, "cpus": os.cpu_count()}
    text = json.dumps(res, indent=1)
    print(text)
    if args.out:
        Path(args.out).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
