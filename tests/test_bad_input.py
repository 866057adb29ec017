"""Bad input gets a named dempoly error before any step is taken (issue 11); legitimate but risky input
gets a warning that says what will happen. Never a raw numpy or standard-library exception, never
silent acceptance."""

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dempoly import (
    ContactParams,
    DempolyError,
    InvalidParameterError,
    InvalidPolygonError,
    Scene,
    Simulation,
    SimulationBlowUp,
    regular_polygon,
    suggest_dt,
)
from dempoly.checks import check_heap_cost, heap_bodies, heap_cost, real_number, whole_number
from dempoly.errors import InitialOverlapWarning, SceneChangedError, SceneChangedWarning
from dempoly.geometry import validate_polygon
from dempoly.heaps import h1_positions
from dempoly.scene import collision_time, stable_dt

R = 0.5e-3  # circumradius of the test particles (m)
FLOOR = [(-5e-3, -1e-3), (5e-3, -1e-3), (5e-3, 0.0), (-5e-3, 0.0)]


def _scene(gamma_n=0.1, mu=0.0, n=2) -> Scene:
    scene = Scene(params=ContactParams(gamma_n=gamma_n, mu=mu))
    scene.add_wall(FLOOR)
    for k in range(n):
        scene.add_body(regular_polygon(12, R, math.pi / 12), (2.2 * R * k, 0.49e-3 + 1e-4 * k))
    return scene


def _sim(**kwargs) -> Simulation:
    scene = _scene()
    return Simulation(scene, suggest_dt(scene), engine="numpy", **kwargs)


# -- polygons ----------------------------------------------------------------------------------------
BAD_POLYGONS = {
    "ragged": [(0, 0), (1, 0, 3), (0, 1)],
    "text": [("0", "0"), ("1", "0"), ("0", "1")],
    "bools": [(False, False), (True, False), (False, True)],
    "none": None,
    "two vertices": [(0, 0), (1, 0)],
    "nan vertex": [(0, 0), (1, np.nan), (0, 1)],
    "3d": np.zeros((3, 2, 2)),
    "empty": [],
    "dict": {"a": 1},
    "collinear": [(0, 0), (1, 0), (2, 0)],
    "repeated": [(0, 0), (1, 0), (1, 0), (0, 1)],
    "concave": [(0, 0), (2, 0), (1, 0.5), (2, 2), (0, 2)],
    "pentagram": [(np.cos(a), np.sin(a)) for a in np.arange(5) * 4 * np.pi / 5],
}


@pytest.mark.parametrize("name", sorted(BAD_POLYGONS))
def test_bad_polygon(name):
    with pytest.raises(InvalidPolygonError):
        Scene().add_body(BAD_POLYGONS[name], (0, 0))


def test_bowtie_is_called_self_intersecting_not_collinear():
    with pytest.raises(InvalidPolygonError, match="self-intersecting") as info:
        validate_polygon([(0, 0), (1, 1), (1, 0), (0, 1)])
    assert "collinear" not in str(info.value)


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(st.floats(-10, 10), st.floats(-10, 10)), min_size=0, max_size=8))
def test_any_vertex_list_is_a_convex_polygon_or_a_named_error(points):
    try:
        v = validate_polygon(points)
    except InvalidPolygonError:
        return
    edges = np.roll(v, -1, axis=0) - v
    turn = np.roll(edges, 1, axis=0)[:, 0] * edges[:, 1] - np.roll(edges, 1, axis=0)[:, 1] * edges[:, 0]
    assert np.all(turn > 0)  # counter-clockwise and convex at every vertex


# -- bodies and scenes ---------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "text"),
    [
        ({"fixed": "no"}, "fixed must be True or False"),
        ({"fixed": 1}, "fixed must be True or False"),
        ({"rotation": "yes"}, "rotation must be True or False"),
        ({"density": True}, "density"),
        ({"density": "5000"}, "density"),
        ({"density": -1.0}, "density"),
        ({"position": ("0", "0")}, "position"),
        ({"position": (0, 0, 0)}, "position"),
        ({"position": None}, "position"),
        ({"position": (1e20, 0.0)}, "far from the origin"),
        ({"velocity": ("1", 0)}, "velocity"),
        ({"velocity": [[1, 2], [3]]}, "velocity"),
        ({"fixed": True, "velocity": (0.1, 0.0)}, "fixed body cannot move"),
        ({"rotation": False, "omega": 3.0}, "rotation=False"),
        ({"angle": None}, "angle"),
        ({"angle": "0.1"}, "angle"),
        ({"omega": np.nan}, "omega"),
    ],
)
def test_bad_body_arguments(kwargs, text):
    arguments = {"position": (0.0, 0.0), **kwargs}
    with pytest.raises(InvalidParameterError, match=text):
        Scene().add_body(regular_polygon(6, R), **arguments)


