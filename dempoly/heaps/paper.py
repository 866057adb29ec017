"""The paper's Fig. 2 and Fig. 3 at paper scale, and a page that sets each of its statements beside the
measured figure (``dempoly paper``).

The jobs: h1 at μ = 0, 0.3 and 0.6 (the lattice is not random: one heap each), and ``seeds`` heaps of
h2 and of h3 (streams of ``numpy.random.SeedSequence(seed)``), all at ``base`` (paper: 100). The page
``paper.md`` lists the paper's statements (§3, §4) with the quantity that tests each, the criterion
(fixed here, before any heap is built), the seed mean and spread, and whether it holds. The figures
are drawn by the caller's `PaperDrawer` (``dempoly paper`` passes
`dempoly.figures.heap_plots.draw_paper_figures`): the heaps never draw (docs/design.md §8).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np

from dempoly._version import __version__
from dempoly.errors import DempolyError, InvalidParameterError
from dempoly.formats.io import atomic_write_text
from dempoly.heaps.ensemble import JobOutcome, ensemble_params, recorded_failures
from dempoly.heaps.measures import dip
from dempoly.heaps.output import write_json
from dempoly.heaps.params import HeapParams
from dempoly.heaps.result import Heap, HeapRecord, load, load_record
from dempoly.stress import BaseProfile, axis_difference

__all__ = ["jobs", "statements", "write", "recorded_outcomes", "comparison_table", "PaperDrawer",
           "H1_FRICTION", "CRITERIA"]  # fmt: skip

# Draws the page's figures: called with the folder, Fig. 2's heaps (one per kind, or None when their
# state files are not kept: the figure on disk is kept) and Fig. 3's profiles (per kind, the seeds), it
# writes ``fig2.png`` and ``fig3.png`` there and returns their paths by name (``fig2``, ``fig3``).
PaperDrawer = Callable[
    [Path, Mapping[str, Heap] | None, Mapping[str, Sequence[BaseProfile]]], Mapping[str, Path]
]

H1_FRICTION = (0.0, 0.3, 0.6)  # the paper's three friction coefficients (§3.1)
# the figures' alt texts on the page (what a reader who cannot see them is told)
FIG2_ALT = (
    "Fig. 2: the heaps h1, h2 and h3 drawn one above the other, coloured by pressure, with their force "
    "networks"
)
FIG3_ALT = (
    "Fig. 3: S_zz and S_xz along the base for each heap kind, seeds averaged (left), and the angle φ of "
    "the major principal axis (right)"
)

# Each "barely", "similar" or "not dramatically" of the paper made a number, before measuring.
CRITERIA = {
    "h1_slope_deg": 0.05,  # h1 measures 30° to this (its elastic compression lowers it by ~0.015°)
    "h1_friction": 0.10,  # largest change of S_zz or S_xz with μ, relative to the peak S_zz at μ = 0
    "S_zz_similar": 0.25,  # rms difference of the seed-mean S_zz to h1's, relative to h1's peak
    "phi_change_deg": 20.0,  # mean |φ − φ_h1| over the bins: "does not change dramatically"
}


def jobs(
    base: int = 100,
    seeds: int = 8,
    seed: int = 0,
    engine: str | None = None,
    grains: str = "12-gon",
    impact_speed: float | None = None,
) -> list[HeapParams]:
    """The heaps of the paper's Fig. 2 and 3: h1 at three μ, ``seeds`` heaps each of h2 and h3 (of the
    grain set ``grains`` poured at ``impact_speed``, m/s; None: the default pour's 0.42 m/s)."""
    # h1 at μ = 0 relaxed by FIRE: rocking frictionless 12-gons are hardly damped, and at base 100 the
    # dynamic relaxation's bottom forces are still 2e-3 of the peak from rest when its cap (1.02 s) is
    # reached; FIRE reaches the rest the dynamics tends to (to 1e-5 of the peak at base 30, where both
    # converge; validation heaps.relaxation.*). At μ > 0 the rest depends on the path: the paper's
    # dynamic relaxation, which meets the criterion there.
    out = [
        HeapParams(kind="h1", base=base, mu=mu, engine=engine, relaxer="fire" if mu == 0 else "dynamic")
        for mu in H1_FRICTION
    ]
    pour = {"base": base, "engine": engine, "grains": grains, "impact_speed": impact_speed}
    h2 = ensemble_params("h2", seeds, seed=seed, **pour)
    h3 = ensemble_params("h3", seeds, seed=seed, **pour)
    # h2 and h3 by turns: a run stopped early has as many seeds of each
    return out + [p for pair in zip(h2, h3, strict=True) for p in pair]


