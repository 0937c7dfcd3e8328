"""Values and sizes the systems' public functions refuse, and what they still take.

The argument layer's ranges (``Range``), named sizes (``Array``/``Dims``) and
ownership (``Of``) on freeswing.systems: one FreeswingError sentence naming the
argument for a value out of range, arrays whose sizes do not fit together or a
Context of another plant; the right answer (derived by hand here) for what is
valid."""

import math

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces
from refusals import not_refused

from freeswing.diagrams.arm import make_arm_plant, preset
from freeswing.systems import dynamics, faults, rest, tasks, trajectories


@pytest.fixture(scope="module")
def arm():
    plant, handles = make_arm_plant(preset())
    other, other_handles = make_arm_plant(preset())
    return plant, handles.end_effector, other, other_handles.end_effector


def _cases(plant, ee, other, other_ee):
    context, foreign = plant.CreateDefaultContext(), other.CreateDefaultContext()
    partition = dynamics.actuation_partition(plant, "joint3")
    link = rest.passive_link(plant, ee, "joint3")
    small = make_arm_plant(preset(lengths=[1.0, 1.0], masses=[1.0, 1.0], passive=2))[0]
    other_partition = dynamics.actuation_partition(make_arm_plant(preset(passive=2))[0])
    return {
        "context of another plant (position)": (
            lambda: dynamics.calc_task_position(plant, foreign, ee),
            r"calc_task_position\(\): context is a Context of another plant or system",
        ),
        "context of another plant (Jacobian)": (
            lambda: dynamics.calc_task_jacobian(plant, foreign, ee),
            r"calc_task_jacobian\(\): context is a Context of another plant",
        ),
        "context of another plant (forces)": (
            lambda: dynamics.calc_nonactuation_forces(plant, foreign),
            r"calc_nonactuation_forces\(\): context is a Context of another plant",
        ),
        "end effector of another plant": (
            lambda: dynamics.calc_decoupling_terms(plant, context, other_ee),
            r"end_effector is an EndEffector of another plant or system, not of the plant",
        ),
        "evaluator terms of another context": (
            lambda: dynamics.DecouplingEvaluator(plant, ee).terms(foreign),
            r"terms\(\): context is a Context of another plant or system, not of its plant",
        ),
        "observer context of another plant": (
            lambda: faults.calc_mass_matrix_rate_times_v(plant, foreign, foreign),
            r"calc_mass_matrix_rate_times_v\(\): context is a Context of another plant",
        ),
        "rest context of another plant": (
            lambda: rest.link_angle_and_rate(plant, foreign, link, ee),
            r"link_angle_and_rate\(\): context is a Context of another plant",
        ),
        "F of the wrong size": (
            lambda: dynamics.decoupling_matrix_and_drift(
                np.eye(3), np.ones((2, 3)), np.eye(3)[:, :2], F=np.ones(7), Jdot_v=np.zeros(2)
            ),
            r"F must be of shape \(\.\.\., n\) with n = 3 as in M, got shape \(7,\)",
        ),
        "F without Jdot_v": (
            lambda: dynamics.decoupling_matrix_and_drift(
                np.eye(3), np.ones((2, 3)), np.eye(3)[:, :2], F=np.ones(3)
            ),
            r"F and Jdot_v go together",
        ),
        "batches that differ": (
            lambda: dynamics.decoupling_matrix(
                np.stack([np.eye(3)] * 4), np.ones((5, 2, 3)), np.eye(3)
            ),
            r"J must be of shape \(\.\.\., m, n\) with the leading axes \(4,\) of M",
        ),
        "factor of the wrong size": (
            lambda: dynamics.pseudoinverse(np.ones((2, 3)), factor=np.eye(5)),
            r"factor must be of shape \(m, m\) with m = 2 as in D, got shape \(5, 5\)",
        ),
        "negative damping": (
            lambda: dynamics.pseudoinverse(np.ones((2, 3)), damping=-1.0),
            r"pseudoinverse\(\): damping must be a finite number within 0..1e\+100, got -1.0",
        ),
        "NaN damping schedule": (
            lambda: dynamics.damping_schedule(np.ones((2, 3)), math.nan),
            r"damping_schedule\(\): damping must be a finite number within 0..1e\+100, got nan",
        ),
        "singular inverse": (
            lambda: dynamics.inverse(np.zeros((2, 2))),
            r"inverse\(\): A is singular",
        ),
        "NaN matrix": (
            lambda: dynamics.singularity_measure(np.full((2, 3), np.nan)),
            r"D must be an array of finite numbers of shape \(\.\.\., m, r\)",
        ),
        "empty matrix": (
            lambda: dynamics.determinant(np.zeros((0, 0))),
            r"A must be an array of finite numbers of shape \(n, n\)",
        ),
        "inertia of another size": (
            lambda: dynamics.effective_inertia(np.eye(5), partition),
            r"effective_inertia\(\): M is 5 x 5 but the partition is of a plant of 3 velocities",
        ),
        "partition of nothing": (
            lambda: dynamics.ActuationPartition(None, None, None),
            r"ActuationPartition\(\): B must be a 2-D float array",
        ),
        "partition that does not split": (
            lambda: dynamics.ActuationPartition(np.eye(2), np.array([0]), np.array([0])),
            r"active and passive must split the 2 velocities",
        ),
        "singularity error NaN": (
            lambda: dynamics.DynamicSingularityError(1.0, [0.0], math.nan, 1e-7),
            r"DynamicSingularityError\(\): measure must be a finite number, got nan",
        ),
        "singularity error negative threshold": (
            lambda: dynamics.DynamicSingularityError(1.0, [0.0], 0.0, -1.0),
            r"threshold must be a finite number >= 0, got -1.0",
        ),
        "record of None": (
            lambda: tasks.TaskCommand(None, np.zeros(2), np.zeros(2)),
            r"TaskCommand\(\): error must be an array of finite numbers of shape \(m,\), got None",
        ),
        "record missing a field": (
            lambda: trajectories.PathSample(np.zeros((1, 2)), np.zeros((1, 2)), np.zeros((1, 2))),
            r"PathSample\(\): missing a required argument: 'quaternion'",
        ),
        "rotation of ones": (
            lambda: tasks.rotation_to_quaternion(np.ones((3, 3))),
            r"R must be a rotation \(a RotationMatrix, or an orthonormal 3 x 3 matrix",
        ),
        "reflection": (
            lambda: tasks.rotation_to_quaternion(-np.eye(3)),
            r"R must be a rotation \(a RotationMatrix",
        ),
        "stack not of three blocks": (
            lambda: tasks.commanded_task_acceleration(np.zeros(4), 1.0, 1.0),
            r"stack must be \[e; e_dot; a_ff\], 3m numbers, got 4",
        ),
        "gains of the wrong size": (
            lambda: tasks.commanded_task_acceleration(np.zeros(6), [1, 2, 3, 4], [1]),
            r"kp must be one gain or 2 \(one per task row\)",
        ),
        "quintic of two shapes": (
            lambda: trajectories.quintic_coefficients([0, 0], [1, 1, 1], 1.0),
            r"start and end must be of one shape, got \(2,\) and \(3,\)",
        ),
        "quintic in no time": (
            lambda: trajectories.quintic_coefficients([0, 0], [1, 1], 0.0),
            r"t_final must be a finite number within 1e-06..1e\+12, got 0.0",
        ),
        "blend NaN": (
            lambda: trajectories.quintic_blend([0.0, 1.0], math.nan),
            r"quintic_blend\(\): t_final must be a finite number within",
        ),
        "circle of 1e300 turns": (
            lambda: trajectories.CircleSource([0, 0], 0.5, 5.0, theta_end=1e300),
            r"theta_end must be a finite number within -6283.19..6283.19, got 1e\+300",
        ),
        "circle of radius 1e300": (
            lambda: trajectories.CircleSource([0, 0], 1e300, 5.0),
            r"radius must be a finite number > 0 and <= 1e\+06, got 1e\+300",
        ),
        "line far away": (
            lambda: trajectories.StraightLineSource([1e300, 0], [0, 0], 5.0),
            r"start must lie within \+-1e\+06 m",
        ),
        "waypoints far away": (
            lambda: trajectories.WaypointsSource([[1e300, 0], [0, 0]], 5.0),
            r"waypoints must be at most 100000 points within \+-1e\+06 m",
        ),
        "saturation log of text": (
            lambda: faults.saturation_counts(np.array(["a"])),
            r"saturation_counts\(\): saturated_log must be an array of numbers, got",
        ),
        "thresholds fixed True": (
            lambda: faults.ResidualThresholds(fixed=True),
            r"the residual thresholds' fixed parts must be numbers",
        ),
        "floors of a negative fraction": (
            lambda: faults.threshold_floors([1.0, 2.0], -1.0, 0.0),
            r"rating_fraction must be a finite number >= 0, got -1.0",
        ),
        "link motion of short rows": (
            lambda: rest.link_motion(plant, link, ee, np.zeros((4, 2)), np.zeros((4, 3))),
            r"q and v must be rows of the plant's 3 positions and 3 velocities",
        ),
        "link motion of unequal logs": (
            lambda: rest.link_motion(plant, link, ee, np.zeros((4, 3)), np.zeros((5, 3))),
            r"v must be of shape \(N, nv\) with N = 4 as in q",
        ),
        "a joint named twice": (
            lambda: dynamics.actuation_partition(plant, ["joint1", "joint1"]),
            r"the joint 'joint1' is named twice",
        ),
        "a point 1e308 m away": (
            lambda: dynamics.EndEffector(ee.frame, [1e308, 0.0, 0.0]),
            r"p_FE, the end-effector point, must be 3 finite numbers within \+-1e\+06 m",
        ),
        "forces of another plant's size": (
            lambda: dynamics.calc_nonactuation_forces(plant, context, MultibodyForces(small)),
            r"calc_nonactuation_forces\(\): forces is a MultibodyForces of another plant",
        ),
        "a partition of another arm": (
            lambda: dynamics.DecouplingEvaluator(plant, ee, other_partition),
            r"partition is an ActuationPartition of another plant or system",
        ),
        "a partition with NaN": (
            lambda: dynamics.ActuationPartition(
                np.full((2, 1), np.nan), np.array([0]), np.array([1])
            ),
            r"B must be a 2-D float array",
        ),
        "a partition whose active rows B does not drive": (
            lambda: dynamics.ActuationPartition(
                np.array([[1.0], [0.0]]), np.array([1]), np.array([0])
            ),
            r"active must be the velocities B actuates, \[0\], got \[1\]",
        ),
        "a singular mass matrix": (
            lambda: dynamics.decoupling_matrix(np.zeros((2, 2)), np.eye(2), np.eye(2)),
            r"decoupling_matrix_and_drift\(\): M must be a mass matrix \(symmetric positive "
            r"definite\); it is not positive definite",
        ),
        "a mass matrix that is not symmetric": (
            lambda: dynamics.decoupling_matrix(
                np.array([[1.0, 5.0], [0.0, 1.0]]), np.eye(2), np.eye(2)
            ),
            r"M must be a mass matrix \(symmetric positive definite\); it is not symmetric",
        ),
        "an indefinite mass matrix": (
            lambda: dynamics.effective_inertia(
                np.diag([1.0, -1.0, 1.0]),
                dynamics.ActuationPartition(
                    active=np.array([0, 1]), passive=np.array([2]), B=np.eye(3)[:, :2]
                ),
            ),
            r"effective_inertia\(\): M must be a mass matrix .*not positive definite",
        ),
        "a determinant past the floats": (
            lambda: dynamics.determinant(1e200 * np.eye(2)),
            r"determinant\(\): det\(A\) leaves the float range",
        ),
        "a damping whose square overflows": (
            lambda: dynamics.pseudoinverse(np.eye(2), damping=1e200),
            r"damping must be a finite number within 0..1e\+100, got 1e\+200",
        ),
        "a negative gain": (
            lambda: tasks.commanded_task_acceleration(np.ones(6), -1.0, 1.0),
            r"kp must be one gain or 2 \(one per task row\), each >= 0",
        ),
        "a measurement of a non-rotation": (
            lambda: tasks.TaskMeasurement(
                np.zeros(3), np.zeros(6), R_WF=2 * np.eye(3), w_WF=np.zeros(3)
            ),
            r"TaskMeasurement\(\): R_WF must be a rotation matrix \(orthonormal 3 x 3, det \+1\)",
        ),
        "the base path source": (
            lambda: trajectories.CartesianPathSource(2, 1.0),
            r"CartesianPathSource is the base of the path sources",
        ),
        "thresholds of another plant's size": (
            lambda: faults.MomentumObserver(
                plant, 50.0, faults.ResidualThresholds(fixed=[1.0, 1.0, 1.0])
            ),
            r"thresholds must be of the plant's sizes: fixed one or 2 values",
        ),
        "threshold indices of floats": (
            lambda: faults.ResidualThresholds(fixed=[1.0, 1.0]).evaluate(
                np.array([0.5, 1.0]), np.zeros(2), np.zeros(3), 3
            ),
            r"evaluate\(\): coordinates must be 2 velocity indices below nv = 3",
        ),
        "noise of another size": (
            lambda: faults.ResidualThresholds(fixed=[1.0], velocity_std=[0.1, 0.1]).noise_sigma(
                50.0, np.eye(3)
            ),
            r"noise_sigma\(\): M must be 2 x 2",
        ),
        "ratings of text": (
            lambda: faults.threshold_floors(np.array(["a"]), 0.1, 1.0),
            r"threshold_floors\(\): ratings must be an array of numbers",
        ),
        "swing times that go back": (
            lambda: rest.swing_period([0.0, 2.0, 1.0], [0.0, 1.0, 0.0], [1.0, 0.0, -1.0]),
            r"swing_period\(\): times must not decrease",
        ),
        "a seed past 2**63": (
            lambda: __import__("freeswing.systems.sensing").systems.sensing.JointStateSensor(
                plant, 1e-3, seed=2**200
            ),
            r"seed must be a whole number within 0..999999999999999999,",
        ),
        "a controller gain of 1e300": (
            lambda: __import__("freeswing.systems.controller").systems.controller.ControllerConfig(
                kp=[1e300]
            ),
            r"kp must be at most 1e\+12",
        ),
        "a posture frequency of 1e300": (
            lambda: __import__("freeswing.systems.controller").systems.controller.ControllerConfig(
                posture_frequency=1e300
            ),
            r"posture_frequency must lie within 0..1e\+06 rad/s",
        ),
        "a keyword that does not exist": (
            lambda: __import__("freeswing.systems.controller").systems.controller.ControllerConfig(
                bogus=1
            ),
            r"ControllerConfig\(\): got an unexpected keyword argument 'bogus'",
        ),
        "an unfinalized plant": (
            lambda: faults.actuator_coordinates(MultibodyPlant(0.0)),
            r"actuator_coordinates\(\): plant must be a finalized MultibodyPlant",
        ),
        "a link of a joint the plant lacks": (
            lambda: rest.link_angle_and_rate(
                plant,
                context,
                rest.PassiveLink("nope", (0, 1), np.array([0.0, 0.0, 1.0]), 1.0, 1.0, np.zeros(2)),
                ee,
            ),
            r"link_angle_and_rate\(\): link is of a joint 'nope' the plant does not have",
        ),
        "rest far in the future": (
            lambda: rest.RestShaper(plant, ee, "joint3", 1e300),
            r"RestShaper\(\): t_start must be a finite number within 0..1e\+12",
        ),
    }


