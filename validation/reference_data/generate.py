"""Reference data for other DEM codes: overlaps, two-body forces, collision times and restitution.

Writes three JSON files next to this module (``python validation/reference_data/generate.py``):

- ``overlaps.json``: canonical convex polygon pairs with the overlap area (m²), force point (m) and
  normal of docs/design.md §3, from exact rational arithmetic on the float vertices
  (`dempoly.testing.exact.exact_overlap`), each number rounded once;
- ``forces.json``: two bodies (or a body and a wall) in given states, with the force on j (N), the
  normal force F_n and tangential force ξ (N), and the torques on i and j (N m): the contact law of
  docs/design.md §4 (Matuttis & Luding §2.1–2.2) written out here in closed form, on the exact overlap;
- ``collisions.json``: the contact duration t_c (s) and restitution e of head-on impacts on walls, on a
  fixed body and between two bodies at given speeds, from the model's one-dimensional contact ODE from
  δ = 0 with the damping on from the first instant (scipy DOP853 at rtol 1e-13, checked against Radau and
  LSODA at two tolerances, and against the linear law's v → 0 limit), and as dempoly's reference engine
  measures them at a stated dt (Gear6 and velocity Verlet, t_c/50).

Regenerate everything (offline, a few minutes) with
``python validation/reference_data/generate.py && python validation/reference_data/conformance.py``.

Every value carries its unit, a tolerance (how close an independent, correct implementation must
come) and how it was produced. Nothing here calls dempoly's geometry or contact law; dempoly appears
only as the "reference engine at a stated dt" of the collision file, and in the test that checks it.
`validation/test_reference_data.py` regenerates everything and compares within those tolerances.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from dempoly.testing.exact import exact_area_centroid, exact_overlap

__all__ = ["HERE", "FILES", "overlap_cases", "force_cases", "collision_cases", "generate", "write"]

HERE = Path(__file__).resolve().parent
FILES = ("overlaps", "forces", "collisions")

EXACT = "exact rational arithmetic on the float vertices (dempoly/testing/exact.py), rounded once"
CLOSED_FORM = (
    "closed-form contact law of docs/design.md §4 evaluated on the exact overlap, in double precision"
)
ODE = (
    "contact ODE of the model's law (docs/design.md §4) from δ = 0 with the damping on from the first "
    "instant, scipy solve_ivp DOP853 at rtol 1e-13, the exit (δ = 0) as an event"
)
# Tolerances for other codes: the overlaps are well conditioned (no slivers, no near-coincident edges),
# so a double-precision clipper reaches ~1e-14; 1e-12 leaves room for a different summation order.
AREA_RTOL = 1e-12
POINT_ATOL_PER_SIZE = 1e-12
NORMAL_ATOL = 1e-12
# Coordinates of size X are rounded to X·ε: a clipper in world coordinates makes a few such roundings
# per crossing point; the geometry's tolerances are at least WORLD_ROUNDINGS of them, scaled by what
# the quantity's error is made of (the chord for the normal, the perimeter for the area).
WORLD_ROUNDINGS = 4.0
EPS = float(np.finfo(float).eps)
# Forces: the area's 1e-12 plus the law's few roundings; torques relative to |F|·size.
FORCE_RTOL = 1e-10
# The ODE is integrated to rtol 1e-12; the event location and the integration error stay below 1e-10.
ODE_RTOL = 1e-9


def _value(value, unit: str, tolerance: dict, method: str):
    return {"value": value, "unit": unit, "tolerance": tolerance, "method": method}


def _rotate(v: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return v @ np.array([[c, -s], [s, c]]).T


def _regular(n: int, radius: float, angle: float = 0.0) -> np.ndarray:
    phi = angle + 2.0 * np.pi * np.arange(n) / n
    return radius * np.column_stack((np.cos(phi), np.sin(phi)))


def _box(x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)


# ---------------------------------------------------------------------------------------------------------
# Overlaps
# ---------------------------------------------------------------------------------------------------------


def _pairs() -> list[tuple[str, str, np.ndarray, np.ndarray]]:
    mm = 1e-3
    r = 0.5 * mm
    inradius = r * math.cos(math.pi / 12)
    delta = 1e-5
    diamond = np.array([[0.0, -delta], [r, r - delta], [0.0, 2 * r - delta], [-r, r - delta]])
    rng = np.random.default_rng(20240603)
    hull_a = _regular(7, 0.6 * mm, 0.3) * [1.0, 0.7]
    hull_b = _rotate(_regular(5, 0.5 * mm, 0.1) * [1.3, 0.8], 0.9) + [0.55 * mm, 0.35 * mm]
    return [
        (
            "squares",
            "axis-aligned 1 mm squares; Q reaches 0.25 mm into P's right face",
            _box(0.0, 0.0, mm, mm),
            _box(0.75 * mm, 0.25 * mm, 2 * mm, 0.75 * mm),
        ),
        (
            "corner",
            "a 1 mm square at 45° (a diamond) pressed 10 µm corner first into a flat face: A = δ²",
            diamond,
            _box(-2 * mm, -mm, 2 * mm, 0.0),
        ),
        (
            "12-gons face to face",
            "two 1 mm 12-gons (a face each on the line of centres) 1 µm apart from touching",
            _regular(12, r, math.pi / 12),
            _regular(12, r, math.pi / 12) + [2 * inradius - 1e-6, 0.0],
        ),
        (
            "12-gons vertex to face",
            "a 1 mm 12-gon pressed vertex first 5 µm into another's face, turned",
            _rotate(_regular(12, r), 0.2) + [0.3, 0.2],
            _rotate(_regular(12, r, math.pi / 12) + [r + inradius - 5e-6, 0.0], 0.2) + [0.3, 0.2],
        ),
        (
            "hexagon and triangle",
            "a generic crossing: a hexagon and a triangle, both turned",
            _regular(6, mm, 0.1) + [0.01, -0.02],
            _regular(3, 0.8 * mm, 0.7) + [0.01 + 1.2 * mm, -0.02 + 0.3 * mm],
        ),
        ("squashed heptagon and pentagon", "two generic convex polygons in general position", hull_a, hull_b),
        (
            "contained",
            "a hexagon inside a rectangle (no crossings: the normal is the direction between the centroids)",
            _box(0.0, 0.0, 4 * mm, 2 * mm),
            _regular(6, 0.5 * mm, 0.2) + [3 * mm, 1.2 * mm],
        ),
        (
            "12-gon on a wall corner",
            "a 12-gon over the corner of a wall box",
            _regular(12, r, 0.05) + [2 * mm - 0.2 * mm, 0.3 * mm],
            _box(-2 * mm, -mm, 2 * mm, 0.0),
        ),
        (
            "shared edge",
            "two squares sharing the bottom and top lines: overlap counted once",
            _box(0.0, 0.0, mm, mm),
            _box(0.5 * mm, 0.0, 1.5 * mm, mm),
        ),
        (
            "touching",
            "two squares face to face, touching exactly: no contact (area 0)",
            _box(0.0, 0.0, mm, mm),
            _box(0.0, mm, mm, 2 * mm),
        ),
        (
            "random",
            "two convex hulls of random points (seed 20240603)",
            *(_hull(rng, [0.0, 0.0]), _hull(rng, [0.4 * mm, 0.2 * mm])),
        ),
    ]


def _hull(rng, centre) -> np.ndarray:
    from scipy.spatial import ConvexHull

    points = rng.normal(size=(12, 2)) * 0.4e-3
    return points[ConvexHull(points).vertices] + centre


def overlap_cases() -> list[dict]:
    """The canonical pairs with their exact overlap (see the module docstring)."""
    out = []
    for name, description, P, Q in _pairs():
        ex = exact_overlap(P, Q)
        size = float(np.max(np.ptp(np.concatenate([P, Q]), axis=0)))
        case = {"name": name, "description": description, "P": P.tolist(), "Q": Q.tolist(), "size_m": size}
        if ex is None:
            case["contact"] = False
            case["area"] = _value(0.0, "m^2", {"absolute": 0.0}, EXACT + "; touching is no contact")
            out.append(case)
            continue
        chord = float(np.hypot(*ex.chord))
        if chord > 0.0:
            normal = [ex.chord[1] / chord, -ex.chord[0] / chord]
            rule = "perpendicular to the exact chord (sum of P's outline inside Q), out of P"
        else:
            gap = exact_area_centroid(Q)[1] - exact_area_centroid(P)[1]
            normal = (gap / float(np.hypot(*gap))).tolist()
            rule = "no chord (containment): from P's centroid to Q's"
        # Far from the origin, world coordinates X carry X·ε each: the crossing points move by that, the
        # normal by X·ε/chord, the area by X·ε·perimeter (WORLD_ROUNDINGS of them, at least the bounds
        # above).
        X = float(np.max(np.abs(np.concatenate([P, Q]))))
        world = WORLD_ROUNDINGS * X * EPS
        case.update(
            contact=True,
            area=_value(ex.area, "m^2", {"relative": max(AREA_RTOL, world * ex.perimeter / ex.area)}, EXACT),
            force_point=_value(
                ex.centroid.tolist(), "m", {"absolute": max(POINT_ATOL_PER_SIZE * size, world)}, EXACT
            ),
            normal=_value(
                normal,
                "1",
                {"absolute": max(NORMAL_ATOL, world / chord if chord > 0 else 0.0)},
                EXACT + "; " + rule,
            ),
        )
        out.append(case)
    return out


# ---------------------------------------------------------------------------------------------------------
# Two-body forces
# ---------------------------------------------------------------------------------------------------------


def _states() -> list[dict]:
    """Canonical two-body states; bodies are (n, 2) vertices about their centroid, placed and turned."""
    r = 0.5e-3
    inradius = r * math.cos(math.pi / 12)
    twelve = _regular(12, r, math.pi / 12)
    square = _box(-0.5e-3, -0.5e-3, 0.5e-3, 0.5e-3)
    paper = {"Y": 1e7, "gamma_n": 0.1, "mu": 0.0, "k_t": 0.1, "length": "paper", "tensile": True}
    return [
        {
            "name": "12-gons face to face, approaching",
            "params": paper,
            "dt": 2e-6,
            "bodies": [
                (twelve, [0.0, 0.0], 0.0, [0.05, 0.0], 0.0),
                (twelve, [2 * inradius - 2e-6, 0.0], 0.0, [-0.05, 0.0], 0.0),
            ],
        },
        {
            "name": "12-gons, separating, tensile off",
            "params": {**paper, "tensile": False},
            "dt": 2e-6,
            "bodies": [
                (twelve, [0.0, 0.0], 0.0, [-0.2, 0.0], 0.0),
                (twelve, [2 * inradius - 2e-6, 0.0], 0.0, [0.2, 0.0], 0.0),
            ],
        },
        {
            "name": "12-gons, oblique, spinning, friction below the cap",
            "params": {**paper, "mu": 0.5},
            "dt": 2e-6,
            "bodies": [
                (twelve, [0.0, 0.0], 0.1, [0.02, 0.01], 3.0),
                (twelve, [1.9 * inradius, 0.3 * inradius], 0.4, [-0.01, 0.0], -2.0),
            ],
        },
        {
            "name": "12-gons, sliding: friction on the Coulomb cap",
            "params": {**paper, "mu": 0.3},
            "dt": 2e-6,
            "bodies": [
                (twelve, [0.0, 0.0], 0.0, [0.0, 0.5], 0.0),
                (twelve, [2 * inradius - 3e-6, 0.0], 0.0, [0.0, -0.5], 0.0),
            ],
        },
        {
            "name": "12-gons, reduced characteristic length",
            "params": {**paper, "length": "reduced"},
            "dt": 2e-6,
            "bodies": [
                (twelve, [0.0, 0.0], 0.0, [0.05, 0.0], 0.0),
                (
                    _regular(12, 0.7e-3, math.pi / 12),
                    [inradius + 0.7e-3 * math.cos(math.pi / 12) - 4e-6, 0.1e-3],
                    0.0,
                    [0.0, 0.0],
                    0.0,
                ),
            ],
        },
        {
            "name": "square corner on a wall, spinning",
            "params": {**paper, "mu": 0.3},
            "dt": 2e-6,
            "bodies": [(square, [0.0, 0.5e-3 * math.sqrt(2) - 3e-6], math.pi / 4 + 0.05, [0.01, -0.1], 5.0)],
            "wall": _box(-5e-3, -1e-3, 5e-3, 0.0),
        },
        {
            "name": "square corner on a wall, reduced length",
            "params": {**paper, "mu": 0.3, "length": "reduced"},
            "dt": 2e-6,
            "bodies": [(square, [0.0, 0.5e-3 * math.sqrt(2) - 3e-6], math.pi / 4 + 0.05, [0.01, -0.1], 5.0)],
            "wall": _box(-5e-3, -1e-3, 5e-3, 0.0),
        },
        {
            "name": "12-gons approaching, thickness 0.05 m, density 2500",
            "params": paper,
            "dt": 2e-6,
            "density": 2500.0,
            "thickness": 0.05,
            "bodies": [
                (twelve, [0.0, 0.0], 0.0, [0.05, 0.0], 0.0),
                (twelve, [2 * inradius - 2e-6, 0.0], 0.0, [-0.05, 0.0], 0.0),
            ],
        },
        {
            "name": "12-gons approaching and sliding: the cap at mu F_n with F_v > 0",
            "params": {**paper, "mu": 0.1},
            "dt": 2e-6,
            "bodies": [
                (twelve, [0.0, 0.0], 0.0, [0.3, 0.5], 0.0),
                (twelve, [2 * inradius - 1e-6, 0.0], 0.0, [-0.3, -0.5], 0.0),
            ],
        },
        {
            "name": "12-gons separating and sliding, tensile on: F_n < 0, no friction",
            "params": {**paper, "mu": 0.3},
            "dt": 2e-6,
            "bodies": [
                (twelve, [0.0, 0.0], 0.0, [-0.3, 0.5], 0.0),
                (twelve, [2 * inradius - 1e-6, 0.0], 0.0, [0.3, -0.5], 0.0),
            ],
        },
        {
            "name": "square on a fixed square, oblique, spinning",
            "params": {**paper, "mu": 0.5},
            "dt": 2e-6,
            "density": 7800.0,
            "thickness": 0.02,
            "bodies": [
                (square, [0.2e-3, 0.5e-3 - 2e-6], 0.02, [0.01, -0.05], 4.0),
                (_box(-1e-3, -1e-3, 1e-3, 1e-3), [0.0, -1e-3], 0.0, [0.0, 0.0], 0.0, True),
            ],
        },
    ]


def _world(body: tuple) -> np.ndarray:
    vertices, position, angle = body[:3]
    return _rotate(np.asarray(vertices), angle) + position


def _cross(a, b) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def force_cases() -> list[dict]:
    """Forces and torques of the canonical states by the contact law written out (module docstring): the
    paper's density 5000 kg/m³ and a thickness of 1 m unless a state says otherwise."""
    out = []
    for state in _states():
        density, thickness = state.get("density", 5000.0), state.get("thickness", 1.0)
        fixed_j = len(state["bodies"]) == 2 and len(state["bodies"][1]) == 6 and state["bodies"][1][5]
        p = state["params"]
        bodies = state["bodies"]
        wall = state.get("wall")
        P = _world(bodies[0])
        Q = wall if wall is not None else _world(bodies[1])
        ex = exact_overlap(P, Q)
        chord = float(np.hypot(*ex.chord))
        n = np.array([ex.chord[1], -ex.chord[0]]) / chord
        t = np.array([-n[1], n[0]])
        S = ex.centroid
        # Centres of mass: the bodies' positions (their vertices are given about the centroid).
        ci = np.asarray(bodies[0][1], dtype=float)
        mi = density * thickness * exact_area_centroid(np.asarray(bodies[0][0]))[0]
        ri = S - ci
        vi = np.asarray(bodies[0][3], dtype=float) + bodies[0][4] * np.array([-ri[1], ri[0]])
        if wall is None:
            cj = np.asarray(bodies[1][1], dtype=float)
            mj = (
                math.inf
                if fixed_j
                else density * thickness * exact_area_centroid(np.asarray(bodies[1][0]))[0]
            )
            rj = S - cj
            vj = np.asarray(bodies[1][3], dtype=float) + bodies[1][4] * np.array([-rj[1], rj[0]])
            a, b = float(np.hypot(*ri)), float(np.hypot(*rj))
            length = 4 * a * b / (a + b) if p["length"] == "reduced" else 2 * (a + b)
            m_red = mi if fixed_j else mi * mj / (mi + mj)
        else:
            rj, vj = np.zeros(2), np.zeros(2)
            length, m_red = 4 * float(np.hypot(*ri)), mi
        u = vj - vi
        u_n, u_t = float(u @ n), float(u @ t)
        f_n = p["Y"] * ex.area / length - p["gamma_n"] * math.sqrt(p["Y"] * m_red) * u_n
        if not p["tensile"]:
            f_n = max(f_n, 0.0)
        xi = 0.0
        if p["mu"] > 0 and p["k_t"] > 0:
            cap = p["mu"] * max(f_n, 0.0)
            xi = min(max(-p["k_t"] * p["Y"] * u_t * state["dt"], -cap), cap)
        F = f_n * n + xi * t
        scale = float(np.hypot(*F))
        size = float(np.max(np.ptp(np.concatenate([P, Q]), axis=0)))
        method = CLOSED_FORM
        out.append(
            {
                "name": state["name"],
                "params": p,
                "density_kg_m3": density,
                "thickness_m": thickness,
                "dt_s": state["dt"],
                "bodies": [
                    {
                        "vertices_about_centroid": np.asarray(b[0]).tolist(),
                        "position": list(b[1]),
                        "angle": b[2],
                        "velocity": list(b[3]),
                        "omega": b[4],
                        "fixed": bool(len(b) == 6 and b[5]),
                    }
                    for b in bodies
                ],
                "wall": None if wall is None else wall.tolist(),
                "notes": "i = body 0, j = body 1 (or the wall); n from i into j; forces on j (i gets −F); "
                "xi is the tangential spring after one step from 0 (xi = −k_t Y u_t dt, capped at mu F_n)",
                "area": _value(ex.area, "m^2", {"relative": AREA_RTOL}, EXACT),
                "force_point": _value(S.tolist(), "m", {"absolute": POINT_ATOL_PER_SIZE * size}, EXACT),
                "normal": _value(n.tolist(), "1", {"absolute": NORMAL_ATOL}, EXACT),
                "f_n": _value(f_n, "N", {"absolute": FORCE_RTOL * scale}, method),
                "xi": _value(xi, "N", {"absolute": FORCE_RTOL * scale}, method),
                "force_on_j": _value(F.tolist(), "N", {"absolute": FORCE_RTOL * scale}, method),
                "torque_i": _value(_cross(ri, -F), "N m", {"absolute": FORCE_RTOL * scale * size}, method),
                "torque_j": _value(
                    _cross(rj, F) if wall is None else 0.0,
                    "N m",
                    {"absolute": FORCE_RTOL * scale * size},
                    method,
                ),
            }
        )
    return out


