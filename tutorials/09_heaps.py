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
# # 9. The paper's heaps: building them, and reproducing a paper
#
# **Learning goals.** You can
#
# - build the paper's heap h1 (12-gons on a hexagonal lattice, the lowest row fixed), relax it and check
#   its statics: the floor carries its weight, the stresses are mirror-symmetric;
# - measure $S_{zz}$, $S_{xz}$ and the principal-axis angle $\varphi$ along the base;
# - read the project's reproduction of the paper at its own size (base 100, 19 heaps, the
#   [capstone page](../../paper.md)) and say which of the paper's statements hold and which do not;
# - explain why reproducing a published simulation can fail even when the model is right: the size, the
#   pour, and what equal particles do when they are poured.
#
# **Theory** (paper §3–4; [the model](../../model.md#heaps-paper-3); [tutorial 8](08_stress.py) for the
# averaging). h1 has $L$ fixed particles in its lowest row (paper: 100) and each row three shorter than the
# one below, which makes the 30° slope; the whole structure is placed at once and relaxed under gravity
# until the kinetic energy has gone. At rest:
#
# - the floor carries the weight, $\sum F_z^\text{floor} = \sum m g$;
# - a heap symmetric about $x = 0$ has $S_{zz}(x)$ even, $S_{xz}(x)$ odd, and no net horizontal floor force;
# - the paper finds no dip of $S_{zz}$ in the middle (§4), the major principal axis vertical in the
#   middle ($\varphi = 90°$) and tilted outwards towards the flanks (Fig. 3).
#
# h2 and h3 pour the same particles from a point source, onto a slightly rough floor (h2) or a smooth wall
# (h3); the paper reports that they come out *flatter* than h1, "due to the impacts on the top" (§3).
# The stress is averaged over the particles in bins along $x$ of two lattice spacings, in a band of two
# spacings above the floor ({py:meth}`dempoly.heaps.Heap.profile`).
#
# The API used here: {py:func}`dempoly.heaps.h1`, {py:func}`dempoly.heaps.h2`,
# {py:func}`dempoly.heaps.h3`, {py:class}`dempoly.heaps.Heap` and the figures of
# {py:mod}`dempoly.figures.heap_plots`.

# %%
import json
import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import dempoly
from dempoly.figures import heap_plots
from dempoly.heaps import h1, h2, h3

# %% tags=["remove-cell"]

# %% tags=["remove-cell"]
SMOKE = os.environ.get("DEMPOLY_TUTORIAL_SIZE") == "smoke"
OUT = Path(os.environ.get("DEMPOLY_TUTORIAL_OUT", "tutorial-out"))
OUT.mkdir(parents=True, exist_ok=True)

# %%
BASE = 13 if SMOKE else 19  # the paper: 100 (`dempoly heap h1 --base 100`, about ten minutes)
# the committed results of the repository: the paper's heaps at base 100 and the pour studies
ROOT = Path(dempoly.__file__).resolve().parents[1]
PAPER = ROOT / "validation" / "paper"
RESULTS = ROOT / "benchmarks" / "results"

# %% [markdown]
# ## Build and relax h1

# %% mystnb={"image": {"alt": "the relaxed heap h1 coloured by pressure, with its force network"}}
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

# %% mystnb={"image": {"alt": "S_zz, S_xz, S_xx along the base of h1 and the principal-axis angle φ"}}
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
# ## A small poured heap (full size only)
#
# h2 pours the same particles from a point source onto a slightly rough floor, h3 onto a smooth wall
# ($\mu = 0.6$: random heaps need friction to come to rest). At base 10 a poured heap is a mound of a
# few dozen particles, a few rows high: its slope is a property of those few rows, not of a heap. Pouring
# takes a while, so the test suite's smoke size skips this cell.

