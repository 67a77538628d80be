#!/usr/bin/env python3
"""The scene choosing its own m (docs/accuracy.md, "Error estimates"): for targets of the
normalized MSE, ffsim's `estimate.target_mse` picks the fewest modes of a 64-mode beam file
whose estimated error meets the target; ffcompare gives the true error of that choice against
the FEM reference, and of every m of the ladder, so the table shows whether the choice meets the
target and how far it is from the smallest m that does.

    python3 scripts/choose_modes.py [--targets 1e-4 1e-5 1e-6] [--tests bend twist]

Writes docs/results/choose_modes.csv and prints a markdown table.
"""
import argparse, json, os

from beam_table import ROOT, beam_case, beam_reference, run, write_rows

LADDER = [4, 6, 8, 12, 16, 24, 32, 48, 64]


def compare(build, out, sc, ref, threads, estimate):
    sc_path = os.path.join(out, "scene.json")
    with open(sc_path, "w") as f:
        json.dump(sc, f)
    out_json = os.path.join(out, "cmp.json")
    run([os.path.join(build, "ffcompare"), sc_path, "--reference", ref, "-o", os.path.join(out, "cmp"), "--json", out_json, "-q",
         "--threads", threads] + (["--estimate-error"] if estimate else []))
    with open(out_json) as f:
        return json.load(f)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--reference-size", type=int, default=10)
    ap.add_argument("--targets", type=float, nargs="+", default=[1e-4, 1e-5, 1e-6])
    ap.add_argument("--tests", nargs="+", default=["bend", "twist"])
    ap.add_argument("--threads", default="2")
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "choose_modes"))
    ap.add_argument("--csv", default=os.path.join(ROOT, "docs", "results", "choose_modes.csv"))
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    rows = []
    for test in args.tests:
        ref = beam_reference(args.build, args.out, test, args.reference_size, args.threads)
        base = beam_case(args.build, args.out, test, 64, "aware", args.threads, rebuild_aware=False)
        base["output"] = {"trajectory": base["output"]["trajectory"], "mesh_format": "none", "vtu": False}
        true = {}
        for m in LADDER:
            sc = json.loads(json.dumps(base))
            sc["objects"][0]["use_modes"] = m
            true[m] = compare(args.build, args.out, sc, ref, args.threads, False)["objects"][0]["normalized_mse"]
            print(f"{test} m = {m}: true normalized MSE {true[m]:.3e}", flush=True)
        for target in args.targets:
            sc = json.loads(json.dumps(base))
            sc["estimate"] = {"target_mse": target}
            try:
                d = compare(args.build, args.out, sc, ref, args.threads, True)
            except Exception as e:  # the file's modes do not reach the target: ffsim refused, as it should say
                rows.append({"test": test, "target": target, "chosen_m": "refused", "estimated_mse": "", "true_mse": "",
                             "meets": "", "smallest_m": next((m for m in LADDER if true[m] <= target), "none"), "steps_apart": "",
                             "seconds": ""})
                print(rows[-1], flush=True)
                continue
            o = d["objects"][0]
            chosen = o["modes"]
            smallest = next((m for m in LADDER if true[m] <= target), None)
            rows.append({"test": test, "target": target, "chosen_m": chosen, "estimated_mse": o["estimated_mse"],
                         "true_mse": o["normalized_mse"], "meets": o["normalized_mse"] <= target,
                         "smallest_m": smallest if smallest else "none",
                         "steps_apart": LADDER.index(chosen) - LADDER.index(smallest) if smallest else "",
                         "choice": o.get("modes_choice", "")})
            print(rows[-1], flush=True)
    write_rows(args.csv, rows)
    print("| test | target | chosen m | its estimate | its true error | meets | smallest m that meets | ladder steps apart |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        est = f"{r['estimated_mse']:.2e}" if r["estimated_mse"] != "" else ""
        tru = f"{r['true_mse']:.2e}" if r["true_mse"] != "" else ""
        print(f"| {r['test']} | {r['target']:g} | {r['chosen_m']} | {est} | {tru} | {r['meets']} | {r['smallest_m']} | {r['steps_apart']} |")


if __name__ == "__main__":
    main()
