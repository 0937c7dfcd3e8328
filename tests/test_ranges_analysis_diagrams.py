"""Ranges and shapes of freeswing.analysis and freeswing.diagrams, as the layer checks them.

Each bad value or shape (a negative or huge count, NaN, a reversed interval, an array
of the wrong size, a part of another plant, an unknown choice, a missing file) is one
FreeswingError sentence naming the argument and the value: never a raw numpy, Drake or
Python exception, a silently wrong result, a hang or a MemoryError. The valid inputs
beside them still give the values computed by hand."""

import math

import numpy as np
import pytest
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import SimulatorConfig
from pydrake.systems.framework import DiagramBuilder

from freeswing.analysis.certify import (
    certify_path,
    certify_scenario,
    certify_source,
    check_scenario,
    error_response,
    sample_path_evidence,
)
from freeswing.analysis.regions import (
    RegionCache,
    cartesian_regions,
    complement_intervals,
    merge_intervals,
    planar_chain_workspace,
    region_map_for_plant,
)
from freeswing.analysis.singularity import (
    cell_reduce,
    check_eps,
    check_resolution,
    joints_to_sample,
    singularity_map,
)
from freeswing.diagrams.arm import (
    ArmParameters,
    add_planar_arm,
    forward_kinematics,
    hanging_configuration,
    joint_name,
    make_arm_plant,
    preset,
)
from freeswing.diagrams.closed_loop import add_cartesian_controller, add_closed_loop
from freeswing.diagrams.initial import ik_configuration, initial_state, orientation_miss
from freeswing.diagrams.meshes import convert, drake_ready_urdf, needs_conversion
from freeswing.diagrams.models import (
    MAX_CONFIGURATIONS,
    chain_points,
    frame_rotations,
    make_model_plant,
    resolve_package_folder,
    task_positions,
)
from freeswing.diagrams.paths import make_source
from freeswing.diagrams.scenario import (
    PlanarArmModel,
    axis_indices,
    load_scenario,
    load_typed,
    read_scenario,
    shipped_scenario,
)
from freeswing.diagrams.stepping import StepMonitor, advance, new_simulator, set_initial_state
from freeswing.diagrams.visualization import diagram_svg, external_resources, path_points_xy
from freeswing.systems.arguments import FreeswingError
from freeswing.systems.dynamics import EndEffector

PARAMS = preset()
PLANT, ARM = make_arm_plant(PARAMS)
EE = ARM.end_effector
# A 4-joint arm: its parts are another plant's.
PLANT4, ARM4 = make_arm_plant(
    preset(lengths=(1.0, 1.0, 1.0, 1.0), masses=(1.0, 1.0, 1.0, 1.0), passive=4)
)
EE4 = ARM4.end_effector
SC = shipped_scenario("figure7")
SMAP = singularity_map(PLANT, EE, resolution_deg=10.0)
ROTATION_Z = RotationMatrix.MakeZRotation(0.3).matrix()


def _built_loop():
    builder = DiagramBuilder()
    loop = add_closed_loop(builder, SC)
    return loop, builder.Build()


def _monitor(loop, plant=None):
    return StepMonitor(
        loop,
        loop.plant if plant is None else plant,
        threshold=1e-7,
        exact=True,
        guard=SC.guard,
        max_wall_seconds=10.0,
        stall_seconds=5.0,
        duration=0.1,
    )


def _add_controller_to_new_builder(**kwargs):
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(0.0))
    arm = add_planar_arm(plant, PARAMS)
    plant.Finalize()
    args = {"end_effector": arm.end_effector, "source": make_source(SC.path), **kwargs}
    add_cartesian_controller(builder, plant, args.pop("end_effector"), args.pop("source"))
    return builder, plant, arm, args


def _twice_named(name):
    builder, plant, arm, _ = _add_controller_to_new_builder()
    add_cartesian_controller(builder, plant, arm.end_effector, make_source(SC.path), name=name)


def _controller_with(**kwargs):
    builder, plant, arm, _ = _add_controller_to_new_builder()
    ee = kwargs.pop("end_effector", arm.end_effector)
    add_cartesian_controller(builder, plant, ee, make_source(SC.path), name="second", **kwargs)


