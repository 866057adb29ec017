"""Heaps h2 and h3 (paper §3.2): 12-gons poured from a point source onto a rough (h2) or smooth (h3) floor."""

from __future__ import annotations

import math

import numpy as np

from dempoly.heaps import grains, sources
from dempoly.heaps.build import Build
from dempoly.heaps.params import CIRCUMRADIUS, ROW_HEIGHT, SIDES, SPACING, HeapParams, base_mounts, particle
from dempoly.heaps.result import Heap
from dempoly.heaps.shape import bottom_layer, heap_cluster, heap_members
from dempoly.scene import Scene

__all__ = ["h2", "h3"]

CHECK_EVERY = 25  # steps between looks at the source (~0.1 ms: the stream moves ~d/50)
LOOK_EVERY = 100  # steps between looks at the heap (its top, its lowest layer)
# The source is tested inside the run of steps (`Simulation.run`'s ``stop_when``, `sources.clear_test`),
# which comes back to Python only at a look at the heap or at a clear source: the drops fall on the
# steps of a loop that came back every CHECK_EVERY steps to test it, bit for bit.


def h2(params: HeapParams | None = None, **options) -> Heap:
    """Heap h2 (paper §3.2): particles dropped from a point source onto a slightly rough floor.

    The floor is a row of fixed 12-gons at spacing d, ``floor_width``·base particles wide, each
    lowered by a random height in [0, roughness·d). Particles (random orientation, x jittered by
    0.02 d about the axis) leave a point source above the middle with ``drop_speed`` (m/s) downwards,
    one as soon as the previous one is clear of the source, until the heap's lowest layer holds
    ``base`` particles (paper §3.2: "the number of particles in the lowermost layer was again about
    100"; or until ``max_particles``, default 3·base²/6, are poured); then the heap relaxes. The
    relaxation cap defaults to 0.5 s more than h1's: a poured heap goes on avalanching for a while.
    The point source follows the heap's top, ``clearance``·d above the centre of its highest particle,
    so that particles meet the apex at about sqrt(drop_speed² + 2g(clearance − 1)d) whatever the heap's
    size, and pour at about drop_speed / (1.05·2R) particles per second. The defaults, 0.2 m/s and
    8 d, give impacts at 0.4 m/s, four times sqrt(g d): the paper's "rather large impact velocity"
    (§4), which it holds responsible for the random heaps' smaller angles. Measured (μ = 0.6, two
    seeds): at base 16, 21° and 30° with a fall of half a diameter (0.22 m/s), 24° and 18° with the
    default; at base 31 the gentle fall builds heaps of 30° and 35°. A faster stream (drop_speed
    0.5 m/s and more) scatters a small heap over the floor instead.

    Parameters and options as in `dempoly.heaps.h1` (``kind`` is set to "h2").
    """
    return _poured(Build.start("h2", params, options))


def h3(params: HeapParams | None = None, **options) -> Heap:
    """Heap h3 (paper §3.2): as `h2`, onto a smooth floor (one wall, ``floor_width``·base particles wide).

    Friction acts on the wall contacts too (Coulomb with the same μ), which is what lets polygons
    form a heap on a smooth surface (paper §2.2).
    """
    return _poured(Build.start("h3", params, options))


def _drop(sim_or_scene, rng: np.random.Generator, source: np.ndarray, p: HeapParams) -> int:
    return sim_or_scene.add_body(
        grains.draw(p.grains, rng, CIRCUMRADIUS, SIDES),
        source + [rng.normal(0.0, 0.02 * SPACING), 0.0],
        velocity=(0.0, -p.drop_speed),
        density=p.density,
    )


def _floor_name(p: HeapParams) -> str:
    if p.kind == "h3":
        return "smooth: a wall"
    return (
        "rough: fixed 12-gons"
        if p.base_springs is None
        else f"rough: 12-gons on springs of {p.base_springs:g} N/m"
    )


