"""The ``dempoly`` command: ``heap`` writes its contract files, ``demo`` its pictures; outputs reload."""

import csv
import json

import numpy as np
import pytest

from dempoly import Simulation
from dempoly.cli import load_heap, main

SUMMARY_KEYS = (
    "n_particles",
    "total_weight",
    "base_vertical_force",
    "angle_of_repose_deg",
    "steps",
    "simulated_time_s",
    "wall_time_s",
    "relaxation_criterion_reached",
    "relaxation",
    "parameters",
    "seed",
    "engine",
    "integrator",
    "dt_s",
)


@pytest.fixture(scope="module")
def heap_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("heap") / "h1"
    assert main(["heap", "h1", "--base", "7", "--mu", "0.3", "--seed", "3", "--out", str(out)]) == 0
    return out


def test_heap_writes_the_contract_files(heap_out):
    for name in ("summary.json", "profiles.json", "profiles.csv", "state.npz", "heap.png", "stress.png"):
        assert (heap_out / name).stat().st_size > 0, name
    for png in ("heap.png", "stress.png"):
        assert (heap_out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the command draws the figures (the heaps never draw) inside the staged save: the manifest lists them
    from dempoly import outdir

    listed = set(outdir.read_manifest(heap_out)["files"])
    assert {"heap.png", "stress.png", "summary.json", "state.npz"} <= listed
    summary = json.loads((heap_out / "summary.json").read_text())
    for key in SUMMARY_KEYS:
        assert key in summary, key
    assert summary["n_particles"] == 5
    assert summary["seed"] == 3 and summary["parameters"]["mu"] == 0.3
    assert summary["parameters"]["gamma_n"] == 0.1 and summary["parameters"]["base"] == 7
    assert abs(summary["base_vertical_force"] / summary["total_weight"] - 1) < 0.005
    assert "criterion" in summary["relaxation"] and isinstance(summary["relaxation"]["reached"], bool)


def test_profiles_csv_and_json_agree(heap_out):
    data = json.loads((heap_out / "profiles.json").read_text())
    assert data["units"]["S_zz"] == "Pa" and data["units"]["x"] == "m" and data["units"]["phi_deg"] == "deg"
    with (heap_out / "profiles.csv").open() as f:
        assert f.readline().startswith("# dempoly heap-profiles v1 (")  # version and rows, then columns
        rows = list(csv.DictReader(f))
    assert len(rows) == len(data["x"])
    for name in ("x_m", "S_zz_Pa", "S_xz_Pa", "S_xx_Pa", "phi_deg"):
        assert name in rows[0]
    szz_csv = np.array([float(r["S_zz_Pa"]) for r in rows])
    szz_json = np.array([np.nan if v is None else v for v in data["S_zz"]], dtype=float)
    assert np.array_equal(szz_csv, szz_json, equal_nan=True)


def test_state_reloads_and_reanalyses(heap_out):
    heap = load_heap(heap_out)
    data = json.loads((heap_out / "profiles.json").read_text())
    again = heap.profile()
    written = np.array([np.nan if v is None else v for v in data["S_zz"]], dtype=float)
    # The written profile is from the last force evaluation, at Gear's predicted state; the reloaded
    # one evaluates the forces at the saved (corrected) state: a relaxed heap barely tells them apart.
    assert np.allclose(again.S_zz, written, rtol=1e-5, atol=0, equal_nan=True)
    sim = Simulation.load(heap_out / "state.npz")
    steps = sim.state.step
    sim.run(steps=10)  # the saved state continues
    assert sim.state.step == steps + 10


def test_demo_draws_the_quick_heap(tmp_path, capsys):
    assert main(["demo", "--base", "7", "--mu", "0.3", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    for name in ("demo.png", "demo_stress.png", "demo.json"):
        assert (tmp_path / name).stat().st_size > 0
        assert name in printed
    assert json.loads((tmp_path / "demo.json").read_text())["kind"] == "h1"


def test_unknown_heap_kind_is_refused():
    with pytest.raises(SystemExit):
        main(["heap", "h4"])


def test_a_resumed_run_estimates_only_the_heaps_it_will_build(tmp_path, capsys):
    # private (_check_cost): the cost notice of `dempoly heap`, tested without building the heaps it announces
    from dempoly import outdir
    from dempoly.cli.commands import _check_cost
    from dempoly.heaps import HeapParams, cost

    h2, h3 = (HeapParams(kind=k, base=100, seed=0, stream=0) for k in ("h2", "h3"))
    finished = tmp_path / h2.label  # what run_jobs leaves for a finished heap
    finished.mkdir()
    (finished / "summary.json").write_text(json.dumps({"parameters": h2.to_dict(), "schema_version": 1}))
    (finished / "state.npz").write_bytes(b"")
    # finished: its manifest lists its files as they are (without one, --resume builds it again)
    outdir.write_manifest(finished, [finished / "summary.json", finished / "state.npz"], "heap")

    def announced(resume: bool) -> str:
        _check_cost([h2, h3], 1, str(tmp_path), resume)
        return capsys.readouterr().out.strip().removeprefix("dempoly: ")

    both = cost.heap_cost(["h2", "h3"], 100, h2.time_step(), h2.relax_time_cap(), 1, h2.pour_interval())
    only_h3 = cost.heap_cost(["h3"], 100, h3.time_step(), h3.relax_time_cap(), 1, h3.pour_interval())
    assert announced(resume=False) == both.describe()
    assert announced(resume=True) == only_h3.describe()
    # a heap of another parameter set in the folder is not this job's: it is counted (and refused by the
    # run: --resume never replaces it), and so is one whose files changed after its manifest was written
    (finished / "summary.json").write_text(
        json.dumps({"parameters": h2.replace(mu=0.3).to_dict(), "schema_version": 1})
    )
    assert announced(resume=True) == both.describe()
    outdir.write_manifest(finished, [finished / "summary.json", finished / "state.npz"], "heap")
    assert announced(resume=True) == both.describe()


def test_the_pour_estimate_counts_the_drops_of_the_pour_loop():
    from dempoly.heaps import CIRCUMRADIUS, HeapParams
    from dempoly.heaps.cost import POURED_PER_BASE2, heap_cost

    p = HeapParams(kind="h2", base=100, drop_speed=0.5)
    # a particle leaves the source once it is 1.05 circumscribed diameters clear (heaps.pouring)
    assert p.pour_interval() == pytest.approx(1.05 * 2 * CIRCUMRADIUS / 0.5, rel=1e-12)
    dt, relax = p.time_step(), p.relax_time_cap()
    cost = heap_cost(["h2"], 100, dt, relax, pour_interval=p.pour_interval())
    drops = POURED_PER_BASE2 * 100**2
    assert cost.steps == pytest.approx(drops * p.pour_interval() / dt + relax / dt, abs=2)
    slower = heap_cost(["h2"], 100, dt, relax, pour_interval=2 * p.pour_interval())
    assert slower.seconds > cost.seconds and slower.steps > cost.steps


def test_the_grain_choices_are_the_grain_sets():
    from dempoly.cli import GRAIN_CHOICES
    from dempoly.heaps.grains import GRAIN_SETS

    assert tuple(GRAIN_CHOICES) == GRAIN_SETS
