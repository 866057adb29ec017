"""The result of a heap build, `Heap`, and its folder on disk (`save`, `load`).

A heap folder holds ``summary.json`` (every figure of the heap and its `HeapParams`), ``profiles.json``
and ``profiles.csv`` (the stress along the base; its first line, ``# dempoly heap-profiles v1 (N rows)``,
is its version and length, `read_profiles_csv`), ``state.npz`` (the final `Simulation`) and, when
the caller draws them, the figures ``heap.png`` and ``stress.png``. `save` stages the files and moves
them into place one by one (`dempoly.heaps.output.staged`): an interrupted save leaves the folder as it
was.

The heaps are data and never draw (docs/design.md §8): `save` takes the drawing as a callable, a
`HeapDrawer` such as `dempoly.figures.heap_plots.draw_heap_figures`, which the command line passes.
"""

from __future__ import annotations

import csv
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from dempoly._version import __version__
from dempoly.errors import DempolyError, StateFileError
from dempoly.formats.io import check_schema_version, check_text_version, read_json
from dempoly.heaps import measures as heap_measures
from dempoly.heaps.output import staged, write_json
from dempoly.heaps.params import SPACING, HeapParams
from dempoly.heaps.shape import (
    angle_of_repose,
    base_width,
    bottom_layer,
    floor_bodies,
    heap_members,
    surface_profile,
    triangle_misfit,
)
from dempoly.simulation import Simulation
from dempoly.stress import BaseProfile, base_profile, floor_forces

__all__ = [
    "Heap", "HeapDrawer", "HeapRecord", "save", "load", "load_record", "read_profiles_csv", "compile_time",
]  # fmt: skip


def compile_time() -> float:
    """Seconds the compiled engine took to compile or load in this process (0 if it was not used)."""
    try:
        from dempoly.engines import compiled
    except ImportError:
        return 0.0
    return float(compiled.COMPILE_TIME or 0.0)


