"""The validation report: every case records setup, theory, measurement, tolerance and verdict.

``python -m pytest validation`` runs the quick mode; ``--full`` the publication-grade one. Every run
writes ``report.json``, ``report.md`` and the figures (PNG) to ``validation-report/`` (or
``--report-dir DIR``). A case is written like a lab protocol::

    def test_flat_contact_time(report, mode):
        with report.case("contact_time.flat", setup="two squares face on ...",
                         theory="t_c = pi / omega_d, independent of v") as case:
            ...
            case.record(measured=t_c, expected=t_theory, tolerance=0.005,
                        passed=abs(t_c / t_theory - 1) < 0.005, details={"v": speeds})
            case.figure(fig, "contact_time")
        assert case.passed, case.summary

A case whose body raises is recorded as failed, with the error, and the error propagates; a case
that records ``passed=False`` fails its test through the assertion. Either way it is in the report.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from dempoly.testing.report import Report


def pytest_addoption(parser):
    group = parser.getgroup("dempoly validation")
    group.addoption("--full", action="store_true", help="publication-grade validation (slow)")
    group.addoption("--report-dir", default="validation-report", help="where the report is written")


@pytest.fixture(scope="session")
def mode(request) -> str:
    """``"quick"`` or ``"full"``."""
    return "full" if request.config.getoption("--full") else "quick"


@pytest.fixture(scope="session")
def report(request, mode) -> Report:
    """The session's report (see the module docstring)."""
    directory = Path(request.config.getoption("--report-dir"))
    if not directory.is_absolute():
        directory = Path(request.config.rootpath) / directory
    return Report(directory, mode)
