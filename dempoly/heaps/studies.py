"""Studies of what builds a dip (issue 19), each an ensemble on `run_jobs` with its criterion fixed here
before any heap is built, and a page (``validation/studies/<study>/``).

Study a, *disorder* (Luding, PRE 55, 4720, 1997): h1 at μ = 0 relaxed by FIRE, base 97 (top row one
particle), sizes disordered by r ∈ {2/3000, 2/300, 1/30} (`dempoly.heaps.grains`), ``seeds`` heaps
each: the dip D (`dempoly.heaps.measures.dip`) of each heap, its seed mean, standard error and 95 %
interval at each r. The published outcome for frictionless disks on a lattice: a hump (no dip) at small
disorder, a dip at r = 1/30.

Run (resumable: a finished heap is not built again, an interrupted one continues from its checkpoint)::

    nice -n 10 python -m dempoly.heaps.studies disorder --workers 1 --resume
    python -m dempoly.heaps.studies disorder --page-only    # the page from the heaps found

This module is data: the jobs, the criteria and the pages' numbers. It never draws (docs/design.md §8):
each page function takes a drawer for its figure (`dempoly.figures.studies`), and the command
(``python -m dempoly.heaps.studies``, `dempoly.cli.studies.main`) passes it.
"""

from __future__ import annotations

import json
import math
import sys
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

from dempoly._version import __version__
from dempoly.errors import InvalidParameterError
from dempoly.formats.io import atomic_write_text
from dempoly.heaps.ensemble import JobOutcome
from dempoly.heaps.measures import dip, seed_statistics
from dempoly.heaps.output import write_json
from dempoly.heaps.paper import H1_FRICTION, statements
from dempoly.heaps.params import HeapParams
from dempoly.heaps.result import load_record

__all__ = [
    "DISORDER", "IMPACT", "HISTORY", "COMPLIANCE", "CRITERIA", "disorder_jobs", "disorder_page",
    "impact_jobs", "history_jobs", "group_page", "group_profiles", "compliance_jobs", "compliance_page",
    "h1_reference_jobs", "protocol_map", "group_name", "r_name",
]  # fmt: skip

# A page's drawer: called with the PNG's path and what the page computed for its figure, it writes the
# figure there (`dempoly.figures.studies`: `group_figure`, `compliance_figure`, `disorder_figure`).
Drawer = Callable[..., object]

# Study a's design, fixed before its runs.
DISORDER = {"base": 97, "disorder": (2 / 3000, 2 / 300, 1 / 30), "seeds": 40, "seed": 19}

# Criteria, fixed before the runs. D ≥ 0 by construction, and one disordered heap's base stress is
# dominated by force chains (neighbouring bins differ threefold in a trial heap at r = 1/30, base 97,
# D = 0.15): the maximum over the central third of noisy bins makes a single heap's D, and so the seeds'
# mean D, positive whatever the mean profile. The criterion is therefore judged on the D of the seed-mean
# S_zz, folded about the axis ((S(x) + S(−x))/2: the heaps are mirror-symmetric in distribution), with
# a bootstrap 95 % interval over the seeds (2000 resamples, generator seed 0); the seeds' mean D, its
# standard error and 95 % interval are reported beside it. A dip is a D clearly above a threshold,
# 0.05 of the peak (ten times h1's D without disorder at base 100, 0.005, validation/paper): "hump" if
# the interval lies below it, "dip" if above, else "undecided". The published outcome holds if
# r = 2/3000 gives a hump and r = 1/30 a dip (r = 2/300 is reported, with no criterion).
CRITERIA = {"disorder": {"dip_threshold": 0.05, "hump_at": 2 / 3000, "dip_at": 1 / 30, "bootstrap": 2000}}

# Study b, impact speed × grains: h2 and h3 at base 50, the three grain sets, impacts spanning 0.4–1.5
# m/s (0.42 m/s is the default pour's). Descriptive: slope, D, ordered fraction and a_c against the
# impact speed, and the builds that blew up (`SimulationBlowUp`) at each dt (the grain set's t_c/20).
IMPACT = {"base": 50, "seeds": 8, "seed": 23, "speeds": (0.42, 0.88, 1.38), "kinds": ("h2", "h3"),
          "grains": ("12-gon", "12-gon-disperse", "irregular")}  # fmt: skip
