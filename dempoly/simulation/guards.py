"""The guards of a run and the advice on dt: what raises `SimulationBlowUp` or `TimeStepError`, and why.

Each guard is a function of what it looks at (the contacts, the state, the scene); their tests are the
scalar stages of `dempoly.guards`, which the compiled engine's run of steps applies too (it returns to
Python, which calls these again and raises the named error with the step, the bodies and what to
change). `dt_advice` and `check_dt` hold the time-step rules of docs/design.md §5.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from dempoly.contact import contact_mass
from dempoly.engines.base import Contacts
from dempoly.errors import (
    InitialOverlapWarning,
    InvalidParameterError,
    SimulationBlowUp,
    TimeStepError,
    TimeStepWarning,
)
from dempoly.guards import overlap_fraction, partner_areas, too_deep, too_fast
from dempoly.scene import (
    DT_SAFE_FRACTION,
    DT_UNSTABLE_FRACTION,
    Scene,
    collision_time,
    damping_ratio,
    stable_dt,
    suggest_dt,
)
from dempoly.state import Model, State
from dempoly.tether import tether_energy, tether_period
from dempoly.walls import wall_speed_bound

__all__ = [
    "INITIAL_OVERLAP_WARNING",
    "check_contacts",
    "check_dt",
    "check_tether_dt",
    "check_state",
    "check_wall_speed",
    "dt_advice",
    "pair_name",
    "warn_initial_overlap",
]

# An initial overlap above this fraction of the smaller polygon's area warns before the first step
# (InitialOverlapWarning): a 1 mm 12-gon resting on the floor overlaps by ~1e-5 of its area (A = m g l / Y),
# one under the 34 rows of a paper-scale heap by ~3e-4; 1 % pushes two 1 mm squares apart at 0.2 m/s
# (9.2 %: 1.9 m/s; measured).
INITIAL_OVERLAP_WARNING = 0.01


def pair_name(c: Contacts, k: int) -> str:
    """'bodies 3 and 7' or 'body 3 and wall 0' for contact k."""
    if c.wall[k] >= 0:
        return f"body {c.i[k]} and wall {c.wall[k]}"
    return f"bodies {c.i[k]} and {c.j[k]}"


def check_wall_speed(model: Model, dt: float, smallest_radius: float) -> None:
    """A kinematic wall that moves more than a quarter of the smallest radius in one step could pass
    through a body between two force evaluations (the bodies' own check, `check_state`)."""
    if not model.moving_walls:
        return
    speed = wall_speed_bound(model.wall_frame, model.wall_velocity, model.wall_omega)
    w = int(np.argmax(speed))
    if speed[w] * dt > 0.25 * smallest_radius:
        raise InvalidParameterError(
            f"wall {w} moves up to {speed[w] * dt:.3g} m per step (|v| + |ω|·reach = {speed[w]:.3g} "
            f"m/s), more than a quarter of the smallest body's radius ({smallest_radius:.3g} m): "
            f"contacts would be missed. Reduce dt (now {dt:.3g} s) or the wall's speed."
        )


def check_dt(scene: Scene, dt: float, integrator, dt_check: str, stacklevel: int = 4) -> None:
    """Warn above DT_SAFE_FRACTION of t_c or half the damped stability limit (`stable_dt`); refuse
    above DT_UNSTABLE_FRACTION of t_c or the limit itself (see dempoly.scene)."""
    if dt_check == "ignore":
        return
    t_c = collision_time(scene)
    if not math.isfinite(t_c):
        return  # nothing moves
    limit = stable_dt(scene, integrator)
    if not dt > min(DT_SAFE_FRACTION * t_c, 0.5 * limit):
        return
    suggested = suggest_dt(scene, integrator=integrator)
    message = (
        f"dt = {dt:.3g} s is above min({DT_SAFE_FRACTION:.3g} t_c, half the stability limit) "
        f"= {min(DT_SAFE_FRACTION * t_c, 0.5 * limit):.3g} s (stiffest collision time "
        f"t_c = {t_c:.3g} s, damping ratio {damping_ratio(scene):.3g}); use "
        f"dempoly.suggest_dt(scene) = {suggested:.3g} s or smaller"
    )
    if dt > min(DT_UNSTABLE_FRACTION * t_c, limit):
        # Beyond the integrator's linear stability a resting contact starts to bounce, and the
        # energy it gains can stay too small to notice: refuse rather than compute nonsense.
        raise TimeStepError(
            f"{message}. Above {min(DT_UNSTABLE_FRACTION * t_c, limit):.3g} s a resting contact is "
            f"unstable ({integrator.name}'s limit for this damping is {limit:.3g} s); pass "
            "dt_check='ignore' to run anyway"
        )
    if dt_check == "raise":
        raise TimeStepError(message)
    warnings.warn(message, TimeStepWarning, stacklevel=stacklevel)


def check_tether_dt(model: Model, dt: float, integrator, dt_check: str, stacklevel: int = 4) -> None:
    """Refuse a dt beyond the integrator's stability limit for a tether, warn above half of it.

    A tether on a body of mass m (moment of inertia I on φ) is the oscillator of `stable_dt` with
    ω₀ = √(k/m) and ζ = c/(2√(k m)) (`dempoly.tether.tether_period`): stable up to
    ω₀ dt = `dempoly.integrators.stable_step`.
    """
    from dempoly.integrators import stable_step

    if dt_check == "ignore":
        return
    m = model
    worst, limit = None, math.inf
    for t in set(zip(m.tether_body.tolist(), m.tether_k.tolist(), m.tether_c.tolist(),
                     m.tether_dofs[:, 2].tolist(), strict=True)):  # fmt: skip
        body, k, c, angle = t
        omega, zeta = tether_period(k, c, float(m.inertia[body] if angle else m.mass[body]))
        here = stable_step(integrator, zeta) / omega
        if here < limit:
            worst, limit = t, here
    if not dt > 0.5 * limit:
        return
    message = (
        f"dt = {dt:.3g} s is above half the stability limit {limit:.3g} s of the tether on body "
        f"{worst[0]} (k = {worst[1]:.3g}, c = {worst[2]:.3g}; {integrator.name}): reduce dt to "
        f"{0.25 * limit:.3g} s or soften the tether"
    )
    if dt > limit or dt_check == "raise":
        raise TimeStepError(f"{message}; pass dt_check='ignore' to run anyway")
    warnings.warn(message, TimeStepWarning, stacklevel=stacklevel)


def dt_advice(scene: Scene, dt: float, integrator) -> str:
    """What dt to try after a blow-up: suggest_dt if it is smaller, else half the present dt."""
    try:
        suggested = suggest_dt(scene, integrator=integrator)
    except InvalidParameterError:
        suggested = math.inf
    if suggested < dt:
        return f"Reduce dt (now {dt:.3g} s) to suggest_dt(scene) = {suggested:.3g} s."
    return (
        f"Reduce dt (now {dt:.3g} s, suggest_dt gives {suggested:.3g} s) to "
        f"{0.5 * dt:.3g} s or less, or check the input (initial overlaps, speeds)."
    )


def check_contacts(c, area: np.ndarray, step: int, max_overlap_fraction: float) -> None:
    """Normals undefined or overlaps deeper than ``max_overlap_fraction`` of the smaller polygon's area
    (``area`` (N,) m², the bodies') raise SimulationBlowUp at ``step``, the step being computed."""
    if len(c) == 0:
        return
    # one pass over the normals in the usual case; the offending contact is looked for only on failure
    undefined = np.zeros(0, dtype=np.int64)
    if not np.isfinite(c.normal).all():
        undefined = np.flatnonzero(~np.isfinite(c.normal).all(axis=1))
    if undefined.size:
        k = undefined[0]
        raise SimulationBlowUp(
            f"step {step}: {pair_name(c, k)} overlap concentrically, so the "
            "contact normal is undefined (docs/design.md §3); the overlap is too deep to mean anything. "
            "Reduce dt or the impact speed, or increase Y.",
            step=step,
            bodies=(int(c.i[k]), int(c.partner[k])),
            cause="undefined-normal",
        )
    area_i, area_j = area[c.i], partner_areas(area, c.j)
    ratio = overlap_fraction(c.area, area_i, area_j)
    k = int(np.argmax(ratio))
    if too_deep(c.area[k], area_i[k], area_j[k], max_overlap_fraction):
        raise SimulationBlowUp(
            f"step {step}: the overlap of {pair_name(c, k)} is "
            f"{ratio[k]:.1%} of the smaller polygon (limit {max_overlap_fraction:.1%}): too deep "
            "to mean anything. Reduce dt or the impact speed, increase Y, or raise max_overlap_fraction.",
            step=step,
            bodies=(int(c.i[k]), int(c.partner[k])),
            cause="overlap",
        )


def check_state(sim) -> None:
    """Non-finite coordinates, a body faster than a quarter of the smallest radius per step, and (every
    16 steps, where it is checked) mechanical energy above its bound raise SimulationBlowUp."""
    s: State = sim.state
    dt = sim.dt
    smallest = sim.dynamics.smallest_radius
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
            f"(now {dt:.3g} s; suggest_dt gives a safe value) or check the input.",
            step=s.step,
            bodies=bodies,
            cause="non-finite",
        )
    # A body that moves more than a quarter of the smallest bounding radius in one step can pass
    # through a thin partner between two force evaluations (tunnelling): contacts would be missed.
    speed2 = s.qdot[:, 0] ** 2 + s.qdot[:, 1] ** 2
    fastest = int(np.argmax(speed2)) if speed2.size else 0
    quarter_radius2 = (0.25 * smallest) ** 2
    if speed2.size and too_fast(s.qdot[fastest, 0], s.qdot[fastest, 1], dt, quarter_radius2):
        raise SimulationBlowUp(
            f"step {s.step}: body {fastest} moves {np.sqrt(speed2[fastest]) * dt:.3g} m per step, "
            f"more than a quarter of the smallest body's radius ({smallest:.3g} m): "
            f"contacts would be missed. Reduce dt (now {dt:.3g} s) or the speeds.",
            step=s.step,
            bodies=(fastest,),
            cause="speed",
        )
    if s.step % 16 == 0 and sim.dynamics.energy_checked:
        e0, scale = sim.energy_reference
        e = sim.kinetic_energy() + sim.potential_energy()
        growth = sim.settings.energy_growth
        if e - e0 > growth * scale:
            v2 = np.sum(s.qdot[:, 0:2] ** 2, axis=1)
            bodies = tuple(int(b) for b in np.argsort(v2)[::-1][:5])
            raise SimulationBlowUp(
                f"step {s.step}: mechanical energy grew from {e0:.4g} J to {e:.4g} J beyond its "
                f"sources (gravity, initial overlaps; allowed growth {growth} × "
                f"{scale:.3g} J); fastest bodies {bodies}. "
                f"{dt_advice(sim.scene, dt, sim.integrator)}",
                step=s.step,
                bodies=bodies,
                cause="energy",
            )


