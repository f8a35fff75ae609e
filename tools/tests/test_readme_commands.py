"""The documented commands as tests: every command shown in the code blocks and tables of
README.md, docs/*.md, mk/README.md, firmware/app/README.md, sim/README.md, models/README.md
and tools/campaigns/README.md is run exactly as written from the repository root, or is on
ALLOWED below with the reason and where it is run; a command that is neither fails
test_every_documented_command_is_run_or_allowed, so a documented path cannot break unseen.

What counts as a command (extract(), tested on a small sample):
  - in a fenced block tagged sh, bash, shell or console: every line (a trailing `\\` joins
    the next, `# ...` comments and blank lines are dropped);
  - in an untagged fenced block: a line that starts with a program (make, python, python3,
    cd, echo, PYTHONPATH=..., .venv/bin/..., build/host/bin/..., sbms-...), with the
    indented lines under it (a synopsis);
  - in a table: a backticked span that starts with one of those, with an argument or, for
    make, alone (`make`, `make sil`).
Commands are run with a short duration where the Makefile already has an override for it
(an environment variable: SIL_DURATION, CAMPAIGN_RUNS, SOAK_SIM_S, REPORT_SAMPLES, ...),
never rewritten. Measured on the shared 2-core machine under load: 187 s for all of them,
of which `make report` 56 s and `make sil` 40 s (the paper's lockstep run, its ping-pong and
plots); `make report` runs only with SBMS_DOCS_ALL=1, which .ci/run sets (SLOW), so the
rest is part of make test: 105 s in a later run.
"""

import atexit
import json
import os
import re
import shlex
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
DOCS = ["README.md", *sorted(str(p.relative_to(REPO)) for p in (REPO / "docs").glob("*.md")), "mk/README.md",
        "firmware/app/README.md", "sim/README.md", "models/README.md", "tools/campaigns/README.md"]
SHELL_LANGS = {"sh", "bash", "shell", "console"}
PROGRAM = re.compile(r"^(make(\s|$)|python3?\s|cd\s|echo\s|PYTHONPATH=\S+\s|\.venv/bin/\S+|build/host/bin/\S+\s|"
                     r"sbms-[\w-]+\s)")


def extract(text):
    """The commands of one markdown text, in order (see the module doc)."""
    out, fence, block = [], None, []
    for line in text.splitlines():
        m = re.match(r"^\s*```\s*(\S*)", line)
        if m:
            if fence is None:
                fence, block = m.group(1).lower(), []
            else:
                out += _block(block, fence in SHELL_LANGS) if fence in SHELL_LANGS | {""} else []
                fence = None
            continue
        if fence is not None:
            block.append(line)
        elif line.lstrip().startswith("|"):
            for span in re.findall(r"`([^`]+)`", line):
                span = span.strip()
                if PROGRAM.match(span + " ") and (" " in span or span == "make"):
                    out.append(span)
    return out


def _block(lines, shell):
    out, cur = [], None
    for raw in lines:
        line = raw.rstrip()
        if cur is not None and cur.endswith("\\"):
            cur = cur[:-1].rstrip() + " " + line.strip()
            continue
        if cur is not None and not shell and line[:1].isspace() and line.strip():
            cur = cur + " " + line.strip()              # a synopsis' indented line
            continue
        if cur is not None:
            out.append(cur)
            cur = None
        code = re.sub(r"\s+#.*$", "", line).strip() if not line.lstrip().startswith("echo") else line.strip()
        if not code or code.startswith("#"):
            continue
        if shell or PROGRAM.match(code + " "):
            cur = code
    if cur is not None:
        out.append(cur)
    return [re.sub(r"\s+#\s.*$", "", c).strip() if not c.startswith("echo") else c for c in out]


def documented():
    """{command: [the files that show it]}."""
    out = {}
    for rel in DOCS:
        for c in extract((REPO / rel).read_text()):
            out.setdefault(c, []).append(rel)
    return out


