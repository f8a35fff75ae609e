"""summary.json of a SIL run (docs/design.md#8-sil-run-directory), computed from its LCM log.

Everything physical comes from the logged messages; the process summaries (the JSON
lines the nodes print at exit) add what only the processes know (messages they sent and
received, their own timing statistics).

  tracking      the plant's joint angles against an independently rebuilt quintic
                reference (start = the reference of the first TRACKING cycle, goal and
                duration of the scenario, time origin = the simulation time of the state
                that cycle answered); per joint RMS (from the start on), max along the
                trajectory, max after it, and final error. `tracking_controller` is the
                controller's own view (telemetry q_err).
  base          attitude change (rotation angle from the initial attitude, final and max)
                and CoM position change of the base: the coupling the paper is about;
                `attitude_vs_core` compares the plant's attitude with the integral of the
                base angular velocity the core's momentum equations predict (telemetry
                base_twist_pred, eq. 3) and that twist with the plant's measured one.
  momentum      max |P(t) - P(0)| and |L(t) - L(0)| in the inertial frame, absolute and
                relative to the largest momentum any single link carries (from the logged
                states with the reference model's per-body velocities).
  energy        max |T(t) - T(0) - W(t)| (kinetic energy against the work of the torques).
  timing        compute time and lateness (p50/p99/max) and overruns.
  messages      per channel: sent, received, logged, dropped.
  faults        flags seen in the commands, mode time line, plant flags.

Command line:  python -m sbms_tools.summary LOG --model MODEL [--goal ..] [--traj-duration S]
               [--processes processes.json] [--out summary.json]
"""

import argparse
import json
import math
import sys

import numpy as np

from . import reference
from .lcmlog import read_log
from .model import load as load_model

MODE_NAMES = {0: "idle", 1: "tracking", 2: "hold", 3: "fault"}

FAULT_NAMES = {
    0x0001: "NONFINITE_INPUT", 0x0002: "DYNAMICS", 0x0004: "NONFINITE_TORQUE",
    0x0008: "STALE_STATE", 0x0010: "NO_STATE", 0x0020: "BAD_GOAL", 0x0040: "LIMIT_Q",
    0x0080: "OVERRUN", 0x0100: "SIZE", 0x0200: "LIMIT_QD", 0x0400: "STREAM", 0x0800: "RESYNC",
    0x1000: "ABORTED",
}
"""The SBMS_FAULT_* bits of firmware/include/sbms/ctrl.h."""

PLANT_FLAG_NAMES = {1: "STALE", 2: "REJECTED", 4: "FINAL", 8: "SATURATED", 16: "STEP_UNDONE", 32: "SKIPPED"}
"""The bits of state_t.flags (sim/plant_node.h)."""


# ---- small numerics ---------------------------------------------------------------------

def quintic(q_start, q_goal, duration_s, t):
    """q, qd, qdd of the quintic s(x) = 10x^3 - 15x^4 + 6x^5 at times t (n_t,) -> (n_t, n)."""
    q_start, q_goal = np.asarray(q_start, float), np.asarray(q_goal, float)
    x = np.clip(np.asarray(t, float) / duration_s, 0.0, 1.0)[:, None]
    s = x ** 3 * (10.0 + x * (-15.0 + 6.0 * x))
    ds = 30.0 * x ** 2 * (1.0 - x) ** 2 / duration_s
    dds = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / duration_s ** 2
    dq = q_goal - q_start
    return q_start + dq * s, dq * ds, dq * dds


