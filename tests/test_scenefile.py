"""Scene files (dempoly.scenefile): what they build, and errors that name the key before anything runs."""

import math
import re

import numpy as np
import pytest

from dempoly.measures import bed_angle, fraction_below
from dempoly.scenefile import SceneFileError, load_scene_file, parse_override, run_scene

BASE = """
[run]
duration = 1e-4
[[bodies]]
sides = 6
radius = 1e-3
position = [0.0, 2e-3]
"""

LATTICE = "[[bodies]]\nplacement = 'lattice'\nsides = 6\nradius = 1e-3\norigin = [0, 0]\n"
RANDOM = "[[bodies]]\nplacement = 'random'\nsides = 6\nradius = 1e-3\n"


def _load(tmp_path, text, overrides=None):
    path = tmp_path / "scene.toml"
    path.write_text(text)
    return load_scene_file(path, overrides)


@pytest.mark.parametrize(
    "extra, key, allowed",
    [
        ("[contact]\nmu = -1\n", "contact", "friction coefficient must be >= 0"),
        ("[contact]\nfriction = 0.3\n", "contact.friction", "keys allowed are"),
        ("[run]\nduration = 0\n", None, None),  # a second [run] table is a TOML error
        ("[[walls]]\nshape = 'circle'\n", "walls[0].shape", "['polygon', 'box', 'ring']"),
        ("[[walls]]\nshape = 'box'\ncenter = [0, 0]\nsize = [1, -1]\n", "walls[0].size", "positive lengths"),
        ("[[walls]]\nvertices = [[0, 0], [1, 0], [1, 1], [0.5, 0.2]]\n", "walls[0].vertices", "convex"),
        ("[[walls]]\nvertices = [[0, 0], [1, 0]]\n", "walls[0].vertices", "at least 3"),
        (
            "[[walls]]\nshape = 'box'\ncenter = [0, 0]\nsize = [1, 1]\nomega = 'fast'\n",
            "walls[0].omega",
            "finite number",
        ),
        (
            LATTICE + "rows = 0\ncolumns = 2\n",
            "bodies[1].rows",
            ">= 1",
        ),
        (
            RANDOM + "count = 500\nregion = [0, 0, 5e-3, 5e-3]\n",
            "bodies[1].count",
            "could not place 500",
        ),
        ("[output]\nfilm = 'drum.avi'\n", "output.film", ".mp4 or .gif"),
        ("[measures]\nangle_of_repose = true\n", "measures.angle_of_repose", "bed_angle"),
        ("[measures]\nbed_angle = {centre = [0, 0]}\n", "measures.bed_angle.center", "is required"),
        ("version = 2\n", "version", "version 1"),
    ],
)
def test_errors_name_the_key_and_what_is_allowed(tmp_path, extra, key, allowed):
    text = extra + BASE if extra.startswith("version") else BASE + extra
    with pytest.raises(SceneFileError) as info:
        _load(tmp_path, text)
    message = str(info.value)
    if key is None:
        assert "not valid TOML" in message
    else:
        assert f"{key}:" in message and allowed in message, message


def test_a_missing_duration_and_a_misspelt_override_are_named(tmp_path):
    with pytest.raises(SceneFileError, match=r"run.duration: is required"):
        _load(tmp_path, BASE.replace("duration = 1e-4", ""))
    with pytest.raises(SceneFileError, match=r"override runs.duration: runs is not in the file"):
        _load(tmp_path, BASE, ["runs.duration=1"])
    assert parse_override("bodies.0.count=20") == (["bodies", 0, "count"], 20)
    assert parse_override("output.film=drum.gif") == (["output", "film"], "drum.gif")


def test_what_a_file_builds(tmp_path):
    text = (
        BASE
        + """
[scene]
tilt_deg = 30.0
[[walls]]
shape = "ring"
radius = 5e-3
segments = 12
omega = 2.0
[[bodies]]
placement = "lattice"
sides = 12
radius = 0.5e-3
origin = [-2e-3, -2e-3]
rows = 2
columns = 3
"""
    )
    spec = _load(tmp_path, text, ["run.dt=1e-6"])
    scene = spec.scene
    assert spec.dt == 1e-6 and len(scene.bodies) == 1 + 6 and len(scene.walls) == 12
    # gravity turned 30° counter-clockwise: +x is down the slope
    assert scene.gravity == pytest.approx(
        [9.81 * math.sin(math.radians(30)), -9.81 * math.cos(math.radians(30))]
    )
    # every ring segment turns about the ring's centre, not about its own centroid
    assert set(scene.wall_motion) == set(range(12))
    assert all(np.array_equal(m.pivot, [0.0, 0.0]) and m.omega == 2.0 for m in scene.wall_motion.values())
    rows = np.array([b.position for b in scene.bodies[1:]])
    assert rows[3, 0] - rows[0, 0] == pytest.approx(0.5 * 2.04 * 0.5e-3)  # hexagonal: odd rows shifted


