"""Real arms, whole tasks: ratings and saturation, a poor start named, meshes Drake reads.

The UR5 and Panda cases need the `robots` extra (example-robot-data, trimesh,
pycollada); without it they skip with the reason (fail with FREESWING_REQUIRE_TOOLS=1).
"""

import json

import numpy as np
import pytest
from cli_helpers import freeswing
from replay_helpers import skip_unless_robots

from freeswing.diagrams.scenario import (
    InitialState,
    LinePath,
    PlanarArmModel,
    Scenario,
    scenario_from_yaml,
    shipped_scenario,
    with_values,
)
from freeswing.runner import run as run_scenario
from freeswing.runner.notes import START_FACTOR, START_WINDOW_FRACTION, judge_start
from freeswing.systems.dynamics import FreeswingError


@pytest.fixture
def robots():
    skip_unless_robots(("example-robot-data", "trimesh", "pycollada"))


# ------------------------------------------------------------------ posture default


def test_a_scenario_file_holds_its_posture_where_the_controller_config_does_not():
    """The posture term is on in a scenario (file or Scenario()), off in ControllerConfig."""
    from freeswing.systems.controller import ControllerConfig

    assert ControllerConfig().posture_frequency == 0.0
    assert Scenario().controller.posture_frequency == 5.0
    # A controller: section that leaves it out takes the scenario's default, not the class's.
    loaded = scenario_from_yaml("controller: {kp: [500]}\n")
    assert loaded.controller.posture_frequency == 5.0 and loaded.controller.kp == [500.0]
    off = scenario_from_yaml("controller: {posture_frequency: 0}\n")
    assert off.controller.posture_frequency == 0.0
    # The planar failure comparison keeps the paper's law (its figures are unchanged).
    from freeswing.experiments.failure import planar_failure_scenario

    failure = planar_failure_scenario("line", "vertical", 3, 2.0, "observer")
    assert failure.controller.posture_frequency == 0.0
    assert failure.controller.null_space_damping == 10.0


def test_the_posture_term_is_inert_where_r_equals_m():
    """Figure 9 (r = m = 2): the same log with the posture term's default on or off."""
    base = with_values(shipped_scenario("figure9"), [("path.t_final", 1.0), ("certify", "skip")])
    on = run_scenario(base)
    off = run_scenario(with_values(base, [("controller.posture_frequency", 0.0)]))
    np.testing.assert_array_equal(on.log.q, off.log.q)
    np.testing.assert_array_equal(on.log.actuation, off.log.actuation)


# ------------------------------------------------------------------ ratings


def test_the_largest_torque_to_rating_is_in_every_summary(robots):
    run = run_scenario(with_values(shipped_scenario("ur5_line"), [("path.t_final", 1.0)]))
    s = run.summary
    peaks, ratings = np.array(s["max_abs_torque_per_actuator_Nm"]), np.array(s["torque_ratings_Nm"])
    assert s["max_torque_to_rating"] == pytest.approx((peaks / ratings).max(), rel=1e-12)
    np.testing.assert_allclose(s["torque_to_rating_per_actuator"], peaks / ratings, rtol=1e-12)
    planar = run_scenario(with_values(shipped_scenario("figure7"), [("path.t_final", 0.5)]))
    assert planar.summary["max_torque_to_rating"] is None  # no rating known
    assert planar.summary["torque_to_rating_per_actuator"] == [None, None]


