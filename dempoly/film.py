"""The old path of `dempoly.figures.film`, kept so that scripts importing it keep working."""

from dempoly.figures.film import *  # noqa: F403
from dempoly.figures.film import __all__  # noqa: F401
