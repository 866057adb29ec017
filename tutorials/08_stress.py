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
# # 8. Stress: from contact forces to a tensor
#
# **Learning goals.** You can
#
# - compute the micro-mechanical stress of a particle from its contact forces and lever arms;
# - check it against statics in a column, where the answer is known exactly;
# - average it over a region and see why the total only depends on the forces between regions;
# - find the principal axes and the angle φ the paper plots in its Fig. 3.
#
# **Theory** (paper §3, its refs. 6 and 15; [the model](../../model.md); `dempoly.stress`). For particle $p$
# of area $A_p$ (times the thickness $t$) with contact forces $\mathbf f_c$ acting at the force points
# $S_c$,
#
# $$\sigma_p = \frac{1}{A_p t}\sum_c \mathbf r_c \otimes \mathbf f_c, \qquad \mathbf r_c = S_c - C_p .$$
#
# This is tension-positive; dempoly reports $S = -\sigma$ (compression positive, z vertical). A region's
# stress is the area-weighted mean, $\frac{1}{\sum A_p t}\sum_p\sum_c \mathbf r_c\otimes\mathbf f_c$.
# Summed over both partners of a contact, the force point drops out: $(S - C_i)\otimes(-\mathbf f) +
# (S - C_j)\otimes\mathbf f = (C_i - C_j)\otimes\mathbf f$, the *branch vector* form.
# Polygon contacts exert torques, so $\sigma_p$ is not symmetric; averaging over several particles makes
# it nearly so (paper §3). The major
# principal axis of the symmetric part makes the angle
# $\varphi = \tfrac12\operatorname{atan2}(2S_{xz}, S_{xx} - S_{zz})$ with the horizontal.
#
# The API used here: {py:mod}`dempoly.stress` ({py:func}`~dempoly.stress.particle_stress`,
# {py:func}`~dempoly.stress.principal_angle`); the [model page](../../model.md) has the equations.

# %%
import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from dempoly import ContactParams, Scene, Simulation, regular_polygon, suggest_dt
from dempoly.figures.plot import draw_packing
from dempoly.stress import particle_stress, principal_angle

# %% tags=["remove-cell"]
SMOKE = os.environ.get("DEMPOLY_TUTORIAL_SIZE") == "smoke"
OUT = Path(os.environ.get("DEMPOLY_TUTORIAL_OUT", "tutorial-out"))
OUT.mkdir(parents=True, exist_ok=True)

# %%
G, R = 9.81, 0.5e-3

# %% [markdown]
# ## A column: the stress known exactly
#
# Hexagons stacked face on face. Body $k$ (counted from the top, $k = 1\dots K$) carries the weight of the
# $k-1$ above it on its top face, at lever arm $+h$ (the inradius), and passes $(k-1)W + W$ on to its bottom
# face at $-h$. So $\sum_c r_z f_z = -h\,(2k-1)W$ and
#
# $$S_{zz}(k) = \frac{h\,(2k-1)\,W}{A}, \qquad S_{xx} = S_{xz} = 0 .$$

# %%
K = 4 if SMOKE else 8
hexagon = regular_polygon(6, R)  # a face at the bottom and at the top
h = R * np.cos(np.pi / 6)
scene = Scene(gravity=(0.0, -G), params=ContactParams(Y=1e6, gamma_n=0.3, mu=0.5))
scene.add_wall([(-3e-3, -1e-3), (3e-3, -1e-3), (3e-3, 0.0), (-3e-3, 0.0)])
for k in range(K):
    scene.add_body(hexagon, (0.0, h + 2 * h * k))
column = Simulation(scene, dt=suggest_dt(scene))
column.run(until=0.03 if SMOKE else 0.12)  # a taller column rings longer

