"""The paper's quantities (Shin & Lee, Section 2) computed from a MultibodyPlant.

This module is the one implementation of the paper's math. Everything that
needs the decoupling matrix D, the drift b or the singularity measure
det(D D^T) -- the controller, the singularity monitor, the singularity maps --
calls the functions here.

Notation (paper -> code):

- q = (q_a, q_p), generalized velocities v (for revolute joints v = qdot).
- M(q) mass matrix; F(q, v) = C(q, v) v + G(q), here generalized to every
  generalized force that is not actuation: Coriolis/centrifugal terms, gravity,
  joint damping and other force elements. Drake returns gravity as a force
  on the right-hand side (-G), so F = C v - tau_g - tau_elements.
- B: the plant's actuation matrix (nv x nu). A joint without an actuator is
  passive; its rows of B are zero. tau_a is ordered like the plant's
  ``actuation`` input port.
- F covers what the plant's force elements and joint damping apply; it does
  not see the plant's applied-force input ports or joint-limit penalty forces
  (a plant that uses those is not exactly linearized).
- J = [J_a J_p]: Jacobian of the task with respect to v: the controlled
  world coordinates of an end-effector point (the paper's task), followed
  for the ``pointing`` and ``pose`` kinds by orientation rows of the
  end-effector frame's angular velocity (``EndEffector``); Jdot v is the
  matching bias acceleration. The same D, b and measure serve every kind.
- M~_aa = M_aa - M_ap M_pp^-1 M_pa (eq. 8), J~_a = J_a - J_p M_pp^-1 M_pa
  (eq. 9), D = J M^-1 B = J~_a M~_aa^-1 (eq. 10),
  b = Jdot v - J M^-1 F (eq. 11).

The array functions (``decoupling_matrix``, ``singularity_measure``, ...)
accept stacks of matrices (leading batch dimensions), so the singularity maps
evaluate many configurations with the same code the controller runs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Annotated, NamedTuple

import numpy as np
from numpy.typing import ArrayLike
from pydrake.math import inv as drake_inverse
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, JacobianWrtVariable, Joint, MultibodyForces
from pydrake.systems.framework import Context

from freeswing.systems.arguments import (  # noqa: F401 - re-exported (imported from here)
    MAX_PERIOD_S,
    MIN_PERIOD_S,
    Array,
    FreeswingError,
    NonNegative,
    Of,
    Range,
    Vector,
    check_arguments,
    check_count,
    check_finalized,
    check_number,
    check_period,
    implementation,
    is_number,
    number_array,
    result_record,
    shown,
    unchecked,
)

# The largest offset (m) of a controlled point from its frame: an arm is metres.
MAX_POINT_OFFSET_M = 1e6
# The largest damping of the damped least-squares inverse: D's singular values are of the
# order of 1 (inverse kilograms and metres); past 1e100 its square leaves the floats.
MAX_DAMPING = 1e100

# The paper's default singularity criterion |det(D D^T)| <= eps (Section 5.1).
DEFAULT_SINGULARITY_THRESHOLD = 1e-7

_AXIS_NAMES = "xyz"


class DynamicSingularityError(RuntimeError):
    """The decoupling matrix D lost rank during a simulation (Assumption 2)."""

    def __init__(self, time: float, q: ArrayLike, measure: float, threshold: NonNegative):
        self.time = float(time)
        self.q = np.array(q, dtype=float)
        if self.q.ndim != 1:
            raise FreeswingError(
                f"DynamicSingularityError(): q must be one configuration (a flat list of "
                f"positions), got {shown(q)}"
            )
        self.measure = float(measure)
        self.threshold = float(threshold)
        q_text = ", ".join(f"{x:.4f}" for x in self.q)
        super().__init__(
            f"dynamic singularity at t = {self.time:.4f} s: det(D D^T) = "
            f"{self.measure:.3e} <= {self.threshold:.1e} at q = [{q_text}] rad"
        )


@dataclass(frozen=True)
class ActuationPartition:
    """Which generalized velocities are active (actuated) and which passive.

    Attributes:
        B: the actuation matrix, nv x nu (eq. 3): the plant's, with the
            columns of the actuators on joints treated as passive (a failed
            motor, see ``actuation_partition``) set to zero.
        active: indices into v of the actuated coordinates (rows of B that
            are not zero), in increasing order.
        passive: indices into v of the passive coordinates.
        live: indices into the actuation vector (columns of B) of the
            actuators that act; the others are dead and get zero torque.
    """

    B: np.ndarray
    active: np.ndarray
    passive: np.ndarray
    live: np.ndarray | None = None

    def __post_init__(self):
        B = self.B
        if not (
            isinstance(B, np.ndarray)
            and B.ndim == 2
            and B.dtype.kind == "f"
            and np.isfinite(B).all()
        ):
            raise FreeswingError(
                f"ActuationPartition(): B must be a 2-D float array (nv x nu), got {shown(B)}"
            )
        if self.live is None:
            object.__setattr__(self, "live", np.flatnonzero(np.any(B != 0.0, axis=0)))
        n, nu = B.shape
        for name, size in (("active", n), ("passive", n), ("live", nu)):
            index = getattr(self, name)
            if not (
                isinstance(index, np.ndarray)
                and index.ndim == 1
                and index.dtype.kind in "iu"
                and np.all((0 <= index) & (index < size))
            ):
                raise FreeswingError(
                    f"ActuationPartition(): {name} must be a 1-D integer array of indices "
                    f"below {size}, got {shown(index)}"
                )
        if sorted([*self.active.tolist(), *self.passive.tolist()]) != list(range(n)):
            raise FreeswingError(
                f"ActuationPartition(): active and passive must split the {n} velocities, got "
                f"{self.active.tolist()} and {self.passive.tolist()}"
            )
        actuated = np.flatnonzero(np.any(B != 0.0, axis=1)).tolist()
        if sorted(self.active.tolist()) != actuated:
            raise FreeswingError(
                f"ActuationPartition(): active must be the velocities B actuates, {actuated}, "
                f"got {self.active.tolist()}"
            )

    @property
    def r(self) -> int:
        """Number of live actuators (the paper's r)."""
        return int(self.live.size)

    @property
    def n(self) -> int:
        """Number of generalized velocities (the paper's n)."""
        return self.B.shape[0]

    @property
    def nu(self) -> int:
        """Number of actuators of the plant, dead ones included (size of its actuation)."""
        return self.B.shape[1]

    @cached_property
    def B_live(self) -> np.ndarray:
        """The columns of B of the live actuators, nv x r."""
        return np.ascontiguousarray(self.B[:, self.live])


def _resolve_joints(plant: MultibodyPlant, joints) -> list:
    """The plant's Joint objects named (or given) in ``joints``."""
    if isinstance(joints, str | Joint):
        joints = [joints]
    all_joints = [plant.get_joint(index) for index in plant.GetJointIndices()]
    names = [joint.name() for joint in all_joints]
    resolved = []
    given = [item.name() if isinstance(item, Joint) else item for item in joints]
    twice = sorted({name for name in given if given.count(name) > 1})
    if twice:
        raise FreeswingError(f"the joint {twice[0]!r} is named twice in {given!r}")
    for item in joints:
        if isinstance(item, Joint):
            if item.GetParentPlant() is not plant:
                raise FreeswingError(
                    f"joint {item.name()!r} belongs to another plant; this plant's joints are "
                    f"{', '.join(names)}"
                )
            resolved.append(item)
            continue
        matches = [joint for joint in all_joints if joint.name() == item]
        if not matches:
            raise FreeswingError(
                f"unknown joint {item!r}: this plant's joints are {', '.join(names)}"
            )
        if len(matches) > 1:
            raise FreeswingError(
                f"the joint name {item!r} is used in {len(matches)} model instances; "
                "pass the Joint object instead"
            )
        resolved.append(matches[0])
    return resolved


def actuation_partition(
    plant: MultibodyPlant, passive_joints: str | Joint | Sequence[str | Joint] | None = None
) -> ActuationPartition:
    """Reads the active/passive split from a finalized plant's actuators.

    Args:
        plant: a finalized MultibodyPlant.
        passive_joints: joints (names or Joint objects) to treat as passive
            even though the plant has actuators on them, e.g. a failed
            motor whose torque a fault system zeroes: their actuators' columns
            of B become zero (so D = J M^-1 B has zero columns there and r
            counts only the live actuators) and their velocities join
            ``passive``.
    """
    if not plant.is_finalized():
        raise FreeswingError(
            "the MultibodyPlant must be finalized (call plant.Finalize()) before "
            "the controller or the analysis can read its actuators"
        )
    B = np.array(plant.MakeActuationMatrix(), dtype=float)
    if passive_joints is not None:
        for joint in _resolve_joints(plant, passive_joints):
            if joint.num_velocities() == 0:
                raise FreeswingError(
                    f"joint {joint.name()!r} has no degrees of freedom to leave passive"
                )
            for index in plant.GetJointActuatorIndices():
                actuator = plant.get_joint_actuator(index)
                if actuator.joint().index() == joint.index():
                    start = actuator.input_start()
                    B[:, start : start + actuator.num_inputs()] = 0.0
    actuated = np.any(B != 0.0, axis=1)
    active = np.flatnonzero(actuated)
    passive = np.flatnonzero(~actuated)
    live = np.flatnonzero(np.any(B != 0.0, axis=0))
    if active.size != live.size:
        raise FreeswingError(
            "each actuator must drive its own generalized velocity; this plant has "
            f"{live.size} actuators on {active.size} coordinates"
        )
    return ActuationPartition(B=B, active=active, passive=passive, live=live)


TASK_KINDS = ("position", "pointing", "pose")

# Orientation rows each task kind adds to the position rows.
_ORIENTATION_ROWS = {"position": 0, "pointing": 2, "pose": 3}


def _axis_indices(axes) -> tuple[int, ...] | None:
    """``axes`` as world coordinate indices: integers 0-2 (not bools, not floats) or the
    letters of "xyz" ("xy"); None when they are neither."""
    if isinstance(axes, str):
        return tuple("xyz".index(c) for c in axes) if set(axes) <= set("xyz") else None
    try:
        items = tuple(axes)
    except TypeError:
        return None
    if not all(isinstance(a, int | np.integer) and not isinstance(a, bool) for a in items):
        return None
    return tuple(int(a) for a in items)


@dataclass(frozen=True)
class EndEffector:
    """The controlled point, which of its world coordinates are controlled, and the task kind.

    The task's rows are [position rows; orientation rows]:

    - ``position`` (the paper's task): the world coordinates ``axes`` of the
      point E; m = len(axes).
    - ``pose``: those, and the world angular velocity of F (3 rows, x y z);
      m = len(axes) + 3.
    - ``pointing``: those, and the 2 components of F's angular velocity, in
      F, orthogonal to ``tool_axis``: u_i^T R_WF^T w_WF, with u_1, u_2 the
      unit vectors of ``pointing_basis``; the spin about the tool axis is
      left free. m = len(axes) + 2.

    Attributes:
        frame: the frame F the point is fixed in.
        p_FE: position of the end-effector point E in F (3-vector).
        axes: indices (0 = x, 1 = y, 2 = z) of the world coordinates of E
            that are controlled (or their letters, "xy"); at least one for
            ``position``, possibly none for the orientation kinds.
        kind: one of ``TASK_KINDS``; "position" by default.
        tool_axis: the tool's axis in F (3-vector, normalized here) that a
            ``pointing`` task points; (0, 0, 1) by default.
    """

    frame: Frame
    p_FE: np.ndarray
    axes: tuple[int, ...] = (0, 1)
    kind: str = "position"
    tool_axis: np.ndarray = (0.0, 0.0, 1.0)

    def __post_init__(self):
        if not isinstance(self.frame, Frame):
            raise FreeswingError(
                f"the end effector's frame must be a pydrake Frame of the plant, got "
                f"{type(self.frame).__name__} {self.frame!r}"
            )
        try:
            p = number_array(self.p_FE).reshape(-1)
        except (TypeError, ValueError):
            p = np.full(1, np.nan)
        if p.shape != (3,) or not np.all(np.isfinite(p)) or np.abs(p).max() > MAX_POINT_OFFSET_M:
            raise FreeswingError(
                f"p_FE, the end-effector point, must be 3 finite numbers within "
                f"+-{MAX_POINT_OFFSET_M:g} m, got {self.p_FE!r}"
            )
        if not isinstance(self.kind, str) or self.kind not in TASK_KINDS:
            raise FreeswingError(
                f"unknown task kind {self.kind!r}: use one of {', '.join(TASK_KINDS)}"
            )
        axes = _axis_indices(self.axes)
        if (
            axes is None
            or (not axes and self.kind == "position")
            or len(set(axes)) != len(axes)
            or any(a not in (0, 1, 2) for a in axes)
        ):
            raise FreeswingError(
                "axes must be distinct world coordinates, 0 (x), 1 (y), 2 (z) or their letters, "
                f"got {self.axes!r}"
            )
        try:
            tool_axis = np.asarray(self.tool_axis, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            tool_axis = np.full(1, np.nan)
        length = float(np.linalg.norm(tool_axis)) if tool_axis.shape == (3,) else np.nan
        if not (np.isfinite(length) and length > 0.0):
            raise FreeswingError(
                f"tool_axis must be a nonzero vector of 3 finite numbers, got {self.tool_axis!r}"
            )
        object.__setattr__(self, "p_FE", p)
        object.__setattr__(self, "axes", axes)
        object.__setattr__(self, "tool_axis", tool_axis / length)

    @property
    def m(self) -> int:
        """Number of controlled coordinates (the paper's m): position and orientation rows."""
        return len(self.axes) + _ORIENTATION_ROWS[self.kind]

    @property
    def position_size(self) -> int:
        """Number of position rows, len(axes) (k)."""
        return len(self.axes)

    @property
    def orientation_size(self) -> int:
        """Number of orientation rows: 0 (position), 2 (pointing) or 3 (pose)."""
        return _ORIENTATION_ROWS[self.kind]

    @property
    def axis_names(self) -> str:
        """The controlled position axes as letters, e.g. "xy"."""
        return "".join(_AXIS_NAMES[a] for a in self.axes)

    @property
    def task_names(self) -> str:
        """The task's coordinates in words, e.g. "xy" or "xyz and the pointing of the tool axis"."""
        if self.kind == "position":
            return self.axis_names
        rows = "the pointing of the tool axis" if self.kind == "pointing" else "the orientation"
        return f"{self.axis_names} and {rows}" if self.axes else rows

    @property
    def desired_state_size(self) -> int:
        """Size of a controller's ``desired_state``: 2m, or 2k + 7 with an orientation."""
        k = len(self.axes)
        return 2 * k if self.kind == "position" else 2 * k + 7

    @property
    def desired_acceleration_size(self) -> int:
        """Size of a controller's ``desired_acceleration``: m, or k + 3 with an orientation."""
        k = len(self.axes)
        return k if self.kind == "position" else k + 3

    @cached_property
    def pointing_basis(self) -> np.ndarray:
        """U (2 x 3): unit rows u_1, u_2 in F, with (u_1, u_2, tool_axis) right-handed.

        u_1 is the unit vector orthogonal to the tool axis in the plane of
        the tool axis and the coordinate axis of F least aligned with it.
        """
        t = self.tool_axis
        e = np.zeros(3)
        e[int(np.argmin(np.abs(t)))] = 1.0
        u1 = e - (e @ t) * t
        u1 /= np.linalg.norm(u1)
        basis = np.array([u1, np.cross(t, u1)])
        basis.flags.writeable = False
        return basis


def check_assumption_1(partition: ActuationPartition, end_effector: EndEffector):
    """Raises FreeswingError unless r >= m (the paper's Assumption 1)."""
    if partition.r < end_effector.m:
        raise FreeswingError(
            f"the plant has r = {partition.r} actuated joint{'' if partition.r == 1 else 's'} "
            f"but {end_effector.m} controlled coordinate{'' if end_effector.m == 1 else 's'} "
            f"({end_effector.task_names}); Cartesian control "
            "needs r >= m (Assumption 1)"
        )


# ---------------------------------------------------------------------------
# Array math (batched over leading dimensions).
# ---------------------------------------------------------------------------


def check_mass_matrix(label: str, M: np.ndarray) -> None:
    """M (..., n, n) is a mass matrix: symmetric (to rounding) and positive definite.

    A mass matrix is the kinetic energy's Hessian; the paper's partition (eq. 8)
    and D = J M^-1 B assume it. An invertible matrix that is not one gives numbers
    of no arm, so it is refused by name rather than computed with."""
    scale = np.abs(M).max()
    asymmetry = np.abs(M - np.swapaxes(M, -1, -2)).max()
    definite = asymmetry <= 1e-9 * scale
    if definite:
        try:
            np.linalg.cholesky(M)
        except np.linalg.LinAlgError:
            definite = False
    if not definite:
        what = "is not symmetric" if asymmetry > 1e-9 * scale else "is not positive definite"
        raise FreeswingError(
            f"{label}(): M must be a mass matrix (symmetric positive definite); it {what}: "
            f"{shown(M)}"
        )


def _decoupling_matrix_and_drift(M, J, B, F=None, Jdot_v=None):
    if M.ndim == 2:
        if F is None:
            return (J @ _inverse(M)) @ B, None
        return _decoupling_one_state(M, J, B, F, Jdot_v)
    if F is None:
        return J @ np.linalg.solve(M, B), None
    B_stack = np.broadcast_to(B, M.shape[:-1] + B.shape[-1:])
    rhs = np.concatenate([B_stack, np.broadcast_to(F, M.shape[:-1])[..., None]], axis=-1)
    X = J @ np.linalg.solve(M, rhs)
    return X[..., :-1], Jdot_v - X[..., -1]


@implementation(_decoupling_matrix_and_drift)
def decoupling_matrix_and_drift(
    M: Array("...", "n", "n"),
    J: Array("...", "m", "n"),
    B: Array("n", "r"),
    F: Array("...", "n") | None = None,
    Jdot_v: Array("...", "m") | None = None,
):
    """D = J M^-1 B (eq. 10) and, given F and Jdot_v, b = Jdot v - J M^-1 F (eq. 11).

    Batched: M (..., n, n), J (..., m, n), B (n, r), F (..., n), Jdot_v (..., m).
    Returns (D, b), b None when F is not given. One factorization of M
    serves both. A single state (M of shape (n, n)) takes a path with few
    numpy calls: J M^-1 is formed once (Eigen's LU through pydrake) and
    multiplies B and F.
    """
    if (F is None) != (Jdot_v is None):
        raise FreeswingError(
            "decoupling_matrix_and_drift(): F and Jdot_v go together (b = Jdot v - J M^-1 F); "
            f"got F {'None' if F is None else 'given'} and Jdot_v "
            f"{'None' if Jdot_v is None else 'given'}"
        )
    check_mass_matrix("decoupling_matrix_and_drift", M)
    try:
        with np.errstate(all="ignore"):
            D, b = _decoupling_matrix_and_drift(M, J, B, F, Jdot_v)
    except np.linalg.LinAlgError:
        D = None
    if D is None or not np.isfinite(D).all() or (b is not None and not np.isfinite(b).all()):
        raise FreeswingError(
            "decoupling_matrix_and_drift(): M must be invertible (a mass matrix is positive "
            f"definite), got {shown(M)}"
        )
    return D, b


def _decoupling_one_state(M, J, B, F, Jdot_v):
    # ndarray.dot: half the call overhead of @ on arrays this small.
    J_Minv = J.dot(drake_inverse(M))
    return J_Minv.dot(B), Jdot_v - J_Minv.dot(F)


def decoupling_matrix(
    M: Array("...", "n", "n"), J: Array("...", "m", "n"), B: Array("n", "r")
) -> np.ndarray:
    """D = J M^-1 B (eq. 10); M (..., n, n), J (..., m, n), B (n, r)."""
    return decoupling_matrix_and_drift(M, J, B)[0]


def singularity_measure(D: Array("...", "m", "r")) -> np.ndarray:
    """det(D D^T), the paper's measure (Remark 2, Section 4); >= 0. A measure past the
    float range is refused, as ``determinant`` refuses one."""
    with np.errstate(all="ignore"):  # an overflow is refused below, in words
        if D.ndim == 2:
            measure = _determinant_of(D @ D.T)
            finite = math.isfinite(measure)
        else:
            measure = np.linalg.det(D @ np.swapaxes(D, -1, -2))
            finite = bool(np.isfinite(measure).all())
    if not finite:
        raise FreeswingError(
            f"singularity_measure(): det(D D^T) leaves the float range, got D = {shown(D)}"
        )
    return measure


def _determinant_of(A) -> float:
    size = A.shape[0]
    if size > 3:
        return float(np.linalg.det(A))
    a = A.tolist()
    if size == 1:
        return a[0][0]
    if size == 2:
        return a[0][0] * a[1][1] - a[0][1] * a[1][0]
    return (
        a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
        - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
        + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])
    )


