"""Head-on collisions simulated with dempoly, measured the way `analytic_contacts` predicts them.

This is the measuring side of the contact-time and restitution cases (the theory side,
`analytic_contacts`, does not import dempoly). Each collision runs at zero gravity with the angles
locked (``rotation=False``), so that the overlap depth δ along the line of approach is a function of
the positions alone and the overlap area is positive exactly while δ > 0:

- ``flat-pair``: two squares face on, approaching along x with ±v/2 (relative speed v);
- ``flat-wall``: a square face on against a wall (the half-plane y < 0);
- ``rounded``: a regular n-gon, one vertex down, against the wall (symmetric, so it would not turn
  anyway; locking only removes rounding noise);
- ``corner``: a square at 45°, corner first, against the wall.

The opening and closing instants are resolved between steps by cubic Hermite interpolation of δ(t)
through the values and rates at both ends of the step (outputs of the integrator). Its error is
O(dt⁴·δ⁗) where the force is smooth and O(dt²·Δδ″) on the step where a damping force jumps;
counting whole steps instead would make each instant uncertain by up to dt.

With damping (γ_n > 0) the normal force jumps by c·v when the overlap opens (and, with the paper's
tensile force, by c·v_out when it closes) somewhere inside a step. The integrator cannot place the
jump within the step, so the impulse, and with it e, carries a first-order error of about c·v·dt
whose sign depends on where in the step the jump falls; `damped_dt` picks dt from that bound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from dempoly import ContactParams, Scene, Simulation, regular_polygon

__all__ = [
    "SIDE",
    "RADIUS",
    "DENSITY",
    "Y",
    "APPROACH_STEPS",
    "JUMP_ERROR",
    "Measured",
    "simulate_collision",
    "damped_dt",
]

# The paper's particles: about 1 mm across, ρ = 5000 kg/m³, Y = 1e7 N/m (paper §2.1).
SIDE = 1e-3
RADIUS = 5e-4
DENSITY = 5000.0
Y = 1e7
# Free flight before the contact, in steps: the fraction puts the opening inside a step, as in any
# real collision.
APPROACH_STEPS = 3.37
# Relative error of e per collision in units of (c/m)·dt, from the damping force switching on and
# off inside a step. The largest |Δe/e|·m/(c·dt) over opening phases measured for the flat contact
# with Gear6 was 0.6 to 0.8 (γ_n = 0.1 and 0.4, 50 to 1600 steps per contact); 1 is the bound used
# here, and the restitution case measures it again (its details, "jump_error_scan").
JUMP_ERROR = 1.0


@dataclass
class Measured:
    """A simulated collision (SI units).

    Attributes
    ----------
    t_contact : float
        Duration (s) of positive overlap, between the interpolated opening and closing instants.
    t_steps : float
        The same counted in whole steps with δ > 0, times dt (s): what one gets without interpolation.
    e : float
        Separation speed after the contact over the impact speed.
    delta_max : float
        Largest overlap depth at a step (m).
    steps : int
        Steps taken; ``dt`` the time step (s).
    trace : dict
        Arrays ``t`` (s), ``delta`` (m), ``rate`` (m/s) at every step.
    """

    t_contact: float
    t_steps: float
    e: float
    delta_max: float
    steps: int
    dt: float
    trace: dict = field(default_factory=dict, repr=False)


def damped_dt(c_over_m: float, t_contact: float, budget: float, min_steps: float) -> float:
    """Time step (s) for a damped collision: e within ``budget`` (relative), ≥ ``min_steps`` per contact.

    Parameters
    ----------
    c_over_m : float
        Damping rate γ_n·sqrt(Y/m) in 1/s (m the reduced mass).
    t_contact : float
        Expected contact duration in s.
    budget : float
        Allowed relative error of e from the force jumps, |Δe/e| ≤ JUMP_ERROR·(c/m)·dt.
    min_steps : float
        Fewest steps per contact.
    """
    dt = t_contact / min_steps
    if c_over_m > 0:
        dt = min(dt, budget / (JUMP_ERROR * c_over_m))
    return dt


def _square(side: float) -> np.ndarray:
    h = 0.5 * side
    return np.array([[-h, -h], [h, -h], [h, h], [-h, h]])


def _scene(geometry: str, v: float, params: ContactParams, n: int, gap: float) -> Scene:
    """The scene of one collision, the bodies ``gap`` (m) apart, approaching at ``v`` (m/s)."""
    scene = Scene(gravity=(0.0, 0.0), params=params)
    h = 0.5 * SIDE
    floor = [[-4 * SIDE, -2 * SIDE], [4 * SIDE, -2 * SIDE], [4 * SIDE, 0.0], [-4 * SIDE, 0.0]]
    if geometry == "flat-pair":
        for sign in (-1.0, 1.0):
            scene.add_body(_square(SIDE), (sign * (h + 0.5 * gap), 0.0), velocity=(-sign * 0.5 * v, 0.0),
                           density=DENSITY, rotation=False)  # fmt: skip
        return scene
    if geometry == "flat-wall":
        scene.add_body(_square(SIDE), (0.0, h + gap), velocity=(0.0, -v), density=DENSITY, rotation=False)
    elif geometry == "rounded":
        scene.add_body(regular_polygon(n, RADIUS, -0.5 * math.pi), (0.0, RADIUS + gap), velocity=(0.0, -v),
                       density=DENSITY, rotation=False)  # fmt: skip
    elif geometry == "corner":
        scene.add_body(_square(SIDE), (0.0, SIDE / math.sqrt(2.0) + gap), angle=0.25 * math.pi,
                       velocity=(0.0, -v), density=DENSITY, rotation=False)  # fmt: skip
    else:
        raise ValueError(f"unknown geometry {geometry!r}")
    scene.add_wall(floor)
    return scene


def _depth(sim: Simulation, geometry: str) -> tuple[float, float]:
    """Overlap depth δ (m) and its rate δ' (m/s) from the world vertices and velocities.

    The angles are locked, so every vertex moves with its body's centre: δ is the deepest vertex
    penetration past the partner's face, δ' the approach speed.
    """
    m, s = sim.model, sim.state
    world = []
    for b in range(len(s.q)):
        c, sn = math.cos(s.q[b, 2]), math.sin(s.q[b, 2])
        v = m.vertices[b, : m.counts[b]]
        world.append(np.column_stack((c * v[:, 0] - sn * v[:, 1], sn * v[:, 0] + c * v[:, 1])) + s.q[b, :2])
    if geometry == "flat-pair":
        delta = float(world[0][:, 0].max() - world[1][:, 0].min())
        return delta, float(s.qdot[0, 0] - s.qdot[1, 0])
    return float(-world[0][:, 1].min()), float(-s.qdot[0, 1])


def _hermite_root(t0: float, t1: float, d0: float, d1: float, r0: float, r1: float) -> float:
    """Instant in [t0, t1] where the cubic Hermite interpolant of δ (values d, rates r) is zero."""
    h = t1 - t0

    def cubic(t: float) -> float:
        s = (t - t0) / h
        h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
        return h00 * d0 + h10 * h * r0 + h01 * d1 + h11 * h * r1

    return brentq(cubic, t0, t1, xtol=1e-15 * abs(t1), rtol=4 * np.finfo(float).eps)


def simulate_collision(
    geometry: str,
    v: float,
    dt: float,
    params: ContactParams,
    n: int = 1024,
    integrator: str = "gear6",
    approach_steps: float = APPROACH_STEPS,
    after_steps: int = 10,
    max_steps: int = 100_000,
) -> Measured:
    """Simulate one head-on collision at impact speed ``v`` (m/s) and measure it.

    Parameters
    ----------
    geometry : {"flat-pair", "flat-wall", "rounded", "corner"}
    v : float
        Impact (relative) speed in m/s.
    dt : float
        Time step in s.
    params : ContactParams
        The contact law (γ_n, tensile clamp, ...).
    n : int
        Number of sides of the ``rounded`` polygon.
    integrator : str
        dempoly integrator name.
    approach_steps : float
        Initial gap in units of v·dt: the opening falls this many steps after the start.
    after_steps : int
        Steps run after the overlap closes before e is read. The bodies are in free flight, but
        Gear's corrector still carries the last contact force in its higher derivatives: after a
        damped (tensile) contact the velocity settles, exactly, 4 steps after the last step with
        δ > 0 (measured), so 10 leaves a margin.
    max_steps : int
        A collision still open after this many steps raises RuntimeError.
    """
    gap = approach_steps * v * dt
    sim = Simulation(_scene(geometry, v, params, n, gap), dt, integrator=integrator, dt_check="ignore",
                     energy_growth=math.inf)  # fmt: skip
    d0, r0 = _depth(sim, geometry)
    t, d, r = [0.0], [d0], [r0]
    opened = closed_at = None
    while len(t) <= max_steps:
        sim.step()
        dk, rk = _depth(sim, geometry)
        t.append(sim.time)
        d.append(dk)
        r.append(rk)
        k = len(t) - 1
        if opened is None and d[k - 1] <= 0.0 < dk:
            opened = k - 1
        elif opened is not None and closed_at is None and dk <= 0.0:
            closed_at = k - 1
        if closed_at is not None and k >= closed_at + 1 + after_steps:
            break
    else:
        raise RuntimeError(f"{geometry} at v = {v} m/s: the contact did not close within {max_steps} steps")
    t_open = _hermite_root(t[opened], t[opened + 1], d[opened], d[opened + 1], r[opened], r[opened + 1])
    k = closed_at
    t_close = _hermite_root(t[k], t[k + 1], d[k], d[k + 1], r[k], r[k + 1])
    return Measured(
        t_contact=t_close - t_open,
        t_steps=(closed_at - opened) * dt,
        e=-r[-1] / r[0],
        delta_max=float(max(d)),
        steps=len(t) - 1,
        dt=dt,
        trace={"t": np.array(t), "delta": np.array(d), "rate": np.array(r)},
    )
