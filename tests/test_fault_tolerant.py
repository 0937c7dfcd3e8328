"""A motor fails mid-task: the laws with a dead actuator, and the four variants end to end.

The arm is the paper's Table-I arm in the vertical plane with a motor on
every joint; motor3 fails at t = 2 s on the paper's straight line, which
starts where the Case-1 arm's hanging configuration puts the tip.
"""

import numpy as np
import pytest
from planar_reference import coriolis, gravity, mass_matrix, tip, tip_bias, tip_jacobian
from pydrake.common.yaml import yaml_dump_typed
from pydrake.systems.analysis import Simulator

from freeswing.diagrams.arm import hanging_configuration, make_arm_plant, preset
from freeswing.diagrams.closed_loop import check_failure
from freeswing.diagrams.scenario import (
    FailureSpec,
    LinePath,
    PlanarArmModel,
    Scenario,
    SimulatorSettings,
    load_typed,
)
from freeswing.runner import run as run_scenario
from freeswing.systems.controller import CartesianUnderactuatedController, ControllerConfig
from freeswing.systems.dynamics import FreeswingError, calc_task_jacobian
from freeswing.systems.faults import ActuatorFault, LockedJointController
from freeswing.systems.trajectories import paper_line

KP, KD = np.array([1000.0, 400.0]), np.array([63.2, 40.0])
T_FAIL = 2.0
NULL_SPACE_DAMPING = 10.0  # N m s / rad, on the all-actuated law before the failure
FULL = preset("I", passive=(), plane="vertical")


def start_configuration():
    """The configuration hanging_configuration gives the Case-1 (joint 3 passive) arm."""
    case_1 = preset("I", passive=3, plane="vertical")
    return hanging_configuration(case_1, paper_line().start_point())


def reference(q, v):
    L, m = np.array(FULL.lengths), np.array(FULL.masses)
    M = mass_matrix(L, m, q)
    F = coriolis(L, m, q, v) + gravity(L, m, q, FULL.gravity_vector[:2])
    return M, F, tip_jacobian(L, q), tip_bias(L, q, v), tip(L, q)


def outer_loop(q, v, desired, pddot_d):
    """v = pddot_d - Kd e_dot - Kp e (eq. 16) from the closed-form tip kinematics."""
    _, _, J, _, p = reference(q, v)
    return pddot_d - KD * (J @ v - desired[2:]) - KP * (p - desired[:2])


def random_inputs(rng):
    q, v = rng.uniform(-np.pi, np.pi, 3), rng.uniform(-2, 2, 3)
    return q, v, rng.uniform(-1, 1, 4), rng.uniform(-1, 1, 2)


def evaluate_law(law, q, v, desired, pddot_d):
    context = law.CreateDefaultContext()
    law.GetInputPort("estimated_state").FixValue(context, np.concatenate([q, v]))
    law.GetInputPort("desired_state").FixValue(context, desired)
    law.GetInputPort("desired_acceleration").FixValue(context, pddot_d)
    return law.GetOutputPort("actuation").Eval(context)


@pytest.fixture(scope="module")
def plant_and_arm():
    return make_arm_plant(FULL)


