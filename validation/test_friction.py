"""Friction (paper §2.2): sticking and sliding on an incline, tipping of n-gons, the tangential spring.

The incline is gravity tilted by θ over a horizontal floor wall (`scenes_friction`): exactly the
physics of a tilted floor, with the contact normal exactly vertical. Bodies are regular polygons
of 1 mm² (a 1 mm square), ρ = 5000 kg/m³, 1 m thick (m = 5 mg); contact parameters are the
paper's (Y = 1e7 N/m, γ_n = 0.1, k_t = 0.1) unless a case says otherwise. Times are also given
in units of T0 = sqrt(s/g) = 10.1 ms, the time scale of motion under gravity.
"""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pytest
from scipy.linalg import eigh
from scipy.optimize import least_squares

from .scenes_friction import (
    AREA,
    RHO,
    G,
    face_equilibrium,
    face_fold,
    incline_scene,
    incline_simulation,
    inradius,
    rest_depth,
    run_traced,
    size,
    slide_acceleration,
    time_unit,
    tip_time,
)

PAPER_Y = 1e7
WEIGHT = RHO * AREA * 1.0 * G  # N, every body (1 m thick)
S = size()
T0 = time_unit()


# -- sticking ----------------------------------------------------------------------------------------


def test_stick(report, mode):
    mu = 0.5
    margin = math.radians(3.0)
    theta = math.atan(mu) - margin
    duration = (0.75 if mode == "quick" else 4.0) * T0
    bound = 1e-3 * S
    with report.case(
        "friction.stick",
        setup=(
            f"1 mm square, μ = {mu}, θ = atan μ − 3° = {math.degrees(theta):.2f}°, paper Y; released at rest "
            "at its static normal overlap with the tangential spring unloaded (ξ = 0: gravity switched on, "
            f"tilted, at t = 0); reference engine, dt = suggest_dt; {duration / T0:.3g} T0"
        ),
        theory=(
            "A block sticks iff tan θ <= μ (docs/design.md §9). In the model the undamped spring overshoots "
            "to ξ = 2 m g sin θ = 0.80 W > μ m g cos θ = 0.46 W, so the contact slips once, by the "
            "spring's own elastic travel (~W/(k_t Y) = 5e-8 m), and then holds: the displacement stays far "
            "below the body size"
        ),
    ) as case:
        sim = incline_simulation(incline_scene(4, mu, theta, PAPER_Y))
        tr = run_traced(sim, duration, every=10).arrays()
        dx = tr["x"] - tr["x"][0]
        late = tr["t"] >= 0.5 * duration
        creep = float(np.ptp(dx[late]))  # a body that slides would keep moving in the second half
        sliding = 0.5 * slide_acceleration(mu, math.atan(mu) + margin) * duration**2
        case.record(
            measured=float(np.max(np.abs(dx))),
            expected=0.0,
            tolerance=bound,
            passed=bool(np.max(np.abs(dx)) < bound and creep < bound),
            details={
                "why": (
                    "bound $10^{-3} s$ = 1 µm: 20× the spring's elastic travel $W/(k_t Y)$, and "
                    f"1/{sliding / bound:.0f} of what the same body would slide in the same time 3° above "
                    "$\\arctan \\mu$"
                ),
                "max_displacement_m": float(np.max(np.abs(dx))),
                "range_in_second_half_m": creep,
                "would_slide_3deg_above_m": sliding,
                "duration_s": duration,
                "steps": sim.state.step,
                "dt_s": sim.dt,
            },
        )
        fig, ax = plt.subplots(figsize=(6, 3.5))
        ax.plot(tr["t"] * 1e3, dx * 1e9, label="x(t) − x(0)")
        ax.axhline(bound * 1e9, color="r", ls="--", label="bound 1e-3 s")
        ax.set(xlabel="t (ms)", ylabel="displacement downhill (nm)", title=case.name)
        ax.legend()
        case.figure(fig, "friction_stick")
    assert case.passed, case.summary


# -- sliding -----------------------------------------------------------------------------------------


