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
# # 5. Friction: the Cundall–Strack spring on an incline
#
# **Learning goals.** You can
#
# - explain how the tangential spring $\xi$ stores the tangential displacement of a contact, and how
#   Coulomb's cap $|\xi| \le \mu F_n$ turns sticking into sliding;
# - predict whether a block on an incline sticks or slides, and its acceleration when it slides;
# - predict when a polygon tips over instead: at $\theta > \pi/n$ for a regular $n$-gon;
# - check all three in a simulation.
#
# **Theory** (paper §2.2). Each step a contact's spring grows by the tangential relative
# displacement, $\xi \leftarrow \xi - k_t Y u_t \Delta t$, so while it sticks $\xi = k_t Y\,\Delta x_t$ (the
# displacement since the contact opened; $k_t Y$ is a stiffness in N/m). The cap $|\xi| \le \mu F_n$ makes
# it slide. On an incline of angle $\theta$ (here: gravity tilted by $\theta$, the floor level)
#
# - a block sticks iff $\tan\theta \le \mu$, with $\xi = m g \sin\theta$ on average;
# - otherwise it slides with $a = g(\sin\theta - \mu\cos\theta)$;
# - a regular $n$-gon with enough friction not to slide tips over iff $\theta > \pi/n$ (its centre of mass
#   passes over the downhill vertex): square 45°, hexagon 30°, 12-gon 15°.
#
# The API used here: {py:class}`dempoly.ContactParams` (`mu`, `k_t`), {py:func}`dempoly.suggest_dt`,
# {py:class}`dempoly.Simulation`; the [model page](../../model.md) has the equations.

# %%
import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from dempoly import ContactParams, Scene, Simulation, regular_polygon, suggest_dt

# %% tags=["remove-cell"]
SMOKE = os.environ.get("DEMPOLY_TUTORIAL_SIZE") == "smoke"
OUT = Path(os.environ.get("DEMPOLY_TUTORIAL_OUT", "tutorial-out"))
OUT.mkdir(parents=True, exist_ok=True)

# %%
G, SIDE = 9.81, 1e-3
# Ten times softer than the paper: larger steps, and none of the laws below depends on Y as long as the
# overlaps stay tiny (here ~1e-7 of the size).
Y = 1e6  # N/m
DURATION = 0.01 if SMOKE else 0.05  # s


def incline(theta, mu, body, rotation=True):
    """``body`` (vertices about its centroid, lowest face at y = −h) resting on a level floor, g tilted."""
    g = (G * np.sin(theta), -G * np.cos(theta))  # downhill is +x
    scene = Scene(gravity=g, params=ContactParams(Y=Y, gamma_n=0.1, mu=mu, k_t=0.1))
    scene.add_wall([(-0.1, -1e-3), (0.1, -1e-3), (0.1, 0.0), (-0.1, 0.0)])
    scene.add_body(body, (0.0, -body[:, 1].min()), rotation=rotation)
    return Simulation(scene, dt=suggest_dt(scene), engine="reference")  # one body: plain Python is quick


def trace(sim, every=20):
    rows = []

    def record(s):
        c = s.contacts()
        fn, ft = (c.fn.sum(), c.ft.sum()) if len(c) else (0.0, 0.0)
        rows.append((s.time, s.state.q[0, 0], s.state.qdot[0, 0], s.state.q[0, 2], fn, ft))

    sim.run(until=DURATION, observers=[(record, every)])
    return np.array(rows).T


square = regular_polygon(4, SIDE / np.sqrt(2), np.pi / 4)
mass = 5000.0 * SIDE**2  # ρ A · 1 m

# %% [markdown]
# ## Sticking: θ = 20°, μ = 0.6
#
# The block is locked against turning (`rotation=False`), the textbook block. The spring has no damping
# of its own, so the block rocks tangentially about its rest point; Coulomb slip at the start trims the
# swing below the cap. On average $\xi = m g\sin\theta$, and $\xi = k_t Y\,\Delta x$ at every instant.

# %%
theta, mu = np.radians(20), 0.6
t, x, vx, angle, fn, ft = trace(incline(theta, mu, square, rotation=False))
late = t > 0.5 * DURATION
# ft is the force on j, the wall, along t = (1, 0): the block gets −ft, uphill for ft > 0
ft_mean = ft[late].mean()
print(f"sticking: displacement {(x.max() - x.min()) * 1e9:.1f} nm; mean friction {ft_mean:.5e} N,")
print(f"          m g sin θ = {mass * G * np.sin(theta):.5e} N, μ F_n = {mu * fn[late].mean():.4e} N")
assert x.max() - x.min() < 1e-6  # it sticks: nanometres, not millimetres
# averaged over ten spring periods (2π sqrt(m / k_t Y) = 0.44 ms): 1 %
assert abs(ft_mean / (mass * G * np.sin(theta)) - 1) < 0.01
# the spring is k_t Y times the displacement from where the early slip left its zero
k_spring = 0.1 * Y
assert np.allclose(ft[late], k_spring * (x[late] - x[late].mean()) + ft_mean, rtol=0, atol=0.02 * ft_mean)

# %% [markdown]
# ## Sliding: θ = 25°, μ = 0.3
#
# Now $\tan\theta = 0.47 > \mu$: the spring sits on its cap, $|\xi| = \mu F_n$, and the block accelerates.

# %%
theta, mu = np.radians(25), 0.3
t2, x2, vx2, _, fn2, ft2 = trace(incline(theta, mu, square, rotation=False))
moving = t2 > 0.2 * DURATION
a_measured = np.polyfit(t2[moving], vx2[moving], 1)[0]
a_theory = G * (np.sin(theta) - mu * np.cos(theta))
print(f"sliding: a = {a_measured:.4f} m/s², theory g(sin θ − μ cos θ) = {a_theory:.4f} m/s²")
# the normal force rings a little after the start; a fit over the run: 1 %
assert abs(a_measured / a_theory - 1) < 0.01
assert np.allclose(np.abs(ft2[moving]), mu * np.maximum(fn2[moving], 0), rtol=1e-9)  # on the cap

