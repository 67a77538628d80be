#!/usr/bin/env python3
"""The real-shape protocol of ../shared/EVALUATION.md (docs/accuracy.md).

Every closed mesh of ../shared/data/meshes is scaled so that its longest side is 1 m
(E = 5e6 Pa by default, nu = 0.45, rho = 1000); the material within 5% of the extent at the
low end of the longest axis is held (boundary-aware modes, m = 32 by default); three static
loads:
  gravity  9.81 m/s^2 across the longest axis (-y, or -x when y is the longest axis);
  point    the (quadrature) point farthest from the held region pulled across the axis by 3/8 of the
           weight (the tip load that bends a uniform cantilever as far as its own weight);
  side     the material within 5% at the high end pulled along the axis, total force
           0.02 E V / extent (about 2% mean axial strain).
Each is compared with the FEM reference (ffref, P2, CGAL mesh) at rest points sampled inside
(every k-th quadrature point of a default build, about 2000), and the FEM is run again 1.5x coarser
to show how far the reference itself is from its limit.

    python3 scripts/real_shapes.py [--build build] [--modes 32] [--fem-size 0.06] [--shapes spot bunny]
        [--poisson 0.49] [--volumetric pointwise] [--csv docs/results/other.csv] [--resume]

Writes docs/results/real_shapes.csv and prints a markdown table. Needs numpy and h5py.
"""
import argparse, csv, hashlib, json, os, re

import h5py
import numpy as np

from tool_run import run

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARED = os.path.join(os.path.dirname(ROOT), "shared", "data")
RHO, G = 1000.0, 9.81



def halfspace_arg(normal, offset):
    return "halfspace:" + ",".join(repr(float(v)) for v in (*normal, offset))


def region(normal, offset):
    return {"type": "half_space", "normal": [float(v) for v in normal], "offset": float(offset)}


