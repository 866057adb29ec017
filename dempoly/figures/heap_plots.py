"""Figures of the heaps like the paper's: Fig. 2 (the heaps drawn) and Fig. 3 (stress along the base);
and the time-step study's error against cost (`figure_time_step`).

Plotting sits outside the engine: these functions read heaps and profiles and never change them.
Lengths are drawn in mm, stresses in Pa with compression positive, z vertical. The heaps never draw
(docs/design.md §8); the command line hands the drawers here to them: `draw_heap_figures` to
`dempoly.heaps.save` (a heap folder's ``heap.png`` and ``stress.png``), `draw_paper_figures` to
`dempoly.heaps.paper.write` (``fig2.png``, ``fig3.png``).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

# Agg for scripts and the command line, unless pyplot is in use already (a notebook's inline backend)
if "matplotlib.pyplot" not in sys.modules:
    matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PolyCollection  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402
from matplotlib.ticker import FuncFormatter  # noqa: E402

from dempoly.heaps import SPACING, Heap  # noqa: E402
from dempoly.heaps.time_step import ENSEMBLE_FACTOR, H1_THRESHOLD, pour_line  # noqa: E402
from dempoly.stress import BaseProfile, average_profiles, particle_stress  # noqa: E402

__all__ = [
    "particle_pressure",
    "draw_heap",
    "plot_profiles",
    "average_profiles",
    "continuous_axis",
    "figure_heap",
    "figure_stress",
    "figure2",
    "figure3",
    "figure_time_step",
    "save",
    "draw_heap_figures",
    "draw_paper_figures",
]

_COLOURS = {"h1": "tab:blue", "h2": "tab:orange", "h3": "tab:green"}


def particle_pressure(heap: Heap) -> np.ndarray:
    """Pressure p = (S_xx + S_zz)/2 of each body in Pa, compression positive (`particle_stress`)."""
    sigma = particle_stress(heap.sim)
    return -0.5 * (sigma[:, 0, 0] + sigma[:, 1, 1])


def draw_heap(
    heap: Heap,
    ax=None,
    *,
    forces: bool = True,
    pressure: bool = True,
    colorbar: bool = True,
    xlim: tuple[float, float] | None = None,
    colorbar_label: str = "pressure (S_xx+S_zz)/2 (Pa, compression > 0)",
):
    """Draw a heap's particles (coloured by pressure), its floor and, optionally, its force network.

    Only the heap (`Heap.particles`) and the floor under it are drawn; particles that rolled away are
    left out. Force lines join the centres of touching particles (to the force point for a wall),
    their width proportional to the normal force. ``xlim`` (m) fixes the drawn range of x. A legend says
    what the grey particles (the fixed floor) and the red lines (contact forces, the widest one's F_n in N)
    are.
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(8, 4))
    sim = heap.sim
    m = sim.model
    members = heap.particles
    pos = sim.state.position
    if xlim is None:
        x_lo, x_hi = pos[members, 0].min() - 2 * SPACING, pos[members, 0].max() + 2 * SPACING
    else:
        x_lo, x_hi = xlim
    grey = heap.floor  # the fixed floor, or h1's row on springs (`floor_bodies`)
    floor = grey & (pos[:, 0] > x_lo) & (pos[:, 0] < x_hi)
    world = m.body_world_vertices(sim.state.q)
    show = np.flatnonzero(members | floor)
    polys = [world[k, : m.counts[k]] * 1e3 for k in show]
    collection = PolyCollection(polys, edgecolors="0.3", linewidths=0.25)
    if pressure:
        p = particle_pressure(heap)
        values = np.where(grey[show], np.nan, p[show])
        collection.set_array(np.ma.masked_invalid(values))
        collection.set_cmap("viridis")
        collection.set_clim(0.0, float(np.nanmax(values)) if np.isfinite(values).any() else 1.0)
        cmap = collection.get_cmap().with_extremes(bad="0.55")  # the fixed floor: grey
        collection.set_cmap(cmap)
    else:
        collection.set_facecolors(np.where(grey[show, None], [[0.55] * 3 + [1]], [[0.85] * 3 + [1]]))
    ax.add_collection(collection)
    for w in range(m.n_walls):
        wall = m.walls[w, : m.wall_counts[w]].copy()
        wall[:, 0] = np.clip(wall[:, 0], x_lo, x_hi)
        ax.add_collection(PolyCollection([wall * 1e3], facecolors="0.3", edgecolors="0.1"))
    key = []
    if np.any(grey[show]):
        on_springs = bool(np.any(grey[show] & ~m.fixed[show]))
        label = "floor particles on springs" if on_springs else "fixed floor particles"
        key.append(Patch(facecolor="0.55", edgecolor="0.3", label=label))
    if forces:
        c = sim.contacts()
        keep = members[c["i"]] | ((c["j"] >= 0) & members[np.maximum(c["j"], 0)])
        start = pos[c["i"][keep]]
        j = c["j"][keep]
        end = np.where((j >= 0)[:, None], pos[np.maximum(j, 0)], c["point"][keep])
        fn = np.maximum(c["fn"][keep], 0.0)
        if fn.size:
            # thinner lines in bigger heaps, so that the particles' colours still show
            widest = 2.5 * min(1.0, float(np.sqrt(150.0 / max(int(members.sum()), 1))))
            width = widest * fn / max(float(fn.max()), 1e-300)
            ax.add_collection(
                LineCollection(np.stack([start, end], axis=1) * 1e3, linewidths=width, colors="firebrick")
            )
            key.append(
                Line2D(
                    [], [], color="firebrick", lw=widest,
                    label=f"contact force, centre to centre; width ∝ F_n (widest {float(fn.max()):.2g} N)",
                )
            )  # fmt: skip
    if key:
        ax.legend(handles=key, loc="upper right", fontsize=7, framealpha=0.9)
    top = pos[members, 1].max() + 2 * SPACING
    ax.set_xlim(x_lo * 1e3, x_hi * 1e3)
    ax.set_ylim((heap.floor_level - 1.5 * SPACING) * 1e3, top * 1e3)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("z (mm)")
    if pressure and colorbar:
        ax.figure.colorbar(collection, ax=ax, shrink=0.8, label=colorbar_label)
    return ax


