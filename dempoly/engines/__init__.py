"""Engines: how a step's contacts are found and summed. Picked by name from a registry.

Every engine computes the same physics (the functions of `dempoly.contact`); they differ only
in how they loop and clip. A new engine registers itself with `register_engine` and is then
available to `Simulation(engine=...)` without touching the simulation.

- ``"reference"``: a plain Python loop over pairs, the readable twin of the others;
- ``"numpy"``: all pairs at once on arrays;
- ``"compiled"``: the reference loop compiled with numba (needs numba; listed in `UNAVAILABLE` with
  the reason when numba cannot be imported).

`fastest_engine` names the fastest engine available here, the default of `Simulation`.
"""

from __future__ import annotations

from dempoly.engines.base import ENGINES, Engine, Evaluation, get_engine, register_engine
from dempoly.engines.numpy_engine import NumpyEngine
from dempoly.engines.reference import ReferenceEngine

__all__ = [
    "ENGINES",
    "ENGINE_NAMES",
    "UNAVAILABLE",
    "Engine",
    "Evaluation",
    "fastest_engine",
    "get_engine",
    "register_engine",
    "ReferenceEngine",
    "NumpyEngine",
]

# The engines dempoly ships, slowest first: the one list the command line offers (`ENGINES` holds those
# registered here; "compiled" is missing from it without numba, and `UNAVAILABLE` says why).
ENGINE_NAMES = ("reference", "numpy", "compiled")

# Engines that exist but cannot run here, with the reason (shown when one is asked for by name).
UNAVAILABLE: dict[str, str] = {}

try:
    from dempoly.engines.compiled import CompiledEngine  # noqa: F401  (registers "compiled")
except ImportError as error:  # numba missing or broken: the other engines work as before
    UNAVAILABLE["compiled"] = f"it needs numba, which could not be imported ({error})"
else:
    __all__.append("CompiledEngine")


def fastest_engine() -> str:
    """The fastest registered engine: ``"compiled"`` when numba is available, else ``"numpy"``."""
    return "compiled" if "compiled" in ENGINES else "numpy"
