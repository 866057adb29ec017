"""Validation cases ``heaps.*``: the paper's result (§3) — three heaps and the stresses at their base.

Setup (docs/design.md §7, `dempoly.heaps`): 12-gons of 1 mm, ρ = 5000 kg/m³, Y = 1e7 N/m, γ_n = 0.1,
k_t = 0.1, g = 9.81 m/s², Gear6 at dt = suggest_dt (`heap_dt`). h1 on the hexagonal lattice (fixed row of
``base``), μ ∈ {0, 0.3, 0.6}; h2 poured onto a rough floor, h3 onto a smooth one (μ = 0.6), several
seeds each. Quick mode: h1 at base 16, h2 and h3 at base 10 with 2 seeds (the symmetry of the seed
mean is then skipped: two seeds are no yardstick); full mode: base 100 and 4 seeds (hours with the
compiled engine). All heaps are built once, in a process pool of 2.

What theory says, and what the paper reports:
- statics: the floor carries the weight of a heap at rest (Σ vertical floor forces = Σ m g), and a
  heap symmetric about x = 0 has S_zz even and S_xz odd (docs/design.md §9, statics of a heap);
- the paper (§3.1, §3.2): h1 shows no central minimum of S_zz and "did not change noticeably with
  the friction coefficient"; h2 and h3 have smaller angles of repose than h1's 30°; h3 "was not
  triangular"; averaging over several particles (and, here, seeds) makes the stress symmetric.

Fluctuations are measured, not assumed: for h1 by a copy of the μ = 0 heap whose particles start up
to a nanometre off the lattice (``jitter=1e-6``: physically nothing, but the nanometre-deep contacts
of 1 mm particles resolve it), for h2 and h3 by the spread over seeds.
"""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from dempoly.figures import heap_plots  # noqa: E402
from dempoly.heaps import build, process_pool  # noqa: E402

SETTINGS = {
    "quick": {"h1_base": 16, "random_base": 10, "seeds": 2},
    "full": {"h1_base": 100, "random_base": 100, "seeds": 4},
}
WEIGHT_TOLERANCE = 0.005  # the 0.5 %
JITTER = 1e-6  # lattice positions moved by up to a nanometre, for the h1 ensemble
FRICTION_TOLERANCE = 0.10  # "changes little": by less than a tenth of the peak S_zz


def _jobs(settings: dict) -> dict[str, tuple[str, dict]]:
    # the poured heaps first: they take longest, and the pool of two then finishes sooner
    jobs = {}
    for kind in ("h3", "h2"):
        for seed in range(settings["seeds"]):
            jobs[f"{kind} seed {seed}"] = (kind, {"base": settings["random_base"], "mu": 0.6, "seed": seed})
    jobs["h1 mu=0"] = ("h1", {"base": settings["h1_base"], "mu": 0.0})
    jobs["h1 mu=0.3"] = ("h1", {"base": settings["h1_base"], "mu": 0.3})
    jobs["h1 mu=0.6"] = ("h1", {"base": settings["h1_base"], "mu": 0.6})
    jobs["h1 mu=0 jittered"] = ("h1", {"base": settings["h1_base"], "mu": 0.0, "jitter": JITTER, "seed": 1})
    return jobs


def _build(job: tuple[str, dict]):
    kind, parameters = job
    return build(kind, **parameters)


@pytest.fixture(scope="module")
def heaps(mode):
    """Every heap of the module, built once, two at a time."""
    jobs = _jobs(SETTINGS[mode])
    with process_pool(2) as pool:
        built = dict(zip(jobs, pool.map(_build, jobs.values()), strict=True))
    return built


def _random(heaps: dict, kind: str) -> list:
    return [h for name, h in heaps.items() if name.startswith(kind)]


def _cost(heap) -> dict:
    return {
        "particles": int(heap.particles.sum()),
        "steps": int(heap.sim.state.step),
        "simulated_time_s": round(heap.sim.time, 4),
        "wall_time_s": round(heap.wall_time_s, 1),
        "relaxed": bool(heap.relaxation["reached"]),
    }


def _mirror(values: np.ndarray, odd: bool) -> np.ndarray:
    """|f(x) − f(−x)| (even) or |f(x) + f(−x)| (odd) on bins symmetric about 0, NaN where a bin is empty."""
    return np.abs(values + values[::-1]) if odd else np.abs(values - values[::-1])


