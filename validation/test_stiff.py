"""Validation cases `stiff.*` (issue 3, case 7): stiff and extreme parameters.

Every run here either stays stable — bounded energy and the outcome theory predicts — or raises
`SimulationBlowUp` with a message that names the step, the bodies and the cause. A state that turns
non-finite without an exception, or energy that grows past the engine's own threshold unnoticed,
fails the case. Each case keeps a table of its runs with the wall time of each.

Theory
------
A square of side h (or a rectangle) pressed face on into a wall, or into an equal square, by δ has
an overlap A = s·δ (s: the face length) whose centroid lies δ/2 inside the face, so |r| = D/2 − δ/2
(D: the body's extent along the normal) and l = 4|r| = 2(D − δ) for the wall (and the same
2(|r_i| + |r_j|) for two equal squares; docs/design.md §4). With the paper's damping, the depth obeys

    m·δ'' = −Y·s·δ / (2(D − δ)) − γ_n·sqrt(Y·m)·δ',   δ(0) = 0, δ'(0) = v,

m the (reduced) mass, until δ returns to 0 (tensile: no clamp). `scipy.integrate.solve_ivp`
(DOP853, rtol 1e-12) gives the restitution e = −δ'(end)/v, the duration and δ_max. The dimensionless
outcome depends on Y only through δ_max/D ∝ v·sqrt(m/Y)/D, so e is nearly the same for every Y at the
same dt/t_c — which is what `stiff.young` checks, from 1e5 to 1e12 N/m. The overlap check of the engine
(10 % of the smaller polygon) fires once δ_max/D > 0.1: the ODE predicts the impact speed at which
that happens (`stiff.impact`).

Tolerance of e: the damping force jumps by γ_n·sqrt(Y·m)·v when the contact opens and (tensile) when
it closes, both within a step, so every integrator is first order in dt there and the result depends
on where in a step the jumps fall: `e_tolerance` allows one step's damping impulse at each end,
2γ_n·sqrt(Y/m)·dt (0.018 at t_c/50 for the square). `stiff.young` runs three opening phases per Y and
records the convergence with dt/2, dt/4 at Y = 1e7.

Engine: "reference" for these one- and two-body scenes (fastest there); the checks that raise
SimulationBlowUp live in `Simulation`, not in the engines.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import asdict, dataclass

import numpy as np
import shapely
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from dempoly import (
    ContactParams,
    Scene,
    Simulation,
    SimulationBlowUp,
    TimeStepError,
    TimeStepWarning,
    collision_time,
    regular_polygon,
    suggest_dt,
)
from dempoly.scene import DT_SAFE_FRACTION, DT_SUGGEST_FRACTION

ENGINE = "reference"
SIDE = 1e-3  # m, the paper's ~1 mm particles
DENSITY = 5000.0  # kg/m³ (paper)
GAMMA = 0.1  # paper
SPEED = 0.1  # m/s
OVERLAP_LIMIT = 0.1  # Simulation's default max_overlap_fraction
PHASES = (0.1, 0.45, 0.8)  # where in a step the contact opens, as a fraction of one step's travel


def e_tolerance(Y: float, mass: float, dt: float, gamma: float = GAMMA) -> float:
    """Absolute tolerance of the restitution: one step's damping impulse at each end of the contact.

    The damping force γ_n·sqrt(Y·m)·v jumps on when the contact opens and (tensile) off when it closes,
    within a step; an integrator can misplace each jump by up to one step, which changes the exit speed
    by up to γ_n·sqrt(Y/m)·dt·v each time. At t_c/50 on a square that is 2·0.1·sqrt(2)·π/50 = 0.018.
    """
    return 2.0 * gamma * math.sqrt(Y / mass) * dt


def _box(width: float, height: float) -> np.ndarray:
    w, h = 0.5 * width, 0.5 * height
    return np.array([[-w, -h], [w, -h], [w, h], [-w, h]])


# ---------------------------------------------------------------------------------------------------------
# Theory: the one-dimensional contact ODE of the model, written out (module docstring)
# ---------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Theory:
    """Outcome of one contact by the model's law integrated by scipy (SI units)."""

    e: float
    duration: float
    max_depth: float


def contact_ode(mass: float, Y: float, gamma: float, law, speed: float, scale: float) -> Theory:
    """Integrate m·δ'' = −Y·A(δ)/l(δ) − γ·sqrt(Y m)·δ' from δ = 0, δ' = speed until δ = 0 again.

    ``law(δ)`` returns (A in m², l in m); ``scale`` is a length (m) for the absolute tolerance.
    """
    damping = gamma * math.sqrt(Y * mass)

    def rhs(_t, y):
        area, length = law(y[0]) if y[0] > 0 else (0.0, 1.0)
        return [y[1], -(Y * area / length + damping * y[1]) / mass]

    def separated(_t, y):
        return y[0]

    def turning(_t, y):
        return y[1]

    separated.terminal, separated.direction = True, -1
    turning.direction = -1
    # Free flight to a hair inside first, so that the exit event is not met at t = 0.
    t0 = 1e-9 * scale / speed
    horizon = 1e3 * scale / speed
    sol = solve_ivp(
        rhs,
        (t0, horizon),
        [speed * t0, speed],
        method="DOP853",
        rtol=1e-12,
        atol=[1e-15 * scale, 1e-15 * speed],
        events=[separated, turning],
    )
    if sol.status != 1:
        raise RuntimeError(f"the contact ODE did not end: {sol.message}")
    return Theory(
        e=-float(sol.y_events[0][0][1]) / speed,
        duration=float(sol.t_events[0][0]),
        max_depth=float(sol.y_events[1][0][0]),
    )


