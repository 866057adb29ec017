"""Time integrators: the paper's Gear predictor–corrector and velocity Verlet (DESIGN.md §5).

An integrator advances generalized coordinates ``q`` (N, 3) = (x, y, angle) and their rates
``qdot`` given only an acceleration function ``accel(q, qdot) -> qddot``; it never sees the
contact law. Each integrator evaluates ``accel`` exactly once per step, which is where the
tangential springs advance.

Integrator-specific history (Gear's higher derivatives, Verlet's last acceleration) lives in a
dict of arrays, ``extra``, so that a saved state restarts bit-identically.
"""

from __future__ import annotations

from collections.abc import Callable
from math import comb

import numpy as np
from numpy.typing import NDArray

from dempoly.errors import InvalidParameterError

__all__ = ["Gear6", "Verlet", "get_integrator", "INTEGRATORS"]

AccelFn = Callable[[NDArray, NDArray], NDArray]


class Gear6:
    """Six-value Gear predictor–corrector, the paper's "fifth order" scheme.

    Allen & Tildesley (1987), app. E. The state is the scaled derivatives
    r_k = dt^k / k! · d^k q / dt^k, k = 0…5. Each step:

    1. predict with the Pascal-triangle matrix, r_k^p = Σ_{l≥k} C(l, k) r_l;
    2. evaluate the acceleration once at the predicted positions and velocities;
    3. correct, r_k = r_k^p + c_k Δ with Δ = a dt²/2 − r_2^p.

    Parameters
    ----------
    c0 : float
        First corrector coefficient: 3/16 (default) when forces depend on velocities, as with
        damping and friction; 3/20 for purely positional forces.
    """

    name = "gear6"
    order = 5

    def __init__(self, c0: float = 3.0 / 16.0) -> None:
        if c0 not in (3.0 / 16.0, 3.0 / 20.0):
            raise InvalidParameterError(f"Gear6 c0 = {c0!r}: use 3/16 (velocity-dependent forces) or 3/20")
        self.c0 = c0
        self.corrector = np.array([c0, 251.0 / 360.0, 1.0, 11.0 / 18.0, 1.0 / 6.0, 1.0 / 60.0])
        self.pascal = np.array([[comb(l, k) for l in range(6)] for k in range(6)], dtype=float)

    def init(self, q: NDArray, qdot: NDArray, accel: AccelFn, dt: float) -> dict[str, NDArray]:
        """Start the higher derivatives: r_2 from the acceleration at rest state, r_3…r_5 = 0."""
        higher = np.zeros((4,) + q.shape)
        higher[0] = accel(q, qdot) * (0.5 * dt * dt)
        return {"gear_r2_r5": higher}

    def step(
        self, q: NDArray, qdot: NDArray, extra: dict[str, NDArray], accel: AccelFn, dt: float
    ) -> tuple[NDArray, NDArray, dict[str, NDArray]]:
        """Advance ``(q, qdot)`` by one step of length ``dt`` (s); returns new arrays."""
        r = np.empty((6,) + q.shape)
        r[0] = q
        r[1] = qdot * dt
        r[2:] = extra["gear_r2_r5"]
        predicted = np.tensordot(self.pascal, r, axes=1)
        a = accel(predicted[0], predicted[1] / dt)
        delta = a * (0.5 * dt * dt) - predicted[2]
        corrected = predicted + self.corrector.reshape((6,) + (1,) * q.ndim) * delta
        return corrected[0], corrected[1] / dt, {"gear_r2_r5": corrected[2:]}


class Verlet:
    """Velocity Verlet, second order and symplectic for positional forces.

    With velocity-dependent forces (damping, friction) the acceleration at t + dt is evaluated
    with the half-step velocity v + a dt/2, the usual single-evaluation choice in DEM.
    """

    name = "verlet"
    order = 2

    def init(self, q: NDArray, qdot: NDArray, accel: AccelFn, dt: float) -> dict[str, NDArray]:
        """Store the acceleration at the initial state."""
        return {"verlet_accel": accel(q, qdot)}

    def step(
        self, q: NDArray, qdot: NDArray, extra: dict[str, NDArray], accel: AccelFn, dt: float
    ) -> tuple[NDArray, NDArray, dict[str, NDArray]]:
        """Advance ``(q, qdot)`` by one step of length ``dt`` (s); returns new arrays."""
        a0 = extra["verlet_accel"]
        half = qdot + (0.5 * dt) * a0
        q_new = q + dt * half
        a1 = accel(q_new, half)
        return q_new, half + (0.5 * dt) * a1, {"verlet_accel": a1}


INTEGRATORS = {"gear6": Gear6, "verlet": Verlet}


def get_integrator(name: str | Gear6 | Verlet, **options) -> Gear6 | Verlet:
    """An integrator by name (``"gear6"``, ``"gear6-3/20"``, ``"verlet"``) or an instance as is."""
    if not isinstance(name, str):
        return name
    if name == "gear6-3/20":
        return Gear6(c0=3.0 / 20.0, **options)
    if name not in INTEGRATORS:
        raise InvalidParameterError(f"integrator {name!r} is unknown; choose one of {sorted(INTEGRATORS)}")
    return INTEGRATORS[name](**options)
