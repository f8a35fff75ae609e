"""A real multi-process Dask cluster on the loopback of a private network namespace, and a
campaign submitted to it (optionally killing one worker while it runs).

  python -m sbms_tools.campaign_cluster [--workers 2] [--kill-after-parts K] [--report FILE]
                                        -- SPEC --out DIR [campaign options]

Re-runs itself under `unshare --net` (sil.unshare_prefix: as root, else with
--map-root-user), brings the namespace's loopback up, and starts `dask scheduler`
(python3 -m distributed.cli.dask_scheduler) on tcp://127.0.0.1:PORT and N single-threaded
`dask worker` processes without a nanny (so a killed worker stays dead), each in its own
process. Then it runs `python -m sbms_tools.campaign ... --scheduler tcp://127.0.0.1:PORT`;
with --kill-after-parts K it sends SIGKILL to the first worker as soon as the campaign's
DIR/parts holds K part files (the campaign's own first run makes one), and records what it
saw. At the end every process it started is stopped (by its pid) and the report (JSON) is
written: the worker killed, the parts when it was, the campaign's exit status and the
workers the scheduler still had.
"""

import argparse
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from .campaign import dask_env
from .sil import NamespaceError, unshare_prefix

ENV_INSIDE = "SBMS_CAMPAIGN_NETNS"


def _free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def _wait_workers(address, n, timeout_s=60.0):
    import distributed
    with distributed.Client(address, timeout="30s") as c:
        c.wait_for_workers(n, timeout=timeout_s)
        return {a: w.get("name") for a, w in c.scheduler_info()["workers"].items()}


def _workers_now(address):
    import distributed
    try:
        with distributed.Client(address, timeout="10s") as c:
            return {a: w.get("name") for a, w in c.scheduler_info()["workers"].items()}
    except OSError:
        return {}


def inside(args, campaign_argv):
    subprocess.run(["ip", "link", "set", "lo", "up"], check=True)
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = dask_env(dict(os.environ))
    tools = str(Path(__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join([tools] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    procs = []
    scratch = tempfile.mkdtemp(prefix="sbms-dask-")
    report = {"scheduler": address, "workers_started": args.workers}
    py = sys.executable
    try:
        sched = subprocess.Popen([py, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                  "--port", str(port), "--no-dashboard"], env=env,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        procs.append(sched)
        # the workers get nothing of the repository (no PYTHONPATH, cwd /): the task code
        # travels by value, each task carries its inputs, sbms-sil comes from the spec's
        # sbms_bin, $SBMS_BIN_DIR or PATH
        wenv = {k: v for k, v in env.items() if k != "PYTHONPATH"}
        wenv.setdefault("SBMS_BIN_DIR", str(Path(__file__).resolve().parents[2] / "build" / "host" / "bin"))
        workers = []
        for k in range(args.workers):
            w = subprocess.Popen([py, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                                  "--nworkers", "1", "--no-nanny", "--no-dashboard", "--name", f"w{k}",
                                  "--host", "127.0.0.1", "--death-timeout", "60",
                                  "--local-directory", scratch], env=wenv, cwd="/",
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            procs.append(w)
            workers.append(w)
        names = _wait_workers(address, args.workers)
        report["workers"] = names
        out = Path(campaign_argv[campaign_argv.index("--out") + 1])
        parts = out / "parts"
        drv = subprocess.Popen([py, "-m", "sbms_tools.campaign"] + campaign_argv + ["--scheduler", address],
                               env=env)
        procs.append(drv)
        if args.kill_after_parts:
            victim = workers[0]
            while drv.poll() is None:
                n = len(list(parts.glob("part-*.parquet"))) if parts.is_dir() else 0
                if n >= args.kill_after_parts:
                    victim.send_signal(signal.SIGKILL)
                    victim.wait()
                    report["killed"] = {"name": "w0", "pid": victim.pid, "parts_at_kill": n,
                                        "rows_at_kill": _rows(parts)}
                    break
                time.sleep(0.005)
            else:
                report["killed"] = None  # the campaign ended first
        report["campaign_rc"] = drv.wait()
        report["workers_at_end"] = _workers_now(address)
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.terminate()
                try:
                    p.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
        shutil.rmtree(scratch, ignore_errors=True)
    if args.report:
        Path(args.report).write_text(json.dumps(report, indent=1) + "\n")
    return report["campaign_rc"]


def _rows(parts):
    import pyarrow.parquet as pq
    n = 0
    for p in parts.glob("part-*.parquet"):
        try:
            n += pq.read_metadata(p).num_rows
        except OSError:
            pass
    return n


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    if "--" not in argv:
        print("campaign_cluster: usage: ... -- SPEC --out DIR [campaign options]", file=sys.stderr)
        return 2
    cut = argv.index("--")
    own, camp = argv[:cut], argv[cut + 1:]
    ap = argparse.ArgumentParser(prog="campaign_cluster")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--kill-after-parts", type=int, default=0)
    ap.add_argument("--report", default=None)
    args = ap.parse_args(own)
    if args.workers < 1:
        print("campaign_cluster: --workers: must be >= 1", file=sys.stderr)
        return 2
    if "--out" not in camp:
        print("campaign_cluster: the campaign needs --out DIR", file=sys.stderr)
        return 2
    if os.environ.get(ENV_INSIDE) == "1":
        return inside(args, camp)
    try:
        prefix = unshare_prefix()
    except NamespaceError as exc:
        print(f"campaign_cluster: {exc}", file=sys.stderr)
        return 1
    env = dict(os.environ)
    env[ENV_INSIDE] = "1"
    tools = str(Path(__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join([tools] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    return subprocess.run(prefix + [sys.executable, "-m", "sbms_tools.campaign_cluster"] + argv, env=env).returncode


if __name__ == "__main__":
    sys.exit(main())
