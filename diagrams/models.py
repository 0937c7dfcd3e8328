"""The arm of a scenario as a MultibodyPlant: the planar preset or any model file.

``add_model`` adds the model a ``Scenario`` names to a DiagramBuilder (or
``make_model_plant`` makes a standalone plant) and returns handles: the
plant, the end-effector, which joints are passive, and notes on anything it
skipped. A model file is read by Drake's Parser; the joints the scenario makes
passive lose their actuators at load time (``RemoveJointActuator``), so one
file serves the intact and the failed arm. Geometry Drake cannot load into a
SceneGraph (e.g. STL collision meshes in Drake 1.51) does not stop a dynamics
run: the plant is built without a SceneGraph and the note says so.
"""

from __future__ import annotations

import contextlib
import functools
import importlib.metadata
import logging
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated

import numpy as np
from numpy.typing import ArrayLike
from pydrake.geometry import SceneGraph
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import DiagramBuilder

from freeswing.diagrams.arm import MAX_CONFIGURATIONS, PlanarArm, add_planar_arm
from freeswing.diagrams.scenario import ModelFile, PlanarArmModel, Scenario, axis_indices
from freeswing.systems.arguments import (
    Building,
    Of,
    check_arguments,
    check_fields,
    check_finalized,
    implementation,
    shown,
)
from freeswing.systems.dynamics import (
    EndEffector,
    FreeswingError,
    calc_task_position,
    check_mass_matrix,
)
from freeswing.systems.faults import actuator_joint_name, actuator_names


@dataclass(frozen=True)
class ModelHandles:
    """What ``add_model`` added.

    Attributes:
        plant: the finalized plant.
        scene_graph: its SceneGraph, or None when built without one.
        end_effector: the controlled point and axes.
        passive_joints: names of the joints without actuator.
        arm: the planar preset's handles (None for a model file).
        notes: sentences on what was skipped while loading.
        ratings: each actuator's effort limit from the model file (N m or N; inf
            where none), in actuation-port order. The plant itself does not clamp
            to them (Drake would, silently): a scenario's torque limits do,
            counted.
    """

    plant: MultibodyPlant
    scene_graph: object | None
    end_effector: EndEffector
    passive_joints: tuple[str, ...]
    arm: PlanarArm | None = None
    notes: tuple[str, ...] = field(default_factory=tuple)
    ratings: np.ndarray | None = None

    def __post_init__(self):
        check_fields(self)
        plant = self.plant
        check_finalized(plant, "ModelHandles(): plant")
        if self.end_effector.frame.GetParentPlant() is not plant:
            raise FreeswingError(
                f"ModelHandles(): end_effector is on the frame {self.end_effector.frame.name()!r} "
                "of another plant, not of the plant given"
            )
        if self.scene_graph is not None and not isinstance(self.scene_graph, SceneGraph):
            raise FreeswingError(
                f"ModelHandles(): scene_graph must be a SceneGraph or None, got "
                f"{shown(self.scene_graph)}"
            )
        unknown = [name for name in self.passive_joints if not plant.HasJointNamed(name)]
        if unknown:
            raise FreeswingError(
                f"ModelHandles(): passive_joints names {unknown[0]!r}, which is not a joint of "
                "the plant"
            )
        if self.ratings is None:
            object.__setattr__(self, "ratings", np.full(plant.num_actuators(), np.inf))
        ratings = np.asarray(self.ratings)
        if (
            ratings.shape != (plant.num_actuators(),)
            or ratings.dtype.kind not in "iuf"
            or np.isnan(ratings).any()
            or (ratings < 0).any()
        ):
            raise FreeswingError(
                f"ModelHandles(): ratings must be {plant.num_actuators()} effort limits >= 0 (inf "
                f"where none), one per actuator, got {shown(self.ratings)}"
            )


def resolve_package_folder(name: str, folder: str) -> str:
    """A package_map value as a folder: a path, or ``pip:DISTRIBUTION``."""
    if not folder.startswith("pip:"):
        path = Path(folder).expanduser()
        if not path.is_dir():
            raise FreeswingError(f"model.package_map.{name}: {folder!r} is not a folder")
        return str(path.resolve())
    distribution = folder[len("pip:") :]
    if not distribution.strip():
        raise FreeswingError(
            f"model.package_map.{name}: 'pip:' must name a Python distribution (pip:NAME)"
        )
    try:
        dist = importlib.metadata.distribution(distribution)
    except importlib.metadata.PackageNotFoundError:
        raise FreeswingError(
            f"model.package_map.{name} needs the Python distribution {distribution!r}, "
            f"which is not installed (pip install {distribution})"
        ) from None
    for entry in dist.files or ():
        if entry.name == "package.xml" and entry.parent.name == name:
            return str(Path(dist.locate_file(entry)).parent)
    raise FreeswingError(
        f"the Python distribution {distribution!r} holds no package.xml of package {name!r}"
    )


def _first_line(error) -> str:
    text = str(error).strip()
    return text.splitlines()[0] if text else type(error).__name__


