"""The controller in isolation: FixValue on its inputs, evaluate its outputs."""

import numpy as np
import pytest
from planar_reference import mass_matrix, tip_bias, tip_jacobian
from test_dynamics import reference

from freeswing.diagrams.arm import CASES, ArmParameters, make_arm_plant, preset
from freeswing.systems.controller import CartesianUnderactuatedController
from freeswing.systems.dynamics import DynamicSingularityError, FreeswingError

KP, KD = np.array([1000.0, 400.0]), np.array([63.2, 40.0])


def make(params, **kwargs):
    plant, arm = make_arm_plant(params)
    ee = arm.end_effector
    controller = CartesianUnderactuatedController(plant, ee.frame, ee.p_FE, ee.axes, **kwargs)
    return plant, arm, controller


def fix_inputs(controller, context, x, desired, pddot_d):
    controller.GetInputPort("estimated_state").FixValue(context, x)
    controller.GetInputPort("desired_state").FixValue(context, desired)
    controller.GetInputPort("desired_acceleration").FixValue(context, pddot_d)


def test_ports_are_named_like_drake_controllers():
    plant, _, controller = make(preset("I"))
    inputs = [controller.get_input_port(i).get_name() for i in range(controller.num_input_ports())]
    outputs = [
        controller.get_output_port(i).get_name() for i in range(controller.num_output_ports())
    ]
    assert inputs == ["estimated_state", "desired_state", "desired_acceleration"]
    assert outputs == ["actuation", "singularity_measure"]
    assert controller.GetInputPort("estimated_state").size() == 6
    assert controller.GetInputPort("desired_state").size() == 4
    assert controller.GetOutputPort("actuation").size() == plant.num_actuators() == 2


@pytest.mark.parametrize("case", [1, 2, 3])
@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
def test_applied_torque_linearizes_the_end_effector(case, plane):
    """Applying the actuation to the plant gives p_ddot = v (eq. 13)."""
    params = preset("I", passive=CASES[case], plane=plane)
    plant, arm, controller = make(params, kp=KP, kd=KD)
    context = controller.CreateDefaultContext()
    plant_context = plant.CreateDefaultContext()
    rng = np.random.default_rng(case)
    L = np.array(params.lengths)
    checked = 0
    while checked < 5:
        q, v = rng.uniform(-np.pi, np.pi, 3), rng.uniform(-2, 2, 3)
        ref = reference(params, q, v)
        if np.linalg.det(ref["D"] @ ref["D"].T) < 1e-3:
            continue  # keep well away from dynamic singularities
        desired = rng.uniform(-1, 1, 4)
        pddot_d = rng.uniform(-1, 1, 2)
        fix_inputs(controller, context, np.concatenate([q, v]), desired, pddot_d)
        tau = controller.GetOutputPort("actuation").Eval(context)
        # The outer loop (eq. 16) from the closed-form tip kinematics.
        e = ref["p"] - desired[:2]
        e_dot = tip_jacobian(L, q) @ v - desired[2:]
        v_cmd = pddot_d - KD * e_dot - KP * e
        # Apply tau to the plant; p_ddot = J vdot + Jdot v (eq. 6).
        plant.SetPositions(plant_context, q)
        plant.SetVelocities(plant_context, v)
        plant.get_actuation_input_port().FixValue(plant_context, tau)
        vdot = plant.EvalTimeDerivatives(plant_context).CopyToVector()[3:]
        p_ddot = tip_jacobian(L, q) @ vdot + tip_bias(L, q, v)
        np.testing.assert_allclose(p_ddot, v_cmd, atol=1e-8)
        # The measure output is det(D D^T) of the closed form.
        measure = controller.GetOutputPort("singularity_measure").Eval(context)[0]
        assert measure == pytest.approx(np.linalg.det(ref["D"] @ ref["D"].T), rel=1e-9)
        # The passive joint gets no torque: M vdot + F = B tau exactly.
        M = mass_matrix(L, np.array(params.masses), q)
        np.testing.assert_allclose(M @ vdot + ref["F"], ref["B"] @ tau, atol=1e-8)
        checked += 1


