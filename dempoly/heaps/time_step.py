"""The heaps' time step from base-stress error against cost: the computation of `benchmarks.heap_dt`.

h1 (μ = 0) and h2 (μ = 0.6, several seeds) are built at dt = t_c/10, t_c/20, t_c/50 and t_c/100, with
t_c = `dempoly.scene.collision_time` of two heap particles (`collision_time`, the scene that
`dempoly.heaps.heap_dt` uses). Each heap's base profile (`Heap.profile`: S_zz, S_xz in bins of two
particles along the base) is compared with the same heap (same seed) built at the finest step, and the
differences are set against the wall time of each build.

- **h1** relaxes from a lattice to a static state that does not depend on the path (μ = 0): its
  difference to the finest step is the time-step error of the paper's own result. Error measure: the
  largest difference over bins, max |ΔS_zz| and max |ΔS_xz|, as a fraction of the peak S_zz at the
  finest step (`h1_errors`). Criterion: below `H1_THRESHOLD` (1 %).
- **h2** is poured: a heap is a chaotic function of every rounding, so another dt pours another heap,
  and the meaningful comparison is with the seed-to-seed spread (`h2_errors`). Error measure: the rms
  over bins of ΔS_zz (per seed, to the same seed at the finest step), then the rms over seeds. Spread:
  the rms over bins of the standard deviation over seeds (ddof = 1) of S_zz, at the finest step. Both
  are rms over the same bins, so they compare like with like. Criterion: error below a third of the
  spread (`H2_SPREAD_FRACTION`). If two heaps at different dt are independent draws, the error is √2 ×
  the spread, whatever the dt; then the criterion cannot be met at any dt and says the dt cannot be told
  from the seed. Then a dt must leave the ensemble where it was: the rms over bins of the shift of the
  seed mean of S_zz below `ENSEMBLE_FACTOR` (twice) the shift sampling alone gives for independent
  ensembles (sqrt(2/n) × the spread). Particle counts and angles of repose (mean ± standard error over
  seeds) are reported beside it.

A dt at which any build blows up (`SimulationBlowUp`, recorded as data) is never chosen (`choose`): the
default is the cheapest (largest) dt that meets every criterion that can be met, with the reasons.

A job is a dict (kind, base, mu, seed, k with dt = t_c/k; optionally relax_energy, clearance, engine);
`run_one` builds it and returns a JSON-ready record, `run_builds` runs many on a process pool with a
cache of one file per record, and `analyse` turns the records into the errors, the spread and the
choice. The figure is `dempoly.figures.heap_plots.figure_time_step`; the command line and the Markdown are
`benchmarks.heap_dt`'s, and the validation case ``work_precision.heap`` (validation/test_heap_time_step.py)
runs the same computation at a small size.
"""

from __future__ import annotations

import json
import math
import os
import time
import warnings
from collections.abc import Callable
from concurrent.futures import as_completed
from pathlib import Path

import numpy as np

from dempoly.contact import ContactParams
from dempoly.errors import SimulationBlowUp
from dempoly.formats.io import write_json
from dempoly.heaps.ensemble import build, process_pool
from dempoly.heaps.params import SPACING, HeapParams, heap_dt, particle
from dempoly.scene import Scene
from dempoly.scene import collision_time as scene_collision_time

__all__ = [
    "ENSEMBLE_FACTOR",
    "FRACTIONS",
    "H1_THRESHOLD",
    "H2_SPREAD_FRACTION",
    "analyse",
    "choose",
    "collision_time",
    "default_k",
    "h1_errors",
    "h1_results",
    "h2_errors",
    "job_name",
    "pour_line",
    "poured_results",
    "run_builds",
    "run_one",
]

FRACTIONS = (10, 20, 50, 100)  # dt = t_c / k
H1_THRESHOLD = 0.01  # of the peak S_zz
H2_SPREAD_FRACTION = 1.0 / 3.0
# When no dt meets the spread criterion (a chaotic pouring), a dt must at least leave the seed mean where
# an independent ensemble would put it: its rms shift below twice the shift that sampling alone gives.
ENSEMBLE_FACTOR = 2.0


