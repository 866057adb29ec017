"""HeapParams (dempoly.heaps.params): each field checked by name; recorded parameters rebuild the heap."""

import dataclasses

import numpy as np
import pytest

from dempoly import InvalidParameterError
from dempoly.heaps import HeapParams, h1, h2, heap_dt

BAD = [
    ("kind", "h4"),
    ("base", 3),
    ("base", 10.5),
    ("base", 10**6),
    ("mu", -0.1),
    ("mu", float("nan")),
    ("gamma_n", -1.0),
    ("seed", -1),
    ("seed", 1.5),
    ("stream", -2),
    ("Y", 0.0),
    ("k_t", -0.1),
    ("density", 0.0),
    ("dt", -1e-6),
    ("dt_fraction", 0.5),
    ("engine", "gpu"),
    ("integrator", "rk4"),
    ("relaxer", "magic"),
    ("relax_energy", -1e-9),
    ("max_relax_time", -1.0),
    ("jitter", 0.5),
    ("drop_speed", -0.1),
    ("clearance", 1.0),
    ("roughness", 0.7),
    ("floor_width", 0.5),
    ("max_particles", 0),
    ("mu", "0.3"),
]


@pytest.mark.parametrize(("name", "value"), BAD)
def test_bad_field_is_named(name, value):
    with pytest.raises(InvalidParameterError, match=name):
        HeapParams(**{"kind": "h2", name: value})


def test_h3_floor_is_smooth():
    assert HeapParams(kind="h3").roughness == 0.0
    with pytest.raises(InvalidParameterError, match="roughness"):
        HeapParams(kind="h3", roughness=0.1)


def test_kind_defaults_and_numpy_scalars():
    assert HeapParams(kind="h1").mu == 0.0
    assert HeapParams(kind="h2").mu == 0.6
    p = HeapParams(kind="h2", base=np.int64(20), mu=np.float32(0.25))
    assert p.base == 20 and isinstance(p.base, int)
    assert isinstance(p.mu, float)


def test_frozen_and_unknown_fields_named():
    p = HeapParams()
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.base = 20
    with pytest.raises(InvalidParameterError, match="bse"):
        HeapParams.from_dict({**p.to_dict(), "bse": 3})
    with pytest.raises(InvalidParameterError, match="colour"):
        h1(base=7, colour="red")


def test_caps_follow_base_not_a_copy():
    small = HeapParams(kind="h2", base=10)
    big = small.replace(base=100)
    assert big.relax_time_cap() == pytest.approx(0.5 + 0.02 + 1e-4 * 100**2)
    assert big.particle_cap() > small.particle_cap()


def test_time_step_is_a_fraction_of_the_collision_time():
    p = HeapParams()
    assert p.time_step() == heap_dt(p.contact, p.density)
    half = HeapParams(dt_fraction=p.dt_fraction / 2)
    assert half.time_step() == pytest.approx(0.5 * p.time_step(), rel=1e-12)
    assert HeapParams(dt=1e-6).time_step() == 1e-6


def test_streams_are_seed_sequence_children():
    a = HeapParams(seed=5, stream=0).rng().random(3)
    b = HeapParams(seed=5, stream=1).rng().random(3)
    child = np.random.SeedSequence(5).spawn(2)[1]
    assert np.array_equal(b, np.random.default_rng(child).random(3))
    assert not np.array_equal(a, b)


def test_recorded_parameters_rebuild_the_heap_bit_for_bit():
    heap = h2(base=6, seed=2, max_relax_time=0.01)
    recorded = heap.summary()["parameters"]
    again = h2(HeapParams.from_dict(recorded))
    assert again.params == heap.params
    assert np.array_equal(again.sim.state.q, heap.sim.state.q)
    assert np.array_equal(again.sim.state.qdot, heap.sim.state.qdot)