def test_bad_values_and_sizes_are_one_sentence(arm):
    assert not_refused(_cases(*arm)) == []


def test_valid_values_give_the_hand_derived_answers():
    # A list of numbers is taken as its array: D# of the row [1, 2] is [1, 2]^T / 5.
    assert np.allclose(dynamics.pseudoinverse([[1.0, 2.0]]), [[0.2], [0.4]])
    # b = Jdot_v - J M^-1 F with M = 2 I, J = [1 0], F = [2, 4], Jdot_v = [1]: 1 - 1 = 0.
    D, b = dynamics.decoupling_matrix_and_drift(
        2 * np.eye(2), [[1.0, 0.0]], np.eye(2), F=[2.0, 4.0], Jdot_v=[1.0]
    )
    assert np.allclose(D, [[0.5, 0.0]]) and np.allclose(b, [0.0])
    # A quarter turn about z: (cos 45 deg, 0, 0, sin 45 deg).
    Rz = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    assert np.allclose(tasks.rotation_to_quaternion(Rz), [math.sqrt(0.5), 0, 0, math.sqrt(0.5)])
    # v_cmd = a_ff + kd e_dot + kp e, by rows: [5 + 2*3 + 10*1, 6 + 2*4 + 10*2].
    stack = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    assert np.allclose(tasks.commanded_task_acceleration(stack, 10.0, 2.0), [21.0, 34.0])
    # The inverse of diag(2, 4), and a 1000-turn circle is still a circle.
    assert np.allclose(dynamics.inverse(np.diag([2.0, 4.0])), np.diag([0.5, 0.25]))
    circle = trajectories.CircleSource([0, 0], 0.5, 5.0, theta_end=2000 * math.pi)
    assert np.allclose(circle.sample([5.0])[0][0], [0.5, 0.0])
    # torque_limit_vector: inf is no limit; a log of booleans counts its true samples.
    assert faults.torque_limit_vector(np.inf, 2).tolist() == [np.inf, np.inf]
    assert faults.saturation_counts(np.array([[True, False], [True, True]])).tolist() == [2, 1]
    # A partition of two velocities, the second passive.
    partition = dynamics.ActuationPartition(np.array([[1.0], [0.0]]), np.array([0]), np.array([1]))
    assert partition.r == 1 and partition.live.tolist() == [0]