def test_after_the_switch_the_law_linearizes_the_tip_with_the_dead_motor_in_the_plant(
    plant_and_arm,
):
    """Controller (joint 3 passive) -> failed motor3 -> plant still holding motor3: p_ddot = v."""
    plant, arm = plant_and_arm
    ee = arm.end_effector
    config = ControllerConfig(kp=KP.tolist(), kd=KD.tolist())
    switched = CartesianUnderactuatedController(plant, ee, config, passive_joints=["joint3"])
    unswitched = CartesianUnderactuatedController(plant, ee, config)
    fault = ActuatorFault(plant, "motor3", 0.0)
    simulator = Simulator(fault)
    fault_context = simulator.get_mutable_context()
    fault.GetInputPort("actuation").FixValue(fault_context, np.ones(3))
    simulator.AdvanceTo(1e-9)  # the fault has happened
    plant_context = plant.CreateDefaultContext()
    rng = np.random.default_rng(3)
    misses = []
    for _ in range(6):
        q, v, desired, pddot_d = random_inputs(rng)
        M, F, J, Jdot_v, _ = reference(q, v)
        target = outer_loop(q, v, desired, pddot_d)
        plant.SetPositions(plant_context, q)
        plant.SetVelocities(plant_context, v)
        for law, holds in ((switched, True), (unswitched, False)):
            tau = evaluate_law(law, q, v, desired, pddot_d)
            fault.GetInputPort("actuation").FixValue(fault_context, tau)
            applied = fault.GetOutputPort("actuation").Eval(fault_context)
            assert applied[2] == 0.0
            plant.get_actuation_input_port().FixValue(plant_context, applied)
            vdot = plant.EvalTimeDerivatives(plant_context).CopyToVector()[3:]
            p_ddot = J @ vdot + Jdot_v
            if holds:
                assert tau[2] == 0.0  # the switched law asks nothing of motor3
                np.testing.assert_allclose(p_ddot, target, atol=1e-8)
                # The plant's own balance, from the closed form: M vdot + F = B tau.
                np.testing.assert_allclose(M @ vdot + F, applied, atol=1e-8)
            else:
                misses.append(np.abs(p_ddot - target).max())
    # The all-actuated law, its motor3 torque lost, misses v (the test can fail).
    assert min(misses) > 1e-3


def test_the_locked_joint_law_linearizes_the_tip_of_the_braked_arm(plant_and_arm):
    """With joint 3 held (vdot_3 = 0 by a constraint torque), the locked law gives p_ddot = v."""
    plant, arm = plant_and_arm
    law = LockedJointController(
        plant, arm.end_effector, ["joint3"], ControllerConfig(kp=KP.tolist(), kd=KD.tolist())
    )
    rng = np.random.default_rng(5)
    for _ in range(6):
        q, v, desired, pddot_d = random_inputs(rng)
        M, F, J, Jdot_v, _ = reference(q, v)
        tau = evaluate_law(law, q, v, desired, pddot_d)
        assert tau[2] == 0.0
        # M vdot + F = tau + e3 lambda, e3 . vdot = 0: the KKT system of the lock.
        e3 = np.array([0.0, 0.0, 1.0])
        kkt = np.block([[M, -e3[:, None]], [e3[None, :], np.zeros((1, 1))]])
        vdot = np.linalg.solve(kkt, np.concatenate([tau - F, [0.0]]))[:3]
        np.testing.assert_allclose(J @ vdot + Jdot_v, outer_loop(q, v, desired, pddot_d), atol=1e-8)


def test_a_failure_spec_is_plain_yaml_and_bad_ones_fail_in_one_sentence(plant_and_arm):
    plant, arm = plant_and_arm
    spec = FailureSpec(actuator="motor3", time=2.0, mode="stuck", detection="told")
    text = yaml_dump_typed(spec)
    assert load_typed(FailureSpec, text) == spec
    loaded = load_typed(FailureSpec, "actuator: motor2\ntime: 1.5\n")
    assert (loaded.actuator, loaded.time, loaded.mode) == ("motor2", 1.5, "free_swinging")
    check_failure(spec, plant, arm.end_effector)
    ee = arm.end_effector
    names = (
        "failure.actuator 'motor7' is not an actuator of the model; its actuators are "
        "motor1, motor2, motor3, and no joint is passive yet"
    )
    with pytest.raises(FreeswingError, match=names):
        check_failure(FailureSpec(actuator="motor7"), plant, ee)
    for bad in (-0.5, float("inf"), float("nan")):  # refused where the value enters
        with pytest.raises(FreeswingError, match="failure.time must be"):
            FailureSpec(actuator="motor3", time=bad)
    with pytest.raises(FreeswingError, match="failure.mode must be one of .*got 'broken'"):
        FailureSpec(actuator="motor3", mode="broken")
    # A fully actuated two-link arm has r = m = 2: no motor can be lost.
    two_link, two_arm = make_arm_plant(
        preset("I", passive=(), lengths=(1.0, 1.0), masses=(1.0, 1.0))
    )
    with pytest.raises(FreeswingError, match=r"leaves r = 1 .* m = 2 .*Assumption 1"):
        check_failure(FailureSpec(actuator="motor1"), two_link, two_arm.end_effector)
    with pytest.raises(FreeswingError, match="failure.variant must be one of .*got 'hope'"):
        FailureSpec(actuator="motor3", variant="hope")


