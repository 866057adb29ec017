"""Films of a run: frames recorded by an observer, rendered to an mp4 or a GIF.

Two steps, so that a long run is recorded cheaply and rendered once, or again with another colouring:

1. `FrameRecorder` is an observer (``sim.add_observer(FrameRecorder(), every=200)``) that keeps, per
   frame, the time, the bodies' coordinates and speeds, their pressure, the contacts (centres, force
   points, F_n) and the walls where they are. `FrameRecorder.save` writes them to one versioned
   ``.npz``; `load_frames` reads it back and raises `StateFileError` for any file it cannot read as
   written. The frames file is data, ``dempoly run``'s checkpoints keep it too: its home is
   `dempoly.formats.frames`, and this module hands on its names for the films' users.
2. `render_film` draws each frame with matplotlib — bodies coloured by a field (``speed`` m/s,
   ``pressure`` Pa compression positive, ``omega`` rad/s, or ``none``) on a colour scale fixed for the
   whole film, the force network as lines of width ∝ F_n, the walls, the time on each frame — and
   writes an mp4 (H.264, via imageio-ffmpeg, whose wheel ships its own ffmpeg binary) or a GIF
   (Pillow), chosen by the file's suffix. A tqdm progress bar shows the rendering
   (off a terminal, a line at a steady interval).

``dempoly animate FRAMES.npz -o film.mp4`` is the command-line form; ``dempoly run`` records and
renders a film when its scene file asks for one. Install with ``pip install 'dempoly[film]'``.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from dempoly.errors import InvalidParameterError, MissingDependencyError, StateFileError
from dempoly.formats.frames import FrameRecorder, Frames, load_frames
from dempoly.outdir import file_mode

__all__ = ["FIELDS", "FrameRecorder", "Frames", "load_frames", "render_film"]

# Colouring fields: label on the colour bar (with units).
FIELDS = {
    "speed": "speed |v| (m/s)",
    "pressure": "pressure (S_xx + S_zz)/2 (Pa, compression > 0)",
    "omega": "angular velocity ω (rad/s)",
    "none": "",
}
SUFFIXES = (".mp4", ".gif")


def _writer(path: Path, fps: float):
    try:
        import imageio.v2 as imageio
    except ImportError as error:
        raise MissingDependencyError(
            f"films need imageio, which could not be imported ({error}); install: pip install 'dempoly[film]'"
        ) from error
    if path.suffix == ".gif":
        # Pillow's GIF writer takes the frame duration in ms
        return imageio.get_writer(path, mode="I", duration=1000.0 / fps, loop=0)
    try:
        import imageio_ffmpeg  # noqa: F401
    except ImportError as error:
        raise MissingDependencyError(
            f"mp4 films need imageio-ffmpeg ({error}); install: pip install 'dempoly[film]', or write a .gif"
        ) from error
    return imageio.get_writer(path, fps=fps, codec="libx264", quality=7, macro_block_size=16)


def render_film(
    frames: Frames,
    path: str | Path,
    *,
    field: str = "speed",
    fps: float = 20.0,
    forces: bool = True,
    title: str | None = None,
    progress: bool | None = None,
) -> Path:
    """Render recorded frames to an mp4 or a GIF at ``path``; returns the path.

    Parameters
    ----------
    frames : Frames
        From `FrameRecorder` or `load_frames`.
    path : str or Path
        ``.mp4`` or ``.gif``.
    field : {"speed", "pressure", "omega", "none"}
        What colours the bodies; the colour scale spans the 1st to 99th percentile over the whole film.
    fps : float
        Frames per second of the film.
    forces : bool
        Draw the force network (lines from centre to centre, or to the force point at a wall; width ∝ F_n).
    progress : bool or None
        A tqdm bar while rendering; None: on a terminal, else a line at a steady interval
        (`dempoly.progress`); False: nothing.
    """
    path = Path(path)
    if path.suffix not in SUFFIXES:
        raise InvalidParameterError(f"film {path}: the file name must end in one of {SUFFIXES}")
    if field not in FIELDS:
        raise InvalidParameterError(f"film field {field!r}: choose one of {sorted(FIELDS)}")
    if not fps > 0:
        raise InvalidParameterError(f"film fps must be > 0, got {fps!r}")
    if not len(frames):
        raise InvalidParameterError("the film has no frames")
    if not path.parent.is_dir():
        raise InvalidParameterError(
            f"film {path}: the folder {str(path.parent)!r} does not exist: create it first"
        )
    if path.is_dir():
        raise InvalidParameterError(f"film {path}: it is a folder; give a file name ending in .mp4 or .gif")
    # rendered under a temporary name and moved into place: an interrupted render leaves no half film
    partial = path.with_name(f".{path.stem}.partial{path.suffix}")
    try:
        return _render(frames, path, partial, field, fps, forces, title, progress)
    except OSError as e:  # a full disk
        raise StateFileError(path, f"{e.strerror or e}", "write") from e
    finally:
        partial.unlink(missing_ok=True)


def _render(frames, path: Path, partial: Path, field, fps, forces, title, progress) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection, PolyCollection

    from dempoly.progress import Reporter

    writer = _writer(partial, fps)
    mm = 1e3
    polygons = [_bodies(frames, k) for k in range(len(frames))]
    every = np.concatenate(
        [np.concatenate(p) for p in polygons if p] + [w.reshape(-1, 2) for w in frames.walls]
    )
    lo, hi = every.min(axis=0) * mm, every.max(axis=0) * mm
    pad = 0.04 * float(max(hi - lo))
    values = getattr(frames, field) if field != "none" else None
    fig, ax = plt.subplots(figsize=(9.6, 7.2), dpi=100)
    bodies = PolyCollection([], edgecolors="0.3", linewidths=0.3)
    if values is not None:
        allv = np.concatenate(values)
        vmin, vmax = np.percentile(allv, [1, 99]) if allv.size else (0.0, 1.0)
        bodies.set_cmap("viridis")
        bodies.set_clim(float(vmin), float(max(vmax, vmin + 1e-300)))
        bodies.set_array(np.zeros(0))
        fig.colorbar(bodies, ax=ax, shrink=0.8, label=FIELDS[field])
    else:
        bodies.set_facecolor("0.82")
    walls = PolyCollection([], facecolors="0.35", edgecolors="0.1")
    network = LineCollection([], colors="firebrick")
    ax.add_collection(walls)
    ax.add_collection(bodies)
    if forces:
        ax.add_collection(network)
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("z (mm)")
    head = f"{title}   " if title else ""
    ax.set_title(f"{head}t = {0.0:9.3f} ms", family="monospace")
    fig.tight_layout()
    # line widths on the 99th percentile of F_n over the film: the impacts of a start would else make
    # every later contact a hairline
    every_fn = np.concatenate([np.maximum(f, 0.0) for f in frames.fn] + [np.zeros(1)])
    fn_max = float(np.percentile(every_fn[every_fn > 0], 99)) if np.any(every_fn > 0) else 1.0
    if forces:
        from matplotlib.lines import Line2D

        proxy = Line2D([], [], color="firebrick", linewidth=2.5)
        ax.legend([proxy], [f"contact force network, width ∝ F_n ({fn_max:.2g} N widest)"], loc="upper right",
                  fontsize="small")  # fmt: skip
    # a bar on a terminal, a line at a steady interval off one (a log, CI: `dempoly.progress`)
    bar = (
        None
        if progress is False
        else Reporter(len(frames), f"film {path.name}", terminal=progress, unit="frame")
    )
    try:
        for k in range(len(frames)):
            bodies.set_verts([p * mm for p in polygons[k]])
            fixed = frames.fixed[: len(polygons[k])]
            if values is not None:
                bodies.set_array(np.asarray(values[k]))
            else:
                bodies.set_facecolor(
                    np.where(fixed[:, None], [[0.55, 0.55, 0.6, 1.0]], [[0.82, 0.82, 0.86, 1.0]])
                )
            w = frames.walls[k]
            walls.set_verts([w[v, : frames.wall_counts[v]] * mm for v in range(len(w))])
            if forces:
                segments = np.stack([frames.contact_start[k], frames.contact_end[k]], axis=1) * mm
                network.set_segments(segments)
                network.set_linewidths(
                    np.minimum(2.5 * np.maximum(frames.fn[k], 0.0) / max(fn_max, 1e-300), 3.0)
                )
            ax.set_title(f"{head}t = {frames.times[k] * 1e3:9.3f} ms", family="monospace")
            fig.canvas.draw()
            writer.append_data(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())
            if bar is not None:
                bar.update(1)
        writer.close()
        os.chmod(partial, file_mode())
        os.replace(partial, path)
    finally:
        writer.close()
        plt.close(fig)
        if bar is not None:
            bar.close()
    return path


def _bodies(frames: Frames, k: int) -> list[NDArray]:
    """World polygons (m) of the bodies in frame k (frames of a pour have fewer bodies early on)."""
    q = frames.q[k]
    n = len(q)
    c, s = np.cos(q[:, 2])[:, None], np.sin(q[:, 2])[:, None]
    bx, by = frames.vertices[:n, :, 0], frames.vertices[:n, :, 1]
    world = np.stack((c * bx - s * by + q[:, 0:1], s * bx + c * by + q[:, 1:2]), axis=-1)
    return [world[b, : frames.counts[b]] for b in range(n)]
