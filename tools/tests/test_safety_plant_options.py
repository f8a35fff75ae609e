"""sbms-plant's options are range-checked before any conversion.

Fault: values that parse as numbers but are out of any sensible range (a 3e6 s command
timeout, 1e300, a 1e30 s duration, a step count past int64). Expected: exit status 2 and
one line on stderr naming the option and the reason, before anything runs. The transport
is memq:// (in-process), so nothing leaves the process even on the old code.
"""

import subprocess

import pytest

from sbms_tools import BIN_DIR, REPO_ROOT

PLANT = BIN_DIR / "sbms-plant"
MODEL = REPO_ROOT / "models" / "table1.json"

pytestmark = pytest.mark.skipif(not PLANT.exists(), reason="not built (run make)")

BAD = [
    ("--cmd-timeout", "3e6"),
    ("--cmd-timeout", "1e300"),
    ("--duration", "1e30"),
    ("--duration", "inf"),
    ("--stale", "1e300"),
    ("--dt", "1e-12"),
    ("--dt", "100"),
    ("--tau-max", "0"),
    ("--tau-max", "1e300"),
    ("--qd0", "1e300,0,0,0,0,0"),
]


@pytest.mark.parametrize("option,value", BAD)
@pytest.mark.req("SBMS-NODE-001", "SBMS-ERR-001")
def test_out_of_range_option_gives_one_line_naming_it_and_status_2(option, value):
    r = subprocess.run([str(PLANT), "--model", str(MODEL), "--lcm-url", "memq://", option, value],
                       capture_output=True, text=True, timeout=10)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2, f"{option} {value}: exit {r.returncode}, stderr {r.stderr!r}"
    assert len(lines) == 1 and option in lines[0], lines
    assert r.stdout == ""


@pytest.mark.req("SBMS-NODE-001")
def test_in_range_options_still_run():
    # the largest duration over the smallest step is 1e13 steps: no count can overflow
    ok = subprocess.run([str(PLANT), "--model", str(MODEL), "--lcm-url", "memq://", "--duration", "1e7",
                         "--dt", "1e-6", "--cmd-timeout", "0.05"], capture_output=True, text=True, timeout=10)
    assert ok.returncode == 3 and "no command for state seq 0" in ok.stderr, ok.stderr


@pytest.mark.req("SBMS-NODE-001")
def test_help_states_the_ranges():
    r = subprocess.run([str(PLANT), "--help"], capture_output=True, text=True, timeout=10)
    assert r.returncode == 0
    for option in ("--dt", "--duration", "--cmd-timeout", "--stale", "--tau-max"):
        line = next(ln for ln in r.stdout.splitlines() if ln.strip().startswith(option))
        assert "range" in line or "in (" in line or "in [" in line, line
