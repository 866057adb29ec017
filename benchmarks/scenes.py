"""Scenes timed by the benchmarks: the h1 lattice, a dense packing at rest, a falling stream.

Every scene is built from 12-gons of circumradius 0.5 mm (the paper's ~1 mm particles, ρ = 5000 kg/m³)
with the paper's contact law (Y = 1e7 N/m, γ_n = 0.1) and a stated friction coefficient.
"""

from __future__ import annotations

import math

import numpy as np

from dempoly import ContactParams, Scene, regular_polygon

__all__ = ["RADIUS", "h1_lattice", "h1_positions", "packing_at_rest", "falling_stream", "twelve_gon"]

RADIUS = 0.5e-3  # circumradius of the 12-gons in m
# 12-gon with vertices at 15° + 30°k: its faces point at 0°, 60°, 120°, …, the directions of the
# neighbours on a hexagonal lattice, so that lattice neighbours meet face to face.
_ANGLE = math.pi / 12
APOTHEM = RADIUS * math.cos(math.pi / 12)


def twelve_gon(angle: float = _ANGLE) -> np.ndarray:
    """Vertices (12, 2) in m of the benchmark 12-gon, first vertex at polar angle ``angle``."""
    return regular_polygon(12, RADIUS, angle)


def h1_positions(bottom: int = 100, spacing: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Centres (N, 2) in m and bottom-row flags (N,) of the h1 lattice (paper §3, docs/design.md §7).

    Row k = 0, 1, … holds ``bottom − 3k`` particles, centred on x = 0, at height k·(√3/2)·d above the
    bottom row: rows 100, 97, …, 1 give the 30° slope and 1717 particles. ``spacing`` d defaults to two
    apothems, so that neighbours touch face to face with zero overlap before gravity compresses them.
    """
    d = 2.0 * APOTHEM if spacing is None else spacing
    centres, bottom_row = [], []
    for k in range(bottom // 3 + 1):
        n = bottom - 3 * k
        if n < 1:
            break
        x = (np.arange(n) - (n - 1) / 2.0) * d
        centres.append(np.column_stack((x, np.full(n, k * math.sqrt(3.0) / 2.0 * d))))
        bottom_row.append(np.full(n, k == 0))
    return np.concatenate(centres), np.concatenate(bottom_row)


def h1_lattice(bottom: int = 100, mu: float = 0.0) -> Scene:
    """The h1 heap as built: 12-gons on the hexagonal lattice of `h1_positions`, bottom row fixed."""
    scene = Scene(params=ContactParams(Y=1e7, gamma_n=0.1, mu=mu))
    centres, fixed = h1_positions(bottom)
    for (x, y), f in zip(centres, fixed, strict=True):
        scene.add_body(twelve_gon(), (x, y), fixed=bool(f))
    return scene


def packing_at_rest(n: int, mu: float = 0.3) -> Scene:
    """About ``n`` 12-gons on a block of a hexagonal lattice standing on a floor, at rest and in contact.

    Neighbours meet face to face, 1e-5 of the spacing closer than touching (about the compression their
    weight causes), so that every lattice contact is open from the first step and the block stays put:
    the step cost of a dense bed at rest.
    """
    width = max(2, int(round(math.sqrt(n))))
    d = 2.0 * APOTHEM * (1.0 - 1e-5)
    scene = Scene(params=ContactParams(Y=1e7, gamma_n=0.1, mu=mu))
    half = 0.5 * (width + 1) * d
    scene.add_wall([(-half, -1e-3), (half, -1e-3), (half, 0.0), (-half, 0.0)])
    for k in range(n):
        row, col = divmod(k, width)
        x = (col - (width - 1) / 2.0 + 0.5 * (row % 2) - 0.25) * d
        y = 0.5 * d + row * math.sqrt(3.0) / 2.0 * d
        scene.add_body(twelve_gon(), (x, y))
    return scene


def falling_stream(n: int, mu: float = 0.3, seed: int = 0) -> Scene:
    """``n`` 12-gons on a loose random grid (gaps of 0.3 mm), falling at ~0.5 m/s towards a floor.

    Few contacts: the step cost of a dilute flow, dominated by the broad phase and the bookkeeping.
    """
    width = max(2, int(round(math.sqrt(n))))
    pitch = 2.0 * RADIUS + 0.3e-3
    rng = np.random.default_rng(seed)
    scene = Scene(params=ContactParams(Y=1e7, gamma_n=0.1, mu=mu))
    half = 0.5 * (width + 1) * pitch
    scene.add_wall([(-half, -1e-3), (half, -1e-3), (half, 0.0), (-half, 0.0)])
    for k in range(n):
        row, col = divmod(k, width)
        x = (col - (width - 1) / 2.0) * pitch + rng.uniform(-0.1e-3, 0.1e-3)
        y = 2e-3 + row * pitch
        scene.add_body(
            twelve_gon(rng.uniform(0, 2 * math.pi)),
            (x, y),
            velocity=(rng.normal(0.0, 0.05), -0.5 + rng.normal(0.0, 0.05)),
            omega=rng.normal(0.0, 50.0),
        )
    return scene
