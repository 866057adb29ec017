"""A conformance kit for other DEM codes: dempoly's reference cases, and a check of another code's answers.

The cases file (`CASES_PATH`, format ``dempoly-reference-cases``, version `CASES_VERSION`; written by
``dempoly reference cases``) holds, for each case, its ``id``, ``kind`` (``overlap``, ``force``,
``collision``, ``trajectory``), ``tier`` (``exact``: what a careful independent implementation reaches;
``engine``: what a code that time-steps at the case's dt reaches), a ``description``, the ``input``, and
the ``expected`` quantities, each
``{"value", "unit", "tolerance", "why", "method"}``: the tolerance is how close an independent, correct
implementation must come (``{"relative": r}``, ``{"absolute": a}``, or both: ``|x − x₀| ≤ a + r|x₀|``
component by component; an ``absolute`` list gives one bound per sample of a trajectory), ``why``
says where that bound comes from, ``method`` how the value was produced (the provenance).

Another code answers in a file of format ``dempoly-reference-answers`` (version `ANSWERS_VERSION`)::

    {"format": "dempoly-reference-answers", "version": 2, "code": "mycode 2.1",
     "answers": {"overlap/squares": {"contact": true, "area": 1.25e-07,
                                     "force_point": [0.000875, 0.0005], "normal": [1.0, 0.0]}, ...}}

`check_answers` compares it case by case (pass, fail, missing; an unknown case id is an
`UnknownCaseError`) and `format_table` prints the table, with a summary per kind and tier, that
``dempoly reference check THEIRS.json`` shows. docs/conformance.md states every convention the cases
depend on; `build_cases` (run offline by ``validation/reference_data/conformance.py``) makes the cases
from ``validation/reference_data`` and adds the trajectories computed by dempoly. `dempoly_answers` is
dempoly's own answer to every case (`ode_collision`, `engine_collision` for the impacts).
"""

from __future__ import annotations

import difflib
import json
import math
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
    "TIERS",
    "ConformanceFileError",
    "Row",
    "UnknownCaseError",
    "build_cases",
    "check_answers",
    "dempoly_answers",
    "engine_collision",
    "ode_collision",
    "format_table",
    "load_answers",
    "load_cases",
]

CASES_FORMAT, CASES_VERSION = "dempoly-reference-cases", 2
ANSWERS_FORMAT, ANSWERS_VERSION = "dempoly-reference-answers", 2
CASES_PATH = Path(__file__).resolve().parent / "reference_cases" / f"cases-v{CASES_VERSION}.json"
KINDS = ("overlap", "force", "collision", "trajectory")
TIERS = ("exact", "engine")
# What changed at each version, for the message an older answers file gets.
CHANGES = {
    1: "version 2 corrected every collision value (the contact ODE now starts at δ = 0 with the damping "
    "on), changed the collision input (bodies and walls, as the other kinds), added "
    "the engine tier and new cases",
}


class ConformanceFileError(InvalidParameterError):
    """A cases or answers file is not of the expected format or version; the message says what is wrong."""


class UnknownCaseError(ConformanceFileError):
    """An answers file answers a case id that the cases file does not have (a typo, or another version)."""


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
            f"{path}: the {what} file is a JSON {type(data).__name__}, expected an object with 'format', "
            f"'version' and '{'cases' if what == 'cases' else 'answers'}' (docs/conformance.md)"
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
    if not isinstance(data.get("cases"), list):
        raise ConformanceFileError(f"{path}: 'cases' must be a list of cases")
    for k, case in enumerate(data["cases"]):
        if not isinstance(case, dict):
            raise ConformanceFileError(f"{path}: cases[{k}] is not an object")
        missing = {"id", "kind", "tier", "input", "expected"} - set(case)
        if missing:
            raise ConformanceFileError(f"{path}: cases[{k}] lacks {sorted(missing)}")
    return data


def load_answers(path: str | Path) -> dict:
    """Another code's answers, checked for format and version (see the module docstring)."""
    data = _load_json(Path(path), "answers")
    if data.get("format") != ANSWERS_FORMAT:
        raise ConformanceFileError(f"{path}: 'format' must be {ANSWERS_FORMAT!r}, got {data.get('format')!r}")
    version = data.get("version")
    if version != ANSWERS_VERSION:
        why = (
            f" ({CHANGES[version]}): answer the current cases (dempoly reference cases)"
            if version in CHANGES
            else ""
        )
        raise ConformanceFileError(
            f"{path}: this dempoly checks answers of version {ANSWERS_VERSION}, got {version!r}{why}"
        )
    if not isinstance(data.get("answers"), dict):
        raise ConformanceFileError(f"{path}: 'answers' must be an object keyed by case id")
    return data