def test_contexts_are_independent():
    """No state on the Python object: two contexts evaluate independently."""
    plant, _, controller = make(preset("I", plane="vertical"))
    c1, c2 = controller.CreateDefaultContext(), controller.CreateDefaultContext()
    fix_inputs(controller, c1, [0.1, 1.0, -0.5, 0, 0, 0], np.zeros(4), np.zeros(2))
    fix_inputs(controller, c2, [2.0, -1.0, 0.5, 1, 1, 1], np.zeros(4), np.zeros(2))
    port = controller.GetOutputPort("actuation")
    tau1 = port.Eval(c1).copy()
    tau2 = port.Eval(c2).copy()
    assert not np.allclose(tau1, tau2)
    np.testing.assert_array_equal(port.Eval(c1), tau1)
    clone = c1.Clone()
    np.testing.assert_array_equal(port.Eval(clone), tau1)


def singular_configuration(params):
    """A configuration where det D changes sign: bisection in q2 on the closed form.

    (For Case 1 of Table I this lands on q2 = 0, links 1 and 2 aligned.)
    """
    L, m = np.array(params.lengths), np.array(params.masses)
    act = [j - 1 for j in params.active]

    def det_d(q2):
        q = np.array([0.0, q2, 1.0])
        M = mass_matrix(L, m, q)
        return np.linalg.det((tip_jacobian(L, q) @ np.linalg.inv(M))[:, act])

    grid = np.linspace(-np.pi + 0.3, np.pi - 0.3, 721)
    values = [det_d(x) for x in grid]
    k = next(i for i in range(720) if values[i] * values[i + 1] < 0)
    lo, hi = grid[k], grid[k + 1]
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if det_d(lo) * det_d(mid) <= 0:
            hi = mid
        else:
            lo = mid
    return np.array([0.0, 0.5 * (lo + hi), 1.0])


def test_a_singularity_is_never_silent():
    params = preset("I", passive=3)
    q = singular_configuration(params)
    plant, _, controller = make(params)
    context = controller.CreateDefaultContext()
    fix_inputs(controller, context, np.concatenate([q, np.zeros(3)]), np.zeros(4), np.zeros(2))
    assert controller.GetOutputPort("singularity_measure").Eval(context)[0] < 1e-20
    with pytest.raises(DynamicSingularityError, match=r"det\(D D\^T\) = .* at q = "):
        controller.GetOutputPort("actuation").Eval(context)


def test_damped_pseudoinverse_stays_bounded_at_a_singularity():
    params = preset("I", passive=3)
    q = singular_configuration(params)
    plant, _, controller = make(params, damping=0.05)
    context = controller.CreateDefaultContext()
    fix_inputs(controller, context, np.concatenate([q, np.zeros(3)]), [1, 0, 0, 0], np.zeros(2))
    tau = controller.GetOutputPort("actuation").Eval(context)
    assert np.all(np.isfinite(tau)) and np.abs(tau).max() < 1e6


def test_construction_errors():
    plant, arm = make_arm_plant(ArmParameters(lengths=(1, 1), masses=(1, 1), passive=(2,)))
    ee = arm.end_effector
    with pytest.raises(FreeswingError, match="Assumption 1"):
        CartesianUnderactuatedController(plant, ee.frame, ee.p_FE, (0, 1))
    # r = m = 1 works
    CartesianUnderactuatedController(plant, ee.frame, ee.p_FE, (0,))
    plant, arm = make_arm_plant(preset("I"))
    ee = arm.end_effector
    with pytest.raises(FreeswingError, match="kp must be a scalar or 2 values"):
        CartesianUnderactuatedController(plant, ee.frame, ee.p_FE, kp=[1, 2, 3])
    with pytest.raises(FreeswingError, match="kd must be positive"):
        CartesianUnderactuatedController(plant, ee.frame, ee.p_FE, kd=-1.0)


