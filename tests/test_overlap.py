"""Overlap geometry (docs/design.md §3; Matuttis & Luding §2, Fig. 1).

The reference `overlap` against hand-computed cases and shapely; `overlap_batch` against the reference.
"""

import numpy as np
import pytest
import shapely

from dempoly.errors import InvalidPolygonError
from dempoly.geometry import polygon_area, polygon_centroid, regular_polygon
from dempoly.overlap import CHORD_RTOL, Overlap, OverlapBatch, overlap, overlap_batch
from dempoly.testing.exact import exact_overlap
from dempoly.testing.polygons import pad, random_pairs, rect


def batch(pairs, fill=None):
    P, nP = pad([p for p, _ in pairs], fill)
    Q, nQ = pad([q for _, q in pairs], fill)
    return overlap_batch(P, nP, Q, nQ)


def size(poly):
    return float(np.max(np.ptp(poly, axis=0)))


def is_sliver(result, P, Q, fraction=1e-3):
    return result.area < fraction * min(polygon_area(P), polygon_area(Q))


def distance_to_outline(points, poly):
    """(k,) distances from points to the closed outline of poly."""
    a = poly
    e = np.roll(poly, -1, axis=0) - a
    rel = points[:, None, :] - a[None, :, :]
    t = np.clip(np.sum(rel * e, axis=2) / np.sum(e * e, axis=1), 0.0, 1.0)
    nearest = a[None] + t[:, :, None] * e[None]
    return np.min(np.hypot(*(points[:, None, :] - nearest).transpose(2, 0, 1)), axis=1)


# ---------------------------------------------------------------------------------------------------------
# Hand-computed cases
# ---------------------------------------------------------------------------------------------------------


def test_axis_aligned_squares_overlap_in_known_rectangle():
    # Q reaches into P's right face: O = [0.75, 1] x [0.25, 0.75] (in mm, shifted in the world).
    mm, shift = 1e-3, np.array([0.4, -1.3])
    P = rect(0.0, 0.0, 1.0, 1.0) * mm + shift
    Q = rect(0.75, 0.25, 2.0, 0.75) * mm + shift
    o = overlap(P, Q)
    assert isinstance(o, Overlap)
    assert o.area == pytest.approx(0.125 * mm**2, rel=1e-12)
    np.testing.assert_allclose(o.centroid, np.array([0.875, 0.5]) * mm + shift, rtol=0, atol=1e-15)
    np.testing.assert_allclose(o.normal, [1.0, 0.0], atol=1e-12)
    # P's right edge crosses Q's bottom and top edges.
    np.testing.assert_allclose(o.points, np.array([[1.0, 0.25], [1.0, 0.75]]) * mm + shift, atol=1e-15)
    np.testing.assert_allclose(o.chord, [0.0, 0.5 * mm], atol=1e-15)
    assert polygon_area(o.polygon) == pytest.approx(o.area, rel=1e-12)

    back = overlap(Q, P)
    assert back.area == pytest.approx(o.area, rel=1e-12)
    np.testing.assert_allclose(back.normal, [-1.0, 0.0], atol=1e-12)

    b = batch([(P, Q), (Q, P)])
    np.testing.assert_allclose(b.area, [o.area, o.area], rtol=1e-12)
    np.testing.assert_allclose(b.centroid, [o.centroid, o.centroid], rtol=0, atol=1e-15)
    np.testing.assert_allclose(b.normal, [[1.0, 0.0], [-1.0, 0.0]], atol=1e-12)
    assert b.hit.tolist() == [True, True]


@pytest.mark.parametrize("delta", [1e-6, 1e-5, 1e-4])
def test_square_corner_first_into_face_gives_delta_squared(delta):
    # A square standing on a corner (a 45° diamond), pressed delta into the flat top face y = 0 of Q.
    h = 0.5e-3
    P = np.array([[0.0, -delta], [h, h - delta], [0.0, 2 * h - delta], [-h, h - delta]])
    Q = rect(-2e-3, -1e-3, 2e-3, 0.0)
    o = overlap(P, Q)
    assert o.area == pytest.approx(delta**2, rel=1e-9)
    np.testing.assert_allclose(o.centroid, [0.0, -delta / 3], rtol=0, atol=1e-9 * delta)
    np.testing.assert_allclose(o.normal, [0.0, -1.0], atol=1e-12)
    np.testing.assert_allclose(o.points, [[-delta, 0.0], [delta, 0.0]], rtol=0, atol=1e-9 * delta)
    b = batch([(P, Q)])
    assert b.area[0] == pytest.approx(delta**2, rel=1e-9)
    np.testing.assert_allclose(b.normal[0], [0.0, -1.0], atol=1e-12)


