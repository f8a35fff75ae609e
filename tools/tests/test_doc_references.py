"""Every document reference in the repository resolves inside it (tools/sbms_tools/doc_refs.py).

The scanner is first run on a small synthetic repository whose good and broken references
are known, then on this repository, where it must find nothing. The sample texts are
written with @MD@ for the suffix and @OLD@ for the old design document's name, so that the
scan of this file does not see them as references. Then docs/design.md is held to the code
where the code has a list: the sbms-eval keys, the LCM types and channels, the make targets.
"""

import json
import re
import subprocess
import sys

import pytest

from sbms_tools import REPO_ROOT, doc_refs, reference


def write(root, rel, text):
    p = root / rel
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(text.replace("@MD@", ".md").replace("@OLD@", "DES" + "IGN"), encoding="utf-8")


DESIGN_MD = """# Design

## 1. Data flow
text
## 5. `sbms-eval`: the core as a command
## Task space: J\\*_I and J̇\\* q̇
## Notes
## Notes
```sh
# 9. Not a heading (inside a fence)
```
"""

README_MD = """# Sample
Good: [design](docs/design@MD@#1-data-flow), docs/design@MD@#5-sbms-eval-the-core-as-a-command,
[same file](#sample), docs/design@MD@#notes-1, [fig](docs/fig.png), [web](https://example.org/x@MD@#y).
Skipped: build/report/report@MD@, `$(OUT)/matrix@MD@`, OUT/rt@MD@, runs/<name>/x@MD@, report@MD@.
Broken: [gone](docs/gone@MD@)
Broken: docs/design@MD@#2-conventions
Broken: [no such section here](#nowhere)
Broken: docs/design@MD@#9-not-a-heading-inside-a-fence
"""

C_FILE = """/* The model format: docs/design@MD@#1-data-flow (good), models/README@MD@ (broken) */
/* the order of @OLD@@MD@ section 5 (broken) */
"""

PY_FILE = '''"""Good: README@MD@ resolves in a parent directory. Broken: the @OLD@ contract."""
'''


@pytest.fixture
def sample(tmp_path):
    write(tmp_path, "docs/design.md", DESIGN_MD)
    write(tmp_path, "docs/fig.png", "")
    write(tmp_path, "README.md", README_MD)
    write(tmp_path, "src/x.c", C_FILE)
    write(tmp_path, "tools/pkg/y.py", PY_FILE)
    write(tmp_path, "build/report/report.md", "# not scanned: [x](nowhere@MD@)")
    return tmp_path


@pytest.mark.req("SBMS-QA-012")
def test_scanner_finds_exactly_the_broken_references_of_a_sample(sample):
    found = {(f, line, ref) for f, line, ref, _ in doc_refs.check(sample)}
    assert found == {
        ("README.md", 5, "docs/gone.md"),  # doc-refs: ignore
        ("README.md", 6, "docs/design.md#2-conventions"),
        ("README.md", 7, "#nowhere"),
        ("README.md", 8, "docs/design.md#9-not-a-heading-inside-a-fence"),  # doc-refs: ignore
        ("src/x.c", 1, "models/README.md"),
        ("src/x.c", 2, "DESIGN.md se"),  # doc-refs: ignore
        ("tools/pkg/y.py", 1, "DESIGN contr"),  # doc-refs: ignore
    }


@pytest.mark.req("SBMS-QA-012")
def test_scanner_reasons_name_the_missing_document_or_section(sample):
    why = {(f, line): reason for f, line, _, reason in doc_refs.check(sample)}
    assert why[("README.md", 5)] == "no such document in the repository: docs/gone.md"  # doc-refs: ignore
    assert why[("README.md", 6)] == "no section #2-conventions in docs/design.md"
    assert why[("README.md", 7)] == "no section #nowhere in README.md"
    assert why[("src/x.c", 2)] == "the design document is docs/design.md"


@pytest.mark.req("SBMS-QA-012")
def test_scanner_passes_a_sample_without_broken_references(sample):
    write(sample, "README.md", README_MD.split("Broken:")[0])
    write(sample, "src/x.c", "/* docs/design@MD@#task-space-j_i-and-j̇-q̇ */\n")
    write(sample, "tools/pkg/y.py", '"""See README@MD@ and ../../docs/design@MD@#notes."""\n')
    assert doc_refs.check(sample) == []


