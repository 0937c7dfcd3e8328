"""The sampled law (ControllerConfig.period) and the JointStateSensor."""

import dataclasses

import numpy as np
import pytest
from pydrake.math import RotationMatrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Sine
from test_controller import singular_configuration
from test_tasks import Q_NOMINAL, end_effector, spatial_arm

from freeswing.diagrams.arm import make_arm_plant, preset
from freeswing.systems.controller import CartesianUnderactuatedController, ControllerConfig
from freeswing.systems.dynamics import DynamicSingularityError, FreeswingError
from freeswing.systems.sensing import JointStateSensor
from freeswing.systems.trajectories import StraightLineSource

PERIOD = 0.01


def fix(controller, context, x, desired_state, desired_acc):
    controller.GetInputPort("estimated_state").FixValue(context, x)
    controller.GetInputPort("desired_state").FixValue(context, desired_state)
    controller.GetInputPort("desired_acceleration").FixValue(context, desired_acc)


@pytest.mark.parametrize("kind", ["position", "pose"])
@pytest.mark.parametrize("posture", [0.0, 4.0])
def test_an_update_holds_the_continuous_law_at_its_inputs(kind, posture):
    plant, frame = spatial_arm(passive=(3,))
    ee = end_effector(frame, kind, (0, 1, 2) if kind == "position" else (0, 2))
    config = ControllerConfig(posture_frequency=posture, posture=(Q_NOMINAL - 0.1).tolist())
    continuous = CartesianUnderactuatedController(plant, ee, config)
    sampled = CartesianUnderactuatedController(
        plant, ee, dataclasses.replace(config, period=PERIOD)
    )
    assert sampled.period == PERIOD and continuous.period == 0.0
    c_continuous, c_sampled = continuous.CreateDefaultContext(), sampled.CreateDefaultContext()
    rng = np.random.default_rng(2)
    held = sampled.GetOutputPort("actuation")
    for _ in range(3):
        x = np.concatenate([Q_NOMINAL + rng.uniform(-0.3, 0.3, 7), rng.uniform(-1, 1, 7)])
        desired_state = rng.uniform(-1, 1, ee.desired_state_size)
        desired_acc = rng.uniform(-1, 1, ee.desired_acceleration_size)
        fix(continuous, c_continuous, x, desired_state, desired_acc)
        fix(sampled, c_sampled, x, desired_state, desired_acc)
        before = held.Eval(c_sampled).copy()
        c_sampled.SetDiscreteState(sampled.EvalUniquePeriodicDiscreteUpdate(c_sampled))
        tau = continuous.GetOutputPort("actuation").Eval(c_continuous)
        assert not np.array_equal(before, tau)  # the held value was another one
        np.testing.assert_array_equal(held.Eval(c_sampled), tau)
        np.testing.assert_array_equal(
            sampled.GetOutputPort("singularity_measure").Eval(c_sampled),
            continuous.GetOutputPort("singularity_measure").Eval(c_continuous),
        )
        # The inputs change: the held output does not (until the next update).
        fix(sampled, c_sampled, x + 0.1, desired_state, desired_acc)
        np.testing.assert_array_equal(held.Eval(c_sampled), tau)


