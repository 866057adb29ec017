"""The compiled engine: the reference engine's stages, and whole runs of steps, compiled with numba.

RULE: every stage of a step is written once, in its own module, as scalar/array code that the reference
path runs as Python and this module compiles (`register_jitable`); this module holds loops and
scheduling only, no physics of its own. The stages and their one source (`STAGES`; a test checks that
each is defined once in dempoly, and not here):

- STAGE predictor: dempoly.integrators.predict
- STAGE corrector (Gear6): dempoly.integrators.gear_correct
- STAGE drift (Verlet): dempoly.integrators.verlet_drift
- STAGE kick (Verlet): dempoly.integrators.verlet_kick
- STAGE world vertices: dempoly.state.world_point
- STAGE skin test: dempoly.neighbors.squared_displacement
- STAGE narrow phase: dempoly.pair_overlap.overlap_of_relative
- STAGE contact law: dempoly.contact.pair_force
- STAGE accelerations: dempoly.state.accelerations
- STAGE guard, overlap depth: dempoly.guards.too_deep
- STAGE guard, speed: dempoly.guards.too_fast
- STAGE kinetic energy: dempoly.state.translational_energy
- STAGE kinetic energy: dempoly.state.rotational_energy
- STAGE kinetic energy: dempoly.state.mean_kinetic_energies
- STAGE contact keys: dempoly.state.contact_key
- STAGE kinematic walls: dempoly.walls.wall_pose

The narrow phase's stage is `pair_overlap` less the making of P's relative vertices, which the loop over
candidate pairs does once per body (`_narrow_range`). What is left here is the order of work: the loops
over bodies and candidate pairs, the parallel schedule of the narrow phase, the compaction of its hits,
the accumulation of forces in the reference's order (−F on i then +F on j, contact by contact; a loop, as
the reference engine's) and the finite test (numpy's ``isfinite``). The kernels do the reference engine's
floating-point operations in the reference engine's order — bounding circles, the overlap of each
candidate pair, body pairs before walls, −F on i then +F on j — so that the engines agree to the last
bit. Numba compiles without ``fastmath``, which keeps IEEE semantics (no reassociation, no fused
multiply-add).

Two ways in:

- `CompiledEngine.evaluate` (the engine interface: `narrow_phase`, then `contact_law`), used for a
  single force evaluation, e.g. Gear's start or `Simulation.contacts` before a step;
- `CompiledEngine.run_steps`: many steps inside one compiled call (`_run`): predictor, neighbour-list
  validity test, narrow phase, contact law, force accumulation, corrector, tangential history and the
  blow-up checks, for Gear6 and Verlet. It returns to Python only when the neighbour list must be
  rebuilt, when a check fails (Python then redoes that step and raises the named error), or when the
  steps asked for are done (observers, the progress bar).

The narrow phase, nine tenths of a step, runs in parallel over pairs (numba ``prange``; `set_threads`):
each pair's result goes to its own slot, and the contact law and the accumulation of forces follow in
one serial pass in the reference's order, so a run is bit-identical for any number of threads.

JIT compilation is cached on disk (numba's ``cache=True``): in ``__pycache__`` next to this file, or
numba's user-wide cache directory when that is not writable, or ``NUMBA_CACHE_DIR``. The cache is keyed
on the sources of this module and of the modules compiled into it, so editing the contact law recompiles
the kernels. Before a cold compile a line on stderr says so (`ensure_compiled`); `dempoly warm-up`
compiles ahead of time.

Importing this module raises ImportError when numba is missing; `dempoly.engines` then lists the engine
as unavailable with the reason, and the other engines work as before.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import threading
import time
import warnings
from dataclasses import dataclass
from enum import IntEnum
from pathlib import Path

import numba
import numpy as np
from numba import prange
from numba.core.errors import NumbaIRAssumptionWarning
from numba.extending import register_jitable

from dempoly import contact, guards, integrators, neighbors, pair_overlap, state
from dempoly import walls as kinematic_walls
from dempoly.engines.base import ContactGeometry, Contacts, Engine, Evaluation, register_engine
from dempoly.engines.threads import ThreadPolicy, most_threads
from dempoly.neighbors import Candidates
from dempoly.overlap import OverlapBatch
from dempoly.progress import Heartbeat
from dempoly.state import ContactHistory, contact_keys

__all__ = [
    "CompiledEngine",
    "Stop",
    "StepContext",
    "StepOutcome",
    "Sampling",
    "ensure_compiled",
    "overlap_compiled",
    "set_threads",
    "warm_up",
]

# The stages of the module docstring, each from its own module.
STAGES = (
    integrators.predict,
    integrators.gear_correct,
    integrators.verlet_drift,
    integrators.verlet_kick,
    state.world_point,
    neighbors.squared_displacement,
    pair_overlap.overlap_of_relative,
    contact.pair_force,
    state.accelerations,
    guards.too_deep,
    guards.too_fast,
    state.translational_energy,
    state.rotational_energy,
    state.mean_kinetic_energies,
    state.contact_key,
    kinematic_walls.wall_pose,
)
# Registering each function lets numba compile calls to it inside the kernels, while it stays an
# ordinary Python function for the other engines; the helpers of the contact law and of the overlap too.
for _function in (
    contact.cross,
    contact.characteristic_length,
    contact.wall_characteristic_length,
    contact.reduced_mass,
    contact.elastic_force,
    contact.damping_force,
    contact.relative_velocity,
    contact.tangential_spring,
    pair_overlap.work_arrays,
    *STAGES,
):
    register_jitable(_function)
# The stages of one pair's overlap are inlined into `pair_overlap` by numba itself: as calls, each
# passing its arrays, they cost more than the arithmetic they do (528 against ~150 ns per candidate
# pair in the h1 lattice). Numba's pedantic check of the inlined code warns about variable scopes it
# cannot follow; the code is correct (the engines are bit-identical to the Python run of the same
# source), so that warning is silenced while the kernels compile (`ensure_compiled`), and only then: no
# filter is installed when this module is imported.
for _function in (
    pair_overlap.relative_vertices,
    pair_overlap.facing_edges,
    pair_overlap.line_distances,
    pair_overlap.clip_edge,
    pair_overlap.piece_sums,
    pair_overlap.vertex_plane,
    pair_overlap.store_piece,
    pair_overlap.chain_sums,
    pair_overlap.contained_sums,
    pair_overlap.polygon_centroid,
    pair_overlap.contained_normal,
):
    register_jitable(inline="always")(_function)

# Parallel kernels are launched one at a time: two Python threads each starting a team of threads would
# oversubscribe the cores (and numba's workqueue layer aborts on it). Runs with threads=1 run side by side.
_PARALLEL = threading.Lock()

_DEPENDENCIES = [
    Path(__file__),
    Path(contact.__file__),
    Path(pair_overlap.__file__),
    Path(integrators.__file__),
    Path(kinematic_walls.__file__),
    Path(state.__file__),
    Path(neighbors.__file__),
    Path(guards.__file__),
]


class Stop(IntEnum):
    """Why a compiled run of steps (`_run`, `CompiledEngine.run_steps`) stopped."""

    DONE = 0  # the steps asked for are done
    REBUILD = 1  # the predicted positions left the neighbour list's skin: the step is not taken
    UNDEFINED_NORMAL = 2  # a contact normal is not finite: the step is not taken
    DEEP_OVERLAP = 3  # an overlap is deeper than max_overlap_fraction: the step is not taken
    NON_FINITE = 4  # the step is taken; the new state is not finite
    TOO_FAST = 5  # the step is taken; a body moved more than a quarter of the smallest radius
    ENERGY = 6  # the step is taken; the energy may have grown beyond its bound (Python checks again)


# Columns of the contact-law slots: force on j (x, y), torques on i and j, F_n, ξ.
_LAW_COLUMNS = 6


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
parallel_jit = numba.njit(cache=True, nogil=True, error_model="numpy", parallel=True)


# ---------------------------------------------------------------------------------------------------------
# The stages of one force evaluation
# ---------------------------------------------------------------------------------------------------------


@jit
def _world_vertices(body, counts, q, out):
    """World vertices of every body: R(angle)·body vertices + position, as `Model.body_world_vertices`.

    numba's cos and sin call the same C library as numpy's, so the vertices are the same bits.
    """
    for b in range(body.shape[0]):
        c, s, x, y = np.cos(q[b, 2]), np.sin(q[b, 2]), q[b, 0], q[b, 1]
        for k in range(body.shape[1]):
            out[b, k, 0], out[b, k, 1] = state.world_point(c, s, x, y, body[b, k, 0], body[b, k, 1])


# Kernels without numba's reference counting: they allocate nothing, and every array they pass on would
# otherwise be counted with atomic operations, pair by pair (a third of the narrow phase's time).
bare_jit = numba.njit(cache=True, nogil=True, error_model="numpy", _nrt=False)


@bare_jit
def _narrow_range(world, counts, q, radius, ci, cj, walls, wall_counts, wi, ww, start, stop, w, code, out,
                  pieces, hit, slots):  # fmt: skip
    """Candidates ``start`` to ``stop`` of `_narrow` (one thread's share), with its own work arrays.

    The candidates come sorted by their first body i, so body i's relative vertices are made once for
    its run of pairs (`dempoly.pair_overlap.overlap_of_relative`; h1 lattice: 1717 instead of 4818).
    """
    bodies = ci.size
    made = -1  # the body whose relative vertices w and `box` hold
    box = (0.0, 0.0, 0.0, 0.0, 0.0)
    for k in range(start, stop):
        if k < bodies:
            i, j, Q, nQ = ci[k], cj[k], world, counts[cj[k]]
            dx, dy = q[j, 0] - q[i, 0], q[j, 1] - q[i, 1]
            reach = radius[i] + radius[j]
            near = dx * dx + dy * dy < reach * reach
        else:
            i, j, Q, nQ = wi[k - bodies], ww[k - bodies], walls, wall_counts[ww[k - bodies]]
            near = True
        found = False
        if near:
            if i != made:
                box = pair_overlap.relative_vertices(
                    world, i, counts[i], world[i, 0, 0], world[i, 0, 1], w, pair_overlap.PX
                )
                made = i
            found = pair_overlap.overlap_of_relative(
                world, i, counts[i], Q, j, nQ, w, code, out, pieces, *box
            )
        hit[k] = found
        if found:
            for c in range(7):
                slots[k, c] = out[c]


@parallel_jit
def _narrow(world, counts, q, radius, ci, cj, walls, wall_counts, wi, ww, threads, hit, slots):
    """Narrow phase over the candidate body pairs (ci, cj), then the body–wall pairs (wi, ww), in parallel.

    Candidate k's result goes to its own slot: ``hit[k]`` and ``slots[k]`` = (area, S_x, S_y, n_x, n_y,
    c_x, c_y) (`dempoly.pair_overlap.pair_overlap`). Pairs whose bounding circles are apart are skipped. The
    candidates are cut into 4·``threads`` blocks dealt out in turn (thread t takes blocks t, t + threads,
    …): candidates are sorted by body, and the bottom of a heap, where most pairs overlap, would
    otherwise fall to one thread (h1 lattice, 2 threads: 0.75 ms in halves, 0.45 ms dealt out). The
    thread count is an argument: numba's own is a dynamic global, which keeps a kernel out of the cache.
    """
    total = ci.size + wi.size
    width = max(world.shape[1], walls.shape[1])
    blocks = 4 * threads
    for t in prange(threads):
        w, code, out, pieces = pair_overlap.work_arrays(width)
        for block in range(t, blocks, threads):
            _narrow_range(
                world, counts, q, radius, ci, cj, walls, wall_counts, wi, ww,
                block * total // blocks, (block + 1) * total // blocks, w, code, out, pieces, hit, slots,
            )  # fmt: skip


@jit
def _compact(ci, cj, wi, ww, hit, slots, ii, jj, area, point, normal):
    """The hits of `_narrow` as contacts, in candidate order (j = −1 − w for wall w); returns how many."""
    bodies = ci.size
    n = 0
    for k in range(hit.size):
        if hit[k]:
            if k < bodies:
                ii[n], jj[n] = ci[k], cj[k]
            else:
                ii[n], jj[n] = wi[k - bodies], -1 - ww[k - bodies]
            area[n] = slots[k, 0]
            point[n, 0], point[n, 1] = slots[k, 1], slots[k, 2]
            normal[n, 0], normal[n, 1] = slots[k, 3], slots[k, 4]
            n += 1
    return n


@jit
def _law(
    n, ii, jj, area, point, normal, q, qdot, mass, wall_q, wall_qdot, keys, springs, dt,
    Y, gamma_n, mu, k_t, reduced, tensile, friction, law,
):  # fmt: skip
    """`dempoly.contact.pair_force` for the first ``n`` contacts into ``law`` (n, 6).

    ``wall_q``, ``wall_qdot`` (W, 3): the walls' pivots and velocities (`Engine.wall_q`). ``keys``,
    ``springs``: the sorted contact keys and ξ of the springs open before this step. Serial: at
    ~15 ns a contact it costs less than a second parallel region per step would (h1 lattice: 0.03 ms).
    """
    for c in range(n):
        i = ii[c]
        wall = jj[c] < 0
        if wall:  # the wall's pivot and velocity (zeros for a wall that stands still)
            j = -1 - jj[c]
            cjx, cjy = wall_q[j, 0], wall_q[j, 1]
            vjx, vjy, wj = wall_qdot[j, 0], wall_qdot[j, 1], wall_qdot[j, 2]
            m_red = mass[i]
        else:
            j = jj[c]
            cjx, cjy, vjx, vjy, wj = q[j, 0], q[j, 1], qdot[j, 0], qdot[j, 1], qdot[j, 2]
            m_red = contact.reduced_mass(mass[i], mass[j])
        xi0 = 0.0
        if friction and keys.size:
            key = state.contact_key(np.int64(i), np.int64(jj[c]))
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
        law[c, 0], law[c, 1], law[c, 2], law[c, 3], law[c, 4], law[c, 5] = fx, fy, torque_i, torque_j, fn, ft


@jit
def _accumulate(n, ii, jj, law, rotation, force, torque):
    """Sum the contacts' forces into ``force`` and ``torque`` (zeroed first): −F on i then +F on j, contact
    by contact, as the reference engine adds them."""
    force[:] = 0.0
    torque[:] = 0.0
    for c in range(n):
        i, j = ii[c], jj[c]
        force[i, 0] -= law[c, 0]
        force[i, 1] -= law[c, 1]
        torque[i] += law[c, 2]
        if j >= 0:
            force[j, 0] += law[c, 0]
            force[j, 1] += law[c, 1]
            torque[j] += law[c, 3]
    if not rotation:
        torque[:] = 0.0


@jit
def _sorted_history(n, ii, jj, law, keys, springs):
    """The springs of the first ``n`` contacts sorted by `dempoly.state.contact_keys`; returns how many."""
    raw = np.empty(n, dtype=np.int64)
    for c in range(n):
        raw[c] = state.contact_key(np.int64(ii[c]), np.int64(jj[c]))
    order = np.argsort(raw)  # keys are unique: any sort gives the stable sort's order
    for c in range(n):
        keys[c] = raw[order[c]]
        springs[c] = law[order[c], 5]
    return n


@jit
def _kinetic_energies(mass, inertia, qdot, members):
    """`dempoly.state.mean_kinetic_energies`, compiled (FIRE's and the checks' measure between runs)."""
    return state.mean_kinetic_energies(mass, inertia, qdot, members)


# ---------------------------------------------------------------------------------------------------------
# Whole steps
# ---------------------------------------------------------------------------------------------------------


@jit
def _run(
    steps, gear, corrector, dt, q, qdot, extra, move,
    body, counts, radius, mass, inv_mass, inv_inertia, gravity, has_gravity, rotation, body_area,
    walls, wall_counts, moving_walls, wall_moves, wall_frame, wall_pivot, wall_velocity, wall_omega,
    wall_q, wall_qdot, wall_reference,
    ci, cj, wi, ww, reference, half_skin2, check_list,
    keys, springs, n_springs,
    Y, gamma_n, mu, k_t, reduced, tensile, friction,
    max_overlap, quarter_radius2, first_step, energy_check, e0, allowed,
    world, hit, slots, ii, jj, area, point, normal, law, force, torque, accel,
    predicted, qp, vp, threads, n_contacts, info, sample_every, sample_mass, sample_inertia, sample_members,
    samples,
):  # fmt: skip
    """Advance ``steps`` steps of Gear6 (``gear``) or Verlet in place; returns the number of steps done.

    The operations are those of `dempoly.integrators` on the packed coordinates (only the degrees of
    freedom with ``move`` change) and of `Simulation._accelerations`, `Simulation._check_contacts` and
    `Simulation._check_state`, in the same order. ``info[0]`` says why it stopped: DONE, REBUILD (the
    predicted positions ``qp`` left the neighbour list's skin: the step is not taken), UNDEFINED_NORMAL
    or DEEP_OVERLAP (the step is not taken), NON_FINITE, TOO_FAST, ENERGY (the step is taken, the state
    fails a check). ``n_contacts[0]`` and the contact arrays describe the last force evaluation; the
    springs (``keys``, ``springs``, ``n_springs[0]``) are those after the last step; ``info[1]`` counts
    the force evaluations.

    With ``moving_walls`` the kinematic walls are placed at each step's time (`dempoly.walls.wall_pose`,
    into ``walls``, ``wall_q``, ``wall_qdot``) before the list check, which then also asks whether a
    moving wall's vertex left the skin since ``wall_reference`` (the walls at the last build).
    """
    nb = q.shape[0]
    w1, code1, out1, pieces1 = pair_overlap.work_arrays(max(world.shape[1], walls.shape[1]))
    for s in range(steps):
        # 1. predict (Gear) or drift (Verlet)
        for b in range(nb):
            for d in range(3):
                if not move[b, d]:
                    qp[b, d], vp[b, d] = q[b, d], qdot[b, d]
                elif gear:
                    p0, p1, p2, p3, p4, p5 = integrators.predict(
                        q[b, d],
                        qdot[b, d] * dt,
                        extra[0, b, d],
                        extra[1, b, d],
                        extra[2, b, d],
                        extra[3, b, d],
                    )
                    predicted[0, b, d], predicted[1, b, d], predicted[2, b, d] = p0, p1, p2
                    predicted[3, b, d], predicted[4, b, d], predicted[5, b, d] = p3, p4, p5
                    qp[b, d], vp[b, d] = p0, p1 / dt
                else:
                    qp[b, d], predicted[0, b, d], vp[b, d] = integrators.verlet_drift(
                        q[b, d], qdot[b, d], extra[0, b, d], dt
                    )
        # 2. broad phase: is the neighbour list still valid at the predicted positions (and walls)?
        if moving_walls:
            t = (first_step + s + 1) * dt
            kinematic_walls.wall_pose(
                wall_moves, wall_frame, wall_counts, wall_pivot, wall_velocity, wall_omega, t,
                walls, wall_q, wall_qdot,
            )  # fmt: skip
        if check_list:
            moved = 0.0
            for b in range(nb):
                moved = max(
                    moved,
                    neighbors.squared_displacement(qp[b, 0], qp[b, 1], reference[b, 0], reference[b, 1]),
                )
            if moving_walls:
                for v in range(wall_moves.size):
                    if wall_moves[v]:
                        for k in range(walls.shape[1]):
                            moved = max(
                                moved,
                                neighbors.squared_displacement(
                                    walls[v, k, 0],
                                    walls[v, k, 1],
                                    wall_reference[v, k, 0],
                                    wall_reference[v, k, 1],
                                ),
                            )
            if not moved <= half_skin2:
                info[0] = Stop.REBUILD
                return s
        # 3. narrow phase and 4. checks of the contacts
        _world_vertices(body, counts, qp, world)
        if threads > 1:
            _narrow(world, counts, qp, radius, ci, cj, walls, wall_counts, wi, ww, threads, hit, slots)
        else:  # no parallel region at all: no threading layer to start or to wait for
            _narrow_range(
                world, counts, qp, radius, ci, cj, walls, wall_counts, wi, ww, 0, hit.size, w1, code1, out1,
                pieces1, hit, slots,
            )  # fmt: skip
        n = _compact(ci, cj, wi, ww, hit, slots, ii, jj, area, point, normal)
        n_contacts[0] = n
        info[1] += 1  # a force evaluation (the steps stopped before it, for a rebuild, have none)
        for c in range(n):
            if not (np.isfinite(normal[c, 0]) and np.isfinite(normal[c, 1])):
                info[0] = Stop.UNDEFINED_NORMAL
                return s
        for c in range(n):
            j = jj[c]
            smaller = min(body_area[ii[c]], body_area[j]) if j >= 0 else body_area[ii[c]]
            if guards.too_deep(area[c], smaller, max_overlap):
                info[0] = Stop.DEEP_OVERLAP
                return s
        # 5. contact law and accumulation
        _law(
            n, ii, jj, area, point, normal, qp, vp, mass, wall_q, wall_qdot, keys[: n_springs[0]],
            springs[: n_springs[0]], dt,
            Y, gamma_n, mu, k_t, reduced, tensile, friction, law,
        )  # fmt: skip
        _accumulate(n, ii, jj, law, rotation, force, torque)
        # 6. accelerations and 7. correct
        for b in range(nb):
            accel[b, 0], accel[b, 1], accel[b, 2] = state.accelerations(
                force[b, 0], force[b, 1], torque[b], inv_mass[b], inv_inertia[b],
                gravity[b, 0], gravity[b, 1], has_gravity, rotation,
            )  # fmt: skip
            for d in range(3):
                if not move[b, d]:
                    continue
                if gear:
                    q[b, d], qdot[b, d], extra[0, b, d], extra[1, b, d], extra[2, b, d], extra[3, b, d] = (
                        integrators.gear_correct(
                            predicted[0, b, d], predicted[1, b, d], predicted[2, b, d], predicted[3, b, d],
                            predicted[4, b, d], predicted[5, b, d], accel[b, d], dt, corrector,
                        )
                    )  # fmt: skip
                else:
                    q[b, d] = qp[b, d]
                    qdot[b, d] = integrators.verlet_kick(predicted[0, b, d], accel[b, d], dt)
                    extra[0, b, d] = accel[b, d]
        n_springs[0] = _sorted_history(n, ii, jj, law, keys, springs) if friction else 0
        # 8. checks of the new state
        step = first_step + s + 1
        fastest, top = 0, -1.0
        for b in range(nb):
            for d in range(3):
                if not (np.isfinite(q[b, d]) and np.isfinite(qdot[b, d])):
                    info[0] = Stop.NON_FINITE
                    return s + 1
            speed2 = qdot[b, 0] * qdot[b, 0] + qdot[b, 1] * qdot[b, 1]
            if speed2 > top:
                fastest, top = b, speed2
        if guards.too_fast(qdot[fastest, 0], qdot[fastest, 1], dt, quarter_radius2):
            info[0] = Stop.TOO_FAST
            return s + 1
        if energy_check and step % 16 == 0:
            e = 0.0
            for b in range(nb):
                if inv_mass[b] > 0.0:
                    e += state.translational_energy(mass[b], qdot[b, 0], qdot[b, 1])
                    e -= mass[b] * (q[b, 0] * gravity[b, 0] + q[b, 1] * gravity[b, 1])
                if inv_inertia[b] > 0.0:
                    e += state.rotational_energy(1.0 / inv_inertia[b], qdot[b, 2])
            # the bound is checked again in Python, with numpy's sums, before anything is raised
            if e - e0 > 0.999999 * allowed:
                info[0] = Stop.ENERGY
                return s + 1
        # 9. the measures of a relaxation (`dempoly.heaps.relaxation`), every ``sample_every`` steps
        if sample_every > 0 and step % sample_every == 0:
            k = info[2]
            samples[k, 0], samples[k, 1] = state.mean_kinetic_energies(
                sample_mass, sample_inertia, qdot, sample_members
            )
            info[2] = k + 1
    info[0] = Stop.DONE
    return steps


def overlap_compiled(P, nP, Q, nQ) -> OverlapBatch:
    """Overlaps of K polygon pairs with the compiled kernel: `overlap_batch`'s interface and results.

    Parameters and result as `dempoly.overlap.overlap_batch` (padded (K, n_max, 2) vertices in m and
    vertex counts); the arithmetic is that of `dempoly.pair_overlap`, compiled, so every field is the
    same to the last bit as the reference `overlap`'s. This is the entry point for tests and benchmarks;
    it runs the engine's own narrow-phase kernel (`_narrow_range`) on the pairs (P[k], Q[k]), so the
    pair code is compiled once.
    """
    ensure_compiled()
    P, Q = np.asarray(P, dtype=float), np.asarray(Q, dtype=float)
    K, width = len(P), max(P.shape[1], Q.shape[1])
    polygons = np.zeros((2 * K, width, 2))
    polygons[:K, : P.shape[1]], polygons[K:, : Q.shape[1]] = P, Q
    counts = np.concatenate((np.asarray(nP, dtype=np.int64), np.asarray(nQ, dtype=np.int64)))
    # at the origin with infinite bounding circles: every pair passes the circle test
    q, radius = np.zeros((2 * K, 3)), np.full(2 * K, np.inf)
    first, second = np.arange(K, dtype=np.int64), np.arange(K, 2 * K, dtype=np.int64)
    none = np.zeros(0, dtype=np.int64)
    hit, slots = np.zeros(K, dtype=np.bool_), np.zeros((K, 7))
    _narrow_range(
        polygons, counts, q, radius, first, second, np.zeros((0, width, 2)), none, none, none, 0, K,
        *pair_overlap.work_arrays(width), hit, slots,
    )  # fmt: skip
    slots[~hit] = 0.0
    return OverlapBatch(
        area=slots[:, 0], centroid=slots[:, 1:3], normal=slots[:, 3:5], chord=slots[:, 5:7], hit=hit
    )


# ---------------------------------------------------------------------------------------------------------
# Threads, compilation
# ---------------------------------------------------------------------------------------------------------


def set_threads(threads: int | None) -> int:
    """The largest number of threads the compiled kernels use from now on (in this thread); returns it.

    ``None`` takes ``DEMPOLY_THREADS`` from the environment, else numba's default (one per core, or
    ``NUMBA_NUM_THREADS``); an engine made with ``threads=None`` then chooses up to that many for each
    call (`dempoly.engines.threads`). Results do not depend on it (see the module docstring).
    """
    most, _ = most_threads(threads)
    numba.set_num_threads(most)
    return most


def _before_parallel() -> None:
    """Settle GNU OpenMP's spin before numba starts its threading layer (at the first parallel kernel).

    GNU OpenMP (numba's threading layer on Linux) lets its idle threads spin for a while before they
    sleep. With its default spin, a two-thread h1 step on a machine whose other core was busy took 7.8 ms
    instead of 1.2 ms; a short spin keeps the fast hand-over when the cores are free (1000-body packing:
    0.81 ms on two threads, 1.18 ms on one) and costs ~1.4× when one is busy. The user's own
    ``GOMP_SPINCOUNT`` wins. Set here, before the first parallel region, rather than when this module is
    imported: a process that never runs one (one thread) keeps its environment as it was. GNU OpenMP
    also cannot survive a fork after a parallel region: dempoly's own process pools start their workers
    fresh (`dempoly.heaps.process_pool`).
    """
    os.environ.setdefault("GOMP_SPINCOUNT", "10000")


_KERNELS = (
    _world_vertices, _narrow_range, _narrow, _compact, _law, _accumulate, _sorted_history, _kinetic_energies,
    _run,
)  # fmt: skip
# Seconds the kernels took to compile or load in this process (None: not yet).
COMPILE_TIME: float | None = None
# Measured on a 2-core machine (benchmarks: start-up); said before a cold compile.
_COLD_COMPILE_SECONDS = 30


def _cached() -> bool:
    """Whether every kernel has a fresh compiled version in numba's disk cache."""
    try:
        return all(len(k._cache._cache_file._load_index()) > 0 for k in _KERNELS)
    except Exception:  # pragma: no cover - numba internals changed: assume a compile is due
        return False


def ensure_compiled(announce: bool = True) -> float:
    """Compile the kernels, or load them from the disk cache, once per process; returns the seconds taken.

    Before a cold compile, one line on stderr (on a terminal and off it) says what is happening and
    about how long it takes; `dempoly warm-up` does this ahead of time.
    """
    global COMPILE_TIME
    if COMPILE_TIME is not None:
        return COMPILE_TIME
    COMPILE_TIME = 0.0  # the warm-up scene below builds a CompiledEngine too
    note = f"once, about {_COLD_COMPILE_SECONDS} s on 2 cores; later runs load it from numba's disk cache"
    cold = announce and not _cached()
    heartbeat = Heartbeat("compiling the compiled engine", note) if cold else contextlib.nullcontext()
    with heartbeat, warnings.catch_warnings():  # also where a caller (pytest) has reset the filters
        warnings.simplefilter("ignore", NumbaIRAssumptionWarning)
        COMPILE_TIME = warm_up()
    return COMPILE_TIME


def warm_up() -> float:
    """Compile (or load from the disk cache) every kernel on a two-body scene; returns the time taken in s."""
    from dempoly.geometry import regular_polygon
    from dempoly.scene import Scene
    from dempoly.simulation import Simulation

    start = time.perf_counter()
    scene = Scene(params=contact.ContactParams(mu=0.3))
    scene.add_wall([(-2e-3, -1e-3), (2e-3, -1e-3), (2e-3, 0.0), (-2e-3, 0.0)])
    scene.add_body(regular_polygon(12, 0.5e-3), (0.0, 0.49e-3))
    scene.add_body(regular_polygon(12, 0.5e-3), (0.0, 1.45e-3))
    for integrator in ("gear6", "verlet"):
        sim = Simulation(scene, 1e-6, integrator, engine="compiled")
        sim.run(steps=2)
        sim.run_measuring(2, 1, np.ones(2, dtype=bool))
        m = sim.model
        _kinetic_energies(m.mass, m.inertia, sim.state.qdot, np.ones(2, dtype=bool))
    return time.perf_counter() - start


# ---------------------------------------------------------------------------------------------------------
# The engine
# ---------------------------------------------------------------------------------------------------------


class _Buffers:
    """Work arrays of one engine, sized for a candidate list (reused while it lasts)."""

    def __init__(self, n_bodies: int, width: int, candidates: int, springs: int) -> None:
        self.candidates = candidates
        self.world = np.empty((n_bodies, width, 2))
        self.hit = np.zeros(candidates, dtype=np.bool_)
        self.slots = np.empty((candidates, 7))
        self.ii, self.jj = np.empty(candidates, dtype=np.int64), np.empty(candidates, dtype=np.int64)
        self.area, self.point, self.normal = (
            np.empty(candidates),
            np.empty((candidates, 2)),
            np.empty((candidates, 2)),
        )
        self.law = np.empty((candidates, _LAW_COLUMNS))
        self.force, self.torque = np.empty((n_bodies, 2)), np.empty(n_bodies)
        size = max(candidates, springs)
        self.keys, self.springs = np.empty(size, dtype=np.int64), np.empty(size)


@register_engine
class CompiledEngine(Engine):
    """The reference engine's algorithm compiled with numba (see the module docstring).

    Parameters
    ----------
    model : Model
        Body constants, walls, contact parameters.
    threads : int or None
        Threads of the parallel stages (see `set_threads`).
    """

    name = "compiled"

    def __init__(self, model, threads: int | None = None) -> None:
        super().__init__(model)
        self.policy = ThreadPolicy(threads)
        self.threads = set_threads(self.policy.most)  # the most it uses (`dempoly.engines.threads`)
        ensure_compiled()
        self._body = np.ascontiguousarray(model.vertices, dtype=float)
        self._wall_counts = np.asarray(model.wall_counts, dtype=np.int64)
        self._counts = np.asarray(model.counts, dtype=np.int64)
        self._radius = np.ascontiguousarray(model.radius, dtype=float)
        self._mass = np.ascontiguousarray(model.mass, dtype=float)
        self._width = max(self._body.shape[1], self.wall_world.shape[1])
        self._buffers: _Buffers | None = None

    def _buffers_for(self, candidates, springs: int = 0) -> _Buffers:
        k = candidates.i.size + candidates.wall_i.size
        b = self._buffers
        if b is None or b.candidates < k or b.keys.size < springs:
            b = self._buffers = _Buffers(self.model.n_bodies, self._width, max(k, 1), springs)
        return b

    def narrow_phase(self, q, candidates):
        q = np.ascontiguousarray(q, dtype=float)
        b = self._buffers_for(candidates)
        _world_vertices(self._body, self._counts, q, b.world)
        c = candidates
        k = c.i.size + c.wall_i.size
        threads = self.policy.for_work(k)
        args = (
            b.world,
            self._counts,
            q,
            self._radius,
            c.i,
            c.j,
            self.wall_world,
            self._wall_counts,
            c.wall_i,
            c.wall,
        )
        if threads > 1:
            with _PARALLEL:
                _before_parallel()
                numba.set_num_threads(threads)
                _narrow(*args, threads, b.hit[:k], b.slots[:k])
        else:
            _narrow_range(*args, 0, k, *pair_overlap.work_arrays(self._width), b.hit[:k], b.slots[:k])
        n = _compact(
            c.i, c.j, c.wall_i, c.wall, b.hit[:k], b.slots[:k], b.ii, b.jj, b.area, b.point, b.normal
        )
        return ContactGeometry.from_encoded(
            b.ii[:n].copy(), b.jj[:n].copy(), b.area[:n].copy(), b.point[:n].copy(), b.normal[:n].copy()
        )

    def contact_law(self, geometry, q, qdot, history, dt, *, friction, rotation):
        p = self.model.params
        g = geometry
        n = len(g)
        ii, jj = g.i, np.ascontiguousarray(g.partner)
        keys = contact_keys(history.i, history.j) if friction else np.zeros(0, dtype=np.int64)
        springs = np.ascontiguousarray(history.xi, dtype=float) if friction else np.zeros(0)
        law = np.empty((n, _LAW_COLUMNS))
        _law(
            n, ii, jj, g.area, np.ascontiguousarray(g.point), np.ascontiguousarray(g.normal),
            np.ascontiguousarray(q, dtype=float), np.ascontiguousarray(qdot, dtype=float), self._mass,
            self.wall_q, self.wall_qdot, keys, springs, float(dt), float(p.Y), float(p.gamma_n), float(p.mu),
            float(p.k_t), bool(p.reduced), bool(p.tensile), bool(friction), law,
        )  # fmt: skip
        force, torque = np.empty((self.model.n_bodies, 2)), np.empty(self.model.n_bodies)
        _accumulate(n, ii, jj, law, bool(rotation), force, torque)
        contacts = Contacts.of(g, law[:, 4].copy(), law[:, 5].copy())
        springs_now = ContactHistory.from_arrays(ii, jj, law[:, 5]) if friction else ContactHistory()
        return Evaluation(force, torque, springs_now, contacts)

    def kinetic_energies(self, mass, inertia, qdot, members):
        return _kinetic_energies(
            np.ascontiguousarray(mass, dtype=float), np.ascontiguousarray(inertia, dtype=float),
            np.ascontiguousarray(qdot, dtype=float), np.ascontiguousarray(members, dtype=np.bool_),
        )  # fmt: skip

    def run_steps(self, steps: int, run: StepContext) -> StepOutcome:
        """Advance ``run`` (the state and settings of a `Simulation`; its arrays in place) by up to
        ``steps`` steps in one compiled call; returns what happened (`StepOutcome`)."""
        m = self.model
        p = m.params
        c = run.candidates
        b = self._buffers_for(c, len(run.history))
        k = c.i.size + c.wall_i.size
        # a probe of the other thread count runs fewer steps; the caller asks again for the rest
        threads, steps = self.policy.plan(k, steps)
        h = run.history
        n_springs = np.array([len(h)], dtype=np.int64)
        b.keys[: len(h)] = contact_keys(h.i, h.j)
        b.springs[: len(h)] = h.xi
        n_contacts = np.zeros(1, dtype=np.int64)
        info = np.zeros(3, dtype=np.int64)
        sampling = run.sampling
        samples = sampling.samples if sampling is not None else _NO_SAMPLES
        start = time.perf_counter()
        with _PARALLEL if threads > 1 else contextlib.nullcontext():
            if threads > 1:
                _before_parallel()
                numba.set_num_threads(threads)
            done = _run(
                steps, run.gear, run.corrector, run.dt, run.q, run.qdot, run.extra, run.move,
                self._body, self._counts, self._radius, self._mass, run.inv_mass, run.inv_inertia,
                run.gravity, run.has_gravity, run.rotation, run.body_area, self.wall_world, self._wall_counts,
                run.moving_walls, m.wall_moves, m.wall_frame, m.wall_pivot, m.wall_velocity, m.wall_omega,
                self.wall_q, self.wall_qdot, run.wall_reference,
                c.i, c.j, c.wall_i, c.wall, run.reference, run.half_skin2, run.check_list,
                b.keys, b.springs, n_springs,
                float(p.Y), float(p.gamma_n), float(p.mu), float(p.k_t), bool(p.reduced), bool(p.tensile),
                run.friction, run.max_overlap, run.quarter_radius2, run.first_step, run.energy_check, run.e0,
                run.allowed, b.world, b.hit[:k], b.slots[:k], b.ii, b.jj, b.area, b.point, b.normal, b.law,
                b.force, b.torque, run.accel, run.predicted, run.qp, run.vp, threads, n_contacts, info,
                *(sampling.arguments() if sampling is not None else _NO_SAMPLING), samples,
            )  # fmt: skip
        self.policy.record(threads, time.perf_counter() - start, done)
        n, m = int(n_contacts[0]), int(n_springs[0])
        contacts = history = None
        if n_contacts[0] or done:
            g = ContactGeometry.from_encoded(
                b.ii[:n].copy(), b.jj[:n].copy(), b.area[:n].copy(), b.point[:n].copy(), b.normal[:n].copy()
            )
            contacts = Contacts.of(g, b.law[:n, 4].copy(), b.law[:n, 5].copy())
        if done:
            keys = b.keys[:m]
            history = ContactHistory(keys >> 32, _partner(keys), b.springs[:m].copy())
        return StepOutcome(int(done), Stop(int(info[0])), int(info[1]), contacts, history, int(info[2]))


def _partner(keys: np.ndarray) -> np.ndarray:
    """The partner j of `contact_keys` (j = −1 − w for walls), from the low 32 bits."""
    low = keys & ((1 << 32) - 1)
    return np.where(low >= 1 << 31, low - (1 << 32), low)


_NO_SAMPLES = np.zeros((0, 2))
_NO_SAMPLING = (0, np.zeros(0), np.zeros(0), np.zeros(0, dtype=np.bool_))


@dataclass(frozen=True)
class Sampling:
    """Mean kinetic energies (`dempoly.state.mean_kinetic_energies`) of ``members`` to take inside a run
    of steps, at every step divisible by ``every``, into the rows of ``samples`` (K, 2) in J
    (translational, rotational); `StepOutcome.samples` says how many rows were filled."""

    every: int
    mass: np.ndarray  # (N,) kg
    inertia: np.ndarray  # (N,) kg m², 0 where the angle does not turn
    members: np.ndarray  # (N,) bool
    samples: np.ndarray  # (K, 2)

    def arguments(self) -> tuple:
        return self.every, self.mass, self.inertia, self.members


@dataclass(frozen=True)
class StepContext:
    """The inputs of a compiled run of steps (cf. Box2D v3's ``b2StepContext``), built by `Simulation`.

    The state arrays (``q``, ``qdot``, ``extra``) are copies of the simulation's, advanced in place; the
    work arrays (``accel``, ``predicted``, ``qp``, ``vp``) are reused from call to call. Units: SI
    (m, s, kg; coordinates (x, y, angle) per body).
    """

    # the integrator
    gear: bool  # Gear6 (True) or velocity Verlet
    corrector: np.ndarray  # (6,) Gear's corrector coefficients (`Gear6.corrector`)
    dt: float  # s
    # the state, advanced in place
    q: np.ndarray  # (N, 3)
    qdot: np.ndarray  # (N, 3)
    extra: np.ndarray  # (4, N, 3) Gear's r_2…r_5, or Verlet's last acceleration in extra[0]
    history: ContactHistory  # the tangential springs before the run
    first_step: int  # steps done before the run
    # the bodies
    move: np.ndarray  # (N, 3) bool: the degrees of freedom that move
    inv_mass: np.ndarray  # (N,) 1/kg, 0 for fixed bodies
    inv_inertia: np.ndarray  # (N,) 1/(kg m²), 0 where the angle does not move
    gravity: np.ndarray  # (N, 2) m/s², 0 for fixed bodies
    has_gravity: bool
    rotation: bool
    friction: bool
    body_area: np.ndarray  # (N,) m²
    # the neighbour list
    candidates: Candidates
    reference: np.ndarray  # (N, 3) positions at the last build
    half_skin2: float  # (skin/2)² in m²
    check_list: bool  # False: every pair is a candidate (no skin test)
    moving_walls: bool
    wall_reference: np.ndarray  # (W, n, 2) the walls at the last build (when some move)
    # the guards
    max_overlap: float  # fraction of the smaller polygon's area
    quarter_radius2: float  # (smallest radius / 4)² in m²
    energy_check: bool
    e0: float  # J, the energy reference
    allowed: float  # J, the allowed growth
    # work arrays
    accel: np.ndarray  # (N, 3)
    predicted: np.ndarray  # (6, N, 3)
    qp: np.ndarray  # (N, 3) predicted coordinates
    vp: np.ndarray  # (N, 3) predicted rates
    # the measures of a relaxation, or None
    sampling: Sampling | None = None


@dataclass(frozen=True)
class StepOutcome:
    """What a compiled run of steps did: ``steps`` taken, why it ``stop``-ped, the force ``evaluations``,
    the ``contacts`` of the last evaluation (None: none was made), the springs after the last step
    (``history``; None when no step was taken) and the kinetic-energy ``samples`` taken."""

    steps: int
    stop: Stop
    evaluations: int
    contacts: Contacts | None
    history: ContactHistory | None
    samples: int = 0  # rows of `Sampling.samples` filled