# Study c, construction history: irregular grains on the rough floor (h2) from the point source and by
# rain at the default impact speed, against the lattice (h1, 12-gons, at the same μ). The experiments
# (Vanel et al. 1999; Geng et al. 2001): a dip and more anisotropy for the point source, none for rain.
HISTORY = {"base": 50, "seeds": 16, "seed": 29, "mu": 0.6}
CRITERIA["history"] = {"dip_difference_in_se": 2.0}  # D(point) − D(rain) > 2 combined s.e.: a dip

# Study d, floor compliance: h1 at the paper's three μ, its lowest row fixed (rigid) against mounted on
# critically damped vertical springs of K N/m (`HeapParams.base_springs`, the paper §3.1: "mounting the
# lowermost layer on springs ... did not change the qualitative outcome"). K is not in the paper; 1e4 N/m
# lets the row sink by micrometres under the heap (a compliance far larger than a contact's).
COMPLIANCE = {"base": 100, "mu": (0.0, 0.3, 0.6), "base_springs": 1e4}
# "No qualitative change", fixed before the runs: at every μ the rms over the bins of S_zz(springs) −
# S_zz(rigid) below 0.10 of the rigid peak (the paper page's bound for "did not change noticeably",
# `dempoly.heaps.paper.CRITERIA["h1_friction"]`), and a dip (D > 0.05 of the peak, study a's threshold)
# in both or in neither.
CRITERIA["compliance"] = {"rms_over_peak": 0.10, "dip_threshold": 0.05}

# Item 7: the protocol map (which of the paper's seven statements hold for each grain set and impact
# speed of study b, judged by `dempoly.heaps.paper.statements` with its criteria against h1 built at the
# same base) and the rule that picks the protocol to confirm at base 100 with new seeds, written down
# before any confirmation run.
MAP_RULE = (
    "the (grains, impact speed) group of study b with the most statements holding; ties go to the lower "
    "impact speed, then to the grain set listed first in IMPACT['grains']; only groups with at least two "
    "heaps each of h2 and h3 take part"
)
STUDIES_DIR = Path("validation/studies")
BUILD_COMMAND = "nice -n 10 python -m dempoly.heaps.studies disorder --workers 1 --resume"


def impact_jobs(seeds: int = IMPACT["seeds"], base: int = IMPACT["base"], **fields) -> list[HeapParams]:
    """Study b's heaps, stream k of every group before stream k + 1."""
    return [
        HeapParams(kind=kind, base=base, grains=g, impact_speed=v, seed=IMPACT["seed"], stream=k, **fields)
        for k in range(seeds)
        for kind in IMPACT["kinds"]
        for g in IMPACT["grains"]
        for v in IMPACT["speeds"]
    ]


def history_jobs(seeds: int = HISTORY["seeds"], base: int = HISTORY["base"], **fields) -> list[HeapParams]:
    """Study c's heaps: the lattice (one heap: it is not random), then point and rain by turns."""
    lattice = HeapParams(kind="h1", base=base, mu=HISTORY["mu"], **{k: v for k, v in fields.items()
                         if k == "max_relax_time"})  # fmt: skip
    poured = [
        HeapParams(kind="h2", base=base, mu=HISTORY["mu"], grains="irregular", protocol=protocol,
                   seed=HISTORY["seed"], stream=k, **fields)
        for k in range(seeds)
        for protocol in ("point", "rain")
    ]  # fmt: skip
    return [lattice, *poured]


MEASURES = (
    ("slope (°)", lambda m: m["slope_deg"]),
    ("D", lambda m: m["dip"]),
    ("ordered fraction", lambda m: m["ordered_fraction"]),
    ("a_c", lambda m: m["contact_anisotropy"]["a_c"]),
    ("a_c (force-weighted)", lambda m: m["contact_anisotropy_force_weighted"]["a_c"]),
    ("packing fraction", lambda m: m["packing_fraction"]),
)


