"""Compare the firmware core (sbms-eval, docs/design.md#5-sbms-eval-the-core-as-a-command)
with the reference model.

  python3 -m sbms_tools.compare --eval build/host/bin/sbms-eval --model models/table1.json \\
      --samples 200 --seed 1 [--base-twist] [--tol 1e-10] [--json out.json]

Draws random samples q ~ U[-pi, pi]^n, qd ~ U[-1, 1]^n and, with --base-twist, a given
base twist [v0; w0] ~ U[-0.5, 0.5]^6 (m/s, rad/s); otherwise the core uses the
zero-momentum twist of eq. (3). All samples go to one `sbms-eval --model FILE` process as
JSON lines. Per quantity and sample the error is norm-wise relative,

    err = ||C - R||_inf / max(||R||_inf, 1e-300),

with ||X||_inf the largest absolute entry of the array (C: core, R: reference). For cstar the
floor is max(||R||_inf, ||Hstar||_inf * ||qd||_inf^2 * 1e-3, 1e-300), because c* is
quadratic in the velocities and may vanish while its rounding error, of order
||H*|| ||qd||^2 eps, does not. The table lists the max and median error and the worst
sample; the exit status is 1 if any error exceeds --tol, if a line came back with an error
or a key is missing, and 2 when the evaluator cannot be run or fails on the model.

--eval may also be a command line with arguments (split like a shell would), e.g.
"python3 -m sbms_tools.refeval" to check this tool against the reference itself.
"""

import argparse
import json
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np

from . import DEFAULT_EVAL, reference
from .model import ModelError, load

QUANTITIES = reference.EVAL_KEYS
TWIST_RANGE = 0.5
"""Half-width of the uniform base-twist distribution (m/s and rad/s)."""


class EvalError(RuntimeError):
    """The evaluator could not be run or rejected the model."""


