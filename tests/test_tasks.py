"""Task kinds (position, pointing, pose) and the null-space posture term, on a spatial arm.

The references are derived here, independently of freeswing.systems: Drake's
own Jacobians (translational, angular), rotations, mass matrix and forward
dynamics on the same states, numerical derivatives, and the closed-form
solution of the pose error dynamics.
"""

import numpy as np
import pytest
from pydrake.math import RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from freeswing.diagrams.arm import ArmParameters, make_arm_plant
from freeswing.systems.controller import CartesianUnderactuatedController, ControllerConfig
from freeswing.systems.dynamics import (
    TASK_KINDS,
    DecouplingEvaluator,
    EndEffector,
    FreeswingError,
    actuation_partition,
    calc_decoupling_terms,
    calc_task_jacobian,
)
from freeswing.systems.faults import LockedJointController
from freeswing.systems.tasks import (
    quaternion_to_rotation,
    rotation_to_quaternion,
    rotation_vector,
)

# A 7-joint spatial arm (z, y, z, y, z, y, z) with lateral offsets, so that no
# two neighbouring axes meet; the tool point is off the last axis.
_AXES = ["0 0 1", "0 1 0", "0 0 1", "0 1 0", "0 0 1", "0 1 0", "0 0 1"]
_ORIGINS = [
    "0 0 0.30",
    "0 0.06 0.08",
    "0.03 0 0.35",
    "0 -0.05 0.08",
    "0.02 0 0.30",
    "0 0.04 0.06",
    "0 0 0.12",
]
_MASSES = [4.0, 3.0, 2.5, 2.0, 1.5, 1.0, 0.5]
TOOL_POINT = np.array([0.03, -0.02, 0.10])


def spatial_arm_urdf(passive=(), joints=7) -> str:
    """URDF text of the arm; ``passive`` (1-based joint numbers) get no transmission."""
    links = ['<link name="base"/>']
    parts = []
    for i in range(1, joints + 1):
        mass = _MASSES[i - 1]
        length = 0.3
        ixx = mass * (3 * 0.04**2 + length**2) / 12
        links.append(
            f'<link name="link{i}"><inertial><origin xyz="0.01 0.005 {length / 2}"/>'
            f'<mass value="{mass}"/><inertia ixx="{ixx}" iyy="{ixx * 1.1}" izz="{mass * 0.0008}"'
            ' ixy="0" ixz="0" iyz="0"/></inertial></link>'
        )
        parent = "base" if i == 1 else f"link{i - 1}"
        parts.append(
            f'<joint name="joint{i}" type="continuous"><parent link="{parent}"/>'
            f'<child link="link{i}"/><origin xyz="{_ORIGINS[i - 1]}"/>'
            f'<axis xyz="{_AXES[i - 1]}"/></joint>'
        )
        if i not in passive:
            parts.append(
                f'<transmission name="t{i}" type="SimpleTransmission">'
                f'<joint name="joint{i}"/><actuator name="motor{i}"/></transmission>'
            )
    return '<robot name="arm">' + "".join(links + parts) + "</robot>"


def spatial_arm(passive=(), joints=7):
    """(plant, tool frame) of the arm, base welded to the world, gravity -z."""
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModelsFromString(spatial_arm_urdf(passive, joints), "urdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base"))
    plant.Finalize()
    return plant, plant.GetFrameByName(f"link{joints}")


def end_effector(frame, kind, axes=(0, 1, 2), tool_axis=(0.0, 0.0, 1.0)):
    return EndEffector(frame, TOOL_POINT, axes, kind=kind, tool_axis=tool_axis)


Q_NOMINAL = np.array([0.3, 0.7, -0.4, -1.2, 0.5, 0.9, -0.2])


def random_state(rng, n, spread=0.5):
    return np.concatenate([Q_NOMINAL[:n] + rng.uniform(-spread, spread, n), rng.uniform(-1, 1, n)])


def random_rotation(rng) -> np.ndarray:
    q = rng.normal(size=4)
    return RotationMatrix(q_to_drake(q / np.linalg.norm(q))).matrix()


def q_to_drake(q):
    from pydrake.common.eigen_geometry import Quaternion

    return Quaternion(np.asarray(q, dtype=float))


def axis_angle_vector(R: np.ndarray) -> np.ndarray:
    """The rotation vector of R by Drake's AngleAxis (independent of freeswing.systems.tasks)."""
    angle_axis = RotationMatrix(R).ToAngleAxis()
    return angle_axis.angle() * angle_axis.axis()


# ---------------------------------------------------------------------------
# Task kinds: construction, rows, bias.
# ---------------------------------------------------------------------------