JUNK = st.one_of(
    st.none(), st.booleans(), st.text(max_size=4), st.floats(), st.integers(-3, 3),
    st.lists(st.one_of(st.floats(), st.text(max_size=2), st.none()), max_size=3),
    st.lists(st.lists(st.floats(-1, 1), max_size=3), max_size=3),
)  # fmt: skip


@settings(max_examples=150, deadline=None)
@given(
    field=st.sampled_from(["position", "velocity", "angle", "omega", "density", "fixed", "rotation"]),
    value=JUNK,
)
def test_any_body_argument_is_taken_or_named(field, value):
    """Whatever a field gets, add_body either stores finite numbers of the right shape or names the field."""
    scene = Scene()
    arguments = {"position": (0.0, 0.0), field: value}
    try:
        k = scene.add_body(regular_polygon(6, R), **arguments)
    except InvalidParameterError as e:
        assert field in str(e)
        return
    body = scene.bodies[k]
    assert body.position.shape == (2,) and np.isfinite(body.position).all()
    assert body.velocity.shape == (2,) and np.isfinite(body.velocity).all()
    assert all(math.isfinite(x) for x in (body.angle, body.omega)) and body.mass > 0
    assert isinstance(body.fixed, bool) and isinstance(body.rotation, bool)


def test_far_bodies_would_have_lost_their_contact():
    """Why x = 1e20 m is refused: two overlapping bodies there have no contact (the overlap rounds away)."""
    a, b = regular_polygon(4, R), regular_polygon(4, R)
    from dempoly import overlap

    shift = np.array([1e20, 0.0])
    assert overlap(a + shift, b + shift + [0.5 * R, 0.0]) is None  # no overlap found
    assert overlap(a, b + [0.5 * R, 0.0]).area > 0.0


@pytest.mark.parametrize(
    ("kwargs", "text"),
    [
        ({"gravity": ("0", "-9.81")}, "gravity"),
        ({"params": {"Y": 1e7}}, "ContactParams"),
        ({"thickness": True}, "thickness"),
        ({"thickness": np.inf}, "thickness"),
    ],
)
def test_bad_scene_arguments(kwargs, text):
    with pytest.raises(InvalidParameterError, match=text):
        Scene(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "text"),
    [
        ({"Y": True}, "Y"),
        ({"Y": "1e7"}, "Y"),
        ({"Y": np.float32(-1)}, "Y"),
        ({"gamma_n": np.nan}, "gamma_n"),
        ({"mu": -0.1}, "mu"),
        ({"length": None}, "length"),
        ({"length": ["paper"]}, "length"),
        ({"tensile": "no"}, "tensile"),
    ],
)
def test_bad_contact_params(kwargs, text):
    with pytest.raises(InvalidParameterError, match=text):
        ContactParams(**kwargs)


@pytest.mark.parametrize("value", [np.float32(1e7), np.int64(10_000_000), np.float64(1e7), 10_000_000])
def test_numpy_scalars_are_numbers(value):
    params = ContactParams(Y=value, gamma_n=np.float32(0.25), mu=np.int64(0))
    assert params == ContactParams(Y=1e7, gamma_n=float(np.float32(0.25)), mu=0.0)
    assert type(params.Y) is float and type(params.gamma_n) is float  # one type in every engine and file


def test_numpy_scalar_dt_is_a_number():
    scene = _scene()
    dt = suggest_dt(scene)
    a = Simulation(scene, np.float64(dt), engine="numpy")
    b = Simulation(scene, np.float32(dt), engine="numpy")
    assert a.dt == dt and b.dt == float(np.float32(dt))


