"""Independent theory of a head-on collision in the paper's contact model (Matuttis & Luding §2.1).

Nothing here imports dempoly: the overlap area A(δ) and the lever arm |r|(δ) of each geometry are
written out from elementary geometry, the force law F_n = Y·A/l + γ_n·sqrt(Y·m)·δ' is written out
from the paper (docs/design.md §4), and the collision is integrated with scipy's ``solve_ivp`` at a tight
tolerance. The validation cases compare dempoly's simulations against these numbers.

Conventions: δ ≥ 0 is the overlap depth along the line of approach, δ' its rate (positive while the
bodies approach), m the reduced mass. The force pushing the bodies apart is F_n, so m·δ'' = −F_n.
All quantities are SI: m, s, kg, N, N/m (the 2D Young modulus), m² for areas (per unit thickness).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.special import gamma as gamma_function

__all__ = [
    "ContactGeometry",
    "flat_faces",
    "square_corner",
    "polygon_vertex_down",
    "circle_segment_area",
    "square_mass",
    "regular_polygon_mass",
    "CollisionTheory",
    "collide",
    "power_law_contact_time",
    "damped_linear_oscillator",
]


@dataclass(frozen=True)
class ContactGeometry:
    """Overlap area and lever arms of a contact as functions of the depth δ (m).

    Attributes
    ----------
    name : str
    overlap : callable
        δ ↦ (A, |r_i|): the overlap area in m² and the distance in m from body i's centre of mass to
        the overlap centroid (the force point S_ij).
    wall : bool
        True: the partner is a wall, l = 4|r_i|. False: the partner is the mirror image of body i
        (two equal bodies face to face), so |r_j| = |r_i| and l = 2(|r_i| + |r_j|) = 4|r_i| too.
    asymptote : tuple (p, κ)
        The ideal law A/l → κ·δ^p (κ in m^(1−p)) for δ → 0, so F_e → Y κ δ^p: the power laws of the
        paper's §2.1.
    """

    name: str
    overlap: Callable[[float], tuple[float, float]]
    wall: bool
    asymptote: tuple[float, float]

    def area_over_length(self, delta: float) -> float:
        """A(δ)/l(δ) in m, with l = 4|r_i| for a wall and 2(|r_i| + |r_j|), |r_j| = |r_i|, for a pair.

        Both conventions give 4|r_i| here (docs/design.md §4), but they are written out separately so
        that the formula reads as in the paper.
        """
        area, r = self.overlap(delta)
        length = 4.0 * r if self.wall else 2.0 * (r + r)
        return area / length


def flat_faces(side: float, wall: bool) -> ContactGeometry:
    """Two squares of side ``side`` face on, or one square face on against a wall.

    The overlap is a rectangle side × δ, so A = side·δ. Its centroid lies δ/2 inside the contact
    face, which is side/2 from the centre of mass: |r| = side/2 − δ/2 for each square, whichever the
    partner. Hence l = 4(side/2 − δ/2) = 2·side − 2δ and F_e = Y·δ/(2 − 2δ/side): linear only for
    δ ≪ side, with k = Y/2 N/m (independent of the size of the square).
    """
    half = 0.5 * side
    name = "flat, square on a wall" if wall else "flat, two squares face on"
    return ContactGeometry(
        name=name,
        overlap=lambda d: (side * d, half - 0.5 * d),
        wall=wall,
        asymptote=(1.0, side / (4.0 * half)),  # κ = 1/2: k = Y/2 whatever the size
    )


def square_corner(side: float) -> ContactGeometry:
    """A square at 45° pressing a corner of interior angle 90° into a wall.

    The overlap is an isosceles right triangle of height δ and base 2δ: A = δ² (docs/design.md §9,
    A = δ² tan(α/2) with α = 90°). Its centroid is 2δ/3 from the corner, which is side/√2 from the
    centre of mass: |r| = side/√2 − 2δ/3, l = 4|r|. For δ → 0: F_e → Y δ² / (2√2 side).
    """
    d0 = side / math.sqrt(2.0)
    return ContactGeometry(
        name="corner, square at 45 degrees on a wall",
        overlap=lambda d: (d * d, d0 - 2.0 * d / 3.0),
        wall=True,
        asymptote=(2.0, 1.0 / (4.0 * d0)),
    )


def polygon_vertex_down(n: int, radius: float) -> ContactGeometry:
    """A regular n-gon of circumradius ``radius``, one vertex pointing into a wall.

    Vertex k sits at polar angle −π/2 + 2πk/n, i.e. at height radius·(1 − cos φ_k) = 2·radius·sin²(φ_k/2)
    above the lowest vertex, with φ_k = 2πk/n and abscissa radius·sin φ_k. The overlap below the wall
    line (height δ above the lowest vertex) is the polygon through the vertices with height < δ and the
    two points where the outline crosses the line; its area and centroid follow from the shoelace
    formula in coordinates centred on the lowest vertex (no cancellation for small δ). The centroid is
    on the axis of symmetry, so |r| = radius − (centroid height). Round (A ≈ (4/3)·sqrt(2·radius)·δ^1.5)
    only for sagitta radius·(1 − cos(π/n)) ≪ δ ≪ radius.
    """
    if n < 3 or n % 2:
        raise ValueError("the vertex-down construction here needs an even n >= 4 (a vertex at the top too)")
    phi = 2.0 * np.pi * np.arange(n // 2 + 1) / n
    height = 2.0 * radius * np.sin(0.5 * phi) ** 2
    abscissa = radius * np.sin(phi)

    def cut(delta: float) -> tuple[float, float]:
        """Area (m²) of the part below height δ, and the distance (m) of its centroid from the centre."""
        if delta <= 0.0:
            return 0.0, radius
        k = int(np.searchsorted(height, delta, side="left"))  # vertices 0..k-1 lie below the line
        s = (delta - height[k - 1]) / (height[k] - height[k - 1])
        x_cross = abscissa[k - 1] + s * (abscissa[k] - abscissa[k - 1])
        # right half of the outline, bottom vertex → crossing point, then mirrored (counter-clockwise)
        xr = np.append(abscissa[:k], x_cross)
        yr = np.append(height[:k], delta)
        x = np.concatenate((xr, -xr[::-1][:-1]))
        y = np.concatenate((yr, yr[::-1][:-1]))
        xn, yn = np.roll(x, -1), np.roll(y, -1)
        w = x * yn - xn * y
        area = 0.5 * float(np.sum(w))
        cy = float(np.sum((y + yn) * w)) / (6.0 * area)
        return area, radius - cy

    # Asymptote of the circle: A/l → (4/3)·sqrt(2 radius)·δ^1.5 / (4 radius).
    k_round = (4.0 / 3.0) * math.sqrt(2.0 * radius) / (4.0 * radius)
    return ContactGeometry(
        name=f"rounded, {n}-gon vertex down on a wall",
        overlap=cut,
        wall=True,
        asymptote=(1.5, k_round),
    )


def circle_segment_area(radius: float, delta: float) -> float:
    """Area (m²) of a circular segment of depth δ: ρ² acos(1 − δ/ρ) − (ρ − δ) sqrt(2ρδ − δ²)."""
    return radius**2 * math.acos(1.0 - delta / radius) - (radius - delta) * math.sqrt(
        2.0 * radius * delta - delta * delta
    )


def square_mass(side: float, density: float, thickness: float = 1.0) -> float:
    """Mass (kg) of a square prism: density·side²·thickness."""
    return density * side * side * thickness


def regular_polygon_mass(n: int, radius: float, density: float, thickness: float = 1.0) -> float:
    """Mass (kg) of a regular n-gon prism of circumradius ``radius``: density·(n/2)ρ² sin(2π/n)·thickness."""
    return density * 0.5 * n * radius * radius * math.sin(2.0 * math.pi / n) * thickness


@dataclass(frozen=True)
class CollisionTheory:
    """Outcome of integrating one collision of the model's law (see `collide`).

    Attributes
    ----------
    t_contact : float
        Duration (s) during which the overlap area is positive (δ > 0).
    t_force : float
        Duration (s) during which the normal force is positive; equals t_contact unless the force is
        clamped (``tensile=False``), where the force vanishes before δ does.
    v_out : float
        Separation speed (m/s) after the contact.
    e : float
        Coefficient of restitution v_out / v.
    delta_max : float
        Largest overlap depth (m).
    rebound : bool
        False if the overlap had not closed after 100 times the collision's time scale: damping
        this strong (with the tensile force) holds the bodies together while they creep apart ever
        more slowly. Then t_contact = t_force = inf and e = v_out = nan.
    """

    t_contact: float
    t_force: float
    v_out: float
    e: float
    delta_max: float
    rebound: bool = True


def collide(
    geometry: ContactGeometry,
    mass: float,
    v: float,
    Y: float,
    gamma_n: float = 0.0,
    tensile: bool = True,
    rtol: float = 1e-11,
) -> CollisionTheory:
    """Integrate m δ'' = −F_n(δ, δ') from δ = 0, δ' = v until the overlap closes (paper §2.1).

    F_n = Y·A(δ)/l(δ) + γ_n·sqrt(Y·m)·δ' (docs/design.md §4, α = 0); with ``tensile=False`` F_n is clamped
    at 0, after which the bodies move apart freely while still overlapping.

    Parameters
    ----------
    geometry : ContactGeometry
    mass : float
        Reduced mass m in kg (the body's mass against a wall).
    v : float
        Impact speed in m/s.
    Y : float
        2D Young modulus in N/m.
    gamma_n : float
        Dimensionless damping constant.
    tensile : bool
        False clamps F_n ≥ 0.
    rtol : float
        Relative tolerance of the DOP853 integration; the absolute tolerances are scaled by the
        estimated depth and the speed, so they are as tight relative to the collision's own scales.
    """
    c = gamma_n * math.sqrt(Y * mass)
    p, k_ideal = geometry.asymptote
    delta_scale = ((p + 1.0) * mass * v * v / (2.0 * Y * k_ideal)) ** (1.0 / (p + 1.0))
    # the depth and duration of the undamped ideal law: scales for the tolerances and the horizon
    t_scale = delta_scale / v

    def elastic(delta: float) -> float:
        return Y * geometry.area_over_length(delta) if delta > 0.0 else 0.0

    def force(delta: float, rate: float) -> float:
        f = elastic(delta) + c * rate
        return max(f, 0.0) if not tensile else f

    def rhs(t, y):
        return [y[1], -force(y[0], y[1]) / mass]

    def closed(t, y):
        return y[0]

    closed.terminal, closed.direction = True, -1.0

    def released(t, y):  # the clamped force reaches zero while δ > 0
        return elastic(y[0]) + c * y[1]

    released.terminal, released.direction = True, -1.0

    events = [closed] if tensile or gamma_n == 0.0 else [closed, released]
    opts = dict(method="DOP853", rtol=rtol, atol=[rtol * delta_scale, rtol * v], max_step=t_scale / 20)
    # Start a hair inside the contact so that the event δ = 0 is not found at t = 0.
    t0 = 1e-9 * t_scale
    sol = solve_ivp(rhs, (t0, 100.0 * t_scale), [v * t0, v], events=events, **opts)
    if sol.status < 0:
        raise RuntimeError(f"collide: the integration failed ({sol.message})")
    t_end, (delta_end, rate_end) = sol.t[-1], sol.y[:, -1]
    delta_max = float(np.max(sol.y[0]))
    if sol.status == 0:  # no event before the end of the interval: no rebound
        return CollisionTheory(math.inf, math.inf, math.nan, math.nan, delta_max, rebound=False)
    if not tensile and sol.t_events[0].size == 0:
        # released with δ > 0: free flight at constant speed until the overlap closes
        t_force = t_end
        t_contact = t_end + delta_end / (-rate_end)
    else:
        t_force = t_contact = t_end
    return CollisionTheory(
        t_contact=float(t_contact),
        t_force=float(t_force),
        v_out=float(-rate_end),
        e=float(-rate_end / v),
        delta_max=delta_max,
    )


def power_law_contact_time(p: float, k: float, mass: float, v: float) -> float:
    """Undamped contact time (s) of F = k δ^p (docs/design.md §9).

    t_c = 2(δ_max/v)·√π·Γ(1+1/(p+1))/Γ(1/2+1/(p+1)).
    """
    delta_max = ((p + 1.0) * mass * v * v / (2.0 * k)) ** (1.0 / (p + 1.0))
    q = 1.0 / (p + 1.0)
    return 2.0 * delta_max / v * math.sqrt(math.pi) * gamma_function(1.0 + q) / gamma_function(0.5 + q)


def damped_linear_oscillator(k: float, mass: float, c: float) -> tuple[float, float]:
    """Contact time t_c = π/ω_d (s) and restitution e = exp(−η π/ω_d) of m δ'' + c δ' + k δ = 0.

    ω₀ = sqrt(k/m), η = c/(2m), ω_d = sqrt(ω₀² − η²) (docs/design.md §9; no tensile clamp).
    """
    omega0 = math.sqrt(k / mass)
    eta = c / (2.0 * mass)
    if eta >= omega0:
        raise ValueError("overdamped: the linear contact does not bounce")
    omega_d = math.sqrt(omega0 * omega0 - eta * eta)
    return math.pi / omega_d, math.exp(-eta * math.pi / omega_d)
