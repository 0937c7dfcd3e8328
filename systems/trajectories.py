"""The paper's desired paths (Section 5.1), and others, as Drake trajectory sources.

Every path is timed by rest-to-rest quintics: a path parameter goes from its
start to its end value with zero velocity and acceleration at both ends, and
holds its end value afterwards. The straight line (the paper's y_d(t), with
x_d = alpha y_d + beta) and the waypoint path are parameterized by the
point's coordinates, the circle by its angle theta_d(t).

Each source is a small Diagram. The polynomial paths (line, waypoints) are
Drake's C++ systems only, evaluated without calling Python: a
TrajectorySource of a PiecewisePolynomial gives [p; pdot]
(``output_derivative_order=1``) and a second one pddot; a constant segment
after the motion holds the end point exactly, with zero rates. The circle
is not polynomial in time: one Python output computes [p; pdot; pddot] and
a C++ Demultiplexer splits it into the two ports.

Orientation (optional, every source): ``R_start`` alone holds the
end-effector frame's rotation constant; with ``R_end`` too it turns from
R_start to R_end by SLERP, R(t) = exp(s(t) theta k) R_start, with k, theta
the world axis-angle of R_end R_start^T (theta in [0, pi]) and s(t) the
rest-to-rest quintic 0 -> 1 over ``t_final`` (for the line and the circle,
the same time law as their own; for waypoints one quintic over the whole
motion, not one per segment), so w = sdot theta k and alpha = sddot theta k
(world), and the end rotation is held after t_final. One Python system
computes [quaternion; w; alpha]; C++ Demultiplexers and Multiplexers lay
the ports out as the pointing and pose tasks read them (k coordinates):
``desired_state`` = [p_d (k); quaternion_d (w, x, y, z) (4); pdot_d (k);
w_d (3)], ``desired_acceleration`` = [pddot_d (k); alpha_d (3)].
"""

from __future__ import annotations

import math
from typing import Annotated, NamedTuple

import numpy as np
from numpy.typing import ArrayLike
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RotationMatrix
from pydrake.polynomial import Polynomial
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Demultiplexer, Multiplexer, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from freeswing.systems.arguments import Array, Range, check_arguments, shown, unchecked
from freeswing.systems.dynamics import FreeswingError, check_number, is_number, number_array
from freeswing.systems.tasks import check_rotation

# The range of a path's duration (s) in which its quintic's coefficients (d / t_final^5)
# are ordinary floats.
MIN_T_FINAL_S = 1e-6
MAX_T_FINAL_S = 1e12
Duration = Annotated[float, Range(MIN_T_FINAL_S, MAX_T_FINAL_S)]

# The largest path coordinate or radius (m): a manipulator's workspace is metres; past
# 1e6 m a path's length and its certification's samples lose their precision.
MAX_PATH_COORDINATE_M = 1e6
# The most a circle may turn: 1,000 turns.
MAX_SWEEP_RAD = 2000 * math.pi
# The most times a path is sampled at in one call (a figure's curve is a few thousand).
MAX_SAMPLES = 10**6
# The most waypoints a path takes: a path is a few to a few thousand points.
MAX_WAYPOINTS = 100_000


def quintic_coefficients(start: ArrayLike, end: ArrayLike, t_final: Duration) -> np.ndarray:
    """Coefficients c0..c5 of the rest-to-rest quintic from start to end.

    For each component, c(t) = c0 + c1 t + ... + c5 t^5 with c(0) = start,
    c(t_final) = end and zero first and second derivatives at both ends:
    c3 = 10 d / tf^3, c4 = -15 d / tf^4, c5 = 6 d / tf^5, d = end - start.
    Returns shape (..., 6) for array-valued start and end.
    """
    if np.shape(start) != np.shape(end):
        raise FreeswingError(
            f"quintic_coefficients(): start and end must be of one shape, got {np.shape(start)} "
            f"and {np.shape(end)}"
        )
    start = np.asarray(start, dtype=float)
    delta = np.asarray(end, dtype=float) - start
    tf = float(t_final)
    zeros = np.zeros_like(delta)
    return np.stack(
        [
            start,
            zeros,
            zeros,
            10 * delta / tf**3,
            -15 * delta / tf**4,
            6 * delta / tf**5,
        ],
        axis=-1,
    )


