"""Bounds of this session (before and from fresh pass 14): each value past its bound is
one FreeswingError sentence naming it, and the bound itself is still taken."""

import pyarrow.parquet as pq
import pytest
from cli_helpers import freeswing
from refusals import not_refused

from freeswing.diagrams.scenario import FailureSpec, dump_scenario, scenario_from_yaml
from freeswing.systems import BrakeGains
from freeswing.systems.arguments import FreeswingError

HUGE = 1e300


def test_failure_and_brake_values_past_their_bounds_are_one_sentence():
    cases = {
        f"failure {key}": (
            lambda key=key: FailureSpec(actuator="motor1", **{key: HUGE}),
            rf"^failure\.{key} must be at most {bound}{unit}, got 1e\+300$",
        )
        for key, bound, unit in (
            ("time", r"1e\+09", " s"),
            ("told_delay", r"1e\+09", " s"),
            ("threshold", r"1e\+12", " N m"),
            ("brake_stiffness", r"1e\+12", " N m/rad"),
            ("brake_damping", r"1e\+12", " N m s/rad"),
            ("threshold_rating_fraction", r"1e\+06", ""),
            ("threshold_load_fraction", r"1e\+06", ""),
            ("threshold_noise_sigmas", r"1e\+06", ""),
        )
    }
    cases["brake stiffness"] = (
        lambda: BrakeGains(stiffness=HUGE),
        r"^BrakeGains\(\): the brake stiffness must be at most 1e\+12, got 1e\+300$",
    )
    cases["brake damping"] = (
        lambda: BrakeGains(damping=HUGE),
        r"^BrakeGains\(\): the brake damping must be at most 1e\+12, got 1e\+300$",
    )
    assert not_refused(cases) == []


@pytest.mark.parametrize(
    ("key", "bound"),
    [
        ("time", 1e9),
        ("told_delay", 1e9),
        ("threshold", 1e12),
        ("brake_stiffness", 1e12),
        ("brake_damping", 1e12),
        ("threshold_noise_sigmas", 1e6),
    ],
)
def test_the_bounds_themselves_are_taken(key, bound):
    assert getattr(FailureSpec(actuator="motor1", **{key: bound}), key) == bound
    assert BrakeGains(stiffness=1e12, damping=1e12).torque(1.0, 0.0) == -1e12


def test_an_interrupt_while_a_finished_sweep_draws_keeps_every_row(tmp_path, monkeypatch):
    """Pass 14: a signal after the last task but before the figure was drawn lost every row
    of a sweep shorter than one checkpoint ("nothing was written")."""
    import freeswing.scenarios.sweep as sweep_command

    drawn = sweep_command.sweep_files

    def interrupted_drawing(*args, figure, **kwargs):
        if figure:
            raise KeyboardInterrupt
        return drawn(*args, figure=figure, **kwargs)

    monkeypatch.setattr(sweep_command, "sweep_files", interrupted_drawing)
    out = tmp_path / "sweep"
    vary = "path.t_final=0.05,0.06"
    result = freeswing("sweep", "figure7", "--vary", vary, "--workers", "0", "--out", out)
    assert result.code == 130, result.err
    lines = [line for line in result.err.splitlines() if line.startswith("freeswing:")]
    assert len(lines) == 1 and "Traceback" not in result.err, result.err
    assert lines[0].startswith("freeswing: interrupted while drawing; all 2 rows are in ")
    assert lines[0].endswith("without the figure (run the same command to draw it)")
    table = pq.read_table(out / "results.parquet")
    assert table.num_rows == 2 and set(table.column("outcome").to_pylist()) == {"completed"}
    assert not list(out.glob("*.png"))
    monkeypatch.setattr(sweep_command, "sweep_files", drawn)
    again = freeswing("sweep", "figure7", "--vary", vary, "--workers", "0", "--out", out)
    assert again.code == 0, again.err
    assert "(0 run, 2 resumed)" in again.out and list(out.glob("*.png"))


