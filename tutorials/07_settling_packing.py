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
# # 7. A settling packing: the energy books and the force network
#
# **Learning goals.** You can
#
# - build a scene with walls and many bodies and choose its time step with `suggest_dt`;
# - attach an *observer* to a run;
# - keep the energy books of a DEM run: kinetic + gravitational + elastic energy + the work dissipated by
#   damping and by friction stays equal to the energy at the start;
# - check that the settled packing's floor carries its weight, and read its force network.
#
# **Theory** (paper §2; [the model](../../model.md)). Per contact the force on $j$ is $F_n\mathbf n +
# \xi\mathbf t$ with $F_n = F_e + F_v$, and $\mathbf u$ is the velocity of $j$ relative to $i$ at the force
# point. The power the contact puts into the bodies' motion is $P = F_e u_n + F_v u_n + \xi u_t$:
#
# - $-F_e u_n$ goes into the overlap: the elastic energy $E_\mathrm{el} = -\int \sum_c F_e u_n\,dt$ (the area
#   law is not exactly a potential because $l$ moves with the force point, so we book the work);
# - $F_v u_n = -\gamma_n\sqrt{Y m}\,u_n^2 \le 0$ is dissipated by damping,
#   $W_\mathrm{damp} = -\int \sum_c F_v u_n\,dt$;
# - $\xi u_t$ partly charges the tangential spring, $E_t = \sum_c \xi^2/(2 k_t Y)$, and the rest is lost to
#   Coulomb sliding: $W_\mathrm{fric} = -\int \sum_c \xi u_t\,dt - E_t$.
#
# Then
# $E_\mathrm{kin} + E_\mathrm{grav} + E_\mathrm{el} + E_t + W_\mathrm{damp} + W_\mathrm{fric}$
# $= E_\mathrm{start}$, up to the error of integrating the powers between samples (which shrinks with
# $\Delta t$).
#
# The API used here: {py:func}`dempoly.stress.floor_forces`, {py:func}`dempoly.figures.plot.draw_packing`,
# {py:class}`dempoly.Simulation`; the [model page](../../model.md) has the equations.

# %%
import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from dempoly import ContactParams, Scene, Simulation, regular_polygon, suggest_dt
from dempoly.figures.plot import draw_packing
from dempoly.stress import floor_forces

# %% tags=["remove-cell"]
SMOKE = os.environ.get("DEMPOLY_TUTORIAL_SIZE") == "smoke"
OUT = Path(os.environ.get("DEMPOLY_TUTORIAL_OUT", "tutorial-out"))
OUT.mkdir(parents=True, exist_ok=True)

# %%
N_BODIES = 8 if SMOKE else 30
T_END = 0.08 if SMOKE else 0.2  # s: long enough to come to rest
Y, K_T, MU = 1e6, 0.1, 0.5  # ten times softer than the paper: larger steps
EVERY = 1  # steps between the observer's samples of the powers (try 4: the books' error grows)


def build_scene(n, seed=3):
    """``n`` 1 mm 12-gons above a floor between two side walls, on a jittered grid."""
    rng = np.random.default_rng(seed)
    scene = Scene(gravity=(0.0, -9.81), params=ContactParams(Y=Y, gamma_n=0.1, mu=MU, k_t=K_T))
    half = 3.5e-3
    scene.add_wall([(-half - 1e-3, -1e-3), (half + 1e-3, -1e-3), (half + 1e-3, 0.0), (-half - 1e-3, 0.0)])
    scene.add_wall([(-half - 1e-3, 0.0), (-half, 0.0), (-half, 30e-3), (-half - 1e-3, 30e-3)])
    scene.add_wall([(half, 0.0), (half + 1e-3, 0.0), (half + 1e-3, 30e-3), (half, 30e-3)])
    for k in range(n):
        row, col = divmod(k, 6)
        x = (col - 2.5) * 1.1e-3 + rng.uniform(-0.04e-3, 0.04e-3)  # gaps of >= 0.02 mm: no overlap
        scene.add_body(regular_polygon(12, 0.5e-3, rng.uniform(0, np.pi)), (x, 0.6e-3 + 1.2e-3 * row))
    return scene


