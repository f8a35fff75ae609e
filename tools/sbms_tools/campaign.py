"""Monte Carlo dispersion campaigns: many in-process SIL runs (sbms-sil) on Dask distributed.

  python -m sbms_tools.campaign SPEC [--runs N] [--workers N] [--scheduler tcp://HOST:PORT]
                                     [--out DIR] [--batch-size K] [--keep-logs] [--worst-logs]
                                     [--retry-failed] [--no-report] [--quiet]
  python -m sbms_tools.campaign SPEC --out DIR --rerun K [--no-plots]
  sbms-campaign ...                 (the same, installed into .venv/bin by make deps)

The spec (tools/campaigns/README.md) is checked whole before anything runs; a bad field
is one line "campaign: SPEC: FIELD: REASON" and exit status 2. Each run's parameters and
its sbms-sil seed come from the master seed and the run's index only
(campaign_spec.sample), so the table does not depend on the number of workers.

Engine: by default an embedded distributed.LocalCluster with one single-threaded worker
process per core (--workers N to choose); --scheduler submits to an existing cluster
(its workers need sbms-sil: the spec's sbms_bin, $SBMS_BIN_DIR, the repository's build or
PATH; the worker code travels with the tasks). Runs go in batches (tasks) sized so the
scheduling overhead per task is under 5 % of the batch's run time, with at least 4
batches per worker while there are enough runs. A worker that dies loses nothing: the
scheduler gives its batches to another worker (and the task is retried up to 3 times on
an error). Each finished batch is written at once as DIR/parts/part-*.parquet (atomic
rename), so an interrupted campaign started again with the same --out skips the runs it
has (resumable); at the end the parts are merged into DIR/results.parquet (one row per
run, sorted by run) and the report DIR/campaign.md, DIR/campaign.html with its PNGs is
written (campaign_report.py). Progress (runs done, rate, ETA) goes to stderr.

--rerun K runs run K alone with its full log into DIR/rerun/run-K/ (scenario, models,
run.lcmlog, sil.json) and its plots (python -m sbms_tools.plots): the command the report
gives for each of the worst runs.
"""

import argparse
import json
import math
import os
import shutil
import signal
import subprocess
import tempfile
import sys
import time
from pathlib import Path

from . import campaign_run
from .campaign_spec import SpecError, identity, load_file, reals, sbms_bin_hint, task_of, validate

TASK_OVERHEAD_S = 0.004
"""A conservative scheduling cost of one Dask task (s): submission, scheduling, transfer of
its arguments and result (measured here: about 1-3 ms on a LocalCluster, see the README)."""

OVERHEAD_TARGET = 0.05
"""Scheduling overhead at most 5 % of a batch's run time."""


DASK_ENV = {
    "DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED": "False",
    "DASK_DISTRIBUTED__ADMIN__TICK__INTERVAL": "500ms",
    "DASK_DISTRIBUTED__ADMIN__SYSTEM_MONITOR__INTERVAL": "5s",
    "DASK_DISTRIBUTED__WORKER__MEMORY__MONITOR_INTERVAL": "1s",
}
"""Dask settings of the embedded cluster (each only if not set already): no statistical
profiler (it samples every worker thread every 10 ms), slower event-loop and system
monitors. An idle 2-worker LocalCluster then costs 1.7 % of a core instead of 11 %."""


def dask_env(env=None):
    """Puts DASK_ENV into env (default: os.environ, before distributed is imported)."""
    env = os.environ if env is None else env
    for k, v in DASK_ENV.items():
        env.setdefault(k, v)
    return env


def fail(spec_path, field, reason):
    print(f"campaign: {spec_path}: {field}: {reason}", file=sys.stderr)
    return 2


# ---- results on disk -------------------------------------------------------------------------

def _pa():
    import pyarrow as pa
    import pyarrow.parquet as pq
    return pa, pq


def schema_of(param_cols, string_params):
    """The table's columns: run, seed, status, parameters, outcomes (fixed types)."""
    pa, _ = _pa()
    from .campaign_spec import OUTCOMES
    fields = [("run", pa.int64()), ("seed", pa.int64()), ("status", pa.string())]
    fields += [(c, pa.string() if c in string_params else pa.float64()) for c in param_cols]
    fields += [(c, pa.float64()) for c in OUTCOMES]
    fields += [(c, pa.string()) for c in ("modes_seen", "faults_seen", "final_mode", "real", "state_hash", "command_hash")]
    return pa.schema(fields)


