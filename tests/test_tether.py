"""Tethers (`dempoly.tether`, `Scene.add_tether`): a damped spring to an anchor, against its closed form.

Setup: one 12-gon of 1 mm (m = ρ·A, no partner to touch) held on y by a spring k = 100 N/m with damping
ratio ζ = 0.2 (c = 2ζ√(km)), released at rest at the anchor y₀ = 0 under g = 9.81 m/s².
Theory (independent of dempoly): with u = y − y_eq, y_eq = y₀ − mg/k, β = c/2m, ω_d = √(k/m − β²),
u(t) = (mg/k)·e^(−βt)(cos ω_d t + (β/ω_d) sin ω_d t): extrema every π/ω_d (period 2π/ω_d), their
distance from y_eq falling as e^(−βt).
Measured: the whole trajectory against u(t); the period from the extrema's times, the decay rate from
their values, the rest position from three successive extrema (Aitken: it needs neither k nor c).
Tolerance: from the integrators' measured convergence on this oscillator (test_the_integrators_converge_
at_their_order): relative to mg/k the trajectory error is 1.2e-11 for Gear6 at ω₀dt = 0.01 (order 5.0)
and 1.6e-5 for Verlet (order 2.0); the tolerances are 2.5 times those. The extrema come from a parabola
through three samples, good to ~1e-7 of the period at ω₀dt = 0.01 (measured: period 1.3e-7, decay rate
7.7e-8, rest position 6e-10 for Gear6; Verlet's decay rate is off by its own 4.3e-5).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dempoly import (
    InvalidParameterError,
    Scene,
    SceneChangedError,
    Simulation,
    TimeStepError,
    regular_polygon,
)
from dempoly.engines import ENGINES

K = 100.0  # N/m
ZETA = 0.2
G = 9.81  # m/s²
OMEGA_DT = 0.01  # ω₀·dt of the runs compared with the closed form
DURATION = 0.25  # s: e^(−βt) = 3e-4 at the end, a dozen extrema
# relative to mg/k: 2.5 × the error measured at OMEGA_DT (module docstring)
TRAJECTORY_TOLERANCE = {"gear6": 3e-11, "verlet": 4e-5}
PERIOD_TOLERANCE = {"gear6": 1e-6, "verlet": 5e-6}
DECAY_TOLERANCE = {"gear6": 1e-6, "verlet": 1.2e-4}
REST_TOLERANCE = 1e-8
ORDER = {"gear6": 5.0, "verlet": 2.0}


def spring_scene() -> tuple[Scene, float, float]:
    """The module's scene, its body's mass (kg) and the tether's damping c (N·s/m)."""
    scene = Scene(gravity=(0.0, -G))
    body = scene.add_body(regular_polygon(12, 0.5e-3), (0.0, 0.0), rotation=False)
    m = scene.bodies[body].mass
    c = 2.0 * ZETA * math.sqrt(K * m)
    scene.add_tether(body, (0.0, 0.0), K, c, dofs=("y",))
    return scene, m, c


def closed_form(t: np.ndarray, m: float, c: float) -> np.ndarray:
    """y(t) in m of the released mass (module docstring)."""
    drop = m * G / K
    beta = c / (2.0 * m)
    wd = math.sqrt(K / m - beta * beta)
    return -drop + drop * np.exp(-beta * t) * (np.cos(wd * t) + beta / wd * np.sin(wd * t))


def trajectory(engine: str, integrator: str, omega_dt: float = OMEGA_DT) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) and heights (m) of every step of the released mass."""
    scene, m, _ = spring_scene()
    dt = omega_dt / math.sqrt(K / m)
    # no contact can form (one body, no wall): the contact law's step bound does not apply
    sim = Simulation(scene, dt, integrator, engine=engine, dt_check="ignore")
    ys, ts = [sim.state.q[0, 1]], [0.0]

    def record(s: Simulation) -> None:
        ys.append(s.state.q[0, 1])
        ts.append(s.time)

    sim.run(steps=round(DURATION / dt), observers=[(record, 1)])
    return np.array(ts), np.array(ys)


def extrema(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(time, value) of each local extremum of y, the vertex of the parabola through three samples."""
    out = []
    h = t[1] - t[0]
    for i in range(1, len(y) - 1):
        if (y[i] - y[i - 1]) * (y[i + 1] - y[i]) < 0:
            a, b = 0.5 * (y[i + 1] - 2.0 * y[i] + y[i - 1]), 0.5 * (y[i + 1] - y[i - 1])
            s = -b / (2.0 * a)
            out.append((t[i] + s * h, y[i] + b * s + a * s * s))
    return np.array(out)


