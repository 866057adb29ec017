"""Small scenes that exercise every stage of a step: the tests' and the validation's common benches.

`agitated_scene` is a box of 12-gons of 1 mm thrown about, so that contacts open and close within a few
hundred steps (the engines' equality tests, the integrators' many-body study); `moving_wall_scene` is
the same box with its floor sliding and a paddle turning (moving walls, VTK and film output).
"""

from __future__ import annotations

import numpy as np

from dempoly import ContactParams, Scene, regular_polygon

__all__ = ["agitated_scene", "moving_wall_scene"]


def agitated_scene(
    n: int = 50,
    mu: float = 0.5,
    seed: int = 1,
    speed: float = 0.3,
    gravity: tuple[float, float] = (0.0, -9.81),
    gamma_n: float | None = None,
) -> Scene:
    """n 12-gons of 1 mm on a jittered grid in a box, with random velocities and spins.

    Parameters
    ----------
    n : int
        Number of bodies, nine to a row (0.51 mm above the floor, 1.04 mm apart).
    mu : float
        Friction coefficient of the contact law.
    seed : int
        Seed of the jitter (±0.01 mm), the angles, the velocities and the spins.
    speed : float
        Standard deviation (m/s) of each velocity component; spins have 100 rad/s.
    gravity : tuple of float
        m/s².
    gamma_n : float or None
        The contact law's normal damping; None: `ContactParams`' default.

    Returns
    -------
    Scene
        Three walls (a floor 12 mm wide and two sides 20 mm high) and the n bodies.
    """
    rng = np.random.default_rng(seed)
    params = ContactParams(mu=mu) if gamma_n is None else ContactParams(mu=mu, gamma_n=gamma_n)
    scene = Scene(gravity=gravity, params=params)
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


def moving_wall_scene(n: int = 24, mu: float = 0.4) -> Scene:
    """`agitated_scene` with its floor sliding sideways (0.05 m/s) and a paddle turning (−150 rad/s)
    about a point inside the box.

    Parameters
    ----------
    n : int
        Number of bodies.
    mu : float
        Friction coefficient.

    Returns
    -------
    Scene
        The floor moved to the end of the walls, then the paddle: walls 2 and 3 move.
    """
    scene = agitated_scene(n=n, mu=mu)
    floor = scene.walls[0]
    scene.walls = scene.walls[1:]
    scene.add_wall(floor, velocity=(0.05, 0.0))
    # a thin paddle just above the top row, turning clockwise about its left end so that its tip
    # (0.45 m/s) dips into the bodies within a few hundred steps
    scene.add_wall(
        [(-3e-3, 3.2e-3), (0.0, 3.2e-3), (0.0, 3.5e-3), (-3e-3, 3.5e-3)], omega=-150.0, pivot=(-3e-3, 3.35e-3)
    )
    return scene