# ---------------------------------------------------------------------------------------------------------
# Collisions
# ---------------------------------------------------------------------------------------------------------

# The contact ODE is solved by each of these methods at each of these tolerances (DOP853 at the tightest is
# the value); ODE_CONVERGENCE is the largest relative spread among them that the generator accepts.
ODE_METHODS = ("DOP853", "Radau", "LSODA")
ODE_RTOLS = (1e-12, 1e-13)
ODE_CONVERGENCE = 1e-10  # a tenth of the cases' tolerance ODE_RTOL


def _contact_ode(
    m_red: float, Y: float, gamma: float, law, speed: float, scale: float, tensile: bool,
    method: str = "DOP853", rtol: float = 1e-13,
) -> tuple[float, float, float]:  # fmt: skip
    """(t_c, e, free flight) of m δ'' = −F_n(δ, δ'), F_n = Y A(δ)/l(δ) + γ sqrt(Y m) δ', from δ = 0 and
    δ' = v at t = 0.

    The damping acts from the first instant (at δ = 0⁺ the force is γ sqrt(Y m) v). ``law`` gives A and
    l as polynomials in δ, which stay smooth through δ = 0: the exit is located as a root of the dense
    output, not across a jump of the force. With the clamp (``tensile`` False) F_n reaches 0 while
    δ > 0 and stays 0 (in free flight δ' is constant and F_e falls): the contact then ends at δ = 0
    after a free flight of δ/|δ'| (s; 0 without the clamp), which t_c includes; e = |δ'| at the exit / v.
    """
    damping = gamma * math.sqrt(Y * m_red)

    def force(y):
        area, length = law(y[0])
        return Y * area / length + damping * y[1]

    def rhs(_t, y):
        return [y[1], -force(y) / m_red]

    def separated(_t, y):
        return y[0]

    def clamped(_t, y):
        return force(y)

    separated.terminal, separated.direction = True, -1
    clamped.terminal, clamped.direction = True, -1
    sol = solve_ivp(
        rhs,
        (0.0, 1e3 * scale / speed),
        [0.0, speed],
        method=method,
        rtol=rtol,
        atol=[rtol * 1e-3 * scale, rtol * 1e-3 * speed],
        events=[separated] if tensile else [separated, clamped],
    )
    if sol.status != 1:
        raise RuntimeError(f"the contact ODE did not end: {sol.message}")
    if len(sol.t_events[0]):
        return float(sol.t_events[0][0]), -float(sol.y_events[0][0][1]) / speed, 0.0
    depth, rate = sol.y_events[1][0]
    return float(sol.t_events[1][0]) + depth / -rate, -float(rate) / speed, float(depth / -rate)