def test_a_sampled_controller_in_a_simulation_holds_each_sample():
    """Plant driven open-loop by sines; at each sample the held torque is the continuous law's
    at that instant's inputs, and it stays so until the next sample."""
    plant, frame = spatial_arm(passive=(3,))
    ee = end_effector(frame, "pose", (0, 2))
    config = ControllerConfig(posture_frequency=4.0)
    builder = DiagramBuilder()
    builder.AddSystem(plant)
    sampled = builder.AddSystem(
        CartesianUnderactuatedController(plant, ee, dataclasses.replace(config, period=PERIOD))
    )
    continuous = builder.AddSystem(CartesianUnderactuatedController(plant, ee, config))
    R_start = RotationMatrix.MakeXRotation(0.3)
    path = builder.AddSystem(
        StraightLineSource(
            (0.3, 0.5),
            (0.1, 0.7),
            0.2,
            R_start=R_start,
            R_end=RotationMatrix.MakeYRotation(0.5) @ R_start,
        )
    )
    drive = builder.AddSystem(Sine(np.full(6, 3.0), np.linspace(5, 15, 6), np.zeros(6)))
    builder.Connect(drive.get_output_port(0), plant.get_actuation_input_port())
    for controller in (sampled, continuous):
        builder.Connect(plant.get_state_output_port(), controller.GetInputPort("estimated_state"))
        builder.Connect(
            path.GetOutputPort("desired_state"), controller.GetInputPort("desired_state")
        )
        builder.Connect(
            path.GetOutputPort("desired_acceleration"),
            controller.GetInputPort("desired_acceleration"),
        )
    diagram = builder.Build()
    simulator = Simulator(diagram)
    root = simulator.get_mutable_context()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(root), Q_NOMINAL)
    simulator.Initialize()
    held, law = (c.GetOutputPort("actuation") for c in (sampled, continuous))

    def outputs():
        return (
            held.Eval(sampled.GetMyContextFromRoot(root)).copy(),
            law.Eval(continuous.GetMyContextFromRoot(root)).copy(),
        )

    tau_held, tau = outputs()
    np.testing.assert_array_equal(tau_held, tau)  # sampled at initialization: defined at t = 0
    for k in range(1, 25):
        simulator.AdvanceTo(k * PERIOD - 0.5 * PERIOD)  # between samples: the last one held
        between_held, between = outputs()
        np.testing.assert_array_equal(between_held, tau_held)
        assert np.abs(between - tau_held).max() > 1e-6  # while the law itself moves on
        simulator.AdvanceTo(k * PERIOD)
        simulator.AdvancePendingEvents()  # the update at t_k
        tau_held, tau = outputs()
        np.testing.assert_allclose(tau_held, tau, rtol=0, atol=1e-12 * np.abs(tau).max())


@pytest.mark.parametrize(
    "period, message",
    [
        (-1e-3, r"period must be a finite number >= 0, got -0.001"),
        (float("inf"), r"period must be a finite number >= 0"),
        ("fast", r"period must be a number, got 'fast'"),
    ],
)
def test_config_refuses_bad_periods(period, message):
    with pytest.raises(FreeswingError, match=message):
        ControllerConfig(period=period)


def test_a_sampled_controller_stops_at_a_singularity_at_the_update():
    params = preset("I", passive=3)
    plant, arm = make_arm_plant(params)
    controller = CartesianUnderactuatedController(
        plant, arm.end_effector, ControllerConfig(period=PERIOD)
    )
    context = controller.CreateDefaultContext()
    q = singular_configuration(params)
    fix(controller, context, np.concatenate([q, np.zeros(3)]), np.zeros(4), np.zeros(2))
    with pytest.raises(DynamicSingularityError, match=r"det\(D D\^T\)"):
        controller.ExecuteInitializationEvents(context)
    with pytest.raises(DynamicSingularityError, match=r"det\(D D\^T\)"):
        controller.EvalUniquePeriodicDiscreteUpdate(context)


def test_a_posture_latched_at_initialization_with_the_first_sample():
    plant, frame = spatial_arm()
    ee = end_effector(frame, "position")
    controller = CartesianUnderactuatedController(
        plant, ee, ControllerConfig(posture_frequency=4.0, period=PERIOD)
    )
    reference = CartesianUnderactuatedController(
        plant, ee, ControllerConfig(posture_frequency=4.0, posture=(Q_NOMINAL + 0.2).tolist())
    )
    context, reference_context = controller.CreateDefaultContext(), reference.CreateDefaultContext()
    x = np.concatenate([Q_NOMINAL + 0.2, np.full(7, 0.3)])
    for system, system_context in ((controller, context), (reference, reference_context)):
        fix(system, system_context, x, np.full(6, 0.2), np.zeros(3))
    controller.ExecuteInitializationEvents(context)
    np.testing.assert_array_equal(controller.posture(context), Q_NOMINAL + 0.2)
    np.testing.assert_array_equal(
        controller.GetOutputPort("actuation").Eval(context),
        reference.GetOutputPort("actuation").Eval(reference_context),
    )
    # A later update keeps the posture.
    fix(controller, context, x + 0.05, np.full(6, 0.2), np.zeros(3))
    context.SetDiscreteState(controller.EvalUniquePeriodicDiscreteUpdate(context))
    np.testing.assert_array_equal(controller.posture(context), Q_NOMINAL + 0.2)


# ---------------------------------------------------------------------------
# JointStateSensor.
# ---------------------------------------------------------------------------