def collision_time(mu: float = 0.0) -> float:
    """t_c (s) of two heap particles: `dempoly.scene.collision_time` of the scene `heap_dt` uses."""
    scene = Scene(params=ContactParams(mu=mu))
    scene.add_body(particle(), (0.0, 0.0))
    scene.add_body(particle(), (0.0, 2.0 * SPACING))
    return scene_collision_time(scene)


def default_k() -> int:
    """dempoly's default heap step as k in dt = t_c/k (`dempoly.heaps.heap_dt`)."""
    return round(collision_time() / heap_dt(ContactParams()))


def run_one(job: dict) -> dict:
    """Build one heap (``job``: kind, base, mu, seed, k with dt = t_c/k) and return its record."""
    kind, k = job["kind"], int(job["k"])
    t_c = collision_time(job["mu"])
    dt = t_c / k
    wall, cpu = time.perf_counter(), time.process_time()
    base = {**job, "t_c_s": t_c, "dt_s": dt, "dt_over_t_c": 1.0 / k, "failed": None}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            extra = {key: job[key] for key in ("relax_energy", "clearance") if key in job}
            heap = build(
                kind,
                base=job["base"],
                mu=job["mu"],
                seed=job["seed"],
                dt=dt,
                engine=job.get("engine"),
                **extra,
            )
        except SimulationBlowUp as error:
            # a result of the study (this dt cannot build this heap), returned as data: the exception
            # itself does not survive pickling back from a worker
            return {
                **base,
                "failed": {"error": type(error).__name__, "cause": error.cause, "step": error.step,
                           "message": str(error)},
                "wall_time_s": time.perf_counter() - wall,
                "cpu_time_s": time.process_time() - cpu,
                "warnings": sorted({str(w.message) for w in caught}),
            }  # fmt: skip
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    p = heap.profile()
    return {
        **base,
        "dt_s": heap.sim.dt,
        "build_wall_time_s": heap.wall_time_s,
        "wall_time_s": wall,
        "cpu_time_s": cpu,
        "steps": int(heap.sim.state.step),
        "simulated_time_s": float(heap.sim.time),
        "n_particles": int(heap.particles.sum()),
        "n_bodies": int(heap.sim.model.n_bodies),
        "engine": heap.sim.engine_name,
        "threads": os.environ.get("DEMPOLY_THREADS"),
        "relaxation": heap.relaxation,
        "angle_of_repose_deg": float(heap.summary()["angle_of_repose_deg"]),
        "warnings": sorted({str(w.message) for w in caught}),
        "profile": {
            "x_m": p.x.tolist(),
            "S_zz_Pa": p.S_zz.tolist(),
            "S_xz_Pa": p.S_xz.tolist(),
            "phi_deg": p.phi_deg.tolist(),
            "n_particles": p.n_particles.tolist(),
        },
    }


def job_name(job: dict) -> str:
    """The file name (without .json) of a job's cached record: every field that changes the build."""
    name = f"{job['kind']}-base{job['base']}-mu{job['mu']}-seed{job['seed']}-tc{job['k']}"
    name += f"-clear{job['clearance']:g}" if "clearance" in job else ""
    return name + (f"-relax{job['relax_energy']:g}" if "relax_energy" in job else "")