def flat_law(face: float, extent: float):
    """A = s·δ, l = 2(D − δ): a face of length s pressed flat into a wall (body extent D along n)."""
    return lambda d: (face * d, 2.0 * (extent - d))


# ---------------------------------------------------------------------------------------------------------
# Measurement: one collision, whatever happens
# ---------------------------------------------------------------------------------------------------------


@dataclass
class Run:
    """What one simulated collision did (SI units); ``outcome`` is one of

    "rebound", "blow-up" (SimulationBlowUp raised: ``cause`` and ``message``), "silent non-finite"
    (NaN or inf without an exception), "tunnelled" (no contact was ever seen), "no separation"
    (still in contact when the step budget ran out).
    """

    outcome: str
    e: float | None
    max_depth: float
    steps: int
    dt: float
    wall_time_s: float
    cause: str | None = None
    message: str | None = None
    energy_ratio: float | None = None
    contact_steps: int = 0

    def row(self, **more) -> dict:
        return {**more, **asdict(self)}


def _depth_wall(sim: Simulation, body: int = 0) -> float:
    """Depth (m) of a body's lowest vertex below the wall face y = 0."""
    m = sim.model
    world = m.body_world_vertices(sim.state.q)[body, : m.counts[body]]
    return float(-world[:, 1].min())


def _gap_pair(sim: Simulation) -> float:
    """Overlap depth (m) along x of body 0 (left) into body 1 (right): max x of 0 minus min x of 1."""
    m = sim.model
    world = m.body_world_vertices(sim.state.q)
    return float(world[0, : m.counts[0], 0].max() - world[1, : m.counts[1], 0].min())


def _energy(sim: Simulation) -> float:
    return sim.kinetic_energy() + sim.potential_energy()


def simulate(scene: Scene, dt: float, depth, speed_of, max_steps: int, **options) -> Run:
    """Step until the bodies separate after a contact, raise, or ``max_steps`` pass.

    ``depth(sim)``: the overlap depth (m, > 0 in contact); ``speed_of(sim)``: the separation speed
    (m/s, > 0 when separating). The first-step energy is the reference for ``energy_ratio``.
    """
    start = time.perf_counter()
    sim = Simulation(scene, dt, engine=ENGINE, dt_check="ignore", **options)
    e0 = _energy(sim)
    v0 = -speed_of(sim)
    touched, deepest, steps, seen = False, 0.0, 0, 0
    try:
        for steps in range(1, max_steps + 1):
            sim.step()
            if not (np.isfinite(sim.state.q).all() and np.isfinite(sim.state.qdot).all()):
                return Run("silent non-finite", None, deepest, steps, dt, time.perf_counter() - start)
            seen += sim.contacts()["i"].size > 0
            d = depth(sim)
            deepest = max(deepest, d)
            touched |= d > 0.0
            if touched and d < 0.0 and speed_of(sim) > 0.0:
                return Run(
                    "rebound",
                    speed_of(sim) / v0,
                    deepest,
                    steps,
                    dt,
                    time.perf_counter() - start,
                    energy_ratio=_energy(sim) / e0,
                    contact_steps=seen,
                )
    except SimulationBlowUp as error:
        wall = time.perf_counter() - start
        return Run(
            "blow-up", None, deepest, error.step, dt, wall, error.cause, str(error), contact_steps=seen
        )
    # Past the obstacle without a single contact: it was jumped over between two steps.
    outcome = "tunnelled" if seen == 0 else "no separation"
    wall = time.perf_counter() - start
    return Run(outcome, None, deepest, steps, dt, wall, energy_ratio=_energy(sim) / e0, contact_steps=seen)


def square_on_wall(
    Y: float,
    speed: float,
    gamma: float = GAMMA,
    fraction: float | None = None,
    wall_depth: float = 5 * SIDE,
    side: float = SIDE,
    width: float | None = None,
    phase: float = 0.37,
) -> tuple[Scene, float, float]:
    """A box (side × width, default square) face down onto a wall at ``speed``; no gravity, no rotation.

    Returns (scene, dt, mass); dt = suggest_dt(scene) unless ``fraction`` of collision_time is given.
    The box starts ``phase``·speed·dt above the wall, so that the contact opens within the first step.
    """
    width = side if width is None else width
    scene = Scene(gravity=(0.0, 0.0), params=ContactParams(Y=Y, gamma_n=gamma))
    scene.add_wall(_box(40 * max(side, width), wall_depth) + [0.0, -0.5 * wall_depth])
    scene.add_body(
        _box(width, side), (0.0, 0.5 * side), velocity=(0.0, -speed), rotation=False, density=DENSITY
    )
    dt = suggest_dt(scene) if fraction is None else fraction * collision_time(scene)
    scene.bodies[0].position[1] += phase * speed * dt
    return scene, dt, scene.bodies[0].mass


def _wall_run(scene: Scene, dt: float, max_steps: int = 400, **options) -> Run:
    return simulate(scene, dt, _depth_wall, lambda sim: float(sim.state.velocity[0, 1]), max_steps, **options)


def _table_figure(x, series: dict, xlabel: str, ylabel: str, logx: bool = True, hline=None):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for label, (xs, ys, style) in series.items():
        ax.plot(xs, ys, style, label=label)
    if hline is not None:
        ax.axhline(hline[0], color="k", ls="--", lw=0.8, label=hline[1])
    if logx:
        ax.set_xscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=8)
    return fig


# ---------------------------------------------------------------------------------------------------------
# stiff.young
# ---------------------------------------------------------------------------------------------------------


