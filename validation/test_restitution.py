"""Coefficient of restitution of the paper's damped contact (cases ``restitution``, ``restitution.velocity``).

F_n = Y·A/l + γ_n·sqrt(Y·m)·δ' (paper §2.1, α = 0). A flat face makes the elastic part linear
(k = Y/2), so the contact is the damped linear oscillator of docs/design.md §9: e = exp(−η·π/ω_d) with
η = c/(2m), c = γ_n·sqrt(Y·m), ω_d = sqrt(k/m − η²). With the tensile clamp (``tensile=False``) the
force vanishes before δ does, the closed form no longer holds, and e and the contact duration come
from an ODE of the same law (`analytic_contacts.collide`). For rounded and corner contacts the elastic
force is not linear, t_c depends on v, and so does e: the paper's "velocity-dependent restitution
coefficient". For weak damping the energy lost, ∫c·δ'² dt ∝ c·v·δ_max, gives
1 − e ∝ c·t_c/m ∝ v^((1−p)/(1+p)): v^0 (flat), v^(−1/5) (rounded), v^(−1/3) (corner).

Measuring e needs care with dt: the damping force jumps when the overlap opens (by c·v) and, with
the tensile force, when it closes; Gear cannot place a jump inside a step, which leaves an error in
e of up to JUMP_ERROR·(c/m)·dt whose sign depends on where the jump falls in the step
(`analytic_collisions`). dt is chosen from that bound, and not as a whole fraction of t_c, since that
lines the two jumps up on the step grid and makes their errors cancel.
"""

from __future__ import annotations

import functools
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from dempoly import ContactParams  # noqa: E402

from .analytic_collisions import DENSITY, JUMP_ERROR, RADIUS, SIDE, Y, damped_dt, simulate_collision  # noqa: E402
from .analytic_contacts import (  # noqa: E402
    collide,
    damped_linear_oscillator,
    flat_faces,
    polygon_vertex_down,
    regular_polygon_mass,
    square_corner,
    square_mass,
)

TOLERANCE = 0.005
# At most this much of the tolerance goes to the jump error of the integrator (a bound: the measured
# constant is 0.6–0.8 of JUMP_ERROR, so the actual error is ≤ 0.3 %).
JUMP_BUDGET = 0.004
V_FLAT = 0.01  # m/s: δ_max/side ≤ 3e-4, so l(δ) changes e from the closed form by ≤ 2e-4 (ODE)
GAMMAS = {"quick": [0.05, 0.1, 0.2, 0.4], "full": [0.02, 0.05, 0.1, 0.2, 0.4, 0.7, 1.0]}
PAIR_GAMMAS = {"quick": [0.1], "full": [0.05, 0.1, 0.4, 1.0]}
GAMMA_PAPER = 0.1
# Impact speeds (m/s) per geometry. At γ_n = 0.1 a 1 mm corner contact is overdamped below about
# 0.2 m/s (c·t_c/m > 1; the tensile damping holds it, no rebound: see the details' rebound map), and
# a rounded one gets close to that below 0.01 m/s.
SPEEDS = {
    "quick": {"flat-wall": [1e-2, 1e-1, 1.0], "rounded": [1e-2, 1e-1, 1.0], "corner": [0.3, 1.0, 3.0]},
    "full": {
        "flat-wall": list(np.geomspace(1e-2, 1.0, 7)),
        "rounded": list(np.geomspace(3e-3, 1.0, 11)),
        "corner": list(np.geomspace(0.3, 3.0, 7)),
    },
}
# ODE only: where does the contact rebound at all?
REBOUND_MAP = [0.01, 0.03, 0.1, 0.2, 0.3, 1.0]
N_SIDES = 1024
# Steps per (undamped) contact never fewer than this, whatever the jump bound allows.
MIN_STEPS = 100
# Opening phases (fraction of a step) for the measurement of the jump error.
PHASES = [0.05, 0.3, 0.55, 0.8, 0.95]
# 0.382 of a step between t_c and a whole number of steps, so the two jumps do not line up.
OFFSET = 0.382


def _flat(pair: bool):
    m = square_mass(SIDE, DENSITY)
    return flat_faces(SIDE, wall=not pair), (0.5 * m if pair else m)


def _closed_form(gamma_n: float, mass: float) -> tuple[float, float]:
    """(t_c, e) of the damped linear oscillator with k = Y/2 (flat face), reduced mass ``mass``."""
    return damped_linear_oscillator(0.5 * Y, mass, gamma_n * math.sqrt(Y * mass))


