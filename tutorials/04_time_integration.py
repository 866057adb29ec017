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
# # 4. Time integration: Gear's predictor–corrector and Verlet
#
# **Learning goals.** You can
#
# - write the six-value Gear predictor–corrector (the paper's "fifth order" scheme) in twenty lines and
#   check it against dempoly's;
# - measure the order of convergence of Gear and velocity Verlet;
# - find their stability limits, from the amplification matrix and by experiment;
# - compare error against cost (force evaluations) on a real DEM collision.
#
# **Theory** (paper §2; Allen & Tildesley app. E; [the model](../../model.md)). Gear keeps the scaled
# derivatives $r_k = \frac{\Delta t^k}{k!} q^{(k)}$, $k = 0\dots5$. One step:
#
# 1. *predict* with the Pascal triangle, $r_k^p = \sum_{l \ge k} \binom{l}{k} r_l$ (a Taylor step);
# 2. *evaluate* the acceleration $a$ once, at the predicted $q$ and $\dot q = r_1^p/\Delta t$;
# 3. *correct* with $\Delta = a\,\Delta t^2/2 - r_2^p$: $r_k = r_k^p + c_k \Delta$,
#    $c = (c_0, \tfrac{251}{360}, 1, \tfrac{11}{18}, \tfrac16, \tfrac1{60})$, $c_0 = 3/16$ (forces that
#    depend on velocities) or $3/20$.
#
# Velocity Verlet: $v_{1/2} = v + \tfrac{\Delta t}{2} a$, $q' = q + \Delta t\, v_{1/2}$,
# $a' = a(q', v + \Delta t a)$,
# $v' = v_{1/2} + \tfrac{\Delta t}2 a'$. Both evaluate the forces once per step: the cost of DEM.
#
# The API used here: {py:mod}`dempoly.integrators` ({py:class}`~dempoly.integrators.Gear6`,
# {py:class}`~dempoly.integrators.Verlet`), {py:class}`dempoly.Simulation`; the [model page](../../model.md)
# has the equations.

# %%
import os
from math import comb
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from dempoly import ContactParams, Scene, Simulation
from dempoly.integrators import Gear6, Verlet

# %% tags=["remove-cell"]
SMOKE = os.environ.get("DEMPOLY_TUTORIAL_SIZE") == "smoke"
OUT = Path(os.environ.get("DEMPOLY_TUTORIAL_OUT", "tutorial-out"))
OUT.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## Gear written out
#
# A damped oscillator $\ddot q = -\omega^2 q - 2\eta\dot q$, our own Gear next to dempoly's. Both start
# with $r_3 = r_4 = r_5 = 0$ (`start="zero"`) so that they do the same arithmetic.

# %%
OMEGA, ETA = 2 * np.pi, 0.3


def accel(q, qdot):
    return -(OMEGA**2) * q - 2 * ETA * qdot


PASCAL = np.array([[comb(l, k) for l in range(6)] for k in range(6)], dtype=float)
CORRECTOR = np.array([3 / 16, 251 / 360, 1.0, 11 / 18, 1 / 6, 1 / 60])


def gear_step(r, dt):
    """One Gear step on the scaled derivatives r (6, ...): predict, evaluate once, correct."""
    p = PASCAL @ r
    delta = accel(p[0], p[1] / dt) * dt**2 / 2 - p[2]
    return p + CORRECTOR.reshape((6,) + (1,) * (r.ndim - 1)) * delta


dt, steps = 0.01, 300
q0, v0 = np.array([1.0]), np.array([0.0])
r = np.zeros((6, 1))
r[0], r[1], r[2] = q0, v0 * dt, accel(q0, v0) * dt**2 / 2
gear = Gear6(start="zero")
q, qdot = q0.copy(), v0.copy()
extra = gear.init(q, qdot, accel, dt)
for _ in range(steps):
    r = gear_step(r, dt)
    q, qdot, extra = gear.step(q, qdot, extra, accel, dt)
print(f"after {steps} steps: ours q = {r[0, 0]:.15f}, dempoly q = {q[0]:.15f}")
# the same formulas; dempoly writes the predictor out as sums instead of a matrix product: rounding only
assert abs(r[0, 0] - q[0]) < 1e-13 and abs(r[1, 0] / dt - qdot[0]) < 1e-12

# %% [markdown]
# ## Order of convergence
#
# The error at $t = 2$ s against the exact solution of the damped oscillator, for halving time steps.
# dempoly's Gear starts $r_3 \dots r_5$ from the force function (`start="collocation"`, the default);
# with a zero start the start-up error would cap the order (see `Gear6.init`).


# %%
def exact(t):
    w = np.sqrt(OMEGA**2 - ETA**2)
    return np.exp(-ETA * t) * (np.cos(w * t) + ETA / w * np.sin(w * t))


def final_error(integrator, dt, t_end=2.0):
    q, qdot = np.array([1.0]), np.array([0.0])
    extra = integrator.init(q, qdot, accel, dt)
    for _ in range(round(t_end / dt)):
        q, qdot, extra = integrator.step(q, qdot, extra, accel, dt)
    return abs(q[0] - exact(t_end))