def test_stiff_young(report, mode):
    moduli = [1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12]
    with report.case(
        "stiff.young",
        setup=f"a {SIDE * 1e3:g} mm square (ρ = {DENSITY:g} kg/m³) face down onto a wall at {SPEED} m/s, "
        f"γ_n = {GAMMA}, no gravity, rotation locked; Y = 1e5..1e12 N/m, dt = suggest_dt(scene) "
        f"(t_c/50), the contact opening at {PHASES} of a step; convergence at Y = 1e7 with dt/2, dt/4",
        theory="restitution e, duration and δ_max from the contact ODE (module docstring); each run must "
        "rebound with e within the tolerance and energy below the start (damped), or raise when the ODE's "
        "δ_max/D exceeds the 10 % overlap limit",
    ) as case:
        rows, ok, worst = [], True, 0.0
        for Y in moduli:
            for phase in PHASES:
                scene, dt, mass = square_on_wall(Y, SPEED, phase=phase)
                theory = contact_ode(mass, Y, GAMMA, flat_law(SIDE, SIDE), SPEED, SIDE)
                run = _wall_run(scene, dt)
                tolerance = e_tolerance(Y, mass, dt)
                if theory.max_depth / SIDE > OVERLAP_LIMIT:
                    good = run.outcome == "blow-up" and run.cause == "overlap"
                else:
                    good = (
                        run.outcome == "rebound"
                        and abs(run.e - theory.e) <= tolerance
                        and run.energy_ratio <= 1.0
                    )
                    worst = max(worst, abs(run.e - theory.e) / tolerance)
                ok &= good
                rows.append(
                    run.row(
                        Y=Y,
                        phase=phase,
                        e_theory=theory.e,
                        e_tolerance=tolerance,
                        depth_theory_over_D=theory.max_depth / SIDE,
                        depth_over_D=run.max_depth / SIDE,
                        steps_per_contact=theory.duration / dt,
                        ok=good,
                    )
                )
        convergence = []
        for divisor in (1, 2, 4):
            scene, dt, mass = square_on_wall(1e7, SPEED, fraction=DT_SUGGEST_FRACTION / divisor)
            run = _wall_run(scene, dt, max_steps=400 * divisor)
            theory = contact_ode(mass, 1e7, GAMMA, flat_law(SIDE, SIDE), SPEED, SIDE)
            convergence.append({"dt": dt, "t_c_over_dt": theory.duration / dt, "e_error": run.e - theory.e})
        fig = _table_figure(
            None,
            {
                f"phase {p}": (moduli, [abs(r["e"] - r["e_theory"]) for r in rows if r["phase"] == p], "o-")
                for p in PHASES
            },
            "Young modulus Y (N/m)",
            "|e − e_ODE| at dt = suggest_dt",
            hline=(rows[0]["e_tolerance"], "tolerance (one damping impulse per end)"),
        )
        fig.axes[0].set_yscale("log")
        case.record(
            measured=worst,
            expected="<= 1 (|e − e_ODE| / tolerance)",
            tolerance=1.0,
            passed=ok,
            details={
                "why": "e_tolerance: one step's damping impulse at each end of the contact, "
                r"$2 \gamma_n \sqrt{Y/m} \, \Delta t$ (module docstring); the convergence shows the first "
                r"order in $\Delta t$",
                "table": rows,
                "convergence": convergence,
            },
        )
        case.figure(fig, "stiff_young")
    assert case.passed, case.summary


# ---------------------------------------------------------------------------------------------------------
# stiff.impact
# ---------------------------------------------------------------------------------------------------------


def _predicted_limit(mass: float, Y: float) -> float:
    """Impact speed (m/s) at which the ODE's δ_max reaches OVERLAP_LIMIT·D."""
    law = flat_law(SIDE, SIDE)
    return brentq(
        lambda v: contact_ode(mass, Y, GAMMA, law, v, SIDE).max_depth / SIDE - OVERLAP_LIMIT,
        0.1,
        100.0,
        xtol=1e-10,
        rtol=1e-10,
    )


