"""Checks of command-line and run arguments, made before any simulation starts.

Each ``*_arg`` function builds an ``argparse`` ``type=`` converter: a bad value ends the command at
parse time with ``dempoly: error: argument --seed: …`` (exit status 2) rather than a traceback from
deep inside a run, possibly after other heaps were already computed. The same checks are available
to code as plain functions (`whole_number`, `real_number`) raising `InvalidParameterError`.

`heap_cost` estimates the bodies, memory and time of a heap run from its size, so that
`check_heap_cost` can print the estimate of a large run first and refuse one that cannot fit in
memory.
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable
from dataclasses import dataclass

from dempoly.errors import InvalidParameterError

__all__ = [
    "whole_number",
    "real_number",
    "whole_number_arg",
    "real_number_arg",
    "HeapCost",
    "heap_cost",
    "available_memory",
    "check_heap_cost",
    "BYTES_PER_BODY",
    "SECONDS_PER_BODY_STEP",
    "seconds_per_body_step",
]

# Measured on the project's 2-core Xeon: 10⁵ bodies take 0.4 GB, 1.25 s per step and 97 s to build
# (Scene.add_body, suggest_dt, the neighbour list; issue 11); h1 at base 100 (1717 bodies) took 532 s for
# 397 995 steps with the compiled engine on one thread (benchmarks/results/xeon-2core), 7.8e-7 s per body
# and step. Between the two the cost per body and step is interpolated in log N (the large runs leave
# the caches).
BYTES_PER_BODY = 4.0e3
SECONDS_PER_BODY_STEP = ((1717, 7.8e-7), (100_000, 1.25e-5))
SECONDS_PER_BODY_BUILD = 1.0e-3
# Particles h2/h3 pour until their lowest layer holds `base`, per base²: measured at base 100 (issue 9),
# h2 1751 and 2051, h3 more than 1719 (its lowest layer then 98), and about 0.2 at base 30.
POURED_PER_BASE2 = 0.2
# Runs above either are announced with their estimate before they start.
ANNOUNCE_BODIES = 20_000
ANNOUNCE_SECONDS = 1800.0
# A run may use at most this fraction of the memory available now (the rest: the OS, other work).
MEMORY_FRACTION = 0.8


def whole_number(name: str, value: object, minimum: int | None = None, maximum: int | None = None) -> int:
    """``value`` as an int, refusing text that is not a whole number, bools, and values out of range.

    Raises InvalidParameterError naming ``name``, the value, and the range.
    """
    number = value
    if isinstance(value, str):
        try:
            number = int(value.strip())
        except ValueError:
            number = None
    ok = isinstance(number, int) and not isinstance(number, bool)
    if not ok or (minimum is not None and number < minimum) or (maximum is not None and number > maximum):
        low = "" if minimum is None else f" >= {minimum}"
        high = "" if maximum is None else f" <= {maximum}"
        joint = " and" if low and high else ""
        raise InvalidParameterError(f"{name} must be a whole number{low}{joint}{high}, got {value!r}")
    return number


def real_number(
    name: str, value: object, minimum: float | None = None, strict: bool = False, maximum: float | None = None
) -> float:
    """``value`` as a finite float ≥ ``minimum`` (> with ``strict``) and ≤ ``maximum``.

    Raises InvalidParameterError naming ``name``, the value, and the range.
    """
    number = value
    if isinstance(value, str):
        try:
            number = float(value.strip())
        except ValueError:
            number = None
    ok = isinstance(number, int | float) and not isinstance(number, bool) and math.isfinite(number)
    if ok and minimum is not None:
        ok = number > minimum if strict else number >= minimum
    if ok and maximum is not None:
        ok = number <= maximum
    if not ok:
        low = "" if minimum is None else f" {'>' if strict else '>='} {minimum:g}"
        high = "" if maximum is None else f" <= {maximum:g}"
        raise InvalidParameterError(f"{name} must be a finite number{low}{high}, got {value!r}")
    return float(number)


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


@dataclass(frozen=True)
class HeapCost:
    """What a heap run will take, estimated before it starts.

    Attributes
    ----------
    bodies : int, at most this many bodies (particles and floor) per heap.
    heaps : int, heaps computed; ``workers`` of them at a time.
    memory_bytes : float, peak memory of the heaps running at once (B).
    seconds : float, wall time of the whole command on one thread per heap (s).
    steps : int, time steps of the longest heap (pouring plus the relaxation cap).
    """

    kinds: tuple[str, ...]
    base: int
    bodies: int
    heaps: int
    workers: int
    memory_bytes: float
    seconds: float
    steps: int

    def describe(self) -> str:
        """One line: bodies, steps, memory and time."""
        return (
            f"estimate: up to {self.bodies:,} bodies and {self.steps:,} steps per heap, {self.heaps} heap(s) "
            f"({self.workers} at a time): about {_bytes(self.memory_bytes)} of memory and "
            f"{_duration(self.seconds)}"
        )


def _bytes(n: float) -> str:
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n / 1e3:.3g} kB"


def _duration(seconds: float) -> str:
    if seconds >= 86400:
        return f"{seconds / 86400:.3g} days"
    if seconds >= 3600:
        return f"{seconds / 3600:.3g} h"
    if seconds >= 60:
        return f"{seconds / 60:.3g} min"
    return f"{seconds:.3g} s"


def heap_bodies(kind: str, base: int) -> int:
    """At most how many bodies a heap of ``base`` particles has.

    h1: the lattice rows base, base − 3, …, ≥ 1 (`dempoly.heaps.h1_positions`); h2 and h3 are poured
    until the base is reached, with a cap of base²/2 particles (`dempoly.heaps`), plus h2's rough floor
    of fixed particles 3·base wide.
    """
    if kind == "h1":
        rows = (base + 2) // 3  # base, base - 3, ..., down to 1..3
        return rows * base - 3 * rows * (rows - 1) // 2
    poured = math.ceil(base * base / 6 * 3)
    return poured + (2 * math.ceil(1.5 * base) + 1 if kind == "h2" else 0)


def seconds_per_body_step(bodies: int) -> float:
    """Wall time (s) per body and step at ``bodies`` bodies: `SECONDS_PER_BODY_STEP`, interpolated."""
    (n0, t0), (n1, t1) = SECONDS_PER_BODY_STEP
    x = min(max((math.log(max(bodies, 1)) - math.log(n0)) / (math.log(n1) - math.log(n0)), 0.0), 1.0)
    return t0 * (t1 / t0) ** x


def heap_cost(
    kinds: list[str],
    base: int,
    dt: float,
    relax_time: float,
    workers: int = 1,
    pour_interval: float | None = None,
) -> HeapCost:
    """Estimate the bodies, memory and time of building ``kinds`` (one entry per heap) at ``base``.

    Parameters
    ----------
    kinds : heap kinds, one per heap to build (``["h1", "h2", "h2", "h3", "h3"]`` for ``all``).
    base : particles in the lowest layer.
    dt : time step in s; ``relax_time`` the relaxation cap in s.
    workers : heaps built at once.
    pour_interval : simulated time between two drops of h2, h3 in s (`HeapParams.pour_interval`);
        needed when ``kinds`` has h2 or h3.

    Notes
    -----
    h2 and h3 pour about `POURED_PER_BASE2`·base² particles, one per ``pour_interval``; while they
    pour, the heap holds half of them on average. The constants (`BYTES_PER_BODY`,
    `SECONDS_PER_BODY_STEP`, `SECONDS_PER_BODY_BUILD`, `POURED_PER_BASE2`) were measured on the
    project's machine; the estimate is for planning, within a factor of two. Memory counts a poured
    heap at its cap of particles (`heap_bodies`), an upper bound.
    """
    if pour_interval is None and set(kinds) - {"h1"}:
        raise InvalidParameterError("heap_cost of h2 or h3 needs pour_interval (HeapParams.pour_interval)")
    relax_steps = math.ceil(relax_time / dt)
    seconds, steps = [], []
    for kind in kinds:
        if kind == "h1":
            n = heap_bodies(kind, base)
            body_steps, kind_steps = n * relax_steps, relax_steps
        else:
            poured = math.ceil(POURED_PER_BASE2 * base * base)
            floor = heap_bodies(kind, base) - heap_bodies("h3", base)  # h2's fixed floor particles
            n = floor + poured
            pour_steps = math.ceil(poured * pour_interval / dt)
            body_steps = (floor + poured / 2) * pour_steps + n * relax_steps
            kind_steps = pour_steps + relax_steps
        seconds.append(body_steps * seconds_per_body_step(n) + n * SECONDS_PER_BODY_BUILD)
        steps.append(kind_steps)
    at_once = max(1, min(workers, len(kinds)))
    return HeapCost(
        kinds=tuple(kinds),
        base=int(base),
        bodies=max(heap_bodies(k, base) for k in kinds),
        heaps=len(kinds),
        workers=at_once,
        memory_bytes=_memory(kinds, base, at_once),
        seconds=float(sum(seconds) / at_once),
        steps=max(steps),
    )


def _memory(kinds, base: int, at_once: int) -> float:
    """Bytes of the ``at_once`` largest heaps of ``kinds`` at ``base``, built at the same time."""
    bodies = sorted((heap_bodies(k, base) for k in kinds), reverse=True)
    return float(sum(bodies[:at_once]) * BYTES_PER_BODY)


def available_memory() -> float | None:
    """Bytes of memory available now (Linux's MemAvailable, else the physical memory), or None."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return None


def check_heap_cost(
    cost: HeapCost, memory: float | None = None, announce: Callable[[str], None] = print
) -> None:
    """Announce a large run's estimate, and refuse one that cannot fit in memory.

    Parameters
    ----------
    cost : from `heap_cost`.
    memory : bytes available (default: `available_memory`).
    announce : called with the estimate for runs above `ANNOUNCE_BODIES` bodies or `ANNOUNCE_SECONDS`.

    Raises
    ------
    InvalidParameterError
        If the estimate exceeds `MEMORY_FRACTION` of the memory available; the message gives the largest
        base that fits.
    """
    memory = available_memory() if memory is None else memory
    if memory is not None and cost.memory_bytes > MEMORY_FRACTION * memory:
        # bodies ∝ base²: start from the square root of the memory ratio, then step to the exact bound
        limit = MEMORY_FRACTION * memory
        fits = int(cost.base * math.sqrt(limit / cost.memory_bytes)) + 2
        while fits > 1 and _memory(cost.kinds, fits, cost.workers) > limit:
            fits -= 1
        raise InvalidParameterError(
            f"this run cannot fit in memory: {cost.describe()}, but {_bytes(memory)} is available. Use "
            f"--base {fits} or less (memory grows as base²), fewer --workers, or a machine with more memory"
        )
    if cost.bodies > ANNOUNCE_BODIES or cost.seconds > ANNOUNCE_SECONDS:
        announce(f"dempoly: {cost.describe()}")