# ---- commands not run here: each with the reason and where it IS run --------------------

ALLOWED = {
    "make test": "the suite itself (this test is part of it); run by .ci/run as make -j2 test",
    "make -j2 test": "the suite itself; run by .ci/run",
    "make check": "the suite without make deps; make test runs it",
    "make test-fresh": "as root, a pristine Debian 12 root, about 4 min; run by .ci/run",
    "make coverage": "the suite again on an instrumented build, 8-12 min under load; run by .ci/run",
    "make coverage-raise-floor": "raises the committed floors in tests/coverage-floor.json; by hand only, after "
                                 "make coverage (nowhere automatically)",
    "make bench": "minutes of timed batches and callgrind, installs valgrind; by hand (nowhere automatically)",
    "make bench-rt": "minutes of 1 kHz real-time runs; by hand (nowhere automatically)",
    "make flood": "1e6 packets per channel, ~7 min; make test runs tools/tests/test_flood.py with 2e4",
    "make fuzz FUZZ_SECONDS=N": "a placeholder N; make check's fuzz-check fuzzes every target for "
                                "FUZZ_CHECK_SECONDS (10 s) and replays the regressions",
    "make install PREFIX=... DESTDIR=...": "placeholders; make test-install (in make check) installs into a "
                                           "staging DESTDIR and builds tests/consumer/ against it",
    "make install": "installs into /usr/local; make test-install (in make check) runs it with a staging DESTDIR",
    "make test-install": "a prerequisite of make check (mk/install.mk): make test runs it as written",
    "make faults": "a prerequisite of make check (mk/faults.mk): make test runs it as written",
    "make tests": "a prerequisite of make check (mk/tests.mk): make test runs it as written",
    "make proofs": "a prerequisite of make check (mk/proofs.mk): make test runs it as written",
    "make cross": "a prerequisite of make check through test-cross (mk/cross.mk): make test runs it",
    "make test-cross": "a prerequisite of make check (mk/cross.mk): make test runs it as written",
    "make mcu": "a prerequisite of make check (mk/mcu.mk): make test runs it as written",
    "make mcu-qemu": "make test runs the same self-tests under qemu-system-arm (tools/tests/test_mcu_qemu.py); the "
                     "target itself by hand",
    "make sil-scenarios": "28 runs over UDP (18 lockstep, 10 real time), about 4 min; run by .ci/run (make test "
                          "flies three of them through make sil SIL_SCENARIO=NAME: test_sil_scenarios_udp.py)",
    "make deps": "the first prerequisite of make test, make sil, make campaign and make report (run here "
                 "through them); as root it installs Debian packages",
    "make campaign [CAMPAIGN_SPEC=..] [CAMPAIGN_RUNS=..] [CAMPAIGN_WORKERS=..] [CAMPAIGN_OUT=..]":
        "a synopsis; make campaign itself is run here",
    "make sil SIL_NAME=x SIL_DURATION=12 SIL_TRAJ_DURATION=10 SIL_WN=20 (or SIL_GAINS=KP,KV) "
    "SIL_MODEL=models/table1.json SIL_PLANT_MODEL=... SIL_GOAL=0.3,0.2,0.1,0.6,0.5,0.4":
        "a synopsis of the options; make sil and its variants are run here",
    "python -m sbms_tools.faults": "names the module make faults runs (with PYTHONPATH and its options), not a "
                                   "command of its own; make test runs make faults",
    "python -m sbms_tools.refeval": "names the reference protocol's module (docs/requirements.md, SBMS-IF-008), "
                                    "not a command of its own; tools/tests/test_compare.py runs it on input lines",
    "python -m sbms_tools.trace": "names the module make trace runs; make trace is run here",
    "python3 -m sbms_tools.model_c": "names the generator mk/model_c.mk runs; its full command is run here",
    "sbms-campaign ...": "a synopsis; .venv/bin/sbms-campaign runs a campaign in tools/tests/test_campaign_wrapper.py",
}
SYNOPSIS = re.compile(r"\[--|\s\.\.\.(\s|$)|\bFILE\b|\bSPEC\b|ROBOT\.urdf")
SYNOPSIS_WHY = ("a synopsis (placeholders in capitals, options in brackets); the program's options are "
                "tested by its --help and option tests (test_safety_*_options.py, test_inputs.py, test_campaign.py)")


