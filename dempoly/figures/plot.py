"""Figures: packings drawn as polygons, with the contact forces as a force network.

Plotting sits outside the engine: these functions read a `Simulation` and never change it.
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

# Agg for scripts and the command line, unless pyplot is in use already (a notebook's inline backend)
if "matplotlib.pyplot" not in sys.modules:
    matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PolyCollection  # noqa: E402

__all__ = ["draw_packing", "save_packing"]


def draw_packing(
    sim,
    ax=None,
    *,
    forces: bool = True,
    color_by: np.ndarray | None = None,
    cmap="viridis",
    color_label: str | None = None,
):
    """Draw every body and wall of ``sim``; optionally the force network.

    Parameters
    ----------
    sim : Simulation
    ax : matplotlib Axes, optional
    forces : bool
        Draw each contact as a line from centre to centre (to the force point for walls), its
        width proportional to the normal force F_n.
    color_by : (N,) array, optional
        Colour the bodies by this quantity (e.g. pressure) instead of a flat grey; ``color_label``
        labels its colour bar (name and unit).

    Walls are drawn where they are at the simulation's time (kinematic walls move).
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(8, 6))
    m = sim.model
    world = m.body_world_vertices(sim.state.q)
    polys = [world[k, : m.counts[k]] * 1e3 for k in range(m.n_bodies)]
    faces = np.where(m.fixed[:, None], [[0.55, 0.55, 0.6, 1.0]], [[0.85, 0.85, 0.88, 1.0]])
    bodies = PolyCollection(polys, facecolors=faces, edgecolors="0.35", linewidths=0.3)
    if color_by is not None:
        bodies.set_array(np.asarray(color_by))
        bodies.set_cmap(cmap)
    ax.add_collection(bodies)
    walls = [w * 1e3 for w in sim.wall_vertices()]
    ax.add_collection(PolyCollection(walls, facecolors="0.3", edgecolors="0.1"))
    if forces:
        c = sim.contacts()
        if c["i"].size:
            start = sim.state.q[c["i"], 0:2]
            end = np.where((c["j"] >= 0)[:, None], sim.state.q[np.maximum(c["j"], 0), 0:2], c["point"])
            fn = np.maximum(c["fn"], 0.0)
            width = 3.0 * fn / max(float(fn.max()), 1e-300)
            ax.add_collection(
                LineCollection(np.stack([start, end], axis=1) * 1e3, linewidths=width, colors="firebrick")
            )
    xy = np.concatenate(polys)
    pad = 0.05 * float(np.ptp(xy[:, 0]) + 1e-9)
    ax.set_xlim(xy[:, 0].min() - pad, xy[:, 0].max() + pad)
    ax.set_ylim(min(xy[:, 1].min(), 0.0) - pad, xy[:, 1].max() + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("z (mm)")
    if color_by is not None:
        ax.figure.colorbar(bodies, ax=ax, shrink=0.7, label=color_label)
    return ax


def save_packing(sim, path: str | Path, title: str | None = None, **kwargs) -> Path:
    """Draw the packing with its force network to a PNG at ``path``."""
    path = Path(path)
    fig, ax = plt.subplots(figsize=(8, 6), dpi=130)
    draw_packing(sim, ax, **kwargs)
    if title:
        ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