# %% mystnb={"image": {"alt": "the heaps h1, h2 and h3 coloured by pressure, with their force networks"}}
poured = {}
if not SMOKE:
    for build in (h2, h3):
        p = build(base=10, seed=0)
        shape = p.shape()
        poured[p.kind] = p
        print(
            f"{p.kind}: {int(p.particles.sum())} particles in {shape['rows']} rows, "
            f"slope {shape['angle_height_base_deg']:.1f}°, "
            f"floor carries {p.base_vertical_force() / p.total_weight() - 1:+.2e} of the weight"
        )
        # at rest (relaxed like h1, but with friction and disorder: 2 % instead of 0.5 %)
        assert abs(p.base_vertical_force() / p.total_weight() - 1) < 0.02
    fig = heap_plots.figure2({"h1": heap, **poured})
    fig.savefig(OUT / "09_fig2.png")

# %% [markdown]
# ## The paper's heaps at base 100
#
# At the paper's size a poured heap takes 1.2–1.9 million steps, 20–80 minutes of a core, so the project
# built them once — `dempoly paper --base 100 --seeds 8` — and committed the results in
# `validation/paper/`: h1 at μ = 0, 0.3 and 0.6, and eight seeds each of h2 and h3. The
# [capstone page](../../paper.md) sets each statement of the paper beside the measured figure, with the
# criterion fixed before the heaps were built. Here we read the committed numbers and recompute the
# headline, the slopes, from the per-heap records.

# %%
paper = json.loads((PAPER / "paper.json").read_text())
runs = paper["runs"]
slopes = {kind: np.array([r["angle_deg"] for r in runs if r["kind"] == kind]) for kind in ("h1", "h2", "h3")}
counts = {
    kind: np.array([r["n_particles"] for r in runs if r["kind"] == kind]) for kind in ("h1", "h2", "h3")
}
for kind in ("h2", "h3"):
    mean, std = slopes[kind].mean(), slopes[kind].std(ddof=1)
    r = np.corrcoef(counts[kind], slopes[kind])[0, 1]
    print(
        f"{kind}: slope {mean:.1f} ± {std:.1f}° over {slopes[kind].size} seeds "
        f"({slopes[kind].min():.1f}° to {slopes[kind].max():.1f}°); "
        f"correlation of slope and particle count r = {r:.2f}"
    )
    # the page's figure (seed mean ± sample standard deviation) from the same records
    stated = next(st for st in paper["statements"] if "angles of repose" in st["paper"])["data"][kind]
    assert abs(mean - stated["mean"]) < 1e-9 and abs(std - stated["std"]) < 1e-9
print(f"h1: {', '.join(f'{a:.2f}°' for a in slopes['h1'])} (μ = 0, 0.3, 0.6)")
# the paper: h2 and h3 flatter than h1 (the page's criterion: seed mean + 1 std below h1's slope).
# Measured: both steeper on the mean, h2 by more than its seed spread
assert slopes["h2"].mean() - slopes["h2"].std(ddof=1) > slopes["h1"].max()
assert slopes["h3"].mean() > slopes["h1"].max()
print()
for st in paper["statements"]:
    print(f"{'holds' if st['holds'] else 'FAILS'}: {st['paper']}")
failing = [st for st in paper["statements"] if not st["holds"]]
print(f"{len(failing)} of {len(paper['statements'])} statements fail")
assert len(failing) == 4

# %% [markdown]
# Four of the seven statements fail: h1's stresses change a little more with μ than the criterion allows
# (0.110 of the peak at μ = 0.3, against < 0.1), h3 has a significant dip under the apex, h2's principal
# axes turn away from h1's by 25.8° on average (criterion < 20°), and — the headline — the random heaps
# are *steeper* than h1, not flatter. The φ verdict is a lesson of its own: φ is an axis, defined modulo
# 180°, and an earlier page that averaged it over the seeds as a plain number read 18.9° and "holds".
# The pictures are on the [capstone page](../../paper.md): Fig. 2 shows the heaps, Fig. 3 the stresses
# with the seeds' spread.
#
# ## Why the slopes differ: the pour and the size
#
# The paper explains the flatter random heaps by "the impacts on the top", with "a rather large impact
# velocity" (§5), but gives neither the drop height nor the speed. dempoly's default pour is gentle: the
# particles leave a source 8 spacings above the top at 0.2 m/s and hit at about 0.4 m/s. The pour study
# (`python -m benchmarks.heap_pour`, [benchmark results](../../benchmarks.md)) varied the height of the
# source at base 50, and ran the default pour at base 30 as well.