def quintic_blend(times: ArrayLike, t_final: Duration):
    """s(t), sdot(t), sddot(t) of the 0 -> 1 rest-to-rest quintic, held after t_final.

    ``times`` may be a float or an array; the results have its shape.
    """
    if isinstance(times, float):
        t = min(max(times, 0.0), t_final)
    else:
        t = np.clip(times, 0.0, t_final)
    tau = t / t_final
    s = tau**3 * (10 - 15 * tau + 6 * tau**2)
    sdot = 30 * tau**2 * (1 - tau) ** 2 / t_final
    sddot = 60 * tau * (1 - tau) * (1 - 2 * tau) / t_final**2
    return s, sdot, sddot


def _check_t_final(t_final) -> float:
    if isinstance(t_final, str | bytes | bool):
        raise FreeswingError(f"t_final must be a number of seconds, got {t_final!r}")
    try:
        t_final = float(t_final)
    except (TypeError, ValueError):
        raise FreeswingError(f"t_final must be a number of seconds, got {t_final!r}") from None
    if not np.isfinite(t_final) or t_final <= 0.0:
        raise FreeswingError(f"t_final must be a positive number of seconds, got {t_final!r}")
    if not MIN_T_FINAL_S <= t_final <= MAX_T_FINAL_S:
        raise FreeswingError(
            f"t_final must lie within {MIN_T_FINAL_S:g}..{MAX_T_FINAL_S:g} s (the quintic's "
            f"t_final^5 must neither overflow nor vanish), got {t_final!r}"
        )
    return t_final


def _check_point(name: str, value, m: int | tuple[int, ...] | None = None) -> np.ndarray:
    try:
        point = number_array(value)
    except (TypeError, ValueError):
        raise FreeswingError(f"{name} must be coordinates (numbers), got {value!r}") from None
    if point.ndim > 1:  # a column or a list of points is not one point
        raise FreeswingError(
            f"{name} must be one point (a flat list of coordinates), got {value!r}"
        )
    point = point.reshape(-1)
    sizes = (m,) if isinstance(m, int) else m
    if not np.all(np.isfinite(point)) or (sizes is not None and point.size not in sizes):
        size = " or ".join(str(s) for s in sizes) + " " if sizes is not None else ""
        raise FreeswingError(f"{name} must be {size}finite coordinates, got {value!r}")
    if np.abs(point).max(initial=0.0) > MAX_PATH_COORDINATE_M:
        raise FreeswingError(
            f"{name} must lie within +-{MAX_PATH_COORDINATE_M:g} m, got {shown(value)}"
        )
    return point


def _quintic_segments(points: np.ndarray, breaks: np.ndarray) -> PiecewisePolynomial:
    """Rest-to-rest quintics from points[i] at breaks[i] to points[i + 1] at breaks[i + 1].

    One row per coordinate; each segment is a polynomial in the time since
    the segment's start, as Drake's PiecewisePolynomial keeps them. The last
    segment (as long as the motion) is the constant end point, so the end is
    held exactly, with rates exactly zero, from the motion's end time on.
    """
    segments = []
    for start, end, duration in zip(points[:-1], points[1:], np.diff(breaks)):
        coefficients = quintic_coefficients(start, end, duration)
        segments.append(np.array([[Polynomial(c)] for c in coefficients], dtype=object))
    segments.append(np.array([[Polynomial([x])] for x in points[-1]], dtype=object))
    return PiecewisePolynomial(segments, [*breaks.tolist(), 2.0 * breaks[-1]])