def test_public_methods_check_their_arguments(arm):
    from freeswing.analysis.regions import region_map_for_arm
    from freeswing.systems.controller import CartesianUnderactuatedController, ControllerConfig

    plant, ee, other, _ = arm
    context, foreign = plant.CreateDefaultContext(), other.CreateDefaultContext()
    evaluator = dynamics.DecouplingEvaluator(plant, ee)
    controller = CartesianUnderactuatedController(plant, ee)
    supervisor = faults.FailureSupervisor(plant, detection="told", actuator="motor1", time=1.0)
    regions = region_map_for_arm(preset(), resolution_deg=10.0)
    cases = {
        "evaluator, another plant's context": (
            lambda: evaluator.evaluate_task(foreign, evaluator.make_forces()),
            r"evaluate_task\(\): context is a Context of another plant or system, not of its plant",
        ),
        "evaluator, forces of nothing": (
            lambda: evaluator.evaluate(context, 5),
            r"forces must be a MultibodyForces, got 5",
        ),
        "evaluator, columns of another partition": (
            lambda: evaluator.full_columns(np.zeros((2, 7))),
            r"D_live must be m x r = 2 x 2 \(the task's rows, the live actuators' columns\)",
        ),
        "controller posture, the plant's context": (
            lambda: controller.posture(context),
            r"posture\(\): context is a Context of another plant or system, not of this system",
        ),
        "supervisor mode, None": (
            lambda: supervisor.detection_time(None),
            r"detection_time\(\): context must be a Context, got None",
        ),
        "gains of no rows": (lambda: ControllerConfig().gains(0), r"m must be a whole number"),
        "a brake at NaN": (
            lambda: faults.BrakeGains().torque(math.nan, 0.0),
            r"deflection must be a finite number, got nan",
        ),
        "a path at NaN": (
            lambda: trajectories.paper_line().sample([math.nan]),
            r"sample\(\): times must be finite numbers",
        ),
        "a path at 1e7 times": (
            lambda: trajectories.paper_line().sample(np.zeros(10**7)),
            r"times must be at most 1,000,000 times",
        ),
        "a region radius NaN": (
            lambda: regions.classify_radius(math.nan),
            r"classify_radius\(\): radius must be finite numbers",
        ),
        "a sample off the grid": (
            lambda: regions.singularity_map.sample_q((10**6, 0)),
            r"sample_q\(\): index must be 2 grid indices within the map's shape \(36, 36\)",
        ),
    }
    assert not_refused(cases) == []
    # What is valid still works: the supervisor's own context, the map's own sample.
    supervisor_context = supervisor.CreateDefaultContext()
    assert supervisor.mode(supervisor_context) == 0
    assert regions.singularity_map.sample_q((0, 0)).shape == (3,)
