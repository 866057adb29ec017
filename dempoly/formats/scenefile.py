"""Scene files: a scene, its run and its outputs described in TOML, checked before anything runs.

``dempoly run scene.toml`` reads a file like this (every key but ``run.duration`` has a default; units
are SI, angles in degrees where the key says ``_deg``; `examples/` has complete ones)::

    version = 1                      # of this format (SCENE_FILE_VERSION)
    name = "rotating drum"

    [scene]
    gravity = [0.0, -9.81]           # m/s²
    tilt_deg = 0.0                   # gravity turned counter-clockwise: the floor becomes an incline
    thickness = 1.0                  # m (docs/design.md §1)

    [contact]                        # dempoly.ContactParams: Y, gamma_n, mu, k_t, length, tensile
    mu = 0.5

    [run]
    duration = 0.4                   # s
    dt = "suggest"                   # s, or "suggest": dempoly.suggest_dt (dt_fraction × the stiffest
                                     # collision time, within the damped stability limit)
    dt_fraction = 0.02
    dt_check = "warn"                # a given dt: warn above the safe step, refuse above the stability
                                     # limit; "raise": refuse above the safe step; "ignore": run anyway
    integrator = "gear6"             # gear6 | gear6-3/20 | verlet
    engine = "auto"                  # auto | reference | numpy | compiled
    seed = 1                         # random packings and pours
    skin = 2e-4                      # neighbour-list skin (m; default 10 % of the mean bounding radius)

    [[walls]]                        # shape: polygon (vertices) | box (center, size, angle_deg)
    shape = "ring"                   #        | ring (center, radius, thickness, segments)
    center = [0.0, 0.0]
    radius = 6e-3
    omega = 3.0                      # rad/s about pivot (a ring's centre; else the wall's centroid)
    velocity = [0.0, 0.0]            # m/s

    [[bodies]]                       # placement: single (position) | lattice | random | pour
    placement = "random"
    sides = 12                       # a regular polygon of circumradius `radius` (m) ...
    radius = 0.5e-3                  # ... or vertices = [[x, y], ...] about any origin
    count = 40
    region = [-5.5e-3, -5.5e-3, 5.5e-3, 0.0]   # x0, y0, x1, y1 (m)
    inside = {center = [0.0, 0.0], radius = 5.4e-3}

    [output]
    frames = 40                      # snapshots over the run: VTK frames, film frames, measure series
    vtk = true                       # a .pvd series in <out>/vtk
    film = "drum.mp4"                # or .gif, or "" for none
    film_field = "speed"             # speed | pressure | omega | none
    figures = true                   # final.png (packing, force network, pressure) and measures.png

    [measures]                       # dempoly.measures, recorded at every frame and at the end
    bed_angle = {center = [0.0, 0.0]}

`load_scene_file` parses and checks the whole file (unknown keys, types, ranges, shapes — a
`SceneFileError` names the file and the key, e.g. ``bodies[1].sides``, and says what is allowed),
estimates the size of the scene before it allocates anything (`dempoly.run_cost.run_cost`: a lattice of
10¹⁰ bodies is refused, not attempted), builds the `Scene` (polygons are checked by `dempoly.geometry`),
and returns a `SceneSpec`; `dempoly.preflight.check` evaluates it once (initial overlaps, pour sources
in walls, the time step against the damped stability limit, the run's cost);
`dempoly.jobs.scene_run.run_scene` runs it and writes ``summary.json``, ``state.npz``, ``frames.npz``, the
figures, the film and the VTK series to the output folder. Overrides (``--set run.duration=0.05``) change
the parsed file before it is checked. This module is the format: it parses and builds, and never runs,
draws or writes.
"""

from __future__ import annotations

import copy
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from dempoly import checks, run_cost
from dempoly.contact import ContactParams
from dempoly.errors import DempolyError, InvalidParameterError
from dempoly.geometry import bounding_radius, regular_polygon, to_body_frame
from dempoly.integrators import INTEGRATOR_NAMES
from dempoly.measures import MEASURES
from dempoly.neighbours import point_polygons_distance
from dempoly.scene import Scene, suggest_dt
from dempoly.state import pad_polygons

__all__ = [
    "SCENE_FILE_VERSION",
    "SceneFileError",
    "SceneSpec",
    "load_scene_file",
    "parse_override",
    "run_steps",
]

