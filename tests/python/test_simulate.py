"""The simulator and scenes from Python against ffsim: the same trajectory, errors with the C++
message, and no memory growth over a long run."""
import gc
import resource
import tracemalloc

import numpy as np
import pytest

import freeform as ff
from conftest import run_tool, write_scene

ff.set_log_level("warning")

HELD = ff.Region.half_space([1, 0, 0], 0.1)
GRAVITY = [0, -9.81, 0]


def test_run_scene_gives_ffsim_trajectory(beam_modes, tmp_path):
    scene = write_scene(tmp_path, beam_modes, static=False, frames=20)
    run_tool("ffsim", scene, "-o", tmp_path / "cli", "-q")
    result = ff.run_scene(str(scene), str(tmp_path / "python"))
    cli = ff.read_trajectory(str(tmp_path / "cli" / "trajectory.h5"))
    python = result.trajectories[0]
    assert result.summary["not_converged"] == 0 and result.summary["steps"] == 20
    assert python.state.shape == cli.state.shape == (21, 12 * 8)
    assert python.probes.shape == (21, 3, 3) and python.probes.dtype == np.float64
    assert np.abs(python.state - cli.state).max() <= 1e-12 * np.abs(cli.state).max()
    assert np.abs(python.probes - cli.probes).max() <= 1e-12


def test_a_python_loop_steps_as_the_scene_does(beam_modes, tmp_path):
    # the same beam, gravity and held end stepped by hand from Python, against ffsim's scene
    scene = write_scene(tmp_path, beam_modes, static=False, frames=20)
    run_tool("ffsim", scene, "-o", tmp_path / "cli", "-q")
    cli = ff.read_trajectory(str(tmp_path / "cli" / "trajectory.h5"))
    modes = ff.read_modes(str(beam_modes))
    sim = ff.Simulator(modes, gravity=GRAVITY)
    assert sim.add_held(HELD)  # exact: the modes were built for it
    states = [sim.state]
    for _ in range(20):
        report = sim.step()
        assert report.converged, report.message
        states.append(sim.state)
    scale = np.abs(cli.state).max()
    for frame, Z in enumerate(states):
        assert Z.shape == (3, 4 * sim.handles)
        assert np.abs(Z - cli.handle_state(frame)).max() <= 1e-12 * scale
    probes = np.array([[2, 0.2, 0.2], [1, 0.2, 0.2], [1.5, 0, 0.4]])
    assert np.abs(sim.positions(probes) - cli.probes[-1]).max() <= 1e-12


def test_static_scene_and_static_solve_agree(beam_modes, tmp_path):
    scene = write_scene(tmp_path, beam_modes, static=True, load_steps=4)
    result = ff.run_scene(str(scene), str(tmp_path / "python"))
    modes = ff.read_modes(str(beam_modes))
    sim = ff.Simulator(modes, static=True, gravity=GRAVITY)
    sim.add_held(HELD)
    for k in range(1, 5):
        assert sim.solve_static(k / 4).converged
    probes = np.array([[2, 0.2, 0.2], [1, 0.2, 0.2], [1.5, 0, 0.4]])
    tip = sim.positions(probes)
    assert np.abs(tip - result.trajectories[0].probes[-1]).max() <= 1e-12
    assert tip[0, 1] < 0.2 - 0.01  # it sags


def test_a_driven_region_follows_its_target_every_frame(tmp_path):
    gripper = ff.Region.half_space([-1, 0, 0], -1.9)
    modes = ff.build("box:2x0.4x0.4", modes=8, material={"E": 2e5, "nu": 0.4, "rho": 1000},
                     boundary={"held": [HELD], "driven": [gripper]}, fit_cubature=False, progress=False)
    sim = ff.Simulator(modes, gravity=GRAVITY)
    sim.add_held(HELD)
    handle, exact = sim.add_driven(gripper)
    assert exact
    end = np.array([[2.0, 0.2, 0.2]])
    for frame in range(1, 11):
        lift = 0.01 * frame
        sim.set_driven_target(handle, np.eye(3), [0, lift, 0])
        assert sim.step().converged
        # the gripper's material moves with its handle exactly (weight 1 there)
        assert np.abs(sim.positions(end) - (end + [0, lift, 0])).max() < 1e-9
    skinned = sim.skin(np.array([[1.0, 0.2, 0.2], [1.5, 0.1, 0.3]]), gradients=True)
    F = skinned.deformation_gradients(sim.state).reshape(-1, 3, 3)
    assert F.shape == (2, 3, 3) and np.all(np.linalg.det(F) > 0)
    assert np.allclose(skinned.positions(sim.state), sim.positions(skinned.rest), atol=1e-14)


