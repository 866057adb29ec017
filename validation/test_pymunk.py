"""Cross-check with pymunk: the friction scenes built in a rigid-body engine (see `pymunk_scenes`).

The same shapes (1 mm² regular polygons on a face), masses (ρ·A·1 m), friction coefficients and
gravity in both codes; pymunk's copy is dynamically similar (lengths ×2e4, times ×10) and uses
dempoly's flat-contact restitution. dempoly runs softer than the paper in quick mode (Y = 1e5 N/m:
overlaps ~1e-3 of the size) to keep runs short, and at the paper's Y = 1e7 in full mode. Where the
two codes must differ, the difference is predicted and stated: dempoly's overlap-area contact has
a soft vertex, so its n-gons tip at θ_c(Y) < π/n (`scenes_friction.face_fold`, friction.tip).
"""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pytest

from dempoly import Simulation, suggest_dt

from . import pymunk_scenes as ps
from .pymunk_scenes import (
    column_layout,
    dempoly_stack,
    pile_extent,
    pymunk_incline,
    pymunk_stack,
    pyramid_floor_friction,
    pyramid_layout,
    run_pymunk,
)
from .scenes_friction import (
    AREA,
    RHO,
    TURNING,
    G,
    classify_incline,
    face_fold,
    incline_regime,
    incline_scene,
    incline_simulation,
    inradius,
    run_traced,
    size,
    slide_acceleration,
    time_unit,
)

S = size()
T0 = time_unit()
WEIGHT = RHO * AREA * 1.0 * G
SLIDE_BOUND = 0.05  # in units of s: "slide" when the centre moved further
SLIDE_RESULTS: list[dict] = []  # filled by the incline grids, read by test_slide_acceleration


def _stiffness(mode: str) -> float:
    return 1e5 if mode == "quick" else 1e7


# (μ values, θ values in degrees, cells left out) per shape and mode; every cell is at least 2.5°
# from the boundaries of the rigid and of the model's phase diagram, except the "gap" cells that
# lie between θ_c(Y) and π/n on purpose (there the codes must disagree).
GRIDS = {
    ("square", "quick"): ((0.3, 1.3), (10, 25, 42, 55), {(1.3, 10), (0.3, 55)}),
    ("hexagon", "quick"): ((0.2, 1.2), (6, 16, 26, 40), {(1.2, 6), (0.2, 40)}),
    ("square", "full"): ((0.3, 0.6, 0.75, 1.3, 2.0), (10, 20, 27, 34, 40, 48, 56, 68), set()),
    ("hexagon", "full"): ((0.15, 0.35, 0.47, 0.8, 1.2), (4, 12, 16, 22, 34, 42, 55), set()),
}
SIDES = {"square": 4, "hexagon": 6}


def _dempoly_cell(n, mu, theta, Y, duration):
    """Release on the incline as in friction.tip: the floor spring pre-loaded with the friction a rigid
    body would get at once, min(m g sin θ, μ m g cos θ)."""
    preload = min(WEIGHT * math.sin(theta), mu * WEIGHT * math.cos(theta))
    sim = incline_simulation(incline_scene(n, mu, theta, Y), preload=preload)
    trace = run_traced(sim, duration, every=5, stop_angle=math.pi / n, follow_until=2 * duration).arrays()
    return trace, sim.state.step


def _slide_fit(trace):
    late = trace["t"] > 0.25 * trace["t"][-1]
    return float(np.polyfit(trace["t"][late], trace["vx"][late], 1)[0])


