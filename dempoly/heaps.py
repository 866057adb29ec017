"""The three heaps of the paper's §3 (DESIGN.md §7): h1 on a lattice, h2 and h3 poured from a point source.

- `h1`: 12-gons on a hexagonal lattice, the lowermost row of ``base`` particles fixed, each row three
  particles shorter than the one below (a 30° slope; 1717 particles for base 100), relaxed under gravity.
- `h2`: the same particles dropped one by one from a point source above the middle onto a slightly
  rough floor (fixed 12-gons at small random heights) until the heap's lowest layer holds about
  ``base`` particles, then relaxed.
- `h3`: the same onto a smooth floor (a wall).

Each builder is a pure function of its parameters and seed: it returns a `Heap` (the final
`Simulation` with what is needed to analyse it) and writes nothing. The particles are the paper's:
regular 12-gons of 1 mm circumscribed diameter, ρ = 5000 kg/m³, Y = 1e7 N/m, γ_n = 0.1, k_t = 0.1,
g = 9.81 m/s².

The heap is the largest group of movable particles held together by their contacts (`heap_members`):
a 12-gon rolls far on a smooth floor, and particles that rolled away or fell off the floor's edge are
not part of it. Its angle of repose is atan(2H/W) from its height and the span of its lowest layer
(`angle_of_repose`, which also fits each flank).

Relaxation ends when the translational kinetic energy per particle, averaged over a window longer
than the heap's slowest vibration, falls below ``relax_energy``·m·g·d (m the particle mass, d the
lattice spacing), or when ``max_relax_time`` of simulated time has passed; which of the two happened
is recorded. A window average and not a single reading, because a heap vibrating in one collective
mode passes through states of almost zero kinetic energy twice a period. Translational and not total
kinetic energy, because a frictionless 12-gon rocking on a face is hardly damped (the rocking moves
the force point along the face, not the faces into each other) and carries no net force; the
rotational part is recorded as well.
"""

from __future__ import annotations

import math
import sys
import time
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from dempoly._version import __version__
from dempoly.contact import ContactParams
from dempoly.engines import fastest_engine
from dempoly.errors import InvalidParameterError
from dempoly.geometry import regular_polygon
from dempoly.scene import Scene, collision_time, suggest_dt
from dempoly.simulation import Simulation
from dempoly.stress import BaseProfile, base_profile, floor_forces

__all__ = [
    "Heap",
    "h1",
    "h2",
    "h3",
    "BUILDERS",
    "build",
    "build_many",
    "continue_relaxation",
    "default_engine",
    "heap_dt",
    "particle",
    "SIDES",
    "CIRCUMRADIUS",
    "SPACING",
    "ROW_HEIGHT",
    "angle_of_repose",
    "heap_cluster",
    "heap_members",
    "carried",
    "surface_profile",
    "triangle_misfit",
]

SIDES = 12
CIRCUMRADIUS = 0.5e-3  # m: "particles of about 1 mm diameter" (paper §2.1), taken as the circumscribed one
# With the first vertex at 15° the faces point at 0°, 30°, 60°, …: lattice neighbours (0°, ±60°) meet
# face to face, the particle stands on a face, and the lattice spacing is two apothems.
FACE_ANGLE = math.pi / SIDES
SPACING = 2.0 * CIRCUMRADIUS * math.cos(math.pi / SIDES)  # m, d: centre distance of lattice neighbours
ROW_HEIGHT = 0.5 * math.sqrt(3.0) * SPACING  # m: vertical distance of lattice rows
GRAVITY = 9.81  # m/s²
# h1's lattice is built with its spacing larger by this fraction (1 nm for 1 mm particles; gravity
# closes it at once, the heap then settles by a micrometre): faces that start exactly touching, apart
# only by rounding, can get a spurious overlap area of ~1e-9 m² from `dempoly.overlap` (the clipped
# pieces of two almost collinear faces do not cancel), and the heap would start lopsided.
LATTICE_GAP = 1e-6


def default_engine() -> str:
    """The fastest engine available here (`dempoly.engines.fastest_engine`: compiled, else numpy)."""
    return fastest_engine()


def particle(angle: float = FACE_ANGLE) -> NDArray:
    """Vertices (12, 2) in m of the heap particle: a regular 12-gon of circumradius 0.5 mm."""
    return regular_polygon(SIDES, CIRCUMRADIUS, angle)


