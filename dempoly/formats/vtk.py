"""VTK output for ParaView: particles, the contact network and the walls as a time series.

`VTKWriter` is an observer (``sim.add_observer(VTKWriter("out/vtk"), every=500)``): each call writes one
frame as three XML UnstructuredGrid files and rewrites three ``.pvd`` collections that ParaView opens as
animations (File → Open ``particles.pvd``, ``contacts.pvd``, ``walls.pvd``):

- ``particles_NNNNN.vtu``: one polygon cell per body (world vertices, m; z = 0) with the cell data
  ``body`` (index), ``fixed`` (0/1), ``velocity`` (m/s, 3 components, z = 0), ``omega`` (rad/s),
  ``speed`` (m/s), ``pressure`` (Pa, compression positive: (S_xx + S_zz)/2) and ``stress`` (Pa, the
  granular S = −σ of `dempoly.stress.particle_stress`, compression positive, as a 3×3 tensor whose third
  row and column are zero; y in the file is the vertical z of the paper);
- ``contacts_NNNNN.vtu``: one line cell per contact, from the centre of body i to the centre of body j
  (to the force point for a wall), with ``i``, ``j`` (−1 for a wall), ``wall`` (−1 for body pairs), ``fn``
  and ``ft`` (N, normal and tangential force on j), ``area`` (m²), ``point`` (the force point S_ij, m)
  and ``normal``;
- ``walls_NNNNN.vtu``: one polygon per wall where it is at that time (kinematic walls move), with
  ``wall``, ``moving`` (0/1), ``velocity`` (of its pivot, m/s) and ``omega`` (rad/s).

Every file is versioned: each ``.vtu`` carries the field data ``dempoly_vtu_version`` (`VTU_VERSION`;
ParaView shows it under Field Data) and each ``.pvd`` the comment ``<!-- dempoly vtk-series v1 -->``;
`read_frame` and `read_series` read them back, refusing a file without the tag or of another version
with `StateFileError`. ``VTKWriter(out, resume=True)`` continues the series already in ``out`` (a
resumed build): its numbering goes on from the frames written before the simulation's present time,
those written after it (by the run that was stopped) are replaced.

Each ``.pvd`` is rewritten after every frame (write to a temporary file, then rename,
`dempoly.formats.io.atomic_write_text`), so a run that stops early leaves a series that opens. A write that
fails (a full disk) raises `StateFileError` naming the file. The files are written by meshio, a
maintained pure-Python writer (a few hundred kB with its dependencies; VTK's own Python package is
over 500 MB, too heavy for an optional output). Polygons of different vertex counts go into separate
cell blocks, so cells are not in body order in general: the ``body`` and ``wall`` arrays say which is
which. Install with ``pip install 'dempoly[vtk]'``.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
from numpy.typing import NDArray

from dempoly.errors import MissingDependencyError, StateFileError
from dempoly.formats.io import atomic_write_text, check_text_version
from dempoly.outdir import file_mode
from dempoly.stress import particle_stress

__all__ = ["VTKWriter", "require_meshio", "read_frame", "read_series", "VTU_VERSION", "SERIES_VERSION"]

KINDS = ("particles", "contacts", "walls")
# The layouts of the files: raise one when its arrays or their meaning change (the readers refuse others).
VTU_VERSION = 1
SERIES_VERSION = 1
_VTU_TAG = (
    '<FieldData>\n<DataArray type="Int32" Name="dempoly_vtu_version" NumberOfTuples="1" format="ascii">\n'
    f"{VTU_VERSION}\n</DataArray>\n</FieldData>\n"
)
_VTU_VERSION_RE = re.compile(r'Name="dempoly_vtu_version"[^>]*>\s*([^<\s]*)\s*<')
_SERIES_RE = re.compile(r"<!-- dempoly vtk-series v(\S*) -->")
_FRAME_RE = re.compile(r'<DataSet timestep="([^"]*)"[^>]*file="([^"]*)"')


def require_meshio():
    """The meshio module, or a `MissingDependencyError` that says how to install it."""
    try:
        import meshio
    except ImportError as error:
        raise MissingDependencyError(
            f"VTK output needs meshio, which could not be imported ({error}); "
            "install it with: pip install 'dempoly[vtk]'"
        ) from error
    return meshio


def _xyz(a: NDArray) -> NDArray:
    """(K, 2) → (K, 3) with z = 0 (ParaView's vectors have three components)."""
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    return np.column_stack((a, np.zeros(len(a))))


def _polygon_blocks(polygons: list[NDArray], cell_data: dict[str, NDArray]):
    """Points, meshio cell blocks grouped by vertex count, and the cell data split the same way."""
    points = np.concatenate(polygons) if polygons else np.zeros((0, 2))
    start = np.concatenate(([0], np.cumsum([len(p) for p in polygons])))
    counts = np.array([len(p) for p in polygons], dtype=np.int64)
    cells, data = [], {k: [] for k in cell_data}
    for n in sorted(set(counts.tolist())):
        which = np.flatnonzero(counts == n)
        cells.append(("polygon", start[which, None] + np.arange(n)[None, :]))
        for k, v in cell_data.items():
            data[k].append(np.asarray(v)[which])
    return _xyz(points), cells, data


class VTKWriter:
    """Observer that writes a frame of VTK files at each call (see the module docstring).

    Parameters
    ----------
    out : str or Path
        Folder for the ``.vtu`` frames and the three ``.pvd`` series (created if needed).
    resume : bool
        Continue the series in ``out`` (`read_series`): at the first call, the frames at or after the
        simulation's time are dropped (the stopped run wrote them; this one writes them again) and the
        numbering goes on from the rest. False: a new series from frame 0.

    Attributes
    ----------
    frames : list of (time in s, frame number)
        The frames written so far.

    Raises
    ------
    StateFileError
        With ``resume``, a ``.pvd`` of ``out`` that cannot be read back (`read_series`).
    """

    def __init__(self, out: str | Path, resume: bool = False) -> None:
        self.meshio = require_meshio()
        self.out = Path(out)
        self.out.mkdir(parents=True, exist_ok=True)
        # the temporary files of a writer killed in mid-file (kill -9): a frame's, a series' .pvd
        for partial in [*self.out.glob(".*.vtu.part"), *self.out.glob(".*.pvd.*.tmp")]:
            partial.unlink(missing_ok=True)
        self.frames: list[tuple[float, int]] = []
        self._trim = resume
        if resume:
            self.frames = self._existing()

    def _existing(self) -> list[tuple[float, int]]:
        """The frames of the series in ``out`` that all three kinds have, in order, with their files."""
        series = []
        for kind in KINDS:
            pvd = self.out / f"{kind}.pvd"
            series.append(read_series(pvd) if pvd.exists() else [])
        frames = []
        for k, rows in enumerate(zip(*series, strict=False)):
            names = [f"{kind}_{k:05d}.vtu" for kind in KINDS]
            if [name for _, name in rows] != names or not all((self.out / n).is_file() for n in names):
                break  # a frame the stopped run did not finish: written again
            frames.append((rows[0][0], k))
        return frames

    def __call__(self, sim) -> None:
        if self._trim:  # resumed: what the stopped run wrote from this time on is written again
            self._trim = False
            self.frames = [(t, k) for t, k in self.frames if t < float(sim.time)]
            for path in self.out.glob("*_[0-9]*.vtu"):
                number = path.stem.rpartition("_")[2]
                if number.isdigit() and int(number) >= len(self.frames):
                    path.unlink()
        k = len(self.frames)
        self._particles(sim, self.out / f"particles_{k:05d}.vtu")
        self._contacts(sim, self.out / f"contacts_{k:05d}.vtu")
        self._walls(sim, self.out / f"walls_{k:05d}.vtu")
        self.frames.append((float(sim.time), k))
        for kind in KINDS:
            self._collection(kind)

    def _write(self, path: Path, points, cells, cell_data) -> None:
        mesh = self.meshio.Mesh(points, cells, cell_data=cell_data)
        partial = path.with_name(f".{path.name}.part")
        try:
            self.meshio.write(partial, mesh, file_format="vtu", binary=True, compression="zlib")
            # meshio writes no field data into a .vtu: the version goes in as the grid's FieldData
            text = partial.read_text(encoding="ascii").replace(
                "<UnstructuredGrid>\n", "<UnstructuredGrid>\n" + _VTU_TAG, 1
            )
            partial.write_text(text, encoding="ascii")
            os.chmod(partial, file_mode())
            os.replace(partial, path)
        except OSError as e:  # a full disk, a folder removed under the run
            raise StateFileError(path, f"{e.strerror or e}", "write") from e
        finally:
            partial.unlink(missing_ok=True)

    def _particles(self, sim, path: Path) -> None:
        m = sim.model
        world = m.body_world_vertices(sim.state.q)
        polygons = [world[b, : m.counts[b]] for b in range(m.n_bodies)]
        granular = -particle_stress(sim)  # compression positive (docs/design.md §1)
        stress = np.zeros((m.n_bodies, 3, 3))
        stress[:, :2, :2] = granular
        v = sim.state.velocity
        points, cells, data = _polygon_blocks(
            polygons,
            {
                "body": np.arange(m.n_bodies, dtype=np.int64),
                "fixed": m.fixed.astype(np.int64),
                "velocity": _xyz(v),
                "omega": sim.state.omega.copy(),
                "speed": np.hypot(v[:, 0], v[:, 1]),
                "pressure": 0.5 * (granular[:, 0, 0] + granular[:, 1, 1]),
                "stress": stress.reshape(-1, 9),
            },
        )
        self._write(path, points, cells, data)

    def _contacts(self, sim, path: Path) -> None:
        c = sim.contacts()
        q = sim.state.q
        start = q[c.i, 0:2]
        end = np.where(c.is_wall[:, None], c.point, q[np.maximum(c.j, 0), 0:2])
        points = _xyz(np.stack([start, end], axis=1).reshape(-1, 2))
        lines = np.arange(2 * len(c), dtype=np.int64).reshape(-1, 2)
        data = {
            "i": c.i, "j": c.j, "wall": c.wall, "fn": c.fn, "ft": c.ft, "area": c.area,
            "point": _xyz(c.point), "normal": _xyz(c.normal),
        }  # fmt: skip
        self._write(path, points, [("line", lines)], {k: [np.asarray(v)] for k, v in data.items()})

    def _walls(self, sim, path: Path) -> None:
        m = sim.model
        polygons = sim.wall_vertices()
        if not polygons:  # a file with no cells still opens; ParaView shows nothing for it
            self._write(path, np.zeros((0, 3)), [("polygon", np.zeros((0, 3), dtype=np.int64))], {})
            return
        points, cells, data = _polygon_blocks(
            polygons,
            {
                "wall": np.arange(m.n_walls, dtype=np.int64),
                "moving": m.wall_moves.astype(np.int64),
                "velocity": _xyz(m.wall_velocity),
                "omega": m.wall_omega.copy(),
            },
        )
        self._write(path, points, cells, data)

    def _collection(self, kind: str) -> None:
        rows = "\n".join(
            f'    <DataSet timestep="{t!r}" group="" part="0" file={quoteattr(f"{kind}_{k:05d}.vtu")}/>'
            for t, k in self.frames
        )
        text = (
            '<?xml version="1.0"?>\n'
            f"<!-- dempoly vtk-series v{SERIES_VERSION} -->\n"
            '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
            f"  <Collection>\n{rows}\n  </Collection>\n</VTKFile>\n"
        )
        # written atomically: a reader never sees half a collection
        atomic_write_text(self.out / f"{kind}.pvd", text)


def read_series(path: str | Path) -> list[tuple[float, str]]:
    """The frames of a ``.pvd`` series written by `VTKWriter`: (time in s, file name) in order.

    Raises
    ------
    StateFileError
        No such file, not a dempoly series (no version comment), another version, or a frame whose time
        is not a finite number or that goes back in time.
    """
    import math

    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise StateFileError(path, f"it cannot be read ({getattr(e, 'strerror', None) or e})") from e
    found = _SERIES_RE.search(text)
    marker = "'<!-- dempoly vtk-series vN -->' line"
    check_text_version(
        path, found and found.group(1), SERIES_VERSION, marker, "write it again with this dempoly"
    )
    if "</VTKFile>" not in text:
        raise StateFileError(path, "it ends before </VTKFile> (truncated)")
    frames = []
    for t, name in _FRAME_RE.findall(text):
        try:
            time = float(t)
        except ValueError:
            time = math.nan
        if not math.isfinite(time) or (frames and time < frames[-1][0]):
            raise StateFileError(path, f"frame {name}: its time {t!r} is not a finite time after the last")
        frames.append((time, name))
    return frames


def read_frame(path: str | Path):
    """A ``.vtu`` frame written by `VTKWriter`, as a meshio Mesh, after checking its version.

    Raises
    ------
    StateFileError
        No such file, not a dempoly frame (no ``dempoly_vtu_version``), another version, or a file that
        meshio cannot read (truncated, corrupted).
    """
    meshio = require_meshio()
    path = Path(path)
    try:
        with path.open("rb") as f:
            head = f.read(4096).decode("ascii", errors="replace")
    except OSError as e:
        raise StateFileError(path, f"it cannot be read ({e.strerror or e})") from e
    found = _VTU_VERSION_RE.search(head)
    check_text_version(
        path,
        found and found.group(1),
        VTU_VERSION,
        "dempoly_vtu_version field",
        "write it again with this dempoly",
    )
    try:  # meshio's own reader: meshio.read prints its error and calls sys.exit
        return meshio.vtu.read(str(path))
    except Exception as e:  # meshio raises ReadError, ValueError, ParseError, zlib.error, …
        raise StateFileError(path, f"it cannot be read as a VTK file ({type(e).__name__}: {e})") from e