_RUNS: dict = {}


def run(engine: str, integrator: str) -> tuple[np.ndarray, np.ndarray]:
    if (engine, integrator) not in _RUNS:
        _RUNS[engine, integrator] = trajectory(engine, integrator)
    return _RUNS[engine, integrator]


@pytest.mark.parametrize("integrator", ["gear6", "verlet"])
@pytest.mark.parametrize("engine", sorted(ENGINES))
def test_a_mass_on_a_damped_spring_is_the_closed_form(engine, integrator):
    """Period 2π/ω_d, decay rate c/2m and rest position y₀ − mg/k, in every engine, bit-identical."""
    _, m, c = spring_scene()
    t, y = run(engine, integrator)
    drop = m * G / K
    assert np.max(np.abs(y - closed_form(t, m, c))) / drop < TRAJECTORY_TOLERANCE[integrator]
    beta = c / (2.0 * m)
    wd = math.sqrt(K / m - beta * beta)
    ext = extrema(t, y)[:8]
    assert len(ext) == 8
    period = 2.0 * float(np.mean(np.diff(ext[:, 0])))
    assert abs(period / (2.0 * math.pi / wd) - 1.0) < PERIOD_TOLERANCE[integrator]
    # rest position from three successive extrema: y_{n+1} − y_eq = −r (y_n − y_eq), r the same for all
    y0, y1, y2 = ext[:-2, 1], ext[1:-1, 1], ext[2:, 1]
    rest = (y0 * y2 - y1 * y1) / (y0 + y2 - 2.0 * y1)
    assert np.all(np.abs(rest - (0.0 - drop)) / drop < REST_TOLERANCE)
    decay = -np.polyfit(ext[:, 0], np.log(np.abs(ext[:, 1] + drop)), 1)[0]
    assert abs(decay / beta - 1.0) < DECAY_TOLERANCE[integrator]
    if engine != "reference":
        ref_t, ref_y = run("reference", integrator)
        assert np.array_equal(t, ref_t) and np.array_equal(y, ref_y)


@pytest.mark.parametrize("integrator", ["gear6", "verlet"])
def test_the_integrators_converge_at_their_order(integrator):
    """The tolerances' basis: halving dt divides the trajectory's error by 2^p (Gear6 p = 5, Verlet 2)."""
    _, m, c = spring_scene()
    errors = []
    for omega_dt in (2.0 * OMEGA_DT, OMEGA_DT):
        t, y = trajectory("reference", integrator, omega_dt)
        errors.append(np.max(np.abs(y - closed_form(t, m, c))) / (m * G / K))
    order = math.log2(errors[0] / errors[1])
    assert abs(order - ORDER[integrator]) < 0.3, (errors, order)


def test_a_torsional_tether_is_the_closed_form():
    """On "phi": I φ'' = −k(φ − φ₀) − c φ' from φ(0) = φ₀ + 0.1 rad at rest; every engine, bit-identical."""
    finals = {}
    for engine in sorted(ENGINES):
        scene = Scene(gravity=(0.0, 0.0))
        body = scene.add_body(regular_polygon(12, 0.5e-3), (0.0, 0.0), angle=0.1)
        inertia = scene.bodies[body].inertia
        k = 1e-6  # N·m/rad
        c = 2.0 * ZETA * math.sqrt(k * inertia)  # N·m·s/rad
        scene.add_tether(body, (0.0, 0.0), k, c, dofs=("phi",), angle=0.0)
        dt = OMEGA_DT / math.sqrt(k / inertia)
        sim = Simulation(scene, dt, engine=engine, dt_check="ignore")
        steps = 3000
        sim.run(steps=steps)
        finals[engine] = sim.state.q.copy(), sim.state.qdot.copy()
    beta, w0 = c / (2.0 * inertia), math.sqrt(k / inertia)
    wd = math.sqrt(w0 * w0 - beta * beta)
    t = steps * dt
    exact = 0.1 * math.exp(-beta * t) * (math.cos(wd * t) + beta / wd * math.sin(wd * t))
    q, qdot = finals["reference"]
    assert abs(q[0, 2] - exact) / 0.1 < TRAJECTORY_TOLERANCE["gear6"]
    assert np.array_equal(q[0, :2], [0.0, 0.0])  # the torque moves no centre
    for engine, (q_e, qdot_e) in finals.items():
        assert np.array_equal(q_e, q) and np.array_equal(qdot_e, qdot), engine


