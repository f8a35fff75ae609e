"""Document references that must resolve inside the repository.

Scans the repository's text files (markdown, C and headers, Python, make fragments, shell;
not build/, runs/, .venv/, .git/) for references to documents and reports each one that
names a document the repository does not contain, or a section anchor that the document
does not have:

  - markdown links `[text](target)` and `[text](target#anchor)` in markdown files (any
    relative target: a document, a figure, a directory; `#anchor` alone is a section of
    the same file);
  - paths of documents anywhere: `docs/design.md`, `models/README.md`, `README.md`,
    `docs/design.md#3-model-files` (a bare name other than README.md only with an anchor:
    a bare `report.md` is usually a file a program writes);
  - the design document's old name (the upper-case word, alone or with `.md`, `§N`,
    `'s`), which is not in the repository: the design is docs/design.md.

A line that contains `doc-refs: ignore` is not scanned (a sample of a broken reference).

A path is looked up relative to the repository root, then relative to the referring
file's directory and its parents (a markdown link only relative to its file, as GitHub
does). Paths under build/ or runs/, with a make or shell variable, a `<placeholder>` or
a glob, under an upper-case placeholder directory (OUT/, DIR/), and absolute paths are
outputs or patterns, not documents, and are skipped.
Anchors are computed from the target's headings as GitHub does: the heading's text
(markdown emphasis, code spans and links reduced to their text) lower-cased, every
character other than a letter, digit, `_`, `-` or space removed, spaces turned into `-`,
and `-1`, `-2`, ... appended to repeated ones. Headings inside fenced code blocks are not
headings.

Command line:  python -m sbms_tools.doc_refs [ROOT]   (exit status 1 with one line per
broken reference: FILE:LINE: reference: reason)
"""

import argparse
import os
import re
import sys
import unicodedata
from pathlib import Path

SKIP_DIRS = {".git", "build", ".venv", "runs", "__pycache__", "node_modules", ".pytest_cache"}
"""Directories that are not the repository's own text (build outputs, runs, the venv)."""

TEXT_SUFFIXES = {".md", ".c", ".h", ".py", ".mk", ".sh", ".in"}
"""Suffixes of the files scanned; `Makefile` is scanned too."""

TEXT_NAMES = {"Makefile"}

MD_LINK = re.compile(r"!?\[(?:[^\]\\]|\\.)*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
"""A markdown link or image; group 1 is the target."""

DOC_PATH = re.compile(r"(?<![\w./$(){}<>*@:~-])((?:[\w.-]+/)*[\w.-]*\w\.md)"
                      r"(#[\w\u0300-\u036f-]+)?(?![\w/])")
"""A document path with an optional anchor, not part of a longer path, variable or URL."""

OLD_DESIGN = re.compile(r"\bDESIGN\b(?!_)")  # doc-refs: ignore
"""The old name of the design document, as a word (with .md, a section sign, 's, ...)."""

IGNORE = "doc-refs: ignore"  # doc-refs: ignore

FENCE = re.compile(r"^\s*(```|~~~)")
HEADING = re.compile(r"^ {0,3}(#{1,6})\s+(.*?)\s*#*\s*$")


def slugify(text):
    """GitHub's anchor of a heading's markdown text."""
    parts = re.split(r"(`+)(.+?)\1", text)          # code spans are literal text
    out = []
    for i in range(0, len(parts), 3):
        t = parts[i]
        t = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", t)    # links and images: their text
        t = re.sub(r"<[^>]+>", "", t)                        # inline HTML tags
        # emphasis with _ (paired, not inside a word; * is punctuation and goes anyway)
        t = re.sub(r"(?<![\w\\])(__?)(?=\S)(.+?)(?<=\S)(?<!\\)\1(?!\w)", r"\2", t)
        t = re.sub(r"\\(.)", r"\1", t)                       # backslash escapes
        out.append(t)
        if i + 2 < len(parts):
            out.append(parts[i + 2])
    t = "".join(out).strip().lower()
    t = "".join(ch for ch in t if ch.isalnum() or ch in "_- " or _is_mark(ch))
    return t.replace(" ", "-")


def _is_mark(ch):
    """Combining marks (q̇) stay in GitHub's anchors."""
    return unicodedata.category(ch).startswith("M")


def anchors(md_text):
    """The set of anchors of a markdown text's headings (duplicates numbered as GitHub does)."""
    seen = {}
    out = set()
    in_fence = None
    for line in md_text.splitlines():
        m = FENCE.match(line)
        if m:
            if in_fence is None:
                in_fence = m.group(1)
            elif m.group(1) == in_fence:
                in_fence = None
            continue
        if in_fence is not None:
            continue
        h = HEADING.match(line)
        if not h:
            continue
        slug = slugify(h.group(2))
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f"{slug}-{n}")
    # explicit HTML anchors
    for m in re.finditer(r"<a\s+(?:name|id)=\"([^\"]+)\"", md_text):
        out.add(m.group(1))
    return out