@dataclass
class Row:
    """One case of a check: ``status`` is pass, fail or missing; ``worst`` the largest error/tolerance."""

    id: str
    kind: str
    tier: str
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


def check_answers(
    cases: dict, answers: dict, kinds: list[str] | None = None, tiers: list[str] | None = None
) -> list[Row]:
    """Compare ``answers`` (an answers file) with ``cases`` (a cases file), case by case.

    A case passes when every expected quantity is within its tolerance (``contact``: the same yes or no;
    with no contact, only ``contact`` is compared). ``kinds`` and ``tiers`` restrict the cases checked.
    An answer to a case id the cases file does not have raises `UnknownCaseError` (it names the ids).
    """
    given = answers["answers"]
    known = {case["id"] for case in cases["cases"]}
    unknown = sorted(set(given) - known)
    if unknown:
        hints = [
            f"{u!r}"
            + (f" (did you mean {close[0]!r}?)" if (close := difflib.get_close_matches(u, known, 1)) else "")
            for u in unknown[:10]
        ]
        raise UnknownCaseError(
            f"{len(unknown)} answer(s) for case ids the cases file (version {cases.get('version')}) does not "
            f"have: {', '.join(hints)}{' …' if len(unknown) > 10 else ''}"
        )
    rows = []
    for case in cases["cases"]:
        if (kinds and case["kind"] not in kinds) or (tiers and case["tier"] not in tiers):
            continue
        cid, kind, tier = case["id"], case["kind"], case["tier"]
        if cid not in given:
            rows.append(Row(cid, kind, tier, "missing", math.nan, "no answer"))
            continue
        answer = given[cid]
        if not isinstance(answer, dict):
            rows.append(Row(cid, kind, tier, "fail", math.inf, "the answer is not an object"))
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
        detail = "; ".join(failures) or f"worst error/tolerance {worst:.3g}"
        rows.append(Row(cid, kind, tier, status, worst, detail))
    return rows


def format_table(rows: list[Row], code: str = "") -> str:
    """The check as a text table, a summary per kind and tier, and the counts per status."""
    width = max([len(r.id) for r in rows] + [4])
    lines = [f"reference check of {code}" if code else "reference check", ""]
    lines.append(f"{'case':<{width}}  {'kind':<10}  {'tier':<6}  {'status':<7}  detail")
    lines.append(f"{'-' * width}  {'-' * 10}  {'-' * 6}  {'-' * 7}  {'-' * 30}")
    for r in rows:
        lines.append(f"{r.id:<{width}}  {r.kind:<10}  {r.tier:<6}  {r.status.upper():<7}  {r.detail}")
    lines += ["", f"{'kind':<10}  {'tier':<6}  {'passed':>6}  {'failed':>6}  {'missing':>7}"]
    for kind in KINDS:
        for tier in TIERS:
            group = [r for r in rows if r.kind == kind and r.tier == tier]
            if group:
                n = {s: sum(r.status == s for r in group) for s in ("pass", "fail", "missing")}
                lines.append(f"{kind:<10}  {tier:<6}  {n['pass']:>6}  {n['fail']:>6}  {n['missing']:>7}")
    counts = {s: sum(r.status == s for r in rows) for s in ("pass", "fail", "missing")}
    lines += ["", f"{counts['pass']} passed, {counts['fail']} failed, {counts['missing']} missing"]
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------------------
# Building the cases (offline: validation/reference_data/conformance.py) and dempoly's own answers
# ---------------------------------------------------------------------------------------------------------

