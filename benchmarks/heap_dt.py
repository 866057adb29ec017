"""The heap time step from error against cost: ``python -m benchmarks.heap_dt --out STEM``.

h1 (μ = 0) and h2 (μ = 0.6, several seeds) are built at dt = t_c/10, t_c/20, t_c/50 and t_c/100, with
t_c = `dempoly.scene.collision_time` of two heap particles (the scene `dempoly.heaps.heap_dt` uses;
its suggest_dt, today's default, is t_c/50). Each heap's base profile (`Heap.profile`: S_zz, S_xz in
bins of two particles along the base) is compared with the same heap (same seed) built at the finest
step, and the differences are set against the wall time of each build.

- **h1** relaxes from a lattice to a static state that does not depend on the path (μ = 0): its
  difference to the finest step is the time-step error of the paper's own result. Error measure: the
  largest difference over bins, max |ΔS_zz| and max |ΔS_xz|, as a fraction of the peak S_zz at the
  finest step. Criterion: below 1 %.
- **h2** is poured: a heap is a chaotic function of every rounding, so another dt pours another heap,
  and the meaningful comparison is with the seed-to-seed spread. Error measure: the rms over bins of
  ΔS_zz (per seed, to the same seed at the finest step), then the rms over seeds. Spread: the rms over
  bins of the standard deviation over seeds (ddof = 1) of S_zz, at the finest step. Both are rms over
  the same bins, so they compare like with like. Criterion: error below a third of the spread. If two
  heaps at different dt are independent draws, the error is √2 × the spread, whatever the dt; then
  the criterion cannot be met at any dt and says the dt cannot be told from the seed. Then a dt must
  leave the ensemble where it was: the rms over bins of the shift of the seed mean of S_zz below
  twice the shift sampling alone gives for independent ensembles (sqrt(2/n) × the spread). Particle
  counts and angles of repose (mean ± standard error over seeds) are reported beside it.

A dt at which any build blows up (`SimulationBlowUp`, recorded as data) is never chosen.

The default is the cheapest (largest) dt that meets every criterion that can be met; the JSON says
which criterion decided and why. Writes ``OUT.json`` (every run: dt, its fraction of t_c, wall and
CPU time, steps, particles, relaxation, the profile; the errors, the spread and the choice),
``OUT.md`` and ``OUT.png``. Runs are cached one file per run in ``OUT-runs/`` (not committed), so
an interrupted study resumes and the analysis can be redone without simulating.

``--clearance C`` pours h2/h3 from a source C spacings above the top (`HeapParams.clearance`), i.e. at
another impact speed (`benchmarks.heap_pour`): a faster pour needs its own time-step check.

Run it as the brief of issue 9 says: ``DEMPOLY_THREADS=1 nice -n 5 python -m benchmarks.heap_dt
--out benchmarks/results/heap-dt-xeon-2core`` (two worker processes, one numba thread each).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np

FRACTIONS = (10, 20, 50, 100)  # dt = t_c / k
H1_THRESHOLD = 0.01  # of the peak S_zz
H2_SPREAD_FRACTION = 1.0 / 3.0
# When no dt meets the spread criterion (a chaotic pouring), a dt must at least leave the seed mean where
# an independent ensemble would put it: its rms shift below twice the shift that sampling alone gives.
ENSEMBLE_FACTOR = 2.0


def collision_time(mu: float = 0.0) -> float:
    """t_c (s) of two heap particles: `dempoly.scene.collision_time` of the scene `heap_dt` uses."""
    from dempoly.contact import ContactParams
    from dempoly.heaps import SPACING, particle
    from dempoly.scene import Scene
    from dempoly.scene import collision_time as t_c

    scene = Scene(params=ContactParams(mu=mu))
    scene.add_body(particle(), (0.0, 0.0))
    scene.add_body(particle(), (0.0, 2.0 * SPACING))
    return t_c(scene)


def default_k() -> int:
    """dempoly's default heap step as k in dt = t_c/k (`dempoly.heaps.heap_dt`)."""
    from dempoly.contact import ContactParams
    from dempoly.heaps import heap_dt

    return round(collision_time() / heap_dt(ContactParams()))