def test_saturation_at_the_ratings_is_applied_counted_and_named(robots):
    """The healthy UR5 without its posture term drives its wrists past 28 N m; saturated
    at the ratings, no applied torque passes them, and the samples beyond are counted."""
    scenario = with_values(
        shipped_scenario("ur5_line"),
        [
            ("model.passive_joints", []),
            ("controller.posture_frequency", 0.0),
            ("saturation", "ratings"),
            ("path.t_final", 2.0),
            ("guard.max_abs_joint_rate_rad_per_s", 0.0),
        ],
    )
    run = run_scenario(scenario)
    s = run.summary
    ratings = np.array([150.0, 150.0, 150.0, 28.0, 28.0, 28.0])
    assert s["saturation"] == "ratings" and s["torque_limits_Nm"] == ratings.tolist()
    assert np.all(np.abs(run.log.actuation) <= ratings + 1e-9)
    beyond = (np.abs(run.log.commanded) > ratings).sum(axis=0)
    assert beyond.sum() > 0
    assert s["saturated_log_samples_per_actuator"] == beyond.tolist()
    named = [n for n in s["notes"] if "saturated at its rating" in n]
    assert len(named) == np.count_nonzero(beyond)
    assert s["max_torque_to_rating"] <= 1.0 + 1e-12


def test_saturation_at_ratings_is_refused_where_none_are_known():
    with pytest.raises(FreeswingError, match="saturation: ratings needs the actuators' ratings"):
        run_scenario(Scenario(saturation="ratings", certify="skip"))
    with pytest.raises(FreeswingError, match="controller.torque_limits .* must then be empty"):
        scenario_from_yaml("saturation: ratings\ncontroller: {torque_limits: [5]}\n")
    with pytest.raises(FreeswingError, match="saturation must be one of torque_limits, ratings"):
        scenario_from_yaml("saturation: motors\n")


# ------------------------------------------------------------------ the start judged


def test_the_start_judgement_against_a_closed_form_log():
    """A spike of 50 decaying in 0.05 s on a torque of 2: poor; the plain torque: fair."""
    times = np.linspace(0.0, 4.0, 401)
    base = 2.0 + 0.1 * np.sin(times)
    spiked = base + 50.0 * np.exp(-times / 0.05)
    rates = 0.3 * np.ones((len(times), 2))
    verdict, sentence = judge_start(times, spiked[:, None], rates, 4.0)
    assert verdict["poor"] and verdict["window_s"] == pytest.approx(START_WINDOW_FRACTION * 4.0)
    assert verdict["start_torque"] == pytest.approx(spiked[0])
    assert verdict["median_torque"] == pytest.approx(np.median(spiked))
    assert f"{spiked[0]:.3g} N m at t = 0.00 s" in sentence and "joint rate" not in sentence
    fair, none = judge_start(times, base[:, None], rates, 4.0)
    assert not fair["poor"] and none is None
    # Rates too: a start whose joints whip at 20 rad/s against 0.3 along the path.
    fast = rates.copy()
    fast[:5] = 20.0
    verdict, sentence = judge_start(times, base[:, None], fast, 4.0)
    assert verdict["poor"] and "joint rate reaches 20 rad/s" in sentence
    assert 20.0 / 0.3 > START_FACTOR


def poor_start_scenario() -> Scenario:
    """The Table I arm, vertical, the passive link started 15 deg above horizontal with its
    pivot 1.9 m out (links 1 and 2 nearly straight): the automatic (hanging) rule's start."""
    angle = np.radians(15.0)
    tip = [1.9 + np.cos(angle), np.sin(angle)]
    return Scenario(
        name="poor_start",
        model=PlanarArmModel(plane="vertical"),
        path=LinePath(start=tip, end=[0.6 * tip[0], 0.6 * tip[1]], t_final=3.0),
        initial=InitialState(passive_angle_deg=15.0),
        certify="skip",
    )


def test_a_poor_start_is_named_in_the_summary_and_on_stderr(tmp_path):
    scenario = poor_start_scenario()
    run = run_scenario(scenario)
    s = run.summary
    # From the log anew: the largest |tau| in the first 5 % of the path against its median.
    largest = np.abs(run.log.commanded).max(axis=1)
    window = run.log.times <= START_WINDOW_FRACTION * scenario.path.t_final
    assert largest[window].max() > 1000 * np.median(largest)  # measured: 6,200 times
    assert s["start"]["poor"] and s["start"]["start_torque"] == pytest.approx(largest[window].max())
    (note,) = [n for n in s["notes"] if n.startswith("the start is poor for this path")]
    assert "initial.q0" in note
    path = tmp_path / "poor.yaml"
    from freeswing.diagrams.scenario import dump_scenario

    path.write_text(dump_scenario(scenario))
    result = freeswing("run", path, "--out", tmp_path / "out")
    assert result.code == 3  # the torque bound stops it 0.13 s later
    assert "note: the start is poor for this path" in result.err
    written = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert note in written["notes"]


