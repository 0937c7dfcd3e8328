"""Records and calls of freeswing.diagrams and freeswing.analysis an adversarial review
found accepting nonsense (or refusing valid input, or failing in Drake's words).

Each bad value is one FreeswingError sentence naming the argument or field and the
value: a record built by hand is checked like one the package builds (an end effector
of another plant, a reversed interval, a negative index), a plant not finalized or not
in the diagram is named before Drake's RuntimeError. The valid inputs beside them
(numpy numbers and a section object for ``with_value``, a 3-D circle with the default
normal, a path source shared by two controllers) still work."""

import dataclasses

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import SimulatorConfig
from pydrake.systems.framework import DiagramBuilder
from refusals import remade

from freeswing.analysis.certify import PathCertificate, SamplingEvidence, certify_path
from freeswing.analysis.regions import RegionCache, cartesian_regions
from freeswing.analysis.singularity import singularity_map
from freeswing.diagrams.arm import add_planar_arm, make_arm_plant, preset
from freeswing.diagrams.closed_loop import Log, add_cartesian_controller, add_closed_loop
from freeswing.diagrams.models import (
    ModelHandles,
    chain_points,
    position_names,
    task_positions,
)
from freeswing.diagrams.paths import make_source
from freeswing.diagrams.scenario import (
    CirclePath,
    LinePath,
    ModelFile,
    Scenario,
    shipped_scenario,
    with_value,
)
from freeswing.diagrams.stepping import new_simulator
from freeswing.systems.arguments import FreeswingError

PLANT, ARM = make_arm_plant(preset())
EE = ARM.end_effector
PLANT4, ARM4 = make_arm_plant(
    preset(lengths=(1.0, 1.0, 1.0, 1.0), masses=(1.0, 1.0, 1.0, 1.0), passive=4)
)
SC = shipped_scenario("figure7")
SMAP = singularity_map(PLANT, EE, resolution_deg=10.0)
REGIONS = cartesian_regions(SMAP)
INSIDE = REGIONS.nonsingular[0]
R_MID = 0.5 * (INSIDE[0] + INSIDE[1])
CERTIFIED = certify_path(REGIONS, [[R_MID, 0.0], [0.0, R_MID]])
EVIDENCE = SamplingEvidence(
    points=np.array([[1.0, 1.0], [1.5, 0.5]]),
    configurations_per_point=(3, 2),
    min_measure=0.2,
    min_q=np.array([0.1, 0.2, 0.3]),
    min_point_index=1,
)


def _log(n=4, **changed):
    fields = {
        "times": np.arange(n) * 0.01,
        "q": np.zeros((n, 3)),
        "v": np.zeros((n, 3)),
        "actuation": np.zeros((n, 2)),
        "desired": np.zeros((n, 4)),
        "measure": np.ones(n),
        "commanded": np.zeros((n, 2)),
    }
    return Log._make(**{**fields, **changed})


def _unfinalized():
    plant = MultibodyPlant(0.0)
    arm = add_planar_arm(plant, preset())
    return plant, arm


def _built_loop():
    builder = DiagramBuilder()
    loop = add_closed_loop(builder, SC)
    return loop, builder.Build()


def _simulator_of_another_plant():
    _, diagram = _built_loop()
    new_simulator(diagram, PLANT, [0.1, 0.5, 0.3], None, SimulatorConfig())


def _loop_on_a_built_builder():
    builder = DiagramBuilder()
    add_closed_loop(builder, SC)
    builder.Build()
    add_closed_loop(builder, SC)