def sensed_run(seed, *, delay=False, position_std=0.01, velocity_std=0.05, steps=30):
    """Samples of the sensor on a pendulum-like arm falling freely, and the true states."""
    plant, _ = make_arm_plant(preset("I", passive=3, plane="vertical"))
    builder = DiagramBuilder()
    builder.AddSystem(plant)
    sensor = builder.AddSystem(
        JointStateSensor(
            plant,
            PERIOD,
            position_std=position_std,
            velocity_std=velocity_std,
            delay=delay,
            seed=seed,
        )
    )
    builder.Connect(plant.get_state_output_port(), sensor.get_input_port())
    builder.ExportInput(plant.get_actuation_input_port(), "actuation")
    diagram = builder.Build()
    simulator = Simulator(diagram)
    root = simulator.get_mutable_context()
    diagram.get_input_port(0).FixValue(root, np.zeros(2))
    plant.SetPositions(plant.GetMyMutableContextFromRoot(root), [0.3, -0.4, 0.5])
    simulator.Initialize()
    measured, true = [], []
    for k in range(steps):
        simulator.AdvanceTo(k * PERIOD)
        simulator.AdvancePendingEvents()
        measured.append(sensor.get_output_port().Eval(sensor.GetMyContextFromRoot(root)).copy())
        true.append(plant.GetMyContextFromRoot(root).get_continuous_state_vector().CopyToVector())
    return np.array(measured), np.array(true)


def test_the_sensor_is_repeatable_per_seed():
    first, true = sensed_run(seed=7)
    again, _ = sensed_run(seed=7)
    other, _ = sensed_run(seed=8)
    np.testing.assert_array_equal(first, again)
    assert np.abs(first - other).min() > 0.0
    noise = first - true
    assert np.abs(noise).max() > 0.0
    # Position and velocity noise at their own scales (30 x 3 draws each).
    assert 0.005 < noise[:, :3].std() < 0.02
    assert 0.025 < noise[:, 3:].std() < 0.1


def test_without_noise_the_sensor_is_a_zero_order_hold_and_the_delay_one_sample():
    exact, true = sensed_run(seed=0, position_std=0.0, velocity_std=0.0)
    np.testing.assert_array_equal(exact, true)
    delayed, true_again = sensed_run(seed=0, delay=True, position_std=0.0, velocity_std=0.0)
    np.testing.assert_array_equal(true_again, true)
    np.testing.assert_array_equal(delayed[1:], true[:-1])  # one sample old
    np.testing.assert_array_equal(delayed[0], true[0])  # the first sample is its own
    assert np.abs(delayed[1:] - true[1:]).max() > 1e-4  # and the delay is visible


def test_sensor_contexts_draw_independently():
    """The generator is Context state: fresh contexts repeat, a clone keeps its own copy."""
    plant, _ = make_arm_plant(preset("I"))
    sensor = JointStateSensor(plant, PERIOD, position_std=0.1, velocity_std=0.1, seed=3)
    first, second = sensor.CreateDefaultContext(), sensor.CreateDefaultContext()
    port = sensor.get_output_port()
    for context in (first, second):
        sensor.get_input_port().FixValue(context, np.zeros(6))
        sensor.ExecuteInitializationEvents(context)
    np.testing.assert_array_equal(port.Eval(first), port.Eval(second))
    clone = first.Clone()

    def three_samples(context):
        simulator = Simulator(sensor, context)
        samples = []
        for k in range(3):
            simulator.AdvanceTo(k * PERIOD)
            simulator.AdvancePendingEvents()
            samples.append(port.Eval(context).copy())
        return np.array(samples)

    from_first = three_samples(first)
    assert not np.array_equal(from_first[0], from_first[1])  # the draws move on
    np.testing.assert_array_equal(three_samples(clone), from_first)  # not first's generator


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(period=0.0), "period must be a positive number of seconds, got 0.0"),
        (dict(period=-1.0), "period must be a positive number of seconds"),
        (dict(position_std=-0.1), r"position_std must be one finite number >= 0 or 3"),
        (dict(velocity_std=[0.1, 0.2]), r"velocity_std must be one finite number >= 0 or 3"),
        (dict(seed=-1), "seed must be a whole number within 0..999999999999999999, got -1"),
        (dict(seed=1.5), "seed must be a whole number within 0..999999999999999999, got 1.5"),
        (dict(delay="yes"), "delay must be true or false"),
    ],
)
def test_bad_sensor_settings(kwargs, message):
    plant, _ = make_arm_plant(preset("I"))
    arguments = {"period": PERIOD, **kwargs}
    period = arguments.pop("period")
    with pytest.raises(FreeswingError, match=message):
        JointStateSensor(plant, period, **arguments)
