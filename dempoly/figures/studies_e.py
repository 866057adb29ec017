"""The figure of study e, h1 and μ (`dempoly.heaps.studies.mu_path_page`): how far h1's base stresses at
μ > 0 lie from μ = 0 after the default relaxation, ten times longer, and FIRE, and how the two measures
move with the relaxation time.

It draws the arrays the study computed and computes nothing of its own. Stresses are drawn as fractions of
the peak S_zz at μ = 0, compression positive; lengths in mm.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from dempoly.figures.heap_plots import plt, save

__all__ = ["mu_path_figure"]


def mu_path_figure(
    path: str | Path, drawn: Mapping[float, dict], criteria: Mapping[str, float], longer: int
) -> Path:
    """Write ``path`` (PNG): one panel per μ of S_zz − S_zz(μ = 0) along the base for the default
    relaxation, the longest and FIRE; and a panel of the change from μ = 0 and the drift from the default
    against the relaxation time (in multiples of the default's), with the criteria's lines.

    Parameters
    ----------
    path : the PNG to write.
    drawn : for each μ, ``x_mm`` (bin centres, mm), ``mu0`` (S_zz at μ = 0 over the peak), ``stages``
        (multiple of the default's time → S_zz over the peak), ``fire`` (S_zz over the peak, or None),
        ``curves`` ((multiple, change from μ = 0, drift from the default), of the peak) and
        ``fire_change`` (FIRE's change from μ = 0, or None).
    criteria : ``settled`` and ``paper_bound`` (fractions of the peak; `dempoly.heaps.studies.CRITERIA`).
    longer : the design's longest multiple (`dempoly.heaps.studies.MU_PATH`).
    """
    fig, axes = plt.subplots(1, len(drawn) + 1, figsize=(5.2 * (len(drawn) + 1), 4.3), dpi=120, squeeze=False)
    axes = axes[0]
    for ax, (mu, d) in zip(axes, drawn.items(), strict=False):
        x, mu0 = d["x_mm"], d["mu0"]
        stages = d["stages"]
        if 1 in stages:
            ax.plot(x, stages[1] - mu0, "-o", ms=3, color="C0", label="default (KE criterion)")
        last = max(stages, default=1)
        if last > 1:
            ax.plot(x, stages[last] - mu0, "--s", ms=3, color="C1", label=f"{last}× the default's time")
        if d["fire"] is not None:
            ax.plot(x, d["fire"] - mu0, ":^", ms=3, color="C2", label="FIRE")
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("(S_zz − S_zz at μ = 0) / peak")
        ax.set_title(f"h1, μ = {mu:g}: S_zz against μ = 0 (FIRE)", fontsize=9)
        ax.legend(fontsize=8)
    ax = axes[-1]
    for k, (mu, d) in enumerate(drawn.items()):
        if not d["curves"]:
            continue
        multiple, change, drift = zip(*d["curves"], strict=True)
        ax.plot(multiple, change, "-o", ms=4, color=f"C{k}", label=f"μ = {mu:g}: change from μ = 0")
        ax.plot(multiple, drift, "--s", ms=4, color=f"C{k}", label=f"μ = {mu:g}: drift from the default")
        if d["fire_change"] is not None:
            ax.plot([longer + 0.7], [d["fire_change"]], "^", ms=7, color=f"C{k}",
                    label=f"μ = {mu:g}: FIRE's change from μ = 0")  # fmt: skip
    ax.axhline(
        criteria["paper_bound"], color="0.4", ls="-", lw=1, label=f"paper's bound {criteria['paper_bound']}"
    )
    ax.axhline(criteria["settled"], color="0.4", ls=":", lw=1, label=f"drift criterion {criteria['settled']}")
    ax.set_xlabel("relaxation time (multiples of the default's)")
    ax.set_ylabel("largest bin change of S_zz or S_xz / peak")
    ax.set_title("the measures against the relaxation time", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return save(fig, path)
