"""Theory for the integrator cases: closed forms, collision ODEs and linear stability bounds.

Nothing here imports dempoly. The collision laws are written out from the paper's model
(Matuttis & Luding §2.1, docs/design.md §4) for one body against a wall with its rotation locked,
so the contact is one-dimensional: δ ≥ 0 is the depth, δ' its rate (positive while approaching),
m the body's mass (the reduced mass against a wall) and m·δ'' = −F_n with

    F_n = Y·A(δ)/l(δ) + γ_n·sqrt(Y·m)·δ',   l = 4|r| (wall contact),

clamped at F_n ≥ 0 when the model is not tensile. The geometry gives A(δ) and |r|(δ):

- flat: a square of side s, face down: A = s·δ, the overlap centroid lies δ/2 below the wall
  face and the centre s/2 − δ above it, so |r| = s/2 − δ/2 and l = 2(s − δ);
- corner: the same square at 45°, corner down: A = δ² (docs/design.md §9, α = 90°), the triangle's
  centroid lies δ/3 below the face and the centre R − δ above it (R = s/√2), so |r| = R − 2δ/3.

The linear stability bounds come from the amplification matrices of the two schemes on
y'' = −ω² y − 2η y', written out from the published algorithms (Allen & Tildesley app. E for
Gear, docs/design.md §5 for the corrector coefficients; velocity Verlet with the force evaluated at
the Euler-predicted velocity, as dempoly does).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

__all__ = [
    "damped_oscillator",
    "Collision",
    "wall_collision",
    "flat_overlap",
    "corner_overlap",
    "gear6_amplification",
    "verlet_amplification",
    "stability_limit",
]


def damped_oscillator(t: float, omega0: float, eta: float, q0: float = 1.0, v0: float = 0.0):
    """Closed-form solution of q'' = −ω₀² q − 2η q' (underdamped, η < ω₀).

    Returns ``(q, q')`` at time ``t`` (docs/design.md §9, damped linear contact).
    """
    wd = math.sqrt(omega0 * omega0 - eta * eta)
    decay = math.exp(-eta * t)
    c, s = math.cos(wd * t), math.sin(wd * t)
    b = (v0 + eta * q0) / wd
    q = decay * (q0 * c + b * s)
    v = decay * (-eta * (q0 * c + b * s) + wd * (-q0 * s + b * c))
    return q, v


def flat_overlap(delta: float, side: float) -> tuple[float, float]:
    """Area A (m²) and lever arm |r| (m) of a square of side ``side`` face down in a wall by δ."""
    return side * delta, 0.5 * side - 0.5 * delta


def corner_overlap(delta: float, side: float) -> tuple[float, float]:
    """Area A (m²) and lever arm |r| (m) of a square at 45°, corner down in a wall by δ."""
    return delta * delta, side / math.sqrt(2.0) - 2.0 * delta / 3.0


@dataclass(frozen=True)
class Collision:
    """One wall collision from first touch (t = 0) on, integrated with DOP853.

    Attributes
    ----------
    duration : float
        Time in s from first touch to separation (δ = 0 again); inf if the body has not
        separated by ``horizon`` (a tensile damped corner contact creeps out as δ ~ 1/t).
    exit_speed : float
        Separation speed in m/s (positive: away from the wall); nan without separation.
    restitution : float
        exit_speed / impact speed.
    max_depth : float
        Largest δ in m.
    horizon : float
        End of the integrated range in s.
    """

    duration: float
    exit_speed: float
    restitution: float
    max_depth: float
    horizon: float
    solution: object

    def state(self, t: float) -> tuple[float, float]:
        """Depth δ (m; negative once the body has left: the gap) and rate δ' (m/s) at time t ≥ 0 (s)."""
        if t > self.horizon:
            raise ValueError(f"t = {t:.6g} s is beyond the integrated range {self.horizon:.6g} s")
        if t <= self.duration:
            delta, rate = self.solution(t)
            return float(delta), float(rate)
        return -self.exit_speed * (t - self.duration), -self.exit_speed


def wall_collision(
    overlap,
    side: float,
    mass: float,
    speed: float,
    Y: float,
    gamma_n: float,
    tensile: bool = True,
    horizon: float | None = None,
    rtol: float = 1e-12,
) -> Collision:
    """Integrate m δ'' = −F_n(δ, δ') of the paper's model for one body against a wall.

    Parameters
    ----------
    overlap : callable
        ``(δ, side) -> (A, |r|)``: `flat_overlap` or `corner_overlap`.
    side : float
        Square side s in m.
    mass : float
        Body mass in kg (the reduced mass against a wall).
    speed : float
        Impact speed in m/s (> 0).
    Y, gamma_n : float
        Young modulus (N/m) and dimensionless damping (paper §2.1).
    tensile : bool
        False clamps F_n ≥ 0 (docs/design.md §4).
    horizon : float or None
        Integrate at most this long (s); default 40 side/speed, far beyond either contact here.
    rtol : float
        DOP853 relative tolerance; the absolute ones are 1e-15 of side and of speed.
    """
    c = gamma_n * math.sqrt(Y * mass)
    horizon = 40.0 * side / speed if horizon is None else horizon

    def rhs(_t, y):
        delta = max(y[0], 0.0)
        area, lever = overlap(delta, side)
        f = Y * area / (4.0 * lever) + c * y[1]
        return [y[1], -(f if tensile else max(f, 0.0)) / mass]

    def separated(_t, y):
        return y[0]

    separated.terminal = True
    separated.direction = -1
    # start a hair inside (the motion is free up to there) so that the exit event is not met at t = 0
    t0 = 1e-9 * side / speed
    sol = solve_ivp(
        rhs,
        (t0, horizon),
        [speed * t0, speed],
        method="DOP853",
        rtol=rtol,
        atol=[1e-15 * side, 1e-15 * speed],
        events=separated,
        dense_output=True,
    )
    if sol.status == -1:
        raise RuntimeError(f"the collision ODE failed: {sol.message}")
    if sol.status == 1:
        duration = float(sol.t_events[0][0])
        exit_speed = -float(sol.y_events[0][0][1])
    else:
        duration, exit_speed = math.inf, math.nan
    t_peak = brentq(lambda t: sol.sol(t)[1], t0, float(sol.t[-1]), xtol=1e-16 * sol.t[-1], rtol=1e-14)

    def solution(t: float):
        # before t0 the body moves freely with the impact speed
        return sol.sol(t) if t >= t0 else np.array([speed * t, speed])

    return Collision(
        duration=duration,
        exit_speed=exit_speed,
        restitution=exit_speed / speed,
        max_depth=float(sol.sol(t_peak)[0]),
        horizon=horizon if sol.status == 0 else math.inf,
        solution=solution,
    )


def gear6_amplification(c0: float, omega_dt: float, eta_dt: float = 0.0) -> np.ndarray:
    """Gear's six-value step on y'' = −ω² y − 2η y' as a 6×6 matrix on the scaled derivatives.

    Predict r^p = P r (Pascal triangle), a = −ω² r^p_0 − 2η r^p_1 / dt, Δ = a dt²/2 − r^p_2,
    correct r = r^p + c Δ with c = (c0, 251/360, 1, 11/18, 1/6, 1/60).
    """
    pascal = np.array([[math.comb(l, k) for l in range(6)] for k in range(6)], dtype=float)
    corrector = np.array([c0, 251 / 360, 1.0, 11 / 18, 1 / 6, 1 / 60])
    # Δ as a row acting on r^p: −(ω dt)²/2 r0 − η dt r1 − r2
    g = np.zeros(6)
    g[0], g[1], g[2] = -0.5 * omega_dt**2, -eta_dt, -1.0
    return (np.eye(6) + np.outer(corrector, g)) @ pascal


def verlet_amplification(omega_dt: float, eta_dt: float = 0.0) -> np.ndarray:
    """Velocity Verlet on y'' = −ω² y − 2η y' as a 3×3 matrix on (y, dt·y', dt²·a).

    y₁ = y + dt v + dt² a₀/2, a₁ = a(y₁, v + dt a₀), v₁ = v + dt (a₀ + a₁)/2.
    """
    w2, e2 = omega_dt**2, 2.0 * eta_dt
    # in scaled variables Y = y, V = dt v, A = dt² a
    y1 = np.array([1.0, 1.0, 0.5])
    predicted_v = np.array([0.0, 1.0, 1.0])
    a1 = -w2 * y1 - e2 * predicted_v
    v1 = np.array([0.0, 1.0, 0.5]) + 0.5 * a1
    return np.vstack([y1, v1, a1])


def stability_limit(amplification, zeta: float = 0.0, upper: float = 4.0) -> float:
    """Largest ω dt below which the spectral radius stays ≤ 1 (damping ratio ζ = η/ω fixed).

    ``amplification(omega_dt, eta_dt)`` returns the step matrix. The scan steps by 1e-3 in ω dt
    and the edge is refined by bisection to 1e-9; a radius within 1e-9 of one counts as stable
    (undamped Verlet sits on the unit circle).
    """

    def stable(x: float) -> bool:
        return max(abs(np.linalg.eigvals(amplification(x, zeta * x)))) <= 1.0 + 1e-9

    x = 1e-3
    while x < upper and stable(x):
        x += 1e-3
    lo, hi = x - 1e-3, x
    while hi - lo > 1e-9:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo
