"""Campaign specs: loading, validation, per-run sampling and the scenario of each run.

A spec (JSON, or TOML with Python 3.11's tomllib) names a base scenario (a file of
tests/scenarios/ or an inline object, in sbms-sil --scenario's format), the number of
runs, a master seed and distributions on the parameters of PARAMS; tools/campaigns/README.md
documents every field. validate() checks the whole spec before any run and raises
SpecError naming the field; sample() draws the parameters of run i from its own stream
(numpy SeedSequence(master seed, spawn_key=(i,)), the i-th child of SeedSequence(seed).spawn),
so a run's parameters depend on the seed and its index only, never on the number of
workers or the order the runs are done in; build_run() makes the run's scenario and plant
model (plain dicts, JSON-ready).
"""

import copy
import hashlib
import json
import math
import os
from pathlib import Path

import numpy as np

from .model import ModelError
from .model import validate as validate_model

REPO = Path(__file__).resolve().parents[2]
"""The repository (tools/sbms_tools/ -> ../..): relative paths of scenarios resolve here."""

SEED_MAX = 2 ** 53
"""sbms-sil --seed takes integers below 2^53 (a JSON number)."""


class SpecError(ValueError):
    """A spec field is wrong: `field` names it, `reason` says why."""

    def __init__(self, field, reason):
        super().__init__(f"{field}: {reason}")
        self.field = field
        self.reason = reason


# ---- the parameters -----------------------------------------------------------------------

# name -> (shape, meaning). shape: "scalar", "joint" (n values), "link" (n), "twist" (6),
# "link3" (n x 3: x, y, z per link), "xyz" (3: x, y, z), "choice" (a string choice).
PARAMS = {
    "plant.link_mass_scale": ("link", "factor on each link's mass (plant only; the controller keeps the nominal model)"),
    "plant.link_inertia_scale": ("link", "factor on each link's inertia tensor (plant only)"),
    "plant.link_com_offset_m": ("link3", "shift of each link's CoM along its link frame's x, y, z (m): a += d, b -= d, so the joints stay put (plant only)"),
    "plant.base_mass_scale": ("scalar", "factor on the base mass (plant only)"),
    "plant.base_inertia_scale": ("scalar", "factor on the base inertia tensor (plant only)"),
    "payload.mass_kg": ("scalar", "mass of a payload captured at the end effector (plant.payload fault; <= 0: none)"),
    "payload.com_m": ("xyz", "its centre's offset x, y, z from the end-effector point, last link's frame (m)"),
    "payload.inertia_kgm2": ("scalar", "its inertia about its centre, isotropic (kg m^2)"),
    "payload.t0_s": ("scalar", "when it is captured (s of simulated time)"),
    "sensor.q_noise_rad": ("joint", "Gaussian noise on the measured joint angles, sigma (rad) (sensor.noise)"),
    "sensor.qd_noise_rad_s": ("joint", "Gaussian noise on the measured joint rates, sigma (rad/s)"),
    "sensor.q_bias_rad": ("joint", "bias on the measured joint angles (rad) (sensor.bias)"),
    "sensor.qd_bias_rad_s": ("joint", "bias on the measured joint rates (rad/s)"),
    "transport.state.p_drop": ("scalar", "probability a state message is lost (plant -> controller)"),
    "transport.state.delay_s": ("scalar", "its fixed delay (s)"),
    "transport.state.jitter_s": ("scalar", "its uniform jitter width (s)"),
    "transport.command.p_drop": ("scalar", "probability a command is lost (controller -> plant)"),
    "transport.command.delay_s": ("scalar", "its fixed delay (s)"),
    "transport.command.jitter_s": ("scalar", "its uniform jitter width (s)"),
    "init.q0_rad": ("joint", "initial joint angles (rad)"),
    "init.qd0_rad_s": ("joint", "initial joint rates (rad/s)"),
    "init.base_twist0": ("twist", "initial base twist vx, vy, vz (m/s), wx, wy, wz (rad/s), base frame; replaces the zero-momentum twist"),
    "goal.q_rad": ("joint", "the first goal's joint angles (rad)"),
    "goal.duration_s": ("scalar", "the first goal's motion time (s)"),
    "run.duration_s": ("scalar", "simulated time of the run (s)"),
    "gains.wn": ("scalar", "natural frequency of the critically damped gains (rad/s): Kp = wn^2, Kv = 2 wn"),
    "gains.kp": ("joint", "Kp per joint (1/s^2); Kv = 2 sqrt(Kp) unless gains.kv is given"),
    "gains.kv": ("joint", "Kv per joint (1/s); needs gains.kp"),
    "controller.real": ("choice", "the controller's arithmetic: \"double\" (sbms-sil) or \"float\" (sbms-sil-float: controller and core in single precision, the plant in double)"),
}

