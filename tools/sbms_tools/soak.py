"""Long runs (`make soak`, not part of `make test`).

    python -m sbms_tools.soak sim  [--duration 3600] [--seed 1] [--out runs/soak-sim]
    python -m sbms_tools.soak real [--duration 600] [--seed 1] [--out runs/soak-real]

sim: sbms-sil --scenario on simulated time, with a scenario generated from the seed: random
  goals within the joint limits (feasible durations), and a random schedule of faults --
  stall windows on the state channel (each longer than the stale limit: a FAULT is
  expected in each), light command loss, sensor noise, a sensor glitch, actuator bias --
  over the whole run. The log goes through a FIFO to a streaming reader here (an hour at
  1 kHz would be gigabytes on disk); checked: resident memory (VmRSS of /proc/PID/status,
  sampled every 0.1 s of wall time) flat within 1 MiB after warm-up (the first 10 % of the samples),
  open file descriptors constant, no non-finite torque and none above the model's limit,
  every FAULT entry inside a window that explains it (a stall, up to 50 ms after its end),
  and each stall window answered by a FAULT.

real: python -m sbms_tools.sil --mode realtime at 1 kHz for --duration s of wall time in
  a private namespace, 1 % independent loss and 0.5 ms uniform jitter on the state channel
  through sbms-fault-relay. Reported: overruns, lateness p50/p99/max, FAULT entries against
  the number the stale limit implies for that loss and jitter (expected_fault_entries),
  tracking error.

Both write DIR/soak.json and print it; exit status 0 if every check passed, 1 if not.
"""

import argparse
import json
import math
import os
import random
import stat
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

REPO_DIR = Path(__file__).resolve().parents[2]
BIN_DIR = Path(os.environ.get("SBMS_BIN_DIR", REPO_DIR / "build" / "host" / "bin"))
MODEL = REPO_DIR / "models" / "table1.json"

FAULT = 3
PERIOD_S = 1e-3
STALE_CYCLES = 3                 # the controller's default stale limit (periods)
RECOVER = 10                     # fresh states to leave FAULT (default)


# ---- the expected FAULT rate of a lossy, jittery state stream --------------------------

def expected_fault_entries(n_states, p_drop, jitter_s, period_s=PERIOD_S, stale_cycles=STALE_CYCLES,
                           grid=2001):
    """Expected FAULT entries of the controller's watchdog over n_states states.

    The controller cycles every T = period_s at a phase independent of the plant's; the
    state k is received at r_k = k T + j_k, j_k uniform in [0, J] (J = jitter_s). A cycle at
    time c faults iff its newest state is older than L = stale_cycles T: c - r_last > L. After
    m consecutive losses between two received states the receive gap is G = (m + 1) T + d,
    d = j_next - j_prev (triangular on [-J, J]); a cycle lands in (r_prev + L, r_next) with
    probability min(1, max(0, G - L) / T) (uniform phase), and one run of losses gives at
    most one FAULT entry (recovery takes RECOVER fresh states, longer than any gap here).
    A run of exactly m losses starts at a given received state with probability
    p^m (1 - p); so E = n (1 - p) sum_m p^m (1 - p) P_fault(m).
    """
    T, L, J = period_s, stale_cycles * period_s, jitter_s

    def p_fault(m):
        if J <= 0:
            g = (m + 1) * T
            return min(1.0, max(0.0, g - L) / T)
        acc = 0.0
        for i in range(grid):               # d over [-J, J], triangular density (J - |d|) / J^2
            d = -J + 2 * J * i / (grid - 1)
            w = (J - abs(d)) / (J * J) * (2 * J / (grid - 1))
            g = (m + 1) * T + d
            acc += w * min(1.0, max(0.0, g - L) / T)
        return acc

    total = 0.0
    for m in range(1, 12):
        total += p_drop ** m * (1 - p_drop) * p_fault(m)
    return n_states * (1 - p_drop) * total, {m: p_fault(m) for m in range(1, 6)}


# ---- the in-process soak ---------------------------------------------------------------

