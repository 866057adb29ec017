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
# # 2. One contact, every force by hand
#
# **Learning goals.** You can compute, for one contact of two moving polygons,
#
# - the elastic force $F_e = Y A / l$ with the characteristic length $l$;
# - the viscous damping force for bodies that *move*, from the relative velocity at the force point;
# - one step of the Cundall–Strack tangential spring and its Coulomb cap;
# - the torques on both bodies;
#
# and you can check each number against what a `Simulation` computes, stage by stage.
#
# **Theory** (paper §2.1–2.2; [the model](../../model.md)). With the force point $S_{ij}$ and the centres of
# mass $C_i$, $C_j$ the lever arms are $\mathbf r_i = S_{ij} - C_i$, $\mathbf r_j = S_{ij} - C_j$ and
#
# $$F_e = \frac{Y A}{l},\quad l = 2(|\mathbf r_i| + |\mathbf r_j|), \qquad
#   F_v = -\gamma_n \sqrt{Y m_\mathrm{red}}\; u_n,\quad m_\mathrm{red} = \frac{m_i m_j}{m_i + m_j},$$
#
# where $\mathbf u = (\mathbf v_j + \omega_j \times \mathbf r_j) - (\mathbf v_i + \omega_i \times
# \mathbf r_i)$ is the velocity of $j$ relative to $i$ at $S_{ij}$, $u_n = \mathbf u\cdot\mathbf n$
# (negative while approaching), $u_t = \mathbf u \cdot \mathbf t$ with $\mathbf t = (-n_y, n_x)$.
# The tangential force $\xi$ is a spring that lives as long as the contact:
#
# $$\xi \leftarrow \xi - k_t Y u_t\,\Delta t, \qquad |\xi| \le \mu \max(F_n, 0),\quad F_n = F_e + F_v.$$
#
# The force on $j$ is $\mathbf F = F_n \mathbf n + \xi \mathbf t$ ($i$ gets $-\mathbf F$), and the torques
# are $\tau_j = \mathbf r_j \times \mathbf F$, $\tau_i = \mathbf r_i \times (-\mathbf F)$.
#
# The API used here: {py:class}`dempoly.Scene`, {py:class}`dempoly.Simulation`,
# {py:class}`dempoly.ContactParams`, {py:func}`dempoly.overlap`; the [model page](../../model.md) has the
# equations.

# %%
import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from dempoly import ContactParams, Scene, Simulation, overlap, regular_polygon

# %% tags=["remove-cell"]
SMOKE = os.environ.get("DEMPOLY_TUTORIAL_SIZE") == "smoke"
OUT = Path(os.environ.get("DEMPOLY_TUTORIAL_OUT", "tutorial-out"))
OUT.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## The scene: two 12-gons that overlap and move
#
# Body $j$ approaches $i$ at 0.5 m/s (an impact speed of a poured heap), slides past it at 0.2 m/s
# and spins; $i$ turns the other way.

# %%
radius, density = 0.5e-3, 5000.0
body = regular_polygon(12, radius)
params = ContactParams(Y=1e7, gamma_n=0.1, mu=0.3, k_t=0.1)
c_i, c_j = np.array([0.0, 0.0]), np.array([0.96e-3, 0.05e-3])
v_i, w_i = np.array([0.0, 0.0]), -3.0  # m/s, rad/s
v_j, w_j = np.array([-0.5, 0.2]), 5.0

scene = Scene(gravity=(0.0, 0.0), params=params)
scene.add_body(body, c_i, velocity=v_i, omega=w_i, density=density)
scene.add_body(body, c_j, angle=0.1, velocity=v_j, omega=w_j, density=density)
dt = 1e-6
sim = Simulation(scene, dt=dt, engine="reference")

# %% [markdown]
# ## By hand, from the geometry alone

# %%
P_i = body + c_i
turn = np.array([[np.cos(0.1), -np.sin(0.1)], [np.sin(0.1), np.cos(0.1)]])
P_j = body @ turn.T + c_j
ov = overlap(P_i, P_j)
n = ov.normal
t = np.array([-n[1], n[0]])
r_i, r_j = ov.centroid - c_i, ov.centroid - c_j
length = 2 * (np.hypot(*r_i) + np.hypot(*r_j))
F_e = params.Y * ov.area / length

mass = density * 0.5 * 12 * radius**2 * np.sin(2 * np.pi / 12)  # ρ A · (thickness 1 m)
m_red = mass * mass / (mass + mass)