# bounds a drawn value must respect (inclusive), checked on the distribution's support
BOUNDS = {
    "plant.link_mass_scale": (1e-6, 1e6), "plant.link_inertia_scale": (1e-6, 1e6),
    "plant.base_mass_scale": (1e-6, 1e6), "plant.base_inertia_scale": (1e-6, 1e6),
    "plant.link_com_offset_m": (-10.0, 10.0),
    "payload.mass_kg": (-1e6, 1e6), "payload.com_m": (-10.0, 10.0), "payload.inertia_kgm2": (0.0, 1e6), "payload.t0_s": (0.0, 3600.0),
    "sensor.q_noise_rad": (0.0, 1e3), "sensor.qd_noise_rad_s": (0.0, 1e3),
    "sensor.q_bias_rad": (-1e3, 1e3), "sensor.qd_bias_rad_s": (-1e3, 1e3),
    "transport.state.p_drop": (0.0, 1.0), "transport.command.p_drop": (0.0, 1.0),
    "transport.state.delay_s": (0.0, 10.0), "transport.command.delay_s": (0.0, 10.0),
    "transport.state.jitter_s": (0.0, 10.0), "transport.command.jitter_s": (0.0, 10.0),
    "init.q0_rad": (-1e3, 1e3), "init.qd0_rad_s": (-1e3, 1e3), "init.base_twist0": (-1e3, 1e3),
    "goal.q_rad": (-1e3, 1e3), "goal.duration_s": (1e-6, 1e6), "run.duration_s": (1e-3, 3600.0),
    "gains.wn": (0.0, 1e4), "gains.kp": (0.0, 1e8), "gains.kv": (0.0, 2e4),
}

REALS = ("double", "float")
"""controller.real's values: the in-process SIL program of each (campaign_run.SIL_PROGRAMS)."""

DISTS = {
    "normal": ("mean", "std"),
    "uniform": ("low", "high"),
    "truncnormal": ("mean", "std", "low", "high"),
    "choice": ("values",),
    "fixed": ("value",),
}
OPTIONAL = {"choice": ("weights",)}

SPEC_KEYS = {"name", "description", "scenario", "override", "runs", "seed", "sbms_bin", "batch_size",
             "parameters", "requirements", "worst_by", "timeout_s"}

OUTCOMES = ("err_max_rad", "err_rms_rad", "err_final_rad", "qd_final_max_rad_s", "base_att_max_rad",
            "base_att_final_rad", "tau_peak_Nm", "saturated_cycles", "torque_saturated_steps",
            "fault_entries", "aborts", "states_lost", "momentum_drift_linear_rel",
            "momentum_drift_angular_rel", "momentum_drift_angular_Nms", "energy_balance_error_J",
            "compute_us_p50", "compute_us_p99", "compute_us_max", "cpu_s", "wall_s")
"""Numeric outcome columns of the result table (campaign_run.outcome_row)."""

TIMING_OUTCOMES = ("compute_us_p50", "compute_us_p99", "compute_us_max", "cpu_s", "wall_s")
"""Outcomes measured on the clock: the only columns that differ between two executions."""


# ---- loading -------------------------------------------------------------------------------

