"""The requirements trace: docs/requirements.md against the tests, both ways.

    python -m sbms_tools.trace [--root DIR] [--md FILE] [--json FILE] [--quiet]

Reads the requirements (the table rows `| SBMS-<AREA>-<NNN> | text | method | record |` of
docs/requirements.md) and the IDs every test names (docs/requirements.md, "How a test
names what it verifies"):
  - CMocka tests/test_*.c: `/* Verifies: ID, ID */` on the line directly above
    `static void test_...(void **state)`;
  - fuzz targets tests/fuzz/fuzz_*.c: the same comment directly above LLVMFuzzerTestOneInput;
  - pytest tools/tests/test_*.py: `@pytest.mark.req("ID", ...)` on the test function (or a
    module-level `pytestmark` holding one, for every test of the file);
  - fault scenarios tests/scenarios/*.json: a top-level "verifies" list.
Fails (exit 1), with one line per gap naming the file, line and test, when:
  - a test names no requirement;
  - a test names an ID that docs/requirements.md does not define;
  - a requirement verified by test has no test;
  - an analysis or inspection requirement has no record.
Writes the matrix (requirement -> tests, then test -> requirements) as Markdown (--md)
and JSON (--json). Exit 2 for an unreadable or malformed requirements file.
"""

import argparse
import ast
import json
import re
import sys
from pathlib import Path

from sbms_tools import REPO_ROOT

ID_RE = re.compile(r"SBMS-[A-Z]+-[0-9]{3}")
ROW_RE = re.compile(r"^\|\s*(SBMS-[A-Z]+-[0-9]{3})\s*\|(.*)\|\s*$")
C_TEST_RE = re.compile(r"^\s*static\s+void\s+(test_\w+)\s*\(\s*void\s*\*\*\s*\w*\s*\)")
C_FUZZ_RE = re.compile(r"^\s*int\s+LLVMFuzzerTestOneInput\s*\(")
C_TAG_RE = re.compile(r"^\s*/\*\s*Verifies:\s*(.*?)\s*\*/\s*$")
METHODS = ("test", "analysis", "inspection", "withdrawn")


class TraceError(ValueError):
    """A requirements file that cannot be read (the message names it)."""


def load_requirements(path):
    """{id: {"text", "method", "record", "line"}} from the requirement table rows."""
    try:
        lines = Path(path).read_text().splitlines()
    except OSError as e:
        raise TraceError(f"{path}: cannot read: {e}") from e
    reqs = {}
    for no, line in enumerate(lines, 1):
        m = ROW_RE.match(line)
        if not m:
            continue
        rid, rest = m.group(1), [c.strip() for c in m.group(2).split("|")]
        if len(rest) != 3:
            raise TraceError(f"{path}:{no}: {rid}: a row needs 4 cells (ID, requirement, method, record)")
        text, method, record = rest
        if method not in METHODS:
            raise TraceError(f"{path}:{no}: {rid}: method must be one of {', '.join(METHODS)}, not {method!r}")
        if rid in reqs:
            raise TraceError(f"{path}:{no}: {rid} is defined twice (first on line {reqs[rid]['line']})")
        reqs[rid] = {"text": text, "method": method, "record": record, "line": no}
    if not reqs:
        raise TraceError(f"{path}: no requirement rows (| SBMS-AREA-NNN | text | method | record |)")
    return reqs


def _ids(text):
    return ID_RE.findall(text)


def c_tests(path, root):
    """[(test name, line, [ids] or None)] of one C file (CMocka tests, a fuzz target)."""
    out = []
    lines = Path(path).read_text().splitlines()
    rel = Path(path).resolve().relative_to(root).as_posix()
    for i, line in enumerate(lines):
        m = C_TEST_RE.match(line)
        fuzz = C_FUZZ_RE.match(line) and ";" not in line      # the definition, not a prototype
        name = m.group(1) if m else ("LLVMFuzzerTestOneInput" if fuzz else None)
        if name is None:
            continue
        tag = C_TAG_RE.match(lines[i - 1]) if i > 0 else None
        out.append((f"{rel}::{name}", i + 1, _ids(tag.group(1)) if tag else None))
    return out


def _req_marks(decorators):
    """IDs of the pytest.mark.req(...) decorators (None if there is none)."""
    ids = None
    for d in decorators:
        if isinstance(d, ast.Call) and isinstance(d.func, ast.Attribute) and d.func.attr == "req":
            ids = (ids or []) + [a.value for a in d.args if isinstance(a, ast.Constant) and isinstance(a.value, str)]
    return ids


def py_tests(path, root):
    """[(test name, line, [ids] or None)] of one pytest file."""
    tree = ast.parse(Path(path).read_text(), filename=str(path))
    rel = Path(path).resolve().relative_to(root).as_posix()
    module_ids = None
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "pytestmark" for t in node.targets):
            v = node.value
            marks = v.elts if isinstance(v, (ast.List, ast.Tuple)) else [v]
            module_ids = _req_marks(marks)
    out = []

    def visit(body, prefix):
        for node in body:
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.name.startswith("test"):
                ids = _req_marks(node.decorator_list)
                if module_ids is not None:
                    ids = (ids or []) + module_ids
                out.append((f"{rel}::{prefix}{node.name}", node.lineno, ids))
            elif isinstance(node, ast.ClassDef) and node.name.startswith("Test"):
                visit(node.body, f"{prefix}{node.name}::")
    visit(tree.body, "")
    return out


