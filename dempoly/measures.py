"""Measures of a scene's state that scene files ask for by name (``[measures]``) and example tests assert on.

Each is a pure function of a `Simulation` (it changes nothing) returning a float, with its unit:

- `bed_angle`: the dynamic angle of repose of a drum's charge (degrees), from its centre of mass;
- `fraction_below`: the fraction of the movable bodies whose centre is below a height (a hopper's
  discharge);
- `fraction_inside`: the fraction of movable bodies whose centre lies within a circle (a drum keeps its
  charge);
- `mean_velocity_x`, `mean_displacement_x`: along x (m/s, m; an incline's block).

`MEASURES` maps the names a scene file uses to the function and the unit.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "MEASURES",
    "bed_angle",
    "fraction_below",
    "fraction_inside",
    "mean_velocity_x",
    "mean_displacement_x",
]


def _movable(sim):
    return ~sim.model.fixed


def bed_angle(sim, center: ArrayLike) -> float:
    """Dynamic angle of repose (degrees) of the charge of a drum turning about ``center`` (m).

    The charge's free surface is a chord of the drum; the centre of mass of a circular segment lies on the
    perpendicular to its chord through the drum's centre. So the angle of the line from the centre to the
    centre of mass, measured from straight down (positive towards +x), equals the surface's inclination
    to the horizontal, whatever the filling. A drum turning counter-clockwise lifts its charge on the +x
    side: a positive angle. The centre of mass is the mass-weighted mean of the movable bodies.
    """
    m = sim.model
    free = _movable(sim)
    com = np.average(sim.state.position[free], axis=0, weights=m.mass[free])
    dx, dy = com - np.asarray(center, dtype=float)
    return math.degrees(math.atan2(dx, -dy))


def fraction_below(sim, height: float) -> float:
    """Fraction of the movable bodies whose centre of mass is below ``height`` (m)."""
    free = _movable(sim)
    return float(np.mean(sim.state.position[free, 1] < height))


def fraction_inside(sim, center: ArrayLike, radius: float) -> float:
    """Fraction of the movable bodies whose centre of mass lies within ``radius`` (m) of ``center`` (m)."""
    free = _movable(sim)
    d = sim.state.position[free] - np.asarray(center, dtype=float)
    return float(np.mean(np.hypot(d[:, 0], d[:, 1]) < radius))


def mean_velocity_x(sim) -> float:
    """Mean x-velocity of the movable bodies in m/s."""
    return float(np.mean(sim.state.velocity[_movable(sim), 0]))


def mean_displacement_x(sim, start: ArrayLike) -> float:
    """Mean x-displacement (m) of the movable bodies from their positions ``start`` (N₀, 2) at the start of
    the run (bodies added since are not counted)."""
    start = np.asarray(start, dtype=float)
    n = len(start)
    free = _movable(sim)[:n]
    return float(np.mean(sim.state.position[:n][free, 0] - start[free, 0]))


# name in a scene file's [measures] → (function, unit, the parameters it takes from the file)
MEASURES = {
    "bed_angle": (bed_angle, "deg", ("center",)),
    "fraction_below": (fraction_below, "1", ("height",)),
    "fraction_inside": (fraction_inside, "1", ("center", "radius")),
    "mean_velocity_x": (mean_velocity_x, "m/s", ()),
    "mean_displacement_x": (mean_displacement_x, "m", ()),
}
