"""The old path of `dempoly.jobs.run_checkpoint` (the checkpoints of ``dempoly run``),
kept so that code importing it keeps working.
"""

from dempoly.jobs.run_checkpoint import *  # noqa: F403
from dempoly.jobs.run_checkpoint import __all__  # noqa: F401


def __getattr__(name: str):
    # the module's names outside its ``__all__`` too, looked up where they live now
    import dempoly.jobs.run_checkpoint

    return getattr(dempoly.jobs.run_checkpoint, name)
