"""Overlap geometry of two convex polygons: area, force point, normal (Matuttis & Luding §2, Fig. 1).

For two overlapping convex polygons P (body i) and Q (body j) the paper takes the overlap polygon
O = P ∩ Q, its area A (the elastic force is proportional to it), its centroid S_ij (the force point) and
the normal to the line joining the points where the outlines cross. docs/design.md §3 fixes the normal for
every configuration: the chord c is the sum of the pieces of P's counter-clockwise outline that lie inside
Q (X_b − X_a for two crossings) and n = (c_y, −c_x)/|c|, pointing from P into Q. When c vanishes (one
polygon contains the other) n points from the centroid of P to that of Q; when that is undefined too
(concentric polygons) n is NaN and the engine decides what to do (geometry never raises for it).

Two implementations with the same results, to the last bit:

- :func:`overlap` — one pair: the single source of the per-pair geometry, `dempoly.pair_overlap` (P's
  facing edges clipped Cyrus–Beck against Q's half-planes, joined by the chains of Q's outline into one
  contour that uses each crossing once, Green's-theorem sums), run as Python, plus the readable extras
  (the crossing points and the overlap polygon). The compiled engine compiles the
  same `dempoly.pair_overlap` functions.
- :func:`overlap_batch` — many pairs at once with numpy, its vectorized twin: the same arithmetic in the
  same order on (edges, pairs) arrays.

Both work in coordinates relative to P's first vertex, so that precision depends on the size of the
polygons, not on their distance from the world origin. Vertices are in m, areas in m².
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dempoly import pair_overlap as pair_overlap_module
from dempoly.errors import InvalidPolygonError
from dempoly.geometry import as_coordinates
from dempoly.pair_overlap import CHORD_RTOL, CONCENTRIC_RTOL, SNAP_ULPS, pair_overlap

__all__ = ["CHORD_RTOL", "CONCENTRIC_RTOL", "Overlap", "OverlapBatch", "overlap", "overlap_batch"]

# Intersection points closer than this (relative to the pair's size) are one point.
_POINT_RTOL = 1e-12
# The clamp of dempoly.pair_overlap.clip_edge for denominators, and the machine epsilon of the snap.
_TINY = float(np.finfo(float).tiny)
_EPS = float(np.finfo(float).eps)
# `overlap`'s convexity check: a turn (cross product of two edges) below −this·size² is concave.
_TURN_RTOL = 1e-12
# Pairs per block in overlap_batch: the (m, S, block) work arrays stay in the L2 cache.
_BLOCK = 4096


@dataclass(frozen=True, eq=False)
class Overlap:
    """Overlap of two convex polygons P and Q (docs/design.md §3; Matuttis & Luding §2, Fig. 1).

    Attributes
    ----------
    area : float
        Area A of O = P ∩ Q in m² (> 0).
    centroid : ndarray, shape (2,)
        Force point S_ij, the centroid of O, in m (world frame).
    normal : ndarray, shape (2,)
        Unit normal from P into Q; ``[nan, nan]`` when undefined (concentric polygons).
    points : ndarray, shape (k, 2)
        Points in m where P's outline enters or leaves Q, in order along P's outline starting with an
        entry: generically k = 2, X_a then X_b; k = 0 when one polygon contains the other.
    polygon : ndarray, shape (m, 2)
        Vertices of O in m, counter-clockwise.
    chord : ndarray, shape (2,)
        Chord c in m: the sum of the pieces of P's outline inside Q (X_b − X_a for two crossings).
    """

    area: float
    centroid: NDArray[np.float64]
    normal: NDArray[np.float64]
    points: NDArray[np.float64]
    polygon: NDArray[np.float64]
    chord: NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class OverlapBatch:
    """Overlaps of K polygon pairs (see :func:`overlap_batch`).

    Attributes
    ----------
    area : ndarray, shape (K,)
        Overlap area in m²; 0 where the pair does not overlap.
    centroid : ndarray, shape (K, 2)
        Force point S_ij in m (world frame); 0 where ``hit`` is False.
    normal : ndarray, shape (K, 2)
        Unit normal from P into Q; NaN where undefined (concentric); 0 where ``hit`` is False.
    chord : ndarray, shape (K, 2)
        Chord c in m; 0 where ``hit`` is False.
    hit : ndarray of bool, shape (K,)
        ``area > 0``.
    """

    area: NDArray[np.float64]
    centroid: NDArray[np.float64]
    normal: NDArray[np.float64]
    chord: NDArray[np.float64]
    hit: NDArray[np.bool_]


# ---------------------------------------------------------------------------------------------------------
# Reference implementation, one pair
# ---------------------------------------------------------------------------------------------------------


def _as_polygon(vertices: ArrayLike, name: str) -> NDArray[np.float64]:
    """``vertices`` checked as the public input of `overlap`: finite, convex, counter-clockwise.

    Convexity allows what rounding makes of a convex polygon (a turn below `_TURN_RTOL`·size² plus a few
    ulps of its coordinates, so near-degenerate polygons — collinear or repeated vertices, a polygon
    shrunk to a point — pass, as the clipping handles them); a concave vertex (a dart), a clockwise
    outline or one that winds around twice (a pentagram) is refused. A clockwise polygon is refused rather
    than turned: the normal's direction (from P into Q) is defined by P's counter-clockwise outline, and
    a caller who mixes orientations has a bug to hear about. The engines call the unchecked kernel
    (`dempoly.pair_overlap`, `overlap_batch`) on polygons `Scene` validated once.
    """
    v = as_coordinates(name, vertices, InvalidPolygonError)
    if v.ndim != 2 or v.shape[1] != 2 or len(v) < 3:
        raise InvalidPolygonError(f"{name}: must be an (n, 2) array of at least 3 vertices, got {v.shape}")
    bad = np.flatnonzero(~np.isfinite(v).all(axis=1))
    if bad.size:
        raise InvalidPolygonError(f"{name}: vertex {bad[0]} is not finite: {v[bad[0]].tolist()}")
    rel = v - v[0]
    size = float(np.max(np.ptp(rel, axis=0)))
    edges = np.roll(rel, -1, axis=0) - rel
    prev = np.roll(edges, 1, axis=0)
    turn = prev[:, 0] * edges[:, 1] - prev[:, 1] * edges[:, 0]
    tol = _TURN_RTOL * size**2 + 8.0 * size * float(np.spacing(np.max(np.abs(v))))
    area = 0.5 * float(np.sum(rel[:, 0] * np.roll(rel[:, 1], -1) - np.roll(rel[:, 0], -1) * rel[:, 1]))
    if np.all(turn <= tol) and np.any(turn < -tol):
        raise InvalidPolygonError(
            f"{name}: the vertices run clockwise (area {area:.3g} m²): list them counter-clockwise "
            "(dempoly.geometry.validate_polygon returns them so)"
        )
    concave = np.flatnonzero(turn < -tol)
    if concave.size:
        k = int(concave[0])
        raise InvalidPolygonError(
            f"{name}: the polygon is not convex at vertex {k} ({v[k].tolist()}): overlap takes convex "
            "polygons only"
        )
    real = np.hypot(edges[:, 0], edges[:, 1]) > 0
    heading = np.arctan2(edges[real, 1], edges[real, 0])
    # each turn wrapped into [−π, π): a collinear vertex whose rounding turns it by −ε is a turn of −ε,
    # not of 2π − ε; a convex outline then turns by 2π in all, a pentagram by 4π
    turns = np.mod(np.diff(np.append(heading, heading[:1])) + np.pi, 2.0 * np.pi) - np.pi
    if np.sum(turns) > 3.0 * np.pi:
        raise InvalidPolygonError(f"{name}: the outline winds around more than once (self-intersecting)")
    return v


def _unique_points(points: list[tuple[float, float]], tol: float) -> list[tuple[float, float]]:
    """``points`` without repeats, in order: one crossing can end two pieces (at a vertex)."""
    kept: list[tuple[float, float]] = []
    for x, y in points:
        if all(abs(x - u) > tol or abs(y - v) > tol for u, v in kept):
            kept.append((x, y))
    return kept


def overlap(P: ArrayLike, Q: ArrayLike) -> Overlap | None:
    """Overlap of two convex polygons (reference implementation; Matuttis & Luding §2, Fig. 1).

    Parameters
    ----------
    P, Q : array_like, shapes (n, 2) and (m, 2)
        World-frame vertices in m of two convex polygons, counter-clockwise (as returned by
        :func:`dempoly.geometry.validate_polygon`).

    Returns
    -------
    Overlap or None
        None when the polygons are disjoint or only touch (area 0 is no contact, docs/design.md §3).

    Raises
    ------
    InvalidPolygonError
        If P or Q is not an (n, 2) array of finite vertices of a convex, non-degenerate polygon listed
        counter-clockwise (a dart, a NaN vertex, a clockwise square): the message names P or Q and the
        vertex. `overlap_batch` and the engines skip these checks (their polygons come from `Scene`).

    Notes
    -----
    1. The outline of O = P ∩ Q consists of the pieces of P's edges inside Q and, between them, the
       chains of Q's outline that join one piece's end to the next piece's start. P's edges are clipped
       to Q on their own (Cyrus–Beck, `pair_overlap.clip_edge`), and only where the polygons face each
       other: the edges of P whose bounding boxes meet Q's box, against the half-planes of Q's such edges
       (`pair_overlap.facing_edges` says why that is exact). A crossing of the outlines is computed once,
       as the end of P's piece, and Q's chain starts or ends at that very point
       (`pair_overlap.chain_sums`), so the contour is closed however shallow the crossing.
    2. Green's theorem gives A = ½ ∮ x × dx and A·S = ⅓ ∮ x (x × dx): a straight piece p→q adds ½ p×q
       to A and (p+q)(p×q)/6 to A·S, so the pieces need not be joined into a polygon first.
    3. The chord c (docs/design.md §3) is the sum of the pieces of P's edges; n = (c_y, −c_x)/|c| points out
       of P, into Q. For two crossings c = X_b − X_a, the paper's line through the intersection points.
    4. |c| <= ``CHORD_RTOL`` · perimeter(P) (one polygon contains the other): n is the direction from P's
       centroid to Q's; if that is shorter than ``CONCENTRIC_RTOL`` · size(P), n = [nan, nan].

    `overlap_batch` does the same arithmetic on arrays, in the same order, so that the reference and
    numpy engines agree to the last bit: the force point of a sliver-thin overlap (every contact starts
    as one) is ill-conditioned, and two algorithms that round differently would make the trajectories
    part. The independent check is shapely (GEOS) in the tests.
    """
    P = _as_polygon(P, "P")
    Q = _as_polygon(Q, "Q")
    w, code, out, pieces = pair_overlap_module.work_arrays(max(len(P), len(Q)))
    if not pair_overlap(P[None], 0, len(P), Q[None], 0, len(Q), w, code, out, pieces):
        return None
    area, sx, sy, nx, ny, cx, cy = (float(v) for v in out[:7])

    # The readable extras: crossing points and the overlap polygon, from the pieces of O's outline that
    # the geometry summed (ends explicit, in coordinates relative to P's first vertex).
    origin = P[0]
    p, q = P - origin, Q - origin
    ends, corners = [], []
    p_pieces = pieces[0, : int(out[7])]
    for _, px, py, qx, qy, l_in, l_out in p_pieces.tolist():
        # An end on one of Q's lines (not at P's vertex) is where P's outline enters or leaves Q.
        if l_in >= 0:
            ends.append((px, py))
        if l_out >= 0:
            ends.append((qx, qy))
        corners += [(px, py), (qx, qy)]
    for _, px, py, qx, qy, _, _ in pieces[1, : int(out[8])].tolist():
        corners += [(px, py), (qx, qy)]

    tol = _POINT_RTOL * max(*np.ptp(p, axis=0), *np.ptp(q, axis=0))
    # Listed along P's outline from an entry they come as X_a, X_b (, X_a', X_b', ...): c = X_b − X_a.
    if len(p_pieces) and p_pieces[0, 5] < 0 and len(ends) > 1:
        ends = ends[1:] + ends[:1]
    corners = _unique_points(corners, tol)
    lx, ly = sx - origin[0], sy - origin[1]
    corners.sort(key=lambda v: math.atan2(v[1] - ly, v[0] - lx))
    return Overlap(
        area=area,
        centroid=np.array([sx, sy]),
        normal=np.array([nx, ny]),
        points=np.array(_unique_points(ends, tol), dtype=float).reshape(-1, 2) + origin,
        polygon=np.array(corners, dtype=float).reshape(-1, 2) + origin,
        chord=np.array([cx, cy]),
    )


# ---------------------------------------------------------------------------------------------------------
# Batched implementation, K pairs
# ---------------------------------------------------------------------------------------------------------


def _check_padded(V: ArrayLike, counts: ArrayLike, name: str) -> tuple[NDArray, NDArray]:
    V = np.asarray(V, dtype=float)
    counts = np.asarray(counts)
    if V.ndim != 3 or V.shape[2] != 2:
        raise InvalidPolygonError(f"{name} must be a (K, n_max, 2) array of vertices in m, got {V.shape}")
    if counts.shape != V.shape[:1] or not np.issubdtype(counts.dtype, np.integer):
        raise InvalidPolygonError(
            f"n{name} must be K = {len(V)} integer vertex counts, "
            f"got shape {counts.shape} of dtype {counts.dtype}"
        )
    if counts.size and (counts.min() < 3 or counts.max() > V.shape[1]):
        raise InvalidPolygonError(
            f"n{name} must lie in [3, {V.shape[1]}], got {counts.min()}..{counts.max()}"
        )
    if counts.size and counts.min() < V.shape[1]:
        # Re-pad from the counts rather than trust the caller: a row past the count becomes a copy of the
        # last real vertex, so that the padded edges have exactly zero length.
        last = np.minimum(np.arange(V.shape[1]), counts[:, None] - 1)
        V = np.take_along_axis(V, last[:, :, None], axis=1)
    return V, counts


def _closed(X: NDArray, rows: NDArray | slice, origin: NDArray) -> NDArray:
    """Columns ``rows`` of X (n, K) less ``origin``, closed: shape (n + 1, columns), first row repeated."""
    part = X[:, rows]
    x = np.empty((X.shape[0] + 1, part.shape[1]))
    np.subtract(part, origin, out=x[:-1])
    x[-1] = x[0]
    return x


def _padded_edges(counts: NDArray, n: int) -> NDArray:
    """(n, K) mask of the zero-length edges that padding creates (the closing edge n − 1 is always real)."""
    k = np.arange(n)[:, None]
    return (k >= counts - 1) & (k < n - 1)


@dataclass(frozen=True)
class _Edges:
    """Edges a→a+e of (n + 1, K) closed vertex lists: start points a and edge vectors e, all (n, K)."""

    ax: NDArray
    ay: NDArray
    ex: NDArray
    ey: NDArray

    @classmethod
    def of(cls, x: NDArray, y: NDArray) -> _Edges:
        return cls(x[:-1], y[:-1], x[1:] - x[:-1], y[1:] - y[:-1])

    def as_half_planes(self, padded: NDArray) -> _Edges:
        """The same edges as half-planes, cross(e, v − a) >= 0 inside.

        A padded zero-length edge would give distance 0 everywhere, which looks like a collinear tie, so it
        is replaced by edge 0: a repeated half-plane changes nothing.
        """
        if not padded.any():
            return self
        return _Edges(*(np.where(padded, h[0], h) for h in (self.ax, self.ay, self.ex, self.ey)))


@dataclass(frozen=True)
class _Window:
    """The facing edges of one polygon of each of K pairs (see `_facing_window`).

    Attributes
    ----------
    vertex : (W, K) int
        Flat indices into the closed (n + 1, K) vertex lists of the window's vertices; window edge s runs
        from vertex s to s + 1.
    edge : (W − 1, K) int
        Edge numbers of the window edges.
    kept : (W − 1, K) bool
        The window edges whose boxes meet the other polygon's box (the others must come out empty).
    order : (W − 1, K) int
        Flat indices of the window edges in increasing edge number, the order in which
        `pair_overlap.piece_sums` adds them (a window that wraps past edge n − 1 holds edges n − 1 …
        before 0 …).
    witness : (K,) bool
        Some vertex of this polygon lies in the other polygon's box.
    """

    vertex: NDArray
    edge: NDArray
    kept: NDArray
    order: NDArray
    witness: NDArray


def _facing_window(x: NDArray, y: NDArray, real: NDArray, other_x: NDArray, other_y: NDArray) -> _Window:
    """The run of edges of each pair's polygon whose bounding boxes meet the other polygon's box.

    ``x, y`` (n + 1, K): closed vertex lists; ``real`` (n, K): edges that are not padding; ``other_x,
    other_y``: the other polygons' closed vertex lists. The edges kept are those of the reference
    `pair_overlap.facing_edges`, so that both clip the same edges against the same half-planes; in a
    shallow contact they are two to four neighbouring edges of twelve. Each pair gets a window of W
    consecutive vertices (cyclically, starting at the first kept edge after a skipped one) that spans its
    kept edges, W being the largest span in the batch plus one.
    """
    n, pairs = x.shape[0] - 1, x.shape[1]
    # Cohen–Sutherland outcodes against the other box: an edge misses the box exactly when both of its
    # ends lie beyond the same side, i.e. max(a_x, b_x) < x0 or min(a_x, b_x) > x1 or the same in y.
    code = (x < other_x.min(axis=0)).view(np.uint8)
    code |= (x > other_x.max(axis=0)).view(np.uint8) << 1
    code |= (y < other_y.min(axis=0)).view(np.uint8) << 2
    code |= (y > other_y.max(axis=0)).view(np.uint8) << 3
    witness = (code == 0).any(axis=0)
    keep = (code[:-1] & code[1:]) == 0
    keep &= real
    # The first kept edge whose predecessor is skipped; 0 when every edge (or none) is kept.
    first = np.empty_like(keep)
    np.greater(keep[1:], keep[:-1], out=first[1:])
    np.greater(keep[0], keep[-1], out=first[0])
    start = np.argmax(first.T.copy(), axis=1)
    # Each kept edge's place in its pair's window; the widest window sets W (small integers: int16).
    offset = np.arange(n, dtype=np.int16)[:, None] - start.astype(np.int16)
    offset[offset < 0] += n
    offset[~keep] = -1
    span = int(offset.max(initial=-1)) + 1
    step = np.arange(span + 1)[:, None]
    col = np.arange(pairs)
    vertex = start + step
    vertex[vertex > n] -= n  # vertex n is vertex 0 again (closed lists)
    edge = vertex[:-1].copy()
    edge[edge == n] = 0
    kept = keep.ravel().take(edge * pairs + col)
    # Window slots from n − start on hold edges 0, 1, …: rotate them to the front.
    order = step[:-1] + np.minimum(n - start, span)
    order[order >= span] -= span
    return _Window(vertex * pairs + col, edge, kept, order * pairs + col, witness)


def _facing_planes(
    planes: _Edges, real: NDArray, window: _Window, witness: NDArray
) -> tuple[_Edges, NDArray, NDArray]:
    """The half-planes to clip against: the other polygon's facing edges where ``witness``, else all.

    ``planes`` (m, K): every half-plane of the other polygons; ``real`` (m, K): the edges that are not
    padding; ``window``: their facing edges; ``witness`` (K,): a vertex of the other polygon lies in the
    clipped polygon's box (see `pair_overlap.facing_edges` for why the facing half-planes then
    suffice). Returns the chosen half-planes, (S, K), which of them count (the rest are slots to ignore)
    and their edge numbers. The slots run in increasing edge number, as the reference lists them, so
    that of equal bounds the same plane binds in both (`pair_overlap.clip_edge`).
    """
    facing = window.edge.ravel().take(window.order)
    kept = window.kept.ravel().take(window.order)
    if witness.all():
        index, valid = facing, kept
    else:
        m = planes.ax.shape[0]
        rows = max(m, window.edge.shape[0])
        index = np.broadcast_to(np.arange(rows)[:, None] % m, (rows, witness.size)).copy()
        valid = np.broadcast_to(np.arange(rows)[:, None] < m, index.shape) & np.pad(
            real, ((0, rows - m), (0, 0))
        )
        w = window.edge.shape[0]
        index[:w, witness] = facing[:, witness]
        valid[:, witness] = False
        valid[:w, witness] = kept[:, witness]
    flat = index * witness.size + np.arange(witness.size)
    chosen = _Edges(*(h.ravel().take(flat) for h in (planes.ax, planes.ay, planes.ex, planes.ey)))
    return chosen, valid, index


@dataclass(frozen=True)
class _Pieces:
    """The pieces p→q of P's window edges inside Q, all (S, K), in increasing edge number.

    ``edge``: the edge numbers (the reference's: a padded polygon's closing edge is n − 1); ``l_in``,
    ``l_out``: Q's edge whose line the piece starts (ends) on, −1 at P's own vertex (`pair_overlap.
    clip_edge`); ``exists``: the piece is not empty.
    """

    edge: NDArray
    px: NDArray
    py: NDArray
    qx: NDArray
    qy: NDArray
    l_in: NDArray
    l_out: NDArray
    exists: NDArray

    def reordered(self, order: NDArray) -> _Pieces:
        """The pieces with their rows taken in ``order`` (flat indices, (S, K)), column by column."""
        return _Pieces(*(v.ravel().take(order) for v in vars(self).values()))


class _Scratch(threading.local):
    """Work buffers of overlap_batch, kept between calls (one set per thread).

    Fresh (m, W, block) temporaries in every block cost more (page faults on new memory) than the
    arithmetic done on them, so the hot loop writes into views of these with ``out=``.
    """

    def __init__(self) -> None:
        self.size = 0

    def take(self, planes: int, vertices: int, pairs: int) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        full, short = planes * vertices * pairs, planes * (vertices - 1) * pairs
        if full > self.size:
            self.size = full
            self.dist, self.work, self.ahead = np.empty(full), np.empty(full), np.empty(full)
            self.on_line = np.empty(full, dtype=bool)
        return (
            self.dist[:full].reshape(planes, vertices, pairs),
            self.work[:full].reshape(planes, vertices, pairs),
            self.ahead[:short].reshape(planes, vertices - 1, pairs),
            self.on_line[:full].reshape(planes, vertices, pairs),
        )


_SCRATCH = _Scratch()


def _reference_edges(edge: NDArray, counts: NDArray, n: int) -> NDArray:
    """Edge numbers of the closed (n + 1, K) lists as the reference numbers them: the closing edge of a
    padded polygon is n − 1 there and counts − 1 in `pair_overlap`."""
    return np.where(edge == n - 1, counts - 1, edge)


def _clip_edges(
    x: NDArray,
    y: NDArray,
    window: _Window,
    planes: tuple[_Edges, NDArray, NDArray],
    snap: NDArray,
    counts: NDArray,
    other_counts: NDArray,
    other_width: int,
) -> _Pieces:
    """Cyrus–Beck clip of a window of edges of P in each pair against Q's half-planes.

    ``x, y`` (n + 1, K): closed vertex lists of P; ``window``: the edges to clip (see `_facing_window`);
    ``planes``: Q's half-planes to clip against, (S, K), which of them count and their edge numbers
    (`_facing_planes`); ``counts``, ``other_counts``: the vertex counts of P and Q; ``other_width``: Q's
    padded vertex count. The arithmetic is that
    of `pair_overlap.clip_edge` and `pair_overlap.piece_sums`, term by term, on (S, W, K) arrays; a
    half-plane that does not count gets distance 1 from every vertex, which bounds nothing. Returns the
    pieces in increasing edge number.

    Distances within rounding of 0 are snapped to 0 (``snap`` (K,) in m, see SNAP_ULPS). An edge collinear
    with a clipping edge (distance 0 at both ends) is inside only if the two edges point the same way, so
    that polygons touching face to face give area 0.
    """
    planes, valid, index = planes
    vx, vy = x.ravel().take(window.vertex), y.ravel().take(window.vertex)
    ax, ay, bx, by = vx[:-1], vy[:-1], vx[1:], vy[1:]
    if planes.ax.shape[0] == 0 or ax.shape[0] == 0:  # no facing edge in the whole block: no piece
        none = np.full(ax.shape, -1)
        edge = _reference_edges(window.edge, counts, x.shape[0] - 1)
        return _Pieces(edge, ax, ay, bx, by, none, none, np.zeros(ax.shape, bool)).reordered(window.order)
    ex, ey = bx - ax, by - ay
    dist, work, ahead, on_line = _SCRATCH.take(planes.ax.shape[0], *window.vertex.shape)
    # dist[j, w, k] = cross(f_j, v_w − c_j): signed distance (times |f_j|) of window vertex w from
    # half-plane j in pair k, in the same form and order as in clip_edge, so that a vertex shared with the
    # other polygon gives exactly 0 (cross(e, e) = 0) and coincident edges are recognised as ties.
    np.subtract(vy, planes.ay[:, None], out=dist)
    np.multiply(dist, planes.ex[:, None], out=dist)
    np.subtract(vx, planes.ax[:, None], out=work)
    np.multiply(work, planes.ey[:, None], out=work)
    np.subtract(dist, work, out=dist)
    # within rounding of the line: on it (SNAP_ULPS; the same test as in pair_overlap.line_distances)
    threshold = (snap * snap)[None, :] * (planes.ex * planes.ex + planes.ey * planes.ey)
    np.multiply(dist, dist, out=work)
    dist[work <= threshold[:, None, :]] = 0.0
    if not valid.all():
        np.copyto(dist, 1.0, where=~valid[:, None, :])
    da, db = dist[:, :-1], dist[:, 1:]
    np.subtract(da, db, out=ahead)
    # Along the edge d(t) = da + t (db − da) >= 0. A plane the edge enters (ahead < 0) demands
    # t >= da / (da − db); one it leaves demands, seen from the far end, 1 − t >= db / (db − da). Clamping
    # each denominator to one sign makes a plane count only in its own bound without masks: for the other
    # bound the quotient is hugely negative (that end is inside: no constraint), hugely positive (both ends
    # outside: empty) or −0 (the end is on the line; the other bound, or the tie below, decides). The
    # first plane of equal bounds binds (argmax, argmin), as in clip_edge.
    quotient = work[:, :-1]
    pairs = np.arange(x.shape[1])
    with np.errstate(divide="ignore", over="ignore"):
        np.minimum(ahead, -_TINY, out=quotient)
        np.divide(da, quotient, out=quotient)
        binding_in = quotient.argmax(axis=0)
        t_in = np.take_along_axis(quotient, binding_in[None], axis=0)[0]
        np.maximum(ahead, _TINY, out=ahead)
        np.divide(db, ahead, out=ahead)
        binding_out = ahead.argmin(axis=0)
        s_out = np.take_along_axis(ahead, binding_out[None], axis=0)[0]
    m, w = other_counts, other_width
    l_in = np.where(t_in > 0.0, _reference_edges(index[binding_in, pairs], m, w), -1)
    l_out = np.where(s_out < 0.0, _reference_edges(index[binding_out, pairs], m, w), -1)
    np.clip(t_in, 0.0, 1.0, out=t_in)
    t_out = np.clip(s_out, -1.0, 0.0, out=s_out)
    t_out += 1.0
    exists = (t_out > t_in) & window.kept

    np.equal(dist, 0.0, out=on_line)
    if on_line.any():
        j, s, k = np.nonzero(on_line[:, :-1] & on_line[:, 1:])
        same_way = ex[s, k] * planes.ex[j, k] + ey[s, k] * planes.ey[j, k] > 0
        exists[s[~same_way], k[~same_way]] = False
    # The ends: P's vertex itself where no plane binds, else the crossing a + t e, computed once.
    px = np.where(l_in < 0, ax, ax + t_in * ex)
    py = np.where(l_in < 0, ay, ay + t_in * ey)
    qx = np.where(l_out < 0, bx, ax + t_out * ex)
    qy = np.where(l_out < 0, by, ay + t_out * ey)
    edge = _reference_edges(window.edge, counts, x.shape[0] - 1)
    return _Pieces(edge, px, py, qx, qy, l_in, l_out, exists).reordered(window.order)


def _vertex_planes(
    x: NDArray,
    y: NDArray,
    cols: NDArray,
    planes: tuple[_Edges, NDArray, NDArray],
    snap: NDArray,
    qx: NDArray,
    qy: NDArray,
    nQ: NDArray,
    leaving: bool,
) -> NDArray:
    """`pair_overlap.vertex_plane` for the points (x, y) (N,) of pairs ``cols`` (N,): Q's edge whose line
    each lies on. ``planes``: as for `_clip_edges`; ``qx, qy``: Q's closed vertex lists."""
    planes, valid, index = planes
    fx, fy = planes.ex[:, cols], planes.ey[:, cols]
    d = (y - planes.ay[:, cols]) * fx - (x - planes.ax[:, cols]) * fy
    f2 = fx * fx + fy * fy
    d = np.where(d * d <= (snap * snap)[cols] * f2, 0.0, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        near = np.where(valid[:, cols], d * d / f2, np.inf)
    best = near.argmin(axis=0)
    plane = _reference_edges(index[best, cols], nQ[cols], qx.shape[0] - 1)
    m = nQ[cols]
    other = np.where(plane + 1 < m, plane + 1, 0) if leaving else np.where(plane > 0, plane - 1, m - 1)
    other1 = np.where(other + 1 < m, other + 1, 0)
    K = qx.shape[1]
    cx, cy = qx.ravel().take(other * K + cols), qy.ravel().take(other * K + cols)
    gx = qx.ravel().take(other1 * K + cols) - cx
    gy = qy.ravel().take(other1 * K + cols) - cy
    e = (y - cy) * gx - (x - cx) * gy
    tied = (near[best, np.arange(cols.size)] == 0.0) & (e * e <= (snap * snap)[cols] * (gx * gx + gy * gy))
    return np.where(tied, other, plane)


def _chain_sums(
    c: _Pieces,
    nP: NDArray,
    nQ: NDArray,
    qx: NDArray,
    qy: NDArray,
    planes: tuple[_Edges, NDArray, NDArray],
    snap: NDArray,
) -> NDArray:
    """Q's side of the contour, `pair_overlap.chain_sums` on arrays: Σ p×q, Σ (p_x + q_x)(p×q) and
    Σ (p_y + q_y)(p×q) over the chains of Q's outline between P's pieces ``c``, (3, K), in the
    reference's order (pieces in order, each chain from its start)."""
    rows, K = c.exists.shape
    col = np.arange(K)
    sums = np.zeros((3, K))
    if rows == 0:
        return sums
    # The next piece of each (cyclically): its index, from the last row back.
    running = np.argmax(c.exists, axis=0)
    following = np.empty((rows, K), dtype=np.int64)
    for i in range(rows - 1, -1, -1):
        following[i] = running
        running = np.where(c.exists[i], i, running)
    nxt = following * K + col
    k_next = c.edge.ravel().take(nxt)
    l_in = c.l_in.ravel().take(nxt)
    joined = (c.l_out < 0) & (l_in < 0) & (k_next == np.where(c.edge + 1 < nP, c.edge + 1, 0))
    chain = c.exists & ~joined
    if not chain.any():
        return sums
    ex, ey = c.qx, c.qy
    nx, ny = c.px.ravel().take(nxt), c.py.ravel().take(nxt)
    L, Ln = c.l_out.copy(), l_in.copy()
    for plane, px, py, leaving in ((L, ex, ey, True), (Ln, nx, ny, False)):
        i, k = np.nonzero(chain & (plane < 0))
        if i.size:
            plane[i, k] = _vertex_planes(px[i, k], py[i, k], k, planes, snap, qx, qy, nQ, leaving)
    steps = np.where(L == Ln, 1, np.where(Ln < L, Ln - L + nQ, Ln - L) + 1)
    qxf, qyf = qx.ravel(), qy.ravel()
    for i in range(rows):
        active = chain[i]
        if not active.any():
            continue
        for s in range(int(steps[i][active].max())):
            on = active & (s < steps[i])
            e = L[i] + s
            e = np.where(e >= nQ, e - nQ, e)
            e1 = np.where(e + 1 < nQ, e + 1, 0)
            first, last = s == 0, s == steps[i] - 1
            px = ex[i] if first else qxf.take(e * K + col)
            py = ey[i] if first else qyf.take(e * K + col)
            sx = np.where(last, nx[i], qxf.take(e1 * K + col))
            sy = np.where(last, ny[i], qyf.take(e1 * K + col))
            cross = px * (sy - py) - py * (sx - px)
            sums[0] += np.where(on, cross, 0.0)
            sums[1] += np.where(on, (px + sx) * cross, 0.0)
            sums[2] += np.where(on, (py + sy) * cross, 0.0)
    return sums


def _contained_sums(
    px: NDArray, py: NDArray, qx: NDArray, qy: NDArray, nQ: NDArray, snap: NDArray
) -> NDArray:
    """`pair_overlap.contained_sums` for pairs with no piece of P inside Q and Q's box inside P's: Q's
    whole outline where every vertex of Q is inside P, (3, K). ``px, py, qx, qy``: closed vertex lists.
    Padded vertices and edges repeat real ones, which changes no verdict."""
    K = qx.shape[1]
    sums = np.zeros((3, K))
    p = _Edges.of(px, py)
    d = (qy[:-1, None] - p.ay[None]) * p.ex[None] - (qx[:-1, None] - p.ax[None]) * p.ey[None]
    threshold = (snap * snap)[None, None, :] * (p.ex * p.ex + p.ey * p.ey)[None]
    inside = ((d >= 0.0) | (d * d <= threshold)).all(axis=(0, 1))
    col = np.arange(K)
    for l in range(qx.shape[0] - 1):
        on = inside & (l < nQ)
        l1 = np.where(l + 1 < nQ, l + 1, 0)
        ax, ay = qx[l], qy[l]
        bx, by = qx.ravel().take(l1 * K + col), qy.ravel().take(l1 * K + col)
        cross = ax * (by - ay) - ay * (bx - ax)
        sums[0] += np.where(on, cross, 0.0)
        sums[1] += np.where(on, (ax + bx) * cross, 0.0)
        sums[2] += np.where(on, (ay + by) * cross, 0.0)
    return sums


def _green_sums(c: _Pieces) -> NDArray:
    """Σ p×q, Σ (p_x + q_x)(p×q), Σ (p_y + q_y)(p×q) and the chord Σ (q − p) (x and y) over P's pieces
    p→q, (5, K); p×q as p×(q − p) (`pair_overlap.piece_sums`). Then A = ½ Σ p×q and
    S = Σ (p+q)(p×q) / (3 Σ p×q). Summed over the edges in order, as the reference sums (an empty piece
    adds an exact zero).
    """
    dx, dy = c.qx - c.px, c.qy - c.py
    cross = c.px * dy - c.py * dx
    cross = np.where(c.exists, cross, 0.0)
    return np.stack(
        (
            _sum_rows(cross),
            _sum_rows(np.where(c.exists, (c.px + c.qx) * cross, 0.0)),
            _sum_rows(np.where(c.exists, (c.py + c.qy) * cross, 0.0)),
            _sum_rows(np.where(c.exists, dx, 0.0)),
            _sum_rows(np.where(c.exists, dy, 0.0)),
        )
    )


def _sum_rows(a: NDArray) -> NDArray:
    """Σ over axis 0, row after row, as `pair_overlap.piece_sums` adds.

    ``a.sum(axis=0)`` would do the same for two or more columns, but a single column is contiguous and
    numpy sums it pairwise, which rounds differently from the reference (validation clipping.batch).
    """
    out = np.zeros(a.shape[1:])
    for row in a:
        out += row
    return out


def overlap_batch(P: ArrayLike, nP: ArrayLike, Q: ArrayLike, nQ: ArrayLike) -> OverlapBatch:
    """Overlaps of K pairs of convex polygons at once (the vectorized twin of :func:`overlap`).

    Parameters
    ----------
    P, Q : array_like, shapes (K, n_max, 2) and (K, m_max, 2)
        World-frame vertices in m, counter-clockwise, padded: rows past a polygon's vertex count repeat
        its last real vertex (such rows are re-padded that way, whatever they hold).
    nP, nQ : array_like of int, shape (K,)
        Vertex counts (>= 3).

    Returns
    -------
    OverlapBatch
        Area (m²), force point (m), normal and chord (m) per pair; zeros where ``hit`` is False.

    Notes
    -----
    By Green's theorem A = ½ ∮ x × dx and A·S = ⅓ ∮ x (x × dx) over the boundary of O = P ∩ Q, which
    consists of the pieces of P's edges inside Q and the chains of Q's outline between them. A straight
    piece p→q adds ½ p×q to A and (p+q)(p×q)/6 to A·S, so no polygon needs clipping: P's pieces come
    from a Cyrus–Beck clip of each edge against Q's half-planes, done for all edges and pairs at once on
    (m, n, K) arrays, and Q's chains join their ends (`_chain_sums`). The chord sums the pieces of P's
    edges (docs/design.md §3), with the fallbacks of :func:`overlap`. Pairs whose bounding boxes do not
    overlap are skipped. Coordinates are relative to P's first vertex, as in :func:`overlap`, whose
    results these are to the last bit.
    """
    P, nP = _check_padded(P, nP, "P")
    Q, nQ = _check_padded(Q, nQ, "Q")
    if len(P) != len(Q):
        raise InvalidPolygonError(f"P and Q must hold the same number of pairs, got {len(P)} and {len(Q)}")
    K, n, m = len(P), P.shape[1], Q.shape[1]
    # (n, K) coordinate arrays: with the pairs along the last, contiguous axis, every reduction over vertices
    # or edges runs as fast elementwise operations.
    PX, PY = np.ascontiguousarray(P[:, :, 0].T), np.ascontiguousarray(P[:, :, 1].T)
    QX, QY = np.ascontiguousarray(Q[:, :, 0].T), np.ascontiguousarray(Q[:, :, 1].T)
    # Boxes that only touch mean polygons that touch at best, which is no contact.
    rows = np.flatnonzero(
        (PX.min(axis=0) < QX.max(axis=0))
        & (QX.min(axis=0) < PX.max(axis=0))
        & (PY.min(axis=0) < QY.max(axis=0))
        & (QY.min(axis=0) < PY.max(axis=0))
    )
    if rows.size == 0:  # nothing can overlap (or no pairs at all): skip the clipping machinery
        zeros = np.zeros((K, 2))
        return OverlapBatch(
            area=np.zeros(K), centroid=zeros, normal=zeros.copy(), chord=zeros.copy(), hit=np.zeros(K, bool)
        )

    sums = np.empty((5, len(rows)))
    block = max(min(_BLOCK, len(rows)), 1)
    for start in range(0, len(rows), block):
        b = slice(start, start + block)
        # When every box overlaps (the common case behind a neighbour list) the block is a plain slice.
        r = b if len(rows) == K else rows[b]
        ox, oy = PX[0, r], PY[0, r]
        px, py, qx, qy = _closed(PX, r, ox), _closed(PY, r, oy), _closed(QX, r, ox), _closed(QY, r, oy)
        p_padded, q_padded = _padded_edges(nP[r], n), _padded_edges(nQ[r], m)
        q_planes = _Edges.of(qx, qy).as_half_planes(q_padded)
        p_window = _facing_window(px, py, ~p_padded, qx, qy)
        q_window = _facing_window(qx, qy, ~q_padded, px, py)
        size = np.maximum.reduce([np.abs(v).max(axis=0) for v in (px, py, qx, qy)])
        snap = SNAP_ULPS * _EPS * (size + np.maximum(np.abs(ox), np.abs(oy)))
        planes = _facing_planes(q_planes, ~q_padded, q_window, q_window.witness)
        n_p, n_q = nP[r], nQ[r]
        cut = _clip_edges(px, py, p_window, planes, snap, n_p, n_q, m)
        sums[:, b] = _green_sums(cut)
        sums[:3, b] += _chain_sums(cut, n_p, n_q, qx, qy, planes, snap)
        # No piece of P inside Q: Q inside P, or apart (pair_overlap.contained_sums).
        alone = ~cut.exists.any(axis=0)
        alone &= (qx.min(axis=0) >= px.min(axis=0)) & (qx.max(axis=0) <= px.max(axis=0))
        alone &= (qy.min(axis=0) >= py.min(axis=0)) & (qy.max(axis=0) <= py.max(axis=0))
        if alone.any():
            k = np.flatnonzero(alone)
            sums[:3, b][:, k] += _contained_sums(px[:, k], py[:, k], qx[:, k], qy[:, k], n_q[k], snap[k])

    cross, mx, my, cx, cy = sums
    hit = cross > 0
    rows, cross, mx, my, cx, cy = (a[hit] for a in (rows, cross, mx, my, cx, cy))
    area, centroid, normal, chord = np.zeros(K), np.zeros((K, 2)), np.zeros((K, 2)), np.zeros((K, 2))
    area[rows] = 0.5 * cross
    centroid[rows, 0] = mx / (3.0 * cross) + PX[0, rows]
    centroid[rows, 1] = my / (3.0 * cross) + PY[0, rows]
    chord[rows, 0], chord[rows, 1] = cx, cy
    length = np.hypot(cx, cy)
    with np.errstate(divide="ignore", invalid="ignore"):
        normal[rows, 0], normal[rows, 1] = cy / length, -cx / length
    # One polygon contains the other when |c| <= CHORD_RTOL · perimeter (rare: only a very deep overlap).
    # Σ (|e_x| + |e_y|) bounds the perimeter from above, so only the few pairs it cannot clear need a closer
    # look; they get the reference's own decision and normal (the centroid direction, or NaN).
    p = (_closed(PX, rows, PX[0, rows]), _closed(PY, rows, PY[0, rows]))
    bound = (np.abs(np.diff(p[0], axis=0)) + np.abs(np.diff(p[1], axis=0))).sum(axis=0)
    for k in rows[length <= 2.0 * CHORD_RTOL * bound].tolist():
        normal[k] = overlap(P[k, : nP[k]], Q[k, : nQ[k]]).normal
    return OverlapBatch(area=area, centroid=centroid, normal=normal, chord=chord, hit=area > 0)
