"""Theorem 1 end to end: the simulated Cartesian error solves eq. (17) exactly."""

import numpy as np
import pytest

from freeswing.diagrams.arm import make_arm_plant, preset
from freeswing.diagrams.scenario import (
    CirclePath,
    InitialState,
    LinePath,
    PlanarArmModel,
    Scenario,
    SimulatorSettings,
)
from freeswing.diagrams.stepping import set_initial_state
from freeswing.runner import run
from freeswing.systems.controller import ControllerConfig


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
        ("vertical", LinePath(), [1000.0, 1000.0], [2 * np.sqrt(1000.0)] * 2),  # paper
        ("horizontal", CirclePath(), [400.0, 900.0], [10.0, 80.0]),  # under/over-damped
    ],
)
def test_error_follows_the_exact_solution(plane, path, kp, kd):
    offset = np.array([0.06, -0.04])  # e(0) != 0, e_dot(0) = 0
    result = run(
        Scenario(
            model=PlanarArmModel(plane=plane),
            path=path,
            initial=InitialState(tip_offset=offset.tolist()),
            controller=ControllerConfig(kp=kp, kd=kd),
            simulator=SimulatorSettings(accuracy=1e-8),
            certify="skip",
        )
    )
    log = result.log
    e = result.tip - log.desired[:, :2]
    np.testing.assert_allclose(e[0], offset, atol=1e-12)
    for axis in range(2):
        expected = exact_error(log.times, offset[axis], 0.0, kp[axis], kd[axis])
        np.testing.assert_allclose(e[:, axis], expected, rtol=0, atol=1e-6)
    # The error really decays (the check is not vacuous).
    assert np.abs(e[-1]).max() < 1e-3 * np.abs(offset).max()


def test_a_bad_initial_state_is_refused():
    from freeswing.systems.dynamics import FreeswingError

    plant, _ = make_arm_plant(preset("I"))
    context = plant.CreateDefaultContext()
    with pytest.raises(
        FreeswingError, match=r"q0 must be finite numbers .*, got \[0.0, nan, 1.0\]"
    ):
        set_initial_state(plant, context, [0.0, np.nan, 1.0])
    with pytest.raises(FreeswingError, match="v0 must be 3 finite numbers"):
        set_initial_state(plant, context, [0.0, 1.0, 1.0], [0.0, 0.0])
