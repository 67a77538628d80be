#!/usr/bin/env python3
"""What stepping from Python costs over the C++ loop (docs/benchmarks.md, "Python"):
the beam of ../shared/EVALUATION.md (5 x 1 x 1 m, held at x <= 0.1, gravity, h = 1/60 s) at
m = 16 with its stored fitted cubature, one thread. The same simulator runs blocks of steps
from the same state, alternately by a Python loop of Simulator.step() and by
Simulator.run_steps() (the C++ loop, one call); medians over --repeat blocks of each.

    python3 scripts/python_overhead.py [--modes 16] [--steps 120] [--repeat 7]
"""
import argparse
import statistics
import time

import freeform as ff


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--modes", type=int, default=16)
    parser.add_argument("--steps", type=int, default=120)
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    ff.set_log_level("warning")
    ff.set_threads(1)
    held = ff.Region.half_space([1, 0, 0], 0.1)
    modes = ff.build("box:5x1x1", modes=args.modes, material={"E": 1e6, "nu": 0.45, "rho": 1000},
                     boundary={"held": [held]}, progress=False)
    sim = ff.Simulator(modes, gravity=[0, -9.81, 0])
    sim.add_held(held)
    sim.run_steps(30)  # the first factorisations and caches
    start_state, start_velocity = sim.state, sim.velocity
    python, native = [], []
    for _ in range(args.repeat):
        sim.set_state(start_state, start_velocity)
        t = time.perf_counter()
        for _ in range(args.steps):
            sim.step()
        python.append(time.perf_counter() - t)
        sim.set_state(start_state, start_velocity)
        t = time.perf_counter()
        sim.run_steps(args.steps)
        native.append(time.perf_counter() - t)
    p, n = statistics.median(python), statistics.median(native)
    print(f"m = {args.modes}, {args.steps} steps a block, {args.repeat} blocks each, one thread")
    print(f"Python loop: {args.steps / p:.0f} steps/s; C++ loop: {args.steps / n:.0f} steps/s; "
          f"ratio of times {p / n:.3f} (overhead {100 * (p / n - 1):+.1f}%)")


if __name__ == "__main__":
    main()
