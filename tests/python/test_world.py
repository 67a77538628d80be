"""Objects in contact from Python (sim/world.hpp), checked against conservation laws, and
simulators stepped on threads at once."""
import threading

import numpy as np
import pytest

import freeform as ff

ff.set_log_level("warning")


@pytest.fixture(scope="module")
def block():
    return ff.build("box:0.3x0.3x0.3", modes=6, eigen={"complete_clusters": True}, material={"E": 1e6, "nu": 0.3, "rho": 800},
                    fit_cubature=False, progress=False)


def momentum(sim, modes):
    # p = sum_q rho_q V_q v_q, v_q = V a_q (the skinned velocity at each quadrature point)
    a = sim.skin(modes.quadrature_points).a
    masses = modes.density * modes.quadrature_volumes
    return sim.velocity @ (a @ masses)


def test_two_blocks_thrown_at_each_other_bounce_keeping_their_momentum(block):
    # unequal speeds, so the momentum check sees a net momentum (the impact takes the world's
    # Newton more iterations than a step alone: solver.contact_iterations)
    left = ff.Simulator(block, initial_velocity=[1.5, 0, 0])
    right = ff.Simulator(block, initial_velocity=[-1.0, 0, 0])
    world = ff.World()
    V, F = ff.box_surface([0, 0, 0], [0.3, 0.3, 0.3], 6)
    assert V.shape[1] == 3 and F.shape[1] == 3 and F.dtype == np.int32
    world.add_object(left, np.eye(4), V, F, "left")
    place = np.eye(4)
    place[:3, 3] = [0.4, 0.05, 0]
    world.add_object(right, place, V, F, "right")
    del left, right  # the world keeps its simulators alive
    start = momentum(world.object(0), block) + momentum(world.object(1), block)
    hardest = 0.0
    for _ in range(30):
        report = world.step()
        assert report.converged, report.message
        assert world.contact_gap > 0
        hardest = max(hardest, -world.contact_force(0)[0])
        # the two forces are equal and opposite
        assert np.abs(world.contact_force(0) + world.contact_force(1)).max() <= 1e-9 * max(1.0, hardest)
    end = momentum(world.object(0), block) + momentum(world.object(1), block)
    assert hardest > 0
    assert np.abs(end - start).max() <= 1e-8 * np.abs(start).max()
    # they met and came apart: the left block is now slower along x than the right one
    assert momentum(world.object(0), block)[0] < momentum(world.object(1), block)[0]


def test_simulators_step_on_threads_as_they_do_one_after_the_other(block):
    def make(v):
        return ff.Simulator(block, initial_velocity=[v, 0.5, 0], gravity=[0, -9.81, 0])

    alone = [make(v) for v in (0.5, -0.7)]
    for sim in alone:
        sim.run_steps(40)
    together = [make(v) for v in (0.5, -0.7)]
    threads = [threading.Thread(target=sim.run_steps, args=(40,)) for sim in together]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for a, b in zip(alone, together):
        assert np.array_equal(a.state, b.state)
