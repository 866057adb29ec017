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

Errors in the arguments or the input are printed as one line, ``dempoly: error: …``, with exit status 2
(``dempoly --debug …`` shows the traceback), before any simulation starts; a heap whose relaxation
criterion was not reached exits with status 3 (`EXIT_UNRELAXED`) unless ``--accept-unrelaxed``.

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

from dempoly import checks
from dempoly._version import __version__
from dempoly.errors import DempolyError, InvalidParameterError, StateFileError
from dempoly.io import atomic_write_text, read_json

__all__ = ["main", "write_heap", "load_heap", "HEAP_DEFAULTS", "EXIT_UNRELAXED"]

# What load_heap needs from summary.json.
HEAP_SUMMARY_KEYS = ("kind", "parameters", "floor_level_m", "relaxation", "construction", "wall_time_s")
# Exit status of a heap run whose relaxation criterion was not reached (without --accept-unrelaxed);
# 2 is argparse's and main's for bad input.
EXIT_UNRELAXED = 3

# Defaults of `dempoly heap`: each finishes in about a minute on one core of a small machine with the
# compiled engine (h2 and h3 pour and then avalanche for a while, so they get a smaller base).
# μ: the paper's Fig. 3 shows h1 at μ = 0; its random heaps need friction to come to rest (`heaps.h2`).
HEAP_DEFAULTS = {
    "h1": {"base": 31, "mu": 0.0},
    "h2": {"base": 10, "mu": 0.6},
    "h3": {"base": 10, "mu": 0.6},
    "all": {"base": 13, "mu": None},
}


# The smallest heap the builders make (`dempoly.heaps`); the engines a command may name.
HEAP_MIN_BASE = 4
ENGINE_CHOICES = ["reference", "numpy", "compiled"]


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
    return atomic_write_text(path, json.dumps(_jsonable(data), indent=2, allow_nan=False))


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
    """Rebuild a `dempoly.heaps.Heap` from a folder written by `write_heap` (state.npz + summary.json).

    Raises StateFileError (`dempoly.io`) for a folder that is missing, or whose files cannot be read.
    """
    from dempoly.heaps import Heap
    from dempoly.simulation import Simulation

    out = Path(out)
    if not out.is_dir():
        raise StateFileError(
            out, "no such folder (a heap result is a folder with summary.json and state.npz)"
        )
    summary = read_json(out / "summary.json", required=HEAP_SUMMARY_KEYS)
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
    _check_heap_run(args, [args.kind], out)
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
    return _relaxed_status(args, [heap])


def _heap_all(args: argparse.Namespace) -> int:
    from concurrent.futures import as_completed

    from dempoly import heap_plots, heaps

    out = Path(args.out or "heap-out/all")
    _check_heap_run(args, ["h1"] + ["h2", "h3"] * args.seeds, out)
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
    return _relaxed_status(args, [h for hs in group.values() for h in hs])


def _check_heap_run(args: argparse.Namespace, kinds: list[str], out: Path) -> None:
    """Everything about a heap command that can be checked before a simulation starts.

    The values of single arguments are checked by argparse (`dempoly.checks`); here: their
    combination (the contact parameters, the base each kind needs), the output folder, and the run's
    size (its estimate is printed for a large run; one that cannot fit in memory is refused).
    """
    from dempoly.contact import ContactParams
    from dempoly.heaps import heap_dt

    if out.exists() and not out.is_dir():
        raise InvalidParameterError(
            f"--out {str(out)!r} is a file, not a folder: give a folder for the results"
        )
    parameters = _heap_parameters(args, kinds[0])
    params = ContactParams(mu=parameters["mu"], gamma_n=parameters["gamma_n"])  # refuses by field name
    if parameters["base"] < HEAP_MIN_BASE:
        raise InvalidParameterError(
            f"--base must be at least {HEAP_MIN_BASE} particles, got {parameters['base']}"
        )
    dt = args.dt if args.dt is not None else heap_dt(params)
    relax = args.max_relax_time if args.max_relax_time is not None else 0.02 + 1e-4 * parameters["base"] ** 2
    workers = getattr(args, "workers", 1) if args.kind == "all" else 1
    cost = checks.heap_cost(kinds, parameters["base"], dt, relax, workers=workers)
    checks.check_heap_cost(cost, announce=lambda line: print(line, flush=True))