# Drake's words for a tag it skips: "The tag 'joint' found as a child of 'equality' is
# currently unsupported and will be ignored."
_IGNORED_TAG = re.compile(r"tag '([^']+)' found as a child of '([^']+)'")


class _DrakeWarnings(logging.Handler):
    """Collects what Drake's parser logs, so a failed check is a refusal, not a warning."""

    def __init__(self):
        super().__init__(logging.WARNING)
        self.records = []

    def emit(self, record):
        self.records.append(record)


@contextlib.contextmanager
def _drake_log_held():
    """Holds back what Drake logs while the block runs; yields the list of records it
    logged (the block may read, pass on or clear them)."""
    drake_log = logging.getLogger("drake")
    caught, propagate = _DrakeWarnings(), drake_log.propagate
    drake_log.addHandler(caught)
    drake_log.propagate = False
    try:
        yield caught.records
    finally:
        drake_log.removeHandler(caught)
        drake_log.propagate = propagate


def _failed_check(text: str) -> str | None:
    """ "condition 'mass > 0' failed" out of a Drake assertion's message, if it is one."""
    match = re.search(r"condition '(.+?)' failed", text) or re.search(
        r"did not pass the test (\w+\(\))", text
    )
    return match.group(1) if match else None


def _parse(plant: MultibodyPlant, model: ModelFile, notes: list | None = None, text=None):
    """Adds the model file's models to ``plant``; returns the parser's package map.

    ``text``: the URDF's text to parse instead of its file (its meshes made
    readable by ``meshes.drake_ready_urdf``). Drake's warnings that a tag is
    unsupported (a URDF's <safety_controller>) are noise on every run: they become
    one note in ``notes``.
    """
    parser = Parser(plant)
    for name, folder in model.package_map.items():
        try:
            parser.package_map().Add(name, resolve_package_folder(name, folder))
        except RuntimeError as error:  # e.g. Drake's own package "drake" elsewhere
            raise FreeswingError(
                f"model.package_map.{name}: Drake refuses {folder!r}: {_first_line(error)}"
            ) from None
    parsed, records = False, []
    try:
        with _drake_log_held() as records:
            if text is None and "://" not in model.file and not _is_file(model.file):
                raise FreeswingError(f"model.file {model.file!r} is not a file")
            if model.mass_scale:
                scaled = _mass_scaled_urdf(model, parser.package_map(), text)
                parser.AddModelsFromString(scaled, "urdf")
            elif text is not None:
                parser.AddModelsFromString(text, "urdf")
            elif "://" in model.file:
                parser.AddModels(url=model.file)
            else:
                parser.AddModels(file_name=model.file)
        parsed = True
        return parser.package_map()
    except (RuntimeError, ValueError, SystemExit) as error:  # SystemExit: a Drake assertion
        check = _failed_check(str(error))
        reason = f"Drake's check {check!r} failed" if check else _first_line(error)
        raise FreeswingError(f"the model file {model.file!r} does not parse: {reason}") from None
    finally:
        ignored = [r for r in records if "is currently unsupported" in r.getMessage()]
        tags = [_IGNORED_TAG.search(r.getMessage()) for r in ignored]
        couplings = [m for m in tags if m is not None and m.group(2) == "equality"]
        if couplings and parsed:
            # MuJoCo's <equality> couplings (a joint, a weld, a connect): Drake drops them,
            # and the model simulated would not be the one in the file (as a URDF <mimic>).
            raise FreeswingError(
                f"the model file {model.file!r} couples its bodies with <equality><"
                f"{couplings[0].group(1)}>, which Drake ignores (the model simulated would not "
                "be the file's): remove the coupling from the file"
            )
        if ignored and notes is not None:
            named = sorted({f"<{m.group(1)}> in <{m.group(2)}>" for m in tags if m is not None})
            notes.append(
                f"Drake ignored {len(ignored)} tag(s) it does not support in {model.file}"
                + (f": {', '.join(named[:5])}" if named else "")
            )
        for record in records:
            if record in ignored:
                continue
            check = _failed_check(record.getMessage())
            if check is not None:  # e.g. a negative mass, which Drake only warns about
                where = record.getMessage().split(": warning:")[0]
                raise FreeswingError(
                    f"the model file {model.file!r} is not physical: Drake's check {check!r} "
                    f"failed ({Path(where).name})"
                ) from None
            if parsed and notes is not None:  # said with the run's notes, after it: a
                # model refused later (a free body) is its one sentence, nothing before it
                notes.append(f"Drake: {record.getMessage().split(': warning: ')[-1]}")
            elif parsed:
                logging.getLogger("drake").handle(record)