def spatial_arm():
    """A 4-joint spatial arm (axes z, y, y, x), joint 3 passive, tip point of link 4."""
    from pydrake.math import RigidTransform
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import FixedOffsetFrame, RevoluteJoint, SpatialInertia

    plant = MultibodyPlant(0.0)
    parent = plant.world_frame()
    axes = ([0, 0, 1], [0, 1, 0], [0, 1, 0], [1, 0, 0])
    offsets = ([0, 0, 0.3], [0.5, 0, 0], [0.4, 0, 0], [0.3, 0, 0])
    for i, (axis, offset) in enumerate(zip(axes, offsets), start=1):
        body = plant.AddRigidBody(
            f"body{i}", SpatialInertia.SolidBoxWithMass(1.0 + 0.2 * i, 0.4, 0.1, 0.08)
        )
        frame = plant.AddFrame(FixedOffsetFrame(f"mount{i}", parent, RigidTransform(offset)))
        joint = plant.AddJoint(RevoluteJoint(f"joint{i}", frame, body.body_frame(), axis))
        if i != 3:
            plant.AddJointActuator(f"motor{i}", joint)
        parent = body.body_frame()
    plant.mutable_gravity_field().set_gravity_vector([0, 0, -9.81])
    plant.Finalize()
    return plant, parent


@pytest.mark.parametrize(
    "kind",
    ["spatial, r = m = 3", "planar 4 links, r = 3 > m = 2 (pseudoinverse)"],
)
def test_other_plants_are_linearized(kind):
    """Not only the paper's arm: p_ddot = v with Drake's forward dynamics (ABA)."""
    from pydrake.multibody.tree import JacobianWrtVariable

    if kind.startswith("spatial"):
        plant, frame = spatial_arm()
        point, axes = np.array([0.25, 0.0, 0.05]), (0, 1, 2)
    else:
        params = ArmParameters(lengths=(0.7, 0.6, 0.5, 0.4), masses=(2, 1.5, 1, 0.5), passive=(3,))
        plant, arm = make_arm_plant(params)
        frame, point, axes = arm.end_effector.frame, arm.end_effector.p_FE, (0, 1)
    m = len(axes)
    kp, kd = np.linspace(300, 900, m), np.linspace(30, 60, m)
    controller = CartesianUnderactuatedController(plant, frame, point, axes, kp=kp, kd=kd)
    context = controller.CreateDefaultContext()
    plant_context = plant.CreateDefaultContext()
    world = plant.world_frame()
    rng = np.random.default_rng(7)
    for _ in range(5):
        q, v = rng.uniform(-1.5, 1.5, plant.num_positions()), rng.uniform(-1, 1, 4)
        desired, pddot_d = rng.uniform(-1, 1, 2 * m), rng.uniform(-1, 1, m)
        fix_inputs(controller, context, np.concatenate([q, v]), desired, pddot_d)
        tau = controller.GetOutputPort("actuation").Eval(context)
        plant.SetPositions(plant_context, q)
        plant.SetVelocities(plant_context, v)
        plant.get_actuation_input_port().FixValue(plant_context, tau)
        vdot = plant.EvalTimeDerivatives(plant_context).CopyToVector()[4:]
        Jv = plant.CalcJacobianTranslationalVelocity(
            plant_context, JacobianWrtVariable.kV, frame, point, world, world
        )[list(axes)]
        bias = plant.CalcBiasTranslationalAcceleration(
            plant_context, JacobianWrtVariable.kV, frame, point, world, world
        )[list(axes), 0]
        p = plant.CalcPointsPositions(plant_context, frame, point, world)[list(axes), 0]
        v_cmd = pddot_d - kd * (Jv @ v - desired[m:]) - kp * (p - desired[:m])
        np.testing.assert_allclose(Jv @ vdot + bias, v_cmd, atol=1e-8)