def test_heaps_floor_carries_the_weight(report, mode, heaps):
    with report.case(
        "heaps.weight",
        setup=f"every heap of this module ({len(heaps)}: h1 at three μ, h2 and h3 at several seeds), "
        "relaxed; vertical forces of the floor's contacts with the heap (fixed bodies, wall) summed",
        theory="Σ F_z(floor on heap) = Σ m g of the particles the floor carries, for a heap at rest",
    ) as case:
        errors = {name: h.base_vertical_force() / h.total_weight() - 1.0 for name, h in heaps.items()}
        worst = max(errors, key=lambda k: abs(errors[k]))
        case.record(
            measured={k: float(v) for k, v in errors.items()},
            expected=0.0,
            tolerance=WEIGHT_TOLERANCE,
            passed=all(abs(v) < WEIGHT_TOLERANCE for v in errors.values()),
            details={
                "why": "the issue's 0.5 %: the heaps are relaxed to a mean translational kinetic energy "
                "below 1e-9 m g d per particle, whose inertial forces are far below that",
                "worst": worst,
                "cost": {name: _cost(h) for name, h in heaps.items()},
                "relaxation_reached": {name: bool(h.relaxation["reached"]) for name, h in heaps.items()},
            },
        )
    assert case.passed, case.summary


def _h1_fluctuation(heaps: dict) -> tuple[float, float, float]:
    """Peak S_zz of the μ = 0 heap and the largest difference of S_zz and S_xz from its jittered copy."""
    a, b = heaps["h1 mu=0"].profile(), heaps["h1 mu=0 jittered"].profile()
    peak = float(np.nanmax(a.S_zz))
    return peak, float(np.nanmax(np.abs(a.S_zz - b.S_zz))), float(np.nanmax(np.abs(a.S_xz - b.S_xz)))


def test_h1_symmetry_and_no_central_minimum(report, mode, heaps):
    with report.case(
        "heaps.h1.symmetry",
        setup="h1 at μ = 0, 0.3, 0.6 on the exact lattice (base as in the module docstring); S in bins "
        "of 2 d over the lowest 2 d of the heap",
        theory="mirror symmetry: S_zz(x) = S_zz(−x), S_xz(x) = −S_xz(−x); the paper: no central minimum",
    ) as case:
        peak, d_zz, d_xz = _h1_fluctuation(heaps)
        # the lattice heap must be symmetric well within what a nanometre's disorder changes
        # (and cannot be better than rounding, ~1e-7 of the peak at base 16)
        tolerance = max(d_zz, d_xz, 1e-6 * peak) / peak
        asymmetry, dips = {}, {}
        for name in ("h1 mu=0", "h1 mu=0.3", "h1 mu=0.6"):
            p = heaps[name].profile()
            asymmetry[name] = max(
                float(np.nanmax(_mirror(p.S_zz, odd=False))), float(np.nanmax(_mirror(p.S_xz, odd=True)))
            ) / float(np.nanmax(p.S_zz))
            centre = p.x.size // 2
            dips[name] = float((np.nanmax(p.S_zz) - p.S_zz[centre]) / np.nanmax(p.S_zz))
        case.record(
            measured={"asymmetry / peak": asymmetry, "central dip / peak": dips},
            expected={"asymmetry": 0.0, "central dip": 0.0},
            tolerance=tolerance,
            passed=all(v <= tolerance for v in asymmetry.values())
            and all(v <= tolerance for v in dips.values()),
            details={
                "why": r"the h1 fluctuation: largest difference of $S_{zz}$ or $S_{xz}$ between the "
                r"$\mu = 0$ heap and its copy started up to 1 nm off the lattice, relative to the peak "
                r"$S_{zz}$ (at least $10^{-6}$: rounding)",
                "peak_S_zz_Pa": peak,
                "jittered_copy_differs_S_zz_Pa": d_zz,
                "jittered_copy_differs_S_xz_Pa": d_xz,
                "central dip": "max S_zz − S_zz(x = 0), relative to the peak; a central minimum would be > 0",
            },
        )
        fig = heap_plots.figure_stress(heaps["h1 mu=0"])
        case.figure(fig, "heaps_h1_stress")
    assert case.passed, case.summary


