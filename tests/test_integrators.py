"""Gear6 and Verlet on harmonic oscillators with closed-form solutions."""

import numpy as np
import pytest

from dempoly.errors import InvalidParameterError
from dempoly.integrators import Gear6, Verlet, get_integrator


def _run(integ, dt, t_end, gamma=0.0):
    def accel(q, v):
        return -q - gamma * v

    q, v = np.array([1.0]), np.array([0.0])
    extra = integ.init(q, v, accel, dt)
    for _ in range(int(round(t_end / dt))):
        q, v, extra = integ.step(q, v, extra, accel, dt)
    return q[0], v[0]


def _orders(integ, gamma=0.0, t_end=3.0):
    eta = gamma / 2
    wd = np.sqrt(1 - eta**2)
    exact = np.exp(-eta * t_end) * (np.cos(wd * t_end) + eta / wd * np.sin(wd * t_end))
    dts = t_end / np.array([60, 120, 240, 480])
    err = np.array([abs(_run(integ, dt, t_end, gamma)[0] - exact) for dt in dts])
    return np.log2(err[:-1] / err[1:]), err


def test_verlet_is_second_order():
    orders, _ = _orders(Verlet())
    assert orders == pytest.approx(2.0, abs=0.05)


def test_gear6_undamped_beats_verlet_and_is_high_order():
    orders, err = _orders(Gear6(3 / 20))
    _, err_verlet = _orders(Verlet())
    # r3..r5 started from the force function (collocation): the fifth order shows from the start
    assert orders[-1] > 4.5
    assert np.all(err < err_verlet)


def test_gear6_damped_converges():
    orders, err = _orders(Gear6(), gamma=0.2)
    # a zero start of r3 (nonzero jerk under damping) would limit the order to 2; collocation gives 5
    assert orders[-1] > 4.5
    assert err[-1] < 1e-9
    zero_orders, _ = _orders(Gear6(start="zero"), gamma=0.2)
    assert zero_orders[-1] == pytest.approx(2.0, abs=0.1)


def test_verlet_damped_is_second_order():
    # forces evaluated at the Euler-predicted velocity; the half-step velocity would give order 1
    orders, _ = _orders(Verlet(), gamma=0.2)
    assert orders == pytest.approx(2.0, abs=0.1)


def test_gear_one_force_evaluation_per_step():
    calls = []

    def accel(q, v):
        calls.append(1)
        return -q

    g = Gear6()
    q, v = np.ones(2), np.zeros(2)
    extra = g.init(q, v, accel, 0.01)
    calls.clear()
    for _ in range(5):
        q, v, extra = g.step(q, v, extra, accel, 0.01)
    assert len(calls) == 5


def test_get_integrator_names():
    assert get_integrator("gear6").c0 == 3 / 16
    assert get_integrator("gear6-3/20").c0 == 3 / 20
    assert isinstance(get_integrator("verlet"), Verlet)
    with pytest.raises(InvalidParameterError, match="unknown"):
        get_integrator("rk4")
    with pytest.raises(InvalidParameterError, match="c0"):
        Gear6(0.2)