def continuous_axis(phi_deg: np.ndarray) -> np.ndarray:
    """Axes φ (degrees, modulo 180°) along x made continuous for drawing: each finite value moved by a
    multiple of 180° (the same axis) to lie within 90° of its finite neighbour to the left, the whole
    curve then shifted by a multiple of 180° so that its median lies in [0°, 180°)."""
    phi = np.asarray(phi_deg, dtype=float).copy()
    finite = np.isfinite(phi)
    if not finite.any():
        return phi
    values = np.unwrap(phi[finite], period=180.0)
    values -= 180.0 * np.floor(np.median(values) / 180.0)
    phi[finite] = values
    return phi


def plot_profiles(axes, label: str, profiles: Sequence[BaseProfile], colour: str | None = None) -> None:
    """Plot S_zz and S_xz on ``axes[0]`` and φ on ``axes[1]``, the seed spread (±1 std) shaded."""
    avg = average_profiles(profiles)
    x = avg["x"] * 1e3
    many = len(profiles) > 1
    suffix = f" ({len(profiles)} seeds)" if many else ""
    for key, style, marker in (("S_zz", "-", "o"), ("S_xz", "--", "s")):
        mean, std = avg[key]["mean"], avg[key]["std"]
        axes[0].plot(
            x, mean, style, color=colour, marker=marker, ms=4, mfc="none" if key == "S_xz" else colour,
            label=f"{label} {key}{suffix}",
        )  # fmt: skip
        if many:
            axes[0].fill_between(x, mean - std, mean + std, color=colour, alpha=0.2, lw=0)
    mean, std = continuous_axis(avg["phi_deg"]["mean"]), avg["phi_deg"]["std"]
    axes[1].plot(x, mean, "-", color=colour, marker="o", ms=3, label=f"{label}{suffix}")
    if many:
        axes[1].fill_between(x, mean - std, mean + std, color=colour, alpha=0.2, lw=0)


