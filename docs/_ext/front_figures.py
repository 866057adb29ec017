"""The front pages' pictures, committed in ``docs/_static/front/``: ``python docs/_ext/front_figures.py``.

- ``overlap.png``: the overlap geometry of the paper's Fig. 1 (two 12-gons, the overlap polygon, the
  force point, the crossing points, the chord normal and the lever arms), drawn from ``dempoly.overlap``;
- ``heap.png``: a relaxed heap h1 (base 19) coloured by pressure with its force network
  (``dempoly.figures.heap_plots.figure_heap``).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from dempoly import overlap, regular_polygon  # noqa: E402
from dempoly.figures import heap_plots  # noqa: E402
from dempoly.geometry import world_vertices  # noqa: E402
from dempoly.heaps import h1  # noqa: E402

OUT = Path(__file__).resolve().parents[1] / "_static" / "front"


def overlap_figure():
    body = regular_polygon(12, 0.5e-3)
    c_i, c_j = np.array([0.0, 0.0]), np.array([0.85e-3, 0.15e-3])
    P_i, P_j = world_vertices(body, c_i, 0.0), world_vertices(body, c_j, 0.2)
    ov = overlap(P_i, P_j)
    s = ov.centroid * 1e3
    fig, (whole, zoom) = plt.subplots(1, 2, figsize=(10, 4.2), dpi=120, width_ratios=(1.5, 1))
    for ax in (whole, zoom):
        for poly, name, colour in ((P_i, "$P_i$", "C0"), (P_j, "$P_j$", "C1")):
            closed = np.vstack([poly, poly[:1]]) * 1e3
            ax.plot(closed[:, 0], closed[:, 1], color=colour, label=name)
        o = np.vstack([ov.polygon, ov.polygon[:1]]) * 1e3
        ax.fill(o[:, 0], o[:, 1], color="tab:red", alpha=0.5, label="overlap $O$, area $A$")
        ax.plot(*s, "k*", ms=11, label="force point $S_{ij}$ (centroid of $O$)")
        ax.set_aspect("equal")
        ax.set(xlabel="x (mm)", ylabel="z (mm)")
    for c, name in ((c_i, "i"), (c_j, "j")):
        whole.plot(*(c * 1e3), "k+", ms=8)
        whole.annotate("", xy=s, xytext=c * 1e3, arrowprops={"arrowstyle": "->", "lw": 0.9, "color": "grey"})
        whole.text(*(c * 1e3 + [-0.03, -0.09]), f"$C_{name}$")
        whole.text(*((c * 1e3 + s) / 2 + [-0.03, 0.04]), f"$\\mathbf{{r}}_{name}$", color="grey")
    whole.set(xlim=(-0.55, 1.4), ylim=(-0.55, 0.7), title="two 12-gons, lever arms to the force point")
    zoom.plot(*(ov.points * 1e3).T, "ko", ms=5, label="crossings $X_a$, $X_b$: the chord")
    zoom.plot(*(ov.points * 1e3).T, "k--", lw=0.8)
    zoom.annotate("", xy=s + 0.08 * ov.normal, xytext=s, arrowprops={"arrowstyle": "->", "lw": 1.8})
    zoom.text(*(s + 0.09 * ov.normal), "$\\mathbf{n}$", fontsize=12)
    lo, hi = ov.polygon.min(axis=0) * 1e3, ov.polygon.max(axis=0) * 1e3
    middle, half = (lo + hi) / 2, 0.6 * max(hi - lo) + 0.03
    zoom.set(xlim=(middle[0] - half, middle[0] + half), ylim=(middle[1] - half, middle[1] + half))
    zoom.set_title("the overlap: $\\mathbf{n}$ normal to the chord")
    zoom.legend(fontsize=7, loc="lower right")
    fig.suptitle("The overlap geometry of the paper's Fig. 1", fontsize=11)
    fig.tight_layout()
    return fig


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    heap_plots.save(overlap_figure(), OUT / "overlap.png")
    heap = h1(base=19, mu=0.3)
    fig = heap_plots.figure_heap(heap, title="h1, base 19, μ = 0.3: pressure and force network")
    fig.set_size_inches(8, 3.6)
    heap_plots.save(fig, OUT / "heap.png")


if __name__ == "__main__":
    main()
