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
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Annotated

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Joint
from pydrake.systems.framework import Context, DiagramBuilder, OutputPort
from pydrake.systems.primitives import LogVectorOutput, PortSwitch, Saturation

from freeswing.diagrams.models import ModelHandles, add_model, control_model
from freeswing.diagrams.paths import make_source
from freeswing.diagrams.scenario import FailureSpec, Scenario, check_scenario_argument
from freeswing.systems.arguments import Of, check_arguments, check_fields, result_record, shown
from freeswing.systems.controller import CartesianUnderactuatedController, ControllerConfig
from freeswing.systems.dynamics import EndEffector, FreeswingError
from freeswing.systems.faults import (
    ActuatorFault,
    BrakeGains,
    FailureSupervisor,
    JointBrake,
    LockedJointController,
    MomentumObserver,
    ResidualThresholds,
    actuator_joint_name,
    actuator_names,
    threshold_floors,
)
from freeswing.systems.observers import DiscreteMomentumObserver
from freeswing.systems.rest import RestPathSource
from freeswing.systems.sampling import SampleAndHold
from freeswing.systems.sensing import JointStateSensor
from freeswing.systems.trajectories import CartesianPathSource


def _check_builder(builder, who: str) -> None:
    if not isinstance(builder, DiagramBuilder):
        raise FreeswingError(f"{who}(): builder must be a pydrake DiagramBuilder, got {builder!r}")
    if builder.already_built():
        raise FreeswingError(f"{who}(): the DiagramBuilder was built already; use a new one")


