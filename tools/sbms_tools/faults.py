"""The fault matrix: every scenario of tests/scenarios/ run in-process, its assertions checked.

    python -m sbms_tools.faults [--scenarios DIR] [--out DIR] [--bin DIR] [--only NAME,..]

Each scenario (JSON: name, description, seed, run, goals, faults, transport, expect) is run
with `sbms-sil --scenario FILE --log OUT/NAME.lcmlog`; the log (lcmlog.py; the plant's true
state on <prefix>SBMS_STATE_TRUE) and the one-line summary are then checked.

Checked for EVERY scenario (the invariants):
  - no command and no telemetry torque is non-finite or above the joint's tau_max;
  - every command in FAULT carries zero torque;
  - after a FAULT, TRACKING comes back only with a goal sent after that FAULT;
  - on each recovery (FAULT -> HOLD) the set point is the measured q (q_err = 0 in the
    first HOLD cycle), and the torque is the law's from the recovered state alone:
    tau = H*(q) (-Kv qd) + c* from the reference model, to 1e-8 tau_max (no step beyond
    what the law gives from that state);
  - the plant never integrated a non-finite state (steps_undone = 0, the true state finite);
  - a plant without actuator or payload faults conserves momentum: drift <= 1e-9 of the
    peak link momentum (the plant summary's *_rel figures).

`expect` (all optional; times in s of simulated time; "err" is the true tracking error
q_des - q_true, max over joints, from the telemetry's q_des and the true state; any other
key fails the case before it runs, naming it):
  fault_within:   {"after": T, "s": S}      first FAULT at or after T within S
  recover_within: {"after": T, "s": S}      first FAULT -> HOLD at or after T within S
  no_fault: true                           never FAULT
  faults_min: N                            at least N FAULT entries
  mode_at: [{"t": T, "mode": "hold"}]      mode of the latest command at T
  aborted_within: {"after": T, "s": S}     ABORTED flag within S after T
  bad_goal_at: T                           BAD_GOAL set in the command at T
  err_max: {"t0": A, "t1": B, "max": X}    max |err| over [A, B)
  err_min_peak: X                          ... and that max is at least X (a derived peak)
  err_rms: {"t0": A, "t1": B, "min": X, "max": Y}  RMS of err over joints and time
  err_final: {"t": T, "value": [..] | "bias_q" | "act_bias", "tol": X}  err at T per joint
  same_plant_as: "nominal"                 the plant's state hash equals that scenario's
  summary: [{"key": "scenario.net_state.dropped", "min": X, "max": Y}]
  flags_seen: ["NONFINITE_TORQUE", ...]     each flag is raised in some command
(a scenario's "sil_args", e.g. ["--fp-traps", "off"], are passed to every sbms-sil run)
  hold_on_recovery: false                  skip the recovery invariants
  recovery_law_check: false                skip the law-torque check on recovery (a corrupted
                                           channel: the state answered is not the one logged)
Writes OUT/matrix.md and OUT/matrix.json; exit status 0 iff every check passed.
"""

import argparse
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from . import lcmlog

REPO_DIR = Path(__file__).resolve().parents[2]
MODES = {0: "idle", 1: "tracking", 2: "hold", 3: "fault"}
MODE_IDS = {v: k for k, v in MODES.items()}
FLAG_BITS = {"NONFINITE_INPUT": 0x0001, "DYNAMICS": 0x0002, "NONFINITE_TORQUE": 0x0004, "STALE_STATE": 0x0008,
             "NO_STATE": 0x0010, "BAD_GOAL": 0x0020, "SIZE": 0x0100, "STREAM": 0x0400, "RESYNC": 0x0800,
             "ABORTED": 0x1000}
FAULT_BAD_GOAL = 0x0020
FAULT_ABORTED = 0x1000
DRIFT_REL_MAX = 1e-9


class Result:
    def __init__(self, name):
        self.name = name
        self.checks = []          # (what, ok, detail)
        self.measured = {}

    def check(self, what, ok, detail=""):
        self.checks.append((what, bool(ok), detail))

    @property
    def ok(self):
        return all(c[1] for c in self.checks)


def _dig(obj, key):
    for part in key.split("."):
        obj = obj[part]
    return obj


