"""The engine interface and the registry of engines by name."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dempoly.errors import InvalidParameterError
from dempoly.neighbors import Candidates
from dempoly.state import ContactHistory, Model

__all__ = ["Engine", "Evaluation", "ENGINES", "register_engine", "get_engine", "CONTACT_FIELDS"]

CONTACT_FIELDS = ("i", "j", "area", "point", "normal", "fn", "ft")


@dataclass
class Evaluation:
    """One force evaluation.

    Attributes
    ----------
    force : (N, 2) total contact force on each body in N.
    torque : (N,) total contact torque on each body in N m (zeros when rotation is skipped).
    history : the tangential springs of the contacts open now.
    contacts : dict of arrays ``i, j`` (j = −1 − wall for walls), ``area`` (m²), ``point`` (K, 2)
        force points (m), ``normal`` (K, 2) from i into j, ``fn`` and ``ft`` (N): normal and
        tangential force on j along n and t = (−n_y, n_x).
    """

    force: NDArray
    torque: NDArray
    history: ContactHistory
    contacts: dict[str, NDArray]


class Engine:
    """Base class: ``evaluate`` computes every contact force of one step.

    Parameters
    ----------
    model : Model
        Body constants, walls, contact parameters.
    """

    name = "base"

    def __init__(self, model: Model) -> None:
        self.model = model

    def evaluate(
        self,
        q: NDArray,
        qdot: NDArray,
        candidates: Candidates,
        history: ContactHistory,
        dt: float,
        *,
        friction: bool,
        rotation: bool,
    ) -> Evaluation:
        """Forces and torques at state ``(q, qdot)`` (N, 3); advances the springs by ``dt``."""
        raise NotImplementedError


ENGINES: dict[str, type[Engine]] = {}


def register_engine(cls: type[Engine]) -> type[Engine]:
    """Class decorator: make an engine available by its ``name``."""
    ENGINES[cls.name] = cls
    return cls


def get_engine(name: str) -> type[Engine]:
    """The engine class registered as ``name``."""
    if name not in ENGINES:
        raise InvalidParameterError(f"engine {name!r} is unknown; choose one of {sorted(ENGINES)}")
    return ENGINES[name]


def empty_contacts() -> dict[str, NDArray]:
    """A contacts table with no rows."""
    z = np.zeros(0)
    return {
        "i": np.zeros(0, dtype=np.int64),
        "j": np.zeros(0, dtype=np.int64),
        "area": z,
        "point": np.zeros((0, 2)),
        "normal": np.zeros((0, 2)),
        "fn": z,
        "ft": z,
    }