@implementation(_determinant_of)
def determinant(A: Array("n", "n")) -> float:
    """det(A) of one square matrix; the expansion by minors up to 3 x 3.

    np.linalg.det costs several microseconds of call overhead on a tiny
    matrix, more than the arithmetic; the controller evaluates this at every
    step (its implementation). A determinant past the float range is refused.
    """
    with np.errstate(all="ignore"):
        det = _determinant_of(A)
    if not math.isfinite(det):
        raise FreeswingError(f"determinant(): det(A) leaves the float range, got {shown(A)}")
    return det


def signed_singularity_measure(D: Array("...", "m", "r")) -> np.ndarray:
    """A measure whose sign changes across the singular set where it can.

    With r = m, det(D D^T) = det(D)^2 touches zero without changing sign, so a
    sampled map cannot see it cross; det(D) does change sign across the
    (generic) singular set. With r > m rank loss is not a sign change; the
    measure det(D D^T) itself is returned.
    """
    if D.shape[-1] == D.shape[-2]:
        return np.linalg.det(D)
    return singularity_measure(D)


def effective_inertia(M: Array("...", "n", "n"), partition: ActuationPartition) -> np.ndarray:
    """M~_aa = M_aa - M_ap M_pp^-1 M_pa (eq. 8), in the active-coordinate order.

    The order is that of v (``partition.active``), while D's columns follow the
    actuation port: D = J~_a M~_aa^-1 B_a with B_a = B[active, :] (the paper
    numbers actuators like joints, so there B_a = I).
    """
    _check_partition_size("effective_inertia", M, partition)
    check_mass_matrix("effective_inertia", M)
    a, p = partition.active, partition.passive
    M_aa = M[..., a[:, None], a]
    if p.size == 0:
        return M_aa
    M_ap = M[..., a[:, None], p]
    M_pa = M[..., p[:, None], a]
    M_pp = M[..., p[:, None], p]
    return M_aa - M_ap @ np.linalg.solve(M_pp, M_pa)


