"""The simulation: one step as a short sequence of named stages (docs/design.md §8).

A step of the Gear integrator is *predict → broad phase → narrow phase → contact law → correct*;
the integrator owns predict and correct and calls `Simulation._accelerations` once, which runs the
other stages and returns the accelerations with the evaluation they came from:

1. ``broad phase``: candidate pairs from the neighbour list (`dempoly.neighbors`);
2. ``narrow phase``: the engine's `narrow_phase` (which pairs overlap: area, force point, normal);
3. ``checks``: overlaps too deep or normals undefined raise `SimulationBlowUp`;
4. ``contact law``: the engine's `contact_law` (forces, torques, the tangential springs);
5. ``accelerations``: F/m + g and τ/I for the bodies that move.

After the step: non-finite values, speeds and energy growth are checked, observers are called.

With the compiled engine, `run` hands whole runs of steps to `CompiledEngine.run_steps`, which does
the same stages in compiled code, in the same order and with the same checks; it comes back to
Python to rebuild the neighbour list, to call observers and the progress bar, and to raise (the
failing step is then redone here, so that the error is the one this module raises).
"""

from __future__ import annotations

import math
import time as _time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dempoly.contact import ContactParams
from dempoly.engines import UNAVAILABLE, fastest_engine, get_engine
from dempoly.engines.base import Contacts, Evaluation
from dempoly.errors import (
    DempolyError,
    InitialOverlapWarning,
    InvalidParameterError,
    InvalidPolygonError,
    SceneChangedError,
    SceneChangedWarning,
    SimulationBlowUp,
    StateFileError,
    TimeStepError,
    TimeStepWarning,
)
from dempoly.geometry import bounding_radius, polygon_area, polygon_centroid, validate_polygon
from dempoly.guards import too_deep, too_fast
from dempoly.integrators import Gear6, Verlet, get_integrator
from dempoly.io import STATE_FORMAT, ArraySpec, atomic_save_npz, finite_number, read_npz
from dempoly.neighbors import NeighbourList
from dempoly.progress import Reporter
from dempoly.scene import (
    DT_SAFE_FRACTION,
    DT_UNSTABLE_FRACTION,
    BodyRecord,
    Scene,
    _scalar,
    _stiffest_contact,
    _vector,
    collision_time,
    damping_ratio,
    is_number,
    stable_dt,
    suggest_dt,
)
from dempoly.state import (
    ContactHistory,
    State,
    accelerations,
    contact_keys,
    rotational_energy,
    translational_energy,
)
from dempoly.tether import tether_energy, tether_period
from dempoly.walls import WallMotion, wall_pose, wall_speed_bound

__all__ = ["Simulation"]

Observer = Callable[["Simulation"], object]

# An initial overlap above this fraction of the smaller polygon's area warns before the first step
# (InitialOverlapWarning): a 1 mm 12-gon resting on the floor overlaps by ~1e-5 of its area (A = m g l / Y),
# one under the 34 rows of a paper-scale heap by ~3e-4; 1 % pushes two 1 mm squares apart at 0.2 m/s
# (9.2 %: 1.9 m/s; measured).
INITIAL_OVERLAP_WARNING = 0.01


SAVED = object()  # `Simulation.load`'s default: keep what the file says


