"""Every value is checked where it enters the library, in one sentence naming it.

Issue 11: a value Drake would assert on (which ends the whole Python process
with SystemExit, past any ``except Exception``) or that would pass silently
as NaN is refused as a FreeswingError before it reaches Drake. The CLI's
refusals of the same values are in test_cli.py; here are the Python entry
points a Drake user calls directly.
"""

import dataclasses
import time

import numpy as np
import pytest

from freeswing.analysis.certify import check_scenario
from freeswing.diagrams.arm import ArmParameters, preset
from freeswing.diagrams.closed_loop import build_tracking_diagram, simulate
from freeswing.diagrams.scenario import (
    CirclePath,
    GuardSettings,
    InitialState,
    LinePath,
    PlanarArmModel,
    Scenario,
    SimulatorSettings,
    dump_scenario,
    load_scenario,
    with_value,
    with_values,
)
from freeswing.diagrams.tracking import run_tracking
from freeswing.systems.controller import CartesianUnderactuatedController, ControllerConfig
from freeswing.systems.dynamics import FreeswingError
from freeswing.systems.trajectories import CircleSource, StraightLineSource

Q0 = [0.1, 0.5, 0.3]


def line():
    return StraightLineSource(start=[1.5, 0.5], end=[0.5, 1.5], t_final=1.0)


def loop(**kwargs):
    return build_tracking_diagram(preset("I"), line(), **kwargs)


