"""No test in make test asserts a wall-clock figure (docs/requirements.md, SBMS-QA-008):
sbms_tools.wallclock_lint over tools/tests, and the lint itself on small sources whose
findings are known (which asserts read a clock, directly or through names, or a node's
timing figure; which are excused by the pragma; CPU time is not a clock).

Before: the lint found 31 such asserts in tools/tests (among them the 1 kHz goal-planning
test's compute max below 600 us, which a busy two-CPU host failed with 840 us)."""

import textwrap

import pytest

from sbms_tools import wallclock_lint as wl


def findings(src):
    return [(line, why.split(":")[0]) for line, why, _ in wl.check_source(textwrap.dedent(src))]


@pytest.mark.req("SBMS-QA-008")
def test_no_test_asserts_a_wall_clock_figure(capsys):
    status = wl.main([])
    out = capsys.readouterr().out
    assert status == 0, out
    assert out == ""


@pytest.mark.req("SBMS-QA-008")
def test_lint_flags_a_clock_read_directly_or_through_names_or_a_timing_key():
    src = """
    import time
    def test_a(rig, s):
        t0 = time.monotonic()
        work()
        assert time.monotonic() - t0 < 0.5          # 6: a clock in the assert
        dt = time.monotonic() - t0
        ms = dt * 1e3
        assert ms < 5                                # 9: through two names
        assert s["compute_us"]["max"] < 600          # 10: a timing key
        late = s["lateness_us"]
        assert late["p99"] < 100                     # 12: through a name
        t = rig.mono_s()
        assert t > 0                                 # 14: rig's clock
        n = len(s["states"])
        assert n == 3                                # 16: a count: not a finding
    def test_b(log):
        t_cmd = log_times(log, "SBMS_COMMAND")
        gaps = [b - a for a, b in zip(t_cmd, t_cmd[1:])]
        assert max(gaps) < 0.005                     # 20: the log's receive times
        assert log.log_timestamps["X"][0] > 0        # 21
    """
    assert findings(src) == [(6, "reads the wall clock"), (9, "a wall-clock figure"), (10, "a timing figure"),
                             (12, "a wall-clock figure"), (14, "a wall-clock figure"), (20, "a wall-clock figure"),
                             (21, "the log's receive times")]


@pytest.mark.req("SBMS-QA-008")
def test_lint_excuses_the_pragma_and_not_cpu_time():
    src = """
    import resource, time
    def test_a(s):
        t0 = time.process_time()
        work()
        assert time.process_time() - t0 < 1.0        # 6: CPU time: not a finding
        ru = resource.getrusage(resource.RUSAGE_CHILDREN)
        assert ru.ru_utime < 30                      # 8: not a finding
        # load-free: a lower bound
        assert s["wall_s"] >= 0.29                   # 10: excused by the line above
        assert s["skipped_s"] >= 0.45  # load-free: a lower bound
        assert s["wall_s"] < 2.0                     # 12: a finding
        t = time.time()
        assert t > 0                                 # 14: a finding
    """
    assert findings(src) == [(12, "a timing figure"), (14, "a wall-clock figure")]


@pytest.mark.req("SBMS-QA-008")
def test_lint_exit_status_and_lines(tmp_path):
    bad = tmp_path / "test_x.py"
    bad.write_text("import time\ndef test_x():\n    t0 = time.perf_counter()\n    assert time.perf_counter() - t0 < 1\n")
    assert wl.main([str(tmp_path)]) == 1
    (tmp_path / "test_x.py").write_text("def test_x():\n    assert 1 + 1 == 2\n")
    assert wl.main([str(tmp_path)]) == 0
    (tmp_path / "test_y.py").write_text("def test_y(:\n")
    assert wl.main([str(tmp_path)]) == 2