@pytest.mark.parametrize("shape", ["square", "hexagon"])
def test_incline_grid(report, mode, shape):
    n = SIDES[shape]
    mus, thetas, skip = GRIDS[(shape, mode)]
    Y = _stiffness(mode)
    fold = face_fold(n, Y)
    duration = (3.0 if mode == "quick" else 5.0) * T0
    with report.case(
        f"pymunk.incline.{shape}",
        setup=(
            f"a {shape} (1 mm²) released at rest on a face, gravity tilted by θ, μ × θ = {list(mus)} × "
            f"{list(thetas)}° (less {sorted(skip)}); {duration / T0:.0f} T0 (followed to "
            f"{2 * duration / T0:.0f} T0 if it has turned by > {TURNING} rad by then) or until it turned by "
            f"π/n. dempoly: Y = {Y:g} N/m, reference engine, dt = suggest_dt, floor spring pre-loaded with "
            f"the static friction (see friction.tip). pymunk: {ps.STEPS_PER_T0} steps per T0, "
            f"{ps.ITERATIONS} iterations, friction μ and restitution set per contact. Labels: tip if turned "
            f"by > π/n, else slide if moved > {SLIDE_BOUND} s, else stick"
        ),
        theory=(
            "rigid body released at rest (docs/design.md §9, incline): stick iff tan θ <= μ and θ <= π/n; a "
            "sliding n-gon tips too iff μ > tan(π/n) (friction torque μ N h against the face's reach h "
            "tan(π/n)). dempoly: the same diagram with π/n replaced by the model's tipping angle θ_c = "
            f"{math.degrees(fold):.2f}° (π/n = {180 / n:.0f}°; friction.tip); its sliding-tip boundary moves "
            "to μ = tan θ_c by the same torque balance"
        ),
    ) as case:
        cells, disagreements = [], []
        for mu in mus:
            for theta_deg in thetas:
                if (mu, theta_deg) in skip:
                    continue
                theta = math.radians(theta_deg)
                rigid = incline_regime(n, mu, theta)
                model = incline_regime(n, mu, theta, tip_angle=fold)
                trace_d, steps = _dempoly_cell(n, mu, theta, Y, duration)
                pm = pymunk_incline(n, mu, theta)
                trace_p = run_pymunk(pm, duration, stop_angle=math.pi / n, follow_until=2 * duration)
                trace_p = trace_p.arrays()
                got_d = classify_incline(trace_d, n, S, SLIDE_BOUND * S)
                got_p = classify_incline(trace_p, n, S, SLIDE_BOUND * S)
                cell = {
                    "mu": mu,
                    "theta_deg": theta_deg,
                    "rigid_theory": rigid,
                    "model_theory": model,
                    "dempoly": got_d["label"],
                    "pymunk": got_p["label"],
                    "dempoly_displacement_s": got_d["displacement"],
                    "pymunk_displacement_s": got_p["displacement"],
                    "dempoly_turn_rad": got_d["max_turn_rad"],
                    "pymunk_turn_rad": got_p["max_turn_rad"],
                    "dempoly_steps": steps,
                    "pymunk_friction_read_back": sorted(pm.seen_friction),
                }
                if got_d["label"] == "slide" and got_p["label"] == "slide":
                    a = slide_acceleration(mu, theta)
                    SLIDE_RESULTS.append(
                        {
                            "shape": shape,
                            "mu": mu,
                            "theta_deg": theta_deg,
                            "a_theory_over_g": a / G,
                            "dempoly_a_over_g": _slide_fit(trace_d) / G,
                            "pymunk_a_over_g": _slide_fit(trace_p) / G,
                        }
                    )
                cells.append(cell)
                if got_d["label"] != got_p["label"]:
                    disagreements.append(
                        {
                            **{k: cell[k] for k in ("mu", "theta_deg", "dempoly", "pymunk")},
                            "explained": rigid != model,
                            "why": (
                                f"θ lies between the model's tipping angle {math.degrees(fold):.2f}° and "
                                "π/n: the soft vertex of the overlap model tips where a rigid body stands"
                                if rigid != model
                                else "not predicted"
                            ),
                        }
                    )
        read_back_ok = all(c["pymunk_friction_read_back"] in ([], [c["mu"]]) for c in cells)
        ok_d = all(c["dempoly"] == c["model_theory"] for c in cells)
        ok_p = all(c["pymunk"] == c["rigid_theory"] for c in cells)
        agree = sum(c["dempoly"] == c["pymunk"] for c in cells)
        table = [
            f"μ={c['mu']:<5} θ={c['theta_deg']:>4}°  rigid {c['rigid_theory']:<5} model "
            f"{c['model_theory']:<5} dempoly {c['dempoly']:<5} pymunk {c['pymunk']:<5}"
            for c in cells
        ]
        case.record(
            measured={"cells_agreeing": agree, "disagreements": len(disagreements)},
            expected={"cells_agreeing": sum(c["rigid_theory"] == c["model_theory"] for c in cells)},
            tolerance="labels exact per cell",
            passed=bool(ok_d and ok_p and read_back_ok and all(d["explained"] for d in disagreements)),
            details={
                "why": (
                    "labels are categorical; cells keep >= 2.5° from every boundary so that the label does "
                    "not hinge on the run length. Passed: dempoly matches the model's diagram, pymunk the "
                    "rigid one in every cell, and every disagreement between the codes is a predicted gap "
                    "cell"
                ),
                "table": table,
                "disagreements": disagreements,
                "dempoly_matches_model_theory": ok_d,
                "pymunk_matches_rigid_theory": ok_p,
                "pymunk_arbiter_friction_equals_mu": read_back_ok,
                "model_tipping_angle_deg": math.degrees(fold),
                "Y": Y,
                "cells": cells,
            },
        )
        case.figure(_phase_figure(case.name, n, mus, thetas, cells, fold), f"pymunk_incline_{shape}")
    assert case.passed, case.summary


