"""Versioned files for simulation states and heap results (docs/design.md §8: ``io.py``).

A dempoly ``.npz`` file is a zip of plain ``.npy`` arrays (never pickles) with one more member,
``header``: a JSON object holding at least

- ``format``: what the file is (``"dempoly-state"`` for `Simulation.save`, others for heap results);
- ``schema_version``: the layout of its members, `SCHEMA_VERSION` for files this dempoly writes;
- ``dempoly_version``: the dempoly that wrote it.

Reading checks all of that before any array is used, and every way a read can fail — no such file,
an empty, truncated or corrupted file, a ``.npy`` or some other zip, a missing or unknown member,
an array of the wrong type, shape or with non-finite values, a header that is not JSON or of another
format or version — raises one error, `StateFileError`, naming the file and the problem. The zip's
CRC-32 of every member is verified as it is read, so a flipped byte in the data is found too.

Writes are atomic: the file is written to a temporary file in the same folder, flushed to disk and
then moved over the target with `os.replace`, so that a crash or a full disk leaves either the old
file or the new one, never half of one. The file gets the mode of any new file under the umask
(`dempoly.outdir.file_mode`), not the temporary file's private 0600. An ``.npz`` file is the same bytes
for the same arrays and header: its zip entries carry a fixed date, so that a resumed run's files can
be compared with an uninterrupted run's byte for byte.
"""

from __future__ import annotations

import hashlib
import io as _io
import json
import math
import os
import tempfile
import zipfile
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dempoly._version import __version__
from dempoly.checks import is_finite_number
from dempoly.errors import StateFileError
from dempoly.outdir import file_mode

__all__ = [
    "SCHEMA_VERSION",
    "STATE_FORMAT",
    "ArraySpec",
    "atomic_write_bytes",
    "atomic_write_text",
    "atomic_save_npz",
    "npz_bytes",
    "jsonable",
    "write_json",
    "read_npz",
    "check_members",
    "read_json",
    "check_schema_version",
    "finite_number",
]

# The layout of the members of every file this dempoly writes. Raise it whenever a member is added,
# removed or changes meaning; a reader refuses other versions by name rather than misreading them.
SCHEMA_VERSION = 1
STATE_FORMAT = "dempoly-state"

# What each format is, for a message when a file of one kind is given where another is read.
_KINDS = {
    STATE_FORMAT: "a saved simulation, the state.npz of dempoly run or dempoly heap",
    "dempoly-frames": "the recorded frames of a film, frames.npz of dempoly run: dempoly animate reads it",
    "dempoly-manifest": "the manifest of an output folder",
}

_ZIP_MAGIC = b"PK\x03\x04"
_NPY_MAGIC = b"\x93NUMPY"


@dataclass(frozen=True)
class ArraySpec:
    """What one member of an ``.npz`` file must be.

    Parameters
    ----------
    kinds : str
        Accepted numpy dtype kinds: ``"f"`` float, ``"i"`` signed integer, ``"b"`` bool, ``"U"`` text;
        several letters accept any of them (``"iu"``).
    shape : tuple of int, str or None
        Dimensions: an int must match exactly, None matches anything, and a name (``"N"``) must take
        the same value in every member of the file that uses it.
    finite : bool
        Every value must be finite (float members only).
    """

    kinds: str
    shape: tuple[int | str | None, ...]
    finite: bool = False


def _fail(path: Path, problem: str) -> StateFileError:
    return StateFileError(path, problem)


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (a temporary file in the same folder, then `os.replace`).

    Raises
    ------
    StateFileError
        The folder does not exist or cannot be written (the message says which); nothing is left behind.
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise StateFileError(path, f"the folder {str(folder)!r} does not exist: create it first", "write")
    if path.is_dir():
        raise StateFileError(path, "it is a folder: give a file name", "write")
    tmp = None
    try:
        # same folder as the target: os.replace is atomic only within one file system
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{path.name}.", suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            os.fchmod(f.fileno(), file_mode())
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
        tmp = None
    except OSError as e:
        raise StateFileError(path, f"{e.strerror or e}", "write") from e
    finally:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically (see `atomic_write_bytes`)."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def _header_json(header: Mapping) -> str:
    # Infinity is allowed: a disabled check is stored as inf (energy_growth), and read back as such.
    return json.dumps(dict(header), sort_keys=True)


