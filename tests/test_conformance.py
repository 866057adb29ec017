"""The conformance kit (dempoly.conformance): dempoly passes its own cases; an independent shapely answer
passes the geometry cases and a deliberately wrong one fails them; missing answers and bad files are named."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from dempoly.cli import main
from dempoly.conformance import (
    CASES_PATH,
    ConformanceFileError,
    check_answers,
    dempoly_answers,
    load_answers,
    load_cases,
)

SCRIPTS = Path(__file__).resolve().parents[1] / "examples" / "conformance"
REFERENCE = Path(__file__).resolve().parents[1] / "validation" / "reference_data"


@pytest.fixture(scope="module")
def cases():
    return load_cases()


def test_the_cases_are_the_reference_data_with_tolerances_and_provenance(cases):
    kinds = {c["kind"] for c in cases["cases"]}
    assert kinds == {"overlap", "force", "collision", "trajectory"}
    overlaps = json.loads((REFERENCE / "overlaps.json").read_text())["cases"]
    ours = {c["id"]: c for c in cases["cases"]}
    for c in overlaps:
        assert ours[f"overlap/{c['name']}"]["expected"]["area"]["value"] == c["area"]["value"]
    for case in cases["cases"]:
        for name, q in case["expected"].items():
            assert {"value", "unit", "tolerance", "why", "method"} <= set(q), (case["id"], name)


def test_the_cases_and_the_answers_follow_the_json_schema(cases, tmp_path):
    jsonschema = pytest.importorskip("jsonschema")
    schema = json.loads((CASES_PATH.parent / "schema-v1.json").read_text())
    jsonschema.validate(cases, schema)
    jsonschema.validate(json.loads(_script_answers(tmp_path, "shapely_answers").read_text()), schema)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({"format": "dempoly-reference-answers", "version": 2, "answers": {}}, schema)


def test_dempoly_passes_its_own_cases(cases):
    rows = check_answers(cases, dempoly_answers(cases))
    assert {r.status for r in rows if r.kind != "collision"} == {"pass"}
    assert all(r.status == "missing" for r in rows if r.kind == "collision")


def _script_answers(tmp_path, script):
    cases_file = tmp_path / "cases.json"
    assert main(["reference", "cases", "-o", str(cases_file)]) == 0
    out = tmp_path / f"{script}.json"
    done = subprocess.run([sys.executable, str(SCRIPTS / f"{script}.py"), str(cases_file), str(out)],
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert done.returncode == 0, done.stderr
    return out


def test_an_independent_shapely_answer_passes_the_geometry_cases(tmp_path, capsys):
    answers = _script_answers(tmp_path, "shapely_answers")
    assert main(["reference", "check", str(answers), "--kind", "overlap"]) == 0
    table = capsys.readouterr().out
    assert "11 passed, 0 failed, 0 missing" in table


def test_a_wrong_answer_fails(tmp_path, capsys):
    answers = _script_answers(tmp_path, "wrong_answers")
    assert main(["reference", "check", str(answers), "--kind", "overlap"]) == 1
    table = capsys.readouterr().out
    assert "FAIL" in table and "normal: error/tolerance" in table and "force_point" in table


def test_missing_answers_are_listed_and_fail_only_when_strict(tmp_path, capsys, cases):
    path = tmp_path / "few.json"
    path.write_text(json.dumps({"format": "dempoly-reference-answers", "version": 1, "answers": {}}))
    assert main(["reference", "check", str(path)]) == 0
    assert f"0 passed, 0 failed, {len(cases['cases'])} missing" in capsys.readouterr().out
    assert main(["reference", "check", str(path), "--strict"]) == 1


def test_a_wrong_shape_or_format_is_named(tmp_path, cases):
    answers = dempoly_answers({"cases": [c for c in cases["cases"] if c["kind"] == "overlap"]})
    answers["answers"]["overlap/squares"]["normal"] = [1.0, 0.0, 0.0]
    rows = {r.id: r for r in check_answers(cases, answers, kinds=["overlap"])}
    assert rows["overlap/squares"].status == "fail" and "shape (3,)" in rows["overlap/squares"].detail
    path = tmp_path / "old.json"
    path.write_text(json.dumps({"format": "dempoly-reference-answers", "version": 99, "answers": {}}))
    with pytest.raises(ConformanceFileError, match="version 1, got 99"):
        load_answers(path)