class PathSample(NamedTuple):
    """A path with orientation sampled at N times (``CartesianPathSource.sample``).

    Attributes:
        p, pdot, pddot: the position coordinates and their rates (N, k).
        quaternion: the rotation R_d (w, x, y, z), continuous in time (N, 4).
        w: the world angular velocity w_d (N, 3).
        alpha: the world angular acceleration alpha_d (N, 3).
    """

    p: Array("N", "k")
    pdot: Array("N", "k")
    pddot: Array("N", "k")
    quaternion: Array("N", 4)
    w: Array("N", 3)
    alpha: Array("N", 3)


class CartesianPathSource(Diagram):
    """Base of the path sources: outputs a desired end-effector motion in time.

    .. pydrake_system::

        name: CartesianPathSource
        output_ports:
        - desired_state
        - desired_acceleration

    Ports:
        desired_state: [p_d; pdot_d] (2m); with an orientation
            [p_d (m); quaternion_d (4); pdot_d (m); w_d (3)] (2m + 7).
        desired_acceleration: pddot_d (m); with an orientation
            [pddot_d (m); alpha_d (3)] (m + 3).

    A Diagram, of Drake's C++ systems where they exist (see the module
    docstring). Subclasses add their systems to a DiagramBuilder and call
    ``_export_and_build`` with the two ports to export. ``sample`` (what
    path certification reads) evaluates those same ports.
    """

    def __init__(
        self,
        m: Annotated[int, Range(1, 3)],
        t_final: float,
        R_start: RotationMatrix | ArrayLike | None = None,
        R_end: RotationMatrix | ArrayLike | None = None,
    ):
        super().__init__()
        if type(self) is CartesianPathSource:
            raise FreeswingError(
                "CartesianPathSource is the base of the path sources: make a "
                "StraightLineSource, a WaypointsSource or a CircleSource"
            )
        if not 1 <= m <= 3:
            raise FreeswingError(f"a path's m (its coordinates) must be 1, 2 or 3, got {m!r}")
        self._m = int(m)
        self._t_final = _check_t_final(t_final)
        self._orientation = _orientation_path(R_start, R_end)

    def _export_and_build(self, builder: DiagramBuilder, state_port, acceleration_port):
        if self._orientation is not None:
            state_port, acceleration_port = _add_orientation(
                builder, self._m, self._t_final, self._orientation, state_port, acceleration_port
            )
        builder.ExportOutput(state_port, "desired_state")
        builder.ExportOutput(acceleration_port, "desired_acceleration")
        builder.BuildInto(self)

    @property
    def m(self) -> int:
        """Number of position coordinates of the path (k; the orientation is extra)."""
        return self._m

    @property
    def t_final(self) -> float:
        """Time at which the path reaches its end point (held afterwards)."""
        return self._t_final

    @property
    def has_orientation(self) -> bool:
        """True when the path carries an orientation (R_start given)."""
        return self._orientation is not None

    @property
    def rotation_axis_angle(self) -> tuple[np.ndarray, float] | None:
        """(k, theta): the world axis-angle of R_end R_start^T; None without orientation."""
        if self._orientation is None:
            return None
        _, axis, angle = self._orientation
        return np.array(axis), angle

    def sample(self, times: ArrayLike):
        """The path at ``times`` (at most MAX_SAMPLES of them), from the ports.

        Returns p, pdot, pddot, each of shape (len(times), m); with an
        orientation a PathSample, which adds quaternion (N, 4), w and alpha
        (N, 3) in world.
        """
        try:
            t = number_array(times)
        except (TypeError, ValueError):
            raise FreeswingError(
                f"sample(): times must be numbers (s), got {shown(times)}"
            ) from None
        if t.ndim > 1 or not np.isfinite(t).all():
            raise FreeswingError(
                f"sample(): times must be a number or a flat list of finite times (s), got "
                f"{shown(times)}"
            )
        t = t.reshape(-1)
        if t.size > MAX_SAMPLES:
            raise FreeswingError(
                f"sample(): times must be at most {MAX_SAMPLES:,} times, got {t.size:,}"
            )
        context = self.CreateDefaultContext()
        state_port = self.GetOutputPort("desired_state")
        acceleration_port = self.GetOutputPort("desired_acceleration")
        ns, na = state_port.size(), acceleration_port.size()
        out = np.empty((t.size, ns + na))
        for k, time in enumerate(t.tolist()):
            context.SetTime(time)
            out[k, :ns] = state_port.Eval(context)
            out[k, ns:] = acceleration_port.Eval(context)
        m = self._m
        if self._orientation is None:
            return out[:, :m], out[:, m : 2 * m], out[:, 2 * m :]
        return PathSample(
            p=out[:, :m],
            pdot=out[:, m + 4 : 2 * m + 4],
            pddot=out[:, ns : ns + m],
            quaternion=out[:, m : m + 4],
            w=out[:, 2 * m + 4 : ns],
            alpha=out[:, ns + m :],
        )

    def start_point(self) -> np.ndarray:
        return self.sample([0.0])[0][0]

    def start_rotation(self) -> RotationMatrix | None:
        """R_d(0), the rotation at the start; None without orientation."""
        if self._orientation is None:
            return None
        return RotationMatrix(Quaternion(self._orientation[0]))