class Simulation:
    """Integrate a scene in time.

    Parameters
    ----------
    scene : Scene
        Bodies, walls, gravity and contact parameters. The simulation runs a copy, ``sim.scene``,
        made here: a simulation owns what it runs, so that `save` always writes exactly that. Bodies
        are added with `Simulation.add_body`. Changing ``sim.scene`` in any other way (its
        ``add_body``, ``add_wall``, ``params``, ``gravity``, ``thickness``) makes the next `run`,
        `step` or `save` raise SceneChangedError rather than run (or save) physics the run does not
        use; changing the scene given here afterwards does not affect the simulation, and the next
        `run` says so with a SceneChangedWarning. Copy rather than refuse outright: a scene is
        commonly built once and given to several simulations (engines, integrators) to compare.
    dt : float
        Time step in s (see `dempoly.suggest_dt`).
    integrator : {"gear6", "gear6-3/20", "verlet"} or an integrator instance
        The paper's Gear predictor–corrector (c0 = 3/16) by default.
    engine : str
        A registered engine: ``"reference"``, ``"numpy"``, ``"compiled"`` (needs numba), or ``"auto"``
        (default): the fastest one available, ``"compiled"`` if numba imports, else ``"numpy"``.
    shortcuts : bool
        True (default) skips what the scene does not need: the tangential history when μ = 0,
        the angular update of bodies with ``rotation=False`` or fixed, gravity when it is zero,
        the neighbour search for two bodies. False runs the full path; results are bit-identical.
    neighbours : {"kdtree", "brute"}
        Broad-phase method (see `dempoly.neighbors.NeighbourList`). ``skin`` its skin in m.
    max_overlap_fraction : float
        An overlap larger than this fraction of the smaller polygon's area raises SimulationBlowUp.
    energy_growth : float
        Mechanical energy (kinetic + gravitational) may rise above its value at the start (or at the
        last `add_body`) by this multiple of an energy scale before SimulationBlowUp; ``inf`` disables.
        The scale is the larger of the initial kinetic energy and Σ m|g|·(mean bounding radius).
        The check is off in a scene with kinematic walls (`dempoly.walls`): they do work on the bodies.
    dt_check : {"warn", "raise", "ignore"}
        What to do when dt exceeds DT_SAFE_FRACTION of the stiffest collision time.
    threads : int or None
        Threads for the compiled engine's parallel stages, used as given; None: ``DEMPOLY_THREADS`` if
        set, else up to one per core, chosen call by call from the work and the clock (one thread for a
        small scene or on a machine whose other cores are busy; `dempoly.engines.threads`). Results are
        bit-identical for any number.

    Attributes
    ----------
    state : State
        Coordinates, rates, integrator history and tangential springs.
    wall_time : float
        Wall-clock seconds spent in `run` (the compiled engine's one-off compilation is not in it: see
        `dempoly.engines.compiled.COMPILE_TIME`).
    force_evaluations : int
        Force evaluations so far: one per step, those of the integrator's start, and those of
        `contacts` or the energy reference before the first step.
    """

    def __init__(
        self,
        scene: Scene,
        dt: float,
        integrator: str | object = "gear6",
        engine: str = "auto",
        *,
        shortcuts: bool = True,
        neighbours: str = "kdtree",
        skin: float | None = None,
        max_overlap_fraction: float = 0.1,
        energy_growth: float = 1.0,
        dt_check: str = "warn",
        threads: int | None = None,
    ) -> None:
        if not isinstance(scene, Scene):
            raise InvalidParameterError(f"scene must be a dempoly Scene, got {type(scene).__name__}")
        if not is_number(dt) or not math.isfinite(dt) or dt <= 0:
            raise InvalidParameterError(
                f"dt must be a positive time step in s, got {dt!r}; dempoly.suggest_dt(scene) gives one"
            )
        if not is_number(max_overlap_fraction) or not 0 < max_overlap_fraction <= 1:
            raise InvalidParameterError(
                f"max_overlap_fraction must be in (0, 1], got {max_overlap_fraction!r}"
            )
        if not is_number(energy_growth) or not energy_growth > 0:
            raise InvalidParameterError(f"energy_growth must be > 0 (inf disables), got {energy_growth!r}")
        if skin is not None and (not is_number(skin) or not math.isfinite(skin) or skin < 0):
            raise InvalidParameterError(f"skin must be None or a length >= 0 in m, got {skin!r}")
        whole = isinstance(threads, int | np.integer) and not isinstance(threads, bool)
        if threads is not None and not (whole and threads >= 1):
            raise InvalidParameterError(f"threads = {threads!r}: use None or a whole number >= 1")
        if not isinstance(shortcuts, bool | np.bool_):
            raise InvalidParameterError(f"shortcuts must be True or False, got {shortcuts!r}")
        if not isinstance(engine, str):
            raise InvalidParameterError(f"engine must be a name ('auto', 'compiled', ...), got {engine!r}")
        if dt_check not in ("warn", "raise", "ignore"):
            raise InvalidParameterError(f"dt_check must be 'warn', 'raise' or 'ignore', got {dt_check!r}")
        if neighbours not in ("kdtree", "brute"):
            raise InvalidParameterError(f"neighbours must be 'kdtree' or 'brute', got {neighbours!r}")
        self.scene = scene.copy()
        self._given_scene, self._given_signature = scene, scene.signature()
        self.dt = float(dt)
        self.integrator = get_integrator(integrator)
        if engine == "auto":
            engine = fastest_engine()
        if engine in UNAVAILABLE:
            raise InvalidParameterError(f"engine {engine!r} is not available: {UNAVAILABLE[engine]}")
        self.engine_name = engine
        self._engine_class = get_engine(engine)
        self.shortcuts = bool(shortcuts)
        self.neighbour_method = neighbours
        self.skin = skin
        self.max_overlap_fraction = float(max_overlap_fraction)
        self.energy_growth = float(energy_growth)
        self.dt_check = dt_check
        self.threads = threads
        self.observers: list[tuple[Observer, int]] = []
        self._stiffest: tuple[float, float, float] | None = None  # collision_time's bound, for add_body
        self._sampling: list | None = None  # [settings, samples taken] of a `run_measuring` under way
        self.wall_time = 0.0
        # every force evaluation: the steps', the integrator's start, and those of `contacts` or the
        # energy reference (what error-per-work comparisons count)
        self.force_evaluations = 0
        b = scene.bodies
        q = np.array([[*r.position, r.angle] for r in b], dtype=float).reshape(-1, 3)
        qdot = np.array([[*r.velocity, r.omega] for r in b], dtype=float).reshape(-1, 3)
        self.state = State(q=q, qdot=qdot, extra={}, history=ContactHistory())
        self._rebuild()
        self._check_dt()

    def _check_scene(self) -> None:
        """Refuse to go on after ``sim.scene`` changed behind the simulation's back (see the class)."""
        if self.scene.signature() != self._signature:
            raise SceneChangedError(
                "sim.scene was changed after the simulation was made (bodies, walls, params, gravity or "
                "thickness): the run would not use the change, and save() would write it. Add bodies with "
                "Simulation.add_body; for other physics make a new Simulation from a new Scene"
            )
        if self._given_scene is not None and self._given_scene.signature() != self._given_signature:
            self._given_scene = None  # say it once
            warnings.warn(
                "the scene given to Simulation was changed after the simulation copied it: this simulation "
                "runs the copy (sim.scene) and ignores the change; use Simulation.add_body, or make a new "
                "Simulation",
                SceneChangedWarning,
                stacklevel=3,
            )

    # -- set-up -------------------------------------------------------------------------------------
    def _rebuild(self) -> None:
        """(Re)derive everything that depends on the set of bodies."""
        self.model = self.scene.model()
        self._signature = self.scene.signature()
        m = self.model
        self.engine = self._engine_class(m, threads=self.threads)
        self.friction = m.params.friction or not self.shortcuts
        self._has_gravity = bool(np.any(m.gravity != 0.0)) or not self.shortcuts
        if self.shortcuts:
            self._trans = np.flatnonzero(~m.fixed)
            self._rot = np.flatnonzero(m.rotation & ~m.fixed)
        else:
            self._trans = self._rot = np.arange(m.n_bodies)
        self.rotation = self._rot.size > 0 or not self.shortcuts
        self._moving = np.concatenate([(3 * self._trans[:, None] + np.arange(2)).ravel(), 3 * self._rot + 2])
        method = "all" if (self.shortcuts and m.n_bodies <= 2) else self.neighbour_method
        self.neighbour_list = NeighbourList(
            m.radius, m.fixed, list(self.scene.walls), self.skin, method, moving=m.wall_moves
        )
        # Kinematic walls do work on the bodies (a drum lifts its charge): the energy bound does not hold.
        self._energy_checked = math.isfinite(self.energy_growth) and not m.moving_walls
        self._inv_mass = m.inv_mass[:, None]
        self._smallest_radius = float(np.min(m.radius))
        self._inv_inertia = m.inv_inertia
        self._gravity = np.where(m.fixed[:, None], 0.0, m.gravity[None, :])
        self._check_wall_speed()
        self._wall_time = 0.0
        self._no_wall_reference = np.zeros((0, 3, 2))
        self._last: Contacts | None = None
        self._run_constants: dict | None = None
        self._energy_reference: tuple[float, float] | None = None

    def _check_wall_speed(self) -> None:
        """A kinematic wall that moves more than a quarter of the smallest radius in one step could pass
        through a body between two force evaluations (the bodies' own check, `_check_state`)."""
        m = self.model
        if not m.moving_walls:
            return
        speed = wall_speed_bound(m.wall_frame, m.wall_velocity, m.wall_omega)
        w = int(np.argmax(speed))
        if speed[w] * self.dt > 0.25 * self._smallest_radius:
            raise InvalidParameterError(
                f"wall {w} moves up to {speed[w] * self.dt:.3g} m per step (|v| + |ω|·reach = {speed[w]:.3g} "
                f"m/s), more than a quarter of the smallest body's radius ({self._smallest_radius:.3g} m): "
                f"contacts would be missed. Reduce dt (now {self.dt:.3g} s) or the wall's speed."
            )

    def _check_dt(self) -> None:
        """Warn above DT_SAFE_FRACTION of t_c or half the damped stability limit (`stable_dt`); refuse
        above DT_UNSTABLE_FRACTION of t_c or the limit itself (see dempoly.scene)."""
        if self.dt_check == "ignore":
            return
        self._check_tether_dt()
        t_c = collision_time(self.scene)
        if not math.isfinite(t_c):
            return  # nothing moves
        limit = stable_dt(self.scene, self.integrator)
        if not self.dt > min(DT_SAFE_FRACTION * t_c, 0.5 * limit):
            return
        suggested = suggest_dt(self.scene, integrator=self.integrator)
        message = (
            f"dt = {self.dt:.3g} s is above min({DT_SAFE_FRACTION:.3g} t_c, half the stability limit) "
            f"= {min(DT_SAFE_FRACTION * t_c, 0.5 * limit):.3g} s (stiffest collision time "
            f"t_c = {t_c:.3g} s, damping ratio {damping_ratio(self.scene):.3g}); use "
            f"dempoly.suggest_dt(scene) = {suggested:.3g} s or smaller"
        )
        if self.dt > min(DT_UNSTABLE_FRACTION * t_c, limit):
            # Beyond the integrator's linear stability a resting contact starts to bounce, and the
            # energy it gains can stay too small to notice: refuse rather than compute nonsense.
            raise TimeStepError(
                f"{message}. Above {min(DT_UNSTABLE_FRACTION * t_c, limit):.3g} s a resting contact is "
                f"unstable ({self.integrator.name}'s limit for this damping is {limit:.3g} s); pass "
                "dt_check='ignore' to run anyway"
            )
        if self.dt_check == "raise":
            raise TimeStepError(message)
        warnings.warn(message, TimeStepWarning, stacklevel=3)

    def _check_tether_dt(self) -> None:
        """Refuse a dt beyond the integrator's stability limit for a tether, warn above half of it.

        A tether on a body of mass m (moment of inertia I on φ) is the oscillator of `stable_dt` with
        ω₀ = √(k/m) and ζ = c/(2√(k m)) (`dempoly.tether.tether_period`): stable up to
        ω₀ dt = `dempoly.integrators.stable_step`.
        """
        from dempoly.integrators import stable_step

        m = self.model
        worst, limit = None, math.inf
        for t in set(zip(m.tether_body.tolist(), m.tether_k.tolist(), m.tether_c.tolist(),
                         m.tether_dofs[:, 2].tolist(), strict=True)):  # fmt: skip
            body, k, c, angle = t
            omega, zeta = tether_period(k, c, float(m.inertia[body] if angle else m.mass[body]))
            here = stable_step(self.integrator, zeta) / omega
            if here < limit:
                worst, limit = t, here
        if not self.dt > 0.5 * limit:
            return
        message = (
            f"dt = {self.dt:.3g} s is above half the stability limit {limit:.3g} s of the tether on body "
            f"{worst[0]} (k = {worst[1]:.3g}, c = {worst[2]:.3g}; {self.integrator.name}): reduce dt to "
            f"{0.25 * limit:.3g} s or soften the tether"
        )
        if self.dt > limit or self.dt_check == "raise":
            raise TimeStepError(f"{message}; pass dt_check='ignore' to run anyway")
        warnings.warn(message, TimeStepWarning, stacklevel=4)

    def add_body(self, *args, **kwargs) -> int:
        """Add a body while the simulation runs (same arguments as `Scene.add_body`); returns its index.

        The body goes into the simulation's own scene, ``sim.scene`` (not the one it was made from).
        """
        self._check_scene()
        if self._stiffest is None:  # the bound before the body is added (see `_makes_stiffer`)
            self._stiffest = _stiffest_contact(self.scene)
        index = self.scene.add_body(*args, **kwargs)
        self._append_state(self.scene.bodies[index])
        return index

    def _append_state(self, record: BodyRecord) -> None:
        s = self.state
        s.q = np.vstack([s.q, [[*record.position, record.angle]]])
        s.qdot = np.vstack([s.qdot, [[*record.velocity, record.omega]]])
        # The new body's integrator history is started at the next step (see _start_integrator).
        self._new_rows = np.append(getattr(self, "_new_rows", np.zeros(0, dtype=np.int64)), len(s.q) - 1)
        s.extra = {
            k: np.concatenate([v, np.zeros(v.shape[:-2] + (1, 3))], axis=-2) for k, v in s.extra.items()
        }
        stiffer = self._makes_stiffer(record)
        self._rebuild()
        if stiffer:
            self._check_dt()

    def _makes_stiffer(self, record: BodyRecord) -> bool:
        """Whether adding ``record`` can change `collision_time`'s bound, and with it `_check_dt`'s verdict.

        The bound takes the longest face, the smallest inradius and the smallest movable mass of the scene
        (`dempoly.scene.collision_time`); a body no longer-faced, no thinner and no lighter than those
        already there, added to a scene with two movable bodies or more, leaves it as it was. The check
        is O(N) in Python: a poured heap of 2000 bodies asked it 2000 times (a tenth of a pour's time).
        """
        one = Scene(params=self.scene.params)
        one.bodies.append(record)
        face, length, _ = _stiffest_contact(one)
        m = self.model
        movable = ~m.fixed
        face_max, length_min, _ = self._stiffest
        same = face <= face_max and length >= length_min and movable.sum() >= 2
        same = same and (record.fixed or record.mass >= float(np.min(m.mass[movable])))
        self._stiffest = None if not same else self._stiffest
        return not same

    # -- packing of the degrees of freedom that move ------------------------------------------------
    # The integrator sees only the coordinates that move: x, y of the movable bodies, then the angles of
    # the rotating ones. Both directions are one gather or scatter with the flat indices `_moving` into
    # (..., N·3) (the order is that of the former per-column packing, so packed states are unchanged).
    def _pack(self, a: NDArray) -> NDArray:
        return a.reshape(a.shape[:-2] + (-1,))[..., self._moving]

    def _unpack(self, y: NDArray, template: NDArray) -> NDArray:
        out = template.copy()
        out.reshape(out.shape[:-2] + (-1,))[..., self._moving] = y
        return out

    # -- the stages of one force evaluation ---------------------------------------------------------
    def _accelerations(self, y: NDArray, ydot: NDArray) -> tuple[NDArray, Evaluation]:
        """The packed accelerations at packed coordinates ``y`` and rates ``ydot``, and the evaluation."""
        s = self.state
        q = self._unpack(y, s.q)
        qdot = self._unpack(ydot, s.qdot)
        self.force_evaluations += 1
        candidates = self._broad_phase(q)  # 1. broad phase (and the kinematic walls placed)
        geometry = self.engine.narrow_phase(q, candidates)  # 2. narrow phase
        self._check_contacts(geometry)  # 3. checks
        ev = self.engine.contact_law(  # 4. contact law
            geometry, q, qdot, s.history, self.dt, friction=self.friction, rotation=self.rotation
        )
        accel = np.empty_like(q)  # 5. accelerations
        accel[:, 0], accel[:, 1], accel[:, 2] = accelerations(
            ev.force[:, 0], ev.force[:, 1], ev.torque, self._inv_mass[:, 0], self._inv_inertia,
            self._gravity[:, 0], self._gravity[:, 1], self._has_gravity, self.rotation,
        )  # fmt: skip
        return self._pack(accel), ev

    def _broad_phase(self, q: NDArray):
        """Candidate pairs at ``q``; with kinematic walls, the walls placed at `_wall_time` first."""
        if not self.model.moving_walls:
            return self.neighbour_list.candidates(q[:, 0:2])
        self.engine.move_walls(self._wall_time)
        return self.neighbour_list.candidates(q[:, 0:2], self.engine.wall_world)

    def _accelerations_only(self, y: NDArray, ydot: NDArray) -> NDArray:
        return self._accelerations(y, ydot)[0]

    def _check_contacts(self, c) -> None:
        """Normals undefined or overlaps deeper than ``max_overlap_fraction`` raise SimulationBlowUp."""
        if len(c) == 0:
            return
        step = self.state.step + 1  # the step being computed
        # one pass over the normals in the usual case; the offending contact is looked for only on failure
        undefined = np.zeros(0, dtype=np.int64)
        if not np.isfinite(c.normal).all():
            undefined = np.flatnonzero(~np.isfinite(c.normal).all(axis=1))
        if undefined.size:
            k = undefined[0]
            raise SimulationBlowUp(
                f"step {step}: {_pair_name(c, k)} overlap concentrically, so the "
                "contact normal is undefined (docs/design.md §3); the overlap is too deep to mean anything. "
                "Reduce dt or the impact speed, or increase Y.",
                step=step,
                bodies=(int(c.i[k]), int(c.partner[k])),
                cause="undefined-normal",
            )
        a = self.model.area
        j = c.j
        smaller = np.where(j >= 0, np.minimum(a[c.i], a[np.maximum(j, 0)]), a[c.i])
        ratio = c.area / smaller
        k = int(np.argmax(ratio))
        if too_deep(c.area[k], smaller[k], self.max_overlap_fraction):
            raise SimulationBlowUp(
                f"step {step}: the overlap of {_pair_name(c, k)} is "
                f"{ratio[k]:.1%} of the smaller polygon (limit {self.max_overlap_fraction:.1%}): too deep "
                "to mean anything. Reduce dt or the impact speed, increase Y, or raise max_overlap_fraction.",
                step=step,
                bodies=(int(c.i[k]), int(c.partner[k])),
                cause="overlap",
            )

    # -- stepping -----------------------------------------------------------------------------------
    def _start_integrator(self) -> None:
        s = self.state
        self._wall_time = s.step * self.dt  # Gear's start samples forces with the walls where they are
        fresh = self.integrator.init(self._pack(s.q), self._pack(s.qdot), self._accelerations_only, self.dt)
        zeros = np.zeros_like(s.q)
        fresh = {
            k: self._unpack(v, np.broadcast_to(zeros, v.shape[:-1] + zeros.shape)) for k, v in fresh.items()
        }
        rows = getattr(self, "_new_rows", None)
        if s.extra and rows is not None and rows.size:
            for k in s.extra:
                s.extra[k][..., rows, :] = fresh[k][..., rows, :]
        else:
            s.extra = fresh
        self._new_rows = np.zeros(0, dtype=np.int64)

    def step(self) -> None:
        """Advance the simulation by one time step dt (in Python, whatever the engine)."""
        self._check_scene()
        s = self.state
        self._prepare()
        # the step's force evaluation sees the walls at its end, where the predictor puts the bodies
        self._wall_time = (s.step + 1) * self.dt
        extra = {k: self._pack(v) for k, v in s.extra.items()}
        y, ydot, extra, ev = self.integrator.step(
            self._pack(s.q), self._pack(s.qdot), extra, self._accelerations, self.dt, has_aux=True
        )
        q = self._unpack(y, s.q)
        qdot = self._unpack(ydot, s.qdot)
        s.extra = {k: self._unpack(v, s.extra[k]) for k, v in extra.items()}
        s.q, s.qdot = q, qdot
        s.history = ev.history
        self._last = ev.contacts
        s.step += 1
        # steps·dt rather than a running sum, so that a run split by save/load ends bit-identical
        s.time = s.step * self.dt
        self._check_state()

    def _prepare(self) -> None:
        """Start the integrator (at the first step, or for bodies just added) and the energy reference."""
        if not self.state.extra or getattr(self, "_new_rows", np.zeros(0)).size:
            self._start_integrator()
        if self._energy_reference is None:
            self._energy_reference = self._energy_scale()

    def _compiled_path(self) -> bool:
        """Whether `run` can hand whole runs of steps to the engine (the compiled engine, a built-in
        integrator)."""
        return hasattr(self.engine, "run_steps") and type(self.integrator) in (Gear6, Verlet)

    def _advance(self, steps: int) -> None:
        """``steps`` steps: in compiled runs where the engine can, else one `step` at a time."""
        if not self._compiled_path():
            for _ in range(steps):
                self.step()
                self._sample_here()
            return
        from dempoly.engines.compiled import Stop

        done = 0
        while done < steps:
            self._prepare()
            run = self._step_context()
            outcome = self.engine.run_steps(steps - done, run)
            self.force_evaluations += outcome.evaluations
            self._take(run, outcome)
            if self._sampling is not None:
                self._sampling[1] += outcome.samples
            done += outcome.steps
            if outcome.stop == Stop.REBUILD:
                # the kernel placed the walls (engine.wall_world) at the time of the step it stopped at
                walls = self.engine.wall_world if self.model.moving_walls else None
                self.neighbour_list.candidates(run.qp[:, 0:2].copy(), walls)
            elif outcome.stop in (Stop.UNDEFINED_NORMAL, Stop.DEEP_OVERLAP):
                self.step()  # raises the named error (or, should the checks disagree, takes the step)
                done += 1
                self._sample_here()
            elif outcome.stop in (Stop.NON_FINITE, Stop.TOO_FAST, Stop.ENERGY):
                self._check_state()  # raises the named error, or finds the energy within its bound
                self._sample_here()  # the kernel stopped before its sample of this step

    def _step_context(self):
        """The state and settings in the form `CompiledEngine.run_steps` advances (the state copied)."""
        from dempoly.engines.compiled import StepContext

        s = self.state
        if self._run_constants is None:
            self._run_constants = self._compiled_constants()
        extra = np.zeros((4,) + s.q.shape)
        if isinstance(self.integrator, Gear6):
            extra[:] = s.extra["gear_r2_r5"]
        else:
            extra[0] = s.extra["verlet_accel"]
        e0, scale = self._energy_reference
        nl = self.neighbour_list
        if nl._candidates is None:
            self._wall_time = s.step * self.dt
            self._broad_phase(s.q)
        moving = self.model.moving_walls and nl.method != "all"
        return StepContext(
            **self._run_constants,
            q=np.array(s.q, dtype=float), qdot=np.array(s.qdot, dtype=float), extra=extra,
            candidates=nl._candidates, reference=np.ascontiguousarray(nl._reference, dtype=float),
            history=s.history, first_step=s.step, dt=self.dt, max_overlap=self.max_overlap_fraction,
            energy_check=self._energy_checked, e0=float(e0),
            allowed=float(self.energy_growth * scale) if self._energy_checked else 0.0,
            moving_walls=self.model.moving_walls,
            wall_reference=nl.wall_reference if moving else self._no_wall_reference,
            sampling=self._compiled_sampling(),
        )  # fmt: skip

    def _compiled_sampling(self):
        """The kinetic-energy samples of `run_measuring` in the compiled engine's form, or None."""
        if self._sampling is None:
            return None
        from dempoly.engines.compiled import Sampling

        (every, members, inertia, out), taken = self._sampling[0], self._sampling[1]
        return Sampling(every, self.model.mass, inertia, members, out[taken:])

    def _sample_here(self) -> None:
        """Take `run_measuring`'s sample of this step in Python (a step not taken by the compiled run)."""
        if self._sampling is None:
            return
        (every, members, inertia, out), taken = self._sampling[0], self._sampling[1]
        if self.state.step % every == 0:
            out[taken] = self.engine.kinetic_energies(self.model.mass, inertia, self.state.qdot, members)
            self._sampling[1] += 1

    def run_measuring(self, steps: int, every: int, members: ArrayLike) -> NDArray:
        """`run` ``steps`` steps and measure the mean kinetic energies of ``members`` along the way.

        Parameters
        ----------
        steps : int
            Steps to run (the simulation's observers are called as in `run`; no progress bar).
        every : int
            The measure is taken after every step whose number (`State.step`) is divisible by ``every``.
        members : (N,) bool
            The bodies measured.

        Returns
        -------
        (K, 2) array: the mean translational and rotational kinetic energy per member (J) at each of the
        K steps measured, `dempoly.state.mean_kinetic_energies`. With the compiled engine the measure is
        taken inside its run of steps (a relaxation does not return to Python to measure); every engine
        gives the same bits.
        """
        members = np.asarray(members, dtype=bool)
        if members.shape != (self.model.n_bodies,):
            raise InvalidParameterError(
                f"members must be ({self.model.n_bodies},) bools, got {members.shape}"
            )
        if not is_number(every) or int(every) != every or every < 1:
            raise InvalidParameterError(f"every must be a whole number of steps >= 1, got {every!r}")
        every = int(every)
        first = self.state.step
        count = (first + int(steps)) // every - first // every
        m = self.model
        inertia = np.where(m.rotation & ~m.fixed, m.inertia, 0.0)
        self._sampling = [(every, members, inertia, np.zeros((count, 2))), 0]
        try:
            self.run(steps=steps, progress=False)
            out, taken = self._sampling[0][3], self._sampling[1]
        finally:
            self._sampling = None
        return out[:taken]

    def _compiled_constants(self) -> dict:
        """What a compiled run needs that changes only with the set of bodies (`_rebuild`), and its work
        arrays: made once rather than at every call (`relax` calls `run` every ten steps)."""
        m, nl = self.model, self.neighbour_list
        n = m.n_bodies
        move = np.zeros(3 * n, dtype=bool)
        move[self._moving] = True
        return dict(
            gear=isinstance(self.integrator, Gear6),
            corrector=np.ascontiguousarray(getattr(self.integrator, "corrector", np.zeros(6)), dtype=float),
            move=move.reshape(n, 3), inv_mass=np.ascontiguousarray(self._inv_mass[:, 0]),
            inv_inertia=np.ascontiguousarray(self._inv_inertia, dtype=float),
            gravity=np.ascontiguousarray(self._gravity, dtype=float), has_gravity=self._has_gravity,
            rotation=self.rotation, body_area=np.ascontiguousarray(m.area, dtype=float),
            half_skin2=(0.5 * nl.skin) ** 2, check_list=nl.method != "all", friction=self.friction,
            quarter_radius2=(0.25 * self._smallest_radius) ** 2,
            accel=np.empty((n, 3)), predicted=np.empty((6, n, 3)), qp=np.empty((n, 3)), vp=np.empty((n, 3)),
        )  # fmt: skip

    def _take(self, run, outcome) -> None:
        """Take the state of a compiled run (`StepContext` ``run``, advanced as `StepOutcome` says)."""
        if outcome.contacts is not None:
            self._last = outcome.contacts
        if outcome.steps == 0:
            return
        s = self.state
        s.q, s.qdot = run.q, run.qdot
        if isinstance(self.integrator, Gear6):
            s.extra = {"gear_r2_r5": run.extra}
        else:
            s.extra = {"verlet_accel": run.extra[0].copy()}
        s.history = outcome.history
        s.step += outcome.steps
        s.time = s.step * self.dt

    def _check_state(self) -> None:
        s = self.state
        finite = np.isfinite(s.q).all() and np.isfinite(s.qdot).all()
        bad = (
            np.zeros(0, dtype=bool)
            if finite
            else ~(np.isfinite(s.q).all(axis=1) & np.isfinite(s.qdot).all(axis=1))
        )
        if bad.any():
            bodies = tuple(int(b) for b in np.flatnonzero(bad)[:10])
            raise SimulationBlowUp(
                f"step {s.step}: the state of bodies {bodies} is not finite. Reduce dt "
                f"(now {self.dt:.3g} s; suggest_dt gives a safe value) or check the input.",
                step=s.step,
                bodies=bodies,
                cause="non-finite",
            )
        # A body that moves more than a quarter of the smallest bounding radius in one step can pass
        # through a thin partner between two force evaluations (tunnelling): contacts would be missed.
        speed2 = s.qdot[:, 0] ** 2 + s.qdot[:, 1] ** 2
        fastest = int(np.argmax(speed2)) if speed2.size else 0
        quarter_radius2 = (0.25 * self._smallest_radius) ** 2
        if speed2.size and too_fast(s.qdot[fastest, 0], s.qdot[fastest, 1], self.dt, quarter_radius2):
            raise SimulationBlowUp(
                f"step {s.step}: body {fastest} moves {np.sqrt(speed2[fastest]) * self.dt:.3g} m per step, "
                f"more than a quarter of the smallest body's radius ({self._smallest_radius:.3g} m): "
                f"contacts would be missed. Reduce dt (now {self.dt:.3g} s) or the speeds.",
                step=s.step,
                bodies=(fastest,),
                cause="speed",
            )
        if s.step % 16 == 0 and self._energy_checked:
            e0, scale = self._energy_reference
            e = self.kinetic_energy() + self.potential_energy()
            if e - e0 > self.energy_growth * scale:
                v2 = np.sum(s.qdot[:, 0:2] ** 2, axis=1)
                bodies = tuple(int(b) for b in np.argsort(v2)[::-1][:5])
                raise SimulationBlowUp(
                    f"step {s.step}: mechanical energy grew from {e0:.4g} J to {e:.4g} J beyond its "
                    f"sources (gravity, initial overlaps; allowed growth {self.energy_growth} × "
                    f"{scale:.3g} J); fastest bodies {bodies}. "
                    f"{self._smaller_dt_advice()}",
                    step=s.step,
                    bodies=bodies,
                    cause="energy",
                )

    def _smaller_dt_advice(self) -> str:
        """What dt to try after a blow-up: suggest_dt if it is smaller, else half the present dt."""
        try:
            suggested = suggest_dt(self.scene, integrator=self.integrator)
        except InvalidParameterError:
            suggested = math.inf
        if suggested < self.dt:
            return f"Reduce dt (now {self.dt:.3g} s) to suggest_dt(scene) = {suggested:.3g} s."
        return (
            f"Reduce dt (now {self.dt:.3g} s, suggest_dt gives {suggested:.3g} s) to "
            f"{0.5 * self.dt:.3g} s or less, or check the input (initial overlaps, speeds)."
        )

    def _energy_scale(self) -> tuple[float, float]:
        """(reference energy, scale) for the energy check, taken at the start or after a change.

        Overlaps present at that moment store elastic energy that may turn into motion: it is
        bounded by Σ F_n·δ with the depth δ ≤ sqrt(2 A) of a shallow overlap (flat: δ = A/s ≤ sqrt(A);
        corner: A = δ² tan(α/2)), and counted as a source.
        """
        m = self.model
        movable = ~m.fixed
        ke = self.kinetic_energy()
        c = self._evaluate_now().contacts
        stored = float(np.sum(np.maximum(c.fn, 0.0) * np.sqrt(2.0 * c.area)))
        if self.state.step == 0 and len(c):
            self._warn_initial_overlap(c)
        # a stretched tether's elastic energy can turn into motion too (dempoly.tether): a source
        stored += tether_energy(m.tether_body, m.tether_anchor, m.tether_k, m.tether_dofs, self.state.q)
        weight = float(np.sum(m.mass[movable])) * float(np.hypot(*m.gravity))
        scale = max(ke, weight * float(np.mean(m.radius)), stored, 1e-300)
        return ke + self.potential_energy() + stored, scale

    def _warn_initial_overlap(self, c: Contacts) -> None:
        """Warn when a pair starts overlapping by more than INITIAL_OVERLAP_WARNING of the smaller polygon."""
        a = self.model.area
        smaller = np.where(c.j >= 0, np.minimum(a[c.i], a[np.maximum(c.j, 0)]), a[c.i])
        ratio = c.area / smaller
        k = int(np.argmax(ratio))
        if ratio[k] <= INITIAL_OVERLAP_WARNING:
            return
        m = self.model.mass
        m_red = m[c.i[k]] if c.j[k] < 0 else 1.0 / (1.0 / m[c.i[k]] + 1.0 / m[c.j[k]])
        # the stored energy is at most F_n·δ with δ ≤ sqrt(2 A) (see _energy_scale)
        energy = max(float(c.fn[k]), 0.0) * math.sqrt(2.0 * float(c.area[k]))
        speed = math.sqrt(2.0 * energy / m_red) if math.isfinite(m_red) and m_red > 0 else math.inf
        warnings.warn(
            f"{_pair_name(c, k)} start overlapping by {ratio[k]:.1%} of the smaller polygon (of "
            f"{int(np.sum(ratio > INITIAL_OVERLAP_WARNING))} pair(s) above {INITIAL_OVERLAP_WARNING:.0%}): "
            f"the elastic energy stored, up to {energy:.3g} J, can push them apart at up to {speed:.3g} m/s. "
            "Separate the bodies if the overlap is not intended",
            InitialOverlapWarning,
            stacklevel=4,
        )

    def run(
        self,
        steps: int | None = None,
        until: float | None = None,
        observers: list[tuple[Observer, int]] | None = None,
        progress: bool | None = None,
    ) -> Simulation:
        """Advance by ``steps`` steps, or until ``sim.time >= until`` (s).

        Parameters
        ----------
        observers : list of (callable, every)
            Called as ``fn(sim)`` after every ``every``-th step, besides those added with
            `add_observer`.
        progress : bool or None
            Show progress (`dempoly.progress.Reporter`: a tqdm bar on a terminal, a line every 30 s off
            one); None: for runs over 1000 steps.
        """
        if (steps is None) == (until is None):
            raise InvalidParameterError("give exactly one of steps=N or until=t (s)")
        if steps is None:
            if not is_number(until) or not math.isfinite(until):
                raise InvalidParameterError(f"until must be a finite time in s, got {until!r}")
            if until < self.state.time:
                raise InvalidParameterError(
                    f"until = {until!r} s is earlier than the simulation's time, {self.state.time!r} s: "
                    "a run cannot go back; give a later time, or steps=N"
                )
            steps = max(0, math.ceil((until - self.state.time) / self.dt - 1e-9))
        if not is_number(steps) or not math.isfinite(steps) or int(steps) != steps or steps < 0:
            raise InvalidParameterError(f"steps must be a whole number >= 0, got {steps!r}")
        watch = self.observers + _checked_observers(observers)
        if progress is not None and not isinstance(progress, bool):
            raise InvalidParameterError(f"progress must be True, False or None, got {progress!r}")
        self._check_scene()
        bar = None  # a bar on a terminal, a line at a steady interval off one (dempoly.progress)
        if progress or (progress is None and steps > 1000):
            bar = Reporter(int(steps), f"{self.engine_name} engine", dt=self.dt, terminal=progress or None)
        start = _time.perf_counter()
        try:
            remaining = int(steps)
            while remaining:
                # up to the next step at which an observer or the progress bar is due
                chunk = remaining
                for _, every in watch:
                    chunk = min(chunk, every - self.state.step % every)
                if bar is not None:
                    chunk = min(chunk, 100 - self.state.step % 100)
                self._advance(chunk)
                remaining -= chunk
                for fn, every in watch:
                    if self.state.step % every == 0:
                        fn(self)
                if bar is not None:
                    bar.update(chunk)
        finally:
            self.wall_time += _time.perf_counter() - start
            if bar is not None:
                bar.close()
        return self

    def add_observer(self, fn: Observer, every: int = 1) -> None:
        """Call ``fn(sim)`` after every ``every``-th step of every run."""
        self.observers += _checked_observers([(fn, every)])

    # -- what a user reads --------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """Simulated time in s."""
        return self.state.time

    def wall_vertices(self) -> list[NDArray]:
        """Each wall's world vertices (m, 2) in m at the current time (kinematic walls where they are now)."""
        m = self.model
        if not m.moving_walls:
            return [w.copy() for w in self.scene.walls]
        world, q, qdot = np.array(m.walls, dtype=float), np.zeros((m.n_walls, 3)), np.zeros((m.n_walls, 3))
        wall_pose(m.wall_moves, m.wall_frame, m.wall_counts, m.wall_pivot, m.wall_velocity, m.wall_omega,
                  self.state.time, world, q, qdot)  # fmt: skip
        return [world[w, : m.wall_counts[w]] for w in range(m.n_walls)]

    def contacts(self) -> Contacts:
        """The contacts open at the last force evaluation, as a `Contacts` table (a copy).

        Fields ``i``, ``j`` (−1 for a wall), ``wall`` (the wall's index, −1 for body pairs), ``area``
        (m²), ``point`` (K, 2) force points S_ij (m), ``normal`` (K, 2) from i into j, ``fn``, ``ft``
        (N): normal and tangential force on j; ``force`` (K, 2) = fn·n + ft·t on j (i gets −force).
        ``contacts()["fn"]`` reads a field by name too. With Gear the last evaluation is at the
        predicted state of the last step. Before any step, the forces are evaluated at the current
        state (springs as stored).
        """
        if self._last is None:
            self._last = self._evaluate_now().contacts
        return self._last.copy()

    def _evaluate_now(self):
        """A force evaluation at the current state that changes nothing (springs are not advanced)."""
        s = self.state
        self.force_evaluations += 1
        self._wall_time = s.step * self.dt
        return self.engine.evaluate(
            s.q, s.qdot, self._broad_phase(s.q), s.history, self.dt,
            friction=self.friction, rotation=self.rotation,
        )  # fmt: skip

    def kinetic_energy(self) -> float:
        """Translational plus rotational kinetic energy of the movable bodies in J."""
        m = self.model
        v = self.state.qdot
        free = ~m.fixed
        ke = np.sum(translational_energy(m.mass[free], v[free, 0], v[free, 1]))
        turn = m.rotation & free
        return float(ke + np.sum(rotational_energy(m.inertia[turn], v[turn, 2])))

    def potential_energy(self) -> float:
        """Gravitational potential energy −Σ m g·x of the movable bodies in J."""
        m = self.model
        free = ~m.fixed
        return float(-np.sum(m.mass[free] * (self.state.q[free, 0:2] @ m.gravity)))

    # -- save and load ------------------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write the scene, the state, the tangential springs and the settings to ``path`` (.npz).

        A versioned `dempoly.io` file (format ``"dempoly-state"``): plain arrays and a JSON header, no
        pickle, written atomically. It holds exactly what the run uses (the simulation's own scene; see
        the class), and `Simulation.load` continues the run bit-identically.

        Raises
        ------
        SceneChangedError
            If ``sim.scene`` was changed behind the simulation's back (the file would not be the run).
        StateFileError
            If the file cannot be written (no such folder, a full disk); no partial file is left.
        """
        self._check_scene()
        s = self.state
        scene = self.scene
        header = {
            "dt": self.dt,
            "integrator": self.integrator.name
            + ("-3/20" if getattr(self.integrator, "c0", 3 / 16) == 3 / 20 else ""),
            "engine": self.engine_name,
            "shortcuts": self.shortcuts,
            "neighbours": self.neighbour_method,
            "skin": self.skin,
            "max_overlap_fraction": self.max_overlap_fraction,
            "energy_growth": self.energy_growth,
            "params": scene.params.to_dict(),
            "thickness": scene.thickness,
            "time": s.time,
            "step": s.step,
            "energy_reference": self._energy_reference,
            "extra": sorted(s.extra),
        }
        arrays = {
            "gravity": scene.gravity,
            "q": s.q,
            "qdot": s.qdot,
            "history_i": s.history.i,
            "history_j": s.history.j,
            "history_xi": s.history.xi,
            "body_counts": np.array([len(r.vertices) for r in scene.bodies], dtype=np.int64),
            "body_vertices": np.concatenate([r.vertices for r in scene.bodies]),
            "body_constants": np.array([[r.mass, r.inertia, r.area, r.radius] for r in scene.bodies]),
            "body_flags": np.array([[r.fixed, r.rotation] for r in scene.bodies], dtype=bool),
            "wall_counts": np.array([len(w) for w in scene.walls], dtype=np.int64),
            "wall_vertices": np.concatenate(scene.walls) if scene.walls else np.zeros((0, 2)),
            "wall_moving": np.array(sorted(scene.wall_motion), dtype=np.int64),
            "wall_motion": np.array(
                [[*w.velocity, w.omega, *w.pivot] for _, w in sorted(scene.wall_motion.items())]
            ).reshape(-1, 5),
        }
        if scene.tethers:  # only then: a file without tethers stays readable by a dempoly without them
            arrays["tether_body"] = np.array([t.body for t in scene.tethers], dtype=np.int64)
            arrays["tether_anchor"] = np.array([t.anchor for t in scene.tethers], dtype=float)
            arrays["tether_constants"] = np.array([[t.k, t.c] for t in scene.tethers], dtype=float)
            arrays["tether_dofs"] = np.array([t.mask for t in scene.tethers], dtype=bool)
        for k, v in s.extra.items():
            arrays[f"extra_{k}"] = v
        return atomic_save_npz(path, arrays, header, kind=STATE_FORMAT)

    @classmethod
    def load(
        cls, path: str | Path, engine: str | None = None, skin: float | None | object = SAVED
    ) -> Simulation:
        """Rebuild a simulation written by `save`; ``engine`` overrides the saved engine, ``skin`` the
        saved Verlet skin (m; None: `NeighbourList`'s default). Neither changes the results by a bit.

        Everything is checked before the simulation is made: the format and schema version, every
        member's type and shape, finite state, valid body-frame polygons and constants that agree with
        them, contact springs of existing pairs, an integrator history that fits the integrator.

        Raises
        ------
        StateFileError
            For any file that cannot be read back as it was written (one error for every cause; the
            message names the file and the problem).
        """
        path = Path(path)
        header, data = read_npz(path, STATE_FORMAT, _STATE_MEMBERS, _STATE_OPTIONAL)
        try:
            if skin is not SAVED:
                header = {**header, "skin": skin}
            return _simulation_from_file(cls, path, header, data, engine)
        except StateFileError:
            raise
        except DempolyError as e:  # a header value the constructor refuses, an invalid polygon, ...
            raise StateFileError(path, f"its content is invalid: {e}") from e
        # A header field of the wrong JSON type (a list for a number, a string for a flag) fails deep in
        # the constructor; with the checks above these are the only ways left, and each is a bad file.
        except (TypeError, ValueError, KeyError, IndexError) as e:
            raise StateFileError(path, f"its header is invalid ({type(e).__name__}: {e})") from e

    # -- convenience --------------------------------------------------------------------------------
    def set_velocity(self, index: int, velocity: ArrayLike, omega: float | None = None) -> None:
        """Set a body's velocity (m/s) and optionally ω (rad/s); resets the energy reference.

        Raises
        ------
        InvalidParameterError
            For an index that is not a body, a fixed body (it never moves: a velocity would be felt by
            the bodies resting on it, through the damping, while it stays put), ω for a body whose
            rotation is locked, or values that are not finite numbers.
        """
        n = len(self.state.q)
        if not isinstance(index, int | np.integer) or isinstance(index, bool) or not -n <= index < n:
            raise InvalidParameterError(f"index must be a body index in [0, {n}), got {index!r}")
        index = int(index) % n
        if self.model.fixed[index]:
            raise InvalidParameterError(
                f"body {index} is fixed: it never moves, so it cannot have a velocity"
            )
        v = _vector("velocity", velocity)
        if omega is not None:
            omega = _scalar("omega", omega)
            if not self.model.rotation[index] and omega != 0.0:
                raise InvalidParameterError(
                    f"body {index} has rotation=False (its angle is locked): omega must be 0"
                )
        self.state.qdot[index, 0:2] = v
        if omega is not None:
            self.state.qdot[index, 2] = omega
        self._energy_reference = None


_STATE_MEMBERS = {
    "gravity": ArraySpec("f", (2,), finite=True),
    "q": ArraySpec("f", ("N", 3), finite=True),
    "qdot": ArraySpec("f", ("N", 3), finite=True),
    "history_i": ArraySpec("i", ("K",)),
    "history_j": ArraySpec("i", ("K",)),
    "history_xi": ArraySpec("f", ("K",), finite=True),
    "body_counts": ArraySpec("i", ("N",)),
    "body_vertices": ArraySpec("f", (None, 2), finite=True),
    "body_constants": ArraySpec("f", ("N", 4)),
    "body_flags": ArraySpec("b", ("N", 2)),
    "wall_counts": ArraySpec("i", ("W",)),
    "wall_vertices": ArraySpec("f", (None, 2), finite=True),
}
_STATE_OPTIONAL = {
    "extra_gear_r2_r5": ArraySpec("f", (4, "N", 3), finite=True),
    "extra_verlet_accel": ArraySpec("f", ("N", 3), finite=True),
    # kinematic walls (dempoly.walls): which walls move, and their (vx, vy, ω, pivot x, pivot y)
    "wall_moving": ArraySpec("i", ("M",)),
    "wall_motion": ArraySpec("f", ("M", 5), finite=True),
    # tethers (dempoly.tether), all four or none: the body, the anchor (x, y, φ₀), (k, c), the dof mask.
    # A dempoly without tethers refuses such a file by name (members "this layout does not have").
    "tether_body": ArraySpec("i", ("T",)),
    "tether_anchor": ArraySpec("f", ("T", 3), finite=True),
    "tether_constants": ArraySpec("f", ("T", 2), finite=True),
    "tether_dofs": ArraySpec("b", ("T", 3)),
}
_TETHER_MEMBERS = ("tether_body", "tether_anchor", "tether_constants", "tether_dofs")
_HEADER_FIELDS = (
    "dt", "integrator", "engine", "shortcuts", "neighbours", "skin", "max_overlap_fraction",
    "energy_growth", "params", "thickness", "time", "step", "energy_reference", "extra",
)  # fmt: skip


def _simulation_from_file(cls, path: Path, header: dict, data: dict, engine: str | None) -> Simulation:
    """The checks of `Simulation.load` that need more than one member, then the simulation."""

    def bad(problem: str) -> StateFileError:
        return StateFileError(path, problem)

    missing = [k for k in _HEADER_FIELDS if k not in header]
    if missing:
        raise bad(f"header fields {missing} are missing")
    dt = finite_number(path, header, "dt", positive=True)
    thickness = finite_number(path, header, "thickness", positive=True)
    step = header["step"]
    if not isinstance(step, int) or isinstance(step, bool) or step < 0:
        raise bad(f"header field 'step' is {step!r}, not a whole number >= 0")
    # time is step·dt exactly (see `step`); another value means the file was edited or mixed up
    if finite_number(path, header, "time") != step * dt:
        raise bad(f"header time {header['time']!r} s is not step·dt = {step * dt!r} s")
    if not isinstance(header["params"], dict):
        raise bad(f"header field 'params' is {header['params']!r}, not an object")
    reference = header["energy_reference"]
    if reference is not None and not (
        isinstance(reference, list) and len(reference) == 2 and all(is_number(x) and math.isfinite(x)
                                                                    for x in reference)
    ):  # fmt: skip
        raise bad(f"header field 'energy_reference' is {reference!r}, not null or two finite numbers")
    names = header["extra"]
    integrator = header["integrator"]
    want = {"gear6": ["gear_r2_r5"], "gear6-3/20": ["gear_r2_r5"], "verlet": ["verlet_accel"]}
    if not isinstance(integrator, str) or integrator not in want:
        raise bad(f"header integrator {integrator!r} is not one of {sorted(want)}")
    if names not in ([], want[integrator]):
        raise bad(f"integrator history {names!r} does not fit the integrator {integrator!r}")
    present = sorted(k[len("extra_") :] for k in data if k.startswith("extra_"))
    if present != sorted(names):
        raise bad(
            f"integrator history members {['extra_' + k for k in present]} differ from the header's "
            f"{['extra_' + k for k in names]}"
        )

    n = len(data["q"])
    if n == 0:
        raise bad("it holds no bodies")
    counts, vertices = data["body_counts"], data["body_vertices"]
    if np.any(counts < 3) or int(counts.sum()) != len(vertices):
        raise bad(f"body_counts (sum {int(counts.sum())}, each >= 3) do not match {len(vertices)} vertices")
    wall_counts, wall_vertices = data["wall_counts"], data["wall_vertices"]
    if np.any(wall_counts < 3) or int(wall_counts.sum()) != len(wall_vertices):
        raise bad(
            f"wall_counts (sum {int(wall_counts.sum())}) do not match {len(wall_vertices)} wall vertices"
        )
    constants, flags = data["body_constants"], data["body_flags"]
    offsets = np.concatenate([[0], np.cumsum(counts)])
    scene = Scene(data["gravity"], ContactParams(**header["params"]), thickness)
    for k in range(n):
        body = vertices[offsets[k] : offsets[k + 1]].copy()
        try:
            checked = validate_polygon(body)
        except InvalidPolygonError as e:
            raise bad(f"body {k}'s polygon is invalid: {e}") from e
        mass, inertia, area, radius = (float(x) for x in constants[k])
        fixed, rotation = bool(flags[k, 0]), bool(flags[k, 1])
        scale = float(np.max(np.abs(body)))
        if not np.array_equal(checked, body) or float(np.max(np.abs(polygon_centroid(body)))) > 1e-9 * scale:
            raise bad(f"body {k}'s polygon is not counter-clockwise about its centroid (a body frame)")
        if not (math.isclose(area, polygon_area(body), rel_tol=1e-9) and radius == bounding_radius(body)):
            raise bad(f"body {k}'s area {area!r} m² or radius {radius!r} m does not match its polygon")
        if fixed:
            if mass != math.inf or inertia != math.inf or rotation or np.any(data["qdot"][k] != 0.0):
                raise bad(f"body {k} is fixed but has a finite mass, rotation or a velocity")
        elif not (math.isfinite(mass) and mass > 0 and math.isfinite(inertia) and inertia > 0):
            raise bad(f"body {k} moves but its mass {mass!r} kg or inertia {inertia!r} kg m² is not positive")
        scene.bodies.append(
            BodyRecord(
                vertices=body, mass=mass, inertia=inertia, area=area, radius=radius, fixed=fixed,
                rotation=rotation, position=data["q"][k, 0:2].copy(), angle=float(data["q"][k, 2]),
                velocity=data["qdot"][k, 0:2].copy(), omega=float(data["qdot"][k, 2]),
            )
        )  # fmt: skip
    woff = np.concatenate([[0], np.cumsum(wall_counts)])
    for w in range(len(wall_counts)):
        try:
            scene.walls.append(validate_polygon(wall_vertices[woff[w] : woff[w + 1]]))
        except InvalidPolygonError as e:
            raise bad(f"wall {w}'s polygon is invalid: {e}") from e
    moving = data.get("wall_moving", np.zeros(0, dtype=np.int64))
    motion = data.get("wall_motion", np.zeros((0, 5)))
    if len(moving) != len(motion) or np.any((moving < 0) | (moving >= len(wall_counts))):
        raise bad("its wall motions name walls that do not exist (or wall_moving and wall_motion differ)")
    for w, (vx, vy, omega, px, py) in zip(moving, motion, strict=True):
        scene.wall_motion[int(w)] = WallMotion(np.array([vx, vy]), float(omega), np.array([px, py]))
    present_tethers = [k for k in _TETHER_MEMBERS if k in data]
    if present_tethers and len(present_tethers) != len(_TETHER_MEMBERS):
        raise bad(
            f"its tether members {present_tethers} are incomplete (all of {list(_TETHER_MEMBERS)}, or none)"
        )
    if present_tethers:
        for body, anchor, (k, c), mask in zip(*(data[m] for m in _TETHER_MEMBERS), strict=True):
            dofs = tuple(d for d, on in zip(("x", "y", "phi"), mask, strict=True) if on)
            # add_tether's own checks: a body that exists and moves, k > 0, c >= 0, dofs that fit
            scene.add_tether(int(body), anchor[:2], float(k), float(c), dofs, angle=float(anchor[2]))
    hi, hj, xi = data["history_i"], data["history_j"], data["history_xi"]
    if len(hi) and (
        np.any((hi < 0) | (hi >= n)) or np.any((hj < -len(wall_counts)) | (hj >= n)) or np.any(hi == hj)
    ):
        raise bad("its tangential springs name bodies or walls that do not exist")
    if np.any(np.diff(contact_keys(hi, hj)) <= 0):
        raise bad("its tangential springs are not sorted by contact (or repeat one)")
    sim = cls(
        scene,
        dt,
        integrator=integrator,
        engine=engine or header["engine"],
        shortcuts=header["shortcuts"],
        neighbours=header["neighbours"],
        skin=header["skin"],
        max_overlap_fraction=header["max_overlap_fraction"],
        energy_growth=header["energy_growth"],
        dt_check="ignore",
    )
    s = sim.state
    s.q, s.qdot = data["q"], data["qdot"]
    s.extra = {k: data[f"extra_{k}"] for k in names}
    s.history = ContactHistory(hi, hj, xi)
    s.time, s.step = header["time"], step
    if reference is not None:
        sim._energy_reference = tuple(reference)
    return sim


def _checked_observers(observers: object) -> list[tuple[Observer, int]]:
    """``observers`` as a list of (callable, every >= 1), or InvalidParameterError before any step."""
    if observers is None:
        return []
    if not isinstance(observers, list | tuple):
        raise InvalidParameterError(f"observers must be a list of (callable, every) pairs, got {observers!r}")
    out = []
    for k, item in enumerate(observers):
        if not isinstance(item, list | tuple) or len(item) != 2:
            raise InvalidParameterError(f"observer {k} must be a pair (callable, every), got {item!r}")
        fn, every = item
        if not callable(fn):
            raise InvalidParameterError(f"observer {k}: {fn!r} is not callable")
        if not is_number(every) or not math.isfinite(every) or int(every) != every or every < 1:
            raise InvalidParameterError(
                f"observer {k}: every must be a whole number of steps >= 1, got {every!r}"
            )
        out.append((fn, int(every)))
    return out


def _pair_name(c: Contacts, k: int) -> str:
    """'bodies 3 and 7' or 'body 3 and wall 0' for contact k."""
    if c.wall[k] >= 0:
        return f"body {c.i[k]} and wall {c.wall[k]}"
    return f"bodies {c.i[k]} and {c.j[k]}"
