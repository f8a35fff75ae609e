"""The worker side of a campaign: runs a batch of SIL runs (sbms-sil --scenario), one row each.

Standard library only (no numpy, no sbms_tools import): the campaign driver ships this
module to the Dask workers by value (cloudpickle), so a worker needs sbms-sil on its
machine and nothing of the repository. A task is a list of task dicts
(campaign_spec.task_of); each run writes its scenario and models into a private temporary
directory, runs sbms-sil, and reads only the JSON line it prints (no log unless asked).
"""

import json
import math
import os
import shutil
import socket
import subprocess
import tempfile
import time
from pathlib import Path

MODE_BITS = {0: "idle", 1: "tracking", 2: "hold", 3: "fault"}
FAULT_NAMES = {
    0x0001: "NONFINITE_INPUT", 0x0002: "DYNAMICS", 0x0004: "NONFINITE_TORQUE",
    0x0008: "STALE_STATE", 0x0010: "NO_STATE", 0x0020: "BAD_GOAL", 0x0040: "LIMIT_Q",
    0x0080: "OVERRUN", 0x0100: "SIZE", 0x0200: "LIMIT_QD", 0x0400: "STREAM", 0x0800: "RESYNC",
    0x1000: "ABORTED",
}
"""The SBMS_FAULT_* bits (as in summary.FAULT_NAMES)."""

_REPO_BIN = Path(__file__).resolve().parents[2] / "build" / "host" / "bin"


SIL_PROGRAMS = {"double": "sbms-sil", "float": "sbms-sil-float"}
"""The in-process SIL program of each controller arithmetic (controller.real)."""


def find_sil(hint=None, real="double"):
    """Path of the SIL program of `real` (SIL_PROGRAMS): hint (a directory, or the double
    program, beside which the float one is looked for), the repository's build, or PATH;
    with a hint, the float program only where the hint points."""
    name = SIL_PROGRAMS[real]
    cands = []
    if hint:
        h = Path(hint)
        if h.is_dir():
            cands.append(h / name)
        elif real == "double":
            cands.append(h)
        else:
            cands.append(h.with_name(h.name + "-float"))
    if not (hint and real != "double"):
        # the float program comes from where the hint points or nowhere: never a double
        # sbms-sil of one build beside an sbms-sil-float of another
        cands.append(_REPO_BIN / name)
    for c in cands:
        if c.is_file() and os.access(c, os.X_OK):
            return str(c)
    w = shutil.which(name) if not (hint and real != "double") else None
    if w:
        return w
    raise FileNotFoundError(f"{name} not found (looked in {', '.join(map(str, cands))}"
                            f"{'' if hint and real != 'double' else ' and PATH'}); "
                            "build it (make) or set sbms_bin in the spec")


def _names(bits, table):
    return "|".join(name for bit, name in sorted(table.items()) if bits & bit)


def _num(x):
    return float(x) if isinstance(x, (int, float)) and x is not None else math.nan


