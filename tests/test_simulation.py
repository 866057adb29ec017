"""Simulation: engines agree, shortcuts are bit-identical, restarts are exact, trouble is loud."""

import warnings

import numpy as np
import pytest

from dempoly import (
    ContactParams,
    InvalidParameterError,
    Scene,
    Simulation,
    SimulationBlowUp,
    TimeStepError,
    TimeStepWarning,
    collision_time,
    regular_polygon,
    suggest_dt,
)
from dempoly.engines import ENGINES
from dempoly.engines.base import Contacts
from dempoly.testing.scenes import agitated_scene

SIZE = 1e-3  # particle diameter in the test scenes (m)


def _same_state(a, b, history=True):
    assert np.array_equal(a.state.q, b.state.q)
    assert np.array_equal(a.state.qdot, b.state.qdot)
    if history:
        assert np.array_equal(a.state.history.xi, b.state.history.xi)


@pytest.fixture(scope="module")
def reference_run():
    """The 50-body friction scene run 2000 steps by the reference engine, with the contact
    count recorded every step (to show that contacts open and close)."""
    scene = agitated_scene()
    sim = Simulation(scene, suggest_dt(scene), engine="reference")
    opened, closed, previous = 0, 0, set()
    snapshots = {}

    def watch(s):
        nonlocal opened, closed, previous
        now = set(zip(s.contacts()["i"].tolist(), s.contacts()["j"].tolist(), strict=True))
        opened += len(now - previous)
        closed += len(previous - now)
        previous = now
        if s.state.step in (500, 1000, 2000):
            snapshots[s.state.step] = s.state.q.copy()

    sim.run(steps=2000, observers=[(watch, 1)])
    return sim, opened, closed, snapshots


@pytest.mark.parametrize("engine", sorted(set(ENGINES) - {"reference"}))
def test_engines_agree_with_reference(engine, reference_run):
    ref, opened, closed, snapshots = reference_run
    assert opened > 50 and closed > 20  # the scene really opens and closes contacts
    scene = agitated_scene()
    sim = Simulation(scene, suggest_dt(scene), engine=engine)
    sim.run(steps=2000)
    dev = np.max(np.abs(sim.state.q[:, :2] - ref.state.q[:, :2]))
    # 1e-9 of a particle size after 2000 steps (issue 2); the angle times the radius likewise
    assert dev < 1e-9 * SIZE
    assert np.max(np.abs(sim.state.q[:, 2] - ref.state.q[:, 2])) * 0.5 * SIZE < 1e-9 * SIZE
    assert np.array_equal(np.sort(sim.state.history.i), np.sort(ref.state.history.i))


def _shortcut_pair(scene_factory, steps, engine="numpy"):
    a = Simulation(scene_factory(), 2e-6, engine=engine, shortcuts=True)
    b = Simulation(scene_factory(), 2e-6, engine=engine, shortcuts=False)
    a.run(steps=steps)
    b.run(steps=steps)
    return a, b


@pytest.mark.parametrize("engine", sorted(ENGINES))
def test_frictionless_shortcut_bit_identical(engine):
    a, b = _shortcut_pair(lambda: agitated_scene(n=12, mu=0.0), 300, engine)
    _same_state(a, b, history=False)
    assert not a.friction and b.friction and len(a.state.history) == 0 and len(b.state.history) > 0
    assert np.all(b.state.history.xi == 0.0)  # the full path keeps springs that mu = 0 caps at zero


def _locked_scene():
    scene = agitated_scene(n=12, mu=0.4)
    for r in scene.bodies[::2]:
        r.rotation, r.omega = False, 0.0
    scene.bodies[1].fixed, scene.bodies[1].mass, scene.bodies[1].inertia = True, np.inf, np.inf
    scene.bodies[1].velocity, scene.bodies[1].omega, scene.bodies[1].rotation = np.zeros(2), 0.0, False
    return scene


@pytest.mark.parametrize("engine", sorted(ENGINES))
def test_locked_rotation_and_fixed_shortcut_bit_identical(engine):
    a, b = _shortcut_pair(_locked_scene, 300, engine)
    _same_state(a, b)
    # private: the list of rotating bodies is the shortcut under test (locked and fixed ones left out)
    assert a._rot.size == 5 and b._rot.size == 12
    assert np.array_equal(
        a.state.angle[::2],
        _locked_scene().bodies and np.array([r.angle for r in _locked_scene().bodies])[::2],
    )