def load_file(path):
    """The spec dict of a .json or .toml file; SpecError("spec", ...) if it cannot be read."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise SpecError("spec", f"cannot read {path}: {exc.strerror}") from None
    try:
        if path.suffix == ".toml":
            import tomllib
            spec = tomllib.loads(data.decode("utf-8"))
        else:
            spec = json.loads(data.decode("utf-8"))
    except (ValueError, UnicodeDecodeError) as exc:
        raise SpecError("spec", f"{path} does not parse: {exc}") from None
    if not isinstance(spec, dict):
        raise SpecError("spec", "must be an object (a table)")
    return spec


def _resolve(p, base_dir):
    """A path as given, relative to base_dir, or to the repository, whichever exists."""
    p = Path(p)
    if p.is_absolute():
        return p
    for root in (base_dir, Path.cwd(), REPO):
        if root is not None and (Path(root) / p).exists():
            return (Path(root) / p).resolve()
    return (Path(base_dir or Path.cwd()) / p).resolve()


def _num(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _deep_merge(a, b):
    out = copy.deepcopy(a)
    for k, v in b.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


# ---- validation ----------------------------------------------------------------------------

def _elements(name, n):
    shape = PARAMS[name][0]
    return {"scalar": 1, "joint": n, "link": n, "twist": 6, "link3": 3 * n, "xyz": 3, "choice": 1}[shape]


def _check_field_values(field, v, count):
    """A distribution field: one finite number, or a list of `count` finite numbers."""
    if _num(v):
        return [float(v)] * count
    if isinstance(v, list) and len(v) == count and all(_num(e) for e in v):
        return [float(e) for e in v]
    raise SpecError(field, f"must be a finite number or a list of {count} finite numbers")


def _validate_param(name, d, n):
    field = f"parameters.{name}"
    if name not in PARAMS:
        raise SpecError(field, "unknown parameter (known: " + ", ".join(sorted(PARAMS)) + ")")
    if not isinstance(d, dict):
        raise SpecError(field, "must be an object with \"dist\" and its fields")
    dist = d.get("dist")
    if dist not in DISTS:
        raise SpecError(f"{field}.dist", f"must be one of {', '.join(DISTS)}")
    allowed = set(DISTS[dist]) | set(OPTIONAL.get(dist, ())) | {"dist", "per"}
    for k in d:
        if k not in allowed:
            raise SpecError(f"{field}.{k}", f"unknown field for dist {dist} (allowed: {', '.join(sorted(allowed))})")
    for k in DISTS[dist]:
        if k not in d:
            raise SpecError(f"{field}.{k}", f"required for dist {dist}")
    per = d.get("per", "element")
    if per not in ("element", "shared"):
        raise SpecError(f"{field}.per", "must be \"element\" (one draw per element) or \"shared\" (one for all)")
    shape = PARAMS[name][0]
    count = _elements(name, n)
    if shape == "choice":
        if dist not in ("choice", "fixed"):
            raise SpecError(f"{field}.dist", "must be choice or fixed (the values are names)")
        vals = d["values"] if dist == "choice" else [d["value"]]
        if not isinstance(vals, list) or not vals:
            raise SpecError(f"{field}.values", "must be a non-empty list")
        for v in vals:
            if v not in REALS:
                raise SpecError(f"{field}.values", f"{v!r}: must be one of {', '.join(REALS)}")
        if dist == "choice" and "weights" in d:
            w = d["weights"]
            if not isinstance(w, list) or len(w) != len(vals) or not all(_num(e) and e >= 0 for e in w) \
                    or sum(w) <= 0:
                raise SpecError(f"{field}.weights", "must be as many non-negative numbers as values, not all zero")
        return
    lo, hi = BOUNDS[name]
    if dist == "choice":
        vals = d["values"]
        if not isinstance(vals, list) or not vals:
            raise SpecError(f"{field}.values", "must be a non-empty list")
        for k, v in enumerate(vals):
            if not _num(v):
                raise SpecError(f"{field}.values[{k}]", "must be a finite number")
            if not lo <= v <= hi:
                raise SpecError(f"{field}.values[{k}]", f"must be in [{lo:g}, {hi:g}]")
        if "weights" in d:
            w = d["weights"]
            if not isinstance(w, list) or len(w) != len(vals) or not all(_num(e) and e >= 0 for e in w) \
                    or sum(w) <= 0:
                raise SpecError(f"{field}.weights", "must be as many non-negative numbers as values, not all zero")
        return
    vals = {k: _check_field_values(f"{field}.{k}", d[k], count) for k in DISTS[dist]}
    if dist == "fixed":
        support = [(v, v) for v in vals["value"]]
    elif dist == "normal":
        for s in vals["std"]:
            if s < 0:
                raise SpecError(f"{field}.std", "must be >= 0")
        support = [(m - 6 * s, m + 6 * s) for m, s in zip(vals["mean"], vals["std"])]
    elif dist == "uniform":
        for a, b in zip(vals["low"], vals["high"]):
            if a > b:
                raise SpecError(f"{field}.low", "must be <= high")
        support = list(zip(vals["low"], vals["high"]))
    else:  # truncnormal
        for m, s, a, b in zip(vals["mean"], vals["std"], vals["low"], vals["high"]):
            if s <= 0:
                raise SpecError(f"{field}.std", "must be > 0")
            if a >= b:
                raise SpecError(f"{field}.low", "must be < high")
            # rejection sampling: the window must hold some mass (>= 1e-4 of the normal)
            if _normal_mass(m, s, a, b) < 1e-4:
                raise SpecError(f"{field}.low", "the window [low, high] holds almost none of the normal (< 1e-4)")
        support = list(zip(vals["low"], vals["high"]))
    for a, b in support:
        if a < lo or b > hi:
            raise SpecError(field, f"values must stay in [{lo:g}, {hi:g}] (a normal: within 6 std; use truncnormal)")


def _normal_mass(m, s, a, b):
    cdf = lambda x: 0.5 * (1.0 + math.erf((x - m) / (s * math.sqrt(2.0))))  # noqa: E731
    return cdf(b) - cdf(a)


def load_scenario(spec, base_dir):
    """The base scenario (dict) of a spec, with the spec's "override" merged in."""
    sc = spec.get("scenario")
    if isinstance(sc, str):
        path = _resolve(sc, base_dir)
        try:
            scenario = json.loads(path.read_text())
        except OSError as exc:
            raise SpecError("scenario", f"cannot read {path}: {exc.strerror}") from None
        except ValueError as exc:
            raise SpecError("scenario", f"{path} does not parse: {exc}") from None
        sdir = path.parent
    elif isinstance(sc, dict):
        scenario, sdir = copy.deepcopy(sc), base_dir
    else:
        raise SpecError("scenario", "required: a scenario file (tests/scenarios/*.json) or an inline object")
    if not isinstance(scenario, dict) or not isinstance(scenario.get("run"), dict):
        raise SpecError("scenario", "must be an object with a \"run\" object (sbms-sil --scenario format)")
    ov = spec.get("override", {})
    if not isinstance(ov, dict):
        raise SpecError("override", "must be an object merged into the scenario")
    scenario = _deep_merge(scenario, ov)
    for key in ("model", "plant_model"):
        if key in scenario["run"]:
            if not isinstance(scenario["run"][key], str):
                raise SpecError(f"scenario.run.{key}", "must be a path")
            scenario["run"][key] = str(_resolve(scenario["run"][key], REPO if sdir is None else sdir))
    if "model" not in scenario["run"]:
        raise SpecError("scenario.run.model", "required")
    return scenario


