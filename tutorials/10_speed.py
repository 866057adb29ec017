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
# # 10. Speed: three engines, one step profiled, scaling with N
#
# **Learning goals.** You can
#
# - run one scene on the `reference`, `numpy` and `compiled` engines and check that they give
#   bit-identical trajectories;
# - time the named stages of one step (broad phase, narrow phase, contact law) and see where time goes;
# - measure how the cost per step grows with the number of bodies.
#
# **Background** ([the user guide](../../user_guide.md)). The per-pair overlap is written once, as scalar
# Python: the reference engine runs it as Python, the compiled engine compiles it with numba, and the numpy
# engine is its vectorized twin. All three do the same floating-point operations in the same order, so their
# results agree to the last bit, for any number of threads. The broad phase (a k-d tree Verlet list with a
# skin) keeps the number of candidate pairs proportional to N, so a step should cost $O(N)$. The committed
# benchmark results of this project are in `benchmarks/results/` (`python -m benchmarks`).
#
# The API used here: {py:class}`dempoly.Simulation` (`engine`, `threads`, `skin`),
# {py:mod}`dempoly.engines`; the [model page](../../model.md) has the equations.

# %%
import os
import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from dempoly import ContactParams, Scene, Simulation, regular_polygon, suggest_dt

# %% tags=["remove-cell"]
SMOKE = os.environ.get("DEMPOLY_TUTORIAL_SIZE") == "smoke"
OUT = Path(os.environ.get("DEMPOLY_TUTORIAL_OUT", "tutorial-out"))
OUT.mkdir(parents=True, exist_ok=True)

# %%
R = 0.5e-3
D = 2 * R * np.cos(np.pi / 12)


def block(n_bodies, mu=0.3, seed=0):
    """12-gons face to face on a square grid, a nanometre apart (jittered by as much), on a floor."""
    rng = np.random.default_rng(seed)
    width = int(np.ceil(np.sqrt(n_bodies)))
    scene = Scene(gravity=(0.0, -9.81), params=ContactParams(Y=1e7, gamma_n=0.1, mu=mu))
    half = width * D
    scene.add_wall([(-half, -1e-3), (half, -1e-3), (half, 0.0), (-half, 0.0)])
    for k in range(n_bodies):
        row, col = divmod(k, width)
        x = (col - (width - 1) / 2) * (D + 1e-9) + rng.uniform(-1e-9, 1e-9)
        scene.add_body(regular_polygon(12, R, np.pi / 12), (x, (D + 1e-9) * (row + 0.5)))
    return scene


# %% [markdown]
# ## Three engines, one trajectory

# %%
n_small = 9 if SMOKE else 16
steps_small = 200 if SMOKE else 400
final, timing = {}, {}
for engine in ("reference", "numpy", "compiled"):
    scene = block(n_small)
    sim = Simulation(scene, dt=suggest_dt(scene), engine=engine, threads=1)
    sim.run(steps=10)  # the compiled engine's first call loads (or compiles) its machine code
    start = time.perf_counter()
    sim.run(steps=steps_small)
    timing[engine] = (time.perf_counter() - start) / steps_small
    final[engine] = (sim.state.q.copy(), sim.state.qdot.copy(), len(sim.contacts()))
    print(f"{engine:9s}: {timing[engine] * 1e6:8.1f} µs per step, {final[engine][2]} contacts")
for engine in ("numpy", "compiled"):
    assert np.array_equal(final[engine][0], final["reference"][0]), engine  # bit for bit
    assert np.array_equal(final[engine][1], final["reference"][1]), engine
assert final["reference"][2] >= n_small  # every body touches: this compares contact physics
assert timing["compiled"] < timing["reference"]

# %% [markdown]
# ## Where one step spends its time
#
# We call the stages of a force evaluation ourselves (as tutorial 2 did), many times, on a larger block.

# %%
n_profile = 100 if SMOKE else 400
scene = block(n_profile)
stages = {}
for engine in ("numpy", "compiled"):
    sim = Simulation(scene, dt=suggest_dt(scene), engine=engine, threads=1)
    sim.run(steps=20)
    q, qdot = sim.state.q, sim.state.qdot
    repeat = 10 if SMOKE else 50
    clock = {"broad phase": 0.0, "narrow phase": 0.0, "contact law": 0.0}
    for _ in range(repeat):
        t0 = time.perf_counter()
        candidates = sim.neighbour_list.candidates(q[:, 0:2])
        t1 = time.perf_counter()
        geometry = sim.engine.narrow_phase(q, candidates)
        t2 = time.perf_counter()
        sim.engine.contact_law(geometry, q, qdot, sim.state.history, sim.dt, friction=True, rotation=True)
        t3 = time.perf_counter()
        clock["broad phase"] += t1 - t0
        clock["narrow phase"] += t2 - t1
        clock["contact law"] += t3 - t2
    stages[engine] = {k: v / repeat for k, v in clock.items()}
    print(engine, {k: f"{v * 1e6:.0f} µs" for k, v in stages[engine].items()}, f"{len(geometry)} contacts")

