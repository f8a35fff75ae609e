"""The coverage ratchet: per-file floors of line and branch coverage (`make coverage`).

    python -m sbms_tools.coverage_floor --summary SUMMARY.json
        prints the per-file table (lines, branches) of a gcovr --json-summary file
    python -m sbms_tools.coverage_floor --floor tests/coverage-floor.json SUMMARY.json
        exits 1 when any file of the floor file is below its floor (lines or branches) or
        was not measured at all; one line per failure names the file and the metric
    python -m sbms_tools.coverage_floor --floor tests/coverage-floor.json --raise SUMMARY.json
        the same check, then (when it passes) every floor goes up to the measured figure and
        a measured file without a floor gets one; a floor never goes down

The floor file (JSON): {"files": {"<path>": {"lines": <percent>, "branches": <percent>}},
"margins": {"<path>": {"lines": <points>, "branches": <points>}}}, percentages with one
decimal. A measured percentage is rounded down to one decimal before it is compared or
written, so a floor raised from a run is met by the same run. A file with no branch (or no
line) counts as 100 %. A margin (optional, per file) is kept below the measured figure when
the floor is raised: for the files that real-time runs exercise, whose paths (overruns,
skipped steps, drains) depend on the host's timing, so that the same tests give a figure a
few tenths of a point either way; the check itself compares with the floor only.

Exit status: 0 all floors met, 1 a file below its floor or missing, 2 bad input (one line
naming the file and the reason).
"""

import argparse
import json
import math
import sys
from pathlib import Path

METRICS = (("lines", "line"), ("branches", "branch"))
"""(name in the floor file, prefix of gcovr's summary fields)."""


class InputError(ValueError):
    """A summary or floor file that cannot be used (the message names it)."""


def _percent(covered, total):
    """Percentage rounded down to one decimal; 100 for an empty total."""
    if total == 0:
        return 100.0
    return math.floor(1000.0 * covered / total) / 10.0


def load_summary(path):
    """{file: {"lines": pct, "branches": pct, "line_total": n, ...}} from a gcovr JSON summary."""
    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, ValueError) as e:
        raise InputError(f"{path}: cannot read the gcovr summary: {e}") from e
    files = doc.get("files") if isinstance(doc, dict) else None
    if not isinstance(files, list):
        raise InputError(f"{path}: not a gcovr --json-summary file (no \"files\" list)")
    out = {}
    for f in files:
        try:
            name = f["filename"]
            row = {}
            for metric, prefix in METRICS:
                total, covered = int(f[f"{prefix}_total"]), int(f[f"{prefix}_covered"])
                row[metric] = _percent(covered, total)
                row[f"{prefix}_total"], row[f"{prefix}_covered"] = total, covered
        except (KeyError, TypeError, ValueError) as e:
            raise InputError(f"{path}: a file entry lacks {e} (filename, line_/branch_total, "
                             f"line_/branch_covered)") from e
        out[name] = row
    return out


def load_margins(path):
    """{file: {"lines": points, "branches": points}} of the floor file (none: {})."""
    p = Path(path)
    if not p.exists():
        return {}
    try:
        doc = json.loads(p.read_text())
    except (OSError, ValueError) as e:
        raise InputError(f"{path}: cannot read the floor file: {e}") from e
    margins = doc.get("margins", {}) if isinstance(doc, dict) else {}
    if not isinstance(margins, dict):
        raise InputError(f"{path}: \"margins\" must be an object")
    out = {}
    for name, m in margins.items():
        if not isinstance(m, dict):
            raise InputError(f"{path}: margins: {name}: not an object with lines and branches")
        row = {}
        for metric, _ in METRICS:
            v = m.get(metric, 0.0)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 <= v <= 100.0:
                raise InputError(f"{path}: margins: {name}: {metric} must be in [0, 100] points")
            row[metric] = float(v)
        out[name] = row
    return out


def load_floor(path):
    """{file: {"lines": pct, "branches": pct}} from the floor file (an absent file: none)."""
    p = Path(path)
    if not p.exists():
        return {}
    try:
        doc = json.loads(p.read_text())
    except (OSError, ValueError) as e:
        raise InputError(f"{path}: cannot read the floor file: {e}") from e
    files = doc.get("files") if isinstance(doc, dict) else None
    if not isinstance(files, dict):
        raise InputError(f"{path}: no \"files\" object")
    out = {}
    for name, fl in files.items():
        if not isinstance(fl, dict):
            raise InputError(f"{path}: {name}: not an object with lines and branches")
        row = {}
        for metric, _ in METRICS:
            v = fl.get(metric, 0.0)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 <= v <= 100.0:
                raise InputError(f"{path}: {name}: {metric} must be a percentage in [0, 100]")
            row[metric] = float(v)
        out[name] = row
    return out


