"""The settings of a simulation and their validation: each value is checked once, by name, when given.

`Settings.checked` refuses a wrong value with an InvalidParameterError that names it (as HOOMD-blue
validates its parameters when they are set); the facade (`dempoly.simulation.Simulation`) keeps the
frozen result and reads it, and the state file (`dempoly.formats.statefile`) writes and reads it back.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dempoly.checks import is_finite_number, is_number, is_whole_number
from dempoly.engines import UNAVAILABLE, fastest_engine
from dempoly.errors import InvalidParameterError

__all__ = ["Settings"]


@dataclass(frozen=True)
class Settings:
    """What a `Simulation` is asked to do, checked (see `Simulation` for each field's meaning).

    Units: ``dt`` in s, ``skin`` in m (None: the neighbour list's default); ``engine`` is a registered
    engine's name ("auto" already resolved).
    """

    dt: float
    engine: str
    shortcuts: bool
    neighbours: str
    skin: float | None
    max_overlap_fraction: float
    energy_growth: float
    dt_check: str
    threads: int | None

    @classmethod
    def checked(
        cls, dt, engine, shortcuts, neighbours, skin, max_overlap_fraction, energy_growth, dt_check, threads
    ) -> Settings:
        """The settings, or InvalidParameterError naming the first value that is not allowed."""
        if not is_finite_number(dt) or dt <= 0:
            raise InvalidParameterError(
                f"dt must be a positive time step in s, got {dt!r}; dempoly.suggest_dt(scene) gives one"
            )
        if not is_number(max_overlap_fraction) or not 0 < max_overlap_fraction <= 1:
            raise InvalidParameterError(
                f"max_overlap_fraction must be in (0, 1], got {max_overlap_fraction!r}"
            )
        if not is_number(energy_growth) or not energy_growth > 0:
            raise InvalidParameterError(f"energy_growth must be > 0 (inf disables), got {energy_growth!r}")
        if skin is not None and (not is_finite_number(skin) or skin < 0):
            raise InvalidParameterError(f"skin must be None or a length >= 0 in m, got {skin!r}")
        if threads is not None and not (is_whole_number(threads) and threads >= 1):
            raise InvalidParameterError(f"threads = {threads!r}: use None or a whole number >= 1")
        if not isinstance(shortcuts, bool | np.bool_):
            raise InvalidParameterError(f"shortcuts must be True or False, got {shortcuts!r}")
        if not isinstance(engine, str):
            raise InvalidParameterError(f"engine must be a name ('auto', 'compiled', ...), got {engine!r}")
        if dt_check not in ("warn", "raise", "ignore"):
            raise InvalidParameterError(f"dt_check must be 'warn', 'raise' or 'ignore', got {dt_check!r}")
        if neighbours not in ("kdtree", "brute"):
            raise InvalidParameterError(f"neighbours must be 'kdtree' or 'brute', got {neighbours!r}")
        if engine == "auto":
            engine = fastest_engine()
        if engine in UNAVAILABLE:
            raise InvalidParameterError(f"engine {engine!r} is not available: {UNAVAILABLE[engine]}")
        return cls(
            dt=float(dt), engine=engine, shortcuts=bool(shortcuts), neighbours=neighbours, skin=skin,
            max_overlap_fraction=float(max_overlap_fraction), energy_growth=float(energy_growth),
            dt_check=dt_check, threads=threads,
        )  # fmt: skip
