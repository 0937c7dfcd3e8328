"""A working arm loses a joint's torque mid-task: fault, detection, and the switch of laws.

The paper's motivating case (Section 1, "robot manipulators with failed
actuators"): a fully actuated arm runs the Cartesian law with every joint
active (r = n >= m, the pseudoinverse of Property 1); at ``t_fail`` one
actuator fails; once the failure is known, a supervisor switches to the
underactuated law with that joint passive (the paper's eqs. 15-16), and the
failed joint swings freely. ``add_fault_tolerant_loop`` wires, for one of four
variants,

    plant state -> laws -> PortSwitch (FailureSupervisor) -> ActuatorSaturation
        -> ActuatorFault -> [JointBrake] -> plant
    plant state, commanded torque -> MomentumObserver -> FailureSupervisor

- ``no_failure``: no fault (a false alarm would still switch, visibly);
- ``no_switch``: the fault, and the all-actuated law goes on commanding the
  dead motor (the supervisor only records when it would have known);
- ``brake``: at detection a ``JointBrake`` locks the failed joint (a stiff
  spring-damper about its angle at detection) and a ``LockedJointController``
  controls the remaining arm with that joint modelled rigid -- the approach
  earlier work used;
- ``switch``: at detection the law with the failed joint passive takes over
  (this paper).
"""

# No `from __future__ import annotations`: pydrake's yaml_load_typed reads
# FailureSpec's field types, which must be types, not strings.

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, PortSwitch, VectorLogSink

from freeswing.diagrams.arm import ArmParameters, PlanarArm, add_planar_arm
from freeswing.diagrams.closed_loop import (
    DEFAULT_ACCURACY,
    DEFAULT_INTEGRATOR,
    DEFAULT_LOG_PERIOD,
    DEFAULT_MAX_STEP_SIZE,
    TrackingLog,
    check_number,
    checked_config,
    new_simulator,
)
from freeswing.diagrams.stepping import StepMonitor, advance
from freeswing.systems.controller import CartesianUnderactuatedController, ControllerConfig
from freeswing.systems.dynamics import (
    EndEffector,
    FreeswingError,
    calc_task_position,
)
from freeswing.systems.faults import (
    DEFAULT_BRAKE_DAMPING,
    DEFAULT_BRAKE_STIFFNESS,
    DEFAULT_CHECK_PERIOD,
    DETECTION_METHODS,
    ActuatorFault,
    ActuatorSaturation,
    BrakeGains,
    FailureSupervisor,
    JointBrake,
    LockedJointController,
    MomentumObserver,
    actuator_index,
    actuator_joint_name,
    actuator_names,
    check_failure_time,
    check_fault_mode,
    saturation_counts,
)

VARIANTS = ("no_failure", "no_switch", "brake", "switch")

# The observer's bandwidth K_O (1/s) and the residual threshold (N m).
# Measured on the paper's vertical paths (accuracy 1e-5, null-space damping
# 10 N m s/rad): without a failure the residual peaks at 3.0e-5 N m (line)
# and 9.0e-5 N m (circle); at t = 2 s motor3 carries only about 0.15 N m on
# the line (its link hangs), and the residual of that missing torque crosses
# 0.05 N m within 2 ms. A motor that fails while carrying less than the
# threshold is seen once its command grows past it.
DEFAULT_OBSERVER_GAIN = 200.0
DEFAULT_RESIDUAL_THRESHOLD = 0.05

# An error-controlled RK3 at 1e-5 or tighter, as issue 8 asks: the failure,
# the switch and the detection checks are events the integrator lands on.