# %% tags=["remove-cell"]
pour50 = json.loads((RESULTS / "heap-pour-base50-xeon-2core.json").read_text())["table"]
pour30 = json.loads((RESULTS / "heap-pour-base30-xeon-2core.json").read_text())["table"]
impact = np.array([row["impact_speed_m_s"] for row in pour50])
slope = np.array([row["angle_of_repose_deg"]["mean"] for row in pour50])
spread = np.array([row["angle_of_repose_deg"]["std"] for row in pour50])
gentle = [row for row in (*pour30, *pour50) if row["clearance"] == 8.0]
sizes = {30: gentle[0], 50: gentle[1]}
for v, a, e in zip(impact, slope, spread, strict=True):
    print(f"base 50, impact {v:.2f} m/s: slope {a:.1f} ± {e:.1f}°")
for base, row in sizes.items():
    print(f"default pour, base {base}: {row['angle_of_repose_deg']['mean']:.1f}°, ", end="")
print(f"base 100: {slopes['h2'].mean():.1f}°")
# the faster the impact, the flatter the heap: each step down is larger than the spreads' mean
assert np.all(np.diff(slope) < 0)

fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4), dpi=110)
left.errorbar(impact, slope, yerr=spread, fmt="o-", capsize=4, color="C1", label="h2, base 50 (4 seeds)")
left.axhline(30, color="C0", ls="--", label="h1 (30° by construction)")
left.set(xlabel="impact speed (m/s)", ylabel="slope atan(2H/W) (°)", title="the pour decides the slope")
left.legend()
bases = [30, 50, 100]
mean_by_base = [sizes[30]["angle_of_repose_deg"]["mean"], sizes[50]["angle_of_repose_deg"]["mean"]]
std_by_base = [sizes[30]["angle_of_repose_deg"]["std"], sizes[50]["angle_of_repose_deg"]["std"]]
mean_by_base.append(slopes["h2"].mean())
std_by_base.append(slopes["h2"].std(ddof=1))
right.errorbar(
    bases, mean_by_base, yerr=std_by_base, fmt="s-", capsize=4, color="C1", label="h2, seed mean ± std"
)
for kind, colour, at in (("h2", "C1", 97), ("h3", "C2", 103)):
    right.plot(
        np.full(slopes[kind].size, at), slopes[kind], ".", color=colour, alpha=0.6, label=f"{kind} seeds"
    )
right.axhline(30, color="C0", ls="--")
right.set(xlabel="base (particles)", ylabel="slope (°)", title="and so does the size (impact 0.42 m/s)")
right.legend(fontsize=8)
fig.tight_layout()
fig.savefig(OUT / "09_pour.png")