def _check_rotation(name: str, value) -> np.ndarray:
    """A rotation as a unit quaternion (w, x, y, z) array, from a RotationMatrix, a Drake
    Quaternion, a 3 x 3 rotation matrix or 4 numbers (w, x, y, z)."""
    if isinstance(value, RotationMatrix):
        value = value.matrix()
    elif isinstance(value, Quaternion):
        value = value.wxyz()
    try:
        if isinstance(value, str | bytes):
            raise ValueError
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise FreeswingError(
            f"{name} must be a rotation (RotationMatrix, 3 x 3 matrix or quaternion w, x, y, z), "
            f"got {value!r}"
        ) from None
    if array.shape == (4,) and np.all(np.isfinite(array)) and np.linalg.norm(array) > 0.0:
        return array / np.linalg.norm(array)
    if array.shape == (3, 3):
        array = check_rotation(name, array)
        return RotationMatrix(array).ToQuaternion().wxyz()
    raise FreeswingError(
        f"{name} must be a rotation (an orthonormal 3 x 3 matrix with det +1, or a nonzero "
        f"quaternion w, x, y, z), got {np.asarray(value).tolist()!r}"
    )


def _orientation_path(R_start, R_end):
    """(q_start, k, theta) of the SLERP from R_start to R_end, or None without R_start."""
    if R_start is None:
        if R_end is not None:
            raise FreeswingError("R_end needs R_start: give the rotation the path starts from")
        return None
    q_start = _check_rotation("R_start", R_start)
    if R_end is None:
        return q_start, (0.0, 0.0, 1.0), 0.0
    q_end = _check_rotation("R_end", R_end)
    relative = (
        RotationMatrix(Quaternion(q_end)) @ RotationMatrix(Quaternion(q_start)).inverse()
    ).ToAngleAxis()
    return q_start, tuple(relative.axis().tolist()), float(relative.angle())


