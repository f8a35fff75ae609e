"""sbms-sil's message accounting: each command the controller sends is received once.

Fault: the in-process runner with the direct transport counted every command twice
(received 20 for 10 exchanges), so the "dropped" figure of a run went negative.
Expected, with both transports: commands received = applied = sent = exchanges, and the
plant's states sent = the controller's states received (every exchange's state + the final).
"""

import json
import subprocess

import pytest

from sbms_tools import BIN_DIR, REPO_ROOT

SIL = BIN_DIR / "sbms-sil"
MODEL = REPO_ROOT / "models" / "table1.json"

pytestmark = pytest.mark.skipif(not SIL.exists(), reason="not built (run make)")


@pytest.mark.parametrize("transport", ["direct", "memq"])
@pytest.mark.req("SBMS-SIL-003")
def test_each_command_is_counted_once(transport):
    r = subprocess.run([str(SIL), "--model", str(MODEL), "--duration", "0.01", "--transport", transport],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout.strip().splitlines()[-1])
    plant, ctl = d["plant"], d["controller"]
    assert d["exchanges"] == 10
    assert ctl["commands_sent"] == 10
    assert plant["commands_received"] == ctl["commands_sent"], (plant["commands_received"], ctl["commands_sent"])
    assert plant["commands_applied"] == plant["commands_received"]
    assert plant["commands_ignored"] == 0 and plant["commands_rejected"] == 0
    assert plant["states_sent"] == ctl["states_received"] == 11
