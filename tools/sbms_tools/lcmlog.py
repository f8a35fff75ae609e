"""Reading SIL logs: an LCM event log (.lcmlog) into numpy arrays, one table per channel.

The log is read with the `lcm` Python binding (lcm.EventLog) and decoded with the Python
types lcm-gen made from lcm_types/*.lcm (package `sbms`, in build/host/gen/py). The same
reader serves the multi-process runs (written by lcm-logger) and the in-process runs
(written by sbms-sil), which name their channels alike: <prefix>SBMS_STATE,
<prefix>SBMS_COMMAND, <prefix>SBMS_TELEMETRY, <prefix>SBMS_GOAL.

    log = read_log("runs/paper/paper.lcmlog", prefix="SIL123_")
    log.state["t"], log.state["q"], log.command["tau"], log.telemetry["q_des"]

Every table is a dict of numpy arrays with one row per message in log order; arrays of
joints are cut to n columns. Units are those of the message fields (SI; times in s).
"""

import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

REPO_DIR = Path(__file__).resolve().parents[2]
DEFAULT_GEN_PY = REPO_DIR / "build" / "host" / "gen" / "py"

CHANNELS = ("SBMS_STATE", "SBMS_COMMAND", "SBMS_TELEMETRY", "SBMS_GOAL")

HEALTH = "SBMS_HEALTH"
"""The nodes' health channel (sbms.health_t; several nodes share it, `node` tells them apart)."""


def import_types(gen_py=None):
    """The lcm-gen Python package `sbms` (state_t, command_t, goal_t, telemetry_t).

    gen_py: the directory holding sbms/ (default: $SBMS_GEN_PY or build/host/gen/py).
    Raises ImportError with a hint when it has not been generated yet.
    """
    path = Path(gen_py or os.environ.get("SBMS_GEN_PY") or DEFAULT_GEN_PY)
    if not (path / "sbms" / "state_t.py").exists():
        raise ImportError(f"LCM Python types not found in {path} (run `make` first)")
    if str(path) not in sys.path:
        sys.path.insert(0, str(path))
    import sbms  # noqa: F401  (the generated package)
    from sbms import command_t, goal_t, state_t, telemetry_t
    return {"SBMS_STATE": state_t, "SBMS_COMMAND": command_t, "SBMS_GOAL": goal_t,
            "SBMS_TELEMETRY": telemetry_t}


# fields per type: (name, kind) with kind "scalar", "joints" (cut to n) or an int width
_FIELDS = {
    "SBMS_STATE": [("utime", "scalar"), ("seq", "scalar"), ("n", "scalar"), ("q", "joints"),
                   ("qd", "joints"), ("p_I_b", 3), ("quat_I_b", 4), ("v_b", 3), ("w_b", 3),
                   ("momentum_I", 6), ("energy_J", "scalar"), ("work_J", "scalar"),
                   ("flags", "scalar")],
    "SBMS_COMMAND": [("utime", "scalar"), ("seq", "scalar"), ("state_seq", "scalar"),
                     ("state_utime", "scalar"), ("n", "scalar"), ("tau", "joints"),
                     ("mode", "scalar"), ("faults", "scalar"), ("saturated", "scalar")],
    "SBMS_TELEMETRY": [("utime", "scalar"), ("seq", "scalar"), ("state_seq", "scalar"),
                       ("n", "scalar"), ("q_des", "joints"), ("qd_des", "joints"),
                       ("qdd_des", "joints"), ("q_err", "joints"), ("qd_err", "joints"),
                       ("tau", "joints"), ("base_twist_pred", 6), ("compute_us", "scalar"),
                       ("lateness_us", "scalar"), ("overruns", "scalar"),
                       ("states_received", "scalar"), ("states_stale", "scalar"),
                       ("mode", "scalar"), ("faults", "scalar"),
                       # supervision and end-effector goals (docs/design-notes.md, "Task space")
                       ("base_rot_pred", "scalar"), ("base_rot_meas", "scalar"),
                       ("radius_min_pred", "scalar"), ("task", "scalar"),
                       ("base_rot_pred_now", "scalar"), ("ee_err", "scalar"),
                       ("ee_att_err", "scalar"), ("ee_pos", 3), ("ee_des", 3), ("sigma", "scalar")],
    "SBMS_GOAL": [("utime", "scalar"), ("seq", "scalar"), ("n", "scalar"), ("q_goal", "joints"),
                  ("duration_s", "scalar")],
}

_INT_FIELDS = {"utime", "seq", "n", "state_seq", "state_utime", "flags", "mode", "faults",
               "saturated", "overruns", "states_received", "states_stale", "task"}


@dataclass
class SilLog:
    """A decoded SIL log. Tables: dicts of numpy arrays (see the module docstring)."""

    path: str
    prefix: str
    n: int
    state: dict = field(default_factory=dict)
    command: dict = field(default_factory=dict)
    telemetry: dict = field(default_factory=dict)
    goal: dict = field(default_factory=dict)
    counts: dict = field(default_factory=dict)      # messages per channel name
    raw: dict = field(default_factory=dict)         # channel -> list of payload bytes
    log_timestamps: dict = field(default_factory=dict)  # channel -> event timestamps (us)


