"""An exact oracle for polygon overlaps: rational arithmetic on the float vertices, nothing rounded.

`exact_overlap` intersects two float polygons exactly, in rational arithmetic (Python fractions):
area, centroid and chord of O = P ∩ Q carry no rounding at all, whatever the configuration. It also
returns what the rounding error of a floating-point clipper depends on: the crossing points of the two
outlines with the sine of their crossing angle, and the perimeter of O (see `OverlapTolerance`).
`exact_area_centroid` is the same for one polygon; `coincident_length` measures the edges of a pair that
are collinear only to within rounding.

It shares no code with `dempoly.overlap` (which clips in floats), so that it can judge it: the
validation's clipping study (validation/test_clipping.py), the reference data
(validation/reference_data/generate.py) and the tests (tests/test_overlap.py) check dempoly against it.
Lengths in m, areas in m².
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "EPS",
    "ExactOverlap",
    "OverlapTolerance",
    "coincident_length",
    "exact_area_centroid",
    "exact_overlap",
    "size_of",
]

EPS = float(np.finfo(float).eps)


def size_of(*polygons: NDArray) -> float:
    """Largest extent (m) of the union of the polygons' bounding boxes."""
    v = np.concatenate(polygons)
    return float(np.max(np.ptp(v, axis=0)))


# Every float is a rational with a power-of-two denominator, so all coordinates of a pair are integers
# times 1/D for one D. Points of O are kept as homogeneous integer triples (X, Y, W), W > 0, meaning
# (X/W, Y/W)/D: clipping then needs integer arithmetic only, and nothing is ever rounded.

Homogeneous = tuple[int, int, int]