def validate(spec, base_dir=None, runs_override=None):
    """Checks a whole spec; returns the normalized campaign (dict), or raises SpecError."""
    for k in spec:
        if k not in SPEC_KEYS:
            raise SpecError(k, "unknown field (known: " + ", ".join(sorted(SPEC_KEYS)) + ")")
    scenario = load_scenario(spec, base_dir)
    models = {}
    for key in ("model", "plant_model"):
        if key in scenario["run"]:
            p = scenario["run"][key]
            try:
                models[key] = json.loads(Path(p).read_text())
            except OSError as exc:
                raise SpecError(f"scenario.run.{key}", f"cannot read {p}: {exc.strerror}") from None
            except ValueError as exc:
                raise SpecError(f"scenario.run.{key}", f"{p} does not parse: {exc}") from None
            try:
                validate_model(models[key])   # what sbms-sil would refuse, before any run
            except ModelError as exc:
                raise SpecError(f"scenario.run.{key}", f"{exc} (in {p})") from None
    model = models["model"]
    plant = models.get("plant_model", model)
    if not isinstance(plant.get("links"), list) or not plant["links"]:
        raise SpecError("scenario.run.model", "the model has no links")
    n = len(plant["links"])
    runs = runs_override if runs_override is not None else spec.get("runs")
    if not isinstance(runs, int) or isinstance(runs, bool) or not 1 <= runs <= 10_000_000:
        raise SpecError("runs", "must be an integer in [1, 1e7]")
    seed = spec.get("seed")
    if not isinstance(seed, int) or isinstance(seed, bool) or not 0 <= seed < 2 ** 63:
        raise SpecError("seed", "must be an integer in [0, 2^63)")
    params = spec.get("parameters", {})
    if not isinstance(params, dict):
        raise SpecError("parameters", "must be an object: parameter name -> distribution")
    for name, d in params.items():
        _validate_param(name, d, n)
    if "gains.kv" in params and "gains.kp" not in params and "kp" not in scenario["run"]:
        raise SpecError("parameters.gains.kv", "needs gains.kp (sbms-sil: kv needs kp)")
    reqs = spec.get("requirements", [])
    if not isinstance(reqs, list):
        raise SpecError("requirements", "must be a list")
    for k, r in enumerate(reqs):
        f = f"requirements[{k}]"
        if not isinstance(r, dict):
            raise SpecError(f, "must be an object {outcome, max|min, rate}")
        for key in r:
            if key not in ("name", "outcome", "max", "min", "rate"):
                raise SpecError(f"{f}.{key}", "unknown field (name, outcome, max, min, rate)")
        if r.get("outcome") not in OUTCOMES:
            raise SpecError(f"{f}.outcome", "must be one of " + ", ".join(OUTCOMES))
        if ("max" in r) == ("min" in r):
            raise SpecError(f, "needs exactly one of max, min")
        lim = r.get("max", r.get("min"))
        if not _num(lim):
            raise SpecError(f"{f}.{'max' if 'max' in r else 'min'}", "must be a finite number")
        rate = r.get("rate", 1.0)
        if not _num(rate) or not 0.0 <= rate <= 1.0:
            raise SpecError(f"{f}.rate", "must be a number in [0, 1]")
    worst_by = spec.get("worst_by", reqs[0]["outcome"] if reqs else "err_max_rad")
    if worst_by not in OUTCOMES:
        raise SpecError("worst_by", "must be one of " + ", ".join(OUTCOMES))
    batch = spec.get("batch_size", "auto")
    if batch != "auto" and (not isinstance(batch, int) or isinstance(batch, bool) or not 1 <= batch <= 100000):
        raise SpecError("batch_size", "must be \"auto\" or an integer in [1, 100000]")
    timeout = spec.get("timeout_s", 600)
    if not _num(timeout) or timeout <= 0:
        raise SpecError("timeout_s", "must be a number > 0 (s, per run)")
    sbms_bin = spec.get("sbms_bin")
    if sbms_bin is not None and not isinstance(sbms_bin, str):
        raise SpecError("sbms_bin", "must be a path (the directory of sbms-sil, or sbms-sil itself)")
    name = spec.get("name", "campaign")
    if not isinstance(name, str) or not name:
        raise SpecError("name", "must be a non-empty string")
    return {"name": name, "description": spec.get("description", ""), "runs": runs, "seed": seed,
            "scenario": scenario, "model": model, "plant_model": plant, "n": n, "parameters": params,
            "requirements": reqs, "worst_by": worst_by, "batch_size": batch, "timeout_s": float(timeout),
            "sbms_bin": sbms_bin}


