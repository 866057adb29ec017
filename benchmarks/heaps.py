"""Cost and accuracy of the paper's heaps: ``python -m benchmarks.heaps [--quick] [--machine NAME]``.

1. Cost: wall and CPU time, steps and simulated time of h1, h2 and h3 at several bases (the machine is
   shared, so CPU time is the steadier figure).
2. Accuracy against cost: how far the stress curves at the base move when dt is halved, next to what
   each run cost. For h1 (a lattice relaxing to its equilibrium) this is the time-step error of the
   paper's own result; for a poured heap the whole pile is a chaotic function of dt (another dt
   pours another heap), so there the change is compared with the spread over seeds instead.

Writes ``benchmarks/results/<machine>-heaps.json`` and ``.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from dempoly.heaps import build
from dempoly.io import write_json
from dempoly.scene import suggest_dt


def _run(kind: str, **parameters) -> tuple[object, dict]:
    wall, cpu = time.perf_counter(), time.process_time()
    heap = build(kind, **parameters)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    sim = heap.sim
    row = {
        "kind": kind,
        **{k: v for k, v in parameters.items() if k != "progress"},
        "particles": int(heap.particles.sum()),
        "bodies": int(sim.model.n_bodies),
        "engine": sim.engine_name,
        "dt_s": sim.dt,
        "steps": int(sim.state.step),
        "simulated_time_s": float(sim.time),
        "wall_time_s": wall,
        "cpu_time_s": cpu,
        "cpu_ms_per_step": 1e3 * cpu / max(sim.state.step, 1),
        "relaxed": bool(heap.relaxation["reached"]),
        "angle_of_repose_deg": heap.summary()["angle_of_repose_deg"],
    }
    print(
        f"  {kind} base {parameters.get('base')} {parameters}: {row['particles']} particles, "
        f"{row['steps']} steps, {wall:.1f} s wall, {cpu:.1f} s CPU",
        flush=True,
    )
    return heap, row


def _change(a, b) -> dict:
    """Largest change of S_zz, S_xz (relative to the peak S_zz of ``a``) and φ (degrees) between profiles."""
    pa, pb = a.profile(), b.profile()
    peak = float(np.nanmax(pa.S_zz))
    return {
        "S_zz": float(np.nanmax(np.abs(pb.S_zz - pa.S_zz)) / peak),
        "S_xz": float(np.nanmax(np.abs(pb.S_xz - pa.S_xz)) / peak),
        "phi_deg": float(np.nanmax(np.abs(pb.phi_deg - pa.phi_deg))),
    }


def cost_section(quick: bool) -> list[dict]:
    rows = []
    for base in (10, 16) if quick else (10, 16, 31):
        _, row = _run("h1", base=base, mu=0.0)
        rows.append(row)
    for kind in ("h2", "h3"):
        for base in (10,) if quick else (10, 13):
            _, row = _run(kind, base=base, mu=0.6, seed=0)
            rows.append(row)
    return rows


def dt_section(quick: bool) -> dict:
    """Stress change when dt is halved, from 2·suggest_dt down, with the cost of each run."""
    out: dict = {}
    base = 16
    reference_dt = _suggested()
    for mu in (0.0,) if quick else (0.0, 0.3):
        fractions = (2.0, 1.0, 0.5) if quick else (2.0, 1.0, 0.5, 0.25)
        runs = [_run("h1", base=base, mu=mu, dt=f * reference_dt) for f in fractions]
        out[f"h1 base {base} mu={mu}"] = [
            {
                "dt_over_suggest_dt": f,
                "cpu_time_s": row["cpu_time_s"],
                "steps": row["steps"],
                "change_when_halved": _change(runs[k][0], runs[k + 1][0]) if k + 1 < len(runs) else None,
            }
            for k, (f, (_, row)) in enumerate(zip(fractions, runs, strict=True))
        ]
    # poured heaps: dt against seeds
    base = 10
    a, row_a = _run("h2", base=base, mu=0.6, seed=0)
    b, row_b = _run("h2", base=base, mu=0.6, seed=0, dt=0.5 * reference_dt)
    c, row_c = _run("h2", base=base, mu=0.6, seed=1)
    out[f"h2 base {base} mu=0.6"] = {
        "change_when_dt_halved": _change(a, b),
        "change_to_another_seed": _change(a, c),
        "cpu_time_s": {"dt": row_a["cpu_time_s"], "dt/2": row_b["cpu_time_s"], "seed 1": row_c["cpu_time_s"]},
        "particles": {"dt": row_a["particles"], "dt/2": row_b["particles"], "seed 1": row_c["particles"]},
    }
    return out


def _suggested() -> float:
    """suggest_dt of the heap's particles (the same for every heap: one 12-gon against another)."""
    from dempoly import Scene
    from dempoly.heaps import particle

    scene = Scene()
    scene.add_body(particle(), (0.0, 0.0))
    scene.add_body(particle(), (0.0, 2e-3))
    return suggest_dt(scene)


def _markdown(results: dict) -> str:
    lines = [
        f"# Heaps: cost and accuracy ({results['mode']}, {results['machine']})",
        "",
        f"Load average at the end: {results['load_average_at_end']}. Engine: the default (fastest).",
        "",
        "## Cost",
        "",
        "| heap | base | μ | particles | steps | sim. time (s) | wall (s) | CPU (s) | ms/step | relaxed |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in results["cost"]:
        lines.append(
            f"| {r['kind']} | {r['base']} | {r['mu']} | {r['particles']} | {r['steps']} | "
            f"{r['simulated_time_s']:.3f} | {r['wall_time_s']:.1f} | {r['cpu_time_s']:.1f} | "
            f"{r['cpu_ms_per_step']:.2f} | {r['relaxed']} |"
        )
    lines += [
        "",
        "## Stress change when dt is halved (relative to the peak S_zz; φ in degrees)",
        "",
    ]
    for name, value in results["dt"].items():
        lines += [f"### {name}", "", "```json", json.dumps(value, indent=1), "```", ""]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.heaps", description=__doc__)
    parser.add_argument("--quick", action="store_true", help="fewer bases and time steps")
    parser.add_argument("--machine", default="vm", help="name of the results files (default: vm)")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    args = parser.parse_args(argv)
    from benchmarks.timing import machine

    results = {
        "mode": "quick" if args.quick else "full",
        "machine": args.machine,
        "about": machine(args.machine),
    }
    start = time.perf_counter()
    print("cost of each heap", flush=True)
    results["cost"] = cost_section(args.quick)
    print("stress against dt", flush=True)
    results["dt"] = dt_section(args.quick)
    results["load_average_at_end"] = [round(x, 2) for x in os.getloadavg()]
    results["total_wall_time_s"] = time.perf_counter() - start
    args.out.mkdir(parents=True, exist_ok=True)
    stem = args.out / f"{args.machine}-heaps"
    write_json(stem.with_suffix(".json"), results)  # strict JSON: NaN as null
    stem.with_suffix(".md").write_text(_markdown(results))
    print(f"wrote {stem.with_suffix('.json')} and {stem.with_suffix('.md')}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
