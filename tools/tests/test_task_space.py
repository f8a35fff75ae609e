"""Task space in the inertial frame: the reference's two routes to the velocity-product term
agree, and the firmware core (sbms-eval with "base_pose") matches the reference.

The core's sbms-eval part is skipped, with the reason, while it is not built (`make`).
"""

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

from helpers import MODEL_FILES, MODEL_IDS, rel, random_state
from sbms_tools import DEFAULT_EVAL, MODELS_DIR
from sbms_tools import reference as ref
from sbms_tools.model import load

EVAL = Path(os.environ.get("SBMS_EVAL", str(DEFAULT_EVAL)))
needs_eval = pytest.mark.skipif(
    not (EVAL.is_file() and os.access(EVAL, os.X_OK)),
    reason=f"{EVAL} is not built yet (run `make`): core comparison skipped")


def random_pose(rng):
    quat = rng.uniform(-1.0, 1.0, 4)
    return np.concatenate([rng.uniform(-2.0, 2.0, 3), quat / np.linalg.norm(quat)])


@pytest.mark.req("SBMS-TSK-002")
@pytest.mark.parametrize("path", MODEL_FILES, ids=MODEL_IDS)
def test_reference_velocity_product_two_routes_agree(path):
    """b from the base rows of the dynamics + point kinematics equals (d/dt J*_I) qd from
    the complex-step derivative of J* itself (zero momentum)."""
    m = load(path)
    rng = np.random.default_rng(11 + MODEL_FILES.index(path))
    for _ in range(10):
        q, qd = random_state(m, rng)
        t = ref.task_terms(m, q, qd, random_pose(rng))
        assert rel(t["b_kinematic"], t["b_jstar_dot"]) <= 1e-11
        assert np.max(np.abs(t["b_jstar_dot"])) > 1e-5   # not trivially zero


@pytest.mark.req("SBMS-TSK-004")
def test_reference_quaternion_round_trip():
    rng = np.random.default_rng(5)
    for _ in range(50):
        quat = rng.uniform(-1, 1, 4)
        quat /= np.linalg.norm(quat)
        quat *= np.sign(quat[0])
        R = ref.quat_to_rot(quat)
        assert np.allclose(R @ R.T, np.eye(3), atol=1e-14)
        assert abs(np.linalg.det(R) - 1) < 1e-14
        assert np.allclose(ref.rot_to_quat(R), quat, atol=1e-13)


@pytest.mark.req("SBMS-TSK-001")
def test_reference_ee_pose_follows_the_base_pose():
    """Moving and turning the base moves the EE point rigidly with it."""
    m = load(MODELS_DIR / "table1.json")
    q = np.array([0.3, 0.2, 0.1, 0.6, 0.5, 0.4])
    t0 = ref.task_terms(m, q)
    pose = np.array([1.0, -2.0, 0.5, np.cos(0.35), 0.0, 0.0, np.sin(0.35)])   # 0.7 rad about z
    t1 = ref.task_terms(m, q, base_pose=pose)
    c, s = np.cos(0.7), np.sin(0.7)
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    assert np.allclose(t1["ee_I"], pose[:3] + Rz @ t0["ee_I"], atol=1e-14)
    assert np.allclose(t1["R_I_ee"], Rz @ t0["R_I_ee"], atol=1e-14)


def run_eval(path, lines):
    proc = subprocess.run([str(EVAL), "--model", str(path)], input="".join(l + "\n" for l in lines),
                          capture_output=True, text=True, timeout=120)
    return proc, [json.loads(s) for s in proc.stdout.splitlines()]


@pytest.mark.req("SBMS-TSK-001", "SBMS-TSK-002", "SBMS-IF-007")
@needs_eval
@pytest.mark.parametrize("given_twist", [False, True], ids=["zero_momentum", "given_twist"])
@pytest.mark.parametrize("path", MODEL_FILES, ids=MODEL_IDS)
def test_core_task_terms_match_reference(path, given_twist):
    m = load(path)
    rng = np.random.default_rng(21 + MODEL_FILES.index(path) + (100 if given_twist else 0))
    reqs, refs = [], []
    for _ in range(20):
        q, qd = random_state(m, rng)
        pose = random_pose(rng)
        tw = rng.uniform(-0.3, 0.3, 6) if given_twist else None
        req = {"q": q.tolist(), "qd": qd.tolist(), "base_pose": pose.tolist()}
        if tw is not None:
            req["base_twist"] = tw.tolist()
        reqs.append(json.dumps(req))
        refs.append(ref.task_terms(m, q, qd, pose, tw))
    proc, outs = run_eval(path, reqs)
    assert proc.returncode == 0, proc.stderr
    worst = {}
    for out, r in zip(outs, refs):
        for key, want in (("ee_I", r["ee_I"]), ("quat_I_ee", r["quat_I_ee"]),
                          ("Jstar_I", r["Jstar_I"]), ("Jstar_dot_qd", r["b_kinematic"])):
            worst[key] = max(worst.get(key, 0.0), rel(out[key], want))
    assert all(v <= 1e-10 for v in worst.values()), worst


@pytest.mark.req("SBMS-IF-007")
@needs_eval
def test_core_base_pose_is_optional_and_checked():
    path = MODELS_DIR / "table1.json"
    q = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
    proc, outs = run_eval(path, [json.dumps({"q": q}),
                                 json.dumps({"q": q, "base_pose": [0, 0, 0, 1, 0, 0, 0]}),
                                 json.dumps({"q": q, "base_pose": [0, 0, 0, 0, 0, 0, 0]}),
                                 json.dumps({"q": q, "base_pose": [0, 0, 0, 1, 0, 0]})])
    assert proc.returncode == 1
    assert "ee_I" not in outs[0] and len(outs[0]) == 12
    assert len(outs[1]) == 16
    # identity pose: the inertial quantities are the base-frame ones
    assert np.allclose(outs[1]["ee_I"], outs[1]["ee"], rtol=0, atol=0)
    assert np.allclose(outs[1]["Jstar_I"], outs[1]["Jstar"], rtol=0, atol=0)
    assert np.all(np.asarray(outs[1]["Jstar_dot_qd"]) == 0.0)   # qd = 0
    assert "base_pose" in outs[2]["error"] and "zero length" in outs[2]["error"]
    assert "base_pose" in outs[3]["error"] and "wrong size" in outs[3]["error"]