# -- Simulation ---------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "text"),
    [
        ({"dt": True}, "dt must be"),
        ({"dt": "1e-6"}, "dt must be"),
        ({"dt": np.nan}, "dt must be"),
        ({"dt": 1e-7, "threads": 0}, "threads"),
        ({"dt": 1e-7, "threads": 1.5}, "threads"),
        ({"dt": 1e-7, "skin": -1.0}, "skin"),
        ({"dt": 1e-7, "shortcuts": "yes"}, "shortcuts"),
        ({"dt": 1e-7, "engine": None}, "engine"),
        ({"dt": 1e-7, "energy_growth": "big"}, "energy_growth"),
        ({"dt": 1e-7, "max_overlap_fraction": np.nan}, "max_overlap_fraction"),
    ],
)
def test_bad_simulation_arguments(kwargs, text):
    with pytest.raises(InvalidParameterError, match=text):
        Simulation(_scene(), **kwargs)


def test_bad_thread_count_in_the_environment(monkeypatch):
    pytest.importorskip("numba")
    monkeypatch.setenv("DEMPOLY_THREADS", "two")
    with pytest.raises(InvalidParameterError, match="DEMPOLY_THREADS"):
        Simulation(_scene(), 1e-7, engine="compiled")


@pytest.mark.parametrize(
    ("name", "value"), [("gravity", (0.0, "down")), ("params", {"mu": 0.3}), ("thickness", -1.0)]
)
def test_scene_attribute_replaced_before_simulation(name, value):
    scene = _scene()
    setattr(scene, name, value)
    with pytest.raises(InvalidParameterError, match=name):
        Simulation(scene, 1e-7, engine="numpy")


def test_scene_must_be_a_scene():
    with pytest.raises(InvalidParameterError, match="Scene"):
        Simulation(None, 1e-7)


def _counting(sim):
    calls = []
    return calls, (lambda s: calls.append(s.state.step))


@pytest.mark.parametrize(
    ("kwargs", "text"),
    [
        ({"until": math.nan}, "until"),
        ({"until": math.inf}, "until"),
        ({"until": "1"}, "until"),
        ({"until": -1.0}, "earlier"),
        ({"steps": 1.5}, "steps"),
        ({"steps": -1}, "steps"),
        ({"steps": True}, "steps"),
        ({"steps": math.inf}, "steps"),
        ({"steps": 5, "observers": "f"}, "observers"),
        ({"steps": 5, "observers": [(print,)]}, "pair"),
        ({"steps": 5, "observers": [("f", 1)]}, "callable"),
        ({"steps": 5, "observers": [(print, 0)]}, "every"),
        ({"steps": 5, "observers": [(print, 2.5)]}, "every"),
        ({"steps": 5, "progress": "yes"}, "progress"),
        ({"steps": 5, "until": 1.0}, "exactly one"),
    ],
)
def test_bad_run_arguments_take_no_step(kwargs, text):
    sim = _sim()
    before = sim.state.q.copy()
    with pytest.raises(InvalidParameterError, match=text):
        sim.run(**kwargs)
    assert sim.state.step == 0 and np.array_equal(sim.state.q, before)


def test_until_earlier_than_now_after_steps():
    sim = _sim()
    sim.run(steps=10)
    with pytest.raises(InvalidParameterError, match="earlier"):
        sim.run(until=0.5 * sim.time)
    assert sim.state.step == 10


def test_bad_observer_every():
    with pytest.raises(InvalidParameterError, match="every"):
        _sim().add_observer(print, 0)


@pytest.mark.parametrize(
    ("args", "text"),
    [
        ((5, (0.0, 0.0)), r"index must be a body index in \[0, 3\)"),
        ((-4, (0.0, 0.0)), "index"),
        ((True, (0.0, 0.0)), "index"),
        ((1.0, (0.0, 0.0)), "index"),
        ((2, (0.0, 0.0)), "fixed"),
        ((0, (np.nan, 0.0)), "velocity"),
        ((0, ("1", "0")), "velocity"),
        ((1, (0.0, 0.0), 5.0), "rotation=False"),
        ((0, (0.0, 0.0), "fast"), "omega"),
    ],
)
def test_bad_set_velocity(args, text):
    scene = _scene(n=1)  # body 0 moves freely
    scene.add_body(regular_polygon(6, R), (0.0, 3e-3), rotation=False)  # body 1: angle locked
    scene.add_body(regular_polygon(6, R), (4e-3, 3e-3), fixed=True)  # body 2: fixed
    sim = Simulation(scene, suggest_dt(scene), engine="numpy")
    before = sim.state.qdot.copy()
    with pytest.raises(InvalidParameterError, match=text):
        sim.set_velocity(*args)
    assert np.array_equal(sim.state.qdot, before)


