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

real: python -m sbms_tools.sil --mode realtime --sched-fifo at 1 kHz for --duration s of
  wall time in a private namespace, 1 % independent loss and 0.5 ms uniform jitter on the
  state channel through sbms-fault-relay. Reported: overruns, lateness p50/p99/max,
  tracking error (q_des - q from the telemetry, in TRACKING and in HOLD; after a FAULT
  the controller holds the q measured at recovery, so the goal is not reached once one
  happened), and the FAULT entries, each put down to the states lost just before it
  (two or more in a row: the loss; fewer: the host's timing), the first kind against the
  number the stale limit implies for that loss, jitter and the measured phase between the
  controller's cycles and the states' arrivals (expected_fault_entries derives it).
analyze-real: that analysis again for a finished run (--out DIR).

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
                           phase_s=None, grid=201):
    """Expected FAULT entries of the controller's watchdog over n_states states; also the
    probability of a FAULT after a run of exactly m losses, for m = 1..5.

    The plant publishes state k at k T (T = period_s); it arrives at r_k = k T + u_k, u_k
    uniform in [0, J] (J = jitter_s). The controller cycles at c = phase + i T on the same
    clock (both run on absolute deadlines, so the phase stays put). A cycle faults iff its
    newest state is older than L = stale_cycles T. After m consecutive losses between the
    received states k and k + m + 1, a FAULT is entered iff some cycle lands in
    (r_k + L, r_{k+m+1}); one run of losses gives at most one entry (leaving FAULT takes
    RECOVER fresh states, longer than any gap here). A run of exactly m losses follows a
    received state with probability p^m (1 - p), so
        E = n (1 - p) sum_m p^m (1 - p) P_fault(m).
    phase_s: the cycle's offset after the jitter-free arrival (s, in [0, T)); None averages
    over a uniform phase (then P_fault(m) = E[min(1, max(0, (m + 1) T + d - L) / T)],
    d = u_{k+m+1} - u_k). With J < T a single loss never faults (gap < 2 T + J < L) and
    three always do; two losses fault only when the phase falls between the two
    arrivals' jitters: P_fault(2) = (x / J)(1 - x / J) for the phase x in [0, J], 0 outside,
    1/12 on average over the phase for J = T / 2.
    """
    T, L, J = period_s, stale_cycles * period_s, jitter_s
    us = [J * (i + 0.5) / grid for i in range(grid)] if J > 0 else [0.0]

    def hit(lo, hi):
        """P(a cycle lands in (lo, hi)) for the given or a uniform phase."""
        if hi <= lo:
            return 0.0
        if phase_s is None:
            return min(1.0, (hi - lo) / T)
        k = math.ceil((lo - phase_s) / T)
        if phase_s + k * T == lo:
            k += 1
        return 1.0 if phase_s + k * T < hi else 0.0

    def p_fault(m):
        acc = 0.0
        for a in us:
            for b in us:
                acc += hit(a + L, (m + 1) * T + b)
        return acc / (len(us) ** 2)

    per_m = {m: p_fault(m) for m in range(1, 6)}
    total = sum(p_drop ** m * (1 - p_drop) * (per_m[m] if m <= 5 else 1.0) for m in range(1, 12))
    return n_states * (1 - p_drop) * total, per_m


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
    res.update(analyze_real(out_dir / f"{name}.lcmlog", procs["prefix"], int(st.get("sent") or 0), p_drop, jitter_s))
    res["ok"] = bool(s.get("ok")) and res["fault_entries_from_loss_consistent"]
    return res