def _converged_ode(*args, sweep: bool = True) -> tuple[float, float, float, dict]:
    """(t_c, e, free flight) from DOP853 at rtol 1e-13, and the spread about them of every method and
    tolerance of ODE_METHODS × ODE_RTOLS (without ``sweep``: DOP853 alone, spread 0); raises when the
    spread exceeds ODE_CONVERGENCE."""
    t_c, e, free = _contact_ode(*args)
    spread = {"t_c": 0.0, "e": 0.0}
    for method in ODE_METHODS if sweep else ():
        for rtol in ODE_RTOLS:
            t, r, _ = _contact_ode(*args, method=method, rtol=rtol)
            spread["t_c"] = max(spread["t_c"], abs(t / t_c - 1.0))
            spread["e"] = max(spread["e"], abs(r / e - 1.0))
    if max(spread.values()) > ODE_CONVERGENCE:
        raise RuntimeError(f"the contact ODE has not converged: relative spread {spread}")
    return t_c, e, free, spread


FAST = (0.01, 0.1, 1.0)
WALL = _box(-5e-3, -5e-3, 5e-3, 0.0)


def _body(vertices, position, velocity, density=5000.0, fixed=False) -> dict:
    return {
        "vertices_about_centroid": np.asarray(vertices).tolist(),
        "position": [float(x) for x in position],
        "angle": 0.0,
        "velocity": [float(x) for x in velocity],
        "omega": 0.0,
        "density_kg_m3": density,
        "fixed": fixed,
    }