def effective_jacobian(
    M: Array("...", "n", "n"), J: Array("...", "m", "n"), partition: ActuationPartition
) -> np.ndarray:
    """J~_a = J_a - J_p M_pp^-1 M_pa (eq. 9), in the active-coordinate order."""
    _check_partition_size("effective_jacobian", M, partition)
    check_mass_matrix("effective_jacobian", M)
    a, p = partition.active, partition.passive
    J_a = J[..., :, a]
    if p.size == 0:
        return J_a
    J_p = J[..., :, p]
    M_pa = M[..., p[:, None], a]
    M_pp = M[..., p[:, None], p]
    return J_a - J_p @ np.linalg.solve(M_pp, M_pa)


def pseudoinverse_factors(D: Array("m", "r")) -> tuple[float, np.ndarray | None]:
    """(det(D D^T), the inverse D# applies) for one D of full-rank rows.

    The inverse is D^-1 when D is square (r = m, Property 1 case 3: D# =
    D^-1, and det(D D^T) = det(D)^2), else (D D^T)^-1; None when the measure
    is exactly zero. ``pseudoinverse`` builds D# from it, so the controller
    factors once per state. A square D must not have zero columns (pass the
    live columns only).
    """
    if D.shape[0] == D.shape[1]:
        det, D_inverse = _determinant_and_inverse(D)
        return det * det, D_inverse
    gram = D.dot(D.T)
    measure, gram_inverse = _determinant_and_inverse(gram)
    return measure, gram_inverse


