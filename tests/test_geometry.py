import numpy as np
import pytest

from dempoly.errors import InvalidPolygonError
from dempoly.geometry import (
    bounding_radius,
    polygon_area,
    polygon_centroid,
    polygon_second_moment,
    regular_polygon,
    to_body_frame,
    validate_polygon,
    world_vertices,
)


def test_regular_polygon_vertices_ccw_about_origin():
    v = regular_polygon(4, 2.0, angle=np.pi / 4)
    s = np.sqrt(2.0)
    np.testing.assert_allclose(v, [[s, s], [-s, s], [-s, -s], [s, -s]], atol=1e-15)
    assert polygon_area(v) == pytest.approx(8.0, rel=1e-14)


@pytest.mark.parametrize("n", [3, 6, 12, 128])
def test_regular_polygon_area_and_inertia_closed_form(n):
    r = 0.5e-3
    v = regular_polygon(n, r, 0.3)
    area = 0.5 * n * r**2 * np.sin(2 * np.pi / n)
    # polar moment of a regular n-gon about its centre: A R² (1 + 2 cos²(π/n)) / 6
    j = area * r**2 * (1 + 2 * np.cos(np.pi / n) ** 2) / 6
    assert polygon_area(v) == pytest.approx(area, rel=1e-12)
    assert polygon_second_moment(v) == pytest.approx(j, rel=1e-12)
    np.testing.assert_allclose(polygon_centroid(v), 0.0, atol=1e-18)


def test_rectangle_second_moment_and_centroid():
    v = np.array([[1.0, 1.0], [4.0, 1.0], [4.0, 3.0], [1.0, 3.0]])
    np.testing.assert_allclose(polygon_centroid(v), [2.5, 2.0])
    # b h (b² + h²) / 12 with b = 3, h = 2
    assert polygon_second_moment(v) == pytest.approx(3 * 2 * (9 + 4) / 12)


def test_clockwise_is_reoriented():
    v = regular_polygon(5, 1.0)[::-1]
    out = validate_polygon(v)
    assert polygon_area(out) > 0
    np.testing.assert_allclose(out, v[::-1])


@pytest.mark.parametrize(
    ("vertices", "message"),
    [
        ([[0, 0], [1, 0]], "at least 3 vertices"),
        ([[0, 0], [1, 0], [np.nan, 1]], "vertex 2 is not finite"),
        ([[0, 0], [1, 0], [1, 0], [0, 1]], "vertex 2 repeats vertex 1"),
        ([[0, 0], [1, 0], [2, 0]], "collinear"),
        ([[0, 0], [1, 0], [2, 0], [1, 1]], "vertex 1"),
        ([[0, 0], [2, 0], [1, 0.2], [2, 2], [0, 2]], "not convex at vertex 2"),
        ([[0, 0], [0, 0], [0, 0]], "zero size"),
        (np.zeros((3, 3)), "shape"),
    ],
)
def test_bad_polygons_name_vertex_and_problem(vertices, message):
    with pytest.raises(InvalidPolygonError, match=message):
        validate_polygon(np.array(vertices, dtype=float))


def test_pentagram_rejected():
    k = np.arange(5) * 2
    star = np.column_stack((np.cos(k * 2 * np.pi / 5), np.sin(k * 2 * np.pi / 5)))
    with pytest.raises(InvalidPolygonError):
        validate_polygon(star)


def test_regular_polygon_bad_arguments():
    with pytest.raises(InvalidPolygonError, match="n >= 3"):
        regular_polygon(2, 1.0)
    with pytest.raises(InvalidPolygonError, match="radius"):
        regular_polygon(5, -1.0)


def test_body_frame_and_world_vertices_round_trip():
    v = np.array([[1.0, 1.0], [4.0, 1.0], [4.0, 3.0], [1.0, 3.0]])
    body, c = to_body_frame(v)
    np.testing.assert_allclose(c, [2.5, 2.0])
    np.testing.assert_allclose(world_vertices(body, c, 0.0), v)
    rotated = world_vertices(body, c, np.pi / 2)
    np.testing.assert_allclose(rotated[0], [2.5 + 1.0, 2.0 - 1.5])
    assert bounding_radius(body) == pytest.approx(np.hypot(1.5, 1.0))