WHY = {
    "area": "the polygons are well conditioned (no slivers, no near-coincident edges): a double-precision "
    "clipper reaches ~1e-14 relative; the bound, 1e-12, leaves room for another summation order, and grows "
    "to 4 X ε·perimeter/A when the coordinates X are large (each crossing point is rounded to X ε)",
    "force_point": "as the area: 1e-12 of the polygons' size, at least 4 X ε (X the largest coordinate)",
    "normal": "perpendicular to the exact chord; 1e-12, at least 4 X ε/|chord| (a crossing point rounded to "
    "X ε turns a short chord by that much)",
    "force": "the area's tolerance plus the few roundings of the contact law (docs/design.md §4)",
    "collision": "the contact ODE, solved by DOP853, Radau and LSODA at rtol 1e-12 and 1e-13, agrees to "
    "better than 1e-10 relative (the generator checks it); a careful ODE solve with the exit as an event "
    "reaches 1e-10, the bound leaves a factor 10",
    "engine_e": "a contact that opens or closes between steps misses about one step's damping impulse at "
    "each end: 2 γ_n sqrt(Y/m_red) dt (dempoly's Gear6 and velocity Verlet at this dt stay inside it)",
    "engine_t_c": "the exit is placed between steps by linear interpolation of δ: within dt; after the "
    "clamp, the free flight t_free adds its share of the exit velocity's error, t_free·(e tolerance)/e",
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
                "tier": "exact",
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
                "tier": "exact",
                "description": c["notes"],
                "input": inputs,
                "expected": expected,
            }
        )
    for c in load["collisions"]["cases"]:
        cases.append(
            {
                "id": f"collision/{c['name']}",
                "kind": "collision",
                "tier": "exact",
                "description": c["theory"],
                "input": c["input"],
                "expected": {n: _quantity(c[n], WHY["collision"]) for n in ("t_c", "e")},
            }
        )
    for c in load["collisions"]["cases"]:
        engine = c["engine"]
        method = c["t_c"]["method"] + "; the tolerance for a code that time-steps at dt_s"
        expected = {
            n: {
                "value": c[n]["value"],
                "unit": c[n]["unit"],
                "tolerance": {"absolute": engine[f"{n}_tolerance"]},
                "why": WHY[f"engine_{n}"],
                "method": method,
            }
            for n in ("t_c", "e")
        }
        cases.append(
            {
                "id": f"collision/{c['name']}, engine dt",
                "kind": "collision",
                "tier": "engine",
                "description": c["theory"] + f"; time-stepped at dt = {engine['dt_s']:.3g} s (t_c/50)",
                "input": {**c["input"], "dt_s": engine["dt_s"]},
                "expected": expected,
            }
        )
    cases += _trajectory_cases()
    return {
        "format": CASES_FORMAT,
        "version": CASES_VERSION,
        "dempoly_version": __version__,
        "conventions": "SI units; docs/conformance.md states every convention (docs/design.md §1–5): bodies "
        "are prisms of thickness thickness_m; the normal points from i (P, body 0) into j (Q, body 1 or the "
        "wall); forces are those on j (i gets −F); torques about the centres of mass; tangential spring xi "
        "after one step of dt_s from 0; tiers: exact (a careful independent implementation), engine (a "
        "code that time-steps at the stated dt)",
        "produced_by": "python validation/reference_data/generate.py && python "
        "validation/reference_data/conformance.py (dempoly.conformance.build_cases)",
        "cases": cases,
    }


def _trajectory_scenes() -> list[dict]:
    """Inputs of the trajectory cases, each chosen because a plausible mistake passes without it: wall
    contacts that land and rest, a thickness and density other than 1 m and 5000 kg/m³, friction over
    many steps with the clamp, a fixed body, the reduced length against a wall, body–body impacts with
    rotation, Gear6."""
    from dempoly.geometry import regular_polygon

    def body(vertices, position, velocity=(0.0, 0.0), omega=0.0, density=5000.0, fixed=False):
        return {
            "vertices_about_centroid": np.asarray(vertices).tolist(),
            "position": list(position),
            "angle": 0.0,
            "velocity": list(velocity),
            "omega": omega,
            "density_kg_m3": density,
            "fixed": fixed,
        }

    def params(**changes):
        return {"Y": 1e7, "gamma_n": 0.1, "mu": 0.3, "k_t": 0.1, "length": "paper", "tensile": True} | changes

    g12 = regular_polygon(12, 0.5e-3)
    square = np.array([[-0.5e-3, -0.5e-3], [0.5e-3, -0.5e-3], [0.5e-3, 0.5e-3], [-0.5e-3, 0.5e-3]])
    floor = [[-5e-3, -1e-3], [5e-3, -1e-3], [5e-3, 0.0], [-5e-3, 0.0]]
    spinning = {
        "params": params(gamma_n=0.05, mu=0.5),
        "thickness_m": 1.0,
        "gravity": [0.0, 0.0],
        "dt_s": 2e-6,
        "steps": 1200,
        "sample_every": 100,
        "bodies": [
            body(square, (-1.2e-3, 0.2e-3), velocity=(0.3, 0.0), omega=50.0),
            body(regular_polygon(6, 0.6e-3), (0.0, 0.0)),
        ],
        "walls": [],
    }
    return [
        {
            "id": "trajectory/three 12-gons land and rest on a floor",
            "requires": (
                "wall contact steps",
                "body contact steps",
                "capped steps",
                "stuck steps",
                "spring sign changes",
                "contacts at the end",
            ),  # fmt: skip
            "description": "three 1 mm 12-gons (thickness 0.5 m, density 10000 kg/m³) dropped 2–10 µm onto a "
            "floor (a wall) and onto each other, μ = 0.3, the reduced length: all three rest in contact at "
            "the end",
            "input": {
                "params": params(length="reduced"),
                "thickness_m": 0.5,
                "gravity": [0.0, -9.81],
                "dt_s": 2e-6,
                "integrator": "verlet",
                "steps": 2500,
                "sample_every": 125,
                "bodies": [
                    body(g12, (-0.52e-3, 0.5e-3 + 10e-6), density=10000.0),
                    body(g12, (0.52e-3, 0.5e-3 + 2e-6), omega=20.0, density=10000.0),
                    body(g12, (0.0, 1.4e-3), velocity=(0.0, -0.05), density=10000.0),
                ],
                "walls": [floor],
            },
        },
        {
            "id": "trajectory/a spinning 12-gon rocks and rolls on a fixed block",
            "requires": (
                "body contact steps",
                "capped steps",
                "stuck steps",
                "clamped steps",
                "spring sign changes",
                "contacts at the end",
            ),  # fmt: skip
            "description": "a 1 mm 12-gon thrown vertex first at 0.03 m/s, spinning forward faster than it "
            "rolls, onto a fixed 4 mm × 1 mm block "
            "(a body, not a wall), μ = 0.5, tensile off: slip, stick and slip again, the tangential spring "
            "changing sign, the Coulomb cap with the damping on, the clamp at each rebound",
            "input": {
                "params": params(mu=0.5, tensile=False),
                "thickness_m": 1.0,
                "gravity": [0.0, -9.81],
                "dt_s": 2e-6,
                "integrator": "verlet",
                "steps": 2000,
                "sample_every": 100,
                "bodies": [
                    body(g12, (0.0, 0.5e-3 + 1e-6), velocity=(0.03, -0.02), omega=-100.0),
                    body(
                        [[-2e-3, -0.5e-3], [2e-3, -0.5e-3], [2e-3, 0.5e-3], [-2e-3, 0.5e-3]],
                        (0.0, -0.5e-3),
                        fixed=True,
                    ),
                ],  # fmt: skip
                "walls": [],
            },
        },
        {
            "id": "trajectory/a spinning square strikes a hexagon",
            "requires": ("body contact steps", "capped steps", "stuck steps", "spring sign changes"),
            "description": "no gravity; a 1 mm square at 0.3 m/s, spinning, strikes a resting hexagon "
            "off-centre, μ = 0.5, velocity Verlet",
            "input": {**spinning, "integrator": "verlet"},
        },
        {
            "id": "trajectory/a spinning square strikes a hexagon, Gear6",
            "requires": ("body contact steps", "capped steps", "stuck steps", "spring sign changes"),
            "description": "the same impact integrated by the paper's Gear predictor–corrector "
            "(c0 = 3/16); no force acts in the first steps, so r_3…r_5 start at 0",
            "input": {**spinning, "integrator": "gear6"},
        },
    ]


