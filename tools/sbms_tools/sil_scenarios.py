"""Every shipped fault scenario (tests/scenarios/*.json) flown over UDP once, its aims judged.

    python -m sbms_tools.sil_scenarios [--out DIR] [--only NAME,..] [--bin-dir DIR] [--gen-py DIR]

Each scenario goes through the path of `make sil SIL_SCENARIO=NAME`: `python -m
sbms_tools.sil --mode scenario --faults FILE --scenario-run` (plant, controller and logger as
processes in a private network namespace, the relay between them, the plant's own
sensor/actuator/payload faults, the scenario's model, plant model, gains, duration and first
goal). Lockstep when the file has no transport or process fault: then the run must be
bit-identical to the in-process run of the file, whose every aim and invariant the fault
matrix's checker judges (sil_aims.same_as_inproc). Real time otherwise: a run passes when
every process exits cleanly, every message is accounted for, torques are finite and within
tau_max, zero in FAULT, the first goal is not refused by the planner, and the scenario's
aims that a real-time run can judge whatever the host's load hold (sil_aims.scenario_aims:
a FAULT on a stall, a recovery after it); the others are listed as not judged, with the
reason. The flood scenarios are not flown here:
`--faults` refuses transport.flood, and floods over UDP are `make flood`'s
(tools/tests/test_flood.py). Writes OUT/matrix.md and OUT/matrix.json; exit status 0 iff
every flown scenario passed. `make sil-scenarios` (firmware/app/app.mk), run by .ci/run.
"""

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

REPO_DIR = Path(__file__).resolve().parents[2]
SCENARIO_DIR = REPO_DIR / "tests" / "scenarios"
FLOOD_REASON = "transport.flood is not injected over --faults; floods over UDP: make flood (test_flood.py)"


def is_flood(doc):
    return any(isinstance(f, dict) and f.get("type") == "transport.flood" for f in doc.get("faults") or [])


def fly(path, out, bin_dir, gen_py, extra=()):
    """One scenario over UDP: (exit status, summary dict or None, stderr tail)."""
    name = path.stem
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO_DIR / "tools"), str(gen_py)] +
                                        [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    argv = [sys.executable, "-m", "sbms_tools.sil", "--name", name, "--mode", "scenario", "--faults", str(path),
            "--scenario-run", "--no-plots", "--no-pingpong", "--quiet", "--runs-dir", str(out),
            "--bin-dir", str(bin_dir), "--gen-py", str(gen_py), *extra]
    r = subprocess.run(argv, env=env, cwd=REPO_DIR, capture_output=True, text=True, timeout=600)
    summ = out / name / "summary.json"
    return r.returncode, (json.loads(summ.read_text()) if summ.exists() else None), r.stderr.strip()[-400:]


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m sbms_tools.sil_scenarios", description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(REPO_DIR / "build" / "host" / "sil-scenarios"))
    ap.add_argument("--only", default=None, help="comma-separated scenario names")
    ap.add_argument("--bin-dir", default=os.environ.get("SBMS_BIN_DIR", str(REPO_DIR / "build" / "host" / "bin")))
    ap.add_argument("--gen-py", default=os.environ.get("SBMS_GEN_PY", str(REPO_DIR / "build" / "host" / "gen" / "py")))
    a = ap.parse_args(argv)
    out = Path(a.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    paths = sorted(SCENARIO_DIR.glob("*.json"))
    if a.only:
        want = set(a.only.split(","))
        paths = [p for p in paths if p.stem in want]
    rows, t0 = [], time.monotonic()
    for p in paths:
        doc = json.loads(p.read_text())
        if is_flood(doc):
            rows.append({"scenario": p.stem, "result": "not flown", "why": FLOOD_REASON})
            continue
        t1 = time.monotonic()
        status, s, err = fly(p, out, a.bin_dir, a.gen_py)
        row = {"scenario": p.stem, "exit": status, "wall_s": round(time.monotonic() - t1, 1),
               "result": "pass" if status == 0 and s and s.get("ok") else "FAIL"}
        if s:
            row["aims"] = s.get("aims")
            row["not_judged"] = s.get("aims_not_judged")
            row["goal"] = (s.get("goal_verdict") or {}).get("text")
            row["modes"] = (s.get("faults") or {}).get("commands_per_mode")
        else:
            row["stderr"] = err
        rows.append(row)
        print(f"sil-scenarios: {p.stem}: {row['result']}", flush=True)
    flown = [r for r in rows if r["result"] != "not flown"]
    failed = [r["scenario"] for r in flown if r["result"] != "pass"]
    (out / "matrix.json").write_text(json.dumps(rows, indent=1, default=str))
    md = [f"Fault scenarios over UDP: {len(flown)} flown, {len(flown) - len(failed)} passed, "
          f"{len(rows) - len(flown)} not flown, {time.monotonic() - t0:.0f} s.", "",
          "| scenario | result | goal | aims (figure: verdict) | not judged over UDP |", "| --- | --- | --- | --- | --- |"]
    for r in rows:
        aims = "; ".join(f"{x['aim']} {x['figure'] if x['figure'] is not None else '-'}: "
                         f"{'ok' if x['ok'] else 'FAILED'}" for x in r.get("aims") or [])
        nj = ", ".join(sorted(r.get("not_judged") or {})) if r["result"] != "not flown" else r["why"]
        md.append(f"| {r['scenario']} | {r['result']} | {r.get('goal', '-')} | {aims or '-'} | {nj} |")
    (out / "matrix.md").write_text("\n".join(md) + "\n")
    print(f"sil-scenarios: {len(flown)} flown over UDP, {len(failed)} failed" +
          (f": {', '.join(failed)}" if failed else "") + f"; {out / 'matrix.md'}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