@pytest.mark.req("SBMS-QA-012")
@pytest.mark.parametrize("heading, anchor", [
    # anchors as GitHub renders them for these headings of this repository's documents
    ("1. Data flow", "1-data-flow"),
    ("5. `sbms-eval`: the core as a command", "5-sbms-eval-the-core-as-a-command"),
    ("The controller (`controller.h`)", "the-controller-controllerh"),
    ("table1: the structure chosen for the paper's system", "table1-the-structure-chosen-for-the-papers-system"),
    ("Health (`sbms.health_t` on `<prefix>SBMS_HEALTH`) — a new channel",
     "health-sbmshealth_t-on-prefixsbms_health--a-new-channel"),
    ("Task space: inertial end-effector pose, J\\*_I, J̇\\* q̇ and resolved acceleration",
     "task-space-inertial-end-effector-pose-j_i-j̇-q̇-and-resolved-acceleration"),
    ("Compiled-in models (for a flight build)", "compiled-in-models-for-a-flight-build"),
    ("**Bold** and _emphasis_ with snake_case", "bold-and-emphasis-with-snake_case"),
    ("A [link](x.md) and <b>html</b>", "a-link-and-html"),
])
def test_slugify_gives_githubs_anchors(heading, anchor):
    assert doc_refs.slugify(heading) == anchor


@pytest.mark.req("SBMS-QA-012")
def test_every_document_reference_in_the_repository_resolves():
    problems = doc_refs.check(REPO_ROOT)
    assert problems == [], "broken document references:\n" + "\n".join(
        f"{f}:{line}: {ref}: {why}" for f, line, ref, why in problems)


# ---- docs/design.md states the interfaces as the code has them --------------------------

def design_section(number):
    """The text of section `number` of docs/design.md (from its heading to the next one)."""
    text = (REPO_ROOT / "docs" / "design.md").read_text(encoding="utf-8")
    parts = re.split(r"^## (\d+)\. .*$", text, flags=re.M)
    sections = {int(parts[i]): parts[i + 1] for i in range(1, len(parts), 2)}
    return sections[number]


def refeval_keys(line):
    """The keys, in order, of the reference protocol's answer to one input line."""
    r = subprocess.run([sys.executable, "-m", "sbms_tools.refeval", "--model",
                        str(REPO_ROOT / "models" / "table1.json")],
                       input=line + "\n", capture_output=True, text=True, check=True)
    return list(json.loads(r.stdout))


@pytest.mark.req("SBMS-QA-013")
def test_design_states_the_sbms_eval_output_keys_in_order():
    sec = design_section(5)
    out = sec.split("- output, in this order:", 1)[1].split("\n- ", 1)[0]
    documented = re.findall(r'"(\w+)":\[', out)
    pose = sec.split("four more keys follow:", 1)[1].split("\n- ", 1)[0]
    documented_pose = re.findall(r"`(\w+)`", pose)
    q = "[0.1,0.2,0.3,0.4,0.5,0.6]"
    assert documented == refeval_keys('{"q":%s}' % q)
    assert documented + documented_pose == refeval_keys(
        '{"q":%s,"base_pose":[0,0,0,1,0,0,0]}' % q)
    assert documented == list(reference.EVAL_KEYS)


@pytest.mark.req("SBMS-QA-013")
def test_design_names_every_lcm_type_with_a_channel_the_nodes_use():
    table = [row.split("|")[1:-1] for row in design_section(6).splitlines()
             if row.startswith("| `SBMS_")]
    documented = {c.strip().strip("`"): t.strip().strip("`") for c, t, *_ in table}
    types = set()
    for p in (REPO_ROOT / "lcm_types").glob("*.lcm"):
        text = p.read_text(encoding="utf-8")
        pkg = re.search(r"^package\s+(\w+);", text, re.M).group(1)
        types |= {f"{pkg}.{s}" for s in re.findall(r"^struct\s+(\w+)", text, re.M)}
    assert sorted(documented.values()) == sorted(types)
    # every channel is a name the nodes put behind their prefix
    sources = "".join(p.read_text(encoding="utf-8", errors="replace")
                      for d in ("firmware", "sim", "tools/ground", "tools/host")
                      for p in (REPO_ROOT / d).rglob("*.c"))
    for channel in documented:
        assert f'"{channel}"' in sources, channel


@pytest.mark.req("SBMS-QA-013")
def test_design_names_only_make_targets_that_exist():
    rows = [row for row in design_section(7).splitlines() if row.startswith("| `make")]
    named = {m for row in rows for m in re.findall(r"`make ([\w-]+)", row.split("|")[1])}
    makefiles = [REPO_ROOT / "Makefile", *REPO_ROOT.glob("mk/*.mk"), *REPO_ROOT.glob("*/*.mk"),
                 *REPO_ROOT.glob("*/*/*.mk")]
    declared = set()
    for p in makefiles:
        for m in re.finditer(r"^([\w -]+?)\s*::?(?!=)", p.read_text(encoding="utf-8"), re.M):
            declared |= set(m.group(1).split())
    assert len(named) >= 20
    assert named - declared == set()
