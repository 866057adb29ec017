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
criterion was not reached exits with status 3 (`EXIT_UNRELAXED`) unless ``--accept-unrelaxed``; a large
run prints its estimated memory and time first, and one that cannot fit in memory is refused.

``dempoly heap all`` builds h1 and several seeds of h2 and h3 in parallel and adds the paper's
Fig. 2 (``fig2.png``) and Fig. 3 (``fig3.png``, seeds averaged with their spread).
"""

from __future__ import annotations

import argparse
import errno
import os
import shutil
import signal
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn

from dempoly import outdir
from dempoly._version import __version__
from dempoly.cli import converters
from dempoly.engines import ENGINE_NAMES
from dempoly.errors import DempolyError, OutputFolderError
from dempoly.heaps.params import RELAXERS
from dempoly.integrators import INTEGRATOR_NAMES

__all__ = ["main", "write_heap", "load_heap", "HEAP_DEFAULTS", "EXIT_UNRELAXED"]

# Exit status of a heap run whose relaxation criterion was not reached (without --accept-unrelaxed);
# 2 is argparse's and main's for bad input, 1 a failed job, 130 Ctrl-C.
EXIT_UNRELAXED = 3
# The smallest heap the builders make (`HeapParams.base`); the engines a command may name.
HEAP_MIN_BASE = 4
ENGINE_CHOICES = list(ENGINE_NAMES)
# The grain sets of `dempoly.heaps.grains.GRAIN_SETS`, named here so that `--help` imports no heap code
# (tests/test_cli.py checks that the two agree).
GRAIN_CHOICES = ["12-gon", "12-gon-disperse", "irregular"]

# Defaults of `dempoly heap`: each finishes in about a minute on one core of a small machine with the
# compiled engine (h2 and h3 pour and then avalanche for a while, so they get a smaller base).
# μ: the paper's Fig. 3 shows h1 at μ = 0; its random heaps need friction to come to rest (`heaps.h2`).
HEAP_DEFAULTS = {
    "h1": {"base": 31, "mu": 0.0},
    "h2": {"base": 10, "mu": 0.6},
    "h3": {"base": 10, "mu": 0.6},
    "all": {"base": 13, "mu": None},
}


def _write_json(path: Path, data) -> Path:
    from dempoly.heaps.output import write_json

    return write_json(path, data)


def write_heap(heap, out: str | Path, figures: bool = True) -> dict[str, Path]:
    """Write a heap's folder: `dempoly.heaps.save` (staged, moved into place file by file), with its
    figures ``heap.png`` and ``stress.png`` unless ``figures`` is False."""
    from dempoly.heaps import save

    return save(heap, out, draw=_heap_drawer() if figures else None)


def _heap_drawer():
    """The drawer of a heap folder's figures (`dempoly.figures.heap_plots.draw_heap_figures`), imported
    when a heap is written: matplotlib loads only then, not for ``--help``."""
    from dempoly.figures.heap_plots import draw_heap_figures

    return draw_heap_figures


def load_heap(out: str | Path, engine: str | None = None):
    """Rebuild a `dempoly.heaps.Heap` from a folder written by `write_heap`: `dempoly.heaps.load`."""
    from dempoly.heaps import load

    return load(out, engine=engine)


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


def _heap_params(args: argparse.Namespace, kind: str, **changes):
    """The `HeapParams` of ``kind`` that the arguments ask for (checked: a bad value is named)."""
    from dempoly.heaps import HeapParams

    fields = {
        "kind": kind,
        "base": args.base if args.base is not None else HEAP_DEFAULTS[args.kind]["base"],
        "gamma_n": args.gamma,
        "seed": args.seed,
        "engine": args.engine,
        "integrator": args.integrator,
        "dt": args.dt,
        "max_relax_time": args.max_relax_time,
    }
    # one kind: every option as given (one the kind does not take is refused by name); `all`: each
    # kind takes the options that are its own (disorder h1's, the pour's h2's and h3's)
    for name, value, own in (("grains", args.grains, kind != "h1" or args.grains == "12-gon"),
                             ("disorder", args.disorder, kind == "h1"),
                             ("base_springs", args.base_springs, kind != "h3"),
                             ("protocol", args.protocol, kind != "h1"),
                             ("impact_speed", args.impact_speed, kind != "h1")):  # fmt: skip
        if args.kind != "all" or own:
            fields[name] = value
    mu = args.mu if args.mu is not None else HEAP_DEFAULTS.get(kind, {}).get("mu")
    if mu is not None:
        fields["mu"] = mu
    fields["relaxer"] = args.relaxer or default_relaxer(mu)
    return HeapParams(**{**fields, **changes})


def default_relaxer(mu: float | None) -> str:
    """The relaxer of a heap whose ``--relaxer`` is not given: FIRE at μ = 0, the paper's dynamics else.

    Without friction the heap at rest is a minimum of the elastic and gravitational energy whatever
    the path to it, so FIRE (which only steers the path) reaches the paper's static state; the paper's
    dynamic relaxation of frictionless 12-gons is hardly damped (they rock) and at ``--base 30`` does not
    meet the relaxation criterion within its cap (``dempoly heap h1 --base 30 --mu 0`` ended with exit 3).
    With friction the rest depends on the path (the tangential springs keep it): the paper's dynamics.
    `dempoly.heaps.paper.jobs` makes the same choice.
    """
    return "fire" if mu is not None and mu == 0 else "dynamic"


def _check_out(out: Path) -> Path:
    from dempoly.heaps import check_output_dir

    return check_output_dir(out)


def _heap(args: argparse.Namespace) -> int:
    from dempoly import heaps

    if args.kind == "all":
        return _heap_all(args)
    params = _heap_params(args, args.kind)  # checked before anything runs
    if args.seeds > 1:
        jobs = heaps.members(params, args.seeds)
        _check_cost(jobs, args.workers, args.out or f"heap-out/{args.kind}", args.resume)
        out = _check_out(Path(args.out or f"heap-out/{args.kind}"))
        with outdir.lock(out):
            return _relaxed_status(args, [o.summary for o in _run_ensemble(args, jobs, out)])
    _check_cost([params], 1)
    out = _check_out(Path(args.out or f"heap-out/{args.kind}"))
    with outdir.lock(out):
        return _heap_one(args, params, out)


def _heap_one(args: argparse.Namespace, params, out: Path) -> int:
    """One heap into ``out`` (locked): resumed, or a finished one kept, or built; Ctrl-C keeps the
    checkpoint and says so in one line."""
    from dempoly import heaps
    from dempoly.heaps.ensemble import refuse_other

    print(
        f"dempoly {__version__} heap {args.kind}: base {params.base}, mu = {params.mu}, "
        f"gamma_n = {params.gamma_n}, seed {params.seed}, engine {params.engine or heaps.default_engine()}",
        flush=True,
    )
    outdir.claim(out, "heap")  # a run's (or another command's) folder is refused
    checkpoint = heaps.Checkpoint(out / ".checkpoint", params, every_s=args.checkpoint_every)
    if args.resume:
        status, summary, reason = refuse_other(out, params)
        if status == "finished":
            print(f"{out} holds this heap, finished and verified (manifest.json): nothing to build; run "
                  "without --resume to build it again", flush=True)  # fmt: skip
            checkpoint.remove()  # of this heap, if it was stopped between its save and this removal
            return _relaxed_status(args, [summary])
        if status == "damaged":
            print(f"{out}: {reason}: it is built again", flush=True)
        checkpoint.discard_if_damaged(report=lambda line: print(line, flush=True))
        if checkpoint.exists():
            print(f"resuming from the checkpoint in {checkpoint.folder}", flush=True)
    continued = args.resume and checkpoint.exists() and args.vtk and (out / "vtk").is_dir()
    if (out / "vtk").is_dir() and not continued:  # a new build: an earlier build's series does not
        # stay beside it (its results stay until the new ones replace them, `heaps.save`: Ctrl-C keeps them)
        shutil.rmtree(out / "vtk")
    observers = []
    if args.vtk:
        from dempoly.errors import StateFileError
        from dempoly.formats.vtk import VTKWriter

        try:  # resumed: the series goes on from the checkpoint's time (its numbering continues)
            writer = VTKWriter(out / "vtk", resume=bool(continued))
        except StateFileError as e:
            print(
                f"{out / 'vtk'}: {e.problem} ({Path(e.path).name}): the VTK series starts again", flush=True
            )
            shutil.rmtree(out / "vtk")
            writer = VTKWriter(out / "vtk")
        observers.append((writer, args.vtk))  # a series as it runs: not staged
    try:
        heap = heaps.build(
            params, progress=None, checkpoint=checkpoint, resume=args.resume, observers=observers
        )
    except KeyboardInterrupt:
        kept = (
            f"the checkpoint in {checkpoint.folder} is kept; --resume continues from it"
            if checkpoint.exists()
            else "no checkpoint was written yet (every --checkpoint-every s): a new build starts afresh"
        )
        print(f"dempoly heap: interrupted: {kept}", file=sys.stderr, flush=True)
        raise SystemExit(130) from None
    paths = heaps.save(heap, out, draw=_heap_drawer())
    checkpoint.remove()
    print(_describe(heap))
    for name, path in paths.items():
        print(f"{name}: {path.resolve()}")
    return _relaxed_status(args, [heap.summary()])


def _check_cost(jobs: list, workers: int | None, out: str | None = None, resume: bool = False) -> None:
    """Print a large run's estimated memory and time; refuse one that cannot fit (`dempoly.heaps.cost`).

    With ``resume``, heaps already finished in ``out`` are not counted (they are not built again).
    """
    import os

    from dempoly.heaps import cost

    if resume and out is not None:
        from dempoly.heaps.ensemble import found_outcomes

        jobs = [o.params for o in found_outcomes(jobs, out) if not o.ok]
        if not jobs:
            return
    at_once = workers or os.cpu_count() or 1
    total = cost.heap_cost(
        [p.kind for p in jobs], max(p.base for p in jobs), min(p.time_step() for p in jobs),
        max(p.relax_time_cap() for p in jobs), workers=at_once,
        pour_interval=min((p.pour_interval() for p in jobs if p.kind != "h1"), default=None),
    )  # fmt: skip
    cost.check_heap_cost(total, announce=lambda line: print(line, flush=True))


def _relaxed_status(args: argparse.Namespace, summaries: list[dict]) -> int:
    """0, or EXIT_UNRELAXED when a heap's relaxation criterion was not reached (unless accepted)."""
    # a heap not built (paper --page-only) has no summary: it is reported by its own command, not here
    unrelaxed = [s for s in summaries if s is not None and not s["relaxation_criterion_reached"]]
    if not unrelaxed or args.accept_unrelaxed:
        return 0
    names = ", ".join(
        f"{s['kind']} seed {s['seed']}" + (f" stream {s['stream']}" if s.get("stream") is not None else "")
        for s in unrelaxed
    )
    print(
        f"dempoly: error: relaxation NOT reached for {names} within the relaxation time cap: the stresses "
        "are not those of a heap at rest. Raise --max-relax-time, or pass --accept-unrelaxed to accept it",
        file=sys.stderr,
    )
    return EXIT_UNRELAXED