def determinant_and_inverse(A: Array("n", "n")) -> tuple[float, np.ndarray | None]:
    """(det(A), A^-1) of one square matrix; the inverse None when det(A) is exactly 0.

    Up to 2 x 2 both come from one list of A's entries (the inverse is the
    adjugate over the determinant), since numpy's and Eigen's per-call costs
    exceed the arithmetic there; larger matrices take ``determinant`` and
    Eigen's LU (``inverse``).
    """
    size = A.shape[0]
    if size > 2:
        det = _determinant(A)
        return det, (_inverse(A) if det != 0.0 else None)
    if size == 1:
        a = A.item(0)
        return a, (np.array([[1.0 / a]]) if a != 0.0 else None)
    (a, b), (c, d) = A.tolist()
    det = a * d - b * c
    if det == 0.0:
        return det, None
    return det, np.array([[d / det, -b / det], [-c / det, a / det]])


def pseudoinverse(
    D: Array("m", "r"), damping: Damping = 0.0, factor: Array("m", "m") | None = None
) -> np.ndarray:
    """D# = D^T (D D^T + damping^2 I)^-1 (r x m; Property 1, r >= m).

    With damping = 0 this is the paper's pseudoinverse (eq. 12), D^-1 when
    r = m; ``factor`` is the inverse from ``pseudoinverse_factors`` when the
    caller has it. A positive damping gives the damped least-squares
    inverse, which stays bounded at dynamic singularities at the price of
    exact decoupling. D must not have zero columns when it is square (pass
    the live columns only).
    """
    if damping == 0.0:
        if factor is None:
            _, factor = _pseudoinverse_factors(D)
            if factor is None:
                raise FreeswingError("D D^T is singular (det = 0): use a damping > 0")
        return factor if D.shape[0] == D.shape[1] else D.T.dot(factor)
    gram = D @ D.T
    gram.flat[:: gram.shape[0] + 1] += damping * damping
    return D.T @ _inverse(gram)