CASES = {
    # Values Drake asserts on (SystemExit) or rejects with its own error.
    "simulate t_final -1": (lambda: simulate(loop(), Q0, -1), "t_final must be a positive"),
    "simulate t_final nan": (lambda: simulate(loop(), Q0, np.nan), "t_final must be a positive"),
    "simulate accuracy -1": (
        lambda: simulate(loop(), Q0, 1.0, accuracy=-1),
        "accuracy must be a positive number, got -1",
    ),
    "simulate integrator": (
        lambda: simulate(loop(), Q0, 1.0, integrator="rk45"),
        "integrator must be one of .*got 'rk45'",
    ),
    "log period -1": (lambda: loop(log_period=-1), "log_period must be a finite number >= 0"),
    "log period nan": (lambda: loop(log_period=np.nan), "log_period must be a finite number"),
    "log period text": (lambda: loop(log_period="fast"), "log_period must be a number"),
    # Non-finite states and paths, which would run on as NaN.
    "q0 nan": (lambda: simulate(loop(), [np.nan, 0.5, 0.3], 1.0), r"q0 must be 3 finite"),
    "q0 short": (lambda: simulate(loop(), [0.1, 0.5], 1.0), r"q0 must be 3 finite"),
    "v0 inf": (lambda: simulate(loop(), Q0, 1.0, v0=[0, np.inf, 0]), r"v0 must be 3 finite"),
    "line start nan": (
        lambda: StraightLineSource(start=[np.nan, 0.5], end=[0.5, 1.5], t_final=1.0),
        "start must be finite",
    ),
    "line t_final -1": (
        lambda: StraightLineSource(start=[1.5, 0.5], end=[0.5, 1.5], t_final=-1.0),
        "t_final must be a positive",
    ),
    "circle radius inf": (
        lambda: CircleSource(center=[0.0, 0.0], radius=np.inf, t_final=1.0),
        "radius",
    ),
    # Gains, damping and thresholds.
    "kp nan": (lambda: loop(kp=np.nan), r"kp must be positive and finite, got \[nan\]"),
    "kp -1": (lambda: loop(kp=-1.0), r"kp must be positive and finite"),
    "kd inf": (lambda: loop(kd=np.inf), r"kd must be positive and finite"),
    "damping overflow": (lambda: loop(damping=1e200), r"damping\*\*2 is finite"),
    "eps -1": (lambda: loop(singularity_threshold=-1), "singularity_threshold must be"),
    "torque limit -1": (lambda: ControllerConfig(torque_limits=[-1.0]), "torque_limits must"),
    "null-space damping nan": (
        lambda: ControllerConfig(null_space_damping=np.nan),
        "null_space_damping",
    ),
    # The arm: a physically meaningful range.
    "length 1e-300": (
        lambda: (
            loop()
            if False
            else build_tracking_diagram(
                ArmParameters(lengths=(1e-300, 1.0, 1.0), masses=(1.0, 1.0, 1.0)), line()
            )
        ),
        r"length of link 1 must lie within 0.0001..10000 m, got 1e-300 m",
    ),
    "scenario length 1e300": (
        lambda: PlanarArmModel(lengths=[1e300, 1.0, 1.0]),
        "length of link 1 must lie within",
    ),
    "scenario mass 1e-300": (
        lambda: PlanarArmModel(masses=[1e-300, 1.0, 1.0]),
        r"mass of link 1 must lie within 1e-06..1e\+06 kg",
    ),
    "scenario mass nan": (lambda: PlanarArmModel(masses=[np.nan, 1, 1]), "mass of link 1"),
    # The scenario's other sections.
    "accuracy -1": (lambda: SimulatorSettings(accuracy=-1), "simulator.accuracy must be positive"),
    "accuracy 1": (lambda: SimulatorSettings(accuracy=1.0), "simulator.accuracy must be below 1"),
    "max step 0": (lambda: SimulatorSettings(max_step_size=0), "max_step_size must be positive"),
    "log period scenario": (
        lambda: SimulatorSettings(log_period=-1),
        "simulator.log_period must be >= 0, got -1",
    ),
    "scheme": (lambda: SimulatorSettings(integration_scheme="rk45"), "integration_scheme must"),
    "budget nan": (lambda: SimulatorSettings(max_wall_seconds=np.nan), "max_wall_seconds"),
    "t_final -1": (lambda: LinePath(t_final=-1), "path.t_final must be positive, got -1"),
    "radius 0": (lambda: CirclePath(radius=0.0), "path.radius must be positive"),
    "hold nan": (lambda: Scenario(hold_time=np.nan), "hold_time must be a finite number"),
    "initial q0 inf": (lambda: InitialState(q0=[np.inf, 0, 0]), r"initial.q0\[0\] must be"),
    "guard -1": (lambda: GuardSettings(max_abs_torque_Nm=-1), "guard.max_abs_torque_Nm must"),
    "guard inf": (
        lambda: GuardSettings(max_abs_joint_rate_rad_per_s=np.inf),
        "guard.max_abs_joint_rate_rad_per_s must be a finite",
    ),
    "not a scenario": (lambda: run_tracking(scenario="figure7.yaml"), "needs a Scenario"),
    "guard relative 1": (lambda: GuardSettings(relative_measure=1.0), "must be below 1"),
    # Wrong types (the review's raw AttributeError / TypeError / ValueError).
    "model a string": (lambda: Scenario(model="arm"), "model must be a PlanarArmModel or"),
    "path a number": (lambda: Scenario(path=5), "path must be a LinePath or"),
    "hold a string": (lambda: Scenario(hold_time="3"), "hold_time must be a number, got '3'"),
    "lengths None": (lambda: PlanarArmModel(lengths=None), "model.lengths must be a list"),
    "passive a string": (
        lambda: PlanarArmModel(passive_joints="3"),
        "model.passive_joints must be a list",
    ),
    "q0 a string": (lambda: InitialState(q0="abc"), "initial.q0 must be a list of numbers"),
    "certificate": (
        lambda: run_tracking(scenario=Scenario(), certificate="yes"),
        "certificate must be what freeswing.analysis.certify returns",
    ),
    "kp text": (lambda: loop(kp="abc"), "kp and kd must be numbers, got 'abc'"),
    "simulate q0 text": (
        lambda: simulate(loop(), "abc", 1.0),
        "q0 and v0 must be lists of numbers",
    ),
    "controller plant": (
        lambda: CartesianUnderactuatedController(None, None),
        "plant must be a MultibodyPlant, got NoneType",
    ),
    "simulate t_final text": (lambda: simulate(loop(), Q0, "5"), "t_final must be a number"),
    "simulate t_final True": (lambda: simulate(loop(), Q0, True), "t_final must be a number"),
    "simulate accuracy text": (
        lambda: simulate(loop(), Q0, 1.0, accuracy="high"),
        "accuracy must be a number, got 'high'",
    ),
    "simulate budget nan": (
        lambda: simulate(loop(), Q0, 1.0, max_wall_seconds=np.nan),
        "max_wall_seconds must be a finite number >= 0, got nan",
    ),
    "simulate budget -1": (
        lambda: simulate(loop(), Q0, 1.0, max_wall_seconds=-1),
        "max_wall_seconds must be a finite number >= 0",
    ),
    "simulate None": (lambda: simulate(None, Q0, 1.0), "simulate needs a TrackingDiagram"),
    "build params None": (
        lambda: build_tracking_diagram(None, line()),
        "params must be ArmParameters",
    ),
    "build source None": (
        lambda: build_tracking_diagram(preset("I"), None),
        "source must be a path source",
    ),
    "line start text": (
        lambda: StraightLineSource(start="ab", end=[1.0, 0.0], t_final=5.0),
        "start must be coordinates",
    ),
    "q0 1e300": (
        lambda: InitialState(q0=[1e300, 0.0, 0.0]),
        r"initial.q0\[0\] must lie within \+-1e\+06",
    ),
    "check None": (lambda: check_scenario(None), "check_scenario needs a Scenario"),
    "check a name": (lambda: check_scenario("figure7"), "check_scenario needs a Scenario"),
    "dump None": (lambda: dump_scenario(None), "dump_scenario needs a Scenario"),
    "with_value key 5": (lambda: with_value(Scenario(), 5, 1.0), "a scenario key is text"),
    "with_values text": (
        lambda: with_values(Scenario(), "hold_time=1"),
        "with_values needs \\(key, value\\) pairs",
    ),
    "with_values 1-tuple": (
        lambda: with_values(Scenario(), [("hold_time",)]),
        "with_values needs \\(key, value\\) pairs",
    ),
    "load None": (lambda: load_scenario(None), "a scenario file is a path, got None"),
    "load /dev/zero": (lambda: load_scenario("/dev/zero"), "is not a regular file"),
    "progress text": (
        lambda: run_tracking(scenario=Scenario(), progress="bar"),
        "progress must be a function",
    ),
    "meshcat text": (
        lambda: run_tracking(scenario=Scenario(), meshcat="mc"),
        "meshcat must be a pydrake Meshcat",
    ),
    "line t_final text": (
        lambda: StraightLineSource(start=[1.5, 0.5], end=[0.5, 1.5], t_final="5"),
        "t_final must be a number of seconds, got '5'",
    ),
}


