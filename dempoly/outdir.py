"""Output folders that are owned and verified: one lock per folder, a manifest of each finished result.

Every command that writes into an output folder (``dempoly run``, ``heap``, ``paper``, ``demo``,
``vtk``) holds its lock while it writes:

- `lock` creates ``.dempoly.lock`` in the folder, locks it with ``flock`` (released by the kernel when
  the process ends, however it ends) and writes its holder into it: pid, host, command and start time.
  A second process asking for the same folder gets `OutputLockedError`, which names the holder. A lock
  file whose holder has died (killed, a power cut) is no longer locked: the next run takes it over and
  says so. The lock is re-entrant within a process (`dempoly.heaps.run_jobs` under ``dempoly heap``).
- `write_manifest` records, once a result is complete, every file of it with its size and SHA-256 in
  ``manifest.json``, the last file written. `verify` checks a folder against its manifest before
  ``--resume`` trusts it: a missing, truncated or edited file, or a folder without a manifest, is
  reported with the file and what is wrong (`Verdict`), and the caller rebuilds it or refuses.
- `claim` refuses a folder whose manifest is another command's: no command writes into a folder
  another owns.
- `clear_previous` removes the files a previous result listed in its manifest (frames, films, VTK
  series of an earlier run into the same folder) and dempoly's files in the series folders it is
  given, so that no stale output stays beside a new one; other files are never touched.
- `file_mode` is the mode of a new file under the process's umask: dempoly's own writers (atomic
  writes go through a private temporary file) give their files the same mode as any other file.
"""

from __future__ import annotations

import contextlib
import datetime
import hashlib
import json
import os
import shlex
import socket
import sys
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

from dempoly.errors import OutputFolderError, OutputLockedError, StateFileError

__all__ = [
    "LOCK_NAME",
    "MANIFEST_NAME",
    "MANIFEST_FORMAT",
    "lock",
    "holder_of",
    "write_manifest",
    "verify",
    "Verdict",
    "clear_previous",
    "claim",
    "read_manifest",
    "file_mode",
    "release_all",
    "sha256",
]

LOCK_NAME = ".dempoly.lock"
MANIFEST_NAME = "manifest.json"
MANIFEST_FORMAT = "dempoly-manifest"

try:  # POSIX; elsewhere the lock file alone, with its holder's pid, marks a folder as taken
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None

_UMASK: int | None = None


def file_mode() -> int:
    """The permission bits of a new file under this process's umask (0o644 under the usual 022)."""
    global _UMASK
    if _UMASK is None:
        _UMASK = _read_umask()
    return 0o666 & ~_UMASK