def _run_ensemble(args: argparse.Namespace, jobs: list, out: Path) -> list:
    """Run ``jobs`` (one folder each in ``out``); Ctrl-C stops them at once, keeping what finished."""
    from dempoly import heaps

    # The resource tracker (a process that multiprocessing starts with this environment) would warn of
    # "leaked semaphores" after the immediate exit of a Ctrl-C (`_exit_now`), which skips the finalizers
    # that release them; it releases them itself, so its warning says nothing a user can act on.
    quiet = "ignore::UserWarning:multiprocessing.resource_tracker"
    os.environ["PYTHONWARNINGS"] = ",".join(filter(None, [os.environ.get("PYTHONWARNINGS"), quiet]))
    where = (args.scheduler or "a local dask cluster") if heaps.dask_available() else "a local process pool"
    workers = args.workers or "one per core"
    print(
        f"dempoly {__version__}: {len(jobs)} heap(s) on {where} ({workers} worker(s)), into {out.resolve()}",
        flush=True,
    )
    try:
        outcomes = heaps.run_jobs(
            jobs, out, scheduler=args.scheduler, workers=args.workers, resume=args.resume,
            checkpoint_every=args.checkpoint_every, draw=_heap_drawer(),
        )  # fmt: skip
    except KeyboardInterrupt:
        print(f"dempoly: interrupted: the finished heaps are in {out.resolve()}; --resume continues the "
              "others", file=sys.stderr, flush=True)  # fmt: skip
        _exit_now(130)
    failed = [o for o in outcomes if not o.ok]
    for o in failed:
        print(f"failed: {o.params.label}:\n{o.error}", file=sys.stderr)
    if failed:
        raise SystemExit(1)
    return outcomes


