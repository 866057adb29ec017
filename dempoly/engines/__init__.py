"""Engines: how a step's contacts are found and summed. Picked by name from a registry.

Every engine computes the same physics (the functions of `dempoly.contact`); they differ only
in how they loop and clip. A new engine registers itself with `register_engine` and is then
available to `Simulation(engine=...)` without touching the simulation.
"""

from __future__ import annotations

from dempoly.engines.base import ENGINES, Engine, Evaluation, get_engine, register_engine
from dempoly.engines.reference import ReferenceEngine
from dempoly.engines.vectorized import NumpyEngine

__all__ = [
    "ENGINES",
    "Engine",
    "Evaluation",
    "get_engine",
    "register_engine",
    "ReferenceEngine",
    "NumpyEngine",
]