SLIDES_QUICK = [(0.3, math.atan(0.3) + math.radians(3.0)), (0.6, math.radians(45.0))]
SLIDES_FULL = SLIDES_QUICK + [(0.3, math.radians(45.0)), (0.6, math.atan(0.6) + math.radians(3.0))]


def test_slide(report, mode):
    runs = SLIDES_QUICK if mode == "quick" else SLIDES_FULL
    duration = (0.5 if mode == "quick" else 2.0) * T0
    tolerance = 0.01
    with report.case(
        "friction.slide",
        setup=(
            "1 mm square released at rest on the incline, paper Y, rotation free; (μ, θ) = "
            + ", ".join(f"({mu}, {math.degrees(t):.1f}°)" for mu, t in runs)
            + f"; {duration / T0:.1f} T0 each; the downhill velocity is fitted by a line for t > "
            f"{duration / T0 / 4:.2f} T0"
        ),
        theory="a = g (sin θ − μ cos θ) (docs/design.md §9, incline); the first value is 3° above atan μ",
    ) as case:
        rows, fig_data = [], []
        for mu, theta in runs:
            sim = incline_simulation(incline_scene(4, mu, theta, PAPER_Y))
            tr = run_traced(sim, duration, every=5).arrays()
            late = tr["t"] > 0.25 * duration
            slope, intercept = np.polyfit(tr["t"][late], tr["vx"][late], 1)
            theory = slide_acceleration(mu, theta)
            rows.append(
                {
                    "mu": mu,
                    "theta_deg": math.degrees(theta),
                    "a_measured": float(slope),
                    "a_theory": theory,
                    "relative_error": float(slope / theory - 1),
                    "max_turn_rad": float(np.max(np.abs(tr["angle"]))),
                }
            )
            fig_data.append((mu, theta, tr, slope, intercept, theory))
        worst = max(abs(r["relative_error"]) for r in rows)
        case.record(
            measured=[r["a_measured"] for r in rows],
            expected=[r["a_theory"] for r in rows],
            tolerance=tolerance,
            passed=bool(worst < tolerance),
            details={
                "why": "1 % is the issue's requirement; the fit error of a straight line is far smaller",
                "runs": rows,
                "worst_relative_error": worst,
            },
        )
        fig, ax = plt.subplots(figsize=(6, 3.5))
        for mu, theta, tr, slope, intercept, theory in fig_data:
            (line,) = ax.plot(tr["t"] * 1e3, tr["vx"] * 1e3, label=f"μ={mu}, θ={math.degrees(theta):.1f}°")
            late = tr["t"] > 0.25 * tr["t"][-1]
            ax.plot(tr["t"][late] * 1e3, (slope * tr["t"][late] + intercept) * 1e3, "--", color="k", lw=0.8)
            ax.plot(tr["t"] * 1e3, (theory * tr["t"] + intercept) * 1e3, ":", color=line.get_color())
        ax.set(
            xlabel="t (ms)",
            ylabel="downhill velocity (mm/s)",
            title=f"{case.name} (dashed: fit; dotted: slope g(sinθ − μcosθ))",
        )
        ax.legend()
        case.figure(fig, "friction_slide")
    assert case.passed, case.summary


# -- tipping -----------------------------------------------------------------------------------------


