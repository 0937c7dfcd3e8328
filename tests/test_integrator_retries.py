"""Drake 1.51 retries a rejected runge_kutta5 step from stale kinematics; a run says so.

IntegratorBase::StepOnceErrorControlledAtMost restores a rejected step's state by
writing through a reference it took before the attempt, without marking the state
changed: the caches that depend on the state alone keep the rejected attempt's
values. runge_kutta5 (and bogacki_shampine3) end an attempt by evaluating the
derivative at its end, so the retry's first stage reads the plant's kinematics of
a state the simulation never reaches; runge_kutta3 ends its attempt by marking the
state changed. The reference here is the same simulation with the Context's caching
disabled (everything computed afresh at every evaluation).
"""

import dataclasses

import numpy as np
from pydrake.systems.analysis import SimulatorConfig
from pydrake.systems.framework import DiagramBuilder

from freeswing.diagrams.arm import hanging_configuration, preset
from freeswing.diagrams.closed_loop import add_closed_loop
from freeswing.diagrams.scenario import shipped_scenario, with_values
from freeswing.diagrams.stepping import new_simulator
from freeswing.runner import run
from freeswing.runner.run import STALE_RETRY_SCHEMES

DURATION = 1.5


def _final_state(config: SimulatorConfig, caching: bool):
    scenario = shipped_scenario("figure9")
    builder = DiagramBuilder()
    loop = add_closed_loop(builder, scenario)
    diagram = builder.Build()
    q0 = hanging_configuration(preset("I", 3, "vertical"), loop.source.start_point())
    simulator = new_simulator(diagram, loop.plant, q0, None, config)
    if not caching:
        simulator.get_mutable_context().DisableCaching()
    simulator.AdvanceTo(DURATION)
    plant_context = loop.plant.GetMyContextFromRoot(simulator.get_context())
    integrator = simulator.get_integrator()
    return (
        loop.plant.GetPositionsAndVelocities(plant_context),
        integrator.get_num_step_shrinkages_from_error_control(),
    )


def test_runge_kutta5_retries_from_stale_values_and_runge_kutta3_does_not():
    rk5 = SimulatorConfig(integration_scheme="runge_kutta5", accuracy=1e-6)
    cached, rejected = _final_state(rk5, caching=True)
    fresh, rejected_fresh = _final_state(rk5, caching=False)
    assert rejected > 0
    # The stale retries are a different, worse simulation: more rejections, other states.
    assert rejected > rejected_fresh
    assert np.abs(cached - fresh).max() > 1e-6
    rk3 = SimulatorConfig(integration_scheme="runge_kutta3", accuracy=1e-6)
    cached, rejected = _final_state(rk3, caching=True)
    fresh, rejected_fresh = _final_state(rk3, caching=False)
    assert rejected > 0 and rejected == rejected_fresh
    np.testing.assert_array_equal(cached, fresh)
    assert "runge_kutta5" in STALE_RETRY_SCHEMES and "runge_kutta3" not in STALE_RETRY_SCHEMES


def test_a_run_counts_its_rejected_steps_and_notes_a_stale_retry():
    scenario = dataclasses.replace(
        shipped_scenario("figure9"),
        path=dataclasses.replace(shipped_scenario("figure9").path, t_final=DURATION),
        certify="skip",
    )
    quiet = run(scenario)  # the defaults: the cap sets every step
    assert quiet.summary["integrator_rejected_steps"] == 0
    assert not any("rejected" in note for note in quiet.summary["notes"])
    loose = run(with_values(scenario, [("simulator.max_step_size", 0.01)]))
    rejected = loose.summary["integrator_rejected_steps"]
    assert rejected > 0
    assert any(
        f"rejected {rejected} steps" in note and "runge_kutta5" in note
        for note in loose.summary["notes"]
    )
