"""The task-space SIL scenarios (in-process sbms-sil, lockstep with the exact model) meet
their aims: reach (table1), reach-rns (arm7, plain vs reaction null space), singular.

Skipped, with the reason, while bin/sbms-sil has not been built (`make`).
"""

import os
from pathlib import Path

import pytest

from sbms_tools import task_sil

BIN = Path(os.environ.get("SBMS_BIN_DIR", str(task_sil.REPO_DIR / "build" / "host" / "bin")))
pytestmark = pytest.mark.skipif(not os.access(BIN / "sbms-sil", os.X_OK),
                                reason=f"{BIN}/sbms-sil is not built yet (run `make`)")


def fly(name, tmp_path):
    status, run_dir, s = task_sil.run(["--scenario", name, "--runs-dir", str(tmp_path), "--bin-dir", str(BIN),
                                       "--no-plots", "--quiet"])
    assert s is not None, f"{name}: the run failed"
    assert status == 0, s["aims"]
    return s


@pytest.mark.req("SBMS-TSK-008")
def test_task_sil_reach_table1(tmp_path):
    r = fly("reach", tmp_path)["runs"]["reach"]
    assert r["ee_err_path_max_m"] <= 1e-4 and r["ee_err_end_m"] <= 1e-6
    assert r["base_rot_pred_vs_meas_end_rad"] <= 1e-6
    assert r["base_rot_max_meas_rad"] > 0.1          # the base does turn under the line


@pytest.mark.req("SBMS-TSK-009")
def test_task_sil_reach_rns_arm7(tmp_path):
    s = fly("reach-rns", tmp_path)
    assert s["rns_comparison"]["base_rotation_ratio"] >= 10.0
    assert s["runs"]["plain"]["base_rot_max_meas_rad"] > 1e-2


@pytest.mark.req("SBMS-TSK-010")
def test_task_sil_singular_is_rejected(tmp_path):
    r = fly("singular", tmp_path)["runs"]["singular"]
    assert r["verdict"] == "singular" and r["sigma_min_pred"] < 1e-3
    assert r["tau_peak_Nm"] == 0.0
