"""Timing helpers and the description of the machine a benchmark ran on."""

from __future__ import annotations

import os
import platform
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from importlib import metadata
from pathlib import Path

import numpy as np

__all__ = ["Timing", "measure", "machine", "ratio"]


class Timing(dict):
    """Wall and CPU seconds per call of each repeat, and their medians and spread (a JSON-able dict)."""

    @classmethod
    def of(cls, wall: list[float], cpu: list[float], calls: int, **extra) -> Timing:
        w, c = np.asarray(wall) / calls, np.asarray(cpu) / calls
        return cls(
            median_s=float(np.median(w)),
            min_s=float(np.min(w)),
            max_s=float(np.max(w)),
            # half the interquartile range relative to the median: the noise of the repeats
            spread=float((np.percentile(w, 75) - np.percentile(w, 25)) / (2 * np.median(w))),
            cpu_median_s=float(np.median(c)),
            repeats_s=[float(x) for x in w],
            cpu_repeats_s=[float(x) for x in c],
            calls_per_repeat=int(calls),
            **extra,
        )


def measure(
    fn: Callable[[], object], repeats: int, calls: int = 1, setup: Callable[[], object] | None = None
) -> Timing:
    """Time ``calls`` calls of ``fn`` per repeat, ``repeats`` times (``setup`` before each repeat)."""
    wall, cpu = [], []
    for _ in range(repeats):
        if setup is not None:
            setup()
        w0, c0 = time.perf_counter(), time.process_time()
        for _ in range(calls):
            fn()
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    return Timing.of(wall, cpu, calls)


def ratio(slow: Timing, fast: Timing) -> dict:
    """Median and range of slow/fast, repeat by repeat (the two measured alternately in one run).

    ``cpu_median``: the same from the process's CPU time, which other processes on the machine do not
    inflate (wall time does, whenever this process waits for a core).
    """
    r = np.asarray(slow["repeats_s"]) / np.asarray(fast["repeats_s"])
    c = np.asarray(slow["cpu_repeats_s"]) / np.maximum(np.asarray(fast["cpu_repeats_s"]), 1e-12)
    return {
        "median": float(np.median(r)),
        "min": float(np.min(r)),
        "max": float(np.max(r)),
        "cpu_median": float(np.median(c)),
    }


def _version(name: str) -> str | None:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _git_commit() -> str | None:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
            cwd=Path(__file__).parent,
        )
        return out.stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


def machine(name: str | None = None) -> dict:
    """Machine, CPU, load, Python and package versions, the git commit."""
    import dempoly

    numba_cpu = None
    try:
        import numba  # noqa: F401
        from numba.core import config

        numba_cpu = (
            getattr(config, "CPU_NAME", None) or __import__("llvmlite.binding").binding.get_host_cpu_name()
        )
    except Exception:  # noqa: BLE001 - a description, never fatal
        pass
    return {
        "name": name or socket.gethostname(),
        "cpu": _cpu_model(),
        "cpus": os.cpu_count(),
        "numba_cpu_target": numba_cpu,
        "platform": platform.platform(),
        "python": sys.version.split()[0],
        "load_average_at_start": list(os.getloadavg()),
        "versions": {
            "dempoly": dempoly.__version__,
            **{
                p: _version(p)
                for p in ("numpy", "scipy", "numba", "llvmlite", "shapely", "pymunk", "matplotlib")
            },
        },
        "git_commit": _git_commit(),
        "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
