"""Makes sbms_tools importable and repository paths independent of the working directory."""

import os
import sys
from pathlib import Path

# small matrices: BLAS threads only cost time
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

TOOLS_DIR = Path(__file__).resolve().parent
if str(TOOLS_DIR) not in sys.path:
    sys.path.insert(0, str(TOOLS_DIR))
# subprocesses started by the tests (python3 -m sbms_tools...) find the package too
os.environ["PYTHONPATH"] = os.pathsep.join(
    [str(TOOLS_DIR)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])