def test_stiff_impact(report, mode):
    Y = 1e7
    with report.case(
        "stiff.impact",
        setup=f"the square of stiff.young at Y = {Y:g} N/m, dt = suggest_dt, impact speeds from 1e-3 to "
        "1e3 times the blow-up limit; the limit measured by bisection on the speed (SimulationBlowUp with "
        "cause 'overlap' or not). A 1 mm thin wall at 1e3 times the limit shows tunnelling.",
        theory="the ODE's δ_max/D = 0.1 gives the limit speed; below it a rebound with the ODE's e (which "
        "changes with v through l(δ)), above it SimulationBlowUp naming 'overlap', the step and the bodies",
    ) as case:
        scene, dt, mass = square_on_wall(Y, SPEED)
        predicted = _predicted_limit(mass, Y)
        lo, hi = 0.5 * predicted, 2.0 * predicted
        bisection = []
        for _ in range(14 if mode == "quick" else 30):
            mid = 0.5 * (lo + hi)
            run = _wall_run(square_on_wall(Y, mid)[0], dt)
            bisection.append({"speed": mid, "outcome": run.outcome, "cause": run.cause})
            if run.outcome == "blow-up":
                hi = mid
            else:
                lo = mid
        measured = 0.5 * (lo + hi)
        # The depth is checked at the predicted states of the steps only: near δ_max it is flat,
        # δ = δ_max(1 − (ω t)²/2), so a step can miss the peak by up to ~(ω dt/2)²/2 = (π/100)²/2 of δ_max
        # (t_c = π/ω = 50 dt), and the limit speed (∝ δ_max) by as much; plus the damping impulse
        # misplaced at the opening, γ_n·sqrt(Y/m)·dt of the speed (half of e_tolerance).
        tolerance = 0.5 * (math.pi / 100.0) ** 2 + 0.5 * e_tolerance(Y, mass, dt)
        rows, ok = [], True
        factors = [1e-3, 0.1, 0.5, 0.9, 0.99, 1.01, 1.1, 2.0, 10.0, 100.0, 1000.0]
        for factor in factors:
            v = factor * predicted
            run = _wall_run(square_on_wall(Y, v, wall_depth=1.0)[0], dt)
            if factor < 1.0 - tolerance:
                theory = contact_ode(mass, Y, GAMMA, flat_law(SIDE, SIDE), v, SIDE)
                good = run.outcome == "rebound" and abs(run.e - theory.e) <= e_tolerance(Y, mass, dt)
                e_theory = theory.e
            elif factor > 1.0 + tolerance:
                good = (
                    run.outcome == "blow-up"
                    and run.cause == "overlap"
                    and "overlap" in run.message
                    and f"step {run.steps}" in run.message
                    and "body 0 and wall 0" in run.message
                )
                e_theory = None
            else:
                good, e_theory = run.outcome in ("rebound", "blow-up"), None
            ok &= good
            rows.append(run.row(speed=v, over_limit=factor, e_theory=e_theory, ok=good))
        # Observation, not part of the verdict: a body faster than (its size + the wall's)/dt jumps
        # over a thin wall between two steps and is never seen in contact.
        thin = _wall_run(square_on_wall(Y, 1000.0 * predicted, wall_depth=SIDE)[0], dt)
        rebounds = [r for r in rows if r["outcome"] == "rebound"]
        blow_ups = [r for r in rows if r["outcome"] == "blow-up"]
        fig = _table_figure(
            None,
            {
                "dempoly δ_max/D, rebound": (
                    [r["speed"] for r in rebounds],
                    [r["max_depth"] / SIDE for r in rebounds],
                    "o",
                ),
                "dempoly: SimulationBlowUp (overlap)": (
                    [r["speed"] for r in blow_ups],
                    [OVERLAP_LIMIT] * len(blow_ups),
                    "rx",
                ),
                "ODE δ_max/D": (
                    [r["speed"] for r in rebounds],
                    [
                        contact_ode(mass, Y, GAMMA, flat_law(SIDE, SIDE), r["speed"], SIDE).max_depth / SIDE
                        for r in rebounds
                    ],
                    "k:",
                ),
            },
            "impact speed (m/s)",
            "largest overlap depth / side",
            hline=(OVERLAP_LIMIT, "max_overlap_fraction"),
        )
        fig.axes[0].set_yscale("log")
        case.record(
            measured=measured,
            expected=predicted,
            tolerance=tolerance,
            passed=ok and abs(measured / predicted - 1.0) <= tolerance,
            details={
                "why": r"the overlap is checked at the steps only: $(\omega \Delta t / 2)^2 / 2$ of "
                r"$\delta_{max}$ (flat peak), plus one step's damping impulse at the opening, "
                r"$\gamma_n \sqrt{Y/m} \, \Delta t$",
                "limit_relative_error": measured / predicted - 1.0,
                "table": rows,
                "bisection": bisection,
                "tunnelling_observation": thin.row(
                    speed=1000.0 * predicted,
                    note="1 mm wall: v·dt = %.3g mm per step > side + wall; no overlap is ever seen and no "
                    "error is raised (an explicit DEM without a speed/CFL check cannot see it)"
                    % (1000.0 * predicted * dt * 1e3),
                ),
            },
        )
        case.figure(fig, "stiff_impact")
    assert case.passed, case.summary


# ---------------------------------------------------------------------------------------------------------
# stiff.mass_ratio
# ---------------------------------------------------------------------------------------------------------


def _pair_scene(densities: tuple[float, float], velocities: tuple[float, float], phase: float):
    """Two 1 mm squares face to face along x (0 left, 1 right); no gravity, rotation locked."""
    scene = Scene(gravity=(0.0, 0.0), params=ContactParams(Y=1e7, gamma_n=GAMMA))
    for k, (rho, v) in enumerate(zip(densities, velocities, strict=True)):
        scene.add_body(_box(SIDE, SIDE), (k * SIDE, 0.0), velocity=(v, 0.0), rotation=False, density=rho)
    dt = suggest_dt(scene)
    scene.bodies[1].position[0] += phase * abs(velocities[0] - velocities[1]) * dt
    return scene, dt


