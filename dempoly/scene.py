"""Scenes: the bodies, walls, gravity and contact parameters of a simulation (docs/design.md §1–2)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dempoly.checks import is_finite_number, is_number, is_whole_number
from dempoly.contact import ContactParams, characteristic_length, wall_characteristic_length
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
from dempoly.tether import DOFS, Tether
from dempoly.walls import WallMotion

__all__ = [
    "Scene",
    "BodyRecord",
    "collision_time",
    "suggest_dt",
    "stable_dt",
    "damping_ratio",
    "DT_SAFE_FRACTION",
    "DT_STABILITY_MARGIN",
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
# suggest_dt stays below this fraction of the damped contact's linear stability limit (`stable_dt`):
# a third leaves room for a contact up to 9 times stiffer than the bound of `collision_time` (a
# rounded polygon pressed deeper than 1 % of its radius; ω ∝ sqrt(k)). With γ_n = 1 a 12-gon's limit is
# 0.019 t_c, below t_c/50: a run at t_c/50 blows up (issue 11), one at a third of the limit does not.
DT_STABILITY_MARGIN = 1.0 / 3.0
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
        raw = np.asarray(value)
        # text ("1.0"), booleans and ragged nesting only look like numbers: refuse, do not convert
        v = np.array(raw, dtype=float).reshape(-1) if raw.dtype.kind in "iuf" else np.full(3, np.nan)
    except (TypeError, ValueError):
        v = np.full(3, np.nan)
    if v.shape != (2,) or not np.isfinite(v).all():
        raise InvalidParameterError(f"{name} must be two finite numbers (x, y), got {value!r}")
    return v


def _scalar(name: str, value: float, positive: bool = False) -> float:
    ok = is_finite_number(value)
    if not ok or (positive and value <= 0):
        need = "a positive finite number" if positive else "a finite number"
        raise InvalidParameterError(f"{name} must be {need}, got {value!r}")
    return float(value)


def _flag(name: str, value: object) -> bool:
    # bool("no") is True: a flag must be a real bool, or the intent is a guess
    if not isinstance(value, bool | np.bool_):
        raise InvalidParameterError(f"{name} must be True or False, got {value!r}")
    return bool(value)


# A coordinate's float64 resolution (its ulp) must be finer than this fraction of the body's radius;
# beyond, vertices R·v + x round to a few representable points and overlaps are lost (at x = 1e20 m
# two overlapping 1 mm bodies have no contact).
POSITION_RESOLUTION = 1e-6


class Scene:
    """Bodies, walls, gravity and contact parameters.

    Parameters
    ----------
    gravity : (2,) float
        Gravitational acceleration in m/s² (default (0, −9.81); y is up).
    params : ContactParams
        The contact law's parameters (default: the paper's, μ = 0).
    thickness : float
        Out-of-plane thickness in m: a body's mass is ρ·A·thickness (docs/design.md §1).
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
        # damped springs from bodies to fixed anchors (dempoly.tether), in the order they were added
        self.tethers: list[Tether] = []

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
        fixed = _flag("fixed", fixed)
        rotation = _flag("rotation", rotation)
        position = _vector("position", position)
        velocity = _vector("velocity", velocity)
        omega = _scalar("omega", omega)
        angle = _scalar("angle", angle)
        if fixed and (np.any(velocity != 0.0) or omega != 0.0):
            # a fixed body has infinite mass and never moves; a velocity would be ignored
            raise InvalidParameterError(
                f"a fixed body cannot move: velocity = {velocity.tolist()} m/s and omega = {omega} rad/s "
                "were given with fixed=True; leave them 0 or make the body movable (fixed=False)"
            )
        if not rotation and omega != 0.0:
            raise InvalidParameterError(
                f"omega = {omega} rad/s was given with rotation=False (the angle is locked); leave it 0"
            )
        radius = bounding_radius(body)
        far = float(np.max(np.abs(position)))
        if np.spacing(far) > POSITION_RESOLUTION * radius:
            limit = POSITION_RESOLUTION * radius / np.finfo(float).eps
            raise InvalidParameterError(
                f"position {position.tolist()} m is so far from the origin that float64 resolves it only "
                f"to {np.spacing(far):.3g} m, more than {POSITION_RESOLUTION:g} of the body's radius "
                f"({radius:.3g} m): its contacts would be lost. Move the scene towards the origin "
                f"(|x|, |y| below about {limit:.3g} m)"
            )
        area = polygon_area(body)
        mass, inertia = rho * area * self.thickness, rho * self.thickness * polygon_second_moment(body)
        if not fixed and not (np.finfo(float).tiny <= min(mass, inertia) and max(mass, inertia) < math.inf):
            # a mass that underflows (thickness = 1e-300 m) or overflows has no finite acceleration
            raise InvalidParameterError(
                f"the body's mass {mass:.3g} kg or moment of inertia {inertia:.3g} kg m² (density {rho:g} "
                f"kg/m³ × area {area:.3g} m² × thickness {self.thickness:g} m) is not a normal positive "
                "float64: choose a density and a thickness of physical size"
            )
        record = BodyRecord(
            vertices=body,
            mass=math.inf if fixed else mass,
            inertia=math.inf if fixed else inertia,
            area=area,
            radius=radius,
            fixed=fixed,
            rotation=rotation and not fixed,
            position=position,
            angle=angle,
            velocity=velocity,
            omega=omega,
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
        contacts use l = 4|r_i| (docs/design.md §4), so its size never matters.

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

    def add_tether(
        self,
        body: int,
        anchor: ArrayLike,
        k: float,
        c: float,
        dofs: tuple[str, ...] | list[str] = ("y",),
        *,
        angle: float | None = None,
    ) -> int:
        """Hold ``body`` to a fixed anchor by a damped linear spring; returns the tether's index.

        On each chosen degree of freedom d the body feels F_d = −k (q_d − a_d) − c q̇_d
        (`dempoly.tether`; docs/design.md §7): on x and y a force at its centre of mass, on "phi" a
        torque. The paper's spring-mounted base (§3.1) is ``dofs=("y",)``. Under gravity a body tethered
        on y rests at ``anchor[1] − m|g|/k``. Add tethers before making the `Simulation` (one added to
        ``sim.scene`` afterwards makes its next run raise SceneChangedError); they are saved with it.

        Parameters
        ----------
        body : int
            Index of a movable body (from `add_body`).
        anchor : (2,) float
            The anchor point (x, y) in m: where the spring is at rest.
        k : float
            Stiffness > 0: N/m on x and y; N·m/rad on "phi". Per the scene's ``thickness``, as Y is
            (docs/design.md §1).
        c : float
            Damping ≥ 0: N·s/m on x and y; N·m·s/rad on "phi". Critical damping of a lone body is
            2√(k m) (2√(k I) on "phi").
        dofs : sequence of {"x", "y", "phi"}
            The degrees of freedom the tether acts on. A tether acts on translations or on the angle,
            not both (k and c would need two units): add a second tether for the other.
        angle : float or None
            The anchor angle φ₀ in rad of a tether on "phi"; None: the body's angle now.

        Raises
        ------
        InvalidParameterError
            For a body that does not exist or is fixed, "phi" on a body whose rotation is locked, an
            unknown, repeated or mixed set of ``dofs``, or k, c, anchor or angle that are not finite
            numbers of the right sign.
        """
        n = len(self.bodies)
        if not is_whole_number(body) or not 0 <= body < n:
            raise InvalidParameterError(f"tether body must be a body index in [0, {n}), got {body!r}")
        body = int(body)
        record = self.bodies[body]
        if record.fixed:
            raise InvalidParameterError(
                f"body {body} is fixed: it never moves, so a tether would do nothing; add it with fixed=False"
            )
        if isinstance(dofs, str) or not isinstance(dofs, tuple | list):
            raise InvalidParameterError(f"tether dofs must be a tuple of names from {DOFS}, got {dofs!r}")
        unknown = [d for d in dofs if d not in DOFS]
        if unknown or not dofs or len(set(dofs)) != len(dofs):
            raise InvalidParameterError(
                f"tether dofs must be distinct names from {DOFS}, at least one, got {tuple(dofs)!r}"
            )
        if "phi" in dofs and len(dofs) > 1:
            raise InvalidParameterError(
                f"tether dofs {tuple(dofs)!r} mix the angle with a translation: k would be N/m for one and "
                "N·m/rad for the other. Add one tether on ('phi',) and one on the translations"
            )
        if "phi" in dofs and not record.rotation:
            raise InvalidParameterError(
                f"body {body} has rotation=False (its angle is locked): a tether on 'phi' would do nothing"
            )
        point = _vector("tether anchor", anchor)
        stiffness = _scalar("tether k", k, positive=True)
        damping = _scalar("tether c", c)
        if damping < 0:
            raise InvalidParameterError(f"tether c must be >= 0 (a damping), got {c!r}")
        phi = record.angle if angle is None else _scalar("tether angle", angle)
        ordered = tuple(d for d in DOFS if d in dofs)
        self.tethers.append(Tether(body, np.array([*point, phi]), stiffness, damping, ordered))
        return len(self.tethers) - 1

    def __len__(self) -> int:
        return len(self.bodies)

    def copy(self) -> Scene:
        """An independent copy: bodies, walls, their motions and gravity copied array by array (params is
        frozen).

        Gravity, params and thickness are checked again: they may have been replaced since `Scene`.
        """
        other = Scene(self.gravity, self.params, self.thickness)
        other.bodies = [
            replace(r, vertices=r.vertices.copy(), position=r.position.copy(), velocity=r.velocity.copy())
            for r in self.bodies
        ]
        other.walls = [w.copy() for w in self.walls]
        other.wall_motion = {
            w: WallMotion(m.velocity.copy(), m.omega, m.pivot.copy()) for w, m in self.wall_motion.items()
        }
        other.tethers = [replace(t, anchor=t.anchor.copy()) for t in self.tethers]
        return other

    def signature(self) -> tuple:
        """What `Simulation` compares to notice a change: counts, params, thickness, gravity, wall motions,
        tethers."""
        gravity = tuple(np.asarray(self.gravity).ravel().tolist())
        motions = tuple(
            (w, *np.asarray(m.velocity).tolist(), float(m.omega), *np.asarray(m.pivot).tolist())
            for w, m in sorted(self.wall_motion.items())
        )
        tethers = tuple((t.body, *t.anchor.tolist(), t.k, t.c, t.dofs) for t in self.tethers)
        return (len(self.bodies), len(self.walls), self.params, self.thickness, gravity, motions, tethers)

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
            tether_body=np.array([t.body for t in self.tethers], dtype=np.int64),
            tether_anchor=np.array([t.anchor for t in self.tethers], dtype=float).reshape(-1, 3),
            tether_k=np.array([t.k for t in self.tethers], dtype=float),
            tether_c=np.array([t.c for t in self.tethers], dtype=float),
            tether_dofs=np.array([t.mask for t in self.tethers], dtype=bool).reshape(-1, 3),
        )


