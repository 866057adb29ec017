"""dempoly: the 2D polygonal discrete element method of Matuttis & Luding, validated.

Convex polygons repel in proportion to their overlap area, at the overlap's centroid, normal to
the line through the outlines' intersection points; viscous normal damping; a Cundall–Strack
tangential spring capped by Coulomb friction; a six-value Gear predictor–corrector.

The public surface::

    from dempoly import Scene, Simulation, ContactParams, regular_polygon, overlap, suggest_dt
"""

from dempoly._version import __version__
from dempoly.contact import ContactParams
from dempoly.errors import (
    DempolyError,
    InitialOverlapWarning,
    InvalidParameterError,
    InvalidPolygonError,
    ProtocolMismatchError,
    SceneChangedError,
    SceneChangedWarning,
    SimulationBlowUp,
    StateFileError,
    TimeStepError,
    TimeStepWarning,
)
from dempoly.geometry import regular_polygon
from dempoly.overlap import Overlap, overlap, overlap_batch
from dempoly.scene import Scene, collision_time, stable_dt, suggest_dt
from dempoly.simulation import Simulation

__all__ = [
    "__version__",
    "ContactParams",
    "DempolyError",
    "InvalidParameterError",
    "InvalidPolygonError",
    "InitialOverlapWarning",
    "SceneChangedError",
    "SceneChangedWarning",
    "SimulationBlowUp",
    "ProtocolMismatchError",
    "StateFileError",
    "TimeStepError",
    "TimeStepWarning",
    "regular_polygon",
    "Overlap",
    "overlap",
    "overlap_batch",
    "Scene",
    "Simulation",
    "collision_time",
    "stable_dt",
    "suggest_dt",
]
