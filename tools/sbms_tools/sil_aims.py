"""The aims of a SIL run (`python -m sbms_tools.sil`, `make sil`): what `ok` means.

A run is ok when its processes and its accounting are (sil.py) AND it met every aim below;
each aim is printed with its figure, its bound and its verdict, and a figure that is not
a finite number (a goal never tracked gives nan) fails its aim. The goal's verdict is
printed with its reason (accepted, or rejected: infeasible, joint J needs X N m > Y N m,
feasible in >= T s; limits; singular; ...), from the controller's summary.

Aims of every run without a faults file:
  goal          the goal was accepted
  no FAULT      no FAULT entry and no aborted motion (controller counters)
  max error     max joint error along the trajectory <= 1e-4 rad (1e-2 with a plant model
                other than the controller's)
  final error   joint error at the end <= 1e-6 rad (1e-3 with a model mismatch); not
                judged (n/a) when --duration < --traj-duration (a run cut short on purpose)
  momentum      linear and angular momentum drift <= 1e-9 of the largest link momentum
The paper's scenario (table1 for both, q_d = [0.3 0.2 0.1 0.6 0.5 0.4] rad in 10 s, flown
to its end) also:
  base attitude the base turns by 0.42471 rad (24.33 deg) within 1e-3 rad, the figure of
                the paper's motion from the core's momentum equations (README, "The
                paper's numbers")
  base position its CoM moves 86.62 mm within 1 mm
  attitude vs core  the plant's attitude and the core's eq. 3 integrated from the logged
                q, qd agree to 1e-6 rad
A scenario without transport or process faults flies in lockstep (--mode scenario): its UDP
run must be bit-identical to the in-process run of the same file, whose every aim and
invariant the fault matrix's checker judges (same_as_inproc). With a faults file in real
time (--faults: transport or process faults, through the relay) the tracking and no-FAULT
aims are not judged (a real-time run on a shared host faults on its
own scheduling, README "Software in the loop"); judged are what the host's load cannot
change: torques finite and within tau_max, zero torque in FAULT, the goal's verdict the
scenario implies (sil_scenarios.py adds the scenario's own aims).
"""

import math
from pathlib import Path

PAPER_GOAL_RAD = [0.3, 0.2, 0.1, 0.6, 0.5, 0.4]
PAPER_TRAJ_S = 10.0
PAPER_BASE_ATTITUDE_RAD = 0.42471
PAPER_BASE_ATTITUDE_TOL_RAD = 1e-3
PAPER_BASE_POSITION_M = 0.08662
PAPER_BASE_POSITION_TOL_M = 1e-3
ATTITUDE_VS_CORE_MAX_RAD = 1e-6
MOMENTUM_DRIFT_REL_MAX = 1e-9
EXACT = {"max_err_rad": 1e-4, "final_err_rad": 1e-6}
MISMATCH = {"max_err_rad": 1e-2, "final_err_rad": 1e-3}


def controller_summary(procs):
    """The controller's summary of a multi-process or in-process run ({} if none)."""
    procs = procs or {}
    c = (procs.get("controller") or {}).get("summary")
    if c:
        return c
    return ((procs.get("inproc") or {}).get("summary") or {}).get("controller") or {}


def goal_verdict(procs):
    """(status, text): the controller's verdict on the (last) joint goal, with its reason."""
    g = controller_summary(procs).get("goal")
    if not g or g.get("seq") is None:
        return None, "no verdict (the controller reported no goal)"
    st = g.get("status", "?")
    if st == "accepted":
        return st, (f"accepted (predicted base rotation {g.get('base_rot_pred_rad', float('nan')):.4g} rad, "
                    f"smallest ellipsoid radius {g.get('radius_min', float('nan')):.3g})")
    why = st
    j = g.get("joint", -1)
    if st == "infeasible":
        why += (f": joint {j} needs {g.get('tau_needed_Nm', float('nan')):.4g} N m > "
                f"{g.get('tau_allowed_Nm', float('nan')):.4g} N m; feasible in >= "
                f"{g.get('min_duration_s', float('nan')):.3g} s")
    elif j is not None and j >= 0:
        why += f": joint {j}"
    return st, f"rejected: {why}"


def _nanmax(*xs):
    """max that gives nan when any is nan (Python's max skips a nan in first place)."""
    return float("nan") if any(x != x for x in xs) else max(xs)


def _aim(name, figure, bound, unit, ok=None, sense="<="):
    fig_ok = isinstance(figure, (int, float)) and not isinstance(figure, bool) and math.isfinite(figure)
    if ok is None:
        ok = fig_ok and (figure <= bound if sense == "<=" else figure >= bound)
    return {"aim": name, "figure": figure if fig_ok else (None if figure is None else float("nan")),
            "bound": f"{sense} {bound:g} {unit}".strip() if isinstance(bound, (int, float)) else str(bound),
            "ok": bool(ok)}