CASES = {
    # diagrams: records by hand, plants, builders, scenario values.
    "handles of another plant's end effector": (
        lambda: ModelHandles(PLANT, None, ARM4.end_effector, ("joint3",)),
        r"^ModelHandles\(\): end_effector is on the frame 'link4' of another plant, not of the "
        r"plant given$",
    ),
    "handles of an unfinalized plant": (
        lambda: ModelHandles(_unfinalized()[0], None, EE, ()),
        r"^ModelHandles\(\): plant must be a finalized MultibodyPlant, got ",
    ),
    "handles naming no joint": (
        lambda: ModelHandles(PLANT, None, EE, ("elbow",)),
        r"^ModelHandles\(\): passive_joints names 'elbow', which is not a joint of the plant$",
    ),
    "handles with a ratings per nothing": (
        lambda: ModelHandles(PLANT, None, EE, ("joint3",), ratings=np.ones(5)),
        r"^ModelHandles\(\): ratings must be 2 effort limits >= 0 \(inf where none\), one per "
        r"actuator, got array",
    ),
    "handles with a scene graph of text": (
        lambda: ModelHandles(PLANT, "scene", EE, ("joint3",)),
        r"^ModelHandles\(\): scene_graph must be a SceneGraph or None, got 'scene'$",
    ),
    "simulator of a plant not in the diagram": (
        _simulator_of_another_plant,
        r"^new_simulator\(\): plant must be a system of the diagram given, got another plant$",
    ),
    "closed loop on a built builder": (
        _loop_on_a_built_builder,
        r"^add_closed_loop\(\): the DiagramBuilder was built already; use a new one$",
    ),
    "model file gravity 1e30": (
        lambda: ModelFile(file="arm.urdf", end_effector_frame="tool", gravity=[0, 0, 1e30]),
        r"^model\.gravity must be a vector of length at most 10000 m/s\^2 \(a thousand g\), "
        r"got \[0, 0, 1e\+30\]$",
    ),
    "model file mass scale 1e300": (
        lambda: ModelFile(file="arm.urdf", end_effector_frame="tool", mass_scale={"*": 1e300}),
        r"^model\.mass_scale\.\* must lie within 1e-06\.\.1e\+06, got 1e\+300$",
    ),
    "model file mass scale 1e-300": (
        lambda: ModelFile(file="arm.urdf", end_effector_frame="tool", mass_scale={"*": 1e-300}),
        r"^model\.mass_scale\.\* must lie within 1e-06\.\.1e\+06, got 1e-300$",
    ),
    "preset passive text": (
        lambda: preset(passive="3"),
        r"^preset\(\): unknown passive joint '3': this arm has joints 1\.\.3 "
        r"\(names joint1\.\.joint3\)$",
    ),
    "preset passive 'joint 3'": (
        lambda: preset(passive="joint 3"),
        r"^preset\(\): unknown passive joint 'joint 3'",
    ),
    "position names of an unfinalized plant": (
        lambda: position_names(_unfinalized()[0]),
        r"^position_names\(\): plant must be a finalized MultibodyPlant, got ",
    ),
    "task positions of an unfinalized plant": (
        lambda: task_positions(*_unfinalized_with_end_effector(), [0.0, 0.0, 0.0]),
        r"^task_positions\(\): plant must be a finalized MultibodyPlant, got ",
    ),
    "chain points of an unfinalized plant": (
        lambda: chain_points(*_unfinalized_with_end_effector(), [0.0, 0.0, 0.0]),
        r"^chain_points\(\): plant must be a finalized MultibodyPlant, got ",
    ),
    "log times of 2 axes": (
        lambda: _log(times=np.zeros((4, 1))),
        r"^Log\(\): times must be an array of shape \(N,\), one row per sample, got shape "
        r"\(4, 1\)$",
    ),
    "log of unequal signals": (
        lambda: _log(q=np.zeros((10, 3))),
        r"^Log\(\): every signal has one row per sample, got 10 rows of q and 4 of times$",
    ),
    # analysis: records by hand, the cache.
    "region map nonsingular reversed": (
        lambda: remade(REGIONS, nonsingular=((1.0, 0.5),)),
        r"^RegionMap\(\): nonsingular must hold intervals \(lo, hi\) of finite numbers with "
        r"lo <= hi, got \(1\.0, 0\.5\)$",
    ),
    "region map intervals unsorted": (
        lambda: remade(REGIONS, semi_singular=((1.0, 1.5), (0.2, 0.5))),
        r"^RegionMap\(\): semi_singular must be sorted, disjoint intervals, got \(0\.2, 0\.5\) "
        r"\(its interval 1\) after one ending at 1\.5$",
    ),
    "region map interval out of the workspace": (
        lambda: remade(REGIONS, nonsingular=((0.5, 7.0),)),
        r"^RegionMap\(\): nonsingular must lie within the workspace_radius 0\.\.3\.2618 m, got "
        r"\(0\.5, 7\.0\)$",
    ),
    "region map workspace reversed": (
        lambda: remade(REGIONS, workspace_radius=(3.0, 1.0)),
        r"^RegionMap\(\): workspace_radius must be finite distances \(r_min, r_max\) with "
        r"0 <= r_min <= r_max, got \(3\.0, 1\.0\)$",
    ),
    "region map centre of 3": (
        lambda: remade(REGIONS, center=np.zeros(3)),
        r"^RegionMap\(\): center must hold 2 numbers, got 3",
    ),
    "region map plane axes twice": (
        lambda: remade(REGIONS, plane_axes=(0, 0)),
        r"^RegionMap\(\): plane_axes must be two distinct world axes among 0, 1, 2, got \(0, 0\)$",
    ),
    "region map negative padding": (
        lambda: remade(REGIONS, radius_padding=-1.0),
        r"^RegionMap\(\): radius_padding must be a finite number >= 0, got -1\.0$",
    ),
    "certificate radius range reversed": (
        lambda: remade(CERTIFIED, radius_range=(2.0, 1.0)),
        r"^PathCertificate\(\): radius_range must be distances \(lo, hi\) with 0 <= lo <= hi, "
        r"got \(2\.0, 1\.0\)$",
    ),
    "certificate certified with a violation": (
        lambda: remade(CERTIFIED, first_violation_index=3),
        r"^PathCertificate\(\): a certified path has a nonsingular_interval and no "
        r"first_violation_index, point or region$",
    ),
    "certificate refused without a violation": (
        lambda: PathCertificate._make(certified=False, message="no", radius_range=(1.0, 2.0)),
        r"^PathCertificate\(\): a path not certified has a first_violation_index, point and "
        r"region, and no nonsingular_interval$",
    ),
    "certificate unknown region": (
        lambda: remade(CERTIFIED, first_violation_region="elsewhere"),
        r"^PathCertificate\(\): first_violation_region must be 'semi-singular', 'unreachable' "
        r"or None, got 'elsewhere'$",
    ),
    "evidence index -1": (
        lambda: dataclasses.replace(EVIDENCE, min_point_index=-1),
        r"^SamplingEvidence\(\): min_point_index must be a point's index within 0\.\.1, got -1$",
    ),
    "evidence counts per nothing": (
        lambda: dataclasses.replace(EVIDENCE, configurations_per_point=(3,)),
        r"^SamplingEvidence\(\): configurations_per_point must be 2 counts >= 0 \(one per "
        r"point\), got \(3,\)$",
    ),
    "evidence unreachable point reached": (
        lambda: dataclasses.replace(EVIDENCE, unreachable_point_index=0),
        r"^SamplingEvidence\(\): unreachable_point_index 0 names a point 3 configurations reach$",
    ),
    "sampled joint step -1": (
        lambda: dataclasses.replace(SMAP.joints[0], step=-1.0),
        r"^SampledJoint\(\): step must be a spacing > 0, got -1\.0$",
    ),
    "sampled joint values decreasing": (
        lambda: dataclasses.replace(SMAP.joints[0], values=np.array([0.3, 0.2, 0.1])),
        r"^SampledJoint\(\): values must be increasing finite numbers \(at least 1\), got ",
    ),
    "sampled joint kind": (
        lambda: dataclasses.replace(SMAP.joints[0], kind="screw"),
        r"^SampledJoint\(\): kind must be 'revolute' or 'prismatic', got 'screw'$",
    ),
    "invariant joint axis not unit": (
        lambda: dataclasses.replace(SMAP.invariant_joints[0], axis_W=np.array([0.0, 0.0, 2.0])),
        r"^InvariantJoint\(\): axis_W must be a unit vector, got array",
    ),
    "cache key unhashable": (
        lambda: RegionCache().get([1], lambda: 1),
        r"^RegionCache\.get\(\): key must be a Hashable, got \[1\]$",
    ),
    "cache compute not callable": (
        lambda: RegionCache().get("key", 5),
        r"^RegionCache\.get\(\): compute must be a callable, got 5$",
    ),
}