def test_task_sizes_and_defaults():
    plant, frame = spatial_arm()
    position = EndEffector(frame, TOOL_POINT, (0, 1, 2))
    assert position.kind == "position" and position.m == 3
    assert (position.desired_state_size, position.desired_acceleration_size) == (6, 3)
    np.testing.assert_array_equal(position.tool_axis, [0.0, 0.0, 1.0])
    pointing = end_effector(frame, "pointing", (0, 2), tool_axis=(0.0, 3.0, 4.0))
    assert pointing.m == 4 and pointing.desired_state_size == 11
    assert pointing.desired_acceleration_size == 5
    np.testing.assert_allclose(pointing.tool_axis, [0.0, 0.6, 0.8])
    U = pointing.pointing_basis
    frame_axes = np.vstack([U, pointing.tool_axis])
    np.testing.assert_allclose(frame_axes @ frame_axes.T, np.eye(3), atol=1e-15)
    assert np.linalg.det(frame_axes) == pytest.approx(1.0)
    pose = end_effector(frame, "pose")
    assert pose.m == 6 and pose.desired_state_size == 13 and pose.desired_acceleration_size == 6
    orientation_only = end_effector(frame, "pose", axes=())
    assert orientation_only.m == 3 and orientation_only.task_names == "the orientation"
    assert TASK_KINDS == ("position", "pointing", "pose")


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(kind="orientation"), "unknown task kind 'orientation': use one of position"),
        (dict(kind="pointing", tool_axis=(0, 0, 0)), "tool_axis must be a nonzero vector"),
        (dict(kind="pointing", tool_axis=(1, 0)), "tool_axis must be a nonzero vector"),
        (dict(kind="pose", tool_axis=(np.nan, 0, 1)), "tool_axis must be a nonzero vector"),
        (dict(axes=()), "axes must be distinct world coordinates"),
    ],
)
def test_bad_tasks_fail_in_one_sentence(kwargs, message):
    plant, frame = spatial_arm()
    with pytest.raises(FreeswingError, match=message):
        EndEffector(frame, TOOL_POINT, **{"axes": (0, 1, 2), **kwargs})


def reference_rows(plant, context, frame, kind, axes, tool_axis=(0.0, 0.0, 1.0)):
    """J of the task rows from Drake's translational and angular Jacobians, in the test."""
    world, kV = plant.world_frame(), JacobianWrtVariable.kV
    Jt = plant.CalcJacobianTranslationalVelocity(context, kV, frame, TOOL_POINT, world, world)
    rows = [Jt[list(axes)]]
    if kind != "position":
        Jw = plant.CalcJacobianAngularVelocity(context, kV, frame, world, world)
        if kind == "pose":
            rows.append(Jw)
        else:
            R = plant.CalcRelativeRotationMatrix(context, world, frame).matrix()
            t = np.asarray(tool_axis) / np.linalg.norm(tool_axis)
            U = EndEffector(frame, TOOL_POINT, axes, kind=kind, tool_axis=t).pointing_basis
            np.testing.assert_allclose(U @ t, 0.0, atol=1e-15)
            rows.append(U @ R.T @ Jw)
    return np.vstack(rows)


TASKS = [
    ("position", (0, 1, 2)),
    ("position", (0, 2)),
    ("pointing", (0, 1, 2)),
    ("pointing", (1,)),
    ("pose", (0, 1, 2)),
    ("pose", (2, 0)),
]


@pytest.mark.parametrize("kind, axes", TASKS)
def test_task_rows_and_decoupling_terms_match_drake(kind, axes):
    """J, D = J M^-1 B, b and the measure on Drake's own Jacobians and mass matrix."""
    plant, frame = spatial_arm(passive=(3,))
    tool_axis = (0.2, -0.3, 1.0)
    ee = end_effector(frame, kind, axes, tool_axis)
    context = plant.CreateDefaultContext()
    rng = np.random.default_rng(11)
    partition = actuation_partition(plant)
    for _ in range(4):
        x = random_state(rng, 7)
        plant.SetPositionsAndVelocities(context, x)
        J = reference_rows(plant, context, frame, kind, axes, tool_axis)
        M = plant.CalcMassMatrixViaInverseDynamics(context)
        D = J @ np.linalg.solve(M, partition.B)
        terms = calc_decoupling_terms(plant, context, ee)
        np.testing.assert_allclose(terms.J, J, atol=1e-12)
        np.testing.assert_allclose(calc_task_jacobian(plant, context, ee), J, atol=1e-12)
        np.testing.assert_allclose(terms.D, D, atol=1e-10)
        np.testing.assert_allclose(terms.pdot, J @ x[7:], atol=1e-12)
        assert terms.measure == pytest.approx(np.linalg.det(D @ D.T), rel=1e-8)
        p = plant.CalcPointsPositions(context, frame, TOOL_POINT, plant.world_frame())[:, 0]
        np.testing.assert_allclose(terms.p, p[list(axes)], atol=1e-14)
        if kind != "position":
            R = plant.CalcRelativeRotationMatrix(context, plant.world_frame(), frame).matrix()
            np.testing.assert_allclose(terms.R_WF, R, atol=1e-14)


def task_velocity(plant, context, frame, kind, axes, tool_axis, x):
    """The task velocity y(q, v) in the test: position rates, then w or U R^T w."""
    plant.SetPositionsAndVelocities(context, x)
    return reference_rows(plant, context, frame, kind, axes, tool_axis) @ x[plant.num_positions() :]


