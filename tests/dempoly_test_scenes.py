"""Scenes shared by the tests."""

import numpy as np

from dempoly import ContactParams, Scene, regular_polygon


def agitated_scene(n=50, mu=0.5, seed=1, speed=0.3, gravity=(0.0, -9.81)):
    """n 12-gons of 1 mm on a jittered grid in a box, with random velocities and spins, so that
    contacts open and close within a few hundred steps."""
    rng = np.random.default_rng(seed)
    scene = Scene(gravity=gravity, params=ContactParams(mu=mu))
    scene.add_wall([(-6e-3, -1e-3), (6e-3, -1e-3), (6e-3, 0.0), (-6e-3, 0.0)])
    scene.add_wall([(-6e-3, 0.0), (-5e-3, 0.0), (-5e-3, 20e-3), (-6e-3, 20e-3)])
    scene.add_wall([(5e-3, 0.0), (6e-3, 0.0), (6e-3, 20e-3), (5e-3, 20e-3)])
    per_row = 9
    for k in range(n):
        row, col = divmod(k, per_row)
        x = (col - (per_row - 1) / 2) * 1.04e-3 + rng.uniform(-0.01e-3, 0.01e-3)
        y = 0.51e-3 + row * 1.04e-3
        scene.add_body(
            regular_polygon(12, 0.5e-3, rng.uniform(0, np.pi / 6)),
            (x, y),
            velocity=rng.normal(0.0, speed, 2),
            omega=rng.normal(0.0, 100.0),
        )
    return scene