def quat_mul(a, b):
    """Hamilton product of (w, x, y, z) quaternions (rows)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    w1, x1, y1, z1 = np.moveaxis(a, -1, 0)
    w2, x2, y2, z2 = np.moveaxis(b, -1, 0)
    return np.stack([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                     w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2], axis=-1)


def quat_conj(q):
    q = np.array(q, float)
    q[..., 1:] *= -1.0
    return q


def quat_angle(q_from, q_to):
    """Rotation angle (rad) from attitude q_from to q_to (rows broadcast)."""
    d = quat_mul(quat_conj(q_from), q_to)
    v = np.linalg.norm(d[..., 1:], axis=-1)
    return 2.0 * np.arctan2(v, np.abs(d[..., 0]))


def quat_rotvec(q_from, q_to):
    """Rotation vector (rad) of q_from^-1 q_to, in the q_from body frame."""
    d = quat_mul(quat_conj(q_from), q_to)
    d = np.where(d[..., :1] < 0.0, -d, d)
    v = d[..., 1:]
    s = np.linalg.norm(v, axis=-1, keepdims=True)
    ang = 2.0 * np.arctan2(s, d[..., :1])
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(s > 1e-300, ang / s, 2.0)
    return v * k


def quat_exp(phi):
    """Unit quaternion of a rotation vector phi (rad), rows."""
    phi = np.asarray(phi, float)
    a = np.linalg.norm(phi, axis=-1, keepdims=True)
    half = 0.5 * a
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(a > 1e-12, np.sin(half) / np.where(a > 0, a, 1.0), 0.5 - a * a / 48.0)
    return np.concatenate([np.cos(half), phi * k], axis=-1)


def quat_to_R(q):
    """Rotation matrix (base -> inertial) of a unit (w, x, y, z) quaternion."""
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def integrate_attitude(t, w_b, quat0):
    """Integrates dq/dt = q (x) [0, w_b / 2] with body rates w_b (n_t, 3) sampled at t.

    Per interval the rotation vector is the trapezoid of w plus the second-order coning
    term dt^2/12 (w_k x w_k+1), so the error is third order in the interval.
    """
    t = np.asarray(t, float)
    w_b = np.asarray(w_b, float)
    out = np.empty((t.size, 4))
    out[0] = quat0 / np.linalg.norm(quat0)
    dt = np.diff(t)[:, None]
    phi = 0.5 * dt * (w_b[:-1] + w_b[1:]) + dt ** 2 / 12.0 * np.cross(w_b[:-1], w_b[1:])
    steps = quat_exp(phi)
    q = out[0]
    for k in range(steps.shape[0]):
        q = quat_mul(q, steps[k])
        q = q / np.linalg.norm(q)
        out[k + 1] = q
    return out


def stats(x):
    """{"p50","p99","max","mean"} of a sample (None if empty)."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return None
    return {"p50": float(np.percentile(x, 50)), "p99": float(np.percentile(x, 99)),
            "max": float(np.max(x)), "mean": float(np.mean(x)), "n": int(x.size)}


def flag_names(bits, names):
    return [name for bit, name in sorted(names.items()) if int(bits) & bit]


# ---- the pieces of the summary ----------------------------------------------------------

def align(log):
    """For each telemetry row, the index of the state it answered (-1 if not in the log)."""
    seq = log.state["seq"]
    order = np.argsort(seq, kind="stable")
    pos = np.searchsorted(seq[order], log.telemetry["state_seq"])
    pos = np.clip(pos, 0, max(seq.size - 1, 0))
    idx = order[pos] if seq.size else np.zeros(0, int)
    ok = seq.size > 0
    return np.where(ok & (seq[idx] == log.telemetry["state_seq"]), idx, -1)