def _table(msgs, kind, n):
    out = {}
    for name, shape in _FIELDS[kind]:
        if shape == "scalar":
            dtype = np.int64 if name in _INT_FIELDS else np.float64
            out[name] = np.array([getattr(m, name) for m in msgs], dtype=dtype)
        else:
            width = n if shape == "joints" else shape
            out[name] = np.array([list(getattr(m, name))[:width] for m in msgs],
                                 dtype=np.float64).reshape(len(msgs), width)
    if "utime" in out:
        out["t"] = out["utime"] * 1e-6
    return out


def health_dict(m):
    """A decoded sbms.health_t as {"node", "seq", "utime", "final", "counters": {name: value}}."""
    return {"node": str(m.node), "seq": int(m.seq), "utime": int(m.utime), "final": int(m.final),
            "counters": {str(k): int(v) for k, v in zip(m.names, m.values)}}


def count_channels(path, prefix=None, gen_py=None):
    """One pass over a log without decoding the bulk: events per channel kind (SBMS_STATE,
    ..., SBMS_HEALTH; any payload, decodable or not) of the run's prefix (None: the first
    state channel's), and every health message decoded, per node in log order.
    Returns (prefix, counts, health)."""
    import lcm
    import_types(gen_py)
    from sbms import health_t
    kinds = CHANNELS + (HEALTH,)
    counts = {k: 0 for k in kinds}
    counts["health_undecodable"] = 0
    health = {}
    if prefix is None:
        prefix = detect_prefix(path)
    log = lcm.EventLog(str(path), "r")
    try:
        for ev in log:
            if not ev.channel.startswith(prefix):
                continue
            kind = ev.channel[len(prefix):]
            if kind not in counts:
                continue
            counts[kind] += 1
            if kind == HEALTH:
                try:
                    h = health_dict(health_t.decode(ev.data))
                except Exception:  # noqa: BLE001 - counted above, and here
                    counts["health_undecodable"] += 1
                    continue
                health.setdefault(h["node"], []).append(h)
    finally:
        log.close()
    return prefix, counts, health


def detect_prefix(path):
    """The prefix of the first channel in the log that ends in SBMS_STATE ('' if none)."""
    import lcm
    log = lcm.EventLog(str(path), "r")
    try:
        for ev in log:
            if ev.channel.endswith("SBMS_STATE"):
                return ev.channel[: -len("SBMS_STATE")]
    finally:
        log.close()
    return ""


def read_log(path, prefix=None, gen_py=None, keep_raw=False):
    """Reads and decodes one SIL log.

    prefix: the channel prefix of the run (None: detected from the first state channel).
    keep_raw: also keep every payload's bytes per channel (for bit-identity checks).
    Messages that do not decode are counted under counts["undecodable"].
    """
    import lcm
    types = import_types(gen_py)
    if prefix is None:
        prefix = detect_prefix(path)
    msgs = {k: [] for k in CHANNELS}
    raw = {k: [] for k in CHANNELS}
    stamps = {k: [] for k in CHANNELS}
    counts = {"undecodable": 0, "other": 0}
    log = lcm.EventLog(str(path), "r")
    try:
        for ev in log:
            counts[ev.channel] = counts.get(ev.channel, 0) + 1
            if not ev.channel.startswith(prefix):
                counts["other"] += 1
                continue
            kind = ev.channel[len(prefix):]
            if kind not in types:
                counts["other"] += 1
                continue
            try:
                m = types[kind].decode(ev.data)
            except (ValueError, Exception):  # lcm raises ValueError on a bad fingerprint
                counts["undecodable"] += 1
                continue
            msgs[kind].append(m)
            stamps[kind].append(ev.timestamp)
            if keep_raw:
                raw[kind].append(bytes(ev.data))
    finally:
        log.close()
    n = 0
    for kind in ("SBMS_STATE", "SBMS_COMMAND", "SBMS_TELEMETRY", "SBMS_GOAL"):
        if msgs[kind]:
            n = int(msgs[kind][0].n)
            break
    out = SilLog(path=str(path), prefix=prefix, n=n, counts=counts,
                 raw=raw if keep_raw else {},
                 log_timestamps={k: np.array(v, dtype=np.int64) for k, v in stamps.items()})
    out.state = _table(msgs["SBMS_STATE"], "SBMS_STATE", n)
    out.command = _table(msgs["SBMS_COMMAND"], "SBMS_COMMAND", n)
    out.telemetry = _table(msgs["SBMS_TELEMETRY"], "SBMS_TELEMETRY", n)
    out.goal = _table(msgs["SBMS_GOAL"], "SBMS_GOAL", n)
    return out