def _dt(gamma_n: float, mass: float, t_contact: float) -> float:
    c_over_m = gamma_n * math.sqrt(Y / mass)
    dt = damped_dt(c_over_m, t_contact, JUMP_BUDGET, MIN_STEPS)
    steps = t_contact / dt
    return t_contact / (math.ceil(steps) + OFFSET)


def _flat_run(gamma_n: float, tensile: bool, pair: bool) -> dict:
    geometry, mass = _flat(pair)
    t_cf, e_cf = _closed_form(gamma_n, mass)
    theory = collide(geometry, mass, V_FLAT, Y, gamma_n, tensile)
    dt = _dt(gamma_n, mass, theory.t_contact)
    params = ContactParams(gamma_n=gamma_n, tensile=tensile)
    sim = simulate_collision("flat-pair" if pair else "flat-wall", V_FLAT, dt, params)
    return {
        "gamma_n": gamma_n,
        "e_sim": sim.e,
        "e_closed_form": e_cf,
        "e_ode": theory.e,
        "rel_err_closed_form": sim.e / e_cf - 1.0,
        "rel_err_ode": sim.e / theory.e - 1.0,
        "t_sim": sim.t_contact,
        "t_closed_form": t_cf,
        "t_ode": theory.t_contact,
        "t_force_ode": theory.t_force,
        "rel_err_t_ode": sim.t_contact / theory.t_contact - 1.0,
        "jump_bound": JUMP_ERROR * gamma_n * math.sqrt(Y / mass) * dt,
        "steps_per_contact": theory.t_contact / dt,
    }


def _jump_scan(gamma_n: float, steps: float) -> dict:
    """e over opening phases at a coarse dt: measures the jump error constant of `analytic_collisions`."""
    geometry, mass = _flat(pair=False)
    theory = collide(geometry, mass, V_FLAT, Y, gamma_n)
    dt = theory.t_contact / steps
    params = ContactParams(gamma_n=gamma_n)
    errors = [
        simulate_collision("flat-wall", V_FLAT, dt, params, approach_steps=3.0 + phase).e / theory.e - 1.0
        for phase in PHASES
    ]
    c_dt_over_m = gamma_n * math.sqrt(Y / mass) * dt
    return {
        "gamma_n": gamma_n,
        "steps_per_contact": steps,
        "opening_phases": PHASES,
        "rel_err_e": errors,
        "max_rel_err_over_c_dt_over_m": max(abs(x) for x in errors) / c_dt_over_m,
        "bound_used": JUMP_ERROR,
    }


def _columns(rows: list[dict], keys: list[str]) -> dict:
    return {"columns": keys, "rows": [[float(f"{r[k]:.9g}") for k in keys] for r in rows]}


def test_restitution(report, mode):
    gammas, pair_gammas = GAMMAS[mode], PAIR_GAMMAS[mode]
    with report.case(
        "restitution",
        setup=(
            f"A 1 mm square face on against a wall (and two squares face on, γ_n in {pair_gammas}), "
            f"v = {V_FLAT} m/s, zero gravity, angles locked, Y = 1e7 N/m, ρ = 5000 kg/m³, μ = 0, Gear6 "
            f"(numpy engine); γ_n in {gammas}, with the paper's tensile force and with tensile=False. "
            f"dt from the jump bound (e error ≤ {JUMP_BUDGET:.2%}) and at least {MIN_STEPS} steps per "
            "contact; e = separation speed after the contact / impact speed."
        ),
        theory=(
            "Tensile (paper): e = exp(−η·π/ω_d), t_c = π/ω_d with k = Y/2, η = γ_n·sqrt(Y/m)/2 "
            "(closed form; the model's l = 2·side − 2δ changes e by ≤ 2e-4 at this v, ODE). "
            "tensile=False: solve_ivp (DOP853, rtol 1e-11) of m·δ'' = −max(Y·A/l + c·δ', 0), t_c to δ = 0."
        ),
    ) as case:
        tensile = [_flat_run(g, True, pair=False) for g in gammas]
        pair = [_flat_run(g, True, pair=True) for g in pair_gammas]
        clamped = [_flat_run(g, False, pair=False) for g in gammas]
        scan = _jump_scan(max(gammas), steps=50 + OFFSET)
        err_tensile = max(abs(r["rel_err_closed_form"]) for r in tensile + pair)
        err_clamped = max(abs(r["rel_err_ode"]) for r in clamped)
        err_t_clamped = max(abs(r["rel_err_t_ode"]) for r in clamped)
        keys = ["gamma_n", "e_sim", "e_closed_form", "e_ode", "rel_err_closed_form", "rel_err_ode",
                "t_sim", "t_closed_form", "jump_bound", "steps_per_contact"]  # fmt: skip
        keys_clamped = ["gamma_n", "e_sim", "e_ode", "rel_err_ode", "e_closed_form", "t_sim", "t_ode",
                        "rel_err_t_ode", "t_force_ode", "jump_bound", "steps_per_contact"]  # fmt: skip
        case.record(
            measured={
                "max |e/e_closed - 1| (tensile)": err_tensile,
                "max |e/e_ode - 1| (clamped)": err_clamped,
                "max |t_c/t_ode - 1| (clamped)": err_t_clamped,
            },
            expected={
                "max |e/e_closed - 1| (tensile)": 0.0,
                "max |e/e_ode - 1| (clamped)": 0.0,
                "max |t_c/t_ode - 1| (clamped)": 0.0,
            },
            tolerance=TOLERANCE,
            passed=max(err_tensile, err_clamped, err_t_clamped) <= TOLERANCE,
            details={
                "why": (
                    f"{TOLERANCE:.1%} is the issue's. The damping force jumps at the opening (and closing) "
                    f"inside a step, an error $\\le {JUMP_ERROR} \\, (c/m) \\, \\Delta t$ in $e$ (measured "
                    f"constant {scan['max_rel_err_over_c_dt_over_m']:.2f} over {len(PHASES)} opening phases "
                    f"at $\\gamma_n = {scan['gamma_n']}$); $\\Delta t$ keeps it ≤ {JUMP_BUDGET:.2%}. The "
                    "closed form ignores $l(\\delta)$: the ODE of the model's law differs from it by "
                    f"{max(abs(r['e_ode'] / r['e_closed_form'] - 1) for r in tensile):.1e} at most here."
                ),
                "tensile_wall": _columns(tensile, keys),
                "tensile_pair": _columns(pair, keys),
                "clamped_wall": _columns(clamped, keys_clamped),
                "jump_error_scan": scan,
                "units": "e dimensionless, t in s, v in m/s",
            },
        )
        case.figure(_restitution_figure(tensile, pair, clamped), "restitution_flat")
    assert case.passed, case.summary