def write_csv(path, rows):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--modes", type=int, default=32)
    ap.add_argument("--fem-size", type=float, default=0.06, help="FEM tet edge (m, object scaled to 1 m)")
    ap.add_argument("--kernel-spacing", type=float, default=0, help="ffbuild --kernel-spacing (0: its default)")
    ap.add_argument("--youngs", type=float, default=5e6,
                    help="E (Pa); the beam's 5e6 by default (1e6 folds the armadillo over by its own height)")
    ap.add_argument("--poisson", type=float, default=0.45, help="nu (docs/accuracy.md reports 0.45 and 0.49)")
    ap.add_argument("--volumetric", default="auto", choices=["auto", "pointwise"],
                    help="ffsim's solver.volumetric: auto (the locking-free default) or the plain law")
    ap.add_argument("--probes", type=int, default=2000)
    ap.add_argument("--shapes", nargs="*", help="file stems to run (default: every closed mesh)")
    ap.add_argument("--threads", default="2")
    ap.add_argument("--estimate-error", action="store_true",
                    help="also the reduced run's a-posteriori estimate of its error and its effectivity (docs/accuracy.md)")
    ap.add_argument("--resume", action="store_true",
                    help="reuse the mode files and comparisons an interrupted run left in --out")
    ap.add_argument("--csv", default=os.path.join(ROOT, "docs", "results", "real_shapes.csv"))
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "real_shapes"))
    args = ap.parse_args()
    os.environ.setdefault("OPENBLAS_NUM_THREADS", args.threads)  # CHOLMOD's BLAS spins when oversubscribed
    b = lambda name: os.path.join(args.build, name)
    stats = json.load(open(os.path.join(SHARED, "stats.json")))
    files = sorted(k for k in stats if k.startswith("meshes/"))
    if args.shapes:
        files = [f for f in files if os.path.splitext(os.path.basename(f))[0] in args.shapes]
    rows = []
    for rel in files:
        name = os.path.splitext(os.path.basename(rel))[0]
        src = os.path.join(SHARED, rel)
        scale = 1.0 / max(stats[rel]["bbox"])
        work = os.path.join(args.out, name)
        os.makedirs(work, exist_ok=True)
        # the scaled surface's extent, from a one-mode free build
        extent_file = os.path.join(work, "extent.h5")
        run([b("ffbuild"), src, "-o", extent_file, "--scale", repr(scale), "-m", "1", "--no-xdmf", "--no-cubature",
             "-q"], os.path.join(work, "extent.log"))
        with h5py.File(extent_file, "r") as f:
            V = f["geometry/boundary_vertices"][()]
            Q = f["quadrature/points"][()]
        # rest points: every k-th quadrature point of the default-settings build, the same for
        # every kernel spacing a sweep tries (so one FEM reference serves them all)
        stride = max(1, len(Q) // args.probes)
        probes = Q[::stride]
        probe_file = os.path.join(work, "probes.txt")
        np.savetxt(probe_file, probes, header=f"every {stride}th quadrature point of the default {name} build")
        lo, hi = V.min(axis=0), V.max(axis=0)
        axis = int(np.argmax(hi - lo))
        ext = float(hi[axis] - lo[axis])
        e = np.eye(3)[axis]
        held = (e, lo[axis] + 0.05 * ext)          # n.X <= d
        opposite = (-e, -(hi[axis] - 0.05 * ext))  # X_axis >= hi - 5%
        down = -np.eye(3)[0 if axis == 1 else 1]
        # the point farthest from the held region, from the same fixed sample: a scene's
        # "farthest_from" would pick it from each build's own quadrature, and the FEM reference
        # must pull the same point as every build it is compared with
        tip = Q[int(np.argmax(Q[:, axis]))]

        tag = f"m{args.modes}" + (f"_hk{args.kernel_spacing:g}" if args.kernel_spacing > 0 else "")
        tag += f"_nu{args.poisson:g}" if args.poisson != 0.45 else ""
        scene_tag = tag + ("_pointwise" if args.volumetric == "pointwise" else "")
        cmp_tag = scene_tag + ("_estimate" if args.estimate_error else "")
        modes = os.path.join(work, f"modes_{tag}.h5")
        cmd = [b("ffbuild"), src, "-o", modes, "--scale", repr(scale), "-m", str(args.modes), "--no-xdmf",
               "--no-cubature", "-E", repr(args.youngs), "--poisson", repr(args.poisson), "--density", repr(RHO),
               "--held", halfspace_arg(*held), "--threads", args.threads, "-q"]
        if args.kernel_spacing > 0:
            cmd += ["--kernel-spacing", repr(args.kernel_spacing)]
        if not (args.resume and os.path.exists(modes)):
            run(cmd, os.path.join(work, f"build_{tag}.log"))
        with h5py.File(modes, "r") as f:
            meta = f["meta"].attrs
            text = lambda key: meta[key].decode() if isinstance(meta[key], bytes) else str(meta[key])
            build_s = sum(json.loads(text("timings")).values())
            kernel_spacing = float(json.loads(text("parameters"))["kernel"]["spacing"])
            volume = float(meta["enclosed_volume"])
            quadrature = f["quadrature/points"].shape[0]
            kernels = int(f["basis"].attrs["active_kernels"])
        weight = RHO * G * volume
        loads = {
            "gravity": {"gravity": list(G * down)},
            "point": {"pull": {"type": "pull", "force": list(0.375 * weight * down), "points": [tip.tolist()]}},
            "side": {"pull": {"type": "pull", "force": list(0.02 * args.youngs * volume / ext * e), "region": region(*opposite)}},
        }
        for load, spec in loads.items():
            boundary = [{"type": "held", "region": region(*held)}]
            if "pull" in spec:
                boundary.append(spec["pull"])
            scene = {"integrator": "static", "load_steps": 4, "gravity": spec.get("gravity", [0, 0, 0]),
                     "solver": {"volumetric": args.volumetric},
                     "objects": [{"modes": os.path.basename(modes), "probes": "probes.txt", "boundary": boundary}],
                     "output": {"trajectory": f"{load}.h5", "mesh_format": "none", "vtu": False}}
            scene_path = os.path.join(work, f"{load}_{scene_tag}.json")
            with open(scene_path, "w") as f:
                json.dump(scene, f, indent=1)
            refs = {}
            fem_size = min(args.fem_size, 0.5 * float(np.min(hi - lo)))  # two elements across a thin plate
            for level, h in (("ref", fem_size), ("coarse", 1.5 * fem_size)):
                # cached per probe set, load and E: a change of any computes a new reference
                material = [args.youngs] + ([args.poisson] if args.poisson != 0.45 else [])  # keeps 0.45's old keys
                key = hashlib.sha1(probes.tobytes() + json.dumps([spec, held[1], *material]).encode()).hexdigest()[:8]
                ref_dir = os.path.join(work, f"fem_{load}_h{h:g}_{key}")
                refs[level] = os.path.join(ref_dir, f"{load}.h5")
                if not os.path.exists(os.path.join(ref_dir, "seconds")):  # written once the run completed
                    _, t = run([b("ffref"), scene_path, "--fem-size", repr(h), "-o", ref_dir, "--threads",
                             args.threads], os.path.join(ref_dir + ".log"))
                    with open(os.path.join(ref_dir, "seconds"), "w") as f:
                        f.write(f"{t}\n")
            fem_s = float(open(os.path.join(os.path.dirname(refs["ref"]), "seconds")).read())
            fem_dofs = int(re.search(r"(\d+) free dofs;", open(os.path.dirname(refs["ref"]) + ".log").read()).group(1))
            with h5py.File(refs["ref"], "r") as f:
                ref_final = f["probes/positions"][-1]
            with h5py.File(refs["coarse"], "r") as f:
                coarse_final = f["probes/positions"][-1]
            fem_self = float(np.mean(np.sum((coarse_final - ref_final) ** 2, axis=1)))  # L = 1 m
            out_json = os.path.join(work, f"cmp_{load}_{cmp_tag}.json")
            if not (args.resume and os.path.exists(out_json)):
                run([b("ffcompare"), scene_path, "--reference", refs["ref"], "-o", os.path.join(work, f"cmp_{load}_{cmp_tag}"),
                     "--json", out_json, "-q", "--threads", args.threads] + (["--estimate-error"] if args.estimate_error else []),
                    os.path.join(work, f"cmp_{load}_{cmp_tag}.log"))
            d = json.load(open(out_json))
            o = d["objects"][0]
            disp = float(np.max(np.linalg.norm(ref_final - probes, axis=1)))
            rows.append({"shape": name, "load": load, "m": args.modes, "poisson": args.poisson, "volumetric": args.volumetric, "kernel_spacing": kernel_spacing, "kernels": kernels, "quadrature": quadrature,
                         "probes": len(probes), "L": o["length"], "largest_displacement": disp,
                         "normalized_mse": o["normalized_mse"], "normalized_max": o["normalized_max"],
                         "fem_coarse_vs_ref_mse": fem_self, "build_s": o["build_seconds"],
                         "solve_s": d["reduced_seconds"], "fem_s": fem_s, "fem_free_dofs": fem_dofs})
            if args.estimate_error:
                rows[-1].update({"estimated_mse": o["estimated_mse"], "effectivity_mse": o["effectivity_mse"],
                                 "estimated_max": o["estimated_max"], "effectivity_max": o["effectivity_max"],
                                 "enlarged_modes": o["enlarged_modes"], "estimate_s": o["estimate_seconds"]})
            print({k: (f"{v:.4g}" if isinstance(v, float) else v) for k, v in rows[-1].items()}, flush=True)
            write_csv(args.csv, rows)  # after every row: a stopped run keeps what it finished
    if not rows:
        raise SystemExit("no shape matched --shapes")
    print("\n| shape | load | kernels | largest displacement (m) | normalized MSE | normalized max | FEM 1.5h vs h | "
          "build (s) | reduced solve (s) | FEM solve (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['shape']} | {r['load']} | {r['kernels']} | {r['largest_displacement']:.3f} | {r['normalized_mse']:.2e} "
              f"| {r['normalized_max']:.2e} | {r['fem_coarse_vs_ref_mse']:.1e} | {r['build_s']:.2f} | {r['solve_s']:.2f} "
              f"| {r['fem_s']:.1f} |")
    if args.estimate_error:
        print("\n| shape | load | normalized MSE | estimated | effectivity | normalized max | estimated | effectivity | FEM 1.5h vs h | "
              "solve (s) | estimate (s) |")
        print("|---|---|---|---|---|---|---|---|---|---|---|")
        for r in rows:
            print(f"| {r['shape']} | {r['load']} | {r['normalized_mse']:.2e} | {r['estimated_mse']:.2e} | {r['effectivity_mse']:.2f} "
                  f"| {r['normalized_max']:.2e} | {r['estimated_max']:.2e} | {r['effectivity_max']:.2f} "
                  f"| {r['fem_coarse_vs_ref_mse']:.1e} | {r['solve_s']:.2f} | {r['estimate_s']:.2f} |")
    for load in ("gravity", "point", "side"):
        sel = [r for r in rows if r["load"] == load]
        if sel:
            print(f"| mean | {load} | | | {np.mean([r['normalized_mse'] for r in sel]):.2e} | "
                  f"{np.mean([r['normalized_max'] for r in sel]):.2e} | | {np.mean([r['build_s'] for r in sel]):.2f} | | |")


if __name__ == "__main__":
    main()