def tracking(log, q_goal=None, traj_duration=None):
    """Tracking error of the plant against the rebuilt reference (see the module doc)."""
    tel, st = log.telemetry, log.state
    mode = tel["mode"]
    trk = np.flatnonzero(mode == 1)
    if trk.size == 0 or st["t"].size == 0:
        return None
    i0 = trk[0]
    state_idx = align(log)
    q_start = tel["q_des"][i0]
    if q_goal is None:
        hold = np.flatnonzero(mode == 2)
        q_goal = tel["q_des"][hold[0]] if hold.size else tel["q_des"][trk[-1]]
    q_goal = np.asarray(q_goal, float)
    if traj_duration is None:
        hold = np.flatnonzero((mode == 2) & (np.arange(mode.size) > i0))
        traj_duration = (tel["t"][hold[0]] - tel["t"][i0]) if hold.size else tel["t"][trk[-1]] - tel["t"][i0]
    t0 = st["t"][state_idx[i0]] if state_idx[i0] >= 0 else tel["t"][i0]

    after = st["t"] >= t0 - 1e-12
    t_rel = st["t"][after] - t0
    q_ref, qd_ref, _ = quintic(q_start, q_goal, traj_duration, t_rel)
    err = q_ref - st["q"][after]
    derr = qd_ref - st["qd"][after]
    along = t_rel <= traj_duration + 1e-12
    past = ~along
    res = {
        "reference": {"t0_s": float(t0), "duration_s": float(traj_duration),
                      "q_start_rad": q_start.tolist(), "q_goal_rad": q_goal.tolist()},
        "rms_rad": np.sqrt(np.mean(err ** 2, axis=0)).tolist(),
        "max_rad": np.max(np.abs(err), axis=0).tolist(),
        "max_along_trajectory_rad": np.max(np.abs(err[along]), axis=0).tolist(),
        "max_after_trajectory_rad": (np.max(np.abs(err[past]), axis=0).tolist()
                                     if past.any() else [0.0] * log.n),
        "final_rad": np.abs(err[-1]).tolist(),
        "final_rate_error_rad_s": np.abs(derr[-1]).tolist(),
        "max_rate_error_rad_s": np.max(np.abs(derr), axis=0).tolist(),
    }
    res["max_along_trajectory_all_rad"] = float(np.max(res["max_along_trajectory_rad"]))
    res["final_all_rad"] = float(np.max(res["final_rad"]))
    return res, (st["t"][after], q_ref, err)


def tracking_controller(log):
    """The controller's own tracking error (telemetry q_err, from the first tracking cycle)."""
    tel = log.telemetry
    trk = np.flatnonzero(tel["mode"] == 1)
    if trk.size == 0:
        return None
    e = tel["q_err"][trk[0]:]
    return {"rms_rad": np.sqrt(np.mean(e ** 2, axis=0)).tolist(),
            "max_rad": np.max(np.abs(e), axis=0).tolist(), "final_rad": np.abs(e[-1]).tolist()}


def base_motion(log):
    st = log.state
    quat, p = st["quat_I_b"], st["p_I_b"]
    ang = quat_angle(quat[0], quat)
    dp = np.linalg.norm(p - p[0], axis=1)
    return {
        "attitude_change_final_rad": float(ang[-1]),
        "attitude_change_max_rad": float(np.max(ang)),
        "attitude_rotvec_final_rad": quat_rotvec(quat[0], quat[-1]).tolist(),
        "position_change_final_m": float(dp[-1]),
        "position_change_max_m": float(np.max(dp)),
        "position_delta_final_m": (p[-1] - p[0]).tolist(),
    }


def attitude_vs_core(log):
    """The plant's attitude against the integral of the core's predicted base rate."""
    tel, st = log.telemetry, log.state
    idx = align(log)
    use = (idx >= 0) & (tel["mode"] != 0) & (tel["mode"] != 3)
    if np.count_nonzero(use) < 2:
        return None, None
    rows = idx[use]
    # the cycles must cover consecutive states for the integral to mean anything
    if np.any(np.diff(st["seq"][rows]) != 1):
        return {"skipped": "telemetry does not cover every state (not a lockstep log)"}, None
    t = st["t"][rows]
    w_pred = tel["base_twist_pred"][use][:, 3:6]
    v_pred = tel["base_twist_pred"][use][:, 0:3]
    quat_pred = integrate_attitude(t, w_pred, st["quat_I_b"][rows[0]])
    quat_plant = st["quat_I_b"][rows]
    dis = quat_angle(quat_pred, quat_plant)
    ang = quat_angle(quat_plant[0], quat_plant)
    res = {
        "samples": int(rows.size),
        "attitude_change_plant_rad": float(ang[-1]),
        "attitude_change_core_rad": float(quat_angle(quat_pred[0], quat_pred[-1])),
        "max_disagreement_rad": float(np.max(dis)),
        "max_disagreement_rel": float(np.max(dis) / max(np.max(ang), 1e-300)),
        "w_pred_vs_plant_max_rad_s": float(np.max(np.abs(w_pred - st["w_b"][rows]))),
        "v_pred_vs_plant_max_m_s": float(np.max(np.abs(v_pred - st["v_b"][rows]))),
        "w_plant_max_rad_s": float(np.max(np.abs(st["w_b"][rows]))),
    }
    return res, (t, quat_pred, dis)


