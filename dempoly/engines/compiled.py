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
- STAGE skin test: dempoly.neighbours.squared_displacement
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
- STAGE tethers: dempoly.tether.add_tethers
- STAGE source test: dempoly.neighbours.near_point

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
  blow-up checks, for Gear6 and Verlet, and the measures of a relaxation and the source test of a pour.
  It returns to Python only when the neighbour list must be rebuilt, when a check fails (Python then
  redoes that step and raises the named error), when a pour's source is clear, or when the steps asked
  for are done (observers, the progress bar).

The narrow phase, nine tenths of a step, runs in parallel over pairs (numba ``prange``; `set_threads`):
each pair's result goes to its own slot, and the contact law and the accumulation of forces follow in
one serial pass in the reference's order, so a run is bit-identical for any number of threads.

JIT compilation is cached on disk (numba's ``cache=True``): in ``__pycache__`` next to this file, or
numba's user-wide cache directory when that is not writable, or ``NUMBA_CACHE_DIR``. The cache is keyed
on the sources of this module and of the modules compiled into it, so editing the contact law recompiles
the kernels. Before a cold compile a line on stderr says so (`ensure_compiled`); `dempoly warm-up`
compiles ahead of time.

Global effects, all of them: importing this module adds dempoly's cache locators in front of numba's
(`_install_cache_locator`: they answer for this file only and fall back to numba's own for every other);
the first parallel kernel sets ``GOMP_SPINCOUNT`` if the user has not (`_before_parallel`); `set_threads`
sets numba's thread count. Nothing else: no warning filter is installed (numba's pedantic warning is
silenced only while the kernels compile, `ensure_compiled`), no other environment variable is touched,
and `warm_up` builds no `Simulation` (the engine's constructor compiles; `warm_up` is that step).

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
from typing import NamedTuple

import numba
import numpy as np
from numba import prange
from numba.core.errors import NumbaIRAssumptionWarning
from numba.extending import register_jitable

from dempoly import contact, guards, integrators, neighbours, pair_overlap, state, tether
from dempoly import walls as kinematic_walls
from dempoly.engines.base import ContactGeometry, Contacts, Engine, Evaluation, register_engine
from dempoly.engines.threads import ThreadPolicy, most_threads
from dempoly.neighbours import Candidates
from dempoly.overlap import OverlapBatch
from dempoly.progress import Heartbeat
from dempoly.state import ContactHistory, contact_keys, contact_pair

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
    neighbours.squared_displacement,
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
    tether.add_tethers,
    neighbours.near_point,
)
# Registering each function lets numba compile calls to it inside the kernels, while it stays an
# ordinary Python function for the other engines; the helpers of the contact law and of the overlap too.
for _function in (
    contact.cross,
    contact.characteristic_length,
    contact.wall_characteristic_length,
    contact.reduced_mass,
    contact.contact_mass,
    guards.overlap_fraction,
    contact.elastic_force,
    contact.damping_force,
    contact.relative_velocity,
    contact.tangential_spring,
    tether.tether_force,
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
    Path(neighbours.__file__),
    Path(guards.__file__),
    Path(tether.__file__),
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
    SOURCE_CLEAR = 7  # the step is taken; a pour's source is clear (`dempoly.simulation.SourceClear`)


# Columns of the contact-law slots: force on j (x, y), torques on i and j, F_n, ξ.
_LAW_COLUMNS = 6

# Slots of `KernelContext.info`, the kernel's counters (int64): why it stopped (`Stop`), the force
# evaluations, the measures taken, the contacts of the last evaluation, the springs after the last step.
_STOP, _EVALUATIONS, _SAMPLES, _CONTACTS, _SPRINGS = range(5)


class KernelContext(NamedTuple):
    """Everything `_run` reads and writes: one typed step context (cf. Box2D v3's ``b2StepContext``).

    Built in one place, `CompiledEngine.kernel_context`, from the simulation's `StepContext`, the model
    and the engine's work arrays; numba compiles `_run` for this tuple's field types, so each field keeps
    one type (a float stays a float, an array its dtype, rank and layout). A new input of the kernel is a
    new field here and one line in `CompiledEngine.kernel_context`. Units: SI (m, s, kg; coordinates
    (x, y, angle) per body); N bodies, W walls, K candidate pairs.
    """

    # the integrator
    gear: bool  # Gear6 (True) or velocity Verlet
    corrector: np.ndarray  # (6,) Gear's corrector coefficients
    dt: float  # s
    first_step: int  # steps done before the run
    # the state, advanced in place
    q: np.ndarray  # (N, 3)
    qdot: np.ndarray  # (N, 3)
    extra: np.ndarray  # (4, N, 3) Gear's r_2…r_5, or Verlet's last acceleration in extra[0]
    # the bodies
    move: np.ndarray  # (N, 3) bool: the degrees of freedom that move
    body: np.ndarray  # (N, n, 2) body-frame vertices, padded
    counts: np.ndarray  # (N,) vertex counts
    radius: np.ndarray  # (N,) bounding radii
    mass: np.ndarray  # (N,) kg (inf when fixed)
    inv_mass: np.ndarray  # (N,) 1/kg, 0 for fixed bodies
    inv_inertia: np.ndarray  # (N,) 1/(kg m²), 0 where the angle does not move
    gravity: np.ndarray  # (N, 2) m/s², 0 for fixed bodies
    has_gravity: bool
    rotation: bool
    body_area: np.ndarray  # (N,) m²
    # the walls (placed at each step's time when some move)
    walls: np.ndarray  # (W, m, 2) world vertices
    wall_counts: np.ndarray  # (W,)
    moving_walls: bool
    wall_moves: np.ndarray  # (W,) bool
    wall_frame: np.ndarray  # (W, m, 2) vertices about the pivot at t = 0
    wall_pivot: np.ndarray  # (W, 2)
    wall_velocity: np.ndarray  # (W, 2) m/s
    wall_omega: np.ndarray  # (W,) rad/s
    wall_q: np.ndarray  # (W, 3) pivots and angles now
    wall_qdot: np.ndarray  # (W, 3) their rates
    wall_reference: np.ndarray  # (W, m, 2) the walls at the neighbour list's last build
    # the neighbour list
    ci: np.ndarray  # (K_b,) candidate body pairs (i, j)
    cj: np.ndarray
    wi: np.ndarray  # (K_w,) candidate body–wall pairs (body, wall)
    ww: np.ndarray
    reference: np.ndarray  # (N, 3) positions at the last build
    half_skin2: float  # (skin/2)² in m²
    check_list: bool  # False: every pair is a candidate (no skin test)
    # the contact law (`dempoly.contact.ContactParams`) and the springs, sorted by contact key
    Y: float
    gamma_n: float
    mu: float
    k_t: float
    reduced: bool
    tensile: bool
    friction: bool
    keys: np.ndarray  # int64 contact keys; the first info[_SPRINGS] are open
    springs: np.ndarray  # their ξ in m
    # the guards
    max_overlap: float  # fraction of the smaller polygon's area
    quarter_radius2: float  # (smallest radius / 4)² in m²
    energy_check: bool
    e0: float  # J, the energy reference
    allowed: float  # J, the allowed growth
    # the measures of a relaxation (`Sampling`; sample_every = 0: none)
    sample_every: int
    sample_mass: np.ndarray  # (N,) kg
    sample_inertia: np.ndarray  # (N,) kg m²
    sample_members: np.ndarray  # (N,) bool
    samples: np.ndarray  # (S, 2) J
    # the source test of a pour (`dempoly.simulation.SourceClear`; source_every = 0: none)
    source_every: int
    source_x: float  # m
    source_y: float  # m
    source_radius: float  # m
    source_not_before: float  # s
    # work arrays
    world: np.ndarray  # (N, n, 2) world vertices
    hit: np.ndarray  # (K,) bool
    slots: np.ndarray  # (K, 7) the narrow phase's results
    ii: np.ndarray  # (K,) the contacts of the last evaluation: i, j (−1 − w for wall w), ...
    jj: np.ndarray
    area: np.ndarray
    point: np.ndarray
    normal: np.ndarray
    law: np.ndarray  # (K, 6) the contact law's results
    force: np.ndarray  # (N, 2)
    torque: np.ndarray  # (N,)
    accel: np.ndarray  # (N, 3)
    predicted: np.ndarray  # (6, N, 3)
    qp: np.ndarray  # (N, 3) predicted coordinates
    vp: np.ndarray  # (N, 3) predicted rates
    # scheduling and counters
    threads: int
    info: np.ndarray  # (5,) int64, the slots _STOP … _SPRINGS
    # the tethers (`dempoly.tether`; T of them, none: size 0)
    tether_body: np.ndarray  # (T,) int64
    tether_anchor: np.ndarray  # (T, 3): x, y (m), φ₀ (rad)
    tether_k: np.ndarray  # (T,) N/m (N·m/rad on φ)
    tether_c: np.ndarray  # (T,) N·s/m (N·m·s/rad on φ)
    tether_dofs: np.ndarray  # (T, 3) bool: x, y, φ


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
            m_j = np.inf
        else:
            j = jj[c]
            cjx, cjy, vjx, vjy, wj = q[j, 0], q[j, 1], qdot[j, 0], qdot[j, 1], qdot[j, 2]
            m_j = mass[j]
        m_red = contact.contact_mass(mass[i], m_j, wall)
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
def _tethers(body, anchor, k, c, dofs, q, qdot, rotation, force, torque):
    """`dempoly.tether.add_tethers`, compiled: the tethers' forces added after the contacts'."""
    tether.add_tethers(body, anchor, k, c, dofs, q, qdot, rotation, force, torque)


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
def _run(steps, x):
    """Advance ``steps`` steps of Gear6 (``x.gear``) or Verlet in place; returns the number of steps done.

    ``x`` is the `KernelContext` of the run (its fields are described there). The operations are those
    of `dempoly.integrators` on the packed coordinates (only the degrees of freedom with ``x.move``
    change) and of the simulation's force evaluation and guards (`dempoly.simulation`), in the same
    order. ``x.info[_STOP]`` says why it stopped: DONE, REBUILD (the predicted positions ``x.qp`` left
    the neighbour list's skin: the step is not taken), UNDEFINED_NORMAL or DEEP_OVERLAP (the step is not
    taken), NON_FINITE, TOO_FAST, ENERGY (the step is taken, the state fails a check), SOURCE_CLEAR (the
    step is taken; after it, a multiple of ``x.source_every``, no body is within ``x.source_radius`` of
    the source and the time is at least ``x.source_not_before``).
    ``x.info[_CONTACTS]`` and the contact arrays describe the last force evaluation; the springs
    (``x.keys``, ``x.springs``, ``x.info[_SPRINGS]`` of them) are those after the last step;
    ``x.info[_EVALUATIONS]`` counts the force evaluations, ``x.info[_SAMPLES]`` the measures taken.

    With ``x.moving_walls`` the kinematic walls are placed at each step's time (`dempoly.walls.wall_pose`,
    into ``x.walls``, ``x.wall_q``, ``x.wall_qdot``) before the list check, which then also asks whether
    a moving wall's vertex left the skin since ``x.wall_reference`` (the walls at the last build).
    """
    nb = x.q.shape[0]
    w1, code1, out1, pieces1 = pair_overlap.work_arrays(max(x.world.shape[1], x.walls.shape[1]))
    for s in range(steps):
        # 1. predict (Gear) or drift (Verlet)
        for b in range(nb):
            for d in range(3):
                if not x.move[b, d]:
                    x.qp[b, d], x.vp[b, d] = x.q[b, d], x.qdot[b, d]
                elif x.gear:
                    p0, p1, p2, p3, p4, p5 = integrators.predict(
                        x.q[b, d],
                        x.qdot[b, d] * x.dt,
                        x.extra[0, b, d],
                        x.extra[1, b, d],
                        x.extra[2, b, d],
                        x.extra[3, b, d],
                    )
                    x.predicted[0, b, d], x.predicted[1, b, d], x.predicted[2, b, d] = p0, p1, p2
                    x.predicted[3, b, d], x.predicted[4, b, d], x.predicted[5, b, d] = p3, p4, p5
                    x.qp[b, d], x.vp[b, d] = p0, p1 / x.dt
                else:
                    x.qp[b, d], x.predicted[0, b, d], x.vp[b, d] = integrators.verlet_drift(
                        x.q[b, d], x.qdot[b, d], x.extra[0, b, d], x.dt
                    )
        # 2. broad phase: is the neighbour list still valid at the predicted positions (and walls)?
        if x.moving_walls:
            t = (x.first_step + s + 1) * x.dt
            kinematic_walls.wall_pose(
                x.wall_moves, x.wall_frame, x.wall_counts, x.wall_pivot, x.wall_velocity, x.wall_omega, t,
                x.walls, x.wall_q, x.wall_qdot,
            )  # fmt: skip
        if x.check_list:
            moved = 0.0
            for b in range(nb):
                moved = max(
                    moved,
                    neighbours.squared_displacement(
                        x.qp[b, 0], x.qp[b, 1], x.reference[b, 0], x.reference[b, 1]
                    ),
                )
            if x.moving_walls:
                for v in range(x.wall_moves.size):
                    if x.wall_moves[v]:
                        for k in range(x.walls.shape[1]):
                            moved = max(
                                moved,
                                neighbours.squared_displacement(
                                    x.walls[v, k, 0],
                                    x.walls[v, k, 1],
                                    x.wall_reference[v, k, 0],
                                    x.wall_reference[v, k, 1],
                                ),
                            )
            if not moved <= x.half_skin2:
                x.info[_STOP] = Stop.REBUILD
                return s
        # 3. narrow phase and 4. checks of the contacts
        _world_vertices(x.body, x.counts, x.qp, x.world)
        if x.threads > 1:
            _narrow(
                x.world, x.counts, x.qp, x.radius, x.ci, x.cj, x.walls, x.wall_counts, x.wi, x.ww, x.threads,
                x.hit, x.slots,
            )  # fmt: skip
        else:  # no parallel region at all: no threading layer to start or to wait for
            _narrow_range(
                x.world, x.counts, x.qp, x.radius, x.ci, x.cj, x.walls, x.wall_counts, x.wi, x.ww, 0,
                x.hit.size, w1, code1, out1, pieces1, x.hit, x.slots,
            )  # fmt: skip
        n = _compact(x.ci, x.cj, x.wi, x.ww, x.hit, x.slots, x.ii, x.jj, x.area, x.point, x.normal)
        x.info[_CONTACTS] = n
        x.info[_EVALUATIONS] += 1  # a force evaluation (a step stopped for a rebuild has none)
        for c in range(n):
            if not (np.isfinite(x.normal[c, 0]) and np.isfinite(x.normal[c, 1])):
                x.info[_STOP] = Stop.UNDEFINED_NORMAL
                return s
        for c in range(n):
            j = x.jj[c]
            area_j = x.body_area[j] if j >= 0 else np.inf  # a wall (`guards.overlap_fraction`)
            if guards.too_deep(x.area[c], x.body_area[x.ii[c]], area_j, x.max_overlap):
                x.info[_STOP] = Stop.DEEP_OVERLAP
                return s
        # 5. contact law and accumulation
        _law(
            n, x.ii, x.jj, x.area, x.point, x.normal, x.qp, x.vp, x.mass, x.wall_q, x.wall_qdot,
            x.keys[: x.info[_SPRINGS]], x.springs[: x.info[_SPRINGS]], x.dt,
            x.Y, x.gamma_n, x.mu, x.k_t, x.reduced, x.tensile, x.friction, x.law,
        )  # fmt: skip
        _accumulate(n, x.ii, x.jj, x.law, x.rotation, x.force, x.torque)
        if x.tether_body.size:  # 5b. the tethers, after the contacts (`dempoly.tether`)
            tether.add_tethers(
                x.tether_body,
                x.tether_anchor,
                x.tether_k,
                x.tether_c,
                x.tether_dofs,
                x.qp,
                x.vp,
                x.rotation,
                x.force,
                x.torque,
            )
        # 6. accelerations and 7. correct
        for b in range(nb):
            x.accel[b, 0], x.accel[b, 1], x.accel[b, 2] = state.accelerations(
                x.force[b, 0], x.force[b, 1], x.torque[b], x.inv_mass[b], x.inv_inertia[b],
                x.gravity[b, 0], x.gravity[b, 1], x.has_gravity, x.rotation,
            )  # fmt: skip
            for d in range(3):
                if not x.move[b, d]:
                    continue
                if x.gear:
                    r, p = x.extra, x.predicted
                    x.q[b, d], x.qdot[b, d], r[0, b, d], r[1, b, d], r[2, b, d], r[3, b, d] = (
                        integrators.gear_correct(
                            p[0, b, d], p[1, b, d], p[2, b, d], p[3, b, d], p[4, b, d], p[5, b, d],
                            x.accel[b, d], x.dt, x.corrector,
                        )
                    )  # fmt: skip
                else:
                    x.q[b, d] = x.qp[b, d]
                    x.qdot[b, d] = integrators.verlet_kick(x.predicted[0, b, d], x.accel[b, d], x.dt)
                    x.extra[0, b, d] = x.accel[b, d]
        x.info[_SPRINGS] = _sorted_history(n, x.ii, x.jj, x.law, x.keys, x.springs) if x.friction else 0
        # 8. checks of the new state
        step = x.first_step + s + 1
        fastest, top = 0, -1.0
        for b in range(nb):
            for d in range(3):
                if not (np.isfinite(x.q[b, d]) and np.isfinite(x.qdot[b, d])):
                    x.info[_STOP] = Stop.NON_FINITE
                    return s + 1
            speed2 = x.qdot[b, 0] * x.qdot[b, 0] + x.qdot[b, 1] * x.qdot[b, 1]
            if speed2 > top:
                fastest, top = b, speed2
        if guards.too_fast(x.qdot[fastest, 0], x.qdot[fastest, 1], x.dt, x.quarter_radius2):
            x.info[_STOP] = Stop.TOO_FAST
            return s + 1
        if x.energy_check and step % 16 == 0:
            e = 0.0
            for b in range(nb):
                if x.inv_mass[b] > 0.0:
                    e += state.translational_energy(x.mass[b], x.qdot[b, 0], x.qdot[b, 1])
                    e -= x.mass[b] * (x.q[b, 0] * x.gravity[b, 0] + x.q[b, 1] * x.gravity[b, 1])
                if x.inv_inertia[b] > 0.0:
                    e += state.rotational_energy(1.0 / x.inv_inertia[b], x.qdot[b, 2])
            # the bound is checked again in Python, with numpy's sums, before anything is raised
            if e - x.e0 > 0.999999 * x.allowed:
                x.info[_STOP] = Stop.ENERGY
                return s + 1
        # 9. the measures of a relaxation (`dempoly.heaps.relaxation`), every ``sample_every`` steps
        if x.sample_every > 0 and step % x.sample_every == 0:
            k = x.info[_SAMPLES]
            x.samples[k, 0], x.samples[k, 1] = state.mean_kinetic_energies(
                x.sample_mass, x.sample_inertia, x.qdot, x.sample_members
            )
            x.info[_SAMPLES] = k + 1
        # 10. the source test of a pour (`dempoly.simulation.SourceClear`), every ``source_every`` steps:
        # the run ends at the first step at which no body is near the source
        if x.source_every > 0 and step % x.source_every == 0:
            clear = True
            for b in range(nb):
                if neighbours.near_point(x.q[b, 0], x.q[b, 1], x.source_x, x.source_y, x.source_radius):
                    clear = False
                    break
            if clear and step * x.dt >= x.source_not_before:
                x.info[_STOP] = Stop.SOURCE_CLEAR
                return s + 1
    x.info[_STOP] = Stop.DONE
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
    _world_vertices, _narrow_range, _narrow, _compact, _law, _accumulate, _tethers, _sorted_history,
    _kinetic_energies, _run,
)  # fmt: skip
# Seconds the kernels took to compile or load in this process (None: not yet).
COMPILE_TIME: float | None = None
# Said before a cold compile: what `ensure_compiled` takes with a fresh NUMBA_CACHE_DIR on a free machine,
# 40.0 s wall at load 0.8 (benchmarks/results/epyc-2core-idle-coldstart-session8.md). On the shared 2-core
# machine it takes longer, and even its CPU time grows with the load: measured for this module's kernels
# 62.1 s of CPU (118.7 s wall) while the load rose from 0.8 to 8.5, 66.1 s (145.8 s) at 8–9 and 74.9 s
# (119.5 s) at 4–5 (benchmarks/results/heap-pour-cost-issue18c.md). The heartbeat says how long it has gone.
_COLD_COMPILE_SECONDS = 40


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
    note = f"once, about {_COLD_COMPILE_SECONDS} s on a free core; later runs load it from numba's disk cache"
    cold = announce and not _cached()
    heartbeat = Heartbeat("compiling the compiled engine", note) if cold else contextlib.nullcontext()
    with heartbeat, warnings.catch_warnings():  # also where a caller (pytest) has reset the filters
        warnings.simplefilter("ignore", NumbaIRAssumptionWarning)
        COMPILE_TIME = warm_up()
    return COMPILE_TIME


def warm_up() -> float:
    """Compile (or load from the disk cache) every kernel on a two-body scene; returns the time taken in s.

    No `Simulation` is built (this module imports nothing of it): the kernels run through an engine
    made without its compile step (`CompiledEngine.uncompiled`; this is that step), on a `StepContext`
    made here with the array types and layouts the simulation's marshalling gives
    (`dempoly.engines.compiled_path`), so that numba's cache holds what the first real run asks for.
    """
    from dempoly.geometry import regular_polygon
    from dempoly.neighbours import NeighbourList
    from dempoly.scene import Scene

    start = time.perf_counter()
    scene = Scene(params=contact.ContactParams(mu=0.3))
    scene.add_wall([(-2e-3, -1e-3), (2e-3, -1e-3), (2e-3, 0.0), (-2e-3, 0.0)])
    scene.add_body(regular_polygon(12, 0.5e-3), (0.0, 0.49e-3))
    scene.add_body(regular_polygon(12, 0.5e-3), (0.0, 1.45e-3))
    scene.add_tether(1, (0.0, 1.45e-3), 1.0, 0.01)  # compiles the tethers' stage too
    model = scene.model()
    engine = CompiledEngine.uncompiled(model)
    n, dt = model.n_bodies, 1e-6
    q = np.array([[*r.position, r.angle] for r in scene.bodies])
    qdot = np.zeros((n, 3))
    lists = NeighbourList(model.radius, model.fixed, list(scene.walls), None, "brute")
    candidates = lists.candidates(q[:, 0:2])
    springs = engine.evaluate(q, qdot, candidates, ContactHistory(), dt, friction=True, rotation=True).history
    members = np.ones(n, dtype=np.bool_)
    for gear in (True, False):
        for sampling in (None, Sampling(1, model.mass, model.inertia, members, np.zeros((2, 2)))):
            run = StepContext(
                gear=gear, corrector=np.array([3 / 16, 251 / 360, 1.0, 11 / 18, 1 / 6, 1 / 60]), dt=dt,
                q=q.copy(), qdot=qdot.copy(), extra=np.zeros((4, n, 3)), history=springs, first_step=0,
                move=np.ones((n, 3), dtype=np.bool_), inv_mass=model.inv_mass, inv_inertia=model.inv_inertia,
                gravity=np.repeat(model.gravity[None, :], n, axis=0), has_gravity=True, rotation=True,
                friction=True, body_area=np.ascontiguousarray(model.area), candidates=candidates,
                reference=np.ascontiguousarray(lists.reference, dtype=float),
                half_skin2=(0.5 * lists.skin) ** 2,
                check_list=True, moving_walls=False, wall_reference=np.zeros((0, 3, 2)), max_overlap=0.1,
                quarter_radius2=(0.25 * float(np.min(model.radius))) ** 2, energy_check=True, e0=0.0,
                allowed=1.0, accel=np.empty((n, 3)), predicted=np.empty((6, n, 3)), qp=np.empty((n, 3)),
                vp=np.empty((n, 3)), sampling=sampling,
            )  # fmt: skip
            engine.run_steps(2, run)
    engine.kinetic_energies(model.mass, model.inertia, qdot, members)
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
        ensure_compiled()
        self._setup(model, threads)

    @classmethod
    def uncompiled(cls, model, threads: int | None = 1) -> CompiledEngine:
        """The engine without the compile step of its constructor: what `warm_up`, that step, runs."""
        engine = cls.__new__(cls)
        engine._setup(model, threads)
        return engine

    def _setup(self, model, threads: int | None) -> None:
        super().__init__(model)
        self.policy = ThreadPolicy(threads)
        self.threads = set_threads(self.policy.most)  # the most it uses (`dempoly.engines.threads`)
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
        if self.model.tether_body.size:
            _tethers(*self.model.tethers, np.ascontiguousarray(q, dtype=float),
                     np.ascontiguousarray(qdot, dtype=float), bool(rotation), force, torque)  # fmt: skip
        contacts = Contacts.of(g, law[:, 4].copy(), law[:, 5].copy())
        springs_now = ContactHistory.from_arrays(ii, jj, law[:, 5]) if friction else ContactHistory()
        return Evaluation(force, torque, springs_now, contacts)

    def kinetic_energies(self, mass, inertia, qdot, members):
        return _kinetic_energies(
            np.ascontiguousarray(mass, dtype=float), np.ascontiguousarray(inertia, dtype=float),
            np.ascontiguousarray(qdot, dtype=float), np.ascontiguousarray(members, dtype=np.bool_),
        )  # fmt: skip

    def kernel_context(self, run: StepContext, threads: int) -> KernelContext:
        """The `KernelContext` of a compiled run of ``run`` (the springs copied into the engine's arrays)."""
        m, p, c = self.model, self.model.params, run.candidates
        h = run.history
        b = self._buffers_for(c, len(h))
        k = c.i.size + c.wall_i.size
        b.keys[: len(h)] = contact_keys(h.i, h.j)
        b.springs[: len(h)] = h.xi
        info = np.zeros(5, dtype=np.int64)
        info[_SPRINGS] = len(h)
        sampling = run.sampling if run.sampling is not None else _NO_SAMPLING
        source = run.source
        source_every, (sx, sy) = (0, (0.0, 0.0)) if source is None else (source.every, source.point)
        return KernelContext(
            gear=bool(run.gear), corrector=run.corrector, dt=float(run.dt), first_step=int(run.first_step),
            q=run.q, qdot=run.qdot, extra=run.extra,
            move=run.move, body=self._body, counts=self._counts, radius=self._radius, mass=self._mass,
            inv_mass=run.inv_mass, inv_inertia=run.inv_inertia, gravity=run.gravity,
            has_gravity=bool(run.has_gravity), rotation=bool(run.rotation), body_area=run.body_area,
            walls=self.wall_world, wall_counts=self._wall_counts, moving_walls=bool(run.moving_walls),
            wall_moves=m.wall_moves, wall_frame=m.wall_frame, wall_pivot=m.wall_pivot,
            wall_velocity=m.wall_velocity, wall_omega=m.wall_omega, wall_q=self.wall_q,
            wall_qdot=self.wall_qdot, wall_reference=run.wall_reference,
            ci=c.i, cj=c.j, wi=c.wall_i, ww=c.wall, reference=run.reference,
            half_skin2=float(run.half_skin2), check_list=bool(run.check_list),
            Y=float(p.Y), gamma_n=float(p.gamma_n), mu=float(p.mu), k_t=float(p.k_t), reduced=bool(p.reduced),
            tensile=bool(p.tensile), friction=bool(run.friction), keys=b.keys, springs=b.springs,
            max_overlap=float(run.max_overlap), quarter_radius2=float(run.quarter_radius2),
            energy_check=bool(run.energy_check), e0=float(run.e0), allowed=float(run.allowed),
            sample_every=int(sampling.every), sample_mass=sampling.mass, sample_inertia=sampling.inertia,
            sample_members=sampling.members, samples=sampling.samples,
            source_every=int(source_every), source_x=float(sx), source_y=float(sy),
            source_radius=0.0 if source is None else float(source.radius),
            source_not_before=0.0 if source is None else float(source.not_before),
            world=b.world, hit=b.hit[:k], slots=b.slots[:k], ii=b.ii, jj=b.jj, area=b.area, point=b.point,
            normal=b.normal, law=b.law, force=b.force, torque=b.torque,
            accel=run.accel, predicted=run.predicted, qp=run.qp, vp=run.vp,
            threads=int(threads), info=info,
            tether_body=m.tether_body, tether_anchor=m.tether_anchor, tether_k=m.tether_k,
            tether_c=m.tether_c, tether_dofs=m.tether_dofs,
        )  # fmt: skip

    def run_steps(self, steps: int, run: StepContext) -> StepOutcome:
        """Advance ``run`` (the state and settings of a `Simulation`; its arrays in place) by up to
        ``steps`` steps in one compiled call; returns what happened (`StepOutcome`)."""
        c = run.candidates
        # a probe of the other thread count runs fewer steps; the caller asks again for the rest
        threads, steps = self.policy.plan(c.i.size + c.wall_i.size, steps)
        x = self.kernel_context(run, threads)
        start = time.perf_counter()
        with _PARALLEL if threads > 1 else contextlib.nullcontext():
            if threads > 1:
                _before_parallel()
                numba.set_num_threads(threads)
            done = _run(steps, x)
        self.policy.record(threads, time.perf_counter() - start, done)
        info = x.info
        n, m = int(info[_CONTACTS]), int(info[_SPRINGS])
        contacts = history = None
        if n or done:
            g = ContactGeometry.from_encoded(
                x.ii[:n].copy(), x.jj[:n].copy(), x.area[:n].copy(), x.point[:n].copy(), x.normal[:n].copy()
            )
            contacts = Contacts.of(g, x.law[:n, 4].copy(), x.law[:n, 5].copy())
        if done:
            keys = x.keys[:m]
            history = ContactHistory(*contact_pair(keys), x.springs[:m].copy())
        stop = Stop(int(info[_STOP]))
        return StepOutcome(int(done), stop, int(info[_EVALUATIONS]), contacts, history, int(info[_SAMPLES]))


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


# no measures: arrays of the types `KernelContext` holds (numba compiles `_run` once for both cases)
_NO_SAMPLING = Sampling(0, np.zeros(0), np.zeros(0), np.zeros(0, dtype=np.bool_), np.zeros((0, 2)))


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
    # the test that ends the run at a clear source (`dempoly.simulation.SourceClear`: ``every``,
    # ``point``, ``radius``, ``not_before``), or None
    source: object | None = None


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
