"""Validation case ``work_precision.heap``: the heap time step, from base-stress error against cost.

Setup (issue 9, item 3; the study is `benchmarks.heap_dt`, its computation `dempoly.heaps.time_step`):
h1 (μ = 0) and h2 (μ = 0.6, several seeds) built with Gear6 at dt = t_c/k for a few k, t_c =
`dempoly.scene.collision_time` of two heap particles.
Each heap's base profile (S_zz, S_xz in bins of two particles, `Heap.profile`) is compared with the
same heap (same seed) at the finest step.

What theory says: h1 at μ = 0 relaxes to a static equilibrium, which does not depend on dt; what is
left of dt in its base stress is the integration error of the relaxation path plus the residue of
incomplete relaxation, and it must vanish as dt → 0. A poured heap (h2) is a chaotic function of the
whole pouring: two dt pour two different heaps, as two seeds do; if they are independent draws, the
per-seed difference is √2 × the seed spread whatever the dt, so there dt can only be judged by what
the ensemble does (and by whether the pouring survives the step at all).

Quick mode: h1 at base 10 at t_c/10 … t_c/100, h2 at base 8 with 2 seeds at t_c/10, t_c/20 and t_c/50
(well under a minute on two shared cores). Full mode: the base-30 study of `benchmarks.heap_dt` (h1
base 30, h2 base 30 with 8 seeds, t_c/10 … t_c/100; about 25 minutes of CPU). The measured base-30
numbers of the committed benchmark (`benchmarks/results/heap-dt-xeon-2core.json`) are quoted in the
details in both modes.
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

from dempoly.figures.heap_plots import figure_time_step  # noqa: E402
from dempoly.heaps.time_step import (  # noqa: E402
    H1_THRESHOLD,
    collision_time,
    default_k,
    h1_errors,
    h1_results,
    poured_results,
    run_builds,
)

COMMITTED = Path(__file__).resolve().parents[1] / "benchmarks" / "results" / "heap-dt-xeon-2core.json"
# Quick mode compares h2 with t_c/50, not t_c/100: a poured base-8 heap at t_c/100 costs 8–16 s of CPU
# per seed, which would take the case past a minute on a shared machine; t_c/10 is cheap (it blows up
# within a few thousand steps, or not).
SETTINGS = {
    "quick": {"h1_base": 10, "h2_base": 8, "seeds": 2, "h1_k": (10, 20, 50, 100), "h2_k": (10, 20, 50)},
    "full": {"h1_base": 30, "h2_base": 30, "seeds": 8, "h1_k": (10, 20, 50, 100), "h2_k": (10, 20, 50, 100)},
}


def _committed() -> dict | None:
    """The base-30 study committed for this machine, in brief (None if it is not there)."""
    if not COMMITTED.exists():
        return None
    data = json.loads(COMMITTED.read_text())
    h1 = {f"t_c/{r['k']}": r.get("error_S_zz") for r in data["h1"]["rows"]}
    h2 = {
        f"t_c/{r['k']}": None
        if r["error_S_zz_Pa"] is None
        else r["error_S_zz_Pa"] / data["h2"]["spread_S_zz_Pa"]
        for r in data["h2"]["rows"]
    }
    return {
        "file": COMMITTED.name,
        "chosen_dt_over_t_c": data["chosen"]["dt_over_t_c"],
        "why": data["chosen"]["why"],
        "h1_max_dS_zz_over_peak": h1,
        "h2_error_over_seed_spread": h2,
        "h1_wall_time_s": {f"t_c/{r['k']}": r["wall_time_s"] for r in data["h1"]["rows"]},
        "h2_mean_wall_time_s": {f"t_c/{r['k']}": r["mean_wall_time_s"] for r in data["h2"]["rows"]},
        "h2_cpu_time_s": {f"t_c/{r['k']}": r["cpu_time_s"] for r in data["h2"]["rows"]},
        "h2_seeds_not_relaxed": {
            f"t_c/{r['k']}": [s for s, ok in zip(r["seeds"], r["relaxed"], strict=True) if ok is False]
            for r in data["h2"]["rows"]
        },
    }


def test_work_precision_heap(report, mode):
    settings = SETTINGS[mode]
    k_default = default_k()
    committed = _committed()
    # the dt dempoly uses and the one the committed base-30 study recommends are both checked
    checked = sorted({k_default} | ({round(1 / committed["chosen_dt_over_t_c"])} if committed else set()))
    h1_k = sorted({*settings["h1_k"], *checked})
    h2_k = sorted({*settings["h2_k"], *checked})
    with report.case(
        "work_precision.heap",
        setup=f"h1 base {settings['h1_base']} (μ = 0) and h2 base {settings['h2_base']} (μ = 0.6, seeds "
        f"0…{settings['seeds'] - 1}), Gear6, compiled engine, at dt = t_c/k for k in {h1_k} (h1) and "
        f"{h2_k} (h2) (t_c = collision_time of two heap particles = {collision_time():.4g} s; dempoly's "
        f"default heap_dt = t_c/{k_default}). Error: S_zz, S_xz along the base against the same heap "
        "(same seed) at the finest step; h1 as the builder relaxes it and, to separate the integration "
        "error from where the relaxation criterion stops, with relax_energy = 0 (every dt relaxes to the "
        "same cap); cost: wall time of each build (two builds at a time, one numba thread each).",
        theory="h1 at μ = 0 relaxes to a dt-independent static state: its difference to the finest step "
        "must be small, and vanish as dt → 0 when every dt relaxes for the same time. A poured heap is "
        "chaotic in dt: a different dt pours a "
        "different heap, so for h2 the difference is compared with the seed-to-seed spread (≈ √2 × "
        "the spread if the two are independent draws).",
    ) as case:
        jobs = [{"kind": "h1", "base": settings["h1_base"], "mu": 0.0, "seed": 0, "k": k} for k in h1_k]
        jobs += [{**j, "relax_energy": 0.0} for j in jobs]
        jobs += [
            {"kind": "h2", "base": settings["h2_base"], "mu": 0.6, "seed": s, "k": k}
            for s in range(settings["seeds"])
            for k in h2_k
        ]
        records = run_builds(jobs, cache=None, workers=2, log=lambda line: None)
        h1_records = [r for r in records if r["kind"] == "h1" and "relax_energy" not in r]
        h1_equal = [r for r in records if r["kind"] == "h1" and "relax_energy" in r]
        h1 = h1_errors(h1_records)
        h1_eq = h1_errors(h1_equal)
        h2 = poured_results([r for r in records if r["kind"] == "h2"])
        h1_ok = {
            f"t_c/{r['k']}": not r["failed"]
            and r["error_S_zz"] < H1_THRESHOLD
            and r["error_S_xz"] < H1_THRESHOLD
            for r in h1
            if r["k"] in checked
        }
        h2_ok = {f"t_c/{r['k']}": not r["failed"] for r in h2["rows"] if r["k"] in checked}
        passed = all(h1_ok.values()) and all(h2_ok.values())
        case.record(
            measured={
                "h1_max_dS_zz_over_peak": {f"t_c/{r['k']}": r["error_S_zz"] for r in h1},
                "h1_max_dS_xz_over_peak": {f"t_c/{r['k']}": r["error_S_xz"] for r in h1},
                "h1_below_threshold": h1_ok,
                "h2_every_seed_built": h2_ok,
            },
            expected=f"at t_c/{checked} (dempoly's default t_c/{k_default} and the committed study's "
            f"choice): h1 below {H1_THRESHOLD:g} of the peak S_zz; h2 poured without a blow-up for "
            "every seed",
            tolerance=H1_THRESHOLD,
            passed=passed,
            details={
                "why": "1 % of the peak S_zz is issue 9's criterion for h1, far below what the paper's "
                "figures resolve. No rate is asserted: h1's static state does not depend on dt, and what "
                "dt leaves in it is mostly where the relaxation criterion stopped each run (its window is "
                "at least 1000 steps, so a coarser dt relaxes for longer), so the differences need not "
                "shrink with dt (here, of the peak: "
                + ", ".join(f"t_c/{r['k']}: {r['error_S_zz']:.2g}" for r in h1 if not r["failed"])
                + "), while with every dt relaxed to the same cap (h1_equal_time_rows) they are "
                + ", ".join(f"t_c/{r['k']}: {r['error_S_zz']:.2g}" for r in h1_eq if not r["failed"])
                + ". For h2 the per-seed error is recorded against the spread, not asserted: two "
                "seeds do not measure a spread (the standard deviation of n = 2 scatters by ±75 %), and a "
                "chaotic pouring makes the ratio ≈ √2 at every dt; what is asserted is that each checked dt "
                "pours every seed without a blow-up (which dt blow up at base 30: "
                "base_30_study_committed.why). Whether the "
                "relaxation criterion was reached is recorded, not asserted: in the base-30 study some seeds "
                "missed it at the finest step too (base_30_study_committed.h2_seeds_not_relaxed), so it "
                "measures the relaxation cap (issue 9, item 2), not dt.",
                "h1_rows": h1,
                "h1_equal_time_rows": h1_eq,
                "h2_seed_spread_S_zz_Pa": h2["spread_S_zz_Pa"],
                "h2_spread_definition": h2["spread_definition"],
                "h2_error_definition": h2["error_definition"],
                "h2_error_over_spread": {
                    f"t_c/{r['k']}": None
                    if r["error_S_zz_Pa"] is None
                    else r["error_S_zz_Pa"] / h2["spread_S_zz_Pa"]
                    for r in h2["rows"]
                },
                "h2_rows": h2["rows"],
                "base_30_study_committed": committed,
                "h2_relaxed": {f"t_c/{r['k']}": r["relaxed"] for r in h2["rows"]},
            },
        )
        results = {
            "h1": h1_results(h1_records),
            "h1_equal_time": h1_results(h1_equal),
            "h2": h2,
            "chosen": {"k": k_default},
        }
        fig = figure_time_step(results)
        fig.suptitle(
            f"{mode} mode: base-stress error against cost; dempoly's default dt = t_c/{k_default} "
            "(compression positive)"
        )
        case.figure(fig, "work_precision_heap")
    assert case.passed, case.summary