def write_part(parts_dir, rows, schema):
    """Writes rows as one Parquet part (tmp file + rename: a part is whole or absent)."""
    pa, pq = _pa()
    first, last = min(r["run"] for r in rows), max(r["run"] for r in rows)
    cols = {f.name: [r.get(f.name) for r in rows] for f in schema}
    table = pa.table(cols, schema=schema)
    path = parts_dir / f"part-{first:07d}-{last:07d}-{len(rows):05d}.parquet"
    tmp = parts_dir / (path.name + f".tmp{os.getpid()}")
    pq.write_table(table, tmp)
    os.replace(tmp, path)
    return path


def read_parts(parts_dir):
    """All rows of the parts so far, by run (a run in two parts, after --retry-failed: its
    ok row, else the first)."""
    _, pq = _pa()
    done = {}
    for p in sorted(parts_dir.glob("part-*.parquet")):
        for r in pq.read_table(p).to_pylist():
            old = done.get(r["run"])
            if old is None or (old["status"] != "ok" and r["status"] == "ok"):
                done[r["run"]] = r
    return done


def write_results(out, rows, schema):
    pa, pq = _pa()
    rows = sorted(rows, key=lambda r: r["run"])
    table = pa.table({f.name: [r.get(f.name) for r in rows] for f in schema}, schema=schema)
    tmp = out / "results.parquet.tmp"
    pq.write_table(table, tmp)
    os.replace(tmp, out / "results.parquet")


# ---- progress ---------------------------------------------------------------------------

class Progress:
    """One line on stderr: bar, runs done / total, rate, ETA (redrawn at most 5 times a second)."""

    def __init__(self, total, done, quiet=False):
        self.total, self.start_done, self.done = total, done, done
        self.t0 = time.monotonic()
        self.last = 0.0
        self.quiet = quiet or not total

    def update(self, k, final=False):
        self.done += k
        now = time.monotonic()
        if self.quiet or (not final and now - self.last < 0.2):
            return
        self.last = now
        el = now - self.t0
        rate = (self.done - self.start_done) / el if el > 0 else 0.0
        left = self.total - self.done
        eta = left / rate if rate > 0 else float("inf")
        w = 30
        fill = int(w * self.done / self.total)
        eta_s = f"{eta:6.0f} s" if math.isfinite(eta) else "     ? s"
        sys.stderr.write(f"\r[{'#' * fill}{'.' * (w - fill)}] {self.done}/{self.total} runs"
                         f"  {rate:7.1f} runs/s  ETA {eta_s}")
        if final:
            sys.stderr.write("\n")
        sys.stderr.flush()


# ---- the engine -------------------------------------------------------------------------

def batch_size(spec_batch, runs_left, workers, run_s):
    """Runs per task: enough that the overhead is <= 5 % of the batch's time; then up to
    about 1 s of work per batch while every worker still gets >= 4 batches (balance)."""
    if spec_batch != "auto":
        return int(spec_batch)
    run_s = max(run_s, 1e-6)
    need = max(1, math.ceil(TASK_OVERHEAD_S / (OVERHEAD_TARGET * run_s)))
    balance = max(1, runs_left // (4 * max(workers, 1)))
    return min(1000, max(need, min(balance, math.ceil(1.0 / run_s))))


def make_client(args):
    """A distributed.Client on --scheduler, or on an embedded LocalCluster."""
    import distributed
    tools_dir = str(Path(__file__).resolve().parents[1])
    os.environ["PYTHONPATH"] = os.pathsep.join([tools_dir] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])
    if args.scheduler:
        client = distributed.Client(args.scheduler, timeout="30s")
        return client, None
    workers = args.workers or os.cpu_count() or 1
    cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                       dashboard_address=None, host="127.0.0.1",
                                       silence_logs=40, local_directory=args.dask_dir)
    return distributed.Client(cluster), cluster


