#!/usr/bin/env python3
"""FEM reference convergence on the paper's beam (docs/accuracy.md): runs ffref on the bend and
twist scenes at several element sizes and reports each run's error against the finest one in
the metric of EVALUATION.md. Needs h5py and numpy; writes docs/results/fem_convergence.csv.

    python3 scripts/fem_convergence.py [--sizes 4 6 8 10] [--build build]
"""
import argparse, csv, os, subprocess, time
import h5py
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

def probes(path):
    with h5py.File(path, "r") as f:
        return f["/probes/positions"][-1]

def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[4, 6, 8, 10], help="elements across the 1 m cross-section")
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "fem_convergence"))
    args = ap.parse_args()
    rows = []
    for scene, modes_cfg in (("beam_bend_static", "beam_bend_modes"), ("beam_twist_static", "beam_twist_modes")):
        modes = os.path.join(ROOT, "out", modes_cfg + ".h5")
        if not os.path.exists(modes):
            subprocess.run([os.path.join(args.build, "ffbuild"), "-c", os.path.join(ROOT, "data", "beam", modes_cfg + ".json"),
                            "-o", modes, "-q"], check=True)
        results = {}
        for n in args.sizes:
            out = os.path.join(args.out, f"{scene}_h{n}")
            t0 = time.time()
            subprocess.run([os.path.join(args.build, "ffref"), os.path.join(ROOT, "data", "beam", scene + ".json"),
                            "--modes", modes, "--fem-size", str(1.0 / n), "-o", out, "-q"], check=True)
            traj = [f for f in os.listdir(out) if f.endswith(".h5")][0]
            results[n] = (probes(os.path.join(out, traj)), time.time() - t0)
        finest = max(args.sizes)
        for n in args.sizes:
            d = np.linalg.norm(results[n][0] - results[finest][0], axis=1)
            tip = results[n][0][np.argmax(np.linalg.norm(results[n][0], axis=1))]
            rows.append({"scene": scene, "elements_across": n, "h": 1.0 / n, "seconds": round(results[n][1], 2),
                         "nmse_vs_finest": (d ** 2).mean() / 25.0, "nmax_vs_finest": d.max() / 5.0})
            print(rows[-1])
    os.makedirs(os.path.join(ROOT, "docs", "results"), exist_ok=True)
    with open(os.path.join(ROOT, "docs", "results", "fem_convergence.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)

if __name__ == "__main__":
    main()
