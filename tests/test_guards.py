"""Runs end with a named criterion on an accepted step, within bounded time; bad values are caught.

Issue 11's classes: the paper's criterion, the scale-aware guards beside it,
non-finite inputs to the controller, and the outcome of each.
"""

import time

import numpy as np
import pytest

from freeswing.diagrams.arm import make_arm_plant, preset
from freeswing.diagrams.models import make_model_plant
from freeswing.diagrams.scenario import CirclePath, GuardSettings, Scenario
from freeswing.diagrams.tracking import run_tracking
from freeswing.systems.controller import CartesianUnderactuatedController, ControllerConfig
from freeswing.systems.dynamics import FreeswingError, calc_decoupling_terms

OFF_REGION = CirclePath(radius=1.2)  # Table I, Case 1: semi-singular, q2 reaches 0 near 1 s


def measure_at(scenario, q):
    handles = make_model_plant(scenario.model)
    context = handles.plant.CreateDefaultContext()
    handles.plant.SetPositions(context, q)
    return calc_decoupling_terms(handles.plant, context, handles.end_effector).measure


@pytest.mark.parametrize(
    "guard, threshold, criterion, outcome",
    [
        (GuardSettings(), 1e-7, "singularity_threshold", "singularity"),
        (GuardSettings(relative_measure=1e-4), 1e-30, "guard.relative_measure", "singularity"),
        (GuardSettings(max_abs_torque_Nm=1e3), 1e-7, "guard.max_abs_torque_Nm", "limit"),
        (
            GuardSettings(max_abs_joint_rate_rad_per_s=20),
            1e-7,
            "guard.max_abs_joint_rate_rad_per_s",
            "limit",
        ),
    ],
)
def test_whichever_criterion_fires_first_is_named_with_an_accepted_step(
    guard, threshold, criterion, outcome
):
    scenario = Scenario(
        path=OFF_REGION,
        controller=ControllerConfig(singularity_threshold=threshold),
        guard=guard,
        certify="skip",
    )
    start = time.perf_counter()
    run = run_tracking(scenario=scenario)
    assert time.perf_counter() - start < 120  # bounded: measured about 1 s
    assert run.outcome == outcome and run.stop["criterion"] == criterion
    stop = run.stop
    if outcome == "limit":  # a bound exceeded
        assert stop["value"] > stop["threshold"]
    else:  # a measure fallen to its threshold
        assert stop["value"] <= stop["threshold"]
    assert f"t = {stop['time_s']:.4f} s" in run.message
    # The configuration is that of an accepted step: re-evaluating the measure there
    # gives what the run reported.
    assert measure_at(scenario, stop["q"]) == pytest.approx(stop["singularity_measure"], rel=1e-9)
    if criterion == "singularity_threshold":
        assert stop["singularity_measure"] <= 1e-7
    assert run.log.times[-1] <= stop["time_s"] + 1e-12


def test_the_controller_refuses_non_finite_inputs_in_one_sentence():
    plant, arm = make_arm_plant(preset("I"))
    controller = CartesianUnderactuatedController(plant, arm.end_effector)
    context = controller.CreateDefaultContext()
    controller.GetInputPort("estimated_state").FixValue(context, [0.1, 0.5, 0.3, 0, 0, 0])
    controller.GetInputPort("desired_state").FixValue(context, [np.nan, 0, 0, 0])
    controller.GetInputPort("desired_acceleration").FixValue(context, [0, 0])
    with pytest.raises(FreeswingError, match="desired_state or desired_acceleration holds a value"):
        controller.GetOutputPort("actuation").Eval(context)
    controller.GetInputPort("estimated_state").FixValue(context, [0.1, np.inf, 0.3, 0, 0, 0])
    with pytest.raises(FreeswingError, match="estimated_state holds a value that is not finite"):
        controller.GetOutputPort("actuation").Eval(context)


def test_a_controller_told_not_to_stop_stays_finite_at_a_singular_state():
    plant, arm = make_arm_plant(preset("I"))
    for stop in (True, False):
        controller = CartesianUnderactuatedController(
            plant, arm.end_effector, ControllerConfig(stop_at_singularity=stop)
        )
        context = controller.CreateDefaultContext()
        controller.GetInputPort("estimated_state").FixValue(context, [0.3, 0.0, 1.0, 0, 0, 0])
        controller.GetInputPort("desired_state").FixValue(context, [1.5, 0.5, 0, 0])
        controller.GetInputPort("desired_acceleration").FixValue(context, [0, 0])
        port = controller.GetOutputPort("actuation")
        if stop:  # q2 = 0: singular for Case 1; the default raises
            from freeswing.systems.dynamics import DynamicSingularityError

            with pytest.raises(DynamicSingularityError):
                port.Eval(context)
        else:
            assert np.all(np.isfinite(port.Eval(context)))


def test_a_run_that_stops_advancing_ends_stalled_in_bounded_time():
    from freeswing.diagrams.scenario import SimulatorSettings

    scenario = Scenario(
        simulator=SimulatorSettings(max_step_size=1e-9, stall_seconds=2.0), certify="skip"
    )
    start = time.perf_counter()
    run = run_tracking(scenario=scenario)
    assert time.perf_counter() - start < 30
    assert run.outcome == "stalled" and run.stop["criterion"] == "simulator.stall_seconds"
    assert run.stop["value"] < 1e-4 and run.stop["time_s"] < 1e-2


def test_case_2_runs_end_named_within_their_budget():
    """Table I with joint 2 passive on the paper's line: the review's hard runs."""
    from freeswing.diagrams.scenario import PlanarArmModel, SimulatorSettings

    def case_2(**controller):
        return Scenario(
            model=PlanarArmModel(passive_joints=[2]),
            controller=ControllerConfig(**controller),
            simulator=SimulatorSettings(max_wall_seconds=5.0),
            certify="skip",
        )

    start = time.perf_counter()
    exact = run_tracking(scenario=case_2())
    assert exact.outcome == "integrator_failure"
    assert 0.0 < exact.stop["time_s"] < 5.0 and len(exact.stop["q"]) == 3
    damped = run_tracking(scenario=case_2(damping=0.1))  # measured: 0.06x real time
    assert damped.outcome == "limit" and damped.stop["criterion"] == "simulator.max_wall_seconds"
    assert time.perf_counter() - start < 60
