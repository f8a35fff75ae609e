"""The include-direction proof (tests/proofs/check_includes.py, make proof-includes) on
small trees: clean ones pass, each kind of upward or forbidden include fails naming the
file, the line and the include, and an -I flag into a layer above fails naming it."""

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SCRIPT = REPO / "tests" / "proofs" / "check_includes.py"

# a tree that follows the directions: every layer includes only what is below it
CLEAN = {
    "firmware/include/sbms/model.h": "#include <stdint.h>\n#include <math.h>\n",
    "firmware/src/model.c": '#include "sbms/model.h"\n#include "vec3.h"\n#include <stddef.h>\n',
    "firmware/src/vec3.h": "#include <float.h>\n",
    "firmware/platform/sbms_cli.h": "#include <stddef.h>\n",
    "firmware/platform/cli.c": '#include "sbms_cli.h"\n#include "sbms/model.h"\n'
                               "#include <getopt.h>\n#include <cjson/cJSON.h>\n",
    "firmware/app/controller.h": '#include "sbms/model.h"\n#include "sbms_state_t.h"\n',
    "firmware/app/controller_node.c": '#include "controller.h"\n#include "sbms_cli.h"\n'
                                      "#include <lcm/lcm.h>\n#include <sodium.h>\n#include <unistd.h>\n",
    "sim/plant.c": '#include "controller.h"\n#include "sbms_cli.h"\n#include "plant.h"\n'
                   "#include <cjson/cJSON.h>\n",
    "sim/plant.h": '#include "sbms/model.h"\n',
    "lcm_types/sbms_state_t.lcm": "package sbms; struct state_t { double t; }\n",
    "tools/host/sbms_eval_line.h": '#include "sbms/model.h"\n',
    "tools/host/eval_line.c": '#include "sbms_eval_line.h"\n#include "../../sim/plant.h"\n',
}


def _tree(tmp_path, extra=None):
    files = dict(CLEAN)
    files.update(extra or {})
    for rel, text in files.items():
        p = tmp_path / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
    return tmp_path


def _run(root, *args):
    return subprocess.run([sys.executable, str(SCRIPT), "--root", str(root), *args],
                          capture_output=True, text=True, check=False)


@pytest.mark.req("SBMS-QA-010")
def test_clean_tree_passes_with_every_include_counted(tmp_path):
    r = _run(_tree(tmp_path))
    assert r.returncode == 0, r.stderr
    # 7 files under firmware/ and 2 under sim/ (tools/ is not scanned), 23 includes in them
    assert "9 files under firmware/ and sim/, 23 includes" in r.stdout


# (file, its new text, the line number and include that must be named)
VIOLATIONS = [
    # the node reaches up into tools/ (what firmware/app did before the platform layer)
    ("firmware/app/controller_node.c", '#include "controller.h"\n#include "sbms_eval_line.h"\n',
     2, '"sbms_eval_line.h"', "tools/host/sbms_eval_line.h has it"),
    # the same by a relative path that resolves
    ("firmware/app/controller.h", '#include "../../sim/plant.h"\n', 1, '"../../sim/plant.h"', "sim"),
    # the core uses stdio, the platform, or a node
    ("firmware/src/model.c", "#include <stdio.h>\n", 1, "<stdio.h>", "libc"),
    ("firmware/src/model.c", '#include "sbms/model.h"\n#include "sbms_cli.h"\n', 2, '"sbms_cli.h"',
     "firmware/platform/sbms_cli.h has it"),
    ("firmware/include/sbms/model.h", "#include <stdlib.h>\n", 1, "<stdlib.h>", "libc"),
    # the platform includes a node, or LCM
    ("firmware/platform/cli.c", '#include "sbms_cli.h"\n#include "../app/controller.h"\n', 2,
     '"../app/controller.h"', "firmware/app"),
    ("firmware/platform/cli.c", "#include <lcm/lcm.h>\n", 1, "<lcm/lcm.h>", "lcm"),
    # a node includes a library that is not one of its own, or cJSON directly
    ("firmware/app/controller_node.c", "#include <zmq.h>\n", 1, "<zmq.h>", "nothing"),
    ("firmware/app/controller_node.c", "#include <cjson/cJSON.h>\n", 1, "<cjson/cJSON.h>", "cjson"),
    # the plant includes a tool's header
    ("sim/plant.c", '#include "plant.h"\n#include "../tools/host/sbms_eval_line.h"\n', 2,
     '"../tools/host/sbms_eval_line.h"', "tools"),
    # a generated LCM name with no .lcm behind it
    ("firmware/app/controller.h", '#include "sbms_nosuch_t.h"\n', 1, '"sbms_nosuch_t.h"', "nothing"),
]


@pytest.mark.req("SBMS-QA-010")
@pytest.mark.parametrize("rel,text,line,inc,what", VIOLATIONS,
                         ids=[f"{v[0]}:{v[3]}" for v in VIOLATIONS])
def test_include_against_the_direction_fails_naming_file_line_and_include(tmp_path, rel, text,
                                                                          line, inc, what):
    r = _run(_tree(tmp_path, {rel: text}))
    assert r.returncode == 1, r.stdout
    bad = [ln.strip() for ln in r.stderr.splitlines()[1:]]
    assert len(bad) == 1, r.stderr
    assert bad[0].startswith(f"{rel}:{line}: includes {inc} ("), bad[0]
    assert what in bad[0]


@pytest.mark.req("SBMS-QA-010")
def test_file_under_firmware_outside_the_layers_fails(tmp_path):
    r = _run(_tree(tmp_path, {"firmware/misc/x.c": "#include <stdint.h>\n"}))
    assert r.returncode == 1
    assert "firmware/misc/x.c: not in a layer" in r.stderr


@pytest.mark.req("SBMS-QA-010")
def test_include_flag_into_a_layer_above_fails_and_is_used_to_resolve(tmp_path):
    root = _tree(tmp_path)
    ok = _run(root, "--cflags", "firmware/app=-Wall -Ifirmware/include -Ifirmware/platform -Ifirmware/app")
    assert ok.returncode == 0, ok.stderr
    # -Itools/host on the node: the flag itself fails, and so does an include it would find
    bad = _run(_tree(tmp_path, {"firmware/app/controller_node.c": '#include "sbms_eval_line.h"\n'}),
               "--cflags", "firmware/app=-Ifirmware/include -Ifirmware/platform -Ifirmware/app",
               "--cflags", "firmware/app=-I tools/host")
    assert bad.returncode == 1
    lines = [ln.strip() for ln in bad.stderr.splitlines()[1:]]
    assert len(lines) == 2, bad.stderr
    assert lines[0].startswith(f"firmware/app: compiled with -I{root / 'tools/host'} (tools)")
    assert lines[1].startswith('firmware/app/controller_node.c:1: includes "sbms_eval_line.h" '
                               "(tools/host/sbms_eval_line.h, tools)")


@pytest.mark.req("SBMS-QA-010")
def test_repository_follows_the_directions():
    r = _run(REPO)
    assert r.returncode == 0, r.stderr
    assert " files under firmware/ and sim/, " in r.stdout
