"""python3 -m sbms_tools.model_c: bad input is one line naming the field or option, exit 2.

That a generated model is bit for bit the JSON loader's (double and float, H*_q and c*
too) is tests/test_model_c.c's job; here the command line.
"""

import subprocess
import sys

import pytest

from sbms_tools import MODELS_DIR

BAD = [line.split("\t") for line in (MODELS_DIR / "bad" / "EXPECTED.tsv").read_text().splitlines()
       if line and not line.startswith("#")]


def run(*args):
    return subprocess.run([sys.executable, "-m", "sbms_tools.model_c", *map(str, args)],
                          capture_output=True, text=True)


@pytest.mark.parametrize("fname,field,reason", BAD[:6], ids=[b[0] for b in BAD[:6]])
@pytest.mark.req("SBMS-MOD-007", "SBMS-ERR-001")
def test_model_c_bad_model_names_field_exit_2(tmp_path, fname, field, reason):
    out = tmp_path / "m.c"
    r = run(MODELS_DIR / "bad" / fname, "-o", out, "--name", "m")
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    if field != "-":
        assert field in lines[0]
    assert reason in lines[0]
    assert not out.exists()


@pytest.mark.req("SBMS-MOD-007", "SBMS-ERR-001")
def test_model_c_bad_symbol_names_option_exit_2(tmp_path):
    r = run(MODELS_DIR / "table1.json", "-o", tmp_path / "m.c", "--name", "2bad-name")
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == ["--name: not a C identifier: '2bad-name'"]


@pytest.mark.req("SBMS-MOD-007")
def test_model_c_writes_symbol_name_and_counts(tmp_path):
    out = tmp_path / "table1_model.c"
    r = run(MODELS_DIR / "table1.json", "-o", out, "--name", "flight_model")
    assert r.returncode == 0, r.stderr
    text = out.read_text()
    assert "sbms_model_t flight_model = {" in text
    assert '.name = "table1",' in text and ".n = 6," in text
    # base + 6 links: 7 masses, the base's 100 kg first (docs/design.md#3-model-files)
    masses = text.split(".body_mass = {", 1)[1].split("}", 1)[0].split(", ")
    assert len(masses) == 7 and masses[0] == "(sbms_real)100.0"
