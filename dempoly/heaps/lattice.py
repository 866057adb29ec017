"""Heap h1 (paper §3.1): 12-gons on a hexagonal lattice, the lowermost row fixed, slope 30°."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from dempoly.heaps.build import Build
from dempoly.heaps.grains import disorder_scales
from dempoly.heaps.params import LATTICE_GAP, ROW_HEIGHT, SPACING, HeapParams, base_mounts, particle
from dempoly.heaps.result import Heap
from dempoly.scene import Scene

__all__ = ["h1", "h1_positions"]


def h1_positions(base: int, gap: float = 0.0) -> tuple[NDArray, NDArray]:
    """Centres (N, 2) in m and fixed-row flags of the h1 lattice: rows base, base − 3, …, ≥ 1.

    Row k is centred on x = 0 at height k·(√3/2)·d'; a row three shorter than the one below is
    shifted by half a spacing on the hexagonal lattice, which gives the 30° slope. The spacing is
    d' = d·(1 + gap): neighbours touch face to face for gap = 0.
    """
    spacing = SPACING * (1.0 + gap)
    centres, fixed = [], []
    for k in range(base // 3 + 1):
        n = base - 3 * k
        if n < 1:
            break
        x = (np.arange(n) - 0.5 * (n - 1)) * spacing
        centres.append(np.column_stack((x, np.full(n, k * ROW_HEIGHT * (1.0 + gap)))))
        fixed.append(np.full(n, k == 0))
    return np.concatenate(centres), np.concatenate(fixed)


def h1(params: HeapParams | None = None, **options) -> Heap:
    """Heap h1 (paper §3.1): 12-gons on a hexagonal lattice, lowermost row fixed, slope 30°.

    The rows base, base − 3, … are placed on the lattice at once, neighbours face to face a nanometre
    apart (`LATTICE_GAP`), and the whole heap is relaxed under gravity (the paper: "the whole structure
    is built up and relaxed simultaneously", §4). With ``jitter`` = 0 (default) nothing is random and
    the seed is unused. ``jitter`` > 0 moves each movable particle by a random vector (from the seed)
    with components uniform in ±jitter·d: a nanometre (jitter ~1e-6) is physically nothing, but under
    the light loads of 1 mm particles the face-to-face overlaps are nanometres deep, so the relaxed
    contact network depends on such details; an ensemble over seeds measures how much.
    ``disorder`` r > 0 is Luding's (1997): each 12-gon, the fixed row's too, scaled by 1 + ξ, ξ uniform
    in [−r/2, r/2] from the seed, on a lattice widened by 1 + r/2 (`dempoly.heaps.grains`).
    ``base_springs`` K (N/m): the lowest row is mounted on springs instead of fixed (paper §3.1,
    `dempoly.heaps.params.base_mounts`): each of its bodies tethered (`dempoly.Scene.add_tether`) to its
    lattice position, free to move vertically on a critically damped spring K; the floor's level is
    then the row's top face where it settled.

    Parameters
    ----------
    params : HeapParams, optional
        Every input of the build (``kind`` is set to "h1"). Fields may also be given as keywords,
        ``h1(base=30, mu=0.3)``, alone or as changes to ``params``.
    options : the `HeapParams` fields, and what does not change the result: ``progress`` (a tqdm
        bar; None: on a terminal, else a line at a steady interval; ``"lines"``: lines always),
        ``threads`` (the compiled engine's), ``checkpoint`` (a `dempoly.heaps.Checkpoint`) and
        ``resume`` (continue from that checkpoint).
    """
    build = Build.start("h1", params, options)
    p = build.params
    rows = math.ceil(p.base / 3)
    if build.resumed is None:
        scene = Scene(params=p.contact)
        # with disorder r the lattice is wider by 1 + r/2: the largest neighbours just touch (grains.py)
        gap = (1.0 + LATTICE_GAP) * (1.0 + 0.5 * p.disorder) - 1.0
        centres, fixed = h1_positions(p.base, gap)
        rng = p.rng()
        scales = disorder_scales(rng, len(centres), p.disorder)  # draws nothing at r = 0
        if p.jitter:
            centres = centres + np.where(
                fixed[:, None], 0.0, rng.uniform(-p.jitter, p.jitter, centres.shape) * SPACING
            )
        shape = particle()
        springs = p.base_springs is not None
        for c, f, scale in zip(centres, fixed, scales, strict=True):
            # a spring-mounted row moves but does not turn (the paper: "permitting vertical motion")
            b = scene.add_body(shape * scale, c, density=p.density, fixed=bool(f) and not springs,
                               rotation=not (bool(f) and springs))  # fmt: skip
            if f and springs:
                mount = base_mounts(p, scene.bodies[b].mass)
                scene.add_tether(b, c, mount["k_y"], mount["c_y"], dofs=("y",))
                scene.add_tether(b, c, mount["k_x"], mount["c_x"], dofs=("x",))
        sim = build.simulation(scene)
        build.construction = {"placed": int(len(centres)), "rows": int(rows), "fixed_row": int(p.base),
                              "protocol": "lattice", "disorder": p.disorder,
                              "size_range": [float(scales.min()), float(scales.max())]}  # fmt: skip
        if springs:
            build.construction["base_springs"] = {**base_mounts(p, scene.bodies[0].mass), "unit_k": "N/m",
                                                  "unit_c": "N s/m", "bodies": int(p.base)}  # fmt: skip
        relax_from = {}
    else:
        sim, _, relax_from = build.resumed
    cap = p.relax_time_cap()
    bar = build.progress(int(cap / sim.dt), sim.dt)
    try:
        relaxation = build.relax(sim, lambda: ~sim.model.fixed, rows, bar, relax_from, {})
    finally:
        bar.close()
    floor_level = 0.5 * SPACING
    if p.base_springs is not None:  # the row's top face where the springs let it settle
        floor_level += float(np.mean(sim.state.q[sim.model.tether_body, 1]))
    return build.finish(sim, floor_level=floor_level, relaxation=relaxation)
