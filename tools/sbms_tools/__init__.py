"""sbms_tools: the numpy reference model of the free-floating manipulator and its tools.

Modules:
  model      load and validate a models/*.json file (docs/design.md#3-model-files)
  reference  the independent reference model that follows the seed paper's eqs. (1)-(7)
  refeval    the reference as a line-oriented command with the sbms-eval protocol
  compare    the C core (sbms-eval) against the reference on random samples
  model_c    a model file as a compiled-in C model for a flight build
"""

import os
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]
"""The repository root: tools/sbms_tools/ is two levels below it."""

MODELS_DIR = REPO_ROOT / "models"
"""Where the model files live."""

BIN_DIR = Path(os.environ.get("SBMS_BIN_DIR") or REPO_ROOT / "build" / "host" / "bin")
"""The host programs: $SBMS_BIN_DIR, or the host build's (`make coverage` points it at its own)."""

GEN_PY = Path(os.environ.get("SBMS_GEN_PY") or REPO_ROOT / "build" / "host" / "gen" / "py")
"""The lcm-gen Python types: $SBMS_GEN_PY, or the host build's."""

DEFAULT_EVAL = BIN_DIR / "sbms-eval"
"""Where the host build puts the core's evaluation command."""
