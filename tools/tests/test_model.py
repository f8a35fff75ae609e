"""The model loader: good files load, each bad file is rejected naming its field."""

import numpy as np
import pytest

from helpers import MODEL_FILES, MODEL_IDS
from sbms_tools import MODELS_DIR
from sbms_tools.model import MAX_DOF, ModelError, load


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
