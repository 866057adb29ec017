"""The old path of `dempoly.formats.vtk` (VTK output for ParaView),
kept so that code importing it keeps working.
"""

from dempoly.formats.vtk import *  # noqa: F403
from dempoly.formats.vtk import __all__  # noqa: F401


def __getattr__(name: str):
    # the module's names outside its ``__all__`` too, looked up where they live now
    import dempoly.formats.vtk

    return getattr(dempoly.formats.vtk, name)
