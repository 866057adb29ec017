"""Overlap geometry of two convex polygons: area, force point, normal (Matuttis & Luding §2, Fig. 1).

For two overlapping convex polygons P (body i) and Q (body j) the paper takes the overlap polygon
O = P ∩ Q, its area A (the elastic force is proportional to it), its centroid S_ij (the force point) and
the normal to the line joining the points where the outlines cross. DESIGN.md §3 fixes the normal for
every configuration: the chord c is the sum of the pieces of P's counter-clockwise outline that lie inside
Q (X_b − X_a for two crossings) and n = (c_y, −c_x)/|c|, pointing from P into Q. When c vanishes (one
polygon contains the other) n points from the centroid of P to that of Q; when that is undefined too
(concentric polygons) n is NaN and the engine decides what to do (geometry never raises for it).

Two implementations with the same results (to ~1e-12 relative):

- :func:`overlap` — the readable reference for one pair: Sutherland–Hodgman clipping, the shoelace formula,
  Cyrus–Beck clipping of P's edges for the chord.
- :func:`overlap_batch` — many pairs at once with numpy, without variable-length clipping: by Green's
  theorem the boundary of O consists of the pieces of P's edges inside Q and the pieces of Q's edges inside
  P, and each piece adds to the area and centroid integrals on its own.

Both work in coordinates relative to P's first vertex, so that precision depends on the size of the
polygons, not on their distance from the world origin. Vertices are in m, areas in m².
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dempoly.errors import InvalidPolygonError
from dempoly.geometry import polygon_area, polygon_centroid

__all__ = ["CHORD_RTOL", "CONCENTRIC_RTOL", "Overlap", "OverlapBatch", "overlap", "overlap_batch"]

# A closed loop of edges sums to zero only up to rounding, so "c = 0" (one polygon inside the other) is
# judged relative to P's perimeter: a few thousand ulps, far below any real chord.
CHORD_RTOL = 1e-12
# Centroid separation, relative to P's size, below which the polygons count as concentric (normal NaN).
CONCENTRIC_RTOL = 1e-12
# Intersection points closer than this (relative to the pair's size) are one point.
_POINT_RTOL = 1e-12
# Pairs per block in overlap_batch: the (m, n, block) work arrays stay in the L2 cache.
_BLOCK = 256


@dataclass(frozen=True, eq=False)
class Overlap:
    """Overlap of two convex polygons P and Q (DESIGN.md §3; Matuttis & Luding §2, Fig. 1).

    Attributes
    ----------
    area : float
        Area A of O = P ∩ Q in m² (> 0).
    centroid : ndarray, shape (2,)
        Force point S_ij, the centroid of O, in m (world frame).
    normal : ndarray, shape (2,)
        Unit normal from P into Q; ``[nan, nan]`` when undefined (concentric polygons).
    points : ndarray, shape (k, 2)
        Points in m where P's outline enters or leaves Q (generically k = 2: X_a, X_b; k = 0 when one
        polygon contains the other).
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


def _cross(u: NDArray, v: NDArray) -> NDArray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _edges(poly: NDArray) -> list[tuple[NDArray, NDArray]]:
    return [(poly[k], poly[(k + 1) % len(poly)]) for k in range(len(poly))]


def _size(poly: NDArray) -> float:
    return float(np.max(np.ptp(poly, axis=0)))


def _as_polygon(vertices: ArrayLike, name: str) -> NDArray[np.float64]:
    v = np.asarray(vertices, dtype=float)
    if v.ndim != 2 or v.shape[1] != 2 or len(v) < 3:
        raise InvalidPolygonError(f"{name} must be an (n, 2) array of n >= 3 vertices in m, got {v.shape}")
    return v