def _add_orientation(builder, m, t_final, orientation, state_port, acceleration_port):
    """The orientation system and the C++ muxes; returns the two ports to export."""
    q_start, axis, angle = orientation
    slerp = builder.AddNamedSystem("orientation", _SlerpOrientation(q_start, axis, angle, t_final))
    split_state = builder.AddNamedSystem("split_position_state", Demultiplexer([m, m]))
    split_orientation = builder.AddNamedSystem("split_orientation", Demultiplexer([4, 3, 3]))
    state = builder.AddNamedSystem("desired_state_mux", Multiplexer([m, 4, m, 3]))
    acceleration = builder.AddNamedSystem("desired_acceleration_mux", Multiplexer([m, 3]))
    builder.Connect(state_port, split_state.get_input_port())
    builder.Connect(slerp.get_output_port(), split_orientation.get_input_port())
    builder.Connect(split_state.get_output_port(0), state.get_input_port(0))
    builder.Connect(split_orientation.get_output_port(0), state.get_input_port(1))
    builder.Connect(split_state.get_output_port(1), state.get_input_port(2))
    builder.Connect(split_orientation.get_output_port(1), state.get_input_port(3))
    builder.Connect(acceleration_port, acceleration.get_input_port(0))
    builder.Connect(split_orientation.get_output_port(2), acceleration.get_input_port(1))
    return state.get_output_port(), acceleration.get_output_port()


class _SlerpOrientation(LeafSystem):
    """[quaternion (4); w (3); alpha (3)] of R(t) = exp(s(t) theta k) R_start, in Python floats.

    q(t) = (cos(s theta / 2), sin(s theta / 2) k) q_start (Hamilton product,
    w first), w = sdot theta k, alpha = sddot theta k, s the 0 -> 1 quintic
    over t_final, held outside [0, t_final].
    """

    def __init__(self, q_start, axis, angle, t_final):
        super().__init__()
        self._q_start = tuple(float(c) for c in q_start)
        self._axis = tuple(float(c) for c in axis)
        self._angle = float(angle)
        self._t_final = float(t_final)
        self.DeclareVectorOutputPort(
            "quaternion_rate_acceleration",
            10,
            self._calc,
            prerequisites_of_calc={self.time_ticket()},
        )

    def _calc(self, context, output):
        s, sdot, sddot = _quintic_blend(float(context.get_time()), self._t_final)
        kx, ky, kz = self._axis
        half = 0.5 * s * self._angle
        c, h = math.cos(half), math.sin(half)
        a, b, cc, d = c, h * kx, h * ky, h * kz  # exp(s theta k) as a quaternion
        w, x, y, z = self._q_start
        rate, acceleration = sdot * self._angle, sddot * self._angle
        output.SetFromVector(
            [
                a * w - b * x - cc * y - d * z,
                a * x + b * w + cc * z - d * y,
                a * y - b * z + cc * w + d * x,
                a * z + b * y - cc * x + d * w,
                rate * kx,
                rate * ky,
                rate * kz,
                acceleration * kx,
                acceleration * ky,
                acceleration * kz,
            ]
        )


class _PiecewiseQuinticSource(CartesianPathSource):
    """A path whose coordinates are a piecewise polynomial in time."""

    def __init__(self, trajectory: PiecewisePolynomial, t_final: float, R_start=None, R_end=None):
        super().__init__(trajectory.rows(), t_final, R_start, R_end)
        self._trajectory = trajectory
        builder = DiagramBuilder()
        state = builder.AddNamedSystem(
            "state_trajectory", TrajectorySource(trajectory, output_derivative_order=1)
        )
        acceleration = builder.AddNamedSystem(
            "acceleration_trajectory", TrajectorySource(trajectory.derivative(2))
        )
        self._export_and_build(builder, state.get_output_port(), acceleration.get_output_port())

    @property
    def trajectory(self) -> PiecewisePolynomial:
        """The path p_d(t) as a PiecewisePolynomial (its last segment holds the end)."""
        return self._trajectory