@dataclass
class Heap:
    """A built heap: the final simulation and what the analysis needs.

    Attributes
    ----------
    kind : ``"h1"``, ``"h2"`` or ``"h3"``.
    sim : Simulation, the final state (`Simulation.save` writes it; `Simulation.load` reads it back).
    params : HeapParams, every input of the build.
    floor_level : height of the floor's surface in m (h1: the top face of the fixed row).
    relaxation : the criterion, whether it was reached, and the kinetic energies at the end.
    construction : what the building phase did (particles placed or dropped, the steps taken, its time).
    wall_time_s : wall-clock time of the whole build in s.
    """

    kind: str
    sim: Simulation
    params: HeapParams
    floor_level: float
    relaxation: dict
    construction: dict = field(default_factory=dict)
    wall_time_s: float = 0.0

    @property
    def floor(self) -> NDArray:
        """(N,) bool: the floor's bodies (the fixed ones, and h1's spring-mounted row: `floor_bodies`);
        walls are floor as well."""
        return floor_bodies(self.sim)

    @property
    def particles(self) -> NDArray:
        """(N,) bool: the heap's particles, `heap_members` (held together by their contacts)."""
        return heap_members(self.sim)

    @property
    def outside(self) -> NDArray:
        """(N,) bool: movable particles that are not part of the heap (rolled away, fell off the floor)."""
        return ~self.floor & ~self.particles

    @property
    def parameters(self) -> dict:
        """The parameters as a dict (`HeapParams.to_dict`), with the dt and engine the build used."""
        return {**self.params.to_dict(), "dt_s": self.sim.dt, "engine_used": self.sim.engine_name}

    @property
    def base(self) -> int:
        return self.params.base

    def total_weight(self) -> float:
        """Σ m g of the heap's particles, in N (for the scene's thickness)."""
        m = self.sim.model
        return float(np.sum(m.mass[self.particles]) * np.hypot(*m.gravity))

    def base_vertical_force(self) -> float:
        """Σ of the vertical forces the floor exerts on the heap's particles, in N (`floor_forces`)."""
        _, f = floor_forces(self.sim, floor=self.floor, bodies=self.particles)
        return float(np.sum(f[:, 1]))

    def base_horizontal_force(self) -> float:
        """Σ of the horizontal forces the floor exerts on the heap, in N (zero for a symmetric heap)."""
        _, f = floor_forces(self.sim, floor=self.floor, bodies=self.particles)
        return float(np.sum(f[:, 0]))

    def profile(self, bin_width: float | None = None, band_height: float | None = None) -> BaseProfile:
        """Stress along the base (`dempoly.stress.base_profile`).

        Defaults: bins of 2 lattice spacings (two particles side by side) covering the nominal base
        ±base·d/2, and a band of 2 spacings above the floor (the lowest two rows of particles, about
        four particles per bin).
        """
        bin_width = 2.0 * SPACING if bin_width is None else bin_width
        band_height = 2.0 * SPACING if band_height is None else band_height
        return base_profile(
            self.sim,
            half_width=0.5 * self.base * SPACING,
            bin_width=bin_width,
            floor_level=self.floor_level,
            band_height=band_height,
            bodies=self.particles,
            floor=self.floor,
        )

    def shape(self) -> dict:
        """Slopes, base width and the departure from a triangle (`angle_of_repose`, `triangle_misfit`).

        The heap's angle of repose (``summary()["angle_of_repose_deg"]``) is ``angle_height_base_deg``,
        atan(2H/W): it uses the whole heap, so it stays meaningful for the few rows of a small heap,
        where a fit to each flank (``angle_deg``, recorded too) has two or three points.
        """
        pos = self.sim.state.position[self.particles]
        angle = angle_of_repose(pos, self.floor_level)
        x, top = surface_profile(pos, self.floor_level)
        misfit = triangle_misfit(x, top)
        bottom = bottom_layer(pos, self.floor_level)
        return {
            **angle,
            **misfit,
            "base_width_particles": base_width(pos, self.floor_level) / SPACING,
            "lowest_layer_particles": int(bottom.sum()),
        }

    def measures(self, profile: BaseProfile | None = None) -> dict:
        """What the heap's construction left in it (`dempoly.heaps.measures`): the dip D of its base
        profile, the ordered fraction (|ψ₆| > 0.9 over contact neighbours), the contact-normal
        anisotropy a_c (plain and weighted by the normal force, body–body contacts of the heap), the
        slope, and the packing fraction of the core box |x| < base·d/8, one spacing above the floor to
        half the heap's height (inside any heap whose flanks are straight lines from its top)."""
        sim = self.sim
        profile = self.profile() if profile is None else profile
        members = self.particles
        pos = sim.state.position
        c = sim.contacts()
        body = c["j"] >= 0
        i, j = c["i"][body], c["j"][body]
        psi = heap_measures.psi6(pos, i, j, sim.model.n_bodies)
        inside = members[i] & members[j]
        normals, fn = c["normal"][body][inside], np.maximum(c["fn"][body][inside], 0.0)
        height = float(pos[members, 1].max() - self.floor_level) if members.any() else 0.0
        half = 0.125 * self.base * SPACING
        box = (-half, half, self.floor_level + SPACING, self.floor_level + 0.5 * height)
        world = sim.model.body_world_vertices(sim.state.q)
        near = np.flatnonzero(members & (np.abs(pos[:, 0]) < half + SPACING) & (pos[:, 1] < box[3] + SPACING))
        polygons = [world[k, : sim.model.counts[k]] for k in near]
        return {
            "dip": heap_measures.dip(profile.S_zz),
            "ordered_fraction": heap_measures.ordered_fraction(psi, members),
            "order_threshold": heap_measures.ORDER_THRESHOLD,
            "mean_abs_psi6": float(np.mean(np.abs(psi[members]))) if members.any() else float("nan"),
            "contact_anisotropy": heap_measures.contact_anisotropy(normals),
            "contact_anisotropy_force_weighted": heap_measures.contact_anisotropy(normals, fn),
            "slope_deg": self.shape()["angle_height_base_deg"],
            "packing_fraction": heap_measures.packing_fraction(polygons, box)
            if box[3] > box[2]
            else float("nan"),
            "packing_box_m": list(box),
        }

    def summary(self) -> dict:
        """Everything `dempoly heap` writes to summary.json (a contract; see the CLI)."""
        sim = self.sim
        shape = self.shape()
        weight = self.total_weight()
        vertical = self.base_vertical_force()
        return {
            "kind": self.kind,
            "dempoly_version": __version__,
            "n_particles": int(np.sum(self.particles)),
            "n_fixed": int(np.sum(sim.model.fixed)),
            "n_outside": int(np.sum(self.outside)),
            "total_weight": weight,
            "total_weight_unit": "N",
            "base_vertical_force": vertical,
            "base_vertical_force_unit": "N",
            "base_vertical_force_relative_error": vertical / weight - 1.0,
            "base_horizontal_force": self.base_horizontal_force(),
            "angle_of_repose_deg": shape["angle_height_base_deg"],
            "shape": shape,
            "steps": int(sim.state.step),
            "simulated_time_s": float(sim.time),
            "wall_time_s": float(self.wall_time_s),
            "compile_time_s": compile_time(),
            "relaxation": self.relaxation,
            "relaxation_criterion_reached": bool(self.relaxation["reached"]),
            "construction": self.construction,
            "measures": self.measures(),
            "grains": self.params.grains,
            "protocol": self.params.protocol,
            "impact_speed_m_s": self.params.nominal_impact_speed(),
            "protocol_key": self.params.protocol_key,
            "base_springs_N_m": self.params.base_springs,
            "parameters": self.params.to_dict(),
            "engine": sim.engine_name,
            "integrator": self.params.integrator,
            "dt_s": sim.dt,
            "seed": self.params.seed,
            "stream": self.params.stream,
            "floor_level_m": self.floor_level,
            "spacing_m": SPACING,
        }


