"""A run as a value: the typed, frozen scenario, its defaults, and its YAML form.

Pure data: this module holds the scenario's types and every default of a run
(the integrator's, the guard's, the failure's), and imports no builder. A
``Scenario`` says everything one run needs: the model (the paper's planar
thin-rod arm, or any model file Drake's Parser reads), the desired path, the
initial state, the controller's settings, the simulator's, the guard and an
optional actuator failure. ``freeswing.runner.run`` runs it.

YAML in the layout of pydrake's ``yaml_dump_typed`` (which writes it; unions
of dataclasses carry a tag, ``model: !ModelFile {...}``), read by one parse
with libyaml and one typed walk that builds every dataclass through its
constructor. Values are checked once, where they enter: every dataclass
checks its own fields in ``__post_init__``, so a scenario object that exists
is a valid one. Errors are one ``FreeswingError`` sentence naming the key
(``path.radius``) and what was expected; a key given twice is named with both
lines."""

import dataclasses
import math
import os
import re
import types
import typing
import unicodedata
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_dump_typed

from freeswing.diagrams.arm import (
    LINK_RANGES,
    MAX_ABS_POSITION,
    MAX_ANGLE_DEG,
    MAX_GRAVITY,
    ArmParameters,
)
from freeswing.systems.arguments import check_arguments, conforms, is_number, shown
from freeswing.systems.arguments import check_period as _check_period
from freeswing.systems.controller import MIN_PERIOD_S, ControllerConfig
from freeswing.systems.dynamics import FreeswingError
from freeswing.systems.faults import (
    DEFAULT_BRAKE_DAMPING,
    DEFAULT_BRAKE_STIFFNESS,
    DEFAULT_CHECK_PERIOD,
    DETECTION_METHODS,
    FAULT_MODES,
    MAX_BRAKE_GAIN,
    MAX_OBSERVER_GAIN,
)
from freeswing.systems.rest import HoldSettings
from freeswing.systems.sensing import MAX_SEED, MAX_STD
from freeswing.systems.trajectories import MAX_PATH_COORDINATE_M, MAX_SWEEP_RAD

INITIAL_RULES = ("auto", "hanging", "ik")
CERTIFY_POLICIES = ("refuse", "record", "skip")
ACTUATOR_SOURCES = ("file", "from_limits")
TASK_KINDS = ("position", "pointing", "pose")
# Where the actuators saturate (``Scenario.saturation``).
SATURATION_SOURCES = ("torque_limits", "ratings")
_AXIS_LETTERS = "xyz"


# The integrator's defaults: Drake's error-controlled RK5 with its steps capped at 2.5 ms.
# On the paper's four paths the tip stays within 1e-6 m of the path and the joint angles
# within 1e-4 rad of a tight reference over the whole run (tests/test_accuracy.py), with
# 2.5x fewer evaluations than RK3 needs for that; there the cap, not the error control,
# sets the steps (none is rejected), and the error control guards faster motions.
# The cap is the one with the fewest evaluations that meets both bounds on all four
# (benchmarks/bench_closed_loop.py searches the settings): the loggers' 10 ms samples end
# steps, so a cap takes ceil(10 ms / cap) steps per sample, and the vertical line's joints
# need steps of about 3 ms or less: four steps per sample. Not 2.5 ms: four steps of
# exactly 2.5 ms land a rounding error short of a quarter of the samples, and the
# integrator then spent a sliver step there (11 % more evaluations). Caps of 2.51-3 ms
# take 14,007-14,014 evaluations; 2.6 ms keeps the joints within 2.2e-5 rad.
DEFAULT_INTEGRATOR = "runge_kutta5"
DEFAULT_ACCURACY = 1e-5
DEFAULT_MAX_STEP_SIZE = 0.0026
# The loggers sample every 10 ms. Logging every integration step (period 0) costs a third
# of the run: each publish evaluates the controller again.
DEFAULT_LOG_PERIOD = 0.01

# The largest |v0| (rad/s or m/s): a thousand times the guard's default rate bound.
MAX_ABS_RATE = 1e6