@dataclass(frozen=True, kw_only=True)
class FailureSpec:
    """Which actuator fails, when, how, and how the controller learns of it.

    Plain types only, so a scenario carries it as YAML (``failure:`` in a
    ``Scenario``; freeswing's loader fills frozen dataclasses). The builder
    checks it once (``check``) and copies the values into its systems.

    Attributes:
        actuator: the failed actuator's name in the plant, e.g. "motor3".
        time: failure time (s), finite and >= 0.
        mode: "free_swinging" (torque 0, the paper's case), "locked" (braked
            at the failure) or "stuck" (torque frozen at its last value).
        detection: "told" (the supervisor learns at time + told_delay) or
            "observer" (a momentum-residual observer and a threshold).
        observer_gain: the observer's K_O (1/s).
        threshold: the residual threshold (N m).
        told_delay: seconds from the failure to the supervisor being told.
        check_period: seconds between the supervisor's residual checks.
        brake_stiffness, brake_damping: the brake of the ``locked`` mode and
            of the ``brake`` variant (N m / rad, N m s / rad).
        variant: how the controller responds (``VARIANTS``): "switch" (this
            paper), "no_switch", "brake", or "no_failure" (the fault is not
            injected: the healthy reference).
    """

    actuator: str = ""
    time: float = 2.0
    mode: str = "free_swinging"
    detection: str = "observer"
    observer_gain: float = DEFAULT_OBSERVER_GAIN
    threshold: float = DEFAULT_RESIDUAL_THRESHOLD
    told_delay: float = 0.0
    check_period: float = DEFAULT_CHECK_PERIOD
    brake_stiffness: float = DEFAULT_BRAKE_STIFFNESS
    brake_damping: float = DEFAULT_BRAKE_DAMPING
    variant: str = "switch"

    def __post_init__(self):
        check_failure_time(self.time)
        check_fault_mode(self.mode)
        if self.detection not in DETECTION_METHODS:
            raise FreeswingError(
                f"unknown failure.detection {self.detection!r}: use one of "
                f"{', '.join(DETECTION_METHODS)}"
            )
        if self.variant not in VARIANTS:
            raise FreeswingError(
                f"unknown failure.variant {self.variant!r}: use one of {', '.join(VARIANTS)}"
            )

    def check(self, plant: MultibodyPlant, end_effector: EndEffector):
        """Raises FreeswingError (one sentence) unless this failure can be run on ``plant``."""
        actuator_index(plant, self.actuator)
        check_failure_time(self.time)
        check_fault_mode(self.mode)
        if self.detection not in DETECTION_METHODS:
            raise FreeswingError(
                f"unknown detection {self.detection!r}: use one of {', '.join(DETECTION_METHODS)}"
            )
        if not math.isfinite(self.told_delay) or self.told_delay < 0.0:
            raise FreeswingError(f"told_delay must be finite and >= 0 s, got {self.told_delay!r}")
        BrakeGains(self.brake_stiffness, self.brake_damping)
        live = plant.num_actuators() - 1
        if live < end_effector.m:
            raise FreeswingError(
                f"failing {self.actuator} leaves r = {live} working actuators for "
                f"m = {end_effector.m} controlled coordinates ({end_effector.axis_names}); "
                "Cartesian control needs r >= m (Assumption 1)"
            )

    @property
    def brake(self) -> BrakeGains:
        return BrakeGains(self.brake_stiffness, self.brake_damping)


