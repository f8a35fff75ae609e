"""Write a model file (models/<name>.json) as a compiled-in C model for a flight build.

  python3 -m sbms_tools.model_c MODEL.json -o OUT.c --name SYMBOL

OUT.c defines `sbms_model_t SYMBOL` (and declares it `extern`) with C99 designated
initializers and includes only "sbms/model.h" and <float.h>, so a target links its model
instead of parsing JSON on board. One file serves the double and the float build: every
number is the JSON value as a double literal converted with a cast, `(sbms_real)0.5`,
which is what the host loader does with the parsed value (firmware/platform/model_json.c), so
the compiled-in model is bit for bit the loaded one in either precision (a float literal
`0.1f` would round the decimal once, the loader rounds it twice, and those can differ).

The model is written as the file gives it, not prepared: the target passes it once
through sbms_model_prepare() at start-up (which validates it, normalizes the axes and
sets the fields derived from the others, mass_total_kg and links_inertia_diagonal, left
zero here), exactly as the loader does, and uses it through const pointers afterwards:

    extern sbms_model_t SYMBOL;
    if (sbms_model_prepare(&SYMBOL, NULL) != SBMS_OK) { ... }

Limits as the loader reads them: a link without "limits" is unlimited (joint_limited 0);
inside "limits" an omitted "q", "qd" or "tau" is unbounded, the largest finite sbms_real.

The file is validated first with the reference loader (sbms_tools.model); a bad model,
an invalid symbol or an unwritable output exits with status 2 and one line that names
the field or the option.
"""

import argparse
import json
import re
import sys
from pathlib import Path

from .model import ModelError, loads

NAME_MAX = 31
"""Longest model name sbms_model_t holds (SBMS_MODEL_NAME_MAX - 1)."""

C_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def _real(x):
    # repr of a Python float is the shortest decimal that reads back as the same double,
    # and always has a '.' or an exponent, so it is a C double literal
    return f"(sbms_real){float(x)!r}"


def _vec(v):
    return "{" + ", ".join(_real(x) for x in v) + "}"


def _c_string(s):
    out = []
    for ch in s:
        if ch in '"\\':
            out.append("\\" + ch)
        elif " " <= ch <= "~":
            out.append(ch)
        else:
            out.append("".join(f"\\{b:03o}" for b in ch.encode("utf-8")))
    return '"' + "".join(out) + '"'


def generate(src, symbol, origin):
    """The C text of the model src (a dict parsed from a valid model file)."""
    base, links = src["base"], src["links"]
    bodies = [base] + links
    inertia = [_vec([x for row in b["inertia"] for x in row]) for b in bodies]
    a = [_vec([0.0, 0.0, 0.0])] + [_vec(link["a"]) for link in links]
    unbounded = "SBMS_MODEL_C_UNBOUNDED"
    lim = [link.get("limits") for link in links]

    def limit(x, key, index=None, neg=False):
        if x is None or key not in x:
            return f"-{unbounded}" if neg else unbounded
        v = x[key] if index is None else x[key][index]
        return _real(v)

    lines = [
        f"/* {symbol}: the model {src['name']!r}, generated from {origin} by",
        " * python3 -m sbms_tools.model_c; do not edit. Pass it once through",
        " * sbms_model_prepare() before use. */",
        "#include <float.h>",
        "",
        '#include "sbms/model.h"',
        "",
        "#ifdef SBMS_REAL_FLOAT",
        "#define SBMS_MODEL_C_UNBOUNDED FLT_MAX",
        "#else",
        "#define SBMS_MODEL_C_UNBOUNDED DBL_MAX",
        "#endif",
        "",
        f"extern sbms_model_t {symbol};",
        "",
        f"sbms_model_t {symbol} = {{",
        f"    .name = {_c_string(src['name'])},",
        f"    .n = {len(links)},",
        "    .body_mass = {" + ", ".join(_real(b["mass"]) for b in bodies) + "},",
        "    .body_inertia = {\n        " + ",\n        ".join(inertia) + "},",
        "    .body_a = {" + ", ".join(a) + "},",
        "    .body_b = {" + ", ".join(_vec(b["b"]) for b in bodies) + "},",
        "    .joint_axis = {" + ", ".join(_vec(link["axis"]) for link in links) + "},",
        "    .joint_limited = {" + ", ".join("1" if x is not None else "0" for x in lim) + "},",
        "    .joint_q_min_rad = {" + ", ".join(limit(x, "q", 0, neg=True) for x in lim) + "},",
        "    .joint_q_max_rad = {" + ", ".join(limit(x, "q", 1) for x in lim) + "},",
        "    .joint_qd_max_rad_s = {" + ", ".join(limit(x, "qd") for x in lim) + "},",
        "    .joint_tau_max_Nm = {" + ", ".join(limit(x, "tau") for x in lim) + "},",
        "};",
        "",
        "#undef SBMS_MODEL_C_UNBOUNDED",
        "",
    ]
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(
        prog="python3 -m sbms_tools.model_c",
        description="Write a model file as a compiled-in C model (sbms_model_t).")
    ap.add_argument("model", help="model file (models/<name>.json)")
    ap.add_argument("-o", "--output", required=True, help="C file to write ('-': stdout)")
    ap.add_argument("--name", required=True, help="C symbol of the sbms_model_t object")
    args = ap.parse_args(argv)

    if not C_IDENT.match(args.name):
        print(f"--name: not a C identifier: {args.name!r}", file=sys.stderr)
        return 2
    try:
        text = Path(args.model).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        print(f"{args.model}: cannot read: {exc}", file=sys.stderr)
        return 2
    try:
        model = loads(text)
    except ModelError as exc:
        print(f"{args.model}: {exc}", file=sys.stderr)
        return 2
    if len(model.name) > NAME_MAX:
        print(f"{args.model}: name: too long (size at most {NAME_MAX} characters)",
              file=sys.stderr)
        return 2
    c_text = generate(json.loads(text), args.name, Path(args.model).name)
    if args.output == "-":
        sys.stdout.write(c_text)
        return 0
    try:
        Path(args.output).write_text(c_text, encoding="utf-8")
    except OSError as exc:
        print(f"-o: cannot write {args.output}: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