@pytest.mark.parametrize("n", [4, 6, 12])
def test_tip(report, mode, n):
    # Quick mode runs 10× softer than the paper: the model's tipping angle then lies 3-4° below π/n
    # (see face_fold), so "below" keeps 2° from that angle; full mode runs the paper's Y.
    Y = 1e6 if mode == "quick" else PAPER_Y
    mu = 2.0
    edge = math.pi / n
    fold = face_fold(n, Y)
    below = min(edge - math.radians(3.0), fold - math.radians(2.0))
    above = edge + math.radians(3.0)
    limit = 6.0 * T0
    with report.case(
        f"friction.tip.n{n}",
        setup=(
            f"regular {n}-gon of 1 mm² on a face, μ = {mu} (> tan θ: no sliding), Y = {Y:g} N/m; released at "
            "rest with the floor spring carrying the static friction force m g sin θ (a rigid body's static "
            "friction; an unloaded spring would overshoot to twice that, see friction.stick). Above: θ = "
            f"{math.degrees(above):.2f}° (π/n + 3°), run until the body has turned by π/n or "
            f"{limit / T0:.0f} T0. Below: θ = {math.degrees(below):.2f}° ({math.degrees(edge - below):.2f}° "
            "below π/n, 2° below the model's tipping angle θ_c at most), held as long as the "
            "above run took to turn by π/n, and at least 1.5 T0"
        ),
        theory=(
            f"a rigid n-gon held by friction tips iff θ > π/n = {math.degrees(edge):.1f}° "
            "(docs/design.md §9). The overlap model's vertex is soft: its static equilibrium on the face "
            f"(model law written out with shapely, `face_fold`) ends at θ_c = {math.degrees(fold):.2f}° "
            "for this Y, below π/n by an angle ∝ Y^(-1/3). Expected: above turns past π/n, below stays on "
            "its face, rocking about its equilibrium lean (face_equilibrium)"
        ),
    ) as case:
        runs = {}
        for name, theta in (("above", above), ("below", below)):
            if name == "below":
                turned = runs["above"]["t_turned_pi_over_n_s"]
                until = max(1.5 * T0, turned if turned is not None else limit)
            else:
                until = limit
            sim = incline_simulation(incline_scene(n, mu, theta, Y), preload=WEIGHT * math.sin(theta))
            tr = run_traced(sim, until, every=10, stop_angle=edge).arrays()
            turn = np.abs(tr["angle"] - tr["angle"][0])
            tipped = np.flatnonzero(turn > edge)
            runs[name] = {
                "theta_deg": math.degrees(theta),
                "max_turn_rad": float(turn.max()),
                "final_turn_rad": float(turn[-1]),
                "t_turned_pi_over_n_s": float(tr["t"][tipped[0]]) if tipped.size else None,
                "simulated_s": float(tr["t"][-1]),
                "steps": sim.state.step,
                "trace": tr,
            }
        lean = face_equilibrium(n, below, Y)[1]
        bound = 0.5 * (edge - below)
        stays = runs["below"]["max_turn_rad"] < bound
        tips = runs["above"]["t_turned_pi_over_n_s"] is not None
        rigid_time = tip_time(n, above, turn=edge)
        case.record(
            measured={"below_max_turn_rad": runs["below"]["max_turn_rad"], "above_tipped": tips},
            expected={"below_equilibrium_lean_rad": abs(lean), "above_tipped": True},
            tolerance={"below_max_turn_rad": bound},
            passed=bool(stays and tips),
            details={
                "why": (
                    "a rigid body reaches its balance point after turning $\\pi/n - \\theta$ about its "
                    "vertex; the bound on the below run's turn is half of that. Released without its lean, "
                    "a body that stays rocks about the equilibrium lean (the expected value), slowly near "
                    "$\\theta_c$; one that tips turns past $\\pi/n$, and the below run lasts as long as the "
                    "above one needed to"
                ),
                "runs": {k: {kk: vv for kk, vv in v.items() if kk != "trace"} for k, v in runs.items()},
                "pi_over_n_deg": math.degrees(edge),
                "model_tipping_angle_deg": math.degrees(fold),
                "Y": Y,
                "rigid_pivot_time_to_turn_pi_over_n_s": rigid_time,
                "note": (
                    "the model turns faster than the rigid pivot ODE because its tipping angle θ_c lies "
                    "below π/n: the effective margin is θ − θ_c, not θ − π/n"
                ),
            },
        )
        fig, ax = plt.subplots(figsize=(6, 3.5))
        for name, run in runs.items():
            tr = run["trace"]
            ax.plot(
                tr["t"] / T0,
                np.degrees(np.abs(tr["angle"] - tr["angle"][0])),
                label=f"{name}: θ = {run['theta_deg']:.2f}°",
            )
        ax.axhline(math.degrees(edge), color="k", ls=":", label="π/n")
        ax.set(xlabel="t / T0", ylabel="|turn| (deg)", yscale="log", title=case.name)
        ax.legend()
        case.figure(fig, f"friction_tip_n{n}")
    assert case.passed, case.summary


