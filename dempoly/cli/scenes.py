"""The ``dempoly`` subcommands for one's own scenes and for other codes: ``run``, ``animate``, ``reference``.

- ``dempoly run SCENE.toml [--set KEY=VALUE ...] [--out DIR] [--vtk | --no-vtk] [--film NAME | --no-film]
  [--no-figures] [--check] [--yes]``: check the scene file (`dempoly.formats.scenefile`) and its pre-flight
  (`dempoly.preflight`: initial overlaps, the time step, the estimated cost), run it, and write
  ``summary.json``, ``state.npz``, ``frames.npz``, ``final.png``, ``measures.png``, the film and the
  VTK series (``vtk/particles.pvd``, ``contacts.pvd``, ``walls.pvd``). ``--check`` only checks; a
  run estimated above a few hours (`dempoly.run_cost.REFUSE_SECONDS`) starts only with ``--yes``.
- ``dempoly animate FRAMES.npz|RUN_DIR [-o FILM.mp4|.gif] [--field speed|pressure|omega|none]``: render
  recorded frames (`dempoly.figures.film`).
- ``dempoly vtk STATE.npz [-o DIR]``: one VTK frame (and its ``.pvd``) of a saved simulation — the
  ``state.npz`` of ``dempoly heap`` or ``dempoly run`` — for ParaView.
- ``dempoly reference check THEIRS.json [--kind K] [--tier T] [--strict]``: compare another code's
  answers with dempoly's reference cases, case by case, with a summary per kind and tier
  (`dempoly.conformance`); ``dempoly reference cases [-o FILE]`` writes the cases file that other codes
  read.

Errors dempoly raises on purpose (a bad key in a scene file, a missing package) are printed as one line
on stderr with exit status 2.
"""

from __future__ import annotations

import argparse
import functools
import sys
from pathlib import Path

from dempoly.cli.converters import in_cli_words
from dempoly.errors import DempolyError, InvalidParameterError, StateFileError

__all__ = ["register"]


def _named_errors(fn):
    @functools.wraps(fn)
    def run(args: argparse.Namespace) -> int:
        try:
            return fn(args)
        except DempolyError as error:
            print(f"dempoly {args.command}: error: {in_cli_words(str(error), 'run.dt')}", file=sys.stderr)
            return 2

    return run


def _say(line: str) -> None:
    print(line, flush=True)


@_named_errors
def _run(args: argparse.Namespace) -> int:
    from dempoly.errors import SimulationBlowUp
    from dempoly.formats.scenefile import load_scene_file, run_steps
    from dempoly.jobs.scene_run import run_scene
    from dempoly.preflight import check

    spec = load_scene_file(args.scene, args.set, yes=args.yes, announce=_say)
    moving = sorted(spec.scene.wall_motion)
    print(
        f"dempoly run: {spec.name!r} from {spec.source}: {len(spec.scene.bodies)} bodies"
        + (f" (+{sum(p.count for p in spec.pours)} poured)" if spec.pours else "")
        + f", {len(spec.scene.walls)} walls ({len(moving)} moving), dt = {spec.dt:.3g} s, "
        f"{spec.duration:g} s ({run_steps(spec)} steps), {spec.integrator}",
        flush=True,
    )
    cost = check(spec, yes=args.yes, compile=not args.check)  # a --check compiles nothing
    print(f"dempoly run: {cost.describe()}", flush=True)
    if args.check:
        print("dempoly run: the scene file is valid and passed the pre-flight (--check: nothing was run)")
        return 0
    film = "" if args.no_film else args.film
    out = Path(args.out or spec.output["dir"] or Path("dempoly-out") / Path(spec.source).stem)
    try:
        result = run_scene(spec, out, vtk=args.vtk, film=film, figures=False if args.no_figures else None,
                           resume=args.resume, checkpoint_every=args.checkpoint_every)  # fmt: skip
    except KeyboardInterrupt:
        raise SystemExit(_interrupted_run(out, spec.raw)) from None
    except SimulationBlowUp as error:
        raise SimulationBlowUp(
            f"{spec.source}: {in_cli_words(str(error), 'run.dt')}",
            step=error.step,
            bodies=error.bodies,
            cause=error.cause,
        ) from None
    s = result.summary
    try:  # the run is finished and written: a Ctrl-C now interrupts only these lines
        print(f"dempoly run: {s['steps']} steps on the {s['engine']} engine in {s['wall_time_s']:.1f} s")
        for name, value in s["measures"].items():
            print(f"  {name} = {value:.6g} {s['measure_units'][name]}")
        for name, path in result.paths.items():
            print(f"  {name}: {path}")
    except KeyboardInterrupt:
        return _interrupted_run(out, spec.raw)
    return 0