def test_simulator_errors_carry_the_cpp_message(beam_modes):
    modes = ff.read_modes(str(beam_modes))
    with pytest.raises(ff.FreeFormError, match=r"use_modes must be -1 \(all\) or in 1..8 \(got 9\)"):
        ff.Simulator(modes, use_modes=9)
    with pytest.raises(ff.FreeFormError, match="unknown field solver.tolerence"):
        ff.Simulator(modes, solver={"tolerence": 1e-6})
    with pytest.raises(ff.FreeFormError, match="solver.max_iterations must be an integer"):
        ff.Simulator(modes, solver={"max_iterations": 2.5})
    with pytest.raises(ff.FreeFormError, match="cubature"):
        ff.Simulator(modes, cubature="fitted-ish")
    sim = ff.Simulator(modes)
    with pytest.raises(ff.FreeFormError, match=r"starts below the ground: its surface point \(1, 0.2, 0.2\) is 0.1 m below"):
        sim.set_ground(np.array([[1.0, 0.2, 0.2]]), normal=[0, 1, 0], offset=0.3)
    with pytest.raises(ff.FreeFormError, match="trajectory|cannot open|does not exist|no such"):
        ff.read_trajectory("/nonexistent/trajectory.h5")


def test_a_thousand_steps_leak_nothing(beam_modes):
    modes = ff.read_modes(str(beam_modes))
    sim = ff.Simulator(modes, gravity=GRAVITY)
    sim.add_held(HELD)
    probe = np.array([[2.0, 0.2, 0.2]])

    def run(steps):
        for _ in range(steps):
            report = sim.step()
            _ = sim.state, sim.velocity, report.energy_history, sim.positions(probe)

    run(100)  # warm up: the factorisation, caches, Python's own pools
    gc.collect()
    tracemalloc.start()
    before_python = tracemalloc.get_traced_memory()[0]
    before_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB
    run(1000)
    gc.collect()
    after_python = tracemalloc.get_traced_memory()[0]
    tracemalloc.stop()
    after_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    # Python objects: under 64 bytes a step; native memory: the peak RSS grows by under 4 MiB
    assert after_python - before_python < 64 * 1000
    assert after_rss - before_rss < 4096


def test_an_energy_term_from_python_acts_as_the_pull_it_models(beam_modes):
    # E(Z) = -f . x(X) at one point is the potential of a force f there: the same run as add_pull
    modes = ff.read_modes(str(beam_modes))
    point = np.array([[1.9, 0.2, 0.2]])
    force = np.array([0.0, 3.0, 1.0])
    pulled = ff.Simulator(modes, gravity=GRAVITY)
    pulled.add_held(HELD)
    pulled.add_pull(point, force)
    engine = ff.Simulator(modes, gravity=GRAVITY)
    engine.add_held(HELD)
    a = engine.skin(point).a[:, 0]  # x = X + Z a
    calls = []

    def potential(Z, want_gradient, want_hessian):
        calls.append((want_gradient, want_hessian))
        n4 = Z.shape[1]
        return (-force @ (point[0] + Z @ a), -np.outer(force, a) if want_gradient else None,
                np.zeros((3 * n4, 3 * n4)) if want_hessian else None)

    engine.add_energy_term(potential)
    for _ in range(10):
        assert pulled.step().converged and engine.step().converged
    assert np.abs(engine.state - pulled.state).max() <= 1e-10 * np.abs(pulled.state).max()
    assert any(h for _, h in calls) and any(g for g, _ in calls)

    def broken(Z, want_gradient, want_hessian):
        return (0.0, np.zeros((2, 2)) if want_gradient else None, None)

    bad = ff.Simulator(modes, gravity=GRAVITY)
    bad.add_energy_term(broken)
    with pytest.raises(ff.FreeFormError, match="gradient is 3 x 4n"):
        bad.step()
