"""Off-nominal multi-process SIL: transport faults through sbms-fault-relay, process faults
(a node killed and restarted), for `python -m sbms_tools.sil --faults FILE`.

The faults file is a scenario in the format of tests/scenarios/ (sim/fault.h). Used here:
  "transport": {"state": NET, "command": NET}   the relay's two channels (sim/fault.h);
  "process": [{"target": "controller"|"plant"|"logger", "t": S, "restart_after": D}, ...]
      SIGKILL the node S seconds of wall time after the plant started; start it again
      (same command line) D s later (omitted or null: never). A restarted plant runs for
      what is left of --duration. The logger cannot be restarted (its log would be
      overwritten): a run whose logger was killed has an incomplete log and is not ok;
  "netem": "delay 1ms loss 1%"   extra loopback impairment with `tc qdisc ... netem` where
      the kernel has netem (tested inside the namespace; this one has none);
  "seed": N.
  "faults": [...]   sensor, actuator and payload faults: given to sbms-plant --faults (the
      plant applies them on its simulated time); transport.flood is not injected over UDP
      (exit status 2).
Other keys ("name", "description", "verifies", "run", "goals", "expect", ...) are allowed;
the run's parameters come from sil's options, or with --scenario-run (`make sil
SIL_SCENARIO=NAME`) from the file's "run" and its first goal. Times: the relay's stall windows and the
plant's faults count from the plant's first state (its simulated time 0); the process
faults from the plant's start on the wall clock (the same instant within milliseconds).

Topology with a faults file (inside the run's namespace): the plant on udpm port P, the
telemetry on P+1 (only with --telemetry-port separate), the controller on P+2; the relay
subscribes <prefix>SBMS_STATE on P and republishes it on P+2, <prefix>SBMS_COMMAND the
other way. The logger (<name>.lcmlog, the one the summary reads) hears the controller's
port (states as the controller got them, commands as it sent them, telemetry, goals); a
second logger hears the plant's port (<name>.plant-side.lcmlog: states as sent, commands
as the plant got them).
"""

import json
import shutil
import signal
import subprocess
import time
from pathlib import Path

REPO_DIR = Path(__file__).resolve().parents[2]
SCENARIO_DIR = REPO_DIR / "tests" / "scenarios"

TARGETS = ("controller", "plant", "logger")
TOP_KEYS = {"name", "description", "seed", "run", "goals", "faults", "expect", "transport", "process", "netem",
            "fault", "mode", "expected", "verifies", "sil_args"}


class FaultsError(Exception):
    """A bad faults file: one line naming the field (exit status 2)."""


def resolve(name_or_path):
    """A path, or NAME for tests/scenarios/NAME.json."""
    p = Path(name_or_path)
    if p.is_file():
        return p.resolve()
    q = SCENARIO_DIR / f"{name_or_path}.json"
    if q.is_file():
        return q.resolve()
    raise FaultsError(f"--faults {name_or_path}: no such file (nor {q})")


def load(name_or_path, mode):
    """The checked faults file as a dict with 'path', 'transport', 'process', 'netem', 'seed'."""
    path = resolve(name_or_path)
    try:
        with open(path) as f:
            doc = json.load(f)
    except (OSError, ValueError) as exc:
        raise FaultsError(f"--faults {path}: {exc}") from None
    if not isinstance(doc, dict):
        raise FaultsError(f"--faults {path}: not a JSON object")
    for k in doc:
        if k not in TOP_KEYS:
            raise FaultsError(f"--faults {path}: {k}: unknown key")
    plant_faults = doc.get("faults") or []
    if not isinstance(plant_faults, list):
        raise FaultsError(f"--faults {path}: faults: must be an array")
    floods = [i for i, f in enumerate(plant_faults) if isinstance(f, dict) and f.get("type") == "transport.flood"]
    if floods:
        raise FaultsError(f"--faults {path}: faults[{floods[0]}]: transport.flood is not injected over UDP "
                          "(sbms-sil --scenario has it)")
    tr = doc.get("transport") or {}
    if not isinstance(tr, dict) or any(k not in ("state", "command") for k in tr):
        raise FaultsError(f"--faults {path}: transport: an object with state and/or command")
    procs = doc.get("process") or []
    if not isinstance(procs, list):
        raise FaultsError(f"--faults {path}: process: must be an array")
    out = []
    for i, e in enumerate(procs):
        where = f"--faults {path}: process[{i}]"
        if not isinstance(e, dict) or any(k not in ("target", "t", "restart_after") for k in e):
            raise FaultsError(f"{where}: an object with target, t, restart_after")
        if e.get("target") not in TARGETS:
            raise FaultsError(f"{where}.target: one of {', '.join(TARGETS)}")
        t = e.get("t")
        if not isinstance(t, (int, float)) or isinstance(t, bool) or not 0 <= t <= 1e6:
            raise FaultsError(f"{where}.t: a number of seconds in [0, 1e6]")
        d = e.get("restart_after")
        if d is not None and (not isinstance(d, (int, float)) or isinstance(d, bool) or not 0 < d <= 1e6):
            raise FaultsError(f"{where}.restart_after: a number of seconds in (0, 1e6], or null")
        if e["target"] == "logger" and d is not None:
            raise FaultsError(f"{where}.restart_after: the logger cannot be restarted (its log would be lost)")
        out.append({"target": e["target"], "t": float(t), "restart_after": None if d is None else float(d)})
    if mode != "realtime" and (any((tr.get(k) or {}) for k in tr) or out):
        raise FaultsError(f"--faults {path}: transport or process faults need --mode realtime (a lockstep plant "
                          "waits for each command, "
                          "so a lost message stops the run; in-process faults: sbms-sil --scenario)")
    netem = doc.get("netem")
    if netem is not None and not isinstance(netem, str):
        raise FaultsError(f"--faults {path}: netem: a string of tc netem parameters")
    seed = doc.get("seed", 1)
    return {"path": str(path), "transport": tr, "process": sorted(out, key=lambda e: e["t"]),
            "netem": netem, "seed": seed, "plant_faults": bool(plant_faults)}


