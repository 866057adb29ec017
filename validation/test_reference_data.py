"""Validation case `reference_data` (issue 3, case 8): the reference data for other codes.

`validation/reference_data/*.json` holds overlaps, two-body forces and torques, and collision times
and restitution coefficients, each value with its unit, tolerance and method (see
`reference_data/generate.py`). The cases here

1. regenerate every file and compare each value with the stored one within the stored tolerance
   (and the inputs exactly): the data still say what their generator says;
2. check dempoly against the data: `overlap` and `overlap_batch` on the pairs, both engines' forces and
   torques on the two-body states, and the reference engine's collisions against the ODE's.
"""

from __future__ import annotations

import json
import math

import numpy as np

from dempoly import ContactParams, Scene, Simulation, overlap, overlap_batch

from .reference_data.generate import FILES, HERE, generate

ENGINES = ("reference", "numpy")


def _load() -> dict[str, dict]:
    return {stem: json.loads((HERE / f"{stem}.json").read_text()) for stem in FILES}


def _is_value(x) -> bool:
    return isinstance(x, dict) and {"value", "unit", "tolerance", "method"} <= set(x)


def _within(measured, stored: dict) -> tuple[bool, float]:
    """Whether ``measured`` (scalar, list or None) is within ``stored``'s tolerance; and err/tolerance."""
    expected = stored["value"]
    if expected is None or measured is None:
        return expected is None and measured is None, 0.0
    a, b = np.asarray(measured, dtype=float), np.asarray(expected, dtype=float)
    if a.shape != b.shape:
        return False, math.inf
    error = float(np.max(np.abs(a - b))) if a.size else 0.0
    tol = stored["tolerance"]
    allowed = tol.get("absolute", 0.0) + tol.get("relative", 0.0) * float(
        np.max(np.abs(b)) if b.size else 0.0
    )
    if allowed == 0.0:
        return error == 0.0, 0.0 if error == 0.0 else math.inf
    return error <= allowed, error / allowed


def _compare(stored: dict, fresh: dict, where: str, out: list) -> None:
    """Walk two JSON trees: values within tolerance, everything else equal."""
    if _is_value(stored):
        ok, ratio = _within(fresh["value"] if _is_value(fresh) else None, stored)
        out.append({"where": where, "ok": ok, "ratio": ratio})
        return
    if isinstance(stored, dict):
        if set(stored) != set(fresh):
            out.append({"where": where, "ok": False, "ratio": math.inf, "why": "different keys"})
            return
        for k in stored:
            if k in ("dempoly_version", "ode_spread"):  # the offline convergence study: not regenerated
                continue
            _compare(stored[k], fresh[k], f"{where}.{k}", out)
        return
    if isinstance(stored, list) and stored and isinstance(stored[0], dict) and "name" in stored[0]:
        names = [c["name"] for c in stored]
        if names != [c["name"] for c in fresh]:
            out.append({"where": where, "ok": False, "ratio": math.inf, "why": "different cases"})
            return
        for s, f in zip(stored, fresh, strict=True):
            _compare(s, f, f"{where}[{s['name']}]", out)
        return
    same = json.loads(json.dumps(stored)) == json.loads(json.dumps(fresh))
    out.append({"where": where, "ok": same, "ratio": 0.0 if same else math.inf, "why": "input"})