def _mean_std(values) -> dict:
    a = np.asarray(values, dtype=float)
    return {
        "mean": float(np.mean(a)),
        "std": float(np.std(a, ddof=1)) if a.size > 1 else 0.0,
        "n": int(a.size),
    }


def _fmt(stat: dict, unit: str = "", digits: int = 2) -> str:
    if stat["n"] > 1:
        return f"{stat['mean']:.{digits}f} ± {stat['std']:.{digits}f}{unit} ({stat['n']} seeds)"
    return f"{stat['mean']:.{digits}f}{unit}"


def statements(h1: dict, h2: list, h3: list) -> list[dict]:
    """Each statement of the paper with its measured figure: ``h1`` maps μ to a heap, ``h2``, ``h3`` are
    lists of heaps (seeds)."""
    from dempoly.stress import average_profiles

    # a run stopped early may lack one of the random heaps: its statements say so
    randoms = {k: hs for k, hs in (("h2", h2), ("h3", h3)) if hs}

    out = []
    h1_0 = h1[0.0]
    p0 = h1_0.profile()
    peak = float(np.nanmax(p0.S_zz))
    slopes = {mu: h.shape()["angle_height_base_deg"] for mu, h in h1.items()}
    flanks = {mu: h.shape()["angle_deg"] for mu, h in h1.items()}
    out.append(
        {
            "paper": "h1: the slope is 30° by construction (§3.1)",
            "measure": "slope of the flanks (a line fitted to each flank's outermost centres, mean of "
            "the two) of h1 at μ = 0, 0.3, 0.6",
            "measured": ", ".join(f"μ = {mu:g}: {v:.3f}°" for mu, v in flanks.items()),
            "criterion": f"within {CRITERIA['h1_slope_deg']}° of 30°",
            "holds": all(abs(v - 30.0) < CRITERIA["h1_slope_deg"] for v in flanks.values()),
            "data": flanks,
        }
    )
    change = {}
    for mu, h in h1.items():
        if mu == 0.0:
            continue
        p = h.profile()
        change[mu] = (
            max(float(np.nanmax(np.abs(p.S_zz - p0.S_zz))), float(np.nanmax(np.abs(p.S_xz - p0.S_xz)))) / peak
        )
    out.append(
        {
            "paper": "h1: the stress distribution did not change noticeably with the friction coefficient "
            "(§3.1)",
            "measure": "largest change of S_zz or S_xz in any bin from μ = 0, relative to the peak S_zz",
            "measured": ", ".join(f"μ = {mu:g}: {v:.4f}" for mu, v in change.items()),
            "criterion": f"< {CRITERIA['h1_friction']}",
            "holds": all(v < CRITERIA["h1_friction"] for v in change.values()),
            "data": change,
        }
    )
    angle = {k: _mean_std([h.shape()["angle_height_base_deg"] for h in hs]) for k, hs in randoms.items()}
    out.append(
        {
            "paper": "the angles of repose of h2 and h3 are smaller than h1's, due to the impacts on the "
            "top (§3)",
            "measure": "atan(2H/W), H the height, W the lowest layer's span (for h1 exactly 30° "
            "only when its top row is one particle, base = 1 mod 3), seed mean ± standard deviation",
            "measured": f"h1 {slopes[0.0]:.2f}°; "
            + "; ".join(f"{k} {_fmt(a, '°', 1)}" for k, a in angle.items()),
            "criterion": "seed mean + 1 std below h1's angle",
            "holds": all(a["mean"] + a["std"] < slopes[0.0] for a in angle.values()),
            "data": {"h1": slopes[0.0], **angle},
        }
    )
    averaged = {k: average_profiles([h.profile() for h in hs]) for k, hs in randoms.items()}
    similar = {}
    for k, avg in averaged.items():
        d = avg["S_zz"]["mean"] - p0.S_zz
        similar[k] = {
            "rms_difference_over_peak": float(np.sqrt(np.nanmean(d**2)) / peak),
            "peak_ratio": float(np.nanmax(avg["S_zz"]["mean"]) / peak),
        }
    out.append(
        {
            "paper": "S_zz is similar for all three heaps (§4)",
            "measure": "rms over the bins of (seed-mean S_zz − h1's S_zz) / h1's peak; ratio of the peaks",
            "measured": "; ".join(
                f"{k}: {v['rms_difference_over_peak']:.3f} (peaks {v['peak_ratio']:.2f})"
                for k, v in similar.items()
            ),
            "criterion": f"rms difference < {CRITERIA['S_zz_similar']} of the peak",
            "holds": all(v["rms_difference_over_peak"] < CRITERIA["S_zz_similar"] for v in similar.values()),
            "data": similar,
        }
    )
    dips = {"h1": _dip(p0.S_zz, np.zeros_like(p0.S_zz))}
    for k, avg in averaged.items():
        dips[k] = _dip(avg["S_zz"]["mean"], avg["S_zz"]["sem"])
    out.append(
        {
            "paper": "no relative minimum of the pressure under the apex (§4)",
            "measure": "max S_zz over the central third − S_zz at the centre, relative to the peak, against "
            "twice the standard error of the seed mean at the centre",
            "measured": "; ".join(
                f"{k}: dip {v['dip']:.3f} (2 s.e. {v['two_sem']:.3f})" for k, v in dips.items()
            ),
            "criterion": "dip ≤ 2 standard errors (no significant minimum)",
            "holds": all(v["dip"] <= v["two_sem"] + 1e-12 for v in dips.values()),
            "data": dips,
        }
    )
    phi = {}
    for k, avg in averaged.items():
        # φ is an axis: the seed mean is the seed-mean tensor's axis, the difference taken mod 180°
        d = np.abs(axis_difference(avg["phi_deg"]["mean"], p0.phi_deg))
        phi[k] = {"mean_abs_deg": float(np.nanmean(d)), "max_abs_deg": float(np.nanmax(d))}
    out.append(
        {
            "paper": "the orientation φ of the major principal axis does not change dramatically between "
            "the heaps (§4)",
            "measure": "mean (and max) over the bins of the size of φ − φ_h1 taken modulo 180° "
            "(in [0°, 90°]), φ the major axis of the seed-mean stress tensor",
            "measured": "; ".join(
                f"{k}: {v['mean_abs_deg']:.1f}° (max {v['max_abs_deg']:.1f}°)" for k, v in phi.items()
            ),
            "criterion": f"mean < {CRITERIA['phi_change_deg']}°",
            "holds": all(v["mean_abs_deg"] < CRITERIA["phi_change_deg"] for v in phi.values()),
            "data": phi,
        }
    )
    misfit = {"h1": _mean_std([h1_0.shape()["triangle_rms_misfit"]])}
    misfit |= {k: _mean_std([h.shape()["triangle_rms_misfit"] for h in hs]) for k, hs in randoms.items()}
    fill = {k: _mean_std([h.shape()["fill_ratio"] for h in hs]) for k, hs in randoms.items()}
    out.append(
        {
            "paper": "h3 is not triangular: its particles reorder as it compactifies under its own weight "
            "(§3)",
            "measure": "rms departure of the outline from the best symmetric tent, relative to the height",
            "measured": "; ".join(f"{k} {_fmt(v, '', 3)}" for k, v in misfit.items())
            + "; fill ratio "
            + "; ".join(f"{k} {_fmt(v, '', 2)}" for k, v in fill.items()),
            "criterion": "h3's seed mean above h1's and h2's",
            "holds": None
            if "h3" not in misfit
            else misfit["h3"]["mean"] > max(v["mean"] for k, v in misfit.items() if k != "h3"),
            "data": {"misfit": misfit, "fill_ratio": fill},
        }
    )
    return out


