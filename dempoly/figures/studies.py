"""The figures of the studies of what builds a dip (`dempoly.heaps.studies`), drawn from the numbers
their pages compute: `group_figure` (studies b and c), `compliance_figure` (d), `disorder_figure` (a).

The studies' page functions take these as their ``draw`` argument (`dempoly.cli.studies` passes them):
the heaps compute, this wing draws (docs/design.md §8). Lengths in mm, stresses in Pa, compression
positive.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dempoly.figures.heap_plots import plt, save
from dempoly.heaps.measures import seed_statistics
from dempoly.heaps.studies import COMPLIANCE, FLOOR_STUDIES, floor_name, group_name, r_name

__all__ = ["group_figure", "compliance_figure", "disorder_figure"]


def group_figure(path: str | Path, name: str, rows: list[dict], averaged: list | None) -> Path:
    """``<name>.png``: for study c (and d's poured set and stiffness sweep) the seed-mean S_zz of each
    group (band ± 2 s.e.) and each heap's D and a_c (the poured set: its central share of the load; the
    sweep: both); for study b slope, D and ordered fraction against the impact speed, one line per kind
    and grains.

    ``rows`` are `dempoly.heaps.studies.group_page`'s, ``averaged`` (study c) each row's seed-mean
    profile and heap count (`dempoly.heaps.studies.group_profiles`).
    """
    if name == "impact":
        labels = ("slope (°)", "D", "ordered fraction", "a_c")
        fig, axes = plt.subplots(1, len(labels), figsize=(16, 4.2), dpi=120)
        lines: dict[tuple, list] = {}
        for r in rows:
            g = r["group"]
            lines.setdefault((g["kind"], g["grains"]), []).append(r)
        for k, ((kind, grains), members) in enumerate(sorted(lines.items())):
            members = sorted(members, key=lambda r: r["group"]["impact_speed_m_s"] or 0.0)
            v = [r["group"]["impact_speed_m_s"] for r in members]
            for ax, label in zip(axes, labels, strict=True):
                m = [r["measures"][label]["mean"] for r in members]
                e = [
                    2 * r["measures"][label]["sem"] if r["measures"][label]["n"] > 1 else 0.0 for r in members
                ]
                ax.errorbar(v, m, yerr=e, fmt="-o" if kind == "h2" else "--s", ms=4, capsize=3, color=f"C{k}",
                            label=f"{kind} {grains}")  # fmt: skip
        for ax, label in zip(axes, labels, strict=True):
            ax.set_xlabel("impact speed (m/s)")
            ax.set_ylabel(label)
            ax.set_title(f"{label}: seed mean ± 2 s.e.", fontsize=9)
        axes[0].legend(fontsize=7)
    else:
        # study c is judged on D and a_c; study d's poured set on D and the central share of the load, and
        # its stiffness sweep adds a_c (what the springs changed most)
        panels = {"poured": ("D", "central share"), "stiffness": ("D", "central share", "a_c")}.get(
            name, ("D", "a_c")
        )
        if len(panels) == 2:
            fig, axes = plt.subplots(1, 3, figsize=(15, 4.5), dpi=120)
        else:  # four panels in a square, readable on a page
            fig, grid = plt.subplots(2, 2, figsize=(12, 9), dpi=120)
            axes = grid.ravel()
        for k, r in enumerate(rows):
            colour = f"C{k}"
            mean_profile, heaps = averaged[k]
            if mean_profile is not None:
                x, s_zz = mean_profile["x"] * 1e3, mean_profile["S_zz"]
                mean, sem = s_zz["mean"], s_zz["sem"]
                axes[0].plot(x, mean, "-o", ms=3, color=colour, label=f"{group_name(r['group'])} ({heaps})")
                axes[0].fill_between(x, mean - 2 * sem, mean + 2 * sem, color=colour, alpha=0.2, lw=0)
            for ax, label in zip(axes[1:], panels, strict=True):
                values = r["values"][label]
                ax.plot(np.full(len(values), k) + np.linspace(-0.15, 0.15, len(values)), values, ".",
                        color=colour, alpha=0.6)  # fmt: skip
                s = r["measures"][label]
                if s["n"] > 1:
                    lo, hi = s["ci95"]
                    ax.errorbar([k + 0.3], [s["mean"]], yerr=[[s["mean"] - lo], [hi - s["mean"]]], fmt="s",
                                color=colour, capsize=4)  # fmt: skip
        axes[0].set_xlabel("x (mm)")
        axes[0].set_ylabel("S_zz (Pa, compression > 0)")
        axes[0].set_title("seed-mean S_zz along the base, band ± 2 s.e.", fontsize=9)
        axes[0].legend(fontsize=7)
        titles = {"D": "dip D (of the peak)", "central share": "central third's share of the base load",
                  "a_c": "contact-normal anisotropy a_c"}  # fmt: skip
        for ax, label in zip(axes[1:], panels, strict=True):
            # the floor studies' groups differ only in the floor: name that, short enough not to collide
            ticks = [
                floor_name(r["group"]).replace(" ", "\n", 1)
                if name in FLOOR_STUDIES
                else group_name(r["group"]).replace(" ", "\n", 2)
                for r in rows
            ]
            ax.set_xticks(range(len(rows)), ticks, fontsize=7)
            ax.set_ylabel(titles[label])
            ax.set_title(f"{titles[label]}:\neach heap (dots), mean with 95 % interval (squares)", fontsize=9)
    fig.tight_layout()
    return save(fig, path)


def compliance_figure(path: str | Path, panels: list[tuple]) -> Path:
    """``compliance.png`` of study d: per μ, S_zz along the base with the lowest row fixed and on springs.
    ``panels`` are `dempoly.heaps.studies.compliance_page`'s ``(mu, fixed, springs, rms)`` (an empty
    panel where a heap is missing)."""
    fig, axes = plt.subplots(1, len(panels), figsize=(15, 4.2), dpi=120, squeeze=False)
    for ax, (mu, a, b, rms) in zip(axes[0], panels, strict=True):
        if a is None or b is None:
            continue
        ax.plot(a.x * 1e3, a.S_zz, "-o", ms=3, label="lowest row fixed")
        ax.plot(b.x * 1e3, b.S_zz, "-s", ms=3, label=f"on springs, K = {COMPLIANCE['base_springs']:g} N/m")
        ax.set_title(f"h1, μ = {mu:g}: rms difference {rms:.3f} of the peak", fontsize=9)
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("S_zz (Pa, compression > 0)")
        ax.legend(fontsize=8)
    fig.tight_layout()
    return save(fig, path)


def disorder_figure(path: str | Path, data: dict, threshold: float) -> Path:
    """``disorder.png`` of study a: the seed-mean S_zz at each r (band ± 2 s.e.), and each heap's D with
    their mean and the folded seed-mean profile's D against the criterion's ``threshold``. ``data`` is
    `dempoly.heaps.studies.disorder_page`'s: per r the averaged profile, the dips, the `bootstrap_dip`."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), dpi=120)
    for k, (r, (averaged, d, folded)) in enumerate(data.items()):
        if averaged is None:
            continue
        colour = f"C{k}"
        x = averaged["x"] * 1e3
        mean, sem = averaged["S_zz"]["mean"], averaged["S_zz"]["sem"]
        axes[0].plot(x, mean, "-o", ms=3, color=colour, label=f"r = {r_name(r)} ({len(d)} seeds)")
        axes[0].fill_between(x, mean - 2 * sem, mean + 2 * sem, color=colour, alpha=0.2, lw=0)
        stats = seed_statistics(d)
        axes[1].plot(np.full(len(d), k) + np.linspace(-0.15, 0.15, len(d)), d, ".", color=colour, alpha=0.6)
        if stats["n"] > 1:
            lo, hi = stats["ci95"]
            axes[1].errorbar([k + 0.3], [stats["mean"]], yerr=[[stats["mean"] - lo], [hi - stats["mean"]]],
                             fmt="s", color=colour, capsize=4)  # fmt: skip
            lo, hi = folded["ci95"]
            axes[1].errorbar([k + 0.42], [folded["D"]], yerr=[[folded["D"] - lo], [hi - folded["D"]]],
                             fmt="D", color="k", mfc=colour, capsize=4)  # fmt: skip
    axes[0].set_xlabel("x (mm)")
    axes[0].set_ylabel("S_zz (Pa, compression > 0)")
    axes[0].set_title("seed-mean S_zz along the base, band ± 2 s.e.", fontsize=9)
    axes[0].legend(fontsize=8)
    axes[1].axhline(threshold, color="0.5", ls="--", lw=1, label=f"criterion threshold {threshold}")
    axes[1].set_xticks(range(len(data)), [f"r = {r_name(r)}" for r in data])
    axes[1].set_ylabel("dip D (of the peak)")
    axes[1].set_title(
        "D of each heap (dots), their mean with its 95 % interval (squares);\n"
        "D of the folded seed-mean profile, bootstrap 95 % interval (diamonds: the criterion's)",
        fontsize=9,
    )
    axes[1].legend(fontsize=8)
    fig.tight_layout()
    return save(fig, path)
