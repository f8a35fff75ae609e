"""Shared test helpers: model paths and tolerances."""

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
