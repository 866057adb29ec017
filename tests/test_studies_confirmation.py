"""The confirmation page's table (`dempoly.heaps.paper.comparison_table`, issue 19 item 7) on synthetic
statements, and `dempoly.heaps.studies.confirmation_page` on synthetic runs beside the committed pages."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dempoly.errors import InvalidParameterError
from dempoly.heaps import studies
from dempoly.heaps.paper import comparison_table

ROOT = Path(__file__).resolve().parents[1]


def found(*holds, texts=("slope", "friction", "dip")):
    return [
        {"paper": t, "measured": f"m{k}", "holds": h}
        for k, (t, h) in enumerate(zip(texts, holds, strict=True))
    ]


def test_comparison_table_sets_each_runs_verdict_under_its_statement():
    table = comparison_table([("A", found(True, False, None)), ("B", None), ("C", found(True, True, False))])
    lines = table.strip().splitlines()
    assert lines[0] == "| the paper says | A | B | C |"
    assert lines[2] == "| slope | yes: m0 | not run | yes: m0 |"
    assert lines[3] == "| friction | **no**: m1 | not run | yes: m1 |"
    assert lines[4].startswith("| dip | not measured")
    assert lines[5] == "| **statements holding** | **1 of 3** | **—** | **2 of 3** |"
    # a run without statement texts (the protocol map's rows) takes the others' texts
    bare = [{"measured": "x", "holds": False}] * 3
    assert comparison_table([("A", found(True, True, True)), ("map", bare)]).splitlines()[2] == (
        "| slope | yes: m0 | **no**: x |"
    )


def test_comparison_table_refuses_runs_of_other_statements():
    with pytest.raises(InvalidParameterError, match="different statements"):
        comparison_table(
            [("A", found(True, True, True)), ("B", found(True, True, True, texts=("a", "b", "c")))]
        )
    with pytest.raises(InvalidParameterError, match="different statements"):
        comparison_table(
            [("A", found(True, True, True)), ("B", found(True, True, texts=("slope", "friction")))]
        )


def test_confirmation_page_from_runs_and_the_committed_pages(tmp_path):
    committed = json.loads((ROOT / "validation" / "paper" / "paper.json").read_text())
    (tmp_path / "confirm50").mkdir()
    run = {**committed, "base": 50, "not_built": ["h3-base50-x"], "statements": found(*[True] * 7, texts=[
        s["paper"] for s in committed["statements"]])}  # fmt: skip
    (tmp_path / "confirm50" / "paper.json").write_text(json.dumps(run))
    data = studies.confirmation_page(
        tmp_path, ROOT / "validation" / "paper" / "paper.json",
        ROOT / "validation" / "studies" / "impact" / "protocol_map.json",
    )  # fmt: skip
    # default50 not run; confirm50 all seven; the committed base-100 page 3 of 7; the map's pick 6 of 7
    assert data["holding"] == [None, 7, sum(s["holds"] is True for s in committed["statements"]), 6]
    page = (tmp_path / "confirmation.md").read_text()
    assert "**Incomplete**" in page and "(0 of h2, 1 of h3)" in page and "default50/ has no page yet" in page
    assert "| **statements holding** | **—** | **7 of 7** |" in page