@dataclass
class Heap:
    """A built heap: the final simulation and what the analysis needs.

    Attributes
    ----------
    kind : ``"h1"``, ``"h2"`` or ``"h3"``.
    sim : Simulation, the final state (`Simulation.save` writes it; `Simulation.load` reads it back).
    parameters : every input of the builder (base, μ, γ_n, seed, Y, k_t, density, engine,
        integrator, dt, relaxation settings, …).
    floor_level : height of the floor's surface in m (h1: the top face of the fixed row).
    relaxation : the criterion, whether it was reached, and the kinetic energies at the end.
    construction : what the building phase did (particles placed or dropped, steps, time).
    wall_time_s : wall-clock time of the whole build in s.
    """

    kind: str
    sim: Simulation
    parameters: dict
    floor_level: float
    relaxation: dict
    construction: dict = field(default_factory=dict)
    wall_time_s: float = 0.0

    @property
    def floor(self) -> NDArray:
        """(N,) bool: the floor's bodies (the fixed ones); walls are floor as well."""
        return self.sim.model.fixed.copy()

    @property
    def particles(self) -> NDArray:
        """(N,) bool: the heap's particles, `heap_members` (held together by their contacts)."""
        return heap_members(self.sim)

    @property
    def outside(self) -> NDArray:
        """(N,) bool: movable particles that are not part of the heap (rolled away, fell off the floor)."""
        return ~self.sim.model.fixed & ~self.particles

    @property
    def base(self) -> int:
        return int(self.parameters["base"])

    def total_weight(self) -> float:
        """Σ m g of the heap's particles, in N (for the scene's thickness)."""
        m = self.sim.model
        return float(np.sum(m.mass[self.particles]) * np.hypot(*m.gravity))

    def base_vertical_force(self) -> float:
        """Σ of the vertical forces the floor exerts on the heap's particles, in N (`floor_forces`)."""
        _, f = floor_forces(self.sim, bodies=self.particles)
        return float(np.sum(f[:, 1]))

    def base_horizontal_force(self) -> float:
        """Σ of the horizontal forces the floor exerts on the heap, in N (zero for a symmetric heap)."""
        _, f = floor_forces(self.sim, bodies=self.particles)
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
        bottom = _bottom_layer(pos, self.floor_level)
        return {
            **angle,
            **misfit,
            "base_width_particles": _base_width(pos, self.floor_level) / SPACING,
            "lowest_layer_particles": int(bottom.sum()),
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
            "compile_time_s": _compile_time(),
            "relaxation": self.relaxation,
            "relaxation_criterion_reached": bool(self.relaxation["reached"]),
            "construction": self.construction,
            "parameters": self.parameters,
            "engine": sim.engine_name,
            "integrator": self.parameters["integrator"],
            "dt_s": sim.dt,
            "seed": self.parameters["seed"],
            "floor_level_m": self.floor_level,
            "spacing_m": SPACING,
        }


# -- shape measures ---------------------------------------------------------------------------------
def carried(sim: Simulation, floor_level: float) -> NDArray:
    """(N,) bool: movable particles not fallen below the floor's surface."""
    return ~sim.model.fixed & (sim.state.position[:, 1] > floor_level - SPACING)


def heap_members(sim: Simulation) -> NDArray:
    """(N,) bool: the heap, the largest group of movable particles joined by body–body contacts.

    A particle that rolled away and touches only the floor, or fell off its edge, is not part of it:
    its weight is not the heap's, and it does not hold up the heap's relaxation. Contacts with the
    floor do not join (the floor would join every particle lying on it).
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    m = sim.model
    c = sim.contacts()
    free = ~m.fixed
    i, j = c["i"], c["j"]
    link = (j >= 0) & free[i] & free[np.maximum(j, 0)]
    n = m.n_bodies
    graph = coo_matrix((np.ones(int(link.sum())), (i[link], j[link])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    counts = np.bincount(label[free], minlength=int(label.max()) + 1)
    return free & (label == int(np.argmax(counts)))


def heap_cluster(
    sim: Simulation, floor_level: float, link: float = 1.25 * SPACING, max_speed: float | None = None
) -> NDArray:
    """(N,) bool: the heap proper, the largest group of particles linked by near neighbours.

    Two carried particles (`carried`) are linked when their centres are less than ``link`` apart
    (touching, or a gap of at most a quarter diameter: a heap poured onto a smooth floor spreads its
    lowest layer with small gaps, so open contacts must not split it). A particle that rolled away
    across the floor is not linked. ``max_speed`` (m/s) leaves out faster particles first (the falling
    stream, whose particles are closer than ``link`` near the source).
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    keep = carried(sim, floor_level)
    if max_speed is not None:
        keep &= np.hypot(*sim.state.velocity.T) < max_speed
    index = np.flatnonzero(keep)
    out = np.zeros(sim.model.n_bodies, dtype=bool)
    if index.size == 0:
        return out
    pairs = cKDTree(sim.state.position[index]).query_pairs(link, output_type="ndarray")
    n = index.size
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    out[index[label == int(np.argmax(np.bincount(label)))]] = True
    return out


def _bottom_layer(positions: NDArray, floor_level: float) -> NDArray:
    """Particles of the lowest layer: centre less than 0.75 d above the floor's surface."""
    return positions[:, 1] - floor_level < 0.75 * SPACING


def _base_width(positions: NDArray, floor_level: float) -> float:
    """Width in m of a heap's lowest layer: the span of its centres plus one spacing (0 if empty)."""
    x = positions[_bottom_layer(positions, floor_level), 0]
    return float(np.ptp(x) + SPACING) if x.size else 0.0