def _read_true_states(path, prefix, n):
    import lcm
    types = lcmlog.import_types()
    ts, qs, finite = [], [], True
    log = lcm.EventLog(str(path), "r")
    try:
        for ev in log:
            if ev.channel == prefix + "SBMS_STATE_TRUE":
                m = types["SBMS_STATE"].decode(ev.data)
                ts.append(m.utime)
                q = list(m.q)[:n] + list(m.qd)[:n] + list(m.v_b) + list(m.w_b)
                finite = finite and all(math.isfinite(x) for x in q)
                qs.append(list(m.q)[:n])
    finally:
        log.close()
    return np.array(ts, dtype=np.int64), np.array(qs, dtype=np.float64).reshape(len(qs), n), finite


def _tau_max(model_path, tau_default):
    m = json.loads(Path(model_path).read_text())
    out = []
    for link in m["links"]:
        lim = link.get("limits", {})
        out.append(float(lim.get("tau", tau_default)))
    return np.array(out)


def _first(times, mask, after):
    idx = np.nonzero(mask & (times >= after - 1e-9))[0]
    return float(times[idx[0]]) if idx.size else None


EXPECT_KEYS = ("fault_within", "recover_within", "no_fault", "faults_min", "mode_at", "aborted_within",
               "bad_goal_at", "err_max", "err_min_peak", "err_rms", "err_final", "same_plant_as", "summary",
               "flags_seen", "hold_on_recovery", "recovery_law_check")
"""The keys of `expect` (the module's doc): a misspelt one would pass without being checked."""