@pytest.mark.parametrize("theta", [1e-13, 1e-12, 1e-11, 1e-10, 1e-9])
def test_shallow_crossing_of_side_by_side_squares(theta):
    # Two squares 1 mm across (side a = 0.707 mm) side by side, overlapping by 1e-6 a, the right one turned
    # by theta about its top-left corner: its top and bottom edges cross P's at the angle theta. Each
    # crossing computed once from one polygon's clip keeps the error at the inherent eps*s*L_O however
    # small theta (a crossing computed twice put the area off by half: 7.5e-13 for 5.0e-13 m^2).
    P = regular_polygon(4, 0.5e-3, np.pi / 4)
    a = float(np.ptp(P[:, 0]))
    Q = P + [a * (1.0 - 1e-6), 0.0]
    c, s = np.cos(theta), np.sin(theta)
    Q = (Q - Q[1]) @ np.array([[c, -s], [s, c]]).T + Q[1]
    exact = exact_overlap(P, Q)
    assert exact.area == pytest.approx(5.0e-13, rel=1e-3)
    inherent = 8.0 * np.finfo(float).eps * size(np.vstack([P, Q])) * exact.perimeter
    for first, second in ((P, Q), (Q, P)):
        o = overlap(first, second)
        assert abs(o.area - exact.area) <= inherent
        assert abs(batch([(first, second)]).area[0] - exact.area) <= inherent


@pytest.mark.parametrize("swap", [False, True])
def test_one_inside_the_other_falls_back_to_centroid_direction(swap):
    big = rect(0.0, 0.0, 4.0, 2.0)
    small = regular_polygon(6, 0.5, 0.2) + [3.0, 1.2]
    P, Q = (small, big) if swap else (big, small)
    o = overlap(P, Q)
    assert o.area == pytest.approx(polygon_area(small), rel=1e-12)
    np.testing.assert_allclose(o.centroid, polygon_centroid(small), atol=1e-12)
    direction = polygon_centroid(Q) - polygon_centroid(P)
    np.testing.assert_allclose(o.normal, direction / np.linalg.norm(direction), atol=1e-12)
    assert o.points.shape == (0, 2)
    assert np.linalg.norm(o.chord) <= CHORD_RTOL * 12.0
    b = batch([(P, Q)])
    np.testing.assert_allclose(b.normal[0], o.normal, atol=1e-12)
    assert b.area[0] == pytest.approx(o.area, rel=1e-12)


def test_polygon_with_itself_has_undefined_normal():
    P = regular_polygon(12, 0.5e-3, 0.1) + [0.2, 0.3]
    o = overlap(P, P)
    assert o.area == pytest.approx(polygon_area(P), rel=1e-12)
    np.testing.assert_allclose(o.centroid, polygon_centroid(P), rtol=0, atol=1e-15)
    assert np.isnan(o.normal).all()
    b = batch([(P, P)])
    assert b.hit[0]
    assert b.area[0] == pytest.approx(polygon_area(P), rel=1e-12)
    np.testing.assert_allclose(b.centroid[0], polygon_centroid(P), rtol=0, atol=1e-15)
    assert np.isnan(b.normal[0]).all()


def test_concentric_rotated_copy_has_undefined_normal():
    # A hexagon and its copy turned by 30°: six chord pieces cancel and the centroids coincide.
    P = regular_polygon(6, 1e-3, 0.0)
    Q = regular_polygon(6, 1e-3, np.pi / 6)
    o = overlap(P, Q)
    assert len(o.points) == 12
    assert np.isnan(o.normal).all()
    assert np.isnan(batch([(P, Q)]).normal[0]).all()


def test_disjoint_polygons_do_not_overlap():
    P = regular_polygon(5, 1e-3)
    Q = regular_polygon(7, 1e-3) + [2.5e-3, 0.1e-3]
    assert overlap(P, Q) is None
    # Boxes that overlap while the polygons do not: the bounding-box shortcut must not decide.
    R = rect(0.0, 0.0, 1.0, 1.0)
    S = np.array([[1.2, 0.9], [1.3, 1.3], [0.9, 1.2]])
    assert overlap(R, S) is None
    b = batch([(P, Q), (R, S)])
    assert b.hit.tolist() == [False, False]
    np.testing.assert_array_equal(b.area, 0.0)
    np.testing.assert_array_equal(b.normal, 0.0)


