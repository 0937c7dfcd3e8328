"""Fresh pass 10's findings outside the sweeps: each refused in one sentence naming the
value (the API: a FreeswingError; the command line: exit 2, one line, nothing written),
and what is valid beside each still works."""

import dataclasses
import math
import shutil

import numpy as np
import pytest
from cli_helpers import assert_one_sentence, freeswing
from refusals import not_refused, remade

from freeswing.analysis.certify import PathCertificate
from freeswing.analysis.regions import cartesian_regions, region_map_for_arm
from freeswing.diagrams.arm import make_arm_plant, preset
from freeswing.diagrams.scenario import scenario_from_yaml, shipped_scenario
from freeswing.runner import run
from freeswing.systems import dynamics
from freeswing.systems.faults import FailureSupervisor
from freeswing.systems.tasks import TaskMeasurement, task_error
from freeswing.systems.trajectories import StraightLineSource


@pytest.fixture(scope="module")
def regions():
    return region_map_for_arm(preset(), resolution_deg=10.0)


def test_records_and_arrays_that_no_arm_makes_are_refused(regions):
    plant, _ = make_arm_plant(preset())
    z = np.zeros
    line = StraightLineSource([0.5, -0.5], [-0.5, 0.5], 5.0)
    cases = {
        "a mass matrix that is not symmetric": (
            lambda: dynamics.decoupling_matrix_and_drift(
                np.array([[1.0, 5.0, 0], [0, 1, 0], [0, 0, 1]]), np.ones((2, 3)), np.ones((3, 2))
            ),
            r"M must be a mass matrix \(symmetric positive definite\); it is not symmetric",
        ),
        "an indefinite mass matrix": (
            lambda: dynamics.decoupling_matrix_and_drift(
                np.diag([1.0, -1.0, 1.0]), np.ones((2, 3)), np.ones((3, 2))
            ),
            r"it is not positive definite",
        ),
        "a start that is a column": (
            lambda: StraightLineSource([[0.5, -0.5]], [[-0.5, 0.5]], 5.0),
            r"start must be one point \(a flat list of coordinates\), got \[\[0.5, -0.5\]\]",
        ),
        "times of two axes": (
            lambda: line.sample(z((2, 2))),
            r"sample\(\): times must be a number or a flat list of finite times",
        ),
        "a measurement of NaN": (
            lambda: TaskMeasurement(p=np.full(2, math.nan), velocity=z(2)),
            r"TaskMeasurement\(\): p must be finite, got array\(\[nan, nan\]\)",
        ),
        "a position measurement of five velocity rows": (
            lambda: TaskMeasurement(p=z(2), velocity=z(5)),
            r"a position task's velocity has len\(p\) \+ 0 = 2 rows, got 5",
        ),
        "a pose measurement without its angular velocity": (
            lambda: TaskMeasurement(p=z(3), velocity=z(6), R_WF=np.eye(3)),
            r"a pose task needs w_WF",
        ),
        "a check period of 0 beside told detection": (
            lambda: FailureSupervisor(plant, actuator="motor1", time=1.0, check_period=0),
            r"the check period must be",
        ),
        "a certified path outside its interval": (
            lambda: PathCertificate._make(
                certified=True,
                message="x",
                radius_range=(0.1, 0.9),
                nonsingular_interval=(0.5, 0.6),
            ),
            r"a certified path's radius_range \(0.1, 0.9\) lies inside its nonsingular_interval",
        ),
        "regions of another arm's parameters": (
            lambda: cartesian_regions(regions.singularity_map, params=preset("II", 3)),
            r"RegionMap\(\): params .* are not the arm of the singularity map: at q = ",
        ),
        "a region map given another passive joint": (
            lambda: remade(regions, params=preset("I", 2)),
            r"are not the arm of the singularity map",
        ),
    }
    assert not_refused(cases) == []
    # What is valid still is: a mass matrix, one point, one time, a measurement, the
    # map's own parameters and those of the same arm in the other plane (D is the same).
    D, _ = dynamics.decoupling_matrix_and_drift(np.eye(3), np.ones((2, 3)), np.ones((3, 2)))
    assert D.tolist() == [[3.0, 3.0], [3.0, 3.0]]
    p, _, _ = line.sample(0.0)
    assert p.tolist() == [[0.5, -0.5]]
    measured = TaskMeasurement(p=z(2), velocity=np.ones(2))
    assert task_error(
        dynamics.EndEffector(plant.GetFrameByName("link3"), np.array([1.0, 0, 0])),
        measured,
        np.array([1.0, 0.0, 0.0, 0.0]),
        z(2),
    ).tolist() == [1.0, 0.0, -1.0, -1.0, 0.0, 0.0]
    vertical = dataclasses.replace(preset(), plane="vertical")
    assert remade(regions, params=vertical).params.plane == "vertical"


def test_a_scenario_changed_behind_its_checks_is_refused_not_an_exit():
    scenario = dataclasses.replace(shipped_scenario("figure7"), hold_time=0.0)
    object.__setattr__(scenario, "hold_time", math.nan)  # Drake asserted: SystemExit
    with pytest.raises(dynamics.FreeswingError, match="hold_time must be a finite number"):
        run(scenario)


def test_a_date_in_a_scenario_is_text_as_in_yaml_1_2():
    assert scenario_from_yaml("name: 2001-01-01\n").name == "2001-01-01"
    with pytest.raises(dynamics.FreeswingError, match="hold_time must be a number, got '2001"):
        scenario_from_yaml("hold_time: 2001-01-01\n")