def _urdf_root(model: ModelFile, parser_map, why: str, text: str | None = None):
    """(the <robot> element, the file's path) of the model's URDF, parsed from ``text``
    when given (its meshes made readable) else from its file; one sentence saying that
    ``why`` needs a URDF when it is not one."""
    import xml.etree.ElementTree as ElementTree

    path = Path(parser_map.ResolveUrl(model.file) if "://" in model.file else model.file)
    try:
        root = ElementTree.fromstring(text) if text else ElementTree.parse(path).getroot()
    except (OSError, ElementTree.ParseError) as error:
        raise FreeswingError(
            f"{why}, but {model.file!r} is not readable URDF ({_first_line(error)})"
        ) from None
    if root.tag != "robot":
        raise FreeswingError(f"{why}; {model.file!r} is not a URDF (its root is <{root.tag}>)")
    return root, path


def _is_file(name: str) -> bool:
    """Whether ``name`` is a regular file (a symbolic link loop is not one)."""
    try:
        return Path(name).is_file()
    except (OSError, RuntimeError):  # RuntimeError: pathlib's "Symlink loop"
        return False


def _mass_scaled_urdf(model: ModelFile, parser_map, text: str | None = None) -> str:
    """The model file's URDF text with each link's mass and inertia scaled by
    ``model.mass_scale`` (link name -> factor, "*" for the others); relative mesh file
    names become file:// URLs, so the text parses from a string. ``text``: the URDF's
    text to scale instead of its file's (its meshes already made readable)."""
    import xml.etree.ElementTree as ElementTree

    root, path = _urdf_root(
        model, parser_map, "model.mass_scale rewrites a URDF's <inertial>", text
    )
    links = [link.get("name") for link in root.iter("link")]
    unknown = [name for name in model.mass_scale if name != "*" and name not in links]
    if unknown:
        raise FreeswingError(
            f"model.mass_scale names {unknown[0]!r}, which is not a link of the model; its "
            f"links are {', '.join(links)}"
        )
    default = model.mass_scale.get("*", 1.0)
    for link in root.iter("link"):
        factor = model.mass_scale.get(link.get("name"), default)
        inertial = link.find("inertial")
        if inertial is None or factor == 1.0:
            continue
        mass = inertial.find("mass")
        if mass is not None:
            mass.set("value", repr(float(mass.get("value")) * factor))
        inertia = inertial.find("inertia")
        if inertia is not None:
            for key, value in inertia.attrib.items():
                inertia.set(key, repr(float(value) * factor))
    for element in root.iter():
        filename = element.get("filename")
        if filename is not None and "://" not in filename:
            element.set("filename", (path.parent / filename).resolve().as_uri())
    return ElementTree.tostring(root, encoding="unicode")


def _add_payload(plant: MultibodyPlant, model: ModelFile) -> None:
    """Welds ``model.payload`` (a rigid body: a tool, a load) to its frame."""
    from pydrake.math import RigidTransform
    from pydrake.multibody.tree import RotationalInertia, SpatialInertia

    payload = model.payload
    if not plant.HasFrameNamed(payload.frame):
        frames = sorted({plant.get_frame(i).name() for i in _frame_indices(plant)})
        raise FreeswingError(
            f"model.payload.frame {payload.frame!r} is not a frame of the model; its frames "
            f"are {', '.join(frames)}"
        )
    frame = plant.GetFrameByName(payload.frame)
    moments = payload.inertia or [0.0, 0.0, 0.0]
    inertia = SpatialInertia.MakeFromCentralInertia(
        payload.mass,
        np.asarray(payload.center_of_mass, dtype=float),
        RotationalInertia(*moments),
    )
    body = plant.AddRigidBody("payload", frame.body().model_instance(), inertia)
    plant.WeldFrames(frame, body.body_frame(), RigidTransform())
    if plant.geometry_source_is_registered():
        from pydrake.geometry import Sphere

        radius = float(np.cbrt(payload.mass / 8000.0 * 3.0 / (4.0 * np.pi)))  # steel
        plant.RegisterVisualGeometry(
            body,
            RigidTransform(np.asarray(payload.center_of_mass, dtype=float)),
            Sphere(max(radius, 0.01)),
            "payload_visual",
            np.array([0.35, 0.35, 0.38, 1.0]),
        )


# The largest joint offset (m) a model may have: beyond it, positions overflow in the
# products of the dynamics (a joint origin of 1e308 m makes the reach inf).
MAX_OFFSET_M = 1e6


def _check_physical(plant: MultibodyPlant, model: ModelFile):
    """Masses and inertias Drake would only warn about, and offsets that overflow."""
    for i in range(plant.num_bodies()):
        body = plant.get_body(BodyIndex(i))
        if body.index() == plant.world_body().index():
            continue
        inertia = body.default_spatial_inertia()
        if not inertia.IsPhysicallyValid():
            raise FreeswingError(
                f"the model file {model.file!r} is not physical: the inertia of body "
                f"{body.name()!r} (mass {body.default_mass():g} kg) is not a physical one "
                "(a negative mass or principal moment, or moments that break the triangle "
                "inequality)"
            )
    for joint in (plant.get_joint(i) for i in plant.GetJointIndices()):
        if joint.num_positions() == 1:
            lower, upper = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
            if lower == upper:  # a joint that cannot move: no map, no start, no motion
                raise FreeswingError(
                    f"the model file {model.file!r}: joint {joint.name()!r} has equal limits "
                    f"[{lower:g}, {upper:g}], so it cannot move; lock it (model.locked_joints) "
                    "or give it a range"
                )
        for frame in (joint.frame_on_parent(), joint.frame_on_child()):
            offset = frame.GetFixedPoseInBodyFrame().translation()
            if not np.all(np.isfinite(offset)) or np.abs(offset).max() > MAX_OFFSET_M:
                raise FreeswingError(
                    f"the model file {model.file!r}: joint {joint.name()!r} has an offset of "
                    f"{np.abs(offset).max():g} m, beyond {MAX_OFFSET_M:g} m"
                )