@functools.cache
def _velocity_geometries():
    m = square_mass(SIDE, DENSITY)
    return {
        "flat-wall": (flat_faces(SIDE, wall=True), m, "flat: square on a wall"),
        "rounded": (
            polygon_vertex_down(N_SIDES, RADIUS),
            regular_polygon_mass(N_SIDES, RADIUS, DENSITY),
            f"rounded: {N_SIDES}-gon on a wall",
        ),  # fmt: skip
        "corner": (square_corner(SIDE), m, "corner: square at 45° on a wall"),
    }


def _velocity_row(name: str, geometry, mass: float, v: float) -> dict:
    theory = collide(geometry, mass, v, Y, GAMMA_PAPER)
    dt = _dt(GAMMA_PAPER, mass, theory.t_contact)
    sim = simulate_collision(name, v, dt, ContactParams(gamma_n=GAMMA_PAPER), n=N_SIDES)
    return {
        "v": v,
        "e_sim": sim.e,
        "e_ode": theory.e,
        "rel_err_ode": sim.e / theory.e - 1.0,
        "t_sim": sim.t_contact,
        "t_ode": theory.t_contact,
        "delta_max_ode": theory.delta_max,
        "jump_bound": JUMP_ERROR * GAMMA_PAPER * math.sqrt(Y / mass) * dt,
        "steps_per_contact": theory.t_contact / dt,
    }


def _rebound_map(geometry, mass: float) -> list:
    """[v, e] from the ODE alone over REBOUND_MAP; e is "no rebound" where the overlap never closes."""
    out = []
    for v in REBOUND_MAP:
        theory = collide(geometry, mass, v, Y, GAMMA_PAPER)
        out.append([v, float(f"{theory.e:.6g}") if theory.rebound else "no rebound"])
    return out