def _relaxed_status(args: argparse.Namespace, heaps: list) -> int:
    """0, or EXIT_UNRELAXED when a heap's relaxation criterion was not reached (unless accepted)."""
    unrelaxed = [h for h in heaps if not h.summary()["relaxation_criterion_reached"]]
    if not unrelaxed or args.accept_unrelaxed:
        return 0
    names = ", ".join(f"{h.kind} seed {h.parameters['seed']}" for h in unrelaxed)
    print(
        f"dempoly: error: relaxation NOT reached for {names} within --max-relax-time: the stresses are not "
        "those of a heap at rest. Raise --max-relax-time, or pass --accept-unrelaxed to accept the result",
        file=sys.stderr,
    )
    return EXIT_UNRELAXED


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
    parser = _Parser(prog="dempoly", description="2D polygonal DEM after Matuttis & Luding")
    parser.add_argument("--version", action="version", version=f"dempoly {__version__}")
    parser.add_argument("--debug", action="store_true", help="show the traceback of an error")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    demo = sub.add_parser(
        "demo", help="relax a small h1 heap and draw it with its force network and stresses"
    )
    demo.add_argument("--out", default="dempoly-out", help="output folder (default: dempoly-out)")
    demo.add_argument("--engine", default=None, choices=ENGINE_CHOICES, help="engine (default: the fastest)")
    demo.add_argument(
        "--base",
        type=checks.whole_number_arg("--base", minimum=HEAP_MIN_BASE),
        default=16,
        help="particles in the fixed lowest row (default 16)",
    )
    demo.add_argument(
        "--mu", type=checks.real_number_arg("--mu", minimum=0.0), default=0.0, help="friction (default 0)"
    )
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
        type=checks.whole_number_arg("--base", minimum=HEAP_MIN_BASE),
        default=None,
        help="particles in the lowest layer (default: h1 31, h2/h3 10, all 13; the paper: 100)",
    )
    heap.add_argument(
        "--mu",
        type=checks.real_number_arg("--mu", minimum=0.0),
        default=None,
        help="friction coefficient (default: h1 0, h2/h3 0.6)",
    )
    heap.add_argument(
        "--gamma",
        type=checks.real_number_arg("--gamma", minimum=0.0),
        default=0.1,
        help="normal damping gamma_n (default 0.1)",
    )
    heap.add_argument(
        "--seed", type=checks.whole_number_arg("--seed", minimum=0), default=0, help="random seed (default 0)"
    )
    heap.add_argument(
        "--seeds",
        type=checks.whole_number_arg("--seeds", minimum=1),
        default=2,
        help="'all': seeds of h2 and h3 to average (default 2)",
    )
    heap.add_argument(
        "--workers",
        type=checks.whole_number_arg("--workers", minimum=1),
        default=2,
        help="'all': worker processes (default 2)",
    )
    heap.add_argument("--engine", default=None, choices=ENGINE_CHOICES, help="engine (default: the fastest)")
    heap.add_argument(
        "--integrator", default="gear6", choices=["gear6", "gear6-3/20", "verlet"], help="default gear6"
    )
    heap.add_argument(
        "--dt",
        type=checks.real_number_arg("--dt", minimum=0.0, strict=True),
        default=None,
        help="time step in s (default: suggest_dt)",
    )
    heap.add_argument(
        "--accept-unrelaxed",
        action="store_true",
        help=f"exit 0 even if the relaxation criterion was not reached (default: exit {EXIT_UNRELAXED})",
    )
    heap.add_argument(
        "--max-relax-time",
        type=checks.real_number_arg("--max-relax-time", minimum=0.0, strict=True),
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

    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except DempolyError as e:
        # dempoly's own errors say what is wrong and what to change: one line is the whole message
        if args.debug:
            raise
        print(f"dempoly: error: {e}", file=sys.stderr)
        return 2


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (``dempoly: error: …``, exit 2), the usage only with --help."""

    def error(self, message: str):
        self.exit(2, f"dempoly: error: {message} (see '{self.prog} --help')\n")


if __name__ == "__main__":
    sys.exit(main())