SCENE_FILE_VERSION = 1
INTEGRATORS = INTEGRATOR_NAMES
ENGINES = ("auto", "reference", "numpy", "compiled")
DT_CHECKS = ("warn", "raise", "ignore")  # run.dt_check: `Simulation`'s dt_check
WALL_SHAPES = ("polygon", "box", "ring")
PLACEMENTS = ("single", "lattice", "random", "pour")
FILM_FIELDS = ("speed", "pressure", "omega", "none")
# Random packings: failed attempts in a row before giving up (the region is too full).
RANDOM_MISSES = 5000
# A regular polygon of more sides, or a ring of more segments, than this is a circle to any contact (and
# its arrays would grow without bound: sides = 1e9 allocates 16 GB, a ring of 1e6 segments builds for
# minutes and then costs seconds a step).
MAX_SIDES = 1024


class SceneFileError(InvalidParameterError):
    """A scene file is not valid: the message names the file, the key and what is allowed."""


class _Table:
    """One TOML table being checked: typed getters that name the key, and a check for unknown keys."""

    def __init__(self, data, where: str, file: str) -> None:
        self.file, self.where = file, where
        if not isinstance(data, dict):
            self.fail(where, f"must be a table, got {type(data).__name__} {data!r}")
        self.data, self.used = data, set()

    def key(self, name: str) -> str:
        return f"{self.where}.{name}" if self.where else name

    def fail(self, key: str, what: str):
        raise SceneFileError(f"{self.file}: {key}: {what}")

    def has(self, name: str) -> bool:
        return name in self.data

    def get(self, name: str, default=None, required: bool = False):
        self.used.add(name)
        if name not in self.data:
            if required:
                self.fail(self.key(name), "is required")
            return default
        return self.data[name]

    def number(self, name, default=None, *, required=False, positive=False, minimum=None) -> float:
        v = self.get(name, default, required)
        if v is None:
            return None
        if not checks.is_finite_number(v):
            self.fail(self.key(name), f"must be a finite number, got {v!r}")
        if positive and not v > 0:
            self.fail(self.key(name), f"must be > 0, got {v!r}")
        if minimum is not None and v < minimum:
            self.fail(self.key(name), f"must be >= {minimum}, got {v!r}")
        return float(v)

    def integer(self, name, default=None, *, required=False, minimum=None, maximum=None) -> int:
        v = self.get(name, default, required)
        if not checks.is_whole_number(v):
            self.fail(self.key(name), f"must be a whole number, got {v!r}")
        if minimum is not None and v < minimum:
            self.fail(self.key(name), f"must be a whole number >= {minimum}, got {v!r}")
        if maximum is not None and v > maximum:
            self.fail(self.key(name), f"must be a whole number <= {maximum}, got {v!r}")
        return v

    def choice(self, name, choices, default=None, *, required=False) -> str:
        v = self.get(name, default, required)
        if v not in choices:
            self.fail(self.key(name), f"must be one of {list(choices)}, got {v!r}")
        return v

    def boolean(self, name, default=None) -> bool:
        v = self.get(name, default)
        if not isinstance(v, bool):
            self.fail(self.key(name), f"must be true or false, got {v!r}")
        return v

    def string(self, name, default="") -> str:
        v = self.get(name, default)
        if not isinstance(v, str):
            self.fail(self.key(name), f"must be a string, got {v!r}")
        return v

    def vector(self, name, default=None, *, size=2, required=False) -> NDArray | None:
        v = self.get(name, default, required)
        if v is None:
            return None
        ok = isinstance(v, list | tuple) and len(v) == size
        ok = ok and all(checks.is_finite_number(x) for x in v)
        if not ok:
            self.fail(self.key(name), f"must be a list of {size} finite numbers, got {v!r}")
        return np.array(v, dtype=float)

    def points(self, name, *, required=False) -> NDArray | None:
        v = self.get(name, None, required)
        if v is None:
            return None
        if not isinstance(v, list) or len(v) < 3:
            self.fail(self.key(name), f"must be a list of at least 3 [x, y] points (m), got {v!r}")
        for k, p in enumerate(v):
            ok = isinstance(p, list) and len(p) == 2
            ok = ok and all(checks.is_finite_number(x) for x in p)
            if not ok:
                self.fail(f"{self.key(name)}[{k}]", f"must be [x, y], two finite numbers (m), got {p!r}")
        return np.array(v, dtype=float)

    def table(self, name, required=False) -> _Table | None:
        v = self.get(name, None, required)
        return None if v is None else _Table(v, self.key(name), self.file)

    def done(self) -> None:
        """Unknown keys are errors (a misspelt key would otherwise be ignored silently)."""
        extra = sorted(set(self.data) - self.used)
        if extra:
            self.fail(
                self.key(extra[0]), f"is not a known key here; the keys allowed are {sorted(self.used)}"
            )


