"""Theorem 1 end to end: the simulated Cartesian error solves eq. (17) exactly."""

import numpy as np
import pytest

from freeswing.diagrams.arm import hanging_configuration, preset
from freeswing.diagrams.closed_loop import build_tracking_diagram, simulate
from freeswing.diagrams.tracking import tip_positions as tip_path
from freeswing.systems.trajectories import paper_circle, paper_line


def exact_error(t, e0, e0_dot, kp, kd):
    """Solution of e'' + kd e' + kp e = 0 (one axis), any damping ratio."""
    disc = kd**2 - 4 * kp
    if abs(disc) < 1e-12:  # critically damped
        w = kd / 2
        return (e0 + (e0_dot + w * e0) * t) * np.exp(-w * t)
    if disc < 0:  # under-damped
        sigma, wd = kd / 2, np.sqrt(-disc) / 2
        return np.exp(-sigma * t) * (
            e0 * np.cos(wd * t) + (e0_dot + sigma * e0) / wd * np.sin(wd * t)
        )
    r1, r2 = (-kd + np.sqrt(disc)) / 2, (-kd - np.sqrt(disc)) / 2
    c2 = (e0_dot - r1 * e0) / (r2 - r1)
    return (e0 - c2) * np.exp(r1 * t) + c2 * np.exp(r2 * t)


@pytest.mark.parametrize(
    "plane, path, kp, kd",
    [
        ("vertical", paper_line, [1000.0, 1000.0], [2 * np.sqrt(1000.0)] * 2),  # paper
        ("horizontal", paper_circle, [400.0, 900.0], [10.0, 80.0]),  # under/over-damped
    ],
)
def test_error_follows_the_exact_solution(plane, path, kp, kd):
    params = preset("I", passive=3, plane=plane)
    source = path()
    offset = np.array([0.06, -0.04])  # e(0) != 0, e_dot(0) = 0
    q0 = hanging_configuration(params, source.start_point() + offset)
    tracking = build_tracking_diagram(params, source, kp=kp, kd=kd)
    log = simulate(tracking, q0, 1.5, accuracy=1e-8)
    tip = tip_path(tracking.plant, tracking.arm.end_effector, log.q)
    e = tip - log.desired[:, :2]
    np.testing.assert_allclose(e[0], offset, atol=1e-12)
    for axis in range(2):
        expected = exact_error(log.times, offset[axis], 0.0, kp[axis], kd[axis])
        np.testing.assert_allclose(e[:, axis], expected, rtol=0, atol=1e-6)
    # The error really decays (the check is not vacuous).
    assert np.abs(e[-1]).max() < 1e-3 * np.abs(offset).max()


def test_simulate_refuses_a_bad_initial_state():
    from freeswing.systems.dynamics import FreeswingError

    params = preset("I")
    tracking = build_tracking_diagram(params, paper_line())
    with pytest.raises(FreeswingError, match=r"q0 must be 3 finite numbers, got \[0.0, nan, 1.0\]"):
        simulate(tracking, [0.0, np.nan, 1.0], 1.0)
    with pytest.raises(FreeswingError, match="v0 must be 3 finite numbers"):
        simulate(tracking, [0.0, 1.0, 1.0], 1.0, v0=[0.0, 0.0])
