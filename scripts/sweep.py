#!/usr/bin/env python3
"""Speed against error on the beam (../shared/EVALUATION.md "Speed against error"; docs/accuracy.md).

One knob at a time is moved from the defaults (m = 16, h_k = 0.25 m, support 2.5 h_k,
h_q = h_k / 4, the fitted cubature, h = 1/60 s); every configuration is measured three ways:
  static   the static bend (8 load steps) against the FEM (P2, h = 1/4 m): the modes' accuracy;
  dynamic  1 s of implicit Euler under gravity against the FEM's implicit Euler at the same
           time step (both swing from rest), normalized MSE at t = 1 s;
  cost     the modes' build time (ffbuild, without the cubature fit, reported apart) and the
           time per dynamic step (one thread).
The time step itself is compared against an FEM run at 1/240 s at t = 1 s (implicit Euler's
own damping is then part of the error).

    python3 scripts/sweep.py [--build build] [--fem-size 0.25]

Writes docs/results/sweep.csv and docs/results/sweep.png and prints a markdown table.
Needs numpy, h5py and matplotlib (scripts/requirements-docs.txt).
"""
import argparse, csv, json, os, time

import h5py
import numpy as np

from tool_run import run

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BEAM = os.path.join(ROOT, "data", "beam")
HELD = {"type": "half_space", "normal": [1, 0, 0], "offset": 0.1}
L = 5.0



def scene(modes, dt=None, cubature_points=None):
    obj = {"modes": modes, "probes": os.path.join(BEAM, "probes_41x9x9.txt"),
           "boundary": [{"type": "held", "region": HELD}]}
    if cubature_points == "full":
        obj["cubature"] = "full"
    elif cubature_points is not None:
        obj["cubature_points"] = cubature_points
    if dt is None:
        s = {"integrator": "static", "load_steps": 8}
    else:
        s = {"integrator": "implicit_euler", "time_step": dt, "frames": int(round(1.0 / dt))}
    s.update({"gravity": [0, -9.81, 0], "objects": [obj],
              "output": {"trajectory": "run.h5", "mesh_format": "none", "vtu": False}})
    return s


def final_probes(path):
    with h5py.File(path, "r") as f:
        return f["frames/time"][-1], f["probes/positions"][-1]


