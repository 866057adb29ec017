"""The old path of `dempoly.figures.heap_plots`, kept so that scripts importing it keep working."""

from dempoly.figures.heap_plots import *  # noqa: F403
from dempoly.figures.heap_plots import __all__  # noqa: F401