def _inradius(body: NDArray) -> float:
    edges = np.roll(body, -1, axis=0) - body
    normal_dist = np.abs(body[:, 0] * edges[:, 1] - body[:, 1] * edges[:, 0]) / np.hypot(*edges.T)
    return float(normal_dist.min())


def collision_time(scene: Scene) -> float:
    """Undamped duration (s) of the stiffest, lightest flat contact the scene can have.

    A flat face of length s pressed by δ gives A ≈ s δ, so F = (Y s / l) δ is linear with
    k = Y s / l, and t_c = π sqrt(m_red / k) (docs/design.md §9). The bound takes the longest edge, the
    smallest characteristic length (two bodies of the smallest inradius) and the smallest reduced
    mass in the scene. Many-sided polygons behave round: their contact's chord, and so its
    stiffness, grows with depth, so s is at least the chord of the bounding circle at a depth of
    ROUNDED_DEPTH_FRACTION of its radius (0.28 R; a 12-gon's edge, 0.52 R, is longer). Deeper
    rounded contacts (fast impacts) are stiffer still; choose dt for the impact speed there.
    """
    movable = [r for r in scene.bodies if not r.fixed]
    if not movable:
        return math.inf
    s_max, l_min, m_red = _stiffest_contact(scene)
    k = scene.params.Y * s_max / l_min
    return math.pi * math.sqrt(m_red / k)


