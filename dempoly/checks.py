"""Checks of run arguments, made before any simulation starts.

What counts as a number is decided here, once, for every module that checks one: `is_number` (a real
number, Python's or numpy's, never a bool or text), `is_finite_number` and `is_whole_number`. Callers
that raise their own error (a scene file's key, a state file's header field) test with these and word
the message for their context; `whole_number`, `real_number` and `scheduler_address` check a value and
raise `InvalidParameterError` naming it; the command line's ``argparse`` converters built on them live
in `dempoly.cli.converters`.

The cost models that lived here have homes of their own: the heaps' (`HeapCost`, `heap_cost`,
`check_heap_cost`, `heap_bodies`) in `dempoly.heaps.cost`, a scene run's (`RunCost`, `run_cost`,
`check_run_cost`, `calibrated`, the measured constants) in `dempoly.run_cost`. Their names still import
from here, for code written against this module.
"""

from __future__ import annotations

import math
import numbers
import socket
from urllib.parse import urlsplit

from dempoly.errors import InvalidParameterError

# the run's cost model, re-exported under its old path (it imports only the errors: no circle)
from dempoly.run_cost import (  # noqa: F401
    ANNOUNCE_BODIES,
    ANNOUNCE_SECONDS,
    BYTES_PER_BODY,
    FRAME_BYTES_PER_BODY,
    FRAME_BYTES_PER_WALL,
    MAX_STEPS,
    MEMORY_FRACTION,
    REFUSE_SECONDS,
    SECONDS_PER_BODY_BUILD,
    SECONDS_PER_BODY_STEP,
    SECONDS_PER_STEP,
    RunCost,
    available_memory,
    calibrated,
    check_run_cost,
    count,
    load_factor,
    run_cost,
    seconds_per_body_step,
)

__all__ = [
    "is_number",
    "is_finite_number",
    "is_whole_number",
    "whole_number",
    "real_number",
    "scheduler_address",
]


def is_number(value: object) -> bool:
    """True for a real number: Python's or numpy's (np.float32, np.int64), never a bool or text.

    A bool is an int to Python, but ``True`` given for a count or a length is a mistake, not 1; numpy's
    ``np.bool_`` is not a `numbers.Real`, so it is refused too.
    """
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def is_finite_number(value: object) -> bool:
    """True for a real number (`is_number`) that is neither infinite nor NaN."""
    return is_number(value) and math.isfinite(value)


def is_whole_number(value: object, integral_floats: bool = False) -> bool:
    """True for an integer, Python's or numpy's, never a bool or text.

    With ``integral_floats``, also a finite real number of whole value (``3.0``): what a count such as
    a number of steps may be given as when it comes out of arithmetic.
    """
    if isinstance(value, numbers.Integral) and not isinstance(value, bool):
        return True
    return integral_floats and is_finite_number(value) and int(value) == value


def whole_number(name: str, value: object, minimum: int | None = None, maximum: int | None = None) -> int:
    """``value`` as an int, refusing text that is not a whole number, bools, and values out of range.

    Text (a command-line argument) is read as a whole number; otherwise `is_whole_number` decides.
    Raises InvalidParameterError naming ``name``, the value, and the range.
    """
    number = value
    if isinstance(value, str):
        try:
            number = int(value.strip())
        except ValueError:
            number = None
    ok = is_whole_number(number)
    if not ok or (minimum is not None and number < minimum) or (maximum is not None and number > maximum):
        low = "" if minimum is None else f" >= {minimum}"
        high = "" if maximum is None else f" <= {maximum}"
        joint = " and" if low and high else ""
        raise InvalidParameterError(f"{name} must be a whole number{low}{joint}{high}, got {value!r}")
    return int(number)


def real_number(
    name: str, value: object, minimum: float | None = None, strict: bool = False, maximum: float | None = None
) -> float:
    """``value`` as a finite float ≥ ``minimum`` (> with ``strict``) and ≤ ``maximum``.

    Text (a command-line argument) is read as a number; otherwise `is_finite_number` decides.
    Raises InvalidParameterError naming ``name``, the value, and the range.
    """
    number = value
    if isinstance(value, str):
        try:
            number = float(value.strip())
        except ValueError:
            number = None
    ok = is_finite_number(number)
    if ok and minimum is not None:
        ok = number > minimum if strict else number >= minimum
    if ok and maximum is not None:
        ok = number <= maximum
    if not ok:
        low = "" if minimum is None else f" {'>' if strict else '>='} {minimum:g}"
        high = "" if maximum is None else f" <= {maximum:g}"
        raise InvalidParameterError(f"{name} must be a finite number{low}{high}, got {value!r}")
    return float(number)


# Seconds to wait for a dask scheduler to answer a connection before the command gives up on it (dask's
# own client waits 30 s, and only after the heaps' set-up).
SCHEDULER_TIMEOUT_S = 3.0


def scheduler_address(address: object, timeout: float = SCHEDULER_TIMEOUT_S) -> str:
    """``address`` of a dask scheduler (``tcp://host:port`` or ``host:port``), checked to answer now.

    Raises InvalidParameterError when it is malformed or nothing listens there within ``timeout`` s.
    """
    text = str(address).strip()
    parts = urlsplit(text if "://" in text else f"tcp://{text}")
    try:
        host, port = parts.hostname, parts.port
    except ValueError:
        host = port = None
    if parts.scheme not in ("tcp", "tls") or not host or port is None:
        raise InvalidParameterError(
            f"dask scheduler {text!r}: give the address of a running dask scheduler, tcp://HOST:PORT"
        )
    try:
        socket.create_connection((host, port), timeout=timeout).close()
    except OSError as error:
        raise InvalidParameterError(
            f"dask scheduler {text!r}: nothing answers there within {timeout:g} s "
            f"({error.strerror or error}): start one (dask scheduler) or leave --scheduler out for a "
            "local one"
        ) from None
    return text


# The heaps' cost model under its old path. Looked up when asked for, not imported with this module:
# the heaps (and the layers below them) import the number checks here: an import back would be a circle.
_HEAP_COST = ("HeapCost", "heap_cost", "check_heap_cost", "heap_bodies", "POURED_PER_BASE2")


def __getattr__(name: str):
    if name in _HEAP_COST:
        from dempoly.heaps import cost

        return getattr(cost, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
