"""The tutorials run at their smoke size and say what they claim; the exercises' solutions are right.

Each tutorial asserts its own physics as it runs (with the tolerances it states); the tests below run it
with ``DEMPOLY_TUTORIAL_SIZE=smoke`` and check the headline numbers it returns in ``results`` once more,
plus its figures. Its cells run in order, the hidden ones (sizes, output folder, the ``results`` hook)
included; only the cell tagged ``solutions``, which runs the solutions for the page's dropdowns, is left
out: the solutions in ``tutorials/solutions/`` are imported here and each exercise checked.
"""

import importlib.util
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

TUTORIALS = Path(__file__).resolve().parents[1] / "tutorials"
SOLUTIONS = TUTORIALS / "solutions"


@pytest.fixture
def smoke(tmp_path, monkeypatch):
    monkeypatch.setenv("DEMPOLY_TUTORIAL_SIZE", "smoke")
    monkeypatch.setenv("DEMPOLY_TUTORIAL_OUT", str(tmp_path))
    monkeypatch.setenv("DEMPOLY_THREADS", "1")  # small scenes: threads only cost on a shared machine
    monkeypatch.chdir(tmp_path)
    yield tmp_path
    plt.close("all")


def cells(name: str) -> list[tuple[str, str]]:
    """The (header, source) of each cell of a jupytext percent script, in order."""
    parts = re.split(r"^(# %%.*)$", (TUTORIALS / f"{name}.py").read_text(), flags=re.M)
    return list(zip(parts[1::2], parts[2::2], strict=True))


def run(name: str) -> dict:
    """Run the tutorial's cells but the ``solutions`` one, as a script, and return its ``results``."""
    source = "".join(f"{header}\n{body}" for header, body in cells(name) if '"solutions"' not in header)
    namespace = {"__name__": "__main__", "__file__": str(TUTORIALS / f"{name}.py")}
    exec(compile(source, str(TUTORIALS / f"{name}.py"), "exec"), namespace)
    return namespace["results"]


