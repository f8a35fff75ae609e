"""A software-in-the-loop run of the paper's scenario: plant, controller and logger as
separate processes over LCM inside a private network namespace, then summary and plots.

    python -m sbms_tools.sil --name paper [--mode lockstep|realtime|inproc] [--duration 12]
        [--traj-duration 10] [--rate 1000] [--wn 20 | --gains KP,KV] [--model M]
        [--plant-model M] [--goal a,b,..] [--substeps 1] [--sched-fifo | --sched-other]
        [--stale-cycles K] [--zero-momentum]
        [--logger sbms-lcm-log|lcm-logger] [--telemetry-port separate|shared] [--no-pingpong]
        [--no-plots] [--runs-dir runs]
        [--bin-dir build/host/bin] [--gen-py build/host/gen/py] [--controller-bin PATH]

--controller-bin runs another build of the controller node with the same options, e.g.
build/host/bin/sbms-controller-float (sbms_real = float; `make sil SIL_CONTROLLER=float`)
against the double plant; default <bin-dir>/sbms-controller. Lockstep and realtime only
(inproc runs sbms-sil, which links the double controller); the ping-pong and the compute
reference of a lockstep run are the same double programs either way.

What it does (lockstep and realtime):
  1. re-runs itself under `unshare --net` (as root; otherwise with --map-root-user); inside,
     `ip link set lo up` and `ip route add 224.0.0.0/4 dev lo`, so multicast stays on this
     namespace's loopback and nothing leaves the machine; the LCM URL is
     udpm://239.255.76.67:<random port>?ttl=0 and the channel prefix is unique per run.
     --telemetry-port separate sends telemetry to the next port, where only the logger
     listens; on a 2-vCPU VM that made lockstep exchanges slower, not faster (0.53-0.62 of
     the ping-pong against 0.63-0.77 shared), so telemetry shares the port by default;
  2. starts the logger (only this run's channels) and waits until it is ready, starts
     sbms-controller with a random key made for this run (--key, mode 0600, removed after)
     and waits for its "ready" line, sends the goal signed with that key (sbms-goal), then
     starts sbms-plant. The logger is
     sbms-lcm-log by default: the stock lcm-logger (LCM 1.3, --logger lcm-logger) keeps
     LCM's default 30-message subscription queue and drops messages from the log whenever
     it falls a few milliseconds behind a lockstep run; both write the same event-log format;
  3. waits for the plant (it stops at the duration), then the controller (it exits on the
     plant's final state), then stops the logger with SIGTERM; a process that does not
     stop in time gets SIGTERM, then SIGKILL, and is reported;
  4. lockstep only: runs the bare LCM ping-pong (sbms-lcm-pingpong) with the same message
     sizes in the same namespace, for the transport ceiling;
  5. back outside, reads the log and writes runs/<name>/: <name>.lcmlog, processes.json
     (command lines, exit codes, each node's JSON summary), summary.json (summary.py) and
     the PNG plots (plots.py). summary.json's "reconciliation" (reconcile.py) accounts for
     every message sent on every channel from the counters of the other processes and the
     log; a run with anything unaccounted is not ok.
inproc runs sbms-sil (plant and controller in one process, same log format) instead.

The verdict (sil_aims.py): the goal's, with its reason, and each aim with its figure,
bound and verdict; summary.json's "ok" is true only when every process and the accounting
are ("accounting_ok") AND every aim is met ("aims"; --no-aims: not judged). With
--faults FILE --scenario-run the file's "run" and first goal replace --model,
--plant-model, --rate, --wn, --duration, --goal and --traj-duration (`make sil
SIL_SCENARIO=NAME`), and its real-time-independent aims are judged (sil_scenarios.py).

Exit status: 0 if every process exited 0 on its own and the run met its aims; 1 if a
process failed or had to be killed, or an aim failed; 2 for a bad option; 3 if a private
network namespace cannot be made (the message says why).
"""

import argparse
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from . import BIN_DIR, GEN_PY, sil_faults

REPO_DIR = Path(__file__).resolve().parents[2]

PAPER_GOAL = "0.3,0.2,0.1,0.6,0.5,0.4"
"""q_d of the paper's Section III (rad); the motion starts at q0 = 0."""

MCAST_GROUP = "239.255.76.67"

RECV_BUF_BYTES = 4 * 1024 * 1024
"""Socket receive buffer asked for in the LCM URL (the kernel caps it at net.core.rmem_max)."""

EXIT_NO_NAMESPACE = 3


class NamespaceError(RuntimeError):
    """A private network namespace cannot be made here."""


# ---- namespaces -------------------------------------------------------------------------

def unshare_prefix():
    """The command prefix that enters a new network namespace, or NamespaceError why not."""
    exe = shutil.which("unshare")
    if exe is None:
        raise NamespaceError("`unshare` (util-linux) is not installed")
    if shutil.which("ip") is None:
        raise NamespaceError("`ip` (iproute2) is not installed")
    tried = []
    for extra in ([], ["--map-root-user"]):
        cmd = [exe, "--net"] + extra + ["--", shutil.which("ip"), "link", "set", "lo", "up"]
        try:
            r = subprocess.run(cmd, capture_output=True, text=True, timeout=20)
        except (OSError, subprocess.TimeoutExpired) as exc:
            tried.append(f"{' '.join(cmd[:3 + len(extra)])}: {exc}")
            continue
        if r.returncode == 0:
            return [exe, "--net"] + extra + ["--"]
        tried.append(f"{' '.join(['unshare', '--net'] + extra)}: {r.stderr.strip() or r.returncode}")
    raise NamespaceError("cannot create a private network namespace (" + "; ".join(tried) + ")")


def namespace_available():
    """(True, "") if unshare --net works here, else (False, reason)."""
    try:
        unshare_prefix()
        return True, ""
    except NamespaceError as exc:
        return False, str(exc)


def setup_loopback():
    """Inside the namespace: loopback up and multicast routed to it."""
    for cmd in (["ip", "link", "set", "lo", "up"], ["ip", "route", "add", "224.0.0.0/4", "dev", "lo"]):
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0 and "File exists" not in r.stderr:
            raise NamespaceError(f"{' '.join(cmd)} failed: {r.stderr.strip()}")


# ---- processes --------------------------------------------------------------------------

