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
# # 3. Collision time and restitution
#
# **Learning goals.** You can
#
# - explain why an area-based force law gives flat, rounded and corner contacts different force laws
#   $F \propto \delta^p$ with $p = 1, 3/2, 2$;
# - derive the collision time's dependence on the impact speed, $t_c \propto v^{(1-p)/(1+p)}$:
#   exponents $0$, $-1/5$, $-1/3$ (paper §2.1);
# - measure $t_c$ and the coefficient of restitution $e$ in a simulation and compare them with the
#   model's own law integrated independently.
#
# **Theory** (paper §2.1). A polygon pressed into a wall by $\delta$ overlaps it by an area
# $A(\delta)$: a face of length $s$ gives $A = s\delta$, a corner of interior angle $\alpha$ gives
# $A = \delta^2 \tan(\alpha/2)$, a circle of radius $\rho$ gives
# $A \approx \frac43\sqrt{2\rho}\,\delta^{3/2}$.
# With $F = Y A / l$ and a nearly constant $l$ the force is a power law $F = k\delta^p$, and energy
# conservation gives
#
# $$\delta_\max = \Big(\frac{(p+1) m v^2}{2k}\Big)^{1/(p+1)},\qquad
#   t_c = 2\frac{\delta_\max}{v}\int_0^1 \frac{dx}{\sqrt{1-x^{p+1}}} \;\propto\; v^{(1-p)/(1+p)} .$$
#
# The model is not an exact power law: the force point moves as $\delta$ grows, so $l = 4|\mathbf r_i|$
# changes, and an $n$-gon is round only once $\delta$ exceeds its sagitta $\rho(1-\cos\pi/n)$. So we do not
# compare with the ideal law alone: we integrate $m\ddot\delta = -Y A(\delta)/l(\delta) - c\dot\delta$
# with $A$ and $l$ from **shapely** (independent of dempoly's clipping) and `scipy.integrate.solve_ivp`.
#
# For a linear spring with damping $c = \gamma_n\sqrt{Y m}$: $\omega_0 = \sqrt{k/m}$, $\eta = c/2m$,
# $t_c = \pi/\sqrt{\omega_0^2 - \eta^2}$ and $e = \exp(-\eta t_c)$.
#
# The API used here: {py:class}`dempoly.Simulation`, {py:class}`dempoly.ContactParams`,
# {py:mod}`dempoly.contact`; the [model page](../../model.md) has the equations.

# %%
import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import shapely
from scipy.integrate import solve_ivp

from dempoly import ContactParams, Scene, Simulation, regular_polygon

# %% tags=["remove-cell"]
SMOKE = os.environ.get("DEMPOLY_TUTORIAL_SIZE") == "smoke"
OUT = Path(os.environ.get("DEMPOLY_TUTORIAL_OUT", "tutorial-out"))
OUT.mkdir(parents=True, exist_ok=True)

# %%
Y, DENSITY, SIDE = 1e7, 5000.0, 1e-3
SPEEDS = np.array([0.1, 0.3, 1.0]) if SMOKE else np.geomspace(0.05, 2.0, 5)  # m/s
STEPS_PER_CONTACT = 150 if SMOKE else 300

# %% [markdown]
# ## Three contacts
#
# Each body falls onto a wall at $v$ with its angle locked, so that the depth $\delta$ is a function of
# its height alone. `shape(kind)` gives the polygon (vertices about its centre of mass) and the height
# of its centre above its lowest point.

# %%
SHAPES = {
    "flat": (regular_polygon(4, SIDE / np.sqrt(2), np.pi / 4), SIDE / 2),  # face down
    "rounded": (regular_polygon(48, SIDE / 2, -np.pi / 2), SIDE / 2),  # vertex down, 48 sides
    "corner": (regular_polygon(4, SIDE / np.sqrt(2), -np.pi / 2), SIDE / np.sqrt(2)),  # corner down
}
EXPONENT = {"flat": 0.0, "rounded": -0.2, "corner": -1 / 3}
WALL = shapely.box(-2 * SIDE, -2 * SIDE, 2 * SIDE, 0.0)


def force_over_mass(kind, delta, mass):
    """Y A(δ) / l(δ) / m from shapely: l = 4|r_i|, r_i from the centre to the overlap's centroid."""
    vertices, height = SHAPES[kind]
    centre = np.array([0.0, height - delta])
    cut = shapely.Polygon(vertices + centre).intersection(WALL)
    if cut.area == 0.0:
        return 0.0
    lever = np.hypot(*(np.array(cut.centroid.coords[0]) - centre))
    return Y * cut.area / (4.0 * lever) / mass


