#!/usr/bin/env python3
"""Steps per second of two builds of ffbench_sim, run interleaved (before, after, after, before, ...)
so that the machine's drift falls on both alike: the medians of each and their ratio per m.

  python3 scripts/sim_ab.py --before OLD_BUILD --after build --pairs 10 [--csv out.csv] [-- ffbench_sim flags]

OLD_BUILD holds an ffbench_sim (and its libfreeform.so) built from the earlier commit; the
default flags are the dynamic beam at the defaults a user gets (docs/benchmarks.md).
"""
import argparse
import csv
import io
import os
import statistics
import subprocess
import sys

DEFAULT_FLAGS = ["--modes", "16", "32", "--cubature", "fitted", "--volumetric", "projected", "--stored-cubature", "--repeat", "3"]


def run(build, flags):
    env = dict(os.environ, LD_LIBRARY_PATH=os.path.abspath(build))
    out = subprocess.run([os.path.join(build, "ffbench_sim"), *flags], env=env, check=True, capture_output=True, text=True).stdout
    return list(csv.DictReader(io.StringIO(out)))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--before", required=True)
    ap.add_argument("--after", required=True)
    ap.add_argument("--pairs", type=int, default=10)
    ap.add_argument("--csv")
    ap.add_argument("flags", nargs="*")
    args = ap.parse_args()
    flags = args.flags or DEFAULT_FLAGS
    rows = []
    for k in range(args.pairs):
        order = [("before", args.before), ("after", args.after)]
        if k % 2:
            order.reverse()
        for label, build in order:
            for r in run(build, flags):
                rows.append({"pair": k, "build": label, "m": r["m"], "steps_per_s": float(r["steps_per_s"]),
                             "newton_per_step": r["newton_per_step"], "tip_y": r["tip_y"]})
        print(f"pair {k + 1} of {args.pairs} done", file=sys.stderr)
    if args.csv:
        with open(args.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    print("m,before_median,after_median,after_over_before,newton_per_step_before,newton_per_step_after,tip_before,tip_after")
    for m in sorted({r["m"] for r in rows}, key=int):
        b = [r for r in rows if r["m"] == m and r["build"] == "before"]
        a = [r for r in rows if r["m"] == m and r["build"] == "after"]
        mb, ma = statistics.median(x["steps_per_s"] for x in b), statistics.median(x["steps_per_s"] for x in a)
        print(f"{m},{mb:.1f},{ma:.1f},{ma / mb:.3f},{b[0]['newton_per_step']},{a[0]['newton_per_step']},{b[0]['tip_y']},{a[0]['tip_y']}")


if __name__ == "__main__":
    main()
