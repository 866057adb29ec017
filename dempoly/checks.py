"""Checks of run arguments, made before any simulation starts, and the cost model of heaps and runs.

What counts as a number is decided here, once, for every module that checks one: `is_number` (a real
number, Python's or numpy's, never a bool or text), `is_finite_number` and `is_whole_number`. Callers
that raise their own error (a scene file's key, a state file's header field) test with these and word
the message for their context; `whole_number`, `real_number` and `scheduler_address` check a value and
raise `InvalidParameterError` naming it; the command line's ``argparse`` converters built on them live
in `dempoly.cli.converters`.

`heap_cost` estimates the bodies, memory and time of a heap run from its size, so that
`check_heap_cost` can print the estimate of a large run first and refuse one that cannot fit in
memory. `run_cost` and `check_run_cost` do the same for ``dempoly run`` (a scene file): before the
scene is built, from the sizes the file asks for, and again before the first step, from the steps; a
run above `REFUSE_SECONDS` is refused unless the user confirms it (``--yes``).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import os
import socket
from collections.abc import Callable
from dataclasses import dataclass
from urllib.parse import urlsplit

from dempoly.errors import InvalidParameterError

__all__ = [
    "is_number",
    "is_finite_number",
    "is_whole_number",
    "whole_number",
    "real_number",
    "HeapCost",
    "heap_cost",
    "available_memory",
    "check_heap_cost",
    "BYTES_PER_BODY",
    "SECONDS_PER_BODY_STEP",
    "seconds_per_body_step",
    "RunCost",
    "run_cost",
    "calibrated",
    "check_run_cost",
    "SECONDS_PER_STEP",
    "REFUSE_SECONDS",
    "MAX_STEPS",
    "scheduler_address",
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
# What a step costs whatever the number of bodies (Python's loop, the neighbour list's checks, the
# engine's call), so small scenes are ruled by it: a 2-body scene took 2.4e-4 s a step with the compiled
# engine on the project's 2-core machine shared with other work (issue 20), and a 1 µm body beside a
# 1 m one, 3.3e8 steps, was reported to take ~10 h there (1.1e-4 s a step).
SECONDS_PER_STEP = 1.2e-4
# Bytes of one recorded frame per body (q, speed, ω, pressure, about two contacts: `dempoly.figures.film`) and
# per wall (its vertices, padded to 8).
FRAME_BYTES_PER_BODY = 200.0
FRAME_BYTES_PER_WALL = 128.0
# `dempoly run` refuses a run estimated above this wall time (s) unless it is confirmed (--yes); a run of
# more steps than float64 counts exactly is refused always (its time could not even be told apart).
REFUSE_SECONDS = 4 * 3600.0
MAX_STEPS = 2**53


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


def count(n: float) -> str:
    """A count for people: digits grouped (12,345), or 3 significant digits beyond 10¹⁵."""
    return f"{int(n):,}" if n < 1e15 else f"{float(n):.3g}"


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


@dataclass(frozen=True)
class RunCost:
    """What a ``dempoly run`` will take, estimated before it starts.

    Attributes
    ----------
    bodies : int, bodies at the end (placed and poured); walls : int.
    steps : int, time steps (0 before the time step is known).
    frames : int, frames recorded.
    memory_bytes : float, peak memory (B): the bodies and walls, and the recorded frames.
    build_seconds : float, building the scene (s); seconds : float, building and running it (s).
    """

    bodies: int
    walls: int
    steps: int
    frames: int
    memory_bytes: float
    build_seconds: float
    seconds: float
    seconds_low: float | None = None
    seconds_high: float | None = None
    basis: str = ""

    def describe(self) -> str:
        """One line: bodies, walls, steps, memory and time, with the range of the time and what it rests
        on (a timed probe of the run's steps here, `calibrated`, or the constants of an idle machine)."""
        steps = f", {count(self.steps)} steps" if self.steps else ""
        head = (
            f"estimate: {count(self.bodies)} bodies and {count(self.walls)} walls{steps}: about "
            f"{_bytes(self.memory_bytes)} of memory and {_duration(self.seconds)} on this machine"
        )
        if self.seconds_low is not None and self.seconds_high is not None:
            low, high = _duration(self.seconds_low), _duration(self.seconds_high)
            spread = (
                f"; {low} with the bodies of the start, {high} with those of the end"
                if self.seconds_high > 1.05 * self.seconds_low
                else ""
            )
            return f"{head} ({self.basis}{spread}; a load that changes changes it)"
        busy = load_factor()
        now = f", {_duration(self.seconds * busy)} at its present load" if busy > 1.5 else ""
        basis = self.basis or "not measured"
        return (f"{head} ({basis}: from the constants of an idle 2-core machine and the compiled engine; "
                f"another engine is slower{now})")  # fmt: skip


def calibrated(cost: RunCost, seconds_per_step: float, bodies_measured: int, basis: str) -> RunCost:
    """``cost`` with its time from a measured step: ``seconds_per_step`` (s, wall, at the present load)
    at ``bodies_measured`` bodies (the scene at t = 0).

    The run's steps cost from ``seconds_per_step`` (all bodies as at t = 0) to ``seconds_per_step`` ×
    the model's ratio of a step at ``cost.bodies`` to one at ``bodies_measured`` (`SECONDS_PER_STEP` +
    N·`seconds_per_body_step`; more than 1 when bodies are poured during the run): those are
    ``seconds_low`` and ``seconds_high``, and ``seconds`` is their mean (the bodies poured at a steady
    rate); the build's estimate is added to each. ``basis`` says how the step was measured.
    """
    n0 = max(int(bodies_measured), 1) + cost.walls
    n1 = max(int(cost.bodies), 1) + cost.walls
    ratio = max(
        1.0,
        (SECONDS_PER_STEP + n1 * seconds_per_body_step(n1))
        / (SECONDS_PER_STEP + n0 * seconds_per_body_step(n0)),
    )
    low = cost.build_seconds + cost.steps * seconds_per_step
    high = cost.build_seconds + cost.steps * seconds_per_step * ratio
    return dataclasses.replace(
        cost, seconds=0.5 * (low + high), seconds_low=low, seconds_high=high, basis=basis
    )


def load_factor() -> float:
    """How many times slower than idle this machine runs one process now: the 1-minute load average per
    core, at least 1 (1 where the load is not known). The estimates' constants stand for a machine
    running little else (`SECONDS_PER_STEP` is nearer the idle figure than the loaded one)."""
    try:
        return max(1.0, os.getloadavg()[0] / (os.cpu_count() or 1))
    except (OSError, AttributeError):
        return 1.0


def run_cost(bodies: int, walls: int, steps: int = 0, frames: int = 0) -> RunCost:
    """Estimate the memory and time of a ``dempoly run`` of ``bodies`` bodies and ``walls`` walls.

    The time is ``steps`` × (`SECONDS_PER_STEP` + N·``seconds_per_body_step(N)``) with N = bodies + walls,
    plus N·`SECONDS_PER_BODY_BUILD` to build; memory N·`BYTES_PER_BODY` plus the frames. The constants
    stand for the project's 2-core machine, idle, and the compiled engine: on a loaded machine or
    another engine a run takes many times longer (20× was seen), which is why `dempoly.preflight`
    times a few steps of the run itself and replaces the time by that measurement (`calibrated`).

    Parameters
    ----------
    bodies, walls : how many (a wall costs about what a body costs to build and to search).
    steps : time steps (0: only the build is estimated).
    frames : frames recorded over the run.
    """
    n = int(bodies) + int(walls)
    build = n * SECONDS_PER_BODY_BUILD
    per_step = SECONDS_PER_STEP + n * seconds_per_body_step(max(n, 1))
    memory = n * BYTES_PER_BODY + frames * (bodies * FRAME_BYTES_PER_BODY + walls * FRAME_BYTES_PER_WALL)
    return RunCost(int(bodies), int(walls), int(steps), int(frames), float(memory), build,
                   build + float(steps) * per_step)  # fmt: skip


def check_run_cost(
    cost: RunCost,
    yes: bool = False,
    memory: float | None = None,
    announce: Callable[[str], None] | None = None,
    change: str = "a smaller scene or a shorter run.duration",
) -> None:
    """Refuse a run that cannot fit in memory, or that is too long to be meant, before it allocates.

    Parameters
    ----------
    cost : from `run_cost`.
    yes : the user confirmed a long run (``--yes``): only memory and `MAX_STEPS` still refuse it.
    memory : bytes available (default: `available_memory`).
    announce : called with the estimate of a run above `ANNOUNCE_SECONDS` or `ANNOUNCE_BODIES`.
    change : what the message advises to change (the scene file's keys).

    Raises
    ------
    InvalidParameterError
        Above `MEMORY_FRACTION` of the memory available, above `MAX_STEPS` steps, or above
        `REFUSE_SECONDS` without ``yes``; the message gives the estimate and what to change.
    """
    memory = available_memory() if memory is None else memory
    if memory is not None and cost.memory_bytes > MEMORY_FRACTION * memory:
        raise InvalidParameterError(
            f"this run cannot fit in memory: {cost.describe()}, but {_bytes(memory)} is available. "
            f"Use {change}"
        )
    if cost.steps > MAX_STEPS:
        raise InvalidParameterError(
            f"this run cannot be run: {cost.describe()}, more steps than float64 counts ({MAX_STEPS:.3g}); "
            f"Use {change}"
        )
    if cost.seconds > REFUSE_SECONDS and not yes:
        raise InvalidParameterError(
            f"this run is too long to start unasked: {cost.describe()} (more than "
            f"{_duration(REFUSE_SECONDS)}). Use {change}, or pass --yes to run it anyway"
        )
    if announce is not None and (cost.seconds > ANNOUNCE_SECONDS or cost.bodies > ANNOUNCE_BODIES):
        announce(f"dempoly: {cost.describe()}")