def run(variant, detection="observer", **kwargs):
    """The paper's line on the fully actuated arm, motor3 failing at T_FAIL (accuracy 1e-6)."""
    failure = FailureSpec(actuator="motor3", time=T_FAIL, detection=detection, variant=variant)
    scenario = Scenario(
        model=PlanarArmModel(passive_joints=[], plane="vertical"),
        path=LinePath(),
        controller=kwargs.pop(
            "config",
            ControllerConfig(null_space_damping=kwargs.pop("null_space_damping", 10.0)),
        ),
        simulator=SimulatorSettings(accuracy=1e-6, **kwargs),
        failure=failure,
        certify="skip",
    )
    result = run_scenario(scenario)
    # The arm starts as the failed (Case-1) arm would: its link 3 hanging.
    np.testing.assert_allclose(result.log.q[0], start_configuration(), atol=1e-12)
    return failure, result


def detection_time(result) -> float:
    time = result.summary["failure"]["detection_time_s"]
    return np.nan if time is None else time


@pytest.fixture(scope="module")
def line_runs():
    """The four variants with observer detection."""
    return {variant: run(variant) for variant in ("no_failure", "no_switch", "brake", "switch")}


def test_without_a_failure_the_residual_stays_far_below_its_threshold(line_runs):
    failure, result = line_runs["no_failure"]
    assert result.outcome == "completed" and result.log.times[-1] == pytest.approx(5.0)
    peak = np.abs(result.log.residual).max()
    assert peak < failure.threshold / 20  # measured 3e-5 N m against 0.05 N m
    assert np.all(result.log.mode == 0) and np.isnan(detection_time(result))
    assert result.tracking_error.max() < 1e-6


def test_the_observer_detects_and_isolates_the_failure_within_50_ms(line_runs):
    failure, result = line_runs["switch"]
    detected = detection_time(result)
    delay = detected - T_FAIL
    assert 0.0 < delay < 0.05  # measured 2 ms
    assert result.summary["failure"]["detected_actuator"] == "motor3"
    times, residual = result.log.times, result.log.residual
    after = np.flatnonzero(times > detected)
    # The residuals of the healthy joints stayed quiet.
    assert np.abs(residual[after, :2]).max() < failure.threshold / 5
    # After the switch nothing is missing any more (motor3 is asked for 0 and
    # gives 0), so r3 decays as dr/dt = -K_O r, to within the noise floor.
    t = times[after[:4]] - times[after[0]]
    r3 = residual[after[:4], 2]
    assert abs(r3[0]) > 100 * 1e-5
    np.testing.assert_allclose(r3, r3[0] * np.exp(-failure.observer_gain * t), rtol=0, atol=1e-5)


def test_after_the_switch_the_error_decays_as_theorem_1_says(line_runs):
    _, result = line_runs["switch"]
    log = result.log
    assert result.outcome == "completed" and log.times[-1] == pytest.approx(5.0)
    detected = detection_time(result)
    switched = log.times > detected
    np.testing.assert_array_equal(log.actuation[switched, 2], 0.0)  # motor3 gives nothing
    assert np.all(log.mode[switched][1:] == 3)
    # e'' + Kd e' + Kp e = 0 with Kp = 1000, Kd = 2 sqrt(Kp): critically damped,
    # from the first logged sample after the switch (e and e_dot from the state).
    first = np.flatnonzero(switched)[0]
    t0 = log.times[first]
    plant, arm = make_arm_plant(FULL)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, log.q[first])
    plant.SetVelocities(context, log.v[first])
    J = calc_task_jacobian(plant, context, arm.end_effector)
    desired_rate = paper_line().sample(np.array([t0]))[1][0]
    desired = log.desired[:, :2]
    e0 = result.tip[first] - desired[first]
    e0_dot = J @ log.v[first] - desired_rate
    w = np.sqrt(1000.0)
    t = log.times[first:] - t0
    expected = (e0 + np.outer(t, e0_dot + w * e0)) * np.exp(-w * t)[:, None]
    error = result.tip[first:] - desired[first:]
    np.testing.assert_allclose(error, expected, atol=1e-8)  # measured 6e-10
    assert np.abs(e0).max() > 5e-6  # there was an error to recover from (6.6e-6 m)
    assert result.tracking_error[log.times > detected + 0.5].max() < 1e-5


