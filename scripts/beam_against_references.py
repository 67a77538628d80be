#!/usr/bin/env python3
"""The beam table's default rows (boundary-aware modes, locking-free energy) against two FEM
references, to say how much of each row's error is the reference's own (docs/accuracy.md,
"The reference's own error"): ffref at h = 1/10 m, the table's reference, and the converged reference
of scripts/fem_reference.py (an extrapolation to h = 0 where the meshes converge as a power of
h, else the finest mesh), with that reference's own estimated error. Needs numpy and h5py; writes
docs/results/beam_against_references.csv.

    python3 scripts/beam_against_references.py [--modes 6 7 16 17 32 64] [--runs out/fem_ref]
"""
import argparse
import csv
import json
import os
import subprocess

import h5py
import numpy as np

from beam_table import PAPER, ROOT, beam_case, write_rows

L = 5.0


def probes(path):
    with h5py.File(path, "r") as f:
        return f["/probes/positions"][-1]


def metric(a, b):
    d2 = ((a - b) ** 2).sum(axis=1)
    return d2.mean() / L**2, np.sqrt(d2.max()) / L


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--modes", type=int, nargs="+", default=[6, 7, 16, 17, 32, 64])
    ap.add_argument("--runs", default=os.path.join(ROOT, "out", "fem_ref"))
    ap.add_argument("--coarse", type=int, default=10, help="the table's reference: ffref at 1/N m")
    ap.add_argument("--threads", default="2")
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "beam_against_references"))
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    # each reference's estimated distance from its limit, as scripts/fem_reference.py measured it
    with open(os.path.join(ROOT, "docs", "results", "fem_reference.csv")) as f:
        own_error = {r["test"]: float(r["nmse_vs_best"]) for r in csv.DictReader(f) if r["what"].startswith("reference")}
    rows = []
    for test in ("bend", "twist"):
        coarse = probes(os.path.join(args.runs, f"fem_{test}_h{args.coarse}", f"{test}_static.h5"))
        limit = probes(os.path.join(args.runs, f"fem_{test}_reference", f"{test}_static.h5"))
        own_mse, own_max = metric(coarse, limit)
        for m in args.modes:
            scene = beam_case(args.build, args.out, test, m, "aware", args.threads, rebuild_aware=False)
            path = os.path.join(args.out, "scene.json")
            with open(path, "w") as f:
                json.dump(scene, f)
            run_dir = os.path.join(args.out, f"{test}_m{m}")
            subprocess.run([os.path.join(args.build, "ffsim"), path, "-o", run_dir, "-q", "--threads", args.threads],
                           check=True)
            x = probes(os.path.join(run_dir, f"{test}_static.h5"))
            vs_coarse, vs_limit = metric(x, coarse), metric(x, limit)
            rows.append({"test": test, "m": m, "paper": PAPER.get((test, m), ""),
                         "nmse_vs_h10": vs_coarse[0], "nmax_vs_h10": vs_coarse[1],
                         "nmse_vs_extrapolated": vs_limit[0], "nmax_vs_extrapolated": vs_limit[1],
                         "h10_vs_reference_nmse": own_mse, "h10_share": own_mse / vs_limit[0],
                         "reference_error_estimate": own_error[test],
                         "reference_error_share": own_error[test] / vs_limit[0]})
            print(rows[-1], flush=True)
    write_rows(os.path.join(ROOT, "docs", "results", "beam_against_references.csv"), rows)


if __name__ == "__main__":
    main()
