"""The closed loop of Section 5.2: arm + controller + desired path + loggers."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, VectorLogSink

from freeswing.diagrams.arm import ArmParameters, PlanarArm, add_planar_arm
from freeswing.systems.controller import (
    DEFAULT_KD,
    DEFAULT_KP,
    CartesianUnderactuatedController,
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
    """Handles to the systems ``add_cartesian_controller`` added."""

    controller: CartesianUnderactuatedController
    source: CartesianPathSource
    state_logger: VectorLogSink
    actuation_logger: VectorLogSink
    desired_logger: VectorLogSink
    measure_logger: VectorLogSink


def add_cartesian_controller(
    builder: DiagramBuilder,
    plant: MultibodyPlant,
    end_effector: EndEffector,
    source: CartesianPathSource,
    *,
    kp=DEFAULT_KP,
    kd=DEFAULT_KD,
    singularity_threshold: float = DEFAULT_SINGULARITY_THRESHOLD,
    damping: float = 0.0,
    log: bool = True,
    log_period: float = DEFAULT_LOG_PERIOD,
) -> ControllerLoop:
    """Wires a controller between a finalized plant in ``builder`` and a path source.

    Connects plant ``state`` -> controller ``estimated_state``, the source's
    ``desired_state`` and ``desired_acceleration`` -> the controller's, and the
    controller's ``actuation`` -> the plant's ``actuation`` input. With
    ``log``, VectorLogSinks record the plant state, the actuation, the desired
    state and the singularity measure every ``log_period`` seconds (0: at
    every integration step).
    """
    if source.m != end_effector.m:
        raise FreeswingError(
            f"the path has {source.m} coordinates but the controller controls "
            f"{end_effector.m} ({end_effector.axis_names})"
        )
    controller = builder.AddNamedSystem(
        "cartesian_controller",
        CartesianUnderactuatedController(
            plant,
            end_effector.frame,
            end_effector.p_FE,
            end_effector.axes,
            kp=kp,
            kd=kd,
            singularity_threshold=singularity_threshold,
            damping=damping,
        ),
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
    builder.Connect(controller.GetOutputPort("actuation"), plant.get_actuation_input_port())
    loggers = [None] * 4
    if log:
        loggers = [
            LogVectorOutput(port, builder, publish_period=log_period)
            for port in (
                plant.get_state_output_port(),
                controller.GetOutputPort("actuation"),
                source.GetOutputPort("desired_state"),
                controller.GetOutputPort("singularity_measure"),
            )
        ]
        for logger, name in zip(loggers, ("state", "actuation", "desired", "measure")):
            logger.set_name(f"{name}_logger")
    return ControllerLoop(controller, source, *loggers)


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
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    arm = add_planar_arm(plant, params)
    plant.Finalize()
    loop = add_cartesian_controller(
        builder,
        plant,
        arm.end_effector,
        source,
        kp=kp,
        kd=kd,
        singularity_threshold=singularity_threshold,
        damping=damping,
        log_period=log_period,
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
        actuation: (N, r) active joint torques (N m).
        desired: (N, 2m) desired [p_d, pdot_d].
        measure: (N,) det(D D^T).
    """

    times: np.ndarray
    q: np.ndarray
    v: np.ndarray
    actuation: np.ndarray
    desired: np.ndarray
    measure: np.ndarray


def simulate(
    tracking: TrackingDiagram,
    q0,
    t_final: float,
    *,
    v0=None,
    accuracy: float = DEFAULT_ACCURACY,
    integrator: str = DEFAULT_INTEGRATOR,
) -> TrackingLog:
    """Runs the closed loop from (q0, v0) to ``t_final`` and returns the logs.

    Raises DynamicSingularityError if D loses rank on the way (unless the
    controller was built with damping).
    """
    plant = tracking.plant
    simulator = Simulator(tracking.diagram)
    ApplySimulatorConfig(
        SimulatorConfig(
            integration_scheme=integrator,
            accuracy=accuracy,
            max_step_size=DEFAULT_MAX_STEP_SIZE,
        ),
        simulator,
    )
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    q0 = np.asarray(q0, dtype=float)
    v0 = np.zeros(plant.num_velocities()) if v0 is None else np.asarray(v0, dtype=float)
    for name, value, size in (
        ("q0", q0, plant.num_positions()),
        ("v0", v0, plant.num_velocities()),
    ):
        if value.shape != (size,) or not np.all(np.isfinite(value)):
            raise FreeswingError(f"{name} must be {size} finite numbers, got {value.tolist()!r}")
    plant.SetPositions(plant_context, q0)
    plant.SetVelocities(plant_context, v0)
    simulator.Initialize()
    simulator.AdvanceTo(t_final)
    loop = tracking.loop
    state = loop.state_logger.FindLog(context)
    nq = plant.num_positions()
    x = state.data().T
    return TrackingLog(
        times=state.sample_times().copy(),
        q=x[:, :nq].copy(),
        v=x[:, nq:].copy(),
        actuation=loop.actuation_logger.FindLog(context).data().T.copy(),
        desired=loop.desired_logger.FindLog(context).data().T.copy(),
        measure=loop.measure_logger.FindLog(context).data()[0].copy(),
    )