def run_builds(
    jobs: list[dict], cache: Path | None, workers: int, log: Callable[[str], None] = print
) -> list[dict]:
    """The records of ``jobs`` (see the module docstring), in their order.

    Runs them (longest first) on ``workers`` forkserver processes (`dempoly.heaps.process_pool`; one: in
    this process), reusing the records cached in the folder ``cache`` (None: no cache) and writing each new
    one there; ``log`` gets one line per build.
    """
    records: dict[str, dict] = {}
    todo = []
    for job in jobs:
        path = cache / f"{job_name(job)}.json" if cache else None
        if path is not None and path.exists():
            records[job_name(job)] = json.loads(path.read_text())
        else:
            todo.append(job)
    # the cost grows with k and with the heap's particles (h2 pours more than h1 holds)
    todo.sort(key=lambda j: -j["k"] * (3.0 if j["kind"] != "h1" else 1.0) * j["base"] ** 2)
    if todo:
        if workers <= 1:
            done = ((job, run_one(job)) for job in todo)
            for job, rec in done:
                _store(records, cache, job, rec, log)
        else:
            with process_pool(workers) as pool:
                futures = {pool.submit(run_one, job): job for job in todo}
                for f in as_completed(futures):
                    _store(records, cache, futures[f], f.result(), log)
    return [records[job_name(j)] for j in jobs]


def _store(records: dict, cache: Path | None, job: dict, rec: dict, log: Callable[[str], None]) -> None:
    records[job_name(job)] = rec
    if cache is not None:
        cache.mkdir(parents=True, exist_ok=True)
        write_json(cache / f"{job_name(job)}.json", rec)  # a profile's empty bins (NaN) as null
    if rec["failed"]:
        log(f"  {job_name(job)}: FAILED after {rec['wall_time_s']:.1f} s: {rec['failed']['message']}")
        return
    log(
        f"  {job_name(job)}: {rec['n_particles']} particles, {rec['steps']} steps, "
        f"{rec['wall_time_s']:.1f} s wall, {rec['cpu_time_s']:.1f} s CPU, "
        f"relaxed {rec['relaxation']['reached']}"
    )


def _profile(rec: dict, key: str) -> np.ndarray:
    return np.asarray(rec["profile"][key], dtype=float)


def h1_errors(records: list[dict]) -> list[dict]:
    """Per dt: max over bins of |ΔS_zz|, |ΔS_xz| to the finest step, as fractions of its peak S_zz."""
    finest = max(records, key=lambda r: r["k"])
    zz0, xz0 = _profile(finest, "S_zz_Pa"), _profile(finest, "S_xz_Pa")
    peak = float(np.nanmax(zz0))
    rows = []
    for r in sorted(records, key=lambda r: r["k"]):
        row = {
            "k": r["k"],
            "dt_over_t_c": r["dt_over_t_c"],
            "dt_s": r["dt_s"],
            "wall_time_s": r["wall_time_s"],
            "cpu_time_s": r["cpu_time_s"],
            "failed": r["failed"],
            "peak_S_zz_Pa": peak,
        }
        if r["failed"]:
            rows.append({**row, "error_S_zz": None, "error_S_xz": None})
            continue
        dzz = np.abs(_profile(r, "S_zz_Pa") - zz0)
        dxz = np.abs(_profile(r, "S_xz_Pa") - xz0)
        rows.append(
            {
                **row,
                "steps": r["steps"],
                "n_particles": r["n_particles"],
                "relaxed": r["relaxation"]["reached"],
                "max_abs_dS_zz_Pa": float(np.nanmax(dzz)),
                "max_abs_dS_xz_Pa": float(np.nanmax(dxz)),
                "error_S_zz": float(np.nanmax(dzz)) / peak,
                "error_S_xz": float(np.nanmax(dxz)) / peak,
            }
        )
    return rows


def _rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.nanmean(np.square(a))))