class StraightLineSource(_PiecewiseQuinticSource):
    """A straight line from ``start`` to ``end`` with a quintic time law.

    The paper's line (Section 5.1.1) is x_d = alpha y_d + beta with
    y_d(t) the quintic -0.5 -> 0.5 in 5 s; its end points (0.5, -0.5) and
    (-0.5, 0.5) give alpha = -1, beta = 0 (the paper prints alpha = 1, an
    erratum: see the README).

    .. pydrake_system::

        name: StraightLineSource
        output_ports:
        - desired_state
        - desired_acceleration

    Args:
        start: the initial point (m coordinates).
        end: the final point (m coordinates).
        t_final: duration of the motion in seconds.
        R_start: optional rotation of the end-effector frame at the start
            (RotationMatrix, 3 x 3 matrix or quaternion w, x, y, z); held
            constant unless ``R_end`` is given too.
        R_end: optional rotation at t_final, reached by SLERP with the
            line's quintic time law (see the module docstring).
    """

    def __init__(
        self,
        start: ArrayLike,
        end: ArrayLike,
        t_final: float,
        *,
        R_start: RotationMatrix | ArrayLike | None = None,
        R_end: RotationMatrix | ArrayLike | None = None,
    ):
        start = _check_point("start", start)
        end = _check_point("end", end, start.size)
        t_final = _check_t_final(t_final)
        super().__init__(
            _quintic_segments(np.stack([start, end]), np.array([0.0, t_final])),
            t_final,
            R_start,
            R_end,
        )
        self._start = start
        self._end = end

    @property
    def coefficients(self) -> np.ndarray:
        """Quintic coefficients (m, 6) of each coordinate, c0 first."""
        return quintic_coefficients(self._start, self._end, self.t_final)


class WaypointsSource(_PiecewiseQuinticSource):
    """Straight segments through waypoints, each a rest-to-rest quintic.

    The point stops at every waypoint (zero velocity and acceleration), and
    each segment's duration is proportional to its length, so the motion
    takes ``t_final`` in all; the last point is held afterwards.

    .. pydrake_system::

        name: WaypointsSource
        output_ports:
        - desired_state
        - desired_acceleration

    Args:
        points: the waypoints, k x m (k >= 2), in order.
        t_final: duration of the whole motion in seconds.
        R_start, R_end: an optional orientation, as for StraightLineSource;
            the rotation turns by one quintic over t_final, not one per
            segment (it does not stop at the waypoints).
    """

    def __init__(
        self,
        points: ArrayLike,
        t_final: float,
        *,
        R_start: RotationMatrix | ArrayLike | None = None,
        R_end: RotationMatrix | ArrayLike | None = None,
    ):
        try:
            points = np.array(points, dtype=float)
        except (TypeError, ValueError):
            raise FreeswingError(
                f"waypoints must be a k x m array of numbers, got {points!r}"
            ) from None
        if points.ndim != 2 or points.shape[0] < 2 or points.shape[1] < 1:
            raise FreeswingError(
                f"waypoints must be a k x m array with k >= 2, got shape {points.shape}"
            )
        if not np.all(np.isfinite(points)):
            raise FreeswingError("waypoints must be finite coordinates")
        if np.abs(points).max() > MAX_PATH_COORDINATE_M or len(points) > MAX_WAYPOINTS:
            raise FreeswingError(
                f"waypoints must be at most {MAX_WAYPOINTS} points within "
                f"+-{MAX_PATH_COORDINATE_M:g} m, got {len(points)}: {shown(points)}"
            )
        t_final = _check_t_final(t_final)
        lengths = np.linalg.norm(np.diff(points, axis=0), axis=1)
        if np.any(lengths == 0.0):
            k = int(np.flatnonzero(lengths == 0.0)[0])
            raise FreeswingError(
                f"waypoints {k} and {k + 1} are the same point {points[k].tolist()}: "
                "a segment must have a length"
            )
        times = np.concatenate([[0.0], np.cumsum(t_final * lengths / lengths.sum())])
        times[-1] = t_final
        super().__init__(_quintic_segments(points, times), t_final, R_start, R_end)
        self._points = points
        self._times = times

    @property
    def points(self) -> np.ndarray:
        """The waypoints (k x m)."""
        return self._points.copy()

    @property
    def times(self) -> np.ndarray:
        """The times (k,) at which the point is at each waypoint, 0 first."""
        return self._times.copy()


