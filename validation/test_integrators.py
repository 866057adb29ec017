"""Validation cases ``integrator.*`` and ``work_precision.*``: order, cost, drift and stability.

The paper integrates with a "predictor corrector scheme of fifth order" (Matuttis & Luding, §2;
Gear's six-value method, docs/design.md §5). These cases measure what that order buys against velocity
Verlet, on problems of rising roughness:

1. a harmonic oscillator, undamped and damped (closed form): smooth, every method shows its order;
2. one flat and one corner collision of a square with a wall (the model's law integrated by
   scipy): the force, or one of its derivatives, jumps at the onset and at the end of contact;
3. twenty 12-gons in a box with damping and friction (a dt/16 reference of the same integrator);
4. the energy of a long sequence of undamped collisions, and the largest stable dt/t_c.

Theory for the observed order. A method of order p integrating a force whose k-th time derivative
jumps once (k = 0: the force itself) commits one local error of O(dt^(k+1)) at the jump, which is
not compounded over the steps; the global error is O(dt^min(p, k+1)). Flat contact, undamped:
F_e = Y·s·δ/l(δ) is continuous with a kink (k = 1), so every method is second order. Corner,
undamped: F_e ∝ δ², F and F' are continuous (k = 2), so Gear is third order and Verlet second.
With the paper's damping F_v = γ_n·sqrt(Y·m)·δ' the force jumps by γ_n·sqrt(Y·m)·v at the onset
(and, tensile, at separation): k = 0, first order for every method. The tangential spring
ξ ← ξ − k_t·Y·u_t·dt is itself a first-order quadrature.

Dimensions: squares of side 1 mm and 12-gons of 1 mm diameter, ρ = 5000 kg/m³, Y = 1e7 N/m,
impact speed 0.1 m/s, no gravity for the single collisions (docs/design.md §1 units).
"""

from __future__ import annotations

import functools
import math
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.ticker import NullFormatter  # noqa: E402

from dempoly import (  # noqa: E402
    ContactParams,
    Scene,
    Simulation,
    SimulationBlowUp,
    collision_time,
)
from dempoly.integrators import Gear6, Verlet  # noqa: E402
from dempoly.scene import DT_SAFE_FRACTION, DT_SUGGEST_FRACTION  # noqa: E402
from dempoly.testing.scenes import agitated_scene  # noqa: E402

from .analytic_integrators import (  # noqa: E402
    corner_overlap,
    damped_oscillator,
    flat_overlap,
    gear6_amplification,
    stability_limit,
    verlet_amplification,
    wall_collision,
)

INTEGRATORS = ("gear6", "gear6-3/20", "verlet")
LABELS = {"gear6": "Gear6, c0 = 3/16", "gear6-3/20": "Gear6, c0 = 3/20", "verlet": "velocity Verlet"}
STYLE = {"gear6": ("C0", "o"), "gear6-3/20": ("C1", "s"), "verlet": ("C2", "^"), "gear6-zero": ("C3", "x")}

SIDE = 1e-3  # m, the square's side
DENSITY = 5000.0  # kg/m³
YOUNG = 1e7  # N/m
SPEED = 0.1  # m/s, impact speed
GAMMA_PAPER = 0.1
MASS = DENSITY * SIDE * SIDE  # kg, unit thickness
FLOOR = [(-5 * SIDE, -SIDE), (5 * SIDE, -SIDE), (5 * SIDE, 0.0), (-5 * SIDE, 0.0)]


def _fit_order(resolution, errors) -> float:
    """Least-squares slope of log(error) against log(resolution), resolution ∝ 1/dt."""
    return float(-np.polyfit(np.log(resolution), np.log(errors), 1)[0])


def _local_orders(resolution, errors) -> list[float]:
    r, e = np.asarray(resolution, float), np.asarray(errors, float)
    # a blown-up run has error inf; its orders come out inf or nan, which the report keeps as such
    with np.errstate(invalid="ignore", divide="ignore"):
        return [round(float(x), 3) for x in np.log(e[:-1] / e[1:]) / np.log(r[1:] / r[:-1])]


class _counting:
    """The force evaluations of ``sim`` so far as ``calls[0]`` (the premise of error-per-work comparisons):
    `Simulation.force_evaluations`, which the Python step and the compiled engine's runs both count."""

    def __init__(self, sim: Simulation) -> None:
        self.sim = sim

    def __getitem__(self, index: int) -> int:
        return self.sim.force_evaluations


def _panel(ax, curves: dict, x: str, title: str, xlabel: str, slopes: dict | None = None) -> None:
    """One log–log panel: ``curves[name] = {x: [...], "error": [...]}``, one line per integrator."""
    for name, c in curves.items():
        colour, marker = STYLE[name]
        # a blown-up run (error inf) is left out of the plot; it is listed in the case's details
        xs, es = zip(
            *[(a, e) for a, e in zip(c[x], c["error"], strict=True) if math.isfinite(a * e)], strict=True
        )
        ax.loglog(xs, es, marker=marker, color=colour, label=c.get("label", LABELS.get(name, name)))
    for name, p in (slopes or {}).items():
        c = curves[name]
        x0, e0 = c[x][-1], c["error"][-1]
        xs = np.array([x0 / 4, x0])
        sign = 1 if x == "dt" else -1
        ax.loglog(xs, e0 * (xs / x0) ** (sign * p), "k:", lw=1)
        ax.annotate(f"slope {p:g}", (xs[0], e0 * (xs[0] / x0) ** (sign * p)), fontsize=7)
    ax.set_title(title, fontsize=9)
    ax.set_xlabel(xlabel)
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)


# -- 1. harmonic oscillator ------------------------------------------------------------------------
OSC_T = 10.0  # s, about 1.6 periods of ω = 1 rad/s
# already asymptotic and cheap, so full mode adds nothing; at 3200 steps Gear's error (~3e-14) would
# reach the round-off floor
OSC_STEPS = {"quick": (50, 100, 200, 400, 800, 1600), "full": (50, 100, 200, 400, 800, 1600)}
OSC_ZETA = {"undamped": 0.0, "damped": 0.1}