def npz_bytes(members: Mapping[str, NDArray], compress: bool = False) -> bytes:
    """The bytes of an ``.npz`` of ``members`` (as `numpy.savez` writes, or `numpy.savez_compressed`
    with ``compress``), each zip entry dated 1980-01-01: the same arrays give the same bytes."""
    buffer = _io.BytesIO()
    method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    with zipfile.ZipFile(buffer, "w", compression=method, allowZip64=True) as z:
        for name, a in members.items():
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = method
            info.external_attr = 0o644 << 16
            with z.open(info, "w", force_zip64=True) as f:
                np.lib.format.write_array(f, np.asanyarray(a), allow_pickle=False)
    return buffer.getvalue()


def atomic_save_npz(
    path: str | Path,
    arrays: Mapping[str, ArrayLike],
    header: Mapping,
    kind: str = STATE_FORMAT,
    compress: bool = False,
) -> Path:
    """Write ``arrays`` and a JSON ``header`` to a versioned ``.npz`` file, atomically.

    Parameters
    ----------
    path : file to write (the name is kept as given; ``.npz`` is conventional).
    arrays : name -> array; plain numeric, bool or text arrays (object arrays are refused).
    header : JSON-serializable; ``format`` (= ``kind``), ``schema_version`` and ``dempoly_version``
        are added.
    kind : the ``format`` recorded in the header, checked by `read_npz`.
    compress : deflate the members (a film's frames compress well; states hardly).

    Returns the path written.
    """
    if "header" in arrays:
        raise ValueError("'header' is reserved for the JSON header")
    members = {}
    for name, value in arrays.items():
        a = np.asarray(value)
        if a.dtype.kind == "O":
            raise ValueError(f"member {name!r} is an object array; dempoly files hold plain arrays only")
        members[name] = a
    full = {**header, "format": kind, "schema_version": SCHEMA_VERSION, "dempoly_version": __version__}
    data = npz_bytes({"header": np.array(_header_json(full)), **members}, compress=compress)
    return atomic_write_bytes(path, data)


# Keys a record's digest leaves out: the digest itself and what `write_json` adds to every file.
DIGEST_EXCLUDED = ("digest", "format", "schema_version", "dempoly_version")


def content_digest(record: Mapping) -> str:
    """SHA-256 of a JSON record's content as canonical JSON, without the keys of `DIGEST_EXCLUDED`: a
    checkpoint stores it beside its content, so that an edit of its index file is found on resume."""
    body = {k: v for k, v in record.items() if k not in DIGEST_EXCLUDED}
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode("utf-8")).hexdigest()


