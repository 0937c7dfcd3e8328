"""Joint-space singularity maps against closed forms and the plain plant loop."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    PrismaticJoint,
    RevoluteJoint,
    SpatialInertia,
)

from freeswing.analysis import singularity
from freeswing.analysis.singularity import singularity_map
from freeswing.diagrams.arm import ArmParameters, make_arm_plant, preset
from freeswing.systems.dynamics import EndEffector, FreeswingError


def two_link_x_only():
    """2 unit thin rods of 1 kg, joint 1 active, joint 2 passive, x controlled."""
    plant, arm = make_arm_plant(ArmParameters(lengths=(1, 1), masses=(1, 1), passive=(2,)))
    ee = EndEffector(frame=arm.end_effector.frame, p_FE=arm.end_effector.p_FE, axes=(0,))
    return plant, ee


def closed_form_D(q1, q2):
    """D = J~_a / M~_aa of the 2-link x-only arm, derived by hand.

    M11 = 5/3 + c2, M12 = 1/3 + c2/2, M22 = 1/3, so M~_aa = 4/3 - 3/4 c2^2;
    J_x = [-s1 - s12, -s12], so J~_a = -s1 + 3/2 c2 s12.
    """
    c2 = np.cos(q2)
    return (-np.sin(q1) + 1.5 * c2 * np.sin(q1 + q2)) / (4.0 / 3.0 - 0.75 * c2**2)


def closed_form_roots(q2):
    """The two singular q1 (mod 2 pi) for each q2."""
    c2, s2 = np.cos(q2), np.sin(q2)
    base = np.arctan2(-1.5 * c2 * s2, 1.5 * c2**2 - 1.0)
    return np.mod(base, np.pi), np.mod(base, np.pi) + np.pi


def cell_of(values, step, angle):
    """Index of the periodic cell [values[i], values[i] + step) holding angle."""
    return int(np.floor(np.mod(angle - values[0], 2 * np.pi) / step)) % values.size


def test_two_link_measure_matches_closed_form():
    plant, ee = two_link_x_only()
    smap = singularity_map(plant, ee, resolution_deg=6.0)
    assert smap.sampled_joint_names == ("joint1", "joint2")  # x alone is not invariant.
    assert smap.invariant_joints == ()
    q1, q2 = np.meshgrid(smap.joints[0].values, smap.joints[1].values, indexing="ij")
    D = closed_form_D(q1, q2)
    np.testing.assert_allclose(smap.signed_measure, D, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(smap.measure, D**2, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("resolution_deg", [15.0, 5.0, 2.0])
def test_two_link_map_finds_every_root(resolution_deg):
    plant, ee = two_link_x_only()
    smap = singularity_map(plant, ee, resolution_deg=resolution_deg)
    q1s, q2s = smap.joints[0].values, smap.joints[1].values
    step = smap.joints[0].step
    for j, q2 in enumerate(q2s):
        for root in closed_form_roots(q2):
            i = cell_of(q1s, step, root)
            # The root's cell along q1, in one of the two cells sharing column j.
            candidates = [(i, j), (i, j - 1), ((i - 1) % q1s.size, j), ((i - 1) % q1s.size, j - 1)]
            assert any(smap.singular_cells[c] for c in candidates), (resolution_deg, q2, root)


def test_two_link_flags_only_cells_near_the_singular_set():
    plant, ee = two_link_x_only()
    smap = singularity_map(plant, ee, resolution_deg=5.0)
    q1s, q2s = smap.joints[0].values, smap.joints[1].values
    step = smap.joints[0].step
    dense = np.linspace(-0.05, 1.05, 45)
    for i, j in zip(*np.nonzero(smap.singular_cells), strict=True):
        D = closed_form_D(q1s[i] + step * dense[:, None], q2s[j] + step * dense[None, :])
        # The closed form changes sign, or meets the threshold, in the cell.
        assert D.min() <= 0.0 <= D.max() or np.abs(D).min() <= np.sqrt(smap.eps)


def test_threshold_alone_misses_the_thin_singular_set():
    plant, ee = two_link_x_only()
    smap = singularity_map(plant, ee, resolution_deg=10.0)
    q1s, q2s = smap.joints[0].values, smap.joints[1].values
    step = smap.joints[0].step
    missed_by_threshold = 0
    for j, q2 in enumerate(q2s):
        for root in closed_form_roots(q2):
            i = cell_of(q1s, step, root)
            assert smap.singular_cells[i, j]
            missed_by_threshold += not smap.threshold_cells[i, j]
    # The threshold test alone steps over most roots at 10 deg ...
    assert missed_by_threshold > 0.75 * 2 * q2s.size
    # ... and the sign-change test is what catches them.
    assert smap.singular_cells.sum() > 5 * smap.threshold_cells.sum()


def assert_same_measure(fast, loop):
    """Equal to 1e-9 relative; the absolute floor 1e-12 of the map's scale is the
    rounding noise of det() at singular samples, 1e5 times below eps."""
    scale = np.abs(loop).max()
    np.testing.assert_allclose(fast, loop, rtol=1e-9, atol=1e-12 * scale)


def test_fast_map_equals_plant_loop():
    plant, arm = make_arm_plant(preset("I", 2))
    fast = singularity_map(plant, arm.end_effector, resolution_deg=4.0, method="trig")
    loop = singularity_map(plant, arm.end_effector, resolution_deg=4.0, method="loop")
    assert (fast.method, loop.method) == ("trig", "loop")
    np.testing.assert_array_equal(fast.singular_cells, loop.singular_cells)
    np.testing.assert_array_equal(fast.below_threshold, loop.below_threshold)
    assert_same_measure(fast.measure, loop.measure)
    np.testing.assert_allclose(fast.p_WE, loop.p_WE, rtol=1e-12, atol=1e-12)


def test_fast_map_equals_plant_loop_in_three_dimensions():
    plant, arm = make_arm_plant(preset("II", 2))
    kwargs = dict(resolution_deg=15.0, sample_invariant_joints=True)
    fast = singularity_map(plant, arm.end_effector, method="trig", **kwargs)
    loop = singularity_map(plant, arm.end_effector, method="loop", **kwargs)
    assert fast.shape == (24, 24, 24) and fast.method == "trig"
    np.testing.assert_array_equal(fast.singular_cells, loop.singular_cells)
    assert_same_measure(fast.measure, loop.measure)


def test_base_joint_is_not_sampled_and_the_measure_is_invariant_to_it():
    plant, arm = make_arm_plant(preset("I", 2))
    reduced = singularity_map(plant, arm.end_effector, resolution_deg=12.0)
    full = singularity_map(
        plant, arm.end_effector, resolution_deg=12.0, sample_invariant_joints=True
    )
    assert reduced.sampled_joint_names == ("joint2", "joint3")
    assert [j.name for j in reduced.invariant_joints] == ["joint1"]
    assert full.sampled_joint_names == ("joint1", "joint2", "joint3")
    scale = np.abs(reduced.measure).max()
    for i in range(full.shape[0]):
        np.testing.assert_allclose(full.measure[i], reduced.measure, atol=1e-12 * scale)


def test_base_axis_in_the_controlled_plane_samples_every_joint():
    plant, arm = make_arm_plant(preset("I", 3))
    ee = EndEffector(frame=arm.end_effector.frame, p_FE=arm.end_effector.p_FE, axes=(0, 2))
    smap = singularity_map(plant, ee, resolution_deg=30.0)
    assert smap.sampled_joint_names == ("joint1", "joint2", "joint3")
    assert smap.invariant_joints == ()


ROD = SpatialInertia.ThinRodWithMassAboutEnd(1.0, 1.0, [1, 0, 0])


def chain_with_base_rotation(rpy):
    """A 3-link thin-rod chain whose base joint frame on the world is rotated."""
    plant = MultibodyPlant(time_step=0.0)
    parent, X = plant.world_frame(), RigidTransform(RollPitchYaw(rpy), [0.0, 0.0, 0.0])
    body = None
    for i in range(1, 4):
        body = plant.AddRigidBody(f"link{i}", ROD)
        frame = plant.AddFrame(FixedOffsetFrame(f"f{i}", parent, X))
        joint = plant.AddJoint(RevoluteJoint(f"joint{i}", frame, body.body_frame(), [0, 0, 1]))
        if i != 3:
            plant.AddJointActuator(f"motor{i}", joint)
        parent, X = body.body_frame(), RigidTransform([1.0, 0.0, 0.0])
    plant.Finalize()
    return plant, EndEffector(frame=body.body_frame(), p_FE=[1.0, 0.0, 0.0], axes=(0, 1))


def test_invariance_is_read_from_the_world_axis():
    # Flipped upside down: the base axis is -z, still normal to x-y.
    plant, ee = chain_with_base_rotation([np.pi, 0.0, 0.0])
    smap = singularity_map(plant, ee, resolution_deg=30.0)
    assert smap.sampled_joint_names == ("joint2", "joint3")
    np.testing.assert_allclose(smap.invariant_joints[0].axis_W, [0, 0, -1], atol=1e-12)
    # Tilted a quarter turn: the base axis is along -y, in the x-y plane.
    plant, ee = chain_with_base_rotation([np.pi / 2, 0.0, 0.0])
    smap = singularity_map(plant, ee, resolution_deg=30.0)
    assert smap.sampled_joint_names == ("joint1", "joint2", "joint3")


def test_prismatic_joint_falls_back_to_the_loop():
    plant = MultibodyPlant(time_step=0.0)
    link1 = plant.AddRigidBody("link1", ROD)
    link2 = plant.AddRigidBody("link2", SpatialInertia.ThinRodWithMassAboutEnd(1.0, 1.0, [1, 0, 0]))
    joint1 = plant.AddJoint(
        RevoluteJoint("joint1", plant.world_frame(), link1.body_frame(), [0, 0, 1])
    )
    plant.AddJoint(
        PrismaticJoint("slider", link1.body_frame(), link2.body_frame(), [1, 0, 0], 0.2, 1.0)
    )
    plant.AddJointActuator("motor1", joint1)
    plant.Finalize()
    ee = EndEffector(frame=link2.body_frame(), p_FE=[1.0, 0.0, 0.0], axes=(0,))
    smap = singularity_map(plant, ee, resolution_deg=10.0, prismatic_step=0.05)
    assert smap.method == "loop" and "slider" in smap.method_note
    assert smap.sampled_joint_names == ("joint1", "slider")
    assert smap.joints[1].values[0] == 0.2 and smap.joints[1].values[-1] == 1.0
    with pytest.raises(FreeswingError, match="does not apply"):
        singularity_map(plant, ee, resolution_deg=10.0, method="trig")


def test_a_wrong_trigonometric_fit_is_caught(monkeypatch):
    # A spatial arm: link 2 tilts out of the plane about x, so M has sin^2 q2
    # terms. A degree-1 fit cannot represent them; the check must catch it.
    plant = MultibodyPlant(time_step=0.0)
    link1 = plant.AddRigidBody("link1", ROD)
    link2 = plant.AddRigidBody("link2", SpatialInertia.ThinRodWithMassAboutEnd(1.0, 1.0, [0, 1, 0]))
    joint1 = plant.AddJoint(
        RevoluteJoint("joint1", plant.world_frame(), link1.body_frame(), [0, 0, 1])
    )
    tip = plant.AddFrame(FixedOffsetFrame("tip", link1.body_frame(), RigidTransform([1, 0, 0])))
    plant.AddJoint(RevoluteJoint("joint2", tip, link2.body_frame(), [1, 0, 0]))
    plant.AddJointActuator("motor1", joint1)
    plant.Finalize()
    ee = EndEffector(frame=link2.body_frame(), p_FE=[0.0, 1.0, 0.0], axes=(0,))
    good = singularity_map(plant, ee, resolution_deg=10.0)
    loop = singularity_map(plant, ee, resolution_deg=10.0, method="loop")
    assert good.method == "trig"
    np.testing.assert_allclose(good.measure, loop.measure, rtol=1e-9, atol=1e-15)
    monkeypatch.setattr(singularity, "_TRIG_DEGREE", 1)
    fallback = singularity_map(plant, ee, resolution_deg=10.0)
    assert fallback.method == "loop" and "missed the plant" in fallback.method_note
    np.testing.assert_array_equal(fallback.measure, loop.measure)


def test_map_reports_sampled_joints_and_steps():
    plant, arm = make_arm_plant(preset("I", 3))
    smap = singularity_map(plant, arm.end_effector, resolution_deg=7.0)
    # 360 / 7 is not whole: 52 samples, step 360 / 52 deg.
    assert smap.shape == (52, 52)
    assert np.degrees(smap.joints[0].step) == pytest.approx(360 / 52)
    assert smap.joints[0].periodic and smap.singular_cells.shape == (52, 52)
    assert not smap.measure.flags.writeable


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf"), "x"])
def test_bad_resolution(bad):
    plant, arm = make_arm_plant(preset("I", 3))
    with pytest.raises(FreeswingError, match="resolution"):
        singularity_map(plant, arm.end_effector, resolution_deg=bad)


@pytest.mark.parametrize("bad", [0.0, -1e-7, float("nan"), float("inf")])
def test_bad_eps(bad):
    plant, arm = make_arm_plant(preset("I", 3))
    with pytest.raises(FreeswingError, match="eps") as info:
        singularity_map(plant, arm.end_effector, eps=bad)
    assert str(bad) in str(info.value)


def test_no_passive_joint_and_r_less_than_m():
    plant, arm = make_arm_plant(ArmParameters(lengths=(1, 1, 1), masses=(1, 1, 1), passive=()))
    with pytest.raises(FreeswingError, match="no passive joint"):
        singularity_map(plant, arm.end_effector)
    plant, arm = make_arm_plant(ArmParameters(lengths=(1, 1, 1), masses=(1, 1, 1), passive=(2, 3)))
    with pytest.raises(FreeswingError, match="r = 1"):
        singularity_map(plant, arm.end_effector)


def test_too_many_samples_is_refused():
    plant, arm = make_arm_plant(preset("I", 3))
    ee = EndEffector(frame=arm.end_effector.frame, p_FE=arm.end_effector.p_FE, axes=(0, 2))
    with pytest.raises(FreeswingError, match="max_samples"):
        singularity_map(plant, ee, resolution_deg=0.5)


def test_huge_joint_limits_wrap_or_are_refused_before_any_allocation():
    """Limits of +-1e10 rad are a full turn; the sample count is checked before arrays exist."""
    from pydrake.multibody.plant import MultibodyPlant

    from freeswing.diagrams.arm import add_planar_arm

    plant = MultibodyPlant(time_step=0.0)
    arm = add_planar_arm(plant, preset("I", 3))
    for joint in arm.joints:
        joint.set_position_limits([-1e10], [1e10])
    plant.Finalize()
    smap = singularity_map(plant, arm.end_effector, resolution_deg=2.0)
    assert smap.shape == (180, 180) and all(j.periodic for j in smap.joints)
    with pytest.raises(FreeswingError, match=r"max_samples"):
        singularity_map(plant, arm.end_effector, resolution_deg=1e-6)
    with pytest.raises(FreeswingError, match=r"about [\d,.]+ GB"):
        singularity_map(plant, arm.end_effector, resolution_deg=0.01)


def test_a_sample_count_past_int64_is_refused_with_its_estimate_not_wrapped():
    """40 links at 90 degrees: 4**39 samples overflow int64 (to 0, once under the cap)."""
    params = ArmParameters(lengths=(0.05,) * 40, masses=(1.0,) * 40)
    plant, arm = make_arm_plant(params)
    with pytest.raises(FreeswingError, match=r"max_samples"):
        singularity_map(plant, arm.end_effector, resolution_deg=90.0)
    with pytest.raises(FreeswingError, match="at most 100 links, got 101"):
        ArmParameters(lengths=(0.01,) * 101, masses=(1.0,) * 101)