def _oscillator_run(integrator, steps: int, eta: float) -> dict:
    """Integrate q'' = −q − 2η q' from (1, 0) over OSC_T with the bare integrator class."""
    calls = [0]

    def accel(q, v):
        calls[0] += 1
        return -q - 2.0 * eta * v

    dt = OSC_T / steps
    q, v = np.array([1.0]), np.array([0.0])
    start = time.perf_counter()
    extra = integrator.init(q, v, accel, dt)
    at_start = calls[0]
    for _ in range(steps):
        q, v, extra = integrator.step(q, v, extra, accel, dt)
    wall = time.perf_counter() - start
    q_exact, v_exact = damped_oscillator(OSC_T, 1.0, eta)
    return {
        "error": math.hypot(q[0] - q_exact, v[0] - v_exact),
        "wall": wall,
        "evaluations_per_step": (calls[0] - at_start) / steps,
        "start_evaluations": at_start,
    }


@functools.cache
def _oscillator_data(mode: str) -> dict:
    makers = {
        "gear6": lambda: Gear6(3 / 16),
        "gear6-3/20": lambda: Gear6(3 / 20),
        "verlet": Verlet,
        "gear6-zero": lambda: Gear6(3 / 16, start="zero"),
    }
    data = {}
    for damping, zeta in OSC_ZETA.items():
        data[damping] = {}
        for name, make in makers.items():
            runs = [_oscillator_run(make(), n, zeta) for n in OSC_STEPS[mode]]
            # the loops take milliseconds: the faster of two runs is the cost, not the noise
            walls = [
                min(r["wall"], _oscillator_run(make(), n, zeta)["wall"])
                for r, n in zip(runs, OSC_STEPS[mode], strict=True)
            ]
            data[damping][name] = {
                "steps": list(OSC_STEPS[mode]),
                "dt": [OSC_T / n for n in OSC_STEPS[mode]],
                "error": [r["error"] for r in runs],
                "wall": walls,
                "evaluations_per_step": sorted({r["evaluations_per_step"] for r in runs}),
                "start_evaluations": runs[0]["start_evaluations"],
            }
            if name == "gear6-zero":
                data[damping][name]["label"] = "Gear6, c0 = 3/16, r3..r5 started at 0"
    return data


@pytest.mark.parametrize("damping", ["undamped", "damped"])
def test_integrator_oscillator(report, mode, damping):
    zeta = OSC_ZETA[damping]
    with report.case(
        f"integrator.oscillator_{damping}",
        setup=f"q'' = −ω² q − 2ζω q' with ω = 1 rad/s, ζ = {zeta}, q(0) = 1, q'(0) = 0, integrated to "
        f"t = {OSC_T} s with the bare Gear6 / Verlet classes at {OSC_STEPS[mode]} steps; error = "
        "|(q, q') − exact| at t = 10 s. Gear6 is started with r3..r5 from the force function "
        "(collocation, dempoly default); the zero start is shown for comparison.",
        theory="Closed form e^(−ζt)(cos ω_d t + ζ/ω_d sin ω_d t). Smooth force: Gear6 (both c0) is fifth "
        "order, Verlet second order (with damping only because the force is evaluated at the "
        "Euler-predicted velocity). Starting r3..r5 at 0 is a start-up error (q''' ≠ 0 under damping) "
        "that persists: the zero-start order is then 2 (damped) and about 4 (undamped).",
    ) as case:
        data = _oscillator_data(mode)[damping]
        expected = {"gear6": 5.0, "gear6-3/20": 5.0, "verlet": 2.0}
        # the asymptotic order from the two finest resolutions; c0 = 3/20 approaches 5 from above
        # (5.7, 5.6, 5.5, 5.3, 5.2 between successive halvings, undamped)
        orders = {name: _local_orders(d["steps"], d["error"]) for name, d in data.items()}
        measured = {name: orders[name][-1] for name in expected}
        tolerance = 0.25
        case.record(
            measured=measured,
            expected=expected,
            tolerance=tolerance,
            passed=all(abs(measured[k] - expected[k]) <= tolerance for k in expected),
            details={
                "why": "order from the finest pair of step counts; 0.25 allows the pre-asymptotic "
                r"drift of $c_0 = 3/20$ (local orders 5.7 → 5.2 as $\Delta t$ halves) while still telling 5 "
                "from 4 (zero start, undamped) and 2 from 1 (Verlet with half-step velocity).",
                "local_orders": orders,
                "errors": {k: d["error"] for k, d in data.items()},
                "steps": OSC_STEPS[mode],
                "zero_start_order": orders["gear6-zero"][-1],
            },
        )
        fig, ax = plt.subplots(figsize=(5, 4))
        _panel(ax, data, "dt", f"oscillator, ζ = {zeta}: convergence", "dt (s), ω = 1 rad/s", expected)
        ax.set_ylabel("|(q, q') − exact| at t = 10 s")
        case.figure(fig, f"integrator_oscillator_{damping}")
    assert case.passed, case.summary