def draw_samples(n, samples, seed, base_twist=False):
    """Random inputs: list of dicts with q, qd (and base_twist) as float lists."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(samples):
        s = {"q": rng.uniform(-np.pi, np.pi, n).tolist(),
             "qd": rng.uniform(-1.0, 1.0, n).tolist()}
        if base_twist:
            s["base_twist"] = rng.uniform(-TWIST_RANGE, TWIST_RANGE, 6).tolist()
        out.append(s)
    return out


def eval_command(spec):
    """The evaluator as an argv list: a path, or a command line with arguments."""
    spec = str(spec)
    return [spec] if Path(spec).exists() else shlex.split(spec)


def run_eval(eval_spec, model_path, inputs, timeout=600, cwd=None):
    """Run the evaluator on the inputs; returns (list of output dicts, exit status)."""
    cmd = eval_command(eval_spec) + ["--model", str(model_path)]
    text = "".join(json.dumps(s) + "\n" for s in inputs)
    try:
        proc = subprocess.run(cmd, input=text, capture_output=True, text=True,
                              timeout=timeout, cwd=cwd)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise EvalError(f"cannot run {cmd}: {exc}") from None
    if proc.returncode == 2:
        raise EvalError(f"{cmd} failed with status 2: {proc.stderr.strip()}")
    lines = proc.stdout.splitlines()
    if len(lines) != len(inputs):
        raise EvalError(f"{cmd}: {len(lines)} output lines for {len(inputs)} inputs "
                        f"(status {proc.returncode}): {proc.stderr.strip()[:500]}")
    return [json.loads(line) for line in lines], proc.returncode


def inf_norm(x):
    """Largest absolute entry of an array (0 for an empty one)."""
    x = np.asarray(x, np.float64)
    return float(np.max(np.abs(x))) if x.size else 0.0


def rel_error(key, core, ref, qd):
    """Norm-wise relative error of one quantity (see the module doc for the cstar floor)."""
    R = np.asarray(ref[key], np.float64)
    C = np.asarray(core[key], np.float64)
    if C.shape != R.shape:
        return np.inf
    floor = max(inf_norm(R), 1e-300)
    if key == "cstar":
        floor = max(floor, inf_norm(ref["Hstar"]) * inf_norm(qd) ** 2 * 1e-3)
    return inf_norm(C - R) / floor


def compare(eval_spec, model_path, samples=200, seed=1, base_twist=False, cwd=None):
    """Run the comparison; returns a dict with per-quantity errors (samples,) and failures."""
    model = load(model_path)
    inputs = draw_samples(model.n, samples, seed, base_twist)
    outputs, status = run_eval(eval_spec, model_path, inputs, cwd=cwd)
    errors = {k: np.full(samples, np.nan) for k in QUANTITIES}
    failures = []
    for s, (inp, out) in enumerate(zip(inputs, outputs)):
        if "error" in out:
            failures.append((s, f"error line: {out['error']}"))
            continue
        missing = [k for k in QUANTITIES if k not in out]
        if missing:
            failures.append((s, f"missing keys {missing}"))
            continue
        ref = reference.evaluate(model, inp["q"], inp["qd"], inp.get("base_twist"))
        for k in QUANTITIES:
            errors[k][s] = rel_error(k, out, ref, inp["qd"])
    return {"model": str(model_path), "n": model.n, "samples": samples, "seed": seed,
            "base_twist": base_twist, "status": status, "errors": errors,
            "failures": failures, "inputs": inputs}


def summarize(result, tol):
    """Rows (quantity, max, median, worst sample, ok) of a compare() result."""
    rows = []
    for k, e in result["errors"].items():
        if np.all(np.isnan(e)):
            rows.append((k, np.nan, np.nan, -1, False))
            continue
        worst = int(np.nanargmax(e))
        mx = float(e[worst])
        rows.append((k, mx, float(np.nanmedian(e)), worst, bool(mx <= tol)))
    return rows


def format_table(result, rows, tol):
    """The printed report."""
    head = (f"{result['model']}: n={result['n']}, {result['samples']} samples, "
            f"seed {result['seed']}, base twist "
            f"{'given' if result['base_twist'] else 'zero momentum'}, tol {tol:g}")
    lines = [head, f"{'quantity':<12} {'max rel err':>12} {'median':>12} {'worst':>6}  ok"]
    for k, mx, med, worst, ok in rows:
        lines.append(f"{k:<12} {mx:12.3e} {med:12.3e} {worst:6d}  {'ok' if ok else 'FAIL'}")
    for s, msg in result["failures"][:10]:
        lines.append(f"sample {s}: {msg}")
    if len(result["failures"]) > 10:
        lines.append(f"... {len(result['failures']) - 10} more failed samples")
    return "\n".join(lines)


def _num(x):
    """A float for JSON (null for NaN)."""
    return None if np.isnan(x) else float(x)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--eval", default=str(DEFAULT_EVAL),
                    help="sbms-eval executable or command line (default: %(default)s)")
    ap.add_argument("--model", required=True, help="model JSON file")
    ap.add_argument("--samples", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--base-twist", action="store_true",
                    help="give random base twists instead of zero momentum")
    ap.add_argument("--tol", type=float, default=1e-10)
    ap.add_argument("--json", help="write the per-quantity summary here")
    args = ap.parse_args(argv)
    try:
        result = compare(args.eval, args.model, args.samples, args.seed, args.base_twist)
    except (EvalError, ModelError, OSError) as exc:
        print(f"compare: {exc}", file=sys.stderr)
        return 2
    rows = summarize(result, args.tol)
    print(format_table(result, rows, args.tol))
    ok = all(r[4] for r in rows) and not result["failures"]
    if args.json:
        summary = {"model": result["model"], "n": result["n"], "samples": result["samples"],
                   "seed": result["seed"], "base_twist": result["base_twist"],
                   "tol": args.tol, "ok": ok, "failures": len(result["failures"]),
                   "quantities": {k: {"max": _num(mx), "median": _num(med),
                                      "worst_sample": w, "ok": o}
                                  for k, mx, med, w, o in rows}}
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(summary, f, indent=2)
            f.write("\n")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