def identity(camp):
    """A hash of everything that decides the runs' results (not their number)."""
    key = {k: camp[k] for k in ("seed", "scenario", "model", "plant_model", "parameters")}
    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]


# ---- sampling ------------------------------------------------------------------------------

def run_rng(seed, index):
    """The generator of run `index`: the index-th child of SeedSequence(seed)."""
    ss = np.random.SeedSequence(entropy=seed, spawn_key=(index,))
    return ss, np.random.Generator(np.random.PCG64(ss))


def _draw(rng, d, count):
    dist = d["dist"]
    k = 1 if d.get("per", "element") == "shared" else count

    def field(key):
        v = d[key]
        return np.full(count, float(v)) if _num(v) else np.asarray(v, float)

    if dist == "fixed" and isinstance(d["value"], str):  # a name (controller.real)
        return [d["value"]] * count
    if dist == "fixed":
        out = field("value")
    elif dist == "normal":
        z = rng.standard_normal(k)
        out = field("mean") + field("std") * (np.repeat(z, count) if k == 1 else z)
    elif dist == "uniform":
        u = rng.random(k)
        u = np.repeat(u, count) if k == 1 else u
        out = field("low") + (field("high") - field("low")) * u
    elif dist == "truncnormal":
        m, s, lo, hi = field("mean"), field("std"), field("low"), field("high")
        out = np.empty(count)
        if k == 1:
            z = _trunc(rng, (lo[0] - m[0]) / s[0], (hi[0] - m[0]) / s[0])
            out = m + s * z
        else:
            for j in range(count):
                out[j] = m[j] + s[j] * _trunc(rng, (lo[j] - m[j]) / s[j], (hi[j] - m[j]) / s[j])
        out = np.clip(out, lo, hi)
    else:  # choice
        vals = d["values"]
        w = np.asarray(d.get("weights", [1.0] * len(vals)), float)
        idx = rng.choice(len(vals), size=k, p=w / w.sum())
        idx = np.repeat(idx, count) if k == 1 else idx
        return [vals[i] for i in idx]
    return [float(x) for x in out]