def _read_umask() -> int:
    # /proc tells without changing it; elsewhere set-and-restore (at the first write, before threads)
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def sha256(path: str | Path) -> str:
    """The SHA-256 of a file, hex."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


# -- the lock ----------------------------------------------------------------------------------------
_HELD: dict[str, list] = {}  # resolved folder -> [open lock file, depth]


def _command() -> str:
    name = Path(sys.argv[0]).name if sys.argv and sys.argv[0] else "python"
    if name in ("__main__.py", "dempoly"):
        name = "dempoly"
    return " ".join([name, *(shlex.quote(a) for a in sys.argv[1:])])


def holder_of(out: str | Path) -> dict | None:
    """What the lock file of ``out`` says of its holder, or None (no lock file, or an unreadable one)."""
    try:
        value = json.loads((Path(out) / LOCK_NAME).read_text())
    except (OSError, ValueError):
        return None
    return value if isinstance(value, dict) else None


def _describe(holder: dict | None) -> str:
    if not holder:
        return "a process that has not yet said who it is"
    return (
        f"pid {holder.get('pid')} on {holder.get('host')}, '{holder.get('command')}', "
        f"started {holder.get('started')}"
    )


def _alive(pid: object) -> bool:
    if not isinstance(pid, int) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process: alive
        return True
    return True


def _acquire(out: Path, command: str, announce) -> object:
    path = out / LOCK_NAME
    for _ in range(10):  # the file may be removed by its holder between our open and our lock
        f = open(path, "a+", encoding="utf-8")  # noqa: SIM115 - held open for the lock's lifetime
        try:
            if fcntl is not None:
                try:
                    fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    holder = holder_of(out)
                    raise OutputLockedError(
                        f"{out} is in use by another dempoly run: {_describe(holder)}. Wait for it to "
                        "end, or give another output folder (--out)",
                        holder or {},
                    ) from None
                try:
                    same = os.fstat(f.fileno()).st_ino == os.stat(path).st_ino
                except FileNotFoundError:
                    same = False
                if not same:  # we locked a file its holder had just removed: lock the new one
                    f.close()
                    continue
            f.seek(0)
            old = f.read().strip()
            if old:
                try:
                    before = json.loads(old)
                except ValueError:
                    before = None
                before = before if isinstance(before, dict) else None
                if fcntl is None and before and before.get("host") == socket.gethostname():
                    if _alive(before.get("pid")):
                        raise OutputLockedError(
                            f"{out} is in use by another dempoly run: {_describe(before)}. Wait for it "
                            "to end, or give another output folder (--out)",
                            before,
                        )
                if announce is not None:
                    announce(
                        f"dempoly: taking over the lock of {out} from {_describe(before)}, which is no "
                        "longer running (it was killed or its machine stopped)"
                    )
            holder = {
                "pid": os.getpid(),
                "host": socket.gethostname(),
                "command": command,
                "started": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M:%S UTC"),
            }
            f.seek(0)
            f.truncate()
            f.write(json.dumps(holder))
            f.flush()
            with contextlib.suppress(OSError):
                os.chmod(path, file_mode())
            return f
        except BaseException:
            f.close()
            raise
    raise OutputLockedError(f"{out}: its lock file keeps being replaced; is another run starting?", {})


def _stderr(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


@contextlib.contextmanager
def lock(out: str | Path, command: str | None = None, announce=_stderr) -> Iterator[Path]:
    """Hold the lock of the output folder ``out`` (created if needed) for the ``with`` block.

    Parameters
    ----------
    out : the folder.
    command : what the lock file names as its holder's command (default: this process's command line).
    announce : called with one line when a stale lock (of a dead process) is taken over; None: silent.

    Raises
    ------
    OutputLockedError
        Another process holds the folder (the message names it: pid, host, command, start time).
    StateFileError
        The lock file cannot be written (the folder is a file, no permission, a full disk).
    """
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        key = str(out.resolve())
        if key in _HELD:
            _HELD[key][1] += 1
        else:
            _HELD[key] = [_acquire(out, command or _command(), announce), 1]
    except OSError as e:  # not a folder, no permission, a full disk
        raise StateFileError(out / LOCK_NAME, f"{e.strerror or e}", "write") from e
    try:
        yield out
    finally:
        held = _HELD[key]
        held[1] -= 1
        if held[1] == 0:
            del _HELD[key]
            _release(Path(key), held[0])


def _release(out: Path, f) -> None:
    # unlink while still holding the lock: a waiting process then finds the file gone and retries
    with contextlib.suppress(OSError):
        (out / LOCK_NAME).unlink()
    f.close()


def release_all() -> None:
    """Release every lock this process holds (before an immediate exit, `os._exit`)."""
    for key, (f, _) in list(_HELD.items()):
        del _HELD[key]
        _release(Path(key), f)


# -- the manifest ------------------------------------------------------------------------------------
def write_manifest(
    out: str | Path, files: Iterable[str | Path], command: str, identity: object = None
) -> Path:
    """Record the finished result in ``out``: each of ``files`` (in ``out``) with its size and SHA-256.

    Parameters
    ----------
    files : the result's files (paths inside ``out``).
    command : what wrote them (``"heap"``, ``"run"``, ``"vtk"``, …).
    identity : JSON value of what the result is of (its parameters), compared by `verify`.
    """
    from dempoly.formats.io import write_json

    out = Path(out)
    listed = {}
    for name in files:
        path = Path(name)
        rel = path.resolve().relative_to(out.resolve()).as_posix()
        listed[rel] = {"bytes": path.stat().st_size, "sha256": sha256(path)}
    body = {"command": command, "identity": identity, "files": dict(sorted(listed.items()))}
    return write_json(out / MANIFEST_NAME, body, kind=MANIFEST_FORMAT)


@dataclass(frozen=True)
class Verdict:
    """What `verify` found in a folder.

    Attributes
    ----------
    status : ``"empty"`` (no result and no manifest), ``"finished"`` (every listed file as recorded),
        ``"damaged"`` (a file missing, truncated or changed, or result files without a manifest) or
        ``"other"`` (a finished result of another command or other parameters).
    reason : what was found, naming the file (empty when finished).
    manifest : the manifest read (None without one).
    """

    status: str
    reason: str = ""
    manifest: dict | None = None

    @property
    def finished(self) -> bool:
        return self.status == "finished"


def read_manifest(out: str | Path) -> dict:
    """The manifest of ``out`` (StateFileError if it is missing or unreadable)."""
    from dempoly.formats.io import read_json

    m = read_json(Path(out) / MANIFEST_NAME, required=("command", "identity", "files"), kind=MANIFEST_FORMAT)
    if not isinstance(m["files"], dict) or not all(
        isinstance(v, dict) and isinstance(v.get("bytes"), int) and isinstance(v.get("sha256"), str)
        for v in m["files"].values()
    ):
        raise StateFileError(Path(out) / MANIFEST_NAME, "its 'files' are not a map of name -> bytes, sha256")
    return m


def verify(
    out: str | Path, command: str | None = None, identity: object = None, result_files: Iterable[str] = ()
) -> Verdict:
    """Check the folder ``out`` against its manifest.

    Parameters
    ----------
    command, identity : what the result must be of (None: anything); another is ``"other"``.
    result_files : names whose presence without a manifest means a result that was not finished or
        was written by a dempoly without manifests: ``"damaged"`` rather than ``"empty"``.
    """
    out = Path(out)
    if not (out / MANIFEST_NAME).exists():
        present = [n for n in result_files if (out / n).exists()]
        if present:
            return Verdict("damaged", f"{', '.join(present)} but no {MANIFEST_NAME}: the result was not "
                                      "finished (or was written by a dempoly without manifests)")  # fmt: skip
        return Verdict("empty")
    try:
        m = read_manifest(out)
    except StateFileError as e:
        return Verdict("damaged", e.problem)
    for rel, want in m["files"].items():
        path = out / rel
        if not path.is_file():
            return Verdict("damaged", f"{rel} is missing", m)
        size = path.stat().st_size
        if size != want["bytes"]:
            return Verdict("damaged", f"{rel} is {size} bytes, the manifest says {want['bytes']} "
                                      "(truncated or replaced)", m)  # fmt: skip
        if sha256(path) != want["sha256"]:
            return Verdict("damaged", f"{rel} was changed after it was written (its SHA-256 differs)", m)
    if command is not None and m["command"] != command:
        return Verdict(
            "other", f"it holds the result of 'dempoly {m['command']}', not of 'dempoly {command}'", m
        )
    if identity is not None and m["identity"] != identity:
        return Verdict("other", _difference(m["identity"], identity), m)
    return Verdict("finished", "", m)


def _difference(theirs: object, ours: object) -> str:
    if isinstance(theirs, dict) and isinstance(ours, dict):
        differ = {
            k: (theirs.get(k), ours.get(k))
            for k in sorted(set(theirs) | set(ours))
            if theirs.get(k) != ours.get(k)
        }
        shown = ", ".join(f"{k}: {a!r} there, {b!r} asked" for k, (a, b) in differ.items())
        return f"it holds a finished result of other parameters ({shown})"
    return "it holds a finished result of another input"


def claim(out: str | Path, command: str) -> None:
    """Refuse to let ``dempoly command`` write into ``out`` if its manifest is another command's.

    Raises
    ------
    OutputFolderError
        ``out`` holds the finished result of another command (a heap's folder given to ``dempoly run``,
        a run's folder to ``dempoly vtk -o``): nothing is written or removed there.
    """
    out = Path(out)
    try:
        owner = read_manifest(out)["command"]
    except StateFileError:  # none, or unreadable: nothing there that dempoly can show it owns
        return
    if owner != command:
        raise OutputFolderError(
            f"{out} holds the finished result of 'dempoly {owner}' (its {MANIFEST_NAME}); 'dempoly "
            f"{command}' does not write into another command's folder: give another output folder"
        )


def clear_previous(out: str | Path, also: Iterable[str | Path] = ()) -> list[Path]:
    """Remove the files the manifest of ``out`` lists, the manifest itself and the paths ``also``
    (files, or series folders: their ``.vtu``, ``.pvd``, ``.npz``, ``.json`` and temporary files, and the
    folder if that empties it); returns what was removed.

    A damaged or unreadable manifest removes only ``also``: dempoly never deletes a file it cannot
    show it wrote.
    """
    out = Path(out)
    removed = []
    try:
        listed = list(read_manifest(out)["files"])
    except StateFileError:
        listed = []
    for rel in listed:
        path = out / rel
        if path.is_file() and path.resolve().is_relative_to(out.resolve()):
            path.unlink()
            removed.append(path)
    for extra in also:
        path = Path(extra)
        if path.is_dir():
            for child in sorted(path.iterdir()):
                if child.is_file() and child.suffix in (".vtu", ".pvd", ".part", ".npz", ".json", ".tmp"):
                    child.unlink()
                    removed.append(child)
            with contextlib.suppress(OSError):
                path.rmdir()
        elif path.is_file():
            path.unlink()
            removed.append(path)
    with contextlib.suppress(FileNotFoundError):
        (out / MANIFEST_NAME).unlink()
    return removed
