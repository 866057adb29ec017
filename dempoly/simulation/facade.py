"""`Simulation`: the public facade over the parts of a run, each with one job.

The parts (`dempoly.simulation`): `Settings` (the checked settings), `Dynamics` (the model, engine,
neighbour list and force evaluation of the bodies), `guards` (blow-up checks and dt advice),
`observers` (observers and the progress bar), `statefile` (save and load), and, for the compiled
engine, `dempoly.engines.compiled_path` (the marshalling in and out of its run of steps). The facade
holds the state and the order of work: a step of the integrator (predict, the force evaluation of
`Dynamics.force_function`, correct), then the guards of the new state, then the observers.

With the compiled engine, `run` hands whole runs of steps to `CompiledEngine.run_steps`, which does
the same stages in compiled code, in the same order and with the same checks; it comes back to
Python to rebuild the neighbour list, to call observers and the progress bar, at a clear source
(`run`'s ``stop_when``, `dempoly.simulation.stops`), and to raise (the failing step is then redone
here, so that the error is the one this module raises).
"""

from __future__ import annotations

import math
import time as _time
import warnings
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dempoly.checks import is_finite_number, is_whole_number
from dempoly.engines import compiled_path, get_engine
from dempoly.engines.base import Contacts
from dempoly.errors import InvalidParameterError, SceneChangedError, SceneChangedWarning
from dempoly.formats import statefile
from dempoly.integrators import get_integrator
from dempoly.scene import BodyRecord, Scene, _scalar, _stiffest_contact, _vector
from dempoly.simulation import guards
from dempoly.simulation.dynamics import Dynamics
from dempoly.simulation.observers import Observer, Watch, checked_observers
from dempoly.simulation.settings import Settings
from dempoly.simulation.stops import SourceClear
from dempoly.state import ContactHistory, State, rotational_energy, translational_energy
from dempoly.walls import wall_pose

