"""Drake LeafSystems of freeswing and the one implementation of the paper's math."""

from freeswing.systems.controller import CartesianUnderactuatedController, ControllerConfig
from freeswing.systems.dynamics import (
    DEFAULT_SINGULARITY_THRESHOLD,
    ActuationPartition,
    DecouplingEvaluator,
    DecouplingTerms,
    DynamicSingularityError,
    EndEffector,
    FreeswingError,
    actuation_partition,
    calc_decoupling_terms,
)
from freeswing.systems.trajectories import (
    CartesianPathSource,
    CircleSource,
    StraightLineSource,
    WaypointsSource,
    paper_circle,
    paper_line,
)

__all__ = [
    "DEFAULT_SINGULARITY_THRESHOLD",
    "ActuationPartition",
    "CartesianPathSource",
    "CartesianUnderactuatedController",
    "CircleSource",
    "ControllerConfig",
    "DecouplingEvaluator",
    "DecouplingTerms",
    "DynamicSingularityError",
    "EndEffector",
    "FreeswingError",
    "StraightLineSource",
    "WaypointsSource",
    "actuation_partition",
    "calc_decoupling_terms",
    "paper_circle",
    "paper_line",
]