# Draws a heap's figures into a folder: called with the heap, its base profile and the folder (the
# staging folder of `save`), it writes its files there and returns their paths by name.
HeapDrawer = Callable[[Heap, BaseProfile, Path], Mapping[str, Path]]


def save(heap: Heap, out: str | Path, draw: HeapDrawer | None = None) -> dict[str, Path]:
    """Write a heap's summary, stress profiles, state and, with ``draw``, its figures to the folder ``out``.

    The files are staged and moved into place one by one (`dempoly.heaps.output.staged`), the figures
    with them, so that the folder's manifest lists them. Returns the paths written, by name
    (``summary``, ``profiles_json``, ``profiles_csv``, ``state``, then the names ``draw`` returns:
    ``heap_png`` and ``stress_png`` for `dempoly.figures.heap_plots.draw_heap_figures`).

    Parameters
    ----------
    draw : HeapDrawer, optional
        Called as ``draw(heap, profile, folder)`` inside the staging folder; it writes the figures there
        and returns their paths by name. None: no figures (the heaps never import the drawing wing,
        docs/design.md §8).
    """
    out = Path(out)
    profile = heap.profile()
    names = {
        "summary": "summary.json",
        "profiles_json": "profiles.json",
        "profiles_csv": "profiles.csv",
        "state": "state.npz",
    }
    with staged(out) as stage:
        write_json(stage / names["summary"], heap.summary())
        write_json(
            stage / names["profiles_json"],
            {
                "kind": heap.kind,
                "seed": heap.params.seed,
                "stream": heap.params.stream,
                "dip": heap_measures.dip(profile.S_zz),
                **profile.as_dict(),
            },  # fmt: skip
        )
        with (stage / names["profiles_csv"]).open("w", newline="") as f:
            # the version and the row count: what `read_profiles_csv` checks (a file cut at a line's end
            # would else read as a shorter profile)
            f.write(f"{PROFILES_CSV_HEADER}{PROFILES_CSV_VERSION} ({len(profile.rows())} rows)\n")
            writer = csv.writer(f)
            # units as name suffixes, like phi_deg: x_m, S_zz_Pa, …, floor_fz_N (n_particles is a count)
            writer.writerow(profiles_csv_columns())
            writer.writerows(profile.rows())
        heap.sim.save(stage / names["state"])
        drawn = {} if draw is None else draw(heap, profile, stage)
        names.update({k: str(Path(p).relative_to(stage)) for k, p in drawn.items()})
    return {k: out / v for k, v in names.items()}


# The first line of profiles.csv: the file's kind and the version of its layout (`read_profiles_csv`);
# spreadsheets and pandas skip it as a comment (``pandas.read_csv(path, comment="#")``).
PROFILES_CSV_HEADER = "# dempoly heap-profiles v"
PROFILES_CSV_VERSION = 1


def profiles_csv_columns() -> list[str]:
    """The columns of profiles.csv: `BaseProfile.COLUMNS` with their units as suffixes (``S_zz_Pa``)."""
    return [
        k if BaseProfile.UNITS[k] in ("deg", "1") else f"{k}_{BaseProfile.UNITS[k]}"
        for k in BaseProfile.COLUMNS
    ]