class Proc:
    """A child process with its stdout/stderr collected by threads."""

    def __init__(self, name, argv, env=None):
        self.name = name
        self.argv = [str(a) for a in argv]
        self.t_start = time.monotonic()
        self.p = subprocess.Popen(self.argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                  text=True, env=env)
        self.stdout, self.stderr = [], []
        self.ready = threading.Event()
        self.killed = None
        self.t_end = None
        self._threads = [threading.Thread(target=self._read, args=(self.p.stdout, self.stdout), daemon=True),
                         threading.Thread(target=self._read, args=(self.p.stderr, self.stderr), daemon=True)]
        for t in self._threads:
            t.start()

    def _read(self, stream, sink):
        for line in stream:
            sink.append(line.rstrip("\n"))
            if "ready" in line:
                self.ready.set()

    def wait(self, timeout):
        try:
            self.p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            return None
        if self.t_end is None:
            self.t_end = time.monotonic()
        return self.p.returncode

    def stop(self, grace_s=3.0):
        """SIGTERM, wait, then SIGKILL; records what it took."""
        if self.p.poll() is None:
            self.p.send_signal(signal.SIGTERM)
            if self.wait(grace_s) is None:
                self.p.kill()
                self.killed = "SIGKILL"
                self.wait(5.0)
            elif self.killed is None:
                self.killed = "SIGTERM"
        if self.t_end is None:
            self.t_end = time.monotonic()

    def report(self):
        for t in self._threads:
            t.join(timeout=2.0)
        summary = None
        for line in reversed(self.stdout):
            if line.startswith("{"):
                try:
                    summary = json.loads(line)
                    break
                except json.JSONDecodeError:
                    pass
        return {"argv": self.argv, "exit_code": self.p.returncode, "stopped_by": self.killed,
                "wall_s": (self.t_end or time.monotonic()) - self.t_start,
                "summary": summary, "stderr_tail": self.stderr[-10:]}


# ---- the run inside the namespace -------------------------------------------------------

def telemetry_url(a, url):
    """The telemetry's own multicast port (the next one), or None to share the URL."""
    if a.telemetry_port != "separate" or a.logger == "lcm-logger":
        return None
    head, rest = url.rsplit(":", 1)
    port, query = rest.split("?", 1)
    return f"{head}:{int(port) + 1}?{query}"


def controller_argv(a, bindir, url, prefix, key_path=None):
    """The controller's command line; with key_path it takes only signed goals and the goal
    comes over the bus (sbms-goal), else it is given with --goal."""
    argv = [a.controller_bin, "--model", a.model, "--lcm-url", url, "--prefix", prefix,
            "--mode", a.mode, "--rate", a.rate,
            "--exit-on-plant-done", "--exit-after", float(a.duration) * 20 + 60]
    if key_path is not None:
        argv += ["--key", key_path]
    else:
        argv += ["--goal", a.goal, "--duration", a.traj_duration]
    if a.stale_cycles is not None:
        argv += ["--stale-cycles", a.stale_cycles]
    argv += ["--fp-traps", "on"]           # a SIL run: the first NaN born anywhere aborts with its address
    if a.gains:
        kp, kv = a.gains.split(",")[:2] if "," in a.gains else (a.gains, None)
        argv += ["--kp", kp] + (["--kv", kv] if kv else [])
    else:
        argv += ["--wn", a.wn]
    # a real-time run asks for SCHED_FIFO unless told not to (the node falls back, with a
    # message, where it is not permitted): with the watchdog at 3 periods, the scheduling
    # jitter of a shared machine under SCHED_OTHER (spikes of 4-6 ms) faults the motion
    if a.sched_fifo or (a.mode == "realtime" and not a.sched_other):
        argv += ["--sched-fifo"]
    if a.zero_momentum:
        argv += ["--zero-momentum"]
    if telemetry_url(a, url):
        argv += ["--telemetry-url", telemetry_url(a, url)]
    return argv


def plant_argv(a, bindir, url, prefix):
    dt = 1.0 / (float(a.rate) * int(a.substeps))
    argv = [bindir / "sbms-plant", "--model", a.plant_model, "--lcm-url", url, "--prefix", prefix,
            "--mode", a.mode, "--dt", repr(dt), "--substeps", a.substeps, "--duration", a.duration]
    if a.sched_fifo or (a.mode == "realtime" and not a.sched_other):
        argv += ["--sched-fifo"]
    argv += ["--fp-traps", "on"]
    return argv


def logger_argv(a, bindir, url, prefix, log_path):
    """The logger process: sbms-lcm-log (default) or the stock lcm-logger (on url, and on
    the telemetry port that goes with url)."""
    if a.logger == "lcm-logger":
        return logger_priority() + ["lcm-logger", f"--lcm-url={url}", f"--channel={prefix}.*",
                                    "--flush-interval=20", "-f", "-q", log_path]
    if a.logger_recv_buf:
        # a test of the accounting: only the logger's socket gets the small buffer
        url = url.replace(f"recv_buf_size={RECV_BUF_BYTES}", f"recv_buf_size={a.logger_recv_buf}")
    urls = ["--lcm-url", url] + (["--lcm-url", telemetry_url(a, url)] if telemetry_url(a, url) else [])
    return [bindir / "sbms-lcm-log", *urls, "--channel", f"{prefix}.*", log_path]


def logger_priority():
    """A higher CPU priority for lcm-logger where permitted (root): its LCM subscription
    queue is short, so a logger that waits for the CPU while plant and controller exchange
    tens of thousands of messages a second drops messages from the log."""
    nice = shutil.which("nice")
    if nice and os.geteuid() == 0:
        return [nice, "-n", "-10"]
    return []


def wait_logger_ready(url, prefix, log_path, timeout_s=10.0):
    """Publishes probe messages until lcm-logger has written something to its file."""
    import lcm
    lc = lcm.LCM(url)
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        lc.publish(prefix + "SIL_PROBE", b"probe")
        time.sleep(0.02)
        if log_path.exists() and log_path.stat().st_size > 0:
            return True
    return False


