"""The old path of `dempoly.figures.plot`, kept so that scripts importing it keep working."""

from dempoly.figures.plot import *  # noqa: F403
from dempoly.figures.plot import __all__  # noqa: F401
