"""Where the pour drops its next grain: the construction protocols of h2 and h3 (docs/design.md §7).

- ``"point"``: a point source above the middle (paper §3.2), ``source_clearance``·d above the centre of
  the heap's highest grain; it rises with the heap and never falls, so that every grain meets the apex
  at the same speed (`HeapParams.nominal_impact_speed`). A grain leaves it once no body is within
  `SOURCE_CLEARANCE` of it.
- ``"rain"``: sources spread uniformly over the final base width (base·d, centred), each drop at a new x
  drawn from the build's generator, ``source_clearance``·d above the local surface there (the highest
  resting grain within a circumradius of x, else the floor): the same impact speed as the point source.
  The grains fall one per `HeapParams.pour_interval` (the point source's longest interval between
  drops), not faster: about the point source's mass flux, spread over the base instead of on the
  apex. Rain has no apex to grow a base from, so it pours a fixed number of grains
  (`HeapParams.particle_cap`: base²/6, the lattice heap's count) instead of stopping when the lowest
  layer holds ``base``.

The pour loop (`dempoly.heaps.pouring`) runs its steps until `clear_test` holds (inside the run of
steps), asks `ready` (the same test) whether to drop now and `after_drop` where the next source is; the
loop itself is the same for every protocol.
"""

from __future__ import annotations

import math

import numpy as np

from dempoly.heaps.params import CIRCUMRADIUS, SOURCE_CLEARANCE, SPACING, HeapParams
from dempoly.heaps.shape import floor_bodies
from dempoly.simulation.stops import SourceClear

__all__ = ["first_source", "ready", "clear_test", "after_drop", "follows_top", "local_surface"]


def follows_top(p: HeapParams) -> bool:
    """Whether the source rises with the heap's top (the point source) and pouring stops when the lowest
    layer holds ``base`` grains."""
    return p.protocol == "point"


def local_surface(sim, x: float, floor_level: float, max_speed: float) -> float:
    """Height (m) of the highest centre of a resting grain (speed < ``max_speed``) within a circumradius
    of ``x``; the floor's level less half a spacing (a grain's centre on the floor) if there is none."""
    pos = sim.state.position
    speed = np.hypot(*sim.state.velocity.T)
    near = ~floor_bodies(sim) & (np.abs(pos[:, 0] - x) < CIRCUMRADIUS) & (speed < max_speed)
    near &= pos[:, 1] > floor_level - SPACING
    return float(pos[near, 1].max()) if near.any() else floor_level - 0.5 * SPACING


def _rain_source(p: HeapParams, rng: np.random.Generator, sim, floor_level: float) -> np.ndarray:
    x = rng.uniform(-0.5 * p.base * SPACING, 0.5 * p.base * SPACING)
    surface = local_surface(sim, x, floor_level, 0.5 * max(p.drop_speed, 0.1))
    return np.array([x, max(surface, floor_level + 0.5 * SPACING) + p.source_clearance() * SPACING])


def first_source(p: HeapParams, rng: np.random.Generator, floor_level: float) -> np.ndarray:
    """Where the first grain leaves (nothing is poured yet: above the floor)."""
    height = floor_level + 0.5 * SPACING + p.source_clearance() * SPACING
    if p.protocol == "point":
        return np.array([0.0, height])
    return np.array([rng.uniform(-0.5 * p.base * SPACING, 0.5 * p.base * SPACING), height])


def clear_test(p: HeapParams, source: np.ndarray, loop: dict, every: int, period: int | None) -> SourceClear:
    """The test `ready` makes, as a `SourceClear` that ends a run of steps (``every``, ``period`` in
    steps) at the first step at which a grain may leave ``source``: no body within `SOURCE_CLEARANCE`,
    and for rain not before the time of the next drop."""
    not_before = -math.inf if p.protocol == "point" else loop.get("next_drop_s", 0.0)
    return SourceClear(source, SOURCE_CLEARANCE, every, not_before=not_before, period=period)


def ready(p: HeapParams, sim, source: np.ndarray, loop: dict) -> bool:
    """Whether a grain may leave ``source`` now: no body within `SOURCE_CLEARANCE`, and for rain the
    point source's interval since the last drop (`clear_test`'s test, made now)."""
    return clear_test(p, source, loop, 1, None).clear(sim.state.position, sim.time)


def after_drop(
    p: HeapParams, rng: np.random.Generator, sim, source: np.ndarray, loop: dict, floor_level: float
):
    """The source of the next grain (the point source stays; rain draws a new x) and, for rain, the
    earliest time of the next drop in ``loop``."""
    if p.protocol == "point":
        return source
    loop["next_drop_s"] = float(sim.time + p.pour_interval())
    return _rain_source(p, rng, sim, floor_level)