@pytest.mark.parametrize("kind, axes", TASKS)
def test_task_acceleration_is_the_derivative_of_the_task_velocity(kind, axes):
    """J vdot + Jdot v = d/dt (J v) along the motion; for pointing d/dt (U R^T w) = U R^T wdot."""
    plant, frame = spatial_arm(passive=(3,))
    tool_axis = (0.2, -0.3, 1.0)
    ee = end_effector(frame, kind, axes, tool_axis)
    context = plant.CreateDefaultContext()
    rng = np.random.default_rng(12)
    h = 1e-6
    for _ in range(3):
        x = random_state(rng, 7)
        vdot = rng.uniform(-2, 2, 7)
        plant.SetPositionsAndVelocities(context, x)
        terms = calc_decoupling_terms(plant, context, ee)
        step = np.concatenate([x[7:], vdot])  # qdot = v for these joints
        plus = task_velocity(plant, context, frame, kind, axes, tool_axis, x + h * step)
        minus = task_velocity(plant, context, frame, kind, axes, tool_axis, x - h * step)
        np.testing.assert_allclose(
            terms.J @ vdot + terms.Jdot_v, (plus - minus) / (2 * h), atol=1e-7
        )


# ---------------------------------------------------------------------------
# The error functions.
# ---------------------------------------------------------------------------


def test_rotation_helpers_agree_with_drake():
    rng = np.random.default_rng(3)
    for _ in range(20):
        R = random_rotation(rng)
        q = np.array(rotation_to_quaternion(R))
        drake_q = RotationMatrix(R).ToQuaternion().wxyz()
        drake_q = drake_q if drake_q[0] >= 0 else -drake_q
        np.testing.assert_allclose(q, drake_q, atol=1e-14)
        np.testing.assert_allclose(quaternion_to_rotation(3.0 * q), R, atol=1e-14)
        np.testing.assert_allclose(rotation_vector(q), axis_angle_vector(R), atol=1e-12)
        np.testing.assert_allclose(rotation_vector(-q), axis_angle_vector(R), atol=1e-12)
    np.testing.assert_allclose(rotation_vector([1.0, 1e-14, 0.0, 0.0]), [2e-14, 0.0, 0.0])
    with pytest.raises(FreeswingError, match="quaternion .* must be nonzero and finite"):
        rotation_vector([0.0, 0.0, 0.0, 0.0])


# ---------------------------------------------------------------------------
# The controller on every kind: the task acceleration is v_cmd.
# ---------------------------------------------------------------------------


def desired_inputs(rng, ee):
    """Random desired inputs in the ports' layout, and R_d."""
    k = ee.position_size
    if ee.kind == "position":
        return rng.uniform(-1, 1, 2 * k), rng.uniform(-1, 1, k), None
    q_d = rng.normal(size=4)
    desired_state = np.concatenate(
        [rng.uniform(-1, 1, k), 2.5 * q_d, rng.uniform(-1, 1, k), rng.uniform(-1, 1, 3)]
    )
    R_d = RotationMatrix(q_to_drake(q_d / np.linalg.norm(q_d))).matrix()
    return desired_state, rng.uniform(-1, 1, k + 3), R_d


def reference_command(plant, context, frame, ee, kp, kd, desired_state, desired_acc, R_d):
    """v_cmd in the test, from Drake's kinematics and the task definitions."""
    k, m = ee.position_size, ee.m
    world, kV = plant.world_frame(), JacobianWrtVariable.kV
    v = plant.GetVelocities(context)
    p = plant.CalcPointsPositions(context, frame, TOOL_POINT, world)[list(ee.axes), 0]
    Jt = plant.CalcJacobianTranslationalVelocity(context, kV, frame, TOOL_POINT, world, world)
    pdot = Jt[list(ee.axes)] @ v
    if ee.kind == "position":
        e, edot, ff = desired_state[:k] - p, desired_state[k:] - pdot, desired_acc
    else:
        R = plant.CalcRelativeRotationMatrix(context, world, frame).matrix()
        w = plant.CalcJacobianAngularVelocity(context, kV, frame, world, world) @ v
        w_d, alpha_d = desired_state[2 * k + 4 :], desired_acc[k:]
        if ee.kind == "pose":
            S, e_o = np.eye(3), axis_angle_vector(R_d @ R.T)
        else:
            S = ee.pointing_basis @ R.T
            a, a_d = R @ ee.tool_axis, R_d @ ee.tool_axis
            cross = np.cross(a, a_d)
            angle = np.arctan2(np.linalg.norm(cross), a @ a_d)
            e_o = angle * cross / np.linalg.norm(cross)
        e = np.concatenate([desired_state[:k] - p, S @ e_o])
        edot = np.concatenate([desired_state[k + 4 : 2 * k + 4] - pdot, S @ (w_d - w)])
        ff = np.concatenate([desired_acc[:k], S @ alpha_d])
    assert e.size == edot.size == ff.size == m
    return ff + kd * edot + kp * e


def applied_task_acceleration(plant, context, frame, ee, tau):
    """J vdot + Jdot v with vdot from Drake's forward dynamics under tau; also checks M vdot + F."""
    plant.get_actuation_input_port().FixValue(context, tau)
    nq = plant.num_positions()
    vdot = plant.EvalTimeDerivatives(context).CopyToVector()[nq:]
    terms = calc_decoupling_terms(plant, context, ee)
    np.testing.assert_allclose(terms.M @ vdot + terms.F, terms.partition.B @ tau, atol=1e-8)
    return terms.J @ vdot + terms.Jdot_v


