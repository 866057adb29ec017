"""The heap particle, the lattice constants and `HeapParams`, every input of a heap build (paper §3).

The particles are the paper's: regular 12-gons of 1 mm circumscribed diameter, ρ = 5000 kg/m³,
Y = 1e7 N/m, γ_n = 0.1, k_t = 0.1, g = 9.81 m/s² (§2, §3).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dempoly.checks import is_finite_number, is_number, is_whole_number
from dempoly.contact import ContactParams
from dempoly.engines import ENGINES, fastest_engine
from dempoly.errors import InvalidParameterError
from dempoly.geometry import regular_polygon
from dempoly.heaps import grains as grain_sets
from dempoly.integrators import INTEGRATOR_NAMES
from dempoly.scene import Scene, collision_time, stable_dt

__all__ = [
    "HeapParams",
    "KINDS",
    "RELAXERS",
    "SIDES",
    "CIRCUMRADIUS",
    "HEAP_SKIN",
    "SOURCE_CLEARANCE",
    "FACE_ANGLE",
    "SPACING",
    "ROW_HEIGHT",
    "GRAVITY",
    "LATTICE_GAP",
    "particle",
    "heap_dt",
    "default_engine",
    "PROTOCOLS",
    "base_mounts",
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

# The heaps' time step, from base-stress error against cost at base 30 (benchmarks/heap_dt.py, results in
# benchmarks/results/heap-dt-xeon-2core.md): at t_c/20 h1's base stresses are within 0.05 % of the peak of
# those at t_c/100 (the criterion: 1 %); a poured heap differs from step to step as much as from seed to
# seed whatever the step (pouring is chaotic), and its seed statistics do not move beyond their sampling
# error; t_c/10 blows up. t_c/20 costs 2.5 times less than `suggest_dt`'s t_c/50.
HEAP_DT_FRACTION = 1.0 / 20.0
PAPER_GAMMA_N = 0.1  # the damping at which HEAP_DT_FRACTION was chosen
# The heaps' Verlet skin (m): one circumradius R instead of `NeighbourList`'s 10 % of it. The stream of
# falling particles (0.4 m/s at the top) used up the default skin every ~10 steps: a profile of h3 at
# base 100 spent 12 % of its time in the rebuilds, and more in the short compiled runs between them
# (benchmarks/heap_skin.py measures what the larger skin saves). With it two particles are candidates
# within 2R + R = 1.5 mm, short of the lattice's second shell (√3·d ≈ 1.67 mm), so the candidate list
# hardly grows. The result does not change by a bit: the contacts are the overlapping candidates in
# (i, j) order, and a candidate that does not overlap adds nothing and keeps no tangential spring
# (tests/test_heaps.py).
HEAP_SKIN = CIRCUMRADIUS
# h2/h3: the point source drops the next particle once no body is within this distance (m) of it,
# 1.05 circumscribed diameters: the stream is as dense as it can be without overlaps.
SOURCE_CLEARANCE = 2.0 * CIRCUMRADIUS * 1.05
KINDS = ("h1", "h2", "h3")
# How a heap is built (docs/design.md §7): h1 on the lattice; h2/h3 from a point source above the middle
# or by rain, sources spread over the base (`dempoly.heaps.sources`).
PROTOCOLS = {"h1": ("lattice",), "h2": ("point", "rain"), "h3": ("point", "rain")}
RELAXERS = ("dynamic", "fire")
# Relaxation time (s) a poured heap (h2, h3) gets beyond h1's cap: its avalanches go on after the last drop
# (`HeapParams.relax_time_cap` says why 0.5 s).
POURED_RELAX_EXTRA_S = 0.5
INTEGRATORS = INTEGRATOR_NAMES
# The paper's Fig. 3 shows h1 at μ = 0; the random heaps need friction to come to rest, and the paper
# does not say which μ it used: the default is its largest, 0.6 ("the tangential force ... is able to
# stabilize heaps for polygonal particles ... even on smooth surfaces", §2.2).
DEFAULT_MU = {"h1": 0.0, "h2": 0.6, "h3": 0.6}
DEFAULT_ROUGHNESS = {"h1": 0.0, "h2": 0.1, "h3": 0.0}


def default_engine() -> str:
    """The fastest engine available here (`dempoly.engines.fastest_engine`: compiled, else numpy)."""
    return fastest_engine()


def particle(angle: float = FACE_ANGLE) -> NDArray:
    """Vertices (12, 2) in m of the heap particle: a regular 12-gon of circumradius 0.5 mm."""
    return regular_polygon(SIDES, CIRCUMRADIUS, angle)


def heap_dt(
    params: ContactParams,
    density: float = 5000.0,
    fraction: float = HEAP_DT_FRACTION,
    grains: str = "12-gon",
    disorder: float = 0.0,
) -> float:
    """Time step (s) for a heap of these grains: ``fraction`` of the collision time of the stiffest,
    lightest pair the grain set can form (`dempoly.collision_time` over `grains.extremes`; for the
    12-gon, two free 12-gons meeting face to face).

    A poured heap starts with one particle, whose only partner is the floor (reduced mass m, not m/2):
    its own scene would give a collision time √2 too long for the heap it becomes.
    """
    scene = Scene(params=params)
    shapes = grain_sets.extremes(grains, CIRCUMRADIUS, SIDES, disorder)
    for k, shape in enumerate(shapes):
        scene.add_body(shape, (0.0, 2.0 * k * SPACING), density=density)
    # The study chose `fraction` at the paper's γ_n = 0.1 (0.37 of Gear6's damped stability limit there);
    # heavier damping lowers that limit (`dempoly.stable_dt`; at γ_n = 1 it is 0.019 t_c, below t_c/20):
    # the step keeps the same share of it, and is never longer than fraction·t_c (issue 11).
    paper = Scene(params=dataclasses.replace(params, gamma_n=PAPER_GAMMA_N))
    for body in scene.bodies:
        paper.bodies.append(body)
    return fraction * collision_time(scene) * min(1.0, stable_dt(scene) / stable_dt(paper))


def base_mounts(params: HeapParams, mass: float) -> dict[str, float]:
    """The springs of a spring-mounted base (``base_springs``) for a body of ``mass`` (kg).

    Vertical: K = ``base_springs`` N/m, critically damped for one body, c = 2√(K m) N·s/m (a body
    alone on it comes to rest in ~1/√(K/m) without ringing; under the heap's weight it rests
    W/(N K) lower on average, N the row's bodies). Horizontal: the paper lets the row move vertically
    only; a spring as stiff as a face contact of two 12-gons, k = Y s/l (s the face, l = 4 apothems:
    the characteristic length against a wall, docs/design.md §4), with the contact law's damping
    γ_n √(Y m) (paper §2.1), holds each body in place as firmly as a wall would push it.
    """
    k_y = params.base_springs
    face = 2.0 * CIRCUMRADIUS * math.sin(math.pi / SIDES)
    k_x = params.Y * face / (4.0 * 0.5 * SPACING)
    return {
        "k_y": k_y,
        "c_y": 2.0 * math.sqrt(k_y * mass),
        "k_x": k_x,
        "c_x": params.gamma_n * math.sqrt(params.Y * mass),
    }


@dataclass(frozen=True)
class HeapParams:
    """Every input of a heap build (paper §3); validated when created, a bad field named in the error.

    A heap is a pure function of its `HeapParams`: the same parameters give the same heap, bit for bit,
    whichever engine, process or machine builds it. ``summary.json`` records them as
    ``parameters`` (`to_dict`), and ``HeapParams.from_dict(summary["parameters"])`` builds the heap
    again.

    Parameters
    ----------
    kind : {"h1", "h2", "h3"}
        h1: hexagonal lattice, lowest row fixed (§3.1); h2: poured from a point source onto a slightly
        rough floor; h3: onto a smooth floor (§3.2).
    base : int
        Particles in the lowest layer (paper: 100; h1: the fixed row; h2/h3: pouring stops when the
        heap's lowest layer holds this many).
    mu : float or None
        Coulomb friction coefficient (paper: 0, 0.3, 0.6). None: 0 for h1 (the paper's Fig. 3), 0.6
        for h2 and h3 (random heaps need friction to come to rest).
    gamma_n : float
        Normal damping constant (paper: 0.1).
    seed, stream : int, int or None
        The random numbers of h2/h3 (and h1's ``jitter``): ``numpy.random.default_rng(seed)`` when
        ``stream`` is None, else the ``stream``-th child of ``numpy.random.SeedSequence(seed)`` (what
        an ensemble of ``N`` heaps uses: streams 0 … N−1 of one seed).
    Y, k_t, density : float
        Young modulus (N/m), tangential stiffness ratio, density (kg/m³).
    dt : float or None
        Time step in s; None: ``dt_fraction`` of the collision time of two particles (`heap_dt`).
    dt_fraction : float
        See ``dt``; default `HEAP_DT_FRACTION`, 1/20, from the heaps' error against cost (t_c/50 is
        `dempoly.suggest_dt`'s).
    engine : str or None
        None: the fastest available. The engines agree bit for bit, so it is not a physical input.
    integrator : {"gear6", "gear6-3/20", "verlet"}
    relaxer : {"dynamic", "fire"}
        "dynamic" (the paper's protocol): the equations of motion with their damping until the
        kinetic energy has gone; "fire": FIRE (Bitzek et al. 2006), which reaches the same static state
        at μ = 0 sooner; at μ > 0 the static state depends on the path, and FIRE's path is not the
        paper's (a departure from §4; `dempoly.heaps.relaxation`).
    relax_energy : float
        Relaxation ends when the mean translational plus rotational kinetic energy per particle over a
        window is below ``relax_energy``·m·g·d (m the particle mass, d the lattice spacing); 0 relaxes
        for the whole cap.
    max_relax_time : float or None
        Cap on the simulated relaxation time in s; None: 0.02 s + 1e-4 s·base² for h1, 0.5 s more for
        h2/h3 (`relax_time_cap`).
    jitter : float
        h1: each movable particle is displaced by a random vector with components uniform in
        ±jitter·d (0: none, the seed is unused).
    drop_speed, clearance, roughness, floor_width, max_particles
        h2/h3 pouring (`dempoly.heaps.pouring`): speed (m/s) at the source, the source's height above
        the heap's top (lattice spacings), the floor's roughness (spacings; None: 0.1 for h2, 0 for
        h3), the floor's width (multiples of base·d), and a cap on the particles poured (None:
        3·base²/6, `particle_cap`; rain: base²/6, the lattice heap's count).
    grains : {"12-gon", "12-gon-disperse", "irregular"}
        The grain set (`dempoly.heaps.grains`), drawn from the build's generator; h1: "12-gon".
    disorder : float
        h1: Luding's disorder r, each 12-gon scaled by 1 + ξ, ξ uniform in [−r/2, r/2] (0: none).
    protocol : {"lattice", "point", "rain"} or None
        How the heap is built: h1 "lattice"; h2/h3 "point" (a point source above the middle, the
        default) or "rain" (sources spread uniformly over the base width, `dempoly.heaps.sources`).
    impact_speed : float or None
        m/s at which a grain from the source meets the heap, √(v₀² + 2g·h) with v₀ = ``drop_speed``
        and h the free fall to first contact: it fixes the source's height (`source_clearance`);
        None: ``clearance`` fixes it (`nominal_impact_speed`).
    skin : float or None
        The Verlet skin of the neighbour list in m (default `HEAP_SKIN`, one circumradius; None:
        `NeighbourList`'s 10 % of it). It changes no bit of the heap, only how often the list is rebuilt.
    base_springs : float or None
        h1: the paper's variant "mounting the lowermost layer on springs ... and permitting vertical
        motion" (§3.1): the lowest row is not fixed but each body held on a vertical spring of this
        stiffness K (N/m, per the thickness of docs/design.md §1) to its lattice position, critically
        damped for one body (c = 2√(K m)), with horizontal springs as stiff as a face contact and its
        damping (`base_mounts`); the row's angles stay locked. h2: the rough floor's grains likewise.
        None (default): the row (the floor) is fixed; h3's floor is a wall and takes None.
    """

    kind: str = "h1"
    base: int = 16
    mu: float | None = None
    gamma_n: float = 0.1
    seed: int = 0
    stream: int | None = None
    Y: float = 1e7
    k_t: float = 0.1
    density: float = 5000.0
    dt: float | None = None
    dt_fraction: float = HEAP_DT_FRACTION
    engine: str | None = None
    integrator: str = "gear6"
    relaxer: str = "dynamic"
    relax_energy: float = 1e-9
    max_relax_time: float | None = None
    jitter: float = 0.0
    drop_speed: float = 0.2
    clearance: float = 8.0
    roughness: float | None = None
    floor_width: float = 3.0
    max_particles: int | None = None
    grains: str = "12-gon"
    disorder: float = 0.0
    protocol: str | None = None
    impact_speed: float | None = None
    skin: float | None = HEAP_SKIN
    base_springs: float | None = None

    def __post_init__(self) -> None:
        def need(name: str, ok: bool, what: str) -> None:
            if not ok:
                raise InvalidParameterError(f"HeapParams.{name} = {getattr(self, name)!r}: {what}")

        need("kind", self.kind in KINDS, f"must be one of {KINDS}")
        if self.mu is None:
            object.__setattr__(self, "mu", DEFAULT_MU[self.kind])
        if self.roughness is None:
            object.__setattr__(self, "roughness", DEFAULT_ROUGHNESS[self.kind])
        for name in ("base", "seed"):
            need(name, is_whole_number(getattr(self, name), integral_floats=True), "must be a whole number")
            object.__setattr__(self, name, int(getattr(self, name)))
        need("base", self.base >= 4, "a heap needs at least 4 particles in its lowest layer (paper: 100)")
        need("base", self.base <= 10_000, "at most 10000 (about 1.7e7 particles); the paper uses 100")
        need("seed", self.seed >= 0, "must be >= 0 (numpy.random.SeedSequence takes no negative seed)")
        if self.stream is not None:
            whole = is_whole_number(self.stream, integral_floats=True)
            need("stream", whole and self.stream >= 0, "must be a whole number >= 0 or None")
            object.__setattr__(self, "stream", int(self.stream))
        names = ("mu", "gamma_n", "Y", "k_t", "density", "dt_fraction", "relax_energy", "jitter")
        for name in names + ("drop_speed", "clearance", "roughness", "floor_width"):
            value = getattr(self, name)
            need(name, is_finite_number(value), "must be a finite number")
            object.__setattr__(self, name, float(value))
        ContactParams(Y=self.Y, gamma_n=self.gamma_n, mu=self.mu, k_t=self.k_t)  # its own named checks
        need("density", self.density > 0, "must be > 0 kg/m³ (paper: 5000)")
        need("dt_fraction", 0 < self.dt_fraction <= 1 / 6, "must be in (0, 1/6] of the collision time")
        if self.dt is not None:
            need("dt", is_finite_number(self.dt) and self.dt > 0, "must be > 0 s or None")
            object.__setattr__(self, "dt", float(self.dt))
        need(
            "engine",
            self.engine is None or self.engine in ENGINES,
            f"must be None or one of {sorted(ENGINES)}",
        )
        need("integrator", self.integrator in INTEGRATORS, f"must be one of {INTEGRATORS}")
        need("relaxer", self.relaxer in RELAXERS, f"must be one of {RELAXERS}")
        need(
            "relax_energy",
            self.relax_energy >= 0,
            "must be >= 0 (a fraction of m·g·d; default 1e-9; 0: to the cap)",
        )
        if self.max_relax_time is not None:
            value = self.max_relax_time
            need("max_relax_time", is_finite_number(value) and value > 0,
                 "must be > 0 s or None (the default cap)")  # fmt: skip
            object.__setattr__(self, "max_relax_time", float(value))
        need("jitter", 0 <= self.jitter < 0.1, "must be in [0, 0.1) lattice spacings")
        need("drop_speed", self.drop_speed >= 0, "must be >= 0 m/s")
        need("clearance", self.clearance >= 1.1, "must be >= 1.1 lattice spacings (the source above the top)")
        need("roughness", 0 <= self.roughness < 0.5, "must be in [0, 0.5) lattice spacings")
        need("roughness", self.kind != "h3" or self.roughness == 0, "h3's floor is smooth: must be 0")
        need("floor_width", self.floor_width >= 1, "must be >= 1 (multiples of base·d)")
        if self.skin is not None:
            need(
                "skin",
                is_finite_number(self.skin) and self.skin >= 0,
                "must be >= 0 m or None",
            )
        if self.max_particles is not None:
            whole = is_whole_number(self.max_particles, integral_floats=True)
            need("max_particles", whole and self.max_particles >= 1, "must be a whole number >= 1 or None")
            object.__setattr__(self, "max_particles", int(self.max_particles))
        need("grains", self.grains in grain_sets.GRAIN_SETS, f"must be one of {grain_sets.GRAIN_SETS}")
        need("grains", self.kind != "h1" or self.grains == "12-gon",
             "h1's lattice is of 12-gons: must be '12-gon' (disorder sizes them)")  # fmt: skip
        need("disorder", is_number(self.disorder) and 0 <= self.disorder <= 0.1,
             "must be in [0, 0.1] (Luding 1997: 2/3000 … 1/30)")  # fmt: skip
        object.__setattr__(self, "disorder", float(self.disorder))
        need("disorder", self.kind == "h1" or self.disorder == 0, "is h1's (the lattice's): must be 0")
        if self.protocol is None:
            object.__setattr__(self, "protocol", PROTOCOLS[self.kind][0])
        need(
            "protocol",
            self.protocol in PROTOCOLS[self.kind],
            f"{self.kind}: must be one of {PROTOCOLS[self.kind]}",
        )
        if self.base_springs is not None:
            k = self.base_springs
            need("base_springs", is_finite_number(k) and k > 0, "must be > 0 N/m or None")
            object.__setattr__(self, "base_springs", float(k))
            need("base_springs", self.kind != "h3", "h3's floor is a wall, not grains: must be None")
        if self.impact_speed is not None:
            v = self.impact_speed
            falls = is_finite_number(v) and v > self.drop_speed
            need("impact_speed", falls, f"must be > drop_speed = {self.drop_speed} m/s or None")
            object.__setattr__(self, "impact_speed", float(v))
            need("impact_speed", self.kind != "h1", "is the pour's (h2, h3): must be None for h1")
            need("impact_speed", self.source_clearance() >= 1.1,
                 "too slow: the source would sit less than 1.1 spacings above the heap")  # fmt: skip

    # -- what the builders derive -----------------------------------------------------------------
    @property
    def contact(self) -> ContactParams:
        """The contact law's parameters."""
        return ContactParams(Y=self.Y, gamma_n=self.gamma_n, mu=self.mu, k_t=self.k_t)

    def time_step(self) -> float:
        """dt in s: ``dt``, or ``dt_fraction`` of the grain set's shortest collision time (`heap_dt`)."""
        if self.dt is not None:
            return self.dt
        return heap_dt(self.contact, self.density, self.dt_fraction, self.grains, self.disorder)

    def source_clearance(self) -> float:
        """Height of the source above the centre of the heap's highest grain, in lattice spacings d.

        ``clearance``, or from ``impact_speed``: a grain leaving the source at v₀ = ``drop_speed`` falls
        h = (clearance − 1)·d before it touches the grain below (centres one spacing apart), and meets
        it at √(v₀² + 2g·h); so clearance = 1 + (v² − v₀²)/(2 g d).
        """
        if self.impact_speed is None:
            return self.clearance
        return 1.0 + (self.impact_speed**2 - self.drop_speed**2) / (2.0 * GRAVITY * SPACING)

    def nominal_impact_speed(self) -> float | None:
        """m/s at which a grain meets the heap, √(v₀² + 2g(clearance − 1)d) (h1: None, nothing falls)."""
        if self.kind == "h1":
            return None
        fall = (self.source_clearance() - 1.0) * SPACING
        return math.sqrt(self.drop_speed**2 + 2.0 * GRAVITY * fall)

    @property
    def protocol_key(self) -> dict:
        """What makes two heaps of one kind comparable: grains, disorder, protocol, impact speed."""
        speed = self.nominal_impact_speed()
        return {
            "kind": self.kind,
            "grains": self.grains,
            "disorder": self.disorder,
            "protocol": self.protocol,
            "impact_speed_m_s": None if speed is None else round(speed, 6),
            "base_springs_N_m": self.base_springs,
        }

    def relax_time_cap(self) -> float:
        """Cap on the relaxation time in s: ``max_relax_time``, else 0.02 s + 1e-4 s·base² (h1) and
        `POURED_RELAX_EXTRA_S` more for h2, h3 (the avalanches and rolling that follow the last drop).

        A cap ends a relaxation that has not met its criterion; a heap that meets it stops there, so a
        longer cap changes no relaxed heap. At 0.3 s more, h3 at base 12 (stream 0 of seed 0, what
        ``dempoly paper --base 12 --seeds 2`` builds) was cut at 0.334 s with 90 times the criterion's
        energy left, and met the criterion at 0.361 s when let run (issue 20): 0.5 s leaves it room.

        The viscous normal damping takes the energy out of a vibration of frequency ω at a rate
        ~(c/m)(ω/ω₀)²; the slowest mode of a heap of n rows has ω ≈ ω₀π/(2n), so its decay time grows
        as n² ∝ base²: about 0.13 s per e-fold of its energy at base 100 (34 rows, c/m = γ_n·sqrt(Y/2m)
        ≈ 3.7e3/s), and a heap at rest needs several.
        """
        if self.max_relax_time is not None:
            return self.max_relax_time
        return 0.02 + 1e-4 * self.base**2 + (0.0 if self.kind == "h1" else POURED_RELAX_EXTRA_S)

    def pour_interval(self) -> float:
        """Upper bound on the simulated time (s) between two drops while the source is free.

        A particle leaves the source once no body is within `SOURCE_CLEARANCE` of it, so the previous
        one must have moved that far: at its drop speed (speeds below 0.05 m/s counted as 0.05) this
        takes SOURCE_CLEARANCE / speed, and gravity makes it sooner (tests/test_heaps.py measures it).
        """
        return SOURCE_CLEARANCE / max(self.drop_speed, 0.05)

    def particle_cap(self) -> int:
        """Most particles h2/h3 pour: ``max_particles``, else 3·base²/6 (a heap at h1's 30° holds
        base²/6, flatter heaps fewer, and particles that roll away are poured too)."""
        if self.max_particles is not None:
            return self.max_particles
        return math.ceil(self.base**2 / 6 * (1 if self.protocol == "rain" else 3))

    def rng(self) -> np.random.Generator:
        """The build's random generator (see ``seed``, ``stream``)."""
        if self.stream is None:
            return np.random.default_rng(self.seed)
        return np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(self.stream,)))

    @property
    def label(self) -> str:
        """A short name: ``h2-base100-mu0.6-seed0`` (``-stream3`` for an ensemble member, ``-fire`` when
        relaxed by FIRE; the grains, ``-r<disorder>``, ``-rain`` and ``-v<impact speed>`` when not
        the defaults, and ``-springs<K>`` on a spring-mounted base, so that heaps of two protocols never
        share a folder)."""
        name = f"{self.kind}-base{self.base}-mu{self.mu:g}-seed{self.seed}"
        name = name if self.stream is None else f"{name}-stream{self.stream}"
        name = name if self.relaxer == "dynamic" else f"{name}-{self.relaxer}"
        if self.grains != "12-gon":
            name += f"-{self.grains}"
        if self.disorder:
            name += f"-r{self.disorder:.4g}"
        if self.protocol == "rain":
            name += "-rain"
        if self.impact_speed is not None:
            name += f"-v{self.impact_speed:g}"
        if self.base_springs is not None:
            name += f"-springs{self.base_springs:g}"
        return name

    # -- conversions ------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """The fields as a plain dict (what ``summary.json`` records as ``parameters``)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> HeapParams:
        """Parameters from `to_dict` (or summary.json's ``parameters``); an unknown key is named."""
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise InvalidParameterError(
                f"HeapParams has no field(s) {unknown}; the fields are {sorted(known)}"
            )
        return cls(**data)

    def replace(self, **changes) -> HeapParams:
        """A copy with ``changes`` (validated; an unknown field is named)."""
        return self.from_dict({**self.to_dict(), **changes})
