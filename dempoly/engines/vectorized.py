"""The old path of `dempoly.engines.numpy_engine` (the engine named "numpy"), kept so that code importing
it keeps working."""

from dempoly.engines.numpy_engine import *  # noqa: F403
from dempoly.engines.numpy_engine import __all__  # noqa: F401


def __getattr__(name: str):
    # the module's names outside its ``__all__`` too, looked up where they live now
    import dempoly.engines.numpy_engine

    return getattr(dempoly.engines.numpy_engine, name)
