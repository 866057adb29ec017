"""The blow-up checks' tests, written once for every engine (docs/design.md §8).

`Simulation` applies them to whole arrays and raises the named error (`dempoly.errors.SimulationBlowUp`)
with the step, the bodies and what to change; the compiled engine's run of steps applies them body by
body or contact by contact and returns to Python, which checks again and raises. Scalars or arrays.
"""

from __future__ import annotations

__all__ = ["too_deep", "too_fast"]


def too_deep(area, smaller, limit):
    """Whether an overlap of ``area`` (m²) exceeds ``limit`` times the ``smaller`` polygon's area (m²)."""
    return area / smaller > limit


def too_fast(vx, vy, dt, quarter_radius2):
    """Whether a body at (vx, vy) m/s moves more than a quarter of the smallest radius in a step dt (s).

    ``quarter_radius2`` is (R_min/4)² in m²: a body moving further can pass through a thin partner between
    two force evaluations (tunnelling), and contacts would be missed.
    """
    return (vx * vx + vy * vy) * (dt * dt) > quarter_radius2
