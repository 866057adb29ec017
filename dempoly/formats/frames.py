"""The frames file of a run's film: `FrameRecorder`, an observer that records frames, and `load_frames`.

Per frame the recorder keeps the time, the bodies' coordinates and speeds, their pressure, the contacts
(centres, force points, F_n) and the walls where they are. `FrameRecorder.save` writes them to one
versioned ``.npz`` (`dempoly.formats.io`: plain arrays, no pickle, a JSON header, format
``"dempoly-frames"``); `load_frames` reads it back, every member checked, and raises `StateFileError` for
any file it cannot read as written. Rendering them is the drawing wing's (`dempoly.figures.film`): the
frames are data, written by ``dempoly run`` and its checkpoints (`dempoly.jobs`) as well.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from dempoly.checks import is_whole_number
from dempoly.errors import InvalidParameterError, StateFileError
from dempoly.formats.io import ArraySpec, atomic_save_npz, check_members, read_npz
from dempoly.stress import particle_stress

__all__ = ["FRAMES_FORMAT", "FrameRecorder", "Frames", "load_frames"]

FRAMES_FORMAT = "dempoly-frames"
_PER_FRAME = ("q", "speed", "omega", "pressure", "contact_start", "contact_end", "fn", "walls")


@dataclass
class Frames:
    """Recorded frames: the bodies' constants and one entry per frame in each list.

    Attributes
    ----------
    vertices : (N, n_max, 2) body-frame vertices (m); ``counts`` (N,); ``fixed`` (N,) bool.
    times : list of float, s.
    q : list of (N, 3) coordinates (m, rad); ``speed``, ``omega``, ``pressure`` lists of (N,).
    contact_start, contact_end : lists of (K, 2) line ends of the force network (m); ``fn`` (K,) N.
    walls : list of (W, m_max, 2) wall vertices (m); ``wall_counts`` (W,).
    """

    vertices: NDArray
    counts: NDArray
    fixed: NDArray
    wall_counts: NDArray
    times: list
    q: list
    speed: list
    omega: list
    pressure: list
    contact_start: list
    contact_end: list
    fn: list
    walls: list

    def __len__(self) -> int:
        return len(self.times)


class FrameRecorder:
    """Observer that records a frame at each call (see the module docstring)."""

    def __init__(self) -> None:
        self.frames: Frames | None = None

    def __call__(self, sim) -> None:
        m = sim.model
        if self.frames is None:
            self.frames = Frames(m.vertices.copy(), m.counts.copy(), m.fixed.copy(), m.wall_counts.copy(),
                                 [], [], [], [], [], [], [], [], [])  # fmt: skip
        elif self.frames.vertices.shape[0] != m.n_bodies:
            # bodies were added (a pour): bodies are only ever appended, so earlier frames keep a prefix
            self.frames.vertices, self.frames.counts = m.vertices.copy(), m.counts.copy()
            self.frames.fixed = m.fixed.copy()
        f = self.frames
        c = sim.contacts()
        q = sim.state.q
        sigma = particle_stress(sim)
        f.times.append(float(sim.time))
        f.q.append(q.copy())
        f.speed.append(np.hypot(sim.state.velocity[:, 0], sim.state.velocity[:, 1]))
        f.omega.append(sim.state.omega.copy())
        f.pressure.append(-0.5 * (sigma[:, 0, 0] + sigma[:, 1, 1]))
        f.contact_start.append(q[c.i, 0:2].copy())
        f.contact_end.append(np.where(c.is_wall[:, None], c.point, q[np.maximum(c.j, 0), 0:2]))
        f.fn.append(c.fn.copy())
        walls = sim.wall_vertices()
        padded = np.zeros((len(walls), int(max(m.wall_counts, default=3)), 2))
        for w, poly in enumerate(walls):
            padded[w, : len(poly)] = poly
            padded[w, len(poly) :] = poly[-1]
        f.walls.append(padded)

    def save(self, path: str | Path) -> Path:
        """Write the frames to ``path``: a versioned, compressed ``.npz`` (`dempoly.formats.io`, format
        ``"dempoly-frames"``), atomically."""
        f = self.frames
        if f is None or not len(f):
            raise InvalidParameterError("no frames were recorded: attach the FrameRecorder to a run first")
        arrays = {"vertices": f.vertices, "counts": f.counts, "fixed": f.fixed, "wall_counts": f.wall_counts,
                  "times": np.array(f.times, dtype=float)}  # fmt: skip
        for k in range(len(f)):
            for name in _PER_FRAME:
                arrays[f"{name}_{k:05d}"] = getattr(f, name)[k]
        return atomic_save_npz(path, arrays, {"frames": len(f)}, kind=FRAMES_FORMAT, compress=True)


# What each member of a frames file must be (`dempoly.formats.io.ArraySpec`); per frame k, members name_kkkkk.
_CONSTANTS = {
    "vertices": ArraySpec("f", ("N", None, 2), finite=True),
    "counts": ArraySpec("i", ("N",)),
    "fixed": ArraySpec("b", ("N",)),
    "wall_counts": ArraySpec("i", ("W",)),
    "times": ArraySpec("f", ("T",), finite=True),
}
_FRAME_SPECS = {
    "q": ArraySpec("f", ("n", 3), finite=True),
    "speed": ArraySpec("f", ("n",), finite=True),
    "omega": ArraySpec("f", ("n",), finite=True),
    "pressure": ArraySpec("f", ("n",), finite=True),
    "contact_start": ArraySpec("f", ("K", 2), finite=True),
    "contact_end": ArraySpec("f", ("K", 2), finite=True),
    "fn": ArraySpec("f", ("K",), finite=True),
    "walls": ArraySpec("f", ("W", None, 2), finite=True),
}


def load_frames(path: str | Path) -> Frames:
    """Frames written by `FrameRecorder.save`, every member checked.

    Raises
    ------
    InvalidParameterError
        There is no such file.
    StateFileError
        The file cannot be read back as written: not a dempoly frames file, truncated or corrupted,
        a frame missing, non-finite values, times that do not increase (the message says which).
    """
    path = Path(path)
    if not path.is_file():
        raise InvalidParameterError(f"{path}: no such frames file (dempoly run writes frames.npz)")
    header, z = read_npz(path, FRAMES_FORMAT)
    n = header.get("frames")
    if not is_whole_number(n) or n < 1:
        raise StateFileError(path, f"header field 'frames' is {n!r}, not a count of frames >= 1")
    per_frame = {f"{name}_{k:05d}": spec for k in range(n) for name, spec in _FRAME_SPECS.items()}
    check_members(path, {k: v for k, v in z.items() if k in _CONSTANTS}, _CONSTANTS, {})
    missing = sorted(set(per_frame) - set(z))
    if missing:
        raise StateFileError(path, f"{len(missing)} frame member(s) are missing, e.g. {missing[0]!r}")
    extra = sorted(set(z) - set(per_frame) - set(_CONSTANTS))
    if extra:
        raise StateFileError(path, f"it has members {extra[:3]} that a frames file does not have")
    times = z["times"]
    if len(times) != n:
        raise StateFileError(path, f"it has {len(times)} times for {n} frames")
    if n > 1 and not np.all(np.diff(times) > 0):
        k = int(np.flatnonzero(~(np.diff(times) > 0))[0])
        raise StateFileError(path, f"its times do not increase: frame {k + 1} at {times[k + 1]!r} s follows "
                                   f"{times[k]!r} s")  # fmt: skip
    n_bodies = len(z["counts"])
    for k in range(n):
        members = {f"{name}_{k:05d}": spec for name, spec in _FRAME_SPECS.items()}
        check_members(path, {m: z[m] for m in members}, members, {})
        if len(z[f"q_{k:05d}"]) > n_bodies or len(z[f"walls_{k:05d}"]) != len(z["wall_counts"]):
            raise StateFileError(path, f"frame {k} has more bodies or other walls than the file's constants")
    per = {name: [z[f"{name}_{k:05d}"] for k in range(n)] for name in _PER_FRAME}
    return Frames(z["vertices"], z["counts"], z["fixed"], z["wall_counts"], [float(t) for t in times], **per)
