"""The closed loop of a scenario, built in one place: ``add_closed_loop(builder, scenario)``.

What it wires (brackets: only when the scenario asks for it)::

    path source ---------------------> law(s) ---> [PortSwitch] ---> [Saturation] --+
    plant state --+------------------> law(s)                                       |
                  |                                                                  v
                  +--> [MomentumObserver] --> [FailureSupervisor] --> selector   [ActuatorFault]
                  |        ^ commanded torques                                      |
                  |                                                                  v
                  +-------------------------------------------------------->  [JointBrake]
                                                                                     |
    plant <--------------------------------------------------------------------------+

- the model (``models.add_model``) and the path source (``paths.make_source``);
- the paper's controller (``add_cartesian_controller``), on the model the
  controller believes (``scenario.controller_model``, else the simulated one);
- with ``scenario.failure``, the fault stage: the all-actuated law and one law
  per actuator that may fail (the underactuated law with that joint passive,
  or the locked-joint law of the ``brake`` variant), a ``PortSwitch`` driven by
  a ``FailureSupervisor`` (told, or a ``MomentumObserver``'s residual), the
  ``ActuatorFault`` and, for ``brake``, a ``JointBrake``;
- torque limits (Drake's ``Saturation``), loggers (Drake's ``VectorLogSink``)
  and, given a Meshcat, a ``MeshcatVisualizer``.

The laws are built not to raise at a singularity (``stop_at_singularity``
off): ``stepping.advance`` stops a run on an accepted step. One handle,
``ClosedLoop``, gives every part back and reads the log.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, PortSwitch, Saturation

from freeswing.diagrams.models import ModelHandles, add_model, control_model
from freeswing.diagrams.paths import make_source
from freeswing.diagrams.scenario import FailureSpec, Scenario, check_scenario_argument
from freeswing.systems.controller import CartesianUnderactuatedController, ControllerConfig
from freeswing.systems.dynamics import EndEffector, FreeswingError
from freeswing.systems.faults import (
    ActuatorFault,
    BrakeGains,
    FailureSupervisor,
    JointBrake,
    LockedJointController,
    MomentumObserver,
    actuator_index,
    actuator_joint_name,
    actuator_names,
)
from freeswing.systems.rest import RestPathSource
from freeswing.systems.trajectories import CartesianPathSource


def add_cartesian_controller(
    builder: DiagramBuilder,
    plant: MultibodyPlant,
    end_effector: EndEffector,
    source: CartesianPathSource,
    *,
    config: ControllerConfig | None = None,
    control_plant: MultibodyPlant | None = None,
    control_end_effector: EndEffector | None = None,
    passive_joints=None,
    name: str = "cartesian_controller",
) -> CartesianUnderactuatedController:
    """Adds the paper's controller to ``builder`` and feeds it from a plant and a path.

    Connects the plant's ``state`` to the controller's ``estimated_state`` and
    the source's ``desired_state`` and ``desired_acceleration`` to the
    controller's; the caller connects its ``actuation`` (to the plant's
    ``actuation`` input, or through limits and faults). The source is added to
    the builder when it is not in it yet.

    ``control_plant`` (with ``control_end_effector``) is the model the
    controller believes, when it differs from the simulated ``plant`` (same
    joints and actuators): Drake's control-plant pattern. ``passive_joints``
    are joints the controller treats as passive although they have actuators
    (a failed motor).
    """
    config = ControllerConfig() if config is None else config
    if source.m != end_effector.position_size:
        raise FreeswingError(
            f"the path has {source.m} coordinates but the controller controls "
            f"{end_effector.position_size} ({end_effector.axis_names})"
        )
    if source.has_orientation != (end_effector.kind != "position"):
        raise FreeswingError(
            f"a {end_effector.kind} task needs a path "
            + ("with" if end_effector.kind != "position" else "without")
            + " an orientation"
        )
    if control_plant is None:
        control_plant, control_end_effector = plant, end_effector
    controller = builder.AddNamedSystem(
        name,
        CartesianUnderactuatedController(
            control_plant, control_end_effector, config, passive_joints=passive_joints
        ),
    )
    if source not in builder.GetSystems():
        if not source.get_name():
            source.set_name("desired_path")
        builder.AddSystem(source)
    _connect_law(builder, controller, plant, source)
    return controller


def _connect_law(builder, law, plant, source):
    builder.Connect(plant.get_state_output_port(), law.GetInputPort("estimated_state"))
    builder.Connect(source.GetOutputPort("desired_state"), law.GetInputPort("desired_state"))
    builder.Connect(
        source.GetOutputPort("desired_acceleration"), law.GetInputPort("desired_acceleration")
    )


def check_failure(failure: FailureSpec, plant: MultibodyPlant, end_effector: EndEffector):
    """Raises FreeswingError (one sentence) unless ``failure`` can be run on ``plant``."""
    actuator_index(plant, failure.actuator)
    live = plant.num_actuators() - 1
    if live < end_effector.m:
        raise FreeswingError(
            f"failing {failure.actuator} leaves r = {live} working actuators for "
            f"m = {end_effector.m} controlled coordinates ({end_effector.axis_names}); "
            "Cartesian control needs r >= m (Assumption 1)"
        )


@dataclass(frozen=True)
class Log:
    """What a closed loop logged, one row per sample (every log period).

    Attributes:
        times: (N,) seconds.
        q, v: (N, nq), (N, nv) joint positions (rad or m) and rates.
        actuation: (N, nu) the torques the plant received (N m or N).
        desired: (N, 2m) desired [p_d, pdot_d].
        measure: (N,) det(D D^T) of the law in use.
        commanded: (N, nu) the laws' torques, before limits and faults.
        mode: (N,) the failure supervisor's mode (0 healthy, k + 1 actuator k
            out), None without a failure.
        residual: (N, nv) the momentum observer's residual, None without one.
    """

    times: np.ndarray
    q: np.ndarray
    v: np.ndarray
    actuation: np.ndarray
    desired: np.ndarray
    measure: np.ndarray
    commanded: np.ndarray
    mode: np.ndarray | None = None
    residual: np.ndarray | None = None

    def __post_init__(self):
        # An error inside one logger's publish (a run stopped at its first sample)
        # leaves the loggers before it one sample ahead: keep the samples all hold.
        arrays = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        arrays = {name: a for name, a in arrays.items() if a is not None}
        n = min(len(a) for a in arrays.values())
        for name, array in arrays.items():
            if len(array) != n:
                object.__setattr__(self, name, array[:n])


@dataclass(frozen=True)
class ClosedLoop:
    """Handles to what ``add_closed_loop`` added.

    Attributes:
        model: the simulated model (plant, scene graph, end-effector, passive
            joints).
        control: the model the controller believes (``model`` unless the
            scenario has a ``controller_model``).
        source: the desired path.
        laws: the control laws, in the failure supervisor's mode order:
            ``laws[0]`` runs from the start; with a failure that switches,
            ``laws[k + 1]`` is the law after actuator k failed.
        switch: the PortSwitch between the laws (None with one law).
        supervisor, observer, fault, brake: the fault stage's systems (None
            without a failure, or where its variant has none).
        saturation: the torque limits (None without).
        visualizer: the MeshcatVisualizer (None without a Meshcat).
        loggers: name -> VectorLogSink: state, actuation (applied), commanded,
            desired, measure, and with a failure mode and (observer) residual.
        measure_port: det(D D^T) of the law in use.
        applied_actuation_port: the torques the plant receives.
        torque_limits: the |tau| bound of each actuator the saturation applies
            (inf where none), None without a saturation.
    """

    model: ModelHandles
    control: ModelHandles
    source: CartesianPathSource
    laws: tuple
    switch: PortSwitch | None
    supervisor: FailureSupervisor | None
    observer: MomentumObserver | None
    fault: ActuatorFault | None
    brake: JointBrake | None
    saturation: Saturation | None
    visualizer: object | None
    loggers: dict
    measure_port: object
    applied_actuation_port: object
    torque_limits: np.ndarray | None = None

    @property
    def plant(self) -> MultibodyPlant:
        return self.model.plant

    def read_log(self, root_context) -> Log:
        """The logged signals as arrays, one row per sample."""

        def data(name):
            logger = self.loggers.get(name)
            return None if logger is None else logger.FindLog(root_context).data().T.copy()

        nq = self.plant.num_positions()
        x = data("state")
        mode = data("mode")
        return Log(
            times=self.loggers["state"].FindLog(root_context).sample_times().copy(),
            q=x[:, :nq],
            v=x[:, nq:],
            actuation=data("actuation"),
            desired=data("desired"),
            measure=data("measure")[:, 0],
            commanded=data("commanded"),
            mode=None if mode is None else mode[:, 0],
            residual=data("residual"),
        )


def add_closed_loop(builder: DiagramBuilder, scenario: Scenario, *, meshcat=None) -> ClosedLoop:
    """Adds the closed loop ``scenario`` describes to ``builder``; returns its handles.

    Args:
        builder: an empty DiagramBuilder (the model's plant is added to it).
        scenario: the run, as data.
        meshcat: a pydrake Meshcat to visualize in (a SceneGraph and a
            MeshcatVisualizer are added; a model whose geometry a SceneGraph
            cannot hold gets none, and a note says so); None builds no
            visualization.

    Raises:
        FreeswingError: a value the scenario holds cannot be built (an unknown
            frame, an actuator, a limit count), in one sentence.
    """
    check_scenario_argument(scenario, "add_closed_loop")
    model = add_model(builder, scenario.model, scene_graph=meshcat is not None)
    control = control_model(scenario, model)
    plant = model.plant
    source = make_source(scenario.path)
    if scenario.hold.mode == "rest" and scenario.hold_time > 0:
        source = _rest_source(source, model, scenario)
    source.set_name("desired_path")
    builder.AddSystem(source)
    if isinstance(source, RestPathSource):
        builder.Connect(plant.get_state_output_port(), source.GetInputPort("estimated_state"))
    config = dataclasses.replace(scenario.controller, stop_at_singularity=False)
    limits = config.torque_limit_vector(plant.num_actuators())
    if scenario.saturation == "ratings":
        limits = _rating_limits(model)
    state = plant.get_state_output_port()

    stage = {"switch": None, "supervisor": None, "observer": None, "fault": None, "brake": None}
    if scenario.failure is None:
        law = add_cartesian_controller(
            builder,
            plant,
            model.end_effector,
            source,
            config=config,
            control_plant=control.plant,
            control_end_effector=control.end_effector,
        )
        laws = (law,)
        commanded = law.GetOutputPort("actuation")
        measure = law.GetOutputPort("singularity_measure")
    else:
        if scenario.controller_model is not None:
            raise FreeswingError("a scenario with a failure cannot also have a controller_model")
        laws, commanded, measure = _add_laws_and_supervisor(
            builder, model, source, scenario.failure, config, stage
        )
    law_output = commanded
    saturation = None
    if limits is not None:
        saturation = builder.AddNamedSystem("torque_saturation", Saturation(-limits, limits))
        builder.Connect(commanded, saturation.get_input_port())
        commanded = saturation.get_output_port()
    if stage["observer"] is not None:
        builder.Connect(commanded, stage["observer"].GetInputPort("actuation"))
    applied = _add_fault_and_brake(builder, plant, scenario.failure, commanded, stage)
    builder.Connect(applied, plant.get_actuation_input_port())

    period = scenario.simulator.log_period
    ports = {
        "state": state,
        "actuation": applied,
        "commanded": law_output,
        "desired": source.GetOutputPort("desired_state"),
        "measure": measure,
    }
    if stage["supervisor"] is not None:
        ports["mode"] = stage["supervisor"].GetOutputPort("active_mode")
    if stage["observer"] is not None:
        ports["residual"] = stage["observer"].GetOutputPort("residual")
    loggers = {}
    for name, port in ports.items():
        loggers[name] = LogVectorOutput(port, builder, publish_period=period)
        loggers[name].set_name(f"{name}_logger")
    return ClosedLoop(
        model=model,
        control=control,
        source=source,
        laws=laws,
        saturation=saturation,
        visualizer=_add_visualizer(builder, model, meshcat),
        loggers=loggers,
        measure_port=measure,
        applied_actuation_port=applied,
        torque_limits=limits,
        **stage,
    )


def _rating_limits(model: ModelHandles) -> np.ndarray:
    """The actuators' ratings as torque limits (``saturation: ratings``)."""
    ratings = np.asarray(model.ratings, dtype=float)
    if not np.isfinite(ratings).any():
        raise FreeswingError(
            "saturation: ratings needs the actuators' ratings, and this model has none (a URDF "
            "gives them in its transmissions' joints' <limit effort>, read with model.actuators "
            "from_limits too); give controller.torque_limits instead"
        )
    return ratings


def _add_laws_and_supervisor(builder, model, source, failure, config, stage):
    """The fault stage's laws, supervisor and observer; (laws, commanded, measure)."""
    plant, end_effector = model.plant, model.end_effector
    check_failure(failure, plant, end_effector)
    variant = failure.variant
    all_actuated = add_cartesian_controller(
        builder, plant, end_effector, source, config=config, name="all_actuated_law"
    )
    observer = None
    if failure.detection == "observer":
        observer = builder.AddNamedSystem(
            "momentum_observer", MomentumObserver(plant, failure.observer_gain)
        )
        builder.Connect(plant.get_state_output_port(), observer.GetInputPort("estimated_state"))
        supervisor = FailureSupervisor(
            plant,
            detection="observer",
            threshold=failure.threshold,
            check_period=failure.check_period,
        )
    else:
        told = failure.time + failure.told_delay if variant != "no_failure" else np.inf
        supervisor = FailureSupervisor(
            plant, detection="told", actuator=failure.actuator, time=told
        )
    supervisor = builder.AddNamedSystem("failure_supervisor", supervisor)
    if observer is not None:
        builder.Connect(observer.GetOutputPort("residual"), supervisor.GetInputPort("residual"))
    stage.update(supervisor=supervisor, observer=observer)
    laws = [all_actuated]
    if variant == "no_switch":
        return (
            tuple(laws),
            all_actuated.GetOutputPort("actuation"),
            all_actuated.GetOutputPort("singularity_measure"),
        )
    switch = builder.AddNamedSystem("law_switch", PortSwitch(plant.num_actuators()))
    measure_switch = builder.AddNamedSystem("measure_switch", PortSwitch(1))
    builder.Connect(
        all_actuated.GetOutputPort("actuation"), switch.DeclareInputPort("all_actuated")
    )
    builder.Connect(
        all_actuated.GetOutputPort("singularity_measure"),
        measure_switch.DeclareInputPort("all_actuated"),
    )
    for name in actuator_names(plant):
        joint = actuator_joint_name(plant, name)
        if variant == "brake":
            law = builder.AddNamedSystem(
                f"law_{name}_failed", LockedJointController(plant, end_effector, [joint], config)
            )
            _connect_law(builder, law, plant, source)
        else:
            law = add_cartesian_controller(
                builder,
                plant,
                end_effector,
                source,
                config=config,
                passive_joints=[joint],
                name=f"law_{name}_failed",
            )
        builder.Connect(law.GetOutputPort("actuation"), switch.DeclareInputPort(name))
        builder.Connect(
            law.GetOutputPort("singularity_measure"), measure_switch.DeclareInputPort(name)
        )
        laws.append(law)
    for port_switch in (switch, measure_switch):
        builder.Connect(
            supervisor.GetOutputPort("selector"), port_switch.get_port_selector_input_port()
        )
    stage["switch"] = switch
    return tuple(laws), switch.get_output_port(), measure_switch.get_output_port()


def _add_fault_and_brake(builder, plant, failure, commanded, stage):
    """The ActuatorFault (and the brake variant's JointBrake); the port the plant receives."""
    if failure is None:
        return commanded
    brake_gains = BrakeGains(failure.brake_stiffness, failure.brake_damping)
    state = plant.get_state_output_port()
    applied = commanded
    if failure.variant != "no_failure":
        fault = builder.AddNamedSystem(
            "actuator_fault",
            ActuatorFault(plant, failure.actuator, failure.time, failure.mode, brake=brake_gains),
        )
        builder.Connect(applied, fault.GetInputPort("actuation"))
        builder.Connect(state, fault.GetInputPort("estimated_state"))
        applied = fault.GetOutputPort("actuation")
        stage["fault"] = fault
    if failure.variant == "brake":
        brake = builder.AddNamedSystem("joint_brake", JointBrake(plant, brake_gains))
        builder.Connect(applied, brake.GetInputPort("actuation"))
        builder.Connect(state, brake.GetInputPort("estimated_state"))
        builder.Connect(
            stage["supervisor"].GetOutputPort("active_mode"), brake.GetInputPort("active_mode")
        )
        applied = brake.GetOutputPort("actuation")
        stage["brake"] = brake
    return applied


def _add_visualizer(builder, model: ModelHandles, meshcat):
    if meshcat is None or model.scene_graph is None:
        return None
    from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role

    return MeshcatVisualizer.AddToBuilder(
        builder,
        model.scene_graph,
        meshcat,
        MeshcatVisualizerParams(role=Role.kIllustration, publish_period=1 / 32),
    )


def _rest_source(path: CartesianPathSource, model: ModelHandles, scenario: Scenario):
    """The path followed by the rest phase (``hold: rest``): a RestPathSource."""
    if scenario.failure is not None:
        raise FreeswingError("hold: rest cannot be combined with a failure: section")
    passive = list(model.passive_joints)
    if len(passive) != 1:
        raise FreeswingError(
            f"hold: rest damps one passive link; this model has {len(passive)} passive joints "
            f"({', '.join(passive) or 'none'})"
        )
    return RestPathSource(path, model.plant, model.end_effector, passive[0], scenario.hold)
