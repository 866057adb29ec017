"""The conformance kit's engine tier says any consistent scheme of a trajectory case's order passes it by
its error bound (`dempoly.conformance._oscillating_stack_cases`: 10 × the error of dempoly's own scheme of
that order). Checked here with schemes dempoly does not have, written out below as Butcher tableaux on
y = (q, q̇), y' = (q̇, a(q, q̇)) with the model's accelerations from the reference engine: Heun's
second-order method and Butcher's six-stage fifth-order method (its tableau as in Chapra & Canale,
*Numerical Methods for Engineers*; its order, 4.99, measured on a damped nonlinear oscillator when this
test was written) pass the case of their order, and the bound can fail: explicit Euler fails
the second-order case, Heun's method the fifth-order one."""

import numpy as np
import pytest

from dempoly.conformance import ANSWERS_FORMAT, ANSWERS_VERSION, check_answers, load_cases, trajectory_scene
from dempoly.simulation import Simulation


class ExplicitRK:
    """An explicit Runge–Kutta scheme as a dempoly integrator (the interface of `dempoly.integrators`):
    stage k at (q + dt Σ a_kl q̇_l, q̇ + dt Σ a_kl a_l), the step Σ b_k of the stages."""

    name = "explicit-rk"

    def __init__(self, a: list[list[float]], b: list[float], order: int) -> None:
        self.a, self.b, self.order = a, b, order

    def init(self, q, qdot, accel, dt, history=None, new=None):
        return {"rk_accel": accel(q, qdot)}

    def last_accelerations(self, extra, dt):
        return extra["rk_accel"]

    def step(self, q, qdot, extra, accel, dt, has_aux=False):
        slopes_q, slopes_v, aux = [], [], None
        for row in self.a:
            q_k = q + dt * sum((c * s for c, s in zip(row, slopes_q, strict=False)), np.zeros_like(q))
            v_k = qdot + dt * sum((c * s for c, s in zip(row, slopes_v, strict=False)), np.zeros_like(q))
            result = accel(q_k, v_k)
            a_k, aux = result if has_aux else (result, None)  # the last stage's contacts
            slopes_q.append(v_k)
            slopes_v.append(a_k)
        q_new = q + dt * sum(c * s for c, s in zip(self.b, slopes_q, strict=True))
        v_new = qdot + dt * sum(c * s for c, s in zip(self.b, slopes_v, strict=True))
        out = q_new, v_new, {"rk_accel": slopes_v[0]}
        return (*out, aux) if has_aux else out


EULER = ExplicitRK([[]], [1.0], 1)
HEUN = ExplicitRK([[], [1.0]], [0.5, 0.5], 2)
BUTCHER5 = ExplicitRK(
    [
        [],
        [1 / 4],
        [1 / 8, 1 / 8],
        [0, -1 / 2, 1],
        [3 / 16, 0, 0, 9 / 16],
        [-3 / 7, 2 / 7, 12 / 7, -12 / 7, 8 / 7],
    ],
    [7 / 90, 0, 32 / 90, 12 / 90, 32 / 90, 7 / 90],
    5,
)
SECOND = "trajectory/two squares oscillate in a stack, second order"
FIFTH = "trajectory/two squares oscillate in a stack, fifth order"


def _answer(case: dict, scheme: ExplicitRK) -> dict:
    inp = case["input"]
    sim = Simulation(trajectory_scene(inp), inp["dt_s"], scheme, engine="reference", dt_check="ignore")
    samples = [sim.state.q.copy()]
    for _ in range(inp["steps"] // inp["sample_every"]):
        sim.run(steps=inp["sample_every"])
        samples.append(sim.state.q.copy())
    q = np.array(samples)
    return {"position": q[..., :2].tolist(), "angle": q[..., 2].tolist()}


@pytest.fixture(scope="module")
def oscillating():
    cases = load_cases()
    return {**cases, "cases": [c for c in cases["cases"] if c["id"] in (SECOND, FIFTH)]}


def _worst(cases: dict, scheme: ExplicitRK, case_id: str) -> tuple[str, float]:
    case = next(c for c in cases["cases"] if c["id"] == case_id)
    answers = {"format": ANSWERS_FORMAT, "version": ANSWERS_VERSION, "code": scheme.name,
               "answers": {case_id: _answer(case, scheme)}}  # fmt: skip
    (row,) = [r for r in check_answers({**cases, "cases": [case]}, answers)]
    return row.status, row.worst


def test_independent_schemes_of_the_cases_order_pass_the_engine_tier(oscillating):
    status, worst = _worst(oscillating, HEUN, SECOND)
    assert status == "pass", worst  # measured: 0.20 of the bound (its error constant ~2× Verlet's)
    status, worst = _worst(oscillating, BUTCHER5, FIFTH)
    assert status == "pass", worst  # measured: 0.0025 of the bound


def test_a_scheme_of_lower_order_fails_the_engine_tier(oscillating):
    status, worst = _worst(oscillating, EULER, SECOND)
    assert status == "fail" and worst > 1.0  # measured: 17× the bound
    status, worst = _worst(oscillating, HEUN, FIFTH)
    assert status == "fail" and worst > 1.0  # measured: 1000× the bound