def test_a_pour_adds_bodies_at_its_interval(tmp_path):
    text = """
[run]
duration = 2e-3
dt = 2e-6
engine = "numpy"
[[walls]]
shape = "box"
center = [0.0, -0.5e-3]
size = [20e-3, 1e-3]
[[bodies]]
sides = 6
radius = 0.5e-3
position = [5e-3, 0.45e-3]
[[bodies]]
placement = "pour"
sides = 6
radius = 0.5e-3
count = 3
source = [0.0, 3e-3]
interval = 0.5e-3
velocity = [0.0, -4.0]
[output]
frames = 4
vtk = false
figures = false
"""
    spec = _load(tmp_path, text)
    result = run_scene(spec, tmp_path / "out")
    # one at t = 0, 0.5 and 1 ms: each has left the source (two radii) by the next, at 4 m/s
    assert len(result.sim.scene.bodies) == 4
    assert result.sim.state.position[1:, 1].max() < 3e-3  # they fell from the source


def test_measures_on_a_known_state():
    from dempoly import Scene, Simulation, regular_polygon

    scene = Scene()
    for x, y in [(3e-3, -3e-3), (1e-3, -5e-3)]:  # centre of mass at (2, -4) mm
        scene.add_body(regular_polygon(6, 0.5e-3), (x, y))
    sim = Simulation(scene, 1e-6, engine="numpy")
    assert bed_angle(sim, (0.0, 0.0)) == pytest.approx(math.degrees(math.atan2(2.0, 4.0)), rel=1e-12)
    assert fraction_below(sim, -4e-3) == 0.5


def test_a_body_table_on_tethers(tmp_path):
    """``tether = {k, c, dofs}``: each body of the table held where it starts (dempoly.Scene.add_tether)."""
    grid = LATTICE + "rows = 1\ncolumns = 3\nangle_deg = 10.0\n"
    spec = _load(
        tmp_path, "[run]\nduration = 1e-4\n" + grid + "tether = {k = 50.0, c = 0.1, dofs = ['y', 'x']}\n"
    )
    tethers = spec.scene.tethers
    assert [t.body for t in tethers] == [0, 1, 2] and {t.dofs for t in tethers} == {("x", "y")}
    for t, body in zip(tethers, spec.scene.bodies, strict=True):
        assert np.array_equal(t.anchor[:2], body.position) and (t.k, t.c) == (50.0, 0.1)
    bad = [
        ("tether = {k = 0.0}", "bodies[0].tether.k", "> 0"),
        ("tether = {k = 1.0, c = -1.0}", "bodies[0].tether.c", ">= 0"),
        ("tether = {k = 1.0, dofs = 'y'}", "bodies[0].tether.dofs", "list of names"),
        ("tether = {k = 1.0, dofs = ['z']}", "bodies[0].tether", "distinct names"),
        ("tether = {k = 1.0, spring = 2.0}", "bodies[0].tether.spring", "keys allowed"),
        ("fixed = true\ntether = {k = 1.0}", "bodies[0].tether", "fixed = false"),
    ]
    for line, key, allowed in bad:
        with pytest.raises(SceneFileError, match=rf"{re.escape(key)}: .*{re.escape(allowed)}"):
            _load(tmp_path, "[run]\nduration = 1e-4\n" + LATTICE + "rows = 1\ncolumns = 1\n" + line + "\n")
    pour = "[[bodies]]\nplacement = 'pour'\nsides = 6\nradius = 1e-3\ncount = 2\nsource = [0, 0.01]\n"
    pour += "interval = 0.01\n"
    with pytest.raises(SceneFileError, match=r"bodies\[1\]\.tether: a poured body"):
        _load(tmp_path, BASE + pour + "tether = {k = 1.0}\n")
