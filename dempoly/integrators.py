"""Time integrators: the paper's Gear predictor–corrector and velocity Verlet (docs/design.md §5).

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

from dempoly.checks import is_finite_number
from dempoly.errors import InvalidParameterError

__all__ = [
    "Gear6",
    "Verlet",
    "get_integrator",
    "INTEGRATORS",
    "INTEGRATOR_NAMES",
    "predict",
    "gear_correct",
    "verlet_drift",
    "verlet_kick",
    "step_matrix",
    "stable_step",
]

AccelFn = Callable[[NDArray, NDArray], NDArray]

# Gear6's collocation start (see Gear6.init): sample nodes in units of dt, the inverse of their
# Vandermonde matrix (quartic interpolation) and the number of passes; three gave the fifth order
# on damped and undamped oscillators (validation/test_integrators.py).
_START_NODES = (-2.0, -1.0, 0.0, 1.0, 2.0)
_START_INVERSE = np.linalg.inv(np.vander(np.array(_START_NODES), 5, increasing=True))
START_ITERATIONS = 3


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
    start : {"collocation", "zero"}
        How `init` starts r_3…r_5: from the force function (default; 4·`START_ITERATIONS`
        extra evaluations, once) or at zero (see `init`).
    """

    name = "gear6"
    order = 5

    def __init__(self, c0: float = 3.0 / 16.0, start: str = "collocation") -> None:
        if c0 not in (3.0 / 16.0, 3.0 / 20.0):
            raise InvalidParameterError(f"Gear6 c0 = {c0!r}: use 3/16 (velocity-dependent forces) or 3/20")
        if start not in ("collocation", "zero"):
            raise InvalidParameterError(f"Gear6 start = {start!r}: use 'collocation' or 'zero'")
        self.c0 = c0
        self.start = start
        self.corrector = np.array([c0, 251.0 / 360.0, 1.0, 11.0 / 18.0, 1.0 / 6.0, 1.0 / 60.0])
        self.pascal = np.array([[comb(l, k) for l in range(6)] for k in range(6)], dtype=float)

    def init(
        self,
        q: NDArray,
        qdot: NDArray,
        accel: AccelFn,
        dt: float,
        history: dict[str, NDArray] | None = None,
        new: NDArray | None = None,
    ) -> dict[str, NDArray]:
        """Start the scaled derivatives r_2…r_5 at the state ``(q, qdot)``.

        With ``history`` (an ``extra`` of this integrator) and ``new`` (bool, the shape of ``q``), only
        the entries ``new`` are started (bodies just added): the others keep their history, and move along
        their own predictor polynomial while the new ones are sampled; only the new entries of
        ``accel``'s result are read, so it may leave the others out (`Simulation.add_body` evaluates the
        new bodies' contacts only).

        r_2 = a dt²/2 from one evaluation. With ``start="collocation"`` (default) the third to
        fifth derivatives come from the force function: the start trajectory is the Taylor
        polynomial q(t) = Σ_k q⁽ᵏ⁾ tᵏ/k!, the acceleration is sampled on it at t = ±dt, ±2dt and
        interpolated by a quartic through these and a(0), whose derivatives a′, a″, a‴ at t = 0
        give q‴, q⁗, q⁽⁵⁾; this is repeated `START_ITERATIONS` times, each pass gaining one power
        of dt. ``start="zero"`` sets r_3…r_5 = 0, a start-up error that limits the observed
        order to 4 on an undamped and to 2 on a damped oscillator.

        The samples are not committed: a force with history (the tangential spring) enters
        with its value, not its rate, so its contribution to r_3…r_5 is missed. A contact that
        opens within 2 dt of the start gives derivatives of the size Gear builds up itself
        after such an onset.
        """
        a0 = accel(q, qdot)
        higher = np.zeros((4,) + q.shape)
        higher[0] = a0 * (0.5 * dt * dt)
        if history is not None:
            higher = np.where(new, higher, history["gear_r2_r5"])
        if self.start == "zero":
            return {"gear_r2_r5": higher}
        # a(k dt) = Σ_m c_m k^m with c_m = a⁽ᵐ⁾ dt^m / m!, hence r_{m+2} = c_m dt² / ((m+1)(m+2))
        scale = np.array([dt * dt / ((m + 1) * (m + 2)) for m in (1, 2, 3)]).reshape((3,) + (1,) * q.ndim)
        for _ in range(START_ITERATIONS):
            r = np.concatenate([q[None], (qdot * dt)[None], higher])
            samples = []
            for k in _START_NODES:
                if k == 0.0:
                    samples.append(a0)
                    continue
                # the predictor's Taylor sums for a step k dt: Σ r_l k^l and its rate Σ l r_l k^(l-1) / dt
                powers = k ** np.arange(6)
                q_k = np.tensordot(powers, r, axes=1)
                qdot_k = np.tensordot(np.arange(1, 6) * powers[:5], r[1:], axes=1) / dt
                samples.append(accel(q_k, qdot_k))
            c = np.tensordot(_START_INVERSE[1:4], np.stack(samples), axes=1)
            if history is None:
                higher[1:] = c * scale
            else:
                higher[1:] = np.where(new, c * scale, higher[1:])
        return {"gear_r2_r5": higher}

    def last_accelerations(self, extra: dict[str, NDArray], dt: float) -> NDArray:
        """The accelerations of the last step's correction, 2 r_2 / dt², from ``extra`` (m/s², rad/s²)."""
        return extra["gear_r2_r5"][0] * (2.0 / (dt * dt))

    def step(
        self, q: NDArray, qdot: NDArray, extra: dict[str, NDArray], accel: AccelFn, dt: float, has_aux=False
    ) -> tuple:
        """Advance ``(q, qdot)`` by one step of length ``dt`` (s); returns new arrays ``(q, qdot, extra)``.

        With ``has_aux``, ``accel`` returns ``(qddot, aux)`` and the step returns ``aux`` of its force
        evaluation as a fourth value (the contacts of the step, for the simulation).
        """
        r0, r1 = q, qdot * dt
        r2, r3, r4, r5 = extra["gear_r2_r5"]
        p0, p1, p2, p3, p4, p5 = predict(r0, r1, r2, r3, r4, r5)
        a, aux = _split(accel(p0, p1 / dt), has_aux)
        q1, qdot1, c2, c3, c4, c5 = gear_correct(p0, p1, p2, p3, p4, p5, a, dt, self.corrector)
        out = q1, qdot1, {"gear_r2_r5": np.stack((c2, c3, c4, c5))}
        return (*out, aux) if has_aux else out


