"""An arm that coasted beyond a position limit (zero torque in FAULT) can be commanded
back: a goal that moves every joint outside its range monotonically back toward it is
accepted. At the node: sbms-sil (lockstep, table1, limits +-3.1 rad, 1 rad/s).

Before: q0 = 3.1 + 1e-4 on joint 1, goal 0 over 30 s: BAD_GOAL every cycle.
"""

import json
import subprocess

import numpy as np
import pytest

from sbms_tools import REPO_ROOT, rig
from sbms_tools.lcmlog import read_log

BIN = rig.BIN_DIR                      # SBMS_BIN_DIR overrides it
MODEL = REPO_ROOT / "models" / "table1.json"
pytestmark = pytest.mark.skipif(not (BIN / "sbms-sil").exists(), reason="not built (run make)")


def run(q0, goal, T, log):
    argv = [str(BIN / "sbms-sil"), "--model", str(MODEL), "--duration", str(T + 1), "--q0", q0,
            "--goal", goal, "--traj-duration", str(T), "--log", str(log), "--prefix", "SIL_"]
    r = subprocess.run(argv, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)["controller"]


@pytest.mark.req("SBMS-GOAL-003")
def test_goal_bringing_an_out_of_range_joint_back_is_accepted(tmp_path):
    c = run("3.1001,0,0,0,0,0", "0,0,0,0,0,0", 8.0, tmp_path / "a.lcmlog")
    assert c["controller"]["goals_accepted"] == 1, c["goal"]
    log = read_log(tmp_path / "a.lcmlog")
    np.testing.assert_allclose(log.state["q"][-1], np.zeros(6), atol=1e-4)
    # monotonic way back: joint 1 never goes further out than where it started
    assert np.max(log.state["q"][:, 0]) <= 3.1001 + 1e-9


@pytest.mark.req("SBMS-GOAL-003")
def test_goal_moving_an_out_of_range_joint_further_out_or_past_the_far_limit_is_rejected(tmp_path):
    c = run("3.1001,0,0,0,0,0", "3.2,0,0,0,0,0", 8.0, tmp_path / "b.lcmlog")
    assert c["controller"]["goals_accepted"] == 0 and c["goal"]["status"] == "limits"
    assert c["goal"]["joint"] == 0
    c = run("-3.1001,0,0,0,0,0", "3.2,0,0,0,0,0", 20.0, tmp_path / "c.lcmlog")
    assert c["controller"]["goals_accepted"] == 0 and c["goal"]["status"] == "limits"
