"""The cost model of the heaps: the bodies, memory and time of building heaps, estimated before they start.

`heap_cost` estimates a heap command's bodies, memory and time from its size, so that `check_heap_cost`
can print the estimate of a large run first and refuse one that cannot fit in memory (``dempoly heap``,
``dempoly paper``). It stands on the constants measured on the project's machine and the memory
available, shared with the cost model of a scene run (`dempoly.run_cost`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from dempoly.errors import InvalidParameterError
from dempoly.run_cost import (
    ANNOUNCE_BODIES,
    ANNOUNCE_SECONDS,
    BYTES_PER_BODY,
    MEMORY_FRACTION,
    SECONDS_PER_BODY_BUILD,
    available_memory,
    format_bytes,
    format_duration,
    seconds_per_body_step,
)

__all__ = ["HeapCost", "heap_cost", "heap_bodies", "check_heap_cost", "POURED_PER_BASE2"]

# Particles h2/h3 pour until their lowest layer holds `base`, per base²: measured at base 100 (issue 9),
# h2 1751 and 2051, h3 more than 1719 (its lowest layer then 98), and about 0.2 at base 30.
POURED_PER_BASE2 = 0.2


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
            f"({self.workers} at a time): about {format_bytes(self.memory_bytes)} of memory and "
            f"{format_duration(self.seconds)}"
        )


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
            f"this run cannot fit in memory: {cost.describe()}, but {format_bytes(memory)} is available. Use "
            f"--base {fits} or less (memory grows as base²), fewer --workers, or a machine with more memory"
        )
    if cost.bodies > ANNOUNCE_BODIES or cost.seconds > ANNOUNCE_SECONDS:
        announce(f"dempoly: {cost.describe()}")
