"""Studies of what builds a dip (issue 19), each an ensemble on `run_jobs` with its criterion fixed here
before any heap is built, and a page (``validation/studies/<study>/``).

Study a, *disorder* (Luding, PRE 55, 4720, 1997): h1 at μ = 0 relaxed by FIRE, base 97 (top row one
particle), sizes disordered by r ∈ {2/3000, 2/300, 1/30} (`dempoly.heaps.grains`), ``seeds`` heaps
each: the dip D (`dempoly.heaps.measures.dip`) of each heap, its seed mean, standard error and 95 %
interval at each r. The published outcome for frictionless disks on a lattice: a hump (no dip) at small
disorder, a dip at r = 1/30.

Run (resumable: a finished heap is not built again, an interrupted one continues from its checkpoint)::

    nice -n 10 python -m dempoly.heaps.studies disorder --workers 1 --resume
    python -m dempoly.heaps.studies disorder --page-only    # the page from the heaps found
"""

from __future__ import annotations

import argparse
import math
import shlex
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from dempoly._version import __version__
from dempoly.heaps.ensemble import JobOutcome, run_jobs
from dempoly.heaps.measures import dip, seed_statistics
from dempoly.heaps.output import write_json
from dempoly.heaps.paper import recorded_outcomes
from dempoly.heaps.params import HeapParams
from dempoly.heaps.result import load_record
from dempoly.io import atomic_write_text

__all__ = ["DISORDER", "CRITERIA", "disorder_jobs", "disorder_page", "main"]

# Study a's design, fixed before its runs.
DISORDER = {"base": 97, "disorder": (2 / 3000, 2 / 300, 1 / 30), "seeds": 40, "seed": 19}

# Criteria, fixed before the runs. D ≥ 0 by construction, and one disordered heap's base stress is
# dominated by force chains (neighbouring bins differ threefold in a trial heap at r = 1/30, base 97,
# D = 0.15): the maximum over the central third of noisy bins makes a single heap's D, and so the seeds'
# mean D, positive whatever the mean profile. The criterion is therefore judged on the D of the seed-mean
# S_zz, folded about the axis ((S(x) + S(−x))/2: the heaps are mirror-symmetric in distribution), with
# a bootstrap 95 % interval over the seeds (2000 resamples, generator seed 0); the seeds' mean D, its
# standard error and 95 % interval are reported beside it. A dip is a D clearly above a threshold,
# 0.05 of the peak (ten times h1's D without disorder at base 100, 0.005, validation/paper): "hump" if
# the interval lies below it, "dip" if above, else "undecided". The published outcome holds if
# r = 2/3000 gives a hump and r = 1/30 a dip (r = 2/300 is reported, with no criterion).
CRITERIA = {"disorder": {"dip_threshold": 0.05, "hump_at": 2 / 3000, "dip_at": 1 / 30, "bootstrap": 2000}}

STUDIES_DIR = Path("validation/studies")


def disorder_jobs(seeds: int = DISORDER["seeds"], base: int = DISORDER["base"]) -> list[HeapParams]:
    """Study a's heaps: stream k of every r before stream k + 1 (a run stopped early has as many seeds
    of each r)."""
    return [
        HeapParams(kind="h1", base=base, mu=0.0, relaxer="fire", disorder=r, seed=DISORDER["seed"], stream=k)
        for k in range(seeds)
        for r in DISORDER["disorder"]
    ]


def verdict(ci95: list[float], threshold: float) -> str:
    """ "hump", "dip" or "undecided" for a 95 % interval of the mean D (see `CRITERIA`)."""
    lo, hi = ci95
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return "undecided"
    return "hump" if hi < threshold else ("dip" if lo > threshold else "undecided")


def folded_dip(s_zz: np.ndarray) -> float:
    """D (`dip`) of a profile folded about the axis, (S(x) + S(−x))/2 (bins symmetric about x = 0)."""
    s = np.asarray(s_zz, dtype=float)
    return dip(0.5 * (s + s[::-1]))


def bootstrap_dip(profiles: np.ndarray, resamples: int, seed: int = 0) -> dict:
    """`folded_dip` of the seed-mean of ``profiles`` (seeds × bins) and its bootstrap 95 % interval."""
    data = np.asarray(profiles, dtype=float)
    if len(data) < 2:
        return {"D": math.nan, "ci95": [math.nan, math.nan]}
    rng = np.random.default_rng(seed)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "Mean of empty slice", RuntimeWarning)  # a bin empty in all heaps
        draws = [folded_dip(np.nanmean(data[rng.integers(0, len(data), len(data))], axis=0))
                 for _ in range(resamples)]  # fmt: skip
        whole = folded_dip(np.nanmean(data, axis=0))
    return {"D": whole, "ci95": [float(np.percentile(draws, 2.5)), float(np.percentile(draws, 97.5))]}