CONTROLLED = [
    ("position", (0, 1, 2), (3,)),
    ("pointing", (0, 1, 2), (3,)),
    ("pose", (0, 1, 2), ()),
    ("pose", (0, 2), (3,)),
]


@pytest.mark.parametrize("posture", [0.0, 5.0], ids=["paper", "posture"])
@pytest.mark.parametrize("kind, axes, passive", CONTROLLED)
def test_the_controller_linearizes_every_task_kind(kind, axes, passive, posture):
    """Applying the actuation gives J vdot + Jdot v = v_cmd. With the posture term the
    live joints' self-motion acceleration is the PD: Pi B^T vdot = Pi a_0, Pi the
    orthogonal projector onto null(J~), J~ = D W^-1, W = B^T M^-1 B (from Drake's M)."""
    plant, frame = spatial_arm(passive=passive)
    ee = end_effector(frame, kind, axes, tool_axis=(0.3, 0.1, 1.0))
    m = ee.m
    kp, kd = np.linspace(400, 900, m), np.linspace(40, 60, m)
    q_star = Q_NOMINAL + 0.2
    omega, zeta = posture, 0.8
    config = ControllerConfig(
        kp=kp.tolist(),
        kd=kd.tolist(),
        posture_frequency=omega,
        posture_damping_ratio=zeta,
        posture=q_star.tolist(),
        null_space_damping=0.0 if posture else 1.0,
    )
    controller = CartesianUnderactuatedController(plant, ee, config)
    assert controller.GetInputPort("desired_state").size() == ee.desired_state_size
    context = controller.CreateDefaultContext()
    plant_context = plant.CreateDefaultContext()
    B = plant.MakeActuationMatrix()
    rng = np.random.default_rng(21)
    for _ in range(4):
        x = random_state(rng, 7)
        desired_state, desired_acc, R_d = desired_inputs(rng, ee)
        controller.GetInputPort("estimated_state").FixValue(context, x)
        controller.GetInputPort("desired_state").FixValue(context, desired_state)
        controller.GetInputPort("desired_acceleration").FixValue(context, desired_acc)
        tau = controller.GetOutputPort("actuation").Eval(context)
        plant.SetPositionsAndVelocities(plant_context, x)
        v_cmd = reference_command(
            plant, plant_context, frame, ee, kp, kd, desired_state, desired_acc, R_d
        )
        achieved = applied_task_acceleration(plant, plant_context, frame, ee, tau)
        np.testing.assert_allclose(achieved, v_cmd, atol=1e-8 * max(1.0, np.abs(v_cmd).max()))
        if posture:
            vdot = plant.EvalTimeDerivatives(plant_context).CopyToVector()[7:]
            M = plant.CalcMassMatrixViaInverseDynamics(plant_context)
            J = reference_rows(plant, plant_context, frame, kind, axes, ee.tool_axis)
            W = B.T @ np.linalg.solve(M, B)
            J_tilde = J @ np.linalg.solve(M, B) @ np.linalg.inv(W)
            Pi = np.eye(B.shape[1]) - np.linalg.pinv(J_tilde) @ J_tilde
            a_0 = B.T @ (omega**2 * (q_star - x[:7]) - 2 * zeta * omega * x[7:])
            np.testing.assert_allclose(Pi @ (B.T @ vdot), Pi @ a_0, atol=1e-8)


def test_the_posture_term_changes_the_torque_only_in_the_null_space():
    plant, frame = spatial_arm(passive=(3,))
    ee = end_effector(frame, "position")
    posture = (Q_NOMINAL + 0.3).tolist()
    plain = CartesianUnderactuatedController(plant, ee, ControllerConfig(posture=posture))
    held = CartesianUnderactuatedController(
        plant, ee, ControllerConfig(posture=posture, posture_frequency=5.0)
    )
    rng = np.random.default_rng(4)
    x = random_state(rng, 7)
    taus = []
    for controller in (plain, held):
        context = controller.CreateDefaultContext()
        controller.GetInputPort("estimated_state").FixValue(context, x)
        controller.GetInputPort("desired_state").FixValue(context, rng.uniform(-1, 1, 6))
        controller.GetInputPort("desired_acceleration").FixValue(context, np.zeros(3))
        taus.append(controller.GetOutputPort("actuation").Eval(context).copy())
        rng = np.random.default_rng(4)
        random_state(rng, 7)
    plant_context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(plant_context, x)
    D = calc_decoupling_terms(plant, plant_context, ee).D
    difference = taus[1] - taus[0]
    assert np.linalg.norm(difference) > 1e-3  # it acts
    np.testing.assert_allclose(D @ difference, 0.0, atol=1e-9)  # and only in the null space


