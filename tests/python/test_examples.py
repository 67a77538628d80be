"""The examples in examples/python run and write what they say."""
import subprocess
import sys
from pathlib import Path

import numpy as np

from conftest import REPO


def run_example(name, out):
    result = subprocess.run([sys.executable, str(REPO / "examples" / "python" / name), "--out", str(out)],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    return result.stdout


def test_drive_region_example_twists_the_middle_half_as_far(tmp_path):
    said = run_example("drive_region.py", tmp_path)
    track = np.load(tmp_path / "middle.npy")
    assert track.shape == (120, 2, 3)
    # a bar twisted a quarter turn at one end and held at the other turns about half as far mid-way
    assert "turned 4" in said or "turned 5" in said, said


def test_splat_drop_example_lands_the_bundled_splat(tmp_path):
    said = run_example("splat_drop.py", tmp_path)
    frames = np.load(tmp_path / "positions.npy")
    assert frames.shape[0] == 91 and frames.shape[2] == 3
    assert frames[-1, :, 1].min() < frames[0, :, 1].min()  # it fell
    assert "landed" in said
