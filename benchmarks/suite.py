"""The benchmark sections; each returns a JSON-able dict (see the package docstring)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from benchmarks.scenes import APOTHEM, falling_stream, h1_lattice, packing_at_rest, twelve_gon
from benchmarks.timing import Timing, measure, ratio
from dempoly import Scene, Simulation, overlap, overlap_batch, suggest_dt
from dempoly.engines import ENGINES

__all__ = [
    "overlap_section",
    "scaling_section",
    "h1_section",
    "profile_section",
    "coldstart_section",
    "end_to_end_section",
]


def _engines() -> list[str]:
    return [e for e in ("compiled", "numpy", "reference") if e in ENGINES]


def _interleaved(methods: dict[str, tuple[Callable[[], object], int]], repeats: int) -> dict[str, Timing]:
    """Time every method once per repeat, in turn, so that all see the same load; (fn, calls) each."""
    wall = {k: [] for k in methods}
    cpu = {k: [] for k in methods}
    for _ in range(repeats):
        for name, (fn, calls) in methods.items():
            w0, c0 = time.perf_counter(), time.process_time()
            for _ in range(calls):
                fn()
            cpu[name].append(time.process_time() - c0)
            wall[name].append(time.perf_counter() - w0)
    return {k: Timing.of(wall[k], cpu[k], methods[k][1]) for k in methods}


# ---------------------------------------------------------------------------------------------------------
# Overlap cost per 12-gon pair
# ---------------------------------------------------------------------------------------------------------


def contact_pairs(count: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``count`` pairs of 12-gons in shallow contact, as in a heap: (count, 12, 2) arrays P and Q in m.

    Random orientations, centres 1.90–2.00 apothems apart in a random direction (every pair overlaps,
    by up to ~5 % of the radius), placed 5 cm from the origin as in a laboratory-sized scene.
    """
    rng = np.random.default_rng(seed)
    centre = np.array([0.05, 0.02]) + rng.uniform(-0.01, 0.01, (count, 2))
    phi = rng.uniform(0, 2 * np.pi, count)
    d = rng.uniform(1.90, 2.00, count) * APOTHEM
    P = np.array([twelve_gon(a) for a in rng.uniform(0, 2 * np.pi, count)]) + centre[:, None]
    Q = np.array([twelve_gon(a) for a in rng.uniform(0, 2 * np.pi, count)]) + centre[:, None]
    Q += (d[:, None] * np.column_stack((np.cos(phi), np.sin(phi))))[:, None]
    return P, Q


def overlap_section(pairs: int, repeats: int, reference_pairs: int) -> dict:
    """ns per 12-gon pair: reference `overlap`, `overlap_batch`, the compiled kernel, shapely."""
    import shapely

    P, Q = contact_pairs(pairs)
    n = np.full(pairs, 12)
    ref = min(reference_pairs, pairs)
    methods = {
        "reference overlap (Python, per pair)": (lambda: [overlap(P[k], Q[k]) for k in range(ref)], 1),
        "overlap_batch (numpy)": (lambda: overlap_batch(P, n, Q, n), 1),
    }
    if "compiled" in ENGINES:
        from dempoly.engines.compiled import overlap_compiled

        overlap_compiled(P[:2], n[:2], Q[:2], n[:2])  # compile or load the kernel before timing
        methods["compiled kernel (numba)"] = (lambda: overlap_compiled(P, n, Q, n), 1)
    # shapely gets ready-made geometries, as dempoly gets vertex arrays
    a, b = shapely.polygons(P), shapely.polygons(Q)
    methods["shapely.intersection (vectorized)"] = (lambda: shapely.intersection(a, b), 1)
    methods["shapely intersection + area + centroid"] = (
        lambda: (lambda o: (shapely.area(o), shapely.centroid(o)))(shapely.intersection(a, b)),
        1,
    )
    timings = _interleaved(methods, repeats)
    per_pair = {}
    for name, t in timings.items():
        count = ref if name.startswith("reference") else pairs
        per_pair[name] = {"ns_per_pair": 1e9 * t["median_s"] / count, "pairs": count, "timing": t}
    base = "overlap_batch (numpy)"
    for name, t in timings.items():
        # per-pair ratios, repeat by repeat
        count = ref if name.startswith("reference") else pairs
        r = np.asarray(t["repeats_s"]) / count / (np.asarray(timings[base]["repeats_s"]) / pairs)
        per_pair[name]["relative_to_numpy_batch"] = float(np.median(r))
    hits = int(overlap_batch(P, n, Q, n).hit.sum())
    return {"pairs": pairs, "overlapping": hits, "repeats": repeats, "methods": per_pair}


