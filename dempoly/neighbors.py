"""The old path of `dempoly.neighbours` (the broad phase: `NeighbourList`), kept so that code importing it
keeps working."""

from dempoly.neighbours import *  # noqa: F403
from dempoly.neighbours import __all__  # noqa: F401


def __getattr__(name: str):
    # the module's names outside its ``__all__`` too, looked up where they live now
    import dempoly.neighbours

    return getattr(dempoly.neighbours, name)