def _exit_now(status: int) -> None:
    """End the process at once with ``status``, the output folders' locks released: after a Ctrl-C of
    an ensemble, dask's and tornado's shutdown would race with the cancelled tasks (a traceback from
    their event loop once in a few tries); the checkpoints and finished heaps are on disk already."""
    import logging
    import multiprocessing

    logging.getLogger("distributed").setLevel(logging.CRITICAL)  # a nanny's "Restarting worker" is noise
    for child in multiprocessing.active_children():  # workers still starting (an exit would orphan them)
        child.kill()
    sys.stdout.flush()
    sys.stderr.flush()
    outdir.release_all()
    os._exit(status)


def _heap_all(args: argparse.Namespace) -> int:
    from dempoly import heaps

    h1 = _heap_params(args, "h1")
    jobs = [h1] + [p for kind in ("h2", "h3") for p in heaps.members(_heap_params(args, kind), args.seeds)]
    _check_cost(jobs, args.workers, args.out or "heap-out/all", args.resume)
    out = _check_out(Path(args.out or "heap-out/all"))
    with outdir.lock(out):
        return _heap_all_locked(args, jobs, out)


def _top_identity(args: argparse.Namespace, jobs: list) -> dict:
    """What the top-level files of ``heap all`` or ``paper`` are of: the command's size and its heaps."""
    return {"base": jobs[0].base, "seeds": args.seeds, "heaps": sorted(p.label for p in jobs)}


