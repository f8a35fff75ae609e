#!/usr/bin/env python3
"""The include directions of the layers: every #include of every .c and .h under
firmware/ and sim/ goes down the layers or stays in its own, never up.

    check_includes.py [--root DIR] [--gen-dir DIR] [--cflags LAYER=FLAGS ...]

The layers, from the bottom, and what each may include:

    firmware/include   (the core's API)  itself; freestanding C headers and <math.h>
    firmware/src       (the core)        itself, firmware/include; freestanding C, <math.h>
    firmware/platform  (the platform)    firmware/include, itself; libc, POSIX, cJSON
    firmware/app       (the nodes)       firmware/include, firmware/platform, itself, the
                                         generated LCM types; libc, POSIX, LCM, libsodium
    sim                (the plant, the   firmware/include, firmware/platform, firmware/app,
                        host harnesses)  itself, the generated LCM types; libc, POSIX, LCM,
                                         cJSON (the fault scenarios)
    tools, tests       anything (not scanned)

An include is resolved as the compiler does: "X" in the including file's folder, then in
the layer's -I folders; <X> in the -I folders, else it is a system header and is judged by
its name (freestanding C, hosted C, POSIX and the glibc extensions in use, or a library).
The -I folders are the build's (--cflags LAYER='...' from mk/proofs.mk: each -I must itself
point into an allowed layer) or, without --cflags, those the makefiles give. A generated
LCM header (sbms_<type>_t.h) is found in --gen-dir, or stands for lcm_types/<type>.lcm.
A file under firmware/ outside the four folders, an include that resolves to nothing, or
to a layer or library the including layer may not use fails. Exit 0 if every include goes
in an allowed direction, 1 with one line per offending include (file:line, the include,
what it resolved to and what that layer may use), 2 on a usage error.
"""

import argparse
import re
import shlex
import sys
from pathlib import Path

INCLUDE = re.compile(r'^\s*#\s*include\s*([<"])([^">]+)[">]')
GENERATED_LCM = re.compile(r"^sbms_([a-z0-9_]+_t)\.h$")

# C99/C11 freestanding headers (C11 4p6): no library behind them
FREESTANDING = {"float.h", "iso646.h", "limits.h", "stdalign.h", "stdarg.h", "stdbool.h",
                "stddef.h", "stdint.h", "stdnoreturn.h"}
LIBM = {"math.h"}
C_HOSTED = FREESTANDING | LIBM | {
    "assert.h", "complex.h", "ctype.h", "errno.h", "fenv.h", "inttypes.h", "locale.h",
    "setjmp.h", "signal.h", "stdio.h", "stdlib.h", "string.h", "tgmath.h", "time.h",
    "wchar.h", "wctype.h"}
POSIX = {
    "aio.h", "arpa/inet.h", "dirent.h", "dlfcn.h", "fcntl.h", "fnmatch.h", "glob.h", "grp.h",
    "libgen.h", "net/if.h", "netdb.h", "netinet/in.h", "netinet/tcp.h", "poll.h",
    "pthread.h", "pwd.h", "regex.h", "sched.h", "semaphore.h", "spawn.h", "strings.h",
    "sys/mman.h", "sys/resource.h", "sys/select.h", "sys/socket.h", "sys/stat.h",
    "sys/time.h", "sys/types.h", "sys/uio.h", "sys/un.h", "sys/utsname.h", "sys/wait.h",
    "syslog.h", "termios.h", "unistd.h",
    # glibc/Linux extensions the nodes use (getopt_long, backtrace, prctl)
    "getopt.h", "execinfo.h", "sys/prctl.h"}
LIBS = {"cjson": re.compile(r"^cjson/"), "lcm": re.compile(r"^lcm/"),
        "sodium": re.compile(r"^sodium(\.h$|/)")}

# layer -> (folder, project layers it may include, system header classes it may include)
LAYERS = {
    "firmware/include":  ({"firmware/include"}, {"freestanding", "libm"}),
    "firmware/src":      ({"firmware/src", "firmware/include"}, {"freestanding", "libm"}),
    "firmware/platform": ({"firmware/include", "firmware/platform"},
                          {"freestanding", "libm", "libc", "posix", "cjson"}),
    "firmware/app":      ({"firmware/include", "firmware/platform", "firmware/app", "lcm-types"},
                          {"freestanding", "libm", "libc", "posix", "lcm", "sodium"}),
    "sim":               ({"firmware/include", "firmware/platform", "firmware/app", "sim",
                           "lcm-types"},
                          {"freestanding", "libm", "libc", "posix", "lcm", "cjson"}),
}
# the -I folders the makefiles give each layer (mk/config.mk, mk/platform.mk,
# firmware/app/app.mk, sim/sim.mk, sim/harness.mk); the generated LCM folder is --gen-dir
DEFAULT_INCLUDE_DIRS = {
    "firmware/include":  ["firmware/include"],
    "firmware/src":      ["firmware/include"],
    "firmware/platform": ["firmware/include", "firmware/platform"],
    "firmware/app":      ["firmware/include", "firmware/platform", "firmware/app"],
    "sim":               ["firmware/include", "firmware/platform", "firmware/app", "sim"],
}
SCANNED = ["firmware", "sim"]


def system_class(name):
    """The class of a system header by its name, or None for an unknown one."""
    if name in FREESTANDING:
        return "freestanding"
    if name in LIBM:
        return "libm"
    if name in C_HOSTED:
        return "libc"
    if name in POSIX:
        return "posix"
    for lib, pat in LIBS.items():
        if pat.match(name):
            return lib
    return None