@dataclass(frozen=True)
class FaultTolerantLoop:
    """Handles to what ``add_fault_tolerant_loop`` added.

    ``laws`` are indexed by the supervisor's mode: ``laws[0]`` is the
    all-actuated law, ``laws[k + 1]`` the law after actuator k failed (the
    underactuated law with that joint passive, or the locked-joint law of the
    ``brake`` variant); ``no_switch`` has only ``laws[0]``. Loggers sample
    every log period; ``residual_logger`` exists with observer detection,
    ``saturated_logger`` with torque limits.
    """

    variant: str
    failure: FailureSpec
    laws: tuple
    switch: PortSwitch | None
    supervisor: FailureSupervisor
    observer: MomentumObserver | None
    saturation: ActuatorSaturation | None
    fault: ActuatorFault | None
    brake: JointBrake | None
    state_logger: VectorLogSink
    desired_logger: VectorLogSink
    commanded_logger: VectorLogSink
    applied_logger: VectorLogSink
    mode_logger: VectorLogSink
    measure_logger: VectorLogSink
    residual_logger: VectorLogSink | None
    saturated_logger: VectorLogSink | None

    @property
    def measure_port(self):
        """det(D D^T) of the law in use (the measure logger's input)."""
        return self.measure_logger.get_input_port()

    @property
    def applied_actuation_port(self):
        """The torques the plant receives (the applied logger's input)."""
        return self.applied_logger.get_input_port()

    def read_log(self, root_context, nq: int) -> TrackingLog:
        """The logged signals as a TrackingLog (the applied torques as actuation)."""

        def data(logger):
            return logger.FindLog(root_context).data().T.copy()

        x = data(self.state_logger)
        return TrackingLog(
            times=self.state_logger.FindLog(root_context).sample_times().copy(),
            q=x[:, :nq],
            v=x[:, nq:],
            actuation=data(self.applied_logger),
            desired=data(self.desired_logger),
            measure=data(self.measure_logger)[:, 0],
            commanded=data(self.commanded_logger),
        )


def _connect_law(builder, law, plant, source):
    builder.Connect(plant.get_state_output_port(), law.GetInputPort("estimated_state"))
    builder.Connect(source.GetOutputPort("desired_state"), law.GetInputPort("desired_state"))
    builder.Connect(
        source.GetOutputPort("desired_acceleration"), law.GetInputPort("desired_acceleration")
    )