def angle_of_repose(positions: NDArray, floor_level: float, top_fraction: float = 0.2) -> dict:
    """Slope angle of the two flanks of a heap, in degrees, from its outermost particles.

    ``positions`` are the heap's particles (`heap_members`). The heap is cut into horizontal bands one
    lattice row high (band k holds the centres nearest to the height of the k-th lattice row above a
    row resting on the floor); each band's outermost centres on the left and on the right are the
    flanks. A straight line x(z) is fitted to each flank through the bands below the top
    ``top_fraction`` of the height (the rounded apex), and the angle is atan(1/|dx/dz|). For h1 every
    band is one lattice row and the result is 30° exactly.

    Also ``angle_height_base_deg`` = atan(2H/W), H the height of the highest centre above the lowest
    layer's and W the lowest layer's centre span: the slope of the triangle with the heap's height and
    base, which uses every row and so stays meaningful for small heaps (exactly 30° for h1 as well).

    Returns ``angle_deg`` (mean of the flanks), ``angle_left_deg``, ``angle_right_deg``,
    ``angle_height_base_deg``, ``rows``.
    """
    z0 = floor_level - 0.5 * SPACING  # where the centres of a row under the lowest one would sit
    band = np.rint((positions[:, 1] - z0) / ROW_HEIGHT).astype(int)
    levels, left, right = [], [], []
    for k in np.unique(band):
        x = positions[band == k, 0]
        levels.append(k * ROW_HEIGHT)
        left.append(x.min())
        right.append(x.max())
    levels, left, right = map(np.asarray, (levels, left, right))
    result = {"angle_deg": math.nan, "angle_left_deg": math.nan, "angle_right_deg": math.nan}
    result["rows"] = int(levels.size)
    if levels.size < 2:
        result["angle_height_base_deg"] = math.nan
        return result
    lowest = band == band.min()
    height = float(positions[:, 1].max() - positions[lowest, 1].mean())
    result["angle_height_base_deg"] = math.degrees(
        math.atan2(2.0 * height, float(np.ptp(positions[lowest, 0])))
    )
    use = levels <= levels.min() + (1.0 - top_fraction) * np.ptp(levels)
    if use.sum() < 2:
        use[:2] = True
    angles = []
    for name, edge in (("angle_left_deg", left), ("angle_right_deg", right)):
        slope = np.polyfit(levels[use], edge[use], 1)[0]  # dx/dz of this flank
        angle = math.degrees(math.atan2(1.0, abs(slope)))
        result[name] = angle
        angles.append(angle)
    result["angle_deg"] = float(np.mean(angles))
    return result


def surface_profile(
    positions: NDArray, floor_level: float, width: float = SPACING
) -> tuple[NDArray, NDArray]:
    """The heap's outline: height above the floor (m) of the highest centre in bins of ``width`` along x.

    ``positions`` are the heap's particles (`heap_members`). Returns the centres and heights of the
    bins that hold a particle.
    """
    x, z = positions[:, 0], positions[:, 1] - floor_level
    which = np.rint(x / width).astype(int)
    keys = np.unique(which)
    top = np.array([z[which == k].max() for k in keys])
    return keys * width, top


def triangle_misfit(x: NDArray, top: NDArray) -> dict:
    """How far an outline z(x) is from a triangle: the best symmetric tent z = a − b|x − c| fitted to it.

    Returns ``triangle_rms_misfit`` (rms of z − fit over the outline, divided by the heap height)
    and ``fill_ratio``: the area under the outline over that of the triangle with the same base and
    height (1 for a triangle; > 1 for a flattened, dome-like heap; < 1 for a concave one).
    """
    if x.size < 3:
        return {"triangle_rms_misfit": math.nan, "fill_ratio": math.nan}
    height = float(top.max())
    best = None
    for c in np.linspace(x.min(), x.max(), 41)[5:-5]:
        design = np.column_stack((np.ones_like(x), -np.abs(x - c)))
        coef, *_ = np.linalg.lstsq(design, top, rcond=None)
        rms = float(np.sqrt(np.mean((design @ coef - top) ** 2)))
        if best is None or rms < best:
            best = rms
    span = float(np.ptp(x)) + SPACING
    area = float(np.sum(top)) * float(np.median(np.diff(np.sort(x))))
    return {"triangle_rms_misfit": best / height, "fill_ratio": area / (0.5 * span * height)}


# -- building blocks --------------------------------------------------------------------------------
def _check(base: int, mu: float, gamma_n: float, seed: int, minimum: int) -> None:
    if int(base) != base or base < minimum:
        raise InvalidParameterError(f"base must be a whole number of particles >= {minimum}, got {base!r}")
    if int(seed) != seed:
        raise InvalidParameterError(f"seed must be a whole number, got {seed!r}")
    ContactParams(mu=mu, gamma_n=gamma_n)  # validates by field name


