"""Bad input and logs: sbms-eval's memory report, the loggers' write checks and drain,
sequence gaps in the logger's summary, and `python -m sbms_tools.sil`'s option checks."""

import json
import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sbms_tools import REPO_ROOT, rig, sil

BIN = REPO_ROOT / "build" / "host" / "bin"
TABLE1 = REPO_ROOT / "models" / "table1.json"
GOOD = b'{"q":[0,0,0,0,0,0]}\n'


# ---- sbms-eval: out of memory is reported as such -----------------------------------------

def _eval_limited(limit_bytes, data):
    def pre():
        resource.setrlimit(resource.RLIMIT_AS, (limit_bytes, limit_bytes))
    r = subprocess.run([BIN / "sbms-eval", "--model", TABLE1], input=data, capture_output=True,
                       preexec_fn=pre, timeout=30)
    return r.returncode, r.stdout.decode().splitlines()


def test_eval_reports_out_of_memory_on_a_line_not_invalid_json():
    # arrange: the smallest address-space limit (16 kB steps) under which a good line is
    # evaluated, then a line within the length limit whose parse tree needs ~2 MB more
    # (21 000 empty arrays: one cJSON node each)
    lo, hi = 1 << 20, 256 << 20
    while hi - lo > 16384:
        mid = (lo + hi) // 2
        if _eval_limited(mid, GOOD)[0] == 0:
            hi = mid
        else:
            lo = mid
    heavy = b'{"q":[' + b",".join([b"[]"] * 21000) + b"]}\n"
    assert len(heavy) < 65536

    rc, lines = _eval_limited(hi, GOOD + heavy + GOOD)

    # the heavy line: out of memory, said so; the lines around it still evaluated
    assert rc == 1
    assert len(lines) == 3
    assert lines[1] == '{"error":"out of memory"}'
    assert "Hstar" in json.loads(lines[0]) and "Hstar" in json.loads(lines[2])
    # and with memory enough it is the size error it really is
    rc, lines = _eval_limited(hi + (16 << 20), GOOD + heavy)
    assert json.loads(lines[1])["error"] == "q: wrong size (expected 6 numbers, got 21000)"