# %% [markdown]
# The faster pour flattens the heap: at 1.38 m/s h2 comes out at 24.8 ± 1.1°, flatter than h1, as the
# paper says. At the gentle pour the heap gets steeper as it grows (30.4° at base 30, 32.4° at 50, 36.0° at
# 100). So the paper's statement is reproduced only with a pour the paper does not specify.
#
# ## Why reproducing a paper can fail
#
# Nothing above says that the model is wrong: the h1 statics and the contact physics are checked to the
# per-mille in the earlier tutorials and on the [validation page](../../validation.md). A reproduction fails
# for reasons that live outside the force law:
#
# - **What the paper leaves out.** The drop height and speed of the pour decide the slope, and the paper
#   gives neither. "Particles of about 1 mm" may mean one size or a spread of sizes.
# - **Equal particles crystallise.** Poured equal 12-gons settle into hexagonal domains with slip lines
#   between them (the heaps of Fig. 2 on the capstone page): a granular crystal can stand steeper than a
#   disordered pile. A spread of sizes would break the domains up; that has not been tested yet.
# - **Size and seeds.** A heap of 200 particles is not a heap of 2000, and one seed is not a result: h2's
#   eight seeds span 30° to 39°, and the slope correlates with the number of particles the seed
#   happened to pour onto the fixed base.
# - **Criteria fixed in advance.** "Barely changes" and "similar" need numbers before the run; two of the
#   verdicts moved between six and eight seeds, so those close to their criterion are not robust.
#
# The open questions — the impact speed and the sizes — are what the next run has to vary.

# %% [markdown]
# ## Exercises
#
# Each exercise has a difficulty mark (★ to ★★★), a hint and a worked solution, run when this page
# was built at the size the test suite checks. Try first, then open them; all solutions are also on the
# [solutions page](../../solutions.md).
#
# ### Exercise 9.1: friction ★★
#
# Build h1 at the same base with μ = 0.3 and μ = 0.6. The paper: the stress "did not change noticeably with
# the friction coefficient". How large is the largest change of $S_{zz}$? At base 100 the capstone page
# measured 0.110 of the peak at μ = 0.3, just over its criterion of 0.1: does your smaller heap agree?
#
# :::{dropdown} Hint
# Take `profile().S_zz` for each μ and compare bin by bin with μ = 0, relative to the peak.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/09_heaps.py
# :pyobject: exercise_1
# ```
#
# ```{glue} solution-1
# ```
# ::::
#
# ### Exercise 9.2: size ★★
#
# Compare $S_{zz}$ in the middle with the weight of the column above it per unit width, $\rho g \phi_A H$
# ($\phi_A$ the area fraction, $H$ the heap's height), for two bases.
#
# :::{dropdown} Hint
# The lattice's area fraction is a 12-gon's area over the hexagonal cell, $(\sqrt3/2)d^2$; the height comes
# from the highest centre.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/09_heaps.py
# :pyobject: exercise_2
# ```
#
# ```{glue} solution-2
# ```
# ::::
#
# ### Exercise 9.3: relaxation ★
#
# Stop the relaxation early (`max_relax_time`): how far is the floor force from the weight? Is $S_{xz}$
# still odd in $x$ — and why?
#
# :::{dropdown} Hint
# `h1(max_relax_time=...)` stops the relaxation while the heap still rings. For the symmetry ask what in the
# setup could break it.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/09_heaps.py
# :pyobject: exercise_3
# ```
#
# ```{glue} solution-3
# ```
# ::::
#
# **Next:** [tutorial 10, speed: three engines, one step profiled, scaling with N](10_speed.py). Back:
# [tutorial 8](08_stress.py), [the course](../../tutorials.md), [the model](../../model.md), [the
# API](../../api.md).

# %% tags=["remove-cell"]
plt.close("all")  # after the figures were shown: a script run keeps no figures open
results = {
    "weight_error": floor_z / weight - 1,
    "S_zz": S_zz,
    "S_xz": S_xz,
    "phi": phi,
    "n_particles": s["n_particles"],
    "paper_slopes": {kind: float(v.mean()) for kind, v in slopes.items()},
    "pour_slopes": slope,
}

# %% tags=["remove-cell", "solutions"]
# the executed solutions for the dropdowns above; the test suite skips this cell and checks the solutions
import sys  # noqa: E402

import dempoly  # noqa: E402

sys.path.insert(0, str(Path(dempoly.__file__).resolve().parents[1] / "tutorials" / "solutions"))
import show  # noqa: E402

show.solutions("09_heaps")
