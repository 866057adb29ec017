"""The old path of `dempoly.formats.statefile` (the state file of a simulation),
kept so that code importing it keeps working.
"""

from dempoly.formats.statefile import *  # noqa: F403
from dempoly.formats.statefile import __all__  # noqa: F401


def __getattr__(name: str):
    # the module's names outside its ``__all__`` too, looked up where they live now
    import dempoly.formats.statefile

    return getattr(dempoly.formats.statefile, name)
