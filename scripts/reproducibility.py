#!/usr/bin/env python3
"""Do two arithmetics give the same modes and the same answers? Builds the beam table's bend and
twist (docs/accuracy.md) at each m under every variant, solves each static scene, and prints, per
row, the largest difference of the mode weights (relative to each mode's largest weight) and of
the probe displacements at the last frame (relative to the largest displacement) between the
first variant and each other one.

    python3 scripts/reproducibility.py [--modes 6 16 32 64] [--variant LABEL=BUILD_DIR[:blas]] ...

A variant is a build directory, optionally run against the reference BLAS and LAPACK
(':reference-blas', through LD_LIBRARY_PATH) instead of the OpenBLAS Debian links by default.
Default variants: build/ with OpenBLAS and build/ with the reference BLAS. A second build
configured with -DFREEFORM_NATIVE=OFF is a third (label=build-portable). Needs h5py.
"""
import argparse, json, os, subprocess, tempfile

import h5py
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
REFERENCE_BLAS = {"libblas.so.3": "/usr/lib/x86_64-linux-gnu/blas/libblas.so.3",
                  "liblapack.so.3": "/usr/lib/x86_64-linux-gnu/lapack/liblapack.so.3"}


def variant_env(spec, scratch):
    label, _, rest = spec.partition("=")
    build, _, blas = rest.partition(":")
    env = dict(os.environ)
    if blas == "reference-blas":
        libs = os.path.join(scratch, "reference-blas")
        os.makedirs(libs, exist_ok=True)
        for name, target in REFERENCE_BLAS.items():
            link = os.path.join(libs, name)
            if not os.path.exists(link):
                os.symlink(target, link)
        env["LD_LIBRARY_PATH"] = libs + (":" + env["LD_LIBRARY_PATH"] if env.get("LD_LIBRARY_PATH") else "")
    elif blas:
        raise SystemExit(f"variant '{spec}': unknown BLAS '{blas}' (only reference-blas)")
    return label, os.path.abspath(build), env


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--modes", type=int, nargs="+", default=[6, 16, 32, 64])
    ap.add_argument("--variant", action="append", default=[])
    ap.add_argument("--threads", default="2")
    args = ap.parse_args()
    specs = args.variant or [f"openblas={os.path.join(ROOT, 'build')}",
                             f"reference-blas={os.path.join(ROOT, 'build')}:reference-blas"]
    scratch = tempfile.mkdtemp(prefix="freeform-repro-")
    variants = [variant_env(s, scratch) for s in specs]
    print(f"| test | m | variant | weights, max relative difference | probe displacement, max relative difference |")
    print("|---|---|---|---|---|")
    for test in ("bend", "twist"):
        config = os.path.join(ROOT, "data", "beam", f"beam_{test}_modes.json")
        with open(os.path.join(ROOT, "data", "beam", f"beam_{test}_static.json")) as f:
            scene = json.load(f)
        scene["objects"][0]["probes"] = os.path.join(ROOT, "data", "beam", "probes_41x9x9.txt")
        scene["output"] = {"trajectory": "static.h5", "mesh_format": "none", "vtu": False}
        for m in args.modes:
            results = []
            for label, build, env in variants:
                out = os.path.join(scratch, f"{test}_m{m}_{label}")
                os.makedirs(out, exist_ok=True)
                modes = os.path.join(out, "modes.h5")
                subprocess.run([os.path.join(build, "ffbuild"), "-c", config, "-m", str(m), "-o", modes, "-q",
                                "--threads", args.threads], check=True, env=env, stderr=subprocess.DEVNULL)
                scene["objects"][0]["modes"] = modes
                scene_path = os.path.join(out, "scene.json")
                with open(scene_path, "w") as f:
                    json.dump(scene, f)
                subprocess.run([os.path.join(build, "ffsim"), scene_path, "-o", out, "-q", "--threads", args.threads],
                               check=True, env=env, stderr=subprocess.DEVNULL)
                with h5py.File(modes) as f:
                    weights = f["modes/weights"][()]
                with h5py.File(os.path.join(out, "static.h5")) as f:
                    u = f["probes/positions"][-1] - f["probes/rest"][()]
                results.append((label, weights, u))
            _, w0, u0 = results[0]
            for label, w, u in results[1:]:
                dw = np.max(np.abs(w - w0).max(axis=0) / np.abs(w0).max(axis=0)) if w.shape == w0.shape else float("nan")
                du = np.abs(u - u0).max() / np.abs(u0).max()
                print(f"| {test} | {m} | {label} against {results[0][0]} | {dw:.1e} | {du:.1e} |", flush=True)


if __name__ == "__main__":
    main()
