#!/usr/bin/env bash
# tests/consumer/run.sh DIR PREFIX SBMS_EVAL: the installed core used by a foreign build
# (make test-install, part of make check).
#
# DIR/stage holds `make install DESTDIR=DIR/stage PREFIX=PREFIX` (libdir PREFIX/lib). The
# consumer (tests/consumer/consumer.c: H*_q of table1 at q = [0.3 0.2 0.1 0.6 0.5 0.4],
# the model compiled in by python3 -m sbms_tools.model_c) is built four times, out of
# tree in DIR: with pkg-config + make against sbms.pc and sbms-float.pc, and with CMake
# (find_package(sbms CONFIG), sbms::core and sbms::core_float). Each program must say
# which sbms_real it was built with and agree with SBMS_EVAL (the build's sbms-eval, the
# core on models/table1.json through the JSON loader) for the same q: norm-wise relative
# difference <= 1e-12 in double, <= 1e-5 in float (float rounding of the model, of q and
# of some hundred flops: measured 9.7e-7).
set -euo pipefail

if [ $# -ne 3 ]; then
    echo "usage: $0 DIR PREFIX SBMS_EVAL" >&2
    exit 2
fi
dir=$1
prefix=$2
sbms_eval=$3
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
stage=$dir/stage
py=${PYTHON3:-/usr/bin/python3}
q='[0.3, 0.2, 0.1, 0.6, 0.5, 0.4]'

fail() { echo "test-install: FAIL: $*" >&2; exit 1; }
# a foreign build: nothing of the calling make's flags or job server
foreign() { env -u MAKEFLAGS -u MFLAGS -u MAKELEVEL -u CFLAGS -u CPPFLAGS -u LDFLAGS "$@"; }

for f in lib/libsbms.a lib/libsbms_float.a include/sbms/dyn.h lib/pkgconfig/sbms.pc \
         lib/pkgconfig/sbms-float.pc lib/cmake/sbms/sbmsConfig.cmake lib/cmake/sbms/sbmsConfigVersion.cmake; do
    [ -f "$stage$prefix/$f" ] || fail "make install did not install $prefix/$f"
done

# the compiled-in model and the reference
PYTHONPATH=$repo/tools "$py" -m sbms_tools.model_c "$repo/models/table1.json" \
    -o "$dir/table1_model.c" --name consumer_model
echo "{\"q\": $q}" | "$sbms_eval" --model "$repo/models/table1.json" > "$dir/reference.json" \
    || fail "sbms-eval failed"

# pkg-config + make, double and float; only the staged tree is searched
for pkg in sbms sbms-float; do
    out=$dir/pkgconfig-$pkg
    foreign PKG_CONFIG_LIBDIR="$stage$prefix/lib/pkgconfig" PKG_CONFIG_PATH= \
        PKG_CONFIG_SYSROOT_DIR="$stage" \
        make --no-print-directory -s -f "$repo/tests/consumer/Makefile" OUT="$out" \
        MODEL_C="$dir/table1_model.c" PKG="$pkg" || fail "pkg-config + make build against $pkg"
    "$out/consumer" > "$dir/pkgconfig-$pkg.json" || fail "$out/consumer failed"
done

# CMake, both targets
foreign cmake -S "$repo/tests/consumer" -B "$dir/cmake" -DCMAKE_PREFIX_PATH="$stage$prefix" \
    -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF -DCMAKE_BUILD_TYPE=Release \
    -DSBMS_MODEL_C="$dir/table1_model.c" > "$dir/cmake.log" 2>&1 \
    || { cat "$dir/cmake.log" >&2; fail "cmake configure"; }
grep -q "^sbms_DIR:PATH=$stage$prefix/lib/cmake/sbms\$" "$dir/cmake/CMakeCache.txt" \
    || fail "CMake found sbms elsewhere than in the staged tree: $(grep '^sbms_DIR' "$dir/cmake/CMakeCache.txt")"
foreign cmake --build "$dir/cmake" > "$dir/cmake-build.log" 2>&1 \
    || { cat "$dir/cmake-build.log" >&2; fail "cmake build"; }
"$dir/cmake/consumer" > "$dir/cmake-sbms.json" || fail "CMake consumer failed"
"$dir/cmake/consumer_float" > "$dir/cmake-sbms-float.json" || fail "CMake consumer_float failed"

"$py" - "$dir" <<'PY'
import json, sys
d = sys.argv[1]
ref = json.loads(open(f"{d}/reference.json").readline())["Hstar"]
cases = [("pkgconfig-sbms", "double", 1e-12), ("pkgconfig-sbms-float", "float", 1e-5),
         ("cmake-sbms", "double", 1e-12), ("cmake-sbms-float", "float", 1e-5)]
bad = 0
scale = max(abs(x) for row in ref for x in row)
for name, real, tol in cases:
    out = json.load(open(f"{d}/{name}.json"))
    h = out["Hstar"]
    if out["real"] != real or len(h) != len(ref) or any(len(r) != len(ref) for r in h):
        print(f"test-install: FAIL: {name}: built with sbms_real = {out['real']} "
              f"(expected {real}), H* {len(h)}x{len(h[0]) if h else 0}", file=sys.stderr)
        bad += 1
        continue
    rel = max(abs(a - b) for ra, rb in zip(h, ref) for a, b in zip(ra, rb)) / scale
    ok = rel <= tol
    bad += not ok
    print(f"test-install: {name:22s} sbms_real = {real:6s} H*_q vs sbms-eval: {rel:.1e} "
          f"(<= {tol:.0e}) {'ok' if ok else 'FAIL'}")
sys.exit(1 if bad else 0)
PY
echo "test-install: passed (pkg-config + make and CMake, double and float, against the staged install)"