def run_one(path, out_dir, bin_dir, hashes):
    sc = json.loads(Path(path).read_text())
    name = sc["name"]
    r = Result(name)
    r.scenario = sc
    expect = sc.get("expect", {})
    unknown = [k for k in expect if k not in EXPECT_KEYS]
    r.check("expect has only known keys", not unknown,
            "; ".join(f"expect.{k}: unknown key" for k in unknown))
    if unknown:
        return r
    log_path = out_dir / f"{name}.lcmlog"
    t_start = time.monotonic()
    extra = [str(x) for x in sc.get("sil_args", [])]
    p = subprocess.run([str(bin_dir / "sbms-sil"), "--scenario", str(path), "--log", str(log_path)] + extra,
                       capture_output=True, text=True, cwd=REPO_DIR, timeout=300)
    r.measured["wall_s"] = time.monotonic() - t_start
    r.check("sbms-sil exit status 0", p.returncode == 0, p.stderr.strip()[-300:])
    if p.returncode != 0:
        return r
    summ = json.loads(p.stdout.strip().splitlines()[-1])
    r.summary = summ
    plant = summ["plant"]
    hashes[name] = plant["state_hash"]
    r.measured["state_hash"] = plant["state_hash"]
    r.measured["command_hash"] = summ["controller"]["command_hash"]

    # determinism: the same seed again gives the same plant states and commands, bit for bit;
    # another seed is run for the record (different hashes wherever a random fault acted)
    again = _hashes(bin_dir, path, sc.get("seed", 1), extra)
    other = _hashes(bin_dir, path, int(sc.get("seed", 1)) + 1, extra)
    r.measured["rerun_same_seed"] = again
    r.measured["rerun_other_seed"] = other
    r.check("same seed -> same state and command hashes",
            again == (plant["state_hash"], summ["controller"]["command_hash"]), f"{again}")
    r.measured["other_seed_differs"] = other != again
    if other is None:
        r.measured["other_seed_failed"] = True

    log = lcmlog.read_log(log_path, prefix="")
    n = log.n
    run = sc["run"]
    tau_max = _tau_max(REPO_DIR / run["model"], run.get("tau_default", 100.0))
    cmd, tel = log.command, log.telemetry
    t = cmd["t"]
    mode = cmd["mode"]
    tau = cmd["tau"]
    faults = cmd["faults"]

    # invariants: torque finite and within limits, in commands and telemetry
    fin = np.isfinite(tau).all() and np.isfinite(tel["tau"]).all()
    r.check("every torque finite", fin)
    over = np.abs(tau) - tau_max[None, :]
    r.check("|tau| <= tau_max always", fin and (over <= 1e-12).all(),
            f"max |tau|/tau_max = {np.max(np.abs(tau) / tau_max[None, :]):.3f}")
    r.measured["tau_peak_ratio"] = float(np.max(np.abs(tau) / tau_max[None, :])) if tau.size else 0.0
    in_fault = mode == MODE_IDS["fault"]
    r.check("zero torque in FAULT", (np.abs(tau[in_fault]) == 0).all())

    # fault entries and recoveries
    prev = np.concatenate([[MODE_IDS["idle"]], mode[:-1]])
    entries = np.nonzero(in_fault & (prev != MODE_IDS["fault"]))[0]
    recov = np.nonzero((mode == MODE_IDS["hold"]) & (prev == MODE_IDS["fault"]))[0]
    r.measured["fault_entries"] = int(entries.size)
    r.measured["recoveries"] = int(recov.size)
    goal_t = np.array([g["t"] for g in sc.get("goals", [])], dtype=float)
    bad_resume = []
    for e in entries:
        nxt = np.nonzero((np.arange(len(mode)) > e) & (mode == MODE_IDS["tracking"]))[0]
        if nxt.size:
            tr = t[nxt[0]]
            if not ((goal_t > t[e]) & (goal_t <= tr + 1e-9)).any():
                bad_resume.append(float(tr))
    r.check("TRACKING after FAULT only with a new goal", not bad_resume, f"resumed at {bad_resume}")
    if expect.get("hold_on_recovery", True) and recov.size:
        # telemetry rows pair with the commands one to one (both once per cycle)
        qe = np.abs(tel["q_err"][recov]).max() if len(tel["q_err"]) == len(mode) else float("nan")
        r.check("recovery holds at the measured q (q_err = 0)", qe <= 1e-12, f"max |q_err| = {qe:.3g}")
        steps = [float(np.abs(tau[i] - tau[i - 1]).max()) for i in recov]
        r.measured["recovery_tau_step_Nm"] = max(steps)
        if expect.get("recovery_law_check", True):
            dev = _recovery_law_deviation(sc, log, recov, tau_max)
            r.measured["recovery_law_deviation_Nm"] = dev
            r.check("recovery torque = the law's from the recovered state (-H* Kv qd + c*)",
                    dev is not None and dev <= 1e-8 * float(tau_max.max()), f"max deviation {dev}")

    # plant: finite, and momentum when unfaulted
    tt, qtrue, tfin = _read_true_states(log_path, "", n)
    r.check("plant state finite, no step undone", tfin and plant["steps_undone"] == 0)
    plant_faulted = summ["scenario"]["plant_faulted"] or bool(run.get("plant_model"))
    drift = max(plant["momentum_drift_linear_rel"], plant["momentum_drift_angular_rel"])
    r.measured["momentum_drift_rel"] = drift
    if not summ["scenario"]["plant_faulted"]:
        r.check("momentum drift <= 1e-9 of peak link momentum", drift <= DRIFT_REL_MAX, f"{drift:.3g}")
    r.measured["plant_faulted"] = plant_faulted

    # true tracking error: telemetry q_des at cycle time vs the true state at that time
    tel_us = tel["utime"]
    idx = np.searchsorted(tt, tel_us)
    ok_idx = (idx < len(tt)) & (tt[np.minimum(idx, len(tt) - 1)] == tel_us)
    err = np.full((len(tel_us), n), np.nan)
    err[ok_idx] = tel["q_des"][ok_idx] - qtrue[idx[ok_idx]]
    tel_t = tel_us * 1e-6
    live = mode != MODE_IDS["idle"]
    if live.any():
        r.measured["err_max_rad"] = float(np.nanmax(np.abs(err[live])))

    def window(a, b):
        w = (tel_t >= a - 1e-9) & (tel_t < b - 1e-9) & ok_idx
        return err[w]

    if "fault_within" in expect:
        fw = expect["fault_within"]
        tf = _first(t, in_fault, fw["after"])
        r.measured["time_to_fault_s"] = None if tf is None else tf - fw["after"]
        r.check(f"FAULT within {fw['s']*1e3:g} ms after {fw['after']} s",
                tf is not None and tf - fw["after"] <= fw["s"] + 1e-9,
                f"measured {None if tf is None else round((tf - fw['after']) * 1e3, 3)} ms")
    if "recover_within" in expect:
        rw = expect["recover_within"]
        th = _first(t, (mode == MODE_IDS["hold"]) & (prev == MODE_IDS["fault"]), rw["after"])
        r.measured["recovery_s"] = None if th is None else th - rw["after"]
        r.check(f"HOLD (recovered) within {rw['s']*1e3:g} ms after {rw['after']} s",
                th is not None and th - rw["after"] <= rw["s"] + 1e-9,
                f"measured {None if th is None else round((th - rw['after']) * 1e3, 3)} ms")
    if expect.get("no_fault"):
        r.check("never FAULT", not in_fault.any(), f"{entries.size} entries")
    if "faults_min" in expect:
        r.check(f"at least {expect['faults_min']} FAULT entries", entries.size >= expect["faults_min"],
                f"{entries.size}")
    for ma in expect.get("mode_at", []):
        k = np.searchsorted(t, ma["t"] + 1e-9) - 1
        got = MODES.get(int(mode[k]), "?") if k >= 0 else "none"
        r.check(f"mode {ma['mode']} at {ma['t']} s", got == ma["mode"], f"got {got}")
    if "aborted_within" in expect:
        aw = expect["aborted_within"]
        ta = _first(t, (faults & FAULT_ABORTED) != 0, aw["after"])
        r.measured["time_to_abort_s"] = None if ta is None else ta - aw["after"]
        r.check(f"ABORTED within {aw['s']} s after {aw['after']} s",
                ta is not None and ta - aw["after"] <= aw["s"] + 1e-9,
                f"measured {None if ta is None else round(ta - aw['after'], 4)} s")
    if "bad_goal_at" in expect:
        k = np.searchsorted(t, expect["bad_goal_at"] + 1e-9) - 1
        r.check(f"BAD_GOAL at {expect['bad_goal_at']} s", k >= 0 and (faults[k] & FAULT_BAD_GOAL) != 0)
    if "err_max" in expect:
        em = expect["err_max"]
        w = window(em["t0"], em["t1"])
        v = float(np.nanmax(np.abs(w))) if w.size else float("nan")
        r.measured["err_max_window_rad"] = v
        r.check(f"max |err| over [{em['t0']}, {em['t1']}) <= {em['max']:.3g} rad", v <= em["max"], f"{v:.4g}")
        if "err_min_peak" in expect:
            r.check(f"max |err| over [{em['t0']}, {em['t1']}) >= {expect['err_min_peak']:.3g} rad",
                    v >= expect["err_min_peak"], f"{v:.4g}")
    if "err_rms" in expect:
        er = expect["err_rms"]
        w = window(er["t0"], er["t1"])
        v = float(np.sqrt(np.nanmean(w ** 2))) if w.size else float("nan")
        r.measured["err_rms_rad"] = v
        r.check(f"RMS err over [{er['t0']}, {er['t1']}) in [{er['min']:.3g}, {er['max']:.3g}] rad",
                er["min"] <= v <= er["max"], f"{v:.4g}")
    if "err_final" in expect:
        ef = expect["err_final"]
        k = np.searchsorted(tel_t, ef["t"] + 1e-9) - 1
        got = err[k]
        want = ef["value"]
        if want == "bias_q":
            want = _bias_expected(sc, n)
        elif want == "act_bias":
            want = _act_bias_expected(sc, n, tel["q_des"][k])
        want = np.asarray(want, dtype=float)
        d = float(np.max(np.abs(got - want)))
        r.measured["err_final_rad"] = got.tolist()
        r.measured["err_final_expected_rad"] = want.tolist()
        r.check(f"err at {ef['t']} s equals the derived value within {ef['tol']:.2g}", d <= ef["tol"],
                f"max deviation {d:.3g}")
    if "same_plant_as" in expect:
        other = expect["same_plant_as"]
        r.check(f"plant state hash equals {other}'s", hashes.get(other) == plant["state_hash"],
                f"{plant['state_hash']} vs {hashes.get(other)}")
    for name in expect.get("flags_seen", []):
        bit = FLAG_BITS[name]
        ts = t[(faults & bit) != 0]
        r.check(f"flag {name} raised", ts.size > 0, f"first at {ts[0] if ts.size else None} s")
    for sm in expect.get("summary", []):
        v = _dig(summ, sm["key"])
        r.check(f"{sm['key']} in [{sm.get('min', '-inf')}, {sm.get('max', 'inf')}]",
                sm.get("min", -math.inf) <= v <= sm.get("max", math.inf), f"{v}")
    return r