def test_reference_data_regenerates(report, mode):
    with report.case(
        "reference_data.regenerate",
        setup="regenerate overlaps.json, forces.json and collisions.json with reference_data/generate.py "
        "(the collisions without the offline convergence study of several ODE methods) and compare with the "
        "committed files",
        theory="each number is produced by exact rational arithmetic, the closed-form contact law, the "
        "contact ODE (scipy) or dempoly's reference engine at a stated dt; each must come out within its "
        "own stated tolerance, every input exactly",
    ) as case:
        stored, fresh = _load(), generate(sweep=False)
        checks: list[dict] = []
        for stem in FILES:
            _compare(stored[stem], json.loads(json.dumps(fresh[stem])), stem, checks)
        values = [c for c in checks if c.get("why") != "input"]
        bad = [c for c in checks if not c["ok"]]
        schema = [
            f"{stem}[{c['name']}].{k}"
            for stem in FILES
            for c in stored[stem]["cases"]
            for k, v in c.items()
            if isinstance(v, dict) and "value" in v and not _is_value(v)
        ]
        case.record(
            measured=max((c["ratio"] for c in values), default=math.inf),
            expected="<= 1 (|regenerated − stored| / tolerance)",
            tolerance=1.0,
            passed=not bad and not schema and len(values) > 100,
            details={
                "why": "each value's own tolerance, written next to it in the JSON",
                "values_compared": len(values),
                "inputs_compared": len(checks) - len(values),
                "mismatches": bad[:20],
                "values_without_unit_tolerance_or_method": schema,
                "cases": {stem: len(stored[stem]["cases"]) for stem in FILES},
            },
        )
    assert case.passed, case.summary


def test_reference_data_overlaps_dempoly(report, mode):
    data = _load()["overlaps"]
    with report.case(
        "reference_data.overlaps",
        setup="dempoly's overlap() and overlap_batch() (all pairs in one call) on the pairs of overlaps.json",
        theory="the stored exact area, force point and normal, within their stated tolerances; touching "
        "pairs give no contact",
    ) as case:
        cases = data["cases"]
        P = [np.array(c["P"]) for c in cases]
        Q = [np.array(c["Q"]) for c in cases]
        width = max(max(map(len, P)), max(map(len, Q)))

        def padded(polys):
            out = np.array([np.vstack([p, np.repeat(p[-1:], width - len(p), axis=0)]) for p in polys])
            return out, np.array([len(p) for p in polys])

        batch = overlap_batch(*padded(P), *padded(Q))
        rows, worst, ok = [], 0.0, True
        for k, c in enumerate(cases):
            o = overlap(P[k], Q[k])
            if not c["contact"]:
                good = o is None and not batch.hit[k]
                rows.append({"name": c["name"], "ok": good})
                ok &= good
                continue
            results = {
                "overlap": (o.area, o.centroid, o.normal) if o is not None else None,
                "overlap_batch": (batch.area[k], batch.centroid[k], batch.normal[k])
                if batch.hit[k]
                else None,
            }
            for label, result in results.items():
                if result is None:
                    rows.append({"name": c["name"], "function": label, "ok": False, "why": "no contact"})
                    ok = False
                    continue
                checks = [
                    _within(result[0], c["area"]),
                    _within(result[1], c["force_point"]),
                    _within(result[2], c["normal"]),
                ]
                good = all(g for g, _ in checks)
                worst = max([worst] + [r for _, r in checks])
                ok &= good
                rows.append(
                    {"name": c["name"], "function": label, "ratios": [r for _, r in checks], "ok": good}
                )
        case.record(
            measured=worst,
            expected="<= 1 (error / stored tolerance)",
            tolerance=1.0,
            passed=ok,
            details={"why": "the tolerances stored with the data (generate.py)", "table": rows},
        )
    assert case.passed, case.summary


def _force_scene(c: dict) -> Scene:
    scene = Scene(gravity=(0.0, 0.0), params=ContactParams(**c["params"]), thickness=c["thickness_m"])
    for b in c["bodies"]:
        scene.add_body(
            b["vertices_about_centroid"],
            b["position"],
            angle=b["angle"],
            velocity=b["velocity"],
            omega=b["omega"],
            density=c["density_kg_m3"],
            fixed=b["fixed"],
        )
    if c["wall"] is not None:
        scene.add_wall(c["wall"])
    return scene


def _torque_j(c: dict, contacts, ev) -> float:
    """The torque on j: the engine's, or for a fixed body (the engine leaves it out: it never turns) r_j × F
    from the contact table; 0 for a wall."""
    if c["wall"] is not None:
        return 0.0
    if not c["bodies"][1]["fixed"]:
        return ev.torque[1]
    r = contacts["point"][0] - np.asarray(c["bodies"][1]["position"])
    f = contacts["force"][0]
    return float(r[0] * f[1] - r[1] * f[0])