def spin(w, r):
    """ω × r in 2D: ω (−r_y, r_x)."""
    return w * np.array([-r[1], r[0]])


u = (v_j + spin(w_j, r_j)) - (v_i + spin(w_i, r_i))
u_n, u_t = u @ n, u @ t
F_v = -params.gamma_n * np.sqrt(params.Y * m_red) * u_n
F_n = F_e + F_v
xi_free = -params.k_t * params.Y * u_t * dt  # one step from ξ = 0
cap = params.mu * max(F_n, 0.0)
xi = np.clip(xi_free, -cap, cap)
F = F_n * n + xi * t


def cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


tau_i, tau_j = cross(r_i, -F), cross(r_j, F)
print(f"A = {ov.area:.4e} m², l = {length:.4e} m, F_e = {F_e:.5e} N")
print(f"u_n = {u_n:.4e} m/s (approaching), F_v = {F_v:.5e} N, F_n = {F_n:.5e} N")
print(f"u_t = {u_t:.4e} m/s, ξ after one step = {xi:.5e} N (cap μF_n = {cap:.3e} N)")
print(f"torques: τ_i = {tau_i:.4e} N m, τ_j = {tau_j:.4e} N m")

# %% [markdown]
# ## The same contact inside the simulation, stage by stage
#
# A step evaluates forces in named stages (see `dempoly.simulation`): the broad phase gives candidate
# pairs, the engine's narrow phase their geometry, its contact law the forces. We call the stages
# ourselves at the current state. The reference engine is plain Python; the numbers must agree with
# ours to rounding (1e-12 relative: the same formulas, summed in a different order).

# %%
q, qdot = sim.state.q, sim.state.qdot
candidates = sim.neighbour_list.candidates(q[:, 0:2])
geometry = sim.engine.narrow_phase(q, candidates)
ev = sim.engine.contact_law(geometry, q, qdot, sim.state.history, dt, friction=True, rotation=True)
c = ev.contacts
print(f"simulation: F_n = {c.fn[0]:.5e} N, ξ = {c.ft[0]:.5e} N, torques {ev.torque}")
checks = {
    "area": (geometry.area[0], ov.area),
    "F_n": (c.fn[0], F_n),
    "xi": (c.ft[0], xi),
    "force on j": (ev.force[1], F),
    "force on i": (ev.force[0], -F),
    "tau_i": (ev.torque[0], tau_i),
    "tau_j": (ev.torque[1], tau_j),
}
for name, (simulated, by_hand) in checks.items():
    assert np.allclose(simulated, by_hand, rtol=1e-12, atol=1e-12 * abs(F_n)), name
# the damping matters here: it is a sizeable part of F_n, so a bodies-at-rest check would miss it
assert abs(F_v) > 0.05 * F_e

# %% [markdown]
# ## The Coulomb cap
#
# A spring stretched by one step is far below $\mu F_n$. Make $j$ slide a hundred times faster and one
# step stretches it past the cap: $\xi$ stays on $\mu F_n$, with the sign that opposes the sliding.

# %%
fast = qdot.copy()
fast[1, 0:2] = v_j + 20.0 * t  # m/s along the tangent
ev_fast = sim.engine.contact_law(geometry, q, fast, sim.state.history, dt, friction=True, rotation=True)
fn_fast, ft_fast = ev_fast.contacts.fn[0], ev_fast.contacts.ft[0]
print(f"sliding fast: ξ = {ft_fast:.4e} N, μ F_n = {params.mu * fn_fast:.4e} N")
assert ft_fast == -params.mu * fn_fast  # on the cap exactly, opposing u_t > 0

# %% [markdown]
# ## Damping in motion
#
# Over a whole collision (no gravity, no friction: `mu=0`) the two bodies bounce apart with less
# relative speed than they came in with. We record $F_n$ and the approach speed during the contact;
# while approaching ($u_n<0$) damping adds to the elastic force, while separating it subtracts.

# %% mystnb={"image": {"alt": "F_n and u_n against time in a damped collision; F_n dips below 0 at the end"}}
scene2 = Scene(gravity=(0.0, 0.0), params=ContactParams(Y=1e7, gamma_n=0.1, mu=0.0))
gap, face = 1e-6, radius * np.cos(np.pi / 12)  # turned by π/12 a face points along x
scene2.add_body(body, (-face - gap, 0.0), angle=np.pi / 12, velocity=(0.05, 0.0), rotation=False)
scene2.add_body(body, (face + gap, 0.0), angle=np.pi / 12, velocity=(-0.05, 0.0), rotation=False)
sim2 = Simulation(scene2, dt=2e-7, engine="numpy")
trace = {"t": [], "fn": [], "u_n": []}


