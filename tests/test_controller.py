"""The controller in isolation: FixValue on its inputs, evaluate its outputs."""

import numpy as np
import pytest
from planar_reference import mass_matrix, tip_bias, tip_jacobian
from test_dynamics import reference

from freeswing.diagrams.arm import CASES, ArmParameters, make_arm_plant, preset
from freeswing.systems.controller import (
    DEFAULT_KD,
    DEFAULT_KP,
    CartesianUnderactuatedController,
    ControllerConfig,
)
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


# ---------------------------------------------------------------------------
# ControllerConfig, the call forms, and joints treated as passive.
# ---------------------------------------------------------------------------


def test_config_defaults_are_the_papers():
    config = ControllerConfig()
    assert config.kp == [1000.0] and config.kd == [pytest.approx(2 * np.sqrt(1000.0))]
    assert config.singularity_threshold == 1e-7
    assert config.damping == 0.0 and config.torque_limits == []
    kp, kd = config.gains(3)
    np.testing.assert_array_equal(kp, [1000.0] * 3)
    assert kd.shape == (3,)
    assert ControllerConfig(kp=[1.0, 2.0]).gains(2)[0].tolist() == [1.0, 2.0]
    assert ControllerConfig(torque_limits=[5.0]).torque_limit_vector(3).tolist() == [5.0] * 3
    assert ControllerConfig().torque_limit_vector(3) is None


def test_config_is_plain_data_for_yaml():
    from pydrake.common.yaml import yaml_dump_typed, yaml_load_data

    config = ControllerConfig(kp=np.array([900.0, 400.0]), damping=0.05, torque_limits=(50, 60))
    assert type(config.kp) is list and all(type(x) is float for x in config.kp)
    text = yaml_dump_typed(config)
    assert "torque_limits: [50.0, 60.0]" in text
    # yaml_load_typed assigns fields one by one, which a frozen dataclass
    # refuses; construct from the loaded mapping instead.
    assert ControllerConfig(**yaml_load_data(text)) == config


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(kp=[]), r"kp needs at least one value, got \[\]"),
        (dict(kp=[1000.0, -1.0]), r"kp must be positive and finite, got \[1000.0, -1.0\]"),
        (dict(kd=[float("nan")]), "kd must be positive and finite"),
        (dict(kd="fast"), "kd must be numbers, got 'fast'"),
        (dict(singularity_threshold=-1e-3), "singularity_threshold must be a finite number > 0"),
        (dict(singularity_threshold=float("inf")), "singularity_threshold must be a finite"),
        (dict(damping=-0.1), r"damping must be a finite number >= 0, got -0.1"),
        (dict(damping=1e200), "damping must be small enough that damping\\*\\*2 is finite"),
        (dict(torque_limits=[10.0, 0.0]), r"torque_limits must be positive and finite"),
    ],
)
def test_config_refuses_bad_values(kwargs, message):
    with pytest.raises(FreeswingError, match=message):
        ControllerConfig(**kwargs)


def test_config_gains_and_limits_are_checked_against_the_plant():
    with pytest.raises(FreeswingError, match=r"kp must be a scalar or 2 values"):
        ControllerConfig(kp=[1.0, 2.0, 3.0]).gains(2)
    plant, arm = make_arm_plant(preset("I"))
    with pytest.raises(FreeswingError, match=r"torque_limits must be one value or 2"):
        CartesianUnderactuatedController(
            plant, arm.end_effector, ControllerConfig(torque_limits=[1.0, 2.0, 3.0])
        )