# %% [markdown]
# ## Tipping: a hexagon at 22° and at 36°
#
# With $\mu = 2$ the hexagon cannot slide (tan 36° = 0.73). The ideal threshold is $\pi/6 = 30°$. In the
# area model the floor pushes at the overlap's centroid, not at the corner: as the weight's line of action
# moves downhill, the overlap becomes a thin wedge under the downhill half of the face and the hexagon
# *leans* by a few degrees before it tips, and it tips a little before 30° (the wedge's centroid is a third
# of its length inside the corner; the softer Y, the longer the wedge). So we test clearly on either side.

# %% mystnb={"image": {"alt": "friction when sticking, velocity when sliding, a hexagon leaning or tipping"}}
hexagon = regular_polygon(6, 0.6e-3)  # vertices at 0°, 60°, …: a face at the bottom
TIP_DURATION = 0.03 if SMOKE else 0.06  # s
turned = {}
for degrees in (22, 36):
    sim = incline(np.radians(degrees), 2.0, hexagon)
    rows = []

    def record_angle(s, rows=rows):
        rows.append((s.time, s.state.q[0, 2]))

    sim.run(until=TIP_DURATION, observers=[(record_angle, 50)])
    t3, angle3 = np.array(rows).T
    turned[degrees] = (t3, -np.degrees(angle3))  # downhill rotation is clockwise
    print(f"θ = {degrees}°: the hexagon turned by {turned[degrees][1][-1]:.2f}°")
t22, lean = turned[22]
assert lean.max() < 5.0  # it leans, a few degrees,
assert abs(lean[-1] - lean[t22 > 0.75 * TIP_DURATION][0]) < 0.5  # and stays there
assert turned[36][1].max() > 30.0  # over the corner, onto the next face

fig, axes = plt.subplots(1, 3, figsize=(12, 3.5), dpi=110)
axes[0].plot(t * 1e3, ft * 1e3, label="friction on the block, uphill")
axes[0].axhline(mass * G * np.sin(np.radians(20)) * 1e3, color="k", ls=":", label="m g sin θ")
axes[0].set_title("sticking, θ = 20°, μ = 0.6")
axes[0].set_ylabel("tangential force (mN)")
axes[1].plot(t2 * 1e3, vx2, label="simulation")
axes[1].plot(t2 * 1e3, a_theory * t2, "k:", label="g(sin θ − μ cos θ) t")
axes[1].set_title("sliding, θ = 25°, μ = 0.3")
axes[1].set_ylabel("downhill velocity (m/s)")
for degrees, (t3, rotation) in turned.items():
    axes[2].plot(t3 * 1e3, rotation, label=f"θ = {degrees}°")
axes[2].set_title("hexagon, μ = 2: leans, or tips near 30°")
axes[2].set_ylabel("rotation downhill (degrees)")
for ax in axes:
    ax.set_xlabel("t (ms)")
    ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(OUT / "05_friction.png", bbox_inches="tight")

# %% [markdown]
# ## Exercises
#
# Each exercise has a difficulty mark (★ to ★★★), a hint and a worked solution, run when this page
# was built at the size the test suite checks. Try first, then open them; all solutions are also on the
# [solutions page](../../solutions.md).
#
# ### Exercise 5.1: sliding against μ ★
#
# Measure the sliding acceleration at θ = 30° for μ = 0.1, 0.2, 0.4 and compare with $g(\sin\theta -
# \mu\cos\theta)$.
#
# :::{dropdown} Hint
# Fit $x(t) = x_0 + v_0 t + a t^2/2$ to the position over the sliding phase.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/05_friction.py
# :pyobject: exercise_1
# ```
#
# ```{glue} solution-1
# ```
# ::::
#
# ### Exercise 5.2: the spring's period ★★
#
# While the block sticks it swings on the spring $k_t Y$. Measure the period of $\xi(t)$ and compare with
# $2\pi\sqrt{m/(k_t Y)}$.
#
# :::{dropdown} Hint
# Record $\xi(t)$ while the block sticks and take the period from its zero crossings.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/05_friction.py
# :pyobject: exercise_2
# ```
#
# ```{glue} solution-2
# ```
# ::::
#
# ### Exercise 5.3: a 12-gon ★★
#
# Find its tipping angle by simulation (bisect between 10° and 20°) and compare with π/12.
#
# :::{dropdown} Hint
# A regular $n$-gon on a face tips when the vertical through its centre passes the lower corner. Give it
# enough friction that it cannot slide first.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/05_friction.py
# :pyobject: exercise_3
# ```
#
# ```{glue} solution-3
# ```
# ::::
#
# **Next:** [tutorial 6, stacking: a pyramid with and without friction, against pymunk](06_stacking.py).
# Back: [tutorial 4](04_time_integration.py), [the course](../../tutorials.md), [the model](../../model.md),
# [the API](../../api.md).

# %% tags=["remove-cell"]
results = {"a_measured": a_measured, "a_theory": a_theory, "friction_stick": ft_mean}

# %% tags=["remove-cell", "solutions"]
# the executed solutions for the dropdowns above; the test suite skips this cell and checks the solutions
import sys  # noqa: E402

import dempoly  # noqa: E402

sys.path.insert(0, str(Path(dempoly.__file__).resolve().parents[1] / "tutorials" / "solutions"))
import show  # noqa: E402

show.solutions("05_friction")