def test_stiff_mass_ratio(report, mode):
    ratio = 1e4
    with report.case(
        "stiff.mass_ratio",
        setup=f"two 1 mm squares face to face, densities {DENSITY:g} and {DENSITY * ratio:g} kg/m³ (mass "
        f"ratio 1:{ratio:g}), relative speed {SPEED} m/s: the light one onto the heavy one at rest, and "
        "the heavy one onto the light one; no gravity, rotation locked, dt = suggest_dt",
        theory="the relative motion is the contact ODE with the reduced mass m1 m2/(m1 + m2); velocities "
        "after: v1' = v1 − (1 + e) m2 (v1 − v2)/(m1 + m2), v2' = v2 + (1 + e) m1 (v1 − v2)/(m1 + m2); the "
        "forces on the two bodies are opposite, so the total momentum is conserved to rounding",
    ) as case:
        rows, ok = [], True
        for label, densities, velocities in (
            ("light onto heavy", (DENSITY, DENSITY * ratio), (SPEED, 0.0)),
            ("heavy onto light", (DENSITY * ratio, DENSITY), (SPEED, 0.0)),
        ):
            scene, dt = _pair_scene(densities, velocities, phase=0.37)
            m1, m2 = (b.mass for b in scene.bodies)
            m_red = m1 * m2 / (m1 + m2)
            theory = contact_ode(m_red, 1e7, GAMMA, flat_law(SIDE, SIDE), SPEED, SIDE)
            start = time.perf_counter()
            sim = Simulation(scene, dt, engine=ENGINE)
            p0 = m1 * velocities[0] + m2 * velocities[1]
            seen, outcome, message = False, "no separation", None
            try:
                for _ in range(2000):
                    sim.step()
                    if not np.isfinite(sim.state.qdot).all():
                        outcome = "silent non-finite"
                        break
                    touching = sim.contacts()["i"].size > 0
                    seen |= touching
                    if seen and not touching and _gap_pair(sim) < 0:
                        outcome = "rebound"
                        break
            except SimulationBlowUp as error:
                outcome, message = "blow-up", str(error)
            v1, v2 = sim.state.velocity[:, 0]
            e = (v2 - v1) / (velocities[0] - velocities[1])
            expected = (
                velocities[0] - (1 + theory.e) * m2 * (velocities[0] - velocities[1]) / (m1 + m2),
                velocities[1] + (1 + theory.e) * m1 * (velocities[0] - velocities[1]) / (m1 + m2),
            )
            momentum_error = abs(m1 * v1 + m2 * v2 - p0) / (m1 * abs(velocities[0]) + m2 * abs(velocities[1]))
            tolerance = e_tolerance(1e7, m_red, dt)
            good = outcome == "rebound" and abs(e - theory.e) <= tolerance and momentum_error <= 1e-12
            ok &= good
            rows.append(
                {
                    "run": label,
                    "outcome": outcome,
                    "message": message,
                    "e": e,
                    "e_theory": theory.e,
                    "e_tolerance": tolerance,
                    "velocities": [v1, v2],
                    "velocities_theory": list(expected),
                    "momentum_relative_error": momentum_error,
                    "steps": sim.state.step,
                    "dt": dt,
                    "steps_per_contact": theory.duration / dt,
                    "wall_time_s": time.perf_counter() - start,
                    "ok": good,
                }
            )
        case.record(
            measured={r["run"]: r["e"] for r in rows},
            expected={r["run"]: r["e_theory"] for r in rows},
            tolerance={"e": rows[0]["e_tolerance"], "momentum": 1e-12},
            passed=ok,
            details={
                "why": "e: one damping impulse per end (e_tolerance with the reduced mass); momentum: the "
                r"Gear corrector is linear in the accelerations and $m_1 a_1 = -m_2 a_2$, so only rounding "
                "remains",
                "table": rows,
            },
        )
    assert case.passed, case.summary


# ---------------------------------------------------------------------------------------------------------
# stiff.needle
# ---------------------------------------------------------------------------------------------------------


def test_stiff_needle(report, mode):
    length, width = SIDE, SIDE / 20.0
    with report.case(
        "stiff.needle",
        setup=f"a needle {length * 1e3:g} mm × {width * 1e3:g} mm (aspect ratio 20) onto a wall at {SPEED} "
        "m/s, no gravity, dt = suggest_dt: (a) flat, rotation locked; (b) end on, rotation locked; "
        "(c) tilted by 10°, corner first, free to turn, μ = 0.3",
        theory="(a) the contact ODE with s = 1 mm, D = 0.05 mm; (b) s = 0.05 mm, D = 1 mm (softer: many "
        "more steps per contact at the same dt); (c) no closed form: a dissipative contact, so the "
        "kinetic energy never exceeds its value at the start",
    ) as case:
        rows, ok = [], True
        for label, face, extent, w, h in (
            ("flat", length, width, length, width),
            ("end on", width, length, width, length),
        ):
            scene = Scene(gravity=(0.0, 0.0), params=ContactParams(Y=1e7, gamma_n=GAMMA))
            scene.add_wall(_box(40 * SIDE, 5 * SIDE) + [0.0, -2.5 * SIDE])
            scene.add_body(
                _box(w, h), (0.0, 0.5 * h), velocity=(0.0, -SPEED), rotation=False, density=DENSITY
            )
            dt = suggest_dt(scene)
            scene.bodies[0].position[1] += 0.37 * SPEED * dt
            mass = scene.bodies[0].mass
            theory = contact_ode(mass, 1e7, GAMMA, flat_law(face, extent), SPEED, extent)
            run = _wall_run(scene, dt, max_steps=int(2 * theory.duration / dt) + 50)
            tolerance = e_tolerance(1e7, mass, dt)
            good = run.outcome == "rebound" and abs(run.e - theory.e) <= tolerance and run.energy_ratio <= 1
            ok &= good
            rows.append(
                run.row(
                    run_name=label,
                    e_theory=theory.e,
                    e_tolerance=tolerance,
                    steps_per_contact=theory.duration / dt,
                    ok=good,
                )
            )
        scene = Scene(gravity=(0.0, 0.0), params=ContactParams(Y=1e7, gamma_n=GAMMA, mu=0.3))
        scene.add_wall(_box(40 * SIDE, 5 * SIDE) + [0.0, -2.5 * SIDE])
        tilt = math.radians(10.0)
        lowest = 0.5 * length * math.sin(tilt) + 0.5 * width * math.cos(tilt)
        scene.add_body(
            _box(length, width), (0.0, lowest), angle=tilt, velocity=(0.0, -SPEED), density=DENSITY
        )
        dt = suggest_dt(scene)
        scene.bodies[0].position[1] += 0.37 * SPEED * dt
        # The corner lands, the needle turns about it and its face comes down: one long contact. Watch
        # the kinetic energy (no gravity: all of the mechanical energy) at every step.
        steps = 1500 if mode == "quick" else 6000
        start = time.perf_counter()
        sim = Simulation(scene, dt, engine=ENGINE)
        ke0, highest, outcome, cause = sim.kinetic_energy(), 0.0, "stable", None
        try:
            for _ in range(steps):
                sim.step()
                if not np.isfinite(sim.state.qdot).all():
                    outcome = "silent non-finite"
                    break
                highest = max(highest, sim.kinetic_energy() / ke0)
        except SimulationBlowUp as error:
            outcome, cause = "blow-up", error.cause
        good = outcome == "stable" and highest <= 1.0
        ok &= good
        rows.append(
            {
                "run_name": "tilted, free",
                "outcome": outcome,
                "cause": cause,
                "steps": steps,
                "dt": dt,
                "largest_kinetic_energy_over_start": highest,
                "final_kinetic_energy_over_start": sim.kinetic_energy() / ke0,
                "omega_end": float(sim.state.omega[0]),
                "wall_time_s": time.perf_counter() - start,
                "ok": good,
            }
        )
        case.record(
            measured={r["run_name"]: r.get("e", r.get("largest_kinetic_energy_over_start")) for r in rows},
            expected={r["run_name"]: r.get("e_theory", "<= 1 (kinetic energy / start)") for r in rows},
            tolerance={r["run_name"]: r.get("e_tolerance", 0.0) for r in rows},
            passed=ok,
            details={"why": "e_tolerance (module docstring); (c) dissipation only", "table": rows},
        )
    assert case.passed, case.summary


