"""Validation case `clipping` (issue 3, case 3): properties of the overlap geometry, under hypothesis.

The overlap O = P ∩ Q of two convex polygons gives the model its force (A), force point (S, the
centroid of O) and normal (Matuttis & Luding §2, Fig. 1; docs/design.md §3). Pairs are drawn by
`dempoly.testing.strategies.polygon_pairs`, near-degenerate ones included, and every example is checked
against an exact oracle (rational arithmetic on the float vertices, `exact_overlap`) and shapely (GEOS).

Tolerances
----------
With s the pair's size, L_O the perimeter of O, A its area and ε = 2.2e-16:

- *Inherent* (what any backward-stable algorithm attains, and shapely does, see the case details):
  vertices known to ε·s move A by ε·s·L_O and S by ε·s²·L_O/A, the latter large for a sliver of
  width w (ε·s²/w). So |ΔA| <= max(1e-9·A, C·ε·s·L_O) and |ΔS| <= max(1e-9·s, C·ε·s²·L_O/A).
- *dempoly's own rounding* (`dempoly.testing.exact.OverlapTolerance`): dempoly sums Green's theorem over
  one closed contour of O: the pieces of P's edges inside Q (Cyrus–Beck) and, between them, the chains
  of Q's outline that join them. Each crossing X of an edge of P and an edge of Q is computed once, in
  P's clip, and the chain of Q's outline starts or ends at that very point, so the contour has no gap
  however shallow the crossing (docs/design.md §8). X lies within ~ε·s of both lines but, along them, only
  within ~2ε·s/sin θ (the clip parameter is a ratio of cross products); sliding a vertex along the two
  lines it joins, which open at the angle θ, changes the enclosed area by ~ε·s² only, and the sums
  (p×(q − p) per piece) add ε·|p|·|q − p|. Hence the area and force point bounds are the inherent ones:
  |ΔA| <= C·ε·κ_A with κ_A = s·L_O and |ΔS| <= C·ε·s·κ_A/A. The chord c = X_b − X_a does carry the
  error along the lines: |Δc| <= C·ε·s·(n_O + Σ_X 1/sin θ_X). Relations between two dempoly results
  (symmetry, invariance, bounds) are checked against these bounds, for each of the two.
- C = 8: the analysis above gives 2–4; the other factor of two covers the accumulation of the sums.
  The details record the largest error/bound ratio observed, so that the margin is visible.
- *Edges collinear to within rounding*: a vertex closer to a line than dempoly's snap distance
  (SNAP_ULPS) is on it, so that both orders treat such edges alike. Whether a piece of O's outline lies
  on P's outline is then decided below rounding, and the docs/design.md §3 chord changes by that whole
  piece: the chord is discontinuous there, and no floating-point clipper can be held to the exact
  one. The normal is accepted if it is the docs/design.md §3 normal of the exact chord or of the exact chord
  with some of the edges of O that lie within max(COINCIDENT·ε·s, 2·snap) of a same-way edge of the
  other polygon counted as shared (`_shared_chords`): the chords of inputs moved by at most that
  distance, where docs/design.md §3 counts a shared edge on both outlines; the invariance check accepts the
  same chords for the moved pair (with the moved frame's snap distance). As for exactly shared edges,
  the normals of the two orders are then not required to be opposite. Area and force point are held to the
  inherent bound there as everywhere.

Accuracy (`clipping.shapely`) is judged by the inherent bound: where dempoly misses it, the example is
a failure, classified as *edges coincident to within rounding* (within COINCIDENT·ε·s of each other
over some length, `dempoly.testing.exact.coincident_length`) or *unexplained*.

Where GEOS itself misses the inherent bound against the exact result (it can lose such an overlap
entirely), the exact result is the reference; how often is recorded. Touching (A = 0 exactly) must
give no contact, and an exact area below the rounding bound may give none.
"""

from __future__ import annotations

import itertools
import math
from collections import Counter, defaultdict
from dataclasses import dataclass, field

import numpy as np
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dempoly.overlap import CHORD_RTOL, CONCENTRIC_RTOL, overlap, overlap_batch
from dempoly.pair_overlap import SNAP_ULPS
from dempoly.testing.exact import (
    EPS,
    OverlapTolerance,
    coincident_length,
    exact_area_centroid,
    exact_overlap,
    size_of,
)
from dempoly.testing.strategies import convex_polygons, polygon_pairs

C = 8.0
RELATIVE = 1e-9
# Edges closer than this many ε·s are "coincident to within rounding" for the failure classes.
COINCIDENT = 64.0
SEED = 20240603


def _examples(mode: str, quick: int, full: int) -> dict:
    """Hypothesis settings: derandomized in quick mode, a fixed seed in full mode (see `_run`)."""
    n = full if mode == "full" else quick
    return dict(
        max_examples=n,
        deadline=None,
        derandomize=mode != "full",
        database=None,
        suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow, HealthCheck.data_too_large],
    )