def predict(r0, r1, r2, r3, r4, r5):
    """Gear's predictor: r_k^p = Σ_{l>=k} C(l, k) r_l, the Pascal-triangle sums written out.

    Written out, summed left to right, rather than a matrix product: a BLAS product may reorder the sums
    (and multithreads on large arrays, which costs more than it saves), and the compiled engine must do
    the same operations in the same order to stay bit-identical. Works on scalars and arrays alike.
    """
    return (
        r0 + r1 + r2 + r3 + r4 + r5,
        r1 + 2.0 * r2 + 3.0 * r3 + 4.0 * r4 + 5.0 * r5,
        r2 + 3.0 * r3 + 6.0 * r4 + 10.0 * r5,
        r3 + 4.0 * r4 + 10.0 * r5,
        r4 + 5.0 * r5,
        r5,
    )


def gear_correct(p0, p1, p2, p3, p4, p5, a, dt, c):
    """Gear's corrector: r_k = r_k^p + c_k Δ with Δ = a dt²/2 − r_2^p; returns (q, q̇, r_2, …, r_5).

    ``p0…p5`` the predicted scaled derivatives (`predict`), ``a`` the acceleration at the predicted state,
    ``c`` the six corrector coefficients (`Gear6.corrector`). Works on scalars and arrays alike: the
    compiled engine runs it degree of freedom by degree of freedom, `Gear6.step` on arrays.
    """
    delta = a * (0.5 * dt * dt) - p2
    return (
        p0 + c[0] * delta,
        (p1 + c[1] * delta) / dt,
        p2 + c[2] * delta,
        p3 + c[3] * delta,
        p4 + c[4] * delta,
        p5 + c[5] * delta,
    )


