"""A pour's source test inside the run of steps (`Simulation.run`'s ``stop_when``, `SourceClear`).

The reference for every comparison is the loop the pour had before: runs of ``every`` steps, and after
each, in Python, numpy's ``min(hypot(position − source)) < radius`` (written out here, not taken from
dempoly) and the time test; a drop at the first clear test. The in-run test must give the same drops at
the same steps and the same state to the last bit, on every engine.
"""

import math

import numpy as np
import pytest

from dempoly import ContactParams, InvalidParameterError, Scene, Simulation
from dempoly.engines import ENGINES
from dempoly.geometry import regular_polygon
from dempoly.heaps import HeapParams, build
from dempoly.simulation import SourceClear

EVERY, PERIOD = 25, 100  # as the pour's (`dempoly.heaps.pouring`)
SOURCE, RADIUS = (0.0, 6e-3), 1.2e-3  # m: 1 mm 12-gons falling from 6 mm onto a floor
DT, SPEED = 5e-6, 0.5  # s (below the scene's safe time step), m/s downwards at the source


def _scene() -> Scene:
    """A floor, and the first grain at the source falling at 0.2 m/s."""
    scene = Scene(params=ContactParams(mu=0.3))
    scene.add_wall([(-5e-3, -1e-3), (5e-3, -1e-3), (5e-3, 0.0), (-5e-3, 0.0)])
    scene.add_body(regular_polygon(12, 0.5e-3), SOURCE, velocity=(0.0, -SPEED))
    return scene


def _drop(sim: Simulation, k: int) -> None:
    """Grain ``k`` at the source, 1 mm to the left, on the axis or to the right (three columns)."""
    sim.add_body(regular_polygon(12, 0.5e-3), (1e-3 * (k % 3 - 1), SOURCE[1]), velocity=(0.0, -SPEED))


def _python_clear(sim: Simulation, not_before: float) -> bool:
    """The pour's former test (numpy, in Python): no body within RADIUS, and not before ``not_before``."""
    if np.min(np.hypot(*(sim.state.position - np.array(SOURCE)).T)) < RADIUS:
        return False
    return sim.time >= not_before


def _pour(engine: str, in_run: bool, steps: int, interval: float) -> tuple[Simulation, list[int]]:
    """Drop grains at the source as soon as it is clear (and ``interval`` s after the last drop), for
    ``steps`` steps; the test in the run (``in_run``) or after runs of EVERY steps in Python."""
    sim = Simulation(_scene(), DT, engine=engine, threads=1)
    drops, not_before = [], -math.inf
    while sim.state.step < steps:
        if in_run:
            stop = SourceClear(SOURCE, RADIUS, EVERY, not_before=not_before, period=PERIOD)
            sim.run(steps=steps - sim.state.step, progress=False, stop_when=stop)
        else:
            sim.run(steps=EVERY, progress=False)
        if _python_clear(sim, not_before):
            drops.append(sim.state.step)
            _drop(sim, len(drops))
            not_before = sim.time + interval
    return sim, drops


def _engines() -> list[str]:
    return [e for e in ("reference", "numpy", "compiled") if e in ENGINES]


@pytest.mark.parametrize("interval", [0.0, 3e-3])  # a grain falls clear in ~2.3 ms
def test_the_in_run_source_test_drops_on_the_same_steps_as_the_python_loop(interval):
    """Point source (interval 0) and rain-like spacing in time: same drops, same bits, every engine."""
    steps = 3000
    loop, loop_drops = _pour("numpy", False, steps, interval)
    assert len(loop_drops) >= 3  # the grains fell clear and others followed
    if interval:
        assert np.all(np.diff(loop_drops) * DT >= interval)  # the time test held some drops back
    for engine in _engines():
        sim, drops = _pour(engine, True, steps, interval)
        assert drops == loop_drops, engine
        assert sim.state.step == loop.state.step
        assert np.array_equal(sim.state.q, loop.state.q), engine
        assert np.array_equal(sim.state.qdot, loop.state.qdot), engine


