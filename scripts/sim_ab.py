#!/usr/bin/env python3
"""Steps per second of two builds of ffbench_sim (or ffbench_world), run interleaved (before, after,
after, before, ...) so that the machine's drift falls on both alike: the medians of each and their
ratio per row (m, or the number of objects).

  python3 scripts/sim_ab.py --before OLD_BUILD --after build --pairs 10 [--csv out.csv] [-- ffbench_sim flags]
  python3 scripts/sim_ab.py --tool ffbench_world --before OLD_BUILD --after build --pairs 3 -- --objects 2 5 10 --repeat 1

OLD_BUILD holds the tool (and its libfreeform.so) built from the earlier commit; the default
flags are the dynamic beam at the defaults a user gets, and the world's own defaults
(docs/benchmarks.md).
"""
import argparse
import csv
import io
import os
import statistics
import subprocess
import sys

# per tool: its default flags, the columns that name a row, its rate and the columns kept beside it
TOOLS = {
    "ffbench_sim": (["--modes", "16", "32", "--cubature", "fitted", "--volumetric", "projected", "--stored-cubature", "--repeat", "3"],
                    ["m"], "steps_per_s", ["newton_per_step", "tip_y"]),
    "ffbench_world": ([], ["objects", "ground"], "steps_per_second", ["newton_per_step", "factorizations_per_step", "converged"]),
}


def run(build, tool, flags):
    env = dict(os.environ, LD_LIBRARY_PATH=os.path.abspath(build))
    out = subprocess.run([os.path.join(build, tool), *flags], env=env, check=True, capture_output=True, text=True).stdout
    return list(csv.DictReader(io.StringIO(out)))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--before", required=True)
    ap.add_argument("--after", required=True)
    ap.add_argument("--tool", choices=sorted(TOOLS), default="ffbench_sim")
    ap.add_argument("--pairs", type=int, default=10)
    ap.add_argument("--csv")
    ap.add_argument("flags", nargs="*")
    args = ap.parse_args()
    default_flags, keys, rate, kept = TOOLS[args.tool]
    flags = args.flags or default_flags
    rows = []
    for k in range(args.pairs):
        order = [("before", args.before), ("after", args.after)]
        if k % 2:
            order.reverse()
        for label, build in order:
            for r in run(build, args.tool, flags):
                rows.append({"pair": k, "build": label, **{c: r[c] for c in keys}, "steps_per_s": float(r[rate]),
                             **{c: r[c] for c in kept}})
        print(f"pair {k + 1} of {args.pairs} done", file=sys.stderr)
    if args.csv:
        with open(args.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    print(",".join([*keys, "before_median", "after_median", "after_over_before", *(f"{c}_{b}" for c in kept for b in ("before", "after"))]))
    for key in sorted({tuple(r[c] for c in keys) for r in rows}, key=lambda t: tuple(float(x) for x in t)):
        same = [r for r in rows if tuple(r[c] for c in keys) == key]
        b = [r for r in same if r["build"] == "before"]
        a = [r for r in same if r["build"] == "after"]
        mb, ma = statistics.median(x["steps_per_s"] for x in b), statistics.median(x["steps_per_s"] for x in a)
        extra = [str(statistics.median(float(x[c]) for x in side)) for c in kept for side in (b, a)]
        print(",".join([*key, f"{mb:.2f}", f"{ma:.2f}", f"{ma / mb:.3f}", *extra]))

if __name__ == "__main__":
    main()
