#!/usr/bin/env python3
"""Plots for docs/fem.md and docs/accuracy.md from the CSVs in docs/results:
fem_convergence.png (FEM error against element size) and beam_table.png (reduced error against
m for each way of holding the beam and each volumetric treatment, beside the paper's figures).

    python3 scripts/plot_accuracy.py
"""
import csv, os
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import matplotlib.ticker

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RES = os.path.join(ROOT, "docs", "results")

def rows(name):
    with open(os.path.join(RES, name)) as f:
        return list(csv.DictReader(f))

def fem_convergence():
    r = [x for x in rows("fem_convergence.csv") if float(x["nmse_vs_finest"]) > 0]
    fig, ax = plt.subplots(figsize=(5, 3.5))
    for scene in sorted({x["scene"] for x in r}):
        pts = [(float(x["h"]), float(x["nmse_vs_finest"])) for x in r if x["scene"] == scene]
        ax.loglog(*zip(*pts), "o-", label=scene.replace("beam_", "").replace("_static", ""))
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xticks([0.125, 1 / 6, 0.25], ["1/8", "1/6", "1/4"])
    ax.set_xlabel("tet edge h (m)")
    ax.set_ylabel("normalized MSE vs h = 1/10")
    ax.set_title("FEM reference (P2 tets) under refinement")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(RES, "fem_convergence.png"), dpi=120)

def beam_table():
    r = rows("beam_table.csv")
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, test in zip(axes, ("bend", "twist")):
        t = [x for x in r if x["test"] == test]
        for holding in dict.fromkeys(x["holding"] for x in t):
            for vol, style in (("pointwise", "--"), ("auto", "-")):
                pts = [(int(x["m"]), float(x["normalized_mse"])) for x in t if x["holding"] == holding and x["volumetric"] == vol]
                if pts:
                    ax.loglog(*zip(*pts), style, marker="o", label=f"{holding}, {vol}")
        paper = [(int(x["m"]), float(x["paper"])) for x in t if x["paper"] and x["holding"] == "aware" and x["volumetric"] == "auto"]
        if paper:
            ax.loglog(*zip(*paper), "k*", markersize=12, label="paper (FreeForm)")
        ax.set_title(f"beam {test}")
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xticks([6, 16, 32, 64], ["6", "16", "32", "64"])
        ax.set_xlabel("modes m")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("normalized MSE vs FEM (h = 1/10)")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(RES, "beam_table.png"), dpi=120)

if __name__ == "__main__":
    fem_convergence()
    if os.path.exists(os.path.join(RES, "beam_table.csv")):
        beam_table()