def _run(test, mode: str) -> None:
    if mode == "full":
        from hypothesis import seed

        test = seed(SEED)(test)
    test()


@dataclass
class Property:
    """Bookkeeping of one property over a hypothesis run: examples, worst ratio, failures."""

    name: str
    examples: int = 0
    worst: float = 0.0
    worst_example: dict | None = None
    failures: list[dict] = field(default_factory=list)
    classes: Counter = field(default_factory=Counter)
    notes: Counter = field(default_factory=Counter)

    def check(self, ratio: float, example: dict, failure_class: str = "failure") -> bool:
        """Record err/tolerance for one comparison; ratio > 1 (or NaN) is a failure."""
        if not ratio <= 1.0:
            self.classes[failure_class] += 1
            if len(self.failures) < 200:
                self.failures.append({**example, "ratio": ratio, "class": failure_class})
        if ratio > self.worst or math.isnan(ratio):
            self.worst = ratio
            self.worst_example = {**example, "ratio": ratio}
        return ratio <= 1.0

    @property
    def passed(self) -> bool:
        return self.examples > 0 and not self.failures

    def summary(self) -> dict:
        simplest = sorted(self.failures, key=lambda f: (f["n_vertices"], -f["ratio"]))[:3]
        return {
            "examples": self.examples,
            "failures": sum(self.classes.values()),
            "failure_classes": dict(self.classes),
            "notes": dict(self.notes),
            "worst_ratio": self.worst,
            "worst_example": self.worst_example,
            "simplest_failures": simplest,
        }


def _describe(P, Q, kind, **more) -> dict:
    return {"kind": kind, "n_vertices": len(P) + len(Q), "P": P.tolist(), "Q": Q.tolist(), **more}