def _trunc(rng, a, b):
    """A standard normal draw conditioned on [a, b] (rejection; validate() bounds the cost)."""
    while True:
        z = float(rng.standard_normal())
        if a <= z <= b:
            return z


def sample(camp, index):
    """(run seed, {column: value}) of run `index`: its sbms-sil seed and drawn parameters."""
    ss, rng = run_rng(camp["seed"], index)
    run_seed = int(ss.generate_state(1, np.uint64)[0]) % SEED_MAX
    values = {}
    for name in sorted(camp["parameters"]):  # a fixed order: the spec's key order does not matter
        values[name] = _draw(rng, camp["parameters"][name], _elements(name, camp["n"]))
    return run_seed, values


def columns(camp):
    """Column names of the dispersed parameters, in table order."""
    cols = []
    for name in sorted(camp["parameters"]):
        shape = PARAMS[name][0]
        count = _elements(name, camp["n"])
        if shape in ("scalar", "choice"):
            cols.append(name)
        elif shape == "link3":
            cols += [f"{name}[{j // 3}].{'xyz'[j % 3]}" for j in range(count)]
        elif shape == "xyz":
            cols += [f"{name}.{'xyz'[j]}" for j in range(count)]
        else:
            cols += [f"{name}[{j}]" for j in range(count)]
    return cols


def flat(camp, values):
    """{column: value} of sample()'s values."""
    out = {}
    cols = iter(columns(camp))
    for name in sorted(camp["parameters"]):
        for v in values[name]:
            out[next(cols)] = v
    return out


# ---- the scenario of a run -----------------------------------------------------------------

def _fault(scenario, kind):
    for f in scenario.setdefault("faults", []):
        if f.get("type") == kind:
            return f
    f = {"type": kind}
    scenario["faults"].append(f)
    return f