def _phase_figure(title, n, mus, thetas, cells, fold):
    fig, ax = plt.subplots(figsize=(6, 4.5))
    top = max(thetas) * 1.1
    mu_max = max(mus) * 1.1
    mu_line = np.linspace(0, mu_max, 200)
    ax.plot(mu_line, np.degrees(np.arctan(mu_line)), "k-", lw=0.8, label="tan θ = μ")
    # the tip region: θ > edge to the right of μ = tan(edge), and everything above it
    for edge, style, name in ((math.pi / n, "k", "rigid, π/n"), (fold, "C3", "model, θ_c")):
        ax.plot([math.tan(edge), mu_max], [math.degrees(edge)] * 2, color=style, ls="--", lw=0.8, label=name)
        ax.plot([math.tan(edge)] * 2, [math.degrees(edge), top], color=style, ls="--", lw=0.8)
    marker = {"stick": "s", "slide": ">", "tip": "o"}
    for c in cells:
        ax.scatter(
            c["mu"], c["theta_deg"], s=140, marker=marker[c["pymunk"]], facecolors="none", edgecolors="C0"
        )
        ax.scatter(c["mu"], c["theta_deg"], s=40, marker=marker[c["dempoly"]], color="C3")
    for label, m in marker.items():
        ax.scatter([], [], marker=m, color="gray", label=label)
    ax.set(xlabel="μ", ylabel="θ (deg)", title=f"{title}: large open = pymunk, small filled = dempoly")
    ax.legend(fontsize=7, loc="lower right")
    return fig


def test_slide_acceleration(report, mode):
    if not SLIDE_RESULTS:
        pytest.skip("needs the incline grids in the same session")
    tolerance = 0.01
    with report.case(
        "pymunk.slide_acceleration",
        setup="every grid cell that both codes label slide: downhill velocity fitted by a line for t > T/4",
        theory="a = g (sin θ − μ cos θ) in both codes (docs/design.md §9)",
    ) as case:
        errors_d = [r["dempoly_a_over_g"] / r["a_theory_over_g"] - 1 for r in SLIDE_RESULTS]
        errors_p = [r["pymunk_a_over_g"] / r["a_theory_over_g"] - 1 for r in SLIDE_RESULTS]
        gap = [
            abs(r["dempoly_a_over_g"] - r["pymunk_a_over_g"]) / r["a_theory_over_g"] for r in SLIDE_RESULTS
        ]
        case.record(
            measured={
                "max_dempoly_error": max(map(abs, errors_d)),
                "max_pymunk_error": max(map(abs, errors_p)),
                "max_gap": max(gap),
            },
            expected=0.0,
            tolerance=tolerance,
            passed=bool(
                max(gap) < tolerance
                and max(map(abs, errors_d)) < tolerance
                and max(map(abs, errors_p)) < tolerance
            ),
            details={
                "why": "1 %, the requirement of friction.slide, for each code against theory and for their "
                "difference",
                "cells": SLIDE_RESULTS,
            },
        )
    assert case.passed, case.summary


# -- stacking ----------------------------------------------------------------------------------------


def _stacks(mode):
    """Layouts and their number of stacked contacts (rows, counting the floor contact)."""
    rows, count = (3, 3) if mode == "quick" else (4, 6)
    return {"pyramid": (pyramid_layout(rows, 12), rows), "column": (column_layout(count, 6), count)}


def _contact_tolerance(layout, Y, layers):
    """Largest height or width difference (units of s) the two codes' contact compliance allows.

    dempoly: each of ``layers`` contacts on a vertical path compresses by at most the whole pile's
    weight over the flat-face stiffness k = Y a / (4h) (l = 4h for a wall or two equal bodies);
    pymunk: by at most its collision slop (0.1 unit = 0.005 s) per contact.
    """
    n = layout[0][0]
    h = inradius(n)
    a = 2 * h * math.tan(math.pi / n)
    elastic = len(layout) * WEIGHT * 4 * h / (Y * a)
    slop = 0.1 / ps.LENGTH_SCALE
    return layers * (elastic + slop) / S