scene = build_scene(N_BODIES)
dt = suggest_dt(scene)  # 1/50 of the stiffest flat contact's duration
sim = Simulation(scene, dt)
print(f"{N_BODIES} bodies, dt = {dt:.3g} s, engine {sim.engine_name}")

# %% [markdown]
# ## The observer that keeps the books
#
# After every step it reads the contact table (geometry and forces of the step's force evaluation) and the
# velocities, computes the three powers of every contact and adds them up with the trapezoidal rule.


# %%
def contact_powers(s):
    """Σ F_e u_n, Σ F_v u_n, Σ ξ u_t (W) and the spring energy Σ ξ²/(2 k_t Y) (J) of the open contacts."""
    c = s.contacts()
    if len(c) == 0:
        return 0.0, 0.0, 0.0, 0.0
    q, v = s.state.q, s.state.qdot
    wall = c.j < 0
    j = np.maximum(c.j, 0)
    r_i = c.point - q[c.i, 0:2]
    r_j = np.where(wall[:, None], 0.0, c.point - q[j, 0:2])
    v_i = v[c.i, 0:2] + v[c.i, 2:3] * np.column_stack([-r_i[:, 1], r_i[:, 0]])
    v_j = np.where(wall[:, None], 0.0, v[j, 0:2] + v[j, 2:3] * np.column_stack([-r_j[:, 1], r_j[:, 0]]))
    u = v_j - v_i
    n = c.normal
    t = np.column_stack([-n[:, 1], n[:, 0]])
    u_n, u_t = np.sum(u * n, axis=1), np.sum(u * t, axis=1)
    length = np.where(wall, 4 * np.hypot(*r_i.T), 2 * (np.hypot(*r_i.T) + np.hypot(*r_j.T)))
    f_e = Y * c.area / length
    f_v = c.fn - f_e
    return np.sum(f_e * u_n), np.sum(f_v * u_n), np.sum(c.ft * u_t), np.sum(c.ft**2) / (2 * K_T * Y)


books = {k: [] for k in ("t", "kinetic", "gravity", "elastic", "spring", "damping", "friction")}
running = {"last": None, "elastic": 0.0, "damping": 0.0, "friction_work": 0.0}


def keep_books(s):
    p_e, p_v, p_t, spring = contact_powers(s)
    if running["last"] is not None:
        q_e, q_v, q_t = running["last"]
        h = EVERY * s.dt
        running["elastic"] -= 0.5 * (p_e + q_e) * h
        running["damping"] -= 0.5 * (p_v + q_v) * h
        running["friction_work"] -= 0.5 * (p_t + q_t) * h
    running["last"] = (p_e, p_v, p_t)
    books["t"].append(s.time)
    books["kinetic"].append(s.kinetic_energy())
    books["gravity"].append(s.potential_energy())
    books["elastic"].append(running["elastic"])
    books["spring"].append(spring)
    books["damping"].append(running["damping"])
    books["friction"].append(running["friction_work"] - spring)


keep_books(sim)
sim.run(until=T_END, observers=[(keep_books, EVERY)])
books = {k: np.array(v) for k, v in books.items()}
print(f"{sim.state.step} steps in {sim.wall_time:.1f} s; kinetic energy now {books['kinetic'][-1]:.2e} J")

# %% [markdown]
# ## Do the books close?

# %%
total = sum(books[k] for k in ("kinetic", "gravity", "elastic", "spring", "damping", "friction"))
start = total[0]
released = books["gravity"][0] - books["gravity"].min()  # the energy gravity put into play
residual = np.max(np.abs(total - start)) / released
print(
    f"gravity released {released:.3e} J; damping took {books['damping'][-1]:.3e} J, "
    f"friction {books['friction'][-1]:.3e} J"
)
print(f"largest imbalance of the books: {residual:.2e} of the released energy")
# the powers are sampled at the force evaluation (Gear's predicted state) and integrated by the
# trapezoidal rule, so contacts that open or close between samples are booked roughly: measured 5e-4
# of what was released; 1 % allowed
assert residual < 0.01
# damping only ever dissipates (its power is −γ_n sqrt(Y m) u_n² at every contact and step)
assert np.all(np.diff(books["damping"]) >= -1e-15 * released)
assert books["friction"][-1] > 0  # friction dissipated energy too