def layer_of(path, root, gen_dir):
    """The layer a file or folder is in: one of LAYERS, 'lcm-types', or another top folder."""
    p = path.resolve()
    if gen_dir is not None and (p == gen_dir or gen_dir in p.parents):
        return "lcm-types"
    try:
        rel = p.relative_to(root).as_posix()
    except ValueError:
        return "outside the tree (" + p.as_posix() + ")"
    for layer in sorted(LAYERS, key=len, reverse=True):
        if rel == layer or rel.startswith(layer + "/"):
            return layer
    if rel.startswith("firmware/") or rel == "firmware":
        return "firmware (no layer)"
    return rel.split("/")[0]


def parse_cflags(text, root):
    """The -I/-iquote/-isystem folders of a flag string, as paths under root."""
    words, dirs, i = shlex.split(text), [], 0
    while i < len(words):
        w = words[i]
        for opt in ("-iquote", "-isystem", "-I"):
            if w == opt and i + 1 < len(words):
                dirs.append(words[i + 1])
                i += 1
                break
            if w.startswith(opt) and len(w) > len(opt):
                dirs.append(w[len(opt):])
                break
        i += 1
    return [(root / d) if not Path(d).is_absolute() else Path(d) for d in dirs]


def check(root, gen_dir=None, cflags=None):
    """(problems, files, includes) for the tree at root."""
    root = root.resolve()
    gen_dir = gen_dir.resolve() if gen_dir is not None else None
    cflags = cflags or {}
    bad, files, includes = [], 0, 0
    inc_dirs = {}
    for layer in LAYERS:
        if layer in cflags:
            dirs = parse_cflags(cflags[layer], root)
            allowed = LAYERS[layer][0] | {layer}
            for d in dirs:
                where = layer_of(d, root, gen_dir)
                if where not in allowed:
                    bad.append(f"{layer}: compiled with -I{d} ({where}): "
                               f"{layer} may use only {', '.join(sorted(LAYERS[layer][0]))}")
        else:
            dirs = [root / d for d in DEFAULT_INCLUDE_DIRS[layer]]
            if gen_dir is not None and "lcm-types" in LAYERS[layer][0]:
                dirs.append(gen_dir)
        inc_dirs[layer] = dirs
    srcs = []
    for top in SCANNED:
        base = root / top
        if base.is_dir():
            srcs += [p for p in base.rglob("*") if p.suffix in (".c", ".h") and p.is_file()]
    for f in sorted(srcs):
        files += 1
        rel = f.relative_to(root).as_posix()
        layer = layer_of(f, root, gen_dir)
        if layer not in LAYERS:
            bad.append(f"{rel}: not in a layer ({', '.join(LAYERS)})")
            continue
        may_use, may_sys = LAYERS[layer]
        for lineno, line in enumerate(f.read_text(errors="replace").splitlines(), 1):
            m = INCLUDE.match(line)
            if not m:
                continue
            includes += 1
            quote, name = m.group(1), m.group(2).strip()
            here = ([f.parent] if quote == '"' else []) + inc_dirs[layer]
            found = next((d / name for d in here if (d / name).is_file()), None)
            if found is not None:
                target = layer_of(found, root, gen_dir)
                what = found.resolve().relative_to(root).as_posix() \
                    if root in found.resolve().parents else found.as_posix()
                if target in may_use or target == layer:
                    continue
            else:
                g = GENERATED_LCM.match(Path(name).name)
                if quote == '"' and g and (root / "lcm_types" / (Path(name).stem + ".lcm")).is_file():
                    target, what = "lcm-types", "lcm_types/" + Path(name).stem + ".lcm"
                    if target in may_use:
                        continue
                elif quote == "<" and system_class(name) is not None:
                    target, what = system_class(name), "system header"
                    if target in may_sys:
                        continue
                else:
                    target, what = "nothing", "found nowhere " + layer + " may include from"
                    where = next((p for top in sorted(root.iterdir())
                                  if top.is_dir() and not top.is_symlink()
                                  and top.name not in (".git", "build", ".venv")
                                  for p in sorted(top.glob("**/" + name)) if p.is_file()), None)
                    if where is not None:
                        target = layer_of(where, root, gen_dir)
                        what = what + "; " + where.relative_to(root).as_posix() + " has it"
            bad.append(f"{rel}:{lineno}: includes {quote}{name}{'>' if quote == '<' else quote} "
                       f"({what}, {target}): {layer} may include "
                       f"{', '.join(sorted(may_use))}; {', '.join(sorted(may_sys))}")
    return bad, files, includes


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", default=Path(__file__).resolve().parents[2], type=Path)
    ap.add_argument("--gen-dir", type=Path, default=None,
                    help="the folder of the generated LCM headers")
    ap.add_argument("--cflags", action="append", default=[], metavar="LAYER=FLAGS",
                    help="the compiler flags a layer is built with (its -I are checked and used); "
                         "given twice for a layer, the flags add up")
    a = ap.parse_args(argv)
    cflags = {}
    for c in a.cflags:
        layer, sep, flags = c.partition("=")
        if not sep or layer not in LAYERS:
            ap.error(f"--cflags {c!r}: LAYER is one of {', '.join(LAYERS)}")
        cflags[layer] = (cflags.get(layer, "") + " " + flags).strip()
    root = a.root.resolve()
    gen = a.gen_dir if a.gen_dir is None or a.gen_dir.is_absolute() else root / a.gen_dir
    bad, files, includes = check(root, gen, cflags)
    if bad:
        print("proof-includes: includes against the layers' directions:", file=sys.stderr)
        for b in bad:
            print("  " + b, file=sys.stderr)
        return 1
    print(f"proof-includes: {files} files under {'/ and '.join(SCANNED)}/, {includes} includes, "
          f"every one down the layers (src, include < platform < app < sim < tools)"
          + (f"; -I of {', '.join(sorted(cflags))} checked" if cflags else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
