"""The numpy engine: the reference engine's physics on arrays of all pairs at once.

Narrow phase: bounding-circle filter of the candidates, then the batched overlap (`overlap_batch`, the
vectorized twin of `dempoly.pair_overlap`: the same arithmetic in the same order). Contact law: the same
function as the reference engine (`dempoly.contact.pair_force`) applied to arrays, and a scatter-add of
forces and torques with ``np.bincount`` in the reference engine's order, so that the engines round alike.
The tethers' forces (`dempoly.tether.tether_force` on arrays) are then added with ``np.add.at``, which adds
in index order: tether by tether, as `dempoly.tether.add_tethers` does in the other engines.
"""

from __future__ import annotations

import numpy as np

from dempoly.contact import contact_mass, pair_force
from dempoly.engines.base import ContactGeometry, Contacts, Engine, Evaluation, register_engine
from dempoly.overlap import overlap_batch
from dempoly.state import ContactHistory
from dempoly.tether import tether_force

__all__ = ["NumpyEngine"]


def _interleave(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a0, b0, a1, b1, …"""
    return np.stack([a, b], axis=1).ravel()


@register_engine
class NumpyEngine(Engine):
    """All candidate pairs at once with numpy arrays."""

    name = "numpy"

    def narrow_phase(self, q, candidates):
        model = self.model
        world = model.body_world_vertices(q)
        i, j = candidates.i, candidates.j
        d = q[j, :2] - q[i, :2]
        reach = model.radius[i] + model.radius[j]
        near = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] < reach * reach
        i, j = i[near], j[near]
        body = overlap_batch(world[i], model.counts[i], world[j], model.counts[j])
        wi, w = candidates.wall_i, candidates.wall
        wall = overlap_batch(world[wi], model.counts[wi], self.wall_world[w], model.wall_counts[w])
        return ContactGeometry.from_encoded(
            np.concatenate((i[body.hit], wi[wall.hit])),
            np.concatenate((j[body.hit], -1 - w[wall.hit])),
            np.concatenate((body.area[body.hit], wall.area[wall.hit])),
            np.concatenate((body.centroid[body.hit], wall.centroid[wall.hit])),
            np.concatenate((body.normal[body.hit], wall.normal[wall.hit])),
        )

    def contact_law(self, geometry, q, qdot, history, dt, *, friction, rotation):
        model = self.model
        p = model.params
        n = model.n_bodies
        g = geometry
        is_wall = g.is_wall
        i, j = g.i, np.maximum(g.j, 0)
        # a wall's partner values are its pivot and velocity (zeros for a wall that stands still)
        w = np.maximum(g.wall, 0)
        cj = np.where(is_wall[:, None], self.wall_q[w], q[j]) if len(self.wall_q) else q[j]
        vj = np.where(is_wall[:, None], self.wall_qdot[w], qdot[j]) if len(self.wall_q) else qdot[j]
        xi0 = history.lookup(i, g.partner) if friction else 0.0
        rows = []
        # pair_force takes `wall` as one flag: once for the body pairs, once for the wall contacts
        for part, wall in ((~is_wall, False), (is_wall, True)):
            ii = i[part]
            m_red = contact_mass(model.mass[ii], model.mass[j[part]], wall)
            fx, fy, torque_i, torque_j, f_n, xi = pair_force(
                g.area[part], g.point[part, 0], g.point[part, 1], g.normal[part, 0], g.normal[part, 1],
                q[ii, 0], q[ii, 1], qdot[ii, 0], qdot[ii, 1], qdot[ii, 2],
                cj[part, 0], cj[part, 1], vj[part, 0], vj[part, 1], vj[part, 2],
                m_red, xi0[part] if friction else 0.0, dt,
                p.Y, p.gamma_n, p.mu, p.k_t, p.reduced, p.tensile, wall, friction,
            )  # fmt: skip
            if wall:  # the wall takes no force: only i's share is scattered
                who, gx, gy, tau = ii, -fx, -fy, torque_i
            else:  # −F on i then +F on j, contact by contact, as the reference engine adds them
                jj = j[part]
                who, gx, gy = _interleave(ii, jj), _interleave(-fx, fx), _interleave(-fy, fy)
                tau = _interleave(torque_i, torque_j)
            rows.append((who, gx, gy, tau, f_n, np.broadcast_to(xi, ii.shape)))
        who, gx, gy, tau, fn, ft = (np.concatenate(parts) for parts in zip(*rows, strict=True))
        # float even without contacts (np.bincount of no weights counts, in int64)
        force = np.column_stack((np.bincount(who, gx, n), np.bincount(who, gy, n))).astype(float, copy=False)
        torque = np.bincount(who, tau, n).astype(float, copy=False) if rotation else np.zeros(n)
        self._add_tethers(q, qdot, rotation, force, torque)
        contacts = Contacts.of(g, fn, ft)
        springs = ContactHistory.from_arrays(g.i, g.partner, ft) if friction else ContactHistory()
        return Evaluation(force, torque, springs, contacts)

    def _add_tethers(self, q, qdot, rotation, force, torque) -> None:
        """`dempoly.tether.add_tethers` on arrays: each component's tethers in index order (``np.add.at``
        is unbuffered and goes in order, so a body with two tethers gets them in the loop's order)."""
        body, anchor, k, c, dofs = self.model.tethers
        if body.size == 0:
            return
        targets = ((0, force[:, 0]), (1, force[:, 1])) + (((2, torque),) if rotation else ())
        for d, out in targets:
            on = dofs[:, d]
            b = body[on]
            np.add.at(out, b, tether_force(q[b, d], qdot[b, d], anchor[on, d], k[on], c[on]))
