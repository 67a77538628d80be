#!/usr/bin/env python3
"""The error estimate's quality on the beam table (docs/accuracy.md, "Error estimates"): for bend
and twist at each m, boundary-aware modes and free-boundary modes held by penalties, the
estimated error (ffsim's estimate) beside the true error against the FEM reference, their ratio
(the effectivity), and the estimate's cost beside the static solve's.

    python3 scripts/estimate_table.py --reference-size 10 [--modes 6 16 32 64] [--factor 4]

FEM references are ffref runs at 1/N m elements, computed once and reused (as beam_table.py).
Writes docs/results/estimate_beam.csv and prints a markdown table.
"""
import argparse, json, os

from beam_table import ROOT, beam_case, beam_reference, run, write_rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--reference-size", type=int, default=10, help="FEM elements across the cross-section")
    ap.add_argument("--modes", type=int, nargs="+", default=[6, 16, 32, 64])
    ap.add_argument("--tests", nargs="+", default=["bend", "twist"])
    ap.add_argument("--holdings", nargs="+", default=["aware", "penalty1e3"])
    ap.add_argument("--factor", type=float, default=None, help="estimate.modes_factor (default: the scene default)")
    ap.add_argument("--tolerance", type=float, default=None, help="estimate.tolerance (default: the scene default)")
    ap.add_argument("--refinement", type=float, default=None, help="estimate.kernel_refinement (default: the scene default)")
    ap.add_argument("--threads", default="2")
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "estimate_table"))
    ap.add_argument("--csv", default=os.path.join(ROOT, "docs", "results", "estimate_beam.csv"))
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    b = lambda name: os.path.join(args.build, name)
    rows = []
    for test in args.tests:
        ref = beam_reference(args.build, args.out, test, args.reference_size, args.threads)
        for m in args.modes:
            for holding in args.holdings:
                sc = beam_case(args.build, args.out, test, m, holding, args.threads, rebuild_aware=False)
                sc["output"] = {"trajectory": sc["output"]["trajectory"], "mesh_format": "none", "vtu": False}
                est = {}
                if args.factor is not None:
                    est["modes_factor"] = args.factor
                if args.refinement is not None:
                    est["kernel_refinement"] = args.refinement
                if args.tolerance is not None:
                    est["tolerance"] = args.tolerance
                if est:
                    sc["estimate"] = est
                sc_path = os.path.join(args.out, "scene.json")
                with open(sc_path, "w") as f:
                    json.dump(sc, f)
                out_json = os.path.join(args.out, "cmp.json")
                run([b("ffcompare"), sc_path, "--reference", ref, "--estimate-error", "-o", os.path.join(args.out, "cmp"),
                     "--json", out_json, "-q", "--threads", args.threads])
                with open(out_json) as f:
                    d = json.load(f)
                o = d["objects"][0]
                rows.append({"test": test, "m": m, "holding": holding, "enlarged_modes": o["enlarged_modes"],
                             "true_mse": o["normalized_mse"], "estimated_mse": o["estimated_mse"],
                             "effectivity_mse": round(o["effectivity_mse"], 3),
                             "true_max": o["normalized_max"], "estimated_max": o["estimated_max"],
                             "effectivity_max": round(o["effectivity_max"], 3),
                             "solve_s": round(d["reduced_seconds"], 3), "estimate_s": round(o["estimate_seconds"], 3)})
                print(rows[-1], flush=True)
    write_rows(args.csv, rows)
    print("| test | m | holding | true MSE | estimated | effectivity | true max | estimated | effectivity | solve (s) | estimate (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['test']} | {r['m']} | {r['holding']} | {r['true_mse']:.2e} | {r['estimated_mse']:.2e} | {r['effectivity_mse']:.2f} "
              f"| {r['true_max']:.1e} | {r['estimated_max']:.1e} | {r['effectivity_max']:.2f} | {r['solve_s']:.2f} | {r['estimate_s']:.2f} |")


if __name__ == "__main__":
    main()
