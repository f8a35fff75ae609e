"""Convert a serial-chain URDF into the sbms model format
(docs/design.md#3-model-files, conventions: docs/design.md#2-conventions).

  python3 -m sbms_tools.urdf ROBOT.urdf [--base LINK] [--ee-link LINK | --ee-point x,y,z]
                             [--name NAME] [-o OUT.json]

The chain runs from the root link (or --base LINK) through revolute and continuous joints
to the tip. Links attached by fixed joints are lumped into the body they hang from (total
mass, common CoM, inertias moved to it by the parallel-axis theorem). Prismatic, floating
and planar joints, mimic joints and branching (a body with two movable child joints) are
rejected. The end-effector point is the origin of --ee-link (a link rigidly attached to
the last body, typically through a fixed joint), or --ee-point given in the frame of the
last movable link, or by default that link's frame origin.

Frames. A URDF link frame sits at its parent joint with an arbitrary orientation; an sbms
body frame sits at the body's CoM and is parallel to the base frame at q = 0. So every
link's pose in the base link's frame is computed at q = 0 and everything is expressed
there: the CoM of each body, its inertia about the CoM (I' = R I R^T with R the
orientation of the <inertial> frame, i.e. link orientation times the inertial rpy), the
joint axes (given in the child link frame), a_i = CoM_i - joint_i, b_i = joint_{i+1} -
CoM_i (last: end-effector point - CoM_n) and base b = joint_1 - CoM_0. The sbms base frame
has the orientation of the base link's frame.

Limits: <limit lower upper> of a revolute joint becomes limits.q; velocity and effort
become limits.qd and limits.tau (a zero value is taken as "not given", as URDF writers use
0 for unknown). Continuous joints get no q limits. <dynamics>, <calibration> and
<safety_controller> have no counterpart in the model format and are ignored (with a note).

The result is checked with sbms_tools.model.loads before it is written. Any error exits
with status 2 and a message naming the URDF element.

Hostile input. The XML is parsed with defusedxml (Debian python3-defusedxml) and no
document type declaration is accepted: entity declarations (the "billion laughs"
expansion), external entities and external DTDs are refused before anything is expanded
or fetched, whatever the expat version does by itself. A URDF text is at most
URDF_MAX_BYTES (8 MiB); a larger one is refused before it is parsed, so memory stays
bounded. Every refusal is a UrdfError.
"""

import argparse
import json
import math
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import defusedxml
import defusedxml.ElementTree as DET
import numpy as np

from .model import SYM_TOL, ModelError, loads

NAME_MAX = 31
"""Longest model name the firmware loader takes (SBMS_MODEL_NAME_MAX - 1)."""

NOISE = 1e-14
"""Entries below NOISE times their scale are rounding residue of the frame rotations and
are written as 0 (lengths: scale = largest length in the model; inertias: largest entry of
that matrix; axes: 1)."""

URDF_MAX_BYTES = 8 * 1024 * 1024
"""Largest URDF text taken (bytes); real ones, meshes referenced by file name, are far
smaller."""

MOVABLE = ("revolute", "continuous")
SUPPORTED = MOVABLE + ("fixed",)


class UrdfError(ValueError):
    """A URDF that cannot be converted; the message names the element."""


# ---------------------------------------------------------------- parsing

@dataclass
class Inertial:
    mass: float
    R: np.ndarray        # orientation of the inertial frame in the link frame
    p: np.ndarray        # CoM in the link frame
    inertia: np.ndarray  # about the CoM, in the inertial frame


@dataclass
class Link:
    name: str
    inertial: Inertial = None


@dataclass
class Joint:
    name: str
    type: str
    parent: str
    child: str
    R: np.ndarray                    # origin rotation: child frame in the parent frame
    p: np.ndarray                    # origin translation, parent frame
    axis: np.ndarray                 # in the joint (= child link) frame
    limit: dict = field(default_factory=dict)
    ignored: list = field(default_factory=list)
    mimic: bool = False