def _geometries() -> list[dict]:
    """The impacts, each with its closed-form A(δ), l(δ) and the speeds at which the contact ends: a slow
    corner impact under the tensile law is held by the attractive damping force (F_e ∝ δ² vanishes
    faster than F_v) and never leaves. Every impact is symmetric about the line of impact (no torque)."""
    side, r = 1e-3, 0.5e-3
    inradius = r * math.cos(math.pi / 12)
    face = 2 * r * math.sin(math.pi / 12)
    half_diagonal = side / math.sqrt(2)
    square = _box(-side / 2, -side / 2, side / 2, side / 2)
    twelve = _regular(12, r, math.pi / 12)
    down = [0.0, -1.0]

    def on_wall(vertices, lowest):
        return lambda v, rho: {
            "bodies": [_body(vertices, (0.0, lowest), (0.0, -v), rho)],
            "walls": [WALL.tolist()],
        }

    def head_on(v, rho):
        return {
            "bodies": [
                _body(twelve, (0.0, 0.0), (v / 2, 0.0), rho),
                _body(twelve, (2 * inradius, 0.0), (-v / 2, 0.0), rho),
            ],
            "walls": [],
        }

    def on_fixed(v, rho):
        big = _box(-side, -side, side, side)
        return {
            "bodies": [
                _body(square, (0.0, side / 2), (0.0, -v), rho),
                _body(big, (0.0, -side), (0, 0), rho, True),
            ],
            "walls": [],
        }

    square_face = lambda d: (side * d, 2 * (side - d))  # noqa: E731
    return [
        {
            "name": "square face on",
            "speeds": {True: FAST, False: FAST},
            "setup": on_wall(square, side / 2),
            "normal": down,
            "law": square_face,
            "theory": "A = s δ; the overlap's centroid δ/2 inside: |r| = s/2 − δ/2, l = 4|r| (wall)",
        },
        {
            "name": "square corner first",
            "speeds": {True: (1.0,), False: (0.1, 1.0)},
            "setup": on_wall(_rotate(square, math.pi / 4), half_diagonal),
            "normal": down,
            "law": lambda d: (d * d, 4 * (half_diagonal - 2 * d / 3)),
            "theory": "A = δ² (90° corner); the triangle's centroid δ/3 inside: |r| = R − 2δ/3",
        },
        {
            "name": "12-gon face on",
            "speeds": {True: FAST, False: FAST},
            "setup": on_wall(twelve, inradius),
            "normal": down,
            "law": lambda d: _trapezoid(face, d, inradius),
            "theory": "the face s = 2R sin(π/12) and its neighbours, rising at 30°, cut a trapezoid: "
            "A = s δ + √3 δ², centroid δ/3·(b1 + 2 b2)/(b1 + b2) above the face (b1 = s, b2 = s + 2√3 δ), "
            "while δ < s/2",
        },
        {
            "name": "12-gon vertex first",
            "speeds": {True: (0.1, 1.0), False: FAST},
            "setup": on_wall(_regular(12, r, -math.pi / 2), r),
            "normal": down,
            "law": lambda d: (d * d * math.tan(math.radians(75.0)), 4 * (r - 2 * d / 3)),
            "theory": "A = δ² tan(75°) (150° corner); |r| = R − 2δ/3",
        },
        {
            "name": "square face on, reduced length",
            "speeds": {True: (0.1,), False: ()},
            "length": "reduced",
            "setup": on_wall(square, side / 2),
            "normal": down,
            "law": square_face,
            "theory": "as 'square face on': against a wall l = 4|r_i| under both conventions",
        },
        {
            "name": "two 12-gons head on",
            "speeds": {True: (0.1, 1.0), False: (0.1,)},
            "density": 2500.0,
            "thickness": 0.01,
            "setup": head_on,
            "normal": [1.0, 0.0],
            "law": lambda d: (2 * _trapezoid(face, d / 2, inradius)[0], 2 * (2 * inradius - d)),
            "theory": "two equal 12-gons face to face, each at v/2: the overlap is two trapezoids of depth "
            "δ/2 about the mid-plane (A = 2 (s δ/2 + √3 δ²/4)), |r_i| = |r_j| = R_in − δ/2, "
            "l = 2(|r_i| + |r_j|), m_red = m/2 with m = ρ A thickness",
        },
        {
            "name": "two 12-gons head on, reduced length",
            "speeds": {True: (0.1,), False: ()},
            "length": "reduced",
            "density": 2500.0,
            "thickness": 0.01,
            "setup": head_on,
            "normal": [1.0, 0.0],
            "law": lambda d: (2 * _trapezoid(face, d / 2, inradius)[0], 2 * inradius - d),
            "theory": "as 'two 12-gons head on' with l = 4|r_i||r_j|/(|r_i| + |r_j|) = R_in·2 − δ",
        },
        {
            "name": "square onto a fixed square",
            "speeds": {True: (0.1, 1.0), False: (0.1,)},
            "density": 7800.0,
            "thickness": 0.02,
            "setup": on_fixed,
            "normal": down,
            "law": lambda d: (side * d, 2 * ((side - d) / 2 + (side - d / 2))),
            "theory": "a square (side s) face on onto a fixed square of side 2s: A = s δ, |r_i| = s/2 − δ/2, "
            "|r_j| = s − δ/2, l = 2(|r_i| + |r_j|) (a fixed body is not a wall), m_red = m_i",
        },
    ]


