"""Shape measures of a heap: which particles belong to it, its slopes, outline and departure from a
triangle (paper §4: the random heaps' smaller angles, h3 "not triangular")."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from dempoly.heaps.params import ROW_HEIGHT, SPACING
from dempoly.simulation import Simulation

__all__ = [
    "floor_bodies",
    "carried",
    "heap_members",
    "heap_cluster",
    "bottom_layer",
    "base_width",
    "angle_of_repose",
    "surface_profile",
    "triangle_misfit",
]


def floor_bodies(sim: Simulation) -> NDArray:
    """(N,) bool: the floor's bodies: the fixed ones, and those held by tethers (h1's spring-mounted
    row, `dempoly.heaps.params.base_mounts`)."""
    floor = sim.model.fixed.copy()
    floor[sim.model.tether_body] = True
    return floor


def carried(sim: Simulation, floor_level: float) -> NDArray:
    """(N,) bool: movable particles not fallen below the floor's surface."""
    return ~floor_bodies(sim) & (sim.state.position[:, 1] > floor_level - SPACING)


def heap_members(sim: Simulation) -> NDArray:
    """(N,) bool: the heap, the largest group of movable particles joined by body–body contacts.

    A particle that rolled away and touches only the floor, or fell off its edge, is not part of it:
    its weight is not the heap's, and it does not hold up the heap's relaxation. Contacts with the
    floor do not join (the floor would join every particle lying on it).
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    m = sim.model
    c = sim.contacts()
    free = ~floor_bodies(sim)
    i, j = c["i"], c["j"]
    link = (j >= 0) & free[i] & free[np.maximum(j, 0)]
    n = m.n_bodies
    graph = coo_matrix((np.ones(int(link.sum())), (i[link], j[link])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    counts = np.bincount(label[free], minlength=int(label.max()) + 1)
    return free & (label == int(np.argmax(counts)))


def heap_cluster(
    sim: Simulation, floor_level: float, link: float = 1.25 * SPACING, max_speed: float | None = None
) -> NDArray:
    """(N,) bool: the heap proper, the largest group of particles linked by near neighbours.

    Two carried particles (`carried`) are linked when their centres are less than ``link`` apart
    (touching, or a gap of at most a quarter diameter: a heap poured onto a smooth floor spreads its
    lowest layer with small gaps, so open contacts must not split it). A particle that rolled away
    across the floor is not linked. ``max_speed`` (m/s) leaves out faster particles first (the falling
    stream, whose particles are closer than ``link`` near the source).
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    keep = carried(sim, floor_level)
    if max_speed is not None:
        keep &= np.hypot(*sim.state.velocity.T) < max_speed
    index = np.flatnonzero(keep)
    out = np.zeros(sim.model.n_bodies, dtype=bool)
    if index.size == 0:
        return out
    pairs = cKDTree(sim.state.position[index]).query_pairs(link, output_type="ndarray")
    n = index.size
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    out[index[label == int(np.argmax(np.bincount(label)))]] = True
    return out


def bottom_layer(positions: NDArray, floor_level: float) -> NDArray:
    """Particles of the lowest layer: centre less than 0.75 d above the floor's surface."""
    return positions[:, 1] - floor_level < 0.75 * SPACING


def base_width(positions: NDArray, floor_level: float) -> float:
    """Width in m of a heap's lowest layer: the span of its centres plus one spacing (0 if empty)."""
    x = positions[bottom_layer(positions, floor_level), 0]
    return float(np.ptp(x) + SPACING) if x.size else 0.0