def _check_top(args: argparse.Namespace, out: Path, command: str, identity: dict, files: tuple) -> None:
    """Before any work: with ``--resume``, the top-level files of ``out`` (the figures and summary beside
    the heaps' folders) are verified against its manifest; a finished result of other heaps is refused,
    never replaced; a damaged one is said and written again at the end."""
    if not args.resume:
        return
    verdict = outdir.verify(out, command, identity, result_files=files)
    if verdict.status == "other":
        raise OutputFolderError(
            f"{out}: {verdict.reason}. --resume continues the same command with the same heaps and never "
            "replaces a finished result: give another --out, or run without --resume to build it anew"
        )
    if verdict.status == "damaged":
        print(f"{out}: {verdict.reason}: its figures and summary are written again", flush=True)


def _record_top(out: Path, command: str, identity: dict, files: list[Path]) -> None:
    """The top-level files written: listed in ``out``'s manifest (`dempoly.outdir.write_manifest`)."""
    outdir.write_manifest(out, files, command, identity)


def _heap_all_locked(args: argparse.Namespace, jobs: list, out: Path) -> int:
    from dempoly import heaps
    from dempoly.figures import heap_plots
    from dempoly.stress import average_profiles

    start = time.perf_counter()
    identity = _top_identity(args, jobs)
    _check_top(args, out, "heap all", identity, ("fig2.png", "fig3.png", "summary.json", "profiles.json"))
    outcomes = _run_ensemble(args, jobs, out)
    (out / outdir.MANIFEST_NAME).unlink(missing_ok=True)  # a folder stopped while writing has none
    group: dict[str, list] = {"h1": [], "h2": [], "h3": []}
    for o in outcomes:
        group[o.params.kind].append(heaps.load(o.folder))
    profiles = {kind: [h.profile() for h in hs] for kind, hs in group.items()}
    heap_plots.save(heap_plots.figure2({kind: hs[0] for kind, hs in group.items()}), out / "fig2.png")
    heap_plots.save(heap_plots.figure3(profiles), out / "fig3.png")
    averaged = {kind: average_profiles(p) for kind, p in profiles.items()}
    _write_json(out / "profiles.json", {"units": profiles["h1"][0].UNITS, "averaged": averaged})
    _write_json(
        out / "summary.json",
        {
            "wall_time_s": time.perf_counter() - start,
            "workers": args.workers,
            "heaps": {kind: [o.summary for o in outcomes if o.params.kind == kind] for kind in group},
        },
    )
    _record_top(
        out,
        "heap all",
        identity,
        [out / n for n in ("fig2.png", "fig3.png", "profiles.json", "summary.json")],
    )
    print(f"Fig. 2: {(out / 'fig2.png').resolve()}")
    print(f"Fig. 3: {(out / 'fig3.png').resolve()}")
    print(f"everything else: {out.resolve()}")
    return _relaxed_status(args, [o.summary for o in outcomes])


