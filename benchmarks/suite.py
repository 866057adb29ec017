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


def _interleaved(methods: dict[str, tuple], repeats: int) -> dict[str, Timing]:
    """Time every method once per repeat, in turn, so that all see the same load.

    Each method is ``(fn, calls)`` or ``(fn, calls, steps)``: ``calls`` calls per repeat, each doing
    ``steps`` units of work (default 1); times are per unit.
    """
    wall = {k: [] for k in methods}
    cpu = {k: [] for k in methods}
    for _ in range(repeats):
        for name, (fn, calls, *_) in methods.items():
            w0, c0 = time.perf_counter(), time.process_time()
            for _ in range(calls):
                fn()
            cpu[name].append(time.process_time() - c0)
            wall[name].append(time.perf_counter() - w0)
    return {k: Timing.of(wall[k], cpu[k], methods[k][1] * (methods[k][2:] or (1,))[0]) for k in methods}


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
    one = measure(lambda: sim.run(steps=1), 3)["median_s"]
    steps = int(min(300, max(1, math.ceil(budget / one))))
    builds0, step0 = sim.neighbour_list.builds, sim.state.step
    # `run` as a user calls it: for the compiled engine, whole runs of steps in one compiled call
    wall, cpu = [], []
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        sim.run(steps=steps)
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    t = Timing.of(wall, cpu, steps)
    c = sim.contacts()
    return {
        "timing": t,
        "ms_per_step": 1e3 * t["median_s"],
        "us_per_body_step": 1e6 * t["median_s"] / len(scene.bodies),
        "cpu_us_per_body_step": 1e6 * t["cpu_median_s"] / len(scene.bodies),
        "contacts": int(len(c)),
        "candidate_pairs": int(len(sim.neighbour_list.built.i)),
        "threads": sim.engine.threads,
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


def _runner(sim: Simulation, steps: int) -> tuple[Callable[[], object], int]:
    """``steps`` steps of ``sim`` per call, as a user runs them (`Simulation.run`); (fn, steps)."""
    return (lambda: sim.run(steps=steps)), steps


def _engine_variants() -> list[tuple[str, str, int | None]]:
    """(label, engine, threads): the compiled engine on one thread and on every core, then the others."""
    out = []
    if "compiled" in ENGINES:
        import numba

        out.append(("dempoly compiled, 1 thread", "compiled", 1))
        cores = numba.config.NUMBA_NUM_THREADS
        if cores > 1:
            out.append((f"dempoly compiled, {cores} threads", "compiled", cores))
    return out + [(f"dempoly {e}", e, None) for e in ("numpy", "reference") if e in ENGINES]


def h1_section(repeats: int, steps: dict[str, int]) -> dict:
    """Steps of the paper-scale h1 lattice per engine and pymunk's step, measured in turn.

    dempoly runs ``steps[engine]`` steps per call of `Simulation.run` (the compiled engine: in one
    compiled call), pymunk as many calls of ``space.step``; times are per step.
    """
    scene = h1_lattice(100)
    dt = suggest_dt(scene)
    methods, sims = {}, {}
    for label, engine, threads in _engine_variants():
        sim = Simulation(scene, dt, engine=engine, threads=threads)
        sim.run(steps=2)
        sims[label] = sim
        fn, calls = _runner(sim, steps[engine])
        methods[label] = (fn, 1, calls)
    space = pymunk_space(scene)
    for _ in range(2):
        space.step(dt)
    methods["pymunk (10 iterations)"] = (lambda: space.step(dt), steps["pymunk"])
    timings = _interleaved(methods, repeats)
    pym = timings["pymunk (10 iterations)"]
    rows = {}
    for name, t in timings.items():
        rows[name] = {"ms_per_step": 1e3 * t["median_s"], "timing": t, "pymunk_over_this": ratio(pym, t)}
        if name in sims:
            rows[name]["us_per_body_step"] = 1e6 * t["median_s"] / len(scene.bodies)
    if "dempoly reference" in timings and "dempoly numpy" in timings:
        rows["dempoly numpy"]["reference_over_this"] = ratio(
            timings["dempoly reference"], timings["dempoly numpy"]
        )
    for name in rows:
        if name.startswith("dempoly compiled") and "dempoly numpy" in timings:
            rows[name]["numpy_over_this"] = ratio(timings["dempoly numpy"], timings[name])
    first = next(iter(sims.values()))
    contacts = len(first.contacts())
    for name in sims:
        rows[name]["us_per_contact_step"] = 1e6 * timings[name]["median_s"] / max(contacts, 1)
    # the engines' trajectories agree to the last bit: the same state after the same number of steps
    same = {
        name: bool(np.array_equal(sim.state.q, first.state.q))
        for name, sim in sims.items()
        if sim.state.step == first.state.step
    }
    return {
        "bodies": len(scene.bodies),
        "fixed": int(sum(r.fixed for r in scene.bodies)),
        "dt_s": dt,
        "contacts": int(contacts),
        "candidate_pairs": int(first.neighbour_list.built.i.size),
        "methods": rows,
        "bit_identical_where_steps_agree": same,
    }


# ---------------------------------------------------------------------------------------------------------
# Where one step's time goes
# ---------------------------------------------------------------------------------------------------------


def _compiled_stages(sim: Simulation, cand) -> dict[str, tuple[Callable[[], object], int]]:
    """The compiled engine's kernels of one step, each on its own, at the current state."""
    from dempoly.engines import compiled as k

    eng, s, p = sim.engine, sim.state, sim.model.params
    q, qdot = s.q.copy(), s.qdot.copy()
    b = eng._buffers_for(cand)
    m = cand.i.size + cand.wall_i.size
    keys, springs = np.zeros(0, dtype=np.int64), np.zeros(0)

    def world():
        k._world_vertices(eng._body, eng._counts, q, b.world)

    def narrow():
        k._narrow(
            b.world, eng._counts, q, eng._radius, cand.i, cand.j, eng.wall_world, eng._wall_counts,
            cand.wall_i, cand.wall, eng.threads, b.hit[:m], b.slots[:m],
        )  # fmt: skip
        return k._compact(
            cand.i,
            cand.j,
            cand.wall_i,
            cand.wall,
            b.hit[:m],
            b.slots[:m],
            b.ii,
            b.jj,
            b.area,
            b.point,
            b.normal,
        )

    world()
    n = narrow()

    def law():
        k._law(
            n, b.ii, b.jj, b.area, b.point, b.normal, q, qdot, eng._mass, eng.wall_q, eng.wall_qdot, keys,
            springs, sim.dt, p.Y, p.gamma_n, p.mu, p.k_t, p.reduced, p.tensile, sim.friction, b.law,
        )  # fmt: skip
        k._accumulate(n, b.ii, b.jj, b.law, sim.rotation, b.force, b.torque)

    return {"world vertices": (world, 20), "narrow": (narrow, 20), "law": (law, 20)}


def _profile_engine(sim: Simulation, repeats: int, n: int) -> dict:
    """Stage times (CPU-time medians; the stages measured in turn, repeat by repeat, to share the load).

    Python engines: the engine's own `narrow_phase` and `contact_law`; the compiled engine: its kernels
    (world vertices, narrow phase with compaction, contact law with accumulation). The step is
    `Simulation.run` per step; integration and checks are the step less the stages.
    """
    s, nl, dt = sim.state, sim.neighbour_list, sim.dt
    cand = nl.candidates(s.q[:, 0:2])
    steps = max(n, 1)
    methods = {"step": (lambda: sim.run(steps=steps), 1), "check": (lambda: nl.candidates(s.q[:, 0:2]), 20)}
    if sim.engine_name == "compiled":
        methods.update(_compiled_stages(sim, cand))
    else:
        geometry = sim.engine.narrow_phase(s.q, cand)

        def law():
            return sim.engine.contact_law(
                geometry, s.q, s.qdot, s.history, dt, friction=sim.friction, rotation=sim.rotation
            )

        methods.update({"narrow": (lambda: sim.engine.narrow_phase(s.q, cand), n), "law": (law, n)})
    t = _interleaved(methods, repeats)
    rebuild = measure(lambda: nl._build(s.q[:, 0:2]), repeats, calls=max(1, n // 2))
    cpu = {k: v["cpu_median_s"] for k, v in t.items()}
    cpu["step"] /= steps
    narrow = cpu["narrow"] + cpu.get("world vertices", 0.0)
    stages = {
        "broad phase (neighbour-list check)": cpu["check"],
        "overlap (narrow phase)": narrow,
        "forces (contact law, accumulation, contact table)": cpu["law"],
        "integration and checks (Gear6, blow-up checks, springs)": max(
            cpu["step"] - narrow - cpu["law"] - (0.0 if sim.engine_name == "compiled" else cpu["check"]), 0.0
        ),
    }
    return {
        "step_ms": 1e3 * cpu["step"],
        "stages_ms": {k: 1e3 * v for k, v in stages.items()},
        "neighbour_list_rebuild_ms": 1e3 * rebuild["cpu_median_s"],
        "candidate_pairs": int(cand.i.size),
        "threads": sim.engine.threads,
        "timings": {**t, "rebuild": rebuild},
    }


def profile_section(repeats: int, calls: dict[str, int], base: int = 100) -> dict:
    """Stage times of one step of the h1 lattice of ``base`` per engine: broad phase, overlap, forces,
    integration (CPU time).

    The compiled engine on one thread (CPU time of the parallel stages would add the threads' times).
    """
    scene = h1_lattice(base)
    dt = suggest_dt(scene)
    out = {}
    for engine in _engines():
        sim = Simulation(scene, dt, engine=engine, threads=1 if engine == "compiled" else None)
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
    time is that of `dempoly.engines.compiled.ensure_compiled` (what `dempoly warm-up` runs: two steps of
    a two-body scene with a wall, Gear6 and Verlet), and separately the import of dempoly with numba.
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
        "t1 = time.perf_counter(); w = c.ensure_compiled(); "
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
    """Build heaps with `dempoly.heaps` at the given base: wall time, steps, steps per second.

    ``wall_time_s`` is the whole call; ``build_wall_time_s`` the heap's own clock, which starts after the
    compiled engine is compiled or loaded (``compile_time_s``, once per process).
    """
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
            "threads": sim.engine.threads,
            "build_wall_time_s": heap.wall_time_s,
            "compile_time_s": heap.summary()["compile_time_s"],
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
