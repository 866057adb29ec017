"""Solutions to the exercises of tutorial 3 (collision time, restitution).

Checked by tests/test_tutorials.py."""

import numpy as np

from dempoly import ContactParams, Scene, Simulation, regular_polygon

Y, DENSITY, SIDE = 1e7, 5000.0, 1e-3
WALL = [(-4e-3, -2e-3), (4e-3, -2e-3), (4e-3, 0.0), (-4e-3, 0.0)]


def collide(body, height, v, params, per_contact, t_estimate):
    """Duration (s, from interpolated crossings of δ = 0) and restitution of a fall onto the wall."""
    scene = Scene(gravity=(0.0, 0.0), params=params)
    dt = t_estimate / per_contact
    gap = 3.3 * v * dt
    scene.add_body(body, (0.0, height + gap), velocity=(0.0, -v), density=DENSITY, rotation=False)
    scene.add_wall(WALL)
    sim = Simulation(scene, dt=dt, engine="numpy", dt_check="ignore")
    t, depth = [0.0], [-gap]

    def record(s):
        t.append(s.time)
        depth.append(height - s.state.q[0, 1])

    sim.run(until=2.0 * t_estimate, observers=[(record, 1)])
    t, depth = np.array(t), np.array(depth)
    inside = np.flatnonzero(depth > 0)

    def crossing(k):
        return t[k] - depth[k] * (t[k + 1] - t[k]) / (depth[k + 1] - depth[k])

    return crossing(inside[-1]) - crossing(inside[0] - 1), sim.state.qdot[0, 1] / v


def exercise_1(smoke: bool = True) -> dict:
    """A hexagon vertex down touches with a 120° corner: A = δ² tan 60°, F ∝ δ², exponent −1/3."""
    radius = 0.5e-3
    hexagon = regular_polygon(6, radius, -np.pi / 2)  # a vertex straight down
    mass = DENSITY * 1.5 * np.sqrt(3) * radius**2
    speeds = np.array([0.05, 0.2] if smoke else [0.02, 0.05, 0.1, 0.2, 0.5])
    times = []
    for v in speeds:
        # estimate: F = k δ² with k = Y tan 60° / (4 radius) (l ≈ 4|r| ≈ 4 radius), tutorial 3's formula
        k = Y * np.tan(np.pi / 3) / (4 * radius)
        d_max = (3 * mass * v**2 / (2 * k)) ** (1 / 3)
        t_est = 2 * d_max / v * 1.4022  # ∫₀¹ dx / sqrt(1 − x³) = 1.4022
        times.append(collide(hexagon, radius, v, ContactParams(Y=Y, gamma_n=0.0), 200, t_est)[0])
    return {"exponent": float(np.polyfit(np.log(speeds), np.log(times), 1)[0])}


def restitution_linear(gamma_n: float) -> float:
    """e = exp(−η π / ω_d) of the square face-on on a wall: k = Y/2, m = ρ s², c = γ_n sqrt(Y m)."""
    m = DENSITY * SIDE**2
    omega0, eta = np.sqrt(Y / 2 / m), gamma_n * np.sqrt(Y * m) / (2 * m)
    return float(np.exp(-eta * np.pi / np.sqrt(omega0**2 - eta**2)))


def exercise_2(smoke: bool = True) -> dict:
    """e(γ_n) from the linear formula, three points simulated at 0.1 m/s (δ/s ≈ 0.3 %: nearly linear)."""
    square = regular_polygon(4, SIDE / np.sqrt(2), np.pi / 4)
    t_c = np.pi * np.sqrt(DENSITY * SIDE**2 / (Y / 2))
    rows = []
    for gamma_n in (0.1, 0.4, 0.8):
        _, e = collide(square, SIDE / 2, 0.1, ContactParams(Y=Y, gamma_n=gamma_n), 300, t_c)
        rows.append((gamma_n, e, restitution_linear(gamma_n)))
    return {"points": rows, "curve": [(g, restitution_linear(g)) for g in np.linspace(0, 1, 11)]}


def figure_2(result: dict):
    """The plot the exercise asks for: e(γ_n) of the linear formula, the simulated points on it."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.5), dpi=110)
    curve = np.array(result["curve"])
    points = np.array(result["points"])
    ax.plot(curve[:, 0], curve[:, 1], "-", label="linear formula")
    ax.plot(points[:, 0], points[:, 1], "o", label="simulated at 0.1 m/s")
    ax.set(xlabel="γ_n", ylabel="restitution e", title="restitution against the damping")
    ax.legend()
    fig.tight_layout()
    return fig


def exercise_3(smoke: bool = True) -> dict:
    """With tensile=False the damped contact ends when F_n reaches zero, before δ = 0: no pulling back."""
    square = regular_polygon(4, SIDE / np.sqrt(2), np.pi / 4)
    t_c = np.pi * np.sqrt(DENSITY * SIDE**2 / (Y / 2))
    out = {}
    for tensile in (True, False):
        params = ContactParams(Y=Y, gamma_n=0.3, tensile=tensile)
        out[tensile] = collide(square, SIDE / 2, 0.3, params, 300, t_c)[1]
    return {"e_tensile": out[True], "e_clamped": out[False]}