def test_command_line_mistakes_are_named(tmp_path):
    out = tmp_path / "o"
    result = freeswing("--frobnicate")
    assert_one_sentence(result, "unrecognized arguments: --frobnicate")
    result = freeswing("run", "figure7", "--set", "path.t_final[0]=1", "--out", out)
    assert_one_sentence(result, "path.t_final[0]: index [0] needs a list, and the field is 5.0")
    result = freeswing("failure", "ur5_failure", "--joint", "2", "--at", "1", "--out", out)
    assert_one_sentence(result, "--joint, --at describe the paper's arm and apply only without")
    assert not out.exists()


ACROBOT = ["run", "acrobot", "--set", "path.t_final=0.3"]


@pytest.mark.parametrize(
    "override",
    [
        "model.passive_joints=[shoulder, elbow]",  # every joint passive
        "model.locked_joints={elbow: 0.1}",  # the only motor's joint locked
    ],
)
def test_too_few_live_actuators_on_a_model_file_names_assumption_1(tmp_path, override):
    result = freeswing(*ACROBOT, "--set", override, "--out", tmp_path / "o")
    assert_one_sentence(
        result, "the plant has r = 0 actuated joints but 1 controlled coordinate (z)"
    )
    assert not (tmp_path / "o").exists()


ACROBOT_URDF = """<robot name="a">
  <link name="base_link"/>
  <link name="upper"><inertial><mass value="{m}"/><origin xyz="0 0 -0.5"/>
    <inertia ixx="{i}" iyy="{i}" izz="{i}" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="lower"><inertial><mass value="{m}"/><origin xyz="0 0 -1"/>
    <inertia ixx="{i}" iyy="{i}" izz="{i}" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="fix" type="fixed"><parent link="world"/><child link="base_link"/></joint>
  <joint name="shoulder" type="continuous"><parent link="base_link"/><child link="upper"/>
    <axis xyz="0 1 0"/></joint>
  <joint name="elbow" type="continuous"><parent link="upper"/><child link="lower"/>
    <origin xyz="0 0 -1"/><axis xyz="0 1 0"/></joint>
  <transmission type="SimpleTransmission" name="t"><actuator name="elbow_motor"/>
    <joint name="elbow"/><mechanicalReduction>1</mechanicalReduction></transmission>
</robot>
"""
ACROBOT_SCENARIO = (
    "model: !ModelFile {{file: {file}, package_map: {{{packages}}}, passive_joints: [shoulder],"
    " end_effector_frame: lower, end_effector_point: [0, 0, -1], axes: z}}\n"
    "path: {{start: [-1.9], end: [-1.6], t_final: 0.3}}\ninitial: {{rule: ik, seed: [0.1, 0.3]}}\n"
)


def test_a_model_without_mass_is_named(tmp_path):
    (tmp_path / "a.urdf").write_text(ACROBOT_URDF.format(m=0, i=0))
    (tmp_path / "s.yaml").write_text(ACROBOT_SCENARIO.format(file="a.urdf", packages=""))
    result = freeswing("run", tmp_path / "s.yaml", "--out", tmp_path / "o")
    assert_one_sentence(
        result, "has a singular mass matrix (links of zero mass: base_link, upper, lower)"
    )
    (tmp_path / "a.urdf").write_text(ACROBOT_URDF.format(m=1, i=0.01))
    result = freeswing("run", tmp_path / "s.yaml", "--out", tmp_path / "o", "--quiet")
    assert result.code == 0, result.err


def test_a_package_folder_is_relative_to_the_scenario_file(tmp_path):
    # Two packages of one name: the scenario's beside it, a decoy in the working folder.
    for folder, mass in ((tmp_path / "scenario", 1), (tmp_path / "cwd", 0)):
        (folder / "mypkg").mkdir(parents=True)
        (folder / "mypkg" / "a.urdf").write_text(ACROBOT_URDF.format(m=mass, i=0.01 * mass))
    (tmp_path / "scenario" / "s.yaml").write_text(
        ACROBOT_SCENARIO.format(file="package://mypkg/a.urdf", packages="mypkg: mypkg")
    )
    result = freeswing(
        "run", tmp_path / "scenario" / "s.yaml", "--out", tmp_path / "o", "--quiet",
        cwd=tmp_path / "cwd",
    )  # fmt: skip
    assert result.code == 0, result.err  # the decoy (massless) would be refused
    shutil.rmtree(tmp_path / "scenario" / "mypkg")
    result = freeswing(
        "run", tmp_path / "scenario" / "s.yaml", "--out", tmp_path / "p", cwd=tmp_path / "cwd"
    )
    assert_one_sentence(result, "is not a folder")


def test_an_interrupt_that_an_import_turned_into_another_error_is_the_interrupt(capsys):
    import argparse

    from freeswing.scenarios.common import execute

    def interrupted_import(args):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise ImportError("initialization failed") from None  # as matplotlib's Agg does

    def chained(args):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise ImportError("initialization failed")  # noqa: B904 - the context is the point

    assert execute(chained, argparse.Namespace()) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "interrupted" in err[0] and "Traceback" not in err[0]
    # Without the interrupt behind it (from None cuts the cause, not the context) ...
    assert execute(interrupted_import, argparse.Namespace()) == 130
    capsys.readouterr()

    def bug(args):
        raise ValueError("a bug is shown whole")

    with pytest.raises(ValueError, match="a bug is shown whole"):
        execute(bug, argparse.Namespace())
