"""The overlap of one pair of convex polygons, written once (Matuttis & Luding §2, Fig. 1; docs/design.md §3).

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
2. *Cyrus–Beck clipping*: each facing edge of P is clipped against Q's half-planes (`clip_edge`), which
   also says on which of Q's lines each piece starts and ends. When a vertex of Q lies in P's box, Q's
   facing half-planes suffice (`facing_edges` gives the argument); else all are used.
3. *One contour, each crossing once* (docs/design.md §8): a piece's end on Q's line l is the crossing
   a + t e of P's edge with that line, computed once (`piece_sums`); an end at P's vertex is the vertex
   itself. Between one piece's end on Q's edge L and the next piece's start on Q's edge L', O's outline
   follows Q's outline: E → c_{L+1} → … → c_{L'} → N (`chain_sums`). Q's side of the contour is thus
   built from the very crossing points of P's side, and the contour is closed to the last bit: a
   crossing at a small angle θ, uncertain by ~ε·s/sin θ along the two lines, moves a vertex of a closed
   polygon along two nearly parallel sides, which changes its area by ~ε·s² only. With no piece of P
   inside Q, O is Q if every vertex of Q is inside P, else empty (`contained_sums`).
4. *Snapping*: a vertex closer to an edge's line than SNAP_ULPS·ε·(S + |o|) is on it (its distance is
   set to exactly 0), so that edges flush up to rounding are treated as collinear; a piece of P's edge
   on a line of Q pointing the same way is inside, the opposite way outside (faces touching: area 0).
5. *Green's theorem*: A = ½ Σ p×q and A·S = ⅙ Σ (p + q)(p×q) over the pieces p→q of the contour, with
   p×q formed as p×(q − p) so that a short piece far from the origin keeps its precision, summed P's
   pieces in edge order, then Q's chains in the order of the pieces they follow; no polygon is ever
   assembled.
6. *The normal*: from the chord c, the sum of P's pieces, n = (c_y, −c_x)/|c|; when |c| is below
   CHORD_RTOL of P's perimeter (one polygon contains the other) the direction between the centroids,
   and NaN when that is undefined too (concentric polygons; `contained_normal`).

Work arrays
-----------
``w`` (ROWS, width) holds, for each polygon, its relative vertices x, y, its edge vectors e_x, e_y, a
spare row (scratch distances, `vertex_plane`) and the list of its facing edges (rows `PX`…`PFACE` for P,
`QX`…`QFACE` for Q), and two rows of an edge's end distances (`D0`, `D1`). One array indexed by row
rather than views of it: numba pays two atomic reference-count updates for every view made per pair.
``code`` (width,) int64 holds outcodes; ``out`` (OUT_SIZE,) receives the result; ``pieces``
(2, 2·width + 2, 7) the pieces of the contour, P's (row 0) and Q's chains (row 1), as ``(edge, p_x, p_y,
q_x, q_y, in, out)`` in relative coordinates, ``in``/``out`` being the other polygon's edge whose line
the piece starts/ends on (−1: at a vertex), which `dempoly.overlap.overlap` turns into crossing points
and the overlap polygon. `work_arrays` makes a set.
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
        np.empty((2, 2 * width + 2, 7)),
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


def clip_edge(w, a_row, b_row, ex, ey, planes, plane_list, m):
    """Cyrus–Beck: the part of the edge a→a+e inside the other polygon, from its ends' distances.

    ``a_row``, ``b_row``: rows of w holding the distances of a and b from the m half-planes. Returns
    ``(t_in, t_out, l_in, l_out)``: the piece is a + t e for t_in <= t <= t_out (none unless
    t_out > t_in); l_in (l_out) is the other polygon's edge whose line the piece starts (ends) on, or −1
    where it starts at a (ends at b), no plane binding inside the edge.

    Along the edge d(t) = d_a + t (d_b − d_a): a plane the edge enters (d_a < 0 <= d_b) demands
    t >= d_a / (d_a − d_b); one it leaves demands 1 − t >= d_b / (d_b − d_a). Each denominator is clamped
    to one sign (by ±tiny), as `dempoly.overlap.overlap_batch` does on whole arrays, so that a plane
    counts only in its own bound; a quotient is formed only where an end lies outside the plane, since
    elsewhere it cannot change the clamped bounds. Of equal bounds the first plane binds. Both ends
    outside one plane: empty.

    An edge on a plane's line (d_a = d_b = 0) is inside only if both edges point the same way: a shared
    boundary piece belongs to P's side of the contour, and polygons touching face to face have area 0.
    """
    t_in = -math.inf
    s_out = math.inf
    s_in = -1
    s_leave = -1
    for s in range(m):
        a = w[a_row, s]
        b = w[b_row, s]
        if a < 0.0:
            if b < 0.0:
                return 1.0, 0.0, -1, -1
            ahead = a - b
            enter = a / (ahead if ahead < -_TINY else -_TINY)
            if enter > t_in:
                t_in = enter
                s_in = s
        elif b < 0.0:
            ahead = a - b
            leave = b / (ahead if ahead > _TINY else _TINY)
            if leave < s_out:
                s_out = leave
                s_leave = s
        elif a == 0.0 and b == 0.0:
            j = np.int64(w[plane_list, s]) if plane_list >= 0 else s
            if not ex * w[planes + 2, j] + ey * w[planes + 3, j] > 0:
                return 1.0, 0.0, -1, -1
    l_in = -1
    if t_in > 0.0:
        l_in = np.int64(w[plane_list, s_in]) if plane_list >= 0 else s_in
    l_out = -1
    if s_out < 0.0:
        l_out = np.int64(w[plane_list, s_leave]) if plane_list >= 0 else s_leave
    return min(max(t_in, 0.0), 1.0), min(max(s_out, -1.0), 0.0) + 1.0, l_in, l_out


def piece_sums(w, faces, n, plane_list, m, snap2, pieces):
    """Clip P's facing edges against Q's half-planes: the pieces of P's outline inside Q.

    ``faces``: the number of P's facing edges (row PFACE); ``plane_list``: Q's row listing the ``m``
    half-planes to use, or −1 for all of them. Each piece p→q goes to ``pieces[0]`` as (edge, p_x, p_y,
    q_x, q_y, l_in, l_out) (`clip_edge`): an end on one of Q's lines is the crossing a + t e, computed
    here once and shared with Q's side of the contour (`chain_sums`); an end at P's vertex is that
    vertex itself, so that consecutive pieces meet exactly. Returns Σ p×q, Σ (p_x + q_x)(p×q),
    Σ (p_y + q_y)(p×q), the chord Σ (q − p) and the number of pieces, summed in edge order.

    An edge end's distances are computed once for the two facing edges that share it (rows D0, D1 swap
    roles).
    """
    total = mx = my = cx = cy = 0.0
    count = 0
    last = -1  # the vertex whose distances row `near` holds
    near, far = D0, D1
    for f in range(faces):
        k = np.int64(w[PFACE, f])
        k1 = k + 1 if k + 1 < n else 0
        ax, ay, bx, by = w[PX, k], w[PY, k], w[PX, k1], w[PY, k1]
        if last == k:
            near, far = far, near
        else:
            line_distances(ax, ay, w, QX, plane_list, m, snap2, near)
        line_distances(bx, by, w, QX, plane_list, m, snap2, far)
        last = k1
        ex, ey = w[PEX, k], w[PEY, k]
        t_in, t_out, l_in, l_out = clip_edge(w, near, far, ex, ey, QX, plane_list, m)
        if t_out > t_in:
            px, py = (ax, ay) if l_in < 0 else (ax + t_in * ex, ay + t_in * ey)
            qx, qy = (bx, by) if l_out < 0 else (ax + t_out * ex, ay + t_out * ey)
            cross = store_piece(pieces, 0, count, k, px, py, qx, qy, l_in, l_out)
            total += cross
            mx += (px + qx) * cross
            my += (py + qy) * cross
            cx += qx - px
            cy += qy - py
            count += 1
    return total, mx, my, cx, cy, count


def vertex_plane(x, y, w, plane_list, m, nQ, snap2, leaving):
    """Q's edge whose line the point (x, y) of P lies on: where P's outline leaves Q (``leaving``) or
    joins it at a vertex of P rather than at a crossing (`chain_sums`).

    The nearest of Q's m half-planes (all, or those listed in row ``plane_list``) by d²/|f|², the first of
    equals; its snapped distance is 0 unless rounding has put the vertex off Q's outline. At a vertex
    c_{j+1} of Q (on the lines of edges j and j + 1 alike) the contour leaves along edge j + 1 and
    arrives along edge j, so the neighbour on that side is taken when its snapped distance is 0 too.
    """
    line_distances(x, y, w, QX, plane_list, m, snap2, PCODE)
    best = math.inf
    plane = 0
    for s in range(m):
        j = np.int64(w[plane_list, s]) if plane_list >= 0 else s
        fx, fy = w[QEX, j], w[QEY, j]
        d = w[PCODE, s]
        near = d * d / (fx * fx + fy * fy)
        if near < best:
            best = near
            plane = j
    if best == 0.0:
        other = (plane + 1 if plane + 1 < nQ else 0) if leaving else (plane - 1 if plane > 0 else nQ - 1)
        fx, fy = w[QEX, other], w[QEY, other]
        d = (y - w[QY, other]) * fx - (x - w[QX, other]) * fy
        if d * d <= snap2 * (fx * fx + fy * fy):
            plane = other
    return plane


def store_piece(pieces, side, count, edge, px, py, qx, qy, k_in, k_out):
    """Store the piece p→q of an edge of P (``side`` 0) or Q (1) in ``pieces[side]`` (while there is
    room) as (edge, p, q, the other polygon's edge at p or −1, at q or −1); returns p×q.

    As p×(q − p): the difference first, so that a short piece far from the origin of the sums keeps the
    rounding of the Green's sums at ~eps·|p|·|q − p| (the inherent eps·s·L_O over the contour).
    """
    if count < pieces.shape[1]:
        pieces[side, count, 0] = edge
        pieces[side, count, 1] = px
        pieces[side, count, 2] = py
        pieces[side, count, 3] = qx
        pieces[side, count, 4] = qy
        pieces[side, count, 5] = k_in
        pieces[side, count, 6] = k_out
    return px * (qy - py) - py * (qx - px)


def chain_sums(w, nP, nQ, count, plane_list, m, snap2, pieces):
    """Q's side of the contour of O: between P's pieces, the chains of Q's outline that join them.

    Where P's outline leaves Q (the end E of a P piece on Q's edge L) the contour of O follows Q's
    outline forward to where P's outline comes back (the start N of the next P piece, on Q's edge L'):
    E → c_{L+1} → … → c_{L'} → N, or E → N when L' = L (for convex polygons the chain between an exit
    and an entry on one edge is that edge's segment; the rest of Q's outline is outside P). E and N are
    the very points of P's pieces, so the contour closes exactly: each crossing of the two outlines is
    computed once (`piece_sums`) and Green's sums cannot see a gap, however shallow the crossing.
    Consecutive pieces that meet at a vertex of P need no chain. An end at a vertex of P with no plane
    binding lies on Q's line `vertex_plane`. The chain pieces go to ``pieces[1]`` (edge, p, q, P's edge
    at p or −1, P's edge at q or −1), in order. Returns Σ p×q, Σ (p_x + q_x)(p×q), Σ (p_y + q_y)(p×q)
    and the number of chain pieces.
    """
    total = mx = my = 0.0
    stored = 0
    for i in range(count):
        nxt = i + 1 if i + 1 < count else 0
        k = np.int64(pieces[0, i, 0])
        kn = np.int64(pieces[0, nxt, 0])
        l_out = np.int64(pieces[0, i, 6])
        l_in = np.int64(pieces[0, nxt, 5])
        if l_out < 0 and l_in < 0 and kn == (k + 1 if k + 1 < nP else 0):
            continue  # the pieces meet at P's vertex b_k inside Q
        ex, ey = pieces[0, i, 3], pieces[0, i, 4]
        nx, ny = pieces[0, nxt, 1], pieces[0, nxt, 2]
        L = l_out if l_out >= 0 else vertex_plane(ex, ey, w, plane_list, m, nQ, snap2, True)
        Ln = l_in if l_in >= 0 else vertex_plane(nx, ny, w, plane_list, m, nQ, snap2, False)
        steps = 1 if L == Ln else (Ln - L + nQ if Ln < L else Ln - L) + 1
        for s in range(steps):
            e = L + s
            e = e - nQ if e >= nQ else e
            e1 = e + 1 if e + 1 < nQ else 0
            px, py = (ex, ey) if s == 0 else (w[QX, e], w[QY, e])
            qx, qy = (nx, ny) if s == steps - 1 else (w[QX, e1], w[QY, e1])
            cross = store_piece(
                pieces, 1, stored, e, px, py, qx, qy, k if s == 0 else -1, kn if s == steps - 1 else -1
            )
            stored += 1
            total += cross
            mx += (px + qx) * cross
            my += (py + qy) * cross
    return total, mx, my, min(stored, pieces.shape[1])


def contained_sums(w, nP, nQ, snap2, pieces):
    """P's outline has no piece inside Q: Q's whole outline if every vertex of Q is inside P (snapped
    distances >= 0), else nothing (the polygons are apart or touch). As `chain_sums` returns.
    """
    for l in range(nQ):
        line_distances(w[QX, l], w[QY, l], w, PX, -1, nP, snap2, D0)
        for s in range(nP):
            if w[D0, s] < 0.0:
                return 0.0, 0.0, 0.0, 0
    total = mx = my = 0.0
    for l in range(nQ):
        l1 = l + 1 if l + 1 < nQ else 0
        px, py, qx, qy = w[QX, l], w[QY, l], w[QX, l1], w[QY, l1]
        cross = store_piece(pieces, 1, l, l, px, py, qx, qy, -1, -1)
        total += cross
        mx += (px + qx) * cross
        my += (py + qy) * cross
    return total, mx, my, nQ


def polygon_centroid(V, b, n):
    """Centroid of polygon ``b`` of V (n vertices), by the shoelace sums, relative to its first vertex.

    From the world vertices less the first one (rounded once each): a small or thin polygon far from the
    pair's local origin keeps its centroid to its own size's precision (the speck or needle inside a
    large polygon, whose centroid orients the fallback normal).
    """
    x00, y00 = V[b, 0, 0], V[b, 0, 1]
    area2 = sx = sy = 0.0
    for k in range(n):
        k1 = k + 1 if k + 1 < n else 0
        x0, y0 = V[b, k, 0] - x00, V[b, k, 1] - y00
        x1, y1 = V[b, k1, 0] - x00, V[b, k1, 1] - y00
        c = x0 * y1 - x1 * y0
        area2 += c
        sx += (x0 + x1) * c
        sy += (y0 + y1) * c
    return sx / (3.0 * area2), sy / (3.0 * area2)


def contained_normal(P, i, nP, Q, j, nQ, w, cx, cy, length):
    """The normal of an overlap whose chord is short (docs/design.md §3), as ``(n_x, n_y)``.

    The chord's own direction unless |c| <= CHORD_RTOL·perimeter(P); then one polygon contains the other
    and n points from P's centroid to Q's, or is NaN when they are closer than CONCENTRIC_RTOL·size(P).
    """
    perimeter = 0.0
    x0 = x1 = w[PX, 0]
    y0 = y1 = w[PY, 0]
    for k in range(nP):
        perimeter += np.hypot(w[PEX, k], w[PEY, k])
        x0, x1 = min(x0, w[PX, k]), max(x1, w[PX, k])
        y0, y1 = min(y0, w[PY, k]), max(y1, w[PY, k])
    if length > CHORD_RTOL * perimeter:
        return cy / length, -cx / length
    px, py = polygon_centroid(P, i, nP)
    qx, qy = polygon_centroid(Q, j, nQ)
    dx = (Q[j, 0, 0] - P[i, 0, 0]) + (qx - px)
    dy = (Q[j, 0, 1] - P[i, 0, 1]) + (qy - py)
    gap = np.hypot(dx, dy)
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
    px0, py0, px1, py1, p_size = relative_vertices(P, i, nP, P[i, 0, 0], P[i, 0, 1], w, PX)
    return overlap_of_relative(P, i, nP, Q, j, nQ, w, code, out, pieces, px0, py0, px1, py1, p_size)


def overlap_of_relative(P, i, nP, Q, j, nQ, w, code, out, pieces, px0, py0, px1, py1, p_size):
    """`pair_overlap` once P[i]'s relative vertices and edges are in w (rows PX…PEY) and its box and
    size (`relative_vertices`) are given.

    Nothing here writes those rows, so a caller that takes the pairs of one polygon P[i] in turn (the
    compiled narrow phase: candidates sorted by body) makes them once for all its pairs: the same numbers
    from the same operations, so the result is the same to the last bit.
    """
    ox, oy = P[i, 0, 0], P[i, 0, 1]
    qx0, qy0, qx1, qy1, q_size = relative_vertices(Q, j, nQ, ox, oy, w, QX)
    if px1 <= qx0 or qx1 <= px0 or py1 <= qy0 or qy1 <= py0:
        return False  # boxes apart or touching: no overlap
    p_faces, _ = facing_edges(w, PX, nP, qx0, qy0, qx1, qy1, code)
    q_faces, q_witness = facing_edges(w, QX, nQ, px0, py0, px1, py1, code)
    snap = SNAP_ULPS * _EPS * (max(p_size, q_size) + max(abs(ox), abs(oy)))
    snap2 = snap * snap
    plane_list, m = (QFACE, q_faces) if q_witness else (-1, nQ)
    total_p, mx_p, my_p, cx, cy, n_p = piece_sums(w, p_faces, nP, plane_list, m, snap2, pieces)
    if n_p > 0:
        total_q, mx_q, my_q, n_q = chain_sums(w, nP, nQ, n_p, plane_list, m, snap2, pieces)
    elif qx0 >= px0 and qx1 <= px1 and qy0 >= py0 and qy1 <= py1:
        total_q, mx_q, my_q, n_q = contained_sums(w, nP, nQ, snap2, pieces)
    else:
        return False  # no piece of P inside Q and Q not inside P's box: apart or touching
    cross = total_p + total_q
    if not cross > 0.0:
        return False
    out[0] = 0.5 * cross
    out[1] = (mx_p + mx_q) / (3.0 * cross) + ox
    out[2] = (my_p + my_q) / (3.0 * cross) + oy
    out[5] = cx
    out[6] = cy
    out[7] = n_p
    out[8] = n_q
    # The perimeter of the box, 2 (width + height), is Σ (|e_x| + |e_y|) of a convex polygon and so at
    # least its perimeter (up to a few ulps, far inside the factor 2 below): it clears the usual pair
    # without hypotenuses; the few it cannot clear (a chord so short that one polygon may contain the
    # other) take the exact test, which decides alike wherever this one clears.
    bound = 2.0 * ((px1 - px0) + (py1 - py0))
    length = np.hypot(cx, cy)
    if length > 2.0 * CHORD_RTOL * bound:
        out[3] = cy / length
        out[4] = -cx / length
    else:
        out[3], out[4] = contained_normal(P, i, nP, Q, j, nQ, w, cx, cy, length)
    return True