def test_fixed_body_gives_no_phantom_velocity():
    """Before: set_velocity on a fixed body gave it a velocity that a body resting on it picked up."""
    scene = Scene()
    scene.add_body(regular_polygon(4, R, math.pi / 4), (0.0, 0.0), fixed=True)
    scene.add_body(regular_polygon(4, R, math.pi / 4), (0.0, 2 * R / math.sqrt(2) - 1e-9))
    sim = Simulation(scene, suggest_dt(scene), engine="numpy")
    with pytest.raises(InvalidParameterError, match="fixed"):
        sim.set_velocity(0, (0.0, 1.0))
    assert np.all(sim.state.qdot[0] == 0.0)


# -- the simulation owns its scene ------------------------------------------------------------------
def test_scene_changed_after_simulation_is_not_run_and_said(tmp_path):
    scene = _scene()
    sim = Simulation(scene, suggest_dt(scene), engine="numpy")
    scene.add_body(regular_polygon(6, R), (0.0, 4e-3))
    scene.params = ContactParams(mu=0.9)
    with pytest.warns(SceneChangedWarning, match="copy"):
        sim.run(steps=3)
    assert len(sim.scene) == 2 and sim.scene.params.mu == 0.0 and len(sim.state.q) == 2
    sim.save(tmp_path / "s.npz")  # writes what the run used: it loads, with the run's physics
    back = Simulation.load(tmp_path / "s.npz")
    assert len(back.state.q) == 2 and back.scene.params.mu == 0.0


@pytest.mark.parametrize(
    "change",
    [
        lambda s: s.add_body(regular_polygon(6, R), (0.0, 4e-3)),
        lambda s: s.add_wall(FLOOR),
        lambda s: setattr(s, "params", ContactParams(mu=0.9)),
        lambda s: setattr(s, "gravity", np.array([0.0, -1.0])),
        lambda s: s.gravity.__setitem__(1, -1.0),
        lambda s: setattr(s, "thickness", 2.0),
        lambda s: s.bodies.pop(),
    ],
)
@pytest.mark.parametrize("action", ["run", "step", "save"])
def test_changing_the_simulations_own_scene_is_refused(change, action, tmp_path):
    sim = _sim()
    change(sim.scene)
    with pytest.raises(SceneChangedError, match="Simulation.add_body"):
        if action == "save":
            sim.save(tmp_path / "s.npz")
        else:
            getattr(sim, action)(*([1] if action == "run" else []))
    assert sim.state.step == 0 and not (tmp_path / "s.npz").exists()


def test_simulation_add_body_is_the_way():
    sim = _sim()
    sim.run(steps=2)
    sim.add_body(regular_polygon(6, R), (0.0, 4e-3))
    sim.run(steps=2)
    assert len(sim.state.q) == 3 and len(sim.scene) == 3


# -- warnings for legitimate but risky input ----------------------------------------------------------
def test_initial_overlap_warns_before_the_first_step():
    """9.2 % initial overlap (under the 10 % limit) launched the bodies at 2 m/s without a word."""
    scene = Scene(gravity=(0.0, 0.0))
    side = 1e-3
    square = [(0, 0), (side, 0), (side, side), (0, side)]
    scene.add_body(square, (0.0, 0.0), rotation=False)
    scene.add_body(square, (side * (1 - 0.092), 0.0), rotation=False)
    sim = Simulation(scene, suggest_dt(scene), engine="numpy")
    with pytest.warns(InitialOverlapWarning, match=r"9\.2%") as record:
        sim.step()
    assert sim.state.step == 1
    predicted = float(str(record[0].message).split("at up to ")[1].split(" m/s")[0])
    sim.run(steps=2000)
    speed = float(np.max(np.abs(sim.state.qdot[:, 0])))
    assert speed <= predicted and speed > 0.1  # the bound holds, and the push was real


def test_resting_contact_does_not_warn():
    scene = _scene()
    sim = Simulation(scene, suggest_dt(scene), engine="numpy")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sim.run(steps=10)


# -- suggest_dt --------------------------------------------------------------------------------------
@pytest.mark.parametrize("make", [lambda: Scene(), lambda: _all_fixed()])
def test_suggest_dt_with_nothing_to_move(make):
    with pytest.raises(InvalidParameterError, match="add a body|no bodies") as info:
        suggest_dt(make())
    assert "inf" not in str(info.value)


def _all_fixed() -> Scene:
    scene = Scene()
    scene.add_body(regular_polygon(6, R), (0.0, 0.0), fixed=True)
    scene.add_body(regular_polygon(6, R), (2e-3, 0.0), fixed=True)
    return scene


