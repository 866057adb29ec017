"""Grain sets, Luding's disorder, the impact speed, rain and the protocol guard (issue 19)."""

import json
import math

import numpy as np
import pytest

from dempoly import InvalidParameterError, ProtocolMismatchError, Scene, Simulation
from dempoly.geometry import polygon_area
from dempoly.heaps import HeapParams, grains, heap_dt, run_jobs, sources
from dempoly.heaps.params import CIRCUMRADIUS, GRAVITY, SPACING, particle


@pytest.mark.parametrize("name", grains.GRAIN_SETS)
def test_grains_are_drawn_from_the_generator(name):
    a = [grains.draw(name, np.random.default_rng(7), CIRCUMRADIUS) for _ in range(3)]
    b = [grains.draw(name, np.random.default_rng(7), CIRCUMRADIUS) for _ in range(3)]
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


def test_the_12_gon_is_todays_particle_with_the_same_draws():
    rng_a, rng_b = np.random.default_rng(3), np.random.default_rng(3)
    drawn = grains.draw("12-gon", rng_a, CIRCUMRADIUS)
    assert np.array_equal(drawn, particle(rng_b.uniform(0, 2 * math.pi / 12)))
    assert rng_a.random() == rng_b.random()  # the same numbers consumed


def test_disperse_12_gons_have_radii_in_range_and_area_3_r_squared():
    rng = np.random.default_rng(1)
    for _ in range(50):
        v = grains.draw("12-gon-disperse", rng, CIRCUMRADIUS)
        r = np.hypot(*v.T)
        assert np.allclose(r, r[0]) and 0.8 * CIRCUMRADIUS <= r[0] <= CIRCUMRADIUS
        assert polygon_area(v) == pytest.approx(3.0 * r[0] ** 2, rel=1e-12)  # ½·12·r²·sin 30°


def test_irregular_grains_after_matuttis_and_chen():
    rng = np.random.default_rng(2)
    corners = set()
    for _ in range(200):
        v = grains.draw("irregular", rng, CIRCUMRADIUS)
        k = len(v)
        corners.add(k)
        # the corners lie on an ellipse turned by some angle: its semi-axes from the quadratic form
        # x·M·x = 1 through the corners, M = R diag(1/a², 1/b²) Rᵀ (three unknowns, k ≥ 5 points)
        design = np.column_stack((v[:, 0] ** 2, 2 * v[:, 0] * v[:, 1], v[:, 1] ** 2))
        m, *_ = np.linalg.lstsq(design, np.ones(k), rcond=None)
        assert design @ m == pytest.approx(np.ones(k), abs=1e-9)
        axes = 1.0 / np.sqrt(np.linalg.eigvalsh([[m[0], m[1]], [m[1], m[2]]]))
        assert np.all(axes >= 0.8 * CIRCUMRADIUS * (1 - 1e-9)) and np.all(axes <= CIRCUMRADIUS * (1 + 1e-9))
        # equal parametric angles: the affine image of a regular k-gon, area a·b·(k/2)·sin(2π/k)
        assert polygon_area(v) == pytest.approx(np.prod(axes) * k / 2 * math.sin(2 * math.pi / k), rel=1e-9)
    assert corners == {5, 6, 7, 8}


def test_mass_and_inertia_come_from_each_polygon():
    rng = np.random.default_rng(4)
    scene = Scene()
    shapes = [grains.draw("irregular", rng, CIRCUMRADIUS) for _ in range(4)]
    for k, v in enumerate(shapes):
        scene.add_body(v, (3 * k * SPACING, 0.0), density=5000.0)
    sim = Simulation(scene, 1e-6, engine="numpy")
    areas = np.array([polygon_area(v) for v in shapes])
    assert sim.model.mass == pytest.approx(5000.0 * areas * scene.thickness, rel=1e-12)
    assert len(set(np.round(sim.model.inertia / sim.model.mass, 15))) == 4  # each its own shape