def test_work_precision_oscillator(report, mode):
    with report.case(
        "work_precision.oscillator",
        setup="The runs of integrator.oscillator_*: error against the wall time of the integration "
        "loop (bare integrator classes, numpy arrays of length 1, so the time is per-step overhead; "
        "not asserted) and against force evaluations.",
        theory="Both methods evaluate the force once per step (Gear's collocation start adds a fixed "
        "number once), so at equal evaluations the error ratio Verlet/Gear grows as dt^-3.",
    ) as case:
        data = _oscillator_data(mode)
        per_step = {d: {k: v["evaluations_per_step"] for k, v in data[d].items()} for d in data}
        starts = {d: {k: v["start_evaluations"] for k, v in data[d].items()} for d in data}
        one_each = all(x == [1.0] for d in per_step.values() for x in d.values())
        ratio = {d: data[d]["verlet"]["error"][-1] / data[d]["gear6"]["error"][-1] for d in data}
        cost = {
            d: {k: float(np.sum(v["wall"]) / np.sum(v["steps"])) for k, v in data[d].items()} for d in data
        }
        case.record(
            measured={"force_evaluations_per_step": per_step},
            expected=1,
            tolerance=0,
            passed=one_each,
            details={
                "why": "one evaluation per regular step is what makes error per step a fair work "
                "measure; it is counted, not assumed. Wall times are recorded, never asserted.",
                "start_evaluations": starts,
                "error_ratio_verlet_over_gear6_at_finest_dt": ratio,
                "wall_time_per_step_s": cost,
                "wall_time_s": {d: {k: v["wall"] for k, v in data[d].items()} for d in data},
                "verdict": "smooth forces: Gear6 pays off by orders of magnitude at equal work (ratio "
                f"{ratio['undamped']:.2g} undamped, {ratio['damped']:.2g} damped at the finest dt).",
            },
        )
        fig, axes = plt.subplots(1, 2, figsize=(10, 4))
        for ax, damping in zip(axes, data, strict=True):
            _panel(ax, data[damping], "wall", f"oscillator, ζ = {OSC_ZETA[damping]}", "wall time (s)")
            ax.set_ylabel("|(q, q') − exact| at t = 10 s")
        case.figure(fig, "work_precision_oscillator")
    assert case.passed, case.summary


# -- 2. single collisions --------------------------------------------------------------------------
# dt = τ/(n + offset): with the touch at phase θ of a step, the separation falls at phase θ + offset
# for every n, so each resolution sees the same set of (touch, separation) phases and the
# phase-averaged error is a clean power of dt. With dt = τ/n exactly the two jump errors of a
# time-symmetric collision cancel (Gear's flat undamped error drops 1000-fold), which is not generic.
EXIT_OFFSETS = {"quick": (0.3,), "full": (0.1, 0.3, 0.55, 0.8)}
COLLISION_N = {
    "quick": (16, 32, 64, 128),
    "full": (8, 11, 16, 23, 32, 45, 64, 91, 128, 181, 256, 362, 512),
}
COLLISION_PHASES = {"quick": 2, "full": 8}
COLLISION_FIT_MIN = 32  # the asymptotic range starts at τ/dt ≈ 32 (see details: local orders)
COLLISIONS = {
    "flat_undamped": ("flat", 0.0),
    "flat_damped": ("flat", GAMMA_PAPER),
    "corner_undamped": ("corner", 0.0),
    "corner_damped": ("corner", GAMMA_PAPER),
}
COLLISION_ORDERS = {
    "flat_undamped": {"gear6": 2.0, "gear6-3/20": 2.0, "verlet": 2.0},
    "flat_damped": {"gear6": 1.0, "gear6-3/20": 1.0, "verlet": 1.0},
    "corner_undamped": {"gear6": 3.0, "gear6-3/20": 3.0, "verlet": 2.0},
    "corner_damped": {"gear6": 1.0, "gear6-3/20": 1.0, "verlet": 1.0},
}


def _square() -> np.ndarray:
    h = 0.5 * SIDE
    return np.array([(-h, -h), (h, -h), (h, h), (-h, h)])


def _reach(shape: str) -> float:
    """Height (m) of the square's centre above the wall face at first touch."""
    return 0.5 * SIDE if shape == "flat" else SIDE / math.sqrt(2.0)


def _wall_scene(shape: str, gamma_n: float, height: float, ceiling: float | None = None) -> Scene:
    """One square (rotation locked) above the floor wall, falling at SPEED, no gravity."""
    scene = Scene(gravity=(0.0, 0.0), params=ContactParams(Y=YOUNG, gamma_n=gamma_n))
    scene.add_wall(FLOOR)
    if ceiling is not None:
        scene.add_wall([(x, ceiling - y) for x, y in FLOOR[::-1]])
    angle = 0.0 if shape == "flat" else math.pi / 4
    scene.add_body(
        _square(), (0.0, height), angle=angle, velocity=(0.0, -SPEED), density=DENSITY, rotation=False
    )
    return scene


@functools.cache
def _collision_theory(problem: str, rtol: float = 1e-12):
    shape, gamma_n = COLLISIONS[problem]
    overlap = flat_overlap if shape == "flat" else corner_overlap
    theory = wall_collision(overlap, SIDE, MASS, SPEED, YOUNG, gamma_n, rtol=rtol)
    # the damped corner never separates (tensile damping holds it while A = δ² vanishes; it creeps
    # out as δ ~ 1/t), so its time unit is the undamped corner's duration
    tau = theory.duration if math.isfinite(theory.duration) else _collision_theory(f"{shape}_undamped")[1]
    return theory, tau


def _collision_theory_tau(problem: str) -> float:
    return _collision_theory(problem)[1]


