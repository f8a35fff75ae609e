#!/usr/bin/env python3
"""Function lengths of C sources: fails when a function body is longer than --max lines.

The sources follow the project's layout (firmware/app): a function definition's opening
brace and its closing brace stand alone in column 0, so a body is the lines strictly
between a `{` line and the next `}` line at column 0 whose preceding line (the end of the
signature) is not a declaration ending in `;` or `=` (a struct, enum or array initializer
starts with `... = {` or `typedef struct {` on one line and is not counted).

usage: check_fn_length.py --max N FILE...   exit 0: all within; 1: some longer; 2: bad input
"""
import argparse
import re
import sys

SIG = re.compile(r"^[A-Za-z_][\w \*]*\b([A-Za-z_]\w*)\s*\(")


def functions(lines):
    """(name, first line number, body lines) of every function definition."""
    out = []
    i = 0
    while i < len(lines):
        if lines[i].rstrip("\n") == "{":
            # the signature: the lines above up to one starting in column 0 with a name and '('
            k = i - 1
            while k >= 0 and not SIG.match(lines[k]) and lines[k].startswith((" ", "\t")):
                k -= 1
            m = SIG.match(lines[k]) if k >= 0 else None
            j = i + 1
            while j < len(lines) and lines[j].rstrip("\n") != "}":
                j += 1
            if j == len(lines):
                raise ValueError(f"line {i + 1}: no closing brace in column 0")
            if m:
                out.append((m.group(1), k + 1, j - i - 1))
            i = j
        i += 1
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--max", type=int, required=True)
    ap.add_argument("files", nargs="+")
    a = ap.parse_args(argv)
    bad, count = [], 0
    for f in a.files:
        try:
            with open(f, encoding="utf-8") as fh:
                fns = functions(fh.readlines())
        except (OSError, ValueError) as e:
            print(f"check_fn_length: {f}: {e}", file=sys.stderr)
            return 2
        count += len(fns)
        bad += [(f, n, ln, body) for n, ln, body in fns if body > a.max]
    for f, n, ln, body in bad:
        print(f"check_fn_length: {f}:{ln}: {n} has {body} lines (max {a.max})", file=sys.stderr)
    if bad:
        return 1
    print(f"proof-fnlen: {count} functions of {len(a.files)} files within {a.max} lines")
    return 0


if __name__ == "__main__":
    sys.exit(main())