def test_reference_data_forces_dempoly(report, mode):
    data = _load()["forces"]
    with report.case(
        "reference_data.forces",
        setup="each two-body state of forces.json set up as a Scene; forces evaluated before any step "
        f"(Simulation.contacts and the engine's torques) with the engines {ENGINES}",
        theory="the stored closed-form values (contact law of docs/design.md §4 on the exact overlap), "
        "within their tolerances",
    ) as case:
        rows, worst, ok = [], 0.0, True
        for c in data["cases"]:
            for engine in ENGINES:
                sim = Simulation(_force_scene(c), c["dt_s"], engine=engine, dt_check="ignore")
                s = sim.state
                contacts = sim.contacts()
                ev = sim.engine.evaluate(
                    s.q,
                    s.qdot,
                    sim.neighbour_list.candidates(s.q[:, 0:2]),
                    s.history,
                    sim.dt,
                    friction=sim.friction,
                    rotation=sim.rotation,
                )
                if contacts["i"].size != 1:
                    rows.append({"name": c["name"], "engine": engine, "ok": False, "why": "not one contact"})
                    ok = False
                    continue
                measured = {
                    "area": contacts["area"][0],
                    "force_point": contacts["point"][0],
                    "normal": contacts["normal"][0],
                    "f_n": contacts["fn"][0],
                    "xi": contacts["ft"][0],
                    "force_on_j": contacts["force"][0],
                    "torque_i": ev.torque[0],
                    "torque_j": _torque_j(c, contacts, ev),
                }
                ratios = {k: _within(v, c[k]) for k, v in measured.items()}
                good = all(g for g, _ in ratios.values())
                worst = max([worst] + [r for _, r in ratios.values()])
                ok &= good
                rows.append(
                    {
                        "name": c["name"],
                        "engine": engine,
                        "ratios": {k: r for k, (_, r) in ratios.items()},
                        "ok": good,
                    }
                )
        case.record(
            measured=worst,
            expected="<= 1 (error / stored tolerance)",
            tolerance=1.0,
            passed=ok,
            details={"why": "the tolerances stored with the data (generate.py)", "table": rows},
        )
    assert case.passed, case.summary


def test_reference_data_collisions_engine_vs_ode(report, mode):
    data = _load()["collisions"]
    with report.case(
        "reference_data.collisions",
        setup="collisions.json: the reference engine's t_c and e at dt = t_c/50 (Gear6 and velocity Verlet) "
        "against the contact ODE's",
        theory="the engine integrates the same law: e within one step's damping impulse at each end "
        "(2 γ_n sqrt(Y/m_red) dt), t_c within dt plus, after the clamp, the free flight's share of e's error",
    ) as case:
        rows, worst, ok = [], 0.0, True
        for c in data["cases"]:
            for integrator in ("gear6", "verlet"):
                e_ok, e_ratio = _within(
                    c[f"engine_{integrator}_e"]["value"],
                    {**c["e"], "tolerance": c[f"engine_{integrator}_e"]["tolerance"]},
                )
                t_ok, t_ratio = _within(
                    c[f"engine_{integrator}_t_c"]["value"],
                    {**c["t_c"], "tolerance": c[f"engine_{integrator}_t_c"]["tolerance"]},
                )
                worst = max(worst, e_ratio, t_ratio)
                ok &= e_ok and t_ok
                rows.append(
                    {"name": c["name"], "integrator": integrator, "e_ratio": e_ratio, "t_c_ratio": t_ratio,
                     "ok": e_ok and t_ok}
                )  # fmt: skip
        case.record(
            measured=worst,
            expected="<= 1 (|engine − ODE| / engine tolerance)",
            tolerance=1.0,
            passed=ok and len(rows) > 0,
            details={"why": "the engine tolerances stored with the data", "table": rows},
        )
    assert case.passed, case.summary
