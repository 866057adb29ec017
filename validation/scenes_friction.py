"""Scenes and rigid-body theory for the friction cases (`test_friction.py`, `test_pymunk.py`).

An incline is a horizontal floor wall under gravity tilted by θ, g = g·(sin θ, −cos θ): the same
physics as a floor tilted by θ under vertical gravity (a rotation of the whole problem), but the
contact normal stays exactly vertical and the body moves along x, so nothing needs projecting.
Downhill is +x; a body that tips turns clockwise (its angle decreases).

Every polygon here is regular, has area `AREA` (1 mm², a 1 mm square) and rests on a face: the
paper's particle size (§3) and density, 1 m thick (docs/design.md §1), so every body weighs 5 mg.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from dempoly import ContactParams, Scene, Simulation, regular_polygon

__all__ = [
    "AREA",
    "G",
    "RHO",
    "TURNING",
    "Trace",
    "circumradius",
    "classify_incline",
    "face_equilibrium",
    "face_fold",
    "face_length",
    "flat_polygon",
    "incline_regime",
    "incline_scene",
    "incline_simulation",
    "inradius",
    "rest_depth",
    "run_traced",
    "size",
    "slide_acceleration",
    "time_unit",
    "tip_time",
]

G = 9.81  # m/s²
RHO = 5000.0  # kg/m³, the paper's density
AREA = 1e-6  # m²: every polygon has the area of a 1 mm square


def circumradius(n: int, area: float = AREA) -> float:
    """Circumradius R (m) of the regular n-gon of the given area: A = (n/2) R² sin(2π/n)."""
    return math.sqrt(2.0 * area / (n * math.sin(2.0 * math.pi / n)))


def inradius(n: int, area: float = AREA) -> float:
    """Inradius h = R cos(π/n) (m): the height of the centre above the face it rests on."""
    return circumradius(n, area) * math.cos(math.pi / n)


def face_length(n: int, area: float = AREA) -> float:
    """Face length a = 2 R sin(π/n) (m)."""
    return 2.0 * circumradius(n, area) * math.sin(math.pi / n)


def size(area: float = AREA) -> float:
    """The length scale s = sqrt(A) (m) in which displacements, heights and widths are reported."""
    return math.sqrt(area)


def time_unit(area: float = AREA, g: float = G) -> float:
    """T0 = sqrt(s/g) (s), the time scale of rigid-body motion under gravity (tipping, sliding)."""
    return math.sqrt(size(area) / g)


def flat_polygon(n: int, area: float = AREA) -> NDArray[np.float64]:
    """Regular n-gon about its centre with one face at the bottom (outward normal −y), CCW, in m."""
    return regular_polygon(n, circumradius(n, area), -math.pi / 2 + math.pi / n)


def rest_depth(n: int, weight: float, Y: float, area: float = AREA) -> float:
    """Static overlap δ (m) of an n-gon lying on a face on a wall and pressed by ``weight`` (N).

    The overlap is an a×δ strip whose centroid lies h − δ/2 below the body's centre, so with the
    wall's characteristic length l = 4|r| (docs/design.md §4) F_e = Y a δ / (4 (h − δ/2)); setting
    F_e = weight gives δ = 4 W h / (Y a + 2 W).
    """
    a, h = face_length(n, area), inradius(n, area)
    return 4.0 * weight * h / (Y * a + 2.0 * weight)


def incline_scene(
    n: int,
    mu: float,
    theta: float,
    Y: float = 1e7,
    *,
    rotation: bool = True,
    velocity: tuple[float, float] = (0.0, 0.0),
    gamma_n: float = 0.1,
    k_t: float = 0.1,
    area: float = AREA,
    floor: tuple[float, float] = (-0.01, 0.1),
) -> Scene:
    """One n-gon resting on a face on a floor, under gravity tilted by θ (rad) towards +x.

    The body starts at its static overlap under the normal load m g cos θ (`rest_depth`), at rest
    (or with ``velocity``), with its centre at x = 0. The floor is the wall y <= 0 for x in
    ``floor`` (m); it must be longer than the distance slid.
    """
    params = ContactParams(Y=Y, gamma_n=gamma_n, mu=mu, k_t=k_t)
    scene = Scene(gravity=(G * math.sin(theta), -G * math.cos(theta)), params=params)
    weight = RHO * area * scene.thickness * G * math.cos(theta)
    y0 = inradius(n, area) - rest_depth(n, weight, Y, area)
    scene.add_body(flat_polygon(n, area), (0.0, y0), velocity=velocity, rotation=rotation, density=RHO)
    x0, x1 = floor
    scene.add_wall([(x0, -0.01), (x1, -0.01), (x1, 0.0), (x0, 0.0)])
    return scene


def incline_simulation(scene: Scene, preload: float | None = None, engine: str = "reference") -> Simulation:
    """A Simulation of ``scene`` at ``suggest_dt``; ``preload`` (N) pre-stresses body 0's floor spring.

    A rigid body released on an incline gets its static friction at once. The model's Cundall-Strack
    spring starts at ξ = 0 and, having no damping, overshoots to twice the static load before it
    settles (see friction.stick); ``preload`` = m g sin θ starts it where a rigid body's friction
    would be, with ξ > 0 pushing the body uphill (−x): on the floor the tangent is t = (1, 0) and
    the body gets −ξ t (docs/design.md §4). The reference engine is the fastest for one body.
    """
    from dempoly import suggest_dt
    from dempoly.state import ContactHistory

    sim = Simulation(scene, suggest_dt(scene), engine=engine)
    if preload is not None:
        sim.state.history = ContactHistory.from_arrays([0], [-1], [preload])
    return sim


def face_equilibrium(n: int, theta: float, Y: float, area: float = AREA) -> tuple[float, float] | None:
    """Static equilibrium (y, φ) of an n-gon on a face of a floor under gravity tilted by θ (rad).

    Written out from the model's law with shapely's polygon clipping, not with dempoly: the
    overlap O = body ∩ {y <= 0} gives F_n = Y·area(O)/(4|r|), r = centroid(O) − C (wall contact,
    docs/design.md §4); the normal is vertical, so the spring carries m g sin θ and the equilibrium
    needs F_n = m g cos θ and zero torque about C, r × (−m g sin θ, m g cos θ) = 0. Found by
    continuation in θ from the upright rest state in steps of 0.1°; returns the centre's height
    y (m) and the angle φ (rad, negative = leaning downhill), or None past the fold where the
    equilibrium on the face ceases to exist (see `face_fold`).
    """
    steps = max(1, math.ceil(math.degrees(theta) / 0.1))
    state = None
    for k in range(1, steps + 1):
        state = _equilibrium_step(n, theta * k / steps, Y, area, state)
        if state is None:
            return None
    return state


@functools.cache
def face_fold(
    n: int, Y: float, area: float = AREA, step_deg: float = 0.5, resolution_deg: float = 0.02
) -> float:
    """The largest tilt θ (rad) at which `face_equilibrium` exists: the model's static tipping angle.

    For rigid bodies it is π/n; the overlap model's vertex is soft (the contact shrinks to a small
    triangle near the downhill vertex whose centroid lies inside the face), so the fold comes
    earlier, by an angle that falls like Y^(−1/3). Continuation in steps of ``step_deg``, then
    bisection to ``resolution_deg``; near the fold Newton's basin shrinks, so the result can be
    low by about the resolution.
    """
    state, theta = None, 0.0
    step = math.radians(step_deg)
    while True:
        nxt = _equilibrium_step(n, theta + step, Y, area, state)
        if nxt is None:
            break
        state, theta = nxt, theta + step
    lo, hi = theta, theta + step
    while hi - lo > math.radians(resolution_deg):
        mid = 0.5 * (lo + hi)
        nxt = _equilibrium_step(n, mid, Y, area, state)
        if nxt is None:
            hi = mid
        else:
            lo, state = mid, nxt
    return lo


def _equilibrium_step(n, theta, Y, area, start):
    from scipy.optimize import root
    from shapely.geometry import Polygon, box

    body = flat_polygon(n, area)
    s = size(area)
    weight = RHO * area * G
    if start is None:
        start = (inradius(n, area) - rest_depth(n, weight, Y, area), 0.0)
    floor = box(-10 * s, -10 * s, 10 * s, 0.0)

    def residual(p):
        y, phi = p[0] * s, p[1]
        c, sn = math.cos(phi), math.sin(phi)
        world = body @ np.array([[c, sn], [-sn, c]]) + (0.0, y)
        o = Polygon(world).intersection(floor)
        if o.area <= 0:
            return [-1.0, 0.0]
        r = np.array(o.centroid.coords[0]) - (0.0, y)
        f_n = Y * o.area / (4.0 * math.hypot(*r))
        return [f_n / (weight * math.cos(theta)) - 1.0, (r[0] * math.cos(theta) + r[1] * math.sin(theta)) / s]

    sol = root(residual, [start[0] / s, start[1]], method="hybr", options={"xtol": 1e-13})
    # past the fold the solver either fails or jumps to the far (unstable or lifted) branch
    if not sol.success or np.max(np.abs(sol.fun)) > 1e-9 or abs(sol.x[1] - start[1]) > 0.05:
        return None
    return float(sol.x[0] * s), float(sol.x[1])


@dataclass
class Trace:
    """Time series (s, m, rad) of one body: t, x, y, angle, vx (every ``every`` steps)."""

    t: list[float] = field(default_factory=list)
    x: list[float] = field(default_factory=list)
    y: list[float] = field(default_factory=list)
    angle: list[float] = field(default_factory=list)
    vx: list[float] = field(default_factory=list)

    def add(self, t: float, x: float, y: float, angle: float, vx: float) -> None:
        for name, value in zip(("t", "x", "y", "angle", "vx"), (t, x, y, angle, vx), strict=True):
            getattr(self, name).append(float(value))

    def arrays(self) -> dict[str, NDArray]:
        return {k: np.array(v) for k, v in self.__dict__.items()}


TURNING = 0.1  # rad: several times the largest elastic lean in these runs (0.03 rad, hexagon at Y = 1e5)


def run_traced(
    sim: Simulation,
    until: float,
    every: int = 10,
    body: int = 0,
    stop_angle: float | None = None,
    follow_until: float | None = None,
) -> Trace:
    """Run ``sim`` to ``until`` (s), recording body ``body``; stop early once |Δangle| > stop_angle.

    With ``follow_until``, a body that has turned by more than `TURNING` but not yet by
    ``stop_angle`` at ``until`` is followed on to ``follow_until``: a slow tip is not cut short,
    and the rule looks only at the run, not at what theory expects.
    """
    trace = Trace()
    angle0 = float(sim.state.angle[body])

    def record(s: Simulation) -> None:
        trace.add(s.time, *s.state.position[body], s.state.angle[body], s.state.velocity[body, 0])

    def turn() -> float:
        return float(np.max(np.abs(np.array(trace.angle) - angle0)))

    record(sim)
    chunk = 50 * every
    end = until
    while sim.time < end - 0.5 * sim.dt:
        sim.run(steps=min(chunk, math.ceil((end - sim.time) / sim.dt - 1e-9)), observers=[(record, every)])
        if stop_angle is not None and turn() > stop_angle:
            break
        if (
            follow_until is not None
            and sim.time >= end - 0.5 * sim.dt
            and end < follow_until
            and turn() > TURNING
        ):
            end = follow_until
    return trace


# -- rigid-body theory (docs/design.md §9, "Incline") ------------------------------------------------------


def slide_acceleration(mu: float, theta: float, g: float = G) -> float:
    """Acceleration (m/s²) of a block sliding down an incline: a = g (sin θ − μ cos θ)."""
    return g * (math.sin(theta) - mu * math.cos(theta))


def incline_regime(n: int, mu: float, theta: float, tip_angle: float | None = None) -> str:
    """What a rigid regular n-gon, released at rest on a face of an incline θ (rad), does.

    - at rest it can only stay if friction holds it (tan θ <= μ) and its centre of mass is
      above the face (θ <= π/n); if it is held but θ > π/n it turns over its downhill vertex;
    - if it slides (tan θ > μ), the normal force must act μ·h downhill of the centre to balance
      the torque of the friction force μN applied a height h below it; the face only reaches
      a/2 = h tan(π/n), so a sliding n-gon tips too iff μ > tan(π/n) (then θ > π/n as well).

    ``tip_angle`` replaces π/n in both conditions (the overlap model's θ_c, see `face_fold`: the
    torque balance of a sliding body is the static one with tan θ replaced by μ, so its sliding
    tip sets in at μ = tan θ_c). Returns ``"stick"``, ``"slide"`` or ``"tip"``.
    """
    edge = math.pi / n if tip_angle is None else tip_angle
    if math.tan(theta) <= mu:
        return "tip" if theta > edge else "stick"
    return "tip" if mu > math.tan(edge) else "slide"


def tip_time(n: int, theta: float, turn: float | None = None, g: float = G, area: float = AREA) -> float:
    """Time (s) for a rigid n-gon released at rest to turn by ``turn`` (rad) over its downhill vertex.

    The body pivots about the vertex without slipping: I_p φ'' = m g R sin(θ − π/n + φ), with
    I_p = I_c + m R² the moment of inertia about the vertex and φ the angle turned; it lands when
    φ = 2π/n (the default ``turn``). Solved with solve_ivp (rtol 1e-10). Only meaningful for θ > π/n.
    """
    R = circumradius(n, area)
    # I_c / m of a regular n-gon: (R²/6)(1 + 2 cos²(π/n)) (polygon second moment, per unit mass)
    ic = R**2 / 6.0 * (1.0 + 2.0 * math.cos(math.pi / n) ** 2)
    rate = g * R / (ic + R**2)
    offset = theta - math.pi / n
    target = 2.0 * math.pi / n if turn is None else turn

    def rhs(_t, y):
        return [y[1], rate * math.sin(offset + y[0])]

    def landed(_t, y):
        return y[0] - target

    landed.terminal = True
    sol = solve_ivp(rhs, (0.0, 1e3 * math.sqrt(R / g)), [0.0, 0.0], events=landed, rtol=1e-10, atol=1e-14)
    return float(sol.t_events[0][0])


def classify_incline(trace: dict[str, NDArray], n: int, length: float, slide_bound: float) -> dict:
    """Stick / slide / tip from a trace (t, x, angle) of a body released on a face.

    ``tip``: the body turned by more than π/n, past the balance point of any face, so it cannot
    settle back on the face it started on (one that sticks or slides only leans elastically, by
    1e-3 to 3e-2 rad in these runs).
    Otherwise ``slide`` if its centre moved by more than ``slide_bound`` (m), else ``stick``.
    Returns the label with the displacement (in units of ``length``) and the largest turn (rad).
    """
    turn = float(np.max(np.abs(trace["angle"] - trace["angle"][0])))
    shift = float(np.max(np.abs(trace["x"] - trace["x"][0])))
    if turn > math.pi / n:
        label = "tip"
    elif shift > slide_bound:
        label = "slide"
    else:
        label = "stick"
    tipped = np.flatnonzero(np.abs(trace["angle"] - trace["angle"][0]) > math.pi / n)
    return {
        "label": label,
        "displacement": shift / length,
        "max_turn_rad": turn,
        "t_tip": float(trace["t"][tipped[0]]) if tipped.size else None,
    }
