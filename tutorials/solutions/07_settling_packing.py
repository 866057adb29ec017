"""Solutions to the exercises of tutorial 7 (energy books); checked by tests/test_tutorials.py.

The books are the tutorial's: the elastic, damping and friction powers of every contact, integrated
with the trapezoidal rule after every step.
"""

import numpy as np

from dempoly import ContactParams, Scene, Simulation, regular_polygon, suggest_dt
from dempoly.stress import floor_forces

Y, K_T = 1e6, 0.1


def scene(n=4, mu=0.5, seed=3):
    rng = np.random.default_rng(seed)
    s = Scene(gravity=(0.0, -9.81), params=ContactParams(Y=Y, gamma_n=0.1, mu=mu, k_t=K_T))
    s.add_wall([(-5e-3, -1e-3), (5e-3, -1e-3), (5e-3, 0.0), (-5e-3, 0.0)])
    for k in range(n):
        x = (k - (n - 1) / 2) * 1.1e-3 + rng.uniform(-0.04e-3, 0.04e-3)
        s.add_body(regular_polygon(12, 0.5e-3, rng.uniform(0, np.pi)), (x, 0.6e-3 + 0.3e-3 * (k % 2)))
    return s


def books(sim, t_end):
    """Largest |books − start| over the run relative to the released energy; damping and friction work."""
    state = {"last": None, "elastic": 0.0, "damping": 0.0, "friction": 0.0}
    totals = []

    def powers(s):
        c = s.contacts()
        if len(c) == 0:
            return 0.0, 0.0, 0.0, 0.0
        q, v = s.state.q, s.state.qdot
        wall = c.j < 0
        j = np.maximum(c.j, 0)
        r_i = c.point - q[c.i, 0:2]
        r_j = np.where(wall[:, None], 0.0, c.point - q[j, 0:2])
        v_i = v[c.i, 0:2] + v[c.i, 2:3] * np.column_stack([-r_i[:, 1], r_i[:, 0]])
        v_j = np.where(wall[:, None], 0.0, v[j, 0:2] + v[j, 2:3] * np.column_stack([-r_j[:, 1], r_j[:, 0]]))
        u, n = v_j - v_i, c.normal
        u_n = np.sum(u * n, axis=1)
        u_t = np.sum(u * np.column_stack([-n[:, 1], n[:, 0]]), axis=1)
        length = np.where(wall, 4 * np.hypot(*r_i.T), 2 * (np.hypot(*r_i.T) + np.hypot(*r_j.T)))
        f_e = Y * c.area / length
        return (
            np.sum(f_e * u_n),
            np.sum((c.fn - f_e) * u_n),
            np.sum(c.ft * u_t),
            np.sum(c.ft**2) / (2 * K_T * Y),
        )

    def keep(s):
        p_e, p_v, p_t, spring = powers(s)
        if state["last"] is not None:
            q_e, q_v, q_t = state["last"]
            state["elastic"] -= 0.5 * (p_e + q_e) * s.dt
            state["damping"] -= 0.5 * (p_v + q_v) * s.dt
            state["friction"] -= 0.5 * (p_t + q_t) * s.dt
        state["last"] = (p_e, p_v, p_t)
        totals.append(
            (
                s.kinetic_energy(),
                s.potential_energy(),
                state["elastic"] + state["damping"] + state["friction"],
            )
        )

    keep(sim)
    sim.run(until=t_end, observers=[(keep, 1)])
    kinetic, gravity, contact = np.array(totals).T
    total = kinetic + gravity + contact
    released = gravity[0] - gravity.min()
    friction_lost = state["friction"] - powers(sim)[3]
    return float(np.max(np.abs(total - total[0])) / released), state["damping"], friction_lost


def exercise_1(smoke: bool = True) -> dict:
    """Halving dt: the books' error shrinks."""
    out = {}
    for factor in (1.0, 0.5):
        s = scene()
        out[factor] = books(Simulation(s, dt=factor * suggest_dt(s), threads=1), 0.01)[0]
    return {"error_dt": out[1.0], "error_half_dt": out[0.5]}


def exercise_2(smoke: bool = True) -> dict:
    """μ = 0: no tangential springs, so the friction term is exactly zero."""
    s = scene(mu=0.0)
    error, damping, friction = books(Simulation(s, dt=suggest_dt(s), threads=1), 0.01)
    return {"error": error, "damping": damping, "friction": friction}


def exercise_3(smoke: bool = True) -> dict:
    """The floor's vertical force on each body touching it, after settling."""
    s = scene(n=6)
    sim = Simulation(s, dt=suggest_dt(s), threads=1)
    sim.run(until=0.05)
    x, f = floor_forces(sim)
    return {"x": x, "fz": f[:, 1], "weight": float(sim.model.mass.sum() * 9.81)}
