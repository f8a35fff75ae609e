"""The requirements trace (tools/sbms_tools/trace.py) on a synthetic repository."""

import json

import pytest

from sbms_tools import trace

REQS = """# Requirements
| ID | requirement | method | record |
| --- | --- | --- | --- |
| SBMS-DYN-001 | H* is symmetric. | test | |
| SBMS-DYN-002 | c* is exact. | test | |
| SBMS-CORE-001 | Strict C99. | analysis | make proof-strict |
"""

C_TESTS = """#include <cmocka.h>
/* Verifies: SBMS-DYN-001 */
static void test_tagged(void **state)
{
}

static void test_untagged(void **state)
{
}
"""

PY_TESTS = '''import pytest


@pytest.mark.req("SBMS-DYN-001", "SBMS-DYN-002")
def test_py_tagged():
    pass


@pytest.mark.parametrize("x", [1, 2])
def test_py_untagged(x):
    pass


@pytest.mark.req("SBMS-NOPE-001")
def test_py_unknown_id():
    pass
'''


def _repo(tmp_path, reqs=REQS, c=C_TESTS, py=PY_TESTS, scenario=None):
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "requirements.md").write_text(reqs)
    (tmp_path / "tests" / "scenarios").mkdir(parents=True)
    (tmp_path / "tests" / "test_a.c").write_text(c)
    (tmp_path / "tools" / "tests").mkdir(parents=True)
    (tmp_path / "tools" / "tests" / "test_b.py").write_text(py)
    if scenario is not None:
        (tmp_path / "tests" / "scenarios" / "s.json").write_text(json.dumps(scenario))
    return tmp_path


@pytest.mark.req("SBMS-QA-003")
def test_every_gap_is_one_line_naming_the_file_line_and_test(tmp_path, capsys):
    root = _repo(tmp_path, scenario={"name": "s"})
    assert trace.main(["--root", str(root), "--md", str(tmp_path / "m.md")]) == 1
    err = capsys.readouterr().err.splitlines()
    assert "trace: tests/test_a.c:7: test_untagged names no requirement " \
           "(add /* Verifies: SBMS-... */ on the line directly above it)" in err
    assert 'trace: tools/tests/test_b.py:10: test_py_untagged names no requirement ' \
           '(add @pytest.mark.req("SBMS-...") directly above it)' in err
    assert "trace: tools/tests/test_b.py:15: test_py_unknown_id names SBMS-NOPE-001, " \
           "which docs/requirements.md does not define" in err
    assert any(e.startswith("trace: tests/scenarios/s.json:1: tests/scenarios/s.json names no requirement") for e in err)
    # DYN-002 is named by a test, DYN-001 by two, CORE-001 has its record: no gap for them
    assert not any("SBMS-DYN-00" in e and "has no test" in e for e in err)
    assert err[-1] == "trace: FAILED: 3 requirements, 6 tests (3 traced), 4 gaps"
    md = (tmp_path / "m.md").read_text()
    assert "| SBMS-DYN-001 | test | `tests/test_a.c::test_tagged`<br>`tools/tests/test_b.py::test_py_tagged` |" in md
    assert "| `tests/test_a.c::test_untagged` | **none** |" in md


@pytest.mark.req("SBMS-QA-003")
def test_a_requirement_without_test_or_record_fails(tmp_path, capsys):
    reqs = REQS + "| SBMS-DYN-003 | untested | test | |\n| SBMS-QA-009 | read it | inspection | |\n"
    c = "/* Verifies: SBMS-DYN-001, SBMS-DYN-002 */\nstatic void test_x(void **state)\n{\n}\n"
    py = 'import pytest\n\n\n@pytest.mark.req("SBMS-DYN-001")\ndef test_y():\n    pass\n'
    root = _repo(tmp_path, reqs=reqs, c=c, py=py, scenario={"verifies": ["SBMS-DYN-002"]})
    assert trace.main(["--root", str(root)]) == 1
    err = capsys.readouterr().err.splitlines()
    assert err[:2] == ["trace: SBMS-DYN-003 (verified by test) has no test naming it",
                       "trace: SBMS-QA-009 (verified by inspection) has no record"]


@pytest.mark.req("SBMS-QA-003")
def test_a_complete_trace_passes_and_a_bad_table_is_status_2(tmp_path, capsys):
    c = "/* Verifies: SBMS-DYN-001 */\nstatic void test_x(void **state)\n{\n}\n"
    py = 'import pytest\n\npytestmark = pytest.mark.req("SBMS-DYN-002")\n\n\ndef test_y():\n    pass\n'
    root = _repo(tmp_path, c=c, py=py)
    assert trace.main(["--root", str(root), "--json", str(tmp_path / "m.json")]) == 0
    got = json.loads((tmp_path / "m.json").read_text())
    assert got["by_requirement"]["SBMS-DYN-002"] == ["tools/tests/test_b.py::test_y"]
    (root / "docs" / "requirements.md").write_text(REQS + "| SBMS-DYN-001 | again | test | |\n")
    assert trace.main(["--root", str(root)]) == 2
    assert "SBMS-DYN-001 is defined twice" in capsys.readouterr().err