def _paper(args: argparse.Namespace) -> int:
    from dempoly.heaps import paper

    jobs = paper.jobs(
        base=args.base, seeds=args.seeds, seed=args.seed, engine=args.engine, grains=args.grains,
        impact_speed=args.impact_speed,
    )  # fmt: skip
    if not args.page_only:  # which builds nothing
        _check_cost(jobs, args.workers, args.out, args.resume)
    out = _check_out(Path(args.out))
    with outdir.lock(out):
        return _paper_locked(args, jobs, out)


def _paper_locked(args: argparse.Namespace, jobs: list, out: Path) -> int:
    from dempoly.figures.heap_plots import draw_paper_figures
    from dempoly.heaps import paper

    start = time.perf_counter()
    identity = _top_identity(args, jobs)
    _check_top(args, out, "paper", identity, ("paper.md", "paper.json"))
    if args.page_only:  # from each heap's summary.json and profiles.json: no state file needed
        outcomes = paper.recorded_outcomes(jobs, out)
        print(f"{sum(o.ok for o in outcomes)} of {len(jobs)} heaps found in {out.resolve()}", flush=True)
    else:
        outcomes = _run_ensemble(args, jobs, out)
    (out / outdir.MANIFEST_NAME).unlink(missing_ok=True)  # a folder stopped while writing has none
    written = paper.write(out, outcomes, wall_time_s=time.perf_counter() - start, draw=draw_paper_figures)
    _record_top(out, "paper", identity, [p for p in written.values() if p.is_file()])
    for name, path in written.items():
        print(f"{name}: {path.resolve()}")
    return _relaxed_status(args, [o.summary for o in outcomes])


def _demo(args: argparse.Namespace) -> int:
    from dempoly import heaps

    out = Path(args.out)
    print(
        f"dempoly {__version__} demo: the paper's heap h1 at base {args.base} — 12-gons of 1 mm on a "
        f"hexagonal lattice, lowest row fixed, mu = {args.mu} — relaxed under gravity",
        flush=True,
    )
    with outdir.lock(out):
        return _demo_locked(
            args,
            out,
            heaps.h1(
                base=args.base,
                mu=args.mu,
                engine=args.engine,
                relaxer=default_relaxer(args.mu),  # as `dempoly heap`: FIRE at mu = 0
                progress=None,
            ),
        )