def angle_of_repose(positions: NDArray, floor_level: float, top_fraction: float = 0.2) -> dict:
    """Slope angle of the two flanks of a heap, in degrees, from its outermost particles.

    ``positions`` are the heap's particles (`heap_members`). The heap is cut into horizontal bands one
    lattice row high (band k holds the centres nearest to the height of the k-th lattice row above a
    row resting on the floor); each band's outermost centres on the left and on the right are the
    flanks. A straight line x(z) is fitted to each flank through the bands below the top
    ``top_fraction`` of the height (the rounded apex), and the angle is atan(1/|dx/dz|). For h1 every
    band is one lattice row and the result is 30° exactly.

    Also ``angle_height_base_deg`` = atan(2H/W), H the height of the highest centre above the lowest
    layer's and W the lowest layer's centre span: the slope of the triangle with the heap's height and
    base, which uses every row and so stays meaningful for small heaps (exactly 30° for h1 as well).

    Returns ``angle_deg`` (mean of the flanks), ``angle_left_deg``, ``angle_right_deg``,
    ``angle_height_base_deg``, ``rows``.
    """
    z0 = floor_level - 0.5 * SPACING  # where the centres of a row under the lowest one would sit
    band = np.rint((positions[:, 1] - z0) / ROW_HEIGHT).astype(int)
    levels, left, right = [], [], []
    for k in np.unique(band):
        x = positions[band == k, 0]
        levels.append(k * ROW_HEIGHT)
        left.append(x.min())
        right.append(x.max())
    levels, left, right = map(np.asarray, (levels, left, right))
    result = {"angle_deg": math.nan, "angle_left_deg": math.nan, "angle_right_deg": math.nan}
    result["rows"] = int(levels.size)
    if levels.size < 2:
        result["angle_height_base_deg"] = math.nan
        return result
    lowest = band == band.min()
    height = float(positions[:, 1].max() - positions[lowest, 1].mean())
    result["angle_height_base_deg"] = math.degrees(
        math.atan2(2.0 * height, float(np.ptp(positions[lowest, 0])))
    )
    use = levels <= levels.min() + (1.0 - top_fraction) * np.ptp(levels)
    if use.sum() < 2:
        use[:2] = True
    angles = []
    for name, edge in (("angle_left_deg", left), ("angle_right_deg", right)):
        slope = np.polyfit(levels[use], edge[use], 1)[0]  # dx/dz of this flank
        angle = math.degrees(math.atan2(1.0, abs(slope)))
        result[name] = angle
        angles.append(angle)
    result["angle_deg"] = float(np.mean(angles))
    return result


def surface_profile(
    positions: NDArray, floor_level: float, width: float = SPACING
) -> tuple[NDArray, NDArray]:
    """The heap's outline: height above the floor (m) of the highest centre in bins of ``width`` along x.

    ``positions`` are the heap's particles (`heap_members`). Returns the centres and heights of the
    bins that hold a particle.
    """
    x, z = positions[:, 0], positions[:, 1] - floor_level
    which = np.rint(x / width).astype(int)
    keys = np.unique(which)
    top = np.array([z[which == k].max() for k in keys])
    return keys * width, top


def triangle_misfit(x: NDArray, top: NDArray) -> dict:
    """How far an outline z(x) is from a triangle: the best symmetric tent z = a − b|x − c| fitted to it.

    Returns ``triangle_rms_misfit`` (rms of z − fit over the outline, divided by the heap height)
    and ``fill_ratio``: the area under the outline over that of the triangle with the same base and
    height (1 for a triangle; > 1 for a flattened, dome-like heap; < 1 for a concave one).
    """
    if x.size < 3:
        return {"triangle_rms_misfit": math.nan, "fill_ratio": math.nan}
    height = float(top.max())
    best = None
    for c in np.linspace(x.min(), x.max(), 41)[5:-5]:
        design = np.column_stack((np.ones_like(x), -np.abs(x - c)))
        coef, *_ = np.linalg.lstsq(design, top, rcond=None)
        rms = float(np.sqrt(np.mean((design @ coef - top) ** 2)))
        if best is None or rms < best:
            best = rms
    span = float(np.ptp(x)) + SPACING
    area = float(np.sum(top)) * float(np.median(np.diff(np.sort(x))))
    return {"triangle_rms_misfit": best / height, "fill_ratio": area / (0.5 * span * height)}