def group_page(
    out: Path, name: str, title: str, outcomes: list[JobOutcome], command: str, draw: Drawer | None = None
) -> dict:
    """``<name>.md`` and ``<name>.json``: per group of heaps (kind, grains, protocol, impact speed) the
    heaps built and failed (blow-ups named) and each measure's seed statistics (`seed_statistics`).

    ``draw(path, name, rows, averaged)`` draws ``<name>.png`` (`dempoly.figures.studies.group_figure`):
    ``rows`` as in the JSON, ``averaged`` for study c each row's seed-mean profile and heap count
    (`group_profiles`), None for study b."""
    groups: dict[str, list[JobOutcome]] = {}
    for o in outcomes:
        key = o.params.protocol_key
        groups.setdefault(json.dumps(key), []).append(o)
    rows = []
    for key, members in groups.items():
        done = [o for o in members if o.ok]
        failed = [o for o in members if not o.ok and o.error != "not built"]
        stats = {label: seed_statistics([get(o.summary["measures"]) for o in done if "measures" in o.summary])
                 for label, get in MEASURES}  # fmt: skip
        rows.append({"group": json.loads(key), "heaps": len(done), "of": len(members), "failed": len(failed),
                     "blew_up": sum("SimulationBlowUp" in (o.error or "") for o in failed),
                     "unrelaxed": sum(not o.summary.get("relaxation_criterion_reached", True) for o in done),
                     "dt_s": done[0].summary["dt_s"] if done else None, "measures": stats,
                     "values": {label: [get(o.summary["measures"]) for o in done if "measures" in o.summary]
                                for label, get in MEASURES},
                     "wall_time_s": [o.summary["wall_time_s"] for o in done]})  # fmt: skip
    bases = sorted({o.params.base for o in outcomes})
    design = {"impact": IMPACT, "history": HISTORY}.get(name, {})
    result = {"dempoly_version": __version__, "study": name, "command": command, "design": design,
              "bases_run": bases, "groups": rows,
              "complete": all(r["heaps"] + r["failed"] == r["of"] for r in rows)}  # fmt: skip
    if name == "history":
        result["criterion"] = _history_verdict(rows)
    write_json(out / f"{name}.json", result)
    if draw is not None:
        draw(out / f"{name}.png", name, rows, group_profiles(rows, outcomes) if name != "impact" else None)
    head = ["kind", "grains", "protocol", "impact (m/s)", "heaps", "blew up", "unrelaxed",
            *[m for m, _ in MEASURES]]  # fmt: skip
    lines = [f"# {title}", "", f"dempoly {__version__}. Run: `{command}`. Each measure: seed mean ± "
             "standard error (n); `dempoly.heaps.measures`.", "", "| " + " | ".join(head) + " |",
             "|" + "---|" * len(head)]  # fmt: skip
    for r in rows:
        g = r["group"]
        speed = _speed(g["impact_speed_m_s"])
        cells = [
            g["kind"],
            g["grains"],
            g["protocol"],
            speed,
            f"{r['heaps']} of {r['of']}",
            str(r["blew_up"]),
            str(r["unrelaxed"]),
        ]
        cells += [_stat(r["measures"][m]) for m, _ in MEASURES]
        lines.append("| " + " | ".join(cells) + " |")
    if name == "history":
        lines += ["", f"**Criterion** (fixed before the runs): {result['criterion']['text']}"]
    if design and bases != [design["base"]]:
        lines += ["", f"**Scale.** The design's base is {design['base']}; this run used base "
                  f"{', '.join(map(str, bases))}, chosen to fit the time of the session that ran it. The "
                  "same command without `--base` (and with `--resume`) runs the design."]  # fmt: skip
    build_s = sum(sum(r["wall_time_s"]) for r in rows)
    lines += ["", f"![the study's measures by group]({name}.png)", "",
              f"{sum(r['heaps'] for r in rows)} heaps, {build_s / 60:.1f} min of build time (the heaps' wall "
              "times added up, on the project's shared 2-core machine); each heap's wall time is in "
              f"`{name}.json`, its summary and profiles in `heaps/<label>/`. *unrelaxed*: heaps that "
              "ended at the relaxation time cap before the kinetic-energy criterion."]  # fmt: skip
    atomic_write_text(out / f"{name}.md", "\n".join(lines) + "\n")
    return result


def compliance_jobs(base: int = COMPLIANCE["base"]) -> list[HeapParams]:
    """Study d's heaps: h1 at each μ rigid, then on springs (relaxed as `dempoly.heaps.paper.jobs` does)."""
    return [
        HeapParams(kind="h1", base=base, mu=mu, relaxer="fire" if mu == 0 else "dynamic", base_springs=k)
        for mu in COMPLIANCE["mu"]
        for k in (None, COMPLIANCE["base_springs"])
    ]


