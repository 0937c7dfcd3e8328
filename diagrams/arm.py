"""The n-link planar arm of uniform thin rods, with free-swinging passive joints.

Link i is a uniform thin rod of length L_i and mass m_i (I_i = m_i L_i^2 / 12
about its centre, L_ci = L_i / 2, paper Section 5). Joints are revolute about
the world z axis and numbered from 1 at the base, as in the paper. A joint is
passive when it has no actuator. The arm moves in the world x-y plane; in the
horizontal plane gravity is along -z (so G(q) = 0), in the vertical plane
along -y.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Annotated

import numpy as np
from numpy.typing import ArrayLike
from pydrake.geometry import Box, Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import FixedOffsetFrame, RevoluteJoint, SpatialInertia

from freeswing.systems.arguments import Building, NonNegative, Range, check_arguments, shown
from freeswing.systems.dynamics import (
    EndEffector,
    FreeswingError,
    check_number,
    is_number,
    number_array,
)

GRAVITY = 9.81
PLANES = ("horizontal", "vertical")

# The paper's Tables II and III, and our reconstruction of its empty Table I
# (the README's "paper's choices", item 1): (lengths in m, masses in kg).
TABLES: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {
    "I": ((1.0, 1.0, 1.0), (1.0, 1.0, 1.0)),
    "II": ((1.5, 1.0, 0.5), (3.0, 2.0, 1.0)),
    "III": ((0.5, 1.5, 1.0), (1.0, 3.0, 2.0)),
}

# The paper's cases (Section 5.1): which joint is passive.
CASES = {1: 3, 2: 2, 3: 1}

ACTIVE_LINK_RGBA = (0.16, 0.45, 0.78, 1.0)
PASSIVE_LINK_RGBA = (0.95, 0.50, 0.10, 1.0)
ACTIVE_JOINT_RGBA = (0.15, 0.15, 0.20, 1.0)
PASSIVE_JOINT_RGBA = (0.85, 0.10, 0.15, 1.0)
LINK_WIDTH = 0.05


def joint_name(number: Annotated[int, Range(1, MAX_LINKS)]) -> str:
    """The name of joint ``number`` (1-based, from the base)."""
    if number < 1:
        raise FreeswingError(f"joints are numbered from 1 (the base), got {number!r}")
    return f"joint{number}"


def _parse_passive(passive, n: int) -> tuple[int, ...]:
    if isinstance(passive, int | np.integer | str) and not isinstance(passive, bool):
        passive = (passive,)
    elif isinstance(passive, np.ndarray) and passive.ndim == 1:
        passive = passive.tolist()
    if not isinstance(passive, list | tuple):
        raise FreeswingError(
            f"passive must be joint numbers or names (joint1..joint{n}), got {shown(passive)}"
        )
    numbers = []
    for item in passive:
        named = isinstance(item, str) and item.startswith("joint")
        text = item[len("joint") :] if named else item
        number = None
        if named and text.isascii() and text.isdigit():  # "joint3"; "3" is text, not 3
            number = int(text)
        elif isinstance(text, int | np.integer) and not isinstance(text, bool):
            number = int(text)  # not a bool (True is no joint) nor a float (2.7 is none either)
        if number is None or not 1 <= number <= n:
            raise FreeswingError(
                f"unknown passive joint {item!r}: this arm has joints 1..{n} "
                f"(names joint1..joint{n})"
            )
        numbers.append(number)
    if len(set(numbers)) != len(numbers):
        raise FreeswingError(f"passive joints are listed twice: {list(passive)!r}")
    return tuple(sorted(numbers))


# Physically meaningful link values: outside these the dynamics under- or
# overflow in double precision (a mass of 1e-300 kg makes det(D D^T) NaN).
LINK_RANGES = {"length": (1e-4, 1e4), "mass": (1e-6, 1e6)}
# The most configurations one call's kinematics evaluates (of the plant: one evaluation
# each, about 10 us; 10 s).
MAX_CONFIGURATIONS = 1_000_000
# The largest joint damping (N m s / rad) and gravity (m/s^2, a thousand g) an arm takes.
MAX_DAMPING = 1e6
MAX_GRAVITY = 1e4
# The most links the planar preset builds: a run of 300 links spends minutes in
# inverse kinematics and the summary before its first step.
MAX_LINKS = 100


def _positive_tuple(name: str, values, unit: str) -> tuple[float, ...]:
    """Link values (``name`` is singular: "length", "mass"), each in LINK_RANGES."""
    items = values.tolist() if isinstance(values, np.ndarray) else values
    if not isinstance(items, list | tuple):
        raise FreeswingError(f"{name}s must be a list of numbers in {unit}, got {values!r}")
    if not all(is_number(x) for x in items):
        raise FreeswingError(f"{name}s must be numbers in {unit}, got {values!r}")
    out = tuple(float(x) for x in items)
    if not out:
        raise FreeswingError(f"the arm needs at least one link {name}")
    if len(out) > MAX_LINKS:
        raise FreeswingError(
            f"the planar arm has at most {MAX_LINKS} links, got {len(out)} {name}s; "
            "a longer chain is a model file (model: !ModelFile)"
        )
    for i, x in enumerate(out, start=1):
        if not np.isfinite(x) or x <= 0.0:
            raise FreeswingError(f"{name} of link {i} must be positive, got {x:g} {unit}")
        lo, hi = LINK_RANGES[name]
        if not lo <= x <= hi:
            raise FreeswingError(
                f"{name} of link {i} must lie within {lo:g}..{hi:g} {unit}, got {x:g} {unit}"
            )
    return out


@dataclass(frozen=True)
class ArmParameters:
    """Everything that defines a planar thin-rod arm.

    Attributes:
        lengths: link lengths L_i (m), base first.
        masses: link masses m_i (kg).
        passive: passive joints, 1-based numbers or names ("joint3").
        plane: "horizontal" (G = 0) or "vertical" (gravity along -y).
        damping: viscous joint damping (N m s / rad), a scalar or one per
            joint; the paper has none.
        gravity: magnitude of gravity (m/s^2).
    """

    lengths: tuple[float, ...]
    masses: tuple[float, ...]
    passive: tuple[int, ...] = (3,)
    plane: str = "horizontal"
    damping: tuple[float, ...] | float = 0.0
    gravity: float = GRAVITY

    def __post_init__(self):
        lengths = _positive_tuple("length", self.lengths, "m")
        masses = _positive_tuple("mass", self.masses, "kg")
        if len(masses) != len(lengths):
            raise FreeswingError(f"got {len(lengths)} link lengths but {len(masses)} masses")
        if not isinstance(self.plane, str) or self.plane not in PLANES:
            raise FreeswingError(f"unknown plane {self.plane!r}: use 'horizontal' or 'vertical'")
        per_joint = isinstance(self.damping, list | tuple | np.ndarray)
        for d in np.ravel(self.damping).tolist() if per_joint else [self.damping]:
            check_number("joint damping", d, nonnegative=True)
        if per_joint and (np.ndim(self.damping) != 1 or len(self.damping) != len(lengths)):
            raise FreeswingError(
                f"joint damping must be one number or {len(lengths)} (one per joint), got "
                f"{shown(self.damping)}"
            )
        damping = np.broadcast_to(np.asarray(self.damping, dtype=float), len(lengths))
        if np.any(damping > MAX_DAMPING):
            raise FreeswingError(
                f"joint damping must lie within 0..{MAX_DAMPING:g} N m s/rad, got "
                f"{shown(self.damping)}"
            )
        gravity = check_number("gravity", self.gravity, nonnegative=True)
        if gravity > MAX_GRAVITY:
            raise FreeswingError(
                f"gravity must lie within 0..{MAX_GRAVITY:g} m/s^2, got {self.gravity!r}"
            )
        object.__setattr__(self, "lengths", lengths)
        object.__setattr__(self, "masses", masses)
        object.__setattr__(self, "passive", _parse_passive(self.passive, len(lengths)))
        object.__setattr__(self, "damping", tuple(float(d) for d in damping))
        object.__setattr__(self, "gravity", gravity)

    @property
    def n(self) -> int:
        return len(self.lengths)

    @property
    def active(self) -> tuple[int, ...]:
        """Active joints, 1-based."""
        return tuple(i for i in range(1, self.n + 1) if i not in self.passive)

    @property
    def gravity_vector(self) -> np.ndarray:
        if self.plane == "vertical":
            return np.array([0.0, -self.gravity, 0.0])
        return np.array([0.0, 0.0, -self.gravity])


def preset(
    table: str = "I",
    passive: int | str | Sequence = 3,
    plane: str = "horizontal",
    *,
    lengths: Sequence[float] | None = None,
    masses: Sequence[float] | None = None,
    damping: NonNegative = 0.0,
) -> ArmParameters:
    """The paper's arm from a table name, with optional overrides."""
    key = str(table).upper()
    if key not in TABLES:
        raise FreeswingError(f"unknown table {table!r}: use one of I, II, III")
    table_lengths, table_masses = TABLES[key]
    return ArmParameters(
        lengths=table_lengths if lengths is None else tuple(lengths),
        masses=table_masses if masses is None else tuple(masses),
        passive=passive,
        plane=plane,
        damping=damping,
    )