def test_no_rotation_at_all_skips_torques():
    def scene():
        s = agitated_scene(n=10, mu=0.3)
        for r in s.bodies:
            r.rotation, r.omega = False, 0.0
        return s

    a, b = _shortcut_pair(scene, 200)
    _same_state(a, b)
    assert not a.rotation and b.rotation


def test_zero_gravity_shortcut_bit_identical():
    a, b = _shortcut_pair(lambda: agitated_scene(n=10, gravity=(0.0, 0.0)), 200)
    _same_state(a, b)
    # private: the flag that skips adding gravity is the shortcut under test
    assert not a._has_gravity


def test_two_bodies_skip_neighbour_search():
    def scene():
        s = Scene(gravity=(0, 0), params=ContactParams(mu=0.3))
        s.add_body(regular_polygon(6, 1e-3), (0, 0), velocity=(0.5, 0.1))
        s.add_body(regular_polygon(6, 1e-3, 0.2), (2.1e-3, 0), velocity=(-0.5, 0))
        return s

    a, b = _shortcut_pair(scene, 400)
    _same_state(a, b)
    assert a.neighbour_list.method == "all" and b.neighbour_list.method == "kdtree"
    assert b.neighbour_list.builds >= 1


@pytest.mark.parametrize("integrator", ["gear6", "verlet"])
def test_save_load_restart_bit_identical(tmp_path, integrator):
    whole = Simulation(agitated_scene(n=20), 2e-6, integrator=integrator)
    whole.run(steps=400)
    first = Simulation(agitated_scene(n=20), 2e-6, integrator=integrator)
    first.run(steps=150)
    path = first.save(tmp_path / "state.npz")
    assert len(first.state.history) > 0  # the springs are part of what is saved
    second = Simulation.load(path)
    np.testing.assert_array_equal(second.state.history.xi, first.state.history.xi)
    second.run(steps=250)
    _same_state(whole, second)
    assert second.time == whole.time and second.state.step == 400


def test_npz_has_no_pickles(tmp_path):
    sim = Simulation(agitated_scene(n=5), 2e-6)
    sim.run(steps=3)
    with np.load(sim.save(tmp_path / "s.npz"), allow_pickle=False) as z:
        assert "q" in z.files and all(z[k].dtype != object for k in z.files)


def test_run_until_and_observers():
    sim = Simulation(agitated_scene(n=5), 2e-6)
    seen = []
    sim.add_observer(lambda s: seen.append(s.state.step), every=10)
    sim.run(until=1e-4)
    assert sim.state.step == 50 and sim.time == pytest.approx(1e-4)
    assert seen == [10, 20, 30, 40, 50]
    with pytest.raises(InvalidParameterError, match="exactly one"):
        sim.run()


def test_free_fall_is_exact_for_gear():
    scene = Scene()
    scene.add_body(regular_polygon(5, 1e-3), (0.0, 1.0), velocity=(0.1, 0.0))
    sim = Simulation(scene, 1e-4, dt_check="ignore")  # no contact ever: dt needs no bound
    sim.run(steps=1000)
    t = sim.time
    np.testing.assert_allclose(sim.state.position[0], [0.1 * t, 1.0 - 0.5 * 9.81 * t**2], rtol=1e-12)


def test_add_body_mid_run():
    sim = Simulation(agitated_scene(n=5), 2e-6)
    sim.run(steps=10)
    k = sim.add_body(regular_polygon(12, 0.5e-3), (0.0, 8e-3), velocity=(0.0, -0.1))
    assert k == 5 and sim.state.q.shape == (6, 3)
    sim.run(steps=10)
    t = 10 * 2e-6
    assert sim.state.position[5, 1] == pytest.approx(8e-3 - 0.1 * t - 0.5 * 9.81 * t**2, rel=1e-12)


