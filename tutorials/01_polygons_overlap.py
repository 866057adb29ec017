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
# # 1. Polygons and their overlap
#
# **Learning goals.** After this tutorial you can
#
# - build convex polygons with dempoly and compute their area and centroid;
# - compute the overlap polygon $O = P_i \cap P_j$ of two convex polygons, its area $A$ and its
#   centroid $S_{ij}$ (the *force point*);
# - construct the contact normal from the points where the two outlines cross, and say why it is not
#   the line between the centres;
# - check all of it against an independent geometry library (shapely).
#
# **Theory** (paper §2, Fig. 1; [the model](../../model.md)). Matuttis & Luding let two overlapping polygons
# repel with a force proportional to the overlap *area*. For convex polygons the overlap is again a convex
# polygon. With its vertices $(x_k, y_k)$, $k = 1\dots m$, counter-clockwise, Green's theorem gives
#
# $$A = \frac12 \sum_k (x_k y_{k+1} - x_{k+1} y_k), \qquad
#   S = \frac{1}{6A} \sum_k (\mathbf{x}_k + \mathbf{x}_{k+1})\,(x_k y_{k+1} - x_{k+1} y_k).$$
#
# The outlines cross at (generically) two points $X_a$, $X_b$. The force acts *normal to the chord*
# $\mathbf c = X_b - X_a$: with $P_i$'s outline walked counter-clockwise, $X_a$ where it enters $P_j$,
#
# $$\mathbf n = (c_y, -c_x)/|\mathbf c| \quad\text{(from } P_i \text{ into } P_j\text{)}.$$
#
# Because $\mathbf n$ need not point through the centres of mass, a polygon contact exerts a torque even
# without friction — the main difference from round particles.
#
# The API used here: {py:func}`dempoly.overlap`, {py:func}`dempoly.regular_polygon`,
# {py:mod}`dempoly.geometry`; the [model page](../../model.md) has the equations.

# %%
import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import shapely

from dempoly import overlap, regular_polygon
from dempoly.geometry import polygon_area, polygon_centroid, world_vertices

# %% tags=["remove-cell"]
SMOKE = os.environ.get("DEMPOLY_TUTORIAL_SIZE") == "smoke"  # the test suite's small size
OUT = Path(os.environ.get("DEMPOLY_TUTORIAL_OUT", "tutorial-out"))
OUT.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## Two 12-gons, the paper's particles
#
# A regular $n$-gon of circumradius $R$ has area $A = \tfrac n2 R^2 \sin(2\pi/n)$. We place two
# 1 mm 12-gons so that they overlap by a few per cent of a diameter, the second one turned.

# %%
radius = 0.5e-3  # m: circumradius of a 1 mm 12-gon
body = regular_polygon(12, radius)
area_formula = 0.5 * 12 * radius**2 * np.sin(2 * np.pi / 12)
print(f"12-gon area: dempoly {polygon_area(body):.6e} m², formula {area_formula:.6e} m²")
assert abs(polygon_area(body) - area_formula) < 1e-12 * area_formula

c_i, c_j = np.array([0.0, 0.0]), np.array([0.95e-3, 0.12e-3])
P_i = world_vertices(body, c_i, 0.0)
P_j = world_vertices(body, c_j, 0.2)
ov = overlap(P_i, P_j)
print(f"overlap area A = {ov.area:.4e} m², force point S = {ov.centroid * 1e3} mm")
print(f"crossing points X_a, X_b = {(ov.points * 1e3).round(4).tolist()} mm")
print(f"normal n = {ov.normal.round(5)}")

# %% [markdown]
# ## The same numbers, independently
#
# shapely (GEOS) clips polygons with a different algorithm; its area and centroid must agree to
# rounding. The normal we rebuild by hand from the crossing points with the formula above.

# %%
ref = shapely.Polygon(P_i).intersection(shapely.Polygon(P_j))
area_error = abs(ov.area - ref.area) / ref.area
centroid_error = np.hypot(*(ov.centroid - np.array(ref.centroid.coords[0]))) / radius
print(f"area vs shapely: relative difference {area_error:.1e}; centroid: {centroid_error:.1e} R")
# both compute in double precision from the same vertices: agreement to ~1e-12 is the rounding level
assert area_error < 1e-10 and centroid_error < 1e-10

X_a, X_b = ov.points
chord = X_b - X_a
n_by_hand = np.array([chord[1], -chord[0]]) / np.hypot(*chord)
assert np.allclose(n_by_hand, ov.normal, atol=1e-12)
# n points from P_i into P_j, but not along the line between the centres
centre_line = (c_j - c_i) / np.hypot(*(c_j - c_i))
tilt = np.degrees(np.arccos(np.clip(n_by_hand @ centre_line, -1, 1)))
print(f"angle between n and the centre line: {tilt:.2f}°")
assert n_by_hand @ centre_line > 0 and tilt > 0.5  # 0.8° here: small, not zero

# also our own Green's-theorem sums over the overlap polygon's vertices
area_green = polygon_area(ov.polygon)
assert abs(area_green - ov.area) < 1e-12 * ov.area
assert np.allclose(polygon_centroid(ov.polygon), ov.centroid, atol=1e-15)

# %% mystnb={"image": {"alt": "12-gons P_i, P_j, their overlap O shaded, force point, crossings, normal n"}}
fig, ax = plt.subplots(figsize=(6, 5), dpi=110)
for poly, name in ((P_i, "$P_i$"), (P_j, "$P_j$")):
    closed = np.vstack([poly, poly[:1]]) * 1e3
    ax.plot(closed[:, 0], closed[:, 1], label=name)
