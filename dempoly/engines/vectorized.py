"""The numpy engine: the reference engine's physics on arrays of all pairs at once.

Stages: bounding-circle filter of the candidates, batched overlap (`overlap_batch`, the same
arithmetic as the reference `overlap`), the same contact-law function as the reference engine
applied to arrays, and a scatter-add of forces and torques with ``np.bincount`` in the reference
engine's order, so that the two engines round alike.
"""

from __future__ import annotations

import numpy as np

from dempoly.contact import pair_force, reduced_mass
from dempoly.engines.base import Engine, Evaluation, register_engine
from dempoly.overlap import overlap_batch
from dempoly.state import ContactHistory

__all__ = ["NumpyEngine"]


def _interleave(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a0, b0, a1, b1, …"""
    return np.stack([a, b], axis=1).ravel()


@register_engine
class NumpyEngine(Engine):
    """All candidate pairs at once with numpy arrays."""

    name = "numpy"

    def evaluate(self, q, qdot, candidates, history, dt, *, friction, rotation):
        model = self.model
        p = model.params
        n = model.n_bodies
        world = model.body_world_vertices(q)

        # narrow phase: bounding circles, then the overlap polygons
        i, j = candidates.i, candidates.j
        d = q[j, :2] - q[i, :2]
        reach = model.radius[i] + model.radius[j]
        near = d[:, 0] ** 2 + d[:, 1] ** 2 < reach**2
        i, j = i[near], j[near]
        body = overlap_batch(world[i], model.counts[i], world[j], model.counts[j])
        wi, w = candidates.wall_i, candidates.wall
        wall = overlap_batch(world[wi], model.counts[wi], model.walls[w], model.wall_counts[w])

        # contact law, once for the body pairs and once for the wall contacts
        rows = []
        for ii, jj, ov, is_wall in ((i, j, body, False), (wi, -1 - w, wall, True)):
            hit = ov.hit
            ii, jj = ii[hit], jj[hit]
            if is_wall:
                cj = vj = np.zeros((ii.size, 3))
                m_red = model.mass[ii]
            else:
                cj, vj = q[jj], qdot[jj]
                m_red = reduced_mass(model.mass[ii], model.mass[jj])
            point, normal = ov.centroid[hit], ov.normal[hit]
            xi0 = history.lookup(ii, jj) if friction else 0.0
            fx, fy, torque_i, torque_j, f_n, xi = pair_force(
                ov.area[hit], point[:, 0], point[:, 1], normal[:, 0], normal[:, 1],
                q[ii, 0], q[ii, 1], qdot[ii, 0], qdot[ii, 1], qdot[ii, 2],
                cj[:, 0], cj[:, 1], vj[:, 0], vj[:, 1], vj[:, 2],
                m_red, xi0, dt,
                p.Y, p.gamma_n, p.mu, p.k_t, p.reduced, p.tensile, is_wall, friction,
            )  # fmt: skip
            if is_wall:  # the wall takes no force: only i's share is scattered
                who, gx, gy, tau = ii, -fx, -fy, torque_i
            else:  # −F on i then +F on j, contact by contact, as the reference engine adds them
                who, gx, gy = _interleave(ii, jj), _interleave(-fx, fx), _interleave(-fy, fy)
                tau = _interleave(torque_i, torque_j)
            rows.append(
                {
                    "i": ii, "j": jj, "area": ov.area[hit], "point": point, "normal": normal,
                    "fn": f_n, "ft": np.broadcast_to(xi, ii.shape),
                    "who": who, "gx": gx, "gy": gy, "tau": tau,
                }
            )  # fmt: skip

        def joined(key):
            return np.concatenate([r[key] for r in rows])

        who = joined("who")
        force = np.column_stack((np.bincount(who, joined("gx"), n), np.bincount(who, joined("gy"), n)))
        torque = np.bincount(who, joined("tau"), n) if rotation else np.zeros(n)
        contacts = {key: joined(key) for key in ("i", "j", "area", "point", "normal", "fn", "ft")}
        springs = ContactHistory()
        if friction:
            springs = ContactHistory.from_arrays(contacts["i"], contacts["j"], contacts["ft"])
        return Evaluation(force, torque, springs, contacts)