# ---------------------------------------------------------------------------------------------------------
# Step time against N
# ---------------------------------------------------------------------------------------------------------


def _step_timing(scene: Scene, engine: str, repeats: int, warm: int = 3, budget: float = 0.25) -> dict:
    """Median step time; each repeat runs as many steps as take about ``budget`` s (1 to 300), so that
    the neighbour-list rebuilds of a flowing scene fall into every engine's measurement alike."""
    sim = Simulation(scene, suggest_dt(scene), engine=engine, dt_check="ignore")
    sim.run(steps=warm)
    one = measure(sim.step, 3)["median_s"]
    steps = int(min(300, max(1, math.ceil(budget / one))))
    builds0, step0 = sim.neighbour_list.builds, sim.state.step
    t = measure(sim.step, repeats, calls=steps)
    c = sim.contacts()
    return {
        "timing": t,
        "ms_per_step": 1e3 * t["median_s"],
        "us_per_body_step": 1e6 * t["median_s"] / len(scene.bodies),
        "cpu_us_per_body_step": 1e6 * t["cpu_median_s"] / len(scene.bodies),
        "contacts": int(len(c["i"])),
        "candidate_pairs": int(len(sim.neighbour_list._candidates.i)),
        "list_rebuilds_per_step": (sim.neighbour_list.builds - builds0) / max(sim.state.step - step0, 1),
    }


def scaling_section(sizes: list[int], repeats: int, reference_max: int) -> dict:
    """Step time and cost per body-step against N for a packing at rest and a falling stream."""
    out = []
    for kind, build in (("packing at rest", packing_at_rest), ("falling stream", falling_stream)):
        for n in sizes:
            scene = build(n)
            for engine in _engines():
                if engine == "reference" and n > reference_max:
                    continue
                row = _step_timing(scene, engine, repeats)
                row.update(scene=kind, bodies=len(scene.bodies), engine=engine)
                out.append(row)
                print(
                    f"  {kind:16s} N={len(scene.bodies):6d} {engine:9s} {row['ms_per_step']:9.3f} ms/step "
                    f"{row['us_per_body_step']:7.3f} us/body-step ({row['contacts']} contacts)",
                    flush=True,
                )
    flat = {}
    for kind in ("packing at rest", "falling stream"):
        for engine in _engines():
            rows = [r for r in out if r["scene"] == kind and r["engine"] == engine]
            if len(rows) > 1:
                cost = [r["us_per_body_step"] for r in rows]
                cpu = [r["cpu_us_per_body_step"] for r in rows]
                flat[f"{kind} / {engine}"] = {
                    "bodies": [r["bodies"] for r in rows],
                    "max_over_min_cost_per_body_step": max(cost) / min(cost),
                    "max_over_min_cpu_cost_per_body_step": max(cpu) / min(cpu),
                }
    return {"rows": out, "flatness": flat, "reference_max_bodies": reference_max}


# ---------------------------------------------------------------------------------------------------------
# The h1 lattice against pymunk
# ---------------------------------------------------------------------------------------------------------


def pymunk_space(scene: Scene):
    """A pymunk space with the scene's polygons, masses and positions; fixed bodies static; defaults kept."""
    import pymunk

    space = pymunk.Space()  # iterations = 10 by default
    space.gravity = tuple(scene.gravity)
    for r in scene.bodies:
        if r.fixed:
            body = pymunk.Body(body_type=pymunk.Body.STATIC)
        else:
            body = pymunk.Body(r.mass, r.inertia)
        body.position = tuple(r.position)
        body.angle = r.angle
        space.add(body, pymunk.Poly(body, [tuple(v) for v in r.vertices]))
    return space