def verlet_drift(q, qdot, a0, dt):
    """Velocity Verlet's first half: (q + dt·v_½, v_½ = v + a₀ dt/2, the Euler velocity v + a₀ dt).

    The Euler velocity is where velocity-dependent forces are evaluated (see `Verlet`). Scalars or arrays.
    """
    half = qdot + (0.5 * dt) * a0
    return q + dt * half, half, qdot + dt * a0


def verlet_kick(half, a1, dt):
    """Velocity Verlet's second half: v = v_½ + a₁ dt/2 (scalars or arrays)."""
    return half + (0.5 * dt) * a1


class Verlet:
    """Velocity Verlet, second order, and symplectic for positional forces.

    The acceleration at t + dt is evaluated once, at the new positions and the Euler-predicted
    velocity v + a dt, so that velocity-dependent forces (damping, friction) keep the second
    order: their error is O(dt²) in the acceleration. Evaluating at the half-step velocity
    v + a dt/2 instead, a common DEM shortcut, makes that error O(dt) and the method first order
    on a damped oscillator (measured in validation/test_integrators.py).
    """

    name = "verlet"
    order = 2

    def init(
        self,
        q: NDArray,
        qdot: NDArray,
        accel: AccelFn,
        dt: float,
        history: dict[str, NDArray] | None = None,
        new: NDArray | None = None,
    ) -> dict[str, NDArray]:
        """Store the acceleration at the initial state."""
        a0 = accel(q, qdot)
        if history is not None:  # only the entries ``new`` start (see `Gear6.init`)
            a0 = np.where(new, a0, history["verlet_accel"])
        return {"verlet_accel": a0}

    def last_accelerations(self, extra: dict[str, NDArray], dt: float) -> NDArray:
        """The accelerations of the last step (m/s², rad/s²), kept in ``extra``."""
        return np.asarray(extra["verlet_accel"])

    def step(
        self, q: NDArray, qdot: NDArray, extra: dict[str, NDArray], accel: AccelFn, dt: float, has_aux=False
    ) -> tuple:
        """Advance ``(q, qdot)`` by one step of length ``dt`` (s); returns new arrays (see `Gear6.step`)."""
        q_new, half, euler = verlet_drift(q, qdot, extra["verlet_accel"], dt)
        a1, aux = _split(accel(q_new, euler), has_aux)
        out = q_new, verlet_kick(half, a1, dt), {"verlet_accel": a1}
        return (*out, aux) if has_aux else out


def _split(result, has_aux: bool) -> tuple:
    """``(qddot, aux)`` from what an acceleration function returned."""
    return result if has_aux else (result, None)


INTEGRATORS = {"gear6": Gear6, "verlet": Verlet}
# Every name `get_integrator` takes: the one list that scene files, heaps and the command line offer.
INTEGRATOR_NAMES = ("gear6", "gear6-3/20", "verlet")


def get_integrator(name: str | Gear6 | Verlet, **options) -> Gear6 | Verlet:
    """An integrator by name (``"gear6"``, ``"gear6-3/20"``, ``"verlet"``) or an instance as is."""
    if not isinstance(name, str):
        return name
    if name == "gear6-3/20":
        return Gear6(c0=3.0 / 20.0, **options)
    if name not in INTEGRATORS:
        raise InvalidParameterError(f"integrator {name!r} is unknown; choose one of {list(INTEGRATOR_NAMES)}")
    return INTEGRATORS[name](**options)