def is_paper(scenario):
    """The paper's scenario: table1 for controller and plant, the paper's goal in 10 s."""
    m, pm = Path(scenario.get("model", "")), Path(scenario.get("plant_model", ""))
    goal = scenario.get("goal_rad") or []
    return (m.name == "table1.json" and m == pm and len(goal) == 6
            and all(abs(a - b) < 1e-12 for a, b in zip(goal, PAPER_GOAL_RAD))
            and abs(float(scenario.get("traj_duration_s", 0)) - PAPER_TRAJ_S) < 1e-9)


def evaluate(summary, procs, faults=False):
    """The list of aims of one run (each: aim, figure, bound, ok)."""
    sc = summary.get("scenario") or {}
    out = []
    st, _ = goal_verdict(procs)
    ctl = controller_summary(procs).get("controller") or {}
    if not faults:
        out.append(_aim("goal accepted", None, "accepted", "", ok=(st == "accepted")))
        entries, aborts = ctl.get("fault_entries"), ctl.get("aborts")
        out.append(_aim("FAULT entries + aborts", (entries or 0) + (aborts or 0) if entries is not None else None,
                        0, ""))
        b = EXACT if sc.get("model") == sc.get("plant_model") else MISMATCH
        tr = summary.get("tracking") or {}
        out.append(_aim("max joint error along the trajectory", tr.get("max_along_trajectory_all_rad"),
                        b["max_err_rad"], "rad"))
        whole = float(sc.get("duration_s", 0)) >= float(sc.get("traj_duration_s", 0))
        if whole:
            out.append(_aim("final joint error", tr.get("final_all_rad"), b["final_err_rad"], "rad"))
        else:
            # a run stopped on purpose before its trajectory ends has no final error to judge
            out.append({"aim": "final joint error", "figure": None, "bound": "n/a: the run ends before the "
                        "trajectory (--duration < --traj-duration)", "ok": True})
        mom = summary.get("momentum") or {}
        lin, ang = mom.get("linear_drift_rel"), mom.get("angular_drift_rel")
        out.append(_aim("momentum drift (rel.)", None if lin is None or ang is None else _nanmax(lin, ang),
                        MOMENTUM_DRIFT_REL_MAX, ""))
        if is_paper(sc) and whole:
            base = summary.get("base") or {}
            att, pos = base.get("attitude_change_final_rad"), base.get("position_change_final_m")
            out.append(_aim(f"base attitude change - {PAPER_BASE_ATTITUDE_RAD} rad",
                            None if att is None else abs(att - PAPER_BASE_ATTITUDE_RAD),
                            PAPER_BASE_ATTITUDE_TOL_RAD, "rad"))
            out.append(_aim(f"base CoM displacement - {PAPER_BASE_POSITION_M} m",
                            None if pos is None else abs(pos - PAPER_BASE_POSITION_M),
                            PAPER_BASE_POSITION_TOL_M, "m"))
            avc = (base.get("attitude_vs_core") or {}).get("max_disagreement_rad")
            out.append(_aim("base attitude vs the core's eq. 3", avc, ATTITUDE_VS_CORE_MAX_RAD, "rad"))
    cmd = summary.get("command_contract") or {}
    if cmd:
        out.append(_aim("peak |tau| / tau_max", cmd.get("tau_peak_ratio"), 1.0, ""))
        out.append(_aim("max |tau| in FAULT", cmd.get("tau_in_fault_max_Nm"), 0.0, "N m"))
    return out


# what a scenario's "expect" asks that a real-time run over UDP can judge whatever the host's
# load: a stall or a burst of losses far beyond the stale limit (3 periods) always faults
# and, once the stream is back, always recovers; the first goal of every shipped scenario
# is feasible. The rest depends on the host's scheduling in real time (a late cycle is a
# FAULT on a shared machine) or on goals after the first (--scenario-run sends one).
NOT_JUDGED_OVER_UDP = {
    "no_fault": "real time: the host's scheduling can fault a run",
    "err_max": "real time: a scheduling FAULT holds the arm where it was",
    "err_min_peak": "real time", "err_rms": "real time", "err_final": "real time",
    "mode_at": "real time (and goals after the first)", "aborted_within": "real time",
    "bad_goal_at": "a goal after the first (one goal over UDP)",
    "same_plant_as": "bit-identity needs lockstep", "summary": "in-process figures",
    "flags_seen": "a flag from a random corruption", "hold_on_recovery": "", "recovery_law_check": "",
}


