#!/usr/bin/env python3
"""ffbuild on the beam, two builds of FreeForm interleaved: total time and cubature fit per case.

Usage: scripts/ffbuild_ab.py --before DIR --after DIR [--repeat N] [--cases bend6 ...] [--csv OUT]
DIR holds an ffbuild (and its libfreeform.so). Each case runs before, after, before, ... so that
drift of the machine lands on both; medians over the repeats are printed with after/before.
"""
import argparse, csv, os, re, statistics, subprocess, sys, tempfile

BEAM = ["box:5x1x1", "-E", "5e6", "--poisson", "0.45", "--held", "halfspace:1,0,0,0.1", "--threads", "2"]
CASES = {f"bend{m}": ["-m", str(m)] for m in (6, 16, 32, 64)}
CASES.update({f"twist{m}": ["-m", str(m), "--driven", "halfspace:-1,0,0,-4.9"] for m in (6, 16, 32, 64)})


def run(bindir, args, out):
    env = dict(os.environ, LD_LIBRARY_PATH=bindir)
    p = subprocess.run([os.path.join(bindir, "ffbuild"), *BEAM, *args, "-o", out, "--no-xdmf"], env=env,
                       capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"ffbuild failed in {bindir}: {p.stderr[-2000:]}")
    text = p.stdout + p.stderr
    total = float(re.search(r"in ([0-9.]+) s total", text).group(1))
    fit = re.search(r"cubature: (\d+) points fitted .* residual ([0-9.e+-]+), validation ([0-9.e+-]+)\) in ([0-9.]+) s", text)
    return total, (int(fit.group(1)), float(fit.group(2)), float(fit.group(3)), float(fit.group(4))) if fit else None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--before", required=True)
    ap.add_argument("--after", required=True)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--cases", nargs="*", default=list(CASES))
    ap.add_argument("--csv")
    a = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for case in a.cases:
            times = {"before": [], "after": []}
            fits = {}
            for r in range(a.repeat):
                for side in ("before", "after"):
                    t, fit = run(getattr(a, side), CASES[case], os.path.join(tmp, f"{side}.h5"))
                    times[side].append(t)
                    fits[side] = fit
            mb, ma = statistics.median(times["before"]), statistics.median(times["after"])
            row = {"case": case, "before_s": mb, "after_s": ma, "ratio": ma / mb}
            for side in ("before", "after"):
                f = fits[side] or (0, 0, 0, 0)
                row.update({f"{side}_points": f[0], f"{side}_training": f[1], f"{side}_validation": f[2], f"{side}_fit_s": f[3]})
            rows.append(row)
            print(f"{case}: before {mb:.2f} s after {ma:.2f} s (x{ma / mb:.3f}); points {row['before_points']} -> "
                  f"{row['after_points']}, validation {row['before_validation']:.2e} -> {row['after_validation']:.2e}",
                  flush=True)
    if a.csv:
        with open(a.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)


if __name__ == "__main__":
    main()
