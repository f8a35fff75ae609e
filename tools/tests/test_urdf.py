"""URDF import (sbms_tools.urdf): frames, fixed-joint lumping, rejections, the command."""

import json
import subprocess
import sys

import numpy as np
import pytest

from helpers import model as load_model, rel
from sbms_tools import DEFAULT_EVAL, MODELS_DIR, reference
from sbms_tools.model import load, loads, validate
from sbms_tools.urdf import UrdfError, convert, convert_file, dumps, main, rpy_matrix

URDF_DIR = MODELS_DIR / "urdf"
TABLE1_URDF = URDF_DIR / "table1.urdf"
MERGE3_URDF = URDF_DIR / "merge3.urdf"
TOL = 1e-12
SAMPLES = 25


def converted(path, **kw):
    return validate(convert_file(path, **kw))


def max_rel(a, b, keys, samples=SAMPLES, seed=7):
    """Largest norm-wise relative difference per key between two models at random states."""
    rng = np.random.default_rng(seed)
    worst = dict.fromkeys(keys, 0.0)
    for _ in range(samples):
        q = rng.uniform(-np.pi, np.pi, a.n)
        qd = rng.uniform(-1.0, 1.0, a.n)
        ra, rb = reference.evaluate(a, q, qd), reference.evaluate(b, q, qd)
        for k in keys:
            worst[k] = max(worst[k], rel(ra[k], rb[k]))
    return worst


# ---------------------------------------------------------------- table1 with rotated frames

@pytest.mark.req("SBMS-MOD-008")
def test_urdf_table1_frames_are_really_rotated():
    """The example must not be trivially aligned: every joint and inertial origin is rotated,
    and no joint axis is a coordinate axis in its own frame."""
    text = TABLE1_URDF.read_text()
    import xml.etree.ElementTree as ET
    root = ET.fromstring(text)
    joints = [j for j in root.iter("joint") if j.get("type") == "revolute"]
    assert len(joints) == 6
    for j in joints:
        rpy = [float(x) for x in j.find("origin").get("rpy").split()]
        assert np.count_nonzero(rpy) >= 2, j.get("name")
        axis = np.abs([float(x) for x in j.find("axis").get("xyz").split()])
        assert np.max(axis) < 0.99, j.get("name")
    for ine in root.iter("inertial"):
        assert any(float(x) for x in ine.find("origin").get("rpy").split())
    assert root.find("joint[@name='tool_mount']").get("type") == "fixed"


@pytest.mark.req("SBMS-MOD-008")
def test_urdf_table1_physics_matches_table1_json():
    m = converted(TABLE1_URDF, ee_link="tool", name="table1")
    ref = load_model("table1")
    assert m.n == ref.n == 6
    worst = max_rel(m, ref, ("Hstar", "J", "ee", "Jstar", "cstar"))
    for key, err in worst.items():
        assert err <= TOL, (key, err)
    np.testing.assert_allclose(m.mass, ref.mass, rtol=0, atol=0)
    np.testing.assert_array_equal(m.q_min, ref.q_min)
    np.testing.assert_array_equal(m.q_max, ref.q_max)
    np.testing.assert_array_equal(m.qd_max, ref.qd_max)
    np.testing.assert_array_equal(m.tau_max, ref.tau_max)


@pytest.mark.req("SBMS-MOD-008")
def test_urdf_table1_fields_match_to_rounding():
    """Here the base link frame is aligned with table1's base frame, so even the fields agree."""
    m = converted(TABLE1_URDF, ee_link="tool")
    ref = load_model("table1")
    for f in ("inertia", "axis", "a", "b"):
        np.testing.assert_allclose(getattr(m, f), getattr(ref, f), rtol=0, atol=1e-14,
                                   err_msg=f)