def _single_dof_joints(plant: MultibodyPlant):
    joints = [plant.get_joint(i) for i in plant.GetJointIndices()]
    return [j for j in joints if j.num_velocities() > 0]


def _urdf_effort_limits(model: ModelFile, parser_map) -> dict[str, float]:
    """joint name -> the <limit effort> of a URDF model file (Drake keeps it only for
    joints with a <transmission>)."""
    root, _ = _urdf_root(
        model, parser_map, "model.actuators from_limits reads a URDF's <limit effort>"
    )
    limits = {}
    for joint in root.iter("joint"):
        limit = joint.find("limit")
        if limit is not None and limit.get("effort") is not None:
            try:
                effort = float(limit.get("effort"))
            except ValueError:
                effort = math.nan
            if not effort >= 0.0:  # NaN, text and a negative effort alike
                raise FreeswingError(
                    f"the model file {model.file!r} gives joint {joint.get('name')!r} "
                    f"<limit effort={limit.get('effort')!r}>: an effort limit is a number >= 0 "
                    "(0: the joint is passive)"
                )
            limits[joint.get("name")] = effort
    return limits


def _actuator_name(joint_name: str) -> str:
    """ "shoulder_pan_joint" -> "shoulder_pan_motor", "panda_joint1" -> "panda_joint1_motor"."""
    stem = joint_name.removesuffix("_joint")
    return f"{stem}_motor"


def _add_actuators_from_limits(plant: MultibodyPlant, model: ModelFile, parser_map) -> int:
    """Adds an actuator, rated at the URDF's effort limit, to every joint that has none."""
    limits = _urdf_effort_limits(model, parser_map)
    actuated = {
        plant.get_joint_actuator(i).joint().index() for i in plant.GetJointActuatorIndices()
    }
    added = 0
    for joint in _single_dof_joints(plant):
        if joint.index() in actuated or joint.name() in model.passive_joints:
            continue
        rating = limits.get(joint.name(), np.inf)
        if not rating > 0:  # effort 0: a joint the file means to be passive
            continue
        plant.AddJointActuator(_actuator_name(joint.name()), joint, rating)
        added += 1
    return added


def _lock_joints(plant: MultibodyPlant, model: ModelFile, notes: list) -> None:
    """Replaces each of ``model.locked_joints`` by a weld at its given value."""
    if not model.locked_joints:
        return
    from pydrake.common.eigen_geometry import AngleAxis
    from pydrake.math import RigidTransform, RotationMatrix
    from pydrake.multibody.tree import PrismaticJoint, RevoluteJoint

    joints = {j.name(): j for j in _single_dof_joints(plant)}
    # A continuous-time plant cannot simulate constraints (a <mimic> becomes one), and a
    # joint under one cannot be removed: the locked joints' couplings go with them.
    constraints = list(plant.GetConstraintIds())
    for constraint in constraints:
        plant.RemoveConstraint(constraint)
    if constraints:
        notes.append(
            f"removed {len(constraints)} joint coupling(s) (e.g. a <mimic>) with the locked "
            f"joints {', '.join(model.locked_joints)}"
        )
    for name, value in model.locked_joints.items():
        joint = joints.get(name)
        if joint is None:
            raise FreeswingError(
                f"model.locked_joints names {name!r}, which is not a joint of the model; "
                f"its joints are {', '.join(joints)}"
            )
        lower, upper = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
        if isinstance(joint, PrismaticJoint | RevoluteJoint) and not lower <= value <= upper:
            raise FreeswingError(
                f"model.locked_joints.{name} = {value:g} lies outside the joint's limits "
                f"[{lower:g}, {upper:g}] in the model file"
            )
        if isinstance(joint, PrismaticJoint):
            X_FM = RigidTransform(np.asarray(joint.translation_axis()) * value)
        elif isinstance(joint, RevoluteJoint):
            X_FM = RigidTransform(
                RotationMatrix(AngleAxis(value, np.asarray(joint.revolute_axis()))), np.zeros(3)
            )
        else:
            raise FreeswingError(
                f"model.locked_joints: {name!r} is a {joint.type_name()} joint; only revolute "
                "and prismatic joints can be locked"
            )
        for index in list(plant.GetJointActuatorIndices()):
            if plant.get_joint_actuator(index).joint().index() == joint.index():
                plant.RemoveJointActuator(plant.get_joint_actuator(index))
        parent, child = joint.frame_on_parent(), joint.frame_on_child()
        plant.RemoveJoint(joint)
        plant.WeldFrames(parent, child, X_FM)