def heap_dt(params: ContactParams, density: float = 5000.0) -> float:
    """`suggest_dt` (s) for a heap of these particles: that of two free 12-gons meeting face to face.

    A poured heap starts with one particle, whose only partner is the floor (reduced mass m, not m/2):
    its own scene would suggest a time step √2 too long for the heap it becomes.
    """
    scene = Scene(params=params)
    scene.add_body(particle(), (0.0, 0.0), density=density)
    scene.add_body(particle(), (0.0, 2.0 * SPACING), density=density)
    return suggest_dt(scene)


def _compile_first(engine: str | None) -> None:
    """Compile (or load) the compiled engine before the clock starts: its one-off cost is reported as
    ``compile_time_s``, apart from the build's ``wall_time_s``."""
    if (engine or default_engine()) == "compiled":
        from dempoly.engines.compiled import ensure_compiled

        ensure_compiled()


def _compile_time() -> float:
    """Seconds the compiled engine took to compile or load in this process (0 if it was not used)."""
    try:
        from dempoly.engines import compiled
    except ImportError:
        return 0.0
    return float(compiled.COMPILE_TIME or 0.0)


def _make_simulation(
    scene: Scene, dt: float | None, engine: str | None, integrator: str, density: float
) -> Simulation:
    dt = heap_dt(scene.params, density) if dt is None else float(dt)
    return Simulation(scene, dt, integrator=integrator, engine=engine or default_engine())


def _window_steps(sim: Simulation, rows: float) -> int:
    """Steps in two periods of the slowest vertical vibration of a column of ``rows`` particles.

    A chain of n springs k and masses m, fixed at one end, vibrates slowest at ω₁ = ω₀·π/(2n),
    ω₀ = sqrt(k/m); with t_c = π·sqrt(m/(2k)) (`dempoly.collision_time`) two periods are
    8n/ω₀ = 8n·√2·t_c/π. Never fewer than 1000 steps.
    """
    t_c = collision_time(sim.scene)
    return max(1000, math.ceil(8.0 * max(rows, 1.0) * math.sqrt(2.0) * t_c / math.pi / sim.dt))


def _kinetic_energies(sim: Simulation, movable: NDArray) -> tuple[float, float]:
    """Mean translational and rotational kinetic energy (J) per particle of ``movable``."""
    m = sim.model
    v = sim.state.qdot
    n = max(int(movable.sum()), 1)
    trans = 0.5 * np.sum(m.mass[movable] * (v[movable, 0] ** 2 + v[movable, 1] ** 2)) / n
    rot = 0.5 * np.sum(np.where(m.rotation[movable], m.inertia[movable], 0.0) * v[movable, 2] ** 2) / n
    return float(trans), float(rot)


class _Progress:
    """A tqdm bar over simulated steps when ``enabled`` (None: only on a terminal), else nothing."""

    def __init__(self, enabled: bool | None, total: int, desc: str) -> None:
        if enabled is None:
            enabled = sys.stderr.isatty()
        self.bar = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit="step", desc=desc, dynamic_ncols=True)

    def update(self, steps: int, **info) -> None:
        if self.bar is not None:
            self.bar.update(steps)
            if info:
                self.bar.set_postfix(info, refresh=False)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def relax(
    sim: Simulation,
    movable,
    *,
    rows: float,
    relax_energy: float,
    max_relax_time: float,
    bar: _Progress | None = None,
) -> dict:
    """Run until the window-mean translational kinetic energy per particle is below the threshold.

    Parameters
    ----------
    sim : Simulation
    movable : callable () -> (N,) bool
        The particles whose kinetic energy counts (re-evaluated each window).
    rows : float
        Height of the heap in lattice rows, for the window length (`_window_steps`).
    relax_energy : float
        Threshold as a fraction of m·g·d (particle mass, gravity, lattice spacing).
    max_relax_time : float
        Cap on the simulated relaxation time in s.

    Returns
    -------
    dict with the criterion in words, ``reached``, the energies (J) of the last window, the
    threshold (J), the window (steps) and the relaxation time (s).
    """
    m_particle = float(np.min(sim.model.mass[~sim.model.fixed]))
    threshold = relax_energy * m_particle * GRAVITY * SPACING
    window = _window_steps(sim, rows)
    start = sim.time
    samples: list[tuple[float, float]] = []
    every = 10
    mask = movable()

    def sample(s: Simulation) -> None:
        samples.append(_kinetic_energies(s, mask))

    trans = rot = math.inf
    reached = False
    while True:
        samples.clear()
        mask = movable()
        sim.run(steps=window, observers=[(sample, every)], progress=False)
        trans = float(np.mean([a for a, _ in samples]))
        rot = float(np.mean([b for _, b in samples]))
        if bar is not None:
            bar.update(window, KE=f"{trans:.1e} J", goal=f"{threshold:.1e} J")
        if trans < threshold:
            reached = True
            break
        if sim.time - start >= max_relax_time:
            break
    return {
        "criterion": (
            f"mean translational kinetic energy per particle over {window} steps "
            f"< {relax_energy:g}·m·g·d = {threshold:.3g} J, or {max_relax_time:g} s of relaxation"
        ),
        "reached": reached,
        "threshold_J": threshold,
        "kinetic_energy_per_particle_J": trans,
        "rotational_energy_per_particle_J": rot,
        "window_steps": window,
        "rows": rows,
        "relaxation_time_s": sim.time - start,
    }


