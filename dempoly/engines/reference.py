"""The reference engine: a plain loop over candidate pairs that reads like the paper.

Narrow phase: for each candidate pair whose bounding circles overlap, intersect the two polygons with
the per-pair geometry of `dempoly.pair_overlap` (the same functions the compiled engine compiles), body
pairs first, then the contacts with walls. Contact law: for each contact, `dempoly.contact.pair_force` at
the overlap's centroid, −F added to i and +F to j; then the tethers' forces (`dempoly.tether`). This is
the twin that the fast engines are checked against; keep it simple rather than fast.
"""

from __future__ import annotations

import numpy as np

from dempoly.contact import contact_mass, pair_force
from dempoly.engines.base import ContactGeometry, Contacts, Engine, Evaluation, register_engine
from dempoly.pair_overlap import pair_overlap, work_arrays
from dempoly.state import ContactHistory
from dempoly.tether import add_tethers

__all__ = ["ReferenceEngine"]


@register_engine
class ReferenceEngine(Engine):
    """One pair at a time, in Python (see the module docstring)."""

    name = "reference"

    def narrow_phase(self, q, candidates):
        model = self.model
        world = model.body_world_vertices(q)
        walls = self.wall_world
        w, code, out, pieces = work_arrays(max(world.shape[1], walls.shape[1]))
        rows = []
        for i, j in zip(candidates.i.tolist(), candidates.j.tolist(), strict=True):
            dx, dy = q[j, 0] - q[i, 0], q[j, 1] - q[i, 1]
            reach = model.radius[i] + model.radius[j]
            if not dx * dx + dy * dy < reach * reach:
                continue  # bounding circles apart: the polygons cannot overlap
            if pair_overlap(world, i, model.counts[i], world, j, model.counts[j], w, code, out, pieces):
                rows.append((i, j, out[0], out[1:3].copy(), out[3:5].copy()))
        for i, v in zip(candidates.wall_i.tolist(), candidates.wall.tolist(), strict=True):
            if pair_overlap(world, i, model.counts[i], walls, v, model.wall_counts[v], w, code, out, pieces):
                rows.append((i, -1 - v, out[0], out[1:3].copy(), out[3:5].copy()))
        if not rows:
            return ContactGeometry.empty()
        i, j, area, point, normal = zip(*rows, strict=True)
        return ContactGeometry.from_encoded(i, j, area, np.array(point), np.array(normal))

    def contact_law(self, geometry, q, qdot, history, dt, *, friction, rotation):
        model = self.model
        p = model.params
        springs = history.as_dict() if friction else {}
        force = np.zeros((model.n_bodies, 2))
        torque = np.zeros(model.n_bodies)
        fn, ft = np.zeros(len(geometry)), np.zeros(len(geometry))
        g = geometry
        rows = zip(g.i.tolist(), g.j.tolist(), g.wall.tolist(), g.partner.tolist(), strict=True)
        for c, (i, j, w, key) in enumerate(rows):
            wall = w >= 0
            if wall:  # the wall's pivot and velocity (zeros for a wall that stands still)
                cj, vj, m_j = self.wall_q[w, :2], self.wall_qdot[w], np.inf
            else:
                cj, vj, m_j = q[j, :2], qdot[j], model.mass[j]
            m_red = contact_mass(model.mass[i], m_j, wall)
            fx, fy, torque_i, torque_j, fn[c], ft[c] = pair_force(
                g.area[c], g.point[c, 0], g.point[c, 1], g.normal[c, 0], g.normal[c, 1],
                q[i, 0], q[i, 1], qdot[i, 0], qdot[i, 1], qdot[i, 2],
                cj[0], cj[1], vj[0], vj[1], vj[2],
                m_red, springs.get((i, key), 0.0), dt,
                p.Y, p.gamma_n, p.mu, p.k_t, p.reduced, p.tensile, wall, friction,
            )  # fmt: skip
            force[i] -= (fx, fy)
            torque[i] += torque_i
            if not wall:
                force[j] += (fx, fy)
                torque[j] += torque_j
        if not rotation:
            torque[:] = 0.0
        add_tethers(*model.tethers, q, qdot, rotation, force, torque)  # after the contacts, tether by tether
        contacts = Contacts.of(g, fn, ft)
        springs_now = ContactHistory.from_arrays(g.i, g.partner, ft) if friction else ContactHistory()
        return Evaluation(force, torque, springs_now, contacts)
