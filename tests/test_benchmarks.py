"""The benchmark command's sections run (at tiny sizes): speed is measured there, not here."""

from __future__ import annotations

import math

import pytest

from benchmarks import suite
from dempoly.engines import ENGINES


def test_the_profile_section_runs_for_every_engine():
    """`python -m benchmarks --only profile` stopped with an AttributeError (an old kernel signature)."""
    out = suite.profile_section(repeats=1, calls={"compiled": 1, "numpy": 1, "reference": 1}, base=4)
    assert set(out) == {e for e in ("reference", "numpy", "compiled") if e in ENGINES}
    for engine, r in out.items():
        assert r["candidate_pairs"] > 0, engine
        assert r["step_ms"] > 0.0 and math.isfinite(r["step_ms"]), engine
        assert all(v >= 0.0 for v in r["stages_ms"].values()), engine


@pytest.mark.skipif("compiled" not in ENGINES, reason="needs numba")
def test_the_command_writes_its_results(tmp_path):
    from benchmarks.__main__ import main

    assert (
        main(["--quick", "--only", "profile", "--out", str(tmp_path), "--machine", "smoke", "--lattice", "4"])
        == 0
    )
    assert (tmp_path / "smoke.json").exists() and (tmp_path / "smoke.md").exists()