@functools.cache
def _collision_data(problem: str, mode: str) -> dict:
    shape, gamma_n = COLLISIONS[problem]
    theory, tau = _collision_theory(problem)
    loose, _ = _collision_theory.__wrapped__(problem, rtol=1e-10)
    phases = (np.arange(COLLISION_PHASES[mode]) + 0.5) / COLLISION_PHASES[mode]
    data, evaluations, blow_ups = {}, {}, []
    for name in INTEGRATORS:
        errors, walls, per_step = [], [], set()
        for n in COLLISION_N[mode]:
            sq, wall = [], 0.0
            for offset in EXIT_OFFSETS[mode]:
                dt = tau / (n + offset)
                for phase in phases:
                    # four free steps first: Gear's start samples t = ±2 dt, all before the touch
                    t_touch = (4.0 + phase) * dt
                    sim = Simulation(
                        _wall_scene(shape, gamma_n, _reach(shape) + SPEED * t_touch),
                        dt,
                        integrator=name,
                        engine="reference",
                        dt_check="ignore",
                    )
                    calls = _counting(sim)
                    steps = math.ceil((t_touch + 1.25 * tau) / dt)
                    try:
                        sim.run(steps=1)
                        after_first = calls[0]
                        sim.run(steps=steps - 1)
                    except SimulationBlowUp as error:
                        # beyond the scheme's stability (Gear at τ/dt = 8 on the damped corner):
                        # recorded, and outside the fitted range τ/dt ≥ COLLISION_FIT_MIN
                        blow_ups.append({"integrator": name, "n": n, "cause": error.cause})
                        sq.append(math.inf)
                        continue
                    per_step.add((calls[0] - after_first) / (steps - 1))
                    depth, rate = theory.state(steps * dt - t_touch)
                    y, v = sim.state.position[0, 1], sim.state.velocity[0, 1]
                    dy = (y - (_reach(shape) - depth)) / (SPEED * tau)
                    sq.append(((v + rate) / SPEED) ** 2 + dy**2)
                    wall += sim.wall_time
            errors.append(math.sqrt(np.mean(sq)))
            finite = sum(math.isfinite(e) for e in sq)
            walls.append(wall / finite if finite else math.nan)
        data[name] = {
            "n": list(COLLISION_N[mode]),
            "dt": [tau / n for n in COLLISION_N[mode]],
            "error": errors,
            "wall": walls,
        }
        evaluations[name] = sorted(per_step)
    t_probe = 1.25 * tau
    reference_error = max(
        abs(theory.state(t_probe)[1] - loose.state(t_probe)[1]) / SPEED,
        abs(theory.state(t_probe)[0] - loose.state(t_probe)[0]) / (SPEED * tau),
    )
    return {
        "curves": data,
        "evaluations_per_step": evaluations,
        "tau": tau,
        "t_c": collision_time(_wall_scene(shape, gamma_n, 1.0)),
        "theory": {
            "duration_s": theory.duration,
            "restitution": theory.restitution,
            "max_depth_m": theory.max_depth,
            "reference_error_rtol_1e-10_vs_1e-12": reference_error,
        },
        "phases": phases.tolist(),
        "blow_ups": blow_ups,
    }


COLLISION_SETUP = (
    "A square of side 1 mm (ρ = 5000 kg/m³, Y = 1e7 N/m, rotation locked, no gravity) hits a wall at "
    "0.1 m/s, {what}; γ_n = {gamma}, tensile (the paper). dt = τ/(n + o), n in {n}, o in {offsets}, "
    "τ = {tau:.4g} s (the contact's duration{unit}); the touch is placed at phase θ = (k + ½)/{k} of a "
    "step, k < {k}, after 4 free steps. Error at 1.25 τ after the touch: sqrt((Δv/v₀)² + (Δy/(v₀τ))²), "
    "RMS over θ and o. "
    "Reference engine (bit-identical to numpy)."
)


@pytest.mark.parametrize("problem", list(COLLISIONS))
def test_integrator_collision(report, mode, problem):
    shape, gamma_n = COLLISIONS[problem]
    tau = _collision_theory_tau(problem)
    what = (
        "face down (A = s·δ, l = 2(s − δ))"
        if shape == "flat"
        else "corner first at 45° (A = δ², l = 4(R − 2δ/3))"
    )
    unit = (
        "; the damped corner never separates, so τ is the undamped corner's"
        if problem == "corner_damped"
        else ""
    )
    expected = COLLISION_ORDERS[problem]
    with report.case(
        f"integrator.{problem}_collision",
        setup=COLLISION_SETUP.format(
            what=what,
            gamma=gamma_n,
            n=COLLISION_N[mode],
            offsets=EXIT_OFFSETS[mode],
            tau=tau,
            unit=unit,
            k=COLLISION_PHASES[mode],
        ),
        theory="m δ'' = −(Y·A(δ)/(4|r|(δ)) + γ_n·sqrt(Y m)·δ') written out and integrated with DOP853, "
        "rtol 1e-12 (validation/analytic_integrators.py). Observed order min(p, k+1) where the k-th "
        f"derivative of the force jumps at the onset: expected {expected} (module docstring).",
    ) as case:
        d = _collision_data(problem, mode)
        curves = d["curves"]
        fit = {
            name: _fit_order(
                [n for n in c["n"] if n >= COLLISION_FIT_MIN],
                [e for n, e in zip(c["n"], c["error"], strict=True) if n >= COLLISION_FIT_MIN],
            )
            for name, c in curves.items()
        }
        measured = {k: round(v, 3) for k, v in fit.items()}
        tolerance = 0.3
        ratio = curves["verlet"]["error"][-1] / curves["gear6"]["error"][-1]
        case.record(
            measured=measured,
            expected=expected,
            tolerance=tolerance,
            passed=all(abs(fit[k] - expected[k]) <= tolerance for k in expected),
            details={
                "why": f"least-squares order over $\\tau / \\Delta t \\ge {COLLISION_FIT_MIN}$; 0.3 "
                "separates the integer orders the theory allows while leaving room for the phase-averaged "
                "error constant, "
                f"which is sampled at only {COLLISION_PHASES[mode]} phases (local orders below).",
                "local_orders": {k: _local_orders(c["n"], c["error"]) for k, c in curves.items()},
                "errors": {k: c["error"] for k, c in curves.items()},
                "dt_over_t_c": [dt / d["t_c"] for dt in curves["gear6"]["dt"]],
                "t_c_scene_s": d["t_c"],
                "theory": d["theory"],
                "error_ratio_verlet_over_gear6_at_finest_dt": ratio,
                "blow_ups": d["blow_ups"],
            },
        )
        fig, ax = plt.subplots(figsize=(5, 4))
        _panel(
            ax, curves, "dt", f"{problem.replace('_', ' ')} collision: convergence", "dt ≈ τ/n (s)", expected
        )
        ax.set_ylabel("RMS error at 1.25 τ after the touch")
        case.figure(fig, f"integrator_{problem}_collision")
    assert case.passed, case.summary