@dataclass
class Pour:
    """Bodies added during the run from a source (m) every ``interval`` s, while the source is free."""

    vertices: NDArray
    count: int
    source: NDArray
    interval: float
    velocity: NDArray
    spread: float
    density: float
    added: int = 0
    where: str = ""  # the file's table it comes from (``bodies[2]``), for messages


@dataclass
class SceneSpec:
    """A checked scene file: the scene, the run settings, pours, outputs and measures.

    Attributes
    ----------
    scene : Scene
        Bodies placed at t = 0 and the walls.
    name, source : the scene's name and the file it came from.
    duration : s; ``dt`` in s (resolved from ``"suggest"``); ``integrator``, ``engine``, ``seed``.
    pours : bodies to add during the run.
    output : dict of the [output] settings (the frame count, vtk, film, film_field, figures, dir).
    measures : {name: parameters} from [measures].
    raw : the parsed file after overrides (written into summary.json).
    body_tables, wall_tables : for each body and wall of ``scene``, the file's table it comes from
        (``bodies[0]``, ``walls[2]``): what a message names.
    dt_given : whether the file gave ``run.dt`` as a number (else it is `suggest_dt`'s).
    dt_check : ``run.dt_check``: what the pre-flight does with a given dt above the safe step or the
        stability limit (``"warn"``, ``"raise"`` or ``"ignore"``, as `Simulation`'s ``dt_check``).
    cost : the run's estimate, set by `dempoly.preflight.check` (None until it ran).
    """

    scene: Scene
    name: str
    source: str
    duration: float
    dt: float
    integrator: str
    engine: str
    seed: int
    pours: list[Pour]
    output: dict
    measures: dict
    raw: dict = field(default_factory=dict)
    body_tables: list[str] = field(default_factory=list)
    wall_tables: list[str] = field(default_factory=list)
    dt_given: bool = False
    dt_check: str = "warn"
    cost: run_cost.RunCost | None = None


def parse_override(text: str) -> tuple[list, object]:
    """``"run.duration=0.05"`` → (["run", "duration"], 0.05); list indices as numbers (``bodies.0.count``).

    The value is read as a TOML value (numbers, true/false, [lists], "strings"); a bare word is a string.
    """
    if "=" not in text:
        raise SceneFileError(f"--set {text!r}: use KEY=VALUE, e.g. run.duration=0.05")
    key, value = text.split("=", 1)
    try:
        parsed = tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        parsed = value
    path = [int(p) if p.isdigit() else p for p in key.strip().split(".")]
    return path, parsed


def _apply(raw: dict, path: list, value, file: str) -> None:
    node = raw
    for depth, part in enumerate(path[:-1]):
        try:
            node = node[part]
        except (KeyError, IndexError, TypeError):
            where = ".".join(str(p) for p in path[: depth + 1])
            raise SceneFileError(
                f"{file}: override {'.'.join(map(str, path))}: {where} is not in the file"
            ) from None
    last = path[-1]
    if isinstance(node, list) and not (isinstance(last, int) and last < len(node)):
        raise SceneFileError(f"{file}: override {'.'.join(map(str, path))}: no list item {last}")
    node[last] = value


