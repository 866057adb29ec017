"""The ``dempoly`` command: ``dempoly demo``, ``dempoly heap h1|h2|h3|all`` and ``dempoly warm-up``.

``dempoly warm-up`` compiles the compiled engine's kernels into numba's disk cache (or loads them) and
says how long that took: for installers and CI, so that the first real run starts at once.

``dempoly heap KIND`` builds one heap of the paper's §3 (`dempoly.heaps`) and writes to ``--out``:

- ``summary.json``: ``n_particles``, ``total_weight`` and ``base_vertical_force`` (N),
  ``angle_of_repose_deg``, ``steps``, ``simulated_time_s``, ``wall_time_s``, the relaxation criterion
  and whether it was reached, every parameter, the seed, engine, integrator and dt;
- ``profiles.json`` and ``profiles.csv``: the stress along the base per bin (x, S_zz, S_xz, S_xx,
  phi_deg, …; units in the JSON's ``units`` and in the CSV's column names);
- ``state.npz``: the final simulation (`Simulation.load` continues it; `load_heap` re-analyses it);
- ``heap.png`` (particles coloured by pressure, force network) and ``stress.png`` (S_zz, S_xz, φ).

``dempoly heap all`` builds h1 and several seeds of h2 and h3 in parallel and adds the paper's
Fig. 2 (``fig2.png``) and Fig. 3 (``fig3.png``, seeds averaged with their spread).
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path

import numpy as np

from dempoly._version import __version__

__all__ = ["main", "write_heap", "load_heap", "HEAP_DEFAULTS"]

# Defaults of `dempoly heap`: each finishes in about a minute on one core of a small machine with the
# compiled engine (h2 and h3 pour and then avalanche for a while, so they get a smaller base).
# μ: the paper's Fig. 3 shows h1 at μ = 0; its random heaps need friction to come to rest (`heaps.h2`).
HEAP_DEFAULTS = {
    "h1": {"base": 31, "mu": 0.0},
    "h2": {"base": 10, "mu": 0.6},
    "h3": {"base": 10, "mu": 0.6},
    "all": {"base": 13, "mu": None},
}


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.generic):
        return _jsonable(value.item())
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def _write_json(path: Path, data) -> Path:
    path.write_text(json.dumps(_jsonable(data), indent=2, allow_nan=False))
    return path


def write_heap(heap, out: str | Path, figures: bool = True) -> dict[str, Path]:
    """Write a heap's summary, stress profiles, state and figures to the folder ``out``.

    Returns the paths written, by name (``summary``, ``profiles_json``, ``profiles_csv``, ``state``,
    ``heap_png``, ``stress_png``).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    profile = heap.profile()
    paths = {
        "summary": _write_json(out / "summary.json", heap.summary()),
        "profiles_json": _write_json(
            out / "profiles.json", {"kind": heap.kind, "seed": heap.parameters["seed"], **profile.as_dict()}
        ),
        "profiles_csv": out / "profiles.csv",
        "state": heap.sim.save(out / "state.npz"),
    }
    with paths["profiles_csv"].open("w", newline="") as f:
        writer = csv.writer(f)
        # units as name suffixes, like phi_deg: x_m, S_zz_Pa, …, floor_fz_N (n_particles is a count)
        writer.writerow(
            [k if profile.UNITS[k] in ("deg", "1") else f"{k}_{profile.UNITS[k]}" for k in profile.COLUMNS]
        )
        writer.writerows(profile.rows())
    if figures:
        from dempoly import heap_plots

        paths["heap_png"] = heap_plots.save(heap_plots.figure_heap(heap), out / "heap.png")
        paths["stress_png"] = heap_plots.save(heap_plots.figure_stress(heap, profile), out / "stress.png")
    return paths


def load_heap(out: str | Path, engine: str | None = None):
    """Rebuild a `dempoly.heaps.Heap` from a folder written by `write_heap` (state.npz + summary.json)."""
    from dempoly.heaps import Heap
    from dempoly.simulation import Simulation

    out = Path(out)
    summary = json.loads((out / "summary.json").read_text())
    sim = Simulation.load(out / "state.npz", engine=engine)
    return Heap(
        kind=summary["kind"],
        sim=sim,
        parameters=summary["parameters"],
        floor_level=summary["floor_level_m"],
        relaxation=summary["relaxation"],
        construction=summary["construction"],
        wall_time_s=summary["wall_time_s"],
    )