def continue_relaxation(heap: Heap, max_relax_time: float, relax_energy: float | None = None) -> Heap:
    """Relax a built (or reloaded, `dempoly.cli.load_heap`) heap further, for up to ``max_relax_time`` s.

    Stops as soon as the heap's criterion (or ``relax_energy``) is met, as `relax` does; the heap's
    ``relaxation`` record then describes the whole relaxation (its time is the sum) and its
    ``wall_time_s`` grows by the time spent here.
    """
    start = time.perf_counter()
    energy = heap.parameters["relax_energy"] if relax_energy is None else relax_energy
    rows = heap.relaxation.get("rows", math.ceil(heap.base / 3))
    before = heap.relaxation.get("relaxation_time_s", 0.0)
    record = relax(
        heap.sim,
        lambda: heap_members(heap.sim),
        rows=rows,
        relax_energy=energy,
        max_relax_time=max_relax_time,
    )
    record["relaxation_time_s"] += before
    record["continued_for_s"] = record["relaxation_time_s"] - before
    heap.relaxation = record
    heap.wall_time_s += time.perf_counter() - start
    return heap


def _parameters(kind: str, **kw) -> dict:
    return {"kind": kind, **kw, "dempoly_version": __version__}


def _default_relax_time(base: int) -> float:
    """Cap on the relaxation time (s): 0.02 s + 1e-4 s·base².

    The viscous normal damping takes the energy out of a vibration of frequency ω at a rate
    ~(c/m)(ω/ω₀)²; the slowest mode of a heap of n rows has ω ≈ ω₀π/(2n), so its decay time grows as
    n² ∝ base²: about 0.13 s per e-fold of its energy at base 100 (34 rows, c/m = γ_n·sqrt(Y/2m)
    ≈ 3.7e3/s), and a heap at rest needs several. Measured: base 16 relaxes in 0.02 s; base 100 at
    μ = 0.3 is still 3.8 % off its weight at 0.13 s.
    """
    return 0.02 + 1e-4 * base * base


