"""An independent answer to dempoly's exact-tier cases, with shapely (GEOS) and scipy: the kit at work.

    dempoly reference cases -o cases.json
    python shapely_answers.py cases.json shapely-answers.json
    dempoly reference check shapely-answers.json --tier exact --strict

Nothing here imports dempoly: it reads the cases file and follows the conventions as docs/conformance.md
writes them. It answers every exact-tier case (overlaps, forces, collisions by an ODE solve, trajectories
by velocity Verlet and Gear6 as the page defines them) and, with the same ODE, the engine-tier collisions
(an exact answer is within any engine tolerance); it leaves out the engine-tier trajectories (the stack
of two squares), which test a time-stepping engine, unless ``--all`` is given: then its Verlet answers
the "any" and "second order" ones and its Gear6 the "fifth order" one (which it fails: its zero start
is not fifth order on a contact that is open at t = 0).

``MISTAKES`` lists deliberate errors that `wrong_answers.py` switches on one at a time: each is a plausible
slip of another code, and the check must fail exactly the cases that the slip touches.
"""

from __future__ import annotations

import json
import math
import sys

import numpy as np
from scipy.integrate import solve_ivp
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

# Deliberate errors (empty for the right answer): see wrong_answers.py for what each one does.
MISTAKES: set[str] = set()


# ------------------------------------------------------------------------------------------------------
# Geometry: overlap area, force point and normal (docs/conformance.md, "overlap")
# ------------------------------------------------------------------------------------------------------


def overlap(P, Q):
    """(area, force point, normal) of the convex polygons P, Q (vertex lists, m), or None (no contact)."""
    p, q = Polygon(P), Polygon(Q)
    o = p.intersection(q)
    if o.area <= 0.0 or o.geom_type != "Polygon":
        return None
    o = orient(o, sign=1.0)  # counter-clockwise
    size = max(p.length, q.length)
    ring = np.asarray(o.exterior.coords)
    # an edge of O lies on P's outline when its midpoint lies on the line of one of P's edges
    Pv = np.asarray(P, dtype=float)
    edges = np.roll(Pv, -1, axis=0) - Pv
    middle = 0.5 * (ring[:-1] + ring[1:])
    rel = middle[:, None, :] - Pv[None, :, :]
    distance = np.abs(edges[None, :, 0] * rel[..., 1] - edges[None, :, 1] * rel[..., 0]) / np.hypot(*edges.T)
    on_p = distance.min(axis=1) <= 1e-12 * size
    cx, cy = (ring[1:] - ring[:-1])[on_p].sum(axis=0)
    chord = math.hypot(cx, cy)
    if chord > 1e-9 * size:
        normal = np.array([cy / chord, -cx / chord])
    else:  # one polygon contains the other: from P's centroid to Q's
        d = np.array([q.centroid.x - p.centroid.x, q.centroid.y - p.centroid.y])
        normal = d / math.hypot(*d)
    point = np.array([o.centroid.x, o.centroid.y])
    if "force point at the chord's midpoint" in MISTAKES and chord > 1e-9 * size:
        # the midpoint of the chord through the crossing points: the ends of P's outline inside Q
        k = np.flatnonzero(on_p)
        point = 0.5 * (ring[k[0]] + ring[k[-1] + 1])
    return o.area, point, normal


def world(vertices, position, angle) -> np.ndarray:
    """R(angle)·vertices + position."""
    c, s = math.cos(angle), math.sin(angle)
    return np.asarray(vertices) @ np.array([[c, -s], [s, c]]).T + np.asarray(position)


