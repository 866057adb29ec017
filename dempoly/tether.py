"""Tethers: a body held to a fixed anchor by a damped linear spring (docs/design.md §7, "Tether").

The paper mounts the lowermost layer of heap h1 "on springs ... permitting vertical motion" (§3.1). A
tether is that spring: on each degree of freedom d it acts on (x, y or the angle φ) it adds

    F_d = −k (q_d − a_d) − c q̇_d

to the body's force (d = x, y: N, with k in N/m and c in N·s/m) or to its torque (d = φ: N·m, with k in
N·m/rad and c in N·m·s/rad), where a is the anchor: a point (m) for x and y, an angle (rad) for φ. The
units are those of the rest of the model (docs/design.md §1): masses are ρ·A·t for the out-of-plane
thickness t, so k and c are per that thickness, as the Young modulus Y is. The translational force acts
at the centre of mass and makes no torque; a tether on x and y is a zero-length spring to the anchor.
Under gravity g a body held on y rests at a_y − m|g|/k, and swings about it at the damped frequency
ω_d = √(k/m − (c/2m)²), its amplitude decaying as exp(−c t / 2m) (tests/test_tether.py).

`add_tethers` is written once, as scalar code, run as Python by the reference and numpy engines and
compiled into the compiled engine's kernels, so that the engines add the tethers' forces with the same
arithmetic in the same order (tether by tether, after the contact forces) and agree to the last bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["DOFS", "Tether", "tether_force", "add_tethers", "tether_energy", "tether_period"]

# The degrees of freedom a tether can act on, in the order of a body's coordinates q = (x, y, φ).
DOFS = ("x", "y", "phi")


@dataclass(frozen=True)
class Tether:
    """One tether of a scene (`dempoly.Scene.add_tether`).

    Attributes
    ----------
    body : int
        The body held.
    anchor : (3,) float
        The anchor (x, y) in m and the anchor angle φ₀ in rad (used only by a tether on "phi").
    k : float
        Stiffness: N/m on x and y, N·m/rad on φ (per the scene's thickness, docs/design.md §1).
    c : float
        Damping: N·s/m on x and y, N·m·s/rad on φ.
    dofs : tuple of str
        The degrees of freedom it acts on, in the order of `DOFS`.
    """

    body: int
    anchor: NDArray
    k: float
    c: float
    dofs: tuple[str, ...]

    @property
    def mask(self) -> NDArray[np.bool_]:
        """(3,) bool: which of (x, y, φ) the tether acts on."""
        return np.array([d in self.dofs for d in DOFS], dtype=bool)


def tether_force(q, qdot, anchor, k, c):
    """The force (or torque) −k (q − anchor) − c q̇ of a damped linear spring on one degree of freedom.

    Scalars or arrays: q in m (rad), q̇ in m/s (rad/s), anchor in m (rad), k in N/m (N·m/rad), c in
    N·s/m (N·m·s/rad); the result in N (N·m).
    """
    return -k * (q - anchor) - c * qdot


def add_tethers(body, anchor, k, c, dofs, q, qdot, rotation, force, torque):
    """Add every tether's force to ``force`` (N, 2) and torque to ``torque`` (N,), in place.

    ``body`` (T,) int, ``anchor`` (T, 3), ``k`` (T,), ``c`` (T,), ``dofs`` (T, 3) bool are the scene's
    tethers (`dempoly.state.Model`); ``q``, ``qdot`` (N, 3) the state the forces are evaluated at.
    Tether by tether in index order, x then y then φ, each added to what the contacts gave: the order
    every engine uses. Without ``rotation`` (no body turns) the torques are left as they are (zero).
    """
    for t in range(body.size):
        b = body[t]
        if dofs[t, 0]:
            force[b, 0] += tether_force(q[b, 0], qdot[b, 0], anchor[t, 0], k[t], c[t])
        if dofs[t, 1]:
            force[b, 1] += tether_force(q[b, 1], qdot[b, 1], anchor[t, 1], k[t], c[t])
        if rotation and dofs[t, 2]:
            torque[b] += tether_force(q[b, 2], qdot[b, 2], anchor[t, 2], k[t], c[t])


def tether_energy(body: NDArray, anchor: NDArray, k: NDArray, dofs: NDArray, q: NDArray) -> float:
    """Elastic energy Σ ½ k (q_d − a_d)² stored in the tethers at coordinates ``q`` (N, 3), in J."""
    if body.size == 0:
        return 0.0
    stretch = np.where(dofs, q[body] - anchor, 0.0)
    return float(np.sum(0.5 * k[:, None] * stretch * stretch))


def tether_period(k: float, c: float, mass: float) -> tuple[float, float]:
    """(undamped angular frequency ω₀ = √(k/m) in rad/s, damping ratio ζ = c / (2√(k m))) of one tether
    on a body of mass (or moment of inertia) ``mass``: what the time step must resolve."""
    return math.sqrt(k / mass), c / (2.0 * math.sqrt(k * mass))