@pytest.mark.parametrize("n", [4, 6, 12])
def test_tip_model_angle(report, mode, n):
    if mode != "full":
        pytest.skip("full mode: 1° either side of the model's own tipping angle at the paper's Y")
    Y = PAPER_Y
    mu = 2.0
    edge = math.pi / n
    fold = face_fold(n, Y)
    limit = 15.0 * T0
    with report.case(
        f"friction.tip_model_angle.n{n}",
        setup=(
            f"as friction.tip.n{n} at the paper's Y, but 1° either side of the model's static tipping angle "
            f"θ_c = {math.degrees(fold):.2f}° (π/n = {math.degrees(edge):.1f}°): above run until turned by "
            f"π/n or {limit / T0:.0f} T0, below held 1.5 times as long as above needed (at least 2 T0)"
        ),
        theory=(
            "the equilibrium on the face (the model's law written out with shapely) exists up to θ_c and "
            "not beyond; θ_c + 1° is still below π/n, where a rigid body would stay: the soft vertex makes "
            "it tip"
        ),
    ) as case:
        result = {}
        for name, theta in (("above", fold + math.radians(1.0)), ("below", fold - math.radians(1.0))):
            until = limit if name == "above" else max(2.0 * T0, 1.5 * result["above"]["simulated_s"])
            sim = incline_simulation(incline_scene(n, mu, theta, Y), preload=WEIGHT * math.sin(theta))
            tr = run_traced(sim, until, every=20, stop_angle=edge).arrays()
            turn = np.abs(tr["angle"] - tr["angle"][0])
            result[name] = {
                "theta_deg": math.degrees(theta),
                "max_turn_rad": float(turn.max()),
                "final_turn_rad": float(turn[-1]),
                "simulated_s": float(tr["t"][-1]),
            }
        bound = 0.5 * (edge - fold + math.radians(1.0))
        stays = result["below"]["max_turn_rad"] < bound
        tips = result["above"]["max_turn_rad"] > edge
        case.record(
            measured={k: v["max_turn_rad"] for k, v in result.items()},
            expected={"below": "stays on its face", "above": "> π/n"},
            tolerance={"below": bound},
            passed=bool(stays and tips),
            details={"why": "as friction.tip", "runs": result, "model_tipping_angle_deg": math.degrees(fold)},
        )
    assert case.passed, case.summary


def test_tipping_angle_stiffness(report, mode):
    # beyond 1e8 the overlap (δ < 1e-9 m on 1 mm) nears the precision of shapely's clipping
    Ys = [1e5, 1e6, 1e7] if mode == "quick" else [1e5, 1e6, 1e7, 1e8]
    with report.case(
        "friction.tipping_angle_stiffness",
        setup="static tipping angle θ_c(Y) of 1 mm² n-gons (n = 4, 6, 12) from `face_fold`; no dynamics",
        theory=(
            "near the fold the overlap is a small triangle at the downhill vertex: its area A = W l / Y "
            "must carry the weight, its centroid sits a third of its length inside the face, and the lean "
            "it needs grows as the triangle shrinks; balancing the two gives a shortfall π/n − θ_c ∝ (h "
            "A)^(1/3)/h ∝ Y^(-1/3): a factor 10^(1/3) = 2.15 per decade of Y"
        ),
    ) as case:
        table = {n: [math.degrees(math.pi / n - face_fold(n, Y)) for Y in Ys] for n in (4, 6, 12)}
        ratios = {n: [a / b for a, b in zip(v[:-1], v[1:], strict=True)] for n, v in table.items()}
        flat = [r for v in ratios.values() for r in v]
        expected = 10 ** (1 / 3)
        tolerance = 0.1
        case.record(
            measured=flat,
            expected=expected,
            tolerance=tolerance,
            passed=bool(all(abs(r / expected - 1) < tolerance for r in flat)),
            details={
                "why": (
                    "the scaling is asymptotic (the triangle's length and the lean change l and the lever "
                    "arm at the next order) and $\\theta_c$ is resolved to 0.02°: 10 % on the ratio per "
                    "decade"
                ),
                "Y": Ys,
                "shortfall_deg": table,
                "ratio_per_decade": ratios,
            },
        )
        fig, ax = plt.subplots(figsize=(5, 3.5))
        for n, v in table.items():
            ax.loglog(Ys, v, "o-", label=f"n = {n}")
        ax.loglog(Ys, table[4][0] * (np.array(Ys) / Ys[0]) ** (-1 / 3), "k:", label="∝ Y^(-1/3)")
        ax.set(xlabel="Y (N/m)", ylabel="π/n − θ_c (deg)", title=case.name)
        ax.legend()
        case.figure(fig, "friction_tipping_angle_stiffness")
    assert case.passed, case.summary


