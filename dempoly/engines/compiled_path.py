"""The marshalling of the compiled path: a simulation's state and settings in and out of the compiled engine.

`Simulation` hands whole runs of steps to `dempoly.engines.compiled.CompiledEngine.run_steps`; this
module is what it knows of that engine's form: `step_context` builds the `StepContext` (the state
copied, the constants of the bodies made once per set of bodies by `constants`), `advanced_extra` gives
the integrator history of the advanced state in the simulation's form, `sampling` gives a relaxation's
measures the engine's form. The loop that calls them, and redoes in Python a step the kernel stopped at, is
`Simulation`'s (`dempoly.simulation.facade`).
"""

from __future__ import annotations

import numpy as np

from dempoly.integrators import Gear6, Verlet

__all__ = ["advanced_extra", "constants", "handles", "sampling", "step_context"]

_NO_WALL_REFERENCE = np.zeros((0, 3, 2))


def handles(engine, integrator) -> bool:
    """Whether whole runs of steps can go to ``engine`` (the compiled engine, a built-in integrator)."""
    return hasattr(engine, "run_steps") and type(integrator) in (Gear6, Verlet)


def constants(dynamics) -> dict:
    """What a compiled run needs that changes only with the set of bodies (`dempoly.simulation.dynamics`),
    and its work arrays: made once rather than at every call (a relaxation calls `run` every few steps)."""
    m, nl, integrator = dynamics.model, dynamics.neighbour_list, dynamics.integrator
    n = m.n_bodies
    move = np.zeros(3 * n, dtype=bool)
    move[dynamics.moving] = True
    return dict(
        gear=isinstance(integrator, Gear6),
        corrector=np.ascontiguousarray(getattr(integrator, "corrector", np.zeros(6)), dtype=float),
        move=move.reshape(n, 3), inv_mass=np.ascontiguousarray(dynamics.inv_mass, dtype=float),
        inv_inertia=np.ascontiguousarray(dynamics.inv_inertia, dtype=float),
        gravity=np.ascontiguousarray(dynamics.gravity, dtype=float), has_gravity=dynamics.has_gravity,
        rotation=dynamics.rotation, body_area=np.ascontiguousarray(m.area, dtype=float),
        half_skin2=(0.5 * nl.skin) ** 2, check_list=nl.method != "all", friction=dynamics.friction,
        quarter_radius2=(0.25 * dynamics.smallest_radius) ** 2,
        accel=np.empty((n, 3)), predicted=np.empty((6, n, 3)), qp=np.empty((n, 3)), vp=np.empty((n, 3)),
    )  # fmt: skip


def step_context(sim, measures=None, source=None):
    """The `StepContext` of a compiled run of ``sim`` (a `Simulation`; its state copied, not shared).

    ``measures``: the `Sampling` of a `Simulation.run_measuring` under way, or None. ``source``: the
    `dempoly.simulation.SourceClear` that ends the run, or None.
    """
    from dempoly.engines.compiled import StepContext

    s, dynamics, settings = sim.state, sim.dynamics, sim.settings
    extra = np.zeros((4,) + s.q.shape)
    if isinstance(sim.integrator, Gear6):
        extra[:] = s.extra["gear_r2_r5"]
    else:
        extra[0] = s.extra["verlet_accel"]
    e0, scale = sim.energy_reference
    nl = dynamics.neighbour_list
    if nl.built is None or nl.reference is None:
        dynamics.broad_phase(s.q, s.step * settings.dt)
    moving = dynamics.model.moving_walls and nl.method != "all"
    checked = dynamics.energy_checked
    return StepContext(
        **dynamics.compiled_constants(),
        q=np.array(s.q, dtype=float), qdot=np.array(s.qdot, dtype=float), extra=extra,
        candidates=nl.built, reference=np.ascontiguousarray(nl.reference, dtype=float),
        history=s.history, first_step=s.step, dt=settings.dt, max_overlap=settings.max_overlap_fraction,
        energy_check=checked, e0=float(e0), allowed=float(settings.energy_growth * scale) if checked else 0.0,
        moving_walls=dynamics.model.moving_walls,
        wall_reference=nl.wall_reference if moving else _NO_WALL_REFERENCE,
        sampling=measures, source=source,
    )  # fmt: skip


def sampling(every: int, mass, inertia, members, out):
    """A relaxation's measures in the compiled engine's form (`dempoly.engines.compiled.Sampling`)."""
    from dempoly.engines.compiled import Sampling

    return Sampling(every, mass, inertia, members, out)


def advanced_extra(integrator, run) -> dict:
    """The integrator history (``State.extra``) of a compiled run ``run`` after its steps."""
    if isinstance(integrator, Gear6):
        return {"gear_r2_r5": run.extra}
    return {"verlet_accel": run.extra[0].copy()}