@pytest.mark.parametrize("stack", ["pyramid", "column"])
def test_stacking(report, mode, stack):
    layout, layers = _stacks(mode)[stack]
    Y = _stiffness(mode)
    duration = ({"pyramid": 3.0, "column": 2.0}[stack] if mode == "quick" else 8.0) * T0
    tol = _contact_tolerance(layout, Y, layers)
    n = layout[0][0]
    with report.case(
        f"pymunk.stack.{stack}",
        setup=(
            f"{len(layout)} regular {n}-gons (1 mm²) "
            + (
                f"in a {layers}-row pyramid on the hexagonal lattice (contacts at ±60°, the paper's h1 "
                "geometry)"
                if stack == "pyramid"
                else "in a column, face on face"
            )
            + ", touching, released at rest on a flat floor, μ = 0.6 and μ = 0 (all contacts); "
            f"{duration / T0:.0f} T0. dempoly: Y = {Y:g} N/m, γ_n = 0.1, reference engine, dt = suggest_dt. "
            f"pymunk: {ps.STEPS_PER_T0} steps per T0 and twice that (labels must not change). Standing: "
            "height and width within 5 % of the start; collapsed otherwise"
        ),
        theory=(
            (
                "the upper rows push the lower ones apart along the ±60° contact normals and nothing but "
                "floor friction holds the outer bottom bodies: with μ = 0 no equilibrium exists (collapse); "
                "with frictionless body contacts the rigid statics (pyramid_floor_friction) needs a floor "
                f"friction of {pyramid_floor_friction(layers):.3f} for {layers} rows, so μ = 0.6 can stand"
            )
            if stack == "pyramid"
            else "all contact normals are vertical, so the column stands with or without friction"
        ),
    ) as case:
        start = pile_extent([ps.flat_polygon(k) + p for k, p in layout])
        expected = {0.6: "standing", 0.0: "collapsed" if stack == "pyramid" else "standing"}
        results = {}
        for mu in (0.6, 0.0):
            scene = dempoly_stack(layout, mu, Y)
            sim = Simulation(scene, suggest_dt(scene), engine="reference")
            sim.run(until=duration)
            world = sim.model.body_world_vertices(sim.state.q)
            ext_d = pile_extent([world[k, : sim.model.counts[k]] for k in range(len(layout))])
            ext_p = {}
            for factor in (1, 2):
                saved = ps.STEPS_PER_T0
                ps.STEPS_PER_T0 = saved * factor
                try:
                    pm = pymunk_stack(layout, mu)
                    while pm.time < duration - 1e-12:
                        pm.step()
                finally:
                    ps.STEPS_PER_T0 = saved
                ext_p[factor] = pile_extent(pm.world_vertices())
            results[mu] = {
                "dempoly": {**ext_d, "label": _stack_label(ext_d, start)},
                "pymunk": {**ext_p[1], "label": _stack_label(ext_p[1], start)},
                "pymunk_half_dt": {**ext_p[2], "label": _stack_label(ext_p[2], start)},
                "dempoly_steps": sim.state.step,
            }
        labels_ok = all(
            r[code]["label"] == expected[mu]
            for mu, r in results.items()
            for code in ("dempoly", "pymunk", "pymunk_half_dt")
        )
        standing = [mu for mu in results if expected[mu] == "standing"]
        gaps = {
            mu: {q: abs(results[mu]["dempoly"][q] - results[mu]["pymunk"][q]) for q in ("height", "width")}
            for mu in standing
        }
        sizes_ok = all(g < tol for v in gaps.values() for g in v.values())
        case.record(
            measured={
                f"mu={mu}": {c: results[mu][c]["label"] for c in ("dempoly", "pymunk")} for mu in results
            },
            expected={f"mu={mu}": expected[mu] for mu in results},
            tolerance={"height_and_width_of_standing_piles_s": tol},
            passed=bool(labels_ok and sizes_ok),
            details={
                "why": (
                    "labels exact; for a standing pile the two codes differ only by contact compliance: "
                    "dempoly's elastic overlap (at most the whole weight on each of the stacked contacts) "
                    "plus pymunk's slop per contact (see _contact_tolerance). Collapsed piles have no "
                    "common final shape (a frictionless pile keeps spreading; restitution models differ), "
                    "so their sizes are reported only"
                ),
                "start": start,
                "results": {f"mu={mu}": r for mu, r in results.items()},
                "standing_size_differences_s": {f"mu={mu}": g for mu, g in gaps.items()},
            },
        )
    assert case.passed, case.summary


def _stack_label(extent, start):
    steady = (
        abs(extent["height"] / start["height"] - 1) < 0.05
        and abs(extent["width"] / start["width"] - 1) < 0.05
    )
    return "standing" if steady else "collapsed"
