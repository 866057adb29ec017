"""VTK output (dempoly.vtk), read back with `dempoly.testing.vtu`, a reader written from the VTK XML
file-format specification (xml.etree, base64, zlib and numpy), not with meshio, which wrote the files;
and, where VTK's own Python package is installed (the ``test-vtk`` extra), with VTK's XML reader (the
library ParaView is built on), which must see the same."""

import numpy as np
import pytest

from dempoly import Simulation
from dempoly.stress import particle_stress
from dempoly.testing.scenes import moving_wall_scene
from dempoly.testing.vtu import VTK_LINE, VTK_POLYGON, read_pvd, read_vtu
from dempoly.vtk import VTKWriter


def _read(path):
    """The cell data, the cells' points and the cell types of a .vtu file (`read_vtu`)."""
    f = read_vtu(path)
    return f.cell_data, f.cells, f.types


def test_frames_read_back_and_match_the_simulation(tmp_path):
    sim = Simulation(moving_wall_scene(), 2e-6, engine="numpy")
    writer = VTKWriter(tmp_path / "vtk")
    sim.add_observer(writer, every=100)
    sim.run(steps=200)

    # the .pvd series: two frames per kind, at the simulated times, naming files that exist
    for kind in ("particles", "contacts", "walls"):
        rows = read_pvd(tmp_path / "vtk" / f"{kind}.pvd")
        assert [t for t, _ in rows] == pytest.approx([100 * 2e-6, 200 * 2e-6], rel=1e-12)
        assert [f.name for _, f in rows] == [f"{kind}_00000.vtu", f"{kind}_00001.vtu"]
        assert all(f.is_file() for _, f in rows)

    data, polygons, types = _read(tmp_path / "vtk" / "particles_00001.vtu")
    assert set(types) == {VTK_POLYGON}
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

    cdata, lines, types = _read(tmp_path / "vtk" / "contacts_00001.vtu")
    assert set(types) == {VTK_LINE}
    c = sim.contacts()
    assert len(lines) == len(c) > 5
    for key in ("i", "j", "wall", "fn", "ft", "area"):
        assert np.array_equal(cdata[key], getattr(c, key)), key
    assert np.array_equal(cdata["point"][:, :2], c.point)

    wdata, walls, types = _read(tmp_path / "vtk" / "walls_00001.vtu")
    assert set(types) == {VTK_POLYGON}
    now = sim.wall_vertices()
    for cell, w in enumerate(wdata["wall"]):
        assert np.array_equal(walls[cell], now[w])
    assert list(wdata["moving"][np.argsort(wdata["wall"])]) == [0, 0, 1, 1]
    # the paddle has turned: frame 0's walls differ from frame 1's
    _, walls0, _ = _read(tmp_path / "vtk" / "walls_00000.vtu")
    assert not np.array_equal(walls0[-1], walls[-1]) or not np.array_equal(walls0[-2], walls[-2])


def test_a_saved_state_becomes_a_vtk_frame_from_the_cli(tmp_path, capsys):
    from dempoly.cli import main

    sim = Simulation(moving_wall_scene(), 2e-6, engine="numpy").run(steps=50)
    sim.save(tmp_path / "state.npz")
    assert main(["vtk", str(tmp_path / "state.npz")]) == 0
    # a folder of its own beside the state (a run's vtk/ series is never replaced)
    data, polygons, _ = _read(tmp_path / "state-vtk" / "particles_00000.vtu")
    assert len(polygons) == len(sim.scene.bodies)
    assert np.array_equal(data["velocity"][np.argsort(data["body"]), :2], sim.state.velocity)
    _, walls, _ = _read(tmp_path / "state-vtk" / "walls_00000.vtu")
    assert np.array_equal(walls[-1], sim.wall_vertices()[-1])  # the paddle where it had turned to
    assert main(["vtk", str(tmp_path / "missing.npz")]) == 2
    assert "no such state file" in capsys.readouterr().err


def test_heap_writes_a_paraview_series(tmp_path):
    """`dempoly heap ... --vtk EVERY`: the build's frames as a .pvd series of files that exist and read."""
    from dempoly.cli import main

    out = tmp_path / "h1"
    assert main(["heap", "h1", "--base", "4", "--vtk", "500", "--out", str(out)]) == 0
    rows = read_pvd(out / "vtk" / "particles.pvd")
    assert len(rows) >= 2
    times = [t for t, _ in rows]
    assert times == sorted(times)
    data, polygons, types = _read(rows[-1][1])
    assert len(polygons) == 5  # rows of 4 and 1: every particle, fixed ones too
    assert set(types) == {VTK_POLYGON} and all(len(p) == 12 for p in polygons)
    assert sorted(data["body"]) == list(range(5)) and data["fixed"].sum() == 4


def test_vtk_reads_what_the_specification_reader_reads(tmp_path):
    """VTK's own XML reader (ParaView's library; the ``test-vtk`` extra) sees the cells and the cell data
    that `read_vtu` sees, to the last bit: the tests' reader reads the files as VTK does."""
    vtk = pytest.importorskip("vtk")
    from vtk.util.numpy_support import vtk_to_numpy

    sim = Simulation(moving_wall_scene(), 2e-6, engine="numpy")
    sim.add_observer(VTKWriter(tmp_path / "vtk"), every=100)
    sim.run(steps=100)
    for kind in ("particles", "contacts", "walls"):
        path = tmp_path / "vtk" / f"{kind}_00000.vtu"
        reader = vtk.vtkXMLUnstructuredGridReader()
        reader.SetFileName(str(path))
        reader.Update()
        grid = reader.GetOutput()
        cells = grid.GetCellData()
        theirs = {
            cells.GetArrayName(k): vtk_to_numpy(cells.GetArray(k)) for k in range(cells.GetNumberOfArrays())
        }
        points = vtk_to_numpy(grid.GetPoints().GetData())
        shapes = []
        for c in range(grid.GetNumberOfCells()):
            ids = grid.GetCell(c).GetPointIds()
            shapes.append(points[[ids.GetId(k) for k in range(ids.GetNumberOfIds())], :2])
        data, polygons, types = _read(path)
        assert sorted(theirs) == sorted(data), kind
        for name, values in data.items():
            assert np.array_equal(theirs[name], values), (kind, name)
        assert len(shapes) == len(polygons)
        assert all(np.array_equal(a, b) for a, b in zip(shapes, polygons, strict=True)), kind
        assert [grid.GetCellType(c) for c in range(grid.GetNumberOfCells())] == list(types), kind