__all__ = ["Simulation"]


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
        Broad-phase method (see `dempoly.neighbours.NeighbourList`). ``skin`` its skin in m.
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
    settings : Settings
        The checked settings (``dt``, ``engine``, ``shortcuts``, ...; `dempoly.simulation.settings`);
        ``sim.dt``, ``sim.engine_name``, ``sim.skin`` and the others read them.
    dynamics : Dynamics
        The model, the engine, the neighbour list and the force evaluation of these bodies
        (`dempoly.simulation.dynamics`); ``sim.model``, ``sim.engine`` and ``sim.neighbour_list`` read them.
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
        self.settings = Settings.checked(
            dt, engine, shortcuts, neighbours, skin, max_overlap_fraction, energy_growth, dt_check, threads
        )
        self.scene = scene.copy()
        self._given_scene, self._given_signature = scene, scene.signature()
        self.integrator = get_integrator(integrator)
        self._engine_class = get_engine(self.settings.engine)
        self.observers: list[tuple[Observer, int]] = []
        self._stiffest: tuple[float, float, float] | None = None  # collision_time's bound, for add_body
        self._measures: list | None = None  # [settings, samples taken] of a `run_measuring` under way
        self.wall_time = 0.0
        b = scene.bodies
        q = np.array([[*r.position, r.angle] for r in b], dtype=float).reshape(-1, 3)
        qdot = np.array([[*r.velocity, r.omega] for r in b], dtype=float).reshape(-1, 3)
        self.state = State(q=q, qdot=qdot, extra={}, history=ContactHistory())
        self.dynamics = Dynamics(self.scene, self._engine_class, self.settings, self.integrator)
        self._bodies_changed()
        self._new_rows = np.zeros(0, dtype=np.int64)  # bodies whose integrator history starts next step
        self._check_dt()

    # -- the settings and the parts, read-only ------------------------------------------------------
    dt = property(lambda self: self.settings.dt, doc="Time step in s.")
    engine_name = property(lambda self: self.settings.engine, doc="The engine's registered name.")
    shortcuts = property(lambda self: self.settings.shortcuts, doc="Whether shortcuts are taken.")
    neighbour_method = property(lambda self: self.settings.neighbours, doc="'kdtree' or 'brute'.")
    skin = property(lambda self: self.settings.skin, doc="The neighbour list's skin in m (None: default).")
    max_overlap_fraction = property(lambda self: self.settings.max_overlap_fraction)
    energy_growth = property(lambda self: self.settings.energy_growth)
    dt_check = property(lambda self: self.settings.dt_check)
    threads = property(lambda self: self.settings.threads)
    model = property(lambda self: self.dynamics.model, doc="The bodies' constants (`dempoly.state.Model`).")
    engine = property(lambda self: self.dynamics.engine, doc="The engine that evaluates the forces.")
    neighbour_list = property(lambda self: self.dynamics.neighbour_list, doc="The Verlet list.")
    friction = property(lambda self: self.dynamics.friction, doc="Whether tangential springs are kept.")
    rotation = property(lambda self: self.dynamics.rotation, doc="Whether torques turn bodies.")
    force_evaluations = property(
        lambda self: self.dynamics.evaluations,
        doc="Force evaluations so far (int): one per step, those of the integrator's start, and those of "
        "`contacts` or the energy reference before the first step.",
    )

    @property
    def energy_reference(self) -> tuple[float, float] | None:
        """(reference energy, scale) in J of the energy check (None: taken before the next step)."""
        return self._energy_reference

    @property
    def time(self) -> float:
        """Simulated time in s."""
        return self.state.time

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

    def _bodies_changed(self) -> None:
        """What follows a change of the set of bodies (the start, an added body)."""
        self._signature = self.scene.signature()
        self._last: Contacts | None = None
        self._energy_reference: tuple[float, float] | None = None

    def _check_dt(self) -> None:
        """`dempoly.simulation.guards.check_dt` with this simulation's scene, dt and integrator."""
        guards.check_tether_dt(self.model, self.dt, self.integrator, self.dt_check, stacklevel=5)
        guards.check_dt(self.scene, self.dt, self.integrator, self.dt_check)

    # -- adding bodies ------------------------------------------------------------------------------
    def add_body(self, *args, **kwargs) -> int:
        """Add a body while the simulation runs (same arguments as `Scene.add_body`); returns its index.

        The body goes into the simulation's own scene, ``sim.scene`` (not the one it was made from). It
        extends the model and the neighbour list in place (`Dynamics.add_body`), and only its own
        integrator history is started, at the next step: the other bodies keep theirs to the last bit,
        and while the new body's Gear derivatives are sampled (`dempoly.integrators.Gear6.init`) they move
        along their own predictor polynomials and only the new body's contacts are evaluated. (Before,
        the start evaluated every contact 13 times, with every body on a freshly started polynomial, and
        kept the new rows: the new body's start saw its neighbours on a trajectory they do not follow;
        results differ from that only for a body added in contact, never for one dropped clear of the
        others, as a pour drops them; docs/design.md §8.)
        """
        self._check_scene()
        if self._stiffest is None:  # the bound before the body is added (see `_makes_stiffer`)
            self._stiffest = _stiffest_contact(self.scene)
        index = self.scene.add_body(*args, **kwargs)
        record = self.scene.bodies[index]
        s = self.state
        s.q = np.vstack([s.q, [[*record.position, record.angle]]])
        s.qdot = np.vstack([s.qdot, [[*record.velocity, record.omega]]])
        s.extra = {
            k: np.concatenate([v, np.zeros(v.shape[:-2] + (1, 3))], axis=-2) for k, v in s.extra.items()
        }
        self._new_rows = np.append(self._new_rows, len(s.q) - 1)
        stiffer = self._makes_stiffer(record)
        self.dynamics.add_body(record)
        self._bodies_changed()
        if stiffer:
            self._check_dt()
        return index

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

    # -- stepping -----------------------------------------------------------------------------------
    def _start_integrator(self) -> None:
        """Start the integrator history: of every body at the first step, else of the bodies just added."""
        s, d = self.state, self.dynamics
        t = s.step * self.dt  # Gear's start samples forces with the walls where they are
        rows = self._new_rows
        partial = bool(s.extra) and rows.size > 0
        zeros = np.zeros_like(s.q)
        if not partial:
            fresh = self.integrator.init(
                d.pack(s.q), d.pack(s.qdot), self._only(d.force_function(s, t)), self.dt
            )
        else:
            new = np.zeros(len(s.q), dtype=bool)
            new[rows] = True
            packed_new = d.pack(np.repeat(new[:, None], 3, axis=1))
            history = {k: d.pack(v) for k, v in s.extra.items()}
            try:
                fresh = self.integrator.init(
                    d.pack(s.q), d.pack(s.qdot), self._only(d.force_function(s, t, only=new)), self.dt,
                    history=history, new=packed_new,
                )  # fmt: skip
            except TypeError:  # an integrator of the user's without a start of some entries: all, then rows
                fresh = self.integrator.init(d.pack(s.q), d.pack(s.qdot), self._only(d.force_function(s, t)),
                                             self.dt)  # fmt: skip
                fresh = {k: np.where(packed_new, v, history[k]) for k, v in fresh.items()}
        s.extra = {
            k: d.unpack(v, np.broadcast_to(zeros, v.shape[:-1] + zeros.shape)) for k, v in fresh.items()
        }
        self._new_rows = np.zeros(0, dtype=np.int64)

    @staticmethod
    def _only(accel):
        return lambda y, ydot: accel(y, ydot)[0]

    def step(self) -> None:
        """Advance the simulation by one time step dt (in Python, whatever the engine)."""
        self._check_scene()
        s, d = self.state, self.dynamics
        self._prepare()
        # the step's force evaluation sees the walls at its end, where the predictor puts the bodies
        accel = d.force_function(s, (s.step + 1) * self.dt)
        extra = {k: d.pack(v) for k, v in s.extra.items()}
        y, ydot, extra, ev = self.integrator.step(
            d.pack(s.q), d.pack(s.qdot), extra, accel, self.dt, has_aux=True
        )
        q = d.unpack(y, s.q)
        qdot = d.unpack(ydot, s.qdot)
        s.extra = {k: d.unpack(v, s.extra[k]) for k, v in extra.items()}
        s.q, s.qdot = q, qdot
        s.history = ev.history
        self._last = ev.contacts
        s.step += 1
        # steps·dt rather than a running sum, so that a run split by save/load ends bit-identical
        s.time = s.step * self.dt
        guards.check_state(self)

    def _prepare(self) -> None:
        """Start the integrator (at the first step, or for bodies just added) and the energy reference."""
        if not self.state.extra or self._new_rows.size:
            self._start_integrator()
        if self._energy_reference is None:
            self._energy_reference = guards.energy_scale(self, self.dynamics.evaluate(self.state).contacts)

    def _advance(self, steps: int, stop: SourceClear | None = None) -> tuple[int, bool]:
        """Up to ``steps`` steps: in compiled runs where the engine can, else one `step` at a time.

        Returns the steps taken and whether ``stop`` (`SourceClear`) ended them early; its test is made
        after every step the run takes, inside the compiled run or here, with the same arithmetic."""
        if not compiled_path.handles(self.engine, self.integrator):
            for k in range(steps):
                self.step()
                self._measure_here()
                if self._stops_here(stop):
                    return k + 1, True
            return steps, False
        from dempoly.engines.compiled import Stop

        done = 0
        while done < steps:
            self._prepare()
            run = compiled_path.step_context(self, self._compiled_measures(), stop)
            outcome = self.engine.run_steps(steps - done, run)
            self._take(run, outcome)
            done += outcome.steps
            if outcome.stop == Stop.SOURCE_CLEAR:
                return done, True
            if outcome.stop == Stop.REBUILD:
                # the kernel placed the walls (engine.wall_world) at the time of the step it stopped at
                walls = self.engine.wall_world if self.model.moving_walls else None
                self.neighbour_list.candidates(run.qp[:, 0:2].copy(), walls)
            elif outcome.stop in (Stop.UNDEFINED_NORMAL, Stop.DEEP_OVERLAP):
                self.step()  # raises the named error (or, should the checks disagree, takes the step)
                done += 1
                self._measure_here()
                if self._stops_here(stop):
                    return done, True
            elif outcome.stop in (Stop.NON_FINITE, Stop.TOO_FAST, Stop.ENERGY):
                guards.check_state(self)  # raises the named error, or finds the energy within its bound
                self._measure_here()  # the kernel stopped before its measure and its test of this step
                if self._stops_here(stop):
                    return done, True
        return done, False

    def _stops_here(self, stop: SourceClear | None) -> bool:
        """Whether ``stop`` ends the run after this step (its test made in Python: a step not taken by the
        compiled run)."""
        s = self.state
        return stop is not None and stop.met(s.step, s.position, s.time)

    def _take(self, run, outcome) -> None:
        """Take the state of a compiled run (`StepContext` ``run``, advanced as `StepOutcome` says)."""
        self.dynamics.count(outcome.evaluations)
        if self._measures is not None:
            self._measures[1] += outcome.samples
        if outcome.contacts is not None:
            self._last = outcome.contacts
        if outcome.steps == 0:
            return
        s = self.state
        s.q, s.qdot = run.q, run.qdot
        s.extra = compiled_path.advanced_extra(self.integrator, run)
        s.history = outcome.history
        s.step += outcome.steps
        s.time = s.step * self.dt

    # -- the measures of a relaxation ---------------------------------------------------------------
    def _compiled_measures(self):
        """The kinetic-energy measures of `run_measuring` in the compiled engine's form, or None."""
        if self._measures is None:
            return None
        (every, members, inertia, out), taken = self._measures
        return compiled_path.sampling(every, self.model.mass, inertia, members, out[taken:])

    def _measure_here(self) -> None:
        """Take `run_measuring`'s measure of this step in Python (a step not taken by the compiled run)."""
        if self._measures is None:
            return
        (every, members, inertia, out), taken = self._measures
        if self.state.step % every == 0:
            out[taken] = self.engine.kinetic_energies(self.model.mass, inertia, self.state.qdot, members)
            self._measures[1] += 1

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
        if not is_whole_number(every, integral_floats=True) or every < 1:
            raise InvalidParameterError(f"every must be a whole number of steps >= 1, got {every!r}")
        every = int(every)
        first = self.state.step
        count = (first + int(steps)) // every - first // every
        m = self.model
        inertia = np.where(m.rotation & ~m.fixed, m.inertia, 0.0)
        self._measures = [(every, members, inertia, np.zeros((count, 2))), 0]
        try:
            self.run(steps=steps, progress=False)
            out, taken = self._measures[0][3], self._measures[1]
        finally:
            self._measures = None
        return out[:taken]

    def run(
        self,
        steps: int | None = None,
        until: float | None = None,
        observers: list[tuple[Observer, int]] | None = None,
        progress: bool | None = None,
        *,
        stop_when: SourceClear | None = None,
    ) -> Simulation:
        """Advance by ``steps`` steps, or until ``sim.time >= until`` (s).

        Parameters
        ----------
        observers : list of (callable, every)
            Called as ``fn(sim)`` after every ``every``-th step, besides those added with
            `add_observer` (`dempoly.simulation.observers`).
        progress : bool or None
            Show progress (`dempoly.progress.Reporter`: a tqdm bar on a terminal, a line every 30 s off
            one); None: for runs over 1000 steps.
        stop_when : SourceClear or None
            End the run early: after the first step, a multiple of its ``every``, at which no body is
            near its point (and the time is at least its ``not_before``), or after a step that is a
            multiple of its ``period`` (`dempoly.simulation.stops`). With the compiled engine the test is
            made inside its run of steps, which then does not return to Python until it holds. The run
            ends short of ``steps`` only for it (the caller reads ``sim.state.step``, or makes the test
            again with `SourceClear.clear`); the steps taken are those of a run without it, to the bit.
        """
        if (steps is None) == (until is None):
            raise InvalidParameterError("give exactly one of steps=N or until=t (s)")
        if steps is None:
            if not is_finite_number(until):
                raise InvalidParameterError(f"until must be a finite time in s, got {until!r}")
            if until < self.state.time:
                raise InvalidParameterError(
                    f"until = {until!r} s is earlier than the simulation's time, {self.state.time!r} s: "
                    "a run cannot go back; give a later time, or steps=N"
                )
            steps = max(0, math.ceil((until - self.state.time) / self.dt - 1e-9))
        if not is_whole_number(steps, integral_floats=True) or steps < 0:
            raise InvalidParameterError(f"steps must be a whole number >= 0, got {steps!r}")
        observing = self.observers + checked_observers(observers)
        if progress is not None and not isinstance(progress, bool):
            raise InvalidParameterError(f"progress must be True, False or None, got {progress!r}")
        if stop_when is not None and not isinstance(stop_when, SourceClear):
            raise InvalidParameterError(f"stop_when must be a SourceClear or None, got {stop_when!r}")
        period = stop_when.period if stop_when is not None else None
        self._check_scene()
        watch = Watch(observing, int(steps), progress, f"{self.engine_name} engine", self.dt)
        start = _time.perf_counter()
        try:
            remaining = int(steps)
            while remaining:
                chunk = watch.chunk(self.state.step, remaining)
                if period is not None:
                    chunk = min(chunk, period - self.state.step % period)
                done, stopped = self._advance(chunk, stop_when)
                remaining -= done
                watch.after(self, self.state.step, done)
                if stopped or (period is not None and self.state.step % period == 0):
                    break
        finally:
            self.wall_time += _time.perf_counter() - start
            watch.close()
        return self

    def add_observer(self, fn: Observer, every: int = 1) -> None:
        """Call ``fn(sim)`` after every ``every``-th step of every run."""
        self.observers += checked_observers([(fn, every)])

    # -- what a user reads --------------------------------------------------------------------------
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
            self._last = self.dynamics.evaluate(self.state).contacts
        return self._last.copy()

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

    def last_accelerations(self) -> NDArray:
        """(N, 3) accelerations (m/s², rad/s²) of the last step, from the integrator's history (what FIRE
        turns the velocities towards; `dempoly.heaps.relaxation`). Before the first step: zeros."""
        if not self.state.extra:
            return np.zeros_like(self.state.q)
        return self.integrator.last_accelerations(self.state.extra, self.dt)

    # -- save and load ------------------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write the scene, the state, the tangential springs and the settings to ``path`` (.npz).

        A versioned `dempoly.formats.io` file (format ``"dempoly-state"``; `dempoly.formats.statefile`): plain
        arrays and a JSON header, no pickle, written atomically. It holds exactly what the run uses (the
        simulation's own scene; see the class), and `Simulation.load` continues the run bit-identically.

        Raises
        ------
        SceneChangedError
            If ``sim.scene`` was changed behind the simulation's back (the file would not be the run).
        StateFileError
            If the file cannot be written (no such folder, a full disk); no partial file is left.
        """
        self._check_scene()
        return statefile.save(self, path)

    @classmethod
    def load(
        cls, path: str | Path, engine: str | None = None, skin: float | None | object = statefile.SAVED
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
        return statefile.load(cls, path, engine, skin)

    def restore(self, state: State, energy_reference: tuple[float, float] | None) -> None:
        """Continue from ``state`` (same bodies; its arrays taken, not copied) with ``energy_reference``
        ((reference energy, scale) in J, or None: taken anew): what `load` does with a file's state."""
        if state.q.shape != self.state.q.shape or state.qdot.shape != self.state.q.shape:
            raise InvalidParameterError(
                f"the state's shapes {state.q.shape} differ from {self.state.q.shape}"
            )
        self.state = state
        self._new_rows = np.zeros(0, dtype=np.int64)
        self._last = None
        self._energy_reference = energy_reference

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
        if not is_whole_number(index) or not -n <= index < n:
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

    def set_velocities(self, qdot: ArrayLike, *, dissipative: bool = False) -> None:
        """Set every body's (vx, vy, ω) at once (``qdot`` (N, 3) in m/s and rad/s; fixed bodies and locked
        angles must stay 0), as a relaxer does (`dempoly.heaps.relaxation.FIRE`).

        The energy check's reference is taken anew, unless ``dissipative``: the caller says the kinetic
        energy did not grow (FIRE's rule keeps |v| in mass-weighted coordinates or stops the bodies), and
        it is checked (to 1e-9 relative, the rounding of the rule's sums).

        Raises
        ------
        InvalidParameterError
            For a shape other than (N, 3), values that are not finite, a velocity of a fixed body or a
            turn of a locked angle, or ``dissipative`` with more kinetic energy than before.
        """
        qdot = np.asarray(qdot, dtype=float)
        m = self.model
        if qdot.shape != self.state.qdot.shape or not np.isfinite(qdot).all():
            raise InvalidParameterError(
                f"qdot must be finite ({m.n_bodies}, 3) values, got shape {qdot.shape}"
            )
        if np.any(qdot[m.fixed] != 0.0) or np.any(qdot[~m.rotation, 2] != 0.0):
            raise InvalidParameterError("a fixed body cannot move, a body with rotation=False cannot turn")
        old, before = self.state.qdot, self.kinetic_energy()
        self.state.qdot = qdot
        if not dissipative:
            self._energy_reference = None
        elif (after := self.kinetic_energy()) > before * (1.0 + 1e-9):
            self.state.qdot = old
            raise InvalidParameterError(
                f"dissipative: the kinetic energy would grow from {before:.6g} J to {after:.6g} J"
            )
