"""The paper's quantities from the plant against hand-derived planar formulas."""

import numpy as np
import pytest
from planar_reference import (
    coriolis,
    gravity,
    mass_matrix,
    tip,
    tip_bias,
    tip_jacobian,
)
from pydrake.multibody.plant import MultibodyPlant

from freeswing.diagrams.arm import (
    CASES,
    ArmParameters,
    add_planar_arm,
    make_arm_plant,
    preset,
)
from freeswing.systems.dynamics import (
    EndEffector,
    FreeswingError,
    actuation_partition,
    calc_decoupling_terms,
    check_assumption_1,
    decoupling_matrix,
    singularity_measure,
)

TOL = 1e-9


def reference(params: ArmParameters, q, v):
    """M, F, J, Jdot v, D, b from the closed form (paper eqs. 3-11)."""
    L, m = np.array(params.lengths), np.array(params.masses)
    g_vec = params.gravity_vector[:2]
    M = mass_matrix(L, m, q)
    F = coriolis(L, m, q, v) + gravity(L, m, q, g_vec) + np.array(params.damping) * v
    J = tip_jacobian(L, q)
    Jdot_v = tip_bias(L, q, v)
    active = [j - 1 for j in params.active]
    B = np.zeros((params.n, len(active)))
    B[active, range(len(active))] = 1.0
    Minv = np.linalg.inv(M)
    return dict(
        p=tip(L, q),
        M=M,
        F=F,
        J=J,
        Jdot_v=Jdot_v,
        D=J @ Minv @ B,
        b=Jdot_v - J @ Minv @ F,
        B=B,
    )


def random_states(n, count, seed):
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-np.pi, np.pi, n), rng.uniform(-3, 3, n)) for _ in range(count)]


@pytest.mark.parametrize("table", ["I", "II", "III"])
@pytest.mark.parametrize("case", [1, 2, 3])
@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
def test_terms_match_closed_form(table, case, plane):
    params = preset(table, passive=CASES[case], plane=plane)
    plant, arm = make_arm_plant(params)
    context = plant.CreateDefaultContext()
    for q, v in random_states(3, 5, seed=case):
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        terms = calc_decoupling_terms(plant, context, arm.end_effector)
        ref = reference(params, q, v)
        for name in ("p", "M", "F", "J", "Jdot_v", "D", "b"):
            np.testing.assert_allclose(
                getattr(terms, name), ref[name], rtol=0, atol=TOL, err_msg=name
            )
        np.testing.assert_allclose(terms.partition.B, ref["B"], atol=0)
        assert terms.measure == pytest.approx(
            np.linalg.det(ref["D"] @ ref["D"].T), rel=1e-9, abs=1e-12
        )


def test_gravity_is_zero_in_the_horizontal_plane():
    params = preset("I", plane="horizontal")
    plant, arm = make_arm_plant(params)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, [0.3, -1.0, 2.0])
    terms = calc_decoupling_terms(plant, context, arm.end_effector)
    np.testing.assert_allclose(terms.F, 0.0, atol=1e-14)


@pytest.mark.parametrize("case", [1, 2, 3])
def test_both_forms_of_the_decoupling_matrix_agree(case):
    """D = J M^-1 B (eq. 10, left) equals J~_a M~_aa^-1 (eqs. 8-9, right)."""
    params = preset("II", passive=CASES[case])
    plant, arm = make_arm_plant(params)
    context = plant.CreateDefaultContext()
    for q, v in random_states(3, 5, seed=10 + case):
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        terms = calc_decoupling_terms(plant, context, arm.end_effector)
        a = terms.partition.active
        B_a = terms.partition.B[a, :]
        effective_form = terms.effective_jacobian @ np.linalg.solve(terms.effective_inertia, B_a)
        np.testing.assert_allclose(terms.D, effective_form, atol=1e-12)
        # and against the closed form, partitioned by hand
        ref = reference(params, q, v)
        p = [CASES[case] - 1]
        act = [j - 1 for j in params.active]
        M = ref["M"]
        M_eff = M[np.ix_(act, act)] - M[np.ix_(act, p)] @ np.linalg.solve(
            M[np.ix_(p, p)], M[np.ix_(p, act)]
        )
        J_eff = ref["J"][:, act] - ref["J"][:, p] @ np.linalg.solve(
            M[np.ix_(p, p)], M[np.ix_(p, act)]
        )
        np.testing.assert_allclose(terms.effective_inertia, M_eff, atol=TOL)
        np.testing.assert_allclose(terms.effective_jacobian, J_eff, atol=TOL)


def test_joint_damping_enters_F():
    params = preset("I", plane="vertical", damping=0.7)
    plant, arm = make_arm_plant(params)
    context = plant.CreateDefaultContext()
    q, v = np.array([0.4, 1.1, -0.6]), np.array([1.0, -2.0, 0.5])
    plant.SetPositions(context, q)
    plant.SetVelocities(context, v)
    terms = calc_decoupling_terms(plant, context, arm.end_effector)
    np.testing.assert_allclose(terms.F, reference(params, q, v)["F"], atol=TOL)


