"""A conformance kit for other DEM codes: dempoly's reference cases, and a check of another code's answers.

The cases file (`CASES_PATH`, format ``dempoly-reference-cases``, version `CASES_VERSION`; written by
``dempoly reference cases``) holds, for each case, its ``id``, ``kind`` (``overlap``, ``force``,
``collision``, ``trajectory``), a ``description``, the ``input``, and the ``expected`` quantities, each
``{"value", "unit", "tolerance", "why", "method"}``: the tolerance is how close an independent, correct
implementation must come (``{"relative": r}``, ``{"absolute": a}``, or both: ``|x − x₀| ≤ a + r|x₀|``
component by component; an ``absolute`` list gives one bound per sample of a trajectory), ``why``
says where that bound comes from, ``method`` how the value was produced (the provenance).

Another code answers in a file of format ``dempoly-reference-answers`` (version `ANSWERS_VERSION`)::

    {"format": "dempoly-reference-answers", "version": 1, "code": "mycode 2.1",
     "answers": {"overlap/squares": {"contact": true, "area": 1.25e-07,
                                     "force_point": [0.000875, 0.0005], "normal": [1.0, 0.0]}, ...}}

`check_answers` compares it case by case (pass, fail, missing) and `format_table` prints the table that
``dempoly reference check THEIRS.json`` shows. docs/conformance.md says how a code in another language
writes the answer file; `build_cases` (run by ``validation/reference_data/conformance.py``) makes the
cases from ``validation/reference_data`` and adds short multi-body trajectories computed by dempoly.
"""

from __future__ import annotations

import json
import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dempoly._version import __version__
from dempoly.errors import InvalidParameterError

__all__ = [
    "ANSWERS_FORMAT",
    "ANSWERS_VERSION",
    "CASES_FORMAT",
    "CASES_PATH",
    "CASES_VERSION",
    "KINDS",
    "Row",
    "build_cases",
    "check_answers",
    "dempoly_answers",
    "format_table",
    "load_answers",
    "load_cases",
]

CASES_FORMAT, CASES_VERSION = "dempoly-reference-cases", 1
ANSWERS_FORMAT, ANSWERS_VERSION = "dempoly-reference-answers", 1
CASES_PATH = Path(__file__).resolve().parent / "reference_cases" / f"cases-v{CASES_VERSION}.json"
KINDS = ("overlap", "force", "collision", "trajectory")


class ConformanceFileError(InvalidParameterError):
    """A cases or answers file is not of the expected format or version; the message says what is wrong."""


def _load_json(path: Path, what: str) -> dict:
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConformanceFileError(f"{path}: no such {what} file") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise ConformanceFileError(f"{path}: not valid JSON ({error})") from None
    except OSError as error:
        raise ConformanceFileError(f"{path}: cannot be read ({error.strerror or error})") from None
    if not isinstance(data, dict):
        raise ConformanceFileError(
            f'{path}: the {what} file must be a JSON object ({{"format": ...}}), got a {type(data).__name__}'
        )
    return data


def load_cases(path: str | Path | None = None) -> dict:
    """The reference cases (dempoly's own file by default), checked for format and version."""
    path = Path(path) if path else CASES_PATH
    data = _load_json(path, "cases")
    if data.get("format") != CASES_FORMAT or data.get("version") != CASES_VERSION:
        raise ConformanceFileError(
            f"{path}: expected format {CASES_FORMAT!r} version {CASES_VERSION}, "
            f"got {data.get('format')!r} version {data.get('version')!r}"
        )
    for k, case in enumerate(data.get("cases", [])):
        missing = {"id", "kind", "input", "expected"} - set(case)
        if missing:
            raise ConformanceFileError(f"{path}: cases[{k}] lacks {sorted(missing)}")
    return data


def load_answers(path: str | Path) -> dict:
    """Another code's answers, checked for format and version (see the module docstring)."""
    data = _load_json(Path(path), "answers")
    if data.get("format") != ANSWERS_FORMAT:
        raise ConformanceFileError(f"{path}: 'format' must be {ANSWERS_FORMAT!r}, got {data.get('format')!r}")
    if data.get("version") != ANSWERS_VERSION:
        raise ConformanceFileError(
            f"{path}: this dempoly checks answers of version {ANSWERS_VERSION}, got {data.get('version')!r}"
        )
    if not isinstance(data.get("answers"), dict):
        raise ConformanceFileError(f"{path}: 'answers' must be an object keyed by case id")
    return data


