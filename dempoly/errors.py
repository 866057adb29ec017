"""The named errors dempoly raises.

Every error says what was wrong and what to change; numerical trouble is never silent.
"""

from __future__ import annotations


class DempolyError(Exception):
    """Base class of every error dempoly raises on purpose."""


class InvalidPolygonError(DempolyError, ValueError):
    """A polygon is not a convex, non-degenerate, finite polygon."""


class InvalidParameterError(DempolyError, ValueError):
    """A model or run parameter has a value outside its domain."""


class SimulationBlowUp(DempolyError, RuntimeError):
    """The state went non-finite, an overlap grew too deep, or energy grew without a source.

    Attributes
    ----------
    step : int
        The step (counted from the start of the simulation) at which the trouble was found.
    bodies : tuple of int
        The bodies involved (negative numbers are walls: ``-1 - wall_index``).
    cause : str
        ``"non-finite"``, ``"overlap"``, ``"undefined-normal"``, ``"energy"`` or ``"speed"``
        (a body moves more than a quarter of the smallest radius in one step: contacts would be missed).
    """

    def __init__(self, message: str, *, step: int, bodies: tuple[int, ...], cause: str) -> None:
        super().__init__(message)
        self.step = step
        self.bodies = tuple(int(b) for b in bodies)
        self.cause = cause

    def __reduce__(self):
        # keyword-only arguments: pickle (process pools, dask) must pass them by name, else a blow-up in
        # a worker cannot travel back and breaks the whole pool
        return _rebuild_blow_up, (str(self), self.step, self.bodies, self.cause)


def _rebuild_blow_up(message: str, step: int, bodies: tuple[int, ...], cause: str) -> SimulationBlowUp:
    return SimulationBlowUp(message, step=step, bodies=bodies, cause=cause)


class TimeStepWarning(UserWarning):
    """The time step is above the safe fraction of the stiffest contact's collision time."""


class TimeStepError(DempolyError, ValueError):
    """The time step is above the safe fraction and the simulation was asked to refuse it."""