@dataclass
class Robot:
    name: str
    links: dict      # name -> Link, in document order
    joints: dict     # name -> Joint, in document order


def _tag(el):
    """Element tag without an XML namespace."""
    return el.tag.rsplit("}", 1)[-1] if isinstance(el.tag, str) else ""


def _children(el, tag):
    return [c for c in el if _tag(c) == tag]


def _one(el, tag, where, required=False):
    found = _children(el, tag)
    if len(found) > 1:
        raise UrdfError(f"{where}: more than one <{tag}>")
    if not found:
        if required:
            raise UrdfError(f"{where}: <{tag}> missing")
        return None
    return found[0]


def _number(text, where):
    try:
        x = float(text)
    except (TypeError, ValueError):
        raise UrdfError(f"{where}: not a number ({text!r})") from None
    if not math.isfinite(x):
        raise UrdfError(f"{where}: not a finite number ({text!r})")
    return x


def _numbers(text, count, where):
    parts = (text or "").split()
    if len(parts) != count:
        raise UrdfError(f"{where}: expected {count} numbers, got {text!r}")
    return np.array([_number(s, where) for s in parts])


def _attr(el, key, where, default=None):
    val = el.get(key)
    if val is None:
        if default is None:
            raise UrdfError(f"{where}: attribute {key!r} missing")
        return default
    return val