def test_spin_about_the_tool_axis_is_free_in_a_pointing_task():
    """Desired spin (w_d, alpha_d along the tool axis) changes no torque: S a = 0."""
    plant, frame = spatial_arm(passive=(3,))
    ee = end_effector(frame, "pointing", tool_axis=(0.3, 0.1, 1.0))
    controller = CartesianUnderactuatedController(plant, ee)
    context = controller.CreateDefaultContext()
    plant_context = plant.CreateDefaultContext()
    rng = np.random.default_rng(8)
    x = random_state(rng, 7)
    plant.SetPositionsAndVelocities(plant_context, x)
    R = plant.CalcRelativeRotationMatrix(plant_context, plant.world_frame(), frame).matrix()
    a = R @ ee.tool_axis
    desired_state, desired_acc, _ = desired_inputs(rng, ee)
    controller.GetInputPort("estimated_state").FixValue(context, x)
    controller.GetInputPort("desired_acceleration").FixValue(context, desired_acc)
    port = controller.GetOutputPort("actuation")
    controller.GetInputPort("desired_state").FixValue(context, desired_state)
    tau = port.Eval(context).copy()
    spun = desired_state.copy()
    spun[-3:] += 7.0 * a
    controller.GetInputPort("desired_state").FixValue(context, spun)
    np.testing.assert_allclose(port.Eval(context), tau, atol=1e-9)
    tilted = desired_state.copy()
    tilted[-3:] += 7.0 * np.cross(a, [1.0, 0.0, 0.0])
    controller.GetInputPort("desired_state").FixValue(context, tilted)
    assert np.abs(port.Eval(context) - tau).max() > 1e-3  # a tilt rate does change it


@pytest.mark.parametrize("kind", ["position", "pose", "pointing"])
def test_the_locked_joint_law_follows_the_task_kind(kind):
    """LockedJointController uses the same task error: with joint 3 held, task acc = v_cmd."""
    plant, frame = spatial_arm()
    ee = end_effector(frame, kind, (0, 1) if kind == "pose" else (0, 1, 2))
    m = ee.m
    kp, kd = np.linspace(300, 600, m), np.linspace(30, 50, m)
    law = LockedJointController(plant, ee, ["joint3"], ControllerConfig(kp=kp, kd=kd))
    assert law.GetInputPort("desired_state").size() == ee.desired_state_size
    context = law.CreateDefaultContext()
    plant_context = plant.CreateDefaultContext()
    rng = np.random.default_rng(31)
    for _ in range(3):
        x = random_state(rng, 7)
        desired_state, desired_acc, R_d = desired_inputs(rng, ee)
        law.GetInputPort("estimated_state").FixValue(context, x)
        law.GetInputPort("desired_state").FixValue(context, desired_state)
        law.GetInputPort("desired_acceleration").FixValue(context, desired_acc)
        tau = law.GetOutputPort("actuation").Eval(context)
        assert tau[2] == 0.0
        plant.SetPositionsAndVelocities(plant_context, x)
        v_cmd = reference_command(
            plant, plant_context, frame, ee, kp, kd, desired_state, desired_acc, R_d
        )
        terms = calc_decoupling_terms(plant, plant_context, ee)
        # M vdot + F = B tau + e3 lambda with e3 . vdot = 0: the KKT system of the lock.
        e3 = np.zeros(7)
        e3[2] = 1.0
        kkt = np.block([[terms.M, -e3[:, None]], [e3[None, :], np.zeros((1, 1))]])
        rhs = np.concatenate([terms.partition.B @ tau - terms.F, [0.0]])
        vdot = np.linalg.solve(kkt, rhs)[:7]
        np.testing.assert_allclose(terms.J @ vdot + terms.Jdot_v, v_cmd, atol=1e-7)


# ---------------------------------------------------------------------------
# Closed-loop behaviour: the pose error dynamics, and the posture held.
# ---------------------------------------------------------------------------


def closed_loop(plant, controller, desired_state, desired_acc):
    builder = DiagramBuilder()
    builder.AddSystem(plant)
    builder.AddSystem(controller)
    state = builder.AddSystem(ConstantVectorSource(desired_state))
    acc = builder.AddSystem(ConstantVectorSource(desired_acc))
    builder.Connect(plant.get_state_output_port(), controller.GetInputPort("estimated_state"))
    builder.Connect(state.get_output_port(), controller.GetInputPort("desired_state"))
    builder.Connect(acc.get_output_port(), controller.GetInputPort("desired_acceleration"))
    builder.Connect(controller.GetOutputPort("actuation"), plant.get_actuation_input_port())
    return builder.Build()


def simulator_for(diagram, plant, x0, accuracy=1e-11):
    simulator = Simulator(diagram)
    simulator.get_mutable_integrator().set_target_accuracy(accuracy)
    simulator.get_mutable_integrator().set_maximum_step_size(2e-3)
    context = simulator.get_mutable_context()
    plant.SetPositionsAndVelocities(plant.GetMyMutableContextFromRoot(context), x0)
    simulator.Initialize()
    return simulator