def run_one(job: dict) -> dict:
    """Build one heap (``job``: kind, base, mu, seed, k with dt = t_c/k) and return its record."""
    from dempoly import heaps
    from dempoly.errors import SimulationBlowUp

    kind, k = job["kind"], int(job["k"])
    t_c = collision_time(job["mu"])
    dt = t_c / k
    wall, cpu = time.perf_counter(), time.process_time()
    base = {**job, "t_c_s": t_c, "dt_s": dt, "dt_over_t_c": 1.0 / k, "failed": None}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            extra = {key: job[key] for key in ("relax_energy", "clearance") if key in job}
            heap = heaps.build(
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


def _job_name(job: dict) -> str:
    name = f"{job['kind']}-base{job['base']}-mu{job['mu']}-seed{job['seed']}-tc{job['k']}"
    name += f"-clear{job['clearance']:g}" if "clearance" in job else ""
    return name + (f"-relax{job['relax_energy']:g}" if "relax_energy" in job else "")


def run_jobs(jobs: list[dict], cache: Path | None, workers: int, log=print) -> list[dict]:
    """Run ``jobs`` (longest first) on ``workers`` forkserver processes, reusing cached records."""
    from concurrent.futures import as_completed

    from dempoly.heaps import process_pool

    records: dict[str, dict] = {}
    todo = []
    for job in jobs:
        path = cache / f"{_job_name(job)}.json" if cache else None
        if path is not None and path.exists():
            records[_job_name(job)] = json.loads(path.read_text())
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
    return [records[_job_name(j)] for j in jobs]


def _store(records: dict, cache: Path | None, job: dict, rec: dict, log) -> None:
    records[_job_name(job)] = rec
    if cache is not None:
        from dempoly.io import atomic_write_text

        # not write_json: a profile's empty bins are NaN, which its strict JSON refuses
        cache.mkdir(parents=True, exist_ok=True)
        atomic_write_text(cache / f"{_job_name(job)}.json", json.dumps(rec))
    if rec["failed"]:
        log(f"  {_job_name(job)}: FAILED after {rec['wall_time_s']:.1f} s: {rec['failed']['message']}")
        return
    log(
        f"  {_job_name(job)}: {rec['n_particles']} particles, {rec['steps']} steps, "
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
        angles = np.array([runs[i]["angle_of_repose_deg"] for i in ok])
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


def _two_and_five(value: float, _position) -> str:
    """Minor tick labels of a log axis at 2 and 5 times a power of ten only (the others crowd)."""
    mantissa = value / 10 ** math.floor(math.log10(value) + 1e-9)
    return f"{value:g}" if round(mantissa) in (2, 5) and abs(mantissa - round(mantissa)) < 1e-6 else ""


def make_figure(results: dict):
    """Error against wall time per run, log-log, with the thresholds (a matplotlib Figure)."""
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter

    panels = [name for name in ("h1", "h2", "h3") if results.get(name)]
    # one panel above the other: side by side, a page shrank the three to a third and their legends
    # to 6-px type
    fig, axes = plt.subplots(len(panels), 1, figsize=(8.0, 7.0 * len(panels)), squeeze=False)
    for ax, name in zip(axes[:, 0], panels, strict=True):
        data = results[name]
        failed = [r for r in data["rows"] if r["failed"]]
        if name == "h1":
            rows = [r for r in data["rows"] if r["k"] != data["finest_k"] and not r["failed"]]
            peak = data["peak_S_zz_Pa"]
            for key, label, marker in (
                ("max_abs_dS_zz_Pa", "max |ΔS_zz|", "o"),
                ("max_abs_dS_xz_Pa", "max |ΔS_xz|", "s"),
            ):
                x = [r["wall_time_s"] for r in rows]
                y = [max(r[key], 1e-12 * peak) for r in rows]
                ax.plot(x, y, marker=marker, label=label)
                for r, xi, yi in zip(rows, x, y, strict=True):
                    ax.annotate(
                        f"t_c/{r['k']}", (xi, yi), textcoords="offset points", xytext=(4, 4), fontsize=8
                    )
            equal = results.get("h1_equal_time")
            if equal:
                rows_eq = [r for r in equal["rows"] if r["k"] != equal["finest_k"] and not r["failed"]]
                x = [r["wall_time_s"] for r in rows_eq]
                y = [max(r["max_abs_dS_zz_Pa"], 1e-12 * peak) for r in rows_eq]
                ax.plot(x, y, marker="^", ls="-.", label="max |ΔS_zz|, every dt relaxed to the cap")
                for r, xi, yi in zip(rows_eq, x, y, strict=True):
                    ax.annotate(
                        f"t_c/{r['k']}", (xi, yi), textcoords="offset points", xytext=(4, -10), fontsize=8
                    )
            ax.axhline(H1_THRESHOLD * peak, color="k", ls="--", label="1 % of peak S_zz")
            ax.plot([], [], " ", label="one build per dt: no spread to show")
            ax.set_title(f"h1, base {data['base']}, μ = {data['mu']} ({data['n_particles']} particles)")
            ax.set_ylabel(f"max over base bins of |S(dt) − S(t_c/{data['finest_k']})| (Pa)")
            finest = next(r for r in data["rows"] if r["k"] == data["finest_k"])
            ax.axvline(finest["wall_time_s"], color="0.6", ls=":", label=f"cost of t_c/{data['finest_k']}")
        else:
            rows = [r for r in data["rows"] if r["k"] != data["finest_k"] and r["error_S_zz_Pa"] is not None]
            for key, per_seed, label, marker in (
                ("error_S_zz_Pa", "rms_dS_zz_per_seed_Pa", "rms ΔS_zz (seed rms; bars: seed range)", "o"),
                ("error_S_xz_Pa", "rms_dS_xz_per_seed_Pa", "rms ΔS_xz (seed rms; bars: seed range)", "s"),
            ):
                x = [r["mean_wall_time_s"] for r in rows]
                y = [r[key] for r in rows]
                # the spread over seeds: the range (min to max) of the seeds' own errors, and of their
                # wall times (4 to 8 seeds: a quartile range would interpolate between two of them)
                yerr = [[v - min(r[per_seed]) for v, r in zip(y, rows, strict=True)],
                        [max(r[per_seed]) - v for v, r in zip(y, rows, strict=True)]]  # fmt: skip
                xerr = [[v - min(r["wall_time_s"]) for v, r in zip(x, rows, strict=True)],
                        [max(r["wall_time_s"]) - v for v, r in zip(x, rows, strict=True)]]  # fmt: skip
                ax.errorbar(x, y, yerr=yerr, xerr=xerr, marker=marker, capsize=3, label=label)
                for r, xi, yi in zip(rows, x, y, strict=True):
                    ax.annotate(
                        f"t_c/{r['k']}", (xi, yi), textcoords="offset points", xytext=(4, 4), fontsize=8
                    )
            x = [r["mean_wall_time_s"] for r in rows]
            y = [r["mean_shift_S_zz_Pa"] for r in rows]
            ax.plot(x, y, marker="^", ls="-.", label="rms shift of the seed mean S_zz")
            counts = [n for r in data["rows"] for n in r["n_particles"] if n is not None]
            ax.axhline(data["spread_S_zz_Pa"], color="C3", ls=":", label="seed spread of S_zz")
            sampling = ENSEMBLE_FACTOR * math.sqrt(2.0 / len(data["seeds"])) * data["spread_S_zz_Pa"]
            ax.axhline(
                sampling,
                color="C2",
                ls=":",
                label=f"{ENSEMBLE_FACTOR:g} × its sampling rms (mean shift limit)",
            )
            ax.axhline(data["threshold_Pa"], color="k", ls="--", label="spread / 3")
            ax.set_title(
                f"{name}, base {data['base']}, μ = {data['mu']}, {len(data['seeds'])} seeds "
                f"({min(counts)}–{max(counts)} particles)" + _pour_line(data, "\n"),
                fontsize=10,
            )
            ax.set_ylabel(f"rms over base bins of the difference to t_c/{data['finest_k']} (Pa)")
            finest = next(r for r in data["rows"] if r["k"] == data["finest_k"])
            ax.axvline(
                finest["mean_wall_time_s"], color="0.6", ls=":", label=f"cost of t_c/{data['finest_k']}"
            )
        for r in failed:
            what = "blew up" if name == "h1" else f"{len(r['failed'])}/{len(r['seeds'])} seeds blew up"
            ax.plot([], [], " ", label=f"t_c/{r['k']}: {what} (not plotted)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        lo, hi = ax.get_xlim()
        if hi < 3.0 * lo:
            # widen to a factor of 3, so that two ticks at least are labelled
            centre = math.sqrt(lo * hi)
            ax.set_xlim(centre / math.sqrt(3.0), centre * math.sqrt(3.0))
        ax.set_xlabel("wall time per heap build (s); one numba thread, shared machine")
        # plain numbers: a panel may span less than a decade, where 10^x labels crowd
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        ax.xaxis.set_minor_formatter(FuncFormatter(_two_and_five))
        ax.grid(True, which="both", alpha=0.3)
        # below the axes: inside, it hides points wherever the errors fall
        ax.legend(fontsize=9, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2)
    fig.suptitle(
        "Heap time step: base-stress error against cost (compression positive)\n"
        f"chosen dt = t_c/{results['chosen']['k']}"
    )
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.75 / fig.get_figheight()))  # room for the two-line title
    return fig


def figure(results: dict, path: Path) -> None:
    """`make_figure`, saved as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = make_figure(results)
    fig.savefig(path, dpi=120)
    plt.close(fig)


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
    from benchmarks.heap_pour import impact_speed
    from dempoly.heaps import HeapParams

    first = records[0]
    default = HeapParams(kind=first["kind"], base=first["base"])
    clearance = first.get("clearance", default.clearance)
    return {
        "base": first["base"],
        "mu": first["mu"],
        "clearance": clearance,
        "impact_speed_m_s": impact_speed(default.drop_speed, clearance),
        **h2_errors(records),
    }


def _pour_line(data: dict, sep: str) -> str:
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


def markdown(results: dict) -> str:
    lines = [
        f"# Heap time step: error against cost ({results['machine']['name']})"
        # a study of another pour says so in its title, where a table of contents shows it
        + "".join(
            f", {name} at base {results[name]['base']}, {results[name]['impact_speed_m_s']:.2f} m/s impact"
            for name in ("h2", "h3")
            if "clearance" in results.get(name, {})
        ),
        "",
        *([f"`{results['command']}`", ""] if "command" in results else []),
        f"t_c = {results['t_c_s']:.4g} s (`collision_time` of two heap particles); today's default "
        f"`heap_dt` = t_c/{results['default_k']} = {results['t_c_s'] / results['default_k']:.4g} s. "
        "Gear6 (c0 = 3/16), compiled engine, "
        f"DEMPOLY_THREADS={results['threads']}, {results['workers']} builds in parallel, "
        f"nice {results.get('nice', 5)}, "
        f"on a machine shared with other work. The builds took {results['sum_of_build_cpu_times_s']:.0f} s "
        f"of CPU ({results['sum_of_build_wall_times_s']:.0f} s of wall time summed over builds).",
        "",
        "Wall times are of builds sharing two cores with other work (the CPU time of each build is "
        "listed beside it; their ratio is the share of a core the build got). Gear6's limit for one "
        "damped contact is 0.18 t_c (`dempoly.scene`); in a hexagonal lattice of face contacts the fastest "
        "mode is √3 faster than a pair's (the largest eigenvalue of the lattice's dynamical matrix is 6k/m, "
        "a free pair's 2k/m), which puts the heap's limit near 0.18/√3 ≈ 0.10 t_c: an estimate, "
        "consistent with every heap blowing up at t_c/10.",
        "",
        f"**Chosen default: dt = t_c/{results['chosen']['k']}.** "
        + " ".join(f"{w}." for w in results["chosen"]["why"]),
        "",
    ]
    for name, title in (
        ("h1", "the builder's relaxation criterion"),
        ("h1_equal_time", "relax_energy = 0: every dt relaxes to the cap, the same simulated time"),
    ):
        if name not in results:
            continue
        d = results[name]
        lines += [
            f"## h1, base {d['base']}, μ = {d['mu']}, {title}: {d['n_particles']} particles; peak S_zz = "
            f"{d['peak_S_zz_Pa']:.4g} Pa",
            "",
            "| dt | dt (s) | steps | wall (s) | CPU (s) | relaxed | max abs dS_zz / peak | "
            "max abs dS_xz / peak |",
            "| --- | --- | --- | --- | --- | --- | --- | --- |",
        ]
        for r in d["rows"]:
            if r["failed"]:
                message = r["failed"]["message"].replace("|", "\\|")
                # the failure spans the six columns after dt: one cell with the message, five empty
                lines.append(f"| t_c/{r['k']} | {r['dt_s']:.3g} | failed: {message} |" + " |" * 5)
                continue
            lines.append(
                f"| t_c/{r['k']} | {r['dt_s']:.3g} | {r['steps']} | {r['wall_time_s']:.1f} | "
                f"{r['cpu_time_s']:.1f} | {r['relaxed']} | {r['error_S_zz']:.2e} | {r['error_S_xz']:.2e} |"
            )
        lines.append("")
    for name in ("h2", "h3"):
        if name not in results:
            continue
        d = results[name]
        lines += [
            f"## {name}, base {d['base']}, μ = {d['mu']}, seeds {d['seeds']}{_pour_line(d, ', ')}; "
            "seed spread of S_zz "
            f"{d['spread_S_zz_Pa']:.4g} Pa ({d['spread_definition']}); peak of the seed mean "
            f"{d['peak_mean_S_zz_Pa']:.4g} Pa",
            "",
            f"Error: {d['error_definition']}.",
            "",
            "| dt | particles | particles, mean ± s.e. | angle of repose (°), mean ± s.e. | mean wall (s) | "
            "mean CPU (s) | error S_zz (Pa) | error / spread | error S_xz (Pa) | mean shift (Pa) | "
            "its sampling rms if independent (Pa) |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        ]
        for r in d["rows"]:
            if r["error_S_zz_Pa"] is None:
                lines.append(
                    f"| t_c/{r['k']} | {r['n_particles']} | | | {r['mean_wall_time_s']:.1f} | | "
                    f"failed: seeds {sorted(r['failed'])} of {r['seeds']} |||||"
                )
                continue
            lines.append(
                f"| t_c/{r['k']} | {r['n_particles']} | {r['n_particles_mean']:.1f} ± "
                f"{r['n_particles_standard_error']:.1f} | {r['angle_of_repose_mean_deg']:.1f} ± "
                f"{r['angle_of_repose_standard_error_deg']:.1f} | {r['mean_wall_time_s']:.1f} | "
                f"{np.mean(r['cpu_time_s']):.1f} | {r['error_S_zz_Pa']:.4g} | "
                f"{r['error_S_zz_Pa'] / d['spread_S_zz_Pa']:.3g} | "
                f"{r['error_S_xz_Pa']:.4g} | {r['mean_shift_S_zz_Pa']:.4g} | "
                f"{r['mean_shift_sampling_rms_if_independent_Pa']:.4g} |"
            )
        lines.append("")
        failures = {r["k"]: r["failed"] for r in d["rows"] if r["failed"]}
        for k, f in failures.items():
            lines.append(f"- t_c/{k}: " + "; ".join(f"seed {s} failed: {v['message']}" for s, v in f.items()))
        lines.append("")
    alt = "the base-stress error against the wall time of a heap build for each time step, h1, h2 and h3"
    lines += [f"![{alt}, with the seeds' range]({results['figure']})", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.heap_dt", description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, required=True, help="stem OUT of OUT.json, OUT.md, OUT.png")
    parser.add_argument("--base", type=int, default=30)
    parser.add_argument("--h2-base", type=int, default=None, help="h2's base (default: --base)")
    parser.add_argument("--seeds", type=int, default=4, help="h2 seeds 0 … N−1")
    parser.add_argument("--fractions", type=int, nargs="+", default=list(FRACTIONS), help="k in dt = t_c/k")
    parser.add_argument("--heaps", nargs="+", default=["h1", "h2"], choices=["h1", "h2", "h3"])
    parser.add_argument("--h3-seeds", type=int, default=4, help="h3 seeds 0 … N−1")
    parser.add_argument("--h3-fractions", type=int, nargs="+", help="k for h3 (default: --fractions)")
    parser.add_argument(
        "--clearance",
        type=float,
        default=None,
        help="h2/h3 source height above the top in spacings (HeapParams.clearance; default: dempoly's)",
    )
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--machine", default="xeon-2core")
    args = parser.parse_args(argv)
    from benchmarks.timing import machine

    start = time.perf_counter()
    h2_base = args.base if args.h2_base is None else args.h2_base
    # the key only when asked for, so that the default pour's cached runs keep their names
    pour = {} if args.clearance is None else {"clearance": args.clearance}
    jobs = []
    if "h1" in args.heaps:
        jobs += [{"kind": "h1", "base": args.base, "mu": 0.0, "seed": 0, "k": k} for k in args.fractions]
        jobs += [
            {"kind": "h1", "base": args.base, "mu": 0.0, "seed": 0, "k": k, "relax_energy": 0.0}
            for k in args.fractions
        ]
    if "h2" in args.heaps:
        jobs += [
            {"kind": "h2", "base": h2_base, "mu": 0.6, "seed": s, "k": k, **pour}
            for s in range(args.seeds)
            for k in args.fractions
        ]
    if "h3" in args.heaps:
        jobs += [
            {"kind": "h3", "base": h2_base, "mu": 0.6, "seed": s, "k": k, **pour}
            for s in range(args.h3_seeds)
            for k in args.h3_fractions or args.fractions
        ]
    cache = args.out.parent / f"{args.out.name}-runs"
    print(f"{len(jobs)} heap builds, {args.workers} at a time; cache {cache}", flush=True)
    records = run_jobs(jobs, cache, args.workers)
    h1_records = [r for r in records if r["kind"] == "h1" and "relax_energy" not in r]
    h1_equal = [r for r in records if r["kind"] == "h1" and "relax_energy" in r]
    h2_records = [r for r in records if r["kind"] == "h2"]
    results = {
        "machine": machine(args.machine),
        "t_c_s": collision_time(),
        "default_k": default_k(),
        "fractions_k": args.fractions,
        "threads": os.environ.get("DEMPOLY_THREADS"),
        "workers": args.workers,
        "nice": os.nice(0),  # the study's niceness (the docstring's command sets 5)
        "command": "python -m benchmarks.heap_dt " + " ".join(sys.argv[1:] if argv is None else argv),
        **analyse(h1_records, h2_records, h1_equal, [r for r in records if r["kind"] == "h3"]),
        "runs": records,
        "load_average_at_end": [round(x, 2) for x in os.getloadavg()],
        # runs taken from the cache cost this invocation nothing: the sums over the builds say what the
        # study cost, wherever it ran
        "this_invocation_wall_time_s": time.perf_counter() - start,
        "sum_of_build_wall_times_s": float(sum(r["wall_time_s"] for r in records)),
        "sum_of_build_cpu_times_s": float(sum(r["cpu_time_s"] for r in records)),
        "figure": f"{args.out.name}.png",
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    figure(results, args.out.with_suffix(".png"))
    args.out.with_suffix(".json").write_text(json.dumps(results, indent=1))
    args.out.with_suffix(".md").write_text(markdown(results))
    print(f"chosen dt = t_c/{results['chosen']['k']}: " + "; ".join(results["chosen"]["why"]), flush=True)
    print(f"wrote {args.out.with_suffix('.json')}, .md, .png", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