def run_campaign(args, camp, out):
    dask_env()
    import cloudpickle
    import distributed

    cloudpickle.register_pickle_by_value(campaign_run)
    parts = out / "parts"
    parts.mkdir(parents=True, exist_ok=True)
    from .campaign_spec import columns
    pcols = columns(camp)
    strings = {"controller.real"}
    schema = schema_of(pcols, strings)
    done = read_parts(parts)
    todo = [i for i in range(camp["runs"])
            if i not in done or (args.retry_failed and done[i]["status"] != "ok")]
    stats = {"runs": camp["runs"], "skipped": camp["runs"] - len(todo), "executed": 0,
             "batches": 0, "per_worker": {}, "busy_s": 0.0}
    if not args.quiet:
        print(f"campaign: {camp['name']}: {camp['runs']} runs, {len(todo)} to do"
              f" ({stats['skipped']} already in {parts})", file=sys.stderr)
    log_dir = str(out / "logs") if args.keep_logs else None
    if log_dir:
        Path(log_dir).mkdir(exist_ok=True)
    hint = sbms_bin_hint(camp)
    t_start = time.monotonic()
    if todo:
        # the first run, here: checks the scenario (sbms-sil's own validation, exit 2) and
        # times one run for the batch size; its row is kept like any other
        sil = {r: campaign_run.find_sil(hint, r) for r in reals(camp)}
        t0 = time.monotonic()
        first = campaign_run.run_one(task_of(camp, todo[0]), sil, camp["timeout_s"],
                                     log_path=(Path(log_dir) / f"run-{todo[0]:07d}.lcmlog") if log_dir else None)
        run_s = time.monotonic() - t0
        if first["status"].startswith("exit 2"):
            raise SpecError("scenario", "sbms-sil rejects the run's scenario: " + first["status"])
        write_part(parts, [first], schema)
        stats["executed"] += 1
        todo = todo[1:]
    prog = Progress(camp["runs"], camp["runs"] - len(todo), quiet=args.quiet or not todo)
    client = cluster = None
    t_cluster = time.monotonic()
    if todo:
        args.dask_dir = tempfile.mkdtemp(prefix="sbms-dask-")
        client, cluster = make_client(args)
        try:
            nworkers = len(client.scheduler_info()["workers"]) or 1
            k = args.batch_size or batch_size(camp["batch_size"], len(todo), nworkers, run_s)
            stats["batch_size"] = k
            stats["workers"] = nworkers
            t_cluster = time.monotonic()
            tag = identity(camp)
            futures = []
            for b in range(0, len(todo), k):
                idx = todo[b:b + k]
                tasks = [task_of(camp, i) for i in idx]
                futures.append(client.submit(campaign_run.run_batch, tasks, hint, camp["timeout_s"], log_dir,
                                             key=f"sbms-campaign-{tag}-{idx[0]}-{idx[-1]}", retries=3,
                                             pure=False))
            for fut in distributed.as_completed(futures):
                res = fut.result()
                write_part(parts, res["rows"], schema)
                stats["executed"] += len(res["rows"])
                stats["batches"] += 1
                stats["busy_s"] += res["elapsed_s"]
                w = stats["per_worker"].setdefault(res["worker"], {"batches": 0, "runs": 0, "first": None,
                                                                   "last": None})
                w["batches"] += 1
                w["runs"] += len(res["rows"])
                tdone = time.monotonic() - t_cluster
                w["first"] = w["first"] if w["first"] is not None else tdone
                w["last"] = tdone
                prog.update(len(res["rows"]))
                fut.release()
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
            shutil.rmtree(args.dask_dir, ignore_errors=True)
    prog.update(0, final=True)
    t_end = time.monotonic()
    rows = list(read_parts(parts).values())
    write_results(out, rows, schema)
    stats["wall_s"] = t_end - t_start
    stats["run_wall_s"] = t_end - t_cluster
    if stats["executed"] > 1 and stats.get("workers"):
        span = stats["run_wall_s"]
        rate = (stats["executed"] - 1) / span if span > 0 else 0.0
        stats["runs_per_s"] = rate
        stats["overhead_per_task_s"] = max(0.0, (span * stats["workers"] - stats["busy_s"]) / max(stats["batches"], 1))
    return rows, schema, stats