def _unfinalized_with_end_effector():
    plant, arm = _unfinalized()
    return plant, arm.end_effector


@pytest.mark.parametrize("case", list(CASES))
def test_a_bad_record_or_argument_is_one_sentence(case):
    call, message = CASES[case]
    with pytest.raises(FreeswingError, match=message):
        call()


def test_valid_records_by_hand_still_work():
    trimmed = _log(q=np.zeros((5, 3)))  # a logger one sample ahead (a run stopped early)
    assert len(trimmed.q) == 4 and len(trimmed.times) == 4
    handles = ModelHandles(PLANT, None, EE, ("joint3",))
    assert handles.ratings.shape == (2,) and np.isinf(handles.ratings).all()
    again = remade(REGIONS, center=[0.0, 0.0])
    assert again.nonsingular == REGIONS.nonsingular
    assert CERTIFIED.certified and CERTIFIED.nonsingular_interval == INSIDE
    assert remade(CERTIFIED, radius_range=(R_MID, R_MID)).radius_range[0] == R_MID
    none_found = SamplingEvidence(
        points=np.zeros((1, 2)),
        configurations_per_point=(0,),
        min_measure=np.inf,
        min_q=np.array([]),
        min_point_index=0,
        unreachable_point_index=0,
    )
    assert none_found.unreachable_point_index == 0
    assert dataclasses.replace(SMAP.joints[0], step=0.5).step == 0.5
    cache = RegionCache()
    assert cache.get(("arm", 1), lambda: 7) == 7 and cache.get(("arm", 1), lambda: 8) == 7


