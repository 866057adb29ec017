"""Kinematic walls: walls that move with a prescribed velocity and rotation about a point.

A wall is a fixed body: no force moves it, it has infinite mass (docs/design.md §2). A *kinematic* wall
moves all the same, rigidly and as prescribed — the rotating drum, a hopper's sliding gate, a
conveyor. Its motion is given by three numbers and a point:

- ``velocity`` v (m/s): the pivot moves as c(t) = c₀ + v·t;
- ``omega`` ω (rad/s, counter-clockwise): the wall turns by θ(t) = ω·t about the moving pivot;
- ``pivot`` c₀ (m): the point it turns about at t = 0 (default: the wall's centroid).

The world vertices at time t are X(t) = R(θ(t))·(X₀ − c₀) + c(t), the rule bodies follow
(`Model.body_world_vertices`), and a material point x of the wall moves with v + ω × (x − c(t)). That
velocity enters the contact's relative velocity (`dempoly.contact.pair_force`: the wall is partner j
with centre c(t), velocity v and rotation rate ω), so the damping and the tangential spring see the
wall's motion; without it a drum could not carry its particles up.

Time of a wall's pose: a force evaluation of the step from t_k to t_{k+1} = (k + 1)·dt sees the walls at
t_{k+1}, where Gear's predictor and Verlet's drift put the bodies. Gear's start (`Gear6.init`) samples
forces at other times with the walls where they are now; that start error is of the order of the
wall's displacement over two steps.

`wall_pose` is written once as scalar code, run as Python by the reference and numpy engines and
compiled into the compiled engine's whole-step kernel, so the engines place the walls to the same bit.
Walls that do not move are never recomputed: their vertices stay the ones given, so a scene of static
walls pays nothing and is bit-identical with the code before kinematic walls.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["WallMotion", "wall_pose", "wall_speed_bound"]


@dataclass(frozen=True)
class WallMotion:
    """The prescribed rigid motion of one wall.

    Attributes
    ----------
    velocity : (2,) float
        Velocity of the pivot in m/s.
    omega : float
        Rotation rate about the pivot in rad/s, counter-clockwise.
    pivot : (2,) float
        The point the wall turns about, at t = 0, in m.
    """

    velocity: NDArray
    omega: float
    pivot: NDArray


def wall_pose(moves, frame, counts, pivot, velocity, omega, t, world, q, qdot):
    """Place the moving walls at time ``t`` (s): their vertices, pivots and velocities, in place.

    Parameters
    ----------
    moves : (W,) bool
        Which walls move; the others are left as they are in ``world``, ``q`` and ``qdot``.
    frame : (W, m, 2)
        Vertices relative to the pivot at t = 0, X₀ − c₀ (m), padded.
    counts : (W,) vertex counts (padded rows are placed too, so padding stays a repeated vertex).
    pivot, velocity : (W, 2) c₀ (m) and v (m/s); omega : (W,) ω (rad/s).
    t : float
        Time in s.
    world : (W, m, 2)
        Out: world vertices R(ω t)·(X₀ − c₀) + c₀ + v t (m).
    q, qdot : (W, 3)
        Out: (c_x, c_y, θ) and (v_x, v_y, ω) of each moving wall: its centre and velocity as partner
        of a contact.
    """
    for w in range(moves.shape[0]):
        if not moves[w]:
            continue
        x = pivot[w, 0] + velocity[w, 0] * t
        y = pivot[w, 1] + velocity[w, 1] * t
        theta = omega[w] * t
        c, s = math.cos(theta), math.sin(theta)
        for k in range(frame.shape[1]):
            # the operations of Model.body_world_vertices, in its order
            world[w, k, 0] = c * frame[w, k, 0] - s * frame[w, k, 1] + x
            world[w, k, 1] = s * frame[w, k, 0] + c * frame[w, k, 1] + y
        q[w, 0], q[w, 1], q[w, 2] = x, y, theta
        qdot[w, 0], qdot[w, 1], qdot[w, 2] = velocity[w, 0], velocity[w, 1], omega[w]


def wall_speed_bound(frame: NDArray, velocity: NDArray, omega: NDArray) -> NDArray:
    """The fastest speed (m/s) of any point of each wall: |v| + |ω|·max|X₀ − c₀| (W,)."""
    reach = np.max(np.hypot(frame[..., 0], frame[..., 1]), axis=1) if frame.size else np.zeros(0)
    return np.hypot(velocity[:, 0], velocity[:, 1]) + np.abs(omega) * reach
