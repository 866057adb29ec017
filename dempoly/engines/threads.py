"""How many threads the compiled engine's parallel narrow phase uses: chosen from the work and the clock.

Results never depend on the thread count (each candidate pair's overlap goes to its own slot, the forces
are summed in the reference's order), so the choice is a matter of speed only, and may change from one
compiled call to the next.

A parallel region costs a hand-over to the other threads and a wait for the slowest. On a free 2-core
machine two threads pay from about a thousand bodies (a 1000-body packing: 0.81 ms a step on two, 1.18
ms on one); on a machine whose other core is busy they lose at every size, because the second thread
waits for a core: measured with `benchmarks.threads` on this project's 2-core machine, loaded by other
builds, one thread was 1.3× (1717 bodies) to 240× (9 bodies) faster than two, a parallel region there
costing ~1 ms (``benchmarks/results/threads-*.md``). No fixed size can be right on both machines, so
the default policy (``threads=None``) is:

- below `PARALLEL_MIN_CANDIDATES` candidate pairs, one thread (no parallel region at all);
- above, every core is tried against one thread in short probes (`PROBE_STEPS` steps), and the faster
  per step and candidate pair, by the median of its last few calls, runs the long calls; the probes are
  repeated every `PROBE_EVERY` calls, so that a change in the machine's load is followed. The load is
  the machine's, not one engine's: the policies of a process share what they measured, so that a
  simulation that makes a new engine at every `add_body` (a poured heap) does not probe again each time.

A probe costs at most `PROBE_STEPS` steps at the slower count every `PROBE_EVERY` calls, so the default
is never slower than one thread by more than that share (a few per cent). An explicit thread count
(``threads=2``, ``DEMPOLY_THREADS``) is used as given, always.
"""

from __future__ import annotations

import os
import statistics
from collections import deque

import numba

from dempoly.checks import is_whole_number
from dempoly.errors import InvalidParameterError

__all__ = ["PARALLEL_MIN_CANDIDATES", "PROBE_EVERY", "PROBE_STEPS", "ThreadPolicy", "most_threads"]

# Candidate pairs below which the narrow phase runs on one thread whatever the machine: on a free
# machine a second thread starts to pay at about a thousand bodies (~3000 candidate pairs in a
# packing); below, the hand-over costs more than the half of the work it takes.
PARALLEL_MIN_CANDIDATES = 2000
# Steps of a probe at the other thread count, and calls between probes.
PROBE_STEPS = 20
PROBE_EVERY = 50
# Calls whose seconds per step and candidate pair are remembered for each thread count (their median
# decides), and the process's shared memory of them, by the largest thread count.
_MEMORY = 5
_SHARED: dict[int, dict] = {}


def most_threads(threads: int | None) -> tuple[int, bool]:
    """The largest thread count allowed, and whether it was asked for explicitly.

    ``None`` takes ``DEMPOLY_THREADS`` from the environment (explicit), else numba's default (one per
    core, or ``NUMBA_NUM_THREADS``; chosen by the policy).
    """
    explicit = threads is not None
    if threads is None:
        text = os.environ.get("DEMPOLY_THREADS", "").strip()
        if text and not (text.isdigit() and int(text) >= 1):  # 0 is not "all cores": unset it for that
            raise InvalidParameterError(f"DEMPOLY_THREADS = {text!r}: use a whole number of threads >= 1")
        explicit = bool(text)
        threads = int(text or 0) or numba.config.NUMBA_NUM_THREADS
    if not is_whole_number(threads) or not (1 <= threads <= numba.config.NUMBA_NUM_THREADS):
        raise InvalidParameterError(
            f"threads = {threads!r}: use a whole number from 1 to {numba.config.NUMBA_NUM_THREADS} "
            "(NUMBA_NUM_THREADS, the cores numba may use)"
        )
    return int(threads), explicit


class ThreadPolicy:
    """The thread count of each compiled call (see the module docstring).

    Parameters
    ----------
    threads : int or None
        An explicit count (always used), or None: the policy chooses between 1 and every core.
    """

    def __init__(self, threads: int | None = None, memory: dict | None = None) -> None:
        self.most, self.explicit = most_threads(threads)
        # what was measured: the process's shared memory (see the module docstring), or one's own
        memory = _SHARED.setdefault(self.most, {}) if memory is None else memory
        if not memory:
            memory.update(
                {"seconds": {1: deque(maxlen=_MEMORY), self.most: deque(maxlen=_MEMORY)}, "calls": 0}
            )
        self._memory = memory
        self._seconds: dict[int, deque] = memory["seconds"]
        self._work = 0  # candidate pairs of the call `plan` chose the count of by the clock (0: none)

    def for_work(self, candidates: int) -> int:
        """The thread count for one force evaluation of ``candidates`` candidate pairs (no probing)."""
        if self.explicit or self.most == 1:
            return self.most
        if candidates < PARALLEL_MIN_CANDIDATES:
            return 1
        return self._faster()

    def plan(self, candidates: int, steps: int) -> tuple[int, int]:
        """``(threads, steps)`` for the next compiled call of up to ``steps`` steps.

        A probe of the other count runs fewer steps (`PROBE_STEPS`); the caller reports every call's time
        with `record`.
        """
        threads = self.for_work(candidates)
        self._work = 0
        if self.explicit or self.most == 1 or candidates < PARALLEL_MIN_CANDIDATES:
            return threads, steps
        self._work = candidates
        self._memory["calls"] += 1
        calls = self._memory["calls"]
        for count, seconds in self._seconds.items():
            if len(seconds) < 2 or calls % PROBE_EVERY == 0 and count != threads:
                return count, min(steps, PROBE_STEPS)
        return threads, steps

    def record(self, threads: int, seconds: float, steps: int) -> None:
        """The wall-clock ``seconds`` a call of ``steps`` steps took on ``threads`` threads (the call
        `plan` planned last)."""
        if steps > 0 and self._work > 0 and threads in self._seconds:
            self._seconds[threads].append(seconds / (steps * self._work))

    def _faster(self) -> int:
        one, many = (self._seconds[k] for k in (1, self.most))
        if len(one) < 2 or len(many) < 2:
            return 1
        return self.most if statistics.median(many) < statistics.median(one) else 1
