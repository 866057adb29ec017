"""Solutions to the exercises of tutorial 6 (stacking); checked by tests/test_tutorials.py."""

import numpy as np

from dempoly import ContactParams, Scene, Simulation, regular_polygon, suggest_dt
from dempoly.stress import floor_forces

R, G = 0.5e-3, 9.81
H = R * np.cos(np.pi / 12)
D = 2 * H
PARTICLE = regular_polygon(12, R, np.pi / 12)


def pyramid(mu, rows=3, duration=0.04):
    scene = Scene(gravity=(0.0, -G), params=ContactParams(Y=1e6, gamma_n=0.1, mu=mu))
    scene.add_wall([(-0.02, -1e-3), (0.02, -1e-3), (0.02, 0.0), (-0.02, 0.0)])
    for k in range(rows):
        for c in range(rows - k):
            scene.add_body(PARTICLE, ((c - (rows - k - 1) / 2) * D, H + k * D * np.sin(np.pi / 3)))
    sim = Simulation(scene, dt=suggest_dt(scene), threads=1)
    top0 = sim.state.q[-1, 1]
    sim.run(until=duration)
    return sim, (top0 - sim.state.q[-1, 1]) / D


def exercise_1(smoke: bool = True) -> dict:
    """μ = 0.1, 0.2 and 0.4: the top body's drop / d.

    0.1 falls and 0.4 stands, but so does 0.2, below the 0.29 of the tutorial's statics: that statics
    lets only the floor have friction. Here the bodies' contacts have μ too, and their tangential forces
    hold the bottom row together, so the floor needs less.
    """
    return {mu: pyramid(mu)[1] for mu in (0.1, 0.2, 0.4)}


def exercise_2(smoke: bool = True) -> dict:
    """Floor forces on the bottom bodies of the standing pyramid against the frictionless statics.

    The statics of the tutorial's solver, top row down: each body's two supports push along ±60°; the
    floor then carries each bottom body's weight plus what rests on it (in units of one body's weight W).
    """
    sim, _ = pyramid(0.5)
    x, f = floor_forces(sim)
    weight = sim.model.mass[0] * G
    order = np.argsort(x)
    return {"x": x[order], "vertical_in_W": f[order, 1] / weight, "statics_in_W": bottom_loads(3)}


def bottom_loads(rows: int) -> np.ndarray:
    """Vertical floor force on each bottom body (in W) if the body contacts were frictionless."""
    c, s = np.cos(np.pi / 3), np.sin(np.pi / 3)
    load = {}
    for k in range(rows - 1, 0, -1):
        for j in range(rows - k):
            h, v = load.get((k, j), (0.0, 0.0))
            left, right = np.linalg.solve([[c, -c], [s, s]], [-h, v + 1.0])
            for jj, fx, fy in ((j, -left * c, -left * s), (j + 1, right * c, -right * s)):
                h0, v0 = load.get((k - 1, jj), (0.0, 0.0))
                load[(k - 1, jj)] = (h0 + fx, v0 - fy)
    return np.array([load.get((0, j), (0.0, 0.0))[1] + 1.0 for j in range(rows)])


def exercise_3(smoke: bool = True) -> dict:
    """Five hexagons face on face: the floor carries their weight."""
    hexagon = regular_polygon(6, R)
    h = R * np.cos(np.pi / 6)
    scene = Scene(gravity=(0.0, -G), params=ContactParams(Y=1e6, gamma_n=0.3, mu=0.5))
    scene.add_wall([(-3e-3, -1e-3), (3e-3, -1e-3), (3e-3, 0.0), (-3e-3, 0.0)])
    for k in range(5):
        scene.add_body(hexagon, (0.0, h + 2 * h * k))
    sim = Simulation(scene, dt=suggest_dt(scene), threads=1)
    sim.run(until=0.04)
    _, f = floor_forces(sim)
    return {"floor": float(f[:, 1].sum()), "weight": float(sim.model.mass.sum() * G)}