def port_url(url, delta):
    """The same udpm URL on port + delta."""
    head, rest = url.rsplit(":", 1)
    port, query = rest.split("?", 1)
    return f"{head}:{int(port) + delta}?{query}"


def netem_probe():
    """Inside the namespace: (True, "") if `tc qdisc add dev lo root netem` works, else
    (False, why). Leaves no qdisc behind."""
    tc = shutil.which("tc")
    if tc is None:
        return False, "`tc` (iproute2) is not installed"
    r = subprocess.run([tc, "qdisc", "add", "dev", "lo", "root", "netem", "delay", "1ms"],
                       capture_output=True, text=True)
    if r.returncode != 0:
        return False, (r.stderr.strip().splitlines() or [f"exit {r.returncode}"])[-1]
    subprocess.run([tc, "qdisc", "del", "dev", "lo", "root"], capture_output=True, text=True)
    return True, ""


def netem_apply(params):
    """Inside the namespace: the loopback netem qdisc with these parameters; (ok, message)."""
    tc = shutil.which("tc")
    r = subprocess.run([tc, "qdisc", "add", "dev", "lo", "root", "netem"] + params.split(),
                       capture_output=True, text=True)
    return r.returncode == 0, r.stderr.strip()


def fifo_prefix(want, prio=79):
    """`chrt -f PRIO` where SCHED_FIFO is wanted and permitted (root), else nothing."""
    chrt = shutil.which("chrt")
    if not want or chrt is None:
        return []
    r = subprocess.run([chrt, "-f", str(prio), "true"], capture_output=True)
    return [chrt, "-f", str(prio)] if r.returncode == 0 else []


def relay_argv(bindir, plant_url, ctl_url, prefix, faults, sched_fifo=False):
    return fifo_prefix(sched_fifo) + [Path(bindir) / "sbms-fault-relay", "--plant-url", plant_url, "--controller-url", ctl_url,
            "--prefix", prefix, "--faults", faults["path"]]


def argv_with(argv, option, value):
    """argv with option's value replaced (the option must be present)."""
    out = list(argv)
    i = out.index(option)
    out[i + 1] = str(value)
    return out


class Schedule:
    """The process faults of a run, executed against the live Proc objects.

    nodes: {"controller": Proc, "plant": Proc, "logger": Proc}, replaced on restart;
    make(name, argv) starts a Proc. Every event is recorded in self.events (times in s
    after the plant's start, monotonic clock)."""

    def __init__(self, faults, nodes, make, t0, duration_s, plant_duration_opt="--duration"):
        self.pending = [dict(e) for e in faults["process"]]
        self.nodes = nodes
        self.make = make
        self.t0 = t0
        self.duration_s = duration_s
        self.plant_duration_opt = plant_duration_opt
        self.restarts = []          # (due time, target, argv)
        self.events = []
        self.killed = []            # the reports of the killed instances

    def due(self):
        """The next event time (s after t0), or None."""
        times = [e["t"] for e in self.pending] + [r[0] for r in self.restarts]
        return min(times) if times else None

    def step(self, now):
        """Runs every event due at now (s after t0)."""
        for e in [e for e in self.pending if e["t"] <= now]:
            self.pending.remove(e)
            p = self.nodes[e["target"]]
            alive = p.p.poll() is None
            if alive:
                p.p.send_signal(signal.SIGKILL)
                p.killed = "SIGKILL (process fault)"
                p.wait(5.0)
            self.events.append({"event": "kill", "target": e["target"], "t_s": time.monotonic() - self.t0,
                                "planned_t_s": e["t"], "pid": p.p.pid, "was_running": alive})
            self.killed.append({"target": e["target"], "proc": p})
            if e["restart_after"] is not None:
                self.restarts.append((e["t"] + e["restart_after"], e["target"], p.argv))
        for r in [r for r in self.restarts if r[0] <= now]:
            self.restarts.remove(r)
            _, target, argv = r
            if target == "plant":
                left = max(self.duration_s - (time.monotonic() - self.t0), 0.5)
                argv = argv_with(argv, self.plant_duration_opt, f"{left:.6f}")
            p = self.make(target, argv)
            self.nodes[target] = p
            self.events.append({"event": "restart", "target": target, "t_s": time.monotonic() - self.t0,
                                "planned_t_s": r[0], "pid": p.p.pid})

    def reports(self):
        return [{"target": k["target"], **k["proc"].report()} for k in self.killed]