def read_profiles_csv(path: str | Path) -> dict[str, NDArray]:
    """The columns of a heap's ``profiles.csv`` (`save`), by name (``x_m``, ``S_zz_Pa``, …), as floats.

    Raises
    ------
    StateFileError
        The file is missing, has no version line (not written by dempoly, or by one before profiles.csv
        was versioned) or another version, other columns, or a row that is not numbers.
    """
    path = Path(path)
    if not path.is_file():
        raise StateFileError(path, "no such file" if not path.exists() else "it is a folder, not a file")
    try:
        text = path.read_text(encoding="utf-8")
        lines = text.splitlines()
    except (OSError, UnicodeDecodeError) as e:
        raise StateFileError(path, f"it cannot be read as text: {e}") from e
    first = lines[0] if lines else ""
    versioned = first.startswith(PROFILES_CSV_HEADER)
    found, _, count = first[len(PROFILES_CSV_HEADER) :].strip().partition(" ")
    check_text_version(path, found if versioned else None, PROFILES_CSV_VERSION,
                       f"first line '{PROFILES_CSV_HEADER}N'", "read it with the dempoly that wrote it, or "
                       "write it again with dempoly heap")  # fmt: skip
    rows = list(csv.reader(lines[1:]))
    columns = profiles_csv_columns()
    if not rows or rows[0] != columns:
        raise StateFileError(path, f"its columns are {rows[0] if rows else 'missing'}, not {columns}")
    said = count.removeprefix("(").removesuffix(" rows)")
    if not said.isdigit() or int(said) != len(rows) - 1 or not text.endswith("\n"):
        raise StateFileError(path, f"it has {len(rows) - 1} rows, its first line says {count or 'nothing'} "
                                   "(truncated, or edited)")  # fmt: skip
    try:
        values = np.array([[float(v) for v in r] for r in rows[1:]], dtype=float).reshape(-1, len(columns))
    except ValueError as e:
        raise StateFileError(path, f"a row is not {len(columns)} numbers ({e})") from e
    return {name: values[:, k].copy() for k, name in enumerate(columns)}


# What `load` needs from summary.json. Its ``schema_version`` must be `dempoly.formats.io.SCHEMA_VERSION`; a
# summary without one was written before heap results were versioned, in the layout of version 1.
SUMMARY_KEYS = ("kind", "parameters", "floor_level_m", "relaxation", "construction", "wall_time_s")


def load(out: str | Path, engine: str | None = None) -> Heap:
    """Rebuild a `Heap` from a folder written by `save` (``state.npz`` + ``summary.json``).

    Raises
    ------
    StateFileError
        The folder is missing, a file in it cannot be read back (`dempoly.formats.io`; the message names it),
        or its ``summary.json`` has another ``schema_version`` than this dempoly reads (the message
        says which dempoly wrote it and what to do).
    """
    out = Path(out)
    if not out.is_dir():
        raise StateFileError(
            out, "no such folder (a heap result is a folder with summary.json and state.npz)"
        )
    summary = read_json(out / "summary.json", required=SUMMARY_KEYS)
    check_schema_version(out / "summary.json", summary, unversioned=1)  # another layout is refused
    try:
        params = HeapParams.from_dict(summary["parameters"])
    except (DempolyError, TypeError, ValueError) as e:
        raise StateFileError(out / "summary.json", f"its parameters are invalid: {e}") from e
    sim = Simulation.load(out / "state.npz", engine=engine)
    return Heap(
        kind=summary["kind"],
        sim=sim,
        params=params,
        floor_level=summary["floor_level_m"],
        relaxation=summary["relaxation"],
        construction=summary["construction"],
        wall_time_s=summary["wall_time_s"],
    )


@dataclass
class HeapRecord:
    """A heap as its folder's JSON files record it (``summary.json``, ``profiles.json``), without its
    state: what a page needs to judge it when the state files are not kept (a committed study).

    It answers `params`, `profile` and `shape` as `Heap` does, from the recorded values.
    """

    folder: Path
    summary: dict
    profiles: dict

    @property
    def params(self) -> HeapParams:
        return HeapParams.from_dict(self.summary["parameters"])

    @property
    def kind(self) -> str:
        return self.summary["kind"]

    def profile(self) -> BaseProfile:
        """The base profile recorded in ``profiles.json`` (`Heap.profile`'s default bins)."""
        return BaseProfile.from_dict(self.profiles)

    def shape(self) -> dict:
        """The recorded `Heap.shape` (JSON's null read back as NaN)."""
        return {k: (float("nan") if v is None else v) for k, v in self.summary["shape"].items()}


def load_record(out: str | Path) -> HeapRecord:
    """The `HeapRecord` of a heap folder written by `save` (its state file is not needed).

    Raises
    ------
    StateFileError
        ``summary.json`` or ``profiles.json`` is missing or unreadable (the message names it).
    """
    out = Path(out)
    summary = read_json(out / "summary.json", required=SUMMARY_KEYS + ("shape",))
    check_schema_version(out / "summary.json", summary, unversioned=1)
    profiles = read_json(out / "profiles.json", required=("x", "S_zz", "bin_width_m", "band_m"))
    check_schema_version(out / "profiles.json", profiles, unversioned=1)
    return HeapRecord(folder=out, summary=summary, profiles=profiles)
