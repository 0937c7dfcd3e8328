"""What the paper's figures leave out, checked against independent computations.

The error dynamics from an initial offset against the exact solution of
e'' + 2 w e' + w^2 e = 0; the configuration a run stops at is re-evaluated and
found singular; the damped law's torques stay within their limit; the hold
after the path is periodic.
"""

import dataclasses

import numpy as np
import pytest

from freeswing.diagrams.models import make_model_plant
from freeswing.diagrams.scenario import (
    CirclePath,
    GuardSettings,
    Scenario,
    shipped_scenario,
    with_value,
)
from freeswing.runner import run as run_scenario
from freeswing.systems.controller import ControllerConfig
from freeswing.systems.dynamics import calc_decoupling_terms


def test_the_error_from_an_initial_offset_is_the_exact_critically_damped_solution():
    base = shipped_scenario("figure9")
    scenario = dataclasses.replace(
        with_value(base, "initial.tip_offset", "[0.06, -0.04]"),
        simulator=dataclasses.replace(base.simulator, accuracy=1e-8),
        certify="skip",
    )
    run = run_scenario(scenario)
    assert run.outcome == "completed"
    e = run.tip - run.log.desired[:, :2]
    np.testing.assert_allclose(e[0], [0.06, -0.04], atol=1e-12)
    w = np.sqrt(1000.0)
    t = run.log.times
    exact = ((1 + w * t) * np.exp(-w * t))[:, None] * np.array([0.06, -0.04])
    assert np.abs(e - exact).max() < 1e-8  # measured 1.7e-10 m
    # Within 0.5 s the offset of 7 cm is gone to a micrometre.
    assert np.linalg.norm(e[np.searchsorted(t, 0.5)]) < 1e-5


@pytest.mark.parametrize("radius, t_stop", [(1.2, 1.0), (1.5, 0.8)])
def test_off_the_safe_region_the_run_stops_at_a_truly_singular_configuration(radius, t_stop):
    scenario = Scenario(
        path=CirclePath(radius=radius),
        certify="record",
        # As the figure does: the paper's criterion alone (the default bounds fire first).
        guard=GuardSettings(max_abs_torque_Nm=0.0, max_abs_joint_rate_rad_per_s=0.0),
    )
    run = run_scenario(scenario)
    assert run.outcome == "singularity"
    stop = run.stop
    assert stop["time_s"] == pytest.approx(t_stop, abs=0.1)
    # Re-evaluate the measure at the reported configuration, independently of the run.
    handles = make_model_plant(scenario.model)
    context = handles.plant.CreateDefaultContext()
    handles.plant.SetPositions(context, stop["q"])
    measure = calc_decoupling_terms(handles.plant, context, handles.end_effector).measure
    assert measure <= 1e-7 * (1 + 1e-6)
    assert measure == pytest.approx(stop["singularity_measure"], rel=1e-6)
    # Case 1 (thin rods, joint 3 passive) is singular exactly where sin q2 = 0.
    assert abs(np.sin(stop["q"][1])) < 1e-3


def test_the_damped_law_with_limited_torques_completes_bounded_but_loses_the_path():
    scenario = Scenario(
        path=CirclePath(radius=1.2),
        controller=ControllerConfig(damping=0.1, torque_limits=[50.0]),
        certify="record",
    )
    run = run_scenario(scenario)
    assert run.log.times[-1] == pytest.approx(5.0)
    assert np.abs(run.log.actuation).max() <= 50.0 + 1e-9
    assert run.summary["max_abs_torque_Nm"] <= 50.0 + 1e-9
    assert run.outcome == "tracking_lost" and run.summary["max_tracking_error_m"] > 1.0
    assert run.summary["damped_log_samples"] > 0


def test_holding_the_tip_after_the_line_keeps_the_arm_moving_periodically():
    base = shipped_scenario("figure7")
    run = run_scenario(with_value(base, "hold_time", "20"))
    hold = run.summary["hold"]
    tracked_peak = np.abs(run.log.actuation[run.log.times <= 5.0]).max()
    # Measured: 22.5 N m while holding against 3.9 N m while tracking, period 2.74 s.
    assert hold["peak_abs_torque_Nm"] > 4 * tracked_peak
    assert hold["period_s"] == pytest.approx(2.744, abs=1e-3)
    assert hold["peak_torque_growth"] == pytest.approx(1.0, abs=0.02)
    # The tip stays put: the motion is all internal.
    held = run.log.times > 5.0
    assert np.abs(run.tip[held] - run.log.desired[held, :2]).max() < 1e-6
    # Kinetic energy, recomputed here from the log with the plant's mass matrix.
    handles = make_model_plant(base.model)
    context = handles.plant.CreateDefaultContext()
    k = int(np.argmax(held))
    handles.plant.SetPositions(context, run.log.q[k])
    energy = 0.5 * run.log.v[k] @ handles.plant.CalcMassMatrix(context) @ run.log.v[k]
    assert energy <= hold["kinetic_energy_max_J"] + 1e-12
