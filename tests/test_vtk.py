"""VTK output (dempoly.vtk), read back with VTK's own XML reader (the library ParaView is built on), not with
meshio, which wrote the files."""

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from dempoly import Simulation
from dempoly.stress import particle_stress
from dempoly.testing.scenes import moving_wall_scene
from dempoly.vtk import VTKWriter

vtk = pytest.importorskip("vtk")
from vtk.util.numpy_support import vtk_to_numpy  # noqa: E402


def _read(path):
    reader = vtk.vtkXMLUnstructuredGridReader()
    reader.SetFileName(str(path))
    reader.Update()
    grid = reader.GetOutput()
    cells = grid.GetCellData()
    data = {cells.GetArrayName(k): vtk_to_numpy(cells.GetArray(k)) for k in range(cells.GetNumberOfArrays())}
    points = vtk_to_numpy(grid.GetPoints().GetData()) if grid.GetNumberOfPoints() else np.zeros((0, 3))
    polygons = []
    for c in range(grid.GetNumberOfCells()):
        ids = grid.GetCell(c).GetPointIds()
        polygons.append(points[[ids.GetId(k) for k in range(ids.GetNumberOfIds())], :2])
    return data, polygons


def test_frames_read_back_with_vtk_and_match_the_simulation(tmp_path):
    sim = Simulation(moving_wall_scene(), 2e-6, engine="numpy")
    writer = VTKWriter(tmp_path / "vtk")
    sim.add_observer(writer, every=100)
    sim.run(steps=200)

    # the .pvd series: two frames per kind, at the simulated times, naming files that exist
    for kind in ("particles", "contacts", "walls"):
        rows = ET.parse(tmp_path / "vtk" / f"{kind}.pvd").getroot().find("Collection").findall("DataSet")
        assert [float(r.get("timestep")) for r in rows] == pytest.approx([100 * 2e-6, 200 * 2e-6], rel=1e-12)
        assert all((tmp_path / "vtk" / r.get("file")).is_file() for r in rows)

    data, polygons = _read(tmp_path / "vtk" / "particles_00001.vtu")
    order = np.argsort(data["body"])
    m = sim.model
    world = m.body_world_vertices(sim.state.q)
    assert len(polygons) == m.n_bodies
    for cell, b in enumerate(data["body"]):
        assert np.array_equal(polygons[cell], world[b, : m.counts[b]])  # Float64 in the file: exact
    assert np.array_equal(data["velocity"][order, :2], sim.state.velocity)
    assert np.array_equal(data["omega"][order], sim.state.omega)
    stress = -particle_stress(sim)
    assert np.array_equal(data["stress"][order].reshape(-1, 3, 3)[:, :2, :2], stress)
    assert np.array_equal(data["pressure"][order], 0.5 * (stress[:, 0, 0] + stress[:, 1, 1]))
    assert np.any(data["pressure"] > 0)

    cdata, lines = _read(tmp_path / "vtk" / "contacts_00001.vtu")
    c = sim.contacts()
    assert len(lines) == len(c) > 5
    for key in ("i", "j", "wall", "fn", "ft", "area"):
        assert np.array_equal(cdata[key], getattr(c, key)), key
    assert np.array_equal(cdata["point"][:, :2], c.point)

    wdata, walls = _read(tmp_path / "vtk" / "walls_00001.vtu")
    now = sim.wall_vertices()
    for cell, w in enumerate(wdata["wall"]):
        assert np.array_equal(walls[cell], now[w])
    assert list(wdata["moving"][np.argsort(wdata["wall"])]) == [0, 0, 1, 1]
    # the paddle has turned: frame 0's walls differ from frame 1's
    _, walls0 = _read(tmp_path / "vtk" / "walls_00000.vtu")
    assert not np.array_equal(walls0[-1], walls[-1]) or not np.array_equal(walls0[-2], walls[-2])


def test_a_saved_state_becomes_a_vtk_frame_from_the_cli(tmp_path, capsys):
    from dempoly.cli import main

    sim = Simulation(moving_wall_scene(), 2e-6, engine="numpy").run(steps=50)
    sim.save(tmp_path / "state.npz")
    assert main(["vtk", str(tmp_path / "state.npz")]) == 0
    # a folder of its own beside the state (a run's vtk/ series is never replaced)
    data, polygons = _read(tmp_path / "state-vtk" / "particles_00000.vtu")
    assert len(polygons) == len(sim.scene.bodies)
    assert np.array_equal(data["velocity"][np.argsort(data["body"]), :2], sim.state.velocity)
    _, walls = _read(tmp_path / "state-vtk" / "walls_00000.vtu")
    assert np.array_equal(walls[-1], sim.wall_vertices()[-1])  # the paddle where it had turned to
    assert main(["vtk", str(tmp_path / "missing.npz")]) == 2
    assert "no such state file" in capsys.readouterr().err


def test_heap_writes_a_paraview_series(tmp_path):
    """`dempoly heap ... --vtk EVERY`: the build's frames as a .pvd series that VTK's reader opens."""
    import vtk as vtklib

    from dempoly.cli import main

    out = tmp_path / "h1"
    assert main(["heap", "h1", "--base", "4", "--vtk", "500", "--out", str(out)]) == 0
    pvd = out / "vtk" / "particles.pvd"
    frames = [line for line in pvd.read_text().splitlines() if "<DataSet" in line]
    assert len(frames) >= 2
    reader = vtklib.vtkXMLUnstructuredGridReader()
    first = sorted((out / "vtk").glob("particles*.vtu"))[-1]
    reader.SetFileName(str(first))
    reader.Update()
    assert reader.GetOutput().GetNumberOfCells() == 5  # rows of 4 and 1: every particle, fixed ones too
