"""The three heaps of the paper's §3 (docs/design.md §7): h1 on a lattice, h2 and h3 poured from a source.

- `h1`: 12-gons on a hexagonal lattice, the lowermost row of ``base`` particles fixed, each row three
  particles shorter than the one below (a 30° slope; 1717 particles for base 100), relaxed under gravity.
- `h2`: the same particles dropped one by one from a point source above the middle onto a slightly
  rough floor (fixed 12-gons at small random heights) until the heap's lowest layer holds about
  ``base`` particles, then relaxed.
- `h3`: the same onto a smooth floor (a wall).

``base_springs`` K mounts h1's lowest row (h2's floor grains) on vertical springs instead of fixing it, the
paper's variant of §3.1 (`dempoly.heaps.params.base_mounts`, `dempoly.Scene.add_tether`).

Each builder is a pure function of its `HeapParams` (every input, validated, a bad field named): it
returns a `Heap` (the final `Simulation` with what is needed to analyse it) and writes nothing;
`save` and `load` write and read a heap's folder. The modules:

- `params`: the particle, the lattice constants, `HeapParams`;
- `lattice` (h1) and `pouring` (h2, h3), around `build` (progress, checkpoints, resume);
- `relaxation`: the stop criterion (translational + rotational kinetic energy), dynamic or FIRE;
- `shape`: which particles form the heap, slopes, outline;
- `result`: `Heap`, `save`, `load`; `output`: folders written atomically; `checkpoint`;
- `ensemble`: many heaps on dask.distributed or a process pool;
- `paper`: the paper's Fig. 2 and Fig. 3 at paper scale and the page that compares them;
- `grains`: the grain sets (12-gons, size-disperse 12-gons, irregular polygons) and Luding's disorder;
- `sources`: where the pour drops its next grain (a point source, or rain over the base);
- `measures`: the dip, bond-orientational order, contact anisotropy, packing fraction, seed statistics;
- `cost`: the bodies, memory and time of building heaps, estimated before they start;
- `studies`: ensembles that ask what builds a dip, each with its criterion and page.

The heaps are data: they never draw (docs/design.md §8). `save`, `run_jobs`, `paper.write` and the
studies' pages take the drawing as a callable from the caller (`dempoly.figures`).

The heap is the largest group of movable particles held together by their contacts (`heap_members`):
a 12-gon rolls far on a smooth floor, and particles that rolled away or fell off the floor's edge are
not part of it. Its angle of repose is atan(2H/W) from its height and the span of its lowest layer
(`angle_of_repose`, which also fits each flank).
"""

from dempoly.heaps.build import Build
from dempoly.heaps.checkpoint import CHECKPOINT_EVERY_S, Checkpoint
from dempoly.heaps.ensemble import (
    BUILDERS,
    JobOutcome,
    build,
    build_many,
    dask_available,
    ensemble_params,
    members,
    process_pool,
    run_job,
    run_jobs,
)
from dempoly.heaps.lattice import h1, h1_positions
from dempoly.heaps.output import check_output_dir, staged
from dempoly.heaps.params import (
    CIRCUMRADIUS,
    FACE_ANGLE,
    GRAVITY,
    KINDS,
    LATTICE_GAP,
    RELAXERS,
    ROW_HEIGHT,
    SIDES,
    SPACING,
    HeapParams,
    default_engine,
    heap_dt,
    particle,
)
from dempoly.heaps.pouring import h2, h3
from dempoly.heaps.relaxation import FIRE, continue_relaxation, kinetic_energies, relax, window_steps
from dempoly.heaps.result import Heap, load, read_profiles_csv, save
from dempoly.heaps.shape import (
    angle_of_repose,
    base_width,
    bottom_layer,
    carried,
    heap_cluster,
    heap_members,
    surface_profile,
    triangle_misfit,
)

__all__ = [
    "BUILDERS", "Build", "CHECKPOINT_EVERY_S", "CIRCUMRADIUS", "Checkpoint", "FACE_ANGLE", "FIRE",
    "GRAVITY", "Heap", "HeapParams", "JobOutcome", "KINDS", "LATTICE_GAP", "RELAXERS", "ROW_HEIGHT",
    "SIDES", "SPACING", "angle_of_repose", "base_width", "bottom_layer", "build", "build_many", "carried",
    "check_output_dir", "continue_relaxation", "dask_available", "default_engine", "ensemble_params",
    "h1", "h1_positions", "h2", "h3", "heap_cluster", "heap_dt", "heap_members", "kinetic_energies",
    "load", "read_profiles_csv",
    "members", "particle", "process_pool", "relax", "run_job", "run_jobs", "save", "staged",
    "surface_profile", "triangle_misfit", "window_steps",
]  # fmt: skip
