"""The reference engine: a plain loop over candidate pairs that reads like the paper.

For each pair whose bounding circles overlap: intersect the two polygons (`dempoly.overlap`),
apply the contact law (`dempoly.contact.pair_force`) at the overlap's centroid, and add the force
to j and its negative to i. This is the twin that the fast engines are checked against; keep it
simple rather than fast.
"""

from __future__ import annotations

import numpy as np

from dempoly.contact import pair_force, reduced_mass
from dempoly.engines.base import CONTACT_FIELDS, Engine, Evaluation, empty_contacts, register_engine
from dempoly.overlap import overlap
from dempoly.state import ContactHistory

__all__ = ["ReferenceEngine"]


@register_engine
class ReferenceEngine(Engine):
    """One pair at a time, in Python (see the module docstring)."""

    name = "reference"

    def evaluate(self, q, qdot, candidates, history, dt, *, friction, rotation):
        model = self.model
        p = model.params
        world = model.body_world_vertices(q)
        springs = history.as_dict() if friction else {}
        force = np.zeros((model.n_bodies, 2))
        torque = np.zeros(model.n_bodies)
        rows = []

        def apply(i, j, ov, wall):
            if wall:
                cj, vj, m_red = (0.0, 0.0), (0.0, 0.0, 0.0), model.mass[i]
            else:
                cj, vj = q[j, :2], qdot[j]
                m_red = reduced_mass(model.mass[i], model.mass[j])
            fx, fy, torque_i, torque_j, f_n, xi = pair_force(
                ov.area, ov.centroid[0], ov.centroid[1], ov.normal[0], ov.normal[1],
                q[i, 0], q[i, 1], qdot[i, 0], qdot[i, 1], qdot[i, 2],
                cj[0], cj[1], vj[0], vj[1], vj[2],
                m_red, springs.get((i, j), 0.0), dt,
                p.Y, p.gamma_n, p.mu, p.k_t, p.reduced, p.tensile, wall, friction,
            )  # fmt: skip
            force[i] -= (fx, fy)
            torque[i] += torque_i
            if not wall:
                force[j] += (fx, fy)
                torque[j] += torque_j
            rows.append((i, j, ov.area, ov.centroid, ov.normal, f_n, xi))

        for i, j in zip(candidates.i.tolist(), candidates.j.tolist(), strict=True):
            gap = np.hypot(*(q[j, :2] - q[i, :2]))
            if gap >= model.radius[i] + model.radius[j]:
                continue  # bounding circles apart: the polygons cannot overlap
            ov = overlap(world[i, : model.counts[i]], world[j, : model.counts[j]])
            if ov is not None:
                apply(i, j, ov, wall=False)

        for i, w in zip(candidates.wall_i.tolist(), candidates.wall.tolist(), strict=True):
            ov = overlap(world[i, : model.counts[i]], model.walls[w, : model.wall_counts[w]])
            if ov is not None:
                apply(i, -1 - w, ov, wall=True)

        if not rotation:
            torque[:] = 0.0
        if not rows:
            return Evaluation(force, torque, ContactHistory(), empty_contacts())
        columns = dict(zip(CONTACT_FIELDS, zip(*rows, strict=True), strict=True))
        contacts = {name: np.array(values) for name, values in columns.items()}
        contacts["i"] = contacts["i"].astype(np.int64)
        contacts["j"] = contacts["j"].astype(np.int64)
        springs_now = ContactHistory.from_arrays(contacts["i"], contacts["j"], contacts["ft"])
        return Evaluation(force, torque, springs_now if friction else ContactHistory(), contacts)