@pytest.mark.parametrize(
    "passive, axes, times",
    [
        ((), (0, 1, 2), [0.1, 0.3, 0.6, 1.0, 1.5]),
        # Orientation only, joint 3 swinging freely: its motion (not commanded,
        # r - m = 3 < n - m = 4) soon gets fast, so the run is short.
        ((3,), (), [0.1, 0.3, 0.6]),
    ],
    ids=["fully actuated, pose", "joint 3 passive, orientation"],
)
def test_pose_error_follows_the_closed_form(passive, axes, times):
    """Constant R_d, an error theta0 about a fixed axis, at rest: the error stays on that axis
    with theta(t) = (1 + w t) e^(-w t) theta0 (Kp = w^2, Kd = 2 w)."""
    plant, frame = spatial_arm(passive=passive)
    ee = end_effector(frame, "pose", axes)
    omega, theta0 = 8.0, 0.5
    n = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    config = ControllerConfig(kp=[omega**2], kd=[2 * omega], posture_frequency=3.0)
    controller = CartesianUnderactuatedController(plant, ee, config)
    x0 = np.concatenate([Q_NOMINAL, np.zeros(7)])
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, x0)
    R0 = plant.CalcRelativeRotationMatrix(context, plant.world_frame(), frame)
    p0 = plant.CalcPointsPositions(context, frame, TOOL_POINT, plant.world_frame())[:, 0]
    R_d = RotationMatrix(_angle_axis(theta0, n)) @ R0
    q_d = R_d.ToQuaternion().wxyz()
    k = len(axes)
    desired_state = np.concatenate([p0[list(axes)], q_d, np.zeros(k + 3)])
    diagram = closed_loop(plant, controller, desired_state, np.zeros(k + 3))
    simulator = simulator_for(diagram, plant, x0, accuracy=1e-10)
    plant_context = plant.GetMyContextFromRoot(simulator.get_context())
    for t in times:
        simulator.AdvanceTo(t)
        R = plant.CalcRelativeRotationMatrix(plant_context, plant.world_frame(), frame)
        error = axis_angle_vector((R_d @ R.inverse()).matrix())
        expected = (1 + omega * t) * np.exp(-omega * t) * theta0
        np.testing.assert_allclose(error, expected * n, atol=1e-9)
        p = plant.CalcPointsPositions(plant_context, frame, TOOL_POINT, plant.world_frame())
        np.testing.assert_allclose(p[list(axes), 0], p0[list(axes)], atol=1e-9)


def _angle_axis(angle, axis):
    from pydrake.common.eigen_geometry import AngleAxis

    return AngleAxis(angle, axis)


def test_a_pointing_task_converges():
    plant, frame = spatial_arm()
    ee = end_effector(frame, "pointing", (0, 1, 2), tool_axis=(0.0, 0.0, 1.0))
    controller = CartesianUnderactuatedController(
        plant, ee, ControllerConfig(kp=[100.0], kd=[20.0], posture_frequency=3.0)
    )
    x0 = np.concatenate([Q_NOMINAL, np.zeros(7)])
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, x0)
    R0 = plant.CalcRelativeRotationMatrix(context, plant.world_frame(), frame)
    p0 = plant.CalcPointsPositions(context, frame, TOOL_POINT, plant.world_frame())[:, 0]
    tilt = np.cross(R0.matrix() @ ee.tool_axis, [1.0, 0.0, 0.0])  # orthogonal to the tool axis
    R_d = RotationMatrix(_angle_axis(0.4, tilt / np.linalg.norm(tilt))) @ R0
    desired_state = np.concatenate([p0, R_d.ToQuaternion().wxyz(), np.zeros(6)])
    diagram = closed_loop(plant, controller, desired_state, np.zeros(6))
    simulator = simulator_for(diagram, plant, x0, accuracy=1e-8)

    def angle():
        plant_context = plant.GetMyContextFromRoot(simulator.get_context())
        R = plant.CalcRelativeRotationMatrix(plant_context, plant.world_frame(), frame).matrix()
        a, a_d = R @ ee.tool_axis, R_d.matrix() @ ee.tool_axis
        return np.arctan2(np.linalg.norm(np.cross(a, a_d)), a @ a_d)

    assert angle() == pytest.approx(0.4, abs=1e-12)
    simulator.AdvanceTo(2.0)
    assert angle() < 1e-5


def null_space_velocity(plant, ee, q, speed):
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    J = calc_task_jacobian(plant, context, ee)
    basis = np.linalg.svd(J)[2][J.shape[0] :]  # rows span null(J)
    direction = basis.T @ np.ones(basis.shape[0])
    return speed * direction / np.linalg.norm(direction)


def planar_redundant_arm():
    params = ArmParameters(lengths=(1, 1, 1), masses=(1, 1, 1), passive=(), plane="vertical")
    plant, arm = make_arm_plant(params)
    return plant, arm.end_effector, np.array([0.4, 0.9, -0.7])


def spatial_redundant_arm():
    plant, frame = spatial_arm()
    return plant, end_effector(frame, "position"), Q_NOMINAL.copy()


