"""The poured heaps' slope against the impact speed: ``python -m benchmarks.heap_pour --out STEM``.

The paper (§3, §5) finds h2 and h3 flatter than h1's 30° "due to the particles which impact onto the
top", with "strong reordering due to the rather large impact velocity"; it does not say how fast. With
dempoly's default pour (`HeapParams.drop_speed` 0.2 m/s at a source `clearance` = 8 spacings above the
heap's top) the poured heaps come out steeper than h1 (issue 9). This study pours h2 and h3 at several
clearances, i.e. several impact speeds, and reports the angle of repose (atan(2H/W), `Heap.summary`)
and the flank fit of each, mean and standard deviation over seeds.

The impact speed is estimated as free fall from the source to the top particle's upper face,
v = sqrt(v0² + 2·g·(clearance − 1)·d), d the lattice spacing (the source is ``clearance`` spacings
above the top particle's centre; a falling particle touches it about one spacing lower).

Each build is cached in ``OUT-runs/`` (not committed), so an interrupted study resumes. Writes
``OUT.json`` (every run) and ``OUT.md``. Run: ``DEMPOLY_THREADS=1 python -m benchmarks.heap_pour
--out benchmarks/results/heap-pour-base50-xeon-2core --base 50 --seeds 4 --heaps h2`` (the clearances
8, 40 and 100 spacings: 0.42, 0.88 and 1.38 m/s at impact).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shlex
import sys
import time
from pathlib import Path

import numpy as np

from dempoly import io


def impact_speed(drop_speed: float, clearance: float) -> float:
    """Free-fall estimate (m/s) of the speed at which a poured particle meets the heap's top."""
    from dempoly.heaps import GRAVITY, SPACING

    return math.sqrt(drop_speed**2 + 2.0 * GRAVITY * max(clearance - 1.0, 0.0) * SPACING)


def run_one(job: dict) -> dict:
    """Build one poured heap (``job``: kind, base, stream, clearance, drop_speed) and return its record."""
    from dempoly import heaps
    from dempoly.errors import DempolyError

    params = heaps.HeapParams(
        kind=job["kind"],
        base=job["base"],
        seed=0,
        stream=job["stream"],
        clearance=job["clearance"],
        drop_speed=job["drop_speed"],
    )
    record = {**job, "impact_speed_m_s": impact_speed(job["drop_speed"], job["clearance"]), "failed": None}
    wall, cpu = time.perf_counter(), time.process_time()
    try:
        heap = heaps.build(params, progress=False)
    except DempolyError as error:  # a result of the study (this pour cannot build this heap), kept as data
        record["failed"] = f"{type(error).__name__}: {error}"
        return {**record, "wall_time_s": time.perf_counter() - wall, "cpu_time_s": time.process_time() - cpu}
    summary = heap.summary()
    return {
        **record,
        "wall_time_s": time.perf_counter() - wall,
        "cpu_time_s": time.process_time() - cpu,
        "steps": int(summary["steps"]),
        "n_particles": int(summary["n_particles"]),
        "dropped": int(summary["construction"]["dropped"]),
        "angle_of_repose_deg": float(summary["angle_of_repose_deg"]),
        "flank_angle_deg": float(summary["shape"]["angle_deg"]),
        "fill_ratio": float(summary["shape"]["fill_ratio"]),
        "triangle_rms_misfit": float(summary["shape"]["triangle_rms_misfit"]),
        "relaxation_reached": bool(summary["relaxation_criterion_reached"]),
    }


def _name(job: dict) -> str:
    where = f"clear{job['clearance']:g}-v{job['drop_speed']:g}"
    return f"{job['kind']}-base{job['base']}-stream{job['stream']}-{where}"


def run_all(jobs: list[dict], cache: Path, log=print) -> list[dict]:
    """Run ``jobs`` one after the other in this process, reusing cached records."""
    cache.mkdir(parents=True, exist_ok=True)
    records = []
    for job in jobs:
        path = cache / f"{_name(job)}.json"
        if path.exists():
            records.append(json.loads(path.read_text()))
            continue
        record = run_one(job)
        io.write_json(path, record)  # atomically: an interrupted study resumes from whole records
        records.append(record)
        what = record["failed"] or (
            f"{record['n_particles']} particles, slope {record['angle_of_repose_deg']:.1f}°, "
            f"flanks {record['flank_angle_deg']:.1f}°"
        )
        log(f"  {_name(job)}: {what}, {record['wall_time_s']:.0f} s", flush=True)
    return records