def _label_stress_axes(axes, band: str, with_xx: bool = False, ensemble: bool = True) -> None:
    axes[0].axhline(0.0, color="0.6", lw=0.5)
    axes[0].set_xlabel("x (mm)")
    axes[0].set_ylabel("stress (Pa, compression > 0)")
    dotted = ", S_xx (dotted)" if with_xx else ""
    axes[0].set_title(f"stress at the base: S_zz (solid, ●), S_xz (dashed, □){dotted}", fontsize=9)
    axes[0].figure.suptitle(band, fontsize=9)
    axes[0].legend(fontsize=7, handlelength=4)
    axes[1].axhline(90.0, color="0.6", lw=0.5)
    axes[1].set_xlabel("x (mm)")
    axes[1].set_ylabel("φ (degrees, counter-clockwise, mod 180°)")
    ensemble_note = "of the seed-mean stress, " if ensemble else ""
    axes[1].set_title(
        f"major principal axis: {ensemble_note}drawn continuous (φ and φ ± 180° are one axis)"
        + ("\nband ± the seeds' axial spread (doubled-angle standard deviation)" if ensemble else ""),
        fontsize=8,
    )
    axes[1].legend(fontsize=7)


def _band_text(profile: BaseProfile) -> str:
    height = (profile.band[1] - profile.band[0]) * 1e3
    return (
        f"stress averaged over the particles in bins {profile.bin_width * 1e3:.2f} mm wide, "
        f"centres less than {height:.2f} mm above the floor"
    )


def figure_heap(heap: Heap, title: str | None = None):
    """One heap drawn with pressure colours and force network (a panel of Fig. 2)."""
    fig, ax = plt.subplots(figsize=(9, 4.5), dpi=120)
    draw_heap(heap, ax)
    s = heap.shape()
    ax.set_title(
        title
        or f"{heap.kind}: {int(heap.particles.sum())} particles, base {heap.base}, "
        f"μ = {heap.parameters['mu']}, slope {s['angle_height_base_deg']:.1f}°, t = {heap.sim.time:.3f} s"
    )
    fig.tight_layout()
    return fig


def figure_stress(heap: Heap, profile: BaseProfile | None = None):
    """S_zz, S_xz (and S_xx dotted) along the base of one heap, and φ (one heap's Fig. 3)."""
    profile = heap.profile() if profile is None else profile
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), dpi=120)
    colour = _COLOURS.get(heap.kind)
    plot_profiles(axes, heap.kind, [profile], colour)
    axes[0].plot(profile.x * 1e3, profile.S_xx, ":", color=colour, lw=2, label=f"{heap.kind} S_xx")
    _label_stress_axes(axes, _band_text(profile), with_xx=True, ensemble=False)
    fig.tight_layout()
    return fig


def figure2(heaps: Mapping[str, Heap]):
    """Fig. 2: the heaps (one per kind, e.g. the first seed) drawn one above the other, on one x scale."""
    fig, axes = plt.subplots(len(heaps), 1, figsize=(9, 3.2 * len(heaps)), dpi=120, squeeze=False)
    half = max(float(np.abs(h.sim.state.position[h.particles, 0]).max()) for h in heaps.values())
    for ax, (kind, heap) in zip(axes[:, 0], heaps.items(), strict=True):
        draw_heap(heap, ax, xlim=(-half - 2 * SPACING, half + 2 * SPACING), colorbar_label="pressure (Pa)")
        s = heap.shape()
        ax.set_title(
            f"{kind}: {int(heap.particles.sum())} particles, μ = {heap.parameters['mu']}, "
            f"slope {s['angle_height_base_deg']:.1f}°"
        )
    fig.tight_layout()
    return fig


