"""The example scenes of examples/, each run from the CLI at a smoke size, with an assertion on its physics;
every run writes a VTK series that reads back, a film and its figures."""

import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from dempoly.cli import main
from dempoly.testing.vtu import read_vtu

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
iio = pytest.importorskip("imageio.v3")


def _run(tmp_path, name, *sets, frames=8):
    out = tmp_path / name
    args = ["run", str(EXAMPLES / f"{name}.toml"), "--out", str(out), "--set", f"output.frames={frames}"]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 0
    summary = json.loads((out / "summary.json").read_text())
    return out, summary


def _check_outputs(out, summary, film):
    # the .pvd series names one .vtu per frame, and the last one reads back (`dempoly.testing.vtu`, from
    # the VTK format's specification, not meshio) with every body once
    rows = ET.parse(out / "vtk" / "particles.pvd").getroot().find("Collection").findall("DataSet")
    assert len(rows) == len(summary["series"]["time"])
    last = read_vtu(out / "vtk" / rows[-1].get("file"))
    assert len(last.cells) == summary["n_bodies"]
    assert sorted(last.cell_data["body"]) == list(range(summary["n_bodies"]))
    images = np.stack(list(iio.imiter(out / film)))
    assert images.shape[0] == len(rows) and images[-1].std() > 10
    assert (out / "final.png").stat().st_size > 10_000 and (out / "measures.png").stat().st_size > 10_000


@pytest.mark.parametrize("tilt, sticks", [(21.57, True), (31.57, False)], ids=["below", "above"])
def test_incline_sticks_below_the_friction_angle_and_slides_above(tmp_path, tilt, sticks):
    """μ = 0.5: atan μ = 26.57°. Below it the block holds (the tangential spring's elastic give is
    m g sin φ/(k_t Y) ≈ 0.07 µm; settling onto the plane adds a little more slip, < 2 µm); above it the block
    accelerates at g (sin φ − μ cos φ) (0.957 m/s² at 31.57°), measured between the second and the last
    frame (after the landing) to 2 %: the normal force still rings slightly from the landing."""
    out, s = _run(tmp_path, "incline", f"scene.tilt_deg={tilt}", "run.duration=0.02", frames=10)
    series = s["series"]
    if sticks:
        assert abs(s["measures"]["mean_displacement_x"]) < 2e-6
        assert abs(s["measures"]["mean_velocity_x"]) < 1e-4
    else:
        phi = math.radians(tilt)
        expected = 9.81 * (math.sin(phi) - 0.5 * math.cos(phi))
        t, v = np.array(series["time"]), np.array(series["mean_velocity_x"])
        measured = (v[-1] - v[2]) / (t[-1] - t[2])
        assert measured == pytest.approx(expected, rel=0.02)
        _check_outputs(out, s, "incline.mp4")


def test_hopper_discharges_once_the_gate_slides_away(tmp_path):
    """40 particles, a 6 mm orifice (six diameters: no arch holds): within 0.15 s the gate (0.15 m/s) is out
    of the way and at least 90 % of the charge has left the funnel; the discharge only grows."""
    out, s = _run(tmp_path, "hopper", "bodies.0.count=40", "run.duration=0.15")
    below = np.array(s["series"]["fraction_below"])
    assert below[0] == 0.0 and s["measures"]["fraction_below"] >= 0.9
    assert np.all(np.diff(below) >= 0)
    assert s["moving_walls"] == [4]  # the gate
    _check_outputs(out, s, "hopper.mp4")


def test_drum_rolls_at_a_dynamic_angle_of_repose_and_keeps_its_charge(tmp_path):
    """40 12-gons, μ = 0.5, 4 rad/s: over the second half of 0.4 s (after the charge has been lifted to its
    first avalanche) the bed's angle averages between 10° and 60°, lifted on the +x side (counter-clockwise
    rotation), and every particle stays inside the drum in every frame."""
    out, s = _run(tmp_path, "drum", "bodies.0.count=40", "run.duration=0.4", frames=16)
    t, angle = np.array(s["series"]["time"]), np.array(s["series"]["bed_angle"])
    late = angle[t > 0.2]
    assert 10.0 < late.mean() < 60.0
    assert np.max(angle) > 20.0
    assert min(s["series"]["fraction_inside"]) == 1.0
    assert len(s["moving_walls"]) == 24
    _check_outputs(out, s, "drum.mp4")


@pytest.mark.parametrize("name", ["incline", "hopper", "drum"])
def test_run_check_only_validates(name, capsys):
    assert main(["run", str(EXAMPLES / f"{name}.toml"), "--check"]) == 0
    assert "valid" in capsys.readouterr().out


def test_a_bad_scene_file_fails_with_the_key_named(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[run]\nduration = 0.1\n[[bodies]]\nsides = 2\nradius = 1e-3\nposition = [0, 0]\n")
    assert main(["run", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bodies[0].sides" in err and ">= 3" in err


def test_springs_carry_the_weight_of_what_they_hold_up(tmp_path):
    """examples/springs.toml: a row of 6 squares on springs (k = 2000 N/m, x and y) under a pyramid of 12
    squares. At rest Σ k (y − a) over the row balances the weight W of all 18 (docs/design.md §7), the row
    sinking by W/(6k) = 0.294 mm. At 0.05 s the pyramid still rings (c is critical for one square, not
    for the loaded row: e^(−βt) with β = c/2m_loaded ≈ 105/s gives ~5e-3 of the sag left); tolerance
    2 %, measured 5.4e-3. (At the file's 0.1 s: 7e-6.)"""
    from dempoly import Simulation

    out, s = _run(tmp_path, "springs", "run.duration=0.05", frames=4)
    sim = Simulation.load(out / "state.npz")
    m = sim.model
    held = m.tether_dofs[:, 1]
    rows = m.tether_body[held]
    carried = float(np.sum(m.tether_k[held] * (sim.state.q[rows, 1] - m.tether_anchor[held, 1])))
    weight = float(np.sum(m.mass)) * 9.81
    assert len(rows) == 6 and s["n_bodies"] == 18
    assert carried / -weight == pytest.approx(1.0, rel=0.02)
    assert s["measures"]["fraction_below"] == pytest.approx(6 / 18)  # the row, below its anchors at y = 0
    _check_outputs(out, s, "springs.mp4")