def area_and_second_moment(vertices) -> tuple[float, float]:
    """Area (m²) and ∫r² dA about the centroid (m⁴) of a polygon given about its centroid."""
    v = np.asarray(vertices, dtype=float)
    x, y = v[:, 0], v[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = 0.5 * cross.sum()
    second = (cross * (x * x + x * xn + xn * xn + y * y + y * yn + yn * yn)).sum() / 12.0
    return float(area), float(second)


# ------------------------------------------------------------------------------------------------------
# The contact law (docs/conformance.md, "force")
# ------------------------------------------------------------------------------------------------------


def mass_and_inertia(body: dict, thickness: float) -> tuple[float, float]:
    """m = ρ A thickness and I = ρ thickness ∫r² dA; infinite for a fixed body."""
    if body.get("fixed"):
        return math.inf, math.inf
    area, second = area_and_second_moment(body["vertices_about_centroid"])
    t = 1.0 if "ignore thickness" in MISTAKES else thickness
    return body["density_kg_m3"] * area * t, body["density_kg_m3"] * second * t


def contact_force(params, o, ci, vi, wi, mi, cj, vj, wj, mj, wall, xi, dt):
    """(F on j, f_n, new xi, r_i, r_j) of one contact: o = (A, S, n); c, v, w: centre, velocity, spin."""
    area, S, n = o
    t = np.array([-n[1], n[0]])
    ri, rj = S - ci, (S - cj if not wall else np.zeros(2))
    a, b = math.hypot(*ri), math.hypot(*rj)
    if wall:
        length = 4 * a
    elif params["length"] == "reduced":
        length = 4 * a * b / (a + b)
    else:
        length = (a + b) if "l = |r_i| + |r_j|" in MISTAKES else 2 * (a + b)
    if wall or math.isinf(mj):
        m_red = mi
    elif "damping with m_i + m_j" in MISTAKES:
        m_red = mi + mj
    else:
        m_red = mi * mj / (mi + mj)
    u = (vj + wj * np.array([-rj[1], rj[0]])) - (vi + wi * np.array([-ri[1], ri[0]]))
    u_n, u_t = float(u @ n), float(u @ t)
    f_n = params["Y"] * area / length - params["gamma_n"] * math.sqrt(params["Y"] * m_red) * u_n
    if not params["tensile"] or "always clamp" in MISTAKES:
        f_n = max(f_n, 0.0)
    if params["mu"] > 0 and params["k_t"] > 0:
        cap = params["mu"] * (abs(f_n) if "cap at mu |F_n|" in MISTAKES else max(f_n, 0.0))
        xi = min(max(xi - params["k_t"] * params["Y"] * u_t * dt, -cap), cap)
    else:
        xi = 0.0
    return f_n * n + xi * t, f_n, xi, ri, rj


def cross(a, b) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def answer_force(inp: dict) -> dict:
    p = inp["params"]
    bodies = inp["bodies"]
    wall = inp["wall"] is not None
    if wall and "ignore walls" in MISTAKES:
        return {
            "area": 0.0,
            "force_point": [0.0, 0.0],
            "normal": [0.0, 0.0],
            "f_n": 0.0,
            "xi": 0.0,
            "force_on_j": [0.0, 0.0],
            "torque_i": 0.0,
            "torque_j": 0.0,
        }
    P = world(bodies[0]["vertices_about_centroid"], bodies[0]["position"], bodies[0]["angle"])
    Q = (
        inp["wall"]
        if wall
        else world(bodies[1]["vertices_about_centroid"], bodies[1]["position"], bodies[1]["angle"])
    )
    o = overlap(P, Q)
    masses = [
        mass_and_inertia(b | {"density_kg_m3": inp["density_kg_m3"]}, inp["thickness_m"])[0] for b in bodies
    ]
    bj = bodies[1] if not wall else {"position": [0.0, 0.0], "velocity": [0.0, 0.0], "omega": 0.0}
    F, f_n, xi, ri, rj = contact_force(
        p,
        o,
        np.array(bodies[0]["position"]),
        np.array(bodies[0]["velocity"]),
        bodies[0]["omega"],
        masses[0],
        np.array(bj["position"]),
        np.array(bj["velocity"]),
        bj["omega"],
        masses[1] if not wall else math.inf,
        wall,
        0.0,
        inp["dt_s"],
    )
    return {
        "area": o[0],
        "force_point": o[1].tolist(),
        "normal": o[2].tolist(),
        "f_n": f_n,
        "xi": xi,
        "force_on_j": F.tolist(),
        "torque_i": cross(ri, -F),
        "torque_j": 0.0 if wall else cross(rj, F),
    }


# ------------------------------------------------------------------------------------------------------
# Collisions: the contact ODE along the line of impact (docs/conformance.md, "collision")
# ------------------------------------------------------------------------------------------------------


def answer_collision(inp: dict) -> dict:
    p = inp["params"]
    n = np.asarray(inp["line_of_impact"], dtype=float)
    v = inp["impact_speed_m_s"]
    bi = inp["bodies"][0]
    Pi = world(bi["vertices_about_centroid"], bi["position"], bi["angle"])
    ci = np.asarray(bi["position"], dtype=float)
    mi = mass_and_inertia(bi, inp["thickness_m"])[0]
    wall = len(inp["bodies"]) == 1
    if wall:
        if "ignore walls" in MISTAKES:
            return {"t_c": 0.0, "e": 1.0}
        Q, cj, mj = inp["walls"][0], None, math.inf
    else:
        bj = inp["bodies"][1]
        Q = world(bj["vertices_about_centroid"], bj["position"], bj["angle"])
        cj, mj = np.asarray(bj["position"], dtype=float), mass_and_inertia(bj, inp["thickness_m"])[0]
    zero = np.zeros(2)
    if wall or math.isinf(mj):
        m_red = mi
    else:
        m_red = mi + mj if "damping with m_i + m_j" in MISTAKES else mi * mj / (mi + mj)
    m_motion = mi if (wall or math.isinf(mj)) else mi * mj / (mi + mj)  # the relative motion's mass

    def elastic(d: float) -> float:
        o = overlap(Pi + d * n, Q)
        if o is None:
            return 0.0
        return contact_force(
            {**p, "gamma_n": 0.0, "mu": 0.0, "tensile": True},
            o,
            ci + d * n,
            zero,
            0.0,
            mi,
            cj if cj is not None else zero,
            zero,
            0.0,
            mj,
            wall,
            0.0,
            0.0,
        )[1]

    def force(y) -> float:
        # continued oddly through δ = 0 (F_e(−δ) = −F_e(δ)), so that the exit event meets no jump
        f = (elastic(y[0]) if y[0] >= 0 else -elastic(-y[0])) + p["gamma_n"] * math.sqrt(p["Y"] * m_red) * y[
            1
        ]
        return max(f, 0.0) if "always clamp" in MISTAKES else f

    def out(_t, y):
        return y[0]

    def clamp(_t, y):
        return force(y)

    out.terminal = clamp.terminal = True
    out.direction = clamp.direction = -1
    tensile = p["tensile"] and "always clamp" not in MISTAKES
    sol = solve_ivp(
        lambda _t, y: [y[1], -force(y) / m_motion],
        (0.0, 1.0),
        [0.0, v],
        method="DOP853",
        rtol=1e-13,
        atol=[1e-19, 1e-16 * v],
        events=[out] if tensile else [out, clamp],
    )
    if len(sol.t_events[0]):
        return {"t_c": float(sol.t_events[0][0]), "e": -float(sol.y_events[0][0][1]) / v}
    d, rate = sol.y_events[1][0]
    return {"t_c": float(sol.t_events[1][0] + d / -rate), "e": -float(rate) / v}


# ------------------------------------------------------------------------------------------------------
# Trajectories (docs/conformance.md, "trajectory")
# ------------------------------------------------------------------------------------------------------


class Bodies:
    """Bodies, walls and the tangential springs of a trajectory case; `accel` is one force evaluation."""

    def __init__(self, inp: dict):
        self.inp, self.p = inp, inp["params"]
        self.shapes = [b["vertices_about_centroid"] for b in inp["bodies"]]
        mi = [mass_and_inertia(b, inp["thickness_m"]) for b in inp["bodies"]]
        self.mass = np.array([m for m, _ in mi])
        self.inertia = np.array([i for _, i in mi])
        self.fixed = np.array([b.get("fixed", False) for b in inp["bodies"]])
        self.radius = [max(math.hypot(*v) for v in s) for s in self.shapes]
        self.walls = [] if "ignore walls" in MISTAKES else [np.asarray(w) for w in inp["walls"]]
        self.springs: dict = {}
        self.g = np.asarray(inp["gravity"], dtype=float)

    def accel(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """(N, 3) accelerations at (q, qdot); advances the springs (once per step, by the integrator)."""
        n = len(self.shapes)
        poly = [world(self.shapes[k], q[k, :2], q[k, 2]) for k in range(n)]
        force, torque = np.zeros((n, 2)), np.zeros(n)
        springs, dt = {}, self.inp["dt_s"]
        pairs = [(i, j) for i in range(n) for j in range(i + 1, n) if not (self.fixed[i] and self.fixed[j])]
        pairs += [(i, -1 - w) for i in range(n) for w in range(len(self.walls)) if not self.fixed[i]]
        for i, j in pairs:
            wall = j < 0
            if not wall and math.hypot(*(q[i, :2] - q[j, :2])) > self.radius[i] + self.radius[j]:
                continue
            o = overlap(poly[i], self.walls[-1 - j] if wall else poly[j])
            if o is None:
                continue
            zero = np.zeros(2)
            cj, vj, wj, mj = (
                (zero, zero, 0.0, math.inf) if wall else (q[j, :2], qdot[j, :2], qdot[j, 2], self.mass[j])
            )
            F, _, xi, ri, rj = contact_force(
                self.p,
                o,
                q[i, :2],
                qdot[i, :2],
                qdot[i, 2],
                self.mass[i],
                cj,
                vj,
                wj,
                mj,
                wall,
                self.springs.get((i, j), 0.0),
                dt,
            )
            springs[(i, j)] = xi
            force[i] -= F
            torque[i] += cross(ri, -F)
            if not wall:
                force[j] += F
                torque[j] += cross(rj, F)
        self.springs = springs  # a contact that closed loses its spring
        a = np.zeros((n, 3))
        free = ~self.fixed
        a[free, :2] = force[free] / self.mass[free, None] + self.g
        a[free, 2] = torque[free] / self.inertia[free]
        return a


def answer_trajectory(inp: dict) -> dict:
    b = Bodies(inp)
    q = np.array([[*x["position"], x["angle"]] for x in inp["bodies"]], dtype=float)
    qdot = np.array([[*x["velocity"], x["omega"]] for x in inp["bodies"]], dtype=float)
    dt = inp["dt_s"]
    samples = [q.copy()]
    if inp["integrator"] == "gear6":
        c = [3 / 16, 251 / 360, 1.0, 11 / 18, 1 / 6, 1 / 60]
        r = [
            q,
            qdot * dt,
            b.accel(q, qdot) * dt * dt / 2,
            np.zeros_like(q),
            np.zeros_like(q),
            np.zeros_like(q),
        ]
        for step in range(1, inp["steps"] + 1):
            pr = [sum(math.comb(m, k) * r[m] for m in range(k, 6)) for k in range(6)]
            delta = b.accel(pr[0], pr[1] / dt) * dt * dt / 2 - pr[2]
            r = [pr[k] + c[k] * delta for k in range(6)]
            if step % inp["sample_every"] == 0:
                samples.append(r[0].copy())
    else:  # velocity Verlet as docs/conformance.md writes it
        a = b.accel(q, qdot)
        for step in range(1, inp["steps"] + 1):
            half = qdot + a * dt / 2
            q = q + half * dt
            a = b.accel(q, half if "forces at v_half" in MISTAKES else qdot + a * dt)
            qdot = half + a * dt / 2
            if step % inp["sample_every"] == 0:
                samples.append(q.copy())
    s = np.array(samples)
    return {"position": s[..., :2].tolist(), "angle": s[..., 2].tolist()}


# ------------------------------------------------------------------------------------------------------


_impacts: dict = {}


def answer(case: dict, every: bool = False) -> dict | None:
    inp = case["input"]
    if case["kind"] == "overlap":
        o = overlap(inp["P"], inp["Q"])
        if o is None:
            return {"contact": False, "area": 0.0}
        return {"contact": True, "area": o[0], "force_point": o[1].tolist(), "normal": o[2].tolist()}
    if case["kind"] == "force":
        return answer_force(inp)
    if case["kind"] == "collision":  # the engine tier's inputs add dt_s: the same impact, the same answer
        key = json.dumps({k: v for k, v in inp.items() if k != "dt_s"}, sort_keys=True)
        if key not in _impacts or _impacts[key][0] != frozenset(MISTAKES):
            _impacts[key] = (frozenset(MISTAKES), answer_collision(inp))
        return _impacts[key][1]
    if case["kind"] == "trajectory" and (case["tier"] == "exact" or every):
        scheme = {"any": "verlet", "second order": "verlet", "fifth order": "gear6"}
        return answer_trajectory(inp | {"integrator": scheme.get(inp["integrator"], inp["integrator"])})
    return None


def answers(cases: dict, code: str, every: bool = False, kinds=None) -> dict:
    out = {}
    for case in cases["cases"]:
        if kinds and case["kind"] not in kinds:
            continue
        a = answer(case, every)
        if a is not None:
            out[case["id"]] = a
    return {"format": "dempoly-reference-answers", "version": 2, "code": code, "answers": out}


def main(cases_path: str, answers_path: str, every: bool = False) -> None:
    cases = json.load(open(cases_path))
    data = answers(cases, "shapely_answers.py (GEOS, scipy)", every)
    json.dump(data, open(answers_path, "w"))
    print(f"{len(data['answers'])} answers written to {answers_path}")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], "--all" in sys.argv[3:])
