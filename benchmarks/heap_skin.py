"""What the heaps' Verlet skin saves: ``python -m benchmarks.heap_skin --out STEM``.

`HeapParams.skin`'s default (`dempoly.heaps.params.HEAP_SKIN`, one circumradius) against
`NeighbourList`'s default (10 % of it):
h2 and h3 poured at ``--base`` (stream 0 of SeedSequence(0)), built ``--repeats`` times with each skin,
the two skins taking turns so that a change in the machine's load falls on both. Reports the median
wall and CPU time of each, their ratio, the neighbour-list rebuilds and whether the final states are
bit-identical (they must be: the contacts do not depend on the skin). Writes ``OUT.json`` and
``OUT.md``. Run: ``DEMPOLY_THREADS=1 python -m benchmarks.heap_skin --out
benchmarks/results/heap-skin-xeon-2core``.
"""

from __future__ import annotations

import argparse
import os
import shlex
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from dempoly.io import write_json


def build_once(kind: str, base: int, skin: float | None) -> dict:
    """Build one heap with the heaps' skin set to ``skin`` (None: NeighbourList's default)."""
    from dempoly import heaps

    wall, cpu = time.perf_counter(), time.process_time()
    heap = heaps.build(heaps.HeapParams(kind=kind, base=base, stream=0, skin=skin), progress=False, threads=1)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    return {
        "wall_time_s": wall,
        "cpu_time_s": cpu,
        "steps": int(heap.sim.state.step),
        "skin_m": heap.sim.neighbour_list.skin,
        "rebuilds_of_the_last_list": int(heap.sim.neighbour_list.builds),
        "state": np.concatenate([heap.sim.state.q.ravel(), heap.sim.state.qdot.ravel()]),
    }


def compare(kind: str, base: int, repeats: int, log=lambda line: print(line, flush=True)) -> dict:
    """Both skins ``repeats`` times each, by turns; medians, ratios and bit-identity."""
    from dempoly.heaps.params import HEAP_SKIN

    runs: dict[str, list[dict]] = {"default": [], "heap": []}
    for r in range(repeats):
        for name, skin in (("default", None), ("heap", HEAP_SKIN)):
            run = build_once(kind, base, skin)
            runs[name].append(run)
            times = f"{run['wall_time_s']:.1f} s wall, {run['cpu_time_s']:.1f} s CPU"
            log(
                f"  {kind} base {base}, {name} skin, run {r + 1}: {times}, "
                f"{run['rebuilds_of_the_last_list']} rebuilds"
            )
    states = [run.pop("state") for group in runs.values() for run in group]
    row = {"kind": kind, "base": base, "repeats": repeats, "steps": runs["heap"][0]["steps"]}
    for name, group in runs.items():
        row[name] = {
            "skin_m": group[0]["skin_m"],
            "median_wall_time_s": statistics.median(g["wall_time_s"] for g in group),
            "median_cpu_time_s": statistics.median(g["cpu_time_s"] for g in group),
            "rebuilds": group[0]["rebuilds_of_the_last_list"],
            "runs": group,
        }
    for what in ("wall", "cpu"):
        key = f"median_{what}_time_s"
        row[f"{what}_ratio_heap_over_default"] = row["heap"][key] / row["default"][key]
    row["bit_identical"] = all(np.array_equal(states[0], s) for s in states[1:])
    return row


def markdown(results: dict) -> str:
    lines = [
        "# The heaps' Verlet skin: what it saves",
        "",
        f"`{results['command']}` on {results['machine']} (load average at the end "
        f"{results['load_average_at_end']}). Medians of {results['repeats']} builds with each skin, taken "
        "by turns; one numba thread.",
        "",
        "| heap | base | steps | skin (mm): default → heaps' | rebuilds | median wall (s) | median CPU (s) "
        "| CPU ratio | bit-identical |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for row in results["rows"]:
        d, h = row["default"], row["heap"]
        lines.append(
            f"| {row['kind']} | {row['base']} | {row['steps']} | {1e3 * d['skin_m']:.3g} → "
            f"{1e3 * h['skin_m']:.3g} | {d['rebuilds']} → {h['rebuilds']} | "
            f"{d['median_wall_time_s']:.1f} → {h['median_wall_time_s']:.1f} | "
            f"{d['median_cpu_time_s']:.1f} → {h['median_cpu_time_s']:.1f} | "
            f"{row['cpu_ratio_heap_over_default']:.3f} | {'yes' if row['bit_identical'] else '**no**'} |"
        )
    lines += ["", "Rebuilds: of the neighbour list of the last phase (each drop starts a new one).", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.heap_skin", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--out", type=Path, required=True, help="stem OUT of OUT.json and OUT.md")
    parser.add_argument("--base", type=int, default=30)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--heaps", nargs="+", default=["h2", "h3"], choices=["h2", "h3"])
    parser.add_argument("--machine", default="the 2-core Xeon VM (benchmarks/results/xeon-2core.md)")
    args = parser.parse_args(argv)
    rows = [compare(kind, args.base, args.repeats) for kind in args.heaps]
    results = {
        "command": "python -m benchmarks.heap_skin " + shlex.join(sys.argv[1:] if argv is None else argv),
        "machine": args.machine,
        "threads": os.environ.get("DEMPOLY_THREADS"),
        "repeats": args.repeats,
        "rows": rows,
        "load_average_at_end": [round(x, 2) for x in os.getloadavg()],
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_json(args.out.with_suffix(".json"), results)  # strict JSON: NaN as null
    args.out.with_suffix(".md").write_text(markdown(results))
    print(markdown(results), flush=True)
    return 0 if all(row["bit_identical"] for row in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
