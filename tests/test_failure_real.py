"""A motor fails mid-task on a real arm: the UR5 and the Franka Panda of example-robot-data.

Needs the `robots` extra (pip install "freeswing[robots]"); without it the tests skip
with the reason, and fail when FREESWING_REQUIRE_TOOLS=1 (CI).
"""

import dataclasses
import json

import numpy as np
import pytest
from cli_helpers import freeswing
from replay_helpers import skip_unless_robots

from freeswing.diagrams.models import make_model_plant
from freeswing.diagrams.scenario import Payload, shipped_scenario, with_values
from freeswing.experiments.failure import MASS_ERRORS, RATES, compare, with_mass_error
from freeswing.runner import run
from freeswing.systems.dynamics import FreeswingError


@pytest.fixture(scope="module", autouse=True)
def robots():
    skip_unless_robots()


Q_UR5 = np.array([-0.5, -1.4, 1.7, -1.9, -1.5, 0.4])


def test_a_payload_adds_a_point_mass_at_its_place():
    """The tool of ur5_failure: M and the gravity forces grow by m J^T J and J^T (-m g) of
    the point where the payload sits, from the arm without it (Drake's Jacobian)."""
    model = shipped_scenario("ur5_failure").model
    with_tool = make_model_plant(model).plant
    bare = make_model_plant(dataclasses.replace(model, payload=None)).plant
    mass, com = model.payload.mass, np.asarray(model.payload.center_of_mass)
    contexts = with_tool.CreateDefaultContext(), bare.CreateDefaultContext()
    for plant, context in zip((with_tool, bare), contexts, strict=True):
        plant.SetPositions(context, Q_UR5)
    from pydrake.multibody.tree import JacobianWrtVariable

    J = bare.CalcJacobianTranslationalVelocity(
        contexts[1],
        JacobianWrtVariable.kV,
        bare.GetFrameByName("tool0"),
        com,
        bare.world_frame(),
        bare.world_frame(),
    )
    np.testing.assert_allclose(
        with_tool.CalcMassMatrix(contexts[0]) - bare.CalcMassMatrix(contexts[1]),
        mass * J.T @ J,
        atol=1e-12,
    )
    g = np.array([0.0, 0.0, -9.81])
    np.testing.assert_allclose(
        with_tool.CalcGravityGeneralizedForces(contexts[0])
        - bare.CalcGravityGeneralizedForces(contexts[1]),
        J.T @ (mass * g),
        atol=1e-12,
    )
    with pytest.raises(FreeswingError, match="model.payload.frame 'flange' is not a frame"):
        make_model_plant(dataclasses.replace(model, payload=Payload(frame="flange")))
    with pytest.raises(FreeswingError, match="model.payload.inertia must be principal moments"):
        Payload(frame="tool0", inertia=[1.0, 0.1, 0.1])


