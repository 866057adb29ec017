"""The tutorials run and say what they claim."""

import importlib.util
from pathlib import Path

import pytest

TUTORIALS = Path(__file__).resolve().parents[1] / "tutorials"


def _load(name):
    spec = importlib.util.spec_from_file_location(name, TUTORIALS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_one_contact_tutorial(tmp_path):
    result = _load("01_one_contact").main(tmp_path)
    # the hand-computed elastic force equals the simulation's normal force (bodies at rest: no damping)
    assert result["fn_simulation"] == pytest.approx(result["fn_by_hand"], rel=1e-12)
    assert (tmp_path / "01_one_contact.png").stat().st_size > 10_000


def test_settling_tutorial_dissipates(tmp_path):
    result = _load("02_settling_packing").main(tmp_path, n=6, t_end=0.004)
    # the bodies fall (gravity's work becomes motion) and the contacts dissipate: no energy is created
    assert result["kinetic_peak"] > 0
    assert result["mechanical_end"] < result["mechanical_start"]
    assert (tmp_path / "02_packing.png").exists() and (tmp_path / "02_energy.png").exists()
