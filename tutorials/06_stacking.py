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
# # 6. Stacking: a pyramid with and without friction, against pymunk
#
# **Learning goals.** You can
#
# - set up a small pyramid of 12-gons on a hexagonal lattice (the geometry of the paper's heap h1);
# - work out by statics why it cannot stand without friction, and how much floor friction it needs;
# - check that the floor carries the weight of a standing pile;
# - compare with an independent rigid-body engine, pymunk (Chipmunk2D), which has no overlaps at all.
#
# **Theory** (paper §3.1). On a hexagonal lattice each body rests on two below it, at
# ±60° from the horizontal. A frictionless contact pushes only along its normal, so the two supports of a
# body of weight $W$ push it with $W/(2\sin 60°)$ each, whose horizontal parts $\pm W/(2\tan 60°)$ press
# the supports apart. The bottom row must be held by floor friction: for three rows the outer bottom
# bodies need $|F_x|/F_z = \tan 30°/2 \approx 0.29$. So with $\mu = 0$ the pyramid spreads and falls,
# with $\mu = 0.5$ it stands, and then the floor's vertical forces add up to the total weight.
#
# pymunk solves contacts as impulses with position correction: a different physics of contact, the same
# physics of rigid bodies. Results are compared in units of the size $d$ and the time $T_0 = \sqrt{d/g}$.
#
# The API used here: {py:class}`dempoly.Scene`, {py:func}`dempoly.stress.floor_forces`,
# {py:func}`dempoly.figures.plot.draw_packing`; the [model page](../../model.md) has the equations.

# %%
import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pymunk

from dempoly import ContactParams, Scene, Simulation, regular_polygon, suggest_dt
from dempoly.figures.plot import draw_packing
from dempoly.stress import floor_forces

# %% tags=["remove-cell"]
SMOKE = os.environ.get("DEMPOLY_TUTORIAL_SIZE") == "smoke"
OUT = Path(os.environ.get("DEMPOLY_TUTORIAL_OUT", "tutorial-out"))
OUT.mkdir(parents=True, exist_ok=True)

# %%
ROWS = 3 if SMOKE else 5
R, DENSITY, G = 0.5e-3, 5000.0, 9.81
H = R * np.cos(np.pi / 12)  # inradius: neighbours are 2H apart
D = 2 * H
T0 = np.sqrt(D / G)
DURATION = 4 * T0 if SMOKE else 8 * T0
particle = regular_polygon(12, R, np.pi / 12)  # faces at 0°, 30°, 60°, …: face to face on the lattice


def lattice(rows):
    """Centres of a triangle of bodies: row k has rows − k bodies, at height H + k·2H·sin 60°."""
    return [
        ((c - (rows - k - 1) / 2) * D, H + k * D * np.sin(np.pi / 3))
        for k in range(rows)
        for c in range(rows - k)
    ]


# %% [markdown]
# ## The floor friction the pyramid needs, by statics
#
# From the top row down: each body carries its weight plus the pushes from above and passes them on along
# the two ±60° normals below it. This is our own small solver, independent of dempoly.


# %%
def floor_friction_needed(rows):
    c, s = np.cos(np.pi / 3), np.sin(np.pi / 3)
    load = {}  # (row, index) -> (horizontal, vertical) pushed onto the body from above, in units of W
    for k in range(rows - 1, 0, -1):
        for j in range(rows - k):
            h, v = load.get((k, j), (0.0, 0.0))
            left, right = np.linalg.solve([[c, -c], [s, s]], [-h, v + 1.0])
            for jj, fx, fy in ((j, -left * c, -left * s), (j + 1, right * c, -right * s)):
                h0, v0 = load.get((k - 1, jj), (0.0, 0.0))
                load[(k - 1, jj)] = (h0 + fx, v0 - fy)
    return max(abs(h) / (v + 1.0) for h, v in (load.get((0, j), (0.0, 0.0)) for j in range(rows)))


needed = floor_friction_needed(ROWS)
print(f"{ROWS} rows: the outer bottom bodies need μ ≥ {needed:.3f}")
if ROWS == 3:
    assert abs(needed - np.tan(np.pi / 6) / 2) < 1e-12