@pytest.mark.req("SBMS-MOD-008")
def test_urdf_table1_default_ee_is_last_link_origin():
    """Without --ee-link the end effector is the origin of link6, i.e. joint 6."""
    m = converted(TABLE1_URDF)
    ref = load_model("table1")
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, 6)
        r = reference.evaluate(m, q)
        kin = reference.kinematics(ref, q)
        assert rel(r["ee"], kin.p[6]) <= TOL
        assert rel(r["Hstar"], reference.evaluate(ref, q)["Hstar"]) <= TOL


@pytest.mark.req("SBMS-MOD-008")
def test_urdf_table1_name_defaults_to_robot_name():
    assert convert_file(TABLE1_URDF)["name"] == "table1_urdf"
    assert convert_file(TABLE1_URDF, name="t1")["name"] == "t1"


@pytest.mark.req("SBMS-MOD-008")
def test_urdf_base_frame_rotation_rotates_only_base_frame_quantities():
    """A massless "world" link above the base, rotated: it becomes the base frame. H*_q does
    not depend on the base frame's orientation; J and ee rotate with it."""
    rpy = (0.3, -1.2, 2.0)
    text = TABLE1_URDF.read_text().replace(
        '<link name="base">',
        '<link name="world"/>\n  <joint name="mount" type="fixed"><parent link="world"/>'
        '<child link="base"/><origin xyz="1 2 3" rpy="%r %r %r"/></joint>\n'
        '  <link name="base">' % rpy, 1)
    m = validate(convert(text, ee_link="tool"))
    ref = load_model("table1")
    R = rpy_matrix(rpy)
    rng = np.random.default_rng(11)
    for _ in range(SAMPLES):
        q = rng.uniform(-np.pi, np.pi, 6)
        r, rr = reference.evaluate(m, q), reference.evaluate(ref, q)
        assert rel(r["Hstar"], rr["Hstar"]) <= TOL
        assert rel(r["J"][:3], R @ rr["J"][:3]) <= TOL
        assert rel(r["J"][3:], R @ rr["J"][3:]) <= TOL
        assert rel(r["ee"], R @ rr["ee"]) <= TOL
    # starting at the real base gives table1 back, and says what it left out
    notes = []
    m2 = validate(convert(text, base="base", ee_link="tool", notes=notes))
    assert max_rel(m2, ref, ("Hstar", "J", "ee"), samples=5)["J"] <= TOL
    assert any("world" in n for n in notes)


# ---------------------------------------------------------------- fixed-joint lumping

def parallel_axis(m, d):
    d = np.asarray(d, float)
    return m * (float(d @ d) * np.eye(3) - np.outer(d, d))


def merge3_by_hand():
    """models/urdf/merge3.urdf built by hand (base-link frame = base frame at q = 0).

    joint1 at (0, 0, 0.4). link1: 3 kg, CoM (0, 0, 0.65), diag(0.1, 0.1, 0.02).
    link2 = link1's frame rolled by +90 deg about x (x -> x, y -> z, z -> -y), origin
    (0, 0, 0.9); CoM (0, 0, 0.2) in link2 -> (0, -0.2, 0.9); its inertial frame yawed by
    90 deg, so diag(0.02, 0.03, 0.015) is diag(0.03, 0.02, 0.015) in link2 axes and
    diag(0.03, 0.015, 0.02) in base axes. joint2 at (0, 0, 0.4) in link2 -> (0, -0.4, 0.9),
    axis x. link3: CoM (0, 0, 0.15) in its frame (= link2's) -> (0, -0.55, 0.9),
    diag(0.01, 0.01, 0.001) -> diag(0.01, 0.001, 0.01). tool at (0, -0.7, 0.9).
    """
    c1, c2 = np.array([0, 0, 0.65]), np.array([0, -0.2, 0.9])
    m1, m2 = 3.0, 1.0
    com = (m1 * c1 + m2 * c2) / (m1 + m2)
    assert np.allclose(com, [0, -0.05, 0.7125], atol=1e-15)
    inertia = (np.diag([0.1, 0.1, 0.02]) + parallel_axis(m1, c1 - com)
               + np.diag([0.03, 0.015, 0.02]) + parallel_axis(m2, c2 - com))
    # written out: diag(0.206875, 0.161875, 0.07) with I_yz = I_zy = 0.0375
    assert np.allclose(inertia, [[0.206875, 0, 0], [0, 0.161875, 0.0375], [0, 0.0375, 0.07]],
                       atol=1e-15)
    p1, p2, c3, ee = [0, 0, 0.4], [0, -0.4, 0.9], [0, -0.55, 0.9], [0, -0.7, 0.9]
    return {
        "name": "merge3",
        "base": {"mass": 50.0, "inertia": np.diag([5.0, 6.0, 7.0]).tolist(),
                 "b": (np.subtract(p1, [0, 0, -0.1])).tolist()},
        "links": [
            {"mass": 4.0, "inertia": inertia.tolist(), "axis": [0, 0, 1],
             "a": (com - p1).tolist(), "b": (p2 - com).tolist(),
             "limits": {"q": [-2.0, 2.0], "qd": 1.5, "tau": 30.0}},
            {"mass": 1.0, "inertia": np.diag([0.01, 0.001, 0.01]).tolist(), "axis": [1, 0, 0],
             "a": np.subtract(c3, p2).tolist(), "b": np.subtract(ee, c3).tolist(),
             "limits": {"qd": 2.0, "tau": 10.0}},
        ]}


