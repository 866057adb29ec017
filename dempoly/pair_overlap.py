"""The overlap of one pair of convex polygons, written once (Matuttis & Luding §2, Fig. 1; DESIGN.md §3).

This module is the single source of the per-pair geometry: the reference engine and the public
`dempoly.overlap.overlap` run it as ordinary Python, and the compiled engine compiles these same
functions with numba (`dempoly.engines.compiled` registers them; nothing is copied). It is therefore
written as plain scalar code over preallocated arrays — loops, indexing and arithmetic only, in the
style of `dempoly.contact` — so that both runs do the same floating-point operations in the same order
and agree to the last bit. `dempoly.overlap.overlap_batch` is its vectorized (numpy) twin.

The method, for polygons P (body i) and Q (body j), all in coordinates relative to P's first vertex so
that precision depends on the polygons' size and not on their place:

1. *Facing edges*: only the edges of each polygon whose bounding boxes meet the other polygon's box can
   bound the overlap O = P ∩ Q (two to four of twelve in a shallow contact; `facing_edges`).
2. *Cyrus–Beck clipping*: each facing edge of P is clipped against Q's half-planes and each of Q's
   against P's (`clip_edge`). When a vertex of the other polygon lies in the clipped polygon's box,
   the other's facing half-planes suffice (`facing_edges` gives the argument); else all are used.
3. *Snapping*: a vertex closer to an edge's line than SNAP_ULPS·ε·(S + |o|) is on it (its distance is
   set to exactly 0), so that edges flush up to rounding are treated as collinear by both clips alike.
4. *Green's theorem*: the pieces p→q inside bound O, so A = ½ Σ p×q and A·S = ⅓ Σ m (p×q) with m the
   piece's midpoint, summed piece by piece in edge order (`piece_sums`); no polygon is ever assembled.
5. *The normal*: from the chord c, the sum of P's pieces, n = (c_y, −c_x)/|c|; when |c| is below
   CHORD_RTOL of P's perimeter (one polygon contains the other) the direction between the centroids,
   and NaN when that is undefined too (concentric polygons; `contained_normal`).

Work arrays
-----------
``w`` (ROWS, width) holds, for each polygon, its relative vertices x, y, its edge vectors e_x, e_y, a
spare row and the list of its facing edges (rows `PX`…`PFACE` for P, `QX`…`QFACE` for Q), and two rows
of an edge's end distances (`D0`, `D1`). One array indexed by row rather than views of it: numba pays
two atomic reference-count updates for every view made per pair. ``code`` (width,) int64 holds outcodes;
``out`` (OUT_SIZE,) receives the result; ``pieces`` (2, width, 3) the pieces ``(edge, t_in, length)`` of
P's (row 0) and Q's (row 1) edges, which `dempoly.overlap.overlap` turns into crossing points and the
overlap polygon. `work_arrays` makes a set.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "CHORD_RTOL",
    "CONCENTRIC_RTOL",
    "OUT_SIZE",
    "ROWS",
    "SNAP_ULPS",
    "pair_overlap",
    "work_arrays",
]

# A closed loop of edges sums to zero only up to rounding, so "c = 0" (one polygon inside the other) is
# judged relative to P's perimeter: a few thousand ulps, far below any real chord.
CHORD_RTOL = 1e-12
# Centroid separation, relative to P's size, below which the polygons count as concentric (normal NaN).
CONCENTRIC_RTOL = 1e-12
# A vertex closer to an edge's line than SNAP_ULPS·eps·(S + |o|) is on that line (its signed distance is
# set to exactly 0), S being the largest local coordinate of the pair and o the local origin (P's first
# vertex) in the world frame. Rounding moves a vertex by ~eps·(S + |o|) (the world rotation of the body
# frame, then the shift to local coordinates), so edges that are flush up to rounding are then treated
# as exactly collinear by both polygons' clips alike, and the collinear tie rule counts their shared
# boundary once. Without it, a flush pair turned by a generic angle decides "inside" from rounding noise,
# separately for each polygon, and counts the piece twice or not at all (clipping.coincident_edges).
SNAP_ULPS = 32.0
_EPS = float(np.finfo(float).eps)
# The smallest normal float: a clamp for denominators that is below every real one (see clip_edge).
_TINY = float(np.finfo(float).tiny)

PX, PY, PEX, PEY, PCODE, PFACE = range(6)
QX, QY, QEX, QEY, QCODE, QFACE = range(6, 12)
D0, D1 = 12, 13
ROWS = 14
# out: area, S_x, S_y, n_x, n_y, c_x, c_y, number of P's pieces, number of Q's pieces
OUT_SIZE = 9


def work_arrays(width: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(w, code, out, pieces)`` for polygons of up to ``width`` vertices (see the module docstring)."""
    return (
        np.empty((ROWS, width)),
        np.empty(width, dtype=np.int64),
        np.empty(OUT_SIZE),
        np.empty((2, width, 3)),
    )


