"""The numpy engine: the reference engine's physics on arrays of all pairs at once.

Stages: bounding-circle filter of the candidates, batched overlap (`overlap_batch`), the same
contact-law function as the reference engine applied to arrays, and a scatter-add of forces and
torques with ``np.bincount`` (deterministic order: the candidates are sorted).
"""

from __future__ import annotations

import numpy as np

from dempoly.contact import pair_force, reduced_mass
from dempoly.engines.base import Engine, Evaluation, register_engine
from dempoly.overlap import overlap_batch
from dempoly.state import ContactHistory

__all__ = ["NumpyEngine"]


@register_engine
class NumpyEngine(Engine):
    """All candidate pairs at once with numpy arrays."""

    name = "numpy"

    def evaluate(self, q, qdot, candidates, history, dt, *, friction, rotation):
        model = self.model
        p = model.params
        n = model.n_bodies
        world = model.body_world_vertices(q)

        i, j = candidates.i, candidates.j
        d = q[j, :2] - q[i, :2]
        reach = model.radius[i] + model.radius[j]
        near = d[:, 0] ** 2 + d[:, 1] ** 2 < reach**2
        i, j = i[near], j[near]
        body = overlap_batch(world[i], model.counts[i], world[j], model.counts[j])
        i, j = i[body.hit], j[body.hit]

        wi, w = candidates.wall_i, candidates.wall
        wall = overlap_batch(world[wi], model.counts[wi], model.walls[w], model.wall_counts[w])
        wi, w = wi[wall.hit], w[wall.hit]

        parts = []
        for ii, jj, ov, hit, is_wall in ((i, j, body, body.hit, False), (wi, -1 - w, wall, wall.hit, True)):
            area, point, normal = ov.area[hit], ov.centroid[hit], ov.normal[hit]
            if is_wall:
                cj = vj = np.zeros((ii.size, 3))
                m_red = model.mass[ii]
            else:
                cj, vj = q[jj], qdot[jj]
                m_red = reduced_mass(model.mass[ii], model.mass[jj])
            xi0 = history.lookup(ii, jj) if friction else 0.0
            fx, fy, torque_i, torque_j, f_n, xi = pair_force(
                area, point[:, 0], point[:, 1], normal[:, 0], normal[:, 1],
                q[ii, 0], q[ii, 1], qdot[ii, 0], qdot[ii, 1], qdot[ii, 2],
                cj[:, 0], cj[:, 1], vj[:, 0], vj[:, 1], vj[:, 2],
                m_red, xi0, dt,
                p.Y, p.gamma_n, p.mu, p.k_t, p.reduced, p.tensile, is_wall, friction,
            )  # fmt: skip
            parts.append((ii, jj, area, point, normal, fx, fy, torque_i, torque_j, f_n, xi, is_wall))

        force = np.zeros((n, 2))
        torque = np.zeros(n)
        for ii, jj, _, _, _, fx, fy, torque_i, torque_j, _, _, is_wall in parts:
            force[:, 0] -= np.bincount(ii, fx, minlength=n)
            force[:, 1] -= np.bincount(ii, fy, minlength=n)
            if rotation:
                torque += np.bincount(ii, torque_i, minlength=n)
            if not is_wall:
                force[:, 0] += np.bincount(jj, fx, minlength=n)
                force[:, 1] += np.bincount(jj, fy, minlength=n)
                if rotation:
                    torque += np.bincount(jj, torque_j, minlength=n)

        contacts = {
            "i": np.concatenate([part[0] for part in parts]),
            "j": np.concatenate([part[1] for part in parts]),
            "area": np.concatenate([part[2] for part in parts]),
            "point": np.concatenate([part[3] for part in parts]),
            "normal": np.concatenate([part[4] for part in parts]),
            "fn": np.concatenate([part[9] for part in parts]),
            "ft": np.concatenate([np.broadcast_to(part[10], part[0].shape) for part in parts]),
        }
        springs = (
            ContactHistory.from_arrays(contacts["i"], contacts["j"], contacts["ft"])
            if friction
            else ContactHistory()
        )
        return Evaluation(force, torque, springs, contacts)
