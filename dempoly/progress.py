"""Progress of long work, on a terminal and off it (a log file, CI).

- `Reporter`: progress over a known number of steps. On a terminal, a tqdm bar; off a terminal, one
  line on stderr at a steady interval of wall time (`interval`): the steps done, the simulated time, the
  rate and the estimate of the time left, e.g.
  ``dempoly: h2 base 50: step 120,000 of 400,000 (30 %), t = 0.0931 s simulated, 2,010 steps/s, about
  2.3 min left``. A run shorter than one interval prints nothing.
- `Heartbeat`: work of unknown length (a compile): a line when it starts, one at each interval while it
  runs (how long so far), and one when it ends, with its time.

The interval is `INTERVAL_S`, or the environment's ``DEMPOLY_PROGRESS_INTERVAL`` (s).
"""

from __future__ import annotations

import math
import os
import sys
import threading
import time

from dempoly.errors import InvalidParameterError

__all__ = ["Reporter", "Heartbeat", "interval", "INTERVAL_S"]

# Seconds between two progress lines off a terminal: often enough that a log shows the run is alive
# (and how fast it goes), rarely enough that a day's run writes a few thousand lines.
INTERVAL_S = 30.0


def interval() -> float:
    """Seconds between progress lines: ``DEMPOLY_PROGRESS_INTERVAL`` if set, else `INTERVAL_S`."""
    text = os.environ.get("DEMPOLY_PROGRESS_INTERVAL", "").strip()
    if not text:
        return INTERVAL_S
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise InvalidParameterError(f"DEMPOLY_PROGRESS_INTERVAL = {text!r}: use a number of seconds > 0")
    return value


def _duration(seconds: float) -> str:
    if seconds >= 3600:
        return f"{seconds / 3600:.2g} h"
    if seconds >= 60:
        return f"{seconds / 60:.2g} min"
    return f"{seconds:.0f} s"


class Reporter:
    """Progress over ``total`` steps: a tqdm bar on a terminal, else a line every `interval` seconds.

    Parameters
    ----------
    total : steps expected (the estimate left is taken from it; more may come).
    label : what is running (``"h2 base 50"``, ``"dempoly compiled"``).
    dt : time step in s: the lines give the simulated time (steps × dt from the start) when known.
    terminal : draw a bar (default: whether stderr is a terminal); False: lines even on a terminal (the
        workers of an ensemble, whose bars would draw over each other).
    stream : where lines go (default: stderr).
    unit : what is counted (``"step"``, ``"frame"``).
    """

    def __init__(
        self,
        total: int,
        label: str,
        dt: float | None = None,
        terminal: bool | None = None,
        stream=None,
        unit: str = "step",
    ) -> None:
        self.total, self.label, self.dt, self.unit = int(total), label, dt, unit
        self.stream = sys.stderr if stream is None else stream
        self.done = 0
        self.info: dict = {}
        self.bar = None
        if sys.stderr.isatty() if terminal is None else terminal:
            from tqdm import tqdm

            self.bar = tqdm(total=self.total, unit=unit, desc=label, dynamic_ncols=True, leave=False)
            return
        self.every = interval()
        self.start = self.last = time.perf_counter()

    def update(self, steps: int, **info) -> None:
        """``steps`` more were done; ``info`` (e.g. ``KE="1e-9 J"``) is shown beside them."""
        self.done += int(steps)
        if self.bar is not None:
            self.bar.update(steps)
            if info:
                self.bar.set_postfix(info, refresh=False)
            return
        self.info.update(info)
        now = time.perf_counter()
        if now - self.last >= self.every:
            self.last = now
            print(self.line(now - self.start), file=self.stream, flush=True)

    def line(self, elapsed: float) -> str:
        """The progress line after ``elapsed`` seconds of wall time."""
        share = f" of {self.total:,} ({100 * self.done / self.total:.0f} %)" if self.total else ""
        parts = [f"dempoly: {self.label}: {self.unit} {self.done:,}{share}"]
        if self.dt is not None:
            parts.append(f"t = {self.done * self.dt:.4g} s simulated")
        rate = self.done / elapsed if elapsed > 0 else 0.0
        parts.append(f"{rate:,.0f} {self.unit}s/s" if rate >= 10 else f"{rate:.2g} {self.unit}s/s")
        if rate > 0 and self.total > self.done:
            parts.append(f"about {_duration((self.total - self.done) / rate)} left")
        parts += [f"{k} {v}" for k, v in self.info.items()]
        return ", ".join(parts)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


class Heartbeat:
    """A context for work of unknown length: a line at its start, one per interval, one at its end.

    ``with Heartbeat("compiling the compiled engine", "once, about 30 s"):`` prints
    ``dempoly: compiling the compiled engine once, about 30 s ...``, then ``dempoly: still compiling the
    compiled engine (30 s so far)`` every interval, and ``dempoly: compiling the compiled engine: done in
    61 s``.
    """

    def __init__(self, what: str, note: str = "", stream=None) -> None:
        self.what, self.note = what, note
        self.stream = sys.stderr if stream is None else stream
        self.every = interval()
        self._stop = threading.Event()
        self.seconds = 0.0

    def _say(self, text: str) -> None:
        print(f"dempoly: {text}", file=self.stream, flush=True)

    def _beat(self) -> None:
        while not self._stop.wait(self.every):
            self._say(f"still {self.what} ({time.perf_counter() - self._start:.0f} s so far)")

    def __enter__(self) -> Heartbeat:
        self._start = time.perf_counter()
        self._say(f"{self.what}" + (f" {self.note}" if self.note else "") + " ...")
        self._thread = threading.Thread(target=self._beat, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, kind, error, trace) -> None:
        self._stop.set()
        self._thread.join()
        self.seconds = time.perf_counter() - self._start
        self._say(f"{self.what}: {'done' if kind is None else 'stopped'} in {self.seconds:.0f} s")