def relative_vertices(V, b, count, ox, oy, w, row):
    """Vertices of polygon ``b`` of V (m) less (ox, oy) into w[row], w[row + 1]; edge vectors after.

    Returns the box ``(x0, y0, x1, y1)`` of the relative vertices and their largest coordinate magnitude
    (for the snap distance).
    """
    x0 = x1 = V[b, 0, 0] - ox
    y0 = y1 = V[b, 0, 1] - oy
    size = 0.0
    for k in range(count):
        x = V[b, k, 0] - ox
        y = V[b, k, 1] - oy
        w[row, k] = x
        w[row + 1, k] = y
        x0 = min(x0, x)
        x1 = max(x1, x)
        y0 = min(y0, y)
        y1 = max(y1, y)
        size = max(size, max(abs(x), abs(y)))
    for k in range(count):
        k1 = k + 1 if k + 1 < count else 0
        w[row + 2, k] = w[row, k1] - w[row, k]
        w[row + 3, k] = w[row + 1, k1] - w[row + 1, k]
    return x0, y0, x1, y1, size


def facing_edges(w, row, count, x0, y0, x1, y1, code):
    """The facing edges of one polygon (rows ``row``…) into row + 5: those whose boxes meet the box.

    By Cohen–Sutherland outcodes (``code``: work array): an edge misses the box exactly when both of its
    ends lie beyond the same side. Returns the number of facing edges and whether a vertex lies in the
    box B.

    An edge elsewhere has no piece inside the other polygon. And when a vertex Y of this polygon lies
    in B (the other's box), a half-plane of this polygon whose edge misses B never binds inside B: if a
    point X of B were inside the facing half-planes but outside this polygon, the segment YX (in B, a
    convex set) would leave the polygon through an edge that meets B, a facing one, and X would lie
    outside that edge's half-plane. So the other polygon's edges are clipped against these facing
    half-planes only; without such a vertex, against all of them.
    """
    inside = 0
    for k in range(count):
        x, y = w[row, k], w[row + 1, k]
        c = np.int64(x < x0) | (np.int64(x > x1) << 1) | (np.int64(y < y0) << 2) | (np.int64(y > y1) << 3)
        code[k] = c
        inside |= np.int64(c == 0)
    faces = 0
    for k in range(count):
        k1 = k + 1 if k + 1 < count else 0
        w[row + 5, faces] = k  # written always, kept only when the edge faces the box
        faces += np.int64((code[k] & code[k1]) == 0)
    return faces, inside != 0


def line_distances(vx, vy, w, planes, plane_list, m, snap2, out):
    """cross(f_j, v − c_j) of the point v from the m half-planes (all, or those listed in row
    ``plane_list``) of the other polygon (rows ``planes``…) into row ``out``; > 0 is inside.

    A distance with d² <= snap²·|f_j|² is on the line: exactly 0 (SNAP_ULPS).
    """
    for s in range(m):
        j = np.int64(w[plane_list, s]) if plane_list >= 0 else s
        fx, fy = w[planes + 2, j], w[planes + 3, j]
        d = (vy - w[planes + 1, j]) * fx - (vx - w[planes, j]) * fy
        w[out, s] = 0.0 if d * d <= snap2 * (fx * fx + fy * fy) else d


