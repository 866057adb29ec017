"""The ``dempoly`` command."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from dempoly._version import __version__

__all__ = ["main", "demo_scene"]


def demo_scene(n: int = 50, mu: float = 0.5, seed: int = 0):
    """~n 12-gons of 1 mm diameter in a box 8 mm wide, on a loose jittered grid above the floor."""
    from dempoly import ContactParams, Scene, regular_polygon

    rng = np.random.default_rng(seed)
    scene = Scene(params=ContactParams(mu=mu))
    width = 8e-3
    scene.add_wall(
        [(-width / 2 - 1e-3, -1e-3), (width / 2 + 1e-3, -1e-3), (width / 2 + 1e-3, 0), (-width / 2 - 1e-3, 0)]
    )
    scene.add_wall([(-width / 2 - 1e-3, 0), (-width / 2, 0), (-width / 2, 20e-3), (-width / 2 - 1e-3, 20e-3)])
    scene.add_wall([(width / 2, 0), (width / 2 + 1e-3, 0), (width / 2 + 1e-3, 20e-3), (width / 2, 20e-3)])
    per_row = 7
    for k in range(n):
        row, col = divmod(k, per_row)
        x = (col - (per_row - 1) / 2) * 1.1e-3 + rng.uniform(-0.03e-3, 0.03e-3)
        y = 0.6e-3 + row * 1.1e-3 + rng.uniform(0, 0.03e-3)
        scene.add_body(regular_polygon(12, 0.5e-3, rng.uniform(0, np.pi / 6)), (x, y))
    return scene


def _demo(args: argparse.Namespace) -> int:
    from dempoly import Simulation, suggest_dt
    from dempoly.plot import save_packing

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    scene = demo_scene(args.n, args.mu, args.seed)
    dt = suggest_dt(scene)
    sim = Simulation(scene, dt, engine=args.engine)
    n = len(scene)
    threshold = 1e-9  # J per particle: far below the ~4e-5 J of a 1 mm drop, so the packing is at rest
    start = time.perf_counter()
    print(f"dempoly {__version__} demo: {n} 12-gons (1 mm, mu = {args.mu}) dropped into a box")
    while sim.time < args.max_time:
        sim.run(steps=2000, progress=False)
        ke = sim.kinetic_energy() / n
        if ke < threshold:
            break
    wall = time.perf_counter() - start
    reached = ke < threshold
    c = sim.contacts()
    png = save_packing(
        sim, out / "demo.png", title=f"{n} 12-gons, mu = {args.mu}: force network at t = {sim.time:.3f} s"
    )
    summary = {
        "n_particles": n,
        "steps": sim.state.step,
        "dt_s": dt,
        "simulated_time_s": sim.time,
        "wall_time_s": wall,
        "kinetic_energy_per_particle_J": ke,
        "settled": bool(reached),
        "criterion": f"kinetic energy per particle < {threshold} J (cap {args.max_time} s)",
        "contacts": int(c["i"].size),
        "engine": args.engine,
    }
    (out / "demo.json").write_text(json.dumps(summary, indent=2))
    print(
        f"ran {sim.state.step} steps of dt = {dt:.3g} s ({sim.time:.3f} s simulated) in {wall:.1f} s; "
        f"{'settled' if reached else 'NOT settled'}: kinetic energy {ke:.2e} J per particle; "
        f"{c['i'].size} contacts; engine {args.engine}"
    )
    print(f"picture: {png.resolve()}")
    print(f"summary: {(out / 'demo.json').resolve()}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``dempoly`` console script."""
    parser = argparse.ArgumentParser(prog="dempoly", description="2D polygonal DEM after Matuttis & Luding")
    parser.add_argument("--version", action="version", version=f"dempoly {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="drop ~50 12-gons into a box, let them settle, draw the force network")
    demo.add_argument("--out", default="dempoly-out", help="output folder (default: dempoly-out)")
    demo.add_argument("--engine", default="numpy")
    demo.add_argument("--n", type=int, default=50, help="number of particles")
    demo.add_argument("--mu", type=float, default=0.5, help="friction coefficient")
    demo.add_argument("--seed", type=int, default=0)
    demo.add_argument("--max-time", type=float, default=0.3, help="cap on simulated time in s")
    demo.set_defaults(func=_demo)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