def test_tether_inputs_are_checked_by_name():
    scene = Scene()
    free = scene.add_body(regular_polygon(12, 0.5e-3), (0.0, 0.0))
    locked = scene.add_body(regular_polygon(12, 0.5e-3), (2e-3, 0.0), rotation=False)
    fixed = scene.add_body(regular_polygon(12, 0.5e-3), (4e-3, 0.0), fixed=True)
    bad = [
        (dict(body=7), "body index"),
        (dict(body=True), "body index"),
        (dict(body=fixed), "fixed"),
        (dict(dofs=("z",)), "distinct names"),
        (dict(dofs=()), "distinct names"),
        (dict(dofs=("y", "y")), "distinct names"),
        (dict(dofs="y"), "tuple of names"),
        (dict(dofs=("y", "phi")), "mix the angle"),
        (dict(body=locked, dofs=("phi",)), "rotation=False"),
        (dict(k=0.0), "tether k"),
        (dict(k=math.inf), "tether k"),
        (dict(c=-1.0), "tether c"),
        (dict(c=math.nan), "tether c"),
        (dict(anchor=(0.0,)), "tether anchor"),
        (dict(angle="0"), "tether angle"),
    ]
    for change, words in bad:
        args = {"body": free, "anchor": (0.0, 0.0), "k": 1.0, "c": 0.0, "dofs": ("y",), **change}
        angle = args.pop("angle", None)
        with pytest.raises(InvalidParameterError, match=words):
            scene.add_tether(**args, angle=angle)
    assert scene.tethers == []
    assert scene.add_tether(free, (0.0, 0.0), 1.0, 0.0, dofs=["y", "x"]) == 0
    assert scene.tethers[0].dofs == ("x", "y")  # kept in the order of the coordinates


def test_a_tether_added_behind_the_simulations_back_is_refused():
    scene, _, _ = spring_scene()
    sim = Simulation(scene, 1e-5, engine="numpy", dt_check="ignore")
    sim.scene.add_tether(0, (0.0, 1e-3), K, 0.0)
    with pytest.raises(SceneChangedError):
        sim.run(steps=1)


def test_a_time_step_beyond_a_tethers_stability_is_refused():
    """ω₀dt beyond Gear6's limit for the tether (0.31 undamped at ζ = 0, stable_step) raises, naming it."""
    scene = Scene()
    body = scene.add_body(regular_polygon(12, 0.5e-3), (0.0, 0.0), rotation=False)
    m = scene.bodies[body].mass
    scene.add_tether(body, (0.0, 0.0), K, 0.0)
    with pytest.raises(TimeStepError, match="tether on body 0"):
        Simulation(scene, 0.5 / math.sqrt(K / m), engine="numpy")


def test_save_load_keeps_the_tethers_and_continues_bit_identically(tmp_path):
    scene, _, c = spring_scene()
    scene.add_body(regular_polygon(12, 0.5e-3), (3e-3, 0.0), angle=0.2)
    scene.add_tether(1, (3e-3, 0.0), 1e-6, 0.0, dofs=("phi",), angle=0.0)
    dt = OMEGA_DT / math.sqrt(K / scene.bodies[0].mass)
    whole = Simulation(scene, dt, engine="numpy", dt_check="ignore").run(steps=200)
    part = Simulation(scene, dt, engine="numpy", dt_check="ignore").run(steps=80)
    path = part.save(tmp_path / "state.npz")
    again = Simulation.load(path)
    kept = [(t.body, t.k, t.c, t.dofs) for t in again.scene.tethers]
    assert kept == [(0, K, c, ("y",)), (1, 1e-6, 0.0, ("phi",))]
    assert np.array_equal(again.scene.tethers[1].anchor, [3e-3, 0.0, 0.0])
    again.run(steps=120)
    assert np.array_equal(again.state.q, whole.state.q) and np.array_equal(again.state.qdot, whole.state.qdot)


def test_a_state_file_with_part_of_the_tethers_is_refused(tmp_path):
    from dempoly import StateFileError
    from dempoly.io import atomic_save_npz, read_npz

    scene, _, _ = spring_scene()
    path = Simulation(scene, 1e-5, engine="numpy", dt_check="ignore").save(tmp_path / "state.npz")
    header, arrays = read_npz(path)
    for name in ("format", "schema_version", "dempoly_version"):
        header.pop(name)
    del arrays["tether_dofs"]
    atomic_save_npz(tmp_path / "part.npz", arrays, header)
    with pytest.raises(StateFileError, match="incomplete"):
        Simulation.load(tmp_path / "part.npz")
    arrays["tether_dofs"] = np.array([[True, False, True]])  # a translation and the angle at once
    atomic_save_npz(tmp_path / "mixed.npz", arrays, header)
    with pytest.raises(StateFileError, match="mix the angle"):
        Simulation.load(tmp_path / "mixed.npz")


