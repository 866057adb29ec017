"""Validation cases ``heaps.relaxation.*``: the relaxed heap is at rest, and FIRE finds the same rest.

The criterion counts translational and rotational kinetic energy (`dempoly.heaps.relaxation`). A
relaxed heap's bottom-row contact forces must not move when it is relaxed ten times longer: by no
more than 2e-4 of the largest of them (the issue's bound; the force fluctuation it leaves is below the
differences between the heaps the paper compares by three orders of magnitude). At μ = 0 the static
state is a minimum of the energy, which FIRE must find too, to the same bound.
"""

import numpy as np

from dempoly.heaps import continue_relaxation, h1

TOLERANCE = 2e-4  # of the largest bottom-row contact force
SETTINGS = {"quick": {"fire_base": 30, "dynamic_base": 16, "longer": 3}, "full": {"fire_base": 30,
            "dynamic_base": 30, "longer": 10}}  # fmt: skip


def bottom_forces(heap) -> dict:
    """{(i, j): force (N) of fixed body on movable body} for the contacts of the fixed row."""
    c = heap.sim.contacts()
    fixed = heap.sim.model.fixed
    out = {}
    for k in range(len(c)):
        i, j = int(c.i[k]), int(c.j[k])
        if j >= 0 and fixed[i] != fixed[j]:
            out[(min(i, j), max(i, j))] = np.asarray(c.force[k]) * (1.0 if fixed[i] else -1.0)
    return out


def largest_change(a: dict, b: dict) -> float:
    """Largest |F_a − F_b| over the contacts of either (a contact in one only counts in full), over
    the largest |F_a|."""
    peak = max(float(np.hypot(*f)) for f in a.values())
    return max(float(np.hypot(*(a.get(k, 0.0) - b.get(k, 0.0)))) for k in set(a) | set(b)) / peak


def test_fire_relaxation_converged(report, mode):
    base = SETTINGS[mode]["fire_base"]
    with report.case(
        "heaps.relaxation.converged",
        setup=f"h1 at base {base}, μ = 0, relaxed by FIRE to the criterion (translational + rotational "
        "kinetic energy per particle < 1e-9 m g d over a window), then relaxed 9 times as long again",
        theory="a heap at rest: its bottom-row contact forces do not change when it relaxes longer",
    ) as case:
        heap = h1(base=base, mu=0.0, relaxer="fire")
        first = bottom_forces(heap)
        t = heap.relaxation["relaxation_time_s"]
        continue_relaxation(heap, max_relax_time=9.0 * t, relax_energy=1e-300)  # no early stop
        change = largest_change(first, bottom_forces(heap))
        case.record(
            measured=change,
            expected=0.0,
            tolerance=TOLERANCE,
            passed=change < TOLERANCE and heap.relaxation["continued_for_s"] >= 9.0 * t * (1 - 1e-9),
            details={
                "why": "the issue's bound on the bottom-row forces of a converged heap",
                "relaxation_time_s": t,
                "contacts": len(first),
            },
        )
    assert case.passed, case.summary


def test_fire_finds_the_dynamic_rest(report, mode):
    base, longer = SETTINGS[mode]["dynamic_base"], SETTINGS[mode]["longer"]
    with report.case(
        "heaps.relaxation.fire_matches_dynamic",
        setup=f"h1 at base {base}, μ = 0: dynamic relaxation (the paper's) for {longer}× its default cap, "
        "and FIRE to its criterion",
        theory="at μ = 0 the static state is a minimum of elastic + gravitational energy, reached by "
        "any path that dissipates: the bottom-row forces agree",
    ) as case:
        dynamic = h1(base=base, mu=0.0)
        cap = dynamic.params.relax_time_cap()
        continue_relaxation(dynamic, max_relax_time=(longer - 1) * cap, relax_energy=1e-300)
        fire = h1(base=base, mu=0.0, relaxer="fire")
        difference = largest_change(bottom_forces(dynamic), bottom_forces(fire))
        case.record(
            measured=difference,
            expected=0.0,
            tolerance=TOLERANCE,
            passed=difference < TOLERANCE,
            details={
                "why": "the same bound as for convergence: FIRE is as good as relaxing longer",
                "dynamic_relaxation_time_s": dynamic.relaxation["relaxation_time_s"],
                "dynamic_wall_time_s": dynamic.wall_time_s,
                "fire_relaxation_time_s": fire.relaxation["relaxation_time_s"],
                "fire_wall_time_s": fire.wall_time_s,
            },
        )
    assert case.passed, case.summary