def test_a_refused_out_folder_is_not_written_into(tmp_path):
    """Pass 14: the writability probe went into a folder it then refused (its mtime moved)."""
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "notes.txt").write_text("mine\n")
    before = folder.stat().st_mtime_ns
    result = freeswing("run", "figure7", "--out", folder)
    assert result.code == 2 and "holds files that are not a freeswing run" in result.err
    assert folder.stat().st_mtime_ns == before
    assert sorted(p.name for p in folder.iterdir()) == ["notes.txt"]


WELDED_SDF = """<?xml version="1.0"?>
<sdf version="1.7">
  <model name="arm">
    <link name="base">{inertia}</link>
    <joint name="w" type="fixed"><parent>world</parent><child>base</child></joint>
    <link name="l1">{inertia}</link>
    <joint name="j1" type="revolute"><parent>base</parent><child>l1</child>
      <axis><xyz>0 0 1</xyz></axis></joint>
    <link name="l2"><pose>1 0 0 0 0 0</pose>{inertia}</link>
    <joint name="j2" type="revolute"><parent>l1</parent><child>l2</child>
      <axis><xyz>0 0 1</xyz></axis></joint>
  </model>
</sdf>
""".format(
    inertia="<inertial><pose>0.5 0 0 0 0 0</pose><mass>1</mass><inertia><ixx>0.01</ixx>"
    "<iyy>0.1</iyy><izz>0.1</izz><ixy>0</ixy><ixz>0</ixz><iyz>0</iyz></inertia></inertial>"
)


def test_a_base_frame_the_file_attaches_already_is_not_welded_again(tmp_path):
    """Pass 14: the README welds model.base_frame "if the model floats"; one the file
    welds to the world itself was refused with Drake's AddJoint() error."""
    from freeswing.diagrams.models import make_model_plant
    from freeswing.diagrams.scenario import ModelFile

    path = tmp_path / "welded.sdf"
    path.write_text(WELDED_SDF)
    given = dict(file=str(path), end_effector_frame="l2", end_effector_point=[1.0, 0, 0])
    named = make_model_plant(ModelFile(**given, base_frame="base", passive_joints=[]))
    plain = make_model_plant(ModelFile(**given, base_frame="", passive_joints=[]))
    assert named.notes == (
        "model.base_frame 'base' is attached to the world by the file's joint 'w'; it is not "
        "welded again",
    )
    assert named.plant.num_positions() == plain.plant.num_positions() == 2
    assert plain.notes == ()


def test_a_check_in_a_functions_body_names_the_function():
    """Pass 14 (58 inputs): the annotations' refusals named their function and the checks
    written in a body did not ("R_start must be a rotation ..."); now both do, once."""
    import numpy as np

    from freeswing.diagrams.arm import forward_kinematics, make_arm_plant, preset
    from freeswing.diagrams.scenario import Scenario
    from freeswing.runner import run
    from freeswing.sweeps import parse_vary, run_sweep
    from freeswing.systems import CartesianUnderactuatedController
    from freeswing.systems.trajectories import StraightLineSource

    plant, arm = make_arm_plant(preset())
    ee = arm.end_effector
    cases = {
        "the older call form's axes": (
            lambda: CartesianUnderactuatedController(plant, ee.frame, ee.p_FE, axes=(0, 5)),
            r"^CartesianUnderactuatedController\(\): axes must ",
        ),
        "a start rotation of ones": (
            lambda: StraightLineSource([0, 0], [1, 1], 1.0, R_start=np.ones((3, 3))),
            r"^StraightLineSource\(\): R_start must be a rotation",
        ),
        "two angles for three joints": (
            lambda: forward_kinematics(preset(), [0.0, 0.0]),
            r"^forward_kinematics\(\): q must hold 3 joint angles",
        ),
        "a progress of text": (
            lambda: run(Scenario(), progress="x"),
            r"^run\(\): progress must be a function progress\(t, duration\), got 'x'$",
        ),
        "a negative connection timeout": (
            lambda: run_sweep(Scenario(), [parse_vary("hold_time=0,1")], connect_timeout=-1.0),
            r"^run_sweep\(\): connect_timeout \(--connect-timeout\) must lie within 0\.\.3600 s",
        ),
        "an empty --vary": (lambda: parse_vary(""), r"^parse_vary\(\): --vary takes KEY=VALUES"),
        # A sentence that names its function already is not named twice.
        "a frame of another plant": (
            lambda: CartesianUnderactuatedController(make_arm_plant(preset())[0], ee),
            r"^CartesianUnderactuatedController\(\): [^()]*$",
        ),
    }
    assert not_refused(cases) == []


