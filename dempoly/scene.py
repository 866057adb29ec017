"""Scenes: the bodies, walls, gravity and contact parameters of a simulation (DESIGN.md §1–2)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dempoly.contact import ContactParams
from dempoly.errors import InvalidParameterError
from dempoly.geometry import (
    bounding_radius,
    polygon_area,
    polygon_centroid,
    polygon_second_moment,
    to_body_frame,
    validate_polygon,
)
from dempoly.state import Model, pad_polygons
from dempoly.walls import WallMotion

__all__ = [
    "Scene",
    "BodyRecord",
    "collision_time",
    "suggest_dt",
    "DT_SAFE_FRACTION",
    "DT_SUGGEST_FRACTION",
    "DT_UNSTABLE_FRACTION",
]

# suggest_dt returns DT_SUGGEST_FRACTION of the stiffest pair's collision time t_c; a dt above
# DT_SAFE_FRACTION of it warns, and one above DT_UNSTABLE_FRACTION is refused unless
# dt_check="ignore". Measured (validation stiff.dt, integrator.*, restitution): at t_c/50 the
# restitution coefficient of a damped flat contact is resolved to ~1e-3 (the damping force jumps
# when a contact opens, a first-order error ~0.6·(c/m)·dt); Gear6's step matrix for a linear contact
# with γ_n = 0.1 has spectral radius > 1 above dt = 0.181 t_c, so a resting contact goes unstable.
DT_SUGGEST_FRACTION = 1.0 / 50.0
DT_SAFE_FRACTION = 1.0 / 15.0
DT_UNSTABLE_FRACTION = 1.0 / 6.0
# A rounded polygon's contact stiffens with depth (the chord of the overlap grows like sqrt(δ)): the
# stiffness bound uses at least the chord of the bounding circle cut 1 % of its radius deep.
ROUNDED_DEPTH_FRACTION = 0.01


@dataclass
class BodyRecord:
    """One body: body-frame polygon, its constants, and its initial state."""

    vertices: NDArray
    mass: float
    inertia: float
    area: float
    radius: float
    fixed: bool
    rotation: bool
    position: NDArray
    angle: float
    velocity: NDArray
    omega: float


def _vector(name: str, value: ArrayLike) -> NDArray:
    try:
        v = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        v = np.full(3, np.nan)
    if v.shape != (2,) or not np.isfinite(v).all():
        raise InvalidParameterError(f"{name} must be two finite numbers (x, y), got {value!r}")
    return v


def _scalar(name: str, value: float, positive: bool = False) -> float:
    ok = isinstance(value, int | float | np.floating | np.integer) and math.isfinite(value)
    if not ok or (positive and value <= 0):
        need = "a positive finite number" if positive else "a finite number"
        raise InvalidParameterError(f"{name} must be {need}, got {value!r}")
    return float(value)


class Scene:
    """Bodies, walls, gravity and contact parameters.

    Parameters
    ----------
    gravity : (2,) float
        Gravitational acceleration in m/s² (default (0, −9.81); y is up).
    params : ContactParams
        The contact law's parameters (default: the paper's, μ = 0).
    thickness : float
        Out-of-plane thickness in m: a body's mass is ρ·A·thickness (DESIGN.md §1).
    """

    def __init__(
        self,
        gravity: ArrayLike = (0.0, -9.81),
        params: ContactParams | None = None,
        thickness: float = 1.0,
    ) -> None:
        self.gravity = _vector("gravity", gravity)
        self.params = ContactParams() if params is None else params
        if not isinstance(self.params, ContactParams):
            raise InvalidParameterError(f"params must be a ContactParams, got {type(self.params).__name__}")
        self.thickness = _scalar("thickness", thickness, positive=True)
        self.bodies: list[BodyRecord] = []
        self.walls: list[NDArray] = []
        # the kinematic walls' motion by wall index (dempoly.walls); walls not in it stand still
        self.wall_motion: dict[int, WallMotion] = {}

    def add_body(
        self,
        vertices: ArrayLike,
        position: ArrayLike,
        angle: float = 0.0,
        velocity: ArrayLike = (0.0, 0.0),
        omega: float = 0.0,
        density: float = 5000.0,
        fixed: bool = False,
        rotation: bool = True,
    ) -> int:
        """Add a convex polygonal body and return its index in the state arrays.

        Parameters
        ----------
        vertices : (n, 2) array
            The polygon in m about any origin; the body's centre of mass is its centroid, which
            is placed at ``position`` (then rotated by ``angle`` about it).
        position : (2,) centroid in m.
        angle : float, rad, counter-clockwise.
        velocity : (2,) m/s; omega : rad/s.
        density : float
            kg/m³; mass = density·area·thickness, I = density·thickness·∫r² dA.
        fixed : bool
            Never moves (infinite mass; velocity is set to 0).
        rotation : bool
            False locks the angle (ω is set to 0).
        """
        body, _ = to_body_frame(vertices)
        rho = _scalar("density", density, positive=True)
        area = polygon_area(body)
        record = BodyRecord(
            vertices=body,
            mass=math.inf if fixed else rho * area * self.thickness,
            inertia=math.inf if fixed else rho * self.thickness * polygon_second_moment(body),
            area=area,
            radius=bounding_radius(body),
            fixed=bool(fixed),
            rotation=bool(rotation) and not fixed,
            position=_vector("position", position),
            angle=_scalar("angle", angle),
            velocity=np.zeros(2) if fixed else _vector("velocity", velocity),
            omega=0.0 if (fixed or not rotation) else _scalar("omega", omega),
        )
        self.bodies.append(record)
        return len(self.bodies) - 1

    def add_wall(
        self,
        vertices: ArrayLike,
        velocity: ArrayLike = (0.0, 0.0),
        omega: float = 0.0,
        pivot: ArrayLike | None = None,
    ) -> int:
        """Add a convex wall, in world coordinates (m) at t = 0; returns the wall index w.

        A wall is not a body (no state entry); in contact tables it appears as j = −1 − w. Its
        contacts use l = 4|r_i| (DESIGN.md §4), so its size never matters.

        Parameters
        ----------
        vertices : (m, 2) array
            The polygon in m, where it is at t = 0.
        velocity : (2,) float
            Prescribed velocity of the pivot in m/s (a kinematic wall, `dempoly.walls`).
        omega : float
            Prescribed rotation rate about the pivot in rad/s, counter-clockwise.
        pivot : (2,) float or None
            The point it turns about at t = 0 (m); None: the wall's centroid.

        A wall with zero velocity and ω stands still and costs nothing extra.
        """
        polygon = validate_polygon(vertices)
        v = _vector("wall velocity", velocity)
        w = _scalar("wall omega", omega)
        self.walls.append(polygon)
        index = len(self.walls) - 1
        if np.any(v != 0.0) or w != 0.0:
            centre = polygon_centroid(polygon) if pivot is None else _vector("wall pivot", pivot)
            self.wall_motion[index] = WallMotion(velocity=v, omega=w, pivot=centre)
        elif pivot is not None:
            _vector("wall pivot", pivot)
        return index

    def __len__(self) -> int:
        return len(self.bodies)

    def model(self) -> Model:
        """The constant arrays every engine reads."""
        b = self.bodies
        if not b:
            raise InvalidParameterError("the scene has no bodies: add some with Scene.add_body")
        vertices, counts = pad_polygons([r.vertices for r in b])
        if self.walls:
            walls, wall_counts = pad_polygons(self.walls)
        else:
            walls, wall_counts = np.zeros((0, 3, 2)), np.zeros(0, dtype=np.int64)
        n_walls = len(self.walls)
        moves = np.zeros(n_walls, dtype=bool)
        pivot, velocity, omega = np.zeros((n_walls, 2)), np.zeros((n_walls, 2)), np.zeros(n_walls)
        for w, motion in self.wall_motion.items():
            moves[w] = True
            pivot[w], velocity[w], omega[w] = motion.pivot, motion.velocity, motion.omega
        return Model(
            vertices=vertices,
            counts=counts,
            mass=np.array([r.mass for r in b]),
            inertia=np.array([r.inertia for r in b]),
            area=np.array([r.area for r in b]),
            radius=np.array([r.radius for r in b]),
            fixed=np.array([r.fixed for r in b]),
            rotation=np.array([r.rotation for r in b]),
            walls=walls,
            wall_counts=wall_counts,
            gravity=self.gravity.copy(),
            params=self.params,
            wall_moves=moves,
            wall_frame=walls - pivot[:, None, :],
            wall_pivot=pivot,
            wall_velocity=velocity,
            wall_omega=omega,
        )


def _inradius(body: NDArray) -> float:
    edges = np.roll(body, -1, axis=0) - body
    normal_dist = np.abs(body[:, 0] * edges[:, 1] - body[:, 1] * edges[:, 0]) / np.hypot(*edges.T)
    return float(normal_dist.min())


def collision_time(scene: Scene) -> float:
    """Undamped duration (s) of the stiffest, lightest flat contact the scene can have.

    A flat face of length s pressed by δ gives A ≈ s δ, so F = (Y s / l) δ is linear with
    k = Y s / l, and t_c = π sqrt(m_red / k) (ANALYTIC.md). The bound takes the longest edge, the
    smallest characteristic length (two bodies of the smallest inradius) and the smallest reduced
    mass in the scene. Many-sided polygons behave round: their contact's chord, and so its
    stiffness, grows with depth, so s is at least the chord of the bounding circle at a depth of
    ROUNDED_DEPTH_FRACTION of its radius (0.28 R; a 12-gon's edge, 0.52 R, is longer). Deeper
    rounded contacts (fast impacts) are stiffer still; choose dt for the impact speed there.
    """
    movable = [r for r in scene.bodies if not r.fixed]
    if not movable:
        return math.inf
    s_max = max(float(np.max(np.hypot(*(np.roll(r.vertices, -1, 0) - r.vertices).T))) for r in scene.bodies)
    depth = ROUNDED_DEPTH_FRACTION
    s_max = max(s_max, max(2.0 * r.radius * math.sqrt(2.0 * depth - depth**2) for r in scene.bodies))
    r_in = min(_inradius(r.vertices) for r in scene.bodies)
    # paper: 2(r + r) = 4 r_in for two bodies and 4 r_in for a wall; reduced: 4 r² / 2r = 2 r_in.
    l_min = (2.0 if scene.params.reduced else 4.0) * r_in
    m_min = min(r.mass for r in movable)
    # Against a fixed body or a wall the reduced mass is m itself; two free bodies give m/2.
    m_red = 0.5 * m_min if len(movable) > 1 else m_min
    k = scene.params.Y * s_max / l_min
    return math.pi * math.sqrt(m_red / k)


def suggest_dt(scene: Scene, fraction: float = DT_SUGGEST_FRACTION) -> float:
    """A time step (s): ``fraction`` of the stiffest contact's collision time (`collision_time`)."""
    return fraction * collision_time(scene)
