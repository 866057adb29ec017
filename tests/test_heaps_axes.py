"""φ is an axis (modulo 180°): its mean over seeds and its differences (docs/design.md §7)."""

import math

import numpy as np
import pytest

from dempoly.figures.heap_plots import average_profiles, continuous_axis
from dempoly.stress import BaseProfile, axis_difference, axis_mean, principal_angle


def _profile(phi_deg: float, major: float = 3.0, minor: float = 1.0) -> BaseProfile:
    """One bin whose stress has principal values ``major``, ``minor`` (Pa), the major axis at ``phi_deg``."""
    c, s = math.cos(math.radians(phi_deg)), math.sin(math.radians(phi_deg))
    rotation = np.array([[c, -s], [s, c]])
    S = rotation @ np.diag([major, minor]) @ rotation.T  # [[S_xx, S_xz], [S_xz, S_zz]]
    one = lambda v: np.array([v])  # noqa: E731
    return BaseProfile(
        x=one(0.0), bin_width=1e-3, band=(0.0, 1e-3), S_zz=one(S[1, 1]), S_xz=one(S[0, 1]), S_xx=one(S[0, 0]),
        antisymmetric=one(0.0), phi_deg=one(principal_angle(S[0, 0], S[1, 1], S[0, 1])), n_particles=one(4),
        floor_fz=one(0.0), floor_fx=one(0.0),
    )  # fmt: skip


def test_two_seeds_at_16_9_and_174_3_have_the_mean_axis_5_6():
    # closed form: 174.3° is the axis −5.7°, so the two axes are symmetric about (16.9 − 5.7)/2 = 5.6°
    expected = (16.9 + 174.3 - 180.0) / 2.0
    mean, spread = axis_mean([16.9, 174.3])
    assert float(mean) == pytest.approx(expected, abs=1e-9)
    # each is 11.3° from the mean: R = cos(2·11.3°), spread ½√(−2 ln R)
    half = (16.9 - expected) * math.pi / 180.0
    assert float(spread) == pytest.approx(0.5 * math.degrees(math.sqrt(-2.0 * math.log(math.cos(2 * half)))))
    # the ensemble's φ: from the seed-mean stress tensor, and the doubled-angle mean beside it
    avg = average_profiles([_profile(16.9), _profile(174.3)])
    assert avg["phi_deg"]["mean"][0] == pytest.approx(expected, abs=1e-9)
    assert avg["phi_deg"]["axis_mean"][0] == pytest.approx(expected, abs=1e-9)
    assert abs(axis_difference(avg["phi_deg"]["mean"][0], 95.6)) > 89.0  # not the plain mean


def test_axis_difference_is_taken_modulo_180_degrees():
    assert float(axis_difference(174.3, 16.9)) == pytest.approx(-22.6)
    assert float(axis_difference(16.9, 174.3)) == pytest.approx(22.6)
    assert float(axis_difference(90.0, 0.0)) == pytest.approx(-90.0)  # perpendicular: [−90°, 90°)
    assert float(axis_difference(359.0, 1.0)) == pytest.approx(-2.0)


def test_axis_spread_of_nearby_axes_is_their_standard_deviation():
    # axes a few degrees apart: ½√(−2 ln R) → the ordinary standard deviation (divisor n) as the spread → 0
    phi = np.array([88.0, 90.0, 92.0, 178.5, 1.5, 0.0])
    mean, spread = axis_mean(phi.reshape(2, 3).T, axis=0)
    assert mean == pytest.approx([90.0, 0.0], abs=1e-9)
    assert spread == pytest.approx([np.std([-2.0, 0.0, 2.0]), np.std([-1.5, 1.5, 0.0])], rel=2e-3)
    # empty bins are left out; none finite: NaN
    mean, _ = axis_mean(np.array([[10.0, np.nan], [170.0, np.nan]]), axis=0)
    assert mean[0] == pytest.approx(0.0, abs=1e-9) and np.isnan(mean[1])


def test_continuous_axis_draws_one_axis_without_jumps():
    drawn = continuous_axis(np.array([170.0, 178.0, 3.0, np.nan, 10.0]))
    # continuous: 170, 178, 183, 190; its median 180.5 brought into [0°, 180°) by −180°
    assert drawn[[0, 1, 2, 4]] == pytest.approx([-10.0, -2.0, 3.0, 10.0])
    assert np.isnan(drawn[3])
    assert np.all(np.abs(axis_difference(drawn[[0, 1, 2, 4]], [170.0, 178.0, 3.0, 10.0])) < 1e-9)
