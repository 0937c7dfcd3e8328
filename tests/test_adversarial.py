"""Inputs of the adversarial pass of issue 20 (written without the tests; the ones that
were not clean), each now refused in one sentence or run as it should.

CLI cases: exit 2, one line on stderr, no traceback, no folder. API cases: one
FreeswingError sentence.
"""

import os
import subprocess

import pytest
from cli_helpers import FREESWING, assert_one_sentence, freeswing

from freeswing.diagrams.scenario import parse_yaml, scenario_from_yaml, shipped_scenario
from freeswing.systems.dynamics import FreeswingError

BIG = "9" * 5000  # past Python's 4,300-digit limit for an int read from text

CLI = {
    "sexagesimal t_final": (["--set", "path.t_final=1:30"], "path.t_final must be a number"),
    "a 5,000-digit t_final": (["--set", f"path.t_final={BIG}"], "path.t_final must be a finite"),
    "a 400-digit q0": (
        ["--set", f"initial.q0=[0, 0, 1{'0' * 400}]"],
        "initial.q0[2] must be a finite number",
    ),
    "no failure to compare": (None, "has no failure: section to compare"),
    "too many workers": (
        ["sweep", "--vary", "path.t_final=1,2", "--workers", "10000"],
        "more processes than this machine runs well",
    ),
    "a boolean word in --vary": (
        ["sweep", "--vary", "simulator.use_error_control=no,yes", "--workers", "0"],
        "simulator.use_error_control must be true or false, got 'no'",
    ),
    "a key twice in a --vary value": (
        ["sweep", "--vary", "path=!CirclePath {radius: 0.5, radius: 0.6}", "--workers", "0"],
        "value.radius is given twice",
    ),
    "a 5,000-digit range count": (
        ["sweep", "--vary", f"path.t_final=1:2:{BIG}", "--workers", "0"],
        "values are more than a sweep runs",
    ),
    "a 201-character name": (["--set", "name=" + "n" * 201], "name must be at most 200"),
}


@pytest.mark.parametrize("case", list(CLI))
def test_a_bad_command_line_is_one_sentence_and_no_folder(tmp_path, case):
    extra, needle = CLI[case]
    out = tmp_path / "out"
    if extra is None:
        args = ["failure", "--quick", "--set", "failure=null"]
    elif extra[0] == "sweep":
        args = ["sweep", "figure7", *extra[1:]]
    else:
        args = ["run", "figure7", "--set", "path.t_final=1", *extra]
    result = freeswing(*args, "--out", out, "--quiet")
    assert_one_sentence(result, needle)
    assert not out.exists()


def test_out_dot_is_refused_before_any_work(tmp_path):
    result = freeswing("run", "figure7", "--out", ".", "--quiet", cwd=tmp_path)
    assert_one_sentence(result, "is the folder this command runs in")
    assert list(tmp_path.iterdir()) == []