def test_add_body_checks_dt_only_when_the_bound_can_change(monkeypatch):
    """A body like those already there leaves collision_time's bound as it was (the check is skipped); a
    lighter or thinner one is checked, and a dt too large for it raises as at the start."""
    scene = agitated_scene(n=4)
    t_c = collision_time(scene)
    sim = Simulation(scene, suggest_dt(scene), dt_check="raise")
    checks = []
    # private: whether the dt check runs at all is under test (its verdict is the same either way)
    check = Simulation._check_dt
    monkeypatch.setattr(Simulation, "_check_dt", lambda self: checks.append(1) or check(self))
    sim.add_body(regular_polygon(12, 0.5e-3, 0.3), (0.0, 8e-3))  # the scene's 12-gon, turned: no change
    assert collision_time(sim.scene) == t_c and checks == []
    with pytest.raises(TimeStepError, match="suggest_dt"):
        sim.add_body(regular_polygon(12, 0.1e-3), (0.0, 9e-3))  # 25 times lighter: t_c / 5
    small = Simulation(scene, suggest_dt(scene) / 10, dt_check="raise")
    small.add_body(regular_polygon(12, 0.1e-3), (0.0, 9e-3))
    assert collision_time(small.scene) < t_c / 3
    with pytest.raises(TimeStepError, match="suggest_dt"):  # the new, smaller bound is the one kept
        small.add_body(regular_polygon(12, 0.02e-3), (0.0, 10e-3))


def test_contacts_table():
    sim = Simulation(agitated_scene(n=20), 2e-6)
    sim.run(steps=200)
    c = sim.contacts()
    assert isinstance(c, Contacts)
    assert set(c.keys()) == {"i", "j", "wall", "area", "point", "normal", "fn", "ft"}
    walls = c.wall >= 0
    assert walls.any() and (~walls).any()
    # the wall's index in a field of its own; j = −1 for wall contacts, a body for the others
    assert np.all(c.j[walls] == -1) and np.all(c.wall[~walls] == -1) and np.all(c.j[~walls] > c.i[~walls])
    assert np.all(c.wall[walls] < len(sim.scene.walls))
    np.testing.assert_allclose(np.hypot(*c["normal"].T), 1.0, rtol=1e-12)
    assert np.all(c["area"] > 0)
    # the dict-style reads of earlier versions, and the force on j
    assert c["fn"] is c.fn
    t = np.column_stack((-c.normal[:, 1], c.normal[:, 0]))
    np.testing.assert_array_equal(c["force"], c.fn[:, None] * c.normal + c.ft[:, None] * t)
    with pytest.raises(KeyError, match="fields"):
        c["nonsense"]
    # a copy: changing it does not change the simulation's table
    c.fn[:] = 0.0
    assert np.any(sim.contacts().fn != 0.0)


# -- failure instead of silence ---------------------------------------------------------------------


def _head_on(speed, dt=None, Y=1e7, **kwargs):
    scene = Scene(gravity=(0, 0), params=ContactParams(Y=Y, gamma_n=0.0))
    scene.add_body(regular_polygon(4, 1e-3, np.pi / 4), (0.0, 0.0), velocity=(speed, 0.0))
    scene.add_body(regular_polygon(4, 1e-3, np.pi / 4), (1.5e-3, 0.0), velocity=(-speed, 0.0))
    return Simulation(scene, dt or suggest_dt(scene), dt_check="ignore", **kwargs)


def test_deep_overlap_raises_named_error():
    sim = _head_on(30.0)
    with pytest.raises(SimulationBlowUp, match="of the smaller polygon") as info:
        sim.run(steps=20000)
    assert info.value.cause == "overlap" and info.value.bodies == (0, 1) and info.value.step > 0


def test_concentric_overlap_is_fatal():
    scene = Scene(gravity=(0, 0))
    scene.add_body(regular_polygon(4, 1e-3), (0.0, 0.0))
    scene.add_body(regular_polygon(4, 1e-3), (0.0, 0.0))
    sim = Simulation(scene, 1e-6, max_overlap_fraction=1.0)
    with pytest.raises(SimulationBlowUp, match="undefined") as info:
        sim.step()
    assert info.value.cause == "undefined-normal"


def test_too_large_dt_warns_or_raises():
    scene = agitated_scene(n=4)
    t_c = collision_time(scene)
    with pytest.warns(TimeStepWarning, match="suggest_dt"):
        Simulation(scene, t_c / 10)
    with pytest.raises(TimeStepError, match="suggest_dt"):
        Simulation(scene, t_c / 10, dt_check="raise")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Simulation(scene, suggest_dt(scene))


