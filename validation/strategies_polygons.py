"""Hypothesis strategies for convex polygons and polygon pairs, and the exact oracle they are checked with.

Strategies
----------
`convex_polygons` draws valid convex polygons (they pass `dempoly.geometry.validate_polygon`) of sizes
from 1 µm to 10 cm, generic and near-degenerate: regular n-gons (3 to 64 vertices), hulls of random
points, boxes, needles of aspect ratio up to 10⁴, and polygons with a corner cut off by a tiny edge
(down to 1e-11 of the size) or an edge split by an almost collinear vertex (bulging out by down to
1e-11 of the edge). "Near-degenerate" means close to, but not beyond, what `validate_polygon` accepts
(its collinearity threshold is 1e-12 relative).

`polygon_pairs` draws pairs (P, Q, kind) of the configurations in which clipping goes wrong if it goes
wrong at all: generic overlaps, thin slivers (a corner or face pressed in by 1e-12 to 1e-1 of the size),
a shared vertex, a shared edge (overlapping or touching), exactly collinear partial edges (boxes), the
same boxes turned (collinear to within rounding: a tilted stack of flush squares), one polygon inside the
other, concentric copies (identical, turned by 1e-16 rad to a generic angle, scaled).

Bulk randomness (hull points) comes from a drawn seed, so that every example is reproducible; the
structural choices (kind, vertex count, scale, degeneracy) are hypothesis draws and shrink.

Exact oracle
------------
`exact_overlap` intersects the two float polygons exactly, in rational arithmetic (Python fractions):
area, centroid and chord of O = P ∩ Q carry no rounding at all, whatever the configuration. It also
returns what the rounding error of a floating-point clipper depends on: the crossing points of the two
outlines with the sine of their crossing angle, and the perimeter of O (see `OverlapTolerance`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
from hypothesis import assume
from hypothesis import strategies as st
from numpy.typing import NDArray
from scipy.spatial import ConvexHull

from dempoly.errors import InvalidPolygonError
from dempoly.geometry import regular_polygon, validate_polygon

__all__ = [
    "EPS",
    "PAIR_KINDS",
    "POLYGON_KINDS",
    "ExactOverlap",
    "OverlapTolerance",
    "convex_polygons",
    "exact_area_centroid",
    "exact_overlap",
    "polygon_pairs",
    "size_of",
]

EPS = float(np.finfo(float).eps)
POLYGON_KINDS = ("regular", "hull", "box", "needle")
PAIR_KINDS = (
    "random",
    "sliver",
    "shared-vertex",
    "shared-edge-inside",
    "shared-edge-outside",
    "collinear-boxes",
    "flush-boxes",
    "inside",
    "concentric",
    "identical",
)


def size_of(*polygons: NDArray) -> float:
    """Largest extent (m) of the union of the polygons' bounding boxes."""
    v = np.concatenate(polygons)
    return float(np.max(np.ptp(v, axis=0)))


def _rotation(angle: float) -> NDArray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def _cut_corner(v: NDArray, k: int, fraction: float) -> NDArray:
    """Replace vertex k by two points ``fraction`` of the way along its edges: a tiny new edge."""
    n = len(v)
    a, p, b = v[(k - 1) % n], v[k], v[(k + 1) % n]
    cut = [p + fraction * (a - p), p + fraction * (b - p)]
    return np.concatenate([v[:k], cut, v[k + 1 :]])


def _bulge(v: NDArray, k: int, height: float) -> NDArray:
    """Insert a vertex at the middle of edge k, pushed out by ``height`` times the edge length."""
    n = len(v)
    a, b = v[k], v[(k + 1) % n]
    e = b - a
    outward = np.array([e[1], -e[0]])  # a CCW polygon's interior is on the left of each edge
    return np.insert(v, k + 1, 0.5 * (a + b) + height * outward, axis=0)


@st.composite
def convex_polygons(draw, near_degenerate: bool = True, max_vertices: int = 64) -> NDArray:
    """A valid convex polygon (n, 2), counter-clockwise, centred within its size of the origin (m)."""
    kind = draw(st.sampled_from(POLYGON_KINDS))
    size = 10.0 ** draw(st.floats(-6.0, -1.0))
    angle = draw(st.floats(0.0, 2.0 * math.pi))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    if kind == "regular":
        n = draw(st.integers(3, 16) | st.sampled_from([24, 32, max_vertices]))
        v = regular_polygon(n, 0.5 * size, angle)
    elif kind == "hull":
        points = rng.normal(size=(draw(st.integers(4, 20)), 2)) * rng.uniform(0.2, 1.0, 2)
        v = points[ConvexHull(points).vertices]
        v = (v - v.mean(axis=0)) @ _rotation(angle).T * (size / np.max(np.ptp(v, axis=0)))
    elif kind == "box":
        aspect = draw(st.floats(0.1, 10.0))
        w, h = 0.5 * size, 0.5 * size / aspect
        v = np.array([[-w, -h], [w, -h], [w, h], [-w, h]])
        if draw(st.booleans()):
            v = v @ _rotation(angle).T
    else:  # a needle: a box or an n-gon squashed to aspect ratio up to 1e4, then turned
        aspect = 10.0 ** draw(st.floats(1.0, 4.0))
        n = draw(st.sampled_from([4, 6, 8, 12]))
        v = regular_polygon(n, 0.5 * size, math.pi / n) * [1.0, 1.0 / aspect]
        v = v @ _rotation(angle).T
    if near_degenerate and draw(st.integers(0, 3)) == 0:
        k = draw(st.integers(0, len(v) - 1))
        if draw(st.booleans()):
            v = _cut_corner(v, k, 10.0 ** draw(st.floats(-11.0, -2.0)))
        else:
            v = _bulge(v, k, 10.0 ** draw(st.floats(-11.0, -3.0)))
    v = v + size * np.array([draw(st.floats(-1.0, 1.0)), draw(st.floats(-1.0, 1.0))])
    if len(v) > max_vertices:
        v = v[:: math.ceil(len(v) / max_vertices)]
    try:
        return validate_polygon(v)
    except InvalidPolygonError:
        assume(False)