@pytest.mark.parametrize("make", [planar_redundant_arm, spatial_redundant_arm])
def test_the_posture_term_brings_the_self_motion_to_rest_at_the_posture(make):
    """A self-motion kick v0 at q*: with the posture term q returns to q* as the linearized
    null-space dynamics eta'' + 2 w eta' + w^2 eta = 0 say, |q - q*| = |v0| t e^(-w t);
    with null-space damping alone the self-motion sags under gravity, far from q*."""
    plant, ee, q_star = make()
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q_star)
    p0 = calc_decoupling_terms(plant, context, ee).p
    speed, omega = 0.02, 4.0
    v0 = null_space_velocity(plant, ee, q_star, speed)
    desired = np.concatenate([p0, np.zeros(ee.m)])
    x0 = np.concatenate([q_star, v0])
    runs = {
        "posture": (ControllerConfig(posture_frequency=omega), [0.25, 0.5, 1.0, 2.0, 4.0]),
        "damping only": (ControllerConfig(null_space_damping=10.0), [0.5]),
    }
    final = {}
    for name, (config, times) in runs.items():
        plant, ee, _ = make()  # a plant per diagram
        controller = CartesianUnderactuatedController(plant, ee, config)
        diagram = closed_loop(plant, controller, desired, np.zeros(ee.m))
        simulator = simulator_for(diagram, plant, x0, accuracy=1e-9)
        if name == "posture":  # latched from the state at initialization
            controller_context = controller.GetMyContextFromRoot(simulator.get_context())
            np.testing.assert_array_equal(controller.posture(controller_context), q_star)
        plant_context = plant.GetMyContextFromRoot(simulator.get_context())
        for t in times:
            simulator.AdvanceTo(t)
            error = np.linalg.norm(plant.GetPositions(plant_context) - q_star)
            if name == "posture":
                assert error == pytest.approx(speed * t * np.exp(-omega * t), rel=0.01)
        tip = calc_decoupling_terms(plant, plant_context, ee).p
        np.testing.assert_allclose(tip, p0, atol=1e-7)
        final[name] = error
    assert final["posture"] < 1e-8
    assert final["damping only"] > 0.1


@pytest.mark.parametrize("make", [planar_redundant_arm, spatial_redundant_arm])
def test_the_posture_holds_against_gravity(make):
    """At rest at q* on the task point the law gives vdot = 0; the paper's law lets it sag."""
    plant, ee, q_star = make()
    n = plant.num_positions()
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q_star)
    p0 = calc_decoupling_terms(plant, context, ee).p
    accelerations = {}
    for name, frequency in {"posture": 4.0, "paper": 0.0}.items():
        controller = CartesianUnderactuatedController(
            plant, ee, ControllerConfig(posture_frequency=frequency, posture=q_star.tolist())
        )
        controller_context = controller.CreateDefaultContext()
        controller.GetInputPort("estimated_state").FixValue(
            controller_context, np.concatenate([q_star, np.zeros(n)])
        )
        controller.GetInputPort("desired_state").FixValue(
            controller_context, np.concatenate([p0, np.zeros(ee.m)])
        )
        controller.GetInputPort("desired_acceleration").FixValue(controller_context, np.zeros(ee.m))
        tau = controller.GetOutputPort("actuation").Eval(controller_context)
        plant.get_actuation_input_port().FixValue(context, tau)
        accelerations[name] = plant.EvalTimeDerivatives(context).CopyToVector()[n:]
    np.testing.assert_allclose(accelerations["posture"], 0.0, atol=1e-9)
    assert np.abs(accelerations["paper"]).max() > 1e-2


# ---------------------------------------------------------------------------
# Bad values.
# ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(posture_frequency=-1.0), r"posture_frequency must be a finite number >= 0"),
        (
            dict(posture_damping_ratio=0.0),
            r"posture_damping_ratio must be a finite number > 0, got 0.0",
        ),
        (dict(posture=[0.0, float("nan")]), r"posture must be finite joint positions"),
        (dict(posture="upright"), r"posture must be numbers, got 'upright'"),
    ],
)
def test_config_refuses_bad_values(kwargs, message):
    with pytest.raises(FreeswingError, match=message):
        ControllerConfig(**kwargs)


def test_controller_refuses_bad_task_values():
    plant, frame = spatial_arm(passive=(3,))
    pose = end_effector(frame, "pose", (0, 2))
    with pytest.raises(FreeswingError, match=r"kp must be a scalar or 5 values \(one per task"):
        CartesianUnderactuatedController(plant, pose, ControllerConfig(kp=[1.0, 2.0, 3.0]))
    with pytest.raises(FreeswingError, match=r"posture must be 7 joint positions .* got \[0.0\]"):
        CartesianUnderactuatedController(plant, pose, ControllerConfig(posture=[0.0]))
    with pytest.raises(
        FreeswingError,
        match=r"r = 5 actuated .* 6 controlled coordinates \(xyz and the orientation\)",
    ):
        CartesianUnderactuatedController(
            plant, end_effector(frame, "pose"), passive_joints=["joint1"]
        )
    controller = CartesianUnderactuatedController(plant, pose)
    context = controller.CreateDefaultContext()
    controller.GetInputPort("estimated_state").FixValue(
        context, np.concatenate([Q_NOMINAL, np.zeros(7)])
    )
    controller.GetInputPort("desired_state").FixValue(context, np.zeros(11))
    controller.GetInputPort("desired_acceleration").FixValue(context, np.zeros(5))
    with pytest.raises(FreeswingError, match=r"desired quaternion \(w, x, y, z\) must be nonzero"):
        controller.GetOutputPort("actuation").Eval(context)