def _demo_locked(args: argparse.Namespace, out: Path, heap) -> int:
    from dempoly.figures import heap_plots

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
        type=converters.whole_number_arg("--base", minimum=HEAP_MIN_BASE),
        default=16,
        help="particles in the fixed lowest row (default 16)",
    )
    demo.add_argument(
        "--mu", type=converters.real_number_arg("--mu", minimum=0.0), default=0.0, help="friction (default 0)"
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
        type=converters.whole_number_arg("--base", minimum=HEAP_MIN_BASE),
        default=None,
        help="particles in the lowest layer (default: h1 31, h2/h3 10, all 13; the paper: 100)",
    )
    heap.add_argument(
        "--mu",
        type=converters.real_number_arg("--mu", minimum=0.0),
        default=None,
        help="friction coefficient (default: h1 0, h2/h3 0.6)",
    )
    heap.add_argument(
        "--gamma",
        type=converters.real_number_arg("--gamma", minimum=0.0),
        default=0.1,
        help="normal damping gamma_n (default 0.1)",
    )
    heap.add_argument(
        "--seed",
        type=converters.whole_number_arg("--seed", minimum=0),
        default=0,
        help="random seed (default 0)",
    )
    heap.add_argument(
        "--seeds",
        type=converters.whole_number_arg("--seeds", minimum=1),
        default=None,
        help="heaps per kind, streams of numpy.random.SeedSequence(--seed) (default: 1; 'all': 2)",
    )
    heap.add_argument("--engine", default=None, choices=ENGINE_CHOICES, help="engine (default: the fastest)")
    heap.add_argument("--integrator", default="gear6", choices=list(INTEGRATOR_NAMES), help="default gear6")
    heap.add_argument(
        "--dt",
        type=converters.real_number_arg("--dt", minimum=0.0, strict=True),
        default=None,
        help="time step in s (default: t_c/50 of two particles, within the damped stability limit)",
    )
    heap.add_argument(
        "--relaxer",
        default=None,
        choices=list(RELAXERS),
        help="dynamic (the paper's protocol) or fire (faster; a departure from the paper at mu > 0); "
        "default: fire at mu = 0, where both reach the same rest, dynamic at mu > 0",
    )
    heap.add_argument(
        "--accept-unrelaxed",
        action="store_true",
        help=f"exit 0 even if the relaxation criterion was not reached (default: exit {EXIT_UNRELAXED})",
    )
    heap.add_argument(
        "--max-relax-time",
        type=converters.real_number_arg("--max-relax-time", minimum=0.0, strict=True),
        default=None,
        help="cap on the simulated relaxation time in s (default: h1 0.02 + 1e-4·base², h2/h3 0.5 s more)",
    )
    heap.add_argument(
        "--grains",
        default="12-gon",
        choices=GRAIN_CHOICES,
        help="grain set (default 12-gon; 12-gon-disperse: radii uniform in [0.8, 1.0]·R; irregular: 5–8 "
        "corners on an ellipse, semi-axes in [0.8, 1.0]·R, after Matuttis & Chen); h1 takes 12-gon",
    )
    heap.add_argument(
        "--disorder",
        type=converters.real_number_arg("--disorder", minimum=0.0),
        default=0.0,
        metavar="R",
        help="h1: Luding's disorder, sizes scaled by 1 + xi, xi uniform in [-R/2, R/2] (default 0)",
    )
    heap.add_argument(
        "--base-springs",
        type=converters.real_number_arg("--base-springs", minimum=0.0, strict=True),
        default=None,
        metavar="K",
        help="h1 (h2): the lowest row (the floor's grains) on vertical springs of K N/m, critically damped "
        "for one body, instead of fixed: the paper's spring-mounted variant (§3.1); default: fixed",
    )
    heap.add_argument(
        "--protocol",
        default=None,
        choices=["point", "rain"],
        help="h2/h3: a point source above the middle (default) or rain over the base width",
    )
    heap.add_argument(
        "--impact-speed",
        type=converters.real_number_arg("--impact-speed", minimum=0.0, strict=True),
        default=None,
        metavar="V",
        help="h2/h3: speed in m/s at which a grain meets the heap; sets the source's height "
        "(default: 0.42 m/s, the source 8 spacings above the top)",
    )
    heap.add_argument("--out", default=None, help="output folder (default: heap-out/<kind>)")
    heap.add_argument(
        "--vtk",
        type=converters.whole_number_arg("--vtk", minimum=1),
        default=None,
        metavar="EVERY",
        help="one heap: a ParaView series (vtk/particles.pvd, contacts.pvd, walls.pvd) every EVERY steps",
    )
    _add_run_options(heap)
    heap.set_defaults(func=_heap)

    paper = sub.add_parser(
        "paper",
        help="the paper's Fig. 2 and Fig. 3 at paper scale: h1 (mu 0, 0.3, 0.6), h2 and h3 over seeds",
        description="Build h1 at mu = 0, 0.3, 0.6 and --seeds heaps each of h2 and h3 at --base (the paper: "
        "100), and write fig2.png, fig3.png, paper.json and paper.md, which sets each statement of the "
        "paper beside the measured figure.",
    )
    paper.add_argument("--out", required=True, help="output folder")
    paper.add_argument(
        "--base",
        type=converters.whole_number_arg("--base", minimum=HEAP_MIN_BASE),
        default=100,
        help="particles in the lowest layer (default 100)",
    )
    paper.add_argument(
        "--seeds",
        type=converters.whole_number_arg("--seeds", minimum=1),
        default=8,
        help="heaps of h2 and of h3 (default 8)",
    )
    paper.add_argument(
        "--seed",
        type=converters.whole_number_arg("--seed", minimum=0),
        default=0,
        help="root seed of numpy.random.SeedSequence (default 0)",
    )
    paper.add_argument("--engine", default=None, choices=ENGINE_CHOICES, help="engine (default: the fastest)")
    paper.add_argument(
        "--grains",
        default="12-gon",
        choices=GRAIN_CHOICES,
        help="grain set of h2 and h3 (default 12-gon, the paper's; h1 is always of 12-gons)",
    )
    paper.add_argument(
        "--impact-speed",
        type=converters.real_number_arg("--impact-speed", minimum=0.0, strict=True),
        default=None,
        metavar="V",
        help="h2/h3: speed in m/s at which a grain meets the heap (default: 0.42 m/s)",
    )
    paper.add_argument(
        "--accept-unrelaxed",
        action="store_true",
        help=f"exit 0 even if a relaxation criterion was not reached (default: exit {EXIT_UNRELAXED})",
    )
    paper.add_argument(
        "--page-only",
        action="store_true",
        help="build nothing: write the figures and the page from the heaps already in --out",
    )
    _add_run_options(paper)
    paper.set_defaults(func=_paper)

    warm = sub.add_parser(
        "warm-up",
        help="compile the compiled engine once into numba's disk cache (for installers and CI)",
    )
    warm.set_defaults(func=_warm_up)

    # --- own scenes, films and the conformance kit: `run`, `animate`, `reference` (dempoly.cli.scenes) ---
    from dempoly.cli.scenes import register as register_scene_commands

    register_scene_commands(sub)
    # --- end of own scenes, films and the conformance kit ---

    args = parser.parse_args(argv)
    if getattr(args, "seeds", 0) is None:
        args.seeds = 2 if args.kind == "all" else 1
    try:
        with warnings.catch_warnings():
            if not args.debug:
                warnings.showwarning = _one_line_warning
            return args.func(args)
    except KeyboardInterrupt:
        # a command that can say what it kept says so itself; any other stops here, in one line
        print(f"dempoly {args.command}: interrupted (Ctrl-C)", file=sys.stderr, flush=True)
        return 130
    except DempolyError as e:
        # dempoly's own errors say what is wrong and what to change: one line is the whole message
        if args.debug:
            raise
        print(f"dempoly: error: {converters.in_cli_words(str(e))}", file=sys.stderr)
        return 2
    except OSError as e:
        # a full disk, a folder where a file was meant, no permission: the file and the reason, in one line
        if args.debug:
            raise
        where = f": {e.filename}" if e.filename else ""
        full = e.errno in _DISK_FULL
        advice = "; the disk is full: free some space or choose another folder" if full else ""
        print(f"dempoly: error: {e.strerror or e}{where}{advice}", file=sys.stderr)
        return 2


