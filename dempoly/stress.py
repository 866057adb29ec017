"""Micro-mechanical stress of a static packing (paper §3, its refs. 6 and 15; docs/design.md §6).

Per particle p, from the contact forces f_c acting on p at the force points S_c,

    σ_p = 1/(A_p·t) · Σ_c r_c ⊗ f_c,        r_c = S_c − C_p,

with A_p the polygon's area and t the scene's out-of-plane thickness: dempoly's forces act on the
whole thickness (docs/design.md §1), so σ is in Pa, and under gravity, where the forces grow with t, it
does not depend on t. σ_αβ = Σ r_α f_β / (A t) is the continuum-mechanics form: tension is
positive and a squeezed particle has σ_zz < 0. What dempoly *reports* is the granular form
S = −σ, compression positive, with z the vertical (y in code).

A region's stress is the area-weighted mean of σ_p over the particles whose centre of mass lies in
it, i.e. Σ_p Σ_c r ⊗ f / Σ_p A_p t: a stress in the solid, not divided by the region's total area
(voids included), which would be smaller by the packing fraction. The kinetic term −m v'⊗v'/A is
left out: heaps are static. σ is not symmetric in general (polygon contacts exert torques even
without friction, paper §3); profiles report the symmetric part and the size of the antisymmetric one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "contact_stress_sums",
    "particle_stress",
    "principal_angle",
    "axis_difference",
    "axis_mean",
    "floor_forces",
    "BaseProfile",
    "base_profile",
    "bin_centres",
    "average_profiles",
]


def contact_stress_sums(
    centres: ArrayLike, i: ArrayLike, j: ArrayLike, point: ArrayLike, force: ArrayLike, n_bodies: int
) -> NDArray:
    """Σ_c r_c ⊗ f_c per body (N m), from a contact table in `Simulation.contacts` form.

    Parameters
    ----------
    centres : (N, 2) centres of mass in m.
    i, j : (K,) contact partners; j < 0 is a wall (it has no entry of its own).
    point : (K, 2) force points S_ij in m.
    force : (K, 2) force on j in N; i receives −force.
    n_bodies : int, N.

    Returns
    -------
    (N, 2, 2) array: ``out[p, a, b] = Σ_c r_a f_b`` over the contacts of body p.
    """
    centres = np.asarray(centres, dtype=float)
    i = np.asarray(i, dtype=np.int64)
    j = np.asarray(j, dtype=np.int64)
    point = np.asarray(point, dtype=float).reshape(-1, 2)
    force = np.asarray(force, dtype=float).reshape(-1, 2)
    out = np.zeros((n_bodies, 2, 2))
    r_i = point - centres[i]
    np.add.at(out, i, r_i[:, :, None] * (-force)[:, None, :])
    body = j >= 0
    r_j = point[body] - centres[j[body]]
    np.add.at(out, j[body], r_j[:, :, None] * force[body][:, None, :])
    return out


def particle_stress(sim) -> NDArray:
    """σ_p = Σ_c r_c ⊗ f_c / (A_p t) of every body of ``sim`` in Pa, tension positive (see module doc).

    Uses the contacts of the last force evaluation (`Simulation.contacts`; with Gear, at the predicted
    state of the last step). Returns (N, 2, 2) with ``[p, a, b] = σ_ab``, a, b ∈ {x, z}. Fixed bodies
    get a value too, but it is not balanced (whatever holds them in place is not a contact).
    """
    c = sim.contacts()
    sums = contact_stress_sums(sim.state.position, c["i"], c["j"], c["point"], c["force"], sim.model.n_bodies)
    volume = sim.model.area * sim.scene.thickness
    return sums / volume[:, None, None]


def principal_angle(s_xx: ArrayLike, s_zz: ArrayLike, s_xz: ArrayLike) -> NDArray:
    """Angle φ (degrees, in [0, 180)) of the major principal axis, counter-clockwise from the horizontal.

    For the symmetric 2×2 stress [[S_xx, S_xz], [S_xz, S_zz]] (compression positive) the eigenvector of
    the larger eigenvalue — the direction of largest compression — makes the angle
    φ = ½·atan2(2 S_xz, S_xx − S_zz) with the x axis (paper §3, Fig. 3 right). Axes are undirected,
    so φ is taken modulo 180°: a vertical major axis is 90°.
    """
    phi = 0.5 * np.degrees(np.arctan2(2.0 * np.asarray(s_xz, float), np.subtract(s_xx, s_zz, dtype=float)))
    phi = np.mod(phi, 180.0)
    return np.where(phi >= 180.0, 0.0, phi)  # np.mod(−1e-18, 180) rounds to 180


def axis_difference(a_deg: ArrayLike, b_deg: ArrayLike) -> NDArray:
    """Difference a − b of two axes (degrees), in [−90°, 90°): an axis is defined modulo 180°.

    Two axes at 174.3° and 16.9° are 22.6° apart (174.3° is −5.7°), not 157.4°; this is the difference
    to take between principal axes φ (`principal_angle`), e.g. a heap's and h1's (docs/design.md §7).
    """
    d = np.subtract(a_deg, b_deg, dtype=float)
    return np.mod(d + 90.0, 180.0) - 90.0


def axis_mean(phi_deg: ArrayLike, axis: int = 0) -> tuple[NDArray, NDArray]:
    """Mean and spread of axes (degrees, defined modulo 180°) by the doubled-angle mean.

    Each axis φ_k is mapped to the unit vector at 2φ_k, where φ and φ + 180° coincide; the mean axis is
    half the angle of the mean vector, and its length R ∈ [0, 1] measures the agreement. The spread is
    half the circular standard deviation √(−2 ln R) of the doubled angles (Mardia & Jupp, *Directional
    Statistics*, 2000), in degrees: for axes within a few degrees of each other it is close to their
    ordinary standard deviation (with divisor n), and it grows without bound as R → 0 (axes
    spread evenly). A plain mean of the numbers is wrong for axes: 16.9° and 174.3° (22.6° apart as axes)
    average to 95.6°, perpendicular to both; their axial mean is 5.6°.

    NaN entries (empty bins) are left out; where none is finite, the mean and spread are NaN.

    Returns
    -------
    mean : axes in [0°, 180°). spread : degrees (NaN where R = 0: no mean axis).
    """
    phi = np.asarray(phi_deg, dtype=float)
    finite = np.isfinite(phi)
    doubled = np.radians(2.0 * np.where(finite, phi, 0.0))
    n = finite.sum(axis=axis)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = np.where(finite, np.cos(doubled), 0.0).sum(axis=axis) / n
        s = np.where(finite, np.sin(doubled), 0.0).sum(axis=axis) / n
        length = np.hypot(c, s)
        mean = np.mod(0.5 * np.degrees(np.arctan2(s, c)), 180.0)
        spread = 0.5 * np.degrees(np.sqrt(-2.0 * np.log(length)))
    mean = np.where(n > 0, np.where(mean >= 180.0, 0.0, mean), np.nan)
    spread = np.where((n > 0) & (length > 0), spread, np.nan)
    return mean, spread


def floor_forces(
    sim, floor: ArrayLike | None = None, bodies: ArrayLike | None = None, walls: ArrayLike | None = None
) -> tuple[NDArray, NDArray]:
    """The force the floor exerts on the heap at each floor contact.

    Parameters
    ----------
    sim : Simulation
    floor : (N,) bool, optional
        Which bodies are floor; default the fixed bodies (``sim.model.fixed``).
    bodies : (N,) bool, optional
        Count only the contacts of these (heap) bodies with the floor; default all.
    walls : sequence of int, optional
        Which walls are floor; default all of them.

    Returns
    -------
    x : (K,) x of the force points in m.
    f : (K, 2) force on the heap in N (f_z > 0 pushes the heap up).

    Notes
    -----
    `Simulation.contacts` gives the force on j; i receives its negative. A wall contact has j = −1 and
    its wall's index in ``wall``; the wall pushes body i with −force; a floor body as i pushes j with
    +force, as j it pushes i with −force.
    """
    floor = sim.model.fixed if floor is None else np.asarray(floor, dtype=bool)
    c = sim.contacts()
    i, j = c.i, c.j
    wall_floor = c.wall >= 0
    if walls is not None:
        wall_floor &= np.isin(c.wall, np.asarray(walls, dtype=np.int64))
    j_floor = wall_floor | ((j >= 0) & floor[np.maximum(j, 0)])
    i_floor = floor[i]
    keep = i_floor ^ j_floor  # two floor bodies never touch in a way that matters
    if bodies is not None:
        bodies = np.asarray(bodies, dtype=bool)
        keep &= np.where(i_floor, bodies[np.maximum(j, 0)], bodies[i])
    sign = np.where(i_floor, 1.0, -1.0)[keep]
    return c["point"][keep, 0], sign[:, None] * c["force"][keep]


def bin_centres(half_width: float, bin_width: float) -> NDArray:
    """Centres (m) of bins of ``bin_width`` along x, one centred on x = 0, covering [−half_width, half_width].

    Bins are symmetric about 0 so that S(x) and S(−x) come from mirror-image bins; the outermost bins
    reach at least to ±half_width.
    """
    if not (bin_width > 0 and half_width > 0):
        raise ValueError(f"bin_width and half_width must be positive, got {bin_width!r}, {half_width!r}")
    n_half = max(0, math.ceil(half_width / bin_width - 0.5))
    return bin_width * np.arange(-n_half, n_half + 1, dtype=float)


@dataclass
class BaseProfile:
    """Stress along the base of a heap, in bins along x (docs/design.md §6).

    Attributes
    ----------
    x : (B,) bin centres in m (x = 0 is the heap's axis).
    bin_width : float, m. ``band`` : (z_low, z_high) in m, the heights of the centres of mass averaged.
    S_zz, S_xz, S_xx : (B,) symmetric part of the region stress in Pa, compression positive.
    antisymmetric : (B,) |σ_xz − σ_zx| / 2 in Pa.
    phi_deg : (B,) angle of the major principal axis, degrees counter-clockwise from the horizontal.
    n_particles : (B,) particles averaged in each bin (NaN stresses where 0).
    floor_fz, floor_fx : (B,) vertical and horizontal force the floor exerts on the heap in each bin, N
        (binned by the x of the force point; f_z > 0 upwards).
    """

    x: NDArray
    bin_width: float
    band: tuple[float, float]
    S_zz: NDArray
    S_xz: NDArray
    S_xx: NDArray
    antisymmetric: NDArray
    phi_deg: NDArray
    n_particles: NDArray
    floor_fz: NDArray
    floor_fx: NDArray

    UNITS = {
        "x": "m",
        "S_zz": "Pa",
        "S_xz": "Pa",
        "S_xx": "Pa",
        "antisymmetric": "Pa",
        "phi_deg": "deg",
        "n_particles": "1",
        "floor_fz": "N",
        "floor_fx": "N",
    }
    COLUMNS = tuple(UNITS)

    def as_dict(self) -> dict:
        """JSON-ready columns with their units and the binning."""
        return {
            "units": dict(self.UNITS),
            "bin_width_m": self.bin_width,
            "band_m": list(self.band),
            "convention": "compression positive; z vertical; phi counter-clockwise from the horizontal",
            **{k: np.asarray(getattr(self, k)).tolist() for k in self.COLUMNS},
        }

    @classmethod
    def from_dict(cls, data: dict) -> BaseProfile:
        """A profile from `as_dict` (a heap's ``profiles.json``; JSON's null read back as NaN)."""
        columns = {
            k: np.array([np.nan if v is None else v for v in data[k]], dtype=float) for k in cls.COLUMNS
        }
        return cls(bin_width=float(data["bin_width_m"]), band=tuple(map(float, data["band_m"])), **columns)

    def rows(self) -> list[list[float]]:
        """One row per bin, in the order of `COLUMNS`."""
        cols = [np.asarray(getattr(self, k), dtype=float) for k in self.COLUMNS]
        return [list(map(float, r)) for r in zip(*cols, strict=True)]


def base_profile(
    sim,
    *,
    half_width: float,
    bin_width: float,
    floor_level: float,
    band_height: float,
    bodies: ArrayLike | None = None,
    floor: ArrayLike | None = None,
    floor_walls: ArrayLike | None = None,
) -> BaseProfile:
    """Average the stress over the particles in bins along x, over a band of height above the floor.

    Parameters
    ----------
    sim : Simulation
    half_width, bin_width : float
        Bins of ``bin_width`` (m) centred on x = 0, ..., ±k·bin_width, covering ±half_width (`bin_centres`).
    floor_level : float
        Height of the floor's surface in m. Particles whose centre of mass lies in
        [floor_level, floor_level + band_height) are averaged.
    bodies : (N,) bool, optional
        Which bodies may be averaged; default the movable ones (a fixed body is not in equilibrium
        under its contacts alone).
    floor, floor_walls : optional
        Which bodies (bool mask) and walls (indices) are floor for `floor_forces` (default: the
        fixed bodies and every wall).
    """
    model = sim.model
    bodies = ~model.fixed if bodies is None else np.asarray(bodies, dtype=bool)
    x = bin_centres(half_width, bin_width)
    edges = np.append(x - 0.5 * bin_width, x[-1] + 0.5 * bin_width)
    pos = sim.state.position
    c = sim.contacts()
    sums = contact_stress_sums(pos, c["i"], c["j"], c["point"], c["force"], model.n_bodies)
    volume = model.area * sim.scene.thickness
    z = pos[:, 1] - floor_level
    chosen = bodies & (z >= 0.0) & (z < band_height)
    which = np.digitize(pos[:, 0], edges) - 1
    chosen &= (which >= 0) & (which < x.size)
    total = np.zeros((x.size, 2, 2))
    np.add.at(total, which[chosen], sums[chosen])
    vol = np.bincount(which[chosen], volume[chosen], x.size)
    count = np.bincount(which[chosen], minlength=x.size)
    with np.errstate(invalid="ignore", divide="ignore"):
        sigma = total / vol[:, None, None]
    sigma[count == 0] = np.nan
    s_xx = -sigma[:, 0, 0]
    s_zz = -sigma[:, 1, 1]
    s_xz = -0.5 * (sigma[:, 0, 1] + sigma[:, 1, 0])
    anti = 0.5 * np.abs(sigma[:, 0, 1] - sigma[:, 1, 0])
    fx_point, f = floor_forces(sim, floor, bodies, floor_walls)
    at = np.digitize(fx_point, edges) - 1
    inside = (at >= 0) & (at < x.size)
    fz = np.bincount(at[inside], f[inside, 1], x.size)
    fx = np.bincount(at[inside], f[inside, 0], x.size)
    return BaseProfile(
        x=x,
        bin_width=float(bin_width),
        band=(float(floor_level), float(floor_level + band_height)),
        S_zz=s_zz,
        S_xz=s_xz,
        S_xx=s_xx,
        antisymmetric=anti,
        phi_deg=principal_angle(s_xx, s_zz, s_xz),
        n_particles=count,
        floor_fz=fz,
        floor_fx=fx,
    )


def seed_mean(values: ArrayLike) -> dict:
    """Per bin, over the seeds (rows of ``values``, seeds × bins): ``mean``, ``std`` (sample standard
    deviation, 0 for one seed), ``sem`` (standard error of the mean) and ``n`` (seeds with a value),
    ignoring empty bins (NaN); mean and sem NaN where no seed has a value."""
    data = np.asarray(values, dtype=float)
    finite = np.isfinite(data)
    n = finite.sum(axis=0)
    mean = np.where(n > 0, np.where(finite, data, 0.0).sum(axis=0) / np.maximum(n, 1), np.nan)
    squares = np.where(finite, data - mean, 0.0) ** 2
    std = np.where(n > 1, np.sqrt(squares.sum(axis=0) / np.maximum(n - 1, 1)), 0.0)
    sem = np.where(n > 0, std / np.sqrt(np.maximum(n, 1)), np.nan)
    return {"mean": mean, "std": std, "sem": sem, "n": n}


def average_profiles(profiles: Sequence[BaseProfile]) -> dict:
    """Mean and spread over several profiles with the same bins (several seeds of one heap).

    Returns ``x`` (m) and, for S_zz, S_xz, S_xx, phi_deg and antisymmetric, ``mean``, ``std``
    (sample standard deviation over the profiles, 0 for one) and ``sem`` (standard error of the mean),
    ignoring bins a profile left empty; ``n`` is the number of profiles averaged per bin.

    φ is an axis, defined modulo 180° (docs/design.md §7), and is not averaged as a number (16.9° and
    174.3° would give 95.6°, perpendicular to both): its ``mean`` is the major principal axis of the
    seed-mean stress tensor (`principal_angle` of the mean S_xx, S_zz, S_xz), its ``std`` the axial
    spread of the seeds' φ (`axis_mean`), ``sem`` = std/√n, and ``axis_mean`` their doubled-angle mean
    (equal to ``mean`` when the seeds' tensors differ only in orientation).
    """
    x = profiles[0].x
    for p in profiles[1:]:
        if p.x.shape != x.shape or not np.allclose(p.x, x):
            raise ValueError("profiles to average must have the same bins")
    out: dict = {"x": x, "count": len(profiles)}
    for key in ("S_zz", "S_xz", "S_xx", "antisymmetric"):
        out[key] = seed_mean([getattr(p, key) for p in profiles])
    phi = np.array([p.phi_deg for p in profiles], dtype=float)
    n = np.isfinite(phi).sum(axis=0)
    doubled, spread = axis_mean(phi, axis=0)
    spread = np.where(n > 1, spread, 0.0)
    out["phi_deg"] = {
        "mean": principal_angle(out["S_xx"]["mean"], out["S_zz"]["mean"], out["S_xz"]["mean"]),
        "std": spread,
        "sem": np.where(n > 0, spread / np.sqrt(np.maximum(n, 1)), np.nan),
        "n": n,
        "axis_mean": doubled,
    }
    out["phi_deg"]["mean"] = np.where(np.isfinite(out["S_zz"]["mean"]), out["phi_deg"]["mean"], np.nan)
    return out
