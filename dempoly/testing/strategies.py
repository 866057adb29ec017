"""Hypothesis strategies for convex polygons and polygon pairs (imports hypothesis: the ``test`` extra).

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
structural choices (kind, vertex count, scale, degeneracy) are hypothesis draws and shrink. The pairs are
checked against `dempoly.testing.exact` (validation/test_clipping.py).
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import assume
from hypothesis import strategies as st
from numpy.typing import NDArray
from scipy.spatial import ConvexHull

from dempoly.errors import InvalidPolygonError
from dempoly.geometry import regular_polygon, validate_polygon
from dempoly.testing.exact import size_of

__all__ = ["PAIR_KINDS", "POLYGON_KINDS", "convex_polygons", "polygon_pairs"]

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