def h1_section(repeats: int, steps: dict[str, int]) -> dict:
    """One step of the paper-scale h1 lattice per engine and pymunk's step, measured in turn."""
    scene = h1_lattice(100)
    dt = suggest_dt(scene)
    methods, sims = {}, {}
    for engine in _engines():
        sim = Simulation(scene, dt, engine=engine)
        sim.run(steps=2)
        sims[engine] = sim
        methods[f"dempoly {engine}"] = (sim.step, steps[engine])
    space = pymunk_space(scene)
    for _ in range(2):
        space.step(dt)
    methods["pymunk (10 iterations)"] = (lambda: space.step(dt), steps["pymunk"])
    timings = _interleaved(methods, repeats)
    pym = timings["pymunk (10 iterations)"]
    rows = {}
    for name, t in timings.items():
        rows[name] = {"ms_per_step": 1e3 * t["median_s"], "timing": t, "pymunk_over_this": ratio(pym, t)}
    if "dempoly reference" in timings and "dempoly numpy" in timings:
        rows["dempoly numpy"]["reference_over_this"] = ratio(
            timings["dempoly reference"], timings["dempoly numpy"]
        )
    if "dempoly compiled" in timings and "dempoly numpy" in timings:
        rows["dempoly compiled"]["numpy_over_this"] = ratio(
            timings["dempoly numpy"], timings["dempoly compiled"]
        )
    c = sims[_engines()[0]].contacts()
    return {
        "bodies": len(scene.bodies),
        "fixed": int(sum(r.fixed for r in scene.bodies)),
        "dt_s": dt,
        "contacts": int(len(c["i"])),
        "methods": rows,
    }


# ---------------------------------------------------------------------------------------------------------
# Where one step's time goes
# ---------------------------------------------------------------------------------------------------------


def _narrow_phase(sim: Simulation) -> Callable[[], object]:
    """The engine's overlap stage alone, as its `evaluate` runs it."""
    model, s = sim.model, sim.state
    q = s.q
    c = sim.neighbour_list.candidates(q[:, 0:2])
    name = sim.engine_name
    if name == "compiled":
        from dempoly.engines import compiled as k

        eng = sim.engine
        ci, cj, wi, ww = c.i, c.j, c.wall_i, c.wall
        size = ci.size + wi.size
        out = [np.empty(size, dtype=np.int64), np.empty(size, dtype=np.int64), np.empty(size)]
        out += [np.empty((size, 2)), np.empty((size, 2)), np.empty(size, dtype=np.int64)]

        def run():
            k._world_vertices(model.vertices, eng._counts, q, np.cos(q[:, 2]), np.sin(q[:, 2]), eng._world)
            return k._overlaps(
                eng._world, eng._counts, q, model.radius, ci, cj, eng._walls, eng._wall_counts, wi, ww, *out
            )

        return run
    if name == "numpy":

        def run():
            world = model.body_world_vertices(q)
            i, j = c.i, c.j
            d = q[j, :2] - q[i, :2]
            near = d[:, 0] ** 2 + d[:, 1] ** 2 < (model.radius[i] + model.radius[j]) ** 2
            i, j = i[near], j[near]
            overlap_batch(world[i], model.counts[i], world[j], model.counts[j])
            return overlap_batch(
                world[c.wall_i], model.counts[c.wall_i], model.walls[c.wall], model.wall_counts[c.wall]
            )

        return run

    def run():
        world = model.body_world_vertices(q)
        for i, j in zip(c.i.tolist(), c.j.tolist(), strict=True):
            if np.hypot(*(q[j, :2] - q[i, :2])) < model.radius[i] + model.radius[j]:
                overlap(world[i, : model.counts[i]], world[j, : model.counts[j]])
        for i, w in zip(c.wall_i.tolist(), c.wall.tolist(), strict=True):
            overlap(world[i, : model.counts[i]], model.walls[w, : model.wall_counts[w]])

    return run