def table(records: list[dict]) -> list[dict]:
    """Per kind and clearance: the seeds' mean and standard deviation (ddof = 1) of the slopes."""
    rows = []

    def setting(r: dict) -> tuple:
        return r["kind"], r["clearance"], r["drop_speed"]

    for kind, clearance, drop_speed in sorted({setting(r) for r in records}):
        group = [r for r in records if setting(r) == (kind, clearance, drop_speed)]
        done = [r for r in group if not r["failed"]]
        row = {
            "kind": kind,
            "clearance": clearance,
            "drop_speed_m_s": drop_speed,
            "impact_speed_m_s": group[0]["impact_speed_m_s"],
            "seeds": len(group),
            "failed": len(group) - len(done),
        }
        for key in ("angle_of_repose_deg", "flank_angle_deg", "fill_ratio", "n_particles"):
            values = np.array([r[key] for r in done], dtype=float)
            row[key] = {
                "mean": float(values.mean()) if len(values) else None,
                "std": float(values.std(ddof=1)) if len(values) > 1 else None,
            }
        row["wall_time_s_mean"] = float(np.mean([r["wall_time_s"] for r in group]))
        rows.append(row)
    return rows


def _pm(stat: dict, digits: int = 1) -> str:
    if stat["mean"] is None:
        return "—"
    spread = "" if stat["std"] is None else f" ± {stat['std']:.{digits}f}"
    return f"{stat['mean']:.{digits}f}{spread}"


def markdown(results: dict) -> str:
    """The study as a page: one row per kind and clearance."""
    lines = [
        f"# Poured heaps at base {results['base']}: slope against impact speed",
        "",
        f"`{results['command']}` on {results['machine']}; base {results['base']}, μ = 0.6, dt = t_c/20, "
        f"{results['seeds']} seeds (streams of SeedSequence(0)); mean ± standard deviation over the seeds. "
        "h1's slope is 30° by construction. Impact speed: free fall from the source to the top "
        "(`benchmarks.heap_pour.impact_speed`).",
        "",
        "| heap | clearance (d) | drop speed (m/s) | impact speed (m/s) | atan(2H/W) (°) | flank fit (°) "
        "| fill ratio | particles | failed | wall per heap (s) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in results["table"]:
        lines.append(
            f"| {row['kind']} | {row['clearance']:g} | {row['drop_speed_m_s']:g} | "
            f"{row['impact_speed_m_s']:.2f} | {_pm(row['angle_of_repose_deg'])} | "
            f"{_pm(row['flank_angle_deg'])} | {_pm(row['fill_ratio'], 2)} | {_pm(row['n_particles'], 0)} | "
            f"{row['failed']} | {row['wall_time_s_mean']:.0f} |"
        )
    failed = [r for r in results["runs"] if r["failed"]]
    if failed:
        lines += ["", "Failed builds (left out of the means):", ""]
        lines += [f"- {_name(r)}: {r['failed']}" for r in failed]
    lines += ["", f"Sum of the builds' wall times: {results['sum_of_wall_times_s']:.0f} s.", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.heap_pour", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--out", type=Path, required=True, help="stem OUT of OUT.json and OUT.md")
    parser.add_argument("--base", type=int, default=30)
    parser.add_argument("--seeds", type=int, default=4, help="streams 0 … N−1 of SeedSequence(0)")
    parser.add_argument("--clearances", type=float, nargs="+", default=[8.0, 40.0, 100.0])
    parser.add_argument("--drop-speed", type=float, default=0.2, help="m/s at the source")
    parser.add_argument("--heaps", nargs="+", default=["h2", "h3"], choices=["h2", "h3"])
    parser.add_argument("--machine", default="the 2-core Xeon VM (benchmarks/results/xeon-2core.md)")
    args = parser.parse_args(argv)
    jobs = [
        {"kind": k, "base": args.base, "stream": s, "clearance": c, "drop_speed": args.drop_speed}
        for c in args.clearances
        for k in args.heaps
        for s in range(args.seeds)
    ]
    cache = args.out.parent / f"{args.out.name}-runs"
    print(f"{len(jobs)} poured heaps, one at a time; cache {cache}", flush=True)
    records = run_all(jobs, cache)
    results = {
        "command": "python -m benchmarks.heap_pour " + shlex.join(sys.argv[1:] if argv is None else argv),
        "machine": args.machine,
        "base": args.base,
        "seeds": args.seeds,
        "threads": os.environ.get("DEMPOLY_THREADS"),
        "table": table(records),
        "runs": records,
        "sum_of_wall_times_s": float(sum(r["wall_time_s"] for r in records)),
        "load_average_at_end": [round(x, 2) for x in os.getloadavg()],
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    io.write_json(args.out.with_suffix(".json"), results)  # strict JSON: NaN as null
    args.out.with_suffix(".md").write_text(markdown(results))
    print(f"wrote {args.out.with_suffix('.json')} and .md", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