def scan_real_log(path, prefix):
    """Streams a SIL log: per state (seq, log time), per command (log time, mode, faults)."""
    hdr = struct.Struct(">IqqII")
    ch_state, ch_cmd = (prefix + "SBMS_STATE").encode(), (prefix + "SBMS_COMMAND").encode()
    ch_tel = (prefix + "SBMS_TELEMETRY").encode()
    st_seq, st_t, c_t, c_mode, c_faults = [], [], [], [], []
    # telemetry: q_err (q_des - q) per mode: [count, sum of squares, max |e|] over the joints
    err = {1: [0, 0.0, 0.0], 2: [0, 0.0, 0.0]}
    err_fmt = struct.Struct(">12d")
    with open(path, "rb", buffering=1 << 22) as f:
        while True:
            h = f.read(hdr.size)
            if len(h) < hdr.size:
                break
            sync, _num, ts, clen, dlen = hdr.unpack(h)
            if sync != LogScanner.SYNC:
                break
            ch = f.read(clen)
            data = f.read(dlen)
            if ch == ch_state and len(data) >= 24:
                st_seq.append(struct.unpack_from(">q", data, 16)[0])
                st_t.append(ts)
            elif ch == ch_tel and len(data) >= 705:
                md = data[700]
                if md in err:
                    n = max(1, min(12, struct.unpack_from(">i", data, 32)[0]))
                    e = err_fmt.unpack_from(data, 324)[:n]
                    acc = err[md]
                    acc[0] += n
                    acc[1] += sum(x * x for x in e)
                    acc[2] = max(acc[2], max(abs(x) for x in e))
            elif ch == ch_cmd and len(data) >= 149:
                c_t.append(ts)
                c_mode.append(data[140])
                c_faults.append(struct.unpack_from(">i", data, 141)[0])
    import numpy as np
    errs = {name: {"cycles": acc[0] // 6 if acc[0] else 0, "rms_rad": math.sqrt(acc[1] / acc[0]) if acc[0] else None,
                   "max_rad": acc[2] if acc[0] else None} for name, acc in (("tracking", err[1]), ("hold", err[2]))}
    return (np.array(st_seq, dtype=np.int64), np.array(st_t, dtype=np.int64) * 1e-6,
            np.array(c_t, dtype=np.int64) * 1e-6, np.array(c_mode, dtype=np.int64),
            np.array(c_faults, dtype=np.int64), errs)