def _verdict(holds: bool | None) -> str:
    return "not measured (no heap finished)" if holds is None else ("yes" if holds else "**no**")


def _num(value, spec: str) -> str:
    """``value`` formatted, or "—" where there is none (a heap too small for a slope: NaN, JSON null)."""
    return "—" if value is None or not math.isfinite(value) else format(value, spec)


def _dip(s_zz: np.ndarray, sem: np.ndarray) -> dict:
    """The dip D (`dempoly.heaps.measures.dip`) and twice the standard error at the centre, of the peak."""
    centre = s_zz.size // 2
    return {
        "dip": dip(s_zz),
        "two_sem": float(2.0 * (sem[centre] if np.isfinite(sem[centre]) else 0.0) / np.nanmax(s_zz)),
    }


def comparison_table(columns: list[tuple[str, list[dict] | None]]) -> str:
    """A Markdown table of the paper's statements judged by several runs: one row per statement, one
    column per run (``(title, statements)``; the statements as `statements` returns them and paper.json
    keeps them, each with ``measured`` and ``holds``; None: a run not made), each cell the verdict and
    the measured figure; a last row counts the statements holding.

    Raises
    ------
    InvalidParameterError
        Two runs judge different statements (a ``paper`` text differs, or their counts): their
        verdicts would be set side by side under the wrong statement.
    """
    given = [found for _, found in columns if found is not None]
    if not given:
        raise InvalidParameterError("comparison_table needs at least one run's statements")
    names = [s.get("paper") for s in given[0]]
    for found in given[1:]:
        theirs = [s.get("paper") for s in found]
        if len(theirs) != len(names) or any(a and b and a != b for a, b in zip(names, theirs, strict=True)):
            raise InvalidParameterError(f"the runs judge different statements: {names} against {theirs}")
    names = [next((f[k]["paper"] for f in given if f[k].get("paper")), f"statement {k + 1}")
             for k in range(len(names))]  # fmt: skip
    lines = ["| the paper says | " + " | ".join(title for title, _ in columns) + " |",
             "|---|" + "---|" * len(columns)]  # fmt: skip
    for k, name in enumerate(names):
        cells = []
        for _, found in columns:
            if found is None:
                cells.append("not run")
                continue
            measured = found[k].get("measured")
            cells.append(_verdict(found[k]["holds"]) + ("" if not measured else f": {measured}"))
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    counts = ["—" if f is None else f"{sum(s['holds'] is True for s in f)} of {len(f)}" for _, f in columns]
    lines.append("| **statements holding** | " + " | ".join(f"**{c}**" for c in counts) + " |")
    return "\n".join(lines) + "\n"