def test_a_spring_mounted_h1_rests_where_the_closed_form_says():
    """h1 with ``base_springs`` K (paper §3.1): the lowest row on vertical springs.

    Theory: at rest the springs carry everything, so Σ K (y_b − a_b) = −W, the mean displacement of the
    N row bodies is −W/(N K), W the weight of all bodies (the row's own included; the horizontal
    springs carry no vertical force). Tolerance: the relaxation stops with up to ε = 1e-9 m g d of
    kinetic energy per body (`HeapParams.relax_energy`); n bodies ringing on the row's springs with that
    energy (as much again potential) move the row's mean by a ≈ √(4 n ε m g d / (N K)), a/δ ≈
    √(4 ε d N K / (n m g)) = 7e-4 for base 10 (n = 22, N = 10, K = 1e4 N/m): 2e-3. Measured: 1.4e-5.
    """
    from dempoly.heaps import HeapParams, h1
    from dempoly.heaps.params import GRAVITY

    heap = h1(base=10, base_springs=1e4, relaxer="dynamic")
    sim, model = heap.sim, heap.sim.model
    assert heap.relaxation["reached"]
    vertical = model.tether_dofs[:, 1]
    rows = model.tether_body[vertical]
    assert len(rows) == 10 and not model.fixed.any() and not model.rotation[rows].any()
    weight = float(np.sum(model.mass)) * GRAVITY
    predicted = -weight / (len(rows) * 1e4)
    measured = float(np.mean(sim.state.q[rows, 1] - model.tether_anchor[vertical, 1]))
    assert abs(measured / predicted - 1.0) < 2e-3
    # the row is the floor: the heap is the 12 bodies above it, carried by the row's contacts
    summary = heap.summary()
    assert summary["n_particles"] == 12 and summary["base_springs_N_m"] == 1e4
    assert abs(summary["base_vertical_force_relative_error"]) < 1e-3
    # the label and the protocol key carry the springs: a resumed ensemble cannot mix the two floors
    rigid = HeapParams(kind="h1", base=10)
    assert heap.params.label == rigid.label + "-springs10000"
    assert heap.params.protocol_key != rigid.protocol_key


def test_base_springs_need_a_floor_of_grains_and_are_positive():
    from dempoly.heaps import HeapParams

    for fields in ({"kind": "h3", "base_springs": 1e4}, {"kind": "h1", "base_springs": 0.0},
                   {"kind": "h1", "base_springs": "1e4"}):  # fmt: skip
        with pytest.raises(InvalidParameterError, match="base_springs"):
            HeapParams(**fields)


def test_a_poured_heap_on_a_floor_of_grains_on_springs_builds():
    """h2 with ``base_springs``: the rough floor's grains are tethered, not fixed, and are the floor."""
    from dempoly.heaps import h2

    heap = h2(base=4, base_springs=1e4, max_relax_time=0.01)
    model = heap.sim.model
    floor = heap.floor
    assert not model.fixed.any() and floor.sum() == len(set(model.tether_body.tolist())) > 4
    assert not (floor & heap.particles).any() and heap.particles.any()
    assert heap.params.label.endswith("-springs10000")
    assert "springs of 10000 N/m" in heap.construction["floor"]


def test_a_spring_mounted_h1_resumes_bit_identically(tmp_path):
    """Stopped at its first relaxation checkpoint (as a kill would) and resumed, h1 on springs ends as the
    uninterrupted build: the checkpoint's state file keeps the tethers. A checkpoint of the rigid h1 is
    refused by the spring-mounted build (its parameters differ)."""
    from dempoly.heaps import Checkpoint, HeapParams, h1

    params = HeapParams(kind="h1", base=7, base_springs=1e4, max_relax_time=0.01)
    whole = h1(params)

    class Stop(Exception):
        pass

    class StopAt(Checkpoint):
        def save(self, sim, at, progress):
            super().save(sim, at, progress)
            raise Stop

    folder = tmp_path / "ck"
    with pytest.raises(Stop):
        h1(params, checkpoint=StopAt(folder, params, every_s=0.0))
    resumed = h1(params, checkpoint=Checkpoint(folder, params), resume=True)
    assert len(resumed.sim.scene.tethers) == 14
    assert resumed.sim.state.step == whole.sim.state.step
    assert np.array_equal(resumed.sim.state.q, whole.sim.state.q)
    assert np.array_equal(resumed.sim.state.qdot, whole.sim.state.qdot)
    rigid = params.replace(base_springs=None)
    with pytest.raises(InvalidParameterError, match="base_springs"):
        h1(params, checkpoint=Checkpoint(folder, rigid), resume=True)
