"""The friction scenes built twice: in dempoly and in pymunk (Chipmunk2D), for `test_pymunk.py`.

pymunk is a rigid-body engine with an iterative impulse solver: no overlap stiffness, contacts
are kept apart by position correction within a slop. Its defaults are tuned for bodies tens of
units across moving for about a second, so each pymunk scene is a dynamically similar copy of
the dempoly scene, not the same numbers:

- lengths ×`LENGTH_SCALE` (the 1 mm bodies are 20 units across, the slop 0.1 unit is 0.5 % of
  that), times ×`TIME_SCALE`, hence g → g·LENGTH_SCALE/TIME_SCALE² (1962 units/s²);
- masses are the same (kg, ρ·A·thickness), moments of inertia ×LENGTH_SCALE² (pymunk computes
  them from the scaled polygon), friction coefficients the same.

Rigid-body motion under gravity and Coulomb friction depends only on the shape, μ, θ and the
time in units of T0 = sqrt(s/g), so every result is reported in units of s and T0 and is the
same for the copy. Friction and restitution are set per contact in a pre-solve callback (pymunk
would otherwise multiply the two shapes' values).
"""

from __future__ import annotations

import math

import numpy as np
import pymunk
from numpy.typing import NDArray

from dempoly import ContactParams, Scene

from .scenes_friction import AREA, RHO, TURNING, G, Trace, flat_polygon, inradius, size, time_unit

__all__ = [
    "LENGTH_SCALE",
    "TIME_SCALE",
    "PymunkScene",
    "column_layout",
    "dempoly_stack",
    "flat_restitution",
    "pile_extent",
    "pymunk_incline",
    "pymunk_stack",
    "pyramid_floor_friction",
    "pyramid_layout",
    "run_pymunk",
]

LENGTH_SCALE = 2.0e4  # pymunk units per m
TIME_SCALE = 10.0  # pymunk seconds per second
STEPS_PER_T0 = 200  # pymunk time steps per T0 (at 100 a column of hexagons jitters sideways by 1 %)
ITERATIONS = 30  # pymunk solver passes per step (default 10; stacks need more)


def flat_restitution(n: int, gamma_n: float) -> float:
    """Coefficient of restitution of a flat face-on collision in dempoly (tensile normal force).

    A face of length a pressed by δ: F_e = Y a δ / l with l = 4h (wall: 4|r|; two equal bodies:
    2(h + h)), so k = Y a / (4h), and F_v = γ_n sqrt(Y m_red) u_n. With m_red = m (wall) or m/2
    (two bodies) the damping ratio is the same, η/ω0 = γ_n sqrt(h/a), and e = exp(−π η/ω_d)
    (docs/design.md §9, damped linear contact). Square 0.80, hexagon 0.75, 12-gon 0.65 at γ_n = 0.1.
    """
    h, a = inradius(n), 2.0 * inradius(n) * math.tan(math.pi / n)
    zeta = gamma_n * math.sqrt(h / a)
    return math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta**2))