def _stiffest_contact(scene: Scene) -> tuple[float, float, float]:
    """(s_max, l_min, m_red) of `collision_time`'s bound: longest face (m), shortest length (m), kg."""
    s_max = max(float(np.max(np.hypot(*(np.roll(r.vertices, -1, 0) - r.vertices).T))) for r in scene.bodies)
    depth = ROUNDED_DEPTH_FRACTION
    s_max = max(s_max, max(2.0 * r.radius * math.sqrt(2.0 * depth - depth**2) for r in scene.bodies))
    r_in = min(_inradius(r.vertices) for r in scene.bodies)
    # the contact law's own lengths at the smallest lever arm: two such bodies, or one against a wall
    # (paper: 4 r_in either way; reduced: 2 r_in between bodies)
    l_min = min(characteristic_length(r_in, r_in, scene.params.reduced), wall_characteristic_length(r_in))
    movable = [r for r in scene.bodies if not r.fixed]
    m_min = min(r.mass for r in movable) if movable else math.inf
    # Against a fixed body or a wall the reduced mass is m itself; two free bodies give m/2.
    m_red = 0.5 * m_min if len(movable) > 1 else m_min
    return s_max, l_min, m_red


def damping_ratio(scene: Scene) -> float:
    """Damping ratio ζ = c / (2 sqrt(k m_red)) of the stiffest contact of `collision_time`.

    With c = γ_n sqrt(Y m_red) (paper §2.1) and k = Y s / l the mass cancels: ζ = (γ_n / 2) sqrt(l / s).
    A 12-gon's face contact has l/s ≈ 7.5, so ζ ≈ 1.37 γ_n: γ_n = 1 is overdamped.
    """
    s_max, l_min, _ = _stiffest_contact(scene)
    return 0.5 * scene.params.gamma_n * math.sqrt(l_min / s_max)