def _interrupted_run(out: Path, raw: dict) -> int:
    """Say in one line what an interrupted ``dempoly run`` of the scene file's table ``raw`` kept; the
    exit status of a Ctrl-C, 130, or 0 when the Ctrl-C came after the run had finished and written its
    outputs (its last lines unsaid): a finished result of this scene, verified against its manifest."""
    from dempoly import outdir
    from dempoly.formats.io import read_json
    from dempoly.jobs.run_checkpoint import scene_identity

    index = out / ".checkpoint" / "checkpoint.json"
    if not index.exists() and outdir.verify(out, "run", scene_identity(raw)).finished:
        print(f"dempoly run: Ctrl-C after the run had finished: its outputs in {out} are complete",
              file=sys.stderr, flush=True)  # fmt: skip
        return 0
    try:
        step = read_json(index)["step"]
        kept = f"its checkpoint at step {step} is in {index.parent}; --resume continues from it"
    except (DempolyError, KeyError):
        kept = "no checkpoint was written yet (--checkpoint-every s of wall time): a new run starts afresh"
    print(f"dempoly run: interrupted: {kept}", file=sys.stderr, flush=True)
    return 130


@_named_errors
def _animate(args: argparse.Namespace) -> int:
    import time

    from dempoly.figures.film import load_frames, render_film

    source = Path(args.frames)
    if source.is_dir():
        source = source / "frames.npz"
    frames = load_frames(source)
    out = Path(args.output) if args.output else source.with_name("film.mp4")
    out.parent.mkdir(parents=True, exist_ok=True)
    began = time.perf_counter()
    render_film(frames, out, field=args.field, fps=args.fps, forces=not args.no_forces, title=args.title)
    took = time.perf_counter() - began
    print(
        f"dempoly animate: {len(frames)} frames to {out} in {took:.1f} s ({took / len(frames):.2f} s a frame)"
    )
    return 0


@_named_errors
def _vtk(args: argparse.Namespace) -> int:
    from dempoly import outdir
    from dempoly.formats.vtk import VTKWriter
    from dempoly.simulation import Simulation

    state = Path(args.state)
    if not state.is_file():
        raise InvalidParameterError(
            f"{state}: no such state file (dempoly heap and dempoly run write state.npz)"
        )
    # a folder of its own: the run's vtk/ beside the state is the run's series and is never replaced
    out = Path(args.output) if args.output else state.with_name(f"{state.stem}-vtk")
    if out.exists() and not out.is_dir():
        raise InvalidParameterError(f"-o {out}: is a file, not a folder; give a folder for the VTK files")
    sim = Simulation.load(state, engine="numpy")
    with outdir.lock(out):
        outdir.claim(out, "vtk")  # a run's or a heap's folder is refused
        owner = outdir.verify(out, "vtk", result_files=("particles.pvd",))
        if owner.status != "finished" and (out / "particles.pvd").exists():
            raise InvalidParameterError(
                f"-o {out}: it holds another ParaView series (of a run or a heap: {owner.reason}); "
                "dempoly vtk never replaces it: give a new folder with -o"
            )
        if owner.finished:
            outdir.clear_previous(out)  # of an earlier dempoly vtk
        VTKWriter(out)(sim)
        written = [out / f"{kind}{suffix}" for kind in ("particles", "contacts", "walls")
                   for suffix in ("_00000.vtu", ".pvd")]  # fmt: skip
        outdir.write_manifest(out, written, "vtk", str(state.resolve()))
    print(f"dempoly vtk: t = {sim.time:.6g} s, {len(sim.scene.bodies)} bodies, to {out / 'particles.pvd'}")
    return 0


@_named_errors
def _reference_check(args: argparse.Namespace) -> int:
    from dempoly.conformance import check_answers, format_table, load_answers, load_cases

    cases = load_cases(args.cases)
    answers = load_answers(args.answers)
    rows = check_answers(cases, answers, kinds=args.kind, tiers=args.tier)
    print(format_table(rows, answers.get("code", args.answers)))
    failed = sum(r.status == "fail" for r in rows)
    missing = sum(r.status == "missing" for r in rows)
    return 1 if failed or (args.strict and missing) else 0


