#!/usr/bin/env python3
"""Drive a region of an object from Python every frame: a soft bar held at one end, its other
end turned and lifted by a gripper whose pose the script computes each frame.

    python3 examples/python/drive_region.py [--out out/python_drive_region]

Builds boundary-aware modes for the held and driven ends (the gripper is a handle of its own,
so it follows its target exactly), steps 120 frames, and plots the bar's middle and the twist
the gripper imposed (drive_region.png, when matplotlib is installed).
"""
import argparse
import os
from pathlib import Path

import numpy as np

import freeform as ff

REPO = Path(__file__).resolve().parents[2]


def rotation_x(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default=str(REPO / "out" / "python_drive_region"))
    parser.add_argument("--frames", type=int, default=120)
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)

    clamp = ff.Region.half_space([1, 0, 0], 0.1)        # x <= 0.1
    gripper = ff.Region.half_space([-1, 0, 0], -1.9)    # x >= 1.9
    modes = ff.build("box:2x0.4x0.4", modes=16, material={"E": 2e5, "nu": 0.4, "rho": 1000},
                     boundary={"held": [clamp], "driven": [gripper]})
    sim = ff.Simulator(modes, gravity=[0, -9.81, 0])
    sim.add_held(clamp)
    handle, exact = sim.add_driven(gripper)
    print("gripper:", "its own handle (exact)" if exact else "held by penalties")

    axis_centre = np.array([2.0, 0.2, 0.2])
    middle = sim.skin(np.array([[1.0, 0.2, 0.2], [1.0, 0.4, 0.4]]))
    track = []
    for frame in range(1, args.frames + 1):
        s = min(frame / args.frames, 1.0)
        R = rotation_x(0.5 * np.pi * s)                  # a quarter turn about the bar's axis
        t = axis_centre - R @ axis_centre + [0, 0.3 * s, 0]
        sim.set_driven_target(handle, R, t)
        report = sim.step()
        if not report.converged:
            raise SystemExit(f"frame {frame}: {report.message}")
        track.append(middle.positions(sim.state))
    track = np.array(track)
    np.save(os.path.join(args.out, "middle.npy"), track)
    twist = np.degrees(np.arctan2(*(track[:, 1] - track[:, 0])[:, [2, 1]].T)) - 45
    print(f"middle of the bar: lifted {track[-1, 0, 1] - 0.2:+.3f} m, turned {twist[-1]:.1f} degrees "
          f"(the gripper turned 90)")
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no plot")
        return
    time = np.arange(1, args.frames + 1) / 60
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot(time, np.degrees(0.5 * np.pi * np.minimum(np.arange(1, args.frames + 1) / args.frames, 1)),
            label="gripper (driven)")
    ax.plot(time, twist, label="middle of the bar")
    ax.set(xlabel="time (s)", ylabel="twist (degrees)", title="a region driven from Python")
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(args.out, "drive_region.png"), dpi=120)
    print("wrote", os.path.join(args.out, "drive_region.png"))


if __name__ == "__main__":
    main()