def _hashes(bin_dir, path, seed, extra):
    p = subprocess.run([str(bin_dir / "sbms-sil"), "--scenario", str(path), "--seed", str(seed)] + extra,
                       capture_output=True, text=True, cwd=REPO_DIR, timeout=300)
    if p.returncode != 0:
        return None
    summ = json.loads(p.stdout.strip().splitlines()[-1])
    return (summ["plant"]["state_hash"], summ["controller"]["command_hash"])


def _recovery_law_deviation(sc, log, recov, tau_max):
    """The torque of each first HOLD cycle after a FAULT against the reference model's law
    from the state it answered: set point = measured q, zero reference rate and acceleration,
    so tau = H*(q) (-Kv qd) + c*(q, qd, measured twist), saturated at tau_max. The largest
    deviation (N m), or None when that state is not in the log."""
    from . import model as model_mod
    from . import reference
    m = model_mod.load(REPO_DIR / sc["run"]["model"])
    wn = float(sc["run"].get("wn", 20.0))
    kv = 2.0 * wn
    seqs = log.state["seq"]
    worst = 0.0
    for i in recov:
        k = np.nonzero(seqs == log.command["state_seq"][i])[0]
        if not k.size:
            return None
        k = k[0]
        q, qd = log.state["q"][k], log.state["qd"][k]
        twist = np.concatenate([log.state["v_b"][k], log.state["w_b"][k]])
        law = reference.hstar(m, q) @ (-kv * qd) + reference.cstar_kane(m, q, qd, twist)
        law = np.clip(law, -tau_max, tau_max)
        worst = max(worst, float(np.abs(law - log.command["tau"][i]).max()))
    return worst


