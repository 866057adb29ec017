"""A reader of the VTK XML files that `dempoly.formats.vtk` writes, from the file-format specification alone.

`dempoly.formats.vtk` writes with meshio; the tests read back with this, which shares no code with meshio (and
needs neither it nor VTK's own 500 MB package): xml.etree, base64, zlib and numpy, following the VTK
XML formats as VTK documents them ("VTK File Formats", the XML section: ``DataArray`` in ``format``
ascii or binary, base64, a binary array's header of block sizes as ``header_type``, zlib blocks).

- `read_vtu`: an UnstructuredGrid file (``.vtu``) as a `VTUFile` — its cells as point arrays, their
  VTK cell types and the cell data by name;
- `read_pvd`: a collection (``.pvd``) as its (time, file) rows.

Where VTK's Python package is installed, tests/test_vtk.py checks that VTK's own reader sees the same.
"""

from __future__ import annotations

import base64
import xml.etree.ElementTree as ET
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

__all__ = ["VTK_LINE", "VTK_POLYGON", "VTUFile", "read_pvd", "read_vtu"]

# the VTK XML format's names of its scalar types
DTYPES = {
    "Int8": "i1", "UInt8": "u1", "Int16": "i2", "UInt16": "u2", "Int32": "i4", "UInt32": "u4",
    "Int64": "i8", "UInt64": "u8", "Float32": "f4", "Float64": "f8",
}  # fmt: skip
# VTK's cell types that dempoly writes (vtkCellType.h)
VTK_LINE, VTK_POLYGON = 3, 7


@dataclass(frozen=True)
class VTUFile:
    """One UnstructuredGrid file.

    Attributes
    ----------
    cell_data : dict of str to ndarray
        Each cell-data array by name, (n_cells,) or (n_cells, components), in the file's type.
    cells : list of ndarray
        Each cell's points (k, 2): x, y of the file's points (m), in the order of the cells.
    types : ndarray
        (n_cells,) VTK cell types (`VTK_POLYGON`, `VTK_LINE`, ...).
    """

    cell_data: dict[str, NDArray]
    cells: list[NDArray]
    types: NDArray


def _data_array(element: ET.Element, root: ET.Element) -> NDArray:
    """A DataArray's values, (n,) or (n, NumberOfComponents): format="ascii", or "binary" as the VTK XML
    format writes it (base64; with a compressor, a header of block sizes encoded on its own, then the
    zlib-compressed blocks)."""
    order = "<" if root.get("byte_order", "LittleEndian") == "LittleEndian" else ">"
    dtype = np.dtype(order + DTYPES[element.get("type")])
    components = int(element.get("NumberOfComponents", "1"))
    fmt = element.get("format")
    text = "".join((element.text or "").split())
    if fmt == "ascii":
        values = np.array((element.text or "").split(), dtype=dtype)
    elif fmt == "binary":
        header = np.dtype(order + DTYPES[root.get("header_type", "UInt32")])
        compressor = root.get("compressor")
        if compressor is None:  # one base64 stream: the byte count, then the data
            raw = base64.b64decode(text)
            count = int(np.frombuffer(raw[: header.itemsize], dtype=header)[0])
            raw = raw[header.itemsize : header.itemsize + count]
        elif compressor == "vtkZLibDataCompressor":
            # [number of blocks, block size, last block's size (0: a full one), compressed sizes...]; the
            # first base64 quanta hold the number of blocks, and so the header's own encoded length
            first = base64.b64decode(text[: 4 * -(-header.itemsize // 3)])
            blocks = int(np.frombuffer(first[: header.itemsize], dtype=header)[0])
            length = 4 * -(-(3 + blocks) * header.itemsize // 3)
            sizes = [int(s) for s in np.frombuffer(base64.b64decode(text[:length]), dtype=header)]
            data, at, parts = base64.b64decode(text[length:]), 0, []
            for size in sizes[3:]:
                parts.append(zlib.decompress(data[at : at + size]))
                at += size
            raw = b"".join(parts)
            expected = (blocks - 1) * sizes[1] + (sizes[2] or sizes[1]) if blocks else 0
            if len(raw) != expected or at != len(data):
                raise ValueError(f"DataArray {element.get('Name')!r}: blocks do not add up to the header")
        else:
            raise ValueError(f"unsupported compressor {compressor!r}")
        values = np.frombuffer(raw, dtype=dtype)
    else:
        raise ValueError(f"DataArray {element.get('Name')!r}: unsupported format {fmt!r}")
    return values.reshape(-1, components) if components > 1 else values


def read_vtu(path: str | Path) -> VTUFile:
    """An UnstructuredGrid file written by `dempoly.formats.vtk` (one piece), read from the specification.

    Parameters
    ----------
    path : str or Path
        The ``.vtu`` file.

    Returns
    -------
    VTUFile
        Its cells, cell types and cell data.

    Raises
    ------
    ValueError
        When the file is not one piece of an UnstructuredGrid, or its arrays disagree with its counts.
    """
    root = ET.parse(path).getroot()
    pieces = root.findall("UnstructuredGrid/Piece")
    if root.get("type") != "UnstructuredGrid" or len(pieces) != 1:
        raise ValueError(f"{path}: not an UnstructuredGrid of one piece")
    piece = pieces[0]
    n_points, n_cells = int(piece.get("NumberOfPoints")), int(piece.get("NumberOfCells"))
    points = _data_array(piece.find("Points/DataArray"), root) if n_points else np.zeros((0, 3))
    arrays = {a.get("Name"): _data_array(a, root) for a in piece.findall("Cells/DataArray")}
    cell_data = {a.get("Name"): _data_array(a, root) for a in piece.findall("CellData/DataArray")}
    ends = arrays["offsets"].astype(np.int64)
    if (
        points.shape != (n_points, 3)
        or len(ends) != n_cells
        or len(arrays["types"]) != n_cells
        or any(len(v) != n_cells for v in cell_data.values())
    ):
        raise ValueError(f"{path}: arrays of other lengths than NumberOfPoints and NumberOfCells")
    starts = np.concatenate(([0], ends[:-1]))
    cells = [points[arrays["connectivity"][a:b], :2] for a, b in zip(starts, ends, strict=True)]
    return VTUFile(cell_data=cell_data, cells=cells, types=arrays["types"])


def read_pvd(path: str | Path) -> list[tuple[float, Path]]:
    """The rows of a ``.pvd`` collection: (time in s, the file it names, resolved beside the collection)."""
    root = ET.parse(path).getroot()
    if root.get("type") != "Collection":
        raise ValueError(f"{path}: not a VTK collection")
    folder = Path(path).parent
    return [
        (float(r.get("timestep")), folder / r.get("file")) for r in root.find("Collection").iter("DataSet")
    ]
