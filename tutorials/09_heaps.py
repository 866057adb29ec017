# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 9. The paper's heaps: building, relaxing, the stress at the base
#
# **Learning goals.** You can
#
# - build the paper's heap h1 (12-gons on a hexagonal lattice, the lowest row fixed) and relax it;
# - check the statics of a relaxed heap: the floor carries its weight, the stresses are mirror-symmetric;
# - measure $S_{zz}$, $S_{xz}$ and the principal-axis angle $\varphi$ along the base and compare them,
#   qualitatively, with the paper's Fig. 3;
# - build a poured heap (h2, h3) and see why its slope is below 30°.
#
# **Theory** (paper §3; docs: *The model*). h1 has $L$ fixed particles in its lowest row
# (paper: 100) and each row three shorter than the one below, which makes the 30° slope; the whole
# structure is placed at once and relaxed under gravity until the kinetic energy has gone. At rest:
#
# - the floor carries the weight, $\sum F_z^\text{floor} = \sum m g$;
# - a heap symmetric about $x = 0$ has $S_{zz}(x)$ even, $S_{xz}(x)$ odd, and no net horizontal floor force;
# - the paper finds no dip of $S_{zz}$ in the middle (§3.2), the major principal axis vertical in the
#   middle ($\varphi = 90°$) and tilted outwards towards the flanks (Fig. 3).
#
# The stress is averaged over the particles in bins along $x$ of two lattice spacings, in a band of two
# spacings above the floor (`Heap.profile`, tutorial 8 for the averaging).

# %%
import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from dempoly import heap_plots
from dempoly.heaps import h1, h2, h3

SMOKE = os.environ.get("DEMPOLY_TUTORIAL_SIZE") == "smoke"
OUT = Path(os.environ.get("DEMPOLY_TUTORIAL_OUT", "tutorial-out"))
OUT.mkdir(parents=True, exist_ok=True)
BASE = 13 if SMOKE else 19  # the paper: 100 (`dempoly heap h1 --base 100`, about ten minutes)

# %% [markdown]
# ## Build and relax h1

# %%
heap = h1(base=BASE, mu=0.0, gamma_n=0.1)
s = heap.summary()
print(
    f"h1, base {BASE}: {s['n_particles']} particles, {s['steps']} steps "
    f"({s['simulated_time_s']:.3f} s simulated) in {s['wall_time_s']:.1f} s; "
    f"relaxation reached: {s['relaxation_criterion_reached']}"
)
weight, floor_z, floor_x = heap.total_weight(), heap.base_vertical_force(), heap.base_horizontal_force()
print(
    f"weight {weight:.5e} N, the floor carries {floor_z:.5e} N ({floor_z / weight - 1:+.2e}), "
    f"net push {floor_x:.1e} N"
)
assert s["relaxation_criterion_reached"]
# relaxed until the kinetic energy per particle is below 1e-9 m g d: the rest is the ringing left, 0.5 %
assert abs(floor_z / weight - 1) < 5e-3
assert abs(floor_x) < 1e-3 * weight
fig = heap_plots.figure_heap(heap)
fig.savefig(OUT / "09_h1.png")

# %% [markdown]
# ## The stress along the base

# %%
profile = heap.profile()
x = profile.x
S_zz, S_xz, phi = profile.S_zz, profile.S_xz, profile.phi_deg
for row in zip(x * 1e3, S_zz, S_xz, phi, strict=True):
    print("x = {:6.2f} mm: S_zz = {:7.2f} Pa, S_xz = {:7.2f} Pa, φ = {:6.1f}°".format(*row))
full = np.isfinite(S_zz)
scale = np.nanmax(S_zz)
# mirror symmetry: bins at ±x come from mirror-image particles; 1 % of the largest stress
assert np.allclose(S_zz[full], S_zz[full][::-1], atol=0.01 * scale)
assert np.allclose(S_xz[full], -S_xz[full][::-1], atol=0.01 * scale)
# Fig. 3 qualitatively: no dip in the middle, S_xz pushing outwards (> 0 on the left), φ below 90° on
# the left, 90° in the middle, above 90° on the right (mirror images: φ(−x) = 180° − φ(x))
middle = np.argmin(np.abs(x))
assert S_zz[middle] >= np.nanmax(S_zz) - 0.01 * scale
assert np.all(S_xz[full][x[full] < -0.5 * profile.bin_width] > 0)
assert abs(phi[middle] - 90) < 1.0
left = full & (x < -0.5 * profile.bin_width)
assert np.all(phi[left] < 90) and np.allclose(phi[full], 180 - phi[full][::-1], atol=1.0)
fig = heap_plots.figure_stress(heap, profile)
fig.savefig(OUT / "09_h1_stress.png")

# %% [markdown]
# ## Poured heaps (full size only)
#
# h2 pours the same particles from a point source onto a slightly rough floor, h3 onto a smooth wall
# ($\mu = 0.6$: random heaps need friction to come to rest). The particles hit the top of the heap and
# roll: the slopes come out below h1's 30° (paper §3.2). Pouring takes a while, so the test
# suite's smoke size skips it; the docs build runs it at a small base.

# %%
poured = {}
if not SMOKE:
    for build in (h2, h3):
        p = build(base=10, seed=0)
        shape = p.shape()
        poured[p.kind] = p
        print(
            f"{p.kind}: {int(p.particles.sum())} particles, slope {shape['angle_height_base_deg']:.1f}°, "
            f"floor carries {p.base_vertical_force() / p.total_weight() - 1:+.2e} of the weight"
        )
        assert abs(p.base_vertical_force() / p.total_weight() - 1) < 0.02
        assert shape["angle_height_base_deg"] < 30.0
    fig = heap_plots.figure2({"h1": heap, **poured})
    fig.savefig(OUT / "09_fig2.png")

# %% [markdown]
# ## Exercises
#
# 1. *Friction.* Build h1 at the same base with μ = 0.3 and μ = 0.6. The paper: the stress "did not change
#    noticeably with the friction coefficient". How large is the largest change of $S_{zz}$?
# 2. *Size.* Compare $S_{zz}$ in the middle with the weight of the column above it per unit width,
#    $\rho g \phi_A H$ ($\phi_A$ the area fraction, $H$ the heap's height), for two bases.
# 3. *Relaxation.* Stop the relaxation early (`max_relax_time`): how far is the floor force from the
#    weight? Is $S_{xz}$ still odd in $x$ — and why?
#
# Solutions: `tutorials/solutions/09_heaps.py`.

# %%
plt.close("all")  # after the figures were shown: a script run keeps no figures open
results = {
    "weight_error": floor_z / weight - 1,
    "S_zz": S_zz,
    "S_xz": S_xz,
    "phi": phi,
    "n_particles": s["n_particles"],
}
