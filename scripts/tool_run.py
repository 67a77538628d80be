"""Runs FreeForm's command-line tools for the scripts here: one log per call, a clear error."""
import subprocess
import time


def run(cmd, log):
    """Runs cmd, writes the command line and its output to log; returns (output, seconds).
    Raises RuntimeError naming the log when the tool exits non-zero."""
    t = time.perf_counter()
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    with open(log, "w") as f:
        f.write(" ".join(cmd) + "\n" + p.stdout)
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({p.returncode}), see {log}")
    return p.stdout, time.perf_counter() - t