def load_scene_file(
    path: str | Path, overrides: list[str] | None = None, *, yes: bool = False, announce=None
) -> SceneSpec:
    """Parse, check and build the scene file at ``path`` (see the module docstring).

    Parameters
    ----------
    overrides : ``KEY=VALUE`` texts (`parse_override`), applied before the file is checked.
    yes : build a scene estimated to take longer than `dempoly.run_cost.REFUSE_SECONDS` (``--yes``).
    announce : called with the estimate of a large scene before it is built (default: say nothing).

    Raises
    ------
    SceneFileError
        For a file that cannot be read (missing, a folder, not UTF-8), TOML syntax errors and every key
        with a wrong name, type or value, naming it; for a scene too large to build (before allocating).
    """
    path = Path(path)
    file = str(path)
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SceneFileError(f"{file}: no such scene file") from None
    except IsADirectoryError:
        raise SceneFileError(f"{file}: is a folder, not a scene file (give the .toml file in it)") from None
    except UnicodeDecodeError as error:
        raise SceneFileError(
            f"{file}: is not UTF-8 text (byte {error.start}): TOML files are UTF-8; save it as UTF-8"
        ) from None
    except OSError as error:
        raise SceneFileError(f"{file}: cannot be read: {error.strerror or error}") from None
    except tomllib.TOMLDecodeError as error:
        raise SceneFileError(f"{file}: not valid TOML: {error}") from None
    for text in overrides or []:
        _apply(raw, *parse_override(text), file)
    return _build(copy.deepcopy(raw), file, path.stem, raw, yes, announce)


def _planned_size(data: dict) -> tuple[int, int]:
    """(bodies, walls) the file asks for, counted from its tables before anything is allocated.

    Values of the wrong type count as 0 here: the key's own check names them afterwards.
    """

    def whole(table: dict, key: str, default: int) -> int:
        v = table.get(key, default)
        return v if checks.is_whole_number(v) and v > 0 else 0

    bodies = walls = 0
    for entry in data.get("bodies", []) if isinstance(data.get("bodies"), list) else []:
        if not isinstance(entry, dict):
            continue
        placement = entry.get("placement", "single")
        if placement == "lattice":
            bodies += whole(entry, "rows", 0) * whole(entry, "columns", 0)
        elif placement in ("random", "pour"):
            bodies += whole(entry, "count", 0)
        else:
            bodies += 1
    for entry in data.get("walls", []) if isinstance(data.get("walls"), list) else []:
        if isinstance(entry, dict):
            walls += whole(entry, "segments", 24) if entry.get("shape") == "ring" else 1
    return bodies, walls