S = -particle_stress(column)  # compression positive
W = column.model.mass[0] * G
A = column.model.area[0]
from_top = K - np.arange(K)  # body 0 is the lowest: k = K
S_zz_theory = h * (2 * from_top - 1) * W / A
print("S_zz (Pa), simulated:", S[:, 1, 1].round(2))
print("S_zz (Pa), statics:  ", S_zz_theory.round(2))
# what is left: the column's ringing, and the overlaps, which move the force points ~1e-3 h inwards; 0.5 %
assert np.allclose(S[:, 1, 1], S_zz_theory, rtol=5e-3)
assert np.all(np.abs(S[:, 0, 0]) < 1e-3 * S_zz_theory) and np.all(np.abs(S[:, 0, 1]) < 1e-3 * S_zz_theory)

# %% [markdown]
# ## A packing: averaging and the branch-vector check
#
# 12-gons settled in a box (as in tutorial 7). We average the particle stresses over the whole packing and
# compare with the branch-vector sum computed by hand from the contact table: body–body contacts
# contribute $(C_i - C_j)\otimes\mathbf f$ ($\mathbf f$ the force on $j$), wall contacts
# $(S - C_i)\otimes(-\mathbf f)$.

# %% mystnb={"image": {"alt": "column stresses beside the statics line; 12-gons coloured by pressure"}}
rng = np.random.default_rng(5)
n_bodies = 12 if SMOKE else 40
box = Scene(gravity=(0.0, -G), params=ContactParams(Y=1e6, gamma_n=0.3, mu=0.5))
half = 3.5e-3
box.add_wall([(-half - 1e-3, -1e-3), (half + 1e-3, -1e-3), (half + 1e-3, 0.0), (-half - 1e-3, 0.0)])
box.add_wall([(-half - 1e-3, 0.0), (-half, 0.0), (-half, 40e-3), (-half - 1e-3, 40e-3)])
box.add_wall([(half, 0.0), (half + 1e-3, 0.0), (half + 1e-3, 40e-3), (half, 40e-3)])
for k in range(n_bodies):
    row, col = divmod(k, 6)
    x = (col - 2.5) * 1.1e-3 + rng.uniform(-0.04e-3, 0.04e-3)
    box.add_body(regular_polygon(12, R, rng.uniform(0, np.pi)), (x, 0.6e-3 + 1.2e-3 * row))
packing = Simulation(box, dt=suggest_dt(box))
packing.run(until=0.05 if SMOKE else 0.15)

sigma = particle_stress(packing)
volume = packing.model.area * box.thickness
average = np.einsum("p,pab->ab", volume, sigma) / volume.sum()
c = packing.contacts()
pos = packing.state.position
branch = np.zeros((2, 2))
for i, j, point, f in zip(c.i, c.j, c.point, c.force, strict=True):
    if j >= 0:
        branch += np.outer(pos[i] - pos[j], f)
    else:
        branch += np.outer(point - pos[i], -f)
branch /= volume.sum()
print("region average σ (Pa):\n", average.round(3), "\nbranch-vector sum (Pa):\n", branch.round(3))
assert np.allclose(average, branch, rtol=1e-10, atol=1e-10 * np.abs(average).max())  # an identity: rounding

S_avg = -0.5 * (average + average.T)
phi = float(principal_angle(S_avg[0, 0], S_avg[1, 1], S_avg[0, 1]))
eigenvalues, eigenvectors = np.linalg.eigh(S_avg)
major = eigenvectors[:, np.argmax(eigenvalues)]
phi_eig = np.degrees(np.arctan2(major[1], major[0])) % 180
print(f"major principal axis: φ = {phi:.2f}° (formula), {phi_eig:.2f}° (eigenvector)")
assert abs(phi - phi_eig) < 1e-6 or abs(abs(phi - phi_eig) - 180) < 1e-6
assert 60 < phi < 120  # gravity: the largest compression is roughly vertical
asym = np.abs(sigma[:, 0, 1] - sigma[:, 1, 0]) / 2
pressure = -0.5 * (sigma[:, 0, 0] + sigma[:, 1, 1])
print(f"antisymmetric part: {np.median(asym / pressure):.1e} of the pressure per particle (median),")
print(f"{abs(average[0, 1] - average[1, 0]) / 2 / abs(average.trace() / 2):.1e} for the whole packing")

fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), dpi=110, gridspec_kw={"width_ratios": [1, 2]})
axes[0].plot(S[:, 1, 1], from_top, "o", label="$S_{zz}$ simulated")
axes[0].plot(S_zz_theory, from_top, "k-", label="$h(2k-1)W/A$ (statics)")
axes[0].plot(S[:, 0, 0], from_top, "s", mfc="none", label="$S_{xx}$ simulated")
axes[0].set_yticks(from_top)
axes[0].invert_yaxis()
axes[0].set_xlabel("stress (Pa, compression > 0)")
axes[0].set_ylabel("body k, counted from the top")
axes[0].legend(fontsize=8)
axes[0].set_title(f"column of {K} hexagons")
draw_packing(packing, axes[1], color_by=pressure, forces=True)
fig.axes[-1].set_ylabel("pressure (S_xx + S_zz)/2 (Pa, compression > 0)")  # draw_packing's colour bar
axes[1].set_title("settled 12-gons: pressure per particle; red lines: contacts, width ∝ F_n", fontsize=9)
fig.tight_layout()
fig.savefig(OUT / "08_stress.png", bbox_inches="tight")

# %% [markdown]
# ## Exercises
#
# Each exercise has a difficulty mark (★ to ★★★), a hint and a worked solution, run when this page
# was built at the size the test suite checks. Try first, then open them; all solutions are also on the
# [solutions page](../../solutions.md).
#
# ### Exercise 8.1: regions ★★
#
# Split the packing into a lower and an upper half and average each. Which carries more? Check that the
# area-weighted mean of the two halves is the whole packing's stress.
#
# :::{dropdown} Hint
# Pass each half's particles to the region average and weight the two results by their particles' areas.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/08_stress.py
# :pyobject: exercise_1
# ```
#
# ```{glue} solution-1
# ```
# ::::
#
# ### Exercise 8.2: symmetry ★★★
#
# Show that the antisymmetric part of $\sigma_p$, times $A_p t$, is the net contact torque on particle $p$
# (compare with the torques of the engine's contact law). What is it at rest?
#
# :::{dropdown} Hint
# The antisymmetric part of $\sum_c \mathbf r_c\otimes\mathbf f_c$ is $\tfrac{\tau}{2}$ times the rotation
# generator, with $\tau = \sum_c \mathbf r_c\times\mathbf f_c$.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/08_stress.py
# :pyobject: exercise_2
# ```
#
# ```{glue} solution-2
# ```
# ::::
#
# ### Exercise 8.3: janssen ★★
#
# In a silo the walls carry part of the weight by friction. Add up the vertical forces of the floor and of
# the side walls on the settled packing: which carries what?
#
# :::{dropdown} Hint
# `floor_forces` with `walls=[1, 2]` gives the side walls' forces; at rest floor and sides together carry
# the weight.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/08_stress.py
# :pyobject: exercise_3
# ```
#
# ```{glue} solution-3
# ```
# ::::
#
# **Next:** [tutorial 9, the paper's heaps: building them, and reproducing a paper](09_heaps.py). Back:
# [tutorial 7](07_settling_packing.py), [the course](../../tutorials.md), [the model](../../model.md), [the
# API](../../api.md).

# %% tags=["remove-cell"]
results = {"column_S_zz": S[:, 1, 1], "column_theory": S_zz_theory, "phi": phi}

# %% tags=["remove-cell", "solutions"]
# the executed solutions for the dropdowns above; the test suite skips this cell and checks the solutions
import sys  # noqa: E402

import dempoly  # noqa: E402

sys.path.insert(0, str(Path(dempoly.__file__).resolve().parents[1] / "tutorials" / "solutions"))
import show  # noqa: E402

show.solutions("08_stress")