def compliance_page(out: Path, outcomes: list[JobOutcome], command: str, draw: Drawer | None = None) -> dict:
    """``compliance.md``, ``compliance.json`` and, with ``draw``, ``compliance.png`` in ``out`` (study d).

    ``draw(path, panels)`` draws the figure (`dempoly.figures.studies.compliance_figure`): per μ of
    `COMPLIANCE`, ``(mu, fixed, springs, rms)`` with the two base profiles and their rms difference over
    the fixed peak, or ``(mu, None, None, None)`` where a heap is missing."""
    crit = CRITERIA["compliance"]
    records = {(o.params.mu, o.params.base_springs): load_record(o.folder) for o in outcomes if o.ok}
    rows, panels = [], []
    for mu in COMPLIANCE["mu"]:
        rigid, springs = records.get((mu, None)), records.get((mu, COMPLIANCE["base_springs"]))
        if rigid is None or springs is None:
            rows.append({"mu": mu, "built": False})
            panels.append((mu, None, None, None))
            continue
        a, b = rigid.profile(), springs.profile()
        peak = float(np.nanmax(a.S_zz))
        rms = float(np.sqrt(np.nanmean((b.S_zz - a.S_zz) ** 2)) / peak)
        d_rigid, d_springs = dip(a.S_zz), dip(b.S_zz)
        same_dip = (d_rigid > crit["dip_threshold"]) == (d_springs > crit["dip_threshold"])
        holds = rms < crit["rms_over_peak"] and same_dip
        times = [rigid.summary["wall_time_s"], springs.summary["wall_time_s"]]
        relaxed = [
            rigid.summary["relaxation_criterion_reached"],
            springs.summary["relaxation_criterion_reached"],
        ]
        rows.append({"mu": mu, "built": True, "rms_over_peak": rms, "dip_rigid": d_rigid,
                     "dip_springs": d_springs, "holds": holds, "peak_rigid_Pa": peak,
                     "peak_springs_Pa": float(np.nanmax(b.S_zz)), "wall_time_s": times,
                     "relaxed": relaxed})  # fmt: skip
        panels.append((mu, a, b, rms))
    if draw is not None:
        draw(out / "compliance.png", panels)
    built = [r for r in rows if r["built"]]
    holds = all(r["holds"] for r in built) if len(built) == len(rows) else None
    bases = sorted({o.params.base for o in outcomes})
    data = {"dempoly_version": __version__, "study": "compliance", "design": COMPLIANCE, "criteria": crit,
            "command": command, "bases_run": bases, "rows": rows, "holds": holds}  # fmt: skip
    write_json(out / "compliance.json", data)
    said = {None: "not decided (a heap is missing)", True: "**yes**", False: "**no**"}[holds]
    lines = [
        "# Study d: floor compliance, the lowest row on springs against fixed",
        "",
        f"dempoly {__version__}. Run: `{command}`. h1 (12-gons on the hexagonal lattice) at base "
        f"{', '.join(map(str, bases))} and μ = 0 (FIRE), 0.3, 0.6 (the paper's dynamics), its lowest row "
        f"either fixed or on critically damped vertical springs of K = {COMPLIANCE['base_springs']:g} N/m "
        "(`HeapParams.base_springs`, `dempoly.heaps.params.base_mounts`; held on x as firmly as a wall "
        "contact would). The paper (§3.1): mounting the lowermost layer on springs and permitting vertical "
        'motion "did not change the qualitative outcome".',
        "",
        "**Criterion** (fixed in `dempoly.heaps.studies.CRITERIA['compliance']` before the runs): at every "
        f"μ the rms over the bins of S_zz(springs) − S_zz(fixed) below {crit['rms_over_peak']} of the fixed "
        f"heap's peak, and a dip (D > {crit['dip_threshold']}) in both or in neither.",
        "",
        "| μ | rms difference / peak | D fixed | D springs | peak fixed (Pa) | peak springs (Pa) | relaxed "
        "(fixed, springs) | holds |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if not r["built"]:
            lines.append(f"| {r['mu']:g} | not built | | | | | | |")
            continue
        cells = [f"{r['mu']:g}", f"{r['rms_over_peak']:.4f}", f"{r['dip_rigid']:.3f}",
                 f"{r['dip_springs']:.3f}", f"{r['peak_rigid_Pa']:.1f}", f"{r['peak_springs_Pa']:.1f}",
                 f"{r['relaxed'][0]}, {r['relaxed'][1]}", "yes" if r["holds"] else "**no**"]  # fmt: skip
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", f"**Does the paper's statement hold here?** {said}.", "", "![S_zz fixed against on springs]"
              "(compliance.png)", ""]  # fmt: skip
    if bases != [COMPLIANCE["base"]]:
        lines += [f"**Scale.** The design's base is {COMPLIANCE['base']}; this run used base "
                  f"{', '.join(map(str, bases))}, chosen to fit the session's time. The same command without "
                  "`--base` runs the design.", ""]  # fmt: skip
    build_s = sum(sum(r["wall_time_s"]) for r in built)
    lines.append(
        f"{2 * len(built)} heaps, {build_s / 60:.1f} min of build time (the heaps' wall times "
        "added up, on the project's shared 2-core machine); summaries, profiles: `heaps/<label>/`."
    )
    atomic_write_text(out / "compliance.md", "\n".join(lines) + "\n")
    return data


