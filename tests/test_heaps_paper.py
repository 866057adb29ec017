"""The paper command (dempoly.heaps.paper): jobs, the page with every statement, --page-only."""

import json

import pytest

from dempoly import InvalidParameterError
from dempoly.cli import main
from dempoly.figures.heap_plots import draw_paper_figures
from dempoly.heaps import paper, run_jobs
from dempoly.heaps.ensemble import found_outcomes


def test_jobs_are_h1_at_three_mu_then_h2_h3_by_turns():
    jobs = paper.jobs(base=20, seeds=3)
    assert [(p.kind, p.mu) for p in jobs[:3]] == [("h1", 0.0), ("h1", 0.3), ("h1", 0.6)]
    assert [p.kind for p in jobs[3:]] == ["h2", "h3"] * 3
    assert [p.stream for p in jobs[3:]] == [0, 0, 1, 1, 2, 2]
    assert all(p.base == 20 for p in jobs)


def test_paper_page_sets_each_statement_beside_its_figure(tmp_path, capsys):
    out = tmp_path / "paper"
    # the paper's jobs at a tiny base, relaxed briefly (what `dempoly paper` runs, minus the time)
    jobs = [p.replace(max_relax_time=0.01) for p in paper.jobs(base=5, seeds=2)]
    outcomes = run_jobs(jobs, out, workers=2, use_dask=False, report=None)
    assert all(o.ok for o in outcomes)
    paper.write(out, outcomes, wall_time_s=1.0)
    data = json.loads((out / "paper.json").read_text())
    page = (out / "paper.md").read_text()
    assert len(data["statements"]) == 7 and len(data["runs"]) == 7
    for s in data["statements"]:
        assert s["paper"] in page and isinstance(s["holds"], bool)
    # a run stopped before any h3 finished: its page says what was not measured
    partial = paper.write(out, [o for o in outcomes if o.params.kind != "h3"], wall_time_s=1.0)
    assert "not measured (no heap finished)" in partial["paper_md"].read_text()
    # the heaps never draw: the caller hands the page its drawer (what `dempoly paper` passes)
    assert set(paper.write(out, outcomes, wall_time_s=1.0)) == {"paper_md", "paper_json"}
    assert not (out / "fig2.png").exists()
    written = paper.write(out, outcomes, wall_time_s=1.0, draw=draw_paper_figures)
    assert list(written) == ["paper_md", "paper_json", "fig2", "fig3"]
    for name in ("fig2.png", "fig3.png"):
        assert (out / name).stat().st_size > 10_000
    # the page again from what is on disk, building nothing (the same jobs: --page-only finds them)
    page = (out / "paper.md").read_text()
    (out / "paper.md").unlink()
    again = found_outcomes(jobs, out)
    assert [o.ok for o in again] == [True] * 7
    found = paper.write(out, again, wall_time_s=1.0)
    assert found["paper_md"].read_text().splitlines()[4:12] == page.splitlines()[4:12]


def test_page_only_without_heaps_is_a_named_error(tmp_path, capsys):
    argv = ["paper", "--out", str(tmp_path), "--base", "5", "--seeds", "1", "--page-only"]
    # the command prints dempoly's errors as one line with exit status 2; --debug raises them
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("dempoly: error: ") and "at least one finished heap" in err
    with pytest.raises(InvalidParameterError, match="at least one finished heap"):
        main(["--debug", *argv])