def _r_name(r: float) -> str:
    for name, value in (("2/3000", 2 / 3000), ("2/300", 2 / 300), ("1/30", 1 / 30)):
        if math.isclose(r, value):
            return name
    return f"{r:g}"


def disorder_page(out: Path, outcomes: list[JobOutcome], command: str, wall_time_s: float) -> dict:
    """``disorder.md``, ``disorder.json`` and ``disorder.png`` in ``out`` from the finished heaps."""
    from dempoly import heap_plots

    threshold = CRITERIA["disorder"]["dip_threshold"]
    rows, figure_data = [], {}
    for r in DISORDER["disorder"]:
        done = [o for o in outcomes if o.ok and math.isclose(o.params.disorder, r)]
        records = [load_record(o.folder) for o in done]
        profiles = [rec.profile() for rec in records]
        d = [dip(p.S_zz) for p in profiles]
        stats = seed_statistics(d)
        averaged = heap_plots.average_profiles(profiles) if profiles else None
        mean_profile = bootstrap_dip([p.S_zz for p in profiles], CRITERIA["disorder"]["bootstrap"])
        rows.append(
            {
                "r": r,
                "r_name": _r_name(r),
                "heaps": len(done),
                "of": sum(math.isclose(o.params.disorder, r) for o in outcomes),
                "unrelaxed": sum(not o.summary["relaxation_criterion_reached"] for o in done),
                "dip": stats,
                "dip_of_mean_profile": mean_profile,
                "verdict": verdict(mean_profile["ci95"], threshold),
                "dips": d,
                "wall_time_s": [o.summary["wall_time_s"] for o in done],
                "steps": [o.summary["steps"] for o in done],
            }
        )
        figure_data[r] = (averaged, d)
    first = {x["r"]: x for x in rows}
    hump, dip_at = CRITERIA["disorder"]["hump_at"], CRITERIA["disorder"]["dip_at"]
    holds = None
    if first[hump]["heaps"] > 1 and first[dip_at]["heaps"] > 1:
        holds = first[hump]["verdict"] == "hump" and first[dip_at]["verdict"] == "dip"
    data = {"dempoly_version": __version__, "study": "disorder", "design": DISORDER, "criteria": CRITERIA,
            "command": command, "wall_time_s": wall_time_s, "results": rows, "published_outcome_holds": holds,
            "labels": [o.params.label for o in outcomes if o.ok]}  # fmt: skip
    write_json(out / "disorder.json", data)
    _figure(out / "disorder.png", figure_data, threshold)
    build_s = sum(sum(x["wall_time_s"]) for x in rows)
    lines = [
        "# Study a: Luding's disorder on the lattice heap, and the dip",
        "",
        f"dempoly {__version__}. h1 (12-gons on the hexagonal lattice, lowest row fixed) at μ = 0, base "
        f"{DISORDER['base']}, relaxed by FIRE; every 12-gon scaled by 1 + ξ, ξ uniform in [−r/2, r/2], on a "
        "lattice widened by 1 + r/2 (`dempoly.heaps.grains`). Seeds: streams of "
        f"`SeedSequence({DISORDER['seed']})`. Luding (PRE 55, 4720, 1997) found for frictionless disks a "
        "hump at small disorder and a dip at r = 1/30.",
        "",
        "**Measure.** D = (max of S_zz over the central third of the base − S_zz at the centre) / peak "
        "S_zz (`dempoly.heaps.measures.dip`; bins of two spacings, the lowest two rows): of each heap, "
        "with the seeds' mean, standard error and 95 % interval (Student's t); and of the seed-mean "
        "profile folded about the axis, with a bootstrap 95 % interval over the seeds.",
        "",
        f"**Criterion** (fixed in `dempoly.heaps.studies.CRITERIA` before the runs): D ≥ 0 by construction "
        "and one heap's D is inflated by its force chains (the maximum over noisy bins), so the verdict "
        f"is judged on the folded seed-mean profile's D: *hump* if its bootstrap 95 % interval lies below "
        f"{threshold}, *dip* if above, else *undecided*. The published outcome holds if r = 2/3000 gives a "
        "hump and r = 1/30 a dip.",
        "",
        "| r | heaps | D of each heap: mean ± s.e. | its 95 % interval | D of the folded seed-mean profile "
        "[95 % bootstrap] | verdict | unrelaxed |",
        "|---|---|---|---|---|---|---|",
    ]
    for x in rows:
        s, m = x["dip"], x["dip_of_mean_profile"]
        lines.append(
            f"| {x['r_name']} | {x['heaps']} of {x['of']} | {s['mean']:.3f} ± {s['sem']:.3f} | "
            f"[{s['ci95'][0]:.3f}, {s['ci95'][1]:.3f}] | {m['D']:.3f} "
            f"[{m['ci95'][0]:.3f}, {m['ci95'][1]:.3f}] | {x['verdict']} | {x['unrelaxed']} |"
        )
    said = {None: "not measured yet", True: "**yes**", False: "**no**"}[holds]
    lines += [
        "",
        f"**Does the published outcome hold here?** {said}.",
        "",
        "![D and S_zz against r](disorder.png)",
        "",
        f"Run: `{command}`. {sum(x['heaps'] for x in rows)} heaps, {build_s / 60:.1f} min of build time (the "
        "heaps' wall times added up, on the project's shared 2-core machine); each heap's wall time and "
        "steps are in `disorder.json`, its summary and profiles in `heaps/<label>/`.",
    ]
    atomic_write_text(out / "disorder.md", "\n".join(lines) + "\n")
    return data


