"""The SIL section of the validation report: a run directory of `make sil`
(docs/design.md#8-sil-run-directory: summary.json and PNG plots beside the LCM log) shown
as tables and figures.

collect() finds the run (--sil-run DIR, else the newest runs/*/ with a summary.json),
copies its PNGs next to the report as sil_<name>.png and flattens summary.json into
(key, value) rows; section() writes the markdown. Nothing here runs the simulation: the
`report` make target starts a fresh lockstep run with `make sil` first when the SIL tool
is there, and passes its directory with --sil-run.
"""

import json
import shutil
from pathlib import Path

import numpy as np

SUMMARY = "summary.json"


def find_run(args):
    """The run directory to include, or (None, reason)."""
    if getattr(args, "no_sil", False):
        return None, "left out (--no-sil)"
    if getattr(args, "sil_run", None):
        run = Path(args.sil_run)
        if not (run / SUMMARY).is_file():
            return None, f"`{run}` holds no {SUMMARY}"
        return run, ""
    runs = sorted(Path(args.runs_dir).glob(f"*/{SUMMARY}"), key=lambda p: p.stat().st_mtime)
    if not runs:
        return None, (f"no SIL run found (no `{Path(args.runs_dir).name}/*/{SUMMARY}`; "
                      "`make sil` writes one)")
    return runs[-1].parent, ""


def flatten(obj, prefix=""):
    """Nested dicts as (dotted key, value) pairs; lists of numbers stay whole."""
    rows = []
    if isinstance(obj, dict):
        for k, v in obj.items():
            rows += flatten(v, f"{prefix}.{k}" if prefix else str(k))
    else:
        rows.append((prefix, obj))
    return rows


