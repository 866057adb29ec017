"""Observers and progress, in one place: who is called after which step of a run, and the progress bar.

An observer is a callable ``fn(sim)`` with an interval ``every`` (steps), called after every step whose
number is a multiple of it, as ASE attaches observers to its dynamics. `Watch` holds one run's
observers and progress bar (`dempoly.progress.Reporter`): `Watch.chunk` says how many steps may go
before the next of them is due (the compiled engine runs that many in one call), `Watch.after` calls
the ones due.
"""

from __future__ import annotations

from collections.abc import Callable

from dempoly.checks import is_whole_number
from dempoly.errors import InvalidParameterError
from dempoly.progress import Reporter

__all__ = ["Observer", "Watch", "checked_observers"]

Observer = Callable[[object], object]

# steps between updates of the progress bar
PROGRESS_EVERY = 100


def checked_observers(observers: object) -> list[tuple[Observer, int]]:
    """``observers`` as a list of (callable, every >= 1), or InvalidParameterError before any step."""
    if observers is None:
        return []
    if not isinstance(observers, list | tuple):
        raise InvalidParameterError(f"observers must be a list of (callable, every) pairs, got {observers!r}")
    out = []
    for k, item in enumerate(observers):
        if not isinstance(item, list | tuple) or len(item) != 2:
            raise InvalidParameterError(f"observer {k} must be a pair (callable, every), got {item!r}")
        fn, every = item
        if not callable(fn):
            raise InvalidParameterError(f"observer {k}: {fn!r} is not callable")
        if not is_whole_number(every, integral_floats=True) or every < 1:
            raise InvalidParameterError(
                f"observer {k}: every must be a whole number of steps >= 1, got {every!r}"
            )
        out.append((fn, int(every)))
    return out


class Watch:
    """The observers and the progress bar of one run of ``steps`` steps.

    Parameters
    ----------
    observers : list of (callable, every)
        Checked already (`checked_observers`).
    steps : int
        The run's length.
    progress : bool or None
        A bar (True), none (False), or one for runs over 1000 steps (None): a tqdm bar on a terminal, a
        line every 30 s off one.
    desc : str
        The bar's label; ``dt`` (s) lets it show simulated time.
    """

    def __init__(
        self, observers: list[tuple[Observer, int]], steps: int, progress: bool | None, desc: str, dt: float
    ) -> None:
        if progress is not None and not isinstance(progress, bool):
            raise InvalidParameterError(f"progress must be True, False or None, got {progress!r}")
        self.observers = observers
        self.bar = None
        if progress or (progress is None and steps > 1000):
            self.bar = Reporter(int(steps), desc, dt=dt, terminal=progress or None)

    def chunk(self, step: int, remaining: int) -> int:
        """Steps from ``step`` up to the next one at which an observer or the bar is due (≤ remaining)."""
        chunk = remaining
        for _, every in self.observers:
            chunk = min(chunk, every - step % every)
        if self.bar is not None:
            chunk = min(chunk, PROGRESS_EVERY - step % PROGRESS_EVERY)
        return chunk

    def after(self, sim, step: int, chunk: int) -> None:
        """Call the observers due after ``step`` (``fn(sim)``) and advance the bar by ``chunk`` steps."""
        for fn, every in self.observers:
            if step % every == 0:
                fn(sim)
        if self.bar is not None:
            self.bar.update(chunk)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