@dataclass(frozen=True)
class PlanarArm:
    """Handles to an arm added to a plant.

    Attributes:
        params: the parameters it was built from.
        model_instance: its model instance.
        bodies: link bodies, base first.
        joints: revolute joints, base first (joint i drives link i).
        end_effector: the tip of the last link, controlled in world x, y.
    """

    params: ArmParameters
    model_instance: object
    bodies: tuple
    joints: tuple
    end_effector: EndEffector = field(repr=False)


def add_planar_arm(
    plant: Annotated[MultibodyPlant, Building()], params: ArmParameters
) -> PlanarArm:
    """Adds the arm (bodies, joints, actuators on active joints, gravity) to a plant.

    The plant is not finalized here. Visual geometry (links as boxes, joints
    as spheres; the passive link and joint in colours of their own) is
    registered when the plant has a SceneGraph.
    """
    if plant.is_finalized():
        raise FreeswingError(
            f"add_planar_arm needs a MultibodyPlant that is not finalized yet, got {plant!r}"
        )
    if plant.HasModelInstanceNamed("freeswing_arm"):
        raise FreeswingError(
            "add_planar_arm: the plant holds a planar arm already (model instance "
            "'freeswing_arm'); add each arm to a plant of its own"
        )
    instance = plant.AddModelInstance("freeswing_arm")
    bodies, joints = [], []
    parent_frame = plant.world_frame()
    X_parent_joint = RigidTransform()
    visual = plant.geometry_source_is_registered()
    for i, (length, mass) in enumerate(zip(params.lengths, params.masses), start=1):
        body = plant.AddRigidBody(
            f"link{i}",
            instance,
            SpatialInertia.ThinRodWithMassAboutEnd(mass, length, [1.0, 0.0, 0.0]),
        )
        if i == 1:
            frame_on_parent = parent_frame
        else:
            frame_on_parent = plant.AddFrame(
                FixedOffsetFrame(f"link{i - 1}_tip", parent_frame, X_parent_joint)
            )
        joint = plant.AddJoint(
            RevoluteJoint(
                joint_name(i),
                frame_on_parent,
                body.body_frame(),
                [0.0, 0.0, 1.0],
                params.damping[i - 1],
            )
        )
        if i not in params.passive:
            plant.AddJointActuator(f"motor{i}", joint)
        if visual:
            _register_link_visuals(plant, body, length, passive=i in params.passive)
        bodies.append(body)
        joints.append(joint)
        parent_frame = body.body_frame()
        X_parent_joint = RigidTransform([length, 0.0, 0.0])
    plant.mutable_gravity_field().set_gravity_vector(params.gravity_vector)
    end_effector = EndEffector(
        frame=bodies[-1].body_frame(), p_FE=[params.lengths[-1], 0.0, 0.0], axes=(0, 1)
    )
    return PlanarArm(
        params=params,
        model_instance=instance,
        bodies=tuple(bodies),
        joints=tuple(joints),
        end_effector=end_effector,
    )