def _clip_polygon(subject: NDArray, clip: NDArray) -> NDArray:
    """Sutherland–Hodgman: ``subject`` ∩ ``clip`` for convex CCW polygons (closed half-planes)."""
    out = subject
    for a, b in _edges(clip):
        # cross(b − a, x − a) >= 0 means x is left of a→b, inside a CCW polygon.
        dist = _cross(b - a, out - a)
        if np.all(dist >= 0):
            continue
        clipped = []
        for k in range(len(out)):
            s, e = out[k - 1], out[k]
            ds, de = dist[k - 1], dist[k]
            # Strict signs: a vertex exactly on the line is kept as itself, not duplicated as a crossing.
            if (ds > 0 > de) or (ds < 0 < de):
                clipped.append(s + ds / (ds - de) * (e - s))
            if de >= 0:
                clipped.append(e)
        if not clipped:
            return np.empty((0, 2))
        out = np.array(clipped)
    return out


def _clip_segment(a: NDArray, b: NDArray, clip: NDArray) -> tuple[float, float] | None:
    """Cyrus–Beck: the parameter interval [t0, t1] ⊂ [0, 1] of a + t (b − a) inside ``clip``, or None."""
    t0, t1 = 0.0, 1.0
    for qa, qb in _edges(clip):
        da = _cross(qb - qa, a - qa)
        db = _cross(qb - qa, b - qa)
        if da < 0 and db < 0:
            return None
        if da < 0 <= db:
            t0 = max(t0, da / (da - db))
        elif db < 0 <= da:
            t1 = min(t1, da / (da - db))
        if t0 > t1:
            return None
    return t0, t1


def _fallback_normal(p: NDArray, q: NDArray) -> NDArray:
    """Direction from P's centroid to Q's (DESIGN.md §3: one polygon contains the other), or NaN."""
    d = polygon_centroid(q) - polygon_centroid(p)
    length = float(np.hypot(d[0], d[1]))
    if length <= CONCENTRIC_RTOL * _size(p):
        return np.full(2, np.nan)
    return d / length


def _unique_points(points: list[NDArray], tol: float) -> NDArray:
    kept: list[NDArray] = []
    for x in points:
        if all(np.hypot(*(x - y)) > tol for y in kept):
            kept.append(x)
    return np.array(kept).reshape(-1, 2)