def trajectory_scene(inputs: dict, gravity=None):
    """The `Scene` of a trajectory case's input (or of a collision case's, with ``gravity`` (0, 0))."""
    from dempoly.contact import ContactParams
    from dempoly.scene import Scene

    gravity = inputs["gravity"] if gravity is None else gravity
    scene = Scene(gravity, ContactParams(**inputs["params"]), inputs["thickness_m"])
    for b in inputs["bodies"]:
        scene.add_body(
            b["vertices_about_centroid"], b["position"], b["angle"], b["velocity"], b["omega"],
            b["density_kg_m3"], fixed=b["fixed"],
        )  # fmt: skip
    for w in inputs["walls"]:
        scene.add_wall(w)
    return scene


# Relative perturbation of the accelerations in the ensemble that sets a trajectory's tolerance: the
# force cases' relative tolerance (validation/reference_data/generate.py FORCE_RTOL).
TRAJECTORY_FORCE_RTOL = 1e-10


def _trajectory(
    inputs: dict, noise_seed: int | None = None, bias: float = 0.0, log: list | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Sampled positions (S, N, 2) and angles (S, N) of a trajectory case; with ``noise_seed``, every
    acceleration is perturbed by a relative TRAJECTORY_FORCE_RTOL of random sign, with ``bias`` by that
    constant relative amount (the ensemble that sets the tolerance); ``log`` collects each step's
    contacts (what the case exercises)."""
    from dempoly.integrators import Gear6, Verlet
    from dempoly.simulation import Simulation

    chosen = {"any": "verlet"} | {order: name for order, (name, _) in ORDERS.items()}
    base = {"verlet": Verlet, "gear6": Gear6}[chosen.get(inputs["integrator"], inputs["integrator"])]
    integrator = base()
    if noise_seed is not None or bias:
        rng = np.random.default_rng(noise_seed)

        class Noisy(base):
            def step(self, q, qdot, extra, accel, dt, has_aux=False):
                def noisy(y, ydot):
                    a, aux = accel(y, ydot)
                    if bias:
                        return a * (1.0 + bias), aux
                    return a * (1.0 + TRAJECTORY_FORCE_RTOL * rng.choice((-1.0, 1.0), a.shape)), aux

                return super().step(q, qdot, extra, noisy, dt, has_aux)

        integrator = Noisy()
    sim = Simulation(
        trajectory_scene(inputs), inputs["dt_s"], integrator, engine="reference", dt_check="ignore"
    )
    samples = [sim.state.q.copy()]
    for _ in range(inputs["steps"] // inputs["sample_every"]):
        if log is None:
            sim.run(steps=inputs["sample_every"])
        else:
            for _ in range(inputs["sample_every"]):
                sim.step()
                log.append(sim.contacts())
        samples.append(sim.state.q.copy())
    q = np.array(samples)
    return q[..., :2], q[..., 2]


def _exercised(inputs: dict, log: list) -> dict:
    """What a trajectory's contacts do, step by step (from dempoly's run: the generator requires each
    case to do what its description says)."""
    mu = inputs["params"]["mu"]
    out = {"wall contact steps": 0, "body contact steps": 0, "capped steps": 0, "stuck steps": 0,
           "clamped steps": 0, "spring sign changes": 0, "contacts at the end": 0}  # fmt: skip
    last_sign = {}
    for c in log:
        for k in range(len(c.i)):
            wall = c.j[k] < 0
            out["wall contact steps" if wall else "body contact steps"] += 1
            f_n, xi = float(c.fn[k]), float(c.ft[k])
            if f_n == 0.0:
                out["clamped steps"] += 1
            if mu > 0 and f_n > 0:
                if abs(xi) >= mu * f_n * (1 - 1e-12):
                    out["capped steps"] += 1
                else:
                    out["stuck steps"] += 1
            key = (int(c.i[k]), int(c.j[k]))
            if xi != 0.0:
                if key in last_sign and last_sign[key] != (xi > 0):
                    out["spring sign changes"] += 1
                last_sign[key] = xi > 0
    out["contacts at the end"] = len(log[-1].i)
    return out


def _trajectory_cases(ensemble: int = 6) -> list[dict]:
    cases = []
    for scene in _trajectory_scenes():
        inputs, requires = scene["input"], scene.pop("requires")
        log: list = []
        position, angle = _trajectory(inputs, log=log)
        exercised = _exercised(inputs, log)
        if missing := [name for name in requires if not exercised[name]]:
            raise RuntimeError(f"{scene['id']} does not do what it is for: no {missing} ({exercised})")
        spread_x = np.zeros(len(position))
        spread_a = np.zeros(len(position))
        members = [{"noise_seed": k} for k in range(ensemble)]
        members += [{"bias": TRAJECTORY_FORCE_RTOL}, {"bias": -TRAJECTORY_FORCE_RTOL}]
        for member in members:
            px, pa = _trajectory(inputs, **member)
            spread_x = np.maximum(spread_x, np.max(np.abs(px - position), axis=(1, 2)))
            spread_a = np.maximum(spread_a, np.max(np.abs(pa - angle), axis=1))
        size = 1e-3  # the bodies' size (m); angles: 1e-12 rad
        method = (
            f"dempoly's numpy engine (bit-identical to its reference engine), {inputs['integrator']}; "
            f"what its contacts do: {exercised}"
        )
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
        cases.append({**scene, "kind": "trajectory", "tier": "exact", "expected": expected})
    stack = _stack_case()
    return cases + [stack] + _oscillating_stack_cases(stack)


# The engine tier's trajectories by order: the integrator a code may use, dempoly's scheme of that order.
ORDERS = {"second order": ("verlet", 2), "fifth order": ("gear6", 5)}


def _oscillating_stack_cases(stack: dict, refine: int = 8) -> list[dict]:
    """The stack of `_stack_case` released pressed halfway from touching to rest (so that its contacts stay
    closed and smooth), for 1000 steps: the engine tier for schemes of a given order.

    The value is Gear6 at dt/``refine`` (its error there is 8⁵ times smaller: below rounding); the
    tolerance at every sample after the first is 10 × the largest error of dempoly's scheme of that order
    at dt (velocity Verlet, Gear6), whose observed order between dt and dt/2 the method records: another
    consistent scheme of that order has an error of that size, its own constant within the factor 10.
    """
    (_, y1), (_, y2) = stack["expected"]["position"]["value"][1]
    side = 1e-3
    d1, d2 = side / 2 - y1, y1 + side - y2
    base = {**stack["input"], "steps": 1000, "sample_every": 50}
    base["bodies"] = [
        base["bodies"][0] | {"position": [0.0, y1 + d1 / 2]},
        base["bodies"][1] | {"position": [0.0, y2 + d1 / 2 + d2 / 2]},
    ]

    def run(integrator: str, k: int) -> np.ndarray:
        inputs = {**base, "integrator": integrator, "dt_s": base["dt_s"] / k, "steps": base["steps"] * k,
                  "sample_every": base["sample_every"] * k}  # fmt: skip
        return _trajectory(inputs)[0]

    reference = run("gear6", refine)
    cases = []
    for order, (integrator, p) in ORDERS.items():
        errors = [float(np.max(np.abs(run(integrator, k) - reference))) for k in (1, 2)]
        observed = math.log2(errors[0] / errors[1])
        if observed < p - 0.5:
            raise RuntimeError(f"{integrator} shows order {observed:.2f} on the stack, not {p}")
        bound = [0.0] + [10 * errors[0]] * (len(reference) - 1)
        why = (
            f"10 × the largest error of dempoly's {integrator} at dt_s ({errors[0]:.3g} m; observed order "
            f"{observed:.2f} between dt and dt/2): a consistent {order} scheme's error at this dt"
        )
        method = f"dempoly's Gear6 at dt_s/{refine} (its error below rounding)"
        cases.append(
            {
                "id": f"trajectory/two squares oscillate in a stack, {order}",
                "kind": "trajectory",
                "tier": "engine",
                "description": "the stack of 'two squares settle into a stack on a floor' released pressed "
                f"halfway to rest, its contacts closed throughout: any consistent {order} scheme at dt_s "
                "passes by its error bound",
                "input": {**base, "integrator": order},
                "expected": {
                    "position": {"value": reference.tolist(), "unit": "m", "method": method, "why": why,
                                 "tolerance": {"absolute": bound}},
                    "angle": {
                        "value": np.zeros(reference.shape[:2]).tolist(),
                        "unit": "rad",
                        "method": "symmetric: no torque",
                        "why": "the contacts are symmetric about the bodies' axes: only rounding turns them",
                        "tolerance": {"absolute": [0.0] + [1e-12] * (len(reference) - 1)},
                    },
                },
            }
        )  # fmt: skip
    return cases


def _stack_case() -> dict:
    """Two equal squares released touching, one on the other on a floor, settle into the stack whose
    depths have a closed form (the engine tier: any consistent, stable scheme ends at this fixed point).

    Face on, A = s δ and l = 2(s − δ) for the floor (4|r_i|, |r_i| = (s − δ)/2) and for the pair
    (2(|r_1| + |r_2|), both (s − δ)/2): Y s δ/(2(s − δ)) = F gives δ = 2 F s/(Y s + 2 F), with F = (m_1 +
    m_2) g at the floor and m_2 g between them. The tolerance: the slowest mode of the linearized
    two-mass chain (stiffness dF/dδ = Y s²/(2(s − δ)²), damping γ_n sqrt(Y m_red)) decays as exp(−η t);
    10 × cond(modes) × the initial distance × exp(−η t), at least 1e-12 of the size (1e-15 m).
    """
    side, rho, thickness, g, gamma, Y = 1e-3, 10000.0, 0.5, 9.81, 0.5, 1e7
    dt, steps = 2e-6, 3000
    m = rho * side * side * thickness
    square = [[-side / 2, -side / 2], [side / 2, -side / 2], [side / 2, side / 2], [-side / 2, side / 2]]

    def depth(force: float) -> float:
        return 2 * force * side / (Y * side + 2 * force)

    d1, d2 = depth(2 * m * g), depth(m * g)
    y1 = side / 2 - d1
    y2 = y1 + side - d2
    k1, k2 = (Y * side**2 / (2 * (side - d) ** 2) for d in (d1, d2))
    c1, c2 = gamma * math.sqrt(Y * m), gamma * math.sqrt(Y * m / 2)
    stiffness = np.array([[k1 + k2, -k2], [-k2, k2]]) / m
    damping = np.array([[c1 + c2, -c2], [-c2, c2]]) / m
    system = np.block([[np.zeros((2, 2)), np.eye(2)], [-stiffness, -damping]])
    rates, modes = np.linalg.eig(system)
    eta = float(-np.max(rates.real))
    start = np.array([side / 2, 3 * side / 2])
    distance = float(np.hypot(*(start - [y1, y2])))
    # the modes' condition in the state (x, v/ω) scaled to one size, ω = sqrt(k_1/m)
    scaled = np.diag([1.0, 1.0, math.sqrt(m / k1), math.sqrt(m / k1)]) @ modes
    bound = max(10 * float(np.linalg.cond(scaled)) * distance * math.exp(-eta * steps * dt), 1e-12 * side)
    body = {"angle": 0.0, "velocity": [0.0, 0.0], "omega": 0.0, "density_kg_m3": rho, "fixed": False}
    inputs = {
        "params": {"Y": Y, "gamma_n": gamma, "mu": 0.0, "k_t": 0.1, "length": "paper", "tensile": True},
        "thickness_m": thickness,
        "gravity": [0.0, -g],
        "dt_s": dt,
        "integrator": "any",
        "steps": steps,
        "sample_every": steps,
        "bodies": [
            body | {"vertices_about_centroid": square, "position": [0.0, float(start[0])]},
            body | {"vertices_about_centroid": square, "position": [0.0, float(start[1])]},
        ],
        "walls": [[[-5e-3, -1e-3], [5e-3, -1e-3], [5e-3, 0.0], [-5e-3, 0.0]]],
    }
    method = "closed form of the resting stack (docstring of dempoly.conformance._stack_case)"
    why = (
        f"the slowest mode of the linearized stack decays at η = {eta:.4g} 1/s: after {steps} steps the "
        f"distance from rest is below cond(modes)·{distance:.3g} m·exp(−η t) (the modes in (x, v/ω), "
        "ω = sqrt(k_1/m)); 10 × that, at least 1e-15 m"
    )
    return {
        "id": "trajectory/two squares settle into a stack on a floor",
        "kind": "trajectory",
        "tier": "engine",
        "description": "two 1 mm squares (thickness 0.5 m, density 10000 kg/m³) released touching, one on "
        "the other, on a floor, μ = 0, γ_n = 0.5: any consistent, stable integrator at dt_s ends at rest, "
        "at depths with a closed form",
        "input": inputs,
        "expected": {
            "position": {
                "value": [[[0.0, float(start[0])], [0.0, float(start[1])]], [[0.0, y1], [0.0, y2]]],
                "unit": "m",
                "method": method,
                "why": why,
                "tolerance": {"absolute": [0.0, bound]},
            },
            "angle": {
                "value": [[0.0, 0.0], [0.0, 0.0]],
                "unit": "rad",
                "method": "symmetric: no torque",
                "why": "the contacts are symmetric about the bodies' axes: only rounding turns them",
                "tolerance": {"absolute": [0.0, 1e-12]},
            },
        },
    }


def impact_scene(inputs: dict):
    """The `Scene` of a collision case's input: a trajectory's bodies and walls without gravity."""
    return trajectory_scene(inputs, gravity=(0.0, 0.0))


def _impact_depth(inputs: dict, q: np.ndarray, qdot: np.ndarray, start: np.ndarray) -> tuple[float, float]:
    """δ = n·(Δc_i − Δc_j) and its rate: how far i has moved towards j along the line of impact since the
    touch at t = 0 (a fixed body or a wall does not move)."""
    n = np.asarray(inputs["line_of_impact"], dtype=float)
    shift = q[:, :2] - start
    if len(inputs["bodies"]) == 2 and not inputs["bodies"][1]["fixed"]:
        return float(n @ (shift[0] - shift[1])), float(n @ (qdot[0, :2] - qdot[1, :2]))
    return float(n @ shift[0]), float(n @ qdot[0, :2])


def engine_collision(inputs: dict, dt: float, integrator: str = "gear6") -> dict:
    """t_c (s) and e of an impact time-stepped by dempoly at ``dt`` (the engine tier, docs/conformance.md).

    The bodies touch at t = 0; the run goes on until δ (`_impact_depth`) is negative and falling; the exit
    lies between the last two steps, by linear interpolation of δ; e = −δ'/v after it.
    """
    from dempoly.simulation import Simulation

    sim = Simulation(impact_scene(inputs), dt, integrator, engine="reference", dt_check="ignore")
    start = sim.state.q[:, :2].copy()
    depths = [0.0]
    while True:
        sim.step()
        depth, rate = _impact_depth(inputs, sim.state.q, sim.state.qdot, start)
        depths.append(depth)
        if depth < 0.0 and rate < 0.0:
            break
        if sim.state.step > 10**5:
            raise RuntimeError("the engine's collision did not end in 1e5 steps")
    k = len(depths) - 1
    return {
        "t_c": (k - 1) * dt + dt * depths[k - 1] / (depths[k - 1] - depths[k]),
        "e": -rate / inputs["impact_speed_m_s"],
    }


def _world(record) -> np.ndarray:
    """World vertices R(angle)·vertices + position of a scene's body record (m)."""
    c, s = math.cos(record.angle), math.sin(record.angle)
    return record.vertices @ np.array([[c, -s], [s, c]]).T + record.position


