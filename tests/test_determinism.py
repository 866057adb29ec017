"""Determinism in the style of Box2D's: the final state of a fixed 20 000-step scene with friction,
hashed, must equal the hash committed here — on every run, process, thread count and save/load split.

The hash is of the raw float64 bytes: any change of arithmetic (an operation reordered, a fused
multiply-add, another libm) changes it. If a deliberate change of the physics or the integrator
changes it, re-derive the value with `final_state_hash()` and say why in the commit.
"""

import hashlib

import numpy as np
import pytest

from dempoly import ContactParams, Scene, Simulation, regular_polygon
from dempoly.engines import UNAVAILABLE

STEPS = 20_000
# sha256 of the final state (q, qdot, Gear history, springs) of `_scene` after STEPS steps (compiled engine)
EXPECTED = "e1a2a647ceef74fe9737d853dd38ff02cc4ccfa390430dd637174d8555ad8d76"


def _scene() -> Scene:
    """Nine 12-gons (1 mm) thrown into a box with friction μ = 0.5: contacts open, slide and close."""
    rng = np.random.default_rng(2026)
    scene = Scene(params=ContactParams(mu=0.5, gamma_n=0.1))
    scene.add_wall([(-3e-3, -1e-3), (3e-3, -1e-3), (3e-3, 0.0), (-3e-3, 0.0)])
    scene.add_wall([(-4e-3, 0.0), (-3e-3, 0.0), (-3e-3, 8e-3), (-4e-3, 8e-3)])
    scene.add_wall([(3e-3, 0.0), (4e-3, 0.0), (4e-3, 8e-3), (3e-3, 8e-3)])
    for k in range(9):
        row, col = divmod(k, 3)
        scene.add_body(
            regular_polygon(12, 0.5e-3, rng.uniform(0, np.pi / 6)),
            ((col - 1) * 1.5e-3 + rng.uniform(-1e-4, 1e-4), 1e-3 + 1.4e-3 * row),
            velocity=rng.normal(0.0, 0.1, 2),
            omega=rng.normal(0.0, 50.0),
        )
    return scene


def _hash(sim: Simulation) -> str:
    s = sim.state
    digest = hashlib.sha256()
    for a in (s.q, s.qdot, s.extra["gear_r2_r5"], s.history.i, s.history.j, s.history.xi):
        digest.update(np.ascontiguousarray(a).tobytes())
    return digest.hexdigest()


def final_state_hash(threads: int = 1, split: int | None = None, tmp_path=None) -> tuple[str, Simulation]:
    """The hash after STEPS steps of the compiled engine (optionally saved and reloaded at ``split``)."""
    sim = Simulation(_scene(), 1.2e-6, engine="compiled", threads=threads)
    if split:
        sim.run(steps=split)
        sim.save(tmp_path / "half.npz")
        sim = Simulation.load(tmp_path / "half.npz")
        sim.run(steps=STEPS - split)
    else:
        sim.run(steps=STEPS)
    return _hash(sim), sim


pytestmark = pytest.mark.skipif("compiled" in UNAVAILABLE, reason="needs numba")


def test_final_state_hash_is_the_committed_one():
    digest, sim = final_state_hash()
    assert len(sim.state.history) > 0  # friction springs are open at the end: they are in the hash
    assert digest == EXPECTED


def test_hash_independent_of_threads_and_save_load(tmp_path):
    assert final_state_hash(threads=2, split=7_777, tmp_path=tmp_path)[0] == EXPECTED
