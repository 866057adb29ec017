"""The markdown tables and PNG figures of a benchmark run."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

__all__ = ["write_markdown", "write_figures"]


def _spread(t: dict) -> str:
    return f"±{100 * t['spread']:.0f} %"


def write_markdown(results: dict, path: Path) -> None:
    m = results["machine"]
    lines = [
        f"# dempoly benchmarks on `{m['name']}`",
        "",
        f"{m['cpu']}, {m['cpus']} CPUs (numba target {m['numba_cpu_target']}), {m['platform']}; Python "
        f"{m['python']}; " + ", ".join(f"{k} {v}" for k, v in m["versions"].items() if v) + f"; commit "
        f"{(m['git_commit'] or '?')[:10]}; {m['date_utc']}; mode {results['mode']}.",
        "",
        f"Load average at the start {m['load_average_at_start']}, "
        f"at the end {results['load_average_at_end']}: "
        "the machine is shared, so times are wall-clock medians over repeats with the spread (half the "
        "interquartile range) beside them; *wall/CPU* > 1 means the process waited for a core.",
        "",
    ]
    if "overlap" in results:
        o = results["overlap"]
        lines += [
            f"## Overlap cost per 12-gon pair ({o['pairs']} shallow contacts, {o['overlapping']} overlap)",
            "",
            "| method | ns per pair | CPU ns per pair | spread | relative to overlap_batch | wall/CPU |",
            "| --- | ---: | ---: | ---: | ---: | ---: |",
        ]
        for name, r in o["methods"].items():
            t = r["timing"]
            lines.append(
                f"| {name} | {r['ns_per_pair']:.0f} | {1e9 * t['cpu_median_s'] / r['pairs']:.0f} | "
                f"{_spread(t)} | "
                f"{r['relative_to_numpy_batch']:.3g} | "
                f"{t['median_s'] / max(t['cpu_median_s'], 1e-12):.2f} |"
            )
        lines.append("")
    if "h1" in results:
        h = results["h1"]
        lines += [
            f"## h1 lattice at paper scale: {h['bodies']} bodies ({h['fixed']} fixed), dt {h['dt_s']:.3g} s",
            "",
            f"{h['contacts']} contacts. µs per body-step and per contact-step from the wall-clock median.",
            "",
            "| method | ms per step | CPU ms | spread | pymunk / this (min–max) | same, CPU | wall/CPU "
            "| µs/body-step | µs/contact-step |",
            "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
        ]
        for name, r in h["methods"].items():
            t, p = r["timing"], r["pymunk_over_this"]
            per = "".join(
                f" {r[k]:.3f} |" if k in r else " – |" for k in ("us_per_body_step", "us_per_contact_step")
            )
            lines.append(
                f"| {name} | {r['ms_per_step']:.3f} | {1e3 * t['cpu_median_s']:.3f} | {_spread(t)} | "
                f"{p['median']:.2f} ({p['min']:.2f}–{p['max']:.2f}) | "
                f"{p.get('cpu_median', float('nan')):.2f} | "
                f"{t['median_s'] / max(t['cpu_median_s'], 1e-12):.2f} |{per}"
            )
        for name, r in h["methods"].items():
            for key, label in (("reference_over_this", "reference"), ("numpy_over_this", "numpy")):
                if key in r:
                    v = r[key]
                    lines.append(
                        f"\n{name} is {v['median']:.1f}× faster than dempoly {label} per step "
                        f"(repeat by repeat: {v['min']:.1f}–{v['max']:.1f}; "
                        f"from CPU time {v.get('cpu_median', float('nan')):.1f}×)."
                    )
        lines.append("")
    if "scaling" in results:
        s = results["scaling"]
        lines += [
            "## Step time against N",
            "",
            "| scene | bodies | engine | ms/step | CPU ms | µs/body-step | spread | contacts | rebuilds |",
            "| --- | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: |",
        ]
        for r in s["rows"]:
            lines.append(
                f"| {r['scene']} | {r['bodies']} | {r['engine']} | {r['ms_per_step']:.3f} | "
                f"{1e3 * r['timing']['cpu_median_s']:.3f} | {r['us_per_body_step']:.3f} | "
                f"{_spread(r['timing'])} | {r['contacts']} | {r['list_rebuilds_per_step']:.3f} |"
            )
        lines += ["", "Cost per body-step, largest over smallest across N (1 = linear scaling):", ""]
        for k, v in s["flatness"].items():
            lines.append(
                f"- {k}: {v['max_over_min_cost_per_body_step']:.2f} (from CPU time "
                f"{v.get('max_over_min_cpu_cost_per_body_step', float('nan')):.2f}; N = {v['bodies']})"
            )
        lines.append(f"\nThe reference engine is timed up to {s['reference_max_bodies']} bodies only.\n")
    if "profile" in results:
        lines += ["## Where one h1 step goes (CPU ms; stages timed in turn, repeat by repeat)", ""]
        stages = list(next(iter(results["profile"].values()))["stages_ms"])
        lines += [
            "| engine | step | " + " | ".join(stages) + " | one neighbour-list rebuild |",
            "| --- | ---: | " + " | ".join("---:" for _ in stages) + " | ---: |",
        ]
        for engine, r in results["profile"].items():
            lines.append(
                f"| {engine} | {r['step_ms']:.3f} | "
                + " | ".join(f"{r['stages_ms'][k]:.3f}" for k in stages)
                + f" | {r['neighbour_list_rebuild_ms']:.3f} |"
            )
        lines.append("")
    if "coldstart" in results and "pending" not in results["coldstart"]:
        c = results["coldstart"]
        lines += [
            "## Compiled engine: start-up (fresh interpreter, numba cache on disk)",
            "",
            "| cache | import dempoly.engines.compiled (s) | first two steps incl. JIT or cache load (s) |",
            "| --- | ---: | ---: |",
        ]
        for kind in ("cold", "warm"):
            lines.append(
                f"| {kind} | {c[kind]['import_s_median']:.2f} | {c[kind]['first_steps_s_median']:.2f} |"
            )
        lines.append("")
    if "end_to_end" in results:
        e = results["end_to_end"]
        lines += ["## End to end: the paper's heaps", ""]
        if "pending" in e:
            lines.append(f"Pending: {e['pending']}.")
        else:
            lines += [
                "| heap | base | bodies | engine | steps | simulated s | wall s | steps/s | relaxed |",
                "| --- | ---: | ---: | --- | ---: | ---: | ---: | ---: | --- |",
            ]
            for kind, r in e.items():
                relaxed = r["relaxation"].get("reached", r["relaxation"].get("relaxed", "?"))
                lines.append(
                    f"| {kind} | {r['base']} | {r['bodies']} | {r['engine']} | {r['steps']} | "
                    f"{r['simulated_time_s']:.3f} | {r['wall_time_s']:.1f} | {r['steps_per_s']:.0f} | "
                    f"{relaxed} |"
                )
        lines.append("")
    if "before" in results:
        lines += _before_and_after(results)
    path.write_text("\n".join(lines) + "\n")


def _pick(results: dict, *keys, default=None):
    for key in keys:
        if not isinstance(results, dict) or key not in results:
            return default
        results = results[key]
    return results


def _h1_compiled(results: dict, threads: str) -> float | None:
    """ms per h1 step of the compiled engine: on 1 thread, on all ('many'), or as measured ('any')."""
    for name, row in _pick(results, "h1", "methods", default={}).items():
        if not name.startswith("dempoly compiled"):
            continue
        if (
            threads == "any"
            or (threads == "1" and "1 thread" in name)
            or (threads == "many" and "threads" in name)
        ):
            return row["ms_per_step"]
    return None


def _before_and_after(results: dict) -> list[str]:
    """The headline figures of an earlier commit's run on this machine beside this run's."""
    b = results["before"]
    commit = (_pick(b, "machine", "git_commit") or "?")[:10]
    now = (_pick(results, "machine", "git_commit") or "?")[:10]

    def fmt(v, unit=""):
        return "–" if v is None else f"{v:.3g}{unit}"

    def ratio_of(r, name, key):
        return _pick(r, "h1", "methods", name, key, "median")

    compiled_now = [
        n for n in _pick(results, "h1", "methods", default={}) if n.startswith("dempoly compiled")
    ]
    rows = [
        ("narrow phase, compiled kernel, ns per 12-gon pair (overlap section)",
         _pick(b, "overlap", "methods", "compiled kernel (numba)", "ns_per_pair"),
         _pick(results, "overlap", "methods", "compiled kernel (numba)", "ns_per_pair")),
        ("h1 lattice, compiled, ms per step, 1 thread", _h1_compiled(b, "any"), _h1_compiled(results, "1")),
        ("h1 lattice, compiled, ms per step, all threads", None, _h1_compiled(results, "many")),
        ("h1 lattice, pymunk (10 iterations), ms per step",
         _pick(b, "h1", "methods", "pymunk (10 iterations)", "ms_per_step"),
         _pick(results, "h1", "methods", "pymunk (10 iterations)", "ms_per_step")),
        ("h1 lattice, pymunk / compiled (1 thread)", ratio_of(b, "dempoly compiled", "pymunk_over_this"),
         ratio_of(results, compiled_now[0], "pymunk_over_this") if compiled_now else None),
        ("h1 lattice, pymunk / compiled (all threads)", None,
         ratio_of(results, compiled_now[-1], "pymunk_over_this") if len(compiled_now) > 1 else None),
        ("h1 lattice, reference / numpy", ratio_of(b, "dempoly numpy", "reference_over_this"),
         ratio_of(results, "dempoly numpy", "reference_over_this")),
        ("cold compile of the compiled engine, s", _pick(b, "coldstart", "cold", "first_steps_s_median"),
         _pick(results, "coldstart", "cold", "first_steps_s_median")),
    ]  # fmt: skip
    for kind in ("h1", "h2", "h3"):
        old, new = _pick(b, "end_to_end", kind), _pick(results, "end_to_end", kind)
        if old or new:
            base = (new or old)["base"]
            rows.append(
                (f"`dempoly heap {kind} --base {base}` end to end, s",
                 _pick(old or {}, "wall_time_s"), _pick(new or {}, "wall_time_s"))
            )  # fmt: skip
    lines = [
        f"## Before and after: commit {commit} (`{b['file']}`) and {now}, on this machine",
        "",
        "| figure | before | now |",
        "| --- | ---: | ---: |",
    ]
    lines += [f"| {name} | {fmt(old)} | {fmt(new)} |" for name, old, new in rows]
    return lines + [""]


def write_figures(results: dict, stem: Path) -> list[Path]:
    written = []
    if "overlap" in results:
        o = results["overlap"]["methods"]
        fig, ax = plt.subplots(figsize=(7, 3))
        names = list(o)
        ax.barh(names, [o[k]["ns_per_pair"] for k in names], color="tab:blue")
        ax.set_xscale("log")
        ax.set_xlabel("ns per 12-gon pair (median)")
        ax.invert_yaxis()
        ax.set_title("Overlap of two 12-gons in shallow contact")
        fig.tight_layout()
        written.append(_save(fig, stem, "overlap"))
    if "h1" in results:
        h = results["h1"]["methods"]
        fig, ax = plt.subplots(figsize=(7, 2.8))
        names = list(h)
        ax.barh(
            names,
            [h[k]["ms_per_step"] for k in names],
            color=["tab:green" if "pymunk" in k else "tab:blue" for k in names],
        )
        ax.set_xscale("log")
        ax.set_xlabel("ms per step (median)")
        ax.invert_yaxis()
        ax.set_title(f"h1 lattice, {results['h1']['bodies']} 12-gons")
        fig.tight_layout()
        written.append(_save(fig, stem, "h1"))
    if "scaling" in results:
        rows = results["scaling"]["rows"]
        fig, axes = plt.subplots(1, 2, figsize=(10, 4.8))
        for scene, engine in sorted({(r["scene"], r["engine"]) for r in rows}):
            sel = sorted(
                (r for r in rows if r["scene"] == scene and r["engine"] == engine), key=lambda r: r["bodies"]
            )
            style = "-" if scene == "packing at rest" else "--"
            n = [r["bodies"] for r in sel]
            label = f"{engine}, {scene}"
            # the point is the median of the repeats, the bar their range (min to max): with 3 to 5
            # repeats a quartile range would be an interpolation between two of them
            low, high = _repeat_range(sel)
            for ax, key, unit in ((axes[0], "ms_per_step", 1e3), (axes[1], "us_per_body_step", 1e6)):
                per = [unit / (r["bodies"] if key == "us_per_body_step" else 1) for r in sel]
                mid = [r[key] for r in sel]
                bar = [
                    [m - lo * u for m, lo, u in zip(mid, low, per, strict=True)],
                    [hi * u - m for m, hi, u in zip(mid, high, per, strict=True)],
                ]
                ax.errorbar(n, mid, yerr=bar, fmt=style, marker="o", capsize=3, label=label)
        repeats = sorted({len(r["timing"]["repeats_s"]) for r in rows if "repeats_s" in r.get("timing", {})})
        for ax in axes:
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("bodies N")
        axes[0].set_ylabel("ms per step")
        axes[1].set_ylabel("µs per body-step")
        counts = "/".join(str(k) for k in repeats) or "no"
        fig.suptitle(
            "Step time against N (12-gons of 1 mm): median of " + counts + " repeats, bars their range"
        )
        # one legend below both panels: inside, it hid points
        fig.legend(*axes[0].get_legend_handles_labels(), loc="lower center", ncol=3, fontsize=9)
        fig.tight_layout(rect=(0, 0.14, 1, 1))
        written.append(_save(fig, stem, "scaling"))
    if "profile" in results:
        p = results["profile"]
        fig, ax = plt.subplots(figsize=(8, 2.8))
        engines = list(p)
        stages = list(next(iter(p.values()))["stages_ms"])
        left = [0.0] * len(engines)
        for stage in stages:
            widths = [p[e]["stages_ms"][stage] / p[e]["step_ms"] for e in engines]
            ax.barh(engines, widths, left=left, label=stage.split(" (")[0])
            left = [a + b for a, b in zip(left, widths, strict=True)]
        ax.set_xlabel("fraction of one h1 step (CPU time)")
        ax.legend(fontsize=7, loc="lower right")
        ax.set_title(
            "Where one step goes: " + ", ".join(f"{e} {p[e]['step_ms']:.2f} ms" for e in engines), fontsize=9
        )
        fig.tight_layout()
        written.append(_save(fig, stem, "profile"))
    return written


def _repeat_range(rows: list[dict]) -> tuple[list[float], list[float]]:
    """The smallest and largest repeat of each row's step time (s); the median alone where a row has
    no repeats recorded (a bar of zero length, not an invented one)."""
    low, high = [], []
    for r in rows:
        repeats = r.get("timing", {}).get("repeats_s") or [r["ms_per_step"] / 1e3]
        low.append(min(repeats))
        high.append(max(repeats))
    return low, high


def _save(fig, stem: Path, name: str) -> Path:
    path = stem.with_name(f"{stem.name}-{name}.png")
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