def analyze_real(log_path, prefix, n_states, p_drop, jitter_s, T=PERIOD_S):
    """FAULT entries of a real-time run, each put down to the states lost just before it
    (two or more: the loss; fewer: the host's timing), against the derivation for the
    measured phase between the controller's cycles and the states' arrivals."""
    import numpy as np
    seq, t_st, t_c, mode, flt, errs = scan_real_log(log_path, prefix)
    out = {"states_logged": int(seq.size), "commands_logged": int(t_c.size),
           "tracking_error_by_mode": errs}
    if seq.size < 10 or t_c.size < 10:
        out["fault_entries_from_loss_consistent"] = False
        return out
    # the phase: arrivals without jitter at seq T + r0 (r0: a low percentile of the offsets,
    # jitter only delays), cycles at c0 + i T (the mean command offset); both mod T, on the
    # logger's clock. A command reaches the logger some 20-40 us after its cycle began, so
    # the phase is overestimated by about that much.
    t_ref = t_st[0] - seq[0] * T
    r_off = np.mod(t_st - seq * T - t_ref, T)
    c_off = np.mod(t_c - t_ref, T)
    ang = np.angle(np.mean(np.exp(2j * np.pi * c_off / T)))
    c0 = np.mod(ang / (2 * np.pi) * T, T)
    r0 = np.percentile(np.mod(r_off - c0 + T / 2, T), 1) + c0 - T / 2
    phase = float(np.mod(c0 - r0, T))
    entries = np.nonzero((mode == FAULT) & (np.concatenate(([-1], mode[:-1])) != FAULT))[0]
    # the states before a FAULT that never arrived at all (a late one that arrives out of
    # order after a stall of the plant is not a loss)
    seen = np.zeros(int(seq.max()) + 2, dtype=bool)
    seen[seq[(seq >= 0) & (seq <= seq.max())]] = True
    loss, host = [], []
    for i in entries:
        j = np.searchsorted(t_st, t_c[i])
        if j <= 0 or j >= seq.size:
            host.append((float(t_c[i] - t_c[0]), None, int(flt[i])))
            continue
        a_, b_ = int(seq[j - 1]), int(seq[j])
        m = int(np.count_nonzero(~seen[a_ + 1:b_])) if 0 <= a_ < b_ < seen.size else 0
        (loss if m >= 2 else host).append((float(t_c[i] - t_c[0]), m, int(flt[i])))
    # the host's own stalls: the FAULT entries' times modulo 100 ms (a periodic disturbance
    # shows up as a cluster): the cluster's phase (circular mean, after the first command)
    # and how many entries lie within 5 ms of it (2 x 5 / 100 = 10 % if they were uniform)
    if entries.size:
        ph = np.mod(t_c[entries] - t_c[0], 0.1)
        mean = np.mod(np.angle(np.mean(np.exp(2j * np.pi * ph / 0.1))) / (2 * np.pi) * 0.1, 0.1)
        d = np.mod(ph - mean + 0.05, 0.1) - 0.05
        out["fault_entries_100ms_phase_ms"] = float(mean * 1e3)
        out["fault_entries_within_5ms_of_that_phase"] = int(np.count_nonzero(np.abs(d) <= 0.005))
    expected, per_m = expected_fault_entries(n_states, p_drop, jitter_s, phase_s=phase)
    expected_avg, per_m_avg = expected_fault_entries(n_states, p_drop, jitter_s)
    lo, _ = expected_fault_entries(n_states, p_drop, jitter_s, phase_s=0.9 * T)   # phase outside the jitter
    hi, _ = expected_fault_entries(n_states, p_drop, jitter_s, phase_s=jitter_s / 2)  # the worst phase
    out.update({
        "fault_entries": int(entries.size),
        "fault_entries_from_loss": len(loss),
        "fault_entries_from_host_timing": len(host),
        "fault_entry_details": {"loss": loss[:50], "host": host[:50]},
        "phase_us": phase * 1e6,
        "expected_fault_entries": expected,
        "expected_fault_entries_phase_average": expected_avg,
        "expected_fault_entries_range": [lo, hi],
        "p_fault_given_m_losses": per_m,
        "p_fault_given_m_losses_phase_average": per_m_avg,
        # a Poisson count: within 3 sigma (+1) of the expectation for the measured phase
        "fault_entries_from_loss_consistent": abs(len(loss) - expected) <= 3 * math.sqrt(max(expected, 1.0)) + 1,
    })
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m sbms_tools.soak", description=__doc__.split("\n")[0])
    ap.add_argument("kind", choices=("sim", "real", "analyze-real"),
                    help="analyze-real: the analysis of a finished real run in --out again")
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
    if a.kind == "analyze-real":
        with open(out / "soak.json") as f:
            res = json.load(f)
        with open(out / "processes.json") as f:
            procs = json.load(f)
        with open(out / "summary.json") as f:
            s = json.load(f)
        inj = ((procs.get("injector") or {}).get("summary") or {}).get("injector") or {}
        st = next((v for k, v in inj.items() if k.endswith("SBMS_STATE")), {})
        res.update(analyze_real(out / f"{out.name}.lcmlog", procs["prefix"], int(st.get("sent") or 0),
                                res["p_drop"], res["jitter_s"]))
        res["ok"] = bool(s.get("ok")) and res["fault_entries_from_loss_consistent"]
    elif a.kind == "sim":
        res = soak_sim(a.duration, a.seed, out)
    else:
        res = soak_real(a.duration, a.seed, out)
    res["date_utc"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    res["machine"] = {"uname": " ".join(os.uname()), "cpus": os.cpu_count()}
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "soak.json", "w") as f:
        json.dump(res, f, indent=1)
    print(json.dumps({k: v for k, v in res.items() if k not in ("fault_entries", "fault_entry_details")
                      or a.kind != "sim"}, indent=1))
    return 0 if res.get("ok") else 1


if __name__ == "__main__":
    sys.exit(main())