def test_a_run_stops_at_the_first_clear_test_and_at_the_period():
    sim = Simulation(_scene(), DT, engine=_engines()[-1], threads=1)
    far = SourceClear((1.0, 1.0), RADIUS, EVERY)  # nobody near: clear at the first test
    sim.run(steps=100, stop_when=far)
    assert sim.state.step == EVERY
    busy = SourceClear(sim.state.position[0], RADIUS, EVERY, period=PERIOD)  # on the grain: never clear
    sim.run(steps=100, stop_when=busy)
    assert sim.state.step == PERIOD
    later = SourceClear((1.0, 1.0), RADIUS, EVERY, not_before=(PERIOD + 3 * EVERY) * DT * (1 + 1e-12))
    sim.run(steps=100, stop_when=later)  # clear, but not before the time: the test after it
    assert sim.state.step == PERIOD + 4 * EVERY
    sim.run(steps=2, stop_when=busy)  # the run's length ends it first
    assert sim.state.step == PERIOD + 4 * EVERY + 2


def test_source_clear_is_checked_by_name():
    with pytest.raises(InvalidParameterError, match="radius"):
        SourceClear((0.0, 0.0), 0.0, 5)
    with pytest.raises(InvalidParameterError, match="every"):
        SourceClear((0.0, 0.0), 1.0, 0)
    with pytest.raises(InvalidParameterError, match="point"):
        SourceClear((0.0, math.nan), 1.0, 5)
    sim = Simulation(_scene(), DT, engine="numpy")
    with pytest.raises(InvalidParameterError, match="stop_when"):
        sim.run(steps=1, stop_when=(0.0, 0.0))


@pytest.mark.parametrize(
    "fields",
    [
        {"kind": "h2", "base": 5, "seed": 2},
        {"kind": "h3", "base": 5, "seed": 1},
        {"kind": "h2", "base": 5, "seed": 3, "protocol": "rain"},
    ],
)
def test_a_heap_poured_with_the_in_run_test_equals_the_python_loop(monkeypatch, fields):
    """The library's pour, against the same pour with its runs cut back to the former loop: runs of
    ``every`` steps, each followed by the former test in Python (written out here)."""
    from dempoly.heaps import pouring

    p = HeapParams(**fields, max_relax_time=0.002, engine=_engines()[-1])
    in_run = build(p)
    original = Simulation.run
    returns = {"in_run": 0, "loop": 0}

    def former_loop(self, steps=None, until=None, observers=None, progress=None, *, stop_when=None):
        if stop_when is None:
            return original(self, steps, until, observers, progress)
        end = self.state.step + steps
        assert self.state.step % stop_when.every == 0 and end % stop_when.every == 0
        while self.state.step < end:
            original(self, steps=stop_when.every, progress=progress)
            returns["loop"] += 1
            position, source = self.state.position, np.array(stop_when.point)
            busy = np.min(np.hypot(*(position - source).T)) < stop_when.radius
            if (not busy and self.time >= stop_when.not_before) or self.state.step % stop_when.period == 0:
                break
        return self

    def counted(self, *args, **kwargs):
        returns["in_run"] += kwargs.get("stop_when") is not None
        return original(self, *args, **kwargs)

    monkeypatch.setattr(Simulation, "run", former_loop)
    loop = build(p)
    monkeypatch.setattr(Simulation, "run", counted)
    again = build(p)
    assert in_run.construction == loop.construction == again.construction
    assert in_run.construction["dropped"] >= 3
    for a in (in_run, again):
        assert a.sim.state.step == loop.sim.state.step
        assert np.array_equal(a.sim.state.q, loop.sim.state.q)
        assert np.array_equal(a.sim.state.qdot, loop.sim.state.qdot)
        assert np.array_equal(a.sim.state.history.xi, loop.sim.state.history.xi)
    # the in-run test comes back to Python at most once per heap look (100 steps) or drop
    drop_steps = in_run.construction["drop_steps"]
    assert returns["in_run"] <= drop_steps // pouring.LOOK_EVERY + in_run.construction["dropped"] + 1
    assert returns["loop"] == drop_steps // pouring.CHECK_EVERY
