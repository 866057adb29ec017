"""Solutions to the exercises of tutorial 8 (stress); checked by tests/test_tutorials.py."""

import functools

import numpy as np

from dempoly import ContactParams, Scene, Simulation, regular_polygon, suggest_dt
from dempoly.stress import contact_stress_sums, floor_forces, particle_stress

R, G = 0.5e-3, 9.81


@functools.cache
def settled_box(n_bodies: int = 12):
    """12-gons settled between a floor (wall 0) and two side walls, as in the tutorial."""
    rng = np.random.default_rng(5)
    box = Scene(gravity=(0.0, -G), params=ContactParams(Y=1e6, gamma_n=0.3, mu=0.5))
    half = 3.5e-3
    box.add_wall([(-half - 1e-3, -1e-3), (half + 1e-3, -1e-3), (half + 1e-3, 0.0), (-half - 1e-3, 0.0)])
    box.add_wall([(-half - 1e-3, 0.0), (-half, 0.0), (-half, 40e-3), (-half - 1e-3, 40e-3)])
    box.add_wall([(half, 0.0), (half + 1e-3, 0.0), (half + 1e-3, 40e-3), (half, 40e-3)])
    for k in range(n_bodies):
        row, col = divmod(k, 6)
        x = (col - 2.5) * 1.1e-3 + rng.uniform(-0.04e-3, 0.04e-3)
        box.add_body(regular_polygon(12, R, rng.uniform(0, np.pi)), (x, 0.6e-3 + 1.2e-3 * row))
    sim = Simulation(box, dt=suggest_dt(box), threads=1)
    sim.run(until=0.1)  # at rest: the kinetic energy is ~1e-13 J
    return sim


def exercise_1(smoke: bool = True) -> dict:
    """Lower and upper halves: each averaged, and their area-weighted mean is the whole packing's."""
    sim = settled_box()
    sigma = particle_stress(sim)
    volume = sim.model.area * sim.scene.thickness
    y = sim.state.position[:, 1]
    lower = y < np.median(y)

    def mean(mask):
        return np.einsum("p,pab->ab", volume[mask], sigma[mask]) / volume[mask].sum()

    whole = mean(np.ones_like(lower))
    combined = (mean(lower) * volume[lower].sum() + mean(~lower) * volume[~lower].sum()) / volume.sum()
    return {
        "S_zz_lower": -mean(lower)[1, 1],
        "S_zz_upper": -mean(~lower)[1, 1],
        "whole": whole,
        "combined": combined,
    }


def exercise_2(smoke: bool = True) -> dict:
    """The antisymmetric part of σ_p is the net contact torque on p over its area: zero at rest.

    (σ_xz − σ_zx)·A_p t = Σ (r_x f_z − r_z f_x) = τ_p. We compare with the torques of the contact law.
    """
    sim = settled_box()
    sigma = particle_stress(sim)
    volume = sim.model.area * sim.scene.thickness
    q, qdot = sim.state.q, sim.state.qdot
    geometry = sim.engine.narrow_phase(q, sim.neighbour_list.candidates(q[:, 0:2]))
    torque = sim.engine.contact_law(
        geometry, q, qdot, sim.state.history, sim.dt, friction=True, rotation=True
    )
    # particle_stress reads the contacts of the last step's evaluation; evaluate both at the same state
    c = torque.contacts
    sums = contact_stress_sums(q[:, 0:2], c.i, c.j, c.point, c.force, sim.model.n_bodies)
    antisym = (sums[:, 0, 1] - sums[:, 1, 0]) / volume
    pressure = -0.5 * (sigma[:, 0, 0] + sigma[:, 1, 1])
    return {
        "torque_from_stress": antisym * volume,
        "torque": torque.torque,
        "largest_relative": float(np.max(np.abs(antisym) / pressure)),
    }


def exercise_3(smoke: bool = True) -> dict:
    """The side walls' friction carries (or adds) vertical force: floor + side walls = weight.

    In a tall silo the walls carry part of the weight (Janssen), and the floor less. In this shallow box
    the answer depends on the history: the packing settled onto the floor and spread, so the springs of
    the side contacts were stretched downwards, and here the walls push the packing *down* a little.
    """
    sim = settled_box()
    _, floor = floor_forces(sim, walls=[0])
    _, sides = floor_forces(sim, walls=[1, 2])
    return {
        "floor": float(floor[:, 1].sum()),
        "sides": float(sides[:, 1].sum()),
        "weight": float(sim.model.mass.sum() * G),
    }
