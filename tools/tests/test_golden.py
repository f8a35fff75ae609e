"""The firmware core (sbms-eval) against the reference model at 1e-10 on random samples.

Skipped, with the reason, while build/host/bin/sbms-eval has not been built (`make`).
SBMS_EVAL in the environment points the tests at another build of the command.
"""

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

from helpers import MODEL_FILES, MODEL_IDS
from sbms_tools import DEFAULT_EVAL, MODELS_DIR, compare
from sbms_tools.model import load

EVAL = Path(os.environ.get("SBMS_EVAL", str(DEFAULT_EVAL)))
TOL = 1e-10
SAMPLES = 200

pytestmark = pytest.mark.skipif(
    not (EVAL.is_file() and os.access(EVAL, os.X_OK)),
    reason=f"{EVAL} is not built yet (run `make`): golden-vector comparison skipped")


def bad_rows():
    rows = []
    for line in (MODELS_DIR / "bad" / "EXPECTED.tsv").read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            rows.append(tuple(line.split("\t")))
    return rows


def run(model_path, text):
    return subprocess.run([str(EVAL), "--model", str(model_path)], input=text,
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("given_twist", [False, True], ids=["zero_momentum", "given_twist"])
@pytest.mark.parametrize("path", MODEL_FILES, ids=MODEL_IDS)
@pytest.mark.req("SBMS-DYN-005", "SBMS-IF-001")
def test_golden_core_matches_reference(path, given_twist):
    seed = 1000 + MODEL_FILES.index(path) + (500 if given_twist else 0)
    result = compare.compare(EVAL, path, samples=SAMPLES, seed=seed, base_twist=given_twist)
    rows = compare.summarize(result, TOL)
    table = compare.format_table(result, rows, TOL)
    assert not result["failures"], table
    assert result["status"] == 0, table
    assert all(r[4] for r in rows), table


@pytest.mark.req("SBMS-IF-001")
def test_golden_qd_and_twist_default_to_rest_and_zero_momentum():
    m = load(MODELS_DIR / "table1.json")
    proc = run(MODELS_DIR / "table1.json", json.dumps({"q": [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]}) + "\n")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert np.all(np.asarray(out["cstar"]) == 0.0)
    assert np.all(np.asarray(out["base_twist"]) == 0.0)
    assert np.asarray(out["Hstar"]).shape == (m.n, m.n)


@pytest.mark.req("SBMS-IF-002")
def test_golden_bad_lines_give_error_objects_and_processing_goes_on():
    good = json.dumps({"q": [0.0] * 6, "qd": [0.5] * 6})
    lines = ["not json", json.dumps({"q": [0.0] * 5}), good,
             json.dumps({"q": [0.0] * 6, "qd": [1e999] * 6}).replace("Infinity", "1e999"), good]
    proc = run(MODELS_DIR / "table1.json", "\n".join(lines) + "\n")
    assert proc.returncode == 1
    outs = [json.loads(s) for s in proc.stdout.splitlines()]
    assert len(outs) == len(lines)
    assert ["error" in o for o in outs] == [True, True, False, True, False]
    assert outs[2] == outs[4]


@pytest.mark.parametrize("row", bad_rows(), ids=lambda r: r[0])
@pytest.mark.req("SBMS-MOD-002", "SBMS-ERR-001")
def test_golden_bad_model_rejected_naming_field(row):
    fname, field, keyword = row
    proc = run(MODELS_DIR / "bad" / fname, json.dumps({"q": [0.0] * 6}) + "\n")
    assert proc.returncode == 2
    msg = (proc.stderr + proc.stdout).lower()
    if field != "-":
        assert field.lower() in msg, msg
    assert keyword in msg, msg
