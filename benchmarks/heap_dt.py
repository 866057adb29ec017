"""The heap time step from error against cost: ``python -m benchmarks.heap_dt --out STEM``.

h1 (μ = 0) and h2 (μ = 0.6, several seeds) are built at dt = t_c/10, t_c/20, t_c/50 and t_c/100, with
t_c = `dempoly.scene.collision_time` of two heap particles (the scene `dempoly.heaps.heap_dt` uses;
its suggest_dt, today's default, is t_c/50). Each heap's base profile (`Heap.profile`: S_zz, S_xz in
bins of two particles along the base) is compared with the same heap (same seed) built at the finest
step, and the differences are set against the wall time of each build.

The errors, the criteria (h1 below 1 % of the peak S_zz; h2 against the seed-to-seed spread, or the
ensemble's shift when no dt can be told from a seed) and the choice are computed by
`dempoly.heaps.time_step`, whose docstring states them; the figure is
`dempoly.figures.heap_plots.figure_time_step`. This module is the command line and the Markdown.

A dt at which any build blows up (`SimulationBlowUp`, recorded as data) is never chosen.

The default is the cheapest (largest) dt that meets every criterion that can be met; the JSON says
which criterion decided and why. Writes ``OUT.json`` (every run: dt, its fraction of t_c, wall and
CPU time, steps, particles, relaxation, the profile; the errors, the spread and the choice),
``OUT.md`` and ``OUT.png``. Runs are cached one file per run in ``OUT-runs/`` (not committed), so
an interrupted study resumes and the analysis can be redone without simulating.

``--clearance C`` pours h2/h3 from a source C spacings above the top (`HeapParams.clearance`), i.e. at
another impact speed (`benchmarks.heap_pour`): a faster pour needs its own time-step check.

Run it as the brief of issue 9 says: ``DEMPOLY_THREADS=1 nice -n 5 python -m benchmarks.heap_dt
--out benchmarks/results/heap-dt-xeon-2core`` (two worker processes, one numba thread each).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

from dempoly.heaps.time_step import (
    FRACTIONS,
    analyse,
    collision_time,
    default_k,
    pour_line,
    run_builds,
)
from dempoly.io import write_json


def figure(results: dict, path: Path) -> None:
    """`dempoly.figures.heap_plots.figure_time_step`, saved as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from dempoly.figures.heap_plots import figure_time_step

    fig = figure_time_step(results)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def markdown(results: dict) -> str:
    lines = [
        f"# Heap time step: error against cost ({results['machine']['name']})"
        # a study of another pour says so in its title, where a table of contents shows it
        + "".join(
            f", {name} at base {results[name]['base']}, {results[name]['impact_speed_m_s']:.2f} m/s impact"
            for name in ("h2", "h3")
            if "clearance" in results.get(name, {})
        ),
        "",
        *([f"`{results['command']}`", ""] if "command" in results else []),
        f"t_c = {results['t_c_s']:.4g} s (`collision_time` of two heap particles); today's default "
        f"`heap_dt` = t_c/{results['default_k']} = {results['t_c_s'] / results['default_k']:.4g} s. "
        "Gear6 (c0 = 3/16), compiled engine, "
        f"DEMPOLY_THREADS={results['threads']}, {results['workers']} builds in parallel, "
        f"nice {results.get('nice', 5)}, "
        f"on a machine shared with other work. The builds took {results['sum_of_build_cpu_times_s']:.0f} s "
        f"of CPU ({results['sum_of_build_wall_times_s']:.0f} s of wall time summed over builds).",
        "",
        "Wall times are of builds sharing two cores with other work (the CPU time of each build is "
        "listed beside it; their ratio is the share of a core the build got). Gear6's limit for one "
        "damped contact is 0.18 t_c (`dempoly.scene`); in a hexagonal lattice of face contacts the fastest "
        "mode is √3 faster than a pair's (the largest eigenvalue of the lattice's dynamical matrix is 6k/m, "
        "a free pair's 2k/m), which puts the heap's limit near 0.18/√3 ≈ 0.10 t_c: an estimate, "
        "consistent with every heap blowing up at t_c/10.",
        "",
        f"**Chosen default: dt = t_c/{results['chosen']['k']}.** "
        + " ".join(f"{w}." for w in results["chosen"]["why"]),
        "",
    ]
    for name, title in (
        ("h1", "the builder's relaxation criterion"),
        ("h1_equal_time", "relax_energy = 0: every dt relaxes to the cap, the same simulated time"),
    ):
        if name not in results:
            continue
        d = results[name]
        lines += [
            f"## h1, base {d['base']}, μ = {d['mu']}, {title}: {d['n_particles']} particles; peak S_zz = "
            f"{d['peak_S_zz_Pa']:.4g} Pa",
            "",
            "| dt | dt (s) | steps | wall (s) | CPU (s) | relaxed | max abs dS_zz / peak | "
            "max abs dS_xz / peak |",
            "| --- | --- | --- | --- | --- | --- | --- | --- |",
        ]
        for r in d["rows"]:
            if r["failed"]:
                message = r["failed"]["message"].replace("|", "\\|")
                # the failure spans the six columns after dt: one cell with the message, five empty
                lines.append(f"| t_c/{r['k']} | {r['dt_s']:.3g} | failed: {message} |" + " |" * 5)
                continue
            lines.append(
                f"| t_c/{r['k']} | {r['dt_s']:.3g} | {r['steps']} | {r['wall_time_s']:.1f} | "
                f"{r['cpu_time_s']:.1f} | {r['relaxed']} | {r['error_S_zz']:.2e} | {r['error_S_xz']:.2e} |"
            )
        lines.append("")
    for name in ("h2", "h3"):
        if name not in results:
            continue
        d = results[name]
        lines += [
            f"## {name}, base {d['base']}, μ = {d['mu']}, seeds {d['seeds']}{pour_line(d, ', ')}; "
            "seed spread of S_zz "
            f"{d['spread_S_zz_Pa']:.4g} Pa ({d['spread_definition']}); peak of the seed mean "
            f"{d['peak_mean_S_zz_Pa']:.4g} Pa",
            "",
            f"Error: {d['error_definition']}.",
            "",
            "| dt | particles | particles, mean ± s.e. | angle of repose (°), mean ± s.e. | mean wall (s) | "
            "mean CPU (s) | error S_zz (Pa) | error / spread | error S_xz (Pa) | mean shift (Pa) | "
            "its sampling rms if independent (Pa) |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        ]
        for r in d["rows"]:
            if r["error_S_zz_Pa"] is None:
                lines.append(
                    f"| t_c/{r['k']} | {r['n_particles']} | | | {r['mean_wall_time_s']:.1f} | | "
                    f"failed: seeds {sorted(r['failed'])} of {r['seeds']} |||||"
                )
                continue
            lines.append(
                f"| t_c/{r['k']} | {r['n_particles']} | {r['n_particles_mean']:.1f} ± "
                f"{r['n_particles_standard_error']:.1f} | {r['angle_of_repose_mean_deg']:.1f} ± "
                f"{r['angle_of_repose_standard_error_deg']:.1f} | {r['mean_wall_time_s']:.1f} | "
                f"{np.mean(r['cpu_time_s']):.1f} | {r['error_S_zz_Pa']:.4g} | "
                f"{r['error_S_zz_Pa'] / d['spread_S_zz_Pa']:.3g} | "
                f"{r['error_S_xz_Pa']:.4g} | {r['mean_shift_S_zz_Pa']:.4g} | "
                f"{r['mean_shift_sampling_rms_if_independent_Pa']:.4g} |"
            )
        lines.append("")
        failures = {r["k"]: r["failed"] for r in d["rows"] if r["failed"]}
        for k, f in failures.items():
            lines.append(f"- t_c/{k}: " + "; ".join(f"seed {s} failed: {v['message']}" for s, v in f.items()))
        lines.append("")
    alt = "the base-stress error against the wall time of a heap build for each time step, h1, h2 and h3"
    lines += [f"![{alt}, with the seeds' range]({results['figure']})", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.heap_dt", description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, required=True, help="stem OUT of OUT.json, OUT.md, OUT.png")
    parser.add_argument("--base", type=int, default=30)
    parser.add_argument("--h2-base", type=int, default=None, help="h2's base (default: --base)")
    parser.add_argument("--seeds", type=int, default=4, help="h2 seeds 0 … N−1")
    parser.add_argument("--fractions", type=int, nargs="+", default=list(FRACTIONS), help="k in dt = t_c/k")
    parser.add_argument("--heaps", nargs="+", default=["h1", "h2"], choices=["h1", "h2", "h3"])
    parser.add_argument("--h3-seeds", type=int, default=4, help="h3 seeds 0 … N−1")
    parser.add_argument("--h3-fractions", type=int, nargs="+", help="k for h3 (default: --fractions)")
    parser.add_argument(
        "--clearance",
        type=float,
        default=None,
        help="h2/h3 source height above the top in spacings (HeapParams.clearance; default: dempoly's)",
    )
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--machine", default="xeon-2core")
    args = parser.parse_args(argv)
    from benchmarks.timing import machine

    start = time.perf_counter()
    h2_base = args.base if args.h2_base is None else args.h2_base
    # the key only when asked for, so that the default pour's cached runs keep their names
    pour = {} if args.clearance is None else {"clearance": args.clearance}
    jobs = []
    if "h1" in args.heaps:
        jobs += [{"kind": "h1", "base": args.base, "mu": 0.0, "seed": 0, "k": k} for k in args.fractions]
        jobs += [
            {"kind": "h1", "base": args.base, "mu": 0.0, "seed": 0, "k": k, "relax_energy": 0.0}
            for k in args.fractions
        ]
    if "h2" in args.heaps:
        jobs += [
            {"kind": "h2", "base": h2_base, "mu": 0.6, "seed": s, "k": k, **pour}
            for s in range(args.seeds)
            for k in args.fractions
        ]
    if "h3" in args.heaps:
        jobs += [
            {"kind": "h3", "base": h2_base, "mu": 0.6, "seed": s, "k": k, **pour}
            for s in range(args.h3_seeds)
            for k in args.h3_fractions or args.fractions
        ]
    cache = args.out.parent / f"{args.out.name}-runs"
    print(f"{len(jobs)} heap builds, {args.workers} at a time; cache {cache}", flush=True)
    records = run_builds(jobs, cache, args.workers)
    h1_records = [r for r in records if r["kind"] == "h1" and "relax_energy" not in r]
    h1_equal = [r for r in records if r["kind"] == "h1" and "relax_energy" in r]
    h2_records = [r for r in records if r["kind"] == "h2"]
    results = {
        "machine": machine(args.machine),
        "t_c_s": collision_time(),
        "default_k": default_k(),
        "fractions_k": args.fractions,
        "threads": os.environ.get("DEMPOLY_THREADS"),
        "workers": args.workers,
        "nice": os.nice(0),  # the study's niceness (the docstring's command sets 5)
        "command": "python -m benchmarks.heap_dt " + " ".join(sys.argv[1:] if argv is None else argv),
        **analyse(h1_records, h2_records, h1_equal, [r for r in records if r["kind"] == "h3"]),
        "runs": records,
        "load_average_at_end": [round(x, 2) for x in os.getloadavg()],
        # runs taken from the cache cost this invocation nothing: the sums over the builds say what the
        # study cost, wherever it ran
        "this_invocation_wall_time_s": time.perf_counter() - start,
        "sum_of_build_wall_times_s": float(sum(r["wall_time_s"] for r in records)),
        "sum_of_build_cpu_times_s": float(sum(r["cpu_time_s"] for r in records)),
        "figure": f"{args.out.name}.png",
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    figure(results, args.out.with_suffix(".png"))
    write_json(args.out.with_suffix(".json"), results)  # strict JSON: NaN as null
    args.out.with_suffix(".md").write_text(markdown(results))
    print(f"chosen dt = t_c/{results['chosen']['k']}: " + "; ".join(results["chosen"]["why"]), flush=True)
    print(f"wrote {args.out.with_suffix('.json')}, .md, .png", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
