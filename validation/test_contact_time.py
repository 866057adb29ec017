"""Contact duration against impact speed: the power laws of the paper's §2.1 (cases ``contact_time.*``).

F_e = Y·A/l makes the force law follow the shape of the overlap: a flat face gives A ∝ δ (t_c
independent of v), a rounded body A ∝ δ^(3/2) (t_c ∝ v^(−1/5), Hertz), a corner A ∝ δ² (t_c ∝ v^(−1/3)).
Each case simulates head-on collisions at zero gravity, undamped (γ_n = 0, so the power laws are
clean and the force vanishes smoothly at both ends of the contact), with the angles locked
(`analytic_collisions`), over two decades of impact speed. It checks (1) the exponent of a
least-squares fit of log t_c against log v, and (2) every t_c against an integration of the model's
own law F(δ) = Y·A(δ)/l(δ), with A and l written out from geometry (`analytic_contacts`).

The ideal laws are asymptotes. The window v = 1e-3 to 1e-1 m/s keeps the overlap depth between
3e-5 and 3e-3 of the square's side (flat; l = 2·side − 2δ stiffens the contact by δ/side), between
4.5e-4 and 1.8e-2 of the 1024-gon's radius, i.e. at least 95 times its sagitta ρ(1 − cos(π/n)) = 4.7e-6 ρ
(rounded), and between 1.8e-3 and 3.9e-2 of the corner's distance from the centre (corner). Over this
window the model's own law has exponents −0.0002, −0.2015 and −0.3349 (ODE): within the 0.01 of the
ideal ones by a margin. (A 128-gon over the same window would give −0.255: its sagitta is not small
enough compared with the depths; 512 sides give −0.204.)
"""

from __future__ import annotations

import functools
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from dempoly import ContactParams  # noqa: E402

from .analytic_collisions import DENSITY, RADIUS, SIDE, Y, simulate_collision  # noqa: E402
from .analytic_contacts import (  # noqa: E402
    collide,
    flat_faces,
    polygon_vertex_down,
    power_law_contact_time,
    regular_polygon_mass,
    square_corner,
    square_mass,
)

SPEEDS = {"quick": np.geomspace(1e-3, 1e-1, 5), "full": np.geomspace(1e-3, 1e-1, 13)}
# Gear6 resolves these undamped collisions to ~1e-6 in t_c at 50 steps per contact (measured; the
# details record a rerun at half the step): the 0.5 % tolerance is left to the physics.
STEPS_PER_CONTACT = {"quick": 50, "full": 200}
N_SIDES = 1024
EXPONENT_TOLERANCE = 0.01
DURATION_TOLERANCE = 0.005
UNDAMPED = ContactParams(gamma_n=0.0)


@functools.cache
def _geometry(name: str):
    """(theory geometry, reduced mass in kg, length scale in m for δ/size, label)."""
    m = square_mass(SIDE, DENSITY)
    if name == "flat-pair":
        return flat_faces(SIDE, wall=False), 0.5 * m, SIDE, "flat: two squares face on"
    if name == "flat-wall":
        return flat_faces(SIDE, wall=True), m, SIDE, "flat: square on a wall"
    if name == "rounded":
        mass = regular_polygon_mass(N_SIDES, RADIUS, DENSITY)
        return polygon_vertex_down(N_SIDES, RADIUS), mass, RADIUS, f"rounded: {N_SIDES}-gon on a wall"
    if name == "corner":
        return square_corner(SIDE), m, SIDE / math.sqrt(2.0), "corner: square at 45° on a wall"
    raise ValueError(name)


def _ideal_exponent(p: float) -> float:
    return (1.0 - p) / (1.0 + p)


def _fit_exponent(v, t) -> float:
    return float(np.polyfit(np.log(v), np.log(t), 1)[0])


@functools.cache
def _law(name: str, mode: str) -> dict:
    """Simulated and theoretical t_c(v) of one geometry (cached: the figure reuses every law)."""
    geometry, mass, size, label = _geometry(name)
    p, kappa = geometry.asymptote
    steps = STEPS_PER_CONTACT[mode]
    rows = []
    for v in SPEEDS[mode]:
        theory = collide(geometry, mass, float(v), Y)
        ideal = power_law_contact_time(p, Y * kappa, mass, float(v))
        # dt from the ideal law: a resolution choice, independent of the value being checked
        sim = simulate_collision(name, float(v), ideal / steps, UNDAMPED, n=N_SIDES)
        rows.append(
            {
                "v": float(v),
                "t_sim": sim.t_contact,
                "t_ode": theory.t_contact,
                "rel_err": sim.t_contact / theory.t_contact - 1.0,
                "t_ideal": ideal,
                "ode_over_ideal": theory.t_contact / ideal,
                "delta_max_over_size": theory.delta_max / size,
                "rel_err_counting_steps": sim.t_steps / theory.t_contact - 1.0,
                "dt": sim.dt,
            }
        )
    v = np.array([r["v"] for r in rows])
    finer = simulate_collision(name, float(v[-1]), rows[-1]["dt"] / 2.0, UNDAMPED, n=N_SIDES)
    return {
        "label": label,
        "p": p,
        "exponent_ideal": _ideal_exponent(p),
        "exponent_sim": _fit_exponent(v, [r["t_sim"] for r in rows]),
        "exponent_ode": _fit_exponent(v, [r["t_ode"] for r in rows]),
        "max_rel_err": float(max(abs(r["rel_err"]) for r in rows)),
        "max_rel_err_counting_steps": float(max(abs(r["rel_err_counting_steps"]) for r in rows)),
        "dt_halved_change": abs(finer.t_contact / rows[-1]["t_sim"] - 1.0),
        "steps_per_contact": steps,
        "rows": rows,
    }