def test_h1_friction_changes_little(report, mode, heaps):
    with report.case(
        "heaps.h1.friction",
        setup="h1 at μ = 0, 0.3 and 0.6 on the exact lattice, otherwise identical",
        theory="the paper §3.1: the stress distribution 'did not change noticeably with the friction "
        "coefficient' — on the lattice the forces run along the contact normals",
    ) as case:
        base = heaps["h1 mu=0"].profile()
        peak = float(np.nanmax(base.S_zz))
        _, d_zz, d_xz = _h1_fluctuation(heaps)
        change = {}
        fig, axes = plt.subplots(1, 2, figsize=(11, 4), dpi=110)
        for name in ("h1 mu=0", "h1 mu=0.3", "h1 mu=0.6"):
            p = heaps[name].profile()
            mu = heaps[name].parameters["mu"]
            change[f"mu={mu}"] = {
                "S_zz": float(np.nanmax(np.abs(p.S_zz - base.S_zz)) / peak),
                "S_xz": float(np.nanmax(np.abs(p.S_xz - base.S_xz)) / peak),
                "phi_deg": float(np.nanmax(np.abs(p.phi_deg - base.phi_deg))),
            }
            axes[0].plot(p.x * 1e3, p.S_zz, "o-", ms=3, label=f"S_zz μ = {mu}")
            axes[0].plot(p.x * 1e3, p.S_xz, "s--", ms=3, label=f"S_xz μ = {mu}")
            axes[1].plot(p.x * 1e3, p.phi_deg, "o-", ms=3, label=f"μ = {mu}")
        axes[0].set_xlabel("x (mm)")
        axes[0].set_ylabel("stress (Pa, compression > 0)")
        axes[0].legend(fontsize=7)
        axes[1].set_xlabel("x (mm)")
        axes[1].set_ylabel("φ (degrees from the horizontal)")
        axes[1].legend(fontsize=7)
        fig.suptitle("h1: the stress at the base for three friction coefficients")
        largest = max(max(c["S_zz"], c["S_xz"]) for c in change.values())
        case.record(
            measured=change,
            expected={"S_zz": 0.0, "S_xz": 0.0},
            tolerance=FRICTION_TOLERANCE,
            passed=largest < FRICTION_TOLERANCE,
            details={
                "why": "'not noticeably' made a number: a change below a tenth of the peak S_zz in any bin, "
                "stated before measuring; the changes are given relative to the peak S_zz at μ = 0",
                "peak_S_zz_Pa": peak,
                "fluctuation, μ = 0 against its jittered copy (relative)": {
                    "S_zz": d_zz / peak,
                    "S_xz": d_xz / peak,
                },
            },
        )
        case.figure(fig, "heaps_h1_friction")
    assert case.passed, case.summary


def test_random_heaps_are_flatter_than_h1(report, mode, heaps):
    with report.case(
        "heaps.angle_of_repose",
        setup="angle of repose atan(2H/W): H the height of the highest centre above the lowest layer's, "
        "W the lowest layer's centre span (`Heap.shape`); h2 and h3 averaged over their seeds; the fits "
        "to each flank are recorded too (at the quick base they have 2 to 4 points)",
        theory="the paper §3: 'due to the particles which impact onto the top of the second and third "
        "model heap, the angles of repose are smaller than' h1's, which is 30° by construction",
    ) as case:
        h1_angle = heaps["h1 mu=0"].shape()["angle_height_base_deg"]
        angles = {
            kind: [h.shape()["angle_height_base_deg"] for h in _random(heaps, kind)] for kind in ("h2", "h3")
        }
        means = {kind: float(np.mean(a)) for kind, a in angles.items()}
        case.record(
            measured={"h1": h1_angle, **means},
            expected=f"h2, h3 < h1 = {h1_angle:.2f}°",
            tolerance=0.0,
            passed=abs(h1_angle - 30.0) < 0.05 and all(m < h1_angle for m in means.values()),
            details={
                "why": "an ordering, no tolerance: the seed mean of each random heap below h1's angle; h1 "
                "itself must measure 30° to 0.05° (a check of the measure: the heap's elastic compression "
                "under its weight, ΔH/H ~ 1e-4 at base 16 and 6e-4 at base 100, lowers atan(2H/W) by "
                "0.003° to 0.015°)",
                "per_seed_deg": angles,
                "flanks_deg": {
                    name: [h.shape()["angle_left_deg"], h.shape()["angle_right_deg"]]
                    for name, h in heaps.items()
                },
            },
        )
    assert case.passed, case.summary


