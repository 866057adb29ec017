"""The benchmarks page's results, written from the committed JSON of ``benchmarks/results/`` when the
documentation is built: one short table per study (medians with their spread), a figure of the pour
study with its seed spread, and links to each study's full record and raw files."""

from __future__ import annotations

import json
import statistics
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "benchmarks" / "results"


def _load(name: str) -> dict:
    return json.loads((RESULTS / name).read_text())


def _record(stem: str, title: str) -> str:
    raw = [f"{{download}}`{stem}.json <../benchmarks/results/{stem}.json>`"]
    return f"[{title}](_generated/benchmarks/{stem}.md) (raw: {', '.join(raw)})"


# The current machine's records: h1 on the idle machine, the overlap and the figures from the quick run.
H1_RECORD, QUICK_RECORD = "epyc-2core-idle-h1-session8", "epyc-2core-quick-session8"


def _load_range(d: dict) -> str:
    """The load average at a record's start and end (1-minute values)."""
    machine = d["machine"]
    return f"{machine['load_average_at_start'][0]:.1f} → {d['load_average_at_end'][0]:.1f}"


def engines() -> list[str]:
    h1, quick = _load(f"{H1_RECORD}.json"), _load(f"{QUICK_RECORD}.json")
    bodies = h1["h1"]["bodies"]
    lines = [
        f"| paper-scale h1, {bodies} bodies (load {_load_range(h1)}) | ms per step (median) | "
        "µs per body-step | spread | pymunk's time / this |",
        "|---|---:|---:|---:|---:|",
    ]
    for name, m in h1["h1"]["methods"].items():
        ratio = m.get("pymunk_over_this", {})
        cell = f"{ratio['median']:.3g} ({ratio['min']:.3g}–{ratio['max']:.3g})" if ratio else "—"
        per_body = 1e3 * m["ms_per_step"] / bodies
        spread = f"±{100 * m['timing']['spread']:.0f} %"
        lines.append(f"| {name} | {m['ms_per_step']:.4g} | {per_body:.3g} | {spread} | {cell} |")
    lines += ["", f"| overlap of one 12-gon pair (load {_load_range(quick)}) | ns (median) | spread |",
              "|---|---:|---:|"]  # fmt: skip
    for name, m in quick["overlap"]["methods"].items():
        lines.append(f"| {name} | {m['ns_per_pair']:.0f} | ±{100 * m['timing']['spread']:.0f} % |")
    return lines


def heap_cost() -> list[str]:
    """A heap's pour and relaxation against plain runs of the same bodies, per kernel time (the ratios
    `benchmarks/heap_cost.py` stored for each build), and the pour's returns to Python."""
    d = _load("heap-pour-cost-issue18c.json")
    lines = ["| tree | pour / plain | relaxation / plain | compiled runs per 1000 pour steps |",
             "|---|---|---|---|"]  # fmt: skip

    def cell(values: list[float]) -> str:
        return f"{statistics.median(values):.3f} ({min(values):.3f}–{max(values):.3f})"

    for name, runs in d["trees"].items():
        ratio = {phase: [r["ratios"][phase]["per_kernel"] for r in runs] for phase in ("pour", "relax")}
        pour = [seg for seg in runs[0]["segments"] if seg["phase"] == "pour"]
        returns = (
            1000 * sum(seg["compiled_runs"] for seg in pour) / sum(seg["end"] - seg["start"] for seg in pour)
        )
        lines.append(f"| {name} | {cell(ratio['pour'])} | {cell(ratio['relax'])} | {returns:.1f} |")
    return lines


def time_step() -> list[str]:
    d = _load("heap-dt-xeon-2core.json")
    chosen = d["chosen"]
    return [
        f"**Chosen: dt = t_c/{chosen['k']}.** The reasons, from the study:",
        "",
        *[f"- {why}" for why in chosen["why"][:2]],
        "",
        "At t_c/10 h1 and every seed of h2 and h3 blew up. For the poured heaps, the shift of the seed mean "
        "from t_c/20 to the finest step is within what the sampling of the seeds alone gives.",
    ]


def skin() -> list[str]:
    d = _load("heap-skin-xeon-2core.json")
    lines = [
        "| heap | base | skin (mm) | list rebuilds | median CPU (s) | CPU ratio |",
        "|---|---:|---|---|---|---:|",
    ]
    for r in d["rows"]:
        a, b = r["default"], r["heap"]
        lines.append(
            f"| {r['kind']} | {r['base']} | {1e3 * a['skin_m']:.2g} → {1e3 * b['skin_m']:.2g} | "
            f"{a['rebuilds']} → {b['rebuilds']} | "
            f"{a['median_cpu_time_s']:.1f} → {b['median_cpu_time_s']:.1f} | "
            f"{b['median_cpu_time_s'] / a['median_cpu_time_s']:.2f} |"
        )
    return lines


def pour_rows() -> list[dict]:
    rows = []
    for name in ("heap-pour-base30-xeon-2core.json", "heap-pour-base50-xeon-2core.json"):
        d = _load(name)
        for r in d["table"]:
            rows.append({"base": d["base"], **r})
    return rows


def pour() -> list[str]:
    lines = [
        "| base | impact speed (m/s) | slope atan(2H/W), mean ± std over seeds | seeds (failed) |",
        "|---:|---:|---|---|",
    ]
    for r in pour_rows():
        a = r["angle_of_repose_deg"]
        lines.append(
            f"| {r['base']} | {r['impact_speed_m_s']:.2f} | {a['mean']:.1f} ± {a['std']:.1f}° | "
            f"{r['seeds']} ({r['failed']}) |"
        )
    return lines