@dataclass
class Row:
    """One case of a check: ``status`` is pass, fail or missing; ``worst`` the largest error/tolerance."""

    id: str
    kind: str
    status: str
    worst: float
    detail: str


def _within(expected: dict, given) -> tuple[bool, float, str]:
    """(within tolerance, error/tolerance, text) for one quantity."""
    value = np.asarray(expected["value"], dtype=float)
    try:
        answer = np.asarray(given, dtype=float)
    except (TypeError, ValueError):
        return False, math.inf, f"not a number or array of numbers: {given!r}"
    if answer.shape != value.shape:
        return False, math.inf, f"shape {answer.shape}, expected {value.shape}"
    if not np.isfinite(answer).all():
        return False, math.inf, "not finite"
    tol = expected["tolerance"]
    absolute = np.asarray(tol.get("absolute", 0.0), dtype=float)
    absolute = absolute.reshape(absolute.shape + (1,) * (value.ndim - absolute.ndim))  # per sample
    bound = absolute + float(tol.get("relative", 0.0)) * np.abs(value)
    error = np.abs(answer - value)
    ratio = np.where(bound > 0, error / np.where(bound > 0, bound, 1.0), np.where(error > 0, np.inf, 0.0))
    worst = float(np.max(ratio)) if ratio.size else 0.0
    return worst <= 1.0, worst, f"error/tolerance {worst:.3g}"


def check_answers(cases: dict, answers: dict, kinds: list[str] | None = None) -> list[Row]:
    """Compare ``answers`` (an answers file) with ``cases`` (a cases file), case by case.

    A case passes when every expected quantity is within its tolerance (``contact``: the same yes or no;
    with no contact, only ``contact`` is compared). ``kinds`` restricts the cases checked.
    """
    given = answers["answers"]
    unknown = sorted(set(given) - {case["id"] for case in cases["cases"]})
    if unknown:
        # a misspelt id would otherwise leave its case "missing" and its answer unread, without a word
        warnings.warn(
            f"answers for {len(unknown)} unknown case id(s) were not checked: {', '.join(unknown[:5])}"
            + (" …" if len(unknown) > 5 else "")
            + " (dempoly reference cases lists the ids)",
            UserWarning,
            stacklevel=2,
        )
    rows = []
    for case in cases["cases"]:
        if kinds and case["kind"] not in kinds:
            continue
        cid = case["id"]
        if cid not in given:
            rows.append(Row(cid, case["kind"], "missing", math.nan, "no answer"))
            continue
        answer = given[cid]
        if not isinstance(answer, dict):
            rows.append(Row(cid, case["kind"], "fail", math.inf, "the answer is not an object"))
            continue
        failures, worst = [], 0.0
        expected = case["expected"]
        contact = expected.get("contact")
        if contact is not None:
            if answer.get("contact") is not contact["value"]:
                failures.append(f"contact {answer.get('contact')!r}, expected {contact['value']}")
        for name, quantity in expected.items():
            if name == "contact" or (contact is not None and not contact["value"] and name != "area"):
                continue
            if name not in answer:
                failures.append(f"{name} missing")
                continue
            ok, ratio, text = _within(quantity, answer[name])
            worst = max(worst, ratio)
            if not ok:
                failures.append(f"{name}: {text}")
        status = "fail" if failures else "pass"
        rows.append(
            Row(cid, case["kind"], status, worst, "; ".join(failures) or f"worst error/tolerance {worst:.3g}")
        )
    return rows


def format_table(rows: list[Row], code: str = "") -> str:
    """The check as a text table, with counts per status."""
    width = max([len(r.id) for r in rows] + [4])
    lines = [f"reference check of {code}" if code else "reference check", ""]
    lines.append(f"{'case':<{width}}  {'kind':<10}  {'status':<7}  detail")
    lines.append(f"{'-' * width}  {'-' * 10}  {'-' * 7}  {'-' * 30}")
    for r in rows:
        lines.append(f"{r.id:<{width}}  {r.kind:<10}  {r.status.upper():<7}  {r.detail}")
    counts = {s: sum(r.status == s for r in rows) for s in ("pass", "fail", "missing")}
    lines += ["", f"{counts['pass']} passed, {counts['fail']} failed, {counts['missing']} missing"]
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------------------
# Building the cases (offline: validation/reference_data/conformance.py) and dempoly's own answers
# ---------------------------------------------------------------------------------------------------------