def _rotate(v: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return v @ np.array([[c, -s], [s, c]]).T


def _distance_to_outline(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    e = np.roll(poly, -1, axis=0) - poly
    rel = points[:, None, :] - poly[None]
    t = np.clip(np.sum(rel * e, axis=2) / np.sum(e * e, axis=1), 0.0, 1.0)
    gap = rel - t[:, :, None] * e[None]
    return np.min(np.hypot(gap[..., 0], gap[..., 1]), axis=1)


def _expected_normal(ex, tol: OverlapTolerance, P: np.ndarray, size: float, vertices: int, chord=None):
    """The normal the exact geometry implies for the order (P, ·), its tolerance, or None where rounding
    may decide.

    docs/design.md §3: n ⟂ chord when |c| is above CHORD_RTOL·perimeter(P), else the direction between the
    centroids, NaN when they coincide. Near either threshold the choice is the rounding's: None.
    """
    chord = ex.chord if chord is None else chord
    perimeter = float(np.sum(np.hypot(*(np.roll(P, -1, axis=0) - P).T)))
    c = float(np.hypot(*chord))
    if c > 2.0 * (CHORD_RTOL * perimeter + tol.chord):
        return np.array([chord[1], -chord[0]]) / c, tol.chord / c
    if c == 0.0 and 2.0 * tol.chord < CHORD_RTOL * perimeter:
        own = size_of(P)
        # Shoelace centroids of n-gons err by ~n·ε·s: the fallback direction by that over the gap.
        gap_tol = C * EPS * size * max(len(P), vertices)
        if ex.centroid_gap > 2.0 * (CONCENTRIC_RTOL * own + gap_tol):
            return "fallback", gap_tol / ex.centroid_gap
        if ex.centroid_gap == 0.0:
            return "nan", 0.0
    return None, None


def _angle_between(n: np.ndarray, m: np.ndarray) -> float:
    return float(np.hypot(*(n - m)))


def _shared_distance(P: np.ndarray, Q: np.ndarray, size: float) -> float:
    """Distance (m) within which an edge of O may count as shared by both outlines: the classification
    distance of the failure classes, or twice dempoly's snap distance (SNAP_ULPS) in either order."""
    offset = max(float(np.max(np.abs(P[0]))), float(np.max(np.abs(Q[0]))))
    return max(COINCIDENT * EPS * size, 2.0 * SNAP_ULPS * EPS * (2.0 * size + offset))


def _shared_chords(chord: np.ndarray, near: list[np.ndarray]) -> list[np.ndarray]:
    """The chord with each nonempty subset of the edges ``near`` counted in it as well (with more than
    four, only those of one, all but one, and all: copies equal to within rounding share all edges)."""
    n = len(near)
    sizes = range(1, n + 1) if n <= 4 else (1, n - 1, n)
    return [
        chord + sum(near[i] for i in subset) for r in sizes for subset in itertools.combinations(range(n), r)
    ]


def _best(ratios: list[float]) -> float:
    """The smallest ratio, NaN (an undefined normal where a vector is expected) counting as infinite."""
    return min(r if not math.isnan(r) else math.inf for r in ratios)


def _normal_ratio(normal, expected, tolerance, P, Q, ex, notes) -> float:
    """Error over tolerance of the normal of the order (P, Q) against one `_expected_normal` verdict;
    ``notes``: where to count which verdict it was (None: not counted)."""
    if expected is None:
        if notes is not None:
            notes["normal decided by rounding (near a fallback threshold)"] += 1
        unit = np.isnan(normal).all() or abs(np.hypot(*normal) - 1.0) <= 1e-12
        return 0.0 if unit else math.inf
    if isinstance(expected, str) and expected == "nan":
        if notes is not None:
            notes["concentric: NaN expected"] += 1
        return 0.0 if np.isnan(normal).all() else math.inf
    if isinstance(expected, str):
        if notes is not None:
            notes["contained: centroid direction expected"] += 1
        direction = (exact_area_centroid(Q)[1] - exact_area_centroid(P)[1]) / ex.centroid_gap
        return _angle_between(normal, direction) / tolerance
    return _angle_between(normal, expected) / tolerance


COINCIDENT_CLASS = "edges coincident to within rounding"


def _failure_class(coincident: float) -> str:
    """The failure classes (module docstring)."""
    return COINCIDENT_CLASS if coincident > 0.0 else "unexplained"


def test_clipping_single_pairs(report, mode):
    """Accuracy, symmetry, bounds, invariance, normal and crossing points on one hypothesis run."""
    props = {
        name: Property(name)
        for name in ("shapely", "geos", "symmetry", "bounds", "invariance", "normal", "points")
    }
    kinds: Counter = Counter()
    scatter = defaultdict(list)
    own_worst = [0.0]

    @settings(**_examples(mode, 1000, 100_000))
    @given(polygon_pairs(), st.floats(-3.0, 3.0), st.floats(0.0, 2.0 * math.pi), st.floats(0.0, 1.0))
    def single_pair(pair, log_shift, phi, rotate_about):
        P, Q, kind = pair
        kinds[kind] += 1
        s = size_of(P, Q)
        ex = exact_overlap(P, Q, _shared_distance(P, Q, s))
        o, back = overlap(P, Q), overlap(Q, P)
        coincident = coincident_length(P, Q, COINCIDENT * EPS * s)
        example = _describe(P, Q, kind, coincident_length=coincident)
        bounds = props["bounds"]
        bounds.examples += 1
        if ex is None or ex.area == 0.0:
            # Touching or apart, exactly: no contact, whichever the order (docs/design.md §3), or one whose
            # area is at the rounding level of edges known to ε·s (a face touching a face at an angle).
            # An exact area below the smallest float (subnormal coordinates) counts as none.
            bounds.notes["exactly no overlap" if ex is None else "exact area below the smallest float"] += 1
            found = max(0.0 if o is None else o.area, 0.0 if back is None else back.area)
            if found > 0.0:
                bounds.notes["exactly no overlap, rounding-level contact"] += 1
            perimeters = [float(np.sum(np.hypot(*(np.roll(v, -1, axis=0) - v).T))) for v in (P, Q)]
            bounds.check(found / (C * EPS * s * min(perimeters)), example, _failure_class(coincident))
            return
        example.update(inverse_sines=ex.inverse_sines, exact_area=ex.area)
        inherent_area = max(RELATIVE * ex.area, C * EPS * s * ex.perimeter)
        inherent_point = max(RELATIVE * s, C * EPS * s * s * ex.perimeter / ex.area)
        tol = OverlapTolerance.of(ex, s, C)
        own_area = max(RELATIVE * ex.area, tol.area)
        own_point = max(RELATIVE * s, tol.centroid)
        if o is None or back is None:
            # Too thin to resolve: allowed when the exact area is below the rounding bound.
            bounds.notes["no contact found for a positive exact area"] += 1
            bounds.check(ex.area / own_area, example, _failure_class(coincident))
            return

        # Accuracy: dempoly and shapely against the inherent bound; shapely against the exact result.
        g = shapely.Polygon(P).intersection(shapely.Polygon(Q))
        g_point = np.array([g.centroid.x, g.centroid.y]) if g.area > 0 else np.full(2, np.nan)
        example.update(dempoly_area=o.area, shapely_area=g.area)
        error_area, error_point = abs(o.area - ex.area), float(np.hypot(*(o.centroid - ex.centroid)))
        own = max(error_area / own_area, error_point / own_point)
        own_worst[0] = max(own_worst[0], own)
        shapely_error = max(
            abs(g.area - ex.area) / inherent_area, float(np.hypot(*(g_point - ex.centroid))) / inherent_point
        )
        props["geos"].examples += 1
        if not props["geos"].check(shapely_error, example, "shapely beyond the inherent bound"):
            # GEOS is not infallible either (it can lose an overlap bounded by edges collinear to within
            # rounding): the exact result is then the reference.
            g_area, g_point = ex.area, ex.centroid
        else:
            g_area = g.area
        ratio = max(
            abs(o.area - g_area) / inherent_area, float(np.hypot(*(o.centroid - g_point))) / inherent_point
        )
        props["shapely"].examples += 1
        props["shapely"].check(ratio, example, _failure_class(coincident))
        if error_area > RELATIVE * ex.area:
            props["shapely"].notes["dempoly area off by more than 1e-9 relative (exact)"] += 1
        if error_point > RELATIVE * s:
            props["shapely"].notes["dempoly force point off by more than 1e-9 size (exact)"] += 1
        crossings = sum(ex.inverse_sines)
        scatter["crossings"].append(crossings)
        scatter["area"].append(error_area / inherent_area)
        scatter["point"].append(error_point / inherent_point)
        scatter["shapely_area"].append(abs(g.area - ex.area) / inherent_area)
        scatter["shapely_point"].append(float(np.hypot(*(g_point - ex.centroid))) / inherent_point)
        scatter["coincident"].append(coincident > 0.0)

        # Symmetry: overlap(Q, P) has the same area and force point, and the opposite normal.
        sym = props["symmetry"]
        sym.examples += 1
        sym_ratio = max(
            abs(o.area - back.area) / (2 * own_area),
            float(np.hypot(*(o.centroid - back.centroid))) / (2 * own_point),
        )
        vertices = max(len(P), len(Q))
        expected_n, n_tol = _expected_normal(ex, tol, P, s, vertices)
        reverse_n, reverse_tol = _expected_normal(ex, tol, Q, s, vertices, chord=ex.reverse_chord)
        if expected_n is None or reverse_n is None:
            sym.notes["normal decided by rounding (near a fallback threshold)"] += 1
        elif isinstance(expected_n, str) and expected_n == "nan":
            sym_ratio = max(
                sym_ratio, 0.0 if np.isnan(o.normal).all() and np.isnan(back.normal).all() else 2.0
            )
        elif not np.array_equal(ex.reverse_chord, -ex.chord):
            # Edges on both outlines that do not cancel: docs/design.md §3 gives the two orders normals that
            # are not opposite (checked one by one in clipping.normal).
            sym.notes["normals not opposite by docs/design.md §3 (uncancelled shared edges)"] += 1
        elif ex.near_edges or ex.near_reverse_edges:
            # The same for edges collinear to within rounding, which may count as shared (module
            # docstring): the normals of the two orders need not be opposite.
            sym.notes["normals not opposite by docs/design.md §3 (edges shared to within rounding)"] += 1
        else:
            sym_ratio = max(sym_ratio, _angle_between(o.normal, -back.normal) / (n_tol + reverse_tol))
        sym.check(sym_ratio, example, _failure_class(coincident))

        # Bounds: 0 < A <= min(area P, area Q), to within the rounding bound.
        largest = min(exact_area_centroid(P)[0], exact_area_centroid(Q)[0])
        bounds.check(
            (o.area - largest) / own_area if o.area > 0 else math.inf, example, _failure_class(coincident)
        )

        # Normal: the exact chord's normal, or the fallbacks of docs/design.md §3. Where edges are collinear
        # to within rounding, the chord with those edges shared is as valid a reference (module docstring).
        nor = props["normal"]
        nor.examples += 1
        forward = [(expected_n, n_tol)] + [
            _expected_normal(ex, tol, P, s, vertices, chord=c)
            for c in _shared_chords(ex.chord, ex.near_edges)
        ]
        backward = [(reverse_n, reverse_tol)] + [
            _expected_normal(ex, tol, Q, s, vertices, chord=c)
            for c in _shared_chords(ex.reverse_chord, ex.near_reverse_edges)
        ]
        ratios = [
            _normal_ratio(o.normal, e, t, P, Q, ex, nor.notes if not k else None)
            for k, (e, t) in enumerate(forward)
        ]
        if not ratios[0] <= 1.0 and _best(ratios) <= 1.0:
            nor.notes["normal of the chord with edges shared to within rounding"] += 1
        nor.check(_best(ratios), example, _failure_class(coincident))
        back_ratios = []
        if reverse_n is not None and not isinstance(reverse_n, str):
            back_ratios = [_normal_ratio(back.normal, e, t, Q, P, ex, None) for e, t in backward]
        if back_ratios:
            nor.check(_best(back_ratios), example, _failure_class(coincident))

        # Crossing points: on both outlines, to within the rounding of the clip (~ε·s, well conditioned).
        pts = props["points"]
        pts.examples += 1
        if len(o.points):
            local = o.points - P[0]
            far = max(
                _distance_to_outline(local, P - P[0]).max(), _distance_to_outline(local, Q - P[0]).max()
            )
            # On lines collinear to within rounding the snap puts a vertex on a line it is up to the snap
            # distance from (SNAP_ULPS), and a crossing of the snapped lines is off the exact outline by
            # as much.
            allowed = C * EPS * s if coincident == 0.0 else max(C * EPS * s, _shared_distance(P, Q, s))
            pts.check(far / allowed, example, "point off an outline")

        # Invariance: a shift by 1e-3 to 1e3 sizes and a turn about a point between the pair. The rounded
        # inputs differ from the exact images by δ ~ ε·|x|, which moves the exact result by δ·L_O (area),
        # δ·L_O·s/A (point) and δ·Σ 1/sin θ (chord ends), on top of the rounding of both runs.
        inv = props["invariance"]
        inv.examples += 1
        shift = 10.0**log_shift * s * np.array([math.cos(phi), math.sin(phi)])
        pivot = P[0] + rotate_about * (Q[0] - P[0])
        images = (
            (P + shift, Q + shift, lambda x: x + shift, lambda n: n),
            (
                _rotate(P - pivot, phi) + pivot,
                _rotate(Q - pivot, phi) + pivot,
                lambda x: _rotate(x - pivot, phi) + pivot,
                lambda n: _rotate(n, phi),
            ),
        )
        worst, moved_coincident = 0.0, coincident
        for P2, Q2, move, turn in images:
            o2 = overlap(P2, Q2)
            delta = 4.0 * EPS * float(np.max(np.abs(np.concatenate([P2, Q2]))))
            area_tol = 2 * own_area + C * delta * ex.perimeter
            point_tol = 2 * own_point + C * delta * s * ex.perimeter / ex.area
            moved_coincident += coincident_length(P2, Q2, COINCIDENT * EPS * s + 4 * delta)
            if o2 is None:
                worst = max(worst, ex.area / area_tol)
                continue
            worst = max(
                worst,
                abs(o2.area - o.area) / area_tol,
                float(np.hypot(*(o2.centroid - move(o.centroid)))) / point_tol,
            )
            if expected_n is not None and not isinstance(expected_n, str):
                chord_tol = 2 * tol.chord + C * delta * (len(ex.vertices) + crossings)
                ratio = _angle_between(o2.normal, turn(o.normal)) * math.hypot(*ex.chord) / chord_tol
                if not ratio <= 1.0 and moved_coincident > 0.0:
                    # Edges collinear to within rounding in either frame: the moved pair's chord may
                    # share other edges (module docstring); its normal is then one of those chords'.
                    near = exact_overlap(P, Q, _shared_distance(P2, Q2, s) + 4.0 * delta).near_edges
                    for chord in [ex.chord, *_shared_chords(ex.chord, near)]:
                        c = math.hypot(*chord)
                        if c > 0.0:
                            n = np.array([chord[1], -chord[0]]) / c
                            ratio = min(ratio, _angle_between(o2.normal, turn(n)) * c / chord_tol)
                worst = max(worst, ratio)
        inv.check(worst, example, _failure_class(moved_coincident))

    _run(single_pair, mode)

    setups = {
        "shapely": "dempoly's overlap area and force point against shapely's on the same float polygons "
        "(and against the exact rational result, which replaces shapely's where GEOS is off)",
        "symmetry": "overlap(P, Q) against overlap(Q, P): area, force point, opposite normal",
        "bounds": "0 < A <= min(area P, area Q); exact touching or separation gives no contact",
        "invariance": "the pair shifted by 1e-3..1e3 sizes and turned about a nearby point",
        "normal": "the normal against the exact chord's normal (docs/design.md §3) or the fallbacks",
        "points": "the points where P's outline enters or leaves Q lie on both outlines",
    }
    why = {
        # formulas as $...$ (LaTeX): the report renders them as math
        "shapely": r"inherent bound: vertices known to $\varepsilon s$ move $A$ by $\varepsilon s L_O$ "
        r"and $S$ by $\varepsilon s^2 L_O / A$ (a sliver's centroid is ill-conditioned); $C = 8$; see "
        "the module docstring",
        "symmetry": r"twice dempoly's rounding bound $C \varepsilon \kappa_A$, $\kappa_A = s L_O$ (module "
        r"docstring); normals: chord bound $/\,|c|$",
        "bounds": r"dempoly's rounding bound $C \varepsilon \kappa_A$ above $\min(\mathrm{area})$",
        "invariance": r"both runs' rounding bounds plus the input rounding $\delta = 4 \varepsilon |x|$ "
        "propagated",
        "normal": r"chord bound $C \varepsilon s \, (n_O + \sum 1/\sin\theta) / |c|$; fallback: "
        r"$C \varepsilon s n$ / centroid gap (shoelace centroids of $n$-gons)",
        "points": r"distance to each outline $\le C \varepsilon s$: the clip parameter's error moves a point "
        r"along the line, not off it; where edges are coincident to within rounding, $\le$ the shared "
        "distance (2 snap)",
    }
    theory = {
        "shapely": "A = area(P ∩ Q), S = centroid(P ∩ Q): the exact values, which shapely (GEOS) computes "
        "with its own, independent algorithm",
        "symmetry": "P ∩ Q = Q ∩ P; the chord of (Q, P) is minus that of (P, Q) unless edges on both "
        "outlines do not cancel (docs/design.md §3), so the normals are opposite",
        "bounds": (
            "P ∩ Q lies in both: 0 < A <= min(area P, area Q); touching is no contact (docs/design.md §3)"
        ),
        "invariance": "the overlap of moved polygons is the moved overlap: A unchanged, S and n moved",
        "normal": "n = (c_y, −c_x)/|c| for the chord c of the exact overlap; the centroid direction when "
        "c = 0; NaN when the centroids coincide (docs/design.md §3)",
        "points": "a crossing point lies on an edge of P and on an edge of Q",
    }
    geos = props.pop("geos")
    results = []
    for name, prop in props.items():
        with report.case(f"clipping.{name}", setup=setups[name], theory=theory[name]) as case:
            figure = None
            if name == "shapely" and scatter["area"]:
                figure = _scatter_figure(scatter)
            more = {}
            if name == "shapely":
                more = {
                    "worst_dempoly_error_over_own_rounding_bound": own_worst[0],
                    "shapely_against_exact": geos.summary(),
                }
            case.record(
                measured=prop.worst,
                expected="<= 1 (error / tolerance)",
                tolerance=1.0,
                passed=prop.passed,
                details={"why": why[name], "kinds": dict(kinds), "mode": mode, **more, **prop.summary()},
            )
            if figure is not None:
                case.figure(figure, "clipping_accuracy")
        results.append(case)
    failed = [c.summary for c in results if not c.passed]
    assert not failed, "\n".join(failed)


def _scatter_figure(scatter: dict):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = np.maximum(np.asarray(scatter["crossings"]), 1e-1)
    flush = np.asarray(scatter["coincident"])
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, key, label in ((axes[0], "area", "area"), (axes[1], "point", "force point")):
        y = np.maximum(np.asarray(scatter[key]), 1e-6)
        ax.loglog(x[~flush], y[~flush], ".", ms=3, label="dempoly")
        ax.loglog(x[flush], y[flush], "x", ms=5, color="C3", label="dempoly, edges coincident to rounding")
        if key == "area":
            ax.loglog(
                x,
                np.maximum(np.asarray(scatter["shapely_area"]), 1e-6),
                ".",
                ms=2,
                alpha=0.5,
                color="C2",
                label="shapely",
            )
        ax.axhline(1.0, color="k", lw=0.8, ls="--")
        ax.set_xlabel("Σ 1/sin θ over the crossings (dimensionless)")
        ax.set_ylabel(f"|{label} − exact| / inherent bound")
        ax.set_title(f"{label}: error against the exact rational result")
        ax.legend(fontsize=7)
    return fig


def test_clipping_self_overlap(report, mode):
    """overlap(P, P) is P: area, centroid, no crossing points, undefined normal, P's vertices."""
    prop = Property("self")
    kinds: Counter = Counter()

    @settings(**_examples(mode, 400, 20_000))
    @given(convex_polygons())
    def self_overlap(P):
        prop.examples += 1
        kinds[len(P)] += 1
        s = size_of(P)
        area, centroid = exact_area_centroid(P)
        perimeter = float(np.sum(np.hypot(*(np.roll(P, -1, axis=0) - P).T)))
        o = overlap(P, P)
        example = _describe(P, P, "self")
        if o is None:
            prop.check(math.inf, example, "no overlap")
            return
        # O = P shares every vertex and edge: no crossing to compute, only the inherent rounding.
        area_tol = max(RELATIVE * area, C * EPS * s * perimeter)
        point_tol = max(RELATIVE * s, C * EPS * s * s * perimeter / area)
        # O's vertices are P's, except that points closer than _POINT_RTOL·size are merged into one.
        corner = np.max(
            np.min(np.hypot(*(o.polygon[:, None, :] - P[None]).transpose(2, 0, 1)), axis=1).tolist()
            + np.min(np.hypot(*(P[:, None, :] - o.polygon[None]).transpose(2, 0, 1)), axis=1).tolist()
        )
        ratio = max(
            abs(o.area - area) / area_tol,
            float(np.hypot(*(o.centroid - centroid))) / point_tol,
            corner / (1e-12 * s),
            0.0 if np.isnan(o.normal).all() else math.inf,
            0.0 if len(o.points) == 0 else math.inf,
        )
        prop.check(ratio, example)

    _run(self_overlap, mode)
    with report.case(
        "clipping.self",
        setup="overlap(P, P) for hypothesis-drawn convex polygons, near-degenerate ones included",
        theory="O = P: area and centroid of P (exact rational values), vertices of P, no crossing "
        "points, normal undefined (NaN, concentric: docs/design.md §3)",
    ) as case:
        case.record(
            measured=prop.worst,
            expected="<= 1 (error / tolerance)",
            tolerance=1.0,
            passed=prop.passed,
            details={
                "why": r"inherent bound $C \varepsilon s L_P$ (area) and $C \varepsilon s^2 L_P / A$ "
                r"(centroid), $C = 8$; vertices within the $10^{-12} \times$ size merge distance of "
                "overlap()",
                "vertex_counts": {str(k): v for k, v in sorted(kinds.items())},
                **prop.summary(),
            },
        )
    assert case.passed, case.summary


def _padded(polygons: list[np.ndarray], width: int) -> tuple[np.ndarray, np.ndarray]:
    out = np.zeros((len(polygons), width, 2))
    for k, p in enumerate(polygons):
        out[k, : len(p)] = p
        out[k, len(p) :] = p[-1]
    return out, np.array([len(p) for p in polygons])


def test_clipping_batch_equals_reference(report, mode):
    """overlap_batch against overlap, bit for bit, on batches of mixed pairs and vertex counts."""
    prop = Property("batch")
    pairs_seen = Counter()

    @settings(**_examples(mode, 150, 5_000))
    @given(st.lists(polygon_pairs(), min_size=1, max_size=12), st.integers(0, 3))
    def batch(pairs, extra_padding):
        prop.examples += 1
        Ps, Qs = [p for p, _, _ in pairs], [q for _, q, _ in pairs]
        P, nP = _padded(Ps, max(map(len, Ps)) + extra_padding)
        Q, nQ = _padded(Qs, max(map(len, Qs)) + extra_padding)
        b = overlap_batch(P, nP, Q, nQ)
        # overlap_batch clips only the pairs whose bounding boxes overlap, in blocks: how many it had.
        boxed = sum(
            bool(np.all(p.min(axis=0) < q.max(axis=0)) and np.all(q.min(axis=0) < p.max(axis=0)))
            for p, q, _ in pairs
        )
        for k, (p, q, kind) in enumerate(pairs):
            pairs_seen[kind] += 1
            o = overlap(p, q)
            # Each pair in the batch, and each pair alone (a batch of one, as in a two-body scene).
            alone = overlap_batch(p[None], np.array([len(p)]), q[None], np.array([len(q)]))
            for result, row, clipped in ((b, k, boxed), (alone, 0, 1)):
                if o is None:
                    same = not result.hit[row] and result.area[row] == 0.0
                else:
                    same = (
                        bool(result.hit[row])
                        and result.area[row] == o.area
                        and np.array_equal(result.centroid[row], o.centroid)
                        and np.array_equal(result.chord[row], o.chord)
                        and np.array_equal(result.normal[row], o.normal, equal_nan=True)
                    )
                label = (
                    "not bit-identical, one pair clipped in the call" if clipped == 1 else "not bit-identical"
                )
                prop.check(0.0 if same else math.inf, _describe(p, q, kind, clipped_pairs=clipped), label)

    _run(batch, mode)
    # What makes a batch of one different: numpy sums an (n, 1) array along axis 0 pairwise (the axis is
    # contiguous), an (n, K >= 2) one element by element, as the reference's loop does.
    rng = np.random.default_rng(SEED)
    pairwise = 0
    for _ in range(200):
        x = rng.normal(size=16) * 10.0 ** rng.uniform(-8, 8, 16)
        sequential = 0.0
        for v in x:
            sequential += v
        pairwise += bool(x[:, None].sum(axis=0)[0] != sequential)
    with report.case(
        "clipping.batch",
        setup="overlap_batch on hypothesis-drawn batches of 1-12 pairs (all pair kinds, padding to the "
        "largest vertex count plus 0-3), and on each pair alone, against overlap() pair by pair",
        theory="the two implementations share their arithmetic and its order, so that the reference and "
        "numpy engines agree to the last bit (dempoly/overlap.py)",
    ) as case:
        case.record(
            measured=prop.worst,
            expected=0.0,
            tolerance=0.0,
            passed=prop.passed,
            details={
                "why": "bit for bit: area, centroid, chord and normal equal (NaN where NaN), hit iff a "
                "result",
                "pairs": sum(pairs_seen.values()),
                "diagnosis_numpy_sum_of_16_by_1_differs_from_sequential_in_200_draws": pairwise,
                "pair_kinds": dict(pairs_seen),
                **prop.summary(),
            },
        )
    assert case.passed, case.summary


def _turn_about(v: np.ndarray, pivot: np.ndarray, angle: float) -> np.ndarray:
    return _rotate(v - pivot, angle) + pivot


def test_clipping_coincident_edges(report, mode):
    """Two controlled sweeps through nearly coincident edges, against the exact result and shapely."""
    h, depth = 1e-3, 1e-3
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]) * h
    rows = []
    # (a) A stack of two flush squares (sides collinear), pressed together by depth·h and turned by φ:
    # the shared side lines are collinear only to within rounding unless φ is a multiple of π/2.
    # Near the origin (body-frame-sized coordinates) the lines' rounding offsets are ~ε·s, the size of
    # the clipper's own rounding; at (0.3, 0.2) m they are ~ε·|x| = 300 times that, and usually resolved.
    for place, offset in (("flush, at the origin", (0.0, 0.0)), ("flush, at (0.3, 0.2) m", (0.3, 0.2))):
        for phi in np.linspace(0.0, np.pi / 2, 24 if mode == "quick" else 241)[1:-1]:
            P = _rotate(square, phi) + offset
            Q = _rotate(square + [0.0, (1.0 - depth) * h], phi) + offset
            rows.append((place, float(phi), P, Q))
    # (b) a square and its copy turned by θ about a point of its top edge: two edges crossing at θ.
    for theta in 10.0 ** -np.arange(2.0, 16.5, 1.0 if mode == "quick" else 0.25):
        P = _rotate(square, 0.3) + [0.3, 0.2]
        pivot = P[2] + 0.37 * (P[3] - P[2])
        rows.append(("crossing", float(theta), P, _turn_about(P, pivot, theta)))
    table, failures = [], 0
    for sweep, x, P, Q in rows:
        ex = exact_overlap(P, Q)
        s = size_of(P, Q)
        o = overlap(P, Q)
        g = shapely.Polygon(P).intersection(shapely.Polygon(Q))
        inherent = max(RELATIVE * ex.area, C * EPS * s * ex.perimeter)
        own = OverlapTolerance.of(ex, s, C).area
        error = abs((0.0 if o is None else o.area) - ex.area)
        failures += error > inherent
        table.append(
            {
                "sweep": sweep,
                "angle_rad": x,
                "exact_area": ex.area,
                "dempoly_relative_error": error / ex.area,
                "shapely_relative_error": abs(g.area - ex.area) / ex.area,
                "inherent_bound_relative": inherent / ex.area,
                "dempoly_rounding_bound_relative": own / ex.area,
                "failed": bool(error > inherent),
            }
        )
    with report.case(
        "clipping.coincident_edges",
        setup="(a) two 1 mm squares stacked with flush sides, pressed together by 1 µm, the pair turned by "
        "phi in (0, pi/2); (b) a square and its copy turned by theta = 1e-2..1e-16 rad about a point of "
        "an edge. Overlap area against the exact rational result; shapely for comparison.",
        theory=r"the overlap area is well conditioned in both (vertices known to $\varepsilon s$ move it "
        r"by $\varepsilon s L_O$): the inherent bound $\max(10^{-9} A, \, C \varepsilon s L_O)$ holds for "
        "any backward-stable clipper",
    ) as case:
        worst = max(r["dempoly_relative_error"] / r["inherent_bound_relative"] for r in table)
        fig = _coincident_figure(table)
        case.record(
            measured=worst,
            expected="<= 1 (error / inherent bound)",
            tolerance=1.0,
            passed=failures == 0,
            details={
                "why": r"inherent bound, as in clipping.shapely; dempoly's own rounding bound "
                r"$C \varepsilon \kappa_A$ ($\kappa_A = s L_O$: each crossing computed once) is listed per "
                "row for (b)",
                "failures": failures,
                "failures_by_sweep": dict(Counter(r["sweep"] for r in table if r["failed"])),
                "worst_relative_error_by_sweep": {
                    sweep: max(r["dempoly_relative_error"] for r in table if r["sweep"] == sweep)
                    for sweep in dict.fromkeys(r["sweep"] for r in table)
                },
                "table": table,
            },
        )
        case.figure(fig, "clipping_coincident_edges")
    assert case.passed, case.summary