def clip_edge(w, a_row, b_row, ex, ey, planes, plane_list, m, collinear_inside):
    """Cyrus–Beck: the part of the edge a→a+e inside the other polygon, from its ends' distances.

    ``a_row``, ``b_row``: rows of w holding the distances of a and b from the m half-planes. Returns
    ``(t_in, length)``: the piece is a + t e for t_in <= t <= t_in + length (length 0: no piece).

    Along the edge d(t) = d_a + t (d_b − d_a): a plane the edge enters (d_a < 0 <= d_b) demands
    t >= d_a / (d_a − d_b); one it leaves demands 1 − t >= d_b / (d_b − d_a). Each denominator is clamped
    to one sign (by ±tiny), as `dempoly.overlap.overlap_batch` does on whole arrays, so that a plane
    counts only in its own bound; a quotient is formed only where an end lies outside the plane, since
    elsewhere it cannot change the clamped bounds. Both ends outside one plane: empty.

    An edge on a plane's line (d_a = d_b = 0) is inside only if ``collinear_inside`` and both edges
    point the same way: applied with True to P's edges and False to Q's, a shared boundary piece is
    counted once, and polygons touching face to face have area 0.
    """
    t_in = -math.inf
    s_out = math.inf
    for s in range(m):
        a = w[a_row, s]
        b = w[b_row, s]
        if a < 0.0:
            if b < 0.0:
                return 0.0, 0.0
            ahead = a - b
            enter = a / (ahead if ahead < -_TINY else -_TINY)
            if enter > t_in:
                t_in = enter
        elif b < 0.0:
            ahead = a - b
            leave = b / (ahead if ahead > _TINY else _TINY)
            if leave < s_out:
                s_out = leave
        elif a == 0.0 and b == 0.0:
            j = np.int64(w[plane_list, s]) if plane_list >= 0 else s
            if not (collinear_inside and ex * w[planes + 2, j] + ey * w[planes + 3, j] > 0):
                return 0.0, 0.0
    t_in = min(max(t_in, 0.0), 1.0)
    length = (min(max(s_out, -1.0), 0.0) + 1.0) - t_in
    return t_in, max(length, 0.0)


def piece_sums(w, own, faces, n, planes, plane_list, m, collinear_inside, snap2, pieces, side):
    """Clip the facing edges of one polygon (rows ``own``…) against the other's half-planes.

    ``faces``: the number of facing edges listed in row own + 5; ``planes``: the other polygon's rows;
    ``plane_list``: its row listing the ``m`` half-planes to use, or −1 for all of them. The pieces go to
    ``pieces[side]``. Returns Σ p×q, Σ m_x (p×q), Σ m_y (p×q) over the pieces p→q inside (m: the piece's
    midpoint), the sum (c_x, c_y) of the pieces' vectors, and the number of pieces.

    On the edge a→a+e a piece from t0 to t1 has p×q = (t1 − t0) a×e and midpoint a + (t0 + t1)/2 e, so
    every sum needs only the piece's length and start. An edge end's distances are computed once for the
    two facing edges that share it (rows D0, D1 swap roles).
    """
    total = mx = my = cx = cy = 0.0
    count = 0
    last = -1  # the vertex whose distances row `near` holds
    near, far = D0, D1
    for f in range(faces):
        k = np.int64(w[own + 5, f])
        k1 = k + 1 if k + 1 < n else 0
        ax, ay, bx, by = w[own, k], w[own + 1, k], w[own, k1], w[own + 1, k1]
        if last == k:
            near, far = far, near
        else:
            line_distances(ax, ay, w, planes, plane_list, m, snap2, near)
        line_distances(bx, by, w, planes, plane_list, m, snap2, far)
        last = k1
        ex, ey = w[own + 2, k], w[own + 3, k]
        t_in, length = clip_edge(w, near, far, ex, ey, planes, plane_list, m, collinear_inside)
        if length > 0.0:
            cross = (ax * ey - ay * ex) * length
            mid = length * 0.5 + t_in
            total += cross
            mx += (ax + mid * ex) * cross
            my += (ay + mid * ey) * cross
            cx += length * ex
            cy += length * ey
            pieces[side, count, 0] = k
            pieces[side, count, 1] = t_in
            pieces[side, count, 2] = length
            count += 1
    return total, mx, my, cx, cy, count


def polygon_centroid_rel(w, row, n):
    """Centroid (x, y) of the polygon in rows ``row``… (relative coordinates), by the shoelace sums."""
    area2 = sx = sy = 0.0
    for k in range(n):
        k1 = k + 1 if k + 1 < n else 0
        x0, y0, x1, y1 = w[row, k], w[row + 1, k], w[row, k1], w[row + 1, k1]
        c = x0 * y1 - x1 * y0
        area2 += c
        sx += (x0 + x1) * c
        sy += (y0 + y1) * c
    return sx / (3.0 * area2), sy / (3.0 * area2)


