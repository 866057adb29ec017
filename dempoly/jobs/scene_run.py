"""Running a scene file: `run_scene` runs a checked `SceneSpec` and writes its outputs (``dempoly run``).

The scene file itself — parsing, checking, building the scene — is a format, `dempoly.formats.scenefile`;
running it is an application: it steps the simulation, pours bodies (`pour_observer`), records the
measures and frames, takes checkpoints (`dempoly.jobs.run_checkpoint`), and writes
``summary.json``, ``state.npz``, ``frames.npz``, the VTK series, the film (`dempoly.figures.film`) and
the figures (`dempoly.figures.runs.draw_run_figures`) into an output folder that it locks and lists in
its manifest (`dempoly.outdir`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from dempoly._version import __version__
from dempoly.formats.scenefile import SceneSpec, run_steps
from dempoly.geometry import bounding_radius
from dempoly.measures import MEASURES

__all__ = ["RunResult", "run_scene", "pour_observer", "measure"]


def pour_observer(spec: SceneSpec, rng: np.random.Generator):
    """Adds the pours' bodies at their source when it is free (nothing within two bounding radii)."""

    def pour(sim) -> None:
        for p in spec.pours:
            if p.added >= p.count or sim.time + 1e-12 < p.added * p.interval:
                continue
            x = p.source + [rng.uniform(-p.spread, p.spread), 0.0]
            reach = 2.0 * bounding_radius(p.vertices)
            if np.any(np.hypot(*(sim.state.position - x).T) < reach):
                continue  # the source is blocked: try again at the next call
            sim.add_body(p.vertices, x, rng.uniform(0.0, 2 * math.pi), p.velocity, 0.0, p.density)
            p.added += 1

    return pour


@dataclass
class RunResult:
    """What `run_scene` did: the simulation at the end, the summary written, and the paths by name."""

    sim: object
    summary: dict
    paths: dict[str, Path]
    series: dict[str, list[float]]


def measure(spec: SceneSpec, sim, start: NDArray) -> dict[str, float]:
    """The scene file's [measures] of ``sim`` now (`dempoly.measures`; ``start``: the positions at t = 0)."""
    values = {}
    for name, args in spec.measures.items():
        fn, _, _ = MEASURES[name]
        values[name] = float(fn(sim, start) if name == "mean_displacement_x" else fn(sim, **args))
    return values


def run_scene(
    spec: SceneSpec,
    out: str | Path | None = None,
    *,
    vtk: bool | None = None,
    film: str | None = None,
    figures: bool | None = None,
    progress: bool | None = None,
    resume: bool = False,
    checkpoint_every: float | None = None,
    report=print,
) -> RunResult:
    """Run a checked scene file and write its outputs to ``out`` (default: [output] dir, else
    ``dempoly-out/<file name>``). ``vtk``, ``film``, ``figures`` override the file's [output].

    The folder is locked while the run writes into it (`dempoly.outdir.lock`) and its outputs are
    listed in ``manifest.json`` when they are all written. Checkpoints go to ``out/.checkpoint`` every
    ``checkpoint_every`` s of wall time (`dempoly.jobs.run_checkpoint`); with ``resume`` the run continues
    from one bit-identically, a finished and verified result of the same scene is kept as it is, and
    one of another scene is refused (`OutputFolderError`). Without ``resume`` the outputs an earlier
    run listed in its manifest (frames, film, VTK series) are removed first. ``report`` is called with
    a line for what the folder held.

    The pre-flight (`dempoly.preflight.check`) runs first unless it already has (``spec.cost``); it
    checks the time step and the initial overlaps with the file's words, so the simulation does not again.
    """
    from dempoly import outdir
    from dempoly.preflight import check

    if spec.cost is None:
        check(spec, yes=True)

    o = dict(spec.output)
    for key, value in (("vtk", vtk), ("film", film), ("figures", figures)):
        if value is not None:
            o[key] = value
    out = Path(out or o["dir"] or Path("dempoly-out") / Path(spec.source).stem)
    with outdir.lock(out):
        return _run_locked(spec, out, o, progress, resume, checkpoint_every, report)