# Growth per step of the step matrix's spectral radius tolerated as "stable": Gear's predictor–corrector
# is weakly unstable on an undamped oscillator at any step (ρ − 1 ≈ 1e-9 at ω dt = 0.1, 4e-6 at 0.3 for
# c0 = 3/20), a growth that a million steps turn into e¹; damping of any size removes it.
STABLE_GROWTH = 1e-6


def step_matrix(integrator: Gear6 | Verlet, h: float, zeta: float) -> NDArray[np.float64]:
    """The linear map of one step on the damped oscillator x'' = −ω² x − 2ζω x', in units ω = 1.

    Parameters
    ----------
    integrator : a Gear6 (state r_0…r_5, its corrector coefficients) or Verlet (state x, v, a).
    h : ω·dt, the step in units of 1/ω.
    zeta : damping ratio ζ = c / (2 sqrt(k m)).

    The step is written out from the integrators' own formulas: Gear predicts r^p = P r (Pascal
    matrix), evaluates a(r^p_0, r^p_1/h) and corrects r = r^p + c Δ with Δ = a h²/2 − r^p_2, so the
    map is (I + c dᵀ) P with d = (−h²/2, −ζh, −1, 0, 0, 0). Verlet: x₁ = x + h v + h²a/2,
    a₁ = −x₁ − 2ζ(v + h a), v₁ = v + h(a + a₁)/2.
    """
    if isinstance(integrator, Gear6):
        d = np.array([-0.5 * h * h, -zeta * h, -1.0, 0.0, 0.0, 0.0])
        return (np.eye(6) + np.outer(integrator.corrector, d)) @ integrator.pascal
    q1 = np.array([1.0, h, 0.5 * h * h])
    a1 = -q1 - 2.0 * zeta * np.array([0.0, 1.0, h])
    v1 = np.array([0.0, 1.0, 0.5 * h]) + 0.5 * h * a1
    return np.array([q1, v1, a1])


def stable_step(integrator: str | Gear6 | Verlet, zeta: float) -> float:
    """The largest ω·dt for which ``integrator`` is stable on a linear contact of damping ratio ζ.

    The spectral radius of `step_matrix` must stay ≤ 1 + `STABLE_GROWTH` at every step up to it (scanned
    on a fine logarithmic grid from 1e-6, then bisected). Undamped velocity Verlet gives 2; Gear6
    (c0 = 3/16) gives 0.31 at ζ = 0, 0.63 at ζ = 0.05, 0.43 at ζ = 0.14 and 0.081 at ζ = 1; for large ζ
    both fall as 1/ζ (the damping rate c/m = 2ζω sets the step: Gear6 needs dt·c/m ≲ 0.18).
    """
    integ = get_integrator(integrator)
    if not (is_finite_number(zeta) and zeta >= 0):
        raise InvalidParameterError(f"damping ratio zeta must be a finite number >= 0, got {zeta!r}")
    key = (integ.name, float(getattr(integ, "c0", 0.0)), float(zeta))
    if key not in _STABLE_STEPS:
        _STABLE_STEPS[key] = _scan_stable_step(integ, float(zeta))
    return _STABLE_STEPS[key]


# (integrator name, c0, ζ) -> ω dt: a simulation asks again at every add_body (a poured heap: thousands)
_STABLE_STEPS: dict[tuple[str, float, float], float] = {}


def _scan_stable_step(integ: Gear6 | Verlet, zeta: float) -> float:
    def stable(h: float) -> bool:
        return bool(np.max(np.abs(np.linalg.eigvals(step_matrix(integ, h, zeta)))) <= 1.0 + STABLE_GROWTH)

    # from a step small enough for any damping below ~1e5 (Gear: ω dt < 0.18/2ζ); stability at h → 0
    # holds for every consistent scheme, so the first unstable point is bracketed by [0, it]
    grid = np.geomspace(1e-6, 4.0, 331)
    good = 0.0
    for h in grid:
        if not stable(h):
            lo, hi = good, h
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if stable(mid) else (lo, mid)
            return lo
        good = h
    return float(grid[-1])