WHY = {
    "area": "the polygons are well conditioned (no slivers, no near-coincident edges): a double-precision "
    "clipper reaches ~1e-14; the bound leaves room for another summation order",
    "force_point": "as the area, relative to the polygons' size",
    "normal": "perpendicular to the exact chord; well-conditioned chords, so ~1e-14 is reachable",
    "force": "the area's tolerance plus the few roundings of the contact law (DESIGN.md §4)",
    "collision": "the contact ODE is integrated to rtol 1e-12; the event location and the integration "
    "error stay below the bound",
    "trajectory": "10 × the largest deviation, at each sample, of an ensemble of dempoly runs whose "
    "accelerations are perturbed at every step by the force cases' tolerance (relative 1e-10: six runs of "
    "random sign, two of a constant bias up and down), at least 1e-12 × the bodies' size (1e-12 rad): how "
    "far two correct codes may part when their forces differ within the tolerance of the force cases",
}


def _quantity(entry: dict, why: str) -> dict:
    return {k: entry[k] for k in ("value", "unit", "tolerance", "method")} | {"why": why}


def build_cases(reference_dir: str | Path) -> dict:
    """The cases file: the overlaps, forces and collisions of ``reference_dir`` (validation/reference_data)
    as conformance cases, plus the trajectory cases of `_trajectory_cases`."""
    reference_dir = Path(reference_dir)
    load = {
        name: json.loads((reference_dir / f"{name}.json").read_text())
        for name in ("overlaps", "forces", "collisions")
    }
    cases = []
    for c in load["overlaps"]["cases"]:
        expected = {
            "contact": {
                "value": c["contact"],
                "unit": "",
                "tolerance": {},
                "why": "exact",
                "method": "exact rational arithmetic",
            }
        }
        for name in ("area", "force_point", "normal"):
            if name in c:
                expected[name] = _quantity(c[name], WHY[name])
        cases.append(
            {
                "id": f"overlap/{c['name']}",
                "kind": "overlap",
                "description": c["description"],
                "input": {"P": c["P"], "Q": c["Q"], "size_m": c["size_m"]},
                "expected": expected,
            }
        )
    for c in load["forces"]["cases"]:
        inputs = {k: c[k] for k in ("params", "density_kg_m3", "thickness_m", "dt_s", "bodies", "wall")}
        names = ("area", "force_point", "normal", "f_n", "xi", "force_on_j", "torque_i", "torque_j")
        expected = {n: _quantity(c[n], WHY["force"] if n not in WHY else WHY[n]) for n in names}
        cases.append(
            {
                "id": f"force/{c['name']}",
                "kind": "force",
                "description": c["notes"],
                "input": inputs,
                "expected": expected,
            }
        )
    for c in load["collisions"]["cases"]:
        inputs = {k: c[k] for k in ("geometry", "vertices_about_centroid", "angle", "mass_kg", "params")}
        inputs["impact_speed_m_s"] = c["impact_speed"]["value"]
        cases.append(
            {
                "id": f"collision/{c['name']}",
                "kind": "collision",
                "description": c["theory"],
                "input": inputs,
                "expected": {n: _quantity(c[n], WHY["collision"]) for n in ("t_c", "e")},
            }
        )
    cases += _trajectory_cases()
    return {
        "format": CASES_FORMAT,
        "version": CASES_VERSION,
        "dempoly_version": __version__,
        "conventions": "SI units; DESIGN.md §1–5 of dempoly: bodies are prisms of thickness thickness_m; the "
        "normal points from i (P, body 0) into j (Q, body 1 or the wall); forces are those on j (i gets −F); "
        "torques about the centres of mass; tangential spring xi after one step of dt_s from 0",
        "produced_by": "validation/reference_data/conformance.py (dempoly.conformance.build_cases)",
        "cases": cases,
    }