def _bias_expected(sc, n):
    """sensor bias b in HOLD: the law regulates q + b to q_d, so q_d - q = b."""
    b = np.zeros(n)
    for f in sc["faults"]:
        if f["type"] == "sensor.bias":
            joints = f.get("joints", list(range(n)))
            v = np.broadcast_to(np.asarray(f.get("q", 0.0), dtype=float), (n,))
            for j in joints:
                b[j] += v[j]
    return b


def _act_bias_expected(sc, n, q_des):
    """actuator bias b in HOLD at rest: H* qdd = H* Kp e + b = 0, so e = -H*(q)^-1 b / Kp."""
    from . import model as model_mod
    from . import reference
    b = np.zeros(n)
    for f in sc["faults"]:
        if f["type"] == "actuator.bias":
            joints = f.get("joints", list(range(n)))
            v = np.broadcast_to(np.asarray(f.get("tau", 0.0), dtype=float), (n,))
            for j in joints:
                b[j] += v[j]
    m = model_mod.load(REPO_DIR / sc["run"]["model"])
    kp = float(sc["run"].get("wn", 20.0)) ** 2
    H = reference.hstar(m, np.asarray(q_des, dtype=float))
    return -np.linalg.solve(H, b) / kp


def _fmt(v, scale=1.0, unit="", digits=3):
    if v is None:
        return "-"
    return f"{v * scale:.{digits}g}{unit}"