def test_h3_is_not_triangular(report, mode, heaps):
    with report.case(
        "heaps.h3.shape",
        setup="the heap's outline: highest centre per x bin of one spacing; the best symmetric tent "
        "z = a − b|x − c| fitted to it by least squares",
        theory="the paper §3: 'in the case of h3, the shape was not triangular due to the reordering of "
        "particles when the heap compactifies under its own weight' — h1 and h2 are",
    ) as case:
        misfit = {
            kind: [h.shape()["triangle_rms_misfit"] for h in _random(heaps, kind)] for kind in ("h2", "h3")
        }
        fill = {kind: [h.shape()["fill_ratio"] for h in _random(heaps, kind)] for kind in ("h2", "h3")}
        h1_misfit = heaps["h1 mu=0"].shape()["triangle_rms_misfit"]
        means = {kind: float(np.mean(v)) for kind, v in misfit.items()}
        spread = {kind: float(np.std(v, ddof=1)) if len(v) > 1 else 0.0 for kind, v in misfit.items()}
        case.record(
            measured={"h1": h1_misfit, **means},
            expected="h3 > h2 and h3 > h1",
            tolerance={"seed spread (std)": spread},
            passed=means["h3"] > h1_misfit and means["h3"] > means["h2"],
            details={
                "why": "an ordering of the rms departure from the best tent (relative to the heap's height); "
                "the seed spread is recorded to show how clear it is",
                "per_seed_misfit": misfit,
                "fill_ratio (area under the outline / triangle of the same base and height)": fill,
                "h1_fill_ratio": heaps["h1 mu=0"].shape()["fill_ratio"],
            },
        )
        first = {"h1": heaps["h1 mu=0"], "h2": _random(heaps, "h2")[0], "h3": _random(heaps, "h3")[0]}
        case.figure(heap_plots.figure2(first), "heaps_fig2")
    assert case.passed, case.summary


def test_random_heaps_symmetric_after_averaging(report, mode, heaps):
    if SETTINGS[mode]["seeds"] < 4:
        pytest.skip(
            "symmetry in the mean needs more seeds than quick mode's 2 (a seed-to-seed scatter from two "
            "heaps of 10 to 30 particles is no yardstick); run with --full"
        )
    with report.case(
        "heaps.random.symmetry",
        setup="S_zz and S_xz of h2 and h3 averaged over their seeds, bins of 2 d over the lowest 2 d",
        theory="a heap poured onto the axis is symmetric in the mean: S_zz even, S_xz odd; the mirror "
        "difference of the seed mean is then only the seeds' scatter, of size sqrt(2/n)·σ per bin",
    ) as case:
        measured, ratios = {}, []
        for kind in ("h2", "h3"):
            profiles = [h.profile() for h in _random(heaps, kind)]
            avg = heap_plots.average_profiles(profiles)
            n = len(profiles)
            peak = float(np.nanmax(avg["S_zz"]["mean"]))
            entry = {}
            for key, odd in (("S_zz", False), ("S_xz", True)):
                mean, std = avg[key]["mean"], avg[key]["std"]
                # only bins that every seed fills, each mirror pair once
                full = (avg[key]["n"] == n) & (avg[key]["n"][::-1] == n)
                half = np.flatnonzero(full & (np.arange(mean.size) > mean.size // 2))
                difference = _mirror(mean, odd)[half]
                # pooled seed scatter over the bins (per-bin estimates from few seeds are too noisy)
                sigma = float(np.sqrt(np.mean(std[full] ** 2)))
                expected = math.sqrt(2.0 / n) * sigma
                rms = float(np.sqrt(np.nanmean(difference**2)))
                entry[key] = {
                    "mirror_difference_rms_over_peak": rms / peak,
                    "single_seed_rms_over_peak": [
                        float(np.sqrt(np.nanmean(_mirror(getattr(p, key), odd)[half] ** 2))) / peak
                        for p in profiles
                    ],
                    "ratio_to_scatter": rms / expected if expected > 0 else math.inf,
                }
                ratios.append(entry[key]["ratio_to_scatter"])
            measured[kind] = entry
        case.record(
            measured=measured,
            expected="mirror difference of the mean within the seeds' scatter",
            tolerance=2.0,
            passed=all(r <= 2.0 for r in ratios),
            details={
                "why": r"rms over the mirror pairs of $|S(x) \mp S(-x)|$ of the seed mean, divided by its "
                r"expected size $\sqrt{2/n}\,\sigma$ ($\sigma$: seed-to-seed standard deviation pooled over "
                "the bins), "
                "must stay below 2: symmetric to within twice the scatter; the degree reached is the rms "
                "over the peak",
                "seeds": SETTINGS[mode]["seeds"],
            },
        )
        profiles = {
            "h1": [heaps["h1 mu=0"].profile()],
            "h2": [h.profile() for h in _random(heaps, "h2")],
            "h3": [h.profile() for h in _random(heaps, "h3")],
        }
        case.figure(heap_plots.figure3(profiles), "heaps_fig3")
    assert case.passed, case.summary