def jsonable(value):
    """``value`` with numpy scalars and arrays and tuples made plain, non-finite floats as None."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        return jsonable(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_json(path: str | Path, data: Mapping, kind: str | None = None) -> Path:
    """Write ``data`` as indented JSON, atomically; with ``kind``, ``format`` and ``schema_version`` are
    added (checked by `read_json`).

    Every JSON file dempoly writes goes through here, under one rule: the file is strict JSON, which
    has no NaN or infinity, so a non-finite float (an empty bin of a profile, a measure that could not
    be taken) is written as ``null`` (`jsonable`, which also makes numpy values plain). A reader takes
    null as "no value"; ``np.asarray(values, dtype=float)`` turns it back into NaN.
    """
    full = jsonable(dict(data))
    if kind is not None:
        full.update(format=kind, schema_version=SCHEMA_VERSION, dempoly_version=__version__)
    return atomic_write_text(path, json.dumps(full, indent=2, allow_nan=False))


def _check_version(path: Path, header: Mapping, kind: str | None, version: int) -> None:
    if kind is not None and header.get("format") != kind:
        found = header.get("format")
        what = "no format" if found is None else f"format {found!r}"
        what_it_is = _KINDS.get(found, "")
        raise _fail(
            path,
            f"it has {what}, not {kind!r}: it is not a file of that kind"
            + (f" ({what_it_is})" if what_it_is else ""),
        )
    wrote = header.get("dempoly_version", "an unknown version")
    if "schema_version" not in header:
        raise _fail(
            path,
            f"it has no schema_version: it was written by dempoly {wrote}, before files were versioned; "
            f"this dempoly ({__version__}) reads schema version {version}. Re-create it with this version.",
        )
    found = header["schema_version"]
    if found != version:
        raise _fail(
            path,
            f"it was written with schema version {found!r} by dempoly {wrote}; this dempoly ({__version__}) "
            f"reads schema version {version}. Read it with dempoly {wrote}, or re-create it with this one.",
        )


def check_schema_version(
    path: str | Path, record: Mapping, version: int = SCHEMA_VERSION, unversioned: int | None = None
) -> None:
    """Refuse a record (a JSON result file, a header) whose ``schema_version`` is not ``version``.

    Parameters
    ----------
    unversioned : the version a record without ``schema_version`` has (files written before their
        kind was versioned, whose layout the first version kept); None: such a record is refused.

    Raises
    ------
    StateFileError
        Naming the file, the version found and the dempoly that wrote it, and what to do: read it with
        that dempoly, or re-create it with this one.
    """
    if unversioned is not None and "schema_version" not in record:
        record = {**record, "schema_version": unversioned}
    _check_version(Path(path), record, None, version)


def check_text_version(path: str | Path, found: str | None, version: int, marker: str, remedy: str) -> None:
    """Refuse a text file whose version marker (``marker``, e.g. ``'# dempoly heap-profiles vN'``) is
    missing (``found`` None) or gives another version than ``version``; ``remedy`` says what to do.

    The one rule for dempoly's versioned text files (profiles.csv, .vtu, .pvd), as `check_schema_version`
    is for its JSON records.

    Raises
    ------
    StateFileError
        Naming the file, the marker or the version found, and ``remedy``.
    """
    if found is None:
        raise StateFileError(path, f"it has no {marker}: it was not written by dempoly, or by one before "
                                   f"these files were versioned; {remedy}")  # fmt: skip
    if found != str(version):
        raise StateFileError(path, f"its {marker} says version {found!r}; this dempoly ({__version__}) reads "
                                   f"version {version}: {remedy}")  # fmt: skip


def _open_bytes(path: Path) -> bytes:
    if not path.exists():
        raise _fail(path, "no such file")
    if path.is_dir():
        raise _fail(path, "it is a folder, not a file")
    try:
        return path.read_bytes()
    except OSError as e:
        raise _fail(path, f"it cannot be opened: {e.strerror or e}") from e


def read_npz(
    path: str | Path,
    kind: str = STATE_FORMAT,
    required: Mapping[str, ArraySpec] | None = None,
    optional: Mapping[str, ArraySpec] | None = None,
    version: int = SCHEMA_VERSION,
) -> tuple[dict, dict[str, NDArray]]:
    """Read a file written by `atomic_save_npz`, checking everything before returning.

    Parameters
    ----------
    path : the file.
    kind : the ``format`` the header must name.
    required : members that must be present, with what they must be (`ArraySpec`). With it given,
        members that are neither required nor ``optional`` are an error (a file of another layout).
    optional : members that may be present.
    version : the schema version the caller reads.

    Returns
    -------
    header : dict, the JSON header.
    arrays : dict of name -> ndarray, every member but the header.

    Raises
    ------
    StateFileError
        For every failure, naming the file and the problem.
    """
    path = Path(path)
    data = _open_bytes(path)
    if not data:
        raise _fail(path, "the file is empty (0 bytes): it was not written completely")
    if data.startswith(_NPY_MAGIC):
        raise _fail(path, "it is a .npy file (a single array), not a dempoly .npz file")
    if not data.startswith(_ZIP_MAGIC):
        raise _fail(path, "it is not a dempoly .npz file (not a zip archive at all)")
    arrays: dict[str, NDArray] = {}
    try:
        with np.load(_io.BytesIO(data), allow_pickle=False) as z:
            names = list(z.files)
            for name in names:
                arrays[name] = z[name]
    except ValueError as e:
        if "pickle" in str(e).lower() or "object arrays" in str(e).lower():
            raise _fail(path, "a member holds pickled objects, which dempoly never writes or reads") from e
        raise _fail(path, f"it is corrupted ({e})") from e
    # A damaged zip fails in many ways (BadZipFile, a CRC mismatch, zlib.error, EOFError, OSError, a
    # struct.error or KeyError from a bad directory entry): each is the same problem to the caller.
    except Exception as e:
        raise _fail(path, f"it is truncated or corrupted ({type(e).__name__}: {e})") from e
    if "header" not in arrays:
        raise _fail(
            path,
            "it has no 'header' member: it was not written by dempoly, or by a dempoly from before its "
            "files carried a header; re-create it with this version",
        )
    raw = arrays.pop("header")
    if raw.dtype.kind != "U" or raw.shape != ():
        raise _fail(path, f"its header is a {raw.dtype} array of shape {raw.shape}, not JSON text")
    try:
        header = json.loads(str(raw))
    except json.JSONDecodeError as e:
        raise _fail(path, f"its header is not valid JSON ({e})") from e
    if not isinstance(header, dict):
        raise _fail(path, f"its header is a JSON {type(header).__name__}, not an object")
    _check_version(path, header, kind, version)
    if required is not None:
        check_members(path, arrays, required, optional or {})
    return header, arrays


def check_members(
    path: Path, arrays: Mapping[str, NDArray], required: Mapping[str, ArraySpec], optional: Mapping
) -> None:
    """Check ``arrays`` (of the file ``path``) against their `ArraySpec`: the ``required`` are present,
    nothing else but the ``optional``; dtype kinds, shapes (named dimensions agree), finite values.
    Raises StateFileError naming the member."""
    missing = sorted(set(required) - set(arrays))
    if missing:
        raise _fail(path, f"members {missing} are missing")
    extra = sorted(set(arrays) - set(required) - set(optional))
    if extra:
        raise _fail(path, f"it has members {extra} that this layout does not have")
    sizes: dict[str, int] = {}
    for name, spec in {**required, **optional}.items():
        if name not in arrays:
            continue
        a = arrays[name]
        if a.dtype.kind not in spec.kinds:
            raise _fail(path, f"member {name!r} has dtype {a.dtype}, expected kind {spec.kinds!r}")
        if a.ndim != len(spec.shape):
            raise _fail(path, f"member {name!r} has shape {a.shape}, expected {len(spec.shape)} dimensions")
        for axis, (got, want) in enumerate(zip(a.shape, spec.shape, strict=True)):
            if isinstance(want, str):
                want = sizes.setdefault(want, got)
            if want is not None and got != want:
                raise _fail(
                    path, f"member {name!r} has shape {a.shape}: axis {axis} should be {want}, not {got}"
                )
        if spec.finite and a.dtype.kind == "f" and not np.isfinite(a).all():
            bad = np.argwhere(~np.isfinite(a))[0]
            raise _fail(path, f"member {name!r} has a non-finite value at index {tuple(int(k) for k in bad)}")


def read_json(
    path: str | Path, required: Iterable[str] = (), kind: str | None = None, version: int = SCHEMA_VERSION
) -> dict:
    """Read a JSON object, checking that it parses, is an object and has the ``required`` keys; with
    ``kind``, also its ``format`` and ``schema_version`` (see `write_json`).

    Raises
    ------
    StateFileError
        For every failure, naming the file and the problem.
    """
    path = Path(path)
    data = _open_bytes(path)
    if not data:
        raise _fail(path, "the file is empty (0 bytes)")
    try:
        value = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise _fail(path, f"it is not valid JSON ({e})") from e
    if not isinstance(value, dict):
        raise _fail(path, f"it holds a JSON {type(value).__name__}, not an object")
    if kind is not None:
        _check_version(path, value, kind, version)
    missing = [k for k in required if k not in value]
    if missing:
        raise _fail(path, f"keys {missing} are missing")
    return value


def finite_number(path: str | Path, header: Mapping, key: str, positive: bool = False) -> float:
    """``header[key]`` as a float, which must be a finite (and, with ``positive``, positive) number.

    Raises StateFileError otherwise (booleans and text are not numbers).
    """
    value = header.get(key)
    if not is_finite_number(value) or (positive and value <= 0):
        need = "a positive finite number" if positive else "a finite number"
        raise _fail(Path(path), f"header field {key!r} is {value!r}, not {need}")
    return float(value)