def test_without_the_switch_the_arm_leaves_the_path(line_runs):
    _, result = line_runs["no_switch"]
    # The dead motor is commanded on: the tip leaves the path, the torques explode and
    # the torque bound (1e6 N m) ends the run, named, on an accepted step.
    assert result.outcome == "limit" and result.stop["criterion"] == "guard.max_abs_torque_Nm"
    assert result.tracking_error.max() > 0.5
    assert T_FAIL < result.stop["time_s"] < 3.7
    # Its supervisor knew in time; only the law did not change.
    assert detection_time(result) - T_FAIL < 0.05


def test_braking_the_joint_shrinks_the_workspace_and_the_run_stops(line_runs):
    """The locked arm cannot bring the tip through the base, where the line passes at 2.5 s."""
    _, result = line_runs["brake"]
    # The torque bound (1e6 N m) fires as det(D D^T) collapses: named, on an accepted step.
    assert result.outcome in ("singularity", "limit"), result.message
    assert result.stop["criterion"] in ("guard.max_abs_torque_Nm", "guard.relative_measure")
    assert result.stop["singularity_measure"] < 1e-5  # measured 1.8e-6, from 3.7 at the start
    end, detected, log = result.stop["time_s"], detection_time(result), result.log
    assert T_FAIL < end < 2.5
    held = (log.times > detected + 0.05) & (log.times < end - 0.1)
    q3_at_detection = np.interp(detected, log.times, log.q[:, 2])
    assert held.sum() > 10
    assert np.abs(log.q[held, 2] - q3_at_detection).max() < 2e-3  # the brake holds (3e-4)


def test_told_at_once_the_switch_keeps_the_tip_on_the_path():
    _, result = run("switch", detection="told")
    assert result.outcome == "completed"
    assert detection_time(result) == T_FAIL and result.log.residual is None
    assert result.tracking_error.max() < 1e-7  # measured 1.3e-8 m at accuracy 1e-6
    assert np.ptp(result.log.q[result.log.times > T_FAIL, 2]) > 0.1  # joint 3 really swings


def test_saturation_is_counted_per_actuator():
    limits = [12.0, 12.0, 12.0]
    _, result = run("no_failure", detection="told", config=ControllerConfig(torque_limits=limits))
    counts = np.array(result.summary["saturated_log_samples_per_actuator"])
    log = result.log
    assert counts.sum() > 0
    # The applied torques are the commanded ones clipped; a saturated sample is one they differ.
    np.testing.assert_array_equal(log.actuation, np.clip(log.commanded, -12.0, 12.0))
    np.testing.assert_array_equal(counts, np.count_nonzero(log.actuation != log.commanded, 0))
    assert np.abs(log.actuation).max() <= 12.0


def test_null_space_damping_keeps_the_base_joint_from_turning():
    """The minimum-norm law leaves the self-motion free: q1 turns unless damped."""
    ranges = {}
    for gain in (0.0, NULL_SPACE_DAMPING):
        _, result = run("no_failure", detection="told", null_space_damping=gain)
        healthy = result.log.times <= T_FAIL
        # Undamped, the self-motion may run away after the failure: only the healthy
        # phase (before it) is compared.
        assert result.outcome == "completed" or result.stop["time_s"] > T_FAIL
        assert result.tracking_error[healthy].max() < 1e-6
        ranges[gain] = np.ptp(result.log.q[healthy, 0]) / (2 * np.pi)
    assert ranges[NULL_SPACE_DAMPING] < 0.5 < 2 * ranges[NULL_SPACE_DAMPING] < ranges[0.0]


def test_a_fault_tolerant_run_has_the_budget_and_the_outcomes_of_any_run():
    """A run with a failure advances as any run does (stepping.advance)."""
    from freeswing.diagrams.stepping import OUTCOMES

    _, result = run("switch", max_wall_seconds=1e-3)
    assert result.outcome == "limit" and result.outcome in OUTCOMES
    assert result.stop["criterion"] == "simulator.max_wall_seconds"
    assert result.stop["time_s"] < 5.0 and result.log.times[-1] <= result.stop["time_s"] + 1e-12