# %% [markdown]
# ## dempoly
#
# Y = 1e6 N/m (ten times softer than the paper, for larger steps: statics does not depend on Y).


# %%
def dempoly_pyramid(mu):
    scene = Scene(gravity=(0.0, -G), params=ContactParams(Y=1e6, gamma_n=0.1, mu=mu))
    scene.add_wall([(-0.02, -1e-3), (0.02, -1e-3), (0.02, 0.0), (-0.02, 0.0)])
    for centre in lattice(ROWS):
        scene.add_body(particle, centre, density=DENSITY)
    sim = Simulation(scene, dt=suggest_dt(scene))
    top = []
    sim.run(until=DURATION, observers=[(lambda s: top.append((s.time, s.state.q[-1, 1])), 100)])
    return sim, np.array(top).T


dempoly_runs = {mu: dempoly_pyramid(mu) for mu in (0.0, 0.5)}
standing = dempoly_runs[0.5][0]
x_floor, f_floor = floor_forces(standing)
weight = standing.model.mass.sum() * G
print(f"μ = 0.5: floor carries {f_floor[:, 1].sum():.5e} N of the weight {weight:.5e} N")
print(f"         net horizontal floor force {f_floor[:, 0].sum():.2e} N")
# the pile still rings a little after 4 T0 (damping γ_n = 0.1): 1 %
assert abs(f_floor[:, 1].sum() / weight - 1) < 0.01
assert abs(f_floor[:, 0].sum()) < 0.01 * weight  # symmetric: no net push sideways


# %% [markdown]
# ## pymunk
#
# A dynamically similar copy: lengths in units of 1/20000 m and times ×10, so that the bodies are 20 units
# across (pymunk's defaults are tuned for such sizes); masses in kg; μ the same; no bounce.

# %%
L_SCALE, T_SCALE = 2e4, 10.0


def pymunk_pyramid(mu):
    space = pymunk.Space()
    space.gravity = (0.0, -G * L_SCALE / T_SCALE**2)
    space.iterations = 30
    floor = pymunk.Segment(space.static_body, (-400, 0), (400, 0), 0.0)
    floor.friction = mu
    space.add(floor)
    bodies = []
    for x, y in lattice(ROWS):
        verts = [tuple(v) for v in particle * L_SCALE]
        mass = DENSITY * 0.5 * 12 * R**2 * np.sin(np.pi / 6)
        body = pymunk.Body(mass, pymunk.moment_for_poly(mass, verts))
        body.position = (x * L_SCALE, y * L_SCALE)
        shape = pymunk.Poly(body, verts)
        shape.friction, shape.elasticity = mu, 0.0
        space.add(body, shape)
        bodies.append(body)
    dt = T0 * T_SCALE / 200
    top = []
    for k in range(int(DURATION * T_SCALE / dt)):
        space.step(dt)
        if k % 10 == 0:
            top.append((k * dt / T_SCALE, bodies[-1].position.y / L_SCALE))
    return np.array(top).T


pymunk_runs = {mu: pymunk_pyramid(mu) for mu in (0.0, 0.5)}

# %% [markdown]
# ## The same verdict from both engines
#
# The drop of the top body in units of $d$: without friction the pyramid collapses in both, with it it
# stands in both (the overlaps of dempoly's soft bodies are ~1e-4 d; pymunk's slop 0.005 d).

# %% mystnb={"image": {"alt": "drop of the pyramid's top body in dempoly and pymunk; the pyramids after"}}
top0 = lattice(ROWS)[-1][1]
drops = {}
for mu in (0.0, 0.5):
    drops[mu] = {
        "dempoly": (top0 - dempoly_runs[mu][1][1][-1]) / D,
        "pymunk": (top0 - pymunk_runs[mu][1][-1]) / D,
    }
    print(
        f"μ = {mu}: top body dropped by {drops[mu]['dempoly']:.4f} d (dempoly), "
        f"{drops[mu]['pymunk']:.4f} d (pymunk)"
    )
for engine in ("dempoly", "pymunk"):
    assert drops[0.5][engine] < 0.01  # stands
    assert drops[0.0][engine] > 0.3  # collapses: the top falls by more than a third of a diameter

