"""Broad phase: candidate pairs from bounding circles, with a Verlet skin (docs/design.md §8).

A pair (i, j) is a candidate while |x_i − x_j| < R_i + R_j + skin, R being the bounding radius
about the centroid (rotation never changes it). The list is rebuilt only when some body has moved
more than skin/2 since the last build, so between rebuilds no overlapping pair can be missing.
Candidates are returned sorted, which makes the order of force accumulation independent of
when the list was rebuilt: a restarted run stays bit-identical.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from dempoly.state import pad_polygons

__all__ = [
    "Candidates",
    "NeighbourList",
    "point_polygon_distance",
    "point_polygons_distance",
    "squared_displacement",
    "near_point",
]


@dataclass(frozen=True)
class Candidates:
    """Candidate body pairs ``(i, j)`` with i < j, and body–wall pairs ``(wall_i, wall)``."""

    i: NDArray[np.int64]
    j: NDArray[np.int64]
    wall_i: NDArray[np.int64]
    wall: NDArray[np.int64]

    def involving(self, bodies: NDArray) -> Candidates:
        """The candidates with a body of ``bodies`` ((N,) bool) in them, in the same order."""
        pairs = bodies[self.i] | bodies[self.j]
        walls = bodies[self.wall_i]
        return Candidates(self.i[pairs], self.j[pairs], self.wall_i[walls], self.wall[walls])


def point_polygon_distance(points: NDArray, polygon: NDArray) -> NDArray:
    """Distance (m) from each point (P, 2) to a convex CCW polygon (n, 2); 0 inside."""
    return point_polygons_distance(points, np.asarray(polygon, dtype=float)[None])[:, 0]


def point_polygons_distance(points: NDArray, polygons: NDArray) -> NDArray:
    """Distances (P, W) in m from each point (P, 2) to each convex CCW polygon of (W, n, 2); 0 inside.

    Polygons may be padded by repeating their last vertex (`dempoly.state.pad_polygons`): a zero-length
    edge changes no distance and no inside test. All polygons at once: the wall candidates of a rebuild
    were one call per wall, most of a drum's rebuild time.
    """
    a = polygons[None]  # (1, W, n, 2)
    ab = np.roll(polygons, -1, axis=1)[None] - a
    ap = points[:, None, None, :] - a  # (P, W, n, 2)
    t = np.clip(np.sum(ap * ab, axis=3) / np.maximum(np.sum(ab * ab, axis=3), 1e-300), 0.0, 1.0)
    closest = a + t[..., None] * ab
    gap = points[:, None, None, :] - closest
    dist = np.min(np.hypot(gap[..., 0], gap[..., 1]), axis=2)
    inside = np.all(ab[..., 0] * ap[..., 1] - ab[..., 1] * ap[..., 0] >= 0, axis=2)
    return np.where(inside, 0.0, dist)


def squared_displacement(x, y, x0, y0):
    """|(x, y) − (x0, y0)|² in m², the skin test's measure of how far a point moved since the last build.

    Scalars or arrays: the compiled engine's run of steps tests each body with it, `NeighbourList` all at
    once; the list holds while the largest is at most (skin/2)².
    """
    dx, dy = x - x0, y - y0
    return dx * dx + dy * dy


def near_point(x, y, px, py, radius):
    """Whether the point (x, y) is closer than ``radius`` to (px, py), all in m: hypot(x − px, y − py) <
    radius, strictly (a body exactly ``radius`` away is clear).

    Scalars or arrays: a pour's source test (`dempoly.simulation.SourceClear`; "is the source clear of
    every body?") runs it on all bodies at once in Python and body by body in the compiled engine's run of
    steps, with the same bits (numpy's and numba's hypot are both the C library's).
    """
    return np.hypot(x - px, y - py) < radius


class NeighbourList:
    """Verlet list of candidate pairs.

    Parameters
    ----------
    radius : (N,) bounding radii in m.
    fixed : (N,) bool; pairs of two fixed bodies are never candidates (no force moves them).
    walls : list of (m, 2) world-frame wall polygons.
    skin : float
        Extra distance in m; default 10 % of the mean bounding radius.
    method : {"kdtree", "brute", "all"}
        ``"kdtree"``: O(N) query with scipy's cKDTree. ``"brute"``: O(N²) distance test (a check
        for the others). ``"all"``: every pair, no search at all (what two bodies need).
    moving : (W,) bool or None
        The kinematic walls (`dempoly.walls`). Their current vertices are passed to `candidates`; the
        list is rebuilt when one of their vertices has moved more than skin/2 since the last build
        too, and a body is their candidate within R + skin (both sides may use up half the skin).
    """

    def __init__(
        self,
        radius: NDArray,
        fixed: NDArray,
        walls: list[NDArray],
        skin: float | None = None,
        method: str = "kdtree",
        moving: NDArray | None = None,
    ) -> None:
        self.radius = np.asarray(radius, dtype=float)
        self.fixed = np.asarray(fixed, dtype=bool)
        self.walls = walls
        self.skin = 0.1 * float(np.mean(self.radius)) if skin is None else float(skin)
        self.method = method
        self.moving = np.zeros(len(walls), dtype=bool) if moving is None else np.asarray(moving, dtype=bool)
        self.wall_reference: NDArray | None = None  # the walls' vertices at the last build, when some move
        self._padded_walls = pad_polygons([np.asarray(w, dtype=float) for w in walls])[0]
        self.builds = 0
        self._reference: NDArray | None = None
        self._candidates: Candidates | None = None

    def add_body(self, radius: float, fixed: bool, skin: float | None = None) -> None:
        """Take one more body (bounding ``radius`` in m), in place; the list is rebuilt at the next call.

        ``skin``: as in the constructor (None: 10 % of the new mean bounding radius, as a list made for
        all the bodies would have it). The skin changes which pairs are candidates, never a result.
        """
        self.radius = np.append(self.radius, float(radius))
        self.fixed = np.append(self.fixed, bool(fixed))
        self.skin = 0.1 * float(np.mean(self.radius)) if skin is None else float(skin)
        self._candidates = None
        self.invalidate()

    @property
    def built(self) -> Candidates | None:
        """The candidates of the last build (None: none yet, or a rebuild is due after `add_body`)."""
        return self._candidates

    @property
    def reference(self) -> NDArray | None:
        """The positions (N, 2) in m at the last build (None: none yet)."""
        return self._reference

    def invalidate(self) -> None:
        """Force a rebuild at the next call (after bodies were added or moved by hand)."""
        self._reference = None

    def candidates(self, positions: NDArray, walls: NDArray | None = None) -> Candidates:
        """Candidate pairs for bodies at ``positions`` (N, 2), rebuilt when the skin is used up.

        ``walls`` (W, m, 2): the walls' vertices now (m), needed when some move (``moving``).
        """
        if self.method == "all":
            if self._candidates is None or self._reference is None:
                self._build_all(len(positions))
                self._reference = positions.copy()
            return self._candidates
        moving = walls is not None and bool(self.moving.any())
        if self._reference is not None and (not moving or self.wall_reference is not None):
            r = self._reference
            far = np.max(
                squared_displacement(positions[:, 0], positions[:, 1], r[:, 0], r[:, 1]), initial=0.0
            )
            if moving:
                now, then = walls[self.moving], self.wall_reference[self.moving]
                shift = squared_displacement(now[..., 0], now[..., 1], then[..., 0], then[..., 1])
                far = max(far, np.max(shift, initial=0.0))
            if far <= (0.5 * self.skin) ** 2:
                return self._candidates
        self._build(positions, walls if moving else None)
        return self._candidates

    def _build_all(self, n: int) -> None:
        i, j = np.triu_indices(n, k=1)
        keep = ~(self.fixed[i] & self.fixed[j])
        wi, w = np.meshgrid(np.arange(n), np.arange(len(self.walls)), indexing="ij")
        wkeep = ~self.fixed[wi.ravel()]
        self._candidates = Candidates(
            i[keep].astype(np.int64),
            j[keep].astype(np.int64),
            wi.ravel()[wkeep].astype(np.int64),
            w.ravel()[wkeep].astype(np.int64),
        )

    def _build(self, positions: NDArray, walls: NDArray | None = None) -> None:
        self.builds += 1
        n = len(positions)
        reach = self.radius + 0.5 * self.skin
        if self.method == "brute" or n < 2:
            i, j = np.triu_indices(n, k=1)
        else:
            tree = cKDTree(positions)
            pairs = tree.query_pairs(2.0 * float(reach.max()), output_type="ndarray")
            i, j = pairs[:, 0], pairs[:, 1]
        d = positions[j] - positions[i]
        near = np.hypot(d[:, 0], d[:, 1]) < reach[i] + reach[j]
        near &= ~(self.fixed[i] & self.fixed[j])
        i, j = i[near], j[near]
        order = np.lexsort((j, i))
        movable = np.flatnonzero(~self.fixed)
        polygons = self._padded_walls
        wall_reach = np.broadcast_to(reach[movable, None], (movable.size, len(polygons)))
        if walls is not None:
            # kinematic walls where they are now, and within R + skin: both sides may use half the skin
            polygons = np.where(self.moving[:, None, None], walls, polygons)
            wall_reach = wall_reach + np.where(self.moving, 0.5 * self.skin, 0.0)
        near_wall = point_polygons_distance(positions[movable], polygons) < wall_reach
        row, wall = np.nonzero(near_wall)
        wall_i = movable[row]
        worder = np.lexsort((wall, wall_i))
        self._candidates = Candidates(
            i[order].astype(np.int64),
            j[order].astype(np.int64),
            wall_i[worder].astype(np.int64),
            wall[worder].astype(np.int64),
        )
        self._reference = positions.copy()
        if walls is not None:
            self.wall_reference = np.array(walls, dtype=float)
