"""The fault systems in isolation: FixValue on the inputs, step a Simulator over t_fail."""

import numpy as np
import pytest
from planar_reference import coriolis, gravity, mass_matrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, InputPortIndex
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, PortSwitch

from freeswing.diagrams.arm import make_arm_plant, preset
from freeswing.systems.dynamics import FreeswingError
from freeswing.systems.faults import (
    ActuatorFault,
    ActuatorSaturation,
    BrakeGains,
    FailureSupervisor,
    JointBrake,
    MomentumObserver,
    actuator_joint_name,
    actuator_names,
    saturation_counts,
)

T_FAIL = 0.3


@pytest.fixture(scope="module")
def full_arm():
    """The paper's Table-I arm, vertical plane, with a motor on every joint."""
    params = preset("I", passive=(), plane="vertical")
    plant, arm = make_arm_plant(params)
    return params, plant, arm


def test_a_fully_actuated_preset_names_its_motors(full_arm):
    params, plant, _ = full_arm
    assert params.passive == () and params.active == (1, 2, 3)
    assert actuator_names(plant) == ["motor1", "motor2", "motor3"]
    assert actuator_joint_name(plant, "motor3") == "joint3"


def run_fault(fault, tau, x=None):
    """A Simulator on the fault alone, its inputs fixed; returns (simulator, context)."""
    simulator = Simulator(fault)
    context = simulator.get_mutable_context()
    fault.GetInputPort("actuation").FixValue(context, tau)
    if x is not None:
        fault.GetInputPort("estimated_state").FixValue(context, x)
    simulator.Initialize()
    return simulator, context


@pytest.mark.parametrize("mode", ["free_swinging", "stuck", "locked"])
def test_the_fault_changes_only_the_failed_torque_and_only_from_t_fail(full_arm, mode):
    _, plant, _ = full_arm
    fault = ActuatorFault(plant, "motor2", T_FAIL, mode, brake=BrakeGains(1e4, 100.0))
    tau = np.array([1.5, -2.5, 3.5])
    x = np.array([0.1, 0.2, 0.3, 0.4, -0.7, 0.6])  # q, v: joint 2 turns at -0.7 rad/s
    simulator, context = run_fault(fault, tau, x)
    output = fault.GetOutputPort("actuation")
    simulator.AdvanceTo(T_FAIL - 1e-3)
    np.testing.assert_array_equal(output.Eval(context), tau)  # healthy: passes through
    simulator.AdvanceTo(T_FAIL)
    # At t_fail itself the torque is still the commanded one: Drake handles the
    # events at t_fail at the start of the next step.
    np.testing.assert_array_equal(output.Eval(context), tau)
    simulator.AdvanceTo(T_FAIL + 1e-9)
    after = output.Eval(context)
    np.testing.assert_array_equal(after[[0, 2]], tau[[0, 2]])  # the others untouched
    expected = {"free_swinging": 0.0, "stuck": -2.5, "locked": -1e4 * -0.7e-9 - 100.0 * -0.7}
    assert after[1] == pytest.approx(expected[mode], rel=1e-12, abs=1e-12)
    # Later, with a new command: free swinging stays 0, stuck holds tau(t_fail),
    # locked brakes: tau = -Kb (q - q(t_fail)) - Db v with q - q(t_fail) = v t.
    new_tau = np.array([-4.0, 7.0, 0.25])
    fault.GetInputPort("actuation").FixValue(context, new_tau)
    simulator.AdvanceTo(T_FAIL + 0.2)
    later = output.Eval(context)
    np.testing.assert_array_equal(later[[0, 2]], new_tau[[0, 2]])
    expected = {
        "free_swinging": 0.0,
        "stuck": -2.5,
        "locked": -1e4 * (-0.7 * 0.2) - 100.0 * -0.7,
    }[mode]
    assert later[1] == pytest.approx(expected, rel=1e-12, abs=1e-12)


def test_a_fault_at_time_zero_acts_from_the_first_step(full_arm):
    _, plant, _ = full_arm
    fault = ActuatorFault(plant, "motor1", 0.0)
    simulator, context = run_fault(fault, [5.0, 6.0, 7.0])
    simulator.AdvanceTo(1e-6)
    np.testing.assert_array_equal(fault.GetOutputPort("actuation").Eval(context), [0, 6, 7])


