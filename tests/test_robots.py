"""A real industrial arm: the UR5 of example-robot-data with a free-swinging wrist.

Needs the `robots` extra (pip install "freeswing[robots]"); without it the tests
skip with the reason, and fail when FREESWING_REQUIRE_TOOLS=1 (CI).
"""

import numpy as np
import pytest
from replay_helpers import skip_unless_robots

from freeswing.diagrams.models import make_model_plant
from freeswing.diagrams.paths import make_source
from freeswing.diagrams.scenario import shipped_scenario
from freeswing.runner import run as run_scenario


@pytest.fixture(scope="module", autouse=True)
def robots():
    skip_unless_robots()


def test_the_ur5_loads_with_its_wrist_made_passive_and_its_ratings():
    handles = make_model_plant(shipped_scenario("ur5_line").model)
    plant = handles.plant
    assert plant.num_positions() == 6 and plant.num_actuators() == 5
    assert handles.passive_joints == ("wrist_1_joint",)


@pytest.mark.parametrize("name", ["ur5_line", "ur5_circle"])
def test_the_ur5_tracks_a_3d_path_with_a_free_swinging_wrist(name):
    scenario = shipped_scenario(name)
    run = run_scenario(scenario)
    s = run.summary
    assert run.outcome == "completed"
    # The tip against the path evaluated anew, in all three coordinates.
    desired = make_source(scenario.path).sample(run.log.times)[0]
    assert np.linalg.norm(run.tip - desired, axis=1).max() <= 1e-6
    # The passive joint receives no torque: wrist_1 has no actuator left.
    assert "wrist_1_motor" not in s["actuator_names"] and len(s["actuator_names"]) == 5
    assert s["passive_joints"] == ["wrist_1_joint"]
    assert s["passive_joint_max_travel_rad"][0] > 0.01  # it really swings
    # Within the actuators' ratings (150/150/150/28/28 N m for the five left).
    assert s["torque_ratings_Nm"] == [150.0, 150.0, 150.0, 28.0, 28.0]
    ratio = np.array(s["max_abs_torque_per_actuator_Nm"]) / np.array(s["torque_ratings_Nm"])
    assert ratio.max() < 1.0
    # The posture term holds the self-motion: no joint travels even 1 rad (the task itself
    # needs up to 0.6 rad of some; measured: 0.24 rad at most on the line, 0.59 on the circle).
    assert max(s["joint_max_travel_rad"]) < 1.0


@pytest.mark.parametrize("name", ["ur5_line", "ur5_circle"])
def test_the_healthy_ur5_holds_its_posture_on_the_path(name):
    """All six motors (r = 6 > m = 3): the null space is 3-D, and the posture term (a
    scenario's default) holds it. Without it (null-space damping 5 alone) wrist_1 turned
    5.2 rad on the line and 12.5 rad on the circle, and the tip left the path by 2e-6 m."""
    from freeswing.diagrams.scenario import with_value

    scenario = with_value(shipped_scenario(name), "model.passive_joints", [])
    run = run_scenario(scenario)
    s = run.summary
    assert run.outcome == "completed", run.message
    assert s["passive_joints"] == [] and len(s["actuator_names"]) == 6
    desired = make_source(scenario.path).sample(run.log.times)[0]
    assert np.linalg.norm(run.tip - desired, axis=1).max() <= 1e-6
    assert max(s["joint_max_travel_rad"]) < 1.0
    # The posture held is the start's: the arm ends near where it began.
    assert np.abs(np.array(s["q_final"]) - np.array(s["q_initial"])).max() < 1.0


def test_without_the_posture_term_the_self_motion_runs_away():
    """The minimum-norm law alone leaves wrist_3 free: it spins (measured > 500 rad)."""
    from freeswing.diagrams.scenario import with_values

    plain = with_values(
        shipped_scenario("ur5_line"),
        [("controller.posture_frequency", 0.0), ("controller.null_space_damping", 0.0)],
    )
    run = run_scenario(plain)
    assert max(run.summary["joint_max_travel_rad"]) > 10 * np.pi


