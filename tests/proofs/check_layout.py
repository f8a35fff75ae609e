#!/usr/bin/env python3
"""firmware/ holds flight code only: no file under firmware/ includes a header of the
simulator (sim/) or of the host test harnesses, directly or by a name that only sim/ has.

    check_layout.py [--root DIR]

Every `#include "X"` of firmware/**/*.{c,h} must resolve to the including file's folder,
firmware/include, firmware/app, tools/host (the model loader and CLI helpers a node on an
onboard computer links) or a generated LCM header (sbms_*_t.h); an include that resolves
to sim/, or to nothing but a file in sim/, fails. Exit 0 if clean, 1 with the offending
lines otherwise.
"""

import argparse
import re
import sys
from pathlib import Path

INCLUDE = re.compile(r'^\s*#\s*include\s*"([^"]+)"')
GENERATED_LCM = re.compile(r"^sbms_[a-z0-9_]+_t\.h$")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", default=Path(__file__).resolve().parents[2], type=Path)
    a = ap.parse_args(argv)
    root = a.root
    allowed = [root / "firmware" / "include", root / "firmware" / "app", root / "tools" / "host"]
    sim = root / "sim"
    bad, files, includes = [], 0, 0
    for f in sorted(list((root / "firmware").rglob("*.c")) + list((root / "firmware").rglob("*.h"))):
        files += 1
        for lineno, line in enumerate(f.read_text(errors="replace").splitlines(), 1):
            m = INCLUDE.match(line)
            if not m:
                continue
            includes += 1
            name = m.group(1)
            here = [f.parent / name] + [d / name for d in allowed]
            found = next((p for p in here if p.is_file()), None)
            if found is not None and sim not in found.resolve().parents:
                continue
            if found is None and GENERATED_LCM.match(Path(name).name):
                continue
            where = "sim/" if (found is not None or (sim / name).is_file()) else "nowhere allowed"
            bad.append(f"{f.relative_to(root)}:{lineno}: includes \"{name}\" ({where})")
    if bad:
        print("proof-layout: firmware/ includes code that is not flight code:", file=sys.stderr)
        for b in bad:
            print("  " + b, file=sys.stderr)
        return 1
    print(f"proof-layout: {files} files under firmware/, {includes} includes, none from sim/ or a harness")
    return 0


if __name__ == "__main__":
    sys.exit(main())
