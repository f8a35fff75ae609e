"""The comparison tool, exercised against the reference itself behind the sbms-eval protocol."""

import json
import subprocess
import sys

import numpy as np
import pytest

from sbms_tools import DEFAULT_EVAL, MODELS_DIR, compare

REFEVAL = f"{sys.executable} -m sbms_tools.refeval"
TABLE1 = MODELS_DIR / "table1.json"


@pytest.mark.req("SBMS-DYN-005")
def test_compare_reference_against_itself_is_exact(tmp_path):
    out = tmp_path / "summary.json"
    status = compare.main(["--eval", REFEVAL, "--model", str(TABLE1), "--samples", "20",
                           "--seed", "3", "--base-twist", "--json", str(out)])
    summary = json.loads(out.read_text())
    assert status == 0 and summary["ok"]
    assert set(summary["quantities"]) == set(compare.QUANTITIES)
    assert all(v["max"] < 1e-14 for v in summary["quantities"].values())


PERTURB = r'''
import json, sys
from sbms_tools.model import load
from sbms_tools.refeval import eval_line
model = load(sys.argv[sys.argv.index("--model") + 1])
for i, line in enumerate(sys.stdin):
    out = json.loads(eval_line(model, line)[0])
    if i == 1:
        print(json.dumps({"error": "synthetic failure"}))
        continue
    out["Hstar"][0][0] *= 1.0 + 1e-8
    print(json.dumps(out))
'''


@pytest.mark.req("SBMS-DYN-005")
def test_compare_flags_a_perturbed_core_and_error_lines(tmp_path, capsys):
    script = tmp_path / "perturbed_eval.py"
    script.write_text(PERTURB)
    result = compare.compare(f"{sys.executable} {script}", TABLE1, samples=5, seed=4)
    rows = {r[0]: r for r in compare.summarize(result, 1e-10)}
    assert not rows["Hstar"][4] and 1e-9 < rows["Hstar"][1] < 1e-7
    assert all(rows[k][4] for k in compare.QUANTITIES if k != "Hstar")
    assert [s for s, _ in result["failures"]] == [1]
    status = compare.main(["--eval", f"{sys.executable} {script}", "--model", str(TABLE1),
                           "--samples", "5"])
    assert status == 1
    assert "FAIL" in capsys.readouterr().out


@pytest.mark.req("SBMS-DYN-005", "SBMS-ERR-001")
def test_compare_missing_evaluator_is_a_usage_error(tmp_path):
    status = compare.main(["--eval", str(tmp_path / "no-such-sbms-eval"),
                           "--model", str(TABLE1), "--samples", "2"])
    assert status == 2


@pytest.mark.req("SBMS-DYN-005")
def test_compare_cstar_floor_scales_with_hstar_and_qd():
    ref = {"cstar": np.zeros(2), "Hstar": np.array([[2.0, 0.0], [0.0, 1.0]])}
    core = {"cstar": np.array([1e-16, 0.0]), "Hstar": ref["Hstar"]}
    err = compare.rel_error("cstar", core, ref, qd=[0.5, -0.1])
    assert err == pytest.approx(1e-16 / (2.0 * 0.25 * 1e-3))
    assert compare.rel_error("Hstar", core, ref, qd=[0.5, -0.1]) == 0.0


@pytest.mark.req("SBMS-DYN-005")
def test_compare_samples_are_reproducible_and_in_range():
    a = compare.draw_samples(4, 50, 9, base_twist=True)
    b = compare.draw_samples(4, 50, 9, base_twist=True)
    assert a == b
    q = np.array([s["q"] for s in a])
    qd = np.array([s["qd"] for s in a])
    tw = np.array([s["base_twist"] for s in a])
    assert np.all(np.abs(q) <= np.pi) and np.all(np.abs(qd) <= 1.0)
    assert np.all(np.abs(tw) <= compare.TWIST_RANGE)


UNKNOWN_KEY_LINES = [
    '{"q":[0,0,0,0,0,0],"qdot":[0,0,0,0,0,0]}',
    '{"parent":0,"q":[0,0,0,0,0,0]}',
    '{"q":[0,0,0,0,0,0],"joint":{"type":"revolute"}}',
    '{"q":[0,0,0,0,0,0],"abcdefghijklmnopqrstuvwxyz0123456789":1}',
    '{"q":[0,0,0,0,0,0],"a\\"b\\\\c\\u0001\u00e9":1}',
    '{"Q":[0,0,0,0,0,0]}',
    '{"q":[0,0,0,0,0,0],"":1}',
]
# a \u0000 escape: cJSON would end the key there and read "q"; "\\u0000" is text
NUL_LINES = ['{"q\\u0000x":[0,0,0,0,0,0]}', '{"q":[0,0,0,0,0,0],"qd":[0,0,0,0,0,0],"n\u00e9\\u0000":1}',
             '{"q":[0,0,0,0,0,0],"a\\\\u0000":1}']


@pytest.mark.skipif(not DEFAULT_EVAL.exists(), reason="sbms-eval not built")
@pytest.mark.req("SBMS-IF-008", "SBMS-IF-002")
def test_refeval_refuses_unknown_keys_as_sbms_eval_does():
    # each bad line between good ones: the reference protocol and sbms-eval answer it with
    # the same error object, naming the key, and go on with the next line
    from sbms_tools.model import load
    from sbms_tools.refeval import eval_line
    good = '{"q":[0.1,0.2,0.3,0.4,0.5,0.6]}'
    lines = [good]
    for bad in UNKNOWN_KEY_LINES + NUL_LINES:
        lines += [bad, good]
    text = "\n".join(lines) + "\n"
    c = subprocess.run([str(DEFAULT_EVAL), "--model", str(TABLE1)], input=text.encode(),
                       capture_output=True, timeout=60)
    c_out = [json.loads(s) for s in c.stdout.decode().splitlines()]
    model = load(TABLE1)
    py_out = [json.loads(eval_line(model, s)[0]) for s in lines]
    assert c.returncode == 1 and len(c_out) == len(py_out) == len(lines)
    for i, (co, po) in enumerate(zip(c_out, py_out)):
        if i % 2 == 0:
            assert "error" not in co and "error" not in po and np.allclose(co["Hstar"], po["Hstar"])
        else:
            assert co == po, (lines[i], co, po)
            if i < 2 * len(UNKNOWN_KEY_LINES):
                assert po["error"].startswith('unknown key "') and \
                    po["error"].endswith('" (expected q, qd, base_twist, base_pose)')
    assert py_out[3]["error"] == 'unknown key "parent" (expected q, qd, base_twist, base_pose)'
    assert py_out[7]["error"].startswith('unknown key "abcdefghijklmnopqrstuvwxyz012345..."')
    k = 2 * len(UNKNOWN_KEY_LINES) + 1
    assert [py_out[k + 2 * j]["error"] for j in range(3)] == [
        "invalid JSON: \\u0000 escape at column 4", "invalid JSON: \\u0000 escape at column 43",
        'unknown key "a\\u0000" (expected q, qd, base_twist, base_pose)']
