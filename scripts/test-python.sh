#!/usr/bin/env bash
# The Python package's tests (tests/python), run by ctest as python_package:
#   scripts/test-python.sh [BUILD_DIR]   (default build/)
# A virtual environment in BUILD_DIR/python-venv gets the package by `pip install .` from this
# repository, linked to the FreeForm that BUILD_DIR has just built (installed into
# BUILD_DIR/python-prefix) so the library is compiled once; pytest then compares the bindings
# with BUILD_DIR's tools. A user's `pip install .` compiles the library into the module instead
# (docs/python.md).
set -euo pipefail
build=$(cd "${1:-build}" && pwd)
cd "$(dirname "$0")/.."
venv=$build/python-venv
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
pip=("$venv/bin/python" -m pip --disable-pip-version-check -q)
# the build requirements of pyproject.toml, installed once so the package builds without isolation
"${pip[@]}" install "scikit-build-core>=0.8" "pybind11>=2.10" "numpy>=1.21" "pytest>=7" "h5py>=3" "plyfile>=0.8"
cmake --install "$build" --prefix "$build/python-prefix" >/dev/null
"${pip[@]}" install --no-build-isolation . -C cmake.define.FREEFORM_PYTHON_PREFIX="$build/python-prefix" \
  -C build-dir="$build/python-build"
cd tests/python
FREEFORM_BUILD_DIR="$build" "$venv/bin/python" -m pytest -q -p no:cacheprovider .
