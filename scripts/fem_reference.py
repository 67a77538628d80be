#!/usr/bin/env python3
"""A beam reference converged past its finest mesh (docs/fem.md, "An extrapolated reference"):
ffref's probe positions at several element sizes h, extrapolated to h = 0 by Richardson's rule
x(h) = x* + C h^p, with one order p per scene and frame fitted to every probe coordinate of three
successive sizes. Two triples of sizes give two extrapolations; their difference estimates the
extrapolated reference's own error. Where one order does not fit the differences (misfit above
MISFIT: they do not shrink as a power of h), the finest mesh is the reference, its error
estimated by its difference from the next finest. Writes the reference as a trajectory that
ffcompare --reference reads (the finest mesh's file with its probes replaced), and
docs/results/fem_reference.csv. Needs numpy and h5py.

    python3 scripts/fem_reference.py [--sizes 6 8 10 12] [--runs out/fem_ref]

The runs are ffref's on data/beam/beam_{bend,twist}_static.json at --fem-size 1/N, in
RUNS/fem_{bend,twist}_hN/ (scripts/fem_convergence.py makes them; so does ffref by hand).
"""
import argparse
import csv
import os
import shutil

import h5py
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
L = 5.0  # the beam's length: the metric's L
MISFIT = 0.2  # the largest relative misfit of one order to the differences of three sizes


def probes(path):
    with h5py.File(path, "r") as f:
        return f["/probes/positions"][()]


def nmse(a, b):
    return float(((a - b) ** 2).sum(axis=-1).mean() / L**2)


def nmax(a, b):
    return float(np.sqrt(((a - b) ** 2).sum(axis=-1).max()) / L)


def fit_order(h, x):
    """The order p of x(h) = x* + C h^p through three sizes h[0] > h[1] > h[2], one p for every
    coordinate: the p whose predicted ratio of successive differences fits them best."""
    d1, d2 = (x[1] - x[0]).ravel(), (x[2] - x[1]).ravel()
    best = None
    for p in np.linspace(0.5, 8, 1501):
        r = (h[1] ** p - h[0] ** p) / (h[2] ** p - h[1] ** p)
        residual = np.linalg.norm(d1 - r * d2)
        if best is None or residual < best[1]:
            best = (p, residual)
    return best[0], best[1] / max(np.linalg.norm(d1), 1e-300)


def extrapolate(h, x):
    p, misfit = fit_order(h, x)
    C = (x[2] - x[1]) / (h[2] ** p - h[1] ** p)
    return x[2] - C * h[2] ** p, p, misfit


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[6, 8, 10, 12], help="elements across the 1 m cross-section")
    ap.add_argument("--runs", default=os.path.join(ROOT, "out", "fem_ref"))
    ap.add_argument("--tests", nargs="+", default=["bend", "twist"])
    args = ap.parse_args()
    sizes = sorted(args.sizes)
    assert len(sizes) >= 3, "three sizes or more"
    rows = []
    for test in args.tests:
        files = {n: os.path.join(args.runs, f"fem_{test}_h{n}", f"{test}_static.h5") for n in sizes}
        x = {n: probes(files[n]) for n in sizes}
        frames = x[sizes[0]].shape[0]
        triples = [sizes[i:i + 3] for i in range(len(sizes) - 2)]
        extrapolated = {}
        for t in triples:
            h = [1.0 / n for n in t]
            out = np.empty_like(x[t[0]])
            orders = []
            for f in range(frames):
                if not np.any(x[t[2]][f] - x[t[0]][f]):  # the rest frame
                    out[f] = x[t[2]][f]
                    continue
                out[f], p, misfit = extrapolate(h, [x[n][f] for n in t])
                orders.append((p, misfit))
            extrapolated[tuple(t)] = (out, orders[-1])
        best_t = tuple(triples[-1])
        fits = extrapolated[best_t][1][1] <= MISFIT
        best = extrapolated[best_t][0] if fits else x[sizes[-1]]
        if fits and len(triples) > 1:
            estimate = nmse(extrapolated[tuple(triples[-2])][0][-1], best[-1])
        else:
            estimate = nmse(x[sizes[-2]][-1], x[sizes[-1]][-1])
        chosen = ("extrapolated " + "/".join(map(str, best_t))) if fits else f"h = 1/{sizes[-1]}"
        rows.append({"test": test, "what": "reference: " + chosen, "order": "", "order_misfit": "",
                     "nmse_vs_best": estimate, "nmax_vs_best": ""})
        for t, (e, (p, misfit)) in extrapolated.items():
            rows.append({"test": test, "what": "extrapolated " + "/".join(map(str, t)), "order": round(p, 3),
                         "order_misfit": misfit, "nmse_vs_best": nmse(e[-1], best[-1]), "nmax_vs_best": nmax(e[-1], best[-1])})
        for n in sizes:
            rows.append({"test": test, "what": f"h = 1/{n}", "order": "", "order_misfit": "",
                         "nmse_vs_best": nmse(x[n][-1], best[-1]), "nmax_vs_best": nmax(x[n][-1], best[-1])})
        target = os.path.join(args.runs, f"fem_{test}_reference", f"{test}_static.h5")
        os.makedirs(os.path.dirname(target), exist_ok=True)
        shutil.copyfile(files[sizes[-1]], target)
        with h5py.File(target, "r+") as f:
            f["/probes/positions"][...] = best
            if fits:
                f["/meta"].attrs["method"] = "fem-extrapolated"
                f["/meta"].attrs["reference"] = (f"Richardson extrapolation to h = 0 of ffref at h = 1/{best_t[0]}, "
                                                 f"1/{best_t[1]}, 1/{best_t[2]} m (scripts/fem_reference.py)")
        print(f"{test}: {chosen}, estimated within {estimate:.1e} (normalized MSE) of its limit; wrote {target}")
    for r in rows:
        print(r)
    path = os.path.join(ROOT, "docs", "results", "fem_reference.csv")
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    print("wrote", path)


if __name__ == "__main__":
    main()