def allowed(cmd):
    if cmd in ALLOWED:
        return ALLOWED[cmd]
    if SYNOPSIS.search(cmd):
        return SYNOPSIS_WHY
    return None


# ---- commands run here: the environment they get and what they must show ----------------

def _sil_ok(r, name):
    s = json.loads((REPO / "runs" / name / "summary.json").read_text())
    assert r.returncode == 0 and s["ok"], r.stdout[-3000:]
    assert "sil: ok=True: every aim met" in r.stdout and "goal: accepted" in r.stdout


def _sil_realtime(r, name):
    # real time on a shared host: a late cycle is a FAULT and the aims may fail; the path
    # itself must work: every process ends, every message is accounted for, every aim printed
    s = json.loads((REPO / "runs" / name / "summary.json").read_text())
    assert s["accounting_ok"], r.stdout[-3000:]
    assert (r.returncode == 0) == s["ok"], (r.returncode, s["ok"])        # make gives 2 for a failed recipe
    assert "sil: ok=" in r.stdout and all(f"aim {a['aim']}:" in r.stdout for a in s["aims"])
    assert s["goal_verdict"]["status"] in ("accepted", "in-fault"), s["goal_verdict"]   # in-fault: a late cycle
    bad = {a["aim"] for a in s["aims"] if not a["ok"]}
    assert bad <= {"FAULT entries + aborts", "max joint error along the trajectory", "final joint error",
                   "goal accepted", "base attitude change - 0.42471 rad", "base CoM displacement - 0.08662 m"}, bad


def _ok(r, _):
    assert r.returncode == 0, (r.stdout[-2000:], r.stderr[-3000:])


def _eval(r, _):
    _ok(r, None)
    out = json.loads(r.stdout)
    assert len(out["Hstar"]) == 6 and abs(out["Hstar"][0][0] - 7.3783) < 1e-4


# a directory of this run's own: two runs of the suite on one machine must not share outputs
TMP = Path(tempfile.mkdtemp(prefix="sbms-readme-"))
atexit.register(shutil.rmtree, TMP, True)
RUN = {
    # command: (environment, check, the file it writes that is not in the tree: removed after)
    "make": ({}, _ok, None),
    "make sil": ({}, lambda r, _: _sil_ok(r, "paper"), None),
    "make sil SIL_MODE=inproc": ({}, lambda r, _: _sil_ok(r, "paper"), None),
    "make sil SIL_NAME=paper_float SIL_CONTROLLER=float": ({}, lambda r, _: _sil_ok(r, "paper_float"), None),
    "make sil SIL_MODE=realtime SIL_ARGS=--sched-fifo": ({"SIL_DURATION": "3.5", "SIL_TRAJ_DURATION": "3",
                                                          "SIL_NAME": "readme_realtime"},
                                                         lambda r, _: _sil_realtime(r, "readme_realtime"), None),
    "make sil SIL_SCENARIO=act_lag_tracking": ({"SIL_NAME": "readme_scenario"},
                                               lambda r, _: _sil_scenario(r, "readme_scenario"), None),
    "make trace": ({}, _ok, None),
    "make report": ({"REPORT_SAMPLES": "40", "REPORT_GRID": "7", "REPORT_DIR": str(TMP / "sbms-readme-report")},
                    _ok, None),
    "make campaign": ({"CAMPAIGN_RUNS": "4", "CAMPAIGN_WORKERS": "2",
                       "CAMPAIGN_OUT": str(TMP / "sbms-readme-campaign")}, _ok, None),
    "make soak": ({"SOAK_SIM_S": "5", "SOAK_REAL_S": "2"}, _ok, None),
    "echo '{\"q\":[0,0,0,0,0,0],\"qd\":[0.5,0.5,0.5,0.5,0.5,0.5]}' | build/host/bin/sbms-eval --model "
    "models/table1.json": ({}, _eval, None),
    "cd tools && ../.venv/bin/python -m sbms_tools.urdf ../models/urdf/table1.urdf --ee-link tool -o "
    "/tmp/table1.json": ({}, _ok, None),
    "PYTHONPATH=tools .venv/bin/python -m sbms_tools.model_c models/table1.json -o table1_model.c --name table1_model":
        ({}, _ok, "table1_model.c"),
}