@pytest.mark.parametrize(
    "Q",
    [
        rect(0.0, 1.0, 1.0, 2.0),  # face to face, same extent
        rect(0.5, 1.0, 1.5, 2.0),  # face to face, shifted
        rect(1.0, 0.25, 2.0, 0.5),  # a shorter face against P's right face
        rect(1.0, 1.0, 2.0, 2.0),  # corner to corner
        np.array([[0.5, 1.0], [1.0, 1.5], [0.5, 2.0], [0.0, 1.5]]),  # a corner on P's top face
    ],
)
def test_exact_touching_is_no_contact(Q):
    P = rect(0.0, 0.0, 1.0, 1.0)
    assert overlap(P, Q) is None
    assert overlap(Q, P) is None
    b = batch([(P, Q), (Q, P)])
    assert b.hit.tolist() == [False, False]
    np.testing.assert_array_equal(b.area, 0.0)


@pytest.mark.parametrize(
    ("Q", "area", "centroid", "normal"),
    [
        # Bottom and top edges of the overlap lie on edges of both squares, pointing the same way.
        (rect(0.5, 0.0, 1.5, 1.0), 0.5, (0.75, 0.5), (1.0, 0.0)),
        # Left and right edges shared: a square reaching into a channel of the same width.
        (rect(0.0, 0.5, 1.0, 3.0), 0.5, (0.5, 0.75), (0.0, 1.0)),
        # A square pressed into a wall, sides flush with the wall's ends.
        (rect(0.0, -1.0, 1.0, 0.25), 0.25, (0.5, 0.125), (0.0, -1.0)),
    ],
)
def test_collinear_edges_count_once(Q, area, centroid, normal):
    P = rect(0.0, 0.0, 1.0, 1.0)
    o = overlap(P, Q)
    assert o.area == pytest.approx(area, rel=1e-14)
    np.testing.assert_allclose(o.centroid, centroid, atol=1e-14)
    np.testing.assert_allclose(o.normal, normal, atol=1e-14)
    b = batch([(P, Q), (Q, P)])
    np.testing.assert_allclose(b.area, [area, area], rtol=1e-14)
    np.testing.assert_allclose(b.centroid, [centroid, centroid], atol=1e-14)
    np.testing.assert_allclose(b.normal, [normal, -np.asarray(normal)], atol=1e-14)


# ---------------------------------------------------------------------------------------------------------
# Random convex polygons
# ---------------------------------------------------------------------------------------------------------


def test_random_overlaps_match_shapely():
    checked = 0
    for P, Q in random_pairs(seed=11, count=300, reach=1.5):
        o = overlap(P, Q)
        exact = shapely.Polygon(P).intersection(shapely.Polygon(Q))
        if o is None:
            assert exact.area <= 1e-15 * size(P) ** 2
            continue
        if is_sliver(o, P, Q):
            continue
        checked += 1
        assert o.area == pytest.approx(exact.area, rel=1e-9)
        np.testing.assert_allclose(
            o.centroid, [exact.centroid.x, exact.centroid.y], rtol=0, atol=1e-9 * size(P)
        )
        assert shapely.Polygon(o.polygon).area == pytest.approx(exact.area, rel=1e-9)
        assert polygon_area(o.polygon) > 0  # counter-clockwise
        assert np.linalg.norm(o.normal) == pytest.approx(1.0, rel=1e-12)
    assert checked > 150


def test_swapping_the_pair_flips_the_normal():
    checked = 0
    for P, Q in random_pairs(seed=12, count=200, reach=1.5):
        pq, qp = overlap(P, Q), overlap(Q, P)
        if pq is None or is_sliver(pq, P, Q):
            continue
        checked += 1
        assert qp.area == pytest.approx(pq.area, rel=1e-12)
        np.testing.assert_allclose(qp.centroid - pq.centroid, 0.0, atol=1e-12 * size(P))
        # The boundary of O is P's pieces inside Q and the chains of Q's outline between them, a closed loop:
        # the chords cancel.
        np.testing.assert_allclose(qp.chord, -pq.chord, atol=1e-12 * size(P))
        np.testing.assert_allclose(qp.normal, -pq.normal, atol=1e-9)
    assert checked > 100


def test_normal_is_perpendicular_to_the_chord_through_two_crossings():
    checked = 0
    for P, Q in random_pairs(seed=13, count=200, reach=1.5):
        o = overlap(P, Q)
        if o is None or is_sliver(o, P, Q) or len(o.points) != 2:
            continue
        checked += 1
        chord = o.points[1] - o.points[0]  # X_b − X_a: leaving Q minus entering Q along P's outline
        np.testing.assert_allclose(o.chord, chord, atol=1e-12 * size(P))
        assert abs(np.dot(o.normal, chord)) <= 1e-12 * np.linalg.norm(chord)
        # From P into Q: the normal points from P's centroid towards the overlap's side.
        assert np.dot(o.normal, o.centroid - polygon_centroid(P)) > 0
    assert checked > 100