def _trapezoid(face: float, d: float, inradius: float) -> tuple[float, float]:
    """A and l of a regular 12-gon pressed face down by d into a wall (adjacent edges at 30°)."""
    top = face + 2.0 * math.sqrt(3.0) * d
    height = d / 3.0 * (face + 2.0 * top) / (face + top)
    return 0.5 * d * (face + top), 4.0 * (inradius - height)


def _masses(inputs: dict) -> float:
    """The reduced mass (kg) of an impact's input: m = ρ A thickness, a fixed partner or a wall infinite."""
    masses = [
        math.inf if b["fixed"] else b["density_kg_m3"] * inputs["thickness_m"]
        * exact_area_centroid(np.asarray(b["vertices_about_centroid"]))[0]
        for b in inputs["bodies"]
    ]  # fmt: skip
    if len(masses) == 1:
        return masses[0]
    return 1.0 / (1.0 / masses[0] + 1.0 / masses[1])


ENGINE_FRACTION = 1.0 / 50.0  # the engine tier's step: t_c/50 (DT_SUGGEST_FRACTION), rounded to 3 digits
ENGINE_INTEGRATORS = ("gear6", "verlet")


def _linear_limit(m_red: float, Y: float, gamma: float, k: float) -> dict:
    """t_c = π/ω_d and e = exp(−ηπ/ω_d) of the linear law m δ'' = −k δ − γ sqrt(Y m) δ' (docs/design.md
    "Analytic results"): the v → 0 limit of a face-on impact, whose A/l → δ k/Y."""
    eta = gamma * math.sqrt(Y * m_red) / (2 * m_red)
    omega_d = math.sqrt(k / m_red - eta * eta)
    return {"t_c": math.pi / omega_d, "e": math.exp(-eta * math.pi / omega_d)}