# %% [markdown]
# ## The packing carries its weight
#
# At rest the floor (wall 0) carries the weight of the bodies, less what friction on the side walls holds.

# %%
_, f_floor = floor_forces(sim, walls=[0])
_, f_sides = floor_forces(sim, walls=[1, 2])
weight = float(np.sum(sim.model.mass) * 9.81)
print(f"weight {weight:.4e} N; floor {f_floor[:, 1].sum():.4e} N; side walls {f_sides[:, 1].sum():.4e} N")

assert books["kinetic"][-1] < 1e-2 * released  # nearly at rest
# the bodies still rock a little (kinetic energy up to 1 % of what was released): 2 %
assert abs((f_floor[:, 1].sum() + f_sides[:, 1].sum()) / weight - 1) < 0.02

# %% mystnb={"image": {"alt": "energy books of the settling packing over time; its force network"}}
fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), dpi=110)
ax = axes[0]
t_ms = books["t"] * 1e3
base = books["gravity"][0]
ax.plot(t_ms, books["kinetic"] * 1e6, label="kinetic")
ax.plot(t_ms, (books["gravity"] - base) * 1e6, label="gravitational − its start value")
ax.plot(t_ms, (books["elastic"] + books["spring"]) * 1e6, label="elastic (overlaps and springs)")
ax.plot(t_ms, books["damping"] * 1e6, label="dissipated by damping")
ax.plot(t_ms, books["friction"] * 1e6, label="dissipated by friction")
ax.plot(t_ms, (total - start) * 1e6, "k:", label="sum − start (the books' error)")
ax.set_xlabel("t (ms)")
ax.set_ylabel("energy (µJ)")
ax.legend(fontsize=7)
ax.set_title("energy books of the settling packing")
draw_packing(sim, axes[1])
axes[1].set_title(f"t = {sim.time * 1e3:.0f} ms: force network (line width ∝ F_n)")
fig.tight_layout()
fig.savefig(OUT / "07_settling.png", bbox_inches="tight")

# %% [markdown]
# ## Exercises
#
# Each exercise has a difficulty mark (★ to ★★★), a hint and a worked solution, run when this page
# was built at the size the test suite checks. Try first, then open them; all solutions are also on the
# [solutions page](../../solutions.md).
#
# ### Exercise 7.1: convergence of the books ★★
#
# Halve the time step: by how much does the books' error shrink?
#
# :::{dropdown} Hint
# Run the settling twice, with $\Delta t$ and $\Delta t/2$, and compare the books' final residual.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/07_settling_packing.py
# :pyobject: exercise_1
# ```
#
# ```{glue} solution-1
# ```
# ::::
#
# ### Exercise 7.2: without friction ★
#
# Set μ = 0. Which term disappears, and how does the packing look?
#
# :::{dropdown} Hint
# With μ = 0 the tangential springs never load: look at which column of the books stays zero.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/07_settling_packing.py
# :pyobject: exercise_2
# ```
#
# ```{glue} solution-2
# ```
# ::::
#
# ### Exercise 7.3: floor force per body ★★
#
# Print the floor's vertical force on each body touching it. Which bodies carry the most, and do they lie
# under strong force chains?
#
# :::{dropdown} Hint
# `floor_forces(sim, walls=[0])` gives the position and force of each body on the floor; compare with the
# force network `draw_packing` draws.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/07_settling_packing.py
# :pyobject: exercise_3
# ```
#
# ```{glue} solution-3
# ```
# ::::
#
# **Next:** [tutorial 8, stress: from contact forces to a tensor](08_stress.py). Back: [tutorial
# 6](06_stacking.py), [the course](../../tutorials.md), [the model](../../model.md), [the
# API](../../api.md).

# %% tags=["remove-cell"]
results = {"residual": residual, "damping": books["damping"][-1], "friction": books["friction"][-1]}

# %% tags=["remove-cell", "solutions"]
# the executed solutions for the dropdowns above; the test suite skips this cell and checks the solutions
import sys  # noqa: E402

import dempoly  # noqa: E402

sys.path.insert(0, str(Path(dempoly.__file__).resolve().parents[1] / "tutorials" / "solutions"))
import show  # noqa: E402

show.solutions("07_settling_packing")
