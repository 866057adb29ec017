"""Measures of a heap that say what built it (issue 19): the dip under the apex, bond-orientational
order, the anisotropy of the contact network, the packing fraction, and their spread over seeds.

- `dip`: D = (max of S_zz over the central third of the base − S_zz at the centre) / peak S_zz; D = 0
  for a hump (the pressure highest under the apex), D > 0 for a relative minimum there.
- `psi6`, `ordered_fraction`: the bond-orientational order ψ₆ = (1/n) Σ_k exp(6iθ_k) of each particle
  over its n contact neighbours, θ_k the direction of the bond to neighbour k (Steinhardt, Nelson &
  Ronchetti, PRB 28, 784, 1983; in 2D as Nelson & Halperin's ψ₆); the fraction of particles with
  |ψ₆| > 0.9: 1 on a hexagonal lattice, small in a random packing.
- `contact_anisotropy`: a_c, the second Fourier coefficient of the distribution of contact-normal
  directions, P(θ) = (1/2π)(1 + a_c cos 2(θ − θ_c)) (Rothenburg & Bathurst, Géotechnique 39, 601,
  1989), plain and force-weighted, with its direction θ_c.
- `packing_fraction`: the fraction of a rectangle in the heap's core that its grains cover.
- `seed_statistics`: mean, standard error and 95 % interval (Student's t) of a measure over seeds.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "ORDER_THRESHOLD",
    "dip",
    "central_third",
    "central_share",
    "psi6",
    "ordered_fraction",
    "contact_anisotropy",
    "packing_fraction",
    "seed_statistics",
]

ORDER_THRESHOLD = 0.9  # |ψ₆| above which a particle counts as hexagonally ordered


def dip(s_zz: ArrayLike) -> float:
    """D = (max S_zz over the central third − S_zz at the centre) / max S_zz, for bins symmetric about
    the axis x = 0 (`dempoly.stress.bin_centres`: an odd number, the middle one at x = 0).

    The central third are the bins n//3 … n − n//3 − 1 of n; empty bins (NaN) are left out. D ≥ 0 by
    construction; NaN if the centre bin is empty.
    """
    s = np.asarray(s_zz, dtype=float)
    n = s.size
    if n < 3 or not np.isfinite(s[n // 2]):
        return math.nan
    peak = float(np.nanmax(s))
    return float((np.nanmax(s[central_third(n)]) - s[n // 2]) / peak)


def central_third(n: int) -> slice:
    """The central third of ``n`` bins symmetric about the axis: bins n//3 … n − n//3 − 1."""
    return slice(n // 3, n - n // 3)


def central_share(s_zz: ArrayLike) -> float:
    """The share of the base load carried by the `central_third` of equal bins, Σ S_zz there / Σ S_zz
    (dimensionless); an empty bin (NaN) carries nothing. A hump raises it, a dip under the apex lowers it
    (study d's poured set, `dempoly.heaps.studies.CRITERIA` ["compliance_poured"]); NaN without load."""
    s = np.nan_to_num(np.asarray(s_zz, dtype=float), nan=0.0)
    total = float(s.sum())
    return float(s[central_third(s.size)].sum() / total) if total > 0 else math.nan


def psi6(centres: ArrayLike, i: ArrayLike, j: ArrayLike, n_bodies: int) -> NDArray:
    """ψ₆ (complex, (N,)) of each body over its contact neighbours: (1/n) Σ_k exp(6iθ_k).

    ``i``, ``j`` are the body–body contact pairs (walls left out); θ_k is the direction of the centre
    of neighbour k from the body's centre. A body without neighbours gets 0.
    """
    centres = np.asarray(centres, dtype=float)
    i = np.asarray(i, dtype=np.int64)
    j = np.asarray(j, dtype=np.int64)
    d = centres[j] - centres[i]
    bond = np.exp(6j * np.arctan2(d[:, 1], d[:, 0]))  # the same for the bond seen from j (θ + π)
    total = np.zeros(n_bodies, dtype=complex)
    np.add.at(total, i, bond)
    np.add.at(total, j, bond)
    count = np.bincount(i, minlength=n_bodies) + np.bincount(j, minlength=n_bodies)
    return np.where(count > 0, total / np.maximum(count, 1), 0.0)


def ordered_fraction(psi: ArrayLike, members: ArrayLike | None = None) -> float:
    """Fraction of the ``members`` (default all) with |ψ₆| > `ORDER_THRESHOLD`."""
    a = np.abs(np.asarray(psi))
    if members is not None:
        a = a[np.asarray(members, dtype=bool)]
    return float(np.mean(a > ORDER_THRESHOLD)) if a.size else math.nan


def contact_anisotropy(normals: ArrayLike, weights: ArrayLike | None = None) -> dict:
    """a_c and θ_c of contact normals (K, 2): P(θ) ∝ 1 + a_c cos 2(θ − θ_c), the second Fourier
    coefficient of the directions (a normal and its opposite are one direction).

    a_c = 2·|Σ w_k exp(2iθ_k)| / Σ w_k, θ_c = ½·arg of that sum (degrees, in [0°, 180°)): for P(θ) as
    above, the mean of exp(2iθ) is a_c/2·exp(2iθ_c). ``weights``: e.g. the normal forces (the
    force-weighted a_c); default 1.
    """
    n = np.asarray(normals, dtype=float).reshape(-1, 2)
    w = np.ones(len(n)) if weights is None else np.asarray(weights, dtype=float)
    if n.size == 0 or not np.sum(w) > 0:
        return {"a_c": math.nan, "theta_c_deg": math.nan, "contacts": int(len(n))}
    z = np.sum(w * np.exp(2j * np.arctan2(n[:, 1], n[:, 0]))) / np.sum(w)
    return {
        "a_c": float(2.0 * abs(z)),
        "theta_c_deg": float(np.mod(0.5 * np.degrees(np.angle(z)), 180.0)),
        "contacts": int(len(n)),
    }


def packing_fraction(polygons, box: tuple[float, float, float, float]) -> float:
    """Fraction of the rectangle ``box`` = (x₀, x₁, z₀, z₁) in m covered by the grains ``polygons``
    (world vertices, each (k, 2)): Σ area(grain ∩ box) / area(box), the clipping by shapely."""
    from shapely import box as rectangle
    from shapely import intersection
    from shapely import polygons as make_polygons

    x0, x1, z0, z1 = box
    region = rectangle(x0, z0, x1, z1)
    covered = sum(
        float(intersection(make_polygons(np.asarray(p, dtype=float)), region).area) for p in polygons
    )
    return covered / region.area


def seed_statistics(values: ArrayLike) -> dict:
    """Mean, sample standard deviation, standard error and 95 % interval (Student's t with n − 1 degrees
    of freedom) of a measure over seeds; NaN values (a heap without the measure) are left out."""
    from scipy.stats import t

    a = np.asarray(values, dtype=float)
    a = a[np.isfinite(a)]
    n = int(a.size)
    if n == 0:
        return {"mean": math.nan, "std": math.nan, "sem": math.nan, "ci95": [math.nan, math.nan], "n": 0}
    mean = float(np.mean(a))
    if n == 1:
        return {"mean": mean, "std": math.nan, "sem": math.nan, "ci95": [math.nan, math.nan], "n": 1}
    std = float(np.std(a, ddof=1))
    sem = std / math.sqrt(n)
    half = float(t.ppf(0.975, n - 1)) * sem
    return {"mean": mean, "std": std, "sem": sem, "ci95": [mean - half, mean + half], "n": n}
