"""The cost model of a run: what a ``dempoly run`` (a scene file) will take, estimated before it starts.

`run_cost` estimates the memory and time of a run from the sizes a scene file asks for, before the
scene is built, and again before the first step from its steps; `dempoly.preflight` replaces the time by
a timed probe of the run itself (`calibrated`). `check_run_cost` refuses a run that cannot fit in memory
or is too long to be meant (above `REFUSE_SECONDS` unless the user confirms it, ``--yes``).

The constants measured on the project's machine (`BYTES_PER_BODY`, `SECONDS_PER_BODY_STEP`,
`SECONDS_PER_BODY_BUILD`), the memory available (`available_memory`) and the limits of announcing and
refusing are shared with the heaps' cost model, `dempoly.heaps.cost`.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Callable
from dataclasses import dataclass

from dempoly.errors import InvalidParameterError

__all__ = [
    "BYTES_PER_BODY",
    "SECONDS_PER_BODY_STEP",
    "SECONDS_PER_BODY_BUILD",
    "SECONDS_PER_STEP",
    "REFUSE_SECONDS",
    "MAX_STEPS",
    "seconds_per_body_step",
    "available_memory",
    "RunCost",
    "run_cost",
    "calibrated",
    "check_run_cost",
    "load_factor",
    "count",
    "format_bytes",
    "format_duration",
]

# Measured on the project's 2-core Xeon: 10⁵ bodies take 0.4 GB, 1.25 s per step and 97 s to build
# (Scene.add_body, suggest_dt, the neighbour list; issue 11); h1 at base 100 (1717 bodies) took 532 s for
# 397 995 steps with the compiled engine on one thread (benchmarks/results/xeon-2core), 7.8e-7 s per body
# and step. Between the two the cost per body and step is interpolated in log N (the large runs leave
# the caches).
BYTES_PER_BODY = 4.0e3
SECONDS_PER_BODY_STEP = ((1717, 7.8e-7), (100_000, 1.25e-5))
SECONDS_PER_BODY_BUILD = 1.0e-3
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
# Bytes of one recorded frame per body (q, speed, ω, pressure, about two contacts:
# `dempoly.formats.frames`) and per wall (its vertices, padded to 8).
FRAME_BYTES_PER_BODY = 200.0
FRAME_BYTES_PER_WALL = 128.0
# `dempoly run` refuses a run estimated above this wall time (s) unless it is confirmed (--yes); a run of
# more steps than float64 counts exactly is refused always (its time could not even be told apart).
REFUSE_SECONDS = 4 * 3600.0
MAX_STEPS = 2**53


def count(n: float) -> str:
    """A count for people: digits grouped (12,345), or 3 significant digits beyond 10¹⁵."""
    return f"{int(n):,}" if n < 1e15 else f"{float(n):.3g}"


def format_bytes(n: float) -> str:
    """A size in B for people: 3 significant digits in kB, MB, GB or TB."""
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n / 1e3:.3g} kB"


def format_duration(seconds: float) -> str:
    """A duration in s for people: 3 significant digits in s, min, h or days."""
    if seconds >= 86400:
        return f"{seconds / 86400:.3g} days"
    if seconds >= 3600:
        return f"{seconds / 3600:.3g} h"
    if seconds >= 60:
        return f"{seconds / 60:.3g} min"
    return f"{seconds:.3g} s"


def seconds_per_body_step(bodies: int) -> float:
    """Wall time (s) per body and step at ``bodies`` bodies: `SECONDS_PER_BODY_STEP`, interpolated."""
    (n0, t0), (n1, t1) = SECONDS_PER_BODY_STEP
    x = min(max((math.log(max(bodies, 1)) - math.log(n0)) / (math.log(n1) - math.log(n0)), 0.0), 1.0)
    return t0 * (t1 / t0) ** x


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
            f"{format_bytes(self.memory_bytes)} of memory and {format_duration(self.seconds)} on this machine"
        )
        if self.seconds_low is not None and self.seconds_high is not None:
            low, high = format_duration(self.seconds_low), format_duration(self.seconds_high)
            spread = (
                f"; {low} with the bodies of the start, {high} with those of the end"
                if self.seconds_high > 1.05 * self.seconds_low
                else ""
            )
            return f"{head} ({self.basis}{spread}; a load that changes changes it)"
        busy = load_factor()
        now = f", {format_duration(self.seconds * busy)} at its present load" if busy > 1.5 else ""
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
            f"this run cannot fit in memory: {cost.describe()}, but {format_bytes(memory)} is available. "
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
            f"{format_duration(REFUSE_SECONDS)}). Use {change}, or pass --yes to run it anyway"
        )
    if announce is not None and (cost.seconds > ANNOUNCE_SECONDS or cost.bodies > ANNOUNCE_BODIES):
        announce(f"dempoly: {cost.describe()}")
