"""Shared test helpers: model paths, small model sources and tolerances."""

import glob

import numpy as np

from sbms_tools import MODELS_DIR
from sbms_tools.model import load

MODEL_FILES = sorted(glob.glob(str(MODELS_DIR / "*.json")))
MODEL_IDS = [f.rsplit("/", 1)[-1][:-5] for f in MODEL_FILES]


def model(name):
    """A model from models/ by name (without .json)."""
    return load(MODELS_DIR / f"{name}.json")


def rel(a, b):
    """Norm-wise relative difference ||a - b||_inf / ||b||_inf (largest absolute entry)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def random_state(m, rng):
    """q ~ U[-pi, pi]^n, qd ~ U[-1, 1]^n."""
    return rng.uniform(-np.pi, np.pi, m.n), rng.uniform(-1.0, 1.0, m.n)


def two_links():
    """The source (a dict) of a small valid two-link model, to edit in tests of the loaders."""
    return {"name": "two",
            "base": {"mass": 50, "inertia": [[5, 0, 0], [0, 5, 0], [0, 0, 5]], "b": [0, 0, 0.5]},
            "links": [{"mass": 5, "inertia": [[1, 0, 0], [0, 1, 0], [0, 0, 0.1]], "axis": [0, 0, 1],
                       "a": [0, 0, 0.5], "b": [0, 0, 0.5], "limits": {"q": [-3, 3], "qd": 1, "tau": 10}},
                      {"mass": 5, "inertia": [[1, 0, 0], [0, 1, 0], [0, 0, 0.1]], "axis": [0, 2, 0],
                       "a": [0, 0, 0.5], "b": [0, 0, 0.5]}]}


def two_links_with(where, key, value):
    """two_links() with src[where...][key] = value (where: the keys and indices down to it)."""
    src = two_links()
    obj = src
    for w in where:
        obj = obj[w]
    obj[key] = value
    return src