def test_a_locked_joint_is_held_where_a_free_one_swings(full_arm):
    """The fault feeding the plant, no other torque: gravity swings joint 3 unless braked."""
    _, plant_template, _ = full_arm
    final = {}
    for mode in ("free_swinging", "locked"):
        builder = DiagramBuilder()
        plant, _ = make_arm_plant(preset("I", passive=(), plane="vertical"))
        builder.AddSystem(plant)
        fault = builder.AddSystem(ActuatorFault(plant, "motor3", T_FAIL, mode))
        # Motors 1 and 2 hold the arm still against gravity only roughly: give none.
        zero = builder.AddSystem(ConstantVectorSource(np.zeros(3)))
        builder.Connect(zero.get_output_port(), fault.GetInputPort("actuation"))
        builder.Connect(plant.get_state_output_port(), fault.GetInputPort("estimated_state"))
        builder.Connect(fault.GetOutputPort("actuation"), plant.get_actuation_input_port())
        logger = LogVectorOutput(plant.get_state_output_port(), builder, publish_period=0.01)
        diagram = builder.Build()
        simulator = Simulator(diagram)
        context = simulator.get_mutable_context()
        plant.SetPositions(plant.GetMyMutableContextFromRoot(context), [0.0, 0.0, 0.0])
        simulator.AdvanceTo(T_FAIL + 0.5)
        log = logger.FindLog(context)
        q3 = log.data()[2]
        at_fail = np.interp(T_FAIL, log.sample_times(), q3)
        final[mode] = np.abs(q3[log.sample_times() > T_FAIL + 0.05] - at_fail).max()
    # Braked: the 1e4 N m/rad brake holds joint 3 against the falling arm.
    assert final["locked"] < 0.02
    assert final["free_swinging"] > 0.3


def test_bad_faults_fail_in_one_sentence(full_arm):
    _, plant, _ = full_arm
    valid = "no actuator named 'motor4'; its actuators are: motor1, motor2, motor3"
    with pytest.raises(FreeswingError, match=valid):
        ActuatorFault(plant, "motor4", 1.0)
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(
            FreeswingError, match="(t_fail|the failure time) must be a finite number"
        ):
            ActuatorFault(plant, "motor3", bad)
    with pytest.raises(FreeswingError, match="unknown fault mode 'jammed'"):
        ActuatorFault(plant, "motor3", 1.0, "jammed")
    with pytest.raises(FreeswingError, match="brake stiffness must be positive"):
        BrakeGains(stiffness=0.0)


def test_saturation_clips_and_flags_each_actuator(full_arm):
    _, plant, _ = full_arm
    saturation = ActuatorSaturation(plant, [10.0, 5.0, np.inf])
    context = saturation.CreateDefaultContext()
    saturation.GetInputPort("actuation").FixValue(context, [12.0, -5.0, -1e6])
    np.testing.assert_array_equal(
        saturation.GetOutputPort("actuation").Eval(context), [10.0, -5.0, -1e6]
    )
    np.testing.assert_array_equal(saturation.GetOutputPort("saturated").Eval(context), [1, 0, 0])
    assert saturation_counts([[1, 0, 0], [1, 1, 0], [0, 0, 0]]).tolist() == [2, 1, 0]
    with pytest.raises(FreeswingError, match="torque limits must be a positive number or 3"):
        ActuatorSaturation(plant, [10.0, -1.0, 1.0])


def test_the_brake_engages_on_the_supervisors_mode(full_arm):
    _, plant, _ = full_arm
    brake = JointBrake(plant, BrakeGains(2e3, 50.0))
    simulator = Simulator(brake)
    context = simulator.get_mutable_context()
    tau = np.array([1.0, 2.0, 3.0])
    brake.GetInputPort("actuation").FixValue(context, tau)
    brake.GetInputPort("estimated_state").FixValue(context, [0, 0, 0, 0.5, 0.25, -2.0])
    brake.GetInputPort("active_mode").FixValue(context, [0.0])
    simulator.AdvanceTo(0.1)
    np.testing.assert_array_equal(brake.GetOutputPort("actuation").Eval(context), tau)
    brake.GetInputPort("active_mode").FixValue(context, [3.0])  # actuator 2 (motor3) failed
    simulator.AdvanceTo(0.15)
    out = brake.GetOutputPort("actuation").Eval(context)
    np.testing.assert_array_equal(out[:2], tau[:2])
    assert out[2] == pytest.approx(-2e3 * (-2.0 * 0.05) - 50.0 * -2.0, rel=1e-12)