o = np.vstack([ov.polygon, ov.polygon[:1]]) * 1e3
ax.fill(o[:, 0], o[:, 1], color="tab:red", alpha=0.5, label="overlap $O$")
s = ov.centroid * 1e3
ax.plot(*s, "k*", ms=10, label="force point $S_{ij}$")
ax.plot(*(ov.points * 1e3).T, "ko", ms=4, label="crossing points $X_a$, $X_b$")
ax.annotate("", xy=s + 0.12 * ov.normal, xytext=s, arrowprops={"arrowstyle": "->", "lw": 1.5})
ax.text(*(s + 0.13 * ov.normal), "$\\mathbf{n}$")
ax.plot(*(np.array([c_i, c_j]) * 1e3).T, "k:", lw=0.8, label="centre line")
ax.set_xlim(0.2, 0.75)
ax.set_ylim(-0.25, 0.35)
ax.set_aspect("equal")
ax.set_xlabel("x (mm)")
ax.set_ylabel("z (mm)")
ax.legend(fontsize=7, loc="lower left")
ax.set_title("Overlap polygon, force point and chord normal")
fig.savefig(OUT / "01_overlap.png", bbox_inches="tight")

# %% [markdown]
# ## Many random pairs
#
# One example proves little. Random convex polygons (regular $n$-gons of random size, position and
# orientation, $n = 3\dots 16$) pressed into each other: dempoly's area and centroid against shapely.

# %%
rng = np.random.default_rng(1)
pairs = 40 if SMOKE else 1000
worst_area = worst_centroid = 0.0
for _ in range(pairs):
    P = regular_polygon(int(rng.integers(3, 17)), rng.uniform(0.3, 1.0), rng.uniform(0, np.pi))
    Q = regular_polygon(int(rng.integers(3, 17)), rng.uniform(0.3, 1.0), rng.uniform(0, np.pi))
    Q = Q + rng.uniform(-0.8, 0.8, size=2)
    ours = overlap(P, Q)
    theirs = shapely.Polygon(P).intersection(shapely.Polygon(Q))
    if ours is None:
        assert theirs.area < 1e-12  # disjoint (or touching) for both
        continue
    worst_area = max(worst_area, abs(ours.area - theirs.area) / theirs.area)
    worst_centroid = max(worst_centroid, np.hypot(*(ours.centroid - theirs.centroid.coords[0])))
print(f"{pairs} pairs: worst relative area difference {worst_area:.1e}, worst centroid {worst_centroid:.1e}")
# tiny slivers lose relative precision; 1e-8 is still far below anything that changes a force
assert worst_area < 1e-8 and worst_centroid < 1e-10

# %% [markdown]
# ## Exercises
#
# Each exercise has a difficulty mark (★ to ★★★), a hint and a worked solution, run when this page
# was built at the size the test suite checks. Try first, then open them; all solutions are also on the
# [solutions page](../../solutions.md).
#
# ### Exercise 1.1: symmetry ★
#
# Show that `overlap(P, Q)` and `overlap(Q, P)` have the same area and force point and opposite normals, for
# the pair of 12-gons above.
#
# :::{dropdown} Hint
# Call `overlap` both ways and compare the area, the force point and the normal with `np.allclose`; the
# normal points from the first polygon into the second.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/01_polygons_overlap.py
# :pyobject: exercise_1
# ```
#
# ```{glue} solution-1
# ```
# ::::
#
# ### Exercise 1.2: flat and corner contacts ★
#
# Press a square of side $s = 1$ mm face-down into a wall (a large rectangle) by $\delta$, and corner-down
# (turned by 45°). Verify $A = s\,\delta$ and $A = \delta^2$ for $\delta = 1\dots 50\ \mu$m. (These are the
# exponents of tutorial 3.)
#
# :::{dropdown} Hint
# A wall is just a large polygon: place the square so that its lowest face (or, turned by 45°, its corner)
# lies δ below the wall's top edge. The corner's overlap is a right isosceles triangle.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/01_polygons_overlap.py
# :pyobject: exercise_2
# ```
#
# ```{glue} solution-2
# ```
# ::::
#
# ### Exercise 1.3: your own clipper ★★★
#
# Write a Sutherland–Hodgman clipper (clip $Q$ against each edge of $P$ in turn) and check it against
# `overlap` on 100 random pairs.
#
# :::{dropdown} Hint
# For each edge of $P$ keep the vertices of $Q$ on its inner side and add the points where $Q$'s edges cross
# it; the shoelace formula gives the area.
# :::
#
# ::::{dropdown} Solution
# ```{literalinclude} /../tutorials/solutions/01_polygons_overlap.py
# :pyobject: exercise_3
# ```
#
# ```{glue} solution-3
# ```
# ::::
#
# **Next:** [tutorial 2, one contact, every force by hand](02_one_contact.py). Back: [the
# course](../../tutorials.md), [the model](../../model.md), [the API](../../api.md).

# %% tags=["remove-cell"]
results = {"area_error": area_error, "worst_area": worst_area, "normal_tilt_deg": tilt}

# %% tags=["remove-cell", "solutions"]
# the executed solutions for the dropdowns above; the test suite skips this cell and checks the solutions
import sys  # noqa: E402

import dempoly  # noqa: E402

sys.path.insert(0, str(Path(dempoly.__file__).resolve().parents[1] / "tutorials" / "solutions"))
import show  # noqa: E402

show.solutions("01_polygons_overlap")