def _coincident_figure(table: list[dict]):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    for ax, sweep, xlabel in (
        (axes[0], "flush, at the origin", "turn φ of the stack (rad)"),
        (axes[1], "flush, at (0.3, 0.2) m", "turn φ of the stack (rad)"),
        (axes[2], "crossing", "crossing angle θ (rad)"),
    ):
        rows = [r for r in table if r["sweep"] == sweep]
        x = np.array([r["angle_rad"] for r in rows])
        for key, label, style in (
            ("dempoly_relative_error", "dempoly", "o-"),
            ("shapely_relative_error", "shapely", "s-"),
            ("inherent_bound_relative", "inherent bound", "k--"),
        ):
            ax.plot(x, np.maximum([r[key] for r in rows], 1e-18), style, ms=3, label=label)
        if sweep == "crossing":
            ax.plot(
                x, [r["dempoly_rounding_bound_relative"] for r in rows], "C3:", label="C ε κ_A / A (dempoly)"
            )
            ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("relative error of the overlap area")
        ax.legend(fontsize=7)
    axes[0].set_title("flush stack of two squares, turned, at the origin", fontsize=9)
    axes[1].set_title("the same stack at (0.3, 0.2) m", fontsize=9)
    axes[2].set_title("square and its copy turned by θ about an edge point", fontsize=9)
    return fig
