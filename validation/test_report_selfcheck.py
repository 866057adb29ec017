"""The report machinery itself: a recorded case lands in report.json with every field."""

import json


def test_report_records_cases(report, tmp_path):
    from dempoly.testing.report import Report

    r = Report(tmp_path, "quick")
    with r.case("selfcheck.pass", setup="s", theory="t") as case:
        case.record(measured=1.0, expected=1.0, tolerance=0.1, passed=True, details={"why": "w"})
    try:
        with r.case("selfcheck.error") as case:
            raise ValueError("boom")
    except ValueError:
        pass
    data = json.loads((tmp_path / "report.json").read_text())
    assert data["mode"] == "quick" and "dempoly_version" in data
    first, second = data["cases"]
    assert set(first) >= {"name", "measured", "expected", "tolerance", "passed", "wall_time_s", "details"}
    assert first["passed"] is True and second["passed"] is False and "boom" in second["details"]["error"]
    assert "selfcheck.error" in (tmp_path / "report.md").read_text()
