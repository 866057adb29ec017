"""Solutions to the exercises of tutorial 5 (friction on an incline); checked by tests/test_tutorials.py."""

import numpy as np

from dempoly import ContactParams, Scene, Simulation, regular_polygon, suggest_dt

G, SIDE, Y = 9.81, 1e-3, 1e6
SQUARE = regular_polygon(4, SIDE / np.sqrt(2), np.pi / 4)  # face down
MASS = 5000.0 * SIDE**2


def incline(theta, mu, body, rotation=True, engine="reference"):
    scene = Scene(gravity=(G * np.sin(theta), -G * np.cos(theta)), params=ContactParams(Y=Y, mu=mu))
    scene.add_wall([(-0.1, -1e-3), (0.1, -1e-3), (0.1, 0.0), (-0.1, 0.0)])
    scene.add_body(body, (0.0, -body[:, 1].min()), rotation=rotation)
    return Simulation(scene, dt=suggest_dt(scene), engine=engine, threads=1)


def exercise_1(smoke: bool = True) -> dict:
    """Sliding at 30° for μ = 0.1, 0.2, 0.4: a = g(sin θ − μ cos θ)."""
    theta, rows = np.radians(30), []
    for mu in (0.1, 0.2, 0.4):
        sim = incline(theta, mu, SQUARE, rotation=False)
        samples = []
        sim.run(
            until=0.006 if smoke else 0.03,
            observers=[(lambda s, samples=samples: samples.append((s.time, s.state.qdot[0, 0])), 10)],
        )
        t, v = np.array(samples).T
        late = t > 0.3 * t[-1]
        rows.append((mu, float(np.polyfit(t[late], v[late], 1)[0]), G * (np.sin(theta) - mu * np.cos(theta))))
    return {"rows": rows}


def exercise_2(smoke: bool = True) -> dict:
    """The period of ξ(t) while the block sticks, against 2π sqrt(m / (k_t Y))."""
    sim = incline(np.radians(20), 0.6, SQUARE, rotation=False)
    samples = []
    sim.run(
        until=0.008 if smoke else 0.03,
        observers=[(lambda s: samples.append((s.time, s.contacts().ft.sum())), 1)],
    )
    t, ft = np.array(samples).T
    late = t > 0.3 * t[-1]
    t, swing = t[late], ft[late] - ft[late].mean()
    up = np.flatnonzero((swing[:-1] < 0) & (swing[1:] >= 0))
    crossings = t[up] - swing[up] * (t[up + 1] - t[up]) / (swing[up + 1] - swing[up])
    period = float(np.mean(np.diff(crossings)))
    return {"period": period, "theory": 2 * np.pi * np.sqrt(MASS / (0.1 * Y))}


def exercise_3(smoke: bool = True) -> dict:
    """A 12-gon with μ = 2 (no sliding): stays at 9°, tips at 20°; bisection between them in full mode."""
    twelve = regular_polygon(12, 0.5e-3, np.pi / 12)  # a face at the bottom

    def tips(degrees):
        sim = incline(np.radians(degrees), 2.0, twelve, engine="compiled")
        sim.run(until=0.04)
        return abs(sim.state.q[0, 2]) > np.pi / 12  # over the corner, onto the next face

    lo, hi = 9.0, 20.0
    out = {"tips_low": tips(lo), "tips_high": tips(hi)}
    for _ in range(0 if smoke else 4):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if tips(mid) else (mid, hi)
    out["bracket_deg"] = (lo, hi)
    return out