def text_files(root):
    """The repository's text files to scan, sorted, as paths relative to root."""
    root = Path(root)
    found = []
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = sorted(d for d in dirnames if d not in SKIP_DIRS)
        for name in filenames:
            p = Path(dirpath) / name
            if p.suffix in TEXT_SUFFIXES or name in TEXT_NAMES:
                found.append(p.relative_to(root))
    return sorted(found)


def _skipped_path(path):
    """Outputs, patterns and placeholders: not documents of the repository."""
    return (path.startswith(("build/", "runs/", "/", "~"))
            or any(c in path for c in "$*<>{}")
            or any(re.fullmatch(r"[A-Z][A-Z_]*", part) for part in path.split("/")[:-1]))


class Checker:
    """Resolves references against one repository root, caching the anchors of each document."""

    def __init__(self, root):
        self.root = Path(root).resolve()
        self._anchors = {}

    def anchors_of(self, path):
        if path not in self._anchors:
            self._anchors[path] = anchors(path.read_text(encoding="utf-8", errors="replace"))
        return self._anchors[path]

    def resolve(self, ref_file, target, md_link):
        """The existing path target names from ref_file (relative to root), or None."""
        here = (self.root / ref_file).parent
        if md_link:
            candidates = [here / target]
        else:
            candidates = [self.root / target]
            d = here
            while True:
                candidates.append(d / target)
                if d == self.root or self.root not in d.parents:
                    break
                d = d.parent
        for c in candidates:
            try:
                c = c.resolve()
            except OSError:
                continue
            if c.exists() and (c == self.root or self.root in c.parents):
                return c
        return None

    def check_target(self, ref_file, target, anchor, md_link):
        """None if target (with anchor, or None) resolves, else the reason it does not."""
        if target:
            path = self.resolve(ref_file, target, md_link)
            if path is None:
                return f"no such document in the repository: {target}"
        else:
            path = (self.root / ref_file).resolve()
        if anchor:
            if path.is_dir() or path.suffix != ".md":
                return f"an anchor into a file that is not markdown: {target}"
            if anchor not in self.anchors_of(path):
                return f"no section #{anchor} in {path.relative_to(self.root)}"
        return None

    def check_file(self, rel):
        """The broken references of one file: a list of (line, reference, reason)."""
        text = (self.root / rel).read_text(encoding="utf-8", errors="replace")
        is_md = rel.suffix == ".md"
        problems = []
        for lineno, line in enumerate(text.splitlines(), 1):
            if IGNORE in line:
                continue
            spans = []
            if is_md:
                for m in MD_LINK.finditer(line):
                    spans.append(m.span())
                    target = m.group(1)
                    if re.match(r"^[a-zA-Z][a-zA-Z0-9+.-]*:", target):   # http:, mailto:, ...
                        continue
                    path, _, anchor = target.partition("#")
                    if path and _skipped_path(path):
                        continue
                    why = self.check_target(rel, path, anchor or None, md_link=True)
                    if why:
                        problems.append((lineno, target, why))
            for m in DOC_PATH.finditer(line):
                if any(a <= m.start() < b for a, b in spans):
                    continue                        # a link target, already checked
                path, anchor = m.group(1), (m.group(2) or "")[1:] or None
                if _skipped_path(path):
                    continue
                if "/" not in path and path != "README.md" and not anchor:
                    continue                        # a file a program writes (report.md)
                if OLD_DESIGN.search(path):
                    continue                        # reported below, once
                if line[m.end():m.end() + 1] == "(":
                    continue
                why = self.check_target(rel, path, anchor, md_link=False)
                if why:
                    problems.append((lineno, m.group(0), why))
            for m in OLD_DESIGN.finditer(line):
                problems.append((lineno, line[m.start():m.start() + 12].strip(),
                                 "the design document is docs/design.md"))
        return problems


def check(root, files=None):
    """Every broken reference under root: a list of (file, line, reference, reason)."""
    checker = Checker(root)
    out = []
    for rel in (text_files(root) if files is None else [Path(f) for f in files]):
        for lineno, ref, why in checker.check_file(rel):
            out.append((str(rel), lineno, ref, why))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("root", nargs="?", default=str(Path(__file__).resolve().parents[2]),
                    help="the repository root (default: this repository)")
    a = ap.parse_args(argv)
    problems = check(a.root)
    for f, line, ref, why in problems:
        print(f"{f}:{line}: {ref}: {why}")
    print(f"doc_refs: {len(problems)} broken reference(s)", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
