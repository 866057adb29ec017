"""Kinematic walls (dempoly.walls): the pose, the engines' agreement to the last bit, the physics of a wall
that drags a body, restarts, and the checks."""

import math

import numpy as np
import pytest

from dempoly import ContactParams, InvalidParameterError, Scene, Simulation, regular_polygon, suggest_dt
from dempoly.engines import ENGINES
from dempoly.testing.scenes import agitated_scene, moving_wall_scene
from dempoly.walls import wall_pose


def test_a_wall_at_rest_is_static_and_a_moving_one_is_recorded():
    scene = Scene()
    scene.add_wall([(0, 0), (1, 0), (1, 1), (0, 1)])
    scene.add_wall([(0, 0), (1, 0), (1, 1), (0, 1)], velocity=(0.0, 0.0), omega=0.0, pivot=(3.0, 3.0))
    scene.add_wall([(0, 0), (1, 0), (1, 1), (0, 1)], omega=1.0)
    scene.add_body(regular_polygon(6, 0.1), (5.0, 5.0))
    m = scene.model()
    assert list(m.wall_moves) == [False, False, True]
    assert np.array_equal(m.wall_pivot[2], [0.5, 0.5])  # the centroid by default
    with pytest.raises(InvalidParameterError, match="wall velocity"):
        scene.add_wall([(0, 0), (1, 0), (1, 1)], velocity=(1.0, math.nan))


def test_the_pose_is_a_rigid_motion_about_the_moving_pivot():
    square = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]])
    pivot, v, omega, t = np.array([1.0, 0.5]), np.array([0.3, -0.2]), 2.0, 0.7
    world, q, qdot = np.zeros((1, 4, 2)), np.zeros((1, 3)), np.zeros((1, 3))
    moves, counts = np.array([True]), np.array([4])
    frame = (square - pivot)[None]
    wall_pose(moves, frame, counts, pivot[None], v[None], np.array([omega]), t, world, q, qdot)
    c, s = math.cos(omega * t), math.sin(omega * t)
    expected = (square - pivot) @ np.array([[c, s], [-s, c]]) + pivot + v * t
    # a few roundings of numbers of size 1: 1e-15 m
    assert np.allclose(world[0], expected, rtol=0, atol=1e-15)
    assert np.allclose(q[0], [*(pivot + v * t), omega * t], rtol=0, atol=1e-15)
    assert np.array_equal(qdot[0], [*v, omega])


def _runs(engines, integrator, steps=300):
    runs = {}
    for name, threads in engines:
        scene = moving_wall_scene()
        sim = Simulation(scene, suggest_dt(scene), integrator, engine=name, threads=threads)
        sim.run(steps=steps)
        runs[name, threads] = sim
    return runs


def _assert_bit_identical(fast, ref, label):
    assert np.array_equal(fast.state.q, ref.state.q), label
    assert np.array_equal(fast.state.qdot, ref.state.qdot), label
    for k in ref.state.extra:
        assert np.array_equal(fast.state.extra[k], ref.state.extra[k]), (label, k)
    assert np.array_equal(fast.state.history.j, ref.state.history.j), label
    assert np.array_equal(fast.state.history.xi, ref.state.history.xi), label
    a, b = fast.contacts(), ref.contacts()
    for field in a.keys():
        assert np.array_equal(a[field], b[field]), (label, field)


@pytest.mark.parametrize("integrator", ["gear6", "verlet"])
def test_engines_are_the_reference_to_the_last_bit_with_moving_walls(integrator):
    engines = [("reference", None), ("numpy", None)]
    if "compiled" in ENGINES:
        engines += [("compiled", 1), ("compiled", 2)]
    runs = _runs(engines, integrator)
    ref = runs["reference", None]
    walls = ref.contacts().wall
    # the sliding floor (wall 2) and the paddle (wall 3) both touch bodies, and the walls' motion
    # used up the skin: the list was rebuilt for them
    assert {2, 3} <= set(walls.tolist())
    assert ref.neighbour_list.builds >= 2
    for key, sim in runs.items():
        if key != ("reference", None):
            _assert_bit_identical(sim, ref, key)


def test_a_sliding_floor_drags_a_body_to_its_speed():
    """A block resting on a floor that slides at v: friction accelerates it at μg until it moves with the
    floor (no slip after t = v/(μg)); without the wall's velocity in u the block would never move."""
    mu, v = 0.5, 0.02
    scene = Scene(params=ContactParams(mu=mu))
    scene.add_wall([(-0.1, -1e-3), (0.1, -1e-3), (0.1, 0.0), (-0.1, 0.0)], velocity=(v, 0.0))
    side = 1e-3
    h = side / 2
    scene.add_body([(-h, -h), (h, -h), (h, h), (-h, h)], (0.0, h - 1e-7))
    dt = suggest_dt(scene)
    sim = Simulation(scene, dt)
    t_slip = v / (mu * 9.81)  # 4.1 ms
    sim.run(until=0.5 * t_slip)
    # halfway through the slip the block has gained about μ g t/2 (the spring's build-up and the
    # settling take a few contact times, ~0.1 ms of 2 ms: within 15 %)
    assert sim.state.velocity[0, 0] == pytest.approx(0.5 * v, rel=0.15)
    sim.run(until=2.0 * t_slip)
    assert sim.state.velocity[0, 0] == pytest.approx(v, rel=0.01)
    # it rides on the floor: the floor moved v·t, the block with it, less what it slipped at the start
    assert sim.wall_vertices()[0][0, 0] == pytest.approx(-0.1 + v * sim.time, rel=1e-12)


def test_a_run_with_moving_walls_restarts_bit_identically(tmp_path):
    whole = Simulation(moving_wall_scene(), 2e-6, engine="numpy").run(steps=120)
    first = Simulation(moving_wall_scene(), 2e-6, engine="numpy").run(steps=60)
    first.save(tmp_path / "half.npz")
    rest = Simulation.load(tmp_path / "half.npz").run(steps=60)
    assert rest.scene.wall_motion.keys() == whole.scene.wall_motion.keys()
    assert np.array_equal(rest.state.q, whole.state.q)
    assert np.array_equal(rest.state.qdot, whole.state.qdot)


def test_a_wall_too_fast_for_the_step_is_refused():
    scene = agitated_scene(n=3)
    scene.add_wall([(-1e-3, 5e-3), (1e-3, 5e-3), (1e-3, 6e-3), (-1e-3, 6e-3)], velocity=(200.0, 0.0))
    with pytest.raises(InvalidParameterError, match="wall 3 moves up to"):
        Simulation(scene, 2e-6)


def test_a_simulation_runs_the_wall_motions_of_its_scene_copy():
    """Simulation copies its scene (it owns what it runs): the copy keeps the walls' motions."""
    from dempoly import Scene, Simulation, regular_polygon

    scene = Scene(gravity=(0.0, 0.0))
    scene.add_wall([(-1e-3, -1e-3), (1e-3, -1e-3), (1e-3, 0.0), (-1e-3, 0.0)], velocity=(0.1, 0.0))
    scene.add_body(regular_polygon(6, 0.5e-3), (0.0, 5e-3))
    sim = Simulation(scene, dt=1e-6)
    assert sim.scene.wall_motion[0].velocity.tolist() == [0.1, 0.0]
    assert sim.scene.wall_motion[0] is not scene.wall_motion[0]
