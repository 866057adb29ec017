"""A heap's pour and relaxation against a plain `Simulation.run` of the same bodies, cost per step.

``python benchmarks/heap_cost.py --tree before=/work/main --tree after=. --out OUT`` builds the same
heap (``--kind``, ``--base``, ``--seed``; compiled engine, one thread) ``--repeats`` times with each
source tree (the trees in turn, repeat by repeat, each build in a fresh process with the tree on
``PYTHONPATH``; the heaps are bit-identical, so every tree steps through the same states). An
observer every ``--segment`` steps saves the state and reads the clocks, which cuts the build into
segments of that many steps; the save is outside the segments. For some segments of the pour and of the
relaxation, the saved states at the segment's start and end are loaded and run plainly (`Simulation.run`,
no drops, no looks at the heap or source, no measures) for as many steps; the reference cost of a
segment is the mean of the two (a pour adds bodies during a segment: the start state has fewer than the
segment ends with, the end state more than it starts with). The ratio of a phase is the sum of its
segments' costs over the sum of their references, per repeat; the table gives the median over repeats.
Costs are CPU seconds (`time.process_time`; one thread, so CPU time is the work, and the load of a shared
machine inflates it less than wall time); wall time is recorded too.

Writes ``OUT.json`` (every figure) and ``OUT.md``. The worker (``--worker``) imports only dempoly's
public API that both trees have (`Simulation`, `dempoly.heaps.build`), so that any tree can run it.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def _worker(args: argparse.Namespace) -> dict:
    """Build the heap with the clock observer, then the plain runs; the figures as a dict."""
    from dempoly import Simulation
    from dempoly.engines import compiled
    from dempoly.engines.compiled import CompiledEngine
    from dempoly.heaps import HeapParams, build

    folder = Path(args.states)
    ticks: list[dict] = []
    calls = [0]  # compiled runs of steps: each is a return to Python
    run_steps = CompiledEngine.run_steps

    def counted(self, steps, run):
        calls[0] += 1
        return run_steps(self, steps, run)

    CompiledEngine.run_steps = counted
    # the CPU time inside the compiled runs of steps (`_run`), read at the same moments as the segments'
    kernel = [0.0]
    plain_run = compiled._run

    def timed(steps, x):
        start = time.process_time()
        done = plain_run(steps, x)
        kernel[0] += time.process_time() - start
        return done

    compiled._run = timed

    def tick(sim) -> None:
        cpu_in, wall_in = time.process_time(), time.perf_counter()
        step = sim.state.step
        sim.save(folder / f"{step:09d}.npz")
        record = {"step": step, "bodies": int(sim.model.n_bodies), "calls": calls[0], "kernel": kernel[0]}
        ticks.append({**record, "cpu_in": cpu_in, "wall_in": wall_in, "cpu_out": time.process_time(),
                      "wall_out": time.perf_counter()})  # fmt: skip

    params = HeapParams(
        kind=args.kind, base=args.base, seed=args.seed, protocol=args.protocol, engine="compiled"
    )
    cpu, wall = time.process_time(), time.perf_counter()
    heap = build(params, observers=[(tick, args.segment)], threads=1)
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    pour_end = int(heap.construction["drop_steps"])
    segments = [
        {"start": a["step"], "end": b["step"], "bodies": [a["bodies"], b["bodies"]],
         "cpu_s": b["cpu_in"] - a["cpu_out"], "wall_s": b["wall_in"] - a["wall_out"],
         "compiled_runs": b["calls"] - a["calls"], "kernel_cpu_s": b["kernel"] - a["kernel"],
         "phase": "pour" if b["step"] <= pour_end else ("relax" if a["step"] >= pour_end else "both")}
        for a, b in zip(ticks, ticks[1:], strict=False)
    ]  # fmt: skip

    def chosen(phase: str, most: int) -> list[dict]:
        these = [s for s in segments if s["phase"] == phase]
        picks = np.unique(np.linspace(0, len(these) - 1, min(most, len(these))).round().astype(int))
        return [these[k] for k in picks] if these else []

    def plain(step: int) -> tuple[float, float]:
        sim = Simulation.load(folder / f"{step:09d}.npz", engine="compiled")
        sim.run(steps=50, progress=False)  # the neighbour list and the energy reference, untimed
        before = kernel[0]
        cpu, wall = time.process_time(), time.perf_counter()
        sim.run(steps=args.segment, progress=False)
        cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
        plain_kernel.append((cpu, kernel[0] - before))
        return cpu, wall

    plain_kernel: list[tuple[float, float]] = []

    CompiledEngine.run_steps = run_steps
    for s in chosen("pour", args.pour_segments) + chosen("relax", args.relax_segments):
        plain_kernel.clear()
        for end in ("start", "end"):
            runs = [plain(s[end]) for _ in range(args.plain_repeats)]
            s[f"plain_{end}_cpu_s"], s[f"plain_{end}_wall_s"] = [c for c, _ in runs], [w for _, w in runs]
        # CPU time per CPU time in the kernel, of the plain runs (both read at the same moments)
        s["plain_per_kernel"] = sum(c for c, _ in plain_kernel) / sum(k for _, k in plain_kernel)
        for clock in ("cpu", "wall"):
            s[f"plain_{clock}_s"] = 0.5 * sum(np.median(s[f"plain_{e}_{clock}_s"]) for e in ("start", "end"))
    ratios = {}
    for phase in ("pour", "relax"):
        measured = [s for s in segments if s["phase"] == phase and "plain_cpu_s" in s]
        if measured:
            own = sum(s["cpu_s"] for s in measured) / sum(s["kernel_cpu_s"] for s in measured)
            ratios[phase] = {
                "cpu": sum(s["cpu_s"] for s in measured) / sum(s["plain_cpu_s"] for s in measured),
                # the same ratio from each run's time over its own kernel time: what the load inflates
                # alike in a run and in its kernel cancels
                "per_kernel": own / float(np.mean([s["plain_per_kernel"] for s in measured])),
                "wall": sum(s["wall_s"] for s in measured) / sum(s["plain_wall_s"] for s in measured),
                "segments": len(measured),
            }
    return {
        "steps": int(heap.sim.state.step),
        "pour_steps": pour_end,
        "dropped": int(heap.construction["dropped"]),
        "bodies": int(heap.sim.model.n_bodies),
        "build_cpu_s": cpu,
        "build_wall_s": wall,
        "state_sha": __import__("hashlib").sha256(heap.sim.state.q.tobytes()).hexdigest(),
        "segments": segments,
        "ratios": ratios,
        "load_average": [round(x, 2) for x in os.getloadavg()],
    }


_FORWARDED = (
    "kind",
    "base",
    "seed",
    "protocol",
    "segment",
    "pour_segments",
    "relax_segments",
    "plain_repeats",
)


def _uptime() -> str:
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return " ".join(f"{x:.2f}" for x in os.getloadavg())


def _fastest(runs: list[dict], phase: str, clock: str = "cpu") -> float:
    """The phase's ratio from the fastest of the builds' times of each segment and the fastest of the
    plain runs of each state (the builds step through the same states: the least contended time of each)."""
    num = den = 0.0
    for s in [s for s in runs[0]["segments"] if s["phase"] == phase and "plain_cpu_s" in s]:
        same = [next(x for x in r["segments"] if x["start"] == s["start"]) for r in runs]
        num += min(x[f"{clock}_s"] for x in same)
        den += 0.5 * sum(min(v for x in same for v in x[f"plain_{e}_{clock}_s"]) for e in ("start", "end"))
    return num / den if den else float("nan")


def _returns(runs: list[dict], phase: str) -> float:
    """Compiled runs of steps (returns to Python) per 1000 steps of the phase, in the first build."""
    these = [s for s in runs[0]["segments"] if s["phase"] == phase]
    steps = sum(s["end"] - s["start"] for s in these)
    return 1000.0 * sum(s["compiled_runs"] for s in these) / steps if steps else float("nan")


def _markdown(results: dict) -> str:
    a = results["args"]
    lines = [
        f"# Cost per step of a heap's pour and relaxation against a plain run ({a['kind']} base {a['base']})",
        "",
        f"`{results['command']}`",
        "",
        f"Load: `{results['uptime_start']}` at the start, `{results['uptime_end']}` at the end. "
        f"{a['kind']} base {a['base']}, seed {a['seed']}, protocol {a['protocol']}, compiled engine, one "
        f"thread; segments of {a['segment']} steps; {a['repeats']} builds per tree, the trees in turn. "
        "Ratio: CPU seconds of the phase's segments over those of plain `sim.run`s of the same steps from "
        "the segments' start and end states (mean of the two; see `benchmarks/heap_cost.py`). Median "
        'over the builds, (min–max) beside it; "fastest": from the least time of each segment over the '
        "builds and of each plain run over its repeats (the builds step through the same states); "
        '"per kernel time": each run\'s CPU time over the CPU time of its compiled runs of steps (`_run`, '
        "read at the same moments), the pour's or relaxation's over the plain runs': what the other "
        "processes of a shared machine inflate alike in a run and in its kernel cancels.",
        "",
        "| tree | pour / plain, per kernel time (CPU) | relax / plain, per kernel time (CPU) "
        "| pour / plain (CPU) | relax / plain (CPU) | pour / plain, fastest (CPU) "
        "| relax / plain, fastest (CPU) | pour / plain (wall) | relax / plain (wall) "
        "| compiled runs per 1000 steps, pour / relax | build CPU s | steps | dropped |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]

    def cell(values: list[float]) -> str:
        if not values:
            return "—"
        return f"{np.median(values):.3f} ({min(values):.3f}–{max(values):.3f})"

    for name, runs in results["trees"].items():
        got = {
            (phase, clock): [r["ratios"][phase][clock] for r in runs if phase in r["ratios"]]
            for phase in ("pour", "relax")
            for clock in ("per_kernel", "cpu", "wall")
        }
        first = runs[0]
        lines.append(
            f"| {name} | {cell(got['pour', 'per_kernel'])} | {cell(got['relax', 'per_kernel'])} | "
            f"{cell(got['pour', 'cpu'])} | {cell(got['relax', 'cpu'])} | "
            f"{_fastest(runs, 'pour'):.3f} | {_fastest(runs, 'relax'):.3f} | "
            f"{cell(got['pour', 'wall'])} | {cell(got['relax', 'wall'])} | "
            f"{_returns(runs, 'pour'):.1f} / {_returns(runs, 'relax'):.1f} | "
            f"{np.median([r['build_cpu_s'] for r in runs]):.1f} | {first['steps']} | {first['dropped']} |"
        )
    same = len({r["state_sha"] for runs in results["trees"].values() for r in runs}) == 1
    lines += [
        "",
        f"Final states of every build identical (SHA-256 of q): {same}.",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python benchmarks/heap_cost.py", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--tree", action="append", default=[], help="NAME=PATH of a source tree (repeatable)")
    parser.add_argument("--out", type=Path, help="stem OUT of OUT.json and OUT.md")
    parser.add_argument("--kind", default="h2", choices=["h2", "h3"])
    parser.add_argument("--base", type=int, default=16)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--protocol", default="point", choices=["point", "rain"])
    parser.add_argument("--segment", type=int, default=1000, help="steps per segment")
    parser.add_argument("--repeats", type=int, default=3, help="builds per tree")
    parser.add_argument("--pour-segments", type=int, default=6)
    parser.add_argument("--relax-segments", type=int, default=3)
    parser.add_argument("--plain-repeats", type=int, default=3)
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--states", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        print(json.dumps(_worker(args)))
        return 0
    if not args.tree or args.out is None:
        parser.error("give --tree NAME=PATH (one or more) and --out OUT")
    trees = dict(t.split("=", 1) for t in args.tree)
    command = "python benchmarks/heap_cost.py " + shlex.join(sys.argv[1:] if argv is None else argv)
    results = {
        "command": command,
        "args": {k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()},
        "uptime_start": _uptime(),
        "trees": {n: [] for n in trees},
    }
    forwarded = [f"--{k.replace('_', '-')}={getattr(args, k)}" for k in _FORWARDED]
    for repeat in range(args.repeats):
        order = list(trees.items()) if repeat % 2 == 0 else list(trees.items())[::-1]
        for name, path in order:
            env = {**os.environ, "PYTHONPATH": str(Path(path).resolve()), "DEMPOLY_THREADS": "1"}
            with tempfile.TemporaryDirectory() as states:
                worker = [sys.executable, str(Path(__file__).resolve()), "--worker", "--states", states]
                done = subprocess.run(
                    worker + forwarded, env=env, capture_output=True, text=True, check=False
                )
            if done.returncode != 0:
                raise SystemExit(f"the {name} worker failed:\n{done.stderr}")
            record = json.loads(done.stdout.strip().splitlines()[-1])
            results["trees"][name].append(record)
            r = {
                phase: record["ratios"].get(phase, {}).get("cpu", float("nan")) for phase in ("pour", "relax")
            }
            print(
                f"  repeat {repeat} {name}: pour/plain {r['pour']:.3f}, relax/plain {r['relax']:.3f} (CPU), "
                f"build {record['build_cpu_s']:.1f} s CPU, load {record['load_average']}",
                flush=True,
            )
    results["uptime_end"] = _uptime()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.with_suffix(".json").write_text(json.dumps(results, indent=1, default=str))
    args.out.with_suffix(".md").write_text(_markdown(results))
    print(f"wrote {args.out.with_suffix('.json')} and .md", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
