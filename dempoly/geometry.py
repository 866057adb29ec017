"""Convex polygons: construction, checks, area, centroid and second moment of area.

Vertices are ``(n, 2)`` float arrays in metres, counter-clockwise (docs/design.md §2). A body's
polygon is stored in its body frame, whose origin is the polygon's centroid; world vertices are
``R(angle) @ body_vertex + position``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dempoly.errors import InvalidPolygonError

__all__ = [
    "InvalidPolygonError",
    "regular_polygon",
    "polygon_area",
    "polygon_centroid",
    "polygon_second_moment",
    "validate_polygon",
    "to_body_frame",
    "world_vertices",
    "bounding_radius",
]

# Relative size below which a cross product counts as zero (collinear vertices): a few hundred
# ulps of the squared polygon size, far below any real corner yet above rounding noise.
_COLLINEAR_RTOL = 1e-12


def regular_polygon(n: int, radius: float, angle: float = 0.0) -> NDArray[np.float64]:
    """Vertices of a regular n-gon about the origin, counter-clockwise.

    Parameters
    ----------
    n : int
        Number of vertices (>= 3).
    radius : float
        Circumradius in m (distance from the centre to each vertex).
    angle : float
        Polar angle of the first vertex in rad.

    Returns
    -------
    ndarray, shape (n, 2)
        Vertex ``k`` at polar angle ``angle + 2 pi k / n``; the centroid is the origin.
    """
    if int(n) != n or n < 3:
        raise InvalidPolygonError(f"a regular polygon needs an integer n >= 3 vertices, got n={n!r}")
    if not np.isfinite(radius) or radius <= 0:
        raise InvalidPolygonError(f"radius must be a positive finite length in m, got {radius!r}")
    phi = angle + 2.0 * np.pi * np.arange(int(n)) / int(n)
    return radius * np.column_stack((np.cos(phi), np.sin(phi)))


def _cross_terms(v: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
    w = np.roll(v, -1, axis=0)
    return w, v[:, 0] * w[:, 1] - w[:, 0] * v[:, 1]


def polygon_area(vertices: ArrayLike) -> float:
    """Signed area in m² by the shoelace formula (positive for counter-clockwise order)."""
    v = np.asarray(vertices, dtype=float)
    return 0.5 * float(np.sum(_cross_terms(v)[1]))


def polygon_centroid(vertices: ArrayLike) -> NDArray[np.float64]:
    """Area centroid (m) of a simple polygon, computed relative to its first vertex for precision."""
    v = np.asarray(vertices, dtype=float)
    origin = v[0]
    u = v - origin
    w, c = _cross_terms(u)
    area = 0.5 * np.sum(c)
    return origin + np.sum((u + w) * c[:, None], axis=0) / (6.0 * area)


def polygon_second_moment(vertices: ArrayLike) -> float:
    """Polar second moment of area ∫ r² dA (m⁴) about the polygon's centroid.

    Multiply by density and thickness for the moment of inertia (docs/design.md §1).
    """
    v = np.asarray(vertices, dtype=float)
    u = v - polygon_centroid(v)
    w, c = _cross_terms(u)
    jxx = np.sum(c * (u[:, 1] ** 2 + u[:, 1] * w[:, 1] + w[:, 1] ** 2)) / 12.0
    jyy = np.sum(c * (u[:, 0] ** 2 + u[:, 0] * w[:, 0] + w[:, 0] ** 2)) / 12.0
    return float(abs(jxx + jyy))


def validate_polygon(vertices: ArrayLike) -> NDArray[np.float64]:
    """Check that ``vertices`` form a convex, non-degenerate polygon and return them counter-clockwise.

    Raises
    ------
    InvalidPolygonError
        For the wrong shape, fewer than 3 vertices, non-finite values, repeated vertices,
        collinear vertices, zero area, or a non-convex or self-intersecting outline. The message
        names the vertex and what to change.
    """
    v = as_coordinates("vertices", vertices, InvalidPolygonError)
    if v.ndim != 2 or v.shape[1] != 2:
        raise InvalidPolygonError(f"vertices must be an (n, 2) array of x, y in m, got shape {v.shape}")
    n = len(v)
    if n < 3:
        raise InvalidPolygonError(f"a polygon needs at least 3 vertices, got {n}")
    bad = np.flatnonzero(~np.isfinite(v).all(axis=1))
    if bad.size:
        raise InvalidPolygonError(f"vertex {bad[0]} is not finite: {v[bad[0]].tolist()}")
    scale = float(np.max(np.ptp(v, axis=0)))
    if scale == 0.0:
        raise InvalidPolygonError("all vertices coincide: the polygon has zero size")
    edges = np.roll(v, -1, axis=0) - v
    lengths = np.hypot(edges[:, 0], edges[:, 1])
    short = np.flatnonzero(lengths <= 1e-14 * scale)
    if short.size:
        k = short[0]
        raise InvalidPolygonError(
            f"vertex {(k + 1) % n} repeats vertex {k} ({v[k].tolist()}): remove the duplicate"
        )
    given = v

    def shape_error(message: str) -> InvalidPolygonError:
        # A crossing outline (a bowtie) also fails the area, collinearity or convexity tests, with a
        # message that would mislead; it is looked for only on these failure paths (O(n²)).
        crossing = _self_crossing(given)
        if crossing is None:
            return InvalidPolygonError(message)
        a, b = crossing
        return InvalidPolygonError(
            f"the outline crosses itself (self-intersecting): edge {a} (vertex {a} to {(a + 1) % n}) "
            f"crosses edge {b} (vertex {b} to {(b + 1) % n}); order the vertices around the polygon"
        )

    area = polygon_area(v)
    if abs(area) <= _COLLINEAR_RTOL * scale**2:
        raise shape_error(f"the polygon has zero area ({area:g} m²): its vertices are collinear")
    if area < 0:
        v = v[::-1].copy()
        edges = np.roll(v, -1, axis=0) - v
    prev = np.roll(edges, 1, axis=0)
    turn = prev[:, 0] * edges[:, 1] - prev[:, 1] * edges[:, 0]
    flat = np.flatnonzero(np.abs(turn) <= _COLLINEAR_RTOL * scale**2)
    if flat.size:
        raise shape_error(
            f"vertex {flat[0]} ({v[flat[0]].tolist()}) is collinear with its neighbours: remove it"
        )
    concave = np.flatnonzero(turn < 0)
    if concave.size:
        raise shape_error(
            f"the polygon is not convex at vertex {concave[0]} ({v[concave[0]].tolist()}): "
            "dempoly models convex particles only; split the shape into convex pieces"
        )
    # Convex turns everywhere can still wind around twice (a pentagram); the total turning must be 2 pi.
    heading = np.arctan2(edges[:, 1], edges[:, 0])
    total_turn = np.sum(np.mod(np.diff(np.append(heading, heading[0])), 2.0 * np.pi))
    if total_turn > 2.0 * np.pi * 1.5:
        raise shape_error("the outline winds around more than once (self-intersecting)")
    return v


def _self_crossing(v: NDArray[np.float64]) -> tuple[int, int] | None:
    """The first pair of non-adjacent edges that properly cross (a bowtie), or None.

    O(n²), on arrays: polygons of particles have tens of vertices at most.
    """
    n = len(v)
    if n < 4:
        return None
    p, d = v, np.roll(v, -1, axis=0) - v
    a, b = np.triu_indices(n, k=2)
    keep = (b - a) % n != n - 1  # the last and the first edge share a vertex
    a, b = a[keep], b[keep]
    denom = d[a, 0] * d[b, 1] - d[a, 1] * d[b, 0]
    w = p[b] - p[a]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (w[:, 0] * d[b, 1] - w[:, 1] * d[b, 0]) / denom
        t = (w[:, 0] * d[a, 1] - w[:, 1] * d[a, 0]) / denom
    hit = np.flatnonzero((denom != 0) & (s > 0) & (s < 1) & (t > 0) & (t < 1))
    return (int(a[hit[0]]), int(b[hit[0]])) if hit.size else None


def as_coordinates(name: str, value: ArrayLike, error: type[Exception]) -> NDArray[np.float64]:
    """``value`` as a float array (a copy), refusing what only looks numeric.

    Text (``"1.0"``), booleans, None and ragged nesting are refused with ``error`` naming ``name``,
    rather than converted: ``np.array(["1", "2"], dtype=float)`` would accept text silently.
    """
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError):
        raw = None
    if raw is None or raw.dtype.kind not in "iuf":
        what = "ragged or not numbers" if raw is None or raw.dtype.kind == "O" else f"of {raw.dtype} values"
        raise error(f"{name} must be numbers in m (an array of float), got {value!r}: {what}")
    return np.array(raw, dtype=float, copy=True)


def to_body_frame(vertices: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Validate a polygon and split it into body-frame vertices and the centroid (m)."""
    v = validate_polygon(vertices)
    c = polygon_centroid(v)
    return v - c, c


def world_vertices(body_vertices: ArrayLike, position: ArrayLike, angle: float) -> NDArray[np.float64]:
    """World-frame vertices ``R(angle) @ body_vertex + position`` (m)."""
    b = np.asarray(body_vertices, dtype=float)
    c, s = np.cos(angle), np.sin(angle)
    x = c * b[:, 0] - s * b[:, 1] + position[0]
    y = s * b[:, 0] + c * b[:, 1] + position[1]
    return np.column_stack((x, y))


def bounding_radius(body_vertices: ArrayLike) -> float:
    """Radius (m) of the smallest circle about the body-frame origin that holds the polygon."""
    b = np.asarray(body_vertices, dtype=float)
    return float(np.max(np.hypot(b[:, 0], b[:, 1])))
