"""Joint-space maps of the dynamic singularities (Shin & Lee, Section 4, step 1).

A map samples det(D D^T) over a grid of joint space and flags the grid cells
that hold a dynamic singularity. A cell (2^d neighbouring samples) is
singular when

- one of its corners meets the paper's criterion |det(D D^T)| <= eps, or
- the signed measure (det D when r = m, see
  ``signed_singularity_measure``) changes sign along one of its edges.

The second test matters: with r = m the singular set is where det D crosses
zero, a thin set that a grid steps over, so the threshold alone misses it
(README, "Numerical cautions we act on"). Revolute joints spanning a full turn
wrap around: the last sample neighbours the first.

Joints on which the measure provably does not depend are not sampled: a
revolute joint whose parent is the world, with its world axis a, leaves
det(D D^T) invariant when the controlled axes span a's orthogonal complement
(a planar arm's base joint), a itself, or all of R^3. Turning such a joint
rotates everything after it rigidly about a fixed axis, so M does not change
and J only rotates, by a rotation that either acts on the controlled
subspace by a rotation or not at all. This is read from the plant's
structure; every other joint is sampled.

D is computed only by ``freeswing.systems.dynamics.decoupling_matrix``, on
stacks of M and J. Two ways produce those stacks:

- ``"trig"`` (fast, exact): for revolute joints every entry of M(q), of the
  world-frame J(q) and of the tip position is a trigonometric polynomial of
  degree <= 2 in each joint angle. The plant is evaluated on a 5^d tensor
  grid of angles, the coefficients are recovered exactly, and M, J and the
  tip are interpolated on the full grid. The fit is checked against direct
  plant evaluation at random configurations; when it does not match, the
  map falls back to the loop (``"auto"``) -- no silent wrong answers.
- ``"loop"``: the plant is evaluated at every sample.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Annotated, Literal

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import PrismaticJoint, RevoluteJoint

from freeswing.systems.arguments import (
    Of,
    Positive,
    PositiveCount,
    Range,
    check_arguments,
    check_fields,
    check_vector,
    is_number,
    result_record,
    shown,
)
from freeswing.systems.dynamics import (
    DEFAULT_SINGULARITY_THRESHOLD,
    EndEffector,
    FreeswingError,
    actuation_partition,
    calc_task_jacobian,
    check_assumption_1,
    decoupling_matrix,
    signed_singularity_measure,
    singularity_measure,
)

DEFAULT_RESOLUTION_DEG = 0.5
DEFAULT_PRISMATIC_STEP = 0.01  # m
DEFAULT_MAX_SAMPLES = 20_000_000
# A map's samples: at most DEFAULT_MAX_SAMPLES (about 0.9 GB); a caller may only lower it.
MaxSamples = Annotated[int, Range(1, DEFAULT_MAX_SAMPLES)]
# Memory the map keeps per sample: measure, signed measure, p_WE (3), flags.
_BYTES_PER_SAMPLE = 8 + 8 + 24 + 4
DEFAULT_CHUNK_SAMPLES = 1 << 17
METHODS = ("auto", "trig", "loop")

# Degree of the trigonometric polynomials in each revolute angle, and the
# tolerance of the check of the fit against the plant.
_TRIG_DEGREE = 2
_FIT_CHECKS = 6
_FIT_RTOL = 1e-9


@dataclass(frozen=True)
class SampledJoint:
    """One sampled axis of a singularity map.

    Attributes:
        name: the joint's name in the plant.
        kind: "revolute" (rad) or "prismatic" (m).
        position_index: index of the joint's coordinate in q.
        values: the sampled coordinate values, increasing.
        step: spacing of the samples (rad or m).
        periodic: True when the samples span a full turn, so the last one
            neighbours the first (the grid has no end point 2 pi).
    """

    name: str
    kind: str
    position_index: int
    values: np.ndarray = field(repr=False)
    step: float
    periodic: bool

    def __post_init__(self):
        check_fields(self)
        if self.kind not in ("revolute", "prismatic"):
            raise FreeswingError(
                f"SampledJoint(): kind must be 'revolute' or 'prismatic', got {shown(self.kind)}"
            )
        if self.position_index < 0:
            raise FreeswingError(
                f"SampledJoint(): position_index must be an index in q (>= 0), got "
                f"{self.position_index!r}"
            )
        if self.step <= 0.0:
            raise FreeswingError(f"SampledJoint(): step must be a spacing > 0, got {self.step!r}")
        values = np.asarray(self.values)
        if (
            values.ndim != 1
            or values.size < (1 if self.periodic else 2)
            or not np.isfinite(values).all()
            or (np.diff(values) <= 0.0).any()
        ):
            raise FreeswingError(
                f"SampledJoint(): values must be increasing finite numbers (at least "
                f"{1 if self.periodic else 2}), got {shown(self.values)}"
            )

    @property
    def num_cells(self) -> int:
        """Number of grid cells along this axis."""
        return self.values.size if self.periodic else self.values.size - 1


@dataclass(frozen=True)
class InvariantJoint:
    """A joint the measure does not depend on (not sampled).

    Attributes:
        name: the joint's name.
        position_index: index of its coordinate in q.
        origin_W: a point of its axis in world (m).
        axis_W: its unit axis in world.
        reason: why the measure is invariant, one sentence.
    """

    name: str
    position_index: int
    origin_W: np.ndarray
    axis_W: np.ndarray
    reason: str

    def __post_init__(self):
        check_fields(self)
        if self.position_index < 0:
            raise FreeswingError(
                f"InvariantJoint(): position_index must be an index in q (>= 0), got "
                f"{self.position_index!r}"
            )
        check_vector("InvariantJoint(): origin_W", self.origin_W, 3)
        axis = check_vector("InvariantJoint(): axis_W", self.axis_W, 3)
        if not abs(np.linalg.norm(axis) - 1.0) <= 1e-6:
            raise FreeswingError(
                f"InvariantJoint(): axis_W must be a unit vector, got {shown(self.axis_W)}"
            )


@result_record("freeswing.analysis.singularity_map()")
class SingularityMap:
    """det(D D^T) over a grid of joint space, and the singular cells.

    Arrays are indexed by the sampled joints in order (``joints``); a map of
    d sampled joints has d-dimensional arrays. Every array is read-only.

    Attributes:
        joints: the sampled joints.
        invariant_joints: joints not sampled because the measure does not
            depend on them.
        q_nominal: the full q (nq,) the samples start from; unsampled
            coordinates keep these values.
        axes: the controlled world coordinates of the end-effector.
        eps: the threshold of the criterion |det(D D^T)| <= eps.
        measure: det(D D^T) at each sample.
        signed_measure: det D (r = m) or det(D D^T) (r > m) at each sample.
        below_threshold: |measure| <= eps at each sample.
        crossings: one array per sampled joint; element i along that axis is
            True when the signed measure changes sign between samples i and
            i + 1 (wrapping around on periodic axes).
        threshold_cells: cells with a corner below the threshold.
        singular_cells: cells below the threshold or with a sign change on
            an edge; cell i spans samples i and i + 1 along every axis.
        p_WE: world position of the end-effector point at each sample (..., 3).
        task_speed_bound: per sampled joint, the largest norm of its column of
            the task Jacobian over the samples (m/rad or m/m): how fast the
            controlled coordinates move with that joint.
        method: "trig" or "loop", how M and J were evaluated.
        method_note: why, one sentence.
        wall_seconds: time the map took.
    """

    joints: tuple[SampledJoint, ...]
    invariant_joints: tuple[InvariantJoint, ...]
    q_nominal: np.ndarray = field(repr=False)
    axes: tuple[int, ...]
    eps: float
    measure: np.ndarray = field(repr=False)
    signed_measure: np.ndarray = field(repr=False)
    below_threshold: np.ndarray = field(repr=False)
    crossings: tuple[np.ndarray, ...] = field(repr=False)
    threshold_cells: np.ndarray = field(repr=False)
    singular_cells: np.ndarray = field(repr=False)
    p_WE: np.ndarray = field(repr=False)
    task_speed_bound: np.ndarray = field(repr=False)
    method: str
    method_note: str
    wall_seconds: float

    def __post_init__(self):
        check_fields(self)
        shape = tuple(len(joint.values) for joint in self.joints)
        where = f"the map's grid {shape} (one axis per sampled joint)"
        if not (is_number(self.eps) and math.isfinite(self.eps) and self.eps > 0.0):
            raise FreeswingError(
                f"SingularityMap(): eps must be a finite number > 0, got {self.eps!r}"
            )
        for name in ("measure", "signed_measure", "below_threshold"):
            array = np.asarray(getattr(self, name))
            if array.shape != shape:
                raise FreeswingError(
                    f"SingularityMap(): {name} must be of {where}, got shape {array.shape}"
                )
        if not np.isfinite(np.asarray(self.measure, dtype=float)).all():
            raise FreeswingError("SingularityMap(): measure must be finite numbers (det(D D^T))")
        if np.shape(self.p_WE) != (*shape, 3):
            raise FreeswingError(
                f"SingularityMap(): p_WE must be of {where} by 3, got shape {np.shape(self.p_WE)}"
            )
        q = np.asarray(self.q_nominal, dtype=float)
        indices = [j.position_index for j in (*self.joints, *self.invariant_joints)]
        if q.ndim != 1 or not np.isfinite(q).all() or max(indices, default=-1) >= q.size:
            raise FreeswingError(
                "SingularityMap(): q_nominal must be finite positions holding every joint's "
                f"position index {indices}, got {shown(self.q_nominal)}"
            )

    @property
    def shape(self) -> tuple[int, ...]:
        """Number of samples along each sampled joint."""
        return self.measure.shape

    @property
    def samples(self) -> int:
        """Total number of samples."""
        return int(self.measure.size)

    @property
    def sampled_joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @property
    def singular_samples(self) -> np.ndarray:
        """Samples below the threshold or at an end of a sign-changing edge."""
        flags = self.below_threshold.copy()
        for axis, (joint, crossing) in enumerate(zip(self.joints, self.crossings, strict=True)):
            flags |= _edge_to_samples(crossing, axis, joint.periodic)
        return flags

    def sample_q(self, index: Sequence[int]) -> np.ndarray:
        """The full configuration q of the sample at grid ``index`` (one index per
        sampled joint)."""
        shape = tuple(len(joint.values) for joint in self.joints)
        if len(index) != len(shape) or not all(-n <= i < n for i, n in zip(index, shape)):
            raise FreeswingError(
                f"sample_q(): index must be {len(shape)} grid indices within the map's "
                f"shape {shape}, got {shown(index)}"
            )
        q = self.q_nominal.copy()
        for joint, i in zip(self.joints, index, strict=True):
            q[joint.position_index] = joint.values[i]
        return q


# ---------------------------------------------------------------------------
# Grid construction and plant structure.
# ---------------------------------------------------------------------------


def _check_positive(name: str, value, unit: str) -> float:
    if not is_number(value):  # a bool is not a number (True is not 1 deg), nor is text
        raise FreeswingError(f"{name} must be a positive number{unit}, got {value!r}")
    try:
        number = float(value)
    except OverflowError:  # an int past the float range
        number = math.inf
    if not np.isfinite(number) or number <= 0.0:
        raise FreeswingError(f"{name} must be a positive finite number{unit}, got {value!r}")
    return number


def check_resolution(resolution_deg: float) -> float:
    """Returns the resolution as a float, or raises FreeswingError."""
    resolution = _check_positive("the map resolution", resolution_deg, " of degrees")
    if resolution > 90.0:
        raise FreeswingError(
            f"the map resolution {resolution:g} deg is too coarse: use at most 90 deg "
            "(4 samples per turn)"
        )
    return resolution


def check_eps(eps: float) -> float:
    """Returns the singularity threshold as a float, or raises FreeswingError."""
    return _check_positive("the singularity threshold eps", eps, "")


def _joints_by_position(plant: MultibodyPlant):
    joints = []
    for i in plant.GetJointIndices():
        joint = plant.get_joint(i)
        if joint.num_positions() == 0:
            continue  # Weld joints.
        if joint.num_positions() != 1 or joint.num_velocities() != 1:
            raise FreeswingError(
                f"joint {joint.name()!r} ({joint.type_name()}) has "
                f"{joint.num_positions()} coordinates; the singularity map samples only "
                "single-coordinate (revolute or prismatic) joints"
            )
        joints.append(joint)
    if plant.num_positions() != len(joints) or plant.num_velocities() != len(joints):
        raise FreeswingError(
            "the singularity map needs every coordinate of the plant to belong to a "
            f"revolute or prismatic joint; this plant has {plant.num_positions()} "
            f"positions on {len(joints)} such joints (free bodies?)"
        )
    return sorted(joints, key=lambda j: j.position_start())


def _invariance_reason(plant: MultibodyPlant, joint, axes) -> InvariantJoint | None:
    """An InvariantJoint when the measure cannot depend on ``joint``, else None."""
    if not isinstance(joint, RevoluteJoint):
        return None
    parent = joint.frame_on_parent()
    world = plant.world_body()
    welded_to_world = {b.index() for b in plant.GetBodiesWeldedTo(world)}
    if parent.body().index() not in welded_to_world:
        return None
    # The parent is the world or welded to it (the usual URDF base link), so its
    # pose in W is the same in every configuration: read it at the default one.
    X_WF = plant.CalcRelativeTransform(plant.CreateDefaultContext(), plant.world_frame(), parent)
    axis_W = X_WF.rotation().multiply(np.asarray(joint.revolute_axis(), dtype=float))
    axis_W = axis_W / np.linalg.norm(axis_W)
    m = len(axes)
    tol = 1e-12
    if m == 3:
        reason = "its rotation only rotates the full 3-D task Jacobian"
    elif m == 2:
        normal = np.zeros(3)
        normal[3 - sum(axes)] = 1.0
        if abs(abs(axis_W @ normal) - 1.0) > tol:
            return None
        reason = (
            "its world axis is normal to the controlled plane, so it rotates that plane rigidly"
        )
    else:
        unit = np.zeros(3)
        unit[axes[0]] = 1.0
        if abs(abs(axis_W @ unit) - 1.0) > tol:
            return None
        reason = "its world axis is the controlled axis, which it leaves unchanged"
    return InvariantJoint(
        name=joint.name(),
        position_index=joint.position_start(),
        origin_W=_readonly(np.array(X_WF.translation(), dtype=float)),
        axis_W=_readonly(axis_W),
        reason=f"{joint.name()} is a revolute joint on the world; {reason}",
    )


def joints_to_sample(
    plant: MultibodyPlant, end_effector: Annotated[EndEffector, Of("plant")]
) -> list[str]:
    """Names of the joints a map would sample (those the measure may depend on)."""
    return [
        joint.name()
        for joint in _joints_by_position(plant)
        if _invariance_reason(plant, joint, end_effector.axes) is None
    ]


def _sample_count(name: str, span: float, step: float, max_samples: int, wraps: bool) -> int:
    """Samples over ``span`` at ``step``, refused above ``max_samples`` before allocating."""
    ratio = span / step
    if not np.isfinite(ratio) or ratio > max_samples:
        raise FreeswingError(
            f"sampling {name} over {span:.3g} at steps of {step:.3g} needs more than "
            f"max_samples = {max_samples:,} samples; use a coarser resolution or a range"
        )
    if wraps:
        return max(4, int(np.ceil(ratio - 1e-9)))
    return max(2, int(np.ceil(ratio - 1e-9)) + 1)


def _revolute_samples(name: str, resolution_rad: float, max_samples: int):
    count = _sample_count(name, 2 * np.pi, resolution_rad, max_samples, wraps=True)
    step = 2 * np.pi / count
    return -np.pi + step * np.arange(count), step


def _interval_samples(name: str, lo: float, hi: float, step: float, max_samples: int):
    count = _sample_count(name, hi - lo, step, max_samples, wraps=False)
    return np.linspace(lo, hi, count), (hi - lo) / (count - 1)


def _sampled_joint(joint, resolution_rad: float, prismatic_step: float, ranges, max_samples: int):
    name = joint.name()
    lower = float(joint.position_lower_limits()[0])
    upper = float(joint.position_upper_limits()[0])
    kind = (
        "revolute"
        if isinstance(joint, RevoluteJoint)
        else ("prismatic" if isinstance(joint, PrismaticJoint) else joint.type_name())
    )
    step = resolution_rad if kind == "revolute" else prismatic_step
    if name in ranges:
        lo, hi = (float(x) for x in ranges[name])
        if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
            raise FreeswingError(
                f"the sampling range of {name} must be two finite increasing values, "
                f"got {ranges[name]!r}"
            )
        values, step = _interval_samples(name, lo, hi, step, max_samples)
        periodic = False
    elif kind == "revolute" and not (upper - lower < 2 * np.pi):
        # No limits, or limits a full turn apart or more (URDF's +-2 pi, or +-1e10):
        # the angle wraps, and one turn holds every configuration.
        values, step = _revolute_samples(name, resolution_rad, max_samples)
        periodic = True
    elif np.isfinite(lower) and np.isfinite(upper):
        values, step = _interval_samples(name, lower, upper, step, max_samples)
        periodic = False
    else:
        raise FreeswingError(
            f"joint {name!r} ({kind}) has no finite position limits; give its "
            "sampling range (ranges={...})"
        )
    return SampledJoint(
        name=name,
        kind=kind,
        position_index=joint.position_start(),
        values=_readonly(values),
        step=float(step),
        periodic=periodic,
    )


def _readonly(array) -> np.ndarray:
    array = np.asarray(array)
    array.flags.writeable = False
    return array


# ---------------------------------------------------------------------------
# Cells: neighbour reductions on (possibly periodic) grids.
# ---------------------------------------------------------------------------


def _neighbour_reduce(array: np.ndarray, axis: int, periodic: bool, op) -> np.ndarray:
    """op(a[i], a[i + 1]) along ``axis``: n values when periodic, else n - 1."""
    if periodic:
        return op(array, np.roll(array, -1, axis=axis))
    lo = [slice(None)] * array.ndim
    hi = [slice(None)] * array.ndim
    lo[axis] = slice(0, -1)
    hi[axis] = slice(1, None)
    return op(array[tuple(lo)], array[tuple(hi)])


def cell_reduce(
    sample_values: np.ndarray,
    periodic: Sequence[bool],
    op: Callable = np.logical_or,
    skip: int | None = None,
):
    """Reduces sample values over the 2^d corners of every cell with ``op``.

    Args:
        sample_values: an array on the samples, or on edges along ``skip``;
            one axis per entry of ``periodic``.
        periodic: per axis, whether it wraps around.
        op: a binary ufunc (np.logical_or, np.minimum, np.maximum).
        skip: an axis already reduced (edge arrays); it is left as is.
    """
    array = np.asarray(sample_values)
    if array.ndim != len(periodic) or array.size == 0:
        raise FreeswingError(
            f"sample_values must have one axis per entry of periodic ({len(periodic)}), "
            f"none empty, got shape {array.shape}"
        )
    if skip is not None and not 0 <= skip < array.ndim:
        raise FreeswingError(
            f"skip must be an axis of sample_values (0..{array.ndim - 1}), got {skip!r}"
        )
    short = [
        axis
        for axis, wrap in enumerate(periodic)
        if axis != skip and array.shape[axis] < (1 if wrap else 2)
    ]
    if short:
        raise FreeswingError(
            f"sample_values has too few samples along axis {short[0]} for a cell "
            f"(2 on an axis that does not wrap), got shape {array.shape}"
        )
    out = sample_values
    for axis, wrap in enumerate(periodic):
        if axis != skip:
            out = _neighbour_reduce(out, axis, wrap, op)
    return out


def _edge_to_samples(edges: np.ndarray, axis: int, periodic: bool) -> np.ndarray:
    """Marks both end samples of every flagged edge along ``axis``."""
    if periodic:
        return edges | np.roll(edges, 1, axis=axis)
    pad_before = [(0, 0)] * edges.ndim
    pad_after = [(0, 0)] * edges.ndim
    pad_before[axis] = (1, 0)
    pad_after[axis] = (0, 1)
    return np.pad(edges, pad_after) | np.pad(edges, pad_before)


def _sign_changes(signed: np.ndarray, axis: int, periodic: bool) -> np.ndarray:
    return _neighbour_reduce(signed, axis, periodic, lambda a, b: a * b < 0.0)


# ---------------------------------------------------------------------------
# Evaluation of M, J and the tip: the plant loop and the trigonometric fit.
# ---------------------------------------------------------------------------


class _PlantEvaluator:
    """M, task J and p_WE from the plant at given configurations."""

    def __init__(self, plant, end_effector, context):
        self._plant = plant
        self._end_effector = end_effector
        self._context = context
        self.n = plant.num_velocities()
        self.m = end_effector.m
        self.width = self.n * self.n + self.m * self.n + 3

    def __call__(self, q) -> np.ndarray:
        """Flat [M, J, p_WE] (width,) at q."""
        plant, context = self._plant, self._context
        plant.SetPositions(context, q)
        M = plant.CalcMassMatrix(context)
        J = calc_task_jacobian(plant, context, self._end_effector)
        p = plant.CalcPointsPositions(
            context, self._end_effector.frame, self._end_effector.p_FE, plant.world_frame()
        )
        return np.concatenate([M.ravel(), J.ravel(), p.ravel()])

    def split(self, values: np.ndarray):
        """(..., width) -> M (..., n, n), J (..., m, n), p_WE (..., 3)."""
        n, m = self.n, self.m
        lead = values.shape[:-1]
        M = values[..., : n * n].reshape(lead + (n, n))
        J = values[..., n * n : n * n + m * n].reshape(lead + (m, n))
        p = values[..., n * n + m * n :]
        return M, J, p


def _trig_basis(theta, degree: int) -> np.ndarray:
    theta = np.asarray(theta, dtype=float)
    columns = [np.ones_like(theta)]
    for k in range(1, degree + 1):
        columns += [np.cos(k * theta), np.sin(k * theta)]
    return np.stack(columns, axis=-1)


class _TrigInterpolant:
    """Exact separable trig interpolation of [M, J, p] in the sampled angles."""

    def __init__(self, evaluate: _PlantEvaluator, q_nominal, joints, degree: int):
        self._degree = degree
        self._joints = joints
        count = 2 * degree + 1
        self._nodes = 2 * np.pi * np.arange(count) / count
        self._inverse = np.linalg.inv(_trig_basis(self._nodes, degree))
        d = len(joints)
        values = np.empty((count,) * d + (evaluate.width,))
        for index in np.ndindex(*(count,) * d):
            q = q_nominal.copy()
            for joint, k in zip(joints, index, strict=True):
                q[joint.position_index] = self._nodes[k]
            values[index] = evaluate(q)
        self._values = values
        self.plant_calls = count**d

    def weights(self, theta) -> np.ndarray:
        """Interpolation weights (len(theta), 2 degree + 1) along one axis."""
        return _trig_basis(theta, self._degree) @ self._inverse

    def on_grid(self, axis_values) -> np.ndarray:
        """Values on the tensor grid of ``axis_values`` (one array per joint)."""
        out = self._values
        for axis, theta in enumerate(axis_values):
            out = np.moveaxis(np.tensordot(out, self.weights(theta), axes=([axis], [1])), -1, axis)
        return out

    def at(self, q_sampled) -> np.ndarray:
        """Values at one point of the sampled angles (d,)."""
        return self.on_grid([[x] for x in q_sampled]).reshape(-1)


def _fit_error(evaluate, interpolant, q_nominal, joints, rng) -> float:
    """Largest mismatch of the fit against the plant at random configurations,
    relative to the size of each quantity."""
    worst = 0.0
    for _ in range(_FIT_CHECKS):
        q_s = np.array([rng.uniform(j.values[0], j.values[-1]) for j in joints])
        q = q_nominal.copy()
        for joint, value in zip(joints, q_s, strict=True):
            q[joint.position_index] = value
        direct = evaluate(q)
        fitted = interpolant.at(q_s)
        parts = zip(evaluate.split(direct), evaluate.split(fitted), strict=True)
        for part_direct, part_fit in parts:
            scale = max(1.0, float(np.max(np.abs(part_direct))))
            worst = max(worst, float(np.max(np.abs(part_direct - part_fit))) / scale)
    return worst


def _measures(M, J, B):
    D = decoupling_matrix(M, J, B)
    return singularity_measure(D), signed_singularity_measure(D)


def singularity_map(
    plant: MultibodyPlant,
    end_effector: Annotated[EndEffector, Of("plant")],
    *,
    resolution_deg: float = DEFAULT_RESOLUTION_DEG,
    eps: Positive = DEFAULT_SINGULARITY_THRESHOLD,
    method: Literal["auto", "trig", "loop"] = "auto",
    ranges: Mapping[str, tuple[float, float]] | None = None,
    prismatic_step: Positive = DEFAULT_PRISMATIC_STEP,
    sample_invariant_joints: bool = False,
    max_samples: MaxSamples = DEFAULT_MAX_SAMPLES,
    chunk_samples: PositiveCount = DEFAULT_CHUNK_SAMPLES,
    progress: Callable[[int, int], None] | None = None,
) -> SingularityMap:
    """Samples det(D D^T) over joint space and flags the singular cells.

    Args:
        plant: a finalized MultibodyPlant whose coordinates all belong to
            revolute or prismatic joints, with at least one passive joint.
        end_effector: the controlled point and coordinates.
        resolution_deg: spacing of the samples of revolute joints (deg); a
            full turn gets ceil(360 / resolution_deg) samples, evenly spaced
            from -180 deg.
        eps: the paper's threshold on |det(D D^T)| (Section 5.1: 1e-7).
        method: "auto" (the exact trig fit when it applies and checks out,
            else the loop), "trig" (fail if it does not apply) or "loop".
        ranges: optional sampling intervals {joint name: (lo, hi)}; revolute
            joints without limits otherwise span a full turn, other joints
            their position limits.
        prismatic_step: spacing of the samples of prismatic joints (m).
        sample_invariant_joints: sample every joint, even those the measure
            provably does not depend on.
        max_samples: refuse grids with more samples than this (at most
            DEFAULT_MAX_SAMPLES, about 0.9 GB of map).
        chunk_samples: samples evaluated at once (bounds memory), 1..10^7.
        progress: called as progress(rows_done, rows_total) after each chunk
            of the first sampled joint's values.

    Raises:
        FreeswingError: on a bad resolution or eps, a plant with no passive
            joint, r < m (Assumption 1), or a plant the map cannot sample.
    """
    start = time.perf_counter()
    resolution = check_resolution(resolution_deg)
    eps = check_eps(eps)
    prismatic_step = _check_positive("prismatic_step", prismatic_step, " of metres")
    if method not in METHODS:
        raise FreeswingError(f"unknown map method {method!r}: use one of {', '.join(METHODS)}")
    partition = actuation_partition(plant)
    check_assumption_1(partition, end_effector)
    if partition.passive.size == 0:
        raise FreeswingError(
            "the plant has no passive joint: every joint is actuated, so there is no "
            "underactuated singularity map to draw"
        )
    ranges = dict(ranges or {})
    joints = _joints_by_position(plant)
    unknown = set(ranges) - {j.name() for j in joints}
    if unknown:
        raise FreeswingError(f"ranges names unknown joints: {sorted(unknown)!r}")

    sampled_joints, invariant = _joints_to_grid(
        plant,
        joints,
        end_effector,
        ranges,
        resolution,
        prismatic_step,
        sample_invariant_joints,
        max_samples,
    )
    context = plant.CreateDefaultContext()
    q_nominal = np.array(plant.GetPositions(context), dtype=float)
    evaluate = _PlantEvaluator(plant, end_effector, context)
    interpolant, note = _choose_interpolant(method, evaluate, q_nominal, sampled_joints)
    measure, signed, p_WE, speed = _evaluate_grid(
        evaluate, interpolant, q_nominal, sampled_joints, partition.B, chunk_samples, progress
    )
    periodic = [j.periodic for j in sampled_joints]
    below = np.abs(measure) <= eps
    crossings = tuple(_sign_changes(signed, axis, wrap) for axis, wrap in enumerate(periodic))
    threshold_cells = cell_reduce(below, periodic)
    singular_cells = threshold_cells.copy()
    for axis, crossing in enumerate(crossings):
        singular_cells |= cell_reduce(crossing, periodic, skip=axis)
    return SingularityMap._make(
        joints=tuple(sampled_joints),
        invariant_joints=tuple(invariant),
        q_nominal=_readonly(q_nominal),
        axes=end_effector.axes,
        eps=eps,
        measure=_readonly(measure),
        signed_measure=_readonly(signed),
        below_threshold=_readonly(below),
        crossings=tuple(_readonly(c) for c in crossings),
        threshold_cells=_readonly(threshold_cells),
        singular_cells=_readonly(singular_cells),
        p_WE=_readonly(p_WE),
        task_speed_bound=_readonly(speed),
        method="trig" if interpolant is not None else "loop",
        method_note=note,
        wall_seconds=time.perf_counter() - start,
    )


def _joints_to_grid(
    plant, joints, end_effector, ranges, resolution, prismatic_step, sample_invariant, max_samples
):
    """(the joints sampled, the joints the measure provably does not depend on)."""
    invariant = []
    sampled_joints = []
    for joint in joints:
        found = None
        if not sample_invariant and joint.name() not in ranges:
            found = _invariance_reason(plant, joint, end_effector.axes)
        if found is not None:
            invariant.append(found)
        else:
            sampled_joints.append(
                _sampled_joint(joint, np.radians(resolution), prismatic_step, ranges, max_samples)
            )
    if not sampled_joints:
        raise FreeswingError("every joint leaves the measure invariant; nothing to sample")
    shape = tuple(j.values.size for j in sampled_joints)
    total = math.prod(shape)  # a Python int: no overflow
    if total > max_samples:
        gigabytes = total * _BYTES_PER_SAMPLE / 1e9
        raise FreeswingError(
            f"resolution {resolution:g} deg over {len(shape)} joints needs {total:,} "
            f"samples (about {gigabytes:,.1f} GB), more than max_samples = {max_samples:,}; "
            "use a coarser resolution"
        )
    return sampled_joints, invariant


def _choose_interpolant(method, evaluate, q_nominal, sampled_joints):
    """(the exact trigonometric fit, or None to evaluate the plant at every sample; why)."""
    if method == "loop":
        return None, "the plant is evaluated at every sample (method='loop')"
    total = math.prod(j.values.size for j in sampled_joints)
    interpolant = None
    not_revolute = [j.name for j in sampled_joints if j.kind != "revolute"]
    if not_revolute:
        note = (
            f"{', '.join(not_revolute)} not revolute, so M and J are not "
            "trigonometric polynomials; the plant is evaluated at every sample"
        )
    elif (2 * _TRIG_DEGREE + 1) ** len(sampled_joints) >= total:
        note = "the grid is smaller than the trigonometric fit; evaluated directly"
    else:
        interpolant = _TrigInterpolant(evaluate, q_nominal, sampled_joints, _TRIG_DEGREE)
        error = _fit_error(
            evaluate, interpolant, q_nominal, sampled_joints, np.random.default_rng(0)
        )
        if error > _FIT_RTOL:
            note = (
                f"the trigonometric fit missed the plant by {error:.1e} (relative) "
                "at a check configuration; the plant is evaluated at every sample"
            )
            interpolant = None
        else:
            note = (
                f"exact degree-{_TRIG_DEGREE} trigonometric interpolation from "
                f"{interpolant.plant_calls} plant evaluations, checked at "
                f"{_FIT_CHECKS} random configurations (mismatch {error:.1e})"
            )
    if interpolant is None and method == "trig":
        raise FreeswingError(f"method='trig' does not apply: {note}")
    return interpolant, note


def _evaluate_grid(evaluate, interpolant, q_nominal, sampled_joints, B, chunk_samples, progress):
    """(det(D D^T), its signed form, the tip, the task speed bound) over the grid, by chunks."""
    shape = tuple(j.values.size for j in sampled_joints)
    total = math.prod(shape)
    measure = np.empty(shape)
    signed = np.empty(shape)
    p_WE = np.empty(shape + (3,))
    speed = np.zeros(len(shape))
    sampled_columns = [j.position_index for j in sampled_joints]
    rows_per_chunk = max(1, chunk_samples // max(1, total // shape[0]))
    rest_values = [j.values for j in sampled_joints[1:]]
    for row in range(0, shape[0], rows_per_chunk):
        rows = slice(row, min(shape[0], row + rows_per_chunk))
        first = sampled_joints[0].values[rows]
        if interpolant is not None:
            values = interpolant.on_grid([first, *rest_values])
        else:
            values = np.empty(first.shape + shape[1:] + (evaluate.width,))
            for index in np.ndindex(*values.shape[:-1]):
                q = q_nominal.copy()
                q[sampled_joints[0].position_index] = first[index[0]]
                for joint, k in zip(sampled_joints[1:], index[1:], strict=True):
                    q[joint.position_index] = joint.values[k]
                values[index] = evaluate(q)
        M, J, p = evaluate.split(values)
        measure[rows], signed[rows] = _measures(M, J, B)
        p_WE[rows] = p
        speed = np.maximum(
            speed,
            np.linalg.norm(J[..., :, sampled_columns], axis=-2).reshape(-1, len(shape)).max(0),
        )
        if progress is not None:
            progress(rows.stop, shape[0])
    return measure, signed, p_WE, speed


check_arguments(globals())
