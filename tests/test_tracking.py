"""The four tracking scenarios of Section 5.2 (Figures 7-10), end to end."""

import numpy as np
import pytest

from freeswing.diagrams.arm import preset
from freeswing.scenarios.track import make_path, run_tracking


@pytest.fixture(scope="module")
def runs():
    return {
        (path, plane): run_tracking(preset("I", 3, plane), make_path(path), name=path)
        for path in ("line", "circle")
        for plane in ("horizontal", "vertical")
    }


@pytest.mark.parametrize("path", ["line", "circle"])
@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
def test_paper_paths_are_tracked(runs, path, plane):
    run = runs[(path, plane)]
    desired = make_path(path).sample(run.log.times)[0]
    # The tip (from the plant's kinematics) against the path evaluated anew.
    error = np.linalg.norm(run.tip - desired, axis=1)
    assert error.max() <= 1e-6
    assert run.summary["max_tracking_error_m"] == pytest.approx(error.max())
    assert run.log.times[-1] == pytest.approx(5.0)
    np.testing.assert_allclose(run.tip[-1], desired[-1], atol=1e-6)
    # Nothing singular on the way, and the passive joint really swings.
    assert run.log.measure.min() > 1e-3
    assert np.ptp(run.log.q[:, 2]) > 0.5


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


def test_a_singularity_on_the_way_stops_the_run_or_is_damped():
    """Links (1, 0.6, 1): the paper's line crosses the semi-singular band (r >= 0.4)."""
    from freeswing.systems.dynamics import DynamicSingularityError

    params = preset("I", 3, "horizontal", lengths=(1.0, 0.6, 1.0))
    with pytest.raises(DynamicSingularityError) as stopped:
        run_tracking(params, make_path("line"), name="line")
    assert 0.0 < stopped.value.time < 5.0
    assert stopped.value.measure <= 1e-7
    # The configuration it names is singular: links 1 and 2 aligned (sin q2 = 0).
    assert abs(np.sin(stopped.value.q[1])) < 1e-2
    damped = run_tracking(params, make_path("line"), name="line", damping=0.1)
    assert damped.log.times[-1] == pytest.approx(5.0)
    assert damped.summary["damped_log_samples"] > 0
    assert np.all(np.isfinite(damped.log.actuation))
    assert damped.log.measure.min() < 1e-3  # it really went near the singular set