def test_a_scenario_types_sentence_names_its_field_not_its_constructor():
    with pytest.raises(FreeswingError) as refusal:
        FailureSpec(actuator="motor1", time=-1.0)
    assert str(refusal.value) == "failure.time must be >= 0, got -1.0"


# Fresh pass 15's findings ------------------------------------------------------------------


def test_pass_15s_values_are_one_sentence_and_valid_ones_still_work():
    import dataclasses

    import numpy as np

    from freeswing.analysis import planar_chain_workspace
    from freeswing.diagrams.arm import make_arm_plant, preset
    from freeswing.diagrams.initial import ik_configuration
    from freeswing.diagrams.models import actuator_effort_limits, make_model_plant
    from freeswing.diagrams.scenario import SensingSettings, shipped_scenario
    from freeswing.sweeps import parse_vary, run_sweep
    from freeswing.systems import (
        ControllerConfig,
        DynamicSingularityError,
        EndEffector,
        JointStateSensor,
    )

    plant, arm = make_arm_plant(preset())
    figure7 = shipped_scenario("figure7")
    cases = {
        "the effort limits of a finalized plant (freeswing moved them to the ratings)": (
            lambda: actuator_effort_limits(plant),
            r"^actuator_effort_limits\(\): plant is finalized: .*ModelHandles\.ratings\)$",
        ),
        "a singularity at a configuration of two axes": (
            lambda: DynamicSingularityError(1.0, [[0, 0]], 1e-9, 1e-7),
            r"^DynamicSingularityError\(\): q must be one configuration",
        ),
        "a seed of 19 digits (its YAML would read a float)": (
            lambda: SensingSettings(seed=10**18),
            r"^sensing\.seed must be at most 999999999999999999 \(18 digits\), got 10{18}$",
        ),
        "a sensor seed of 19 digits": (
            lambda: JointStateSensor(plant, 1e-3, seed=10**18),
            r"^JointStateSensor\(\): seed must be a whole number within 0\.\.999999999999999999,",
        ),
        "gains of two axes (its array spans lines)": (
            lambda: ControllerConfig(kp=np.array([[1.0, 2], [3, 4]])),
            r"^ControllerConfig\(\): kp must be numbers, "
            r"got array\(\[\[1\., 2\.\], \[3\., 4\.\]\]\)$",
        ),
        "links of 1e308 m": (
            lambda: planar_chain_workspace([1e308, 1e308]),
            r"^planar_chain_workspace\(\): a link's length must be at most 1e\+06 m .*got 1e\+308$",
        ),
        "a done row of no task": (
            lambda: run_sweep(figure7, [parse_vary("hold_time=0,1")], workers=0, done=[{"a": 1}]),
            r"^run_sweep\(\): done: each row names its task .* got a row without one: ",
        ),
        "a rotation for a position task": (
            lambda: ik_configuration(plant, arm.end_effector, [1.0, 1.0], rotation=np.eye(3)),
            r"^ik_configuration\(\): rotation is for a pointing or pose task",
        ),
        "an end-effector point of two numbers": (
            lambda: EndEffector(arm.end_effector.frame, [1.0, 2.0]),
            r"^EndEffector\(\): p_FE, the end-effector point, must be 3 finite numbers",
        ),
    }
    assert not_refused(cases) == []
    # The bounds themselves, and numpy's integers as a joint number takes them.
    assert SensingSettings(seed=np.int64(5)).seed == 5
    assert type(SensingSettings(seed=np.int64(5)).seed) is int
    JointStateSensor(plant, 1e-3, seed=10**18 - 1)
    assert planar_chain_workspace([1e6, 1.0]) == (1e6 - 1.0, 1e6 + 1.0)
    ur5 = make_model_plant(shipped_scenario("ur5_line").model)
    assert ur5.ratings.tolist() == [150.0, 150.0, 150.0, 28.0, 28.0]
    sensed = dataclasses.replace(figure7, sensing=SensingSettings(seed=10**18 - 1))
    assert scenario_from_yaml(dump_scenario(sensed)).sensing.seed == 10**18 - 1