steps_list = np.array([200, 400, 800] if SMOKE else [100, 200, 400, 800, 1600])
orders = {}
errors = {}
for name, integrator in (("gear6", Gear6()), ("verlet", Verlet())):
    errors[name] = np.array([final_error(integrator, 2.0 / n) for n in steps_list])
    # the order from the finest two (at 50–100 steps per period Gear is not yet asymptotic)
    orders[name] = np.log2(errors[name][-2] / errors[name][-1])
    print(f"{name}: errors {errors[name]}, observed order {orders[name]:.2f}")
# Verlet is second order; Gear's six values give a fifth-order error for this smooth force (±0.3: the
# last halving is not quite asymptotic yet, rounding is still far below)
assert abs(orders["verlet"] - 2.0) < 0.1
assert orders["gear6"] > 4.7

# %% [markdown]
# ## Stability limit
#
# For the undamped oscillator one step is linear in the state, $x' = M(\omega\Delta t)\,x$. The method is
# stable while the spectral radius of $M$ stays $\le 1$. We build $M$ column by column from our own
# `gear_step`, find the largest stable $\omega\Delta t$ by bisection, and compare with a simulation that
# blows up beyond it. For Verlet the theory is exact: $\omega\Delta t < 2$.


# %%
def gear_matrix(omega_dt):
    global OMEGA
    saved, OMEGA = OMEGA, omega_dt  # dt = 1, ω = ωΔt
    try:
        return np.column_stack([gear_step(np.eye(6)[:, k : k + 1], 1.0)[:, 0] for k in range(6)])
    finally:
        OMEGA = saved


def limit(radius_of, lo=0.01, hi=3.0):
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if radius_of(mid) <= 1 + 1e-12 else (lo, mid)
    return lo


def gear_radius(x):
    saved = ETA
    globals()["ETA"] = 0.0
    try:
        return max(abs(np.linalg.eigvals(gear_matrix(x))))
    finally:
        globals()["ETA"] = saved


def verlet_radius(x):
    M = np.array([[1 - x**2 / 2, 1.0], [-(x**2) * (1 - x**2 / 4), 1 - x**2 / 2]])  # (q, v dt) per step
    return max(abs(np.linalg.eigvals(M)))


gear_limit, verlet_limit = limit(gear_radius), limit(verlet_radius)
print(f"stable up to ω dt = {gear_limit:.4f} (Gear6, c0 = 3/16) and {verlet_limit:.4f} (Verlet)")
assert abs(verlet_limit - 2.0) < 1e-6


def amplitude(integrator, omega_dt, steps):
    """max |q| over the first and the last 200 steps of an undamped oscillator with dt = 1."""
    q, qdot = np.array([1.0]), np.array([0.0])
    f = lambda q, v: -(omega_dt**2) * q  # noqa: E731
    extra = integrator.init(q, qdot, f, 1.0)
    trace = []
    for _ in range(steps):
        q, qdot, extra = integrator.step(q, qdot, extra, f, 1.0)
        trace.append(abs(q[0]))
    return max(trace[:200]), max(trace[-200:])


# Verlet: 3 % inside the limit nothing grows, 3 % outside it blows up
first, last = amplitude(Verlet(), 0.97 * verlet_limit, 2000)
assert last <= 1.0 + 1e-9
first, last = amplitude(Verlet(), 1.03 * verlet_limit, 400)
assert last > 1e3
# Gear: above the limit the growth per step is small; the measured rate must be the spectral radius's
steps = 5000
first, last = amplitude(Gear6(), 0.6, steps)
rate = np.log(last / first) / (steps - 200)
print(
    f"Gear at ω dt = 0.6: amplitude grows by {rate:.2e} per step; "
    f"spectral radius − 1 = {gear_radius(0.6) - 1:.2e}"
)
assert abs(rate / np.log(gear_radius(0.6)) - 1) < 0.05  # other modes decay away: a few per cent
first, last = amplitude(Gear6(), 0.9 * gear_limit, steps)
assert last <= first
print(f"as a fraction of a collision time t_c = π/ω: Gear dt < {gear_limit / np.pi:.3f} t_c")

# %% [markdown]
# Gear is far more accurate per step, but far less stable: with $t_c = \pi/\omega$, undamped, its
# amplification exceeds 1 beyond $\Delta t \approx 0.1\, t_c$ (growing slowly at first: 0.1 % per step at
# $0.19\,t_c$), against Verlet's $0.64\, t_c$. That is why `suggest_dt` uses $t_c/50$.
#
# ## Error against cost on a DEM collision
#
# A square falls face-down on a wall at 0.5 m/s, undamped; the exact rebound speed is 0.5 m/s. The error
# of the rebound speed against the number of force evaluations per collision: the force switches on
# inside a step, which lowers the observed order of *both* methods.


