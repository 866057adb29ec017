"""The heap measures (dempoly.heaps.measures) against closed forms."""

import math

import numpy as np
import pytest

from dempoly.geometry import regular_polygon
from dempoly.heaps import measures
from dempoly.heaps.params import CIRCUMRADIUS, ROW_HEIGHT, SPACING


def _lattice(nx: int, ny: int, spacing: float = 1.0):
    """Sites of a hexagonal lattice (rows shifted by half a spacing) and its nearest-neighbour pairs."""
    h = 0.5 * math.sqrt(3.0) * spacing
    sites = np.array([((i + 0.5 * (j % 2)) * spacing, j * h) for j in range(ny) for i in range(nx)])
    d = np.hypot(*(sites[:, None] - sites[None]).transpose(2, 0, 1))
    i, j = np.nonzero(np.triu(np.abs(d - spacing) < 1e-9, 1))
    return sites, i, j


def test_psi6_of_a_hexagonal_lattice_is_one_and_of_a_square_lattice_zero():
    sites, i, j = _lattice(8, 6)
    psi = measures.psi6(sites, i, j, len(sites))
    assert np.abs(psi) == pytest.approx(np.ones(len(sites)), abs=1e-12)  # edge sites too: bonds at k·60°
    assert measures.ordered_fraction(psi) == 1.0
    # square lattice: bonds at 0°, 90°, 180°, 270°, exp(6iθ) = 1, −1, 1, −1: an interior site has ψ₆ = 0
    xy = np.array([(x, y) for y in range(5) for x in range(5)], dtype=float)
    d = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1))
    i, j = np.nonzero(np.triu(np.abs(d - 1.0) < 1e-9, 1))
    psi = measures.psi6(xy, i, j, len(xy))
    interior = (xy[:, 0] % 4 != 0) & (xy[:, 1] % 4 != 0)
    assert np.abs(psi[interior]) == pytest.approx(np.zeros(interior.sum()), abs=1e-12)
    assert measures.ordered_fraction(psi, interior) == 0.0


def test_contact_anisotropy_of_isotropic_and_of_a_known_distribution():
    theta = 2 * np.pi * np.arange(360) / 360
    normals = np.column_stack((np.cos(theta), np.sin(theta)))
    assert measures.contact_anisotropy(normals)["a_c"] == pytest.approx(0.0, abs=1e-12)
    # P(θ) ∝ 1 + a cos 2(θ − θ₀) as weights on an even grid: the sums are exact quadratures, a_c = a
    a, theta0 = 0.4, math.radians(70.0)
    weights = 1 + a * np.cos(2 * (theta - theta0))
    result = measures.contact_anisotropy(normals, weights)
    assert result["a_c"] == pytest.approx(a, abs=1e-12)
    assert result["theta_c_deg"] == pytest.approx(70.0, abs=1e-9)
    # a normal and its opposite are one direction: flipping half of them changes nothing
    flipped = np.where((np.arange(360) % 2 == 0)[:, None], -normals, normals)
    assert measures.contact_anisotropy(flipped, weights)["a_c"] == pytest.approx(a, abs=1e-12)
    # all normals vertical: P is concentrated, a_c = 2
    assert measures.contact_anisotropy([[0.0, 1.0], [0.0, -1.0]])["a_c"] == pytest.approx(2.0)


def test_dip_of_a_tent_is_zero_and_of_a_known_dip_profile():
    x = np.arange(-15, 16, dtype=float)  # 31 bins, x = 0 in the middle; the central third: bins 10 … 20
    assert measures.dip(1.0 - np.abs(x) / 20.0) == 0.0
    # a volcano: S rises from 0.7 at the centre to 1 at |x| = 5, then falls; inside the central third
    # (|x| ≤ 5) its maximum is 1, the peak is 1: D = (1 − 0.7) / 1
    s = np.where(np.abs(x) <= 5, 0.7 + 0.06 * np.abs(x), 1.0 - (np.abs(x) - 5) / 12.0)
    assert measures.dip(s) == pytest.approx(0.3, abs=1e-12)
    s[15] = np.nan
    assert math.isnan(measures.dip(s))