@pytest.mark.req("SBMS-MOD-008")
def test_urdf_merge3_equals_hand_built_model():
    out = convert_file(MERGE3_URDF, ee_link="tool")
    hand = merge3_by_hand()
    m, h = validate(out), validate(hand)
    assert m.n == h.n == 2
    for f in ("mass", "inertia", "axis", "a", "b", "q_min", "q_max", "qd_max", "tau_max"):
        np.testing.assert_allclose(getattr(m, f), getattr(h, f), rtol=0, atol=1e-15,
                                   err_msg=f)
    assert "q" not in out["links"][1]["limits"]          # continuous joint
    worst = max_rel(m, h, ("Hstar", "J", "ee", "cstar"))
    assert max(worst.values()) <= TOL, worst


@pytest.mark.req("SBMS-MOD-008")
def test_urdf_merge3_ee_point_in_last_link_frame():
    """--ee-point is in link3's frame (rolled 90 deg about x): (0, 0, 0.3) is the tool."""
    a = validate(convert_file(MERGE3_URDF, ee_link="tool"))
    b = validate(convert_file(MERGE3_URDF, ee_point=[0, 0, 0.3]))
    np.testing.assert_allclose(a.b, b.b, rtol=0, atol=1e-15)
    c = validate(convert_file(MERGE3_URDF))                  # link3 origin = joint2
    np.testing.assert_allclose(c.b[2], -c.a[2], rtol=0, atol=1e-15)


@pytest.mark.req("SBMS-MOD-008")
def test_urdf_massless_movable_link_with_fixed_mass_is_one_body():
    """A movable link without <inertial> is fine when a link fixed to it carries the mass."""
    text = MERGE3_URDF.read_text()
    start = text.index('<link name="link1">')
    end = text.index("</link>", start) + len("</link>")
    text = text[:start] + '<link name="link1"/>' + text[end:]
    m = validate(convert(text, ee_link="tool"))
    assert m.mass[1] == 1.0
    np.testing.assert_allclose(m.a[1], [0, -0.2, 0.5], atol=1e-15)
    np.testing.assert_allclose(m.inertia[1], np.diag([0.03, 0.015, 0.02]), atol=1e-15)


# ---------------------------------------------------------------- rejections

LINK = ('<link name="{0}"><inertial><origin xyz="0 0 0.1"/><mass value="1"/>'
        '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.005"/>'
        '</inertial></link>')
JOINT = ('<joint name="{0}" type="{1}"><parent link="{2}"/><child link="{3}"/>'
         '<origin xyz="0 0 0.2"/><axis xyz="0 1 0"/>'
         '<limit lower="-1" upper="1" velocity="1" effort="1"/></joint>')


