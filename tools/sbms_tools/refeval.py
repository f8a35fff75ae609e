"""The reference model behind the sbms-eval line protocol
(docs/design.md#5-sbms-eval-the-core-as-a-command).

  python3 -m sbms_tools.refeval --model models/table1.json < in.jsonl > out.jsonl

One JSON object per input line, {"q":[n], "qd":[n] (optional), "base_twist":[6]
(optional), "base_pose":[7] (optional)}, gives one output line with the keys of
docs/design.md#5-sbms-eval-the-core-as-a-command (17 significant digits), and with a
base pose also ee_I, quat_I_ee, Jstar_I and Jstar_dot_qd (docs/design-notes.md), or
{"error": "..."} for a bad line (an unknown key is one, named as sbms-eval names it). Exit status 1 if any line failed, 2 for a bad
model or bad arguments. Useful to exercise the comparison tool and to hand-check numbers.
"""

import argparse
import json
import math
import sys

import numpy as np

from . import reference
from .model import ModelError, load, nul_escape, shown_key

LINE_KEYS = ("q", "qd", "base_twist", "base_pose")
"""The keys of an input line; any other is refused, as sbms-eval does (a misspelt key
would silently change the answer)."""


def _fmt(x):
    """Nested lists of floats printed with 17 significant digits."""
    if isinstance(x, np.ndarray):
        return "[" + ",".join(_fmt(v) for v in x) + "]"
    return format(float(x), ".17g")


def format_output(result, task=None):
    """One output line for an evaluate() result: the section-5 keys in order, then the
    task-space keys when a task_terms() result is given."""
    items = [(k, result[k]) for k in reference.EVAL_KEYS]
    if task is not None:
        items += [("ee_I", task["ee_I"]), ("quat_I_ee", task["quat_I_ee"]),
                  ("Jstar_I", task["Jstar_I"]), ("Jstar_dot_qd", task["b_kinematic"])]
    return "{" + ",".join(f'"{k}":{_fmt(np.asarray(v))}' for k, v in items) + "}"


def _vec(obj, key, size):
    v = obj[key]
    if not isinstance(v, list) or len(v) != size:
        raise ValueError(f"{key}: expected {size} numbers")
    if not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
               for x in v):
        raise ValueError(f"{key}: not finite numbers")
    return np.array(v, dtype=np.float64)


def eval_line(model, line):
    """Evaluate one input line; returns the output line (an error object for a bad line)."""
    try:
        pos = nul_escape(line)
        if pos is not None:
            col = len(line[:pos].encode("utf-8", "surrogatepass")) + 1     # sbms-eval counts bytes
            raise ValueError(f"invalid JSON: \\u0000 escape at column {col}")
        obj = json.loads(line)
        if not isinstance(obj, dict):
            raise ValueError('expected a JSON object with "q"')
        for key in obj:
            if key not in LINE_KEYS:
                shown = shown_key(key) if key != "" else ""     # already in quotes
                raise ValueError(f'unknown key "{shown}" (expected {", ".join(LINE_KEYS)})')
        if "q" not in obj:
            raise ValueError("q: missing")
        q = _vec(obj, "q", model.n)
        qd = _vec(obj, "qd", model.n) if "qd" in obj else None
        tw = _vec(obj, "base_twist", 6) if "base_twist" in obj else None
        pose = _vec(obj, "base_pose", 7) if "base_pose" in obj else None
        if pose is not None and not np.linalg.norm(pose[3:]) > 1e-6:
            raise ValueError("base_pose: the quaternion (elements 3..6) has zero length")
        task = reference.task_terms(model, q, qd, pose, tw) if pose is not None else None
        return format_output(reference.evaluate(model, q, qd, tw), task), True
    except (ValueError, TypeError, np.linalg.LinAlgError) as exc:
        return json.dumps({"error": str(exc)}), False


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", required=True, help="model JSON file")
    try:
        args = ap.parse_args(argv)
    except SystemExit as exc:
        return 2 if exc.code else 0
    try:
        model = load(args.model)
    except (ModelError, OSError) as exc:
        print(f"refeval: {args.model}: {exc}", file=sys.stderr)
        return 2
    status = 0
    for line in sys.stdin:
        if not line.strip():
            continue
        out, ok = eval_line(model, line)
        status = status if ok else 1
        sys.stdout.write(out + "\n")
    sys.stdout.flush()
    return status


if __name__ == "__main__":
    sys.exit(main())