def ode_collision(kind, v, gamma_n=0.0):
    """Duration (s) and restitution of the model's law, integrated by scipy (tensile force allowed)."""
    vertices, _ = SHAPES[kind]
    mass = DENSITY * shapely.Polygon(vertices).area
    c_over_m = gamma_n * np.sqrt(Y * mass) / mass

    def rhs(_t, y):
        return [y[1], -force_over_mass(kind, y[0], mass) - c_over_m * y[1]]

    def opened(_t, y):
        return y[0]

    opened.terminal, opened.direction = True, -1
    t_guess = 1e-3
    sol = solve_ivp(
        rhs, (0, t_guess), [1e-15, v], events=opened, rtol=1e-10, atol=1e-16, max_step=t_guess / 400
    )
    t_end = sol.t_events[0][0]
    return t_end, -sol.y_events[0][0][1] / v


def simulate(kind, v, gamma_n=0.0, t_estimate=None):
    """Duration (s), restitution and dt of one simulated collision.

    The depth δ is the body's height below its touching height; the contact opens and closes where δ
    crosses zero, found between steps by linear interpolation.
    """
    vertices, height = SHAPES[kind]
    scene = Scene(gravity=(0.0, 0.0), params=ContactParams(Y=Y, gamma_n=gamma_n))
    gap = 3.3 * v * t_estimate / STEPS_PER_CONTACT  # a few steps of free flight
    scene.add_body(vertices, (0.0, height + gap), velocity=(0.0, -v), density=DENSITY, rotation=False)
    scene.add_wall(WALL.exterior.coords[:-1])
    dt = t_estimate / STEPS_PER_CONTACT
    sim = Simulation(scene, dt=dt, engine="numpy", dt_check="ignore")
    times, depth = [0.0], [-gap]

    def record(s):
        times.append(s.time)
        depth.append(height - s.state.q[0, 1])

    sim.run(until=1.5 * t_estimate + 4 * gap / v, observers=[(record, 1)])
    times, depth = np.array(times), np.array(depth)
    inside = np.flatnonzero(depth > 0)
    first, last = inside[0], inside[-1]

    def crossing(k):  # δ = 0 between steps k and k + 1, linear interpolation: an error O(dt²)
        return times[k] - depth[k] * (times[k + 1] - times[k]) / (depth[k + 1] - depth[k])

    return crossing(last) - crossing(first - 1), sim.state.qdot[0, 1] / v, dt


# %% [markdown]
# ## Collision times against impact speed

# %% mystnb={"image": {"alt": "log-log collision time against impact speed: slopes 0, −1/5, −1/3"}}
measured = {}
for kind in SHAPES:
    rows = []
    for v in SPEEDS:
        t_ode, _ = ode_collision(kind, v)
        t_sim, e_sim, dt = simulate(kind, v, t_estimate=t_ode)
        rows.append((v, t_ode, t_sim, dt))
    measured[kind] = np.array(rows)
    v, t_ode, t_sim, dt = measured[kind].T
    slope = np.polyfit(np.log(v), np.log(t_sim), 1)[0]
    worst = np.max(np.abs(t_sim / t_ode - 1))
    print(
        f"{kind:8s}: exponent {slope:+.3f} (ideal {EXPONENT[kind]:+.3f}); "
        f"worst |t_sim/t_ode − 1| = {worst:.2e}"
    )
    # the flight on either side of a crossing is straight, so the interpolation is nearly exact; what
    # remains is the integrator's error at 150+ steps per contact (measured: ~1e-7)
    assert worst < 1e-5, kind
    # the model's law is only asymptotically a power law (l(δ), the 48-gon's facets): ±0.04
    assert abs(slope - EXPONENT[kind]) < 0.04, (kind, slope)
    measured[kind] = {"v": v, "t_ode": t_ode, "t_sim": t_sim, "exponent": slope}

fig, ax = plt.subplots(figsize=(6, 4), dpi=110)
for k, (kind, m) in enumerate(measured.items()):
    ax.loglog(m["v"], m["t_ode"] * 1e6, "-", color=f"C{k}", label=f"{kind}: model law (scipy)")
    ax.loglog(
        m["v"], m["t_sim"] * 1e6, "o", color=f"C{k}", label=f"{kind}: dempoly, slope {m['exponent']:+.2f}"
    )