@pytest.mark.parametrize("name", list(CASES))
def test_a_bad_value_is_one_freeswing_error_naming_it(name):
    make, sentence = CASES[name]
    # pytest.raises(FreeswingError) lets SystemExit and any other error through: they fail.
    with pytest.raises(FreeswingError, match=sentence) as caught:
        make()
    text = str(caught.value)
    assert "\n" not in text and len(text) < 400, text


def test_a_runaway_state_is_named_not_silent():
    """A start at 1e5 rad/s: the default rate bound stops the run at t = 0. At 1e308 rad/s
    the torque overflows; the controller refuses it instead of passing NaN on to the plant."""
    fast = Scenario(initial=InitialState(q0=[0.1, 0.5, 0.3], v0=[0.0, 1e5, 0.0]), certify="skip")
    guarded = run_tracking(scenario=fast)
    assert guarded.outcome == "limit"
    assert guarded.stop["criterion"] == "guard.max_abs_joint_rate_rad_per_s"
    assert guarded.stop["time_s"] == 0.0 and guarded.stop["value"] == 1e5
    assert "a joint rate of 1e+05 rad/s exceeds 1000 rad/s" in guarded.message
    overflow = dataclasses.replace(fast, initial=InitialState(q0=Q0, v0=[0.0, 1e308, 0.0]))
    with np.errstate(over="ignore", invalid="ignore"):
        # Not one sample can be taken (the loggers' first sample needs the torque): refused.
        with pytest.raises(FreeswingError, match="cannot start: .*actuation overflowed at t = 0"):
            run_tracking(scenario=overflow)


def test_simulate_has_a_wall_clock_budget():
    """closed_loop.simulate of 1e12 s: the review's unbounded API run, now one sentence."""
    from freeswing.diagrams.arm import hanging_configuration

    params = preset("I")
    source = StraightLineSource(start=[0.5, -0.5], end=[-0.5, 0.5], t_final=5.0)
    q0 = hanging_configuration(params, np.array([0.5, -0.5]), passive_angle=np.radians(-90))
    start = time.perf_counter()
    with pytest.raises(FreeswingError, match=r"overran its wall-clock budget of 0.5 s at t = "):
        simulate(build_tracking_diagram(params, source), q0, 1e12, max_wall_seconds=0.5)
    assert time.perf_counter() - start < 30


def test_inverse_kinematics_finds_a_start_a_straight_seed_misses():
    """Four links with one passive: from q = 0 (straight, singular) the solver stalls 2.5 m
    away; the restarts reach the paper's start point, which is well inside the reach."""
    from freeswing.diagrams.initial import ik_configuration
    from freeswing.diagrams.models import make_model_plant

    model = PlanarArmModel(lengths=[0.75] * 4, masses=[1.0] * 4)
    handles = make_model_plant(model)
    target = np.array([0.5, -0.5])
    with pytest.raises(FreeswingError, match="out of reach"):
        ik_configuration(handles.plant, handles.end_effector, target, restarts=0)
    q = ik_configuration(handles.plant, handles.end_effector, target)
    # Independently: the planar chain's forward kinematics.
    angles = np.cumsum(q)
    tip = 0.75 * np.array([np.cos(angles).sum(), np.sin(angles).sum()])
    np.testing.assert_allclose(tip, target, atol=1e-6)