def rpy_matrix(rpy):
    """URDF rpy (fixed axes x, y, z): R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr = math.cos(r), math.sin(r)
    cp, sp = math.cos(p), math.sin(p)
    cy, sy = math.cos(y), math.sin(y)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return rz @ ry @ rx


def _origin(el, where):
    """(R, p) of an optional <origin xyz rpy> child of el."""
    org = _one(el, "origin", where)
    if org is None:
        return np.eye(3), np.zeros(3)
    w = f"{where} <origin>"
    p = _numbers(org.get("xyz", "0 0 0"), 3, w + " xyz")
    rpy = _numbers(org.get("rpy", "0 0 0"), 3, w + " rpy")
    return rpy_matrix(rpy), p


def _inertial(el, where):
    ine = _one(el, "inertial", where)
    if ine is None:
        return None
    w = f"{where} <inertial>"
    R, p = _origin(ine, w)
    mass_el = _one(ine, "mass", w, required=True)
    mass = _number(_attr(mass_el, "value", w + " <mass>"), w + " <mass value>")
    if mass < 0.0:
        raise UrdfError(f"{w} <mass value>: negative ({mass:g})")
    iel = _one(ine, "inertia", w, required=True)
    v = {k: _number(_attr(iel, k, w + " <inertia>"), f"{w} <inertia {k}>")
         for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    inertia = np.array([[v["ixx"], v["ixy"], v["ixz"]],
                        [v["ixy"], v["iyy"], v["iyz"]],
                        [v["ixz"], v["iyz"], v["izz"]]])
    _physical(inertia, w + " <inertia>")
    return Inertial(mass=mass, R=R, p=p, inertia=inertia)


def _physical(inertia, where):
    """One link's inertia: positive semidefinite with the triangle inequality of principal
    moments (zero, a point mass, and singular, a thin rod, are allowed here; the lumped
    body must be definite, which the model loader checks)."""
    ev = np.linalg.eigvalsh(inertia)
    scale = max(float(np.max(np.abs(ev))), 1e-300)
    if ev[0] < -SYM_TOL * scale:
        raise UrdfError(f"{where}: not positive semidefinite (principal moments "
                        f"{ev[0]:g}, {ev[1]:g}, {ev[2]:g})")
    if ev[0] + ev[1] < ev[2] * (1.0 - SYM_TOL):
        raise UrdfError(f"{where}: violates the triangle inequality of principal moments "
                        f"({ev[0]:g} + {ev[1]:g} < {ev[2]:g})")


def parse(text):
    """Parse URDF text (str or bytes) into a Robot; raises UrdfError."""
    if len(text) > URDF_MAX_BYTES:
        raise UrdfError(f"URDF too large ({len(text)} bytes, at most {URDF_MAX_BYTES})")
    try:
        root = DET.fromstring(text, forbid_dtd=True, forbid_entities=True,
                              forbid_external=True)
    except ET.ParseError as exc:
        raise UrdfError(f"XML parse error: {exc}") from None
    except defusedxml.DTDForbidden:
        raise UrdfError("XML refused: a <!DOCTYPE> declaration (entities and external "
                        "DTDs are not accepted in a URDF)") from None
    except defusedxml.DefusedXmlException as exc:
        raise UrdfError(f"XML refused: {exc}") from None
    if _tag(root) != "robot":
        raise UrdfError(f"top-level element is <{_tag(root)}>, expected <robot>")
    rname = root.get("name", "")

    links = {}
    for el in _children(root, "link"):
        name = el.get("name")
        if not name:
            raise UrdfError("<link> without a name")
        if name in links:
            raise UrdfError(f"link '{name}': defined twice")
        links[name] = Link(name=name, inertial=_inertial(el, f"link '{name}'"))
    if not links:
        raise UrdfError("<robot> has no <link>")

    joints = {}
    for el in _children(root, "joint"):
        name = el.get("name")
        if not name:
            raise UrdfError("<joint> without a name")
        w = f"joint '{name}'"
        if name in joints:
            raise UrdfError(f"{w}: defined twice")
        jtype = _attr(el, "type", w)
        ends = {}
        for end in ("parent", "child"):
            e = _one(el, end, w, required=True)
            ends[end] = _attr(e, "link", f"{w} <{end}>")
            if ends[end] not in links:
                raise UrdfError(f"{w} <{end} link='{ends[end]}'>: no such link")
        R, p = _origin(el, w)
        axis_el = _one(el, "axis", w)
        axis = (np.array([1.0, 0.0, 0.0]) if axis_el is None
                else _numbers(_attr(axis_el, "xyz", w + " <axis>"), 3, w + " <axis xyz>"))
        j = Joint(name=name, type=jtype, parent=ends["parent"], child=ends["child"],
                  R=R, p=p, axis=axis, mimic=_one(el, "mimic", w) is not None)
        lim = _one(el, "limit", w)
        if lim is not None:
            for key in ("lower", "upper", "velocity", "effort"):
                if lim.get(key) is not None:
                    j.limit[key] = _number(lim.get(key), f"{w} <limit {key}>")
        j.ignored = [t for t in ("dynamics", "calibration", "safety_controller")
                     if _one(el, t, w) is not None]
        joints[name] = j
    return Robot(name=rname, links=links, joints=joints)


# ---------------------------------------------------------------- the chain

@dataclass
class Body:
    """One sbms body: a movable URDF link with everything fixed to it (base: the base link)."""

    links: list                 # link names, the body's own link first
    joint: Joint = None         # the joint that moves it (None for the base)
    mass: float = 0.0
    com: np.ndarray = None      # base frame at q = 0
    inertia: np.ndarray = None  # about the CoM, base-aligned axes

    def describe(self, index):
        own = f"body {index} (link '{self.links[0]}'"
        if len(self.links) > 1:
            own += " with fixed " + ", ".join(f"'{n}'" for n in self.links[1:])
        return own + ")"


def _tree(robot):
    """Child joints per link (document order), and the root links."""
    kids = {name: [] for name in robot.links}
    parent_of = {}
    for j in robot.joints.values():
        if j.child in parent_of:
            raise UrdfError(f"link '{j.child}': child of two joints "
                            f"('{parent_of[j.child]}', '{j.name}')")
        parent_of[j.child] = j.name
        kids[j.parent].append(j)
    roots = [n for n in robot.links if n not in parent_of]
    if not roots:
        raise UrdfError("no root link (the joints form a loop)")
    return kids, parent_of, roots


def _poses(base, kids):
    """Pose (R, p) of every link below base in the base link frame at q = 0."""
    pose = {base: (np.eye(3), np.zeros(3))}
    stack = [base]
    while stack:
        name = stack.pop()
        Rp, pp = pose[name]
        for j in kids[name]:
            if j.child in pose:
                raise UrdfError(f"joint '{j.name}': closes a loop at link '{j.child}'")
            pose[j.child] = (Rp @ j.R, pp + Rp @ j.p)
            stack.append(j.child)
    return pose


def _check_joint(j):
    w = f"joint '{j.name}'"
    if j.type not in SUPPORTED:
        kind = j.type if j.type in ("prismatic", "floating", "planar") else f"of unknown type {j.type!r}"
        raise UrdfError(f"{w} (parent '{j.parent}', child '{j.child}') is {kind}: only "
                        "revolute, continuous and fixed joints are supported")
    if j.mimic:
        raise UrdfError(f"{w}: <mimic> joints are not supported (every joint must be an "
                        "independent degree of freedom)")
    if j.type in MOVABLE and not np.linalg.norm(j.axis) > 1e-12:
        raise UrdfError(f"{w} <axis xyz>: zero axis")


def _chain(base, kids):
    """Bodies from base to the tip: each movable link with its fixed descendants."""
    bodies = []
    head, joint = base, None
    while True:
        group, movable, stack = [], [], [head]
        while stack:
            name = stack.pop(0)
            group.append(name)
            for j in kids[name]:
                _check_joint(j)
                if j.type == "fixed":
                    stack.append(j.child)
                else:
                    movable.append(j)
        bodies.append(Body(links=group, joint=joint))
        if len(movable) > 1:
            desc = ", ".join(f"'{j.name}' (from link '{j.parent}' to '{j.child}')"
                             for j in movable)
            raise UrdfError(f"link '{head}' branches: {len(movable)} movable child chains, "
                            f"joints {desc}; only serial chains are supported")
        if not movable:
            return bodies
        joint = movable[0]
        head = joint.child


def _lump(body, links, pose, index):
    """Mass, CoM and inertia about the CoM (base-aligned) of a body's links."""
    parts = []
    for name in body.links:
        ine = links[name].inertial
        if ine is None or ine.mass == 0.0 and not np.any(ine.inertia):
            continue
        R, p = pose[name]
        Rin = R @ ine.R
        parts.append((ine.mass, p + R @ ine.p, Rin @ ine.inertia @ Rin.T))
    if not parts:
        missing = ", ".join(f"'{n}'" for n in body.links)
        raise UrdfError(f"link '{body.links[0]}': missing <inertial> ({body.describe(index)} "
                        f"has no mass: none of {missing} has an <inertial>)")
    mass = sum(m for m, _, _ in parts)
    if not mass > 0.0:
        raise UrdfError(f"link '{body.links[0]}': {body.describe(index)} has zero mass")
    com = sum(m * c for m, c, _ in parts) / mass
    inertia = np.zeros((3, 3))
    for m, c, i_c in parts:
        d = c - com
        inertia += i_c + m * (float(d @ d) * np.eye(3) - np.outer(d, d))
    body.mass, body.com, body.inertia = mass, com, 0.5 * (inertia + inertia.T)