def _sil_scenario(r, name):
    # lockstep over UDP: bit-identical to the in-process run of the file, whose aims hold
    s = json.loads((REPO / "runs" / name / "summary.json").read_text())
    assert r.returncode == 0 and s["ok"], r.stdout[-3000:]
    assert s["scenario"]["mode"] == "lockstep" and "aim plant state hash" in r.stdout


@pytest.mark.req("SBMS-QA-006")
def test_extract_on_a_sample():
    sample = "\n".join([
        "Intro `make not-a-table-cell` in prose.",
        "```sh",
        "make test   # everything",
        "make sil \\",
        "    SIL_MODE=inproc",
        "# a comment",
        "```",
        "```",
        "make sil SIL_NAME=x   # untagged, starts with a program",
        "sbms-plant --model FILE [--prefix P]",
        "           [--dt S]",
        "obj/<path>.o    objects",
        "```",
        "```c",
        "make_not_a_command();",
        "```",
        "| target | does |",
        "| `make` | build |",
        "| `make cross` / `make test-cross` | x |",
        "| `build/host/` | a path, not a command |",
        "| `SIL_ARGS=--x` | an option |",
        "```console",
        "echo '{\"a\": 1}' | build/host/bin/sbms-eval --model m.json",
        "```",
    ])
    assert extract(sample) == ["make test", "make sil SIL_MODE=inproc", "make sil SIL_NAME=x",
                               "sbms-plant --model FILE [--prefix P] [--dt S]", "make", "make cross",
                               "make test-cross", "echo '{\"a\": 1}' | build/host/bin/sbms-eval --model m.json"]


@pytest.mark.req("SBMS-QA-006")
def test_every_documented_command_is_run_or_allowed():
    docs = documented()
    missing = {c: f for c, f in docs.items() if c not in RUN and allowed(c) is None}
    assert not missing, f"documented commands neither run nor on the allow-list: {missing}"
    stale = [c for c in list(RUN) + list(ALLOWED) if c not in docs]
    assert not stale, f"listed here but no longer documented: {stale}"


# run only with SBMS_DOCS_ALL=1 (.ci/run): the slowest, whose parts make test runs anyway
# (make report: about 1 min here even with 40 samples; tools/tests/test_report.py in make test)
SLOW = {"make report"}


@pytest.mark.req("SBMS-QA-006")
@pytest.mark.parametrize("cmd", list(RUN), ids=lambda c: re.sub(r"\W+", "_", c)[:60])
def test_documented_command_runs_as_written(cmd):
    if cmd in SLOW and os.environ.get("SBMS_DOCS_ALL") != "1":
        pytest.skip("slow: run by .ci/run (SBMS_DOCS_ALL=1)")
    env_extra, check, leftover = RUN[cmd]
    existed = leftover is not None and (REPO / leftover).exists()
    env = dict(os.environ, **env_extra)
    env.pop("MAKEFLAGS", None)
    env.pop("MAKELEVEL", None)
    try:
        r = subprocess.run(["bash", "-c", cmd], cwd=REPO, env=env, capture_output=True, text=True, timeout=900)
        check(r, cmd)
    finally:
        if leftover is not None and not existed:
            (REPO / leftover).unlink(missing_ok=True)