def recorded_outcomes(jobs: list[HeapParams], out: str | Path) -> list[JobOutcome]:
    """The outcomes of ``jobs`` as their folders in ``out`` record them, building nothing: a job whose
    folder holds ``summary.json`` (of the job's parameters) and ``profiles.json`` has its summary, one
    that failed (``out/failures.json``, `dempoly.heaps.ensemble.record_failure`) its recorded error, the
    others the error "not built". The state files are not needed (a committed page keeps none)."""
    failures = recorded_failures(out)
    outcomes = [JobOutcome(p, Path(out) / p.label) for p in jobs]
    for o in outcomes:
        try:
            record = load_record(o.folder)
            same = record.params == o.params
        except (DempolyError, TypeError, ValueError):
            same = False
        o.summary = record.summary if same else None
        failed = failures.get(o.params.label, {})
        known = failed.get("parameters") == o.params.to_dict()
        o.error = None if same else (failed["error"] if known else "not built")
    return outcomes


def write(
    out: str | Path, outcomes: list[JobOutcome], wall_time_s: float, draw: PaperDrawer | None = None
) -> dict[str, Path]:
    """``paper.json``, ``paper.md`` and, with ``draw``, the figures in ``out`` from the finished jobs.

    The statements and Fig. 3 come from each heap's ``summary.json`` and ``profiles.json``
    (`load_record`); Fig. 2 draws the heaps and needs their state files: where one is missing (a
    committed page keeps none) an existing ``fig2.png`` is kept and the page says so. Returns the
    paths by name: ``paper_md``, ``paper_json``, then those ``draw`` returns (``fig2``, ``fig3``).
    """
    out = Path(out)
    heaps: list[tuple[JobOutcome, HeapRecord]] = [(o, load_record(o.folder)) for o in outcomes if o.ok]
    h1 = {o.params.mu: h for o, h in heaps if o.params.kind == "h1"}
    h2 = [h for o, h in heaps if o.params.kind == "h2"]
    h3 = [h for o, h in heaps if o.params.kind == "h3"]
    if 0.0 not in h1 or not (h2 or h3):
        raise InvalidParameterError(
            f"the page needs h1 at μ = 0 and at least one finished heap of h2 or h3 in {out}; "
            f"found h1 at μ = {sorted(h1)}, {len(h2)} of h2, {len(h3)} of h3 "
            "(build them first: dempoly paper without --page-only)"
        )
    found = statements(h1, h2, h3)
    first = {"h1": h1[0.0]} | {k: hs[0] for k, hs in (("h2", h2), ("h3", h3)) if hs}
    drawn = all((r.folder / "state.npz").is_file() for r in first.values())
    profiles = {"h1": [h1[0.0].profile()]}
    profiles |= {k: [h.profile() for h in hs] for k, hs in (("h2", h2), ("h3", h3)) if hs}
    figures = {}
    if draw is not None:
        figures = draw(out, {k: load(r.folder) for k, r in first.items()} if drawn else None, profiles)
    base = outcomes[0].params.base
    runs = [
        {"label": o.params.label, "kind": o.params.kind, "mu": o.params.mu, "seed": o.params.seed,
         "stream": o.params.stream, "wall_time_s": o.summary["wall_time_s"], "steps": o.summary["steps"],
         "n_particles": o.summary["n_particles"],
         "relaxation_reached": o.summary["relaxation_criterion_reached"],
         "angle_deg": o.summary["angle_of_repose_deg"]}
        for o in outcomes if o.ok
    ]  # fmt: skip
    builds = sum(r["wall_time_s"] for r in runs)
    import os

    machine = f"{os.cpu_count()} cores"
    data = {"dempoly_version": __version__, "base": base, "wall_time_s": wall_time_s,
            "build_time_s": builds, "machine": machine, "not_built": [o.params.label for o in outcomes
            if not o.ok and o.error == "not built"],
            "statements": found, "runs": runs,
            "failed": [o.params.label for o in outcomes if not o.ok]}  # fmt: skip
    json_path = write_json(out / "paper.json", data)
    lines = [
        f"# The paper's heaps at base {base}, measured",
        "",
        f"dempoly {__version__}; {len(runs)} heaps (h1 at μ = {', '.join(f'{m:g}' for m in h1)}; "
        f"{len(h2)} of h2, {len(h3)} of h3, μ = {h2[0].params.mu if h2 else math.nan:g}); "
        f"{builds / 60:.1f} min of build time (the heaps' wall times added up; {machine}), dt = t_c/20, "
        "the compiled engine. The criteria were fixed before the heaps were built "
        "(`dempoly.heaps.paper.CRITERIA`). Spreads are standard deviations over the seeds. φ is an axis, "
        "defined modulo 180°: a heap kind's φ is the major axis of its seed-mean stress tensor, and "
        "differences of φ are taken modulo 180° (pages written before issue 19 averaged φ over the "
        "seeds as a plain number, which put two seeds at 16.9° and 174.3° at 95.6°, perpendicular to "
        "both; the φ statement is judged anew on the same heaps).",
        "",
        "| the paper says | measured as | measured | criterion | holds |",
        "|---|---|---|---|---|",
    ]
    lines += [f"| {s['paper']} | {s['measure']} | {s['measured']} | {s['criterion']} | "
              f"{_verdict(s['holds'])} |" for s in found]  # fmt: skip
    fig2_note = [] if drawn else [
        "", "Fig. 2 is kept from the run that built the heaps: drawing it needs their state files, which "
        "are not kept here; the statements and Fig. 3 are computed from each heap's summary.json and "
        "profiles.json."]  # fmt: skip
    lines += ["", f"![{FIG2_ALT}](fig2.png)", *fig2_note, "", f"![{FIG3_ALT}](fig3.png)", "", "## Runs", "",
              "| heap | particles | slope | steps | relaxation | wall time |",
              "|---|---|---|---|---|---|"]  # fmt: skip
    lines += [f"| {r['label']} | {r['n_particles']} | {_num(r['angle_deg'], '.2f')}° | {r['steps']} | "
              f"{'reached' if r['relaxation_reached'] else 'cap'} | {r['wall_time_s']:.0f} s |"
              for r in runs]  # fmt: skip
    md = out / "paper.md"
    atomic_write_text(md, "\n".join(lines) + "\n")
    return {"paper_md": md, "paper_json": json_path, **figures}
