#!/usr/bin/env python3
"""The paper's beam table (EVALUATION.md, docs/accuracy.md): bend and twist at m = 6, 16, 32, 64,
boundary-aware modes and free-boundary modes with penalty pins, each against the FEM reference,
with build and static-solve times. Needs h5py/numpy only through ffcompare's JSON (none here).

    python3 scripts/beam_table.py --reference-size 8 [--build build] [--threads 2]

FEM references are computed once per scene (ffref at 1/N m elements) and reused.
Writes docs/results/beam_table.csv and prints a markdown table.
"""
import argparse, csv, json, os, subprocess, time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PAPER = {("bend", 6): 7.80e-3, ("bend", 16): 4.10e-4, ("bend", 32): 2.93e-6,
         ("twist", 6): 1.56e-4, ("twist", 16): 3.46e-6, ("twist", 32): 6.64e-6}
SCENES = {"bend": "beam_bend_static", "twist": "beam_twist_static"}
CONFIGS = {"bend": "beam_bend_modes", "twist": "beam_twist_modes"}

def run(cmd):
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def write_rows(path, rows):
    """The rows as a CSV file, their keys (the union over the rows) the columns."""
    os.makedirs(os.path.dirname(path), exist_ok=True)
    keys = list(dict.fromkeys(k for r in rows for k in r))
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)


def beam_reference(build, out, test, size, threads):
    """The FEM reference of the test's scene at 1/size m elements (ffref), computed once into out."""
    ref_dir = os.path.join(out, f"fem_{test}_h{size}")
    ref = os.path.join(ref_dir, f"{test}_static.h5")
    if not os.path.exists(ref):
        seed_modes = os.path.join(out, f"{test}_aware_seed.h5")
        run([os.path.join(build, "ffbuild"), "-c", os.path.join(ROOT, "data", "beam", CONFIGS[test] + ".json"), "-m", "6",
             "-o", seed_modes, "-q"])
        t0 = time.time()
        run([os.path.join(build, "ffref"), os.path.join(ROOT, "data", "beam", SCENES[test] + ".json"), "--modes", seed_modes,
             "--fem-size", str(1.0 / size), "-o", ref_dir, "-q", "--threads", threads])
        print(f"FEM reference {test}: {time.time() - t0:.1f} s", flush=True)
    return ref


def beam_case(build, out, test, m, holding, threads, rebuild_aware):
    """The scene of one row: its own m-mode build (aware: the regions built in; penaltyF: free
    modes held by penalties of factor F), the probe lattice."""
    aware = holding == "aware"
    modes = os.path.join(out, f"{test}_{'aware' if aware else 'free'}_m{m}.h5")
    if (aware and rebuild_aware) or not os.path.exists(modes):
        cmd = [os.path.join(build, "ffbuild"), "-m", str(m), "-o", modes, "-q", "--threads", threads]
        cmd += (["-c", os.path.join(ROOT, "data", "beam", CONFIGS[test] + ".json")] if aware
                else ["box:5x1x1", "-E", "5e6", "--poisson", "0.45", "--density", "1000"])
        run(cmd)
    with open(os.path.join(ROOT, "data", "beam", SCENES[test] + ".json")) as f:
        sc = json.load(f)
    sc["objects"][0]["modes"] = modes
    sc["objects"][0]["probes"] = os.path.join(ROOT, "data", "beam", "probes_41x9x9.txt")
    if not aware:
        sc.setdefault("solver", {})["penalty_factor"] = float(holding[len("penalty"):])
    return sc

def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--reference-size", type=int, default=8, help="FEM elements across the cross-section")
    ap.add_argument("--modes", type=int, nargs="+", default=[6, 16, 32, 64])
    ap.add_argument("--penalties", type=float, nargs="+", default=[1e2, 1e3, 1e4])
    ap.add_argument("--threads", default="2")
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "beam_table"))
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    b = lambda name: os.path.join(args.build, name)
    rows = []
    for test in ("bend", "twist"):
        ref = beam_reference(args.build, args.out, test, args.reference_size, args.threads)
        for m in args.modes:
            for holding in ["aware"] + [f"penalty{p:g}" for p in args.penalties]:
                sc = beam_case(args.build, args.out, test, m, holding, args.threads, rebuild_aware=True)
                for volumetric in ("pointwise", "auto"):
                    sc.setdefault("solver", {})["volumetric"] = volumetric
                    sc_path = os.path.join(args.out, "scene.json")
                    with open(sc_path, "w") as f:
                        json.dump(sc, f)
                    out_json = os.path.join(args.out, "cmp.json")
                    run([b("ffcompare"), sc_path, "--reference", ref, "-o", os.path.join(args.out, "cmp"), "--json", out_json,
                         "-q", "--threads", args.threads])
                    with open(out_json) as f:
                        d = json.load(f)
                    o = d["objects"][0]
                    rows.append({"test": test, "m": m, "holding": holding, "volumetric": volumetric,
                                 "normalized_mse": o["normalized_mse"], "normalized_max": o["normalized_max"],
                                 "build_s": round(o["build_seconds"], 3), "solve_s": round(d["reduced_seconds"], 3),
                                 "paper": PAPER.get((test, m), "")})
                    print(rows[-1], flush=True)
    write_rows(os.path.join(ROOT, "docs", "results", "beam_table.csv"), rows)
    print("| test | m | holding | volumetric | normalized MSE | normalized max | build (s) | solve (s) | paper |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        paper = f"{r['paper']:.2e}" if r["paper"] != "" else ""
        print(f"| {r['test']} | {r['m']} | {r['holding']} | {r['volumetric']} | {r['normalized_mse']:.2e} | "
              f"{r['normalized_max']:.2e} | {r['build_s']} | {r['solve_s']} | {paper} |")

if __name__ == "__main__":
    main()