def rerun(args, camp, out, index):
    """Run `index` alone with its full log and plots; prints where they are."""
    if not 0 <= index < camp["runs"]:
        raise SpecError("--rerun", f"run {index} is not in [0, {camp['runs']})")
    d = out / "rerun" / f"run-{index:07d}"
    d.mkdir(parents=True, exist_ok=True)
    task = task_of(camp, index)
    sil = {r: campaign_run.find_sil(sbms_bin_hint(camp), r) for r in reals(camp)}
    row = campaign_run.run_one(task, sil, camp["timeout_s"], log_path=d / "run.lcmlog", keep_dir=d)
    (d / "row.json").write_text(json.dumps(row, indent=1, default=str) + "\n")
    print(f"campaign: run {index}: {row['status']}; err_max {row['err_max_rad']:.3g} rad, "
          f"err_final {row['err_final_rad']:.3g} rad, base attitude {row['base_att_max_rad']:.3g} rad")
    print(f"campaign: log {d / 'run.lcmlog'}, inputs {d}/scenario.json")
    if not args.no_plots:
        sc = json.loads((d / "scenario.json").read_text())
        cmd = [sys.executable, "-m", "sbms_tools.plots", str(d / "run.lcmlog"), "--model",
               sc["run"]["model"], "--out-dir", str(d)]
        if sc.get("goals"):
            cmd += ["--goal", ",".join(repr(float(x)) for x in sc["goals"][-1]["q"]),
                    "--traj-duration", repr(float(sc["goals"][-1].get("duration", 1.0)))]
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join([str(Path(__file__).resolve().parents[1])]
                                            + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
        r = subprocess.run(cmd, env=env, capture_output=True, text=True)
        if r.returncode != 0:
            print(f"campaign: plots failed: {r.stderr.strip()[-400:]}", file=sys.stderr)
            return 1
        print(f"campaign: plots in {d}")
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(prog="sbms-campaign", description=__doc__.split("\n")[0])
    ap.add_argument("spec", help="campaign spec (.json or .toml; tools/campaigns/README.md)")
    ap.add_argument("--runs", type=int, default=None, help="number of runs (overrides the spec)")
    ap.add_argument("--workers", type=int, default=None, help="workers of the local cluster (default: one per core)")
    ap.add_argument("--scheduler", default=None, help="tcp://HOST:PORT of an existing Dask scheduler")
    ap.add_argument("--out", default=None, help="results, report and plots (default: runs/campaign-<name>)")
    ap.add_argument("--batch-size", type=int, default=None, help="runs per task (default: the spec's, auto)")
    ap.add_argument("--keep-logs", action="store_true", help="every run writes its full log into OUT/logs/")
    ap.add_argument("--worst-logs", action="store_true", help="re-run the 5 worst runs with their logs and plots")
    ap.add_argument("--retry-failed", action="store_true", help="resuming: run again the runs whose status is not ok")
    ap.add_argument("--no-report", action="store_true", help="results only (no campaign.md/html, no PNG)")
    ap.add_argument("--rerun", type=int, default=None, help="run this one run alone, with its full log and plots")
    ap.add_argument("--no-plots", action="store_true", help="with --rerun: no plots")
    ap.add_argument("--stats", default=None, help="write the engine's figures (JSON) here")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    args = ap.parse_args(argv)
    if args.runs is not None and args.runs < 1:
        return fail(args.spec, "--runs", "must be >= 1")
    if args.workers is not None and args.workers < 1:
        return fail(args.spec, "--workers", "must be >= 1")
    if args.batch_size is not None and args.batch_size < 1:
        return fail(args.spec, "--batch-size", "must be >= 1")
    if args.scheduler is not None and not args.scheduler.startswith(("tcp://", "tls://", "inproc://")):
        return fail(args.spec, "--scheduler", "must be tcp://HOST:PORT")
    try:
        spec = load_file(args.spec)
        camp = validate(spec, base_dir=Path(args.spec).resolve().parent, runs_override=args.runs)
    except SpecError as exc:
        return fail(args.spec, exc.field, exc.reason)
    out = Path(args.out or f"runs/campaign-{camp['name']}")
    out.mkdir(parents=True, exist_ok=True)
    ident = {"identity": identity(camp), "name": camp["name"], "seed": camp["seed"]}
    idp = out / "campaign.json"
    if idp.exists():
        old = json.loads(idp.read_text())
        if old.get("identity") != ident["identity"]:
            return fail(args.spec, "--out", f"{out} holds another campaign ({old.get('name')}, other spec or "
                        "seed): use another --out or remove it")
    else:
        idp.write_text(json.dumps(ident) + "\n")
    try:
        if args.rerun is not None:
            return rerun(args, camp, out, args.rerun)
        rows, schema, stats = run_campaign(args, camp, out)
    except SpecError as exc:
        return fail(args.spec, exc.field, exc.reason)
    except FileNotFoundError as exc:
        print(f"campaign: {exc}", file=sys.stderr)
        return 1
    eng = out / "engine.json"
    if stats.get("runs_per_s"):
        eng.write_text(json.dumps(stats, indent=1) + "\n")
    elif eng.exists():  # nothing run now: the report keeps the figures of the run that did the work
        stats = dict(json.loads(eng.read_text()), skipped=stats["skipped"], executed=stats["executed"])
    if args.stats:
        Path(args.stats).write_text(json.dumps(stats, indent=1) + "\n")
    ok = sum(1 for r in rows if r["status"] == "ok")
    if not args.quiet:
        rate = stats.get("runs_per_s")
        print(f"campaign: {len(rows)} runs in {out / 'results.parquet'} ({ok} ok), {stats['executed']} run now"
              + (f", {rate:.1f} runs/s on {stats['workers']} workers, batches of {stats['batch_size']}" if rate else ""),
              file=sys.stderr)
    if not args.no_report:
        from . import campaign_report
        worst = campaign_report.write_report(out, camp, rows, stats, args.spec)
        if args.worst_logs:
            for i in worst:
                a = argparse.Namespace(no_plots=False)
                rerun(a, camp, out, i)
    return 0 if ok == len(rows) else 1


if __name__ == "__main__":
    signal.signal(signal.SIGPIPE, signal.SIG_DFL)
    sys.exit(main())