def ode_collision(inputs: dict, rtol: float = 1e-13) -> dict:
    """t_c (s) and e of an impact from the contact ODE with dempoly's own geometry and law (the exact tier).

    δ is the depth of i in j along the line of impact n; at each δ the bodies are placed (i moved by δ n
    from the touch) and `dempoly.overlap.overlap` gives A and the force point, the contact law's functions
    l, m_red, F_e and F_v. The ODE m_red δ'' = −F_n starts at δ = 0, δ' = v with the damping on; the exit
    is the event δ = 0. Beyond δ = 0 the elastic force is continued oddly, F_e(−δ) = −F_e(δ), so that the
    solver meets no jump at the exit; with the clamp (tensile off) F_n = 0 is an event too, after which the
    bodies fly apart freely until δ = 0 (docs/conformance.md).
    """
    from scipy.integrate import solve_ivp

    from dempoly.contact import (
        characteristic_length,
        damping_force,
        elastic_force,
        reduced_mass,
        wall_characteristic_length,
    )
    from dempoly.overlap import overlap

    scene = impact_scene(inputs)
    p = scene.params
    n = np.asarray(inputs["line_of_impact"], dtype=float)
    speed = inputs["impact_speed_m_s"]
    mi = scene.bodies[0].mass
    wall = not len(scene.bodies) == 2
    mj = math.inf if wall else scene.bodies[1].mass
    m_red = reduced_mass(mi, mj)
    ci0 = np.asarray(scene.bodies[0].position, dtype=float)
    Pi = _world(scene.bodies[0])
    if wall:
        Q, cj = np.asarray(scene.walls[0], dtype=float), None
    else:
        Q, cj = _world(scene.bodies[1]), np.asarray(scene.bodies[1].position, dtype=float)

    def elastic(depth: float) -> float:
        o = overlap(Pi + depth * n, Q)
        if o is None:
            return 0.0
        ri = float(np.hypot(*(o.centroid - (ci0 + depth * n))))
        if wall:
            length = wall_characteristic_length(ri)
        else:
            length = characteristic_length(ri, float(np.hypot(*(o.centroid - cj))), p.length == "reduced")
        return elastic_force(o.area, length, p.Y)

    def force(y) -> float:
        f_e = elastic(y[0]) if y[0] >= 0.0 else -elastic(-y[0])
        return f_e + float(damping_force(-y[1], m_red, p.Y, p.gamma_n))

    def separated(_t, y):
        return y[0]

    def clamped(_t, y):
        return force(y)

    separated.terminal = clamped.terminal = True
    separated.direction = clamped.direction = -1
    size = float(np.max(np.ptp(Pi, axis=0)))
    sol = solve_ivp(
        lambda _t, y: [y[1], -force(y) / m_red],
        (0.0, 1e3 * size / speed),
        [0.0, speed],
        method="DOP853",
        rtol=rtol,
        atol=[rtol * 1e-3 * size, rtol * 1e-3 * speed],
        events=[separated] if p.tensile else [separated, clamped],
    )
    if sol.status != 1:
        raise RuntimeError(f"the contact ODE did not end: {sol.message}")
    if len(sol.t_events[0]):
        return {"t_c": float(sol.t_events[0][0]), "e": -float(sol.y_events[0][0][1]) / speed}
    depth, rate = sol.y_events[1][0]
    return {"t_c": float(sol.t_events[1][0] + depth / -rate), "e": -float(rate) / speed}


