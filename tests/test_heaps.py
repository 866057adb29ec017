"""Heap builders (docs/design.md §7): lattice geometry, shape measures, purity in (params, seed), runners."""

import math
import pickle
from concurrent.futures import Executor, ThreadPoolExecutor

import numpy as np
import pytest

from dempoly import ContactParams, InvalidParameterError, Scene, suggest_dt
from dempoly.engines import ENGINES
from dempoly.heaps import (
    ROW_HEIGHT,
    SPACING,
    angle_of_repose,
    build,
    build_many,
    continue_relaxation,
    default_engine,
    h1,
    h1_positions,
    h2,
    heap_cluster,
    heap_dt,
    heap_members,
    particle,
    triangle_misfit,
)


class SerialExecutor(Executor):
    """Runs each job at once in the caller's thread (what a test needs from an executor)."""

    def map(self, fn, *iterables, timeout=None, chunksize=1):
        return [fn(*args) for args in zip(*iterables, strict=True)]


def two_particles():
    scene = Scene(params=ContactParams(mu=0.6))
    scene.add_body(particle(), (0.0, 0.0))
    scene.add_body(particle(), (5 * SPACING, 0.0))
    return scene


@pytest.fixture(scope="module")
def small_h1():
    """h1 with a fixed row of 7: rows 7, 4, 1 (5 movable particles), μ = 0.3: relaxed in ~4000 steps."""
    return h1(base=7, mu=0.3)


