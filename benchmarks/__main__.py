"""``python -m benchmarks [--quick] [--only SECTION ...] [--end-to-end] [--machine NAME]``."""

from __future__ import annotations

import os

# One BLAS thread, set before numpy loads, as in earlier runs (Gear6's predictor was a 6×6 by 6×3N matrix
# product, which OpenBLAS split over threads from N ≈ 3000; it is written out now and uses no BLAS). The
# compiled engine's own threads are chosen per measurement (`threads=`).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from benchmarks import suite  # noqa: E402
from benchmarks.report import write_figures, write_markdown  # noqa: E402
from benchmarks.timing import machine  # noqa: E402
from dempoly.io import write_json  # noqa: E402

SECTIONS = ("overlap", "h1", "profile", "scaling", "coldstart")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__)
    parser.add_argument("--quick", action="store_true", help="fewer sizes and repeats (~2 minutes)")
    parser.add_argument(
        "--only", nargs="*", choices=SECTIONS, help="run only these sections (none: just --end-to-end)"
    )
    parser.add_argument("--end-to-end", action="store_true", help="also build h1, h2, h3 with dempoly.heaps")
    parser.add_argument("--heaps", nargs="+", default=["h1", "h2", "h3"], help="heaps for --end-to-end")
    parser.add_argument("--base", type=int, default=100, help="heap base for --end-to-end (paper: 100)")
    parser.add_argument(
        "--lattice", type=int, default=100, help="bottom row of the h1 lattice the profile section times"
    )
    parser.add_argument("--machine", help="name of the results file (default: the host name)")
    parser.add_argument(
        "--before",
        type=Path,
        help="results JSON of an earlier commit on this machine, set beside the new figures in the report",
    )
    parser.add_argument(
        "--out", type=Path, default=Path(__file__).parent / "results", help="results directory"
    )
    args = parser.parse_args(argv)

    quick = args.quick
    sections = list(SECTIONS) if args.only is None else args.only
    results = {"mode": "quick" if quick else "full", "machine": machine(args.machine)}
    results["machine"]["blas_threads"] = os.environ.get("OPENBLAS_NUM_THREADS")
    start = time.perf_counter()
    if "overlap" in sections:
        print("overlap cost per 12-gon pair", flush=True)
        results["overlap"] = suite.overlap_section(
            pairs=2000 if quick else 6000, repeats=5 if quick else 11, reference_pairs=200 if quick else 500
        )
    if "h1" in sections:
        print("h1 lattice against pymunk", flush=True)
        steps = {"compiled": 50, "numpy": 5, "reference": 1, "pymunk": 20}
        results["h1"] = suite.h1_section(repeats=3 if quick else 7, steps=steps)
    if "profile" in sections:
        print("profile of one h1 step", flush=True)
        results["profile"] = suite.profile_section(
            repeats=3 if quick else 5, calls={"compiled": 10, "numpy": 3, "reference": 1}, base=args.lattice
        )
    if "scaling" in sections:
        print("step time against N", flush=True)
        sizes = [100, 1000] if quick else [100, 316, 1000, 3162, 10000]
        results["scaling"] = suite.scaling_section(
            sizes,
            repeats=3 if quick else 5,
            reference_max=100 if quick else 1000,
        )
    if "coldstart" in sections:
        print("cold and warm start of the compiled engine", flush=True)
        results["coldstart"] = suite.coldstart_section(repeats=1 if quick else 3)
    if args.end_to_end:
        print(f"end to end: {', '.join(args.heaps)} at base {args.base}", flush=True)
        results["end_to_end"] = suite.end_to_end_section(args.heaps, args.base)
    if args.before is not None:
        before = json.loads(args.before.read_text())
        results["before"] = {"file": args.before.name, **before}
    results["load_average_at_end"] = list(os.getloadavg())
    results["total_wall_time_s"] = time.perf_counter() - start

    args.out.mkdir(parents=True, exist_ok=True)
    stem = args.out / results["machine"]["name"]
    if stem.with_suffix(".json").exists() and args.only is not None:
        # a partial run updates the sections it ran and keeps the others
        old = json.loads(stem.with_suffix(".json").read_text())
        old.update({k: v for k, v in results.items()})
        results = old
    write_json(stem.with_suffix(".json"), results)  # strict JSON: NaN as null
    write_markdown(results, stem.with_suffix(".md"))
    figures = write_figures(results, stem)
    print(
        f"wrote {stem.with_suffix('.json')}, {stem.with_suffix('.md')} and {len(figures)} figures "
        f"in {results['total_wall_time_s']:.0f} s",
        flush=True,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