def overlap(P: ArrayLike, Q: ArrayLike) -> Overlap | None:
    """Overlap of two convex polygons (reference implementation; Matuttis & Luding §2, Fig. 1).

    Parameters
    ----------
    P, Q : array_like, shapes (n, 2) and (m, 2)
        World-frame vertices in m of two convex polygons, counter-clockwise (as returned by
        :func:`dempoly.geometry.validate_polygon`; not checked here).

    Returns
    -------
    Overlap or None
        None when the polygons are disjoint or only touch (area 0 is no contact, DESIGN.md §3).

    Notes
    -----
    1. O = P ∩ Q by Sutherland–Hodgman: P is clipped by the closed half-plane of each edge of Q in turn.
    2. A and S_ij by the shoelace formula on O.
    3. The chord c (DESIGN.md §3): each edge of P is clipped to Q (Cyrus–Beck) and the clipped pieces
       are summed; n = (c_y, −c_x)/|c| points out of P, into Q.
    4. |c| <= ``CHORD_RTOL`` · perimeter(P) (one polygon contains the other): n is the direction from P's
       centroid to Q's; if that is shorter than ``CONCENTRIC_RTOL`` · size(P), n = [nan, nan].
    """
    P = _as_polygon(P, "P")
    Q = _as_polygon(Q, "Q")
    origin = P[0]
    p, q = P - origin, Q - origin

    o = _clip_polygon(p, q)
    if len(o) < 3:
        return None
    area = polygon_area(o)
    if area <= 0.0:
        return None
    centroid = polygon_centroid(o)

    chord = np.zeros(2)
    crossings = []
    for a, b in _edges(p):
        piece = _clip_segment(a, b, q)
        if piece is None:
            continue
        t0, t1 = piece
        chord += (t1 - t0) * (b - a)
        # t strictly inside (0, 1) is where the outline of P passes through Q's outline.
        if t0 > 0.0:
            crossings.append(a + t0 * (b - a))
        if t1 < 1.0:
            crossings.append(a + t1 * (b - a))

    perimeter = float(np.sum(np.hypot(*(np.roll(p, -1, axis=0) - p).T)))
    length = float(np.hypot(chord[0], chord[1]))
    if length > CHORD_RTOL * perimeter:
        normal = np.array([chord[1], -chord[0]]) / length
    else:
        normal = _fallback_normal(p, q)

    points = _unique_points(crossings, _POINT_RTOL * max(_size(p), _size(q)))
    return Overlap(
        area=area,
        centroid=centroid + origin,
        normal=normal,
        points=points + origin,
        polygon=o + origin,
        chord=chord,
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
        raise InvalidPolygonError(f"n{name} must be K = {len(V)} integer vertex counts, got {counts!r}")
    if counts.size and (counts.min() < 3 or counts.max() > V.shape[1]):
        raise InvalidPolygonError(
            f"n{name} must lie in [3, {V.shape[1]}], got {counts.min()}..{counts.max()}"
        )
    # Re-pad from the counts rather than trust the caller's padding: a row past the count becomes a copy of
    # the last real vertex, so the padded edges have exactly zero length.
    last = np.minimum(np.arange(V.shape[1]), counts[:, None] - 1)
    return np.take_along_axis(V, last[:, :, None], axis=1), counts


def _planes(x: NDArray, y: NDArray, counts: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """Half-planes of the edges of polygons given as (n + 1, K) closed vertex lists.

    Returns ex, ey, c of shape (n, K) with signed distance ``ex*y − ey*x − c`` (>= 0 inside). The padded
    zero-length edges would make no constraint look like a collinear tie; they are replaced by edge 0,
    and a repeated half-plane changes nothing.
    """
    n = x.shape[0] - 1
    k = np.arange(n)[:, None]
    edge = np.where((k >= counts - 1) & (k < n - 1), 0, k)
    ax = np.take_along_axis(x, edge, axis=0)
    ay = np.take_along_axis(y, edge, axis=0)
    ex = np.take_along_axis(x, edge + 1, axis=0) - ax
    ey = np.take_along_axis(y, edge + 1, axis=0) - ay
    return ex, ey, ex * ay - ey * ax


def _clip_edges(
    x: NDArray,
    y: NDArray,
    counts: NDArray,
    ex: NDArray,
    ey: NDArray,
    c: NDArray,
    collinear_inside: bool,
) -> tuple[NDArray, NDArray, NDArray]:
    """Cyrus–Beck clip of every edge of one polygon set against every half-plane of the other.

    ``x, y`` (n + 1, K): closed vertex lists of the clipped polygons; ``ex, ey, c`` (m, K): half-planes.
    Returns t_enter, t_exit (n, K) and ``inside`` (n, K), True where the piece [t_enter, t_exit] is
    non-empty.

    An edge collinear with a clipping edge (distances exactly 0 at both ends) is inside only if
    ``collinear_inside`` and the two edges point the same way. Applied with True to P's edges and False
    to Q's, a shared boundary piece is counted once, and faces touching face to face give area 0.
    """
    # dist[j, i, k]: signed distance (times the edge length) of vertex i from half-plane j, pair k.
    dist = ex[:, None] * y[None] - ey[:, None] * x[None]
    dist -= c[:, None]
    da, db = dist[:, :-1], dist[:, 1:]
    denom = da - db
    with np.errstate(divide="ignore", invalid="ignore"):
        t = da / denom
    # d(t) = da + t (db − da) >= 0: entering planes (db > da) bound t from below, leaving ones from above.
    # Planes the edge is on the inside of give t <= 0 or t >= 1 here, so they need no separate test; an
    # edge outside at both ends gives t > 1 when entering or t < 0 when leaving, an empty interval.
    t_enter = np.max(t, axis=0, where=denom < 0, initial=0.0)
    t_exit = np.min(t, axis=0, where=denom > 0, initial=1.0)
    inside = t_enter < t_exit

    # Parallel edge and plane (rare): outside the plane means empty, on the line is the collinear tie.
    # Padded zero-length edges are parallel to every plane but contribute nothing either way.
    parallel = denom == 0
    if parallel.any():
        n = x.shape[0] - 1
        real = (np.arange(n)[:, None] < counts - 1) | (np.arange(n)[:, None] == n - 1)
        j, i, k = np.nonzero(parallel & (da <= 0) & real)
        empty = da[j, i, k] < 0
        if collinear_inside:
            same_way = (x[i + 1, k] - x[i, k]) * ex[j, k] + (y[i + 1, k] - y[i, k]) * ey[j, k] > 0
            empty |= ~same_way
        else:
            empty[:] = True
        inside[i[empty], k[empty]] = False
    return t_enter, t_exit, inside


def _green_pieces(
    x: NDArray, y: NDArray, t_enter: NDArray, t_exit: NDArray, inside: NDArray
) -> tuple[NDArray, NDArray, NDArray, NDArray, NDArray]:
    """Green's-theorem sums of the clipped edge pieces (p, q): Σ p×q, Σ (p+q)(p×q), and the chord Σ (q − p)."""
    ex, ey = np.diff(x, axis=0), np.diff(y, axis=0)
    ax, ay = x[:-1], y[:-1]
    px, py = ax + t_enter * ex, ay + t_enter * ey
    qx, qy = ax + t_exit * ex, ay + t_exit * ey
    cross = np.where(inside, px * qy - py * qx, 0.0)
    length = np.where(inside, t_exit - t_enter, 0.0)
    return (
        cross.sum(axis=0),
        ((px + qx) * cross).sum(axis=0),
        ((py + qy) * cross).sum(axis=0),
        (length * ex).sum(axis=0),
        (length * ey).sum(axis=0),
    )


def _shoelace_centroid(x: NDArray, y: NDArray) -> tuple[NDArray, NDArray]:
    """Centroids of closed (n + 1, K) vertex lists; padded zero-length edges contribute nothing."""
    cross = x[:-1] * y[1:] - x[1:] * y[:-1]
    scale = 1.0 / (3.0 * cross.sum(axis=0))
    return ((x[:-1] + x[1:]) * cross).sum(axis=0) * scale, ((y[:-1] + y[1:]) * cross).sum(axis=0) * scale


def _closed(V: NDArray, origin: NDArray) -> tuple[NDArray, NDArray]:
    """(n + 1, K) x and y, relative to ``origin``, with the first vertex repeated at the end."""
    local = np.concatenate((V, V[:, :1]), axis=1) - origin[:, None, :]
    return np.ascontiguousarray(local[:, :, 0].T), np.ascontiguousarray(local[:, :, 1].T)


def _overlap_block(P: NDArray, nP: NDArray, Q: NDArray, nQ: NDArray) -> tuple[NDArray, ...]:
    """Area sums and chords of one block of candidate pairs, in coordinates relative to P[:, 0]."""
    px, py = _closed(P, P[:, 0])
    qx, qy = _closed(Q, P[:, 0])
    p_planes = _planes(px, py, nP)
    q_planes = _planes(qx, qy, nQ)
    p_cut = _clip_edges(px, py, nP, *q_planes, collinear_inside=True)
    q_cut = _clip_edges(qx, qy, nQ, *p_planes, collinear_inside=False)
    cross_p, mx_p, my_p, cx, cy = _green_pieces(px, py, *p_cut)
    cross_q, mx_q, my_q, _, _ = _green_pieces(qx, qy, *q_cut)
    return cross_p + cross_q, mx_p + mx_q, my_p + my_q, cx, cy, px, py, qx, qy


def overlap_batch(P: ArrayLike, nP: ArrayLike, Q: ArrayLike, nQ: ArrayLike) -> OverlapBatch:
    """Overlaps of K pairs of convex polygons at once (vectorized twin of :func:`overlap`).

    Parameters
    ----------
    P, Q : array_like, shapes (K, n_max, 2) and (K, m_max, 2)
        World-frame vertices in m, counter-clockwise, padded: rows past a polygon's vertex count repeat
        its last real vertex (rows past the count are re-padded that way, whatever they hold).
    nP, nQ : array_like of int, shape (K,)
        Vertex counts (>= 3).

    Returns
    -------
    OverlapBatch
        Area (m²), force point (m), normal and chord (m) per pair; zeros where ``hit`` is False.

    Notes
    -----
    By Green's theorem A = ½ ∮ x×dx and A·S = ⅓ ∮ x (x×dx) over the boundary of O = P ∩ Q, which consists
    of the pieces of P's edges inside Q and of Q's edges inside P. A straight piece from p to q contributes
    ½ p×q to A and (p+q)(p×q)/6 to A·S, so every piece is found by a Cyrus–Beck clip of one edge against
    all half-planes of the other polygon, done for all edges and pairs at once on (m, n, K) arrays, with
    no polygon clipping. The chord sums the P pieces (DESIGN.md §3), with the same fallbacks as
    :func:`overlap`. Pairs whose bounding boxes do not overlap are skipped. Results agree with
    :func:`overlap` to about 1e-12 relative for overlaps that are not slivers.
    """
    P, nP = _check_padded(P, nP, "P")
    Q, nQ = _check_padded(Q, nQ, "Q")
    if len(P) != len(Q):
        raise InvalidPolygonError(f"P and Q must hold the same number of pairs, got {len(P)} and {len(Q)}")
    K = len(P)
    area = np.zeros(K)
    centroid = np.zeros((K, 2))
    normal = np.zeros((K, 2))
    chord = np.zeros((K, 2))

    # Touching boxes mean touching polygons at best, which is no contact.
    p_lo, p_hi = P.min(axis=1), P.max(axis=1)
    q_lo, q_hi = Q.min(axis=1), Q.max(axis=1)
    candidates = np.flatnonzero(np.all((p_lo < q_hi) & (q_lo < p_hi), axis=1))

    for start in range(0, len(candidates), _BLOCK):
        rows = candidates[start : start + _BLOCK]
        cross, mx, my, cx, cy, px, py, qx, qy = _overlap_block(P[rows], nP[rows], Q[rows], nQ[rows])
        hit = cross > 0
        rows, cross, mx, my, cx, cy = rows[hit], cross[hit], mx[hit], my[hit], cx[hit], cy[hit]
        area[rows] = 0.5 * cross
        centroid[rows, 0] = mx / (3.0 * cross) + P[rows, 0, 0]
        centroid[rows, 1] = my / (3.0 * cross) + P[rows, 0, 1]
        chord[rows, 0], chord[rows, 1] = cx, cy

        length = np.hypot(cx, cy)
        perimeter = np.hypot(np.diff(px, axis=0), np.diff(py, axis=0)).sum(axis=0)[hit]
        has_chord = length > CHORD_RTOL * perimeter
        with np.errstate(divide="ignore", invalid="ignore"):
            normal[rows, 0] = cy / length
            normal[rows, 1] = -cx / length
        if not has_chord.all():
            # One polygon contains the other: the centroid direction, or NaN when concentric.
            sel = np.flatnonzero(hit)[~has_chord]
            cpx, cpy = _shoelace_centroid(px[:, sel], py[:, sel])
            cqx, cqy = _shoelace_centroid(qx[:, sel], qy[:, sel])
            dx, dy = cqx - cpx, cqy - cpy
            d = np.hypot(dx, dy)
            size = np.maximum(np.ptp(px[:, sel], axis=0), np.ptp(py[:, sel], axis=0))
            with np.errstate(divide="ignore", invalid="ignore"):
                fallback = np.where(
                    (d > CONCENTRIC_RTOL * size)[:, None], np.column_stack((dx, dy)) / d[:, None], np.nan
                )
            normal[rows[~has_chord]] = fallback

    return OverlapBatch(area=area, centroid=centroid, normal=normal, chord=chord, hit=area > 0)