def add_fault_tolerant_loop(
    builder: DiagramBuilder,
    plant: MultibodyPlant,
    end_effector: EndEffector,
    source,
    *,
    failure: FailureSpec,
    variant: str = "switch",
    config: ControllerConfig | None = None,
    null_space_damping: float = 0.0,
    log_period: float = DEFAULT_LOG_PERIOD,
) -> FaultTolerantLoop:
    """Wires laws, supervisor, observer, torque limits and the fault around a finalized plant.

    Args:
        builder: the DiagramBuilder holding ``plant``.
        plant: a finalized, continuous MultibodyPlant with an actuator on
            every joint the laws use (the failed one included).
        end_effector: the controlled point and axes.
        source: a path source (``desired_state``, ``desired_acceleration``).
        failure: the failure (and its detection); ``check``-ed here.
        variant: one of ``VARIANTS``.
        config: the laws' ControllerConfig; its ``torque_limits`` (if any)
            become an ActuatorSaturation between the laws and the fault.
        null_space_damping: K_null (N m s / rad), when > 0 it overrides the
            config's ``null_space_damping``: the laws add (I - D# D) tau_0,
            tau_0 = -K_null qdot_live; it acts while r > m (before the failure
            here; the post-failure laws have r = m, so no null space).
        log_period: the loggers' period (s).
    """
    check_number("log_period", log_period)
    if variant not in VARIANTS:
        raise FreeswingError(f"unknown variant {variant!r}: use one of {', '.join(VARIANTS)}")
    if source.m != end_effector.m:
        raise FreeswingError(
            f"the path has {source.m} coordinates but the controller controls "
            f"{end_effector.m} ({end_effector.axis_names})"
        )
    failure.check(plant, end_effector)
    config = ControllerConfig() if config is None else config
    limits = config.torque_limit_vector(plant.num_actuators())
    if not source.get_name():
        source.set_name("desired_path")
    builder.AddSystem(source)
    state = plant.get_state_output_port()

    if null_space_damping > 0.0:  # the controllers' own (I - D# D) tau_0 term
        config = dataclasses.replace(config, null_space_damping=null_space_damping)
    all_actuated = builder.AddNamedSystem(
        "all_actuated_law", CartesianUnderactuatedController(plant, end_effector, config)
    )
    _connect_law(builder, all_actuated, plant, source)
    all_actuated_output = all_actuated.GetOutputPort("actuation")

    # The supervisor: told at the failure time (+ delay), or the residual.
    observer = None
    if failure.detection == "observer":
        observer = builder.AddNamedSystem(
            "momentum_observer", MomentumObserver(plant, failure.observer_gain)
        )
        supervisor = FailureSupervisor(
            plant,
            detection="observer",
            threshold=failure.threshold,
            check_period=failure.check_period,
        )
    else:
        told = failure.time + failure.told_delay if variant != "no_failure" else math.inf
        supervisor = FailureSupervisor(
            plant, detection="told", actuator=failure.actuator, time=told
        )
    supervisor = builder.AddNamedSystem("failure_supervisor", supervisor)
    if observer is not None:
        builder.Connect(state, observer.GetInputPort("estimated_state"))
        builder.Connect(observer.GetOutputPort("residual"), supervisor.GetInputPort("residual"))

    # The laws the supervisor selects among, in mode order.
    laws = [all_actuated]
    switch = measure_switch = None
    if variant == "no_switch":
        commanded = all_actuated_output
        measure = all_actuated.GetOutputPort("singularity_measure")
    else:
        switch = builder.AddNamedSystem("law_switch", PortSwitch(plant.num_actuators()))
        measure_switch = builder.AddNamedSystem("measure_switch", PortSwitch(1))
        builder.Connect(all_actuated_output, switch.DeclareInputPort("all_actuated"))
        builder.Connect(
            all_actuated.GetOutputPort("singularity_measure"),
            measure_switch.DeclareInputPort("all_actuated"),
        )
        for name in actuator_names(plant):
            joint = actuator_joint_name(plant, name)
            if variant == "brake":
                law = LockedJointController(plant, end_effector, [joint], config)
            else:
                law = CartesianUnderactuatedController(
                    plant, end_effector, config, passive_joints=[joint]
                )
            law = builder.AddNamedSystem(f"law_{name}_failed", law)
            _connect_law(builder, law, plant, source)
            builder.Connect(law.GetOutputPort("actuation"), switch.DeclareInputPort(name))
            builder.Connect(
                law.GetOutputPort("singularity_measure"), measure_switch.DeclareInputPort(name)
            )
            laws.append(law)
        for port_switch in (switch, measure_switch):
            builder.Connect(
                supervisor.GetOutputPort("selector"), port_switch.get_port_selector_input_port()
            )
        commanded = switch.get_output_port()
        measure = measure_switch.get_output_port()

    saturation = None
    if limits is not None:
        saturation = builder.AddNamedSystem(
            "actuator_saturation", ActuatorSaturation(plant, limits)
        )
        builder.Connect(commanded, saturation.GetInputPort("actuation"))
        commanded = saturation.GetOutputPort("actuation")
    if observer is not None:
        builder.Connect(commanded, observer.GetInputPort("actuation"))

    applied = commanded
    fault = None
    if variant != "no_failure":
        fault = builder.AddNamedSystem(
            "actuator_fault",
            ActuatorFault(plant, failure.actuator, failure.time, failure.mode, brake=failure.brake),
        )
        builder.Connect(applied, fault.GetInputPort("actuation"))
        builder.Connect(state, fault.GetInputPort("estimated_state"))
        applied = fault.GetOutputPort("actuation")
    brake = None
    if variant == "brake":
        brake = builder.AddNamedSystem("joint_brake", JointBrake(plant, failure.brake))
        builder.Connect(applied, brake.GetInputPort("actuation"))
        builder.Connect(state, brake.GetInputPort("estimated_state"))
        builder.Connect(supervisor.GetOutputPort("active_mode"), brake.GetInputPort("active_mode"))
        applied = brake.GetOutputPort("actuation")
    builder.Connect(applied, plant.get_actuation_input_port())

    def log(port, name):
        logger = LogVectorOutput(port, builder, publish_period=log_period)
        logger.set_name(f"{name}_logger")
        return logger

    return FaultTolerantLoop(
        variant=variant,
        failure=failure,
        laws=tuple(laws),
        switch=switch,
        supervisor=supervisor,
        observer=observer,
        saturation=saturation,
        fault=fault,
        brake=brake,
        state_logger=log(state, "state"),
        desired_logger=log(source.GetOutputPort("desired_state"), "desired"),
        commanded_logger=log(commanded, "commanded"),
        applied_logger=log(applied, "applied"),
        mode_logger=log(supervisor.GetOutputPort("active_mode"), "mode"),
        measure_logger=log(measure, "measure"),
        residual_logger=log(observer.GetOutputPort("residual"), "residual") if observer else None,
        saturated_logger=(
            log(saturation.GetOutputPort("saturated"), "saturated") if saturation else None
        ),
    )