def test_batched_measure_matches_single_evaluations():
    params = preset("I")
    plant, arm = make_arm_plant(params)
    context = plant.CreateDefaultContext()
    Ms, Js, measures = [], [], []
    for q, _ in random_states(3, 4, seed=3):
        plant.SetPositions(context, q)
        terms = calc_decoupling_terms(plant, context, arm.end_effector)
        Ms.append(terms.M)
        Js.append(terms.J)
        measures.append(terms.measure)
    D = decoupling_matrix(np.array(Ms), np.array(Js), terms.partition.B)
    np.testing.assert_allclose(singularity_measure(D), measures, rtol=1e-12)


def test_passive_joints_are_read_from_the_plant():
    plant, _ = make_arm_plant(preset("I", passive=2))
    partition = actuation_partition(plant)
    assert partition.active.tolist() == [0, 2]
    assert partition.passive.tolist() == [1]
    assert partition.r == 2 and partition.n == 3


def test_more_links_and_passive_joints():
    """Nothing assumes three links: 4 links, two passive, m = 2."""
    params = ArmParameters(
        lengths=(0.8, 0.6, 0.5, 0.4),
        masses=(2, 1.5, 1, 0.5),
        passive=(2, 4),
        plane="vertical",
    )
    plant, arm = make_arm_plant(params)
    context = plant.CreateDefaultContext()
    for q, v in random_states(4, 3, seed=4):
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        terms = calc_decoupling_terms(plant, context, arm.end_effector)
        ref = reference(params, q, v)
        np.testing.assert_allclose(terms.D, ref["D"], atol=TOL)
        np.testing.assert_allclose(terms.b, ref["b"], atol=TOL)


def test_unfinalized_plant_is_refused():
    plant = MultibodyPlant(0.0)
    add_planar_arm(plant, preset("I"))
    with pytest.raises(FreeswingError, match="finalized"):
        actuation_partition(plant)


def test_assumption_1_is_checked():
    plant, arm = make_arm_plant(ArmParameters(lengths=(1, 1), masses=(1, 1), passive=(2,)))
    with pytest.raises(FreeswingError, match=r"r = 1 .* r >= m"):
        check_assumption_1(actuation_partition(plant), arm.end_effector)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (
            dict(lengths=(1, -1, 1), masses=(1, 1, 1)),
            "length of link 2 must be positive",
        ),
        (dict(lengths=(1, 1, 1), masses=(1, 0, 1)), "mass of link 2 must be positive"),
        (dict(lengths=(1, 1, 1), masses=(1, 1)), "3 link lengths but 2 masses"),
        (
            dict(lengths=(1, 1, 1), masses=(1, 1, 1), passive=(4,)),
            "unknown passive joint 4",
        ),
        (
            dict(lengths=(1, 1, 1), masses=(1, 1, 1), passive=("elbow",)),
            "unknown passive joint 'elbow'",
        ),
        (dict(lengths=(1, 1, 1), masses=(1, 1, 1), plane="sideways"), "unknown plane"),
    ],
)
def test_bad_arm_parameters(kwargs, message):
    with pytest.raises(FreeswingError, match=message):
        ArmParameters(**kwargs)


def test_joint_names_are_accepted():
    assert ArmParameters(lengths=(1, 1, 1), masses=(1, 1, 1), passive=("joint2",)).passive == (2,)


def test_end_effector_validation():
    plant, arm = make_arm_plant(preset("I"))
    with pytest.raises(FreeswingError, match="axes"):
        EndEffector(arm.end_effector.frame, [1, 0, 0], axes=(0, 3))
    with pytest.raises(FreeswingError, match="3 finite numbers"):
        EndEffector(arm.end_effector.frame, [1, 0], axes=(0, 1))


def test_actuators_declared_out_of_joint_order():
    """D's columns follow the actuation port: D = J~_a M~_aa^-1 B_a, B_a a permutation."""
    from pydrake.math import RigidTransform
    from pydrake.multibody.tree import FixedOffsetFrame, RevoluteJoint, SpatialInertia

    params = preset("II", passive=2)
    plant = MultibodyPlant(0.0)
    parent, offset, joints = plant.world_frame(), RigidTransform(), []
    for i, (L, mass) in enumerate(zip(params.lengths, params.masses), start=1):
        body = plant.AddRigidBody(
            f"link{i}", SpatialInertia.ThinRodWithMassAboutEnd(mass, L, [1, 0, 0])
        )
        frame = plant.AddFrame(FixedOffsetFrame(f"f{i}", parent, offset))
        joints.append(
            plant.AddJoint(RevoluteJoint(f"joint{i}", frame, body.body_frame(), [0, 0, 1]))
        )
        parent, offset = body.body_frame(), RigidTransform([L, 0, 0])
    plant.AddJointActuator("motor3", joints[2])  # declared first
    plant.AddJointActuator("motor1", joints[0])
    plant.Finalize()
    ee = EndEffector(parent, [params.lengths[-1], 0, 0])
    context = plant.CreateDefaultContext()
    q, v = np.array([0.3, 1.2, -0.7]), np.array([0.5, -1.0, 2.0])
    plant.SetPositions(context, q)
    plant.SetVelocities(context, v)
    terms = calc_decoupling_terms(plant, context, ee)
    ref = reference(params, q, v)
    assert terms.partition.active.tolist() == [0, 2]
    B_a = terms.partition.B[terms.partition.active, :]
    np.testing.assert_array_equal(B_a, [[0, 1], [1, 0]])
    D_effective = terms.effective_jacobian @ np.linalg.inv(terms.effective_inertia)
    np.testing.assert_allclose(terms.D, D_effective @ B_a, atol=1e-12)
    np.testing.assert_allclose(terms.D, ref["D"][:, ::-1], atol=TOL)  # motor3 first


