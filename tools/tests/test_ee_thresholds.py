"""sbms-controller's end-effector thresholds: the damping start sigma0, the largest damping
lambda_max and the singularity floor sigma_min default to table1's values (2e-3, 0.05 m,
1e-3) scaled for the model by its link mass M and reach L (x 360 kg m / (M L), x L / 6 m),
computed here from the model file; --ee-sigma0, --ee-lambda-max and --ee-sigma-min replace
them one by one (physical, as given, range-checked); the summary gives the values in
effect. Runs on memq:// (in-process, no traffic between processes)."""

import json
import math
import subprocess

import pytest

from sbms_tools import REPO_ROOT, rig

CTL = rig.BIN_DIR / "sbms-controller"
MODELS = REPO_ROOT / "models"

pytestmark = pytest.mark.skipif(not CTL.exists(), reason="not built")


def run(model, *args):
    r = subprocess.run([str(CTL), "--model", str(model), "--lcm-url", "memq://", "--exit-after", "0.05", *args],
                       capture_output=True, text=True, timeout=20)
    return r.returncode, [ln for ln in r.stderr.splitlines() if "NOT authenticated" not in ln], r.stdout


def thresholds(model, *args):
    code, err, out = run(model, *args)
    assert code == 0, err
    s = json.loads([ln for ln in out.splitlines() if ln.startswith("{")][-1])
    return s["ee_sigma0"], s["ee_lambda_max"], s["ee_sigma_min"]


def scale_of(path):
    links = json.loads(path.read_text())["links"]
    mass = sum(li["mass"] for li in links)
    length = sum(math.hypot(*li["a"]) + math.hypot(*li["b"]) for li in links)
    return mass, length


def scaled_table1(tmp_path, s, mu):
    m = json.loads((MODELS / "table1.json").read_text())
    bodies = [m["base"], *m["links"]]
    for b in bodies:
        b["mass"] *= mu
        b["inertia"] = [[x * mu * s * s for x in row] for row in b["inertia"]]
        b["b"] = [x * s for x in b["b"]]
        if "a" in b:
            b["a"] = [x * s for x in b["a"]]
    for li in m["links"]:
        li["limits"]["tau"] *= mu * s * s
    path = tmp_path / f"table1_{s}_{mu}.json"
    path.write_text(json.dumps(m))
    return path


@pytest.mark.req("SBMS-TSK-016", "SBMS-TSK-017")
def test_table1_keeps_its_thresholds_exactly():
    assert thresholds(MODELS / "table1.json") == (2e-3, 0.05, 1e-3)


@pytest.mark.parametrize("s, mu", [(10.0, 100.0), (0.1, 0.1), (10.0, 0.1), (0.1, 100.0)])
@pytest.mark.req("SBMS-TSK-016", "SBMS-TSK-017")
def test_a_scaled_table1_gets_its_thresholds_scaled(tmp_path, s, mu):
    # the law's scaling (sigma ~ 1 / (mu s), lambda ~ s), from the test's own s and mu
    sigma0, lam, sigma_min = thresholds(scaled_table1(tmp_path, s, mu))
    assert sigma0 == pytest.approx(2e-3 / (mu * s), rel=1e-14)
    assert lam == pytest.approx(0.05 * s, rel=1e-14)
    assert sigma_min == pytest.approx(1e-3 / (mu * s), rel=1e-14)


@pytest.mark.req("SBMS-TSK-016", "SBMS-TSK-017")
def test_arm7_thresholds_from_its_link_mass_and_reach():
    mass, length = scale_of(MODELS / "arm7.json")
    sigma0, lam, sigma_min = thresholds(MODELS / "arm7.json")
    assert sigma0 == pytest.approx(2e-3 * 360.0 / (mass * length), rel=1e-14)
    assert lam == pytest.approx(0.05 * length / 6.0, rel=1e-14)
    assert sigma_min == pytest.approx(1e-3 * 360.0 / (mass * length), rel=1e-14)
    assert not math.isclose(sigma0, 2e-3, rel_tol=0.1)      # arm7 is not table1's size


@pytest.mark.req("SBMS-TSK-017", "SBMS-NODE-001")
def test_options_replace_the_thresholds_one_by_one():
    mass, length = scale_of(MODELS / "arm7.json")
    arm7 = MODELS / "arm7.json"
    assert thresholds(arm7, "--ee-sigma0", "3e-3", "--ee-lambda-max", "0", "--ee-sigma-min", "0") == (3e-3, 0.0, 0.0)
    sigma0, lam, sigma_min = thresholds(arm7, "--ee-lambda-max", "0.2")
    assert lam == 0.2
    assert sigma0 == pytest.approx(2e-3 * 360.0 / (mass * length), rel=1e-14)
    assert sigma_min == pytest.approx(1e-3 * 360.0 / (mass * length), rel=1e-14)


@pytest.mark.parametrize("opt, value, rng", [
    ("--ee-sigma0", "0", "(0, 1e+06]"),
    ("--ee-sigma0", "nan", "is not a finite number"),
    ("--ee-lambda-max", "-1e-9", "[0, 1e+06]"),
    ("--ee-sigma-min", "2e6", "[0, 1e+06]"),
])
@pytest.mark.req("SBMS-NODE-001")
def test_bad_threshold_is_one_line_and_status_2(opt, value, rng):
    code, err, out = run(MODELS / "table1.json", opt, value)
    assert code == 2 and out == ""
    assert len(err) == 1 and err[0].startswith(f"sbms-controller: {opt}: '{value}'") and rng in err[0], err