def _support(v: NDArray, u: NDArray) -> float:
    return float(np.max(v @ u))


def _cap(a: NDArray, b: NDArray, height: float, k: int) -> NDArray:
    """A convex polygon a, b, then k points on an arc bulging ``height``·|b − a| to the left of a→b."""
    e = b - a
    left = np.array([-e[1], e[0]])
    tau = np.linspace(1.0, 0.0, k + 2)[1:-1]
    arc = a + tau[:, None] * e + (height * np.sin(np.pi * tau))[:, None] * left
    return np.vstack([a, b, arc])


@st.composite
def polygon_pairs(draw, max_vertices: int = 24) -> tuple[NDArray, NDArray, str]:
    """A pair (P, Q, kind) of valid convex polygons (m) in one of the configurations of `PAIR_KINDS`."""
    kind = draw(st.sampled_from(PAIR_KINDS))
    P = draw(convex_polygons(max_vertices=max_vertices))
    s = size_of(P)
    if kind in ("random", "sliver"):
        Q = draw(convex_polygons(max_vertices=max_vertices))
        Q = Q - Q.mean(axis=0) + P.mean(axis=0)
        phi = draw(st.floats(0.0, 2.0 * math.pi))
        u = np.array([math.cos(phi), math.sin(phi)])
        # Offset along u that makes the supports along u just touch: Q's back face on P's front face.
        touch = _support(P, u) + _support(Q, -u)
        depth = (
            touch * draw(st.floats(0.0, 1.0))
            if kind == "random"
            else touch * 10.0 ** draw(st.floats(-12.0, -1.0)) * draw(st.sampled_from([1.0, 1.0, 1.0, -1.0]))
        )
        Q = Q + (touch - depth) * u
    elif kind == "shared-vertex":
        Q = draw(convex_polygons(max_vertices=max_vertices))
        j = draw(st.integers(0, len(Q) - 1))
        k = draw(st.integers(0, len(P) - 1))
        # Turn Q about its vertex j, then move that vertex onto P[k]: 0 + P[k] is exact.
        Q = (Q - Q[j]) @ _rotation(draw(st.floats(0.0, 2.0 * math.pi))).T
        Q = Q - Q[j] + P[k]
    elif kind in ("shared-edge-inside", "shared-edge-outside"):
        k = draw(st.integers(0, len(P) - 1))
        a, b = P[k], P[(k + 1) % len(P)]
        if kind == "shared-edge-outside":
            a, b = b, a  # the left of b→a is P's outside: the polygons touch along the edge
        Q = _cap(a, b, draw(st.floats(0.01, 2.0)), draw(st.integers(1, 8)))
    elif kind in ("collinear-boxes", "flush-boxes"):
        # Boxes on shared coordinate lines: exactly collinear partial edges; "flush-boxes" turns both by
        # the same generic angle, so that the shared lines are collinear only to within rounding (a
        # tilted stack of flush squares).
        x = sorted(draw(st.lists(st.integers(-8, 8), min_size=4, max_size=4, unique=True)))
        y = sorted(draw(st.lists(st.integers(-8, 8), min_size=3, max_size=3, unique=True)))
        unit = s / 8.0
        px0, px1, qx0, qx1 = draw(st.permutations(x))
        px0, px1, qx0, qx1 = min(px0, px1), max(px0, px1), min(qx0, qx1), max(qx0, qx1)
        P = np.array([[px0, y[0]], [px1, y[0]], [px1, y[1]], [px0, y[1]]], dtype=float) * unit
        qy = (y[1], y[2]) if draw(st.booleans()) else (y[0], y[2])
        Q = np.array([[qx0, qy[0]], [qx1, qy[0]], [qx1, qy[1]], [qx0, qy[1]]], dtype=float) * unit
        if kind == "flush-boxes":
            turn = _rotation(draw(st.floats(0.0, 2.0 * math.pi))).T
            P, Q = P @ turn, Q @ turn
    elif kind == "inside":
        # Scaled about an interior point (a random convex combination of the vertices) by f or 1 - f:
        # from a copy a hair inside P to a speck.
        weights = np.random.default_rng(draw(st.integers(0, 2**32 - 1))).dirichlet(np.ones(len(P)))
        c = weights @ P
        f = 1.0 - 10.0 ** draw(st.floats(-12.0, -0.01))
        Q = c + f * (P - c) if draw(st.booleans()) else c + (1.0 - f) * (P - c)
    elif kind == "concentric":
        g = P.mean(axis=0)
        phi = draw(st.sampled_from([0.0, 1.0]) | st.floats(-16.0, -1.0).map(lambda e: 10.0**e))
        phi *= draw(st.sampled_from([1.0, -1.0, math.pi]))
        scale = draw(st.sampled_from([1.0]) | st.floats(0.3, 3.0))
        Q = g + scale * (P - g) @ _rotation(phi).T
    else:  # identical
        Q = P.copy()
    try:
        Q = validate_polygon(Q)
    except InvalidPolygonError:
        assume(False)
    if draw(st.booleans()):
        P, Q = Q, P
    return P, Q, kind


# ---------------------------------------------------------------------------------------------------------
# The exact oracle
# ---------------------------------------------------------------------------------------------------------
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
    """Rounding-error bounds of a floating-point clipper on one pair (derivation in test_clipping.py).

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