def make_sim_scenario(seed, duration_s, model_path=MODEL):
    """A scenario dict: random goals within limits, a random fault schedule; and the list
    of the windows that must (and may) cause FAULT entries."""
    rng = random.Random(seed)
    with open(model_path) as f:
        links = json.load(f)["links"]
    n = len(links)
    goals = []
    n_goals = 16
    for i in range(n_goals):
        t = round(duration_s * i / n_goals + rng.uniform(0, duration_s / n_goals * 0.3), 3)
        q = []
        for ln in links:
            lo, hi = ln.get("limits", {}).get("q", [-3.0, 3.0])
            q.append(round(rng.uniform(0.25 * lo, 0.25 * hi), 4))
        # long enough to be feasible from anywhere in that box (the controller says if not)
        goals.append({"t": t, "q": q, "duration": round(rng.uniform(8.0, 15.0), 3)})
    stalls = []
    n_stalls = 8
    for i in range(n_stalls):
        # one stall in each eighth of the run, away from its ends; 10..200 ms long
        a = duration_s * (i + 0.2) / n_stalls
        b = duration_s * (i + 0.8) / n_stalls
        t0 = round(rng.uniform(a, b), 4)
        stalls.append([t0, round(t0 + rng.uniform(0.010, 0.200), 4)])
    faults = [
        {"type": "sensor.noise", "q_sigma": 1e-5, "qd_sigma": 1e-4},
        {"type": "actuator.bias", "tau": 0.05, "t0": round(duration_s * 0.3, 3), "t1": round(duration_s * 0.6, 3)},
        {"type": "sensor.glitch", "q": 0.002, "qd": 0.01, "t0": round(duration_s * 0.45, 3)},
        {"type": "transport.flood", "channel": "state", "rate_hz": 50, "kind": "mixed",
         "t0": round(duration_s * 0.7, 3), "t1": round(duration_s * 0.7 + min(60.0, duration_s * 0.05), 3)},
    ]
    scenario = {
        "name": f"soak-sim-{seed}",
        "description": "generated by python -m sbms_tools.soak sim",
        "seed": seed,
        "run": {"model": str(model_path), "duration_s": duration_s, "rate_hz": 1000, "wn": 20},
        "goals": goals,
        "faults": faults,
        "transport": {"state": {"jitter_s": 0.0002, "stalls": stalls, "stall_mode": "drop"},
                      "command": {"p_drop": 0.001}},
    }
    return scenario, {"stalls": stalls, "n": n, "tau_max": [ln.get("limits", {}).get("tau", 100.0) for ln in links]}


class LogScanner:
    """Reads an LCM event log from a stream and keeps what the soak checks, per command:
    FAULT entries (time), non-finite and out-of-limit torques. Nothing is stored per event."""

    SYNC = 0xEDA1DA01

    def __init__(self, command_channel, tau_max):
        self.channel = command_channel.encode()
        self.tau_max = tau_max
        self.events = 0
        self.commands = 0
        self.fault_entries = []      # utime (s) of each command that enters FAULT
        self.nonfinite = 0
        self.over_limit = 0
        self.max_abs_tau = 0.0
        self.last_mode = None
        self.error = None

    def scan(self, f):
        hdr = struct.Struct(">IqqII")
        n = len(self.tau_max)
        tau_fmt = struct.Struct(f">{n}d")
        try:
            while True:
                h = f.read(hdr.size)
                if len(h) < hdr.size:
                    return
                sync, _num, ts, clen, dlen = hdr.unpack(h)
                if sync != self.SYNC:
                    self.error = f"bad sync word at event {self.events}"
                    return
                ch = f.read(clen)
                data = f.read(dlen)
                self.events += 1
                if ch != self.channel or len(data) < 149:
                    continue
                self.commands += 1
                tau = tau_fmt.unpack_from(data, 44)
                mode = data[140]
                for j, x in enumerate(tau):
                    if not math.isfinite(x):
                        self.nonfinite += 1
                    elif abs(x) > self.tau_max[j] * (1 + 1e-12):
                        self.over_limit += 1
                    if math.isfinite(x) and abs(x) > self.max_abs_tau:
                        self.max_abs_tau = abs(x)
                if mode == FAULT and self.last_mode != FAULT:
                    self.fault_entries.append(struct.unpack_from(">q", data, 8)[0] * 1e-6)
                self.last_mode = mode
        except Exception as exc:        # noqa: BLE001 - reported in the result
            self.error = repr(exc)


def proc_sample(pid):
    """(VmRSS in kB, open file descriptors) of a live process, or None."""
    try:
        with open(f"/proc/{pid}/status") as f:
            rss = next(int(ln.split()[1]) for ln in f if ln.startswith("VmRSS:"))
        fds = len(os.listdir(f"/proc/{pid}/fd"))
        return rss, fds
    except (OSError, StopIteration, ValueError):
        return None


