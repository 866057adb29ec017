"""Heap h1 (paper §3.1): 12-gons on a hexagonal lattice, the lowermost row fixed, slope 30°."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from dempoly.heaps.build import Build
from dempoly.heaps.params import LATTICE_GAP, ROW_HEIGHT, SPACING, HeapParams, particle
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

    Parameters
    ----------
    params : HeapParams, optional
        Every input of the build (``kind`` is set to "h1"). Fields may also be given as keywords,
        ``h1(base=30, mu=0.3)``, alone or as changes to ``params``.
    options : the `HeapParams` fields, and what does not change the result: ``progress`` (a tqdm
        bar; None: on a terminal only), ``threads`` (the compiled engine's), ``checkpoint`` (a
        `dempoly.heaps.Checkpoint`) and ``resume`` (continue from that checkpoint).
    """
    build = Build.start("h1", params, options)
    p = build.params
    rows = math.ceil(p.base / 3)
    if build.resumed is None:
        scene = Scene(params=p.contact)
        centres, fixed = h1_positions(p.base, LATTICE_GAP)
        if p.jitter:
            rng = p.rng()
            centres = centres + np.where(
                fixed[:, None], 0.0, rng.uniform(-p.jitter, p.jitter, centres.shape) * SPACING
            )
        shape = particle()
        for c, f in zip(centres, fixed, strict=True):
            scene.add_body(shape, c, density=p.density, fixed=bool(f))
        sim = build.simulation(scene)
        build.construction = {"placed": int(len(centres)), "rows": int(rows), "fixed_row": int(p.base)}
        relax_from = {}
    else:
        sim, _, relax_from = build.resumed
    cap = p.relax_time_cap()
    bar = build.progress(int(cap / sim.dt), sim.dt)
    try:
        relaxation = build.relax(sim, lambda: ~sim.model.fixed, rows, bar, relax_from, {})
    finally:
        bar.close()
    return build.finish(sim, floor_level=0.5 * SPACING, relaxation=relaxation)