def reference_momentum_terms(params, q, v):
    """M, F = C v + G and Mdot v from the closed form (complex step for Mdot)."""
    L, m = np.array(params.lengths), np.array(params.masses)
    M = mass_matrix(L, m, q)
    F = coriolis(L, m, q, v) + gravity(L, m, q, params.gravity_vector[:2])
    h = 1e-30
    Mdot = mass_matrix(L, m, q + 1j * h * v).imag / h
    return M, F, Mdot @ v


def test_the_observer_integrates_the_momentum_balance(full_arm):
    """dz/dt = B tau_cmd - F + Mdot v - r and r = K (z - M v), against the closed form."""
    params, plant, _ = full_arm
    gain = 40.0
    observer = MomentumObserver(plant, gain)
    context = observer.CreateDefaultContext()
    rng = np.random.default_rng(8)
    for _ in range(5):
        q, v = rng.uniform(-np.pi, np.pi, 3), rng.uniform(-4, 4, 3)
        tau, z = rng.uniform(-20, 20, 3), rng.uniform(-5, 5, 3)
        observer.GetInputPort("estimated_state").FixValue(context, np.concatenate([q, v]))
        observer.GetInputPort("actuation").FixValue(context, tau)
        context.SetContinuousState(z)
        M, F, Mdot_v = reference_momentum_terms(params, q, v)
        r = gain * (z - M @ v)
        np.testing.assert_allclose(observer.GetOutputPort("residual").Eval(context), r, atol=1e-9)
        zdot = observer.EvalTimeDerivatives(context).CopyToVector()
        np.testing.assert_allclose(zdot, tau - F + Mdot_v - r, atol=1e-8)
    # The initialization event starts it at z = M(q0) v0: no residual at t = 0.
    observer.ExecuteInitializationEvents(context)
    np.testing.assert_allclose(observer.GetOutputPort("residual").Eval(context), 0, atol=1e-12)


def test_the_residual_is_the_missing_torque_through_a_first_order_lag(full_arm):
    """Whatever the arm does, r(t) = B (tau_cmd - tau_actual) (1 - exp(-K t)).

    The plant swings under gravity with a constant torque; the observer is told
    a different one. The identity holds along any motion, so the swinging arm
    (q1 turning through large angles) tests the observer's model of M, F, Mdot v.
    """
    gain = 25.0
    builder = DiagramBuilder()
    plant, _ = make_arm_plant(preset("I", passive=(), plane="vertical"))
    builder.AddSystem(plant)
    applied = np.array([2.0, -1.0, 0.5])
    missing = np.array([0.0, 0.0, 3.0])  # motor3's torque did not arrive
    actual = builder.AddSystem(ConstantVectorSource(applied))
    commanded = builder.AddSystem(ConstantVectorSource(applied + missing))
    observer = builder.AddSystem(MomentumObserver(plant, gain))
    builder.Connect(actual.get_output_port(), plant.get_actuation_input_port())
    builder.Connect(commanded.get_output_port(), observer.GetInputPort("actuation"))
    builder.Connect(plant.get_state_output_port(), observer.GetInputPort("estimated_state"))
    logger = LogVectorOutput(observer.GetOutputPort("residual"), builder, publish_period=0.01)
    state_logger = LogVectorOutput(plant.get_state_output_port(), builder, publish_period=0.01)
    simulator = Simulator(builder.Build())
    simulator.get_mutable_integrator().set_target_accuracy(1e-7)
    context = simulator.get_mutable_context()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(context), [0.3, 0.5, -0.2])
    plant.SetVelocities(plant.GetMyMutableContextFromRoot(context), [1.0, -2.0, 0.5])
    simulator.AdvanceTo(1.0)
    log = logger.FindLog(context)
    expected = np.outer(missing, 1.0 - np.exp(-gain * log.sample_times()))
    np.testing.assert_allclose(log.data(), expected, atol=5e-6)  # measured 7e-7
    assert np.ptp(state_logger.FindLog(context).data()[0]) > 1.0  # the arm really moved