def dempoly_answers(cases: dict) -> dict:
    """dempoly's own answers to every case, as an answers file: overlaps by `dempoly.overlap.overlap`, forces
    by the reference engine's first evaluation, exact-tier collisions by `ode_collision` (dempoly's geometry
    and law in an ODE solve), engine-tier ones by `engine_collision` (time-stepped by Gear6 at the case's
    dt), trajectories by the numpy engine with the case's integrator."""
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
                    b["vertices_about_centroid"], b["position"], b["angle"], b["velocity"], b["omega"],
                    inp["density_kg_m3"], fixed=b["fixed"],
                )  # fmt: skip
            if inp["wall"] is not None:
                scene.add_wall(inp["wall"])
            c = Simulation(scene, inp["dt_s"], engine="reference", dt_check="ignore").contacts()
            point, force = c.point[0], c.force[0]
            r_i = point - np.asarray(inp["bodies"][0]["position"])
            r_j = point - np.asarray(inp["bodies"][1]["position"]) if inp["wall"] is None else None
            answers[case["id"]] = {
                "area": float(c.area[0]),
                "force_point": point.tolist(),
                "normal": c.normal[0].tolist(),
                "f_n": float(c.fn[0]),
                "xi": float(c.ft[0]),
                "force_on_j": force.tolist(),
                "torque_i": float(r_i[0] * -force[1] - r_i[1] * -force[0]),
                "torque_j": 0.0 if r_j is None else float(r_j[0] * force[1] - r_j[1] * force[0]),
            }
        elif case["kind"] == "collision":
            if case["tier"] == "exact":
                answers[case["id"]] = ode_collision(inp)
            else:
                answers[case["id"]] = engine_collision(inp, inp["dt_s"])
        elif case["kind"] == "trajectory":
            position, angle = _trajectory(inp)
            answers[case["id"]] = {"position": position.tolist(), "angle": angle.tolist()}
    return {
        "format": ANSWERS_FORMAT,
        "version": ANSWERS_VERSION,
        "code": f"dempoly {__version__}",
        "answers": answers,
    }
