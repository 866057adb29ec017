"""The heap time-step study's computation (dempoly.heaps.time_step), on the runs of the committed studies
(benchmarks/results/heap-dt-*.json): analysing their run records again gives the errors, the spread and
the choice the studies wrote, and the command line's Markdown is the committed page. No heap is built
here; the validation case ``work_precision.heap`` builds small ones."""

import json
import warnings
from pathlib import Path

import pytest

from benchmarks.heap_dt import markdown
from dempoly.heaps.time_step import H1_THRESHOLD, analyse, job_name

RESULTS = Path(__file__).resolve().parents[1] / "benchmarks" / "results"
STUDIES = sorted(RESULTS.glob("heap-dt*.json"))


def _analysed(data: dict) -> dict:
    runs = data["runs"]
    with warnings.catch_warnings():
        # a seed that failed at one dt leaves bins with fewer than two seeds: numpy warns, the study
        # records None there
        warnings.simplefilter("ignore", RuntimeWarning)
        return analyse(
            [r for r in runs if r["kind"] == "h1" and "relax_energy" not in r],
            [r for r in runs if r["kind"] == "h2"],
            [r for r in runs if r["kind"] == "h1" and "relax_energy" in r],
            [r for r in runs if r["kind"] == "h3"],
        )


def test_there_are_committed_studies():
    assert len(STUDIES) >= 4, STUDIES


@pytest.mark.parametrize("path", STUDIES, ids=lambda p: p.stem)
def test_a_committed_study_analyses_to_what_it_wrote(path):
    data = json.loads(path.read_text())
    fresh = _analysed(data)
    assert fresh["chosen"] == data["chosen"]
    for name in ("h1", "h1_equal_time", "h2", "h3"):
        assert (name in fresh) == (name in data), name
        if name in data:
            # the first study was written before the pour (clearance, impact speed) was recorded
            shared = set(fresh[name]) & set(data[name])
            assert set(data[name]) <= set(fresh[name]) and len(shared) >= 5, name
            assert {k: fresh[name][k] for k in shared} == {k: data[name][k] for k in shared}, name
    if "h1" in data:
        assert data["h1"]["threshold"] == H1_THRESHOLD


@pytest.mark.parametrize("path", STUDIES, ids=lambda p: p.stem)
def test_the_command_line_writes_the_committed_page(path):
    assert markdown(json.loads(path.read_text())) == path.with_suffix(".md").read_text()


def test_a_job_is_cached_under_every_field_that_changes_its_build():
    job = {"kind": "h2", "base": 30, "mu": 0.6, "seed": 3, "k": 20}
    names = {
        job_name(job),
        job_name({**job, "k": 50}),
        job_name({**job, "seed": 4}),
        job_name({**job, "clearance": 40.0}),
        job_name({**job, "relax_energy": 0.0}),
    }
    assert len(names) == 5
    assert job_name(job) == "h2-base30-mu0.6-seed3-tc20"  # the names of the studies' caches on disk


def test_the_figure_has_a_panel_per_heap():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from dempoly.figures.heap_plots import figure_time_step

    data = json.loads((RESULTS / "heap-dt-xeon-2core.json").read_text())
    fig = figure_time_step(data)
    try:
        heaps = [name for name in ("h1", "h2", "h3") if data.get(name)]
        assert len(heaps) >= 2 and [ax.get_xscale() for ax in fig.axes] == ["log"] * len(heaps)
        assert [ax.get_title().split(",")[0] for ax in fig.axes] == heaps
        assert any(f"chosen dt = t_c/{data['chosen']['k']}" in t.get_text() for t in fig.texts)
    finally:
        plt.close(fig)