class PymunkScene:
    """A pymunk space that mirrors a dempoly scene given in SI units (see the module docstring)."""

    def __init__(self, gravity: tuple[float, float], mu: float, restitution: float) -> None:
        self.space = pymunk.Space()
        self.space.iterations = ITERATIONS
        self.space.gravity = tuple(g * LENGTH_SCALE / TIME_SCALE**2 for g in gravity)
        self.bodies: list[pymunk.Body] = []
        self.mu, self.restitution = mu, restitution
        self.seen_friction: set[float] = set()

        def coefficients(arbiter, _space, _data):
            arbiter.friction = mu
            arbiter.restitution = restitution

        def check(arbiter, _space, _data):
            self.seen_friction.add(arbiter.friction)

        self.space.on_collision(pre_solve=coefficients, post_solve=check)
        self.dt = time_unit() * TIME_SCALE / STEPS_PER_T0
        self.time = 0.0  # dempoly seconds

    def add_floor(self, x0: float, x1: float) -> None:
        """The wall y <= 0 for x in (x0, x1) m, as a static box."""
        L = LENGTH_SCALE
        box = [(x0 * L, -0.01 * L), (x1 * L, -0.01 * L), (x1 * L, 0.0), (x0 * L, 0.0)]
        self.space.add(pymunk.Poly(self.space.static_body, box))

    def add_body(self, vertices: NDArray, position: tuple[float, float], angle: float = 0.0) -> int:
        """A polygon (m, about its centroid) of mass ρ·A·1 m, at ``position`` (m), ``angle`` (rad)."""
        L = LENGTH_SCALE
        area = 0.5 * abs(
            np.sum(
                vertices[:, 0] * np.roll(vertices[:, 1], -1) - np.roll(vertices[:, 0], -1) * vertices[:, 1]
            )
        )
        mass = RHO * area * 1.0
        verts = [(float(x * L), float(y * L)) for x, y in vertices]
        body = pymunk.Body(mass, pymunk.moment_for_poly(mass, verts))
        body.position = (position[0] * L, position[1] * L)
        body.angle = angle
        self.space.add(body, pymunk.Poly(body, verts))
        self.bodies.append(body)
        return len(self.bodies) - 1

    def step(self) -> None:
        self.space.step(self.dt)
        self.time += self.dt / TIME_SCALE

    def positions(self) -> NDArray:
        """Centres (m) and angles (rad), (N, 3), in dempoly units."""
        return np.array(
            [[b.position.x / LENGTH_SCALE, b.position.y / LENGTH_SCALE, b.angle] for b in self.bodies]
        )

    def world_vertices(self) -> list[NDArray]:
        """Each body's world-frame polygon in m."""
        out = []
        for b in self.bodies:
            for shape in b.shapes:
                out.append(
                    np.array([tuple(b.local_to_world(v)) for v in shape.get_vertices()]) / LENGTH_SCALE
                )
        return out


def run_pymunk(
    scene: PymunkScene,
    until: float,
    body: int = 0,
    stop_angle: float | None = None,
    every: int = 2,
    follow_until: float | None = None,
) -> Trace:
    """Step to ``until`` (dempoly s), recording one body, with the rules of `scenes_friction.run_traced`."""
    trace = Trace()
    b = scene.bodies[body]
    angle0 = b.angle
    k = 0

    def record() -> None:
        trace.add(
            scene.time,
            b.position.x / LENGTH_SCALE,
            b.position.y / LENGTH_SCALE,
            b.angle,
            b.velocity.x * TIME_SCALE / LENGTH_SCALE,
        )

    record()
    end = until
    while scene.time < end - 0.5 * scene.dt / TIME_SCALE:
        scene.step()
        k += 1
        if k % every == 0:
            record()
            if stop_angle is not None and abs(b.angle - angle0) > stop_angle:
                break
        done = scene.time >= end - 0.5 * scene.dt / TIME_SCALE
        if done and follow_until is not None and end < follow_until:
            if np.max(np.abs(np.array(trace.angle) - angle0)) > TURNING:
                end = follow_until
    return trace


def pymunk_incline(n: int, mu: float, theta: float, gamma_n: float = 0.1) -> PymunkScene:
    """The pymunk copy of `scenes_friction.incline_scene`: the body touches the floor, at rest."""
    scene = PymunkScene((G * math.sin(theta), -G * math.cos(theta)), mu, flat_restitution(n, gamma_n))
    scene.add_floor(-0.01, 0.1)
    scene.add_body(flat_polygon(n), (0.0, inradius(n)))
    return scene


# -- stacks ------------------------------------------------------------------------------------------