@pytest.mark.parametrize("shape", ["flat", "corner"])
def test_work_precision_collision(report, mode, shape):
    problems = [p for p in COLLISIONS if COLLISIONS[p][0] == shape]
    with report.case(
        f"work_precision.{shape}_collision",
        setup=f"The runs of integrator.{shape}_*_collision: error against wall time per run (reference "
        "engine, one body, so the time is dominated by per-step overhead; recorded, not asserted).",
        theory="Each integrator evaluates the force once per step (counted), so error against steps "
        "compares precision at equal work; wall time adds each scheme's own per-step overhead.",
    ) as case:
        data = {p: _collision_data(p, mode) for p in problems}
        per_step = {p: d["evaluations_per_step"] for p, d in data.items()}
        one_each = all(x == [1.0] for d in per_step.values() for x in d.values())
        ratio = {
            p: d["curves"]["verlet"]["error"][-1] / d["curves"]["gear6"]["error"][-1] for p, d in data.items()
        }
        cost = {
            p: {
                k: float(np.nansum(c["wall"]) / np.sum(np.array(c["n"]) * 1.25))
                for k, c in d["curves"].items()
            }
            for p, d in data.items()
        }
        case.record(
            measured={"force_evaluations_per_step": per_step},
            expected=1,
            tolerance=0,
            passed=one_each,
            details={
                "why": "one evaluation per step is the premise of the comparison; counted by "
                "Simulation.force_evaluations (the Python step and the compiled runs count each one).",
                "error_ratio_verlet_over_gear6_at_finest_dt": ratio,
                "approx_wall_time_per_step_s": cost,
                "wall_time_s": {p: {k: c["wall"] for k, c in d["curves"].items()} for p, d in data.items()},
            },
        )
        fig, axes = plt.subplots(1, len(problems), figsize=(5 * len(problems), 4))
        for ax, p in zip(axes, problems, strict=True):
            _panel(ax, data[p]["curves"], "wall", p.replace("_", " "), "wall time per run (s)")
            ax.set_ylabel("RMS error at 1.25 τ after the touch")
        case.figure(fig, f"work_precision_{shape}_collision")
    assert case.passed, case.summary


# -- 3. twenty bodies ------------------------------------------------------------------------------
# quick mode leaves out c0 = 3/20, whose errors here equal those of 3/16 to three digits (full mode)
MANY = {
    "quick": {"t_end": 2.0, "n": (10, 20, 40), "reference": 16 * 40, "integrators": ("gear6", "verlet")},
    "full": {"t_end": 4.0, "n": (10, 20, 40, 80, 160), "reference": 16 * 160, "integrators": INTEGRATORS},
}
RADIUS_12 = 0.5e-3  # the circumradius of agitated_scene's 12-gons (m)


def _twenty_body_scene() -> Scene:
    """Twenty 12-gons of 1 mm thrown about in a box (`dempoly.testing.scenes.agitated_scene`), with the
    paper's damping: contacts open and close within a few collision times."""
    return agitated_scene(n=20, mu=0.5, seed=1, gamma_n=GAMMA_PAPER)


@functools.cache
def _many_body_data(mode: str) -> dict:
    cfg = MANY[mode]
    t_c = collision_time(_twenty_body_scene())
    t_end = cfg["t_end"] * t_c
    curves, references, evaluations, contacts = {}, {}, {}, {}
    for name in cfg["integrators"]:
        runs = {}
        for n in (*cfg["n"], cfg["reference"]):
            sim = Simulation(
                _twenty_body_scene(), t_c / n, integrator=name, engine="numpy", dt_check="ignore"
            )
            calls = _counting(sim)
            steps = round(t_end / (t_c / n))
            sim.run(steps=1)
            first = calls[0]
            if n == cfg["n"][-1]:
                opened: set = set()
                sim.run(steps=steps - 1, observers=[(lambda s, seen=opened: seen.update(_pairs(s)), 1)])
                contacts[name] = len(opened)
            else:
                sim.run(steps=steps - 1)
            runs[n] = (sim.state.position.copy(), sim.wall_time, (calls[0] - first) / (steps - 1))
        ref = runs[cfg["reference"]][0]
        curves[name] = {
            "n": list(cfg["n"]),
            "dt": [t_c / n for n in cfg["n"]],
            "error": [_rms_distance(runs[n][0], ref) for n in cfg["n"]],
            "wall": [runs[n][1] for n in cfg["n"]],
        }
        references[name] = ref
        evaluations[name] = sorted({runs[n][2] for n in runs})
    spread = max(_rms_distance(references[a], references[b]) for a in references for b in references)
    return {
        "curves": curves,
        "reference_spread": spread,
        "evaluations_per_step": evaluations,
        "t_c": t_c,
        "t_end": t_end,
        "distinct_contacts": contacts,
    }


def _pairs(sim: Simulation):
    c = sim.contacts()
    return zip(c["i"].tolist(), c["j"].tolist(), strict=True)


def _rms_distance(a: np.ndarray, b: np.ndarray) -> float:
    """RMS over bodies of the centroid distance, in units of the 12-gon's circumradius."""
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1))) / RADIUS_12)


def test_integrator_many_body(report, mode):
    cfg = MANY[mode]
    with report.case(
        "integrator.many_body",
        setup=f"20 12-gons (1 mm, μ = 0.5, γ_n = 0.1, gravity) on a jittered grid in a box with random "
        f"velocities (0.3 m/s) and spins; positions after {cfg['t_end']} t_c (t_c = collision_time of "
        f"the scene) at dt = t_c/n, n in {cfg['n']}, against a run of the same integrator at "
        f"t_c/{cfg['reference']} (numpy engine), integrators {cfg['integrators']}. Error: RMS centroid "
        "distance / circumradius.",
        theory="Contacts open and close within the run: with damping the force jumps at every onset, "
        "and the tangential spring ξ ← ξ − k_t Y u_t dt is a first-order quadrature; every method is "
        "expected first order. The references of the integrators must agree far better than the "
        "errors measured against them.",
    ) as case:
        d = _many_body_data(mode)
        curves = d["curves"]
        fit = {k: _fit_order(c["n"], c["error"]) for k, c in curves.items()}
        expected = {k: 1.0 for k in curves}
        tolerance = 0.3
        smallest = min(min(c["error"]) for c in curves.values())
        converged = d["reference_spread"] < 0.01 * smallest
        case.record(
            measured={k: round(v, 3) for k, v in fit.items()},
            expected=expected,
            tolerance=tolerance,
            passed=converged and all(abs(fit[k] - 1.0) <= tolerance for k in fit),
            details={
                "why": "least-squares order over all n; 0.3 as for the single collisions (many onsets "
                "average the phase effects here). The reference counts only if the three "
                "integrators' references agree to 1% of the smallest error.",
                "reference_spread_over_integrators": d["reference_spread"],
                "smallest_error": smallest,
                "local_orders": {k: _local_orders(c["n"], c["error"]) for k, c in curves.items()},
                "errors": {k: c["error"] for k, c in curves.items()},
                "t_c_s": d["t_c"],
                "t_end_s": d["t_end"],
                "distinct_contact_pairs_at_finest_n": d["distinct_contacts"],
            },
        )
        fig, ax = plt.subplots(figsize=(5, 4))
        _panel(ax, curves, "dt", "20 bodies, μ = 0.5, γ_n = 0.1: convergence", "dt (s)", {"verlet": 1.0})
        ax.set_ylabel("RMS position error / circumradius")
        case.figure(fig, "integrator_many_body")
    assert case.passed, case.summary


