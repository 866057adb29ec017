"""Solutions to the exercises of tutorial 4 (time integration); checked by tests/test_tutorials.py."""

from math import comb

import numpy as np

from dempoly.integrators import Gear6, Verlet

PASCAL = np.array([[comb(l, k) for l in range(6)] for k in range(6)], dtype=float)


def gear_matrix(omega_dt: float, c0: float) -> np.ndarray:
    """One Gear step of q'' = −ω² q on the scaled derivatives (dt = 1), as a 6×6 matrix."""
    corrector = np.array([c0, 251 / 360, 1.0, 11 / 18, 1 / 6, 1 / 60])
    columns = []
    for k in range(6):
        p = PASCAL @ np.eye(6)[:, k]
        delta = -(omega_dt**2) * p[0] / 2 - p[2]
        columns.append(p + corrector * delta)
    return np.column_stack(columns)


def dempoly_gear_matrix(omega_dt: float, c0: float) -> np.ndarray:
    """The same matrix from dempoly's Gear6.step applied to the unit vectors (q = r0, q̇ = r1, r2…r5)."""
    gear = Gear6(c0=c0)
    columns = []
    for k in range(6):
        e = np.eye(6)[:, k]
        q, qdot, extra = gear.step(
            e[0:1], e[1:2], {"gear_r2_r5": e[2:6].reshape(4, 1)}, lambda q, v: -(omega_dt**2) * q, 1.0
        )
        columns.append(np.concatenate([q, qdot, extra["gear_r2_r5"][:, 0]]))
    return np.column_stack(columns)


def limit(c0: float) -> float:
    lo, hi = 0.01, 3.0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        radius = max(abs(np.linalg.eigvals(gear_matrix(mid, c0))))
        lo, hi = (mid, hi) if radius <= 1 + 1e-12 else (lo, mid)
    return lo


def exercise_1(smoke: bool = True) -> dict:
    """The stability limit for c0 = 3/20 beside c0 = 3/16, our matrix checked against dempoly's step."""
    mismatch = max(
        float(np.max(np.abs(gear_matrix(x, c0) - dempoly_gear_matrix(x, c0))))
        for x in (0.1, 0.5)
        for c0 in (3 / 16, 3 / 20)
    )
    return {"limit_3_16": limit(3 / 16), "limit_3_20": limit(3 / 20), "matrix_mismatch": mismatch}


def energy_trace(integrator, omega_dt: float, periods: int) -> np.ndarray:
    f = lambda q, v: -(omega_dt**2) * q  # noqa: E731  dt = 1, ω = ω dt
    q, v = np.array([1.0]), np.array([0.0])
    extra = integrator.init(q, v, f, 1.0)
    steps = int(periods * 2 * np.pi / omega_dt)
    energy = np.empty(steps)
    for k in range(steps):
        q, v, extra = integrator.step(q, v, extra, f, 1.0)
        energy[k] = 0.5 * v[0] ** 2 + 0.5 * omega_dt**2 * q[0] ** 2
    return energy / (0.5 * omega_dt**2)


def exercise_2(smoke: bool = True) -> dict:
    """Undamped oscillator, ω dt = 0.1: Verlet's energy error stays bounded, Gear's drifts steadily."""
    periods = 100 if smoke else 10_000
    out = {}
    for name, integrator in (("gear6", Gear6()), ("verlet", Verlet())):
        error = np.abs(energy_trace(integrator, 0.1, periods) - 1.0)
        half = error.size // 2
        out[name] = {"first_half": float(error[:half].max()), "second_half": float(error[half:].max())}
    return out


def figure_2(result: dict, periods: int = 100):
    """The plot the exercise asks for: the energy error of both integrators against time (the traces
    of ``exercise_2`` at its smoke length, recomputed: the result keeps only their maxima)."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5), dpi=110)
    # Verlet's error oscillates every half period (thin, underneath), Gear's grows steadily (on top)
    for name, integrator, style in (
        ("verlet", Verlet(), {"lw": 0.4, "alpha": 0.5}),
        ("gear6", Gear6(), {"lw": 2}),
    ):
        error = np.abs(energy_trace(integrator, 0.1, periods) - 1.0)
        ax.semilogy(np.arange(error.size) * 0.1 / (2 * np.pi), error + 1e-300, label=name, **style)
    ax.set(xlabel="time (periods)", ylabel="|E/E₀ − 1|", title="undamped oscillator, ω Δt = 0.1")
    ax.legend()
    fig.tight_layout()
    return fig


def exercise_3(smoke: bool = True) -> dict:
    """Verlet with the force at the half-step velocity v + a dt/2: first order on a damped oscillator."""
    omega, eta = 2 * np.pi, 0.3

    def accel(q, v):
        return -(omega**2) * q - 2 * eta * v

    def exact(t):
        w = np.sqrt(omega**2 - eta**2)
        return np.exp(-eta * t) * (np.cos(w * t) + eta / w * np.sin(w * t))

    errors = []
    for n in (200, 400, 800):
        dt, q, v = 2.0 / n, 1.0, 0.0
        a = accel(q, v)
        for _ in range(n):
            half = v + 0.5 * dt * a
            q = q + dt * half
            a = accel(q, half)  # the shortcut
            v = half + 0.5 * dt * a
        errors.append(abs(q - exact(2.0)))
    return {"order": float(np.log2(errors[-2] / errors[-1])), "errors": errors}