def test_unstable_dt_is_caught_not_silent():
    sim = _head_on(0.5, dt=None)
    sim.dt = collision_time(sim.scene) * 0.7  # far above the stable limit of Gear6
    with pytest.raises(SimulationBlowUp) as info:
        sim.run(steps=20000)
    assert info.value.cause in ("energy", "overlap", "non-finite")
    assert "dt" in str(info.value)


def test_collision_time_matches_flat_contact_estimate():
    # two 1 mm 12-gons face on: k = Y s / l with l = 4 × apothem, m_red = m/2; docs/design.md says ~1e-4 s
    scene = Scene()
    scene.add_body(regular_polygon(12, 0.5e-3), (0, 0))
    scene.add_body(regular_polygon(12, 0.5e-3), (2e-3, 0))
    r = 0.5e-3
    s = 2 * r * np.sin(np.pi / 12)
    apothem = r * np.cos(np.pi / 12)
    m = 5000 * 0.5 * 12 * r**2 * np.sin(2 * np.pi / 12)
    expected = np.pi * np.sqrt((m / 2) / (1e7 * s / (4 * apothem)))
    assert collision_time(scene) == pytest.approx(expected, rel=1e-12)
    assert 0.8e-4 < expected < 1.5e-4


@pytest.mark.parametrize(
    ("kwargs", "text"),
    [
        ({"dt": -1.0}, "dt must be"),
        ({"dt": 1e-6, "engine": "gpu"}, "engine 'gpu' is unknown"),
        ({"dt": 1e-6, "integrator": "euler"}, "integrator 'euler'"),
        ({"dt": 1e-6, "max_overlap_fraction": 2.0}, "max_overlap_fraction"),
        ({"dt": 1e-6, "dt_check": "maybe"}, "dt_check"),
    ],
)
def test_bad_simulation_arguments(kwargs, text):
    with pytest.raises(InvalidParameterError, match=text):
        Simulation(agitated_scene(n=2), **kwargs)


@pytest.mark.parametrize(
    ("kwargs", "text"),
    [
        ({"position": (0, np.nan)}, "position"),
        ({"position": (0, 0), "density": 0.0}, "density"),
        ({"position": (0, 0), "velocity": (1, 2, 3)}, "velocity"),
        ({"position": (0, 0), "angle": float("inf")}, "angle"),
    ],
)
def test_bad_body_arguments(kwargs, text):
    with pytest.raises(InvalidParameterError, match=text):
        Scene().add_body(regular_polygon(5, 1.0), **kwargs)


def test_bad_scene_arguments():
    with pytest.raises(InvalidParameterError, match="gravity"):
        Scene(gravity=(0, "down"))
    with pytest.raises(InvalidParameterError, match="thickness"):
        Scene(thickness=0)
    with pytest.raises(InvalidParameterError, match="no bodies"):
        Simulation(Scene(), 1e-6)


def test_tunnelling_speed_is_caught():
    scene = Scene(gravity=(0, 0))
    scene.add_wall([(1e-3, -1e-2), (2e-3, -1e-2), (2e-3, 1e-2), (1e-3, 1e-2)])
    scene.add_body(regular_polygon(4, 0.5e-3), (0.0, 0.0), velocity=(3600.0, 0.0))
    sim = Simulation(scene, suggest_dt(scene))
    with pytest.raises(SimulationBlowUp, match="per step") as info:
        sim.step()
    assert info.value.cause == "speed" and info.value.bodies == (0,)


def test_dt_beyond_stability_is_refused_unless_ignored():
    scene = agitated_scene(n=4)
    t_c = collision_time(scene)
    with pytest.raises(TimeStepError, match="unstable"):
        Simulation(scene, t_c / 4)
    Simulation(scene, t_c / 4, dt_check="ignore")


def test_suggest_dt_accounts_for_rounded_contacts():
    # a 256-gon's edge is short, but its contact chord grows with depth: the bound must not be the edge
    scene = Scene()
    scene.add_body(regular_polygon(256, 0.5e-3), (0, 0))
    r = 0.5e-3
    m = 5000 * 0.5 * 256 * r**2 * np.sin(2 * np.pi / 256)
    r_in = r * np.cos(np.pi / 256)
    chord = 2 * r * np.sqrt(2 * 0.01 - 0.01**2)
    assert collision_time(scene) == pytest.approx(np.pi * np.sqrt(m / (1e7 * chord / (4 * r_in))), rel=1e-12)
