"""Tutorial 2 — a packing settles under gravity: observers, energy, and the force network.

Run it with ``python tutorials/02_settling_packing.py``; it writes ``tutorial-out/02_energy.png`` and
``tutorial-out/02_packing.png``.

What you will see:

1. how a scene is built (walls, bodies) and a time step chosen from the stiffest contact (`suggest_dt`);
2. an observer that records the kinetic energy every 100 steps while `Simulation.run` advances;
3. the energy bookkeeping: gravity's work goes into motion and is dissipated by the normal damping
   γ_n and by Coulomb sliding, until the packing is at rest;
4. the force network of the settled packing: the contact forces concentrate on chains.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from dempoly import ContactParams, Scene, Simulation, regular_polygon, suggest_dt  # noqa: E402
from dempoly.plot import save_packing  # noqa: E402


def build_scene(n: int, mu: float, seed: int) -> Scene:
    """``n`` 1 mm 12-gons above a floor between two side walls, on a jittered grid."""
    rng = np.random.default_rng(seed)
    scene = Scene(gravity=(0.0, -9.81), params=ContactParams(Y=1e7, gamma_n=0.1, mu=mu))
    half = 3.5e-3
    scene.add_wall([(-half - 1e-3, -1e-3), (half + 1e-3, -1e-3), (half + 1e-3, 0.0), (-half - 1e-3, 0.0)])
    scene.add_wall([(-half - 1e-3, 0.0), (-half, 0.0), (-half, 30e-3), (-half - 1e-3, 30e-3)])
    scene.add_wall([(half, 0.0), (half + 1e-3, 0.0), (half + 1e-3, 30e-3), (half, 30e-3)])
    for k in range(n):
        row, col = divmod(k, 6)
        x = (col - 2.5) * 1.1e-3 + rng.uniform(-0.04e-3, 0.04e-3)  # gaps of >= 0.02 mm: no overlap
        scene.add_body(regular_polygon(12, 0.5e-3, rng.uniform(0, np.pi)), (x, 0.6e-3 + 1.2e-3 * row))
    return scene


def main(out: Path = Path("tutorial-out"), n: int = 30, t_end: float = 0.15, mu: float = 0.5) -> dict:
    out.mkdir(exist_ok=True)
    scene = build_scene(n, mu, seed=3)
    dt = suggest_dt(scene)  # 1/50 of the stiffest flat contact's duration
    sim = Simulation(scene, dt)
    print(f"{n} bodies, dt = {dt:.3g} s, engine {sim.engine_name}")

    times, kinetic, potential = [], [], []

    def record(s: Simulation) -> None:
        times.append(s.time)
        kinetic.append(s.kinetic_energy())
        potential.append(s.potential_energy())

    record(sim)
    sim.run(until=t_end, observers=[(record, 100)])
    print(f"{sim.state.step} steps in {sim.wall_time:.1f} s; kinetic energy now {kinetic[-1]:.2e} J")

    potential = np.array(potential)
    fig, ax = plt.subplots(figsize=(6, 4), dpi=120)
    ax.semilogy(times, np.maximum(kinetic, 1e-16), label="kinetic")
    ax.semilogy(times, potential - potential.min() + 1e-16, label="potential − its final value")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("energy (J)")
    ax.legend()
    ax.set_title("Settling: gravity's work is dissipated by damping and friction")
    fig.savefig(out / "02_energy.png", bbox_inches="tight")
    plt.close(fig)
    save_packing(sim, out / "02_packing.png", title=f"force network at t = {sim.time:.3f} s")
    print(f"figures: {(out / '02_energy.png').resolve()}, {(out / '02_packing.png').resolve()}")
    c = sim.contacts()
    return {
        "mechanical_start": kinetic[0] + potential[0],
        "mechanical_end": kinetic[-1] + potential[-1],
        "kinetic_peak": float(np.max(kinetic)),
        "kinetic_end": kinetic[-1],
        "weight": float(np.sum(sim.model.mass) * 9.81),
        "floor_force": float(-np.sum(c["force"][c["j"] == -1, 1])),
    }


if __name__ == "__main__":
    main()