@pytest.mark.parametrize("fraction", [0.0, -1.0, math.nan, 1.0, "0.02"])
def test_suggest_dt_bad_fraction(fraction):
    with pytest.raises(InvalidParameterError, match="fraction"):
        suggest_dt(_scene(), fraction=fraction)


def _resting_speed(gamma_n: float, dt: float) -> float | str:
    """One 12-gon dropped onto the floor from 0.01 mm and left 10 ms: its speed, or the blow-up cause."""
    scene = Scene(params=ContactParams(gamma_n=gamma_n))
    scene.add_wall(FLOOR)
    scene.add_body(regular_polygon(12, R, math.pi / 12), (0.0, 0.49e-3))
    sim = Simulation(scene, dt, engine="compiled", dt_check="ignore", threads=1)
    try:
        sim.run(until=0.01)
    except SimulationBlowUp as e:
        return e.cause
    return float(np.max(np.abs(sim.state.velocity)))


def test_suggest_dt_accounts_for_damping():
    """γ_n = 1 makes a 12-gon's contact overdamped (ζ = 1.37); Gear6 is then stable only below
    0.019 t_c, and the old suggestion, t_c/50, blew up. The derived limit is the boundary: below it
    the body comes to rest, above it the contact keeps ringing (or blows up)."""
    scene = Scene(params=ContactParams(gamma_n=1.0))
    scene.add_wall(FLOOR)
    scene.add_body(regular_polygon(12, R, math.pi / 12), (0.0, 0.49e-3))
    t_c, limit = collision_time(scene), stable_dt(scene)
    assert suggest_dt(scene) <= limit / 3 < t_c / 50
    assert _resting_speed(1.0, suggest_dt(scene)) < 1e-9
    assert _resting_speed(1.0, 0.9 * limit) < 1e-9
    above = _resting_speed(1.0, 1.1 * limit)
    assert isinstance(above, str) or above > 1e-3
    assert _resting_speed(1.0, t_c / 50) == "energy"


def test_suggest_dt_unchanged_for_the_papers_damping():
    scene = _scene(gamma_n=0.1)
    assert suggest_dt(scene) == collision_time(scene) / 50  # the heaps and validation keep their dt


def test_blow_up_advice_is_a_smaller_dt():
    """The energy check used to advise reducing dt 'towards suggest_dt' when dt already was suggest_dt."""
    scene = Scene(params=ContactParams(gamma_n=1.0))
    scene.add_wall(FLOOR)
    scene.add_body(regular_polygon(12, R, math.pi / 12), (0.0, 0.49e-3))
    dt = collision_time(scene) / 50
    sim = Simulation(scene, dt, engine="compiled", dt_check="ignore", threads=1)
    with pytest.raises(SimulationBlowUp) as info:
        sim.run(until=0.01)
    advised = float(str(info.value).split("suggest_dt(scene) = ")[1].split(" s")[0])
    assert advised < 0.5 * dt


def test_dt_above_the_damped_limit_is_refused():
    from dempoly import TimeStepError

    scene = Scene(params=ContactParams(gamma_n=1.0))
    scene.add_wall(FLOOR)
    scene.add_body(regular_polygon(12, R), (0.0, 0.49e-3))
    with pytest.raises(TimeStepError, match="unstable"):
        Simulation(scene, collision_time(scene) / 50, engine="numpy")  # accepted silently before


# -- argument checks and run estimates (dempoly.checks) -----------------------------------------------
@settings(max_examples=60, deadline=None)
@given(st.one_of(st.text(max_size=6), st.integers(-5, 5), st.floats(), st.none(), st.booleans()))
def test_whole_number_takes_anything(value):
    try:
        n = whole_number("--seed", value, minimum=0)
    except InvalidParameterError as e:
        assert "--seed" in str(e)
        return
    assert isinstance(n, int) and n >= 0 and not isinstance(value, bool | float)


@settings(max_examples=100, deadline=None)
@given(st.one_of(st.text(max_size=6), st.floats(), st.none(), st.booleans()))
def test_real_number_takes_anything(value):
    try:
        x = real_number("--mu", value, minimum=0.0)
    except InvalidParameterError as e:
        assert "--mu" in str(e)
        return
    assert math.isfinite(x) and x >= 0


@pytest.mark.parametrize("base", [4, 5, 6, 7, 16, 31, 100])
def test_heap_body_count_is_the_lattice(base):
    assert heap_bodies("h1", base) == len(h1_positions(base)[0])