def record(s):
    contacts = s.contacts()
    trace["t"].append(s.time)
    trace["fn"].append(contacts.fn[0] if len(contacts.fn) else 0.0)
    trace["u_n"].append(s.state.qdot[1, 0] - s.state.qdot[0, 0])


sim2.run(until=2.5e-4, observers=[(record, 5)])
u_out = sim2.state.qdot[1, 0] - sim2.state.qdot[0, 0]
print(f"relative speed in 0.1 m/s, out {u_out:.4f} m/s: restitution e = {u_out / 0.1:.3f}")
assert 0.0 < u_out / 0.1 < 1.0  # damped: bounces, but slower

fig, ax = plt.subplots(figsize=(6, 3.5), dpi=110)
ax.plot(np.array(trace["t"]) * 1e3, np.array(trace["fn"]), label="$F_n$ on j")
ax2 = ax.twinx()
ax2.plot(np.array(trace["t"]) * 1e3, trace["u_n"], "C1--", label="$u_n$ (right axis)")
ax.set_xlabel("t (ms)")
ax.set_ylabel("normal force $F_n$ (N)")
ax2.set_ylabel("relative normal velocity $u_n$ (m/s)")
ax.axhline(0, color="0.7", lw=0.5)
fig.legend(loc="center right", bbox_to_anchor=(0.85, 0.5), fontsize=8)
ax.set_title("A damped 12-gon collision: $F_n = F_e + F_v$ pulls briefly at the end")
fig.savefig(OUT / "02_collision.png", bbox_inches="tight")

# %% [markdown]
# ## Exercises
#
# Each exercise has a difficulty mark (★ to ★★★), a hint and a worked solution, run when this page
# was built at the size the test suite checks. Try first, then open them; all solutions are also on the
# [solutions page](../../solutions.md).
#
# ### Exercise 2.1: reduced length ★
#
# Repeat the by-hand computation with `ContactParams(length="reduced")`, $l = 4|\mathbf r_i||\mathbf r_j| /
# (|\mathbf r_i| + |\mathbf r_j|)$, and check the simulation.
#
# :::{dropdown} Hint
# Only $l$ changes: recompute $F_e = YA/l$ with the reduced length; the damping term stays as it was.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/02_one_contact.py
# :pyobject: exercise_1
# ```
#
# ```{glue} solution-1
# ```
# ::::
#
# ### Exercise 2.2: a wall ★★
#
# Replace body $i$ by a wall; the characteristic length becomes $l = 4|\mathbf r_i|$ and the reduced mass
# $m_j$. Check $F_n$ against the simulation.
#
# :::{dropdown} Hint
# A wall has infinite mass, so the reduced mass is the body's own mass, and the characteristic length uses
# the body's lever arm alone.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/02_one_contact.py
# :pyobject: exercise_2
# ```
#
# ```{glue} solution-2
# ```
# ::::
#
# ### Exercise 2.3: torque without friction ★
#
# With $\mu = 0$ show that the torque on $j$ is still non-zero, and that it equals $F_n\,(\mathbf r_j \times
# \mathbf n)$.
#
# :::{dropdown} Hint
# The normal force acts at $S_{ij}$, not on the line through the centres: $\mathbf r_j\times\mathbf n$
# vanishes only if $S_{ij}$ lies on that line.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/02_one_contact.py
# :pyobject: exercise_3
# ```
#
# ```{glue} solution-3
# ```
# ::::
#
# **Next:** [tutorial 3, collision time and restitution](03_collision_time.py). Back: [tutorial
# 1](01_polygons_overlap.py), [the course](../../tutorials.md), [the model](../../model.md), [the
# API](../../api.md).

# %% tags=["remove-cell"]
results = {"F_n": F_n, "xi": xi, "restitution": u_out / 0.1}

# %% tags=["remove-cell", "solutions"]
# the executed solutions for the dropdowns above; the test suite skips this cell and checks the solutions
import sys  # noqa: E402

import dempoly  # noqa: E402

sys.path.insert(0, str(Path(dempoly.__file__).resolve().parents[1] / "tutorials" / "solutions"))
import show  # noqa: E402

show.solutions("02_one_contact")