def test_dt_from_the_stiffest_lightest_grain():
    p = HeapParams(kind="h2")
    assert p.time_step() == heap_dt(p.contact)  # the 12-gon: as before
    disperse = p.replace(grains="12-gon-disperse").time_step()
    irregular = p.replace(grains="irregular").time_step()
    # `collision_time`'s bound takes the longest face (the 1.0 R grain's), the smallest inradius (× 0.8)
    # and the smallest mass (× 0.64): k = Y s/l × 1/0.8, t_c = π √(m/k) × √(0.64 · 0.8)
    assert disperse == pytest.approx(math.sqrt(0.64 * 0.8) * p.time_step(), rel=1e-12)
    assert irregular < disperse  # longer faces, smaller inradius and mass: a stiffer contact


def test_luding_disorder_scales_sizes_within_half_r():
    s = grains.disorder_scales(np.random.default_rng(0), 10_000, 1 / 30)
    assert s.min() >= 1 - 1 / 60 and s.max() <= 1 + 1 / 60
    assert s.min() < 1 - 0.99 / 60 and s.max() > 1 + 0.99 / 60  # the whole range is used
    rng = np.random.default_rng(0)
    assert np.array_equal(grains.disorder_scales(rng, 5, 0.0), np.ones(5))
    assert rng.random() == np.random.default_rng(0).random()  # r = 0 draws nothing


def test_source_height_follows_from_the_impact_speed():
    p = HeapParams(kind="h2", impact_speed=1.2, drop_speed=0.2)
    # v² = v0² + 2 g (clearance − 1) d
    assert p.source_clearance() == pytest.approx(1 + (1.2**2 - 0.2**2) / (2 * GRAVITY * SPACING))
    assert p.nominal_impact_speed() == pytest.approx(1.2)
    assert HeapParams(kind="h2").nominal_impact_speed() == pytest.approx(
        math.sqrt(0.04 + 2 * GRAVITY * 7 * SPACING)
    )
    # a grain dropped that high above a fixed one meets it, face to face, at that speed (free fall)
    slow = HeapParams(kind="h2", impact_speed=0.6, drop_speed=0.2)
    scene = Scene()
    scene.add_body(particle(), (0.0, 0.0), fixed=True)
    falling = scene.add_body(particle(), (0.0, slow.source_clearance() * SPACING), velocity=(0.0, -0.2))
    dt = 1e-5  # t_c/12 of the 12-gons; a free fall is integrated exactly by Gear whatever the step
    sim = Simulation(scene, dt, engine="numpy")
    while not len(sim.contacts()["i"]):
        speed = -sim.state.velocity[falling, 1]
        sim.run(steps=1, progress=False)
    # the step before the first contact: within one step (g·dt) of the closed form
    assert speed == pytest.approx(0.6, abs=GRAVITY * dt)


@pytest.mark.parametrize(
    "field, value",
    [("grains", "sand"), ("grains", "irregular"), ("disorder", 0.5), ("protocol", "rain"),
     ("impact_speed", 0.1)],
)  # fmt: skip
def test_bad_grains_and_protocols_are_named(field, value):
    kind = "h2" if field in ("disorder", "impact_speed") else "h1"
    if field == "grains" and value == "sand":
        kind = "h2"
    with pytest.raises(InvalidParameterError, match=f"HeapParams.{field}"):
        HeapParams(kind=kind, **{field: value})


def test_labels_name_grains_disorder_protocol_and_speed():
    assert HeapParams(kind="h2").label == "h2-base16-mu0.6-seed0"  # the default: as before
    label = HeapParams(kind="h2", grains="irregular", protocol="rain", impact_speed=1.0).label
    assert label == "h2-base16-mu0.6-seed0-irregular-rain-v1"
    assert HeapParams(kind="h1", disorder=1 / 30).label == "h1-base16-mu0-seed0-r0.03333"


