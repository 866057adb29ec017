"""The blow-up checks' tests, written once for every engine (docs/design.md §8).

`Simulation` applies them to whole arrays and raises the named error (`dempoly.errors.SimulationBlowUp`)
with the step, the bodies and what to change; the compiled engine's run of steps applies them body by
body or contact by contact and returns to Python, which checks again and raises. Scalars or arrays.
"""

from __future__ import annotations

import numpy as np

__all__ = ["overlap_fraction", "partner_areas", "too_deep", "too_fast"]


def overlap_fraction(area, area_i, area_j):
    """The overlap ``area`` (m²) as a fraction of the smaller polygon's area, min(A_i, A_j) (m²).

    A contact with a wall takes A_j = ∞ (`partner_areas`): a wall has no size to compare with, so the
    fraction is of the body's own area. Scalars or arrays.
    """
    return area / np.minimum(area_i, area_j)


def partner_areas(area, j):
    """A_j of `overlap_fraction` for contacts with partners ``j`` (int array; j = −1 − w for wall w): the
    bodies' ``area`` (N,) in m², ∞ for a wall."""
    return np.where(j >= 0, area[np.maximum(j, 0)], np.inf)


def too_deep(area, area_i, area_j, limit):
    """Whether an overlap of ``area`` (m²) exceeds ``limit`` of the smaller polygon (`overlap_fraction`)."""
    return overlap_fraction(area, area_i, area_j) > limit


def too_fast(vx, vy, dt, quarter_radius2):
    """Whether a body at (vx, vy) m/s moves more than a quarter of the smallest radius in a step dt (s).

    ``quarter_radius2`` is (R_min/4)² in m²: a body moving further can pass through a thin partner between
    two force evaluations (tunnelling), and contacts would be missed.
    """
    return (vx * vx + vy * vy) * (dt * dt) > quarter_radius2