def test_the_command_ignores_an_unknown_matplotlib_backend(tmp_path):
    done = subprocess.run(
        [FREESWING, "run", "figure7", "--set", "path.t_final=0.2", "--out", tmp_path / "o"],
        capture_output=True, text=True, timeout=300,
        env={**os.environ, "MPLBACKEND": "nonsense"},
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr
    assert (tmp_path / "o" / "figure.png").is_file()


YAML = {
    "a literal _tag key": ('_tag: "!Nonsense"\npath: {t_final: 1.0}\n', "_tag \\(line 1\\)"),
    "a wrong tag": ("controller: !FailureSpec {}\n", "controller has the tag !FailureSpec"),
    "!!bool yes": ("simulator: {use_error_control: !!bool yes}\n", "'yes' \\(line 1\\)"),
    "only a comment": ("# nothing\n", "the scenario is empty"),
    "only ---": ("---\n", "the scenario is empty"),
    "null": ("null\n", "the scenario is empty"),
}


@pytest.mark.parametrize("case", list(YAML))
def test_a_bad_scenario_text_is_one_sentence(case):
    text, sentence = YAML[case]
    with pytest.raises(FreeswingError, match=sentence):
        scenario_from_yaml(text)


def test_yaml_numbers_are_yaml_1_2s():
    data = parse_yaml("a: [1:30, 010, 1e5, 1.5, -2, .5, 1_000, 0x10]")["a"]
    assert data == ["1:30", 10, 1e5, 1.5, -2, 0.5, "1_000", 16]  # 010 decimal, 0x10 hex
    # One number for a list of numbers, in a file as in --set controller.kp=1e4.
    assert scenario_from_yaml("controller: {kp: 1e4}\n").controller.kp == [1e4]


def _api_cases():
    from pydrake.systems.framework import DiagramBuilder

    from freeswing.diagrams.closed_loop import add_cartesian_controller, add_closed_loop
    from freeswing.diagrams.models import make_model_plant
    from freeswing.sweeps import parse_vary, run_sweep
    from freeswing.sweeps.variations import describe, expand
    from freeswing.systems.faults import FailureSupervisor, MomentumObserver, ResidualThresholds
    from freeswing.systems.observers import DiscreteMomentumObserver

    base = shipped_scenario("figure7")
    vary = [parse_vary("path.t_final=1,2")]
    handles = make_model_plant(base.model)
    plant, ee = handles.plant, handles.end_effector
    from pydrake.systems.primitives import ConstantVectorSource

    built = DiagramBuilder()
    built.AddSystem(ConstantVectorSource([0.0]))
    built.Build()
    return {
        "expand text": (lambda: expand(base, "path.t_final=1,2"), "expand needs a list"),
        "describe text": (lambda: describe(base, "x"), "describe needs a list"),
        "run_sweep done 5": (lambda: run_sweep(base, vary, workers=0, done=5), "done must be"),
        "run_sweep done [5]": (
            lambda: run_sweep(base, vary, workers=0, done=[5]),
            "done must be a list of rows",
        ),
        "run_sweep tasks 5": (lambda: run_sweep(base, vary, workers=0, tasks=5), "tasks must"),
        "run_sweep zip 1": (lambda: run_sweep(base, vary, workers=0, zip=1), "zip must be"),
        "run_sweep client text": (
            lambda: run_sweep(base, vary, client="tcp://127.0.0.1:1"),
            "client must be a dask.distributed Client",
        ),
        "add_closed_loop None": (
            lambda: add_closed_loop(None, base),
            "builder must be a DiagramBuilder, got None",
        ),
        "add_closed_loop built": (lambda: add_closed_loop(built, base), "was built already"),
        "add_closed_loop meshcat 5": (
            lambda: add_closed_loop(DiagramBuilder(), base, meshcat=5),
            "meshcat must be a Meshcat or None, got 5",
        ),
        "controller source None": (
            lambda: add_cartesian_controller(DiagramBuilder(), plant, ee, None),
            "source must be a CartesianPathSource, got None",
        ),
        "observer thresholds text": (
            lambda: MomentumObserver(plant, 200.0, thresholds="x"),
            "thresholds must be a ResidualThresholds or None, got 'x'",
        ),
        "discrete observer delayed 'yes'": (
            lambda: DiscreteMomentumObserver(plant, 200.0, 0.001, delayed_state="yes"),
            "delayed_state must be true or false, got 'yes'",
        ),
        "thresholds fixed text": (
            lambda: ResidualThresholds(fixed="abc"),
            "fixed parts must be numbers",
        ),
        "supervisor threshold_input 'no'": (
            lambda: FailureSupervisor(plant, detection="observer", threshold_input="no"),
            "threshold_input must be true or false, got 'no'",
        ),
    }


API = [
    "expand text",
    "describe text",
    "run_sweep done 5",
    "run_sweep done [5]",
    "run_sweep tasks 5",
    "run_sweep zip 1",
    "run_sweep client text",
    "add_closed_loop None",
    "add_closed_loop built",
    "add_closed_loop meshcat 5",
    "controller source None",
    "observer thresholds text",
    "discrete observer delayed 'yes'",
    "thresholds fixed text",
    "supervisor threshold_input 'no'",
]


@pytest.mark.parametrize("case", API)
def test_a_bad_argument_to_the_api_is_one_sentence(case):
    make, sentence = _api_cases()[case]
    with pytest.raises(FreeswingError, match=sentence) as caught:
        make()
    assert "\n" not in str(caught.value)


SECOND_PASS = {
    "a second key in a value": (
        lambda: _with("path.t_final", "1\nname: hijack"),
        "must be one YAML value",
    ),
    "10**400": (lambda: _with("path.t_final", 10**400), "must be a finite number, got inf"),
    "base_dir 5": (
        lambda: scenario_from_yaml("path: {t_final: 1}\n", base_dir=5),
        "base_dir must be a string or a path or None, got 5",
    ),
    "a sweep of 1e300 rad": (
        lambda: _with("path", "!CirclePath {radius: 0.5, sweep: 1e300}"),
        "path.sweep must lie within",
    ),
    "a start at 1e308 m": (lambda: _with("path.start", [1e308, 0.0]), "path.start must lie"),
    "a normal past every length": (
        lambda: _with("path", "!CirclePath {radius: 0.5, normal: [1.7e308, 1.7e308, 1.7e308]}"),
        "path.normal must be a nonzero vector that has a length",
    ),
}


def _with(key, value):
    from freeswing.diagrams.scenario import with_value

    return with_value(shipped_scenario("figure7"), key, value)


@pytest.mark.parametrize("case", list(SECOND_PASS))
def test_the_second_passs_inputs_are_one_sentence(case):
    make, sentence = SECOND_PASS[case]
    with pytest.raises(FreeswingError, match=sentence) as caught:
        make()
    assert "\n" not in str(caught.value)


def test_a_run_in_a_deleted_folder_writes_its_out(tmp_path):
    gone = tmp_path / "gone"
    gone.mkdir()
    out = tmp_path / "out"
    script = (
        "import os, shutil, sys; os.chdir(sys.argv[1]); shutil.rmtree(sys.argv[1]); "
        "from freeswing.entry import main; "
        "sys.exit(main(['run', 'figure7', '--set', 'path.t_final=0.2', '--out', sys.argv[2], "
        "'--quiet']))"
    )
    import sys

    done = subprocess.run(
        [sys.executable, "-c", script, str(gone), str(out)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert (out / "summary.json").is_file()


LOOP_URDF = """<?xml version="1.0"?>
<robot name="r">
  <link name="base"/><link name="l1"><inertial><mass value="1"/>
    <inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l2"><inertial><mass value="1"/>
    <inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="weld" type="fixed"><parent link="world"/><child link="base"/></joint>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="1 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10"/></joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l1"/>
    <origin xyz="1 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10"/></joint>
</robot>
"""


def test_a_kinematic_loop_or_a_link_loop_is_one_sentence(tmp_path):
    from freeswing.diagrams.models import make_model_plant
    from freeswing.diagrams.scenario import ModelFile

    (tmp_path / "loop.urdf").write_text(LOOP_URDF)
    with pytest.raises(FreeswingError, match="cannot be built|does not parse"):
        make_model_plant(ModelFile(file=str(tmp_path / "loop.urdf"), end_effector_frame="l2"))
    (tmp_path / "a.urdf").symlink_to(tmp_path / "b.urdf")
    (tmp_path / "b.urdf").symlink_to(tmp_path / "a.urdf")
    with pytest.raises(FreeswingError, match="is not a file"):
        make_model_plant(ModelFile(file=str(tmp_path / "a.urdf"), end_effector_frame="l2"))


def test_the_third_passs_bounds():
    from pydrake.multibody.plant import MultibodyPlant

    from freeswing.systems.controller import ControllerConfig
    from freeswing.systems.faults import MomentumObserver
    from freeswing.systems.sampling import SampleAndHold

    with pytest.raises(FreeswingError, match="must be at most 10,000"):
        SampleAndHold(1e-3, {"a": 10**9})
    with pytest.raises(FreeswingError, match="lie within 1e-05 s"):
        ControllerConfig(period=1e-7)
    with pytest.raises(FreeswingError, match="a finalized MultibodyPlant"):
        MomentumObserver(MultibodyPlant(0.0), 100.0)
    with pytest.raises(FreeswingError, match="log_period .* must not exceed the run"):
        _with("simulator.log_period", 100.0)
    import dataclasses

    with pytest.raises(FreeswingError, match="control characters"):
        dataclasses.replace(shipped_scenario("figure7"), name="line1\nline2")


def test_a_bad_workers_is_refused_before_the_sweeps_first_line(tmp_path):
    result = freeswing(
        "sweep", "figure7", "--vary", "path.t_final=0.5,1", "--workers", "-1",
        "--out", tmp_path / "o",
    )  # fmt: skip
    assert_one_sentence(result, "workers (--workers) must be 0")


FOURTH = {
    "quoted text as t_final": ("path.t_final", "'0.5'", "got '0.5' \\(text\\)"),
    "!!str as t_final": ("path.t_final", "!!str 0.5", "got '0.5' \\(text\\)"),
    "text in a list of numbers": ("controller.kp", "['1e3']", r"kp\[0\] must be a number"),
    "a 1 ns max step": ("simulator.max_step_size", "1e-9", "max_step_size must lie within 1e-05"),
    "a 1 ns log period": ("simulator.log_period", "1e-9", "log_period must be 0 \\(every step\\)"),
    "a 1e300 s wall budget": (
        "simulator.max_wall_seconds",
        "1e300",
        "must lie within 0..1e\\+09 s",
    ),
    "a 1e300 s stall window": ("simulator.stall_seconds", "1e300", "must lie within 0..1e\\+09 s"),
    "a 1e12 s period": ("controller.period", "1e12", "period must be 0 \\(continuous\\) or lie"),
}


@pytest.mark.parametrize("case", list(FOURTH))
def test_the_fourth_passs_values_are_refused(case):
    """Text is not a number (even a number's text); steps, periods and budgets are bounded."""
    key, text, message = FOURTH[case]
    with pytest.raises(FreeswingError, match=message):
        _with(key, text)  # a YAML text, as --set takes it


def test_numbers_still_read_as_numbers():
    assert _with("path.t_final", parse_yaml("1.5e0")).path.t_final == 1.5
    assert _with("path.t_final", parse_yaml("2")).path.t_final == 2.0
    assert _with("simulator.log_period", parse_yaml("0")).simulator.log_period == 0.0


def test_an_end_effector_point_far_off_is_refused_before_the_solver(tmp_path):
    """A point at 1e300 m made the IK solver print 'Singular basis' on stdout first."""
    result = freeswing(
        "run", "ur5_line", "--set", "model.end_effector_point=[1e300, 0, 0]",
        "--out", tmp_path / "o",
    )  # fmt: skip
    assert_one_sentence(result, "model.end_effector_point must lie within +-1e+06 m")
    assert result.out == ""


def test_a_controller_model_with_other_actuators_is_refused_naming_the_joint(tmp_path):
    """It ran (motor1/motor3 believed, motor1/motor2 simulated) to the outcome 'limit'."""
    believed = "!PlanarArmModel {lengths: [1,1,1], masses: [1,1,1], passive_joints: [2]}"
    result = freeswing(
        "run", "figure7", "--set", f"controller_model={believed}", "--out", tmp_path / "o"
    )
    assert_one_sentence(
        result,
        "controller_model must have the simulated model's joints and actuators, in the same "
        "order: its actuator[1] is joint 'joint3', the simulated model's 'joint2'",
    )


GARBAGE_MESH_URDF = """<robot name="r">
  <link name="l1"><inertial><mass value="1"/><origin xyz="0.5 0 0"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><mesh filename="bad.obj"/></geometry></visual></link>
  <link name="l2"><inertial><mass value="1"/><origin xyz="0.5 0 0"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j0" type="fixed"><parent link="world"/><child link="l1"/></joint>
  <joint name="j1" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="1 0 0"/>
    <axis xyz="0 0 1"/><limit effort="100" lower="-3" upper="3" velocity="10"/></joint>
</robot>
"""


def test_an_animation_of_a_garbage_mesh_is_refused_naming_it(tmp_path):
    """A kept .obj is read by Drake only when drawn: the page showed nothing of it."""
    (tmp_path / "bad.obj").write_text("garbage here\n")
    (tmp_path / "m.urdf").write_text(GARBAGE_MESH_URDF)
    (tmp_path / "s.yaml").write_text(
        "model: !ModelFile {file: m.urdf, end_effector_frame: l2, end_effector_point: [1, 0, 0],"
        " actuators: from_limits, passive_joints: [], axes: x}\n"
        "path: !LinePath {start: [1.0], end: [1.0], t_final: 0.2}\n"
    )
    result = freeswing("run", tmp_path / "s.yaml", "--animate", "--out", tmp_path / "o")
    assert_one_sentence(result, "cannot show the mesh bad.obj")
    # One Drake warns about ("Vertex indices out of bounds") before it refuses the hull:
    # the warning is held back, the refusal one sentence (pass 10 saw two lines).
    (tmp_path / "bad.obj").write_text("v 1 2\nf 1 2 3 4 5\nnonsense\n")
    result = freeswing("run", tmp_path / "s.yaml", "--animate", "--out", tmp_path / "o")
    assert_one_sentence(result, "cannot show the mesh bad.obj")
    assert "WARNING" not in result.err and not (tmp_path / "o").exists()
    (tmp_path / "bad.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\n")
    result = freeswing("run", tmp_path / "s.yaml", "--animate", "--out", tmp_path / "o")
    assert result.code == 0, result.err
    assert (tmp_path / "o" / "animation.html").is_file()


def test_a_cache_folder_matplotlib_cannot_make_prints_nothing(tmp_path):
    """XDG_CACHE_HOME a file: matplotlib's two warning lines came before the run's own."""
    (tmp_path / "file").write_text("")
    done = subprocess.run(
        [FREESWING, "run", "figure7", "--set", "path.t_final=0.1", "--quiet",
         "--out", str(tmp_path / "o")],
        capture_output=True, text=True, timeout=300,
        env={**os.environ, "XDG_CACHE_HOME": str(tmp_path / "file"), "MPLCONFIGDIR": ""},
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""


@pytest.mark.parametrize("interrupt", ["KeyboardInterrupt", "Terminated"])
def test_a_ctrl_c_inside_the_starts_ik_is_the_interrupt_not_a_solver_failure(
    monkeypatch, interrupt
):
    """SNOPT wraps an exception of a Python constraint into a RuntimeError; a Ctrl-C there
    gave a traceback (run) or an 'error' row and the next task (sweep --workers 0)."""
    import numpy as np

    from freeswing.diagrams import initial
    from freeswing.diagrams.models import make_model_plant
    from freeswing.signals import Terminated

    raised = {"KeyboardInterrupt": KeyboardInterrupt, "Terminated": Terminated}[interrupt]
    calls = {"n": 0}

    def constraint_that_is_interrupted(prog, plant, q, passive_v):
        def interrupted(q_value):
            calls["n"] += 1
            if calls["n"] == 3:
                raise raised()
            return 0.0 * q_value[: len(passive_v)]  # of the type it is called with

        prog.AddConstraint(interrupted, lb=np.zeros(len(passive_v)),
                           ub=np.zeros(len(passive_v)), vars=q)  # fmt: skip

    monkeypatch.setattr(initial, "_add_equilibrium_constraint", constraint_that_is_interrupted)
    scenario = shipped_scenario("figure9")  # vertical: gravity acts on the passive joint
    model = make_model_plant(scenario.model)
    with pytest.raises(raised):
        initial.ik_configuration(
            model.plant, model.end_effector, [0.5, -0.5], passive_joints=model.passive_joints
        )
    assert calls["n"] == 3


# The fourth fresh pass (pass 4's findings F2-F9), each refused in one sentence.
FIFTH = {
    "a passive angle of 1e308 deg": ("initial.passive_angle_deg", "1e308", "within \\+-360000 deg"),
    "a roll of 1e300 deg": (
        "path.orientation",
        "{start_rpy_deg: [1e300, 0, 0]}",
        "start_rpy_deg must lie within \\+-360000 deg",
    ),
    "a start angle of 1e9 rad": (
        "path",
        "!CirclePath {start_angle: 1e9}",
        "within \\+-6283.19 rad",
    ),
    "a tip offset of 1e300 m": ("initial.tip_offset", "[1e300, 0]", "tip_offset must lie within"),
    "a normal of a plane circle": (
        "path",
        "!CirclePath {radius: 0.5, normal: [1, 0, 0]}",
        "path.normal \\[1.0, 0.0, 0.0\\] turns only a circle in space",
    ),
}


@pytest.mark.parametrize("case", list(FIFTH))
def test_the_fifth_passs_values_are_refused(case):
    key, text, message = FIFTH[case]
    with pytest.raises(FreeswingError, match=message):
        _with(key, text)


def test_a_plane_circle_keeps_the_default_normal_or_one_along_z():
    assert _with("path", "!CirclePath {radius: 0.5, normal: [0, 0, 2]}").path.normal == [0, 0, 2]


def _planar_plant():
    from pydrake.multibody.plant import MultibodyPlant

    from freeswing.diagrams.arm import add_planar_arm, preset

    plant = MultibodyPlant(0.0)
    arm = add_planar_arm(plant, preset("I", passive=3, plane="vertical"))
    plant.Finalize()
    return plant, arm


def _fifth_api_cases():
    from freeswing.diagrams.arm import (
        add_planar_arm,
        forward_kinematics,
        hanging_configuration,
        preset,
    )
    from freeswing.plots.sweeps import draw_sweep_figure
    from freeswing.systems.controller import CartesianUnderactuatedController
    from freeswing.systems.dynamics import actuation_partition, calc_decoupling_terms
    from freeswing.systems.faults import ActuatorSaturation, FailureSupervisor, JointBrake

    plant, arm = _planar_plant()
    params = preset("I", passive=3, plane="vertical")
    return {
        "JointBrake(None)": (
            lambda: JointBrake(None),
            "JointBrake\\(\\): plant must be a finalized Multi",
        ),
        "ActuatorSaturation(None)": (
            lambda: ActuatorSaturation(None, [1.0]),
            "ActuatorSaturation\\(\\): plant must be a finalized MultibodyPlant, got None",
        ),
        "FailureSupervisor(None)": (
            lambda: FailureSupervisor(None),
            "FailureSupervisor\\(\\): plant must be a finalized MultibodyPlant, got None",
        ),
        "actuation_partition(None)": (
            lambda: actuation_partition(None),
            "actuation_partition\\(\\): plant must be a finalized MultibodyPlant, got None",
        ),
        "calc_decoupling_terms without a context": (
            lambda: calc_decoupling_terms(plant, None, arm.end_effector),
            "context must be a Context, got None",
        ),
        "add_planar_arm(None)": (
            lambda: add_planar_arm(None, params),
            "add_planar_arm\\(\\): plant must be a MultibodyPlant, got None",
        ),
        "add_planar_arm on a finalized plant": (
            lambda: add_planar_arm(plant, params),
            "a MultibodyPlant that is not finalized yet",
        ),
        "a passive angle 'up'": (
            lambda: hanging_configuration(params, tip=(0.5, 0.0), passive_angle="up"),
            "passive_angle must be a finite number within -6283.19..6283.19, got 'up'",
        ),
        "five angles for three links": (
            lambda: forward_kinematics(params, [0.0] * 5),
            "q must hold 3 joint angles",
        ),
        "one angle for three links": (
            lambda: forward_kinematics(params, [0.0]),
            "q must hold 3 joint angles",
        ),
        "draw_sweep_figure(None, None)": (
            lambda: draw_sweep_figure(None, None),
            "draw_sweep_figure needs a list of variations",
        ),
        "the controller's frame None": (
            lambda: CartesianUnderactuatedController(plant, None, arm.end_effector.p_FE, (0, 1)),
            "end_effector must be an EndEffector or a Frame, got None",
        ),
    }


@pytest.mark.parametrize(
    "case",
    [
        "JointBrake(None)", "ActuatorSaturation(None)", "FailureSupervisor(None)",
        "actuation_partition(None)", "calc_decoupling_terms without a context",
        "add_planar_arm(None)", "add_planar_arm on a finalized plant", "a passive angle 'up'",
        "five angles for three links", "one angle for three links",
        "draw_sweep_figure(None, None)", "the controller's frame None",
    ],
)  # fmt: skip
def test_the_fifth_passs_api_calls_are_one_sentence(case):
    make, message = _fifth_api_cases()[case]
    with pytest.raises(FreeswingError, match=message):
        make()


def test_forward_kinematics_of_the_right_count_still_draws_the_arm():
    import numpy as np

    from freeswing.diagrams.arm import forward_kinematics, preset

    points = forward_kinematics(preset("I", passive=3, plane="vertical"), [0.0, 0.0, 0.0])
    np.testing.assert_allclose(points[-1], [sum(preset("I", passive=3).lengths), 0.0])


def test_a_model_past_200_joint_positions_is_refused_before_the_ik(tmp_path):
    links = "".join(
        f'<link name="l{i}"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" '
        f'izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        for i in range(1, 202)
    )
    joints = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="{"world" if i == 1 else f"l{i - 1}"}"/>'
        f'<child link="l{i}"/><origin xyz="0 0 -0.01"/><axis xyz="0 1 0"/></joint>'
        for i in range(1, 202)
    )
    (tmp_path / "m.urdf").write_text(f'<robot name="r">{links}{joints}</robot>')
    (tmp_path / "s.yaml").write_text(
        "model: !ModelFile {file: m.urdf, end_effector_frame: l201, actuators: from_limits,"
        " passive_joints: [], axes: z}\npath: !LinePath {start: [-1.9], end: [-1.6]}\n"
    )
    result = freeswing("run", tmp_path / "s.yaml", "--out", tmp_path / "o")
    assert_one_sentence(result, "has 201 joint positions, more than the 200 freeswing controls")


def test_a_sweep_past_10000_tasks_is_refused_before_it_prepares_them(tmp_path):
    result = freeswing(
        "sweep", "figure7", "--vary", "path.t_final=1:2:101", "--vary", "path.radius=1:2:100",
        "--workers", "0", "--out", tmp_path / "o",
    )  # fmt: skip
    assert_one_sentence(result, "101 x 100 = 10,100 tasks, more than 10,000")


def test_a_broken_pipe_is_one_sentence_on_stderr(tmp_path):
    """The README's exit table: 5 and one sentence; the folder a run wrote is whole."""
    read_end, write_end = os.pipe()
    os.close(read_end)  # stdout's reader has gone: the first write breaks the pipe
    done = subprocess.run(
        [FREESWING, "run", "figure7", "--set", "path.t_final=0.2", "--quiet",
         "--out", str(tmp_path / "o")],
        stdout=write_end, stderr=subprocess.PIPE, text=True, timeout=300,
    )  # fmt: skip
    os.close(write_end)
    assert done.returncode == 5, done.stderr
    assert done.stderr == "freeswing: error: standard output's reader went away (broken pipe)\n"
    assert (tmp_path / "o" / "summary.json").is_file()


# The fifth fresh pass's findings (pass 5, F1-F10).
def _sixth_api_cases():
    import math

    from freeswing.analysis.certify import certify_scenario
    from freeswing.analysis.regions import planar_chain_workspace
    from freeswing.diagrams.arm import forward_kinematics, hanging_configuration, preset
    from freeswing.diagrams.scenario import parse_key, scenario_fields
    from freeswing.plots.regions import draw_regions_figure
    from freeswing.plots.tracking import draw_failure_figure, draw_tracking_figure
    from freeswing.runner import data_columns
    from freeswing.sweeps import parquet_bytes, rows_table, table_csv_bytes
    from freeswing.systems import CircleSource
    from freeswing.systems.dynamics import EndEffector
    from freeswing.systems.sampling import SampleAndHold

    plant, arm = _planar_plant()
    params = preset("I", passive=3)
    return {
        "a radius of text": (
            lambda: CircleSource((0, 0), "a", 5.0),
            "radius must be a finite number > 0 and <= 1e.06, got .a",
        ),
        "a radius True": (
            lambda: CircleSource((0, 0), True, 5.0),
            "radius must be a finite number > 0 and <= 1e.06, got T",
        ),
        "a center True": (
            lambda: CircleSource((True, 0), 1.0, 5.0),
            "center must be finite numbers",
        ),
        "a point True": (
            lambda: EndEffector(arm.end_effector.frame, [True, 0, 0], (0, 1)),
            "p_FE, the end-effector point, must be 3 finite numbers",
        ),
        "a tip of text": (
            lambda: hanging_configuration(params, tip="ab"),
            "tip must be finite numbers",
        ),
        "a tip True": (
            lambda: hanging_configuration(params, tip=(True, 0)),
            "tip must be finite numbers",
        ),
        "no arm": (
            lambda: hanging_configuration(None, tip=(0.5, 0)),
            "params must be an ArmParam",
        ),
        "an angle True": (
            lambda: forward_kinematics(params, [True, 0, 0]),
            "q must be finite numbers",
        ),
        "an angle NaN": (lambda: forward_kinematics(params, [math.nan, 0, 0]), "q must be finite"),
        "a length NaN": (
            lambda: planar_chain_workspace([1, math.nan]),
            "lengths must be finite numbers",
        ),
        "a 1 ns hold": (lambda: SampleAndHold(1e-9, {"a": 2}), "period must lie within 1e-05"),
        "rows None": (lambda: rows_table(None, []), "rows must be a list of mappings, got None"),
        "a task number": (lambda: rows_table([{"task": 1}], []), "the column task cannot hold"),
        "parquet of None": (lambda: parquet_bytes(None), "table must be a Table, got None"),
        "csv of text": (lambda: table_csv_bytes("x"), "table must be a Table, got 'x'"),
        "a tracking figure of None": (lambda: draw_tracking_figure(None, "x"), "needs a Run"),
        "a failure figure of None": (
            lambda: draw_failure_figure(None, "x"),
            "runs must be a mapping, got",
        ),
        "a regions figure of None": (
            lambda: draw_regions_figure(None, "x"),
            "region_map must be a Region",
        ),
        "columns of None": (lambda: data_columns(None), "run must be a Run, got None"),
        "a key None": (lambda: parse_key(None), "key must be a string, got None"),
        "fields of None": (lambda: scenario_fields(None), "scenario must be a Scenario, got None"),
        "certify None": (
            lambda: certify_scenario(None),
            "certify_scenario\\(\\): scenario must be a Scenario",
        ),
    }


SIXTH = [
    "a radius of text", "a radius True", "a center True", "a point True", "a tip of text",
    "a tip True", "no arm", "an angle True", "an angle NaN", "a length NaN", "a 1 ns hold",
    "rows None", "a task number", "parquet of None", "csv of text", "a tracking figure of None",
    "a failure figure of None", "a regions figure of None", "columns of None", "a key None",
    "fields of None", "certify None",
]  # fmt: skip


@pytest.mark.parametrize("case", SIXTH)
def test_the_sixth_passs_api_calls_are_one_sentence(case):
    make, message = _sixth_api_cases()[case]
    with pytest.raises(FreeswingError, match=message):
        make()


def test_a_model_file_that_is_a_link_loop_or_holds_a_nul_is_one_sentence(tmp_path):
    (tmp_path / "a.urdf").symlink_to(tmp_path / "b.urdf")
    (tmp_path / "b.urdf").symlink_to(tmp_path / "a.urdf")
    for name, file, sentence in [
        ("loop.yaml", "a.urdf", "is not a file"),
        ("nul.yaml", '"a\\0b.urdf"', "model.file must not hold control characters"),
    ]:
        (tmp_path / name).write_text(
            f"model: !ModelFile {{file: {file}, end_effector_frame: l2, axes: x}}\n"
            "path: !LinePath {start: [1.0], end: [1.1]}\n"
        )
        result = freeswing("run", tmp_path / name, "--out", tmp_path / "o")
        assert_one_sentence(result, sentence)


@pytest.mark.parametrize("argv", [["track", "--help"], ["--version"]])
def test_help_into_a_closed_pipe_is_one_sentence(argv):
    read_end, write_end = os.pipe()
    os.close(read_end)
    done = subprocess.run(
        [FREESWING, *argv], stdout=write_end, stderr=subprocess.PIPE, text=True, timeout=120
    )
    os.close(write_end)
    assert done.returncode == 5
    assert done.stderr == "freeswing: error: standard output's reader went away (broken pipe)\n"


def test_a_name_with_a_dollar_is_refused_before_the_run():
    """Fresh pass 6: '$$' ran the whole simulation, then matplotlib's math text failed."""
    with pytest.raises(FreeswingError, match="name must not hold '\\$'"):
        _with("name", "'$$'")


def test_a_sweep_of_a_gain_past_the_floats_is_refused_before_any_run(tmp_path):
    """Fresh pass 6: kp = 1e300 on a log axis ended in matplotlib's OverflowError, rows lost;
    pass 8: a gain past 1e12 (a bandwidth of 1e6 rad/s) is refused where it enters."""
    result = freeswing(
        "sweep", "figure7", "--vary", "controller.kp=1e300,1000", "--set", "path.t_final=0.3",
        "--workers", "0", "--out", tmp_path / "o", "--quiet",
    )  # fmt: skip
    assert_one_sentence(result, "kp must be at most 1e+12")
    assert not (tmp_path / "o").exists()


def test_the_starts_ik_and_a_certificate_bound_their_counts():
    """Fresh pass 6: restarts=10**9 built a billion guesses (3.9 GB, 8 min); num_samples=10**9
    asked numpy for 45 GiB."""
    from freeswing.analysis.certify import certify_source
    from freeswing.diagrams.arm import ArmParameters
    from freeswing.diagrams.initial import ik_configuration
    from freeswing.diagrams.models import make_model_plant
    from freeswing.systems.trajectories import paper_line

    model = make_model_plant(shipped_scenario("figure9").model)
    for restarts, message in [
        (10**9, r"a whole number within 0\.\.1000 or None"),
        (True, "a whole number"),
        (1.5, "a whole"),
    ]:
        with pytest.raises(FreeswingError, match=f"restarts must be {message}"):
            ik_configuration(model.plant, model.end_effector, [0.5, -0.5], restarts=restarts)
    with pytest.raises(
        FreeswingError, match=r"num_samples must be a whole number within 2\.\.1e\+06"
    ):
        certify_source(
            ArmParameters((1.0, 1.0, 1.0), (1.0, 1.0, 1.0)), paper_line(), num_samples=10**9
        )


# The sixth fresh pass's findings left for the argument-checking layer (F4, F6, F8).
def _sixth_left_cases():
    import math

    import numpy as np

    from freeswing.diagrams.arm import hanging_configuration, joint_name, preset
    from freeswing.diagrams.initial import ik_configuration
    from freeswing.diagrams.models import chain_points, make_model_plant
    from freeswing.plots.sweeps import axis_label
    from freeswing.plots.tracking import draw_off_region_figure, legend_columns
    from freeswing.systems import CartesianPathSource, JointBrake

    model = make_model_plant(shipped_scenario("figure9").model)
    plant, ee = model.plant, model.end_effector
    params = preset("I", passive=3)
    return {
        "IK target NaN": (
            lambda: ik_configuration(plant, ee, [math.nan, 0.0]),
            "target must be finite numbers",
        ),
        "IK target of one": (
            lambda: ik_configuration(plant, ee, [0.5]),
            r"the target must hold 2 coordinates \(the end effector's axes\), got 1",
        ),
        "chain q short": (
            lambda: chain_points(plant, ee, [0.0]),
            r"q must be configurations of 3 joint positions \(one row each\), got shape \(1,\)",
        ),
        "chain q text": (lambda: chain_points(plant, ee, "abc"), "q must be finite numbers"),
        "elbow 'no'": (
            lambda: hanging_configuration(params, [0.5, 0.1], elbow_up="no"),
            "elbow_up must be true or false, got 'no'",
        ),
        "joint 0": (lambda: joint_name(0), r"number must be a whole number within 1\.\.100, got 0"),
        "joint 'x'": (
            lambda: joint_name("x"),
            r"number must be a whole number within 1\.\.100, got 'x'",
        ),
        "off-region rows": (
            lambda: draw_off_region_figure("rows", "t"),
            r"draw_off_region_figure\(\): ",
        ),
        "path m 2.5": (
            lambda: CartesianPathSource(2.5, 1.0),
            "m must be a whole number within 1..3, got 2.5",
        ),
        "path m 0": (
            lambda: CartesianPathSource(0, 1.0),
            "m must be a whole number within 1..3, got 0",
        ),
        "brake 'brake'": (
            lambda: JointBrake(plant, "brake"),
            r"JointBrake\(\): ",
        ),
        "legend width -5": (lambda: legend_columns(["a"], -5), "-5"),
        "axis label None": (lambda: axis_label(None), "must be a string, got None"),
        "pseudoinverse of a list": (
            lambda: __import__("freeswing.systems.dynamics").systems.dynamics.pseudoinverse(
                [["1.0", 2.0]]
            ),
            r"pseudoinverse\(\): D must be an array of finite numbers of shape \(m, r\), got",
        ),
        "svg depth -1": (
            lambda: __import__(
                "freeswing.diagrams.visualization"
            ).diagrams.visualization.diagram_svg(plant, max_depth=-1),
            r"max_depth must be a whole number within 1\.\.100, got -1",
        ),
        "IK passive by name": (  # one name, not its letters: the IK runs (and refuses NaN)
            lambda: ik_configuration(plant, ee, [math.nan, 0.0], passive_joints="joint3"),
            "target must be finite numbers",
        ),
        "controller field": (
            lambda: __import__("freeswing.diagrams.scenario").diagrams.scenario.scenario_controller(
                bogus=1
            ),
            "unknown field 'bogus'",
        ),
        "observer period 1 ps": (
            lambda: __import__("freeswing.diagrams.scenario").diagrams.scenario.FailureSpec(
                check_period=1e-12
            ),
            r"failure.check_period must lie within 1e-05..1e\+09 s",
        ),
        "determinant of a row": (
            lambda: __import__("freeswing.systems.dynamics").systems.dynamics.determinant(
                np.zeros((2, 3))
            ),
            r"A must be of shape \(n, n\), got shape \(2, 3\)",
        ),
    }


SIXTH_LEFT = [
    "IK target NaN", "IK target of one", "chain q short", "chain q text", "elbow 'no'",
    "joint 0", "joint 'x'", "off-region rows", "path m 2.5", "path m 0", "brake 'brake'",
    "legend width -5", "axis label None", "pseudoinverse of a list", "determinant of a row",
    "svg depth -1", "IK passive by name", "controller field", "observer period 1 ps",
]  # fmt: skip


@pytest.mark.parametrize("case", SIXTH_LEFT)
def test_the_sixth_passs_remaining_api_calls_are_one_sentence(case):
    make, message = _sixth_left_cases()[case]
    with pytest.raises(FreeswingError, match=message):
        make()


def test_a_closed_standard_output_is_one_sentence_and_exit_5():
    """`--dump-scenario >&-`: Python sets sys.stdout to None and print() wrote nothing."""
    for argv in (["run", "figure7", "--dump-scenario"], ["--help"]):
        done = subprocess.run(
            [FREESWING, *argv], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
            timeout=120, preexec_fn=lambda: os.close(1),
        )  # fmt: skip
        assert done.returncode == 5, done.stderr
        assert done.stderr.count("\n") == 1 and done.stderr.startswith("freeswing: error: ")
        assert "standard output" in done.stderr
