"""The validation report: cases with setup, theory, measurement, tolerance and verdict (validation/conftest.py
shows a case; `python -m pytest validation` writes the report)."""

from __future__ import annotations

import json
import math
import re
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import dempoly
from dempoly.checks import is_number
from dempoly.io import jsonable, write_json

__all__ = ["Case", "Report"]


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
        return jsonable(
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
        write_json(self.directory / "report.json", data)
        (self.directory / "report.md").write_text(self._markdown(cases))

    @classmethod
    def rewrite(cls, directory: Path) -> Path:
        """Write ``report.md`` again from the ``report.json`` in ``directory`` (after a change of this
        formatting, without running the cases again)."""
        data = json.loads((directory / "report.json").read_text())
        report = cls(directory, data["mode"])
        path = directory / "report.md"
        path.write_text(report._markdown(data["cases"]))
        return path

    def _markdown(self, cases: list[dict]) -> str:
        """report.md: a contents list of the prefixes (the part of a case's name before its first dot),
        then one section per prefix with its summary table and its cases as protocols. Numbers are
        rounded to what their tolerance resolves; every table cell is escaped (see ``cell``)."""
        passed = sum(c["passed"] for c in cases)
        groups: dict[str, list[dict]] = {}
        for c in cases:
            groups.setdefault(c["name"].split(".")[0], []).append(c)
        lines = [
            f"# dempoly {dempoly.__version__} validation report ({self.mode} mode)",
            "",
            f"{passed} of {len(cases)} cases passed. Machine: {_machine()}.",
            "",
            "| prefix | cases | passed |",
            "| --- | --- | --- |",
        ]
        for prefix, group in groups.items():
            ok = sum(c["passed"] for c in group)
            lines.append(f"| [{cell(prefix)}](#{_anchor(prefix)}) | {len(group)} | {ok} |")
        for prefix, group in groups.items():
            lines += [
                "",
                f"## {prefix}",
                "",
                "| case | measured | expected | tolerance | passed | wall time (s) |",
                "| --- | --- | --- | --- | --- | --- |",
            ]
            for c in group:
                tol = c["tolerance"]
                lines.append(
                    f"| {cell('`' + c['name'] + '`')} | {cell(fmt(c['measured'], tol))} | "
                    f"{cell(fmt(c['expected'], tol))} | {cell(fmt(tol))} | "
                    f"{'yes' if c['passed'] else '**NO**'} | {c['wall_time_s']:.2f} |"
                )
            for c in group:
                lines += self._case(c)
        return "\n".join(lines) + "\n"

    @staticmethod
    def _case(c: dict) -> list[str]:
        d = dict(c["details"])
        tol = c["tolerance"]
        lines = ["", f"### `{c['name']}` — {'passed' if c['passed'] else 'FAILED'}", ""]
        for key, label in (
            ("setup", "Setup"),
            ("theory", "Theory"),
            ("why", "Tolerance"),
            ("error", "Error"),
        ):
            if d.get(key):
                lines += [f"**{label}.** {inline(str(d.pop(key)))}", ""]
            else:
                d.pop(key, None)
        lines.append(
            f"**Measured** {inline(fmt(c['measured'], EXACT, 40))}; **expected** "
            f"{inline(fmt(c['expected'], EXACT, 40))}; **tolerance** {inline(fmt(tol, EXACT, 40))}; "
            f"wall time {c['wall_time_s']:.2f} s."
        )
        if d:
            # one line per entry, every digit (a worst example must be reproducible), long lists elided;
            # the complete values are in report.json
            lines += ["", "<details><summary>details</summary>", "", "```"]
            lines += [f"{key}: {fmt(value, EXACT, 24)}" for key, value in d.items()]
            lines += ["```", "", "</details>"]
        for fig in c["figures"]:
            lines += ["", f"![{_alt(c, fig)}]({fig})"]
        return lines


EXACT = object()  # fmt's tolerance for "print every digit"


def _digits(value: float, tolerance) -> int:
    """Significant digits that resolve a tenth of the tolerance, whether it is meant absolutely or
    relative to the value (the larger count of the two); 4 without a positive numeric tolerance (a
    tolerance of 0 states an inequality or an identity, whose digits the details and report.json keep)."""
    if not is_number(tolerance) or not tolerance > 0:
        return 4
    if value == 0 or not math.isfinite(value):
        return 4
    absolute = math.log10(abs(value) / tolerance) + 1
    return int(min(12, max(3, math.ceil(absolute) + 1)))


def fmt(value, tolerance=None, limit: int = 8) -> str:
    """A value as text for the report: numbers rounded to their tolerance (a dict tolerance applies key
    by key), sequences longer than ``limit`` elided by element ("… and 40 more"), never cut mid-word."""
    if isinstance(value, bool) or value is None:
        return str(value).lower() if isinstance(value, bool) else "none"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if tolerance is EXACT:
            return repr(value)  # every digit (the protocol's measured line, the details)
        return f"{value:.{_digits(value, tolerance)}g}"
    if isinstance(value, str):
        return value
    if isinstance(value, dict):
        parts = []
        for key, item in list(value.items())[:limit]:
            tol = tolerance.get(key, tolerance.get(str(key))) if isinstance(tolerance, dict) else tolerance
            parts.append(f"{key}: {fmt(item, tol, limit)}")
        more = len(value) - limit
        return "{" + ", ".join(parts) + (f", … and {more} more" if more > 0 else "") + "}"
    if isinstance(value, list | tuple):
        parts = [fmt(item, tolerance, limit) for item in value[:limit]]
        more = len(value) - limit
        return "[" + ", ".join(parts) + (f", … and {more} more" if more > 0 else "") + "]"
    return str(value)


def _escape(text: str, chars: str) -> str:
    """Backslash-escape ``chars`` outside code spans and math (inside either a backslash would show or
    break the formula). A case writes a formula as ``$...$`` (LaTeX, as MyST renders it): its ``*``,
    ``_`` and ``|`` stay as they are."""
    parts = re.split(r"(`[^`]*`|\$[^$\s][^$]*\$)", text)
    for k in range(0, len(parts), 2):
        for char in "\\" + chars:
            parts[k] = parts[k].replace(char, "\\" + char)
    return " ".join("".join(parts).split())


def cell(text: str) -> str:
    """Text safe in a Markdown table cell: bars escaped everywhere (a bar would split the cell, even
    in a code span), ``*`` and ``_`` outside code spans (they would start emphasis), lines folded."""
    return _escape(text, "*_").replace("|", "\\|")


def inline(text: str) -> str:
    """Text safe in running Markdown (not a table): emphasis characters escaped outside code spans."""
    return _escape(text, "*_")


def _alt(case: dict, figure: str, limit: int = 160) -> str:
    """A figure's alt text: what it shows (its file's words), the case and what the case sets up, cut at
    a word near ``limit`` characters; plain text (no Markdown, math or brackets)."""
    setup = str(case["details"].get("setup") or "")
    text = f"{Path(figure).stem.replace('_', ' ')}, case {case['name']}" + (f": {setup}" if setup else "")
    text = " ".join(re.sub(r"[\[\]*_`$\\]", " ", text).split())
    if len(text) > limit:
        text = text[:limit].rsplit(" ", 1)[0] + " …"
    return text


def _anchor(prefix: str) -> str:
    """The anchor MyST gives the heading ``## prefix`` (lower case, spaces and dots to hyphens)."""
    return "".join(ch for ch in prefix.lower().replace(" ", "-") if ch.isalnum() or ch in "-_")


def _machine() -> str:
    import os
    import platform

    python = platform.python_version()
    return f"{platform.machine()}, {os.cpu_count()} cores, Python {python}, numpy {np.__version__}"
