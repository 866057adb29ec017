"""The old path of scene files, kept so that code importing it keeps working: the format (parsing,
checking, building) is `dempoly.formats.scenefile`, running one `dempoly.jobs.scene_run`.
"""

from dempoly.formats.scenefile import *  # noqa: F403
from dempoly.formats.scenefile import __all__ as _format_names
from dempoly.jobs.scene_run import RunResult, run_scene  # noqa: F401

__all__ = [*_format_names, "RunResult", "run_scene"]


def __getattr__(name: str):
    # the modules' names outside their ``__all__`` too, looked up where they live now
    import dempoly.formats.scenefile
    import dempoly.jobs.scene_run

    for module in (dempoly.formats.scenefile, dempoly.jobs.scene_run):
        if hasattr(module, name):
            return getattr(module, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
