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
import math
from pathlib import Path

import numba
import numpy as np
from numba.extending import register_jitable

from dempoly import contact
from dempoly.engines.base import Engine, Evaluation, empty_contacts, register_engine
from dempoly.overlap import CHORD_RTOL, SNAP_ULPS, OverlapBatch, overlap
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

_TINY = float(np.finfo(float).tiny)  # the clamp of dempoly.overlap._clip_edge
_EPS = float(np.finfo(float).eps)
_DEPENDENCIES = [Path(__file__), Path(contact.__file__), Path(__file__).parents[1] / "overlap.py"]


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


# Rows of the (14, width) work array `w` of _overlap_pair: plain indices into one array rather than views,
# since a view made per pair costs numba two atomic reference-count updates. Each polygon has rows for its
# relative vertices x, y and edge vectors e_x, e_y (closed), a spare row (the outcodes live in an integer
# array) and the list of its facing edges; two rows hold an edge's end distances.
_PX, _PY, _PEX, _PEY, _PCODE, _PFACE = range(6)
_QX, _QY, _QEX, _QEY, _QCODE, _QFACE = range(6, 12)
_D0, _D1 = 12, 13
_ROWS = 14


@inline
def _relative(V, b, count, ox, oy, w, row):
    """Vertices of body ``b`` of V less (ox, oy) into w[row], w[row + 1]; edge vectors after.

    Returns the box of the relative vertices and their largest coordinate magnitude (for the snap).
    """
    x0 = x1 = V[b, 0, 0] - ox
    y0 = y1 = V[b, 0, 1] - oy
    size = 0.0
    for k in range(count):
        x = V[b, k, 0] - ox
        y = V[b, k, 1] - oy
        w[row, k] = x
        w[row + 1, k] = y
        x0 = min(x0, x)
        x1 = max(x1, x)
        y0 = min(y0, y)
        y1 = max(y1, y)
        size = max(size, max(abs(x), abs(y)))
    for k in range(count):
        k1 = k + 1 if k + 1 < count else 0
        w[row + 2, k] = w[row, k1] - w[row, k]
        w[row + 3, k] = w[row + 1, k1] - w[row + 1, k]
    return x0, y0, x1, y1, size


@inline
def _facing(w, row, count, x0, y0, x1, y1, code):
    """The facing edges of one polygon (rows ``row``…) into row + 5: those whose boxes meet the box.

    As `dempoly.overlap._facing`, by Cohen–Sutherland outcodes (``code``: work array): an edge misses the
    box exactly when both of its ends lie beyond the same side. Returns the number of facing edges and
    whether a vertex lies in the box.
    """
    inside = 0
    for k in range(count):
        x, y = w[row, k], w[row + 1, k]
        c = np.int64(x < x0) | (np.int64(x > x1) << 1) | (np.int64(y < y0) << 2) | (np.int64(y > y1) << 3)
        code[k] = c
        inside |= np.int64(c == 0)
    faces = 0
    for k in range(count):
        k1 = k + 1 if k + 1 < count else 0
        w[row + 5, faces] = k  # written always, kept only when the edge faces the box
        faces += np.int64((code[k] & code[k1]) == 0)
    return faces, inside != 0


@inline
def _distances(vx, vy, w, planes, plane_list, m, snap2, out):
    """cross(f_j, v − c_j) for the m half-planes (all, or those listed) of the other polygon, as in
    `_clip_edge`, into row ``out``; a distance with d² <= snap²·|f_j|² is on the line: exactly 0."""
    for s in range(m):
        j = np.int64(w[plane_list, s]) if plane_list >= 0 else s
        fx, fy = w[planes + 2, j], w[planes + 3, j]
        d = (vy - w[planes + 1, j]) * fx - (vx - w[planes, j]) * fy
        w[out, s] = 0.0 if d * d <= snap2 * (fx * fx + fy * fy) else d


@inline
def _clip(w, a_row, b_row, ex, ey, planes, plane_list, m, collinear_inside):
    """`dempoly.overlap._clip_edge` for one edge, from its ends' distances in rows ``a_row``, ``b_row``.

    Returns ``(t_in, length)``. The reference takes t_in = clamp(max_j enter_j, 0, 1) and
    s_out = clamp(min_j leave_j, −1, 0); enter_j = da/min(da − db, −tiny) is <= 0 unless da < 0 and
    leave_j = db/max(da − db, tiny) is >= 0 unless db < 0, so the other quotients cannot change the clamped
    bounds and are not formed. An edge with both ends outside one half-plane is empty (the reference finds
    length <= 0 for it). Where a quotient is formed it is the reference's expression, operand for operand.
    """
    t_in = -math.inf
    s_out = math.inf
    for s in range(m):
        a = w[a_row, s]
        b = w[b_row, s]
        if a < 0.0:
            if b < 0.0:
                return 0.0, 0.0
            ahead = a - b
            enter = a / (ahead if ahead < -_TINY else -_TINY)
            if enter > t_in:
                t_in = enter
        elif b < 0.0:
            ahead = a - b
            leave = b / (ahead if ahead > _TINY else _TINY)
            if leave < s_out:
                s_out = leave
        elif a == 0.0 and b == 0.0:
            j = np.int64(w[plane_list, s]) if plane_list >= 0 else s
            if not (collinear_inside and ex * w[planes + 2, j] + ey * w[planes + 3, j] > 0):
                return 0.0, 0.0
    t_in = min(max(t_in, 0.0), 1.0)
    length = (min(max(s_out, -1.0), 0.0) + 1.0) - t_in
    return t_in, max(length, 0.0)


