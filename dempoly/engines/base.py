"""The engine interface, its typed tables, and the registry of engines by name.

A force evaluation has two named stages (docs/design.md §8), each a method of an engine:

1. `Engine.narrow_phase`: candidate pairs → `ContactGeometry` (which pairs overlap, their overlap area,
   force point and normal; paper §2, Fig. 1);
2. `Engine.contact_law`: geometry and state → forces and torques per body, the `Contacts` table with the
   normal and tangential force of every contact, and the tangential springs after this step
   (paper §2.1–2.2).

`Engine.evaluate` runs the two in turn. Every table is a small frozen dataclass of arrays; contacts with
a wall carry the wall's index in ``wall`` (−1 for body pairs), not encoded in ``j``.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray

from dempoly.errors import InvalidParameterError
from dempoly.neighbours import Candidates
from dempoly.state import ContactHistory, Model, mean_kinetic_energies
from dempoly.walls import wall_pose

__all__ = [
    "CONTACT_FIELDS",
    "ENGINES",
    "ContactGeometry",
    "Contacts",
    "Engine",
    "Evaluation",
    "get_engine",
    "register_engine",
]

CONTACT_FIELDS = ("i", "j", "wall", "area", "point", "normal", "fn", "ft")


@dataclass(frozen=True)
class ContactGeometry:
    """What the narrow phase finds: the overlapping pairs and their geometry (K rows).

    Attributes
    ----------
    i : (K,) int64
        First body of each contact (the polygon P of `dempoly.overlap.overlap`).
    j : (K,) int64
        Second body, or −1 for a contact with a wall.
    wall : (K,) int64
        The wall's index, or −1 for a body pair. Body pairs come first, then wall contacts, each in
        the order of the candidates.
    area : (K,) float64
        Overlap area A in m².
    point : (K, 2) float64
        Force point S_ij (centroid of the overlap) in m.
    normal : (K, 2) float64
        Unit normal from i into j (NaN where undefined: concentric polygons).
    """

    i: NDArray[np.int64]
    j: NDArray[np.int64]
    wall: NDArray[np.int64]
    area: NDArray[np.float64]
    point: NDArray[np.float64]
    normal: NDArray[np.float64]

    @classmethod
    def empty(cls) -> ContactGeometry:
        """A table with no rows."""
        z = np.zeros(0, dtype=np.int64)
        return cls(z, z.copy(), z.copy(), np.zeros(0), np.zeros((0, 2)), np.zeros((0, 2)))

    @classmethod
    def from_encoded(cls, i, j, area, point, normal) -> ContactGeometry:
        """From the engines' internal form, in which a wall w is the partner j = −1 − w."""
        i, j = np.asarray(i, dtype=np.int64), np.asarray(j, dtype=np.int64)
        return cls(
            i, np.where(j >= 0, j, -1), np.where(j >= 0, -1, -1 - j),
            np.asarray(area, dtype=float), np.asarray(point, dtype=float).reshape(-1, 2),
            np.asarray(normal, dtype=float).reshape(-1, 2),
        )  # fmt: skip

    @property
    def partner(self) -> NDArray[np.int64]:
        """The partner in the engines' internal form: j for a body, −1 − w for wall w (history keys)."""
        return np.where(self.wall >= 0, -1 - self.wall, self.j)

    @property
    def is_wall(self) -> NDArray[np.bool_]:
        """(K,) True for contacts with a wall."""
        return self.wall >= 0

    def __len__(self) -> int:
        return int(self.i.size)


