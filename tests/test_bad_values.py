"""Every value is checked where it enters the library, in one sentence naming it.

A value Drake would assert on (which ends the whole Python process
with SystemExit, past any ``except Exception``) or that would pass silently
as NaN is refused as a FreeswingError before it reaches Drake. The CLI's
refusals of the same values are in test_cli.py; here are the Python entry
points a Drake user calls directly.
"""

import dataclasses
import time

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from freeswing.analysis.certify import check_scenario
from freeswing.diagrams.arm import ArmParameters, make_arm_plant, preset
from freeswing.diagrams.closed_loop import add_closed_loop
from freeswing.diagrams.scenario import (
    CirclePath,
    GuardSettings,
    InitialState,
    LinePath,
    ModelFile,
    PlanarArmModel,
    Scenario,
    SimulatorSettings,
    WaypointsPath,
    dump_scenario,
    load_scenario,
    with_value,
    with_values,
)
from freeswing.diagrams.stepping import set_initial_state
from freeswing.runner import run
from freeswing.systems.controller import CartesianUnderactuatedController, ControllerConfig
from freeswing.systems.dynamics import FreeswingError
from freeswing.systems.trajectories import CircleSource, StraightLineSource

Q0 = [0.1, 0.5, 0.3]


def set_state(q0, v0=None):
    plant, _ = make_arm_plant(preset("I"))
    set_initial_state(plant, plant.CreateDefaultContext(), q0, v0)