def test_work_precision_many_body(report, mode):
    with report.case(
        "work_precision.many_body",
        setup="The runs of integrator.many_body: error against the run's wall time (numpy engine; "
        "recorded, not asserted).",
        theory="One force evaluation per step for each integrator (counted).",
    ) as case:
        d = _many_body_data(mode)
        curves = d["curves"]
        one_each = all(x == [1.0] for x in d["evaluations_per_step"].values())
        ratio = curves["verlet"]["error"][-1] / curves["gear6"]["error"][-1]
        case.record(
            measured={"force_evaluations_per_step": d["evaluations_per_step"]},
            expected=1,
            tolerance=0,
            passed=one_each,
            details={
                "why": "one evaluation per step is the premise of the comparison.",
                "error_ratio_verlet_over_gear6_at_finest_dt": ratio,
                "wall_time_s": {k: c["wall"] for k, c in curves.items()},
            },
        )
        fig, ax = plt.subplots(figsize=(5, 4))
        _panel(ax, curves, "wall", "20 bodies, μ = 0.5, γ_n = 0.1", "wall time (s)")
        ax.set_ylabel("RMS position error / circumradius")
        case.figure(fig, "work_precision_many_body")
    assert case.passed, case.summary


# -- 4. energy over many undamped collisions, and the largest stable dt ------------------------------
DRIFT_COLLISIONS = {"quick": 15, "full": 1000}
FLIGHT = 1.37  # flight time between the walls in units of τ: incommensurate with the step


def _box_height() -> float:
    """Distance (m) between floor and ceiling: the square flies FLIGHT·τ between contacts."""
    return SIDE + FLIGHT * SPEED * _collision_theory_tau("flat_undamped")


def _bounce(
    name: str, gamma_n: float, fraction: float, collisions: int, phase: float = 0.0, restitution: float = 1.0
) -> dict:
    """A square face on between two walls, dt = t_c/fraction; kinetic energy after each collision.

    Returns the energies E_k / E_0 in free flight after each of ``collisions`` contacts (fewer if the
    run blew up or ran three times longer than the model needs, given its ``restitution``) and the
    SimulationBlowUp cause, if any. ``phase`` shifts the start by phase·dt of flight, which moves the
    onset phases of all collisions.
    """
    height = _box_height()
    scene = _wall_scene("flat", gamma_n, 0.5 * height, ceiling=height)
    dt = collision_time(scene) / fraction
    scene.bodies[0].position[1] += phase * SPEED * dt
    sim = Simulation(scene, dt, integrator=name, engine="reference", dt_check="ignore")
    e0 = sim.kinetic_energy()
    energies, touching, cause = [], False, None
    # steps the model needs: each flight is 1/e times longer than the one before, each contact ≈ t_c
    limit = 3 * fraction * sum(FLIGHT / restitution**k + 1.5 for k in range(collisions))
    try:
        while len(energies) < collisions and sim.state.step < limit:
            sim.step()
            y = sim.state.position[0, 1]
            now = y < 0.5 * SIDE or y > height - 0.5 * SIDE
            if touching and not now:
                energies.append(sim.kinetic_energy() / e0)
            touching = now
    except SimulationBlowUp as error:
        cause = error.cause
    return {"energies": energies, "cause": cause}


@functools.cache
def _drift_data(mode: str) -> dict:
    out = {}
    for fraction in (1 / DT_SUGGEST_FRACTION, 1 / DT_SAFE_FRACTION):
        out[fraction] = {name: _bounce(name, 0.0, fraction, DRIFT_COLLISIONS[mode]) for name in INTEGRATORS}
    return out