# %% mystnb={"image": {"alt": "errors of Gear6 and Verlet against steps and against force evaluations"}}
def rebound_error(integrator, per_contact):
    side, v = 1e-3, 0.5
    scene = Scene(gravity=(0.0, 0.0), params=ContactParams(Y=1e7, gamma_n=0.0))
    t_c = np.pi * np.sqrt(5000 * side**2 / (1e7 / 2))  # flat face on a wall: k ≈ Y/2
    dt = t_c / per_contact
    square = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * side / 2
    scene.add_body(square, (0.0, side / 2 + 2.37 * v * dt), velocity=(0.0, -v), rotation=False)
    scene.add_wall([(-2e-3, -1e-3), (2e-3, -1e-3), (2e-3, 0.0), (-2e-3, 0.0)])
    sim = Simulation(scene, dt=dt, integrator=integrator, engine="numpy", dt_check="ignore")
    sim.run(until=1.3 * t_c + 5 * dt)
    return abs(sim.state.qdot[0, 1] / v - 1.0), sim.force_evaluations


per_contact = [25, 50, 100] if SMOKE else [25, 50, 100, 200, 400, 800]
cost = {}
for name in ("gear6", "verlet"):
    cost[name] = np.array([rebound_error(name, n) for n in per_contact])
    print(name, "errors", cost[name][:, 0])
    # it converges, though not monotonically: where in a step the contact opens and closes changes with dt
    slope = np.polyfit(np.log(cost[name][:, 1]), np.log(cost[name][:, 0]), 1)[0]
    print(f"{name}: error ∝ evaluations^{slope:.1f}")
    assert slope < -0.8 and cost[name][-1, 0] < 0.02

fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), dpi=110)
for name in errors:
    axes[0].loglog(steps_list, errors[name], "o-", label=f"{name}, order {orders[name]:.1f}")
    axes[1].loglog(cost[name][:, 1], cost[name][:, 0], "o-", label=name)
axes[0].set_xlabel("steps per 2 s (= force evaluations)")
axes[0].set_ylabel("|q − q_exact| at t = 2 s (m)")
axes[0].set_title("damped oscillator, ω = 2π rad/s")
axes[1].set_xlabel("force evaluations in the whole run")
axes[1].set_ylabel("relative error of the rebound speed")
axes[1].set_title("square on a wall, 0.5 m/s")
for ax in axes:
    ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(OUT / "04_integrators.png", bbox_inches="tight")

# %% [markdown]
# ## Exercises
#
# Each exercise has a difficulty mark (★ to ★★★), a hint and a worked solution, run when this page
# was built at the size the test suite checks. Try first, then open them; all solutions are also on the
# [solutions page](../../solutions.md).
#
# ### Exercise 4.1: c0 = 3/20 ★★
#
# Repeat the stability analysis with $c_0 = 3/20$. Is the limit larger or smaller?
#
# :::{dropdown} Hint
# Build the one-step matrix of the oscillator with $c_0 = 3/20$ as the tutorial did for $3/16$, and find the
# largest $\omega\Delta t$ whose spectral radius stays at 1.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/04_time_integration.py
# :pyobject: exercise_1
# ```
#
# ```{glue} solution-1
# ```
# ::::
#
# ### Exercise 4.2: symplectic or not ★★
#
# Run the *undamped* oscillator for 10⁴ periods with $\omega\Delta t = 0.1$ and plot the energy for Gear and
# Verlet. Which one drifts?
#
# :::{dropdown} Hint
# Record $E = (v^2 + \omega^2 x^2)/2$ every step and compare the largest error in the first and the second
# half of the run.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/04_time_integration.py
# :pyobject: exercise_2
# ```
#
# ```{glue} solution-2
# ```
#
# ```{glue:figure} solution-2-figure
# :alt: the energy error of Gear6 and Verlet against time, 100 periods of an undamped oscillator
# ```
# ::::
#
# ### Exercise 4.3: half-step velocities ★★★
#
# Change Verlet to evaluate the force at $v + a\Delta t/2$ and measure its order on the damped oscillator.
#
# :::{dropdown} Hint
# Measure the order as the tutorial does: halve $\Delta t$ a few times and fit the slope of log(error)
# against log($\Delta t$).
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/04_time_integration.py
# :pyobject: exercise_3
# ```
#
# ```{glue} solution-3
# ```
# ::::
#
# **Next:** [tutorial 5, friction: the Cundall–Strack spring on an incline](05_friction.py). Back: [tutorial
# 3](03_collision_time.py), [the course](../../tutorials.md), [the model](../../model.md), [the
# API](../../api.md).

# %% tags=["remove-cell"]
results = {"orders": orders, "gear_limit": gear_limit, "verlet_limit": verlet_limit}

# %% tags=["remove-cell", "solutions"]
# the executed solutions for the dropdowns above; the test suite skips this cell and checks the solutions
import sys  # noqa: E402

import dempoly  # noqa: E402

sys.path.insert(0, str(Path(dempoly.__file__).resolve().parents[1] / "tutorials" / "solutions"))
import show  # noqa: E402

show.solutions("04_time_integration")