def _describe(heap) -> str:
    s = heap.summary()
    reached = "reached" if s["relaxation_criterion_reached"] else "NOT reached (time cap)"
    return (
        f"{heap.kind} seed {s['seed']}: {s['n_particles']} particles, slope {s['angle_of_repose_deg']:.1f}°, "
        f"floor carries {s['base_vertical_force']:.4g} N of {s['total_weight']:.4g} N "
        f"({100 * s['base_vertical_force_relative_error']:+.3f} %); {s['steps']} steps of "
        f"dt = {s['dt_s']:.3g} s ({s['simulated_time_s']:.3f} s simulated) in {s['wall_time_s']:.1f} s "
        f"with the {s['engine']} engine; relaxation {reached}"
    )


def _heap_parameters(args: argparse.Namespace, kind: str) -> dict:
    defaults = HEAP_DEFAULTS[kind if kind in ("h1", "h2", "h3") else "h1"]
    parameters = {
        "base": args.base if args.base is not None else HEAP_DEFAULTS[args.kind]["base"],
        "mu": args.mu if args.mu is not None else defaults["mu"],
        "gamma_n": args.gamma,
        "seed": args.seed,
        "engine": args.engine,
        "integrator": args.integrator,
    }
    if args.dt is not None:
        parameters["dt"] = args.dt
    if args.max_relax_time is not None:
        parameters["max_relax_time"] = args.max_relax_time
    return parameters


def _heap(args: argparse.Namespace) -> int:
    from dempoly import heaps

    if args.kind == "all":
        return _heap_all(args)
    out = Path(args.out or f"heap-out/{args.kind}")
    parameters = _heap_parameters(args, args.kind)
    print(
        f"dempoly {__version__} heap {args.kind}: base {parameters['base']}, mu = {parameters['mu']}, "
        f"gamma_n = {parameters['gamma_n']}, seed {parameters['seed']}, "
        f"engine {parameters['engine'] or heaps.default_engine()}",
        flush=True,
    )
    heap = heaps.build(args.kind, progress=None, **parameters)
    paths = write_heap(heap, out)
    print(_describe(heap))
    for name, path in paths.items():
        print(f"{name}: {path.resolve()}")
    return 0


def _heap_all(args: argparse.Namespace) -> int:
    from concurrent.futures import as_completed

    from dempoly import heap_plots, heaps

    out = Path(args.out or "heap-out/all")
    out.mkdir(parents=True, exist_ok=True)
    seeds = range(args.seed, args.seed + args.seeds)
    jobs = [("h1", {**_heap_parameters(args, "h1"), "seed": args.seed})]
    jobs += [(kind, {**_heap_parameters(args, kind), "seed": s}) for kind in ("h2", "h3") for s in seeds]
    print(
        f"dempoly {__version__} heap all: h1 and {args.seeds} seed(s) of h2 and h3 at base "
        f"{jobs[0][1]['base']}, {args.workers} worker process(es)",
        flush=True,
    )
    start = time.perf_counter()
    built: dict[int, object] = {}
    with heaps.process_pool(args.workers) as pool:
        futures = {
            pool.submit(heaps.build, kind, **{**p, "progress": False}): k for k, (kind, p) in enumerate(jobs)
        }
        for future in as_completed(futures):
            heap = future.result()
            built[futures[future]] = heap
            print(_describe(heap), flush=True)
    group: dict[str, list] = {"h1": [], "h2": [], "h3": []}
    for k in range(len(jobs)):
        heap = built[k]
        group[heap.kind].append(heap)
        write_heap(heap, out / f"{heap.kind}-seed{heap.parameters['seed']}")
    profiles = {kind: [h.profile() for h in hs] for kind, hs in group.items()}
    heap_plots.save(heap_plots.figure2({kind: hs[0] for kind, hs in group.items()}), out / "fig2.png")
    heap_plots.save(heap_plots.figure3(profiles), out / "fig3.png")
    averaged = {kind: heap_plots.average_profiles(p) for kind, p in profiles.items()}
    _write_json(out / "profiles.json", {"units": profiles["h1"][0].UNITS, "averaged": averaged})
    _write_json(
        out / "summary.json",
        {
            "wall_time_s": time.perf_counter() - start,
            "workers": args.workers,
            "heaps": {kind: [h.summary() for h in hs] for kind, hs in group.items()},
        },
    )
    print(f"Fig. 2: {(out / 'fig2.png').resolve()}")
    print(f"Fig. 3: {(out / 'fig3.png').resolve()}")
    print(f"everything else: {out.resolve()}")
    return 0