def pseudoinverse_solve(D: Array("m", "r"), rhs: Array("m"), damping: Damping = 0.0) -> np.ndarray:
    """D# rhs with D# = D^T (D D^T + damping^2 I)^-1; see ``pseudoinverse``."""
    return _pseudoinverse(D, damping) @ rhs


def damping_schedule(
    D: Array("m", "r"), damping: Damping, measure: NonNegative | None = None
) -> float:
    """The damping lambda of the damped least-squares inverse at D.

    Zero while the smallest singular value sigma of D is at least
    ``damping``, then rising continuously as sigma falls:
    lambda^2 = damping^2 (1 - (sigma / damping)^2) (Maciejewski and Klein's
    schedule, with the window equal to the largest damping). Continuous (and
    Lipschitz, though not smooth at sigma = damping) in the state, so an
    error-controlled integrator can cross the band where damping switches on;
    away from the singular set the paper's exact inverse is used.

    ``measure`` (det(D D^T), when the caller has it) lets the SVD be skipped
    where sigma >= damping is certain: the product of the m eigenvalues
    sigma_i^2 of D D^T is the measure and each is at most trace(D D^T), so
    sigma_min^2 >= measure / trace^(m - 1).
    """
    if damping <= 0.0:
        return 0.0
    if measure is not None and D.shape[0] > 0:
        trace = float(np.einsum("ij,ij->", D, D))
        if trace > 0.0 and measure >= damping * damping * trace ** (D.shape[0] - 1):
            return 0.0
    sigma = float(np.linalg.svd(D, compute_uv=False)[-1])
    if sigma >= damping:
        return 0.0
    return damping * float(np.sqrt(1.0 - (sigma / damping) ** 2))


@implementation(drake_inverse)
def inverse(A: Array("n", "n")) -> np.ndarray:
    """A^-1 of one square matrix, by Eigen's partial-pivoting LU (pydrake.math.inv).

    About 1 us against 4-5 us for np.linalg.inv or solve on a 3 x 3 matrix,
    whose call overhead exceeds the arithmetic. A singular A (its LU meets a zero
    pivot, the inverse not finite) is a FreeswingError; the per-step math takes Eigen's
    inverse itself.
    """
    A_inverse = drake_inverse(A)
    if not np.isfinite(A_inverse).all():
        raise FreeswingError(f"inverse(): A is singular, got {shown(A)}")
    return A_inverse