class CircleSource(CartesianPathSource):
    """A circle (or arc) with a quintic time law on its angle, in the plane or in 3-D.

    p_d = c + R (cos(theta_d) u + sin(theta_d) w), theta_d(t) the
    rest-to-rest quintic from ``theta_start`` to ``theta_end``. With a
    2-coordinate centre the circle lies in the x-y plane (u = x, w = y;
    Section 5.1.1: R = 0.5, centre (0, 0), 0 -> 2 pi in 5 s). With a
    3-coordinate centre it lies in the plane through c normal to
    ``normal`` (default z): u is ``reference`` (default world x, or y
    when x is parallel to the normal) projected onto that plane and
    normalized, w = normal x u, so theta turns about the normal by the
    right-hand rule.

    .. pydrake_system::

        name: CircleSource
        output_ports:
        - desired_state
        - desired_acceleration

    Args:
        center: (x_c, y_c), or (x_c, y_c, z_c) for a circle in 3-D.
        radius: R > 0.
        t_final: duration of the motion in seconds.
        theta_start: initial angle (rad).
        theta_end: final angle (rad); one full turn by default.
        normal: the circle's axis (3-D only); normalized here.
        reference: the direction of theta = 0 (3-D only), any vector not
            parallel to the normal.
        R_start, R_end: an optional orientation, as for StraightLineSource,
            timed by the circle's quintic.
    """

    def __init__(
        self,
        center: ArrayLike,
        radius: Annotated[float, Range(0.0, MAX_PATH_COORDINATE_M, low_open=True)],
        t_final: float,
        theta_start: Annotated[float, Range(-MAX_SWEEP_RAD, MAX_SWEEP_RAD)] = 0.0,
        theta_end: Annotated[float, Range(-MAX_SWEEP_RAD, MAX_SWEEP_RAD)] = 2 * np.pi,
        normal: ArrayLike | None = None,
        reference: ArrayLike | None = None,
        *,
        R_start: RotationMatrix | ArrayLike | None = None,
        R_end: RotationMatrix | ArrayLike | None = None,
    ):
        center = _check_point("center", center, (2, 3))
        if not is_number(radius) or not np.isfinite(radius) or radius <= 0.0:
            raise FreeswingError(f"radius must be a positive length, got {radius!r}")
        radius = float(radius)
        theta = (check_number("theta_start", theta_start), check_number("theta_end", theta_end))
        if not np.all(np.isfinite(theta)):
            raise FreeswingError(f"the angles must be finite, got {theta!r}")
        t_final = _check_t_final(t_final)
        if center.size == 2:
            if normal is not None or reference is not None:
                raise FreeswingError(
                    "normal and reference place a circle in 3-D: give a 3-coordinate center"
                )
            u, w, n = np.array([1.0, 0.0]), np.array([0.0, 1.0]), None
        else:
            u, w, n = _circle_axes(normal, reference)
        super().__init__(center.size, t_final, R_start, R_end)
        self._center = center
        self._radius = radius
        self._theta = theta
        self._axes = (u, w, n)

        builder = DiagramBuilder()
        point = builder.AddNamedSystem(
            "circle_point", _CirclePoint(center, radius, u, w, theta, t_final)
        )
        split = builder.AddNamedSystem("split", Demultiplexer([2 * self.m, self.m]))
        builder.Connect(point.get_output_port(), split.get_input_port())
        self._export_and_build(builder, split.get_output_port(0), split.get_output_port(1))

    @property
    def angle_coefficients(self) -> np.ndarray:
        """Quintic coefficients b0..b5 of theta_d(t)."""
        return quintic_coefficients(*self._theta, self.t_final)

    @property
    def center(self) -> np.ndarray:
        return self._center.copy()

    @property
    def radius(self) -> float:
        return self._radius

    @property
    def normal(self) -> np.ndarray | None:
        """The unit normal of a 3-D circle (None for a planar one)."""
        return None if self._axes[2] is None else self._axes[2].copy()

    @property
    def in_plane_axes(self) -> tuple[np.ndarray, np.ndarray]:
        """(u, w): the unit directions of theta = 0 and theta = pi / 2."""
        return self._axes[0].copy(), self._axes[1].copy()