# -- the tangential spring ---------------------------------------------------------------------------


def _square_at_rest(mu: float, velocity: float, rotation: bool, dt_factor: float = 1.0):
    """A 1 mm square at its static overlap on a horizontal floor, given a small sideways velocity."""
    from dempoly import Simulation, suggest_dt

    scene = incline_scene(4, mu, 0.0, PAPER_Y, rotation=rotation, velocity=(velocity, 0.0))
    return Simulation(scene, suggest_dt(scene) * dt_factor, engine="reference")


def _fit_damped(t, series, freqs):
    """Least-squares fit of Σ_k e^(−λ_k t)(a_k sin ω_k t + b_k cos ω_k t) + c, all series sharing ω_k, λ_k."""
    scaled = [s / np.std(s) for s in series]
    m = len(freqs)

    def model(p):
        out = []
        for k in range(len(scaled)):
            coef = p[2 * m + k * (2 * m + 1) : 2 * m + (k + 1) * (2 * m + 1)]
            y = np.full_like(t, coef[-1])
            for q in range(m):
                w, lam = p[2 * q], p[2 * q + 1]
                y = y + np.exp(-lam * t) * (coef[2 * q] * np.sin(w * t) + coef[2 * q + 1] * np.cos(w * t))
            out.append(y)
        return out

    def residual(p):
        return np.concatenate([y - s for y, s in zip(model(p), scaled, strict=True)])

    p0 = [v for w in freqs for v in (w, 0.0)] + [0.5] * (len(scaled) * (2 * m + 1))
    sol = least_squares(residual, p0, x_scale="jac")
    rms = float(np.sqrt(np.mean(sol.fun**2)))
    return [sol.x[2 * q] for q in range(m)], [sol.x[2 * q + 1] for q in range(m)], rms


def _spectral_peaks(t, x, count):
    """The ``count`` strongest, well separated peaks (rad/s) of a Hann-windowed, zero-padded spectrum."""
    n = 16 * len(x)
    spec = np.abs(np.fft.rfft((x - x.mean()) * np.hanning(len(x)), n))
    freq = np.fft.rfftfreq(n, t[1] - t[0]) * 2 * np.pi
    peaks = []
    for _ in range(count):
        k = int(np.argmax(spec))
        peaks.append(freq[k])
        spec[np.abs(freq - freq[k]) < 0.5 * freq[k]] = 0.0  # drop the main lobe and its side lobes
    return peaks