def test_rain_drops_over_the_base_above_the_local_surface():
    p = HeapParams(kind="h3", base=10, protocol="rain")
    scene = Scene()
    scene.add_wall([(-0.02, -SPACING), (0.02, -SPACING), (0.02, 0.0), (-0.02, 0.0)])
    scene.add_body(particle(), (0.0, 2.5 * SPACING))  # a grain at rest (not run) at x = 0, 2.5 d up
    sim = Simulation(scene, 1e-6, engine="numpy")
    rng = np.random.default_rng(5)
    loop: dict = {}
    xs, above_grain = [], 0
    for _ in range(400):
        source = sources.after_drop(p, rng, sim, np.zeros(2), loop, 0.0)
        xs.append(source[0])
        # the local surface: that grain's centre within a circumradius of x, else a grain on the floor
        surface = 2.5 * SPACING if abs(source[0]) < CIRCUMRADIUS else 0.5 * SPACING
        above_grain += abs(source[0]) < CIRCUMRADIUS
        assert source[1] == pytest.approx(surface + p.source_clearance() * SPACING)
    assert above_grain > 0
    assert max(np.abs(xs)) <= 0.5 * p.base * SPACING and np.ptp(xs) > 0.9 * p.base * SPACING
    assert loop["next_drop_s"] == pytest.approx(p.pour_interval())  # one drop per interval at most
    assert not sources.ready(p, sim, np.array([5 * SPACING, 5 * SPACING]), loop)  # too soon
    assert sources.ready(p, sim, np.array([5 * SPACING, 5 * SPACING]), {})


def test_resume_refuses_a_folder_of_another_protocol(tmp_path):
    other = HeapParams(kind="h2", base=6, grains="irregular")
    (tmp_path / other.label).mkdir()
    (tmp_path / other.label / "summary.json").write_text(json.dumps({"parameters": other.to_dict()}))
    jobs = [HeapParams(kind="h2", base=6)]
    with pytest.raises(ProtocolMismatchError, match="mix two protocols"):
        run_jobs(jobs, tmp_path, resume=True, use_dask=False, report=None)


@pytest.mark.parametrize(
    "argv, field",
    [(["h1", "--grains", "irregular"], "grains"), (["h2", "--disorder", "0.01"], "disorder"),
     (["h1", "--impact-speed", "1.0"], "impact_speed"), (["h2", "--impact-speed", "0.1"], "impact_speed")],
)  # fmt: skip
def test_heap_command_refuses_an_option_the_kind_does_not_take(argv, field, tmp_path, capsys):
    from dempoly.cli import main

    assert main(["heap", *argv, "--out", str(tmp_path)]) == 2
    assert f"HeapParams.{field}" in capsys.readouterr().err


def test_rain_with_irregular_grains_resumes_bit_identical(tmp_path):
    """Rain keeps its next source and the time of its next drop in the checkpoint: stopped mid-pour
    (at the first checkpoint after the third drop) and resumed, it is the uninterrupted heap, bit for bit."""
    from dempoly.heaps import Checkpoint, h3

    params = HeapParams(kind="h3", base=6, seed=2, protocol="rain", grains="irregular", max_particles=8,
                        max_relax_time=0.005)  # fmt: skip

    class Stop(Exception):
        pass

    class StopAt(Checkpoint):
        def save(self, sim, at, progress):
            path = super().save(sim, at, progress)
            if at == "pour" and progress["dropped"] == 3:
                raise Stop
            return path

    whole = h3(params)
    with pytest.raises(Stop):
        h3(params, checkpoint=StopAt(tmp_path / "ck", params, every_s=0.0))
    saved = json.loads((tmp_path / "ck" / "checkpoint.json").read_text())["progress"]
    assert saved["dropped"] == 3 and saved["next_drop_s"] > 0
    resumed = h3(params, checkpoint=Checkpoint(tmp_path / "ck", params), resume=True)
    assert resumed.sim.state.step == whole.sim.state.step
    assert np.array_equal(resumed.sim.state.q, whole.sim.state.q)
    assert np.array_equal(resumed.sim.state.qdot, whole.sim.state.qdot)
    assert whole.construction["protocol"] == "rain" and whole.construction["dropped"] == 8