def nmse(a, b):
    return float(np.mean(np.sum((a - b) ** 2, axis=1)) / L ** 2)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--fem-size", type=float, default=0.25)
    ap.add_argument("--threads", default="2")
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "sweep"))
    ap.add_argument("--plot-only", action="store_true", help="redraw sweep.png from docs/results/sweep.csv")
    args = ap.parse_args()
    if args.plot_only:
        plot(read_csv(os.path.join(ROOT, "docs", "results", "sweep.csv")))
        return
    os.makedirs(args.out, exist_ok=True)
    b = lambda name: os.path.join(args.build, name)
    w = lambda name: os.path.join(args.out, name)

    def write_scene(name, s):
        with open(w(name), "w") as f:
            json.dump(s, f, indent=1)
        return w(name)

    # FEM references (from a mode file the FEM takes the surface and the material)
    seed = w("seed.h5")
    if not os.path.exists(seed):
        run([b("ffbuild"), "-c", os.path.join(BEAM, "beam_bend_modes.json"), "-m", "6", "-o", seed, "--no-cubature",
             "--no-xdmf", "-q"], w("seed.log"))  # the FEM takes the material from it
    refs = {}
    for name, dt in (("static", None), ("dyn60", 1 / 60), ("dyn240", 1 / 240)):
        ref_dir = w(f"fem_{name}_h{args.fem_size:g}")
        refs[name] = os.path.join(ref_dir, "run.h5")
        if not os.path.exists(ref_dir + ".done"):  # the trajectory grows frame by frame; this marks a finished run
            t = time.perf_counter()
            run([b("ffref"), write_scene(f"fem_{name}.json", scene(seed, dt)), "--fem-size", repr(args.fem_size),
                 "-o", ref_dir, "-q", "--threads", args.threads], ref_dir + ".log")
            open(ref_dir + ".done", "w").write(f"{time.perf_counter() - t:.1f} s\n")
            print(f"FEM {name}: {time.perf_counter() - t:.1f} s", flush=True)

    def build(tag, extra):
        modes = w(f"modes_{tag}.h5")
        cmd = [b("ffbuild"), "-c", os.path.join(BEAM, "beam_bend_modes.json"), "-o", modes, "--no-xdmf", "-q",
               "--threads", args.threads] + extra
        run(cmd, w(f"build_{tag}.log"))
        with h5py.File(modes, "r") as f:
            meta = f["meta"].attrs
            timings = json.loads(meta["timings"])
            params = json.loads(meta["parameters"])
            kernels = int(f["basis"].attrs["active_kernels"])
            Q = f["quadrature/points"].shape[0]
            P = f["cubature/weights"].shape[0] if "cubature" in f else 0
        return modes, {"build_s": sum(v for k, v in timings.items() if k != "cubature"),
                       "cubature_fit_s": timings.get("cubature", 0.0), "kernels": kernels, "quadrature": Q,
                       "stored_cubature_points": P, "kernel_spacing": params["kernel"]["spacing"],
                       "kernel_radius": params["kernel"]["radius"], "quad_spacing": params["quadrature"]["spacing"]}

    def compare(tag, s, ref):
        out_json = w(f"cmp_{tag}.json")
        run([b("ffcompare"), write_scene(f"scene_{tag}.json", s), "--reference", ref, "-o", w(f"cmp_{tag}"),
             "--json", out_json, "-q", "--threads", "1"], w(f"cmp_{tag}.log"))
        d = json.load(open(out_json))
        return d["objects"][0]["normalized_mse"], 1e3 * d["reduced_seconds"] / max(1, d["reduced_steps"])

    rows = []
    knobs = [("default", "", [])]
    knobs += [("m", str(m), ["-m", str(m)]) for m in (6, 32, 64)]
    knobs += [("kernel_spacing", f"{hk:g}", ["--kernel-spacing", repr(hk)]) for hk in (0.5, 1 / 3, 0.2, 1 / 6)]
    knobs += [("kernel_radius", f"{r:g}", ["--kernel-radius", repr(r)]) for r in (2.0, 3.0, 3.5)]
    knobs += [("quad_spacing", f"h_k/{d}", ["--quad-spacing", repr(0.25 / d)]) for d in (2, 3, 6)]
    for knob, value, extra in knobs:
        tag = f"{knob}_{value}".replace("/", "_") if knob != "default" else "default"
        modes, row = build(tag, extra)
        row.update({"knob": knob, "value": value or "defaults"})
        row["static_nmse"], row["static_ms_per_step"] = compare(f"{tag}_static", scene(modes), refs["static"])
        row["dynamic_nmse"], row["ms_per_step"] = compare(f"{tag}_dyn", scene(modes, 1 / 60), refs["dyn60"])
        rows.append(row)
        print(row, flush=True)
    # the cubature size and the time step, on the default modes
    default_modes = w("modes_default.h5")
    base = next(r for r in rows if r["knob"] == "default")
    for P in (100, 200, 400, 1000, "full"):
        row = {k: base[k] for k in ("build_s", "kernels", "quadrature", "kernel_spacing", "kernel_radius", "quad_spacing")}
        row.update({"knob": "cubature_points", "value": str(P), "cubature_fit_s": ""})
        row["dynamic_nmse"], row["ms_per_step"] = compare(f"cub{P}", scene(default_modes, 1 / 60, P), refs["dyn60"])
        rows.append(row)
        print(row, flush=True)
    _, ref240 = final_probes(refs["dyn240"])
    for n in (30, 60, 120, 240):
        s = scene(default_modes, 1.0 / n)
        out = w(f"dt{n}")
        log, _ = run([b("ffsim"), write_scene(f"scene_dt{n}.json", s), "-o", out, "--threads", "1"], w(f"dt{n}.log"))
        t, x = final_probes(os.path.join(out, "run.h5"))
        assert abs(t - 1.0) < 1e-9, t
        rate = float(log.split(" steps/s")[0].rsplit("(", 1)[1])
        row = {k: base[k] for k in ("build_s", "kernels", "quadrature", "kernel_spacing", "kernel_radius", "quad_spacing")}
        row.update({"knob": "time_step", "value": f"1/{n}", "dynamic_nmse_vs_fem_1_240": nmse(x, ref240),
                    "ms_per_step": 1e3 / rate, "ms_per_simulated_s": 1e3 * n / rate})
        rows.append(row)
        print(row, flush=True)

    keys = ["knob", "value", "static_nmse", "dynamic_nmse", "dynamic_nmse_vs_fem_1_240", "build_s", "cubature_fit_s",
            "ms_per_step", "ms_per_simulated_s", "static_ms_per_step", "kernels", "quadrature", "stored_cubature_points",
            "kernel_spacing", "kernel_radius", "quad_spacing"]
    path = os.path.join(ROOT, "docs", "results", "sweep.csv")
    with open(path, "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=keys)
        wr.writeheader()
        for r in rows:
            wr.writerow({k: (f"{r[k]:.6g}" if isinstance(r.get(k), float) else r.get(k, "")) for k in keys})
    print("| knob | value | static bend NMSE | dynamic NMSE | build (s) | cubature fit (s) | ms / step |")
    print("|---|---|---|---|---|---|---|")
    fmt = lambda v, f: (f % v) if isinstance(v, float) else "-"
    for r in rows:
        dyn = r.get("dynamic_nmse", r.get("dynamic_nmse_vs_fem_1_240"))
        print(f"| {r['knob']} | {r['value']} | {fmt(r.get('static_nmse'), '%.2e')} | {fmt(dyn, '%.2e')} | "
              f"{fmt(r.get('build_s'), '%.2f')} | {fmt(r.get('cubature_fit_s'), '%.1f')} | {fmt(r.get('ms_per_step'), '%.2f')} |")
    plot(rows)


def read_csv(path):
    rows = []
    for r in csv.DictReader(open(path)):
        row = {}
        for k, v in r.items():
            try:
                row[k] = float(v) if k not in ("knob", "value") and v != "" else v
            except ValueError:
                row[k] = v
        rows.append(row)
    return rows


def cost_per_simulated_second(r):
    """ms of compute for 1 s of simulated time: what a time step has to be judged by."""
    if isinstance(r.get("ms_per_simulated_s"), float):
        return r["ms_per_simulated_s"]
    return 60.0 * r["ms_per_step"]  # every other row runs at h = 1/60 s


def plot(rows):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    out = os.path.join(ROOT, "docs", "results")
    base = next(r for r in rows if r["knob"] == "default")
    build_knobs = ["m", "kernel_spacing", "kernel_radius", "quad_spacing"]
    fig, axes = plt.subplots(1, 3, figsize=(17, 4.8))
    for knob in build_knobs + ["cubature_points", "time_step"]:
        sel = [r for r in rows if r["knob"] == knob]
        if knob in build_knobs:
            sel = sorted(sel + [base], key=lambda r: r["build_s"])
            axes[0].plot([r["build_s"] for r in sel], [r["static_nmse"] for r in sel], "o-", label=knob)
            for r in sel:
                axes[0].annotate(r["value"] if r is not base else "default", (r["build_s"], r["static_nmse"]), fontsize=7)
        key = "dynamic_nmse_vs_fem_1_240" if knob == "time_step" else "dynamic_nmse"
        sel = sel if knob != "time_step" else [r for r in rows if r["knob"] == knob]
        sel = [r for r in sel if isinstance(r.get(key), float)]
        label = knob + (" (vs FEM at 1/240 s)" if knob == "time_step" else "")
        # per step (what the issue asks) and per simulated second (what a time step must be judged by)
        for ax, cost in ((axes[1], lambda r: r["ms_per_step"]), (axes[2], cost_per_simulated_second)):
            ordered = sorted(sel, key=cost)
            ax.plot([cost(r) for r in ordered], [r[key] for r in ordered], "o-", label=label)
            for r in ordered:
                ax.annotate(r["value"] if r is not base else "default", (cost(r), r[key]), fontsize=7)
    axes[0].set(xscale="log", yscale="log", xlabel="build time (s, 2 threads; modes only)",
                ylabel="static bend: normalized MSE vs FEM", title="error against build time")
    axes[1].set(xscale="log", yscale="log", xlabel="time per implicit-Euler step (ms, 1 thread)",
                ylabel="dynamic bend at t = 1 s: normalized MSE vs FEM", title="error against time per step")
    axes[2].set(xscale="log", yscale="log", xlabel="compute per simulated second (ms, 1 thread)",
                ylabel="dynamic bend at t = 1 s: normalized MSE vs FEM", title="error against simulation cost")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Beam 5 x 1 x 1 m, nu = 0.45: one knob moved at a time from the defaults (m = 16, h = 1/60 s)")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "sweep.png"), dpi=90)


if __name__ == "__main__":
    main()