def add_cartesian_controller(
    builder: DiagramBuilder,
    plant: MultibodyPlant,
    end_effector: Annotated[EndEffector, Of("plant")],
    source: CartesianPathSource,
    *,
    config: ControllerConfig | None = None,
    control_plant: MultibodyPlant | None = None,
    control_end_effector: Annotated[EndEffector, Of("control_plant")] | None = None,
    passive_joints: str | Joint | Sequence[str | Joint] | None = None,
    name: str = "cartesian_controller",
    state_port: OutputPort | None = None,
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
    (a failed motor). ``state_port`` is what the controller reads as
    ``estimated_state`` (default: the plant's state; a sensor's
    ``measured_state`` for a sampled, noisy loop).
    """
    _check_builder(builder, "add_cartesian_controller")
    if not isinstance(source, CartesianPathSource):
        raise FreeswingError(
            f"source must be a path source (a CartesianPathSource), got {source!r}"
        )
    if not isinstance(name, str) or not name:
        raise FreeswingError(f"name must be a system name (text), got {name!r}")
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
    systems = builder.GetSystems()
    if any(system.get_name() == name for system in systems):
        raise FreeswingError(
            f"add_cartesian_controller: the builder holds a system named {name!r} already"
        )
    top_level = f"::{source.get_name() or '_'}"  # the path of a system in no diagram
    if source not in systems and source.GetSystemPathname() != top_level:
        raise FreeswingError(
            "add_cartesian_controller: source is part of another diagram already; make a new "
            "path source"
        )
    if plant not in systems:
        raise FreeswingError(
            "add_cartesian_controller: plant must be a system of the builder (its state feeds "
            "the controller)"
        )
    if state_port is not None and state_port.get_system() not in systems:
        raise FreeswingError(
            "add_cartesian_controller: state_port must be an output of a system of the builder"
        )
    if (control_plant is None) != (control_end_effector is None):
        raise FreeswingError(
            "add_cartesian_controller: give control_plant and control_end_effector together "
            "(or neither, to control the simulated plant)"
        )
    if control_plant is None:
        control_plant, control_end_effector = plant, end_effector
    states = control_plant.num_multibody_states()
    feed = plant.get_state_output_port() if state_port is None else state_port
    if feed.size() != states or control_plant.num_actuators() != plant.num_actuators():
        raise FreeswingError(
            f"add_cartesian_controller: the controller's model has {states} states and "
            f"{control_plant.num_actuators()} actuators, but it would read {feed.size()} states "
            f"and drive {plant.num_actuators()} actuators"
        )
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
    _connect_law(builder, controller, plant, source, state_port)
    return controller


def _connect_law(builder, law, plant, source, state_port=None):
    state = plant.get_state_output_port() if state_port is None else state_port
    builder.Connect(state, law.GetInputPort("estimated_state"))
    builder.Connect(source.GetOutputPort("desired_state"), law.GetInputPort("desired_state"))
    builder.Connect(
        source.GetOutputPort("desired_acceleration"), law.GetInputPort("desired_acceleration")
    )


def check_failure(
    failure: FailureSpec, plant: MultibodyPlant, end_effector: Annotated[EndEffector, Of("plant")]
):
    """Raises FreeswingError (one sentence) unless ``failure`` can be run on ``plant``.

    An unknown actuator is named with the plant's actuators and the joints that
    are already passive (they have none to fail).
    """
    names = actuator_names(plant)
    if failure.actuator not in names:
        actuated = {
            plant.get_joint_actuator(i).joint().index() for i in plant.GetJointActuatorIndices()
        }
        passive = [
            plant.get_joint(i).name()
            for i in plant.GetJointIndices()
            if plant.get_joint(i).num_velocities() > 0 and i not in actuated
        ]
        raise FreeswingError(
            f"failure.actuator {failure.actuator!r} is not an actuator of the model; its "
            f"actuators are {', '.join(names) or 'none'}, and "
            + (
                f"{', '.join(passive)} {'is' if len(passive) == 1 else 'are'} already passive"
                if passive
                else "no joint is passive yet"
            )
        )
    live = plant.num_actuators() - 1
    if live < end_effector.m:
        raise FreeswingError(
            f"failing {failure.actuator} leaves r = {live} working actuators for "
            f"m = {end_effector.m} controlled coordinates ({end_effector.axis_names}); "
            "Cartesian control needs r >= m (Assumption 1)"
        )


@result_record("freeswing.runner.run() (a Run's log)")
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
        threshold: (N, nv) its threshold per coordinate (inf off the
            actuators), None without a threshold rule.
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
    threshold: np.ndarray | None = None

    def __post_init__(self):
        check_fields(self)
        # An error inside one logger's publish (a run stopped at its first sample)
        # leaves the loggers before it one sample ahead: keep the samples all hold.
        arrays = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        arrays = {name: np.asarray(a) for name, a in arrays.items() if a is not None}
        for name, array in arrays.items():
            ndim = 1 if name in ("times", "measure", "mode") else 2
            if array.ndim != ndim:
                shape = "(N,)" if ndim == 1 else "(N, k)"
                raise FreeswingError(
                    f"Log(): {name} must be an array of shape {shape}, one row per sample, got "
                    f"shape {array.shape}"
                )
        n = min(len(a) for a in arrays.values())
        longest = max(arrays, key=lambda name: len(arrays[name]))
        if len(arrays[longest]) > n + 1:  # more than a logger one sample ahead
            shortest = min(arrays, key=lambda name: len(arrays[name]))
            raise FreeswingError(
                f"Log(): every signal has one row per sample, got {len(arrays[longest])} rows of "
                f"{longest} and {n} of {shortest}"
            )
        for name, array in arrays.items():
            if len(array) != n:
                object.__setattr__(self, name, array[:n])
        times = np.asarray(self.times, dtype=float)
        if not np.isfinite(times).all() or np.any(np.diff(times) < 0.0):
            raise FreeswingError(
                f"Log(): times must be finite and not decrease, got {shown(times)}"
            )
        for name in ("q", "v"):
            if not np.isfinite(np.asarray(getattr(self, name), dtype=float)).all():
                raise FreeswingError(
                    f"Log(): {name} must be finite (states an arm can be in), got "
                    f"{shown(getattr(self, name))}"
                )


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
        sensor: the JointStateSensor the laws read (None: they read the
            plant's state).
        hold: the SampleAndHold of a sampled controller (None: continuous).
        thresholds: the observer's ResidualThresholds (None: a fixed one).
    """

    model: ModelHandles
    control: ModelHandles
    source: CartesianPathSource
    laws: tuple
    switch: PortSwitch | None
    supervisor: FailureSupervisor | None
    observer: MomentumObserver | DiscreteMomentumObserver | None
    fault: ActuatorFault | None
    brake: JointBrake | None
    saturation: Saturation | None
    visualizer: object | None
    loggers: dict
    measure_port: object
    applied_actuation_port: object
    torque_limits: np.ndarray | None = None
    sensor: object | None = None
    hold: object | None = None
    thresholds: object | None = None

    @property
    def plant(self) -> MultibodyPlant:
        return self.model.plant

    def read_log(self, root_context: Context) -> Log:
        """The logged signals as arrays, one row per sample, from the root Context of the
        diagram the loop was built in."""
        try:
            self.loggers["state"].FindLog(root_context)
        except RuntimeError:
            raise FreeswingError(
                "read_log(): root_context must be the root Context of the diagram the loop "
                f"was built in, got {shown(root_context)}"
            ) from None

        def data(name):
            logger = self.loggers.get(name)
            return None if logger is None else logger.FindLog(root_context).data().T.copy()

        nq = self.plant.num_positions()
        x = data("state")
        mode = data("mode")
        # The run up to its last finite state: a state gone non-finite ended it (the
        # integrator's failure says so), and a Log holds states an arm can be in.
        finite = np.isfinite(x).all(axis=1)
        rows = len(x) if finite.all() else int(np.argmin(finite))

        def cut(array):
            return None if array is None else array[:rows]

        return Log._make(
            times=self.loggers["state"].FindLog(root_context).sample_times()[:rows].copy(),
            q=x[:rows, :nq],
            v=x[:rows, nq:],
            actuation=cut(data("actuation")),
            desired=cut(data("desired")),
            measure=data("measure")[:rows, 0],
            commanded=cut(data("commanded")),
            mode=None if mode is None else mode[:rows, 0],
            residual=cut(data("residual")),
            threshold=cut(data("threshold")),
        )


def add_closed_loop(
    builder: DiagramBuilder, scenario: Scenario, *, meshcat: Meshcat | None = None
) -> ClosedLoop:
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
    _check_builder(builder, "add_closed_loop")
    check_scenario_argument(scenario, "add_closed_loop")
    if meshcat is not None and not isinstance(meshcat, Meshcat):
        raise FreeswingError(f"meshcat must be a pydrake Meshcat or None, got {meshcat!r}")
    model = add_model(builder, scenario.model, scene_graph=meshcat is not None)
    control = control_model(scenario, model)
    plant = model.plant
    source = make_source(scenario.path)
    if scenario.hold.mode == "rest" and scenario.hold_time > 0:
        source = _rest_source(source, model, scenario)
    source.set_name("desired_path")
    builder.AddSystem(source)
    # A sampled controller: the laws stay continuous (pure functions of their
    # inputs) and one SampleAndHold after them evaluates the law in use once per period.
    period = scenario.controller.period
    config = dataclasses.replace(scenario.controller, stop_at_singularity=False, period=0.0)
    limits = config.torque_limit_vector(plant.num_actuators())
    if scenario.saturation == "ratings":
        limits = _rating_limits(model)
    state = plant.get_state_output_port()
    sensor, measured = _add_sensor(builder, plant, scenario)
    if isinstance(source, RestPathSource):
        builder.Connect(measured, source.GetInputPort("estimated_state"))

    stage = {
        "switch": None,
        "supervisor": None,
        "observer": None,
        "fault": None,
        "brake": None,
        "thresholds": None,
    }
    if scenario.failure is None:
        law = add_cartesian_controller(
            builder,
            plant,
            model.end_effector,
            source,
            config=config,
            control_plant=control.plant,
            control_end_effector=control.end_effector,
            state_port=measured,
        )
        laws = (law,)
        commanded = law.GetOutputPort("actuation")
        measure = law.GetOutputPort("singularity_measure")
    else:
        laws, commanded, measure = _add_laws_and_supervisor(
            builder, model, control, source, scenario, config, stage, measured
        )
    hold = None
    if period > 0.0:
        hold = builder.AddNamedSystem(
            "sample_and_hold",
            SampleAndHold(period, {"actuation": plant.num_actuators(), "singularity_measure": 1}),
        )
        builder.Connect(commanded, hold.GetInputPort("actuation"))
        builder.Connect(measure, hold.GetInputPort("singularity_measure"))
        commanded = hold.GetOutputPort("actuation")
        measure = hold.GetOutputPort("singularity_measure")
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
        if stage["thresholds"] is not None:
            ports["threshold"] = stage["observer"].GetOutputPort("threshold")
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
        sensor=sensor,
        hold=hold,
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


def _add_sensor(builder, plant, scenario):
    """The JointStateSensor of a sampled loop with noise or delay; (sensor, measured state)."""
    sensing, period = scenario.sensing, scenario.controller.period
    if not sensing.active:
        return None, plant.get_state_output_port()
    nq, nv = plant.num_positions(), plant.num_velocities()
    sensor = builder.AddNamedSystem(
        "joint_state_sensor",
        JointStateSensor(
            plant,
            period,
            position_std=_per_coordinate(sensing.position_std, nq, "sensing.position_std"),
            velocity_std=_per_coordinate(sensing.velocity_std, nv, "sensing.velocity_std"),
            delay=sensing.delay,
            seed=sensing.seed,
        ),
    )
    builder.Connect(plant.get_state_output_port(), sensor.GetInputPort("state"))
    return sensor, sensor.GetOutputPort("measured_state")


def _per_coordinate(values, size: int, key: str) -> np.ndarray:
    """A sensing list (empty, one value, or one per coordinate) as ``size`` values."""
    if not values:
        return np.zeros(size)
    if len(values) not in (1, size):
        raise FreeswingError(
            f"{key} must hold 1 or {size} values (one per coordinate), got {values!r}"
        )
    return np.broadcast_to(np.asarray(values, dtype=float), (size,)).copy()


def observer_thresholds(failure: FailureSpec, model: ModelHandles, scenario: Scenario):
    """The observer's ResidualThresholds for ``failure``, or None where one fixed value (the
    scalar ``failure.threshold``) is the whole rule: no rated actuator, no load or noise part."""
    plant = model.plant
    fixed = threshold_floors(model.ratings, failure.threshold_rating_fraction, failure.threshold)
    noise = scenario.sensing.velocity_std and failure.threshold_noise_sigmas > 0.0
    if np.all(fixed == failure.threshold) and failure.threshold_load_fraction == 0.0 and not noise:
        return None
    return ResidualThresholds(
        fixed=fixed,
        load_fraction=failure.threshold_load_fraction,
        noise_sigmas=failure.threshold_noise_sigmas,
        velocity_std=_per_coordinate(
            scenario.sensing.velocity_std, plant.num_velocities(), "sensing.velocity_std"
        ),
    )


def _add_laws_and_supervisor(builder, model, control, source, scenario, config, stage, measured):
    """The fault stage's laws, supervisor and observer; (laws, commanded, measure).

    The laws and the observer believe ``control`` (the scenario's
    controller_model, else the simulated model) and read ``measured``.
    """
    failure = scenario.failure
    plant, end_effector = model.plant, model.end_effector
    check_failure(failure, plant, end_effector)
    if control is not model:
        check_failure(failure, control.plant, control.end_effector)
    believed, believed_end_effector = control.plant, control.end_effector
    variant = failure.variant
    all_actuated = add_cartesian_controller(
        builder,
        plant,
        end_effector,
        source,
        config=config,
        control_plant=believed,
        control_end_effector=believed_end_effector,
        name="all_actuated_law",
        state_port=measured,
    )
    observer = thresholds = None
    period = scenario.controller.period
    if failure.detection == "observer":
        thresholds = observer_thresholds(failure, model, scenario)
        if period > 0.0:
            system = DiscreteMomentumObserver(
                believed,
                failure.observer_gain,
                period,
                thresholds=thresholds,
                delayed_state=scenario.sensing.delay,
            )
        else:
            system = MomentumObserver(believed, failure.observer_gain, thresholds)
        observer = builder.AddNamedSystem("momentum_observer", system)
        builder.Connect(measured, observer.GetInputPort("estimated_state"))
        supervisor = FailureSupervisor(
            plant,
            detection="observer",
            threshold=None if thresholds is not None else failure.threshold,
            check_period=period if period > 0.0 else failure.check_period,
            threshold_input=thresholds is not None,
        )
    else:
        told = failure.time + failure.told_delay if variant != "no_failure" else np.inf
        supervisor = FailureSupervisor(
            plant, detection="told", actuator=failure.actuator, time=told
        )
    supervisor = builder.AddNamedSystem("failure_supervisor", supervisor)
    if observer is not None:
        builder.Connect(observer.GetOutputPort("residual"), supervisor.GetInputPort("residual"))
        if thresholds is not None:
            builder.Connect(
                observer.GetOutputPort("threshold"), supervisor.GetInputPort("threshold")
            )
    stage.update(supervisor=supervisor, observer=observer, thresholds=thresholds)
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
                f"law_{name}_failed",
                LockedJointController(believed, believed_end_effector, [joint], config),
            )
            _connect_law(builder, law, plant, source, measured)
        else:
            law = add_cartesian_controller(
                builder,
                plant,
                end_effector,
                source,
                config=config,
                control_plant=believed,
                control_end_effector=believed_end_effector,
                passive_joints=[joint],
                name=f"law_{name}_failed",
                state_port=measured,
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


check_arguments(globals())
