"""An independent answer to dempoly's geometry cases, with shapely (GEOS): the conformance kit at work.

    dempoly reference cases -o cases.json
    python shapely_answers.py cases.json shapely-answers.json
    dempoly reference check shapely-answers.json --kind overlap

Nothing here imports dempoly: it reads the cases file, computes each overlap with shapely, and writes an
answers file (docs/conformance.md). The overlap O = P ∩ Q gives the area and the force point (its
centroid). The normal follows the rule of dempoly's DESIGN.md §3 that the cases state: c is the sum of
the edges of O's outline (counter-clockwise) that lie on P's outline, n = (c_y, −c_x)/|c| (outward of P,
into Q); when c vanishes (one polygon contains the other), the direction from P's centroid to Q's.
"""

import json
import math
import sys

from shapely.geometry import Point, Polygon
from shapely.geometry.polygon import orient


def answer(P: list, Q: list) -> dict:
    p, q = Polygon(P), Polygon(Q)
    o = p.intersection(q)
    if o.area <= 0.0 or o.geom_type != "Polygon":
        return {"contact": False, "area": 0.0}
    o = orient(o, sign=1.0)  # counter-clockwise
    size = max(p.length, q.length)
    ring = list(o.exterior.coords)
    cx = cy = 0.0
    for (x0, y0), (x1, y1) in zip(ring[:-1], ring[1:], strict=True):
        middle = Point(0.5 * (x0 + x1), 0.5 * (y0 + y1))
        if p.exterior.distance(middle) <= 1e-12 * size:  # this edge of O is a piece of P's outline
            cx, cy = cx + (x1 - x0), cy + (y1 - y0)
    if math.hypot(cx, cy) > 1e-9 * size:
        n = (cy / math.hypot(cx, cy), -cx / math.hypot(cx, cy))
    else:
        dx, dy = q.centroid.x - p.centroid.x, q.centroid.y - p.centroid.y
        n = (dx / math.hypot(dx, dy), dy / math.hypot(dx, dy))
    return {"contact": True, "area": o.area, "force_point": [o.centroid.x, o.centroid.y], "normal": list(n)}


def main(cases_path: str, answers_path: str) -> None:
    cases = json.load(open(cases_path))
    answers = {
        c["id"]: answer(c["input"]["P"], c["input"]["Q"]) for c in cases["cases"] if c["kind"] == "overlap"
    }
    out = {
        "format": "dempoly-reference-answers",
        "version": 1,
        "code": "shapely_answers.py (GEOS)",
        "answers": answers,
    }
    json.dump(out, open(answers_path, "w"), indent=1)
    print(f"{len(answers)} answers written to {answers_path}")


if __name__ == "__main__":
    main(*sys.argv[1:3])