def _build(data: dict, file: str, stem: str, raw: dict, yes: bool = False, announce=None) -> SceneSpec:
    top = _Table(data, "", file)
    version = top.integer("version", SCENE_FILE_VERSION)
    if version != SCENE_FILE_VERSION:
        top.fail("version", f"this dempoly reads scene files of version {SCENE_FILE_VERSION}, got {version}")
    name = top.string("name", stem)
    top.string("description", "")

    sc = top.table("scene") or _Table({}, "scene", file)
    gravity = sc.vector("gravity", [0.0, -9.81])
    tilt = math.radians(sc.number("tilt_deg", 0.0))
    c, s = math.cos(tilt), math.sin(tilt)
    gravity = np.array([c * gravity[0] - s * gravity[1], s * gravity[0] + c * gravity[1]])
    thickness = sc.number("thickness", 1.0, positive=True)
    sc.done()

    ct = top.table("contact") or _Table({}, "contact", file)
    params = {}
    for key in ("Y", "gamma_n", "mu", "k_t"):
        if ct.has(key):
            params[key] = ct.number(key)
    if ct.has("length"):
        params["length"] = ct.choice("length", ("paper", "reduced"))
    if ct.has("tensile"):
        params["tensile"] = ct.boolean("tensile")
    ct.done()
    try:
        contact = ContactParams(**params)
    except InvalidParameterError as error:
        raise SceneFileError(f"{file}: contact: {error}") from None
    scene = Scene(gravity=gravity, params=contact, thickness=thickness)

    rn = top.table("run", required=True)
    duration = rn.number("duration", required=True, positive=True)
    dt_value = rn.get("dt", "suggest")
    dt_fraction = rn.number("dt_fraction", 0.02, positive=True)
    if dt_value != "suggest":
        dt_value = rn.number("dt", positive=True)
    dt_check = rn.choice("dt_check", DT_CHECKS, "warn")
    integrator = rn.choice("integrator", INTEGRATORS, "gear6")
    engine = rn.choice("engine", ENGINES, "auto")
    seed = rn.integer("seed", 1, minimum=0, maximum=2**63 - 1)
    skin = rn.number("skin", None, positive=True)
    rn.done()
    rng = np.random.default_rng(seed)

    planned_bodies, planned_walls = _planned_size(data)
    try:
        run_cost.check_run_cost(
            run_cost.run_cost(planned_bodies, planned_walls), yes, announce=announce,
            change="fewer bodies (bodies[].count, rows × columns) or wall segments (walls[].segments)",
        )  # fmt: skip
    except InvalidParameterError as error:
        raise SceneFileError(f"{file}: {error}") from None

    walls = top.get("walls", [])
    if not isinstance(walls, list):
        top.fail("walls", "must be an array of tables: [[walls]]")
    wall_tables: list[str] = []
    for k, entry in enumerate(walls):
        _add_walls(scene, _Table(entry, f"walls[{k}]", file))
        wall_tables += [f"walls[{k}]"] * (len(scene.walls) - len(wall_tables))

    bodies = top.get("bodies", [])
    if not isinstance(bodies, list) or not bodies:
        top.fail("bodies", "needs at least one [[bodies]] table")
    pours = []
    body_tables: list[str] = []
    for k, entry in enumerate(bodies):
        pour = _add_bodies(scene, _Table(entry, f"bodies[{k}]", file), rng)
        body_tables += [f"bodies[{k}]"] * (len(scene.bodies) - len(body_tables))
        if pour is not None:
            pours.append(pour)
    if not scene.bodies and pours:
        top.fail("bodies", "a pour needs at least one body placed at t = 0 (e.g. a fixed one) to start from")
    if not pours and all(b.fixed for b in scene.bodies):
        top.fail(
            "bodies",
            f"nothing moves: every body ({len(scene.bodies)}) is fixed and nothing is poured, so there is "
            "nothing to simulate; make a body movable (fixed = false) or add a pour",
        )

    out = top.table("output") or _Table({}, "output", file)
    output = {
        "dir": out.string("dir", ""),
        "frames": out.integer("frames", 40, minimum=1),
        "vtk": out.boolean("vtk", True),
        "film": out.string("film", ""),
        "film_field": out.choice("film_field", FILM_FIELDS, "speed"),
        "fps": out.number("fps", 20.0, positive=True),
        "figures": out.boolean("figures", True),
    }
    if output["film"] and Path(output["film"]).suffix not in (".mp4", ".gif"):
        out.fail("output.film", f"must end in .mp4 or .gif (or be empty for no film), got {output['film']!r}")
    out.done()

    ms = top.table("measures") or _Table({}, "measures", file)
    measures = {}
    for mname in list(ms.data):
        if mname not in MEASURES:
            ms.fail(ms.key(mname), f"is not a known measure; choose from {sorted(MEASURES)}")
        _, _, wanted = MEASURES[mname]
        value = ms.get(mname)
        if not wanted:
            if value is not True:
                ms.fail(ms.key(mname), "takes no parameters: write `= true`")
            measures[mname] = {}
            continue
        if len(wanted) == 1 and checks.is_number(value):
            value = {wanted[0]: value}
        t = _Table(value, ms.key(mname), file)
        args = {}
        for p in wanted:
            args[p] = t.vector(p, required=True).tolist() if p == "center" else t.number(p, required=True)
        t.done()
        measures[mname] = args
    ms.done()
    top.done()

    dt_given = dt_value != "suggest"
    if not dt_given:
        try:
            dt_value = suggest_dt(timing_scene(scene, pours), dt_fraction, integrator)
        except InvalidParameterError as error:
            rn.fail("run.dt_fraction", str(error))
        if not dt_value > 0:
            sc.fail(
                "scene.thickness",
                f"the bodies are so light (thickness = {thickness:g} m) that the time step underflows to "
                f"{dt_value!r} s: use a thickness of the bodies' size or more",
            )
    output["skin"] = skin
    return SceneSpec(scene, name, file, duration, float(dt_value), integrator, engine, seed, pours, output,
                     measures, raw, body_tables, wall_tables, dt_given, dt_check)  # fmt: skip


def timing_scene(scene: Scene, pours: list[Pour]) -> Scene:
    """``scene`` with one movable body of each pour added: what sets the time step of the whole run
    (the poured bodies are not there at t = 0, but they collide later)."""
    if not pours:
        return scene
    probe = scene.copy()
    for p in pours:
        probe.add_body(p.vertices, (0.0, 0.0), density=p.density)
    return probe