def _integer_frame(*polygons: NDArray) -> tuple[int, list[list[Homogeneous]]]:
    ratios = [[float(c).as_integer_ratio() for c in v.ravel()] for v in polygons]
    D = max(d for r in ratios for _, d in r)
    out = []
    for r in ratios:
        ints = [n * (D // d) for n, d in r]
        out.append([(ints[2 * k], ints[2 * k + 1], 1) for k in range(len(ints) // 2)])
    return D, out


def _reduced(x: int, y: int, w: int) -> Homogeneous:
    if w < 0:
        x, y, w = -x, -y, -w
    g = math.gcd(math.gcd(x, y), w)
    return (x // g, y // g, w // g) if g > 1 else (x, y, w)


def _side(a: Homogeneous, b: Homogeneous, p: Homogeneous) -> int:
    """W_p times cross(b − a, p − a), for integer vertices a, b (W = 1): > 0 left of a→b."""
    ex, ey = b[0] - a[0], b[1] - a[1]
    return ex * (p[1] - a[1] * p[2]) - ey * (p[0] - a[0] * p[2])


def _clip(poly: list[Homogeneous], clipper: list[Homogeneous]) -> list[Homogeneous]:
    """Sutherland–Hodgman, exact: ``poly`` ∩ ``clipper`` (both convex, CCW); inside: cross(e, v − a) >= 0."""
    m = len(clipper)
    for k in range(m):
        if not poly:
            break
        a, b = clipper[k], clipper[(k + 1) % m]
        d = [_side(a, b, p) for p in poly]
        out: list[Homogeneous] = []
        n = len(poly)
        for i in range(n):
            j = (i + 1) % n
            if d[i] >= 0:
                out.append(poly[i])
            if (d[i] > 0 > d[j]) or (d[i] < 0 < d[j]):
                (x0, y0, w0), (x1, y1, w1) = poly[i], poly[j]
                out.append(_reduced(d[i] * x1 - d[j] * x0, d[i] * y1 - d[j] * y0, d[i] * w1 - d[j] * w0))
        poly = out
    # Drop repeated points (a vertex on a clipping line comes out twice) and points on straight runs.
    clean: list[Homogeneous] = []
    for p in poly:
        if not clean or p != clean[-1]:
            clean.append(p)
    while len(clean) > 1 and clean[0] == clean[-1]:
        clean.pop()
    k = 0
    while len(clean) >= 3 and k < len(clean):
        a, p, b = clean[k - 1], clean[k], clean[(k + 1) % len(clean)]
        ax, ay, aw = a
        px, py, pw = p
        bx, by, bw = b
        # cross(p − a, b − p) with the three weights cleared (all positive): zero on a straight run.
        turn = (px * aw - ax * pw) * (by * pw - py * bw) - (py * aw - ay * pw) * (bx * pw - px * bw)
        if turn == 0:
            del clean[k]
            k = max(k - 1, 0)
        else:
            k += 1
    return clean


def _area_centroid(poly: list[Homogeneous]) -> tuple[Fraction, Fraction, Fraction]:
    """2·area, and the centroid's x and y, of a polygon of homogeneous points (integer frame units)."""
    n = len(poly)
    twice = sx = sy = Fraction(0)
    for k in range(n):
        (x0, y0, w0), (x1, y1, w1) = poly[k], poly[(k + 1) % n]
        w = w0 * w1
        c = Fraction(x0 * y1 - x1 * y0, w)
        twice += c
        sx += Fraction(x0 * w1 + x1 * w0, w) * c
        sy += Fraction(y0 * w1 + y1 * w0, w) * c
    if twice == 0:
        return twice, Fraction(0), Fraction(0)
    return twice, sx / (3 * twice), sy / (3 * twice)


def _on_edges(p: Homogeneous, poly: list[Homogeneous]) -> list[int]:
    """Indices of the edges of ``poly`` that contain the point ``p`` (exact)."""
    n = len(poly)
    out = []
    for k in range(n):
        a, b = poly[k], poly[(k + 1) % n]
        if _side(a, b, p) != 0:
            continue
        ex, ey = b[0] - a[0], b[1] - a[1]
        along = (p[0] - a[0] * p[2]) * ex + (p[1] - a[1] * p[2]) * ey
        if 0 <= along <= p[2] * (ex * ex + ey * ey):
            out.append(k)
    return out


@dataclass(frozen=True)
class ExactOverlap:
    """O = P ∩ Q in exact arithmetic (see `exact_overlap`); lengths in m.

    Attributes
    ----------
    area : float
        Area of O (m²), the exact value rounded once.
    centroid : ndarray, shape (2,)
        Centroid of O (m), rounded once.
    chord : ndarray, shape (2,)
        The chord of docs/design.md §3: the sum of the edges of O that lie on P's outline (m), rounded once.
    reverse_chord : ndarray, shape (2,)
        The chord of the pair taken as (Q, P): the edges of O on Q's outline. It is −chord unless O has
        edges on both outlines (collinear, same direction) that do not cancel: then the normals of the
        two orders are not opposite, by the rule of docs/design.md §3.
    perimeter : float
        Perimeter of O (m).
    inverse_sines : list of float
        For every vertex of O on both outlines that is not a vertex of both polygons, the largest
        1/|sin θ| over the non-parallel pairs of an edge of P and an edge of Q through it (θ: their
        angle): the points a floating-point clipper has to compute, and how ill-conditioned each is.
    centroid_gap : float
        |centroid(Q) − centroid(P)| (m), which orients the fallback normal.
    vertices : ndarray, shape (k, 2)
        Vertices of O (m), counter-clockwise, rounded.
    near_edges, near_reverse_edges : list of ndarray, shape (2,)
        The edges of O (m) that lie on Q's outline only (P's only, for the reverse) but within
        ``coincident`` of the line of a same-way edge of P (of Q): edges that a perturbation of that size
        makes shared, so that docs/design.md §3 counts them in the chord (reverse chord) too. Empty when
        ``coincident`` is 0.
    """

    area: float
    centroid: NDArray
    chord: NDArray
    reverse_chord: NDArray
    perimeter: float
    inverse_sines: list[float]
    centroid_gap: float
    vertices: NDArray
    near_edges: list[NDArray]
    near_reverse_edges: list[NDArray]


def exact_area_centroid(P: NDArray) -> tuple[float, NDArray]:
    """Area (m²) and centroid (m) of one float polygon, exact, rounded once."""
    D, (p,) = _integer_frame(P)
    twice, cx, cy = _area_centroid(p)
    return float(twice / 2 / D / D), np.array([float(cx / D), float(cy / D)])


def exact_overlap(P: NDArray, Q: NDArray, coincident: float = 0.0) -> ExactOverlap | None:
    """Exact intersection of two convex CCW float polygons; None if the area is exactly 0 (touching).

    The vertices are taken as the exact rationals the floats are; every operation after that is exact,
    so the only rounding in the result is the final conversion of each number to a float.
    ``coincident`` (m): the distance within which edges may count as shared (``near_edges``).
    """
    D, (p, q) = _integer_frame(P, Q)
    o = _clip(p, q)
    if len(o) < 3:
        return None
    twice, cx, cy = _area_centroid(o)
    if twice <= 0:
        return None
    n = len(o)
    chord_x = chord_y = reverse_x = reverse_y = Fraction(0)
    perimeter = 0.0
    inverse_sines = []
    on_p = [set(_on_edges(v, p)) for v in o]
    on_q = [set(_on_edges(v, q)) for v in o]
    p_set, q_set = set(p), set(q)
    xy = [(Fraction(x, w * D), Fraction(y, w * D)) for x, y, w in o]
    near_edges, near_reverse_edges = [], []
    for k in range(n):
        (ax, ay), (bx, by) = xy[k], xy[(k + 1) % n]
        perimeter += math.hypot(float(bx - ax), float(by - ay))
        edge_on_p = bool(on_p[k] & on_p[(k + 1) % n])
        edge_on_q = bool(on_q[k] & on_q[(k + 1) % n])
        if edge_on_p:
            chord_x += bx - ax
            chord_y += by - ay
        if edge_on_q:
            reverse_x += bx - ax
            reverse_y += by - ay
        if edge_on_q and not edge_on_p and _near_outline((ax, ay), (bx, by), P, coincident):
            near_edges.append(np.array([float(bx - ax), float(by - ay)]))
        if edge_on_p and not edge_on_q and _near_outline((ax, ay), (bx, by), Q, coincident):
            near_reverse_edges.append(np.array([float(bx - ax), float(by - ay)]))
        if on_p[k] and on_q[k] and not (o[k] in p_set and o[k] in q_set):
            worst = 0.0
            for i in on_p[k]:
                ex, ey = p[(i + 1) % len(p)][0] - p[i][0], p[(i + 1) % len(p)][1] - p[i][1]
                for j in on_q[k]:
                    fx, fy = q[(j + 1) % len(q)][0] - q[j][0], q[(j + 1) % len(q)][1] - q[j][1]
                    c = ex * fy - ey * fx
                    if c != 0:
                        # In integer frame units, which can overflow a float: the ratio first.
                        inverse2 = Fraction((ex * ex + ey * ey) * (fx * fx + fy * fy), c * c)
                        worst = max(worst, math.sqrt(float(inverse2)) if inverse2 < 1e300 else math.inf)
            if worst > 0.0:
                inverse_sines.append(worst)
    _, gpx, gpy = _area_centroid(p)
    _, gqx, gqy = _area_centroid(q)
    return ExactOverlap(
        area=float(twice / 2 / D / D),
        centroid=np.array([float(cx / D), float(cy / D)]),
        chord=np.array([float(chord_x), float(chord_y)]),
        reverse_chord=np.array([float(reverse_x), float(reverse_y)]),
        perimeter=perimeter,
        inverse_sines=inverse_sines,
        centroid_gap=math.hypot(float((gqx - gpx) / D), float((gqy - gpy) / D)),
        vertices=np.array([[float(x), float(y)] for x, y in xy]),
        near_edges=near_edges,
        near_reverse_edges=near_reverse_edges,
    )


def _near_outline(a: tuple, b: tuple, V: NDArray, distance: float) -> bool:
    """Whether the segment a→b (exact, m) runs within ``distance`` of the line of an edge of V that points
    the same way (both ends within it; exact arithmetic)."""
    if distance <= 0.0:
        return False
    d2 = Fraction(distance) ** 2
    n = len(V)
    ends = np.array([[float(a[0]), float(a[1])], [float(b[0]), float(b[1])]])
    for i in range(n):
        # A float screen first (generous: rounding of the screen is far below 2x), then the exact test.
        e = V[(i + 1) % n] - V[i]
        rel = ends - V[i]
        if e @ (ends[1] - ends[0]) <= 0.0 or np.any(
            np.abs(e[0] * rel[:, 1] - e[1] * rel[:, 0]) > 2.0 * distance * np.hypot(*e)
        ):
            continue
        px, py = (Fraction(c) for c in V[i])
        ex, ey = Fraction(V[(i + 1) % n][0]) - px, Fraction(V[(i + 1) % n][1]) - py
        if ex * (b[0] - a[0]) + ey * (b[1] - a[1]) <= 0:
            continue
        f2 = ex * ex + ey * ey
        if all((ex * (y - py) - ey * (x - px)) ** 2 <= d2 * f2 for x, y in (a, b)):
            return True
    return False


@dataclass(frozen=True)
class OverlapTolerance:
    """Rounding-error bounds of a floating-point clipper on one pair (validation/test_clipping.py: why).

    With s the pair's size, L_O the perimeter of O, A its area and sin θ_X the crossing sines,
    κ_A = s·L_O (m²) and

    - area: |ΔA| <= C·ε·κ_A,
    - force point: |ΔS| <= C·ε·s·κ_A / A,
    - chord: |Δc| <= C·ε·s·(n_O + Σ_X 1/|sin θ_X|), n_O the vertex count of O,

    ε being the relative size of the rounding or input perturbation (machine ε for rounding alone). A
    crossing at a small angle θ is uncertain along the two lines by ~ε·s/sin θ, which moves the chord's
    ends but not the area of a contour that uses each crossing once.
    """

    area: float
    centroid: float
    chord: float
    kappa: float

    @classmethod
    def of(cls, exact: ExactOverlap, size: float, C: float, eps: float = EPS) -> OverlapTolerance:
        crossings = sum(exact.inverse_sines)
        kappa = size * exact.perimeter
        return cls(
            area=C * eps * kappa,
            centroid=C * eps * size * kappa / exact.area,
            chord=C * eps * size * (len(exact.vertices) + crossings),
            kappa=kappa,
        )


def coincident_length(P: NDArray, Q: NDArray, distance: float) -> float:
    """Total length (m) over which an edge of P and an edge of Q run within ``distance`` of each other.

    Exactly collinear pairs (the tie that the clippers handle exactly) are not counted: this measures
    the edges that are collinear only to within rounding, where a floating-point clipper has to decide
    inside or outside from distances that are all rounding noise. A classification, computed in floats
    relative to P's first vertex (exactness is tested exactly); ``distance`` should be well above the
    rounding of the test (ε·size).
    """
    origin = P[0]
    a, c = P - origin, Q - origin
    e, f = np.roll(a, -1, axis=0) - a, np.roll(c, -1, axis=0) - c
    e2 = np.sum(e * e, axis=1)[:, None]
    rel = c[None, :, :] - a[:, None, :]  # (n, m, 2): c_j − a_i
    t_start = np.sum(rel * e[:, None, :], axis=2) / e2
    t_end = np.sum((rel + f[None]) * e[:, None, :], axis=2) / e2
    t0 = np.maximum(np.minimum(t_start, t_end), 0.0)
    t1 = np.minimum(np.maximum(t_start, t_end), 1.0)
    fn = np.stack([-f[:, 1], f[:, 0]], axis=1) / np.hypot(f[:, 0], f[:, 1])[:, None]
    near = t1 > t0
    for t in (t0, t1):
        end = t[:, :, None] * e[:, None, :] - rel  # a + t e − c
        near &= np.abs(np.sum(end * fn[None], axis=2)) <= distance
    if not near.any():
        return 0.0
    _, (p, q) = _integer_frame(P, Q)
    total = 0.0
    for i, j in zip(*np.nonzero(near), strict=True):
        pa, pb, qa, qb = p[i], p[(i + 1) % len(p)], q[j], q[(j + 1) % len(q)]
        if _side(pa, pb, qa) == 0 and _side(pa, pb, qb) == 0:
            continue  # exactly collinear: the clippers' tie, handled exactly
        total += float(t1[i, j] - t0[i, j]) * math.sqrt(float(e2[i, 0]))
    return total