def h2_errors(records: list[dict]) -> dict:
    """Per dt: rms over bins (then over seeds) of ΔS_zz, ΔS_xz to the same seed at the finest step;
    the seed spread (rms over bins of the standard deviation over seeds) at each dt; the shift of the
    seed mean against its sampling error. Seeds whose build failed at a dt are listed, not compared."""
    ks = sorted({r["k"] for r in records})
    finest = ks[-1]
    by = {(r["k"], r["seed"]): r for r in records}
    seeds = sorted(s for (k, s), r in by.items() if k == finest and not r["failed"])
    ref_zz = np.array([_profile(by[finest, s], "S_zz_Pa") for s in seeds])
    ref_xz = np.array([_profile(by[finest, s], "S_xz_Pa") for s in seeds])
    spread = _rms(np.nanstd(ref_zz, axis=0, ddof=1))
    spread_xz = _rms(np.nanstd(ref_xz, axis=0, ddof=1))
    peak = float(np.nanmax(np.nanmean(ref_zz, axis=0)))
    rows = []
    for k in ks:
        runs = [by[k, s] for s in seeds]
        ok = [i for i, r in enumerate(runs) if not r["failed"]]
        row = {
            "k": k,
            "dt_over_t_c": 1.0 / k,
            "dt_s": runs[0]["dt_s"],
            "seeds": seeds,
            "failed": {str(seeds[i]): r["failed"] for i, r in enumerate(runs) if r["failed"]},
            "wall_time_s": [r["wall_time_s"] for r in runs],
            "mean_wall_time_s": float(np.mean([r["wall_time_s"] for r in runs])),
            "cpu_time_s": [r["cpu_time_s"] for r in runs],
            "steps": [r.get("steps") for r in runs],
            "n_particles": [r.get("n_particles") for r in runs],
            "relaxed": [r["relaxation"]["reached"] if not r["failed"] else None for r in runs],
            "angle_of_repose_deg": [r.get("angle_of_repose_deg") for r in runs],
        }
        if len(ok) < 2:
            rows.append({**row, "error_S_zz_Pa": None, "error_S_xz_Pa": None, "mean_shift_S_zz_Pa": None})
            continue
        zz = np.array([_profile(runs[i], "S_zz_Pa") for i in ok])
        xz = np.array([_profile(runs[i], "S_xz_Pa") for i in ok])
        per_seed = [_rms(zz[j] - ref_zz[i]) for j, i in enumerate(ok)]
        per_seed_xz = [_rms(xz[j] - ref_xz[i]) for j, i in enumerate(ok)]
        # the seed means at two dt differ by sampling alone, with rms ≈ sqrt(2/n)·spread, when a dt
        # acts like a new seed; by less when the two ensembles are correlated
        mean_shift = _rms(np.nanmean(zz, axis=0) - np.nanmean(ref_zz[ok], axis=0))
        counts = np.array([runs[i]["n_particles"] for i in ok], dtype=float)
        angles = np.array([runs[i]["angle_of_repose_deg"] for i in ok], dtype=float)  # null: NaN
        rows.append(
            {
                **row,
                "n_particles_mean": float(counts.mean()),
                "n_particles_standard_error": float(counts.std(ddof=1) / math.sqrt(len(ok))),
                "angle_of_repose_mean_deg": float(angles.mean()),
                "angle_of_repose_standard_error_deg": float(angles.std(ddof=1) / math.sqrt(len(ok))),
                "rms_dS_zz_per_seed_Pa": per_seed,
                "rms_dS_xz_per_seed_Pa": per_seed_xz,
                "error_S_zz_Pa": _rms(np.array(per_seed)),
                "error_S_xz_Pa": _rms(np.array(per_seed_xz)),
                "spread_S_zz_at_this_dt_Pa": _rms(np.nanstd(zz, axis=0, ddof=1)),
                "mean_shift_S_zz_Pa": mean_shift,
                "mean_shift_sampling_rms_if_independent_Pa": math.sqrt(2.0 / len(ok)) * spread,
            }
        )
    return {
        "seeds": seeds,
        "finest_k": finest,
        "peak_mean_S_zz_Pa": peak,
        "spread_S_zz_Pa": spread,
        "spread_S_xz_Pa": spread_xz,
        "spread_definition": "rms over bins of the standard deviation over seeds (ddof=1) of S_zz at "
        "the finest dt",
        "error_definition": "rms over bins of S_zz(dt) − S_zz(finest dt), same seed; rms over seeds",
        "threshold_Pa": H2_SPREAD_FRACTION * spread,
        "rows": rows,
    }


