"""Solutions to the exercises of tutorial 2 (one contact); checked by tests/test_tutorials.py."""

import numpy as np

from dempoly import ContactParams, Scene, Simulation, overlap, regular_polygon

RADIUS, DENSITY = 0.5e-3, 5000.0
BODY = regular_polygon(12, RADIUS)
MASS = DENSITY * 0.5 * 12 * RADIUS**2 * np.sin(2 * np.pi / 12)


def _stages(sim):
    """The contact law's evaluation at the simulation's current state (as in the tutorial)."""
    q, qdot = sim.state.q, sim.state.qdot
    geometry = sim.engine.narrow_phase(q, sim.neighbour_list.candidates(q[:, 0:2]))
    return sim.engine.contact_law(geometry, q, qdot, sim.state.history, sim.dt, friction=True, rotation=True)


def exercise_1(smoke: bool = True) -> dict:
    """The reduced characteristic length l = 4|r_i||r_j|/(|r_i| + |r_j|), bodies at rest."""
    params = ContactParams(Y=1e7, gamma_n=0.1, length="reduced")
    c_i, c_j = np.array([0.0, 0.0]), np.array([0.96e-3, 0.05e-3])
    scene = Scene(gravity=(0.0, 0.0), params=params)
    scene.add_body(BODY, c_i)
    scene.add_body(BODY, c_j, angle=0.1)
    sim = Simulation(scene, dt=1e-6, engine="reference")
    turn = np.array([[np.cos(0.1), -np.sin(0.1)], [np.sin(0.1), np.cos(0.1)]])
    ov = overlap(BODY + c_i, BODY @ turn.T + c_j)
    r_i, r_j = np.hypot(*(ov.centroid - c_i)), np.hypot(*(ov.centroid - c_j))
    by_hand = params.Y * ov.area / (4 * r_i * r_j / (r_i + r_j))
    return {"by_hand": by_hand, "simulated": float(sim.contacts().fn[0])}


def exercise_2(smoke: bool = True) -> dict:
    """A 12-gon moving into a wall: l = 4|r_i|, reduced mass m, damping from its own velocity."""
    params = ContactParams(Y=1e7, gamma_n=0.1, mu=0.0)
    scene = Scene(gravity=(0.0, 0.0), params=params)
    scene.add_wall([(-2e-3, -1e-3), (2e-3, -1e-3), (2e-3, 0.0), (-2e-3, 0.0)])
    centre, v, w = np.array([0.1e-3, RADIUS - 10e-6]), np.array([0.05, -0.3]), 2.0
    scene.add_body(BODY, centre, angle=0.05, velocity=v, omega=w)
    sim = Simulation(scene, dt=1e-6, engine="reference")
    turn = np.array([[np.cos(0.05), -np.sin(0.05)], [np.sin(0.05), np.cos(0.05)]])
    ov = overlap(BODY @ turn.T + centre, scene.walls[0])
    r = ov.centroid - centre
    u = -(v + w * np.array([-r[1], r[0]]))  # the wall (j) relative to the body (i)
    by_hand = params.Y * ov.area / (4 * np.hypot(*r)) - params.gamma_n * np.sqrt(params.Y * MASS) * (
        u @ ov.normal
    )
    return {"by_hand": by_hand, "simulated": float(sim.contacts().fn[0])}


def exercise_3(smoke: bool = True) -> dict:
    """Without friction the torque on j is F_n (r_j × n), and not zero."""
    scene = Scene(gravity=(0.0, 0.0), params=ContactParams(Y=1e7, gamma_n=0.1, mu=0.0))
    c_j = np.array([0.95e-3, 0.12e-3])
    scene.add_body(BODY, (0.0, 0.0))
    scene.add_body(BODY, c_j, angle=0.2)
    sim = Simulation(scene, dt=1e-6, engine="reference")
    ev = _stages(sim)
    c = ev.contacts
    r_j = c.point[0] - c_j
    n = c.normal[0]
    return {"torque": float(ev.torque[1]), "by_hand": float(c.fn[0] * (r_j[0] * n[1] - r_j[1] * n[0]))}