def robot(links, joints, extra=""):
    body = "".join(LINK.format(n) for n in links)
    body += "".join(JOINT.format(*j) for j in joints)
    return f'<?xml version="1.0"?><robot name="t">{body}{extra}</robot>'


GOOD = robot(["base", "l1", "l2"], [("j1", "revolute", "base", "l1"),
                                    ("j2", "continuous", "l1", "l2")])


@pytest.mark.req("SBMS-MOD-008")
def test_urdf_small_good_robot_converts():
    m = validate(convert(GOOD))
    assert m.n == 2
    assert m.q_min[0] == -1 and np.isinf(m.q_min[1]) and m.tau_max[1] == 1


@pytest.mark.parametrize("jtype", ["prismatic", "floating", "planar", "screw"])
@pytest.mark.req("SBMS-MOD-008")
def test_urdf_rejects_unsupported_joint_types(jtype):
    text = robot(["base", "l1", "l2"], [("j1", "revolute", "base", "l1"),
                                        ("slide", jtype, "l1", "l2")])
    with pytest.raises(UrdfError, match=r"joint 'slide'.*only revolute, continuous and fixed"):
        convert(text)


@pytest.mark.req("SBMS-MOD-008")
def test_urdf_rejects_branching_naming_link_and_joints():
    text = robot(["base", "l1", "l2", "l3"], [("j1", "revolute", "base", "l1"),
                                              ("ja", "revolute", "l1", "l2"),
                                              ("jb", "continuous", "l1", "l3")])
    with pytest.raises(UrdfError, match=r"link 'l1' branches: 2 movable.*'ja'.*'jb'"):
        convert(text)


@pytest.mark.req("SBMS-MOD-008")
def test_urdf_rejects_branching_through_a_fixed_link():
    text = robot(["base", "l1", "lf", "l2", "l3"], [("j1", "revolute", "base", "l1"),
                                                    ("jf", "fixed", "l1", "lf"),
                                                    ("ja", "revolute", "l1", "l2"),
                                                    ("jb", "revolute", "lf", "l3")])
    with pytest.raises(UrdfError, match=r"link 'l1' branches.*from link 'lf'"):
        convert(text)


@pytest.mark.req("SBMS-MOD-008")
def test_urdf_accepts_fixed_side_branch():
    """A branch of fixed joints only (a camera, say) is lumped, not a second chain."""
    text = robot(["base", "l1", "cam", "l2"], [("j1", "revolute", "base", "l1"),
                                               ("jc", "fixed", "l1", "cam"),
                                               ("j2", "revolute", "l1", "l2")])
    m = validate(convert(text))
    assert m.n == 2 and m.mass[1] == 2.0


@pytest.mark.req("SBMS-MOD-008")
def test_urdf_rejects_missing_inertial():
    text = GOOD.replace(LINK.format("l2"), '<link name="l2"/>')
    with pytest.raises(UrdfError, match=r"link 'l2': missing <inertial>.*body 2"):
        convert(text)


@pytest.mark.parametrize("text, pattern", [
    ("<robot name='t'><link name='a'></robot>", r"XML parse error"),
    ("", r"XML parse error"),
    ("<model/>", r"<model>, expected <robot>"),
])
@pytest.mark.req("SBMS-MOD-008")
def test_urdf_rejects_bad_xml(text, pattern):
    with pytest.raises(UrdfError, match=pattern):
        convert(text)