@dataclass(frozen=True)
class FaultTolerantDiagram:
    """A built fault-tolerant closed loop on the planar thin-rod arm."""

    diagram: Diagram
    plant: MultibodyPlant
    arm: PlanarArm
    loop: FaultTolerantLoop
    config: ControllerConfig = field(default_factory=ControllerConfig)


def build_fault_tolerant_diagram(
    params: ArmParameters,
    source,
    failure: FailureSpec,
    *,
    variant: str = "switch",
    config: ControllerConfig | None = None,
    null_space_damping: float = 0.0,
    log_period: float = DEFAULT_LOG_PERIOD,
) -> FaultTolerantDiagram:
    """The planar arm (continuous, time_step = 0) in ``add_fault_tolerant_loop``, built.

    The laws are built not to raise at a singularity (``stop_at_singularity``
    off): ``simulate_fault_tolerant`` stops the run on an accepted step.
    """
    config = dataclasses.replace(config or ControllerConfig(), stop_at_singularity=False)
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    arm = add_planar_arm(plant, params)
    plant.Finalize()
    loop = add_fault_tolerant_loop(
        builder,
        plant,
        arm.end_effector,
        source,
        failure=failure,
        variant=variant,
        config=config,
        null_space_damping=null_space_damping,
        log_period=log_period,
    )
    diagram = builder.Build()
    diagram.set_name(f"freeswing_fault_{variant}")
    return FaultTolerantDiagram(diagram, plant, arm, loop, config)


@dataclass(frozen=True)
class FaultTolerantRun:
    """What a fault-tolerant run logged, and how it ended.

    Attributes:
        variant: the variant run.
        outcome: one of ``stepping.OUTCOMES``, as ``run_tracking``'s:
            "completed", "tracking_lost" (the tip left the path by more than
            ``lost_error``), "singularity", "limit" (a guard's bound or the
            wall-clock budget), "stalled" or "integrator_failure";
            ``message`` says more, with t and q.
        stop: where a stopped run stopped (time_s, q, criterion, value, ...),
            None when completed.
        end_time: the simulated time reached (s).
        times: (N,) log times (s); q, v: (N, n); tip, desired: (N, m).
        commanded: (N, nu) torques the laws asked for (after any limits).
        applied: (N, nu) torques the plant received.
        mode: (N,) the supervisor's mode (0 healthy, k + 1 actuator k out).
        measure: (N,) det(D D^T) of the law in use.
        residual: (N, nv) observer residual, or None (told detection).
        saturation_counts: saturated log samples per actuator, or None.
        detection_time: when the supervisor learned of the failure (nan: never).
        detected_actuator: the actuator it declared failed, or None.
    """

    variant: str
    outcome: str
    message: str
    end_time: float
    times: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tip: np.ndarray
    desired: np.ndarray
    commanded: np.ndarray
    applied: np.ndarray
    mode: np.ndarray
    measure: np.ndarray
    residual: np.ndarray | None
    saturation_counts: np.ndarray | None
    detection_time: float
    detected_actuator: str | None
    stop: dict | None = None

    @property
    def tracking_error(self) -> np.ndarray:
        """|tip - desired| (N,), m."""
        return np.linalg.norm(self.tip - self.desired, axis=1)


