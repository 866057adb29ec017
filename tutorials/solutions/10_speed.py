"""Solutions to the exercises of tutorial 10 (speed); checked by tests/test_tutorials.py."""

import cProfile
import pstats
import time

import numpy as np

from dempoly import ContactParams, Scene, Simulation, regular_polygon, suggest_dt

R = 0.5e-3
D = 2 * R * np.cos(np.pi / 12)


def block(n_bodies, seed=0):
    """The tutorial's block: 12-gons face to face on a square grid, a nanometre apart, on a floor."""
    rng = np.random.default_rng(seed)
    width = int(np.ceil(np.sqrt(n_bodies)))
    scene = Scene(gravity=(0.0, -9.81), params=ContactParams(Y=1e7, gamma_n=0.1, mu=0.3))
    half = width * D
    scene.add_wall([(-half, -1e-3), (half, -1e-3), (half, 0.0), (-half, 0.0)])
    for k in range(n_bodies):
        row, col = divmod(k, width)
        x = (col - (width - 1) / 2) * (D + 1e-9) + rng.uniform(-1e-9, 1e-9)
        scene.add_body(regular_polygon(12, R, np.pi / 12), (x, (D + 1e-9) * (row + 0.5)))
    return scene


def exercise_1(smoke: bool = True) -> dict:
    """One and two threads: the same trajectory, bit for bit."""
    n, steps = (100, 100) if smoke else (1600, 300)
    out, timing = {}, {}
    for threads in (1, 2):
        scene = block(n)
        sim = Simulation(scene, dt=suggest_dt(scene), threads=threads)
        start = time.perf_counter()
        sim.run(steps=steps)
        timing[threads] = time.perf_counter() - start
        out[threads] = sim.state.q.copy()
    return {"identical": bool(np.array_equal(out[1], out[2])), "seconds": timing}


def exercise_2(smoke: bool = True) -> dict:
    """A profile of the reference engine: the per-pair overlap dominates."""
    scene = block(25 if smoke else 100)
    sim = Simulation(scene, dt=suggest_dt(scene), engine="reference")
    sim.run(steps=5)
    profile = cProfile.Profile()
    profile.enable()
    sim.run(steps=10 if smoke else 20)
    profile.disable()
    stats = pstats.Stats(profile)
    own = sorted(
        stats.stats.items(), key=lambda item: item[1][2], reverse=True
    )  # by time in the function itself
    return {"top": [f"{func[0].rsplit('/', 1)[-1]}:{func[2]}" for func, _ in own[:5]]}


def exercise_3(smoke: bool = True) -> dict:
    """The skin: a thin one rebuilds the neighbour list often, a thick one gives many candidates."""
    n, steps = (100, 200) if smoke else (900, 1000)
    rows, states = [], []
    for skin in (0.02 * R, 0.2 * R, 1.0 * R):
        scene = block(n)
        sim = Simulation(scene, dt=suggest_dt(scene), skin=skin, threads=1)
        sim.run(steps=10)
        start = time.perf_counter()
        sim.run(steps=steps)
        rows.append((skin, (time.perf_counter() - start) / steps))
        states.append(sim.state.q.copy())
    spread = max(float(np.max(np.abs(s - states[0]))) for s in states)
    return {"rows": rows, "largest_difference_m": spread}