@pytest.mark.parametrize("name", ["figure7", "figure9", "figure10"])
def test_the_papers_starts_are_fair(name):
    run = run_scenario(with_values(shipped_scenario(name), [("certify", "skip")]))
    assert not run.summary["start"]["poor"]
    assert not any("start is poor" in n for n in run.summary["notes"])


# ------------------------------------------------------------------ meshes


def test_meshes_are_converted_once_into_the_cache(robots, tmp_path, monkeypatch):
    """STL and COLLADA become glTF / OBJ in $XDG_CACHE_HOME/freeswing/meshes, keyed by the
    source's hash; the second time they come from the cache, unchanged."""
    from freeswing.diagrams import meshes
    from freeswing.diagrams.models import _model_path

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    path, package_map = _model_path(shipped_scenario("ur5_line").model)
    assert meshes.needs_conversion(path)
    text, counts = meshes.drake_ready_urdf(path, package_map)
    assert counts["converted"] > 0 and counts["cached"] == 0
    folders = sorted(p.name for p in meshes.cache_root().iterdir())
    assert folders and not any(name.startswith(".tmp") for name in folders)
    before = {p: p.read_bytes() for p in meshes.cache_root().rglob("*") if p.is_file()}
    again, counts_again = meshes.drake_ready_urdf(path, package_map)
    assert again == text and counts_again["converted"] == 0
    assert counts_again["cached"] == counts["converted"]
    assert {p: p.read_bytes() for p in meshes.cache_root().rglob("*") if p.is_file()} == before
    # Every mesh the text names is a file Drake reads.
    import re

    named = re.findall(r'filename="file://([^"]+)"', text)
    assert named and all(n.endswith((".gltf", ".obj")) for n in named)
    # The glTF is turned z-up (Drake turns its +y into +z) and its colours made linear.
    gltf = json.loads(next(meshes.cache_root().rglob("*.gltf")).read_text())
    for material in gltf.get("materials", []):
        rgba = material["pbrMetallicRoughness"]["baseColorFactor"]
        assert all(0.0 <= c <= 1.0 for c in rgba)