LATER_GOAL_KEYS = ("bad_goal_at", "mode_at")


def scenario_aims(doc, procs, lockstep=False):
    """The aims of a shipped scenario flown over UDP (sil --faults FILE --scenario-run), and
    the list of its expectations not judged there, each with the reason (none in lockstep,
    where same_as_inproc carries them all)."""
    exp = doc.get("expect") or {}
    ctl = controller_summary(procs).get("controller") or {}
    # the planner's verdict on the first goal is deterministic (every shipped first goal is
    # feasible); a goal that arrives while a scheduling FAULT lasts is refused "in-fault",
    # which is the host's timing, not the scenario's: reported, not judged
    st = goal_verdict(procs)[0]
    if lockstep:
        out = [_aim("goal accepted", None, "accepted", "", ok=st == "accepted")]
    else:
        out = [_aim("goal not refused by the planner (in-fault: the host's timing)", None,
                    "accepted or in-fault", "", ok=st in ("accepted", "in-fault"))]
    need = max(int(exp.get("faults_min", 0)), 1 if "fault_within" in exp else 0)
    if need:
        out.append(_aim("FAULT entries", ctl.get("fault_entries"), need, "", sense=">="))
    if "recover_within" in exp:
        out.append(_aim("recoveries FAULT -> HOLD", ctl.get("recoveries"), 1, "", sense=">="))
    skipped = {k: NOT_JUDGED_OVER_UDP.get(k, "not over UDP") for k in exp
               if k not in ("faults_min", "fault_within", "recover_within")}
    if lockstep:
        skipped = {k: "a goal after the first (one goal over UDP)" for k in exp
                   if k in LATER_GOAL_KEYS and len(doc.get("goals") or []) > 1}
    return out, skipped


def same_as_inproc(path, procs, out_dir, bin_dir):
    """A lockstep scenario over UDP: the in-process run of the same file (sbms-sil --scenario,
    the fault matrix's check of every aim and invariant, faults.py) passes, and the UDP run's
    plant states and commands are bit-identical to it (the hashes), so every aim the matrix
    judged holds for the run over UDP."""
    import json
    from . import faults as matrix
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    doc = json.loads(Path(path).read_text())
    if len(doc.get("goals") or []) > 1:
        # one goal over UDP: the in-process twin flies the first goal alone, without the
        # expectations about the later ones (listed as not judged by scenario_aims)
        doc["goals"] = doc["goals"][:1]
        doc["expect"] = {k: v for k, v in (doc.get("expect") or {}).items() if k not in LATER_GOAL_KEYS}
        path = out_dir / Path(path).name
        path.write_text(json.dumps(doc))
    r = matrix.run_one(Path(path), out_dir, Path(bin_dir), {})
    failed = [c[0] for c in r.checks if not c[1]]
    n = len(r.checks)
    res = [_aim(f"in-process run's aims and invariants (make faults): {n - len(failed)} of {n}"
                + (f"; failed: {'; '.join(failed)}" if failed else ""), None, "all", "", ok=not failed and n > 0)]
    plant = ((procs.get("plant") or {}).get("summary") or {}).get("state_hash")
    cmd = controller_summary(procs).get("command_hash")
    res.append(_aim(f"plant state hash {plant} = in-process {r.measured.get('state_hash')}", None, "equal", "",
                    ok=plant is not None and plant == r.measured.get("state_hash")))
    res.append(_aim(f"command hash {cmd} = in-process {r.measured.get('command_hash')}", None, "equal", "",
                    ok=cmd is not None and cmd == r.measured.get("command_hash")))
    return res


def command_contract(log, model):
    """Torques against the model's limits, and the torque in FAULT, from the logged commands."""
    import numpy as np
    tau = np.asarray(log.command["tau"], float)
    mode = np.asarray(log.command["mode"])
    if tau.size == 0:
        return {"tau_peak_ratio": None, "tau_in_fault_max_Nm": None}
    lim = np.array([float(x) for x in model.tau_max], float)[None, :tau.shape[1]]
    ratio = np.abs(tau) / lim
    peak = float(np.max(ratio)) if np.isfinite(tau).all() else float("nan")
    in_fault = tau[mode == 3]
    return {"tau_peak_ratio": peak,
            "tau_in_fault_max_Nm": float(np.max(np.abs(in_fault))) if in_fault.size else 0.0}


def lines(aims, verdict_text):
    out = [f"  goal: {verdict_text}"]
    for a in aims:
        fig = a["figure"]
        fs = "-" if fig is None else (f"{fig:.4g}" if isinstance(fig, float) else str(fig))
        out.append(f"  aim {a['aim']}: {fs} ({a['bound']}): {'ok' if a['ok'] else 'FAILED'}")
    return out