def _run_locked(spec, out, o, progress, resume, checkpoint_every, report) -> RunResult:
    import warnings

    from dempoly import outdir
    from dempoly.errors import InitialOverlapWarning, OutputFolderError
    from dempoly.figures.film import FrameRecorder, render_film
    from dempoly.formats.io import SCHEMA_VERSION, read_json, write_json
    from dempoly.jobs import run_checkpoint as rc
    from dempoly.simulation import Simulation

    outdir.claim(out, "run")  # a heap's (or another command's) folder is refused
    identity = rc.scene_identity(spec.raw)
    every_s = rc.CHECKPOINT_EVERY_S if checkpoint_every is None else checkpoint_every
    checkpoint = rc.RunCheckpoint(out / ".checkpoint", identity, every_s=every_s)
    resumed = None
    if resume:
        verdict = outdir.verify(
            out, "run", identity, result_files=("summary.json", "state.npz", "frames.npz")
        )
        if verdict.status == "other":
            raise OutputFolderError(
                f"{out}: {verdict.reason}. --resume never replaces a finished run of another scene: give "
                "another --out, or run without --resume to run it anew"
            )
        if verdict.finished:
            report(f"{out} holds this scene's finished run, verified (manifest.json): nothing to run")
            checkpoint.remove()  # of this run, if it was stopped between its manifest and this removal
            summary = read_json(out / "summary.json")
            paths = {Path(rel).stem: out / rel for rel in verdict.manifest["files"] if "/" not in rel}
            return RunResult(Simulation.load(out / "state.npz"), summary, paths, summary.get("series", {}))
        if verdict.status == "damaged":
            report(f"{out}: {verdict.reason}: it is run again")
        if checkpoint.exists():
            problem = checkpoint.problem()
            if problem is None:
                resumed = checkpoint.load(engine=spec.engine)
                report(f"resuming from the checkpoint at step {checkpoint.step} in {checkpoint.folder}")
            else:
                report(f"the checkpoint in {checkpoint.folder} is damaged ({problem}): the run starts again")
                checkpoint.remove()
    if resumed is None:  # a new run: no stale output of an earlier one stays beside it
        outdir.clear_previous(out, also=[out / "vtk"])
        checkpoint.remove()
    out.mkdir(parents=True, exist_ok=True)
    writer = None
    if o["vtk"]:
        from dempoly.formats.vtk import VTKWriter

        writer = VTKWriter(out / "vtk")  # fails now, with the install hint, if meshio is missing
    steps = run_steps(spec)
    every = max(1, steps // o["frames"])
    recorder = FrameRecorder()
    rng = np.random.default_rng(spec.seed + 1) if spec.pours else None
    if resumed is None:
        # dt_check: the pre-flight has checked the time step, in the scene file's words
        sim = Simulation(spec.scene, spec.dt, spec.integrator, engine=spec.engine, skin=spec.output["skin"],
                         dt_check="ignore")  # fmt: skip
        start = sim.state.position.copy()
        series: dict[str, list[float]] = {"time": []}
        wall_before = 0.0
    else:
        sim, recorder.frames, extra = resumed
        start = np.array(extra["start"], dtype=float).reshape(-1, 2)
        series = extra["series"]
        wall_before = extra["wall_s"]
        for p, added in zip(spec.pours, extra["pours"], strict=True):
            p.added = added
        if rng is not None:
            rc.restore_rng(rng, extra["rng"])
        if writer is not None:
            writer.frames = [tuple(f) for f in extra["vtk_frames"]]

    def snapshot(s) -> None:
        recorder(s)
        if writer is not None:
            writer(s)
        series["time"].append(float(s.time))
        for k, v in measure(spec, s, start).items():
            series.setdefault(k, []).append(v)

    def save_checkpoint(s) -> None:
        if checkpoint.due():
            extra = {"series": series, "start": start.tolist(), "pours": [p.added for p in spec.pours],
                     "rng": rc.rng_state(rng) if rng is not None else None,
                     "wall_s": wall_before + s.wall_time,
                     "vtk_frames": [list(f) for f in writer.frames] if writer else []}  # fmt: skip
            checkpoint.save(s, recorder, extra)

    # the checkpoint last: it is taken once every observer of its step has been called
    observers = [(snapshot, every), (save_checkpoint, every)]
    if spec.pours:
        pour = pour_observer(spec, rng)
        if resumed is None:
            pour(sim)  # the first body of a pour comes at t = 0
        observers.insert(0, (pour, max(1, round(min(p.interval for p in spec.pours) / spec.dt))))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InitialOverlapWarning)  # the pre-flight said it, in the file's keys
        if resumed is None:
            snapshot(sim)
        sim.run(steps=steps - sim.state.step, observers=observers, progress=progress)
    if sim.state.step % every:  # the series end with the final state
        snapshot(sim)
    wall = wall_before + sim.wall_time
    paths = {"state": sim.save(out / "state.npz"), "frames": recorder.save(out / "frames.npz")}
    measures = measure(spec, sim, start)
    summary = {
        "name": spec.name,
        "scene_file": spec.source,
        "dempoly_version": __version__,
        "schema_version": SCHEMA_VERSION,
        "engine": sim.engine_name,
        "integrator": spec.integrator,
        "dt_s": spec.dt,
        "steps": steps,
        "simulated_time_s": sim.time,
        "wall_time_s": wall,
        "n_bodies": len(sim.scene.bodies),
        "n_walls": len(sim.scene.walls),
        "moving_walls": sorted(sim.scene.wall_motion),
        "seed": spec.seed,
        "measures": measures,
        "measure_units": {k: MEASURES[k][1] for k in measures},
        "series": series,
        "scene": spec.raw,
    }
    if writer is not None:
        paths["vtk"] = out / "vtk" / "particles.pvd"
    if o["film"]:
        began = time.perf_counter()
        paths["film"] = render_film(recorder.frames, out / o["film"], field=o["film_field"], fps=o["fps"],
                                    title=spec.name, progress=progress)  # fmt: skip
        summary["film_render_s"] = time.perf_counter() - began
    if o["figures"]:
        from dempoly.figures.runs import draw_run_figures

        paths.update(draw_run_figures(sim, spec.name, series, out))
    path = out / "summary.json"
    write_json(path, summary)
    paths["summary"] = path
    files = [p for name, p in paths.items() if name != "vtk"]
    if writer is not None:
        files += sorted((out / "vtk").glob("*_[0-9]*.vtu")) + sorted((out / "vtk").glob("*.pvd"))
    outdir.write_manifest(out, files, "run", identity)
    checkpoint.remove()
    return RunResult(sim, summary, paths, series)