def _poured_checks(data: dict, candidates: list[int]) -> tuple[dict, dict, bool]:
    """For one poured heap: which dt built every seed, which pass, and whether the spread test can pass."""
    built = {r["k"]: not r["failed"] and r["error_S_zz_Pa"] is not None for r in data["rows"]}
    spread_ok = {r["k"]: built[r["k"]] and r["error_S_zz_Pa"] < data["threshold_Pa"] for r in data["rows"]}
    # the heap's own reference step meets any criterion trivially (error 0): it does not count
    meetable = any(spread_ok.get(k, False) for k in candidates if k != data["finest_k"])
    ensemble_ok = {
        r["k"]: built[r["k"]]
        and r["mean_shift_S_zz_Pa"] <= ENSEMBLE_FACTOR * r["mean_shift_sampling_rms_if_independent_Pa"]
        for r in data["rows"]
    }
    return built, spread_ok if meetable else ensemble_ok, meetable


def choose(h1_rows: list[dict] | None, poured: dict[str, dict], finest: int) -> dict:
    """The cheapest dt meeting the criteria (see the module docstring); ``poured``: name -> `h2_errors`."""
    ks = {r["k"] for r in h1_rows or []}
    for data in poured.values():
        ks |= {r["k"] for r in data["rows"]}
    candidates = [k for k in sorted(ks) if k != finest]
    h1_ok = {
        r["k"]: not r["failed"] and r["error_S_zz"] < H1_THRESHOLD and r["error_S_xz"] < H1_THRESHOLD
        for r in h1_rows or []
    }
    checks = {name: _poured_checks(data, candidates) for name, data in poured.items()}
    reasons = []
    chosen = None
    for k in candidates:  # cheapest (smallest k) first; a dt at which a build blew up is never chosen
        if h1_ok.get(k, True) and all(b.get(k, True) and ok.get(k, True) for b, ok, _ in checks.values()):
            chosen = k
            break
    if chosen is None:
        chosen = finest
        reasons.append("no coarser dt met the criteria: the finest step studied")
    if h1_rows:
        row = next(r for r in h1_rows if r["k"] == chosen)
        reasons.append(
            f"h1: max |ΔS_zz| = {100 * row['error_S_zz']:.3g} %, "
            f"max |ΔS_xz| = {100 * row['error_S_xz']:.3g} % of the peak S_zz "
            f"(criterion < {100 * H1_THRESHOLD:g} %)"
        )
        for r in (r for r in h1_rows if r["k"] < chosen):
            if r["failed"]:
                f = r["failed"]
                reasons.append(
                    f"h1 at t_c/{r['k']}: the build blew up ({f['cause']} check, step {f['step']})"
                )
            else:
                verdict = "meets" if h1_ok[r["k"]] else "fails"
                reasons.append(
                    f"h1 at t_c/{r['k']}: {100 * r['error_S_zz']:.3g} % / {100 * r['error_S_xz']:.3g} % "
                    f"({verdict} the criterion)"
                )
    for name, data in poured.items():
        _, _, meetable = checks[name]
        row = next((r for r in data["rows"] if r["k"] == chosen), None)
        if row is None:
            reasons.append(f"{name}: not run at t_c/{chosen}")
            continue
        for r in data["rows"]:
            if r["failed"]:
                reasons.append(
                    f"{name} at t_c/{r['k']}: {len(r['failed'])} of {len(r['seeds'])} seeds blew up ("
                    + "; ".join(f"seed {s}: {f['cause']} at step {f['step']}" for s, f in r["failed"].items())
                    + ")"
                )
        ratio = row["error_S_zz_Pa"] / data["spread_S_zz_Pa"]
        if chosen == data["finest_k"]:
            reasons.append(f"{name}: t_c/{chosen} is its own reference step (nothing finer was run)")
            continue
        if meetable:
            reasons.append(
                f"{name}: error {ratio:.2g} × the seed spread (criterion < {H2_SPREAD_FRACTION:.2g})"
            )
            continue
        ratios = {
            f"t_c/{r['k']}": round(r["error_S_zz_Pa"] / data["spread_S_zz_Pa"], 3)
            for r in data["rows"]
            if r["k"] != data["finest_k"] and r["error_S_zz_Pa"] is not None
        }
        shift = row["mean_shift_S_zz_Pa"] / row["mean_shift_sampling_rms_if_independent_Pa"]
        reasons.append(
            f"{name} (reference t_c/{data['finest_k']}): no dt meets error < spread/3: error/spread = "
            f"{ratios} (√2 ≈ 1.41 if another dt pours an independent heap), so that criterion cannot "
            "tell one dt from another and does not decide; the ensemble is compared instead: at t_c/"
            f"{chosen} the seed mean of S_zz moved by {row['mean_shift_S_zz_Pa']:.3g} Pa rms, {shift:.2g} × "
            f"what sampling alone gives for independent ensembles (criterion ≤ {ENSEMBLE_FACTOR:g})"
        )
    return {
        "k": chosen,
        "dt_over_t_c": 1.0 / chosen,
        "spread_criterion_meetable": {name: checks[name][2] for name in poured},
        "why": reasons,
    }