def outcome_row(summary):
    """The outcome columns of one run from the JSON line sbms-sil printed."""
    o = summary.get("outcome") or {}
    p = summary.get("plant", {})
    c = summary.get("controller", {})
    cc = c.get("controller", {})
    cu = c.get("compute_us", {})
    modes = int(o.get("modes_seen", 0))
    return {
        "err_max_rad": _num(o.get("err_max_rad")),
        "err_rms_rad": _num(o.get("err_rms_rad")),
        "err_final_rad": _num(o.get("err_final_rad")),
        "qd_final_max_rad_s": _num(o.get("qd_final_max_rad_s")),
        "base_att_max_rad": _num(o.get("base_att_max_rad")),
        "base_att_final_rad": _num(o.get("base_att_final_rad")),
        "tau_peak_Nm": _num(p.get("tau_applied_max_Nm")),
        "saturated_cycles": _num(cc.get("saturated_cycles")),
        "torque_saturated_steps": _num(p.get("torque_saturated_steps")),
        "fault_entries": _num(cc.get("fault_entries")),
        "aborts": _num(cc.get("aborts")),
        "states_lost": _num(c.get("states_lost")),
        "momentum_drift_linear_rel": _num(p.get("momentum_drift_linear_rel")),
        "momentum_drift_angular_rel": _num(p.get("momentum_drift_angular_rel")),
        "momentum_drift_angular_Nms": _num(p.get("momentum_drift_angular_Nms")),
        "energy_balance_error_J": _num(p.get("energy_balance_error_J")),
        "compute_us_p50": _num(cu.get("p50")),
        "compute_us_p99": _num(cu.get("p99")),
        "compute_us_max": _num(cu.get("max")),
        "cpu_s": _num(summary.get("cpu_s")),
        "wall_s": _num(summary.get("wall_s")),
        "modes_seen": "|".join(MODE_BITS[b] for b in sorted(MODE_BITS) if modes & (1 << b)),
        "faults_seen": _names(int(o.get("faults_seen", 0)), FAULT_NAMES),
        "final_mode": str(c.get("final_mode", "")),
        "real": str(summary.get("real", "")),
        "state_hash": str(p.get("state_hash", "")),
        "command_hash": str(c.get("command_hash", "")),
    }


def write_inputs(task, d):
    """Writes the run's model(s) and scenario into directory d; returns the scenario path."""
    d = Path(d)
    (d / "model.json").write_text(task["model"])
    sc = task["scenario"].replace('"@MODEL@"', json.dumps(str(d / "model.json")))
    if task.get("plant") is not None:
        (d / "plant_model.json").write_text(task["plant"])
        sc = sc.replace('"@PLANT@"', json.dumps(str(d / "plant_model.json")))
    (d / "scenario.json").write_text(sc)
    return d / "scenario.json"


def run_one(task, sil, timeout_s, log_path=None, keep_dir=None):
    """One run: {"run", "seed", "status", parameters..., outcomes...}. sil: the program, or
    {real: program} (the task's "real" picks one; default "double")."""
    if isinstance(sil, dict):
        sil = sil[task.get("real", "double")]
    row = {"run": task["index"], "seed": task["seed"]}
    row.update(task["params"])
    with tempfile.TemporaryDirectory(prefix="sbms-campaign-") as tmp:
        d = Path(keep_dir) if keep_dir else Path(tmp)
        d.mkdir(parents=True, exist_ok=True)
        scenario = write_inputs(task, d)
        cmd = [sil, "--scenario", str(scenario)]
        if log_path:
            cmd += ["--log", str(log_path)]
        try:
            r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
        except subprocess.TimeoutExpired:
            row["status"] = f"timeout after {timeout_s:g} s"
            row.update(outcome_row({}))
            return row
        summary = {}
        if r.stdout.strip():
            try:
                summary = json.loads(r.stdout.strip().splitlines()[-1])
            except ValueError:
                summary = {}
        if r.returncode == 0 and summary:
            row["status"] = "ok"
        else:
            err = (r.stderr.strip().splitlines() or ["no output"])[-1]
            row["status"] = f"exit {r.returncode}: {err}"[:300]
        row.update(outcome_row(summary))
        if keep_dir:
            (d / "sil.json").write_text(r.stdout)
    return row


def run_batch(tasks, sil_hint, timeout_s, log_dir=None):
    """A Dask task: the rows of a batch of runs, with where and how long it ran."""
    t0 = time.monotonic()
    reals = sorted({t.get("real", "double") for t in tasks})
    sil = {r: find_sil(sil_hint, r) for r in reals}
    rows = []
    for t in tasks:
        log = str(Path(log_dir) / f"run-{t['index']:07d}.lcmlog") if log_dir else None
        rows.append(run_one(t, sil, timeout_s, log_path=log))
    try:
        from distributed import get_worker
        where = get_worker().address
    except (ImportError, ValueError):
        where = f"local:{socket.gethostname()}:{os.getpid()}"
    return {"rows": rows, "worker": where, "pid": os.getpid(), "elapsed_s": time.monotonic() - t0}


def noop(x):
    """An empty task (for the scheduler's per-task overhead)."""
    return x
