"""The state file: a simulation written to one versioned .npz and read back bit-identically.

`save` writes exactly what the run uses (the simulation's own scene, the state, the integrator history,
the tangential springs, the settings) as a `dempoly.formats.io` file of format ``"dempoly-state"``:
plain arrays and a JSON header, no pickle, written atomically. `load` checks everything before it makes the
simulation, and refuses a file that cannot be read back as it was written with one error,
`StateFileError`, naming the file and the problem.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from dempoly.checks import is_finite_number, is_whole_number
from dempoly.contact import ContactParams
from dempoly.errors import DempolyError, InvalidPolygonError, StateFileError
from dempoly.formats.io import STATE_FORMAT, ArraySpec, atomic_save_npz, finite_number, read_npz
from dempoly.geometry import bounding_radius, polygon_area, polygon_centroid, validate_polygon
from dempoly.scene import BodyRecord, Scene
from dempoly.state import ContactHistory, State, contact_keys
from dempoly.walls import WallMotion

__all__ = ["SAVED", "load", "save"]

SAVED = object()  # `load`'s default for ``skin``: keep what the file says


def save(sim, path: str | Path) -> Path:
    """Write ``sim`` (a `Simulation`) to ``path``; see `Simulation.save`."""
    s = sim.state
    scene = sim.scene
    settings = sim.settings
    integrator = sim.integrator
    header = {
        "dt": settings.dt,
        "integrator": integrator.name + ("-3/20" if getattr(integrator, "c0", 3 / 16) == 3 / 20 else ""),
        "engine": settings.engine,
        "shortcuts": settings.shortcuts,
        "neighbours": settings.neighbours,
        "skin": settings.skin,
        "max_overlap_fraction": settings.max_overlap_fraction,
        "energy_growth": settings.energy_growth,
        "params": scene.params.to_dict(),
        "thickness": scene.thickness,
        "time": s.time,
        "step": s.step,
        "energy_reference": sim.energy_reference,
        "extra": sorted(s.extra),
    }
    arrays = {
        "gravity": scene.gravity,
        "q": s.q,
        "qdot": s.qdot,
        "history_i": s.history.i,
        "history_j": s.history.j,
        "history_xi": s.history.xi,
        "body_counts": np.array([len(r.vertices) for r in scene.bodies], dtype=np.int64),
        "body_vertices": np.concatenate([r.vertices for r in scene.bodies]),
        "body_constants": np.array([[r.mass, r.inertia, r.area, r.radius] for r in scene.bodies]),
        "body_flags": np.array([[r.fixed, r.rotation] for r in scene.bodies], dtype=bool),
        "wall_counts": np.array([len(w) for w in scene.walls], dtype=np.int64),
        "wall_vertices": np.concatenate(scene.walls) if scene.walls else np.zeros((0, 2)),
        "wall_moving": np.array(sorted(scene.wall_motion), dtype=np.int64),
        "wall_motion": np.array(
            [[*w.velocity, w.omega, *w.pivot] for _, w in sorted(scene.wall_motion.items())]
        ).reshape(-1, 5),
    }
    if scene.tethers:  # only then: a file without tethers stays readable by a dempoly without them
        arrays["tether_body"] = np.array([t.body for t in scene.tethers], dtype=np.int64)
        arrays["tether_anchor"] = np.array([t.anchor for t in scene.tethers], dtype=float)
        arrays["tether_constants"] = np.array([[t.k, t.c] for t in scene.tethers], dtype=float)
        arrays["tether_dofs"] = np.array([t.mask for t in scene.tethers], dtype=bool)
    for k, v in s.extra.items():
        arrays[f"extra_{k}"] = v
    return atomic_save_npz(path, arrays, header, kind=STATE_FORMAT)


def load(cls, path: str | Path, engine: str | None = None, skin=SAVED):
    """Rebuild a simulation of class ``cls`` written by `save`; see `Simulation.load`."""
    path = Path(path)
    header, data = read_npz(path, STATE_FORMAT, _STATE_MEMBERS, _STATE_OPTIONAL)
    try:
        if skin is not SAVED:
            header = {**header, "skin": skin}
        return _simulation_from_file(cls, path, header, data, engine)
    except StateFileError:
        raise
    except DempolyError as e:  # a header value the constructor refuses, an invalid polygon, ...
        raise StateFileError(path, f"its content is invalid: {e}") from e
    # A header field of the wrong JSON type (a list for a number, a string for a flag) fails deep in
    # the constructor; with the checks above these are the only ways left, and each is a bad file.
    except (TypeError, ValueError, KeyError, IndexError) as e:
        raise StateFileError(path, f"its header is invalid ({type(e).__name__}: {e})") from e


_STATE_MEMBERS = {
    "gravity": ArraySpec("f", (2,), finite=True),
    "q": ArraySpec("f", ("N", 3), finite=True),
    "qdot": ArraySpec("f", ("N", 3), finite=True),
    "history_i": ArraySpec("i", ("K",)),
    "history_j": ArraySpec("i", ("K",)),
    "history_xi": ArraySpec("f", ("K",), finite=True),
    "body_counts": ArraySpec("i", ("N",)),
    "body_vertices": ArraySpec("f", (None, 2), finite=True),
    "body_constants": ArraySpec("f", ("N", 4)),
    "body_flags": ArraySpec("b", ("N", 2)),
    "wall_counts": ArraySpec("i", ("W",)),
    "wall_vertices": ArraySpec("f", (None, 2), finite=True),
}
_STATE_OPTIONAL = {
    "extra_gear_r2_r5": ArraySpec("f", (4, "N", 3), finite=True),
    "extra_verlet_accel": ArraySpec("f", ("N", 3), finite=True),
    # kinematic walls (dempoly.walls): which walls move, and their (vx, vy, ω, pivot x, pivot y)
    "wall_moving": ArraySpec("i", ("M",)),
    "wall_motion": ArraySpec("f", ("M", 5), finite=True),
    # tethers (dempoly.tether), all four or none: the body, the anchor (x, y, φ₀), (k, c), the dof mask.
    # A dempoly without tethers refuses such a file by name (members "this layout does not have").
    "tether_body": ArraySpec("i", ("T",)),
    "tether_anchor": ArraySpec("f", ("T", 3), finite=True),
    "tether_constants": ArraySpec("f", ("T", 2), finite=True),
    "tether_dofs": ArraySpec("b", ("T", 3)),
}
_TETHER_MEMBERS = ("tether_body", "tether_anchor", "tether_constants", "tether_dofs")
_HEADER_FIELDS = (
    "dt", "integrator", "engine", "shortcuts", "neighbours", "skin", "max_overlap_fraction",
    "energy_growth", "params", "thickness", "time", "step", "energy_reference", "extra",
)  # fmt: skip


def _simulation_from_file(cls, path: Path, header: dict, data: dict, engine: str | None):
    """The checks of `Simulation.load` that need more than one member, then the simulation."""

    def bad(problem: str) -> StateFileError:
        return StateFileError(path, problem)

    missing = [k for k in _HEADER_FIELDS if k not in header]
    if missing:
        raise bad(f"header fields {missing} are missing")
    dt = finite_number(path, header, "dt", positive=True)
    thickness = finite_number(path, header, "thickness", positive=True)
    step = header["step"]
    if not is_whole_number(step) or step < 0:
        raise bad(f"header field 'step' is {step!r}, not a whole number >= 0")
    # time is step·dt exactly (see `step`); another value means the file was edited or mixed up
    if finite_number(path, header, "time") != step * dt:
        raise bad(f"header time {header['time']!r} s is not step·dt = {step * dt!r} s")
    if not isinstance(header["params"], dict):
        raise bad(f"header field 'params' is {header['params']!r}, not an object")
    reference = header["energy_reference"]
    if reference is not None and not (
        isinstance(reference, list) and len(reference) == 2 and all(is_finite_number(x) for x in reference)
    ):
        raise bad(f"header field 'energy_reference' is {reference!r}, not null or two finite numbers")
    names = header["extra"]
    integrator = header["integrator"]
    want = {"gear6": ["gear_r2_r5"], "gear6-3/20": ["gear_r2_r5"], "verlet": ["verlet_accel"]}
    if not isinstance(integrator, str) or integrator not in want:
        raise bad(f"header integrator {integrator!r} is not one of {sorted(want)}")
    if names not in ([], want[integrator]):
        raise bad(f"integrator history {names!r} does not fit the integrator {integrator!r}")
    present = sorted(k[len("extra_") :] for k in data if k.startswith("extra_"))
    if present != sorted(names):
        raise bad(
            f"integrator history members {['extra_' + k for k in present]} differ from the header's "
            f"{['extra_' + k for k in names]}"
        )

    n = len(data["q"])
    if n == 0:
        raise bad("it holds no bodies")
    counts, vertices = data["body_counts"], data["body_vertices"]
    if np.any(counts < 3) or int(counts.sum()) != len(vertices):
        raise bad(f"body_counts (sum {int(counts.sum())}, each >= 3) do not match {len(vertices)} vertices")
    wall_counts, wall_vertices = data["wall_counts"], data["wall_vertices"]
    if np.any(wall_counts < 3) or int(wall_counts.sum()) != len(wall_vertices):
        raise bad(
            f"wall_counts (sum {int(wall_counts.sum())}) do not match {len(wall_vertices)} wall vertices"
        )
    constants, flags = data["body_constants"], data["body_flags"]
    offsets = np.concatenate([[0], np.cumsum(counts)])
    scene = Scene(data["gravity"], ContactParams(**header["params"]), thickness)
    for k in range(n):
        body = vertices[offsets[k] : offsets[k + 1]].copy()
        try:
            checked = validate_polygon(body)
        except InvalidPolygonError as e:
            raise bad(f"body {k}'s polygon is invalid: {e}") from e
        mass, inertia, area, radius = (float(x) for x in constants[k])
        fixed, rotation = bool(flags[k, 0]), bool(flags[k, 1])
        scale = float(np.max(np.abs(body)))
        if not np.array_equal(checked, body) or float(np.max(np.abs(polygon_centroid(body)))) > 1e-9 * scale:
            raise bad(f"body {k}'s polygon is not counter-clockwise about its centroid (a body frame)")
        if not (math.isclose(area, polygon_area(body), rel_tol=1e-9) and radius == bounding_radius(body)):
            raise bad(f"body {k}'s area {area!r} m² or radius {radius!r} m does not match its polygon")
        if fixed:
            if mass != math.inf or inertia != math.inf or rotation or np.any(data["qdot"][k] != 0.0):
                raise bad(f"body {k} is fixed but has a finite mass, rotation or a velocity")
        elif not (math.isfinite(mass) and mass > 0 and math.isfinite(inertia) and inertia > 0):
            raise bad(f"body {k} moves but its mass {mass!r} kg or inertia {inertia!r} kg m² is not positive")
        scene.bodies.append(
            BodyRecord(
                vertices=body, mass=mass, inertia=inertia, area=area, radius=radius, fixed=fixed,
                rotation=rotation, position=data["q"][k, 0:2].copy(), angle=float(data["q"][k, 2]),
                velocity=data["qdot"][k, 0:2].copy(), omega=float(data["qdot"][k, 2]),
            )
        )  # fmt: skip
    woff = np.concatenate([[0], np.cumsum(wall_counts)])
    for w in range(len(wall_counts)):
        try:
            scene.walls.append(validate_polygon(wall_vertices[woff[w] : woff[w + 1]]))
        except InvalidPolygonError as e:
            raise bad(f"wall {w}'s polygon is invalid: {e}") from e
    moving = data.get("wall_moving", np.zeros(0, dtype=np.int64))
    motion = data.get("wall_motion", np.zeros((0, 5)))
    if len(moving) != len(motion) or np.any((moving < 0) | (moving >= len(wall_counts))):
        raise bad("its wall motions name walls that do not exist (or wall_moving and wall_motion differ)")
    for w, (vx, vy, omega, px, py) in zip(moving, motion, strict=True):
        scene.wall_motion[int(w)] = WallMotion(np.array([vx, vy]), float(omega), np.array([px, py]))
    present_tethers = [k for k in _TETHER_MEMBERS if k in data]
    if present_tethers and len(present_tethers) != len(_TETHER_MEMBERS):
        raise bad(
            f"its tether members {present_tethers} are incomplete (all of {list(_TETHER_MEMBERS)}, or none)"
        )
    if present_tethers:
        for body, anchor, (k, c), mask in zip(*(data[m] for m in _TETHER_MEMBERS), strict=True):
            dofs = tuple(d for d, on in zip(("x", "y", "phi"), mask, strict=True) if on)
            # add_tether's own checks: a body that exists and moves, k > 0, c >= 0, dofs that fit
            scene.add_tether(int(body), anchor[:2], float(k), float(c), dofs, angle=float(anchor[2]))
    hi, hj, xi = data["history_i"], data["history_j"], data["history_xi"]
    if len(hi) and (
        np.any((hi < 0) | (hi >= n)) or np.any((hj < -len(wall_counts)) | (hj >= n)) or np.any(hi == hj)
    ):
        raise bad("its tangential springs name bodies or walls that do not exist")
    if np.any(np.diff(contact_keys(hi, hj)) <= 0):
        raise bad("its tangential springs are not sorted by contact (or repeat one)")
    sim = cls(
        scene,
        dt,
        integrator=integrator,
        engine=engine or header["engine"],
        shortcuts=header["shortcuts"],
        neighbours=header["neighbours"],
        skin=header["skin"],
        max_overlap_fraction=header["max_overlap_fraction"],
        energy_growth=header["energy_growth"],
        dt_check="ignore",
    )
    sim.restore(
        State(data["q"], data["qdot"], {k: data[f"extra_{k}"] for k in names}, ContactHistory(hi, hj, xi),
              header["time"], step),
        None if reference is None else tuple(reference),
    )  # fmt: skip
    return sim
