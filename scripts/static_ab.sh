#!/usr/bin/env bash
# The beam's static bend (data/beam/beam_bend_static.json, 8 load steps) with two builds of
# FreeForm interleaved, on mode files the second build's ffbuild writes (with their stored rule).
# Usage: scripts/static_ab.sh BEFORE_DIR AFTER_DIR [REPEAT]; each DIR holds ffbuild, ffsim and
# libfreeform.so. Prints "m side run solve_seconds"; the trajectories stay in a temporary folder
# whose path is printed last, for comparing the probes.
set -euo pipefail
before=$(realpath "$1") after=$(realpath "$2") repeat=${3:-3}
root=$(cd "$(dirname "$0")/.." && pwd)
work=$(mktemp -d)
cp "$root/data/beam/probes_41x9x9.txt" "$work/"
cd "$work"
for m in 6 16 32; do
  LD_LIBRARY_PATH="$after" "$after/ffbuild" box:5x1x1 -m "$m" -E 5e6 --poisson 0.45 --held halfspace:1,0,0,0.1 \
    -o "s$m.h5" --threads 2 --no-xdmf >/dev/null 2>&1
  sed -e "s#../../out/beam_bend_modes.h5#s$m.h5#" -e 's#"mesh_format": "obj", "vtu": true, "png_frames": \[-1\]#"mesh_format": "none", "vtu": false#' \
    "$root/data/beam/beam_bend_static.json" > "s$m.json"
  for r in $(seq "$repeat"); do
    for side in before after; do
      dir=${!side}
      t=$(LD_LIBRARY_PATH="$dir" "$dir/ffsim" "s$m.json" -o "o_${side}_$m" --threads 2 2>&1 | grep -o "in [0-9.]* s of solving" | grep -o "[0-9.]*")
      echo "$m $side $r $t"
    done
  done
done
echo "trajectories: $work"
