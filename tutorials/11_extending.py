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
# # 11. Extending dempoly: a contact law and a scene of your own, validated
#
# **Learning goals.** You can
#
# - write a new contact law as a small pure function, in the style of `dempoly.contact`;
# - drive it with dempoly's geometry (`overlap`) and integrators (which only ever see a force function);
# - validate it the way `validation/` does: a lab protocol with setup, theory, measurement and a stated
#   tolerance;
# - build a new scene from `Scene.add_body` / `add_wall` and check a conservation law on it.
#
# **The architecture that makes this easy.** A contact law is a pure function of the
# geometry and the parameters, usable on one pair or on arrays. An integrator receives an acceleration
# function `accel(q, qdot)` and never imports a contact law. So a new law can be tried out without touching
# an engine: compute the geometry with `dempoly.overlap`, the force with your function, and hand the
# accelerations to `Gear6` or `Verlet`. (Putting it into the engines means editing
# `dempoly.contact.pair_force`, which all three engines share; the engine tests then check that they
# still agree bit for bit.)
#
# **The new law.** A depth-based linear spring–dashpot, the classic DEM law for discs: the overlap depth
# is estimated from the area and the chord, $\delta = A/|\mathbf c|$, and
#
# $$F_n = k\,\delta - c\,u_n .$$
#
# For a face-on contact $\delta$ is the true depth, so the collision is a damped linear oscillator:
# $t_c = \pi/\omega_d$, $\omega_d = \sqrt{k/m - (c/2m)^2}$, $e = \exp(-c\,t_c/2m)$.
#
# The API used here: {py:class}`dempoly.ContactParams`, {py:func}`dempoly.overlap`,
# {py:mod}`dempoly.integrators`, {py:mod}`dempoly.conformance`; the [model page](../../model.md) has the
# equations.

# %%
import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from dempoly import ContactParams, Scene, Simulation, overlap, suggest_dt
from dempoly.geometry import world_vertices
from dempoly.integrators import Gear6

# %% tags=["remove-cell"]
SMOKE = os.environ.get("DEMPOLY_TUTORIAL_SIZE") == "smoke"
OUT = Path(os.environ.get("DEMPOLY_TUTORIAL_OUT", "tutorial-out"))
OUT.mkdir(parents=True, exist_ok=True)


# %%
def linear_spring_dashpot(area, chord_length, u_n, k, c):
    """Normal force (N) of the depth-based law: k·A/|c| − c·u_n. Scalars or arrays alike.

    ``area`` in m², ``chord_length`` |c| in m, ``u_n`` the normal relative velocity (m/s, negative while
    approaching), ``k`` in N/m, ``c`` in N s/m.
    """
    return k * area / chord_length - c * u_n


# %% [markdown]
# ## Driving it: one square against a wall
#
# State: the square's height and vertical velocity (angle locked). The acceleration function builds the
# world polygon, asks `overlap` for the geometry and applies the law along the normal.

# %%
SIDE, DENSITY = 1e-3, 5000.0
MASS = DENSITY * SIDE**2
K_SPRING = 5e6  # N/m
square = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * SIDE / 2
wall = np.array([[-2e-3, -1e-3], [2e-3, -1e-3], [2e-3, 0.0], [-2e-3, 0.0]])


def make_accel(c):
    def accel(q, qdot):
        body = world_vertices(square, (0.0, q[0]), 0.0)
        ov = overlap(body, wall)
        if ov is None:
            return np.array([-0.0])  # no gravity: free flight
        f_n = linear_spring_dashpot(ov.area, np.hypot(*ov.chord), qdot[0] * -ov.normal[1], K_SPRING, c)
        return np.array([-f_n * ov.normal[1] / MASS])  # the wall pushes the body along −n

    return accel