@_named_errors
def _reference_cases(args: argparse.Namespace) -> int:
    from dempoly.conformance import CASES_PATH

    text = CASES_PATH.read_text()
    if args.output:
        try:
            Path(args.output).write_text(text)
        except OSError as error:
            raise StateFileError(args.output, error.strerror or str(error), action="write") from None
        print(f"dempoly reference cases: written to {args.output}")
    else:
        sys.stdout.write(text)
    return 0


def register(sub) -> None:
    """Add ``run``, ``animate``, ``vtk`` and ``reference`` to the ``dempoly`` command's subparsers."""
    from dempoly.cli.converters import real_number_arg
    from dempoly.figures.film import FIELDS

    run = sub.add_parser(
        "run",
        help="build and run a scene described in a TOML file (see examples/)",
        description="Check a TOML scene file (bodies, walls, kinematic walls, contact parameters, run, "
        "outputs, measures), run it and write the summary, state, figures, film and VTK series.",
    )
    run.add_argument("scene", help="the scene file (.toml)")
    run.add_argument(
        "--out", default=None, help="output folder (default: [output] dir, else dempoly-out/<name>)"
    )
    run.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="change a value of the file before it is checked, e.g. run.duration=0.05 or bodies.0.count=20",
    )
    run.add_argument(
        "--vtk", action=argparse.BooleanOptionalAction, default=None, help="write the VTK series"
    )
    run.add_argument("--film", default=None, help="film file name in the output folder (.mp4 or .gif)")
    run.add_argument("--no-film", action="store_true", help="no film, whatever the file says")
    run.add_argument("--no-figures", action="store_true", help="no figures")
    run.add_argument(
        "--check",
        action="store_true",
        help="only check the scene file and its pre-flight (overlaps, time step, cost); run nothing",
    )
    run.add_argument(
        "--resume", action="store_true", help="continue from the checkpoint in the output folder"
    )
    run.add_argument(
        "--checkpoint-every",
        type=real_number_arg("--checkpoint-every", minimum=0.0),
        default=300.0,
        metavar="SECONDS",
        help="wall-clock seconds between checkpoints (default 300)",
    )
    run.add_argument(
        "--yes",
        action="store_true",
        help="run a scene estimated to take more than a few hours anyway (a time step above the stability "
        'limit needs run.dt_check = "ignore" instead)',
    )
    run.set_defaults(func=_run)

    animate = sub.add_parser(
        "animate", help="render recorded frames (frames.npz of dempoly run) to an mp4 or GIF"
    )
    animate.add_argument("frames", help="frames.npz, or the output folder of dempoly run")
    animate.add_argument(
        "-o", "--output", default=None, help="film file, .mp4 or .gif (default: film.mp4 beside it)"
    )
    animate.add_argument("--field", default="speed", choices=sorted(FIELDS), help="what colours the bodies")
    animate.add_argument("--fps", type=float, default=20.0, help="frames per second (default 20)")
    animate.add_argument("--title", default=None, help="title above each frame")
    animate.add_argument("--no-forces", action="store_true", help="leave out the force network")
    animate.set_defaults(func=_animate)

    vtk = sub.add_parser("vtk", help="write a saved simulation (state.npz) as a VTK frame for ParaView")
    vtk.add_argument("state", help="state.npz of dempoly heap or dempoly run")
    vtk.add_argument(
        "-o", "--output", default=None, help="output folder (default: STATE-vtk/ beside the state)"
    )
    vtk.set_defaults(func=_vtk)

    reference = sub.add_parser(
        "reference", help="reference cases for other DEM codes: check their answers, or write the cases"
    )
    rsub = reference.add_subparsers(dest="reference_command", required=True)
    check = rsub.add_parser("check", help="compare another code's answers (JSON) with the reference cases")
    check.add_argument(
        "answers", help="the other code's answer file (docs/conformance.md says how to write it)"
    )
    check.add_argument("--cases", default=None, help="a cases file (default: the one dempoly ships)")
    check.add_argument(
        "--kind",
        action="append",
        default=None,
        help="only cases of this kind (overlap, force, collision, trajectory)",
    )
    check.add_argument(
        "--tier", action="append", default=None, choices=["exact", "engine"], help="only cases of this tier"
    )
    check.add_argument("--strict", action="store_true", help="missing answers fail too")
    check.set_defaults(func=_reference_check)
    cases = rsub.add_parser(
        "cases", help="write the reference cases file (inputs, expected outputs, tolerances)"
    )
    cases.add_argument("-o", "--output", default=None, help="file to write (default: standard output)")
    cases.set_defaults(func=_reference_cases)