def link_momenta(model, log, max_samples=2000):
    """Largest linear (N s) and angular (N m s, about the inertial origin) momentum a single
    body carries, from the logged states with the reference model's kinematics:
    rdot_i = v0 + w0 x r_i + J_Ti qd, w_i = w0 + J_Ri qd (base frame), L_i = I_i' w_i +
    m_i p_i x rdot_i. Returns ({"links": .., "base": ..}, sample times)."""
    st = log.state
    nt = st["t"].size
    step = max(1, int(math.ceil(nt / max_samples)))
    idx = np.arange(0, nt, step)
    if idx[-1] != nt - 1:
        idx = np.append(idx, nt - 1)
    lin = np.zeros((idx.size, model.n + 1))
    angm = np.zeros((idx.size, model.n + 1))
    for k, i in enumerate(idx):
        q, qd = st["q"][i], st["qd"][i]
        v0, w0 = st["v_b"][i], st["w_b"][i]
        R_Ib = quat_to_R(st["quat_I_b"][i])
        p_b = R_Ib.T @ st["p_I_b"][i]              # base CoM position in base-frame components
        kin = reference.kinematics(model, q)
        Iw = reference.world_inertias(model, kin)
        for b in range(model.n + 1):
            rdot = v0 + np.cross(w0, kin.r[b]) + kin.JT[b] @ qd
            wb = w0 + kin.JR[b] @ qd
            m = model.mass[b]
            lin[k, b] = m * np.linalg.norm(rdot)
            angm[k, b] = np.linalg.norm(Iw[b] @ wb + m * np.cross(p_b + kin.r[b], rdot))
    return {
        "links": {"linear_Ns": float(np.max(lin[:, 1:])), "angular_Nms": float(np.max(angm[:, 1:]))},
        "base": {"linear_Ns": float(np.max(lin[:, 0])), "angular_Nms": float(np.max(angm[:, 0]))},
        "samples": int(idx.size),
    }


def conservation(log, scales):
    st = log.state
    P, L = st["momentum_I"][:, :3], st["momentum_I"][:, 3:]
    dP = np.linalg.norm(P - P[0], axis=1)
    dL = np.linalg.norm(L - L[0], axis=1)
    lin_scale = max(scales["links"]["linear_Ns"], 1e-300)
    ang_scale = max(scales["links"]["angular_Nms"], 1e-300)
    T, W = st["energy_J"], st["work_J"]
    bal = T - T[0] - W
    e_scale = max(float(np.max(np.abs(T))), float(np.max(np.abs(W))), 1e-300)
    return {
        "momentum": {
            "linear_initial_Ns": P[0].tolist(), "angular_initial_Nms": L[0].tolist(),
            "linear_drift_max_Ns": float(np.max(dP)), "angular_drift_max_Nms": float(np.max(dL)),
            "largest_link_momentum": scales["links"], "base_momentum_max": scales["base"],
            "linear_drift_rel": float(np.max(dP) / lin_scale),
            "angular_drift_rel": float(np.max(dL) / ang_scale),
            "frame": "inertial; angular about the inertial origin",
        },
        "energy": {
            "kinetic_max_J": float(np.max(T)), "work_final_J": float(W[-1]),
            "balance_error_max_J": float(np.max(np.abs(bal))),
            "balance_error_rel": float(np.max(np.abs(bal)) / e_scale),
            "definition": "max |T(t) - T(0) - W(t)|; rel: over max(|T|, |W|)",
        },
    }, (st["t"], dP, dL, bal)


