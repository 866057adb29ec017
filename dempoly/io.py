"""The old path of `dempoly.formats.io` (versioned .npz and JSON files, atomic writes),
kept so that code importing it keeps working.
"""

from dempoly.formats.io import *  # noqa: F403
from dempoly.formats.io import __all__  # noqa: F401


def __getattr__(name: str):
    # the module's names outside its ``__all__`` too, looked up where they live now
    import dempoly.formats.io

    return getattr(dempoly.formats.io, name)
