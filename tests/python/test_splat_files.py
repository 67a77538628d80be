"""The deformed splat files ffsim writes, read by an independent PLY reader (plyfile, as 3DGS
tools read them): the input's layout, the rest frame the input's Gaussians in the scene's
units, held Gaussians still and the others moved."""
import json
from pathlib import Path

import numpy as np
import pytest

import freeform as ff
from conftest import REPO

plyfile = pytest.importorskip("plyfile")
ff.set_log_level("warning")

UDON = REPO / "data" / "splats" / "udon_crop_3dgs.ply"
SCALE = 0.25


@pytest.fixture(scope="module")
def udon_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("udon")
    held = ff.Region.half_space([1, 0, 0], -0.48)
    modes = ff.build(str(UDON), input_scale=SCALE, modes=6, material={"E": 2e5, "nu": 0.4, "rho": 1000},
                     boundary={"held": [held]}, volume={"min_component_fraction": 0.3}, fit_cubature=False,
                     progress=False)
    modes.write(str(folder / "udon.h5"))
    scene = {"integrator": "implicit_euler", "frames": 3, "gravity": [0, -9.81, 0],
             "objects": [{"modes": "udon.h5", "cubature": "full", "boundary": [{"type": "held", "region": held.to_dict()}]}],
             "output": {"mesh_format": "none", "vtu": False}}
    (folder / "scene.json").write_text(json.dumps(scene))
    result = ff.run_scene(str(folder / "scene.json"), str(folder / "out"))
    assert result.summary["not_converged"] == 0
    return folder / "out" / "splats"


def vertex(path):
    return plyfile.PlyData.read(str(path))["vertex"].data


def test_deformed_splats_keep_the_inputs_layout(udon_run):
    source = vertex(UDON)
    for frame in (0, 3):
        out = vertex(udon_run / f"object_{frame:05d}.ply")
        assert out.dtype == source.dtype  # the same properties, types and order
        assert len(out) == len(source)


def test_the_rest_frame_is_the_input_in_the_scenes_units(udon_run):
    source, rest = vertex(UDON), vertex(udon_run / "object_00000.ply")
    for d in "xyz":
        assert np.allclose(rest[d], SCALE * source[d], rtol=1e-6, atol=1e-7)
    for i in range(3):
        assert np.allclose(rest[f"scale_{i}"], source[f"scale_{i}"] + np.log(SCALE), atol=1e-5)
        assert np.array_equal(rest[f"f_dc_{i}"], source[f"f_dc_{i}"])
    assert np.array_equal(rest["opacity"], source["opacity"])
    q_in = np.stack([source[f"rot_{i}"] for i in range(4)], axis=1).astype(float)
    q_out = np.stack([rest[f"rot_{i}"] for i in range(4)], axis=1).astype(float)
    q_in /= np.linalg.norm(q_in, axis=1, keepdims=True)
    # the same rotation: q and -q are one
    assert np.abs(np.abs((q_in * q_out).sum(axis=1)) - 1).max() < 1e-5


def test_held_gaussians_stay_and_the_others_sag(udon_run):
    rest, last = vertex(udon_run / "object_00000.ply"), vertex(udon_run / "object_00003.ply")
    x0 = np.stack([rest[d] for d in "xyz"], axis=1).astype(float)
    x3 = np.stack([last[d] for d in "xyz"], axis=1).astype(float)
    held = x0[:, 0] <= -0.48 - 0.02  # well inside the held region
    assert held.sum() > 10
    assert np.abs(x3[held] - x0[held]).max() < 1e-6
    free = x0[:, 0] > x0[:, 0].max() - 0.05  # the far end
    assert (x3[free, 1] - x0[free, 1]).mean() < -1e-4