def _trajectory_scenes() -> list[dict]:
    """Inputs of the trajectory cases: a few bodies, a few collisions, velocity Verlet."""
    from dempoly.geometry import regular_polygon

    def body(vertices, position, velocity=(0.0, 0.0), omega=0.0, angle=0.0):
        return {
            "vertices_about_centroid": np.asarray(vertices).tolist(),
            "position": list(position),
            "angle": angle,
            "velocity": list(velocity),
            "omega": omega,
            "density_kg_m3": 5000.0,
        }

    g12 = regular_polygon(12, 0.5e-3)
    square = np.array([[-0.5e-3, -0.5e-3], [0.5e-3, -0.5e-3], [0.5e-3, 0.5e-3], [-0.5e-3, 0.5e-3]])
    floor = [[-5e-3, -1e-3], [5e-3, -1e-3], [5e-3, 0.0], [-5e-3, 0.0]]
    return [
        {
            "id": "trajectory/three 12-gons fall on a floor",
            "description": "three 1 mm 12-gons dropped from 0.1–1 mm above a floor and onto each other, "
            "μ = 0.3",
            "input": {
                "params": {
                    "Y": 1e7,
                    "gamma_n": 0.1,
                    "mu": 0.3,
                    "k_t": 0.1,
                    "length": "paper",
                    "tensile": True,
                },
                "thickness_m": 1.0,
                "gravity": [0.0, -9.81],
                "dt_s": 2e-6,
                "integrator": "verlet",
                "steps": 1500,
                "sample_every": 100,
                "bodies": [
                    body(g12, (-0.55e-3, 0.6e-3)),
                    body(g12, (0.55e-3, 0.55e-3), omega=20.0),
                    body(g12, (0.1e-3, 1.6e-3), velocity=(0.0, -0.05)),
                ],
                "walls": [floor],
            },
        },
        {
            "id": "trajectory/a spinning square strikes a hexagon",
            "description": "no gravity; a 1 mm square at 0.3 m/s, spinning, strikes a resting hexagon "
            "off-centre, μ = 0.5",
            "input": {
                "params": {
                    "Y": 1e7,
                    "gamma_n": 0.05,
                    "mu": 0.5,
                    "k_t": 0.1,
                    "length": "paper",
                    "tensile": True,
                },
                "thickness_m": 1.0,
                "gravity": [0.0, 0.0],
                "dt_s": 2e-6,
                "integrator": "verlet",
                "steps": 1200,
                "sample_every": 100,
                "bodies": [
                    body(square, (-1.2e-3, 0.2e-3), velocity=(0.3, 0.0), omega=50.0),
                    body(regular_polygon(6, 0.6e-3), (0.0, 0.0)),
                ],
                "walls": [],
            },
        },
    ]


def trajectory_scene(inputs: dict):
    """The `Scene` of a trajectory case's input."""
    from dempoly.contact import ContactParams
    from dempoly.scene import Scene

    scene = Scene(inputs["gravity"], ContactParams(**inputs["params"]), inputs["thickness_m"])
    for b in inputs["bodies"]:
        scene.add_body(
            b["vertices_about_centroid"],
            b["position"],
            b["angle"],
            b["velocity"],
            b["omega"],
            b["density_kg_m3"],
        )
    for w in inputs["walls"]:
        scene.add_wall(w)
    return scene


# Relative perturbation of the accelerations in the ensemble that sets a trajectory's tolerance: the
# force cases' relative tolerance (validation/reference_data/generate.py FORCE_RTOL).
TRAJECTORY_FORCE_RTOL = 1e-10