ax.set_xlabel("impact speed v (m/s)")
ax.set_ylabel("collision time $t_c$ (µs)")
ax.legend(fontsize=7)
ax.set_title("Collision time: exponents 0, −1/5, −1/3")
fig.savefig(OUT / "03_collision_time.png", bbox_inches="tight")

# %% [markdown]
# ## Restitution of a damped flat contact
#
# For the square face-down, $A = s\delta$ and $l = 4(s/2 - \delta/2)$, so $k \approx Y/2$ for
# $\delta \ll s$: nearly linear, and $e \approx \exp(-\eta t_c)$ with the linear formula. The ODE with the
# model's exact $A/l$ is the stricter reference.

# %%
restitution = []
mass_square = DENSITY * SIDE**2
for gamma_n in (0.05, 0.1, 0.3):
    t_ode, e_ode = ode_collision("flat", 0.5, gamma_n)
    t_sim, e_sim, dt = simulate("flat", 0.5, gamma_n, t_estimate=t_ode)
    omega0 = np.sqrt(Y / 2 / mass_square)
    eta = gamma_n * np.sqrt(Y * mass_square) / (2 * mass_square)
    e_linear = np.exp(-eta * np.pi / np.sqrt(omega0**2 - eta**2))
    restitution.append((gamma_n, e_sim, e_ode, e_linear))
    print(f"γ_n = {gamma_n}: e simulated {e_sim:.4f}, model ODE {e_ode:.4f}, linear formula {e_linear:.4f}")
    # the damping force switches on and off inside a step: an error of order (c/m)·dt in e
    assert abs(e_sim - e_ode) < 2 * (2 * eta) * dt + 1e-3, gamma_n
    assert abs(e_ode - e_linear) < 0.01  # δ/s ≈ 1 %: the linear formula is close

# %% [markdown]
# ## Exercises
#
# Each exercise has a difficulty mark (★ to ★★★), a hint and a worked solution, run when this page
# was built at the size the test suite checks. Try first, then open them; all solutions are also on the
# [solutions page](../../solutions.md).
#
# ### Exercise 3.1: a hexagon, vertex down ★★
#
# Its contact is a corner of 120° — which exponent do you expect at small speeds? Measure it.
#
# :::{dropdown} Hint
# The exponent depends only on how the overlap area grows with the depth: a corner of any angle gives $A
# \propto \delta^2$, like the square's corner above.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/03_collision_time.py
# :pyobject: exercise_1
# ```
#
# ```{glue} solution-1
# ```
# ::::
#
# ### Exercise 3.2: restitution against γ_n ★
#
# Plot $e(\gamma_n)$ for $\gamma_n \in [0, 1]$ from the linear formula and check three points by simulation.
#
# :::{dropdown} Hint
# The curve is the linear formula of this tutorial; simulate at a low speed, where the overlap stays small
# and the contact is nearly linear.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/03_collision_time.py
# :pyobject: exercise_2
# ```
#
# ```{glue} solution-2
# ```
#
# ```{glue:figure} solution-2-figure
# :alt: restitution e against the damping γ_n: the linear formula's curve with the simulated points on it
# ```
# ::::
#
# ### Exercise 3.3: no pulling ★★
#
# With `ContactParams(tensile=False)` the normal force is clamped at zero, so the contact ends before
# $\delta = 0$. Is $e$ larger or smaller? Explain, then check.
#
# :::{dropdown} Hint
# Near the end of a contact the damping term is negative (the bodies separate) and pulls the body back; the
# clamp cuts that pull off.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/03_collision_time.py
# :pyobject: exercise_3
# ```
#
# ```{glue} solution-3
# ```
# ::::
#
# **Next:** [tutorial 4, time integration: Gear's predictor–corrector and Verlet](04_time_integration.py).
# Back: [tutorial 2](02_one_contact.py), [the course](../../tutorials.md), [the model](../../model.md), [the
# API](../../api.md).

# %% tags=["remove-cell"]
results = {kind: m["exponent"] for kind, m in measured.items()} | {"restitution": restitution}

# %% tags=["remove-cell", "solutions"]
# the executed solutions for the dropdowns above; the test suite skips this cell and checks the solutions
import sys  # noqa: E402

import dempoly  # noqa: E402

sys.path.insert(0, str(Path(dempoly.__file__).resolve().parents[1] / "tutorials" / "solutions"))
import show  # noqa: E402

show.solutions("03_collision_time")
