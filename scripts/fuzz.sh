#!/usr/bin/env bash
# Builds the libFuzzer harnesses (clang, ASan + UBSan) and runs each for SECONDS (default 600)
# on a copy of its seed corpus; prints one line per harness: runs, corpus size, coverage, result.
#   bash scripts/fuzz.sh [SECONDS] [harness ...]
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-600}
shift || true
harnesses=("$@")
[ ${#harnesses[@]} -gt 0 ] || harnesses=(fuzz_ply fuzz_xyz fuzz_scene fuzz_build_config fuzz_mode_file fuzz_mesh)
bash scripts/install-deps.sh
dpkg-query -W -f='${Status}' clang libclang-rt-14-dev 2>/dev/null | grep -q "install ok installed" ||
  { SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"; DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends clang libclang-rt-14-dev; }
CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFREEFORM_FUZZ=ON \
  -DFREEFORM_BUILD_TESTS=OFF -DFREEFORM_BUILD_APPS=OFF -DFREEFORM_NATIVE=OFF >/dev/null
cmake --build build-fuzz --parallel "$(nproc)"
mkdir -p out/fuzz
declare -A seeds=([fuzz_ply]=ply [fuzz_xyz]=xyz [fuzz_scene]=scene [fuzz_build_config]=config [fuzz_mode_file]=mode [fuzz_mesh]=mesh)
for h in "${harnesses[@]}"; do
  corpus=out/fuzz/corpus_${h}
  mkdir -p "$corpus"
  cp -n tests/fuzz/corpus/${seeds[$h]}/* "$corpus"/ 2>/dev/null || true
  log=out/fuzz/${h}.log
  set +e
  # libhdf5 itself asks malloc for absurd sizes on corrupted headers and handles the failure;
  # for the mode-file loader malloc may fail, as in any normal build (ASan returns null, and
  # -rss_limit_mb=0 turns off libFuzzer's malloc limit, which would trap it first)
  asan=detect_leaks=1
  limit=-rss_limit_mb=4096
  if [ "$h" = fuzz_mode_file ]; then asan=detect_leaks=1:allocator_may_return_null=1; limit=-rss_limit_mb=0; fi
  ASAN_OPTIONS=$asan LSAN_OPTIONS=suppressions=tests/fuzz/lsan.supp build-fuzz/tests/fuzz/$h "$corpus" -max_total_time="$seconds" -timeout=10 "$limit" \
    -artifact_prefix=out/fuzz/${h}- -print_final_stats=1 > "$log" 2>&1
  rc=$?
  set -e
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*' || echo "?")
  echo "$h seconds=$seconds runs=$runs coverage=$cov corpus=$(ls "$corpus" | wc -l) exit=$rc"
done