# The most joint positions a model may have: a manipulator (or a few, with their hands)
# has tens; a chain of 200 links still starts and runs in well under a minute, one of
# 2,000 spends minutes in the start's inverse kinematics (fresh pass 4, F2).
MAX_POSITIONS = 200


def _finish_model_file(
    plant: MultibodyPlant, model: ModelFile, parser_map, notes: list
) -> tuple[tuple[str, ...], np.ndarray]:
    """Locks joints, welds the base, adds and removes actuators, sets gravity, finalizes.

    Returns the passive joints' names and the actuators' ratings.
    """
    positions = sum(plant.get_joint(i).num_positions() for i in plant.GetJointIndices())
    if positions > MAX_POSITIONS:
        raise FreeswingError(
            f"the model file {model.file!r} has {positions:,} joint positions, more "
            f"than the {MAX_POSITIONS} freeswing controls (the start's inverse kinematics alone "
            "would take minutes)"
        )
    _lock_joints(plant, model, notes)
    if model.payload is not None:
        _add_payload(plant, model)
    if model.base_frame:
        if not plant.HasFrameNamed(model.base_frame):
            raise FreeswingError(
                f"model.base_frame {model.base_frame!r} is not a frame of the model; "
                f"its bodies are {', '.join(_body_names(plant))}"
            )
        base = plant.GetFrameByName(model.base_frame)
        attached = _joint_to_world(plant, base.body())
        if attached is not None:  # it does not float: the file attaches it already
            notes.append(
                f"model.base_frame {model.base_frame!r} is attached to the world by the "
                f"file's joint {attached!r}; it is not welded again"
            )
        try:
            if attached is None:
                plant.WeldFrames(plant.world_frame(), base)
        except RuntimeError as error:
            raise FreeswingError(
                f"model.base_frame {model.base_frame!r} cannot be welded to the world: "
                f"{_first_line(error)}"
            ) from None
    joints = {j.name(): j for j in _single_dof_joints(plant)}
    unknown = [name for name in model.passive_joints if name not in joints]
    if unknown:
        raise FreeswingError(
            f"model.passive_joints names {unknown[0]!r}, which is not a joint of the model; "
            f"its joints are {', '.join(joints)}"
        )
    for index in list(plant.GetJointActuatorIndices()):
        actuator = plant.get_joint_actuator(index)
        if actuator.joint().name() in model.passive_joints:
            plant.RemoveJointActuator(actuator)
    if model.actuators == "from_limits":
        _add_actuators_from_limits(plant, model, parser_map)
    # Drake clamps the actuation to the effort limits, without a word, even in a
    # continuous plant: the ratings are kept here, and only a scenario's torque limits
    # (counted, before the observer sees the command) saturate.
    ratings = actuator_effort_limits(plant)
    plant.RemoveAllJointActuatorEffortLimits()
    plant.mutable_gravity_field().set_gravity_vector(np.asarray(model.gravity, dtype=float))
    _check_physical(plant, model)
    try:
        plant.Finalize()
    except RuntimeError as error:  # e.g. joints that close a kinematic loop
        raise FreeswingError(
            f"the model file {model.file!r} cannot be built: {_first_line(error)}"
        ) from None
    if plant.num_positions() != plant.num_velocities():
        floating = [plant.get_body(i).name() for i in plant.GetFloatingBaseBodies()]
        raise FreeswingError(
            f"the model has a free-floating base ({', '.join(floating)}); set model.base_frame "
            "to the frame to weld to the world"
        )
    _check_mass_matrix(plant, model)
    passive = tuple(
        name
        for name, joint in joints.items()
        if not any(
            plant.get_joint_actuator(i).joint().index() == joint.index()
            for i in plant.GetJointActuatorIndices()
        )
    )
    return passive, ratings


def _body_names(plant: MultibodyPlant) -> list[str]:
    from pydrake.multibody.tree import BodyIndex

    return [plant.get_body(BodyIndex(i)).name() for i in range(1, plant.num_bodies())]


def _model_file_end_effector(plant: MultibodyPlant, model: ModelFile) -> EndEffector:
    if not plant.HasFrameNamed(model.end_effector_frame):
        frames = sorted({plant.get_frame(i).name() for i in _frame_indices(plant)})
        raise FreeswingError(
            f"model.end_effector_frame {model.end_effector_frame!r} is not a frame of the "
            f"model; its frames are {', '.join(frames)}"
        )
    return EndEffector(
        frame=plant.GetFrameByName(model.end_effector_frame),
        p_FE=model.end_effector_point,
        axes=axis_indices(model.axes),
        kind=model.task,
        tool_axis=model.tool_axis,
    )


def _frame_indices(plant: MultibodyPlant):
    from pydrake.multibody.tree import FrameIndex

    return [FrameIndex(i) for i in range(plant.num_frames())]


