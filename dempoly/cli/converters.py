"""The command line's argument converters: ``argparse`` ``type=`` functions built on `dempoly.checks`.

Each ``*_arg`` function builds a converter: a bad value ends the command at parse time with
``dempoly: error: argument --seed: …`` (exit status 2) rather than a traceback from deep inside a run,
possibly after other heaps were already computed. The same checks are available to code as plain
functions (`dempoly.checks.whole_number`, `dempoly.checks.real_number`) raising `InvalidParameterError`.
`in_cli_words` turns the Python API's advice in an error message into the flag or key a command's user
changes.
"""

from __future__ import annotations

import argparse
import re
from collections.abc import Callable

from dempoly.checks import real_number, scheduler_address, whole_number
from dempoly.errors import InvalidParameterError

__all__ = ["whole_number_arg", "real_number_arg", "scheduler_arg", "in_cli_words"]


def _as_arg(check: Callable[[str], object], what: str) -> Callable[[str], object]:
    def convert(text: str) -> object:
        try:
            return check(text)
        except InvalidParameterError as e:
            # argparse prints "argument --seed: <this>"
            raise argparse.ArgumentTypeError(str(e)) from None

    convert.__name__ = what  # argparse names the type in some messages
    return convert


def whole_number_arg(name: str, minimum: int | None = None, maximum: int | None = None):
    """An argparse ``type=`` for a whole number in [minimum, maximum]."""
    return _as_arg(lambda text: whole_number(name, text, minimum, maximum), "whole number")


def real_number_arg(
    name: str, minimum: float | None = None, strict: bool = False, maximum: float | None = None
):
    """An argparse ``type=`` for a finite number ≥ ``minimum`` (> with ``strict``) and ≤ ``maximum``."""
    return _as_arg(lambda text: real_number(name, text, minimum, strict, maximum), "number")


# The advice of dempoly's Python API (`Simulation`'s messages) that a command-line user cannot act on, as
# (pattern, replacement with {dt} for the flag or key of the time step).
_PYTHON_ADVICE = (
    (r"(?:dempoly\.)?suggest_dt\(scene\) = ", "{dt} = "),
    (r"suggest_dt gives", "the suggested step is"),
    (r"; pass dt_check='ignore' to run anyway", ""),
    (r", or raise max_overlap_fraction", ""),
    (r"\bReduce dt\b", "Reduce {dt}"),
)


def in_cli_words(message: str, dt: str = "--dt") -> str:
    """``message`` with the Python API's advice (``suggest_dt(scene)``, ``dt_check='ignore'``,
    ``max_overlap_fraction``) turned into what a command's user changes: ``dt``, the flag or the scene
    file's key of the time step."""
    for pattern, replacement in _PYTHON_ADVICE:
        message = re.sub(pattern, replacement.format(dt=dt), message)
    return message


scheduler_arg = _as_arg(scheduler_address, "address")