def contained_normal(w, nP, nQ, cx, cy, length):
    """The normal of an overlap whose chord is short (DESIGN.md §3), as ``(n_x, n_y)``.

    The chord's own direction unless |c| <= CHORD_RTOL·perimeter(P); then one polygon contains the other
    and n points from P's centroid to Q's, or is NaN when they are closer than CONCENTRIC_RTOL·size(P).
    """
    perimeter = 0.0
    x0 = x1 = w[PX, 0]
    y0 = y1 = w[PY, 0]
    for k in range(nP):
        perimeter += math.hypot(w[PEX, k], w[PEY, k])
        x0, x1 = min(x0, w[PX, k]), max(x1, w[PX, k])
        y0, y1 = min(y0, w[PY, k]), max(y1, w[PY, k])
    if length > CHORD_RTOL * perimeter:
        return cy / length, -cx / length
    px, py = polygon_centroid_rel(w, PX, nP)
    qx, qy = polygon_centroid_rel(w, QX, nQ)
    dx, dy = qx - px, qy - py
    gap = math.hypot(dx, dy)
    if gap <= CONCENTRIC_RTOL * max(x1 - x0, y1 - y0):
        return math.nan, math.nan
    return dx / gap, dy / gap


def pair_overlap(P, i, nP, Q, j, nQ, w, code, out, pieces):
    """Overlap of polygon P[i] (nP vertices) with Q[j] (nQ vertices): True and the result in ``out``.

    Parameters
    ----------
    P, Q : ndarray, shape (·, n_max, 2)
        World-frame vertices in m, counter-clockwise.
    i, j : int
        Which polygons of P and Q.
    nP, nQ : int
        Their vertex counts.
    w, code, out, pieces : ndarray
        Work arrays and outputs from `work_arrays`.

    Returns
    -------
    bool
        False when the polygons are apart or only touch (area 0 is no contact). When True, ``out`` holds
        area A (m²), the force point S (m, world frame), the unit normal n from P into Q (NaN when
        undefined), the chord c (m), and the numbers of P's and Q's pieces listed in ``pieces``.
    """
    ox, oy = P[i, 0, 0], P[i, 0, 1]
    px0, py0, px1, py1, p_size = relative_vertices(P, i, nP, ox, oy, w, PX)
    qx0, qy0, qx1, qy1, q_size = relative_vertices(Q, j, nQ, ox, oy, w, QX)
    if px1 <= qx0 or qx1 <= px0 or py1 <= qy0 or qy1 <= py0:
        return False  # boxes apart or touching: no overlap
    p_faces, p_witness = facing_edges(w, PX, nP, qx0, qy0, qx1, qy1, code)
    q_faces, q_witness = facing_edges(w, QX, nQ, px0, py0, px1, py1, code)
    snap = SNAP_ULPS * _EPS * (max(p_size, q_size) + max(abs(ox), abs(oy)))
    snap2 = snap * snap
    # the other polygon's facing half-planes suffice when one of its vertices lies in this one's box
    q_planes, q_m = (QFACE, q_faces) if q_witness else (-1, nQ)
    p_planes, p_m = (PFACE, p_faces) if p_witness else (-1, nP)
    total_p, mx_p, my_p, cx, cy, n_p = piece_sums(
        w, PX, p_faces, nP, QX, q_planes, q_m, True, snap2, pieces, 0
    )
    total_q, mx_q, my_q, _, _, n_q = piece_sums(
        w, QX, q_faces, nQ, PX, p_planes, p_m, False, snap2, pieces, 1
    )
    cross = total_p + total_q
    if not cross > 0.0:
        return False
    out[0] = 0.5 * cross
    out[1] = 2.0 * (mx_p + mx_q) / (3.0 * cross) + ox
    out[2] = 2.0 * (my_p + my_q) / (3.0 * cross) + oy
    out[5] = cx
    out[6] = cy
    out[7] = n_p
    out[8] = n_q
    # Σ (|e_x| + |e_y|) >= perimeter clears the usual pair without hypotenuses; the few it cannot clear
    # (a chord so short that one polygon may contain the other) take the exact test.
    bound = 0.0
    for k in range(nP):
        bound += abs(w[PEX, k]) + abs(w[PEY, k])
    length = np.hypot(cx, cy)
    if length > 2.0 * CHORD_RTOL * bound:
        out[3] = cy / length
        out[4] = -cx / length
    else:
        out[3], out[4] = contained_normal(w, nP, nQ, cx, cy, length)
    return True