def test_large_run_is_announced_and_impossible_one_refused():
    lines = []
    cost = heap_cost(["h1"], 3000, dt=2e-6, relax_time=900.0)
    assert cost.bodies == heap_bodies("h1", 3000) > 10**6
    check_heap_cost(cost, memory=1e13, announce=lines.append)
    assert len(lines) == 1 and "memory" in lines[0] and "days" in lines[0]
    with pytest.raises(InvalidParameterError, match="cannot fit in memory") as info:
        check_heap_cost(cost, memory=1e9, announce=lines.append)
    fits = int(str(info.value).split("--base ")[1].split()[0])
    # the largest base that fits in 80 % of the memory
    assert (
        heap_cost(["h1"], fits, 2e-6, 1.0).memory_bytes
        <= 0.8e9
        < heap_cost(["h1"], fits + 1, 2e-6, 1.0).memory_bytes
    )
    small = heap_cost(["h1"], 16, dt=2e-6, relax_time=0.05)
    check_heap_cost(small, memory=1e9, announce=lines.append)
    assert len(lines) == 1  # a small run says nothing


def test_every_error_is_a_dempoly_error():
    for cls in (InvalidParameterError, InvalidPolygonError, SceneChangedError):
        assert issubclass(cls, DempolyError)


# -- the command line ------------------------------------------------------------------------------
def _cli(argv, capsys) -> tuple[int, str]:
    from dempoly.cli import main

    try:
        status = main(argv)
    except SystemExit as e:  # argparse's exit
        status = e.code
    return status, capsys.readouterr().err


CLI_CASES = [
    ["heap", "h2", "--seed", "-1"],
    ["heap", "all", "--workers", "0"],
    ["heap", "all", "--seeds", "0"],
    ["heap", "h1", "--base", "1000000000"],
    ["heap", "h1", "--base", "2"],
    ["heap", "h1", "--base", "3.5"],
    ["heap", "h1", "--base", "many"],
    ["heap", "h1", "--max-relax-time", "-1"],
    ["heap", "h1", "--max-relax-time", "nan"],
    ["heap", "h1", "--mu", "-0.3"],
    ["heap", "h1", "--mu", "inf"],
    ["heap", "h1", "--gamma", "nan"],
    ["heap", "h1", "--dt", "0"],
    ["heap", "h1", "--dt", "-1e-6"],
    ["heap", "h1", "--engine", "gpu"],
    ["heap", "h1", "--integrator", "euler"],
    ["heap", "h9"],
    ["heap"],
    ["demo", "--base", "0"],
    ["demo", "--mu", "x"],
    ["frobnicate"],
]


@pytest.mark.parametrize("argv", CLI_CASES, ids=[" ".join(a) for a in CLI_CASES])
def test_cli_bad_arguments_one_line_exit_2(argv, capsys, tmp_path):
    out = ["--out", str(tmp_path / "out")] if argv[0] == "heap" and len(argv) > 1 else []
    status, err = _cli([*argv, *out], capsys)
    lines = err.strip().splitlines()
    assert status == 2
    assert len(lines) == 1 and lines[0].startswith("dempoly: error: "), err
    assert "Traceback" not in err
    assert not (tmp_path / "out").exists()  # refused before any work


def test_cli_out_is_a_file(capsys, tmp_path):
    target = tmp_path / "taken"
    target.write_text("")
    status, err = _cli(["heap", "h1", "--out", str(target)], capsys)
    assert status == 2 and err.startswith("dempoly: error: --out") and len(err.strip().splitlines()) == 1


def test_cli_debug_shows_the_traceback(tmp_path):
    from dempoly.cli import main

    target = tmp_path / "taken"
    target.write_text("")
    with pytest.raises(InvalidParameterError, match="--out"):
        main(["--debug", "heap", "h1", "--out", str(target)])


def test_cli_relaxation_not_reached_exits_non_zero(capsys, tmp_path):
    argv = ["heap", "h1", "--base", "4", "--max-relax-time", "1e-5", "--out", str(tmp_path / "h")]
    status, err = _cli(argv, capsys)
    assert status == 3 and "relaxation NOT reached" in err and "--accept-unrelaxed" in err
    assert (tmp_path / "h" / "summary.json").exists()  # the result is written all the same
    status, err = _cli([*argv, "--accept-unrelaxed"], capsys)
    assert status == 0 and err == ""