def _is_num(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def tracking_cell(rows):
    """A one-line digest of the joint tracking errors for the report's summary table."""
    picks = {}
    for key, v in rows:
        k = key.lower()
        if "track" not in k:
            continue
        vals = [x for x in (v if isinstance(v, list) else [v]) if _is_num(x)]
        if not vals:
            continue
        for tag in ("rms", "max", "final"):
            if k.endswith(tag) or f".{tag}" in k or f"{tag}_" in k.rsplit(".", 1)[-1]:
                picks.setdefault(tag, []).extend(abs(float(x)) for x in vals)
    if not picks:
        return None
    return ", ".join(f"{tag} {max(vals):.3g}" for tag, vals in picks.items())


FIG_ORDER = ("joints", "tracking_error", "base", "torques", "conservation", "timing")
"""PNG stems in the order the report shows them (the rest follow by name)."""

FIG_CAPTIONS = {
    "joints": "desired (the paper's Fig. 8) and actual joint angles (its Fig. 9)",
    "tracking_error": "joint tracking error",
    "base": "base attitude and CoM position",
    "torques": "commanded torques",
    "conservation": "momentum drift and energy balance",
    "timing": "controller timing",
}


def get(summary, path):
    """The value at a dotted path of summary.json, or None."""
    v = summary
    for key in path.split("."):
        if not isinstance(v, dict) or key not in v:
            return None
        v = v[key]
    return v


def collect(args, out):
    """Everything the SIL section needs, as a dict (available False when there is no run)."""
    run, reason = find_run(args)
    if run is None:
        return {"available": False, "reason": reason, "summary_cell": "SIL section not available"}
    summary = json.loads((run / SUMMARY).read_text(encoding="utf-8"))
    pngs = {p.stem: p for p in run.glob("*.png")}
    order = [k for k in FIG_ORDER if k in pngs] + sorted(k for k in pngs if k not in FIG_ORDER)
    figures = {}
    for stem in order:
        name = f"sil_{stem}.png"
        shutil.copyfile(pngs[stem], Path(out) / name)
        figures[f"sil_{stem}"] = name
    rows = flatten(summary)
    along = get(summary, "tracking.max_along_trajectory_all_rad")
    final = get(summary, "tracking.final_all_rad")
    if _is_num(along) and _is_num(final):
        cell = f"max error along the path {along:.2e} rad, final {final:.2e} rad"
    else:
        cell = tracking_cell(rows)
        cell = f"tracking error (rad): {cell}" if cell else f"see section 4 ({run.name})"
    numbers = {k: v for k, v in rows if _is_num(v) or isinstance(v, (str, list))}
    return {"available": True, "run": str(run), "summary": summary, "rows": rows,
            "figures": figures, "numbers": numbers, "summary_cell": cell}


def _value(v, fmt_num):
    if _is_num(v):
        return fmt_num(v) if isinstance(v, float) else str(v)
    if isinstance(v, list):
        if not v:
            return "none"
        if all(_is_num(x) for x in v):
            return "[" + ", ".join(fmt_num(x) if isinstance(x, float) else str(x)
                                   for x in v) + "]"
        return ", ".join(str(x) for x in v).replace("|", "/")
    if v is None:
        return "not recorded"
    if isinstance(v, dict) and not v:
        return "none"
    return str(v).replace("|", "/")


def _deg(v):
    return f"{float(np.degrees(v)):.6f}" if _is_num(v) else None


def _scaled(v, k):
    if _is_num(v):
        return v * k
    if isinstance(v, list) and v and all(_is_num(x) for x in v):
        return [x * k for x in v]
    return None


def key_rows(summary, ours, fmt_num):
    """The headline numbers of the run, with the report's own prediction where there is one."""
    ours = ours or {}
    g = lambda path: get(summary, path)  # noqa: E731
    spec = [
        ("joint tracking error, RMS (rad)", g("tracking.rms_rad"), None),
        ("joint tracking error, max along the path (rad)",
         g("tracking.max_along_trajectory_rad"), None),
        ("joint tracking error, final (rad)", g("tracking.final_rad"), None),
        ("base rotation angle, final (deg)", _deg(g("base.attitude_change_final_rad")),
         ours.get("angle_deg")),
        ("base rotation from the core's predicted twist (deg)",
         _deg(g("base.attitude_vs_core.attitude_change_core_rad")), ours.get("angle_deg")),
        ("base rotation vector, final (rad)", g("base.attitude_rotvec_final_rad"),
         ours.get("rotvec")),
        ("base CoM displacement, final (mm)", _scaled(g("base.position_delta_final_m"), 1e3),
         ours.get("pos_mm")),
        ("linear momentum drift (relative)", g("momentum.linear_drift_rel"), None),
        ("angular momentum drift (relative)", g("momentum.angular_drift_rel"), None),
        ("energy balance error (relative)", g("energy.balance_error_rel"), None),
        ("controller compute time p50 / p99 / max (µs)",
         [g("timing.compute_us.p50"), g("timing.compute_us.p99"), g("timing.compute_us.max")],
         None),
        ("wake-up lateness p99 / max (µs)",
         [g("timing.lateness_us.p99"), g("timing.lateness_us.max")], None),
        ("overruns", g("timing.overruns"), None),
        ("states dropped / commands dropped",
         [g("messages.state.dropped"), g("messages.command.dropped")], None),
        ("command faults seen", g("faults.command_faults_seen"), None),
        ("final controller mode", g("faults.final_mode"), None),
        ("saturated commands", g("faults.saturated_commands"), None),
    ]
    rows = []
    for label, v, mine in spec:
        if isinstance(v, list) and v and all(x is None for x in v):
            continue
        if v is None:
            continue
        v = [x for x in v if x is not None] if isinstance(v, list) and None in v else v
        if isinstance(mine, np.ndarray):
            mine = mine.tolist()
        elif _is_num(mine):
            mine = f"{mine:.6f}"
        rows.append([label, _value(v, fmt_num),
                     "-" if mine is None else _value(mine, fmt_num)])
    return rows


NO_KEYS = "(none of the expected keys are in summary.json)"


def section(sil, fmt_num, fmt_table, ours=None):
    """Section 4 of the report (markdown). ours: the report's own base-motion prediction
    (angle_deg, rotvec, pos_mm) from the core along the desired path, to compare with."""
    if not sil["available"]:
        return f"""## 4. The SIL run (Figs. 8-9)

The SIL section is not available: {sil['reason']}. Run `make sil`, then `make report`
(or pass `--sil-run runs/<name>`) to include the lockstep run's plots and summary.
"""
    figs = "\n\n".join(
        f"![{key}]({name})\n\n*{FIG_CAPTIONS.get(key[4:], key[4:].replace('_', ' '))}*"
        for key, name in sil["figures"].items())
    rows = [[f"`{k}`", _value(v, fmt_num)] for k, v in sil["rows"]]
    keys = key_rows(sil["summary"], ours, fmt_num)
    scen = sil["summary"].get("scenario")
    scen_txt = (", ".join(f"{k} = {_value(v, fmt_num)}" for k, v in flatten(scen))
                if isinstance(scen, dict) else _value(scen, fmt_num))
    return f"""## 4. The SIL run (Figs. 8-9)

Run `{Path(sil['run']).name}` (`{sil['run']}`): the paper's scenario end to end, the
controller and the plant exchanging SBMS_STATE and SBMS_COMMAND over LCM, the plant
integrating the full floating-base dynamics (docs/design.md#8-sil-run-directory). Scenario: {scen_txt}.

{figs if figs else "(the run directory holds no PNG plots)"}

Headline numbers (from its `summary.json`; the last column is this report's own prediction
of section 2, integrated from the core's zero-momentum twist along the desired path):

{fmt_table(["quantity", "SIL run", "section 2"], keys) if keys else NO_KEYS}

All of `summary.json`:

{fmt_table(["key", "value"], rows)}
"""


def summary_numbers_ok(sil):
    """True if every numeric summary value is finite (for tests)."""
    return all(np.isfinite(v) for k, v in sil.get("rows", []) if _is_num(v))
