#!/usr/bin/env python3
"""Build the bundled Gaussian splat (a trained 3DGS udon) and drop it on the ground from Python.

    python3 examples/python/splat_drop.py [--out out/python_splat_drop]

Builds its modes from data/scenes/udon_free_modes.json (the same config the quick start's
ffbuild uses), drops it 5 cm onto a ground with friction, and writes the splat centres'
positions at every frame (positions.npy) and a plot of its lowest point and its squash over
time (splat_drop.png, when matplotlib is installed).
"""
import argparse
import os
from pathlib import Path

import numpy as np

import freeform as ff

REPO = Path(__file__).resolve().parents[2]


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default=str(REPO / "out" / "python_splat_drop"))
    parser.add_argument("--frames", type=int, default=90)
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)

    modes = ff.build(config=str(REPO / "data" / "scenes" / "udon_free_modes.json"))
    print(f"{modes.modes} modes over {len(modes.quadrature_points)} quadrature points, "
          f"{len(modes.cubature_points)}-point dynamics cubature; build stages: "
          + ", ".join(f"{name} {seconds:.2f} s" for name, seconds in modes.timings))

    # the Gaussians' centres: the points a viewer draws, and the ground's contact samples
    splats = ff.splat_centres(modes)
    lowest = splats[:, 1].min()
    sim = ff.Simulator(modes, gravity=[0, -9.81, 0])
    sim.set_ground(splats, normal=[0, 1, 0], offset=lowest - 0.05, friction=0.5)
    centres = sim.skin(splats)
    frames = [centres.positions(sim.state)]
    for _ in range(args.frames):
        report = sim.step()
        if not report.converged:
            raise SystemExit(f"step at t = {sim.time:.3f} s did not converge: {report.message}")
        frames.append(centres.positions(sim.state))
    frames = np.array(frames)
    np.save(os.path.join(args.out, "positions.npy"), frames)
    height = frames[:, :, 1].max(axis=1) - frames[:, :, 1].min(axis=1)
    print(f"landed: lowest point {frames[-1, :, 1].min() - (lowest - 0.05):.2e} m above the ground, "
          f"height {height[-1] / height[0]:.3f} of its rest height, ground force {sim.ground_force()[1]:.3f} N "
          f"(weight {9.81 * sim.mass:.3f} N)")
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no plot")
        return
    t = np.arange(len(frames)) * (1 / 60)
    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.5))
    a.plot(t, frames[:, :, 1].min(axis=1) - (lowest - 0.05))
    a.set(xlabel="time (s)", ylabel="lowest centre above ground (m)", title="udon splat dropped 5 cm")
    b.scatter(frames[-1, :, 0], frames[-1, :, 1], s=1, label=f"t = {t[-1]:.2f} s")
    b.scatter(frames[0, :, 0], frames[0, :, 1], s=1, alpha=0.3, label="rest")
    b.set(xlabel="x (m)", ylabel="y (m)", aspect="equal", title="splat centres, side view")
    b.legend(markerscale=5)
    fig.tight_layout()
    fig.savefig(os.path.join(args.out, "splat_drop.png"), dpi=120)
    print("wrote", os.path.join(args.out, "splat_drop.png"))


if __name__ == "__main__":
    main()