def test_call_forms_agree():
    """EndEffector + config, Frame + point/axes, the older positional form, overrides."""
    plant, arm = make_arm_plant(preset("I", plane="vertical"))
    ee = arm.end_effector
    config = ControllerConfig(kp=[900.0, 500.0], kd=[60.0, 45.0])
    controllers = [
        CartesianUnderactuatedController(plant, ee, config),
        CartesianUnderactuatedController(plant, ee.frame, config, ee.p_FE, (0, 1)),
        CartesianUnderactuatedController(
            plant, ee.frame, ee.p_FE, (0, 1), kp=[900, 500], kd=[60, 45]
        ),
        CartesianUnderactuatedController(
            plant, ee.frame, ee.p_FE, axes=(0, 1), kp=[900, 500], kd=[60, 45]
        ),
        CartesianUnderactuatedController(plant, ee, kp=[900.0, 500.0], kd=[60.0, 45.0]),
    ]
    x = np.array([0.3, 1.1, -0.4, 0.5, -1.0, 2.0])
    results = []
    for controller in controllers:
        assert controller.config.kp == [900.0, 500.0]
        assert controller.end_effector.axes == (0, 1)
        context = controller.CreateDefaultContext()
        fix_inputs(controller, context, x, [0.1, 0.2, 0.0, 0.1], [0.3, -0.2])
        results.append(controller.GetOutputPort("actuation").Eval(context).copy())
    for tau in results[1:]:
        np.testing.assert_array_equal(tau, results[0])
    # A Frame alone means the frame's origin, world x and y.
    default = CartesianUnderactuatedController(plant, ee.frame)
    np.testing.assert_array_equal(default.end_effector.p_FE, [0.0, 0.0, 0.0])
    assert default.end_effector.axes == (0, 1)
    # Keyword settings override the config's, and are checked the same way.
    damped = CartesianUnderactuatedController(plant, ee, config, damping=0.1)
    assert damped.config.damping == 0.1 and damped.config.kp == [900.0, 500.0]
    with pytest.raises(FreeswingError, match="damping must be a finite number >= 0"):
        CartesianUnderactuatedController(plant, ee, config, damping=-1.0)
    with pytest.raises(FreeswingError, match="point and axes come with the EndEffector"):
        CartesianUnderactuatedController(plant, ee, None, ee.p_FE)


def passive_test_states(params, count, seed):
    rng = np.random.default_rng(seed)
    states = []
    while len(states) < count:
        q, v = rng.uniform(-np.pi, np.pi, 3), rng.uniform(-2, 2, 3)
        ref = reference(params, q, v)
        if np.linalg.det(ref["D"] @ ref["D"].T) > 1e-3:
            states.append(np.concatenate([q, v]))
    return states


@pytest.mark.parametrize("joint", [3, 2, 1])
@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
def test_a_failed_motor_is_a_passive_joint(joint, plane):
    """passive_joints on a fully actuated arm = the arm built with that joint passive."""
    full = ArmParameters(lengths=(1, 1, 1), masses=(1, 1, 1), passive=(), plane=plane)
    assert full.active == (1, 2, 3)
    plant, arm = make_arm_plant(full)
    assert plant.num_actuators() == 3
    ee = arm.end_effector
    failed = CartesianUnderactuatedController(plant, ee, passive_joints=[f"joint{joint}"])
    assert failed.partition.r == 2 and failed.partition.passive.tolist() == [joint - 1]
    assert failed.GetOutputPort("actuation").size() == 3
    built = preset("I", passive=joint, plane=plane)
    _, _, reference_controller = make(built)
    live = [j - 1 for j in built.active]  # motor i drives joint i
    c_failed = failed.CreateDefaultContext()
    c_built = reference_controller.CreateDefaultContext()
    plant_context = plant.CreateDefaultContext()
    rng = np.random.default_rng(joint)
    L = np.array(full.lengths)
    for x in passive_test_states(built, 4, seed=joint):
        desired, pddot_d = rng.uniform(-1, 1, 4), rng.uniform(-1, 1, 2)
        fix_inputs(failed, c_failed, x, desired, pddot_d)
        fix_inputs(reference_controller, c_built, x, desired, pddot_d)
        tau = failed.GetOutputPort("actuation").Eval(c_failed)
        tau_built = reference_controller.GetOutputPort("actuation").Eval(c_built)
        np.testing.assert_array_equal(tau[live], tau_built)
        assert tau[joint - 1] == 0.0
        np.testing.assert_array_equal(
            failed.GetOutputPort("singularity_measure").Eval(c_failed),
            reference_controller.GetOutputPort("singularity_measure").Eval(c_built),
        )
        # Applied to the fully actuated plant, the tip follows v (eq. 13).
        q, v = x[:3], x[3:]
        plant.SetPositionsAndVelocities(plant_context, x)
        plant.get_actuation_input_port().FixValue(plant_context, tau)
        vdot = plant.EvalTimeDerivatives(plant_context).CopyToVector()[3:]
        p_ddot = tip_jacobian(L, q) @ vdot + tip_bias(L, q, v)
        ref = reference(built, q, v)
        e = ref["p"] - desired[:2]
        e_dot = tip_jacobian(L, q) @ v - desired[2:]
        v_cmd = pddot_d - DEFAULT_KD * e_dot - DEFAULT_KP * e
        np.testing.assert_allclose(p_ddot, v_cmd, atol=1e-8)


