"""The validation report: cases with setup, theory, measurement, tolerance and verdict (see conftest.py)."""

from __future__ import annotations

import json
import math
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import dempoly

__all__ = ["Case", "Report"]


def _plain(value):
    """JSON-ready copy of numbers, arrays and containers (NaN and inf become strings)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        return _plain(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value


@dataclass
class Case:
    """One validation case; see the module docstring."""

    name: str
    setup: str
    theory: str
    directory: Path
    measured: object = None
    expected: object = None
    tolerance: object = None
    passed: bool | None = None
    details: dict = field(default_factory=dict)
    figures: list[str] = field(default_factory=list)
    wall_time_s: float = 0.0
    error: str | None = None

    def record(self, *, measured, expected, tolerance, passed: bool, details: dict | None = None) -> None:
        """Record measurement, theory's value, tolerance (why: ``details["why"]``) and the verdict."""
        self.measured, self.expected, self.tolerance = measured, expected, tolerance
        self.passed = bool(passed)
        if details:
            self.details.update(details)

    def figure(self, fig, stem: str) -> Path:
        """Save a matplotlib figure as ``<report dir>/<stem>.png`` and attach it to the case."""
        import matplotlib.pyplot as plt

        path = self.directory / f"{stem}.png"
        fig.savefig(path, dpi=120, bbox_inches="tight")
        plt.close(fig)
        self.figures.append(path.name)
        return path

    @property
    def summary(self) -> str:
        """One line for an assertion message."""
        return (
            f"{self.name}: measured {self.measured!r}, expected {self.expected!r}, "
            f"tolerance {self.tolerance!r}; {self.details.get('why', '')}"
        )

    def as_dict(self) -> dict:
        return _plain(
            {
                "name": self.name,
                "measured": self.measured,
                "expected": self.expected,
                "tolerance": self.tolerance,
                "passed": bool(self.passed),
                "wall_time_s": round(self.wall_time_s, 3),
                "details": {"setup": self.setup, "theory": self.theory, **self.details, "error": self.error},
                "figures": self.figures,
            }
        )


class Report:
    """Collects the cases of a session and writes report.json and report.md."""

    def __init__(self, directory: Path, mode: str) -> None:
        self.directory = directory
        self.mode = mode
        self.cases: list[Case] = []
        directory.mkdir(parents=True, exist_ok=True)

    class _Running:
        def __init__(self, report: Report, case: Case) -> None:
            self.report, self.case = report, case

        def __enter__(self) -> Case:
            self.start = time.perf_counter()
            return self.case

        def __exit__(self, kind, value, tb) -> bool:
            self.case.wall_time_s = time.perf_counter() - self.start
            if kind is not None:
                self.case.passed = False
                self.case.error = "".join(traceback.format_exception_only(kind, value)).strip()
            elif self.case.passed is None:
                self.case.passed = False
                self.case.error = "the case recorded no result"
            self.report.cases.append(self.case)
            self.report.write()
            return False

    def case(self, name: str, *, setup: str = "", theory: str = "") -> Report._Running:
        """Start a case; use as a context manager (see the module docstring)."""
        return self._Running(self, Case(name=name, setup=setup, theory=theory, directory=self.directory))

    def write(self) -> None:
        cases = [c.as_dict() for c in self.cases]
        data = {"mode": self.mode, "dempoly_version": dempoly.__version__, "cases": cases}
        (self.directory / "report.json").write_text(json.dumps(data, indent=2))
        (self.directory / "report.md").write_text(self._markdown(cases))

    def _markdown(self, cases: list[dict]) -> str:
        passed = sum(c["passed"] for c in cases)
        lines = [
            f"# dempoly {dempoly.__version__} validation report ({self.mode} mode)",
            "",
            f"{passed} of {len(cases)} cases passed. Machine: {_machine()}.",
            "",
            "| case | measured | expected | tolerance | passed | wall time (s) |",
            "| --- | --- | --- | --- | --- | --- |",
        ]
        for c in cases:
            lines.append(
                f"| `{c['name']}` | {_short(c['measured'])} | {_short(c['expected'])} | "
                f"{_short(c['tolerance'])} | {'yes' if c['passed'] else '**NO**'} | {c['wall_time_s']} |"
            )
        for c in cases:
            d = dict(c["details"])
            lines += ["", f"## `{c['name']}` — {'passed' if c['passed'] else 'FAILED'}", ""]
            for key, label in (
                ("setup", "Setup"),
                ("theory", "Theory"),
                ("why", "Tolerance"),
                ("error", "Error"),
            ):
                if d.get(key):
                    lines.append(f"**{label}.** {d.pop(key)}")
                    lines.append("")
                else:
                    d.pop(key, None)
            lines.append(
                f"**Measured** {_short(c['measured'], 400)}; **expected** {_short(c['expected'], 400)}; "
                f"**tolerance** {_short(c['tolerance'], 200)}; wall time {c['wall_time_s']} s."
            )
            if d:
                # one compact line per entry; the complete values are in report.json
                lines += ["", "<details><summary>details</summary>", "", "```"]
                lines += [f"{key}: {_short(value, 3000)}" for key, value in d.items()]
                lines += ["```", "", "</details>"]
            for fig in c["figures"]:
                lines += ["", f"![{fig}]({fig})"]
        return "\n".join(lines) + "\n"


def _short(value, limit: int = 60) -> str:
    text = json.dumps(value) if not isinstance(value, str) else value
    return text if len(text) <= limit else text[: limit - 1] + "…"


def _machine() -> str:
    import os
    import platform

    python = platform.python_version()
    return f"{platform.machine()}, {os.cpu_count()} cores, Python {python}, numpy {np.__version__}"