def h1_reference_jobs(base: int) -> list[HeapParams]:
    """h1 at the paper's three μ at ``base``, relaxed as `dempoly.heaps.paper.jobs` relaxes them: the
    reference the protocol map judges study b's heaps against."""
    return [HeapParams(kind="h1", base=base, mu=mu, relaxer="fire" if mu == 0 else "dynamic")
            for mu in H1_FRICTION]  # fmt: skip


def choose_protocol(rows: list[dict]) -> dict | None:
    """The row `MAP_RULE` picks from the protocol map's rows (each with ``grains``, ``impact_speed_m_s``
    in m/s, ``h2`` and ``h3`` heap counts and ``count``, the statements holding), or None."""
    order = {g: k for k, g in enumerate(IMPACT["grains"])}
    eligible = [r for r in rows if r["h2"] >= 2 and r["h3"] >= 2]
    last = len(order)
    return min(eligible, key=lambda r: (-r["count"], r["impact_speed_m_s"], order.get(r["grains"], last)),
               default=None)  # fmt: skip


def protocol_map(out: Path, outcomes: list[JobOutcome], h1_outcomes: list[JobOutcome], command: str) -> dict:
    """``protocol_map.md`` and ``protocol_map.json`` in ``out``: for each (grains, impact speed) group of
    study b, the paper's seven statements (`dempoly.heaps.paper.statements`) judged on its h2 and h3
    heaps against h1 at the same base, and the group `MAP_RULE` picks."""
    h1 = {o.params.mu: load_record(o.folder) for o in h1_outcomes if o.ok}
    if 0.0 not in h1:
        raise InvalidParameterError(f"the protocol map needs h1 at μ = 0 at the study's base in {out}")
    groups: dict[tuple, dict[str, list]] = {}
    for o in outcomes:
        if o.ok and o.params.kind in ("h2", "h3"):
            key = (o.params.grains, o.params.protocol_key["impact_speed_m_s"])
            groups.setdefault(key, {"h2": [], "h3": []})[o.params.kind].append(load_record(o.folder))
    rows = []
    for (grains, speed), heaps in groups.items():
        found = statements(h1, heaps["h2"], heaps["h3"])
        rows.append({"grains": grains, "impact_speed_m_s": speed, "h2": len(heaps["h2"]),
                     "h3": len(heaps["h3"]), "holds": [s["holds"] for s in found],
                     "count": sum(s["holds"] is True for s in found),
                     "measured": [s["measured"] for s in found]})  # fmt: skip
    order = {g: k for k, g in enumerate(IMPACT["grains"])}
    rows.sort(key=lambda r: (order.get(r["grains"], len(order)), r["impact_speed_m_s"]))
    chosen = choose_protocol(rows)
    base = sorted({o.params.base for o in outcomes})
    picked = None if chosen is None else {k: chosen[k] for k in ("grains", "impact_speed_m_s")}
    data = {"dempoly_version": __version__, "command": command, "bases": base, "rule": MAP_RULE,
            "criteria": "dempoly.heaps.paper.CRITERIA", "rows": rows, "chosen": picked}  # fmt: skip
    write_json(out / "protocol_map.json", data)
    short = ["h1 slope 30°", "h1 μ-independent", "h2, h3 flatter", "S_zz similar", "no dip", "φ similar",
             "h3 not triangular"]  # fmt: skip
    mark = {True: "yes", False: "**no**", None: "—"}
    bases = ", ".join(map(str, base))
    lines = [
        f"# Protocol map: the paper's statements by grain set and impact speed (base {bases})",
        "",
        f"dempoly {__version__}. Run: `{command}`. Each group's h2 and h3 heaps of study b (`impact.md`), "
        "judged by `dempoly.heaps.paper.statements` with the paper page's criteria "
        "(`dempoly.heaps.paper.CRITERIA`, fixed before the paper's runs) against h1 at the same base "
        "and the paper's three μ. The first two statements are h1's alone and the same in every row.",
        "",
        "| grains | impact (m/s) | h2 | h3 | " + " | ".join(short) + " | statements holding |",
        "|" + "---|" * (len(short) + 5),
    ]
    for r in rows:
        cells = [r["grains"], _speed(r["impact_speed_m_s"]), str(r["h2"]), str(r["h3"])]
        cells += [mark[h] for h in r["holds"]] + [f"{r['count']} of {len(r['holds'])}"]
        lines.append("| " + " | ".join(cells) + " |")
    if chosen is None:
        pick = "nothing yet: no group has two heaps each of h2 and h3"
    else:
        pick = (f"**{chosen['grains']} at {chosen['impact_speed_m_s']:.2f} m/s** ({chosen['count']} of "
                f"{len(chosen['holds'])} statements)")  # fmt: skip
    lines += ["", "**The rule** (written in `dempoly.heaps.studies.MAP_RULE` before any confirmation run): "
              f"{MAP_RULE}. It picks {pick}. The confirmation — that protocol rebuilt at base 100 with at "
              "least 8 new seeds (streams the map did not use) — is a separate run and page."]  # fmt: skip
    atomic_write_text(out / "protocol_map.md", "\n".join(lines) + "\n")
    return data