def timing(log, processes):
    tel = log.telemetry
    out = {"compute_us": stats(tel["compute_us"]), "lateness_us": stats(tel["lateness_us"]),
           "overruns": int(tel["overruns"][-1]) if tel["overruns"].size else 0,
           "source": "telemetry (one sample per cycle)"}
    ctl = (processes or {}).get("controller", {}).get("summary")
    if ctl:
        out["controller_node"] = {k: ctl.get(k) for k in ("compute_us", "lateness_us", "overruns",
                                                          "cycles_skipped", "sched", "rate_hz",
                                                          "wall_s")}
    return out


def messages(log, processes):
    c = log.counts
    pre = log.prefix
    logged = {k: int(c.get(pre + k, 0)) for k in ("SBMS_STATE", "SBMS_COMMAND", "SBMS_TELEMETRY", "SBMS_GOAL")}
    out = {"logged": logged, "undecodable_in_log": int(c.get("undecodable", 0)),
           "other_channels_in_log": int(c.get("other", 0))}
    procs = processes or {}
    plant = (procs.get("plant") or {}).get("summary")
    ctl = (procs.get("controller") or {}).get("summary")
    if plant and ctl:
        out["state"] = {"sent": plant.get("states_sent"), "received": ctl.get("states_received"),
                        "logged": logged["SBMS_STATE"],
                        "dropped": plant.get("states_sent", 0) - ctl.get("states_received", 0),
                        "superseded": ctl.get("states_superseded"), "lost_seq_gaps": ctl.get("states_lost")}
        out["command"] = {"sent": ctl.get("commands_sent"), "received": plant.get("commands_received"),
                          "applied": plant.get("commands_applied"), "ignored": plant.get("commands_ignored"),
                          "rejected": plant.get("commands_rejected"), "logged": logged["SBMS_COMMAND"],
                          "dropped": ctl.get("commands_sent", 0) - plant.get("commands_received", 0)}
        out["telemetry"] = {"sent": ctl.get("telemetry_sent"), "logged": logged["SBMS_TELEMETRY"],
                            "dropped_by_logger": ctl.get("telemetry_sent", 0) - logged["SBMS_TELEMETRY"]}
    # the log's own account: events that reached the file, write failures, and the seq
    # gaps sbms-lcm-log saw per channel (messages lost before they reached it)
    lg = (procs.get("logger") or {}).get("summary")
    inproc = (procs.get("inproc") or {}).get("summary")
    if lg:
        out["log"] = {"events": lg.get("events"), "received": lg.get("received"),
                      "write_errors": lg.get("write_errors"), "complete": lg.get("complete"),
                      "seq_missing": lg.get("seq_missing"),
                      "seq_missing_per_channel": {ch[len(pre):] if pre and ch.startswith(pre) else ch:
                                                  v.get("missing") for ch, v in (lg.get("seq") or {}).items()}}
    elif inproc:
        out["log"] = {"events": inproc.get("log_events"), "write_errors": inproc.get("log_errors"),
                      "complete": inproc.get("log_complete")}
    return out


def faults(log):
    cmd, st = log.command, log.state
    bits = int(np.bitwise_or.reduce(cmd["faults"])) if cmd["faults"].size else 0
    per_flag = {name: int(np.count_nonzero(cmd["faults"] & bit)) for bit, name in FAULT_NAMES.items()
                if np.any(cmd["faults"] & bit)}
    modes = {MODE_NAMES.get(int(m), str(m)): int(np.count_nonzero(cmd["mode"] == m))
             for m in np.unique(cmd["mode"])}
    first = {}
    for m in np.unique(cmd["mode"]):
        i = int(np.flatnonzero(cmd["mode"] == m)[0])
        first[MODE_NAMES.get(int(m), str(m))] = float(cmd["state_utime"][i] * 1e-6)
    pflags = int(np.bitwise_or.reduce(st["flags"])) if st["flags"].size else 0
    plant_counts = {name: int(np.count_nonzero(st["flags"] & bit)) for bit, name in PLANT_FLAG_NAMES.items()
                    if np.any(st["flags"] & bit)}
    sat = int(np.count_nonzero(cmd["saturated"])) if cmd["saturated"].size else 0
    return {"command_faults_seen": flag_names(bits, FAULT_NAMES), "commands_with_flag": per_flag,
            "commands_per_mode": modes, "mode_first_state_time_s": first,
            "final_mode": MODE_NAMES.get(int(cmd["mode"][-1]), "?") if cmd["mode"].size else None,
            "saturated_commands": sat, "plant_flags_seen": flag_names(pflags, PLANT_FLAG_NAMES),
            "states_with_plant_flag": plant_counts}