def _profile_engine(sim: Simulation, repeats: int, n: int) -> dict:
    """Stage times (CPU-time medians; the stages measured in turn, repeat by repeat, to share the load)."""
    s, nl, dt = sim.state, sim.neighbour_list, sim.dt
    cand = nl.candidates(s.q[:, 0:2])

    def evaluate():
        return sim.engine.evaluate(
            s.q, s.qdot, cand, s.history, dt, friction=sim.friction, rotation=sim.rotation
        )

    t = _interleaved(
        {
            "step": (sim.step, n),
            "check": (lambda: nl.candidates(s.q[:, 0:2]), max(n, 20)),
            "narrow": (_narrow_phase(sim), n),
            "evaluate": (evaluate, n),
        },
        repeats,
    )
    rebuild = measure(lambda: nl._build(s.q[:, 0:2]), repeats, calls=max(1, n // 2))
    cpu = {k: v["cpu_median_s"] for k, v in t.items()}
    stages = {
        "broad phase (neighbour-list check)": cpu["check"],
        "overlap (narrow phase)": cpu["narrow"],
        "forces (contact law, accumulation, contact table)": max(cpu["evaluate"] - cpu["narrow"], 0.0),
        "integration and checks (Gear6, packing, blow-up checks)": max(
            cpu["step"] - cpu["evaluate"] - cpu["check"], 0.0
        ),
    }
    return {
        "step_ms": 1e3 * cpu["step"],
        "stages_ms": {k: 1e3 * v for k, v in stages.items()},
        "neighbour_list_rebuild_ms": 1e3 * rebuild["cpu_median_s"],
        "candidate_pairs": int(cand.i.size),
        "timings": {**t, "rebuild": rebuild},
    }


def profile_section(repeats: int, calls: dict[str, int]) -> dict:
    """Stage times of one h1 step per engine: broad phase, overlap, forces, integration.

    Each stage is the engine's own code for it, timed on its own at the state after two steps (CPU time);
    forces are the engine's evaluation less its overlap stage, integration the step less evaluation and
    broad phase.
    """
    scene = h1_lattice(100)
    dt = suggest_dt(scene)
    out = {}
    for engine in _engines():
        sim = Simulation(scene, dt, engine=engine)
        sim.run(steps=2)
        out[engine] = r = _profile_engine(sim, repeats, calls[engine])
        parts = ", ".join(f"{k.split(' (')[0]} {v:.3f}" for k, v in r["stages_ms"].items())
        print(f"  {engine:9s} step {r['step_ms']:.3f} ms: {parts}", flush=True)
    return out


# ---------------------------------------------------------------------------------------------------------
# Cold start of the compiled engine
# ---------------------------------------------------------------------------------------------------------


def coldstart_section(repeats: int) -> dict:
    """Seconds from a fresh interpreter to a compiled engine ready to step, with an empty and a warm cache.

    Each run is a new Python process with ``NUMBA_CACHE_DIR`` pointing at a fresh directory (cold: every
    kernel is compiled and written) and then at the same directory again (warm: loaded from disk). The
    time is that of `dempoly.engines.compiled.warm_up` (two steps of a two-body scene with a wall), and
    separately the import of dempoly with numba.
    """
    import json
    import os
    import subprocess
    import sys
    import tempfile

    if "compiled" not in ENGINES:
        return {"pending": "numba is not available"}
    code = (
        "import time, json; t0 = time.perf_counter(); import dempoly.engines.compiled as c; "
        "t1 = time.perf_counter(); w = c.warm_up(); "
        "print(json.dumps({'import_s': t1 - t0, 'first_steps_s': w}))"
    )
    runs = {"cold": [], "warm": []}
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as cache:
            env = dict(os.environ, NUMBA_CACHE_DIR=cache)
            for kind in ("cold", "warm"):
                done = subprocess.run(
                    [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600
                )
                runs[kind].append(json.loads(done.stdout.strip().splitlines()[-1]))
    return {
        kind: {
            "first_steps_s_median": float(np.median([r["first_steps_s"] for r in rs])),
            "import_s_median": float(np.median([r["import_s"] for r in rs])),
            "runs": rs,
        }
        for kind, rs in runs.items()
    }


# ---------------------------------------------------------------------------------------------------------
# End to end: the paper's heaps
# ---------------------------------------------------------------------------------------------------------


def end_to_end_section(kinds: list[str], base: int) -> dict:
    """Build heaps with `dempoly.heaps` at the given base: wall time, steps, steps per second."""
    try:
        from dempoly import heaps
    except ImportError as error:
        return {"pending": f"dempoly.heaps is not available ({error})"}
    out = {}
    for kind in kinds:
        start = time.perf_counter()
        heap = getattr(heaps, kind)(base=base)
        wall = time.perf_counter() - start
        sim = heap.sim
        out[kind] = {
            "base": base,
            "bodies": len(sim.scene.bodies),
            "engine": sim.engine_name,
            "steps": int(sim.state.step),
            "simulated_time_s": float(sim.time),
            "wall_time_s": wall,
            "steps_per_s": sim.state.step / wall,
            "relaxation": heap.relaxation,
            "construction": heap.construction,
        }
        rate = sim.state.step / wall
        print(f"  {kind} base {base}: {wall:.1f} s, {sim.state.step} steps, {rate:.0f} steps/s", flush=True)
    return out