def test_intersection_points_lie_on_both_outlines():
    checked = 0
    for P, Q in random_pairs(seed=14, count=200, reach=1.8):
        o = overlap(P, Q)
        if o is None:
            continue
        checked += len(o.points)
        origin = P[0]
        tol = 1e-12 * max(size(P), size(Q))
        assert np.all(distance_to_outline(o.points - origin, P - origin) <= tol)
        assert np.all(distance_to_outline(o.points - origin, Q - origin) <= tol)
        # Each crossing once.
        if len(o.points) > 1:
            gaps = np.hypot(*(o.points[:, None] - o.points[None]).transpose(2, 0, 1))
            assert np.all(gaps[~np.eye(len(o.points), dtype=bool)] > tol)
    assert checked > 200


# ---------------------------------------------------------------------------------------------------------
# overlap_batch against the reference
# ---------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("fill", [None, 0.0, np.nan])
def test_batch_matches_reference(fill):
    pairs = random_pairs(seed=21, count=400, reach=2.5)
    # Fixed cases with collinear edges and containment in the same batch, to mix the tie paths with padding.
    unit = rect(0.0, 0.0, 1.0, 1.0) * 1e-3
    pairs += [(unit, unit), (unit, rect(0.5, 0.0, 1.5, 1.0) * 1e-3), (unit, unit * 0.25 + 1e-4)]
    b = batch(pairs, fill)
    assert isinstance(b, OverlapBatch)
    K = len(pairs)
    assert b.area.shape == b.hit.shape == (K,)
    assert b.centroid.shape == b.normal.shape == b.chord.shape == (K, 2)
    misses = fallbacks = 0
    for k, (P, Q) in enumerate(pairs):
        o = overlap(P, Q)
        if o is None:
            misses += 1
            assert not b.hit[k]
            assert b.area[k] == 0.0
            continue
        assert b.hit[k]
        s = size(P)
        if is_sliver(o, P, Q):
            assert abs(b.area[k] - o.area) <= 1e-12 * s**2
            continue
        assert abs(b.area[k] - o.area) <= 1e-12 * o.area
        np.testing.assert_allclose(b.centroid[k], o.centroid, rtol=0, atol=1e-12 * s)
        np.testing.assert_allclose(b.chord[k], o.chord, rtol=0, atol=1e-12 * s)
        contained = np.linalg.norm(o.chord) <= CHORD_RTOL * 4 * s
        fallbacks += contained
        if np.isnan(o.normal).any():
            assert np.isnan(b.normal[k]).all()
        else:
            # The normal turns by (chord error) / |chord|: allow for short chords.
            scale = 1.0 if contained else max(1.0, s / np.linalg.norm(o.chord))
            np.testing.assert_allclose(b.normal[k], o.normal, rtol=0, atol=1e-12 * scale)
    assert 50 < misses < 300
    assert fallbacks >= 2


def test_batch_of_regular_12gons_matches_reference():
    # The heap's case: equal 1 mm 12-gons, no padding, generic orientations.
    rng = np.random.default_rng(22)
    r = 0.5e-3
    P = np.array([regular_polygon(12, r, a) for a in rng.uniform(0, np.pi, 200)]) + [1.0, 2.0]
    phi = rng.uniform(0, 2 * np.pi, 200)
    # Closer than twice the inradius r cos(π/12): every pair overlaps.
    distance = rng.uniform(0.2, 0.98, 200) * 2 * r * np.cos(np.pi / 12)
    Q = np.array([regular_polygon(12, r, a) for a in rng.uniform(0, np.pi, 200)]) + [1.0, 2.0]
    Q += (distance[:, None] * np.column_stack((np.cos(phi), np.sin(phi))))[:, None]
    n = np.full(200, 12)
    b = overlap_batch(P, n, Q, n)
    for k in range(200):
        o = overlap(P[k], Q[k])
        assert o is not None and b.hit[k]
        assert abs(b.area[k] - o.area) <= 1e-12 * o.area
        np.testing.assert_allclose(b.centroid[k], o.centroid, rtol=0, atol=1e-12 * r)
        np.testing.assert_allclose(b.normal[k], o.normal, rtol=0, atol=1e-12)


def test_batch_empty_and_bad_input():
    b = overlap_batch(np.empty((0, 4, 2)), np.empty(0, int), np.empty((0, 3, 2)), np.empty(0, int))
    assert b.area.shape == (0,) and b.normal.shape == (0, 2)
    P, nP = pad([rect(0, 0, 1, 1)])
    with pytest.raises(InvalidPolygonError, match="nP"):
        overlap_batch(P, np.array([5]), P, nP)
    with pytest.raises(InvalidPolygonError, match="same number"):
        overlap_batch(P, nP, np.concatenate((P, P)), np.array([4, 4]))
    with pytest.raises(InvalidPolygonError, match=r"\(n, 2\)"):
        overlap(np.zeros((2, 2)), rect(0, 0, 1, 1))
