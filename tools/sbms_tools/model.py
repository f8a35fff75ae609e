"""Load and validate a model file (docs/design.md#3-model-files) into numpy arrays.

Arrays are indexed by body: body 0 is the base, bodies 1..n are the links, joint i
connects body i-1 to body i. Every rejection raises ModelError with a message that starts
with the field path (``base.inertia``, ``links[2].mass``, ``links``; link index 0-based)
and names the defect with one of the keywords listed in models/README.md.
"""

import json
import math
from dataclasses import dataclass, field

import numpy as np

MAX_DOF = 12
"""Largest number of links (SBMS_MAX_DOF of the core)."""

SYM_TOL = 1e-9
"""Relative tolerance of the inertia symmetry and triangle-inequality checks."""


class ModelError(ValueError):
    """A model file that must not be used; the message names the field."""

    def __init__(self, path, reason):
        super().__init__(f"{path}: {reason}")
        self.path = path
        self.reason = reason


@dataclass
class Model:
    """A validated model; all arrays are float64, indexed by body 0..n.

    mass (n+1,) kg; inertia (n+1, 3, 3) kg m^2 about the body CoM, body frame;
    axis (n+1, 3) unit joint axes k_i in the body frame (row 0 unused, zero);
    a (n+1, 3) joint i -> CoM i (row 0 zero); b (n+1, 3) CoM i -> joint i+1
    (row 0: base CoM -> joint 1; row n: CoM n -> end-effector point), in m.
    q_min, q_max (n,) rad, qd_max (n,) rad/s, tau_max (n,) N m (inf when not given).
    """

    name: str
    n: int
    mass: np.ndarray
    inertia: np.ndarray
    axis: np.ndarray
    a: np.ndarray
    b: np.ndarray
    q_min: np.ndarray
    q_max: np.ndarray
    qd_max: np.ndarray
    tau_max: np.ndarray
    source: dict = field(default_factory=dict, repr=False)

    @property
    def total_mass(self):
        """Total mass M of the system in kg."""
        return float(np.sum(self.mass))


# Magnitude bounds, the same as the C loader's (models/README.md, "Bounds"): (lo, hi, unit)
BOUND_MASS = (1e-6, 1e6, "kg")
BOUND_INERTIA = (-1e12, 1e12, "kg m^2")
BOUND_LENGTH = (-1e3, 1e3, "m")
BOUND_AXIS = (-1e6, 1e6, "(dimensionless)")
BOUND_Q = (-1e3, 1e3, "rad")
BOUND_QD = (1e-9, 1e3, "rad/s")
BOUND_TAU = (1e-9, 1e9, "N m")
INERTIA_MOMENT_MIN = 1e-12
INERTIA_RATIO_MIN = 1e-6


def _bounded(x, bound, path):
    """x (a number, vector or matrix) within bound, else ModelError naming the element."""
    lo, hi, unit = bound
    arr = np.asarray(x, float)
    for idx in np.ndindex(arr.shape):
        v = float(arr[idx])
        if not lo <= v <= hi:
            what = ("" if arr.ndim == 0 else f"element {idx[0]}: " if arr.ndim == 1
                    else "element " + "".join(f"[{i}]" for i in idx) + ": ")
            raise ModelError(path, f"{what}{v:.9g} outside the range [{lo:g}, {hi:g}] {unit}")
    return x


# Known keys of each object of the format (models/README.md), in the C loader's order;
# "description" is free text at the top level, read as a string and otherwise ignored.
KEYS_TOP = ("name", "description", "base", "links")
KEYS_BASE = ("mass", "inertia", "b")
KEYS_LINK = ("mass", "inertia", "axis", "a", "b", "limits")
KEYS_LIMITS = ("q", "qd", "tau")
KEYS_TREE = ("parent", "joint", "ee")
"""Keys of a future tree format: a file with them describes a branched system."""

KEY_SHOWN_MAX = 32


def shown_key(key):
    """A key as the loaders show it in a path: its UTF-8 bytes, printable ASCII kept and
    every other byte '?', at most KEY_SHOWN_MAX of them, then '...' when cut; the empty
    key as '""'."""
    if key == "":
        return '""'
    raw = key.encode("utf-8", "surrogatepass")
    out = "".join(chr(c) if 32 <= c < 127 else "?" for c in raw[:KEY_SHOWN_MAX])
    return out + ("..." if len(raw) > KEY_SHOWN_MAX else "")


