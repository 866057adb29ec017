"""Solutions to the exercises of tutorial 9 (the paper's heaps).

Checked by tests/test_tutorials.py.
"""

import numpy as np

from dempoly.heaps import SPACING, h1


def exercise_1(smoke: bool = True) -> dict:
    """h1 at μ = 0, 0.3, 0.6: the largest change of S_zz along the base, relative to its maximum."""
    base = 13 if smoke else 31
    profiles = {mu: h1(base=base, mu=mu).profile() for mu in (0.0, 0.3, 0.6)}
    reference = profiles[0.0].S_zz
    scale = np.nanmax(reference)
    change = {mu: float(np.nanmax(np.abs(p.S_zz - reference)) / scale) for mu, p in profiles.items()}
    return {"largest_change": change}


def exercise_2(smoke: bool = True) -> dict:
    """S_zz in the middle against ρ g φ_A H, the weight per area of the column above the middle."""
    out = {}
    for base in (10, 16) if smoke else (16, 31):
        heap = h1(base=base)
        sim = heap.sim
        movable = heap.particles
        height = sim.state.position[movable, 1].max() - heap.floor_level + 0.5 * SPACING
        # area fraction of the hexagonal lattice of 12-gons: particle area over the cell (√3/2) d²
        fraction = sim.model.area[0] / (np.sqrt(3) / 2 * SPACING**2)
        profile = heap.profile()
        middle = np.argmin(np.abs(profile.x))
        # the band averages the lowest two rows, whose centres lie about d above the floor
        hydrostatic = 5000.0 * 9.81 * fraction * (height - SPACING)
        out[base] = float(profile.S_zz[middle] / hydrostatic)
    return {"ratio": out}


def exercise_3(smoke: bool = True) -> dict:
    """Stopped early the floor force is off by per cent; S_xz stays odd, because the lattice, the forces and
    the integrator are mirror-symmetric, so the ringing heap is as symmetric as the relaxed one."""
    out = {}
    for label, cap in (("early", 0.002), ("relaxed", None)):
        heap = h1(base=13, max_relax_time=cap)
        profile = heap.profile()
        full = np.isfinite(profile.S_xz)
        asym = np.max(np.abs(profile.S_xz[full] + profile.S_xz[full][::-1])) / np.nanmax(profile.S_zz)
        out[label] = {
            "weight_error": abs(heap.base_vertical_force() / heap.total_weight() - 1),
            "S_xz_asymmetry": float(asym),
        }
    return out
