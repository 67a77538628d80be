#!/usr/bin/env bash
# The README's main job: set up, build, and build skinning modes of the bundled beam.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
mkdir -p out
./build/ffbuild --config data/beam/beam_bend_modes.json -o out/beam_bend_modes.h5