def test_the_supervisor_is_told_at_the_given_time(full_arm):
    _, plant, _ = full_arm
    supervisor = FailureSupervisor(plant, detection="told", actuator="motor3", time=T_FAIL)
    simulator = Simulator(supervisor)
    context = simulator.get_mutable_context()
    simulator.AdvanceTo(T_FAIL - 1e-6)
    assert supervisor.mode(context) == 0 and np.isnan(supervisor.detection_time(context))
    assert supervisor.GetOutputPort("selector").Eval(context) == InputPortIndex(1)
    simulator.AdvanceTo(T_FAIL + 1e-6)
    assert supervisor.mode(context) == 3
    assert supervisor.detection_time(context) == T_FAIL
    assert supervisor.failed_actuator(context) == "motor3"
    assert supervisor.GetOutputPort("selector").Eval(context) == InputPortIndex(4)
    assert supervisor.GetOutputPort("active_mode").Eval(context)[0] == 3.0


def test_the_supervisor_detects_and_isolates_from_the_residual(full_arm):
    _, plant, _ = full_arm
    supervisor = FailureSupervisor(plant, detection="observer", threshold=0.5, check_period=1e-3)
    simulator = Simulator(supervisor)
    context = simulator.get_mutable_context()
    residual = supervisor.GetInputPort("residual")
    residual.FixValue(context, [0.3, -0.49, 0.4])  # below the threshold everywhere
    simulator.AdvanceTo(0.1005)
    assert supervisor.mode(context) == 0
    residual.FixValue(context, [0.3, -0.8, 0.6])  # joint 2's residual is the largest
    simulator.AdvanceTo(0.1105)
    assert supervisor.failed_actuator(context) == "motor2"
    # The first check after the crossing, at 0.101 s (checks every 1 ms from t = 0).
    assert supervisor.detection_time(context) == pytest.approx(0.101, abs=1e-12)
    residual.FixValue(context, [0.0, 0.0, 9.0])  # latched: no second switch
    simulator.AdvanceTo(0.2)
    assert supervisor.failed_actuator(context) == "motor2"


def test_the_supervisor_drives_a_port_switch(full_arm):
    _, plant, _ = full_arm
    builder = DiagramBuilder()
    supervisor = builder.AddSystem(
        FailureSupervisor(plant, detection="told", actuator="motor2", time=0.05)
    )
    switch = builder.AddSystem(PortSwitch(3))
    for index, name in enumerate(["all_actuated", "motor1", "motor2", "motor3"]):
        source = builder.AddSystem(ConstantVectorSource(np.full(3, float(index))))
        builder.Connect(source.get_output_port(), switch.DeclareInputPort(name))
    builder.Connect(supervisor.GetOutputPort("selector"), switch.get_port_selector_input_port())
    logger = LogVectorOutput(switch.get_output_port(), builder, publish_period=0.01)
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(0.1)
    data = logger.FindLog(simulator.get_context()).data()[0]
    # The sample at 0.05 s is published before the update at 0.05 s is handled.
    np.testing.assert_array_equal(data, [0.0] * 6 + [2.0] * 5)


def test_bad_supervisors_fail_in_one_sentence(full_arm):
    _, plant, _ = full_arm
    with pytest.raises(FreeswingError, match="unknown detection 'guess'"):
        FailureSupervisor(plant, detection="guess")
    with pytest.raises(FreeswingError, match="no actuator named 'motor9'"):
        FailureSupervisor(plant, detection="told", actuator="motor9", time=1.0)
    with pytest.raises(FreeswingError, match="needs a residual threshold"):
        FailureSupervisor(plant, detection="observer")
    with pytest.raises(FreeswingError, match="observer gain must be positive"):
        MomentumObserver(plant, 0.0)