def _arm_twice():
    plant = MultibodyPlant(0.0)
    add_planar_arm(plant, PARAMS)
    add_planar_arm(plant, PARAMS)


def _advance_backwards():
    loop, diagram = _built_loop()
    simulator = new_simulator(diagram, loop.plant, [0.1, 0.5, 0.3], None, SimulatorConfig())
    advance(simulator, _monitor(loop), 0.02)
    advance(simulator, _monitor(loop), 0.01)


def _simulator_with(**config):
    loop, diagram = _built_loop()
    new_simulator(diagram, loop.plant, [0.1, 0.5, 0.3], None, SimulatorConfig(**config))


def _monitor_of_another_plant():
    loop, _ = _built_loop()
    _monitor(loop, PLANT)


def _initial_state_with(start_point):
    initial_state(SC, make_model_plant(SC.model), start_point)


CASES = {
    # analysis: counts, bools, choices, sizes, intervals, another plant's parts.
    "resolution True": (
        lambda: check_resolution(True),
        r"^check_resolution\(\): resolution_deg must be a finite number, got True$",
    ),
    "eps True": (lambda: check_eps(True), r"^check_eps\(\): eps must be a finite number, got True"),
    "kept -1": (
        lambda: RegionCache(kept=-1),
        r"^RegionCache\(\): kept must be a whole number within 1\.\.1000, got -1$",
    ),
    "kept 0": (lambda: RegionCache(kept=0), r"kept must be a whole number within 1\.\.1000, got 0"),
    "chunk -1": (
        lambda: singularity_map(PLANT, EE, resolution_deg=10.0, chunk_samples=-1),
        r"^singularity_map\(\): chunk_samples must be a whole number within 1\.\.1e\+07, got -1$",
    ),
    "chunk 0": (
        lambda: singularity_map(PLANT, EE, resolution_deg=10.0, chunk_samples=0),
        r"chunk_samples must be a whole number within 1\.\.1e\+07, got 0",
    ),
    "max_samples 1e15": (
        lambda: singularity_map(PLANT, EE, max_samples=10**15),
        r"max_samples must be a whole number within 1\.\.2e\+07, got 1000000000000000",
    ),
    "map method": (
        lambda: singularity_map(PLANT, EE, method="bogus"),
        r"method must be one of 'auto', 'trig', 'loop', got 'bogus'",
    ),
    "map resolution True": (
        lambda: singularity_map(PLANT, EE, resolution_deg=True),
        r"resolution_deg must be a finite number, got True",
    ),
    "map of another plant's end effector": (
        lambda: singularity_map(PLANT, EE4, resolution_deg=10.0),
        r"^singularity_map\(\): end_effector is an EndEffector of another plant or system",
    ),
    "joints of another plant's end effector": (
        lambda: joints_to_sample(PLANT, EE4),
        r"^joints_to_sample\(\): end_effector is an EndEffector of another plant",
    ),
    "regions of another plant's end effector": (
        lambda: region_map_for_plant(PLANT, EE4),
        r"^region_map_for_plant\(\): end_effector is an EndEffector of another plant",
    ),
    "evidence seeds -1": (
        lambda: sample_path_evidence(PLANT, EE, [[0.5, 0.5]], seeds=-1),
        r"^sample_path_evidence\(\): seeds must be a whole number within 1\.\.10000, got -1$",
    ),
    "evidence seeds 0": (
        lambda: sample_path_evidence(PLANT, EE, [[0.5, 0.5]], seeds=0),
        r"seeds must be a whole number within 1\.\.10000, got 0",
    ),
    "evidence points a scalar": (
        lambda: sample_path_evidence(PLANT, EE, -1),
        r"^sample_path_evidence\(\): points must be an array of finite numbers of shape "
        r"\(k, m\), got -1$",
    ),
    "evidence points of 3 coordinates": (
        lambda: sample_path_evidence(PLANT, EE, [[0.5, 0.5, 0.5]]),
        r"points must be path points of 2 coordinates \(the end effector's axes xy\)",
    ),
    "evidence rotations not rotations": (
        lambda: sample_path_evidence(PLANT, EE, [[0.5, 0.5]], rotations=[2 * np.eye(3)]),
        r"rotations\[0\] must be a rotation",
    ),
    "evidence rotations one too many": (
        lambda: sample_path_evidence(PLANT, EE, [[0.5, 0.5]], rotations=[np.eye(3)] * 2),
        r"rotations must be of shape \(k, 3, 3\) with k = 1 as in points",
    ),
    "evidence budget -1 s": (
        lambda: sample_path_evidence(PLANT, EE, [[0.5, 0.5]], max_seconds=-1.0),
        r"max_seconds must be a finite number > 0 and <= 3600, got -1\.0",
    ),
    "evidence of another plant's end effector": (
        lambda: sample_path_evidence(PLANT, EE4, [[0.5, 0.5]]),
        r"end_effector is an EndEffector of another plant",
    ),
    "certify evidence points -1": (
        lambda: certify_scenario(SC, evidence_points=-1),
        r"^certify_scenario\(\): evidence_points must be a whole number within 1\.\.10000, "
        r"got -1$",
    ),
    "certify evidence seeds -1": (
        lambda: certify_scenario(SC, evidence_seeds=-1),
        r"evidence_seeds must be a whole number within 1\.\.10000, got -1",
    ),
    "certify evidence seeds 1e15": (
        lambda: certify_scenario(SC, evidence_seeds=10**15),
        r"evidence_seeds must be a whole number within 1\.\.10000, got 1000000000000000",
    ),
    "certify resolution -1": (
        lambda: certify_scenario(SC, resolution_deg=-1.0),
        r"the map resolution must be a positive finite number of degrees, got -1\.0",
    ),
    "check_scenario bogus keyword": (
        lambda: check_scenario(SC, bogus=1),
        r"^check_scenario\(\): got an unexpected keyword argument 'bogus'$",
    ),
    "check_scenario seeds 1e15": (
        lambda: check_scenario(SC, evidence_seeds=10**15),
        r"^check_scenario\(\): evidence_seeds must be a whole number within 1\.\.10000",
    ),
    "certify_source one sample": (
        lambda: certify_source(PARAMS, make_source(SC.path), num_samples=1),
        r"num_samples must be a whole number within 2\.\.1e\+06, got 1",
    ),
    "certify_path times decreasing": (
        lambda: certify_path(cartesian_regions(SMAP), [[1.5, 0.0], [1.6, 0.0]], [1.0, 0.5]),
        r"the path's times must not decrease, got t = 1 then 0\.5 s",
    ),
    "cell sizes": (
        lambda: cell_reduce(np.zeros((3, 3), bool), [True]),
        r"sample_values must have one axis per entry of periodic \(1\), none empty, got "
        r"shape \(3, 3\)",
    ),
    "cell skip 5": (
        lambda: cell_reduce(np.zeros((3, 3)), [True, True], skip=5),
        r"skip must be an axis of sample_values \(0\.\.1\), got 5",
    ),
    "cell too few samples": (
        lambda: cell_reduce(np.zeros((1, 3)), [False, True]),
        r"sample_values has too few samples along axis 0",
    ),
    "merge sizes differ": (
        lambda: merge_intervals(np.array([1.0]), np.array([0.0, 0.0])),
        r"lo and hi must hold as many numbers \(one interval each\), got 1 and 2",
    ),
    "merge lo > hi": (
        lambda: merge_intervals([2.0], [1.0]),
        r"interval 0 is reversed: lo must be <= hi, got lo = 2\.0 > hi = 1\.0",
    ),
    "merge NaN": (lambda: merge_intervals([math.nan], [1.0]), r"lo must be"),
    "complement reversed outer": (
        lambda: complement_intervals((1.0, 0.0), []),
        r"outer must be an interval \(lo, hi\) with lo <= hi, got \(1\.0, 0\.0\)",
    ),
    "complement NaN outer": (
        lambda: complement_intervals((0.0, math.nan), []),
        r"^complement_intervals\(\): outer must be a tuple of 2 \(a finite number, a finite "
        r"number\), got \(0\.0, nan\)$",
    ),
    "complement unsorted": (
        lambda: complement_intervals((0.0, 5.0), [(3.0, 4.0), (1.0, 2.0)]),
        r"intervals must be sorted by their lower ends",
    ),
    "complement reversed interval": (
        lambda: complement_intervals((0.0, 5.0), [(2.0, 1.0)]),
        r"intervals\[0\] must be an interval \(lo, hi\) with lo <= hi, got \(2\.0, 1\.0\)",
    ),
    "regions reversed workspace": (
        lambda: cartesian_regions(SMAP, workspace_radius=(2.0, 1.0)),
        r"workspace_radius must be an interval \(lo, hi\) with lo <= hi, got \(2\.0, 1\.0\)",
    ),
    "regions negative workspace": (
        lambda: cartesian_regions(SMAP, workspace_radius=(-1.0, 1.0)),
        r"^cartesian_regions\(\): workspace_radius must be a tuple of 2 \(a finite number >= 0",
    ),
    "regions method without a workspace": (
        lambda: cartesian_regions(SMAP, workspace_method="bogus"),
        r"workspace_method says where a given workspace_radius comes from; got 'bogus' "
        r"without a workspace_radius",
    ),
    "workspace of a matrix": (
        lambda: planar_chain_workspace(np.ones((2, 2))),
        r"lengths must be the links' lengths \(m\), got array",
    ),
    "error response kp -1": (
        lambda: error_response([0.0, 1.0], [0.1], [0.0], -1.0, 2.0),
        r"kp must be gains > 0, got \[-1\.0\]",
    ),
    "error response times 1e10": (
        lambda: error_response([0.0, 1e10], [0.1], [0.0], 1.0, 2.0),
        r"times must lie within -1e\+09\.\.1e\+09 s",
    ),
    # diagrams
    "axes abc": (
        lambda: axis_indices("abc"),
        r"axes must be one to three of the letters x, y, z, each at most once, got 'abc'",
    ),
    "axes q": (lambda: axis_indices("q"), r"of the letters x, y, z, each at most once, got 'q'"),
    "axes xx": (lambda: axis_indices("xx"), r"each at most once, got 'xx'"),
    "axes empty": (lambda: axis_indices(""), r"each at most once, got ''"),
    "path points -1": (
        lambda: path_points_xy(make_source(SC.path), -1),
        r"^path_points_xy\(\): count must be a whole number within 1\.\.1e\+06, got -1$",
    ),
    "path points 1e15": (
        lambda: path_points_xy(make_source(SC.path), 10**15),
        r"count must be a whole number within 1\.\.1e\+06, got 1000000000000000",
    ),
    "rotations of 10^6 + 1 rows": (
        lambda: frame_rotations(PLANT, EE, np.zeros((MAX_CONFIGURATIONS + 1, 3))),
        r"q must be at most 1,000,000 configurations, got 1,000,001",
    ),
    "planar kinematics of 10^6 + 1 rows": (
        lambda: forward_kinematics(PARAMS, np.zeros((MAX_CONFIGURATIONS + 1, 3))),
        r"q must be at most 1,000,000 configurations, got 1,000,001",
    ),
    "tips of another plant's end effector": (
        lambda: task_positions(PLANT, EE4, [0.0, 0.0, 0.0]),
        r"^task_positions\(\): end_effector is an EndEffector of another plant",
    ),
    "chain of another plant's end effector": (
        lambda: chain_points(PLANT, EE4, [0.0, 0.0, 0.0]),
        r"^chain_points\(\): end_effector is an EndEffector of another plant",
    ),
    "damping of one link for three": (
        lambda: ArmParameters(lengths=(1.0,) * 3, masses=(1.0,) * 3, damping=(1.0,)),
        r"joint damping must be one number or 3 \(one per joint\), got \(1\.0,\)",
    ),
    "damping 1e300": (
        lambda: ArmParameters(lengths=(1.0,) * 3, masses=(1.0,) * 3, damping=1e300),
        r"joint damping must lie within 0\.\.1e\+06 N m s/rad, got 1e\+300",
    ),
    "gravity text": (
        lambda: ArmParameters(lengths=(1.0,) * 3, masses=(1.0,) * 3, gravity="x"),
        r"gravity must be a number, got 'x'",
    ),
    "gravity 1e300": (
        lambda: ArmParameters(lengths=(1.0,) * 3, masses=(1.0,) * 3, gravity=1e300),
        r"gravity must lie within 0\.\.10000 m/s\^2, got 1e\+300",
    ),
    "passive None": (
        lambda: ArmParameters(lengths=(1.0,) * 3, masses=(1.0,) * 3, passive=None),
        r"passive must be joint numbers or names \(joint1\.\.joint3\), got None",
    ),
    "plane an array": (
        lambda: ArmParameters(lengths=(1.0,) * 3, masses=(1.0,) * 3, plane=np.zeros(2)),
        r"unknown plane array",
    ),
    "joint 0": (lambda: joint_name(0), r"number must be a whole number within 1\.\.100, got 0"),
    "joint 1e15": (lambda: joint_name(10**15), r"number must be a whole number within 1\.\.100"),
    "an arm twice on one plant": (_arm_twice, r"the plant holds a planar arm already"),
    "orientation of scalars": (
        lambda: orientation_miss(EE, -1, -1),
        r"R_WF must be a rotation \(a RotationMatrix, or an orthonormal 3 x 3 matrix with "
        r"det \+1\), got -1",
    ),
    "orientation target not a rotation": (
        lambda: orientation_miss(EE, np.eye(3), 2 * np.eye(3)),
        r"R_target must be a rotation",
    ),
    "IK restarts -1": (
        lambda: ik_configuration(PLANT, EE, [1.5, 0.5], restarts=-1),
        r"restarts must be a whole number within 0\.\.1000 or None, got -1",
    ),
    "IK passive joint unknown": (
        lambda: ik_configuration(PLANT, EE, [1.5, 0.5], passive_joints="bogus"),
        r"passive_joints names no joint of the plant: 'bogus'",
    ),
    "IK rotation not a rotation": (
        lambda: ik_configuration(PLANT, EE, [1.5, 0.5], rotation=np.zeros((3, 3))),
        r"rotation must be a rotation",
    ),
    "IK seed a scalar": (
        lambda: ik_configuration(PLANT, EE, [1.5, 0.5], seed=1.0),
        r"initial\.seed needs 3 joint positions, got 1",
    ),
    "IK of another plant's end effector": (
        lambda: ik_configuration(PLANT, EE4, [1.5, 0.5]),
        r"^ik_configuration\(\): end_effector is an EndEffector of another plant",
    ),
    "start point of 3 coordinates": (
        lambda: _initial_state_with([1.5, 0.5, 0.0]),
        r"start_point must hold 2 numbers, got 3",
    ),
    "state of another arm's model": (
        lambda: initial_state(
            SC,
            make_model_plant(
                PlanarArmModel(lengths=[1.0] * 4, masses=[1.0] * 4, passive_joints=[4])
            ),
            [1.5, 0.5],
        ),
        r"model must be built from the scenario's model",
    ),
    "hanging at 1e300 m": (
        lambda: hanging_configuration(PARAMS, [1e300, 0.0]),
        r"start point \(1e\+300, 0\) m is out of reach",
    ),
    "package pip: without a name": (
        lambda: resolve_package_folder("a", "pip:"),
        r"'pip:' must name a Python distribution",
    ),
    "scenario file with a NUL": (
        lambda: load_scenario("/tmp/a\0b.yaml"),
        r"the scenario file name '/tmp/a\\x00b\.yaml' holds a NUL character",
    ),
    "scenario name with a NUL": (
        lambda: read_scenario("a\0b"),
        r"holds a NUL character",
    ),
    "svg timeout -1": (
        lambda: diagram_svg(PLANT, timeout=-1.0),
        r"^diagram_svg\(\): timeout must be a finite number > 0 and <= 1e\+09, got -1\.0$",
    ),
    "svg depth -1": (
        lambda: diagram_svg(PLANT, max_depth=-1),
        r"max_depth must be a whole number within 1\.\.100, got -1",
    ),
    "conversion of a missing file": (
        lambda: needs_conversion("/nonexistent.urdf"),
        r"the URDF file '/nonexistent\.urdf' does not exist",
    ),
    "conversion of a folder": (
        lambda: needs_conversion("/tmp"),
        r"the URDF file '/tmp' is a folder, not a file",
    ),
    "drake-ready without a package map": (
        lambda: drake_ready_urdf("/nonexistent.urdf", None),
        r"package_map must be a PackageMap, got None",
    ),
    "convert to STL": (
        lambda: convert("/nonexistent.stl", ".stl"),
        r"target must be one of '\.gltf', '\.obj', got '\.stl'",
    ),
    "convert a missing mesh": (
        lambda: convert("/nonexistent.stl", ".obj"),
        r"the mesh file '/nonexistent\.stl' does not exist",
    ),
    "state in another plant's context": (
        lambda: set_initial_state(PLANT, PLANT4.CreateDefaultContext(), [0.0, 0.0, 0.0]),
        r"^set_initial_state\(\): plant_context is a Context of another plant or system, "
        r"not of the plant given$",
    ),
    "schema a list": (
        lambda: load_typed(list, "a: 1"),
        r"schema must be one of the scenario's dataclasses",
    ),
    "controller end effector of another plant": (
        lambda: _controller_with(end_effector=EE4),
        r"^add_cartesian_controller\(\): end_effector is an EndEffector of another plant",
    ),
    "controller plant without its end effector": (
        lambda: _controller_with(control_plant=PLANT),
        r"give control_plant and control_end_effector together",
    ),
    "controller of another arm": (
        lambda: _controller_with(control_plant=PLANT4, control_end_effector=EE4),
        r"the controller's model has 8 states and 3 actuators, but it would read 6 states",
    ),
    "controller named twice": (
        lambda: _twice_named("cartesian_controller"),
        r"the builder holds a system named 'cartesian_controller' already",
    ),
    "simulator start at NaN": (  # Drake asserts: the process would end
        lambda: _simulator_with(start_time=math.nan),
        r"config\.start_time must lie within -1e\+09\.\.1e\+09 s, got nan",
    ),
    "simulator accuracy NaN": (
        lambda: _simulator_with(accuracy=math.nan),
        r"config\.accuracy must lie within 0\.\.1, got nan",
    ),
    "simulator scheme": (
        lambda: _simulator_with(integration_scheme="bogus"),
        r"config\.integration_scheme must be one of",
    ),
    "advance backwards": (  # Drake asserts: the process would end
        _advance_backwards,
        r"advance\(\): duration must not be before the simulator's time 0\.02 s, got 0\.01",
    ),
    "monitor of another plant": (
        _monitor_of_another_plant,
        r"StepMonitor\(\): plant must be the loop's plant",
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_a_bad_range_or_shape_is_one_sentence(case):
    call, message = CASES[case]
    with pytest.raises(FreeswingError, match=message):
        call()


def test_a_missing_or_unreadable_urdf_is_one_sentence(tmp_path):
    from pydrake.multibody.parsing import PackageMap

    with pytest.raises(FreeswingError, match=r"the URDF file '.*missing\.urdf' does not exist"):
        drake_ready_urdf(tmp_path / "missing.urdf", PackageMap())
    (tmp_path / "bad.urdf").write_text("<robot")
    with pytest.raises(FreeswingError, match=r"bad\.urdf' is not readable XML"):
        drake_ready_urdf(tmp_path / "bad.urdf", PackageMap())
    with pytest.raises(FreeswingError, match=r"is a folder, not a file"):
        needs_conversion(tmp_path)


def test_needs_conversion_reads_the_mesh_formats(tmp_path):
    def urdf(mesh):
        path = tmp_path / f"arm_{mesh.replace('.', '_')}.urdf"
        path.write_text(
            f'<robot name="a"><link name="l"><visual><geometry><mesh filename="{mesh}"/>'
            "</geometry></visual></link></robot>"
        )
        return path

    assert needs_conversion(urdf("link.stl")) is True
    assert needs_conversion(urdf("link.obj")) is False
    (tmp_path / "model.sdf").write_text("<sdf/>")
    assert needs_conversion(tmp_path / "model.sdf") is False  # not a URDF


def test_valid_intervals_and_cells_give_the_hand_computed_values():
    assert merge_intervals([0.0, 0.5, 3.0], [1.0, 2.0, 4.0]) == [(0.0, 2.0), (3.0, 4.0)]
    assert merge_intervals([], []) == []  # no interval is a valid input
    assert complement_intervals((0.0, 5.0), [(1.0, 2.0), (3.0, 4.0)]) == [
        (0.0, 1.0),
        (2.0, 3.0),
        (4.0, 5.0),
    ]
    assert complement_intervals((0.0, 5.0), []) == [(0.0, 5.0)]
    assert planar_chain_workspace(np.array([1.0, 2.0])) == (1.0, 3.0)  # max(0, 4 - 3), 3
    corner = np.array([[True, False], [False, False]])
    np.testing.assert_array_equal(cell_reduce(corner, [False, False]), [[True]])
    np.testing.assert_array_equal(cell_reduce(corner, [True, True]), np.ones((2, 2), bool))
    assert axis_indices("xz") == (0, 2) and axis_indices("zyx") == (2, 1, 0)
    assert RegionCache(kept=1).get("a", lambda: 1) == 1


def test_valid_responses_and_orientations_give_the_hand_computed_values():
    # Critically damped (kd^2 = 4 kp): e(t) = (e0 + (e0_dot + e0) t) exp(-t) for kp = 1.
    e = error_response([0.0, 1.0], [1.0], [0.0], 1.0, 2.0)
    np.testing.assert_allclose(e[:, 0], [1.0, 2.0 / math.e], rtol=1e-12)
    pose = EndEffector(frame=EE.frame, p_FE=EE.p_FE, axes=(0, 1), kind="pose")
    assert orientation_miss(pose, np.eye(3), ROTATION_Z) == pytest.approx(0.3, abs=1e-12)
    rpy = RotationMatrix(RollPitchYaw(0.1, -0.2, 0.3))
    assert orientation_miss(pose, rpy, rpy) == pytest.approx(0.0, abs=1e-12)
    assert orientation_miss(EE, np.eye(3), ROTATION_Z) == 0.0  # a position task


def test_valid_arm_paths_and_plants_still_work():
    params = ArmParameters(lengths=(1.0,) * 3, masses=(1.0,) * 3, damping=(0.1, 0.2, 0.3))
    assert params.damping == (0.1, 0.2, 0.3) and params.gravity == 9.81
    assert joint_name(3) == "joint3"
    points = path_points_xy(make_source(SC.path), 2)
    np.testing.assert_allclose(points, [SC.path.start, SC.path.end], atol=1e-12)
    tips = task_positions(PLANT, EE, [[0.0, 0.0, 0.0], [np.pi / 2, 0.0, 0.0]])
    np.testing.assert_allclose(tips, [[3.0, 0.0], [0.0, 3.0]], atol=1e-12)
    np.testing.assert_allclose(frame_rotations(PLANT, EE, [0.3, 0.0, 0.0])[0], ROTATION_Z)
    assert joints_to_sample(PLANT, EE) == ["joint2", "joint3"]
    evidence = sample_path_evidence(PLANT, EE, [[1.5, 0.5]], seeds=3)
    assert evidence.configurations_per_point[0] >= 1
    assert len(SMAP.joints) == 2 and SMAP.shape == (36, 36)


@pytest.mark.parametrize(
    "page",
    ["<script>" * 30000, "<!--" * 30000, "<a " * 30000, "<style>" + "url(" * 30000],
    ids=["unclosed scripts", "unclosed comments", "unclosed tags", "bare CSS urls"],
)
def test_a_pathological_page_is_read_in_linear_time(page):
    """Each of these took 2-50 s (quadratic patterns); now well under a second."""
    import time

    start = time.perf_counter()
    assert external_resources(page) == []
    assert time.perf_counter() - start < 2.0


def test_external_resources_still_reads_css_urls():
    page = (
        '<style>a{background:url("http://a/b(1).png")} b{background:url(http://c/d.png)}'
        " c{background: url( 'e.css' )} d{background:url(data:image/png;base64,AA)}</style>"
        '<p style="background: url(f.png)">x</p><script src="g.js">fetch("h")</script>'
    )
    assert external_resources(page) == [
        "g.js",
        "http://a/b(1).png",
        "http://c/d.png",
        "e.css",
        "f.png",
        "h",
    ]
