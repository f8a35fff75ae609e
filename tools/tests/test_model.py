"""The model loader: good files load, each bad file is rejected naming its field."""

import json
import subprocess

import numpy as np
import pytest

from helpers import MODEL_FILES, MODEL_IDS, two_links, two_links_with
from sbms_tools import BIN_DIR, MODELS_DIR
from sbms_tools.model import MAX_DOF, ModelError, load, validate


def expected_rows():
    rows = []
    for line in (MODELS_DIR / "bad" / "EXPECTED.tsv").read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            rows.append(tuple(line.split("\t")))
    return rows


@pytest.mark.parametrize("path", MODEL_FILES, ids=MODEL_IDS)
@pytest.mark.req("SBMS-MOD-001", "SBMS-MOD-004")
def test_model_good_files_load_with_unit_axes(path):
    m = load(path)
    assert 1 <= m.n <= MAX_DOF
    assert np.allclose(np.linalg.norm(m.axis[1:], axis=1), 1.0, atol=1e-15)
    assert np.all(m.mass > 0)


@pytest.mark.req("SBMS-MOD-004")
def test_model_skew3_axes_are_normalized():
    m = load(MODELS_DIR / "skew3.json")
    assert np.allclose(m.axis[1], [0, 0, 1], atol=0)
    assert np.allclose(m.axis[2], np.array([1, 1, 0]) / np.sqrt(2), atol=1e-16)


@pytest.mark.req("SBMS-MOD-009")
def test_model_bad_set_covers_every_file():
    listed = {r[0] for r in expected_rows()}
    present = {p.name for p in (MODELS_DIR / "bad").glob("*.json")}
    assert listed == present
    assert all(len(r) == 3 for r in expected_rows())


@pytest.mark.parametrize("row", expected_rows(), ids=lambda r: r[0])
@pytest.mark.req("SBMS-MOD-002", "SBMS-MOD-009")
def test_model_bad_file_rejected_naming_field(row):
    fname, field, keyword = row
    with pytest.raises(ModelError) as exc:
        load(MODELS_DIR / "bad" / fname)
    assert exc.value.path == field
    msg = str(exc.value)
    assert msg.startswith(field + ":")
    assert keyword in msg.lower()


# ---- unknown keys: both loaders refuse them with the same path ---------------------------

# (where, key, value, the path both loaders name)
UNKNOWN_KEYS = [
    ((), "gravity", [0, 0, -9.81], "gravity"),
    ((), "ee", [{"link": 1}], "ee"),
    (("base",), "com", [0, 0, 0], "base.com"),
    (("links", 1), "parent", 0, "links[1].parent"),
    (("links", 0), "joint", {"type": "revolute"}, "links[0].joint"),
    (("links", 0, "limits"), "effort", 10, "links[0].limits.effort"),
    (("links", 1), "", 1, 'links[1].""'),
    ((), "", 1, '""'),
    (("links", 1), "\u00e9t\x7f", 1, "links[1].??t?"),
    (("links", 1), "abcdefghijklmnopqrstuvwxyz0123456789", 1,
     "links[1].abcdefghijklmnopqrstuvwxyz012345..."),
    ((), "description", 5, "description"),
]
EVAL_BIN = BIN_DIR / "sbms-eval"


def _c_loader_message(path):
    """The C loader's message for a model file (sbms-eval refuses it: exit 2, one line)."""
    r = subprocess.run([str(EVAL_BIN), "--model", str(path)], input="", capture_output=True,
                       text=True, timeout=30)
    assert r.returncode == 2, (path, r.returncode, r.stderr)
    prefix = f"sbms-eval: {path}: "
    assert r.stderr.startswith(prefix), r.stderr
    return r.stderr[len(prefix):].rstrip("\n")


# a \u0000 escape in a key or a string: the C parser would end the string there (a key
# "mass\u0000x" read as "mass"), so both loaders refuse the whole file
NUL_ESCAPES = [(("links", 0), "mass\0x", 5), ((), "name", "tw\0o"), (("base",), "com\0", [0, 0, 0])]


def _bad_files(tmp_path):
    files = [MODELS_DIR / "bad" / r[0] for r in expected_rows()]
    for i, (where, key, value, _) in enumerate(UNKNOWN_KEYS):
        f = tmp_path / f"unknown_{i}.json"
        f.write_text(json.dumps(two_links_with(where, key, value)), encoding="utf-8")
        files.append(f)
    for i, (where, key, value) in enumerate(NUL_ESCAPES):
        f = tmp_path / f"nul_{i}.json"
        f.write_text(json.dumps(two_links_with(where, key, value)), encoding="utf-8")
        assert "\\u0000" in f.read_text()
        files.append(f)
    return files


@pytest.mark.skipif(not EVAL_BIN.exists(), reason="sbms-eval not built")
@pytest.mark.req("SBMS-MOD-009", "SBMS-MOD-013", "SBMS-MOD-014")
def test_model_both_loaders_refuse_every_bad_file_naming_the_same_path(tmp_path):
    # every file of models/bad and the unknown keys above: the reference loader and the
    # C loader (through sbms-eval) refuse it, both messages start with the same path, and
    # an unknown key gets the same message word for word
    seen, nul = 0, 0
    for f in _bad_files(tmp_path):
        with pytest.raises(ModelError) as exc:
            load(f)
        c_msg = _c_loader_message(f)
        assert c_msg.startswith(exc.value.path + ": "), (f.name, str(exc.value), c_msg)
        if "unknown key" in str(exc.value):
            assert c_msg == str(exc.value), f.name
            seen += 1
        if "\\u0000 escape" in str(exc.value):
            assert exc.value.path == "-" and "\\u0000 escape (a NUL character) in a string" in c_msg
            nul += 1
    assert seen == 7 + len(UNKNOWN_KEYS) - 1 and nul == len(NUL_ESCAPES)


@pytest.mark.parametrize("where, key, value, path", UNKNOWN_KEYS, ids=[u[3] for u in UNKNOWN_KEYS])
@pytest.mark.req("SBMS-MOD-013", "SBMS-MOD-014")
def test_model_unknown_key_refused_with_its_path(where, key, value, path):
    with pytest.raises(ModelError) as exc:
        validate(two_links_with(where, key, value))
    assert exc.value.path == path
    if key in ("parent", "joint", "ee"):
        assert "kinematic trees are not supported yet" in exc.value.reason
    elif key == "description":
        assert exc.value.reason == "must be a string"
    else:
        assert exc.value.reason.startswith("unknown key (known: ")


@pytest.mark.req("SBMS-MOD-015")
def test_model_description_is_free_text_and_changes_nothing():
    plain = validate(two_links())
    src = two_links()
    src["description"] = 'two links; "parent": not a key here'
    described = validate(src)
    for k in ("mass", "inertia", "axis", "a", "b", "q_min", "q_max", "qd_max", "tau_max"):
        assert np.array_equal(getattr(described, k), getattr(plain, k)), k
    # and a misspelt name is an unknown key, not a missing name
    src = two_links()
    src["nmae"] = src.pop("name")
    with pytest.raises(ModelError) as exc:
        validate(src)
    assert exc.value.path == "nmae" and exc.value.reason.startswith("unknown key")
