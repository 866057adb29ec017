"""Output folders that an interrupted run never leaves half-written (issue: runs that survive interruption).

Files are written into a staging folder inside the output folder and moved into place one by one with
`os.replace`, which is atomic on POSIX and Windows within one file system: a reader sees each file
either as it was or as it is now, never a mix inside a file and never a 0-byte ``state.npz``. The last
file written is the folder's manifest (`dempoly.outdir`), which ``--resume`` verifies.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from dempoly import outdir
from dempoly._version import __version__
from dempoly.errors import InvalidParameterError, StateFileError
from dempoly.formats import io
from dempoly.formats.io import jsonable

__all__ = ["check_output_dir", "staged", "write_json", "jsonable"]


def check_output_dir(out: str | Path) -> Path:
    """Create ``out`` (with its parents) and check that files can be written there, before any work.

    Raises
    ------
    InvalidParameterError
        ``out`` is a file, or cannot be created or written (the message says which and why).
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InvalidParameterError(f"--out {out}: is a file, not a folder; give a folder to write into")
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".dempoly-write-test-"):
            pass
    except OSError as e:
        raise InvalidParameterError(
            f"--out {out}: cannot write there ({e.strerror or e}); give another folder"
        ) from e
    return out


@contextlib.contextmanager
def staged(out: str | Path, command: str = "heap", identity: object = None) -> Iterator[Path]:
    """A staging folder inside ``out``; on success its files replace those in ``out`` one by one, and
    ``manifest.json`` lists them with their sizes and SHA-256 (`dempoly.outdir.write_manifest`:
    ``command`` and ``identity`` say what the result is of).

    On an exception (or Ctrl-C) the staging folder is removed and ``out`` keeps its old files. The old
    manifest is removed before the first file is replaced: a folder interrupted half-way through the
    replacement has no manifest, and ``--resume`` rebuilds it rather than trusting a mix.
    """
    out = check_output_dir(out)
    stage = Path(tempfile.mkdtemp(prefix=".staging-", dir=out))
    try:
        try:
            yield stage
        except OSError as e:  # a full disk while the files are written: the old ones stay
            raise StateFileError(out, f"{e.strerror or e} (the folder keeps its old files)", "write") from e
        files = sorted(p for p in stage.rglob("*") if p.is_file())
        (out / outdir.MANIFEST_NAME).unlink(missing_ok=True)
        for path in files:
            target = out / path.relative_to(stage)
            target.parent.mkdir(parents=True, exist_ok=True)
            with path.open("rb") as f:
                os.fsync(f.fileno())
            os.replace(path, target)
        outdir.write_manifest(out, [out / p.relative_to(stage) for p in files], command, identity)
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def write_json(path: str | Path, data) -> Path:
    """Write ``data`` (`dempoly.formats.io.write_json`: strict JSON, NaN as null) with the
    ``schema_version`` of this dempoly's files (`dempoly.formats.io`) and the ``dempoly_version`` that
    wrote it."""
    full = {**data, "schema_version": io.SCHEMA_VERSION}
    full.setdefault("dempoly_version", __version__)
    return io.write_json(path, full)
