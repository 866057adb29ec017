"""What the heaps' checkpoints (`dempoly.heaps.checkpoint`) and ``dempoly run``'s
(`dempoly.jobs.run_checkpoint`) share: a folder whose index file, ``checkpoint.json``, names the files of
the checkpoint with their SHA-256 and carries a digest of itself (`dempoly.formats.io.content_digest`);
when the next checkpoint is due; and the one check that finds a damaged checkpoint before anything
resumes from it (`checkpoint_problem`). What a checkpoint holds is each user's own.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterable
from pathlib import Path

from dempoly.errors import InvalidParameterError, StateFileError
from dempoly.formats.io import content_digest, read_json
from dempoly.outdir import sha256

__all__ = ["CHECKPOINT_EVERY_S", "CheckpointFolder", "checkpoint_problem"]

CHECKPOINT_EVERY_S = 300.0  # s of wall time between checkpoints: a lost interval costs five minutes


class CheckpointFolder:
    """A checkpoint folder and its clock.

    Parameters
    ----------
    folder : path
        Where the checkpoint files go (created at the first save).
    every_s : float
        Wall-clock seconds between checkpoints (`due`); 0 saves at every opportunity (tests).
    option : str
        How the caller's user spells ``every_s``, for the error that refuses a negative one.
    """

    def __init__(self, folder: str | Path, every_s: float, option: str = "checkpoint every_s") -> None:
        if not every_s >= 0:
            raise InvalidParameterError(f"{option} must be >= 0 s, got {every_s!r}")
        self.folder = Path(folder)
        self.every_s = float(every_s)
        self._last = time.monotonic()
        self.saved = 0

    @property
    def index(self) -> Path:
        return self.folder / "checkpoint.json"

    def exists(self) -> bool:
        return self.index.is_file()

    def due(self) -> bool:
        """Whether ``every_s`` of wall time have passed since the last checkpoint (or the start)."""
        return time.monotonic() - self._last >= self.every_s

    def _count_save(self) -> None:
        """A checkpoint was written: the clock starts again."""
        self._last = time.monotonic()
        self.saved += 1

    def remove(self) -> None:
        """Delete the checkpoint (the work finished and its results are written): every state file and
        every temporary file in the folder, not only those the index names — a process killed half-way
        through a save leaves a new state the index does not name yet, or the index's own temporary
        file (`dempoly.formats.io`'s ``.<name>.*.tmp``) — then the index and the folder."""
        for path in [*self.folder.glob("*.npz"), *self.folder.glob(".*.tmp")]:
            path.unlink(missing_ok=True)
        self.index.unlink(missing_ok=True)
        with contextlib.suppress(OSError):
            self.folder.rmdir()


def checkpoint_problem(
    index: str | Path, required: Iterable[str], files: Iterable[str], kind: str | None = None
) -> str | None:
    """What is wrong with a checkpoint, or None if it is whole: its index file (JSON with a
    `content_digest` under ``digest``) unreadable, lacking a ``required`` key or edited after it was
    written, or a file it names missing or changed. For each key of ``files`` the index holds a file's
    bare name (beside the index) and, under ``<key>_sha256``, its SHA-256.

    The one check of the heaps' checkpoints (`dempoly.heaps.checkpoint`) and ``dempoly run``'s
    (`dempoly.jobs.run_checkpoint`): a damaged checkpoint is found before anything resumes from it."""
    index, files = Path(index), tuple(files)
    try:
        data = read_json(index, required=(*required, "digest", *files), kind=kind)
    except StateFileError as e:
        return e.problem
    if data["digest"] != content_digest(data):
        return f"{index.name} was changed after it was written (its digest does not match)"
    for key in files:
        name = data[key]
        path = index.parent / name if isinstance(name, str) and Path(name).name == name else None
        if path is None or not path.is_file():
            return f"its {key} file {name!r} is missing"
        if sha256(path) != data.get(f"{key}_sha256"):
            return f"its {key} file {name} was changed after it was written (truncated or replaced)"
    return None
