"""Body constants, the dynamic state and the contact history (docs/design.md §8).

Constants (vertices, masses, flags) are kept apart from the small hot state that changes every
step (``q = (x, y, angle)`` and ``qdot`` per body), as in Box2D v3. The tangential springs are a
sorted table of open contacts keyed by ``(i, j)``, shared by every engine, so a run can be saved,
reloaded and continued with any engine.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "Model",
    "State",
    "ContactHistory",
    "pad_polygons",
    "contact_key",
    "contact_keys",
    "contact_pair",
    "world_point",
    "accelerations",
    "translational_energy",
    "rotational_energy",
    "mean_kinetic_energies",
]


def pad_polygons(polygons: list[NDArray]) -> tuple[NDArray, NDArray]:
    """Stack polygons of different vertex counts into ``(K, n_max, 2)``.

    Rows past a polygon's count repeat its last vertex, so padded edges have zero length (the
    convention of `dempoly.overlap.overlap_batch`).
    """
    counts = np.array([len(p) for p in polygons], dtype=np.int64)
    n_max = int(counts.max()) if len(polygons) else 3
    out = np.empty((len(polygons), n_max, 2))
    for k, p in enumerate(polygons):
        out[k, : len(p)] = p
        out[k, len(p) :] = p[-1]
    return out, counts


def contact_key(i, j):
    """The key i·2³² + (j mod 2³²) of contact (i, j) from int64 scalars or arrays; walls (j < 0) sort
    after the bodies of the same i."""
    return i * 4294967296 + j % 4294967296


def contact_keys(i: NDArray, j: NDArray) -> NDArray[np.int64]:
    """One int64 per contact (`contact_key`); walls (j < 0) sort after bodies of the same i."""
    return contact_key(np.asarray(i, dtype=np.int64), np.asarray(j, dtype=np.int64))


def contact_pair(keys: NDArray) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """The contacts (i, j) of `contact_keys` ``keys``: i from the high 32 bits, j (−1 − w for wall w)
    from the low 32 read as a signed number."""
    keys = np.asarray(keys, dtype=np.int64)
    low = keys & 4294967295
    return keys >> 32, np.where(low >= 2147483648, low - 4294967296, low)


def world_point(c, s, x, y, bx, by):
    """A body-frame point (bx, by) in the world: R(angle)·b + (x, y), with c, s = cos, sin of the angle.

    Scalars or arrays; numba's cos and sin call the same C library as numpy's, so every engine gets the
    same bits.
    """
    return c * bx - s * by + x, s * bx + c * by + y


def accelerations(fx, fy, torque, inv_mass, inv_inertia, gx, gy, has_gravity, rotation):
    """Newton's second law per body: (F/m + g, τ/I) in m/s² and rad/s² (scalars or arrays).

    ``inv_mass``, ``inv_inertia`` are 0 for what does not move; ``has_gravity`` and ``rotation`` skip
    what the scene does not use (the angular acceleration is then 0).
    """
    ax, ay = fx * inv_mass, fy * inv_mass
    if has_gravity:
        ax, ay = ax + gx, ay + gy
    return ax, ay, (torque * inv_inertia if rotation else 0.0)


def translational_energy(mass, vx, vy):
    """½ m |v|² in J (scalars or arrays)."""
    return 0.5 * mass * (vx * vx + vy * vy)


def rotational_energy(inertia, omega):
    """½ I ω² in J (scalars or arrays)."""
    return 0.5 * inertia * (omega * omega)


def mean_kinetic_energies(mass, inertia, qdot, members):
    """Mean translational and rotational kinetic energy (J) per body of ``members`` ((N,) bool).

    ``inertia`` (N,) is 0 where the angle does not turn. Summed body by body in index order, one loop
    that the compiled engine's run of steps compiles and Python runs as is, so that every engine measures
    the same bits (a relaxation stops on this measure, `dempoly.heaps.relaxation`).
    """
    trans = 0.0
    rot = 0.0
    count = 0
    for b in range(members.size):
        if members[b]:
            trans += translational_energy(mass[b], qdot[b, 0], qdot[b, 1])
            rot += rotational_energy(inertia[b], qdot[b, 2])
            count += 1
    count = max(count, 1)
    return trans / count, rot / count


@dataclass
class ContactHistory:
    """Tangential springs ξ (N) of the open contacts, sorted by `contact_keys` (walls: j = −1 − w)."""

    i: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    j: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    xi: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))

    @classmethod
    def from_arrays(cls, i, j, xi) -> ContactHistory:
        """Build a history from unsorted arrays."""
        i = np.asarray(i, dtype=np.int64)
        j = np.asarray(j, dtype=np.int64)
        order = np.argsort(contact_keys(i, j), kind="stable")
        return cls(i[order], j[order], np.asarray(xi, dtype=float)[order])

    def lookup(self, i: NDArray, j: NDArray) -> NDArray[np.float64]:
        """ξ of each contact ``(i[k], j[k])``, 0 for a contact that was not open."""
        keys = contact_keys(self.i, self.j)
        want = contact_keys(i, j)
        if keys.size == 0:
            return np.zeros(want.shape)
        pos = np.minimum(np.searchsorted(keys, want), keys.size - 1)
        return np.where(keys[pos] == want, self.xi[pos], 0.0)

    def as_dict(self) -> dict[tuple[int, int], float]:
        """``{(i, j): xi}``, the form the reference engine reads."""
        return {(int(a), int(b)): float(x) for a, b, x in zip(self.i, self.j, self.xi, strict=True)}

    def __len__(self) -> int:
        return int(self.i.size)


@dataclass
class Model:
    """Everything about a scene that does not change during a step.

    Attributes
    ----------
    vertices : (N, n_max, 2) body-frame vertices in m, padded (see `pad_polygons`).
    counts : (N,) vertex counts.
    mass : (N,) kg; ``inf`` for fixed bodies.
    inertia : (N,) moment of inertia about the centroid, kg m²; ``inf`` when fixed.
    area : (N,) polygon areas in m².
    radius : (N,) bounding radii about the centroid in m.
    fixed, rotation : (N,) bool flags.
    walls : (W, m_max, 2) world-frame wall vertices in m, padded; ``wall_counts`` (W,).
    gravity : (2,) m/s².
    wall_moves : (W,) bool: the kinematic walls (`dempoly.walls`); ``wall_frame`` (W, m_max, 2) their
        vertices relative to the pivot at t = 0 (m), ``wall_pivot`` (W, 2) the pivot at t = 0 (m),
        ``wall_velocity`` (W, 2) m/s, ``wall_omega`` (W,) rad/s; zeros for walls that stand still.
    tether_body : (T,) int64: the body each tether holds (`dempoly.tether`); ``tether_anchor`` (T, 3)
        the anchor (x, y in m; φ₀ in rad), ``tether_k`` (T,) N/m (N·m/rad on φ), ``tether_c`` (T,)
        N·s/m (N·m·s/rad on φ), ``tether_dofs`` (T, 3) bool: which of (x, y, φ) it acts on.
    """

    vertices: NDArray
    counts: NDArray
    mass: NDArray
    inertia: NDArray
    area: NDArray
    radius: NDArray
    fixed: NDArray
    rotation: NDArray
    walls: NDArray
    wall_counts: NDArray
    gravity: NDArray
    params: object  # ContactParams; typed loosely to keep this module free of the contact law
    wall_moves: NDArray | None = None
    wall_frame: NDArray | None = None
    wall_pivot: NDArray | None = None
    wall_velocity: NDArray | None = None
    wall_omega: NDArray | None = None
    tether_body: NDArray | None = None
    tether_anchor: NDArray | None = None
    tether_k: NDArray | None = None
    tether_c: NDArray | None = None
    tether_dofs: NDArray | None = None

    def __post_init__(self) -> None:
        if self.tether_body is None:  # a model built without tethers
            self.tether_body = np.zeros(0, dtype=np.int64)
            self.tether_anchor = np.zeros((0, 3))
            self.tether_k, self.tether_c = np.zeros(0), np.zeros(0)
            self.tether_dofs = np.zeros((0, 3), dtype=bool)
        w = self.n_walls
        if self.wall_moves is None:  # a model built without wall motion: every wall stands still
            self.wall_moves = np.zeros(w, dtype=bool)
            self.wall_frame = np.array(self.walls, dtype=float)
            self.wall_pivot, self.wall_velocity = np.zeros((w, 2)), np.zeros((w, 2))
            self.wall_omega = np.zeros(w)

    @property
    def moving_walls(self) -> bool:
        """True when some wall moves (the scene pays for wall motion only then)."""
        return bool(np.any(self.wall_moves))

    @property
    def tethers(self) -> tuple:
        """The tether arrays as `dempoly.tether.add_tethers` takes them: body, anchor, k, c, dofs."""
        return self.tether_body, self.tether_anchor, self.tether_k, self.tether_c, self.tether_dofs

    @property
    def n_bodies(self) -> int:
        return int(self.mass.size)

    @property
    def n_walls(self) -> int:
        return int(self.wall_counts.size)

    @property
    def inv_mass(self) -> NDArray:
        """1/m, 0 for fixed bodies."""
        return np.where(self.fixed, 0.0, 1.0 / self.mass)

    @property
    def inv_inertia(self) -> NDArray:
        """1/I, 0 for fixed or rotation-locked bodies."""
        return np.where(self.fixed | ~self.rotation, 0.0, 1.0 / self.inertia)

    def body_world_vertices(self, q: NDArray) -> NDArray:
        """World vertices (N, n_max, 2) of every body at generalized coordinates q (N, 3)."""
        c = np.cos(q[:, 2])[:, None]
        s = np.sin(q[:, 2])[:, None]
        out = np.empty_like(self.vertices)
        out[:, :, 0], out[:, :, 1] = world_point(
            c, s, q[:, 0:1], q[:, 1:2], self.vertices[:, :, 0], self.vertices[:, :, 1]
        )
        return out


@dataclass
class State:
    """The dynamic state: generalized coordinates and rates, integrator history, contact springs.

    ``q[:, 0:2]`` is the position (m), ``q[:, 2]`` the angle (rad); ``qdot`` their rates (m/s,
    rad/s). The named attributes are views into these arrays, so writing to them changes the state.
    """

    q: NDArray
    qdot: NDArray
    extra: dict[str, NDArray]
    history: ContactHistory
    time: float = 0.0
    step: int = 0

    @property
    def position(self) -> NDArray:
        """Centre-of-mass positions (N, 2) in m."""
        return self.q[:, 0:2]

    @property
    def angle(self) -> NDArray:
        """Angles (N,) in rad, counter-clockwise."""
        return self.q[:, 2]

    @property
    def velocity(self) -> NDArray:
        """Centre-of-mass velocities (N, 2) in m/s."""
        return self.qdot[:, 0:2]

    @property
    def omega(self) -> NDArray:
        """Angular velocities (N,) in rad/s, counter-clockwise."""
        return self.qdot[:, 2]
