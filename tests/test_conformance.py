"""The conformance kit (dempoly.conformance): dempoly passes all its own cases; an independent shapely and
scipy answer passes what it covers; each deliberately wrong answer fails exactly the cases its mistake
touches; unknown ids, malformed and old files are named errors."""

import importlib.util
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from dempoly.cli import main
from dempoly.conformance import (
    CASES_PATH,
    ConformanceFileError,
    UnknownCaseError,
    check_answers,
    dempoly_answers,
    load_answers,
    load_cases,
)

SCRIPTS = Path(__file__).resolve().parents[1] / "examples" / "conformance"
REFERENCE = Path(__file__).resolve().parents[1] / "validation" / "reference_data"


def _script(name):
    sys.path.insert(0, str(SCRIPTS))
    try:
        spec = importlib.util.spec_from_file_location(name, SCRIPTS / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module
    finally:
        sys.path.remove(str(SCRIPTS))


@pytest.fixture(scope="module")
def cases():
    return load_cases()


@pytest.fixture(scope="module")
def shapely_kit():
    return _script("shapely_answers"), _script("wrong_answers")


# The wrong answers are checked on the exact tier (the engine tier's tolerances are a time step's error:
# a mistake smaller than that passes there by design), on the collisions at 0.1 m/s (one per impact and
# law: the others differ only in speed), and on the longest trajectory (three 12-gons) only for the two
# mistakes no other trajectory touches (it has the only wall and the only thickness other than 1 m), to
# keep this test short.
LONG = "trajectory/three 12-gons land and rest on a floor"


def _checked(case, mistake) -> bool:
    if case["tier"] != "exact":
        return False
    if case["kind"] == "collision":
        return case["input"]["impact_speed_m_s"] == 0.1
    return case["id"] != LONG or mistake in ("ignore walls", "ignore thickness")


@pytest.fixture(scope="module")
def shapely_answers(shapely_kit, cases):
    right, _ = shapely_kit
    return right.answers(cases, "shapely_answers.py")


def test_the_cases_have_tiers_tolerances_and_provenance(cases):
    assert {c["kind"] for c in cases["cases"]} == {"overlap", "force", "collision", "trajectory"}
    assert {(c["kind"], c["tier"]) for c in cases["cases"]} >= {
        ("collision", "engine"),
        ("trajectory", "engine"),
    }
    overlaps = json.loads((REFERENCE / "overlaps.json").read_text())["cases"]
    ours = {c["id"]: c for c in cases["cases"]}
    for c in overlaps:
        assert ours[f"overlap/{c['name']}"]["expected"]["area"]["value"] == c["area"]["value"]
    for case in cases["cases"]:
        assert case["tier"] in ("exact", "engine")
        for name, q in case["expected"].items():
            assert {"value", "unit", "tolerance", "why", "method"} <= set(q), (case["id"], name)


def test_the_cases_and_the_answers_follow_the_json_schema(cases, shapely_answers):
    jsonschema = pytest.importorskip("jsonschema")
    schema = json.loads((CASES_PATH.parent / "schema-v2.json").read_text())
    jsonschema.validate(cases, schema)
    jsonschema.validate(shapely_answers, schema)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({"format": "dempoly-reference-answers", "version": 1, "answers": {}}, schema)


def test_dempoly_passes_every_one_of_its_own_cases_strict(cases, tmp_path, capsys):
    answers = dempoly_answers(cases)
    rows = check_answers(cases, answers)
    assert [(r.id, r.detail) for r in rows if r.status != "pass"] == []
    assert sum(r.kind == "collision" for r in rows) == 56  # 28 impacts, each in both tiers
    path = tmp_path / "dempoly.json"
    path.write_text(json.dumps(answers))
    assert main(["reference", "check", str(path), "--strict"]) == 0
    table = capsys.readouterr().out
    assert f"{len(cases['cases'])} passed, 0 failed, 0 missing" in table
    assert "collision   engine      28       0        0" in table


def test_the_collision_values_meet_the_linear_limit():
    """The stored ODE study: e of the face-on impact tends to exp(−ηπ/ω_d) of the linear law, its gap
    shrinking like v (the nonlinearity is δ_max/s ∝ v): the values start at δ = 0 with the damping on."""
    study = json.loads((REFERENCE / "collisions.json").read_text())["linear_limit"]
    m, Y, gamma, k = 5000.0 * 1e-6, 1e7, 0.1, 1e7 / 2  # a 1 mm square, 1 m thick; A/l → δ/2
    eta = gamma * math.sqrt(Y * m) / (2 * m)
    omega_d = math.sqrt(k / m - eta**2)
    assert study["limit"]["e"] == pytest.approx(math.exp(-eta * math.pi / omega_d), rel=1e-15)
    gaps = [row["e_gap"] for row in study["rows"]]
    speeds = [row["speed"] for row in study["rows"]]
    assert abs(gaps[-1]) < 1e-10  # 1e-8 m/s: within a tenth of the cases' 1e-9
    for (g0, v0), (g1, v1) in zip(
        zip(gaps, speeds, strict=True), zip(gaps[1:], speeds[1:], strict=True), strict=False
    ):
        assert g1 / g0 == pytest.approx(v1 / v0, rel=0.05)  # the gap ∝ v


def test_the_independent_shapely_answer_passes_everything_it_answers(
    cases, shapely_answers, tmp_path, capsys
):
    rows = check_answers(cases, shapely_answers)
    answered = [r for r in rows if r.status != "missing"]
    assert [(r.id, r.detail) for r in answered if r.status != "pass"] == []
    # it answers every exact-tier case, and of the engine tier the collisions (not the stack)
    assert {r.id for r in rows if r.status == "missing"} == {
        c["id"] for c in cases["cases"] if c["tier"] == "engine" and c["kind"] == "trajectory"
    }
    path = tmp_path / "shapely.json"
    path.write_text(json.dumps(shapely_answers))
    assert main(["reference", "check", str(path), "--tier", "exact", "--strict"]) == 0


def _u_n(case) -> float:
    """The normal relative velocity of a force case at its expected force point (from the case file)."""
    inp, ex = case["input"], case["expected"]
    S, n = np.array(ex["force_point"]["value"]), np.array(ex["normal"]["value"])

    def velocity(b):
        r = S - np.array(b["position"])
        return np.array(b["velocity"]) + b["omega"] * np.array([-r[1], r[0]])

    vj = np.zeros(2) if inp["wall"] is not None else velocity(inp["bodies"][1])
    return float((vj - velocity(inp["bodies"][0])) @ n)


def _touches(mistake: str, case: dict) -> bool:
    """Whether a mistake changes a case's answer beyond its tolerance, from the case's input and expected
    values alone (the reasoning in each branch)."""
    kind, inp = case["kind"], case["input"]
    p = inp.get("params", {})
    walls = (kind == "force" and inp["wall"] is not None) or (kind != "force" and bool(inp.get("walls")))
    pairs = kind != "overlap" and (
        (kind == "force" and inp["wall"] is None) or len(inp.get("bodies", [])) >= 2
    )  # body–body contacts: every multi-body case here makes its bodies touch
    movable_pairs = (
        pairs
        and not any(b.get("fixed") for b in inp["bodies"][1:2])
        and (kind != "trajectory" or sum(not b["fixed"] for b in inp["bodies"]) >= 2)
    )
    if mistake == "ignore walls":
        return walls
    # γ_n sqrt(Y m_red) ≈ 20 N s/m here: below 1e-12 m/s (rounding of a zero u_n) the damping moves F_n by
    # < 2e-11 N, under the force tolerance (1e-10 |F|, |F| > 1 N in these cases)
    moving = kind == "force" and abs(_u_n(case)) > 1e-12
    clamped = kind == "force" and not p["tensile"] and case["expected"]["f_n"]["value"] == 0.0
    if mistake == "ignore thickness":  # the masses change; forces only through the damping (u_n ≠ 0)
        if kind == "force":
            return inp["thickness_m"] != 1.0 and moving
        return kind != "overlap" and inp["thickness_m"] != 1.0
    if mistake == "always clamp":  # only where F_n < 0 under the tensile law
        if kind == "force":
            return p["tensile"] and case["expected"]["f_n"]["value"] < 0
        # every tensile impact ends pulling (F_n = γ sqrt(Y m) δ' < 0 at δ = 0); every tensile trajectory
        # here has contacts that open
        return kind != "overlap" and p["tensile"]
    if mistake == "cap at mu |F_n|":  # only with friction and F_n < 0
        if kind == "force":
            return p["mu"] > 0 and case["expected"]["f_n"]["value"] < 0
        return kind == "trajectory" and p["mu"] > 0 and p["tensile"]
    if mistake == "forces at v_half":  # Verlet with damped contacts (all of them)
        return kind == "trajectory" and inp["integrator"] == "verlet"
    if mistake == "l = |r_i| + |r_j|":  # body–body contacts under the paper's length (unless clamped at 0)
        return pairs and p["length"] == "paper" and not clamped
    if mistake == "force point at the chord's midpoint":  # every contact with a chord
        if kind == "overlap":
            return case["expected"]["contact"]["value"] and "contained" not in case["id"]
        return True
    if mistake == "damping with m_i + m_j":  # two movable bodies in contact, approaching or parting
        if kind == "force":  # (unless the clamp holds F_n at 0 either way)
            return movable_pairs and moving and not clamped
        return movable_pairs
    raise AssertionError(mistake)


MISTAKES = (
    "ignore walls",
    "ignore thickness",
    "always clamp",
    "cap at mu |F_n|",
    "forces at v_half",
    "l = |r_i| + |r_j|",
    "force point at the chord's midpoint",
    "damping with m_i + m_j",
)


@pytest.mark.parametrize("mistake", MISTAKES)
def test_each_wrong_answer_fails_exactly_the_cases_its_mistake_touches(
    mistake, cases, shapely_kit, shapely_answers
):
    _, wrong = shapely_kit
    assert set(wrong.WRONG) == set(MISTAKES)
    checked = {**cases, "cases": [c for c in cases["cases"] if _checked(c, mistake)]}
    ids = {c["id"] for c in checked["cases"]}
    answers = wrong.wrong_answers(checked, mistake, shapely_answers)
    rows = check_answers(
        checked, {**answers, "answers": {k: v for k, v in answers["answers"].items() if k in ids}}
    )
    failed = {r.id for r in rows if r.status == "fail"}
    expected = {c["id"] for c in checked["cases"] if _touches(mistake, c)}
    assert expected, "a mistake the kit cannot see"
    assert failed == expected, {
        "failed, not expected": failed - expected,
        "expected, passed": expected - failed,
    }
    assert all(r.status == "pass" for r in rows if r.id not in expected)


def test_missing_answers_are_listed_and_fail_only_when_strict(tmp_path, capsys, cases):
    path = tmp_path / "few.json"
    path.write_text(json.dumps({"format": "dempoly-reference-answers", "version": 2, "answers": {}}))
    assert main(["reference", "check", str(path)]) == 0
    assert f"0 passed, 0 failed, {len(cases['cases'])} missing" in capsys.readouterr().out
    assert main(["reference", "check", str(path), "--strict"]) == 1


def test_unknown_ids_malformed_and_old_files_are_named(tmp_path, cases, capsys):
    answers = {"format": "dempoly-reference-answers", "version": 2, "answers": {"overlap/squares!": {}}}
    with pytest.raises(UnknownCaseError, match="'overlap/squares!' \\(did you mean 'overlap/squares'\\?\\)"):
        check_answers(cases, answers)
    path = tmp_path / "array.json"
    path.write_text("[1, 2]")
    with pytest.raises(ConformanceFileError, match="is a JSON list, expected an object"):
        load_answers(path)
    assert main(["reference", "check", str(path)]) == 2
    assert "is a JSON list" in capsys.readouterr().err
    path.write_text(json.dumps({"format": "dempoly-reference-answers", "version": 1, "answers": {}}))
    with pytest.raises(ConformanceFileError, match="version 2, got 1 .*corrected every collision value"):
        load_answers(path)
    path.write_text(json.dumps({"format": "dempoly-reference-answers", "version": 99, "answers": {}}))
    with pytest.raises(ConformanceFileError, match="version 2, got 99"):
        load_answers(path)


def test_a_wrong_shape_fails_with_the_shape_named(cases):
    answers = dempoly_answers({"cases": [c for c in cases["cases"] if c["kind"] == "overlap"]})
    answers["answers"]["overlap/squares"]["normal"] = [1.0, 0.0, 0.0]
    rows = {r.id: r for r in check_answers(cases, answers, kinds=["overlap"])}
    assert rows["overlap/squares"].status == "fail" and "shape (3,)" in rows["overlap/squares"].detail
