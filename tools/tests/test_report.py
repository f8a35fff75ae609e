"""The validation report (sbms_tools.report) built on a small grid and sample count."""

import json
import re
import numpy as np
import pytest

from sbms_tools import DEFAULT_EVAL, REPO_ROOT, report, report_core, report_html

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

needs_eval = pytest.mark.skipif(
    not DEFAULT_EVAL.exists(),
    reason=f"sbms-eval is not built ({DEFAULT_EVAL} missing): run `make` first")

SMALL = ["--eval", str(DEFAULT_EVAL), "--samples", "6", "--grid", "7", "--path-points", "41"]


def build(tmp_path, *extra):
    out = tmp_path / "report"
    assert report.main(SMALL + ["--out", str(out), *extra]) == 0
    return out, (out / "report.md").read_text(encoding="utf-8")


def assert_png(path):
    assert path.is_file(), f"missing figure {path.name}"
    data = path.read_bytes()
    assert len(data) > 1000 and data.startswith(PNG_MAGIC), f"{path.name} is not a PNG"


def assert_slots_filled(md):
    """No number slot left empty, non-finite or as an unformatted template."""
    for bad in (r"\b[Nn]a[Nn]\b", r"\b[Ii]nf\b", r"\bNone\b", r"\{", r"\}", r"TODO", r"XXX",
                r"\?\?\?", r"\[\s*\]", r"\|[ \t]*\|"):
        hit = re.search(bad, md)
        where = md[hit.start() - 80:hit.end() + 40] if hit else ""
        assert hit is None, f"report.md holds {hit.group(0)!r}: ...{where}..."


def assert_tables_well_formed(md):
    """Every row of every markdown table has as many cells as its header."""
    lines = md.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("|") and (i == 0 or not lines[i - 1].startswith("|")):
            j = i
            while j < len(lines) and lines[j].startswith("|"):
                assert lines[j].count("|") == line.count("|"), f"ragged row: {lines[j]}"
                j += 1


@needs_eval
@pytest.mark.req("SBMS-IF-005")
def test_report_writes_every_figure_and_fills_every_number(tmp_path):
    empty_runs = tmp_path / "runs"
    empty_runs.mkdir()
    out, md = build(tmp_path, "--runs-dir", str(empty_runs))

    for name in report.FIGURES.values():
        assert_png(out / name)
    linked = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert sorted(set(linked)) == sorted(report.FIGURES.values())
    assert_slots_filled(md)
    assert_tables_well_formed(md)
    for section in ("## 1.", "## 2.", "## 3.", "## 4.", "## 5.", "## 6. Requirements trace"):
        assert section in md
    assert "The SIL section is not available" in md
    html = (out / "report.html").read_text(encoding="utf-8")
    assert html.count("<img ") == len(linked) and "<table>" in html

    numbers = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert np.allclose(numbers["fig5"]["radii"], numbers["fig5"]["radii_ref"], rtol=1e-10)
    assert numbers["worst"]["value"] < 1e-10
    assert 0.0 < numbers["base_rotation"]["final_angle_deg"] < 180.0
    # the trace section: one matrix row per requirement row of docs/requirements.md
    n_req = len(re.findall(r"^\| SBMS-[A-Z]+-[0-9]{3} \|", (REPO_ROOT / "docs" / "requirements.md").read_text(), re.M))
    assert numbers["trace"]["requirements"] == n_req > 0
    assert len(re.findall(r"^\| SBMS-[A-Z]+-[0-9]{3} \| (test|analysis|inspection|withdrawn) \|", md, re.M)) == n_req