def build_run(camp, index):
    """(seed, flat parameter values, scenario dict, plant model dict or None) of run index."""
    seed, values = sample(camp, index)
    sc = copy.deepcopy(camp["scenario"])
    sc["name"] = f"{camp['name']}-{index}"
    sc["seed"] = seed
    run = sc["run"]
    plant = None
    n = camp["n"]
    v = values.get
    if any(k.startswith("plant.") for k in values):
        plant = copy.deepcopy(camp["plant_model"])
        for j, link in enumerate(plant["links"]):
            if "plant.link_mass_scale" in values:
                link["mass"] = link["mass"] * v("plant.link_mass_scale")[j]
            if "plant.link_inertia_scale" in values:
                s = v("plant.link_inertia_scale")[j]
                link["inertia"] = (np.asarray(link["inertia"], float) * s).tolist()
            if "plant.link_com_offset_m" in values:
                d = np.asarray(v("plant.link_com_offset_m")[3 * j:3 * j + 3])
                link["a"] = (np.asarray(link["a"], float) + d).tolist()
                link["b"] = (np.asarray(link["b"], float) - d).tolist()
        if "plant.base_mass_scale" in values:
            plant["base"]["mass"] = plant["base"]["mass"] * v("plant.base_mass_scale")[0]
        if "plant.base_inertia_scale" in values:
            plant["base"]["inertia"] = (np.asarray(plant["base"]["inertia"], float)
                                        * v("plant.base_inertia_scale")[0]).tolist()
        plant["name"] = f"{plant.get('name', 'plant')}-run{index}"
    if any(k.startswith("payload.") for k in values):
        f = _fault(sc, "plant.payload")
        if "payload.mass_kg" in values:
            f["mass"] = v("payload.mass_kg")[0]
        if "payload.com_m" in values:
            f["com"] = v("payload.com_m")
        if "payload.inertia_kgm2" in values:
            f["inertia"] = v("payload.inertia_kgm2")[0]
        if "payload.t0_s" in values:
            f["t0"] = v("payload.t0_s")[0]
        f.setdefault("inertia", 0.0)
        if f.get("mass", 0.0) <= 0.0:
            sc["faults"].remove(f)
    if "sensor.q_noise_rad" in values or "sensor.qd_noise_rad_s" in values:
        f = _fault(sc, "sensor.noise")
        if "sensor.q_noise_rad" in values:
            f["q_sigma"] = v("sensor.q_noise_rad")
        if "sensor.qd_noise_rad_s" in values:
            f["qd_sigma"] = v("sensor.qd_noise_rad_s")
    if "sensor.q_bias_rad" in values or "sensor.qd_bias_rad_s" in values:
        f = _fault(sc, "sensor.bias")
        if "sensor.q_bias_rad" in values:
            f["q"] = v("sensor.q_bias_rad")
        if "sensor.qd_bias_rad_s" in values:
            f["qd"] = v("sensor.qd_bias_rad_s")
    for ch in ("state", "command"):
        for key in ("p_drop", "delay_s", "jitter_s"):
            name = f"transport.{ch}.{key}"
            if name in values:
                sc.setdefault("transport", {}).setdefault(ch, {})[key] = v(name)[0]
    if "init.q0_rad" in values:
        run["q0"] = v("init.q0_rad")
    if "init.qd0_rad_s" in values:
        run["qd0"] = v("init.qd0_rad_s")
    if "init.base_twist0" in values:
        run["base_twist0"] = v("init.base_twist0")
    if "goal.q_rad" in values or "goal.duration_s" in values:
        goals = sc.setdefault("goals", [])
        if not goals:
            goals.append({"t": 0.0, "q": [0.0] * n, "duration": 1.0})
        if "goal.q_rad" in values:
            goals[0]["q"] = v("goal.q_rad")
        if "goal.duration_s" in values:
            goals[0]["duration"] = v("goal.duration_s")[0]
    if "run.duration_s" in values:
        run["duration_s"] = v("run.duration_s")[0]
    if "gains.wn" in values:
        run["wn"] = v("gains.wn")[0]
    if "gains.kp" in values:
        run["kp"] = v("gains.kp")
    if "gains.kv" in values:
        run["kv"] = v("gains.kv")
    return seed, flat(camp, values), sc, plant


def task_of(camp, index):
    """What a worker needs for run index: JSON texts only (no path but the controller model's
    content travels), so a worker on another machine needs sbms-sil and nothing else."""
    seed, params, sc, plant = build_run(camp, index)
    model_text = json.dumps(camp["model"])
    sc["run"]["model"] = "@MODEL@"
    if plant is not None:
        sc["run"]["plant_model"] = "@PLANT@"
    elif "plant_model" in sc["run"]:
        plant = camp["plant_model"]
        sc["run"]["plant_model"] = "@PLANT@"
    real = params.get("controller.real", "double")
    return {"index": index, "seed": seed, "real": real, "params": params, "scenario": json.dumps(sc),
            "model": model_text, "plant": json.dumps(plant) if plant is not None else None}


def reals(camp):
    """The controller arithmetics a campaign's runs can draw ("double" unless dispersed)."""
    d = camp["parameters"].get("controller.real")
    if d is None:
        return ["double"]
    if d["dist"] == "fixed":
        return [d["value"]]
    w = d.get("weights", [1.0] * len(d["values"]))
    return sorted({v for v, wi in zip(d["values"], w) if wi > 0})


def sbms_bin_hint(camp):
    """Where workers look for sbms-sil first: the spec's sbms_bin, else $SBMS_BIN_DIR."""
    return camp["sbms_bin"] or os.environ.get("SBMS_BIN_DIR")