class _CirclePoint(LeafSystem):
    """[p; pdot; pddot] (3m) of the circle at the context's time, in one Python call.

    The one Python system of the path sources: cos and sin of a signal have
    no stateless C++ primitive in Drake 1.51 (a SymbolicVectorSystem without
    state aborts in a continuous-time Diagram's CalcTimeDerivatives), so the
    circle's point is computed here, with Python floats (numpy's per-call
    cost exceeds the arithmetic on 2 or 3 coordinates).
    """

    def __init__(self, center, radius, u, w, theta, t_final):
        super().__init__()
        self._t_final = t_final
        self._theta_start = theta[0]
        self._sweep = theta[1] - theta[0]
        self._axes = list(zip(center.tolist(), (radius * u).tolist(), (radius * w).tolist()))
        self.DeclareVectorOutputPort(
            "point_rate_acceleration",
            3 * center.size,
            self._calc,
            prerequisites_of_calc={self.time_ticket()},
        )

    def _calc(self, context, output):
        t_final = self._t_final
        tau = min(max(context.get_time(), 0.0), t_final) / t_final
        one_minus = 1.0 - tau
        sweep = self._sweep
        theta = self._theta_start + sweep * tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau)
        rate = sweep * 30.0 * tau * tau * one_minus * one_minus / t_final
        acceleration = sweep * 60.0 * tau * one_minus * (1.0 - 2.0 * tau) / (t_final * t_final)
        c, s = math.cos(theta), math.sin(theta)
        rate_squared = rate * rate
        point, velocity, accel = [], [], []
        for center, Ru, Rw in self._axes:
            radial = Ru * c + Rw * s  # R (u cos + w sin)
            tangent = Rw * c - Ru * s  # R (w cos - u sin)
            point.append(center + radial)
            velocity.append(rate * tangent)
            accel.append(acceleration * tangent - rate_squared * radial)
        output.SetFromVector(point + velocity + accel)


def _circle_axes(normal, reference):
    """(u, w, n) of a 3-D circle; see CircleSource."""
    n = _check_point("normal", (0.0, 0.0, 1.0) if normal is None else normal, 3)
    length = float(np.linalg.norm(n))
    if length == 0.0:
        raise FreeswingError("normal must be a nonzero vector, got (0, 0, 0)")
    n = n / length
    if reference is None:
        candidates = [np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])]
    else:
        candidates = [_check_point("reference", reference, 3)]
    for candidate in candidates:
        in_plane = candidate - (candidate @ n) * n
        size = float(np.linalg.norm(in_plane))
        if size > 1e-9 * float(np.linalg.norm(candidate)):
            u = in_plane / size
            return u, np.cross(n, u), n
    raise FreeswingError(
        f"reference {np.asarray(reference).tolist()} is parallel to the normal "
        f"{n.tolist()}: it cannot give the direction of theta = 0"
    )


def paper_line(t_final: Duration = 5.0) -> StraightLineSource:
    """The paper's straight line (0.5, -0.5) -> (-0.5, 0.5) in 5 s."""
    return StraightLineSource(start=(0.5, -0.5), end=(-0.5, 0.5), t_final=t_final)


def paper_circle(t_final: Duration = 5.0) -> CircleSource:
    """The paper's circle, R = 0.5 about (0, 0), one turn from (0.5, 0) in 5 s."""
    return CircleSource(center=(0.0, 0.0), radius=0.5, t_final=t_final)


check_arguments(globals())

# The per-step math calls the implementations, not the checked wrappers.
_quintic_blend = unchecked(quintic_blend)