@inline
def _piece_sums(w, own, faces, n, planes, plane_list, m, collinear_inside, snap2):
    """Clip the facing edges of one polygon (rows ``own``…) against the other's half-planes.

    ``faces``: the number of facing edges listed in row own + 5; ``planes``: the other polygon's rows;
    ``plane_list``: its row listing the ``m`` half-planes to use, or −1 for all of them. Returns
    Σ p×q, Σ m_x (p×q), Σ m_y (p×q) over the pieces inside (`dempoly.overlap._piece_sums`) and the sum
    (c_x, c_y) of the pieces' vectors. An edge end's distances are computed once for the two facing edges
    that share it (rows _D0, _D1 swap roles).
    """
    total = mx = my = cx = cy = 0.0
    last = -1  # the vertex whose distances row `near` holds
    near, far = _D0, _D1
    for f in range(faces):
        k = np.int64(w[own + 5, f])
        k1 = k + 1 if k + 1 < n else 0
        ax, ay, bx, by = w[own, k], w[own + 1, k], w[own, k1], w[own + 1, k1]
        if last == k:
            near, far = far, near
        else:
            _distances(ax, ay, w, planes, plane_list, m, snap2, near)
        _distances(bx, by, w, planes, plane_list, m, snap2, far)
        last = k1
        ex, ey = w[own + 2, k], w[own + 3, k]
        t_in, length = _clip(w, near, far, ex, ey, planes, plane_list, m, collinear_inside)
        if length > 0.0:
            cross = (ax * ey - ay * ex) * length
            mid = length * 0.5 + t_in
            total += cross
            mx += (ax + mid * ex) * cross
            my += (ay + mid * ey) * cross
            cx += length * ex
            cy += length * ey
    return total, mx, my, cx, cy


@inline
def _overlap_pair(P, i, nP, Q, j, nQ, w, code, out):
    """`dempoly.overlap.overlap` of polygon P[i] (nP vertices) and Q[j] (nQ): into ``out``.

    Returns 0 (no overlap), 1 (overlap; out = area, S_x, S_y, n_x, n_y, c_x, c_y) or 2 (overlap with a
    chord so short that one polygon may contain the other: the normal is left to the reference `overlap`).
    As in `_pieces`, each polygon's facing edges are clipped against the other's facing half-planes when a
    vertex of the other lies in its box, else against all of them.
    """
    ox, oy = P[i, 0, 0], P[i, 0, 1]
    px0, py0, px1, py1, p_size = _relative(P, i, nP, ox, oy, w, _PX)
    qx0, qy0, qx1, qy1, q_size = _relative(Q, j, nQ, ox, oy, w, _QX)
    if px1 <= qx0 or qx1 <= px0 or py1 <= qy0 or qy1 <= py0:
        return 0  # boxes apart or touching: no overlap
    p_faces, p_witness = _facing(w, _PX, nP, qx0, qy0, qx1, qy1, code)
    q_faces, q_witness = _facing(w, _QX, nQ, px0, py0, px1, py1, code)
    # dempoly.overlap._snap_distance: within rounding of an edge's line is on it
    snap = SNAP_ULPS * _EPS * (max(p_size, q_size) + max(abs(ox), abs(oy)))
    snap2 = snap * snap
    if q_witness:
        total_p, mx_p, my_p, cx, cy = _piece_sums(w, _PX, p_faces, nP, _QX, _QFACE, q_faces, True, snap2)
    else:
        total_p, mx_p, my_p, cx, cy = _piece_sums(w, _PX, p_faces, nP, _QX, -1, nQ, True, snap2)
    if p_witness:
        total_q, mx_q, my_q, _, _ = _piece_sums(w, _QX, q_faces, nQ, _PX, _PFACE, p_faces, False, snap2)
    else:
        total_q, mx_q, my_q, _, _ = _piece_sums(w, _QX, q_faces, nQ, _PX, -1, nP, False, snap2)
    cross = total_p + total_q
    if not cross > 0.0:
        return 0
    out[5] = cx
    out[6] = cy
    out[0] = 0.5 * cross
    out[1] = 2.0 * (mx_p + mx_q) / (3.0 * cross) + ox
    out[2] = 2.0 * (my_p + my_q) / (3.0 * cross) + oy
    # The reference takes the direction from the centroids when |c| <= CHORD_RTOL · perimeter (one polygon
    # contains the other); Σ (|e_x| + |e_y|) >= perimeter clears all other pairs without a hypotenuse, and
    # the few it cannot clear get the reference's own decision (status 2).
    bound = 0.0
    for k in range(nP):
        bound += abs(w[_PEX, k]) + abs(w[_PEY, k])
    length = np.hypot(cx, cy)
    if length > 2.0 * CHORD_RTOL * bound:
        out[3] = cy / length
        out[4] = -cx / length
        return 1
    return 2