def scenario_tests(path, root):
    rel = Path(path).resolve().relative_to(root).as_posix()
    try:
        doc = json.loads(Path(path).read_text())
    except ValueError:
        return [(rel, 1, None)]
    v = doc.get("verifies") if isinstance(doc, dict) else None
    ids = [x for x in v if isinstance(x, str)] if isinstance(v, list) else None
    return [(rel, 1, ids)]


def collect_tests(root):
    """Every test of the repository: [(name, line, ids or None)]."""
    root = Path(root).resolve()
    tests = []
    for p in sorted((root / "tests").glob("test_*.c")):
        tests += c_tests(p, root)
    for p in sorted((root / "tests" / "fuzz").glob("fuzz_*.c")):
        tests += c_tests(p, root)
    for p in sorted((root / "tools" / "tests").glob("test_*.py")):
        tests += py_tests(p, root)
    for p in sorted((root / "tests" / "scenarios").glob("*.json")):
        tests += scenario_tests(p, root)
    return tests


def _hint(name):
    if name.endswith(".json"):
        return 'add a top-level "verifies": ["SBMS-..."]'
    if ".py::" in name:
        return 'add @pytest.mark.req("SBMS-...") directly above it'
    return 'add /* Verifies: SBMS-... */ on the line directly above it'


def trace(reqs, tests):
    """(gaps, by_req, by_test): gap messages; requirement -> tests; test -> ids."""
    gaps, by_req, by_test = [], {r: [] for r in reqs}, {}
    for name, line, ids in tests:
        file, _, test = name.partition("::")
        where = f"{file}:{line}: {test or file}"
        if not ids:
            gaps.append(f"trace: {where} names no requirement ({_hint(name)})")
            by_test[name] = []
            continue
        by_test[name] = ids
        for rid in ids:
            if rid not in reqs:
                gaps.append(f"trace: {where} names {rid}, which docs/requirements.md does not define")
            else:
                by_req[rid].append(name)
    for rid, r in reqs.items():
        if r["method"] == "test" and not by_req[rid]:
            gaps.append(f"trace: {rid} (verified by test) has no test naming it")
        if r["method"] in ("analysis", "inspection") and not r["record"]:
            gaps.append(f"trace: {rid} (verified by {r['method']}) has no record")
    return gaps, by_req, by_test


def matrix_md(reqs, by_req, by_test):
    n_tests = len(by_test)
    rows = [f"{len(reqs)} requirements, {n_tests} tests "
            f"({sum(1 for t in by_test if by_test[t])} tracing to a requirement).", "",
            "| requirement | method | verified by |", "| --- | --- | --- |"]
    for rid, r in reqs.items():
        ver = [f"`{t}`" for t in by_req[rid]]
        if r["record"]:
            ver.append(r["record"])
        rows.append(f"| {rid} | {r['method']} | {'<br>'.join(ver) if ver else '**none**'} |")
    rows += ["", "| test | requirements |", "| --- | --- |"]
    for t, ids in by_test.items():
        rows.append(f"| `{t}` | {', '.join(ids) if ids else '**none**'} |")
    return "\n".join(rows) + "\n"


def run(root=REPO_ROOT):
    """(reqs, gaps, by_req, by_test) of the repository at ROOT."""
    root = Path(root)
    reqs = load_requirements(root / "docs" / "requirements.md")
    gaps, by_req, by_test = trace(reqs, collect_tests(root))
    return reqs, gaps, by_req, by_test


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m sbms_tools.trace", description=__doc__.split("\n\n")[0])
    ap.add_argument("--root", default=str(REPO_ROOT), help="the repository (default: this one)")
    ap.add_argument("--md", help="write the matrix as Markdown here")
    ap.add_argument("--json", help="write the matrix as JSON here")
    ap.add_argument("--quiet", action="store_true", help="only the gaps and the one-line result")
    a = ap.parse_args(argv)
    try:
        reqs, gaps, by_req, by_test = run(a.root)
    except (TraceError, SyntaxError) as e:
        print(f"trace: {e}", file=sys.stderr)
        return 2
    for path, text in ((a.md, lambda: matrix_md(reqs, by_req, by_test)),
                       (a.json, lambda: json.dumps({"requirements": reqs, "by_requirement": by_req,
                                                    "by_test": by_test, "gaps": gaps}, indent=1) + "\n")):
        if path:
            Path(path).parent.mkdir(parents=True, exist_ok=True)
            Path(path).write_text(text())
    for g in gaps:
        print(g, file=sys.stderr)
    n_traced = sum(1 for t in by_test if by_test[t])
    verdict = "FAILED" if gaps else "passed"
    print(f"trace: {verdict}: {len(reqs)} requirements, {len(by_test)} tests ({n_traced} traced), "
          f"{len(gaps)} gaps", file=sys.stderr if gaps else sys.stdout)
    return 1 if gaps else 0


if __name__ == "__main__":
    sys.exit(main())