# errno of a full disk or an exceeded quota
_DISK_FULL = (errno.ENOSPC, getattr(errno, "EDQUOT", errno.ENOSPC))


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A warning as one ``dempoly: warning: …`` line (Python's format adds the source line: not for users)."""
    text = " ".join(str(message).split())
    print(f"dempoly: warning: {text}", file=sys.stderr if file is None else file, flush=True)


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (``dempoly: error: …``, exit 2), the usage only with --help."""

    def error(self, message: str):
        self.exit(2, f"dempoly: error: {message} (see '{self.prog} --help')\n")


def _add_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--workers",
        type=converters.whole_number_arg("--workers", minimum=1),
        default=None,
        help="local worker processes (default: one per core)",
    )
    p.add_argument(
        "--scheduler",
        type=converters.scheduler_arg,
        default=None,
        help="address of a running dask scheduler (default: DASK_SCHEDULER_ADDRESS, else a LocalCluster)",
    )
    p.add_argument("--resume", action="store_true", help="continue from the checkpoints in --out")
    p.add_argument(
        "--checkpoint-every",
        type=converters.real_number_arg("--checkpoint-every", minimum=0.0),
        default=300.0,
        help="wall-clock seconds between checkpoints (default 300)",
    )


def console(entry: Callable[[], int] = main) -> NoReturn:
    """The ``dempoly`` console script and ``python -m dempoly``: ``entry`` (default `main`), then the
    exit with its status; ``python -m dempoly.heaps.studies`` passes its own (`dempoly.cli.studies.console`).

    Once ``entry`` has returned (or raised its `SystemExit`), all it did is written and said. The
    interpreter's shutdown that follows takes a few tenths of a second with numba and matplotlib loaded,
    and Python hands SIGINT back to the system's default early in it: a Ctrl-C in that window killed a
    finished ``dempoly run`` by the signal, with no word and exit status -2 instead of 0 (seen once in
    CI). So SIGINT is ignored from there on: nothing is left to interrupt.
    """
    try:
        status = entry()
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    sys.exit(status)


if __name__ == "__main__":
    console()
