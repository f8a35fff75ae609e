"""The coverage ratchet (tools/sbms_tools/coverage_floor.py) on synthetic gcovr summaries."""

import json

import pytest

from sbms_tools import coverage_floor as cf


def _summary(tmp_path, files):
    """A gcovr --json-summary file: FILES maps a name to (lines covered, total, branches covered, total)."""
    doc = {"files": [{"filename": n, "line_covered": lc, "line_total": lt, "branch_covered": bc,
                      "branch_total": bt} for n, (lc, lt, bc, bt) in files.items()]}
    p = tmp_path / "summary.json"
    p.write_text(json.dumps(doc))
    return p


def _floor(tmp_path, files):
    p = tmp_path / "floor.json"
    p.write_text(json.dumps({"files": files}))
    return p


@pytest.mark.req("SBMS-QA-002")
def test_file_below_its_branch_floor_fails_naming_file_and_metric(tmp_path, capsys):
    # 180/200 branches = 90.0 % against a floor of 95.0 %; lines 100 % meet theirs
    s = _summary(tmp_path, {"firmware/src/ctrl.c": (105, 105, 180, 200), "firmware/src/kin.c": (30, 30, 26, 26)})
    f = _floor(tmp_path, {"firmware/src/ctrl.c": {"lines": 100.0, "branches": 95.0},
                          "firmware/src/kin.c": {"lines": 100.0, "branches": 100.0}})
    assert cf.main(["--floor", str(f), str(s)]) == 1
    err = capsys.readouterr().err
    assert "firmware/src/ctrl.c: branches 90.0 % is below its floor 95.0 %" in err
    assert "kin.c" not in err and "lines" not in err.splitlines()[0]


@pytest.mark.req("SBMS-QA-002")
def test_file_below_its_line_floor_and_an_unmeasured_file_fail(tmp_path, capsys):
    # 999/1000 lines = 99.9 % < 100.0 %; a floored file absent from the summary fails too
    s = _summary(tmp_path, {"a.c": (999, 1000, 10, 10)})
    f = _floor(tmp_path, {"a.c": {"lines": 100.0, "branches": 100.0}, "gone.c": {"lines": 50.0, "branches": 0.0}})
    assert cf.main(["--floor", str(f), str(s)]) == 1
    err = capsys.readouterr().err
    assert "a.c: lines 99.9 % is below its floor 100.0 %" in err
    assert "gone.c: not measured" in err


@pytest.mark.req("SBMS-QA-002")
def test_floors_met_pass_and_percentages_round_down(tmp_path):
    # 2/3 = 66.666.. % rounds down to 66.6 %: meets 66.6, fails 66.7
    s = _summary(tmp_path, {"a.c": (2, 3, 0, 0)})
    assert cf.main(["--floor", str(_floor(tmp_path, {"a.c": {"lines": 66.6, "branches": 100.0}})), str(s)]) == 0
    assert cf.main(["--floor", str(_floor(tmp_path, {"a.c": {"lines": 66.7, "branches": 100.0}})), str(s)]) == 1


@pytest.mark.req("SBMS-QA-002")
def test_raise_only_raises_and_adds_new_files(tmp_path):
    s = _summary(tmp_path, {"a.c": (90, 100, 40, 50), "b.c": (7, 10, 1, 4)})
    f = _floor(tmp_path, {"a.c": {"lines": 85.0, "branches": 80.0}})
    assert cf.main(["--floor", str(f), "--raise", str(s)]) == 0
    got = json.loads(f.read_text())["files"]
    assert got == {"a.c": {"lines": 90.0, "branches": 80.0}, "b.c": {"lines": 70.0, "branches": 25.0}}
    # a lower run afterwards fails and leaves the floors as they were
    s2 = _summary(tmp_path, {"a.c": (89, 100, 40, 50), "b.c": (7, 10, 1, 4)})
    assert cf.main(["--floor", str(f), "--raise", str(s2)]) == 1
    assert json.loads(f.read_text())["files"] == got


@pytest.mark.req("SBMS-QA-002")
def test_bad_summary_is_one_line_and_status_2(tmp_path, capsys):
    p = tmp_path / "summary.json"
    p.write_text('{"files": [{"filename": "a.c"}]}')
    assert cf.main(["--floor", str(_floor(tmp_path, {})), str(p)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "summary.json" in err[0] and "lacks" in err[0]


@pytest.mark.req("SBMS-QA-002")
def test_raise_keeps_a_files_margin_below_the_measured_figure(tmp_path):
    # 853/1000 lines = 85.3 %, margin 1.0 point: floor 84.3; 77/100 branches, margin 1.5: 75.5;
    # a floor already above that stays (never lowered); a file without a margin: the figure
    s = _summary(tmp_path, {"n.c": (853, 1000, 77, 100), "c.c": (9, 10, 1, 2)})
    f = tmp_path / "floor.json"
    f.write_text(json.dumps({"files": {"n.c": {"lines": 80.0, "branches": 76.0}},
                             "margins": {"n.c": {"lines": 1.0, "branches": 1.5}}}))
    assert cf.main(["--floor", str(f), "--raise", str(s)]) == 0
    doc = json.loads(f.read_text())
    assert doc["files"] == {"c.c": {"lines": 90.0, "branches": 50.0}, "n.c": {"lines": 84.3, "branches": 76.0}}
    assert doc["margins"] == {"n.c": {"lines": 1.0, "branches": 1.5}}
    # the check compares with the floor alone: 84.2 % fails
    s2 = _summary(tmp_path, {"n.c": (842, 1000, 77, 100), "c.c": (9, 10, 1, 2)})
    assert cf.main(["--floor", str(f), str(s2)]) == 1
