"""``python -m dempoly.heaps.studies``: the studies of what builds a dip (`dempoly.heaps.studies`), run
and written as pages, their figures drawn by `dempoly.figures.studies`.

The study's jobs, criteria and pages are data in `dempoly.heaps.studies`; this command runs the jobs
(`dempoly.heaps.run_jobs`, resumable), writes the page and hands each page its drawer, so that the
heaps never draw (docs/design.md §8). ``python -m dempoly.heaps.studies`` comes here.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path
from typing import NoReturn

from dempoly.heaps import studies
from dempoly.heaps.ensemble import run_jobs
from dempoly.heaps.paper import recorded_outcomes

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    """``python -m dempoly.heaps.studies STUDY [--out …] [--resume] [--page-only]``: run a study's heaps
    (resumable) and write its page, with its figure drawn here (`dempoly.figures.studies`)."""
    from dempoly.figures import studies as figures
    from dempoly.figures import studies_e

    parser = argparse.ArgumentParser(
        prog="python -m dempoly.heaps.studies", description=(studies.__doc__ or "").split("\n")[0]
    )
    parser.add_argument(
        "study",
        choices=[
            "disorder",
            "impact",
            "history",
            "compliance",
            "poured",
            "stiffness",
            "mupath",
            "map",
            "confirmation",
        ],
        help="poured: study d's poured set (h2 on a fixed floor against on springs; its heaps in "
        "--out/poured, default --out validation/studies/compliance); stiffness: the poured set's streams "
        "on springs of three K (its heaps beside the poured set's, in --out/poured); map: the protocol map "
        "from study b's heaps in --out, building h1 at its base in --out/h1-reference (a folder of its "
        "own: one folder holds heaps of one protocol); confirmation: the table of the confirmation runs' "
        "statements beside the committed page (the runs are `dempoly paper`'s)",
    )
    parser.add_argument("--out", default=None, help="folder (default validation/studies/<study>)")
    parser.add_argument("--seeds", type=int, default=None, help="default: the study's design")
    parser.add_argument("--base", type=int, default=None, help="default: the study's design")
    parser.add_argument("--max-relax-time", type=float, default=None, help="s (a smoke test: short)")
    parser.add_argument("--max-particles", type=int, default=None, help="poured heaps (a smoke test)")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--resume", action="store_true")
    parser.add_argument("--page-only", action="store_true")
    args = parser.parse_args(argv)
    command = shlex.join(
        ["python", "-m", "dempoly.heaps.studies", *(argv if argv is not None else sys.argv[1:])]
    )
    if args.study == "confirmation":  # the runs are `dempoly paper`'s: this writes the comparison only
        out = Path(args.out or "validation/paper/confirmation")
        studies.confirmation_page(
            out, Path("validation/paper/paper.json"), studies.STUDIES_DIR / "impact" / "protocol_map.json"
        )
        print(f"page: {(out / 'confirmation.md').resolve()}")
        return 0
    home = {"map": "impact", "poured": "compliance", "stiffness": "compliance"}.get(args.study, args.study)
    out = Path(args.out or studies.STUDIES_DIR / home)
    design = studies.DESIGNS[args.study]
    seeds, base = args.seeds or design.get("seeds", 1), args.base or design["base"]

    def outcomes_of(jobs, folder: Path):
        # --page-only: the heaps found in the folder; else build the missing ones (resumable)
        if args.page_only:
            return recorded_outcomes(jobs, folder)
        return run_jobs(jobs, folder, workers=args.workers, resume=args.resume)

    if args.study == "map":
        h1_outcomes = outcomes_of(studies.h1_reference_jobs(base), out / "h1-reference")
        outcomes = recorded_outcomes(studies.impact_jobs(seeds, base), out / "heaps")
        studies.protocol_map(out, outcomes, h1_outcomes, command)
        print(f"page: {(out / 'protocol_map.md').resolve()}")
        return 0
    if args.study == "mupath":
        outcomes = outcomes_of(studies.mu_path_jobs(base), out / "heaps")
        if not args.page_only:
            dynamic = [o for o in outcomes if o.params.relaxer == "dynamic"]
            studies.run_longer(out / "heaps", dynamic, args.workers)
        studies.mu_path_page(out, outcomes, command, studies.MU_PATH_COMMAND, draw=studies_e.mu_path_figure)
        print(f"page: {(out / 'mupath.md').resolve()}")
        return 0
    if args.study == "disorder":
        jobs = studies.disorder_jobs(seeds, base)
    elif args.study == "compliance":
        jobs = studies.compliance_jobs(base)
    else:
        smoke = {k: v for k, v in (("max_relax_time", args.max_relax_time), ("max_particles",
                 args.max_particles)) if v is not None}  # fmt: skip
        make = {"impact": studies.impact_jobs, "history": studies.history_jobs,
                "poured": studies.compliance_poured_jobs,
                "stiffness": studies.compliance_stiffness_jobs}[args.study]  # fmt: skip
        jobs = make(seeds, base, **smoke)
    # beside study d's h1 heaps, not among them; the sweep shares the poured set's fixed and 1e4 N/m heaps
    heaps = "poured" if args.study in studies.FLOOR_STUDIES else "heaps"
    start = time.perf_counter()
    outcomes = outcomes_of(jobs, out / heaps)
    if args.study == "disorder":
        wall = time.perf_counter() - start
        studies.disorder_page(out, outcomes, command, wall, draw=figures.disorder_figure)
    elif args.study == "compliance":
        studies.compliance_page(out, outcomes, command, draw=figures.compliance_figure)
    else:
        title = {
            "impact": "Study b: impact speed × grains",
            "history": "Study c: construction history",
            "poured": "Study d: floor compliance, a poured set on springs against fixed",
            "stiffness": "Study d: floor compliance, the poured set on springs of three stiffnesses",
        }
        studies.group_page(
            out, args.study, title[args.study], outcomes, command, draw=figures.group_figure, heaps=heaps
        )
    print(f"page: {(out / (args.study + '.md')).resolve()}")
    return 0


def console() -> NoReturn:
    """``python -m dempoly.heaps.studies``: `main`, then the exit, as `dempoly.cli.commands.console`
    exits the ``dempoly`` command (a Ctrl-C during the interpreter's shutdown changes nothing)."""
    from dempoly.cli.commands import console as exit_after

    exit_after(main)


if __name__ == "__main__":
    console()
