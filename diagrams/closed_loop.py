"""The closed loop of Section 5.2: arm + controller + desired path + loggers."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.analysis import (
    ApplySimulatorConfig,
    Simulator,
    SimulatorConfig,
    SimulatorStatus,
)
from pydrake.systems.framework import Diagram, DiagramBuilder, EventStatus
from pydrake.systems.primitives import LogVectorOutput, Saturation, VectorLogSink

from freeswing.diagrams.arm import ArmParameters, PlanarArm, add_planar_arm
from freeswing.systems.controller import (
    DEFAULT_KD,
    DEFAULT_KP,
    CartesianUnderactuatedController,
    ControllerConfig,
)
from freeswing.systems.dynamics import (
    DEFAULT_SINGULARITY_THRESHOLD,
    EndEffector,
    FreeswingError,
)
from freeswing.systems.trajectories import CartesianPathSource

# Drake's error-controlled RK5 with its steps capped at 2.5 ms (simulate()
# applies the cap to any integrator): on the paper's four paths the tip
# stays within 1e-6 m of the path and the joint angles within 1e-4 rad of a
# tight reference over the whole run (tests/test_accuracy.py), with 2.5x
# fewer evaluations than RK3 needs for that. There the cap, not the error
# control, sets the steps (none is rejected; in Drake 1.51 a rejected step
# is retried from stale kinematics); the error control, at the tip's 1e-5,
# guards faster motions. benchmarks/bench_closed_loop.py compares them all.
DEFAULT_ACCURACY = 1e-5
DEFAULT_INTEGRATOR = "runge_kutta5"
DEFAULT_MAX_STEP_SIZE = 0.0025

# The loggers sample every 10 ms. Logging every integration step (period 0)
# costs a third of the run: each publish evaluates the controller again.
DEFAULT_LOG_PERIOD = 0.01


@dataclass(frozen=True)
class ControllerLoop:
    """Handles to the systems ``add_cartesian_controller`` added.

    ``saturation`` is None without torque limits; then the commanded and the
    applied actuation are the same signal and ``commanded_logger`` is the
    ``actuation_logger``.
    """

    controller: CartesianUnderactuatedController
    source: CartesianPathSource
    state_logger: VectorLogSink
    actuation_logger: VectorLogSink
    desired_logger: VectorLogSink
    measure_logger: VectorLogSink
    saturation: Saturation | None = None
    commanded_logger: VectorLogSink | None = None

    @property
    def measure_port(self):
        """det(D D^T) of the controller."""
        return self.controller.GetOutputPort("singularity_measure")

    @property
    def applied_actuation_port(self):
        """The torques the plant receives (after the saturation, when there is one)."""
        if self.saturation is not None:
            return self.saturation.get_output_port()
        return self.controller.GetOutputPort("actuation")

    def read_log(self, root_context, nq: int) -> TrackingLog:
        """The logged signals as arrays, one row per sample."""
        state = self.state_logger.FindLog(root_context)
        x = state.data().T
        actuation = self.actuation_logger.FindLog(root_context).data().T.copy()
        commanded = (
            actuation
            if self.commanded_logger is None
            else self.commanded_logger.FindLog(root_context).data().T.copy()
        )
        return TrackingLog(
            times=state.sample_times().copy(),
            q=x[:, :nq].copy(),
            v=x[:, nq:].copy(),
            actuation=actuation,
            desired=self.desired_logger.FindLog(root_context).data().T.copy(),
            measure=self.measure_logger.FindLog(root_context).data()[0].copy(),
            commanded=commanded,
        )


def check_number(name: str, value, *, positive: bool = False) -> float:
    """A finite number (> 0 with ``positive``, else >= 0); text and True are not numbers."""
    if isinstance(value, str | bytes | bool) or not isinstance(value, int | float | np.number):
        raise FreeswingError(f"{name} must be a number, got {value!r}")
    x = float(value)
    if not np.isfinite(x) or x < 0 or (positive and x == 0):
        rule = "a positive number" if positive else "a finite number >= 0"
        raise FreeswingError(f"{name} must be {rule}, got {value!r}")
    return x


def new_simulator(diagram, plant: MultibodyPlant, q0, v0, config: SimulatorConfig) -> Simulator:
    """A Simulator of ``diagram`` configured by ``config``, with ``plant`` at (q0, v0)."""
    simulator = Simulator(diagram)
    ApplySimulatorConfig(config, simulator)
    context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    set_initial_state(plant, context, q0, v0)
    return simulator


def checked_config(*, accuracy, integrator, max_step_size=DEFAULT_MAX_STEP_SIZE):
    """Drake's SimulatorConfig for an error-controlled run, its values checked first."""
    return SimulatorConfig(
        integration_scheme=check_integrator(integrator),
        accuracy=check_number("accuracy", accuracy, positive=True),
        max_step_size=check_number("max_step_size", max_step_size, positive=True),
    )