@pytest.mark.parametrize("name", ["1e3", "0o10", "09", "0x1F", "true", "010"])
def test_a_name_that_yaml_1_2_reads_as_a_number_is_quoted_and_reads_back(name):
    """Pass 15 (hex and octal now numbers): pydrake quotes by YAML 1.1's rules, which left
    1e3 and 0o10 plain; its text must read back as the scenario it was."""
    import dataclasses

    from freeswing.diagrams.scenario import shipped_scenario

    for base in (shipped_scenario("figure7"), shipped_scenario("ur5_line")):
        named = dataclasses.replace(base, name=name)
        text = dump_scenario(named)
        assert f"name: '{name}'\n" in text
        assert scenario_from_yaml(text) == named
    plain = shipped_scenario("figure7")
    assert dump_scenario(plain) == __import__("pydrake.common.yaml").common.yaml.yaml_dump_typed(
        plain
    )


@pytest.mark.parametrize(
    ("text", "value"), [("010", 10), ("0o10", 8), ("0x10", 16), ("+010", 10), ("000", 0)]
)
def test_yaml_1_2_core_integers_are_numbers(text, value):
    assert scenario_from_yaml(f"hold_time: {text}\n").hold_time == value
    result = freeswing("run", "figure7", "--set", f"hold_time={text}", "--dump-scenario")
    assert result.code == 0 and f"hold_time: {float(value)}" in result.out, result.err


@pytest.mark.parametrize(
    "text", ["controller:\n  <<: {kp: 5}\n", "controller:\n  <<: {kp: 5}\n  kp: 7\n"]
)
def test_yaml_1_1s_merge_key_is_no_field(text):
    with pytest.raises(FreeswingError) as refusal:
        scenario_from_yaml(text)
    assert str(refusal.value).startswith(
        "scenario_from_yaml(): controller.<< is not a field of ControllerConfig; its fields are"
    )


# Fresh pass 16's findings ------------------------------------------------------------------


def test_a_scenario_hashes_by_its_yaml_and_equal_ones_share_it():
    import dataclasses

    from freeswing.diagrams.scenario import shipped_scenario

    first, again = shipped_scenario("figure7"), shipped_scenario("figure7")
    other = dataclasses.replace(first, hold_time=1.0)
    assert first == again and hash(first) == hash(again) == hash(dump_scenario(first))
    assert len({first, again, other}) == 2 and {first: "a"}[again] == "a"


def test_a_scenario_with_no_fields_is_one_sentence_from_run():
    from freeswing.diagrams.scenario import Scenario
    from freeswing.runner import run

    with pytest.raises(FreeswingError) as refusal:
        run(object.__new__(Scenario))
    assert str(refusal.value).startswith("run(): scenario was not made by Scenario()")


# CI on 8c23eb9: an interrupted reproduce left a figure's staging folder in --out ---------


def test_a_signal_inside_a_deferred_block_ends_it_after_the_block():
    import os
    import signal

    from freeswing.signals import deferred

    done = []
    with pytest.raises(KeyboardInterrupt):
        with deferred():
            os.kill(os.getpid(), signal.SIGINT)
            done.append("after the signal")
    assert done == ["after the signal"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_this_processs_staging_folders_beside_and_inside_out_are_removed(tmp_path):
    import os

    from freeswing.scenarios.output import remove_own_staging

    out = tmp_path / "reproduce"
    out.mkdir()
    pid = os.getpid()
    ours = [tmp_path / f".reproduce.{pid}.ab12.new", out / f".figure2.{pid}.cd34.new"]
    others = [out / f".figure2.{pid + 1}.ef56.new", out / "figure2", out / ".figure2.keep"]
    for folder in ours + others:
        folder.mkdir()
    remove_own_staging(out)
    assert not any(p.exists() for p in ours) and all(p.exists() for p in others)