def pour_figure(path: Path) -> None:
    """The slope against the impact speed, with the seeds' standard deviation as error bars."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.6), dpi=110)
    for base, marker in ((30, "s"), (50, "o")):
        rows = [r for r in pour_rows() if r["base"] == base]
        ax.errorbar(
            [r["impact_speed_m_s"] for r in rows],
            [r["angle_of_repose_deg"]["mean"] for r in rows],
            yerr=[r["angle_of_repose_deg"]["std"] for r in rows],
            fmt=marker + "-",
            capsize=4,
            label=f"h2, base {base} (mean ± std over the seeds)",
        )
    ax.axhline(30, color="grey", ls="--", label="h1: 30° by construction")
    ax.set(xlabel="impact speed (m/s)", ylabel="slope (°)", title="poured heaps: slope against impact speed")
    ax.legend(fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def markdown(out: Path) -> str:
    """The results section of the benchmarks page; writes its figure into ``out``."""
    pour_figure(out / "pour-slope.png")
    return "\n".join(
        [
            "## Engines",
            "",
            "On the project's 2-core AMD EPYC VM: h1 with nothing else running, the overlap and the "
            "figures from the quick run (`python -m benchmarks --quick`) at the load shown; medians over "
            "repeats, the spread is half the interquartile range.",
            "",
            *engines(),
            "",
            f"```{{image}} _generated/benchmarks/{QUICK_RECORD}-scaling.png",
            ":alt: time per step against the number of bodies (100 and 1000) for each engine and scene, "
            "medians with bars from the fastest to the slowest repeat",
            ":width: 100%",
            "```",
            "",
            "Each point is the median of the repeats, its bar their range (fastest to slowest): a long "
            "bar means the repeats disagreed, on a machine shared with other work. Two sizes only on this "
            "machine (the quick run); the other VM's record below lists five, 100 to 10000 bodies.",
            "",
            f"```{{image}} _generated/benchmarks/{H1_RECORD}-h1.png",
            ":alt: the paper-scale h1 lattice: time per step of the dempoly engines against pymunk",
            ":width: 100%",
            "```",
            "",
            f"```{{image}} _generated/benchmarks/{QUICK_RECORD}-profile.png",
            ":alt: where the time of one step goes, stage by stage",
            ":width: 100%",
            "```",
            "",
            f"Full records: {_record(H1_RECORD, 'h1 on the idle machine')}, "
            f"{_record(QUICK_RECORD, 'the quick run')}, the "
            "[end-to-end heap timings](_generated/benchmarks/end-to-end-epyc-session8.md); on the Xeon VM "
            f"before it: {_record('xeon-2core', 'engines on xeon-2core')}, with the "
            "{download}`log of the full run <../benchmarks/results/xeon-2core-full-run.log>`; earlier: "
            f"{_record('xeon-2core-d10ad39', 'before the compiled whole-step kernel')}, "
            f"{_record('vm', 'another VM')}.",
            "",
            "## A heap's pour and relaxation against plain runs",
            "",
            "CPU time per step of h2 at base 30 in each phase over plain `Simulation.run`s of the same "
            "bodies, per kernel time (median over three builds, range beside it); *before* and *after* the "
            "pour's source test moved into the compiled run (`stop_when=SourceClear(...)`), the builds "
            "bit-identical:",
            "",
            *heap_cost(),
            "",
            f"Full record: {_record('heap-pour-cost-issue18c', 'the pour and relaxation cost')}.",
            "",
            "## The heaps' time step",
            "",
            *time_step(),
            "",
            "```{image} _generated/benchmarks/heap-dt-xeon-2core.png",
            ":alt: the base-stress error against the wall time of a heap build for each time step, h1, h2 "
            "and h3; for h2 and h3 bars span the seeds' range of error and of wall time",
            ":width: 100%",
            "```",
            "",
            "For h2 and h3 each point is the rms over seeds, its bars the range over the seeds of the error "
            "(vertical) and of the build's wall time (horizontal, wide because the builds shared the "
            "machine); h1 is one build per time step.",
            "",
            f"Full records: {_record('heap-dt-xeon-2core', 'the default pour')}, "
            f"{_record('heap-dt-clear40-xeon-2core', '0.88 m/s impact')}, "
            f"{_record('heap-dt-clear100-xeon-2core', '1.38 m/s impact')}, "
            f"{_record('heap-dt-base50-clear100-xeon-2core', '1.38 m/s impact at base 50')}.",
            "",
            "## The heaps' Verlet skin",
            "",
            *skin(),
            "",
            "The same heaps bit for bit, a quarter less CPU. Full record: "
            f"{_record('heap-skin-xeon-2core', 'the skin study')}.",
            "",
            "## The poured heaps' slope",
            "",
            *pour(),
            "",
            "```{image} _generated/benchmarks/pour-slope.png",
            ":alt: slope of poured heaps h2 against the impact speed, error bars one standard deviation",
            ":width: 80%",
            "```",
            "",
            "The faster the particles hit, the flatter the heap: the paper's flatter random heaps need a "
            "faster pour than dempoly's default (see [tutorial 9](_generated/tutorials/09_heaps.py) and the "
            "[capstone page](paper.md)). Full records: "
            f"{_record('heap-pour-base50-xeon-2core', 'base 50')}, "
            f"{_record('heap-pour-base30-xeon-2core', 'base 30')}.",
            "",
        ]
    )
