#!/usr/bin/env bash
# tests/bench/pinocchio.sh VENV VERSION PREFIX_LINK
#
# Installs the reference of the benchmarks, Pinocchio (PyPI package "pin", pinned at
# VERSION), into its own venv VENV, apart from the project's .venv, so that a plain
# `make bench` never pays for it. The wheel ships Pinocchio's C++ headers under
# site-packages/cmeel.prefix; PREFIX_LINK is made a symbolic link to that directory, for
# the compiler's include path. Eigen comes from Debian (libeigen3-dev), not from PyPI.
#
# Idempotent: a venv that already holds pin==VERSION is left as it is.
set -euo pipefail

if [ $# -ne 3 ]; then
    echo "usage: $0 VENV VERSION PREFIX_LINK" >&2
    exit 2
fi
venv=$1
version=$2
link=$3
python3=${BENCH_PYTHON3:-/usr/bin/python3}

if [ ! -f /usr/include/eigen3/Eigen/Core ]; then
    echo "$0: Eigen not found (apt-get install libeigen3-dev)" >&2
    exit 1
fi

if ! "$venv/bin/python" -c 'import sys' >/dev/null 2>&1; then
    echo "  VENV   $venv"
    rm -rf "$venv"
    "$python3" -m venv "$venv"
fi

installed=$("$venv/bin/python" -c \
    'import importlib.metadata as m; print(m.version("pin"))' 2>/dev/null || true)
if [ "$installed" != "$version" ]; then
    echo "  PIP    pin==$version into $venv"
    "$venv/bin/python" -m pip install --disable-pip-version-check --no-input -q "pin==$version"
fi

site=$("$venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
prefix=$site/cmeel.prefix
config=$prefix/include/pinocchio/config.hpp
if ! grep -q "define PINOCCHIO_VERSION \"$version\"" "$config" 2>/dev/null; then
    echo "$0: $config is missing or not Pinocchio $version" >&2
    exit 1
fi
mkdir -p "$(dirname "$link")"
ln -sfn "$(cd "$prefix" && pwd)" "$link"
