"""The four tracking scenarios of Section 5.2 (Figures 7-10), end to end.

Each runs from its shipped scenario file through the one library call,
``run_scenario(...)``.
"""

import dataclasses

import numpy as np
import pytest

from freeswing.diagrams.paths import make_source
from freeswing.diagrams.scenario import (
    GuardSettings,
    LinePath,
    PlanarArmModel,
    Scenario,
    shipped_scenario,
)
from freeswing.runner import run as run_scenario
from freeswing.systems.controller import ControllerConfig

FIGURES = {("line", "horizontal"): 7, ("circle", "horizontal"): 8}
FIGURES.update({("line", "vertical"): 9, ("circle", "vertical"): 10})


def shipped(number: int) -> Scenario:
    return shipped_scenario(f"figure{number}")


@pytest.fixture(scope="module")
def runs():
    return {key: run_scenario(shipped(number)) for key, number in FIGURES.items()}


@pytest.mark.parametrize("path", ["line", "circle"])
@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
def test_paper_paths_are_tracked(runs, path, plane):
    run = runs[(path, plane)]
    assert run.outcome == "completed" and run.stop is None
    desired = make_source(run.scenario.path).sample(run.log.times)[0]
    # The tip (from the plant's kinematics) against the path evaluated anew.
    error = np.linalg.norm(run.tip - desired, axis=1)
    assert error.max() <= 1e-6
    assert run.summary["max_tracking_error_m"] == pytest.approx(error.max())
    assert run.log.times[-1] == pytest.approx(5.0)
    np.testing.assert_allclose(run.tip[-1], desired[-1], atol=1e-6)
    # Nothing singular on the way, and the passive joint really swings.
    assert run.log.measure.min() > 1e-3
    assert np.ptp(run.log.q[:, 2]) > 0.5
    assert run.summary["path"] == path and run.summary["plane"] == plane
    assert run.summary["q_initial_rule"] == "hanging"
    # The passive joint receives no torque: only motor1 and motor2 exist.
    assert run.summary["actuator_names"] == ["motor1", "motor2"]


@pytest.mark.parametrize("path", ["line", "circle"])
def test_vertical_plane_needs_much_larger_torques(runs, path):
    """Section 5.2.2. Measured: line 408 vs 3.9 N m peak, circle 165 vs 44 N m."""

    def peak_and_rms(log):
        dt = np.gradient(log.times)[:, None]
        rms = np.sqrt((log.actuation**2 * dt).sum() / log.times[-1])
        return np.abs(log.actuation).max(), rms

    peak_h, rms_h = peak_and_rms(runs[(path, "horizontal")].log)
    peak_v, rms_v = peak_and_rms(runs[(path, "vertical")].log)
    assert peak_v > 3 * peak_h
    assert rms_v > 2 * rms_h


@pytest.mark.parametrize("path", ["line", "circle"])
def test_first_joint_turns_more_than_a_round_in_the_vertical_plane(runs, path):
    q1 = runs[(path, "vertical")].log.q[:, 0]
    assert np.abs(q1 - q1[0]).max() > 2 * np.pi


def test_horizontal_line_torques_are_small(runs):
    """Section 5.2.1: small torques when G(q) = 0."""
    assert np.abs(runs[("line", "horizontal")].log.actuation).max() < 10.0


def test_the_chain_drawn_is_the_plant_kinematics(runs):
    """The figure's snapshots: base, joints and tip from the plant, for any model."""
    from freeswing.diagrams.arm import ArmParameters, forward_kinematics

    run = runs[("circle", "vertical")]
    params = ArmParameters(lengths=(1.0, 1.0, 1.0), masses=(1.0, 1.0, 1.0))
    expected = forward_kinematics(params, run.log.q[run.snapshot_indices])  # (S, 4, 2)
    # chain = base, joint1 child frame (at the base), joint2, joint3, tip.
    np.testing.assert_allclose(run.chain[:, 1:, :2], expected, atol=1e-12)
    np.testing.assert_allclose(run.chain[:, :, 2], 0.0, atol=1e-12)
    assert run.chain_passive == (False, False, False, True)


def singular_line_scenario(**controller) -> Scenario:
    """Links (1, 0.6, 1): the paper's line crosses the semi-singular band (r >= 0.4)."""
    return Scenario(
        model=PlanarArmModel(lengths=[1.0, 0.6, 1.0]),
        path=LinePath(),
        controller=ControllerConfig(**controller),
        certify="record",
        # The paper's criterion alone: the default torque and rate bounds fire first.
        guard=GuardSettings(max_abs_torque_Nm=0.0, max_abs_joint_rate_rad_per_s=0.0),
    )


def test_a_singularity_on_the_way_stops_the_run_or_is_damped():
    stopped = run_scenario(singular_line_scenario())
    assert stopped.outcome == "singularity"
    assert 0.0 < stopped.stop["time_s"] < 5.0
    assert stopped.stop["singularity_measure"] <= 1e-7
    # The configuration it names is singular: links 1 and 2 aligned (sin q2 = 0).
    assert abs(np.sin(stopped.stop["q"][1])) < 1e-2
    # The log holds the run up to the stop.
    assert stopped.log.times[-1] <= stopped.stop["time_s"] + 1e-9
    assert stopped.summary["outcome"] == "singularity"
    damped = run_scenario(singular_line_scenario(damping=0.1))
    # The damped inverse gets through, but it gives up exact decoupling: the tip
    # strays from the path by more than a millimetre, and the outcome says so.
    assert damped.outcome == "tracking_lost"
    assert damped.summary["max_tracking_error_m"] > 1e-3
    assert damped.log.times[-1] == pytest.approx(5.0)
    assert damped.summary["damped_log_samples"] > 0
    assert np.all(np.isfinite(damped.log.actuation))
    assert damped.log.measure.min() < 1e-3  # it really went near the singular set


def test_the_peak_torque_is_taken_over_every_step_not_only_the_log(runs):
    """The 10 ms log can miss a peak; the summary's comes from every accepted step."""
    run = runs[("line", "vertical")]
    logged = np.abs(run.log.actuation).max()
    assert run.summary["max_abs_torque_Nm"] >= logged
    assert run.summary["max_abs_torque_Nm"] < 1.05 * logged  # measured: 415.4 vs 408.5 N m


def test_torque_limits_saturate_and_are_counted():
    scenario = dataclasses.replace(
        shipped(9), controller=ControllerConfig(torque_limits=[150.0]), certify="skip"
    )
    run = run_scenario(scenario)
    assert np.abs(run.log.actuation).max() <= 150.0 + 1e-9
    assert np.abs(run.log.commanded).max() > 150.0  # the law asked for more
    counted = run.summary["saturated_log_samples_per_actuator"]
    expected = (np.abs(run.log.commanded) > 150.0).sum(axis=0)
    assert counted == expected.tolist() and sum(counted) > 0


def test_controller_model_error_is_felt():
    """A controller that believes link 3 is 30 % heavier no longer tracks exactly."""
    base = shipped(9)
    wrong = dataclasses.replace(
        base, controller_model=PlanarArmModel(masses=[1.0, 1.0, 1.3], plane="vertical")
    )
    exact = run_scenario(base).summary["max_tracking_error_m"]
    off = run_scenario(wrong).summary["max_tracking_error_m"]
    assert exact <= 1e-6 and off > 100 * exact