def _poured(build: Build) -> Heap:
    p = build.params
    max_particles = p.particle_cap()
    clearance = p.source_clearance() * SPACING
    if build.resumed is None:
        rng = p.rng()
        scene = Scene(params=p.contact)
        half = 0.5 * p.floor_width * p.base * SPACING
        if p.kind == "h2":
            # Rough floor: fixed 12-gons side by side, each lowered by a random fraction of roughness·d.
            n_floor = 2 * math.ceil(half / SPACING) + 1
            xs = (np.arange(n_floor) - (n_floor - 1) / 2) * SPACING
            drops = rng.uniform(0.0, p.roughness * SPACING, n_floor)
            springs = p.base_springs is not None
            for x, dz in zip(xs, drops, strict=True):
                # on springs the floor's grains move vertically but do not turn (`base_mounts`)
                centre = (x, -0.5 * SPACING - dz)
                b = scene.add_body(particle(), centre, density=p.density, fixed=not springs, rotation=False)
                if springs:
                    mount = base_mounts(p, scene.bodies[b].mass)
                    scene.add_tether(b, centre, mount["k_y"], mount["c_y"], dofs=("y",))
                    scene.add_tether(b, centre, mount["k_x"], mount["c_x"], dofs=("x",))
            # mean height of the floor particles' tops (on springs: where they are anchored; under the
            # heap they sink by up to the weight of the column above over K)
            floor_level = -0.5 * p.roughness * SPACING
        else:
            scene.add_wall([(-half, -SPACING), (half, -SPACING), (half, 0.0), (-half, 0.0)])
            floor_level = 0.0
        # The point source sits above the middle, `clearance` above the centre of the heap's highest
        # particle (it rises with the heap, never falls), so that every particle meets the apex at the
        # same speed whatever the heap's size (it falls about clearance − d before it touches). A
        # particle leaves it as soon as no body is within SOURCE_CLEARANCE (`HeapParams.pour_interval`).
        source = sources.first_source(p, rng, floor_level)
        first = _drop(scene, rng, source, p)  # the scene must not be empty when the simulation starts
        sim = build.simulation(scene)
        loop_start = {"phase": "pour", "dropped": 1, "lowest": 0, "first": first, "floor_level": floor_level}
        source = sources.after_drop(p, rng, sim, source, loop_start, floor_level)
        loop = loop_start
        resumed_in = None
    else:
        sim, resumed_in, loop = build.resumed
        floor_level = loop["floor_level"]
        if resumed_in == "pour":
            rng = np.random.default_rng()
            rng.bit_generator.state = loop.pop("rng")
            source = np.array(loop.pop("source"))
    steps_per_particle = p.pour_interval() / sim.dt
    cap = p.relax_time_cap()
    bar = build.progress(int(max_particles * steps_per_particle + cap / sim.dt), sim.dt)
    # A source buried by its own heap would wait for ever: stop pouring after this many steps (at the
    # first test of the source at or after it).
    max_drop_steps = int(3 * max_particles * steps_per_particle) + 10_000
    last_test = -(-max_drop_steps // CHECK_EVERY) * CHECK_EVERY

    def saved_loop() -> dict:
        return {**loop, "rng": rng.bit_generator.state, "source": source.tolist()}

    try:
        if resumed_in != "relax":
            skip_run = resumed_in == "pour"  # the checkpoint was taken right after a run of steps
            while loop["dropped"] < max_particles and sim.state.step < max_drop_steps:
                if not skip_run:
                    before = sim.state.step
                    clear = sources.clear_test(p, source, loop, CHECK_EVERY, LOOK_EVERY)
                    sim.run(steps=last_test - before, progress=False, stop_when=clear)
                    bar.update(sim.state.step - before)
                    build.checkpoint_due(sim, "pour", saved_loop)
                skip_run = False
                pos = sim.state.position
                if sim.state.step % LOOK_EVERY == 0:
                    # the heap so far: slow particles (not the stream) linked to each other
                    heap = heap_cluster(sim, floor_level, max_speed=0.5 * max(p.drop_speed, 0.1))
                    if heap.any():
                        if sources.follows_top(p):
                            source[1] = max(source[1], float(pos[heap, 1].max()) + clearance)
                        loop["lowest"] = int(np.sum(bottom_layer(pos[heap], floor_level)))
                        if loop["lowest"] >= p.base and sources.follows_top(p):
                            break
                if not sources.ready(p, sim, source, loop):
                    continue
                _drop(sim, rng, source, p)
                loop["dropped"] += 1
                source = sources.after_drop(p, rng, sim, source, loop, floor_level)
                bar.update(0, dropped=loop["dropped"], lowest=f"{loop['lowest']}/{p.base}")
            lowest, dropped = loop["lowest"], loop["dropped"]
            build.construction = {
                "dropped": int(dropped),
                "first_particle": int(loop["first"]),
                "source_height_at_end_m": float(source[1]),
                "clearance_m": clearance,
                "drop_steps": int(sim.state.step),
                "drop_time_s": float(sim.time),
                "stopped_because": (
                    f"the lowest layer holds {lowest} >= {p.base} particles"
                    if lowest >= p.base and sources.follows_top(p)
                    else ("max_particles dropped" if dropped >= max_particles else "pouring took too long")
                ),
                "lowest_layer_at_stop": lowest,
                "floor": _floor_name(p),
                "protocol": p.protocol,
                "grains": p.grains,
                "nominal_impact_speed_m_s": p.nominal_impact_speed(),
                "floor_level_m": floor_level,
            }
        relax_from = loop if resumed_in == "relax" else {}
        rows = (build.construction["source_height_at_end_m"] - floor_level) / ROW_HEIGHT
        keep = {"floor_level": floor_level}
        relaxation = build.relax(sim, lambda: heap_members(sim), rows, bar, relax_from, keep)
    finally:
        bar.close()
    return build.finish(sim, floor_level=floor_level, relaxation=relaxation)
