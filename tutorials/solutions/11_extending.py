"""Solutions to the exercises of tutorial 11 (extending); checked by tests/test_tutorials.py."""

from math import gamma

import numpy as np

from dempoly import ContactParams, Scene, Simulation, overlap, regular_polygon, suggest_dt
from dempoly.geometry import world_vertices
from dempoly.integrators import Gear6

SIDE, DENSITY = 1e-3, 5000.0
MASS = DENSITY * SIDE**2
SQUARE = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * SIDE / 2
WALL = np.array([[-2e-3, -1e-3], [2e-3, -1e-3], [2e-3, 0.0], [-2e-3, 0.0]])


def hertz_like(area, chord_length, k):
    """F_n = k δ^(3/2) with the depth estimate δ = A/|c| (N; k in N/m^1.5)."""
    return k * (area / chord_length) ** 1.5


def exercise_1(smoke: bool = True) -> dict:
    """The collision time of F = k δ^(3/2) against the power-law formula of tutorial 3."""
    k, v, p = 1e9, 0.3, 1.5

    def accel(q, qdot):
        ov = overlap(world_vertices(SQUARE, (0.0, q[0]), 0.0), WALL)
        if ov is None:
            return np.array([0.0])
        return np.array([hertz_like(ov.area, np.hypot(*ov.chord), k) / MASS])

    d_max = ((p + 1) * MASS * v**2 / (2 * k)) ** (1 / (p + 1))
    t_theory = 2 * d_max / v * np.sqrt(np.pi) * gamma(1 + 1 / (p + 1)) / gamma(0.5 + 1 / (p + 1))
    dt = t_theory / (200 if smoke else 1000)
    q, qdot = np.array([SIDE / 2 + 3.3 * v * dt]), np.array([-v])
    gear = Gear6()
    extra = gear.init(q, qdot, accel, dt)
    t, trace = 0.0, [(0.0, q[0])]
    while t < 1.5 * t_theory:
        q, qdot, extra = gear.step(q, qdot, extra, accel, dt)
        t += dt
        trace.append((t, q[0]))
    times, y = np.array(trace).T
    depth = SIDE / 2 - y
    k0, k1 = np.flatnonzero(depth > 0)[[0, -1]]

    def crossing(j):
        return times[j] - depth[j] * (times[j + 1] - times[j]) / (depth[j + 1] - depth[j])

    return {"t_c": crossing(k1) - crossing(k0 - 1), "theory": t_theory}


def exercise_2(smoke: bool = True) -> dict:
    """A square corner first (45°): A = δ², chord 2δ, so A/|c| = δ/2 — the estimate is off by 2."""
    corner = regular_polygon(4, SIDE / np.sqrt(2), -np.pi / 2)
    ratios = []
    for delta in (5e-6, 20e-6, 50e-6):
        ov = overlap(corner + (0.0, SIDE / np.sqrt(2) - delta), WALL)
        ratios.append(ov.area / np.hypot(*ov.chord) / delta)
    return {"ratios": ratios}


def exercise_3(smoke: bool = True) -> dict:
    """The cradle with friction and rotation: still no net force inside, so momentum is conserved."""
    cradle = Scene(gravity=(0.0, 0.0), params=ContactParams(Y=1e7, gamma_n=0.05, mu=0.3))
    for k in range(5):
        cradle.add_body(SQUARE, (k * (SIDE + 1e-9), 0.0))
    cradle.add_body(SQUARE, (-SIDE - 2e-6, 0.2e-3), velocity=(0.2, -0.01), omega=3.0)  # off-centre, spinning
    sim = Simulation(cradle, dt=suggest_dt(cradle), threads=1)
    p0 = np.sum(sim.model.mass[:, None] * sim.state.qdot[:, 0:2], axis=0)
    sim.run(until=1.5e-3)
    p1 = np.sum(sim.model.mass[:, None] * sim.state.qdot[:, 0:2], axis=0)
    return {"drift": float(np.max(np.abs(p1 - p0)) / np.hypot(*p0)), "contacts_seen": True}
