"""Random convex polygons from a numpy seed, and the padded arrays `dempoly.overlap.overlap_batch` reads.

For tests that want many plain pairs reproducibly (the engines' and the overlap's tests); hypothesis
strategies that also reach the degenerate configurations are in `dempoly.testing.strategies`.
Lengths in m.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import ConvexHull

from dempoly.geometry import regular_polygon

__all__ = ["pad", "random_pairs", "random_polygon", "rect"]


def rect(x0: float, y0: float, x1: float, y1: float) -> NDArray:
    """The axis-aligned rectangle [x0, x1] × [y0, y1], counter-clockwise, as (4, 2) vertices (m)."""
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)


def pad(polygons: list[NDArray], fill: float | None = None) -> tuple[NDArray, NDArray]:
    """(K, n_max, 2) padded as overlap_batch documents (last vertex repeated), or with ``fill`` values;
    and the (K,) vertex counts."""
    counts = np.array([len(p) for p in polygons])
    out = np.empty((len(polygons), counts.max(), 2))
    for k, p in enumerate(polygons):
        out[k, : len(p)] = p
        out[k, len(p) :] = p[-1] if fill is None else fill
    return out, counts


def random_polygon(rng: np.random.Generator, center: NDArray, scale: float) -> NDArray:
    """A random regular n-gon, or the convex hull of random points (counter-clockwise), about ``center``."""
    if rng.random() < 0.5:
        n = int(rng.integers(3, 13))
        return regular_polygon(n, scale * rng.uniform(0.3, 1.0), rng.uniform(0.0, 2 * np.pi)) + center
    points = rng.normal(size=(int(rng.integers(5, 25)), 2)) * scale * rng.uniform(0.3, 1.0, 2)
    hull = ConvexHull(points)
    return points[hull.vertices] + center


def random_pairs(
    seed: int, count: int, reach: float = 2.0, scale: float = 1e-3, world: tuple[float, float] = (0.37, -0.21)
) -> list[tuple[NDArray, NDArray]]:
    """Pairs of random convex polygons ~``scale`` m across, centres up to ``reach`` sizes apart, near the
    point ``world`` (m; away from the origin, so that rounding is that of a real scene)."""
    rng = np.random.default_rng(seed)
    pairs = []
    for _ in range(count):
        c = np.asarray(world) + rng.uniform(-0.01, 0.01, 2)
        phi = rng.uniform(0, 2 * np.pi)
        offset = rng.uniform(0.0, reach * scale) * np.array([np.cos(phi), np.sin(phi)])
        pairs.append((random_polygon(rng, c, scale), random_polygon(rng, c + offset, scale)))
    return pairs
