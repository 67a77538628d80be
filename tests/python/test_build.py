"""Builds from Python against ffbuild: the same mode file to the bit, the same errors, arrays of
the promised shape and dtype without copies."""
import json
import sys
import threading

import h5py
import numpy as np
import pytest

import freeform as ff
from conftest import BEAM, HELD, MATERIAL, run_tool

ff.set_log_level("warning")


def datasets_and_attributes(path):
    """Every dataset and attribute of a mode file but the stage timings (which differ per run)."""
    out = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset) and name != "meta/stage_seconds":
                out[name] = obj[()]
            for key, value in obj.attrs.items():
                if (name, key) != ("meta", "timings"):
                    out[f"{name}@{key}"] = value
        f.visititems(visit)
    return out


def assert_same_file(a, b):
    x, y = datasets_and_attributes(a), datasets_and_attributes(b)
    assert x.keys() == y.keys()
    for key in x:
        if isinstance(x[key], np.ndarray):
            assert x[key].dtype == y[key].dtype, key
            assert x[key].tobytes() == y[key].tobytes(), f"{key} differs"
        else:
            assert x[key] == y[key], f"{key}: {x[key]!r} != {y[key]!r}"


def test_a_build_writes_the_mode_file_ffbuild_writes(beam_modes, tmp_path):
    ff.set_threads(1)
    try:
        modes = ff.build(BEAM, modes=8, material=MATERIAL, boundary={"held": [ff.Region.half_space([1, 0, 0], 0.1)]},
                         progress=False)
    finally:
        ff.set_threads(0)
    path = tmp_path / "python.h5"
    modes.write(str(path))
    assert_same_file(beam_modes, path)
    # and the file reads back as the same arrays
    again = ff.read_modes(str(path))
    assert np.array_equal(again.weights, modes.weights)
    assert np.array_equal(again.eigenvalues, modes.eigenvalues)


def test_a_mesh_from_arrays_builds_as_its_file_does(tmp_path):
    # a closed box-shaped mesh with an off-centre bump: 8 corners, 12 triangles
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 0.5, 0], [0, 0.5, 0],
                  [0, 0, 0.4], [1, 0, 0.4], [1, 0.5, 0.4], [0, 0.5, 0.4]], dtype=float)
    F = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
                  [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]])
    ff.set_threads(1)
    try:
        modes = ff.build_mesh(V, F, path=str(tmp_path / "block.ply"), modes=6, fit_cubature=False, progress=False)
    finally:
        ff.set_threads(0)
    assert modes.input_kind == "mesh" and modes.volume_method == "mesh"
    # assimp reads coordinates as floats: 0.4 is 0.4 + 6e-9
    assert modes.enclosed_volume == pytest.approx(0.2, rel=1e-7)
    modes.write(str(tmp_path / "python.h5"))
    run_tool("ffbuild", tmp_path / "block.ply", "--modes", 6, "--no-cubature", "--threads", 1, "-o", tmp_path / "cli.h5",
             "--no-xdmf", "-q")
    assert_same_file(tmp_path / "cli.h5", tmp_path / "python.h5")