def test_integrator_energy_drift(report, mode):
    n = DRIFT_COLLISIONS[mode]
    loss = 1.0 - _collision_theory("flat_damped")[0].restitution ** 2
    with report.case(
        "integrator.energy_drift",
        setup=f"The square of integrator.flat_* between a floor and a ceiling wall (flight {FLIGHT} τ "
        f"between contacts, so every onset falls at a new phase of the step), γ_n = 0, no gravity: "
        f"{n} collisions at dt = t_c/50 (suggest_dt) and t_c/15 (DT_SAFE_FRACTION); kinetic energy in "
        "free flight after each collision.",
        theory="The 1D law F(δ) = Y s δ/(2(s − δ)) has a potential, so the model conserves energy "
        "exactly; any change is the integrator's. Verlet is symplectic, Gear is not, but both see a "
        "kink at every onset. Requirement: at suggest_dt the integrator's energy error, drift and "
        f"excursion, stays below 1% of what the paper's damping (γ_n = 0.1, e = "
        f"{1 - loss:.4f} in energy) removes in one collision: {0.01 * loss:.2e}.",
    ) as case:
        data = _drift_data(mode)
        summary = {}
        for fraction, runs in data.items():
            summary[f"t_c/{fraction:g}"] = {}
            for name, run in runs.items():
                e = np.array(run["energies"]) - 1.0
                k = np.arange(1, e.size + 1)
                summary[f"t_c/{fraction:g}"][name] = {
                    "collisions": int(e.size),
                    "blow_up": run["cause"],
                    "final": float(e[-1]),
                    "max_abs": float(np.max(np.abs(e))),
                    "drift_per_collision": float(np.polyfit(k, e, 1)[0]),
                    "rms_change_per_collision": float(np.sqrt(np.mean(np.diff(e, prepend=0.0) ** 2))),
                }
        at_suggest = summary[f"t_c/{1 / DT_SUGGEST_FRACTION:g}"]
        worst = max(max(abs(s["drift_per_collision"]) * n, s["max_abs"]) for s in at_suggest.values())
        complete = all(s["collisions"] == n and s["blow_up"] is None for s in at_suggest.values())
        case.record(
            measured={k: {"max_abs": v["max_abs"], "drift_per_collision": v["drift_per_collision"]}
                      for k, v in at_suggest.items()},
            expected=0.0,
            tolerance=0.01 * loss,
            passed=complete and worst < 0.01 * loss,
            details={
                "why": "1% of the physical dissipation per collision: below it the integrator's energy "
                f"error cannot be told from the model's. Checked: the largest $|E/E_0 - 1|$ over {n} "
                "collisions and the fitted drift per collision times the number of collisions.",
                "summary": summary,
                "paper_damping_energy_loss_per_collision": loss,
            },
        )  # fmt: skip
        fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=False)
        for ax, (fraction, runs) in zip(axes, data.items(), strict=True):
            for name, run in runs.items():
                colour, _ = STYLE[name]
                e = np.array(run["energies"]) - 1.0
                ax.plot(np.arange(1, e.size + 1), e, ".-", ms=3, lw=0.7, color=colour, label=LABELS[name])
            ax.axhspan(-0.01 * loss, 0.01 * loss, color="0.9", label="1% of the paper's loss per collision")
            ax.set_title(f"undamped collisions, dt = t_c/{fraction:g}", fontsize=9)
            ax.set_xlabel("collision")
            ax.set_ylabel("E/E0 − 1 in free flight")
            ax.legend(fontsize=7)
        case.figure(fig, "integrator_energy_drift")
    assert case.passed, case.summary


STABILITY_GRID = (50, 30, 20, 15, 12, 10, 9, 8, 7, 6, 5.5, 5, 4.5, 4, 3.5, 3, 2.5, 2, 1.75, 1.5)
STABILITY = {
    "quick": {
        "grid": (50, 15, 10, 8, 6, 5, 4, 3, 2.5, 2, 1.75, 1.5),
        "collisions": {"undamped": 4, "damped": 4},
        "phases": (0.0,),
    },
    # damped: ten collisions leave 0.8^10 ≈ 0.1 of the speed, and ten times longer flights
    "full": {
        "grid": STABILITY_GRID,
        "collisions": {"undamped": 20, "damped": 10},
        "phases": (0.0, 0.33, 0.67),
    },
}
STABILITY_DAMPING = {"undamped": 0.0, "damped": GAMMA_PAPER}
RESOLVED_STEPS = 4  # steps per contact below which the linear stability bound is not compared


def _linear_limits() -> dict:
    """Largest stable dt/t_c of each scheme on the linear contact, t_c = π/ω₀ (ζ = γ_n/√2)."""
    limits = {}
    for damping, gamma_n in STABILITY_DAMPING.items():
        zeta = gamma_n / math.sqrt(2.0)
        limits[damping] = {
            "gear6": stability_limit(lambda x, e: gear6_amplification(3 / 16, x, e), zeta) / math.pi,
            "gear6-3/20": stability_limit(lambda x, e: gear6_amplification(3 / 20, x, e), zeta) / math.pi,
            "verlet": stability_limit(verlet_amplification, zeta) / math.pi,
        }
    return limits


@functools.cache
def _stability_data(mode: str) -> dict:
    cfg = STABILITY[mode]
    out = {}
    for damping, gamma_n in STABILITY_DAMPING.items():
        restitution = _collision_theory(f"flat_{damping}")[0].restitution
        out[damping] = {}
        for name in INTEGRATORS:
            rows = []
            for fraction in cfg["grid"]:
                count = cfg["collisions"][damping]
                runs = [_bounce(name, gamma_n, fraction, count, p, restitution) for p in cfg["phases"]]
                finished = all(r["cause"] is None and len(r["energies"]) == count for r in runs)
                # energy created: the largest E_k / E_(k−1) and the largest E_k / E_0 over the run
                gain = max(
                    (max(np.array(r["energies"]) / np.r_[1.0, r["energies"][:-1]]) for r in runs), default=0.0
                )
                peak = max((max(r["energies"]) for r in runs), default=0.0)
                # the whole run: energy after the last collision against the model's E0·e^(2N)
                growth = max(
                    (
                        r["energies"][-1] / restitution ** (2 * len(r["energies"]))
                        if r["energies"]
                        else math.inf
                    )
                    for r in runs
                )
                first = [math.sqrt(r["energies"][0]) for r in runs if r["energies"]]
                error = max(abs(x / restitution - 1.0) for x in first) if first else math.inf
                rows.append(
                    {
                        "t_c_over_dt": fraction,
                        "stable": bool(finished and gain <= 1.1 and peak <= 1.1),
                        "restitution_error": error,
                        "largest_energy_gain_in_one_collision": gain,
                        "largest_energy_over_start": peak,
                        "energy_over_model": growth,
                        "blow_up": sorted({r["cause"] for r in runs if r["cause"]}),
                    }
                )
                if not rows[-1]["stable"]:
                    break
            out[damping][name] = rows
    return out


def _largest(rows: list[dict], ok) -> float:
    """Largest dt/t_c of the scan (fine to coarse) before the first row failing ``ok``."""
    best = 0.0
    for row in rows:
        if not ok(row):
            break
        best = 1.0 / row["t_c_over_dt"]
    return best