# ---------------------------------------------------------------------------------------------------------
# stiff.ngon256
# ---------------------------------------------------------------------------------------------------------


def _ngon_law(polygon: np.ndarray):
    """A(δ) and l(δ) of two copies of ``polygon`` (centroid at the origin) whose centres are
    2R − δ apart along x (R: the extent along +x), from shapely: O's area and its centroid's lever arms."""
    reach = float(polygon[:, 0].max())
    left = shapely.Polygon(polygon)

    def law(delta: float):
        d = 2.0 * reach - delta
        o = left.intersection(shapely.Polygon(polygon + [d, 0.0]))
        if o.area <= 0.0:
            return 0.0, 1.0
        c = np.array(o.centroid.coords[0])
        return o.area, 2.0 * (float(np.hypot(*c)) + float(np.hypot(*(c - [d, 0.0]))))

    return law, reach


def test_stiff_ngon256(report, mode):
    radius = 0.5 * SIDE
    polygon = regular_polygon(256, radius)
    speeds = (0.01, 0.1, 1.0)
    with report.case(
        "stiff.ngon256",
        setup=f"two 256-gons of radius {radius * 1e3:g} mm (a vertex on the line of centres) head on at "
        f"relative speeds {speeds} m/s, γ_n = {GAMMA}, no gravity, free to turn, dt = suggest_dt(scene)",
        theory="the contact ODE with the reduced mass and A(δ), l(δ) = 2(|r_i| + |r_j|) of the actual "
        "polygons (shapely), integrated by scipy: nearly round, F ∝ δ^1.5 once δ exceeds the sagitta "
        "R(1 − cos(π/256)) = 7.5e-5 R; by symmetry no torque (ω stays 0 to rounding)",
    ) as case:
        law, reach = _ngon_law(polygon)
        rows, ok = [], True
        for v in speeds:
            scene = Scene(gravity=(0.0, 0.0), params=ContactParams(Y=1e7, gamma_n=GAMMA))
            scene.add_body(polygon, (0.0, 0.0), velocity=(0.5 * v, 0.0), density=DENSITY)
            scene.add_body(polygon, (2.0 * reach, 0.0), velocity=(-0.5 * v, 0.0), density=DENSITY)
            dt = suggest_dt(scene)
            scene.bodies[1].position[0] += 0.37 * v * dt
            m_red = 0.5 * scene.bodies[0].mass
            theory = contact_ode(m_red, 1e7, GAMMA, law, v, radius)
            run = simulate(
                scene,
                dt,
                _gap_pair,
                lambda sim: float(sim.state.velocity[1, 0] - sim.state.velocity[0, 0]),
                int(3 * theory.duration / dt) + 50,
            )
            tolerance = e_tolerance(1e7, m_red, dt)
            good = run.outcome == "rebound" and abs(run.e - theory.e) <= tolerance and run.energy_ratio <= 1.0
            ok &= good
            rows.append(
                run.row(
                    speed=v,
                    e_theory=theory.e,
                    e_tolerance=tolerance,
                    depth_theory=theory.max_depth,
                    steps_per_contact=theory.duration / dt,
                    collision_time_estimate=collision_time(scene),
                    contact_time=theory.duration,
                    ok=good,
                )
            )
        case.record(
            measured={r["speed"]: r["e"] for r in rows},
            expected={r["speed"]: r["e_theory"] for r in rows},
            tolerance={r["speed"]: r["e_tolerance"] for r in rows},
            passed=ok,
            details={
                "why": r"e_tolerance with the reduced mass (module docstring); large here because $\Delta t$ "
                "is large: collision_time assumes a flat face as long as the longest edge (12 µm), while the "
                r"rounded contact spans many edges and is stiffer, so $t_c / \Delta t$ is well below 50 "
                "(steps_per_contact)",
                "table": rows,
            },
        )
    assert case.passed, case.summary


# ---------------------------------------------------------------------------------------------------------
# stiff.scale
# ---------------------------------------------------------------------------------------------------------


def _oblique_scene(scale: float) -> tuple[Scene, float]:
    """Two 12-gons of diameter ``scale`` (m) in an oblique, spinning, frictional collision; no gravity.

    Lengths scale with ``scale``, speeds do not, angular velocities go as 1/scale, so the model's
    trajectories are similar: x(t) = scale·X(t/scale) (module docstring of this case).
    """
    scene = Scene(gravity=(0.0, 0.0), params=ContactParams(Y=1e7, gamma_n=GAMMA, mu=0.5))
    r = 0.5 * scale
    scene.add_body(
        regular_polygon(12, r, 0.1),
        (0.0, 0.0),
        velocity=(SPEED, 0.3 * SPEED),
        omega=40.0 * SPEED / scale,
        density=DENSITY,
    )
    scene.add_body(
        regular_polygon(12, r, 0.25),
        (1.93 * r, 0.52 * r),
        velocity=(-0.2 * SPEED, 0.0),
        omega=-10.0 * SPEED / scale,
        density=DENSITY,
    )
    return scene, suggest_dt(scene)