def summarize(log, model, scenario=None, processes=None, details=False):
    """The summary dict of one run; with details=True also the series the plots need."""
    scenario = dict(scenario or {})
    st = log.state
    series = {}
    tr = tracking(log, scenario.get("goal_rad"), scenario.get("traj_duration_s"))
    track, series["tracking"] = tr if tr else (None, None)
    att, series["attitude"] = attitude_vs_core(log)
    scales = link_momenta(model, log)
    cons, series["conservation"] = conservation(log, scales)
    dt = np.diff(st["t"])
    rates = {"state_interval_s": float(np.median(dt)) if dt.size else None,
             "control_rate_hz": scenario.get("rate_hz"),
             "plant_dt_s": (processes or {}).get("plant", {}).get("summary", {}).get("dt_s"),
             "plant_substeps": (processes or {}).get("plant", {}).get("summary", {}).get("substeps")}
    ctl = ((processes or {}).get("controller") or {}).get("summary") or {}
    wall = ctl.get("state_span_s") or (processes or {}).get("wall_s")
    if wall:
        # simulated time over the wall time between the first and the last state
        rates["wall_s"] = wall
        rates["realtime_factor"] = float((st["t"][-1] - st["t"][0]) / wall) if wall > 0 else None
    if (processes or {}).get("inproc"):
        rates["realtime_factor"] = processes["inproc"]["summary"].get("realtime_factor")
        rates["wall_s"] = processes["inproc"]["summary"].get("wall_s")
    out = {
        "scenario": scenario,
        "model": model.name,
        "n": int(log.n),
        "duration_s": float(st["t"][-1] - st["t"][0]) if st["t"].size else 0.0,
        "samples": {"states": int(st["t"].size), "commands": int(log.command["t"].size),
                    "telemetry": int(log.telemetry["t"].size)},
        "rates": rates,
        "tracking": track,
        "tracking_controller": tracking_controller(log),
        "base": dict(base_motion(log), attitude_vs_core=att),
        "momentum": cons["momentum"],
        "energy": cons["energy"],
        "timing": timing(log, processes),
        "messages": messages(log, processes),
        "faults": faults(log),
    }
    if processes:
        out["processes"] = {k: {kk: vv for kk, vv in v.items() if kk != "summary"}
                            for k, v in processes.items() if isinstance(v, dict)}
    if details:
        return out, series
    return out


def _floats(text):
    return [float(x) for x in text.split(",")] if text else None


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m sbms_tools.summary", description=__doc__.split("\n")[0])
    ap.add_argument("log", help="the .lcmlog of the run")
    ap.add_argument("--model", required=True, help="the controller's model file")
    ap.add_argument("--prefix", default=None, help="channel prefix (default: detected)")
    ap.add_argument("--goal", default=None, help="q_goal a,b,.. (rad); default: from the log")
    ap.add_argument("--traj-duration", type=float, default=None, help="motion time (s)")
    ap.add_argument("--processes", default=None, help="processes.json of the run")
    ap.add_argument("--gen-py", default=None, help="directory of the lcm-gen Python types")
    ap.add_argument("--out", default=None, help="write the summary here (default: stdout)")
    a = ap.parse_args(argv)
    log = read_log(a.log, prefix=a.prefix, gen_py=a.gen_py)
    procs = json.load(open(a.processes)) if a.processes else None
    scen = {"goal_rad": _floats(a.goal), "traj_duration_s": a.traj_duration}
    s = summarize(log, load_model(a.model), scen, procs)
    text = json.dumps(s, indent=2)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text + "\n")
    else:
        print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
