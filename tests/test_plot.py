"""A packing drawn to a file (`dempoly.figures.plot.save_packing`): the PNG reads back at the size asked
for, with the bodies and the force network in it."""

import math

import matplotlib.image as mpimg
import numpy as np

from dempoly import Scene, Simulation, regular_polygon
from dempoly.figures.plot import save_packing

R = 1e-3  # m, circumradius of the squares
FIREBRICK = np.array([178, 34, 34]) / 255  # the force network's colour
BODY_GREY = np.array([0.85, 0.85, 0.88])  # a movable body's face


def _share(rgb: np.ndarray, colour: np.ndarray) -> float:
    """The fraction of the pixels within 0.03 of ``colour`` in each channel (PNG's 8 bits round by 0.002)."""
    return float(np.mean(np.all(np.abs(rgb - colour) < 0.03, axis=-1)))


def test_save_packing_draws_the_bodies_and_their_contact(tmp_path):
    scene = Scene()
    square = regular_polygon(4, R, angle=math.pi / 4)  # axis-aligned, sides √2 R
    scene.add_body(square, (0.0, 0.0))
    scene.add_body(square, (1.41e-3, 0.0))  # overlapping by 4 µm: one contact
    sim = Simulation(scene, 1e-7, engine="numpy")
    assert len(sim.contacts()["i"]) == 1

    path = save_packing(sim, tmp_path / "packing.png", title="two squares in contact")

    image = mpimg.imread(path)
    assert image.shape == (780, 1040, 4)  # figsize 8 × 6 in at 130 dpi, RGBA
    rgb = image[..., :3]
    # the squares, 2.8 × 1.4 mm, fill most of the axes (4/5 of the image by 3/5 of it): 0.43 of the
    # pixels measured, none of them without the bodies
    assert _share(rgb, BODY_GREY) > 0.3
    # the contact's line, centre to centre (1.4 mm ≈ 410 px long, 3 points wide at the largest force),
    # is drawn over them: 0.0026 of the pixels measured
    assert _share(rgb, FIREBRICK) > 1e-3
    # without the force network no line is drawn
    bare = mpimg.imread(save_packing(sim, tmp_path / "bare.png", forces=False))
    assert _share(bare[..., :3], FIREBRICK) == 0.0
