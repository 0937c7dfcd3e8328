"""Fresh pass 11's findings outside the sweeps: each refused in one sentence naming the
value, and what is valid beside each still works."""

import dataclasses
import math

import numpy as np
import pytest
from cli_helpers import assert_one_sentence, freeswing
from refusals import not_refused, remade

from freeswing.analysis.certify import certify_path
from freeswing.analysis.regions import cartesian_regions, region_map_for_arm
from freeswing.diagrams.arm import make_arm_plant, preset
from freeswing.diagrams.closed_loop import Log
from freeswing.diagrams.scenario import (
    FailureSpec,
    InitialState,
    ModelFile,
    Payload,
    PlanarArmModel,
    SensingSettings,
    WaypointsPath,
    dump_scenario,
    read_scenario,
    scenario_from_yaml,
)
from freeswing.systems.dynamics import calc_decoupling_terms, singularity_measure
from freeswing.systems.faults import MomentumObserver, saturation_counts
from freeswing.systems.sensing import JointStateSensor


@pytest.fixture(scope="module")
def regions():
    return region_map_for_arm(preset(), resolution_deg=10.0)


def test_values_no_arm_or_run_makes_are_refused(regions):
    plant, arm = make_arm_plant(preset())
    fast = plant.CreateDefaultContext()
    plant.SetVelocities(fast, [1e200, 0.0, 0.0])
    smap = regions.singularity_map
    log = Log._make(*(np.zeros((2, k)) if k else np.zeros(2) for k in (0, 3, 3, 3, 4, 0, 3)))
    cases = {
        "a workspace past the map's reach": (
            lambda: cartesian_regions(smap, workspace_radius=(0.0, 1e9)),
            r"workspace_radius \(0.0, 1000000000.0\) m must lie within the tip radii the map",
        ),
        "a log of NaN positions": (
            lambda: remade(log, q=log.q * math.nan),
            r"Log\(\): q must be finite",
        ),
        "velocity terms past the floats": (
            lambda: calc_decoupling_terms(plant, fast, arm.end_effector),
            r"terms\(\): the velocity terms at this state pass the float range",
        ),
        "a saturation log of NaN": (
            lambda: saturation_counts(np.full((3, 2), math.nan)),
            r"saturated_log must hold 0/1",
        ),
        "a measure past the floats": (
            lambda: singularity_measure(np.array([[1e300, 0.0], [0.0, 1e300]])),
            r"singularity_measure\(\): det\(D D\^T\) leaves the float range",
        ),
        "1,002 waypoints, more than a file may hold": (
            lambda: WaypointsPath(points=[[0.5 + 1e-4 * i, 0.0] for i in range(1002)]),
            r"path.points holds 1,002 waypoints, more than a list's 1,000",
        ),
        "a waypoint twice": (
            lambda: WaypointsPath(points=[[0.5, 0.0], [0.5, 0.0], [0.0, 0.5]]),
            r"path.points\[0\] and path.points\[1\] are the same point \[0.5, 0.0\]",
        ),
        "an observer gain of 1e300": (
            lambda: FailureSpec(observer_gain=1e300),
            r"failure.observer_gain must be at most 1e\+06 1/s",
        ),
        "an observer system of gain 1e300": (
            lambda: MomentumObserver(plant, 1e300),
            r"the observer gain must be at most 1e\+06 1/s",
        ),
        "a noise of 1e300": (
            lambda: SensingSettings(position_std=[1e300]),
            r"sensing.position_std must be at most 1e\+06",
        ),
        "a sensor's noise of 1e300": (
            lambda: JointStateSensor(plant, 0.001, velocity_std=[1e300] * 3),
            r"velocity_std must be at most 1e\+06",
        ),
        "a start at 1e300 rad/s": (
            lambda: InitialState(v0=[1e300, 0.0, 0.0]),
            r"initial.v0\[0\] must lie within \+-1e\+06 \(rad/s or m/s\), got 1e\+300",
        ),
        "a payload's centre of mass at 1e300 m": (
            lambda: Payload(frame="tip", mass=1.0, center_of_mass=[1e300, 0.0, 0.0]),
            r"model.payload.center_of_mass must lie within \+-1e\+06 m",
        ),
        "a mapping of the wrong values": (
            lambda: ModelFile(file="a.urdf", locked_joints={"j": "a"}),
            r"model.locked_joints must be a mapping of strings to numbers, got \{'j': 'a'\}",
        ),
        "an empty scenario name": (
            lambda: read_scenario(""),
            r"the scenario must name a file or a shipped scenario, got ''",
        ),
        "a controller model of two joints": (
            lambda: scenario_from_yaml("controller_model: {lengths: [1, 1], masses: [1, 1]}\n"),
            r"^scenario_from_yaml\(\): controller_model: unknown passive joint 3: "
            r"this arm has joints 1..2",
        ),
    }
    assert not_refused(cases) == []
    # What is valid still is: the map's own reach, and a path inside it certified.
    inside = cartesian_regions(smap, workspace_radius=regions.workspace_radius)
    assert certify_path(inside, [[0.3, 0.0], [0.35, 0.0]]).certified
    assert saturation_counts([[1, 0], [1, 1]]).tolist() == [2, 1]
    assert singularity_measure(np.eye(2)) == 1.0
    # 1,000 waypoints are taken, and the scenario holding them reloads from its YAML.
    path = WaypointsPath(points=[[0.5 + 1e-4 * i, 0.0] for i in range(1000)], t_final=5.0)
    scenario = dataclasses.replace(read_scenario("figure7"), path=path)
    assert scenario_from_yaml(dump_scenario(scenario)).path == path