# -- h1 ---------------------------------------------------------------------------------------------
def h1_positions(base: int, gap: float = 0.0) -> tuple[NDArray, NDArray]:
    """Centres (N, 2) in m and fixed-row flags of the h1 lattice: rows base, base − 3, …, ≥ 1.

    Row k is centred on x = 0 at height k·(√3/2)·d'; a row three shorter than the one below is
    shifted by half a spacing on the hexagonal lattice, which gives the 30° slope. The spacing is
    d' = d·(1 + gap): neighbours touch face to face for gap = 0.
    """
    spacing = SPACING * (1.0 + gap)
    centres, fixed = [], []
    for k in range(base // 3 + 1):
        n = base - 3 * k
        if n < 1:
            break
        x = (np.arange(n) - 0.5 * (n - 1)) * spacing
        centres.append(np.column_stack((x, np.full(n, k * ROW_HEIGHT * (1.0 + gap)))))
        fixed.append(np.full(n, k == 0))
    return np.concatenate(centres), np.concatenate(fixed)


def h1(
    base: int = 16,
    mu: float = 0.0,
    gamma_n: float = 0.1,
    seed: int = 0,
    *,
    Y: float = 1e7,
    k_t: float = 0.1,
    density: float = 5000.0,
    dt: float | None = None,
    engine: str | None = None,
    integrator: str = "gear6",
    relax_energy: float = 1e-9,
    max_relax_time: float | None = None,
    jitter: float = 0.0,
    progress: bool | None = False,
) -> Heap:
    """Heap h1 (paper §3.1): 12-gons on a hexagonal lattice, lowermost row fixed, slope 30°.

    The rows base, base − 3, … are placed on the lattice at once, neighbours face to face a nanometre
    apart (`LATTICE_GAP`), and the whole heap is relaxed under gravity (the paper: "the whole structure
    is built up and relaxed simultaneously", §4). With ``jitter`` = 0 (default) nothing is random and
    the seed is unused. ``jitter`` > 0 moves each movable particle by a random vector (from the seed)
    with components uniform in ±jitter·d: a nanometre (jitter ~1e-6) is physically nothing, but under
    the light loads of 1 mm particles the face-to-face overlaps are nanometres deep, so the relaxed
    contact network depends on such details; an ensemble over seeds measures how much.

    Parameters
    ----------
    base : particles in the fixed lowermost row (paper: 100, giving 1717 particles).
    mu, gamma_n : friction coefficient (paper: 0, 0.3, 0.6) and damping constant (paper: 0.1).
    seed : seed of the jitter (unused when jitter = 0).
    Y, k_t, density : Young modulus (N/m), tangential stiffness ratio, density (kg/m³).
    dt : time step in s; default `heap_dt` (suggest_dt, t_c/50, of two particles).
    engine, integrator : default the fastest registered engine and Gear6.
    relax_energy, max_relax_time : relaxation criterion (see the module docstring); the cap on the
        simulated relaxation time defaults to 0.02 s + 1e-4 s·base² (`_default_relax_time`).
    progress : show a tqdm bar (None: on a terminal only).
    """
    _check(base, mu, gamma_n, seed, minimum=4)
    _compile_first(engine)
    start = time.perf_counter()
    max_relax_time = _default_relax_time(base) if max_relax_time is None else float(max_relax_time)
    scene = Scene(params=ContactParams(Y=Y, gamma_n=gamma_n, mu=mu, k_t=k_t))
    centres, fixed = h1_positions(base, LATTICE_GAP)
    if jitter:
        rng = np.random.default_rng(seed)
        centres = centres + np.where(
            fixed[:, None], 0.0, rng.uniform(-jitter, jitter, centres.shape) * SPACING
        )
    shape = particle()
    for c, f in zip(centres, fixed, strict=True):
        scene.add_body(shape, c, density=density, fixed=bool(f))
    sim = _make_simulation(scene, dt, engine, integrator, density)
    rows = math.ceil(base / 3)
    bar = _Progress(progress, int(max_relax_time / sim.dt), f"h1 base {base}")
    try:
        relaxation = relax(
            sim,
            lambda: ~sim.model.fixed,
            rows=rows,
            relax_energy=relax_energy,
            max_relax_time=max_relax_time,
            bar=bar,
        )
    finally:
        bar.close()
    parameters = _parameters(
        "h1", base=int(base), mu=mu, gamma_n=gamma_n, seed=int(seed), Y=Y, k_t=k_t, density=density,
        dt=sim.dt, engine=sim.engine_name, integrator=integrator, relax_energy=relax_energy,
        max_relax_time=max_relax_time, jitter=jitter, sides=SIDES, circumradius_m=CIRCUMRADIUS,
        gravity=GRAVITY,
    )  # fmt: skip
    construction = {"placed": int(len(centres)), "rows": int(rows), "fixed_row": int(base)}
    return Heap(
        kind="h1",
        sim=sim,
        parameters=parameters,
        floor_level=0.5 * SPACING,
        relaxation=relaxation,
        construction=construction,
        wall_time_s=time.perf_counter() - start,
    )


# -- h2, h3 -----------------------------------------------------------------------------------------
def _poured(
    kind: str,
    base: int,
    mu: float,
    gamma_n: float,
    seed: int,
    *,
    Y: float,
    k_t: float,
    density: float,
    dt: float | None,
    engine: str | None,
    integrator: str,
    relax_energy: float,
    max_relax_time: float | None,
    drop_speed: float,
    clearance: float,
    roughness: float,
    floor_width: float,
    max_particles: int | None,
    progress: bool | None,
) -> Heap:
    _check(base, mu, gamma_n, seed, minimum=4)
    if not clearance >= 1.1:
        raise InvalidParameterError(f"clearance must be >= 1.1 particle spacings, got {clearance!r}")
    if not drop_speed >= 0:
        raise InvalidParameterError(f"drop_speed must be >= 0 m/s, got {drop_speed!r}")
    if not 0 <= roughness < 0.5:
        raise InvalidParameterError(f"roughness must be in [0, 0.5) particle spacings, got {roughness!r}")
    _compile_first(engine)
    start = time.perf_counter()
    rng = np.random.default_rng(seed)
    # the h1 cap plus 0.3 s for the avalanches and rolling that follow the last drop
    max_relax_time = 0.3 + _default_relax_time(base) if max_relax_time is None else float(max_relax_time)
    # A heap at the h1 angle (30°) holds base²/6 particles and flatter heaps fewer, but particles that
    # roll away or off the floor's edge are poured too: the cap is three times that.
    max_particles = math.ceil(base * base / 6 * 3) if max_particles is None else int(max_particles)
    scene = Scene(params=ContactParams(Y=Y, gamma_n=gamma_n, mu=mu, k_t=k_t))
    half = 0.5 * floor_width * base * SPACING
    if kind == "h2":
        # Rough floor: fixed 12-gons side by side, each lowered by a random fraction of `roughness`·d.
        n_floor = 2 * math.ceil(half / SPACING) + 1
        xs = (np.arange(n_floor) - (n_floor - 1) / 2) * SPACING
        drops = rng.uniform(0.0, roughness * SPACING, n_floor)
        for x, dz in zip(xs, drops, strict=True):
            scene.add_body(particle(), (x, -0.5 * SPACING - dz), density=density, fixed=True)
        floor_level = -0.5 * float(roughness) * SPACING  # mean height of the floor particles' tops
    else:
        scene.add_wall([(-half, -SPACING), (half, -SPACING), (half, 0.0), (-half, 0.0)])
        floor_level = 0.0
    # The point source sits above the middle, `clearance` above the centre of the heap's highest
    # particle (it rises with the heap, never falls), so that every particle meets the apex at the same
    # speed whatever the heap's size (it falls about clearance − d before it touches). A particle
    # leaves it as soon as no body is within 1.05 circumscribed diameters: the stream is as dense as
    # it can be, and the pouring rate is about drop_speed / (1.05·2R).
    clearance = clearance * SPACING
    source = np.array([0.0, floor_level + 0.5 * SPACING + clearance])
    # The scene must not be empty when the simulation starts: the first particle leaves the source.
    first = scene.add_body(
        particle(rng.uniform(0, 2 * math.pi / SIDES)),
        source + [rng.normal(0.0, 0.02 * SPACING), 0.0],
        velocity=(0.0, -drop_speed),
        density=density,
    )
    sim = _make_simulation(scene, dt, engine, integrator, density)
    dropped = 1
    check_every = 25  # steps between looks at the source (~0.1 ms: the stream moves ~d/50)
    look_every = 100  # steps between looks at the heap (its top, its lowest layer)
    clear = 2.0 * CIRCUMRADIUS * 1.05
    steps_per_particle = clear / max(drop_speed, 0.05) / sim.dt
    bar = _Progress(
        progress, int(max_particles * steps_per_particle + max_relax_time / sim.dt), f"{kind} base {base}"
    )
    lowest = 0
    # A source buried by its own heap would wait for ever: stop pouring after this many steps.
    max_drop_steps = int(3 * max_particles * steps_per_particle) + 10_000
    try:
        while dropped < max_particles and sim.state.step < max_drop_steps:
            sim.run(steps=check_every, progress=False)
            bar.update(check_every)
            pos = sim.state.position
            if sim.state.step % look_every == 0:
                # the heap so far: slow particles (not the stream) linked to each other
                heap = heap_cluster(sim, floor_level, max_speed=0.5 * max(drop_speed, 0.1))
                if heap.any():
                    source[1] = max(source[1], float(pos[heap, 1].max()) + clearance)
                    lowest = int(np.sum(_bottom_layer(pos[heap], floor_level)))
                    if lowest >= base:
                        break
            if np.min(np.hypot(*(pos - source).T)) < clear:
                continue
            sim.add_body(
                particle(rng.uniform(0, 2 * math.pi / SIDES)),
                source + [rng.normal(0.0, 0.02 * SPACING), 0.0],
                velocity=(0.0, -drop_speed),
                density=density,
            )
            dropped += 1
            bar.update(0, dropped=dropped, lowest=f"{lowest}/{base}")
        drop_steps, drop_time = sim.state.step, sim.time
        rows = (source[1] - floor_level) / ROW_HEIGHT

        relaxation = relax(
            sim,
            lambda: heap_members(sim),
            rows=rows,
            relax_energy=relax_energy,
            max_relax_time=max_relax_time,
            bar=bar,
        )
    finally:
        bar.close()
    parameters = _parameters(
        kind, base=int(base), mu=mu, gamma_n=gamma_n, seed=int(seed), Y=Y, k_t=k_t, density=density,
        dt=sim.dt, engine=sim.engine_name, integrator=integrator, relax_energy=relax_energy,
        max_relax_time=max_relax_time, drop_speed=drop_speed, clearance=clearance / SPACING,
        roughness=roughness, floor_width=floor_width, max_particles=max_particles, sides=SIDES,
        circumradius_m=CIRCUMRADIUS,
        gravity=GRAVITY,
    )  # fmt: skip
    construction = {
        "dropped": int(dropped),
        "first_particle": int(first),
        "source_height_at_end_m": float(source[1]),
        "clearance_m": clearance,
        "drop_steps": int(drop_steps),
        "drop_time_s": float(drop_time),
        "stopped_because": (
            f"the lowest layer holds {lowest} >= {base} particles"
            if lowest >= base
            else ("max_particles dropped" if dropped >= max_particles else "pouring took too long")
        ),
        "lowest_layer_at_stop": lowest,
        "floor": "rough: fixed 12-gons" if kind == "h2" else "smooth: a wall",
    }
    return Heap(
        kind=kind,
        sim=sim,
        parameters=parameters,
        floor_level=floor_level,
        relaxation=relaxation,
        construction=construction,
        wall_time_s=time.perf_counter() - start,
    )


def h2(
    base: int = 16,
    mu: float = 0.6,
    gamma_n: float = 0.1,
    seed: int = 0,
    *,
    Y: float = 1e7,
    k_t: float = 0.1,
    density: float = 5000.0,
    dt: float | None = None,
    engine: str | None = None,
    integrator: str = "gear6",
    relax_energy: float = 1e-9,
    max_relax_time: float | None = None,
    drop_speed: float = 0.2,
    clearance: float = 8.0,
    roughness: float = 0.1,
    floor_width: float = 3.0,
    max_particles: int | None = None,
    progress: bool | None = False,
) -> Heap:
    """Heap h2 (paper §3.2): particles dropped from a point source onto a slightly rough floor.

    The floor is a row of fixed 12-gons at spacing d, ``floor_width``·base particles wide, each
    lowered by a random height in [0, roughness·d). Particles (random orientation, x jittered by
    0.02 d about the axis) leave a point source above the middle with ``drop_speed`` (m/s) downwards,
    one as soon as the previous one is clear of the source, until the heap's lowest layer holds
    ``base`` particles (paper §3.2: "the number of particles in the lowermost layer was again about
    100"; or until ``max_particles``, default 3·base²/6, are poured); then the heap relaxes. The
    relaxation cap defaults to 0.3 s more than h1's: a poured heap goes on avalanching for a while.
    The point source follows the heap's top, ``clearance``·d above the centre of its highest particle,
    so that particles meet the apex at about sqrt(drop_speed² + 2g(clearance − 1)d) whatever the heap's
    size, and pour at about drop_speed / (1.05·2R) particles per second. The defaults, 0.2 m/s and
    8 d, give impacts at 0.4 m/s, four times sqrt(g d): the paper's "rather large impact velocity"
    (§4), which it holds responsible for the random heaps' smaller angles. Measured (μ = 0.6, two
    seeds): at base 16, 21° and 30° with a fall of half a diameter (0.22 m/s), 24° and 18° with the
    default; at base 31 the gentle fall builds heaps of 30° and 35°. A faster stream (drop_speed
    0.5 m/s and more) scatters a small heap over the floor instead.

    The paper does not say which μ its random heaps used; the default is its largest, 0.6: it is the
    tangential force that "is able to stabilize heaps for polygonal particles ... even on smooth
    surfaces" (§2.2).
    Other parameters as in `h1`.
    """
    return _poured(
        "h2", base, mu, gamma_n, seed, Y=Y, k_t=k_t, density=density, dt=dt, engine=engine,
        integrator=integrator, relax_energy=relax_energy, max_relax_time=max_relax_time,
        drop_speed=drop_speed, clearance=clearance, roughness=roughness, floor_width=floor_width,
        max_particles=max_particles, progress=progress,
    )  # fmt: skip


def h3(
    base: int = 16,
    mu: float = 0.6,
    gamma_n: float = 0.1,
    seed: int = 0,
    *,
    Y: float = 1e7,
    k_t: float = 0.1,
    density: float = 5000.0,
    dt: float | None = None,
    engine: str | None = None,
    integrator: str = "gear6",
    relax_energy: float = 1e-9,
    max_relax_time: float | None = None,
    drop_speed: float = 0.2,
    clearance: float = 8.0,
    floor_width: float = 3.0,
    max_particles: int | None = None,
    progress: bool | None = False,
) -> Heap:
    """Heap h3 (paper §3.2): as `h2`, onto a smooth floor (one wall, ``floor_width``·base particles wide).

    Friction acts on the wall contacts too (Coulomb with the same μ), which is what lets polygons
    form a heap on a smooth surface (paper §2.2).
    """
    return _poured(
        "h3", base, mu, gamma_n, seed, Y=Y, k_t=k_t, density=density, dt=dt, engine=engine,
        integrator=integrator, relax_energy=relax_energy, max_relax_time=max_relax_time,
        drop_speed=drop_speed, clearance=clearance, roughness=0.0, floor_width=floor_width,
        max_particles=max_particles, progress=progress,
    )  # fmt: skip


BUILDERS = {"h1": h1, "h2": h2, "h3": h3}


def build(kind: str, **parameters) -> Heap:
    """Build heap ``kind`` (``"h1"``, ``"h2"`` or ``"h3"``) with the builder's keyword arguments."""
    if kind not in BUILDERS:
        raise InvalidParameterError(f"heap kind must be one of {sorted(BUILDERS)}, got {kind!r}")
    return BUILDERS[kind](**parameters)


def _build_job(job: tuple[str, dict]) -> Heap:
    kind, parameters = job
    return build(kind, **parameters)


def build_many(
    kind: str, seeds, executor: Executor | None = None, max_workers: int = 2, **parameters
) -> list[Heap]:
    """Build one heap per seed, in parallel through a `concurrent.futures` executor.

    Parameters
    ----------
    kind : ``"h1"``, ``"h2"`` or ``"h3"``.
    seeds : iterable of int.
    executor : Executor, optional
        Any executor (a ThreadPoolExecutor, a serial one in tests, …). Default: a
        `process_pool` of ``max_workers`` processes (2: the machine's cores), closed afterwards.
    parameters : passed to the builder (``progress`` is switched off).

    Returns the heaps in the order of ``seeds``.
    """
    jobs = [(kind, {**parameters, "seed": int(s), "progress": False}) for s in seeds]
    if executor is not None:
        return list(executor.map(_build_job, jobs))
    with process_pool(max_workers) as pool:
        return list(pool.map(_build_job, jobs))


def process_pool(max_workers: int) -> ProcessPoolExecutor:
    """A process pool whose workers start from a fresh interpreter (the "forkserver" start method).

    A worker forked from a process that has run the compiled engine's parallel kernels would be killed
    by GNU OpenMP ("fork() called from a process already using GNU OpenMP"); a fresh one loads the
    compiled kernels from numba's disk cache in well under a second.
    """
    import multiprocessing

    return ProcessPoolExecutor(max_workers=max_workers, mp_context=multiprocessing.get_context("forkserver"))
