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

import numpy as np
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.solvers import Solve

from freeswing.diagrams.arm import hanging_configuration
from freeswing.diagrams.scenario import PlanarArmModel, Scenario
from freeswing.systems.dynamics import EndEffector, FreeswingError, calc_task_position

# How close (m) the solved tip must be to the target.
IK_TOLERANCE = 1e-6


def _miss(plant, end_effector: EndEffector, q, target) -> float:
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    return float(np.linalg.norm(calc_task_position(plant, context, end_effector) - target))


def ik_configuration(
    plant,
    end_effector: EndEffector,
    target,
    *,
    seed=None,
    passive_joints=(),
    equilibrium: bool = True,
    restarts: int | None = None,
) -> np.ndarray:
    """A configuration whose controlled coordinates equal ``target``.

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
    nq = plant.num_positions()
    seed = np.zeros(nq) if seed is None or len(seed) == 0 else np.asarray(seed, dtype=float)
    if seed.shape != (nq,):
        raise FreeswingError(f"initial.seed needs {nq} joint positions, got {seed.size}")
    lower = np.full(3, -np.inf)
    upper = np.full(3, np.inf)
    for k, axis in enumerate(end_effector.axes):
        lower[axis] = upper[axis] = target[k]
    passive_v = _passive_velocity_indices(plant, passive_joints)
    attempts = [True, False] if equilibrium and passive_v and _has_gravity(plant) else [False]
    best_miss = np.inf
    # The seed first; then, deterministically, other starting guesses (the seed of a
    # planar arm, q = 0, is its straight and singular pose, where a local solver stalls).
    restarts = IK_RESTARTS if restarts is None else int(restarts)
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
        prog = ik.get_mutable_prog()
        q = ik.q()
        prog.AddQuadraticErrorCost(np.eye(nq), seed, q)
        if with_equilibrium:
            _add_equilibrium_constraint(prog, plant, q, passive_v)
        result = Solve(prog, guess)
        q_sol = result.GetSolution(q)
        miss = _miss(plant, end_effector, q_sol, target)
        if result.is_success() and miss <= IK_TOLERANCE:
            return q_sol
        if miss < best_miss:
            best_miss = miss
    coordinates = ", ".join(f"{x:g}" for x in target)
    raise FreeswingError(
        f"the path's start point ({coordinates}) is out of reach: the closest configuration "
        f"inverse kinematics found (from {len(guesses)} starting guesses) misses it by "
        f"{best_miss:.3g} m"
    )


# Starting guesses inverse kinematics tries after the seed.
IK_RESTARTS = 8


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


def initial_state(scenario: Scenario, model, start_point) -> tuple[np.ndarray, np.ndarray, str]:
    """(q0, v0, rule used) for a scenario built into ``model`` (ModelHandles)."""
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
    start_point = np.asarray(start_point, dtype=float)
    if initial.tip_offset:
        start_point = start_point + np.asarray(initial.tip_offset, dtype=float)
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
        plant, model.end_effector, start_point, seed=seed, passive_joints=model.passive_joints
    )
    return q0, v0, "ik"
