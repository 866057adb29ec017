"""A deliberately wrong answer to dempoly's geometry cases: the conformance check must fail it.

    python wrong_answers.py cases.json wrong-answers.json
    dempoly reference check wrong-answers.json --kind overlap     # FAIL, exit status 1

Two mistakes an implementation could make: the normal along the line between the centroids (instead of
perpendicular to the chord), and the force point at the mean of the overlap's vertices (instead of its
area centroid). The area is right (shapely), so the check must find the other two.
"""

import json
import math
import sys

from shapely.geometry import Polygon


def answer(P: list, Q: list) -> dict:
    p, q = Polygon(P), Polygon(Q)
    o = p.intersection(q)
    if o.area <= 0.0 or o.geom_type != "Polygon":
        return {"contact": False, "area": 0.0}
    ring = list(o.exterior.coords)[:-1]
    mean = [sum(x for x, _ in ring) / len(ring), sum(y for _, y in ring) / len(ring)]
    dx, dy = q.centroid.x - p.centroid.x, q.centroid.y - p.centroid.y
    return {
        "contact": True,
        "area": o.area,
        "force_point": mean,
        "normal": [dx / math.hypot(dx, dy), dy / math.hypot(dx, dy)],
    }


def main(cases_path: str, answers_path: str) -> None:
    cases = json.load(open(cases_path))
    answers = {
        c["id"]: answer(c["input"]["P"], c["input"]["Q"]) for c in cases["cases"] if c["kind"] == "overlap"
    }
    out = {
        "format": "dempoly-reference-answers",
        "version": 1,
        "code": "wrong_answers.py",
        "answers": answers,
    }
    json.dump(out, open(answers_path, "w"), indent=1)
    print(f"{len(answers)} answers written to {answers_path}")


if __name__ == "__main__":
    main(*sys.argv[1:3])
