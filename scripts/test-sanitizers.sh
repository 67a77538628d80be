#!/usr/bin/env bash
# The test suite again on a build with AddressSanitizer and UndefinedBehaviorSanitizer over the
# parsers, the mode-file loader, the simulator and the tools (GCC; build-asan/; CMakeLists.txt
# lists the units): all but the accuracy studies, or every test with --all. Any report fails the run
# (-fno-sanitize-recover=all, halt_on_error).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
# -g1 (line tables) is all a sanitizer's stack trace needs: full -g took 1.7x the compile time and
# 7 GB on the CGAL meshing unit (docs/robustness.md). Only the tests and the tools they run are built.
cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFREEFORM_SANITIZE=address,undefined \
      -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG" -DFREEFORM_NATIVE=OFF >/dev/null
cmake --build build-asan --parallel "$(nproc)" --target freeform_tests
export ASAN_OPTIONS="halt_on_error=1:detect_leaks=1:abort_on_error=0"
export LSAN_OPTIONS="suppressions=$PWD/tests/fuzz/lsan.supp"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
# CI skips the accuracy and convergence studies, each 6.8 s or more plain; they rerun, at larger
# sizes, the code the kept tests run (docs/robustness.md lists which test covers what). `--all`
# runs every test.
# The installed-package consumer and the Python package are the plain build's job (a Python
# interpreter would need the sanitizer runtimes preloaded).
skip='installed_package_consumer|python_package'
if [[ "${1:-}" != "--all" ]]; then
  skip+='|BeamAccuracy\.|HardCases\.(StiffnessContrast|NearlyIncompressible|ThinPlate|RandomKernelPlacements|SparsePointCloud)'
  skip+='|FemSolver\.TipConverges|FittedCubature\.(StaticSag|StoredRuleIsReused|APoorRule)|FfbuildCli\.(BundledSplat|DefaultsScale)'
  skip+='|Scene\.TwoObjects|Simulator\.QuasiNewton|LockingFree\.StaticSolve|Colliders\.BundledArm|World\.(AStack|BundledBox|TheSameCollision)'
fi
ctest --test-dir build-asan --output-on-failure -j "$(nproc)" -E "$skip" --timeout 1200