def _figure(path: Path, data: dict, threshold: float) -> None:
    from dempoly import heap_plots

    fig, axes = heap_plots.plt.subplots(1, 2, figsize=(12, 4.5), dpi=120)
    for k, (r, (averaged, d)) in enumerate(data.items()):
        if averaged is None:
            continue
        colour = f"C{k}"
        x = averaged["x"] * 1e3
        mean, sem = averaged["S_zz"]["mean"], averaged["S_zz"]["sem"]
        axes[0].plot(x, mean, "-o", ms=3, color=colour, label=f"r = {_r_name(r)} ({len(d)} seeds)")
        axes[0].fill_between(x, mean - 2 * sem, mean + 2 * sem, color=colour, alpha=0.2, lw=0)
        stats = seed_statistics(d)
        axes[1].plot(np.full(len(d), k) + np.linspace(-0.15, 0.15, len(d)), d, ".", color=colour, alpha=0.6)
        if stats["n"] > 1:
            lo, hi = stats["ci95"]
            axes[1].errorbar([k + 0.3], [stats["mean"]], yerr=[[stats["mean"] - lo], [hi - stats["mean"]]],
                             fmt="s", color=colour, capsize=4)  # fmt: skip
    axes[0].set_xlabel("x (mm)")
    axes[0].set_ylabel("S_zz (Pa, compression > 0)")
    axes[0].set_title("seed-mean S_zz along the base, band ± 2 s.e.", fontsize=9)
    axes[0].legend(fontsize=8)
    axes[1].axhline(threshold, color="0.5", ls="--", lw=1, label=f"criterion threshold {threshold}")
    axes[1].set_xticks(range(len(data)), [f"r = {_r_name(r)}" for r in data])
    axes[1].set_ylabel("dip D (of the peak)")
    axes[1].set_title("D of each heap (dots), seed mean with its 95 % interval (squares)", fontsize=9)
    axes[1].legend(fontsize=8)
    fig.tight_layout()
    heap_plots.save(fig, path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m dempoly.heaps.studies", description=__doc__.split("\n")[0]
    )
    parser.add_argument("study", choices=["disorder"])
    parser.add_argument("--out", default=None, help="folder (default validation/studies/<study>)")
    parser.add_argument("--seeds", type=int, default=DISORDER["seeds"])
    parser.add_argument("--base", type=int, default=DISORDER["base"])
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--resume", action="store_true")
    parser.add_argument("--page-only", action="store_true")
    args = parser.parse_args(argv)
    out = Path(args.out or STUDIES_DIR / args.study)
    jobs = disorder_jobs(args.seeds, args.base)
    start = time.perf_counter()
    if args.page_only:
        outcomes = recorded_outcomes(jobs, out / "heaps")
    else:
        outcomes = run_jobs(jobs, out / "heaps", workers=args.workers, figures=False, resume=args.resume)
    command = shlex.join(
        ["python", "-m", "dempoly.heaps.studies", *(argv if argv is not None else sys.argv[1:])]
    )
    disorder_page(out, outcomes, command, time.perf_counter() - start)
    print(f"page: {(out / 'disorder.md').resolve()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