# %% [markdown]
# ## Scaling with N (compiled engine, one thread)

# %% mystnb={"image": {"alt": "time per stage of one step per engine; compiled time per step against N"}}
sizes = [25, 100, 400] if SMOKE else [25, 100, 400, 1600]
per_step = []
for n in sizes:
    scene = block(n)
    sim = Simulation(scene, dt=suggest_dt(scene), threads=1)
    sim.run(steps=20)
    steps = 100 if SMOKE else 200
    best = np.inf
    for _ in range(3):  # the best of three: other programs on the machine only ever add time
        start = time.perf_counter()
        sim.run(steps=steps)
        best = min(best, (time.perf_counter() - start) / steps)
    per_step.append(best)
    print(f"N = {n:5d}: {best * 1e6:8.1f} µs per step, {best / n * 1e9:6.0f} ns per body and step")
exponent = np.polyfit(np.log(sizes[1:]), np.log(per_step[1:]), 1)[0]
print(f"cost ∝ N^{exponent:.2f}")
# A Verlet list keeps it near 1, all pairs would give 2. The small blocks are still falling into contact
# (more contacts per body in the larger ones) and timings on a shared machine are noisy: < 1.8.
assert exponent < 1.8

fig, axes = plt.subplots(1, 2, figsize=(11, 4), dpi=110)
names = list(stages["numpy"])
xpos = np.arange(len(names))
for k, engine in enumerate(stages):
    axes[0].bar(xpos + 0.4 * k, [stages[engine][s] * 1e3 for s in names], 0.4, label=engine)
axes[0].set_xticks(xpos + 0.2, names)
axes[0].set_ylabel("time per force evaluation (ms)")
axes[0].set_title(f"one step's stages, N = {n_profile}")
axes[0].legend()
axes[1].loglog(sizes, np.array(per_step) * 1e3, "o-", label=f"compiled, 1 thread: N^{exponent:.2f}")
axes[1].loglog(sizes, per_step[0] * 1e3 * np.array(sizes) / sizes[0], "k:", label="∝ N")
axes[1].set_xticks(sizes, [str(n) for n in sizes])
axes[1].xaxis.set_minor_formatter(plt.NullFormatter())
axes[1].set_xlabel("number of bodies N")
axes[1].set_ylabel("wall time per step (ms)")
axes[1].set_title("scaling")
axes[1].legend()
fig.tight_layout()
fig.savefig(OUT / "10_speed.png", bbox_inches="tight")

# %% [markdown]
# ## Exercises
#
# Each exercise has a difficulty mark (★ to ★★★), a hint and a worked solution, run when this page
# was built at the size the test suite checks. Try first, then open them; all solutions are also on the
# [solutions page](../../solutions.md).
#
# ### Exercise 10.1: threads ★
#
# Time N = 1600 with `threads=1` and `threads=2`, and check that the trajectories are still bit-identical.
#
# :::{dropdown} Hint
# `Simulation(threads=...)`; compare the final states with `np.array_equal`, not `allclose`.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/10_speed.py
# :pyobject: exercise_1
# ```
#
# ```{glue} solution-1
# ```
# ::::
#
# ### Exercise 10.2: a profile ★
#
# Run `cProfile` on 20 steps of the `reference` engine at N = 100. Which function takes most of the time?
#
# :::{dropdown} Hint
# `cProfile.Profile` around `sim.run`, then `pstats.Stats(...).sort_stats('tottime')`.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/10_speed.py
# :pyobject: exercise_2
# ```
#
# ```{glue} solution-2
# ```
# ::::
#
# ### Exercise 10.3: the skin ★★
#
# Change `Simulation(skin=...)` and watch the time per step: why is there an optimum?
#
# :::{dropdown} Hint
# A larger skin rebuilds the neighbour list less often but checks more pairs every step.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/10_speed.py
# :pyobject: exercise_3
# ```
#
# ```{glue} solution-3
# ```
# ::::
#
# **Next:** [tutorial 11, extending dempoly: a contact law and a scene of your own,
# validated](11_extending.py). Back: [tutorial 9](09_heaps.py), [the course](../../tutorials.md), [the
# model](../../model.md), [the API](../../api.md).

# %% tags=["remove-cell"]
results = {"timing": timing, "exponent": exponent}

# %% tags=["remove-cell", "solutions"]
# the executed solutions for the dropdowns above; the test suite skips this cell and checks the solutions
import sys  # noqa: E402

import dempoly  # noqa: E402

sys.path.insert(0, str(Path(dempoly.__file__).resolve().parents[1] / "tutorials" / "solutions"))
import show  # noqa: E402

show.solutions("10_speed")
