"""The paper's contact law as small pure functions (Matuttis & Luding §2.1–2.2, docs/design.md §4).

Every function takes scalars *or* numpy arrays of any common shape (vector quantities are passed
as separate x and y components), so one code serves the reference engine (one pair at a time),
the numpy engine (all pairs at once) and the compiled engine (numba compiles these same functions).
Only basic arithmetic, ``np.sqrt``, ``np.minimum`` and ``np.maximum`` appear, for that reason.

Conventions (docs/design.md §4): the normal ``n`` points from body i into body j, the tangent is
``t = (-n_y, n_x)``, and every force returned is the force *on j*; i receives its negative.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from dempoly.checks import is_number
from dempoly.errors import InvalidParameterError

__all__ = [
    "ContactParams",
    "characteristic_length",
    "wall_characteristic_length",
    "reduced_mass",
    "contact_mass",
    "elastic_force",
    "damping_force",
    "relative_velocity",
    "tangential_spring",
    "pair_force",
    "cross",
]

LENGTHS = ("paper", "reduced")


@dataclass(frozen=True)
class ContactParams:
    """Parameters of the contact law; validated when created.

    Parameters
    ----------
    Y : float
        Young modulus of the 2D model in N/m (paper: 1e7). ``F_e = Y A / l``.
    gamma_n : float
        Dimensionless normal damping constant γ_n (paper: 0.05 or 0.1).
    mu : float
        Coulomb friction coefficient (paper: 0, 0.3, 0.6). ``mu = 0`` keeps no tangential history.
    k_t : float
        Tangential stiffness relative to Y (paper: 0.1); the spring stiffness is ``k_t * Y`` in N/m.
    length : {"paper", "reduced"}
        Characteristic length l: ``"paper"`` is 2(|r_i| + |r_j|) as printed in the paper;
        ``"reduced"`` is 4|r_i||r_j|/(|r_i| + |r_j|) (Matuttis & Chen 2014). Walls: l = 4|r_i|.
    tensile : bool
        True (the paper): F_n = F_e + F_v may turn negative (attractive) briefly before a
        damped contact opens. False clamps F_n >= 0.
    """

    Y: float = 1e7
    gamma_n: float = 0.1
    mu: float = 0.0
    k_t: float = 0.1
    length: str = "paper"
    tensile: bool = True

    def __post_init__(self) -> None:
        def need(name: str, ok: bool, what: str) -> None:
            if not ok:
                value = getattr(self, name)
                raise InvalidParameterError(f"ContactParams.{name} = {value!r}: {what}")

        for name in ("Y", "gamma_n", "mu", "k_t"):
            value = getattr(self, name)
            need(name, is_number(value), "must be a number")
            need(name, math.isfinite(value), "must be finite")
            # stored as float, so that every engine, the JSON header and equality see one type
            object.__setattr__(self, name, float(value))
        need("Y", self.Y > 0, "the Young modulus must be positive (N/m); the paper uses 1e7")
        need("gamma_n", self.gamma_n >= 0, "damping must be >= 0; the paper uses 0.05 or 0.1")
        need("mu", self.mu >= 0, "the friction coefficient must be >= 0; the paper uses 0, 0.3, 0.6")
        need("k_t", self.k_t >= 0, "the tangential stiffness ratio must be >= 0; the paper uses 0.1")
        need("length", isinstance(self.length, str) and self.length in LENGTHS, f"must be one of {LENGTHS}")
        need("tensile", isinstance(self.tensile, bool | np.bool_), "must be True or False")
        object.__setattr__(self, "tensile", bool(self.tensile))

    @property
    def reduced(self) -> bool:
        """True for the reduced characteristic length."""
        return self.length == "reduced"

    @property
    def friction(self) -> bool:
        """True when the scene needs a tangential spring (mu > 0 and k_t > 0)."""
        return self.mu > 0 and self.k_t > 0

    def to_dict(self) -> dict:
        """Plain dictionary of the parameters (for JSON output)."""
        return asdict(self)


def cross(ax, ay, bx, by):
    """z-component of the 2D cross product a × b = a_x b_y − a_y b_x."""
    return ax * by - ay * bx


def characteristic_length(r_i, r_j, reduced: bool):
    """Characteristic length l (m) of a body–body contact, paper §2.1.

    Parameters
    ----------
    r_i, r_j : float or ndarray
        Lever-arm lengths |S_ij − C_i| and |S_ij − C_j| in m.
    reduced : bool
        False: l = 2(|r_i| + |r_j|) (the paper). True: l = 4|r_i||r_j| / (|r_i| + |r_j|).
    """
    if reduced:
        return 4.0 * r_i * r_j / (r_i + r_j)
    return 2.0 * (r_i + r_j)


def wall_characteristic_length(r_i):
    """Characteristic length l = 4|r_i| (m) of a contact with a wall (docs/design.md §4).

    The paper's form with a mirror-image partner, and the limit of the reduced form for an
    infinitely large partner: the wall's own size never enters.
    """
    return 4.0 * r_i


def reduced_mass(m_i, m_j):
    """Reduced mass m_i m_j / (m_i + m_j) in kg; an infinite (fixed) partner gives the other mass."""
    return 1.0 / (1.0 / m_i + 1.0 / m_j)


def contact_mass(m_i, m_j, wall):
    """The mass m_red (kg) of a contact's damping (paper §2.1): the reduced mass of bodies i and j, m_i
    against a wall.

    A wall's motion is prescribed: no force moves it, as none would move an infinitely heavy partner;
    m_i is taken as it is (the limit of `reduced_mass`, which would round 1/(1/m_i)). ``wall`` is one
    flag for ``m_i``, ``m_j`` (scalars or arrays; ``m_j`` is not read for a wall).
    """
    if wall:
        return m_i
    return reduced_mass(m_i, m_j)


def elastic_force(area, length, Y):
    """Elastic normal force |F_e| = Y A / l in N (paper §2.1); A in m², l in m, Y in N/m."""
    return Y * area / length


def damping_force(u_n, m_red, Y, gamma_n):
    """Viscous normal damping F_v = −γ_n sqrt(Y m) u_n in N (paper §2.1 with α = 0).

    ``u_n`` is the normal relative velocity of j with respect to i (m/s, negative while the bodies
    approach), so F_v > 0 (repulsive) during approach. The paper writes v_r = −u; same force.
    """
    return -gamma_n * np.sqrt(Y * m_red) * u_n


def relative_velocity(vix, viy, wi, rix, riy, vjx, vjy, wj, rjx, rjy):
    """Velocity (m/s) of j relative to i at the force point, u = (v_j + ω_j×r_j) − (v_i + ω_i×r_i).

    In 2D, ω × r = ω (−r_y, r_x). Returns the components ``(u_x, u_y)``.
    """
    ux = (vjx - wj * rjy) - (vix - wi * riy)
    uy = (vjy + wj * rjx) - (viy + wi * rix)
    return ux, uy


def tangential_spring(xi, u_t, dt, k_t, Y, mu, f_n):
    """Advance the Cundall–Strack spring one step and cap it by Coulomb's law (paper §2.2).

    ξ ← ξ − k_t Y u_t dt, then |ξ| ≤ μ max(F_n, 0); a sliding contact stays on the cap.

    Parameters
    ----------
    xi : float or ndarray
        Tangential force of the contact before this step in N (0 for a new contact).
    u_t : float or ndarray
        Tangential relative velocity of j with respect to i at the force point in m/s.
    dt : float
        Time step in s.
    k_t, Y, mu : float
        Stiffness ratio, Young modulus (N/m), friction coefficient.
    f_n : float or ndarray
        Normal force of this step in N.
    """
    xi = xi - k_t * Y * u_t * dt
    cap = mu * np.maximum(f_n, 0.0)
    return np.minimum(np.maximum(xi, -cap), cap)


def pair_force(
    area, px, py, nx, ny,
    cix, ciy, vix, viy, wi,
    cjx, cjy, vjx, vjy, wj,
    m_red, xi, dt,
    Y, gamma_n, mu, k_t, reduced, tensile, wall, friction,
):  # fmt: skip
    """Force and torques of one contact, or of arrays of contacts (paper §2.1–2.2, docs/design.md §4).

    Parameters
    ----------
    area : float or ndarray
        Overlap area A in m².
    px, py : force point S_ij in m.
    nx, ny : unit normal from i into j.
    cix, ciy, vix, viy, wi : float or ndarray
        Centre of mass (m), velocity (m/s) and angular velocity (rad/s) of i.
    cjx, cjy, vjx, vjy, wj : float or ndarray
        The same for j; for a wall its pivot, velocity and rotation rate (zeros for a wall at rest).
    m_red : reduced mass in kg.
    xi : tangential spring before this step in N (ignored unless ``friction``).
    dt : time step in s.
    Y, gamma_n, mu, k_t : contact parameters (see `ContactParams`).
    reduced, tensile, wall, friction : bool
        Characteristic-length convention; allow attractive F_n; j is a wall; keep a tangential spring.

    Returns
    -------
    fx, fy : force on j in N (i gets −F).
    torque_i, torque_j : torques about the centres of mass in N m (τ = r × F); for a wall, torque_j is
        about its pivot (no engine uses it: a wall's motion is prescribed).
    f_n : normal force F_n = F_e + F_v in N.
    xi : tangential force after this step in N (0 without friction).
    """
    rix = px - cix
    riy = py - ciy
    ri = np.sqrt(rix * rix + riy * riy)
    rjx = px - cjx
    rjy = py - cjy
    if wall:
        # A wall's size never enters l; its velocity does: (cj, vj, wj) are its pivot, velocity and
        # rotation rate (`dempoly.walls`). A wall at rest passes zeros, and the terms it adds to u are
        # then exact zeros (0 − 0·r = +0), so the result is the one of a wall without motion.
        length = wall_characteristic_length(ri)
    else:
        rj = np.sqrt(rjx * rjx + rjy * rjy)
        length = characteristic_length(ri, rj, reduced)
    ux, uy = relative_velocity(vix, viy, wi, rix, riy, vjx, vjy, wj, rjx, rjy)
    u_n = ux * nx + uy * ny
    f_n = elastic_force(area, length, Y) + damping_force(u_n, m_red, Y, gamma_n)
    if not tensile:
        f_n = np.maximum(f_n, 0.0)
    fx = f_n * nx
    fy = f_n * ny
    if friction:
        # tangent t = (-n_y, n_x)
        u_t = -ux * ny + uy * nx
        xi = tangential_spring(xi, u_t, dt, k_t, Y, mu, f_n)
        fx = fx - xi * ny
        fy = fy + xi * nx
    else:
        xi = 0.0 * f_n
    torque_i = -cross(rix, riy, fx, fy)
    torque_j = cross(rjx, rjy, fx, fy)
    return fx, fy, torque_i, torque_j, f_n, xi
