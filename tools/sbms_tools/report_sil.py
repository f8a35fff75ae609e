"""The SIL section of the validation report: a run directory of `make sil` (DESIGN.md
section 8: summary.json and PNG plots beside the LCM log) shown as tables and figures.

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


def collect(args, out):
    """Everything the SIL section needs, as a dict (available False when there is no run)."""
    run, reason = find_run(args)
    if run is None:
        return {"available": False, "reason": reason, "summary_cell": "SIL section not available"}
    summary = json.loads((run / SUMMARY).read_text(encoding="utf-8"))
    figures = {}
    for png in sorted(run.glob("*.png")):
        name = f"sil_{png.name}"
        shutil.copyfile(png, Path(out) / name)
        figures[f"sil_{png.stem}"] = name
    rows = flatten(summary)
    cell = tracking_cell(rows)
    numbers = {k: v for k, v in rows if _is_num(v) or isinstance(v, (str, list))}
    return {"available": True, "run": str(run), "summary": summary, "rows": rows,
            "figures": figures, "numbers": numbers,
            "summary_cell": f"max tracking error (rad): {cell}" if cell
            else f"see section 4 ({run.name})"}


def _value(v, fmt_num):
    if _is_num(v):
        return fmt_num(v) if isinstance(v, float) else str(v)
    if isinstance(v, list):
        if all(_is_num(x) for x in v):
            return "[" + ", ".join(fmt_num(x) if isinstance(x, float) else str(x)
                                   for x in v) + "]"
        return json.dumps(v)
    if v is None:
        return "none"
    return str(v).replace("|", "/")


def section(sil, fmt_num, fmt_table):
    """Section 4 of the report (markdown)."""
    if not sil["available"]:
        return f"""## 4. The SIL run (Figs. 8-9)

The SIL section is not available: {sil['reason']}. Run `make sil`, then `make report`
(or pass `--sil-run runs/<name>`) to include the lockstep run's plots and summary.
"""
    figs = "\n\n".join(f"![{key}]({name})" for key, name in sil["figures"].items())
    rows = [[f"`{k}`", _value(v, fmt_num)] for k, v in sil["rows"]]
    return f"""## 4. The SIL run (Figs. 8-9)

Run `{Path(sil['run']).name}` (`{sil['run']}`): the paper's scenario end to end, the
controller node and the plant node over LCM (see its `summary.json`, DESIGN.md section 8).

{figs if figs else "(the run directory holds no PNG plots)"}

{fmt_table(["summary.json", "value"], rows)}
"""


def summary_numbers_ok(sil):
    """True if every numeric summary value is finite (for tests)."""
    return all(np.isfinite(v) for k, v in sil.get("rows", []) if _is_num(v))