CASES = {
    # Values Drake asserts on (SystemExit) or rejects with its own error.
    "path t_final nan": (lambda: LinePath(t_final=np.nan), "path.t_final must be a finite"),
    "log period nan": (
        lambda: SimulatorSettings(log_period=np.nan),
        "simulator.log_period must be a finite number",
    ),
    "log period text": (
        lambda: SimulatorSettings(log_period="fast"),
        "simulator.log_period must be a number",
    ),
    # Non-finite states and paths, which would run on as NaN.
    "state q0 nan": (lambda: set_state([np.nan, 0.5, 0.3]), r"q0 must be finite numbers"),
    "state q0 short": (
        lambda: set_state([0.1, 0.5]),
        r"q0 must be 3 finite numbers, got \[0.1, 0.5\]",
    ),
    "state v0 inf": (lambda: set_state(Q0, [0, np.inf, 0]), r"v0 must be finite numbers"),
    "initial v0 inf": (lambda: InitialState(v0=[0, np.inf, 0]), r"initial.v0\[1\] must be a"),
    "q0 short": (
        lambda: run(Scenario(initial=InitialState(q0=[0.1, 0.5]), certify="skip")),
        "initial.q0 needs 3 joint positions, got 2",
    ),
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
    "kp nan": (
        lambda: ControllerConfig(kp=np.nan),
        r"kp must be positive and finite, got nan",
    ),
    "kp -1": (lambda: ControllerConfig(kp=-1.0), r"kp must be positive and finite"),
    "kd inf": (lambda: ControllerConfig(kd=[np.inf]), r"kd must be positive and finite"),
    "damping overflow": (lambda: ControllerConfig(damping=1e200), r"damping\*\*2 is finite"),
    "eps -1": (
        lambda: ControllerConfig(singularity_threshold=-1),
        "singularity_threshold must be",
    ),
    "torque limit -1": (lambda: ControllerConfig(torque_limits=[-1.0]), "torque_limits must"),
    "null-space damping nan": (
        lambda: ControllerConfig(null_space_damping=np.nan),
        "null_space_damping",
    ),
    # The arm: a physically meaningful range.
    "length 1e-300": (
        lambda: ArmParameters(lengths=(1e-300, 1.0, 1.0), masses=(1.0, 1.0, 1.0)),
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
    "not a scenario": (lambda: run("figure7.yaml"), "scenario must be a Scenario, got '"),
    "build not a scenario": (
        lambda: add_closed_loop(DiagramBuilder(), None),
        "scenario must be a Scenario, got None",
    ),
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
    "cache": (lambda: run(Scenario(), cache="yes"), "cache must be a RegionCache"),
    "kp text": (lambda: ControllerConfig(kp="abc"), "kp must be numbers, got 'abc'"),
    "state q0 text": (lambda: set_state("abc"), "q0 must be finite numbers"),
    "controller plant": (
        lambda: CartesianUnderactuatedController(None, None),
        "plant must be a finalized MultibodyPlant, got None",
    ),
    "path t_final text": (lambda: LinePath(t_final="5"), "path.t_final must be a number"),
    "path t_final 1e308": (lambda: LinePath(t_final=1e308), "path.t_final must lie within"),
    "path t_final 5e-324": (lambda: LinePath(t_final=5e-324), "path.t_final must lie within"),
    "hold 1e308": (lambda: Scenario(hold_time=1e308), r"hold_time must lie within 0..1e\+09 s"),
    "source t_final 1e308": (
        lambda: StraightLineSource(start=[0.0], end=[1.0], t_final=1e308),
        "t_final must lie within 1e-06..1e\\+12 s",
    ),
    "path t_final True": (lambda: LinePath(t_final=True), "path.t_final must be a number"),
    "accuracy text": (
        lambda: SimulatorSettings(accuracy="high"),
        "simulator.accuracy must be a number, got 'high'",
    ),
    "budget -1": (
        lambda: SimulatorSettings(max_wall_seconds=-1),
        "simulator.max_wall_seconds must be >= 0",
    ),
    "run None": (lambda: run(None), "scenario must be a Scenario, got None"),
    "passive 2.7": (
        lambda: PlanarArmModel(passive_joints=[2.7]),
        r"model.passive_joints must be a list of whole numbers, got \[2.7\]",
    ),
    "passive True": (
        lambda: PlanarArmModel(passive_joints=[True]),
        r"model.passive_joints must be a list of whole numbers, got \[True\]",
    ),
    "damping two of three": (
        lambda: PlanarArmModel(damping=[0.1, 0.2]),
        r"joint damping must be one number or 3 \(one per joint\), got \[0.1, 0.2\]",
    ),
    "error control 'no'": (
        lambda: SimulatorSettings(use_error_control="no"),
        "simulator.use_error_control must be true or false, got 'no'",
    ),
    "model file 5": (
        lambda: ModelFile(file=5, end_effector_frame="tip"),
        "model.file must be a string, got 5",
    ),
    "waypoints None": (lambda: WaypointsPath(points=None), "path.points must be a list"),
    "line start text": (
        lambda: StraightLineSource(start="ab", end=[1.0, 0.0], t_final=5.0),
        "start must be finite numbers",
    ),
    "q0 1e300": (
        lambda: InitialState(q0=[1e300, 0.0, 0.0]),
        r"initial.q0\[0\] must lie within \+-1e\+06",
    ),
    "check None": (
        lambda: check_scenario(None),
        "check_scenario\\(\\): scenario must be a Scenario",
    ),
    "check a name": (
        lambda: check_scenario("figure7"),
        "check_scenario\\(\\): scenario must be a Scenario",
    ),
    "dump None": (lambda: dump_scenario(None), "dump_scenario\\(\\): scenario must be a Scenario"),
    "with_value key 5": (lambda: with_value(Scenario(), 5, 1.0), "key must be a string, got 5"),
    "with_values text": (
        lambda: with_values(Scenario(), "hold_time=1"),
        "with_values needs \\(key, value\\) pairs",
    ),
    "with_values 1-tuple": (
        lambda: with_values(Scenario(), [("hold_time",)]),
        "with_values needs \\(key, value\\) pairs",
    ),
    "load None": (lambda: load_scenario(None), "filename must be a string or a path, got None"),
    "load /dev/zero": (lambda: load_scenario("/dev/zero"), "is not a regular file"),
    "progress text": (
        lambda: run(Scenario(), progress="bar"),
        "progress must be a function",
    ),
    "meshcat text": (
        lambda: run(Scenario(), meshcat="mc"),
        "meshcat must be a pydrake Meshcat",
    ),
    "line t_final text": (
        lambda: StraightLineSource(start=[1.5, 0.5], end=[0.5, 1.5], t_final="5"),
        "t_final must be a finite number, got '5'",
    ),
}


def _figure9_frames():
    """The end-effector frames of two separately built figure9 loops (two plants)."""
    from freeswing.diagrams.scenario import shipped_scenario

    frames = []
    for _ in range(2):
        loop = add_closed_loop(DiagramBuilder(), shipped_scenario("figure9"))
        frames.append((loop.plant, loop.model.end_effector.frame))
    return frames


def _fault(brake):
    from freeswing.systems.faults import ActuatorFault

    (plant, _), _ = _figure9_frames()
    return ActuatorFault(plant, "motor1", 1.0, brake=brake)


def _end_effector(**kwargs):
    from freeswing.systems.controller import EndEffector

    (_, frame), _ = _figure9_frames()
    return EndEffector(**{"frame": frame, "p_FE": [0, 0, 0], **kwargs})


def _controller_of_another_plant():
    from freeswing.systems.controller import EndEffector

    (plant, _), (_, other_frame) = _figure9_frames()
    return CartesianUnderactuatedController(plant, EndEffector(other_frame, [0, 0, 0]))


# The systems' constructors: a type or a range is refused before Drake sees it.
CASES |= {
    "EndEffector frame None": (
        lambda: _end_effector(frame=None),
        "the end effector's frame must be a pydrake Frame of the plant, got NoneType",
    ),
    "EndEffector axes floats": (lambda: _end_effector(axes=(0.7, 1.2)), "got \\(0.7, 1.2\\)"),
    "EndEffector axes int-valued floats": (lambda: _end_effector(axes=(0.0, 1.0)), "axes must"),
    "EndEffector axes bool": (lambda: _end_effector(axes=(True,)), "got \\(True,\\)"),
    "EndEffector axes letters": (lambda: _end_effector(axes="xw"), "got 'xw'"),
    "EndEffector point None": (
        lambda: _end_effector(p_FE=None),
        "3 finite numbers within \\+-1e\\+06 m, got None",
    ),
    "ActuatorFault brake text": (lambda: _fault("x"), "brake must be a BrakeGains or None"),
    "controller, frame of another plant": (
        _controller_of_another_plant,
        "the end effector's frame 'link3' belongs to another plant",
    ),
}


# Every scenario type's fields against their annotations: a bool is not a number, text is
# not a number, a float is not a joint number, a list is not a mapping.
_FILE = {"file": "arm.urdf", "end_effector_frame": "tip"}
CASES |= {
    "lengths a dict": (
        lambda: PlanarArmModel(lengths={1: 1, 2: 1, 3: 1}),
        "model.lengths must be a list of numbers, got \\{1: 1",
    ),
    "lengths a set": (lambda: PlanarArmModel(lengths={1.0, 2.0}), "model.lengths must be a list"),
    "lengths bools": (lambda: PlanarArmModel(lengths=[True] * 3), "model.lengths must be a list"),
    "passive joint text": (
        lambda: PlanarArmModel(passive_joints=["3"]),
        "model.passive_joints must be a list of whole numbers",
    ),
    "damping True": (lambda: PlanarArmModel(damping=True), "joint damping must be a number"),
    "damping text": (lambda: PlanarArmModel(damping="0.1"), "joint damping must be a number"),
    "frame a number": (
        lambda: ModelFile(file="arm.urdf", end_effector_frame=5),
        "model.end_effector_frame must be a string, got 5",
    ),
    "base frame a number": (
        lambda: ModelFile(**_FILE, base_frame=5),
        "model.base_frame must be a string",
    ),
    "axes a list": (lambda: ModelFile(**_FILE, axes=["x", "y"]), "model.axes must be a string"),
    "mass_scale a list": (lambda: ModelFile(**_FILE, mass_scale=[2]), "model.mass_scale must be"),
    "locked_joints a list": (
        lambda: ModelFile(**_FILE, locked_joints=[("a", 1)]),
        "model.locked_joints must be",
    ),
    "package_map text": (lambda: ModelFile(**_FILE, package_map="drake"), "model.package_map"),
    "package_map a number": (
        lambda: ModelFile(**_FILE, package_map={"p": 5}),
        "model.package_map must be",
    ),
    "passive joints a name": (
        lambda: ModelFile(**_FILE, passive_joints="shoulder"),
        "model.passive_joints must be a list of strings, got 'shoulder'",
    ),
    "passive joints numbers": (
        lambda: ModelFile(**_FILE, passive_joints=[1, 2]),
        "model.passive_joints must be a list of strings",
    ),
    "kp True": (lambda: ControllerConfig(kp=True), "kp must be numbers, got True"),
    "kp text number": (lambda: ControllerConfig(kp="1000"), "kp must be numbers, got '1000'"),
    "kp a matrix": (lambda: ControllerConfig(kp=[[1, 2], [3, 4]]), "kp must be numbers"),
    "period True": (lambda: ControllerConfig(period=True), "period must be a number, got True"),
    "period text": (lambda: ControllerConfig(period="0.001"), "period must be a number"),
    "damping (controller) True": (
        lambda: ControllerConfig(damping=True),
        "damping must be a number, got True",
    ),
    "posture bools": (
        lambda: ControllerConfig(posture=[True, False, True]),
        "posture must be numbers",
    ),
    "hold_time True": (lambda: Scenario(hold_time=True), "hold_time must be a number, got True"),
    "seed a float": (
        lambda: dataclasses.replace(Scenario().sensing, seed=1.5),
        "sensing.seed must be a whole number, got 1.5",
    ),
}


def _systems_cases():
    from freeswing.systems.faults import ActuatorFault, BrakeGains, MomentumObserver
    from freeswing.systems.sampling import SampleAndHold
    from freeswing.systems.sensing import JointStateSensor

    (plant, _), _ = _figure9_frames()
    return {
        "failure time True": (
            lambda: ActuatorFault(plant, "motor1", True),
            "t_fail must be a finite number, got True",
        ),
        "failure time text": (
            lambda: ActuatorFault(plant, "motor1", "1.0"),
            "t_fail must be a finite number, got '1.0'",
        ),
        "brake stiffness text": (
            lambda: BrakeGains(stiffness="1e4"),
            "the brake stiffness must be positive and finite, got '1e4'",
        ),
        "observer gain True": (
            lambda: MomentumObserver(plant, True),
            "gain must be a finite number, got True",
        ),
        "hold period True": (
            lambda: SampleAndHold(True, {"a": 1}),
            "period must be a finite number, got True",
        ),
        "hold size 0": (lambda: SampleAndHold(1e-3, {"a": 0}), "must be at least 1, got 0"),
        "hold size -1": (lambda: SampleAndHold(1e-3, {"a": -1}), "must be at least 1, got -1"),
        "hold size 2.7": (
            lambda: SampleAndHold(1e-3, {"a": 2.7}),
            "mapping of strings to whole numbers, got",
        ),
        "hold size True": (
            lambda: SampleAndHold(1e-3, {"a": True}),
            "mapping of strings to whole numbers, got",
        ),
        "hold name 5": (
            lambda: SampleAndHold(1e-3, {5: 3}),
            "whole numbers, got {5: 3}",
        ),
        "hold sizes text": (
            lambda: SampleAndHold(1e-3, "ab"),
            "whole numbers, got 'ab'",
        ),
        "sensor period True": (
            lambda: JointStateSensor(plant, True),
            "period must be a finite number, got True",
        ),
    }


@pytest.mark.parametrize(
    "name",
    [
        "failure time True",
        "failure time text",
        "brake stiffness text",
        "observer gain True",
        "hold period True",
        "hold size 0",
        "hold size -1",
        "hold size 2.7",
        "hold size True",
        "hold name 5",
        "hold sizes text",
        "sensor period True",
    ],
)
def test_a_system_refuses_a_bad_argument_in_one_sentence(name):
    make, sentence = _systems_cases()[name]
    with pytest.raises(FreeswingError, match=sentence) as caught:
        make()
    assert "\n" not in str(caught.value)


def test_axes_may_be_letters_or_integers():
    assert _end_effector(axes="xz").axes == (0, 2)
    assert _end_effector(axes=np.array([1, 2])).axes == (1, 2)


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
    guarded = run(fast)
    assert guarded.outcome == "limit"
    assert guarded.stop["criterion"] == "guard.max_abs_joint_rate_rad_per_s"
    assert guarded.stop["time_s"] == 0.0 and guarded.stop["value"] == 1e5
    assert "a joint rate of 1e+05 rad/s exceeds 1000 rad/s" in guarded.message
    # 1e308 rad/s overflowed the torque before the first sample; a start is now at most
    # 1e6 rad/s, refused where it enters (the controller's own overflow sentence is
    # tested in test_pass11 on a state set by hand).
    with pytest.raises(FreeswingError, match=r"initial.v0\[1\] must lie within \+-1e\+06"):
        InitialState(q0=Q0, v0=[0.0, 1e308, 0.0])


def test_a_run_has_a_wall_clock_budget():
    """A path of 1e9 s: the review's unbounded API run ends named within its budget."""
    endless = Scenario(
        path=LinePath(t_final=1e9),
        simulator=SimulatorSettings(max_wall_seconds=0.5),
        certify="skip",
    )
    start = time.perf_counter()
    result = run(endless)
    assert result.outcome == "limit"
    assert result.stop["criterion"] == "simulator.max_wall_seconds"
    assert "wall-clock budget at t = " in result.message
    assert "the run overran its 0.5 s" in result.message
    assert 0 < result.stop["time_s"] < 1e9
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
