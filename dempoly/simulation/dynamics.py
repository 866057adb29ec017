"""What a simulation derives from its set of bodies, and the force evaluation of one step.

`Dynamics` owns the model (`dempoly.state.Model`), the engine, the neighbour list and which degrees of
freedom move; it evaluates the accelerations of the stages of docs/design.md §8 at given coordinates:

1. ``broad phase``: candidate pairs from the neighbour list (`dempoly.neighbours`), with the kinematic
   walls placed at the evaluation's time first;
2. ``narrow phase``: the engine's `narrow_phase` (which pairs overlap: area, force point, normal);
3. ``checks``: overlaps too deep or normals undefined raise `SimulationBlowUp`
   (`dempoly.simulation.guards.check_contacts`);
4. ``contact law``: the engine's `contact_law` (forces, torques, the tangential springs);
5. ``accelerations``: F/m + g and τ/I for the bodies that move (`dempoly.state.accelerations`).

A body added during a run (`Dynamics.add_body`) extends the model and the neighbour list in place: one
row appended to each array, instead of the model re-derived from every body of the scene.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from dempoly.neighbours import NeighbourList
from dempoly.scene import BodyRecord, Scene
from dempoly.simulation.guards import check_contacts, check_wall_speed
from dempoly.simulation.settings import Settings
from dempoly.state import State, accelerations

__all__ = ["Dynamics"]


class Dynamics:
    """The model, engine, neighbour list and packing of a simulation's bodies (see the module docstring).

    Parameters
    ----------
    scene : Scene
        The simulation's own scene (its bodies and walls).
    engine_class : type
        The engine to run (`dempoly.engines.get_engine`).
    settings : Settings
        The simulation's settings (``shortcuts``, ``neighbours``, ``skin``, ``threads``, ...).
    integrator : Gear6, Verlet or an integrator of the user's
        The simulation's integrator (the compiled path's constants name it).

    Attributes
    ----------
    model : Model
    engine : Engine
    neighbour_list : NeighbourList
    friction, rotation, has_gravity : bool
        Whether the tangential springs, the torques and gravity are computed (all True without
        ``shortcuts``).
    trans, rot : (T,), (R,) int
        The bodies whose position, and whose angle, move.
    energy_checked : bool
        Whether the energy bound applies (not with kinematic walls: they do work on the bodies).
    evaluations : int
        Force evaluations made so far.
    """

    def __init__(self, scene: Scene, engine_class: type, settings: Settings, integrator) -> None:
        self.settings = settings
        self.integrator = integrator
        self.engine_class = engine_class
        self.walls = list(scene.walls)
        self.evaluations = 0
        self.model = scene.model()
        self.neighbour_list = self._neighbour_list()
        self._derive()

    def _neighbour_list(self) -> NeighbourList:
        m, s = self.model, self.settings
        method = "all" if (s.shortcuts and m.n_bodies <= 2) else s.neighbours
        return NeighbourList(m.radius, m.fixed, self.walls, s.skin, method, moving=m.wall_moves)

    def _derive(self) -> None:
        """Everything else that depends on the set of bodies (after the model changed)."""
        m, shortcuts = self.model, self.settings.shortcuts
        self.engine = self.engine_class(m, threads=self.settings.threads)
        self.friction = m.params.friction or not shortcuts
        self.has_gravity = bool(np.any(m.gravity != 0.0)) or not shortcuts
        if shortcuts:
            self.trans = np.flatnonzero(~m.fixed)
            self.rot = np.flatnonzero(m.rotation & ~m.fixed)
        else:
            self.trans = self.rot = np.arange(m.n_bodies)
        self.rotation = self.rot.size > 0 or not shortcuts
        # the flat indices into (..., N·3) of the coordinates that move: x, y of the movable bodies,
        # then the angles of the rotating ones; an integrator's vectors hold them in this order
        self.moving = np.concatenate([(3 * self.trans[:, None] + np.arange(2)).ravel(), 3 * self.rot + 2])
        self.energy_checked = math.isfinite(self.settings.energy_growth) and not m.moving_walls
        self.inv_mass = m.inv_mass
        self.inv_inertia = m.inv_inertia
        self.smallest_radius = float(np.min(m.radius))
        self.gravity = np.where(m.fixed[:, None], 0.0, m.gravity[None, :])
        check_wall_speed(m, self.settings.dt, self.smallest_radius)
        self.compiled = None  # the compiled path's constants, made when first asked (`compiled_constants`)

    def add_body(self, record: BodyRecord) -> None:
        """Append ``record`` to the model and the neighbour list (in place: one row each, no re-derivation
        from the scene); the engine and the packing follow."""
        m = self.model
        n, width = m.vertices.shape[:2]
        k = len(record.vertices)
        vertices = np.empty((n + 1, max(width, k), 2))
        vertices[:n, :width] = m.vertices
        vertices[:n, width:] = m.vertices[:, -1:]  # padding repeats the last vertex (`pad_polygons`)
        vertices[n, :k] = record.vertices
        vertices[n, k:] = record.vertices[-1]
        self.model = replace(
            m, vertices=vertices, counts=np.append(m.counts, np.int64(k)),
            mass=np.append(m.mass, record.mass),
            inertia=np.append(m.inertia, record.inertia), area=np.append(m.area, record.area),
            radius=np.append(m.radius, record.radius), fixed=np.append(m.fixed, record.fixed),
            rotation=np.append(m.rotation, record.rotation),
        )  # fmt: skip
        nl = self.neighbour_list
        if nl.method == "all" and self.settings.shortcuts and n + 1 > 2:
            self.neighbour_list = self._neighbour_list()  # a third body: the search starts
        else:
            nl.add_body(record.radius, record.fixed, skin=self.settings.skin)
        self._derive()

    # -- packing of the degrees of freedom that move ------------------------------------------------
    # The integrator sees only the coordinates that move; both directions are one gather or scatter
    # with the flat indices `moving` into (..., N·3).
    def pack(self, a: NDArray) -> NDArray:
        return a.reshape(a.shape[:-2] + (-1,))[..., self.moving]

    def unpack(self, y: NDArray, template: NDArray) -> NDArray:
        out = template.copy()
        out.reshape(out.shape[:-2] + (-1,))[..., self.moving] = y
        return out

    # -- the stages of one force evaluation ---------------------------------------------------------
    def broad_phase(self, q: NDArray, t: float):
        """Candidate pairs at ``q``; with kinematic walls, the walls placed at time ``t`` (s) first."""
        if not self.model.moving_walls:
            return self.neighbour_list.candidates(q[:, 0:2])
        self.engine.move_walls(t)
        return self.neighbour_list.candidates(q[:, 0:2], self.engine.wall_world)

    def force_function(self, state: State, t: float, only: NDArray | None = None):
        """The packed force function ``accel(y, ydot) -> (packed accelerations, Evaluation)`` of the step
        that ends at time ``t`` (s), from ``state`` (its springs, its coordinates as the template).

        ``only`` (N,) bool: evaluate the contacts of these bodies alone (the start of bodies just added,
        whose forces come from their own contacts; the others' accelerations are then partial).
        """
        dt, step = self.settings.dt, state.step + 1  # the step being computed

        def accel(y: NDArray, ydot: NDArray):
            q = self.unpack(y, state.q)
            qdot = self.unpack(ydot, state.qdot)
            self.evaluations += 1
            candidates = self.broad_phase(q, t)  # 1. broad phase (and the kinematic walls placed)
            if only is not None:
                candidates = candidates.involving(only)
            geometry = self.engine.narrow_phase(q, candidates)  # 2. narrow phase
            check_contacts(geometry, self.model.area, step, self.settings.max_overlap_fraction)  # 3.
            ev = self.engine.contact_law(  # 4. contact law
                geometry, q, qdot, state.history, dt, friction=self.friction, rotation=self.rotation
            )
            a = np.empty_like(q)  # 5. accelerations
            a[:, 0], a[:, 1], a[:, 2] = accelerations(
                ev.force[:, 0], ev.force[:, 1], ev.torque, self.inv_mass, self.inv_inertia,
                self.gravity[:, 0], self.gravity[:, 1], self.has_gravity, self.rotation,
            )  # fmt: skip
            return self.pack(a), ev

        return accel

    def count(self, evaluations: int) -> None:
        """Count force evaluations made elsewhere (the compiled engine's run of steps)."""
        self.evaluations += int(evaluations)

    def evaluate(self, state: State):
        """A force evaluation at ``state`` that changes nothing (the springs are not advanced)."""
        self.evaluations += 1
        t = state.step * self.settings.dt
        return self.engine.evaluate(
            state.q, state.qdot, self.broad_phase(state.q, t), state.history, self.settings.dt,
            friction=self.friction, rotation=self.rotation,
        )  # fmt: skip

    def compiled_constants(self):
        """The compiled path's constants and work arrays for these bodies (made once per set of bodies;
        `dempoly.engines.compiled_path.constants`)."""
        if self.compiled is None:
            from dempoly.engines.compiled_path import constants

            self.compiled = constants(self)
        return self.compiled
