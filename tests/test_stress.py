"""Stress (docs/design.md §6): signs, lever arms, averaging, principal axes, floor forces by hand."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dempoly import ContactParams, Scene, Simulation
from dempoly.stress import (
    base_profile,
    bin_centres,
    contact_stress_sums,
    floor_forces,
    particle_stress,
    principal_angle,
)

A = 1e-3  # side of the test squares (m)
DELTA = 2e-6  # how deep each square is pressed into each plate (m)
Y = 1e7


def square(side=A):
    h = side / 2
    return [(-h, -h), (h, -h), (h, h), (-h, h)]


def squeezed_row(n=3, gap=2e-3):
    """n squares side by side, each pressed DELTA deep into a floor and a ceiling wall, no gravity.

    Every square then carries the same two contacts: area A·DELTA at the middle of its top and bottom
    faces, lever arm |r| = (A − DELTA)/2, wall length l = 4|r| (docs/design.md §4), F = Y·A·DELTA/l.
    """
    scene = Scene(gravity=(0.0, 0.0), params=ContactParams(Y=Y, gamma_n=0.0))
    width = n * gap + 2e-3
    top = A - 2 * DELTA  # the square spans z ∈ [−DELTA, A − DELTA]: DELTA into each plate
    scene.add_wall([(-width, -1e-3), (width, -1e-3), (width, 0.0), (-width, 0.0)])
    scene.add_wall([(-width, top), (width, top), (width, top + 1e-3), (-width, top + 1e-3)])
    xs = (np.arange(n) - (n - 1) / 2) * gap
    for x in xs:
        scene.add_body(square(), (x, A / 2 - DELTA))
    return Simulation(scene, dt=1e-7, dt_check="ignore"), xs


def squeezed_force():
    lever = (A - DELTA) / 2
    return Y * A * DELTA / (4 * lever), lever


def test_squeezed_particle_has_positive_vertical_compression():
    sim, _ = squeezed_row(n=1)
    force, lever = squeezed_force()
    sigma = particle_stress(sim)[0]
    # σ = Σ r ⊗ f / A_p: two contacts, r_z = ±lever, f_z = ∓F (the plates push inwards)
    expected_zz = -2 * lever * force / A**2
    assert sigma[1, 1] == pytest.approx(expected_zz, rel=1e-9)
    assert sigma[1, 1] < 0  # tension-positive σ is negative under compression ...
    assert abs(sigma[0, 0]) < 1e-9 * abs(expected_zz)
    assert abs(sigma[0, 1]) < 1e-9 * abs(expected_zz) and abs(sigma[1, 0]) < 1e-9 * abs(expected_zz)
    profile = base_profile(sim, half_width=1e-3, bin_width=2e-3, floor_level=0.0, band_height=1e-3)
    centre = profile.x.size // 2
    assert profile.S_zz[centre] == pytest.approx(-expected_zz, rel=1e-9)  # ... and S_zz = −σ_zz > 0
    assert profile.S_zz[centre] > 0
    assert profile.phi_deg[centre] == pytest.approx(90.0)  # vertical major axis


def test_stress_divides_by_the_volume_area_times_thickness():
    """The elastic force Y·A/l does not depend on the thickness t, so the same overlap in a scene
    of thickness t gives σ larger by 1/t (under gravity the forces scale with t and σ does not)."""
    sim, _ = squeezed_row(n=1)
    thin = Scene(gravity=(0.0, 0.0), params=sim.scene.params, thickness=0.01)
    for wall in sim.scene.walls:
        thin.add_wall(wall)
    thin.add_body(square(), (0.0, A / 2 - DELTA))
    sim_thin = Simulation(thin, dt=1e-7, dt_check="ignore")
    ratio = particle_stress(sim_thin)[0, 1, 1] / particle_stress(sim)[0, 1, 1]
    assert ratio == pytest.approx(100.0, rel=1e-12)


def test_contact_sums_by_hand():
    centres = np.array([[0.0, 0.0], [1.0, 0.0]])
    # one contact between 0 and 1 at (0.5, 0.1), force on 1 = (2, 3); one wall contact of body 0
    i = np.array([0, 0])
    j = np.array([1, -1])
    point = np.array([[0.5, 0.1], [0.0, -0.5]])
    force = np.array([[2.0, 3.0], [0.0, -4.0]])  # the wall contact: force on the wall; body 0 gets +4 up
    sums = contact_stress_sums(centres, i, j, point, force, 2)
    r0 = np.array([0.5, 0.1])
    r1 = np.array([-0.5, 0.1])
    expected0 = np.outer(r0, -force[0]) + np.outer([0.0, -0.5], -force[1])
    expected1 = np.outer(r1, force[0])
    assert np.allclose(sums[0], expected0, rtol=0, atol=1e-15)
    assert np.allclose(sums[1], expected1, rtol=0, atol=1e-15)
    # the off-centre contact makes σ of body 1 non-symmetric: r_x f_z ≠ r_z f_x
    assert sums[1, 0, 1] != sums[1, 1, 0]


def test_profile_averages_by_area_and_bins_symmetrically():
    sim, xs = squeezed_row(n=3, gap=2e-3)
    force, lever = squeezed_force()
    profile = base_profile(
        sim, half_width=5e-3, bin_width=2e-3, floor_level=0.0, band_height=1e-3, floor_walls=[0]
    )
    assert np.allclose(profile.x, [-4e-3, -2e-3, 0.0, 2e-3, 4e-3])
    assert profile.n_particles.tolist() == [0, 1, 1, 1, 0]
    filled = profile.n_particles > 0
    assert np.allclose(profile.S_zz[filled], 2 * lever * force / A**2, rtol=1e-9)
    assert np.all(np.isnan(profile.S_zz[~filled]))
    # each square presses the floor (wall 0) with F: the floor pushes back up with F in its bin;
    # counting the ceiling (wall 1) too, its push down cancels it
    assert np.allclose(profile.floor_fz[filled], force, rtol=1e-9)
    _, both = floor_forces(sim)
    assert abs(both[:, 1].sum()) < 1e-9 * force
    assert np.allclose(profile.floor_fx, 0.0, atol=1e-12 * force)
    # a band that starts above the centres holds nobody
    empty = base_profile(sim, half_width=3e-3, bin_width=2e-3, floor_level=A, band_height=1e-3)
    assert empty.n_particles.sum() == 0


def test_floor_forces_sign_for_fixed_bodies_either_side():
    # a square resting (pressed) on a fixed square: once with the fixed one first, once second
    for fixed_first in (True, False):
        scene = Scene(gravity=(0.0, 0.0), params=ContactParams(Y=Y, gamma_n=0.0))
        bodies = [((0.0, -A / 2), True), ((0.0, A / 2 - DELTA), False)]
        for position, fixed in bodies if fixed_first else bodies[::-1]:
            scene.add_body(square(), position, fixed=fixed)
        sim = Simulation(scene, dt=1e-7, dt_check="ignore")
        x, f = floor_forces(sim)
        assert f.shape == (1, 2)
        assert f[0, 1] > 0  # the floor pushes the upper square up
        assert abs(f[0, 0]) < 1e-9 * f[0, 1]
        assert x[0] == pytest.approx(0.0, abs=1e-12)


def test_bin_centres_cover_and_are_symmetric():
    x = bin_centres(5.0, 2.0)
    assert np.allclose(x, -x[::-1])
    assert 0.0 in x
    assert x[-1] + 1.0 >= 5.0
    with pytest.raises(ValueError):
        bin_centres(1.0, 0.0)


@settings(max_examples=60, deadline=None)
@given(
    st.floats(0.1, 10.0),
    st.floats(0.0, 0.95),
    st.floats(-89.0, 89.0),
)
def test_principal_angle_of_a_rotated_tensor(major, ratio, angle_deg):
    """R(θ)·diag(major, minor)·R(θ)ᵀ has its major axis at θ (mod 180°)."""
    theta = math.radians(angle_deg)
    c, s = math.cos(theta), math.sin(theta)
    rot = np.array([[c, -s], [s, c]])
    tensor = rot @ np.diag([major, ratio * major]) @ rot.T
    phi = float(principal_angle(tensor[0, 0], tensor[1, 1], tensor[0, 1]))
    difference = (phi - angle_deg + 90.0) % 180.0 - 90.0
    assert abs(difference) < 1e-6
    assert 0.0 <= phi < 180.0


def test_principal_angle_special_cases():
    assert principal_angle(1.0, 2.0, 0.0) == pytest.approx(90.0)
    assert principal_angle(2.0, 1.0, 0.0) == pytest.approx(0.0)
    assert principal_angle(1.0, 1.0, 1.0) == pytest.approx(45.0)
    assert principal_angle(1.0, 1.0, -1.0) == pytest.approx(135.0)