@jit
def _overlaps(
    world, counts, q, radius, ci, cj, walls, wall_counts, wi, ww, ii, jj, area, point, normal, status
):
    """Narrow phase over the candidate body pairs (ci, cj), then the body–wall pairs (wi, ww).

    Writes each overlapping pair, in that order, as a contact: bodies ``ii``, ``jj`` (jj = −1 − w for wall
    w), ``area``, force ``point``, ``normal`` and the `_overlap_pair` ``status``; returns the number of
    contacts and how many of them are body pairs.
    """
    w = np.empty((_ROWS, max(world.shape[1], walls.shape[1])))
    code = np.empty(w.shape[1], dtype=np.int64)
    out = np.empty(7)
    hits = 0
    for c in range(ci.size):
        i, j = ci[c], cj[c]
        dx, dy = q[j, 0] - q[i, 0], q[j, 1] - q[i, 1]
        reach = radius[i] + radius[j]
        if not dx * dx + dy * dy < reach * reach:
            continue  # bounding circles apart: the polygons cannot overlap
        found = _overlap_pair(world, i, counts[i], world, j, counts[j], w, code, out)
        if found:
            ii[hits], jj[hits], status[hits] = i, j, found
            area[hits], point[hits, 0], point[hits, 1], normal[hits, 0], normal[hits, 1] = out[:5]
            hits += 1
    bodies = hits
    for c in range(wi.size):
        i, v = wi[c], ww[c]
        found = _overlap_pair(world, i, counts[i], walls, v, wall_counts[v], w, code, out)
        if found:
            ii[hits], jj[hits], status[hits] = i, -1 - v, found
            area[hits], point[hits, 0], point[hits, 1], normal[hits, 0], normal[hits, 1] = out[:5]
            hits += 1
    return hits, bodies


@jit
def _overlap_many(P, nP, Q, nQ, result):
    """`_overlap_pair` for pairs (P[k], Q[k]); result[k] = (area, S_x, S_y, n_x, n_y, c_x, c_y, status)."""
    w = np.empty((_ROWS, max(P.shape[1], Q.shape[1])))
    code = np.empty(w.shape[1], dtype=np.int64)
    out = np.empty(7)
    for k in range(P.shape[0]):
        status = _overlap_pair(P, k, nP[k], Q, k, nQ[k], w, code, out)
        result[k, 7] = status
        if status:
            for c in range(7):
                result[k, c] = out[c]


def overlap_compiled(P, nP, Q, nQ) -> OverlapBatch:
    """Overlaps of K polygon pairs with the compiled kernel: `overlap_batch`'s interface and results.

    Parameters and result as `dempoly.overlap.overlap_batch` (padded (K, n_max, 2) vertices in m and
    vertex counts); the arithmetic is the reference `overlap`'s, pair by pair, so every field is the same
    to the last bit. For the engine's own loop see `_overlaps`; this is the entry point for tests and
    benchmarks.
    """
    P, Q = np.ascontiguousarray(P, dtype=float), np.ascontiguousarray(Q, dtype=float)
    nP, nQ = np.asarray(nP, dtype=np.int64), np.asarray(nQ, dtype=np.int64)
    result = np.zeros((len(P), 8))
    _overlap_many(P, nP, Q, nQ, result)
    hit = result[:, 7] > 0
    for k in np.flatnonzero(result[:, 7] == 2).tolist():
        result[k, 3:5] = overlap(P[k, : nP[k]], Q[k, : nQ[k]]).normal
    return OverlapBatch(
        area=result[:, 0], centroid=result[:, 1:3], normal=result[:, 3:5], chord=result[:, 5:7], hit=hit
    )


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
        ii, jj, status = np.empty(k, dtype=np.int64), np.empty(k, dtype=np.int64), np.empty(k, dtype=np.int64)
        area, point, normal = np.empty(k), np.empty((k, 2)), np.empty((k, 2))
        hits, bodies = _overlaps(
            self._world, self._counts, q, model.radius, ci, cj, self._walls, self._wall_counts, wi, ww,
            ii, jj, area, point, normal, status,
        )  # fmt: skip
        force = np.zeros((n, 2))
        torque = np.zeros(n)
        if hits == 0:
            return Evaluation(force, torque, ContactHistory(), empty_contacts())
        ii, jj, area, point, normal = ii[:hits], jj[:hits], area[:hits], point[:hits], normal[:hits]
        for c in np.flatnonzero(status[:hits] == 2).tolist():
            # A chord too short to tell whether one polygon contains the other: the reference decides.
            i, j = ii[c], jj[c]
            other = (
                self._world[j, : self._counts[j]]
                if j >= 0
                else self._walls[-1 - j, : self._wall_counts[-1 - j]]
            )
            normal[c] = overlap(self._world[i, : self._counts[i]], other).normal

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