def group_name(g: dict) -> str:
    """A group of study b or c in words: kind, grains, protocol and impact speed."""
    speed = "" if g["impact_speed_m_s"] is None else f" {g['impact_speed_m_s']:.2f} m/s"
    return f"{g['kind']} {g['grains']} {g['protocol']}{speed}"


def group_profiles(rows: list[dict], outcomes: list[JobOutcome]) -> list[tuple[dict | None, int]]:
    """Per row of `group_page`: the seed-averaged base profile of its finished heaps
    (`dempoly.stress.average_profiles`; None without heaps, or for heaps of different bins) and how many
    heaps it averages."""
    from dempoly.stress import average_profiles

    out = []
    for r in rows:
        members = [
            o for o in outcomes if o.ok and json.dumps(o.params.protocol_key) == json.dumps(r["group"])
        ]
        profiles = [load_record(o.folder).profile() for o in members]
        averaged = None
        if profiles:
            try:
                averaged = average_profiles(profiles)
            except ValueError:  # heaps of one group with different bins: no mean profile to draw
                averaged = None
        out.append((averaged, len(profiles)))
    return out


def _speed(v) -> str:
    return "—" if v is None else f"{v:.2f}"


def _stat(s: dict) -> str:
    if s["n"] == 0:
        return "—"
    if s["n"] == 1:
        return f"{s['mean']:.3g} (1)"
    return f"{s['mean']:.3g} ± {s['sem']:.2g} ({s['n']})"


def _history_verdict(rows: list[dict]) -> dict:
    by = {r["group"]["protocol"]: r["measures"] for r in rows}
    if "point" not in by or "rain" not in by or by["point"]["D"]["n"] < 2 or by["rain"]["D"]["n"] < 2:
        return {"holds": None, "text": "not measured yet (needs two heaps each of point and rain)"}
    d_point, d_rain = by["point"]["D"], by["rain"]["D"]
    diff = d_point["mean"] - d_rain["mean"]
    se = math.hypot(d_point["sem"], d_rain["sem"])
    k = CRITERIA["history"]["dip_difference_in_se"]
    a_point, a_rain = by["point"]["a_c"]["mean"], by["rain"]["a_c"]["mean"]
    holds = diff > k * se and a_point > a_rain
    return {"holds": holds, "D_point_minus_rain": diff, "combined_se": se, "a_c_point": a_point,
            "a_c_rain": a_rain, "text": f"D(point) − D(rain) = {diff:.3f} ± {se:.3f} (combined s.e.; "
            f"criterion > {k:g} s.e.), a_c point {a_point:.3f}, rain {a_rain:.3f} (criterion: point larger): "
            f"{'holds' if holds else '**does not hold**'}"}  # fmt: skip