def _polygon(t: _Table) -> NDArray:
    """The body-frame polygon of a [[bodies]] entry: a regular polygon or given vertices."""
    if t.has("vertices"):
        if t.has("sides") or t.has("radius"):
            t.fail(t.key("vertices"), "give either vertices or sides and radius, not both")
        v = _rotate(t.points("vertices"), math.radians(t.number("angle_deg", 0.0)))
    else:
        sides = t.integer("sides", required=True, minimum=3, maximum=MAX_SIDES)
        radius = t.number("radius", required=True, positive=True)
        v = regular_polygon(sides, radius, math.radians(t.number("angle_deg", 0.0)))
    try:
        body, _ = to_body_frame(v)
    except DempolyError as error:
        t.fail(t.key("vertices" if t.has("vertices") else "sides"), str(error))
    return body


def _rotate(v: NDArray, angle: float) -> NDArray:
    c, s = math.cos(angle), math.sin(angle)
    return v @ np.array([[c, s], [-s, c]])


def _add_walls(scene: Scene, t: _Table) -> None:
    shape = t.choice("shape", WALL_SHAPES, "polygon")
    velocity = t.vector("velocity", [0.0, 0.0])
    omega = t.number("omega", 0.0)
    pivot = t.vector("pivot", None)
    if shape == "polygon":
        polygons = [t.points("vertices", required=True)]
    elif shape == "box":
        center = t.vector("center", required=True)
        w, h = t.vector("size", required=True)
        if not (w > 0 and h > 0):
            t.fail(t.key("size"), f"must be two positive lengths [width, height] (m), got {[w, h]}")
        box = np.array([[-w / 2, -h / 2], [w / 2, -h / 2], [w / 2, h / 2], [-w / 2, h / 2]])
        polygons = [_rotate(box, math.radians(t.number("angle_deg", 0.0))) + center]
    else:  # a ring of trapezoids whose inner faces are chords of the circle of `radius`
        center = t.vector("center", [0.0, 0.0])
        r = t.number("radius", required=True, positive=True)
        thick = t.number("thickness", 0.2 * r, positive=True)
        n = t.integer("segments", 24, minimum=6, maximum=MAX_SIDES)
        phi = 2 * math.pi * np.arange(n + 1) / n
        polygons = []
        for k in range(n):
            a, b = phi[k], phi[k + 1]
            polygons.append(center + np.array([
                [r * math.cos(a), r * math.sin(a)], [(r + thick) * math.cos(a), (r + thick) * math.sin(a)],
                [(r + thick) * math.cos(b), (r + thick) * math.sin(b)], [r * math.cos(b), r * math.sin(b)],
            ]))  # fmt: skip
        if pivot is None:
            pivot = center  # a drum turns about its axis, not about each segment's centroid
    t.done()
    for k, polygon in enumerate(polygons):
        try:
            scene.add_wall(polygon, velocity, omega, pivot)
        except DempolyError as error:
            t.fail(t.key("vertices" if shape == "polygon" else f"segment {k}"), str(error))