def stable_dt(scene: Scene, integrator: str | object = "gear6") -> float:
    """The largest time step (s) at which ``integrator`` is stable on the scene's stiffest damped contact.

    The linear damped contact m_red x'' = −k x − c x' (ω₀ = π / t_c, ζ = `damping_ratio`) is stable up
    to ω₀ dt = `dempoly.integrators.stable_step` (the spectral radius of the integrator's step matrix).
    Softer contacts have a larger ζ but a smaller ω₀ and the same damping rate c/m = 2ζω₀, and their
    limit in dt is longer (the limit approaches κ/(c/m) from below, κ ≈ 0.18 for Gear6): the stiffest
    contact sets the step. Returns ``inf`` when nothing moves.
    """
    from dempoly.integrators import stable_step

    t_c = collision_time(scene)
    if not math.isfinite(t_c):
        return math.inf
    return stable_step(integrator, damping_ratio(scene)) * t_c / math.pi


def suggest_dt(
    scene: Scene, fraction: float = DT_SUGGEST_FRACTION, integrator: str | object = "gear6"
) -> float:
    """A time step (s): ``fraction`` of the stiffest contact's collision time, within the damped limit.

    The smaller of ``fraction``·t_c (`collision_time`; accuracy: the restitution of a damped contact is
    resolved to ~1e-3 at t_c/50) and `DT_STABILITY_MARGIN`·`stable_dt` (stability of the damped
    contact for ``integrator``; Gear6 by default, the stricter of the built-in ones). For the paper's
    γ_n ≤ 0.1 the first is the smaller; a heavily damped scene (γ_n ≳ 0.3 for 12-gons) gets the second.

    Raises
    ------
    InvalidParameterError
        If the scene has no bodies, or none that moves (there is then no step to choose).
    """
    if not is_number(fraction) or not 0 < fraction <= DT_UNSTABLE_FRACTION:
        raise InvalidParameterError(
            f"fraction must be a number in (0, {DT_UNSTABLE_FRACTION:.3g}] of the collision time, "
            f"got {fraction!r}; the default is {DT_SUGGEST_FRACTION:g}"
        )
    if not scene.bodies:
        raise InvalidParameterError("the scene has no bodies: add some with Scene.add_body")
    if all(r.fixed for r in scene.bodies):
        raise InvalidParameterError(
            f"every body of the scene ({len(scene.bodies)}) is fixed: "
            "nothing moves, so there is no time step "
            "to suggest; add a body with fixed=False (or give Simulation any dt: no step changes anything)"
        )
    return min(fraction * collision_time(scene), DT_STABILITY_MARGIN * stable_dt(scene, integrator))