def test_integrator_stability(report, mode):
    cfg = STABILITY[mode]
    with report.case(
        "integrator.stability",
        setup=f"The bouncing square of integrator.energy_drift (γ_n = 0 and 0.1), dt = t_c/f for f in "
        f"{cfg['grid']} (t_c = collision_time = π sqrt(2m/Y), the scene's stiffest contact), "
        f"{cfg['collisions']} collisions per run, start phases {cfg['phases']}; the scan stops at the "
        "first unstable dt. Stable: no SimulationBlowUp, no collision creates more than 10% energy "
        "(E_k ≤ 1.1·E_(k−1), where the damped model removes 36%), and the energy never exceeds 1.1·E_0, "
        "at every phase. Also recorded: the largest dt whose energy after the whole run is within 10% of "
        "the model's E_0·e^(2N) (a weak instability accumulates there), and the largest accurate dt: the "
        "first restitution within 1% of the ODE's at every phase.",
        theory="Linear stability of each scheme on y'' = −ω₀² y − 2ζω₀ y' (ω₀ = π/t_c, ζ = γ_n/√2): "
        "largest ω₀dt with spectral radius ≤ 1 + 1e-9 of the step matrix (analytic_integrators.py). "
        "A contact lasts only ~t_c/dt steps, so a weakly unstable dt can still pass a short run: where a "
        "contact spans at least 4 steps the measured limit may exceed the linear one, never fall short "
        "of it. Coarser than that the linear analysis does not describe a collision.",
    ) as case:
        data = _stability_data(mode)
        linear = _linear_limits()
        measured, accurate, whole_run, compared = {}, {}, {}, {}
        for damping, per in data.items():
            measured[damping], accurate[damping], whole_run[damping] = {}, {}, {}
            for name, rows in per.items():
                measured[damping][name] = _largest(rows, lambda r: r["stable"])
                whole_run[damping][name] = _largest(
                    rows, lambda r: r["stable"] and abs(r["energy_over_model"] - 1.0) <= 0.1
                )
                accurate[damping][name] = _largest(
                    rows, lambda r: r["stable"] and r["restitution_error"] < 0.01
                )
                # The linear bound holds the measurement only where a contact still spans several
                # steps (t_c/dt ≥ RESOLVED_STEPS): Verlet's bounds, t_c/1.6 and t_c/1.8, leave under two
                # steps per contact, where the first step in contact already overshoots δ_max and the
                # collision is a kick, not an oscillation. Gear with c0 = 3/20, undamped, is weakly
                # unstable at every dt (radius − 1 ≈ 3e-12 at ω₀dt = 0.05): no bound to hold it to.
                if linear[damping][name] > 1 / RESOLVED_STEPS or (damping, name) == (
                    "undamped",
                    "gear6-3/20",
                ):
                    continue
                on_grid = max([1 / f for f in cfg["grid"] if 1 / f <= linear[damping][name]], default=0.0)
                compared[f"{damping} {name}"] = {
                    "measured": measured[damping][name],
                    "linear_on_grid": on_grid,
                }
        safe = {
            damping: {
                name: next((r for r in rows if r["t_c_over_dt"] == 1 / DT_SAFE_FRACTION), None)
                for name, rows in per.items()
            }
            for damping, per in data.items()
        }
        safe_ok = all(
            r is not None and r["stable"] and r["restitution_error"] < 0.01
            for per in safe.values()
            for r in per.values()
        )
        case.record(
            measured={"stable": measured, "energy_within_10pct": whole_run, "accurate": accurate},
            expected={"linear_limit": linear},
            tolerance="measured ≥ linear limit (rounded down to the grid); stable and accurate at t_c/15",
            passed=all(c["measured"] >= c["linear_on_grid"] for c in compared.values()) and safe_ok,
            details={
                "why": "the linear bound is the classical stability limit of each scheme; the flat contact "
                r"is linear up to $l(\delta) = 2(s - \delta)$ with $\delta/s \approx 3 \times 10^{-3}$. "
                "DT_SAFE_FRACTION = 1/15 is what "
                "dempoly lets through without a warning, so it must be stable and accurate.",
                "compared_with_linear_limit": compared,
                "linear_limit_dt_over_t_c": linear,
                "t_c_over_linear_limit": {d: {k: 1 / v for k, v in x.items()} for d, x in linear.items()},
                "scan": data,
                "at_DT_SAFE_FRACTION": safe,
                "at_DT_SUGGEST_FRACTION": {
                    d: {n: next((r["restitution_error"] for r in rows if r["t_c_over_dt"] == 50), None)
                        for n, rows in per.items()}
                    for d, per in data.items()
                },
            },
        )  # fmt: skip
        fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
        for ax, (damping, per) in zip(axes, data.items(), strict=True):
            for name, rows in per.items():
                colour, marker = STYLE[name]
                x = [1 / r["t_c_over_dt"] for r in rows]
                err = [max(r["restitution_error"], 1e-12) for r in rows]
                ax.semilogy(x, err, marker=marker, color=colour, label=LABELS[name])
                bad = [(xx, ee) for xx, ee, r in zip(x, err, rows, strict=True) if not r["stable"]]
                if bad:
                    ax.semilogy(*zip(*bad, strict=True), "x", color="k", ms=9)
                ax.axvline(linear[damping][name], color=colour, ls=":", lw=1)
            ax.axvline(DT_SAFE_FRACTION, color="k", ls="--", lw=0.8, label="DT_SAFE_FRACTION")
            ax.axvline(DT_SUGGEST_FRACTION, color="k", ls="-.", lw=0.8, label="DT_SUGGEST_FRACTION")
            ax.axhline(0.01, color="0.5", lw=0.8)
            ax.set_xscale("log")
            ax.xaxis.set_minor_formatter(NullFormatter())
            ax.set_title(f"flat collisions, {damping}: × = unstable, dotted = linear limit", fontsize=9)
            ax.set_xlabel("dt / t_c")
            ax.set_ylabel("first restitution: |e/e_ODE − 1| (worst phase)")
            ax.legend(fontsize=7)
        case.figure(fig, "integrator_stability")
    assert case.passed, case.summary
