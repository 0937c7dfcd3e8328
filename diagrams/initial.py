"""The initial state of a scenario: explicit, the paper's hanging rule, or IK.

The README's "paper's choices", item 4: the paper only says the end-effector starts on the
path's first point. The planar preset's default hangs the passive link along
gravity and closes the chain elbow-up (``hanging_configuration``). For any
model, ``ik_configuration`` solves pydrake's InverseKinematics for a
configuration that puts the controlled coordinates on the start point,
nearest to a nominal seed, with the passive joints in static equilibrium
under gravity (zero gravity torque on them) where that is feasible.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Sequence
from typing import Annotated

import numpy as np
from numpy.typing import ArrayLike
from pydrake.math import RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.plant import MultibodyPlant
from pydrake.solvers import Solve

from freeswing.diagrams.arm import hanging_configuration
from freeswing.diagrams.models import ModelHandles
from freeswing.diagrams.scenario import PlanarArmModel, Scenario
from freeswing.signals import reraise_interrupt
from freeswing.systems.arguments import Of, Range, check_arguments, check_vector, shown
from freeswing.systems.dynamics import (
    EndEffector,
    FreeswingError,
    calc_task_position,
    check_count,
)
from freeswing.systems.tasks import check_rotation

# How close (m, and rad for an orientation) the solved tip must be to the target.
IK_TOLERANCE = 1e-6


def rotation_array(name: str, R) -> np.ndarray:
    """``R`` (a RotationMatrix or a 3 x 3 rotation matrix) as a 3 x 3 array, or one
    FreeswingError sentence naming ``name`` (``tasks.check_rotation``)."""
    array = check_rotation(name, R)
    if array.shape != (3, 3):
        raise FreeswingError(f"{name} must be one rotation, got {array.shape[0]}")
    return array


def orientation_miss(
    end_effector: EndEffector,
    R_WF: RotationMatrix | ArrayLike,
    R_target: RotationMatrix | ArrayLike,
) -> float:
    """The angle (rad) between the frame and the target: the whole rotation for a pose,
    the tool axis's direction for pointing, 0 for a position task. ``R_WF`` and
    ``R_target`` are rotations (RotationMatrix or 3 x 3), whatever the task."""
    R_WF = rotation_array("R_WF", R_WF)
    if R_target is None:
        return 0.0
    R_target = rotation_array("R_target", R_target)
    if end_effector.kind == "position":
        return 0.0
    if end_effector.kind == "pointing":
        a, a_d = R_WF @ end_effector.tool_axis, R_target @ end_effector.tool_axis
        return float(np.arctan2(np.linalg.norm(np.cross(a, a_d)), a @ a_d))
    relative = R_target @ R_WF.T
    skew = relative - relative.T  # 2 sin(angle) [axis]x: precise where arccos is not
    sine = 0.5 * np.linalg.norm([skew[2, 1], skew[0, 2], skew[1, 0]])
    return float(np.arctan2(sine, (np.trace(relative) - 1.0) / 2.0))


def _miss(plant, end_effector: EndEffector, q, target, rotation=None) -> float:
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    miss = float(np.linalg.norm(calc_task_position(plant, context, end_effector) - target))
    if rotation is not None:
        R_WF = end_effector.frame.CalcRotationMatrixInWorld(context).matrix()
        miss = max(miss, orientation_miss(end_effector, R_WF, rotation))
    return miss


# The lever (m) of the points along the frame's axes that pin its orientation.
ORIENTATION_LEVER_M = 0.1


def _frame_with_z(direction) -> np.ndarray:
    """A rotation (3 x 3) whose third column is the unit vector ``direction``."""
    z = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    helper = np.eye(3)[int(np.argmin(np.abs(z)))]
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _add_orientation_constraint(ik, plant, end_effector: EndEffector, rotation, target) -> None:
    """The frame's orientation (pose) or its tool axis's direction (pointing) at ``rotation``.

    With all three position axes controlled (``target`` the point's world position), as
    points along the frame's axes (or the tool axis), ORIENTATION_LEVER_M from the
    controlled point, each placed where the target rotation puts it: position
    constraints, well conditioned at the solution (Drake's angle bounds are on a
    cosine, flat where the angle is 0). Else Drake's orientation or angle constraint.
    """
    from pydrake.math import RigidTransform, RotationMatrix

    R_target = np.asarray(rotation)
    if end_effector.position_size == 3:
        # (point along, its frame A's rotation in world, lower, upper bounds in A): full rank.
        # The first point fixes an axis's direction (2 rows: x = y = 0 in A, whose z is
        # that axis; z >= 0 keeps it from pointing the other way); for a pose the second
        # fixes the spin about it (1 row: its z in A = R_target, y >= 0).
        axis = end_effector.tool_axis if end_effector.kind == "pointing" else np.eye(3)[0]
        direction = R_target @ axis
        rows = [
            (axis, _frame_with_z(direction), [0.0, 0.0, 0.0], [0.0, 0.0, np.inf]),
        ]
        if end_effector.kind == "pose":
            rows.append((np.eye(3)[1], R_target, [-np.inf, 0.0, 0.0], [np.inf, np.inf, 0.0]))
        for along, R_WA, lower, upper in rows:
            ik.AddPositionConstraint(
                frameB=end_effector.frame,
                p_BQ=np.asarray(end_effector.p_FE) + ORIENTATION_LEVER_M * np.asarray(along),
                frameAbar=plant.world_frame(),
                X_AbarA=RigidTransform(RotationMatrix(R_WA), np.asarray(target, dtype=float)),
                p_AQ_lower=np.array(lower),
                p_AQ_upper=np.array(upper),
            )
        return
    if end_effector.kind == "pose":
        ik.AddOrientationConstraint(
            frameAbar=plant.world_frame(),
            R_AbarA=RotationMatrix(R_target),
            frameBbar=end_effector.frame,
            R_BbarB=RotationMatrix(),
            theta_bound=IK_TOLERANCE,
        )
    else:
        axis = np.asarray(end_effector.tool_axis)
        ik.AddAngleBetweenVectorsConstraint(
            frameA=plant.world_frame(),
            na_A=R_target @ axis,
            frameB=end_effector.frame,
            nb_B=axis,
            angle_lower=0.0,
            angle_upper=IK_TOLERANCE,
        )


def ik_configuration(
    plant: MultibodyPlant,
    end_effector: Annotated[EndEffector, Of("plant")],
    target: ArrayLike,
    *,
    seed: ArrayLike | None = None,
    passive_joints: str | Sequence[str] = (),
    equilibrium: bool = True,
    restarts: Annotated[int, Range(0, MAX_IK_RESTARTS)] | None = None,
    rotation: RotationMatrix | ArrayLike | None = None,
) -> np.ndarray:
    """A configuration whose controlled coordinates equal ``target``.

    For a pointing or pose task, ``rotation`` (3 x 3, R_WF) is the frame's
    target orientation (its tool axis's direction, for pointing).

    Minimizes |q - seed|^2 subject to the tip constraint and the joint
    limits; with ``equilibrium``, also asks that gravity exert no torque on
    the passive joints, and drops that wish when it is infeasible. When the
    seed fails, ``restarts`` (default IK_RESTARTS) more starting guesses,
    spread over the joint ranges, are tried.

    Raises:
        FreeswingError: when no configuration within IK_TOLERANCE was found,
            saying by how much the best one misses.
    """
    target = np.asarray(target, dtype=float).reshape(-1)
    if target.size != len(end_effector.axes):
        raise FreeswingError(
            f"the target must hold {len(end_effector.axes)} coordinates (the end effector's "
            f"axes), got {target.size}: {target.tolist()!r}"
        )
    nq = plant.num_positions()
    seed = np.zeros(nq) if seed is None or np.size(seed) == 0 else np.asarray(seed, dtype=float)
    if seed.shape != (nq,):
        raise FreeswingError(
            f"initial.seed needs {nq} joint positions, got {seed.size}: {shown(seed.tolist())}"
        )
    if rotation is not None:
        rotation = rotation_array("rotation", rotation)
        if end_effector.kind == "position":
            raise FreeswingError(
                "rotation is for a pointing or pose task; this end effector's task is a "
                "position (give no rotation)"
            )
    lower = np.full(3, -np.inf)
    upper = np.full(3, np.inf)
    for k, axis in enumerate(end_effector.axes):
        lower[axis] = upper[axis] = target[k]
    if isinstance(passive_joints, str):  # one joint's name, not its letters
        passive_joints = (passive_joints,)
    unknown = [name for name in passive_joints if not plant.HasJointNamed(name)]
    if unknown:
        raise FreeswingError(f"passive_joints names no joint of the plant: {unknown[0]!r}")
    passive_v = _passive_velocity_indices(plant, passive_joints)
    attempts = [True, False] if equilibrium and passive_v and _has_gravity(plant) else [False]
    best_miss = np.inf
    # The seed first; then, deterministically, other starting guesses (the seed of a
    # planar arm, q = 0, is its straight and singular pose, where a local solver stalls).
    if restarts is None:
        restarts = IK_RESTARTS
    elif check_count("restarts", restarts) > MAX_IK_RESTARTS:
        raise FreeswingError(f"restarts must be at most {MAX_IK_RESTARTS}, got {restarts!r}")
    guesses = [seed] + [_spread(plant, k) for k in range(restarts)]
    for with_equilibrium, guess in itertools.product(attempts, guesses):
        ik = InverseKinematics(plant, with_joint_limits=True)
        ik.AddPositionConstraint(
            frameB=end_effector.frame,
            p_BQ=end_effector.p_FE,
            frameA=plant.world_frame(),
            p_AQ_lower=lower,
            p_AQ_upper=upper,
        )
        if rotation is not None and end_effector.kind != "position":
            _add_orientation_constraint(ik, plant, end_effector, rotation, target)
        prog = ik.get_mutable_prog()
        q = ik.q()
        prog.AddQuadraticErrorCost(np.eye(nq), seed, q)
        if with_equilibrium:
            _add_equilibrium_constraint(prog, plant, q, passive_v)
        try:
            result = Solve(prog, guess)
        except RuntimeError as error:  # a Ctrl-C inside the equilibrium constraint
            reraise_interrupt(error)
            raise
        q_sol = result.GetSolution(q)
        miss = _miss(plant, end_effector, q_sol, target, rotation)
        if result.is_success() and miss <= IK_TOLERANCE:
            return q_sol
        if miss < best_miss:
            best_miss = miss
    coordinates = ", ".join(f"{x:g}" for x in target)
    oriented = " with its orientation" if rotation is not None else ""
    units = "m or rad" if rotation is not None else "m"
    raise FreeswingError(
        f"the path's start point ({coordinates}){oriented} is out of reach: the closest "
        f"configuration inverse kinematics found (from {len(guesses)} starting guesses) misses "
        f"it by {best_miss:.3g} {units}"
    )


# Starting guesses inverse kinematics tries after the seed (at most MAX_IK_RESTARTS).
IK_RESTARTS = 8
MAX_IK_RESTARTS = 1000


def _spread(plant, k: int) -> np.ndarray:
    """The k-th of a fixed sequence of configurations spread over the joint ranges."""
    rng = np.random.default_rng(1000 + k)
    lower = np.maximum(plant.GetPositionLowerLimits(), -np.pi)
    upper = np.minimum(plant.GetPositionUpperLimits(), np.pi)
    return rng.uniform(lower, upper)


def _has_gravity(plant) -> bool:
    return bool(np.linalg.norm(plant.gravity_field().gravity_vector()) > 0.0)


def _passive_velocity_indices(plant, passive_joints) -> list[int]:
    out = []
    for name in passive_joints:
        joint = plant.GetJointByName(name)
        out.extend(range(joint.velocity_start(), joint.velocity_start() + joint.num_velocities()))
    return out


def _add_equilibrium_constraint(prog, plant, q, passive_v):
    ad_plant = plant.ToAutoDiffXd()
    ad_context = ad_plant.CreateDefaultContext()

    def passive_gravity_torque(q_value):
        ad_plant.SetPositions(ad_context, q_value)
        return ad_plant.CalcGravityGeneralizedForces(ad_context)[passive_v]

    prog.AddConstraint(
        passive_gravity_torque,
        lb=np.zeros(len(passive_v)),
        ub=np.zeros(len(passive_v)),
        vars=q,
        description="passive joints in static equilibrium",
    )


def initial_state(
    scenario: Scenario,
    model: ModelHandles,
    start_point: ArrayLike,
    start_rotation: RotationMatrix | ArrayLike | None = None,
) -> tuple[np.ndarray, np.ndarray, str]:
    """(q0, v0, rule used) for a scenario built into ``model`` (ModelHandles).

    ``start_rotation`` (R_WF at the path's start) is what the inverse kinematics
    of a pointing or pose task's start also meets.
    """
    plant = model.plant
    nq, nv = plant.num_positions(), plant.num_velocities()
    initial = scenario.initial
    v0 = np.zeros(nv) if not initial.v0 else np.asarray(initial.v0, dtype=float)
    if v0.shape != (nv,):
        raise FreeswingError(f"initial.v0 needs {nv} joint velocities, got {v0.size}")
    if initial.seed and len(initial.seed) != nq:
        raise FreeswingError(f"initial.seed needs {nq} joint positions, got {len(initial.seed)}")
    if initial.q0:
        q0 = np.asarray(initial.q0, dtype=float)
        if q0.shape != (nq,):
            raise FreeswingError(f"initial.q0 needs {nq} joint positions, got {q0.size}")
        return q0, v0, "given"
    rule = initial.rule
    planar = isinstance(scenario.model, PlanarArmModel)
    if planar != (model.arm is not None) or (
        planar and model.arm.params != scenario.model.arm_parameters()
    ):
        raise FreeswingError(
            "model must be built from the scenario's model (make_model_plant(scenario.model)): "
            f"the scenario has a {type(scenario.model).__name__}, the model is "
            + (f"the planar arm {model.arm.params}" if model.arm is not None else "a model file")
        )
    m = len(model.end_effector.axes)
    start_point = check_vector("start_point", start_point, m)
    if initial.tip_offset:
        start_point = start_point + check_vector("initial.tip_offset", initial.tip_offset, m)
    if scenario.failure is not None and not plant.HasJointActuatorNamed(scenario.failure.actuator):
        raise FreeswingError(
            f"failure.actuator {scenario.failure.actuator!r} is not an actuator of the model"
        )
    if rule == "hanging" and not planar:
        raise FreeswingError(
            "initial.rule 'hanging' applies to the planar preset only; use 'ik' or give q0"
        )
    if planar and rule in ("auto", "hanging"):
        params = model.arm.params
        if scenario.failure is not None and not params.passive:
            # A working arm that is to lose a motor starts as the failed arm would:
            # the link of the failing joint hanging.
            joint = plant.get_joint_actuator(
                plant.GetJointActuatorByName(scenario.failure.actuator).index()
            ).joint()
            number = [j.name() for j in model.arm.joints].index(joint.name()) + 1
            params = dataclasses.replace(params, passive=(number,))
        if rule == "hanging" or len(params.active) == 2:
            angle = np.radians(initial.passive_angle_deg)
            return hanging_configuration(params, start_point, passive_angle=angle), v0, "hanging"
    seed = initial.seed or None
    q0 = ik_configuration(
        plant,
        model.end_effector,
        start_point,
        seed=seed,
        passive_joints=model.passive_joints,
        rotation=start_rotation,
    )
    return q0, v0, "ik"


check_arguments(globals())