def _finite(
    key: str,
    value,
    *,
    positive: bool = False,
    nonnegative: bool = False,
    at_most: tuple[float, str] | None = None,
) -> float:
    """``value`` as a finite float; ``at_most`` (bound, unit) its largest value."""
    if isinstance(value, str | bool | bytes):  # float("3") would pass; True is 1
        raise FreeswingError(f"{key} must be a number, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise FreeswingError(f"{key} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise FreeswingError(f"{key} must be a finite number, got {value!r}")
    if positive and x <= 0.0:
        raise FreeswingError(f"{key} must be positive, got {value!r}")
    if nonnegative and x < 0.0:
        raise FreeswingError(f"{key} must be >= 0, got {value!r}")
    if at_most is not None and x > at_most[0]:
        raise FreeswingError(f"{key} must be at most {at_most[0]:g}{at_most[1]}, got {x!r}")
    return x


def _conforms(value, hint) -> bool:
    """Whether ``value`` has the type a scenario field's annotation ``hint`` names, by
    the rules of every public argument (``conforms``: a bool is not a number, a float
    is not an int, text is neither), with the YAML walk's containers: a list field takes
    a list, a tuple or a numpy array (its rows as lists), a mapping field a dict; a field
    of a scenario type (a model, a path, ...) is left to that field's own check, which
    names it."""
    import numpy as np

    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        return any(_conforms(value, a) for a in args)
    if origin is list:
        if isinstance(value, np.ndarray):
            value = value.tolist()
        return isinstance(value, list | tuple) and all(_conforms(v, args[0]) for v in value)
    if origin is dict:
        return isinstance(value, dict) and all(
            _conforms(k, args[0]) and _conforms(v, args[1]) for k, v in value.items()
        )
    if hint is float:  # a number; a field that must be finite says so, naming itself
        return is_number(value)
    return dataclasses.is_dataclass(hint) or conforms(value, hint)


def _check_types(obj, prefix: str, *, skip=()) -> None:
    """Each field of the scenario dataclass ``obj`` against its annotation, first of
    its checks: one sentence naming the field (``prefix.field``) and the value, in the
    words of the YAML walk (``_type_name``)."""
    hints = typing.get_type_hints(type(obj))
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if f.name not in skip and not _conforms(value, hints[f.name]):
            key = f"{prefix}.{f.name}" if prefix else f.name
            shown = " ".join(repr(value).split())  # one line, a numpy array's too
            raise FreeswingError(f"{key} must be {_type_name(hints[f.name])}, got {shown}")
        # A list field given a tuple or a numpy array holds the list the YAML walk would
        # make (an array's == is elementwise: two scenarios could not be compared).
        if typing.get_origin(hints[f.name]) is list and not isinstance(value, list):
            if isinstance(value, tuple):
                object.__setattr__(obj, f.name, list(value))
            elif hasattr(value, "tolist"):  # a numpy array
                object.__setattr__(obj, f.name, value.tolist())


def _finite_list(key: str, values, *, size: int | None = None, sizes=None) -> list[float]:
    if isinstance(values, str | bytes) or not hasattr(values, "__len__"):
        raise FreeswingError(f"{key} must be a list of numbers, got {values!r}")
    out = [_finite(f"{key}[{i}]", v) for i, v in enumerate(values)]
    allowed = sizes if sizes is not None else ((size,) if size is not None else None)
    if allowed is not None and len(out) not in allowed:
        wanted = " or ".join(str(s) for s in allowed)
        noun = "number" if allowed == (1,) else "numbers"
        raise FreeswingError(f"{key} must hold {wanted} {noun}, got {len(out)}: {values!r}")
    return out


# The largest path coordinate or radius (m) and the most a circle may turn: the path
# sources' bounds (freeswing.systems.trajectories).


def _angles(key: str, values, *, degrees: bool = True):
    """``values`` (a list, or one angle) if each lies within +-1,000 turns (MAX_ANGLE_DEG)."""
    bound = MAX_ANGLE_DEG if degrees else math.radians(MAX_ANGLE_DEG)
    if any(abs(v) > bound for v in (values if isinstance(values, list) else [values])):
        unit = "deg" if degrees else "rad"
        raise FreeswingError(
            f"{key} must lie within +-{bound:g} {unit} (1,000 turns), got {values!r}"
        )
    return values


def _within(key: str, values: list[float]) -> list[float]:
    """``values`` (metres) if each lies within +-MAX_PATH_COORDINATE_M."""
    if any(abs(v) > MAX_PATH_COORDINATE_M for v in values):
        raise FreeswingError(f"{key} must lie within +-{MAX_PATH_COORDINATE_M:g} m, got {values!r}")
    return values


def _one_of(key: str, value, choices) -> str:
    if value not in choices:
        raise FreeswingError(f"{key} must be one of {', '.join(choices)}, got {value!r}")
    return value


# ---------------------------------------------------------------------------
# Models.
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class PlanarArmModel:
    """The paper's arm: n uniform thin rods, revolute joints about z.

    Attributes:
        lengths: link lengths (m), base first; default our Table I.
        masses: link masses (kg).
        passive_joints: the paper's joint numbers (1 = base) without actuator.
        plane: "horizontal" (G = 0) or "vertical" (gravity along -y).
        damping: viscous joint damping (N m s / rad), every joint.
    """

    lengths: list[float] = field(default_factory=lambda: [1.0, 1.0, 1.0])
    masses: list[float] = field(default_factory=lambda: [1.0, 1.0, 1.0])
    passive_joints: list[int] = field(default_factory=lambda: [3])
    plane: str = "horizontal"
    damping: float = 0.0

    def __post_init__(self):
        _check_types(self, "model", skip=("damping",))  # one number or one per joint
        for key in ("lengths", "masses", "passive_joints"):
            value = getattr(self, key)
            if isinstance(value, str | bytes) or not hasattr(value, "__len__"):
                raise FreeswingError(f"model.{key} must be a list, got {value!r}")
        # ArmParameters holds the one rule for each of these; build it to check.
        self.arm_parameters()

    def arm_parameters(self) -> ArmParameters:
        return ArmParameters(
            lengths=tuple(self.lengths),
            masses=tuple(self.masses),
            passive=tuple(self.passive_joints),
            plane=self.plane,
            damping=self.damping,
        )

    @property
    def axes(self) -> str:
        return "xy"

    @property
    def task(self) -> str:
        return "position"


@dataclass(frozen=True)
class Payload:
    """A rigid body welded to a frame of a model file: a tool, a gripper, a load.

    Attributes:
        frame: the frame it is welded to (e.g. a UR5's "tool0").
        mass: kg, > 0.
        center_of_mass: its centre of mass in that frame (m).
        inertia: its principal moments of inertia about the centre of mass,
            along the frame's axes (kg m^2): [Ixx, Iyy, Izz]; empty: a point mass.
    """

    frame: str = ""
    mass: float = 1.0
    center_of_mass: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    inertia: list[float] = field(default_factory=list)

    def __post_init__(self):
        _check_types(self, "model.payload")
        if not isinstance(self.frame, str) or not self.frame:
            raise FreeswingError("model.payload.frame must name a frame of the model")
        mass = _finite("model.payload.mass", self.mass, positive=True)
        low, high = LINK_RANGES["mass"]
        if not low <= mass <= high:
            raise FreeswingError(
                f"model.payload.mass must lie within {low:g}..{high:g} kg (as a link's), got "
                f"{self.mass!r}"
            )
        _within(
            "model.payload.center_of_mass",
            _finite_list("model.payload.center_of_mass", self.center_of_mass, size=3),
        )
        moments = _finite_list("model.payload.inertia", self.inertia, sizes=(0, 3))
        if moments:
            a, b, c = sorted(moments)
            if a < 0.0 or a + b < c:
                raise FreeswingError(
                    "model.payload.inertia must be principal moments >= 0 that meet the "
                    f"triangle inequality, got {self.inertia!r}"
                )


# The factors a model file's mass_scale takes: a model believed wrong, not a mass that
# under- or overflows the dynamics (the planar arm's link masses span 1e-6..1e6 kg).
MASS_SCALE_RANGE = (1e-6, 1e6)


@dataclass(frozen=True)
class ModelFile:
    """Any model Drake's Parser reads (URDF, SDFormat, MJCF).

    Attributes:
        file: a path (relative ones are taken from the scenario file's folder)
            or a ``package://`` URL.
        package_map: package name -> folder, or ``pip:DISTRIBUTION`` for the
            folder holding that package's package.xml inside an installed
            Python distribution (e.g. example-robot-data).
        passive_joints: joints made passive: their actuators are removed at
            load time, so one file serves the intact and the failed arm.
        base_frame: a frame welded to the world, for models whose base is
            free (empty: the model must already be welded).
        end_effector_frame: the frame the controlled point is fixed in.
        end_effector_point: that point in the frame (m).
        axes: the controlled world coordinates, letters of "xyz".
        gravity: the world's gravity vector (m/s^2).
        actuators: "file" (the actuators the file declares: a URDF's
            transmissions) or "from_limits" (also one on every joint that has
            none, rated at the URDF's <limit effort>: the Franka Panda's URDF
            declares no transmission). A joint in passive_joints gets none.
        locked_joints: joint name -> value (rad or m): each is replaced by a
            weld at that value before the plant is finalized (a gripper's
            fingers the task does not use).
        task: what is controlled: "position" (the point's world ``axes``),
            "pointing" (those and the direction of ``tool_axis``: 2 more
            coordinates) or "pose" (those and the frame's whole orientation: 3
            more); the orientation comes from the path's ``orientation``.
        tool_axis: the tool's axis in the end-effector frame (pointing).
        mass_scale: body name -> factor on that body's mass and inertia ("*":
            every body not named), for a model believed wrong on purpose (a
            ``controller_model`` with +5 % masses); a URDF only.
        payload: a rigid body welded to one of the model's frames (a tool),
            or None.
    """

    file: str = ""
    package_map: dict[str, str] = field(default_factory=dict)
    passive_joints: list[str] = field(default_factory=list)
    base_frame: str = ""
    end_effector_frame: str = ""
    end_effector_point: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    axes: str = "xy"
    gravity: list[float] = field(default_factory=lambda: [0.0, 0.0, -9.81])
    actuators: str = "file"
    locked_joints: dict[str, float] = field(default_factory=dict)
    task: str = "position"
    tool_axis: list[float] = field(default_factory=lambda: [0.0, 0.0, 1.0])
    mass_scale: dict[str, float] = field(default_factory=dict)
    payload: Payload | None = None

    def __post_init__(self):
        _check_types(self, "model")
        for name, factor in self.mass_scale.items():
            x = _finite(f"model.mass_scale.{name}", factor, positive=True)
            if not MASS_SCALE_RANGE[0] <= x <= MASS_SCALE_RANGE[1]:
                raise FreeswingError(
                    f"model.mass_scale.{name} must lie within {MASS_SCALE_RANGE[0]:g}.."
                    f"{MASS_SCALE_RANGE[1]:g}, got {factor!r}"
                )
        if self.payload is not None and not isinstance(self.payload, Payload):
            raise FreeswingError(f"model.payload must be a Payload, got {self.payload!r}")
        _one_of("model.actuators", self.actuators, ACTUATOR_SOURCES)
        _one_of("model.task", self.task, TASK_KINDS)
        axis = _finite_list("model.tool_axis", self.tool_axis, size=3)
        if math.hypot(*axis) == 0.0:
            raise FreeswingError("model.tool_axis must not be the zero vector")
        for name, value in self.locked_joints.items():
            _finite(f"model.locked_joints.{name}", value)
            if name in self.passive_joints:
                raise FreeswingError(
                    f"model.locked_joints and model.passive_joints both name {name!r}"
                )
        if not isinstance(self.file, str) or not self.file:
            raise FreeswingError("model.file must name a model file (URDF, SDFormat or MJCF)")
        if any(unicodedata.category(c) == "Cc" for c in self.file):
            raise FreeswingError(f"model.file must not hold control characters, got {self.file!r}")
        if "://" in self.file and ".." in self.file.split("://", 1)[1].split("/"):
            raise FreeswingError(
                f"model.file {self.file!r} climbs out of its package ('..'); name the file "
                "inside it"
            )
        if not self.end_effector_frame:
            raise FreeswingError("model.end_effector_frame must name a frame of the model")
        _within(
            "model.end_effector_point",
            _finite_list("model.end_effector_point", self.end_effector_point, size=3),
        )
        if math.hypot(*_finite_list("model.gravity", self.gravity, size=3)) > MAX_GRAVITY:
            raise FreeswingError(
                f"model.gravity must be a vector of length at most {MAX_GRAVITY:g} m/s^2 (a "
                f"thousand g), got {self.gravity!r}"
            )
        axes = self.axes
        if not axes or any(a not in _AXIS_LETTERS for a in axes) or len(set(axes)) != len(axes):
            raise FreeswingError(
                f"model.axes must be distinct letters among x, y, z, got {self.axes!r}"
            )
        if len(set(self.passive_joints)) != len(self.passive_joints):
            raise FreeswingError(f"model.passive_joints lists a joint twice: {self.passive_joints}")


Model = PlanarArmModel | ModelFile


def axis_indices(axes: str) -> tuple[int, ...]:
    """ "xz" -> (0, 2): one to three of the letters x, y, z, each at most once."""
    if not axes or any(a not in _AXIS_LETTERS for a in axes) or len(set(axes)) != len(axes):
        raise FreeswingError(
            f"axes must be one to three of the letters x, y, z, each at most once, got {axes!r}"
        )
    return tuple(_AXIS_LETTERS.index(a) for a in axes)


# ---------------------------------------------------------------------------
# Paths.
# ---------------------------------------------------------------------------


# A run's durations (s): a path shorter than a millisecond is no path to track, and past
# 1e9 s (32 years) the simulated time has no precision left for a 1 ms step.
MIN_T_FINAL_S = 1e-3
MAX_DURATION_S = 1e9


def _check_t_final(t_final) -> float:
    t = _finite("path.t_final", t_final, positive=True)
    if not MIN_T_FINAL_S <= t <= MAX_DURATION_S:
        raise FreeswingError(
            f"path.t_final must lie within {MIN_T_FINAL_S:g}..{MAX_DURATION_S:g} s, got {t_final!r}"
        )
    return t


@dataclass(frozen=True)
class Orientation:
    """The end-effector frame's orientation along a path (pointing and pose tasks).

    Roll, pitch and yaw in degrees (Drake's RollPitchYaw: R = Rz(yaw) Ry(pitch)
    Rx(roll)), of the frame in world. Held at ``start_rpy_deg`` when
    ``end_rpy_deg`` is empty; else turned from start to end about one world
    axis (SLERP) on the path's own quintic time law. A pointing task points
    its tool axis along R tool_axis (the spin about it is free).
    """

    start_rpy_deg: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    end_rpy_deg: list[float] = field(default_factory=list)

    def __post_init__(self):
        _check_types(self, "path.orientation")
        for key in ("start_rpy_deg", "end_rpy_deg"):
            sizes = (3,) if key == "start_rpy_deg" else (0, 3)
            values = _finite_list(f"path.orientation.{key}", getattr(self, key), sizes=sizes)
            _angles(f"path.orientation.{key}", values)

    def rotations(self):
        """(R_start, R_end or None) as Drake RotationMatrix."""
        from pydrake.math import RollPitchYaw

        def rotation(rpy):
            return RollPitchYaw(*(math.radians(a) for a in rpy)).ToRotationMatrix()

        end = rotation(self.end_rpy_deg) if self.end_rpy_deg else None
        return rotation(self.start_rpy_deg), end


def _check_orientation(orientation):
    if orientation is not None and not isinstance(orientation, Orientation):
        raise FreeswingError(f"path.orientation must be an Orientation, got {orientation!r}")


@dataclass(frozen=True)
class LinePath:
    """A straight line with a rest-to-rest quintic time law; default the paper's.

    ``start`` and ``end`` have one coordinate per controlled axis (1, 2 or 3).
    """

    start: list[float] = field(default_factory=lambda: [0.5, -0.5])
    end: list[float] = field(default_factory=lambda: [-0.5, 0.5])
    t_final: float = 5.0
    orientation: Orientation | None = None

    def __post_init__(self):
        _check_types(self, "path")
        _check_orientation(self.orientation)
        start = _within("path.start", _finite_list("path.start", self.start, sizes=(1, 2, 3)))
        end = _within("path.end", _finite_list("path.end", self.end, sizes=(1, 2, 3)))
        if len(end) != len(start):
            raise FreeswingError(
                f"path.start and path.end must hold as many numbers, got {len(start)} "
                f"({self.start!r}) and {len(end)} ({self.end!r})"
            )
        _check_t_final(self.t_final)

    @property
    def m(self) -> int:
        return len(self.start)


@dataclass(frozen=True)
class CirclePath:
    """A circle (or arc) with a quintic time law on its angle; default the paper's.

    ``center`` has 2 coordinates (a circle in the plane of the two controlled
    axes) or 3 (a circle in space, in the plane normal to ``normal``).
    """

    center: list[float] = field(default_factory=lambda: [0.0, 0.0])
    radius: float = 0.5
    normal: list[float] = field(default_factory=lambda: [0.0, 0.0, 1.0])
    start_angle: float = 0.0
    sweep: float = 2 * math.pi
    t_final: float = 5.0
    orientation: Orientation | None = None

    def __post_init__(self):
        _check_types(self, "path")
        _check_orientation(self.orientation)
        _within("path.center", _finite_list("path.center", self.center, sizes=(2, 3)))
        _within("path.radius", [_finite("path.radius", self.radius, positive=True)])
        normal = _finite_list("path.normal", self.normal, size=3)
        if not 0.0 < math.hypot(*normal) < math.inf:
            raise FreeswingError(
                f"path.normal must be a nonzero vector that has a length, got {self.normal!r}"
            )
        if len(self.center) == 2 and not (normal[0] == normal[1] == 0.0 < normal[2]):
            raise FreeswingError(
                f"path.normal {self.normal!r} turns only a circle in space (a center of 3 "
                "coordinates); a circle of a 2-coordinate center lies in the plane of the two "
                "controlled axes"
            )
        _angles("path.start_angle", _finite("path.start_angle", self.start_angle), degrees=False)
        if abs(_finite("path.sweep", self.sweep)) > MAX_SWEEP_RAD:
            raise FreeswingError(
                f"path.sweep must lie within +-{MAX_SWEEP_RAD:.6g} rad (1,000 turns), "
                f"got {self.sweep!r}"
            )
        _check_t_final(self.t_final)

    @property
    def m(self) -> int:
        return len(self.center)


@dataclass(frozen=True)
class WaypointsPath:
    """Waypoints joined by straight rest-to-rest quintic segments.

    Segment durations are proportional to their lengths and add up to
    ``t_final``.
    """

    points: list[list[float]] = field(
        default_factory=lambda: [[0.5, -0.5], [0.0, 0.5], [-0.5, -0.5]]
    )
    t_final: float = 5.0
    orientation: Orientation | None = None

    def __post_init__(self):
        _check_types(self, "path")
        _check_orientation(self.orientation)
        if isinstance(self.points, str | bytes) or not hasattr(self.points, "__len__"):
            raise FreeswingError(f"path.points must be a list of waypoints, got {self.points!r}")
        if len(self.points) < 2:
            raise FreeswingError(f"path.points needs at least two waypoints, got {self.points!r}")
        if len(self.points) > MAX_LIST_ITEMS:  # what a scenario file may hold, so its YAML reloads
            raise FreeswingError(
                f"path.points holds {len(self.points):,} waypoints, more than a list's "
                f"{MAX_LIST_ITEMS:,}"
            )
        first = _within(
            "path.points[0]", _finite_list("path.points[0]", self.points[0], sizes=(1, 2, 3))
        )
        previous = first
        for i, point in enumerate(self.points[1:], start=1):
            point = _within(
                f"path.points[{i}]", _finite_list(f"path.points[{i}]", point, size=len(first))
            )
            if point == previous:  # the source's rule, where the scenario is made
                raise FreeswingError(
                    f"path.points[{i - 1}] and path.points[{i}] are the same point {point}: "
                    "a segment needs two distinct waypoints"
                )
            previous = point
        _check_t_final(self.t_final)

    @property
    def m(self) -> int:
        return len(self.points[0])


Path_ = LinePath | CirclePath | WaypointsPath


# ---------------------------------------------------------------------------
# Initial state, simulator, scenario.
# ---------------------------------------------------------------------------

# The null-space posture term's natural frequency (rad/s) in a scenario's controller: on
# by default wherever it acts (r > m), so a redundant arm's self-motion is held, not left
# to gravity (README, "The arm's posture"). ControllerConfig's own default stays 0 (the
# paper's minimum-norm law) for the controller composed into any diagram.
SCENARIO_POSTURE_FREQUENCY = 5.0


def scenario_controller(**fields) -> ControllerConfig:
    """A scenario's controller settings: ControllerConfig's defaults, with the posture term
    on (``posture_frequency`` SCENARIO_POSTURE_FREQUENCY; it acts only where r > m).

    What a scenario file's ``controller:`` section starts from (a field it leaves out takes
    this value), and ``Scenario()``'s controller."""
    known = {f.name for f in dataclasses.fields(ControllerConfig)}
    for name in fields:
        if name not in known:
            raise FreeswingError(
                f"scenario_controller(): unknown field {name!r}; ControllerConfig's fields are "
                f"{', '.join(sorted(known))}"
            )
    return ControllerConfig(**{"posture_frequency": SCENARIO_POSTURE_FREQUENCY, **fields})


@dataclass(frozen=True)
class InitialState:
    """Where the arm starts.

    Attributes:
        q0: explicit joint positions (empty: use ``rule``).
        v0: joint velocities (empty: at rest).
        rule: "hanging" (the planar preset's passive links hang along
            gravity: the README's "paper's choices", item 4), "ik" (inverse kinematics puts the
            tip on the path's start from ``seed``, passive joints at rest
            under gravity where possible), or "auto" (hanging where it
            applies, else ik).
        seed: the nominal configuration IK starts from (empty: the model's
            default positions).
        passive_angle_deg: with the hanging rule, the world angle (deg, from
            +x) the passive links point at; -90 hangs them along gravity
            (the default), 90 holds them up.
        tip_offset: start the tip this far (m, one value per controlled
            axis) from the path's start point, to exercise the error
            dynamics of Theorem 1 (empty: on the path).
    """

    q0: list[float] = field(default_factory=list)
    v0: list[float] = field(default_factory=list)
    rule: str = "auto"
    seed: list[float] = field(default_factory=list)
    passive_angle_deg: float = -90.0
    tip_offset: list[float] = field(default_factory=list)

    def __post_init__(self):
        _check_types(self, "initial")
        for i, x in enumerate(_finite_list("initial.q0", self.q0)):
            if abs(x) > MAX_ABS_POSITION:
                raise FreeswingError(
                    f"initial.q0[{i}] must lie within +-{MAX_ABS_POSITION:g} (rad or m), got "
                    f"{x:g}: beyond it a joint's angle has no precision left to move by"
                )
        for i, x in enumerate(_finite_list("initial.v0", self.v0)):
            if abs(x) > MAX_ABS_RATE:
                raise FreeswingError(
                    f"initial.v0[{i}] must lie within +-{MAX_ABS_RATE:g} (rad/s or m/s), got {x:g}"
                )
        _finite_list("initial.seed", self.seed)
        _one_of("initial.rule", self.rule, INITIAL_RULES)
        _angles(
            "initial.passive_angle_deg",
            _finite("initial.passive_angle_deg", self.passive_angle_deg),
        )
        _within("initial.tip_offset", _finite_list("initial.tip_offset", self.tip_offset))


@dataclass(frozen=True)
class SimulatorSettings:
    """The integrator, in the field names of Drake's SimulatorConfig.

    The defaults (RK5, accuracy 1e-5, steps of at most 2.6 ms) keep the tip
    within 1e-6 m and the joints within 1e-4 rad of a tight reference on all
    four paper scenarios (tests/test_accuracy.py; benchmarks/bench_closed_loop.py).

    A subset of SimulatorConfig is kept here (not SimulatorConfig itself) so
    that scenario files stay loadable on Drake versions that drop a field.

    Attributes:
        integration_scheme: a Drake integrator name (runge_kutta3, ...).
        accuracy: the error-controlled integrator's target accuracy.
        max_step_size: the largest step (s), 10 us..1e9 s.
        use_error_control: error control on (True) or fixed steps.
        log_period: seconds between logged samples (0: every step; else at
            least 10 us, and at most the run's duration).
        max_wall_seconds: the run's budget of wall-clock time; a run that
            overruns it ends with the outcome "limit" (0: no budget).
        stall_seconds: a run that simulates less than 1e-4 s per second of
            wall-clock time over this many seconds ends "stalled" (0: never).
    """

    integration_scheme: str = DEFAULT_INTEGRATOR
    accuracy: float = DEFAULT_ACCURACY
    max_step_size: float = DEFAULT_MAX_STEP_SIZE
    use_error_control: bool = True
    log_period: float = DEFAULT_LOG_PERIOD
    max_wall_seconds: float = 600.0
    stall_seconds: float = 60.0

    def __post_init__(self):
        _check_types(self, "simulator")
        from pydrake.systems.analysis import GetIntegrationSchemes

        _one_of("simulator.integration_scheme", self.integration_scheme, GetIntegrationSchemes())
        _finite("simulator.accuracy", self.accuracy, positive=True)
        if self.accuracy >= 1.0:
            raise FreeswingError(f"simulator.accuracy must be below 1, got {self.accuracy!r}")
        step = _finite("simulator.max_step_size", self.max_step_size, positive=True)
        if not MIN_PERIOD_S <= step <= MAX_DURATION_S:
            raise FreeswingError(
                f"simulator.max_step_size must lie within {MIN_PERIOD_S:g}..{MAX_DURATION_S:g} s "
                f"(a smaller step makes a run of a second take hours), got {self.max_step_size!r}"
            )
        log = _finite("simulator.log_period", self.log_period, nonnegative=True)
        if log != 0.0 and not MIN_PERIOD_S <= log <= MAX_DURATION_S:
            raise FreeswingError(
                f"simulator.log_period must be 0 (every step) or lie within "
                f"{MIN_PERIOD_S:g}..{MAX_DURATION_S:g} s, got {self.log_period!r}"
            )
        for key in ("max_wall_seconds", "stall_seconds"):
            value = getattr(self, key)
            if _finite(f"simulator.{key}", value, nonnegative=True) > MAX_DURATION_S:
                raise FreeswingError(
                    f"simulator.{key} must lie within 0..{MAX_DURATION_S:g} s, got {value!r}"
                )
        if not isinstance(self.use_error_control, bool):
            raise FreeswingError(
                f"simulator.use_error_control must be true or false, got {self.use_error_control!r}"
            )

    def simulator_config(self):
        from pydrake.systems.analysis import SimulatorConfig

        return SimulatorConfig(
            integration_scheme=self.integration_scheme,
            accuracy=self.accuracy,
            max_step_size=self.max_step_size,
            use_error_control=self.use_error_control,
        )


@dataclass(frozen=True)
class GuardSettings:
    """What stops a run on an accepted integration step, beside the paper's criterion.

    The paper's criterion det(D D^T) <= controller.singularity_threshold has
    units and scales with the arm; these bounds catch the runs it misses
    (torques past 1e10 N m while det(D D^T) stays above eps, a null-space
    joint spinning up), before Drake's integrator gives up without a name.
    Whichever fires first is named, with t and q of the accepted step. Each
    is off at 0.

    The relative measure is dimensionless. The torque and rate bounds are
    backstops, far above what any manipulator delivers (an industrial arm's
    largest joints are rated near 1e4 N m and a few rad/s), so they never
    touch a run a real arm could follow: the paper's figures peak at 416 N m
    and 34 rad/s. Near a singularity the exact law's torques pass 1e6 N m
    just before det(D D^T) reaches eps (Table I, R = 1.2 m: 1e6 N m at
    t = 1.0346 s, det(D D^T) = 1e-7 at 1.0346 s), so there the torque bound
    and the paper's criterion fire together; a scenario that must show the
    paper's criterion alone sets the bounds to 0.

    Attributes:
        relative_measure: stop when det(D D^T) falls below this fraction of
            its value at the start.
        max_abs_torque_Nm: stop when an actuator's torque exceeds this.
        max_abs_joint_rate_rad_per_s: stop when a joint rate exceeds this.
    """

    relative_measure: float = 1e-7
    max_abs_torque_Nm: float = 1e6
    max_abs_joint_rate_rad_per_s: float = 1e3

    def __post_init__(self):
        _check_types(self, "guard")
        _finite("guard.relative_measure", self.relative_measure, nonnegative=True)
        if self.relative_measure >= 1.0:
            raise FreeswingError(
                "guard.relative_measure is a fraction of the start's det(D D^T) and must be "
                f"below 1 (0: off), got {self.relative_measure!r}"
            )
        _finite("guard.max_abs_torque_Nm", self.max_abs_torque_Nm, nonnegative=True)
        _finite(
            "guard.max_abs_joint_rate_rad_per_s",
            self.max_abs_joint_rate_rad_per_s,
            nonnegative=True,
        )


# The responses a run with a failure compares (``FailureSpec.variant``).
VARIANTS = ("no_failure", "no_switch", "brake", "switch")

# The momentum observer's bandwidth K_O (1/s) and the residual threshold (N m).
# Measured on the paper's vertical paths (accuracy 1e-5, null-space damping
# 10 N m s/rad): without a failure the residual peaks at 3.0e-5 N m (line)
# and 9.0e-5 N m (circle); at t = 2 s motor3 carries only about 0.15 N m on
# the line (its link hangs), and the residual of that missing torque crosses
# 0.05 N m within 2 ms. A motor that fails while carrying less than the
# threshold is seen once its command grows past it.
DEFAULT_OBSERVER_GAIN = 200.0
DEFAULT_RESIDUAL_THRESHOLD = 0.05
# Real arms (actuators with ratings): the threshold of actuator k is
# 0.05 % of its rating + 25 % of its filtered commanded torque + 5 sigma of the
# residual's noise (FailureSpec). A model off by a few percent in its masses
# leaves a residual of a few percent of each joint's load (measured: see the
# README's failure section); a motor that fails leaves all of its torque.
DEFAULT_THRESHOLD_RATING_FRACTION = 5e-4
DEFAULT_THRESHOLD_LOAD_FRACTION = 0.25
DEFAULT_THRESHOLD_NOISE_SIGMAS = 5.0


# A detection threshold's bounds: 1e12 N m (past any actuator's rating), and a factor on
# a rating, a load or a noise of at most 1e6 (beyond, no failure could ever be seen).
MAX_THRESHOLD_NM = 1e12
MAX_THRESHOLD_FACTOR = 1e6


@dataclass(frozen=True, kw_only=True)
class FailureSpec:
    """Which actuator fails, when, how, and how the controller learns of it.

    Attributes:
        actuator: the failed actuator's name in the plant, e.g. "motor3".
        time: failure time (s), 0..1e9.
        mode: "free_swinging" (torque 0, the paper's case), "locked" (braked
            at the failure) or "stuck" (torque frozen at its last value).
        detection: "told" (the supervisor learns at time + told_delay) or
            "observer" (a momentum-residual observer and a threshold).
        observer_gain: the observer's K_O (1/s), > 0.
        threshold: the residual threshold (N m), > 0 and at most 1e12.
        told_delay: seconds from the failure to the supervisor being told,
            0..1e9.
        check_period: seconds between the supervisor's residual checks, > 0.
        brake_stiffness, brake_damping: the brake of the ``locked`` mode and
            of the ``brake`` variant (N m / rad, N m s / rad), > 0 and at most
            1e12.
        variant: how the controller responds (``VARIANTS``): "switch" (the
            paper's law takes over), "no_switch", "brake", or "no_failure"
            (the fault is not injected: the healthy reference).
        threshold_rating_fraction: with a rating (``ModelHandles.ratings``),
            an actuator's fixed part of the threshold is this fraction of it
            (without one, ``threshold``), >= 0.
        threshold_load_fraction: plus this fraction of the actuator's
            commanded torque, filtered like the residual (model error makes a
            residual in proportion to the load), >= 0.
        threshold_noise_sigmas: plus this many standard deviations of the
            residual's noise, K_O |M(q) sigma_v| from the scenario's sensing,
            >= 0 (each of the three factors at most 1e6). Per actuator k, at each check:
            threshold_k = fixed_k + load_fraction |tau_k| + sigmas * sigma_k
            (``freeswing.systems.faults.ResidualThresholds``).
    """

    actuator: str = ""
    time: float = 2.0
    mode: str = "free_swinging"
    detection: str = "observer"
    observer_gain: float = DEFAULT_OBSERVER_GAIN
    threshold: float = DEFAULT_RESIDUAL_THRESHOLD
    told_delay: float = 0.0
    check_period: float = DEFAULT_CHECK_PERIOD
    brake_stiffness: float = DEFAULT_BRAKE_STIFFNESS
    brake_damping: float = DEFAULT_BRAKE_DAMPING
    variant: str = "switch"
    threshold_rating_fraction: float = DEFAULT_THRESHOLD_RATING_FRACTION
    threshold_load_fraction: float = DEFAULT_THRESHOLD_LOAD_FRACTION
    threshold_noise_sigmas: float = DEFAULT_THRESHOLD_NOISE_SIGMAS

    def __post_init__(self):
        _check_types(self, "failure")
        for key in ("rating_fraction", "load_fraction", "noise_sigmas"):
            _finite(
                f"failure.threshold_{key}",
                getattr(self, f"threshold_{key}"),
                nonnegative=True,
                at_most=(MAX_THRESHOLD_FACTOR, ""),
            )
        if not isinstance(self.actuator, str):
            raise FreeswingError(f"failure.actuator must be a name, got {self.actuator!r}")
        _finite("failure.time", self.time, nonnegative=True, at_most=(MAX_DURATION_S, " s"))
        _one_of("failure.mode", self.mode, FAULT_MODES)
        _one_of("failure.detection", self.detection, DETECTION_METHODS)
        _finite("failure.observer_gain", self.observer_gain, positive=True)
        if self.observer_gain > MAX_OBSERVER_GAIN:
            raise FreeswingError(
                f"failure.observer_gain must be at most {MAX_OBSERVER_GAIN:g} 1/s, got "
                f"{self.observer_gain!r}"
            )
        _finite(
            "failure.threshold", self.threshold, positive=True, at_most=(MAX_THRESHOLD_NM, " N m")
        )
        _finite(
            "failure.told_delay", self.told_delay, nonnegative=True, at_most=(MAX_DURATION_S, " s")
        )
        _finite("failure.check_period", self.check_period, positive=True)
        _check_period(self.check_period, "failure.check_period")
        for name, unit in (("stiffness", " N m/rad"), ("damping", " N m s/rad")):
            _finite(
                f"failure.brake_{name}",
                getattr(self, f"brake_{name}"),
                positive=True,
                at_most=(MAX_BRAKE_GAIN, unit),
            )
        _one_of("failure.variant", self.variant, VARIANTS)


@dataclass(frozen=True)
class SensingSettings:
    """What a sampled controller measures (``controller.period`` > 0): the joint state
    with seeded Gaussian noise, optionally one sample late (``JointStateSensor``).

    Attributes:
        position_std: standard deviation of the noise on q (rad or m): one
            value for every joint, or one per position; empty: none.
        velocity_std: of the noise on v (rad/s or m/s), likewise.
        delay: True: the laws and the observer read the sample before the
            latest (one period old).
        seed: the noise generator's seed (an integer >= 0): a run is repeatable.
    """

    position_std: list[float] = field(default_factory=list)
    velocity_std: list[float] = field(default_factory=list)
    delay: bool = False
    seed: int = 0

    def __post_init__(self):
        import numpy as np

        if isinstance(self.seed, np.integer):  # as a joint number takes one: its int
            object.__setattr__(self, "seed", int(self.seed))
        _check_types(self, "sensing")
        for key in ("position_std", "velocity_std"):
            values = _finite_list(f"sensing.{key}", getattr(self, key))
            if any(x < 0.0 for x in values):
                raise FreeswingError(f"sensing.{key} must be >= 0, got {getattr(self, key)!r}")
            if any(x > MAX_STD for x in values):
                raise FreeswingError(
                    f"sensing.{key} must be at most {MAX_STD:g} (rad or m, per s), got "
                    f"{getattr(self, key)!r}"
                )
        if not isinstance(self.delay, bool):
            raise FreeswingError(f"sensing.delay must be true or false, got {self.delay!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise FreeswingError(f"sensing.seed must be an integer >= 0, got {self.seed!r}")
        if self.seed > MAX_SEED:  # the longest integer its YAML keeps one
            raise FreeswingError(
                f"sensing.seed must be at most {MAX_SEED} (18 digits), got {self.seed!r}"
            )

    @property
    def active(self) -> bool:
        """True when the sensor changes what the controller reads (noise or delay)."""
        return self.delay or any(self.position_std) or any(self.velocity_std)


@dataclass(frozen=True)
class Scenario:
    """One tracking run, as data.

    Attributes:
        name: what outputs call the run.
        model: the simulated arm.
        path: the desired end-effector path.
        hold_time: seconds simulated after the path ends (the tip held at
            its end point).
        initial: the initial state.
        controller: the controller's settings (``scenario_controller``:
            ControllerConfig's defaults with the posture term on where r > m).
        controller_model: the model the controller believes (default: the
            simulated one); it must have the same joints, in the same order.
        simulator: the integrator.
        certify: "refuse" (a path that leaves the certified nonsingular
            region is refused before simulating), "record" (certify, record,
            simulate anyway) or "skip".
        failure: an actuator failing mid-run (``FailureSpec``: which, when,
            how, how it is detected, and the controller's response); the
            model keeps that actuator, which the fault zeroes.
        guard: the scale-aware bounds that stop a run (``GuardSettings``).
        hold: what the arm does during ``hold_time`` (``HoldSettings``): the
            tip held (``hold``), or the passive link brought to rest first
            (``rest``; ``hold: rest`` in YAML).
        saturation: where the actuators saturate: "torque_limits" (at
            ``controller.torque_limits``; none when it is empty) or "ratings"
            (each actuator at its rating, the model's ``torque_ratings_Nm``: a
            URDF's transmissions' or <limit effort>). Either way the samples
            beyond the limits are counted.
        sensing: the noise and delay of what a sampled controller measures
            (``SensingSettings``; needs ``controller.period`` > 0).
    """

    name: str = "scenario"
    model: Model = field(default_factory=PlanarArmModel)
    path: Path_ = field(default_factory=LinePath)
    hold_time: float = 0.0
    initial: InitialState = field(default_factory=InitialState)
    controller: ControllerConfig = field(default_factory=scenario_controller)
    controller_model: Model | None = None
    simulator: SimulatorSettings = field(default_factory=SimulatorSettings)
    certify: str = "refuse"
    failure: FailureSpec | None = None
    guard: GuardSettings = field(default_factory=GuardSettings)
    hold: HoldSettings = field(default_factory=HoldSettings)
    saturation: str = "torque_limits"
    sensing: SensingSettings = field(default_factory=SensingSettings)

    def __hash__(self) -> int:
        """The hash of its YAML text (``dump_scenario``), which equal scenarios share: a
        scenario is a value, a key of a dict or a member of a set (its lists would not
        hash)."""
        return hash(dump_scenario(self))

    def __post_init__(self):
        _check_types(self, "")
        if not isinstance(self.name, str) or not self.name:
            raise FreeswingError(f"name must be a non-empty string, got {self.name!r}")
        if any(unicodedata.category(c) == "Cc" for c in self.name):
            raise FreeswingError(
                f"name must not hold control characters (a newline, a NUL), got {self.name!r}"
            )
        if "$" in self.name:  # matplotlib reads $...$ in a title as math, and may fail
            raise FreeswingError(
                f"name must not hold '$' (the figures' titles would read it as math), got "
                f"{self.name!r}"
            )
        if len(self.name) > MAX_NAME_CHARACTERS:
            raise FreeswingError(
                f"name must be at most {MAX_NAME_CHARACTERS} characters (it titles the "
                f"figures), got {len(self.name):,}: {self.name[:40]!r}..."
            )
        if _finite("hold_time", self.hold_time, nonnegative=True) > MAX_DURATION_S:
            raise FreeswingError(
                f"hold_time must lie within 0..{MAX_DURATION_S:g} s, got {self.hold_time!r}"
            )
        _one_of("certify", self.certify, CERTIFY_POLICIES)
        _one_of("saturation", self.saturation, SATURATION_SOURCES)
        if isinstance(self.simulator, SimulatorSettings) and isinstance(
            self.path, LinePath | CirclePath | WaypointsPath
        ):
            if self.simulator.log_period > self.path.t_final + self.hold_time:
                raise FreeswingError(
                    f"simulator.log_period ({self.simulator.log_period:g} s) must not exceed "
                    f"the run ({self.path.t_final + self.hold_time:g} s): it would log only t = 0"
                )
        if self.saturation == "ratings" and self.controller.torque_limits:
            raise FreeswingError(
                "saturation: ratings saturates at the model's ratings; controller.torque_limits "
                f"({self.controller.torque_limits!r}) must then be empty"
            )
        for key, kinds in (
            ("model", (PlanarArmModel, ModelFile)),
            ("path", (LinePath, CirclePath, WaypointsPath)),
            ("initial", (InitialState,)),
            ("controller", (ControllerConfig,)),
            ("controller_model", (PlanarArmModel, ModelFile, type(None))),
            ("simulator", (SimulatorSettings,)),
            ("guard", (GuardSettings,)),
            ("failure", (FailureSpec, type(None))),
            ("hold", (HoldSettings,)),
            ("sensing", (SensingSettings,)),
        ):
            value = getattr(self, key)
            if not isinstance(value, kinds):
                names = " or ".join("None" if k is type(None) else k.__name__ for k in kinds)
                raise FreeswingError(f"{key} must be a {names}, got {value!r}")
        m = len(self.model.axes)
        if self.path.m != m:
            raise FreeswingError(
                f"the path has {self.path.m} coordinates but the model controls {m} "
                f"({self.model.axes})"
            )
        oriented = self.model.task != "position"
        if oriented and self.path.orientation is None:
            raise FreeswingError(
                f"a {self.model.task} task needs the path's orientation (path.orientation: "
                "start_rpy_deg, and end_rpy_deg to turn)"
            )
        if not oriented and self.path.orientation is not None:
            raise FreeswingError(
                "path.orientation needs a pointing or pose task (model.task); this model "
                "controls a position"
            )
        if self.initial.tip_offset and len(self.initial.tip_offset) != m:
            raise FreeswingError(
                f"initial.tip_offset needs {m} values (one per controlled axis), got "
                f"{len(self.initial.tip_offset)}"
            )
        if isinstance(self.path, CirclePath) and self.path.m == 3 and m != 3:
            raise FreeswingError("a circle with a 3-coordinate centre needs three controlled axes")
        if self.controller_model is not None and type(self.controller_model) is not type(
            self.model
        ):
            raise FreeswingError(
                "controller_model must be the same kind of model as model "
                f"({type(self.model).__name__})"
            )

        if self.sensing.active and self.controller.period == 0.0:
            raise FreeswingError(
                "sensing (noise or a delay) is what a sampled controller measures: set "
                "controller.period (s), e.g. 0.001 for a 1 kHz loop"
            )

    @property
    def duration(self) -> float:
        """Simulated seconds: the path, then the hold."""
        return float(self.path.t_final) + float(self.hold_time)


# ---------------------------------------------------------------------------
# YAML: one parse by libyaml, one typed walk through the constructors.
# ---------------------------------------------------------------------------

# A scenario's name titles its figures and its progress line.
MAX_NAME_CHARACTERS = 200

# A scenario file is a few kB; reading more is a mistake (or /dev/zero).
MAX_SCENARIO_BYTES = 10_000_000
# The most values (scalars, lists and mappings, aliases counted each time they are
# used) a scenario may hold, and the most items of any one list: a waypoint path of
# 1,000 points in 3-D holds about 4,000 values.
MAX_VALUES = 20_000
MAX_LIST_ITEMS = 1_000

_BASE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_BOOL_TAG = "tag:yaml.org,2002:bool"
_INT_TAG = "tag:yaml.org,2002:int"
_FLOAT_TAG = "tag:yaml.org,2002:float"
# YAML 1.1's timestamps: 2001-01-01 is text in YAML 1.2 (a name, a label), not a date.
_TIMESTAMP_TAG = "tag:yaml.org,2002:timestamp"
# YAML 1.2's numbers (its core schema), not 1.1's: 010 is ten (not octal 8), 0o10 is
# eight and 0x10 sixteen; no sexagesimal 1:30 (90), no 1_000, no 0b101. An integer of
# more than 18 digits is read as the float it stands for (a 5,000-digit integer is past
# Python's int-from-text limit; 1e35 is the same number); a hexadecimal or octal one
# stays within 15 digits.
_INT = re.compile(r"^(?:[-+]?(?:0+|0*[1-9][0-9]{0,17})|0x[0-9a-fA-F]{1,15}|0o[0-7]{1,15})$")
_LONG_INT = re.compile(r"^[-+]?0*[1-9][0-9]{18,}$")
# YAML 1.1's merge key (<<: {kp: 5}), which YAML 1.2 has not: a key like any other.
_MERGE_TAG = "tag:yaml.org,2002:merge"


def _int_of(text: str) -> int:
    """The value of a YAML 1.2 integer that ``_INT`` matches."""
    if text.startswith(("0x", "0o")):
        return int(text[2:], 16 if text[1] == "x" else 8)
    return int(text)


_FLOAT = re.compile(
    r"^[-+]?(?:(?:[0-9]+\.[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?|[0-9]+[eE][-+]?[0-9]+)$"
    r"|^[-+]?\.(?:inf|Inf|INF)$|^\.(?:nan|NaN|NAN)$"
)


class _Loader(_BASE_LOADER):
    """libyaml's safe loader; ``!Tag {...}`` becomes a mapping with "_tag": "!Tag".

    Only true and false are booleans (YAML 1.2), as pydrake reads them: a
    ``yes``, ``no``, ``on`` or ``off`` stays text, which a true/false field
    refuses. Numbers are YAML 1.2's too (``_INT``, ``_FLOAT``), and a date is text
    (``!!timestamp`` too).
    """

    yaml_implicit_resolvers = {
        first: [
            (tag, regexp)
            for tag, regexp in resolvers
            if tag not in (_BOOL_TAG, _INT_TAG, _FLOAT_TAG, _TIMESTAMP_TAG, _MERGE_TAG)
        ]
        for first, resolvers in _BASE_LOADER.yaml_implicit_resolvers.items()
    }


_Loader.add_implicit_resolver(
    _BOOL_TAG, re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF")
)
_Loader.add_implicit_resolver(_INT_TAG, _INT, list("-+0123456789"))
_Loader.add_constructor(_MERGE_TAG, lambda loader, node: loader.construct_scalar(node))
_Loader.add_implicit_resolver(_FLOAT_TAG, _FLOAT, list("-+0123456789."))
_Loader.add_implicit_resolver(_FLOAT_TAG, _LONG_INT, list("-+123456789"))


def _bool(loader, node):
    """A boolean is true or false (YAML 1.2), even tagged: ``!!bool yes`` is refused."""
    text = loader.construct_scalar(node)
    if text not in ("true", "True", "TRUE", "false", "False", "FALSE"):
        raise FreeswingError(
            f"{text!r} (line {node.start_mark.line + 1}) is not a boolean: use true or false"
        )
    return text.lower() == "true"


_Loader.add_constructor(_BOOL_TAG, _bool)


def _tagged_number(loader, node):
    """``!!int`` and ``!!float`` by YAML 1.2's rules too: ``!!int 010`` is 10, not octal 8,
    ``!!int 0x10`` 16, and ``1:30``, ``1_000``, ``0b101`` or text that is no number are
    refused by name."""
    text = loader.construct_scalar(node) if isinstance(node, yaml.ScalarNode) else None
    tag = "int" if node.tag == _INT_TAG else "float"
    if isinstance(text, str):
        if _INT.match(text):
            return _int_of(text) if tag == "int" else float(_int_of(text))
        if _LONG_INT.match(text):  # more than 18 digits: the float it stands for
            return float(text)
        if tag == "float" and _FLOAT.match(text):
            special = text.lstrip("+-").lower()
            if special in (".inf", ".nan"):
                return float(("-" if text.startswith("-") else "") + special[1:])
            return float(text)
    raise FreeswingError(
        f"{text if text is not None else 'a collection'!r} (line {node.start_mark.line + 1}) is "
        f"not a YAML 1.2 {'integer' if tag == 'int' else 'number'} for its !!{tag} tag"
    )


_Loader.add_constructor(_INT_TAG, _tagged_number)
_Loader.add_constructor(_FLOAT_TAG, _tagged_number)
_Loader.add_constructor(_TIMESTAMP_TAG, lambda loader, node: loader.construct_scalar(node))


def _tagged(loader, suffix, node):
    if not isinstance(node, yaml.MappingNode):
        raise FreeswingError(f"the tag !{suffix} (line {node.start_mark.line + 1}) needs a mapping")
    value = loader.construct_mapping(node, deep=True)
    value["_tag"] = f"!{suffix}"
    return value


_Loader.add_multi_constructor("!", _tagged)


def _first_line(error) -> str:
    text = str(error).strip()
    return text.splitlines()[0] if text else type(error).__name__


def _check_nodes(root) -> None:
    """Refuses a key given twice (naming both lines) and more than MAX_VALUES values."""
    stack, count = [(root, "")], 0
    while stack:
        node, key = stack.pop()
        count += 1
        if count > MAX_VALUES:
            raise FreeswingError(
                f"the scenario holds more than {MAX_VALUES:,} values; a scenario needs far fewer"
            )
        if isinstance(node, yaml.SequenceNode):
            stack.extend((child, f"{key}[{i}]") for i, child in enumerate(node.value))
        elif isinstance(node, yaml.MappingNode):
            lines = {}
            for name_node, child in node.value:
                name = str(name_node.value)
                child_key = f"{key}.{name}" if key else name
                line = name_node.start_mark.line + 1
                if name == "_tag":  # the parsed form of a tag, never a key of a file
                    raise FreeswingError(
                        f"{child_key} (line {line}) is not a field; a kind is given by its tag, "
                        "as in path: !CirclePath {radius: 0.5}"
                    )
                if name in lines:
                    raise FreeswingError(
                        f"{child_key} is given twice (lines {lines[name]} and {line})"
                    )
                lines[name] = line
                stack.append((child, child_key))


def _check_length(text: str) -> None:
    """Refuses a document of more than MAX_VALUES values by its first MAX_VALUES + 1 events.

    Composing a document builds all of it (8 s for a million numbers); its
    events come one at a time, so the count stops as soon as it is too many.
    """
    count = 0
    for event in yaml.parse(text, Loader=_Loader):
        if isinstance(event, yaml.NodeEvent):
            count += 1
            if count > MAX_VALUES:
                raise FreeswingError(
                    f"the scenario holds more than {MAX_VALUES:,} values; a scenario needs "
                    "far fewer"
                )


def parse_yaml(text: str):
    """The plain data of a YAML document (tags as "_tag"), checked by ``_check_nodes``."""
    loader = _Loader(text)
    try:
        _check_length(text)
        root = loader.get_single_node()
        if root is None:
            return None
        _check_nodes(root)
        return loader.construct_document(root)
    except yaml.YAMLError as error:
        raise FreeswingError(f"the scenario is not valid YAML: {_first_line(error)}") from None
    finally:
        loader.dispose()


def _type_name(schema) -> str:
    names = {float: "a number", int: "a whole number", str: "a string", bool: "true or false"}
    if schema in names:
        return names[schema]
    origin = typing.get_origin(schema)
    if origin is list:
        return f"a list of {_type_name(typing.get_args(schema)[0]).removeprefix('a ')}s"
    if origin is dict:
        key_type, value_type = typing.get_args(schema) or (str, typing.Any)
        if value_type is typing.Any:
            return "a mapping"
        return (
            f"a mapping of {_type_name(key_type).removeprefix('a ')}s to "
            f"{_type_name(value_type).removeprefix('a ')}s"
        )
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_type_name(a) for a in typing.get_args(schema) if a is not type(None))
    return f"a {schema.__name__} mapping"


def _number(value, key: str) -> float:
    """A number field's value: a YAML number (1e5 is one: YAML 1.2), never text ('0.5')."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        return float(value)
    if isinstance(value, str):
        raise FreeswingError(f"{key} must be a number, got {value!r} (text)")
    raise FreeswingError(f"{key} must be a number, got {value!r}")


def _field_default(schema, name: str):
    """The default value of dataclass ``schema``'s field ``name`` (None without one)."""
    for f in dataclasses.fields(schema):
        if f.name == name:
            if f.default_factory is not dataclasses.MISSING:
                return f.default_factory()
            return None if f.default is dataclasses.MISSING else f.default
    return None


def _build(value, schema, key: str, default=None):
    """``value`` (plain data) as ``schema``, every dataclass made by its constructor.

    ``default`` is the enclosing field's default: a mapping of the same dataclass
    takes the fields it leaves out from it (a scenario's ``controller:`` section
    from ``scenario_controller()``), else from the class."""
    origin = typing.get_origin(schema)
    if origin in (typing.Union, types.UnionType):
        options = [a for a in typing.get_args(schema) if a is not type(None)]
        if value is None:
            if len(options) < len(typing.get_args(schema)):
                return None
            raise FreeswingError(f"{key} must be {_type_name(schema)}, got nothing")
        chosen = options[0]
        if isinstance(value, dict) and "_tag" in value:
            names = {a.__name__: a for a in options}
            name = value["_tag"].lstrip("!")
            if name not in names:
                valid = ", ".join(f"!{n}" for n in names)
                raise FreeswingError(f"{key} has the tag !{name}; use one of {valid}")
            chosen = names[name]
        return _build(value, chosen, key, default)
    if dataclasses.is_dataclass(schema):
        if isinstance(value, str) and hasattr(schema, "from_text"):  # hold: rest
            return schema.from_text(value)
        if not isinstance(value, dict):
            raise FreeswingError(f"{key or 'the scenario'} must be {_type_name(schema)}")
        tag = value.get("_tag")
        if tag is not None and tag.lstrip("!") != schema.__name__:
            raise FreeswingError(
                f"{key or 'the scenario'} has the tag {tag}; it is a {schema.__name__} "
                f"(!{schema.__name__}, or no tag)"
            )
        hints = typing.get_type_hints(schema)
        fields = {}
        for name, child in value.items():
            if name == "_tag":
                continue
            child_key = f"{key}.{name}" if key else str(name)
            if name not in hints:
                raise FreeswingError(
                    f"{child_key} is not a field of {schema.__name__}; its fields are "
                    + ", ".join(hints)
                )
            fields[name] = _build(child, hints[name], child_key, _field_default(schema, name))
        if type(default) is schema:
            inherited = {f.name: getattr(default, f.name) for f in dataclasses.fields(schema)}
            fields = {**inherited, **fields}
        try:
            return schema(**fields)
        except FreeswingError as error:
            if key != "controller_model":
                raise
            # A model's checks name its fields "model.x" (or none): here it is the other one.
            text = str(error)
            text = "controller_" + text if text.startswith("model.") else f"{key}: {text}"
            raise FreeswingError(text) from None
    if origin is list:
        number = isinstance(value, int | float) and not isinstance(value, bool)
        if number and typing.get_args(schema)[0] is float:
            value = [value]  # kp: 1e4, one value for a list of numbers (as --set takes it)
        if not isinstance(value, list):
            raise FreeswingError(f"{key} must be {_type_name(schema)}, got {value!r}")
        if len(value) > MAX_LIST_ITEMS:
            raise FreeswingError(
                f"{key} holds {len(value):,} items, more than a list's {MAX_LIST_ITEMS:,}"
            )
        (item,) = typing.get_args(schema)
        return [_build(child, item, f"{key}[{i}]") for i, child in enumerate(value)]
    if origin is dict:
        if not isinstance(value, dict):
            raise FreeswingError(f"{key} must be {_type_name(schema)}, got {value!r}")
        _, item = typing.get_args(schema)
        return {str(name): _build(child, item, f"{key}.{name}") for name, child in value.items()}
    if schema is float:
        return _number(value, key)
    good = {
        int: lambda v: isinstance(v, int) and not isinstance(v, bool),
        str: lambda v: isinstance(v, str),
        bool: lambda v: isinstance(v, bool),
    }[schema]
    if not good(value):
        raise FreeswingError(f"{key} must be {_type_name(schema)}, got {value!r}")
    return value


def load_typed(schema: type, text: str):
    """Any of the scenario's dataclasses (``schema``) from YAML text, every value checked."""
    if not dataclasses.is_dataclass(schema):
        raise FreeswingError(
            f"load_typed(): schema must be one of the scenario's dataclasses (Scenario, "
            f"LinePath, ...), got {schema!r}"
        )
    data = parse_yaml(text)
    return _build({} if data is None else data, schema, "")


def scenario_from_yaml(text: str, *, base_dir: str | os.PathLike | None = None) -> Scenario:
    """Parses and checks a scenario from YAML text.

    Relative model file names are resolved against ``base_dir``.
    """
    if not isinstance(text, str):
        raise FreeswingError(f"scenario_from_yaml needs YAML text, got {type(text).__name__}")
    if parse_yaml(text) is None:
        raise FreeswingError(
            "the scenario is empty; give its fields (path:, model:, ...), or run a shipped "
            "scenario by its name"
        )
    scenario = load_typed(Scenario, text)
    if base_dir is not None:
        if not isinstance(base_dir, str | Path):
            raise FreeswingError(f"base_dir must be a folder's path, got {base_dir!r}")
        scenario = _resolve_model_files(scenario, Path(base_dir))
    return scenario


def shipped_scenario_names() -> list[str]:
    """The scenario files shipped with freeswing (figure7 ... figure10, acrobot, ur5_...)."""
    from importlib import resources

    folder = resources.files("freeswing") / "data"
    return sorted(p.name[: -len(".yaml")] for p in folder.iterdir() if p.name.endswith(".yaml"))


def shipped_scenario(name: str) -> Scenario:
    """A scenario file shipped with freeswing, by name (``"figure9"``)."""
    from importlib import resources

    names = shipped_scenario_names()
    if name not in names:
        raise FreeswingError(f"no shipped scenario {name!r}; there are {', '.join(names)}")
    text = (resources.files("freeswing") / "data" / f"{name}.yaml").read_text()
    return scenario_from_yaml(text)


def load_scenario(filename: str | os.PathLike) -> Scenario:
    """Reads and checks a scenario file (YAML)."""
    if not isinstance(filename, str | Path):
        raise FreeswingError(f"a scenario file is a path, got {filename!r}")
    path = Path(filename)
    if "\0" in str(path):
        raise FreeswingError(f"the scenario file name {str(path)!r} holds a NUL character")
    try:
        if path.exists() and not path.is_file():  # a folder, a FIFO, /dev/zero
            raise FreeswingError(f"the scenario file {str(path)!r} is not a regular file")
        if path.exists() and path.stat().st_size > MAX_SCENARIO_BYTES:
            raise FreeswingError(
                f"the scenario file {str(path)!r} holds {path.stat().st_size:,} bytes, more "
                f"than a scenario's {MAX_SCENARIO_BYTES:,}"
            )
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise FreeswingError(
            f"cannot read the scenario file {str(path)!r}: {error.strerror}"
        ) from None
    except UnicodeDecodeError as error:
        raise FreeswingError(
            f"the scenario file {str(path)!r} is not UTF-8 text (byte {error.start})"
        ) from None
    if not text.strip():
        raise FreeswingError(f"the scenario file {str(path)!r} is empty")
    return scenario_from_yaml(text, base_dir=path.resolve().parent)


def read_scenario(name: str | os.PathLike) -> Scenario:
    """A scenario file, or (when no such file exists) a shipped scenario of that name."""
    if isinstance(name, str) and not name.strip():
        raise FreeswingError(f"the scenario must name a file or a shipped scenario, got {name!r}")
    if (
        isinstance(name, str)
        and "\0" not in name
        and not Path(name).exists()
        and (name in shipped_scenario_names())
    ):
        return shipped_scenario(name)
    return load_scenario(name)


def check_scenario_argument(scenario, what: str) -> Scenario:
    """``scenario`` when it is a Scenario, else one sentence saying what ``what`` needs."""
    if not isinstance(scenario, Scenario):
        raise FreeswingError(f"{what} needs a Scenario, got {type(scenario).__name__}")
    return scenario


def dump_scenario(scenario: Scenario) -> str:
    """The scenario as YAML text; ``scenario_from_yaml`` reads it back equal."""
    return _quoted_for_yaml_12(yaml_dump_typed(check_scenario_argument(scenario, "dump_scenario")))


def _quoted_for_yaml_12(text: str) -> str:
    """``text`` with its text values quoted where YAML 1.2 would read a number or a
    boolean: pydrake's dumper quotes by YAML 1.1's rules, which leave a name such as
    ``1e3`` or ``0o10`` plain (text in 1.1, a number in 1.2). Unchanged when none is
    (its task keys are the hashes of this text)."""
    events = list(yaml.parse(text, Loader=_BASE_LOADER))
    changed = False
    for i, event in enumerate(events):
        if not (isinstance(event, yaml.ScalarEvent) and not event.style and event.tag is None):
            continue
        as_text = yaml.SafeLoader.resolve(
            yaml.SafeLoader, yaml.ScalarNode, event.value, (True, False)
        )
        if (
            as_text == "tag:yaml.org,2002:str"
            and _Loader.resolve(_Loader, yaml.ScalarNode, event.value, (True, False))
            != "tag:yaml.org,2002:str"
        ):
            events[i] = yaml.ScalarEvent(event.anchor, None, (False, True), event.value, style="'")
            changed = True
    return yaml.emit(events) if changed else text


def _resolve_model_files(scenario: Scenario, base_dir: Path) -> Scenario:
    def absolute(name: str) -> str:
        path = Path(name)
        if path.is_absolute() or name.startswith("~"):
            return name
        try:
            return str((base_dir / path).resolve())
        except (OSError, RuntimeError):  # a symbolic-link loop: the model's loader says so
            return os.path.abspath(base_dir / path)

    def resolve(model):
        if not isinstance(model, ModelFile):
            return model
        # The model file and the package_map's folders, as the file names them: against
        # the scenario file's folder, not the working directory.
        folders = {
            name: folder if folder.startswith("pip:") else absolute(folder)
            for name, folder in model.package_map.items()
        }
        file = model.file if "://" in model.file else absolute(model.file)
        if file == model.file and folders == model.package_map:
            return model
        return dataclasses.replace(model, file=file, package_map=folders)

    return dataclasses.replace(
        scenario,
        model=resolve(scenario.model),
        controller_model=(
            None if scenario.controller_model is None else resolve(scenario.controller_model)
        ),
    )


# ---------------------------------------------------------------------------
# Overrides: KEY=VALUE, KEY a dotted path with [i] for list items.
# ---------------------------------------------------------------------------

_KEY_PART = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")


def parse_key(key: str) -> list:
    """ "initial.q0[2]" -> ["initial", "q0", 2]."""
    parts = []
    for piece in key.split("."):
        match = _KEY_PART.match(piece)
        if not match:
            raise FreeswingError(f"{key!r} is not a scenario key (like path.radius or q0[2])")
        parts.append(match.group(1))
        parts.extend(int(i) for i in re.findall(r"\[(\d+)\]", match.group(2)))
    return parts


def scenario_fields(scenario: Scenario) -> list[str]:
    """The dotted keys of every leaf field of the scenario, as YAML prints them."""
    check_scenario_argument(scenario, "scenario_fields")
    keys = []

    def walk(value, prefix):
        if dataclasses.is_dataclass(value):
            for f in dataclasses.fields(value):
                walk(getattr(value, f.name), f"{prefix}.{f.name}" if prefix else f.name)
        elif isinstance(value, list) and value and not isinstance(value[0], list):
            keys.append(prefix)
            keys.extend(f"{prefix}[{i}]" for i in range(len(value)))
        elif isinstance(value, list):
            keys.append(prefix)
            for i, item in enumerate(value):
                walk(item, f"{prefix}[{i}]")
        else:
            keys.append(prefix)

    walk(scenario, "")
    return keys


def with_value(scenario: Scenario, key: str, value) -> Scenario:
    """A copy of ``scenario`` with the field at ``key`` set to ``value``.

    ``value`` is a Python value or a YAML string (``"0.5"``, ``"[1, 2]"``,
    ``"!CirclePath {radius: 1}"``). The result is checked like a loaded
    scenario.
    """
    return with_values(scenario, [(key, value)])


def with_values(scenario: Scenario, items) -> Scenario:
    """``with_value`` for several (key, value) pairs at once, checked once at the end.

    So that fields that must agree (link lengths and masses) can change together.
    """
    data = _plain_value(check_scenario_argument(scenario, "with_values"))  # numpy's too
    if isinstance(items, str | bytes) or not hasattr(items, "__iter__"):
        raise FreeswingError(f"with_values needs (key, value) pairs, got {items!r}")
    for item in items:
        if isinstance(item, str | bytes) or not hasattr(item, "__len__") or len(item) != 2:
            raise FreeswingError(f"with_values needs (key, value) pairs, got {item!r}")
        key, value = item
        if not isinstance(key, str):
            raise FreeswingError(f"a scenario key is text (path.radius), got {key!r}")
        parts = parse_key(key)
        value = _plain_value(value)
        if isinstance(value, str):
            try:
                parsed = parse_yaml(f"value: {value}")
            except FreeswingError as error:
                raise FreeswingError(
                    f"the value of {key} is not YAML: {str(error).split(': ', 1)[-1]}"
                ) from None
            if list(parsed) != ["value"]:  # "1\nname: x": a second key is not a value
                raise FreeswingError(f"the value of {key} must be one YAML value, got {value!r}")
            value = parsed["value"]
        elif isinstance(value, int) and not isinstance(value, bool) and abs(value) > 2**1023:
            value = math.inf if value > 0 else -math.inf  # 10**400: past every float
        node = parent = data
        for part in parts:
            parent, node = node, _child(node, part, key, scenario)
        number = isinstance(value, int | float) and not isinstance(value, bool)
        if number and isinstance(node, list) and all(not isinstance(x, list) for x in node):
            value = [value]  # controller.kp=500: one value for a list of numbers
        parent[parts[-1]] = value
    return _build(data, Scenario, "")


def _plain_value(value):
    """A value ``with_values`` sets as the YAML walk's plain data: a numpy number as a
    Python one, a numpy array as (nested) lists, a scenario section (a ``CirclePath``,
    a ``ControllerConfig``) as its tagged mapping, inside lists and mappings too."""
    import numpy as np

    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return _plain_value(_to_plain(value))
    if isinstance(value, list | tuple):
        return [_plain_value(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain_value(v) for k, v in value.items()}
    return value


def _child(node, part, key, scenario):
    if isinstance(part, int):
        if not isinstance(node, list):
            what = "a section" if isinstance(node, dict) else f"{shown(node)}, not a list"
            raise FreeswingError(f"{key}: index [{part}] needs a list, and the field is {what}")
        if not 0 <= part < len(node):
            raise FreeswingError(
                f"{key}: index [{part}] is out of range (the list holds {len(node)})"
            )
        return node[part]
    if not isinstance(node, dict) or part not in node or part == "_tag":
        valid = ", ".join(scenario_fields(scenario))
        raise FreeswingError(f"{key} is not a field of the scenario; valid keys: {valid}")
    return node[part]


def _to_plain(value):
    """A scenario as plain data; each dataclass mapping has its "_tag" ("!Name")."""
    if dataclasses.is_dataclass(value):
        out = {f.name: _to_plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
        out["_tag"] = f"!{type(value).__name__}"
        return out
    if isinstance(value, list):
        return [_to_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _to_plain(v) for k, v in value.items()}
    return value


check_arguments(globals(), records_name_fields=True)