def test_lattice_rows_and_count():
    centres, fixed = h1_positions(100)
    assert len(centres) == 1717  # 100 + 97 + … + 1 (paper §3.1)
    assert fixed.sum() == 100
    heights = np.unique(np.round(centres[:, 1] / ROW_HEIGHT).astype(int))
    counts = [int(np.sum(np.isclose(centres[:, 1], k * ROW_HEIGHT))) for k in heights]
    assert counts == list(range(100, 0, -3))
    # neighbours on the lattice are two apothems apart: touching face to face, no overlap
    apothem = 0.5e-3 * math.cos(math.pi / 12)
    d = np.hypot(*(centres[:, None, :] - centres[None, :, :]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    assert d.min() == pytest.approx(2 * apothem, rel=1e-12)
    assert SPACING == pytest.approx(2 * apothem, rel=1e-15)


def test_particle_faces_point_at_the_lattice_neighbours():
    v = particle()
    edges = np.roll(v, -1, axis=0) - v
    normals = np.degrees(np.arctan2(-edges[:, 0], edges[:, 1])) % 360.0  # outward normals (CCW polygon)
    for direction in (0.0, 60.0, 120.0, 90.0):
        assert np.min(np.abs((normals - direction + 180.0) % 360.0 - 180.0)) < 1e-9


def test_angle_of_repose_of_lattices():
    centres, fixed = h1_positions(40)
    result = angle_of_repose(centres[~fixed], floor_level=0.5 * SPACING)
    assert result["angle_deg"] == pytest.approx(30.0, abs=1e-9)
    # rows shrinking by 5 instead of 3: tan θ = (√3/2) / 2.5
    rows = [
        np.column_stack(((np.arange(n) - (n - 1) / 2) * SPACING, np.full(n, k * ROW_HEIGHT)))
        for k, n in enumerate(range(41, 0, -5))
    ]
    flatter = np.concatenate(rows[1:])
    expected = math.degrees(math.atan(math.sqrt(3) / 2 / 2.5))
    assert angle_of_repose(flatter, floor_level=0.5 * SPACING)["angle_deg"] == pytest.approx(
        expected, abs=1e-9
    )


def test_triangle_misfit_tells_a_triangle_from_a_trapezoid():
    x = np.linspace(-10.0, 10.0, 41)
    tent = 5.0 - 0.5 * np.abs(x)
    measure = triangle_misfit(x, tent)
    assert measure["triangle_rms_misfit"] < 1e-9
    assert measure["fill_ratio"] == pytest.approx(1.0, abs=0.06)  # discrete sum of a tent
    flat_top = np.minimum(tent, 2.5)
    trapezoid = triangle_misfit(x, flat_top)
    assert trapezoid["triangle_rms_misfit"] > 0.05
    assert trapezoid["fill_ratio"] > 1.3


def test_small_h1_relaxes_and_the_floor_carries_it(small_h1):
    heap = small_h1
    s = heap.summary()
    assert s["n_particles"] == 5
    assert s["n_fixed"] == 7
    assert s["relaxation_criterion_reached"]
    assert s["relaxation"]["kinetic_energy_per_particle_J"] < s["relaxation"]["threshold_J"]
    assert s["total_weight"] == pytest.approx(5 * 5000 * 3 * (0.5e-3) ** 2 * 9.81, rel=1e-12)
    assert abs(s["base_vertical_force_relative_error"]) < 0.005
    assert s["angle_of_repose_deg"] == pytest.approx(30.0, abs=1e-3)
    for key in ("steps", "simulated_time_s", "wall_time_s", "engine", "integrator", "dt_s", "seed"):
        assert key in s
    assert s["parameters"]["base"] == 7 and s["parameters"]["mu"] == 0.3


def test_h1_profile_is_symmetric_with_a_vertical_axis_in_the_middle(small_h1):
    p = small_h1.profile()
    centre = p.x.size // 2
    assert p.x[centre] == 0.0
    peak = np.nanmax(p.S_zz)
    assert p.S_zz[centre] == pytest.approx(peak)
    filled = p.n_particles > 0
    # The lattice is mirror symmetric and stays so up to rounding, which the contact dynamics
    # amplify (measured: 1e-11 of the peak here, 1e-7 at base 16).
    assert np.allclose(p.S_zz[filled], p.S_zz[::-1][filled], rtol=0, atol=1e-6 * peak)
    assert np.allclose(p.S_xz[filled], -p.S_xz[::-1][filled], rtol=0, atol=1e-6 * peak)
    assert p.phi_deg[centre] == pytest.approx(90.0, abs=2.0)


def test_h1_is_a_pure_function_and_jitter_uses_the_seed():
    a = h1(base=4, max_relax_time=0.002)
    b = h1(base=4, max_relax_time=0.002)
    assert np.array_equal(a.sim.state.q, b.sim.state.q)
    c = h1(base=4, max_relax_time=0.002, jitter=1e-6, seed=1)
    d = h1(base=4, max_relax_time=0.002, jitter=1e-6, seed=2)
    assert not np.array_equal(c.sim.state.q, d.sim.state.q)
    assert np.array_equal(c.sim.state.q, h1(base=4, max_relax_time=0.002, jitter=1e-6, seed=1).sim.state.q)


def test_relaxation_can_be_continued():
    heap = h1(base=7, mu=0.3, max_relax_time=0.002)
    assert not heap.relaxation["reached"]
    steps = heap.sim.state.step
    continue_relaxation(heap, max_relax_time=0.05)
    assert heap.relaxation["reached"]
    assert heap.sim.state.step > steps
    assert heap.relaxation["relaxation_time_s"] == pytest.approx(heap.sim.time)


def test_h2_pours_deterministically_from_the_seed():
    kwargs = {"base": 4, "max_particles": 2, "max_relax_time": 0.002}
    a, b, c = h2(seed=5, **kwargs), h2(seed=5, **kwargs), h2(seed=6, **kwargs)
    assert a.construction["dropped"] == 2
    # the time step is that of the heap to be, not of the lone first particle
    # the heaps step at t_c/20 of two particles (benchmarks/heap_dt.py), suggest_dt at t_c/50
    assert a.sim.dt == heap_dt(ContactParams(mu=0.6)) == pytest.approx(2.5 * suggest_dt(two_particles()))
    assert np.array_equal(a.sim.state.q, b.sim.state.q)
    assert not np.array_equal(a.sim.state.q, c.sim.state.q)
    floor = a.sim.model.fixed
    assert floor.sum() == 2 * math.ceil(0.5 * 3.0 * 4) + 1  # rough floor, 3·base wide
    heights = a.sim.state.position[floor, 1]
    assert np.all(heights <= -0.5 * SPACING) and np.all(heights > -0.6 * SPACING)  # roughness 0.1 d


def test_the_pour_interval_bounds_the_drops_of_a_falling_stream():
    from dempoly.heaps import GRAVITY, HeapParams
    from dempoly.heaps.params import SOURCE_CLEARANCE
    from dempoly.heaps.pouring import CHECK_EVERY

    p = HeapParams(kind="h2", base=30, max_particles=6, max_relax_time=0.001)
    heap = build(p)
    drops = heap.construction["dropped"] - 1  # the first particle is in the scene from the start
    assert heap.construction["stopped_because"] == "max_particles dropped" and drops == 5
    interval = heap.construction["drop_time_s"] / drops
    # the previous particle falls freely from the source at drop_speed: it is clear after t_free
    # (0.5·g·t² + v0·t = clearance); its sideways offset (σ = 0.02 d) shortens that by at most 2 %
    # of the clearance, and the source looks every CHECK_EVERY steps
    v0 = p.drop_speed

    def t_free(c):
        return (math.sqrt(v0**2 + 2 * GRAVITY * c) - v0) / GRAVITY

    assert t_free(0.98 * SOURCE_CLEARANCE) <= interval <= t_free(SOURCE_CLEARANCE) + CHECK_EVERY * heap.sim.dt
    assert interval <= p.pour_interval()  # the estimate's interval is an upper bound


@pytest.mark.parametrize("kind", ["h2", "h3"])
def test_the_heaps_larger_skin_changes_no_bit(kind):
    from dempoly.heaps import params

    def poured(skin):
        return build(kind, base=8, seed=3, max_relax_time=0.01, skin=skin)

    heap, default = poured(params.CIRCUMRADIUS), poured(None)  # None: NeighbourList's 10 % of R
    assert heap.sim.neighbour_list.skin == pytest.approx(10 * default.sim.neighbour_list.skin, rel=1e-12)
    # the skin was used up less often, and with friction: the tangential springs had to survive it
    assert heap.sim.neighbour_list.builds < default.sim.neighbour_list.builds / 3
    assert len(heap.sim.state.history) > 0
    assert np.array_equal(heap.sim.state.q, default.sim.state.q)
    assert np.array_equal(heap.sim.state.qdot, default.sim.state.qdot)
    assert np.array_equal(heap.sim.state.history.xi, default.sim.state.history.xi)


def test_build_many_with_any_executor():
    kwargs = {"base": 4, "max_relax_time": 0.002}
    serial = build_many("h1", [0, 1], executor=SerialExecutor(), **kwargs)
    with ThreadPoolExecutor(max_workers=2) as pool:
        threaded = build_many("h1", [0, 1], executor=pool, **kwargs)
    assert [h.parameters["seed"] for h in threaded] == [0, 1]
    for x, y in zip(serial, threaded, strict=True):
        assert np.array_equal(x.sim.state.q, y.sim.state.q)


def test_heap_survives_pickling(small_h1):
    copy = pickle.loads(pickle.dumps(small_h1))
    assert np.array_equal(copy.profile().S_zz, small_h1.profile().S_zz, equal_nan=True)


def test_cluster_leaves_out_a_particle_that_rolled_away(small_h1):
    sim = pickle.loads(pickle.dumps(small_h1.sim))  # a copy: the fixture is shared
    before = heap_cluster(sim, small_h1.floor_level)
    assert before.sum() == 5
    far = sim.add_body(particle(), (20 * SPACING, 0.5 * SPACING))
    after = heap_cluster(sim, small_h1.floor_level)
    assert not after[far] and after.sum() == 5
    members = heap_members(sim)  # the same by contacts
    assert not members[far] and members.sum() == 5


def test_invalid_parameters_are_named():
    with pytest.raises(InvalidParameterError, match="base"):
        h1(base=2)
    with pytest.raises(InvalidParameterError, match="mu"):
        h1(base=7, mu=-1.0)
    with pytest.raises(InvalidParameterError, match="kind"):
        build("h4")
    with pytest.raises(InvalidParameterError, match="drop_speed"):
        h2(base=4, drop_speed=-1.0)


def test_default_engine_is_registered():
    assert default_engine() in ENGINES