def solution(name: str):
    spec = importlib.util.spec_from_file_location(f"solution_{name}", SOLUTIONS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def figure(out: Path, name: str) -> None:
    assert (out / name).stat().st_size > 10_000, name


NUMBERED = sorted(p.stem for p in TUTORIALS.glob("[01][0-9]_*.py"))


def test_tutorials_are_numbered_and_have_solutions():
    assert [n[:2] for n in NUMBERED] == [f"{k:02d}" for k in range(1, len(NUMBERED) + 1)]
    for name in NUMBERED:
        text = (TUTORIALS / f"{name}.py").read_text()
        assert text.startswith("# ---\n# jupyter:"), name  # a jupytext percent script
        assert "**Learning goals.**" in text and "## Exercises" in text, name
        assert (SOLUTIONS / f"{name}.py").exists(), name


@pytest.mark.parametrize("name", NUMBERED)
def test_every_exercise_has_a_mark_a_hint_and_its_solution(name):
    """Exercise k of a tutorial: a heading with a difficulty mark, a hint, and a solution dropdown that
    shows ``exercise_k`` of the solution module and its executed result; one function per exercise."""
    text = (TUTORIALS / f"{name}.py").read_text()
    number = int(name[:2])
    headings = re.findall(rf"^# ### Exercise {number}\.(\d): .+ (★+)$", text, flags=re.M)
    assert [int(k) for k, _ in headings] == list(range(1, len(headings) + 1)) and headings, name
    module = solution(name)
    assert not hasattr(module, f"exercise_{len(headings) + 1}"), name  # no solution without its exercise
    for k, _ in headings:
        assert hasattr(module, f"exercise_{k}"), (name, k)
        assert f":pyobject: exercise_{k}\n" in text and f"{{glue}} solution-{k}\n" in text, (name, k)
        if hasattr(module, f"figure_{k}"):
            # a figure, with an alt text (the image is otherwise named by its hash)
            assert f"{{glue:figure}} solution-{k}-figure\n# :alt: " in text, (name, k)
    assert text.count(":::{dropdown} Hint") == len(headings), name
    solutions_cells = [h for h, _ in cells(name) if '"solutions"' in h]
    assert len(solutions_cells) == 1 and "remove-cell" in solutions_cells[0], name
    # the plumbing is hidden on the page: the sizes' switch and the results hook sit in removed cells
    for header, body in cells(name):
        if "SMOKE = " in body or "results = {" in body:
            assert "remove-cell" in header, (name, body[:60])


# -- 1. polygons and their overlap
def test_01_polygons_overlap(smoke):
    r = run("01_polygons_overlap")
    assert r["area_error"] < 1e-10 and r["worst_area"] < 1e-8
    assert r["normal_tilt_deg"] > 0.5  # the chord normal is not the centre line
    figure(smoke, "01_overlap.png")


def test_01_solutions():
    s = solution("01_polygons_overlap")
    e1 = s.exercise_1()
    assert e1["area_difference"] < 1e-12 and e1["centroid_difference"] < 1e-15 and e1["normal_sum"] < 1e-12
    e2 = s.exercise_2()
    assert e2["flat"] < 1e-9 and e2["corner"] < 1e-6
    e3 = s.exercise_3()
    assert e3["compared"] >= 10 and e3["worst"] < 1e-9


# -- 2. one contact
def test_02_one_contact(smoke):
    r = run("02_one_contact")
    assert r["F_n"] > 0 and r["xi"] != 0
    assert 0.3 < r["restitution"] < 1.0  # damped, γ_n = 0.1 on 12-gons: e ≈ 0.65
    figure(smoke, "02_collision.png")


def test_02_solutions():
    s = solution("02_one_contact")
    for exercise in (s.exercise_1, s.exercise_2):
        e = exercise()
        assert e["simulated"] == pytest.approx(e["by_hand"], rel=1e-12)
    e3 = s.exercise_3()
    assert e3["torque"] != 0 and e3["torque"] == pytest.approx(e3["by_hand"], rel=1e-12)


# -- 3. collision time
def test_03_collision_time(smoke):
    r = run("03_collision_time")
    assert abs(r["flat"]) < 0.04 and abs(r["rounded"] + 0.2) < 0.04 and abs(r["corner"] + 1 / 3) < 0.04
    for _, e_sim, e_ode, _ in r["restitution"]:
        assert e_sim == pytest.approx(e_ode, abs=2e-3)
    figure(smoke, "03_collision_time.png")


def test_03_solutions():
    s = solution("03_collision_time")
    assert s.exercise_1()["exponent"] == pytest.approx(-1 / 3, abs=0.03)  # a 120° corner
    for gamma_n, e_sim, e_linear in s.exercise_2()["points"]:
        assert e_sim == pytest.approx(e_linear, abs=5e-3), gamma_n  # δ/s ≈ 0.3 %: nearly linear
    e3 = s.exercise_3()
    assert e3["e_clamped"] > e3["e_tensile"]  # no pull at the end: the body leaves faster


# -- 4. time integration
def test_04_time_integration(smoke):
    r = run("04_time_integration")
    assert r["orders"]["gear6"] > 4.7 and abs(r["orders"]["verlet"] - 2) < 0.1
    assert r["verlet_limit"] == pytest.approx(2.0, abs=1e-6)
    assert 0.2 < r["gear_limit"] < 0.5
    figure(smoke, "04_integrators.png")


def test_04_solutions():
    s = solution("04_time_integration")
    e1 = s.exercise_1()
    assert e1["matrix_mismatch"] < 1e-12  # our Gear matrix is dempoly's step
    assert e1["limit_3_20"] != pytest.approx(e1["limit_3_16"], rel=1e-3)
    e2 = s.exercise_2()
    assert e2["verlet"]["second_half"] < 1.5 * e2["verlet"]["first_half"]  # bounded
    assert e2["gear6"]["second_half"] > 1.5 * e2["gear6"]["first_half"]  # drifts
    assert s.exercise_3()["order"] == pytest.approx(1.0, abs=0.2)


# -- 5. friction
def test_05_friction(smoke):
    r = run("05_friction")
    assert r["a_measured"] == pytest.approx(r["a_theory"], rel=0.01)
    figure(smoke, "05_friction.png")


def test_05_solutions():
    s = solution("05_friction")
    for mu, measured, theory in s.exercise_1()["rows"]:
        assert measured == pytest.approx(theory, rel=0.02), mu
    e2 = s.exercise_2()
    assert e2["period"] == pytest.approx(e2["theory"], rel=0.03)
    e3 = s.exercise_3()
    assert not e3["tips_low"] and e3["tips_high"]


# -- 6. stacking
def test_06_stacking(smoke):
    r = run("06_stacking")
    assert r["needed_mu"] == pytest.approx(np.tan(np.pi / 6) / 2, rel=1e-12)
    assert r["drops"][0.5]["dempoly"] < 0.01 and r["drops"][0.0]["dempoly"] > 0.3
    assert r["drops"][0.5]["pymunk"] < 0.01 and r["drops"][0.0]["pymunk"] > 0.3
    figure(smoke, "06_pyramid.png")


def test_06_solutions():
    s = solution("06_stacking")
    e1 = s.exercise_1()
    # the exercise asks about the μ it names: the solution runs exactly those
    text = (TUTORIALS / "06_stacking.py").read_text()
    asked = re.search(r"Exercise 6\.1:.*?\n#\n# With 3 rows, μ = ([\d., and]+):", text, flags=re.S).group(1)
    assert sorted(e1) == sorted(float(v) for v in re.findall(r"\d+\.\d+", asked))
    # 0.1 falls; 0.2 stands although below the 0.29 of the frictionless statics; 0.4 stands
    assert e1[0.1] > 0.3 and e1[0.2] < 0.01 and e1[0.4] < 0.01
    e2 = s.exercise_2()
    assert e2["vertical_in_W"].sum() == pytest.approx(e2["statics_in_W"].sum(), rel=0.01)
    assert e2["vertical_in_W"][0] == pytest.approx(e2["vertical_in_W"][-1], rel=0.01)  # symmetric
    e3 = s.exercise_3()
    assert e3["floor"] == pytest.approx(e3["weight"], rel=5e-3)


# -- 7. settling packing
def test_07_settling_packing(smoke):
    r = run("07_settling_packing")
    assert r["residual"] < 0.01 and r["damping"] > 0 and r["friction"] > 0
    figure(smoke, "07_settling.png")


def test_07_solutions():
    s = solution("07_settling_packing")
    e1 = s.exercise_1()
    assert e1["error_half_dt"] < e1["error_dt"] < 0.01
    e2 = s.exercise_2()
    assert e2["friction"] == 0.0 and e2["damping"] > 0 and e2["error"] < 0.01
    e3 = s.exercise_3()
    assert e3["fz"].sum() == pytest.approx(e3["weight"], rel=0.03)


# -- 8. stress
def test_08_stress(smoke):
    r = run("08_stress")
    np.testing.assert_allclose(r["column_S_zz"], r["column_theory"], rtol=5e-3)
    assert 60 < r["phi"] < 120
    figure(smoke, "08_stress.png")


def test_08_solutions():
    s = solution("08_stress")
    e1 = s.exercise_1()
    np.testing.assert_allclose(e1["combined"], e1["whole"], rtol=1e-12, atol=1e-12)
    assert e1["S_zz_lower"] > e1["S_zz_upper"] > 0
    e2 = s.exercise_2()
    np.testing.assert_allclose(e2["torque_from_stress"], e2["torque"], rtol=1e-9, atol=1e-15)
    e3 = s.exercise_3()
    assert e3["sides"] != 0  # the side walls' friction does carry a part
    assert e3["floor"] + e3["sides"] == pytest.approx(e3["weight"], rel=1e-3)  # at rest


# -- 9. the heaps
def test_09_heaps(smoke):
    r = run("09_heaps")
    assert abs(r["weight_error"]) < 5e-3
    middle = len(r["phi"]) // 2
    assert r["phi"][middle] == pytest.approx(90.0, abs=1.0)
    figure(smoke, "09_h1.png")
    figure(smoke, "09_h1_stress.png")
    figure(smoke, "09_pour.png")
    # the committed paper-scale heaps: the random ones steeper than h1 (validation/paper/paper.md)
    assert r["paper_slopes"]["h2"] > r["paper_slopes"]["h3"] > r["paper_slopes"]["h1"]
    assert np.all(np.diff(r["pour_slopes"]) < 0)  # a faster pour, a flatter heap


def test_09_solutions():
    s = solution("09_heaps")
    change = s.exercise_1()["largest_change"]
    assert change[0.3] < 0.1 and change[0.6] < 0.1  # "did not change noticeably" (paper §3.1)
    for base, ratio in s.exercise_2()["ratio"].items():
        assert 0.5 < ratio < 1.0, base  # less than the column's weight: the flanks carry part
    e3 = s.exercise_3()
    assert e3["early"]["weight_error"] > 10 * e3["relaxed"]["weight_error"]
    assert e3["early"]["S_xz_asymmetry"] < 1e-9 and e3["relaxed"]["S_xz_asymmetry"] < 1e-9


# -- 10. speed
def test_10_speed(smoke):
    r = run("10_speed")
    assert r["timing"]["compiled"] < r["timing"]["reference"]
    figure(smoke, "10_speed.png")


def test_10_solutions():
    s = solution("10_speed")
    assert s.exercise_1()["identical"]
    assert any("pair_overlap" in name for name in s.exercise_2()["top"])
    assert s.exercise_3()["largest_difference_m"] < 1e-12


# -- 11. extending
def test_11_extending(smoke):
    r = run("11_extending")
    assert all(case["passed"] for case in r["protocol"])
    assert np.all(r["momentum_drift"] < 1e-12)
    figure(smoke, "11_extending.png")


def test_11_solutions():
    s = solution("11_extending")
    e1 = s.exercise_1()
    assert e1["t_c"] == pytest.approx(e1["theory"], rel=2e-3)
    np.testing.assert_allclose(s.exercise_2()["ratios"], 0.5, rtol=1e-9)
    assert s.exercise_3()["drift"] < 1e-12
