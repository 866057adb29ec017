"""Solutions to the exercises of tutorial 1 (polygons and their overlap).

Checked by tests/test_tutorials.py."""

import numpy as np

from dempoly import overlap, regular_polygon
from dempoly.geometry import polygon_area, world_vertices


def exercise_1(smoke: bool = True) -> dict:
    """overlap(P, Q) and overlap(Q, P): same area and force point, opposite normals."""
    body = regular_polygon(12, 0.5e-3)
    P = world_vertices(body, (0.0, 0.0), 0.0)
    Q = world_vertices(body, (0.95e-3, 0.12e-3), 0.2)
    pq, qp = overlap(P, Q), overlap(Q, P)
    return {
        "area_difference": abs(pq.area - qp.area) / pq.area,
        "centroid_difference": float(np.hypot(*(pq.centroid - qp.centroid))),
        "normal_sum": float(np.hypot(*(pq.normal + qp.normal))),
    }


def exercise_2(smoke: bool = True) -> dict:
    """A square face down: A = s δ; corner down (45°): A = δ²."""
    s = 1e-3
    wall = np.array([[-2e-3, -2e-3], [2e-3, -2e-3], [2e-3, 0.0], [-2e-3, 0.0]])
    square = regular_polygon(4, s / np.sqrt(2), np.pi / 4)  # face down, half height s/2
    corner = regular_polygon(4, s / np.sqrt(2))  # a vertex straight down, at −s/√2
    worst_flat = worst_corner = 0.0
    for delta in np.linspace(1e-6, 50e-6, 8 if smoke else 50):
        flat = overlap(square + (0.0, s / 2 - delta), wall).area
        tip = overlap(corner + (0.0, s / np.sqrt(2) - delta), wall).area
        worst_flat = max(worst_flat, abs(flat / (s * delta) - 1))
        worst_corner = max(worst_corner, abs(tip / delta**2 - 1))
    return {"flat": worst_flat, "corner": worst_corner}


def sutherland_hodgman(subject: np.ndarray, clip: np.ndarray) -> np.ndarray:
    """Clip convex ``subject`` by each edge (half-plane) of the counter-clockwise convex ``clip``."""
    out = [tuple(p) for p in subject]
    for a, b in zip(clip, np.roll(clip, -1, axis=0), strict=True):
        edge = b - a

        def inside(p, a=a, edge=edge):
            return edge[0] * (p[1] - a[1]) - edge[1] * (p[0] - a[0]) >= 0

        def cut(p, q, a=a, edge=edge):
            # where the segment p → q crosses the line through a along edge
            d = np.subtract(q, p)
            t = (edge[0] * (a[1] - p[1]) - edge[1] * (a[0] - p[0])) / (edge[0] * d[1] - edge[1] * d[0])
            return (p[0] + t * d[0], p[1] + t * d[1])

        points, out = out, []
        for k, p in enumerate(points):
            prev = points[k - 1]
            if inside(p):
                if not inside(prev):
                    out.append(cut(prev, p))
                out.append(p)
            elif inside(prev):
                out.append(cut(prev, p))
        if not out:
            return np.zeros((0, 2))
    return np.array(out)


def exercise_3(smoke: bool = True) -> dict:
    """Our own Sutherland–Hodgman clipper against `overlap` on random pairs."""
    rng = np.random.default_rng(2)
    worst, compared = 0.0, 0
    for _ in range(30 if smoke else 100):
        P = regular_polygon(int(rng.integers(3, 13)), rng.uniform(0.3, 1.0), rng.uniform(0, np.pi))
        Q = regular_polygon(int(rng.integers(3, 13)), rng.uniform(0.3, 1.0), rng.uniform(0, np.pi))
        Q = Q + rng.uniform(-0.6, 0.6, size=2)
        ours = sutherland_hodgman(Q, P)
        theirs = overlap(P, Q)
        if theirs is None or len(ours) < 3:
            continue
        compared += 1
        worst = max(worst, abs(polygon_area(ours) - theirs.area) / theirs.area)
    return {"worst": worst, "compared": compared}
