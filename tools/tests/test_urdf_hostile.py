"""URDF import under generated and hostile input: property-based tests (Hypothesis) over
serial-chain URDFs, valid and mutated, and XML bombs (entity expansion, external
entities, oversized and deeply nested documents).

Valid chains must convert, load in the reference loader (and in the core, through
sbms-eval, when it is built) and keep their total mass; mutated ones either convert to a
valid model or raise UrdfError, never another exception; bombs are refused with a clear
UrdfError before anything is expanded: fast and in little memory.
"""

import json
import math
import re
import resource
import subprocess
import sys
import time
import tracemalloc
import xml.etree.ElementTree as ET

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from sbms_tools import DEFAULT_EVAL
from sbms_tools.model import validate
from sbms_tools.urdf import URDF_MAX_BYTES, UrdfError, convert, dumps

# deterministic (CI), no example database written, no per-example deadline (the first
# numpy call is slow)
SETTINGS = dict(derandomize=True, deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

MASS_REL_TOL = 1e-12


# ---------------------------------------------------------------- generated chains

def num(lo, hi):
    return st.floats(min_value=lo, max_value=hi, allow_nan=False, allow_infinity=False)


def vec3(lo, hi):
    return st.tuples(num(lo, hi), num(lo, hi), num(lo, hi))


def fmt(v):
    return " ".join(repr(float(x)) for x in v)


@st.composite
def inertial(draw):
    """An <inertial> with a physical inertia: principal moments in [1, 2] kg m^2 (so the
    triangle inequality holds), rotated by the origin's rpy; returns (xml, mass)."""
    mass = draw(num(0.1, 100.0))
    ixx, iyy, izz = draw(vec3(1.0, 2.0))
    xyz, rpy = draw(vec3(-0.5, 0.5)), draw(vec3(-math.pi, math.pi))
    return (f'<inertial><origin xyz="{fmt(xyz)}" rpy="{fmt(rpy)}"/>'
            f'<mass value="{mass!r}"/>'
            f'<inertia ixx="{ixx!r}" ixy="0" ixz="0" iyy="{iyy!r}" iyz="0" izz="{izz!r}"/>'
            f'</inertial>'), mass


@st.composite
def axis(draw):
    a = draw(vec3(-1.0, 1.0))
    if math.sqrt(sum(x * x for x in a)) < 0.1:
        a = (0.0, 0.0, 1.0)
    return a


@st.composite
def chain(draw):
    """(URDF text, n joints, total mass) of a serial chain of 1..6 revolute/continuous
    joints; some links carry extra mass on a fixed child (lumped into their body), some
    movable links have no <inertial> of their own but such a child."""
    n = draw(st.integers(1, 6))
    parts, total = ['<robot name="gen">'], 0.0
    ine, m = draw(inertial())
    parts.append(f'<link name="l0">{ine}</link>')
    total += m
    for i in range(1, n + 1):
        jtype = draw(st.sampled_from(["revolute", "continuous"]))
        xyz, rpy = draw(vec3(-1.0, 1.0)), draw(vec3(-math.pi, math.pi))
        limit = ""
        if jtype == "revolute":
            lo = draw(num(-3.0, 0.0))
            hi = lo + draw(num(0.1, 3.0))
            limit = (f'<limit lower="{lo!r}" upper="{hi!r}" velocity="{draw(num(0.1, 10.0))!r}"'
                     f' effort="{draw(num(1.0, 100.0))!r}"/>')
        parts.append(f'<joint name="j{i}" type="{jtype}"><parent link="l{i - 1}"/>'
                     f'<child link="l{i}"/><origin xyz="{fmt(xyz)}" rpy="{fmt(rpy)}"/>'
                     f'<axis xyz="{fmt(draw(axis()))}"/>{limit}</joint>')
        own = draw(st.booleans()) or i == 1
        fixed = draw(st.booleans()) or not own
        if own:
            ine, m = draw(inertial())
            total += m
            parts.append(f'<link name="l{i}">{ine}</link>')
        else:
            parts.append(f'<link name="l{i}"/>')
        if fixed:
            ine, m = draw(inertial())
            total += m
            fxyz = draw(vec3(-0.5, 0.5))
            parts.append(f'<link name="f{i}">{ine}</link>'
                         f'<joint name="fj{i}" type="fixed"><parent link="l{i}"/>'
                         f'<child link="f{i}"/><origin xyz="{fmt(fxyz)}"/></joint>')
    parts.append("</robot>")
    return "\n".join(parts), n, total


@settings(max_examples=80, **SETTINGS)
@given(chain())
@pytest.mark.req("SBMS-MOD-008")
def test_urdf_generated_chain_converts_loads_and_keeps_its_mass(c):
    text, n, total = c
    out = convert(text)
    m = validate(out)
    assert m.n == n
    mass = out["base"]["mass"] + sum(link["mass"] for link in out["links"])
    assert abs(mass - total) <= MASS_REL_TOL * total, (mass, total)


@pytest.mark.skipif(not DEFAULT_EVAL.exists(),
                    reason=f"sbms-eval is not built ({DEFAULT_EVAL} missing): run `make` first")
@settings(max_examples=25, **SETTINGS)
@given(chain())
@pytest.mark.req("SBMS-MOD-008", "SBMS-MOD-001")
def test_urdf_generated_chain_loads_in_the_core(tmp_path_factory, c):
    text, n, total = c
    path = tmp_path_factory.mktemp("urdf") / "model.json"
    path.write_text(dumps(convert(text)))
    line = json.dumps({"q": [0.1] * n}) + "\n"
    r = subprocess.run([str(DEFAULT_EVAL), "--model", str(path)], input=line,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr + r.stdout
    res = json.loads(r.stdout)
    assert len(res["Hstar"]) == n
    # H*_q of a system with positive masses: positive diagonal, symmetric
    for i in range(n):
        assert res["Hstar"][i][i] > 0.0
        for j in range(i):
            assert abs(res["Hstar"][i][j] - res["Hstar"][j][i]) <= 1e-9 * res["Hstar"][i][i]


# ---------------------------------------------------------------- mutated chains

JUNK_VALUES = ["", "nan", "inf", "-inf", "-1", "0", "1e999", "-1e308", "1e308", "abc",
               "1 2", "0 0 0", "1e308 1e308 1e308", "1e-320 0 0", "NaN 0 0", "0x10", "l0",
               "fixed", "prismatic", "floating", "\u00e9", "   "]


def _mutate_attr(text, data):
    attrs = list(re.finditer(r'="([^"]*)"', text))
    a = data.draw(st.sampled_from(attrs))
    val = data.draw(st.one_of(st.sampled_from(JUNK_VALUES),
                              st.text(alphabet=st.characters(blacklist_characters='"<&',
                                                             blacklist_categories=("Cs",)),
                                      max_size=12)))
    return text[:a.start(1)] + val + text[a.end(1):]


def _mutate_tree(text, data, kind):
    root = ET.fromstring(text)
    pairs = [(p, c) for p in root.iter() for c in p]
    parent, child = data.draw(st.sampled_from(pairs))
    if kind == "drop":
        parent.remove(child)
    elif kind == "dup":
        parent.append(child)
    else:
        child.tag = data.draw(st.sampled_from(["link", "joint", "inertial", "origin", "mass",
                                               "inertia", "axis", "limit", "mimic", "x"]))
    return ET.tostring(root, encoding="unicode")


def _mutate(text, data):
    kind = data.draw(st.sampled_from(["attr", "attr2", "cut", "splice", "drop", "dup", "tag"]))
    if kind in ("attr", "attr2"):
        text = _mutate_attr(text, data)
        return _mutate_attr(text, data) if kind == "attr2" else text
    if kind == "cut":
        return text[:data.draw(st.integers(0, len(text)))]
    if kind == "splice":
        i = data.draw(st.integers(0, len(text)))
        j = data.draw(st.integers(i, min(len(text), i + 40)))
        return text[:i] + data.draw(st.text(max_size=8)) + text[j:]
    return _mutate_tree(text, data, kind)


@settings(max_examples=200, **SETTINGS)
@given(chain(), st.data())
@pytest.mark.req("SBMS-MOD-008")
def test_urdf_mutated_chain_converts_or_raises_urdf_error(c, data):
    text = _mutate(c[0], data)
    try:
        out = convert(text)
    except UrdfError as exc:
        msg = str(exc)
        assert msg and "\n" not in msg and "Traceback" not in msg
        return
    validate(out)  # converted: then the result must be a valid model


# ---------------------------------------------------------------- XML bombs

def billion_laughs(levels=9):
    ents = ['<!ENTITY lol0 "lol">'] + [
        f'<!ENTITY lol{i} "{("&lol%d;" % (i - 1)) * 10}">' for i in range(1, levels + 1)]
    return ('<?xml version="1.0"?>\n<!DOCTYPE robot [\n' + "\n".join(ents) + "\n]>\n"
            f'<robot name="&lol{levels};"><link name="a"/></robot>\n')


BOMBS = {
    "billion_laughs": billion_laughs(),
    "quadratic_blowup": ('<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY a "' + "x" * 100000
                         + '">]>\n<robot name="' + "&a;" * 2000 + '"><link name="l"/></robot>'),
    "external_entity": ('<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY x SYSTEM '
                        '"file:///etc/passwd">]>\n<robot name="&x;"><link name="l"/></robot>'),
    "external_parameter_entity": ('<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY % p SYSTEM '
                                  '"file:///etc/passwd"> %p;]>\n<robot name="r"><link name="l"/>'
                                  '</robot>'),
    "external_dtd": ('<?xml version="1.0"?>\n<!DOCTYPE robot SYSTEM "http://127.0.0.1:9/r.dtd">\n'
                     '<robot name="r"><link name="l"/></robot>'),
}


@pytest.mark.parametrize("name", sorted(BOMBS))
@pytest.mark.req("SBMS-MOD-008")
def test_urdf_xml_bomb_is_refused_before_expansion(name):
    tracemalloc.start()
    t0 = time.process_time()
    try:
        with pytest.raises(UrdfError, match=r"XML refused: a <!DOCTYPE> declaration"):
            convert(BOMBS[name])
        elapsed = time.process_time() - t0
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    # refused before anything is expanded: no CPU time to speak of (this process's, not the
    # wall clock's: a loaded host does not add to it), and far less memory than the text
    # itself would need after expansion (billion laughs: 3 GB; quadratic: 200 MB)
    assert elapsed < 0.5, elapsed
    assert peak < 2 * 1024 * 1024, peak


@pytest.mark.req("SBMS-MOD-008")
def test_urdf_external_entity_does_not_leak_the_file():
    with pytest.raises(UrdfError) as exc:
        convert(BOMBS["external_entity"])
    assert "root:" not in str(exc.value)


@pytest.mark.req("SBMS-MOD-008")
def test_urdf_oversized_text_is_refused_before_parsing():
    text = "<robot>" + " " * URDF_MAX_BYTES + "</robot>"
    t0 = time.process_time()
    with pytest.raises(UrdfError, match="too large"):
        convert(text)
    assert time.process_time() - t0 < 1.0


@pytest.mark.req("SBMS-MOD-008")
def test_urdf_deep_nesting_is_a_clear_error():
    depth = 100000
    text = '<robot name="r">' + "<a>" * depth + "</a>" * depth + "</robot>"
    t0 = time.process_time()
    with pytest.raises(UrdfError, match="no <link>"):
        convert(text)
    assert time.process_time() - t0 < 10.0


def children_cpu_s():
    """User + system CPU time of this process's waited-for children (s)."""
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def _limit_memory():
    # 1 GiB of address space: a bomb that expanded would fail with MemoryError instead
    resource.setrlimit(resource.RLIMIT_AS, (1 << 30, 1 << 30))


@pytest.mark.parametrize("name", ["billion_laughs", "external_entity"])
@pytest.mark.req("SBMS-MOD-008", "SBMS-ERR-001")
def test_urdf_cli_refuses_a_bomb_with_one_line_and_status_2(tmp_path, name):
    path = tmp_path / f"{name}.urdf"
    path.write_text(BOMBS[name])
    t0 = children_cpu_s()
    r = subprocess.run([sys.executable, "-m", "sbms_tools.urdf", str(path)],
                       capture_output=True, text=True, timeout=60, preexec_fn=_limit_memory)
    assert children_cpu_s() - t0 < 30.0           # CPU time of the child, not the wall clock
    assert r.returncode == 2, r.stderr
    assert r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"urdf: {path}: XML refused"), r.stderr
