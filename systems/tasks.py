"""Task errors and commanded task accelerations, one implementation for every task kind.

A task (``EndEffector``) has rows [position; orientation]. Its desired motion
arrives on two vectors, as the path sources output it and the controllers
read it (k = len(axes)):

- position kind: ``desired_state`` = [p_d (k); pdot_d (k)],
  ``desired_acceleration`` = pddot_d (k), as in the paper;
- pointing and pose: ``desired_state`` = [p_d (k); quaternion_d (w, x, y, z)
  (4); pdot_d (k); w_d (3, world)], ``desired_acceleration`` = [pddot_d (k);
  alpha_d (3, world)]. The quaternion is normalized here; a pointing task
  points its tool axis along R_d tool_axis.

``task_error`` turns the measured and the desired motion into the stack
[e; e_dot; a_ff] (3m) of the task rows, and ``commanded_task_acceleration``
into the outer loop's v_cmd = a_ff + Kd e_dot + Kp e; every controller
(``CartesianUnderactuatedController``, ``LockedJointController``) calls these.

Orientation errors, in world components:

- pose: e_o = log(R_d R^T), the rotation vector that takes R to R_d
  (R_d = exp(e_o) R), from the quaternion q_d q^* with its scalar part made
  >= 0 (the shorter way round; at exactly pi the sign is a choice). With
  alpha_cmd = alpha_d + Kd (w_d - w) + Kp e_o and Drake's world angular
  velocity (R' = [w]x R), a constant R_d and an initial error theta0 about a
  fixed axis at rest give theta(t) = (1 + w t) e^(-w t) theta0 for Kp = w^2,
  Kd = 2 w (tests/test_tasks.py).
- pointing: with a = R tool_axis and a_d = R_d tool_axis, e_o = phi n, the
  rotation vector of the shortest rotation from a to a_d (n = a x a_d / |a x
  a_d|, phi = atan2(|a x a_d|, a . a_d)): to first order a x a_d, linear in
  the angle for large errors. The rows are S = U R^T (``pointing_basis``) of
  the world quantities: e = S e_o, e_dot = S (w_d - w), a_ff = S alpha_d;
  S a = 0, so the spin about the tool axis is neither measured nor
  commanded. (At a = -a_d exactly the direction is undefined and e_o = 0:
  an unstable equilibrium that any motion leaves.)
"""

from __future__ import annotations

import math
from typing import Annotated, NamedTuple

import numpy as np
from numpy.typing import ArrayLike
from pydrake.math import RotationMatrix

from freeswing.systems.arguments import (
    Array,
    Shape,
    Vector,
    check_arguments,
    check_vector,
    implementation,
    shown,
    unchecked,
)
from freeswing.systems.dynamics import EndEffector, FreeswingError, TaskEvaluation


def quaternion_to_rotation(quaternion: ArrayLike) -> np.ndarray:
    """R (3 x 3) of the quaternion (w, x, y, z), which is normalized first."""
    quaternion = check_vector("quaternion", quaternion, 4)
    w, x, y, z = _unit_quaternion(quaternion, "quaternion")
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


# How far from orthonormal (|R^T R - I|, entrywise) a rotation matrix given by a user
# may be: rounding, and a few digits printed.
ROTATION_TOLERANCE = 1e-6


def check_rotation(name: str, R) -> np.ndarray:
    """``R`` (a RotationMatrix, a 3 x 3 matrix, or a stack (N, 3, 3) of them) as an array
    of rotation matrices, each orthonormal to ROTATION_TOLERANCE with det +1; else one
    FreeswingError sentence naming ``name`` (and, in a stack, the first bad one). The one
    test of a rotation a user gives, wherever it is given."""
    if isinstance(R, RotationMatrix):
        return R.matrix()
    try:
        array = None if isinstance(R, str | bytes) else np.asarray(R, dtype=float)
    except (TypeError, ValueError):
        array = None
    words = "a rotation (a RotationMatrix, or an orthonormal 3 x 3 matrix with det +1)"
    if array is None or array.ndim not in (2, 3) or array.shape[-2:] != (3, 3):
        raise FreeswingError(f"{name} must be {words}, got {shown(R)}")
    stack = array.reshape(-1, 3, 3)
    gram = np.einsum("nji,njk->nik", stack, stack)
    with np.errstate(invalid="ignore", over="ignore"):
        off = np.abs(gram - np.eye(3)).max(axis=(1, 2), initial=0.0)
        bad = ~np.isfinite(stack).all(axis=(1, 2)) | ~(off <= ROTATION_TOLERANCE)
        bad[~bad] = np.linalg.det(stack[~bad]) <= 0.0
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        where = f" at {k}" if array.ndim == 3 else ""
        raise FreeswingError(f"{name} must be {words}, got {shown(stack[k].tolist())}{where}")
    return array