def _limits(j, notes):
    lim, out = j.limit, {}
    w = f"joint '{j.name}' <limit"
    if j.type == "revolute" and ("lower" in lim or "upper" in lim):
        lo, hi = lim.get("lower", 0.0), lim.get("upper", 0.0)
        if not lo < hi:
            raise UrdfError(f"{w} lower upper>: need lower < upper (got {lo:g}, {hi:g})")
        out["q"] = [lo, hi]
    elif j.type == "revolute":
        notes.append(f"joint '{j.name}': revolute without lower/upper limits; no q limits")
    for key, dest in (("velocity", "qd"), ("effort", "tau")):
        if key not in lim:
            continue
        if lim[key] < 0.0:
            raise UrdfError(f"{w} {key}>: negative ({lim[key]:g})")
        if lim[key] == 0.0:
            notes.append(f"joint '{j.name}': <limit {key}=\"0\"> taken as not given")
            continue
        out[dest] = lim[key]
    return out


def _clean(x, scale):
    """Rounding residue of the rotations to 0 (and -0.0 to 0.0), as nested lists."""
    x = np.array(x, dtype=np.float64)
    x[np.abs(x) <= NOISE * scale] = 0.0
    return (x + 0.0).tolist()


def convert(text, base=None, ee_link=None, ee_point=None, name=None, notes=None):
    """URDF text -> model dict in the format of
    docs/design.md#3-model-files; raises UrdfError.

    base: name of the base link (default: the root link); ee_link: link whose origin is the
    end-effector point; ee_point: (3,) point in the frame of the last movable link
    (default: its origin); at most one of ee_link and ee_point. name: the model name
    (default: the robot's name). notes: a list that receives remarks about ignored input.
    """
    notes = [] if notes is None else notes
    if ee_link is not None and ee_point is not None:
        raise UrdfError("give either an end-effector link or an end-effector point, not both")
    robot = parse(text)
    kids, parent_of, roots = _tree(robot)
    if base is None:
        if len(roots) > 1:
            raise UrdfError("several root links (" + ", ".join(f"'{r}'" for r in roots)
                            + "): the URDF is not one tree; choose one with --base")
        base = roots[0]
    elif base not in robot.links:
        raise UrdfError(f"base link '{base}': no such link")
    pose = _poses(base, kids)
    ignored = [n for n in robot.links if n not in pose]
    if ignored:
        notes.append(f"links outside the tree below '{base}' ignored: " + ", ".join(ignored))

    bodies = _chain(base, kids)
    n = len(bodies) - 1
    if n == 0:
        raise UrdfError(f"link '{base}': no revolute or continuous joint below it")
    for i, body in enumerate(bodies):
        _lump(body, robot.links, pose, i)
        if body.joint is not None and body.joint.ignored:
            notes.append(f"joint '{body.joint.name}': <" + ">, <".join(body.joint.ignored)
                         + "> ignored (no counterpart in the model format)")

    last = bodies[-1]
    R_last, p_last = pose[last.links[0]]
    if ee_link is not None:
        if ee_link not in robot.links:
            raise UrdfError(f"end-effector link '{ee_link}': no such link")
        if ee_link not in last.links:
            owner = next((i for i, b in enumerate(bodies) if ee_link in b.links), None)
            where = ("not below the base" if owner is None
                     else f"it is part of {bodies[owner].describe(owner)}")
            raise UrdfError(f"end-effector link '{ee_link}': not rigidly attached to the "
                            f"last body, {last.describe(n)}; {where}")
        ee = pose[ee_link][1]
    elif ee_point is not None:
        pt = np.asarray(ee_point, dtype=np.float64).reshape(3)
        if not np.all(np.isfinite(pt)):
            raise UrdfError("end-effector point: not finite")
        ee = p_last + R_last @ pt
    else:
        ee = p_last

    joints_pos = [pose[b.links[0]][1] for b in bodies[1:]]
    lengths = [bodies[0].com] + [b.com for b in bodies[1:]] + joints_pos + [ee]
    L = max(max(float(np.max(np.abs(v))) for v in lengths), 1e-300)
    # relative vectors; the positions themselves depend on where the base link frame is
    b_vec = [joints_pos[i] - bodies[i].com for i in range(n)] + [ee - bodies[n].com]
    a_vec = [None] + [bodies[i].com - joints_pos[i - 1] for i in range(1, n + 1)]

    def inertia(b):
        return _clean(b.inertia, float(np.max(np.abs(b.inertia))))

    model_name = name if name is not None else (robot.name or "urdf")
    if not model_name or len(model_name) > NAME_MAX:
        raise UrdfError(f"model name {model_name!r}: must be 1 to {NAME_MAX} characters "
                        "(the firmware's limit); choose one with --name")
    out = {"name": model_name,
           "base": {"mass": bodies[0].mass, "inertia": inertia(bodies[0]),
                    "b": _clean(b_vec[0], L)},
           "links": []}
    for i in range(1, n + 1):
        body = bodies[i]
        R_child = pose[body.links[0]][0]
        k = R_child @ body.joint.axis
        k = k / np.linalg.norm(k)
        link = {"mass": body.mass, "inertia": inertia(body), "axis": _clean(k, 1.0),
                "a": _clean(a_vec[i], L), "b": _clean(b_vec[i], L)}
        lim = _limits(body.joint, notes)
        if lim:
            link["limits"] = lim
        out["links"].append(link)
    _validate(out, bodies)
    return out