def ode_limit_check(speeds=(1e-4, 1e-6, 1e-8)) -> dict:
    """The contact ODE of "square face on" (tensile) at speeds going to 0 against the linear law's limit:
    A/l = s δ/(2(s − δ)) → δ/2, so k = Y/2; the gap shrinks like δ_max/s ∝ v."""
    g = _geometries()[0]
    inputs = g["setup"](0.01, 5000.0) | {"thickness_m": 1.0}
    m = _masses(inputs)
    limit = _linear_limit(m, 1e7, 0.1, 1e7 / 2)
    rows = []
    for v in speeds:
        t_c, e, _ = _contact_ode(m, 1e7, 0.1, g["law"], v, 1e-3, True)
        rows.append(
            {"speed": v, "t_c": t_c, "e": e, "e_gap": e - limit["e"], "t_c_gap": t_c / limit["t_c"] - 1}
        )
    return {"geometry": g["name"], "limit": limit, "rows": rows}


def collision_cases(sweep: bool = True) -> list[dict]:
    """t_c and e of the impacts of `_geometries`: the converged contact ODE, and dempoly time-stepping
    them at the engine tier's dt with each of ENGINE_INTEGRATORS; ``sweep`` False skips the convergence
    study of `_converged_ode` (the tests' regeneration)."""
    from dempoly.conformance import engine_collision

    out = []
    for g in _geometries():
        for tensile in (True, False):
            params = {"Y": 1e7, "gamma_n": 0.1, "mu": 0.0, "k_t": 0.1, "length": g.get("length", "paper"),
                      "tensile": tensile}  # fmt: skip
            for speed in g["speeds"][tensile]:
                inputs = {
                    "params": params,
                    "thickness_m": g.get("thickness", 1.0),
                    "impact_speed_m_s": speed,
                    "line_of_impact": g["normal"],
                    **g["setup"](speed, g.get("density", 5000.0)),
                }
                m_red = _masses(inputs)
                ode_args = (m_red, 1e7, 0.1, g["law"], speed, 1e-3, tensile)
                t_c, e, free, spread = _converged_ode(*ode_args, sweep=sweep)
                dt = float(f"{ENGINE_FRACTION * t_c:.3g}")
                # A contact opening or closing between steps moves e by about the damping impulse of one
                # step, γ_n sqrt(Y/m) dt, at each end; t_c by a fraction of dt (linear interpolation), plus,
                # after the clamp, the free flight's share of that velocity error, t_free·e_tol/e.
                e_tol = 2.0 * 0.1 * math.sqrt(1e7 / m_red) * dt
                t_tol = dt + free * e_tol / e
                engine = {name: engine_collision(inputs, dt, name) for name in ENGINE_INTEGRATORS}
                for result in engine.values():  # dempoly's engines at this dt must pass the engine tier
                    if abs(result["t_c"] - t_c) > t_tol or abs(result["e"] - e) > e_tol:
                        raise RuntimeError(
                            f"{g['name']} at {speed} m/s: the engine misses the tier: {engine}"
                        )
                ode = (
                    f"{ODE}; {', '.join(ODE_METHODS)} at rtol {ODE_RTOLS} agree to {max(spread.values()):.1e}"
                )
                out.append(
                    {
                        "name": f"{g['name']}, {speed} m/s, tensile {tensile}",
                        "geometry": g["name"],
                        "input": inputs,
                        "m_red_kg": m_red,
                        "theory": g["theory"],
                        "ode_spread": spread,
                        "t_c": _value(t_c, "s", {"relative": ODE_RTOL}, ode),
                        "e": _value(e, "1", {"relative": ODE_RTOL}, ode),
                        "engine": {
                            "dt_s": dt,
                            "t_c_tolerance": t_tol,
                            "e_tolerance": e_tol,
                            "free_flight_s": free,
                        },
                        **{
                            f"engine_{name}_{q}": _value(
                                result[q],
                                unit,
                                {"absolute": tol},
                                f"dempoly's reference engine, {name} at engine.dt_s (engine_collision)",
                            )
                            for name, result in engine.items()
                            for q, unit, tol in (("t_c", "s", t_tol), ("e", "1", e_tol))
                        },
                    }
                )
    return out