def _demo(args: argparse.Namespace) -> int:
    from dempoly import heap_plots, heaps

    out = Path(args.out)
    print(
        f"dempoly {__version__} demo: the paper's heap h1 at base {args.base} — 12-gons of 1 mm on a "
        f"hexagonal lattice, lowest row fixed, mu = {args.mu} — relaxed under gravity",
        flush=True,
    )
    heap = heaps.h1(base=args.base, mu=args.mu, engine=args.engine, progress=None)
    out.mkdir(parents=True, exist_ok=True)
    profile = heap.profile()
    picture = heap_plots.save(heap_plots.figure_heap(heap), out / "demo.png")
    stress = heap_plots.save(heap_plots.figure_stress(heap, profile), out / "demo_stress.png")
    _write_json(out / "demo.json", {**heap.summary(), "profile": profile.as_dict()})
    print(_describe(heap))
    print(f"heap with force network: {picture.resolve()}")
    print(f"stress along the base:   {stress.resolve()}")
    print(f"summary:                 {(out / 'demo.json').resolve()}")
    return 0


def _warm_up(args: argparse.Namespace) -> int:
    from dempoly.engines import UNAVAILABLE

    if "compiled" in UNAVAILABLE:
        print(f"dempoly warm-up: the compiled engine is not available: {UNAVAILABLE['compiled']}")
        return 1
    from dempoly.engines import compiled

    cached = compiled._cached()
    seconds = compiled.ensure_compiled()
    what = "loaded from numba's disk cache" if cached else "compiled into numba's disk cache"
    print(f"dempoly warm-up: the compiled engine's kernels {what} in {seconds:.1f} s")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``dempoly`` console script."""
    parser = argparse.ArgumentParser(prog="dempoly", description="2D polygonal DEM after Matuttis & Luding")
    parser.add_argument("--version", action="version", version=f"dempoly {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    demo = sub.add_parser(
        "demo", help="relax a small h1 heap and draw it with its force network and stresses"
    )
    demo.add_argument("--out", default="dempoly-out", help="output folder (default: dempoly-out)")
    demo.add_argument("--engine", default=None, help="engine (default: the fastest available)")
    demo.add_argument("--base", type=int, default=16, help="particles in the fixed lowest row (default 16)")
    demo.add_argument("--mu", type=float, default=0.0, help="friction coefficient (default 0)")
    demo.set_defaults(func=_demo)

    heap = sub.add_parser(
        "heap",
        help="build a heap of the paper (h1 lattice, h2 rough floor, h3 smooth floor, or all three)",
        description="Build heap h1, h2 or h3 of Matuttis & Luding §3 and write its summary, stress "
        "profiles, state and figures; 'all' builds the three (several seeds of h2, h3) and draws Fig. 2, 3.",
    )
    heap.add_argument("kind", choices=["h1", "h2", "h3", "all"])
    heap.add_argument(
        "--base",
        type=int,
        default=None,
        help="particles in the lowest layer (default: h1 31, h2/h3 10, all 13; the paper: 100)",
    )
    heap.add_argument(
        "--mu", type=float, default=None, help="friction coefficient (default: h1 0, h2/h3 0.6)"
    )
    heap.add_argument("--gamma", type=float, default=0.1, help="normal damping gamma_n (default 0.1)")
    heap.add_argument("--seed", type=int, default=0, help="random seed (h2, h3; default 0)")
    heap.add_argument("--seeds", type=int, default=2, help="'all': seeds of h2 and h3 to average (default 2)")
    heap.add_argument("--workers", type=int, default=2, help="'all': worker processes (default 2)")
    heap.add_argument("--engine", default=None, help="engine (default: the fastest available)")
    heap.add_argument("--integrator", default="gear6", help="gear6 (default), gear6-3/20 or verlet")
    heap.add_argument("--dt", type=float, default=None, help="time step in s (default: suggest_dt)")
    heap.add_argument(
        "--max-relax-time",
        type=float,
        default=None,
        help="cap on the simulated relaxation time in s (default: h1 0.02 + 1e-4·base², h2/h3 0.3 s more)",
    )
    heap.add_argument("--out", default=None, help="output folder (default: heap-out/<kind>)")
    heap.set_defaults(func=_heap)

    warm = sub.add_parser(
        "warm-up",
        help="compile the compiled engine once into numba's disk cache (for installers and CI)",
    )
    warm.set_defaults(func=_warm_up)

    # --- own scenes, films and the conformance kit: `run`, `animate`, `reference` (dempoly.cli_scenes) ---
    from dempoly.cli_scenes import register as register_scene_commands

    register_scene_commands(sub)
    # --- end of own scenes, films and the conformance kit ---

    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
