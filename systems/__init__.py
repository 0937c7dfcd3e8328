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
from freeswing.systems.faults import (
    DETECTION_METHODS,
    FAULT_MODES,
    ActuatorFault,
    ActuatorSaturation,
    BrakeGains,
    FailureSupervisor,
    JointBrake,
    MomentumObserver,
    actuator_names,
    saturation_counts,
)
from freeswing.systems.trajectories import (
    CartesianPathSource,
    CircleSource,
    StraightLineSource,
    paper_circle,
    paper_line,
)

__all__ = [
    "DEFAULT_SINGULARITY_THRESHOLD",
    "DETECTION_METHODS",
    "FAULT_MODES",
    "ActuationPartition",
    "ActuatorFault",
    "ActuatorSaturation",
    "BrakeGains",
    "CartesianPathSource",
    "CartesianUnderactuatedController",
    "CircleSource",
    "ControllerConfig",
    "DecouplingEvaluator",
    "DecouplingTerms",
    "DynamicSingularityError",
    "EndEffector",
    "FailureSupervisor",
    "FreeswingError",
    "JointBrake",
    "MomentumObserver",
    "StraightLineSource",
    "actuation_partition",
    "actuator_names",
    "calc_decoupling_terms",
    "paper_circle",
    "paper_line",
    "saturation_counts",
]
