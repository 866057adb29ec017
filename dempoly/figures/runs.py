"""The figures of a scene-file run (``dempoly run``): the packing at the end and the measures against time.

`draw_run_figures` is what `dempoly.jobs.scene_run.run_scene` draws when the file's ``[output]`` asks
for figures; it reads the simulation and the recorded series and never changes them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dempoly.figures.plot import draw_packing, plt
from dempoly.measures import MEASURES
from dempoly.stress import particle_stress

__all__ = ["draw_run_figures"]


def draw_run_figures(sim, name: str, series: dict, out: str | Path) -> dict[str, Path]:
    """A scene run's figures in ``out``: ``final.png`` (the packing with its force network, coloured by
    pressure in Pa) and ``measures.png`` (each recorded measure of ``series`` against the time in ms, in
    its unit of `dempoly.measures.MEASURES`), titled ``name``. Returns ``final_png`` and ``measures_png``
    (the latter only when a measure was recorded)."""
    out = Path(out)
    paths = {}
    sigma = particle_stress(sim)
    pressure = -0.5 * (sigma[:, 0, 0] + sigma[:, 1, 1])
    fig, ax = plt.subplots(figsize=(8, 6), dpi=120)
    draw_packing(sim, ax, color_by=pressure, color_label="pressure (S_xx + S_zz)/2 (Pa, compression > 0)")
    ax.set_title(f"{name}: t = {sim.time * 1e3:.2f} ms")
    fig.tight_layout()
    paths["final_png"] = out / "final.png"
    fig.savefig(paths["final_png"])
    plt.close(fig)
    names = [k for k in series if k != "time"]
    if names:
        fig, axes = plt.subplots(len(names), 1, figsize=(7, 2.6 * len(names)), dpi=120, squeeze=False)
        t_ms = np.array(series["time"]) * 1e3
        for ax, measure in zip(axes[:, 0], names, strict=True):
            ax.plot(t_ms, series[measure], marker=".", label=measure)
            ax.set_ylabel(f"{measure} ({MEASURES[measure][1]})")
            ax.legend(loc="best")
            ax.grid(alpha=0.3)
        axes[-1, 0].set_xlabel("time t (ms)")
        fig.suptitle(name)
        fig.tight_layout()
        paths["measures_png"] = out / "measures.png"
        fig.savefig(paths["measures_png"])
        plt.close(fig)
    return paths
