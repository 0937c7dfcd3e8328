"""Task kinds (position, pointing, pose) on a spatial arm: rows, bias and errors.

The references are derived here, independently of freeswing.systems: Drake's
own Jacobians (translational, angular), rotations and mass matrix on the
same states, and numerical derivatives.
"""

import numpy as np
import pytest
from pydrake.math import RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable

from freeswing.systems.dynamics import (
    TASK_KINDS,
    DecouplingEvaluator,
    EndEffector,
    FreeswingError,
    actuation_partition,
    calc_decoupling_terms,
    calc_task_jacobian,
)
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
