"""The simulation: one step as a short sequence of named stages (DESIGN.md §8).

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

import json
import math
import sys
import time as _time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dempoly._version import __version__
from dempoly.contact import ContactParams
from dempoly.engines import UNAVAILABLE, fastest_engine, get_engine
from dempoly.engines.base import Contacts, Evaluation
from dempoly.errors import InvalidParameterError, SimulationBlowUp, TimeStepError, TimeStepWarning
from dempoly.integrators import Gear6, Verlet, get_integrator
from dempoly.neighbors import NeighbourList
from dempoly.scene import (
    DT_SAFE_FRACTION,
    DT_SUGGEST_FRACTION,
    DT_UNSTABLE_FRACTION,
    BodyRecord,
    Scene,
    collision_time,
)
from dempoly.state import ContactHistory, State
from dempoly.walls import WallMotion, wall_pose, wall_speed_bound

__all__ = ["Simulation"]

Observer = Callable[["Simulation"], object]


class Simulation:
    """Integrate a scene in time.

    Parameters
    ----------
    scene : Scene
        Bodies, walls, gravity and contact parameters. The simulation keeps a reference and
        appends to it in `add_body`.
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
        Threads for the compiled engine's parallel stages; None: ``DEMPOLY_THREADS`` or one per core.
        Results are bit-identical for any number.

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
        if not isinstance(dt, int | float) or not math.isfinite(dt) or dt <= 0:
            raise InvalidParameterError(f"dt must be a positive time step in s, got {dt!r}")
        if not 0 < max_overlap_fraction <= 1:
            raise InvalidParameterError(
                f"max_overlap_fraction must be in (0, 1], got {max_overlap_fraction!r}"
            )
        if not energy_growth > 0:
            raise InvalidParameterError(f"energy_growth must be > 0, got {energy_growth!r}")
        if dt_check not in ("warn", "raise", "ignore"):
            raise InvalidParameterError(f"dt_check must be 'warn', 'raise' or 'ignore', got {dt_check!r}")
        if neighbours not in ("kdtree", "brute"):
            raise InvalidParameterError(f"neighbours must be 'kdtree' or 'brute', got {neighbours!r}")
        self.scene = scene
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

    # -- set-up -------------------------------------------------------------------------------------
    def _rebuild(self) -> None:
        """(Re)derive everything that depends on the set of bodies."""
        self.model = self.scene.model()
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
        """Warn above DT_SAFE_FRACTION of t_c; refuse above DT_UNSTABLE_FRACTION (see dempoly.scene)."""
        t_c = collision_time(self.scene)
        if self.dt_check == "ignore" or not self.dt > DT_SAFE_FRACTION * t_c:
            return
        message = (
            f"dt = {self.dt:.3g} s is above {DT_SAFE_FRACTION:.3g} of the stiffest collision time "
            f"t_c = {t_c:.3g} s; use dempoly.suggest_dt(scene) = {DT_SUGGEST_FRACTION * t_c:.3g} s or smaller"
        )
        if self.dt > DT_UNSTABLE_FRACTION * t_c:
            # Beyond the integrator's linear stability a resting contact starts to bounce, and the
            # energy it gains can stay too small to notice: refuse rather than compute nonsense.
            raise TimeStepError(
                f"{message}. Above {DT_UNSTABLE_FRACTION:.3g} t_c a resting contact is unstable "
                "(Gear6's limit is 0.18 t_c); pass dt_check='ignore' to run anyway"
            )
        if self.dt_check == "raise":
            raise TimeStepError(message)
        warnings.warn(message, TimeStepWarning, stacklevel=3)

    def add_body(self, *args, **kwargs) -> int:
        """Add a body while the simulation runs (same arguments as `Scene.add_body`); returns its index."""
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
        self._rebuild()
        self._check_dt()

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
        accel = np.zeros_like(q)  # 5. accelerations
        accel[:, 0:2] = ev.force * self._inv_mass
        if self._has_gravity:
            accel[:, 0:2] += self._gravity
        if self.rotation:
            accel[:, 2] = ev.torque * self._inv_inertia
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
                "contact normal is undefined (DESIGN.md §3); the overlap is too deep to mean anything. "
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
        if ratio[k] > self.max_overlap_fraction:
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
            return
        from dempoly.engines import compiled

        done = 0
        while done < steps:
            self._prepare()
            run = self._step_run()
            k, why = self.engine.run_steps(steps - done, run)
            self.force_evaluations += run.evaluations
            self._take(run, k)
            done += k
            if why == compiled.REBUILD:
                # the kernel placed the walls (engine.wall_world) at the time of the step it stopped at
                walls = self.engine.wall_world if self.model.moving_walls else None
                self.neighbour_list.candidates(run.qp[:, 0:2].copy(), walls)
            elif why in (compiled.UNDEFINED_NORMAL, compiled.DEEP_OVERLAP):
                self.step()  # raises the named error (or, should the checks disagree, takes the step)
                done += 1
            elif why in (compiled.NON_FINITE, compiled.TOO_FAST, compiled.ENERGY):
                self._check_state()  # raises the named error, or finds the energy within its bound

    def _step_run(self):
        """The state and settings in the form `CompiledEngine.run_steps` advances (the state copied)."""
        from dempoly.engines.compiled import StepRun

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
        return StepRun(
            **self._run_constants,
            q=np.array(s.q, dtype=float), qdot=np.array(s.qdot, dtype=float), extra=extra,
            candidates=nl._candidates, reference=np.ascontiguousarray(nl._reference, dtype=float),
            history=s.history, first_step=s.step, dt=self.dt, max_overlap=self.max_overlap_fraction,
            energy_check=self._energy_checked, e0=float(e0),
            allowed=float(self.energy_growth * scale) if self._energy_checked else 0.0,
            moving_walls=self.model.moving_walls,
            wall_reference=nl.wall_reference if moving else self._no_wall_reference,
            contacts=None, evaluations=0,
        )  # fmt: skip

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

    def _take(self, run, steps: int) -> None:
        """Take the state of a compiled run of ``steps`` steps."""
        if run.contacts is not None:
            self._last = run.contacts
        if steps == 0:
            return
        s = self.state
        s.q, s.qdot = run.q, run.qdot
        if isinstance(self.integrator, Gear6):
            s.extra = {"gear_r2_r5": run.extra}
        else:
            s.extra = {"verlet_accel": run.extra[0].copy()}
        s.history = run.history
        s.step += steps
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
        if speed2.size and speed2[fastest] * self.dt**2 > (0.25 * self._smallest_radius) ** 2:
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
                    f"Reduce dt (now {self.dt:.3g} s) towards suggest_dt(scene).",
                    step=s.step,
                    bodies=bodies,
                    cause="energy",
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
        weight = float(np.sum(m.mass[movable])) * float(np.hypot(*m.gravity))
        scale = max(ke, weight * float(np.mean(m.radius)), stored, 1e-300)
        return ke + self.potential_energy() + stored, scale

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
            Show a tqdm progress bar; None shows one only on a terminal and for runs over 1000 steps.
        """
        if (steps is None) == (until is None):
            raise InvalidParameterError("give exactly one of steps=N or until=t (s)")
        if steps is None:
            steps = max(0, math.ceil((until - self.state.time) / self.dt - 1e-9))
        if int(steps) != steps or steps < 0:
            raise InvalidParameterError(f"steps must be a whole number >= 0, got {steps!r}")
        watch = self.observers + list(observers or [])
        if progress is None:
            progress = steps > 1000 and sys.stderr.isatty()
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=int(steps), unit="step", desc=f"dempoly {self.engine_name}", leave=False)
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
        if int(every) != every or every < 1:
            raise InvalidParameterError(f"every must be a whole number >= 1, got {every!r}")
        self.observers.append((fn, int(every)))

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
        ke = 0.5 * np.sum(m.mass[free] * (v[free, 0] ** 2 + v[free, 1] ** 2))
        turn = m.rotation & free
        return float(ke + 0.5 * np.sum(m.inertia[turn] * v[turn, 2] ** 2))

    def potential_energy(self) -> float:
        """Gravitational potential energy −Σ m g·x of the movable bodies in J."""
        m = self.model
        free = ~m.fixed
        return float(-np.sum(m.mass[free] * (self.state.q[free, 0:2] @ m.gravity)))

    # -- save and load ------------------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write the scene, the state, the tangential springs and the settings to ``path`` (.npz).

        Plain arrays and a JSON header only (no pickle); `Simulation.load` continues the run
        bit-identically.
        """
        path = Path(path)
        s = self.state
        scene = self.scene
        header = {
            "dempoly_version": __version__,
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
            "header": np.array(json.dumps(header)),
            "gravity": scene.gravity,
            "q": s.q,
            "qdot": s.qdot,
            "history_i": s.history.i,
            "history_j": s.history.j,
            "history_xi": s.history.xi,
            "body_counts": np.array([len(r.vertices) for r in scene.bodies]),
            "body_vertices": np.concatenate([r.vertices for r in scene.bodies]),
            "body_constants": np.array([[r.mass, r.inertia, r.area, r.radius] for r in scene.bodies]),
            "body_flags": np.array([[r.fixed, r.rotation] for r in scene.bodies]),
            "wall_counts": np.array([len(w) for w in scene.walls], dtype=np.int64),
            "wall_vertices": np.concatenate(scene.walls) if scene.walls else np.zeros((0, 2)),
            "wall_moving": np.array(sorted(scene.wall_motion), dtype=np.int64),
            "wall_motion": np.array(
                [[*w.velocity, w.omega, *w.pivot] for _, w in sorted(scene.wall_motion.items())]
            ).reshape(-1, 5),
        }
        for k, v in s.extra.items():
            arrays[f"extra_{k}"] = v
        with path.open("wb") as f:
            np.savez(f, **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path, engine: str | None = None) -> Simulation:
        """Rebuild a simulation written by `save`; ``engine`` overrides the saved engine."""
        with np.load(Path(path), allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
        header = json.loads(str(data["header"]))
        scene = Scene(data["gravity"], ContactParams(**header["params"]), header["thickness"])
        offsets = np.concatenate([[0], np.cumsum(data["body_counts"])])
        for k in range(len(data["body_counts"])):
            mass, inertia, area, radius = data["body_constants"][k]
            fixed, rotation = data["body_flags"][k]
            scene.bodies.append(
                BodyRecord(
                    vertices=data["body_vertices"][offsets[k] : offsets[k + 1]].copy(),
                    mass=float(mass), inertia=float(inertia), area=float(area), radius=float(radius),
                    fixed=bool(fixed), rotation=bool(rotation),
                    position=data["q"][k, 0:2].copy(), angle=float(data["q"][k, 2]),
                    velocity=data["qdot"][k, 0:2].copy(), omega=float(data["qdot"][k, 2]),
                )
            )  # fmt: skip
        woff = np.concatenate([[0], np.cumsum(data["wall_counts"])])
        scene.walls = [data["wall_vertices"][woff[k] : woff[k + 1]].copy() for k in range(len(woff) - 1)]
        for w, (vx, vy, omega, px, py) in zip(
            data.get("wall_moving", ()), data.get("wall_motion", ()), strict=True
        ):  # files of dempoly before kinematic walls have none
            scene.wall_motion[int(w)] = WallMotion(np.array([vx, vy]), float(omega), np.array([px, py]))
        sim = cls(
            scene,
            header["dt"],
            integrator=header["integrator"],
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
        s.extra = {k: data[f"extra_{k}"] for k in header["extra"]}
        s.history = ContactHistory(data["history_i"], data["history_j"], data["history_xi"])
        s.time, s.step = header["time"], header["step"]
        if header["energy_reference"] is not None:
            sim._energy_reference = tuple(header["energy_reference"])
        return sim

    # -- convenience --------------------------------------------------------------------------------
    def set_velocity(self, index: int, velocity: ArrayLike, omega: float | None = None) -> None:
        """Set a body's velocity (m/s) and optionally ω (rad/s); resets the energy reference."""
        self.state.qdot[index, 0:2] = velocity
        if omega is not None:
            self.state.qdot[index, 2] = omega
        self._energy_reference = None


def _pair_name(c: Contacts, k: int) -> str:
    """'bodies 3 and 7' or 'body 3 and wall 0' for contact k."""
    if c.wall[k] >= 0:
        return f"body {c.i[k]} and wall {c.wall[k]}"
    return f"bodies {c.i[k]} and {c.j[k]}"
