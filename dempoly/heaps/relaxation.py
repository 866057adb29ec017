"""Relaxing a heap to rest: the paper's dynamic relaxation, or FIRE (Bitzek et al. 2006) as an option.

Relaxation ends when the kinetic energy per particle — translational *and* rotational — averaged over a
window longer than the heap's slowest vibration falls below ``relax_energy``·m·g·d (m the particle
mass, d the lattice spacing), or when the cap on the simulated relaxation time has passed; which of the
two happened is recorded. A window average and not a single reading, because a heap vibrating in one
collective mode passes through states of almost zero kinetic energy twice a period. Rotational energy
counts because a frictionless 12-gon rocking on a face is hardly damped (the rocking moves the force
point along the face, not the faces into each other) and still moves the forces around: at base 50
the rotational energy of h1 at μ = 0 was measured 26 times the translational one when the
translational one had gone.

``relaxer="dynamic"`` (the paper, §4: "the whole structure is built up and relaxed simultaneously")
integrates the equations of motion with their damping and nothing else. ``relaxer="fire"`` applies
the Fast Inertial Relaxation Engine's velocity rule between short runs of steps: the velocities are
turned towards the forces, v ← (1 − α) v + α |v| F̂ (in mass-weighted coordinates, so that
translation and rotation mix in J^½), α shrinks while the power P = F·v stays positive, and every
velocity is set to zero when P turns negative (the heap has passed a minimum of its energy). The time
step is not adapted (FIRE's dt rule), because the Gear history is scaled by dt. At μ = 0 the static
state is a minimum of the elastic and gravitational energy and FIRE reaches the one the damped
dynamics reaches; at μ > 0 the static state depends on the path (which contacts stick where), and
FIRE's path is not the paper's: a departure from the paper's protocol, for exploration only.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from dempoly.heaps.params import GRAVITY, SPACING
from dempoly.scene import collision_time
from dempoly.simulation import Simulation

__all__ = ["relax", "continue_relaxation", "window_steps", "kinetic_energies", "Progress", "FIRE"]


def window_steps(sim: Simulation, rows: float) -> int:
    """Steps in two periods of the slowest vertical vibration of a column of ``rows`` particles.

    A chain of n springs k and masses m, fixed at one end, vibrates slowest at ω₁ = ω₀·π/(2n),
    ω₀ = sqrt(k/m); with t_c = π·sqrt(m/(2k)) (`dempoly.collision_time`) two periods are
    8n/ω₀ = 8n·√2·t_c/π. Never fewer than 1000 steps.
    """
    t_c = collision_time(sim.scene)
    return max(1000, math.ceil(8.0 * max(rows, 1.0) * math.sqrt(2.0) * t_c / math.pi / sim.dt))


def kinetic_energies(sim: Simulation, movable: NDArray) -> tuple[float, float]:
    """Mean translational and rotational kinetic energy (J) per particle of ``movable``."""
    m = sim.model
    inertia = np.where(m.rotation & ~m.fixed, m.inertia, 0.0)
    trans, rot = sim.engine.kinetic_energies(m.mass, inertia, sim.state.qdot, np.asarray(movable, dtype=bool))
    return float(trans), float(rot)


class Progress:
    """Progress over simulated steps (`dempoly.progress.Reporter`) unless ``enabled`` is False.

    None: a tqdm bar on a terminal, a line at a steady interval off one; True: a bar always;
    ``"lines"``: lines at a steady interval, also on a terminal (an ensemble's workers: their bars would
    draw over each other).
    """

    def __init__(self, enabled: bool | str | None, total: int, desc: str, dt: float | None = None) -> None:
        from dempoly.progress import Reporter

        terminal = False if enabled == "lines" else (enabled or None)
        self.bar = None if enabled is False else Reporter(total, desc, dt=dt, terminal=terminal)

    def update(self, steps: int, **info) -> None:
        if self.bar is not None:
            self.bar.update(steps, **info)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


class FIRE:
    """FIRE's velocity rule (Bitzek et al., PRL 97, 170201, 2006), applied every ``every`` steps.

    The constants are the paper's: N_min = 5, f_α = 0.99, α_start = 0.1 (counted in applications of
    the rule, not in steps). ``state`` (α and the count of positive-power applications) is what a
    checkpoint keeps.
    """

    N_MIN = 5
    F_ALPHA = 0.99
    ALPHA_START = 0.1

    def __init__(self, every: int = 10, state: dict | None = None) -> None:
        self.every = int(every)
        self.state = dict(state) if state else {"alpha": self.ALPHA_START, "positive": 0, "resets": 0}

    def apply(self, sim: Simulation, movable: NDArray) -> None:
        """Turn the velocities of ``movable`` towards the forces, or stop them (P ≤ 0)."""
        m = sim.model
        accel = sim.last_accelerations()
        turn = movable & m.rotation
        root_m = np.sqrt(np.where(movable, m.mass, 0.0))[:, None]
        root_i = np.sqrt(np.where(turn, m.inertia, 0.0))
        v = sim.state.qdot
        u = np.concatenate([(root_m * v[:, 0:2]).ravel(), root_i * v[:, 2]])  # √M v
        g = np.concatenate([(root_m * accel[:, 0:2]).ravel(), root_i * accel[:, 2]])  # F/√M = √M a
        power = float(u @ g)
        s = self.state
        if power <= 0.0:
            sim.set_velocities(np.where(movable[:, None], 0.0, v), dissipative=True)
            s.update(alpha=self.ALPHA_START, positive=0, resets=s["resets"] + 1)
            return
        norm_g = float(np.sqrt(g @ g))
        if norm_g > 0.0:
            mixed = (1.0 - s["alpha"]) * u + s["alpha"] * float(np.sqrt(u @ u)) / norm_g * g
            n = m.n_bodies
            new = v.copy()
            with np.errstate(divide="ignore", invalid="ignore"):
                new[:, 0:2] = np.where(movable[:, None], mixed[: 2 * n].reshape(n, 2) / root_m, v[:, 0:2])
                new[:, 2] = np.where(turn, mixed[2 * n :] / np.where(turn, root_i, 1.0), v[:, 2])
            sim.set_velocities(new, dissipative=True)  # |√M v| kept: the kinetic energy does not grow
        s["positive"] += 1
        if s["positive"] > self.N_MIN:
            s["alpha"] *= self.F_ALPHA


def relax(
    sim: Simulation,
    movable: Callable[[], NDArray],
    *,
    rows: float,
    relax_energy: float,
    max_relax_time: float,
    relaxer: str = "dynamic",
    bar: Progress | None = None,
    start_time: float | None = None,
    fire_state: dict | None = None,
    on_window: Callable[[dict], None] | None = None,
) -> dict:
    """Run until the window-mean kinetic energy (translational + rotational) per particle is below
    the threshold, or the cap.

    Parameters
    ----------
    sim : Simulation
    movable : callable () -> (N,) bool
        The particles whose kinetic energy counts (re-evaluated each window).
    rows : float
        Height of the heap in lattice rows, for the window length (`window_steps`).
    relax_energy : float
        Threshold as a fraction of m·g·d (particle mass, gravity, lattice spacing).
    max_relax_time : float
        Cap on the simulated relaxation time in s, counted from ``start_time`` (default: now).
    relaxer : {"dynamic", "fire"}
        See the module docstring.
    fire_state, on_window
        For checkpoints: FIRE's state to resume with, and a callable given, after each window,
        ``{"relax_start": start_time, "fire": FIRE's state}``.

    Returns
    -------
    dict with the criterion in words, ``reached``, the energies (J) of the last window, the
    threshold (J), the window (steps), the relaxation time (s) and the relaxer.
    """
    m_particle = float(np.min(sim.model.mass[~sim.model.fixed]))
    threshold = relax_energy * m_particle * GRAVITY * SPACING
    window = window_steps(sim, rows)
    start = sim.time if start_time is None else float(start_time)
    fire = FIRE(state=fire_state) if relaxer == "fire" else None
    # the energy is sampled 100 times a window (inside the compiled run; with FIRE each sample ends one)
    every = fire.every if fire is not None else max(10, window // 100)
    samples: list[tuple[float, float]] = []
    mask = movable()

    def sample(s: Simulation) -> None:
        samples.append(kinetic_energies(s, mask))
        fire.apply(s, mask)

    trans = rot = math.inf
    reached = False
    while True:
        samples.clear()
        mask = movable()
        if fire is None:  # measured inside the compiled run of steps: one call a window
            samples = sim.run_measuring(window, every, mask).tolist()
        else:  # FIRE turns the velocities between runs of ``every`` steps
            sim.run(steps=window, observers=[(sample, every)], progress=False)
        trans = float(np.mean([a for a, _ in samples]))
        rot = float(np.mean([b for _, b in samples]))
        if bar is not None:
            bar.update(window, KE=f"{trans + rot:.1e} J", goal=f"{threshold:.1e} J")
        if trans + rot < threshold:
            reached = True
            break
        if sim.time - start >= max_relax_time:
            break
        if on_window is not None:  # only between windows: a run resumed here takes the next one
            on_window({"relax_start": start, "fire": None if fire is None else dict(fire.state)})
    return {
        "criterion": (
            f"mean kinetic energy (translational + rotational) per particle over {window} steps "
            f"< {relax_energy:g}·m·g·d = {threshold:.3g} J, or {max_relax_time:g} s of relaxation"
        ),
        "counts": "translational and rotational kinetic energy",
        "relaxer": relaxer,
        "reached": reached,
        "threshold_J": threshold,
        "kinetic_energy_per_particle_J": trans + rot,
        "translational_energy_per_particle_J": trans,
        "rotational_energy_per_particle_J": rot,
        "window_steps": window,
        "rows": rows,
        "relaxation_time_s": sim.time - start,
        "fire": None if fire is None else dict(fire.state),
    }


def continue_relaxation(heap, max_relax_time: float, relax_energy: float | None = None):
    """Relax a built (or reloaded, `dempoly.heaps.load`) heap further, for up to ``max_relax_time`` s.

    Stops as soon as the heap's criterion (or ``relax_energy``) is met, as `relax` does; the heap's
    ``relaxation`` record then describes the whole relaxation (its time is the sum) and its
    ``wall_time_s`` grows by the time spent here.
    """
    import time

    from dempoly.heaps.shape import heap_members

    start = time.perf_counter()
    energy = heap.params.relax_energy if relax_energy is None else relax_energy
    rows = heap.relaxation.get("rows", math.ceil(heap.base / 3))
    before = heap.relaxation.get("relaxation_time_s", 0.0)
    record = relax(
        heap.sim,
        lambda: heap_members(heap.sim),
        rows=rows,
        relax_energy=energy,
        max_relax_time=max_relax_time,
        relaxer=heap.params.relaxer,
    )
    record["relaxation_time_s"] += before
    record["continued_for_s"] = record["relaxation_time_s"] - before
    heap.relaxation = record
    heap.wall_time_s += time.perf_counter() - start
    return heap