@pytest.mark.parametrize("old, new, pattern", [
    ('<mass value="1"/>', '<mass value="abc"/>', r"link 'base' <inertial> <mass value>: not a number"),
    ('<mass value="1"/>', '<mass value="-1"/>', r"link 'base' <inertial> <mass value>: negative"),
    ('<mass value="1"/>', "", r"link 'base' <inertial>: <mass> missing"),
    ('iyz="0" ', "", r"link 'base' <inertial> <inertia>: attribute 'iyz' missing"),
    ('ixx="0.01"', 'ixx="0.1"', r"link 'base' <inertial> <inertia>: violates the triangle"),
    ('izz="0.005"', 'izz="-0.005"', r"link 'base' <inertial> <inertia>: not positive semidef"),
    ('<axis xyz="0 1 0"/>', '<axis xyz="0 0 0"/>', r"joint 'j1' <axis xyz>: zero axis"),
    ('<axis xyz="0 1 0"/>', '<axis xyz="0 1"/>', r"joint 'j1' <axis xyz>: expected 3 numbers"),
    ('<origin xyz="0 0 0.2"/>', '<origin xyz="0 0 ${l}"/>', r"joint 'j1' <origin> xyz: not a number"),
    ('<origin xyz="0 0 0.2"/>', '<origin xyz="0 0 inf"/>', r"joint 'j1' <origin> xyz: not a finite"),
    ('lower="-1" upper="1"', 'lower="1" upper="-1"', r"joint 'j1' <limit lower upper>: need lower < upper"),
    ('effort="1"', 'effort="-1"', r"joint 'j1' <limit effort>: negative"),
    ('<parent link="l1"/>', '<parent link="nope"/>', r"joint 'j2' <parent link='nope'>: no such link"),
    ('<child link="l1"/>', '<child link="l2"/>', r"link 'l2': child of two joints"),
    ('<axis xyz="0 1 0"/>', '<axis xyz="0 1 0"/><mimic joint="j2"/>', r"joint 'j1'.*mimic"),
])
@pytest.mark.req("SBMS-MOD-008")
def test_urdf_rejects_bad_elements_naming_them(old, new, pattern):
    assert old in GOOD
    with pytest.raises(UrdfError, match=pattern):
        convert(GOOD.replace(old, new, 1))


@pytest.mark.req("SBMS-MOD-008")
def test_urdf_point_masses_lump_but_cannot_be_a_body_alone():
    point = ('<link name="{0}"><inertial><origin xyz="0 0.1 0"/><mass value="0.5"/>'
             '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>')
    lumped = GOOD.replace("</robot>", point.format("weight") + '<joint name="jw" type="fixed">'
                          '<parent link="l2"/><child link="weight"/></joint></robot>')
    m = validate(convert(lumped))
    assert m.mass[2] == 1.5
    alone = GOOD.replace(LINK.format("l2"), point.format("l2"))
    with pytest.raises(UrdfError, match=r"body 2 \(link 'l2'\), joint 'j2': converted model "
                                        r"rejected: links\[1\]\.inertia: not positive definite"):
        convert(alone)


@pytest.mark.req("SBMS-MOD-008", "SBMS-ERR-001")
def test_urdf_rejects_bad_chain_choices():
    with pytest.raises(UrdfError, match=r"several root links \('base', 'other'\)"):
        convert(GOOD.replace("</robot>", LINK.format("other") + "</robot>"))
    with pytest.raises(UrdfError, match=r"base link 'nope': no such link"):
        convert(GOOD, base="nope")
    with pytest.raises(UrdfError, match=r"link 'l2': no revolute or continuous joint"):
        convert(GOOD, base="l2")
    with pytest.raises(UrdfError, match=r"end-effector link 'l1': not rigidly attached.*body 2"
                                        r".*part of body 1 \(link 'l1'\)"):
        convert(GOOD, ee_link="l1")
    with pytest.raises(UrdfError, match=r"end-effector link 'x': no such link"):
        convert(GOOD, ee_link="x")
    with pytest.raises(UrdfError, match=r"model name.*--name"):
        convert(GOOD, name="x" * 32)
    too_long = robot([f"l{i}" for i in range(14)],
                     [(f"j{i}", "revolute", f"l{i-1}", f"l{i}") for i in range(1, 14)])
    with pytest.raises(UrdfError, match=r"links: too many links"):
        convert(too_long)


# ---------------------------------------------------------------- the command

def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "sbms_tools.urdf", *map(str, args)],
                          capture_output=True, text=True, timeout=60)


