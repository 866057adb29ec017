"""The grains a heap is made of, drawn from the build's random generator (docs/design.md §7).

The paper's particles are "of about 1 mm" (§2.1); a grain set says which:

- ``"12-gon"``: the regular 12-gon of circumradius R = 0.5 mm (`dempoly.heaps.params.particle`), the
  default and h1's grain;
- ``"12-gon-disperse"``: regular 12-gons of circumradius uniform in `DISPERSE_RANGE`·R;
- ``"irregular"``: after Matuttis & Chen (*Understanding the Discrete Element Method*, 2014): k corners,
  k uniform in 5 … 8, at equal parametric angles 2πj/k on an ellipse (a cos t, b sin t) whose semi-axes a,
  b are drawn independently, uniform in `IRREGULAR_RANGE`·R, turned by an angle uniform in [0, 2π). The
  corners of an ellipse taken in order make a convex polygon.

Mass and moment of inertia follow from each polygon (`dempoly.Scene.add_body`, density × area). The
time step comes from the stiffest, lightest contact the set can form (`extremes`, `heap_dt`).

For h1, Luding's disorder (Luding, PRE 55, 4720, 1997): every 12-gon of the lattice scaled by 1 + ξ,
ξ uniform in [−r/2, r/2] (`disorder_scales`); the lattice spacing is widened by 1 + r/2, so that the two
largest possible neighbours just touch and nothing overlaps at the start (gravity closes the gaps).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from dempoly.errors import InvalidParameterError
from dempoly.geometry import regular_polygon

__all__ = ["GRAIN_SETS", "DISPERSE_RANGE", "IRREGULAR_RANGE", "draw", "extremes", "disorder_scales"]

GRAIN_SETS = ("12-gon", "12-gon-disperse", "irregular")
DISPERSE_RANGE = (0.8, 1.0)  # circumradius of a size-disperse 12-gon, in units of R ("about 1 mm")
IRREGULAR_RANGE = (0.8, 1.0)  # semi-axes of an irregular grain's ellipse, in units of R (Matuttis & Chen)
IRREGULAR_CORNERS = (5, 8)  # fewest and most corners of an irregular grain


def _check(grains: str) -> None:
    if grains not in GRAIN_SETS:
        raise InvalidParameterError(f"grains = {grains!r}: must be one of {GRAIN_SETS}")


def ellipse_polygon(corners: int, a: float, b: float, angle: float = 0.0) -> NDArray:
    """Vertices (k, 2) in m: ``corners`` points at parametric angles 2πj/k on the ellipse of semi-axes
    ``a``, ``b`` (m), counter-clockwise, turned by ``angle`` (rad) about the centre."""
    t = 2.0 * math.pi * np.arange(corners) / corners
    c, s = math.cos(angle), math.sin(angle)
    x, y = a * np.cos(t), b * np.sin(t)
    return np.column_stack((c * x - s * y, s * x + c * y))


def draw(grains: str, rng: np.random.Generator, radius: float, sides: int = 12) -> NDArray:
    """One grain of the set ``grains``, vertices (k, 2) in m about its centre, with its orientation.

    ``radius`` is R, the 12-gon's circumradius. The 12-gon takes one number from ``rng`` (its angle, in
    [0, 2π/12): the same draws as the heaps before grain sets existed, so their heaps are unchanged);
    the others take theirs in the order size(s), [corners,] angle.
    """
    _check(grains)
    if grains == "12-gon":
        return regular_polygon(sides, radius, rng.uniform(0, 2 * math.pi / sides))
    if grains == "12-gon-disperse":
        size = rng.uniform(*DISPERSE_RANGE) * radius
        return regular_polygon(sides, size, rng.uniform(0, 2 * math.pi / sides))
    corners = int(rng.integers(IRREGULAR_CORNERS[0], IRREGULAR_CORNERS[1] + 1))
    a, b = rng.uniform(*IRREGULAR_RANGE, 2) * radius
    return ellipse_polygon(corners, a, b, rng.uniform(0.0, 2.0 * math.pi))


def extremes(grains: str, radius: float, sides: int = 12, disorder: float = 0.0) -> list[NDArray]:
    """Grains that bound the set's stiffest, lightest contact (for `dempoly.collision_time`).

    The bound takes the longest face, the smallest inradius and the smallest mass over the grains it is
    given, so these are the set's corner cases: the smallest and largest 12-gon; for irregular grains
    every corner count at every pair of extreme semi-axes, at 16 turns of the ellipse (a face's length
    and the inradius do not depend on the turn, the bound is exact; the turns cost nothing). With
    ``disorder`` r (h1), the 12-gons scaled by 1 ± r/2.
    """
    _check(grains)
    if grains == "12-gon":
        return [regular_polygon(sides, radius * (1.0 + f * disorder / 2.0)) for f in (-1.0, 1.0)]
    if grains == "12-gon-disperse":
        return [regular_polygon(sides, radius * f) for f in DISPERSE_RANGE]
    lo, hi = IRREGULAR_CORNERS
    return [
        ellipse_polygon(k, a * radius, b * radius, turn)
        for k in range(lo, hi + 1)
        for a in IRREGULAR_RANGE
        for b in IRREGULAR_RANGE
        for turn in np.linspace(0.0, math.pi, 16, endpoint=False)
    ]


def disorder_scales(rng: np.random.Generator, n: int, disorder: float) -> NDArray:
    """(n,) size factors 1 + ξ, ξ uniform in [−r/2, r/2] (Luding 1997), r = ``disorder``; ones for r = 0
    (drawing nothing from ``rng``)."""
    if disorder == 0.0:
        return np.ones(n)
    return 1.0 + rng.uniform(-0.5 * disorder, 0.5 * disorder, n)