PANDA = dict(
    file="package://example-robot-data/robots/panda_description/urdf/panda.urdf",
    package_map={"example-robot-data": "pip:example-robot-data"},
    base_frame="panda_link0",
    end_effector_frame="panda_hand_tcp",
    axes="xyz",
    actuators="from_limits",
    locked_joints={"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02},
)


def applied_generalized_force(plant, tau) -> np.ndarray:
    """B tau as the plant applies it: M vdot + F from its own time derivatives."""
    from freeswing.systems.dynamics import calc_nonactuation_forces

    context = plant.CreateDefaultContext()
    plant.get_actuation_input_port().FixValue(context, tau)
    vdot = plant.EvalTimeDerivatives(context).CopyToVector()[plant.num_positions() :]
    return plant.CalcMassMatrix(context) @ vdot + calc_nonactuation_forces(plant, context)


def test_the_panda_gets_actuators_from_its_effort_limits_and_its_fingers_locked():
    """The Panda's URDF has no transmission: actuators rated 87 / 12 N m from <limit effort>."""
    from freeswing.diagrams.scenario import ModelFile

    handles = make_model_plant(ModelFile(**PANDA))
    plant = handles.plant
    assert plant.num_positions() == 7 and plant.num_actuators() == 7
    np.testing.assert_array_equal(handles.ratings, [87.0] * 4 + [12.0] * 3)
    assert handles.passive_joints == ()  # the fingers are welded, not passive
    assert any("<mimic>" in note for note in handles.notes)
    # The fingers sit at their locked opening: the finger bodies move with the hand.
    context = plant.CreateDefaultContext()
    hand = plant.GetBodyByName("panda_hand").EvalPoseInWorld(context)
    finger = plant.GetBodyByName("panda_leftfinger").EvalPoseInWorld(context)
    offset = hand.inverse().multiply(finger).translation()
    assert abs(abs(offset[1]) - 0.02) < 1e-9  # the finger slides along the hand's y axis
    passive = make_model_plant(ModelFile(**{**PANDA, "passive_joints": ["panda_joint1"]}))
    assert passive.passive_joints == ("panda_joint1",) and passive.plant.num_actuators() == 6


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_the_plant_does_not_clamp_torques_to_the_ratings_silently(name):
    """Drake clamps actuation to effort limits without a word; the loader lifts the clamp
    (the ratings are kept in ModelHandles) so only a scenario's counted limits saturate."""
    from freeswing.diagrams.scenario import ModelFile

    model = shipped_scenario("ur5_line").model if name == "ur5" else ModelFile(**PANDA)
    handles = make_model_plant(model)
    tau = np.full(handles.plant.num_actuators(), 1000.0)  # far above every rating
    assert handles.ratings.max() < 1000.0
    applied = applied_generalized_force(handles.plant, tau)
    B = np.asarray(handles.plant.MakeActuationMatrix())
    np.testing.assert_allclose(applied, B @ tau, rtol=1e-9, atol=1e-9)


def test_bad_real_arm_fields_are_one_sentence():
    from freeswing.diagrams.scenario import ModelFile
    from freeswing.systems.dynamics import FreeswingError

    sdf = ModelFile(
        file="package://drake/examples/acrobot/Acrobot.sdf",
        end_effector_frame="hand",
        axes="z",
        actuators="from_limits",
    )
    with pytest.raises(FreeswingError, match="reads a URDF's <limit effort>; .* is not a URDF"):
        make_model_plant(sdf)
    with pytest.raises(FreeswingError, match="model.actuators must be one of file, from_limits"):
        ModelFile(**{**PANDA, "actuators": "all"})
    with pytest.raises(FreeswingError, match="model.locked_joints names 'panda_thumb'"):
        locked = {**PANDA["locked_joints"], "panda_thumb": 0.0}  # the fingers' pair, and one
        make_model_plant(ModelFile(**{**PANDA, "locked_joints": locked}))
    with pytest.raises(FreeswingError, match="both name 'panda_joint1'"):
        ModelFile(
            **{**PANDA, "locked_joints": {"panda_joint1": 0.0}, "passive_joints": ["panda_joint1"]}
        )


def oriented_scenario(name: str):
    """The UR5 pointing its tool down along a line, or the Panda turning its hand 25 deg."""
    from freeswing.diagrams.scenario import scenario_from_yaml

    if name == "ur5_pointing":
        model = (
            "!ModelFile {file: package://example-robot-data/robots/ur_description/urdf/"
            "ur5_robot.urdf, package_map: {example-robot-data: pip:example-robot-data}, "
            "passive_joints: [wrist_3_joint], end_effector_frame: tool0, axes: xyz, "
            "task: pointing}"
        )
        path = "{start: [0.45, -0.15, 0.35], end: [0.45, 0.15, 0.55], t_final: 4.0, "
        path += "orientation: {start_rpy_deg: [180, 0, 0]}}"
        seed = "[0.0, -1.57, 1.57, -1.57, -1.57, 0.0]"
    else:
        model = (
            "!ModelFile {file: package://example-robot-data/robots/panda_description/urdf/"
            "panda.urdf, package_map: {example-robot-data: pip:example-robot-data}, "
            "base_frame: panda_link0, actuators: from_limits, locked_joints: "
            "{panda_finger_joint1: 0.02, panda_finger_joint2: 0.02}, passive_joints: "
            "[panda_joint1], end_effector_frame: panda_hand_tcp, axes: xyz, task: pose}"
        )
        path = "{start: [0.30, 0.0, 0.55], end: [0.50, 0.0, 0.40], t_final: 3.0, "
        path += "orientation: {start_rpy_deg: [180, 0, 0], end_rpy_deg: [180, 0, 25]}}"
        seed = "[0.0, -0.750, 0.0, -2.168, 0.0, 1.418, 0.785]"
    return scenario_from_yaml(
        f"name: {name}\nmodel: {model}\npath: {path}\ninitial: {{rule: ik, seed: {seed}}}\n"
        "certify: skip\n"
    )


@pytest.mark.parametrize("name", ["ur5_pointing", "panda_pose"])
def test_a_real_arm_holds_its_tool_orientation_along_the_path(name):
    """r = m: the paper's square case on a real arm, with its orientation task."""
    from freeswing.diagrams.models import frame_rotations
    from freeswing.diagrams.paths import make_source

    scenario = oriented_scenario(name)
    run = run_scenario(scenario)
    s = run.summary
    assert run.outcome == "completed", run.message
    assert s["task"] == {"kind": name.split("_")[1], "m": 5 if "ur5" in name else 6}
    assert s["max_tracking_error_m"] <= 1e-6 and s["max_orientation_error_rad"] <= 1e-6
    ratio = np.array(s["max_abs_torque_per_actuator_Nm"]) / np.array(s["torque_ratings_Nm"])
    assert ratio.max() < 1.0
    # The orientation error, computed anew from the plant's kinematics and the path.
    handles = make_model_plant(scenario.model)
    ee = handles.end_effector
    R = frame_rotations(handles.plant, ee, run.log.q)
    sample = make_source(scenario.path).sample(run.log.times)
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.math import RotationMatrix

    R_d = np.array([RotationMatrix(Quaternion(q)).matrix() for q in sample.quaternion])
    if ee.kind == "pose":
        cosines = (np.einsum("nij,nij->n", R_d, R) - 1.0) / 2.0  # trace(R_d^T R)
        assert np.arccos(np.clip(cosines, -1, 1)).max() <= 1e-4  # arccos: 1e-8 at best
        assert np.abs(R - R_d).max() <= 1e-6
    else:
        a, a_d = R @ ee.tool_axis, R_d @ ee.tool_axis
        assert np.linalg.norm(a - a_d, axis=1).max() <= 1e-6
    np.testing.assert_allclose(run.orientation_error.max(), s["max_orientation_error_rad"])