def _known_keys(obj, path, known):
    """Refuses the first key of obj not in known: '<path>.<key>: unknown key (...)'."""
    for key in obj:
        if key in known:
            continue
        shown = shown_key(key)
        kpath = f"{path}.{shown}" if path else shown
        if key in KEYS_TREE:
            raise ModelError(kpath, 'unknown key (kinematic trees are not supported yet: "parent", '
                                    '"joint" and "ee" belong to a tree format; this loader reads '
                                    'serial chains only)')
        raise ModelError(kpath, "unknown key (known: " + ", ".join(known) + ")")


def _is_number(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _get(obj, key, path):
    if not isinstance(obj, dict) or key not in obj:
        raise ModelError(path, "missing")
    return obj[key]


def _scalar(x, path):
    if not _is_number(x) or not math.isfinite(x):
        raise ModelError(path, "not a finite number")
    return float(x)


def _vector(x, size, path):
    if not isinstance(x, list) or len(x) != size:
        raise ModelError(path, f"wrong size (expected {size} numbers)")
    out = np.empty(size)
    for i, v in enumerate(x):
        if isinstance(v, list):
            raise ModelError(path, f"wrong size (expected {size} numbers)")
        if not _is_number(v) or not math.isfinite(v):
            raise ModelError(path, f"element {i} is not a finite number")
        out[i] = float(v)
    return out


def _matrix3(x, path):
    if not isinstance(x, list) or len(x) != 3 or not all(
            isinstance(r, list) and len(r) == 3 for r in x):
        raise ModelError(path, "wrong size (expected 3x3)")
    out = np.empty((3, 3))
    for i, row in enumerate(x):
        for j, v in enumerate(row):
            if not _is_number(v) or not math.isfinite(v):
                raise ModelError(path, f"element [{i}][{j}] is not a finite number")
            out[i, j] = float(v)
    return out


def _positive(x, path):
    if not x > 0.0:
        raise ModelError(path, f"must be positive (got {x:g})")
    return x


def _inertia(x, path):
    """Checks, in this order: size, finite, range, symmetric, definite, triangle, moments."""
    inertia = _bounded(_matrix3(x, path), BOUND_INERTIA, path)
    scale = max(float(np.max(np.abs(inertia))), 1e-300)
    if np.max(np.abs(inertia - inertia.T)) > SYM_TOL * scale:
        raise ModelError(path, "not symmetric")
    try:
        np.linalg.cholesky(inertia)
    except np.linalg.LinAlgError:
        raise ModelError(path, "not positive definite") from None
    ev = np.linalg.eigvalsh(inertia)
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        if ev[j] + ev[k] < ev[i] * (1.0 - SYM_TOL):
            raise ModelError(path, "violates the triangle inequality of principal moments")
    if not (ev[0] >= INERTIA_MOMENT_MIN and ev[2] <= BOUND_INERTIA[1]):
        raise ModelError(path, f"principal moments {ev[0]:g} .. {ev[2]:g} outside the range "
                               f"[{INERTIA_MOMENT_MIN:g}, {BOUND_INERTIA[1]:g}] kg m^2")
    if not ev[0] >= INERTIA_RATIO_MIN * ev[2]:
        raise ModelError(path, f"principal moments {ev[0]:g} .. {ev[2]:g}: ratio {ev[0] / ev[2]:g} "
                               f"below the range bound {INERTIA_RATIO_MIN:g}")
    return inertia


def _axis(x, path):
    k = _bounded(_vector(x, 3, path), BOUND_AXIS, path)
    norm = math.sqrt(float(k @ k))
    if not norm > 1e-12:
        raise ModelError(path, "zero axis")
    return k / norm


def nul_escape(text):
    """The offset of the first \\u0000 escape inside a JSON string of text, else None (the
    scan of firmware/platform/json_text.c: an escaped backslash before u0000 is text)."""
    in_string, i = False, 0
    while i < len(text):
        c = text[i]
        if not in_string:
            in_string = c == '"'
        elif c == '"':
            in_string = False
        elif c == "\\":
            if text.startswith("u0000", i + 1):
                return i
            i += 1
        i += 1
    return None


def _has_nul(tree):
    """A NUL character in any key or string of a parsed JSON tree (iterative: any depth)."""
    todo = [tree]
    while todo:
        x = todo.pop()
        if isinstance(x, str):
            if "\0" in x:
                return True
        elif isinstance(x, dict):
            todo.extend(x.keys())
            todo.extend(x.values())
        elif isinstance(x, list):
            todo.extend(x)
    return False


def validate(src):
    """Validate a parsed model (a dict) and return a Model; raises ModelError."""
    if not isinstance(src, dict):
        raise ModelError("-", "parse error: top level is not an object")
    if _has_nul(src):
        # the C loader's parser ends a string there: "mass\u0000x" would read as "mass"
        raise ModelError("-", "parse error: a \\u0000 escape (a NUL character) in a string")
    _known_keys(src, "", KEYS_TOP)
    name = _get(src, "name", "name")
    if not isinstance(name, str):
        raise ModelError("name", "must be a string")
    if "description" in src and not isinstance(src["description"], str):
        raise ModelError("description", "must be a string")
    base = _get(src, "base", "base")
    if not isinstance(base, dict):
        raise ModelError("base", "must be an object")
    _known_keys(base, "base", KEYS_BASE)       # before the links, as the C loader reads them
    links = _get(src, "links", "links")
    if not isinstance(links, list):
        raise ModelError("links", "must be a list")
    n = len(links)
    if n == 0:
        raise ModelError("links", "empty (need at least 1 link)")
    if n > MAX_DOF:
        raise ModelError("links", f"too many links ({n} > {MAX_DOF})")

    mass = np.empty(n + 1)
    inertia = np.empty((n + 1, 3, 3))
    axis = np.zeros((n + 1, 3))
    a = np.zeros((n + 1, 3))
    b = np.empty((n + 1, 3))
    q_min = np.full(n, -np.inf)
    q_max = np.full(n, np.inf)
    qd_max = np.full(n, np.inf)
    tau_max = np.full(n, np.inf)

    mass[0] = _bounded(_positive(_scalar(_get(base, "mass", "base.mass"), "base.mass"), "base.mass"),
                       BOUND_MASS, "base.mass")
    inertia[0] = _inertia(_get(base, "inertia", "base.inertia"), "base.inertia")
    b[0] = _bounded(_vector(_get(base, "b", "base.b"), 3, "base.b"), BOUND_LENGTH, "base.b")

    for i, link in enumerate(links):
        p = f"links[{i}]"
        if not isinstance(link, dict):
            raise ModelError(p, "must be an object")
        _known_keys(link, p, KEYS_LINK)
        mass[i + 1] = _bounded(_positive(_scalar(_get(link, "mass", p + ".mass"), p + ".mass"),
                                         p + ".mass"), BOUND_MASS, p + ".mass")
        inertia[i + 1] = _inertia(_get(link, "inertia", p + ".inertia"), p + ".inertia")
        axis[i + 1] = _axis(_get(link, "axis", p + ".axis"), p + ".axis")
        a[i + 1] = _bounded(_vector(_get(link, "a", p + ".a"), 3, p + ".a"), BOUND_LENGTH, p + ".a")
        b[i + 1] = _bounded(_vector(_get(link, "b", p + ".b"), 3, p + ".b"), BOUND_LENGTH, p + ".b")
        lim = link.get("limits")
        if lim is None:
            continue
        if not isinstance(lim, dict):
            raise ModelError(p + ".limits", "must be an object")
        _known_keys(lim, p + ".limits", KEYS_LIMITS)
        if "q" in lim:
            ql = _bounded(_vector(lim["q"], 2, p + ".limits.q"), BOUND_Q, p + ".limits.q")
            if not ql[0] < ql[1]:
                raise ModelError(p + ".limits.q", "wrong order (need min < max)")
            q_min[i], q_max[i] = ql
        for key, dest, bound in (("qd", qd_max, BOUND_QD), ("tau", tau_max, BOUND_TAU)):
            if key in lim:
                lp = f"{p}.limits.{key}"
                dest[i] = _bounded(_positive(_scalar(lim[key], lp), lp), bound, lp)

    return Model(name=name, n=n, mass=mass, inertia=inertia, axis=axis, a=a, b=b,
                 q_min=q_min, q_max=q_max, qd_max=qd_max, tau_max=tau_max, source=src)


def loads(text):
    """Parse and validate model JSON text; raises ModelError (path "-" for parse errors)."""
    try:
        src = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ModelError("-", f"parse error: {exc}") from None
    return validate(src)


def load(path):
    """Load and validate a model file; raises ModelError or OSError."""
    with open(path, encoding="utf-8") as f:
        return loads(f.read())