def pyramid_layout(rows: int, n: int = 12) -> list[tuple[int, tuple[float, float]]]:
    """A triangle of n-gons on a hexagonal lattice, face to face (the paper's h1 geometry, §3.1).

    Row k (from 0 at the floor) has ``rows − k`` bodies spaced 2h apart (h the inradius), centred
    on x = 0, at height h + k·2h·sin 60°; n must be a multiple of 6 so that the faces at ±60°
    meet. Bodies touch (zero overlap).
    """
    h = inradius(n)
    out = []
    for k in range(rows):
        count = rows - k
        for c in range(count):
            out.append((n, ((c - (count - 1) / 2) * 2 * h, h + k * 2 * h * math.sin(math.pi / 3))))
    return out


def pyramid_floor_friction(rows: int) -> float:
    """Floor friction coefficient a rigid `pyramid_layout` needs when its body contacts are frictionless.

    Statics from the top row down: each body carries its weight W plus what rests on it and passes
    it on along the two ±60° contact normals to the bodies below (a frictionless contact pushes
    only along its normal; the side contacts in a row open, as the bodies above wedge them apart).
    Solving the 2×2 balance per body gives the forces on the bottom row; the outer bottom bodies
    need the largest ratio |horizontal| / vertical from the floor. Returns that ratio: with
    μ = 0 there is no equilibrium at all, with μ above it one exists (3 rows: tan 30°/2 = 0.289).
    """
    c, s = math.cos(math.pi / 3), math.sin(math.pi / 3)
    load: dict[tuple[int, int], tuple[float, float]] = {}  # (row, index) -> (H, V) from above, in W
    for k in range(rows - 1, 0, -1):
        for j in range(rows - k):
            h, v = load.get((k, j), (0.0, 0.0))
            # pushes n_l (c, s) from the lower-left and n_r (−c, s) from the lower-right support
            n_l, n_r = np.linalg.solve([[c, -c], [s, s]], [-h, v + 1.0])
            if min(n_l, n_r) < 0:
                raise ValueError(f"row {k}, body {j}: a contact would have to pull; the statics above fails")
            for jj, fx, fy in ((j, -n_l * c, -n_l * s), (j + 1, n_r * c, -n_r * s)):
                h0, v0 = load.get((k - 1, jj), (0.0, 0.0))
                load[(k - 1, jj)] = (h0 + fx, v0 - fy)
    bottom = [load.get((0, j), (0.0, 0.0)) for j in range(rows)]
    return float(max(abs(h) / (v + 1.0) for h, v in bottom))


def column_layout(count: int, n: int = 6) -> list[tuple[int, tuple[float, float]]]:
    """``count`` n-gons stacked face on face above x = 0, touching."""
    h = inradius(n)
    return [(n, (0.0, h + 2 * h * k)) for k in range(count)]


def dempoly_stack(layout, mu: float, Y: float, gamma_n: float = 0.1, floor: float = 0.05) -> Scene:
    """The layout in dempoly: paper parameters but Y, a floor wall y <= 0 for |x| < ``floor`` m."""
    scene = Scene(params=ContactParams(Y=Y, gamma_n=gamma_n, mu=mu, k_t=0.1))
    for n, pos in layout:
        scene.add_body(flat_polygon(n), pos, density=RHO)
    scene.add_wall([(-floor, -0.01), (floor, -0.01), (floor, 0.0), (-floor, 0.0)])
    return scene


def pymunk_stack(layout, mu: float, gamma_n: float = 0.1, floor: float = 0.05) -> PymunkScene:
    """The layout in pymunk, with dempoly's flat-contact restitution for the layout's polygon."""
    scene = PymunkScene((0.0, -G), mu, flat_restitution(layout[0][0], gamma_n))
    scene.add_floor(-floor, floor)
    for n, pos in layout:
        scene.add_body(flat_polygon(n), pos)
    return scene


def pile_extent(polygons: list[NDArray]) -> dict[str, float]:
    """Height (top vertex above y = 0) and width (x extent) of a pile, in units of s = sqrt(A)."""
    pts = np.concatenate(polygons)
    s = size(AREA)
    return {"height": float(pts[:, 1].max() / s), "width": float(np.ptp(pts[:, 0]) / s)}
