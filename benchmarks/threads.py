"""Where a second thread starts to pay: ``python -m benchmarks.threads --out STEM [--busy]``.

The h1 lattice at several bottom rows (a few dozen to 1717 bodies), ``--steps`` steps per call of
`Simulation.run` on one thread and on every core, the two taking turns call by call so that a change in
the machine's load falls on both. With ``--busy`` a busy-loop process runs beside the measurement (a
competing load on one core, as another build or a second helper would be). Reports, per size, the
candidate pairs (the work the parallel narrow phase shares out), the median wall time per step of each
thread count and their ratio. Writes ``OUT.json`` and ``OUT.md``; the crossover it finds is the one
`dempoly.engines.compiled.PARALLEL_MIN_CANDIDATES` records.
"""

from __future__ import annotations

import argparse
import os
import shlex
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from benchmarks.scenes import h1_lattice
from benchmarks.timing import machine
from dempoly.io import write_json

SIZES = (6, 10, 16, 25, 40, 63, 100)


def compare(base: int, steps: int, repeats: int) -> dict:
    """One thread against every core on the h1 lattice of bottom row ``base``, call by call."""
    import numba

    from dempoly import Simulation, suggest_dt

    scene = h1_lattice(base)
    dt = suggest_dt(scene)
    cores = numba.config.NUMBA_NUM_THREADS
    counts = (1, cores, None)  # None: the default policy (`dempoly.engines.threads`)
    sims = {t: Simulation(scene, dt, engine="compiled", threads=t) for t in counts}
    for sim in sims.values():
        sim.run(steps=steps)  # the list built, the kernels loaded
    times: dict[int | None, list[float]] = {t: [] for t in sims}
    for r in range(repeats):
        # each count in each place of the round in turn: a call right after the all-cores call meets its
        # threads still spinning (a busy machine: 1.1-1.4x on one thread, measured with a fixed order)
        for t in counts[r % 3 :] + counts[: r % 3]:
            sim = sims[t]
            start = time.perf_counter()
            sim.run(steps=steps)
            times[t].append((time.perf_counter() - start) / steps)
    one, many, default = (float(np.median(times[t])) for t in counts)
    same = all(np.array_equal(sims[1].state.q, sims[t].state.q) for t in counts)
    return {
        "base": base,
        "bodies": len(scene.bodies),
        "candidate_pairs": int(sims[1].neighbour_list.built.i.size),
        "one_thread_ms_per_step": 1e3 * one,
        f"{cores}_threads_ms_per_step": 1e3 * many,
        "one_over_many": one / many,
        "default_ms_per_step": 1e3 * default,
        "default_over_one": default / one,
        "bit_identical": same,
        "per_call_s": {str(t): v for t, v in times.items()},
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.threads", description=__doc__)
    parser.add_argument("--out", type=Path, required=True, help="results stem OUT (writes OUT.json, OUT.md)")
    parser.add_argument("--sizes", type=int, nargs="+", default=list(SIZES), help="bottom rows of h1")
    parser.add_argument("--steps", type=int, default=200, help="steps per timed call")
    parser.add_argument("--repeats", type=int, default=9, help="a multiple of 3 (see compare)")
    parser.add_argument("--busy", action="store_true", help="a busy-loop process beside the measurement")
    args = parser.parse_args(argv)
    busy = None
    if args.busy:
        busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        rows = []
        for base in args.sizes:
            r = compare(base, args.steps, args.repeats)
            rows.append(r)
            print(
                f"  base {base}: {r['bodies']} bodies, {r['candidate_pairs']} candidates, "
                f"one thread / all = {r['one_over_many']:.2f}, "
                f"default / one thread = {r['default_over_one']:.3f}",
                flush=True,
            )
    finally:
        if busy is not None:
            busy.kill()
            busy.wait()
    results = {
        "command": shlex.join([sys.executable, "-m", "benchmarks.threads", *(argv or sys.argv[1:])]),
        "machine": machine(None),
        "busy_loop_beside": args.busy,
        "load_average_at_end": list(os.getloadavg()),
        "sizes": rows,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_json(args.out.with_suffix(".json"), results)  # strict JSON: NaN as null
    key = next(k for k in rows[0] if k.endswith("_threads_ms_per_step"))
    lines = [
        f"# One thread against {key.split('_')[0]} ({'with' if args.busy else 'without'} a busy loop beside)",
        "",
        f"`{results['command']}`; load average at the end {results['load_average_at_end']}.",
        "",
        "| bottom row | bodies | candidate pairs | 1 thread ms/step | all ms/step | 1 thread / all "
        "| default ms/step | default / 1 thread | same |",
        "| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- |",
    ]
    for r in rows:
        lines.append(
            f"| {r['base']} | {r['bodies']} | {r['candidate_pairs']} | {r['one_thread_ms_per_step']:.4f} | "
            f"{r[key]:.4f} | {r['one_over_many']:.2f} | {r['default_ms_per_step']:.4f} | "
            f"{r['default_over_one']:.3f} | {r['bit_identical']} |"
        )
    args.out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