@pytest.mark.req("SBMS-MOD-008")
def test_urdf_cli_round_trip_writes_valid_json(tmp_path):
    out = tmp_path / "t1.json"
    r = run_cli(TABLE1_URDF, "--ee-link", "tool", "--name", "table1", "-o", out)
    assert r.returncode == 0, r.stderr
    assert r.stdout == ""
    text = out.read_text()
    json.loads(text)
    m = load(out)
    assert m.name == "table1"
    assert text == dumps(convert_file(TABLE1_URDF, ee_link="tool", name="table1"))
    worst = max_rel(m, load_model("table1"), ("Hstar", "J", "ee"), samples=5)
    assert max(worst.values()) <= TOL
    # stdout when no -o, same text
    r2 = run_cli(TABLE1_URDF, "--ee-link", "tool", "--name", "table1")
    assert r2.returncode == 0 and r2.stdout == text
    # --ee-point parses x,y,z
    r3 = run_cli(MERGE3_URDF, "--ee-point", "0,0,0.3")
    assert r3.returncode == 0, r3.stderr
    assert loads(r3.stdout).n == 2


@pytest.mark.req("SBMS-MOD-008", "SBMS-ERR-001")
def test_urdf_cli_errors_exit_2_naming_the_element(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text(robot(["base", "l1"], [("slide", "prismatic", "base", "l1")]))
    r = run_cli(bad, "-o", tmp_path / "never.json")
    assert r.returncode == 2
    assert "joint 'slide'" in r.stderr and "prismatic" in r.stderr
    assert not (tmp_path / "never.json").exists()
    r = run_cli(tmp_path / "missing.urdf")
    assert r.returncode == 2 and "cannot read" in r.stderr
    r = run_cli(MERGE3_URDF, "--ee-link", "tool", "--ee-point", "0,0,1")
    assert r.returncode == 2
    r = run_cli(MERGE3_URDF, "--ee-point", "0,0")
    assert r.returncode == 2 and "x,y,z" in r.stderr
    assert main([str(MERGE3_URDF), "--base", "nope"]) == 2


@pytest.mark.req("SBMS-MOD-008")
def test_urdf_cli_notes_go_to_stderr(tmp_path):
    text = GOOD.replace('velocity="1" effort="1"/></joint><joint name="j2"',
                        'velocity="0" effort="1"/><dynamics damping="0.1"/></joint>'
                        '<joint name="j2"', 1)
    assert text != GOOD
    src = tmp_path / "notes.urdf"
    src.write_text(text)
    r = run_cli(src)
    assert r.returncode == 0, r.stderr
    assert "joint 'j1': <limit velocity=\"0\"> taken as not given" in r.stderr
    assert "joint 'j1': <dynamics> ignored" in r.stderr
    assert "qd" not in json.loads(r.stdout)["links"][0]["limits"]


# ---------------------------------------------------------------- the C loader

@pytest.mark.skipif(not DEFAULT_EVAL.exists(),
                    reason=f"sbms-eval is not built ({DEFAULT_EVAL} missing): run `make` first")
@pytest.mark.parametrize("path, kw", [(TABLE1_URDF, {"ee_link": "tool", "name": "table1"}),
                                      (MERGE3_URDF, {"ee_link": "tool"})],
                         ids=["table1", "merge3"])
@pytest.mark.req("SBMS-MOD-008", "SBMS-MOD-001")
def test_urdf_output_loads_in_the_core(tmp_path, path, kw):
    out = tmp_path / "model.json"
    out.write_text(dumps(convert_file(path, **kw)))
    m = load(out)
    line = json.dumps({"q": [0.0] * m.n}) + "\n"
    r = subprocess.run([str(DEFAULT_EVAL), "--model", str(out)], input=line,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr + r.stdout
    res = json.loads(r.stdout)
    assert "error" not in res
    want = reference.evaluate(m, np.zeros(m.n))
    assert rel(res["Hstar"], want["Hstar"]) <= 1e-10
    assert rel(res["ee"], want["ee"]) <= 1e-10