def _validate(out, bodies):
    """Check with the model loader; its field path is mapped back to the URDF bodies."""
    try:
        loads(dumps(out))
    except ModelError as exc:
        where = "model"
        if exc.path.startswith("base"):
            where = bodies[0].describe(0)
        elif exc.path.startswith("links["):
            i = int(exc.path[6:exc.path.index("]")]) + 1
            if i < len(bodies):
                where = f"{bodies[i].describe(i)}, joint '{bodies[i].joint.name}'"
        raise UrdfError(f"{where}: converted model rejected: {exc}") from None


def dumps(model):
    """Model dict as JSON text in the layout of models/*.json (one body per line)."""
    head = {k: v for k, v in model.items() if k != "links"}
    lines = ["{",
             f'  "name": {json.dumps(head.pop("name"))},',
             f'  "base": {json.dumps(head.pop("base"))},']
    for k, v in head.items():
        lines.append(f"  {json.dumps(k)}: {json.dumps(v)},")
    lines.append('  "links": [')
    links = model["links"]
    for i, link in enumerate(links):
        lines.append("    " + json.dumps(link) + ("," if i + 1 < len(links) else ""))
    lines += ["  ]", "}"]
    return "\n".join(lines) + "\n"


def convert_file(path, **kwargs):
    """convert() on a file; an unreadable file raises UrdfError."""
    try:
        with open(path, "rb") as f:
            text = f.read(URDF_MAX_BYTES + 1)
    except OSError as exc:
        raise UrdfError(f"cannot read: {exc.strerror}") from None
    return convert(text, **kwargs)


