"""Conditions that end a run of steps early: `SourceClear`, the test of a pour's point source.

A pour (`dempoly.heaps.pouring`) drops its next grain as soon as no body is near the source. Asked in
Python after every short run of steps, the question cost a return from the compiled run each time;
given to `Simulation.run` as ``stop_when``, it is asked inside the run (the compiled engine's run of
steps, or the Python loop of the other engines) with the same arithmetic, `dempoly.neighbours.near_point`,
and the run ends at the first step at which it holds: the same step as the Python loop's, so the pour's
trajectories do not change by a bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dempoly.errors import InvalidParameterError
from dempoly.neighbours import near_point
from dempoly.scene import is_number

__all__ = ["SourceClear"]


@dataclass(frozen=True)
class SourceClear:
    """Stop a run at the first step, a multiple of ``every``, at which no body is within ``radius`` of
    ``point`` and the simulated time is at least ``not_before``; or at a multiple of ``period``.

    Parameters
    ----------
    point : (2,) float
        The source (m); taken as two floats when made (a later change of the caller's array does not
        move it).
    radius : float
        A body whose centre is closer than this (m; strictly, `dempoly.neighbours.near_point`) keeps
        the source busy.
    every : int
        The test is made after the steps whose number (`State.step`) is a multiple of this.
    not_before : float
        Simulated time (s) before which the source is not clear whatever the bodies do (a rain's
        interval between drops); −inf: no such time.
    period : int or None
        The run also ends after a step whose number is a multiple of this (where the caller looks at
        something else: a pour looks at its heap); None: only the test and the run's length end it.
    """

    point: tuple[float, float]
    radius: float
    every: int
    not_before: float = -math.inf
    period: int | None = None

    def __post_init__(self) -> None:
        point = np.asarray(self.point, dtype=float)
        if point.shape != (2,) or not np.isfinite(point).all():
            raise InvalidParameterError(f"point must be two finite coordinates (m), got {self.point!r}")
        object.__setattr__(self, "point", (float(point[0]), float(point[1])))
        if not is_number(self.radius) or not self.radius > 0 or not math.isfinite(self.radius):
            raise InvalidParameterError(f"radius must be a finite length > 0 m, got {self.radius!r}")
        for name in ("every", "period"):
            value = getattr(self, name)
            if name == "period" and value is None:
                continue
            if not is_number(value) or int(value) != value or value < 1:
                raise InvalidParameterError(f"{name} must be a whole number of steps >= 1, got {value!r}")
            object.__setattr__(self, name, int(value))
        if not is_number(self.not_before) or math.isnan(self.not_before):
            raise InvalidParameterError(f"not_before must be a time in s (or -inf), got {self.not_before!r}")
        object.__setattr__(self, "radius", float(self.radius))
        object.__setattr__(self, "not_before", float(self.not_before))

    def clear(self, position: np.ndarray, time: float) -> bool:
        """Whether the source is clear of the bodies at ``position`` (N, 2) (m) at ``time`` (s)."""
        px, py = self.point
        if np.any(near_point(position[:, 0], position[:, 1], px, py, self.radius)):
            return False
        return time >= self.not_before

    def met(self, step: int, position: np.ndarray, time: float) -> bool:
        """Whether a run ends for the test after step ``step``: a multiple of ``every`` and `clear`."""
        return step % self.every == 0 and self.clear(position, time)
