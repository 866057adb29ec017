"""Where the narrow phase's time goes: ``python -m benchmarks.narrow_stages [--steps N ...] [--repeats R]``.

The h1 lattice (1717 bodies) is run N steps on the compiled engine; at that state the candidate pairs
are sent through copies of `dempoly.pair_overlap.pair_overlap` that stop after one stage each (the
relative vertices and the box test; the facing edges; the clipping of P's edges, `piece_sums`; Q's
chains, `chain_sums`; the output and the normal: the whole function), compiled like the engine's narrow
phase (no reference counting) and timed in turn, repeat by repeat, in CPU time (the machine is shared).
A stage's cost is the difference of two neighbouring copies. The copies are made from the module's own
source by inserting a return after each stage, so the profile follows the code as it is.
"""

from __future__ import annotations

import argparse
import importlib.util
import inspect
import sys
import time
import warnings

import numpy as np

STAGES = (
    ("relative vertices, box test", "    p_faces, _ = facing_edges("),
    ("facing edges", "    snap = SNAP_ULPS"),
    ("clipping of P's edges (piece_sums)", "    if n_p > 0:\n"),
    ("Q's chains (chain_sums, contained_sums)", "    cross = total_p + total_q\n"),
)


def _truncated(stop: int):
    """A copy of dempoly.pair_overlap whose `pair_overlap` returns False before stage ``stop`` (1-based;
    len(STAGES) + 1: the whole function)."""
    from dempoly import pair_overlap

    source = inspect.getsource(pair_overlap)
    if stop <= len(STAGES):
        marker = STAGES[stop - 1][1]
        head, _, tail = source.rpartition(marker)
        source = head + "    return False\n" + marker + tail
    spec = importlib.util.spec_from_loader(f"_pair_overlap_stop{stop}", loader=None)
    module = importlib.util.module_from_spec(spec)
    exec(compile(source, f"<pair_overlap stop {stop}>", "exec"), module.__dict__)
    return module


def _kernel(module):
    import numba
    from numba.extending import register_jitable

    for name in ("pair_overlap", "overlap_of_relative", "work_arrays"):
        register_jitable(getattr(module, name))
    for name in (
        "relative_vertices", "facing_edges", "line_distances", "clip_edge", "piece_sums", "vertex_plane",
        "store_piece", "chain_sums", "contained_sums", "polygon_centroid", "contained_normal",
    ):  # fmt: skip
        register_jitable(inline="always")(getattr(module, name))
    overlap = module.pair_overlap

    @numba.njit(nogil=True, error_model="numpy", _nrt=False)
    def narrow(world, counts, q, radius, ci, cj, w, code, out, pieces, hit):
        for k in range(ci.size):
            i, j = ci[k], cj[k]
            dx, dy = q[j, 0] - q[i, 0], q[j, 1] - q[i, 1]
            reach = radius[i] + radius[j]
            hit[k] = dx * dx + dy * dy < reach * reach and overlap(
                world, i, counts[i], world, j, counts[j], w, code, out, pieces
            )

    return narrow


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.narrow_stages", description=__doc__)
    parser.add_argument("--steps", type=int, nargs="+", default=[400, 3000], help="h1 states to profile")
    parser.add_argument("--repeats", type=int, default=9)
    parser.add_argument("--calls", type=int, default=50, help="narrow phases per repeat")
    args = parser.parse_args(argv)
    from numba.core.errors import NumbaIRAssumptionWarning

    from benchmarks.scenes import h1_lattice
    from dempoly import Simulation, suggest_dt
    from dempoly.engines import compiled

    warnings.simplefilter("ignore", NumbaIRAssumptionWarning)
    modules = [_truncated(s) for s in range(1, len(STAGES) + 2)]
    kernels = [_kernel(m) for m in modules]
    scene = h1_lattice(100)
    sim = Simulation(scene, suggest_dt(scene), engine="compiled", threads=1)
    names = [s[0] for s in STAGES] + ["output and normal"]
    for steps in sorted(args.steps):
        sim.run(steps=steps - sim.state.step)
        c, eng = sim.neighbour_list._candidates, sim.engine
        world = np.empty((len(scene.bodies), eng._body.shape[1], 2))
        compiled._world_vertices(eng._body, eng._counts, sim.state.q, world)
        hit = np.zeros(c.i.size, dtype=np.bool_)
        calls = [
            (k, (world, eng._counts, sim.state.q, eng._radius, c.i, c.j, *m.work_arrays(world.shape[1]), hit))
            for k, m in zip(kernels, modules, strict=True)
        ]
        for kernel, a in calls:
            kernel(*a)
        hits = int(hit.sum())
        cpu = [[] for _ in calls]
        for _ in range(args.repeats):
            for n, (kernel, a) in enumerate(calls):
                start = time.process_time()
                for _ in range(args.calls):
                    kernel(*a)
                cpu[n].append(1e9 * (time.process_time() - start) / args.calls / c.i.size)
        medians = [float(np.median(t)) for t in cpu]
        print(
            f"h1 after {steps} steps: {c.i.size} candidate pairs, {hits} overlapping; ns per candidate pair"
        )
        previous = 0.0
        for name, m in zip(names, medians, strict=True):
            print(f"  {name:42s} {m - previous:7.1f}  (cumulative {m:7.1f})")
            previous = m
    return 0


if __name__ == "__main__":
    sys.exit(main())