def check_integrator(name) -> str:
    """A Drake integration scheme's name, as Drake's GetIntegrationSchemes lists them."""
    from pydrake.systems.analysis import GetIntegrationSchemes

    schemes = GetIntegrationSchemes()
    if name not in schemes:
        raise FreeswingError(f"integrator must be one of {', '.join(schemes)}, got {name!r}")
    return name


def add_cartesian_controller(
    builder: DiagramBuilder,
    plant: MultibodyPlant,
    end_effector: EndEffector,
    source: CartesianPathSource,
    *,
    config: ControllerConfig | None = None,
    control_plant: MultibodyPlant | None = None,
    control_end_effector: EndEffector | None = None,
    log: bool = True,
    log_period: float = DEFAULT_LOG_PERIOD,
) -> ControllerLoop:
    """Wires a controller between a finalized plant in ``builder`` and a path source.

    Connects plant ``state`` -> controller ``estimated_state``, the source's
    ``desired_state`` and ``desired_acceleration`` -> the controller's, and the
    controller's ``actuation`` -> the plant's ``actuation`` input, through a
    Drake ``Saturation`` when ``config.torque_limits`` is set. With ``log``,
    VectorLogSinks record the plant state, the applied (and, when saturated,
    the commanded) actuation, the desired state and the singularity measure
    every ``log_period`` seconds (0: at every integration step).

    ``control_plant`` (with ``control_end_effector``) is the model the
    controller believes, when it differs from the simulated ``plant`` (same
    joints and actuators): Drake's control-plant pattern.
    """
    config = ControllerConfig() if config is None else config
    check_number("log_period", log_period)
    if source.m != end_effector.m:
        raise FreeswingError(
            f"the path has {source.m} coordinates but the controller controls "
            f"{end_effector.m} ({end_effector.axis_names})"
        )
    if control_plant is None:
        control_plant, control_end_effector = plant, end_effector
    controller = builder.AddNamedSystem(
        "cartesian_controller",
        CartesianUnderactuatedController(control_plant, control_end_effector, config),
    )
    if not source.get_name():
        source.set_name("desired_path")
    builder.AddSystem(source)
    builder.Connect(plant.get_state_output_port(), controller.GetInputPort("estimated_state"))
    builder.Connect(source.GetOutputPort("desired_state"), controller.GetInputPort("desired_state"))
    builder.Connect(
        source.GetOutputPort("desired_acceleration"),
        controller.GetInputPort("desired_acceleration"),
    )
    limits = config.torque_limit_vector(plant.num_actuators())
    saturation = None
    applied = controller.GetOutputPort("actuation")
    if limits is not None:
        saturation = builder.AddNamedSystem("torque_saturation", Saturation(-limits, limits))
        builder.Connect(applied, saturation.get_input_port())
        applied = saturation.get_output_port()
    builder.Connect(applied, plant.get_actuation_input_port())
    loggers = [None] * 4
    commanded_logger = None
    if log:
        loggers = [
            LogVectorOutput(port, builder, publish_period=log_period)
            for port in (
                plant.get_state_output_port(),
                applied,
                source.GetOutputPort("desired_state"),
                controller.GetOutputPort("singularity_measure"),
            )
        ]
        for logger, name in zip(loggers, ("state", "actuation", "desired", "measure")):
            logger.set_name(f"{name}_logger")
        if saturation is not None:
            commanded_logger = LogVectorOutput(
                controller.GetOutputPort("actuation"), builder, publish_period=log_period
            )
            commanded_logger.set_name("commanded_logger")
    return ControllerLoop(controller, source, *loggers, saturation, commanded_logger)


@dataclass(frozen=True)
class TrackingDiagram:
    """A built closed-loop diagram and handles to its parts."""

    diagram: Diagram
    plant: MultibodyPlant
    scene_graph: object
    arm: PlanarArm
    loop: ControllerLoop
    visualizer: object | None = None


def build_tracking_diagram(
    params: ArmParameters,
    source: CartesianPathSource,
    *,
    kp=DEFAULT_KP,
    kd=DEFAULT_KD,
    singularity_threshold: float = DEFAULT_SINGULARITY_THRESHOLD,
    damping: float = 0.0,
    log_period: float = DEFAULT_LOG_PERIOD,
    meshcat=None,
) -> TrackingDiagram:
    """The paper's closed loop for a thin-rod arm, built into a Diagram.

    The plant is continuous time (time_step = 0) with a SceneGraph. With a
    ``meshcat`` (pydrake.geometry.Meshcat), a MeshcatVisualizer of the
    illustration geometry is added and returned as ``visualizer``; without
    one, nothing of visualization is built and no server is started.
    """
    if not isinstance(params, ArmParameters):
        raise FreeswingError(f"params must be ArmParameters (preset(...)), got {params!r}")
    if not isinstance(source, CartesianPathSource):
        raise FreeswingError(
            f"source must be a path source (StraightLineSource...), got {source!r}"
        )
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    arm = add_planar_arm(plant, params)
    plant.Finalize()
    try:
        kp, kd = (np.atleast_1d(np.asarray(k, dtype=float)).tolist() for k in (kp, kd))
    except (TypeError, ValueError):
        raise FreeswingError(f"kp and kd must be numbers, got {kp!r} and {kd!r}") from None
    config = ControllerConfig(
        kp=kp,
        kd=kd,
        singularity_threshold=singularity_threshold,
        damping=damping,
    )
    loop = add_cartesian_controller(
        builder, plant, arm.end_effector, source, config=config, log_period=log_period
    )
    visualizer = None
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role

        visualizer = MeshcatVisualizer.AddToBuilder(
            builder,
            scene_graph,
            meshcat,
            MeshcatVisualizerParams(role=Role.kIllustration, publish_period=1 / 32),
        )
    diagram = builder.Build()
    diagram.set_name("freeswing_tracking")
    return TrackingDiagram(diagram, plant, scene_graph, arm, loop, visualizer)