def soak_sim(duration_s, seed, out_dir):
    out_dir.mkdir(parents=True, exist_ok=True)
    scenario, info = make_sim_scenario(seed, duration_s)
    scn_path = out_dir / "scenario.json"
    with open(scn_path, "w") as f:
        json.dump(scenario, f, indent=1)
    fifo = out_dir / "log.fifo"
    if fifo.exists():
        fifo.unlink()
    os.mkfifo(fifo)
    prefix = "SOAK_"
    scanner = LogScanner(prefix + "SBMS_COMMAND", info["tau_max"])
    argv = [BIN_DIR / "sbms-sil", "--scenario", scn_path, "--log", fifo, "--prefix", prefix]
    t_start = time.monotonic()
    p = subprocess.Popen([str(x) for x in argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def reader():
        with open(fifo, "rb", buffering=1 << 20) as f:
            scanner.scan(f)
    th = threading.Thread(target=reader, daemon=True)
    th.start()
    samples = []
    while p.poll() is None:
        s = proc_sample(p.pid)
        if s is not None:
            samples.append((time.monotonic() - t_start,) + s)
        time.sleep(0.1)
    out, err = p.communicate()
    th.join(timeout=60)
    fifo.unlink()
    wall = time.monotonic() - t_start
    summary = None
    for ln in reversed(out.splitlines()):
        if ln.startswith("{"):
            summary = json.loads(ln)
            break
    res = {"kind": "sim", "seed": seed, "duration_s": duration_s, "wall_s": wall, "exit_code": p.returncode,
           "stderr_tail": err.splitlines()[-5:], "events": scanner.events, "commands": scanner.commands,
           "scan_error": scanner.error, "samples": len(samples)}
    checks = {}
    # warm-up: the first 10 % of the samples, and at least the first 0.5 s of wall time
    warm = [x for x in samples[len(samples) // 10:] if x[0] >= 0.5]
    if len(warm) < 3:
        res["note"] = "run too short for the memory check (fewer than 3 samples after warm-up)"
        checks["rss_flat_within_1MiB"] = None
        checks["fds_constant"] = len({x[2] for x in samples[1:]}) <= 1
    else:
        rss = [s[1] for s in warm]
        fds = sorted({s[2] for s in samples[1:]}) if len(samples) > 1 else []
        res["rss_kib"] = {"after_warmup_min": min(rss), "after_warmup_max": max(rss),
                          "first": samples[0][1], "last": samples[-1][1]}
        res["fds"] = fds
        checks["rss_flat_within_1MiB"] = max(rss) - min(rss) <= 1024
        checks["fds_constant"] = len(fds) <= 1
    res["torque"] = {"nonfinite": scanner.nonfinite, "over_limit": scanner.over_limit,
                     "max_abs_Nm": scanner.max_abs_tau}
    checks["torques_finite_and_within_limits"] = scanner.nonfinite == 0 and scanner.over_limit == 0 \
        and scanner.commands > 0
    # every FAULT entry inside a stall window (up to 50 ms after its end); every window faulted
    windows = [(a, b + 0.05) for a, b in info["stalls"]]
    unexplained = [t for t in scanner.fault_entries if not any(a <= t <= b for a, b in windows)]
    answered = [any(a <= t <= b for t in scanner.fault_entries) for a, b in windows]
    res["fault_entries"] = scanner.fault_entries
    res["fault_unexplained"] = unexplained
    res["stall_windows"] = info["stalls"]
    res["stall_windows_answered"] = answered
    checks["every_fault_explained"] = not unexplained
    checks["every_stall_faulted"] = all(answered)
    checks["run_ok"] = p.returncode == 0 and scanner.error is None and summary is not None
    if summary:
        ctl = summary.get("controller") or {}
        res["controller"] = {k: ctl.get(k) for k in ("cycles", "states_received", "states_lost", "faults",
                                                      "goals_received", "goals_rejected") if k in ctl}
        res["realtime_factor"] = summary.get("realtime_factor")
        res["scenario_counters"] = summary.get("scenario")
    res["checks"] = checks
    res["ok"] = all(v is not False for v in checks.values())
    return res


# ---- the real-time soak over UDP -------------------------------------------------------

def soak_real(duration_s, seed, out_dir):
    out_dir.mkdir(parents=True, exist_ok=True)
    p_drop, jitter_s = 0.01, 0.0005
    faults = {"name": "soak-real", "seed": seed,
              "transport": {"state": {"p_drop": p_drop, "jitter_s": jitter_s, "jitter": "uniform"}}}
    fpath = out_dir / "faults.json"
    with open(fpath, "w") as f:
        json.dump(faults, f, indent=1)
    name = out_dir.name
    argv = [sys.executable, "-m", "sbms_tools.sil", "--name", name, "--runs-dir", out_dir.parent,
            "--mode", "realtime", "--rate", "1000", "--duration", duration_s, "--traj-duration", "10",
            "--faults", fpath, "--sched-fifo", "--no-plots", "--quiet", "--bin-dir", BIN_DIR]
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO_DIR / "tools"), str(REPO_DIR / "build" / "host" / "gen" / "py")]
                                        + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    t0 = time.monotonic()
    r = subprocess.run([str(x) for x in argv], env=env, capture_output=True, text=True)
    wall = time.monotonic() - t0
    res = {"kind": "real", "duration_s": duration_s, "wall_s": wall, "sil_exit": r.returncode,
           "stderr_tail": r.stderr.splitlines()[-5:], "p_drop": p_drop, "jitter_s": jitter_s}
    try:
        with open(out_dir / "summary.json") as f:
            s = json.load(f)
        with open(out_dir / "processes.json") as f:
            procs = json.load(f)
    except (OSError, ValueError) as exc:
        res["error"] = f"no summary: {exc}"
        res["ok"] = False
        return res
    tim = s.get("timing") or {}
    res["overruns"] = tim.get("overruns")
    res["lateness_us"] = tim.get("lateness_us")
    res["compute_us"] = tim.get("compute_us")
    tr = s.get("tracking") or {}
    res["tracking"] = {k: v for k, v in tr.items() if k.endswith("_all_rad")}
    inj = ((procs.get("injector") or {}).get("summary") or {}).get("injector") or {}
    st = next((v for k, v in inj.items() if k.endswith("SBMS_STATE")), {})
    res["injector_state"] = {k: st.get(k) for k in ("sent", "delivered", "dropped", "late_us_max", "late_us_mean")}
    # FAULT entries from the log's commands
    from .lcmlog import read_log
    log = read_log(out_dir / f"{name}.lcmlog", gen_py=REPO_DIR / "build" / "host" / "gen" / "py")
    modes = [int(m.mode) for m in log.msgs["SBMS_COMMAND"]] if hasattr(log, "msgs") else None
    if modes is None:
        modes = [int(x) for x in log.command["mode"]]
    entries = sum(1 for a, b in zip([None] + modes[:-1], modes) if b == FAULT and a != FAULT)
    n_states = int(st.get("sent") or 0)
    expected, per_m = expected_fault_entries(n_states, p_drop, jitter_s)
    res["fault_entries"] = entries
    res["expected_fault_entries"] = expected
    res["p_fault_given_m_losses"] = per_m
    # a Poisson count: within 3 sigma (+1) of the expectation
    res["fault_entries_consistent"] = abs(entries - expected) <= 3 * math.sqrt(max(expected, 1.0)) + 1
    res["ok"] = bool(s.get("ok")) and res["fault_entries_consistent"]
    return res


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m sbms_tools.soak", description=__doc__.split("\n")[0])
    ap.add_argument("kind", choices=("sim", "real"))
    ap.add_argument("--duration", type=float, default=None, help="s (sim: simulated, real: wall time)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    if a.duration is None:
        a.duration = 3600.0 if a.kind == "sim" else 600.0
    if not 0 < a.duration <= 3600:
        print(f"soak: --duration: {a.duration:g} outside (0, 3600] s", file=sys.stderr)
        return 2
    out = Path(a.out or (REPO_DIR / "runs" / f"soak-{a.kind}")).resolve()
    res = soak_sim(a.duration, a.seed, out) if a.kind == "sim" else soak_real(a.duration, a.seed, out)
    res["date_utc"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    res["machine"] = {"uname": " ".join(os.uname()), "cpus": os.cpu_count()}
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "soak.json", "w") as f:
        json.dump(res, f, indent=1)
    print(json.dumps({k: v for k, v in res.items() if k not in ("fault_entries",) or a.kind == "real"}, indent=1))
    return 0 if res.get("ok") else 1


if __name__ == "__main__":
    sys.exit(main())