def test_packing_fraction_of_the_hexagonal_lattice_of_12_gons():
    # 12-gons face to face on the lattice: area 3R² per site, (√3/2)·d² of plane per site
    expected = 3 * CIRCUMRADIUS**2 / (0.5 * math.sqrt(3) * SPACING**2)
    sites = [((i + 0.5 * (j % 2)) * SPACING, j * ROW_HEIGHT) for j in range(-2, 12) for i in range(-2, 14)]
    shapes = [regular_polygon(12, CIRCUMRADIUS, math.pi / 12) + c for c in sites]
    # a rectangle of whole cells (d × 2h, two sites each), anywhere: the fraction is exact
    box = (0.37 * SPACING, 10.37 * SPACING, 0.21 * ROW_HEIGHT, 8.21 * ROW_HEIGHT)
    assert measures.packing_fraction(shapes, box) == pytest.approx(expected, rel=1e-9)


def test_seed_statistics_with_students_t():
    s = measures.seed_statistics([1.0, 2.0, 3.0, 4.0, 5.0, math.nan])
    assert s["n"] == 5 and s["mean"] == 3.0 and s["std"] == pytest.approx(math.sqrt(2.5))
    assert s["sem"] == pytest.approx(math.sqrt(0.5))
    t_975_4 = 2.7764451051977987  # Student's t quantile, 4 degrees of freedom (tables: 2.776)
    assert s["ci95"] == pytest.approx([3 - t_975_4 * math.sqrt(0.5), 3 + t_975_4 * math.sqrt(0.5)])


def test_study_a_verdict_and_the_folded_seed_mean_dip():
    from dempoly.heaps import studies

    t = studies.CRITERIA["disorder"]["dip_threshold"]
    assert studies.verdict([0.0, t / 2], t) == "hump"
    assert studies.verdict([1.5 * t, 3 * t], t) == "dip"
    assert studies.verdict([t / 2, 2 * t], t) == "undecided"
    assert studies.verdict([float("nan"), 1.0], t) == "undecided"
    # a volcano tilted by an odd term: folding removes the tilt, D is the symmetric part's
    x = np.arange(-15, 16, dtype=float)
    volcano = np.where(np.abs(x) <= 5, 0.7 + 0.06 * np.abs(x), 1.0 - (np.abs(x) - 5) / 12.0)
    assert studies.folded_dip(volcano + 0.01 * x) == pytest.approx(0.3, abs=1e-12)
    # seeds that all have the same profile: every resample is that profile, the interval collapses
    same = studies.bootstrap_dip(np.tile(volcano, (5, 1)), resamples=50)
    assert same["D"] == pytest.approx(0.3) and same["ci95"] == pytest.approx([0.3, 0.3])


def test_study_c_criterion_needs_both_a_dip_difference_and_more_anisotropy():
    from dempoly.heaps import studies

    # the private rule is the thing under test: study c's page states its verdict through it
    def row(protocol, d_mean, d_sem, a_c, n=16):
        stat = {"mean": d_mean, "sem": d_sem, "n": n}
        return {
            "group": {"protocol": protocol},
            "measures": {"D": stat, "a_c": {"mean": a_c, "sem": 0.0, "n": n}},
        }

    k = studies.CRITERIA["history"]["dip_difference_in_se"]
    se = 0.03 * 2**0.5  # combined standard error of two groups with s.e. 0.03 each
    above = studies._history_verdict(
        [row("point", 0.1 + 1.01 * k * se, 0.03, 0.3), row("rain", 0.1, 0.03, 0.2)]
    )
    assert above["holds"] and above["combined_se"] == pytest.approx(se)
    below = studies._history_verdict(
        [row("point", 0.1 + 0.99 * k * se, 0.03, 0.3), row("rain", 0.1, 0.03, 0.2)]
    )
    assert not below["holds"]
    isotropic = studies._history_verdict([row("point", 0.5, 0.01, 0.2), row("rain", 0.1, 0.01, 0.3)])
    assert not isotropic["holds"]  # a dip difference without more anisotropy for the point source
    one_each = studies._history_verdict([row("point", 0.5, 0.01, 0.3, n=1), row("rain", 0.1, 0.01, 0.2, n=1)])
    assert one_each["holds"] is None


def test_the_protocol_map_rule_picks_most_statements_then_the_lower_speed_then_the_first_grains():
    from dempoly.heaps import studies

    def row(grains, speed, count, h2=2, h3=2):
        return {"grains": grains, "impact_speed_m_s": speed, "count": count, "h2": h2, "h3": h3}

    g1, g2, g3 = studies.IMPACT["grains"]
    rows = [row(g1, 0.42, 4), row(g2, 0.88, 5), row(g3, 0.42, 5), row(g1, 1.38, 6, h3=1)]
    assert studies.choose_protocol(rows) == row(g3, 0.42, 5)  # 6 of 7 has one h3 heap: not eligible
    assert studies.choose_protocol([row(g3, 0.88, 5), row(g2, 0.88, 5)]) == row(g2, 0.88, 5)
    assert studies.choose_protocol([row(g1, 0.42, 7, h2=1)]) is None