def disorder_jobs(seeds: int = DISORDER["seeds"], base: int = DISORDER["base"]) -> list[HeapParams]:
    """Study a's heaps: stream k of every r before stream k + 1 (a run stopped early has as many seeds
    of each r)."""
    return [
        HeapParams(kind="h1", base=base, mu=0.0, relaxer="fire", disorder=r, seed=DISORDER["seed"], stream=k)
        for k in range(seeds)
        for r in DISORDER["disorder"]
    ]


def verdict(ci95: list[float], threshold: float) -> str:
    """ "hump", "dip" or "undecided" for a 95 % interval of the mean D (see `CRITERIA`)."""
    lo, hi = ci95
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return "undecided"
    return "hump" if hi < threshold else ("dip" if lo > threshold else "undecided")


def folded_dip(s_zz: np.ndarray) -> float:
    """D (`dip`) of a profile folded about the axis, (S(x) + S(−x))/2 (bins symmetric about x = 0)."""
    s = np.asarray(s_zz, dtype=float)
    return dip(0.5 * (s + s[::-1]))


def bootstrap_dip(profiles: np.ndarray, resamples: int, seed: int = 0) -> dict:
    """`folded_dip` of the seed-mean of ``profiles`` (seeds × bins) and its bootstrap 95 % interval."""
    data = np.asarray(profiles, dtype=float)
    if len(data) < 2:
        return {"D": math.nan, "ci95": [math.nan, math.nan]}
    rng = np.random.default_rng(seed)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "Mean of empty slice", RuntimeWarning)  # a bin empty in all heaps
        draws = [folded_dip(np.nanmean(data[rng.integers(0, len(data), len(data))], axis=0))
                 for _ in range(resamples)]  # fmt: skip
        whole = folded_dip(np.nanmean(data, axis=0))
    return {"D": whole, "ci95": [float(np.percentile(draws, 2.5)), float(np.percentile(draws, 97.5))]}


def _times(seconds: list[float]) -> str:
    if not seconds:
        return "—"
    return f"{np.median(seconds):.0f} s ({min(seconds):.0f}–{max(seconds):.0f} s)"


def r_name(r: float) -> str:
    """A disorder r as the design writes it (2/3000, 2/300, 1/30)."""
    for name, value in (("2/3000", 2 / 3000), ("2/300", 2 / 300), ("1/30", 1 / 30)):
        if math.isclose(r, value):
            return name
    return f"{r:g}"


