"""The contact law against hand calculations (paper §2.1–2.2, docs/design.md §4)."""

import numpy as np
import pytest

from dempoly.contact import (
    ContactParams,
    characteristic_length,
    damping_force,
    elastic_force,
    pair_force,
    reduced_mass,
    relative_velocity,
    tangential_spring,
    wall_characteristic_length,
)
from dempoly.errors import InvalidParameterError


def test_characteristic_lengths():
    assert characteristic_length(1.0, 3.0, reduced=False) == 8.0
    assert characteristic_length(1.0, 3.0, reduced=True) == 3.0
    # equal arms: the reduced length is half the paper's
    assert characteristic_length(2.0, 2.0, True) == 0.5 * characteristic_length(2.0, 2.0, False)
    assert wall_characteristic_length(0.25) == 1.0


def test_reduced_mass_with_fixed_partner():
    assert reduced_mass(2.0, 2.0) == 1.0
    assert reduced_mass(3.0, np.inf) == 3.0


def test_relative_velocity_includes_rotation():
    # i at rest spinning with ω = 2 about its centre, force point 1 m to its right:
    # ω × r = 2·(0, 1) = (0, 2); j still → u = −(0, 2)
    ux, uy = relative_velocity(0, 0, 2.0, 1.0, 0.0, 0, 0, 0, 0, 0)
    assert (ux, uy) == (0.0, -2.0)
    ux, uy = relative_velocity(1.0, 0.0, 0.0, 0.0, 0.0, 3.0, 1.0, -1.0, 0.0, 2.0)
    assert (ux, uy) == (3.0 + 2.0 - 1.0, 1.0)


def test_elastic_and_damping():
    assert elastic_force(2e-12, 2e-3, 1e7) == pytest.approx(1e-2)
    # approaching (u_n < 0) gives a repulsive damping force
    assert damping_force(-1.0, 4.0, 1e6, 0.1) == pytest.approx(0.1 * 2000.0)


def test_tangential_spring_caps_at_coulomb():
    xi = tangential_spring(0.0, 1.0, 1e-3, 0.1, 1e4, 0.5, 1.0)
    assert xi == pytest.approx(-0.5)  # −k_t Y u_t dt = −1 is capped at μ F_n = 0.5
    xi = tangential_spring(0.2, 1.0, 1e-4, 0.1, 1e4, 0.5, 1.0)
    assert xi == pytest.approx(0.2 - 0.1)
    assert tangential_spring(0.3, 0.0, 1e-4, 0.1, 1e4, 0.5, -2.0) == 0.0  # tensile F_n: no friction


def _hand_case():
    """Two 2 m squares, j to the right of i by 1.9 m: overlap strip 0.1 × 2 m at x = 0.95."""
    Y, gamma, mu, k_t, dt = 1e3, 0.1, 0.5, 0.1, 1e-3
    mi, mj = 4.0, 12.0
    vj = (-1.0, 0.5)
    area, p, n = 0.2, (0.95, 0.3), (1.0, 0.0)
    args = (area, *p, *n, 0.0, 0.0, 0.0, 0.0, 0.0, 1.9, 0.0, *vj, 0.0, reduced_mass(mi, mj), 0.0, dt)
    return args, (Y, gamma, mu, k_t)


def test_pair_force_against_hand_calculation():
    args, (Y, gamma, mu, k_t) = _hand_case()
    fx, fy, ti, tj, fn, xi = pair_force(*args, Y, gamma, mu, k_t, False, True, False, True)
    ri = np.hypot(0.95, 0.3)
    rj = np.hypot(0.95, 0.3)
    l = 2 * (ri + rj)
    fe = Y * 0.2 / l
    fv = gamma * np.sqrt(Y * 3.0) * 1.0  # m_red = 3 kg, u_n = −1 m/s
    assert fn == pytest.approx(fe + fv, rel=1e-14)
    # u_t = +0.5 along t = (0, 1): ξ = −k_t Y u_t dt = −0.05 N, well below μ F_n
    assert xi == pytest.approx(-0.05, rel=1e-14)
    assert (fx, fy) == pytest.approx((fe + fv, -0.05), rel=1e-14)
    # τ_i = r_i × (−F) with r_i = (0.95, 0.3); τ_j = r_j × F with r_j = (−0.95, 0.3)
    assert ti == pytest.approx(-(0.95 * -0.05 - 0.3 * (fe + fv)), rel=1e-14)
    assert tj == pytest.approx(-0.95 * -0.05 - 0.3 * (fe + fv), rel=1e-14)