def figure3(profiles: Mapping[str, Sequence[BaseProfile]]):
    """Fig. 3: S_zz and S_xz along the base for each heap kind (left) and φ (right), seeds averaged."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), dpi=120)
    first = None
    for kind, group in profiles.items():
        plot_profiles(axes, kind, group, _COLOURS.get(kind))
        first = first or group[0]
    _label_stress_axes(axes, _band_text(first))
    fig.tight_layout()
    return fig


def _two_and_five(value: float, _position) -> str:
    """Minor tick labels of a log axis at 2 and 5 times a power of ten only (the others crowd)."""
    mantissa = value / 10 ** math.floor(math.log10(value) + 1e-9)
    return f"{value:g}" if round(mantissa) in (2, 5) and abs(mantissa - round(mantissa)) < 1e-6 else ""


def figure_time_step(results: dict):
    """The heap time-step study: base-stress error against wall time per build, log-log, one panel per
    heap, with the criteria (`dempoly.heaps.time_step`; ``results`` as its `analyse` returns them, with
    ``results["chosen"]["k"]``). Errors in Pa, wall times in s; a matplotlib Figure."""
    from dempoly.heaps.params import KINDS

    panels = [name for name in KINDS if results.get(name)]
    # one panel above the other: side by side, a page shrank the three to a third and their legends
    # to 6-px type
    fig, axes = plt.subplots(len(panels), 1, figsize=(8.0, 7.0 * len(panels)), squeeze=False)
    for ax, name in zip(axes[:, 0], panels, strict=True):
        data = results[name]
        failed = [r for r in data["rows"] if r["failed"]]
        if name == "h1":
            rows = [r for r in data["rows"] if r["k"] != data["finest_k"] and not r["failed"]]
            peak = data["peak_S_zz_Pa"]
            for key, label, marker in (
                ("max_abs_dS_zz_Pa", "max |ΔS_zz|", "o"),
                ("max_abs_dS_xz_Pa", "max |ΔS_xz|", "s"),
            ):
                x = [r["wall_time_s"] for r in rows]
                y = [max(r[key], 1e-12 * peak) for r in rows]
                ax.plot(x, y, marker=marker, label=label)
                for r, xi, yi in zip(rows, x, y, strict=True):
                    ax.annotate(
                        f"t_c/{r['k']}", (xi, yi), textcoords="offset points", xytext=(4, 4), fontsize=8
                    )
            equal = results.get("h1_equal_time")
            if equal:
                rows_eq = [r for r in equal["rows"] if r["k"] != equal["finest_k"] and not r["failed"]]
                x = [r["wall_time_s"] for r in rows_eq]
                y = [max(r["max_abs_dS_zz_Pa"], 1e-12 * peak) for r in rows_eq]
                ax.plot(x, y, marker="^", ls="-.", label="max |ΔS_zz|, every dt relaxed to the cap")
                for r, xi, yi in zip(rows_eq, x, y, strict=True):
                    ax.annotate(
                        f"t_c/{r['k']}", (xi, yi), textcoords="offset points", xytext=(4, -10), fontsize=8
                    )
            ax.axhline(H1_THRESHOLD * peak, color="k", ls="--", label="1 % of peak S_zz")
            ax.plot([], [], " ", label="one build per dt: no spread to show")
            ax.set_title(f"h1, base {data['base']}, μ = {data['mu']} ({data['n_particles']} particles)")
            ax.set_ylabel(f"max over base bins of |S(dt) − S(t_c/{data['finest_k']})| (Pa)")
            finest = next(r for r in data["rows"] if r["k"] == data["finest_k"])
            ax.axvline(finest["wall_time_s"], color="0.6", ls=":", label=f"cost of t_c/{data['finest_k']}")
        else:
            rows = [r for r in data["rows"] if r["k"] != data["finest_k"] and r["error_S_zz_Pa"] is not None]
            for key, per_seed, label, marker in (
                ("error_S_zz_Pa", "rms_dS_zz_per_seed_Pa", "rms ΔS_zz (seed rms; bars: seed range)", "o"),
                ("error_S_xz_Pa", "rms_dS_xz_per_seed_Pa", "rms ΔS_xz (seed rms; bars: seed range)", "s"),
            ):
                x = [r["mean_wall_time_s"] for r in rows]
                y = [r[key] for r in rows]
                # the spread over seeds: the range (min to max) of the seeds' own errors, and of their
                # wall times (4 to 8 seeds: a quartile range would interpolate between two of them)
                yerr = [[v - min(r[per_seed]) for v, r in zip(y, rows, strict=True)],
                        [max(r[per_seed]) - v for v, r in zip(y, rows, strict=True)]]  # fmt: skip
                xerr = [[v - min(r["wall_time_s"]) for v, r in zip(x, rows, strict=True)],
                        [max(r["wall_time_s"]) - v for v, r in zip(x, rows, strict=True)]]  # fmt: skip
                ax.errorbar(x, y, yerr=yerr, xerr=xerr, marker=marker, capsize=3, label=label)
                for r, xi, yi in zip(rows, x, y, strict=True):
                    ax.annotate(
                        f"t_c/{r['k']}", (xi, yi), textcoords="offset points", xytext=(4, 4), fontsize=8
                    )
            x = [r["mean_wall_time_s"] for r in rows]
            y = [r["mean_shift_S_zz_Pa"] for r in rows]
            ax.plot(x, y, marker="^", ls="-.", label="rms shift of the seed mean S_zz")
            counts = [n for r in data["rows"] for n in r["n_particles"] if n is not None]
            ax.axhline(data["spread_S_zz_Pa"], color="C3", ls=":", label="seed spread of S_zz")
            sampling = ENSEMBLE_FACTOR * math.sqrt(2.0 / len(data["seeds"])) * data["spread_S_zz_Pa"]
            ax.axhline(
                sampling,
                color="C2",
                ls=":",
                label=f"{ENSEMBLE_FACTOR:g} × its sampling rms (mean shift limit)",
            )
            ax.axhline(data["threshold_Pa"], color="k", ls="--", label="spread / 3")
            ax.set_title(
                f"{name}, base {data['base']}, μ = {data['mu']}, {len(data['seeds'])} seeds "
                f"({min(counts)}–{max(counts)} particles)" + pour_line(data, "\n"),
                fontsize=10,
            )
            ax.set_ylabel(f"rms over base bins of the difference to t_c/{data['finest_k']} (Pa)")
            finest = next(r for r in data["rows"] if r["k"] == data["finest_k"])
            ax.axvline(
                finest["mean_wall_time_s"], color="0.6", ls=":", label=f"cost of t_c/{data['finest_k']}"
            )
        for r in failed:
            what = "blew up" if name == "h1" else f"{len(r['failed'])}/{len(r['seeds'])} seeds blew up"
            ax.plot([], [], " ", label=f"t_c/{r['k']}: {what} (not plotted)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        lo, hi = ax.get_xlim()
        if hi < 3.0 * lo:
            # widen to a factor of 3, so that two ticks at least are labelled
            centre = math.sqrt(lo * hi)
            ax.set_xlim(centre / math.sqrt(3.0), centre * math.sqrt(3.0))
        ax.set_xlabel("wall time per heap build (s); one numba thread, shared machine")
        # plain numbers: a panel may span less than a decade, where 10^x labels crowd
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        ax.xaxis.set_minor_formatter(FuncFormatter(_two_and_five))
        ax.grid(True, which="both", alpha=0.3)
        # below the axes: inside, it hides points wherever the errors fall
        ax.legend(fontsize=9, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2)
    fig.suptitle(
        "Heap time step: base-stress error against cost (compression positive)\n"
        f"chosen dt = t_c/{results['chosen']['k']}"
    )
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.75 / fig.get_figheight()))  # room for the two-line title
    return fig


def save(fig, path: str | Path) -> Path:
    """Write ``fig`` as PNG to ``path`` and close it."""
    path = Path(path)
    fig.savefig(path)
    plt.close(fig)
    return path


def draw_heap_figures(heap: Heap, profile: BaseProfile, folder: str | Path) -> dict[str, Path]:
    """A heap folder's figures, ``heap.png`` (`figure_heap`) and ``stress.png`` (`figure_stress` of
    ``profile``), written to ``folder``: the `dempoly.heaps.result.HeapDrawer` that the command line
    gives `dempoly.heaps.save` and `dempoly.heaps.run_jobs`. Returns ``heap_png`` and ``stress_png``."""
    folder = Path(folder)
    return {
        "heap_png": save(figure_heap(heap), folder / "heap.png"),
        "stress_png": save(figure_stress(heap, profile), folder / "stress.png"),
    }


def draw_paper_figures(
    folder: str | Path, heaps: Mapping[str, Heap] | None, profiles: Mapping[str, Sequence[BaseProfile]]
) -> dict[str, Path]:
    """The paper page's ``fig2.png`` (`figure2` of ``heaps``; None: the one on disk is kept) and
    ``fig3.png`` (`figure3` of ``profiles``) in ``folder``: the `dempoly.heaps.paper.PaperDrawer` of
    ``dempoly paper``. Returns ``fig2`` and ``fig3``."""
    folder = Path(folder)
    if heaps is not None:
        save(figure2(heaps), folder / "fig2.png")
    return {"fig2": folder / "fig2.png", "fig3": save(figure3(profiles), folder / "fig3.png")}