def write_outputs(results, out_dir, wall_total):
    rows = []
    for r in results:
        sc = r.scenario
        m = r.measured
        rows.append({
            "name": r.name, "fault": sc.get("fault", r.name), "mode": sc.get("mode", "-"),
            "expected": sc.get("expected", sc.get("description", "")), "ok": r.ok,
            "time_to_fault_ms": None if m.get("time_to_fault_s") is None else m["time_to_fault_s"] * 1e3,
            "recovery_ms": None if m.get("recovery_s") is None else m["recovery_s"] * 1e3,
            "time_to_abort_ms": None if m.get("time_to_abort_s") is None else m["time_to_abort_s"] * 1e3,
            "err_max_rad": m.get("err_max_rad"), "err_window_rad": m.get("err_max_window_rad"),
            "err_rms_rad": m.get("err_rms_rad"), "fault_entries": m.get("fault_entries"),
            "tau_peak_ratio": m.get("tau_peak_ratio"), "momentum_drift_rel": m.get("momentum_drift_rel"),
            "state_hash": m.get("state_hash"), "command_hash": m.get("command_hash"),
            "rerun_same_seed": m.get("rerun_same_seed"), "rerun_other_seed": m.get("rerun_other_seed"),
            "other_seed_differs": m.get("other_seed_differs"),
            "checks": [{"what": c[0], "ok": c[1], "detail": c[2]} for c in r.checks],
        })
    out = {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "machine": _machine(),
           "wall_s": wall_total, "passed": sum(r.ok for r in results), "failed": sum(not r.ok for r in results),
           "cases": rows}
    (out_dir / "matrix.json").write_text(json.dumps(out, indent=1) + "\n")
    lines = [f"Fault matrix, {out['date']}, {out['machine']}; {len(results)} scenarios in "
             f"{wall_total:.1f} s; {out['passed']} passed, {out['failed']} failed.", "",
             "| scenario | fault | mode | expected | result | to FAULT | recovery | to abort | max err (rad) "
             "| window err (rad) | RMS err (rad) | FAULTs | peak tau/tau_max | state hash (seed+1: other hashes) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    def cell(x):
        return str(x).replace("|", "\\|")

    for w in rows:
        lines.append(
            f"| {w['name']} | {cell(w['fault'])} | {w['mode']} | {cell(w['expected'])} | {'pass' if w['ok'] else 'FAIL'} "
            f"| {_fmt(w['time_to_fault_ms'], unit=' ms')} | {_fmt(w['recovery_ms'], unit=' ms')} "
            f"| {_fmt(w['time_to_abort_ms'], unit=' ms')} | {_fmt(w['err_max_rad'])} "
            f"| {_fmt(w['err_window_rad'])} | {_fmt(w['err_rms_rad'])} | {w['fault_entries']} "
            f"| {_fmt(w['tau_peak_ratio'], digits=2)} "
            f"| {w['state_hash']} ({_other(w)}) |")
    (out_dir / "matrix.md").write_text("\n".join(lines) + "\n")


def _other(w):
    if w.get("rerun_other_seed") is None:
        return "seed+1: sbms-sil failed"
    return "yes" if w["other_seed_differs"] else "no"


def _machine():
    try:
        cpu = [ln.split(":", 1)[1].strip() for ln in Path("/proc/cpuinfo").read_text().splitlines()
               if ln.startswith("model name")]
        return f"{os.cpu_count()} cores, {cpu[0] if cpu else 'unknown CPU'}"
    except OSError:
        return f"{os.cpu_count()} cores"


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m sbms_tools.faults", description=__doc__.split("\n")[0])
    ap.add_argument("--scenarios", default=str(REPO_DIR / "tests" / "scenarios"))
    ap.add_argument("--out", default=str(REPO_DIR / "build" / "host" / "faults"))
    ap.add_argument("--bin", default=os.environ.get("SBMS_BIN_DIR", str(REPO_DIR / "build" / "host" / "bin")))
    ap.add_argument("--only", default="", help="comma-separated scenario names")
    a = ap.parse_args(argv)
    out_dir = Path(a.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = sorted(Path(a.scenarios).glob("*.json"))
    if not files:
        print(f"faults: --scenarios {a.scenarios}: no scenario files", file=sys.stderr)
        return 2
    # the nominal run first: others compare with its hash
    files.sort(key=lambda f: (f.stem != "nominal", f.stem))
    only = set(x for x in a.only.split(",") if x)
    hashes, results = {}, []
    t0 = time.monotonic()
    for f in files:
        if only and f.stem not in only and f.stem != "nominal":
            continue
        r = run_one(f, out_dir, Path(a.bin), hashes)
        results.append(r)
        status = "pass" if r.ok else "FAIL"
        print(f"{status:4s} {r.name} ({r.measured.get('wall_s', 0):.2f} s)")
        for what, ok, detail in r.checks:
            if not ok:
                print(f"     failed: {what}: {detail}")
    wall = time.monotonic() - t0
    write_outputs(results, out_dir, wall)
    npass = sum(r.ok for r in results)
    print(f"faults: {npass} passed, {len(results) - npass} failed")
    print(f"faults: {out_dir / 'matrix.md'} ({wall:.1f} s)")
    return 0 if npass == len(results) else 1


if __name__ == "__main__":
    sys.exit(main())