def test_restitution_velocity(report, mode):
    speeds = SPEEDS[mode]
    listed = "; ".join(f"{k}: {[float(f'{v:.3g}') for v in vs]}" for k, vs in speeds.items())
    with report.case(
        "restitution.velocity",
        setup=(
            f"γ_n = {GAMMA_PAPER} (paper), tensile force (paper): a 1 mm square face on, a {N_SIDES}-gon "
            "(radius 0.5 mm) vertex down and a 1 mm square corner first (45°), each against a wall; "
            f"impact speeds (m/s) {listed}; zero gravity, angles locked, Gear6 (numpy engine), dt from "
            f"the jump bound (e error ≤ {JUMP_BUDGET:.1%}) as in `restitution`."
        ),
        theory=(
            "e(v) from solve_ivp (DOP853, rtol 1e-11) of m·δ'' = −(Y·A(δ)/l(δ) + c·δ') with A, l from "
            "geometry; weak-damping trend 1 − e ∝ c·t_c/m ∝ v^0, v^(−1/5), v^(−1/3) (reported, not asserted)."
        ),
    ) as case:
        results = {}
        for name, (geometry, mass, label) in _velocity_geometries().items():
            rows = [_velocity_row(name, geometry, mass, float(v)) for v in speeds[name]]
            logv = np.log([r["v"] for r in rows])
            results[name] = {
                "label": label,
                "rows": rows,
                "trend_1_minus_e_sim": float(np.polyfit(logv, np.log([1 - r["e_sim"] for r in rows]), 1)[0]),
                "trend_1_minus_e_ode": float(np.polyfit(logv, np.log([1 - r["e_ode"] for r in rows]), 1)[0]),
                "rebound_map_ode": _rebound_map(geometry, mass) if name != "flat-wall" else None,
            }
        trend_weak = {"flat-wall": 0.0, "rounded": -0.2, "corner": -1.0 / 3.0}
        worst = max(abs(r["rel_err_ode"]) for res in results.values() for r in res["rows"])
        keys = ["v", "e_sim", "e_ode", "rel_err_ode", "t_sim", "t_ode", "delta_max_ode", "jump_bound",
                "steps_per_contact"]  # fmt: skip
        measured = {"max |e/e_ode - 1|": worst}
        for k in ("rounded", "corner"):
            measured[f"e[{k}]"] = {f"{r['v']:.3g} m/s": round(r["e_sim"], 5) for r in results[k]["rows"]}
        case.record(
            measured=measured,
            expected={"max |e/e_ode - 1|": 0.0},
            tolerance=TOLERANCE,
            passed=worst <= TOLERANCE,
            details={
                "why": (
                    f"{TOLERANCE:.1%} as in `restitution`; $\\Delta t$ keeps the jump error ≤ "
                    f"{JUMP_BUDGET:.1%}. The velocity trend is reported: the weak-damping exponent of "
                    "$1 - e$ is only the small-$\\gamma_n$ limit."
                ),
                **{
                    k: {
                        "label": res["label"],
                        "table": _columns(res["rows"], keys),
                        "fitted exponent of (1 - e) vs v, dempoly": res["trend_1_minus_e_sim"],
                        "fitted exponent of (1 - e) vs v, ODE": res["trend_1_minus_e_ode"],
                        "weak-damping limit": trend_weak[k],
                        "rebound map [v (m/s), e] (ODE)": res["rebound_map_ode"],
                    }
                    for k, res in results.items()
                },
            },
        )
        case.figure(_velocity_figure(results), "restitution_velocity")
    assert case.passed, case.summary


def _restitution_figure(tensile, pair, clamped):
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    _, mass = _flat(pair=False)
    g = np.linspace(0.0, 1.25 * max(r["gamma_n"] for r in tensile), 200)
    ax.plot(g, [_closed_form(x, mass)[1] for x in g], "k-", lw=1, label="closed form, tensile (paper)")
    ax.plot([r["gamma_n"] for r in tensile], [r["e_sim"] for r in tensile], "o", mfc="none",
            label="dempoly, wall")  # fmt: skip
    ax.plot([r["gamma_n"] for r in pair], [r["e_sim"] for r in pair], "x", label="dempoly, two squares")
    ax.plot([r["gamma_n"] for r in clamped], [r["e_ode"] for r in clamped], "C3-", lw=1,
            label="ODE, tensile=False")  # fmt: skip
    ax.plot([r["gamma_n"] for r in clamped], [r["e_sim"] for r in clamped], "s", color="C3", mfc="none",
            label="dempoly, tensile=False")  # fmt: skip
    ax.set_xlabel("damping constant γ_n")
    ax.set_ylabel("coefficient of restitution e")
    ax.set_title(f"Flat contact, v = {V_FLAT} m/s")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def _velocity_figure(results):
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for colour, res in zip(("C1", "C2", "C3"), results.values(), strict=True):
        v = [r["v"] for r in res["rows"]]
        label = f"{res['label']}, ODE"
        ax.semilogx(v, [r["e_ode"] for r in res["rows"]], "-", color=colour, lw=1, label=label)
        ax.semilogx(v, [r["e_sim"] for r in res["rows"]], "o", color=colour, mfc="none", label="  dempoly")
    ax.set_xlabel("impact speed v (m/s)")
    ax.set_ylabel("coefficient of restitution e")
    ax.set_title(f"Velocity-dependent restitution, γ_n = {GAMMA_PAPER} (paper)")
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    return fig