def h1_results(records: list[dict]) -> dict:
    """`h1_errors` with what the figure and the tables need."""
    finest = max(records, key=lambda r: r["k"])
    return {
        "base": finest["base"],
        "mu": finest["mu"],
        "n_particles": finest["n_particles"],
        "finest_k": finest["k"],
        "relax_energy": finest.get("relax_energy", "the builder's default"),
        "peak_S_zz_Pa": float(np.nanmax(_profile(finest, "S_zz_Pa"))),
        "error_definition": "max over bins of |S(dt) − S(finest dt)| / peak S_zz(finest dt)",
        "threshold": H1_THRESHOLD,
        "rows": h1_errors(records),
    }


def poured_results(records: list[dict]) -> dict:
    """A poured heap's results from its runs (one kind, one base): base, μ, the pour (clearance in
    spacings, impact speed in m/s) and `h2_errors`."""
    first = records[0]
    default = HeapParams(kind=first["kind"], base=first["base"])
    clearance = first.get("clearance", default.clearance)
    pour = HeapParams(kind=first["kind"], base=first["base"], clearance=clearance)
    return {
        "base": first["base"],
        "mu": first["mu"],
        "clearance": clearance,
        "impact_speed_m_s": pour.nominal_impact_speed(),
        **h2_errors(records),
    }


def pour_line(data: dict, sep: str) -> str:
    """``sep`` and the pour of a poured heap's results, or nothing for results written before the pour
    was recorded (the committed default study, `heap-dt-xeon-2core.json`)."""
    if "clearance" not in data:
        return ""
    return (
        f"{sep}impact ≈ {data['impact_speed_m_s']:.2f} m/s (source {data['clearance']:g} spacings above "
        "the top)"
    )


def analyse(
    h1_records: list[dict],
    h2_records: list[dict],
    h1_equal_time: list[dict] | None = None,
    h3_records: list[dict] | None = None,
) -> dict:
    """The errors, the spread and the choice, from the run records.

    ``h1_equal_time``: h1 built with ``relax_energy=0``, so that every dt relaxes for the same simulated
    time (the cap): its differences are the integration error alone, without the effect of the
    relaxation criterion stopping each dt at another moment. Reported, not used for the choice.
    """
    results: dict = {}
    finest = max(FRACTIONS)
    if h1_records:
        results["h1"] = h1_results(h1_records)
        finest = results["h1"]["finest_k"]
    if h1_equal_time:
        results["h1_equal_time"] = h1_results(h1_equal_time)
    for name, records in (("h2", h2_records), ("h3", h3_records)):
        if records:
            results[name] = poured_results(records)
            finest = max(finest, results[name]["finest_k"])
    poured = {name: results[name] for name in ("h2", "h3") if name in results}
    results["chosen"] = choose(results.get("h1", {}).get("rows"), poured, finest)
    return results
