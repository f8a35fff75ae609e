"""sbms-controller refuses out-of-range options with one line naming the option, exit 2,
before it touches LCM (before: --recover 1e10 was converted to int out of range, --wn 1e200
overflowed Kp = wn^2, --exit-after 1e30 ran for ever)."""

import subprocess

import pytest

from sbms_tools import rig

MODEL = rig.MODEL
pytestmark = pytest.mark.skipif(not (rig.BIN_DIR / "sbms-controller").exists(), reason="not built")


@pytest.mark.parametrize("option,value", [
    ("--recover", "1e10"), ("--recover", "2.5"), ("--wn", "1e200"), ("--kp", "-1"), ("--kv", "1e300"),
    ("--exit-after", "1e30"), ("--stale-cycles", "1e300"), ("--no-state-ms", "nan"),
    ("--tau-default", "inf"), ("--duration", "-1"), ("--rate", "0"), ("--max-seq-gap", "0"),
    ("--goal-margin", "1.5"), ("--goal-max-age", "-3"),
])
@pytest.mark.req("SBMS-NODE-001", "SBMS-ERR-001")
def test_out_of_range_option_is_refused_with_its_name(option, value):
    argv = [str(rig.BIN_DIR / "sbms-controller"), "--model", str(MODEL), "--lcm-url", "memq://", option, value]
    if option == "--kv":
        argv += ["--kp", "100"]
    r = subprocess.run(argv, capture_output=True, text=True, timeout=10)
    assert r.returncode == 2, (r.returncode, r.stderr)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and option in lines[0] and value in lines[0], r.stderr