def run_inside(a):
    """The part that runs in the namespace: returns the processes.json dict.

    With --faults (sil_faults.py): the plant on port P, the controller (and its telemetry
    port, telemetry_url of the controller's URL) on P+2, sbms-fault-relay between them, a
    second logger on the plant's port, and the process faults run on their schedule."""
    setup_loopback()
    bindir = Path(a.bin_dir)
    run_dir = Path(a.run_dir)
    log_path = run_dir / f"{a.name}.lcmlog"
    url, prefix = a.url, a.prefix
    faults = sil_faults.load(a.faults, a.mode) if a.faults else None
    plant_url = url
    ctl_url = sil_faults.port_url(url, 2) if faults else url
    procs = {"url": url, "telemetry_url": telemetry_url(a, ctl_url), "prefix": prefix, "mode": a.mode}
    started = []
    ok = True

    def start(name, argv):
        p = Proc(name, argv)
        started.append(p)
        return p

    if faults:
        procs["plant_url"], procs["controller_url"] = plant_url, ctl_url
        procs["faults_file"] = faults["path"]
        have_netem, why = sil_faults.netem_probe()
        procs["netem"] = {"available": have_netem, "reason": why, "applied": None}
        if have_netem:
            print("sil: tc netem works in this namespace" + (f"; loopback: netem {faults['netem']} in addition "
                  "to the relay" if faults["netem"] else ""), file=sys.stderr)
            if faults["netem"]:
                applied, msg = sil_faults.netem_apply(faults["netem"])
                procs["netem"]["applied"] = faults["netem"] if applied else f"failed: {msg}"
        else:
            print(f"sil: no tc netem in this kernel ({why}); transport faults go through sbms-fault-relay only",
                  file=sys.stderr)
    relay = plant_logger = None
    sched = None
    key_dir = None
    try:
        logger = start("logger", logger_argv(a, bindir, ctl_url, prefix, log_path))
        if a.logger == "lcm-logger":
            if not wait_logger_ready(ctl_url, prefix, log_path):
                raise RuntimeError("lcm-logger did not start writing")
        elif not logger.ready.wait(10.0):
            raise RuntimeError("sbms-lcm-log did not report ready: " + " | ".join(logger.stderr[-3:]))
        # a random key per run: the goal is signed and sent over the bus, as an operator would
        key_dir = tempfile.mkdtemp(prefix="sbms-key-")
        key_path = os.path.join(key_dir, "goal.key")
        fd = os.open(key_path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        os.write(fd, os.urandom(32))
        os.close(fd)
        if faults:
            plant_logger = start("plant_side_logger",
                                 [bindir / "sbms-lcm-log", "--lcm-url", plant_url, "--channel", f"{prefix}.*",
                                  run_dir / f"{a.name}.plant-side.lcmlog"])
            relay = start("injector", sil_faults.relay_argv(bindir, plant_url, ctl_url, prefix, faults,
                                                               a.sched_fifo))
            for p in (plant_logger, relay):
                if not p.ready.wait(10.0):
                    raise RuntimeError(f"{p.name} did not report ready: " + " | ".join(p.stderr[-3:]))
        ctl_argv = controller_argv(a, bindir, ctl_url, prefix, key_path)
        if faults and any(e["target"] == "controller" for e in faults["process"]):
            # the goal is sent once, signed: a restarted controller has none; --idle-hold makes
            # it brake the moving arm and hold it until an operator sends a new goal
            ctl_argv += ["--idle-hold"]
        ctl = start("controller", ctl_argv)
        if not ctl.ready.wait(10.0):
            raise RuntimeError("sbms-controller did not report ready: " + " | ".join(ctl.stderr[-3:]))
        goal = subprocess.run([str(bindir / "sbms-goal"), "--goal", a.goal, "--duration", str(a.traj_duration),
                               "--key", key_path, "--state", os.path.join(key_dir, "counter"),
                               "--lcm-url", ctl_url, "--prefix", prefix], capture_output=True, text=True, timeout=10)
        procs["goal"] = {"argv": goal.args, "exit_code": goal.returncode, "stdout": goal.stdout.strip(),
                         "stderr": goal.stderr.strip()}
        if goal.returncode != 0:
            raise RuntimeError("sbms-goal failed: " + goal.stderr.strip())
        t0 = time.monotonic()
        plant = start("plant", (sil_faults.fifo_prefix(a.sched_fifo, 78) if faults else [])
                      + plant_argv(a, bindir, plant_url, prefix)
                      + (["--faults", faults["path"]] if faults and faults["plant_faults"] else []))
        limit = float(a.duration) * (1.5 if a.mode == "realtime" else 20.0) + 30.0
        if a.pause_logger > 0.0:
            # a test of the accounting: the logger stops reading for a while (SIGSTOP)
            time.sleep(0.2)
            logger.p.send_signal(signal.SIGSTOP)
            time.sleep(a.pause_logger)
            logger.p.send_signal(signal.SIGCONT)
            procs["logger_paused_s"] = a.pause_logger
        if faults and faults["process"]:
            nodes = {"plant": plant, "controller": ctl, "logger": logger}
            sched = sil_faults.Schedule(faults, nodes, start, t0, float(a.duration))
            while True:
                now = time.monotonic() - t0
                sched.step(now)
                plant_restart_due = any(r[1] == "plant" for r in sched.restarts)
                if nodes["plant"].p.poll() is not None and not plant_restart_due:
                    break
                if now > limit:
                    nodes["plant"].stop()
                    ok = False
                    break
                nxt = sched.due()
                time.sleep(0.002 if nxt is None or nxt - now > 0.002 else max(nxt - now, 0.0))
            plant, ctl, logger = nodes["plant"], nodes["controller"], nodes["logger"]
            procs["process_faults"] = {"events": sched.events,
                                       "not_done": [e for e in sched.pending] + [
                                           {"target": r[1], "restart_at_s": r[0]} for r in sched.restarts]}
        elif plant.wait(limit) is None:
            plant.stop()
            ok = False
        procs["wall_s"] = time.monotonic() - t0
        if ctl.wait(1.0 if faults else 10.0) is None:
            ctl.stop()
            if faults and ctl.p.returncode == 0:
                # the plant's final state can be lost on the faulted channel: the controller
                # then waits for it; stopping it here is expected, not a failure
                procs["controller_stopped_after_plant"] = ctl.killed
                ctl.killed = None
            else:
                ok = False
        # no pause needed: sbms-lcm-log drains its socket after SIGTERM until 200 ms pass
        # without a message (tools/tests/test_inputs.py checks it)
        for p in (relay, plant_logger, logger):
            if p is None:
                continue
            p.stop(grace_s=12.0)
            if p.killed == "SIGTERM":
                p.killed = None            # the normal way to end a logger or the relay
    except Exception as exc:                # noqa: BLE001 - reported, and everything stopped
        procs["error"] = str(exc)
        ok = False
    finally:
        for p in started:
            p.stop()
        if key_dir is not None:
            shutil.rmtree(key_dir, ignore_errors=True)   # the run's key does not outlive it
    if sched is not None:
        procs["killed"] = sched.reports()
    for p in started:
        if sched is None or all(p is not k["proc"] for k in sched.killed):
            procs[p.name] = p.report()
    for name in ("plant", "controller", "logger"):
        if name not in procs and sched is not None:
            procs[name] = [k for k in procs["killed"] if k["target"] == name][-1]
    if a.pingpong and a.mode == "lockstep" and not faults:
        procs["pingpong"] = run_pingpong(bindir, url, prefix + "PP_", int(float(a.duration) * float(a.rate)))
        procs["compute_reference"] = run_compute_reference(a, bindir)
    # the log is part of the result: a logger that failed to write, was killed, or saw seq
    # gaps (messages lost on the way to it) makes the run not ok -- except the gaps the
    # injector made on purpose (its drops, and what it reordered)
    logger_killed = sched is not None and any(k["target"] == "logger" for k in sched.killed)
    if logger_killed:
        procs["log_complete"] = False
        procs["log_incomplete_reason"] = "the logger was killed (process fault)"
    checked = ("plant", "controller") + (("logger",) if a.logger == "sbms-lcm-log" else ())
    if faults:
        checked += ("injector", "plant_side_logger")

    def fine(k):
        r = procs.get(k)
        if not isinstance(r, dict):
            return False
        if r["stopped_by"] is not None:
            return False
        if r["exit_code"] == 0:
            return True
        return faults is not None and k.endswith("logger") and r["exit_code"] == 1 and gaps_explained(r, procs)

    if faults and isinstance(procs.get("logger"), dict) and procs["logger"].get("exit_code") == 1:
        procs["log_gaps_explained_by_injector"] = gaps_explained(procs["logger"], procs)
    procs["ok"] = ok and not logger_killed and all(fine(k) for k in checked if k in procs)
    return procs


def gaps_explained(logger_report, procs):
    """True if a logger's only complaint is seq gaps the injector accounts for: per channel,
    missing <= the injector's drops + what arrived out of order, or any gap where the
    injector corrupted, delayed or reordered (reconcile.py balances the arrivals there);
    none elsewhere."""
    s = logger_report.get("summary") or {}
    if not s or s.get("write_errors"):
        return False
    inj = ((procs.get("injector") or {}).get("summary") or {}).get("injector") or {}
    for ch, v in (s.get("seq") or {}).items():
        missing = int(v.get("missing", 0) or 0)
        if missing == 0:
            continue
        if ch not in inj:
            return False
        if any(int(inj[ch].get(k, 0) or 0) for k in ("corrupted", "delayed", "reordered")):
            # a flipped seq bit is a jump of up to 2^63, an overtaken message a gap that fills
            # later: the seq says nothing here; the reconciliation balances what arrived
            continue
        if missing > int(inj[ch].get("dropped", 0)) + int(v.get("reordered", 0) or 0):
            return False
    return True


def inproc_argv(a, bindir, log_path=None):
    """sbms-sil for the same scenario (plant and controller in one process)."""
    argv = [bindir / "sbms-sil", "--model", a.model, "--plant-model", a.plant_model, "--duration", a.duration,
            "--rate", a.rate, "--substeps", a.substeps, "--goal", a.goal, "--traj-duration", a.traj_duration]
    if log_path is not None:
        argv += ["--log", log_path, "--prefix", "SIL_"]
    if a.gains:
        kp, kv = a.gains.split(",")[:2] if "," in a.gains else (a.gains, None)
        argv += ["--kp", kp] + (["--kv", kv] if kv else [])
    else:
        argv += ["--wn", a.wn]
    if a.zero_momentum:
        argv += ["--zero-momentum"]
    return argv


def run_compute_reference(a, bindir):
    """The same exchanges without any transport (sbms-sil, no log): the compute per
    exchange that a lockstep run over LCM adds to the bare round trip."""
    p = Proc("compute", inproc_argv(a, bindir))
    if p.wait(float(a.duration) * 20 + 60) is None:
        p.stop()
    return p.report()


def run_pingpong(bindir, url, prefix, count):
    pong = Proc("pong", [bindir / "sbms-lcm-pingpong", "--role", "pong", "--lcm-url", url, "--prefix", prefix])
    time.sleep(0.1)
    ping = Proc("ping", [bindir / "sbms-lcm-pingpong", "--role", "ping", "--lcm-url", url, "--prefix", prefix,
                         "--count", max(count, 1000)])
    if ping.wait(120.0) is None:
        ping.stop()
    if pong.wait(5.0) is None:
        pong.stop()
    return {"ping": ping.report(), "pong": pong.report()}


# ---- the outer part ---------------------------------------------------------------------

def scenario_of(a):
    return {"name": a.name, "paper": "seed paper Sec. III: q0 = 0 -> q_d, quintic, computed torque (eq. 8)",
            "mode": a.mode, "model": a.model, "plant_model": a.plant_model,
            "goal_rad": [float(x) for x in a.goal.split(",")], "q0_rad": "zero",
            "traj_duration_s": float(a.traj_duration), "duration_s": float(a.duration),
            "rate_hz": float(a.rate), "plant_dt_s": 1.0 / (float(a.rate) * int(a.substeps)),
            "plant_substeps": int(a.substeps),
            "gains": ({"kp_kv": a.gains} if a.gains else {"wn_rad_s": float(a.wn), "kp": float(a.wn) ** 2,
                                                          "kv": 2 * float(a.wn)}),
            "base_twist_for_cstar": "zero momentum" if a.zero_momentum else "measured",
            "controller_bin": a.controller_bin if a.mode != "inproc" else None}


def run_inproc(a, run_dir):
    p = Proc("inproc", inproc_argv(a, Path(a.bin_dir), run_dir / f"{a.name}.lcmlog"))
    if p.wait(float(a.duration) * 20 + 60) is None:
        p.stop()
    rep = p.report()
    log_complete = (rep["summary"] or {}).get("log_complete", False)
    return {"mode": "inproc", "inproc": rep,
            "ok": rep["exit_code"] == 0 and rep["stopped_by"] is None and log_complete is True,
            "plant": {"summary": (rep["summary"] or {}).get("plant")},
            "controller": {"summary": (rep["summary"] or {}).get("controller")}}


def transport_comparison(log, procs):
    """Lockstep exchange rate vs the bare ping-pong measured right after it.

    sil_exchanges_per_s: states the controller answered / the wall time between the first
    and the last state it received (its own CLOCK_MONOTONIC); sil_over_pingpong: that rate
    over the ping-pong's round trips per second. Each exchange also computes (plant step,
    control law, encode/decode): compute_us_per_exchange is that cost without transport
    (sbms-sil in the same namespace, same scenario), and sil_transport_over_pingpong =
    ping-pong round trip / (SIL exchange period - compute), the transport's share."""
    out = {}
    ctl = (procs.get("controller") or {}).get("summary") or {}
    if ctl.get("state_span_s") and ctl.get("states_received", 0) > 1:
        out["sil_exchanges_per_s"] = (ctl["states_received"] - 1) / ctl["state_span_s"]
    pp = ((procs.get("pingpong") or {}).get("ping") or {}).get("summary")
    if pp:
        out["pingpong_round_trips_per_s"] = pp.get("rate_hz")
        out["pingpong_rtt_us"] = pp.get("rtt_us")
        out["pingpong_bytes"] = [pp.get("ping_bytes"), pp.get("pong_bytes")]
        if out.get("sil_exchanges_per_s") and pp.get("rate_hz"):
            out["sil_over_pingpong"] = out["sil_exchanges_per_s"] / pp["rate_hz"]
    ref = ((procs.get("compute_reference") or {}).get("summary")) or {}
    if ref.get("exchanges") and ref.get("wall_s") and out.get("sil_over_pingpong"):
        c_us = ref["wall_s"] / ref["exchanges"] * 1e6
        period_us = 1e6 / out["sil_exchanges_per_s"]
        out["compute_us_per_exchange"] = c_us
        out["inproc_realtime_factor"] = ref.get("realtime_factor")
        if period_us > c_us:
            out["sil_transport_over_pingpong"] = (1e6 / pp["rate_hz"]) / (period_us - c_us)
    return out


# ---- options and models: checked before anything slow ---------------------------------

EXIT_USAGE = 2

DURATION_MAX_S = 1e6
RATE_RANGE_HZ = (1.0, 1e6)
SUBSTEPS_MAX = 10000
WN_MAX_RAD_S = 1e4           # Kp = wn^2 <= 1e8, the controller's range (sbms-sil --help)
KP_MAX = 1e8
KV_MAX = 2e4


class UsageError(Exception):
    """A bad option, value or model: one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    """argparse, but a bad option is one line on stderr ("sil: ..."), exit status 2."""

    def error(self, message):
        print(f"sil: {message}", file=sys.stderr)
        sys.exit(EXIT_USAGE)


def _finite(text):
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if x != x or x in (float("inf"), float("-inf")):
        raise argparse.ArgumentTypeError(f"'{text}' is not a finite number")
    return x


def _ranged(lo, hi, unit, lo_open=False):
    """An argparse type: a finite number in [lo, hi] ((lo, hi] with lo_open), kept as text."""
    def check(text):
        x = _finite(text)
        if not ((x > lo if lo_open else x >= lo) and x <= hi):
            raise argparse.ArgumentTypeError(
                f"{x:g} outside the range {'(' if lo_open else '['}{lo:g}, {hi:g}] {unit}".rstrip())
        return text
    check.__name__ = "value"
    return check


def _substeps(text):
    try:
        k = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not an integer") from None
    if not 1 <= k <= SUBSTEPS_MAX:
        raise argparse.ArgumentTypeError(f"{k} outside the range [1, {SUBSTEPS_MAX}]")
    return text


def _number_list(text):
    parts = text.split(",")
    try:
        return [_finite(p) for p in parts]
    except argparse.ArgumentTypeError as exc:
        raise argparse.ArgumentTypeError(f"'{text}': {exc}") from None


def _gains(text):
    v = _number_list(text)
    if len(v) > 2:
        raise argparse.ArgumentTypeError(f"'{text}': expected KP[,KV]")
    _ranged(0.0, KP_MAX, "1/s^2")(repr(v[0]))
    if len(v) == 2:
        _ranged(0.0, KV_MAX, "1/s")(repr(v[1]))
    return text


def _goal(text):
    _number_list(text)
    return text


def check_model(path, bin_dir):
    """The model's n, after the C loader (the authority, through sbms-eval on an empty
    input) has accepted the file; UsageError with the loader's one-line reason if not."""
    p = Path(path)
    if not p.is_file():
        raise UsageError(f"{path}: " + ("no such file" if not p.exists() else "not a regular file"))
    evaluator = Path(bin_dir) / "sbms-eval"
    if os.access(evaluator, os.X_OK):
        r = subprocess.run([evaluator, "--model", p], input="", capture_output=True, text=True, timeout=30)
        if r.returncode != 0:
            lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
            msg = lines[0] if lines else f"rejected (sbms-eval exit {r.returncode})"
            raise UsageError(msg.removeprefix("sbms-eval: "))
    try:
        with open(p) as f:
            return len(json.load(f)["links"])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise UsageError(f"{path}: {exc}") from None