def _add_bodies(scene: Scene, t: _Table, rng: np.random.Generator) -> Pour | None:
    placement = t.choice("placement", PLACEMENTS, "single")
    body = _polygon(t)
    density = t.number("density", 5000.0, positive=True)
    fixed = t.boolean("fixed", False)
    rotation = t.boolean("rotation", True)
    velocity = t.vector("velocity", [0.0, 0.0])
    radius = bounding_radius(body)

    where = {"single": "position", "lattice": "origin", "random": "region"}.get(placement, "source")
    tether = _tether(t, placement)

    def add(position, angle=0.0, omega=0.0) -> None:
        try:
            index = scene.add_body(body, position, angle, velocity, omega, density, fixed, rotation)
        except DempolyError as error:
            text = str(error)
            key = "velocity" if "fixed=True" in text else "omega" if "rotation=False" in text else where
            key = f"{t.key('density')} / scene.thickness" if "moment of inertia" in text else t.key(key)
            t.fail(key, text.replace("fixed=True", "fixed = true").replace("=False", " = false"))
        if tether is not None:  # anchored where the body starts (its angle too, for "phi")
            try:
                scene.add_tether(index, position, *tether)
            except DempolyError as error:
                t.fail(t.key("tether"), str(error).replace("fixed=False", "fixed = false"))

    if placement == "single":
        add(t.vector("position", required=True), 0.0, t.number("omega", 0.0))
    elif placement == "lattice":
        origin = t.vector("origin", required=True)
        rows = t.integer("rows", required=True, minimum=1)
        columns = t.integer("columns", required=True, minimum=1)
        spacing = t.number("spacing", 2.04 * radius, positive=True)
        hexagonal = t.boolean("hexagonal", True)
        for row in range(rows):
            shift = 0.5 * spacing * (row % 2) if hexagonal else 0.0
            dy = spacing * (math.sqrt(3) / 2 if hexagonal else 1.0)
            for col in range(columns):
                add(origin + [col * spacing + shift, row * dy])
    elif placement == "random":
        count = t.integer("count", required=True, minimum=1)
        x0, y0, x1, y1 = t.vector("region", required=True, size=4)
        if not (x1 > x0 and y1 > y0):
            t.fail(
                t.key("region"),
                f"must be [x0, y0, x1, y1] with x1 > x0 and y1 > y0 (m), got {[x0, y0, x1, y1]}",
            )
        inside = t.table("inside")
        circle = None
        if inside is not None:
            circle = (
                inside.vector("center", required=True),
                inside.number("radius", required=True, positive=True),
            )
            inside.done()
        placed = _random_positions(scene, radius, count, (x0, y0, x1, y1), circle, rng)
        if placed is None:
            t.fail(
                t.key("count"),
                f"could not place {count} bodies of bounding radius {radius:.3g} m without overlap in the "
                "region: enlarge the region or place fewer",
            )
        for p in placed:
            add(p, rng.uniform(0.0, 2 * math.pi))
    else:
        pour = Pour(
            vertices=body,
            count=t.integer("count", required=True, minimum=1),
            source=t.vector("source", required=True),
            interval=t.number("interval", required=True, positive=True),
            velocity=velocity,
            spread=t.number("spread", 0.0, minimum=0.0),
            density=density,
            where=t.where,
        )
        t.done()
        return pour
    t.done()
    return None


def _tether(t: _Table, placement: str) -> tuple[float, float, tuple[str, ...]] | None:
    """A body table's ``tether = {k, c, dofs}``: each of its bodies held where it starts by a damped
    spring (`dempoly.Scene.add_tether`); (k, c, dofs) or None."""
    table = t.table("tether")
    if table is None:
        return None
    if placement == "pour":
        t.fail(t.key("tether"), "a poured body has no place to be anchored at: tether placed bodies only")
    k = table.number("k", required=True, positive=True)
    c = table.number("c", 0.0, minimum=0.0)
    dofs = table.get("dofs", ["y"])
    if not isinstance(dofs, list) or not all(isinstance(d, str) for d in dofs):
        table.fail(table.key("dofs"), f'must be a list of names from ["x", "y", "phi"], got {dofs!r}')
    table.done()
    return k, c, tuple(dofs)


def _random_positions(scene, radius, count, box, circle, rng) -> list[NDArray] | None:
    """Rejection sampling of bounding circles that overlap neither each other, earlier bodies nor walls."""
    x0, y0, x1, y1 = box
    centres = np.zeros((len(scene.bodies) + count, 2))
    reach = np.zeros(len(centres))
    n = len(scene.bodies)
    for k, r in enumerate(scene.bodies):
        centres[k], reach[k] = r.position, r.radius
    walls = pad_polygons(scene.walls)[0] if scene.walls else None
    placed, misses = [], 0
    while len(placed) < count and misses < RANDOM_MISSES:
        misses += 1
        p = rng.uniform((x0 + radius, y0 + radius), (x1 - radius, y1 - radius))
        if circle is not None and np.hypot(*(p - circle[0])) > circle[1] - radius:
            continue
        d = centres[:n] - p
        if np.any(d[:, 0] ** 2 + d[:, 1] ** 2 < (reach[:n] + radius) ** 2):
            continue
        if walls is not None and np.any(point_polygons_distance(p[None], walls) < radius):
            continue
        centres[n], reach[n] = p, radius
        n += 1
        placed.append(p)
        misses = 0
    return placed if len(placed) == count else None


def run_steps(spec: SceneSpec) -> int:
    """The steps a run of ``spec`` takes: its duration over dt, rounded up (at least one)."""
    return max(1, math.ceil(spec.duration / spec.dt - 1e-9))
