"""Write dempoly's conformance cases for other codes (``dempoly/reference_cases/cases-v2.json``).

``python validation/reference_data/conformance.py`` (after ``generate.py``; offline, several minutes): the
overlaps, forces and collisions of this folder (generate.py) as conformance cases in both tiers, and the
trajectories computed by dempoly — the exact tier's with the tolerance of an ensemble of noisy runs, the
engine tier's stack with its closed form and its schemes' error bounds (`dempoly.conformance.build_cases`).
docs/conformance.md describes the format; `dempoly reference check` compares another code's answers.
"""

from __future__ import annotations

import json
from pathlib import Path

from dempoly.conformance import CASES_PATH, build_cases


def main() -> Path:
    cases = build_cases(Path(__file__).resolve().parent)
    CASES_PATH.parent.mkdir(parents=True, exist_ok=True)
    CASES_PATH.write_text(json.dumps(cases, indent=1) + "\n")
    print(f"{len(cases['cases'])} cases written to {CASES_PATH}")
    return CASES_PATH


if __name__ == "__main__":
    main()
