"""The pre-flight of a scene file: the scene evaluated once before ``dempoly run`` (or ``--check``) starts.

A scene that would fail at its first step, or run for days, is refused here with a message that names
the file's key to change, rather than after the compile, the allocation or hours of work:

- initial overlaps: a pair of bodies (or a body and a wall) that overlap by more than the simulation's
  limit (`OVERLAP_LIMIT`, what `Simulation` stops at during its first step; two coincident bodies, a
  lattice spaced closer than its bodies, a body inside a wall) is an error; a noticeable overlap
  (`INITIAL_OVERLAP_WARNING`) a warning;
- pour sources inside a wall (the pour would never start);
- a time step given in the file (``run.dt``) against the damped stability limit of the stiffest contact
  (`dempoly.scene.stable_dt`) and the collision time: refused above ``DT_UNSTABLE_FRACTION`` t_c or the
  limit, a warning above ``DT_SAFE_FRACTION`` t_c or half the limit (the rules of `Simulation`);
  ``run.dt_check`` changes them as `Simulation`'s ``dt_check`` does: ``"raise"`` refuses above the safe
  step, ``"ignore"`` runs anyway with a warning (``--set run.dt_check=ignore``; ``--yes`` confirms only
  a long run's cost, never an unstable step);
- the run's cost (`dempoly.run_cost.run_cost`): steps, time on this machine and memory, refused above
  `dempoly.run_cost.REFUSE_SECONDS` unless confirmed (``--yes``). The time is measured (`probe`): a copy
  of the scene runs a few steps on the run's engine for `PROBE_SECONDS` of wall time, and the estimate
  is that step's time × the steps, as a range when bodies are poured later (`dempoly.run_cost.calibrated`);
  the constants of `dempoly.run_cost` alone, an idle machine's with the compiled engine, were 20× low on
  a loaded machine. Scenes too large to build twice quickly, and a ``--check`` whose compiled engine is
  not compiled yet, keep the constants' estimate, and the line says so.

"Nothing moves" and the size of the scene before it is built are checked by
`dempoly.formats.scenefile.load_scene_file` itself.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import os
import time
import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dempoly import run_cost
from dempoly.errors import DempolyError, InitialOverlapWarning, InvalidParameterError, TimeStepWarning
from dempoly.guards import overlap_fraction
from dempoly.neighbours import point_polygons_distance
from dempoly.overlap import overlap_batch
from dempoly.scene import (
    DT_SAFE_FRACTION,
    DT_UNSTABLE_FRACTION,
    collision_time,
    damping_ratio,
    stable_dt,
    suggest_dt,
)
from dempoly.simulation import INITIAL_OVERLAP_WARNING
from dempoly.state import pad_polygons

__all__ = ["check", "probe", "Probe", "OVERLAP_LIMIT", "INITIAL_OVERLAP_WARNING", "PROBE_SECONDS"]

# The probe of a run's cost: steps timed for about this wall time (s), at most PROBE_STEPS, after
# PROBE_WARM_UP untimed steps (the first steps build the neighbour list and the engine's buffers).
PROBE_SECONDS = 0.3
PROBE_STEPS = 2000
PROBE_WARM_UP = 3
PROBE_CHUNK = 5
# Scenes whose build is estimated above this (s) are not probed: the probe builds the scene once more.
PROBE_MAX_BUILD_SECONDS = 5.0
_clock = time.perf_counter  # what the probe times with (a test gives it a clock of its own)


@dataclass(frozen=True)
class Probe:
    """A few steps of a run timed on this machine (`probe`): the wall time of a step (s) at the scene's
    bodies at t = 0, over ``steps`` steps of ``engine``; or why nothing was measured (``reason``)."""

    seconds_per_step: float | None
    steps: int
    bodies: int
    engine: str
    reason: str = ""

    def basis(self) -> str:
        """What the estimate rests on, for its line."""
        return (
            f"measured: {self.seconds_per_step * 1e3:.3g} ms a step over {self.steps} steps of the "
            f"{self.engine} engine here at the present load (1-min load average "
            f"{run_cost.load_factor() * (os.cpu_count() or 1):.1f} on {os.cpu_count()} cores)"
        )


def probe(spec, compile: bool = True, budget: float = PROBE_SECONDS, clock=None) -> Probe:
    """Time a few steps of ``spec``'s scene, on a copy, with its engine, integrator and time step.

    Parameters
    ----------
    compile : compile the compiled engine first if it is not (the run needs it anyway); False (a
        ``--check``): a compiled engine not compiled yet is not probed.
    budget : wall time (s) to time steps for (at most `PROBE_STEPS`).
    clock : a function returning seconds (default: `time.perf_counter`).
    """
    from dempoly.engines import fastest_engine
    from dempoly.simulation import Simulation

    clock = clock or _clock
    engine = fastest_engine() if spec.engine == "auto" else spec.engine
    bodies = len(spec.scene.bodies)
    build = run_cost.run_cost(bodies, len(spec.scene.walls)).build_seconds
    if build > PROBE_MAX_BUILD_SECONDS:
        return Probe(None, 0, bodies, engine, f"not measured: the scene takes ~{build:.0f} s to build")
    if engine == "compiled":
        from dempoly.engines import compiled

        if compiled.COMPILE_TIME is None and not compile and not compiled._cached():
            return Probe(None, 0, bodies, engine, "not measured: the compiled engine is not compiled yet "
                                                  "(dempoly warm-up compiles it)")  # fmt: skip
        compiled.ensure_compiled()
    try:
        with warnings.catch_warnings():  # said by the checks above already
            warnings.simplefilter("ignore")
            sim = Simulation(copy.deepcopy(spec.scene), spec.dt, spec.integrator, engine=engine,
                             skin=spec.output.get("skin"), dt_check="ignore")  # fmt: skip
            sim.run(steps=PROBE_WARM_UP, progress=False)
            start, done = clock(), 0
            while done < PROBE_STEPS:
                sim.run(steps=PROBE_CHUNK, progress=False)
                done += PROBE_CHUNK
                elapsed = clock() - start
                if elapsed >= budget:
                    break
    except DempolyError as error:  # the run itself will say it, at its own step
        return Probe(None, 0, bodies, engine, f"not measured: the probe's steps failed ({error})")
    return Probe(elapsed / done, done, bodies, engine)


# The overlap (fraction of the smaller polygon) at which `Simulation` stops: its max_overlap_fraction
# default, which scene files keep (above INITIAL_OVERLAP_WARNING it warns before the first step).
OVERLAP_LIMIT = 0.1
# Body-wall distance tests per block: (bodies, walls, vertices) arrays stay below ~50 MB.
_BLOCK_ENTRIES = 2_000_000


def check(spec, yes: bool = False, announce=None, compile: bool = True) -> run_cost.RunCost:
    """Evaluate a checked scene file once; raise on what would fail, warn on what looks wrong.

    Parameters
    ----------
    spec : SceneSpec
        From `dempoly.formats.scenefile.load_scene_file`.
    yes : run a scene estimated above `dempoly.run_cost.REFUSE_SECONDS` (``--yes``).
    announce : called with the estimate of a long run (default: nothing).
    compile : whether the time probe may compile the compiled engine (`probe`; False for ``--check``).

    Returns
    -------
    RunCost
        The run's estimate (also stored as ``spec.cost``).

    Raises
    ------
    SceneFileError
        Naming the file and the key: an initial overlap above `OVERLAP_LIMIT`, a pour source inside a
        wall, a time step above the stability limit, a run that cannot fit in memory, or one too long
        without ``yes``.
    """
    from dempoly.formats.scenefile import SceneFileError, timing_scene

    def fail(key: str, what: str):
        raise SceneFileError(f"{spec.source}: {key}: {what}")

    _check_overlaps(spec, fail)
    _check_sources(spec, fail)
    _check_dt(spec, timing_scene(spec.scene, spec.pours), fail)
    steps = max(1, math.ceil(spec.duration / spec.dt - 1e-9))
    bodies = len(spec.scene.bodies) + sum(p.count for p in spec.pours)
    cost = run_cost.run_cost(bodies, len(spec.scene.walls), steps, spec.output["frames"] + 1)
    try:  # what cannot fit in memory or be counted is refused before the probe builds anything
        run_cost.check_run_cost(cost, True)
    except InvalidParameterError as error:
        raise SceneFileError(f"{spec.source}: {error}") from None
    measured = probe(spec, compile=compile)
    if measured.seconds_per_step is not None:
        cost = run_cost.calibrated(cost, measured.seconds_per_step, measured.bodies, measured.basis())
    else:
        cost = dataclasses.replace(cost, basis=measured.reason)
    try:
        run_cost.check_run_cost(
            cost, yes, announce=announce,
            change=f"a shorter run.duration (now {spec.duration:g} s) or a larger time step (dt = "
            f"{spec.dt:.3g} s, set by the stiffest contact of the lightest body), or fewer bodies",
        )  # fmt: skip
    except InvalidParameterError as error:
        raise SceneFileError(f"{spec.source}: {error}") from None
    spec.cost = cost
    return cost


def _world(vertices: NDArray, position: NDArray, angle: float) -> NDArray:
    c, s = math.cos(angle), math.sin(angle)
    return vertices @ np.array([[c, s], [-s, c]]) + position


def _check_overlaps(spec, fail) -> None:
    """Pairs (body-body, body-wall) overlapping at t = 0 by more than the limits, as the run sees them."""
    from scipy.spatial import cKDTree

    bodies = spec.scene.bodies
    if not bodies:
        return
    world = [_world(b.vertices, b.position, b.angle) for b in bodies]
    centre = np.array([b.position for b in bodies])
    radius = np.array([b.radius for b in bodies])
    area = np.array([b.area for b in bodies])
    pairs = cKDTree(centre).query_pairs(2.0 * float(radius.max()), output_type="ndarray")
    if len(pairs):
        d = np.hypot(*(centre[pairs[:, 0]] - centre[pairs[:, 1]]).T)
        pairs = pairs[d < radius[pairs[:, 0]] + radius[pairs[:, 1]]]
    found = []  # (ratio, i, j) with j < 0 a wall -1 - w
    if len(pairs):
        V, n = pad_polygons(world)
        o = overlap_batch(V[pairs[:, 0]], n[pairs[:, 0]], V[pairs[:, 1]], n[pairs[:, 1]])
        fraction = overlap_fraction(o.area, area[pairs[:, 0]], area[pairs[:, 1]])
        ratio = np.where(np.isnan(o.normal[:, 0]), 1.0, fraction)  # NaN normal: concentric
        found += [(float(r), int(i), int(j)) for r, (i, j) in zip(ratio, pairs, strict=True) if r > 0]
    if spec.scene.walls:
        W, nw = pad_polygons(spec.scene.walls)
        block = max(1, _BLOCK_ENTRIES // (len(W) * W.shape[1]))
        for start in range(0, len(bodies), block):
            rows = slice(start, start + block)
            near = point_polygons_distance(centre[rows], W) < radius[rows, None]
            for i, w in zip(*np.nonzero(near), strict=True):
                i = int(i) + start
                V, n = pad_polygons([world[i]])
                o = overlap_batch(V, n, W[w : w + 1], nw[w : w + 1])
                if o.area[0] > 0:
                    found.append((float(overlap_fraction(o.area[0], area[i], np.inf)), i, -1 - int(w)))
    if not found:
        return
    ratio, i, j = max(found)
    above = sum(r > INITIAL_OVERLAP_WARNING for r, _, _ in found)
    if j >= 0:
        what = f"bodies {i} and {j} (of {spec.body_tables[i]} and {spec.body_tables[j]})"
        coincide = np.allclose(centre[i], centre[j], rtol=0.0, atol=1e-9 * radius[i])
        hint = (
            "they coincide: place them apart"
            if coincide
            else "place them apart (a lattice's spacing at least twice the radius, a position further off)"
        )
    else:
        w = -1 - j
        what = f"body {i} (of {spec.body_tables[i]}) and wall {w} ({spec.wall_tables[w]})"
        hint = "move the body out of the wall, or the wall away from it"
    message = (
        f"{what} overlap by {ratio:.1%} of the smaller polygon at t = 0 ({above} pair(s) above "
        f"{INITIAL_OVERLAP_WARNING:.0%})"
    )
    if ratio > OVERLAP_LIMIT:
        fail(
            spec.body_tables[i],
            f"{message}: the run would stop at its first step (an overlap above {OVERLAP_LIMIT:.0%} means "
            f"nothing physical); {hint}",
        )
    if ratio > INITIAL_OVERLAP_WARNING:
        warnings.warn(
            f"{spec.source}: {spec.body_tables[i]}: {message}: the elastic energy stored will push them "
            f"apart; {hint} if it is not intended",
            InitialOverlapWarning,
            stacklevel=3,
        )


def _check_sources(spec, fail) -> None:
    """A pour whose source lies in a wall (or within one poured body's reach of it) never pours."""
    if not spec.scene.walls:
        return
    W, _ = pad_polygons(spec.scene.walls)
    for p in spec.pours:
        reach = float(np.max(np.hypot(*p.vertices.T)))
        gap = point_polygons_distance(p.source[None], W)[0]
        w = int(np.argmin(gap))
        if gap[w] < reach:
            where = "inside" if gap[w] == 0 else f"{gap[w]:.3g} m from"
            fail(
                f"{p.where}.source",
                f"the pour's source {p.source.tolist()} m lies {where} wall {w} ({spec.wall_tables[w]}), "
                f"closer than the poured body's radius ({reach:.3g} m): nothing could be poured. Move the "
                "source into free space",
            )


def _check_dt(spec, scene, fail) -> None:
    """A time step given in the file, against the rules of `Simulation` (here with the file's words)."""
    if not spec.dt_given:
        return
    t_c = collision_time(scene)
    if not math.isfinite(t_c):
        return
    limit = stable_dt(scene, spec.integrator)
    suggested = suggest_dt(scene, integrator=spec.integrator)
    safe = min(DT_SAFE_FRACTION * t_c, 0.5 * limit)
    unstable = min(DT_UNSTABLE_FRACTION * t_c, limit)
    said = (
        f"run.dt = {spec.dt:.3g} s is above {{}} (stiffest collision time t_c = {t_c:.3g} s, damping "
        f"ratio {damping_ratio(scene):.3g}, {spec.integrator}'s stability limit {limit:.3g} s); use "
        f'run.dt = "suggest" ({suggested:.3g} s) or --set run.dt={suggested:.3g}'
    )
    check = spec.dt_check
    if check == "ignore":  # the file asked for it: said once, not refused
        if spec.dt > safe:
            warnings.warn(
                f"{spec.source}: run.dt = {spec.dt:.3g} s is above the "
                + (f"stability limit {unstable:.3g} s" if spec.dt > unstable else f"safe {safe:.3g} s")
                + ' (run.dt_check = "ignore": run anyway, the result may be nonsense)',
                TimeStepWarning,
                stacklevel=3,
            )
        return
    if spec.dt > unstable:
        fail(
            "run.dt",
            said.format(f"{unstable:.3g} s, where a resting contact is unstable")
            + ": the run would compute nonsense. --yes does not run it (it confirms only a long run's "
            'cost); to run it anyway, set run.dt_check = "ignore" in the file or pass '
            "--set run.dt_check=ignore",
        )
    if spec.dt > safe:
        if check == "raise":
            fail("run.dt", said.format(f"the safe {safe:.3g} s") + ' (run.dt_check = "raise")')
        warnings.warn(
            f"{spec.source}: " + said.format(f"the safe {safe:.3g} s"), TimeStepWarning, stacklevel=3
        )