def test_joints_treated_as_passive_zero_their_columns_of_B():
    """A failed motor: the actuator stays in the plant, its column of B is zero."""
    full = ArmParameters(lengths=(1, 1, 1), masses=(1, 1, 1), passive=(), plane="vertical")
    plant, arm = make_arm_plant(full)
    partition = actuation_partition(plant, passive_joints=["joint2"])
    assert partition.nu == 3 and partition.r == 2
    assert partition.active.tolist() == [0, 2] and partition.passive.tolist() == [1]
    assert partition.live.tolist() == [0, 2]
    np.testing.assert_array_equal(partition.B[:, 1], 0.0)
    np.testing.assert_array_equal(partition.B_live, [[1, 0], [0, 0], [0, 1]])
    # D gets a zero column there; its live columns are those of the arm
    # built with joint 2 passive.
    built = preset("I", passive=2, plane="vertical")
    context = plant.CreateDefaultContext()
    for q, v in random_states(3, 3, seed=21):
        plant.SetPositionsAndVelocities(context, np.concatenate([q, v]))
        terms = calc_decoupling_terms(plant, context, arm.end_effector, partition)
        ref = reference(built, q, v)
        assert terms.D.shape == (2, 3)
        np.testing.assert_array_equal(terms.D[:, 1], 0.0)
        np.testing.assert_allclose(terms.D[:, [0, 2]], ref["D"], atol=TOL)
        np.testing.assert_allclose(terms.b, ref["b"], atol=TOL)
        assert terms.measure == pytest.approx(np.linalg.det(ref["D"] @ ref["D"].T), rel=1e-9)
    with pytest.raises(FreeswingError, match=r"unknown joint 'joint4': .*joint1, joint2, joint3"):
        actuation_partition(plant, passive_joints=["joint4"])
    # Without the argument nothing changes.
    assert actuation_partition(plant).r == 3


def test_single_state_math_matches_the_batched_form():
    """The one-state path (pydrake's inverse, minors) agrees with the batched numpy path."""
    from freeswing.systems.dynamics import (
        decoupling_matrix_and_drift,
        determinant,
        pseudoinverse_factors,
        pseudoinverse_solve,
    )

    rng = np.random.default_rng(5)
    for n, m, r in [(3, 2, 2), (4, 2, 3), (5, 3, 3), (6, 4, 5)]:
        A = rng.normal(size=(n, n))
        M = A @ A.T + n * np.eye(n)
        J, B = rng.normal(size=(m, n)), rng.normal(size=(n, r))
        F, Jdot_v = rng.normal(size=n), rng.normal(size=m)
        D, b = decoupling_matrix_and_drift(M, J, B, F, Jdot_v)
        D_batch, b_batch = decoupling_matrix_and_drift(M[None], J[None], B, F[None], Jdot_v[None])
        np.testing.assert_allclose(D, D_batch[0], rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(b, b_batch[0], rtol=1e-12, atol=1e-14)
        assert determinant(M) == pytest.approx(np.linalg.det(M), rel=1e-12)
        measure, _ = pseudoinverse_factors(D)
        assert measure == pytest.approx(singularity_measure(D[None])[0], rel=1e-10)
        rhs = rng.normal(size=m)
        np.testing.assert_allclose(
            pseudoinverse_solve(D, rhs), np.linalg.pinv(D) @ rhs, rtol=1e-10, atol=1e-12
        )
        damped = pseudoinverse_solve(D, rhs, 0.3)
        expected = D.T @ np.linalg.solve(D @ D.T + 0.09 * np.eye(m), rhs)
        np.testing.assert_allclose(damped, expected, rtol=1e-10, atol=1e-12)


def test_damping_schedule_skips_the_svd_only_where_it_may():
    from freeswing.systems.dynamics import damping_schedule

    rng = np.random.default_rng(6)
    for scale in [1.0, 0.3, 0.1, 0.03, 0.01]:
        for _ in range(20):
            D = rng.normal(size=(2, 3)) * [[1.0], [scale]]
            measure = float(np.linalg.det(D @ D.T))
            assert damping_schedule(D, 0.1, measure) == damping_schedule(D, 0.1)
