#!/usr/bin/env python3
"""Every file of the shared data through ffbuild and ffsim (docs/inputs.md).

Each file is scaled so that its longest side is 1 m (stats.json gives the raw size), its
volume is recovered (closed meshes also by alpha wrap, to compare with their own volume), the
low-x 10% of the recovered volume is held, and a short implicit-Euler scene runs under gravity.

    python3 scripts/input_table.py [--build build] [--modes 16] [--frames 30]

Writes docs/results/input_table.csv, docs/results/input_previews.png, and prints a markdown
table. Needs numpy, h5py and matplotlib (scripts/requirements-docs.txt).
"""
import argparse, csv, json, os, re

import h5py
import numpy as np

from tool_run import run

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARED = os.path.join(os.path.dirname(ROOT), "shared", "data")



def mode_stats(path):
    with h5py.File(path, "r") as f:
        meta = f["meta"].attrs
        text = lambda key: meta[key].decode() if isinstance(meta[key], bytes) else str(meta[key])
        timings = json.loads(text("timings"))
        V = f["geometry/boundary_vertices"][()]
        return {
            "kind": text("input_kind"), "method": text("volume_method"),
            "volume": float(meta["enclosed_volume"]), "input_volume": float(meta["input_volume"]),
            "quadrature": f["quadrature/points"].shape[0], "kernels": int(f["basis"].attrs["active_kernels"]),
            "build_s": sum(timings.values()), "volume_s": timings.get("volume", 0.0),
            "lo": V.min(axis=0), "hi": V.max(axis=0),
        }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--modes", type=int, default=16)
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "input_table"))
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    stats = json.load(open(os.path.join(SHARED, "stats.json")))
    ffbuild, ffsim = os.path.join(args.build, "ffbuild"), os.path.join(args.build, "ffsim")
    rows, previews = [], []
    for rel in sorted(stats):
        src = os.path.join(SHARED, rel)
        name = os.path.splitext(os.path.basename(rel))[0]
        scale = 1.0 / max(stats[rel]["bbox"])
        work = os.path.join(args.out, name)
        os.makedirs(work, exist_ok=True)
        # pass 1: the recovered volume's extent (for the held slab), free modes
        free = os.path.join(work, "free.h5")
        run([ffbuild, src, "-o", free, "--scale", repr(scale), "-m", "1", "--no-xdmf"], os.path.join(work, "free.log"))
        s = mode_stats(free)
        row = {"file": rel, "kind": s["kind"], "scale": scale}
        if s["method"] == "mesh":  # closed mesh: compare with its alpha wrap
            wrap = os.path.join(work, "wrap.h5")
            run([ffbuild, src, "-o", wrap, "--scale", repr(scale), "-m", "1", "--no-xdmf", "--volume-method", "alpha_wrap"],
                os.path.join(work, "wrap.log"))
            row["mesh_volume"] = s["input_volume"]
            row["wrap_volume"] = mode_stats(wrap)["volume"]
            row["wrap_error_pct"] = 100 * (row["wrap_volume"] / row["mesh_volume"] - 1)
        # pass 2: boundary-aware modes held at the low-x 10%, then the scene
        cut = float(s["lo"][0] + 0.1 * (s["hi"][0] - s["lo"][0]))
        modes = os.path.join(work, "modes.h5")
        run([ffbuild, src, "-o", modes, "--scale", repr(scale), "-m", str(args.modes), "--no-xdmf",
             "--held", f"halfspace:1,0,0,{cut!r}"], os.path.join(work, "build.log"))
        s = mode_stats(modes)
        row.update({"method": s["method"], "volume": s["volume"], "quadrature": s["quadrature"],
                    "kernels": s["kernels"], "build_s": s["build_s"], "volume_s": s["volume_s"]})
        scene = {"integrator": "implicit_euler", "time_step": 1 / 60, "frames": args.frames, "gravity": [0, -9.81, 0],
                 "objects": [{"modes": "modes.h5", "boundary": [
                     {"type": "held", "region": {"type": "half_space", "normal": [1, 0, 0], "offset": cut}}]}],
                 "output": {"trajectory": "trajectory.h5", "mesh_format": "ply", "vtu": False,
                            "every": args.frames, "png_frames": [-1]}}
        with open(os.path.join(work, "scene.json"), "w") as f:
            json.dump(scene, f, indent=1)
        out, _ = run([ffsim, os.path.join(work, "scene.json"), "-o", os.path.join(work, "sim"), "--threads", "1"],
                     os.path.join(work, "sim.log"))
        m = re.search(r"([0-9.]+) steps/s\), ([0-9.]+) Newton", out)
        row["ms_per_step"] = 1000 / float(m.group(1))
        row["newton_per_step"] = float(m.group(2))
        row["not_converged"] = len(re.findall(r"NOT CONVERGED", out))
        with h5py.File(os.path.join(work, "sim", "trajectory.h5"), "r") as f:
            row["finite"] = bool(np.isfinite(f["frames/z"][()]).all())
        previews.append((rel, os.path.join(work, "sim", f"object_preview_{args.frames}.png")))
        rows.append(row)
        print(f"{rel}: {row['method']} volume {row['volume']:.4g} m^3, {row['quadrature']} quadrature points, "
              f"{row['kernels']} kernels, build {row['build_s']:.2f} s, {row['ms_per_step']:.2f} ms/step", flush=True)

    os.makedirs(os.path.join(ROOT, "docs", "results"), exist_ok=True)
    keys = ["file", "kind", "scale", "method", "volume", "mesh_volume", "wrap_volume", "wrap_error_pct", "quadrature",
            "kernels", "volume_s", "build_s", "ms_per_step", "newton_per_step", "not_converged", "finite"]
    with open(os.path.join(ROOT, "docs", "results", "input_table.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{r[k]:.6g}" if isinstance(r.get(k), float) else r.get(k, "")) for k in keys})
    print("\n| file | kind | volume by | volume (m^3) | closed mesh's own | its alpha wrap | quadrature | kernels "
          "| build (s) | of which volume (s) | ms / step | Newton / step |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        own = f"{r['mesh_volume']:.4g}" if "mesh_volume" in r else "-"
        wrap = f"{r['wrap_volume']:.4g} ({r['wrap_error_pct']:+.1f}%)" if "wrap_volume" in r else "-"
        print(f"| {r['file']} | {r['kind']} | {r['method']} | {r['volume']:.4g} | {own} | {wrap} | {r['quadrature']} "
              f"| {r['kernels']} | {r['build_s']:.2f} | {r['volume_s']:.2f} | {r['ms_per_step']:.2f} | "
              f"{r['newton_per_step']:.1f} |")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    cols = 6
    nrows = (len(previews) + cols - 1) // cols
    fig, axes = plt.subplots(nrows, cols, figsize=(3 * cols, 2.4 * nrows))
    for ax in axes.flat:
        ax.axis("off")
    for ax, (rel, png) in zip(axes.flat, previews):
        if os.path.exists(png):
            ax.imshow(plt.imread(png))
        ax.set_title(rel, fontsize=8)
    fig.suptitle(f"Every shared input after {args.frames} frames under gravity, held at its low-x 10% "
                 f"(grey: rest, blue: deformed; m = {args.modes})", fontsize=10)
    fig.tight_layout()
    fig.savefig(os.path.join(ROOT, "docs", "results", "input_previews.png"), dpi=80)


if __name__ == "__main__":
    main()