def test_a_list_field_given_an_array_or_a_tuple_holds_the_list():
    # An array's == is elementwise: two scenarios could not be compared.
    assert PlanarArmModel(lengths=np.array([1.0, 1.0, 1.0])) == PlanarArmModel()
    assert PlanarArmModel(masses=(1.0, 1.0, 1.0)) == PlanarArmModel()
    assert InitialState(q0=np.array([0.1, 0.2])).q0 == [0.1, 0.2]


URDF = """<robot name="r">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/><origin xyz="0.5 0 0"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l2"><inertial><mass value="1"/><origin xyz="0.5 0 0"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="fix" type="fixed"><parent link="world"/><child link="base"/></joint>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit effort="10" lower="-3" upper="3" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="1 0 0"/>
    <axis xyz="0 0 1"/><limit effort="10" lower="{lower}" upper="{upper}" velocity="1"/></joint>
</robot>
"""
SCENARIO = (
    "model: !ModelFile {{file: m.urdf, actuators: from_limits, passive_joints: [{passive}],"
    " end_effector_frame: l2, end_effector_point: [1, 0, 0], axes: {axes}{extra}}}\n"
    "path: !LinePath {{start: {start}, end: {end}, t_final: 0.2}}\ncertify: skip\n"
)


def _scenario(
    tmp_path, *, lower=-3, upper=3, axes="x", start="[1.5]", end="[1.6]", extra="", passive=""
):
    (tmp_path / "m.urdf").write_text(URDF.format(lower=lower, upper=upper))
    (tmp_path / "s.yaml").write_text(
        SCENARIO.format(axes=axes, start=start, end=end, extra=extra, passive=passive)
    )
    return tmp_path / "s.yaml"


def test_model_file_mistakes_are_named(tmp_path):
    out = tmp_path / "o"
    result = freeswing("run", _scenario(tmp_path, lower=0, upper=0), "--out", out)
    assert_one_sentence(result, "joint 'j2' has equal limits [0, 0], so it cannot move")
    locked = _scenario(tmp_path, extra=", locked_joints: {j2: 100}")
    result = freeswing("run", locked, "--out", out)
    assert_one_sentence(result, "model.locked_joints.j2 = 100 lies outside the joint's limits")
    # A task row no joint moves: certification names it (joint 1 passive, so it runs) ...
    flat = _scenario(tmp_path, axes="z", start="[0.0]", end="[0.1]", passive="j1")
    flat.write_text(flat.read_text().replace("certify: skip", "certify: record"))
    result = freeswing("run", flat, "--out", out)
    assert_one_sentence(result, "the task coordinate z does not move with any joint")
    assert not out.exists()
    # ... and without a passive joint (nothing to certify) the start is a singularity, named:
    # the posture term's damped inverse stays finite where D = 0 (it was NaN).
    flat = _scenario(tmp_path, axes="z", start="[0.0]", end="[0.1]")
    result = freeswing("run", flat, "--out", out)
    assert result.code == 3 and "dynamic singularity at t = 0.0000 s" in result.err, result.err
    result = freeswing("run", _scenario(tmp_path), "--out", out, "--quiet")
    assert result.code == 0, result.err


def test_the_controller_names_an_actuation_that_overflows_mid_run():
    """A scenario bounds every input, so the controller's own overflow sentence is
    reached here by a state set by hand: at t = 1.5 s, v = 1e200 rad/s."""
    from pydrake.systems.framework import DiagramBuilder

    from freeswing.systems.controller import CartesianUnderactuatedController
    from freeswing.systems.dynamics import FreeswingError

    plant, arm = make_arm_plant(preset())
    builder = DiagramBuilder()
    law = builder.AddSystem(CartesianUnderactuatedController(plant, arm.end_effector))
    for name in ("estimated_state", "desired_state", "desired_acceleration"):
        builder.ExportInput(law.GetInputPort(name), name)
    builder.ExportOutput(law.GetOutputPort("actuation"), "actuation")
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    context.SetTime(1.5)
    diagram.get_input_port(0).FixValue(context, [0.1, 0.5, 0.3, 1e200, 0.0, 0.0])
    diagram.get_input_port(1).FixValue(context, np.zeros(4))
    diagram.get_input_port(2).FixValue(context, np.zeros(2))
    with np.errstate(all="ignore"):
        with pytest.raises(FreeswingError, match=r"the actuation overflowed at t = 1.5000 s"):
            diagram.get_output_port(0).Eval(context)
    diagram.get_input_port(0).FixValue(context, [0.1, 0.5, 0.3, 0.0, 0.0, 0.0])
    assert np.isfinite(diagram.get_output_port(0).Eval(context)).all()