def test_tangential_spring(report, mode):
    mu = 0.5
    m = RHO * AREA
    k = 0.1 * PAPER_Y  # k_t Y, N/m
    cycles = 6 if mode == "quick" else 40
    w_locked = math.sqrt(k / m)
    # free rotation: coordinates (x, φ); the spring acts at the force point r = (x̄, −h'), h' = s/2 − δ/2
    delta = rest_depth(4, WEIGHT, PAPER_Y)
    h = inradius(4) - delta / 2
    # rocking: a tilt φ makes the overlap a trapezoid whose centroid moves by −φ s²/(12 δ), so the
    # normal force W gives the torque −W s² φ / (12 δ)
    k_phi = WEIGHT * S**2 / (12 * delta)
    inertia = m * S**2 / 6
    stiffness = np.array([[k, k * h], [k * h, k * h * h + k_phi]])
    w_free = np.sqrt(eigh(stiffness, np.diag([m, inertia]), eigvals_only=True))
    # amplitudes: |ξ| = k|x + hφ| stays below μW/3 and the tilt lifts no edge (|φ| s/2 < δ)
    v_locked, v_free = 1e-4, 3e-5
    tolerance = 1e-3
    with report.case(
        "friction.tangential_stiffness",
        setup=(
            f"1 mm square at rest at its static overlap on a horizontal floor, μ = {mu}, paper Y, k_t = 0.1; "
            f"kicked sideways (v0 = {v_locked:g} m/s with rotation locked, {v_free:g} m/s free) so that the "
            f"spring stays below the Coulomb cap; {cycles} periods of the slowest mode, reference engine, dt "
            "= suggest_dt and dt/2 (locked); ω fitted by damped sinusoids (free: x and φ jointly, two "
            "modes, start from spectral peaks)"
        ),
        theory=(
            "the spring ξ = k_t Y × (tangential displacement of the force point) is the only tangential "
            f"force. Locked: ω = sqrt(k_t Y / m) = {w_locked:.1f} rad/s. Free: the force point is h' = s/2 − "
            "δ/2 below the centre, and tilting moves the normal force W by −φ s²/(12δ) (trapezoidal "
            "overlap), so M (x, φ)'' = −K (x, φ) with M = diag(m, m s²/6), K = [[k, k h'], [k h', k h'² + W "
            f"s²/(12δ)]]; eigenfrequencies {w_free[0]:.1f} and {w_free[1]:.1f} rad/s"
        ),
    ) as case:
        traces = {}
        for name, v0, rotation, factor in (
            ("locked", v_locked, False, 1.0),
            ("locked_dt/2", v_locked, False, 0.5),
            ("free", v_free, True, 1.0),
        ):
            sim = _square_at_rest(mu, v0, rotation, factor)
            slowest = w_locked if not rotation else w_free[0]
            traces[name] = run_traced(sim, cycles * 2 * math.pi / slowest, every=2).arrays()
            traces[name]["dt"] = sim.dt
        fits = {}
        for name in ("locked", "locked_dt/2"):
            tr = traces[name]
            guess = _spectral_peaks(tr["t"], tr["x"], 1)
            w, lam, rms = _fit_damped(tr["t"], [tr["x"]], guess)
            fits[name] = {"omega": w[0], "decay_per_s": lam[0], "fit_rms": rms, "dt": tr["dt"]}
        tr = traces["free"]
        guess = _spectral_peaks(tr["t"], tr["angle"], 2)
        w, lam, rms = _fit_damped(tr["t"], [tr["x"], tr["angle"]], sorted(guess))
        fits["free"] = {"omega": sorted(w), "decay_per_s": [lam[i] for i in np.argsort(w)], "fit_rms": rms}
        measured = [fits["locked"]["omega"], *fits["free"]["omega"]]
        expected = [w_locked, *w_free]
        errors = [a / b - 1 for a, b in zip(measured, expected, strict=True)]
        case.record(
            measured=measured,
            expected=expected,
            tolerance=tolerance,
            passed=bool(max(abs(e) for e in errors) < tolerance and fits["free"]["fit_rms"] < 0.01),
            details={
                "why": (
                    "the frequency error is the time step's: locked it is "
                    f"{fits['locked']['omega'] / w_locked - 1:.2e} at suggest_dt and "
                    f"{fits['locked_dt/2']['omega'] / w_locked - 1:.2e} at $\\Delta t/2$, second order in "
                    f"$\\omega \\Delta t$; the fast free mode has "
                    f"$\\omega \\Delta t = {w_free[1] * traces['free']['dt']:.3f}$, twice the locked "
                    "one, so about 4× its error: 1e-3 leaves a factor ~4 above that. A fit residual above 1 "
                    "% of the signal would mean a missing mode"
                ),
                "relative_errors": errors,
                "fits": fits,
                "k_t_Y_N_per_m": k,
                "rocking_stiffness_N_m": k_phi,
                "static_overlap_m": delta,
            },
        )
        fig, axes = plt.subplots(2, 1, figsize=(6, 5))
        for ax, name, v0, w in zip(
            axes, ("locked", "free"), (v_locked, v_free), (w_locked, w_free[0]), strict=True
        ):
            tr = traces[name]
            ax.plot(tr["t"] * 1e3, (tr["x"] - tr["x"][0]) * 1e9, label=f"{name}: x(t)")
            ax.axhline(v0 / w * 1e9, color="k", ls=":", lw=0.8, label="v0/ω (no decay)")
            ax.axhline(-v0 / w * 1e9, color="k", ls=":", lw=0.8)
            ax.set(xlabel="t (ms)", ylabel="x − x0 (nm)")
            ax.legend(loc="upper right", fontsize=7)
        axes[0].set_title(case.name)
        fig.tight_layout()
        case.figure(fig, "friction_tangential_stiffness")
    stiffness_case = case

    # the spring integrates the end-of-step (predicted) velocity by the rectangle rule, so it holds
    # k(x + v dt/2) instead of k x: a dashpot c = k_t Y dt/2 at the force point, ζ = ω dt/4
    dashpot = 0.5 * k * np.array([[1.0, h], [h, h * h]])
    modes = eigh(stiffness, np.diag([m, inertia]))[1]
    with report.case(
        "friction.tangential_damping",
        setup="the runs of friction.tangential_stiffness: decay rates λ of the fitted damped sinusoids",
        theory=(
            "the model has no tangential damping and the spring stays below its cap, so the continuous "
            "oscillation does not decay. The spring is advanced once per step with the predicted "
            "end-of-step velocity (docs/design.md §5): the rectangle rule makes ξ = k_t Y (u + v dt/2), a "
            "numerical dashpot c = k_t Y dt/2 at the force point. Locked: λ = c/(2m) = k_t Y dt/(4m) (ζ = ω "
            "dt/4); free: λ_i = φ_iᵀ C φ_i / (2 φ_iᵀ M φ_i) with C = c [[1, h'], [h', h'²]] and the modes "
            "φ_i of K, M"
        ),
    ) as case:
        dts = {"locked": traces["locked"]["dt"], "locked_dt/2": traces["locked_dt/2"]["dt"]}
        expected = [k * dts["locked"] / (4 * m), k * dts["locked_dt/2"] / (4 * m)]
        dt_free = traces["free"]["dt"]
        expected += [
            float(
                modes[:, q]
                @ (dashpot * dt_free)
                @ modes[:, q]
                / (2 * modes[:, q] @ np.diag([m, inertia]) @ modes[:, q])
            )
            for q in range(2)
        ]
        measured = [
            fits["locked"]["decay_per_s"],
            fits["locked_dt/2"]["decay_per_s"],
            *fits["free"]["decay_per_s"],
        ]
        omega_dt = [w_locked * dts["locked"], w_locked * dts["locked_dt/2"], *(w_free * dt_free)]
        errors = [a / b - 1 for a, b in zip(measured, expected, strict=True)]
        case.record(
            measured=measured,
            expected=expected,
            tolerance=omega_dt,
            passed=bool(all(abs(e) < tol for e, tol in zip(errors, omega_dt, strict=True))),
            details={
                "why": (
                    "the dashpot picture is the first-order term of the spring's discretisation; the next "
                    "term is smaller by $\\omega \\Delta t$, which is the tolerance on each relative error "
                    "(order: locked, locked at $\\Delta t/2$, free slow mode, free fast mode)"
                ),
                "relative_errors": errors,
                "damping_ratio_zeta_locked": fits["locked"]["decay_per_s"] / w_locked,
                "e_folding_periods_locked_at_suggest_dt": w_locked
                / fits["locked"]["decay_per_s"]
                / (2 * math.pi),
            },
        )
    assert stiffness_case.passed, stiffness_case.summary
    assert case.passed, case.summary