# ---------------------------------------------------------------------------
# Plant evaluation.
# ---------------------------------------------------------------------------


Damping = Annotated[float, Range(0.0, MAX_DAMPING)]


def _check_partition_size(label: str, M, partition) -> None:
    if M.shape[-1] != partition.n:
        raise FreeswingError(
            f"{label}(): M is {M.shape[-2]} x {M.shape[-1]} but the partition is of a plant "
            f"of {partition.n} velocities"
        )


def _axis_rows(end_effector: EndEffector):
    """An index for the controlled rows of a 3-row array: a slice when contiguous."""
    axes = end_effector.axes
    if not axes:
        return slice(0, 0)
    if list(axes) == list(range(axes[0], axes[0] + len(axes))):
        return slice(axes[0], axes[0] + len(axes))
    return np.array(axes)


def calc_task_jacobian(
    plant: MultibodyPlant,
    context: Annotated[Context, Of("plant")],
    end_effector: Annotated[EndEffector, Of("plant")],
):
    """J (m x nv) of the task rows (position rows, then orientation rows) with respect to v."""
    if end_effector.kind == "position":
        Jv = plant.CalcJacobianTranslationalVelocity(
            context,
            JacobianWrtVariable.kV,
            end_effector.frame,
            end_effector.p_FE,
            plant.world_frame(),
            plant.world_frame(),
        )
        return Jv[_axis_rows(end_effector), :]
    return _SpatialRows(plant, end_effector).evaluate(context, with_bias=False)[1]


def calc_task_position(
    plant: MultibodyPlant,
    context: Annotated[Context, Of("plant")],
    end_effector: Annotated[EndEffector, Of("plant")],
):
    """The controlled position coordinates p_e (k,) of the end-effector point in world."""
    p_WE = plant.CalcPointsPositions(
        context, end_effector.frame, end_effector.p_FE, plant.world_frame()
    )
    return p_WE[_axis_rows(end_effector), 0]


def calc_nonactuation_forces(
    plant: MultibodyPlant,
    context: Annotated[Context, Of("plant")],
    forces: Annotated[MultibodyForces, Of("plant")] | None = None,
) -> np.ndarray:
    """F = C(q, v) v + G(q) + (damping and other force elements), eq. (4).

    Computed as the inverse dynamics at zero acceleration with the plant's
    force elements (gravity, joint damping, ...) as the applied forces, so
    that M vdot + F = B u holds for the plant as Drake simulates it.
    ``forces`` is an optional MultibodyForces of the plant to work in
    (overwritten), so hot loops need not allocate one per call.
    """
    if forces is None:
        forces = MultibodyForces(plant)
    plant.CalcForceElementsContribution(context, forces)
    return plant.CalcInverseDynamics(context, np.zeros(plant.num_velocities()), forces)


class _SpatialRows:
    """The task rows of the orientation kinds from F's spatial velocity, constants precomputed.

    Drake's spatial Jacobian of the point E of F has rows [w_WF; v_WE]
    (angular, then translational, world components), and the bias spatial
    acceleration the same layout. A ``pose`` task takes the position rows
    3 + axes and the angular rows 0-2; a ``pointing`` task takes the position
    rows and S = U R_WF^T times the angular rows, U = ``pointing_basis``:
    since d/dt (R^T w) = R^T wdot (the term R^T (w x w) vanishes), those rows'
    acceleration is S (J_w vdot + bias_w) exactly.
    """

    def __init__(self, plant: MultibodyPlant, end_effector: EndEffector):
        self._arguments = (
            plant,
            end_effector.frame,
            end_effector.p_FE,
            plant.world_frame(),
            JacobianWrtVariable.kV,
        )
        self._pose = end_effector.kind == "pose"
        self._axes = list(end_effector.axes)
        self._position_rows = np.array([3 + a for a in end_effector.axes], dtype=int)
        self._pose_rows = np.concatenate([self._position_rows, [0, 1, 2]])
        self._basis = end_effector.pointing_basis

    def evaluate(self, context, with_bias: bool = True):
        """(p, J, Jdot_v, R_WF, J_w, S) at the state in ``context``; Jdot_v None without bias."""
        plant, frame, p_FE, world, kV = self._arguments
        X_WF = frame.CalcPoseInWorld(context)
        R = X_WF.rotation().matrix()
        # R p_FE + p_WF: RigidTransform.multiply's numbers without its Python shape wrapper.
        p = (R.dot(p_FE) + X_WF.translation())[self._axes]
        Js = plant.CalcJacobianSpatialVelocity(context, kV, frame, p_FE, world, world)
        J_w = Js[:3]
        A = (
            plant.CalcBiasSpatialAcceleration(context, kV, frame, p_FE, world, world).get_coeffs()
            if with_bias
            else None
        )
        if self._pose:
            rows = self._pose_rows
            return p, Js[rows], None if A is None else A[rows], R, J_w, None
        S = self._basis.dot(R.T)
        rows = self._position_rows
        J = np.concatenate((Js[rows], S.dot(J_w)))
        Jdot_v = None if A is None else np.concatenate((A[rows], S.dot(A[:3])))
        return p, J, Jdot_v, R, J_w, S


class TaskEvaluation(NamedTuple):
    """Eqs. (4)-(11) at one state, as ``DecouplingEvaluator.evaluate_task`` returns them.

    Attributes:
        p: the controlled position coordinates (k,).
        J: the task Jacobian (m x n), rows [position; orientation].
        M: mass matrix (n x n).
        F: non-actuation generalized forces (n,).
        Jdot_v: the task bias acceleration (m,).
        D_live: J M^-1 B_live (m x r).
        b: Jdot_v - J M^-1 F (m,).
        R_WF: the rotation of F in world (3 x 3); None for a position task.
        J_w: the Jacobian of F's world angular velocity (3 x n); None for a
            position task.
        S: for a pointing task the map U R_WF^T (2 x 3) from world angular
            quantities to its orientation rows; None otherwise (a pose task's
            map is the identity).
        M_inv: M^-1 (n x n), the one inverse D and b were formed with; None
            unless asked for.
    """

    p: Vector
    J: Array("m", "n")
    M: Array("n", "n")
    F: Array("n")
    Jdot_v: Array("m")
    D_live: Array("m", "r")
    b: Array("m")
    R_WF: Array(3, 3) | None = None
    J_w: Array(3, "n") | None = None
    S: Array(2, 3) | None = None
    M_inv: Array("n", "n") | None = None