def check(summary, floor):
    """One message per file below its floor or missing from the summary (empty: all met)."""
    failures = []
    for name in sorted(floor):
        got = summary.get(name)
        if got is None:
            failures.append(f"coverage floor: {name}: not measured (the file has a floor "
                            f"in the floor file but no coverage data)")
            continue
        for metric, _ in METRICS:
            if got[metric] < floor[name][metric]:
                failures.append(f"coverage floor: {name}: {metric} {got[metric]:.1f} % is below "
                                f"its floor {floor[name][metric]:.1f} %")
    return failures


def raised(summary, floor, margins=None):
    """The floors after a run: max(floor, measured - margin) per metric, and a floor for
    new files."""
    out = {}
    margins = margins or {}
    for name in sorted(set(floor) | set(summary)):
        row = {}
        for metric, _ in METRICS:
            old = floor.get(name, {}).get(metric, 0.0)
            if name in summary:
                margin = margins.get(name, {}).get(metric, 0.0)
                new = max(0.0, math.floor(10.0 * (summary[name][metric] - margin) + 1e-9) / 10.0)
            else:
                new = old
            row[metric] = max(old, new)
        out[name] = row
    return out


def write_floor(path, floors, margins=None):
    doc = {
        "comment": "Per-file floors of line and branch coverage in percent (make coverage, "
                   "tools/sbms_tools/coverage_floor.py): a file below its floor fails the "
                   "check; make coverage-raise-floor raises them, never lowers them, keeping "
                   "a file's margin (points) below the measured figure where one is given.",
        "files": floors,
    }
    if margins:
        doc["margins"] = margins
    Path(path).write_text(json.dumps(doc, indent=2, sort_keys=False) + "\n")


def table(summary):
    """The text summary: per file lines and branches, then the totals."""
    w = max([len(n) for n in summary] + [len("TOTAL")])
    rows = [f"{'file':<{w}}  {'lines':>16}  {'branches':>16}", "-" * (w + 36)]
    tl = cl = tb = cb = 0
    for name in sorted(summary):
        s = summary[name]
        rows.append(f"{name:<{w}}  {s['lines']:5.1f} % {s['line_covered']:4d}/{s['line_total']:<4d}"
                    f"  {s['branches']:5.1f} % {s['branch_covered']:4d}/{s['branch_total']:<4d}")
        tl += s["line_total"]
        cl += s["line_covered"]
        tb += s["branch_total"]
        cb += s["branch_covered"]
    rows.append("-" * (w + 36))
    rows.append(f"{'TOTAL':<{w}}  {_percent(cl, tl):5.1f} % {cl:4d}/{tl:<4d}"
                f"  {_percent(cb, tb):5.1f} % {cb:4d}/{tb:<4d}")
    return "\n".join(rows)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m sbms_tools.coverage_floor",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("summary_json", help="gcovr --json-summary output")
    ap.add_argument("--floor", help="the floor file (tests/coverage-floor.json)")
    ap.add_argument("--raise", dest="raise_", action="store_true",
                    help="after a passing check, raise the floors to the measured figures")
    ap.add_argument("--summary", action="store_true", help="print the per-file table")
    a = ap.parse_args(argv)
    if a.raise_ and not a.floor:
        print("coverage_floor: --raise needs --floor", file=sys.stderr)
        return 2
    try:
        summary = load_summary(a.summary_json)
        if a.summary:
            print(table(summary))
        if not a.floor:
            return 0
        floor = load_floor(a.floor)
        margins = load_margins(a.floor)
    except InputError as e:
        print(f"coverage_floor: {e}", file=sys.stderr)
        return 2
    failures = check(summary, floor)
    for f in failures:
        print(f, file=sys.stderr)
    if failures:
        print(f"coverage floor: {len(failures)} below the floor ({a.floor}); "
              f"add the tests that cover them back (floors never go down)", file=sys.stderr)
        return 1
    if a.raise_:
        new = raised(summary, floor, margins)
        up = sum(1 for n in new for m, _ in METRICS if new[n][m] > floor.get(n, {}).get(m, -1.0))
        write_floor(a.floor, new, margins)
        print(f"coverage floor: {a.floor}: {up} floors raised or added")
    else:
        print(f"coverage floor: {len(floor)} files at or above their floors ({a.floor})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