def check_scenario(a):
    """Models and the goal's size; UsageError naming the option and the reason."""
    n = check_model(a.model, a.bin_dir)
    n_plant = check_model(a.plant_model, a.bin_dir) if a.plant_model != a.model else n
    if n_plant != n:
        raise UsageError(f"--plant-model: {a.plant_model} has n = {n_plant}, --model {a.model} has n = {n}")
    goal = _number_list(a.goal)
    if len(goal) != n:
        raise UsageError(f"--goal: {len(goal)} values, the model {a.model} has n = {n} joints")


def scenario_run(a):
    """--scenario-run: the faults file's "run" and first goal replace the options they name."""
    path = sil_faults.resolve(a.faults)
    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise sil_faults.FaultsError(f"--faults {path}: {exc}") from None
    run = doc.get("run") if isinstance(doc, dict) else None
    goals = doc.get("goals") if isinstance(doc, dict) else None
    if not isinstance(run, dict) or not isinstance(goals, list) or not goals or not isinstance(goals[0], dict):
        raise sil_faults.FaultsError(f"--faults {path}: --scenario-run needs a \"run\" object and a \"goals\" array")
    try:
        a.model = str(REPO_DIR / run["model"])
        a.plant_model = str(REPO_DIR / run["plant_model"]) if run.get("plant_model") else a.model
        a.rate = _ranged(*RATE_RANGE_HZ, "Hz")(repr(float(run.get("rate_hz", 1000))))
        a.wn = _ranged(0.0, WN_MAX_RAD_S, "rad/s", lo_open=True)(repr(float(run.get("wn", 20))))
        a.gains = ""
        a.duration = _ranged(0.0, DURATION_MAX_S, "s", lo_open=True)(repr(float(run["duration_s"])))
        a.goal = ",".join(repr(float(x)) for x in goals[0]["q"])
        a.traj_duration = _ranged(0.0, DURATION_MAX_S, "s", lo_open=True)(repr(float(goals[0]["duration"])))
    except (KeyError, TypeError, ValueError, argparse.ArgumentTypeError) as exc:
        raise sil_faults.FaultsError(f"--faults {path}: run or goals[0]: {exc}") from None
    a.scenario_goals_ignored = len(goals) - 1
    if a.mode == "scenario":
        # lockstep where the file allows it: the plant waits for each command, so only a
        # lossless channel (no transport fault, no killed node) can be flown that way, and
        # then the run is deterministic (bit-identical to sbms-sil --scenario in-process)
        tr = doc.get("transport") or {}
        lossy = any(tr.get(k) for k in ("state", "command")) or bool(doc.get("process"))
        a.mode = "realtime" if lossy else "lockstep"