def simulate_fault_tolerant(
    tracking: FaultTolerantDiagram,
    q0,
    t_final: float,
    *,
    v0=None,
    accuracy: float = DEFAULT_ACCURACY,
    integrator: str = DEFAULT_INTEGRATOR,
    max_step_size: float = DEFAULT_MAX_STEP_SIZE,
    lost_error: float = math.inf,
    guard=None,
    max_wall_seconds: float = 600.0,
    stall_seconds: float = 60.0,
) -> FaultTolerantRun:
    """Runs a fault-tolerant loop from (q0, v0) and returns its logs and outcome.

    The run advances as ``run_tracking``'s does (``stepping.advance``): the
    paper's criterion and the ``guard`` (a GuardSettings; None: its defaults)
    are judged on accepted steps, a run has a wall-clock budget and a stall
    window, and how it ends is its outcome (with the logs up to then), never
    an exception. With a finite ``lost_error`` (m), the run also stops, as
    "tracking_lost", after the first step that leaves the tip farther than
    that from the desired point.
    """
    from freeswing.diagrams.scenario import GuardSettings  # scenario imports this module

    check_number("t_final", t_final, positive=True)
    check_number("max_wall_seconds", max_wall_seconds)
    config = checked_config(accuracy=accuracy, integrator=integrator, max_step_size=max_step_size)
    plant, loop = tracking.plant, tracking.loop
    simulator = new_simulator(tracking.diagram, plant, q0, v0, config)
    context = simulator.get_mutable_context()
    end_effector = tracking.arm.end_effector
    desired_port = loop.desired_logger.get_input_port()

    def lost(root_context):
        tip = calc_task_position(plant, plant.GetMyContextFromRoot(root_context), end_effector)
        desired = desired_port.Eval(loop.desired_logger.GetMyContextFromRoot(root_context))
        error = float(np.linalg.norm(tip - desired[: end_effector.m]))
        if error <= lost_error:
            return None
        return (
            "tracking_lost",
            "lost_error",
            error,
            lost_error,
            f"tracking lost: the tip is {error:.3g} m from the path (> {lost_error:g} m)",
        )

    monitor = StepMonitor(
        loop,
        plant,
        threshold=tracking.config.singularity_threshold,
        exact=tracking.config.damping == 0.0,
        guard=GuardSettings() if guard is None else guard,
        max_wall_seconds=max_wall_seconds,
        stall_seconds=stall_seconds,
        duration=t_final,
        extra=lost if math.isfinite(lost_error) else None,
    )
    outcome, message, stop = advance(simulator, monitor, t_final)

    def data(logger):
        return logger.FindLog(context).data().T.copy()

    times = loop.state_logger.FindLog(context).sample_times().copy()
    x = data(loop.state_logger)
    nq = plant.num_positions()
    scratch = plant.CreateDefaultContext()
    tip = np.empty((len(times), end_effector.m))
    for i, q in enumerate(x[:, :nq]):
        plant.SetPositions(scratch, q)
        tip[i] = calc_task_position(plant, scratch, end_effector)
    supervisor_context = loop.supervisor.GetMyContextFromRoot(context)
    m = end_effector.m
    return FaultTolerantRun(
        variant=loop.variant,
        outcome=outcome,
        message=message,
        end_time=float(context.get_time()),
        times=times,
        q=x[:, :nq],
        v=x[:, nq:],
        tip=tip,
        desired=data(loop.desired_logger)[:, :m],
        commanded=data(loop.commanded_logger),
        applied=data(loop.applied_logger),
        mode=data(loop.mode_logger)[:, 0],
        measure=data(loop.measure_logger)[:, 0],
        residual=data(loop.residual_logger) if loop.residual_logger else None,
        saturation_counts=(
            saturation_counts(data(loop.saturated_logger)) if loop.saturated_logger else None
        ),
        detection_time=loop.supervisor.detection_time(supervisor_context),
        detected_actuator=loop.supervisor.failed_actuator(supervisor_context),
        stop=stop,
    )