def energy_scale(sim, contacts: Contacts) -> tuple[float, float]:
    """(reference energy, scale) for the energy check, taken at the start or after a change.

    Overlaps present at that moment (``contacts``, evaluated at the current state) store elastic energy
    that may turn into motion: it is bounded by Σ F_n·δ with the depth δ ≤ sqrt(2 A) of a shallow
    overlap (flat: δ = A/s ≤ sqrt(A); corner: A = δ² tan(α/2)), and counted as a source.
    """
    m = sim.model
    movable = ~m.fixed
    ke = sim.kinetic_energy()
    c = contacts
    stored = float(np.sum(np.maximum(c.fn, 0.0) * np.sqrt(2.0 * c.area)))
    if sim.state.step == 0 and len(c):
        warn_initial_overlap(m, c)
    # a stretched tether's elastic energy can turn into motion too (dempoly.tether): a source
    stored += tether_energy(m.tether_body, m.tether_anchor, m.tether_k, m.tether_dofs, sim.state.q)
    weight = float(np.sum(m.mass[movable])) * float(np.hypot(*m.gravity))
    scale = max(ke, weight * float(np.mean(m.radius)), stored, 1e-300)
    return ke + sim.potential_energy() + stored, scale


def warn_initial_overlap(model: Model, c: Contacts, stacklevel: int = 4) -> None:
    """Warn when a pair starts overlapping by more than INITIAL_OVERLAP_WARNING of the smaller polygon."""
    ratio = overlap_fraction(c.area, model.area[c.i], partner_areas(model.area, c.j))
    k = int(np.argmax(ratio))
    if ratio[k] <= INITIAL_OVERLAP_WARNING:
        return
    m = model.mass
    m_red = contact_mass(m[c.i[k]], m[max(c.j[k], 0)], c.j[k] < 0)
    # the stored energy is at most F_n·δ with δ ≤ sqrt(2 A) (see energy_scale)
    energy = max(float(c.fn[k]), 0.0) * math.sqrt(2.0 * float(c.area[k]))
    speed = math.sqrt(2.0 * energy / m_red) if math.isfinite(m_red) and m_red > 0 else math.inf
    warnings.warn(
        f"{pair_name(c, k)} start overlapping by {ratio[k]:.1%} of the smaller polygon (of "
        f"{int(np.sum(ratio > INITIAL_OVERLAP_WARNING))} pair(s) above {INITIAL_OVERLAP_WARNING:.0%}): "
        f"the elastic energy stored, up to {energy:.3g} J, can push them apart at up to {speed:.3g} m/s. "
        "Separate the bodies if the overlap is not intended",
        InitialOverlapWarning,
        stacklevel=stacklevel,
    )