def test_with_value_takes_numpy_values_and_a_section_object():
    moved = with_value(SC, "path.start", np.array([0.1, 0.2]))
    assert moved.path.start == [0.1, 0.2] and type(moved.path.start[0]) is float
    slower = with_value(SC, "path.t_final", np.int64(3))
    assert slower.path.t_final == 3.0
    circle = with_value(SC, "path", CirclePath(center=[0.5, 0.5], radius=0.2))
    assert isinstance(circle.path, CirclePath) and circle.path.radius == 0.2
    made = Scenario(path=LinePath(start=np.array([1.0, 0.5]), end=[1.2, 0.5]))
    assert with_value(made, "path.t_final", 3.0).path.start == [1.0, 0.5]
    with pytest.raises(FreeswingError, match=r"path\.t_final"):
        with_value(SC, "path.t_final", np.float64(np.nan))
    assert preset(passive="joint3").passive == (3,) and preset(passive=np.int64(2)).passive == (2,)


def test_a_3d_circle_takes_the_documented_default_normal_z():
    circle = CirclePath(center=[0.0, 0.0, 0.0], radius=0.5)
    assert circle.m == 3 and circle.normal == [0.0, 0.0, 1.0]


def test_a_model_file_takes_gravity_and_mass_scale_in_range():
    model = ModelFile(
        file="arm.urdf", end_effector_frame="tool", gravity=[0, 0, -1e4], mass_scale={"*": 1e6}
    )
    assert model.gravity == [0, 0, -1e4]


def test_two_controllers_may_share_one_path_source():
    """The fault-tolerant loop feeds every law from one path: sharing is valid."""
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(0.0))
    arm = add_planar_arm(plant, preset())
    plant.Finalize()
    source = make_source(SC.path)
    first = add_cartesian_controller(builder, plant, arm.end_effector, source)
    second = add_cartesian_controller(builder, plant, arm.end_effector, source, name="second")
    builder.Build()
    assert first.get_name() != second.get_name()