def test_evaluator_serves_any_context_for_every_kind():
    """One DecouplingEvaluator, two states: no state kept between evaluations."""
    plant, frame = spatial_arm(passive=(3,))
    for kind in TASK_KINDS:
        ee = end_effector(frame, kind)
        evaluator = DecouplingEvaluator(plant, ee)
        forces = evaluator.make_forces()
        c1, c2 = plant.CreateDefaultContext(), plant.CreateDefaultContext()
        plant.SetPositions(c1, Q_NOMINAL)
        plant.SetPositions(c2, Q_NOMINAL + 0.4)
        first = evaluator.evaluate(c1, forces)
        evaluator.evaluate(c2, forces)
        again = evaluator.evaluate(c1, forces)
        for a, b in zip(first, again):
            np.testing.assert_array_equal(a, b)
        assert first[1].shape == (ee.m, 7)


# ---------------------------------------------------------------------------
# The UR5 (example-robot-data): the posture term holds its self-motion.
# ---------------------------------------------------------------------------

UR5_SEED = np.array([0.0, -1.57, 1.57, -1.57, -1.57, 0.0])  # the shipped UR5 scenarios' seed


def ur5_plant():
    """(plant, tool0) of example-robot-data's UR5 (fixed to the world by its URDF)."""
    import importlib.metadata
    from pathlib import Path

    from replay_helpers import skip_unless

    try:
        distribution = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        distribution = None
    skip_unless(
        distribution is not None,
        "example-robot-data is not installed (pip install 'freeswing[robots]')",
    )
    folder = next(
        Path(distribution.locate_file(entry)).parent
        for entry in distribution.files
        if entry.name == "package.xml" and entry.parent.name == "example-robot-data"
    )
    plant = MultibodyPlant(0.0)
    parser = Parser(plant)
    parser.package_map().Add("example-robot-data", str(folder))
    parser.AddModels(str(folder / "robots/ur_description/urdf/ur5_robot.urdf"))
    plant.Finalize()
    return plant, plant.GetFrameByName("tool0")


def ur5_line_run(passive_joints, config, t_final=4.0):
    """tool0 on a 0.15 m line in 4 s from the seed: (largest tip error, joint travel)."""
    from pydrake.systems.analysis import ApplySimulatorConfig, SimulatorConfig

    from freeswing.systems.trajectories import StraightLineSource

    plant, tool = ur5_plant()
    ee = EndEffector(tool, np.zeros(3), (0, 1, 2))
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, UR5_SEED)
    start = plant.CalcPointsPositions(context, tool, np.zeros(3), plant.world_frame())[:, 0]
    source = StraightLineSource(start, start + [-0.1, 0.1, 0.05], t_final)
    builder = DiagramBuilder()
    builder.AddSystem(plant)
    controller = builder.AddSystem(
        CartesianUnderactuatedController(plant, ee, config, passive_joints=passive_joints)
    )
    builder.AddSystem(source)
    builder.Connect(plant.get_state_output_port(), controller.GetInputPort("estimated_state"))
    for name in ("desired_state", "desired_acceleration"):
        builder.Connect(source.GetOutputPort(name), controller.GetInputPort(name))
    builder.Connect(controller.GetOutputPort("actuation"), plant.get_actuation_input_port())
    simulator = Simulator(builder.Build())
    ApplySimulatorConfig(
        SimulatorConfig(integration_scheme="runge_kutta5", accuracy=1e-8, max_step_size=2.5e-3),
        simulator,
    )
    plant_context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    plant.SetPositions(plant_context, UR5_SEED)
    simulator.Initialize()
    times = np.linspace(0.0, t_final, 81)
    path = source.sample(times)[0]
    errors, travel = [], np.zeros(6)
    for t, p_d in zip(times, path):
        simulator.AdvanceTo(t)
        p = plant.CalcPointsPositions(plant_context, tool, np.zeros(3), plant.world_frame())
        errors.append(np.linalg.norm(p[:, 0] - p_d))
        travel = np.maximum(travel, np.abs(plant.GetPositions(plant_context) - UR5_SEED))
    return max(errors), travel


@pytest.mark.parametrize(
    "passive_joints", [["wrist_1_joint"], []], ids=["wrist_1 failed", "healthy"]
)
def test_the_posture_term_holds_the_ur5s_self_motion(passive_joints):
    """posture_frequency 5 rad/s, no null-space damping: on the line every live joint stays
    within 0.6 rad of its start and the tip within 1e-6 m (a failed wrist_1 swings as it
    will: its motion is not commanded). Healthy (r = 6 > m = 3) the paper's law with
    null-space damping alone turns wrist_1 by more than 3 rad on the same line."""
    error, travel = ur5_line_run(passive_joints, ControllerConfig(posture_frequency=5.0))
    live = [i for i in range(6) if not passive_joints or i != 3]  # wrist_1 is joint 4
    assert error <= 1e-6
    assert travel[live].max() < 0.6
    if not passive_joints:
        with np.errstate(all="ignore"):
            try:
                _, damped = ur5_line_run(passive_joints, ControllerConfig(null_space_damping=5.0))
            except (RuntimeError, FreeswingError):  # it may run into a singularity first
                damped = np.full(6, np.inf)
        assert damped.max() > 3.0