# ---------------------------------------------------------------------------------------------------------
# Files
# ---------------------------------------------------------------------------------------------------------


def generate(stems: tuple[str, ...] = FILES, sweep: bool = True) -> dict[str, dict]:
    """The reference data of ``stems`` (all by default), keyed by file stem; ``sweep``: see
    `collision_cases`."""
    import dempoly

    header = {
        "produced_by": "validation/reference_data/generate.py",
        "dempoly_version": dempoly.__version__,
        "conventions": "SI units; docs/design.md §1–4 (thickness 1 m, n from i into j, forces on j)",
    }
    makers = {
        "overlaps": lambda: {
            **header,
            "description": "overlap area, force point and normal",
            "cases": overlap_cases(),
        },
        "forces": lambda: {**header, "description": "two-body forces and torques", "cases": force_cases()},
        "collisions": lambda: {
            **header,
            "description": "contact duration and restitution",
            "convergence": {
                "methods": ODE_METHODS,
                "rtols": ODE_RTOLS,
                "largest relative spread allowed": ODE_CONVERGENCE,
                "why": "every case's t_c and e agree among these methods and tolerances within that bound "
                "(the generator raises otherwise; each case's method names its spread)",
            },
            "linear_limit": {
                **ode_limit_check(),
                "why": "as v → 0 the face-on law becomes linear, e → exp(−ηπ/ω_d): the gap shrinks like v",
            },
            "cases": collision_cases(sweep),
        },
    }
    return {stem: makers[stem]() for stem in stems}


def write(data: dict[str, dict] | None = None) -> list[Path]:
    """Write the JSON files next to this module; returns their paths."""
    data = generate() if data is None else data
    paths = []
    for stem, content in data.items():
        path = HERE / f"{stem}.json"
        path.write_text(json.dumps(content, indent=1) + "\n")
        paths.append(path)
    return paths


if __name__ == "__main__":
    # ``generate.py [overlaps forces collisions]``: only those files (all by default)
    for written in write(generate(tuple(sys.argv[1:]) or FILES)):
        print(written)