class DecouplingEvaluator:
    """Evaluates eqs. (4)-(11) at plant states, all constant work done once.

    Holds only constants (the plant, the end-effector, the actuation
    partition and index arrays derived from them), so one evaluator serves
    any number of contexts; the mutable work space, a MultibodyForces, is
    passed in by the caller (``make_forces``), who keeps one per context.
    Every task kind (``EndEffector.kind``) goes through it; a position task
    takes the path of the fewest plant calls (translational Jacobian and
    bias of the point only).

    Args:
        plant: a finalized MultibodyPlant.
        end_effector: the controlled point, coordinates and task kind.
        partition: the actuation partition (``actuation_partition(plant)``
            when omitted).
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        end_effector: Annotated[EndEffector, Of("plant")],
        partition: Annotated[ActuationPartition, Of("plant")] | None = None,
    ):
        self.plant = plant
        self.end_effector = end_effector
        self.partition = actuation_partition(plant) if partition is None else partition
        self._call_arguments = (
            plant,
            _axis_rows(end_effector),
            end_effector.frame,
            end_effector.p_FE,
            plant.world_frame(),
            JacobianWrtVariable.kV,
        )
        self._position_task = end_effector.kind == "position"
        self._spatial = None if self._position_task else _SpatialRows(plant, end_effector)
        self._zero_vdot = np.zeros(plant.num_velocities())
        self._B_live = self.partition.B_live
        self._live = self.partition.live
        self._all_live = self.partition.r == self.partition.nu

    def make_forces(self) -> MultibodyForces:
        """A MultibodyForces work space for ``evaluate``."""
        return MultibodyForces(self.plant)

    def evaluate(
        self,
        context: Annotated[Context, Of("self.plant")],
        forces: Annotated[MultibodyForces, Of("self.plant")],
    ):
        """(p, J, M, F, Jdot_v, D_live, b) at the state in the plant ``context``.

        D_live = J M^-1 B_live holds the live actuators' columns of D only
        (all of D when no joint is treated as passive). p holds the position
        coordinates (k); for the orientation kinds ``evaluate_task`` also
        gives the frame's rotation.
        """
        if not self._position_task:
            return _evaluate_task(self, context, forces)[:7]
        plant, rows, frame, p_FE, world, kV = self._call_arguments
        M = plant.CalcMassMatrix(context)
        plant.CalcForceElementsContribution(context, forces)
        F = plant.CalcInverseDynamics(context, self._zero_vdot, forces)
        J = plant.CalcJacobianTranslationalVelocity(context, kV, frame, p_FE, world, world)[rows]
        Jdot_v = plant.CalcBiasTranslationalAcceleration(context, kV, frame, p_FE, world, world)[
            rows, 0
        ]
        p = plant.CalcPointsPositions(context, frame, p_FE, world)[rows, 0]
        D_live, b = _decoupling_one_state(M, J, self._B_live, F, Jdot_v)
        return p, J, M, F, Jdot_v, D_live, b

    def _position_terms(self, context, forces, v):
        plant, rows, frame, p_FE, world, kV = self._call_arguments
        M = plant.CalcMassMatrix(context)
        plant.CalcForceElementsContribution(context, forces)
        F = plant.CalcInverseDynamics(context, self._zero_vdot, forces)
        J = plant.CalcJacobianTranslationalVelocity(context, kV, frame, p_FE, world, world)[rows]
        Jdot_v = plant.CalcBiasTranslationalAcceleration(context, kV, frame, p_FE, world, world)
        p = plant.CalcPointsPositions(context, frame, p_FE, world)
        J_Minv = J.dot(drake_inverse(M))
        state = np.concatenate((p[rows, 0], J.dot(v), Jdot_v[rows, 0] - J_Minv.dot(F)))
        return J_Minv.dot(self._B_live), state

    @implementation(_position_terms)
    def evaluate_position(
        self,
        context: Annotated[Context, Of("self.plant")],
        forces: Annotated[MultibodyForces, Of("self.plant")],
        v: Array("n"),
    ):
        """(D_live, [p; J v; b]) of a position task at the state in ``context``, velocities v.

        The controller's hot path: the numbers ``evaluate`` gives (p, J v and
        b = Jdot v - J M^-1 F, element for element) stacked in one array, with
        the fewest numpy calls (it calls this method's implementation).
        """
        if v.size != self.plant.num_velocities():
            raise FreeswingError(
                f"evaluate_position(): v must hold the plant's {self.plant.num_velocities()} "
                f"velocities, got {v.size}: {shown(v)}"
            )
        return self._position_terms(context, forces, v)

    def evaluate_task(
        self,
        context: Annotated[Context, Of("self.plant")],
        forces: Annotated[MultibodyForces, Of("self.plant")],
        keep_inverse: bool = False,
    ) -> TaskEvaluation:
        """The TaskEvaluation at the state in the plant ``context``.

        One inverse of M (Eigen's LU) forms D and b; with ``keep_inverse``
        it is returned too (the controller's posture term reuses it), and D
        and b are the same floating-point numbers as without.
        """
        plant, rows, frame, p_FE, world, kV = self._call_arguments
        M = plant.CalcMassMatrix(context)
        plant.CalcForceElementsContribution(context, forces)
        F = plant.CalcInverseDynamics(context, self._zero_vdot, forces)
        if self._position_task:
            J = plant.CalcJacobianTranslationalVelocity(context, kV, frame, p_FE, world, world)[
                rows
            ]
            Jdot_v = plant.CalcBiasTranslationalAcceleration(
                context, kV, frame, p_FE, world, world
            )[rows, 0]
            p = plant.CalcPointsPositions(context, frame, p_FE, world)[rows, 0]
            R = J_w = S = None
        else:
            p, J, Jdot_v, R, J_w, S = self._spatial.evaluate(context)
        if keep_inverse:
            M_inv = drake_inverse(M)
            J_Minv = J.dot(M_inv)
            D_live, b = J_Minv.dot(self._B_live), Jdot_v - J_Minv.dot(F)
        else:
            M_inv = None
            D_live, b = _decoupling_one_state(M, J, self._B_live, F, Jdot_v)
        return TaskEvaluation._make((p, J, M, F, Jdot_v, D_live, b, R, J_w, S, M_inv))

    def full_columns(self, D_live: Array("m", "r")) -> np.ndarray:
        """D (m x nu) from its live columns: zero columns for the dead actuators."""
        if D_live.shape != (self.end_effector.m, self.partition.r):
            raise FreeswingError(
                f"full_columns(): D_live must be m x r = {self.end_effector.m} x "
                f"{self.partition.r} (the task's rows, the live actuators' columns), got shape "
                f"{D_live.shape}"
            )
        if self._all_live:
            return D_live
        D = np.zeros((D_live.shape[0], self.partition.nu))
        D[:, self._live] = D_live
        return D

    def terms(
        self,
        context: Annotated[Context, Of("self.plant")],
        forces: Annotated[MultibodyForces, Of("self.plant")] | None = None,
    ) -> DecouplingTerms:
        """The DecouplingTerms at the state in the plant ``context``."""
        if forces is None:
            forces = self.make_forces()
        evaluation = self.evaluate_task(context, forces)
        v = self.plant.GetVelocities(context)
        if not (np.isfinite(evaluation.b).all() and np.isfinite(evaluation.F).all()):
            raise FreeswingError(
                f"terms(): the velocity terms at this state pass the float range (F or b not "
                f"finite) at v = {shown(v)}"
            )
        return DecouplingTerms._make(
            p=evaluation.p,
            pdot=evaluation.J @ v,
            M=evaluation.M,
            F=evaluation.F,
            J=evaluation.J,
            Jdot_v=evaluation.Jdot_v,
            D=self.full_columns(evaluation.D_live),
            b=evaluation.b,
            partition=self.partition,
            R_WF=evaluation.R_WF,
            w_WF=None if evaluation.J_w is None else evaluation.J_w @ v,
        )


@result_record("freeswing.systems.calc_decoupling_terms()")
class DecouplingTerms:
    """The paper's quantities at one state; see the module docstring.

    Attributes:
        p: controlled position coordinates of the end-effector point (k,;
            k = m for a position task).
        pdot: the task velocity J v (m,): the position coordinates' rates,
            then the orientation rows (``EndEffector``).
        M: mass matrix (n x n).
        F: non-actuation generalized forces C v + G (+ damping) (n,).
        J: task Jacobian (m x n).
        Jdot_v: Jdot v (m,).
        D: decoupling matrix J M^-1 B (m x nu), eq. (10); the columns of
            dead actuators (joints treated as passive) are zero.
        b: drift Jdot v - J M^-1 F (m,), eq. (11).
        partition: the active/passive split and B.
        R_WF: rotation of the end-effector frame in world (3 x 3); None for
            a position task.
        w_WF: its angular velocity in world (3,); None for a position task.
    """

    p: Vector
    pdot: Array("m")
    M: Array("n", "n")
    F: Array("n")
    J: Array("m", "n")
    Jdot_v: Array("m")
    D: Array("m", "u")
    b: Array("m")
    partition: ActuationPartition
    R_WF: np.ndarray | None = None
    w_WF: np.ndarray | None = None

    @cached_property
    def measure(self) -> float:
        """det(D D^T), the singularity measure."""
        return float(singularity_measure(self.D))

    @cached_property
    def signed_measure(self) -> float:
        """det(D) when r = m, else det(D D^T); see signed_singularity_measure."""
        return float(signed_singularity_measure(self.D))

    @cached_property
    def effective_inertia(self) -> np.ndarray:
        """M~_aa, eq. (8)."""
        return effective_inertia(self.M, self.partition)

    @cached_property
    def effective_jacobian(self) -> np.ndarray:
        """J~_a, eq. (9)."""
        return effective_jacobian(self.M, self.J, self.partition)


def calc_decoupling_terms(
    plant: MultibodyPlant,
    context: Annotated[Context, Of("plant")],
    end_effector: Annotated[EndEffector, Of("plant")],
    partition: Annotated[ActuationPartition, Of("plant")] | None = None,
) -> DecouplingTerms:
    """Evaluates eqs. (4)-(11) at the state held in the plant ``context``.

    Args:
        plant: a finalized MultibodyPlant.
        context: a context of ``plant`` (positions and velocities are read).
        end_effector: the controlled point and coordinates.
        partition: the plant's actuation partition; computed when omitted
            (in hot loops keep a DecouplingEvaluator instead).
    """
    check_finalized(plant, "calc_decoupling_terms's plant")
    return DecouplingEvaluator(plant, end_effector, partition).terms(context)


check_arguments(globals())

# The per-step math of this module calls the implementations, not the checked wrappers.
_determinant, _inverse, _determinant_and_inverse, _pseudoinverse_factors, _pseudoinverse = map(
    unchecked, (determinant, inverse, determinant_and_inverse, pseudoinverse_factors, pseudoinverse)
)
_evaluate_task = unchecked(DecouplingEvaluator.evaluate_task)