def disorder_page(
    out: Path, outcomes: list[JobOutcome], command: str, wall_time_s: float, draw: Drawer | None = None
) -> dict:
    """``disorder.md``, ``disorder.json`` and, with ``draw``, ``disorder.png`` in ``out`` from the
    finished heaps.

    ``draw(path, data, threshold)`` draws the figure (`dempoly.figures.studies.disorder_figure`):
    ``data`` maps each r to its seed-averaged profile (`average_profiles`, None without heaps), the
    heaps' dips and the folded seed-mean profile's `bootstrap_dip`."""
    from dempoly.stress import average_profiles

    threshold = CRITERIA["disorder"]["dip_threshold"]
    rows, figure_data = [], {}
    for r in DISORDER["disorder"]:
        done = [o for o in outcomes if o.ok and math.isclose(o.params.disorder, r)]
        records = [load_record(o.folder) for o in done]
        profiles = [rec.profile() for rec in records]
        d = [dip(p.S_zz) for p in profiles]
        stats = seed_statistics(d)
        averaged = average_profiles(profiles) if profiles else None
        mean_profile = bootstrap_dip([p.S_zz for p in profiles], CRITERIA["disorder"]["bootstrap"])
        rows.append(
            {
                "r": r,
                "r_name": r_name(r),
                "heaps": len(done),
                "of": sum(math.isclose(o.params.disorder, r) for o in outcomes),
                "unrelaxed": sum(not o.summary["relaxation_criterion_reached"] for o in done),
                "dip": stats,
                "dip_of_mean_profile": mean_profile,
                "verdict": verdict(mean_profile["ci95"], threshold),
                "dips": d,
                "wall_time_s": [o.summary["wall_time_s"] for o in done],
                "steps": [o.summary["steps"] for o in done],
            }
        )
        figure_data[r] = (averaged, d, mean_profile)
    first = {x["r"]: x for x in rows}
    hump, dip_at = CRITERIA["disorder"]["hump_at"], CRITERIA["disorder"]["dip_at"]
    holds = None
    if first[hump]["heaps"] > 1 and first[dip_at]["heaps"] > 1:
        holds = first[hump]["verdict"] == "hump" and first[dip_at]["verdict"] == "dip"
    complete = all(x["heaps"] == x["of"] for x in rows)
    data = {"dempoly_version": __version__, "study": "disorder", "design": DISORDER, "criteria": CRITERIA,
            "command": command, "built_with": BUILD_COMMAND, "wall_time_s": wall_time_s, "results": rows,
            "complete": complete, "published_outcome_holds": holds if complete else None,
            "provisional_outcome_holds": holds,
            "labels": [o.params.label for o in outcomes if o.ok]}  # fmt: skip
    write_json(out / "disorder.json", data)
    if draw is not None:
        draw(out / "disorder.png", figure_data, threshold)
    build_s = sum(sum(x["wall_time_s"]) for x in rows)
    lines = [
        "# Study a: Luding's disorder on the lattice heap, and the dip",
        "",
        f"dempoly {__version__}. h1 (12-gons on the hexagonal lattice, lowest row fixed) at μ = 0, base "
        f"{DISORDER['base']}, relaxed by FIRE; every 12-gon scaled by 1 + ξ, ξ uniform in [−r/2, r/2], on a "
        "lattice widened by 1 + r/2 (`dempoly.heaps.grains`). Seeds: streams of "
        f"`SeedSequence({DISORDER['seed']})`. Luding (PRE 55, 4720, 1997) found for frictionless disks a "
        "hump at small disorder and a dip at r = 1/30.",
        "",
        "**Measure.** D = (max of S_zz over the central third of the base − S_zz at the centre) / peak "
        "S_zz (`dempoly.heaps.measures.dip`; bins of two spacings, the lowest two rows): of each heap, "
        "with the seeds' mean, standard error and 95 % interval (Student's t); and of the seed-mean "
        "profile folded about the axis, with a bootstrap 95 % interval over the seeds.",
        "",
        f"**Criterion** (fixed in `dempoly.heaps.studies.CRITERIA` before the runs): D ≥ 0 by construction "
        "and one heap's D is inflated by its force chains (the maximum over noisy bins), so the verdict "
        f"is judged on the folded seed-mean profile's D: *hump* if its bootstrap 95 % interval lies below "
        f"{threshold}, *dip* if above, else *undecided*. The published outcome holds if r = 2/3000 gives a "
        "hump and r = 1/30 a dip.",
        "",
        "| r | heaps | D of each heap: mean ± s.e. | its 95 % interval | D of the folded seed-mean profile "
        "[95 % bootstrap] | verdict | unrelaxed | wall time per heap: median (range) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for x in rows:
        s, m = x["dip"], x["dip_of_mean_profile"]
        lines.append(
            f"| {x['r_name']} | {x['heaps']} of {x['of']} | {s['mean']:.3f} ± {s['sem']:.3f} | "
            f"[{s['ci95'][0]:.3f}, {s['ci95'][1]:.3f}] | {m['D']:.3f} "
            f"[{m['ci95'][0]:.3f}, {m['ci95'][1]:.3f}] | {x['verdict']}"
            f"{'' if x['heaps'] == x['of'] else ' (provisional)'} | {x['unrelaxed']} | "
            f"{_times(x['wall_time_s'])} |"
        )
    said = {None: "not measured yet", True: "**yes**", False: "**no**"}[holds]
    if not complete:
        said = (f"not decided: the run is incomplete ({sum(x['heaps'] for x in rows)} of "
                f"{sum(x['of'] for x in rows)} heaps; the design's seeds were fixed before the runs). "
                f"Provisionally, on the heaps so far: {said}")  # fmt: skip
    lines += [
        "",
        f"**Does the published outcome hold here?** {said}.",
        "",
        "![D and S_zz against r](disorder.png)",
        "",
        f"Built with `{BUILD_COMMAND}` (resumable: the command again continues the run); this page "
        f"written by `{command}`. {sum(x['heaps'] for x in rows)} heaps, {build_s / 60:.1f} min of build "
        "time (the heaps' wall times added up, on the project's shared 2-core machine); each heap's wall "
        "time and steps are in `disorder.json`, its summary and profiles in `heaps/<label>/`.",
    ]
    atomic_write_text(out / "disorder.md", "\n".join(lines) + "\n")
    return data


if __name__ == "__main__":  # the command lives in the command-line wing, which draws the figures
    from dempoly.cli.studies import main

    sys.exit(main())