def collide(c, v=0.3, per_contact=200):
    omega0 = np.sqrt(K_SPRING / MASS)
    dt = np.pi / omega0 / per_contact
    q, qdot = np.array([SIDE / 2 + 3.3 * v * dt]), np.array([-v])
    gear, accel = Gear6(), make_accel(c)
    extra = gear.init(q, qdot, accel, dt)
    t, heights = 0.0, []
    while t < 1.5 * np.pi / omega0:
        q, qdot, extra = gear.step(q, qdot, extra, accel, dt)
        t += dt
        heights.append((t, q[0]))
    times, y = np.array(heights).T
    depth = SIDE / 2 - y
    k0, k1 = np.flatnonzero(depth > 0)[[0, -1]]

    def crossing(k):  # δ = 0 between steps k and k + 1 (linear interpolation)
        return times[k] - depth[k] * (times[k + 1] - times[k]) / (depth[k + 1] - depth[k])

    return crossing(k1) - crossing(k0 - 1), qdot[0] / v, (times, depth)


# %% [markdown]
# ## Validation as a lab protocol
#
# **Setup:** a 1 mm square, face down, hits a wall at 0.3 m/s; $k = 5\cdot10^6$ N/m, 200 steps per contact.
# **Theory:** $t_c = \pi/\omega_d$, $e = \exp(-c\,t_c/2m)$. **Tolerance:** 1e-3 relative for $t_c$ (the
# crossings are interpolated between steps, Gear's error at 200 steps per contact is ~1e-6) and 1e-3 for $e$
# with damping (the dashpot switches on inside a step: an error of order $(c/m)\,\Delta t$).

# %%
protocol = []
for zeta in (0.0, 0.05, 0.2):
    c = 2 * zeta * np.sqrt(K_SPRING * MASS)  # damping ratio ζ = c / (2 sqrt(k m))
    t_c, e, trace = collide(c)
    omega_d = np.sqrt(K_SPRING / MASS - (c / (2 * MASS)) ** 2)
    t_theory, e_theory = np.pi / omega_d, np.exp(-c * np.pi / omega_d / (2 * MASS))
    case = {
        "case": f"linear law, ζ = {zeta}",
        "measured": (t_c, e),
        "expected": (t_theory, e_theory),
        "passed": abs(t_c / t_theory - 1) < 1e-3
        and abs(e - e_theory) < 1e-3 + 2 * c / MASS * np.pi / omega_d / 200,
    }
    protocol.append(case)
    print(f"{case['case']}: t_c = {t_c:.5e} s (theory {t_theory:.5e}), e = {e:.4f} (theory {e_theory:.4f})")
assert all(case["passed"] for case in protocol)

# %% [markdown]
# In the project this check would be a case in `validation/`, where the `report` fixture records it in
# `validation-report/report.md`:
#
# ```python
# def test_linear_law_contact_time(report):
#     with report.case("linear_law.flat", setup="1 mm square face down on a wall, 0.3 m/s",
#                      theory="t_c = pi / omega_d, e = exp(-c t_c / 2m)") as case:
#         t_c, e, _ = collide(c)
#         case.record(measured=t_c, expected=t_theory, tolerance=1e-3,
#                     passed=abs(t_c / t_theory - 1) < 1e-3)
#     assert case.passed, case.summary
# ```
#
# ## A scene of your own: a row of squares (Newton's cradle)
#
# Five squares in a row, face to face, without gravity; the first one hits the row at 0.2 m/s. No walls and
# no gravity, so the total momentum must be conserved *exactly* in every step (every contact force acts
# on both partners with opposite signs) and the energy may only decrease (damping).

# %%
cradle = Scene(gravity=(0.0, 0.0), params=ContactParams(Y=1e7, gamma_n=0.05))
count = 5 if SMOKE else 9
for k in range(count):
    cradle.add_body(square, (k * (SIDE + 1e-9), 0.0), rotation=False)
cradle.add_body(square, (-SIDE - 2e-6, 0.0), velocity=(0.2, 0.0), rotation=False)
sim = Simulation(cradle, dt=suggest_dt(cradle))
momentum, energy, times = [], [], []


def watch(s):
    times.append(s.time)
    momentum.append(np.sum(s.model.mass[:, None] * s.state.qdot[:, 0:2], axis=0))
    energy.append(s.kinetic_energy())