def _is_rotation(R) -> bool:
    try:
        check_rotation("R", R)
    except FreeswingError:
        return False
    return R.shape == (3, 3)


# A rotation matrix as an annotation (checked when a user passes one, as Shape does).
Rotation = Annotated[
    np.ndarray, Shape("a rotation matrix (orthonormal 3 x 3, det +1)", _is_rotation)
]


def _quaternion_of(R) -> tuple[float, float, float, float]:
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R.tolist()
    trace = r00 + r11 + r22
    if trace >= max(r00, r11, r22):
        s = 2.0 * math.sqrt(1.0 + trace)
        q = (0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s)
    elif r00 >= r11 and r00 >= r22:
        s = 2.0 * math.sqrt(1.0 + r00 - r11 - r22)
        q = ((r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s)
    elif r11 >= r22:
        s = 2.0 * math.sqrt(1.0 + r11 - r00 - r22)
        q = ((r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + r22 - r00 - r11)
        q = ((r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s)
    return q if q[0] >= 0.0 else (-q[0], -q[1], -q[2], -q[3])


@implementation(_quaternion_of)
def rotation_to_quaternion(R: Array(3, 3)) -> tuple[float, float, float, float]:
    """The unit quaternion (w, x, y, z), w >= 0, of a rotation matrix (Shepperd's method)."""
    return _quaternion_of(check_rotation("rotation_to_quaternion(): R", R))


def rotation_vector(quaternion: ArrayLike) -> np.ndarray:
    """The rotation vector (log) of a quaternion (w, x, y, z): angle (<= pi) times unit axis."""
    quaternion = check_vector("quaternion", quaternion, 4)
    w, x, y, z = _unit_quaternion(quaternion, "quaternion")
    return np.array(_log(w, x, y, z))


def _log(w, x, y, z) -> tuple[float, float, float]:
    if w < 0.0:  # the same rotation the shorter way round
        w, x, y, z = -w, -x, -y, -z
    sine = math.sqrt(x * x + y * y + z * z)  # sin(theta / 2)
    if sine < 1e-12:  # theta / sin(theta / 2) -> 2 / w, to rounding
        scale = 2.0 / w
    else:
        scale = 2.0 * math.atan2(sine, w) / sine
    return scale * x, scale * y, scale * z


def _unit_quaternion(quaternion, name: str) -> tuple[float, float, float, float]:
    w, x, y, z = (float(c) for c in np.asarray(quaternion, dtype=float).reshape(4))
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    if not (math.isfinite(norm) and norm > 0.0):
        raise FreeswingError(
            f"the {name} (w, x, y, z) must be nonzero and finite, got {[w, x, y, z]!r}"
        )
    return w / norm, x / norm, y / norm, z / norm


class TaskMeasurement:
    """The measured task quantities at one state (see ``measure_task``).

    Attributes:
        p: the position coordinates (k,).
        velocity: the task velocity J v (m,).
        drift: the drift b (m,) that ``task_error`` subtracts from its
            feed-forward block; zeros unless given.
        R_WF: the frame's rotation in world; None for a position task.
        w_WF: its world angular velocity (3,); None for a position task.
        S: a pointing task's row map U R_WF^T (2 x 3); None otherwise.
        quaternion: (w, x, y, z) of R_WF (pose), None otherwise.
        tool_axis_W: R_WF tool_axis (pointing), None otherwise.
        position_state: [p; J v; drift] (3m) of a position task, None
            otherwise.
    """

    __slots__ = (
        "p",
        "velocity",
        "drift",
        "R_WF",
        "w_WF",
        "S",
        "quaternion",
        "tool_axis_W",
        "position_state",
    )

    def __init__(
        self,
        p: Vector,
        velocity: Array("m"),
        R_WF: Rotation | None = None,
        w_WF: Array(3) | None = None,
        S: Array(2, 3) | None = None,
        tool_axis: Array(3) | None = None,
        drift: Array("m") | None = None,
    ):
        """A measurement a user makes: its sizes agree with one task kind (k + 0,
        + 3 or + 2 velocity rows for position, pose or pointing) and it holds what
        that kind needs; the package's own per-step measurements take ``_of``."""
        if not np.isfinite(p).all():
            raise FreeswingError(f"TaskMeasurement(): p must be finite, got {shown(p)}")
        kind = "position" if R_WF is None else "pose" if S is None else "pointing"
        rows = p.size + {"position": 0, "pose": 3, "pointing": 2}[kind]
        if velocity.size != rows:
            raise FreeswingError(
                f"TaskMeasurement(): a {kind} task's velocity has len(p) + "
                f"{rows - p.size} = {rows} rows, got {velocity.size}"
            )
        if kind == "position" and (w_WF is not None or tool_axis is not None):
            raise FreeswingError(
                "TaskMeasurement(): w_WF and tool_axis belong to an oriented task (give R_WF)"
            )
        if kind != "position" and w_WF is None:
            raise FreeswingError(f"TaskMeasurement(): a {kind} task needs w_WF")
        if kind == "pointing" and tool_axis is None:
            raise FreeswingError("TaskMeasurement(): a pointing task (S given) needs tool_axis")
        if kind == "position" and p.size == 0:
            raise FreeswingError("TaskMeasurement(): a position task needs p (at least one row)")
        self._fill(p, velocity, R_WF, w_WF, S, tool_axis, drift)

    @classmethod
    def _of(cls, p, velocity, R_WF=None, w_WF=None, S=None, tool_axis=None, drift=None):
        """The package's per-step constructor: its values are of one evaluation."""
        measurement = cls.__new__(cls)
        measurement._fill(p, velocity, R_WF, w_WF, S, tool_axis, drift)
        return measurement

    def _fill(self, p, velocity, R_WF, w_WF, S, tool_axis, drift):
        self.p = p
        self.velocity = velocity
        self.drift = np.zeros(velocity.size) if drift is None else drift
        self.R_WF = R_WF
        self.w_WF = w_WF
        self.S = S
        self.quaternion = self.tool_axis_W = self.position_state = None
        if R_WF is None:
            self.position_state = np.concatenate((p, velocity, self.drift))
        elif S is None:
            self.quaternion = _rotation_to_quaternion(R_WF)
        else:
            self.tool_axis_W = R_WF.dot(tool_axis).tolist()


def _check_evaluation(label: str, end_effector: EndEffector, evaluation) -> None:
    """The evaluation is of ``end_effector``'s task: its rows and its orientation."""
    if evaluation.J.ndim != 2 or evaluation.J.shape[0] != end_effector.m:
        raise FreeswingError(
            f"{label}(): the evaluation's J must have the task's {end_effector.m} rows "
            f"({end_effector.task_names}), got shape {np.shape(evaluation.J)}"
        )
    if (evaluation.R_WF is None) != (end_effector.kind == "position"):
        raise FreeswingError(
            f"{label}(): the evaluation is not of a {end_effector.kind} task (its R_WF is "
            f"{'None' if evaluation.R_WF is None else 'given'})"
        )


def _measure_task(end_effector, evaluation, v, with_drift=False):
    velocity = evaluation.J.dot(v)
    drift = evaluation.b if with_drift else None
    if evaluation.R_WF is None:
        return TaskMeasurement._of(evaluation.p, velocity, drift=drift)
    return TaskMeasurement._of(
        evaluation.p,
        velocity,
        evaluation.R_WF,
        evaluation.J_w.dot(v),
        evaluation.S,
        end_effector.tool_axis,
        drift,
    )


@implementation(_measure_task)
def measure_task(
    end_effector: EndEffector, evaluation: TaskEvaluation, v: Array("n"), with_drift: bool = False
) -> TaskMeasurement:
    """The TaskMeasurement from a DecouplingEvaluator's TaskEvaluation and the velocities v.

    ``with_drift``: carry the evaluation's b, so that ``task_error`` returns
    [e; e_dot; a_ff - b] (what the controller multiplies by D# [Kp Kd I]).
    """
    _check_evaluation("measure_task", end_effector, evaluation)
    if v.size != evaluation.J.shape[1]:
        raise FreeswingError(
            f"measure_task(): v must hold the plant's {evaluation.J.shape[1]} velocities "
            f"(the evaluation's J columns), got {v.size}: {shown(v)}"
        )
    return _measure_task(end_effector, evaluation, v, with_drift)


def _task_error(end_effector, measured, desired_state, desired_acceleration):
    if measured.position_state is not None:
        return np.concatenate((desired_state, desired_acceleration)) - measured.position_state
    k = end_effector.position_size
    ds = np.asarray(desired_state, dtype=float)
    da = np.asarray(desired_acceleration, dtype=float)
    qd = _unit_quaternion(ds[k : k + 4], "desired quaternion")
    w_error = ds[2 * k + 4 : 2 * k + 7] - measured.w_WF
    alpha_d = da[k : k + 3]
    position_error = ds[:k] - measured.p
    position_rate_error = ds[k + 4 : 2 * k + 4] - measured.velocity[:k]
    if measured.S is None:  # pose: log(R_d R^T) from q_d q^*
        w, x, y, z = qd
        a, b, c, d = measured.quaternion
        e_o = _log(
            w * a + x * b + y * c + z * d,
            -w * b + x * a - y * d + z * c,
            -w * c + x * d + y * a - z * b,
            -w * d - x * c + y * b + z * a,
        )
        stack = np.concatenate((position_error, e_o, position_rate_error, w_error, da[:k], alpha_d))
        stack[2 * (k + 3) :] -= measured.drift
        return stack
    S = measured.S
    e_o = _shortest_arc(measured.tool_axis_W, _rotate(qd, end_effector.tool_axis.tolist()))
    stack = np.concatenate(
        (
            position_error,
            S.dot(e_o),
            position_rate_error,
            S.dot(w_error),
            da[:k],
            S.dot(alpha_d),
        )
    )
    stack[2 * (k + 2) :] -= measured.drift
    return stack


def _check_task_inputs(label, end_effector, measured, desired_state, desired_acceleration):
    """The measurement and the desired motion are of ``end_effector``'s task."""
    k, m = end_effector.position_size, end_effector.m
    if measured.velocity.size != m or measured.p.size != k:
        raise FreeswingError(
            f"{label}(): measured must be of the task's {k} positions and {m} rates "
            f"({end_effector.task_names}), got {measured.p.size} and {measured.velocity.size}"
        )
    if (measured.position_state is None) != (end_effector.kind != "position") or (
        end_effector.kind == "pointing" and measured.S is None
    ):
        raise FreeswingError(f"{label}(): measured is not of a {end_effector.kind} task")
    for name, value, size in (
        ("desired_state", desired_state, end_effector.desired_state_size),
        ("desired_acceleration", desired_acceleration, end_effector.desired_acceleration_size),
    ):
        if np.ndim(value) != 1 or np.size(value) != size:
            raise FreeswingError(
                f"{label}(): {name} must hold {size} numbers for this task "
                f"({end_effector.task_names}), got shape {np.shape(value)}: {shown(value)}"
            )


@implementation(_task_error)
def task_error(
    end_effector: EndEffector,
    measured: TaskMeasurement,
    desired_state: ArrayLike,
    desired_acceleration: ArrayLike,
) -> np.ndarray:
    """[e; e_dot; a_ff - drift] (3m, each block in task rows), measured against desired.

    e = desired - measured (position rows: p_d - p; orientation rows: see
    the module docstring), e_dot likewise for the rates, a_ff the desired
    acceleration in task rows, less the measurement's drift (zero unless
    it carries b). A new array; for a position task it is [p_d; pdot_d;
    pddot_d] - [p; pdot; drift], element for element.
    """
    _check_task_inputs("task_error", end_effector, measured, desired_state, desired_acceleration)
    return _task_error(
        end_effector,
        measured,
        np.asarray(desired_state, dtype=float),
        np.asarray(desired_acceleration, dtype=float),
    )


def _rotate(q, u) -> list[float]:
    """R(q) u for a unit quaternion q = (w, x, y, z): u + 2 w (r x u) + 2 r x (r x u)."""
    w, x, y, z = q
    ux, uy, uz = u
    tx, ty, tz = 2.0 * (y * uz - z * uy), 2.0 * (z * ux - x * uz), 2.0 * (x * uy - y * ux)
    return [
        ux + w * tx + y * tz - z * ty,
        uy + w * ty + z * tx - x * tz,
        uz + w * tz + x * ty - y * tx,
    ]


def _shortest_arc(a, a_d) -> list[float]:
    """The rotation vector phi n of the shortest rotation taking unit a to unit a_d."""
    ax, ay, az = a
    bx, by, bz = a_d
    cx, cy, cz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
    sine = math.sqrt(cx * cx + cy * cy + cz * cz)
    if sine == 0.0:
        return [0.0, 0.0, 0.0]
    scale = math.atan2(sine, ax * bx + ay * by + az * bz) / sine
    return [scale * cx, scale * cy, scale * cz]


class TaskCommand(NamedTuple):
    """The outer loop at one state, in task rows (m each).

    Attributes:
        error: e (desired minus measured).
        error_rate: e_dot.
        acceleration: v_cmd = a_ff + Kd e_dot + Kp e.
    """

    error: Array("m")
    error_rate: Array("m")
    acceleration: Array("m")


def _commanded_task_acceleration(stack, kp, kd):
    m = stack.size // 3
    return stack[2 * m :] + kd * stack[m : 2 * m] + kp * stack[:m]


def _check_gains(label: str, m: int, kp, kd) -> None:
    for name, gain in (("kp", kp), ("kd", kd)):
        if np.ndim(gain) > 1 or np.size(gain) not in (1, m) or np.any(np.asarray(gain) < 0):
            raise FreeswingError(
                f"{label}(): {name} must be one gain or {m} (one per task row), each >= 0, got "
                f"{shown(gain)}"
            )


@implementation(_commanded_task_acceleration)
def commanded_task_acceleration(stack: Array("s"), kp: ArrayLike, kd: ArrayLike) -> np.ndarray:
    """v_cmd = a_ff + Kd e_dot + Kp e from the stack [e; e_dot; a_ff] of ``task_error``.

    (v_cmd - b when the measurement carried the drift b.)
    """
    if stack.size % 3:
        raise FreeswingError(
            "commanded_task_acceleration(): stack must be [e; e_dot; a_ff], 3m numbers, "
            f"got {stack.size}"
        )
    _check_gains("commanded_task_acceleration", stack.size // 3, kp, kd)
    return _commanded_task_acceleration(stack, np.asarray(kp, float), np.asarray(kd, float))


def _task_command(end_effector, measured, desired_state, desired_acceleration, kp, kd):
    stack = _task_error(end_effector, measured, desired_state, desired_acceleration)
    m = end_effector.m
    return TaskCommand._make(
        (stack[:m], stack[m : 2 * m], _commanded_task_acceleration(stack, kp, kd))
    )


@implementation(_task_command)
def task_command(
    end_effector: EndEffector,
    measured: TaskMeasurement,
    desired_state: ArrayLike,
    desired_acceleration: ArrayLike,
    kp: ArrayLike,
    kd: ArrayLike,
) -> TaskCommand:
    """The task error and the commanded task acceleration, for every task kind.

    Args:
        end_effector: the task.
        measured: the measured task quantities (``measure_task``).
        desired_state, desired_acceleration: the desired motion, laid out as
            the module docstring says.
        kp, kd: the gains, one value or one per task coordinate (m each).
    """
    _check_task_inputs("task_command", end_effector, measured, desired_state, desired_acceleration)
    _check_gains("task_command", end_effector.m, kp, kd)
    return _task_command(
        end_effector,
        measured,
        np.asarray(desired_state, dtype=float),
        np.asarray(desired_acceleration, dtype=float),
        np.asarray(kp, dtype=float),
        np.asarray(kd, dtype=float),
    )


check_arguments(globals())

# The per-step math calls the implementations, not the checked wrappers.
_rotation_to_quaternion = unchecked(rotation_to_quaternion)