def test_an_animation_that_cannot_show_the_arm_fails_in_one_sentence(tmp_path):
    """A model without visual geometry: --animate is refused (exit 2), nothing written."""
    urdf = tmp_path / "bare.urdf"
    urdf.write_text(
        '<robot name="bare"><link name="a"><inertial><mass value="1"/>'
        '<inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        '<link name="b"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>'
        '<inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        '<joint name="j" type="continuous"><parent link="a"/><child link="b"/>'
        '<axis xyz="0 0 1"/></joint>'
        '<transmission type="SimpleTransmission" name="t"><actuator name="m"/>'
        '<joint name="j"/><mechanicalReduction>1</mechanicalReduction></transmission>'
        "</robot>"
    )
    scenario = tmp_path / "bare.yaml"
    scenario.write_text(
        f"model: !ModelFile {{file: {urdf}, base_frame: a, end_effector_frame: b, "
        "end_effector_point: [0.5, 0, 0], axes: y, gravity: [0, 0, 0]}\n"
        "path: {start: [0.1], end: [0.2], t_final: 0.2}\n"
        "initial: {rule: ik, seed: [0.1]}\ncertify: skip\n"
    )
    result = freeswing("run", scenario, "--animate", "--out", tmp_path / "out", "--quiet")
    assert result.code == 2, result.err
    assert "would show nothing: the model has no visual geometry" in result.err
    assert len(result.err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()
    # Without --animate the same scenario runs.
    plain = freeswing("run", scenario, "--out", tmp_path / "plain", "--quiet")
    assert plain.code == 0, plain.err


# ------------------------------------------------------------------ the laws on the real arms


@pytest.mark.parametrize("name", ["panda_pose", "ur5_pointing"])
def test_the_real_arms_law_gives_the_commanded_task_acceleration(robots, name):
    """At zero task error the law's torque, applied through Drake's forward dynamics, gives
    the tool frame the desired angular and linear acceleration (pose), or the desired
    angular acceleration across the tool axis (pointing): from Drake's spatial Jacobian
    and bias acceleration, and M vdot + C v - g = B tau from CalcMassMatrix, CalcBiasTerm
    and CalcGravityGeneralizedForces (and the joints' damping), at random states near the
    shipped start."""
    from pydrake.multibody.tree import JacobianWrtVariable

    from freeswing.diagrams.models import make_model_plant
    from freeswing.systems.controller import CartesianUnderactuatedController
    from freeswing.systems.tasks import rotation_to_quaternion

    scenario = shipped_scenario(name)
    handles = make_model_plant(scenario.model)
    plant, ee = handles.plant, handles.end_effector
    controller = CartesianUnderactuatedController(plant, ee, scenario.controller)
    context = controller.CreateDefaultContext()
    plant_context = plant.CreateDefaultContext()
    world, frame = plant.world_frame(), ee.frame
    B = plant.MakeActuationMatrix()
    seed = np.array(scenario.initial.seed)
    damping = np.zeros(seed.size)
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        if joint.num_velocities() == 1:
            damping[joint.velocity_start()] = joint.GetDamping(plant.CreateDefaultContext())
    rng = np.random.default_rng(16)
    for _ in range(3):
        q, v = seed + rng.uniform(-0.1, 0.1, seed.size), rng.uniform(-0.5, 0.5, seed.size)
        plant.SetPositionsAndVelocities(plant_context, np.concatenate([q, v]))
        X = frame.CalcPoseInWorld(plant_context)
        J = plant.CalcJacobianSpatialVelocity(
            plant_context, JacobianWrtVariable.kV, frame, np.zeros(3), world, world
        )
        bias = plant.CalcBiasSpatialAcceleration(
            plant_context, JacobianWrtVariable.kV, frame, np.zeros(3), world, world
        ).get_coeffs()
        w_and_v = J @ v  # [w; v] of the tool frame
        alpha_d, a_d = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
        desired = np.concatenate(
            [
                X.translation(),
                rotation_to_quaternion(X.rotation().matrix()),
                w_and_v[3:],
                w_and_v[:3],
            ]
        )
        controller.GetInputPort("estimated_state").FixValue(context, np.concatenate([q, v]))
        controller.GetInputPort("desired_state").FixValue(context, desired)
        controller.GetInputPort("desired_acceleration").FixValue(
            context, np.concatenate([a_d, alpha_d])
        )
        tau = controller.GetOutputPort("actuation").Eval(context)
        plant.get_actuation_input_port().FixValue(plant_context, tau)
        vdot = plant.EvalTimeDerivatives(plant_context).CopyToVector()[seed.size :]
        M = plant.CalcMassMatrix(plant_context)
        dynamics = M @ vdot + plant.CalcBiasTerm(plant_context)
        dynamics -= plant.CalcGravityGeneralizedForces(plant_context)
        dynamics += damping * v  # the URDF's joint damping (the Panda's 0.003 N m s/rad)
        np.testing.assert_allclose(dynamics, B @ tau, atol=1e-8 * max(1, np.abs(tau).max()))
        achieved = J @ vdot + bias  # [alpha; a]
        np.testing.assert_allclose(achieved[3:], a_d, atol=1e-7)
        if ee.kind == "pose":
            np.testing.assert_allclose(achieved[:3], alpha_d, atol=1e-7)
        else:  # across the tool axis, in the frame: the spin about it is free
            R = X.rotation().matrix()
            t = np.asarray(ee.tool_axis) / np.linalg.norm(ee.tool_axis)
            across = np.eye(3) - np.outer(t, t)
            np.testing.assert_allclose(
                across @ R.T @ achieved[:3], across @ R.T @ alpha_d, atol=1e-7
            )


# ------------------------------------------------------------------ the shipped real arms


def urdf_limits(scenario) -> dict:
    """joint -> (lower, upper, effort) read from the URDF's XML, in the test."""
    import xml.etree.ElementTree as ElementTree

    from freeswing.diagrams.models import _model_path

    path, _ = _model_path(scenario.model)
    out = {}
    for joint in ElementTree.parse(path).getroot().iter("joint"):
        limit = joint.find("limit")
        if limit is not None and joint.get("type") in ("revolute", "continuous"):
            out[joint.get("name")] = tuple(
                float(limit.get(k, "nan")) for k in ("lower", "upper", "effort")
            )
    return out


@pytest.mark.parametrize(
    "name, passive, m", [("panda_pose", "panda_joint1", 6), ("ur5_pointing", "wrist_3_joint", 5)]
)
def test_the_shipped_real_arm_meets_its_task_within_its_ratings_and_limits(
    robots, name, passive, m
):
    """The issue's bar: <= 1e-6 m, <= 1e-6 rad, every |tau| within the URDF's effort limit
    (no sample saturated), every joint within the URDF's limits, completed."""
    scenario = shipped_scenario(name)
    assert scenario.model.passive_joints == [passive] and scenario.saturation == "ratings"
    run = run_scenario(scenario)
    s = run.summary
    assert run.outcome == "completed", run.message
    assert s["task"]["m"] == m and len(s["actuator_names"]) == m  # r = m
    assert s["max_tracking_error_m"] <= 1e-6 and s["max_orientation_error_rad"] <= 1e-6
    assert run.certificate is not None and "no singular configuration" in run.certificate.message
    limits = urdf_limits(scenario)
    names = s["joint_names"]
    commanded = np.abs(run.log.commanded).max(axis=0)
    for k, actuator in enumerate(s["actuator_names"]):
        joint = next(j for j in names if actuator.startswith(j.removesuffix("_joint")))
        assert commanded[k] < limits[joint][2]  # the law never asked for more
        assert s["max_abs_torque_per_actuator_Nm"][k] < limits[joint][2]
    assert s["saturated_log_samples_per_actuator"] == [0] * m
    for j, joint in enumerate(names):
        lower, upper, _ = limits[joint]
        assert lower < run.log.q[:, j].min() and run.log.q[:, j].max() < upper, joint
    assert s["min_joint_limit_margin_rad"] > 0
    assert not s["start"]["poor"]


def test_the_passive_joint_study_names_joint1_for_the_panda_pose(robots):
    """Joint 1 completes; 7 (the last, whose body carries the whole task) and 2 fail at once
    (run for a short part of the path, so the test stays short)."""
    from freeswing.experiments.real_arms import passive_joint_study

    scenario = shipped_scenario("panda_pose")
    study = passive_joint_study(scenario, ["panda_joint1", "panda_joint2", "panda_joint7"])
    rows = {row["passive_joint"]: row for row in study.rows}
    assert rows["panda_joint1"]["outcome"] == "completed"
    assert rows["panda_joint1"]["max_torque_to_rating"] < 0.5
    assert rows["panda_joint1"]["min_measure_to_start"] > 0.1
    assert rows["panda_joint7"]["outcome"] == "singularity"
    assert rows["panda_joint7"]["reached_s"] == 0.0
    assert rows["panda_joint2"]["outcome"] in ("limit", "singularity")
    assert rows["panda_joint2"]["max_torque_to_rating"] > 10
