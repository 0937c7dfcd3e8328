"""The closed loop at a robot's rate: controller.period and sensing in a scenario.

The paper's arm (Table I, vertical plane), short paths: what a sampled scenario builds
and how it runs, against the continuous law and closed forms.
"""

import dataclasses

import numpy as np
import pytest

from freeswing.diagrams.scenario import (
    FailureSpec,
    LinePath,
    PlanarArmModel,
    Scenario,
    SensingSettings,
    SimulatorSettings,
    with_values,
)
from freeswing.runner import run
from freeswing.systems.controller import CartesianUnderactuatedController, ControllerConfig
from freeswing.systems.dynamics import FreeswingError


def line(period=0.0, t_final=2.0, **kwargs):
    """Figure 7's arm and line (horizontal plane), in ``t_final`` seconds."""
    return Scenario(
        name="sampled_line",
        model=PlanarArmModel(plane="horizontal"),
        path=LinePath(t_final=t_final),
        controller=ControllerConfig(period=period),
        certify="skip",
        **kwargs,
    )


def test_sensing_needs_a_sampled_controller():
    with pytest.raises(FreeswingError, match=r"sensing .* set controller.period \(s\)"):
        line(sensing=SensingSettings(velocity_std=[1e-3]))
    with pytest.raises(FreeswingError, match="sensing.velocity_std must be >= 0"):
        SensingSettings(velocity_std=[-1.0])
    with pytest.raises(FreeswingError, match="sensing.seed must be an integer >= 0"):
        SensingSettings(seed=-2)


def test_the_law_runs_once_per_period_and_holds_between(monkeypatch):
    """At 100 Hz over 2 s the law's terms are computed at the 200 ticks (0, 10 ms, ...,
    1.99 s; the run ends at 2 s before the tick there) only, not at the integrator's
    stages; the applied torque is constant between them (logged every 2.5 ms)."""
    calls = []
    original = CartesianUnderactuatedController._calc_terms

    def counted(self, context, *args):
        calls.append(context.get_time())
        return original(self, context, *args)

    monkeypatch.setattr(CartesianUnderactuatedController, "_calc_terms", counted)
    scenario = with_values(line(period=0.01), [("simulator.log_period", "0.0025")])
    result = run(scenario)
    assert result.outcome == "completed"
    ticks = np.unique(np.round(calls, 9))
    np.testing.assert_allclose(ticks, np.arange(200) * 0.01, atol=1e-9)
    assert len(calls) <= 200 + 2  # each tick once (the initialization sample at t = 0 too)
    tau, t = result.log.actuation, result.log.times
    for k in range(200):
        inside = (t >= k * 0.01 + 1e-9) & (t < (k + 1) * 0.01 - 1e-9)
        assert inside.sum() >= 3
        np.testing.assert_array_equal(
            tau[inside], np.broadcast_to(tau[inside][0], tau[inside].shape)
        )
    assert result.summary["integrator_steps"] > 200  # the plant is integrated between ticks


def test_a_digital_loop_adds_an_error_of_the_order_of_its_period():
    """The zero-order hold delays the law by half a period on average: on this line the
    error is about proportional to h (measured 2.9e-5, 5.7e-5, 2.6e-4 m at 1 kHz, 500 Hz
    and 100 Hz, against 3e-11 m for the continuous law)."""
    continuous = run(line())
    errors = {h: run(line(period=h)).summary["max_tracking_error_m"] for h in (1e-3, 2e-3, 1e-2)}
    assert continuous.outcome == "completed"
    assert continuous.summary["max_tracking_error_m"] < 1e-9
    for h, error in errors.items():
        assert 5e-3 * h < error < 5e-2 * h, errors  # m per s of period: 0.026-0.029
    assert errors[1e-2] / errors[1e-3] == pytest.approx(10.0, rel=0.2)


def test_noise_is_repeatable_per_seed_and_a_delay_lags_the_tip_by_its_speed_times_h():
    """Noise of 1e-5 rad and 1e-4 rad/s shows as a few 1e-6 m at the tip; a one-sample
    delay makes the law see the tip where it was one period ago, so it runs ahead of the
    path by v h: on the paper's 5 s line (1.414 m, peak speed 1.875 L / T = 0.530 m/s)
    the largest error is 0.530 m/s x 1 ms."""

    def noisy(seed, delay=False, noise=True):
        sensing = SensingSettings(
            position_std=[1e-5] if noise else [],
            velocity_std=[1e-4] if noise else [],
            seed=seed,
            delay=delay,
        )
        return run(line(period=0.001, t_final=5.0, sensing=sensing))

    first, again, other = noisy(1), noisy(1), noisy(2)
    np.testing.assert_array_equal(first.log.q, again.log.q)
    assert np.abs(first.log.q - other.log.q).max() > 0.0
    exact = run(line(period=0.001, t_final=5.0))
    assert exact.summary["max_tracking_error_m"] < first.summary["max_tracking_error_m"] < 2e-5
    delayed = noisy(1, delay=True, noise=False)
    assert delayed.outcome == "completed"
    speed = 1.875 * np.hypot(1.0, 1.0) / 5.0
    assert delayed.summary["max_tracking_error_m"] == pytest.approx(speed * 1e-3, rel=0.03)


def test_the_failure_stage_runs_on_the_controllers_clock():
    """motor3 fails at 0.5 s on the fully actuated arm, 1 kHz loop: the discrete observer
    names it, the law switches at the next tick after the detection, the tip recovers."""
    scenario = Scenario(
        name="sampled_failure",
        model=PlanarArmModel(passive_joints=[], plane="vertical"),
        path=LinePath(t_final=2.0),
        controller=ControllerConfig(null_space_damping=10.0, period=0.001),
        failure=FailureSpec(actuator="motor3", time=0.5),
        simulator=SimulatorSettings(log_period=0.001),
        certify="skip",
    )
    result = run(scenario)
    f = result.summary["failure"]
    assert result.outcome == "completed", result.message
    assert f["detected_actuator"] == "motor3" and f["false_alarm"] is False
    assert 0.5 < f["detection_time_s"] <= 0.51
    # Detected at a tick; the hold takes the new law's torque at the next one.
    assert f["detection_time_s"] == pytest.approx(round(f["detection_time_s"] / 1e-3) * 1e-3)
    assert f["switch_time_s"] == pytest.approx(f["detection_time_s"] + 1e-3)
    later = result.log.times > f["switch_time_s"] + 1e-9
    np.testing.assert_array_equal(result.log.actuation[later, 2], 0.0)
    # Back to the sampled law's own error on this fast line (about 5e-4 m, unfailed).
    assert result.tracking_error[result.log.times > 1.5].max() < 1e-3
    # The observer and the supervisor run at the loop's rate; the continuous run's
    # detection is as prompt.
    continuous = run(
        dataclasses.replace(
            scenario,
            controller=dataclasses.replace(scenario.controller, period=0.0),
            simulator=SimulatorSettings(),
        )
    )
    assert continuous.summary["failure"]["detected_actuator"] == "motor3"
    assert abs(continuous.summary["failure"]["detection_time_s"] - f["detection_time_s"]) <= 0.005