def _point(text):
    parts = text.split(",")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"expected x,y,z, got {text!r}")
    try:
        vals = [float(s) for s in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected three numbers x,y,z, got {text!r}") from None
    if not all(math.isfinite(v) for v in vals):
        raise argparse.ArgumentTypeError(f"not finite: {text!r}")
    return vals


def main(argv=None):
    ap = argparse.ArgumentParser(
        prog="python3 -m sbms_tools.urdf",
        description="Convert a serial-chain URDF into an sbms model JSON file.")
    ap.add_argument("urdf", help="the URDF file")
    ap.add_argument("--base", metavar="LINK", help="base link (default: the root link)")
    ee = ap.add_mutually_exclusive_group()
    ee.add_argument("--ee-link", metavar="LINK",
                    help="end-effector point: this link's origin (fixed to the last body)")
    ee.add_argument("--ee-point", metavar="x,y,z", type=_point,
                    help="end-effector point in the last movable link's frame, m")
    ap.add_argument("--name", help="model name (default: the robot's name)")
    ap.add_argument("-o", "--output", metavar="OUT.json", help="output file (default: stdout)")
    try:
        args = ap.parse_args(argv)
    except SystemExit as exc:
        return 2 if exc.code else 0
    notes = []
    try:
        model = convert_file(args.urdf, base=args.base, ee_link=args.ee_link,
                             ee_point=args.ee_point, name=args.name, notes=notes)
    except UrdfError as exc:
        print(f"urdf: {args.urdf}: {exc}", file=sys.stderr)
        return 2
    for note in notes:
        print(f"urdf: {args.urdf}: note: {note}", file=sys.stderr)
    text = dumps(model)
    if args.output is None:
        sys.stdout.write(text)
        return 0
    try:
        with open(args.output, "w", encoding="utf-8") as f:
            f.write(text)
    except OSError as exc:
        print(f"urdf: {args.output}: cannot write: {exc.strerror}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
