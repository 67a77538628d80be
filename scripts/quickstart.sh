#!/usr/bin/env bash
# The README's main job: set up, build, build the bundled beam's modes, and simulate it
# (a static bend under gravity, then two seconds of dynamics), then a bundled Gaussian splat
# (built straight from its PLY, sagging under gravity), then a two-link arm sweeping the bundled
# cow off a table (keyframed colliders), and last two splats and two cows dropped into an open
# box (objects in contact with each other), with outputs in out/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
mkdir -p out
./build/ffbuild --config data/beam/beam_bend_modes.json -o out/beam_bend_modes.h5
./build/ffsim data/beam/beam_bend_static.json -o out/bend_static
./build/ffsim data/beam/beam_bend_dynamic.json -o out/bend_dynamic
./build/ffbuild --config data/splats/udon_build.json -o out/udon_modes.h5
./build/ffsim data/splats/udon_gravity.json -o out/udon_splat
./build/ffbuild --config data/scenes/spot_small_modes.json -o out/spot_small_modes.h5
./build/ffsim data/scenes/arm_sweep.json -o out/arm_sweep
./build/ffbuild --config data/scenes/udon_free_modes.json -o out/udon_free_modes.h5
./build/ffsim data/scenes/box_drop.json -o out/box_drop
