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

Studies b–d (impact speed × grains, construction history, floor compliance) and the protocol map follow
the same pattern; each one's design and criterion sits beside its jobs below. Study e, *h1 and μ*
(``mupath``), asks whether the change of h1's stresses with μ on the paper's page is path dependence of
the frictional static state or unfinished relaxation: h1 at μ = 0.3 and 0.6 relaxed as the paper's page
relaxes it, ten times as long (in stages, each continuing the last, `run_longer`) and by FIRE.

This module is data: the jobs, the criteria and the pages' numbers. It never draws (docs/design.md §8):
each page function takes a drawer for its figure (`dempoly.figures.studies`), and the command
(``python -m dempoly.heaps.studies``, `dempoly.cli.studies.main`) passes it.
"""

from __future__ import annotations

import json
import math
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

from dempoly._version import __version__
from dempoly.errors import DempolyError, InvalidParameterError
from dempoly.formats.io import atomic_write_text
from dempoly.heaps.ensemble import JobOutcome
from dempoly.heaps.measures import central_share, dip, seed_statistics
from dempoly.heaps.output import write_json
from dempoly.heaps.paper import CRITERIA as PAPER_CRITERIA
from dempoly.heaps.paper import H1_FRICTION, statements
from dempoly.heaps.params import HeapParams
from dempoly.heaps.result import load_record

__all__ = [
    "DISORDER", "IMPACT", "HISTORY", "COMPLIANCE", "COMPLIANCE_POURED", "MU_PATH", "CRITERIA", "DESIGNS",
    "disorder_jobs", "disorder_page", "impact_jobs", "history_jobs", "group_page", "group_profiles",
    "compliance_jobs", "compliance_page", "compliance_poured_jobs", "central_share", "COMPLIANCE_STIFFNESS",
    "compliance_stiffness_jobs", "stiffness_verdict", "floor_name",
    "poured_compliance_verdict", "h1_reference_jobs", "protocol_map", "group_name", "r_name", "mu_path_jobs",
    "mu_path_page", "mu_path_verdict", "run_longer", "confirmation_page",
]  # fmt: skip

# A page's drawer: called with the PNG's path and what the page computed for its figure, it writes the
# figure there (`dempoly.figures.studies`: `group_figure`, `compliance_figure`, `disorder_figure`;
# `dempoly.figures.studies_e.mu_path_figure`).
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
# lets the row sink by up to 85 µm under the apex at base 100 (8.5 % of a grain; 4 µm at the edge; the
# final states of the committed run), a compliance ~1000 times a contact's (Y = 1e7 N/m).
COMPLIANCE = {"base": 100, "mu": (0.0, 0.3, 0.6), "base_springs": 1e4}
# "No qualitative change", fixed before the runs: at every μ the rms over the bins of S_zz(springs) −
# S_zz(rigid) below 0.10 of the rigid peak (the paper page's bound for "did not change noticeably",
# `dempoly.heaps.paper.CRITERIA["h1_friction"]`), and a dip (D > 0.05 of the peak, study a's threshold)
# in both or in neither.
CRITERIA["compliance"] = {"rms_over_peak": 0.10, "dip_threshold": 0.05}
# Study d's poured set: h2, the default pour (12-gons at 0.42 m/s onto the rough floor, μ = 0.6), at base
# 50 with 8 streams of a root seed no other study uses (37), each stream poured onto fixed floor grains and
# onto floor grains on the springs of `COMPLIANCE` (K = 1e4 N/m): equal streams, so each pair's pours
# begin alike. Base 50, not 100: an h2 at base 100 takes ~22 min of this machine
# (benchmarks/results/end-to-end-epyc-session8.md), the 16 heaps ~6 h; at base 50 ~3 min each.
COMPLIANCE_POURED = {"kind": "h2", "base": 50, "seeds": 8, "seed": 37, "mu": 0.6, "base_springs": 1e4}
# "No qualitative change" for random heaps, fixed before the runs. Not h1's rms bound: a poured heap's base
# stress is dominated by force chains; in the default pour at base 50 (the confirmation's 8 heaps of root
# seed 31, validation/paper/confirmation/) the standard error of the 8-seed mean S_zz reaches 0.30 of the
# peak in a bin, and the rms over the bins of the noise of a difference of two such means is 0.21 of the
# peak: an rms bound of 0.10 would judge the seeds, not the floor. Two parts, both must hold:
#   the dip: the paper page's statement "no relative minimum under the apex" (`paper.statements`: D of the
#     seed-mean S_zz against twice its standard error at the centre) gets the same verdict on springs as
#     on the fixed floor;
#   the shape: the share of the base load carried by the central third of the bins (`central_share`; a
#     hump raises it, a dip lowers it; an integral over bins, so far less noisy: 0.535 ± 0.019 over those 8
#     heaps) differs between springs and fixed by less than 2 combined standard errors — so the test
#     resolves a change of ~0.055 of the load, and says so on the page.
CRITERIA["compliance_poured"] = {"share_in_se": 2.0}
POURED_DESIGN_TEXT = (
    "Study d's poured set: h2, the default pour (12-gons at 0.42 m/s onto the rough floor, μ = 0.6), each "
    "stream poured twice, onto fixed floor grains and onto floor grains mounted on critically damped "
    "vertical springs of K = 1e4 N/m (`HeapParams.base_springs`), the paper's variant (§3.1): it \"did not "
    'change the qualitative outcome". **Criterion**, fixed in `dempoly.heaps.studies.CRITERIA'
    "['compliance_poured']` before the runs: the paper page's dip verdict (D of the seed-mean S_zz against "
    "twice its standard error at the centre) the same on both floors, and the share of the base load "
    "carried by the central third of the bins (`central_share`) the same within 2 combined standard "
    "errors. Not h1's rms bound: a poured heap's force chains make the seed-mean S_zz too noisy for it "
    "(the reasons beside `COMPLIANCE_POURED` in `dempoly.heaps.studies`)."
)

# Study d's stiffness sweep: is the poured set's outcome (and what the springs did beside it: a_c halved,
# the seeds' spread of the central share cut threefold) a property of K? K is not in the paper. At
# K = 1e4 N/m the central floor grains of a base-50 heap sink 50–100 µm (stream 0's final state: 5–10 % of
# a grain), a compliance ~1000 times a contact's (Y = 1e7 N/m). The sweep adds a decade either side: 1e3
# (a bowl of ~0.5 mm under the apex, half a grain) and 1e5 (5–10 µm), the same 8 streams, each judged
# against the same fixed-floor heaps (built once, in the poured set's folder, shared).
COMPLIANCE_STIFFNESS = {**COMPLIANCE_POURED, "base_springs": (1e3, 1e4, 1e5)}
# Fixed before the 1e3 and 1e5 runs (the 1e4 heaps are the poured set's, judged already: holds): the
# paper's "no qualitative change" holds over the sweep if `CRITERIA["compliance_poured"]` holds at every K.
# Reported beside it, with no criterion: a_c, force-weighted and not, and the unrelaxed heaps, by K.
CRITERIA["compliance_stiffness"] = {"share_in_se": CRITERIA["compliance_poured"]["share_in_se"]}
STIFFNESS_DESIGN_TEXT = (
    "Study d's stiffness sweep: the poured set's 8 streams (h2, 12-gons at 0.42 m/s onto the rough floor, "
    "μ = 0.6, base 50) on floor grains mounted on critically damped vertical springs of K = 1e3, 1e4 and "
    "1e5 N/m, each against the same fixed-floor heaps. K is not in the paper; at 1e4 N/m the central floor "
    "grains sink 50–100 µm (5–10 % of a grain); at 1e3 ten times more and at 1e5 ten times less were "
    "expected (measured: `validation/studies/README.md`). "
    "**Criterion**, fixed in `dempoly.heaps.studies.CRITERIA['compliance_stiffness']` before the 1e3 and "
    "1e5 runs: the poured set's (`CRITERIA['compliance_poured']`: the same dip verdict on both floors, the "
    "central share within 2 combined standard errors) at every K."
)

# Item 7: the protocol map (which of the paper's seven statements hold for each grain set and impact
# speed of study b, judged by `dempoly.heaps.paper.statements` with its criteria against h1 built at the
# same base) and the rule that picks the protocol to confirm at base 100 with new seeds, written down
# before any confirmation run.
MAP_RULE = (
    "the (grains, impact speed) group of study b with the most statements holding; ties go to the lower "
    "impact speed, then to the grain set listed first in IMPACT['grains']; only groups with at least two "
    "heaps each of h2 and h3 take part"
)
# Study e, h1 and μ: is the change of h1's base stresses with μ (0.110 of the peak at μ = 0.3, 0.088 at
# 0.6, validation/paper; criterion `paper.CRITERIA["h1_friction"]` < 0.1) path dependence of the
# frictional static state, or unfinished relaxation? h1 at the paper's base and μ > 0, relaxed (1) as
# the paper's page relaxes it (the paper's dynamics until the kinetic-energy criterion), (2) ten times
# longer, and (3) by FIRE (a documented departure from the paper's dynamics: another path to rest).
# "Ten times longer", precisely: the same dynamics continued with no energy criterion until the
# relaxation's simulated time is `longer` times the time the default needed to meet its criterion,
# counted in the criterion's windows (`dempoly.heaps.relaxation.window_steps`): the default met it after
# n windows, the longer relaxation runs 10 n (at μ = 0.3, base 100: 38 windows of 2449 steps, 0.547 s;
# 10×: 930 620 steps, 5.47 s), in stages of n windows with the profile recorded after each. Not a
# criterion ten times tighter: the kinetic energy decays by e in ~0.13 s at base 100 (`HeapParams.
# relax_time_cap`), so 10× less energy is ln 10 ≈ 2.3 e-folds, ~0.3 s more, about half the default's
# time, and nothing at all would be learnt if the heap creeps at a constant low energy; ten times the
# time gives a slow drift of the stresses ten times the lever arm. h1 is a deterministic lattice: one
# heap per case, no seed spread.
MU_PATH = {"base": 100, "mu": (0.3, 0.6), "longer": 10}
# Fixed before the runs. Each comparison is the paper's measure (`profile_change`): the largest change of
# S_zz or S_xz in any bin, relative to the peak S_zz of h1 at μ = 0. *drift*: the longer relaxation
# against the default at the same μ; *path*: FIRE against the default at the same μ. 0.02 is a fifth of
# the paper's bound 0.1 and under a quarter of the smaller change with μ (0.088), and 40 times the time
# step's error on h1's base stresses (0.05 % of the peak, `dempoly.heaps.params.HEAP_DT_FRACTION`).
# What follows (`mu_path_verdict`):
#   drift < 0.02 at both μ: the default's stresses are static; the change with μ is not unfinished
#     relaxation. Then, FIRE relaxed (criterion met) at both μ and path ≥ 0.02 at either: **path
#     dependence** (two paths to rest at the same μ end in states that differ; the change with μ is a
#     property of the static state the paper's dynamics reaches). path < 0.02 at both: **friction's
#     static state** (one state by both paths; friction itself moves the stresses). A FIRE heap cut at
#     its cap: path dependence not decided.
#   drift ≥ 0.02 at either μ: the stresses still move when the default stops. If after 10× the change
#     with μ is below the paper's bound at both μ: **unfinished relaxation**; else **partly unfinished
#     relaxation** (it moves them, but the change with μ stays at or above the bound).
CRITERIA["mu_path"] = {"settled": 0.02, "path": 0.02, "paper_bound": PAPER_CRITERIA["h1_friction"]}
# Item 7's confirmation (`confirmation_page`, ``validation/paper/confirmation/``): the protocol `MAP_RULE`
# picked (12-gon-disperse at 0.42 m/s at base 20), poured with new seeds — streams of root seed 31, which
# the map (seed 23) never used — beside the default pour with the same seeds, both by `dempoly paper`.
# Base 50, not the issue's 100: a base-100 run of `dempoly paper` takes ~10 h of this machine.
CONFIRMATION = {
    "base": 50,
    "seeds": 8,
    "seed": 31,
    "runs": (
        ("default50", "default pour (12-gon, 0.42 m/s)", "dempoly paper --base 50 --seeds 8 --seed 31 "
         "--workers 1 --out DIR --resume"),
        ("confirm50", "chosen protocol (12-gon-disperse, 0.42 m/s)", "dempoly paper --base 50 --seeds 8 "
         "--grains 12-gon-disperse --impact-speed 0.42 --seed 31 --workers 1 --out DIR --resume"),
    ),
}  # fmt: skip
STUDIES_DIR = Path("validation/studies")
BUILD_COMMAND = "nice -n 10 python -m dempoly.heaps.studies disorder --workers 1 --resume"
MU_PATH_COMMAND = "DEMPOLY_THREADS=1 nice -n 10 python -m dempoly.heaps.studies mupath --workers 2 --resume"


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


# Each study's design by the name `python -m dempoly.heaps.studies` gives it (the protocol map's is study
# b's); the command and the pages read them here.
DESIGNS = {"disorder": DISORDER, "impact": IMPACT, "map": IMPACT, "history": HISTORY,
           "compliance": COMPLIANCE, "poured": COMPLIANCE_POURED, "stiffness": COMPLIANCE_STIFFNESS,
           "mupath": MU_PATH}  # fmt: skip

# `group_page`'s studies on floors (study d's poured set and its stiffness sweep): judged on each heap's
# base profile and its central share of the load
FLOOR_STUDIES = ("poured", "stiffness")

MEASURES = (
    ("slope (°)", lambda m: m["slope_deg"]),
    ("D", lambda m: m["dip"]),
    ("ordered fraction", lambda m: m["ordered_fraction"]),
    ("a_c", lambda m: m["contact_anisotropy"]["a_c"]),
    ("a_c (force-weighted)", lambda m: m["contact_anisotropy_force_weighted"]["a_c"]),
    ("packing fraction", lambda m: m["packing_fraction"]),
)


def group_page(
    out: Path,
    name: str,
    title: str,
    outcomes: list[JobOutcome],
    command: str,
    draw: Drawer | None = None,
    heaps: str = "heaps",
) -> dict:
    """``<name>.md`` and ``<name>.json``: per group of heaps (kind, grains, protocol, impact speed) the
    heaps built and failed (blow-ups named) and each measure's seed statistics (`seed_statistics`).

    ``draw(path, name, rows, averaged)`` draws ``<name>.png`` (`dempoly.figures.studies.group_figure`):
    ``rows`` as in the JSON, ``averaged`` for study c each row's seed-mean profile and heap count
    (`group_profiles`), None for study b. ``heaps`` names the folder in ``out`` that holds the heaps."""
    groups: dict[str, list[JobOutcome]] = {}
    for o in outcomes:
        key = o.params.protocol_key
        groups.setdefault(json.dumps(key), []).append(o)
    rows = []
    by_floor: dict[float | None, list] = {}  # study d's base S_zz of each heap, by K (None: fixed)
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
        if name in FLOOR_STUDIES:  # study d's criteria are judged on the base profiles: each read once, here
            floor = rows[-1]["group"]["base_springs_N_m"] or None
            loaded = [load_record(o.folder).profile().S_zz for o in done]
            by_floor.setdefault(floor, []).extend(loaded)
            shares = [central_share(s_zz) for s_zz in loaded]
            rows[-1]["values"]["central share"] = shares
            rows[-1]["measures"]["central share"] = seed_statistics(shares)
    bases = sorted({o.params.base for o in outcomes})
    design = DESIGNS.get(name, {})
    result = {"dempoly_version": __version__, "study": name, "command": command, "design": design,
              "bases_run": bases, "groups": rows,
              "complete": all(r["heaps"] + r["failed"] == r["of"] for r in rows)}  # fmt: skip
    if name == "history":
        result["criterion"] = _history_verdict(rows)
    elif name == "poured":
        springs = by_floor.get(COMPLIANCE_POURED["base_springs"], [])
        result["criterion"] = poured_compliance_verdict(by_floor.get(None, []), springs)
    elif name == "stiffness":
        result["criterion"] = stiffness_verdict(by_floor)
    write_json(out / f"{name}.json", result)
    if draw is not None:
        draw(out / f"{name}.png", name, rows, group_profiles(rows, outcomes) if name != "impact" else None)
    floors = any(r["group"].get("base_springs_N_m") for r in rows)  # a floor column where one is on springs
    head = ["kind", "grains", "protocol", "impact (m/s)", *(["floor"] if floors else []), "heaps", "blew up",
            "unrelaxed", *[m for m, _ in MEASURES],
            *(["central share"] if name in FLOOR_STUDIES else [])]  # fmt: skip
    lines = [f"# {title}", "", f"dempoly {__version__}. Run: `{command}`. Each measure: seed mean ± "
             "standard error (n); `dempoly.heaps.measures`.", "", "| " + " | ".join(head) + " |",
             "|" + "---|" * len(head)]  # fmt: skip
    if name in FLOOR_STUDIES:
        lines[2:2] = [POURED_DESIGN_TEXT if name == "poured" else STIFFNESS_DESIGN_TEXT, ""]
    for r in rows:
        g = r["group"]
        speed = _speed(g["impact_speed_m_s"])
        cells = [
            g["kind"],
            g["grains"],
            g["protocol"],
            speed,
            *([floor_name(g)] if floors else []),
            f"{r['heaps']} of {r['of']}",
            str(r["blew_up"]),
            str(r["unrelaxed"]),
        ]
        cells += [_stat(r["measures"][m]) for m in head[len(cells) :]]
        lines.append("| " + " | ".join(cells) + " |")
    if not result["complete"]:
        built = sum(r["heaps"] + r["failed"] for r in rows)
        lines += ["", f"**Incomplete**: {built} of {sum(r['of'] for r in rows)} heaps built (failed ones "
                  "counted); each mean is of the heaps built so far. The run is resumable: its command "
                  "again, with `--resume`, builds the rest."]  # fmt: skip
    if "criterion" in result:
        lines += ["", f"**Criterion** (fixed before the runs): {result['criterion']['text']}"]
    if design and bases != [design["base"]]:
        lines += ["", f"**Scale.** The design's base is {design['base']}; this run used base "
                  f"{', '.join(map(str, bases))}, chosen to fit the time of the session that ran it. The "
                  "same command without `--base` (and with `--resume`) runs the design."]  # fmt: skip
    build_s = sum(sum(r["wall_time_s"]) for r in rows)
    lines += ["", f"![the study's measures by group]({name}.png)", "",
              f"{sum(r['heaps'] for r in rows)} heaps, {build_s / 60:.1f} min of build time (the heaps' wall "
              "times added up, on the project's shared 2-core machine); each heap's wall time is in "
              f"`{name}.json`, its summary and profiles in `{heaps}/<label>/`. *unrelaxed*: heaps that "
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


def compliance_poured_jobs(
    seeds: int = COMPLIANCE_POURED["seeds"],
    base: int = COMPLIANCE_POURED["base"],
    springs: tuple[float, ...] = (COMPLIANCE_POURED["base_springs"],),
    **fields,
) -> list[HeapParams]:
    """Study d's poured set: each stream of `COMPLIANCE_POURED` onto the fixed floor, then onto springs
    of each K in ``springs`` (N/m)."""
    d = COMPLIANCE_POURED
    return [
        HeapParams(
            kind=d["kind"], base=base, mu=d["mu"], seed=d["seed"], stream=k, base_springs=spring, **fields
        )
        for k in range(seeds)
        for spring in (None, *springs)
    ]


def compliance_stiffness_jobs(
    seeds: int = COMPLIANCE_STIFFNESS["seeds"], base: int = COMPLIANCE_STIFFNESS["base"], **fields
) -> list[HeapParams]:
    """Study d's stiffness sweep: the poured set's streams on the fixed floor and on springs of each K of
    `COMPLIANCE_STIFFNESS` (the fixed and 1e4 N/m heaps are the poured set's own)."""
    return compliance_poured_jobs(seeds, base, COMPLIANCE_STIFFNESS["base_springs"], **fields)


def stiffness_verdict(by_floor: dict[float | None, list[np.ndarray]]) -> dict:
    """`CRITERIA` ["compliance_stiffness"]: `poured_compliance_verdict` of each K's heaps against the
    fixed floor's (``by_floor[None]``), each heap's S_zz along the base (Pa, equal bins). ``holds`` is
    False as soon as one K fails, None while any other is not measured."""
    fixed = by_floor.get(None, [])
    by_k = {
        k: poured_compliance_verdict(fixed, by_floor.get(k, []), "compliance_stiffness")
        for k in COMPLIANCE_STIFFNESS["base_springs"]
    }
    found = [v["holds"] for v in by_k.values()]
    holds = False if False in found else None if None in found else True
    failing = ", ".join(f"{k:g}" for k, v in by_k.items() if v["holds"] is False)
    word = {None: "not measured at every K yet", True: "holds at every K",
            False: f"**does not hold**: it fails at K = {failing} N/m"}[holds]  # fmt: skip
    lines = "\n".join(f"- K = {k:g} N/m: {v['text']}." for k, v in by_k.items())
    text = f"over the sweep, {word}:\n\n{lines}"
    return {"holds": holds, "by_k": {f"{k:g}": v for k, v in by_k.items()}, "text": text}


def poured_compliance_verdict(
    fixed: list[np.ndarray], springs: list[np.ndarray], criterion: str = "compliance_poured"
) -> dict:
    """`CRITERIA` [``criterion``] on each heap's S_zz along the base (Pa, equal bins) on the fixed floor
    and on springs: the paper page's dip verdict for each floor (D of the seed-mean S_zz against twice its
    standard error at the centre, `dempoly.heaps.paper.statements`), and the difference of their mean
    `central_share` against ``share_in_se`` combined standard errors. ``holds`` is None with fewer than
    two heaps on either floor."""
    from dempoly.heaps.paper import _dip
    from dempoly.stress import seed_mean

    if len(fixed) < 2 or len(springs) < 2:
        return {"holds": None, "text": "not measured yet (needs two heaps on each floor)"}
    found = {}
    for floor, heaps in (("fixed", fixed), ("springs", springs)):
        averaged = seed_mean(heaps)  # the paper page's seed mean (dempoly.stress.average_profiles)
        dipped = _dip(averaged["mean"], averaged["sem"])
        found[floor] = {**dipped, "dip_significant": bool(dipped["dip"] > dipped["two_sem"] + 1e-12),
                        "central_share": seed_statistics([central_share(h) for h in heaps])}  # fmt: skip
    k = CRITERIA[criterion]["share_in_se"]
    a, b = found["fixed"], found["springs"]
    diff = b["central_share"]["mean"] - a["central_share"]["mean"]
    se = math.hypot(a["central_share"]["sem"], b["central_share"]["sem"])
    same_dip = a["dip_significant"] == b["dip_significant"]
    holds = bool(same_dip and abs(diff) < k * se)

    def said(x: dict) -> str:
        word = "a significant dip" if x["dip_significant"] else "no significant dip"
        return f"D {x['dip']:.3f} against 2 s.e. {x['two_sem']:.3f}: {word}"

    text = (f"fixed floor {said(a)}; on springs {said(b)} ({'the same' if same_dip else '**not the same**'} "
            f"verdict). Central share of the load: fixed {a['central_share']['mean']:.3f} ± "
            f"{a['central_share']['sem']:.3f}, springs {b['central_share']['mean']:.3f} ± "
            f"{b['central_share']['sem']:.3f}; difference {diff:+.3f} ± {se:.3f} (criterion: within {k:g} "
            f"combined s.e., i.e. {k * se:.3f}): {'holds' if holds else '**does not hold**'}")  # fmt: skip
    return {"holds": holds, "fixed": a, "springs": b, "share_difference": diff, "combined_se": se,
            "same_dip": same_dip, "text": text}  # fmt: skip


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
    fewer = [r for r in rows if min(r["h2"], r["h3"]) < IMPACT["seeds"]]
    if fewer:
        lines += ["", f"**From an incomplete study b**: {len(fewer)} of {len(rows)} groups have fewer than "
                  f"the design's {IMPACT['seeds']} heaps each of h2 and h3 (the counts above); each verdict "
                  "is of the heaps built so far."]  # fmt: skip
    atomic_write_text(out / "protocol_map.md", "\n".join(lines) + "\n")
    return data


def group_name(g: dict) -> str:
    """A group of study b or c in words: kind, grains, protocol and impact speed."""
    speed = "" if g["impact_speed_m_s"] is None else f" {g['impact_speed_m_s']:.2f} m/s"
    springs = f" on springs {g['base_springs_N_m']:g} N/m" if g.get("base_springs_N_m") else ""
    return f"{g['kind']} {g['grains']} {g['protocol']}{speed}{springs}"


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


def floor_name(g: dict) -> str:
    """A group's floor in words: ``fixed``, or ``springs K N/m``."""
    k = g.get("base_springs_N_m")
    return "fixed" if not k else f"springs {k:g} N/m"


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


def mu_path_jobs(base: int = MU_PATH["base"]) -> list[HeapParams]:
    """Study e's heaps that `run_jobs` builds: h1 at μ = 0 by FIRE (the paper page's reference), FIRE at
    each μ of `MU_PATH`, and the default relaxation at each μ (as `dempoly.heaps.paper.jobs` builds it)."""
    reference = HeapParams(kind="h1", base=base, mu=0.0, relaxer="fire")
    fire = [HeapParams(kind="h1", base=base, mu=mu, relaxer="fire") for mu in MU_PATH["mu"]]
    return [reference, *fire, *[HeapParams(kind="h1", base=base, mu=mu) for mu in MU_PATH["mu"]]]


def default_windows(summary: dict) -> int:
    """Windows of the energy criterion (`dempoly.heaps.relaxation.window_steps`) the relaxation recorded
    in an h1 ``summary`` ran: every step of h1 is relaxation, and it stops only at a window's end."""
    window, steps = summary["relaxation"]["window_steps"], summary["steps"]
    if steps % window:
        raise InvalidParameterError(f"{steps} steps are not whole windows of {window}: not an h1 relaxation")
    return steps // window


def longer_params(default: HeapParams, summary: dict, multiple: int) -> HeapParams:
    """The heap ``default`` relaxed ``multiple`` times as long as its ``summary`` records (`MU_PATH`): the
    same dynamics, no energy criterion (``relax_energy`` 0), and a cap half a window short of
    ``multiple`` · n windows, n = `default_windows`: `relax` stops at the first window's end past the cap,
    after exactly ``multiple`` · n windows."""
    cap = (
        (multiple * default_windows(summary) - 0.5) * summary["relaxation"]["window_steps"] * summary["dt_s"]
    )
    return default.replace(relax_energy=0.0, max_relax_time=cap)


def stage_folder(heaps: Path, default: HeapParams, multiple: int) -> Path:
    """Where study e keeps ``default`` relaxed ``multiple`` times as long (1: the default's own folder)."""
    return heaps / (default.label if multiple == 1 else f"{default.label}-relaxed{multiple}x")


def continue_stage(source: Path, folder: Path, params: HeapParams) -> dict:
    """Relax the h1 saved in ``source`` on, until its relaxation (from t = 0) has passed ``params``' cap,
    and save it into ``folder`` as the heap of ``params``; returns its summary.

    The heap saved is the one ``params`` builds in one go, bit for bit (h1's relaxation starts at t = 0
    and its windows with it, `relax` alone stops it, and `Simulation.load` continues a run bit-identically;
    tests/test_studies_mupath.py builds both). Its ``wall_time_s`` adds this stage's to the source's;
    ``relaxation`` records the stage's own wall time and the folder it continued. Without ``source``'s
    state file the heap is built from the start (`run_job`).
    """
    from dempoly.heaps.ensemble import run_job
    from dempoly.heaps.relaxation import relax
    from dempoly.heaps.result import load, save

    if not (source / "state.npz").is_file():
        return run_job(params, str(folder), resume=True)
    clock = time.perf_counter()
    heap = load(source)
    if heap.params.replace(relax_energy=params.relax_energy, max_relax_time=params.max_relax_time) != params:
        raise InvalidParameterError(
            f"{source} holds {heap.params.label}, not a shorter relaxation of {params}"
        )
    record = relax(heap.sim, lambda: ~heap.sim.model.fixed, rows=heap.relaxation["rows"],
                   relax_energy=params.relax_energy, max_relax_time=params.relax_time_cap(),
                   relaxer=params.relaxer, start_time=0.0)  # fmt: skip
    record["stage_wall_time_s"] = time.perf_counter() - clock
    record["continued_from"] = source.name
    heap.params, heap.relaxation = params, record
    heap.wall_time_s += record["stage_wall_time_s"]
    save(heap, folder)
    return heap.summary()


def _longer_chain(heaps: str, default: dict, summary: dict, multiples: list[int]) -> list[str]:
    """One μ's stages, in order (what a worker runs: plain arguments); the lines to report."""
    from dempoly.heaps.ensemble import examine

    params, lines = HeapParams.from_dict(default), []
    for k in multiples:
        folder, target = stage_folder(Path(heaps), params, k), longer_params(params, summary, k)
        if examine(folder, target)[0] == "finished":
            continue
        done = continue_stage(stage_folder(Path(heaps), params, k - 1), folder, target)
        lines.append(f"{folder.name}: {done['steps']} steps, {done['simulated_time_s']:.3f} s simulated, "
                     f"stage {done['relaxation'].get('stage_wall_time_s', done['wall_time_s']):.0f} s wall, "
                     f"KE {done['relaxation']['kinetic_energy_per_particle_J']:.2e} J")  # fmt: skip
        print(lines[-1], flush=True)
    return lines


def run_longer(heaps: Path, defaults: list[JobOutcome], workers: int = 1) -> None:
    """Study e's longer relaxations: each default heap of ``defaults`` (built) relaxed 2, 3, …,
    `MU_PATH` ["longer"] times as long, each stage continued from the one before (`continue_stage`);
    a stage whose folder holds its finished heap is kept. ``workers`` ≥ 2: the μ in parallel."""
    from dempoly import outdir
    from dempoly.heaps.ensemble import process_pool

    multiples = list(range(2, MU_PATH["longer"] + 1))
    chains = [(str(heaps), o.params.to_dict(), o.summary, multiples) for o in defaults if o.ok]
    with outdir.lock(heaps):
        if workers < 2 or len(chains) < 2:
            for k in multiples:  # stage k of every μ before stage k + 1: a stopped run has as many of each
                for chain in chains:
                    _longer_chain(*chain[:3], [k])
            return
        with process_pool(min(workers, len(chains))) as pool:
            list(pool.map(_longer_chain, *zip(*chains, strict=True)))


def profile_change(p, q, peak: float) -> float:
    """The paper page's measure of a change of h1's base stresses (`dempoly.heaps.paper.statements`):
    the largest |S_zz(p) − S_zz(q)| or |S_xz(p) − S_xz(q)| over the bins, over ``peak`` (Pa)."""
    return max(float(np.nanmax(np.abs(p.S_zz - q.S_zz))), float(np.nanmax(np.abs(p.S_xz - q.S_xz)))) / peak


def mu_path_verdict(
    drift: dict, change_longer: dict, path: dict, fire_relaxed: dict, multiple: int | None = None
) -> dict:
    """Which statement follows (`CRITERIA` ["mu_path"], fixed before the runs), from, at each μ of
    `MU_PATH`: ``drift`` (the longest relaxation against the default), ``change_longer`` (the longest
    relaxation against μ = 0), ``path`` (FIRE against the default), all of the peak (`profile_change`),
    and ``fire_relaxed`` (FIRE met its criterion). A μ missing from any: not decided. ``multiple``: how
    many times the default's time the longest relaxation ran (default the design's, `MU_PATH`; less
    for a provisional verdict on an unfinished run)."""
    crit = CRITERIA["mu_path"]
    mus = MU_PATH["mu"]
    longer = MU_PATH["longer"] if multiple is None else multiple
    if not all(mu in d for mu in mus for d in (drift, change_longer, path, fire_relaxed)):
        return {"outcome": None, "text": "a heap or a stage of the longer relaxation is missing"}
    settled = all(drift[mu] < crit["settled"] for mu in mus)
    moved = ", ".join(f"μ = {mu:g}: {drift[mu]:.4f}" for mu in mus)
    if settled:
        head = (f"relaxed {longer}× longer, no bin moves by {crit['settled']} of the peak "
                f"({moved}): the default's stresses are static, and their change with μ is not unfinished "
                "relaxation")  # fmt: skip
        apart = ", ".join(f"μ = {mu:g}: {path[mu]:.4f}" for mu in mus)
        if not all(fire_relaxed[mu] for mu in mus):
            return {"outcome": "static, path not decided", "text": f"{head}; FIRE did not meet its criterion "
                    "at every μ, so whether the static state depends on the path is not decided"}  # fmt: skip
        if any(path[mu] >= crit["path"] for mu in mus):
            return {"outcome": "path dependence", "text": f"{head}. FIRE, another path to rest at the same "
                    f"μ, ends {apart} of the peak away (criterion: {crit['path']}): the frictional static "
                    "state depends on the path, and the change with μ is a property of the state the "
                    "paper's dynamics reaches"}  # fmt: skip
        return {"outcome": "friction's static state", "text": f"{head}, and FIRE ends in the same "
                f"state ({apart} of the peak, below {crit['path']}): friction itself moves the "
                "stresses"}  # fmt: skip
    bound = crit["paper_bound"]
    after = ", ".join(f"μ = {mu:g}: {change_longer[mu]:.4f}" for mu in mus)
    head = (f"the stresses still move after the default stops ({moved} of the peak over {longer}× "
            f"the time; criterion {crit['settled']})")  # fmt: skip
    if all(change_longer[mu] < bound for mu in mus):
        return {"outcome": "unfinished relaxation", "text": f"{head}, and relaxed {longer}× "
                f"longer the change with μ falls below the paper's bound {bound} ({after})"}  # fmt: skip
    return {"outcome": "partly unfinished relaxation", "text": f"{head}, but relaxed {longer}× "
            f"longer the change with μ stays at or above the paper's bound {bound} ({after})"}  # fmt: skip


def _stage_record(folder: Path, params: HeapParams):
    """The `HeapRecord` in ``folder`` if it is of ``params``, else None."""
    try:
        record = load_record(folder)
    except DempolyError:
        return None
    return record if record.params == params else None


def mu_path_page(
    out: Path, outcomes: list[JobOutcome], command: str, built_with: str, draw: Drawer | None = None
) -> dict:
    """``mupath.md``, ``mupath.json`` and ``mupath.png`` in ``out`` (study e) from the heaps in
    ``out/heaps``: ``outcomes`` of `mu_path_jobs`, and the longer relaxations `run_longer` wrote.

    ``draw(path, drawn, criteria, last)`` draws the figure (`dempoly.figures.studies_e.mu_path_figure`);
    without it the page and JSON are written and the figure on disk is left as it is."""
    crit = CRITERIA["mu_path"]
    heaps = out / "heaps"
    found = {(o.params.mu, o.params.relaxer): load_record(o.folder) for o in outcomes if o.ok}
    reference = found.get((0.0, "fire"))
    if reference is None:
        raise InvalidParameterError(f"study e's page needs h1 at μ = 0 (FIRE) in {heaps}: build it first")
    p0 = reference.profile()
    peak = float(np.nanmax(p0.S_zz))
    rows, drawn = [], {}
    for mu in MU_PATH["mu"]:
        default, fire = found.get((mu, "dynamic")), found.get((mu, "fire"))
        row: dict = {"mu": mu, "default_built": default is not None, "fire_built": fire is not None}
        stages = {}
        if default is not None:
            for k in range(1, MU_PATH["longer"] + 1):
                params = default.params if k == 1 else longer_params(default.params, default.summary, k)
                record = _stage_record(stage_folder(heaps, default.params, k), params)
                if record is not None:
                    stages[k] = record
        row["stages"] = [
            {"multiple": k, "steps": r.summary["steps"], "simulated_time_s": r.summary["simulated_time_s"],
             "change_from_mu0": profile_change(r.profile(), p0, peak),
             "drift_from_default": profile_change(r.profile(), stages[1].profile(), peak),
             "kinetic_energy_per_particle_J": r.summary["relaxation"]["kinetic_energy_per_particle_J"],
             "wall_time_s": r.summary["wall_time_s"],
             "stage_wall_time_s": r.summary["relaxation"].get("stage_wall_time_s", r.summary["wall_time_s"])}
            for k, r in stages.items()
        ]  # fmt: skip
        if fire is not None:
            row["fire"] = {"steps": fire.summary["steps"],
                           "relaxed": fire.summary["relaxation_criterion_reached"],
                           "simulated_time_s": fire.summary["simulated_time_s"],
                           "wall_time_s": fire.summary["wall_time_s"],
                           "change_from_mu0": profile_change(fire.profile(), p0, peak)}  # fmt: skip
            if default is not None:
                row["fire"]["apart_from_default"] = profile_change(fire.profile(), default.profile(), peak)
        rows.append(row)
        drawn[mu] = {"x_mm": p0.x * 1e3, "mu0": p0.S_zz / peak,
                     "stages": {k: r.profile().S_zz / peak for k, r in stages.items()},
                     "fire": None if fire is None else fire.profile().S_zz / peak,
                     "curves": [(s["multiple"], s["change_from_mu0"], s["drift_from_default"])
                                for s in row["stages"]],
                     "fire_change": row.get("fire", {}).get("change_from_mu0")}  # fmt: skip
    last = MU_PATH["longer"]
    by_mu = {r["mu"]: r for r in rows}
    full = {mu: {s["multiple"]: s for s in r["stages"]} for mu, r in by_mu.items()}
    drift = {mu: full[mu][last]["drift_from_default"] for mu in full if last in full[mu]}
    change_longer = {mu: full[mu][last]["change_from_mu0"] for mu in full if last in full[mu]}
    path = {
        mu: r["fire"]["apart_from_default"]
        for mu, r in by_mu.items()
        if "apart_from_default" in r.get("fire", {})
    }
    fire_relaxed = {mu: r["fire"]["relaxed"] for mu, r in by_mu.items() if "fire" in r}
    verdict_found = mu_path_verdict(drift, change_longer, path, fire_relaxed)
    # an unfinished run: the verdict on the longest relaxation every μ has reached, said to be provisional
    common = min((max(stages, default=1) for stages in full.values()), default=1) if full else 1
    provisional = None
    if common < last and common > 1:
        provisional = mu_path_verdict({mu: full[mu][common]["drift_from_default"] for mu in full},
                                      {mu: full[mu][common]["change_from_mu0"] for mu in full},
                                      path, fire_relaxed, multiple=common)  # fmt: skip
        provisional["multiple"] = common
    context = _stage_record(heaps / HeapParams(kind="h1", base=reference.params.base).label,
                            HeapParams(kind="h1", base=reference.params.base))  # fmt: skip
    dynamic_mu0 = None if context is None else {
        "change_from_fire": profile_change(context.profile(), p0, peak),
        "relaxed": context.summary["relaxation_criterion_reached"],
        "kinetic_energy_per_particle_J": context.summary["relaxation"]["kinetic_energy_per_particle_J"],
        "threshold_J": context.summary["relaxation"]["threshold_J"]}  # fmt: skip
    base = reference.params.base
    data = {"dempoly_version": __version__, "study": "mupath", "design": MU_PATH, "criteria": crit,
            "command": command, "built_with": built_with, "base": base, "peak_S_zz_mu0_Pa": peak,
            "reference_mu0_fire": {"steps": reference.summary["steps"],
                                   "wall_time_s": reference.summary["wall_time_s"]},
            "rows": rows, "verdict": verdict_found, "provisional_verdict": provisional,
            "dynamic_mu0": dynamic_mu0}  # fmt: skip
    write_json(out / "mupath.json", data)
    if draw is not None:
        draw(out / "mupath.png", drawn, crit, last)
    lines = [
        "# Study e: h1 and μ — path dependence or unfinished relaxation?",
        "",
        f"dempoly {__version__}. h1 (12-gons on the hexagonal lattice, lowest row fixed) at base {base}. The "
        "paper's page (`validation/paper/`) measures h1's base stresses changing with μ by 0.110 of the peak "
        "(μ = 0.3) and 0.088 (μ = 0.6), against its bound 0.1 "
        "(`dempoly.heaps.paper.CRITERIA['h1_friction']`). Each μ > 0 is relaxed three ways: **default**, the "
        "paper's dynamics until the kinetic-energy criterion (as the paper's page); **10× longer**, the same "
        "dynamics continued with no energy criterion until the relaxation's simulated time is "
        f"{last} times the default's (counted in the criterion's windows; stages of one default time, the "
        "profile recorded after each; each stage continues the one before, bit-identical to one run); and "
        "**FIRE** (`--relaxer fire`: FIRE's velocity rule on the same dynamics, a documented departure from "
        "the paper's protocol: another path to rest). The reference is h1 at μ = 0 relaxed by FIRE, as on "
        "the paper's page. The default heaps and the reference are study d's "
        "(`validation/studies/compliance/`, the same parameters: their folders were reused, wall times "
        "included). h1 is a deterministic "
        "lattice: one heap per case, **no seed spread**; the figures are exact for these heaps, not sample "
        "means (an ensemble over Luding's disorder r or a nanometre jitter would measure how sensitive the "
        "frictional state is to such details, at N heaps the cost: not run).",
        "",
        "**Measure**: the paper page's (`profile_change`), the largest change of S_zz or S_xz in any bin, of "
        f"the peak S_zz at μ = 0 ({peak:.1f} Pa). **Criterion** (fixed in "
        "`dempoly.heaps.studies.CRITERIA['mu_path']` before the runs): if the 10× longer relaxation moves no "
        f"bin by {crit['settled']} of the peak (drift) at either μ while μ moves one by ~0.1, the change "
        "is not unfinished relaxation; then FIRE (meeting its criterion) ending at least "
        f"{crit['path']} from the default at either μ makes it **path dependence** of the frictional static "
        "state, closer at both **friction's static state**. A drift of at least "
        f"{crit['settled']}: **unfinished relaxation** if after 10× the change with μ is below "
        f"{crit['paper_bound']} at both μ, else **partly unfinished relaxation**.",
        "",
        "| μ | relaxation | steps | simulated (s) | KE per particle at the end (J) | change from μ = 0 | "
        "drift from the default | wall time |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        for s in r["stages"]:
            name = "default" if s["multiple"] == 1 else f"{s['multiple']}× the default's time"
            if s["multiple"] not in (1, 2, 5, last, max(x["multiple"] for x in r["stages"])):
                continue
            lines.append(f"| {r['mu']:g} | {name} | {s['steps']} | {s['simulated_time_s']:.3f} | "
                         f"{s['kinetic_energy_per_particle_J']:.2e} | {s['change_from_mu0']:.4f} | "
                         f"{s['drift_from_default']:.4f} | {s['wall_time_s']:.0f} s |")  # fmt: skip
        f = r.get("fire")
        if f is not None:
            apart = f.get("apart_from_default")
            lines.append(f"| {r['mu']:g} | FIRE ({'criterion met' if f['relaxed'] else 'cut at its cap'}) | "
                         f"{f['steps']} | {f['simulated_time_s']:.3f} | — | {f['change_from_mu0']:.4f} | "
                         f"{'—' if apart is None else format(apart, '.4f')} (FIRE against the default) | "
                         f"{f['wall_time_s']:.0f} s |")  # fmt: skip
        if not r["stages"] and f is None:
            lines.append(f"| {r['mu']:g} | not built | | | | | | |")
    done = {r["mu"]: max((s["multiple"] for s in r["stages"]), default=0) for r in rows}
    lines += ["", "Every stage is in `mupath.json` (the table shows the default, 2×, 5×, 10× and the last "
              "stage reached); wall times are of the whole chain to that stage (each stage continues the "
              "one before; the default's is study d's build), on the project's shared 2-core machine.",
              ""]  # fmt: skip
    if any(k < last for k in done.values()):
        reached = ", ".join(f"{k}× at μ = {mu:g}" for mu, k in done.items())
        lines += [f"**Incomplete**: the longer relaxation reached {reached} "
                  f"of the design's {last}×; the verdict waits for it (the run is resumable: the same "
                  "command continues from the last stage).", ""]  # fmt: skip
    said = {None: "not decided"}.get(verdict_found["outcome"], f"**{verdict_found['outcome']}**")
    lines += [f"**What follows:** {said} — {verdict_found['text']}.", ""]
    if provisional is not None:
        lines += [f"**Provisionally**, on the relaxation {common}× the default's time (reached at both μ; "
                  f"the criterion is fixed for {last}×): {provisional['outcome']} — {provisional['text']}.",
                  ""]  # fmt: skip
    if dynamic_mu0 is not None:
        left = dynamic_mu0["kinetic_energy_per_particle_J"] / dynamic_mu0["threshold_J"]
        lines += [f"For scale, an unfinished relaxation: h1 at μ = 0 relaxed by the paper's dynamics, cut at "
                  f"its cap with {left:.0f}× the criterion's kinetic energy left "
                  "(`validation/paper/heaps/h1-base100-mu0-seed0`), differs from FIRE's μ = 0 by "
                  f"{dynamic_mu0['change_from_fire']:.4f} of the peak.", ""]  # fmt: skip
    lines += ["![S_zz differences from μ = 0, and the measures against the relaxation time](mupath.png)", "",
              f"Built with `{built_with}`; this page written by `{command}`. Summaries and profiles: "
              "`heaps/<label>/` (the longer relaxations `heaps/<label>-relaxed<k>x/`); the state files are "
              "not committed."]  # fmt: skip
    atomic_write_text(out / "mupath.md", "\n".join(lines) + "\n")
    return data


def confirmation_page(out: Path, committed: Path, protocol_map_json: Path) -> dict:
    """``confirmation.md`` and ``confirmation.json`` in ``out``: the paper's seven statements judged by
    each run of `CONFIRMATION` (``out/<run>/paper.json``, as `dempoly paper` writes it), by the committed
    base-100 default pour (``committed``, validation/paper/paper.json) and by the protocol map's chosen
    group (``protocol_map_json``), side by side (`dempoly.heaps.paper.comparison_table`)."""
    from dempoly.heaps.paper import comparison_table

    columns, described = [], []
    for name, title, command in CONFIRMATION["runs"]:
        path = out / name / "paper.json"
        data = json.loads(path.read_text()) if path.is_file() else None
        if data is None:
            columns.append((f"{title}, base {CONFIRMATION['base']}: no page yet", None))
            described.append({"run": name, "command": command, "built": False})
            continue
        kinds = [r["kind"] for r in data["runs"]]
        columns.append((f"{title}, base {data['base']}, {kinds.count('h2')} h2 + {kinds.count('h3')} h3 "
                        f"(seed {CONFIRMATION['seed']})", data["statements"]))  # fmt: skip
        described.append({"run": name, "command": command, "built": True, "base": data["base"],
                          "h2": kinds.count("h2"), "h3": kinds.count("h3"), "heaps": len(kinds),
                          "not_built": data["not_built"],
                          "failed": data["failed"], "build_time_s": data["build_time_s"],
                          "holds": [s["holds"] for s in data["statements"]]})  # fmt: skip
    paper_100 = json.loads(committed.read_text())
    kinds = [r["kind"] for r in paper_100["runs"]]
    title = (f"default pour, base {paper_100['base']}, {kinds.count('h2')} h2 + {kinds.count('h3')} h3 "
             "(seed 0; `validation/paper/`)")  # fmt: skip
    columns.append((title, paper_100["statements"]))
    mapped = json.loads(protocol_map_json.read_text())
    chosen = mapped["chosen"]
    row = next((r for r in mapped["rows"] if chosen and r["grains"] == chosen["grains"]
                and r["impact_speed_m_s"] == chosen["impact_speed_m_s"]), None)  # fmt: skip
    if row is not None:
        columns.append((f"the map's pick, base {', '.join(map(str, mapped['bases']))}, {row['h2']} h2 + "
                        f"{row['h3']} h3 (seed {IMPACT['seed']}; `validation/studies/impact/`)",
                        [{"measured": m, "holds": h} for m, h in zip(row["measured"], row["holds"],
                         strict=True)]))  # fmt: skip
    table = comparison_table(columns)
    runs = "; ".join(f"{d['run']}/: `{d['command']}`" for d in described)
    missing = [d for d in described if not d["built"] or d.get("not_built")]
    lines = [
        "# The confirmation: the map's protocol on new seeds, beside the default pour",
        "",
        f"dempoly {__version__}. Issue 19 item 7: the protocol map "
        "(`validation/studies/impact/protocol_map.md`, base 20) and its rule, written before this run "
        f"(`dempoly.heaps.studies.MAP_RULE`: {MAP_RULE}), "
        f"pick {chosen['grains']} grains poured at {chosen['impact_speed_m_s']:.2f} m/s. That protocol is "
        f"rebuilt here with {CONFIRMATION['seeds']} new seeds each of h2 and h3 (streams of root seed "
        f"{CONFIRMATION['seed']}; the map's heaps used seed {IMPACT['seed']}), beside the default pour with "
        f"the same seeds, both at base {CONFIRMATION['base']}. **Base {CONFIRMATION['base']}, not the "
        "issue's 100**: a base-100 run of `dempoly paper` takes about 10 hours of this shared 2-core "
        "machine. The criteria are the paper page's, fixed before any heap was built "
        "(`dempoly.heaps.paper.CRITERIA`); each run's own page is in its folder. Runs: " + runs + ".",
        "",
        table,
    ]
    if missing:

        def lacking(d: dict) -> str:
            kinds = [label.split("-")[0] for label in d["not_built"]]
            return (f"lacks {len(kinds)} of its {len(kinds) + d['heaps']} heaps "
                    f"({kinds.count('h2')} of h2, {kinds.count('h3')} of h3)")  # fmt: skip

        said = [
            f"{d['run']}/ "
            + ("has no page yet (not run, or no poured heap finished)" if not d["built"] else lacking(d))
            for d in missing
        ]
        lines += ["**Incomplete**: " + "; ".join(said) + ". The runs are resumable: the same commands "
                  "with `--resume` continue them.", ""]  # fmt: skip
    lines += [
        "Written by `python -m dempoly.heaps.studies confirmation` from the runs' `paper.json`, "
        "`validation/paper/paper.json` and `validation/studies/impact/protocol_map.json`."
    ]
    atomic_write_text(out / "confirmation.md", "\n".join(lines) + "\n")
    data = {"dempoly_version": __version__, "design": CONFIRMATION, "rule": MAP_RULE, "chosen": chosen,
            "runs": described, "columns": [t for t, _ in columns],
            "holding": [None if f is None else sum(s["holds"] is True for s in f)
                        for _, f in columns]}  # fmt: skip
    write_json(out / "confirmation.json", data)
    return data


if __name__ == "__main__":  # the command lives in the command-line wing, which draws the figures
    from dempoly.cli.studies import console

    console()