def _trajectory(
    inputs: dict, noise_seed: int | None = None, bias: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Sampled positions (S, N, 2) and angles (S, N) of a trajectory case; with ``noise_seed``, every
    acceleration is perturbed by a relative TRAJECTORY_FORCE_RTOL of random sign, with ``bias`` by that
    constant relative amount (the ensemble that sets the tolerance)."""
    from dempoly.integrators import Verlet
    from dempoly.simulation import Simulation

    integrator = Verlet()
    if noise_seed is not None or bias:
        rng = np.random.default_rng(noise_seed)

        class Noisy(Verlet):
            def step(self, q, qdot, extra, accel, dt, has_aux=False):
                def noisy(y, ydot):
                    a, aux = accel(y, ydot)
                    if bias:
                        return a * (1.0 + bias), aux
                    return a * (1.0 + TRAJECTORY_FORCE_RTOL * rng.choice((-1.0, 1.0), a.shape)), aux

                return super().step(q, qdot, extra, noisy, dt, has_aux)

        integrator = Noisy()
    sim = Simulation(trajectory_scene(inputs), inputs["dt_s"], integrator, engine="numpy", dt_check="ignore")
    samples = [sim.state.q.copy()]
    for _ in range(inputs["steps"] // inputs["sample_every"]):
        sim.run(steps=inputs["sample_every"])
        samples.append(sim.state.q.copy())
    q = np.array(samples)
    return q[..., :2], q[..., 2]


def _trajectory_cases(ensemble: int = 6) -> list[dict]:
    cases = []
    for scene in _trajectory_scenes():
        inputs = scene["input"]
        position, angle = _trajectory(inputs)
        spread_x = np.zeros(len(position))
        spread_a = np.zeros(len(position))
        members = [{"noise_seed": k} for k in range(ensemble)]
        members += [{"bias": TRAJECTORY_FORCE_RTOL}, {"bias": -TRAJECTORY_FORCE_RTOL}]
        for member in members:
            px, pa = _trajectory(inputs, **member)
            spread_x = np.maximum(spread_x, np.max(np.abs(px - position), axis=(1, 2)))
            spread_a = np.maximum(spread_a, np.max(np.abs(pa - angle), axis=1))
        size = 1e-3  # the bodies' size (m); angles: 1e-12 rad
        method = "dempoly's numpy engine (bit-identical to its reference engine), velocity Verlet"
        expected = {
            "position": {
                "value": position.tolist(),
                "unit": "m",
                "method": method,
                "why": WHY["trajectory"],
                "tolerance": {"absolute": np.maximum(10 * spread_x, 1e-12 * size).tolist()},
            },
            "angle": {
                "value": angle.tolist(),
                "unit": "rad",
                "method": method,
                "why": WHY["trajectory"],
                "tolerance": {"absolute": np.maximum(10 * spread_a, 1e-12).tolist()},
            },
        }
        cases.append({**scene, "kind": "trajectory", "expected": expected})
    return cases


def dempoly_answers(cases: dict) -> dict:
    """dempoly's own answers to the overlap, force and trajectory cases, as an answers file (collision cases
    ask for the model's exact contact duration, which a time-stepping code does not give: left missing)."""
    from dempoly.contact import ContactParams
    from dempoly.overlap import overlap
    from dempoly.scene import Scene
    from dempoly.simulation import Simulation

    answers = {}
    for case in cases["cases"]:
        inp = case["input"]
        if case["kind"] == "overlap":
            o = overlap(np.array(inp["P"]), np.array(inp["Q"]))
            answers[case["id"]] = (
                {"contact": False, "area": 0.0}
                if o is None
                else {
                    "contact": True,
                    "area": o.area,
                    "force_point": o.centroid.tolist(),
                    "normal": o.normal.tolist(),
                }
            )
        elif case["kind"] == "force":
            scene = Scene((0.0, 0.0), ContactParams(**inp["params"]), inp["thickness_m"])
            for b in inp["bodies"]:
                scene.add_body(
                    b["vertices_about_centroid"],
                    b["position"],
                    b["angle"],
                    b["velocity"],
                    b["omega"],
                    inp["density_kg_m3"],
                )
            if inp["wall"] is not None:
                scene.add_wall(inp["wall"])
            sim = Simulation(scene, inp["dt_s"], engine="reference", dt_check="ignore")
            ev = sim._evaluate_now()
            c = ev.contacts
            answers[case["id"]] = {
                "area": float(c.area[0]),
                "force_point": c.point[0].tolist(),
                "normal": c.normal[0].tolist(),
                "f_n": float(c.fn[0]),
                "xi": float(c.ft[0]),
                "force_on_j": c.force[0].tolist(),
                "torque_i": float(ev.torque[0]),
                "torque_j": float(ev.torque[1]) if inp["wall"] is None else 0.0,
            }
        elif case["kind"] == "trajectory":
            position, angle = _trajectory(inp)
            answers[case["id"]] = {"position": position.tolist(), "angle": angle.tolist()}
    return {
        "format": ANSWERS_FORMAT,
        "version": ANSWERS_VERSION,
        "code": f"dempoly {__version__}",
        "answers": answers,
    }