def _register_link_visuals(plant, body, length, passive: bool):
    link_rgba = PASSIVE_LINK_RGBA if passive else ACTIVE_LINK_RGBA
    joint_rgba = PASSIVE_JOINT_RGBA if passive else ACTIVE_JOINT_RGBA
    plant.RegisterVisualGeometry(
        body,
        RigidTransform([length / 2, 0.0, 0.0]),
        Box(length, LINK_WIDTH, LINK_WIDTH),
        f"{body.name()}_visual",
        np.array(link_rgba),
    )
    plant.RegisterVisualGeometry(
        body,
        RigidTransform(),
        Sphere(1.4 * LINK_WIDTH),
        f"{body.name()}_joint_visual",
        np.array(joint_rgba),
    )


def make_arm_plant(params: ArmParameters) -> tuple[MultibodyPlant, PlanarArm]:
    """A finalized, standalone continuous-time plant holding only the arm."""
    plant = MultibodyPlant(time_step=0.0)
    arm = add_planar_arm(plant, params)
    plant.Finalize()
    return plant, arm


# The largest |q| (rad or m) a start takes, and forward_kinematics: at 1e6 a double
# still resolves 1e-10; at 1e16 a joint cannot move by less than a whole radian.
MAX_ABS_POSITION = 1e6


