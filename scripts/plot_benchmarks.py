#!/usr/bin/env python3
"""Plots docs/results/*.csv into docs/results/*.png (regenerate the CSVs with the commands in
docs/benchmarks.md first)."""
import csv
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

results = pathlib.Path(__file__).resolve().parent.parent / "docs" / "results"


def rows(name):
    with open(results / name) as f:
        return [r for r in csv.DictReader(f)]


# build time per stage against quadrature size
scale = rows("build_scale.csv")
fig, axes = plt.subplots(1, 2, figsize=(11, 4))
for ax, prefix, title in ((axes[0], "quad_", "quadrature refined, K = 1127 kernels"),
                          (axes[1], "scale_", "kernels and quadrature refined (h_q = h_k / 4)")):
    sel = [r for r in scale if r["case"].startswith(prefix)]
    Q = [float(r["Q"]) for r in sel]
    for stage in ("basis_s", "assembly_s", "factor_s", "eigensolve_s", "total_s"):
        ax.loglog(Q, [max(float(r[stage]), 1e-4) for r in sel], "o-", label=stage[:-2])
    ax.set_xlabel("quadrature points Q")
    ax.set_ylabel("wall time (s), 2 threads")
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
fig.suptitle("ffbuild stages on the 5 x 1 x 1 beam, m = 32")
fig.tight_layout()
fig.savefig(results / "build_scale.png", dpi=110)

# simulation: steps per second against tip error of the cubature
sim = rows("sim_beam.csv")
fig, ax = plt.subplots(figsize=(6, 4))
for m in sorted({r["m"] for r in sim}, key=int):
    # one curve per m and solver variant (qn_pairs: L-BFGS pairs on the kept factorisation)
    for pairs in sorted({r.get("qn_pairs", "0") for r in sim}, key=int):
        sel = [r for r in sim if r["m"] == m and r.get("qn_pairs", "0") == pairs and float(r["tip_error_vs_full_m"]) > 0
               and r["cubature"] != "full"]
        if not sel:
            continue
        ax.loglog([float(r["tip_error_vs_full_m"]) for r in sel], [float(r["steps_per_s"]) for r in sel],
                  "o-" if pairs != "0" else "s--", label=f"m = {m}, L-BFGS pairs {pairs}")
        for r in sel:
            ax.annotate(f"{r['cubature']} {r['cubature_points']}", (float(r["tip_error_vs_full_m"]), float(r["steps_per_s"])), fontsize=7)
ax.set_xlabel("tip error after 1 s vs full quadrature (m)")
ax.set_ylabel("implicit Euler steps / s (1 thread)")
ax.set_title("beam, h = 1/60 s: fitted against grid cubature (labels: rule, points)", fontsize=9)
ax.grid(True, which="both", alpha=0.3)
ax.legend()
fig.tight_layout()
fig.savefig(results / "sim_speed_error.png", dpi=110)

# objects in contact: steps per second of a world of N cubes against N, with the targets: the
# row pushed into collisions (timed from the start), the same row standing (after settling), and
# the pushed row before the groups and the block factorisation (world_scaling_ab.csv)
world = rows("world_scaling.csv")
before = rows("world_scaling_ab.csv")
fig, ax = plt.subplots(figsize=(6, 4))
for pushed, style, label in (("1", "o-", "colliding (pushed, first 60 steps)"), ("0", "s-", "standing on the ground (after 60 steps)")):
    series = [r for r in world if r["ground"] == "1" and r["pushed"] == pushed]
    ax.loglog([int(r["objects"]) for r in series], [float(r["steps_per_second"]) for r in series], style, label=label)
series = [r for r in before if r["ground"] == "1"]
ax.loglog([int(r["objects"]) for r in series], [float(r["before_steps_per_second"]) for r in series], "o--", color="gray",
          label="colliding, one dense joint solve (before)")
ax.loglog([10, 100], [60, 10], "r*", markersize=12, label="targets: 10 objects 60/s, 100 objects 10/s")
ax.set_xlabel("objects in the world")
ax.set_ylabel("implicit Euler steps / s (1 thread)")
ax.set_title("a row of cubes on the ground (ffbench_world, m = 16)", fontsize=9)
ax.grid(True, which="both", alpha=0.3)
ax.legend(fontsize=7)
fig.tight_layout()
fig.savefig(results / "world_scaling.png", dpi=110)
print("wrote", results / "build_scale.png", results / "sim_speed_error.png", results / "world_scaling.png")