@needs_eval
@pytest.mark.req("SBMS-IF-005")
def test_report_includes_a_sil_run(tmp_path):
    run = tmp_path / "runs" / "lockstep"
    run.mkdir(parents=True)
    summary = {  # the layout of summary.json (docs/design.md#8-sil-run-directory), abridged
        "scenario": {"goal_rad": [0.3, 0.2, 0.1, 0.6, 0.5, 0.4], "traj_duration_s": 10.0,
                     "gains": {"kp": 400.0, "kv": 40.0}, "q0_rad": "zero"},
        "model": "table1", "n": 6, "duration_s": 12.0,
        "tracking": {"rms_rad": [1e-8] * 6, "max_along_trajectory_rad": [3e-8] * 6,
                     "final_rad": [1e-15] * 6, "max_after_trajectory_rad": None,
                     "max_along_trajectory_all_rad": 3e-8, "final_all_rad": 1e-15},
        "base": {"attitude_change_final_rad": 0.4247, "position_delta_final_m": [0, -0.07, -0.05],
                 "attitude_vs_core": {"attitude_change_core_rad": 0.4247}},
        "momentum": {"linear_drift_rel": 1e-14, "angular_drift_rel": 1e-14},
        "timing": {"compute_us": {"p50": 1.5, "p99": 1.8, "max": 150.0}, "overruns": 0},
        "faults": {"command_faults_seen": [], "commands_with_flag": {}, "final_mode": "hold"}}
    (run / "summary.json").write_text(json.dumps(summary))
    _write_png(run / "joints.png")

    out, md = build(tmp_path, "--sil-run", str(run), "--docs", str(tmp_path / "docs"))
    assert_png(out / "sil_joints.png")
    docs = sorted(p.name for p in (tmp_path / "docs").iterdir())
    assert docs == sorted([report.FIGURES[k] for k in report.DOCS_FIGURES] + ["sil_joints.png"])
    assert "(sil_joints.png)" in md
    assert "| base rotation angle, final (deg) | 24.33" in md
    assert "`tracking.final_all_rad`" in md and "max error along the path 3.00e-08 rad" in md
    assert "The SIL section is not available" not in md
    assert_slots_filled(md)
    assert_tables_well_formed(md)


def _write_png(path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    fig.savefig(path, dpi=60)
    plt.close(fig)


@needs_eval
@pytest.mark.req("SBMS-IF-005")
def test_report_fails_cleanly_without_the_core(tmp_path, capsys):
    status = report.main(["--eval", str(tmp_path / "no-such-eval"), "--out", str(tmp_path),
                          "--samples", "2", "--grid", "3", "--no-sil"])
    assert status == 2
    assert "cannot run" in capsys.readouterr().err


@pytest.mark.req("SBMS-IF-004")
def test_base_rotation_integrator_is_exact_for_a_constant_rate():
    # a constant body rate w for T seconds turns the body by |w| T about w
    w = np.array([0.1, -0.2, 0.05])
    t = np.linspace(0.0, 3.0, 31)
    twist = np.tile(np.concatenate([np.zeros(3), w]), (t.size, 1))
    quats, angles, pos = report_core.integrate_attitude(t, twist)
    assert angles[-1] == pytest.approx(np.degrees(np.linalg.norm(w) * 3.0), rel=1e-12)
    assert np.allclose(quats[-1][1:] / np.linalg.norm(quats[-1][1:]), w / np.linalg.norm(w))
    assert np.allclose(pos, 0.0)


@pytest.mark.req("SBMS-TRJ-001")
def test_quintic_is_rest_to_rest():
    q1 = report_core.PAPER_GOAL
    q, qd = report_core.quintic(np.zeros(6), q1, 10.0, np.array([0.0, 5.0, 10.0, 12.0]))
    assert np.allclose(q[0], 0.0) and np.allclose(q[2], q1) and np.allclose(q[3], q1)
    assert np.allclose(q[1], 0.5 * q1)
    assert np.allclose(qd[[0, 2, 3]], 0.0) and np.allclose(qd[1], q1 * 15.0 / 80.0)


@pytest.mark.req("SBMS-IF-005")
def test_html_renders_tables_images_and_inline_markup():
    md = "# T\n\nsome `code` and **bold**\n\n| a | b |\n|---|---|\n| 1 | 2 |\n\n![x](f.png)\n"
    html = report_html.render(md, "t")
    assert "<h1>T</h1>" in html and "<code>code</code>" in html
    assert "<strong>bold</strong>" in html and "<td>1</td><td>2</td>" in html
    assert '<img alt="x" src="f.png">' in html
