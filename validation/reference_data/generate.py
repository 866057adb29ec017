"""Reference data for other DEM codes: overlaps, two-body forces, collision times and restitution.

Writes three JSON files next to this module (``python validation/reference_data/generate.py``):

- ``overlaps.json``: canonical convex polygon pairs with the overlap area (m²), force point (m) and
  normal of DESIGN.md §3, from exact rational arithmetic on the float vertices
  (`strategies_polygons.exact_overlap`), each number rounded once;
- ``forces.json``: two bodies (or a body and a wall) in given states, with the force on j (N), the
  normal force F_n and tangential force ξ (N), and the torques on i and j (N m): the contact law of
  DESIGN.md §4 (Matuttis & Luding §2.1–2.2) written out here in closed form, on the exact overlap;
- ``collisions.json``: the contact duration t_c (s) and restitution e of head-on impacts at given
  speeds, from the model's one-dimensional contact ODE integrated by scipy (DOP853, rtol 1e-12), and as
  dempoly's reference engine measures them at a stated dt (Gear6, t_c/50).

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

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # validation/, run as a script

from strategies_polygons import exact_area_centroid, exact_overlap  # noqa: E402

__all__ = ["HERE", "FILES", "overlap_cases", "force_cases", "collision_cases", "generate", "write"]

HERE = Path(__file__).resolve().parent
FILES = ("overlaps", "forces", "collisions")

EXACT = "exact rational arithmetic on the float vertices (validation/strategies_polygons.py), rounded once"
CLOSED_FORM = "closed-form contact law of DESIGN.md §4 evaluated on the exact overlap, in double precision"
ODE = "contact ODE of the model's law (DESIGN.md §4), scipy solve_ivp DOP853, rtol 1e-12"
# Tolerances for other codes: the overlaps are well conditioned (no slivers, no near-coincident edges),
# so a double-precision clipper reaches ~1e-14; 1e-12 leaves room for a different summation order.
AREA_RTOL = 1e-12
POINT_ATOL_PER_SIZE = 1e-12
NORMAL_ATOL = 1e-12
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
        case.update(
            contact=True,
            area=_value(ex.area, "m^2", {"relative": AREA_RTOL}, EXACT),
            force_point=_value(ex.centroid.tolist(), "m", {"absolute": POINT_ATOL_PER_SIZE * size}, EXACT),
            normal=_value(normal, "1", {"absolute": NORMAL_ATOL}, EXACT + "; " + rule),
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
    ]


def _world(body: tuple) -> np.ndarray:
    vertices, position, angle, _, _ = body
    return _rotate(np.asarray(vertices), angle) + position


def _cross(a, b) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def force_cases(density: float = 5000.0, thickness: float = 1.0) -> list[dict]:
    """Forces and torques of the canonical states by the contact law written out (module docstring)."""
    out = []
    for state in _states():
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
            mj = density * thickness * exact_area_centroid(np.asarray(bodies[1][0]))[0]
            rj = S - cj
            vj = np.asarray(bodies[1][3], dtype=float) + bodies[1][4] * np.array([-rj[1], rj[0]])
            a, b = float(np.hypot(*ri)), float(np.hypot(*rj))
            length = 4 * a * b / (a + b) if p["length"] == "reduced" else 2 * (a + b)
            m_red = mi * mj / (mi + mj)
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
                        "vertices_about_centroid": np.asarray(v).tolist(),
                        "position": list(x),
                        "angle": a_,
                        "velocity": list(vel),
                        "omega": w,
                    }
                    for v, x, a_, vel, w in bodies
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


def _contact_ode(mass, Y, gamma, law, speed, scale, tensile) -> tuple[float, float]:
    """(t_c, e) of m δ'' = −F_n(δ, δ') with F_n = Y A(δ)/l(δ) + γ sqrt(Y m) δ' from δ = 0, δ' = v."""
    damping = gamma * math.sqrt(Y * mass)

    def rhs(_t, y):
        area, length = law(y[0]) if y[0] > 0 else (0.0, 1.0)
        f = Y * area / length + damping * y[1]
        return [y[1], -(f if tensile else max(f, 0.0)) / mass]

    def separated(_t, y):
        return y[0]

    separated.terminal, separated.direction = True, -1
    t0 = 1e-9 * scale / speed
    sol = solve_ivp(
        rhs,
        (t0, 1e3 * scale / speed),
        [speed * t0, speed],
        method="DOP853",
        rtol=1e-12,
        atol=[1e-15 * scale, 1e-15 * speed],
        events=separated,
    )
    if sol.status != 1:
        raise RuntimeError(f"the contact ODE did not end: {sol.message}")
    return float(sol.t_events[0][0]), -float(sol.y_events[0][0][1]) / speed


FAST = (0.01, 0.1, 1.0)


def _geometries() -> list[dict]:
    """Wall impacts with the speeds at which the contact ends: a slow corner impact under the tensile
    law is held by the attractive damping force (F_e ∝ δ² vanishes faster than F_v) and never leaves."""
    side, r = 1e-3, 0.5e-3
    inradius = r * math.cos(math.pi / 12)
    face = 2 * r * math.sin(math.pi / 12)
    half_diagonal = side / math.sqrt(2)
    return [
        {
            "name": "square face on",
            "speeds": {True: FAST, False: FAST},
            "vertices": _box(-side / 2, -side / 2, side / 2, side / 2),
            "angle": 0.0,
            "lowest": side / 2,
            "law": lambda d: (side * d, 2 * (side - d)),
            "theory": "A = s δ; the overlap's centroid δ/2 inside: |r| = s/2 − δ/2, l = 4|r| (wall)",
        },
        {
            "name": "square corner first",
            "speeds": {True: (1.0,), False: (0.1, 1.0)},
            "vertices": _box(-side / 2, -side / 2, side / 2, side / 2),
            "angle": math.pi / 4,
            "lowest": half_diagonal,
            "law": lambda d: (d * d, 4 * (half_diagonal - 2 * d / 3)),
            "theory": "A = δ² (90° corner); the triangle's centroid δ/3 inside: |r| = R − 2δ/3",
        },
        {
            "name": "12-gon face on",
            "speeds": {True: FAST, False: FAST},
            "vertices": _regular(12, r, math.pi / 12),
            "angle": 0.0,
            "lowest": inradius,
            "law": lambda d: _trapezoid(face, d, inradius),
            "theory": "the face s = 2R sin(π/12) and its neighbours, rising at 30°, cut a trapezoid: "
            "A = s δ + √3 δ², centroid δ/3·(b1 + 2 b2)/(b1 + b2) above the face (b1 = s, b2 = s + 2√3 δ), "
            "while δ < s/2",
        },
        {
            "name": "12-gon vertex first",
            "speeds": {True: (0.1, 1.0), False: FAST},
            "vertices": _regular(12, r, -math.pi / 2),
            "angle": 0.0,
            "lowest": r,
            "law": lambda d: (d * d * math.tan(math.radians(75.0)), 4 * (r - 2 * d / 3)),
            "theory": "A = δ² tan(75°) (150° corner); |r| = R − 2δ/3",
        },
    ]


def _trapezoid(face: float, d: float, inradius: float) -> tuple[float, float]:
    """A and l of a regular 12-gon pressed face down by d into a wall (adjacent edges at 30°)."""
    top = face + 2.0 * math.sqrt(3.0) * d
    height = d / 3.0 * (face + 2.0 * top) / (face + top)
    return 0.5 * d * (face + top), 4.0 * (inradius - height)


def _engine_collision(geometry: dict, speed: float, params: dict, fraction: float) -> dict:
    """t_c and e of one impact on a wall as dempoly's reference engine measures them (Gear6)."""
    from dempoly import ContactParams, Scene, Simulation, collision_time

    scene = Scene(gravity=(0.0, 0.0), params=ContactParams(**params))
    scene.add_wall(_box(-5e-3, -5e-3, 5e-3, 0.0))
    scene.add_body(
        geometry["vertices"],
        (0.0, geometry["lowest"]),
        angle=geometry["angle"],
        velocity=(0.0, -speed),
        rotation=False,
    )
    dt = fraction * collision_time(scene)
    # Open the contact a fixed 0.37 of a step after the start, off the step grid.
    scene.bodies[0].position[1] += 0.37 * speed * dt
    sim = Simulation(scene, dt, engine="reference", dt_check="ignore")

    def depth() -> float:
        m = sim.model
        return float(-m.body_world_vertices(sim.state.q)[0, : m.counts[0], 1].min())

    times, depths = [0.0], [depth()]
    while True:
        sim.step()
        times.append(sim.time)
        depths.append(depth())
        if depths[-1] < 0 < max(depths) and sim.state.velocity[0, 1] > 0:
            break
        if sim.state.step > 20 / fraction:
            raise RuntimeError("the engine's collision did not end")
    d = np.array(depths)
    k0 = int(np.argmax(d > 0))
    k1 = len(d) - 1
    # Opening and closing between steps by linear interpolation of the depth.
    t_open = times[k0 - 1] + (times[k0] - times[k0 - 1]) * (-d[k0 - 1]) / (d[k0] - d[k0 - 1])
    t_close = times[k1 - 1] + (times[k1] - times[k1 - 1]) * d[k1 - 1] / (d[k1 - 1] - d[k1])
    return {"dt": dt, "t_c": t_close - t_open, "e": float(sim.state.velocity[0, 1]) / speed}


def collision_cases(density: float = 5000.0) -> list[dict]:
    """t_c and e of wall impacts: the contact ODE, and the reference engine at t_c/50."""
    out = []
    for geometry in _geometries():
        mass = density * exact_area_centroid(geometry["vertices"])[0]
        for tensile in (True, False):
            params = {"Y": 1e7, "gamma_n": 0.1, "mu": 0.0, "k_t": 0.1, "length": "paper", "tensile": tensile}
            for speed in geometry["speeds"][tensile]:
                t_c, e = _contact_ode(mass, 1e7, 0.1, geometry["law"], speed, 1e-3, tensile)
                engine = _engine_collision(geometry, speed, params, 1.0 / 50.0)
                # A misplaced step at each end of the contact moves e by the damping impulse of one step,
                # γ_n sqrt(Y/m) dt, and t_c by up to dt (linear interpolation of the depth: much less).
                e_tol = 2.0 * 0.1 * math.sqrt(1e7 / mass) * engine["dt"]
                out.append(
                    {
                        "name": f"{geometry['name']}, {speed} m/s, tensile {tensile}",
                        "geometry": geometry["name"],
                        "vertices_about_centroid": np.asarray(geometry["vertices"]).tolist(),
                        "angle": geometry["angle"],
                        "mass_kg": mass,
                        "params": params,
                        "impact_speed": _value(speed, "m/s", {"absolute": 0.0}, "input"),
                        "theory": geometry["theory"],
                        "t_c": _value(t_c, "s", {"relative": ODE_RTOL}, ODE),
                        "e": _value(e, "1", {"relative": ODE_RTOL}, ODE),
                        "engine_dt": _value(
                            engine["dt"], "s", {"relative": 1e-12}, "collision_time(scene)/50"
                        ),
                        "engine_t_c": _value(
                            engine["t_c"],
                            "s",
                            {"absolute": engine["dt"]},
                            "dempoly reference engine, Gear6 at engine_dt; opening and "
                            "closing by linear interpolation of the depth",
                        ),
                        "engine_e": _value(
                            engine["e"],
                            "1",
                            {"absolute": e_tol},
                            "dempoly reference engine, Gear6 at engine_dt; tolerance one "
                            "step's damping impulse at each end, 2 γ_n sqrt(Y/m) dt",
                        ),
                    }
                )
    return out


# ---------------------------------------------------------------------------------------------------------
# Files
# ---------------------------------------------------------------------------------------------------------


def generate() -> dict[str, dict]:
    """All reference data, keyed by file stem."""
    import dempoly

    header = {
        "produced_by": "validation/reference_data/generate.py",
        "dempoly_version": dempoly.__version__,
        "conventions": "SI units; DESIGN.md §1–4 (thickness 1 m, n from i into j, forces on j)",
    }
    return {
        "overlaps": {
            **header,
            "description": "overlap area, force point and normal",
            "cases": overlap_cases(),
        },
        "forces": {**header, "description": "two-body forces and torques", "cases": force_cases()},
        "collisions": {
            **header,
            "description": "contact duration and restitution",
            "cases": collision_cases(),
        },
    }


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
    for written in write():
        print(written)