watch(sim)
sim.run(until=1.5e-3 if SMOKE else 4e-3, observers=[(watch, 10)])
momentum, energy = np.array(momentum), np.array(energy)
p0 = momentum[0, 0]
drift = np.max(np.abs(momentum - momentum[0]), axis=0) / p0
print(
    f"momentum drift: {drift} of the initial momentum; energy now {energy[-1] / energy[0]:.3f} of the start"
)
print("final velocities (m/s):", sim.state.qdot[:, 0].round(4))
assert np.all(drift < 1e-12)  # forces come in equal and opposite pairs: rounding only
# kinetic energy is stored in the overlaps during contacts, so it is not monotonic; at the end, after the
# last contact, damping has taken some and none was created
assert energy[-1] < energy[0]
assert sim.state.qdot[-2, 0] > 0.5 * 0.2  # the far end of the row flies off with most of the momentum

# %% mystnb={"image": {"alt": "depth of a square under the new law; Newton's cradle energy and momentum"}}
fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), dpi=110)
times_c, depth = collide(2 * 0.2 * np.sqrt(K_SPRING * MASS))[2]
axes[0].plot(times_c * 1e6, depth * 1e6)
axes[0].axhline(0, color="0.7", lw=0.5)
axes[0].set_xlabel("t (µs)")
axes[0].set_ylabel("depth δ (µm)")
axes[0].set_title("the new law: a square on a wall, ζ = 0.2")
axes[1].plot(np.array(times) * 1e3, energy / energy[0], label="kinetic energy / start")
axes[1].plot(np.array(times) * 1e3, momentum[:, 0] / p0, "--", label="momentum / start")
axes[1].set_xlabel("t (ms)")
axes[1].set_ylabel("relative to the start (1)")
axes[1].set_title(f"Newton's cradle of {count + 1} squares")
axes[1].legend()
fig.tight_layout()
fig.savefig(OUT / "11_extending.png", bbox_inches="tight")

# %% [markdown]
# ## Exercises
#
# Each exercise has a difficulty mark (★ to ★★★), a hint and a worked solution, run when this page
# was built at the size the test suite checks. Try first, then open them; all solutions are also on the
# [solutions page](../../solutions.md).
#
# ### Exercise 11.1: a Hertz-like law ★★★
#
# Write $F_n = k\,\delta^{3/2}$ and check its collision time against the power-law formula of tutorial 3.
#
# :::{dropdown} Hint
# Tutorial 3 gives the collision time of $F = k\delta^\beta$ in closed form; for $\beta = 3/2$ it scales as
# $v^{-1/5}$.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/11_extending.py
# :pyobject: exercise_1
# ```
#
# ```{glue} solution-1
# ```
# ::::
#
# ### Exercise 11.2: the depth estimate ★★
#
# For a square at 45° pressed corner first, compare $A/|\mathbf c|$ with the true depth. By what factor is
# it off?
#
# :::{dropdown} Hint
# A 45° corner pressed by δ overlaps in a right isosceles triangle: area $\delta^2$, chord $2\delta$.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/11_extending.py
# :pyobject: exercise_2
# ```
#
# ```{glue} solution-2
# ```
# ::::
#
# ### Exercise 11.3: the cradle with friction ★★
#
# Give the squares $\mu = 0.3$ and rotation. Is the momentum still conserved?
#
# :::{dropdown} Hint
# Add up $m\mathbf v$ over the bodies before and after; contact forces, tangential or not, come in opposite
# pairs.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/11_extending.py
# :pyobject: exercise_3
# ```
#
# ```{glue} solution-3
# ```
# ::::
#
# **Next:** the [capstone page](../../paper.md). Back: [tutorial 10](10_speed.py), [the
# course](../../tutorials.md), [the model](../../model.md), [the API](../../api.md).

# %% tags=["remove-cell"]
results = {"protocol": protocol, "momentum_drift": drift}

# %% tags=["remove-cell", "solutions"]
# the executed solutions for the dropdowns above; the test suite skips this cell and checks the solutions
import sys  # noqa: E402

import dempoly  # noqa: E402

sys.path.insert(0, str(Path(dempoly.__file__).resolve().parents[1] / "tutorials" / "solutions"))
import show  # noqa: E402

show.solutions("11_extending")
