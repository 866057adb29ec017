"""The old path of `dempoly.cli.scenes`, kept so that scripts importing it keep working."""

from dempoly.cli.scenes import *  # noqa: F403
from dempoly.cli.scenes import __all__  # noqa: F401
