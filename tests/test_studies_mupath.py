"""Study e, h1 and μ (`dempoly.heaps.studies`): its criterion's logic on synthetic figures, its measure
against the paper page's, its "ten times longer" counted in windows, and the staged relaxation against
the same heap built in one go (bit for bit), end to end on a small h1."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from dempoly.errors import InvalidParameterError
from dempoly.heaps import studies
from dempoly.heaps.params import HeapParams
from dempoly.heaps.result import load_record

ROOT = Path(__file__).resolve().parents[1]
PAPER_HEAPS = ROOT / "validation" / "paper" / "heaps"


def verdict(drift, change, path, relaxed=(True, True)):
    mus = studies.MU_PATH["mu"]
    return studies.mu_path_verdict(
        dict(zip(mus, drift, strict=True)),
        dict(zip(mus, change, strict=True)),
        dict(zip(mus, path, strict=True)),
        dict(zip(mus, relaxed, strict=True)),
    )


def test_mu_path_criterion_names_each_outcome():
    crit = studies.CRITERIA["mu_path"]
    small, big = 0.5 * crit["settled"], 2.0 * crit["settled"]
    bound = crit["paper_bound"]
    # static (drift below at both μ), FIRE elsewhere at one μ: path dependence
    assert verdict((small, small), (0.11, 0.09), (small, big))["outcome"] == "path dependence"
    # static, FIRE in the same state at both: friction's own static state
    assert verdict((small, small), (0.11, 0.09), (small, small))["outcome"] == "friction's static state"
    # static, but a FIRE heap cut at its cap: the path is not decided
    out = verdict((small, small), (0.11, 0.09), (big, big), relaxed=(True, False))
    assert out["outcome"] == "static, path not decided"
    # drift at one μ, and after 10× the change with μ below the paper's bound at both: unfinished
    assert verdict((small, big), (0.5 * bound, 0.9 * bound), (big, big))["outcome"] == "unfinished relaxation"
    # drift, but the change stays at the bound at one μ: partly
    out = verdict((big, small), (0.5 * bound, bound), (big, big))
    assert out["outcome"] == "partly unfinished relaxation"
    # the drift criterion is strict: a drift exactly at it is movement
    assert (
        verdict((crit["settled"], small), (0.5, 0.5), (small, small))["outcome"]
        == "partly unfinished relaxation"
    )
    # a provisional verdict says how long the longest relaxation ran
    mus = studies.MU_PATH["mu"]
    short = studies.mu_path_verdict({m: small for m in mus}, {m: 0.1 for m in mus}, {m: big for m in mus},
                                    {m: True for m in mus}, multiple=4)  # fmt: skip
    assert short["outcome"] == "path dependence" and "relaxed 4× longer" in short["text"]
    # a μ missing anywhere: not decided
    assert studies.mu_path_verdict({mus[0]: small}, {}, {}, {})["outcome"] is None


def test_profile_change_takes_the_largest_bin_of_either_stress():
    a = SimpleNamespace(S_zz=np.array([1.0, 2.0, 3.0]), S_xz=np.array([0.0, 0.0, 0.0]))
    b = SimpleNamespace(S_zz=np.array([1.0, 2.5, 3.0]), S_xz=np.array([0.0, -0.75, np.nan]))
    assert studies.profile_change(a, b, peak=3.0) == pytest.approx(0.75 / 3.0, abs=1e-15)
    b.S_xz = np.zeros(3)
    assert studies.profile_change(a, b, peak=2.0) == pytest.approx(0.25, abs=1e-15)


def test_the_measure_is_the_paper_pages():
    """On the committed base-100 heaps, `profile_change` gives the paper page's 0.110 and 0.088 (written
    by `dempoly.heaps.paper.statements` into paper.json)."""
    page = json.loads((ROOT / "validation" / "paper" / "paper.json").read_text())
    said = next(s for s in page["statements"] if "friction coefficient" in s["paper"])["data"]
    ref = load_record(PAPER_HEAPS / "h1-base100-mu0-seed0-fire").profile()
    peak = float(np.nanmax(ref.S_zz))
    for mu in studies.MU_PATH["mu"]:
        p = load_record(PAPER_HEAPS / f"h1-base100-mu{mu:g}-seed0").profile()
        assert studies.profile_change(p, ref, peak) == pytest.approx(said[f"{mu:g}"], rel=1e-9)


def test_ten_times_longer_is_ten_times_the_defaults_windows():
    summary = json.loads((PAPER_HEAPS / "h1-base100-mu0.3-seed0" / "summary.json").read_text())
    window, dt = summary["relaxation"]["window_steps"], summary["dt_s"]
    n = studies.default_windows(summary)
    assert n * window == summary["steps"]  # 38 windows of 2449 steps at base 100
    params = studies.longer_params(HeapParams.from_dict(summary["parameters"]), summary, 10)
    assert params.relax_energy == 0.0
    # relax stops at the first window's end at or past the cap: after exactly 10 n windows
    assert (10 * n - 1) * window * dt < params.relax_time_cap() < 10 * n * window * dt
    bad = {**summary, "steps": summary["steps"] + 1}
    with pytest.raises(InvalidParameterError, match="not whole windows"):
        studies.default_windows(bad)


def test_staged_relaxation_is_the_one_go_heap_and_the_page(tmp_path, monkeypatch):
    """A small study e end to end: the staged heaps equal, bit for bit, the heap their parameters build
    in one go, and the page's figures are those of the records."""
    from dempoly.heaps import build, load
    from dempoly.heaps.ensemble import found_outcomes, run_job

    monkeypatch.setitem(studies.MU_PATH, "longer", 3)
    heaps = tmp_path / "heaps"
    jobs = studies.mu_path_jobs(base=7)
    for p in jobs:
        run_job(p, str(heaps / p.label))
    outcomes = found_outcomes(jobs, heaps)
    assert all(o.ok for o in outcomes)
    defaults = [o for o in outcomes if o.params.relaxer == "dynamic"]
    studies.run_longer(heaps, defaults, workers=1)
    first = defaults[0]
    staged = load(studies.stage_folder(heaps, first.params, 3))
    one_go = build(studies.longer_params(first.params, first.summary, 3))
    assert staged.params == one_go.params
    assert staged.sim.state.step == one_go.sim.state.step == 3 * first.summary["steps"]
    assert np.array_equal(staged.sim.state.q, one_go.sim.state.q)
    assert np.array_equal(staged.sim.state.qdot, one_go.sim.state.qdot)
    from dempoly.figures.studies_e import mu_path_figure

    data = studies.mu_path_page(tmp_path, outcomes, "test", "test", draw=mu_path_figure)
    row = next(r for r in data["rows"] if r["mu"] == first.params.mu)
    assert [s["multiple"] for s in row["stages"]] == [1, 2, 3]
    assert row["stages"][0]["drift_from_default"] == 0.0
    assert data["verdict"]["outcome"] is not None
    assert (tmp_path / "mupath.png").is_file()
    assert data["verdict"]["outcome"] in (tmp_path / "mupath.md").read_text()