def parse_args(argv):
    ap = _Parser(prog="python -m sbms_tools.sil", description=__doc__.split("\n")[0])
    ap.add_argument("--name", default="paper")
    ap.add_argument("--mode", choices=("lockstep", "realtime", "inproc", "scenario"), default="lockstep",
                    help="scenario (with --faults FILE --scenario-run): lockstep when the file has no "
                         "transport or process fault, else realtime")
    ap.add_argument("--duration", default="12", type=_ranged(0.0, DURATION_MAX_S, "s", lo_open=True),
                    help="simulated time (s), (0, 1e6]")
    ap.add_argument("--traj-duration", default="10", type=_ranged(0.0, DURATION_MAX_S, "s", lo_open=True),
                    help="motion time of the goal (s), (0, 1e6]")
    ap.add_argument("--rate", default="1000", type=_ranged(*RATE_RANGE_HZ, "Hz"),
                    help="control rate (Hz), [1, 1e6]")
    ap.add_argument("--substeps", default="1", type=_substeps, help="plant steps per control period, 1..10000")
    ap.add_argument("--wn", default="20", type=_ranged(0.0, WN_MAX_RAD_S, "rad/s", lo_open=True),
                    help="gains Kp = wn^2, Kv = 2 wn (rad/s), (0, 1e4]")
    ap.add_argument("--gains", default="", type=lambda t: _gains(t) if t else t,
                    help="KP[,KV] instead of --wn; KP in [0, 1e8] 1/s^2, KV in [0, 2e4] 1/s")
    ap.add_argument("--model", default=str(REPO_DIR / "models" / "table1.json"))
    ap.add_argument("--plant-model", default=None, help="default: --model")
    ap.add_argument("--goal", default=PAPER_GOAL, type=_goal, help="q_goal (rad), n values")
    ap.add_argument("--zero-momentum", action="store_true", help="controller assumes zero momentum")
    ap.add_argument("--sched-fifo", action="store_true",
                    help="controller tries SCHED_FIFO (the default in realtime mode)")
    ap.add_argument("--sched-other", action="store_true",
                    help="realtime mode: the controller stays SCHED_OTHER")
    ap.add_argument("--stale-cycles", type=int, default=None, choices=range(1, 1001), metavar="K",
                    help="the controller's stale-state limit in periods (its default: 3); a shared "
                         "machine's scheduling jitter can exceed 3 ms in real time")
    ap.add_argument("--logger", choices=("sbms-lcm-log", "lcm-logger"), default="sbms-lcm-log",
                    help="the logger process (lcm-logger drops messages at lockstep rates)")
    ap.add_argument("--telemetry-port", choices=("shared", "separate"), default="shared",
                    help="telemetry on the state/command port (default) or on its own port that only "
                         "the logger hears (measured slower here, see the module doc)")
    ap.add_argument("--no-pingpong", dest="pingpong", action="store_false")
    ap.add_argument("--no-plots", dest="plots", action="store_false")
    ap.add_argument("--runs-dir", default=str(REPO_DIR / "runs"))
    ap.add_argument("--bin-dir", default=str(BIN_DIR), help="the programs (default: $SBMS_BIN_DIR or build/host/bin)")
    ap.add_argument("--gen-py", default=str(GEN_PY), help="the lcm-gen Python types (default: $SBMS_GEN_PY or build/host/gen/py)")
    ap.add_argument("--controller-bin", default=None,
                    help="the controller node to run (default: <bin-dir>/sbms-controller), e.g. "
                         "sbms-controller-float; lockstep and realtime only")
    ap.add_argument("--faults", default=None,
                    help="off-nominal run (--mode realtime): a scenario file or NAME of "
                         "tests/scenarios/NAME.json with transport faults (through sbms-fault-relay) "
                         "and process faults (sil_faults.py)")
    ap.add_argument("--scenario-run", action="store_true",
                    help="with --faults: fly the file's own \"run\" (model, plant_model, rate_hz, wn, "
                         "duration_s) and its first goal (q, duration) instead of these options "
                         "(`make sil SIL_SCENARIO=NAME`)")
    ap.add_argument("--quiet", action="store_true")
    ap.add_argument("--no-aims", dest="aims", action="store_false",
                    help="tests of the plumbing: ok judges the processes and the accounting only, "
                         "not the run's aims (sil_aims.py)")
    ap.add_argument("--pause-logger", type=float, default=0.0,
                    help="tests of the accounting: SIGSTOP the logger this long (s) 0.2 s into the run")
    ap.add_argument("--logger-recv-buf", type=int, default=0,
                    help="tests of the accounting: the logger's socket receive buffer (bytes)")
    # internal: the part inside the namespace
    ap.add_argument("--inside", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--url", help=argparse.SUPPRESS)
    ap.add_argument("--prefix", help=argparse.SUPPRESS)
    ap.add_argument("--run-dir", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.mode == "scenario" and not a.scenario_run:
        ap.error("--mode scenario needs --faults FILE --scenario-run")
    if a.scenario_run:
        if a.faults is None:
            ap.error("--scenario-run needs --faults FILE")
        try:
            scenario_run(a)
        except sil_faults.FaultsError as exc:
            ap.error(str(exc))
    if a.plant_model is None:
        a.plant_model = a.model
    if a.controller_bin is not None and a.mode == "inproc":
        ap.error("--controller-bin needs --mode lockstep or realtime (inproc runs sbms-sil's own controller)")
    if a.controller_bin is None:
        a.controller_bin = str(Path(a.bin_dir) / "sbms-controller")
    elif not os.access(a.controller_bin, os.X_OK):
        ap.error(f"--controller-bin {a.controller_bin}: not an executable (not built?)")
    for k in ("model", "plant_model", "bin_dir", "gen_py", "runs_dir", "controller_bin"):
        setattr(a, k, str(Path(getattr(a, k)).resolve()))
    if not a.inside:
        try:
            check_scenario(a)
            if a.faults is not None:
                sil_faults.load(a.faults, a.mode)
        except (UsageError, sil_faults.FaultsError) as exc:
            ap.error(str(exc))
    return a


def run(argv=None):
    """Runs one SIL; returns (exit status, run directory, summary dict or None)."""
    a = parse_args(argv)
    if a.inside:
        procs = run_inside(a)
        with open(Path(a.run_dir) / "processes.json", "w") as f:
            json.dump(procs, f, indent=2, default=str)
        return (0 if procs["ok"] else 1), Path(a.run_dir), None

    run_dir = Path(a.runs_dir) / a.name
    run_dir.mkdir(parents=True, exist_ok=True)
    for old in list(run_dir.glob("*.lcmlog")) + list(run_dir.glob("*.png")) + \
            [run_dir / "summary.json", run_dir / "processes.json"]:
        if old.exists():
            old.unlink()

    if a.mode == "inproc":
        procs = run_inproc(a, run_dir)
        with open(run_dir / "processes.json", "w") as f:
            json.dump(procs, f, indent=2, default=str)
    else:
        try:
            prefix_cmd = unshare_prefix()
        except NamespaceError as exc:
            print(f"sil: {exc}; multi-process SIL runs need one (try --mode inproc)", file=sys.stderr)
            return EXIT_NO_NAMESPACE, run_dir, None
        # below the kernel's ephemeral range (32768-60999): a node's send socket binds an
        # ephemeral port without SO_REUSEADDR, and one that drew the run's port would keep
        # every later node from binding it ("bind: Address already in use")
        port = random.SystemRandom().randint(20000, 32000)
        prefix = f"SIL{os.getpid()}_{random.SystemRandom().randrange(16 ** 6):06x}_"
        # ttl=0: never beyond this host; a 4 MB receive buffer so that a logger that loses
        # the CPU for a while (lockstep runs at tens of kHz) does not drop messages
        url = f"udpm://{MCAST_GROUP}:{port}?ttl=0&recv_buf_size={RECV_BUF_BYTES}"
        inner = [sys.executable, "-m", "sbms_tools.sil", "--inside", "--url", url, "--prefix", prefix,
                 "--run-dir", str(run_dir)] + [x for x in (argv if argv is not None else sys.argv[1:])]
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join([str(REPO_DIR / "tools")] +
                                            [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
        limit = float(a.duration) * 30 + 300
        try:
            r = subprocess.run(prefix_cmd + inner, env=env, timeout=limit)
        except subprocess.TimeoutExpired:
            print("sil: the namespaced run did not finish in time", file=sys.stderr)
            return 1, run_dir, None
        if not (run_dir / "processes.json").exists():
            print(f"sil: the namespaced run failed (status {r.returncode})", file=sys.stderr)
            return 1, run_dir, None
        with open(run_dir / "processes.json") as f:
            procs = json.load(f)

    # analysis, outside the namespace
    from .lcmlog import read_log
    from .model import load as load_model
    from .plots import make_plots
    from .summary import summarize

    log_path = run_dir / f"{a.name}.lcmlog"
    if not log_path.exists():
        print(f"sil: no log was written ({procs.get('error', 'see processes.json')})", file=sys.stderr)
        return 1, run_dir, None
    try:
        log = read_log(log_path, prefix=None, gen_py=a.gen_py)
    except Exception as exc:                # noqa: BLE001 - a killed logger leaves a cut log
        if procs.get("log_complete") is not False:
            raise
        print(f"sil: the log is incomplete ({procs.get('log_incomplete_reason')}) and cannot be read: {exc}",
              file=sys.stderr)
        return 1, run_dir, None
    model = load_model(a.model)
    summary, series = summarize(log, model, scenario_of(a), procs, details=True)
    if a.faults is not None:
        summary["injector"] = ((procs.get("injector") or {}).get("summary")) or None
        summary["process_faults"] = procs.get("process_faults")
        summary["netem"] = procs.get("netem")
        if procs.get("log_gaps_explained_by_injector"):
            # every message that reached the logger is in the file; the seq gaps it saw are
            # the relay's drops (counted there), not a loss on the way to the log
            lg = summary.setdefault("messages", {}).setdefault("log", {})
            lg["complete"] = True
            lg["seq_gaps_explained_by_injector"] = True
        if procs.get("log_complete") is False:
            lg = summary.setdefault("messages", {}).setdefault("log", {})
            lg["complete"] = False
            lg["incomplete_reason"] = procs.get("log_incomplete_reason")
    if a.mode != "inproc":
        summary["transport"] = transport_comparison(log, procs)
    summary["clean_shutdown"] = {k: {"exit_code": procs[k].get("exit_code"), "stopped_by": procs[k].get("stopped_by")}
                                 for k in ("plant", "controller", "logger", "inproc") if isinstance(procs.get(k), dict)
                                 and "exit_code" in procs[k]}
    # every message accounted for, from the counters of different processes and the log
    from .reconcile import reconcile
    try:
        rec = reconcile(run_dir, a.gen_py)
    except Exception as exc:                # noqa: BLE001 - a run that cannot be reconciled is not ok
        rec = {"unaccounted": None, "ok": False, "problems": [f"reconciliation failed: {exc}"]}
    summary["reconciliation"] = rec
    summary["accounting_ok"] = bool(procs.get("ok")) and bool(rec.get("ok"))
    # ok = the processes and the accounting are, and the run met its aims (sil_aims.py)
    from . import sil_aims
    summary["command_contract"] = sil_aims.command_contract(log, model)
    status_, text_ = sil_aims.goal_verdict(procs)
    summary["goal_verdict"] = {"status": status_, "text": text_}
    summary["aims"] = None if not a.aims else sil_aims.evaluate(summary, procs, faults=a.faults is not None)
    if a.aims and a.scenario_run:
        doc = json.loads(Path(sil_faults.resolve(a.faults)).read_text())
        extra, skipped = sil_aims.scenario_aims(doc, procs, lockstep=a.mode == "lockstep")
        if a.mode == "lockstep":
            extra += sil_aims.same_as_inproc(sil_faults.resolve(a.faults), procs, run_dir / "inproc-check",
                                             Path(a.bin_dir))
        summary["aims"] += extra
        summary["aims_not_judged"] = skipped
        summary["scenario_goals_ignored"] = a.scenario_goals_ignored
    summary["ok"] = summary["accounting_ok"] and all(x["ok"] for x in summary["aims"] or [])
    with open(run_dir / "summary.json", "w") as f:
        json.dump(summary, f, indent=2)
    if a.plots:
        make_plots(log, model, series, run_dir)
    if not a.quiet:
        print_report(run_dir, summary)
    return (0 if summary["ok"] else 1), run_dir, summary


def print_report(run_dir, s):
    tr = s.get("tracking") or {}
    mom, en, tim = s["momentum"], s["energy"], s["timing"]
    lines = [f"sil: {run_dir}/ ({s['scenario']['mode']}, {s['duration_s']:.3f} s simulated, ok={s['ok']})",
             f"  tracking: max along trajectory {tr.get('max_along_trajectory_all_rad', float('nan')):.3g} rad, "
             f"final {tr.get('final_all_rad', float('nan')):.3g} rad",
             f"  base: attitude change {s['base']['attitude_change_final_rad']:.4f} rad, "
             f"position change {s['base']['position_change_final_m']:.4f} m",
             f"  momentum drift (rel. to largest link): linear {mom['linear_drift_rel']:.3g}, "
             f"angular {mom['angular_drift_rel']:.3g}; energy balance {en['balance_error_max_J']:.3g} J",
             f"  controller compute p50/p99/max {_fmt(tim.get('compute_us'))} us, "
             f"lateness {_fmt(tim.get('lateness_us'))} us, overruns {tim.get('overruns')}"]
    f = s.get("faults") or {}
    lines.append(f"  modes {f.get('commands_per_mode')}, faults seen {f.get('command_faults_seen')}, "
                 f"saturated commands {f.get('saturated_commands')}")
    lg = (s.get("messages") or {}).get("log")
    if lg:
        lines.append(f"  log: {lg.get('events')} events written, complete={lg.get('complete')}, "
                     f"write errors {lg.get('write_errors')}, seq gaps {lg.get('seq_missing', '-')}")
    rec = s.get("reconciliation") or {}
    lines.append(f"  reconciliation: unaccounted {rec.get('unaccounted')}, health mismatches "
                 f"{rec.get('health_mismatches')}" + "".join(f"\n    {p}" for p in rec.get("problems", [])))
    inj = ((s.get("injector") or {}).get("injector")) or {}
    for ch, c in sorted(inj.items()):
        lines.append(f"  injector {ch}: sent {c.get('sent')}, delivered {c.get('delivered')}, dropped "
                     f"{c.get('dropped')}, duplicated {c.get('duplicated')}, corrupted {c.get('corrupted')}")
    for e in ((s.get("process_faults") or {}).get("events")) or []:
        lines.append(f"  process fault: {e['event']} {e['target']} at {e['t_s']:.3f} s")
    from . import sil_aims
    lines += sil_aims.lines(s.get("aims") or [], (s.get("goal_verdict") or {}).get("text", "-"))
    if s.get("aims") is None:
        lines.append("  aims: not judged (--no-aims)")
    for k, why in (s.get("aims_not_judged") or {}).items():
        lines.append(f"  aim {k}: not judged over UDP" + (f" ({why})" if why else ""))
    if s.get("scenario_goals_ignored"):
        lines.append(f"  goals after the first: {s['scenario_goals_ignored']} not sent (one goal over UDP)")
    rates = s.get("rates", {})
    if rates.get("realtime_factor"):
        lines.append(f"  real-time factor {rates['realtime_factor']:.1f}x")
    t = s.get("transport") or {}
    if t.get("sil_exchanges_per_s") and s["scenario"]["mode"] == "lockstep":
        lines.append(f"  lockstep exchanges {t['sil_exchanges_per_s']:.0f}/s"
                     + (f", bare ping-pong {t['pingpong_round_trips_per_s']:.0f}/s "
                        f"({100 * t['sil_over_pingpong']:.0f} %)" if t.get("sil_over_pingpong") else ""))
        if t.get("compute_us_per_exchange"):
            lines.append(f"  compute per exchange {t['compute_us_per_exchange']:.1f} us (in-process "
                         f"{t.get('inproc_realtime_factor', 0):.0f}x real time); transport alone "
                         f"{100 * t.get('sil_transport_over_pingpong', float('nan')):.0f} % of the ping-pong")
    failed = [x["aim"] for x in s.get("aims") or [] if not x["ok"]]
    if not s.get("accounting_ok", True):
        failed.append("processes or accounting (processes.json, reconciliation)")
    lines.append(f"sil: ok={s['ok']}" + (f": failed: {'; '.join(failed)}" if failed else ": every aim met"))
    print("\n".join(lines))


def _fmt(st):
    if not st:
        return "-"
    return f"{st['p50']:.3g}/{st['p99']:.3g}/{st['max']:.3g}"


def main(argv=None):
    status, _, _ = run(argv)
    return status


if __name__ == "__main__":
    sys.exit(main())