@dataclass(frozen=True)
class Contacts(ContactGeometry):
    """The contacts of one force evaluation, with their forces (K rows; the table `Simulation.contacts`
    returns).

    Attributes
    ----------
    i, j, wall, area, point, normal
        As in `ContactGeometry`: bodies (j = −1 for a wall), wall index (−1 for body pairs), overlap
        area (m²), force point (m), unit normal from i into j.
    fn : (K,) normal force F_n = F_e + F_v on j along n in N (paper §2.1).
    ft : (K,) tangential force ξ on j along t = (−n_y, n_x) in N (paper §2.2; 0 without friction).

    ``contacts["fn"]`` reads a field by name as well (as the dict of earlier versions did), and
    ``contacts["force"]`` is `force`.
    """

    fn: NDArray[np.float64]
    ft: NDArray[np.float64]

    @classmethod
    def of(cls, geometry: ContactGeometry, fn: NDArray, ft: NDArray) -> Contacts:
        """The geometry's rows with their normal and tangential forces (N)."""
        g = geometry
        return cls(g.i, g.j, g.wall, g.area, g.point, g.normal, np.asarray(fn, float), np.asarray(ft, float))

    @classmethod
    def empty(cls) -> Contacts:
        """A table with no rows."""
        return cls.of(ContactGeometry.empty(), np.zeros(0), np.zeros(0))

    @property
    def force(self) -> NDArray[np.float64]:
        """(K, 2) force on j in N, fn·n + ft·t (i gets −force)."""
        n = self.normal
        return self.fn[:, None] * n + self.ft[:, None] * np.column_stack((-n[:, 1], n[:, 0]))

    def __getitem__(self, name: str) -> NDArray:
        if name == "force":
            return self.force
        if name not in CONTACT_FIELDS:
            raise KeyError(f"contacts have the fields {CONTACT_FIELDS} and 'force', not {name!r}")
        return getattr(self, name)

    def keys(self) -> tuple[str, ...]:
        """The field names (as a dict's keys)."""
        return CONTACT_FIELDS

    def copy(self) -> Contacts:
        """A copy whose arrays share nothing with this table."""
        return Contacts(*(getattr(self, f.name).copy() for f in fields(self)))


@dataclass(frozen=True)
class Evaluation:
    """One force evaluation: what `Engine.evaluate` returns.

    Attributes
    ----------
    force : (N, 2) total contact force on each body in N.
    torque : (N,) total contact torque on each body in N m (zeros when rotation is skipped).
    history : the tangential springs of the contacts open now.
    contacts : the `Contacts` table.
    """

    force: NDArray
    torque: NDArray
    history: ContactHistory
    contacts: Contacts


class Engine:
    """Base class: the narrow phase and the contact law of one force evaluation.

    Parameters
    ----------
    model : Model
        Body constants, walls, contact parameters.
    threads : int or None
        Threads for engines that run in parallel (the compiled one); the others run on one.

    Attributes
    ----------
    wall_world : (W, m_max, 2)
        The walls' world vertices (m) where the narrow phase sees them: as given, until `move_walls`
        places the kinematic ones.
    wall_q, wall_qdot : (W, 3)
        Each wall's centre (its pivot, m; angle, rad) and velocity (m/s, rad/s) as a contact partner:
        zeros for walls that stand still.
    """

    name = "base"

    def __init__(self, model: Model, threads: int | None = None) -> None:
        # ``threads`` is part of every engine's signature; an engine without parallel work (this base,
        # the reference and numpy engines) runs on one thread whatever is asked, and says so here
        self.model = model
        self.threads = 1
        self.wall_world = np.array(model.walls, dtype=float)
        self.wall_q = np.zeros((model.n_walls, 3))
        self.wall_qdot = np.zeros((model.n_walls, 3))

    def move_walls(self, t: float) -> None:
        """Place the kinematic walls at time ``t`` (s) (`dempoly.walls.wall_pose`)."""
        m = self.model
        wall_pose(
            m.wall_moves, m.wall_frame, m.wall_counts, m.wall_pivot, m.wall_velocity, m.wall_omega,
            float(t), self.wall_world, self.wall_q, self.wall_qdot,
        )  # fmt: skip

    def narrow_phase(self, q: NDArray, candidates: Candidates) -> ContactGeometry:
        """Overlaps of the candidate pairs at coordinates ``q`` (N, 3): body pairs, then wall contacts."""
        raise NotImplementedError

    def contact_law(
        self,
        geometry: ContactGeometry,
        q: NDArray,
        qdot: NDArray,
        history: ContactHistory,
        dt: float,
        *,
        friction: bool,
        rotation: bool,
    ) -> Evaluation:
        """Forces and torques of the contacts in ``geometry``; advances the springs by ``dt`` (s)."""
        raise NotImplementedError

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
        """Forces and torques at state ``(q, qdot)`` (N, 3): narrow phase, then contact law."""
        geometry = self.narrow_phase(q, candidates)
        return self.contact_law(geometry, q, qdot, history, dt, friction=friction, rotation=rotation)

    def kinetic_energies(self, mass: NDArray, inertia: NDArray, qdot: NDArray, members: NDArray):
        """Mean translational and rotational kinetic energy (J) per body of ``members``
        (`dempoly.state.mean_kinetic_energies`; the compiled engine runs the same source compiled)."""
        return mean_kinetic_energies(mass, inertia, qdot, members)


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