def test_passive_joints_accept_joint_objects_and_name_the_valid_ones():
    plant, arm = make_arm_plant(ArmParameters(lengths=(1, 1, 1), masses=(1, 1, 1), passive=()))
    ee = arm.end_effector
    by_object = CartesianUnderactuatedController(plant, ee, passive_joints=[arm.joints[1]])
    assert by_object.partition.passive.tolist() == [1]
    assert by_object.partition.live.tolist() == [0, 2]
    with pytest.raises(FreeswingError, match=r"unknown joint 'elbow': .* joint1, joint2, joint3"):
        CartesianUnderactuatedController(plant, ee, passive_joints=["elbow"])
    with pytest.raises(FreeswingError, match="Assumption 1"):
        CartesianUnderactuatedController(plant, ee, passive_joints=["joint1", "joint2"])
    _, other_arm = make_arm_plant(ArmParameters(lengths=(1, 1, 1), masses=(1, 1, 1), passive=()))
    with pytest.raises(FreeswingError, match="joint 'joint2' belongs to another plant"):
        CartesianUnderactuatedController(plant, ee, passive_joints=[other_arm.joints[1]])
    # A joint that already has no actuator is simply passive.
    plant3, arm3 = make_arm_plant(preset("I", passive=3))
    same = CartesianUnderactuatedController(plant3, arm3.end_effector, passive_joints=["joint3"])
    assert same.partition.r == 2 and same.partition.live.tolist() == [0, 1]


@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
def test_null_space_damping_leaves_the_task_exact_and_damps_the_self_motion(plane):
    """r = 3 > m = 2: (I - D# D) tau_0 changes no tip acceleration and takes power out."""
    from freeswing.systems.controller import ControllerConfig

    full = ArmParameters(lengths=(1, 1, 1), masses=(1, 1, 1), passive=(), plane=plane)
    plant, arm = make_arm_plant(full)
    ee = arm.end_effector
    plain = CartesianUnderactuatedController(plant, ee, ControllerConfig())
    damped = CartesianUnderactuatedController(plant, ee, ControllerConfig(null_space_damping=5.0))
    plant_context = plant.CreateDefaultContext()
    rng = np.random.default_rng(7)
    L = np.array(full.lengths)
    for _ in range(5):
        x = np.concatenate([rng.uniform(-np.pi, np.pi, 3), rng.uniform(-2, 2, 3)])
        q, v = x[:3], x[3:]
        desired, pddot_d = rng.uniform(-1, 1, 4), rng.uniform(-1, 1, 2)
        taus = []
        for controller in (plain, damped):
            context = controller.CreateDefaultContext()
            fix_inputs(controller, context, x, desired, pddot_d)
            taus.append(controller.GetOutputPort("actuation").Eval(context).copy())
            plant.SetPositionsAndVelocities(plant_context, x)
            plant.get_actuation_input_port().FixValue(plant_context, taus[-1])
            vdot = plant.EvalTimeDerivatives(plant_context).CopyToVector()[3:]
            p_ddot = tip_jacobian(L, q) @ vdot + tip_bias(L, q, v)
            e = forward_tip(L, q) - desired[:2]
            e_dot = tip_jacobian(L, q) @ v - desired[2:]
            np.testing.assert_allclose(
                p_ddot, pddot_d - DEFAULT_KD * e_dot - DEFAULT_KP * e, atol=1e-8
            )
        extra = taus[1] - taus[0]
        assert np.linalg.norm(extra) > 1e-6  # it does something
        assert extra @ v <= 1e-12  # and that something takes power out: -K v^T P v <= 0


def forward_tip(L, q):
    phi = np.cumsum(q)
    return np.array([np.sum(L * np.cos(phi)), np.sum(L * np.sin(phi))])