def _geometry_loads(model: ModelFile, text=None) -> str | None:
    """None when the model's geometry loads into a SceneGraph, else the reason."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    try:
        _parse(plant, model, text=text)
    except FreeswingError as error:
        return str(error).split(": ", 1)[-1]
    return None


def _model_path(model: ModelFile):
    """(the model file's path, the package map its URLs resolve in)."""
    from pydrake.multibody.parsing import PackageMap

    package_map = PackageMap()
    for name, folder in model.package_map.items():
        package_map.Add(name, resolve_package_folder(name, folder))
    if "://" not in model.file:
        return Path(model.file), package_map
    try:
        return Path(package_map.ResolveUrl(model.file)), package_map
    except RuntimeError as error:
        raise FreeswingError(
            f"the model file {model.file!r} does not parse: {_first_line(error)}"
        ) from None


def _drake_ready_text(model: ModelFile, notes: list) -> str | None:
    """The URDF's text with its meshes converted for Drake, or None when none needs it."""
    from freeswing.diagrams import meshes

    path, package_map = _model_path(model)
    if not _is_file(str(path)) or not meshes.needs_conversion(path):
        return None  # a missing file is the parser's to name
    text, counts = meshes.drake_ready_urdf(path, package_map)
    notes.append(
        f"{counts['converted'] + counts['cached']} meshes of {path.name} in formats Drake does "
        f"not read shown as glTF (visual) and OBJ (collision): {counts['converted']} converted "
        f"now, {counts['cached']} from the cache"
    )
    return text


def add_model(
    builder: DiagramBuilder, model: PlanarArmModel | ModelFile, *, scene_graph: bool = False
) -> ModelHandles:
    """Adds a scenario's model to ``builder`` as a finalized continuous-time plant.

    Args:
        builder: the diagram builder.
        model: a ``PlanarArmModel`` or a ``ModelFile``.
        scene_graph: add a SceneGraph (for visualization, which needs it). A
            URDF's meshes in formats Drake does not read (STL, COLLADA) are
            converted first (``meshes.drake_ready_urdf``, cached).

    Raises:
        FreeswingError: with ``scene_graph``, a model whose geometry a
            SceneGraph cannot hold, or that has no visual geometry: an
            animation of it could not show the arm.
    """
    notes = []
    text = None
    if isinstance(model, ModelFile) and scene_graph:
        text = _drake_ready_text(model, notes)
        reason = _geometry_loads(model, text)
        if reason is not None:
            raise FreeswingError(
                f"an animation of {model.file} needs its geometry, which Drake cannot load "
                f"into a SceneGraph: {reason}"
            )
    if scene_graph:
        plant, graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    else:
        plant, graph = builder.AddNamedSystem("plant", MultibodyPlant(time_step=0.0)), None
    handles = _fill(plant, graph, model, notes, text)
    if graph is not None and isinstance(model, ModelFile):
        from pydrake.geometry import Role

        if not graph.model_inspector().GetAllGeometryIds(Role.kIllustration):
            raise FreeswingError(
                f"an animation of {model.file} would show nothing: the model has no visual "
                "geometry (<visual> elements)"
            )
        _check_visual_meshes(graph, model)
    return handles


def _check_visual_meshes(graph, model: ModelFile) -> None:
    """Refuses a visual mesh file that holds no mesh (Meshcat would draw nothing of it).

    Drake reads a kept .obj/.gltf/.vtk only when it is drawn, and says nothing if
    it is garbage; its convex hull is a parse of the file that says why.
    """
    from pydrake.geometry import Convex, Mesh, Role

    inspector = graph.model_inspector()
    seen = set()
    for geometry in inspector.GetAllGeometryIds(Role.kIllustration):
        shape = inspector.GetShape(geometry)
        if not isinstance(shape, Mesh | Convex):
            continue
        where = shape.source().description()
        if where in seen:
            continue
        seen.add(where)
        # Drake's mesh reader logs its complaints ("Vertex indices out of bounds") before
        # it throws: held back, so a refusal is one sentence, and passed on otherwise.
        with _drake_log_held() as records:
            try:
                shape.GetConvexHull()
            except RuntimeError as error:
                raise FreeswingError(
                    f"an animation of {model.file} cannot show the mesh {Path(where).name}: "
                    f"{_first_line(error)}"
                ) from None
        for record in records:
            logging.getLogger("drake").handle(record)


def make_model_plant(model: PlanarArmModel | ModelFile) -> ModelHandles:
    """A standalone finalized plant of the model, without geometry."""
    return _fill(MultibodyPlant(time_step=0.0), None, model, [])


def _joint_to_world(plant, body) -> str | None:
    """The name of the joint by which ``body``'s chain of parent joints reaches the
    world (the model's own), or None when the chain ends at a free body."""
    parents = {}
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        parents.setdefault(joint.child_body().index(), joint)
    seen = set()
    while body.index() in parents and body.index() not in seen:
        seen.add(body.index())
        joint = parents[body.index()]
        if joint.parent_body().index() == plant.world_body().index():
            return joint.name()
        body = joint.parent_body()
    return None


def _check_mass_matrix(plant, model: ModelFile) -> None:
    """Refuses a model whose mass matrix is singular at its default configuration: a
    joint that moves nothing with mass (D = J M^-1 B has no value there)."""
    if plant.num_velocities() == 0:
        return
    try:
        check_mass_matrix("the model file", plant.CalcMassMatrix(plant.CreateDefaultContext()))
        return
    except FreeswingError:
        pass
    massless = [
        plant.get_body(BodyIndex(i)).name()
        for i in range(1, plant.num_bodies())  # 0: the world
        if plant.get_body(BodyIndex(i)).default_mass() == 0.0
    ]
    where = f" (links of zero mass: {', '.join(massless)})" if massless else ""
    raise FreeswingError(
        f"the model file {model.file!r} has a singular mass matrix{where}: every joint must "
        "move a link with mass and inertia"
    )


def _fill(plant, graph, model, notes, text=None) -> ModelHandles:
    if isinstance(model, PlanarArmModel):
        arm = add_planar_arm(plant, model.arm_parameters())
        plant.Finalize()
        passive = tuple(arm.joints[i - 1].name() for i in arm.params.passive)
        return ModelHandles(plant, graph, arm.end_effector, passive, arm, tuple(notes))
    if not isinstance(model, ModelFile):
        raise FreeswingError(f"unknown model type {type(model).__name__}")
    notes = list(notes)
    parser_map = _parse(plant, model, notes, text)
    if plant.num_constraints():  # before the locked joints take their couplings away
        _check_couplings(model, parser_map, text)
    passive, ratings = _finish_model_file(plant, model, parser_map, notes)
    end_effector = _model_file_end_effector(plant, model)
    return ModelHandles(plant, graph, end_effector, passive, None, tuple(notes), ratings)


def _check_couplings(model: ModelFile, parser_map, text) -> None:
    """Refuses a URDF <mimic> joint whose pair is not locked: a continuous plant cannot
    simulate the coupler constraint (the run would end in integrator_failure)."""
    try:
        root, _ = _urdf_root(model, parser_map, "", text)
    except FreeswingError:
        return  # not a URDF (an SDFormat coupler): Drake's own checks apply
    for joint in root.iter("joint"):
        mimic = joint.find("mimic")
        if mimic is None:
            continue
        pair = (joint.get("name"), mimic.get("joint"))
        if not all(name in model.locked_joints for name in pair):
            raise FreeswingError(
                f"the model file {model.file!r} couples joint {pair[0]!r} to {pair[1]!r} "
                "(<mimic>), which a continuous plant cannot simulate; lock both "
                "(model.locked_joints) or remove the coupling"
            )


def actuator_effort_limits(plant: Annotated[MultibodyPlant, Building()]) -> np.ndarray:
    """Each actuator's effort limit (inf where none), in actuation-port order, of a plant
    still being built: freeswing moves a model's limits into ``ModelHandles.ratings``
    before it finalizes the plant (Drake would clamp the actuation to them), so a
    finalized plant is refused (read its handles' ratings)."""
    if plant.is_finalized():
        raise FreeswingError(
            "plant is finalized: its effort limits are read while it is built (a model's "
            "are its ModelHandles.ratings)"
        )
    limits = np.full(plant.num_actuators(), np.inf)
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        limits[actuator.input_start()] = actuator.effort_limit()
    return limits


def control_model(scenario: Scenario, simulated: ModelHandles) -> ModelHandles:
    """The model the controller believes: the simulated one unless the scenario gives one."""
    if scenario.controller_model is None:
        return simulated
    believed = make_model_plant(scenario.controller_model)
    difference = _structural_difference(simulated.plant, believed.plant)
    if difference is not None:
        raise FreeswingError(
            "controller_model must have the simulated model's joints and actuators, in the "
            f"same order: {difference}"
        )
    return believed


def actuated_joint_names(plant: MultibodyPlant) -> list[str]:
    """The joint each actuator drives, in actuation-port order."""
    check_finalized(plant, "actuated_joint_names(): plant")
    return [actuator_joint_name(plant, name) for name in actuator_names(plant)]


def _structural_difference(simulated: MultibodyPlant, believed: MultibodyPlant) -> str | None:
    """What differs between two plants' coordinates and actuators (None: nothing)."""
    for what, count in (
        ("positions", MultibodyPlant.num_positions),
        ("velocities", MultibodyPlant.num_velocities),
        ("actuators", MultibodyPlant.num_actuators),
    ):
        if count(believed) != count(simulated):
            return f"it has {count(believed)} {what}, the simulated model {count(simulated)}"
    for what, names in (("q", position_names), ("actuator", actuated_joint_names)):
        pairs = zip(names(believed), names(simulated), strict=True)
        for k, (mine, theirs) in enumerate(pairs):
            if mine != theirs:
                return f"its {what}[{k}] is joint {mine!r}, the simulated model's {theirs!r}"
    return None


def configurations(plant: MultibodyPlant, q: ArrayLike) -> np.ndarray:
    """``q`` as rows of the plant's positions (N, nq): one configuration or many."""
    check_finalized(plant, "configurations(): plant")
    rows = np.atleast_2d(np.asarray(q, dtype=float))
    if rows.ndim != 2 or rows.shape[1] != plant.num_positions():
        raise FreeswingError(
            f"q must be configurations of {plant.num_positions()} joint positions (one row "
            f"each), got shape {np.shape(q)}"
        )
    return rows


def _bounded(function):
    """``function(plant, end_effector, q)`` refusing more than MAX_CONFIGURATIONS rows of
    q from a user (a call that would run for minutes); the package's own calls (a run's
    whole log, however long) take ``function`` itself (``unchecked``)."""

    @functools.wraps(function)
    def public(plant, end_effector, q):
        check_finalized(plant, f"{function.__name__}(): plant")
        rows = len(np.atleast_2d(np.asarray(q, dtype=object)))
        if rows > MAX_CONFIGURATIONS:
            raise FreeswingError(
                f"{function.__name__}(): q must be at most {MAX_CONFIGURATIONS:,} "
                f"configurations, got {rows:,}"
            )
        return function(plant, end_effector, q)

    return implementation(function)(public)


@_bounded
def task_positions(
    plant: MultibodyPlant, end_effector: Annotated[EndEffector, Of("plant")], q: ArrayLike
) -> np.ndarray:
    """The controlled position coordinates of the end-effector at each row of ``q`` (N, k)."""
    q = configurations(plant, q)
    context = plant.CreateDefaultContext()
    tip = np.empty((len(q), end_effector.position_size))
    for k, q_k in enumerate(q):
        plant.SetPositions(context, q_k)
        tip[k] = calc_task_position(plant, context, end_effector)
    return tip


@_bounded
def frame_rotations(
    plant: MultibodyPlant, end_effector: Annotated[EndEffector, Of("plant")], q: ArrayLike
) -> np.ndarray:
    """R_WF of the end-effector frame at each row of ``q`` (N, 3, 3)."""
    q = configurations(plant, q)
    context = plant.CreateDefaultContext()
    out = np.empty((len(q), 3, 3))
    for k, q_k in enumerate(q):
        plant.SetPositions(context, q_k)
        out[k] = end_effector.frame.CalcRotationMatrixInWorld(context).matrix()
    return out


def position_names(plant: MultibodyPlant) -> list[str]:
    """The joint owning each position coordinate, in q order."""
    check_finalized(plant, "position_names(): plant")
    names = [""] * plant.num_positions()
    for joint in _single_dof_joints(plant):
        for k in range(joint.num_positions()):
            names[joint.position_start() + k] = joint.name()
    return names


def chain_joints(plant: MultibodyPlant, end_effector: Annotated[EndEffector, Of("plant")]) -> list:
    """The joints with coordinates between the world and the end-effector, base first."""
    check_finalized(plant, "chain_joints(): plant")
    body = end_effector.frame.body()
    ancestors = []
    for joint in _single_dof_joints(plant):
        moved = plant.GetBodiesKinematicallyAffectedBy([joint.index()])
        if body.index() in moved:
            ancestors.append(joint)
    return sorted(
        ancestors,
        key=lambda j: len(plant.GetBodiesKinematicallyAffectedBy([j.index()])),
        reverse=True,
    )


@_bounded
def chain_points(
    plant: MultibodyPlant, end_effector: Annotated[EndEffector, Of("plant")], q: ArrayLike
) -> np.ndarray:
    """World positions of the chain's joints and the end-effector, (N, k + 2, 3).

    For each configuration in ``q`` (N, nq): the first joint's parent frame
    origin (the base), each joint's child frame origin, then the controlled
    point. What the figures draw, from the plant's own kinematics.
    """
    q = configurations(plant, q)
    joints = chain_joints(plant, end_effector)
    if not joints:
        raise FreeswingError(
            f"the end effector's frame {end_effector.frame.name()!r} moves with no joint: "
            "there is no chain to draw"
        )
    context = plant.CreateDefaultContext()
    world = plant.world_frame()
    frames = [joints[0].frame_on_parent()] + [j.frame_on_child() for j in joints]
    out = np.empty((len(q), len(frames) + 1, 3))
    zero = np.zeros(3)
    for k, q_k in enumerate(q):
        plant.SetPositions(context, q_k)
        for i, frame in enumerate(frames):
            out[k, i] = plant.CalcPointsPositions(context, frame, zero, world)[:, 0]
        out[k, -1] = plant.CalcPointsPositions(
            context, end_effector.frame, end_effector.p_FE, world
        )[:, 0]
    return out


__all__ = [
    "ModelHandles",
    "actuator_effort_limits",
    "add_model",
    "chain_points",
    "control_model",
    "make_model_plant",
    "position_names",
    "resolve_package_folder",
    "task_positions",
]


check_arguments(globals())