def _normalized_run(scale: float, steps: int, perturb: float = 0.0, seed: int = 0) -> np.ndarray:
    scene, dt = _oblique_scene(scale)
    if perturb:
        # Every input moved by up to ``perturb`` relative: the sensitivity of the run to rounding.
        rng = np.random.default_rng(seed)
        for b in scene.bodies:
            b.position = b.position * (1 + perturb * rng.uniform(-1, 1, 2))
            b.velocity = b.velocity * (1 + perturb * rng.uniform(-1, 1, 2))
            b.omega *= 1 + perturb * rng.uniform(-1, 1)
        dt *= 1 + perturb * rng.uniform(-1, 1)
    sim = Simulation(scene, dt, engine=ENGINE)
    sim.run(steps=steps)
    s = sim.state
    return np.concatenate([s.position.ravel() / scale, s.angle, s.velocity.ravel(), s.omega * scale])


def test_stiff_scale(report, mode):
    steps = 200
    with report.case(
        "stiff.scale",
        setup=f"the same oblique, spinning collision of two 12-gons with friction (μ = 0.5), {steps} steps "
        "of suggest_dt, at diameters 1 mm, 2^-10 mm (0.98 µm), 2^7 mm (12.8 cm), 1 µm and 10 cm",
        theory="with Y, ρ, thickness, γ_n, μ, k_t fixed and no gravity, x → λx, t → λt, v → v, ω → ω/λ maps "
        "solutions onto solutions (m ∝ λ², F ∝ λ, I ∝ λ⁴, τ ∝ λ²), and suggest_dt ∝ λ. For λ a power of "
        "two every floating-point operation scales exactly, so the normalized run must be bit-identical: "
        "any absolute tolerance or underflow in the code would show. For λ = 1e-3 and 100 the inputs "
        "round differently, so the runs differ like runs perturbed by ~ε",
    ) as case:
        reference = _normalized_run(SIDE, steps)
        sensitivity = max(
            float(
                np.max(np.abs(_normalized_run(SIDE, steps, 2 * EPS_REL, seed) - reference) / _norm(reference))
            )
            for seed in range(3)
        )
        tolerance = max(10.0 * sensitivity, 1e-13)
        rows, ok = [], True
        for label, scale, exact in (
            ("2^-10 mm", SIDE * 2.0**-10, True),
            ("2^7 mm", SIDE * 2.0**7, True),
            ("1 µm", 1e-6, False),
            ("10 cm", 0.1, False),
        ):
            start = time.perf_counter()
            run = _normalized_run(scale, steps)
            difference = float(np.max(np.abs(run - reference) / _norm(reference)))
            good = bool(np.array_equal(run, reference)) if exact else difference <= tolerance
            ok &= good
            rows.append(
                {
                    "size": label,
                    "diameter_m": scale,
                    "bit_identical": bool(np.array_equal(run, reference)),
                    "largest_relative_difference": difference,
                    "expected": "bit-identical" if exact else f"<= {tolerance:.3g}",
                    "wall_time_s": time.perf_counter() - start,
                    "ok": good,
                }
            )
        case.record(
            measured={r["size"]: r["largest_relative_difference"] for r in rows},
            expected={r["size"]: r["expected"] for r in rows},
            tolerance=tolerance,
            passed=ok,
            details={
                "why": "powers of two: exact; otherwise 10 × the largest change of the normalized state "
                r"caused by perturbing every input by $2\varepsilon$ relative (3 draws), the effect of "
                "rounding the "
                "scaled inputs",
                "sensitivity_to_2eps": sensitivity,
                "table": rows,
            },
        )
    assert case.passed, case.summary


EPS_REL = float(np.finfo(float).eps)


def _norm(state: np.ndarray) -> np.ndarray:
    """Per-component scale for relative differences of a normalized state (positions/size, angles,
    velocities, ω·size for n bodies): 1, 1, SPEED, SPEED."""
    n = len(state) // 6
    return np.concatenate([np.full(3 * n, 1.0), np.full(3 * n, SPEED)])


# ---------------------------------------------------------------------------------------------------------
# stiff.dt
# ---------------------------------------------------------------------------------------------------------


def gear6_radius(omega_dt: float, eta_dt: float, c0: float = 3.0 / 16.0) -> float:
    """Spectral radius of Gear's six-value step on y'' = −ω² y − 2η y' (docs/design.md §5).

    Scaled derivatives r_k = dt^k/k!·y^(k); predict r^p = Pascal·r; Δ = a dt²/2 − r^p_2 with
    a dt²/2 = −(ω dt)²/2·r^p_0 − η dt·r^p_1; correct r = r^p + c·Δ.
    """
    pascal = np.array([[math.comb(j, k) for j in range(6)] for k in range(6)], dtype=float)
    c = np.array([c0, 251.0 / 360.0, 1.0, 11.0 / 18.0, 1.0 / 6.0, 1.0 / 60.0])
    g = np.array([-0.5 * omega_dt**2, -eta_dt, -1.0, 0.0, 0.0, 0.0])
    return float(max(abs(np.linalg.eigvals((np.eye(6) + np.outer(c, g)) @ pascal))))