def test_point_clouds_and_splats_from_arrays_build(tmp_path):
    rng = np.random.default_rng(3)
    # a scan of a sphere of radius 0.3: points on its surface, their normals
    normals = rng.normal(size=(6000, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    points = 0.3 * normals
    cloud = ff.build_point_cloud(points, normals, path=str(tmp_path / "cloud.ply"), modes=4, fit_cubature=False,
                                 progress=False)
    assert cloud.input_kind == "point_cloud" and cloud.modes == 4
    # the wrap encloses the sphere, a little outside it
    assert 4 / 3 * np.pi * 0.3**3 < cloud.enclosed_volume < 1.25 * 4 / 3 * np.pi * 0.3**3
    n = 2000
    rotations = rng.normal(size=(n, 4))
    rotations /= np.linalg.norm(rotations, axis=1, keepdims=True)
    splats = ff.build_splats(points[:n], np.full((n, 3), 0.02), rotations, np.full(n, 0.9),
                             path=str(tmp_path / "splats.ply"), modes=4, fit_cubature=False, progress=False)
    assert splats.input_kind == "splats" and splats.modes == 4
    # the file is a 3DGS PLY: log scales and opacity logits, as trained splats store them
    header = (tmp_path / "splats.ply").read_bytes().split(b"end_header")[0].decode()
    for name in ("scale_0", "rot_3", "opacity", "f_dc_0"):
        assert f"property float {name}" in header


def test_bad_settings_raise_the_config_readers_message(tmp_path):
    config = tmp_path / "bad.json"
    config.write_text(json.dumps({"input": BEAM, "kernel": {"spacng": 0.1}}))
    cli = run_tool("ffbuild", "--config", config, "-o", tmp_path / "x.h5", check=False)
    assert cli.returncode == 2
    with pytest.raises(ff.FreeFormError) as error:
        ff.build(BEAM, kernel={"spacng": 0.1})
    assert isinstance(error.value, ValueError)
    assert str(error.value) == "config 'keyword arguments': unknown field kernel.spacng"
    assert "unknown field kernel.spacng" in cli.stderr
    config.write_text(json.dumps({"input": BEAM, "kernel": {"radius": 0.5}}))
    cli = run_tool("ffbuild", "--config", config, "-o", tmp_path / "x.h5", check=False)
    with pytest.raises(ff.FreeFormError) as error:
        ff.build(BEAM, kernel={"radius": 0.5})
    # the same message after the source's name (the CLI adds the flag that sets the key)
    said = str(error.value).split("': ", 1)[1]
    assert said.startswith("kernel.radius must be >= 1 (got 0.5)")
    assert "': " + said + "; on the command line" in cli.stderr
    with pytest.raises(ff.FreeFormError, match="faces index vertices"):
        ff.build_mesh(np.zeros((4, 3)), np.array([[0, 1, 9]] * 4), path=str(tmp_path / "m.ply"))
    with pytest.raises(ff.FreeFormError, match="cannot open config file"):
        ff.build(config=str(tmp_path / "missing.json"))


def test_mode_set_arrays_are_views_of_the_right_shape(beam_modes):
    modes = ff.read_modes(str(beam_modes))
    Q, m = modes.quadrature_points.shape[0], modes.modes
    for name, shape in [("weights", (Q, m)), ("quadrature_points", (Q, 3)), ("quadrature_volumes", (Q,)),
                        ("density", (Q,)), ("lame", (Q, 2)), ("eigenvalues", (m,)),
                        ("coefficients", (modes.kernel_centres.shape[0], m))]:
        a, b = getattr(modes, name), getattr(modes, name)
        assert a.shape == shape and a.dtype == np.float64, name
        assert not a.flags.owndata and not a.flags.writeable, name
        # the same memory on every access: a view of the mode set, not a copy
        assert a.__array_interface__["data"][0] == b.__array_interface__["data"][0], name
    assert modes.quadrature_volumes.sum() == pytest.approx(modes.enclosed_volume - 0.1 * 0.4 * 0.4, rel=1e-9)
    W, G = modes.evaluate(modes.quadrature_points[:50])
    assert W.shape == (50, m) and G.shape == (50, 3 * m)
    # the basis at the quadrature points is the stored weights
    assert np.abs(W - modes.weights[:50]).max() < 1e-12
    # gradients against a central difference of the values
    x = np.array([[1.3, 0.17, 0.21]])
    eps = 1e-6
    _, g = modes.evaluate(x)
    for d in range(3):
        e = np.zeros((1, 3))
        e[0, d] = eps
        fd = (modes.evaluate(x + e, gradients=False)[0] - modes.evaluate(x - e, gradients=False)[0]) / (2 * eps)
        assert np.abs(fd[0] - g[0, d::3]).max() < 1e-6 * max(1.0, np.abs(fd).max())
    assert modes.settings["boundary"]["held"] == [HELD]


def test_builds_report_progress_and_release_the_gil(beam_config):
    import time
    seen = []
    counter = [0]
    done = threading.Event()

    def on_stage(fraction, stage, message):
        seen.append((fraction, stage, time.perf_counter(), counter[0]))

    def work():
        try:
            ff.build(config=str(beam_config), modes=16, progress=on_stage)
        finally:
            done.set()

    # the rate at which this thread counts when nothing else runs
    start = time.perf_counter()
    while time.perf_counter() - start < 0.1:
        counter[0] += 1
    rate = counter[0] / (time.perf_counter() - start)
    counter[0] = 0
    ff.set_threads(1)  # the build on one core, this loop on the other
    worker = threading.Thread(target=work)
    worker.start()
    while not done.is_set():
        counter[0] += 1
    worker.join()
    ff.set_threads(0)
    assert [s for _, s, _, _ in seen] == list(ff.BUILD_STAGES)
    assert [f for f, _, _, _ in seen] == sorted(f for f, _, _, _ in seen) and seen[-1][0] == 1.0
    # between the first and last stage the build is in C++: holding the GIL there would let this
    # loop run only in the switch intervals around the callbacks (one each), a few percent of it
    seconds = seen[-1][2] - seen[0][2]
    counted = seen[-1][3] - seen[0][3]
    held_at_most = len(seen) * sys.getswitchinterval() * rate
    assert seconds > 0.2
    assert counted > max(0.1 * rate * seconds, 3 * held_at_most)


def test_progress_ends_at_one_without_a_cubature_fit():
    seen = []
    ff.build("box:1x0.3x0.3", modes=4, fit_cubature=False, progress=lambda f, s, m: seen.append((f, s)))
    assert [s for _, s in seen] == list(ff.BUILD_STAGES[:-1]) + ["done"]
    assert seen[-1][0] == 1.0