def test_mass_scale_scales_the_believed_model_link_by_link():
    model = dataclasses.replace(shipped_scenario("ur5_failure").model, payload=None)
    plants = {
        factor: make_model_plant(dataclasses.replace(model, mass_scale=scale)).plant
        for factor, scale in (("1", {}), ("all", {"*": 1.05}), ("wrist", {"wrist_3_link": 2.0}))
    }
    M, G = {}, {}
    for key, plant in plants.items():
        context = plant.CreateDefaultContext()
        plant.SetPositions(context, Q_UR5)
        M[key], G[key] = plant.CalcMassMatrix(context), plant.CalcGravityGeneralizedForces(context)
    np.testing.assert_allclose(M["all"], 1.05 * M["1"], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(G["all"], 1.05 * G["1"], rtol=1e-12, atol=1e-12)
    # Only the last link doubled: M's last diagonal entry (its inertia about its own axis,
    # nothing else beyond it) doubles.
    assert M["wrist"][5, 5] == pytest.approx(2.0 * M["1"][5, 5], rel=1e-12)
    assert M["wrist"][0, 0] != pytest.approx(M["1"][0, 0], rel=1e-12)
    with pytest.raises(FreeswingError, match="model.mass_scale names 'hand', which is not a link"):
        make_model_plant(dataclasses.replace(model, mass_scale={"hand": 1.1}))
    with pytest.raises(FreeswingError, match="model.mass_scale.\\* must be positive"):
        dataclasses.replace(model, mass_scale={"*": 0.0})


def test_the_failure_command_runs_on_a_model_file_and_names_what_it_saw(tmp_path):
    """ur5_failure, shortened (the failure at 1 s of a 2 s path): exit 0, the four
    variants with their orientation errors, the detected actuator, no false alarm."""
    out = tmp_path / "f"
    result = freeswing(
        "failure",
        "ur5_failure",
        "--quick",
        "--set",
        "path.t_final=2.0",
        "--set",
        "failure.time=1.0",
        "--out",
        out,
        "--quiet",
    )
    assert result.code == 0, result.err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["detected_actuator"] == "wrist_3_motor" and summary["false_alarm"] is False
    assert 0.0 < summary["detection_delay_s"] <= 0.01
    assert set(summary["variants"]) == {"no_failure", "no_switch", "brake", "switch"}
    for entry in summary["variants"].values():
        assert {"max_orientation_error_rad", "final_orientation_error_rad"} <= set(entry)
        assert {"max_tracking_error_m", "max_abs_torque_Nm", "outcome"} <= set(entry)
    assert summary["variants"]["switch"]["outcome"] == "completed"
    assert "detected wrist_3_motor after" in result.out
    assert (out / "figure.png").stat().st_size > 10_000


def test_an_unknown_actuator_is_refused_listing_the_actuators_and_the_passive_joints(tmp_path):
    result = freeswing(
        "failure",
        "ur5_failure",
        "--set",
        "failure.actuator=wrist_4_motor",
        "--set",
        "model.passive_joints=[wrist_1_joint]",
        "--out",
        tmp_path / "f",
    )
    assert result.code == 2
    assert result.err.strip().splitlines() == [
        "freeswing: error: failure.actuator 'wrist_4_motor' is not an actuator of the model; "
        "its actuators are shoulder_pan_motor, shoulder_lift_motor, elbow_motor, "
        "wrist_2_motor, wrist_3_motor, and wrist_1_joint is already passive"
    ]
    assert not (tmp_path / "f").exists()


def healthy(name, **changes):
    """The shipped scenario's no_failure variant, logged at its controller's ticks."""
    scenario = shipped_scenario(name)
    items = [("failure.variant", "no_failure")]
    items.append(("simulator.log_period", str(scenario.controller.period)))
    items += list(changes.items())
    return with_values(scenario, items)


def test_on_a_healthy_ur5_the_residual_stays_below_1_percent_of_its_threshold():
    """The exact model, no noise, the 500 Hz loop: the trapezoid's quadrature error alone
    (measured 2e-6 of the threshold)."""
    result = run(
        healthy("ur5_failure", **{"sensing.position_std": "[]", "sensing.velocity_std": "[]"})
    )
    f = result.summary["failure"]
    assert result.outcome == "completed" and f["false_alarm"] is False
    residual, threshold = np.abs(result.log.residual), result.log.threshold
    actuated = np.isfinite(threshold[0])
    assert (residual[:, actuated] / threshold[:, actuated]).max() < 0.01
    assert f["residual_peak_fraction_of_threshold"] < 0.01


@pytest.mark.parametrize("factor", MASS_ERRORS)
def test_the_ur5_observer_never_crosses_its_threshold_with_mass_error_and_noise(factor):
    """The controller and the observer believe every mass and inertia 5 % off, the states
    are noisy: the supervisor, checking every tick, names nothing (peak measured 0.5)."""
    result = run(with_mass_error(healthy("ur5_failure"), factor))
    f = result.summary["failure"]
    assert result.outcome == "completed"
    assert f["false_alarm"] is False and f["detection_time_s"] is None
    assert 0.05 < f["residual_peak_fraction_of_threshold"] < 1.0
    assert len(f["residual_peak_per_actuator_Nm"]) == len(f["threshold_min_per_actuator_Nm"]) == 6


@pytest.mark.long
@pytest.mark.parametrize("factor", MASS_ERRORS)
def test_the_panda_observer_never_crosses_its_threshold_with_mass_error_and_noise(factor):
    result = run(with_mass_error(healthy("panda_failure"), factor))
    f = result.summary["failure"]
    assert result.outcome == "completed"
    assert f["false_alarm"] is False and f["detection_time_s"] is None
    assert f["residual_peak_fraction_of_threshold"] < 1.0


def test_at_500_hz_with_noise_the_ur5_switches_within_10_ms_and_stays_on_the_path():
    scenario = with_values(shipped_scenario("ur5_failure"), [("simulator.log_period", "0.002")])
    result = run(scenario)
    f = result.summary["failure"]
    assert result.outcome == "completed", result.message
    assert f["detected_actuator"] == "wrist_3_motor" and f["false_alarm"] is False
    assert 0.0 < f["detection_delay_s"] <= 0.01
    assert f["switch_time_s"] == pytest.approx(f["detection_time_s"] + 0.002)
    assert result.summary["max_tracking_error_m"] <= 1e-3
    assert result.summary["max_orientation_error_rad"] <= 1e-3
    # The free wrist swings (the 2 kg tool, a pendulum), its motor gives nothing.
    after = result.log.times > f["switch_time_s"]
    np.testing.assert_array_equal(result.log.actuation[after, 5], 0.0)
    assert np.ptp(result.log.q[after, 5]) > 1.0
    ratio = np.array(result.summary["max_abs_torque_per_actuator_Nm"]) / np.array(
        result.summary["torque_ratings_Nm"]
    )
    assert ratio.max() < 1.0


@pytest.mark.long
@pytest.mark.parametrize("name", ["panda_failure", "ur5_failure"])
def test_the_shipped_failures_meet_the_issue(name):
    """issue 17's Done-when, end to end: the four variants at the robot's rate with noise,
    the switch at the continuous law, 1 kHz and 500 Hz, the healthy run with +-5 % masses."""
    comparison = compare(shipped_scenario(name), rates=RATES, mass_errors=MASS_ERRORS)
    s = comparison.summary
    continuous = s["rates"]["continuous"]
    assert continuous["outcome"] == "completed"
    assert continuous["final_tracking_error_m"] <= 1e-5
    assert continuous["final_orientation_error_rad"] <= 1e-5
    assert s["variants"]["no_switch"]["outcome"] != "completed" or (
        s["variants"]["no_switch"]["final_tracking_error_m"]
        > 100 * s["variants"]["switch"]["final_tracking_error_m"]
    )
    assert 0.0 < s["detection_delay_s"] <= 0.01
    assert s["detected_actuator"] == comparison.scenario.failure.actuator
    assert s["false_alarm"] is False and s["false_alarm_with_model_error"] is False
    assert s["variants"]["switch"]["max_torque_to_rating"] < 1.0
    for label in ("1 kHz", "500 Hz"):
        assert s["rates"][label]["outcome"] == "completed"
        assert s["rates"][label]["max_tracking_error_m"] <= 1e-3