def forward_kinematics(params: ArmParameters, q: ArrayLike) -> np.ndarray:
    """Joint positions and tip in the plane, shape (..., n + 1, 2), base first.

    Closed-form planar kinematics for drawing and for the initial
    configuration; the controller reads kinematics from the plant.
    """
    q = np.asarray(q, dtype=float)
    if not np.all(np.isfinite(q)) or np.abs(q).max(initial=0.0) > MAX_ABS_POSITION:
        raise FreeswingError(
            f"q must be finite joint angles within +-{MAX_ABS_POSITION:g} rad, got {q!r}"
        )
    if q.ndim == 0 or q.shape[-1] != params.n:
        raise FreeswingError(
            f"q must hold {params.n} joint angles (one per link) in its last axis, got shape "
            f"{q.shape}"
        )
    if q.size // params.n > MAX_CONFIGURATIONS:
        raise FreeswingError(
            f"q must be at most {MAX_CONFIGURATIONS:,} configurations, got {q.size // params.n:,}"
        )
    phi = np.cumsum(q, axis=-1)
    L = np.asarray(params.lengths)
    steps = L * np.stack([np.cos(phi), np.sin(phi)], axis=-1).swapaxes(-1, -2)
    points = np.cumsum(steps.swapaxes(-1, -2), axis=-2)
    zeros = np.zeros(points.shape[:-2] + (1, 2))
    return np.concatenate([zeros, points], axis=-2)


# The largest angle a field takes: 1,000 turns (beyond, an angle's sine and cosine
# have lost their precision, and no task turns that far).
MAX_ANGLE_DEG = 360_000.0
MAX_ANGLE_RAD = math.radians(MAX_ANGLE_DEG)


def hanging_configuration(
    params: ArmParameters,
    tip: ArrayLike,
    elbow_up: bool = True,
    passive_angle: Annotated[float, Range(-MAX_ANGLE_RAD, MAX_ANGLE_RAD)] = -np.pi / 2,
) -> np.ndarray:
    """The default initial configuration (the README's "paper's choices", item 4).

    The links driven by passive joints hang along gravity (world -y, the
    gravitational equilibrium of a passive last link), and the two remaining
    links close the chain to put the tip at ``tip``, elbow-up (relative
    angle between them > 0). The same configuration is used in both planes.
    ``passive_angle`` (rad, from world +x) points the passive links another
    way: -pi/2 hangs them, pi/2 holds them up.

    Raises FreeswingError when the tip cannot be reached this way, or when
    the arm does not leave exactly two links free (give q0 explicitly then).
    """
    given = tip
    try:
        tip = number_array(tip).reshape(-1)
    except (TypeError, ValueError):
        tip = np.full(1, np.nan)
    if tip.shape != (2,) or not np.all(np.isfinite(tip)):
        raise FreeswingError(f"the start point must be (x, y) in metres, got {given!r}")
    free = [i for i in range(params.n) if i + 1 not in params.passive]
    if len(free) != 2:
        raise FreeswingError(
            f"the hanging-passive-link rule needs exactly two active links, this arm "
            f"has {len(free)}; give the initial configuration q0 explicitly"
        )
    L = np.asarray(params.lengths)
    if not np.isfinite(passive_angle):
        raise FreeswingError(
            f"the passive links' angle must be a finite number (rad), got {passive_angle!r}"
        )
    down = float(passive_angle)
    pointing = np.array([np.cos(down), np.sin(down)])
    hanging = sum(L[i] * pointing for i in range(params.n) if i not in free)
    w = tip - hanging
    L1, L2 = L[free[0]], L[free[1]]
    r = float(np.hypot(*w))
    cos_delta = (r * r - L1**2 - L2**2) / (2 * L1 * L2)  # r * r: inf past 1e154, no error
    if not -1.0 - 1e-12 <= cos_delta <= 1.0 + 1e-12:
        pose = "hanging" if down == -np.pi / 2 else f"at {np.degrees(down):g} deg"
        raise FreeswingError(
            f"start point ({tip[0]:g}, {tip[1]:g}) m is out of reach with the passive "
            f"link {pose}: the active links reach {abs(L1 - L2):g}..{L1 + L2:g} m, and "
            f"the point less the hanging links is {r:g} m from the base"
        )
    delta = np.arccos(np.clip(cos_delta, -1.0, 1.0)) * (1.0 if elbow_up else -1.0)
    phi_first = np.arctan2(w[1], w[0]) - np.arctan2(L2 * np.sin(delta), L1 + L2 * np.cos(delta))
    phi = np.full(params.n, down)
    phi[free[0]] = phi_first
    phi[free[1]] = phi_first + delta
    q = np.diff(np.concatenate([[0.0], phi]))
    # Report angles in (-pi, pi].
    return np.arctan2(np.sin(q), np.cos(q))


check_arguments(globals())