# Until the top body lands (about 2 T0) the collapse is rigid-body motion with frictionless sliding, the
# same in both engines; after it, dempoly's bodies bounce (γ_n = 0.1 gives e ≈ 0.65) and pymunk's don't.
t_d, y_d = dempoly_runs[0.0][1]
t_p, y_p = pymunk_runs[0.0]
early = np.linspace(0.5, 1.8, 14) * T0
gap = np.max(np.abs(np.interp(early, t_d, y_d) - np.interp(early, t_p, y_p))) / D
print(f"during the fall (0.5–1.8 T0) the two top bodies' heights differ by at most {gap:.3f} d")
assert gap < 0.05  # contact stiffness and restitution differ; the rigid motion does not: 5 % of d

fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), dpi=110)
for mu, style in ((0.0, "-"), (0.5, "--")):
    t, y = dempoly_runs[mu][1]
    axes[0].plot(t / T0, (top0 - y) / D, style, color="C0", label=f"dempoly, μ = {mu}")
    t, y = pymunk_runs[mu]
    axes[0].plot(t / T0, (top0 - y) / D, style, color="C1", label=f"pymunk, μ = {mu}")
axes[0].set_xlabel("t / T0 (T0 = sqrt(d/g) = 10 ms)")
axes[0].set_ylabel("drop of the top body / d")
axes[0].legend(fontsize=7)
for ax, mu in zip(axes[1:], (0.0, 0.5), strict=True):
    draw_packing(dempoly_runs[mu][0], ax)
    ax.set_title(f"dempoly, μ = {mu}, t = {DURATION / T0:.0f} T0; red: contact forces", fontsize=9)
    ax.set_xlim(-ROWS * D * 1e3, ROWS * D * 1e3)
fig.tight_layout()
fig.savefig(OUT / "06_pyramid.png", bbox_inches="tight")

# %% [markdown]
# ## Exercises
#
# Each exercise has a difficulty mark (★ to ★★★), a hint and a worked solution, run when this page
# was built at the size the test suite checks. Try first, then open them; all solutions are also on the
# [solutions page](../../solutions.md).
#
# ### Exercise 6.1: the friction threshold ★
#
# With 3 rows, μ = 0.1, 0.2 and 0.4: does the pyramid stand? The statics above asks 0.29 of the floor; does
# the pyramid fall at 0.2, below it? Check with dempoly and explain.
#
# :::{dropdown} Hint
# Measure how far the top body drops. The 0.29 of the statics assumes that only the floor has friction: here
# the bodies' contacts have it too.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/06_stacking.py
# :pyobject: exercise_1
# ```
#
# ```{glue} solution-1
# ```
# ::::
#
# ### Exercise 6.2: floor forces ★★
#
# For the standing 3-row pyramid compare the floor's vertical force on each bottom body with the statics
# above (the frictionless answer: outer bodies carry more or less?).
#
# :::{dropdown} Hint
# Solve the statics top row down (each body's two supports push along ±60°); `floor_forces` gives the
# simulated force on each bottom body.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/06_stacking.py
# :pyobject: exercise_2
# ```
#
# ```{glue} solution-2
# ```
# ::::
#
# ### Exercise 6.3: a column ★
#
# Stack five hexagons face on face and check that the floor force equals the weight.
#
# :::{dropdown} Hint
# Hexagons face on face stack at twice the inradius; let the column settle with some damping before you read
# the floor force.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/06_stacking.py
# :pyobject: exercise_3
# ```
#
# ```{glue} solution-3
# ```
# ::::
#
# **Next:** [tutorial 7, a settling packing: the energy books and the force
# network](07_settling_packing.py). Back: [tutorial 5](05_friction.py), [the course](../../tutorials.md),
# [the model](../../model.md), [the API](../../api.md).

# %% tags=["remove-cell"]
results = {"needed_mu": needed, "drops": drops}

# %% tags=["remove-cell", "solutions"]
# the executed solutions for the dropdowns above; the test suite skips this cell and checks the solutions
import sys  # noqa: E402

import dempoly  # noqa: E402

sys.path.insert(0, str(Path(dempoly.__file__).resolve().parents[1] / "tutorials" / "solutions"))
import show  # noqa: E402

show.solutions("06_stacking")