def test_central_share_is_the_central_thirds_part_of_the_load():
    from dempoly.heaps import studies

    # 9 bins: the central third is bins 3, 4, 5 (`measures.dip`'s); written out by hand
    s = np.array([1.0, 1.0, 1.0, 2.0, 3.0, 2.0, 1.0, 1.0, np.nan])
    assert studies.central_share(s) == pytest.approx(7.0 / 12.0)
    assert studies.central_share(np.ones(9)) == pytest.approx(1.0 / 3.0)
    assert math.isnan(studies.central_share(np.zeros(9)))


def test_study_d_poured_criterion_needs_the_same_dip_verdict_and_the_same_central_share():
    from dempoly.heaps import studies

    rng = np.random.default_rng(5)
    x = np.linspace(-1.0, 1.0, 9)
    hump = 1.0 - 0.6 * x**2  # no minimum under the apex
    volcano = hump - 0.5 * np.exp(-(x**2) / 0.02)  # a deep minimum in the centre bin

    def heaps(shape, n=8, noise=0.01):
        return [shape + noise * rng.standard_normal(shape.size) for _ in range(n)]

    # the same heaps mirrored about the axis: the same dip and shares, a difference of exactly 0
    fixed = heaps(hump)
    same = studies.poured_compliance_verdict(fixed, [h[::-1] for h in fixed])
    assert same["holds"] and same["same_dip"] and not same["fixed"]["dip_significant"]
    assert same["share_difference"] == pytest.approx(0.0, abs=1e-15)
    # a dip on springs only: the verdicts differ, whatever the shares do
    dipped = studies.poured_compliance_verdict(heaps(hump), heaps(volcano))
    assert dipped["springs"]["dip_significant"] and not dipped["same_dip"] and not dipped["holds"]
    # no dip either way, but the load moves out of the centre by far more than 2 combined s.e.
    flatter = studies.poured_compliance_verdict(heaps(hump), heaps(1.0 - 0.2 * x**2))
    k = studies.CRITERIA["compliance_poured"]["share_in_se"]
    assert flatter["same_dip"] and abs(flatter["share_difference"]) > k * flatter["combined_se"]
    assert not flatter["holds"]
    one = studies.poured_compliance_verdict(heaps(hump, n=1), heaps(hump))
    assert one["holds"] is None


def test_study_d_stiffness_sweep_holds_only_when_every_stiffness_holds(monkeypatch):
    from dempoly.heaps import studies

    rng = np.random.default_rng(6)
    x = np.linspace(-1.0, 1.0, 9)
    hump = 1.0 - 0.6 * x**2
    volcano = hump - 0.5 * np.exp(-(x**2) / 0.02)

    def heaps(shape, n=8):
        return [shape + 0.01 * rng.standard_normal(shape.size) for _ in range(n)]

    ks = studies.COMPLIANCE_STIFFNESS["base_springs"]
    fixed = heaps(hump)
    alike = {None: fixed, **{k: [h[::-1] for h in fixed] for k in ks}}  # mirrored: each K holds
    verdict = studies.stiffness_verdict(alike)
    assert verdict["holds"] is True and set(verdict["by_k"]) == {f"{k:g}" for k in ks}
    # one stiffness that digs a dip fails the sweep, however the others do
    verdict = studies.stiffness_verdict({**alike, ks[0]: heaps(volcano)})
    assert verdict["holds"] is False and not verdict["by_k"][f"{ks[0]:g}"]["holds"]
    # a stiffness not built yet: not decided while the others hold; a failing one still fails
    missing = {k: v for k, v in alike.items() if k != ks[-1]}
    assert studies.stiffness_verdict(missing)["holds"] is None
    assert studies.stiffness_verdict({**missing, ks[0]: heaps(volcano)})["holds"] is False
    # the sweep is judged by its own criterion's bound: with none left (0 s.e.), mirrored heaps fail too
    monkeypatch.setitem(studies.CRITERIA, "compliance_stiffness", {"share_in_se": 0.0})
    assert studies.stiffness_verdict(alike)["holds"] is False
    # the jobs: each stream on the fixed floor and on every K, the poured set's among them
    jobs = {p.label for p in studies.compliance_stiffness_jobs(2, 6)}
    assert {p.label for p in studies.compliance_poured_jobs(2, 6)} < jobs and len(jobs) == 2 * (1 + len(ks))
