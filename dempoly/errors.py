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


class MissingDependencyError(DempolyError, ImportError):
    """An optional feature needs a package that is not installed; the message says which extra installs it."""


class StateFileError(DempolyError, ValueError):
    """A file that dempoly writes (a saved simulation, a heap result) cannot be read back.

    One error for every way a read can fail — not a file, empty, truncated, corrupted, another
    format or schema version, missing or extra members, arrays of the wrong shape, non-finite
    state, invalid polygons — so that a caller needs to catch only this.

    Attributes
    ----------
    path : str
        The file (or folder) that was read.
    problem : str
        What is wrong with it, and what to do.
    action : str
        ``"read"`` (default) or ``"write"`` (a folder that does not exist, a full disk).
    """

    def __init__(self, path: object, problem: str, action: str = "read") -> None:
        super().__init__(f"cannot {action} {str(path)!r}: {problem}")
        self.path = str(path)
        self.problem = problem
        self.action = action


class SceneChangedError(DempolyError, RuntimeError):
    """The scene a simulation was made from was changed afterwards; the simulation runs its own copy."""


class InitialOverlapWarning(UserWarning):
    """Bodies overlap noticeably before the first step: their stored elastic energy will push them apart."""


class SceneChangedWarning(UserWarning):
    """The scene given to a simulation was changed after the simulation copied it: the change is not run."""


class OutputFolderError(DempolyError, RuntimeError):
    """An output folder cannot be used as asked: another run holds it, its finished result is of other
    parameters, or it holds the files of another command (the message says which and what to do)."""


class OutputLockedError(OutputFolderError):
    """Another dempoly process is writing into the same output folder (the message names it).

    Attributes
    ----------
    holder : dict
        What the lock file says of its holder: ``pid``, ``host``, ``command``, ``started``.
    """

    def __init__(self, message: str, holder: dict) -> None:
        super().__init__(message)
        self.holder = dict(holder)


class ProtocolMismatchError(DempolyError, ValueError):
    """A folder of heaps holds heaps of another construction protocol (grains, disorder, protocol,
    impact speed) than those asked for: resuming into it would mix two protocols in one ensemble."""
