"""Flags tests that assert a wall-clock figure (docs/requirements.md, SBMS-QA-008).

    python -m sbms_tools.wallclock_lint [FILE_OR_DIR ...]     (default: tools/tests)

A wall-clock time, rate or latency is the host's load as much as the code's: make test does
not assert one (make bench-rt measures them). Per function of each test file (Python's own
parser, no regular expressions over the text), a name is a wall-clock figure when it is
assigned from an expression that reads a clock (time.monotonic, time.perf_counter,
time.time, their _ns forms, rig.mono_s / mono_s), a timing key (below), the log's receive
times (log_timestamps, the tests' log_times helper), or from an expression over such names
(assignments, augmented assignments, for targets, comprehensions; tuples element-wise
not distinguished: a tuple assigned from a clock taints all its names). A node's timing
figures are wall-clock too: a subscript with one of the keys in TIMING_KEYS (the summaries'
compute_us, lateness_us, ...). An `assert` whose test reads a clock, such a name or such a
key is a finding, unless its line (or the line above) carries the pragma

    # load-free: <why the host's load cannot fail it>

e.g. a lower bound that a loaded host only makes larger, a count of a histogram, an
ordering of percentiles. Not followed: a figure returned by one function (a rig case) and
asserted by another under a key of its own choosing; those are for review. process_time (CPU time of the process itself) and resource.getrusage
are not clocks here: a CPU-time bound with a wide margin is what a test may use instead.

Exit status 0 without findings, 1 with (one line each: file:line: the assert), 2 for a
file that does not parse.
"""

import ast
import sys
from pathlib import Path

CLOCKS = {"monotonic", "perf_counter", "time", "monotonic_ns", "perf_counter_ns", "time_ns", "mono_s"}
TIMING_KEYS = {"compute_us", "lateness_us", "lateness_hist_us", "rx_queue_us", "overruns", "wall_s",
               "skipped_s", "cycles_skipped", "compute_max_us", "lateness_max_us", "realtime_factor",
               "rate_per_s", "burst_s"}
PRAGMA = "load-free:"


def _reads_clock(node):
    for n in ast.walk(node):
        if isinstance(n, ast.Call):
            f = n.func
            name = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else None
            if name in CLOCKS:
                # time.time / time.monotonic / rig.mono_s / mono_s; not datetime or others
                if isinstance(f, ast.Name) and name != "mono_s":
                    continue
                if isinstance(f, ast.Attribute) and not (isinstance(f.value, ast.Name)
                                                         and f.value.id in ("time", "rig")):
                    continue
                return True
    return False


def _source(node):
    """Does the expression read a wall-clock figure: a clock, a timing key, the log's
    receive times (lcmlog's log_timestamps, the tests' log_times helper)?"""
    if _reads_clock(node) or _timing_key(node):
        return True
    for n in ast.walk(node):
        if isinstance(n, ast.Attribute) and n.attr == "log_timestamps":
            return True
        if isinstance(n, ast.Call) and isinstance(n.func, ast.Name) and n.func.id == "log_times":
            return True
    return False


def _names(node):
    return {n.id for n in ast.walk(node) if isinstance(n, ast.Name)}


def _timing_key(node):
    for n in ast.walk(node):
        if isinstance(n, ast.Subscript):
            s = n.slice
            if isinstance(s, ast.Constant) and s.value in TIMING_KEYS:
                return s.value
        if isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute) and n.func.attr == "get" \
                and n.args and isinstance(n.args[0], ast.Constant) and n.args[0].value in TIMING_KEYS:
            return n.args[0].value
    return None


def _targets(t):
    return {n.id for n in ast.walk(t) if isinstance(n, ast.Name)}


def _tainted(func):
    """The names of a function that hold wall-clock figures (a fixed point over its
    assignments, in any order, so that a loop's later assignment counts too)."""
    tainted = set()
    assigns = []
    for n in ast.walk(func):
        if isinstance(n, ast.Assign):
            assigns.append((set().union(*(_targets(t) for t in n.targets)), n.value))
        elif isinstance(n, (ast.AugAssign, ast.AnnAssign)) and n.value is not None:
            assigns.append((_targets(n.target), n.value))
        elif isinstance(n, (ast.For, ast.comprehension)):
            assigns.append((_targets(n.target), n.iter))
        elif isinstance(n, ast.NamedExpr):
            assigns.append((_targets(n.target), n.value))
    changed = True
    while changed:
        changed = False
        for names, value in assigns:
            if names - tainted and (_source(value) or _names(value) & tainted):
                tainted |= names
                changed = True
    return tainted


def check_source(text, filename="<text>"):
    """Findings of one file's text: (line, why, source line)."""
    tree = ast.parse(text, filename=filename)
    lines = text.splitlines()
    out = []
    funcs = [n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))]
    seen = set()
    for func in funcs:
        tainted = _tainted(func)
        for n in ast.walk(func):
            if not isinstance(n, ast.Assert) or n.lineno in seen:
                continue
            why = None
            if _reads_clock(n.test):
                why = "reads the wall clock"
            elif _names(n.test) & tainted:
                why = "a wall-clock figure: " + ", ".join(sorted(_names(n.test) & tainted))
            else:
                key = _timing_key(n.test)
                if key:
                    why = f"a timing figure: {key}"
                elif _source(n.test):
                    why = "the log's receive times"
            if why is None:
                continue
            here = lines[n.lineno - 1] if n.lineno <= len(lines) else ""
            above = lines[n.lineno - 2] if n.lineno >= 2 else ""
            end = lines[(n.end_lineno or n.lineno) - 1]
            if PRAGMA in here or PRAGMA in end or above.strip().startswith("#") and PRAGMA in above:
                continue
            seen.add(n.lineno)
            out.append((n.lineno, why, here.strip()))
    return sorted(out)


def main(argv=None):
    args = sys.argv[1:] if argv is None else argv
    root = Path(__file__).resolve().parents[1] / "tests"
    paths = []
    for a in (args or [str(root)]):
        p = Path(a)
        paths += sorted(p.glob("test_*.py")) if p.is_dir() else [p]
    bad = 0
    for p in paths:
        try:
            found = check_source(p.read_text(), str(p))
        except SyntaxError as e:
            print(f"{p}: does not parse: {e}", file=sys.stderr)
            return 2
        for line, why, src in found:
            print(f"{p}:{line}: asserts {why}: {src}")
            bad += 1
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