def test_tensile_clamp_and_reduced_length():
    args, (Y, gamma, mu, k_t) = _hand_case()
    args = list(args)
    args[12] = 100.0  # v_jx: j moves away fast, so damping pulls
    fn_free = pair_force(*args, Y, gamma, mu, k_t, False, True, False, True)[4]
    fn_clamped = pair_force(*args, Y, gamma, mu, k_t, False, False, False, True)[4]
    assert fn_free < 0 and fn_clamped == 0.0
    args = list(_hand_case()[0])
    paper = pair_force(*args, Y, 0.0, 0.0, k_t, False, True, False, False)[4]
    reduced = pair_force(*args, Y, 0.0, 0.0, k_t, True, True, False, False)[4]
    assert reduced == pytest.approx(2 * paper, rel=1e-14)  # equal arms: l halves


def test_wall_contact_uses_4_ri_and_only_i():
    # i above a floor, force point 0.5 m below its centre, normal from i into the wall (down)
    # a wall at rest: pivot, velocity and rotation rate zero (a wall's size never enters)
    out = pair_force(1e-2, 0.0, -0.5, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0, 0, 0, 0, 0, 2.0, 0.0, 1e-3,
                     1e3, 0.0, 0.0, 0.1, False, True, True, False)  # fmt: skip
    fx, fy, ti, tj, fn, xi = out
    assert fn == pytest.approx(1e3 * 1e-2 / 2.0)
    assert (fx, fy) == pytest.approx((0.0, -fn))  # force on the wall; i gets +fn upwards
    assert ti == pytest.approx(0.0) and tj == 0.0


@pytest.mark.parametrize(
    "pivot, velocity, omega, u_n",
    [
        ((0.0, 0.0), (0.0, 1.0), 0.0, -1.0),  # the floor rises at 1 m/s: approaching
        ((3.0, -0.5), (0.0, 0.0), 2.0, 6.0),  # turning about a point 3 m to the right: S moves down at 6 m/s
    ],
    ids=["translating", "rotating"],
)
def test_a_moving_wall_s_velocity_at_the_force_point_enters_the_damping(pivot, velocity, omega, u_n):
    Y, gamma, m = 1e3, 0.1, 2.0
    at_rest_i = (0.0, 0.0, 0.0, 0.0, 0.0)
    out = pair_force(1e-2, 0.0, -0.5, 0.0, -1.0, *at_rest_i, *pivot, *velocity, omega, m, 0.0, 1e-3,
                     Y, gamma, 0.0, 0.1, False, True, True, False)  # fmt: skip
    assert out[4] == pytest.approx(Y * 1e-2 / 2.0 - gamma * np.sqrt(Y * m) * u_n, rel=1e-14)


def test_arrays_equal_scalars():
    rng = np.random.default_rng(3)
    k = 7
    cols = [rng.normal(size=k) for _ in range(15)]
    cols[0] = np.abs(cols[0])
    m_red = rng.uniform(1, 2, k)
    xi = rng.normal(size=k)
    vec = pair_force(*cols, m_red, xi, 1e-3, 1e3, 0.1, 0.4, 0.1, False, True, False, True)
    for r in range(k):
        one = pair_force(
            *[c[r] for c in cols], m_red[r], xi[r], 1e-3, 1e3, 0.1, 0.4, 0.1, False, True, False, True
        )
        for a, b in zip(vec, one, strict=True):
            assert a[r] == b


@pytest.mark.parametrize(
    ("field", "value", "text"),
    [
        ("Y", -1.0, "Y = -1.0"),
        ("Y", float("nan"), "finite"),
        ("gamma_n", -0.1, "gamma_n"),
        ("mu", -0.3, "mu"),
        ("k_t", -1, "k_t"),
        ("length", "short", "length"),
        ("tensile", "yes", "tensile"),
        ("Y", "1e7", "number"),
    ],
)
def test_params_name_the_bad_field(field, value, text):
    with pytest.raises(InvalidParameterError, match=text):
        ContactParams(**{field: value})


def test_params_defaults_are_the_papers():
    p = ContactParams()
    assert (p.Y, p.gamma_n, p.mu, p.k_t, p.length, p.tensile) == (1e7, 0.1, 0.0, 0.1, "paper", True)
    assert not p.friction and ContactParams(mu=0.3).friction
