#!/usr/bin/env bash
# Step rate of one object resting on the ground, and on a floor collider (a triangle mesh of the
# same plane), against the same object without contact, at the defaults (implicit Euler at
# 1/60 s, fitted cubature, automatic contact settings), one thread:
#   bash scripts/ground_contact_bench.sh [BUILD_DIR] [REPEAT]
# Builds a 1 m cube's modes (m = 16, free), runs 600 frames of each scene REPEAT times
# interleaved, and prints each run's steps per second of solving (ffsim's figure) and the medians.
set -euo pipefail
build=${1:-build}
repeat=${2:-5}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$build/ffbuild" box:1x1x1 -m 16 -E 1e6 --poisson 0.3 --density 1000 -o "$work/cube.h5" -q
scene() {  # $1: file, $2: the ground's JSON or empty
  cat > "$1" <<JSON
{"frames": 600, "time_step": 0.016666666666666666, "gravity": [0, -9.81, 0],
 "objects": [{"modes": "cube.h5"}], $2
 "output": {"mesh_format": "none", "vtu": false, "png_frames": []}}
JSON
}
# the floor collider: the plane y = -0.0005 as a 4 x 4 m square of 8 x 8 cells
python3 - "$work/floor.obj" <<'PY'
import sys
n, h = 8, 2.0
with open(sys.argv[1], "w") as out:
    for i in range(n + 1):
        for k in range(n + 1):
            out.write("v %g -0.0005 %g\n" % (0.5 - h + 2 * h * i / n, 0.5 - h + 2 * h * k / n))
    for i in range(n):
        for k in range(n):
            v = i * (n + 1) + k + 1
            out.write("f %d %d %d\nf %d %d %d\n" % (v, v + 1, v + n + 2, v, v + n + 2, v + n + 1))
PY
scene "$work/free.json" ""
scene "$work/collider.json" '"colliders": [{"mesh": "floor.obj", "friction": 0.5}],' 
scene "$work/ground.json" '"ground": {"normal": [0, 1, 0], "offset": -0.0005, "friction": 0.5},'
for ((k = 0; k < repeat; ++k)); do
  for case in free ground collider; do
    # ffsim's own figure: the steps over the seconds spent solving them (set-up and output excluded)
    rate=$("$build/ffsim" "$work/$case.json" -o "$work/out_$case" --threads 1 2>&1 | sed -n 's/.*s of solving (\([0-9.]*\) steps\/s).*/\1/p')
    echo "$case $rate"
  done
done | tee "$work/rates.txt"
for case in free ground collider; do
  median=$(grep "^$case " "$work/rates.txt" | awk '{print $2}' | sort -n | awk '{a[NR]=$1} END{print a[int((NR+1)/2)]}')
  echo "$case: median $median steps/s"
done