def test_stiff_dt(report, mode):
    fractions = [1 / 50, 1 / 15, 1 / 12, 1 / 10, 1 / 8, 1 / 7, 1 / 6, 1 / 5, 1 / 4, 1 / 3, 1 / 2, 1.0, 2.0]
    steps = 400 if mode == "quick" else 2000
    with report.case(
        "stiff.dt",
        setup=f"a 1 mm square resting on a wall under gravity (γ_n = {GAMMA}, rotation locked), released "
        f"half-way to its equilibrium depth; dt = f·t_c (t_c = collision_time) for f = 1/50 .. 2, "
        f"{steps} steps; Simulation built with dt_check='warn' and with 'raise'",
        theory="the resting contact is the linear oscillator y'' = −ω² y − 2η y' with ω = π/t_c, "
        "η/ω = γ_n/√2; Gear's step matrix has spectral radius ρ(f) (gear6_radius). ρ <= 1: the "
        "oscillation decays and the square stays at rest. ρ > 1: rest is unstable; the run must then "
        "raise SimulationBlowUp (naming the step and dt) or stay at rest to within the starting offset "
        "(a weak instability that has not grown yet) — spurious motion without an exception fails. "
        "Never a non-finite state without an exception. TimeStepWarning (TimeStepError) iff f > 1/15",
    ) as case:
        rows, ok = [], True
        for f in fractions:
            scene = Scene(params=ContactParams(Y=1e7, gamma_n=GAMMA))
            scene.add_wall(_box(40 * SIDE, 5 * SIDE) + [0.0, -2.5 * SIDE])
            scene.add_body(_box(SIDE, SIDE), (0.0, 0.5 * SIDE), rotation=False, density=DENSITY)
            mass, t_c = scene.bodies[0].mass, collision_time(scene)
            equilibrium = mass * 9.81 * 2.0 * SIDE / (1e7 * SIDE)  # F_e = Y s δ / (2D) = m g
            scene.bodies[0].position[1] -= 0.5 * equilibrium
            dt = f * t_c
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                try:
                    sim = Simulation(scene, dt, engine=ENGINE)
                    refused_default = None
                except TimeStepError as error:  # beyond DT_UNSTABLE_FRACTION: refused by default
                    refused_default = str(error)
                    sim = Simulation(scene, dt, engine=ENGINE, dt_check="ignore")
            warned = (
                any(issubclass(w.category, TimeStepWarning) for w in caught) or refused_default is not None
            )
            try:
                Simulation(scene, dt, engine=ENGINE, dt_check="raise")
                refused = False
            except Exception as error:  # TimeStepError
                refused = type(error).__name__ == "TimeStepError" and "suggest_dt" in str(error)
            radius = gear6_radius(math.pi * f, GAMMA / math.sqrt(2.0) * math.pi * f)
            start = time.perf_counter()
            e0 = _energy(sim)
            outcome, cause, message = "stable", None, None
            try:
                for _ in range(steps):
                    sim.step()
                    if not (np.isfinite(sim.state.q).all() and np.isfinite(sim.state.qdot).all()):
                        outcome = "silent non-finite"
                        break
            except SimulationBlowUp as error:
                outcome, cause, message, blown = "blow-up", error.cause, str(error), error.step
            depth = 0.5 * SIDE - float(sim.state.position[0, 1])
            offset = abs(depth - equilibrium) / (0.5 * equilibrium)
            if outcome == "stable" and offset > 1.0:
                outcome = "spurious motion, no exception"
            if refused_default is not None:
                # what a user gets with the default dt_check: a TimeStepError before any step; the run
                # above (dt_check="ignore") shows what refusing prevents
                outcome = f"refused (TimeStepError); with dt_check='ignore': {outcome}"
            good = warned == (f > DT_SAFE_FRACTION) and refused == warned
            if radius <= 1.0:
                good &= outcome == "stable"
            else:
                good &= (
                    outcome == "stable"
                    or outcome.startswith("refused")
                    or (outcome == "blow-up" and f"step {blown}" in message and "dt" in message)
                )
            ok &= good
            # private: the energy guard's reference scale, which sets the threshold this case reports
            threshold = sim.energy_growth * (sim._energy_reference[1] if sim._energy_reference else math.nan)
            rows.append(
                {
                    "dt_over_t_c": f,
                    "dt": dt,
                    "gear6_spectral_radius": radius,
                    "outcome": outcome,
                    "cause": cause,
                    "message": message,
                    "steps": sim.state.step,
                    "final_offset_over_start": offset,
                    "energy_gained_J": _energy(sim) - e0 if outcome != "blow-up" else None,
                    "energy_check_threshold_J": threshold,
                    "TimeStepWarning": warned,
                    "TimeStepError": refused,
                    "refused_by_default": refused_default,
                    "wall_time_s": time.perf_counter() - start,
                    "ok": good,
                }
            )
        limit = brentq(
            lambda f: gear6_radius(math.pi * f, GAMMA / math.sqrt(2) * math.pi * f) - 1.0, 0.02, 1.0
        )
        first = next((r["dt_over_t_c"] for r in rows if r["outcome"] == "blow-up"), None)
        spurious = [r["dt_over_t_c"] for r in rows if r["outcome"].startswith("spurious")]
        refused_at = [r["dt_over_t_c"] for r in rows if r["outcome"].startswith("refused")]
        case.record(
            measured={
                "first_blow_up_dt_over_t_c": first,
                "spurious_motion_at_dt_over_t_c": spurious,
                "refused_at_dt_over_t_c": refused_at,
            },
            expected={"gear6_linear_limit_dt_over_t_c": limit, "spurious_motion_at_dt_over_t_c": []},
            tolerance="stable where rho <= 1; where rho > 1 refused, SimulationBlowUp or rest",
            passed=ok,
            details={
                "why": "outcomes predicted from the linear step matrix (no tolerance: a classification); "
                "where rest is unstable the instability saturates once the contact opens (the square "
                "bounces), so the energy it gains can stay below the energy check's threshold "
                "(energy_growth × m g R̄)",
                "table": rows,
            },
        )
    assert case.passed, case.summary