def _table(law: dict) -> dict:
    columns = ["v", "t_sim", "t_ode", "rel_err", "t_ideal", "delta_max_over_size", "rel_err_counting_steps"]
    units = ["m/s", "s", "s", "1", "s", "1", "1"]
    return {
        "columns": columns,
        "units": units,
        "rows": [[float(f"{r[c]:.9g}") for c in columns] for r in law["rows"]],
    }


def _why(laws: list[dict]) -> str:
    worst_dt = max(law["dt_halved_change"] for law in laws)
    worst_count = max(law["max_rel_err_counting_steps"] for law in laws)
    ode = ", ".join(f"{law['exponent_ode']:+.4f}" for law in laws)
    return (
        f"$\\pm {EXPONENT_TOLERANCE}$ on the exponent and {DURATION_TOLERANCE:.1%} on each $t_c$ are the "
        f"issue's. The model's own law has exponent {ode} over the window (ODE), inside the "
        f"$\\pm {EXPONENT_TOLERANCE}$; halving $\\Delta t$ changes $t_c$ by at most {worst_dt:.1e} "
        f"(discretization far below the tolerance); counting whole steps instead of interpolating the gap "
        f"would err by up to {worst_count:.1e}."
    )


def _verdict(laws: list[dict]) -> bool:
    return all(
        abs(law["exponent_sim"] - law["exponent_ideal"]) <= EXPONENT_TOLERANCE
        and law["max_rel_err"] <= DURATION_TOLERANCE
        for law in laws
    )


def _record(case, laws: dict[str, dict], geometry_check: float | None = None) -> None:
    """Record the laws; ``geometry_check`` (theory vs shapely) must be < 1e-9 when given."""
    values = list(laws.values())
    extra = {} if geometry_check is None else {"theory A(δ), |r|(δ) vs shapely": geometry_check}
    theory_ok = geometry_check is None or geometry_check < 1e-9
    case.record(
        measured={
            **{f"exponent[{k}]": law["exponent_sim"] for k, law in laws.items()},
            "max |t_sim/t_ode - 1|": max(law["max_rel_err"] for law in values),
        },
        expected={
            **{f"exponent[{k}]": law["exponent_ideal"] for k, law in laws.items()},
            "max |t_sim/t_ode - 1|": 0.0,
        },
        tolerance={"exponent": EXPONENT_TOLERANCE, "t_c relative": DURATION_TOLERANCE},
        passed=_verdict(values) and theory_ok,
        details={
            "why": _why(values),
            **extra,
            **{
                k: {
                    "label": law["label"],
                    "exponent_sim": law["exponent_sim"],
                    "exponent_ode": law["exponent_ode"],
                    "exponent_ideal": law["exponent_ideal"],
                    "steps_per_contact": law["steps_per_contact"],
                    "dt_halved_change_at_top_speed": law["dt_halved_change"],
                    "table": _table(law),
                }
                for k, law in laws.items()
            },
        },
    )


SETUP = (
    "Zero gravity, γ_n = 0, μ = 0, Y = 1e7 N/m, ρ = 5000 kg/m³, thickness 1 m, angles locked "
    "(rotation=False), Gear6 (numpy engine); impact speeds {speeds} m/s; dt = t_ideal(v)/{steps}; "
    "t_c = time with overlap area > 0, opening and closing instants from cubic Hermite interpolation "
    "of the gap between steps."
)


def _setup(mode: str, what: str) -> str:
    speeds = ", ".join(f"{v:.3g}" for v in SPEEDS[mode])
    return f"{what}. " + SETUP.format(speeds=speeds, steps=STEPS_PER_CONTACT[mode])


def test_flat_contact_time(report, mode):
    with report.case(
        "contact_time.flat",
        setup=_setup(mode, "Two 1 mm squares face on (relative speed v), and a square face on to a wall"),
        theory=(
            "A = side·δ, |r| = side/2 − δ/2, l = 4|r| (pair: 2(|r_i|+|r_j|), wall: 4|r_i|), so "
            "F = Y·δ/(2 − 2δ/side) → (Y/2)·δ: t_c → π·sqrt(2m/Y), independent of v (exponent 0). "
            "Each t_c is checked against solve_ivp (DOP853, rtol 1e-11) of m·δ'' = −Y·A(δ)/l(δ)."
        ),
    ) as case:
        laws = {"pair": _law("flat-pair", mode), "wall": _law("flat-wall", mode)}
        _record(case, laws)
    assert case.passed, case.summary


