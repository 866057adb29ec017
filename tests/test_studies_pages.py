"""The committed study pages are what the code writes from the committed heap records.

Each study's page (`validation/studies/<folder>/<study>.md`) is written by ``python -m
dempoly.heaps.studies <study> --page-only`` from the heaps' ``summary.json`` and ``profiles.json`` in its
folder. Written again here into a copy of the folder, every page must come out the same, line for line,
but for the command that wrote it (the committed pages name the run's own command, with its folder and
``--resume``): a page edited by hand, or left behind by a change of the code that writes it, fails here.
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest

from dempoly.cli.studies import main

STUDIES = Path(__file__).resolve().parents[1] / "validation" / "studies"
COMMAND = re.compile(r"`python -m dempoly[^`]*`")

# (study, folder, page); study b and its protocol map at the base their folder's run used (its
# impact.json): the complete base-20 run in impact/, the design's base 50, as far as it has run, in
# impact/base50/
PAGES = [
    ("disorder", "disorder", "disorder.md"),
    ("impact", "impact", "impact.md"),
    ("map", "impact", "protocol_map.md"),
    ("history", "history", "history.md"),
    ("compliance", "compliance", "compliance.md"),
    ("poured", "compliance", "poured.md"),
    ("stiffness", "compliance", "stiffness.md"),
    ("mupath", "mupath", "mupath.md"),
]
PAGES += [(study, "impact/base50", page) for study, folder, page in PAGES if folder == "impact"]


def _lines(path: Path) -> list[str]:
    return [COMMAND.sub("`…`", line) for line in path.read_text(encoding="utf-8").splitlines()]


@pytest.fixture(scope="module")
def copy(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("studies")
    for folder in {f for _, f, _ in PAGES if "/" not in f}:
        shutil.copytree(STUDIES / folder, out / folder)
    return out


@pytest.mark.parametrize("study, folder, page", PAGES, ids=[f"{f}/{p}" for _, f, p in PAGES])
def test_a_committed_study_page_is_what_its_records_give(copy, study, folder, page, capsys):
    args = [study, "--page-only", "--out", str(copy / folder)]
    if study in ("impact", "map"):
        args += ["--base", str(json.loads((STUDIES / folder / "impact.json").read_text())["bases_run"][0])]
    (copy / folder / page).unlink()  # written again, not left over
    assert main(args) == 0
    capsys.readouterr()
    assert _lines(copy / folder / page) == _lines(STUDIES / folder / page)