@dataclass(frozen=True)
class TrackingLog:
    """What a tracking run logged, sampled every log period.

    Attributes:
        times: (N,) seconds.
        q, v: (N, n) joint angles (rad) and rates (rad/s).
        actuation: (N, nu) applied actuator torques (N m).
        desired: (N, 2m) desired [p_d, pdot_d].
        measure: (N,) det(D D^T).
        commanded: (N, nu) the controller's torques before saturation.
    """

    times: np.ndarray
    q: np.ndarray
    v: np.ndarray
    actuation: np.ndarray
    desired: np.ndarray
    measure: np.ndarray
    commanded: np.ndarray | None = None

    def __post_init__(self):
        # An error inside one logger's publish (a run stopped at its first sample)
        # leaves the loggers before it one sample ahead: keep the samples all hold.
        fields = ("times", "q", "v", "actuation", "desired", "measure", "commanded")
        arrays = {name: getattr(self, name) for name in fields if getattr(self, name) is not None}
        n = min(len(a) for a in arrays.values())
        for name, array in arrays.items():
            if len(array) != n:
                object.__setattr__(self, name, array[:n])


def set_initial_state(plant: MultibodyPlant, plant_context, q0, v0=None) -> None:
    """Sets (q0, v0) (v0 None: at rest), refusing a misshapen or non-finite one in one sentence."""
    try:
        q0 = np.asarray(q0, dtype=float)
        v0 = np.zeros(plant.num_velocities()) if v0 is None else np.asarray(v0, dtype=float)
    except (TypeError, ValueError):
        raise FreeswingError(f"q0 and v0 must be lists of numbers, got {q0!r} and {v0!r}") from None
    for name, value, size in (
        ("q0", q0, plant.num_positions()),
        ("v0", v0, plant.num_velocities()),
    ):
        if value.shape != (size,) or not np.all(np.isfinite(value)):
            raise FreeswingError(f"{name} must be {size} finite numbers, got {value.tolist()!r}")
    plant.SetPositions(plant_context, q0)
    plant.SetVelocities(plant_context, v0)


def simulate(
    tracking: TrackingDiagram,
    q0,
    t_final: float,
    *,
    v0=None,
    accuracy: float = DEFAULT_ACCURACY,
    integrator: str = DEFAULT_INTEGRATOR,
    max_wall_seconds: float = 600.0,
) -> TrackingLog:
    """Runs the closed loop from (q0, v0) to ``t_final`` and returns the logs.

    A run that takes more than ``max_wall_seconds`` of wall-clock time (0: no
    budget) raises FreeswingError; ``run_tracking`` is the call that ends
    such runs with an outcome instead.

    Raises DynamicSingularityError if D loses rank on the way (unless the
    controller was built with damping).
    """
    if not isinstance(tracking, TrackingDiagram):
        raise FreeswingError(
            f"simulate needs a TrackingDiagram (build_tracking_diagram), got {tracking!r}"
        )
    plant = tracking.plant
    check_number("t_final", t_final, positive=True)
    check_number("max_wall_seconds", max_wall_seconds)
    config = checked_config(accuracy=accuracy, integrator=integrator)
    simulator = new_simulator(tracking.diagram, plant, q0, v0, config)
    context = simulator.get_mutable_context()
    start = time.perf_counter()

    def budget(root_context):
        if max_wall_seconds > 0 and time.perf_counter() - start > max_wall_seconds:
            return EventStatus.ReachedTermination(None, "wall-clock budget")
        return EventStatus.Succeeded()

    simulator.set_monitor(budget)
    simulator.Initialize()
    status = simulator.AdvanceTo(t_final)
    if status.reason() == SimulatorStatus.ReturnReason.kReachedTerminationCondition:
        raise FreeswingError(
            f"simulate overran its wall-clock budget of {max_wall_seconds:g} s at "
            f"t = {context.get_time():.4f} s of {t_final:g} s (max_wall_seconds)"
        )
    return tracking.loop.read_log(context, plant.num_positions())
