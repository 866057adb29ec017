"""The benchmark command's sections run (at tiny sizes): speed is measured there, not here."""

from __future__ import annotations

import math

import pytest

from benchmarks import suite
from dempoly.engines import ENGINES


def test_the_profile_section_runs_for_every_engine():
    """`python -m benchmarks --only profile` stopped with an AttributeError (an old kernel signature)."""
    out = suite.profile_section(repeats=1, calls={"compiled": 1, "numpy": 1, "reference": 1}, base=4)
    assert set(out) == {e for e in ("reference", "numpy", "compiled") if e in ENGINES}
    for engine, r in out.items():
        assert r["candidate_pairs"] > 0, engine
        assert r["step_ms"] > 0.0 and math.isfinite(r["step_ms"]), engine
        assert all(v >= 0.0 for v in r["stages_ms"].values()), engine


@pytest.mark.skipif("compiled" not in ENGINES, reason="needs numba")
def test_the_command_writes_its_results(tmp_path):
    from benchmarks.__main__ import main

    assert (
        main(["--quick", "--only", "profile", "--out", str(tmp_path), "--machine", "smoke", "--lattice", "4"])
        == 0
    )
    assert (tmp_path / "smoke.json").exists() and (tmp_path / "smoke.md").exists()


def _bars(ax) -> list:
    from matplotlib.container import ErrorbarContainer

    return [c for c in ax.containers if isinstance(c, ErrorbarContainer)]


def test_the_scaling_figure_shows_the_repeats_range(tmp_path):
    """Each point of the committed scaling figure is a median with a bar from the fastest to the
    slowest repeat (drawn from the repeats in the JSON, not made up)."""
    import json
    from pathlib import Path

    import matplotlib

    matplotlib.use("Agg")
    from benchmarks import report

    results = json.loads((Path(report.__file__).parent / "results" / "xeon-2core.json").read_text())
    rows = results["scaling"]["rows"]
    low, high = report._repeat_range(rows)
    for r, lo, hi in zip(rows, low, high, strict=True):
        assert lo == min(r["timing"]["repeats_s"]) and hi == max(r["timing"]["repeats_s"])
        assert lo <= r["ms_per_step"] / 1e3 <= hi
    [path] = report.write_figures({"scaling": results["scaling"]}, tmp_path / "x")
    assert path.name == "x-scaling.png" and path.stat().st_size > 0


def test_the_heap_time_step_figure_shows_the_seed_range():
    """The poured heaps' points carry bars spanning their seeds' errors and wall times."""
    import json
    from pathlib import Path

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from benchmarks import heap_dt
    from dempoly.figures.heap_plots import figure_time_step

    path = Path(heap_dt.__file__).parent / "results" / "heap-dt-xeon-2core.json"
    results = json.loads(path.read_text())
    fig = figure_time_step(results)
    h1, h2, h3 = fig.axes[:3]
    assert not _bars(h1)  # one build per dt: no spread drawn
    rows = [r for r in results["h2"]["rows"] if r["k"] != results["h2"]["finest_k"] and r["error_S_zz_Pa"]]
    zz = _bars(h2)[0]
    xbars, ybars = zz.lines[2]  # (data line, caps, bars): matplotlib draws the x bars first
    for segment, r in zip(ybars.get_segments(), rows, strict=True):
        assert segment[:, 1].min() == pytest.approx(min(r["rms_dS_zz_per_seed_Pa"]))
        assert segment[:, 1].max() == pytest.approx(max(r["rms_dS_zz_per_seed_Pa"]))
    for segment, r in zip(xbars.get_segments(), rows, strict=True):
        assert segment[:, 0].min() == pytest.approx(min(r["wall_time_s"]))
        assert segment[:, 0].max() == pytest.approx(max(r["wall_time_s"]))
    assert _bars(h3)
    plt.close(fig)
