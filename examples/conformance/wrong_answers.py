"""Deliberately wrong answers to dempoly's cases: one answer file per plausible mistake.

    python wrong_answers.py cases.json OUTDIR [MISTAKE ...]
    dempoly reference check "OUTDIR/always clamp.json" --tier exact     # FAIL, exit status 1

Each file is shapely_answers.py with one of its ``MISTAKES`` switched on (all of `WRONG` by default):

- ``ignore walls``: no contact with a wall;
- ``ignore thickness``: m = ρA and I = ρ∫r²dA, as if every body were 1 m thick;
- ``always clamp``: F_n ≥ 0 even under the tensile law;
- ``cap at mu |F_n|``: the Coulomb cap at μ|F_n| instead of μ max(F_n, 0);
- ``forces at v_half``: velocity Verlet with the forces at the half-step velocity;
- ``l = |r_i| + |r_j|``: half the paper's characteristic length between bodies;
- ``force point at the chord's midpoint``: instead of the overlap's centroid;
- ``damping with m_i + m_j``: the damping's mass the sum, not the reduced mass.

A mistake lives in the code of some kinds only (``forces at v_half`` in the Verlet loop, the geometry
and the contact law everywhere else they are used); for a kind whose code it is not in, the right answer
is reused rather than computed again (it would come out the same).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import shapely_answers as right

# The kinds whose code each mistake is in.
WRONG = {
    "ignore walls": ("force", "collision", "trajectory"),
    "ignore thickness": ("force", "collision", "trajectory"),
    "always clamp": ("force", "collision", "trajectory"),
    "cap at mu |F_n|": ("force", "trajectory"),
    "forces at v_half": ("trajectory",),
    "l = |r_i| + |r_j|": ("force", "collision", "trajectory"),
    "force point at the chord's midpoint": ("overlap", "force", "collision", "trajectory"),
    "damping with m_i + m_j": ("force", "collision", "trajectory"),
}


def wrong_answers(cases: dict, mistake: str, correct: dict, kinds=None) -> dict:
    """The answers with ``mistake`` on; ``correct`` (the right answers) fills the kinds it is not in."""
    right.MISTAKES.clear()
    right.MISTAKES.add(mistake)
    try:
        touched = [k for k in WRONG[mistake] if not kinds or k in kinds]
        data = right.answers(cases, f"shapely_answers.py with the mistake {mistake!r}", kinds=touched)
    finally:
        right.MISTAKES.clear()
    by_kind = {c["id"]: c["kind"] for c in cases["cases"]}
    for cid, a in correct["answers"].items():
        if cid in by_kind and by_kind[cid] not in touched:
            data["answers"][cid] = a
    return data


def main(cases_path: str, out_dir: str, mistakes: list[str]) -> None:
    cases = json.load(open(cases_path))
    correct = right.answers(cases, "shapely_answers.py")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for mistake in mistakes or list(WRONG):
        path = out / f"{mistake}.json"
        json.dump(wrong_answers(cases, mistake, correct), open(path, "w"))
        print(f"{path}: the answers with {mistake!r}")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], sys.argv[3:])