def _geometry_check(depths_over_radius=(1e-4, 1e-3, 1e-2, 5e-2)) -> float:
    """Largest relative difference of the theory's n-gon A(δ) and |r|(δ) from shapely's clipping.

    shapely is independent of both dempoly and `analytic_contacts`: a check of the theory itself.
    """
    from shapely.geometry import Polygon, box

    geometry = _geometry("rounded")[0]
    phi = -0.5 * math.pi + 2.0 * math.pi * np.arange(N_SIDES) / N_SIDES
    polygon = Polygon(np.column_stack((RADIUS * np.cos(phi), RADIUS * np.sin(phi))))
    worst = 0.0
    for x in depths_over_radius:
        delta = x * RADIUS
        cut = polygon.intersection(box(-2 * RADIUS, -2 * RADIUS, 2 * RADIUS, -RADIUS + delta))
        area, arm = geometry.overlap(delta)
        worst = max(worst, abs(area / cut.area - 1.0), abs(arm / -cut.centroid.y - 1.0))
    return worst


def test_rounded_contact_time(report, mode):
    with report.case(
        "contact_time.rounded",
        setup=_setup(mode, f"A regular {N_SIDES}-gon of radius 0.5 mm, one vertex down, against a wall"),
        theory=(
            "A(δ) of the n-gon cut at depth δ (exact polygon clipping) → (4/3)·sqrt(2ρ)·δ^(3/2), "
            "|r| = ρ − centroid height, l = 4|r| → 4ρ: F → Y·(sqrt(2)/3)·δ^(3/2)/sqrt(ρ), "
            "t_c ∝ v^(−1/5). Each t_c is checked against solve_ivp (DOP853, rtol 1e-11) of the exact A, l."
        ),
    ) as case:
        # the theory's own clipping must be right, or the comparison means nothing
        _record(case, {"rounded": _law("rounded", mode)}, geometry_check=_geometry_check())
    assert case.passed, case.summary


def test_corner_contact_time(report, mode):
    with report.case(
        "contact_time.corner",
        setup=_setup(mode, "A 1 mm square at 45°, corner first, against a wall")
        + " The figure (all three laws) is attached to this case.",
        theory=(
            "A = δ² (right-angled corner), |r| = side/√2 − 2δ/3 (triangle centroid), l = 4|r|: "
            "F → Y·δ²/(2√2·side), t_c ∝ v^(−1/3). Each t_c is checked against solve_ivp (DOP853, "
            "rtol 1e-11) of the exact A, l."
        ),
    ) as case:
        _record(case, {"corner": _law("corner", mode)})
        case.figure(_figure(mode), "contact_time_laws")
    assert case.passed, case.summary


def _figure(mode: str):
    """Log–log t_c(v) of the three laws with their ideal power laws, and the departure from them."""
    fig, (ax, dev) = plt.subplots(1, 2, figsize=(11, 4.4))
    styles = {"flat-pair": "C0", "flat-wall": "C1", "rounded": "C2", "corner": "C3"}
    for name, colour in styles.items():
        law = _law(name, mode)
        geometry, mass, _, label = _geometry(name)
        p, kappa = geometry.asymptote
        v = np.array([r["v"] for r in law["rows"]])
        fine = np.geomspace(v[0] / 1.5, v[-1] * 1.5, 50)
        ideal = [power_law_contact_time(p, Y * kappa, mass, float(u)) for u in fine]
        q = law["exponent_ideal"]
        ax.loglog(fine, ideal, "-", color=colour, lw=1, label=f"{label}: ideal ∝ v^{q:+.3f}")
        ax.loglog(v, [r["t_sim"] for r in law["rows"]], "o", color=colour, mfc="none",
                  label=f"  dempoly, fit ∝ v^{law['exponent_sim']:+.4f}")  # fmt: skip
        dev.semilogx(v, [r["t_sim"] / r["t_ideal"] for r in law["rows"]], "o", color=colour, mfc="none")
        dev.semilogx(v, [r["ode_over_ideal"] for r in law["rows"]], "-", color=colour, lw=1)
    ax.set_xlabel("impact speed v (m/s)")
    ax.set_ylabel("contact duration t_c (s)")
    ax.set_title("t_c(v), γ_n = 0: lines ideal power laws, circles dempoly", fontsize=10)
    dev.set_xlabel("impact speed v (m/s)")
    dev.set_ylabel("t_c / ideal power-law t_c")
    dev.set_title("departure from the asymptote: lines ODE of the model's law", fontsize=10)
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=7.5, bbox_to_anchor=(0.5, -0.02))
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    return fig
