"""The compiled engine: the reference engine's loop over pairs, compiled with numba.

Per candidate pair the kernel does what `ReferenceEngine` does — bounding circles, the overlap of
`dempoly.overlap.overlap` (relative coordinates, the facing edges of each polygon clipped against the
other's facing half-planes by Cyrus–Beck, distances within rounding of a line snapped to it,
Green's-theorem sums in edge order), the contact law `dempoly.contact.pair_force` (the same function,
compiled by numba rather than copied), −F on i then +F on j, body pairs before walls — with the same
floating-point operations in the same order, so that the two engines agree to the last bit. Numba
compiles without ``fastmath``, which keeps IEEE semantics (no reassociation, no fused multiply-add).

What is saved is only work that cannot change a result: each vertex's distances from the other polygon's
edge lines are computed once for the two edges that share it, a half-plane's quotient is formed only
where an end of the edge lies outside it (elsewhere its bound is provably inactive after clamping, see
`_clip`), the perimeter test for "one polygon contains the other" is cleared with a bound instead of
hypotenuses, and the rare pairs that the bound cannot clear take their normal from the reference
`overlap` itself.

Stages of `CompiledEngine.evaluate`: world vertices (`_world_vertices`), narrow phase (`_overlaps`),
fallback normals, contact law and accumulation (`_forces`). JIT compilation is cached on disk (numba's
``cache=True``): in ``__pycache__`` next to this file, or numba's user-wide cache directory when that is
not writable, or ``NUMBA_CACHE_DIR``. The cache is keyed on the sources of this module and of the modules
whose code is compiled into it (`dempoly.contact`, `dempoly.overlap`), so editing the contact law
recompiles the kernels.

Importing this module raises ImportError when numba is missing; `dempoly.engines` then lists the engine
as unavailable with the reason, and the other engines work as before.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numba
import numpy as np
from numba.extending import register_jitable

from dempoly import contact, pair_overlap
from dempoly.engines.base import Engine, Evaluation, empty_contacts, register_engine
from dempoly.overlap import OverlapBatch
from dempoly.state import ContactHistory, contact_keys

__all__ = ["CompiledEngine", "overlap_compiled", "warm_up"]

# The contact law is compiled from dempoly.contact itself: registering each function lets numba compile
# calls to it inside the kernels, while it stays an ordinary Python function for the other engines.
for _law in (
    contact.cross,
    contact.characteristic_length,
    contact.wall_characteristic_length,
    contact.reduced_mass,
    contact.elastic_force,
    contact.damping_force,
    contact.relative_velocity,
    contact.tangential_spring,
    contact.pair_force,
):
    register_jitable(_law)

# The per-pair geometry likewise: dempoly.pair_overlap's functions, inlined into the kernels (a call per
# piece of geometry would cost more than the arithmetic it does).
for _stage in (
    pair_overlap.work_arrays,
    pair_overlap.relative_vertices,
    pair_overlap.facing_edges,
    pair_overlap.line_distances,
    pair_overlap.clip_edge,
    pair_overlap.piece_sums,
    pair_overlap.vertex_plane,
    pair_overlap._add_segment,
    pair_overlap.chain_sums,
    pair_overlap.contained_sums,
    pair_overlap.polygon_centroid,
    pair_overlap.contained_normal,
    pair_overlap.pair_overlap,
):
    register_jitable(_stage)

_DEPENDENCIES = [Path(__file__), Path(contact.__file__), Path(pair_overlap.__file__)]


def _install_cache_locator() -> None:
    """Make numba's on-disk cache of this module's kernels depend on the modules compiled into them.

    Numba judges a cached kernel fresh by the source of the file that defines it; the contact law and the
    overlap constants come from other files. Numba's own locators (NUMBA_CACHE_DIR, ``__pycache__``, the
    user-wide directory, in that order) are kept; only their freshness stamp is widened, and only for
    this file. Should numba's internal API change, the default caching applies as before.
    """
    try:
        from numba.core import caching
    except ImportError:  # pragma: no cover - a numba without the module layout of 0.5x–0.6x
        return

    def stamp(self) -> str:
        digest = hashlib.sha256()
        for path in _DEPENDENCIES:
            digest.update(path.read_bytes())
        return digest.hexdigest()

    def only_here(base: type) -> type:
        def from_function(cls, py_func, py_file):
            if Path(py_file).resolve() != Path(__file__).resolve():
                return None
            return super(cls, cls).from_function(py_func, py_file)

        members = {"get_source_stamp": stamp, "from_function": classmethod(from_function)}
        return type(f"Dempoly{base.__name__}", (base,), members)

    standard = ("UserProvidedCacheLocator", "InTreeCacheLocator", "UserWideCacheLocator")
    if not hasattr(caching, "CacheImpl") or not all(hasattr(caching, name) for name in standard):
        return  # pragma: no cover
    current = caching.CacheImpl._locator_classes
    if not any(c.__name__.startswith("Dempoly") for c in current):
        caching.CacheImpl._locator_classes = [only_here(getattr(caching, n)) for n in standard] + current


_install_cache_locator()
jit = numba.njit(cache=True, nogil=True, error_model="numpy")
inline = numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")


# ---------------------------------------------------------------------------------------------------------
# Narrow phase: the reference overlap, pair by pair
# ---------------------------------------------------------------------------------------------------------


@jit
def _world_vertices(body, counts, q, cos, sin, out):
    """World vertices of every body: R(angle)·body vertices + position, as `Model.body_world_vertices`."""
    for b in range(body.shape[0]):
        c, s, x, y = cos[b], sin[b], q[b, 0], q[b, 1]
        for k in range(body.shape[1]):
            out[b, k, 0] = c * body[b, k, 0] - s * body[b, k, 1] + x
            out[b, k, 1] = s * body[b, k, 0] + c * body[b, k, 1] + y


@jit
def _overlaps(world, counts, q, radius, ci, cj, walls, wall_counts, wi, ww, ii, jj, area, point, normal):
    """Narrow phase over the candidate body pairs (ci, cj), then the body–wall pairs (wi, ww).

    Writes each overlapping pair, in that order, as a contact: bodies ``ii``, ``jj`` (jj = −1 − w for wall
    w), ``area``, force ``point`` and ``normal`` (`dempoly.pair_overlap.pair_overlap`); returns the number of
    contacts and how many of them are body pairs.
    """
    w, code, out, pieces = pair_overlap.work_arrays(max(world.shape[1], walls.shape[1]))
    hits = 0
    for c in range(ci.size):
        i, j = ci[c], cj[c]
        dx, dy = q[j, 0] - q[i, 0], q[j, 1] - q[i, 1]
        reach = radius[i] + radius[j]
        if not dx * dx + dy * dy < reach * reach:
            continue  # bounding circles apart: the polygons cannot overlap
        if pair_overlap.pair_overlap(world, i, counts[i], world, j, counts[j], w, code, out, pieces):
            ii[hits], jj[hits] = i, j
            area[hits], point[hits, 0], point[hits, 1], normal[hits, 0], normal[hits, 1] = out[:5]
            hits += 1
    bodies = hits
    for c in range(wi.size):
        i, v = wi[c], ww[c]
        if pair_overlap.pair_overlap(world, i, counts[i], walls, v, wall_counts[v], w, code, out, pieces):
            ii[hits], jj[hits] = i, -1 - v
            area[hits], point[hits, 0], point[hits, 1], normal[hits, 0], normal[hits, 1] = out[:5]
            hits += 1
    return hits, bodies


@jit
def _overlap_many(P, nP, Q, nQ, result):
    """`pair_overlap` for pairs (P[k], Q[k]); result[k] = (area, S_x, S_y, n_x, n_y, c_x, c_y, hit)."""
    w, code, out, pieces = pair_overlap.work_arrays(max(P.shape[1], Q.shape[1]))
    for k in range(P.shape[0]):
        if pair_overlap.pair_overlap(P, k, nP[k], Q, k, nQ[k], w, code, out, pieces):
            result[k, 7] = 1.0
            for c in range(7):
                result[k, c] = out[c]


def overlap_compiled(P, nP, Q, nQ) -> OverlapBatch:
    """Overlaps of K polygon pairs with the compiled kernel: `overlap_batch`'s interface and results.

    Parameters and result as `dempoly.overlap.overlap_batch` (padded (K, n_max, 2) vertices in m and
    vertex counts); the arithmetic is that of `dempoly.pair_overlap`, compiled, so every field is the
    same to the last bit as the reference `overlap`'s. For the engine's own loop see `_overlaps`; this is
    the entry point for tests and benchmarks.
    """
    P, Q = np.ascontiguousarray(P, dtype=float), np.ascontiguousarray(Q, dtype=float)
    nP, nQ = np.asarray(nP, dtype=np.int64), np.asarray(nQ, dtype=np.int64)
    result = np.zeros((len(P), 8))
    _overlap_many(P, nP, Q, nQ, result)
    return OverlapBatch(
        area=result[:, 0], centroid=result[:, 1:3], normal=result[:, 3:5], chord=result[:, 5:7],
        hit=result[:, 7] > 0,
    )  # fmt: skip


# ---------------------------------------------------------------------------------------------------------
# Contact law and accumulation
# ---------------------------------------------------------------------------------------------------------


@jit
def _forces(
    ci, cj, bodies, area, point, normal, q, qdot, mass, keys, springs, dt,
    Y, gamma_n, mu, k_t, reduced, tensile, friction, force, torque, f_n, xi,
):  # fmt: skip
    """`dempoly.contact.pair_force` for each contact, −F on i then +F on j, in the reference's order.

    ``ci, cj``: the contacts' bodies (cj = −1 − w for a wall; the first ``bodies`` are body pairs);
    ``keys``, ``springs``: the sorted contact keys and ξ of the open springs (`ContactHistory`).
    """
    for c in range(ci.size):
        i = ci[c]
        wall = c >= bodies
        if wall:
            j = 0
            cjx = cjy = vjx = vjy = wj = 0.0
            m_red = mass[i]
        else:
            j = cj[c]
            cjx, cjy, vjx, vjy, wj = q[j, 0], q[j, 1], qdot[j, 0], qdot[j, 1], qdot[j, 2]
            m_red = contact.reduced_mass(mass[i], mass[j])
        xi0 = 0.0
        if friction and keys.size:
            key = np.int64(i) * (1 << 32) + (np.int64(cj[c]) % (1 << 32))
            at = min(np.searchsorted(keys, key), keys.size - 1)
            if keys[at] == key:
                xi0 = springs[at]
        fx, fy, torque_i, torque_j, fn, ft = contact.pair_force(
            area[c], point[c, 0], point[c, 1], normal[c, 0], normal[c, 1],
            q[i, 0], q[i, 1], qdot[i, 0], qdot[i, 1], qdot[i, 2],
            cjx, cjy, vjx, vjy, wj,
            m_red, xi0, dt,
            Y, gamma_n, mu, k_t, reduced, tensile, wall, friction,
        )  # fmt: skip
        force[i, 0] -= fx
        force[i, 1] -= fy
        torque[i] += torque_i
        if not wall:
            force[j, 0] += fx
            force[j, 1] += fy
            torque[j] += torque_j
        f_n[c] = fn
        xi[c] = ft


# ---------------------------------------------------------------------------------------------------------
# The engine
# ---------------------------------------------------------------------------------------------------------


@register_engine
class CompiledEngine(Engine):
    """The reference engine's algorithm compiled with numba (see the module docstring)."""

    name = "compiled"

    def __init__(self, model) -> None:
        super().__init__(model)
        self._world = np.empty_like(model.vertices)
        self._walls = np.ascontiguousarray(model.walls, dtype=float)
        self._wall_counts = np.asarray(model.wall_counts, dtype=np.int64)
        self._counts = np.asarray(model.counts, dtype=np.int64)

    def evaluate(self, q, qdot, candidates, history, dt, *, friction, rotation):
        model = self.model
        p = model.params
        n = model.n_bodies
        q = np.ascontiguousarray(q)
        qdot = np.ascontiguousarray(qdot)
        # numpy's cos and sin, as in Model.body_world_vertices, so that the vertices are the same bits
        _world_vertices(model.vertices, self._counts, q, np.cos(q[:, 2]), np.sin(q[:, 2]), self._world)

        ci, cj, wi, ww = candidates.i, candidates.j, candidates.wall_i, candidates.wall
        k = ci.size + wi.size
        ii, jj = np.empty(k, dtype=np.int64), np.empty(k, dtype=np.int64)
        area, point, normal = np.empty(k), np.empty((k, 2)), np.empty((k, 2))
        hits, bodies = _overlaps(
            self._world, self._counts, q, model.radius, ci, cj, self._walls, self._wall_counts, wi, ww,
            ii, jj, area, point, normal,
        )  # fmt: skip
        force = np.zeros((n, 2))
        torque = np.zeros(n)
        if hits == 0:
            return Evaluation(force, torque, ContactHistory(), empty_contacts())
        ii, jj, area, point, normal = ii[:hits], jj[:hits], area[:hits], point[:hits], normal[:hits]
        keys = contact_keys(history.i, history.j) if friction else np.zeros(0, dtype=np.int64)
        springs = history.xi if friction else np.zeros(0)
        f_n, xi = np.empty(hits), np.empty(hits)
        _forces(
            ii, jj, bodies, area, point, normal, q, qdot, model.mass, keys, springs, float(dt),
            float(p.Y), float(p.gamma_n), float(p.mu), float(p.k_t), bool(p.reduced), bool(p.tensile),
            bool(friction), force, torque, f_n, xi,
        )  # fmt: skip
        if not rotation:
            torque[:] = 0.0
        contacts = {"i": ii, "j": jj, "area": area, "point": point, "normal": normal, "fn": f_n, "ft": xi}
        springs_now = ContactHistory.from_arrays(ii, jj, xi) if friction else ContactHistory()
        return Evaluation(force, torque, springs_now, contacts)


def warm_up() -> float:
    """Compile (or load from the disk cache) every kernel on a two-body scene; returns the time taken in s."""
    import time

    from dempoly.geometry import regular_polygon
    from dempoly.scene import Scene
    from dempoly.simulation import Simulation

    start = time.perf_counter()
    scene = Scene(params=contact.ContactParams(mu=0.3))
    scene.add_wall([(-2e-3, -1e-3), (2e-3, -1e-3), (2e-3, 0.0), (-2e-3, 0.0)])
    scene.add_body(regular_polygon(12, 0.5e-3), (0.0, 0.49e-3))
    scene.add_body(regular_polygon(12, 0.5e-3), (0.0, 1.45e-3))
    Simulation(scene, 1e-6, engine="compiled").run(steps=2)
    return time.perf_counter() - start
