"""The FEM reference and the error metric from Python against ffref and ffcompare."""
import json

import numpy as np
import pytest

import freeform as ff
from conftest import run_tool, write_scene

ff.set_log_level("warning")


def test_fem_and_metric_match_ffref_and_ffcompare(beam_modes, tmp_path):
    scene = write_scene(tmp_path, beam_modes, static=True, load_steps=2)
    fem = ff.run_fem(str(scene), str(tmp_path / "fem"), element_size=0.1)
    assert fem.summary["not_converged"] == 0 and fem.summary["free_dofs"] > 0
    run_tool("ffref", scene, "-o", tmp_path / "ffref", "--fem-size", 0.1, "-q")
    cli = ff.read_trajectory(str(tmp_path / "ffref" / "trajectory.h5"))
    assert np.abs(fem.trajectories[0].probes - cli.probes).max() <= 1e-12
    reduced = ff.run_scene(str(scene), str(tmp_path / "reduced"))
    modes = ff.read_modes(str(beam_modes))
    error = ff.compare(reduced.trajectories[0], fem.trajectories[0], modes.bounding_length)
    # ffcompare on the same scene, reusing this FEM trajectory as its reference
    report = tmp_path / "compare.json"
    run_tool("ffcompare", scene, "-o", tmp_path / "compare", "--reference", tmp_path / "fem" / "trajectory.h5",
             "--json", report, "-q")
    row = json.loads(report.read_text())["objects"][0]
    assert error["points"] == row["points"] == 3
    assert error["length"] == row["length"] == 2.0
    assert abs(error["normalized_mse"] - row["normalized_mse"]) <= 1e-12 * row["normalized_mse"]
    assert abs(error["normalized_max"] - row["normalized_max"]) <= 1e-12 * row["normalized_max"]
    # the metric itself, by hand (../shared/EVALUATION.md)
    a, b = reduced.trajectories[0].probes[-1], fem.trajectories[0].probes[-1]
    d2 = ((a - b) ** 2).sum(axis=1)
    assert abs(error["normalized_mse"] - d2.mean() / 4.0) <= 1e-15
    assert abs(error["normalized_max"] - np.sqrt(d2.max()) / 2.0) <= 1e-15


def test_the_error_estimate_is_ffsims(beam_modes, tmp_path):
    scene = write_scene(tmp_path, beam_modes, static=True, load_steps=2)
    run_tool("ffsim", scene, "-o", tmp_path / "cli", "--estimate-error", "-q")
    row = ff.read_trajectory(str(tmp_path / "cli" / "trajectory.h5")).error_estimate[-1]
    modes = ff.read_modes(str(beam_modes))
    held = ff.Region.half_space([1, 0, 0], 0.1)
    sim = ff.Simulator(modes, static=True, gravity=[0, -9.81, 0])
    sim.add_held(held)
    for k in (1, 2):
        assert sim.solve_static(k / 2).converged
    estimator = ff.ErrorEstimator(modes, sim)
    estimator.enlarged.add_held(held)
    probes = np.array([[2, 0.2, 0.2], [1, 0.2, 0.2], [1.5, 0, 0.4]])
    e = estimator.estimate(sim, 1.0, probes)
    assert e["modes"] == row[0] == 8 and e["enlarged_modes"] == row[1]
    assert e["probe_error"].shape == (3, 3)
    for got, want in [(e["probes"]["normalized_mse"], row[2]), (e["probes"]["normalized_max"], row[3]),
                      (e["body"]["normalized_mse"], row[4]), (e["body"]["normalized_max"], row[5])]:
        assert abs(got - want) <= 1e-9 * want
    with pytest.raises(ff.FreeFormError, match="static"):
        ff.ErrorEstimator(modes, ff.Simulator(modes))
